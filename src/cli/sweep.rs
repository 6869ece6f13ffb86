//! `advobs sweep` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs sweep`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed("advobs sweep is not implemented yet".into()))
}
