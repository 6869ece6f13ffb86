//! The front door of the design layer: [`DesignSpec`] says what to solve and how, [`solve`]
//! picks the method, applies the defaults and runs it. Every interface (the CLI, the Python
//! package, the sweep and reproduce engines) builds a `DesignSpec` and calls [`solve`]; none of
//! them holds a default, a method choice or a certification rule of its own.

use super::gradient::{self, GradientSettings};
use super::trace_inverse_ccp::{self, CcpSettings, Split};
use super::{
    Budget, CancelToken, DesignError, DesignResult, IterationRecord, Method, Objective, trace_dual,
    trace_sdp,
};
use crate::lqr::Lqr;
use crate::model::Problem;
use std::time::{Duration, Instant};

/// Default regularisation `epsilon` of Problem 2 (the paper's intuitive example, Section V-A).
pub const DEFAULT_EPSILON: f64 = 1e-4;

/// Default CCP tolerance `delta` on `|tr(Y_j - Y_{j-1})|` (Algorithm 2; Section V-A's value).
pub const DEFAULT_DELTA: f64 = 1e-3;

/// Default iteration cap of the dual search's root finder.
pub const DEFAULT_DUAL_ITERATIONS: usize = 100;

/// The split `advobs` uses for Algorithm 2 unless told otherwise: the whitened one, which reaches
/// the brute-force optimum of the intuitive example at `lambda = 0.1` where the paper's split
/// stalls at the iteration cap (`tests/ccp.rs`).
pub const DEFAULT_CCP_SPLIT: Split = Split::Whitened;

/// What to design and how: the one description every interface fills in.
///
/// Start from [`DesignSpec::for_problem`] (the defaults below overridden by the problem file's
/// `[design]` table), or from [`DesignSpec::default`], then set what the user asked for.
///
/// ```
/// use advobs::design::{self, DesignSpec, Objective};
/// use advobs::model::Problem;
///
/// let problem = Problem::load("examples/intuitive.toml".as_ref()).unwrap();
/// let spec = DesignSpec {
///     objective: Objective::Trace,
///     lambda: Some(0.01),
///     ..DesignSpec::for_problem(&problem)
/// };
/// let r = design::solve(&problem, &spec).unwrap();
/// assert!(r.verdict().is_certified());
/// assert!((r.metrics.trace_wv - 0.805505716).abs() < 1e-8); // the paper's Problem 1 at 0.01
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSpec {
    /// Which problem: Problem 1 (`tr(W V)`) or Problem 2 (`tr(W_eps^-1 V^-1)`). Default: Problem 1.
    pub objective: Objective,
    /// Which algorithm; `None` picks [`Method::default_for`] the objective (the dual search for
    /// Problem 1, Algorithm 2 for Problem 2).
    pub method: Option<Method>,
    /// The trade-off `lambda > 0` of `tr((P - P*) V) <= lambda`. Required: `None` is an error
    /// ([`DesignError::MissingParameter`]).
    pub lambda: Option<f64>,
    /// Read `lambda` as a fraction of the optimal cost `J* = tr(P* V)`. Default: `false`.
    pub relative: bool,
    /// Regularisation `epsilon > 0` of Problem 2's `W_eps` (also used to report
    /// `tr(W_eps^-1 V^-1)` for Problem 1). Default: [`DEFAULT_EPSILON`].
    pub epsilon: f64,
    /// Algorithm 2's tolerance `delta > 0`. Default: [`DEFAULT_DELTA`].
    pub delta: f64,
    /// Iteration cap of the iterative methods; `None` is each method's own default
    /// ([`DEFAULT_DUAL_ITERATIONS`] root-finding steps, [`CcpSettings::default`]'s CCP
    /// iterations, [`GradientSettings::default`]'s quasi-Newton iterations). Must be at least 1.
    pub max_iterations: Option<usize>,
    /// Wall-clock limit of the run, honoured by every method (see [`Hooks::deadline`] for how
    /// each one stops); the best feasible result found is returned with status `time_limit`.
    /// Default: none.
    pub time_limit: Option<Duration>,
    /// Algorithm 2's convex-concave split (used for both LMIs). Default: [`DEFAULT_CCP_SPLIT`].
    pub split: Split,
    /// Run the SDP methods (Algorithm 1, Algorithm 2) even when the size guard
    /// ([`super::size::check_size`]) estimates them beyond its limits. Default: `false`.
    pub force: bool,
}

impl Default for DesignSpec {
    fn default() -> Self {
        Self {
            objective: Objective::Trace,
            method: None,
            lambda: None,
            relative: false,
            epsilon: DEFAULT_EPSILON,
            delta: DEFAULT_DELTA,
            max_iterations: None,
            time_limit: None,
            split: DEFAULT_CCP_SPLIT,
            force: false,
        }
    }
}

impl DesignSpec {
    /// The defaults, overridden by the problem file's `[design]` table (`lambda`, `epsilon`,
    /// `delta`, `max_iterations`).
    pub fn for_problem(problem: &Problem) -> DesignSpec {
        DesignSpec::for_defaults(&problem.design)
    }

    /// The defaults, overridden by a `[design]` table `d` (dense or sparse problem files).
    pub fn for_defaults(d: &crate::model::DesignDefaults) -> DesignSpec {
        let base = DesignSpec::default();
        DesignSpec {
            lambda: d.lambda,
            epsilon: d.epsilon.unwrap_or(base.epsilon),
            delta: d.delta.unwrap_or(base.delta),
            max_iterations: d.max_iterations,
            ..base
        }
    }

    /// The method that will run: the one asked for, else the objective's default.
    pub fn method(&self) -> Method {
        self.method
            .unwrap_or_else(|| Method::default_for(self.objective))
    }

    /// Check every parameter: lambda present, positive and finite; epsilon and delta positive and
    /// finite; an iteration cap of at least 1; a positive time limit; a method that solves the
    /// objective.
    pub fn validate(&self) -> Result<(), DesignError> {
        let lambda = self
            .lambda
            .ok_or(DesignError::MissingParameter { name: "lambda" })?;
        super::check_positive("lambda", lambda)?;
        super::check_positive("epsilon", self.epsilon)?;
        super::check_positive("delta", self.delta)?;
        if self.max_iterations == Some(0) {
            return Err(DesignError::BadParameter {
                name: "max-iterations",
                value: 0.0,
            });
        }
        if let Some(t) = self.time_limit
            && t.is_zero()
        {
            return Err(DesignError::BadParameter {
                name: "time-limit",
                value: 0.0,
            });
        }
        let method = self.method();
        if method.objective() != self.objective {
            return Err(DesignError::MethodObjective {
                method,
                objective: self.objective,
            });
        }
        Ok(())
    }

    /// The absolute `lambda` for a nominal cost `J*` (after [`DesignSpec::validate`]).
    pub fn absolute_lambda(&self, optimal_cost: f64) -> Result<f64, DesignError> {
        let lambda = self
            .lambda
            .ok_or(DesignError::MissingParameter { name: "lambda" })?;
        let abs = if self.relative {
            lambda * optimal_cost
        } else {
            lambda
        };
        super::check_positive("lambda", abs)
    }

    /// The dual search's settings under this spec.
    pub fn dual_settings(&self) -> trace_dual::DualSettings {
        trace_dual::DualSettings {
            epsilon: Some(self.epsilon),
            max_iterations: self.max_iterations.unwrap_or(DEFAULT_DUAL_ITERATIONS),
            ..Default::default()
        }
    }

    /// Algorithm 1's settings under this spec.
    pub fn sdp_settings(&self) -> trace_sdp::SdpDesignSettings {
        trace_sdp::SdpDesignSettings {
            epsilon: Some(self.epsilon),
            ..Default::default()
        }
    }

    /// Algorithm 2's settings under this spec.
    pub fn ccp_settings(&self) -> CcpSettings {
        let d = CcpSettings::default();
        CcpSettings {
            epsilon: self.epsilon,
            delta: self.delta,
            split: self.split,
            p_split: self.split,
            max_iterations: self.max_iterations.unwrap_or(d.max_iterations),
            ..d
        }
    }

    /// The gradient method's settings under this spec.
    pub fn gradient_settings(&self) -> GradientSettings {
        let d = GradientSettings::default();
        GradientSettings {
            epsilon: self.epsilon,
            max_iterations: self.max_iterations.unwrap_or(d.max_iterations),
            time_limit: self.time_limit,
            ..d
        }
    }
}

/// Solve the design `spec` asks for on `problem`: the nominal LQR design, then the method.
///
/// The result carries its evidence; [`DesignResult::verdict`] is the certification rule the CLI
/// prints. Bad parameters are [`DesignError::BadParameter`], [`DesignError::MissingParameter`]
/// or [`DesignError::MethodObjective`] (see [`DesignError::is_input_error`]).
pub fn solve(problem: &Problem, spec: &DesignSpec) -> Result<DesignResult, DesignError> {
    spec.validate()?;
    let nominal = crate::lqr::lqr_for(problem)?;
    solve_with(problem, &nominal, spec, Hooks::default())
}

/// What a caller can attach to a run besides the spec. Build it with
/// `Hooks { on_iteration: Some(&mut f), ..Hooks::default() }` so that fields added later keep
/// the call compiling.
#[derive(Default)]
pub struct Hooks<'a> {
    /// Called with each iteration's record as soon as it is known (Algorithm 2; the other
    /// methods report their history in the result).
    pub on_iteration: Option<&'a mut dyn FnMut(&IterationRecord)>,
    /// Stop early when this flag is set ([`crate::cancel`]). Algorithm 2 checks it before
    /// every subproblem and at every interior-point iteration and returns its best feasible
    /// iterate with [`Status::Cancelled`](super::Status::Cancelled); Algorithm 1 checks it at
    /// every interior-point iteration; the gradient method before every iteration of every start
    /// ([`Status::Cancelled`](super::Status::Cancelled) with its best feasible iterate); the
    /// dual searches before every Riccati solve (with the feasible end of the bracket, or `K*`).
    /// With nothing to return the run ends in [`DesignError::Cancelled`].
    pub cancel: Option<CancelToken>,
    /// Stop at this instant (e.g. one deadline for all the designs of a sweep); the earlier of
    /// it and [`DesignSpec::time_limit`] from the start of the run is the run's deadline, checked
    /// where [`Hooks::cancel`] is: the dual searches return the feasible end of the bracket (or
    /// `K*`, always feasible), Algorithm 1 hands the time left to Clarabel's `time_limit` and
    /// returns its last iterate if it is a verified feasible gain (else `K*`), Algorithm 2
    /// hands the time left to each subproblem and returns its best feasible iterate, the
    /// gradient methods return their best feasible iterate; all with
    /// [`Status::TimeLimit`](super::Status::TimeLimit) and the evidence recomputed.
    pub deadline: Option<Instant>,
}

/// [`solve`] for a known nominal design `nominal` (the LQR design of `problem`, e.g. shared by
/// the points of a sweep), with `hooks` attached.
pub fn solve_with(
    problem: &Problem,
    nominal: &Lqr,
    spec: &DesignSpec,
    hooks: Hooks<'_>,
) -> Result<DesignResult, DesignError> {
    let mut ignore = |_: &IterationRecord| {};
    let on_iteration = hooks.on_iteration.unwrap_or(&mut ignore);
    spec.validate()?;
    super::size::check_size(problem, spec)?;
    let budget = Budget::new(hooks.cancel, hooks.deadline, spec.time_limit);
    let cancel = budget.token();
    if spec.objective == Objective::TraceInverse && problem.v_is_semidefinite() {
        return Err(DesignError::Unsupported {
            message: format!(
                "{}: Problem 2 (trace-inverse) needs V > 0 (it maximises tr(W_eps^-1 V^-1)); \
                 weights.V_factor gives only V = EE' >= 0: give weights.V instead",
                problem.origin
            ),
        });
    }
    if let Some((reduced, shift)) = problem.without_cross_term() {
        return solve_without_cross(
            problem,
            nominal,
            spec,
            on_iteration,
            &budget,
            &reduced,
            &shift,
        );
    }
    let lambda = spec.absolute_lambda(nominal.cost)?;
    if crate::cancel::is_cancelled(cancel) {
        return Err(DesignError::Cancelled);
    }
    if problem.is_discrete() {
        check_available(problem, discrete_method(spec))?;
    }
    if budget.interrupted() == Some(super::Interrupt::TimeLimit) {
        return not_started(problem, nominal, spec, lambda);
    }
    let dual = trace_dual::DualSettings {
        budget: budget.clone(),
        ..spec.dual_settings()
    };
    // The dual search and the CCP have a continuous and a discrete solver of the same signature
    // (the SDP's and the gradient method's front doors dispatch by time domain themselves); the
    // discrete method was checked available above (the low-rank search is continuous only).
    let discrete = problem.is_discrete();
    let method = if discrete {
        discrete_method(spec)
    } else {
        spec.method()
    };
    match method {
        Method::DualLowRank => super::lowrank::solve_dense(problem, nominal, lambda, spec, &budget),
        Method::Dual => {
            let solve = if discrete {
                super::discrete::solve_dual
            } else {
                trace_dual::solve
            };
            solve(problem, nominal, lambda, &dual)
        }
        Method::Sdp => {
            trace_sdp::solve_budgeted(problem, nominal, lambda, &spec.sdp_settings(), &budget)
        }
        Method::Ccp => {
            let solve = if discrete {
                super::discrete_ccp::solve_budgeted
            } else {
                trace_inverse_ccp::solve_budgeted
            };
            solve(
                problem,
                nominal,
                lambda,
                &spec.ccp_settings(),
                on_iteration,
                &budget,
            )
        }
        Method::Gradient => {
            gradient::solve(problem, nominal, lambda, &budgeted_gradient(spec, &budget))
        }
    }
}

/// A run whose deadline passed before it started (e.g. the last points of a time-limited
/// sweep): `K*`, always feasible (excess 0), with [`Status::TimeLimit`](super::Status::TimeLimit)
/// and its metrics recomputed.
fn not_started(
    problem: &Problem,
    nominal: &Lqr,
    spec: &DesignSpec,
    lambda: f64,
) -> Result<DesignResult, DesignError> {
    let metrics = crate::metrics::evaluate(problem, nominal, &nominal.k, Some(spec.epsilon))?;
    Ok(DesignResult {
        objective: spec.objective,
        method: if problem.is_discrete() {
            discrete_method(spec)
        } else {
            spec.method()
        },
        lambda,
        status: super::Status::TimeLimit,
        constraint_slack: lambda - metrics.lq_excess,
        dual_multiplier: None,
        solver: super::SolverInfo::default(),
        metrics,
        history: None,
        notes: vec![
            "time limit reached before the run started: returning K* (always feasible)".into(),
        ],
    })
}

/// The gradient methods' settings under `spec` with `budget`'s token and the time it leaves
/// (at least a nanosecond: a run that starts at its deadline returns its start, `K*`).
fn budgeted_gradient(spec: &DesignSpec, budget: &Budget) -> GradientSettings {
    GradientSettings {
        cancel: budget.cancel.clone(),
        time_limit: budget.remaining().map(|d| d.max(Duration::from_nanos(1))),
        ..spec.gradient_settings()
    }
}

/// Whether `method` can solve `problem` in its time domain: every method in continuous time;
/// the dual search and the SDP (Problem 1) and the gradient method and the discrete CCP
/// (Problem 2, [`super::discrete_ccp`]) for a discrete plant ([`DesignError::NotInDiscreteTime`]
/// for the others, an input error).
pub fn check_available(problem: &Problem, method: Method) -> Result<(), DesignError> {
    match (problem.is_discrete(), method) {
        (false, _) | (true, Method::Dual | Method::Sdp | Method::Gradient | Method::Ccp) => Ok(()),
        (true, method) => Err(DesignError::NotInDiscreteTime {
            method,
            available: "--method dual or sdp for Problem 1, ccp or gradient for Problem 2",
        }),
    }
}

/// The method a discrete problem runs: the one asked for, else the dual search for Problem 1
/// and the gradient method for Problem 2 (the discrete CCP on request).
pub(super) fn discrete_method(spec: &DesignSpec) -> Method {
    match (spec.method, spec.objective) {
        (Some(m), _) => m,
        (None, Objective::Trace) => Method::Dual,
        (None, Objective::TraceInverse) => Method::Gradient,
    }
}

/// A problem with a cross weight `N`: solve the equivalent problem without it
/// ([`Problem::without_cross_term`]: plant `A - BF`, state weight `Q - N F`, gain `K' = K + F`,
/// `F = R^-1 N'`) and map the gain back, `K = K' - F`. Every metric of `K` on `problem` equals
/// that of `K'` on the reduced problem; they are recomputed on `problem` all the same.
fn solve_without_cross(
    problem: &Problem,
    nominal: &Lqr,
    spec: &DesignSpec,
    on_iteration: &mut dyn FnMut(&IterationRecord),
    budget: &Budget,
    reduced: &Problem,
    shift: &crate::Mat,
) -> Result<DesignResult, DesignError> {
    let reduced_nominal = Lqr {
        k: &nominal.k + shift,
        ..nominal.clone()
    };
    let hooks = Hooks {
        on_iteration: Some(on_iteration),
        cancel: budget.cancel.clone(),
        deadline: budget.deadline,
    };
    let mut r = solve_with(reduced, &reduced_nominal, spec, hooks)?;
    let k = &r.metrics.k - shift;
    r.metrics = crate::metrics::evaluate(problem, nominal, &k, r.metrics.epsilon)?;
    r.constraint_slack = r.lambda - r.metrics.lq_excess;
    r.notes.push(
        "cross weight N eliminated: solved for A - BF, Q - NF with F = R^-1 N', then K = K' - F"
            .into(),
    );
    Ok(r)
}
