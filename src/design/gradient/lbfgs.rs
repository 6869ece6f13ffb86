//! The primal-dual L-BFGS barrier stages (the inner solver [`super::InnerSolver::Lbfgs`]).

use super::eval::{Iterate, phi};
use super::{
    BOUNDARY_TOLERANCE, DesignError, Run, StageEnd, StartOutcome, Stop, count_stall,
    next_barrier_weight,
};
use crate::Mat;
use std::collections::VecDeque;

/// L-BFGS curvature memory (two-loop recursion, Nocedal & Wright Alg. 7.4).
pub(super) struct Lbfgs {
    pairs: VecDeque<(Mat, Mat, f64)>,
    memory: usize,
}

impl Lbfgs {
    pub(super) fn new(memory: usize) -> Self {
        Self {
            pairs: VecDeque::with_capacity(memory),
            memory: memory.max(1),
        }
    }
    pub(super) fn clear(&mut self) {
        self.pairs.clear();
    }
    pub(super) fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
    pub(super) fn push(&mut self, s: Mat, y: Mat) {
        let sy = s.dot(&y);
        if !(sy > 1e-12 * s.norm() * y.norm()) {
            return; // no positive curvature: skip (keeps the approximation positive definite)
        }
        if self.pairs.len() == self.memory {
            self.pairs.pop_front();
        }
        self.pairs.push_back((s, y, 1.0 / sy));
    }
    /// `H v`, with the initial matrix `H0 = gamma * precondition` scaled by the newest pair.
    pub(super) fn apply(&self, v: &Mat, precondition: impl Fn(&Mat) -> Mat) -> Mat {
        let [hv] = self.apply_many([v], precondition);
        hv
    }

    /// `H v` for several vectors in one pass over the stored pairs (the pairs are the memory
    /// traffic: 2 x memory x the gain size).
    pub(super) fn apply_many<const N: usize>(
        &self,
        vs: [&Mat; N],
        precondition: impl Fn(&Mat) -> Mat,
    ) -> [Mat; N] {
        let mut q: [Mat; N] = vs.map(|v| v.clone());
        let mut alphas = Vec::with_capacity(self.pairs.len());
        for (s, y, rho) in self.pairs.iter().rev() {
            let a: [f64; N] = std::array::from_fn(|i| rho * s.dot(&q[i]));
            for (qi, ai) in q.iter_mut().zip(a) {
                axpy(-ai, y, qi);
            }
            alphas.push(a);
        }
        let gamma = self.pairs.back().map_or(1.0, |(s, y, _)| {
            let py = precondition(y);
            s.dot(y) / y.dot(&py)
        });
        let mut r: [Mat; N] = q.map(|qi| precondition(&qi) * gamma);
        for ((s, y, rho), a) in self.pairs.iter().zip(alphas.into_iter().rev()) {
            for (ri, ai) in r.iter_mut().zip(a) {
                let b = rho * y.dot(ri);
                axpy(ai - b, s, ri);
            }
        }
        r
    }
}

/// `y += alpha x` in place (same shapes).
fn axpy(alpha: f64, x: &Mat, y: &mut Mat) {
    for (yi, xi) in y.as_mut_slice().iter_mut().zip(x.as_slice()) {
        *yi += alpha * xi;
    }
}

impl Run<'_> {
    /// Weak-Wolfe line search (bisection / expansion, Lewis & Overton) along `d` from `x` for
    /// `phi_mu`. A trial that is not stabilizing or not strictly feasible counts as "too far".
    /// Returns the accepted iterate (with gradients) and whether the curvature condition held.
    fn line_search(
        &self,
        x: &Iterate,
        d: &Mat,
        mu: f64,
        alpha0: f64,
    ) -> Result<Option<(Iterate, bool)>, DesignError> {
        const C1: f64 = 1e-4;
        const C2: f64 = 0.9;
        let lambda = self.ctx.lambda;
        let f0 = x.phi(mu, lambda);
        let slope = x.grad_phi(mu, lambda).dot(d);
        if !(slope < 0.0) {
            return Ok(None);
        }
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut alpha = alpha0;
        let mut armijo_ok: Option<Iterate> = None;
        let min_step = 1e-15 * self.ctx.scale(&x.p.k) / d.norm();
        for _ in 0..60 {
            let trial = self.ctx.point(&x.p.k + d * alpha);
            let f = trial.as_ref().map_or(f64::INFINITY, |p| phi(p, mu, lambda));
            if !(f.is_finite() && f <= f0 + C1 * alpha * slope) {
                hi = alpha;
                if f.is_finite() {
                    // Safeguarded quadratic interpolation inside (lo, hi).
                    let denom = 2.0 * (f - f0 - slope * alpha);
                    let aq = if denom > 0.0 {
                        -slope * alpha * alpha / denom
                    } else {
                        0.5 * (lo + hi)
                    };
                    alpha = aq.clamp(lo + 0.1 * (hi - lo), lo + 0.5 * (hi - lo));
                } else {
                    alpha = lo + 0.25 * (hi - lo);
                }
            } else {
                // unreachable: f is finite (this branch) only when trial is Some (None gives inf).
                let Some(p) = trial else { unreachable!() };
                let it = self.ctx.iterate(p)?;
                let dslope = it.grad_phi(mu, lambda).dot(d);
                if dslope >= C2 * slope {
                    return Ok(Some((it, true)));
                }
                lo = alpha;
                armijo_ok = Some(it);
                alpha = if hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    2.0 * alpha
                };
            }
            if hi.is_finite() && (hi - lo) <= min_step.max(1e-10 * hi) {
                break;
            }
        }
        Ok(armijo_ok.map(|it| (it, false)))
    }

    /// Run the barrier stages from one strictly feasible start (primal-dual L-BFGS).
    ///
    /// The quasi-Newton matrix models the Hessian of the Lagrangian `-ln T + nu E`
    /// (`nu = mu / g`, pairs `y = grad_ell(K+) - grad_ell(K)` at the new multiplier); the
    /// barrier's stiff rank-one term `(mu / g^2) grad E grad E'` is added exactly, by
    /// Sherman–Morrison on the two-loop recursion. So a step toward the boundary is scaled by the
    /// slack however small it gets, and L-BFGS only has to learn the curvature of `ln T` and `E`.
    /// A stage ends when the barrier function stalls ([`GradientSettings::stall_tolerance`]) or
    /// after [`GradientSettings::stage_iterations`]; then `mu` drops by
    /// [`GradientSettings::mu_decrease`]. (Ending stages as soon as the decrease per iteration is
    /// small against `mu` was tried and is worse: with `mu` small early the iterates hug the
    /// curved boundary, where quasi-Newton steps stay short.)
    pub(super) fn optimise_lbfgs(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
        let s = self.settings;
        let lambda = self.ctx.lambda;
        let mut x = x0;
        let mut mu = self.initial_mu(&x);
        let mut lbfgs = Lbfgs::new(s.memory);
        let mut best = x.clone();
        // ln T of the best iterate after each iteration (the progress rule's window).
        let mut best_ln_t: VecDeque<f64> = VecDeque::with_capacity(s.progress_window + 1);
        best_ln_t.push_back(best.ln_t());
        let stop = loop {
            let mut stage_it = 0usize;
            let mut stall = 0usize;
            let end = loop {
                if let Some(stop) = self.out_of_budget() {
                    break StageEnd::Stop(stop);
                }
                let gphi = x.grad_phi(mu, lambda);
                let scale = self.ctx.scale(&x.p.k);
                if gphi.norm() * scale <= 0.1 * s.tolerance {
                    break StageEnd::Converged;
                }
                let g = x.slack(lambda);
                let sigma = if mu > 0.0 && g.is_finite() && g > 0.0 {
                    mu / (g * g)
                } else {
                    0.0
                };
                let mut d = self.pd_direction(&lbfgs, &x, &gphi, sigma);
                if !(d.dot(&gphi) < 0.0) {
                    lbfgs.clear();
                    d = self.pd_direction(&lbfgs, &x, &gphi, sigma);
                }
                let first_step = |d: &Mat| (1e-2 * scale / d.norm()).min(1.0);
                let alpha0 = if lbfgs.is_empty() {
                    first_step(&d)
                } else {
                    1.0
                };
                let mut found = self.line_search(&x, &d, mu, alpha0)?;
                if found.is_none() && !lbfgs.is_empty() {
                    lbfgs.clear();
                    d = self.pd_direction(&lbfgs, &x, &gphi, sigma);
                    found = self.line_search(&x, &d, mu, first_step(&d))?;
                }
                let Some((new, _wolfe)) = found else {
                    // No descent possible at working precision: the stage is done.
                    break StageEnd::Converged;
                };
                self.iterations += 1;
                stage_it += 1;
                let nu_new = {
                    let gn = new.slack(lambda);
                    if mu > 0.0 && gn.is_finite() {
                        mu / gn
                    } else {
                        0.0
                    }
                };
                let y = (&new.ge - &x.ge) * nu_new - (&new.glt - &x.glt);
                lbfgs.push(&new.p.k - &x.p.k, y);
                let f_old = x.phi(mu, lambda);
                let f_new = new.phi(mu, lambda);
                self.accept(&mut x, new, &mut best);
                count_stall(&mut stall, f_old, f_new, s);
                best_ln_t.push_back(best.ln_t());
                if best_ln_t.len() > s.progress_window + 1 {
                    best_ln_t.pop_front();
                }
                // Progress rule: T gained less than progress_tolerance (relative) over the window,
                // and the barrier holds back much less than that (otherwise the stage goes on to
                // its end and the boundary phase or the next stage takes over).
                if best_ln_t.len() > s.progress_window
                    && mu <= 0.01 * s.progress_tolerance
                    && best_ln_t.back().copied().unwrap_or(0.0)
                        - best_ln_t.front().copied().unwrap_or(0.0)
                        < s.progress_tolerance
                {
                    break StageEnd::Stop(Stop::Progress);
                }
                if stall >= s.stall_iterations {
                    break StageEnd::Converged;
                }
                if stage_it >= s.stage_iterations {
                    break StageEnd::Cap;
                }
            };
            if let StageEnd::Stop(stop) = end {
                break stop;
            }
            let (nu, _) = self.ctx.kkt(&x);
            // Switch when the objective pushes against a nearly active constraint.
            if let Some(switch) = s.boundary_switch_mu
                && mu <= switch
                && x.slack(lambda) <= 0.1 * lambda
                && x.glt.dot(&x.ge) > 0.0
            {
                return self.boundary_phase(x, lbfgs, best, best_ln_t);
            }
            // Stop after mu_final, unless an active constraint is still farther than the final
            // boundary search should move (then keep following the central path).
            let far = nu > 0.0 && x.slack(lambda) > 10.0 * BOUNDARY_TOLERANCE * lambda;
            match next_barrier_weight(s, mu, far) {
                Some(next) => mu = next,
                None if end == StageEnd::Cap => break Stop::StageCap,
                None => break Stop::Converged,
            }
        };
        // The last iterate is the most accurate on the central path; prefer it unless an earlier
        // one is better in T.
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome { best, stop })
    }

    /// The primal-dual quasi-Newton direction `-(B + sigma a a')^-1 grad phi` with `a = grad E`,
    /// `B^-1` the L-BFGS two-loop operator (Sherman–Morrison for the rank-one term).
    fn pd_direction(&self, lbfgs: &Lbfgs, x: &Iterate, gphi: &Mat, sigma: f64) -> Mat {
        let pre = |q: &Mat| self.ctx.precondition(q);
        if !(sigma > 0.0) {
            return -lbfgs.apply(gphi, pre);
        }
        let [hg, ha] = lbfgs.apply_many([gphi, &x.ge], pre);
        let denom = 1.0 + sigma * x.ge.dot(&ha);
        if denom.is_finite() && denom > 0.0 {
            let c = sigma * x.ge.dot(&hg) / denom;
            -(hg - ha * c)
        } else {
            -hg
        }
    }
}
