//! Evaluation of one gain for the barrier method: `T`, the excess `E`, their gradients and the
//! Hessian-vector products of the barrier function, and the KKT measure of Problem 2 (see the
//! parent module's docs for the formulas).

use super::DesignError;
use crate::Mat;
use crate::linalg::{self, LinalgError, LyapunovSolver};
use crate::lqr::Lqr;
use crate::model::Problem;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The fixed data of one run.
pub(super) struct Context<'a> {
    pub(super) problem: &'a Problem,
    pub(super) nominal: &'a Lqr,
    pub(super) k_star: &'a Mat,
    pub(super) v_inv: Mat,
    pub(super) ctc_eps: Mat,
    pub(super) ctc: Mat,
    pub(super) lambda: f64,
    /// `(R, Z*, R^-1, Z*^-1)` of the metric `tr(Z* dK' R dK)` (Lemma 1), when preconditioning.
    pub(super) metric: Option<(Mat, Mat, Mat, Mat)>,
    /// Number of gains evaluated (each one real Schur form and two Lyapunov solves).
    pub(super) evaluations: AtomicUsize,
}

/// An evaluated, stabilizing gain.
#[derive(Debug, Clone)]
pub(super) struct Point {
    pub(super) k: Mat,
    pub(super) m: Mat,
    pub(super) w: Mat,
    pub(super) winv: Mat,
    pub(super) t: f64,
    pub(super) pt: Mat,
    pub(super) excess: f64,
    /// Factorised `X -> M'X + XM`.
    pub(super) adj: Arc<LyapunovSolver>,
    /// Factorised `X -> M X + X M'` (the same Schur form, [`LyapunovSolver::pair`]).
    pub(super) fwd: Arc<LyapunovSolver>,
}

/// A point with its gradients (an accepted iterate) and what Hessian products need.
#[derive(Debug, Clone)]
pub(super) struct Iterate {
    pub(super) p: Point,
    /// `L`: `M L + L M' + W^-1 V^-1 W^-1 = 0`.
    pub(super) l: Mat,
    /// `S`: `M S + S M' + V = 0`.
    pub(super) s: Mat,
    /// `grad T`.
    pub(super) gt: Mat,
    /// `grad ln T`.
    pub(super) glt: Mat,
    /// `grad E`.
    pub(super) ge: Mat,
}

impl Iterate {
    pub(super) fn ln_t(&self) -> f64 {
        self.p.t.ln()
    }
    pub(super) fn slack(&self, lambda: f64) -> f64 {
        lambda - self.p.excess
    }
    /// Barrier function `phi_mu`.
    pub(super) fn phi(&self, mu: f64, lambda: f64) -> f64 {
        phi(&self.p, mu, lambda)
    }
    /// `grad phi_mu = -grad ln T + mu grad E / g`.
    pub(super) fn grad_phi(&self, mu: f64, lambda: f64) -> Mat {
        let g = self.slack(lambda);
        if mu == 0.0 || !g.is_finite() {
            -&self.glt
        } else {
            &self.ge * (mu / g) - &self.glt
        }
    }
}

pub(super) fn phi(p: &Point, mu: f64, lambda: f64) -> f64 {
    let g = lambda - p.excess;
    if !(g > 0.0) {
        return f64::INFINITY;
    }
    let barrier = if mu == 0.0 || !lambda.is_finite() {
        0.0
    } else {
        -mu * (g / lambda).ln()
    };
    -p.t.ln() + barrier
}

impl<'a> Context<'a> {
    pub(super) fn new(
        problem: &'a Problem,
        nominal: &'a Lqr,
        lambda: f64,
        epsilon: f64,
    ) -> Result<Self, DesignError> {
        let n = problem.n();
        let v_inv =
            linalg::psd::spd_inverse(&problem.v).ok_or(LinalgError::Singular { what: "V" })?;
        let ctc = linalg::symmetrize(&(problem.c.transpose() * &problem.c));
        let ctc_eps = &ctc + Mat::identity(n, n) * epsilon;
        Ok(Self {
            problem,
            nominal,
            k_star: &nominal.k,
            v_inv,
            ctc_eps,
            ctc,
            lambda,
            metric: None,
            evaluations: AtomicUsize::new(0),
        })
    }

    /// Use the metric `tr(Z* dK' R dK)` of the excess at `K*` (Lemma 1: `E ~ tr(Z* K~'R K~)`),
    /// `Z*` solving `(A+BK*) Z + Z (A+BK*)' + V = 0`, as the preconditioner.
    pub(super) fn with_metric(mut self) -> Result<Self, DesignError> {
        let pr = self.problem;
        let m = &pr.a + &pr.b * self.k_star;
        let z = linalg::lyap(&m, &pr.v)?.x;
        let z_inv = linalg::psd::spd_inverse(&z).ok_or(LinalgError::Singular { what: "Z*" })?;
        let r_inv = linalg::psd::spd_inverse(&pr.r).ok_or(LinalgError::Singular { what: "R" })?;
        self.metric = Some((pr.r.clone(), z, r_inv, z_inv));
        Ok(self)
    }

    /// The preconditioner `q -> R^-1 q Z*^-1` (identity without the metric).
    pub(super) fn precondition(&self, q: &Mat) -> Mat {
        match &self.metric {
            Some((_, _, r_inv, z_inv)) => r_inv * q * z_inv,
            None => q.clone(),
        }
    }

    /// The metric inner product `tr(Z* a' R b)` (Frobenius without the metric).
    pub(super) fn metric_dot(&self, a: &Mat, b: &Mat) -> f64 {
        match &self.metric {
            Some((r, z, _, _)) => a.dot(&(r * b * z)),
            None => a.dot(b),
        }
    }

    /// Evaluate `T` and `E` at `k`; `None` when `A + BK` is not Hurwitz (or a solve fails).
    pub(super) fn point(&self, k: Mat) -> Option<Point> {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let pr = self.problem;
        if !linalg::is_finite(&k) {
            return None;
        }
        let m = &pr.a + &pr.b * &k;
        let (fwd, adj) = LyapunovSolver::pair(&m).ok()?;
        if !adj.is_hurwitz() {
            return None;
        }
        let w = adj.solve(&self.ctc_eps).ok()?.x;
        let winv = linalg::psd::spd_inverse(&w)?;
        let t = (&winv * &self.v_inv).trace();
        if !(t.is_finite() && t > 0.0) {
            return None;
        }
        let kt = &k - self.k_star;
        let rhs = linalg::symmetrize(&(kt.transpose() * &pr.r * &kt));
        let pt = adj.solve(&rhs).ok()?.x;
        let excess = (&pt * &pr.v).trace();
        if !(excess.is_finite() && excess >= -1e-12 * (1.0 + pt.norm())) {
            return None;
        }
        Some(Point {
            k,
            m,
            w,
            winv,
            t,
            pt,
            excess,
            adj: Arc::new(adj),
            fwd: Arc::new(fwd),
        })
    }

    /// The gradients at an evaluated point (two more Lyapunov solves, no new factorisation).
    pub(super) fn iterate(&self, p: Point) -> Result<Iterate, LinalgError> {
        let pr = self.problem;
        let fwd = Arc::clone(&p.fwd);
        let g = linalg::symmetrize(&(&p.winv * &self.v_inv * &p.winv));
        let l = fwd.solve(&g)?.x;
        let bt = pr.b.transpose();
        let gt = (&bt * &p.w * &l) * -2.0;
        let s = fwd.solve(&pr.v)?.x;
        let kt = &p.k - self.k_star;
        let ge = (&pr.r * &kt + &bt * &p.pt) * &s * 2.0;
        let glt = &gt / p.t;
        Ok(Iterate {
            p,
            l,
            s,
            gt,
            glt,
            ge,
        })
    }

    /// The Hessian of `phi_mu` applied to `d` (four Lyapunov solves with the stored
    /// factorisations): the directional derivatives of `W_eps`, `L`, `P~` and `S` along `d`.
    pub(super) fn hess_vec(&self, it: &Iterate, d: &Mat, mu: f64) -> Result<Mat, LinalgError> {
        let mut hd = -self.hess_ln_t(it, d)?;
        let g = self.lambda - it.p.excess;
        if mu > 0.0 && g.is_finite() {
            let de = it.ge.dot(d);
            hd += self.hess_excess(it, d)? * (mu / g) + &it.ge * (mu * de / (g * g));
        }
        Ok(hd)
    }

    /// The Hessian of `ln T` applied to `d` (two Lyapunov solves with the stored
    /// factorisations: the directional derivatives of `W_eps` and `L`).
    pub(super) fn hess_ln_t(&self, it: &Iterate, d: &Mat) -> Result<Mat, LinalgError> {
        let pr = self.problem;
        let p = &it.p;
        let bd = &pr.b * d;
        let bt = pr.b.transpose();
        // dW: M'dW + dW M + (BD)'W + W BD = 0.
        let wbd = &p.w * &bd;
        let dw = p
            .adj
            .solve(&linalg::symmetrize(&(&wbd + wbd.transpose())))?
            .x;
        // dG = dY V^-1 Y + Y V^-1 dY with dY = -Y dW Y.
        let dy = -(&p.winv * &dw * &p.winv);
        let h = &dy * &self.v_inv * &p.winv;
        let dg = &h + h.transpose();
        // dL: M dL + dL M' + BD L + L (BD)' + dG = 0.
        let bdl = &bd * &it.l;
        let dl = p
            .fwd
            .solve(&linalg::symmetrize(&(&bdl + bdl.transpose() + dg)))?
            .x;
        let dgt = (&bt * (&dw * &it.l + &p.w * &dl)) * -2.0;
        let dt = it.gt.dot(d);
        Ok(dgt / p.t - &it.gt * (dt / (p.t * p.t)))
    }

    /// The Hessian of the excess `E` applied to `d` (two Lyapunov solves with the stored
    /// factorisations: the directional derivatives of `P~` and `S`).
    pub(super) fn hess_excess(&self, it: &Iterate, d: &Mat) -> Result<Mat, LinalgError> {
        let pr = self.problem;
        let p = &it.p;
        let bd = &pr.b * d;
        let bt = pr.b.transpose();
        let kt = &p.k - self.k_star;
        // dP~: M'dP~ + dP~ M + (BD)'P~ + P~ BD + D'R K~ + K~'R D = 0.
        let pbd = &p.pt * &bd;
        let drk = d.transpose() * &pr.r * &kt;
        let dpt = p
            .adj
            .solve(&linalg::symmetrize(
                &(&pbd + pbd.transpose() + &drk + drk.transpose()),
            ))?
            .x;
        // dS: M dS + dS M' + BD S + S (BD)' = 0.
        let bds = &bd * &it.s;
        let ds = p
            .fwd
            .solve(&linalg::symmetrize(&(&bds + bds.transpose())))?
            .x;
        Ok((&pr.r * d + &bt * &dpt) * &it.s * 2.0 + (&pr.r * &kt + &bt * &p.pt) * &ds * 2.0)
    }

    /// `max(||K||_F, ||K*||_F)` (1 when both vanish): the scale of the KKT measure.
    pub(super) fn scale(&self, k: &Mat) -> f64 {
        let s = k.norm().max(self.k_star.norm());
        if s > 0.0 { s } else { 1.0 }
    }

    /// Multiplier estimate and the barrier-free KKT stationarity measure at an iterate.
    pub(super) fn kkt(&self, it: &Iterate) -> (f64, f64) {
        let g = it.slack(self.lambda);
        let ge2 = it.ge.norm_squared();
        // The constraint counts as active when the barrier has brought it close.
        let active = self.lambda.is_finite() && g <= 1e-3 * self.lambda && ge2 > 0.0;
        let nu = if active {
            (it.glt.dot(&it.ge) / ge2).max(0.0)
        } else {
            0.0
        };
        let r = (&it.glt - &it.ge * nu).norm() * self.scale(&it.p.k);
        (nu, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    /// The Hessian products against central differences of the analytic gradient of `phi_mu`.
    #[test]
    fn hessian_vector_products_match_differences_of_gradients() {
        let a = dmatrix![0.1, 1.0, 0.0; -0.3, 0.2, 0.5; 0.4, -0.6, -0.1];
        let b = dmatrix![1.0, 0.0; 0.5, 1.0; -0.2, 0.3];
        let c = dmatrix![1.0, 0.0, 0.0];
        let eye = |n| Mat::identity(n, n);
        let problem = Problem::new(
            None,
            a,
            b,
            c,
            eye(3),
            eye(2) * 2.0,
            eye(3),
            Default::default(),
        )
        .unwrap();
        let nominal = crate::lqr::lqr_for(&problem).unwrap();
        for metric in [false, true] {
            let mut ctx = Context::new(&problem, &nominal, 0.5, 1e-3).unwrap();
            if metric {
                ctx = ctx.with_metric().unwrap();
            }
            let k = &nominal.k + dmatrix![0.1, -0.2, 0.05; 0.0, 0.15, -0.1];
            let x = ctx.iterate(ctx.point(k.clone()).unwrap()).unwrap();
            let mu = 0.01;
            let d = dmatrix![0.3, -0.1, 0.2; 0.5, 0.1, -0.4];
            let hd = ctx.hess_vec(&x, &d, mu).unwrap();
            let h = 1e-5;
            let gp = ctx.iterate(ctx.point(&k + &d * h).unwrap()).unwrap();
            let gm = ctx.iterate(ctx.point(&k - &d * h).unwrap()).unwrap();
            let fd = (gp.grad_phi(mu, 0.5) - gm.grad_phi(mu, 0.5)) / (2.0 * h);
            let rel = (&fd - &hd).norm() / hd.norm();
            assert!(rel < 1e-6, "relative error {rel:e}");
            // The metric is symmetric positive definite.
            assert!(ctx.metric_dot(&d, &d) > 0.0);
        }
    }
}
