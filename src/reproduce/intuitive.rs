//! Stage 1: the intuitive example (Section V-A). `A + BK*` and Algorithm 2's `A + B K_hat` at
//! `lambda = 0.01, 0.1` next to the paper's printed matrices ([`crate::paper`]), and Problem 2's
//! objective `T` of the paper's printed gain, of ours and of the gradient method's, next to the
//! brute-force optimum.

use super::findings::{self, Finding};
use super::{StageRecord, design_note, hooks};
use crate::Mat;
use crate::design::gradient;
use crate::design::trace_inverse_ccp::Split;
use crate::design::{self, DesignResult, DesignSpec, Method, Objective};
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics::{self, GainMetrics};
use crate::model::Problem;
use crate::paper;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The stage's name (its progress line and `stages[].name`).
pub const NAME: &str = "intuitive example: K*, Algorithm 2 at lambda = 0.01, 0.1";

/// A closed-loop matrix next to the paper's.
#[derive(Debug, Clone, Serialize)]
pub struct MatrixComparison {
    /// What is compared.
    pub label: String,
    /// The trade-off `lambda` (`None` for `K*`: not a design).
    pub lambda: Option<f64>,
    /// Our `A + BK`.
    pub ours: Vec<Vec<f64>>,
    /// The paper's printed `A + BK`.
    pub paper: Vec<Vec<f64>>,
    /// `max |ours - paper|` over the entries.
    pub max_abs_difference: f64,
    /// Whether the difference is within [`paper::MATRIX_TOLERANCE`].
    pub within_tolerance: bool,
    /// Whether the comparison is meaningful (at `lambda = 0.1`, `T` is flat along a ridge).
    pub meaningful: bool,
}

/// Problem 2's objective `T = tr(W_eps^-1 V^-1)` of several gains at one `lambda`.
#[derive(Debug, Clone, Serialize)]
pub struct TComparison {
    /// The trade-off.
    pub lambda: f64,
    /// `T` of Algorithm 2's gain (ours).
    pub ccp: f64,
    /// Which split the CCP used.
    pub ccp_split: String,
    /// `T` of the paper's printed gain (`K` recovered from its `A + BK`).
    pub paper_gain: f64,
    /// `tr((P - P*) V)` of the paper's printed gain (4-decimal rounding moves it off `lambda`).
    pub paper_gain_lq_excess: f64,
    /// `T` of the gradient method's gain.
    pub gradient: Option<f64>,
    /// The brute-force optimum, when known ([`paper::BRUTE_FORCE_T_01`]).
    pub brute_force: Option<f64>,
}

/// A design with a label.
#[derive(Debug, Clone, Serialize)]
pub struct LabelledDesign {
    /// Label.
    pub label: String,
    /// The settings in words.
    pub settings: String,
    /// Whether it counts for the stage's certification (informational runs do not).
    pub counts: bool,
    /// The design.
    pub result: DesignResult,
}

/// The intuitive example (Section V-A).
#[derive(Debug, Clone, Serialize)]
pub struct IntuitiveResults {
    /// Regularisation of Problem 2.
    pub epsilon: f64,
    /// CCP tolerance.
    pub delta: f64,
    /// Algorithm 2's iteration cap (the paper's split at `lambda = 0.1` reaches it).
    #[serde(skip)]
    pub ccp_max_iterations: usize,
    /// The nominal design's metrics.
    pub nominal: GainMetrics,
    /// The paper's printed gains, evaluated here (`K` from `A + BK`).
    pub paper_gains: Vec<(String, GainMetrics)>,
    /// Our designs.
    pub designs: Vec<LabelledDesign>,
    /// The matrix comparisons.
    pub matrices: Vec<MatrixComparison>,
    /// The comparisons of `T`.
    pub t: Vec<TComparison>,
    /// The paper's findings about this example (Section V-A), checked on our numbers.
    pub findings: Vec<Finding>,
}

impl IntuitiveResults {
    /// Our design labelled `label`.
    pub fn design(&self, label: &str) -> Option<&DesignResult> {
        self.designs
            .iter()
            .find(|d| d.label == label)
            .map(|d| &d.result)
    }
}

/// The paper's printed matrix as a [`Mat`].
pub fn mat2(m: &[[f64; 2]; 2]) -> Mat {
    Mat::from_fn(2, 2, |i, j| m[i][j])
}

fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
    (a - b).iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// `K` with `A + BK = M` in the least-squares sense (exact when `M - A` is in the range of `B`):
/// the gain behind a closed-loop matrix the paper prints.
pub fn gain_from_closed_loop(problem: &Problem, m: &Mat) -> Option<Mat> {
    let b = &problem.b;
    let btb = b.transpose() * b;
    let inv = linalg::inverse(&btb)?;
    Some(inv * b.transpose() * (m - &problem.a))
}

/// `T = tr(W_eps^-1 V^-1)` of a gain's metrics.
pub fn t_of(m: &GainMetrics) -> Option<f64> {
    m.trace_weps_inv_vinv
}

type Runner<'a> = Box<dyn Fn() -> Result<DesignResult, String> + Sync + 'a>;

/// One design of the stage: label, settings in words, whether it counts, and how to run it.
struct Job<'a> {
    label: String,
    settings: String,
    counts: bool,
    run: Runner<'a>,
}

/// The labels of Algorithm 2's reported designs, by `lambda`.
pub const CCP_001: &str = "Algorithm 2, lambda = 0.01";
/// See [`CCP_001`].
pub const CCP_01: &str = "Algorithm 2, lambda = 0.1";

/// The gradient method at `lambda`, without its history ([`super::gradient_settings`]).
fn gradient_job<'a>(
    problem: &'a Problem,
    nominal: &'a Lqr,
    spec: &DesignSpec,
    lambda: f64,
    deadline: Option<Instant>,
) -> Runner<'a> {
    let settings = super::gradient_settings(spec, deadline);
    Box::new(move || {
        gradient::solve(problem, nominal, lambda, &settings).map_err(|e| e.to_string())
    })
}

/// Run the stage on the intuitive example `problem` with its nominal design `nominal`.
///
/// `deadline`: the run's ([`super::ReproduceSpec::time_limit`]).
pub fn stage(
    problem: &Problem,
    nominal: &Lqr,
    deadline: Option<Instant>,
) -> (Option<IntuitiveResults>, StageRecord) {
    let start = Instant::now();
    let base = DesignSpec {
        objective: Objective::TraceInverse,
        method: Some(Method::Ccp),
        ..DesignSpec::for_problem(problem)
    };
    let (eps, delta) = (base.epsilon, base.delta);
    let mut notes = Vec::new();
    let nominal_m = match metrics::evaluate(problem, nominal, &nominal.k, Some(eps)) {
        Ok(m) => m,
        Err(e) => {
            let rec = StageRecord::new(NAME, start, false, true, vec![format!("K*: {e}")]);
            return (None, rec);
        }
    };
    // Algorithm 2 with the paper's split (Lemma 4 as printed) at lambda = 0.01; at 0.1 it creeps
    // and stops at the cap, so the reported design there uses the scaled split.
    let ccp = |lambda: f64, split: Split| DesignSpec {
        lambda: Some(lambda),
        split,
        ..base.clone()
    };
    let paper_001 = ccp(0.01, Split::Paper);
    let scaled_01 = ccp(0.1, Split::Scaled);
    let paper_01 = ccp(0.1, Split::Paper);
    let solve = |spec: &DesignSpec| {
        design::solve_with(problem, nominal, spec, hooks(deadline)).map_err(|e| e.to_string())
    };
    let grad_spec = DesignSpec {
        method: Some(Method::Gradient),
        ..base.clone()
    };
    let grad = |lambda: f64| gradient_job(problem, nominal, &grad_spec, lambda, deadline);
    let jobs: Vec<Job> = vec![
        Job {
            label: CCP_001.into(),
            settings: format!("paper's split, delta = {delta}, epsilon = {eps}"),
            counts: true,
            run: Box::new(move || solve(&paper_001)),
        },
        Job {
            label: CCP_01.into(),
            settings: format!("scaled split, delta = {delta}, epsilon = {eps}"),
            counts: true,
            run: Box::new(move || solve(&scaled_01)),
        },
        Job {
            label: "Algorithm 2, lambda = 0.1, paper's split (informational)".into(),
            settings: format!(
                "paper's split, delta = {delta}, epsilon = {eps}, at most {} iterations",
                paper_01.ccp_settings().max_iterations
            ),
            counts: false,
            run: Box::new(move || solve(&paper_01)),
        },
        Job {
            label: "gradient method, lambda = 0.01".into(),
            settings: format!("barrier quasi-Newton, epsilon = {eps}"),
            counts: true,
            run: grad(0.01),
        },
        Job {
            label: "gradient method, lambda = 0.1".into(),
            settings: format!("barrier quasi-Newton, epsilon = {eps}"),
            counts: true,
            run: grad(0.1),
        },
    ];
    let outcomes: Vec<Result<DesignResult, String>> = jobs.par_iter().map(|j| (j.run)()).collect();
    let mut ok = true;
    let mut failed = false;
    let mut designs = Vec::new();
    for (job, out) in jobs.iter().zip(outcomes) {
        match out {
            Ok(r) => {
                if job.counts && !r.verdict().is_certified() {
                    ok = false;
                    notes.extend(design_note(&job.label, &r));
                }
                designs.push(LabelledDesign {
                    label: job.label.clone(),
                    settings: job.settings.clone(),
                    counts: job.counts,
                    result: r,
                });
            }
            Err(e) => {
                if job.counts {
                    failed = true;
                }
                notes.push(format!("{}: failed: {e}", job.label));
            }
        }
    }
    let find = |label: &str| designs.iter().find(|d| d.label == label).map(|d| &d.result);
    let mut matrices = vec![MatrixComparison {
        label: "A + BK* (nominal LQR)".into(),
        lambda: None,
        ours: linalg::to_rows(&nominal_m.closed_loop),
        paper: paper::CLOSED_LOOP_STAR.iter().map(|r| r.to_vec()).collect(),
        max_abs_difference: max_abs_diff(&nominal_m.closed_loop, &mat2(&paper::CLOSED_LOOP_STAR)),
        within_tolerance: false,
        meaningful: true,
    }];
    let mut paper_gains = Vec::new();
    let mut t = Vec::new();
    for (lambda, paper_m, label, meaningful) in [
        (0.01, &paper::CLOSED_LOOP_001, CCP_001, true),
        (0.1, &paper::CLOSED_LOOP_01, CCP_01, false),
    ] {
        let pm = mat2(paper_m);
        let pg = gain_from_closed_loop(problem, &pm)
            .and_then(|k| metrics::evaluate(problem, nominal, &k, Some(eps)).ok());
        if let Some(r) = find(label) {
            matrices.push(MatrixComparison {
                label: format!("A + B K_hat, {label}"),
                lambda: Some(lambda),
                ours: linalg::to_rows(&r.metrics.closed_loop),
                paper: paper_m.iter().map(|r| r.to_vec()).collect(),
                max_abs_difference: max_abs_diff(&r.metrics.closed_loop, &pm),
                within_tolerance: false,
                meaningful,
            });
            if let (Some(pg), Some(ours)) = (&pg, t_of(&r.metrics)) {
                let grad = find(&format!("gradient method, lambda = {lambda}"))
                    .and_then(|g| t_of(&g.metrics));
                if let Some(paper_t) = t_of(pg) {
                    t.push(TComparison {
                        lambda,
                        ccp: ours,
                        ccp_split: if lambda == 0.01 { "paper" } else { "scaled" }.into(),
                        paper_gain: paper_t,
                        paper_gain_lq_excess: pg.lq_excess,
                        gradient: grad,
                        brute_force: (lambda == 0.1).then_some(paper::BRUTE_FORCE_T_01),
                    });
                }
            }
        }
        match pg {
            Some(m) => paper_gains.push((format!("paper's gain, lambda = {lambda}"), m)),
            None => notes.push(format!(
                "the paper's lambda = {lambda} gain could not be evaluated"
            )),
        }
    }
    for m in &mut matrices {
        m.within_tolerance = m.max_abs_difference <= paper::MATRIX_TOLERANCE;
    }
    let mut results = IntuitiveResults {
        epsilon: eps,
        delta,
        ccp_max_iterations: base.ccp_settings().max_iterations,
        nominal: nominal_m,
        paper_gains,
        designs,
        matrices,
        t,
        findings: Vec::new(),
    };
    results.findings = findings::intuitive_findings(&results);
    let rec = StageRecord::new(NAME, start, ok && !failed, failed, notes);
    (Some(results), rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gain_from_closed_loop() {
        let p = Problem::from_toml_str(super::super::INTUITIVE_TOML, "intuitive").unwrap();
        let m = mat2(&paper::CLOSED_LOOP_01);
        let k = gain_from_closed_loop(&p, &m).unwrap();
        assert!((k[(0, 0)] + 0.8572).abs() < 1e-12 && (k[(0, 1)] + 1.0018).abs() < 1e-12);
    }
}
