//! `advobs compare FILE [--lambda L] --out DIR [--p1-method dual|sdp] [--p2-method ccp|gradient]
//! [observer/noise options]`: the paper's Figure 4 experiment (Section V-B). The nominal `K*`,
//! Problem 1's gain and Problem 2's gain are simulated under the same sensor noise, the same
//! initial state and the same observer poles.
//!
//! Writes `DIR/compare.svg` / `.png` (Figure 4: one row per gain with the estimation errors per
//! state, the zoomed noise-driven part and the running cost), `DIR/compare.csv` (per gain the
//! errors and the cost at each time sample), `DIR/compare.json` (every run's summary and
//! evidence, the gains, the designs' status) and `DIR/compare.md` (RMS estimation error per state
//! per gain and the ratio to `K*`). Exit 1 when a design did not converge or failed (what could
//! be simulated is still written).

use super::common::{self, to_json};
use super::common::{make_out_dir, write_figure, write_out};
use super::design::design_error;
use super::simulate::{self, SimOptions};
use super::{CliError, Outcome};
use crate::adversary::experiment::{self, Failure, RunRecord, SettingsRecord};
use crate::adversary::{AdversaryRun, Summary};
use crate::design::{Method, Objective};
use crate::report::paper::{Block, Document, FigureRef, Table};
use crate::report::trajectories::{self, Run, Window};
use crate::report::{output, plot};
use crate::verdict::Certification;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use serde::Serialize;
use std::path::PathBuf;

fn methods_of(objective: Objective) -> impl TypedValueParser<Value = Method> {
    let names: Vec<&'static str> = Method::ALL
        .iter()
        .filter(|m| m.objective() == objective)
        .map(|m| m.name())
        .collect();
    PossibleValuesParser::new(names).try_map(|s| s.parse::<Method>())
}

/// Arguments of `advobs compare`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_long_help = "\
The three gains share the observer poles, the noise and x(0); defaults as in `advobs simulate \
--help` (observer poles: the file's, else 3 x eig(A + BK*)).

Exit codes:
  0  certified result (both designs converged; every run's checks passed)
  1  a design did not converge or failed, or a check failed (what could be run is still written)
  2  bad input (unreadable/invalid problem file, bad flag value, impossible observer poles)")]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Trade-off lambda of both designs (default: the file's [design] lambda).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Interpret --lambda as a fraction of the optimal cost J*.
    #[arg(long)]
    pub relative: bool,
    /// Problem 1's algorithm.
    #[arg(long, value_parser = methods_of(Objective::Trace), default_value = "dual")]
    pub p1_method: Method,
    /// Problem 2's algorithm.
    #[arg(long, value_parser = methods_of(Objective::TraceInverse), default_value = "ccp")]
    pub p2_method: Method,
    /// Epsilon, delta, iteration and time limits (`--time-limit`: one deadline for both
    /// designs), the size guard.
    #[command(flatten)]
    pub solver: common::SolverArgs,
    /// Observer, noise, horizon and output options.
    #[command(flatten)]
    pub sim: SimOptions,
}

/// One gain's run in `compare.json`.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRun {
    /// Tag used in `compare.csv` (`nominal`, `p1`, `p2`).
    pub tag: &'static str,
    /// The run.
    #[serde(flatten)]
    pub run: RunRecord,
    /// RMS error per state divided by `K*`'s.
    pub rms_ratio_vs_nominal: Vec<f64>,
    /// Second-half RMS error per state divided by `K*`'s.
    pub rms_ratio_second_half_vs_nominal: Vec<f64>,
}

/// `compare.json`.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// The program and version.
    pub program: String,
    /// Problem name.
    pub name: Option<String>,
    /// Problem file.
    pub file: String,
    /// `certified` when both designs converged and every run is certified.
    pub status: Certification,
    /// Trade-off lambda (absolute) of both designs.
    pub lambda: f64,
    /// Optimal cost `J* = tr(P* V)`.
    pub optimal_cost: f64,
    /// Settings shared by the runs.
    pub settings: SettingsRecord,
    /// The runs, nominal first.
    pub runs: Vec<CompareRun>,
    /// Gains that could not be designed or simulated.
    pub failures: Vec<Failure>,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
}

fn ratio(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x / y).collect()
}

/// Run `advobs compare`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let (problem, nominal) = common::load_with_nominal(&args.file)?;
    let spec = simulate::design_spec(
        &problem,
        Objective::Trace,
        None,
        (args.lambda, args.relative),
        &args.solver,
    )?;
    let lambda = spec.absolute_lambda(nominal.cost).map_err(design_error)?;
    let setup = simulate::resolve(&problem, &nominal, &args.sim)?;
    let out = &args.sim.out;
    make_out_dir(out)?;

    let (m1, m2) = (args.p1_method, args.p2_method);
    if m2 == Method::Ccp && problem.n() > 20 {
        // Measured: ~3.4 s per CCP subproblem at n = 20, no run finished at n = 40 (benches/problem2.rs).
        eprintln!(
            "note: Algorithm 2 (CCP) at n = {} can take a very long time; \
             --p2-method gradient scales far better",
            problem.n()
        );
    }
    // The nominal run first inside: an observer that cannot be placed is a bad request (exit 2).
    let comparison = experiment::compare(&problem, &nominal, &setup, &spec, m1, m2)
        .map_err(simulate::experiment_error)?;
    let failures = comparison.failures;
    let records: Vec<(&str, RunRecord, AdversaryRun)> = comparison
        .runs
        .into_iter()
        .map(|r| (r.tag, r.record, r.run))
        .collect();
    let nom_summary = &records[0].2.summary;
    let runs: Vec<CompareRun> = records
        .iter()
        .map(|(tag, rec, run)| CompareRun {
            tag,
            run: rec.clone(),
            rms_ratio_vs_nominal: ratio(
                &run.summary.rms_error_per_state,
                &nom_summary.rms_error_per_state,
            ),
            rms_ratio_second_half_vs_nominal: ratio(
                &run.summary.rms_error_second_half_per_state,
                &nom_summary.rms_error_second_half_per_state,
            ),
        })
        .collect();
    let plot_runs: Vec<Run> = records
        .iter()
        .map(|(tag, rec, run)| Run {
            label: &rec.label,
            tag,
            trajectory: &run.trajectory,
        })
        .collect();
    let mut files = Vec::new();
    write_out(
        out,
        "compare.csv",
        trajectories::runs_csv(&plot_runs).as_bytes(),
        &mut files,
    )?;
    let name = problem.name.as_deref().unwrap_or("problem");
    let title = format!(
        "{name}: the adversary's estimation errors and the running cost (λ = {}, observer poles {})",
        plot::tick_label(lambda),
        trajectories::poles_title(&setup)
    );
    let zoom_from = setup.settings.t_end / 4.0;
    let fig = trajectories::figure4(Some(title), &plot_runs, Some(zoom_from));
    write_figure(out, "compare", &fig, &mut files)?;

    let summaries: Vec<(&str, &Summary)> = records
        .iter()
        .map(|(_, rec, run)| (rec.label.as_str(), &run.summary))
        .collect();
    let t_end = setup.settings.t_end;
    let second = trajectories::rms_table(&summaries, 0, Window::SecondHalf, t_end);
    let whole = trajectories::rms_table(&summaries, 0, Window::Whole, t_end);
    let step = records[0].2.trajectory.step;
    let md = markdown(
        &problem,
        &setup,
        lambda,
        step,
        &records.iter().map(|(_, r, _)| r).collect::<Vec<_>>(),
        &failures,
        &second,
        &whole,
    );
    write_out(out, "compare.md", md.as_bytes(), &mut files)?;
    files.push("compare.json".into());
    let status = comparison.status;
    let report = CompareReport {
        program: simulate::program(),
        name: problem.name.clone(),
        file: args.file.display().to_string(),
        status,
        lambda,
        optimal_cost: nominal.cost,
        settings: SettingsRecord::of(&setup, &records[0].2.trajectory),
        runs,
        failures,
        files,
    };
    let json = to_json(&report)?;
    output::write_atomic(&out.join("compare.json"), json.as_bytes()).map_err(common::out_error)?;
    common::finish_out_dir(out, &report.files)?;
    if args.sim.json {
        println!("{json}");
    } else {
        println!(
            "Comparison on {name} at lambda = {} (J* = {}): K*, Problem 1 and Problem 2 under the same noise and x(0).",
            plot::tick_label(lambda),
            trajectories::sig3(nominal.cost)
        );
        print!("{}", trajectories::setup_text(&problem, &setup, step));
        for r in &report.runs {
            let d = r.run.design.as_ref().map_or(String::new(), |d| {
                format!(
                    ", {} ({} solver iterations, {:.2} s), excess {} <= lambda",
                    if d.certified {
                        "converged".to_string()
                    } else {
                        format!("NOT certified: {:?}", d.status)
                    },
                    d.iterations,
                    d.seconds,
                    trajectories::sig3(d.lq_excess)
                )
            });
            println!(
                "  {}: ||L|| = {}{d}",
                r.run.label,
                trajectories::sig3(r.run.observer.gain_norm)
            );
        }
        println!(
            "RMS estimation error over t in [{}, {}] (noise-driven part; ratio = RMS / K*'s):",
            plot::tick_label(t_end / 2.0),
            plot::tick_label(t_end)
        );
        print!("{}", trajectories::table_text(&second));
        println!(
            "RMS estimation error over the whole run [0, {}]:",
            plot::tick_label(t_end)
        );
        print!("{}", trajectories::table_text(&whole));
        for f in &report.failures {
            println!("FAILED: {}: {}", f.label, f.error);
        }
        for r in &report.runs {
            for n in &r.run.notes {
                println!("note: {}: {n}", r.run.label);
            }
        }
        println!("Wrote {} in {}.", report.files.join(", "), out.display());
        common::print_status(status.is_certified(), "", "see above");
    }
    Ok(if status.is_certified() {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}

#[allow(clippy::too_many_arguments)]
fn markdown(
    problem: &crate::model::Problem,
    setup: &experiment::Setup,
    lambda: f64,
    step: f64,
    runs: &[&RunRecord],
    failures: &[Failure],
    second: &Table,
    whole: &Table,
) -> String {
    let name = problem.name.as_deref().unwrap_or("problem");
    let t_end = setup.settings.t_end;
    let mut blocks = vec![Block::Paragraph(format!(
        "The adversary knows `A + BK` and runs a Luenberger observer (poles {}, {}) on \
         `y = Cx + n(t)` from `x̂(0) = 0`. {}",
        trajectories::pole_list(&setup.poles),
        setup.poles_source,
        trajectories::setup_text(problem, setup, step)
            .lines()
            .skip(1)
            .collect::<Vec<_>>()
            .join(" ")
    ))];
    let mut gains = Vec::new();
    for r in runs {
        let d = r.design.as_ref().map_or(String::new(), |d| {
            format!(
                ": status `{:?}`, {} solver iterations, excess `tr((P − P*)V)` = {}",
                d.status,
                d.iterations,
                trajectories::sig3(d.lq_excess)
            )
        });
        gains.push(format!(
            "**{}** (`‖L‖` = {}){d}",
            r.label,
            trajectories::sig3(r.observer.gain_norm)
        ));
    }
    for f in failures {
        gains.push(format!("**{}**: FAILED: {}", f.label, f.error));
    }
    blocks.push(Block::List(gains));
    blocks.push(Block::Table(Table {
        caption: Some(format!(
            "RMS estimation error per state over t ∈ [{}, {}] (the noise-driven part); ratio = RMS / K*'s RMS:",
            plot::tick_label(t_end / 2.0),
            plot::tick_label(t_end)
        )),
        ..second.clone()
    }));
    blocks.push(Block::Table(Table {
        caption: Some(format!(
            "RMS estimation error per state over the whole run [0, {}] (includes the transient from `e(0) = x(0)`):",
            plot::tick_label(t_end)
        )),
        ..whole.clone()
    }));
    blocks.push(Block::Figure(FigureRef {
        id: "compare".into(),
        alt: "Figure 4: estimation errors and running cost per gain".into(),
        caption: "**Figure 4.** Estimation errors `e = x − x̂` per state (left), the same after \
                  the observer's transient on a zoomed axis (middle) and the running LQ cost \
                  (right), one row per gain. Data: `compare.csv`."
            .into(),
        svg: String::new(),
        png_path: "compare.png".into(),
        svg_path: "compare.svg".into(),
    }));
    let doc = Document {
        title: format!("advobs compare: {name} at λ = {}", plot::tick_label(lambda)),
        blocks,
    };
    crate::report::paper::to_markdown(&doc)
}
