//! The front door for every stored problem: [`solve_any`] takes a loaded problem file, dense or
//! sparse ([`LoadedProblem`]), and picks the path (issue #18):
//!
//! - a dense problem goes to [`super::solve`] (any method; `--method dual-lowrank` runs the
//!   low-rank dual search on it and recomputes the metrics of its gain densely);
//! - a sparse problem goes to the low-rank dual search of [`crate::lowrank::dual`] (the default,
//!   or `--method dual-lowrank`), or, for `--method dual` / `sdp`, to the dense path on the same
//!   matrices (`Q = Cq'Cq`, `V = EE'`) when `n` allows it ([`crate::model::DENSE_MAX_N`]);
//! - Problem 2 on a sparse problem is an input error: it needs `W_eps^-1`, which is dense.
//!
//! The low-rank result [`LowRankResult`] serialises with the keys of [`DesignResult`]; the
//! quantities that need dense `n x n` matrices (`closed_loop`, `P`, `W`, `tr(W^-1 V^-1)`,
//! `tr(W^-1)`, the closed-loop eigenvalues and their margin) are `null`, and
//! `evidence.low_rank` holds every solve's recomputed residual, rank and iteration count.

use super::spec::DesignSpec;
use super::{DesignError, DesignResult, Method, Objective, SolverInfo};
use crate::Mat;
use crate::lowrank::dual::{self, LowRankDualSettings, LowRankEvidence, LowRankGain};
use crate::lowrank::{LowRankProblem, RadiSettings};
use crate::lqr::Lqr;
use crate::model::{LoadedProblem, Problem, SparseProblem};
use crate::verdict::{Reason, Verdict};
use serde::Serialize;

/// A design of a loaded problem: dense ([`DesignResult`]) or low-rank ([`LowRankResult`]).
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one value per design: its size does not matter
pub enum Design {
    /// From the dense solvers (every metric, dense matrices included).
    Dense(DesignResult),
    /// From the low-rank dual search on a sparse problem.
    LowRank(LowRankResult),
}

impl Design {
    /// The certification rule of the result ([`DesignResult::verdict`],
    /// [`LowRankResult::verdict`]).
    pub fn verdict(&self) -> Verdict {
        match self {
            Design::Dense(r) => r.verdict(),
            Design::LowRank(r) => r.verdict(),
        }
    }

    /// The gain `K` (`m x n`, paper convention).
    pub fn k(&self) -> &Mat {
        match self {
            Design::Dense(r) => &r.metrics.k,
            Design::LowRank(r) => &r.metrics.k,
        }
    }
}

/// Solve the design `spec` asks for on a loaded problem file (module docs: which path).
pub fn solve_any(problem: &LoadedProblem, spec: &DesignSpec) -> Result<Design, DesignError> {
    match problem {
        LoadedProblem::Dense(p) => super::solve(p, spec).map(Design::Dense),
        LoadedProblem::Sparse(p) => solve_sparse(p, spec),
    }
}

/// [`solve_any`] for a sparse problem.
pub fn solve_sparse(problem: &SparseProblem, spec: &DesignSpec) -> Result<Design, DesignError> {
    spec.validate()?;
    let n = problem.problem.n();
    if spec.objective == Objective::TraceInverse {
        return Err(DesignError::Unsupported {
            message: format!(
                "{}: Problem 2 (--objective trace-inverse) is not available for a sparse problem \
                 (n = {n}): it needs W_eps^-1, a dense n x n matrix (W_eps >= eps I has full \
                 rank); solve Problem 1 (--objective trace) or give a dense problem file",
                problem.origin
            ),
        });
    }
    match spec.method {
        None | Some(Method::DualLowRank) => {
            let settings = low_rank_settings(spec);
            let nominal = dual::lqr(&problem.problem, &settings.radi)?;
            let lambda = spec.absolute_lambda(nominal.cost)?;
            let d = dual::solve(&problem.problem, &nominal, lambda, &settings)?;
            Ok(Design::LowRank(LowRankResult::from_design(d, n)))
        }
        Some(_) => {
            let dense = problem.to_dense().map_err(|e| DesignError::Unsupported {
                message: e.to_string(),
            })?;
            super::solve(&dense, spec).map(Design::Dense)
        }
    }
}

/// The low-rank dual search's settings under `spec` (its iteration cap and time limit).
pub fn low_rank_settings(spec: &DesignSpec) -> LowRankDualSettings {
    let d = LowRankDualSettings::default();
    LowRankDualSettings {
        max_iterations: spec.max_iterations.unwrap_or(d.max_iterations),
        budget: crate::cancel::Budget::new(None, None, spec.time_limit),
        ..d
    }
}

/// `--method dual-lowrank` on a dense problem: the low-rank search on the factors of `Q` and `V`
/// ([`crate::model::sparse::low_rank_of`]), then the dense metrics of its gain (recomputed by
/// [`crate::metrics::evaluate`], so the result is certified by the dense evidence).
pub(super) fn solve_dense(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    spec: &DesignSpec,
    budget: &super::Budget,
) -> Result<DesignResult, DesignError> {
    let settings = LowRankDualSettings {
        budget: budget.clone(),
        ..low_rank_settings(spec)
    };
    let lr = crate::model::sparse::low_rank_of(problem)?;
    let lr_nominal = dual::lqr(&lr, &settings.radi)?;
    let d = dual::solve(&lr, &lr_nominal, lambda, &settings)?;
    let mut notes = d.notes;
    notes.push(format!(
        "low-rank dual search (largest low-rank residual {:.2e}); the metrics are recomputed \
         from K by the dense solvers",
        d.evidence.max_residual
    ));
    let method = Method::DualLowRank;
    let run = super::root::Problem1Run::new((problem, nominal), lambda, Some(spec.epsilon), method);
    run.result((&d.k, None), d.dual_multiplier, d.status, notes, || {
        SolverInfo::dual(d.iterations, d.solve_seconds, d.riccati_solves)
    })
}

/// The metrics of a gain on a sparse problem, under the keys of
/// [`crate::metrics::GainMetrics`]; the dense-only ones are `None` (`null` in JSON).
#[derive(Debug, Clone, Serialize)]
pub struct LowRankMetrics {
    /// The gain (paper convention `u = K x`), `m x n`.
    #[serde(rename = "K", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub k: Mat,
    /// `A + BK`: not formed (sparse).
    pub closed_loop: Option<Vec<Vec<f64>>>,
    /// `P`: not formed (kept as a low-rank factor).
    #[serde(rename = "P")]
    pub p: Option<Vec<Vec<f64>>>,
    /// `W`: not formed (kept as a low-rank factor).
    #[serde(rename = "W")]
    pub w: Option<Vec<Vec<f64>>>,
    /// `J_s(K) = tr(E'PE)`.
    pub lq_cost: f64,
    /// `J* = tr(E'P*E)`.
    pub lq_cost_optimal: f64,
    /// `tr((P - P*) V)` (Lemma 1 in low-rank form).
    pub lq_excess: f64,
    /// `tr(W V) = ||Z_W'E||_F^2`.
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W) = ||Z_W||_F^2`.
    #[serde(rename = "trace_W")]
    pub trace_w: f64,
    /// `tr(W^-1 V^-1)`: not available (`W` and `V` are low rank).
    #[serde(rename = "trace_Winv_Vinv")]
    pub trace_winv_vinv: Option<f64>,
    /// `tr(W^-1)`: not available (`W` is low rank).
    #[serde(rename = "trace_Winv")]
    pub trace_winv: Option<f64>,
    /// The nonzero eigenvalues of `W` (descending), from its factor.
    pub gramian_eigenvalues: Vec<f64>,
    /// Eigenvalues of `A + BK`: not computed at this size.
    pub closed_loop_eigenvalues: Option<Vec<[f64; 2]>>,
    /// Residuals, ranks and iterations of the low-rank solves.
    pub evidence: LowRankGainEvidence,
    /// Always continuous time (the low-rank setting).
    pub time_domain: crate::model::TimeDomain,
    /// `"sparse"`: the storage the problem was solved in.
    pub storage: &'static str,
    /// Number of states.
    pub n: usize,
}

/// The evidence of [`LowRankMetrics`], under the keys of [`crate::metrics::Evidence`].
#[derive(Debug, Clone, Serialize)]
pub struct LowRankGainEvidence {
    /// Largest normalised residual of the Riccati solves (nominal, and at `nu*`), recomputed
    /// from the factors.
    pub riccati_residual: f64,
    /// Largest normalised residual of the Lyapunov solves (Lemma 1, cost, Gramian).
    pub lyapunov_residual: f64,
    /// Not computed (sparse): the closed loop is certified stable by the converged Lyapunov
    /// solves with positive semidefinite factors instead ([`crate::lowrank::dual`]).
    pub max_real_closed_loop_eigenvalue: Option<f64>,
    /// Every low-rank solve: residual, rank, iterations, shifts, seconds.
    pub low_rank: LowRankEvidence,
}

impl LowRankGainEvidence {
    fn of(ev: LowRankEvidence) -> Self {
        let ric = [Some(&ev.nominal_riccati), ev.riccati.as_ref()]
            .into_iter()
            .flatten()
            .fold(0.0f64, |m, e| m.max(e.residual));
        let lyap = [
            ev.excess_lyapunov.as_ref(),
            Some(&ev.cost_lyapunov),
            ev.gramian_lyapunov.as_ref(),
        ]
        .into_iter()
        .flatten()
        .fold(0.0f64, |m, e| m.max(e.residual));
        Self {
            riccati_residual: ric,
            lyapunov_residual: lyap,
            max_real_closed_loop_eigenvalue: None,
            low_rank: ev,
        }
    }

    /// The checks of [`crate::verdict`] this evidence fails: residuals at most
    /// [`RESIDUAL_LIMIT`](crate::verdict::RESIDUAL_LIMIT) (NaN fails), the two routes to `J_s` in agreement.
    pub fn check(&self) -> Vec<Reason> {
        let mut reasons = Reason::residuals(self.riccati_residual, self.lyapunov_residual);
        if !(self.low_rank.cost_consistency <= 1e-6) {
            reasons.push(Reason::Check {
                what: format!(
                    "J_s from the cost equation and from J* + excess disagree by {:.2e} \
                     (relative)",
                    self.low_rank.cost_consistency
                ),
            });
        }
        reasons
    }
}

/// A Problem 1 design of a sparse problem by the low-rank dual search, under the JSON keys of
/// [`DesignResult`] (module docs): always Problem 1 by [`Method::DualLowRank`], no history.
pub type LowRankResult = DesignResult<LowRankMetrics>;

impl super::CheckedMetrics for LowRankMetrics {
    fn evidence_reasons(&self) -> Vec<Reason> {
        self.evidence.check()
    }
}

impl LowRankResult {
    /// The result of [`crate::lowrank::dual::solve`] under the front door's keys.
    pub fn from_design(d: dual::LowRankDesign, n: usize) -> Self {
        LowRankResult {
            objective: Objective::Trace,
            method: Method::DualLowRank,
            lambda: d.lambda,
            status: d.status,
            constraint_slack: d.constraint_slack,
            dual_multiplier: d.dual_multiplier,
            solver: SolverInfo::dual(d.iterations, d.solve_seconds, d.riccati_solves),
            metrics: LowRankMetrics {
                k: d.k,
                closed_loop: None,
                p: None,
                w: None,
                lq_cost: d.lq_cost,
                lq_cost_optimal: d.lq_cost_optimal,
                lq_excess: d.lq_excess,
                trace_wv: d.trace_wv,
                trace_w: d.trace_w,
                trace_winv_vinv: None,
                trace_winv: None,
                gramian_eigenvalues: d.gramian_eigenvalues,
                closed_loop_eigenvalues: None,
                evidence: LowRankGainEvidence::of(d.evidence),
                time_domain: crate::model::TimeDomain::Continuous,
                storage: "sparse",
                n,
            },
            history: None,
            notes: d.notes,
        }
    }
}

/// The nominal LQR design of a sparse problem (`advobs lqr`): `K*` by RADI, and the cost and
/// Gramian of `K*` by LR-ADI ([`crate::lowrank::dual::evaluate_gain`]).
pub fn lqr_sparse(problem: &LowRankProblem) -> Result<LowRankMetrics, DesignError> {
    let settings = LowRankDualSettings::default();
    let nominal = dual::lqr(problem, &RadiSettings::default())?;
    let g: LowRankGain = dual::evaluate_gain(problem, nominal.k(), &settings.adi)?;
    let cost_consistency =
        (g.lq_cost - nominal.cost).abs() / g.lq_cost.abs().max(f64::MIN_POSITIVE);
    let nominal_ev = dual::SolveEvidence::from(&nominal.care);
    let max_residual = [
        Some(&nominal_ev),
        Some(&g.cost_lyapunov),
        g.gramian_lyapunov.as_ref(),
    ]
    .into_iter()
    .flatten()
    .fold(0.0f64, |m, e| m.max(e.residual));
    let ev = LowRankEvidence {
        nominal_riccati: nominal_ev,
        riccati: None,
        excess_lyapunov: None,
        cost_lyapunov: g.cost_lyapunov,
        gramian_lyapunov: g.gramian_lyapunov,
        cost_consistency,
        max_residual,
        pool: problem.pool_stats(),
    };
    Ok(LowRankMetrics {
        k: nominal.k().clone(),
        closed_loop: None,
        p: None,
        w: None,
        lq_cost: g.lq_cost,
        lq_cost_optimal: nominal.cost,
        lq_excess: 0.0,
        trace_wv: g.trace_wv,
        trace_w: g.trace_w,
        trace_winv_vinv: None,
        trace_winv: None,
        gramian_eigenvalues: g.gramian_eigenvalues,
        closed_loop_eigenvalues: None,
        evidence: LowRankGainEvidence::of(ev),
        time_domain: crate::model::TimeDomain::Continuous,
        storage: "sparse",
        n: problem.n(),
    })
}
