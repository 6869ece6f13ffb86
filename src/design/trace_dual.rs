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
//! `(A+BK)'P~ + P~(A+BK) + K~'R K~ = 0`, `K~ = K - K*`, `tr((P - P*) V) = tr(P~ V)`, in its dual
//! form `E = tr(K~'R K~ S)` with `(A+BK) S + S (A+BK)' + V = 0`.
//!
//! **Root finder.** `f(s) = ln(excess(s)) - ln(lambda)` on `s = ln nu` is nearly linear
//! (`excess ~ nu^-2` for large `nu`), so Newton steps on `s` converge in a few evaluations. The
//! derivative is exact and cheap: differentiating the CARE `A'X + XA - XGX + Q + C'C/nu = 0`
//! (`G = B R^-1 B'`) gives `dX/dnu = -W/nu^2` with `W` the observability Gramian of
//! `(A+BK_nu, C)`, and with `B'P~ + R K~ = -B'W/nu` (from `P_K = X - W/nu`)
//!
//! ```text
//! d excess / d nu = -(2 / nu^3) tr(S W G W),
//! ```
//!
//! one extra Lyapunov solve (`W`) on the factorisation of the closed loop that `S` already uses
//! ([`LyapunovSolver::pair`]). So is the second derivative: with `Y` the solution of
//! `(A+BK)'Y + Y(A+BK) + WGW = 0` (one more solve on the same factorisation), `dW/dnu = 2Y/nu^2`
//! and, by the adjoint identity `tr(L^-1(H) Z) = tr(H L*^-1(Z))`, `d tr(SWGW)/dnu =
//! 6 tr(G W S Y)/nu^2`, so that
//!
//! ```text
//! f'' = -2 f' - f'^2 - 12 tr(G W S Y) / (nu^3 excess),   d^2X/ds^2 = W/nu - 2Y/nu^2
//! ```
//!
//! (checked against central differences in the unit tests). The step is the root of the local
//! quadratic model `f + f' ds + f'' ds^2 / 2` (third-order convergence: at n = 1000 the search
//! evaluates three multipliers where Newton's steps took four), safeguarded by the bracket
//! (bisection when a step leaves it or `|f|` does not halve; at most [`MAX_BRACKETING_STEP`] in `s`
//! before a bracket exists), and Brent's method on the bracket is the fallback when the
//! derivative is unusable. A CARE is warm-started by Newton–Kleinman with the Benner–Byers exact
//! line search ([`linalg::riccati::care_warm`]) from the nearest multiplier evaluated so far:
//! below `n =` [`linalg::lyapunov::SIGN_MIN_N`] (where a Lyapunov solve is cheap) from its
//! solution `X` (`G` does not depend on `nu`, so it is stabilizing for every `nu`), at any `n`
//! within [`WARM_START_RADIUS`] in `s` from the second-order prediction
//! `X + X' ds + X'' ds^2 / 2`, whose first Newton step runs on the nearby closed loop's Schur form
//! by defect correction ([`linalg::riccati::care_warm_near`]: two solves instead of a Schur
//! decomposition). Farther away a Newton–Kleinman step gains too little against the cold solver.
//! Any failure of a warm start falls back to the plain `X`, then to the cold solver. The answer's
//! metrics reuse the factorisation of its closed loop that its CARE kept
//! ([`metrics::evaluate_factorised`]).

use super::root::{BLIND_ADVERSARY, Problem1Run, multiplier_range};
use super::{DesignError, DesignResult, DualSearchError, Method, Status, check_positive};
use crate::Mat;
use crate::linalg::dense::matmul;
use crate::linalg::riccati::FactorisedClosedLoop;
use crate::linalg::{self, LinalgError, LyapunovSolver};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use std::sync::Arc;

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
    /// Deadline and cancellation, checked before every Riccati solve; when they stop the search
    /// the feasible end of the bracket (or `K*`) is returned ([`super::root::stopped_status`]).
    pub budget: crate::cancel::Budget,
}

impl Default for DualSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 100,
            range: 1e12,
            epsilon: None,
            budget: crate::cancel::Budget::default(),
        }
    }
}

/// Largest Newton step in `s = ln nu` while no bracket of the root is known.
pub const MAX_BRACKETING_STEP: f64 = 4.0;

/// Distance in `s = ln nu` within which a CARE is warm-started from the second-order prediction
/// at any `n` (module docs; measured at n = 1000 with the first-order prediction: from
/// `ds ~ 0.05` Newton–Kleinman took longer than the cold sign-function solver).
pub const WARM_START_RADIUS: f64 = 0.01;

/// `|ln(excess / lambda)|` below which the last Newton step may be taken on the gain to first
/// order (see [`solve`]).
const FIRST_ORDER_FINISH: f64 = 1e-6;

/// Newton iterations before the search falls back to Brent's method on the bracket.
const MAX_NEWTON_ITERATIONS: usize = 30;

/// One evaluated multiplier.
#[derive(Debug, Clone)]
struct Point {
    /// `s = ln nu`.
    s: f64,
    nu: f64,
    k: Mat,
    excess: f64,
    /// `d ln(excess) / d ln(nu)` (negative; NaN if it could not be formed).
    dln: f64,
    /// `d^2 ln(excess) / d ln(nu)^2` (NaN if it could not be formed).
    d2ln: f64,
    /// The CARE solution `X_nu`, a warm start for nearby multipliers.
    x: Mat,
    /// `dX/ds = -W/nu` (the first-order term of the warm-start predictor).
    dxds: Mat,
    /// `d^2X/ds^2 = W/nu - 2 Y/nu^2` (the second-order term; `None` at a point that meets the
    /// tolerance, where no step follows).
    d2xds2: Option<Mat>,
    /// The factorised closed loop `A + BK` (reused by the final metrics when this point is the
    /// answer).
    closed_loop: FactorisedClosedLoop,
}

/// The data shared by every evaluation.
struct Data<'a> {
    problem: &'a Problem,
    nominal: &'a Lqr,
    ctc: Mat,
    r_inv: Mat,
    /// `ln lambda`.
    target: f64,
    /// [`DualSettings::tolerance`].
    tolerance: f64,
}

/// `K_nu = LQR(A, B, Q + C'C/nu, R)` in the paper's convention, its excess `tr(K~'R K~ S)` and
/// `d ln(excess) / d ln(nu)` (module docs): one CARE and two Lyapunov solves on one factorised
/// closed loop.
///
/// `warm`: initial guesses for Newton–Kleinman, tried in order (module docs); when every one
/// fails (or there is none) the cold solver is used.
fn evaluate_nu(
    d: &Data,
    s: f64,
    warm: &[(Mat, Option<&FactorisedClosedLoop>)],
) -> Result<Point, LinalgError> {
    let problem = d.problem;
    let nu = s.exp();
    let qn = &problem.q + &d.ctc / nu;
    let (a, b, r) = (&problem.a, &problem.b, &problem.r);
    let sol = match warm.iter().find_map(|(x0, near)| match near {
        Some(near) => linalg::riccati::care_warm_near((a, b, &qn, r), x0, near).ok(),
        None => linalg::riccati::care_warm(a, b, &qn, r, x0).ok(),
    }) {
        Some(sol) => sol,
        None => linalg::care(a, b, &qn, r)?,
    };
    let k = -sol.gain;
    // The CARE's own factorisation of the closed loop where it kept one (large n).
    let closed_loop = match sol.closed_loop {
        Some(cl) => cl,
        None => {
            let m = metrics::closed_loop(a, b, &k);
            let (fwd, adj) = LyapunovSolver::pair(&m)?;
            FactorisedClosedLoop {
                m,
                forward: Arc::new(fwd),
                adjoint: Arc::new(adj),
            }
        }
    };
    let (fwd, adj) = (&closed_loop.forward, &closed_loop.adjoint);
    // S: M S + S M' + V = 0 (the excess); W: M'W + WM + C'C = 0 (its derivative).
    // Unverified solves: the answer's metrics are recomputed with residuals.
    let sg = fwd.solve_unverified(&problem.v)?;
    let w = adj.solve_unverified(&d.ctc)?;
    let kt = &k - &d.nominal.k;
    let excess = (r * &kt).dot(&matmul(&kt, &sg));
    // tr(S W G W) = tr(R^-1 (B'W) S (W B)).
    let wb = matmul(&w, b);
    let bwswb = matmul(&wb.transpose(), &matmul(&sg, &wb));
    let tswgw = d.r_inv.dot(&bwswb);
    let dln = -2.0 * tswgw / (nu * nu * excess);
    // The second derivative (module docs): Y: M'Y + YM + WGW = 0, U = tr(G W S Y); not needed
    // where the tolerance is met (no step follows).
    let (d2ln, d2xds2) = if (excess.max(f64::MIN_POSITIVE).ln() - d.target).abs() > d.tolerance {
        let wgw = linalg::symmetrize(&matmul(&matmul(&wb, &d.r_inv), &wb.transpose()));
        let y = adj.solve_unverified(&wgw)?;
        let u = d
            .r_inv
            .dot(&matmul(&wb.transpose(), &matmul(&sg, &matmul(&y, b))));
        let d2ln = -2.0 * dln - dln * dln - 12.0 * u / (nu * nu * nu * excess);
        (d2ln, Some(&w / nu - y * (2.0 / (nu * nu))))
    } else {
        (f64::NAN, None)
    };
    Ok(Point {
        s,
        nu,
        k,
        excess,
        dln: if dln.is_finite() && dln < 0.0 {
            dln
        } else {
            f64::NAN
        },
        d2ln: if d2ln.is_finite() { d2ln } else { f64::NAN },
        x: sol.x,
        d2xds2,
        dxds: w / -nu,
        closed_loop,
    })
}

/// The step `ds` to the root of the local model of `f` at `p` (`f(p) = fc`): of the quadratic
/// `fc + f' ds + f'' ds^2 / 2` when `f''` is known and the model has a real root (the root of
/// smaller modulus, in the cancellation-free form), else Halley's step when its correction is
/// positive, else Newton's `-fc / f'`. Third-order convergence against Newton's second order:
/// at n = 1000 one CARE fewer per search.
fn model_step(p: &Point, fc: f64) -> f64 {
    let (d1, d2) = (p.dln, p.d2ln);
    let newton = -fc / d1;
    if !d2.is_finite() || !newton.is_finite() {
        return newton;
    }
    let disc = d1 * d1 - 2.0 * fc * d2;
    if disc >= 0.0 {
        let q = d1 + d1.signum() * disc.sqrt();
        let ds = -2.0 * fc / q;
        if ds.is_finite() {
            return ds;
        }
    }
    let halley = 1.0 - 0.5 * fc * d2 / (d1 * d1);
    if halley > 0.5 {
        newton / halley
    } else {
        newton
    }
}

/// Solve Problem 1 by the dual search. `nominal` is the LQR design of `problem`.
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &DualSettings,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    let run = Problem1Run::new((problem, nominal), lambda, settings.epsilon, Method::Dual);
    let mut solves = 0usize;
    let mut notes = Vec::new();
    // The Riccati solves count the nominal one.
    let finish =
        |k: (&Mat, Option<&FactorisedClosedLoop>),
         nu,
         status,
         (solves, iterations): (usize, usize),
         notes| { run.dual(k, nu, status, (solves + 1, iterations), notes) };
    let (ctc, range) = multiplier_range(problem, settings.range)?;
    let Some((scale, s_lo, s_hi)) = range else {
        notes.push(BLIND_ADVERSARY.to_string());
        return finish((&nominal.k, None), None, Status::Converged, (0, 0), notes);
    };
    let r_inv = linalg::psd::spd_inverse(&problem.r).ok_or(LinalgError::Singular { what: "R" })?;
    let target = lambda.ln();
    let data = Data {
        problem,
        nominal,
        ctc,
        r_inv,
        target,
        tolerance: settings.tolerance,
    };
    let f = |p: &Point| p.excess.max(f64::MIN_POSITIVE).ln() - target;
    let small_n = problem.n() < linalg::lyapunov::SIGN_MIN_N;
    // Warm starts from the nearest multiplier evaluated so far.
    let mut seen: Vec<Point> = Vec::new();
    let mut eval = |s: f64, solves: &mut usize| -> Result<Point, LinalgError> {
        *solves += 1;
        let mut warm = Vec::new();
        if let Some(p0) = seen
            .iter()
            .min_by(|x, y| (x.s - s).abs().total_cmp(&(y.s - s).abs()))
        {
            let ds = s - p0.s;
            if ds.abs() <= WARM_START_RADIUS {
                let mut predicted = &p0.x + &p0.dxds * ds;
                if let Some(d2) = &p0.d2xds2 {
                    predicted += d2 * (0.5 * ds * ds);
                }
                // Its first Newton step on the nearby closed loop's Schur form, where a solve
                // on it is cheap against a factorisation (Bartels–Stewart).
                let near = &p0.closed_loop;
                let cheap =
                    near.adjoint.method() == linalg::lyapunov::LyapunovMethod::BartelsStewart;
                warm.push((linalg::symmetrize(&predicted), cheap.then_some(near)));
            }
            if small_n {
                warm.push((p0.x.clone(), None));
            }
        }
        let p = evaluate_nu(&data, s, &warm)?;
        seen.push(p.clone());
        Ok(p)
    };
    // The constraint never binds in the range: the bottom point, with a note.
    let inactive = |pb: &Point, solves, iterations, mut notes: Vec<String>| {
        notes.push(format!(
            "the performance constraint is inactive in the search range: the excess reached \
             only {:.6e} < lambda = {lambda:e} at nu = {:.3e}; the returned gain is that point \
             (tr(W V) keeps decreasing as nu -> 0)",
            pb.excess, pb.nu
        ));
        let status = Status::ConstraintInactive;
        let k = (&pb.k, Some(&pb.closed_loop));
        finish(k, Some(pb.nu), status, (solves, iterations), notes)
    };

    // Safeguarded Newton on s. f decreases in s: `lo` has f >= 0 (s below the root), `hi` f <= 0.
    let tol = settings.tolerance;
    let mut cur = eval(scale.ln(), &mut solves)?;
    let (mut lo, mut hi): (Option<Point>, Option<Point>) = (None, None);
    let mut iterations = 0;
    let mut prev_f = f64::INFINITY;
    let mut converged = false;
    loop {
        let fc = f(&cur);
        if fc.abs() <= tol {
            converged = true;
            break;
        }
        if let Some(why) = settings.budget.interrupted() {
            // The feasible point closest to the root (smallest s with excess <= lambda), else K*.
            let feasible = [&lo, &hi, &Some(cur.clone())]
                .into_iter()
                .flatten()
                .filter(|p| f(p) <= 0.0)
                .min_by(|x, y| x.s.total_cmp(&y.s))
                .cloned();
            let status = super::root::stopped_status(why, feasible.is_some(), &mut notes);
            let k = feasible
                .as_ref()
                .map_or((&nominal.k, None), |p| (&p.k, Some(&p.closed_loop)));
            let nu = feasible.as_ref().map(|p| p.nu);
            return finish(k, nu, status, (solves, iterations), notes);
        }
        // Close to the root the last Newton step is taken on the gain to first order,
        // `K + (dK/ds) ds` with `dK/ds = -R^-1 B' dX/ds`, when the quadratic remainder
        // `|f''| ds^2 / 2` (f'' from the last two derivatives) is far below the tolerance.
        let prev = [&lo, &hi]
            .into_iter()
            .flatten()
            .filter(|p| p.s != cur.s && p.dln.is_finite())
            .min_by(|x, y| (x.s - cur.s).abs().total_cmp(&(y.s - cur.s).abs()));
        if let Some(p) = prev
            && fc.abs() <= FIRST_ORDER_FINISH
            && cur.dln.is_finite()
        {
            let ds = model_step(&cur, fc);
            let curvature = if cur.d2ln.is_finite() {
                cur.d2ln
            } else {
                (cur.dln - p.dln) / (cur.s - p.s)
            };
            let remainder = 0.5 * curvature.abs() * ds * ds;
            if remainder.is_finite() && remainder <= 0.01 * tol {
                let dk = -(&data.r_inv * (problem.b.transpose() * &cur.dxds));
                cur.k += dk * ds;
                cur.s += ds;
                cur.nu = cur.s.exp();
                cur.excess *= fc.exp().recip();
                notes.push(format!(
                    "last Newton step (ds = {ds:.2e}) taken on the gain to first order (predicted \
                     remainder {remainder:.1e} in ln(excess))"
                ));
                converged = true;
                break;
            }
        }
        if fc > 0.0 {
            if lo.as_ref().is_none_or(|p| cur.s > p.s) {
                lo = Some(cur.clone());
            }
        } else if hi.as_ref().is_none_or(|p| cur.s < p.s) {
            hi = Some(cur.clone());
        }
        if let (Some(l), Some(h)) = (&lo, &hi)
            && (h.s - l.s).abs() <= 1e-15 * h.s.abs().max(1.0)
        {
            cur = if f(l).abs() < f(h).abs() {
                l.clone()
            } else {
                h.clone()
            };
            converged = true;
            break;
        }
        if iterations >= MAX_NEWTON_ITERATIONS.min(settings.max_iterations) {
            break;
        }
        iterations += 1;
        let step = model_step(&cur, fc);
        let newton = cur.s + step;
        let s_new = match (&lo, &hi) {
            (Some(l), Some(h)) => {
                let inside = newton > l.s && newton < h.s;
                // Bisect when Newton leaves the bracket or |f| did not halve.
                if step.is_finite() && inside && fc.abs() <= 0.5 * prev_f {
                    newton
                } else if !cur.dln.is_finite() {
                    break; // derivative unusable: Brent below
                } else {
                    0.5 * (l.s + h.s)
                }
            }
            (Some(_), None) => {
                // Too much excess: increase nu.
                if cur.s >= s_hi {
                    return Err(DesignError::DualSearch(
                        DualSearchError::ExcessAboveLambda {
                            lambda,
                            nu_max: s_hi.exp(),
                        },
                    ));
                }
                let st = if step.is_finite() && step > 0.0 {
                    step.min(MAX_BRACKETING_STEP)
                } else {
                    2.0
                };
                (cur.s + st).min(s_hi)
            }
            _ => {
                // (None, Some): excess below lambda: decrease nu (the constraint may never bind).
                let st = if step.is_finite() && step < 0.0 {
                    step.max(-MAX_BRACKETING_STEP)
                } else {
                    -2.0
                };
                if cur.s <= s_lo {
                    return inactive(&cur, solves, iterations, notes);
                }
                (cur.s + st).max(s_lo)
            }
        };
        prev_f = fc.abs();
        match eval(s_new, &mut solves) {
            Ok(p) => cur = p,
            Err(_) if lo.is_none() => {
                // The CARE became unsolvable toward nu -> 0: the constraint never binds.
                return inactive(&cur, solves, iterations, notes);
            }
            Err(e) => return Err(e.into()),
        }
    }
    let mut best = cur;
    if !converged {
        if let (Some(pa), Some(pb)) = (lo, hi) {
            // Fallback: Brent's method on the bracket.
            notes.push(format!(
                "dual search: Newton on ln nu did not converge in {iterations} steps; Brent's \
                 method on the bracket"
            ));
            let (pa, pb) = ((pa.s, pa), (pb.s, pb));
            let limits = (settings.max_iterations, &settings.budget);
            let (_, b, its, ok, why) =
                super::root::brent(pa, pb, &f, tol, limits, &mut |s| eval(s, &mut solves))?;
            iterations += its;
            if let Some(why) = why {
                let status = super::root::stopped_status(why, true, &mut notes);
                let k = (&b.k, Some(&b.closed_loop));
                return finish(k, Some(b.nu), status, (solves, iterations), notes);
            }
            best = b;
            converged = ok;
        } else {
            // The iteration limit came before a bracket of the root: the last point is
            // returned as not converged (its excess may exceed lambda; `finish` reports it).
            notes.push(format!(
                "dual search: no bracket of the multiplier after {iterations} Newton steps \
                 (the iteration limit)"
            ));
        }
    }
    let status = super::root::search_status(converged, iterations, best.excess, lambda, &mut notes);
    let k = (&best.k, Some(&best.closed_loop));
    finish(k, Some(best.nu), status, (solves, iterations), notes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The exact derivatives of a point (module docs) against central differences of the
    /// evaluations at `s +- h`: `d ln E / ds`, `d^2 ln E / ds^2`, `dX/ds`, `d^2X/ds^2`.
    #[test]
    fn derivatives_match_central_differences() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (n, m, p) = (7, 3, 2);
        let mut randn = |r, c| {
            Mat::from_fn(r, c, |_, _| {
                rng.sample::<f64, _>(rand_distr::StandardNormal)
            })
        };
        let a = randn(n, n) / (n as f64).sqrt();
        let b = randn(n, m);
        let c = randn(p, n);
        let eye = |k| Mat::identity(k, k);
        let problem =
            Problem::new(None, a, b, c, eye(n), eye(m), eye(n), Default::default()).unwrap();
        let nominal = crate::lqr::lqr_for(&problem).unwrap();
        let ctc = problem.c.transpose() * &problem.c;
        let data = Data {
            problem: &problem,
            nominal: &nominal,
            ctc,
            r_inv: eye(m),
            // A target far from every excess, so that every point forms its second order.
            target: 1e3,
            tolerance: 1e-10,
        };
        let (s, h) = (0.3, 1e-4);
        let at = |s| evaluate_nu(&data, s, &[]).unwrap();
        let (pm, p0, pp) = (at(s - h), at(s), at(s + h));
        let lnf = |p: &Point| p.excess.ln();
        let d1 = (lnf(&pp) - lnf(&pm)) / (2.0 * h);
        assert!((p0.dln - d1).abs() < 1e-6 * d1.abs(), "{} vs {d1}", p0.dln);
        let d2 = (lnf(&pp) - 2.0 * lnf(&p0) + lnf(&pm)) / (h * h);
        let d2_of_d1 = (pp.dln - pm.dln) / (2.0 * h);
        assert!((p0.d2ln - d2_of_d1).abs() < 1e-6 * d2_of_d1.abs().max(1.0));
        assert!(
            (p0.d2ln - d2).abs() < 1e-4 * d2.abs().max(1.0),
            "{} vs {d2}",
            p0.d2ln
        );
        let x1 = (&pp.x - &pm.x) / (2.0 * h);
        assert!((&p0.dxds - &x1).norm() < 1e-6 * x1.norm());
        let x2 = (&pp.x - &p0.x * 2.0 + &pm.x) / (h * h);
        let d2x = p0.d2xds2.as_ref().unwrap();
        assert!(
            (d2x - &x2).norm() < 1e-4 * x2.norm(),
            "{}",
            (d2x - &x2).norm() / x2.norm()
        );
    }
}
