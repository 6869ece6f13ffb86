//! Problem 2 for a discrete-time plant by a feasible log-barrier quasi-Newton method on `K`
//! (issue 16; the discrete twin of [`super::gradient`], simpler: dense BFGS, for the small and
//! medium `m x n` gains of sampled problems).
//!
//! **Formulation.** Over Schur-stabilizing `K` (`M = A + BK`, spectral radius below 1), with
//! `W_eps = M'W_eps M + C'C + eps I` and `T(K) = tr(W_eps^-1 V^-1)`, the excess
//! `E(K) = tr((P - P*) V)` from identity (I2) of `docs/discrete-time.md`
//! (`P~ = M'P~M + K~'(R + B'P*B)K~`, `E = tr(P~ V)`), and `g = lambda - E > 0`, minimise
//!
//! ```text
//! phi_mu(K) = -ln T(K) - mu ln(g(K) / lambda),      mu = mu_0, mu_0 / 10, ..., mu_final,
//! ```
//!
//! for each `mu` from the previous minimiser, starting at `K*`, by BFGS on the inverse Hessian
//! (kept across stages; a stage ends after [`GradientSettings::stall_iterations`] steps that
//! change `phi` by less than [`GradientSettings::stall_tolerance`], relative, or after
//! [`GradientSettings::stage_iterations`]) with a backtracking (Armijo) line search that rejects every trial that is not Schur stable,
//! whose `W_eps` is not positive definite or whose excess is at least `lambda`. So every iterate
//! is Schur stable and strictly feasible, and `T` of the result is at least `T(K*)` (the start;
//! the result is the best feasible iterate).
//!
//! **Gradients, by adjoint Stein equations** (two solves besides those that evaluate `T`, `E`;
//! all on one Schur form of `M`, [`linalg::SteinSolver::pair`]):
//!
//! - `dW = M'dW M + dM'WM + M'W dM` with `dM = B dK`, and `dT = -tr(Y dW)`,
//!   `Y = W^-1 V^-1 W^-1`. With `L = M L M' + Y` (the adjoint equation),
//!   `tr(Y dW) = tr(L (dM'WM + M'W dM)) = 2 tr(L M'W B dK)`, so `grad_K T = -2 B'W M L`;
//! - `J(K) = tr(P V)`, `P = M'PM + Q + K'RK`, and with `S = M S M' + V`,
//!   `dJ = 2 tr(S (M'P B + K'R) dK)`, so `grad_K E = grad_K J = 2 (B'P M + R K) S`.
//!
//! `tests/discrete_problem2.rs` checks both against central finite differences.
//!
//! **Stopping.** With `nu = max(0, <grad ln T, grad E> / ||grad E||^2)` and the KKT measure
//! `||grad ln T - nu grad E||_F max(||K||_F, ||K*||_F)` (as in [`super::gradient`]), the result is
//! [`Status::Converged`] when the measure is at most the tolerance, or at most 1000x the
//! tolerance after a stall of the last barrier stage (the rule of [`super::gradient`]); otherwise
//! [`Status::MaxIterations`] (iteration budget spent) or [`Status::Stalled`]. A converged result
//! is a KKT point (a local optimum of a nonconvex problem), not a certified global optimum.

use super::gradient::GradientSettings;
use super::{DesignError, DesignResult, Method, SolverInfo, Status};
use crate::Mat;
use crate::linalg::{self, SteinSolver};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use std::time::Instant;

/// `T`, `E` and their gradients at one gain.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `T(K) = tr(W_eps^-1 V^-1)`.
    pub t: f64,
    /// `E(K) = tr((P - P*) V)`.
    pub excess: f64,
    /// `grad_K T` (m x n).
    pub grad_t: Mat,
    /// `grad_K E` (m x n).
    pub grad_excess: Mat,
}

/// Evaluate `T`, `E` and their gradients (module docs) at `k`; `None` when `A + BK` is not
/// Schur stable, a Stein solve fails or `W_eps` is not positive definite. `problem` has no cross
/// weight (see [`crate::model::Problem::without_cross_term`]); `nominal` is its DLQR design.
pub fn evaluate(problem: &Problem, nominal: &Lqr, k: &Mat, epsilon: f64) -> Option<Evaluation> {
    let (a, b, v) = (&problem.a, &problem.b, &problem.v);
    let m = a + b * k;
    let (fwd, adj) = SteinSolver::pair(&m).ok()?;
    if !fwd.is_schur_stable() {
        return None;
    }
    let n = problem.n();
    let we = adj
        .solve(&(problem.c.transpose() * &problem.c + Mat::identity(n, n) * epsilon))
        .ok()?;
    let w = linalg::symmetrize(&we.x);
    let winv = linalg::psd::spd_inverse(&w)?;
    let vinv = linalg::psd::spd_inverse(v)?;
    let t = (&winv * &vinv).trace();
    let y = linalg::symmetrize(&(&winv * &vinv * &winv));
    let l = fwd.solve(&y).ok()?.x;
    let grad_t = (b.transpose() * &w * &m * &l) * -2.0;
    let r_hat = metrics::discrete_r_hat(problem, &nominal.p);
    let pt = adj
        .solve(&metrics::lemma1_rhs(k, &nominal.k, &r_hat))
        .ok()?;
    let excess = (&pt.x * v).trace();
    let p = adj
        .solve(&metrics::stage_weight(k, &problem.q, &problem.r, None))
        .ok()?
        .x;
    let s = fwd.solve(v).ok()?.x;
    let grad_excess = (b.transpose() * &p * &m + &problem.r * k) * &s * 2.0;
    (t.is_finite() && excess.is_finite()).then_some(Evaluation {
        t,
        excess,
        grad_t,
        grad_excess,
    })
}

/// The barrier function and its gradient; `None` outside the feasible set.
fn barrier(
    problem: &Problem,
    nominal: &Lqr,
    k: &Mat,
    lambda: f64,
    mu: f64,
    epsilon: f64,
) -> Option<(f64, Mat, Evaluation)> {
    let e = evaluate(problem, nominal, k, epsilon)?;
    let g = lambda - e.excess;
    if !(g > 0.0 && e.t > 0.0) {
        return None;
    }
    let phi = -e.t.ln() - mu * (g / lambda).ln();
    let grad = &e.grad_t * (-1.0 / e.t) + &e.grad_excess * (mu / g);
    Some((phi, grad, e))
}

/// The KKT measure of the module docs and the multiplier estimate.
fn kkt(e: &Evaluation, k: &Mat, k_star: &Mat) -> (f64, f64) {
    let gl = &e.grad_t / e.t;
    let ge = &e.grad_excess;
    let nu = (gl.dot(ge) / ge.dot(ge)).max(0.0);
    let nu = if nu.is_finite() { nu } else { 0.0 };
    ((&gl - ge * nu).norm() * k.norm().max(k_star.norm()), nu)
}

/// Problem 2 for a discrete plant (module docs). `nominal` is the DLQR design of `problem`; the
/// problem has no cross weight. The front door is [`super::gradient::solve`], which checks
/// `lambda` and `epsilon` and hands a discrete problem to this function.
pub(super) fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &GradientSettings,
) -> Result<DesignResult, DesignError> {
    let start = Instant::now();
    let eps = settings.epsilon;
    let (rows, cols) = (problem.m(), problem.n());
    let dim = rows * cols;
    let mut k = nominal.k.clone();
    let mut mu = settings.mu_initial;
    let Some((mut phi, mut grad, mut ev)) = barrier(problem, nominal, &k, lambda, mu, eps) else {
        return Err(DesignError::NominalGramian);
    };
    let mut best = (ev.t, k.clone(), ev.clone());
    let mut iterations = 0usize;
    let mut budget_spent = false;
    // Set when the time limit or the cancellation flag stopped the run.
    let mut stopped: Option<crate::cancel::Interrupt> = None;
    let budget = crate::cancel::Budget::new(settings.cancel.clone(), None, settings.time_limit);
    // Whether the last stage ended by a stall (not by its iteration cap).
    let mut stalled = false;
    let mut notes = vec![format!(
        "{}: feasible log-barrier BFGS on K with adjoint-Stein gradients \
         (src/design/discrete_gradient.rs)",
        problem.time_domain.describe()
    )];
    // The inverse-Hessian model is kept across barrier stages (the barrier term changes little).
    let mut h = Mat::identity(dim, dim) / grad.norm().max(1.0);
    'stages: loop {
        let mut stage_iterations = 0usize;
        let mut small_changes = 0usize;
        let mut fresh = false;
        loop {
            if iterations >= settings.max_iterations {
                budget_spent = true;
                break 'stages;
            }
            if let Some(why) = budget.interrupted() {
                stopped = Some(why);
                break 'stages;
            }
            let gv = Mat::from_column_slice(dim, 1, grad.as_slice());
            let mut p = -(&h * &gv);
            if p.dot(&gv) >= 0.0 {
                h = Mat::identity(dim, dim) / grad.norm().max(1.0);
                p = -&gv / grad.norm().max(1.0);
            }
            let slope = p.dot(&gv);
            let dk = Mat::from_column_slice(rows, cols, p.as_slice());
            let mut step = 1.0;
            let mut accepted = None;
            while step > 1e-14 {
                let kt = &k + &dk * step;
                if let Some((pt, gt, et)) = barrier(problem, nominal, &kt, lambda, mu, eps)
                    && pt <= phi + 1e-4 * step * slope
                {
                    accepted = Some((kt, pt, gt, et));
                    break;
                }
                step *= 0.5;
            }
            iterations += 1;
            stage_iterations += 1;
            let Some((kn, pn, gn, en)) = accepted else {
                if !fresh {
                    // Restart the quasi-Newton model once before calling the stage stalled.
                    h = Mat::identity(dim, dim) / grad.norm().max(1.0);
                    fresh = true;
                    continue;
                }
                stalled = true;
                break; // no descent even along the gradient: the stage has stalled
            };
            fresh = false;
            let s = Mat::from_column_slice(dim, 1, (&kn - &k).as_slice());
            let y = Mat::from_column_slice(dim, 1, (&gn - &grad).as_slice());
            let sy = s.dot(&y);
            let change = (phi - pn).abs() / phi.abs().max(1.0);
            (k, phi, grad, ev) = (kn, pn, gn, en);
            if ev.t > best.0 {
                best = (ev.t, k.clone(), ev.clone());
            }
            if sy > 1e-16 * s.norm() * y.norm() {
                // BFGS update of the inverse Hessian.
                let rho = 1.0 / sy;
                let hy = &h * &y;
                let yhy = y.dot(&hy);
                h += (&s * s.transpose()) * (rho * (1.0 + rho * yhy))
                    - (&hy * s.transpose() + &s * hy.transpose()) * rho;
            }
            small_changes = if change <= settings.stall_tolerance {
                small_changes + 1
            } else {
                0
            };
            if small_changes >= settings.stall_iterations {
                stalled = true;
                break;
            }
            if stage_iterations >= settings.stage_iterations {
                stalled = false;
                break;
            }
        }
        if mu <= settings.mu_final {
            break;
        }
        mu = (mu * settings.mu_decrease).max(settings.mu_final);
        match barrier(problem, nominal, &k, lambda, mu, eps) {
            Some((p0, g0, _)) => (phi, grad) = (p0, g0),
            None => break,
        }
    }
    let (t_best, k_best, e_best) = best;
    let (measure, nu) = kkt(&e_best, &k_best, &nominal.k);
    // The rule of the continuous gradient method: below the tolerance, or below 1000x the
    // tolerance after a stall of the last stage.
    let status = if let Some(why) = stopped {
        super::stopped_status(why, &mut notes, "returning the best feasible iterate")
    } else if measure <= settings.tolerance || (stalled && measure <= 1e3 * settings.tolerance) {
        Status::Converged
    } else if budget_spent {
        Status::MaxIterations
    } else {
        Status::Stalled
    };
    notes.push(format!(
        "KKT stationarity {measure:.2e} (tolerance {:.0e}), multiplier estimate {nu:.3e}, \
         T = {t_best:.9e}, T(K*) = {:.9e}",
        settings.tolerance,
        evaluate(problem, nominal, &nominal.k, eps).map_or(f64::NAN, |e| e.t)
    ));
    let m = metrics::evaluate(problem, nominal, &k_best, Some(eps))?;
    let solver = SolverInfo::iterative(iterations, start.elapsed().as_secs_f64());
    let method = Method::Gradient;
    Ok(DesignResult::problem2(
        method, lambda, status, m, solver, None, notes,
    ))
}
