//! Problem 2 by a feasible log-barrier quasi-Newton method directly on the gain `K` (beyond the
//! paper, which solves it by the convex-concave procedure of Lemma 4 / Algorithm 2).
//!
//! **Formulation.** Over stabilizing `K`, with `M = A + BK`, the objective
//! `T(K) = tr(W_eps^-1 V^-1)` (`M'W_eps + W_eps M + C'C + eps I = 0`) and the excess
//! `E(K) = tr((P - P*) V)` (eq. (3) and the ARE, eq. (6)) are smooth. `T` spans many decades, so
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
//! [`GradientSettings::time_limit`], or when [`GradientSettings::cancel`] is set. The result is [`Status::Converged`] when the KKT measure is
//! below the tolerance, or below 1000x the tolerance after a stall of the last stage; otherwise
//! [`Status::Cancelled`], [`Status::TimeLimit`] or [`Status::MaxIterations`] if a start was cut
//! short by the caller or its budget, and
//! [`Status::Stalled`] if not. In every case the best feasible gain found is returned.
//!
//! **Newton polish.** The stages end on these problems with a KKT measure of 1e-4 to 1 (the
//! Hessian's eigenvalues have both signs and span ~12 decades). For gains with at most
//! [`GradientSettings::polish_max_entries`] entries the best result is then polished by
//! trust-region SQP steps with the exact Hessian of the Lagrangian, formed column by column
//! and eigendecomposed (`polish`): on `examples/random` at n = 20 the KKT measure goes from
//! 0.7 to 2e-9 in five steps, at n = 40 from 2.1 to 1e-9 in 35 (T 143428 and 182198, each at
//! least the stages' value). The polish is skipped when a start was cut short by the caller, the
//! clock or the iteration limit, and its result is kept only when it lowers the KKT measure
//! without lowering `T`.
//!
//! **Layout.** [`eval`]: the evaluation of a gain (`T`, `E`, gradients, Hessian products, KKT
//! measure); [`lbfgs`]: the primal-dual L-BFGS barrier stages; [`newton`]: the trust-region
//! Newton–CG barrier stages; [`boundary`]: the active-set boundary phase and the final boundary
//! search; `polish`: the Newton polish; this module: settings, the starts and [`solve`].

mod boundary;
mod eval;
mod lbfgs;
mod newton;
mod polish;

pub use polish::{POLISH_ITERATIONS, POLISH_MAX_ENTRIES};

use super::{
    CancelToken, DesignError, DesignResult, IterationRecord, Method, SolverInfo, Status,
    check_positive, trace_dual,
};
use crate::Mat;
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use eval::{Context, Iterate, Point};
use std::sync::atomic::Ordering;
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
    /// Polish the best result by Newton steps with the exact Hessian (`polish.rs`) when the
    /// gain has at most this many entries `m n` and the KKT measure is above the tolerance
    /// (0: never). Default [`POLISH_MAX_ENTRIES`].
    pub polish_max_entries: usize,
    /// Precondition L-BFGS with the excess metric at `K*` (`dK -> R^-1 dK Z*^-1`, Lemma 1).
    pub precondition: bool,
    /// Record [`IterationRecord`]s: each start's starting point, its first [`HISTORY_DENSE`]
    /// iterations, then every 10th up to `10 HISTORY_DENSE`, then every 100th, and the final
    /// boundary point (each record costs one extra Lyapunov solve and two symmetric
    /// eigendecompositions). `iteration` counts across the starts in order (start `k`'s
    /// iterations follow start `k - 1`'s).
    pub record_history: bool,
    /// Stop early when this flag is set ([`crate::cancel`], from [`super::Hooks::cancel`]):
    /// checked before every iteration of every start, like the time limit; the best feasible
    /// iterate so far is returned with [`Status::Cancelled`].
    pub cancel: Option<CancelToken>,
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
            polish_max_entries: POLISH_MAX_ENTRIES,
            precondition: true,
            record_history: true,
            cancel: None,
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
    let p = ctx
        .point(k.clone())
        .ok_or(DesignError::NotPositiveDefinite {
            what: "W_eps",
            context: " at this gain",
        })?;
    let it = ctx.iterate(p)?;
    Ok(Gradients {
        t: it.p.t,
        lq_excess: it.p.excess,
        grad_t: it.gt,
        grad_lq: it.ge,
    })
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
    /// [`GradientSettings::cancel`].
    Cancelled,
}

impl Stop {
    fn describe(self) -> &'static str {
        match self {
            Stop::Converged => "last barrier stage converged",
            Stop::StageCap => "last barrier stage at its iteration cap",
            Stop::Progress => "T stopped improving",
            Stop::MaxIterations => "iteration limit",
            Stop::TimeLimit => "time limit",
            Stop::Cancelled => "cancelled",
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

/// The barrier schedule after a stage at weight `mu` (L-BFGS and Newton): `None` when the run
/// is over (`mu` at `mu_final`, unless the constraint is still active and `far` from the final
/// boundary search, then the central path is followed down to [`MU_FLOOR`]), else the next
/// weight `mu * mu_decrease`, clamped to `mu_final` unless `far`.
fn next_barrier_weight(s: &GradientSettings, mu: f64, far: bool) -> Option<f64> {
    if mu <= s.mu_final * (1.0 + 1e-12) && !(far && mu > MU_FLOOR) {
        return None;
    }
    let next = mu * s.mu_decrease;
    Some(if next < s.mu_final && !far {
        s.mu_final
    } else {
        next
    })
}

/// The stall counter of a start: one more when the objective changed from `f_old` to `f_new`
/// by less than [`GradientSettings::stall_tolerance`] (relative), else back to zero.
fn count_stall(stall: &mut usize, f_old: f64, f_new: f64, s: &GradientSettings) {
    if (f_old - f_new).abs() < s.stall_tolerance * f_old.abs().max(1.0) {
        *stall += 1;
    } else {
        *stall = 0;
    }
}

impl Run<'_> {
    /// Move a start to its accepted iterate `new`: record it, make it the current `x`, and the
    /// `best` when its `T` is larger.
    fn accept(&mut self, x: &mut Iterate, new: Iterate, best: &mut Iterate) {
        self.record_iterate(&new.p);
        *x = new;
        if x.p.t > best.p.t {
            *best = x.clone();
        }
    }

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

    /// The cancellation flag, the iteration and the time budget, checked before every iteration.
    fn out_of_budget(&self) -> Option<Stop> {
        if crate::cancel::is_cancelled(self.settings.cancel.as_ref()) {
            Some(Stop::Cancelled)
        } else if self.iterations >= self.settings.max_iterations {
            Some(Stop::MaxIterations)
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Some(Stop::TimeLimit)
        } else {
            None
        }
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
/// A discrete-time problem (without cross weight) is solved by the discrete twin,
/// [`super::discrete_gradient`], under the same settings.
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
    if problem.is_discrete() {
        return super::discrete_gradient::solve(problem, nominal, lambda, settings);
    }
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
        .ok_or(DesignError::NotPositiveDefinite {
            what: "W_eps",
            context: " at K*",
        })?;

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
        return Err(DesignError::NoUsableStart {
            method: Method::Gradient,
            notes: run.notes.join("; "),
        });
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
    // Newton polish (exact Hessian, `polish.rs`) when the stationarity measure is still above
    // the tolerance and no start was cut short by the caller, the clock or the iteration limit.
    let (_, kkt0) = ctx.kkt(&out.best);
    let cut_short = stops
        .iter()
        .any(|s| matches!(s, Stop::TimeLimit | Stop::Cancelled | Stop::MaxIterations));
    if kkt0 > settings.tolerance && !cut_short && out.best.p.k.len() <= settings.polish_max_entries
    {
        let polished = run.polish(out.best.clone());
        let (_, kkt1) = ctx.kkt(&polished.x);
        let kept = kkt1 < kkt0 && polished.x.p.t >= out.best.p.t * (1.0 - 1e-9);
        run.notes.push(format!(
            "Newton polish: {} of {} steps accepted, KKT stationarity {kkt0:.2e} -> {kkt1:.2e}{}",
            polished.accepted,
            polished.steps,
            if kept { "" } else { " (not kept)" }
        ));
        if let Some(stop) = polished.stop {
            stops.push(stop);
        }
        if kept {
            out.best = polished.x;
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
    } else if stops.contains(&Stop::Cancelled) {
        Status::Cancelled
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
            .filter(|s| matches!(s, Stop::TimeLimit | Stop::MaxIterations | Stop::Cancelled))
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
    let solver = SolverInfo::iterative(run.iterations, start.elapsed().as_secs_f64());
    let history = settings.record_history.then_some(run.history);
    Ok(DesignResult::problem2(
        Method::Gradient,
        lambda,
        status,
        m,
        solver,
        history,
        run.notes,
    ))
}
