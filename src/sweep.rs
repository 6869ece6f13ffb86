//! The sweep engine: Problems 1 and 2 over a range of `lambda`, each design checked against the
//! limits of Section III (Lemma 1, Theorem 2, Proposition 1) — the data of the paper's Figures 1
//! and 2 ([`crate::report::figures`] draws them).
//!
//! Every `(lambda, problem)` pair is solved independently through the design front door
//! ([`crate::design::solve_with`]), in parallel (rayon, on the caller's thread pool). A point whose
//! design fails is recorded with its error; it never stops the sweep.

use crate::Mat;
use crate::bounds::{Bounds, BoundsError};
use crate::design::{
    self, DesignError, DesignResult, DesignSpec, Hooks, Method, Objective, Status,
};
use crate::linalg::{self, LinalgError};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::verdict::Certification;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::time::Instant;

/// Errors of a sweep as a whole (a failing point is recorded, not an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// A bad sweep parameter (the grid, the methods).
    #[error("{0}")]
    Parameter(String),
    /// A bad design parameter (epsilon, delta, ...).
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The nominal LQR design failed.
    #[error("{0}")]
    Nominal(#[from] LinalgError),
    /// The bounds' constants could not be computed.
    #[error("computing the bounds' constants: {0}")]
    Bounds(#[from] BoundsError),
}

/// Which problems a sweep solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepObjective {
    /// Problem 1 only.
    Trace,
    /// Problem 2 only.
    TraceInverse,
    /// Both problems.
    Both,
}

impl SweepObjective {
    /// Every choice.
    pub const ALL: [SweepObjective; 3] = [
        SweepObjective::Trace,
        SweepObjective::TraceInverse,
        SweepObjective::Both,
    ];

    /// The name used in flags and JSON.
    pub fn name(self) -> &'static str {
        match self {
            SweepObjective::Trace => "trace",
            SweepObjective::TraceInverse => "trace-inverse",
            SweepObjective::Both => "both",
        }
    }

    /// The objectives swept, Problem 1 first.
    pub fn objectives(self) -> Vec<Objective> {
        match self {
            SweepObjective::Trace => vec![Objective::Trace],
            SweepObjective::TraceInverse => vec![Objective::TraceInverse],
            SweepObjective::Both => vec![Objective::Trace, Objective::TraceInverse],
        }
    }
}

impl std::str::FromStr for SweepObjective {
    type Err = design::UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        design::parse_name("objective", s, &SweepObjective::ALL, SweepObjective::name)
    }
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// Which problems.
    pub objective: SweepObjective,
    /// Problem 1's method.
    pub trace_method: Method,
    /// Problem 2's method.
    pub trace_inverse_method: Method,
    /// The `lambda` values (absolute), increasing.
    pub lambdas: Vec<f64>,
    /// Every other design parameter (`epsilon`, `delta`, the iteration limit, the CCP split);
    /// its `objective`, `method` and `lambda` are set per point. Its `time_limit` is one
    /// deadline for the whole sweep ([`run_points`]).
    pub design: DesignSpec,
}

impl SweepSpec {
    /// A sweep of both problems with their default methods over `lambdas`, the other design
    /// parameters from `design`.
    pub fn new(lambdas: Vec<f64>, design: DesignSpec) -> SweepSpec {
        SweepSpec {
            objective: SweepObjective::Both,
            trace_method: Method::default_for(Objective::Trace),
            trace_inverse_method: Method::default_for(Objective::TraceInverse),
            lambdas,
            design,
        }
    }

    /// Assign a list of methods (at most one per problem) to the problems they solve, checking
    /// that each solves a problem this sweep covers.
    pub fn with_methods(mut self, methods: &[Method]) -> Result<SweepSpec, SweepError> {
        let (mut trace, mut inv): (Option<Method>, Option<Method>) = (None, None);
        for &m in methods {
            let slot = match m.objective() {
                Objective::Trace => &mut trace,
                Objective::TraceInverse => &mut inv,
            };
            if slot.is_some_and(|prev| prev != m) {
                return Err(SweepError::Parameter(format!(
                    "--method given twice for {}",
                    m.objective().problem()
                )));
            }
            *slot = Some(m);
        }
        let objs = self.objective.objectives();
        if trace.is_some() && !objs.contains(&Objective::Trace) {
            return Err(SweepError::Parameter(
                "--method dual/sdp solves Problem 1, which --objective trace-inverse does not \
                 sweep"
                    .into(),
            ));
        }
        if inv.is_some() && !objs.contains(&Objective::TraceInverse) {
            return Err(SweepError::Parameter(
                "--method ccp/gradient solves Problem 2, which --objective trace does not sweep"
                    .into(),
            ));
        }
        self.trace_method = trace.unwrap_or(self.trace_method);
        self.trace_inverse_method = inv.unwrap_or(self.trace_inverse_method);
        Ok(self)
    }

    /// The method of `objective` in this sweep.
    pub fn method_for(&self, objective: Objective) -> Method {
        match objective {
            Objective::Trace => self.trace_method,
            Objective::TraceInverse => self.trace_inverse_method,
        }
    }
}

/// The lambda grid: `points` values from `min` to `max`, linear or logarithmic; the ends are
/// exactly `min` and `max` (`exp(ln(min))` is not `min` in floating point).
pub fn lambda_grid(min: f64, max: f64, points: usize, log: bool) -> Vec<f64> {
    if points <= 1 {
        return vec![min];
    }
    (0..points)
        .map(|i| {
            let t = i as f64 / (points - 1) as f64;
            if i == 0 {
                min
            } else if i == points - 1 {
                max
            } else if log {
                (min.ln() + t * (max.ln() - min.ln())).exp()
            } else {
                min + t * (max - min)
            }
        })
        .collect()
}

/// Check a grid's parameters: `min` positive and finite, `max >= min` finite, `points >= 1`.
pub fn check_grid(min: f64, max: f64, points: usize) -> Result<(), SweepError> {
    if !(min.is_finite() && min > 0.0) {
        return Err(SweepError::Parameter(format!(
            "--lambda-min must be a positive finite number, got {min}"
        )));
    }
    if !(max.is_finite() && max >= min) {
        return Err(SweepError::Parameter(format!(
            "--lambda-max must be finite and at least --lambda-min ({min}), got {max}"
        )));
    }
    if points == 0 {
        return Err(SweepError::Parameter("--points must be at least 1".into()));
    }
    Ok(())
}

/// The outcome of one problem at one lambda.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectiveOutcome {
    /// The algorithm used.
    pub method: Method,
    /// `certified`, `not_certified` or `failed`.
    pub status: Certification,
    /// The design's own status, when it returned a result.
    pub design_status: Option<Status>,
    /// The objective at the designed `K`: `J_1 = tr(W V)` or `T = tr(W_eps^-1 V^-1)`.
    pub value: Option<f64>,
    /// `tr((P - P*) V)` of the designed `K`.
    pub lq_excess: Option<f64>,
    /// `||K - K*||` of the designed `K`.
    pub gain_distance: Option<f64>,
    /// The `lambda` the bounds were checked at: `max(lambda, excess)`.
    pub checked_lambda: Option<f64>,
    /// Lemma 1 on the designed gain: `||K - K*|| <= f(checked_lambda)`.
    pub lemma1_holds: Option<bool>,
    /// Theorem 2 / Proposition 1 on the designed gain (`J_1 >= bound 1`, or `T <=` both bounds).
    pub bound_holds: Option<bool>,
    /// Solver iterations.
    pub iterations: Option<usize>,
    /// Wall-clock seconds of this design.
    pub seconds: f64,
    /// The error, for a failed design.
    pub message: Option<String>,
    /// The design's notes.
    pub notes: Vec<String>,
    /// The designed gain (paper convention `u = K x`).
    #[serde(rename = "K", serialize_with = "serialize_opt_rows")]
    pub k: Option<Mat>,
    /// Residuals and stability margin of the designed gain's metrics (`None` for a failed design).
    pub evidence: Option<metrics::Evidence>,
}

fn serialize_opt_rows<S: serde::Serializer>(m: &Option<Mat>, s: S) -> Result<S::Ok, S::Error> {
    match m {
        Some(m) => linalg::dense::serialize_rows(m, s),
        None => s.serialize_none(),
    }
}

impl ObjectiveOutcome {
    /// The outcome of a design result (or its error), checked against `bounds` (Lemma 1,
    /// Theorem 2, Proposition 1 on the designed gain; [`Bounds::check`]).
    pub fn of(
        problem: &Problem,
        nominal: &Lqr,
        bounds: &Bounds,
        method: Method,
        result: Result<DesignResult, String>,
        seconds: f64,
    ) -> ObjectiveOutcome {
        let r = match result {
            Ok(r) => r,
            Err(message) => {
                return ObjectiveOutcome {
                    method,
                    status: Certification::Failed,
                    design_status: None,
                    value: None,
                    lq_excess: None,
                    gain_distance: None,
                    checked_lambda: None,
                    lemma1_holds: None,
                    bound_holds: None,
                    iterations: None,
                    seconds,
                    message: Some(message),
                    notes: vec![],
                    k: None,
                    evidence: None,
                };
            }
        };
        let check = bounds.check(problem, nominal, &r);
        let verdict = check.verdict(&r);
        let mut notes = r.notes.clone();
        notes.extend(check.reasons.iter().map(|c| c.to_string()));
        ObjectiveOutcome {
            method,
            status: verdict.certification(),
            design_status: Some(r.status),
            value: check.value,
            lq_excess: Some(check.lq_excess),
            gain_distance: Some(check.gain_distance),
            checked_lambda: Some(check.checked_lambda),
            lemma1_holds: Some(check.lemma1_holds),
            bound_holds: Some(check.bound_holds),
            iterations: Some(r.solver.iterations),
            seconds,
            message: None,
            notes,
            evidence: Some(r.metrics.evidence.clone()),
            k: Some(r.metrics.k),
        }
    }
}

/// One lambda of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// Trade-off parameter.
    pub lambda: f64,
    /// Lemma 1's `f(lambda)`.
    pub f: f64,
    /// Problem 1's value `J_1(lambda)` found (`None` if not solved or failed).
    #[serde(rename = "J_1")]
    pub j1: Option<f64>,
    /// Theorem 2.1: `J_1(lambda) >= trace_lower_bound`.
    pub trace_lower_bound: f64,
    /// Problem 2's value `T(lambda) = -J_2(lambda)` found.
    #[serde(rename = "T")]
    pub t: Option<f64>,
    /// Theorem 2.2 on `T` (`None`: not finite, `lambda >= lambda*`).
    pub trace_inverse_upper_bound: Option<f64>,
    /// Proposition 1 on `T`.
    pub proposition1_bound: f64,
    /// `certified` (every problem solved here is certified), `not_certified` or `failed`.
    pub status: Certification,
    /// Problem 1's outcome.
    pub trace: Option<ObjectiveOutcome>,
    /// Problem 2's outcome.
    pub trace_inverse: Option<ObjectiveOutcome>,
}

impl SweepPoint {
    /// The point at `lambda` with its bounds and no outcome yet.
    pub fn empty(bounds: &Bounds, lambda: f64) -> SweepPoint {
        let at = bounds.at(lambda);
        SweepPoint {
            lambda,
            f: at.f,
            j1: None,
            trace_lower_bound: at.trace_lower_bound,
            t: None,
            trace_inverse_upper_bound: at.trace_inverse_upper_bound,
            proposition1_bound: at.proposition1_bound,
            status: Certification::Failed,
            trace: None,
            trace_inverse: None,
        }
    }

    /// Record `outcome` as this point's result for `objective` and update the point's status.
    pub fn set(&mut self, objective: Objective, outcome: ObjectiveOutcome) {
        match objective {
            Objective::Trace => {
                self.j1 = outcome.value;
                self.trace = Some(outcome);
            }
            Objective::TraceInverse => {
                self.t = outcome.value;
                self.trace_inverse = Some(outcome);
            }
        }
        self.status = Certification::worst(
            [&self.trace, &self.trace_inverse]
                .into_iter()
                .flatten()
                .map(|o| o.status),
        );
    }
}

/// The result of a sweep (the JSON of `advobs sweep`, `DIR/sweep.json`).
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    /// Problem name.
    pub name: Option<String>,
    /// `certified` when every point is.
    pub status: Certification,
    /// Which problems were solved.
    pub objective: SweepObjective,
    /// Problem 1's method (if solved).
    pub trace_method: Option<Method>,
    /// Problem 2's method (if solved).
    pub trace_inverse_method: Option<Method>,
    /// Regularisation of Problem 2.
    pub epsilon: f64,
    /// CCP tolerance.
    pub delta: f64,
    /// The bounds' constants (including `lambda_star`).
    pub constants: Bounds,
    /// `lambda*` of Theorem 2.2 (also in `constants`).
    pub lambda_star: f64,
    /// The points, in increasing lambda.
    pub points: Vec<SweepPoint>,
    /// Number of certified points.
    pub certified_points: usize,
    /// Number of points with a failed design.
    pub failed_points: usize,
    /// Wall-clock seconds of the whole sweep (designs in parallel).
    pub wall_seconds: f64,
    /// Worker threads used.
    pub threads: usize,
}

impl SweepReport {
    /// The report of `points` swept by `spec` (counts and overall status derived from them).
    pub fn new(
        problem: &Problem,
        spec: &SweepSpec,
        bounds: Bounds,
        points: Vec<SweepPoint>,
        wall_seconds: f64,
    ) -> SweepReport {
        let objs = spec.objective.objectives();
        let certified_points = points.iter().filter(|p| p.status.is_certified()).count();
        let failed_points = points
            .iter()
            .filter(|p| p.status == Certification::Failed)
            .count();
        SweepReport {
            name: problem.name.clone(),
            status: if certified_points == points.len() {
                Certification::Certified
            } else {
                Certification::NotCertified
            },
            objective: spec.objective,
            trace_method: objs
                .contains(&Objective::Trace)
                .then_some(spec.trace_method),
            trace_inverse_method: objs
                .contains(&Objective::TraceInverse)
                .then_some(spec.trace_inverse_method),
            epsilon: spec.design.epsilon,
            delta: spec.design.delta,
            lambda_star: bounds.lambda_star,
            constants: bounds,
            points,
            certified_points,
            failed_points,
            wall_seconds,
            threads: rayon::current_num_threads(),
        }
    }
}

/// Solve every `(lambda, problem)` pair of `spec` (in parallel on the current rayon pool) and
/// check each design against `bounds`; `on_done` is called after each design.
///
/// `spec.design.time_limit` is one deadline for the whole sweep, from this call
/// ([`crate::design::Hooks::deadline`]): a design running at the deadline returns its best
/// feasible result, and the points not reached by then come back as `K*` (always feasible),
/// all with status `time_limit` and checked against their bounds like any other point.
pub fn run_points(
    problem: &Problem,
    nominal: &Lqr,
    bounds: &Bounds,
    spec: &SweepSpec,
    on_done: &(dyn Fn() + Sync),
) -> Vec<SweepPoint> {
    let objs = spec.objective.objectives();
    let deadline = spec
        .design
        .time_limit
        .and_then(|d| Instant::now().checked_add(d));
    let tasks: Vec<(usize, Objective)> = (0..spec.lambdas.len())
        .flat_map(|i| objs.iter().map(move |&o| (i, o)))
        .collect();
    let results: Vec<(usize, Objective, ObjectiveOutcome)> = tasks
        .par_iter()
        .map(|&(i, o)| {
            let method = spec.method_for(o);
            let ds = DesignSpec {
                objective: o,
                method: Some(method),
                lambda: Some(spec.lambdas[i]),
                relative: false,
                time_limit: None,
                ..spec.design.clone()
            };
            let start = Instant::now();
            let hooks = Hooks {
                deadline,
                ..Hooks::default()
            };
            let r = design::solve_with(problem, nominal, &ds, hooks)
                .map_err(|e| format!("design failed: {e}"));
            let out = ObjectiveOutcome::of(
                problem,
                nominal,
                bounds,
                method,
                r,
                start.elapsed().as_secs_f64(),
            );
            on_done();
            (i, o, out)
        })
        .collect();
    let mut points: Vec<SweepPoint> = spec
        .lambdas
        .iter()
        .map(|&l| SweepPoint::empty(bounds, l))
        .collect();
    for (i, o, out) in results {
        points[i].set(o, out);
    }
    points
}

/// Run the sweep `spec` on `problem`: the nominal design, the bounds' constants, every point.
pub fn sweep(
    problem: &Problem,
    spec: &SweepSpec,
    on_done: &(dyn Fn() + Sync),
) -> Result<SweepReport, SweepError> {
    if spec.lambdas.is_empty() {
        return Err(SweepError::Parameter("no lambda values to sweep".into()));
    }
    for &l in &spec.lambdas {
        design::check_positive("lambda", l)?;
    }
    DesignSpec {
        lambda: spec.lambdas.first().copied(),
        relative: false,
        objective: Objective::Trace,
        method: None,
        ..spec.design.clone()
    }
    .validate()?;
    for objective in spec.objective.objectives() {
        let method = spec.method_for(objective);
        design::check_available(problem, method)?;
        let one = DesignSpec {
            objective,
            method: Some(method),
            ..spec.design.clone()
        };
        design::check_size(problem, &one)?;
    }
    let nominal = crate::lqr::lqr_for(problem)?;
    let bounds = Bounds::new(problem, &nominal, spec.design.epsilon)?;
    let start = Instant::now();
    let points = run_points(problem, &nominal, &bounds, spec, on_done);
    Ok(SweepReport::new(
        problem,
        spec,
        bounds,
        points,
        start.elapsed().as_secs_f64(),
    ))
}

fn csv_num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| format!("{x:e}"))
}

fn csv_quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
}

/// The CSV of a sweep: one row per lambda.
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let mut s = String::from(
        "lambda,J_1,bound_1,T,bound_2,proposition_1,f,status,status_trace,status_trace_inverse,message\n",
    );
    for p in points {
        let st = |o: &Option<ObjectiveOutcome>| o.as_ref().map_or("", |o| o.status.as_str());
        let msg: Vec<String> = [&p.trace, &p.trace_inverse]
            .iter()
            .filter_map(|o| o.as_ref().and_then(|o| o.message.clone()))
            .collect();
        let _ = writeln!(
            s,
            "{:e},{},{},{},{},{},{:e},{},{},{},{}",
            p.lambda,
            csv_num(p.j1),
            csv_num(Some(p.trace_lower_bound)),
            csv_num(p.t),
            csv_num(p.trace_inverse_upper_bound),
            csv_num(Some(p.proposition1_bound)),
            p.f,
            p.status,
            st(&p.trace),
            st(&p.trace_inverse),
            csv_quote(&msg.join("; "))
        );
    }
    s
}
