//! `advobs reproduce` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs reproduce`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed("advobs reproduce is not implemented yet".into()))
}
