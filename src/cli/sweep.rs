//! `advobs sweep FILE [--objective trace|trace-inverse|both] [--method ...] [--lambda-min 1e-3
//! --lambda-max 1 --points 20] [--log] [--epsilon E] [--delta D] --out DIR`: Problems 1 and 2
//! over a range of `lambda` against the limits of Section III (the paper's Figures 1 and 2).
//!
//! The engine is [`crate::sweep`]; this command parses, runs it with a progress bar, writes
//! `DIR/sweep.json`, `DIR/sweep.csv`, `DIR/tradeoff.{svg,png}` (Figure 1) and
//! `DIR/f_lambda.{svg,png}` (Figure 2) and prints the table. Exit 0 when every point is certified
//! (converged design, checked evidence, and the bounds verified on the designed gain), 1
//! otherwise (the files are still written).

use super::common::{self, load_problem, to_json};
use super::design::design_error;
use super::{CliError, Outcome};
use crate::design::{DesignSpec, Method};
use crate::report::{figures, format, output, table};
use crate::sweep::{self, SweepError, SweepObjective, SweepReport, SweepSpec, sweep_csv};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

fn sweep_objective_parser() -> impl TypedValueParser<Value = SweepObjective> {
    PossibleValuesParser::new(SweepObjective::ALL.map(SweepObjective::name)).try_map(|s| s.parse())
}

/// Arguments of `advobs sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Which problems to solve at every lambda.
    #[arg(long, value_parser = sweep_objective_parser(), default_value = "both")]
    pub objective: SweepObjective,
    /// Algorithms, repeatable: `dual` (default) or `sdp` (Algorithm 1) for Problem 1, `ccp`
    /// (Algorithm 2, default) or `gradient` for Problem 2; e.g. `--method sdp --method gradient`.
    #[arg(long, value_parser = common::method_parser())]
    pub method: Vec<Method>,
    /// Smallest lambda.
    #[arg(long, default_value_t = 1e-3)]
    pub lambda_min: f64,
    /// Largest lambda.
    #[arg(long, default_value_t = 1.0)]
    pub lambda_max: f64,
    /// Number of lambda values.
    #[arg(long, default_value_t = 20)]
    pub points: usize,
    /// Space the lambda values logarithmically (default: linearly).
    #[arg(long)]
    pub log: bool,
    /// Epsilon, delta, iteration and time limits (`--time-limit`: one deadline for the whole
    /// sweep; the points not reached return K* with status `time_limit`), the size guard.
    #[command(flatten)]
    pub solver: common::SolverArgs,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the sweep's JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Write `sweep.json`, `sweep.csv` and the figures into `dir`.
pub fn write_outputs(report: &SweepReport, dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    output::prepare_dir(dir, &[]).map_err(common::out_error)?;
    let mut names = Vec::new();
    common::write_out(dir, "sweep.json", to_json(report)?.as_bytes(), &mut names)?;
    common::write_out(
        dir,
        "sweep.csv",
        sweep_csv(&report.points).as_bytes(),
        &mut names,
    )?;
    for (stem, fig) in [
        ("tradeoff", figures::tradeoff_figure(report)),
        ("f_lambda", figures::f_figure(report)),
    ] {
        common::write_figure(dir, stem, &fig, &mut names)?;
    }
    common::finish_out_dir(dir, &names)?;
    let files = names.iter().map(|n| dir.join(n)).collect();
    Ok(files)
}

fn opt_num(v: Option<f64>) -> String {
    v.map_or("-".to_string(), table::num)
}

/// The sweep's table.
pub fn report_text(r: &SweepReport) -> String {
    let header = [
        "lambda",
        "J_1",
        "bound 1",
        "T",
        "bound 2 (Thm 2)",
        "Prop 1",
        "f",
        "status",
    ];
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .map(|p| {
            vec![
                table::num(p.lambda),
                if p.trace.is_some() {
                    opt_num(p.j1)
                } else {
                    "".into()
                },
                table::num(p.trace_lower_bound),
                if p.trace_inverse.is_some() {
                    opt_num(p.t)
                } else {
                    "".into()
                },
                p.trace_inverse_upper_bound
                    .map_or("inf".to_string(), table::num),
                table::num(p.proposition1_bound),
                table::num(p.f),
                p.status.to_string(),
            ]
        })
        .collect();
    let mut out = format!(
        "Sweep of {} lambda values ({} threads), epsilon = {}; lambda* (Theorem 2.2) = {}\n",
        r.points.len(),
        r.threads,
        table::num(r.epsilon),
        table::num(r.lambda_star)
    );
    out.push_str(&table::grid(&header, &rows));
    for p in &r.points {
        for o in [&p.trace, &p.trace_inverse].into_iter().flatten() {
            if let Some(m) = &o.message {
                out.push_str(&format!("lambda = {}: {m}\n", table::num(p.lambda)));
            } else if !o.status.is_certified() {
                out.push_str(&format!(
                    "lambda = {}: {} not certified: {}\n",
                    table::num(p.lambda),
                    format::method_label(o.method),
                    o.notes.join("; ")
                ));
            }
        }
    }
    out.push_str(&format!(
        "{} of {} points certified, {} failed; wall time {:.2} s\n",
        r.certified_points,
        r.points.len(),
        r.failed_points,
        r.wall_seconds
    ));
    out
}

/// A sweep error as the CLI reports it: bad parameters are exit 2, a failed bounds computation
/// exit 1.
fn sweep_error(e: SweepError) -> CliError {
    match e {
        SweepError::Parameter(m) => CliError::Input(m),
        SweepError::Design(e) => design_error(e),
        e => CliError::Failed(e.to_string()),
    }
}

/// Run `advobs sweep`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    sweep::check_grid(args.lambda_min, args.lambda_max, args.points).map_err(sweep_error)?;
    if args.threads == Some(0) {
        return Err(CliError::Input("--threads must be at least 1".into()));
    }
    let design = args.solver.apply(DesignSpec::for_problem(&problem))?;
    let lambdas = sweep::lambda_grid(args.lambda_min, args.lambda_max, args.points, args.log);
    let spec = SweepSpec {
        objective: args.objective,
        ..SweepSpec::new(lambdas, design)
    }
    .with_methods(&args.method)
    .map_err(sweep_error)?;
    let ntasks = (spec.lambdas.len() * spec.objective.objectives().len()) as u64;
    let progress = if std::io::stderr().is_terminal() {
        let pb = ProgressBar::new(ntasks);
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} sweep [{bar:30}] {pos}/{len} designs, {elapsed} elapsed, ETA {eta}",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb
    } else {
        ProgressBar::hidden()
    };
    let go = || sweep::sweep(&problem, &spec, &|| progress.inc(1));
    let report = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| CliError::Failed(format!("cannot start {n} threads: {e}")))?
            .install(go),
        None => go(),
    }
    .map_err(|e| match e {
        SweepError::Nominal(e) => CliError::Input(format!("{}: {e}", args.file.display())),
        e => sweep_error(e),
    })?;
    progress.finish_and_clear();
    let all_ok = report.status.is_certified();
    let files = write_outputs(&report, &args.out)?;
    if args.json {
        println!("{}", to_json(&report)?);
    } else {
        print!("{}", report_text(&report));
        for f in &files {
            println!("wrote {}", f.display());
        }
        common::print_status(
            all_ok,
            " (every point)",
            "see the failed / not certified points",
        );
    }
    Ok(if all_ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
