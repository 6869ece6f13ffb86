//! `advobs c2d FILE --dt T --out FILE2`: the zero-order-hold discretisation of a continuous
//! problem ([`crate::model::Problem::c2d`]), written as a problem file.

use super::common::load_problem;
use super::{CliError, Outcome};
use crate::report::table;
use std::path::PathBuf;

/// Arguments of `advobs c2d`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Continuous-time problem file (TOML).
    pub file: PathBuf,
    /// Sample time of the zero-order hold.
    #[arg(long)]
    pub dt: f64,
    /// Where to write the discrete-time problem file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Run `advobs c2d`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let d = problem.c2d(args.dt)?;
    let mut text = d.to_toml_string();
    text.insert_str(
        0,
        &format!(
            "# Zero-order hold of {} at dt = {} (A_d = e^(A dt), B_d = int e^(As) ds B; Q_d, N_d, \
             R_d by Van Loan's integral).\n",
            args.file.file_name().map_or_else(
                || args.file.display().to_string(),
                |f| f.to_string_lossy().into_owned()
            ),
            args.dt
        ),
    );
    crate::report::output::write_atomic(&args.out, text.as_bytes())
        .map_err(|e| CliError::Input(format!("--out {}: {e}", args.out.display())))?;
    println!(
        "Wrote {} ({}; n = {}, m = {}, p = {})",
        args.out.display(),
        d.time_domain.describe(),
        d.n(),
        d.m(),
        d.p()
    );
    print!("{}", table::titled_matrix("A_d = e^(A dt)", &d.a));
    print!("{}", table::titled_matrix("B_d", &d.b));
    print!("{}", table::titled_matrix("Q_d", &d.q));
    print!("{}", table::titled_matrix("N_d", &d.cross_weight()));
    print!("{}", table::titled_matrix("R_d", &d.r));
    Ok(Outcome::Certified)
}
