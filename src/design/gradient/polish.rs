//! Newton polish of the gradient method's best gain: trust-region SQP steps on Problem 2's KKT
//! conditions with the exact Hessian of the Lagrangian, until the KKT measure is below the
//! tolerance (beyond the paper; issue 17).
//!
//! The barrier stages and the boundary phase (L-BFGS, or Newton–CG with a few CG steps) end on
//! these ill-conditioned problems with a KKT measure of 1e-3 to 1: the Hessian of `ln T` has
//! eigenvalues of both signs spread over ~12 decades, which neither a quasi-Newton model nor a
//! truncated CG resolves. For a gain of `N = m n <= POLISH_MAX_ENTRIES` entries the polish forms
//! the Hessian of the Lagrangian `ln T - nu (E - lambda)` explicitly (`N` Hessian products of
//! four Lyapunov solves each, with the Schur form of the iterate, in parallel), projects it on the
//! tangent space of `E = lambda` when the constraint is active, and takes the exact trust-region
//! step in its eigenbasis (one symmetric eigendecomposition of order `N`, faer): the secular
//! equation `||p(sigma)|| = Delta` solved by bisection, the hard case completed along the
//! extreme eigenvector. The tangent step is pulled back onto the final boundary band
//! (`lambda - E` within `[0.1, 0.5] BOUNDARY_TOLERANCE lambda`, where the final boundary search
//! puts the result) along `grad E` by the boundary phase's secant restoration; every trial is stabilizing and feasible or
//! rejected, and the radius follows the ratio of the actual to the predicted increase of the
//! Lagrangian. Near a strict local maximum the steps are Newton steps (quadratic convergence).

use super::eval::Iterate;
use super::{BOUNDARY_TOLERANCE, Run, Stop};
use crate::Mat;
use crate::linalg::LinalgError;
use faer::Side;
use rayon::prelude::*;
use std::time::Instant;

/// Largest number of gain entries `m n` for which the gradient method polishes its result by
/// Newton steps (each step: `m n` Hessian products and one symmetric eigendecomposition of order
/// `m n`; at `m n = 800`, `rand_n40`, about a quarter of a second on two cores).
pub const POLISH_MAX_ENTRIES: usize = 1000;

/// Maximum Newton (SQP) steps of the polish, accepted or not.
pub const POLISH_ITERATIONS: usize = 60;

/// The outcome of a polish.
pub(super) struct Polished {
    /// The last accepted iterate (the start when no step was accepted).
    pub(super) x: Iterate,
    /// Steps tried.
    pub(super) steps: usize,
    /// Steps accepted.
    pub(super) accepted: usize,
    /// Why it stopped early, when the budget or the caller stopped it.
    pub(super) stop: Option<Stop>,
}

impl Run<'_> {
    /// Polish `x0` by trust-region SQP steps with the exact Hessian (see the module docs) until
    /// the KKT measure is below a tenth of the tolerance.
    pub(super) fn polish(&mut self, x0: Iterate) -> Polished {
        let ctx = self.ctx;
        let s = self.settings;
        let deadline = s.time_limit.map(|d| self.start + d);
        let lambda = ctx.lambda;
        let mut x = x0;
        let mut radius = 0.1 * ctx.scale(&x.p.k);
        let (mut steps, mut accepted) = (0, 0);
        let mut stop = None;
        while steps < POLISH_ITERATIONS {
            if crate::cancel::is_cancelled(s.cancel.as_ref()) {
                stop = Some(Stop::Cancelled);
                break;
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                stop = Some(Stop::TimeLimit);
                break;
            }
            let (nu, kkt) = ctx.kkt(&x);
            let scale = ctx.scale(&x.p.k);
            if kkt <= 0.1 * s.tolerance || radius <= 1e-14 * scale {
                break;
            }
            steps += 1;
            self.iterations += 1;
            let Ok(step) = self.newton_step(&x, nu, radius) else {
                break;
            };
            let (p, pred) = step;
            let p_norm = p.norm();
            let trial = &x.p.k + &p;
            let point = if nu > 0.0 {
                // Onto the final boundary band of `push_to_boundary`:
                // `lambda - E` within `[0.1, 0.5] BOUNDARY_TOLERANCE lambda`.
                let (target, half) = (
                    lambda * (1.0 - 0.3 * BOUNDARY_TOLERANCE),
                    0.2 * BOUNDARY_TOLERANCE * lambda,
                );
                self.restore_to(trial, &x.ge, &x.ge, target, half)
            } else {
                ctx.point(trial).filter(|q| q.excess < lambda)
            };
            let Some(xi) = point.and_then(|q| ctx.iterate(q).ok()) else {
                radius = 0.25 * p_norm.min(radius);
                continue;
            };
            // The Lagrangian `ln T - nu E` the step's model predicts.
            let lag = |y: &Iterate| y.ln_t() - nu * y.p.excess;
            let actual = lag(&xi) - lag(&x);
            let rho = if pred > 0.0 { actual / pred } else { -1.0 };
            let (_, kkt_new) = ctx.kkt(&xi);
            // Below rounding the predicted change carries no information; accept a step that
            // lowers the stationarity measure without losing T beyond rounding.
            let roundoff = 1e-13 * (1.0 + x.ln_t().abs());
            let tiny = pred.abs() <= roundoff && actual >= -10.0 * roundoff && kkt_new < kkt;
            if rho > 0.1 || tiny {
                if rho > 0.75 && p_norm >= 0.8 * radius {
                    radius = (2.0 * radius).min(scale);
                } else if rho < 0.25 && !tiny {
                    radius = 0.25 * p_norm;
                }
                x = xi;
                accepted += 1;
            } else {
                radius = 0.25 * p_norm.min(radius);
            }
        }
        Polished {
            x,
            steps,
            accepted,
            stop,
        }
    }

    /// The trust-region step of radius `radius` for the Lagrangian `ln T - nu E` at `x` (on the
    /// tangent space of `E = lambda` when `nu > 0`), and the model's predicted increase.
    fn newton_step(&self, x: &Iterate, nu: f64, radius: f64) -> Result<(Mat, f64), LinalgError> {
        let ctx = self.ctx;
        let (m, n) = x.p.k.shape();
        let nn = m * n;
        // Columns of the Hessian of the Lagrangian, in K's (column-major) entry order.
        let cols: Vec<Result<Mat, LinalgError>> = (0..nn)
            .into_par_iter()
            .map(|j| {
                let mut d = Mat::zeros(m, n);
                d[j] = 1.0;
                let mut h = ctx.hess_ln_t(x, &d)?;
                if nu > 0.0 {
                    h -= ctx.hess_excess(x, &d)? * nu;
                }
                Ok(h)
            })
            .collect();
        let mut hess = faer::Mat::<f64>::zeros(nn, nn);
        for (j, c) in cols.into_iter().enumerate() {
            let c = c?;
            for i in 0..nn {
                hess[(i, j)] = c[i];
            }
        }
        // B = -H, symmetrised (the products are exact up to rounding), then
        // B = -(P H P) + s a a' on the tangent space (minimisation form; the normal made stiff).
        let mut b = faer::Mat::<f64>::from_fn(nn, nn, |i, j| -0.5 * (hess[(i, j)] + hess[(j, i)]));
        let g: Vec<f64> = (&x.glt - &x.ge * nu).iter().copied().collect();
        let normal = (nu > 0.0).then(|| {
            let an = x.ge.norm();
            x.ge.iter().map(|v| v / an).collect::<Vec<f64>>()
        });
        if let Some(a) = &normal {
            // P B P = B - a u' - u a' + c a a' with u = B a, c = a'B a.
            let u: Vec<f64> = (0..nn)
                .map(|i| (0..nn).map(|j| b[(i, j)] * a[j]).sum())
                .collect();
            let c: f64 = (0..nn).map(|i| a[i] * u[i]).sum();
            let stiff = b.norm_l2().max(1.0);
            for j in 0..nn {
                for i in 0..nn {
                    b[(i, j)] += -a[i] * u[j] - u[i] * a[j] + (c + stiff) * a[i] * a[j];
                }
            }
        }
        let e = b
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| LinalgError::NotConverged {
                what: "the eigendecomposition of the Lagrangian's Hessian",
                iterations: 0,
            })?;
        let s_diag = e.S().column_vector();
        let beta: Vec<f64> = (0..nn).map(|k| s_diag[k]).collect();
        let u = e.U();
        let gamma: Vec<f64> = (0..nn)
            .map(|k| (0..nn).map(|i| u[(i, k)] * g[i]).sum())
            .collect();
        let coeffs = trust_region_coefficients(&beta, &gamma, radius);
        let mut p = Mat::zeros(m, n);
        for (k, ck) in coeffs.iter().enumerate() {
            if *ck != 0.0 {
                for i in 0..nn {
                    p[i] += ck * u[(i, k)];
                }
            }
        }
        if let Some(a) = &normal {
            let along: f64 = (0..nn).map(|i| a[i] * p[i]).sum();
            for i in 0..nn {
                p[i] -= along * a[i];
            }
        }
        // Predicted increase g'p - p'B p / 2 (B restricted to the tangent space).
        let pred: f64 = coeffs
            .iter()
            .zip(beta.iter().zip(&gamma))
            .map(|(c, (b, g))| g * c - 0.5 * b * c * c)
            .sum();
        Ok((p, pred))
    }
}

/// The solution of `min -g'p + p'B p / 2` subject to `||p|| <= radius`, in the eigenbasis of
/// `B` (eigenvalues `beta`, ascending, and `gamma = U'g`): the coefficients
/// `gamma_k / (beta_k + sigma)` with the smallest `sigma >= max(0, -beta_min)` that keeps the
/// norm within the radius (Moré–Sorensen; the hard case adds the lowest eigenvector).
pub(super) fn trust_region_coefficients(beta: &[f64], gamma: &[f64], radius: f64) -> Vec<f64> {
    let norm = |sigma: f64| -> f64 {
        beta.iter()
            .zip(gamma)
            .map(|(b, g)| {
                let d = b + sigma;
                if d > 0.0 { (g / d).powi(2) } else { 0.0 }
            })
            .sum::<f64>()
            .sqrt()
    };
    let coeffs = |sigma: f64| -> Vec<f64> {
        beta.iter()
            .zip(gamma)
            .map(|(b, g)| {
                let d = b + sigma;
                if d > 0.0 { g / d } else { 0.0 }
            })
            .collect()
    };
    let b_min = beta.iter().copied().fold(f64::INFINITY, f64::min);
    let b_max = beta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let g_norm = gamma.iter().map(|g| g * g).sum::<f64>().sqrt();
    if b_min > 0.0 && norm(0.0) <= radius {
        return coeffs(0.0);
    }
    let lo0 = (-b_min).max(0.0);
    // At `sigma = lo0` (excluded when it is an eigenvalue), the norm may stay below the radius:
    // the hard case.
    let tiny = lo0 * 1e-15 + f64::MIN_POSITIVE;
    let at_lo = norm(lo0 + tiny);
    if at_lo <= radius {
        let mut c = coeffs(lo0 + tiny);
        if b_min <= 0.0 {
            // Complete the step along the lowest eigenvector to the radius.
            let k = beta
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .map_or(0, |(k, _)| k);
            let rest = (radius * radius - at_lo * at_lo).max(0.0).sqrt();
            c[k] += if gamma[k] >= 0.0 { rest } else { -rest };
        }
        return c;
    }
    // ||p(sigma)|| decreases from above the radius at lo0 to at most the radius at hi.
    let (mut lo, mut hi) = (lo0 + tiny, lo0 + g_norm / radius + b_max.abs() + tiny);
    for _ in 0..200 {
        let mid = if lo > 0.0 && hi / lo > 4.0 {
            (lo * hi).sqrt()
        } else {
            0.5 * (lo + hi)
        };
        if !(mid > lo && mid < hi) {
            break;
        }
        if norm(mid) > radius {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    coeffs(hi)
}

#[cfg(test)]
mod tests {
    use super::trust_region_coefficients;

    /// The trust-region solution against its optimality conditions: `(B + sigma I) p = g`,
    /// `sigma >= 0`, `B + sigma I >= 0`, `sigma (radius - ||p||) = 0`.
    #[test]
    fn trust_region_step_meets_its_optimality_conditions() {
        let radius = 0.5;
        for (beta, gamma) in [
            (vec![1.0, 2.0, 4.0], vec![0.1, 0.1, 0.1]), // interior Newton step
            (vec![1.0, 2.0, 4.0], vec![3.0, -2.0, 1.0]), // on the boundary
            (vec![-1.0, 2.0, 4.0], vec![0.3, 1.0, 0.0]), // negative curvature
            (vec![-1.0, 2.0, 4.0], vec![0.0, 0.1, 0.1]), // hard case
        ] {
            let c = trust_region_coefficients(&beta, &gamma, radius);
            let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(norm <= radius * (1.0 + 1e-12), "{norm}");
            // sigma from any component with gamma != 0.
            let k = (0..3).find(|&k| gamma[k] != 0.0).unwrap();
            let sigma = gamma[k] / c[k] - beta[k];
            assert!(sigma >= -1e-9, "{sigma}");
            for k in 0..3 {
                assert!(beta[k] + sigma >= -1e-9);
                if gamma[k] != 0.0 {
                    assert!(((beta[k] + sigma) * c[k] - gamma[k]).abs() < 1e-9);
                }
            }
            if sigma > 1e-9 {
                assert!((norm - radius).abs() < 1e-9 * radius, "{norm}");
            }
        }
    }
}
