//! `advobs simulate FILE (--gain K.json | --objective trace|trace-inverse [--lambda L] | --nominal)
//! --out DIR [--observer-poles ..] [--t-end T] [--dt H] [--seed S] [--x0 ..] [--json]`: the
//! closed loop under one gain, watched by the adversary's Luenberger observer on noisy sensors
//! (Section V-B, Figure 4).
//!
//! Writes `DIR/simulation.csv` (one row per time sample: `t, x_i, xhat_i, e_i, cost`),
//! `DIR/simulation.json` (RMS and peak estimation error per state, the RMS over the second half,
//! the final cost, the gain, the observer poles requested and achieved, the seed and the
//! evidence) and `DIR/trajectories.svg` / `.png` (Figure 4 for this gain).
//!
//! The experiment itself is [`crate::adversary::experiment`]; the option set shared with
//! `advobs compare` ([`SimOptions`]), its parsing and the file writing live here.

use super::common::{
    self, make_out_dir, parse_poles, parse_vector, positive_param, to_json, write_figure, write_out,
};
use super::design::design_error;
use super::{CliError, Outcome};
use crate::adversary::NoiseSettings;
use crate::adversary::experiment::{
    ExperimentError, ExperimentSpec, GainChoice, RunRecord, SettingsRecord, Setup, design_label,
    simulate_gain,
};
use crate::design::{DesignSpec, Hooks, Method, Objective};
use crate::lqr::Lqr;
use crate::model::Problem;
use crate::report::trajectories::{self, Run};
use crate::report::{output, plot};
use crate::verdict::Certification;
use serde::Serialize;
use std::path::PathBuf;

const DEFAULTS_HELP: &str = "\
Defaults:
  observer poles  the problem file's [simulation] observer_poles (examples/admire.toml has the
                  paper's -15,-5,-2,-2,-1), else 3 x the eigenvalues of the nominal closed loop
                  A + BK* (the same poles for every gain, so runs are comparable)
  x(0)            the file's [simulation] x0, else a seeded draw x0 ~ N(0, V) (same seed as the
                  noise); the observer starts at x_hat(0) = 0
  t_end, seed     the file's [simulation] t_end / seed, else 20 and 0
  noise           on every sensor, 5 sinusoids of amplitude 0.01 with frequencies uniform in
                  (0, 1/(2 pi)] cycles per unit time and uniform phases, drawn from the seed
  integrator      exact first-order-hold discretisation (matrix exponential), step
                  t_end / ceil(t_end / dt)
  discrete time   a plant with [plant] dt runs by its exact recursion at its own sample time
                  (--dt does not apply), the noise sampled at t = k dt; observer poles lie
                  inside the unit disc (default: the cubes of the eigenvalues of A + BK*, the
                  map z = exp(s dt) of 3 x the continuous poles)

Exit codes:
  0  certified result (converged; residuals, constraint slack and stability checked)
  1  a solver did not converge or a check failed (best feasible result printed, with the reason)
  2  bad input (unreadable/invalid problem file, bad flag value)";

/// Options shared by `advobs simulate` and `advobs compare`: the adversary's observer, the noise,
/// the horizon and the output.
#[derive(Debug, Clone, clap::Args)]
pub struct SimOptions {
    /// Poles of the adversary's observer, comma separated; complex pairs as `-1+2i,-1-2i`
    /// (default: the file's, else 3 x eig(A + BK*); see below).
    #[arg(long, allow_hyphen_values = true, value_name = "P1,P2,..")]
    pub observer_poles: Option<String>,
    /// Final time (default: the file's [simulation] t_end, else 20).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Largest time step of the exact discretisation (continuous time; a discrete plant runs
    /// at its sample time).
    #[arg(long, default_value_t = 0.01)]
    pub dt: f64,
    /// Seed of the sensor noise and of the x(0) draw (default: the file's, else 0).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Initial state, comma separated (default: the file's x0, else a seeded draw from N(0, V)).
    #[arg(long, allow_hyphen_values = true, value_name = "X1,X2,..")]
    pub x0: Option<String>,
    /// Sinusoids per sensor in the noise.
    #[arg(long, default_value_t = 5)]
    pub noise_sinusoids: usize,
    /// Amplitude of each sinusoid.
    #[arg(long, default_value_t = 0.01)]
    pub noise_magnitude: f64,
    /// Largest noise frequency in cycles per unit time (default 1/(2 pi), the paper's).
    #[arg(long)]
    pub noise_max_freq: Option<f64>,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the JSON summary instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `advobs simulate`.
#[derive(Debug, Clone, clap::Args)]
#[command(after_long_help = DEFAULTS_HELP)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// The gain K (u = Kx): the JSON of `advobs lqr --json` or `advobs design --json` (its "K"
    /// key), a plain {"K": [[..], ..]}, or a bare list of rows [[..], ..].
    #[arg(long, conflicts_with_all = ["objective", "nominal"], value_name = "K.json")]
    pub gain: Option<PathBuf>,
    /// Design the gain first: Problem 1 (`trace`) or Problem 2 (`trace-inverse`), as `advobs
    /// design` does.
    #[arg(long, value_parser = common::objective_parser(), conflicts_with = "nominal")]
    pub objective: Option<Objective>,
    /// Use the nominal LQR gain K*.
    #[arg(long)]
    pub nominal: bool,
    /// Design algorithm (see `advobs design --help`; default dual / ccp).
    #[arg(long, value_parser = common::method_parser(), requires = "objective")]
    pub method: Option<Method>,
    /// Trade-off lambda of the design (default: the file's [design] lambda).
    #[arg(long, requires = "objective")]
    pub lambda: Option<f64>,
    /// The design's epsilon, delta, iteration and time limits, size guard (with --objective).
    #[command(flatten)]
    pub solver: common::SolverArgs,
    /// Observer, noise, horizon and output options.
    #[command(flatten)]
    pub sim: SimOptions,
}

/// `simulation.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SimulationReport {
    /// The program and version.
    pub program: String,
    /// Problem name.
    pub name: Option<String>,
    /// Problem file.
    pub file: String,
    /// `certified` or `not_certified`.
    pub status: Certification,
    /// Settings.
    pub settings: SettingsRecord,
    /// The run.
    #[serde(flatten)]
    pub run: RunRecord,
    /// Files written (relative to the output directory).
    pub files: Vec<String>,
}

/// `advobs <version>`.
pub fn program() -> String {
    format!("advobs {}", env!("CARGO_PKG_VERSION"))
}

/// Resolve the observer poles, `x0`, the horizon and the noise (see the `--help` defaults):
/// the flags are checked here (their messages name them), the defaults are the library's
/// ([`Setup::resolve`]).
pub fn resolve(problem: &Problem, nominal: &Lqr, opts: &SimOptions) -> Result<Setup, CliError> {
    let n = problem.n();
    let observer_poles = opts
        .observer_poles
        .as_deref()
        .map(|t| parse_poles(t, problem.is_discrete()))
        .transpose()?;
    if let Some(p) = &observer_poles
        && p.len() != n
    {
        return Err(CliError::Input(format!(
            "--observer-poles: expected {n} poles (one per state), got {}",
            p.len()
        )));
    }
    let t_end = opts
        .t_end
        .map(|t| positive_param("t-end", Some(t), None, None))
        .transpose()?;
    let dt = positive_param("dt", Some(opts.dt), None, None)?;
    if opts.noise_sinusoids == 0 {
        return Err(CliError::Input(
            "--noise-sinusoids must be at least 1".into(),
        ));
    }
    if !(opts.noise_magnitude.is_finite() && opts.noise_magnitude >= 0.0) {
        return Err(CliError::Input(format!(
            "--noise-magnitude must be a finite number >= 0, got {}",
            opts.noise_magnitude
        )));
    }
    let d = NoiseSettings::default();
    let max_freq = positive_param(
        "noise-max-freq",
        opts.noise_max_freq,
        None,
        Some(d.max_freq_hz),
    )?;
    let x0 = opts
        .x0
        .as_deref()
        .map(|t| parse_vector("x0", t, n).map(|v| v.iter().copied().collect()))
        .transpose()?;
    let spec = ExperimentSpec {
        observer_poles,
        t_end,
        dt,
        seed: opts.seed,
        x0,
        noise: NoiseSettings {
            count: opts.noise_sinusoids,
            max_freq_hz: max_freq,
            magnitude: opts.noise_magnitude,
        },
    };
    Setup::resolve(problem, nominal, &spec).map_err(experiment_error)
}

/// An experiment error as the CLI reports it: bad input is exit 2, a failed run exit 1.
pub fn experiment_error(e: ExperimentError) -> CliError {
    match e {
        ExperimentError::Design(e) => design_error(e),
        e if e.is_input_error() => CliError::Input(e.to_string()),
        e => CliError::Failed(e.to_string()),
    }
}

/// The design for `--objective`, resolved like `advobs design` does (the file's [`DesignSpec`]
/// with the flags on top): `(lambda, relative)` and the shared solver options.
pub fn design_spec(
    problem: &Problem,
    objective: Objective,
    method: Option<Method>,
    (lambda, relative): (Option<f64>, bool),
    solver: &common::SolverArgs,
) -> Result<DesignSpec, CliError> {
    let base = DesignSpec::for_problem(problem);
    let spec = DesignSpec {
        objective,
        method,
        lambda: lambda.or(base.lambda),
        relative,
        ..solver.apply(base)?
    };
    spec.validate().map_err(design_error)?;
    crate::design::check_size(problem, &spec).map_err(design_error)?;
    Ok(spec)
}

/// Run `advobs simulate`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    if let (None, [flag, ..]) = (args.objective, args.solver.given().as_slice()) {
        return Err(CliError::Input(format!(
            "{flag} applies to a design: give --objective trace|trace-inverse"
        )));
    }
    let (problem, nominal) = common::load_with_nominal(&args.file)?;
    let setup = resolve(&problem, &nominal, &args.sim)?;
    let gain = match (&args.gain, args.objective, args.nominal) {
        (Some(path), _, _) => GainChoice {
            k: common::read_gain(path, problem.m(), problem.n())?,
            source: format!("file {}", path.display()),
            design: None,
            user_supplied: true,
        },
        (None, Some(objective), _) => {
            let spec = design_spec(
                &problem,
                objective,
                args.method,
                (args.lambda, false),
                &args.solver,
            )?;
            let r = crate::design::solve_with(&problem, &nominal, &spec, Hooks::default())
                .map_err(design_error)?;
            GainChoice::designed(r)
        }
        (None, None, true) => GainChoice::nominal(&nominal),
        (None, None, false) => {
            return Err(CliError::Input(
                "give the gain: --gain K.json (e.g. from `advobs lqr FILE --json` or `advobs \
                 design FILE --json`), --objective trace|trace-inverse [--lambda L], or --nominal"
                    .into(),
            ));
        }
    };
    let label = match &gain.design {
        Some(r) => design_label(r),
        None if args.nominal => "K* (nominal)".to_string(),
        None => format!(
            "K from {}",
            args.gain
                .as_deref()
                .and_then(|p| p.file_name())
                .map_or_else(|| "the gain file".into(), |f| f.to_string_lossy())
        ),
    };
    let (record, run) = simulate_gain(&problem, &setup, &label, &gain).map_err(experiment_error)?;
    let out = &args.sim.out;
    make_out_dir(out)?;
    let mut files = Vec::new();
    write_out(
        out,
        "simulation.csv",
        trajectories::simulation_csv(&run.trajectory).as_bytes(),
        &mut files,
    )?;
    let title = format!(
        "{}: the adversary's estimation errors and the running cost under {label} (observer poles {})",
        problem.name.as_deref().unwrap_or("problem"),
        trajectories::poles_title(&setup)
    );
    let fig = trajectories::figure4(
        Some(title),
        &[Run {
            label: &label,
            tag: "run",
            trajectory: &run.trajectory,
        }],
        Some(setup.settings.t_end / 4.0),
    );
    write_figure(out, "trajectories", &fig, &mut files)?;
    files.push("simulation.json".into());
    let ok = record.status.is_certified();
    let report = SimulationReport {
        program: program(),
        name: problem.name.clone(),
        file: args.file.display().to_string(),
        status: record.status,
        settings: SettingsRecord::of(&setup, &run.trajectory),
        run: record,
        files,
    };
    let json = to_json(&report)?;
    output::write_atomic(&out.join("simulation.json"), json.as_bytes())
        .map_err(common::out_error)?;
    common::finish_out_dir(out, &report.files)?;
    if args.sim.json {
        println!("{json}");
    } else {
        let r = &report.run;
        println!(
            "Simulation of {} under {label} ({}).",
            problem.name.as_deref().unwrap_or("the problem"),
            r.gain_source
        );
        print!(
            "{}",
            trajectories::setup_text(&problem, &setup, run.trajectory.step)
        );
        println!(
            "Observer: achieved poles {} (max relative error {:.1e}), ||L|| = {}.",
            trajectories::pole_list(&run.observer.achieved_poles),
            r.observer.max_pole_error,
            trajectories::sig3(r.observer.gain_norm)
        );
        println!("Estimation error e = x - x_hat:");
        print!(
            "{}",
            trajectories::table_text(&trajectories::summary_table(
                &run.summary,
                setup.settings.t_end
            ))
        );
        println!(
            "Running cost J({}) = {} (infinite-horizon x0'Px0 = {}).",
            plot::tick_label(setup.settings.t_end),
            trajectories::sig3(r.summary.final_cost),
            trajectories::sig3(r.evidence.infinite_horizon_cost)
        );
        for n in &r.notes {
            println!("note: {n}");
        }
        println!("Wrote {} in {}.", report.files.join(", "), out.display());
        common::print_status(ok, "", "see notes");
    }
    Ok(if ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
