//! Stage 2: ADMIRE (Section V-B), Table I. The nominal `K*`, Algorithm 1 (SDP), Algorithm 2
//! (CCP, the paper's split; its history is Figure 3's data) and the gradient method at the
//! paper's `lambda = 1`, `epsilon = 1e-5`, `delta = 10`, next to the paper's printed rows
//! ([`crate::paper::TABLE_I`]), with the qualitative findings checked ([`super::findings`]).

use super::findings::{self, Finding};
use super::{StageRecord, design_note, gradient_settings, hooks};
use crate::design::gradient;
use crate::design::trace_inverse_ccp::Split;
use crate::design::{self, DesignError, DesignResult, DesignSpec, Method, Objective, Status};
use crate::lqr::Lqr;
use crate::metrics::{self, GainMetrics};
use crate::model::Problem;
use crate::paper;
use serde::Serialize;
use std::time::Instant;

/// The stage's name.
pub const NAME: &str = "ADMIRE: Table I (K*, Alg. 1, Alg. 2, gradient)";

/// Why our Table I cannot match the paper's numbers.
pub const CAVEAT: &str = "The paper (Section V-B, Table I) does not print its A and B, and no \
public ADMIRE linearisation reproduces its Table I nominal row; examples/admire.toml is the \
public FOI/Durham-Bordignon-Beck linearisation at Mach 0.3, 2000 m (see the file's comments and \
tests/data/admire.json's caveat). The absolute numbers therefore differ; only the qualitative \
findings can be compared.";

/// One row of Table I.
#[derive(Debug, Clone, Serialize)]
pub struct TableRow {
    /// Gain label.
    pub gain: String,
    /// `tr(W)`.
    #[serde(rename = "trace_W")]
    pub trace_w: f64,
    /// `tr(W^-1)` (`None`: `W` numerically singular).
    #[serde(rename = "trace_Winv")]
    pub trace_winv: Option<f64>,
    /// Eigenvalues of `W`, descending.
    pub eigenvalues: Vec<f64>,
    /// `tr((P - P*) V)`.
    pub lq_excess: f64,
    /// Design status (`None` for `K*`).
    pub status: Option<Status>,
}

/// ADMIRE (Section V-B, Table I, Figure 3).
#[derive(Debug, Clone, Serialize)]
pub struct AdmireResults {
    /// Trade-off.
    pub lambda: f64,
    /// Regularisation.
    pub epsilon: f64,
    /// CCP tolerance.
    pub delta: f64,
    /// Nominal metrics.
    pub nominal: GainMetrics,
    /// Algorithm 1 (SDP).
    pub algorithm1: Option<DesignResult>,
    /// Algorithm 2 (CCP, the paper's split; its `history` is Figure 3's data).
    pub algorithm2: Option<DesignResult>,
    /// The gradient method.
    pub gradient: Option<DesignResult>,
    /// Table I, this model.
    pub table: Vec<TableRow>,
    /// The paper's Table I.
    pub paper_table: Vec<(String, Vec<f64>)>,
    /// Why the numbers differ.
    pub caveat: String,
    /// The qualitative findings of Table I, checked.
    pub findings: Vec<Finding>,
    /// The findings about Figure 3 (Algorithm 2's history), checked.
    pub figure3_findings: Vec<Finding>,
    /// Errors of failed designs.
    pub errors: Vec<String>,
}

fn table_row(gain: &str, m: &GainMetrics, status: Option<Status>) -> TableRow {
    TableRow {
        gain: gain.into(),
        trace_w: m.trace_w,
        trace_winv: m.trace_winv,
        eigenvalues: m.gramian_eigenvalues.clone(),
        lq_excess: m.lq_excess,
        status,
    }
}

/// Run the stage on ADMIRE `problem` with its nominal design `nominal`. The paper's `lambda`,
/// `epsilon` and `delta` come from the problem file's `[design]` table, else from
/// [`crate::paper`].
///
/// `deadline`: the run's ([`super::ReproduceSpec::time_limit`]).
pub fn stage(
    problem: &Problem,
    nominal: &Lqr,
    deadline: Option<Instant>,
) -> (Option<AdmireResults>, StageRecord) {
    let start = Instant::now();
    let d = &problem.design;
    let lambda = d.lambda.unwrap_or(paper::ADMIRE_LAMBDA);
    let base = DesignSpec {
        lambda: Some(lambda),
        epsilon: d.epsilon.unwrap_or(paper::ADMIRE_EPSILON),
        delta: d.delta.unwrap_or(paper::ADMIRE_DELTA),
        ..DesignSpec::for_problem(problem)
    };
    let (eps, delta) = (base.epsilon, base.delta);
    let nominal_m = match metrics::evaluate(problem, nominal, &nominal.k, Some(eps)) {
        Ok(m) => m,
        Err(e) => {
            let rec = StageRecord::new(NAME, start, false, true, vec![format!("K*: {e}")]);
            return (None, rec);
        }
    };
    // Algorithm 2 as the paper ran it: Lemma 4's split as printed.
    let ccp_spec = DesignSpec {
        objective: Objective::TraceInverse,
        method: Some(Method::Ccp),
        split: Split::Paper,
        ..base.clone()
    };
    let sdp_spec = DesignSpec {
        objective: Objective::Trace,
        method: Some(Method::Sdp),
        ..base.clone()
    };
    let grad_spec = DesignSpec {
        objective: Objective::TraceInverse,
        method: Some(Method::Gradient),
        ..base
    };
    let solve = |spec: &DesignSpec| design::solve_with(problem, nominal, spec, hooks(deadline));
    let (a2, (a1, grad)) = rayon::join(
        || solve(&ccp_spec),
        || {
            rayon::join(
                || solve(&sdp_spec),
                || {
                    let settings = gradient_settings(&grad_spec, deadline);
                    gradient::solve(problem, nominal, lambda, &settings)
                },
            )
        },
    );
    let mut notes = Vec::new();
    let mut errors = Vec::new();
    let mut ok = true;
    let mut failed = false;
    let mut keep = |label: &str, r: Result<DesignResult, DesignError>| match r {
        Ok(r) => {
            if !r.verdict().is_certified() {
                ok = false;
                notes.extend(design_note(label, &r));
            }
            Some(r)
        }
        Err(e) => {
            failed = true;
            notes.push(format!("{label}: failed: {e}"));
            errors.push(format!("{label}: {e}"));
            None
        }
    };
    let a1 = keep("Algorithm 1", a1);
    let a2 = keep("Algorithm 2", a2);
    let grad = keep("gradient method", grad);
    let mut table = vec![table_row("Nominal K*", &nominal_m, None)];
    for (label, r) in [
        ("Alg. 1 (SDP)", &a1),
        ("Alg. 2 (CCP)", &a2),
        ("gradient method", &grad),
    ] {
        if let Some(r) = r {
            table.push(table_row(label, &r.metrics, Some(r.status)));
        }
    }
    let findings = findings::admire_findings(
        &nominal_m,
        a1.as_ref().map(|r| &r.metrics),
        a2.as_ref().map(|r| &r.metrics),
        grad.as_ref().map(|r| &r.metrics),
    );
    let figure3_findings = a2
        .as_ref()
        .and_then(|r| r.history.as_deref())
        .map_or_else(Vec::new, findings::figure3_findings);
    let rec = StageRecord::new(NAME, start, ok && !failed, failed, notes);
    (
        Some(AdmireResults {
            lambda,
            epsilon: eps,
            delta,
            nominal: nominal_m,
            algorithm1: a1,
            algorithm2: a2,
            gradient: grad,
            table,
            paper_table: paper::TABLE_I
                .iter()
                .map(|(l, v)| (l.to_string(), v.to_vec()))
                .collect(),
            caveat: CAVEAT.into(),
            findings,
            figure3_findings,
            errors,
        }),
        rec,
    )
}
