//! Stage 3: Figures 1 and 2, a sweep of `lambda` on the intuitive example through the library
//! sweep engine ([`crate::sweep::run_points`]): Problem 1 by the dual search, Problem 2 by
//! Algorithm 2 (scaled split), every design checked against Lemma 1, Theorem 2 and
//! Proposition 1; the gradient method at the same `lambda`s as Figure 1's extra markers
//! (informational).

use super::StageRecord;
use super::findings::{self, Finding};
use crate::bounds::Bounds;
use crate::design::trace_inverse_ccp::Split;
use crate::design::{DesignSpec, Method};
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::report::format::sig;
use crate::sweep::{self, ObjectiveOutcome, SweepObjective, SweepReport, SweepSpec};
use crate::verdict::Certification;
use serde::Serialize;
use std::time::Instant;

/// The stage's name.
pub const NAME: &str = "Figures 1-2: sweep of lambda on the intuitive example";

/// Smallest `lambda` of the sweep: below Theorem 2.2's `lambda*` (1.07e-4 on the intuitive
/// example), so that its bound shows.
pub const LAMBDA_MIN: f64 = 1e-5;
/// Largest `lambda` of the sweep.
pub const LAMBDA_MAX: f64 = 1.0;
/// Points of the (log-spaced) sweep; `--quick` uses [`QUICK_POINTS`].
pub const POINTS: usize = 21;
/// Points of the quick sweep.
pub const QUICK_POINTS: usize = 7;

/// The stage's results: the sweep, the gradient method's extra markers and the findings about
/// Figure 1 (in `results.json` as the keys `sweep`, `sweep_gradient` and `sweep_findings`;
/// `Default`: the stage failed).
#[derive(Debug, Clone, Default, Serialize)]
pub struct SweepOut {
    /// Figures 1 and 2 (`advobs sweep`'s JSON; Problem 2 by Algorithm 2 with the scaled split;
    /// `None`: the stage failed).
    #[serde(rename = "sweep")]
    pub report: Option<SweepReport>,
    /// The gradient method at the sweep's `lambda` values (Figure 1's extra markers), with the
    /// bounds checked as `advobs sweep` does; informational (not counted for the exit code).
    #[serde(rename = "sweep_gradient")]
    pub gradient: Vec<ObjectiveOutcome>,
    /// The paper's findings about Figure 1 (the bounds of Section III on the intuitive
    /// example), checked on the sweep ([`findings::figure1_findings`]).
    #[serde(rename = "sweep_findings")]
    pub findings: Vec<Finding>,
}

/// Run the stage on the intuitive example `problem` with its nominal design `nominal`.
///
/// `deadline`: the run's ([`super::ReproduceSpec::time_limit`]), the sweeps' time limit.
pub fn stage(
    problem: &Problem,
    nominal: &Lqr,
    quick: bool,
    deadline: Option<Instant>,
) -> (SweepOut, StageRecord) {
    let start = Instant::now();
    let base = DesignSpec::for_problem(problem);
    let fail = |msg: String| {
        let rec = StageRecord::new(NAME, start, false, true, vec![msg]);
        (SweepOut::default(), rec)
    };
    let bounds = match Bounds::new(problem, nominal, base.epsilon) {
        Ok(b) => b,
        Err(e) => return fail(format!("bounds: {e}")),
    };
    let nominal_m = match metrics::evaluate(problem, nominal, &nominal.k, Some(base.epsilon)) {
        Ok(m) => m,
        Err(e) => return fail(format!("K*: {e}")),
    };
    let points = if quick { QUICK_POINTS } else { POINTS };
    let lambdas = sweep::lambda_grid(LAMBDA_MIN, LAMBDA_MAX, points, true);
    let design = DesignSpec {
        split: Split::Scaled,
        time_limit: deadline.map(|d| d.saturating_duration_since(Instant::now())),
        ..base
    };
    let main = SweepSpec::new(lambdas.clone(), design.clone());
    let grad = SweepSpec {
        objective: SweepObjective::TraceInverse,
        trace_inverse_method: Method::Gradient,
        ..SweepSpec::new(lambdas.clone(), design)
    };
    let (pts, grad_pts) = rayon::join(
        || sweep::run_points(problem, nominal, &bounds, &main, &|| {}),
        || sweep::run_points(problem, nominal, &bounds, &grad, &|| {}),
    );
    let gradient: Vec<ObjectiveOutcome> = grad_pts
        .into_iter()
        .filter_map(|p| p.trace_inverse)
        .collect();
    let failed_points = pts
        .iter()
        .filter(|p| p.status == Certification::Failed)
        .count();
    let mut notes = Vec::new();
    for p in &pts {
        for o in [&p.trace, &p.trace_inverse].into_iter().flatten() {
            if !o.status.is_certified() {
                notes.push(format!(
                    "lambda = {}: {} {}: {}",
                    sig(p.lambda, 3),
                    o.method,
                    o.status,
                    o.message.clone().unwrap_or_else(|| o.notes.join("; "))
                ));
            }
        }
    }
    let gradient_uncertified = gradient.iter().filter(|o| !o.status.is_certified()).count();
    if gradient_uncertified > 0 {
        notes.push(format!(
            "the gradient method (extra markers, not counted) is not certified at \
             {gradient_uncertified} of {} points: {}",
            gradient.len(),
            gradient
                .iter()
                .zip(&lambdas)
                .filter(|(o, _)| !o.status.is_certified())
                .map(|(o, l)| format!(
                    "lambda = {}: {}",
                    sig(*l, 3),
                    o.message.clone().unwrap_or_else(|| o.notes.join("; "))
                ))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
    }
    let report = SweepReport::new(problem, &main, bounds, pts, start.elapsed().as_secs_f64());
    let all_ok = report.status.is_certified();
    let findings = findings::figure1_findings(&report, &nominal_m);
    let rec = StageRecord::new(NAME, start, all_ok, failed_points > 0, notes);
    (
        SweepOut {
            report: Some(report),
            gradient,
            findings,
        },
        rec,
    )
}
