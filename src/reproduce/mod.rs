//! The reproduction engine: every numerical result of the paper's Section V on the bundled
//! examples, as [`Results`] (the `results.json` of `advobs reproduce`), with the paper's
//! qualitative findings checked on the numbers ([`findings`]) and the report document built from
//! them ([`document`]).
//!
//! Stages (independent ones run in parallel with rayon, on the caller's thread pool):
//! 1. [`intuitive`]: the intuitive example (Section V-A): `A + BK*` and Algorithm 2's
//!    `A + B K_hat` at `lambda = 0.01, 0.1` next to the paper's printed matrices, and the
//!    objective `T` of the paper's gain, ours and the gradient method's;
//! 2. [`admire`]: ADMIRE, Table I: nominal `K*`, Algorithm 1, Algorithm 2 and the gradient method
//!    next to the paper's row values (Figure 3 is Algorithm 2's history there);
//! 3. [`sweep`]: Figures 1 and 2 (the trade-off with the bounds of Section III, Lemma 1's `f`),
//!    through the library sweep engine ([`crate::sweep::run_points`]);
//! 4. [`figure4`]: Figure 4 (the adversary's observer under the three gains);
//! 5. [`agreement`]: Problem 1 by both methods (SDP and dual search) on both examples;
//! 6. [`discrete`]: the discrete-time appendix (issue 16): both examples sampled at
//!    `dt = 0.05`, Problems 1 and 2 by two methods each, the discrete bounds, the `dt -> 0`
//!    comparison and the sampled Figure 4.
//!
//! Every design goes through [`crate::design::solve_with`] with a [`crate::design::DesignSpec`],
//! except where a stage needs a setting the spec does not have (noted where it happens). A stage
//! is `certified` when every design it counts is certified ([`crate::design::DesignResult::verdict`]).
//!
//! Writing the files is the caller's part: [`Results::figure_files`] and [`Results::data_files`]
//! say what to write, [`Results::finish`] records it, [`document::document`] builds the report.

pub mod admire;
pub mod agreement;
pub mod discrete;
pub mod document;
pub mod figure4;
pub mod findings;
pub mod intuitive;
pub mod sweep;

pub use admire::{AdmireResults, TableRow};
pub use agreement::AgreementRow;
pub use figure4::{Figure4Results, SimulationRecord};
pub use findings::Finding;
pub use intuitive::{IntuitiveResults, LabelledDesign, MatrixComparison, TComparison};

use crate::design::gradient::GradientSettings;
use crate::design::{DesignResult, DesignSpec, Hooks};
use crate::lqr::{self, Lqr};
use crate::model::Problem;
use crate::report::plot::Figure;
use crate::verdict::Certification;
use serde::Serialize;
use serde_json::Value;
use std::time::Instant;

/// The bundled intuitive example (Section V-A).
pub const INTUITIVE_TOML: &str = include_str!("../../examples/intuitive.toml");
/// The bundled ADMIRE example (Section V-B).
pub const ADMIRE_TOML: &str = include_str!("../../examples/admire.toml");

/// Errors of the reproduction as a whole (a failing design is recorded in its stage, not an
/// error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReproduceError {
    /// A bundled example does not load (a build defect: the files are compiled in).
    #[error("bundled example {origin}: {source}")]
    Example {
        /// Which example.
        origin: &'static str,
        /// The model layer's error.
        source: Box<crate::model::ModelError>,
    },
    /// The nominal LQR design of a bundled example failed.
    #[error("{origin}: LQR: {source}")]
    Nominal {
        /// Which example.
        origin: &'static str,
        /// The Riccati solver's error.
        source: crate::linalg::LinalgError,
    },
    /// The results could not be serialised (to find their `null`s).
    #[error("cannot serialise the results: {0}")]
    Serialize(String),
}

/// What to reproduce.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReproduceSpec {
    /// Fewer sweep points and Problem 1 comparisons (for tests); the paper's designs are the
    /// same.
    pub quick: bool,
    /// One wall-clock limit for every design of the run, from the start of [`run`]
    /// ([`crate::design::Hooks::deadline`]): a design running at the deadline returns its best
    /// feasible result and the ones not started by then return `K*`, all with status
    /// `time_limit` (so their stages are not certified). Default: none.
    pub time_limit: Option<std::time::Duration>,
}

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

impl StageRecord {
    /// The record of a stage named `name` that started at `start`: failed when a counted design
    /// failed without a result, else certified when `ok`, else not certified.
    pub fn new(name: &str, start: Instant, ok: bool, failed: bool, notes: Vec<String>) -> Self {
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
    /// Figures 1 and 2, the gradient method's extra markers and the findings about Figure 1
    /// (the keys `sweep`, `sweep_gradient`, `sweep_findings`).
    #[serde(flatten)]
    pub sweep: sweep::SweepOut,
    /// Figure 4.
    pub figure4: Option<Figure4Results>,
    /// Problem 1 by both methods.
    pub problem1_agreement: Vec<AgreementRow>,
    /// The discrete-time appendix (the sampled examples at `dt = 0.05`).
    pub discrete: Option<discrete::DiscreteResults>,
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

/// A figure of the report, to be rendered and written by the caller.
#[derive(Debug, Clone)]
pub struct FigureFile {
    /// File stem under `figures/` (also the figure's anchor id), e.g. `fig1_tradeoff`.
    pub stem: &'static str,
    /// The figure.
    pub figure: Figure,
    /// Short alternative text (plain).
    pub alt: &'static str,
    /// Caption (inline markup).
    pub caption: &'static str,
}

fn load(text: &str, origin: &'static str) -> Result<(Problem, Lqr), ReproduceError> {
    let p = Problem::from_toml_str(text, origin).map_err(|e| ReproduceError::Example {
        origin,
        source: Box::new(e),
    })?;
    let l = lqr::lqr_for(&p).map_err(|source| ReproduceError::Nominal { origin, source })?;
    Ok((p, l))
}

/// Algorithm 2's iteration count: the history holds the starting point and one record per
/// subproblem (its `solver.iterations` counts interior-point iterations).
pub fn ccp_iterations(r: &DesignResult) -> usize {
    r.history.as_ref().map_or(0, |h| h.len().saturating_sub(1))
}

/// The gradient method's settings under `spec`, without the iteration history: [`DesignSpec`]
/// has no switch for it, so the stages call the method with these settings instead of
/// [`crate::design::solve_with`] (each history record costs a Lyapunov solve and two
/// eigendecompositions; the iterates are the same either way, and `results.json` stays small).
///
/// `deadline` is the run's ([`ReproduceSpec::time_limit`]), handed over as the time left.
fn gradient_settings(spec: &DesignSpec, deadline: Option<Instant>) -> GradientSettings {
    GradientSettings {
        record_history: false,
        time_limit: deadline.map(|d| {
            d.saturating_duration_since(Instant::now())
                .max(std::time::Duration::from_nanos(1))
        }),
        ..spec.gradient_settings()
    }
}

/// The hooks of a design of this run: its `deadline`.
fn hooks(deadline: Option<Instant>) -> Hooks<'static> {
    Hooks {
        deadline,
        ..Hooks::default()
    }
}

/// Why a design is not certified, for a stage's notes (`None` when it is certified).
fn design_note(label: &str, r: &DesignResult) -> Option<String> {
    (!r.verdict().is_certified()).then(|| {
        format!(
            "{label}: status {}{}",
            r.status.name(),
            if r.notes.is_empty() {
                String::new()
            } else {
                format!(" ({})", r.notes.join("; "))
            }
        )
    })
}

/// Run every stage on the bundled examples; `on_stage` is called as each stage ends (from the
/// worker thread that ran it).
pub fn run(
    spec: &ReproduceSpec,
    on_stage: &(dyn Fn(&StageRecord) + Sync),
) -> Result<Results, ReproduceError> {
    let start = Instant::now();
    let deadline = spec.time_limit.and_then(|d| start.checked_add(d));
    let (ip, il) = load(INTUITIVE_TOML, "examples/intuitive.toml")?;
    let (ap, al) = load(ADMIRE_TOML, "examples/admire.toml")?;
    let agreement_cases: Vec<(&Problem, &Lqr, f64)> = if spec.quick {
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
    fn reported<T>(on_stage: &dyn Fn(&StageRecord), r: (T, StageRecord)) -> (T, StageRecord) {
        on_stage(&r.1);
        r
    }
    let (((intuitive, (sweep_out, agreement)), discrete), (admire, fig4)) = rayon::join(
        || {
            rayon::join(
                || {
                    rayon::join(
                        || reported(on_stage, intuitive::stage(&ip, &il, deadline)),
                        || {
                            rayon::join(
                                || reported(on_stage, sweep::stage(&ip, &il, spec.quick, deadline)),
                                || reported(on_stage, agreement::stage(&agreement_cases, deadline)),
                            )
                        },
                    )
                },
                || reported(on_stage, discrete::stage((&ip, &il), (&ap, &al), deadline)),
            )
        },
        || {
            let a = reported(on_stage, admire::stage(&ap, &al, deadline));
            let f = reported(on_stage, figure4::stage(&ap, &al, a.0.as_ref()));
            (a, f)
        },
    );
    let wall_seconds = start.elapsed().as_secs_f64();
    let stages = vec![
        intuitive.1,
        sweep_out.1,
        admire.1,
        fig4.1,
        agreement.1,
        discrete.1,
    ];
    Ok(Results {
        program: format!("advobs {}", env!("CARGO_PKG_VERSION")),
        status: overall(&stages),
        quick: spec.quick,
        threads: rayon::current_num_threads(),
        wall_seconds,
        stages,
        intuitive: intuitive.0,
        admire: admire.0,
        sweep: sweep_out.0,
        figure4: fig4.0,
        problem1_agreement: agreement.0,
        discrete: discrete.0,
        files: Vec::new(),
        nulls: Vec::new(),
    })
}

impl Results {
    /// The stage whose name starts with `prefix`.
    pub fn stage(&self, prefix: &str) -> Option<&StageRecord> {
        self.stages.iter().find(|s| s.name.starts_with(prefix))
    }

    /// The report's figures that can be drawn from these results (Figures 1 and 2 need the
    /// sweep, Figure 3 Algorithm 2's history on ADMIRE, Figure 4 the simulations).
    pub fn figure_files(&self) -> Vec<FigureFile> {
        document::figure_files(self)
    }

    /// The data files of the report, `(path relative to the output directory, contents)`:
    /// Figure 3's and Figure 4's data, the sweep's CSV and `table1.md`.
    pub fn data_files(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if let Some(r) = self.admire.as_ref().and_then(|a| a.algorithm2.as_ref()) {
            out.push((
                "figures/fig3_iterations.csv".to_string(),
                crate::report::figures::figure3_csv(r.history.as_deref().unwrap_or(&[])),
            ));
        }
        if let Some(f) = &self.figure4 {
            out.push(("figures/fig4_trajectories.csv".into(), f.csv()));
        }
        if let Some(d) = &self.discrete {
            out.push(("figures/figd_trajectories.csv".into(), d.csv()));
        }
        if let Some(s) = &self.sweep.report {
            out.push((
                "figures/fig1_sweep.csv".into(),
                crate::sweep::sweep_csv(&s.points),
            ));
        }
        if let Some(a) = &self.admire {
            out.push(("table1.md".into(), document::table1_markdown(a)));
        }
        out
    }

    /// Record the caller's last stage (writing the figures), the files written, the overall
    /// status (certified when every stage is) and the reason of every `null` of the JSON.
    pub fn finish(
        &mut self,
        figures: StageRecord,
        files: Vec<String>,
    ) -> Result<(), ReproduceError> {
        self.stages.push(figures);
        self.status = overall(&self.stages);
        self.files = files;
        let value =
            serde_json::to_value(&*self).map_err(|e| ReproduceError::Serialize(e.to_string()))?;
        let mut nulls = Vec::new();
        collect_nulls(&value, "", "", &mut nulls);
        self.nulls = nulls;
        Ok(())
    }
}

/// The status of a run: certified when every stage is, else not certified (a failed stage
/// included: the report is still written).
fn overall(stages: &[StageRecord]) -> Certification {
    if stages.iter().all(|s| s.status.is_certified()) {
        Certification::Certified
    } else {
        Certification::NotCertified
    }
}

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
        "algorithm1" | "algorithm2" | "intuitive" | "admire" | "sweep" | "figure4" | "discrete" => {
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

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_bundled_examples_load() {
        let (p, l) = load(INTUITIVE_TOML, "intuitive").unwrap();
        assert_eq!(p.n(), 2);
        assert!(l.cost > 0.0);
        let (p, _) = load(ADMIRE_TOML, "admire").unwrap();
        assert_eq!(p.n(), 5);
    }
}
