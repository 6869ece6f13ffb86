//! Problem 1 for a discrete-time plant `x_{k+1} = A x_k + B u_k` (issue 16;
//! `docs/discrete-time.md`, sections (a) and (b)): minimise `tr(W_K V)`, `W_K = M'W_K M + C'C`,
//! over Schur-stabilizing `K` (`M = A + BK`) with `J(K) - J* <= lambda`.
//!
//! [`crate::design::solve`] dispatches here for discrete problems; a cross weight `N` is
//! eliminated before ([`crate::model::Problem::without_cross_term`]), so both methods below
//! see `N = 0`.
//!
//! # The dual search ([`solve_dual`])
//!
//! With `S_K = M S_K M' + V` (the state second moment, `S_K = sum_k M^k V M^k'`), the cyclic
//! property of the trace gives `tr(W_K V) = tr(S_K C'C)` and `J(K) = tr(S_K (Q + K'RK))`.
//! Problem 1d is convex (its SDP form below) and `K*` is a Slater point for `lambda > 0`, so
//! strong duality holds for the single performance constraint, and its Lagrangian is
//!
//! ```text
//! L(K, nu) = tr(S_K (C'C + nu (Q + K'RK))) - nu (J* + lambda)
//!          = nu tr(S_K ((Q + C'C/nu) + K'RK)) - nu (J* + lambda),
//! ```
//!
//! `nu` times the discrete LQ cost with state weight `Q + C'C/nu`. By the completion of squares
//! (I1)–(I2) of `docs/discrete-time.md` (for that LQ problem:
//! `J_nu(K) - J_nu* = tr(S_K K~' (R + B'X_nu B) K~) >= 0`, zero only at its DLQR gain, as
//! `S_K >= V > 0`) the unique minimiser over stabilizing `K` is the DLQR gain
//! `K_nu = DLQR(A, B, Q + C'C/nu, R)`, for every `V > 0`. Exchanging two minimisers shows
//! `(nu1 - nu2)(J(K_nu1) - J(K_nu2)) <= 0`: the excess `J(K_nu) - J*` decreases in `nu` (to 0
//! as `nu -> inf`), so the optimum is `K_nu*` with `J(K_nu*) = J* + lambda` (complementary
//! slackness), found by a 1-D root search on `s = ln nu`, one DARE per step: bracketing steps
//! of 2 in `s`, then the Illinois variant of regula falsi on `f(s) = ln(excess / lambda)`
//! (which is nearly linear in `s`). The excess is evaluated without cancellation from (I2):
//! `J(K) - J* = tr(S_K K~' R^ K~)`, `R^ = R + B'P*B`, `K~ = K - K*`.
//!
//! **Saturation.** `W_K = C'C + M'W_K M >= C'C`, so `tr(W_K V) >= tr(C V C')` for every `K`
//! (the first sample `y_0 = C x_0` cannot be hidden), and unlike in continuous time the
//! unconstrained minimum of `tr(W_K V)` over stabilizing gains is often attained at a finite
//! cost (e.g. by a `K` with `C(A + BK) = 0`). When the excess stays below `lambda` down to the
//! bottom of the search range the constraint is inactive (`nu* = 0`), and the optimum is the
//! minimiser of `L(K, 0) = tr(S_K C'C) = tr(W_K V)` alone: the DLQR gain for the weights
//! `(C'C, R = 0)` (the DARE solver accepts a singular `R`), whose value `tr(X_0 V)` is the
//! global minimum of `tr(W_K V)`. It is returned, certified, when it exists and is within
//! budget. When it does not exist (`R + B'X_0 B` singular, e.g. more inputs than sensors: the
//! minimisers form a family), the gain `K_nu` at the bottom of the range is returned with its
//! duality gap: `g(nu) = L(K_nu, nu) = tr(W V) - nu (lambda - excess)` is a lower bound on the
//! optimum (weak duality), so `K_nu` is optimal to `nu (lambda - excess)`; certified when
//! that is below [`GAP_TOLERANCE`] `tr(W V)`, [`Status::ConstraintInactive`] otherwise.
//!
//! # The SDP (`solve_sdp`, through [`super::trace_sdp::solve_budgeted`])
//!
//! ```text
//! minimise    tr(C S C')
//! subject to  [[S - V, AS + BX], [(AS + BX)', S]] >= 0,
//!             [[Z, R^{1/2} X], [X' R^{1/2}, S]] >= 0,
//!             tr(S Q) + tr(Z) <= J* + lambda,
//! ```
//!
//! then `K = X S^-1`. Derivation (`docs/discrete-time.md` (b)): relax `S = MSM' + V` to
//! `S >= MSM' + V`; a feasible `S > 0` makes `M` Schur stable and `S >= S_K` (positivity of
//! the Stein solution map), and both `tr(CSC')` and `tr(S Q_K)` are monotone in `S`, so the
//! relaxation is exact. With `X = KS`, `MSM' = (AS + BX) S^-1 (AS + BX)'`, and the Schur
//! complement gives the first LMI; `tr(S K'RK) = tr(R^{1/2} X S^-1 X' R^{1/2}) <= tr(Z)` is the
//! second, as in the paper's (eq:prog3) -> (eq:prog4). Every reported metric is recomputed
//! from `K` by Stein solves ([`crate::metrics::evaluate`]), not read off the SDP variables.

use super::root::{BLIND_ADVERSARY, Problem1Run, multiplier_range};
use super::trace_dual::DualSettings;
use super::trace_sdp::SdpDesignSettings;
use super::{DesignError, DesignResult, DualSearchError, Method, Status, check_positive};
use crate::Mat;
use crate::linalg::{self, LinalgError};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::sdp::{Block, MatExpr, Model};

/// Largest duality gap, relative to `tr(W V)`, of a certified result with an inactive
/// constraint (module docs, saturation).
pub const GAP_TOLERANCE: f64 = 1e-9;

/// One evaluated multiplier of the dual search.
#[derive(Debug, Clone)]
struct Point {
    s: f64,
    k: Mat,
    excess: f64,
}

/// `K_nu = DLQR(A, B, Q + C'C/nu, R)` (paper convention) and its excess `tr(S_K K~'R^K~)`.
fn evaluate_nu(
    problem: &Problem,
    ctc: &Mat,
    r_hat: &Mat,
    k_star: &Mat,
    s: f64,
) -> Result<Point, LinalgError> {
    let nu = s.exp();
    let qn = &problem.q + ctc / nu;
    let sol = linalg::dare(&problem.a, &problem.b, &qn, &problem.r)?;
    let k = -sol.gain;
    let m = &problem.a + &problem.b * &k;
    let sk = linalg::stein(&m, &problem.v)?;
    let kt = &k - k_star;
    let excess = (r_hat * &kt).dot(&(&kt * &sk.x));
    Ok(Point { s, k, excess })
}

/// The `nu = 0` end of the dual search (module docs, saturation): `L(K, 0) = tr(S_K C'C) =
/// tr(W_K V)`, minimised over all stabilizing gains by the DLQR gain for the weights
/// `(C'C, R = 0)` (the DARE solver accepts a singular `R`; (I2) with `R^ = B'X_0 B >= 0` shows
/// the minimum is `tr(X_0 V)`). Returns that gain and `tr(X_0 V)` when it exists, is Schur
/// stable and its excess is within `lambda`.
fn inactive_optimum(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    ctc: &Mat,
    r_hat: &Mat,
) -> Option<(Mat, f64)> {
    let m = problem.m();
    let sol = linalg::dare(&problem.a, &problem.b, ctc, &Mat::zeros(m, m)).ok()?;
    let k = -sol.gain;
    let cl = &problem.a + &problem.b * &k;
    let sk = linalg::stein(&cl, &problem.v).ok()?;
    let kt = &k - &nominal.k;
    let excess = (r_hat * &kt).dot(&(&kt * &sk.x));
    (excess <= lambda).then(|| {
        let value = (&sol.x * &problem.v).trace();
        (k, value)
    })
}

/// Problem 1 for a discrete plant by the dual search (module docs). `nominal` is the DLQR
/// design of `problem` ([`crate::lqr::lqr_for`]); the problem has no cross weight.
pub fn solve_dual(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &DualSettings,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    let run = Problem1Run::new((problem, nominal), lambda, settings.epsilon, Method::Dual);
    let mut notes = vec![format!(
        "{}: the optimum is the DLQR gain for Q + C'C/nu* (docs/discrete-time.md (a))",
        problem.time_domain.describe()
    )];
    let finish = |k: Mat,
                  nu: Option<f64>,
                  status: Status,
                  solves: usize,
                  iterations: usize,
                  notes: Vec<String>| {
        run.dual((&k, None), nu, status, (solves, iterations), notes)
    };
    let (ctc, range) = multiplier_range(problem, settings.range)?;
    let Some((scale, s_lo, s_hi)) = range else {
        notes.push(BLIND_ADVERSARY.to_string());
        return finish(nominal.k.clone(), None, Status::Converged, 0, 0, notes);
    };
    let r_hat = metrics::discrete_r_hat(problem, &nominal.p);
    let mut solves = 0usize;
    let eval = |s: f64, solves: &mut usize| {
        *solves += 1;
        evaluate_nu(problem, &ctc, &r_hat, &nominal.k, s)
    };
    let target = lambda.ln();
    let f = |p: &Point| p.excess.max(f64::MIN_POSITIVE).ln() - target;
    let tol = settings.tolerance;
    // When the budget stops the search: the feasible end `hi` of the bracket, else K*.
    let stop = |why, hi: Option<&Point>, solves, iterations, mut notes: Vec<String>| {
        let status = super::root::stopped_status(why, hi.is_some(), &mut notes);
        let (k, nu) = hi.map_or((nominal.k.clone(), None), |p| {
            (p.k.clone(), Some(p.s.exp()))
        });
        finish(k, nu, status, solves, iterations, notes)
    };

    // Bracket: lo has f >= 0 (too much excess, nu too small), hi has f <= 0.
    let first = eval(scale.ln(), &mut solves)?;
    let (lo, hi) = if f(&first) >= 0.0 {
        let mut lo = first;
        loop {
            if let Some(why) = settings.budget.interrupted() {
                return stop(why, None, solves, 0, notes);
            }
            if lo.s >= s_hi {
                return Err(DesignError::DualSearch(
                    DualSearchError::ExcessAboveLambda {
                        lambda,
                        nu_max: s_hi.exp(),
                    },
                ));
            }
            let p = eval((lo.s + 2.0).min(s_hi), &mut solves)?;
            if f(&p) <= 0.0 {
                break (lo, p);
            }
            lo = p;
        }
    } else {
        let mut hi = first;
        loop {
            if let Some(why) = settings.budget.interrupted() {
                return stop(why, Some(&hi), solves, 0, notes);
            }
            let next = if hi.s <= s_lo {
                None
            } else {
                eval((hi.s - 2.0).max(s_lo), &mut solves).ok()
            };
            match next {
                Some(p) if f(&p) >= 0.0 => break (p, hi),
                Some(p) => hi = p,
                None => {
                    // The constraint never binds in the range (module docs, saturation).
                    let nu = hi.s.exp();
                    if let Some(r) = inactive_optimum(problem, nominal, lambda, &ctc, &r_hat) {
                        let (k, x0_value) = r;
                        notes.push(format!(
                            "the performance constraint is inactive (the excess stays below \
                             lambda down to nu = {nu:.3e}): the nu = 0 gain, DLQR(A, B, C'C, 0), \
                             minimises tr(W V) over every stabilizing gain (min = tr(X_0 V) = \
                             {x0_value:.9e}) and is within budget"
                        ));
                        return finish(k, Some(0.0), Status::Converged, solves + 1, 0, notes);
                    }
                    // Weak duality: g(nu) = L(K_nu, nu) = tr(W V) - nu (lambda - excess) is a
                    // lower bound on the optimum, so the gap of K_nu is nu (lambda - excess).
                    let tr_wv = metrics::evaluate(problem, nominal, &hi.k, None)?.trace_wv;
                    let gap = nu * (lambda - hi.excess);
                    let status = if gap <= GAP_TOLERANCE * tr_wv {
                        Status::Converged
                    } else {
                        Status::ConstraintInactive
                    };
                    notes.push(format!(
                        "the performance constraint is inactive: the excess stays at {:.6e} < \
                         lambda = {lambda:e} down to nu = {nu:.3e}; the duality gap of that \
                         gain is nu (lambda - excess) = {gap:.3e} (weak duality; the nu = 0 \
                         problem DLQR(A, B, C'C, 0) has no usable solution)",
                        hi.excess
                    ));
                    return finish(hi.k, Some(nu), status, solves, 0, notes);
                }
            }
        }
    };

    // Brent's method on the bracket, as the continuous search's fallback.
    let (_, best, iterations, converged, why) = super::root::brent(
        (lo.s, lo),
        (hi.s, hi),
        &f,
        tol,
        (settings.max_iterations, &settings.budget),
        &mut |s| eval(s, &mut solves),
    )?;
    if let Some(why) = why {
        return stop(why, Some(&best), solves, iterations, notes);
    }
    let status = super::root::search_status(converged, iterations, best.excess, lambda, &mut notes);
    let nu = best.s.exp();
    finish(best.k, Some(nu), status, solves, iterations, notes)
}

/// Problem 1 for a discrete plant by the SDP of the module docs. `nominal` is the DLQR design
/// of `problem`; the problem has no cross weight. The front door is
/// [`super::trace_sdp::solve_budgeted`], which checks `lambda` and hands a discrete problem to
/// this function.
pub(super) fn solve_sdp(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &SdpDesignSettings,
    budget: &super::Budget,
) -> Result<DesignResult, DesignError> {
    let run = Problem1Run::new((problem, nominal), lambda, settings.epsilon, Method::Sdp);
    let (a, b, c, v) = (&problem.a, &problem.b, &problem.c, &problem.v);
    let build = || -> Result<(Model, crate::sdp::MatVar, crate::sdp::SymVar), DesignError> {
        let (mut model, x, s, z) = super::trace_sdp::variables(problem);
        let (xe, se, ze) = (x.expr(), s.expr(), z.expr());
        let ms = a * &se + b * &xe;
        let mst = ms.transpose();
        let s_minus_v = &se - v;
        model.psd(&MatExpr::block(&[
            &[Block::Expr(&s_minus_v), Block::Expr(&ms)],
            &[Block::Expr(&mst), Block::Expr(&se)],
        ]))?;
        super::trace_sdp::cost_lmi(&mut model, problem, nominal.cost + lambda, [&xe, &se, &ze])?;
        model.minimise((c * &se * &c.transpose()).trace())?;
        Ok((model, x, s))
    };
    let mut notes = vec![format!(
        "{}: the discrete SDP (Schur-complement LMI, docs/discrete-time.md (b))",
        problem.time_domain.describe()
    )];
    let feasible = |k: &Mat| super::trace_sdp::feasible_gain(problem, nominal, lambda, k);
    let fallback = (&nominal.k, feasible);
    let sol = super::trace_sdp::solve_gain(&settings.sdp, budget, build, fallback, &mut notes)?;
    let (k, total_iterations) = (sol.k.clone(), sol.iterations);
    let status = sol.stopped.map_or(Status::Converged, Status::from);
    let mut r = run.dual((&k, None), None, status, (0, total_iterations), notes)?;
    r.solver.primal_residual = Some(sol.primal_residual).filter(|v| v.is_finite());
    r.solver.dual_residual = Some(sol.dual_residual).filter(|v| v.is_finite());
    r.solver.riccati_solves = None;
    // The SDP's accuracy, not the root finder's, limits the slack: the continuous SDP's rule.
    if r.status == Status::NotCertified
        && r.constraint_slack >= -settings.slack_tolerance * (nominal.cost + lambda)
    {
        r.status = Status::Converged;
        r.notes.retain(|n| !n.starts_with("constraint violated"));
    }
    Ok(r)
}
