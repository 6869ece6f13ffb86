//! The `advobs` command line: thin wrappers that parse, call the library and print.
//!
//! Exit codes: 0 the result is certified (solver converged, residuals and constraint slack
//! checked), 1 a solver did not converge or the result failed its checks (the best feasible result
//! is still printed, with the reason), 2 bad input (unreadable or invalid problem file, bad flag).

pub mod bounds;
pub mod c2d;
pub mod certify;
pub mod common;
pub mod compare;
pub mod design;
pub mod generate;
pub mod lqr;
pub mod reproduce;
pub mod simulate;
pub mod sweep;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

const EXIT_CODES: &str = "\
Exit codes:
  0  certified result (converged; residuals, constraint slack and stability checked)
  1  a solver did not converge or a check failed (best feasible result printed, with the reason)
  2  bad input (unreadable/invalid problem file, bad flag value)";

/// Design feedback gains that stay near-optimal while hiding the state from an adversary's
/// sensors (Fotiadis & Topcu, "Adversarial Observability and Performance Trade-offs in Optimal
/// Control").
#[derive(Debug, Parser)]
#[command(name = "advobs", version, about, after_help = EXIT_CODES)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands (each shows the exit codes after its help: [`main`] adds them).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Nominal LQR design K*, P*, J* and the adversary's metrics at K*.
    Lqr(lqr::Args),
    /// Solve Problem 1 (--objective trace) or Problem 2 (--objective trace-inverse).
    Design(design::Args),
    /// The lower bounds of Section III (Lemma 1, Theorem 2, Proposition 1) at a given lambda.
    Bounds(bounds::Args),
    /// Solve Problems 1 and 2 over a range of lambda, with tables and figures (Figures 1, 2).
    Sweep(sweep::Args),
    /// Proposition 3: certify a gain against every subset of the adversary's sensors.
    Certify(certify::Args),
    /// Simulate the closed loop and the adversary's Luenberger observer (Figure 4).
    Simulate(simulate::Args),
    /// Compare K*, Algorithm 1 and Algorithm 2 under the same noise (Figure 4, three rows).
    Compare(compare::Args),
    /// Reproduce every numerical result of the paper into a report.
    Reproduce(reproduce::Args),
    /// Zero-order-hold discretisation of a continuous problem (exact matrix exponential; the
    /// sampled-data weights Q_d, N_d, R_d by Van Loan's integral), written as a problem file.
    C2d(c2d::Args),
    /// Write a generated sparse benchmark model (heat2d, network) as a problem file.
    Generate(generate::Args),
}

/// How a command ended (errors are [`CliError`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Exit 0: certified.
    Certified,
    /// Exit 1: not converged or a check failed; output was still written.
    NotCertified,
}

impl Outcome {
    /// The outcome of a library verdict.
    pub fn of(verdict: &crate::verdict::Verdict) -> Outcome {
        if verdict.is_certified() {
            Outcome::Certified
        } else {
            Outcome::NotCertified
        }
    }
}

/// Errors that end a command.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input: exit code 2.
    #[error("{0}")]
    Input(String),
    /// A solver failed without a usable result: exit code 1.
    #[error("{0}")]
    Failed(String),
}

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl From<crate::model::ModelError> for CliError {
    fn from(e: crate::model::ModelError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<Outcome, CliError> {
    match cli.command {
        Command::Lqr(a) => lqr::run(a),
        Command::Design(a) => design::run(a),
        Command::Bounds(a) => bounds::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Certify(a) => certify::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::C2d(a) => c2d::run(a),
        Command::Generate(a) => generate::run(a),
    }
}

/// Entry point of the binary: parse arguments, run, map the outcome to an exit code.
pub fn main() -> ExitCode {
    // A negative number after a flag is that flag's value (`--lambda -1` as `--lambda=-1`), so
    // it reaches the flag's own range check instead of clap's "unexpected argument". Real-valued
    // flags take any hyphenated token (clap's number test rejects `-1e-4`); the float parser
    // then names a non-number.
    // Every subcommand's help ends with the exit codes.
    let real = clap::builder::ValueParser::from(clap::value_parser!(f64)).type_id();
    let command = Cli::command().mut_subcommands(|sub| {
        sub.after_help(EXIT_CODES).mut_args(|arg| {
            if !arg.get_action().takes_values() {
                arg
            } else if arg.get_value_parser().type_id() == real {
                arg.allow_hyphen_values(true)
            } else {
                arg.allow_negative_numbers(true)
            }
        })
    });
    let cli = match Cli::from_arg_matches(&command.get_matches()) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match run(cli) {
        Ok(Outcome::Certified) => ExitCode::SUCCESS,
        Ok(Outcome::NotCertified) => ExitCode::from(1),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
