//! Stage 5: Problem 1 by both methods. Problem 1 is convex (Theorem 3), so the paper's SDP
//! (Algorithm 1) and the scalar dual search must reach the same optimum; this stage solves both
//! on both examples at several `lambda` and compares `tr(W V)` and `K`.

use super::{StageRecord, hooks};
use crate::design::{self, DesignSpec, Method, Objective, Status};
use crate::lqr::Lqr;
use crate::model::Problem;
use crate::report::format::sig;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The stage's name.
pub const NAME: &str = "Problem 1: Algorithm 1 (SDP) vs dual search";

/// Relative agreement required between the SDP and the dual search on `tr(W V)`.
pub const AGREEMENT_TRACE: f64 = 1e-6;
/// Relative agreement required between the SDP and the dual search on `K` (Frobenius).
pub const AGREEMENT_GAIN: f64 = 1e-4;

/// One Problem 1 comparison.
#[derive(Debug, Clone, Serialize)]
pub struct AgreementRow {
    /// Example name.
    pub example: String,
    /// Trade-off.
    pub lambda: f64,
    /// `tr(W V)` by the dual search.
    pub trace_wv_dual: Option<f64>,
    /// `tr(W V)` by the SDP (Algorithm 1).
    pub trace_wv_sdp: Option<f64>,
    /// `|sdp - dual| / |dual|` on `tr(W V)`.
    pub trace_wv_relative_difference: Option<f64>,
    /// `||K_sdp - K_dual||_F / ||K_dual||_F`.
    pub gain_relative_difference: Option<f64>,
    /// Status of the dual search.
    pub dual_status: Option<Status>,
    /// Status of the SDP.
    pub sdp_status: Option<Status>,
    /// Seconds of the dual search.
    pub dual_seconds: f64,
    /// Seconds of the SDP.
    pub sdp_seconds: f64,
    /// Both certified and within [`AGREEMENT_TRACE`], [`AGREEMENT_GAIN`].
    pub agree: bool,
    /// Errors.
    pub errors: Vec<String>,
}

fn opt_sig(v: Option<f64>, digits: usize) -> String {
    v.map_or("undefined".into(), |x| sig(x, digits))
}

fn opt_status(s: Option<Status>) -> &'static str {
    s.map_or("failed", Status::name)
}

fn compare(
    problem: &Problem,
    nominal: &Lqr,
    lambda: f64,
    deadline: Option<Instant>,
) -> AgreementRow {
    let spec = |method| DesignSpec {
        objective: Objective::Trace,
        method: Some(method),
        lambda: Some(lambda),
        ..DesignSpec::for_problem(problem)
    };
    let solve = |method| {
        let t = Instant::now();
        let r = design::solve_with(problem, nominal, &spec(method), hooks(deadline));
        (r, t.elapsed().as_secs_f64())
    };
    let (dual, dual_seconds) = solve(Method::Dual);
    let (sdp, sdp_seconds) = solve(Method::Sdp);
    let mut errors = Vec::new();
    let dual = dual.map_err(|e| errors.push(format!("dual: {e}"))).ok();
    let sdp = sdp.map_err(|e| errors.push(format!("sdp: {e}"))).ok();
    let (tr_rel, k_rel) = match (&dual, &sdp) {
        (Some(d), Some(s)) => (
            Some((s.metrics.trace_wv - d.metrics.trace_wv).abs() / d.metrics.trace_wv.abs()),
            Some((&s.metrics.k - &d.metrics.k).norm() / d.metrics.k.norm()),
        ),
        _ => (None, None),
    };
    let agree = dual.as_ref().is_some_and(|r| r.verdict().is_certified())
        && sdp.as_ref().is_some_and(|r| r.verdict().is_certified())
        && tr_rel.is_some_and(|x| x <= AGREEMENT_TRACE)
        && k_rel.is_some_and(|x| x <= AGREEMENT_GAIN);
    AgreementRow {
        example: problem.name.clone().unwrap_or_default(),
        lambda,
        trace_wv_dual: dual.as_ref().map(|d| d.metrics.trace_wv),
        trace_wv_sdp: sdp.as_ref().map(|s| s.metrics.trace_wv),
        trace_wv_relative_difference: tr_rel,
        gain_relative_difference: k_rel,
        dual_status: dual.as_ref().map(|d| d.status),
        sdp_status: sdp.as_ref().map(|s| s.status),
        dual_seconds,
        sdp_seconds,
        agree,
        errors,
    }
}

/// Run the stage on `cases` (problem, its nominal design, `lambda`), in parallel.
pub fn stage(
    cases: &[(&Problem, &Lqr, f64)],
    deadline: Option<Instant>,
) -> (Vec<AgreementRow>, StageRecord) {
    let start = Instant::now();
    let rows: Vec<AgreementRow> = cases
        .par_iter()
        .map(|&(problem, nominal, lambda)| compare(problem, nominal, lambda, deadline))
        .collect();
    let failed = rows.iter().any(|r| !r.errors.is_empty());
    let notes: Vec<String> = rows
        .iter()
        .filter(|r| !r.agree)
        .map(|r| {
            format!(
                "{} lambda = {}: dual {}, SDP {}, tr(WV) rel. diff {}, K rel. diff {} {}",
                r.example,
                r.lambda,
                opt_status(r.dual_status),
                opt_status(r.sdp_status),
                opt_sig(r.trace_wv_relative_difference, 2),
                opt_sig(r.gain_relative_difference, 2),
                r.errors.join("; ")
            )
        })
        .collect();
    let ok = notes.is_empty();
    (rows, StageRecord::new(NAME, start, ok, failed, notes))
}
