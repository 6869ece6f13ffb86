//! Helpers shared by the commands: loading problems, resolving parameters, writing JSON.

use super::CliError;
use crate::Vector;
use crate::design::trace_inverse_ccp::Split;
use crate::design::{DesignSpec, Method, Objective};
use crate::model::Problem;
use crate::report::{output, plot};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use std::path::Path;

/// The solver options shared by `design`, `sweep`, `compare` and `simulate`
/// (`#[command(flatten)]` into each command's arguments).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SolverArgs {
    /// Regularisation epsilon of Problem 2 (default: the file's, else 1e-4).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// CCP stopping tolerance delta on |tr(Y_j - Y_{j-1})| (default: the file's, else 1e-3).
    #[arg(long)]
    pub delta: Option<f64>,
    /// Iteration limit of the iterative methods.
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Wall-clock limit in seconds of the command's designs (every method; one deadline for all
    /// of them): a design cut short returns its best feasible gain (at least K*) with status
    /// `time_limit`, and the command exits with 1.
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// Run `--method sdp` / `--method ccp` even when the size guard estimates their memory or
    /// time beyond its limits (4 GiB, 10 minutes).
    #[arg(long)]
    pub force: bool,
}

impl SolverArgs {
    /// `base` (the problem file's [`DesignSpec`]) with these options on top; a bad value is an
    /// input error naming its flag (exit 2).
    pub fn apply(&self, base: DesignSpec) -> Result<DesignSpec, CliError> {
        Ok(DesignSpec {
            epsilon: positive_param("epsilon", self.epsilon, None, Some(base.epsilon))?,
            delta: positive_param("delta", self.delta, None, Some(base.delta))?,
            max_iterations: self.max_iterations.or(base.max_iterations),
            time_limit: time_limit(self.time_limit)?,
            force: self.force,
            ..base
        })
    }

    /// The flags given, by name (for a command that accepts them only with another flag).
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("--epsilon", self.epsilon.is_some()),
            ("--delta", self.delta.is_some()),
            ("--max-iterations", self.max_iterations.is_some()),
            ("--time-limit", self.time_limit.is_some()),
            ("--force", self.force),
        ]
        .into_iter()
        .filter_map(|(name, set)| set.then_some(name))
        .collect()
    }
}

/// `--time-limit SECONDS` as a duration (positive and finite).
pub fn time_limit(seconds: Option<f64>) -> Result<Option<std::time::Duration>, CliError> {
    match seconds {
        Some(s) => {
            let s = positive_param("time-limit", Some(s), None, None)?;
            std::time::Duration::try_from_secs_f64(s)
                .map(Some)
                .map_err(|e| CliError::Input(format!("--time-limit {s}: {e}")))
        }
        None => Ok(None),
    }
}

/// Load and validate a dense problem file and compute its nominal LQR design (errors are exit
/// code 2, naming the file).
pub fn load_with_nominal(path: &Path) -> Result<(Problem, crate::lqr::Lqr), CliError> {
    let problem = load_problem(path)?;
    let nominal = nominal_of(&problem, path)?;
    Ok((problem, nominal))
}

/// The nominal LQR design of `problem`, read from `path` (a failure is exit code 2, naming the
/// file: the problem file is at fault).
pub fn nominal_of(problem: &Problem, path: &Path) -> Result<crate::lqr::Lqr, CliError> {
    crate::lqr::lqr_for(problem).map_err(|e| CliError::Input(format!("{}: {e}", path.display())))
}

/// Print the closing `Status:` line of a command: `certified` or `NOT certified (why)`.
pub fn print_status(certified: bool, what: &str, why: &str) {
    if certified {
        println!("Status: certified{what}");
    } else {
        println!("Status: NOT certified ({why})");
    }
}

/// Load and validate a problem file (errors are exit code 2).
///
/// When `(A, B)` is stabilizable but not controllable (the paper assumes controllable), a note
/// naming the uncontrollable eigenvalues goes to stderr.
pub fn load_problem(path: &Path) -> Result<Problem, CliError> {
    let problem = Problem::load(path)?;
    if let crate::model::Controllability::StabilizableOnly {
        uncontrollable_eigenvalues,
    } = problem.controllability()
    {
        eprintln!(
            "note: {}: (A, B) is stabilizable but not controllable (the paper assumes \
             controllable); uncontrollable stable eigenvalues: {}",
            path.display(),
            crate::report::table::complex_list(uncontrollable_eigenvalues)
        );
    }
    Ok(problem)
}

/// Load and validate a problem file that may be sparse ([`crate::model::LoadedProblem`]; errors
/// are exit code 2), with the notes of [`load_problem`] on stderr, and for a sparse problem too
/// large for the stabilizability screen, a note saying so.
pub fn load_any(path: &Path) -> Result<crate::model::LoadedProblem, CliError> {
    let problem = crate::model::LoadedProblem::load(path)?;
    match problem.controllability() {
        Some(crate::model::Controllability::StabilizableOnly {
            uncontrollable_eigenvalues,
        }) => eprintln!(
            "note: {}: (A, B) is stabilizable but not controllable (the paper assumes \
             controllable); uncontrollable stable eigenvalues: {}",
            path.display(),
            crate::report::table::complex_list(uncontrollable_eigenvalues)
        ),
        Some(crate::model::Controllability::Controllable) => {}
        None => eprintln!(
            "note: {}: sparse problem with n = {}: stabilizability is not screened at this size \
             (the low-rank solvers fail with a typed error if it does not hold)",
            path.display(),
            problem.n()
        ),
    }
    Ok(problem)
}

/// A design parameter from the flag, else the file's `[design]` table, else `default`;
/// it must be finite and positive.
pub fn positive_param(
    name: &str,
    flag: Option<f64>,
    file: Option<f64>,
    default: Option<f64>,
) -> Result<f64, CliError> {
    let v = flag.or(file).or(default).ok_or_else(|| {
        CliError::Input(format!(
            "--{name} is required (or set `{name}` in the problem file's [design] table)"
        ))
    })?;
    if !(v.is_finite() && v > 0.0) {
        return Err(CliError::Input(format!(
            "--{name} must be a positive finite number, got {v}"
        )));
    }
    Ok(v)
}

/// `epsilon` from the flag, else the file's `[design]` table, else the library's default
/// ([`crate::design::spec::DEFAULT_EPSILON`]); positive and finite.
pub fn epsilon(flag: Option<f64>, problem: &Problem) -> Result<f64, CliError> {
    positive_param(
        "epsilon",
        flag,
        None,
        Some(crate::design::DesignSpec::for_problem(problem).epsilon),
    )
}

/// Read a gain file with the library's reader (errors are exit code 2, naming the file, the key
/// and the entry).
pub fn read_gain(path: &Path, m: usize, n: usize) -> Result<crate::Mat, CliError> {
    crate::model::read_gain_file(path, m, n).map_err(|e| CliError::Input(e.to_string()))
}

/// Serialise `value` as pretty JSON (non-finite numbers become `null`).
pub fn to_json<T: serde::Serialize>(value: &T) -> Result<String, CliError> {
    serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Failed(format!("cannot serialise JSON: {e}")))
}

/// Map a library error that happened while solving (not while reading input) to exit code 1.
pub fn failed<E: std::fmt::Display>(context: &str) -> impl FnOnce(E) -> CliError + '_ {
    move |e| CliError::Failed(format!("{context}: {e}"))
}

/// clap parser for `--objective` (the library's names, [`Objective::name`]).
pub fn objective_parser() -> impl TypedValueParser<Value = Objective> {
    PossibleValuesParser::new(Objective::ALL.map(Objective::name)).try_map(|s| s.parse())
}

/// clap parser for `--method` (the library's names, [`Method::name`]).
pub fn method_parser() -> impl TypedValueParser<Value = Method> {
    PossibleValuesParser::new(Method::ALL.map(Method::name)).try_map(|s| s.parse())
}

/// clap parser for `--split` (the library's names, [`Split::name`]).
pub fn split_parser() -> impl TypedValueParser<Value = Split> {
    PossibleValuesParser::new(Split::ALL.map(Split::name)).try_map(|s| s.parse())
}

/// Parse a comma-separated list of poles: real numbers or complex `a+bi` / `a-bi` (`j` works
/// too). Continuous-time poles must have negative real parts; with `discrete`, poles must lie
/// inside the unit disc instead.
pub fn parse_poles(text: &str, discrete: bool) -> Result<Vec<(f64, f64)>, CliError> {
    let bad = |tok: &str, why: &str| {
        CliError::Input(format!(
            "--observer-poles: cannot read pole '{tok}': {why} (e.g. {})",
            if discrete {
                "0.5,0.8,-0.2 or 0.5+0.3i,0.5-0.3i"
            } else {
                "-15,-5,-2,-2,-1 or -1+2i,-1-2i"
            }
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
        if discrete && !(pole.0.hypot(pole.1) < 1.0) {
            return Err(bad(
                tok,
                "a discrete-time plant's observer poles must lie inside the unit disc, |z| < 1 \
                 (the observer must converge)",
            ));
        }
        if !discrete && !(pole.0 < 0.0) {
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

/// Create the output directory (errors are exit code 2).
pub fn make_out_dir(dir: &Path) -> Result<(), CliError> {
    output::prepare_dir(dir, &[]).map_err(out_error)
}

/// The CLI's account of an output error: a bad `--out` is the caller's input (exit 2).
pub fn out_error(e: output::OutputError) -> CliError {
    match e {
        output::OutputError::Directory { path, reason } => {
            CliError::Input(format!("--out {}: {reason}", path.display()))
        }
        e => CliError::Failed(e.to_string()),
    }
}

/// Write `dir/manifest.json` (last) listing `files`: the directory is complete.
pub fn finish_out_dir(dir: &Path, files: &[String]) -> Result<(), CliError> {
    output::write_manifest(dir, files).map_err(out_error)?;
    Ok(())
}

/// Write `dir/name` and record it in `files`.
pub fn write_out(
    dir: &Path,
    name: &str,
    bytes: &[u8],
    files: &mut Vec<String>,
) -> Result<(), CliError> {
    output::write_atomic(&dir.join(name), bytes).map_err(out_error)?;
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
    output::write_figure_files(dir, stem, fig).map_err(out_error)?;
    files.push(format!("{stem}.svg"));
    files.push(format!("{stem}.png"));
    Ok(())
}
