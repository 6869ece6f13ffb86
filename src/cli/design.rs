//! `advobs design FILE --objective trace|trace-inverse --lambda L [--method ...] [--json]`.

use super::common::{self, load_any, to_json};
use super::lqr::metrics_text;
use super::{CliError, Outcome};
use crate::design::lowrank::{Design, LowRankResult};
use crate::design::trace_inverse_ccp::Split;
use crate::design::{self, DesignError, DesignResult, DesignSpec, Hooks, Method, Objective};
use crate::model::{DesignDefaults, LoadedProblem};
use crate::report::table;
use std::path::PathBuf;

/// Arguments of `advobs design`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Problem 1 (`trace`: minimise tr(WV)) or Problem 2 (`trace-inverse`: maximise tr(W_eps^-1 V^-1)).
    #[arg(long, value_parser = common::objective_parser(), default_value = "trace")]
    pub objective: Objective,
    /// Algorithm: `dual` (default for trace), `sdp` (Algorithm 1) or `dual-lowrank` (low-rank
    /// solves; the default for sparse problem files) for Problem 1; `ccp` (Algorithm 2,
    /// default for trace-inverse) or `gradient` for Problem 2.
    #[arg(long, value_parser = common::method_parser())]
    pub method: Option<Method>,
    /// Trade-off: allowed excess LQ cost tr((P - P*)V) (default: the file's [design] lambda).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Interpret --lambda as a fraction of the optimal cost J*.
    #[arg(long)]
    pub relative: bool,
    /// Epsilon, delta, iteration and time limits, the size guard.
    #[command(flatten)]
    pub solver: common::SolverArgs,
    /// Convex-concave split of Algorithm 2 (`--method ccp`): `whitened` (default; the paper's
    /// split written in Y_j^{-1/2} Y Y_j^{-1/2}, converges in tens of iterations), `scaled`, or
    /// `paper` (Lemma 4 exactly as printed; can creep for hundreds of iterations).
    #[arg(long, value_parser = common::split_parser())]
    pub split: Option<Split>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON to this file (for `certify --gain` / `simulate --gain`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The design the arguments ask for: the problem file's [`DesignSpec`] with the flags on top.
pub fn spec(args: &Args, defaults: &DesignDefaults) -> Result<DesignSpec, CliError> {
    let base = DesignSpec::for_defaults(defaults);
    let spec = DesignSpec {
        objective: args.objective,
        method: args.method,
        lambda: args.lambda.or(base.lambda),
        relative: args.relative,
        split: args.split.unwrap_or(base.split),
        ..args.solver.apply(base)?
    };
    spec.validate().map_err(design_error)?;
    Ok(spec)
}

/// A design error as the CLI reports it: bad parameters name their flag (exit 2), failures of
/// the solve are exit 1.
pub fn design_error(e: DesignError) -> CliError {
    match e {
        // The messages start with the parameter's name, which is also its flag's.
        DesignError::BadParameter { .. } | DesignError::MissingParameter { .. } => {
            CliError::Input(format!("--{e}"))
        }
        DesignError::MethodObjective { method, objective } => CliError::Input(format!(
            "--method {method} does not solve --objective {objective}"
        )),
        e @ DesignError::NotInDiscreteTime { .. } => CliError::Input(format!("--method: {e}")),
        DesignError::Unsupported { .. } | DesignError::TooLarge { .. } => {
            CliError::Input(e.to_string())
        }
        e => CliError::Failed(format!("design failed: {e}")),
    }
}

/// Human-readable summary of a design result.
pub fn result_text(r: &DesignResult) -> String {
    design_text(r, metrics_text(&r.metrics), false)
}

/// Human-readable summary of a low-rank design (the tables of [`result_text`]; the dense
/// matrices are not formed).
pub fn low_rank_text(r: &LowRankResult) -> String {
    design_text(r, super::lqr::low_rank_metrics_text(&r.metrics), true)
}

/// The metrics' text, then the design's table (with a `method` row when `method` is set) and
/// its notes.
fn design_text<M>(r: &DesignResult<M>, metrics: String, method: bool) -> String {
    let mut out = metrics;
    out.push_str("Design:\n");
    let mut rows = vec![
        ("lambda", table::num(r.lambda)),
        ("constraint slack", format!("{:.3e}", r.constraint_slack)),
        ("status", format!("{:?}", r.status)),
    ];
    if method {
        rows.push(("method", r.method.to_string()));
    }
    rows.push(("iterations", r.solver.iterations.to_string()));
    rows.push(("seconds", format!("{:.3}", r.solver.solve_seconds)));
    if let Some(nu) = r.dual_multiplier {
        rows.push(("dual multiplier nu*", table::num(nu)));
    }
    if let Some(n) = r.solver.riccati_solves {
        rows.push(("Riccati solves", n.to_string()));
    }
    if let Some(v) = r.solver.primal_residual {
        rows.push(("primal residual", format!("{v:.2e}")));
    }
    if let Some(v) = r.solver.dual_residual {
        rows.push(("dual residual", format!("{v:.2e}")));
    }
    out.push_str(&table::key_values(&rows));
    for n in &r.notes {
        out.push_str(&format!("note: {n}\n"));
    }
    out
}

/// Run `advobs design`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let loaded = load_any(&args.file)?;
    let spec = spec(&args, loaded.design())?;
    let design = match &loaded {
        LoadedProblem::Dense(problem) => {
            // The size guard before the nominal design: a refusal is immediate.
            design::check_size(problem, &spec).map_err(design_error)?;
            let nominal = crate::lqr::lqr_for(problem)
                .map_err(|e| CliError::Input(format!("{}: {e}", args.file.display())))?;
            Design::Dense(
                design::solve_with(problem, &nominal, &spec, Hooks::default())
                    .map_err(design_error)?,
            )
        }
        LoadedProblem::Sparse(_) => design::solve_any(&loaded, &spec).map_err(design_error)?,
    };
    let verdict = design.verdict();
    let (json, text) = match &design {
        Design::Dense(r) => (to_json(r)?, result_text(r)),
        Design::LowRank(r) => (to_json(r)?, low_rank_text(r)),
    };
    if let Some(path) = &args.out {
        crate::report::output::write_atomic(path, json.as_bytes())
            .map_err(|e| CliError::Input(e.to_string()))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{text}");
        common::print_status(verdict.is_certified(), "", "see notes");
    }
    Ok(Outcome::of(&verdict))
}
