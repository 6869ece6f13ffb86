//! `advobs reproduce [--out DIR] [--quick]`: every numerical result of the paper (Section V) on
//! the bundled examples, into `DIR/report.md`, a self-contained `DIR/report.html`,
//! `DIR/results.json` (every number; `null` only for undefined quantities, each listed with the
//! reason under `nulls`), `DIR/table1.md` and `DIR/figures/fig{1,2,3,4}_*.{svg,png}` (+ CSV data).
//!
//! Stages (independent ones run in parallel with rayon):
//! 1. the intuitive example (Section V-A): `A + BK*` and Algorithm 2's `A + B K_hat` at
//!    `lambda = 0.01, 0.1` next to the paper's printed matrices, and the objective `T` of the
//!    paper's gain, ours and the gradient method's;
//! 2. ADMIRE, Table I: nominal `K*`, Algorithm 1, Algorithm 2 and the gradient method, next to the
//!    paper's row values, with the qualitative findings checked from the numbers;
//! 3. Figures 1 and 2 (trade-off with the Section III bounds, Lemma 1's `f`), via `advobs sweep`'s
//!    functions;
//! 4. Figure 3 (Algorithm 2's iterations on ADMIRE) and Figure 4 (the adversary's observer under
//!    the three gains);
//! 5. Problem 1 by both methods (SDP and dual search) on both examples, with their agreement.
//!
//! Exit 0 when every stage is certified (designs converged, evidence checked), 1 when a stage did
//! not converge or failed (the report is still written, with the failure shown), 2 for a bad
//! `--out`.

use super::{CliError, Outcome};
use crate::Mat;
use crate::adversary::{self, Scenario, SimulationSettings};
use crate::bounds::Bounds;
use crate::design::DesignSpec;
use crate::design::trace_inverse_ccp::{self as ccp, CcpSettings, Split};
use crate::design::trace_inverse_gradient::{self as gradient, GradientSettings};
use crate::design::{DesignResult, IterationRecord, Method, Status, trace_dual, trace_sdp};
use crate::linalg;
use crate::lqr::{self, Lqr};
use crate::metrics::{self, GainMetrics};
use crate::model::Problem;
use crate::report::figures;
use crate::report::paper::{self, Block, Check, Document, FigureRef, Table};
use crate::report::plot::{self, Figure, LegendPosition, Line, Marker, Panel, Rgb, Series};
use crate::report::trajectories;
use crate::sweep::{self, ObjectiveOutcome, SweepObjective, SweepReport, SweepSpec};
use crate::verdict::Certification;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `advobs reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (created if needed; existing report files are overwritten).
    #[arg(long, default_value = "./advobs-report")]
    pub out: PathBuf,
    /// Fewer sweep points and Problem 1 comparisons (for tests); the paper's designs are the same.
    #[arg(long)]
    pub quick: bool,
}

/// The bundled intuitive example (Section V-A).
const INTUITIVE_TOML: &str = include_str!("../../examples/intuitive.toml");
/// The bundled ADMIRE example (Section V-B).
const ADMIRE_TOML: &str = include_str!("../../examples/admire.toml");

/// The paper's `A + B K*` (Section V-A).
pub const PAPER_CLOSED_LOOP_STAR: [[f64; 2]; 2] = [[-0.4472, 0.3095], [-0.4472, -0.6905]];
/// The paper's `A + B K_hat` from Algorithm 2 at `lambda = 0.01` (Section V-A).
pub const PAPER_CLOSED_LOOP_001: [[f64; 2]; 2] = [[-0.4873, 0.1905], [-0.4873, -0.8095]];
/// The paper's `A + B K_hat` from Algorithm 2 at `lambda = 0.1` (Section V-A).
pub const PAPER_CLOSED_LOOP_01: [[f64; 2]; 2] = [[-0.8572, -0.0018], [-0.8572, -1.0018]];
/// Tolerance of the matrix comparisons: the paper prints 4 decimals.
pub const MATRIX_TOLERANCE: f64 = 5e-4;
/// Problem 2's optimum on the intuitive example at `lambda = 0.1`, `eps = 1e-4`, from a
/// brute-force search over `K` (independent of every method here; see `tests/ccp.rs`).
pub const BRUTE_FORCE_T_01: f64 = 20003.9;
/// The paper's Table I (its own ADMIRE model): rows Nominal, Alg. 1, Alg. 2; columns `tr(W)`,
/// `tr(W^-1)`, `lambda_1..lambda_5` (from `tests/data/admire.json`, `paper_table_I`).
pub const PAPER_TABLE_I: [(&str, [f64; 7]); 3] = [
    (
        "Nominal K*",
        [13.82, 558.0, 9.79, 3.63, 0.341, 0.0709, 0.0018],
    ),
    ("Alg. 1", [11.01, 598.0, 9.34, 1.28, 0.331, 0.0520, 0.0018]),
    (
        "Alg. 2",
        [13.80, 31504.0, 9.78, 3.60, 0.351, 0.0707, 0.00003],
    ),
];
/// Smallest `lambda` of the sweep (Figures 1 and 2).
pub const SWEEP_LAMBDA_MIN: f64 = 1e-5;
/// Largest `lambda` of the sweep.
pub const SWEEP_LAMBDA_MAX: f64 = 1.0;
/// Relative agreement required between the SDP and the dual search on `tr(W V)`.
pub const AGREEMENT_TRACE: f64 = 1e-6;
/// Relative agreement required between the SDP and the dual search on `K` (Frobenius).
pub const AGREEMENT_GAIN: f64 = 1e-4;

const CAVEAT: &str = "The paper (Section V-B, Table I) does not print its A and B, and no public \
ADMIRE linearisation reproduces its Table I nominal row; examples/admire.toml is the public \
FOI/Durham-Bordignon-Beck linearisation at Mach 0.3, 2000 m (see the file's comments and \
tests/data/admire.json's caveat). The absolute numbers therefore differ; only the qualitative \
findings can be compared.";

// ---------------------------------------------------------------------------------------------
// Results (the JSON of results.json)
// ---------------------------------------------------------------------------------------------

/// How a stage ended.
#[derive(Debug, Clone, Serialize)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// `certified`, `not_certified` or `failed`.
    pub status: Certification,
    /// Wall-clock seconds of the stage.
    pub seconds: f64,
    /// Why a stage is not certified, and other remarks.
    pub notes: Vec<String>,
}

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
    /// Whether the difference is within [`MATRIX_TOLERANCE`].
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
    /// The brute-force optimum, when known.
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
}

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

/// A checked qualitative finding.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// The claim.
    pub claim: String,
    /// Whether our numbers support it.
    pub holds: bool,
    /// The numbers.
    pub evidence: String,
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
    /// The qualitative findings, checked.
    pub findings: Vec<Finding>,
    /// Errors of failed designs.
    pub errors: Vec<String>,
}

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

/// Figure 4: one gain's simulation summary.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationRecord {
    /// Gain label.
    pub gain: String,
    /// RMS estimation error per state over `[0, t_end]`.
    pub rms_error: Vec<f64>,
    /// RMS estimation error per state over `[t_end/2, t_end]` (noise-driven part).
    pub rms_error_second_half: Vec<f64>,
    /// Peak `|e_i|`.
    pub peak_error: Vec<f64>,
    /// Running cost at `t_end`.
    pub final_cost: f64,
    /// Largest relative mismatch of the observer poles.
    pub observer_pole_error: f64,
    /// Spectral norm of the adversary's observer gain `L` (large when the pair is nearly
    /// unobservable: the observer must amplify the noisy measurements).
    pub observer_gain_norm: f64,
}

/// Figure 4's experiment.
#[derive(Debug, Clone, Serialize)]
pub struct Figure4Results {
    /// Observer poles.
    pub observer_poles: Vec<f64>,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Horizon.
    pub t_end: f64,
    /// Time step.
    pub dt: f64,
    /// Noise seed.
    pub seed: u64,
    /// Sinusoids per sensor.
    pub sinusoids: usize,
    /// Amplitude of each sinusoid.
    pub magnitude: f64,
    /// Largest frequency (cycles per unit time).
    pub max_frequency: f64,
    /// The three runs.
    pub runs: Vec<SimulationRecord>,
    /// The paper's observations, checked.
    pub findings: Vec<Finding>,
}

/// Everything `advobs reproduce` computed (`results.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Results {
    /// The program and version.
    pub program: String,
    /// `certified` when every stage is.
    pub status: Certification,
    /// Whether `--quick` was given.
    pub quick: bool,
    /// Worker threads.
    pub threads: usize,
    /// Wall-clock seconds of the whole run (before writing files).
    pub wall_seconds: f64,
    /// The stages.
    pub stages: Vec<StageRecord>,
    /// Section V-A.
    pub intuitive: Option<IntuitiveResults>,
    /// Section V-B, Table I and Figure 3.
    pub admire: Option<AdmireResults>,
    /// Figures 1 and 2 (`advobs sweep`'s JSON; Problem 2 by Algorithm 2 with the scaled split).
    pub sweep: Option<SweepReport>,
    /// The gradient method at the sweep's `lambda` values (Figure 1's extra markers), with the
    /// bounds checked as `advobs sweep` does; informational (not counted for the exit code).
    pub sweep_gradient: Vec<ObjectiveOutcome>,
    /// Figure 4.
    pub figure4: Option<Figure4Results>,
    /// Problem 1 by both methods.
    pub problem1_agreement: Vec<AgreementRow>,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
    /// Every `null` in this file, with the reason.
    pub nulls: Vec<NullReason>,
}

/// Why a value of `results.json` is `null`.
#[derive(Debug, Clone, Serialize)]
pub struct NullReason {
    /// JSON path, e.g. `admire.algorithm2.history[3].trace_winv`.
    pub path: String,
    /// The reason.
    pub reason: String,
}

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

fn load(text: &str, origin: &str) -> Result<(Problem, Lqr), CliError> {
    let p = Problem::from_toml_str(text, origin)
        .map_err(|e| CliError::Failed(format!("bundled example {origin}: {e}")))?;
    let l = lqr::lqr_for(&p).map_err(|e| CliError::Failed(format!("{origin}: LQR: {e}")))?;
    Ok((p, l))
}

fn mat2(m: &[[f64; 2]; 2]) -> Mat {
    Mat::from_fn(2, 2, |i, j| m[i][j])
}

fn max_abs_diff(a: &Mat, b: &Mat) -> f64 {
    (a - b).iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// `K` with `A + BK = M` in the least-squares sense (exact when `M - A` is in the range of `B`).
fn gain_from_closed_loop(problem: &Problem, m: &Mat) -> Option<Mat> {
    let b = &problem.b;
    let btb = b.transpose() * b;
    let inv = linalg::inverse(&btb)?;
    Some(inv * b.transpose() * (m - &problem.a))
}

fn t_of(m: &GainMetrics) -> Option<f64> {
    m.trace_weps_inv_vinv
}

pub use crate::report::format::sig;

fn opt_sig(v: Option<f64>, digits: usize) -> String {
    v.map_or("undefined".into(), |x| sig(x, digits))
}

fn mat_inline(m: &Mat, decimals: usize) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            let cells: Vec<String> = (0..m.ncols())
                .map(|j| format!("{:.decimals$}", m[(i, j)]))
                .collect();
            format!("[{}]", cells.join(", "))
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

fn status_word(s: Status) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_else(|| format!("{s:?}"))
}

fn ccp_iterations(r: &DesignResult) -> usize {
    r.history.as_ref().map_or(0, |h| h.len().saturating_sub(1))
}

/// Progress lines on stderr, one per stage, with the elapsed time since the start.
struct Progress {
    start: Instant,
}

impl Progress {
    fn stage(&self, rec: &StageRecord) {
        eprintln!(
            "[{:>6.2} s] {:<58} {} ({:.2} s)",
            self.start.elapsed().as_secs_f64(),
            rec.name,
            rec.status,
            rec.seconds
        );
    }
}

fn stage_record(
    name: &str,
    start: Instant,
    ok: bool,
    failed: bool,
    notes: Vec<String>,
) -> StageRecord {
    StageRecord {
        name: name.to_string(),
        status: if failed {
            Certification::Failed
        } else if ok {
            Certification::Certified
        } else {
            Certification::NotCertified
        },
        seconds: start.elapsed().as_secs_f64(),
        notes,
    }
}

fn gradient_settings(epsilon: f64) -> GradientSettings {
    GradientSettings {
        epsilon,
        record_history: false,
        ..Default::default()
    }
}

fn design_note(label: &str, r: &DesignResult) -> Option<String> {
    (!r.verdict().is_certified()).then(|| {
        format!(
            "{label}: status {}{}",
            status_word(r.status),
            if r.notes.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.notes.join("; "))
            }
        )
    })
}

// ---------------------------------------------------------------------------------------------
// Stage 1: the intuitive example
// ---------------------------------------------------------------------------------------------

fn intuitive_stage(problem: &Problem, nominal: &Lqr) -> (Option<IntuitiveResults>, StageRecord) {
    let start = Instant::now();
    let name = "intuitive example: K*, Algorithm 2 at lambda = 0.01, 0.1";
    let eps = problem.design.epsilon.unwrap_or(1e-4);
    let delta = problem.design.delta.unwrap_or(1e-3);
    let mut notes = Vec::new();
    let nominal_m = match metrics::evaluate(problem, nominal, &nominal.k, Some(eps)) {
        Ok(m) => m,
        Err(e) => {
            let rec = stage_record(name, start, false, true, vec![format!("K*: {e}")]);
            return (None, rec);
        }
    };
    let paper_ccp = CcpSettings {
        epsilon: eps,
        delta,
        ..Default::default()
    };
    let scaled_ccp = CcpSettings {
        split: Split::Scaled,
        p_split: Split::Scaled,
        ..paper_ccp.clone()
    };
    // (label, settings text, counts for certification, lambda, runner)
    type Job<'a> = (
        String,
        String,
        bool,
        f64,
        Box<dyn Fn() -> Result<DesignResult, String> + Sync + 'a>,
    );
    let jobs: Vec<Job> = vec![
        (
            "Algorithm 2, lambda = 0.01".into(),
            format!("paper's split, delta = {delta}, epsilon = {eps}"),
            true,
            0.01,
            Box::new(|| ccp::solve(problem, nominal, 0.01, &paper_ccp).map_err(|e| e.to_string())),
        ),
        (
            "Algorithm 2, lambda = 0.1".into(),
            format!("scaled split, delta = {delta}, epsilon = {eps}"),
            true,
            0.1,
            Box::new(|| ccp::solve(problem, nominal, 0.1, &scaled_ccp).map_err(|e| e.to_string())),
        ),
        (
            "Algorithm 2, lambda = 0.1, paper's split (informational)".into(),
            format!(
                "paper's split, delta = {delta}, epsilon = {eps}, at most {} iterations",
                paper_ccp.max_iterations
            ),
            false,
            0.1,
            Box::new(|| ccp::solve(problem, nominal, 0.1, &paper_ccp).map_err(|e| e.to_string())),
        ),
        (
            "gradient method, lambda = 0.01".into(),
            format!("barrier quasi-Newton, epsilon = {eps}"),
            true,
            0.01,
            Box::new(|| {
                gradient::solve(problem, nominal, 0.01, &gradient_settings(eps))
                    .map_err(|e| e.to_string())
            }),
        ),
        (
            "gradient method, lambda = 0.1".into(),
            format!("barrier quasi-Newton, epsilon = {eps}"),
            true,
            0.1,
            Box::new(|| {
                gradient::solve(problem, nominal, 0.1, &gradient_settings(eps))
                    .map_err(|e| e.to_string())
            }),
        ),
    ];
    let outcomes: Vec<Result<DesignResult, String>> = jobs.par_iter().map(|j| (j.4)()).collect();
    let mut ok = true;
    let mut failed = false;
    let mut designs = Vec::new();
    for (job, out) in jobs.iter().zip(outcomes) {
        match out {
            Ok(r) => {
                if job.2 && !r.verdict().is_certified() {
                    ok = false;
                    notes.extend(design_note(&job.0, &r));
                }
                designs.push(LabelledDesign {
                    label: job.0.clone(),
                    settings: job.1.clone(),
                    counts: job.2,
                    result: r,
                });
            }
            Err(e) => {
                if job.2 {
                    failed = true;
                }
                notes.push(format!("{}: failed: {e}", job.0));
            }
        }
    }
    let find = |label: &str| designs.iter().find(|d| d.label == label).map(|d| &d.result);
    let mut matrices = vec![MatrixComparison {
        label: "A + BK* (nominal LQR)".into(),
        lambda: None,
        ours: linalg::to_rows(&nominal_m.closed_loop),
        paper: PAPER_CLOSED_LOOP_STAR.iter().map(|r| r.to_vec()).collect(),
        max_abs_difference: max_abs_diff(&nominal_m.closed_loop, &mat2(&PAPER_CLOSED_LOOP_STAR)),
        within_tolerance: false,
        meaningful: true,
    }];
    let mut paper_gains = Vec::new();
    let mut t = Vec::new();
    for (lambda, paper_m, label, meaningful) in [
        (
            0.01,
            &PAPER_CLOSED_LOOP_001,
            "Algorithm 2, lambda = 0.01",
            true,
        ),
        (
            0.1,
            &PAPER_CLOSED_LOOP_01,
            "Algorithm 2, lambda = 0.1",
            false,
        ),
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
                        brute_force: (lambda == 0.1).then_some(BRUTE_FORCE_T_01),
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
        m.within_tolerance = m.max_abs_difference <= MATRIX_TOLERANCE;
    }
    let rec = stage_record(name, start, ok && !failed, failed, notes);
    (
        Some(IntuitiveResults {
            epsilon: eps,
            delta,
            nominal: nominal_m,
            paper_gains,
            designs,
            matrices,
            t,
        }),
        rec,
    )
}

// ---------------------------------------------------------------------------------------------
// Stage 2: ADMIRE, Table I
// ---------------------------------------------------------------------------------------------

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

fn admire_findings(
    nom: &GainMetrics,
    a1: Option<&GainMetrics>,
    a2: Option<&GainMetrics>,
    grad: Option<&GainMetrics>,
) -> Vec<Finding> {
    let mut out = Vec::new();
    let ev = |m: &GainMetrics| m.gramian_eigenvalues.clone();
    let n0 = ev(nom);
    let last = |v: &[f64]| v.last().copied().unwrap_or(f64::NAN);
    if let Some(a1) = a1 {
        let e1 = ev(a1);
        let drops: Vec<f64> = n0.iter().zip(&e1).map(|(a, b)| a - b).collect();
        let total = nom.trace_w - a1.trace_w;
        let top2: f64 = drops.iter().take(2).sum();
        out.push(Finding {
            claim: "Alg. 1 lowers tr(W) mostly through the larger eigenvalues (λ₁, λ₂ account for more than half of the decrease)".into(),
            holds: total > 0.0 && top2 > 0.5 * total,
            evidence: format!(
                "tr(W): {} → {} (−{}); decrease of λ₁ + λ₂ = {} ({:.0}% of it)",
                sig(nom.trace_w, 4),
                sig(a1.trace_w, 4),
                sig(total, 3),
                sig(top2, 3),
                100.0 * top2 / total
            ),
        });
        let rel5 = (last(&e1) - last(&n0)).abs() / last(&n0);
        out.push(Finding {
            claim: "Alg. 1 leaves the smallest eigenvalue λ₅ nearly unchanged (within 10%; the paper: 0.00180 → 0.00180)".into(),
            holds: rel5 <= 0.1,
            evidence: format!("λ₅: {} → {} ({:+.1}%)", sig(last(&n0), 3), sig(last(&e1), 3), 100.0 * (last(&e1) / last(&n0) - 1.0)),
        });
        let rel: Vec<f64> = n0.iter().zip(&e1).map(|(a, b)| (a - b) / a).collect();
        let significant: Vec<usize> = rel
            .iter()
            .enumerate()
            .filter(|(_, r)| **r > 0.2)
            .map(|(i, _)| i + 1)
            .collect();
        out.push(Finding {
            claim: "Alg. 1: only λ₂ and λ₄ fall significantly (by more than 20%; the paper: −65%, −27%, the others ≤ 5%)".into(),
            holds: significant == vec![2, 4],
            evidence: format!(
                "relative decreases {}",
                rel.iter().enumerate().map(|(i, r)| format!("λ{}: {:.0}%", sub(i + 1), 100.0 * r)).collect::<Vec<_>>().join(", ")
            ),
        });
    }
    for (label, m) in [("Alg. 2", a2), ("gradient method", grad)] {
        let Some(m) = m else { continue };
        let e = ev(m);
        let ratio = last(&n0) / last(&e);
        out.push(Finding {
            claim: format!("{label} drives the smallest eigenvalue λ₅ down by at least 10x (the paper: 0.00180 → 0.00003, 60x)"),
            holds: ratio >= 10.0,
            evidence: format!("λ₅: {} → {} ({}x)", sig(last(&n0), 3), sig(last(&e), 3), sig(ratio, 3)),
        });
        match (nom.trace_winv, m.trace_winv) {
            (Some(a), Some(b)) => {
                let r = b / a;
                out.push(Finding {
                    claim: format!("{label} raises tr(W⁻¹) by at least an order of magnitude (the paper: 558 → 31504, 56x = 1.75 decades)"),
                    holds: r >= 10.0,
                    evidence: format!("tr(W⁻¹): {} → {} ({}x = {:.2} decades)", sig(a, 4), sig(b, 4), sig(r, 3), r.log10()),
                });
            }
            _ => out.push(Finding {
                claim: format!("{label} raises tr(W⁻¹) by at least an order of magnitude"),
                holds: m.trace_winv.is_none(),
                evidence: "tr(W⁻¹) undefined (W numerically singular) for one of the gains".into(),
            }),
        }
        let rel = (m.trace_w - nom.trace_w).abs() / nom.trace_w;
        out.push(Finding {
            claim: format!(
                "{label} leaves tr(W) nearly unchanged (within 5%; the paper: 13.82 → 13.80)"
            ),
            holds: rel <= 0.05,
            evidence: format!(
                "tr(W): {} → {} ({:+.2}%)",
                sig(nom.trace_w, 4),
                sig(m.trace_w, 4),
                100.0 * (m.trace_w / nom.trace_w - 1.0)
            ),
        });
    }
    out
}

fn sub(i: usize) -> char {
    char::from_u32(0x2080 + (i as u32 % 10)).unwrap_or('?')
}

fn admire_stage(problem: &Problem, nominal: &Lqr) -> (Option<AdmireResults>, StageRecord) {
    let start = Instant::now();
    let name = "ADMIRE: Table I (K*, Alg. 1, Alg. 2, gradient)";
    let lambda = problem.design.lambda.unwrap_or(1.0);
    let eps = problem.design.epsilon.unwrap_or(1e-5);
    let delta = problem.design.delta.unwrap_or(10.0);
    let nominal_m = match metrics::evaluate(problem, nominal, &nominal.k, Some(eps)) {
        Ok(m) => m,
        Err(e) => {
            return (
                None,
                stage_record(name, start, false, true, vec![format!("K*: {e}")]),
            );
        }
    };
    let ccp_s = CcpSettings {
        epsilon: eps,
        delta,
        ..Default::default()
    };
    let sdp_s = trace_sdp::SdpDesignSettings {
        epsilon: Some(eps),
        ..Default::default()
    };
    let (a2, (a1, grad)) = rayon::join(
        || ccp::solve(problem, nominal, lambda, &ccp_s),
        || {
            rayon::join(
                || trace_sdp::solve(problem, nominal, lambda, &sdp_s),
                || gradient::solve(problem, nominal, lambda, &gradient_settings(eps)),
            )
        },
    );
    let mut notes = Vec::new();
    let mut errors = Vec::new();
    let mut ok = true;
    let mut failed = false;
    let mut keep = |label: &str, r: Result<DesignResult, crate::design::DesignError>| match r {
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
    let findings = admire_findings(
        &nominal_m,
        a1.as_ref().map(|r| &r.metrics),
        a2.as_ref().map(|r| &r.metrics),
        grad.as_ref().map(|r| &r.metrics),
    );
    let rec = stage_record(name, start, ok && !failed, failed, notes);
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
            paper_table: PAPER_TABLE_I
                .iter()
                .map(|(l, v)| (l.to_string(), v.to_vec()))
                .collect(),
            caveat: CAVEAT.into(),
            findings,
            errors,
        }),
        rec,
    )
}

// ---------------------------------------------------------------------------------------------
// Stage 3: Figures 1 and 2 (the sweep)
// ---------------------------------------------------------------------------------------------

struct SweepOut {
    report: SweepReport,
    /// The gradient method at the same lambdas (extra markers in Figure 1; not counted).
    gradient: Vec<ObjectiveOutcome>,
}

fn sweep_stage(problem: &Problem, nominal: &Lqr, quick: bool) -> (Option<SweepOut>, StageRecord) {
    let start = Instant::now();
    let name = "Figures 1-2: sweep of lambda on the intuitive example";
    let eps = problem.design.epsilon.unwrap_or(1e-4);
    let delta = problem.design.delta.unwrap_or(1e-3);
    let bounds = match Bounds::new(problem, nominal, eps) {
        Ok(b) => b,
        Err(e) => {
            return (
                None,
                stage_record(name, start, false, true, vec![format!("bounds: {e}")]),
            );
        }
    };
    // From below Theorem 2.2's lambda* (1.07e-4 here), so that its bound shows, to 1.
    let points = if quick { 7 } else { 21 };
    let lambdas = sweep::lambda_grid(SWEEP_LAMBDA_MIN, SWEEP_LAMBDA_MAX, points, true);
    let design = DesignSpec {
        epsilon: eps,
        delta,
        split: Split::Scaled,
        ..DesignSpec::default()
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
                    "lambda = {}: {:?} {}: {}",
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
            "the gradient method (extra markers, not counted) is not certified at {gradient_uncertified} of {} points: {}",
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
    let rec = stage_record(name, start, all_ok, failed_points > 0, notes);
    (Some(SweepOut { report, gradient }), rec)
}

// ---------------------------------------------------------------------------------------------
// Stage 4: Figure 4 (the adversary's observer)
// ---------------------------------------------------------------------------------------------

struct Fig4Out {
    results: Figure4Results,
    trajectories: Vec<(String, adversary::Trajectory)>,
}

fn figure4_stage(
    problem: &Problem,
    nominal: &Lqr,
    admire: Option<&AdmireResults>,
) -> (Option<Fig4Out>, StageRecord) {
    let start = Instant::now();
    let name = "Figure 4: adversary's observer under K*, Alg. 1, Alg. 2";
    let fail = |msg: String| (None, stage_record(name, start, false, true, vec![msg]));
    let Some(ad) = admire else {
        return fail("the ADMIRE designs are missing".into());
    };
    let (Some(a1), Some(a2)) = (&ad.algorithm1, &ad.algorithm2) else {
        return fail("Algorithm 1 or Algorithm 2 failed on ADMIRE; nothing to simulate".into());
    };
    let poles: Vec<f64> = problem
        .simulation
        .observer_poles
        .clone()
        .unwrap_or_else(|| vec![-15.0, -5.0, -2.0, -2.0, -1.0]);
    let settings = SimulationSettings {
        t_end: problem.simulation.t_end.unwrap_or(20.0),
        seed: problem.simulation.seed.unwrap_or(0),
        ..Default::default()
    };
    let (x0, x0_source) = match &problem.simulation.x0 {
        Some(x) => (
            crate::Vector::from_vec(x.clone()),
            "the problem file's [simulation] x0".to_string(),
        ),
        None => match adversary::draw_initial_state(&problem.v, settings.seed) {
            Ok(x) => (
                x,
                format!("a draw x0 ~ N(0, V) with seed {}", settings.seed),
            ),
            Err(e) => return fail(format!("x0: {e}")),
        },
    };
    let pole_pairs: Vec<(f64, f64)> = poles.iter().map(|&p| (p, 0.0)).collect();
    let gains: Vec<(String, Mat)> = vec![
        ("K* (nominal)".into(), nominal.k.clone()),
        ("Algorithm 1".into(), a1.metrics.k.clone()),
        ("Algorithm 2".into(), a2.metrics.k.clone()),
    ];
    let runs: Vec<Result<adversary::AdversaryRun, String>> = gains
        .par_iter()
        .map(|(_, k)| {
            let sc = Scenario {
                a: &problem.a,
                b: &problem.b,
                k,
                c: &problem.c,
                q: &problem.q,
                r: &problem.r,
            };
            adversary::simulate_adversary(&sc, &pole_pairs, &x0, &settings)
                .map_err(|e| e.to_string())
        })
        .collect();
    let mut records = Vec::new();
    let mut trajectories = Vec::new();
    let mut notes = Vec::new();
    for ((label, _), run) in gains.iter().zip(runs) {
        match run {
            Ok(run) => {
                records.push(SimulationRecord {
                    gain: label.clone(),
                    rms_error: run.summary.rms_error_per_state.clone(),
                    rms_error_second_half: run.summary.rms_error_second_half_per_state.clone(),
                    peak_error: run.summary.peak_error_per_state.clone(),
                    final_cost: run.summary.final_cost,
                    observer_pole_error: run.observer.max_pole_error,
                    observer_gain_norm: linalg::spectral_norm(&run.observer.gain),
                });
                if run.observer.max_pole_error > 1e-6 {
                    notes.push(format!(
                        "{label}: observer poles placed with relative error {:.1e}",
                        run.observer.max_pole_error
                    ));
                }
                trajectories.push((label.clone(), run.trajectory));
            }
            Err(e) => return fail(format!("{label}: {e}")),
        }
    }
    let findings = figure4_findings(&records);
    let ok = notes.is_empty();
    let rec = stage_record(name, start, ok, false, notes);
    (
        Some(Fig4Out {
            results: Figure4Results {
                observer_poles: poles,
                x0: x0.iter().copied().collect(),
                x0_source,
                t_end: settings.t_end,
                dt: settings.dt,
                seed: settings.seed,
                sinusoids: settings.noise.count,
                magnitude: settings.noise.magnitude,
                max_frequency: settings.noise.max_freq_hz,
                runs: records,
                findings,
            },
            trajectories,
        }),
        rec,
    )
}

fn figure4_findings(runs: &[SimulationRecord]) -> Vec<Finding> {
    let mut out = Vec::new();
    let [nom, a1, a2] = runs else { return out };
    let ratio = |r: &SimulationRecord| -> Vec<f64> {
        r.rms_error_second_half
            .iter()
            .zip(&nom.rms_error_second_half)
            .map(|(a, b)| a / b)
            .collect()
    };
    let fmt = |v: &[f64]| {
        v.iter()
            .enumerate()
            .map(|(i, r)| format!("x{}: {}x", sub(i + 1), sig(*r, 3)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let r1 = ratio(a1);
    out.push(Finding {
        claim: "Alg. 1 magnifies the adversary's estimation error in every state (RMS over t ∈ [10, 20] larger than under K*)".into(),
        holds: r1.iter().all(|r| *r > 1.0),
        evidence: format!("RMS error ratio Alg. 1 / K*: {}", fmt(&r1)),
    });
    let r2 = ratio(a2);
    let argmax = r2
        .iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |acc, (i, r)| {
            if *r > acc.1 { (i, *r) } else { acc }
        })
        .0;
    out.push(Finding {
        claim: "Alg. 2 hits the fourth state (q, pitch rate) hardest: its estimation error grows most relative to K*".into(),
        holds: argmax == 3,
        evidence: format!("RMS error ratio Alg. 2 / K*: {}", fmt(&r2)),
    });
    out.push(Finding {
        claim: "Alg. 2 costs a little more than Alg. 1 (running cost at t = 20)".into(),
        holds: a2.final_cost >= a1.final_cost,
        evidence: format!(
            "J(20): K* {}, Alg. 1 {} ({:+.2}%), Alg. 2 {} ({:+.2}%)",
            sig(nom.final_cost, 4),
            sig(a1.final_cost, 4),
            100.0 * (a1.final_cost / nom.final_cost - 1.0),
            sig(a2.final_cost, 4),
            100.0 * (a2.final_cost / nom.final_cost - 1.0)
        ),
    });
    out
}

// ---------------------------------------------------------------------------------------------
// Stage 5: Problem 1 by both methods
// ---------------------------------------------------------------------------------------------

fn agreement_stage(cases: &[(&Problem, &Lqr, f64)]) -> (Vec<AgreementRow>, StageRecord) {
    let start = Instant::now();
    let name = "Problem 1: Algorithm 1 (SDP) vs dual search";
    let rows: Vec<AgreementRow> = cases
        .par_iter()
        .map(|&(problem, nominal, lambda)| {
            let t0 = Instant::now();
            let dual = trace_dual::solve(
                problem,
                nominal,
                lambda,
                &trace_dual::DualSettings::default(),
            );
            let dual_seconds = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let sdp = trace_sdp::solve(
                problem,
                nominal,
                lambda,
                &trace_sdp::SdpDesignSettings::default(),
            );
            let sdp_seconds = t1.elapsed().as_secs_f64();
            let mut errors = Vec::new();
            let dual = dual.map_err(|e| errors.push(format!("dual: {e}"))).ok();
            let sdp = sdp.map_err(|e| errors.push(format!("sdp: {e}"))).ok();
            let (tr_rel, k_rel) = match (&dual, &sdp) {
                (Some(d), Some(s)) => (
                    Some(
                        (s.metrics.trace_wv - d.metrics.trace_wv).abs() / d.metrics.trace_wv.abs(),
                    ),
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
        })
        .collect();
    let failed = rows.iter().any(|r| !r.errors.is_empty());
    let notes: Vec<String> = rows
        .iter()
        .filter(|r| !r.agree)
        .map(|r| {
            format!(
                "{} lambda = {}: dual {:?}, SDP {:?}, tr(WV) rel. diff {}, K rel. diff {} {}",
                r.example,
                r.lambda,
                r.dual_status,
                r.sdp_status,
                opt_sig(r.trace_wv_relative_difference, 2),
                opt_sig(r.gain_relative_difference, 2),
                r.errors.join("; ")
            )
        })
        .collect();
    let ok = notes.is_empty();
    (rows, stage_record(name, start, ok, failed, notes))
}

// ---------------------------------------------------------------------------------------------
// Figures
// ---------------------------------------------------------------------------------------------

const C_GRAD: Rgb = Rgb(204, 121, 167);

fn figure1(s: &SweepOut) -> Figure {
    let mut fig = figures::tradeoff_figure(&s.report);
    fig.title = Some(format!(
        "Figure 1 — intuitive example: minimum values of Problems 1 and 2 and the Section III bounds (ε = {})",
        plot::tick_label(s.report.epsilon)
    ));
    if let Some(p2) = fig.panels.get_mut(1) {
        if let Some(first) = p2.series.first_mut() {
            first.label = "T(λ) (Algorithm 2, CCP, scaled split)".into();
        }
        let pts: Vec<(f64, f64)> = s
            .report
            .points
            .iter()
            .zip(&s.gradient)
            .filter(|(_, o)| o.status.is_certified())
            .filter_map(|(p, o)| o.value.map(|t| (p.lambda, t)))
            .collect();
        p2.series.insert(
            1,
            Series::markers("T(λ) (gradient method)", pts, Marker::Triangle).with_color(C_GRAD),
        );
    }
    fig
}

fn figure2(s: &SweepOut) -> Figure {
    let mut fig = figures::f_figure(&s.report);
    fig.title = Some("Figure 2 — intuitive example: Lemma 1's bound f(λ) on ||K − K*||".into());
    fig
}

fn figure3(r: &DesignResult) -> Figure {
    let h: &[IterationRecord] = r.history.as_deref().unwrap_or(&[]);
    let n = h.first().map_or(0, |x| x.gramian_eigenvalues.len());
    let mut eig = Panel::new(
        "Eigenvalues λᵢ(W) of the observability Gramian",
        "iteration j of Algorithm 2",
        "λᵢ(W)",
    )
    .log_axes(false, true)
    .with_legend(LegendPosition::LowerLeft);
    for i in 0..n {
        let pts: Vec<(f64, f64)> = h
            .iter()
            .map(|x| {
                (
                    x.iteration as f64,
                    x.gramian_eigenvalues.get(i).copied().unwrap_or(f64::NAN),
                )
            })
            .collect();
        eig = eig.with_series(
            Series::line(format!("λ{}", sub(i + 1)), pts)
                .with_color(plot::PALETTE[i % plot::PALETTE.len()]),
        );
    }
    let tr = Panel::new(
        "Trace of the inverse Gramian",
        "iteration j of Algorithm 2",
        "tr(W⁻¹)",
    )
    .log_axes(false, true)
    .with_legend(LegendPosition::LowerRight)
    .with_series(
        Series::line(
            "tr(W⁻¹)",
            h.iter()
                .map(|x| (x.iteration as f64, x.trace_winv.unwrap_or(f64::NAN)))
                .collect(),
        )
        .with_color(plot::PALETTE[0]),
    )
    .with_series(
        Series::line(
            "T = tr(W_ε⁻¹V⁻¹) (Problem 2's objective)",
            h.iter().map(|x| (x.iteration as f64, x.t)).collect(),
        )
        .with_line(Line::Dashed)
        .with_color(plot::PALETTE[1]),
    );
    Figure::row(
        Some("Figure 3 — ADMIRE: the Gramian over Algorithm 2's iterations (λ = 1)".into()),
        vec![eig, tr],
    )
}

/// Start of the zoomed window of Figure 4's middle column (after the observer's transient).
const ZOOM_FROM: f64 = 5.0;

fn fig4_runs(out: &Fig4Out) -> Vec<trajectories::Run<'_>> {
    out.trajectories
        .iter()
        .zip(["nominal", "alg1", "alg2"])
        .map(|((label, tr), tag)| trajectories::Run {
            label,
            tag,
            trajectory: tr,
        })
        .collect()
}

fn figure4(out: &Fig4Out) -> Figure {
    trajectories::figure4(
        Some(format!(
            "Figure 4 — ADMIRE: the adversary's estimation errors and the running cost (λ = 1, observer poles {})",
            out.results
                .observer_poles
                .iter()
                .map(|p| plot::tick_label(*p))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        &fig4_runs(out),
        Some(ZOOM_FROM),
    )
}

fn fig4_csv(out: &Fig4Out) -> String {
    trajectories::runs_csv(&fig4_runs(out))
}

fn fig3_csv(r: &DesignResult) -> String {
    let h = r.history.as_deref().unwrap_or(&[]);
    let n = h.first().map_or(0, |x| x.gramian_eigenvalues.len());
    let mut s = String::from("iteration");
    for i in 0..n {
        s.push_str(&format!(",lambda_{}", i + 1));
    }
    s.push_str(",trace_Winv,T,trace_Y,lq_excess,feasible\n");
    for x in h {
        s.push_str(&x.iteration.to_string());
        for v in &x.gramian_eigenvalues {
            s.push_str(&format!(",{v:e}"));
        }
        s.push_str(&format!(
            ",{},{:e},{},{:e},{}\n",
            x.trace_winv.map_or(String::new(), |v| format!("{v:e}")),
            x.t,
            x.trace_y.map_or(String::new(), |v| format!("{v:e}")),
            x.lq_excess,
            x.feasible
        ));
    }
    s
}

// ---------------------------------------------------------------------------------------------
// results.json: the nulls and their reasons
// ---------------------------------------------------------------------------------------------

fn null_reason(key: &str) -> &'static str {
    match key {
        "trace_Winv" | "trace_Winv_Vinv" => {
            "W is numerically singular (smallest eigenvalue <= 1e-13 x largest): the pair (A + BK, C) \
             is unobservable to working precision, so tr(W^-1) is undefined"
        }
        "trace_inverse_upper_bound" => {
            "Theorem 2.2's upper bound is infinite (not finite) for lambda >= lambda*"
        }
        "primal_residual" | "dual_residual" => "not reported: this method uses no conic solver",
        "message" => "no error: the design returned a result",
        "trace_y" => "not a CCP iterate",
        "gradient" => "the gradient method did not return a certified result at this lambda",
        "brute_force" => "no brute-force optimum is known at this lambda",
        "lambda" => "not a design (the nominal LQR gain K*)",
        "status" => "not a design (the nominal LQR gain K*)",
        "T" => "Problem 2 was not solved (or failed) at this lambda",
        "J_1" => "Problem 1 was not solved (or failed) at this lambda",
        "algorithm1" | "algorithm2" | "intuitive" | "admire" | "sweep" | "figure4" => {
            "the stage failed: see stages[].notes"
        }
        _ => "not available: the computation failed or does not apply (see the stage's notes)",
    }
}

fn collect_nulls(v: &Value, path: &str, key: &str, out: &mut Vec<NullReason>) {
    match v {
        Value::Null => out.push(NullReason {
            path: path.to_string(),
            reason: null_reason(key).to_string(),
        }),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                collect_nulls(x, &format!("{path}[{i}]"), key, out);
            }
        }
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                collect_nulls(x, &p, k, out);
            }
        }
        _ => {}
    }
}

// ---------------------------------------------------------------------------------------------
// The document
// ---------------------------------------------------------------------------------------------

struct Figures {
    fig1: Option<FigureRef>,
    fig2: Option<FigureRef>,
    fig3: Option<FigureRef>,
    fig4: Option<FigureRef>,
}

fn heading(level: u8, text: &str, id: &str) -> Block {
    Block::Heading {
        level,
        text: text.into(),
        id: id.into(),
    }
}

fn p(text: impl Into<String>) -> Block {
    Block::Paragraph(text.into())
}

fn stage_status(blocks: &mut Vec<Block>, rec: Option<&StageRecord>) {
    if let Some(r) = rec {
        let ok = r.status.is_certified();
        let mut text = format!(
            "Stage **{}**: {} in {:.2} s.",
            r.name,
            r.status.as_str().replace('_', " "),
            r.seconds
        );
        if !r.notes.is_empty() {
            text.push_str(&format!(" Notes: {}", r.notes.join(" · ")));
        }
        blocks.push(Block::Status { ok, text });
    }
}

fn findings_block(f: &[Finding]) -> Block {
    Block::Checks(
        f.iter()
            .map(|x| Check {
                claim: x.claim.clone(),
                holds: x.holds,
                evidence: x.evidence.clone(),
            })
            .collect(),
    )
}

/// Table I as rows of cells: ours, then the paper's.
fn table1(ad: &AdmireResults) -> Table {
    let mut rows = Vec::new();
    for r in &ad.table {
        let mut row = vec![r.gain.clone(), sig(r.trace_w, 4), opt_sig(r.trace_winv, 4)];
        row.extend(r.eigenvalues.iter().map(|v| sig(*v, 3)));
        row.push(sig(r.lq_excess.max(0.0), 3));
        rows.push(row);
    }
    let first_ref = rows.len();
    for (label, v) in &ad.paper_table {
        let mut row = vec![format!("paper: {label}")];
        row.extend(v.iter().map(|x| format!("{x}")));
        row.push(String::new());
        rows.push(row);
    }
    let n = ad.table.first().map_or(5, |r| r.eigenvalues.len());
    let mut header = vec!["gain".to_string(), "tr(W)".into(), "tr(W⁻¹)".into()];
    header.extend((1..=n).map(|i| format!("λ{}", sub(i))));
    header.push("tr((P − P*)V)".into());
    Table {
        caption: Some(format!(
            "Table I — ADMIRE, λ = {}, ε = {}, δ = {}: eigenvalues λ₁ ≥ … ≥ λ₅ of W and the traces (shaded: the paper's printed values, its own ADMIRE model)",
            sig(ad.lambda, 2),
            plot::tick_label(ad.epsilon),
            sig(ad.delta, 2)
        )),
        header,
        rows: rows.clone(),
        reference_rows: (first_ref..rows.len()).collect(),
    }
}

/// Table I as aligned text (`table1.txt`-style, for the README).
fn table1_markdown(ad: &AdmireResults) -> String {
    let doc = Document {
        title: "Table I (ADMIRE) — advobs reproduce".into(),
        blocks: vec![
            Block::Table(table1(ad)),
            p(CAVEAT),
            findings_block(&ad.findings),
        ],
    };
    paper::to_markdown(&doc)
}

fn document(res: &Results, figs: &Figures) -> Document {
    let mut b = Vec::new();
    let stage = |name: &str| res.stages.iter().find(|s| s.name.starts_with(name));
    let ok_all = res.status.is_certified();
    b.push(p(format!(
        "Every numerical result of Fotiadis & Topcu, \"Adversarial Observability and Performance Trade-offs in Optimal Control\" (Section V), recomputed by `advobs reproduce`{} with {} ({} threads, {:.1} s). All numbers are in `results.json`; figures are under `figures/` as SVG and PNG.",
        if res.quick { " --quick" } else { "" },
        res.program,
        res.threads,
        res.wall_seconds
    )));
    b.push(Block::Status {
        ok: ok_all,
        text: if ok_all {
            "Every stage is certified (designs converged; residuals, constraint slack and stability checked).".into()
        } else {
            "Some stage is **not certified** (see below); the report shows the best results found.".into()
        },
    });
    b.push(Block::Table(Table {
        caption: Some("Stages".into()),
        header: vec!["stage".into(), "status".into(), "seconds".into()],
        rows: res
            .stages
            .iter()
            .map(|s| {
                vec![
                    s.name.clone(),
                    s.status.as_str().replace('_', " "),
                    format!("{:.2}", s.seconds),
                ]
            })
            .collect(),
        reference_rows: vec![],
    }));

    // ---- Section V-A
    b.push(heading(2, "Intuitive example (Section V-A)", "intuitive"));
    stage_status(&mut b, stage("intuitive"));
    if let Some(it) = &res.intuitive {
        b.push(p(format!(
            "`dx/dt = [[0, 1], [0, 0]] x + [1, 1]' u`, `y = [1, 0] x`, `Q = 0.2 I`, `R = 1`, `V = I`, ε = {}, δ = {}. Algorithm 2 starts from `K*`. At λ = 0.01 it runs with the paper's DC split; at λ = 0.1 the paper's split makes `tr(Y)` creep up by tens per iteration and misses δ = 10⁻³ within {} iterations, so the reported design uses the scaled split (`Split::Scaled`, same subproblem family, blocks rescaled), which converges to the brute-force optimum.",
            plot::tick_label(it.epsilon),
            plot::tick_label(it.delta),
            CcpSettings::default().max_iterations
        )));
        let rows: Vec<Vec<String>> = it
            .matrices
            .iter()
            .map(|m| {
                let ours = linalg::dense::from_rows(&m.ours).unwrap_or_else(|| Mat::zeros(0, 0));
                let paper_m =
                    linalg::dense::from_rows(&m.paper).unwrap_or_else(|| Mat::zeros(0, 0));
                vec![
                    m.label.clone(),
                    format!("`{}`", mat_inline(&ours, 4)),
                    format!("`{}`", mat_inline(&paper_m, 4)),
                    format!("{:.1e}", m.max_abs_difference),
                    if !m.meaningful {
                        "not comparable (ridge; compare T)".into()
                    } else if m.within_tolerance {
                        "within 5e-4".into()
                    } else {
                        "**differs**".into()
                    },
                ]
            })
            .collect();
        b.push(Block::Table(Table {
            caption: Some("Closed-loop matrices: ours vs the paper's printed ones".into()),
            header: vec![
                "matrix".into(),
                "ours".into(),
                "paper".into(),
                "max |difference|".into(),
                "verdict".into(),
            ],
            rows,
            reference_rows: vec![],
        }));
        b.push(p("At λ = 0.1 the objective `T = tr(W_ε⁻¹V⁻¹)` is flat along a ridge of gains that nearly decouple x₁ from x₂ (upper-right entry of `A + BK` near 0), so different solvers stop at visibly different `K` with almost the same `T`; the meaningful comparison is `T`:"));
        let trows: Vec<Vec<String>> =
            it.t.iter()
                .map(|t| {
                    vec![
                        sig(t.lambda, 2),
                        format!("{} ({} split)", sig(t.ccp, 6), t.ccp_split),
                        format!(
                            "{} (excess {})",
                            sig(t.paper_gain, 6),
                            sig(t.paper_gain_lq_excess, 6)
                        ),
                        opt_sig(t.gradient, 6),
                        t.brute_force.map_or("—".into(), |v| sig(v, 6)),
                    ]
                })
                .collect();
        b.push(Block::Table(Table {
            caption: Some("Problem 2's objective T = tr(W_ε⁻¹V⁻¹) (larger is better)".into()),
            header: vec![
                "λ".into(),
                "T, our Algorithm 2".into(),
                "T of the paper's gain".into(),
                "T, gradient method".into(),
                "brute-force optimum".into(),
            ],
            rows: trows,
            reference_rows: vec![],
        }));
        let mut items = Vec::new();
        for d in &it.designs {
            items.push(format!(
                "{}{} — {}: status `{}`, {} iterations, T = {}, excess {} (λ = {}), {:.2} s",
                d.label,
                if d.counts { "" } else { " [not counted]" },
                d.settings,
                status_word(d.result.status),
                if d.result.method == Method::Ccp {
                    ccp_iterations(&d.result)
                } else {
                    d.result.solver.iterations
                },
                opt_sig(t_of(&d.result.metrics), 6),
                sig(d.result.metrics.lq_excess, 4),
                sig(d.result.lambda, 2),
                d.result.solver.solve_seconds
            ));
        }
        b.push(p("The designs:"));
        b.push(Block::List(items));
    }

    // ---- Figures 1, 2
    b.push(heading(
        2,
        "Figures 1 and 2: the trade-off and the bounds of Section III",
        "fig12",
    ));
    stage_status(&mut b, stage("Figures 1-2"));
    if let Some(s) = &res.sweep {
        b.push(p(format!(
            "{} values of λ from {} to {} (log-spaced; the range starts below λ* so that Theorem 2.2's bound shows). Problem 1 by the dual search (exact; it agrees with Algorithm 1, see below), Problem 2 by Algorithm 2 (scaled split) with the gradient method's values as extra markers; the bounds are Theorem 2 and Proposition 1, checked on every designed gain ({} of {} points certified). λ* of Theorem 2.2 is {}: above it the Theorem 2.2 bound on T is infinite.",
            s.points.len(),
            plot::tick_label(SWEEP_LAMBDA_MIN),
            plot::tick_label(SWEEP_LAMBDA_MAX),
            s.certified_points,
            s.points.len(),
            sig(s.lambda_star, 4)
        )));
    }
    if let Some(f) = &figs.fig1 {
        b.push(Block::Figure(f.clone()));
    }
    if let Some(f) = &figs.fig2 {
        b.push(Block::Figure(f.clone()));
    }
    if let Some(s) = &res.sweep {
        let holds1 = s.points.iter().all(|p| {
            p.trace
                .as_ref()
                .is_none_or(|o| o.bound_holds == Some(true) && o.lemma1_holds == Some(true))
        });
        let holds2 = s.points.iter().all(|p| {
            p.trace_inverse
                .as_ref()
                .is_none_or(|o| o.bound_holds == Some(true) && o.lemma1_holds == Some(true))
        });
        let ratio1: Vec<f64> = s
            .points
            .iter()
            .filter_map(|p| p.j1.map(|j| p.trace_lower_bound / j))
            .collect();
        let ratio2: Vec<f64> = s
            .points
            .iter()
            .filter_map(|p| p.t.map(|t| t / p.proposition1_bound))
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        b.push(findings_block(&[
            Finding {
                claim: "The lower bounds are correct: Theorem 2.1 and Lemma 1 hold on every Problem 1 design".into(),
                holds: holds1,
                evidence: format!("bound / J₁ between {} and {}", sig(ratio1.iter().copied().fold(f64::INFINITY, f64::min), 3), sig(ratio1.iter().copied().fold(0.0, f64::max), 3)),
            },
            Finding {
                claim: "…and Theorem 2.2, Proposition 1 and Lemma 1 hold on every Problem 2 design".into(),
                holds: holds2,
                evidence: format!("T / Proposition 1 bound between {} and {}", sig(ratio2.iter().copied().fold(f64::INFINITY, f64::min), 3), sig(ratio2.iter().copied().fold(0.0, f64::max), 3)),
            },
            Finding {
                claim: "The bounds are tighter for Problem 1 than for Problem 2 (mean bound/value ratio closer to 1)".into(),
                holds: mean(&ratio1) > mean(&ratio2),
                evidence: format!("mean bound/J₁ = {}, mean T/bound = {}", sig(mean(&ratio1), 3), sig(mean(&ratio2), 3)),
            },
        ]));
    }

    // ---- Table I
    b.push(heading(
        2,
        "ADMIRE aircraft: Table I (Section V-B)",
        "table1",
    ));
    stage_status(&mut b, stage("ADMIRE"));
    if let Some(ad) = &res.admire {
        b.push(p(format!(
            "n = 5 states, m = 7 inputs, the adversary measures states 1, 3, 5 (α, p, r); `Q = I`, `R = 10 I`, `V = I`, λ = {}, ε = {}, Algorithm 2 with the paper's split and δ = {} (\"scaled according to this setup's cost function\"), started at `K*`.",
            sig(ad.lambda, 2),
            plot::tick_label(ad.epsilon),
            sig(ad.delta, 2)
        )));
        b.push(Block::Table(table1(ad)));
        b.push(p(format!("**Why the numbers differ.** {CAVEAT}")));
        b.push(p(
            "The qualitative findings of Section V-B, checked on our numbers:",
        ));
        b.push(findings_block(&ad.findings));
        for (label, r) in [
            ("Algorithm 1", &ad.algorithm1),
            ("Algorithm 2", &ad.algorithm2),
            ("gradient method", &ad.gradient),
        ] {
            if let Some(r) = r {
                b.push(p(format!(
                    "{label}: status `{}`, {}, {:.2} s, constraint slack {:.1e}.",
                    status_word(r.status),
                    if r.method == Method::Ccp {
                        format!("{} CCP iterations", ccp_iterations(r))
                    } else {
                        format!("{} iterations", r.solver.iterations)
                    },
                    r.solver.solve_seconds,
                    r.constraint_slack
                )));
            }
        }
    }

    // ---- Figure 3
    b.push(heading(
        2,
        "Figure 3: Algorithm 2's iterations on ADMIRE",
        "fig3",
    ));
    if let Some(f) = &figs.fig3 {
        b.push(p("As in the paper, the eigenvalue that moves most is the smallest one, driven towards zero, while the others barely change; `tr(W⁻¹)` rises by orders of magnitude. Data: `figures/fig3_iterations.csv`."));
        b.push(Block::Figure(f.clone()));
    } else {
        b.push(Block::Status {
            ok: false,
            text: "Algorithm 2 did not return a history on ADMIRE; no Figure 3.".into(),
        });
    }

    // ---- Figure 4
    b.push(heading(
        2,
        "Figure 4: the adversary's observer under the three gains",
        "fig4",
    ));
    stage_status(&mut b, stage("Figure 4"));
    if let Some(f4) = &res.figure4 {
        b.push(p(format!(
            "The adversary knows `A + BK` and runs a Luenberger observer with poles {} on `y = Cx + n(t)`, `n` = {} sinusoids per sensor with amplitude {} and frequencies in (0, {}] (seed {}), from `x̂(0) = 0`; `x(0)` is {}: `{}`. Exact first-order-hold simulation on t ∈ [0, {}] with step {}. Data: `figures/fig4_trajectories.csv`.",
            f4.observer_poles.iter().map(|x| plot::tick_label(*x)).collect::<Vec<_>>().join(", "),
            f4.sinusoids,
            plot::tick_label(f4.magnitude),
            sig(f4.max_frequency, 3),
            f4.seed,
            f4.x0_source,
            mat_inline(&Mat::from_row_slice(1, f4.x0.len(), &f4.x0), 3),
            plot::tick_label(f4.t_end),
            plot::tick_label(f4.dt)
        )));
        if let Some(f) = &figs.fig4 {
            b.push(Block::Figure(f.clone()));
        }
        let n = f4.runs.first().map_or(0, |r| r.rms_error_second_half.len());
        let mut header = vec!["gain".to_string()];
        header.extend((1..=n).map(|i| format!("RMS e{} (t ≥ 10)", sub(i))));
        header.push("J(20)".into());
        header.push("‖L‖ (observer gain)".into());
        b.push(Block::Table(Table {
            caption: Some(
                "Noise-driven estimation error (RMS over t ∈ [10, 20]) and running cost".into(),
            ),
            header,
            rows: f4
                .runs
                .iter()
                .map(|r| {
                    let mut row = vec![r.gain.clone()];
                    row.extend(r.rms_error_second_half.iter().map(|v| sig(*v, 3)));
                    row.push(sig(r.final_cost, 4));
                    row.push(sig(r.observer_gain_norm, 3));
                    row
                })
                .collect(),
            reference_rows: vec![],
        }));
        b.push(findings_block(&f4.findings));
        b.push(p("The initial transient is set by `x(0)` and the observer poles, the same for every gain; the designs act on the noise-driven part: the nearer `(A + BK, C)` is to unobservable, the larger the observer gain `L` that places the same poles, and the more the sensor noise is amplified into the estimate. These RMS values depend on the noise draw and on `x(0)` (see `results.json`), the verdicts above on this draw only."));
    }

    // ---- Problem 1 both ways
    b.push(heading(
        2,
        "Problem 1 both ways: Algorithm 1 (SDP) vs the dual search",
        "problem1",
    ));
    stage_status(&mut b, stage("Problem 1"));
    b.push(p(format!(
        "Problem 1 is convex (Theorem 3), so the SDP of Algorithm 1 and the scalar dual search (an LQR gain with the adversary's outputs penalised, one Riccati solve per step) must give the same optimum. Agreement required: {} relative on tr(WV), {} relative on K (Frobenius).",
        plot::tick_label(AGREEMENT_TRACE),
        plot::tick_label(AGREEMENT_GAIN)
    )));
    b.push(Block::Table(Table {
        caption: Some("Problem 1 optimum by both methods".into()),
        header: vec![
            "example".into(),
            "λ".into(),
            "tr(WV), dual".into(),
            "tr(WV), SDP".into(),
            "rel. diff tr(WV)".into(),
            "rel. diff K".into(),
            "seconds dual / SDP".into(),
            "agree".into(),
        ],
        rows: res
            .problem1_agreement
            .iter()
            .map(|r| {
                vec![
                    r.example.clone(),
                    sig(r.lambda, 2),
                    opt_sig(r.trace_wv_dual, 8),
                    opt_sig(r.trace_wv_sdp, 8),
                    r.trace_wv_relative_difference
                        .map_or("—".into(), |x| format!("{x:.1e}")),
                    r.gain_relative_difference
                        .map_or("—".into(), |x| format!("{x:.1e}")),
                    format!("{:.4} / {:.4}", r.dual_seconds, r.sdp_seconds),
                    if r.agree {
                        "yes".into()
                    } else {
                        "**no**".into()
                    },
                ]
            })
            .collect(),
        reference_rows: vec![],
    }));

    // ---- Files
    b.push(heading(2, "Files", "files"));
    b.push(Block::List(
        res.files.iter().map(|f| format!("`{f}`")).collect(),
    ));
    Document {
        title: "advobs reproduce — Adversarial Observability and Performance Trade-offs in Optimal Control".into(),
        blocks: b,
    }
}

// ---------------------------------------------------------------------------------------------
// Run
// ---------------------------------------------------------------------------------------------

fn prepare_out(out: &Path) -> Result<(), CliError> {
    if out.exists() && !out.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: exists and is not a directory",
            out.display()
        )));
    }
    std::fs::create_dir_all(out.join("figures")).map_err(|e| {
        CliError::Input(format!(
            "--out {}: cannot create the directory: {e}",
            out.display()
        ))
    })?;
    let probe = out.join(".advobs-write-probe");
    std::fs::write(&probe, b"")
        .map_err(|e| CliError::Input(format!("--out {}: not writable: {e}", out.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

fn write_file(out: &Path, rel: &str, data: &[u8], files: &mut Vec<String>) -> Result<(), CliError> {
    let p = out.join(rel);
    std::fs::write(&p, data)
        .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", p.display())))?;
    files.push(rel.to_string());
    Ok(())
}

fn write_figure(
    out: &Path,
    stem: &str,
    fig: &Figure,
    alt: &str,
    caption: String,
    files: &mut Vec<String>,
    notes: &mut Vec<String>,
) -> Option<FigureRef> {
    let rel_svg = format!("figures/{stem}.svg");
    let rel_png = format!("figures/{stem}.png");
    let svg = match plot::to_svg_string(fig) {
        Ok(s) => s,
        Err(e) => {
            notes.push(format!("{stem}: {e}"));
            return None;
        }
    };
    if let Err(e) = std::fs::write(out.join(&rel_svg), &svg) {
        notes.push(format!("{rel_svg}: {e}"));
        return None;
    }
    if let Err(e) = plot::write_png(fig, &out.join(&rel_png)) {
        notes.push(format!("{rel_png}: {e}"));
        return None;
    }
    files.push(rel_svg.clone());
    files.push(rel_png.clone());
    Some(FigureRef {
        id: stem.to_string(),
        alt: alt.to_string(),
        caption,
        svg,
        png_path: rel_png,
        svg_path: rel_svg,
    })
}

/// Run `advobs reproduce`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    prepare_out(&args.out)?;
    let start = Instant::now();
    let progress = Progress { start };
    eprintln!(
        "advobs reproduce: writing to {} ({} threads{})",
        args.out.display(),
        rayon::current_num_threads(),
        if args.quick { ", --quick" } else { "" }
    );
    let (ip, il) = load(INTUITIVE_TOML, "examples/intuitive.toml")?;
    let (ap, al) = load(ADMIRE_TOML, "examples/admire.toml")?;
    let agreement_cases: Vec<(&Problem, &Lqr, f64)> = if args.quick {
        vec![(&ip, &il, 0.01), (&ap, &al, 1.0)]
    } else {
        vec![
            (&ip, &il, 0.01),
            (&ip, &il, 0.1),
            (&ip, &il, 1.0),
            (&ap, &al, 0.1),
            (&ap, &al, 1.0),
            (&ap, &al, 10.0),
        ]
    };
    let ((intuitive, (sweep_out, agreement)), (admire, fig4)) = rayon::join(
        || {
            rayon::join(
                || {
                    let r = intuitive_stage(&ip, &il);
                    progress.stage(&r.1);
                    r
                },
                || {
                    rayon::join(
                        || {
                            let r = sweep_stage(&ip, &il, args.quick);
                            progress.stage(&r.1);
                            r
                        },
                        || {
                            let r = agreement_stage(&agreement_cases);
                            progress.stage(&r.1);
                            r
                        },
                    )
                },
            )
        },
        || {
            let a = admire_stage(&ap, &al);
            progress.stage(&a.1);
            let f = figure4_stage(&ap, &al, a.0.as_ref());
            progress.stage(&f.1);
            (a, f)
        },
    );
    let wall_seconds = start.elapsed().as_secs_f64();

    // Figures and data files.
    let t_fig = Instant::now();
    let mut files = Vec::new();
    let mut fig_notes = Vec::new();
    let out = &args.out;
    let (fig1, fig2) = match &sweep_out.0 {
        Some(s) => (
            write_figure(
                out,
                "fig1_tradeoff",
                &figure1(s),
                "Figure 1: trade-off between observability and performance, with the Section III bounds",
                "**Figure 1.** Minimum values of Problem 1 (left, `J₁ = min tr(WV)`) and Problem 2 (right, `T = max tr(W_ε⁻¹V⁻¹)`) over λ on the intuitive example, with the bounds of Section III: Theorem 2.1's lower bound on J₁, Theorem 2.2's and Proposition 1's upper bounds on T.".into(),
                &mut files,
                &mut fig_notes,
            ),
            write_figure(
                out,
                "fig2_f_lambda",
                &figure2(s),
                "Figure 2: Lemma 1's bound f(lambda)",
                "**Figure 2.** Lemma 1's bound `f(λ)` on `||K − K*||` (with its `O(√λ)` and `O(λ)` regimes) and the measured distances of the designed gains.".into(),
                &mut files,
                &mut fig_notes,
            ),
        ),
        None => (None, None),
    };
    let alg2 = admire.0.as_ref().and_then(|a| a.algorithm2.as_ref());
    let fig3 = alg2.and_then(|r| {
        write_figure(
            out,
            "fig3_iterations",
            &figure3(r),
                "Figure 3: Gramian eigenvalues and tr(W^-1) over Algorithm 2's iterations",
            "**Figure 3.** Eigenvalues `λᵢ(W)` (left, log scale) and `tr(W⁻¹)` (right) of the observability Gramian of `(A + BK_j, C)` over the iterations of Algorithm 2 on ADMIRE (λ = 1, ε = 10⁻⁵, δ = 10).".into(),
            &mut files,
            &mut fig_notes,
        )
    });
    let fig4_ref = fig4.0.as_ref().and_then(|f| {
        write_figure(
            out,
            "fig4_adversary",
            &figure4(f),
                "Figure 4: the adversary's estimation errors and the running cost",
            "**Figure 4.** The adversary's estimation errors `e = x − x̂` per state (left; the transient from `e(0) = x(0)`), the same for t ≥ 5 on a zoomed axis (middle: the noise-driven part, where the designs differ) and the running LQ cost (right), under (a) the nominal gain `K*`, (b) Algorithm 1 and (c) Algorithm 2, all at λ = 1. Axes are shared down each column.".into(),
            &mut files,
            &mut fig_notes,
        )
    });
    if let Some(r) = alg2 {
        write_file(
            out,
            "figures/fig3_iterations.csv",
            fig3_csv(r).as_bytes(),
            &mut files,
        )?;
    }
    if let Some(f) = &fig4.0 {
        write_file(
            out,
            "figures/fig4_trajectories.csv",
            fig4_csv(f).as_bytes(),
            &mut files,
        )?;
    }
    if let Some(s) = &sweep_out.0 {
        write_file(
            out,
            "figures/fig1_sweep.csv",
            sweep::sweep_csv(&s.report.points).as_bytes(),
            &mut files,
        )?;
    }
    if let Some(a) = &admire.0 {
        write_file(out, "table1.md", table1_markdown(a).as_bytes(), &mut files)?;
    }
    let figures_ok = fig_notes.is_empty();
    let mut stages = vec![
        intuitive.1.clone(),
        sweep_out.1.clone(),
        admire.1.clone(),
        fig4.1.clone(),
        agreement.1.clone(),
    ];
    stages.push(StageRecord {
        name: "figures (SVG + PNG)".into(),
        status: if figures_ok {
            Certification::Certified
        } else {
            Certification::Failed
        },
        seconds: t_fig.elapsed().as_secs_f64(),
        notes: fig_notes,
    });
    // expect: a stage was pushed just above, so `stages` is not empty.
    progress.stage(stages.last().expect("just pushed"));
    let all_ok = stages.iter().all(|s| s.status.is_certified());
    files.extend([
        "report.md".to_string(),
        "report.html".into(),
        "results.json".into(),
    ]);
    let (sweep_report, sweep_gradient) = match sweep_out.0 {
        Some(s) => (Some(s.report), s.gradient),
        None => (None, Vec::new()),
    };
    let mut results = Results {
        program: format!("advobs {}", env!("CARGO_PKG_VERSION")),
        status: if all_ok {
            Certification::Certified
        } else {
            Certification::NotCertified
        },
        quick: args.quick,
        threads: rayon::current_num_threads(),
        wall_seconds,
        stages,
        intuitive: intuitive.0,
        admire: admire.0,
        sweep: sweep_report,
        sweep_gradient,
        figure4: fig4.0.map(|f| f.results),
        problem1_agreement: agreement.0,
        files: files.clone(),
        nulls: Vec::new(),
    };
    let value = serde_json::to_value(&results)
        .map_err(|e| CliError::Failed(format!("cannot serialise results: {e}")))?;
    let mut nulls = Vec::new();
    collect_nulls(&value, "", "", &mut nulls);
    results.nulls = nulls;
    let figs = Figures {
        fig1,
        fig2,
        fig3,
        fig4: fig4_ref,
    };
    let doc = document(&results, &figs);
    let mut written = Vec::new();
    write_file(
        out,
        "report.md",
        paper::to_markdown(&doc).as_bytes(),
        &mut written,
    )?;
    write_file(
        out,
        "report.html",
        paper::to_html(&doc).as_bytes(),
        &mut written,
    )?;
    let json = super::common::to_json(&results)?;
    write_file(out, "results.json", json.as_bytes(), &mut written)?;

    eprintln!(
        "[{:>6.2} s] done: {} files in {}",
        start.elapsed().as_secs_f64(),
        files.len(),
        out.display()
    );
    println!("Wrote {}:", out.display());
    for f in &files {
        println!("  {f}");
    }
    for s in &results.stages {
        println!("  {:<58} {:>13} {:>7.2} s", s.name, s.status, s.seconds);
    }
    println!(
        "Status: {}",
        if all_ok {
            "certified (every stage)"
        } else {
            "NOT certified (see the report's stage notes)"
        }
    );
    Ok(if all_ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(13.8234, 4), "13.82");
        assert_eq!(sig(0.0709, 3), "0.0709");
        assert_eq!(sig(31504.2, 4), "31504");
        assert_eq!(sig(0.00003, 1), "3e-5");
        assert_eq!(sig(f64::NAN, 3), "—");
    }

    #[test]
    fn paper_gain_from_closed_loop() {
        let (p, _) = load(INTUITIVE_TOML, "intuitive").unwrap();
        let m = mat2(&PAPER_CLOSED_LOOP_01);
        let k = gain_from_closed_loop(&p, &m).unwrap();
        assert!((k[(0, 0)] + 0.8572).abs() < 1e-12 && (k[(0, 1)] + 1.0018).abs() < 1e-12);
    }

    #[test]
    fn nulls_are_found_with_reasons() {
        let v: Value = serde_json::json!({"a": [1.0, null], "trace_Winv": null});
        let mut out = Vec::new();
        collect_nulls(&v, "", "", &mut out);
        assert_eq!(out.len(), 2);
        assert!(out.iter().any(|n| n.path == "a[1]"));
        assert!(
            out.iter()
                .any(|n| n.path == "trace_Winv" && n.reason.contains("singular"))
        );
    }
}
