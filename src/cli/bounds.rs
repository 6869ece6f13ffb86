//! `advobs bounds` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs bounds`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs bounds`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed("advobs bounds is not implemented yet".into()))
}
