//! Problem 2 by a feasible log-barrier quasi-Newton method directly on the gain `K` (beyond the
//! paper, which solves it by the convex-concave procedure of Lemma 4 / Algorithm 2).
//!
//! **Formulation.** Over stabilizing `K`, with `M = A + BK`, the objective
//! `T(K) = tr(W_eps^-1 V^-1)` (`M'W_eps + W_eps M + C'C + eps I = 0`) and the excess
//! `E(K) = tr((P - P*) V)` (eq. 3 and the ARE, eq. 10) are smooth. `T` spans many decades, so
//! the method maximises `ln T`; the constraint `g(K) = lambda - E(K) > 0` is kept by the
//! log-barrier
//!
//! ```text
//! phi_mu(K) = -ln T(K) - mu ln(g(K) / lambda),      mu = mu_0, mu_0 / 10, ..., mu_final,
//! ```
//!
//! minimised for each `mu` from the previous minimiser (starting points: `K*`, the Problem 1
//! optimum pulled slightly inside, and optional warm starts such as the CCP's result; the best
//! feasible result is returned). A final 1-D search along `grad ln T` puts the excess on `lambda`
//! to within [`BOUNDARY_TOLERANCE`] (relative) when the constraint is active.
//!
//! **Inner solver.** For small gains ([`InnerSolver::Auto`]) a trust-region Newton–CG method
//! (Steihaug–Toint) with exact
//! Hessian products ([`InnerSolver::TrustRegionNewton`]): `-ln T` has many directions of negative
//! curvature (at an L-BFGS end point on `rand_n20`, about 40% of the Hessian's eigenvalues are
//! negative, the rest span 1e-8..1e4), which a quasi-Newton method cannot follow and on which
//! L-BFGS with a weak-Wolfe line search ([`InnerSolver::Lbfgs`]) crawls; for larger gains
//! L-BFGS is used anyway, since each CG step costs four Lyapunov solves.
//! The trust region is measured in the excess metric `tr(Z* dK' R dK)` of Lemma 1 plus the
//! constraint normal scaled by the slack (see `TrNorm`), which is also the CG preconditioner.
//!
//! **Gradients** (two Lyapunov solves besides the two that evaluate `T` and `E`; one
//! factorisation of `M` and one of `M'` per point, [`LyapunovSolver`]):
//! with `G = W_eps^-1 V^-1 W_eps^-1` and `L` solving `M L + L M' + G = 0`,
//! `grad_K T = -2 B' W_eps L`; with `S` solving `M S + S M' + V = 0`,
//! `grad_K J_s = 2 (R K + B'P) S = 2 (R K~ + B'P~) S` (`K~ = K - K*`, `P~ = P - P*`; the second
//! form avoids the cancellation in `R K + B'P`, because `R K* + B'P* = 0`). The excess itself is
//! computed from Lemma 1's identity `M'P~ + P~M + K~'R K~ = 0`, `E = tr(P~ V)`. A Hessian
//! product costs four more solves: the directional derivatives of `W_eps`, `L`, `P~` and `S`.
//!
//! **Feasibility.** Every trial point is evaluated; it is rejected (step cut, trust region
//! shrunk) when `A + BK` is not Hurwitz (read off the Schur form), a Lyapunov solve fails,
//! `W_eps` is not positive definite, or `E >= lambda`. So every iterate is stabilizing and
//! strictly feasible.
//!
//! **Why a hand-written optimiser.** `argmin`'s solvers assume a cost that is finite everywhere;
//! here most of the space is infeasible (non-Hurwitz or over-budget gains, where the barrier is
//! `+inf`), the trust-region norm changes with the slack at every iterate, the barrier weight
//! changes between stages, and the stopping rule is the barrier-free KKT measure of Problem 2.
//! Steihaug–Toint CG and a two-loop L-BFGS are short and keep all of that explicit.
//!
//! **Stopping.** With `nu = max(0, <grad ln T, grad E> / ||grad E||^2)` when the constraint is
//! (nearly) active and `nu = 0` otherwise, the KKT stationarity measure of Problem 2 is
//! `||grad ln T - nu grad E||_F * max(||K||_F, ||K*||_F)` (the first-order change of `ln T`
//! along the constraint for a relative change of `K` of one). The run is [`Status::Converged`]
//! when that measure is below the tolerance at the end, or when `ln T` has stalled (relative
//! change below [`GradientSettings::stall_tolerance`] over
//! [`GradientSettings::stall_iterations`] iterations) in the last barrier stage;
//! [`Status::MaxIterations`] otherwise.

use super::{
    DesignError, DesignResult, IterationRecord, Method, Objective, SolverInfo, Status,
    check_positive, trace_dual,
};
use crate::Mat;
use crate::linalg::{self, LinalgError, LyapunovSolver};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

/// Relative distance `(lambda - E) / lambda` to which the final boundary search drives an active
/// constraint (the result stays feasible: `0 <= lambda - E <= BOUNDARY_TOLERANCE * lambda`).
pub const BOUNDARY_TOLERANCE: f64 = 1e-9;

/// Smallest barrier weight used while following the central path to an active constraint.
const MU_FLOOR: f64 = 1e-20;

/// The solver of each barrier stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InnerSolver {
    /// [`InnerSolver::TrustRegionNewton`] when `K` has at most [`NEWTON_MAX_ENTRIES`] entries,
    /// [`InnerSolver::Lbfgs`] above (each CG step costs four Lyapunov solves, which does not pay
    /// off for large gains: on `rand_n20` Newton–CG takes ~6x longer than L-BFGS for the same `T`).
    Auto,
    /// Trust-region Newton–CG (Steihaug–Toint) with exact Hessian products: follows negative
    /// curvature, which `-ln T` has plenty of.
    TrustRegionNewton,
    /// L-BFGS with a weak-Wolfe line search (cheaper steps, no negative curvature).
    Lbfgs,
}

/// Largest number of gain entries for which [`InnerSolver::Auto`] picks Newton–CG.
pub const NEWTON_MAX_ENTRIES: usize = 64;

/// Settings of the barrier quasi-Newton method.
#[derive(Debug, Clone)]
pub struct GradientSettings {
    /// Regularisation `eps` of `W_eps` (Problem 2).
    pub epsilon: f64,
    /// Maximum quasi-Newton iterations, summed over all barrier stages and starting points.
    pub max_iterations: usize,
    /// Tolerance on the barrier-free KKT stationarity measure (see the module docs).
    pub tolerance: f64,
    /// Extra starting gains (e.g. the CCP's result, paper convention `u = K x`); infeasible ones
    /// are pulled toward `K*` until strictly feasible, non-stabilizing ones are skipped.
    pub warm_starts: Vec<Mat>,
    /// Also start from the Problem 1 optimum ([`trace_dual`]) pulled slightly inside.
    pub start_from_problem1: bool,
    /// L-BFGS memory (number of curvature pairs).
    pub memory: usize,
    /// Largest (first) barrier weight `mu_0`.
    pub mu_initial: f64,
    /// Smallest (last) barrier weight.
    pub mu_final: f64,
    /// Factor `< 1` by which `mu` decreases between stages.
    pub mu_decrease: f64,
    /// Maximum quasi-Newton iterations per barrier stage.
    pub stage_iterations: usize,
    /// Relative change of `ln T` (or of the barrier function) below which progress has stalled.
    pub stall_tolerance: f64,
    /// Consecutive stalled iterations that end a stage.
    pub stall_iterations: usize,
    /// The solver of each barrier stage.
    pub inner: InnerSolver,
    /// Maximum CG iterations (Hessian products) per trust-region Newton step.
    pub cg_iterations: usize,
    /// Precondition L-BFGS with the excess metric at `K*` (`dK -> R^-1 dK Z*^-1`, Lemma 1).
    pub precondition: bool,
    /// Record an [`IterationRecord`] for every iteration (costs one extra Lyapunov solve and two
    /// symmetric eigendecompositions per iteration).
    pub record_history: bool,
}

impl Default for GradientSettings {
    fn default() -> Self {
        Self {
            epsilon: 1e-4,
            max_iterations: 5000,
            tolerance: 1e-6,
            warm_starts: Vec::new(),
            start_from_problem1: true,
            memory: 20,
            mu_initial: 1.0,
            mu_final: 1e-9,
            mu_decrease: 0.1,
            stage_iterations: 500,
            stall_tolerance: 1e-9,
            stall_iterations: 5,
            inner: InnerSolver::Auto,
            cg_iterations: 50,
            precondition: true,
            record_history: true,
        }
    }
}

/// `T`, the excess and their gradients at one gain (the data the method works with).
#[derive(Debug, Clone)]
pub struct Gradients {
    /// `T(K) = tr(W_eps^-1 V^-1)`.
    pub t: f64,
    /// `E(K) = J_s(K) - J* = tr((P - P*) V)`.
    pub lq_excess: f64,
    /// `dT/dK` (same shape as `K`, Frobenius inner product).
    pub grad_t: Mat,
    /// `dJ_s/dK = dE/dK`.
    pub grad_lq: Mat,
}

/// `T`, `E` and their gradients at the gain `k` (paper convention `u = K x`), from five
/// Lyapunov solves (see the module docs). Fails when `A + BK` is not Hurwitz.
pub fn gradients(
    problem: &Problem,
    nominal: &Lqr,
    k: &Mat,
    epsilon: f64,
) -> Result<Gradients, DesignError> {
    check_positive("epsilon", epsilon)?;
    metrics::stabilizing_closed_loop(&problem.a, &problem.b, k)?;
    let ctx = Context::new(problem, nominal, f64::INFINITY, epsilon)?;
    let p = ctx.point(k.clone()).ok_or_else(|| {
        DesignError::Failed("W_eps is not positive definite at this gain".to_string())
    })?;
    let it = ctx.iterate(p)?;
    Ok(Gradients {
        t: it.p.t,
        lq_excess: it.p.excess,
        grad_t: it.gt,
        grad_lq: it.ge,
    })
}

/// The fixed data of one run.
struct Context<'a> {
    problem: &'a Problem,
    k_star: &'a Mat,
    v_inv: Mat,
    ctc_eps: Mat,
    ctc: Mat,
    lambda: f64,
    /// `(R, Z*, R^-1, Z*^-1)` of the metric `tr(Z* dK' R dK)` (Lemma 1), when preconditioning.
    metric: Option<(Mat, Mat, Mat, Mat)>,
}

/// An evaluated, stabilizing gain.
#[derive(Debug, Clone)]
struct Point {
    k: Mat,
    m: Mat,
    w: Mat,
    winv: Mat,
    t: f64,
    pt: Mat,
    excess: f64,
    /// Factorised `X -> M'X + XM`.
    adj: Arc<LyapunovSolver>,
}

/// A point with its gradients (an accepted iterate) and what Hessian products need.
#[derive(Debug, Clone)]
struct Iterate {
    p: Point,
    /// Factorised `X -> M X + X M'`.
    fwd: Arc<LyapunovSolver>,
    /// `L`: `M L + L M' + W^-1 V^-1 W^-1 = 0`.
    l: Mat,
    /// `S`: `M S + S M' + V = 0`.
    s: Mat,
    /// `grad T`.
    gt: Mat,
    /// `grad ln T`.
    glt: Mat,
    /// `grad E`.
    ge: Mat,
}

impl Iterate {
    fn ln_t(&self) -> f64 {
        self.p.t.ln()
    }
    fn slack(&self, lambda: f64) -> f64 {
        lambda - self.p.excess
    }
    /// Barrier function `phi_mu`.
    fn phi(&self, mu: f64, lambda: f64) -> f64 {
        phi(&self.p, mu, lambda)
    }
    /// `grad phi_mu = -grad ln T + mu grad E / g`.
    fn grad_phi(&self, mu: f64, lambda: f64) -> Mat {
        let g = self.slack(lambda);
        if mu == 0.0 || !g.is_finite() {
            -&self.glt
        } else {
            &self.ge * (mu / g) - &self.glt
        }
    }
}

fn phi(p: &Point, mu: f64, lambda: f64) -> f64 {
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
    fn new(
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
            k_star: &nominal.k,
            v_inv,
            ctc_eps,
            ctc,
            lambda,
            metric: None,
        })
    }

    /// Use the metric `tr(Z* dK' R dK)` of the excess at `K*` (Lemma 1: `E ~ tr(Z* K~'R K~)`),
    /// `Z*` solving `(A+BK*) Z + Z (A+BK*)' + V = 0`, as the preconditioner.
    fn with_metric(mut self) -> Result<Self, DesignError> {
        let pr = self.problem;
        let m = &pr.a + &pr.b * self.k_star;
        let z = linalg::lyap(&m, &pr.v)?.x;
        let z_inv = linalg::psd::spd_inverse(&z).ok_or(LinalgError::Singular { what: "Z*" })?;
        let r_inv = linalg::psd::spd_inverse(&pr.r).ok_or(LinalgError::Singular { what: "R" })?;
        self.metric = Some((pr.r.clone(), z, r_inv, z_inv));
        Ok(self)
    }

    /// The preconditioner `q -> R^-1 q Z*^-1` (identity without the metric).
    fn precondition(&self, q: &Mat) -> Mat {
        match &self.metric {
            Some((_, _, r_inv, z_inv)) => r_inv * q * z_inv,
            None => q.clone(),
        }
    }

    /// The metric inner product `tr(Z* a' R b)` (Frobenius without the metric).
    fn metric_dot(&self, a: &Mat, b: &Mat) -> f64 {
        match &self.metric {
            Some((r, z, _, _)) => a.dot(&(r * b * z)),
            None => a.dot(b),
        }
    }

    /// Evaluate `T` and `E` at `k`; `None` when `A + BK` is not Hurwitz (or a solve fails).
    fn point(&self, k: Mat) -> Option<Point> {
        let pr = self.problem;
        if !linalg::is_finite(&k) {
            return None;
        }
        let m = &pr.a + &pr.b * &k;
        let adj = LyapunovSolver::adjoint(&m).ok()?;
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
        })
    }

    /// The gradients at an evaluated point (two more Lyapunov solves, one factorisation).
    fn iterate(&self, p: Point) -> Result<Iterate, LinalgError> {
        let pr = self.problem;
        let fwd = LyapunovSolver::new(&p.m)?;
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
            fwd: Arc::new(fwd),
            l,
            s,
            gt,
            glt,
            ge,
        })
    }

    /// The Hessian of `phi_mu` applied to `d` (four Lyapunov solves with the stored
    /// factorisations): the directional derivatives of `W_eps`, `L`, `P~` and `S` along `d`.
    fn hess_vec(&self, it: &Iterate, d: &Mat, mu: f64) -> Result<Mat, LinalgError> {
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
        let dl = it
            .fwd
            .solve(&linalg::symmetrize(&(&bdl + bdl.transpose() + dg)))?
            .x;
        let dgt = (&bt * (&dw * &it.l + &p.w * &dl)) * -2.0;
        let dt = it.gt.dot(d);
        let dglt = dgt / p.t - &it.gt * (dt / (p.t * p.t));
        let mut hd = -dglt;
        let g = self.lambda - p.excess;
        if mu > 0.0 && g.is_finite() {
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
            let ds = it
                .fwd
                .solve(&linalg::symmetrize(&(&bds + bds.transpose())))?
                .x;
            let dge =
                (&pr.r * d + &bt * &dpt) * &it.s * 2.0 + (&pr.r * &kt + &bt * &p.pt) * &ds * 2.0;
            let de = it.ge.dot(d);
            hd += dge * (mu / g) + &it.ge * (mu * de / (g * g));
        }
        Ok(hd)
    }

    /// `max(||K||_F, ||K*||_F)` (1 when both vanish): the scale of the KKT measure.
    fn scale(&self, k: &Mat) -> f64 {
        let s = k.norm().max(self.k_star.norm());
        if s > 0.0 { s } else { 1.0 }
    }

    /// Multiplier estimate and the barrier-free KKT stationarity measure at an iterate.
    fn kkt(&self, it: &Iterate) -> (f64, f64) {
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

/// L-BFGS curvature memory (two-loop recursion, Nocedal & Wright Alg. 7.4).
struct Lbfgs {
    pairs: VecDeque<(Mat, Mat, f64)>,
    memory: usize,
}

impl Lbfgs {
    fn new(memory: usize) -> Self {
        Self {
            pairs: VecDeque::with_capacity(memory),
            memory: memory.max(1),
        }
    }
    fn clear(&mut self) {
        self.pairs.clear();
    }
    fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }
    fn push(&mut self, s: Mat, y: Mat) {
        let sy = s.dot(&y);
        if !(sy > 1e-12 * s.norm() * y.norm()) {
            return; // no positive curvature: skip (keeps the approximation positive definite)
        }
        if self.pairs.len() == self.memory {
            self.pairs.pop_front();
        }
        self.pairs.push_back((s, y, 1.0 / sy));
    }
    /// `-H grad`, with the initial matrix `H0 = gamma * precondition` scaled by the newest pair.
    fn direction(&self, grad: &Mat, precondition: impl Fn(&Mat) -> Mat) -> Mat {
        let mut q = grad.clone();
        let mut alphas = Vec::with_capacity(self.pairs.len());
        for (s, y, rho) in self.pairs.iter().rev() {
            let a = rho * s.dot(&q);
            q -= y * a;
            alphas.push(a);
        }
        let mut r = precondition(&q);
        if let Some((s, y, _)) = self.pairs.back() {
            let py = precondition(y);
            r *= s.dot(y) / y.dot(&py);
        }
        let mut q = r;
        for ((s, y, rho), a) in self.pairs.iter().zip(alphas.into_iter().rev()) {
            let b = rho * y.dot(&q);
            q += s * (a - b);
        }
        -q
    }
}

/// Bookkeeping shared by all starts.
struct Run<'a> {
    ctx: &'a Context<'a>,
    settings: &'a GradientSettings,
    start: Instant,
    iterations: usize,
    history: Vec<IterationRecord>,
    notes: Vec<String>,
}

/// How one start ended.
struct StartOutcome {
    best: Iterate,
    stalled: bool,
    budget_hit: bool,
}

impl Run<'_> {
    fn record(&mut self, p: &Point) {
        if !self.settings.record_history {
            return;
        }
        let weps_eigenvalues = linalg::sym_eigenvalues(&p.w);
        let w = p.adj.solve(&self.ctx.ctc).ok().map(|l| l.x);
        let n = p.m.nrows();
        let (trace_winv, gramian_eigenvalues) = match &w {
            Some(w) => (
                metrics::trace_inverse(w, &Mat::identity(n, n)),
                linalg::sym_eigenvalues(w),
            ),
            None => (None, Vec::new()),
        };
        self.history.push(IterationRecord {
            iteration: self.history.len(),
            trace_y: None,
            t: p.t,
            trace_winv,
            gramian_eigenvalues,
            weps_eigenvalues,
            lq_excess: p.excess,
            feasible: p.excess <= self.ctx.lambda,
            seconds: self.start.elapsed().as_secs_f64(),
        });
    }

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

    /// Run the barrier stages from one strictly feasible start (L-BFGS inner solver).
    fn optimise_lbfgs(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
        let s = self.settings;
        let lambda = self.ctx.lambda;
        let mut x = x0;
        // First barrier weight: the barrier's pull matches the objective's, mu ||grad E|| / g =
        // ||grad ln T|| (mu_initial at K*, where grad E = 0).
        let ge_norm = x.ge.norm();
        let mut mu = if ge_norm > 0.0 {
            (x.glt.norm() * x.slack(lambda) / ge_norm).clamp(s.mu_final, s.mu_initial)
        } else {
            s.mu_initial
        };
        let mut lbfgs = Lbfgs::new(s.memory);
        let mut best = x.clone();
        let stalled_final;
        loop {
            let mut stall = 0usize;
            let mut stage_it = 0usize;
            let mut stage_done = false;
            while !stage_done {
                if self.iterations >= s.max_iterations {
                    return Ok(StartOutcome {
                        best,
                        stalled: false,
                        budget_hit: true,
                    });
                }
                let gphi = x.grad_phi(mu, lambda);
                let scale = self.ctx.scale(&x.p.k);
                if gphi.norm() * scale <= 0.1 * s.tolerance {
                    stall = s.stall_iterations;
                    break;
                }
                let mut d = lbfgs.direction(&gphi, |q| self.ctx.precondition(q));
                if !(d.dot(&gphi) < 0.0) {
                    lbfgs.clear();
                    d = lbfgs.direction(&gphi, |q| self.ctx.precondition(q));
                }
                let alpha0 = if lbfgs.is_empty() {
                    (1e-2 * scale / d.norm()).min(1.0)
                } else {
                    1.0
                };
                let mut found = self.line_search(&x, &d, mu, alpha0)?;
                if found.is_none() && !lbfgs.is_empty() {
                    lbfgs.clear();
                    d = lbfgs.direction(&gphi, |q| self.ctx.precondition(q));
                    found = self.line_search(&x, &d, mu, (1e-2 * scale / d.norm()).min(1.0))?;
                }
                let Some((new, _wolfe)) = found else {
                    // No descent possible at working precision: the stage is done.
                    stall = s.stall_iterations;
                    break;
                };
                self.iterations += 1;
                stage_it += 1;
                let lt_change = (new.ln_t() - x.ln_t()).abs() / x.ln_t().abs().max(1.0);
                let f_old = x.phi(mu, lambda);
                let f_change = (f_old - new.phi(mu, lambda)).abs() / f_old.abs().max(1.0);
                lbfgs.push(&new.p.k - &x.p.k, new.grad_phi(mu, lambda) - gphi);
                self.record(&new.p);
                x = new;
                if x.p.t > best.p.t {
                    best = x.clone();
                }
                if lt_change.max(f_change) < s.stall_tolerance {
                    stall += 1;
                } else {
                    stall = 0;
                }
                stage_done = stall >= s.stall_iterations || stage_it >= s.stage_iterations;
            }
            let (nu, _) = self.ctx.kkt(&x);
            // Stop after mu_final, unless an active constraint is still farther than the final
            // boundary search should move (then keep following the central path).
            let far = nu > 0.0 && x.slack(lambda) > 10.0 * BOUNDARY_TOLERANCE * lambda;
            if mu <= s.mu_final * (1.0 + 1e-12) && !(far && mu > MU_FLOOR) {
                stalled_final = stall >= s.stall_iterations;
                break;
            }
            mu *= s.mu_decrease;
            if mu < s.mu_final && !far {
                mu = s.mu_final;
            }
        }
        // The last iterate is the most accurate on the central path; prefer it unless an earlier
        // one is better in T.
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome {
            best,
            stalled: stalled_final,
            budget_hit: false,
        })
    }

    /// Run the barrier stages from one strictly feasible start.
    fn optimise(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
        match self.settings.inner {
            InnerSolver::TrustRegionNewton => self.optimise_newton(x0),
            InnerSolver::Lbfgs => self.optimise_lbfgs(x0),
            InnerSolver::Auto if x0.p.k.len() <= NEWTON_MAX_ENTRIES => self.optimise_newton(x0),
            InnerSolver::Auto => self.optimise_lbfgs(x0),
        }
    }

    /// The first barrier weight: the barrier's pull matches the objective's,
    /// `mu ||grad E|| / g = ||grad ln T||` (`mu_initial` at `K*`, where `grad E = 0`).
    fn initial_mu(&self, x: &Iterate) -> f64 {
        let s = self.settings;
        let ge_norm = x.ge.norm();
        if ge_norm > 0.0 {
            (x.glt.norm() * x.slack(self.ctx.lambda) / ge_norm).clamp(s.mu_final, s.mu_initial)
        } else {
            s.mu_initial
        }
    }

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
    fn optimise_newton(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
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
        let stalled_final;
        loop {
            let mut stall = 0usize;
            let mut stage_it = 0usize;
            loop {
                if self.iterations >= s.max_iterations {
                    return Ok(StartOutcome {
                        best,
                        stalled: false,
                        budget_hit: true,
                    });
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
                    self.record(&new.p);
                    x = new;
                    if x.p.t > best.p.t {
                        best = x.clone();
                    }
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
            if mu <= s.mu_final * (1.0 + 1e-12) && !(far && mu > MU_FLOOR) {
                stalled_final = stall >= s.stall_iterations;
                break;
            }
            mu *= s.mu_decrease;
            if mu < s.mu_final && !far {
                mu = s.mu_final;
            }
            radius = radius.max(1e-3 * unit);
        }
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome {
            best,
            stalled: stalled_final,
            budget_hit: false,
        })
    }

    /// Move an iterate whose constraint is active onto the boundary `E = lambda` along
    /// `grad ln T` (falling back to `grad E`), keeping `0 <= lambda - E <= tol lambda`.
    fn push_to_boundary(&mut self, x: &Iterate) -> Option<Iterate> {
        let lambda = self.ctx.lambda;
        let tol = 0.5 * BOUNDARY_TOLERANCE * lambda;
        for dir in [&x.glt, &x.ge] {
            let dn = dir.norm();
            let slope = x.ge.dot(dir);
            if !(dn > 0.0 && slope > 0.0) {
                continue;
            }
            let h = |p: &Point| p.excess - lambda;
            let g0 = x.slack(lambda);
            // Bracket: lo feasible (h < 0), hi infeasible or h >= 0.
            let (mut t_lo, mut h_lo) = (0.0, -g0);
            let mut lo_point = x.p.clone();
            let mut t_hi = f64::NAN;
            let mut h_hi = f64::NAN;
            let mut t = g0 / slope;
            for _ in 0..60 {
                match self.ctx.point(&x.p.k + dir * t) {
                    Some(p) if h(&p) < 0.0 => {
                        (t_lo, h_lo) = (t, h(&p));
                        lo_point = p;
                        t *= 2.0;
                    }
                    Some(p) => {
                        (t_hi, h_hi) = (t, h(&p));
                        break;
                    }
                    None => {
                        t_hi = t;
                        break;
                    }
                }
            }
            if t_hi.is_nan() {
                continue;
            }
            // Illinois regula falsi (bisection when the far end is not stabilizing).
            let mut w_lo = h_lo; // possibly down-weighted copies for the Illinois step
            let mut w_hi = h_hi;
            let mut last = 0i32;
            for _ in 0..200 {
                if -h_lo <= tol {
                    break;
                }
                let mut tn = 0.5 * (t_lo + t_hi);
                if w_hi.is_finite() {
                    let c = t_lo - w_lo * (t_hi - t_lo) / (w_hi - w_lo);
                    if c > t_lo && c < t_hi {
                        tn = c;
                    }
                }
                if !(tn > t_lo && tn < t_hi) {
                    break;
                }
                match self.ctx.point(&x.p.k + dir * tn) {
                    Some(p) if h(&p) < 0.0 => {
                        (t_lo, h_lo) = (tn, h(&p));
                        w_lo = h_lo;
                        lo_point = p;
                        if last == -1 {
                            w_hi *= 0.5;
                        }
                        last = -1;
                    }
                    Some(p) => {
                        (t_hi, w_hi) = (tn, h(&p));
                        if last == 1 {
                            w_lo *= 0.5;
                        }
                        last = 1;
                    }
                    None => {
                        t_hi = tn;
                        w_hi = f64::NAN;
                        last = 0;
                    }
                }
            }
            if -h_lo <= tol && lo_point.t >= x.p.t {
                return self.ctx.iterate(lo_point).ok();
            }
        }
        None
    }
}

/// Pull a gain toward `K*` along the segment until it is stabilizing with `E <= frac lambda`.
fn pull_inside(ctx: &Context, k: &Mat, frac: f64) -> Option<Point> {
    let d = k - ctx.k_star;
    let mut theta = 1.0;
    for _ in 0..60 {
        if let Some(p) = ctx.point(ctx.k_star + &d * theta)
            && p.excess <= frac * ctx.lambda
        {
            return Some(p);
        }
        theta *= 0.8;
    }
    None
}

/// Solve Problem 2 by the barrier quasi-Newton method. `nominal` is the LQR design of `problem`.
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &GradientSettings,
) -> Result<DesignResult, DesignError> {
    check_positive("lambda", lambda)?;
    check_positive("epsilon", settings.epsilon)?;
    let start = Instant::now();
    let mut ctx = Context::new(problem, nominal, lambda, settings.epsilon)?;
    if settings.precondition {
        ctx = ctx.with_metric()?;
    }
    let mut run = Run {
        ctx: &ctx,
        settings,
        start,
        iterations: 0,
        history: Vec::new(),
        notes: Vec::new(),
    };

    // Starting points: K*, the Problem 1 optimum, the warm starts.
    let k0 = ctx
        .point(nominal.k.clone())
        .ok_or_else(|| DesignError::Failed("W_eps is not positive definite at K*".to_string()))?;
    run.record(&k0);
    let mut starts: Vec<(String, Point)> = vec![("K*".to_string(), k0)];
    if settings.start_from_problem1 {
        let ds = trace_dual::DualSettings {
            epsilon: Some(settings.epsilon),
            ..Default::default()
        };
        match trace_dual::solve(problem, nominal, lambda, &ds) {
            Ok(r) => match pull_inside(&ctx, &r.metrics.k, 0.9) {
                Some(p) => starts.push(("the Problem 1 optimum".to_string(), p)),
                None => run
                    .notes
                    .push("the Problem 1 optimum could not be used as a start".to_string()),
            },
            Err(e) => run.notes.push(format!("Problem 1 start skipped: {e}")),
        }
    }
    for (i, k) in settings.warm_starts.iter().enumerate() {
        let ok_shape = k.nrows() == problem.m() && k.ncols() == problem.n();
        match ok_shape.then(|| pull_inside(&ctx, k, 1.0 - 1e-6)).flatten() {
            Some(p) => starts.push((format!("warm start {}", i + 1), p)),
            None => run.notes.push(format!(
                "warm start {} skipped (wrong shape, or no stabilizing feasible point toward K*)",
                i + 1
            )),
        }
    }

    let mut best: Option<(String, StartOutcome)> = None;
    let mut any_budget_hit = false;
    for (name, p) in starts {
        let it = ctx.iterate(p)?;
        let out = run.optimise(it)?;
        any_budget_hit |= out.budget_hit;
        let better = best.as_ref().is_none_or(|(_, b)| out.best.p.t > b.best.p.t);
        if better {
            best = Some((name, out));
        }
    }
    let Some((name, mut out)) = best else {
        return Err(DesignError::Failed("no starting point".to_string()));
    };

    // Finish on the boundary when the constraint is active.
    let (nu, _) = ctx.kkt(&out.best);
    if nu > 0.0
        && let Some(b) = run.push_to_boundary(&out.best)
    {
        out.best = b;
        run.record(&out.best.p);
    }
    let (nu, kkt) = ctx.kkt(&out.best);
    run.notes.push(format!(
        "best start: {name}; KKT stationarity {kkt:.2e}, multiplier estimate {nu:.3e}"
    ));
    // A stall only counts as convergence near a KKT point: an ill-conditioned crawl with a large
    // stationarity measure is reported as not converged, never as a certified optimum.
    let mut status =
        if kkt <= settings.tolerance || (out.stalled && kkt <= 1e3 * settings.tolerance) {
            Status::Converged
        } else {
            Status::MaxIterations
        };
    if status == Status::MaxIterations {
        run.notes.push(format!(
            "stopped {} with KKT stationarity {kkt:.2e} > tolerance {:.1e}",
            if any_budget_hit {
                "at the iteration limit"
            } else {
                "before the barrier path converged"
            },
            settings.tolerance
        ));
    }

    let k = out.best.p.k.clone();
    let m = metrics::evaluate(problem, nominal, &k, Some(settings.epsilon))?;
    let slack = lambda - m.lq_excess;
    if slack < -1e-9 * lambda {
        status = Status::NotCertified;
        run.notes.push(format!(
            "constraint violated on recomputation: slack {slack:.3e}"
        ));
    }
    Ok(DesignResult {
        objective: Objective::TraceInverse,
        method: Method::Gradient,
        lambda,
        status,
        constraint_slack: slack,
        dual_multiplier: None,
        solver: SolverInfo {
            iterations: run.iterations,
            primal_residual: None,
            dual_residual: None,
            solve_seconds: start.elapsed().as_secs_f64(),
            riccati_solves: None,
        },
        metrics: m,
        history: settings.record_history.then_some(run.history),
        notes: run.notes,
    })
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
