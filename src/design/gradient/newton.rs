//! The trust-region Newton–CG barrier stages (the inner solver
//! [`super::InnerSolver::TrustRegionNewton`]): Steihaug–Toint CG with exact Hessian products.

use super::eval::{Context, Iterate, phi};
use super::{BOUNDARY_TOLERANCE, DesignError, Run, StartOutcome, Stop, next_barrier_weight};
use crate::Mat;

/// The trust-region norm at an iterate: the excess metric plus the constraint's normal
/// direction scaled by the slack, `||s||^2 = tr(Z* s'R s) + lambda (<grad E, s> / g)^2`, so a step
/// of radius `rho sqrt(lambda)` moves the excess by at most `rho g` (an affine-scaling trust
/// region: the barrier's stiff direction is built into the norm and into the CG preconditioner,
/// whose inverse is a rank-one (Sherman–Morrison) update of the metric's).
struct TrNorm<'c, 'a> {
    ctx: &'c Context<'a>,
    ge: Mat,
    sigma: f64,
    pge: Mat,
    denom: f64,
}

impl<'c, 'a> TrNorm<'c, 'a> {
    fn new(ctx: &'c Context<'a>, x: &Iterate) -> Self {
        let g = x.slack(ctx.lambda);
        let sigma = if ctx.lambda.is_finite() && g > 0.0 {
            ctx.lambda / (g * g)
        } else {
            0.0
        };
        let pge = ctx.precondition(&x.ge);
        let denom = 1.0 + sigma * x.ge.dot(&pge);
        Self {
            ctx,
            ge: x.ge.clone(),
            sigma,
            pge,
            denom,
        }
    }
    fn dot(&self, a: &Mat, b: &Mat) -> f64 {
        self.ctx.metric_dot(a, b) + self.sigma * self.ge.dot(a) * self.ge.dot(b)
    }
    fn precondition(&self, q: &Mat) -> Mat {
        let pq = self.ctx.precondition(q);
        let c = self.sigma * self.pge.dot(q) / self.denom;
        pq - &self.pge * c
    }
}

impl Run<'_> {
    /// Steihaug–Toint truncated preconditioned CG for the trust-region model
    /// `m(s) = <g, s> + <s, H s> / 2`, `||s||_metric <= radius`. Returns the step, the model
    /// decrease `-m(s)` and whether the step is interior (CG converged inside the region).
    fn steihaug(
        &self,
        x: &Iterate,
        g: &Mat,
        mu: f64,
        radius: f64,
    ) -> Result<(Mat, f64, bool), DesignError> {
        let ctx = self.ctx;
        let tr = TrNorm::new(ctx, x);
        let mut s = Mat::zeros(g.nrows(), g.ncols());
        let mut r = g.clone();
        let mut z = tr.precondition(&r);
        let mut p = -&z;
        let mut rz = r.dot(&z);
        let g_norm = g.norm();
        let tol = g_norm * g_norm.sqrt().min(0.1);
        let max_cg = self.settings.cg_iterations.min(g.len()).max(1);
        // ||s + tau p|| = radius, tau >= 0, in the metric norm.
        let to_boundary = |s: &Mat, p: &Mat| {
            let (ss, sp, pp) = (tr.dot(s, s), tr.dot(s, p), tr.dot(p, p));
            let disc = (sp * sp + pp * (radius * radius - ss)).max(0.0);
            (-sp + disc.sqrt()) / pp
        };
        let model = |s: &Mat, r: &Mat| -(0.5 * g.dot(s) + 0.5 * s.dot(r));
        for _ in 0..max_cg {
            let hp = ctx.hess_vec(x, &p, mu)?;
            let kappa = p.dot(&hp);
            if !(kappa > 0.0) {
                // Negative curvature: go to the boundary along p.
                let tau = to_boundary(&s, &p);
                let sn = &s + &p * tau;
                let rn = &r + &hp * tau;
                return Ok((sn.clone(), model(&sn, &rn), false));
            }
            let alpha = rz / kappa;
            let sn = &s + &p * alpha;
            if tr.dot(&sn, &sn).sqrt() >= radius {
                let tau = to_boundary(&s, &p);
                let sb = &s + &p * tau;
                let rb = &r + &hp * tau;
                return Ok((sb.clone(), model(&sb, &rb), false));
            }
            s = sn;
            r += &hp * alpha;
            if r.norm() <= tol {
                return Ok((s.clone(), model(&s, &r), true));
            }
            z = tr.precondition(&r);
            let rz_new = r.dot(&z);
            let beta = rz_new / rz;
            rz = rz_new;
            p = &p * beta - &z;
        }
        let pred = model(&s, &r);
        Ok((s, pred, true))
    }

    /// Barrier stages with a trust-region Newton–CG inner solver (Hessian products exact).
    pub(super) fn optimise_newton(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
        let s = self.settings;
        let lambda = self.ctx.lambda;
        let mut x = x0;
        let mut mu = self.initial_mu(&x);
        // In the metric norm the feasible set has radius ~ sqrt(lambda) around K* (Lemma 1).
        let unit = if self.ctx.metric.is_some() && lambda.is_finite() {
            lambda.sqrt()
        } else {
            self.ctx.scale(&x.p.k)
        };
        let mut radius = 0.1 * unit;
        let mut best = x.clone();
        let stop = loop {
            let mut stall = 0usize;
            let mut stage_it = 0usize;
            loop {
                if let Some(stop) = self.out_of_budget() {
                    return Ok(StartOutcome { best, stop });
                }
                let g = x.grad_phi(mu, lambda);
                if g.norm() * self.ctx.scale(&x.p.k) <= 0.1 * s.tolerance {
                    stall = s.stall_iterations;
                    break;
                }
                let (step, pred, interior) = self.steihaug(&x, &g, mu, radius)?;
                self.iterations += 1;
                stage_it += 1;
                let f0 = x.phi(mu, lambda);
                let trial = self.ctx.point(&x.p.k + &step);
                let f1 = trial.as_ref().map_or(f64::INFINITY, |p| phi(p, mu, lambda));
                let rho = if f1.is_finite() && pred > 0.0 {
                    (f0 - f1) / pred
                } else {
                    -1.0
                };
                let step_norm = TrNorm::new(self.ctx, &x).dot(&step, &step).sqrt();
                if rho < 0.25 {
                    radius = 0.25 * step_norm.min(radius);
                } else if rho > 0.75 && !interior {
                    radius = (2.0 * radius).min(10.0 * unit);
                }
                let accepted = rho > 1e-4;
                if accepted && let Some(p) = trial {
                    let new = self.ctx.iterate(p)?;
                    let lt_change = (new.ln_t() - x.ln_t()).abs() / x.ln_t().abs().max(1.0);
                    let f_change = (f0 - f1).abs() / f0.abs().max(1.0);
                    self.accept(&mut x, new, &mut best);
                    // Converged stage: a full interior Newton step with a negligible decrease.
                    let tiny = pred <= 0.1 * s.stall_tolerance * f0.abs().max(1.0);
                    if (interior && tiny) || lt_change.max(f_change) < s.stall_tolerance {
                        stall += 1;
                    } else {
                        stall = 0;
                    }
                    if interior && tiny {
                        stall = stall.max(s.stall_iterations);
                    }
                } else if radius <= 1e-14 * unit {
                    stall = s.stall_iterations;
                }
                if stall >= s.stall_iterations || stage_it >= s.stage_iterations {
                    break;
                }
            }
            let (nu, _) = self.ctx.kkt(&x);
            let far = nu > 0.0 && x.slack(lambda) > 10.0 * BOUNDARY_TOLERANCE * lambda;
            match next_barrier_weight(s, mu, far) {
                Some(next) => mu = next,
                None if stall >= s.stall_iterations => break Stop::Converged,
                None => break Stop::StageCap,
            }
            radius = radius.max(1e-3 * unit);
        };
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome { best, stop })
    }
}
