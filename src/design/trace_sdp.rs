//! Problem 1 by the paper's SDP: Theorem 3, eq. (20) (`eq:prog4`), Algorithm 1.
//!
//! ```text
//! min_{X,S,Z}  tr(C S C')
//! s.t.  A S + B X + S A' + X' B' + V = 0,
//!       tr(S Q) + tr(Z) <= tr(P* V) + lambda,
//!       [[Z, R^1/2 X], [X' R^1/2, S]] ⪰ 0,  Z ⪰ 0,  S ⪰ 0,
//! ```
//!
//! then `K = X S^-1` and `P`, `W` from the Lyapunov equations of Problem 1. Every reported metric
//! is recomputed from `K` by Lyapunov solves, not read off the SDP variables.

use super::{
    Budget, CancelToken, DesignError, DesignResult, Interrupt, Method, Objective, SolverInfo,
    Status, check_positive,
};
use crate::Mat;
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::sdp::{Block, MatExpr, Model, SdpSettings};
use std::time::Instant;

/// Settings of Algorithm 1.
#[derive(Debug, Clone)]
pub struct SdpDesignSettings {
    /// Conic solver settings (tolerances tighter than Clarabel's defaults).
    pub sdp: SdpSettings,
    /// Accept the result when `lambda - tr((P - P*) V) >= -slack_tolerance * (J* + lambda)`.
    pub slack_tolerance: f64,
    /// `epsilon` for reporting `tr(W_eps^-1 V^-1)` (optional).
    pub epsilon: Option<f64>,
}

impl Default for SdpDesignSettings {
    fn default() -> Self {
        Self {
            sdp: SdpSettings {
                eps_abs: 1e-10,
                eps_rel: 1e-10,
                eps_feas: 1e-10,
                ..SdpSettings::default()
            },
            slack_tolerance: 1e-7,
            epsilon: None,
        }
    }
}

/// Solve Problem 1 by Algorithm 1. `nominal` is the LQR design of `problem`.
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &SdpDesignSettings,
) -> Result<DesignResult, DesignError> {
    solve_cancellable(problem, nominal, lambda, settings, None)
}

/// A model with the variables of both Problem 1 SDPs (Theorem 3 and its discrete twin): `X`
/// (m x n), `S` and `Z` (symmetric, n x n and m x m).
pub(crate) fn variables(
    problem: &Problem,
) -> (
    Model,
    crate::sdp::MatVar,
    crate::sdp::SymVar,
    crate::sdp::SymVar,
) {
    let (n, m) = (problem.n(), problem.m());
    let mut model = Model::new();
    let x = model.mat_var(m, n);
    let s = model.sym_var(n);
    let z = model.sym_var(m);
    (model, x, s, z)
}

/// The cost constraint shared by both Problem 1 SDPs (Theorem 3): `tr(S Q) + tr(Z) <= budget`
/// (`budget = J* + lambda`) with `[[Z, R^1/2 X], [X' R^1/2, S]] >= 0`, for `[X, S, Z]`.
pub(crate) fn cost_lmi(
    model: &mut Model,
    problem: &Problem,
    budget: f64,
    [xe, se, ze]: [&MatExpr; 3],
) -> Result<(), DesignError> {
    model.less_eq(se.dot(&problem.q) + ze.trace(), budget)?;
    let rx = &linalg::sym_sqrt(&problem.r) * xe;
    let rxt = rx.transpose();
    model.psd(&MatExpr::block(&[
        &[Block::Expr(ze), Block::Expr(&rx)],
        &[Block::Expr(&rxt), Block::Expr(se)],
    ]))?;
    Ok(())
}

/// [`solve`] that stops at the conic solver's next interior-point iteration once `cancel` is
/// set ([`DesignError::Cancelled`]: a single SDP has no intermediate result to return).
pub fn solve_cancellable(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &SdpDesignSettings,
    cancel: Option<&CancelToken>,
) -> Result<DesignResult, DesignError> {
    let budget = Budget {
        cancel: cancel.cloned(),
        deadline: None,
    };
    solve_budgeted(problem, nominal, lambda, settings, &budget)
}

/// [`solve_cancellable`] under a [`Budget`]: cancellation as there; at the deadline Clarabel
/// stops (its own `time_limit`, set to the time left) and the result has status
/// [`Status::TimeLimit`] with Clarabel's last iterate `K = X S^-1` when it is a verified
/// feasible gain (stabilizing, evidence within limits, excess `<= lambda`), else `K*`
/// (always feasible), as the notes say.
pub fn solve_budgeted(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &SdpDesignSettings,
    budget: &Budget,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    if problem.is_discrete() {
        return super::discrete::solve_sdp(problem, nominal, lambda, settings, budget);
    }
    let start = Instant::now();
    let (a, b, c, v) = (&problem.a, &problem.b, &problem.c, &problem.v);
    let build = || -> Result<(Model, crate::sdp::MatVar, crate::sdp::SymVar), DesignError> {
        let (mut model, x, s, z) = variables(problem);
        let (xe, se, ze) = (x.expr(), s.expr(), z.expr());
        let lyap_eq =
            a * &se + b * &xe + &se * &a.transpose() + &xe.transpose() * &b.transpose() + v;
        model.mat_eq_zero(&lyap_eq)?;
        cost_lmi(&mut model, problem, nominal.cost + lambda, [&xe, &se, &ze])?;
        model.psd(&ze)?;
        model.psd(&se)?;
        model.minimise((c * &se * &c.transpose()).trace())?;
        Ok((model, x, s))
    };
    let mut notes = Vec::new();
    let feasible = |k: &Mat| feasible_gain(problem, nominal, lambda, k);
    let sol = solve_gain(
        &settings.sdp,
        budget,
        build,
        (&nominal.k, feasible),
        &mut notes,
    )?;
    let (k, total_iterations) = (sol.k.clone(), sol.iterations);
    let met = metrics::evaluate(problem, nominal, &k, settings.epsilon)?;
    let slack = lambda - met.lq_excess;
    let mut status = sol.stopped.map_or(Status::Converged, Status::from);
    if status == Status::Converged && slack < -settings.slack_tolerance * (nominal.cost + lambda) {
        status = Status::NotCertified;
        notes.push(format!(
            "K = X S^-1 violates the performance constraint: slack {slack:.3e}"
        ));
    }
    Ok(DesignResult {
        objective: Objective::Trace,
        method: Method::Sdp,
        lambda,
        status,
        constraint_slack: slack,
        dual_multiplier: None,
        solver: SolverInfo {
            iterations: total_iterations,
            primal_residual: Some(sol.primal_residual).filter(|v| v.is_finite()),
            dual_residual: Some(sol.dual_residual).filter(|v| v.is_finite()),
            solve_seconds: start.elapsed().as_secs_f64(),
            riccati_solves: None,
        },
        metrics: met,
        history: None,
        notes,
    })
}

/// Whether `k` is a verified feasible gain of Problem 1: its metrics recomputed by Lyapunov (or
/// Stein) solves exist (`A + BK` stable), their evidence is within [`crate::verdict`]'s limits,
/// and `tr((P - P*) V) <= lambda`.
pub(super) fn feasible_gain(problem: &Problem, nominal: &Lqr, lambda: f64, k: &Mat) -> bool {
    metrics::evaluate(problem, nominal, k, None)
        .is_ok_and(|m| m.lq_excess <= lambda && m.evidence.check().is_empty())
}

/// Solve the SDP that `build` makes (Theorem 3's (20), or its discrete twin) and return
/// `K = X S^-1` with the interior-point iterations. Tight tolerances first; on a non-optimal
/// status retry with Clarabel's default tolerances and then with stronger static
/// regularisation (the attempts are reported in `notes`).
///
/// `budget`: cancellation is [`DesignError::Cancelled`]; Clarabel's time limit is the time
/// left, and when the deadline stops the attempts the gain is Clarabel's last iterate if
/// `feasible` accepts it, else `fallback` (`K*`), with [`GainSdp::stopped`] set and a note.
pub(super) fn solve_gain(
    sdp: &SdpSettings,
    budget: &Budget,
    build: impl Fn() -> Result<(Model, crate::sdp::MatVar, crate::sdp::SymVar), DesignError>,
    (fallback, feasible): (&Mat, impl Fn(&Mat) -> bool),
    notes: &mut Vec<String>,
) -> Result<GainSdp, DesignError> {
    let loose = SdpSettings {
        eps_abs: sdp.eps_abs.max(1e-8),
        eps_rel: sdp.eps_rel.max(1e-8),
        eps_feas: sdp.eps_feas.max(1e-8),
        ..sdp.clone()
    };
    let attempts = [
        sdp.clone(),
        loose.clone(),
        SdpSettings {
            static_regularization: 1e-6,
            ..loose
        },
    ];
    let mut found = None;
    let mut last_err = None;
    let mut total_iterations = 0usize;
    for (i, st) in attempts.iter().enumerate() {
        let (model, x, s) = build()?;
        // A deadline that passed while the program was built: Clarabel is not started (its
        // setup alone can take long on a large program).
        match budget.interrupted() {
            Some(Interrupt::Cancelled) => return Err(DesignError::Cancelled),
            Some(Interrupt::TimeLimit) => {
                let what = "returning K* (the deadline passed before Clarabel started)";
                super::stopped_status(Interrupt::TimeLimit, notes, what);
                return Ok(GainSdp {
                    k: fallback.clone(),
                    iterations: total_iterations,
                    primal_residual: f64::NAN,
                    dual_residual: f64::NAN,
                    stopped: Some(Interrupt::TimeLimit),
                });
            }
            None => {}
        }
        let sol = model.solve_cancellable(&budget.sdp_settings(st), budget.token())?;
        total_iterations += sol.iterations as usize;
        match budget.interrupted() {
            Some(Interrupt::Cancelled) => return Err(DesignError::Cancelled),
            Some(Interrupt::TimeLimit) if !sol.status.is_solved() => {
                let iterate = linalg::psd::spd_inverse(&sol.matrix(&s))
                    .map(|si| sol.matrix(&x) * si)
                    .filter(|k| linalg::dense::is_finite(k) && feasible(k));
                let what = match iterate {
                    Some(_) => format!(
                        "returning Clarabel's last iterate K = X S^-1 (status {} after {} \
                         interior-point iterations; verified stabilizing and within lambda)",
                        sol.status, sol.iterations
                    ),
                    None => format!(
                        "Clarabel's last iterate (status {} after {} interior-point \
                         iterations) is not a verified feasible gain; returning K*",
                        sol.status, sol.iterations
                    ),
                };
                super::stopped_status(Interrupt::TimeLimit, notes, &what);
                return Ok(GainSdp {
                    k: iterate.unwrap_or_else(|| fallback.clone()),
                    iterations: total_iterations,
                    primal_residual: sol.primal_residual,
                    dual_residual: sol.dual_residual,
                    stopped: Some(Interrupt::TimeLimit),
                });
            }
            _ => {}
        }
        match sol.require_optimal() {
            Ok(sol) => {
                if i > 0 {
                    notes.push(format!(
                        "Clarabel needed retry {i} (tolerance {:.0e}, static regularisation {:.0e})",
                        st.eps_rel, st.static_regularization
                    ));
                }
                found = Some((sol, x, s));
                break;
            }
            Err(e) => {
                notes.push(format!("attempt {}: {e}", i + 1));
                last_err = Some(e);
            }
        }
    }
    let Some((sol, x, s)) = found else {
        return Err(last_err.map_or_else(
            || DesignError::NoUsableStart {
                method: Method::Sdp,
                notes: notes.join("; "),
            },
            DesignError::Sdp,
        ));
    };
    let sv = sol.matrix(&s);
    let si = linalg::psd::spd_inverse(&sv).ok_or(DesignError::SingularS)?;
    Ok(GainSdp {
        k: sol.matrix(&x) * si,
        iterations: total_iterations,
        primal_residual: sol.primal_residual,
        dual_residual: sol.dual_residual,
        stopped: None,
    })
}

/// The gain of a solved SDP and the conic solver's evidence.
pub(super) struct GainSdp {
    /// `K = X S^-1`.
    pub k: Mat,
    /// Interior-point iterations over all attempts.
    pub iterations: usize,
    /// The accepted solve's primal residual.
    pub primal_residual: f64,
    /// The accepted solve's dual residual.
    pub dual_residual: f64,
    /// Set when the deadline stopped the solve (then `k` is Clarabel's verified last iterate
    /// or `K*`, as the notes say).
    pub stopped: Option<Interrupt>,
}
