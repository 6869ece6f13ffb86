//! What the two convex-concave procedures for Problem 2 share: the continuous Algorithm 2
//! (Lemma 4, eq. (17), Theorem 4; [`super::trace_inverse_ccp`]) and its discrete analogue
//! ([`super::discrete_ccp`]). Both iterate the same way (Remark 5: start at `K*`, solve a convex
//! subproblem, recompute the answer's metrics from its `K`, keep the best feasible iterate), and
//! differ only in their subproblems and in the equations that evaluate a gain (Lyapunov or
//! Stein). Here: the fixed data of a run ([`Fixed`]), a gain evaluated exactly ([`Evaluated`]),
//! the acceptance test of a subproblem's answer, the pull of an iterate toward `K*`, the retry
//! ladder of the conic solver, the run's counters ([`Tally`]) and its closing notes and result.

use super::trace_inverse_ccp::{CcpSettings, FEASIBILITY_TOLERANCE};
use super::{Budget, DesignError, DesignResult, IterationRecord, Method, SolverInfo, Status};
use crate::Mat;
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::sdp::{SdpSettings, Solution};
use std::time::Instant;

/// The fixed data of one CCP run.
pub(super) struct Fixed<'a> {
    pub(super) problem: &'a Problem,
    pub(super) nominal: &'a Lqr,
    pub(super) lambda: f64,
    pub(super) v_inv: Mat,
    pub(super) r_inv: Mat,
    /// `C'C` (symmetrised).
    pub(super) ctc: Mat,
    /// `G = C'C + eps I`, the right-hand side of `W_eps`'s equation.
    pub(super) g_eps: Mat,
    /// `Q` (symmetrised).
    pub(super) q: Mat,
}

impl<'a> Fixed<'a> {
    /// The data of a run at `lambda` (with `settings`' `epsilon`); `V` and `R` must be
    /// positive definite.
    pub(super) fn new(
        problem: &'a Problem,
        nominal: &'a Lqr,
        lambda: f64,
        settings: &CcpSettings,
    ) -> Result<Self, DesignError> {
        let inv = |m: &Mat, what| {
            linalg::psd::spd_inverse(m)
                .ok_or(DesignError::NotPositiveDefinite { what, context: "" })
        };
        let ctc = linalg::symmetrize(&(problem.c.transpose() * &problem.c));
        let n = problem.n();
        Ok(Self {
            problem,
            nominal,
            lambda,
            v_inv: inv(&problem.v, "V")?,
            r_inv: inv(&problem.r, "R")?,
            g_eps: &ctc + Mat::identity(n, n) * settings.epsilon,
            ctc,
            q: linalg::symmetrize(&problem.q),
        })
    }

    /// A feasible point `K* + s (K - K*)` with `s` as close to 1 as a short ladder finds
    /// (`s = 1 - 10^-e`, `e = 10, ..., 1`), evaluated by `evaluate`.
    pub(super) fn pull_inside(
        &self,
        k: &Mat,
        evaluate: impl Fn(&Mat) -> Evaluated,
    ) -> Option<(f64, Evaluated)> {
        let d = k - &self.nominal.k;
        (1..=10).rev().find_map(|e| {
            let s = 1.0 - 10f64.powi(-e);
            let ev = evaluate(&(&self.nominal.k + &d * s));
            ev.feasible.then_some((s, ev))
        })
    }

    /// Why a subproblem's answer is rejected (`None`: accepted): recomputed from its `K`
    /// (`ev`), the closed loop is stable (else `unstable`, e.g. "A + BK is not Hurwitz"), the
    /// excess is within `lambda (1 + tol)` and the subproblem's objective `tr(Y V^-1)` is at most
    /// `T(K) (1 + tol)` (exact answers give `<= T(K)`).
    pub(super) fn defect(
        &self,
        ev: &Evaluated,
        ccp_objective: f64,
        tol: f64,
        unstable: &str,
    ) -> Option<String> {
        if ev.p.is_none() {
            Some(unstable.to_string())
        } else if ev.excess > self.lambda * (1.0 + tol) {
            Some(format!(
                "tr((P(K) - P*) V) = {:.6e} exceeds lambda",
                ev.excess
            ))
        } else if ccp_objective > ev.t * (1.0 + tol) {
            Some(format!(
                "tr(Y V^-1) = {ccp_objective:.6e} exceeds T(K) = {:.6e}",
                ev.t
            ))
        } else {
            None
        }
    }
}

/// A gain evaluated exactly (by Lyapunov or Stein solves).
#[derive(Debug, Clone)]
pub(super) struct Evaluated {
    pub(super) k: Mat,
    /// `P(K)` (`None` when the closed loop is not stable).
    pub(super) p: Option<Mat>,
    /// `W_eps(K)^-1` (`None` when the closed loop is not stable).
    pub(super) y: Option<Mat>,
    /// `T(K) = tr(W_eps^-1 V^-1)` (NaN when not stable).
    pub(super) t: f64,
    /// `tr((P(K) - P*) V)` by Lemma 1, without cancellation (inf when not stable).
    pub(super) excess: f64,
    pub(super) feasible: bool,
    pub(super) trace_winv: Option<f64>,
    pub(super) gramian_eigenvalues: Vec<f64>,
    pub(super) weps_eigenvalues: Vec<f64>,
}

impl Evaluated {
    /// A gain whose closed loop is not stable (or whose equations could not be solved).
    pub(super) fn unstable(k: &Mat) -> Self {
        Evaluated {
            k: k.clone(),
            p: None,
            y: None,
            t: f64::NAN,
            excess: f64::INFINITY,
            feasible: false,
            trace_winv: None,
            gramian_eigenvalues: Vec::new(),
            weps_eigenvalues: Vec::new(),
        }
    }

    /// A stabilizing gain from its solves: Lemma 1's `P~` (`pt`, so `P = P* + P~` and the
    /// excess is `tr(P~ V)`), the Gramian `W`, `W_eps` (`we`) and `Y = W_eps^-1` (`y`; kept as
    /// its symmetric part when `symmetric_y`, `T` is `tr(Y V^-1)` of `y` as given).
    pub(super) fn stable(
        fixed: &Fixed<'_>,
        k: &Mat,
        [pt, w, we]: [&Mat; 3],
        y: Mat,
        symmetric_y: bool,
    ) -> Self {
        let excess = (pt * &fixed.problem.v).trace();
        let n = fixed.problem.n();
        Evaluated {
            k: k.clone(),
            p: Some(linalg::symmetrize(&(&fixed.nominal.p + pt))),
            t: (&y * &fixed.v_inv).trace(),
            y: Some(if symmetric_y {
                linalg::symmetrize(&y)
            } else {
                y
            }),
            excess,
            feasible: excess <= fixed.lambda * (1.0 + FEASIBILITY_TOLERANCE),
            trace_winv: metrics::trace_inverse(w, &Mat::identity(n, n)),
            gramian_eigenvalues: linalg::sym_eigenvalues(w),
            weps_eigenvalues: linalg::sym_eigenvalues(we),
        }
    }

    /// This evaluation as iteration `iteration` of the history, `seconds` into the run, with
    /// the iterate's `tr(Y)`.
    pub(super) fn record(
        &self,
        iteration: usize,
        trace_y: Option<f64>,
        seconds: f64,
    ) -> IterationRecord {
        IterationRecord {
            iteration,
            trace_y,
            t: self.t,
            trace_winv: self.trace_winv,
            gramian_eigenvalues: self.gramian_eigenvalues.clone(),
            weps_eigenvalues: self.weps_eigenvalues.clone(),
            lq_excess: self.excess,
            feasible: self.feasible,
            seconds,
        }
    }
}

/// The retry ladder of a subproblem's conic solve: the settings as given, then 100x static
/// regularisation (and at least 400 iterations), then also 100x looser tolerances (at most
/// `retries` retries), each with the note that names it.
pub(super) fn sdp_ladder(settings: &CcpSettings) -> Vec<(SdpSettings, &'static str)> {
    let base = settings.sdp.clone();
    let mut strong = base.with_static_regularization(base.static_regularization * 100.0);
    strong.max_iter = strong.max_iter.max(400);
    let mut loose = strong.clone();
    loose.eps_abs *= 100.0;
    loose.eps_rel *= 100.0;
    loose.eps_feas *= 100.0;
    let ladder = [
        (base, ""),
        (strong, "100x static regularisation"),
        (loose, "100x static regularisation, 100x tolerances"),
    ];
    ladder
        .into_iter()
        .take(1 + settings.retries.min(2))
        .collect()
}

/// The note of a best iterate that was pulled toward `K*` by `s` (its excess was `excess`).
pub(super) fn pulled_note(j: usize, s: f64, excess: f64) -> String {
    format!(
        "the returned gain is iterate {j} pulled toward K* by s = {s} (excess {excess:.6e} > \
         lambda before)"
    )
}

/// The counters of a run: how it stopped, the CCP iterations done, the interior-point
/// iterations spent and the last subproblem's residuals.
pub(super) struct Tally {
    pub(super) status: Status,
    pub(super) ccp_iterations: usize,
    pub(super) ip_total: usize,
    pub(super) residuals: (Option<f64>, Option<f64>),
}

impl Tally {
    /// A run that has not started (status [`Status::MaxIterations`] until it stops otherwise).
    pub(super) fn new() -> Self {
        Tally {
            status: Status::MaxIterations,
            ccp_iterations: 0,
            ip_total: 0,
            residuals: (None, None),
        }
    }

    /// Subproblem `j` was solved by `sol` after `ip` interior-point iterations.
    pub(super) fn solved(&mut self, j: usize, ip: usize, sol: &Solution) {
        self.ip_total += ip;
        self.ccp_iterations = j;
        self.residuals = (Some(sol.primal_residual), Some(sol.dual_residual));
    }

    /// Subproblem `j` failed with `msg` after `ip` interior-point iterations: the run stops
    /// (the budget's status when it ran out, else [`Status::SolverFailedAfterProgress`] with
    /// the note `note(msg)`); on the first subproblem that is an error (there is no iterate but
    /// `K*`).
    pub(super) fn failed(
        &mut self,
        j: usize,
        (msg, ip): (String, usize),
        budget: &Budget,
        notes: &mut Vec<String>,
        note: impl FnOnce(&str) -> String,
    ) -> Result<(), DesignError> {
        self.ip_total += ip;
        if let Some(why) = budget.interrupted() {
            self.status = why.into();
            return Ok(());
        }
        if j == 1 {
            return Err(DesignError::FirstSubproblem { reason: msg });
        }
        notes.push(note(&msg));
        self.status = Status::SolverFailedAfterProgress;
        Ok(())
    }

    /// The notes of how the run stopped: the iteration limit, cancellation or the time limit.
    pub(super) fn stop_notes(&self, settings: &CcpSettings, notes: &mut Vec<String>) {
        let its = self.ccp_iterations;
        match self.status {
            Status::MaxIterations => notes.push(format!(
                "stopped at the iteration limit ({}) before |tr(Y_j - Y_j-1)| < delta = {:e}",
                settings.max_iterations, settings.delta
            )),
            Status::Cancelled => notes.push(format!(
                "cancelled after {its} CCP iterations; returning the best feasible iterate"
            )),
            Status::TimeLimit => notes.push(format!(
                "time limit reached after {its} CCP iterations; returning the best feasible \
                 iterate (K* when no subproblem finished)"
            )),
            _ => {}
        }
    }

    /// The result: the `best` iterate's metrics recomputed from its `K` (with `settings`'
    /// `epsilon`), the counters, `history` and `notes`. A converged run whose best iterate is
    /// not feasible is [`Status::NotCertified`].
    pub(super) fn result(
        self,
        fixed: &Fixed<'_>,
        settings: &CcpSettings,
        best: &Evaluated,
        history: Vec<IterationRecord>,
        mut notes: Vec<String>,
        start: Instant,
    ) -> Result<DesignResult, DesignError> {
        let (problem, nominal, lambda) = (fixed.problem, fixed.nominal, fixed.lambda);
        let metrics = metrics::evaluate(problem, nominal, &best.k, Some(settings.epsilon))?;
        let slack = lambda - metrics.lq_excess;
        let mut status = self.status;
        if status == Status::Converged && !best.feasible {
            status = Status::NotCertified;
            notes.push(format!(
                "the result violates the constraint: slack {slack:.3e}"
            ));
        }
        let solver = SolverInfo {
            iterations: self.ip_total,
            primal_residual: self.residuals.0,
            dual_residual: self.residuals.1,
            solve_seconds: start.elapsed().as_secs_f64(),
            riccati_solves: None,
        };
        let (method, history) = (Method::Ccp, Some(history));
        Ok(DesignResult::problem2(
            method, lambda, status, metrics, solver, history, notes,
        ))
    }
}

impl CcpSettings {
    /// The stopping rule after an iteration that changed `tr(Y)` by `change` to `trace_y`:
    /// `change < delta` (the paper's rule), or `change < relative_delta |tr(Y)|`.
    pub(super) fn converged(&self, change: f64, trace_y: f64) -> bool {
        let relative_ok = self
            .relative_delta
            .is_some_and(|r| change < r * trace_y.abs());
        change < self.delta || relative_ok
    }
}
