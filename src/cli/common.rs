//! Helpers shared by the commands: loading problems, resolving parameters, writing JSON.

use super::CliError;
use crate::design::trace_inverse_ccp::Split;
use crate::design::{Method, Objective};
use crate::model::Problem;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use std::path::Path;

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
