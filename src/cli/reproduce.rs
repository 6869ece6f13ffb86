//! `advobs reproduce [--out DIR] [--quick]`: every numerical result of the paper (Section V) on
//! the bundled examples, into `DIR/report.md`, a self-contained `DIR/report.html`,
//! `DIR/results.json` (every number; `null` only for undefined quantities, each listed with the
//! reason under `nulls`), `DIR/table1.md` and `DIR/figures/fig{1,2,3,4}_*.{svg,png}` (+ CSV data).
//!
//! The computation, the checked findings and the report document are the library's
//! ([`crate::reproduce`]); this command writes the files and prints the progress and summary.
//!
//! Exit 0 when every stage is certified (designs converged, evidence checked), 1 when a stage did
//! not converge or failed (the report is still written, with the failure shown), 2 for a bad
//! `--out`.

use super::common::write_out;
use super::{CliError, Outcome};
use crate::report::paper::{self, FigureRef};
use crate::report::{output, plot};
use crate::reproduce::{self, FigureFile, ReproduceSpec, StageRecord};
use crate::verdict::Certification;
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
    /// Wall-clock limit in seconds for all the designs of the run (one deadline): designs cut
    /// short return their best feasible gain (at least K*) with status `time_limit`, their
    /// stages are not certified and the command exits with 1 (the report is still written).
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
}

/// The progress line of a stage on stderr, with the elapsed time since `start`.
fn progress(start: Instant, rec: &StageRecord) {
    eprintln!(
        "[{:>6.2} s] {:<58} {} ({:.2} s)",
        start.elapsed().as_secs_f64(),
        rec.name,
        rec.status,
        rec.seconds
    );
}

fn prepare_out(out: &Path) -> Result<(), CliError> {
    output::prepare_dir(out, &["figures"]).map_err(super::common::out_error)
}

/// Render `f` to `figures/<stem>.svg` and `.png`; a failure is a note (the figures stage fails),
/// not an error.
fn write_figure(
    out: &Path,
    f: &FigureFile,
    files: &mut Vec<String>,
    notes: &mut Vec<String>,
) -> Option<FigureRef> {
    let rel_svg = format!("figures/{}.svg", f.stem);
    let rel_png = format!("figures/{}.png", f.stem);
    let svg = match plot::to_svg_string(&f.figure) {
        Ok(s) => s,
        Err(e) => {
            notes.push(format!("{}: {e}", f.stem));
            return None;
        }
    };
    if let Err(e) = output::write_atomic(&out.join(&rel_svg), svg.as_bytes()) {
        notes.push(e.to_string());
        return None;
    }
    let png = output::write_atomic_with(&out.join(&rel_png), |tmp| {
        plot::write_png(&f.figure, tmp).map_err(|e| e.to_string())
    });
    if let Err(e) = png {
        notes.push(e.to_string());
        return None;
    }
    files.push(rel_svg.clone());
    files.push(rel_png.clone());
    Some(FigureRef {
        id: f.stem.to_string(),
        alt: f.alt.to_string(),
        caption: f.caption.to_string(),
        svg,
        png_path: rel_png,
        svg_path: rel_svg,
    })
}

/// Run `advobs reproduce`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let spec = ReproduceSpec {
        quick: args.quick,
        time_limit: super::common::time_limit(args.time_limit)?,
    };
    prepare_out(&args.out)?;
    let start = Instant::now();
    eprintln!(
        "advobs reproduce: writing to {} ({} threads{})",
        args.out.display(),
        rayon::current_num_threads(),
        if args.quick { ", --quick" } else { "" }
    );
    let mut results = reproduce::run(&spec, &|rec| progress(start, rec))
        .map_err(|e| CliError::Failed(e.to_string()))?;

    // Figures and data files.
    let t_fig = Instant::now();
    let out = &args.out;
    let mut files = Vec::new();
    let mut fig_notes = Vec::new();
    let figs: Vec<FigureRef> = results
        .figure_files()
        .iter()
        .filter_map(|f| write_figure(out, f, &mut files, &mut fig_notes))
        .collect();
    for (rel, data) in results.data_files() {
        write_out(out, &rel, data.as_bytes(), &mut files)?;
    }
    let figures = StageRecord {
        name: "figures (SVG + PNG)".into(),
        status: if fig_notes.is_empty() {
            Certification::Certified
        } else {
            Certification::Failed
        },
        seconds: t_fig.elapsed().as_secs_f64(),
        notes: fig_notes,
    };
    progress(start, &figures);
    files.extend(["report.md", "report.html", "results.json"].map(String::from));
    results
        .finish(figures, files)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let doc = reproduce::document::document(&results, &figs);
    let mut written = Vec::new();
    for (rel, text) in [
        ("report.md", paper::to_markdown(&doc)),
        ("report.html", paper::to_html(&doc)),
    ] {
        write_out(out, rel, text.as_bytes(), &mut written)?;
    }
    let json = super::common::to_json(&results)?;
    write_out(out, "results.json", json.as_bytes(), &mut written)?;
    // Last: the manifest says the directory is complete.
    super::common::finish_out_dir(out, &results.files)?;

    eprintln!(
        "[{:>6.2} s] done: {} files in {}",
        start.elapsed().as_secs_f64(),
        results.files.len(),
        out.display()
    );
    println!("Wrote {}:", out.display());
    for f in &results.files {
        println!("  {f}");
    }
    for s in &results.stages {
        println!("  {:<58} {:>13} {:>7.2} s", s.name, s.status, s.seconds);
    }
    let all_ok = results.status.is_certified();
    super::common::print_status(all_ok, " (every stage)", "see the report's stage notes");
    Ok(if all_ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
