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
//! minimised for each `mu` from the previous minimiser. Starting points: `K*`, the Problem 1
//! optimum pulled slightly inside, and optional warm starts such as the CCP's result; they run
//! in parallel ([`GradientSettings::parallel_starts`]) and the best feasible result is returned.
//! A final 1-D search along `grad ln T` puts the excess on `lambda` to within
//! [`BOUNDARY_TOLERANCE`] (relative) when the constraint is active.
//!
//! **Inner solver** ([`InnerSolver::Auto`]). For gains with at most [`NEWTON_MAX_ENTRIES`]
//! entries a trust-region Newton–CG method (Steihaug–Toint) with exact Hessian products
//! ([`InnerSolver::TrustRegionNewton`]): `-ln T` has many directions of negative curvature (at an
//! L-BFGS end point on `rand_n20`, about 40% of the Hessian's eigenvalues are negative, the rest
//! span 1e-8..1e4), which only Newton–CG follows. The trust region is measured in the excess
//! metric `tr(Z* dK' R dK)` of Lemma 1 plus the constraint normal scaled by the slack (see
//! `TrNorm`), which is also the CG preconditioner. Above, where each CG step's four Lyapunov
//! solves do not pay off (~15x slower than L-BFGS on `rand_n20` for the same `T`), a
//! primal-dual L-BFGS ([`InnerSolver::Lbfgs`], memory [`GradientSettings::memory`], preconditioned
//! by the excess metric): the quasi-Newton matrix models the Lagrangian `-ln T + (mu / g) E`,
//! the barrier's rank-one term `(mu / g^2) grad E grad E'` is added exactly (Sherman–Morrison),
//! and a weak-Wolfe line search keeps every trial stabilizing and strictly feasible. Once the
//! constraint is nearly active at `mu <= boundary_switch_mu`, the run continues by an active-set
//! phase on the boundary (steps in the tangent space of `E = lambda`, restored into the band
//! [`ACTIVE_BAND`] by a secant iteration), because straight barrier steps along the curved
//! boundary stay short (on `rand_n40`, 3.5 evaluations per iteration at `mu <= 1e-5` against
//! 1.7 with the boundary phase, and a higher `T` after 5000 iterations).
//!
//! **Cost per iteration.** One evaluation of a gain is one real Schur form of `M`, shared by the
//! solves with `M` and with `M'` ([`LyapunovSolver::pair`]), and two Lyapunov solves (`W_eps`,
//! `P~`); an accepted iterate adds two solves for the gradients. About 1.2 to 1.8 evaluations
//! per iteration on the random family.
//!
//! **Gradients** (two Lyapunov solves besides the two that evaluate `T` and `E`):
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
//! changes between stages, the boundary phase restores feasibility inside the line search, and
//! the stopping rule is the barrier-free KKT measure of Problem 2. Steihaug–Toint CG and a
//! two-loop L-BFGS are short and keep all of that explicit.
//!
//! **Stopping.** With `nu = max(0, <grad ln T, grad E> / ||grad E||^2)` when the constraint is
//! (nearly) active and `nu = 0` otherwise, the KKT stationarity measure of Problem 2 is
//! `||grad ln T - nu grad E||_F * max(||K||_F, ||K*||_F)` (the first-order change of `ln T`
//! along the constraint for a relative change of `K` of one). A start ends when its last barrier
//! stage (or the boundary phase) stalls (relative change below
//! [`GradientSettings::stall_tolerance`] over [`GradientSettings::stall_iterations`]
//! iterations), when `T` grew by less than [`GradientSettings::progress_tolerance`] over
//! [`GradientSettings::progress_window`] iterations (L-BFGS; `T` crawls for thousands of
//! iterations on these ill-conditioned problems), or at [`GradientSettings::max_iterations`] or
//! [`GradientSettings::time_limit`]. The result is [`Status::Converged`] when the KKT measure is
//! below the tolerance, or below 1000x the tolerance after a stall of the last stage; otherwise
//! [`Status::TimeLimit`] or [`Status::MaxIterations`] if a start was cut short by its budget, and
//! [`Status::Stalled`] if not. In every case the best feasible gain found is returned.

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
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Relative distance `(lambda - E) / lambda` to which the final boundary search drives an active
/// constraint (the result stays feasible: `0.1 <= (lambda - E) / (BOUNDARY_TOLERANCE lambda)
/// <= 0.5`, so rounding in a recomputed excess cannot make it infeasible).
pub const BOUNDARY_TOLERANCE: f64 = 1e-9;

/// Smallest barrier weight used while following the central path to an active constraint.
const MU_FLOOR: f64 = 1e-20;

/// The solver of each barrier stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InnerSolver {
    /// [`InnerSolver::TrustRegionNewton`] when `K` has at most [`NEWTON_MAX_ENTRIES`] entries,
    /// [`InnerSolver::Lbfgs`] above (each CG step costs four Lyapunov solves, which does not pay
    /// off for large gains: on `rand_n20` Newton–CG takes ~15x longer than L-BFGS for the same
    /// `T`).
    Auto,
    /// Trust-region Newton–CG (Steihaug–Toint) with exact Hessian products: follows negative
    /// curvature, which `-ln T` has plenty of.
    TrustRegionNewton,
    /// Primal-dual L-BFGS with a weak-Wolfe line search, then the active-set boundary phase
    /// (cheaper steps, no negative curvature).
    Lbfgs,
}

/// Relative width of the band `[lambda (1 - ACTIVE_BAND), lambda)` in which the boundary
/// phase treats the constraint as active (the final boundary search tightens it to
/// [`BOUNDARY_TOLERANCE`]).
pub const ACTIVE_BAND: f64 = 1e-7;

/// Iterations of each start recorded one by one in the history (then every 10th and every
/// 100th, [`GradientSettings::record_history`]).
pub const HISTORY_DENSE: usize = 200;

/// Largest number of gain entries for which [`InnerSolver::Auto`] picks Newton–CG.
pub const NEWTON_MAX_ENTRIES: usize = 64;

/// Settings of the barrier quasi-Newton method.
#[derive(Debug, Clone)]
pub struct GradientSettings {
    /// Regularisation `eps` of `W_eps` (Problem 2).
    pub epsilon: f64,
    /// Maximum quasi-Newton iterations per starting point (summed over its barrier stages);
    /// [`DesignResult`]'s `solver.iterations` is the total over all starts.
    pub max_iterations: usize,
    /// Wall-clock budget of the whole solve (checked before every iteration of every start; the
    /// Problem 1 start's dual search, the final boundary search and the re-evaluation of the
    /// result come on top). When it cuts a start short the status is [`Status::TimeLimit`]
    /// (unless the best result is certified anyway) and the best feasible iterate is returned.
    pub time_limit: Option<Duration>,
    /// Run the starting points in parallel (rayon). Each start is deterministic, so the result
    /// is the same as sequentially unless the time limit intervenes.
    pub parallel_starts: bool,
    /// Progress rule (L-BFGS): a start stops when the best `T` has grown by less than this
    /// factor (relative, `ln T` difference) over the last
    /// [`GradientSettings::progress_window`] iterations, in the boundary phase or with the
    /// barrier weight below 1% of it (the barrier then holds back much less than this fraction
    /// of `T`).
    pub progress_tolerance: f64,
    /// Window (iterations) of the progress rule.
    pub progress_window: usize,
    /// L-BFGS: once a barrier stage with `mu` at or below this ends with the objective pushing
    /// against a nearly active constraint (`<grad ln T, grad E> > 0`, slack at most 10% of
    /// `lambda`), continue by the active-set boundary phase (`None`: barrier stages to the end).
    pub boundary_switch_mu: Option<f64>,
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
    /// Record [`IterationRecord`]s: each start's starting point, its first [`HISTORY_DENSE`]
    /// iterations, then every 10th up to `10 HISTORY_DENSE`, then every 100th, and the final
    /// boundary point (each record costs one extra Lyapunov solve and two symmetric
    /// eigendecompositions). `iteration` counts across the starts in order (start `k`'s
    /// iterations follow start `k - 1`'s).
    pub record_history: bool,
}

impl Default for GradientSettings {
    fn default() -> Self {
        Self {
            epsilon: 1e-4,
            max_iterations: 5000,
            time_limit: None,
            parallel_starts: true,
            progress_tolerance: 1e-3,
            progress_window: 100,
            boundary_switch_mu: Some(1e-3),
            tolerance: 1e-6,
            warm_starts: Vec::new(),
            start_from_problem1: true,
            memory: 100,
            mu_initial: 0.1,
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
    nominal: &'a Lqr,
    k_star: &'a Mat,
    v_inv: Mat,
    ctc_eps: Mat,
    ctc: Mat,
    lambda: f64,
    /// `(R, Z*, R^-1, Z*^-1)` of the metric `tr(Z* dK' R dK)` (Lemma 1), when preconditioning.
    metric: Option<(Mat, Mat, Mat, Mat)>,
    /// Number of gains evaluated (each one real Schur form and two Lyapunov solves).
    evaluations: AtomicUsize,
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
    /// Factorised `X -> M X + X M'` (the same Schur form, [`LyapunovSolver::pair`]).
    fwd: Arc<LyapunovSolver>,
}

/// A point with its gradients (an accepted iterate) and what Hessian products need.
#[derive(Debug, Clone)]
struct Iterate {
    p: Point,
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
    fn iterate(&self, p: Point) -> Result<Iterate, LinalgError> {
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
        let dl = p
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
            let ds = p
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
    /// `H v`, with the initial matrix `H0 = gamma * precondition` scaled by the newest pair.
    fn apply(&self, v: &Mat, precondition: impl Fn(&Mat) -> Mat) -> Mat {
        let [hv] = self.apply_many([v], precondition);
        hv
    }

    /// `H v` for several vectors in one pass over the stored pairs (the pairs are the memory
    /// traffic: 2 x memory x the gain size).
    fn apply_many<const N: usize>(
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

/// Bookkeeping of one start (starts may run in parallel, each with its own `Run`).
struct Run<'a> {
    ctx: &'a Context<'a>,
    settings: &'a GradientSettings,
    /// Start of the whole solve (history times and the time limit are measured from it).
    start: Instant,
    /// `start + time_limit`.
    deadline: Option<Instant>,
    iterations: usize,
    history: Vec<IterationRecord>,
    notes: Vec<String>,
}

/// Why one start stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    /// The barrier path was followed to its last stage, which converged by its own rule.
    Converged,
    /// The last barrier stage ended at [`GradientSettings::stage_iterations`].
    StageCap,
    /// The relative gain of `T` over [`GradientSettings::progress_window`] iterations fell
    /// below [`GradientSettings::progress_tolerance`] with the barrier weight already below it.
    Progress,
    /// [`GradientSettings::max_iterations`].
    MaxIterations,
    /// [`GradientSettings::time_limit`].
    TimeLimit,
}

impl Stop {
    fn describe(self) -> &'static str {
        match self {
            Stop::Converged => "last barrier stage converged",
            Stop::StageCap => "last barrier stage at its iteration cap",
            Stop::Progress => "T stopped improving",
            Stop::MaxIterations => "iteration limit",
            Stop::TimeLimit => "time limit",
        }
    }
}

/// How one start ended.
struct StartOutcome {
    best: Iterate,
    stop: Stop,
}

/// How a barrier stage ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StageEnd {
    /// Converged to the stage's accuracy (barrier-function decrease below `mu`, or a
    /// stationary point, or no descent at working precision).
    Converged,
    /// [`GradientSettings::stage_iterations`].
    Cap,
    /// The start is over (budget, time, or progress rule).
    Stop(Stop),
}

impl Run<'_> {
    /// Record an accepted iterate, thinned as in [`GradientSettings::record_history`].
    fn record_iterate(&mut self, p: &Point) {
        let stride = match self.iterations {
            i if i <= HISTORY_DENSE => 1,
            i if i <= 10 * HISTORY_DENSE => 10,
            _ => 100,
        };
        if self.iterations.is_multiple_of(stride) {
            self.record(p);
        }
    }

    /// Record a point as iteration `self.iterations` of this start.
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
            iteration: self.iterations,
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

    /// The iteration or time budget, checked before every iteration.
    fn out_of_budget(&self) -> Option<Stop> {
        if self.iterations >= self.settings.max_iterations {
            Some(Stop::MaxIterations)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(Stop::TimeLimit)
        } else {
            None
        }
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
    fn optimise_lbfgs(&mut self, x0: Iterate) -> Result<StartOutcome, DesignError> {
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
                self.record_iterate(&new.p);
                x = new;
                if x.p.t > best.p.t {
                    best = x.clone();
                }
                if (f_old - f_new).abs() < s.stall_tolerance * f_old.abs().max(1.0) {
                    stall += 1;
                } else {
                    stall = 0;
                }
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
            if mu <= s.mu_final * (1.0 + 1e-12) && !(far && mu > MU_FLOOR) {
                break if end == StageEnd::Cap {
                    Stop::StageCap
                } else {
                    Stop::Converged
                };
            }
            mu *= s.mu_decrease;
            if mu < s.mu_final && !far {
                mu = s.mu_final;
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

    /// The boundary phase (active-set L-BFGS, no barrier), continuing from the barrier stages'
    /// iterate `x`, L-BFGS memory and progress window: minimise `f = -ln T` subject to
    /// `E <= lambda` with the constraint either inactive (plain L-BFGS steps, cut at the
    /// boundary) or active (steps in the `H`-tangent space of `E = lambda`, `H` the L-BFGS
    /// operator, pulled back into the band `[lambda (1 - ACTIVE_BAND), lambda)` along `H grad E`
    /// by a secant iteration). On the boundary a straight barrier step is cut short by the
    /// constraint's curvature (at `rand_n40`, 3.5 evaluations per iteration at `mu <= 1e-5`);
    /// the restoration takes about one extra evaluation per step.
    fn boundary_phase(
        &mut self,
        x0: Iterate,
        mut lbfgs: Lbfgs,
        mut best: Iterate,
        mut best_ln_t: VecDeque<f64>,
    ) -> Result<StartOutcome, DesignError> {
        let s = self.settings;
        let lambda = self.ctx.lambda;
        let constrained = lambda.is_finite();
        // The band [lambda - band, lambda) counts as "on the boundary".
        let band = ACTIVE_BAND * lambda;
        let mut x = x0;
        let mut stall = 0usize;
        let pre = |q: &Mat| self.ctx.precondition(q);
        let stop = loop {
            if let Some(stop) = self.out_of_budget() {
                break stop;
            }
            let scale = self.ctx.scale(&x.p.k);
            let fgrad = -&x.glt;
            let hg = lbfgs.apply(&fgrad, pre);
            let on_boundary = constrained && x.slack(lambda) <= band;
            // Multiplier of `min f s.t. E <= lambda` in the H metric; the constraint stays active
            // only while it holds the iterate back (nu > 0).
            let mut active = None;
            if on_boundary {
                let ha = lbfgs.apply(&x.ge, pre);
                let aha = x.ge.dot(&ha);
                if aha > 0.0 {
                    let nu = -x.ge.dot(&hg) / aha;
                    if nu > 0.0 {
                        active = Some((nu, ha));
                    }
                }
            }
            let (nu, d, normal) = match active {
                Some((nu, ha)) => (nu, -(&hg + &ha * nu), Some(ha)),
                None => (0.0, -hg, None),
            };
            let lag_grad = &fgrad + &x.ge * nu;
            if lag_grad.norm() * scale <= 0.1 * s.tolerance {
                break Stop::Converged;
            }
            let slope = fgrad.dot(&d);
            if !(slope < 0.0) {
                if lbfgs.is_empty() {
                    break Stop::Converged;
                }
                lbfgs.clear();
                continue;
            }
            let alpha0 = if lbfgs.is_empty() {
                (1e-2 * scale / d.norm()).min(1.0)
            } else {
                1.0
            };
            let Some(new) = self.active_line_search(&x, &d, slope, normal.as_ref(), alpha0) else {
                if lbfgs.is_empty() {
                    // No descent at working precision even along the preconditioned gradient.
                    break Stop::Converged;
                }
                lbfgs.clear();
                continue;
            };
            let new = self.ctx.iterate(new)?;
            self.iterations += 1;
            // Curvature pair of the Lagrangian f + nu E (nu of this step).
            let y = (&new.ge - &x.ge) * nu - (&new.glt - &x.glt);
            lbfgs.push(&new.p.k - &x.p.k, y);
            let f_old = -x.ln_t();
            let f_new = -new.ln_t();
            self.record_iterate(&new.p);
            x = new;
            if x.p.t > best.p.t {
                best = x.clone();
            }
            if (f_old - f_new).abs() < s.stall_tolerance * f_old.abs().max(1.0) {
                stall += 1;
            } else {
                stall = 0;
            }
            if stall >= s.stall_iterations {
                break Stop::Converged;
            }
            best_ln_t.push_back(best.ln_t());
            if best_ln_t.len() > s.progress_window + 1 {
                best_ln_t.pop_front();
            }
            if best_ln_t.len() > s.progress_window
                && best_ln_t.back().copied().unwrap_or(0.0)
                    - best_ln_t.front().copied().unwrap_or(0.0)
                    < s.progress_tolerance
            {
                break Stop::Progress;
            }
        };
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome { best, stop })
    }

    /// Backtracking (Armijo) search along `d` for the active-set method. With `normal = Some(v)`
    /// (active constraint) each trial `K + alpha d` is restored onto the boundary along `v`;
    /// otherwise a trial beyond the boundary is replaced by the boundary point on the segment.
    fn active_line_search(
        &self,
        x: &Iterate,
        d: &Mat,
        slope: f64,
        normal: Option<&Mat>,
        alpha0: f64,
    ) -> Option<Point> {
        const C1: f64 = 1e-4;
        let lambda = self.ctx.lambda;
        let f0 = -x.ln_t();
        let min_alpha = 1e-15 * self.ctx.scale(&x.p.k) / d.norm();
        let mut alpha = alpha0;
        while alpha > min_alpha {
            let trial = &x.p.k + d * alpha;
            let cand = match normal {
                Some(v) => self.restore(trial, v, &x.ge),
                None => match self.ctx.point(trial) {
                    Some(p) if p.excess < lambda => Some(p),
                    Some(_) => self.boundary_on_segment(x, d, alpha),
                    None => None,
                },
            };
            if let Some(p) = cand {
                let f = -p.t.ln();
                if f <= f0 + C1 * alpha * slope {
                    return Some(p);
                }
                // Quadratic interpolation of the decrease, safeguarded.
                let denom = 2.0 * (f - f0 - slope * alpha);
                let aq = if denom > 0.0 {
                    -slope * alpha * alpha / denom
                } else {
                    0.5 * alpha
                };
                alpha = aq.clamp(0.1 * alpha, 0.5 * alpha);
            } else {
                alpha *= 0.25;
            }
        }
        None
    }

    /// Move `k` onto the boundary band along `v` (secant iteration on `E(k + beta v) = target`,
    /// started from the linearisation with `grad E` at the previous iterate).
    fn restore(&self, k: Mat, v: &Mat, ge: &Mat) -> Option<Point> {
        let lambda = self.ctx.lambda;
        let band = ACTIVE_BAND * lambda;
        let (target, half) = (lambda - 0.55 * band, 0.45 * band);
        let p0 = self.ctx.point(k.clone())?;
        let e0 = p0.excess - target;
        if e0.abs() <= half {
            return Some(p0);
        }
        let slope = ge.dot(v);
        if !(slope > 0.0) {
            return None;
        }
        let (mut b_prev, mut e_prev) = (0.0, e0);
        let mut b = -e0 / slope;
        for _ in 0..8 {
            let p = self.ctx.point(&k + v * b)?;
            let e = p.excess - target;
            if e.abs() <= half {
                return Some(p);
            }
            let denom = e - e_prev;
            if denom == 0.0 {
                return None;
            }
            let next = b - e * (b - b_prev) / denom;
            (b_prev, e_prev) = (b, e);
            b = next;
        }
        None
    }

    /// The point on `x + t d`, `0 < t < alpha`, where the excess enters the boundary band
    /// (regula falsi; `K + alpha d` is stabilizing and beyond the boundary).
    fn boundary_on_segment(&self, x: &Iterate, d: &Mat, alpha: f64) -> Option<Point> {
        let lambda = self.ctx.lambda;
        let band = ACTIVE_BAND * lambda;
        let (target, half) = (lambda - 0.55 * band, 0.45 * band);
        let (mut lo, mut e_lo) = (0.0, x.p.excess - target);
        let (mut hi, mut e_hi) = (alpha, f64::NAN);
        let mut side = 0i32;
        for _ in 0..40 {
            let t = if e_hi.is_finite() {
                let c = lo - e_lo * (hi - lo) / (e_hi - e_lo);
                if c > lo && c < hi { c } else { 0.5 * (lo + hi) }
            } else {
                0.5 * (lo + hi)
            };
            let p = self.ctx.point(&x.p.k + d * t);
            match p {
                Some(p) if (p.excess - target).abs() <= half => return Some(p),
                Some(p) if p.excess < target => {
                    (lo, e_lo) = (t, p.excess - target);
                    if side == -1 {
                        e_hi *= 0.5;
                    }
                    side = -1;
                }
                Some(p) => {
                    (hi, e_hi) = (t, p.excess - target);
                    if side == 1 {
                        e_lo *= 0.5;
                    }
                    side = 1;
                }
                None => {
                    hi = t;
                    e_hi = f64::NAN;
                    side = 0;
                }
            }
        }
        None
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
                    self.record_iterate(&new.p);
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
                break if stall >= s.stall_iterations {
                    Stop::Converged
                } else {
                    Stop::StageCap
                };
            }
            mu *= s.mu_decrease;
            if mu < s.mu_final && !far {
                mu = s.mu_final;
            }
            radius = radius.max(1e-3 * unit);
        };
        if x.p.t >= best.p.t {
            best = x;
        }
        Ok(StartOutcome { best, stop })
    }

    /// Move an iterate whose constraint is active onto the boundary `E = lambda` along
    /// `grad ln T` (falling back to `grad E`), keeping `0 <= lambda - E <= tol lambda`.
    fn push_to_boundary(&mut self, x: &Iterate) -> Option<Iterate> {
        let lambda = self.ctx.lambda;
        // Aim at lambda (1 - BOUNDARY_TOLERANCE / 10), to within 0.4 BOUNDARY_TOLERANCE: the
        // margin keeps the result feasible when the excess is recomputed by another formula
        // (rounding differences ~1e-13 lambda).
        let margin = 0.1 * BOUNDARY_TOLERANCE * lambda;
        let tol = 0.4 * BOUNDARY_TOLERANCE * lambda;
        let lambda = lambda - margin;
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

/// A starting point, resolved inside its (possibly parallel) run.
enum StartSpec<'k> {
    KStar,
    Problem1,
    Warm(usize, &'k Mat),
}

/// One start's run and result (`None` when the start could not be used).
struct StartRun<'a> {
    name: String,
    run: Run<'a>,
    outcome: Option<StartOutcome>,
}

/// Resolve one starting point and optimise from it.
fn run_start<'a>(
    ctx: &'a Context<'a>,
    settings: &'a GradientSettings,
    start: Instant,
    k0: &Point,
    spec: StartSpec<'_>,
) -> StartRun<'a> {
    let pr = ctx.problem;
    let mut run = Run {
        ctx,
        settings,
        start,
        deadline: settings.time_limit.map(|d| start + d),
        iterations: 0,
        history: Vec::new(),
        notes: Vec::new(),
    };
    let (name, point) = match spec {
        StartSpec::KStar => ("K*".to_string(), Some(k0.clone())),
        StartSpec::Problem1 => {
            let ds = trace_dual::DualSettings {
                epsilon: Some(settings.epsilon),
                ..Default::default()
            };
            let name = "the Problem 1 optimum".to_string();
            match trace_dual::solve(pr, ctx.nominal, ctx.lambda, &ds) {
                Ok(r) => {
                    let p = pull_inside(ctx, &r.metrics.k, 0.9);
                    if p.is_none() {
                        run.notes
                            .push("the Problem 1 optimum could not be used as a start".to_string());
                    }
                    (name, p)
                }
                Err(e) => {
                    run.notes.push(format!("Problem 1 start skipped: {e}"));
                    (name, None)
                }
            }
        }
        StartSpec::Warm(i, k) => {
            let ok_shape = k.nrows() == pr.m() && k.ncols() == pr.n();
            let p = ok_shape.then(|| pull_inside(ctx, k, 1.0 - 1e-6)).flatten();
            if p.is_none() {
                run.notes.push(format!(
                    "warm start {} skipped (wrong shape, or no stabilizing feasible point toward K*)",
                    i + 1
                ));
            }
            (format!("warm start {}", i + 1), p)
        }
    };
    let outcome = point.and_then(|p| {
        run.record(&p);
        let out = ctx
            .iterate(p)
            .map_err(DesignError::from)
            .and_then(|it| run.optimise(it));
        match out {
            Ok(o) => Some(o),
            Err(e) => {
                run.notes.push(format!("start {name} failed: {e}"));
                None
            }
        }
    });
    StartRun { name, run, outcome }
}

/// Solve Problem 2 by the barrier quasi-Newton method. `nominal` is the LQR design of `problem`.
///
/// The starts (`K*`, the Problem 1 optimum, the warm starts) are independent; with
/// [`GradientSettings::parallel_starts`] they run on rayon's pool (two at a time on two cores),
/// each deterministic, so the result does not depend on the scheduling (unless the time limit
/// cuts a start short).
pub fn solve(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    settings: &GradientSettings,
) -> Result<DesignResult, DesignError> {
    use rayon::prelude::*;
    check_positive("lambda", lambda)?;
    check_positive("epsilon", settings.epsilon)?;
    if let Some(d) = settings.time_limit {
        check_positive("time_limit (seconds)", d.as_secs_f64())?;
    }
    let start = Instant::now();
    let mut ctx = Context::new(problem, nominal, lambda, settings.epsilon)?;
    if settings.precondition {
        ctx = ctx.with_metric()?;
    }
    let k0 = ctx
        .point(nominal.k.clone())
        .ok_or_else(|| DesignError::Failed("W_eps is not positive definite at K*".to_string()))?;

    let mut specs = vec![StartSpec::KStar];
    if settings.start_from_problem1 {
        specs.push(StartSpec::Problem1);
    }
    specs.extend(
        settings
            .warm_starts
            .iter()
            .enumerate()
            .map(|(i, k)| StartSpec::Warm(i, k)),
    );
    let one = |spec| run_start(&ctx, settings, start, &k0, spec);
    let runs: Vec<StartRun> = if settings.parallel_starts && specs.len() > 1 {
        specs.into_par_iter().map(one).collect()
    } else {
        specs.into_iter().map(one).collect()
    };

    // Merge the starts' bookkeeping (in start order) and pick the best.
    let mut run = Run {
        ctx: &ctx,
        settings,
        start,
        deadline: None,
        iterations: 0,
        history: Vec::new(),
        notes: Vec::new(),
    };
    let mut best: Option<(String, StartOutcome)> = None;
    let mut stops = Vec::new();
    let mut offset = 0;
    for sr in runs {
        run.iterations += sr.run.iterations;
        run.notes.extend(sr.run.notes);
        for mut h in sr.run.history {
            h.iteration += offset;
            run.history.push(h);
        }
        // Start k's iterations 0..=N_k follow start k-1's.
        offset += sr.run.iterations + 1;
        if let Some(out) = sr.outcome {
            stops.push(out.stop);
            if best.as_ref().is_none_or(|(_, b)| out.best.p.t > b.best.p.t) {
                best = Some((sr.name, out));
            }
        }
    }
    let Some((name, mut out)) = best else {
        return Err(DesignError::Failed(format!(
            "no start could be optimised: {}",
            run.notes.join("; ")
        )));
    };

    // Finish on the boundary when the constraint is active, or when the objective still pushes
    // against it (a start stopped by the progress rule may end short of the boundary).
    let (nu, _) = ctx.kkt(&out.best);
    let pushes = lambda.is_finite() && out.best.glt.dot(&out.best.ge) > 0.0;
    if (nu > 0.0 || pushes)
        && let Some(b) = run.push_to_boundary(&out.best)
    {
        out.best = b;
        run.record(&out.best.p);
        if let Some(h) = run.history.last_mut() {
            h.iteration = offset;
        }
    }
    let (nu, kkt) = ctx.kkt(&out.best);
    run.notes.push(format!(
        "best start: {name} (stopped: {}); KKT stationarity {kkt:.2e}, multiplier estimate \
         {nu:.3e}; {} gain evaluations",
        out.stop.describe(),
        ctx.evaluations.load(Ordering::Relaxed)
    ));
    // A stall only counts as convergence near a KKT point: an ill-conditioned crawl with a large
    // stationarity measure is reported as not converged, never as a certified optimum.
    let mut status = if kkt <= settings.tolerance
        || (out.stop == Stop::Converged && kkt <= 1e3 * settings.tolerance)
    {
        Status::Converged
    } else if stops.contains(&Stop::TimeLimit) {
        Status::TimeLimit
    } else if stops.contains(&Stop::MaxIterations) {
        Status::MaxIterations
    } else {
        Status::Stalled
    };
    if status != Status::Converged {
        let cut: Vec<&str> = stops
            .iter()
            .filter(|s| matches!(s, Stop::TimeLimit | Stop::MaxIterations))
            .map(|s| s.describe())
            .collect();
        run.notes.push(format!(
            "not certified: KKT stationarity {kkt:.2e} > tolerance {:.1e}{}",
            settings.tolerance,
            if cut.is_empty() {
                String::new()
            } else {
                format!("; starts cut short: {}", cut.join(", "))
            }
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
