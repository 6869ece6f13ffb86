//! `advobs design FILE --objective trace|trace-inverse --lambda L [--method ...] [--json]`.

use super::common::{load_problem, positive_param, to_json};
use super::lqr::{evidence_ok, metrics_text};
use super::{CliError, Outcome};
use crate::design::trace_inverse_ccp::Split;
use crate::design::{self, DesignResult, Method, Objective};
use crate::model::Problem;
use crate::report::table;
use std::path::PathBuf;

/// Arguments of `advobs design`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Problem 1 (`trace`: minimise tr(WV)) or Problem 2 (`trace-inverse`: maximise tr(W_eps^-1 V^-1)).
    #[arg(long, value_enum, default_value = "trace")]
    pub objective: Objective,
    /// Algorithm: `dual` (default for trace) or `sdp` (Algorithm 1) for Problem 1; `ccp`
    /// (Algorithm 2, default for trace-inverse) or `gradient` for Problem 2.
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Trade-off: allowed excess LQ cost tr((P - P*)V) (default: the file's [design] lambda).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Interpret --lambda as a fraction of the optimal cost J*.
    #[arg(long)]
    pub relative: bool,
    /// Regularisation epsilon of Problem 2 (default: the file's, else 1e-4).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// CCP stopping tolerance delta on |tr(Y_j - Y_{j-1})| (default: the file's, else 1e-3).
    #[arg(long)]
    pub delta: Option<f64>,
    /// Iteration limit of the iterative methods.
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Wall-clock limit in seconds (gradient method; status `time_limit` when it cuts the run
    /// short, with the best feasible gain found).
    #[arg(long, value_name = "SECONDS")]
    pub time_limit: Option<f64>,
    /// Convex-concave split of Algorithm 2 (`--method ccp`): `whitened` (default; the paper's
    /// split written in Y_j^{-1/2} Y Y_j^{-1/2}, converges in tens of iterations), `scaled`, or
    /// `paper` (Lemma 4 exactly as printed; can creep for hundreds of iterations).
    #[arg(long, value_enum)]
    pub split: Option<Split>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON to this file (for `certify --gain` / `simulate --gain`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Resolved design parameters.
#[derive(Debug, Clone, Copy)]
pub struct Params {
    /// Absolute lambda.
    pub lambda: f64,
    /// epsilon.
    pub epsilon: f64,
    /// delta.
    pub delta: f64,
    /// Iteration limit, if given.
    pub max_iterations: Option<usize>,
    /// Algorithm 2's split (`None`: [`DEFAULT_CCP_SPLIT`]).
    pub split: Option<Split>,
}

/// The split `advobs` uses for Algorithm 2 unless told otherwise: the whitened one, which reaches
/// the brute-force optimum of the intuitive example at lambda = 0.1 where the paper's split stalls
/// at the iteration cap (`tests/ccp.rs`).
pub const DEFAULT_CCP_SPLIT: Split = Split::Whitened;

/// Resolve flags against the file's `[design]` table and the defaults.
pub fn params(args: &Args, problem: &Problem, j_star: f64) -> Result<Params, CliError> {
    let mut lambda = positive_param("lambda", args.lambda, problem.design.lambda, None)?;
    if args.relative {
        lambda *= j_star;
    }
    Ok(Params {
        lambda,
        epsilon: positive_param("epsilon", args.epsilon, problem.design.epsilon, Some(1e-4))?,
        delta: positive_param("delta", args.delta, problem.design.delta, Some(1e-3))?,
        max_iterations: args.max_iterations,
        split: args.split,
    })
}

/// Run one design (library call) for resolved parameters.
pub fn solve(
    problem: &Problem,
    nominal: &crate::lqr::Lqr,
    objective: Objective,
    method: Option<Method>,
    p: Params,
) -> Result<DesignResult, CliError> {
    solve_with_time_limit(problem, nominal, objective, method, p, None)
}

/// [`solve`] with a wall-clock limit for the gradient method (`--time-limit`).
pub fn solve_with_time_limit(
    problem: &Problem,
    nominal: &crate::lqr::Lqr,
    objective: Objective,
    method: Option<Method>,
    p: Params,
    time_limit: Option<std::time::Duration>,
) -> Result<DesignResult, CliError> {
    let method = method.unwrap_or(match objective {
        Objective::Trace => Method::Dual,
        Objective::TraceInverse => Method::Ccp,
    });
    let bad = |m: Method| {
        CliError::Input(format!(
            "--method {} does not solve --objective {}",
            serde_json::to_value(m)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            match objective {
                Objective::Trace => "trace",
                Objective::TraceInverse => "trace-inverse",
            }
        ))
    };
    let result = match (objective, method) {
        (Objective::Trace, Method::Dual) => {
            let s = design::trace_dual::DualSettings {
                epsilon: Some(p.epsilon),
                max_iterations: p.max_iterations.unwrap_or(100),
                ..Default::default()
            };
            design::trace_dual::solve(problem, nominal, p.lambda, &s)
        }
        (Objective::Trace, Method::Sdp) => {
            let s = design::trace_sdp::SdpDesignSettings {
                epsilon: Some(p.epsilon),
                ..Default::default()
            };
            design::trace_sdp::solve(problem, nominal, p.lambda, &s)
        }
        (Objective::Trace, m) => return Err(bad(m)),
        (Objective::TraceInverse, Method::Ccp) => {
            let d = design::trace_inverse_ccp::CcpSettings::default();
            let split = p.split.unwrap_or(DEFAULT_CCP_SPLIT);
            let s = design::trace_inverse_ccp::CcpSettings {
                epsilon: p.epsilon,
                delta: p.delta,
                split,
                p_split: split,
                max_iterations: p.max_iterations.unwrap_or(d.max_iterations),
                ..d
            };
            design::trace_inverse_ccp::solve(problem, nominal, p.lambda, &s)
        }
        (Objective::TraceInverse, Method::Gradient) => {
            let d = design::trace_inverse_gradient::GradientSettings::default();
            let s = design::trace_inverse_gradient::GradientSettings {
                epsilon: p.epsilon,
                max_iterations: p.max_iterations.unwrap_or(d.max_iterations),
                time_limit,
                ..d
            };
            design::trace_inverse_gradient::solve(problem, nominal, p.lambda, &s)
        }
        (Objective::TraceInverse, m) => return Err(bad(m)),
    };
    result.map_err(|e| match e {
        design::DesignError::BadParameter { .. } => CliError::Input(e.to_string()),
        e => CliError::Failed(format!("design failed: {e}")),
    })
}

/// Human-readable summary of a design result.
pub fn result_text(r: &DesignResult) -> String {
    let mut out = metrics_text(&r.metrics);
    out.push_str("Design:\n");
    let mut rows = vec![
        ("lambda", table::num(r.lambda)),
        ("constraint slack", format!("{:.3e}", r.constraint_slack)),
        ("status", format!("{:?}", r.status)),
        ("iterations", r.solver.iterations.to_string()),
        ("seconds", format!("{:.3}", r.solver.solve_seconds)),
    ];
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

/// `true` when a design result is certified: converged status and good evidence.
pub fn certified(r: &DesignResult) -> bool {
    r.status.is_certified() && evidence_ok(&r.metrics)
}

/// Run `advobs design`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let nominal = crate::lqr::lqr_for(&problem)
        .map_err(|e| CliError::Input(format!("{}: {e}", args.file.display())))?;
    let p = params(&args, &problem, nominal.cost)?;
    let time_limit = match args.time_limit {
        Some(s) => {
            let s = positive_param("time-limit", Some(s), None, None)?;
            Some(
                std::time::Duration::try_from_secs_f64(s)
                    .map_err(|e| CliError::Input(format!("--time-limit {s}: {e}")))?,
            )
        }
        None => None,
    };
    let r = solve_with_time_limit(
        &problem,
        &nominal,
        args.objective,
        args.method,
        p,
        time_limit,
    )?;
    let ok = certified(&r);
    let json = to_json(&r)?;
    if let Some(path) = &args.out {
        std::fs::write(path, &json)
            .map_err(|e| CliError::Input(format!("cannot write {}: {e}", path.display())))?;
    }
    if args.json {
        println!("{json}");
    } else {
        print!("{}", result_text(&r));
        println!(
            "Status: {}",
            if ok {
                "certified"
            } else {
                "NOT certified (see notes)"
            }
        );
    }
    Ok(if ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
