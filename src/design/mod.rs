//! Designing the gain: Problem 1 (minimise `tr(W V)`) and Problem 2 (maximise
//! `tr(W_eps^-1 V^-1)`), each subject to `tr((P - P*) V) <= lambda`.
//!
//! - [`trace_dual`]: Problem 1 exactly, by a scalar dual search over LQR gains (beyond the paper);
//! - [`trace_sdp`]: Problem 1 by the paper's SDP (Theorem 3, eq. (20), Algorithm 1);
//! - [`trace_inverse_ccp`]: Problem 2 by the convex-concave procedure (Lemma 4, Algorithm 2);
//! - [`gradient`]: Problem 2 by a barrier quasi-Newton method on `K` (beyond the paper);
//! - [`discrete`]: Problem 1 for a discrete-time plant (dual search and SDP; issue 16);
//! - [`discrete_gradient`]: Problem 2 for a discrete-time plant (barrier BFGS on `K`);
//! - [`discrete_ccp`]: Problem 2 for a discrete-time plant by the discrete analogue of
//!   Algorithm 2 (a convex-concave procedure, `docs/discrete-time.md` (d)).
//!
//! Every method returns a [`DesignResult`]: the gain, its metrics recomputed from `K` by Lyapunov
//! solves (never read off solver variables), and the evidence.

mod ccp_common;
pub mod discrete;
pub mod discrete_ccp;
pub mod discrete_gradient;
pub mod gradient;
pub mod lowrank;
pub(crate) mod root;
pub mod size;
pub mod spec;
pub mod trace_dual;
pub mod trace_inverse_ccp;
/// The barrier quasi-Newton method's former path (the module is now [`gradient`]).
pub use gradient as trace_inverse_gradient;
pub mod trace_sdp;

pub use crate::cancel::{Budget, CancelToken, Interrupt};
pub use lowrank::{Design, LowRankResult, solve_any};
pub use size::{Estimate, check_size, estimate};
pub use spec::{DesignSpec, Hooks, check_available, solve, solve_with};

use crate::metrics::{AnalysisError, GainMetrics};
use crate::verdict::{Reason, Verdict};
use serde::Serialize;
use std::fmt;
use std::str::FromStr;

/// Which of the paper's problems is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Problem 1: minimise `tr(W V)`.
    Trace,
    /// Problem 2: maximise `tr(W_eps^-1 V^-1)`.
    TraceInverse,
}

/// Which algorithm solves it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Problem 1 by the scalar dual search (one CARE per step).
    Dual,
    /// Problem 1 by the SDP of Theorem 3 (Algorithm 1).
    Sdp,
    /// Problem 2 by the convex-concave procedure (Algorithm 2).
    Ccp,
    /// Problem 2 by barrier quasi-Newton on `K`.
    Gradient,
    /// Problem 1 by the dual search with low-rank Riccati and Lyapunov solves
    /// ([`crate::lowrank::dual`]); the default for sparse problems.
    DualLowRank,
}

impl Objective {
    /// Both objectives, Problem 1 first.
    pub const ALL: [Objective; 2] = [Objective::Trace, Objective::TraceInverse];

    /// The name used in files, flags and JSON (`trace`, `trace-inverse`).
    pub fn name(self) -> &'static str {
        match self {
            Objective::Trace => "trace",
            Objective::TraceInverse => "trace-inverse",
        }
    }

    /// `"Problem 1"` or `"Problem 2"`.
    pub fn problem(self) -> &'static str {
        match self {
            Objective::Trace => "Problem 1",
            Objective::TraceInverse => "Problem 2",
        }
    }
}

impl Method {
    /// Every method, in the order Problem 1's then Problem 2's.
    pub const ALL: [Method; 5] = [
        Method::Dual,
        Method::Sdp,
        Method::Ccp,
        Method::Gradient,
        Method::DualLowRank,
    ];

    /// The name used in files, flags and JSON (`dual`, `sdp`, `ccp`, `gradient`,
    /// `dual-lowrank`).
    pub fn name(self) -> &'static str {
        match self {
            Method::DualLowRank => "dual-lowrank",
            Method::Dual => "dual",
            Method::Sdp => "sdp",
            Method::Ccp => "ccp",
            Method::Gradient => "gradient",
        }
    }

    /// The objective this method solves.
    pub fn objective(self) -> Objective {
        match self {
            Method::Dual | Method::Sdp | Method::DualLowRank => Objective::Trace,
            Method::Ccp | Method::Gradient => Objective::TraceInverse,
        }
    }

    /// The method used for `objective` unless told otherwise: the dual search for Problem 1
    /// (exact, at Riccati speed), Algorithm 2 for Problem 2 (the paper's method).
    pub fn default_for(objective: Objective) -> Method {
        match objective {
            Objective::Trace => Method::Dual,
            Objective::TraceInverse => Method::Ccp,
        }
    }
}

/// A name that is not one of the accepted values.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{got}` (expected one of: {expected})")]
pub struct UnknownName {
    /// What was being parsed (`objective`, `method`, `split`).
    pub what: &'static str,
    /// The text given.
    pub got: String,
    /// The accepted names, comma-separated.
    pub expected: String,
}

/// Parse `s` as one of `all` by their `name`.
pub(crate) fn parse_name<T: Copy>(
    what: &'static str,
    s: &str,
    all: &[T],
    name: impl Fn(T) -> &'static str,
) -> Result<T, UnknownName> {
    all.iter()
        .copied()
        .find(|&v| name(v) == s)
        .ok_or_else(|| UnknownName {
            what,
            got: s.to_string(),
            expected: all.iter().map(|&v| name(v)).collect::<Vec<_>>().join(", "),
        })
}

impl FromStr for Objective {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_name("objective", s, &Objective::ALL, Objective::name)
    }
}

impl FromStr for Method {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_name("method", s, &Method::ALL, Method::name)
    }
}

impl fmt::Display for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How a design method stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Converged to the requested tolerance; the result is certified.
    Converged,
    /// Hit the iteration limit; the best feasible iterate is returned.
    MaxIterations,
    /// Hit the wall-clock limit; the best feasible iterate is returned.
    TimeLimit,
    /// Progress in the objective fell below the tolerance before the optimality measure did; the
    /// best feasible iterate is returned (a local improvement, not a certified optimum).
    Stalled,
    /// The conic solver failed after progress was made; the best feasible iterate is returned.
    SolverFailedAfterProgress,
    /// The performance constraint cannot become active (lambda exceeds the reachable excess);
    /// the returned gain is the best found within the search range.
    ConstraintInactive,
    /// The result failed a check (residual, slack or stability); see the notes.
    NotCertified,
    /// Stopped on the caller's request ([`Hooks::cancel`]); the best feasible iterate so far
    /// is returned.
    Cancelled,
}

impl Status {
    /// `true` only for [`Status::Converged`].
    pub fn is_certified(self) -> bool {
        self == Status::Converged
    }

    /// The status as serialised (`converged`, `max_iterations`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max_iterations",
            Status::TimeLimit => "time_limit",
            Status::Stalled => "stalled",
            Status::SolverFailedAfterProgress => "solver_failed_after_progress",
            Status::ConstraintInactive => "constraint_inactive",
            Status::NotCertified => "not_certified",
            Status::Cancelled => "cancelled",
        }
    }
}

/// Solver statistics (the `solver` object of the JSON output).
#[derive(Debug, Clone, Default, Serialize)]
pub struct SolverInfo {
    /// Iterations (root-finding steps, interior-point iterations, CCP or quasi-Newton iterations).
    pub iterations: usize,
    /// Primal residual reported by the conic solver (SDP methods).
    pub primal_residual: Option<f64>,
    /// Dual residual reported by the conic solver (SDP methods).
    pub dual_residual: Option<f64>,
    /// Wall-clock seconds.
    pub solve_seconds: f64,
    /// Number of Riccati (CARE) solves (dual method).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub riccati_solves: Option<usize>,
}

/// One iteration of an iterative design (the data of the paper's Figure 3).
#[derive(Debug, Clone, Serialize)]
pub struct IterationRecord {
    /// Iteration index (0 = the starting point).
    pub iteration: usize,
    /// `tr(Y_j)` of the CCP iterate (CCP only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace_y: Option<f64>,
    /// The true objective `T = tr(W_eps^-1 V^-1)` recomputed from `K_j`.
    #[serde(rename = "T")]
    pub t: f64,
    /// `tr(W^-1)` recomputed from `K_j` (`None` when `W` is singular).
    pub trace_winv: Option<f64>,
    /// Eigenvalues of `W` (descending).
    pub gramian_eigenvalues: Vec<f64>,
    /// Eigenvalues of `W_eps` (descending).
    pub weps_eigenvalues: Vec<f64>,
    /// `tr((P - P*) V)` recomputed from `K_j`.
    pub lq_excess: f64,
    /// Whether the iterate is feasible (stabilizing, excess <= lambda).
    pub feasible: bool,
    /// Seconds since the start.
    pub seconds: f64,
}

/// The result of a design, with its evidence. Serialises to the JSON of `advobs design`:
/// the `advobs lqr` keys for the designed `K` plus the keys below. `M` is the metrics of the
/// designed gain: dense [`GainMetrics`], or [`lowrank::LowRankMetrics`] for a sparse problem
/// ([`LowRankResult`]).
#[derive(Debug, Clone, Serialize)]
pub struct DesignResult<M = GainMetrics> {
    /// The problem solved.
    pub objective: Objective,
    /// The algorithm.
    pub method: Method,
    /// Trade-off parameter.
    pub lambda: f64,
    /// How it stopped.
    pub status: Status,
    /// `lambda - tr((P - P*) V)`, recomputed from `K` (>= 0 up to tolerance when feasible).
    pub constraint_slack: f64,
    /// The optimal multiplier `nu*` of the performance constraint (dual method).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dual_multiplier: Option<f64>,
    /// Solver statistics.
    pub solver: SolverInfo,
    /// The metrics of the designed gain.
    #[serde(flatten)]
    pub metrics: M,
    /// Per-iteration history (iterative methods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub history: Option<Vec<IterationRecord>>,
    /// Human-readable remarks (why a status is not `converged`, edge cases met).
    pub notes: Vec<String>,
}

/// The metrics of a designed gain that check their own evidence (residuals, stability).
pub trait CheckedMetrics {
    /// The checks of [`crate::verdict`] the evidence fails (empty: it passes).
    fn evidence_reasons(&self) -> Vec<Reason>;
}

impl CheckedMetrics for GainMetrics {
    fn evidence_reasons(&self) -> Vec<Reason> {
        self.evidence.check()
    }
}

impl<M: CheckedMetrics> DesignResult<M> {
    /// The certification rule: converged status, and the evidence of the designed gain within
    /// the limits of [`crate::verdict`] (residuals, stability; for a sparse problem also the
    /// two routes to `J_s` in agreement). The CLI's `Status:` line and exit code, the Python
    /// package's `.certified` and the sweep's per-point status all come from here.
    pub fn verdict(&self) -> Verdict {
        let mut reasons = Vec::new();
        if !self.status.is_certified() {
            reasons.push(Reason::Status {
                status: self.status.name().to_string(),
            });
        }
        reasons.extend(self.metrics.evidence_reasons());
        Verdict::from_reasons(reasons)
    }
}

impl DesignResult {
    /// A Problem 2 result of `method` (the gradient methods, the CCPs): the gain's `metrics`,
    /// the slack `lambda - tr((P - P*) V)` from them, no dual multiplier.
    pub(crate) fn problem2(
        method: Method,
        lambda: f64,
        status: Status,
        metrics: GainMetrics,
        solver: SolverInfo,
        history: Option<Vec<IterationRecord>>,
        notes: Vec<String>,
    ) -> Self {
        DesignResult {
            objective: Objective::TraceInverse,
            method,
            lambda,
            status,
            constraint_slack: lambda - metrics.lq_excess,
            dual_multiplier: None,
            solver,
            metrics,
            history,
            notes,
        }
    }
}

impl SolverInfo {
    /// The statistics of a method without a conic solver or Riccati solves (the gradient
    /// methods): iterations and seconds.
    pub fn iterative(iterations: usize, solve_seconds: f64) -> Self {
        SolverInfo {
            iterations,
            primal_residual: None,
            dual_residual: None,
            solve_seconds,
            riccati_solves: None,
        }
    }

    /// The statistics of a dual search: iterations, seconds, Riccati solves (no conic solver).
    pub fn dual(iterations: usize, solve_seconds: f64, riccati_solves: usize) -> Self {
        SolverInfo {
            iterations,
            primal_residual: None,
            dual_residual: None,
            solve_seconds,
            riccati_solves: Some(riccati_solves),
        }
    }
}

/// Errors of the design layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A parameter is out of range (`name` is the parameter's name in files and flags).
    #[error("{name} must be a positive finite number, got {value}")]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A required parameter is missing.
    #[error("{name} is required (or set `{name}` in the problem file's [design] table)")]
    MissingParameter {
        /// Parameter name.
        name: &'static str,
    },
    /// The method asked for does not solve the objective asked for.
    #[error("method {method} does not solve objective {objective}")]
    MethodObjective {
        /// The method.
        method: Method,
        /// The objective.
        objective: Objective,
    },
    /// The analysis of a gain failed.
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// A matrix equation failed.
    #[error(transparent)]
    Linalg(#[from] crate::linalg::LinalgError),
    /// The conic solver failed or returned a non-optimal status.
    #[error("SDP: {0}")]
    Sdp(#[from] crate::sdp::SdpError),
    /// The dual search could not bracket the multiplier `nu*`.
    #[error("dual search: {0}")]
    DualSearch(DualSearchError),
    /// A matrix the method inverts is not positive definite.
    #[error("{what} is not positive definite{context}")]
    NotPositiveDefinite {
        /// Which matrix (`V`, `R`, `W_eps`).
        what: &'static str,
        /// Where (`""`, `" at K*"`, ...).
        context: &'static str,
    },
    /// Problem 2's regularised Gramian at `K*` could not be computed.
    #[error("W_eps(K*) could not be computed (is A + BK* Hurwitz?)")]
    NominalGramian,
    /// An SDP could not be built.
    #[error("building {what}: {source}")]
    Build {
        /// Which program (e.g. `(27)`, Algorithm 2's subproblem).
        what: &'static str,
        /// The modelling layer's error.
        source: crate::sdp::SdpError,
    },
    /// Algorithm 2's first subproblem failed (no feasible iterate beyond `K*` exists to return).
    #[error("the first subproblem (27) failed: {reason}")]
    FirstSubproblem {
        /// The conic solver's account.
        reason: String,
    },
    /// Algorithm 1's SDP returned a singular `S`, so `K = X S^-1` is undefined.
    #[error("Algorithm 1: the SDP's S is singular, K = X S^-1 undefined")]
    SingularS,
    /// No start (gradient) or attempt (SDP) of the method produced a result to return.
    #[error("{method}: no start could be optimised: {notes}")]
    NoUsableStart {
        /// The method.
        method: Method,
        /// What each start or attempt reported.
        notes: String,
    },
    /// The method is not available for a discrete-time plant (yet); the message says which
    /// methods are.
    #[error(
        "method {method} ({}) is not available for a discrete-time plant; use {available}",
        method.objective().problem()
    )]
    NotInDiscreteTime {
        /// The method asked for.
        method: Method,
        /// The discrete-time methods that solve the same objective (or a remark).
        available: &'static str,
    },
    /// A low-rank solve failed (sparse problems, `--method dual-lowrank`).
    #[error("low-rank solver: {0}")]
    LowRank(#[from] crate::lowrank::LowRankError),
    /// The problem's storage or weights do not allow what was asked (Problem 2 on a sparse
    /// problem, a dense method on a sparse problem too large for it, Problem 2 with a
    /// semidefinite `V`).
    #[error("{message}")]
    Unsupported {
        /// Why, in one line.
        message: String,
    },
    /// The run was cancelled ([`Hooks::cancel`]) before it had a result to return.
    #[error("cancelled before a result was found")]
    Cancelled,
    /// The size guard ([`size::check_size`]): the method's estimated memory or time is beyond
    /// [`size::MAX_ESTIMATED_BYTES`] or [`size::MAX_ESTIMATED_SECONDS`].
    #[error(
        "{} (--method {}) on n = {n}, m = {m} is too large: estimated {estimate}; use \
         --method {} (or --force to run it anyway)",
        estimate.method.objective().problem(),
        estimate.method,
        if estimate.method.objective() == Objective::Trace { "dual" } else { "gradient" }
    )]
    TooLarge {
        /// States.
        n: usize,
        /// Inputs.
        m: usize,
        /// The estimate.
        estimate: Box<size::Estimate>,
    },
}

impl DesignError {
    /// `true` when the error is the caller's input (a bad or missing parameter, a method that does
    /// not fit the objective) rather than a failure of the solve: exit code 2 in the CLI,
    /// `InputError` in Python.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            DesignError::BadParameter { .. }
                | DesignError::MissingParameter { .. }
                | DesignError::MethodObjective { .. }
                | DesignError::NotInDiscreteTime { .. }
                | DesignError::Unsupported { .. }
                | DesignError::TooLarge { .. }
        )
    }
}

/// Why the dual search could not bracket `nu*`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DualSearchError {
    /// The multiplier range `[scale / range, scale * range]` overflows.
    #[error(
        "the multiplier range [{lo:e}, {hi:e}] (scale ||C'C|| / ||Q|| = {scale:e}, range {range:e}) \
         is not finite"
    )]
    RangeNotFinite {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// `||C'C|| / ||Q||`.
        scale: f64,
        /// The relative range of the search.
        range: f64,
    },
    /// The excess stays above `lambda` for every multiplier in range.
    #[error("the excess stays above lambda = {lambda:e} up to nu = {nu_max:.3e}")]
    ExcessAboveLambda {
        /// The trade-off asked for.
        lambda: f64,
        /// The largest multiplier tried.
        nu_max: f64,
    },
}

impl From<Interrupt> for Status {
    fn from(why: Interrupt) -> Status {
        match why {
            Interrupt::Cancelled => Status::Cancelled,
            Interrupt::TimeLimit => Status::TimeLimit,
        }
    }
}

/// The status of a run that its [`Budget`] stopped ([`Status::TimeLimit`] or
/// [`Status::Cancelled`]), recording `"<time limit reached|cancelled>: {what}"` in `notes`.
pub(crate) fn stopped_status(why: Interrupt, notes: &mut Vec<String>, what: &str) -> Status {
    notes.push(match why {
        Interrupt::TimeLimit => format!("time limit reached: {what}"),
        Interrupt::Cancelled => format!("cancelled: {what}"),
    });
    why.into()
}

/// Check that a design parameter is positive and finite.
pub fn check_positive(name: &'static str, value: f64) -> Result<f64, DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DesignError::BadParameter { name, value })
    }
}
