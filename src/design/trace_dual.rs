//! Problem 1 exactly, at Riccati speed: a scalar search over the dual multiplier (no SDP).
//!
//! **Derivation.** By Theorem 3, Problem 1 is the convex program (14) in `(X, S, Z)`, and
//! `K = K*` is a Slater point for every `lambda > 0`, so strong duality holds for its single
//! performance constraint. With `S_K` the solution of `(A+BK) S + S (A+BK)' + V = 0`,
//! `tr(W V) = tr(S_K C'C)` and `J_s(K) = tr(S_K (Q + K'RK))`. Dualising the performance
//! constraint with a multiplier `nu > 0` gives the Lagrangian over stabilizing `K`
//!
//! ```text
//! L(K, nu) = tr(S_K (C'C + nu Q + nu K'RK)) - nu (J* + lambda),
//! ```
//!
//! an LQ cost with state weight `C'C + nu Q` and input weight `nu R`, whose unique minimiser
//! is the LQR gain `K_nu = LQR(A, B, Q + C'C/nu, R)`. `J_s(K_nu)` decreases monotonically to
//! `J*` as `nu` grows, so the optimum of Problem 1 is `K_nu*` with `J_s(K_nu*) = J* + lambda`
//! (complementary slackness), and Problem 1 is solved by a 1-D root search over `nu`, each step
//! one CARE solve. **The observability-minimising gain of Problem 1 is an ordinary LQR gain that
//! penalises the adversary's outputs, `y'y / nu*`, on top of `x'Qx`.**
//!
//! The excess is computed without cancellation from Lemma 1's identity:
//! `(A+BK)'P~ + P~(A+BK) + K~'R K~ = 0`, `K~ = K - K*`, `tr((P - P*) V) = tr(P~ V)`.
//! The root finder is Brent's method on `s = ln nu` for `ln(excess(s)) - ln(lambda)`, which is
//! nearly linear in `s` (`excess ~ nu^-2` for large `nu`), after an automatic bracket search.

use super::{
    DesignError, DesignResult, DualSearchError, Method, Objective, SolverInfo, Status,
    check_positive,
};
use crate::Mat;
use crate::linalg::{self, LinalgError};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use std::time::Instant;

/// Settings of the dual search.
#[derive(Debug, Clone)]
pub struct DualSettings {
    /// Relative tolerance on `|excess - lambda| / lambda`.
    pub tolerance: f64,
    /// Maximum root-finding iterations (after bracketing).
    pub max_iterations: usize,
    /// The search range for `nu`, relative to the natural scale `||C'C|| / ||Q||`:
    /// `[scale / range, scale * range]`.
    pub range: f64,
    /// `epsilon` for reporting `tr(W_eps^-1 V^-1)` (optional).
    pub epsilon: Option<f64>,
}

impl Default for DualSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 100,
            range: 1e12,
            epsilon: None,
        }
    }
}

/// One evaluated multiplier.
#[derive(Debug, Clone)]
struct Point {
    nu: f64,
    k: Mat,
    excess: f64,
    /// The CARE solution `X_nu`, a warm start for nearby multipliers.
    x: Mat,
}

/// `K_nu = LQR(A, B, Q + C'C/nu, R)` in the paper's convention, and its excess `tr(P~ V)`.
///
/// `warm` is the CARE solution at another multiplier: `G = B R^-1 B'` does not depend on `nu`,
/// so its gain is stabilizing for every `nu` and Newton–Kleinman from it (a few Lyapunov
/// solves) replaces the sign-function iteration for small `n`; on any failure the cold solver
/// is used.
fn evaluate_nu(
    problem: &Problem,
    nominal: &Lqr,
    nu: f64,
    warm: Option<&Mat>,
) -> Result<Point, LinalgError> {
    let ctc = problem.c.transpose() * &problem.c;
    let qn = &problem.q + ctc / nu;
    let (a, b, r) = (&problem.a, &problem.b, &problem.r);
    // Above n ~ 160 a Lyapunov solve costs about two sign steps, so the cold solver wins.
    let warm = warm.filter(|_| problem.n() < 160);
    let sol = match warm.map(|x0| linalg::riccati::care_warm(a, b, &qn, r, x0)) {
        Some(Ok(sol)) => sol,
        _ => linalg::care(a, b, &qn, r)?,
    };
    let k = -sol.gain;
    let m = &problem.a + &problem.b * &k;
    let (excess, _) = metrics::lq_excess_of(&m, &k, &nominal.k, &problem.r, &problem.v)?;
    Ok(Point {
        nu,
        k,
        excess,
        x: sol.x,
    })
}

/// Solve Problem 1 by the dual search. `nominal` is the LQR design of `problem`.
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &DualSettings,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    let start = Instant::now();
    let mut solves = 0usize;
    let mut notes = Vec::new();
    let ctc = problem.c.transpose() * &problem.c;
    let cnorm = linalg::spectral_norm(&ctc);
    if cnorm == 0.0 {
        notes.push("C = 0: the adversary sees nothing and K* is optimal".to_string());
        return finish(
            problem,
            nominal,
            lambda,
            settings,
            nominal.k.clone(),
            None,
            Status::Converged,
            (0, 0, start),
            notes,
        );
    }
    let qnorm = linalg::spectral_norm(&problem.q);
    let scale = if qnorm > 0.0 { cnorm / qnorm } else { cnorm };
    let (s_lo, s_hi) = ((scale / settings.range).ln(), (scale * settings.range).ln());
    if !(s_lo.is_finite() && s_hi.is_finite() && s_lo < s_hi) {
        // Also guards the bracketing loops below, which step s by 2 until they pass s_hi.
        return Err(DesignError::DualSearch(DualSearchError::RangeNotFinite {
            lo: scale / settings.range,
            hi: scale * settings.range,
            scale,
            range: settings.range,
        }));
    }
    let target = lambda.ln();
    let f = |p: &Point| p.excess.max(f64::MIN_POSITIVE).ln() - target;
    // Warm starts: the CARE solution at the nearest multiplier evaluated so far.
    let mut seen: Vec<(f64, Mat)> = Vec::new();
    let mut eval = |s: f64, solves: &mut usize| -> Result<Point, LinalgError> {
        *solves += 1;
        let warm = seen
            .iter()
            .min_by(|x, y| (x.0 - s).abs().total_cmp(&(y.0 - s).abs()))
            .map(|(_, x)| x);
        let p = evaluate_nu(problem, nominal, s.exp(), warm)?;
        seen.push((s, p.x.clone()));
        Ok(p)
    };

    // Bracket: f decreasing in s; need f(a) >= 0 >= f(b).
    let s0 = scale.ln();
    let p0 = eval(s0, &mut solves)?;
    let (mut a, mut pa, mut b, mut pb);
    if f(&p0) > 0.0 {
        // Too much excess: increase nu.
        (a, pa) = (s0, p0);
        let mut s = s0;
        loop {
            s += 2.0;
            if s > s_hi {
                return Err(DesignError::DualSearch(
                    DualSearchError::ExcessAboveLambda {
                        lambda,
                        nu_max: s_hi.exp(),
                    },
                ));
            }
            let p = eval(s, &mut solves)?;
            if f(&p) <= 0.0 {
                (b, pb) = (s, p);
                break;
            }
            (a, pa) = (s, p);
        }
    } else {
        (b, pb) = (s0, p0);
        let mut s = s0;
        loop {
            s -= 2.0;
            let p = if s < s_lo {
                None
            } else {
                eval(s, &mut solves).ok()
            };
            match p {
                Some(p) if f(&p) >= 0.0 => {
                    (a, pa) = (s, p);
                    break;
                }
                Some(p) => {
                    (b, pb) = (s, p);
                }
                None => {
                    // Out of range (or the CARE became unsolvable): the constraint never binds.
                    notes.push(format!(
                        "the performance constraint is inactive in the search range: the \
                         excess reached only {:.6e} < lambda = {lambda:e} at nu = {:.3e}; the \
                         returned gain is that point (tr(W V) keeps decreasing as nu -> 0)",
                        pb.excess, pb.nu
                    ));
                    let k = pb.k.clone();
                    let nu = pb.nu;
                    return finish(
                        problem,
                        nominal,
                        lambda,
                        settings,
                        k,
                        Some(nu),
                        Status::ConstraintInactive,
                        (solves, 0, start),
                        notes,
                    );
                }
            }
        }
    }

    // Brent's method on [a, b] (f(a) >= 0 >= f(b)).
    let (mut fa, mut fb) = (f(&pa), f(&pb));
    if fa.abs() < fb.abs() {
        std::mem::swap(&mut a, &mut b);
        std::mem::swap(&mut fa, &mut fb);
        std::mem::swap(&mut pa, &mut pb);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut mflag = true;
    let mut iterations = 0;
    let tol = settings.tolerance;
    let mut best = pb.clone();
    let mut converged = fb.abs() <= tol;
    while !converged && iterations < settings.max_iterations {
        iterations += 1;
        let mut s = if fa != fc && fb != fc {
            a * fb * fc / ((fa - fb) * (fa - fc))
                + b * fa * fc / ((fb - fa) * (fb - fc))
                + c * fa * fb / ((fc - fa) * (fc - fb))
        } else {
            b - fb * (b - a) / (fb - fa)
        };
        let lo = ((3.0 * a + b) / 4.0).min(b);
        let hi = ((3.0 * a + b) / 4.0).max(b);
        let bisect = !(s > lo && s < hi)
            || (mflag && (s - b).abs() >= (b - c).abs() / 2.0)
            || (!mflag && (s - b).abs() >= (c - d).abs() / 2.0)
            || (mflag && (b - c).abs() < 1e-14)
            || (!mflag && (c - d).abs() < 1e-14);
        if bisect {
            s = (a + b) / 2.0;
        }
        mflag = bisect;
        let ps = eval(s, &mut solves)?;
        let fs = f(&ps);
        d = c;
        c = b;
        fc = fb;
        if fa * fs < 0.0 {
            b = s;
            fb = fs;
            pb = ps;
        } else {
            a = s;
            fa = fs;
            pa = ps;
        }
        if fa.abs() < fb.abs() {
            std::mem::swap(&mut a, &mut b);
            std::mem::swap(&mut fa, &mut fb);
            std::mem::swap(&mut pa, &mut pb);
        }
        best = pb.clone();
        converged = fb.abs() <= tol || (a - b).abs() <= 1e-15 * b.abs().max(1.0);
    }
    let status = if converged {
        Status::Converged
    } else {
        notes.push(format!(
            "dual search stopped after {iterations} iterations with |excess/lambda - 1| = {:.2e}",
            (best.excess / lambda - 1.0).abs()
        ));
        Status::MaxIterations
    };
    finish(
        problem,
        nominal,
        lambda,
        settings,
        best.k,
        Some(best.nu),
        status,
        (solves, iterations, start),
        notes,
    )
}

#[allow(clippy::too_many_arguments)]
fn finish(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &DualSettings,
    k: Mat,
    nu: Option<f64>,
    mut status: Status,
    (solves, iterations, start): (usize, usize, Instant),
    mut notes: Vec<String>,
) -> Result<DesignResult, DesignError> {
    let m = metrics::evaluate(problem, nominal, &k, settings.epsilon)?;
    let slack = lambda - m.lq_excess;
    if status == Status::Converged && slack < -1e-7 * lambda.max(nominal.cost * 1e-12) {
        status = Status::NotCertified;
        notes.push(format!("constraint violated: slack {slack:.3e}"));
    }
    Ok(DesignResult {
        objective: Objective::Trace,
        method: Method::Dual,
        lambda,
        status,
        constraint_slack: slack,
        dual_multiplier: nu,
        solver: SolverInfo {
            iterations,
            primal_residual: None,
            dual_residual: None,
            solve_seconds: start.elapsed().as_secs_f64(),
            riccati_solves: Some(solves + 1),
        },
        metrics: m,
        history: None,
        notes,
    })
}
