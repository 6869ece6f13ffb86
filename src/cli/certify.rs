//! `advobs certify` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs certify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs certify`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed("advobs certify is not implemented yet".into()))
}
