//! `advobs simulate` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs simulate`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed(
        "advobs simulate is not implemented yet".into(),
    ))
}
