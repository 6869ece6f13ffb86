//! `advobs generate heat2d|network ... --out DIR`: write a generated sparse benchmark model as a
//! problem file with its Matrix Market files ([`crate::lowrank::generate`]).

use super::{CliError, Outcome};
use crate::lowrank::generate;
use std::path::PathBuf;

/// Arguments of `advobs generate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Which model.
    #[command(subcommand)]
    pub model: Model,
}

/// The generated models.
#[derive(Debug, clap::Subcommand)]
pub enum Model {
    /// Penzl's heat model on the unit square (n = N^2; `--convection` for the
    /// convection-diffusion model).
    Heat2d {
        /// Number of states, rounded to the nearest N^2 (N >= 10).
        #[arg(long)]
        n: usize,
        /// Actuators (1..=8).
        #[arg(long, default_value_t = 2)]
        inputs: usize,
        /// Adversary sensors (1..=8).
        #[arg(long, default_value_t = 2)]
        outputs: usize,
        /// The convection-diffusion model (non-symmetric A) instead of the heat model.
        #[arg(long)]
        convection: bool,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// A random sparse network: graph Laplacian plus a stable diagonal.
    Network {
        /// Number of nodes (= states).
        #[arg(long)]
        nodes: usize,
        /// Actuated nodes (1..=8).
        #[arg(long, default_value_t = 2)]
        inputs: usize,
        /// Adversary sensor nodes (1..=8).
        #[arg(long, default_value_t = 2)]
        sensors: usize,
        /// Random seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Run `advobs generate`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let input = |e: crate::lowrank::LowRankError| CliError::Input(e.to_string());
    let (model, out) = match args.model {
        Model::Heat2d {
            n,
            inputs,
            outputs,
            convection,
            out,
        } => {
            let grid = generate::grid_for(n);
            if grid < 10 {
                return Err(CliError::Input(format!(
                    "--n {n}: the heat model needs N >= 10 (n >= 100); N = {grid}"
                )));
            }
            if grid * grid != n {
                println!(
                    "note: --n {n} rounded to the nearest N^2: N = {grid}, n = {}",
                    grid * grid
                );
            }
            let model = if convection {
                generate::convection_diffusion2d(grid, inputs, outputs)
            } else {
                generate::heat2d(grid, inputs, outputs)
            }
            .map_err(input)?;
            (model, out)
        }
        Model::Network {
            nodes,
            inputs,
            sensors,
            seed,
            out,
        } => (
            generate::network(nodes, inputs, sensors, seed).map_err(input)?,
            out,
        ),
    };
    let path = generate::write_problem(&model, &out).map_err(input)?;
    println!(
        "{}: n = {}, m = {}, p = {}; wrote {} with A.mtx ({} nonzeros), B.mtx, C.mtx, Cq.mtx, E.mtx",
        model.name,
        model.a.nrows(),
        model.b.ncols(),
        model.c.nrows(),
        path.display(),
        model.a.compute_nnz()
    );
    Ok(Outcome::Certified)
}
