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
//! The option set shared with `advobs compare` ([`SimOptions`]) and the steps both commands take
//! (resolve the options, simulate one gain, summarise it) live here.

use super::common::{self, load_problem, positive_param, to_json};
use super::design::design_error;
use super::{CliError, Outcome};
use crate::adversary::{
    self, AdversaryRun, NoiseSettings, Scenario, SimulationError, SimulationSettings,
};
use crate::design::{DesignResult, DesignSpec, Hooks, Method, Objective};
use crate::lqr::Lqr;
use crate::model::Problem;
use crate::report::plot;
use crate::report::trajectories::{self, Run};
use crate::verdict::Certification;
use crate::{Mat, Vector};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Largest relative observer-pole error accepted as certified.
pub const POLE_ERROR_LIMIT: f64 = 1e-6;

/// The paper's observer poles for ADMIRE (Section V-B).
pub const PAPER_OBSERVER_POLES: [f64; 5] = [-15.0, -5.0, -2.0, -2.0, -1.0];

/// How much faster than the nominal closed loop the default observer poles are.
pub const DEFAULT_POLE_FACTOR: f64 = 3.0;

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
    /// Largest time step of the exact discretisation.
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
    /// Regularisation epsilon of Problem 2 (default: the file's, else 1e-4).
    #[arg(long, requires = "objective")]
    pub epsilon: Option<f64>,
    /// CCP stopping tolerance delta (default: the file's, else 1e-3).
    #[arg(long, requires = "objective")]
    pub delta: Option<f64>,
    /// Iteration limit of the iterative design methods.
    #[arg(long, requires = "objective")]
    pub max_iterations: Option<usize>,
    /// Observer, noise, horizon and output options.
    #[command(flatten)]
    pub sim: SimOptions,
}

/// The resolved experiment: everything but the gain.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Observer poles `(re, im)`.
    pub poles: Vec<(f64, f64)>,
    /// Where the poles come from.
    pub poles_source: String,
    /// Initial state.
    pub x0: Vector,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Horizon, step, seed and noise.
    pub settings: SimulationSettings,
}

/// A gain with where it comes from.
#[derive(Debug, Clone)]
pub struct GainChoice {
    /// The gain (paper convention `u = K x`).
    pub k: Mat,
    /// `"file K.json"`, `"nominal K*"`, `"design ..."`.
    pub source: String,
    /// The design result, when the gain was designed here.
    pub design: Option<DesignResult>,
    /// `true` when the gain came from the user (a bad gain is bad input, exit 2).
    pub user_supplied: bool,
}

/// A design's outcome in brief (the full result is `advobs design`'s JSON).
#[derive(Debug, Clone, Serialize)]
pub struct DesignBrief {
    /// The problem solved.
    pub objective: Objective,
    /// The algorithm.
    pub method: Method,
    /// Trade-off parameter (absolute).
    pub lambda: f64,
    /// How it stopped.
    pub status: crate::design::Status,
    /// `true` when converged and the evidence passed.
    pub certified: bool,
    /// `tr((P - P*) V)` of the designed gain.
    pub lq_excess: f64,
    /// `lambda - tr((P - P*) V)`.
    pub constraint_slack: f64,
    /// `tr(W V)`.
    #[serde(rename = "trace_WV")]
    pub trace_wv: f64,
    /// `tr(W^-1)` (`null` when `W` is singular).
    #[serde(rename = "trace_Winv")]
    pub trace_winv: Option<f64>,
    /// Eigenvalues of the Gramian `W`, descending.
    pub gramian_eigenvalues: Vec<f64>,
    /// Iterations.
    pub iterations: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// The design's notes.
    pub notes: Vec<String>,
}

impl DesignBrief {
    /// The brief of a design result.
    pub fn of(r: &DesignResult) -> DesignBrief {
        DesignBrief {
            objective: r.objective,
            method: r.method,
            lambda: r.lambda,
            status: r.status,
            certified: r.verdict().is_certified(),
            lq_excess: r.metrics.lq_excess,
            constraint_slack: r.constraint_slack,
            trace_wv: r.metrics.trace_wv,
            trace_winv: r.metrics.trace_winv,
            gramian_eigenvalues: r.metrics.gramian_eigenvalues.clone(),
            iterations: r.solver.iterations,
            seconds: r.solver.solve_seconds,
            notes: r.notes.clone(),
        }
    }
}

/// The adversary's observer as placed (`eig(A + BK - LC)` = the poles).
#[derive(Debug, Clone, Serialize)]
pub struct ObserverRecord {
    /// Requested poles `[re, im]`.
    pub poles_requested: Vec<[f64; 2]>,
    /// Where they come from.
    pub poles_source: String,
    /// Eigenvalues of `A + BK - LC`, recomputed.
    pub poles_achieved: Vec<[f64; 2]>,
    /// Largest relative mismatch between requested and achieved poles.
    pub max_pole_error: f64,
    /// Condition number of the eigenvector matrix of `A + BK - LC`.
    pub eigenvector_condition: f64,
    /// The observer gain `L` (n x p).
    #[serde(rename = "L", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub gain: Mat,
    /// `||L||_2`: large when `(A + BK, C)` is nearly unobservable (the noise is amplified).
    pub gain_norm: f64,
}

/// Summary statistics of the estimation error `e = x - x_hat`.
#[derive(Debug, Clone, Serialize)]
pub struct SummaryRecord {
    /// RMS of `e_i` over all samples, per state.
    pub rms_error: Vec<f64>,
    /// RMS of `e_i` over the samples with `t >= t_end / 2` (the noise-driven part).
    pub rms_error_second_half: Vec<f64>,
    /// Start of the second half, `t_end / 2`.
    pub second_half_from: f64,
    /// `max |e_i|`, per state.
    pub peak_error: Vec<f64>,
    /// Running cost at `t_end`, `int_0^t_end x'Qx + u'Ru dt`.
    pub final_cost: f64,
}

/// Checks of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunEvidence {
    /// Largest real part of `eig(A + BK)`.
    pub max_real_closed_loop_eigenvalue: f64,
    /// `x0' P x0` with `(A+BK)'P + P(A+BK) + Q + K'RK = 0`: the limit of the running cost as
    /// `t -> inf` (the final cost must approach it from below).
    pub infinite_horizon_cost: f64,
    /// `final_cost / infinite_horizon_cost` (at most 1; near 1 when the run has settled).
    pub cost_ratio: f64,
    /// Relative residual of the Lyapunov solve for `P`.
    pub lyapunov_residual: f64,
    /// Largest relative observer-pole error (certified below [`POLE_ERROR_LIMIT`]).
    pub observer_pole_error: f64,
}

/// One gain's simulation, as written to `simulation.json` and `compare.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    /// Label (`"K* (nominal)"`, `"Problem 1 (dual)"`, ..).
    pub label: String,
    /// Where the gain comes from.
    pub gain_source: String,
    /// The gain `K` (u = Kx).
    #[serde(rename = "K", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub k: Mat,
    /// The design, when the gain was designed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<DesignBrief>,
    /// The adversary's observer.
    pub observer: ObserverRecord,
    /// Estimation error and cost.
    pub summary: SummaryRecord,
    /// Checks.
    pub evidence: RunEvidence,
    /// `certified` or `not_certified`.
    pub status: Certification,
    /// Why it is not certified, and other remarks.
    pub notes: Vec<String>,
}

/// The experiment's settings, as written to the JSON files.
#[derive(Debug, Clone, Serialize)]
pub struct SettingsRecord {
    /// Final time.
    pub t_end: f64,
    /// Requested largest step.
    pub dt: f64,
    /// Step used, `t_end / ceil(t_end / dt)`.
    pub step: f64,
    /// Number of time samples (rows of the CSV).
    pub samples: usize,
    /// Noise seed (also of the `x0` draw when it is drawn).
    pub seed: u64,
    /// Sinusoids per sensor.
    pub noise_sinusoids: usize,
    /// Amplitude of each sinusoid.
    pub noise_magnitude: f64,
    /// Largest noise frequency (cycles per unit time).
    pub noise_max_frequency: f64,
    /// Initial state.
    pub x0: Vec<f64>,
    /// Where `x0` comes from.
    pub x0_source: String,
    /// Integrator.
    pub integrator: &'static str,
}

impl SettingsRecord {
    /// The record of a setup and one of its trajectories.
    pub fn of(setup: &Setup, tr: &adversary::Trajectory) -> SettingsRecord {
        let s = &setup.settings;
        SettingsRecord {
            t_end: s.t_end,
            dt: s.dt,
            step: tr.step,
            samples: tr.t.len(),
            seed: s.seed,
            noise_sinusoids: s.noise.count,
            noise_magnitude: s.noise.magnitude,
            noise_max_frequency: s.noise.max_freq_hz,
            x0: setup.x0.iter().copied().collect(),
            x0_source: setup.x0_source.clone(),
            integrator: "exact first-order-hold discretisation (Van Loan matrix exponential)",
        }
    }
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

/// Parse a comma-separated list of poles: real numbers or complex `a+bi` / `a-bi` (`j` works
/// too).
pub fn parse_poles(text: &str) -> Result<Vec<(f64, f64)>, CliError> {
    let bad = |tok: &str, why: &str| {
        CliError::Input(format!(
            "--observer-poles: cannot read pole '{tok}': {why} (e.g. -15,-5,-2,-2,-1 or -1+2i,-1-2i)"
        ))
    };
    let mut out = Vec::new();
    for tok in text.split(',') {
        let tok = tok.trim();
        if tok.is_empty() {
            return Err(bad(tok, "empty entry"));
        }
        let pole = if let Some(body) = tok.strip_suffix(['i', 'j']) {
            // Split at the last sign that is not leading and not an exponent's.
            let bytes = body.as_bytes();
            let split = (1..bytes.len())
                .rev()
                .find(|&k| {
                    (bytes[k] == b'+' || bytes[k] == b'-') && !matches!(bytes[k - 1], b'e' | b'E')
                })
                .ok_or_else(|| bad(tok, "a complex pole is written re+imi"))?;
            let re: f64 = body[..split]
                .trim()
                .parse()
                .map_err(|_| bad(tok, "bad real part"))?;
            let im_text = body[split..].trim();
            let im: f64 = match im_text {
                "+" => 1.0,
                "-" => -1.0,
                t => t.parse().map_err(|_| bad(tok, "bad imaginary part"))?,
            };
            (re, im)
        } else {
            (tok.parse().map_err(|_| bad(tok, "not a number"))?, 0.0)
        };
        if !(pole.0.is_finite() && pole.1.is_finite()) {
            return Err(bad(tok, "not finite"));
        }
        if !(pole.0 < 0.0) {
            return Err(bad(
                tok,
                "observer poles must have negative real parts (the observer must converge)",
            ));
        }
        out.push(pole);
    }
    Ok(out)
}

/// Parse a comma-separated list of `n` finite numbers.
pub fn parse_vector(flag: &str, text: &str, n: usize) -> Result<Vector, CliError> {
    let mut v = Vec::new();
    for tok in text.split(',') {
        let x: f64 = tok
            .trim()
            .parse()
            .map_err(|_| CliError::Input(format!("--{flag}: '{}' is not a number", tok.trim())))?;
        if !x.is_finite() {
            return Err(CliError::Input(format!(
                "--{flag}: '{}' is not finite",
                tok.trim()
            )));
        }
        v.push(x);
    }
    if v.len() != n {
        return Err(CliError::Input(format!(
            "--{flag}: expected {n} entries (one per state), got {}",
            v.len()
        )));
    }
    Ok(Vector::from_vec(v))
}

/// Poles as `-15, -5, -1+2i, -1-2i`.
pub fn pole_list(poles: &[(f64, f64)]) -> String {
    poles
        .iter()
        .map(|&(re, im)| {
            if im == 0.0 {
                plot::tick_label(re)
            } else {
                format!(
                    "{}{}{}i",
                    plot::tick_label(re),
                    if im < 0.0 { "-" } else { "+" },
                    plot::tick_label(im.abs())
                )
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The observer poles for a figure title: the list, or where they come from when it is long.
pub fn poles_title(setup: &Setup) -> String {
    if setup.poles.len() <= 6 {
        pole_list(&setup.poles)
    } else {
        setup.poles_source.clone()
    }
}

/// Resolve the observer poles, `x0`, the horizon and the noise (see the `--help` defaults).
pub fn resolve(problem: &Problem, nominal: &Lqr, opts: &SimOptions) -> Result<Setup, CliError> {
    let n = problem.n();
    let (poles, poles_source) = match (&opts.observer_poles, &problem.simulation.observer_poles) {
        (Some(text), _) => (parse_poles(text)?, "--observer-poles".to_string()),
        (None, Some(p)) => (
            p.iter().map(|&x| (x, 0.0)).collect(),
            "the problem file's [simulation] observer_poles".to_string(),
        ),
        (None, None) => {
            let cl = &problem.a + &problem.b * &nominal.k;
            let ev = crate::linalg::closed_loop_eigenvalues(&cl).ok_or_else(|| {
                CliError::Failed("eigenvalues of A + BK* did not converge".into())
            })?;
            (
                ev.iter()
                    .map(|&(re, im)| (DEFAULT_POLE_FACTOR * re, DEFAULT_POLE_FACTOR * im))
                    .collect(),
                format!("{DEFAULT_POLE_FACTOR} x eig(A + BK*), the default"),
            )
        }
    };
    if poles.len() != n {
        return Err(CliError::Input(format!(
            "--observer-poles: expected {n} poles (one per state), got {}",
            poles.len()
        )));
    }
    let t_end = positive_param("t-end", opts.t_end, problem.simulation.t_end, Some(20.0))?;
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
    let seed = opts.seed.or(problem.simulation.seed).unwrap_or(0);
    let settings = SimulationSettings {
        t_end,
        dt,
        seed,
        noise: NoiseSettings {
            count: opts.noise_sinusoids,
            max_freq_hz: max_freq,
            magnitude: opts.noise_magnitude,
        },
    };
    let (x0, x0_source) = match (&opts.x0, &problem.simulation.x0) {
        (Some(text), _) => (parse_vector("x0", text, n)?, "--x0".to_string()),
        (None, Some(x)) => (
            Vector::from_vec(x.clone()),
            "the problem file's [simulation] x0".to_string(),
        ),
        (None, None) => (
            adversary::draw_initial_state(&problem.v, seed)
                .map_err(|e| CliError::Input(format!("drawing x0 ~ N(0, V): {e}")))?,
            format!("a draw x0 ~ N(0, V) with seed {seed}"),
        ),
    };
    Ok(Setup {
        poles,
        poles_source,
        x0,
        x0_source,
        settings,
    })
}

/// Read a gain file: the JSON of `advobs lqr/design --json` (key `"K"`), `{"K": ..}`, or a bare
/// list of rows; it must be `m x n` with finite entries (errors are exit code 2, naming the file
/// and the key).
pub fn read_gain_file(path: &Path, m: usize, n: usize) -> Result<Mat, CliError> {
    let name = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Input(format!("{name}: cannot read gain file: {e}")))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CliError::Input(format!("{name}: not valid JSON: {e}")))?;
    let (k, what) = match &value {
        serde_json::Value::Array(_) => (&value, "the gain (a bare list of rows)".to_string()),
        serde_json::Value::Object(map) => match map.get("K") {
            Some(k) => (k, "key \"K\"".to_string()),
            None => {
                return Err(CliError::Input(format!(
                    "{name}: no \"K\" key (expected the JSON of `advobs lqr --json` or \
                     `advobs design --json`, {{\"K\": [[..], ..]}} or a bare list of rows)"
                )));
            }
        },
        other => {
            return Err(CliError::Input(format!(
                "{name}: expected a JSON object with a \"K\" key or a list of rows, found {}",
                match other {
                    serde_json::Value::Null => "null",
                    serde_json::Value::Bool(_) => "a boolean",
                    serde_json::Value::Number(_) => "a number",
                    _ => "a string",
                }
            )));
        }
    };
    let rows = k.as_array().ok_or_else(|| {
        CliError::Input(format!(
            "{name}: {what} must be a list of rows [[..], ..] (an m x n matrix), found {k}"
        ))
    })?;
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().ok_or_else(|| {
            CliError::Input(format!(
                "{name}: {what}: row {} is not a list of numbers (found {row})",
                i + 1
            ))
        })?;
        let mut r = Vec::with_capacity(row.len());
        for (j, v) in row.iter().enumerate() {
            let x = v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
                CliError::Input(format!(
                    "{name}: {what}: entry ({},{}) is not a finite number (found {v})",
                    i + 1,
                    j + 1
                ))
            })?;
            r.push(x);
        }
        out.push(r);
    }
    let cols = out.first().map_or(0, |r| r.len());
    if let Some((i, r)) = out.iter().enumerate().find(|(_, r)| r.len() != cols) {
        return Err(CliError::Input(format!(
            "{name}: {what} is ragged: row {} has {} entries but row 1 has {cols}",
            i + 1,
            r.len()
        )));
    }
    if out.len() != m || cols != n {
        return Err(CliError::Input(format!(
            "{name}: {what} must be {m}x{n} (inputs x states of the problem), got {}x{cols}",
            out.len()
        )));
    }
    crate::linalg::dense::from_rows(&out)
        .ok_or_else(|| CliError::Input(format!("{name}: {what} is ragged")))
}

/// The design for `--objective`, resolved like `advobs design` does (the file's [`DesignSpec`]
/// with the flags on top).
#[allow(clippy::too_many_arguments)]
pub fn design_spec(
    problem: &Problem,
    objective: Objective,
    method: Option<Method>,
    lambda: Option<f64>,
    relative: bool,
    epsilon: Option<f64>,
    delta: Option<f64>,
    max_iterations: Option<usize>,
) -> Result<DesignSpec, CliError> {
    let base = DesignSpec::for_problem(problem);
    let spec = DesignSpec {
        objective,
        method,
        lambda: lambda.or(base.lambda),
        relative,
        epsilon: epsilon.unwrap_or(base.epsilon),
        delta: delta.unwrap_or(base.delta),
        max_iterations: max_iterations.or(base.max_iterations),
        ..base
    };
    spec.validate().map_err(design_error)?;
    Ok(spec)
}

/// A label for a designed gain, e.g. `"Problem 2 (ccp)"`.
pub fn design_label(r: &DesignResult) -> String {
    let p = match r.objective {
        Objective::Trace => "Problem 1",
        Objective::TraceInverse => "Problem 2",
    };
    format!("{p} ({})", r.method.name())
}

/// Simulate one gain under a setup and summarise it.
pub fn simulate_gain(
    problem: &Problem,
    setup: &Setup,
    label: &str,
    gain: &GainChoice,
) -> Result<(RunRecord, AdversaryRun), CliError> {
    let sc = Scenario {
        a: &problem.a,
        b: &problem.b,
        k: &gain.k,
        c: &problem.c,
        q: &problem.q,
        r: &problem.r,
    };
    let run = adversary::simulate_adversary(&sc, &setup.poles, &setup.x0, &setup.settings)
        .map_err(|e| simulation_error(e, label, gain.user_supplied))?;
    let cl = sc.closed_loop();
    let max_real = crate::linalg::max_real_eigenvalue(&cl);
    let qbar = crate::linalg::symmetrize(&(&problem.q + gain.k.transpose() * &problem.r * &gain.k));
    let (inf_cost, lyap_res) = match crate::linalg::lyap_adjoint(&cl, &qbar) {
        Ok(l) => (
            (setup.x0.transpose() * &l.x * &setup.x0)[(0, 0)],
            l.residual,
        ),
        Err(_) => (f64::NAN, f64::NAN),
    };
    let s = &run.summary;
    let mut notes = Vec::new();
    if !(run.observer.max_pole_error <= POLE_ERROR_LIMIT) {
        notes.push(format!(
            "observer poles placed with relative error {:.2e} (> {POLE_ERROR_LIMIT:e})",
            run.observer.max_pole_error
        ));
    }
    if !(lyap_res <= crate::verdict::RESIDUAL_LIMIT) {
        notes.push(format!(
            "Lyapunov residual of the cost matrix P is {lyap_res:.2e}"
        ));
    }
    if let Some(d) = &gain.design
        && !d.verdict().is_certified()
    {
        notes.push(format!(
            "the design is not certified (status {:?}){}",
            d.status,
            if d.notes.is_empty() {
                String::new()
            } else {
                format!(": {}", d.notes.join("; "))
            }
        ));
    }
    let record = RunRecord {
        label: label.to_string(),
        gain_source: gain.source.clone(),
        k: gain.k.clone(),
        design: gain.design.as_ref().map(DesignBrief::of),
        observer: ObserverRecord {
            poles_requested: setup.poles.iter().map(|&(a, b)| [a, b]).collect(),
            poles_source: setup.poles_source.clone(),
            poles_achieved: run
                .observer
                .achieved_poles
                .iter()
                .map(|&(a, b)| [a, b])
                .collect(),
            max_pole_error: run.observer.max_pole_error,
            eigenvector_condition: run.observer.eigenvector_condition,
            gain: run.observer.gain.clone(),
            gain_norm: crate::linalg::spectral_norm(&run.observer.gain),
        },
        summary: SummaryRecord {
            rms_error: s.rms_error_per_state.clone(),
            rms_error_second_half: s.rms_error_second_half_per_state.clone(),
            second_half_from: setup.settings.t_end / 2.0,
            peak_error: s.peak_error_per_state.clone(),
            final_cost: s.final_cost,
        },
        evidence: RunEvidence {
            max_real_closed_loop_eigenvalue: max_real,
            infinite_horizon_cost: inf_cost,
            cost_ratio: s.final_cost / inf_cost,
            lyapunov_residual: lyap_res,
            observer_pole_error: run.observer.max_pole_error,
        },
        status: if notes.is_empty() {
            Certification::Certified
        } else {
            Certification::NotCertified
        },
        notes,
    };
    Ok((record, run))
}

/// Map a simulation error to the CLI's: bad settings, impossible observer requests and (for a
/// user's gain) a non-stabilizing gain are bad input.
fn simulation_error(e: SimulationError, label: &str, user_gain: bool) -> CliError {
    match &e {
        SimulationError::Place(p) => CliError::Input(format!(
            "{label}: the adversary's observer cannot be placed for (A + BK, C): {p}"
        )),
        SimulationError::InvalidSetting { .. } | SimulationError::TooManySteps { .. } => {
            CliError::Input(e.to_string())
        }
        SimulationError::NotHurwitz { what, .. } if *what == "A + BK" && user_gain => {
            CliError::Input(format!(
                "{label}: the gain does not stabilize the plant: {e}"
            ))
        }
        SimulationError::NotPositiveDefinite | SimulationError::Dimension { .. } => {
            CliError::Input(format!("{label}: {e}"))
        }
        _ => CliError::Failed(format!("{label}: simulation failed: {e}")),
    }
}

/// Create the output directory (errors are exit code 2).
pub fn make_out_dir(dir: &Path) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Input(format!(
            "--out {}: not a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::Input(format!("--out {}: cannot create: {e}", dir.display())))
}

/// Write `dir/name` and record it in `files`.
pub fn write_out(
    dir: &Path,
    name: &str,
    bytes: &[u8],
    files: &mut Vec<String>,
) -> Result<(), CliError> {
    let path = dir.join(name);
    std::fs::write(&path, bytes)
        .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", path.display())))?;
    files.push(name.to_string());
    Ok(())
}

/// Write a figure as `dir/stem.svg` and `dir/stem.png` and record both.
pub fn write_figure(
    dir: &Path,
    stem: &str,
    fig: &plot::Figure,
    files: &mut Vec<String>,
) -> Result<(), CliError> {
    plot::write_svg_and_png(fig, &dir.join(stem))
        .map_err(|e| CliError::Failed(format!("{stem}: {e}")))?;
    files.push(format!("{stem}.svg"));
    files.push(format!("{stem}.png"));
    Ok(())
}

/// The observer and noise description line printed by both commands.
pub fn setup_text(problem: &Problem, setup: &Setup, step: f64) -> String {
    let s = &setup.settings;
    format!(
        "Adversary: Luenberger observer with poles {} ({}), from x_hat(0) = 0.\n\
         Noise: {} sinusoids per sensor, amplitude {}, frequencies in (0, {}], seed {}.\n\
         x(0) = [{}] ({}).\n\
         Exact first-order-hold simulation on t in [0, {}] with step {} (n = {}, {} sensors).\n",
        pole_list(&setup.poles),
        setup.poles_source,
        s.noise.count,
        plot::tick_label(s.noise.magnitude),
        trajectories::sig3(s.noise.max_freq_hz),
        s.seed,
        setup
            .x0
            .iter()
            .map(|v| trajectories::sig3(*v))
            .collect::<Vec<_>>()
            .join(", "),
        setup.x0_source,
        plot::tick_label(s.t_end),
        plot::tick_label(step),
        problem.n(),
        problem.p(),
    )
}

/// Run `advobs simulate`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let nominal = crate::lqr::lqr_for(&problem)
        .map_err(|e| CliError::Input(format!("{}: {e}", args.file.display())))?;
    let setup = resolve(&problem, &nominal, &args.sim)?;
    let gain = match (&args.gain, args.objective, args.nominal) {
        (Some(path), _, _) => GainChoice {
            k: read_gain_file(path, problem.m(), problem.n())?,
            source: format!("file {}", path.display()),
            design: None,
            user_supplied: true,
        },
        (None, Some(objective), _) => {
            let spec = design_spec(
                &problem,
                objective,
                args.method,
                args.lambda,
                false,
                args.epsilon,
                args.delta,
                args.max_iterations,
            )?;
            let r = crate::design::solve_with(&problem, &nominal, &spec, Hooks::default())
                .map_err(design_error)?;
            GainChoice {
                k: r.metrics.k.clone(),
                source: format!("designed here: {}, lambda = {}", design_label(&r), r.lambda),
                design: Some(r),
                user_supplied: false,
            }
        }
        (None, None, true) => GainChoice {
            k: nominal.k.clone(),
            source: "nominal LQR gain K*".into(),
            design: None,
            user_supplied: false,
        },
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
    let (record, run) = simulate_gain(&problem, &setup, &label, &gain)?;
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
        poles_title(&setup)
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
    std::fs::write(out.join("simulation.json"), &json).map_err(|e| {
        CliError::Failed(format!(
            "cannot write {}: {e}",
            out.join("simulation.json").display()
        ))
    })?;
    if args.sim.json {
        println!("{json}");
    } else {
        let r = &report.run;
        println!(
            "Simulation of {} under {label} ({}).",
            problem.name.as_deref().unwrap_or("the problem"),
            r.gain_source
        );
        print!("{}", setup_text(&problem, &setup, run.trajectory.step));
        println!(
            "Observer: achieved poles {} (max relative error {:.1e}), ||L|| = {}.",
            pole_list(&run.observer.achieved_poles),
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
        println!(
            "Status: {}",
            if ok {
                "certified"
            } else {
                "NOT certified (see notes)"
            }
        );
    }
    Ok(if ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
