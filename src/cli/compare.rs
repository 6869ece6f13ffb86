//! `advobs compare` (being written).

use super::{CliError, Outcome};

/// Arguments of `advobs compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: Option<std::path::PathBuf>,
}

/// Run `advobs compare`.
pub fn run(_args: Args) -> Result<Outcome, CliError> {
    Err(CliError::Failed(
        "advobs compare is not implemented yet".into(),
    ))
}
