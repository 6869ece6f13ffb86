//! `advobs bounds FILE --lambda L [--epsilon E] [--json]`: the trade-off limits of Section III
//! at one `lambda` (Lemma 1, Theorem 2, Proposition 1) and the constants behind them.

use super::common::{self, load_problem, positive_param, to_json};
use super::{CliError, Outcome};
use crate::bounds::{Bounds, BoundsAt};
use crate::report::table;
use crate::verdict::Certification;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `advobs bounds`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Trade-off: allowed excess LQ cost tr((P - P*)V) (default: the file's [design] lambda).
    #[arg(long)]
    pub lambda: Option<f64>,
    /// Regularisation epsilon of Problem 2 (default: the file's, else 1e-4).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// JSON output of `advobs bounds`: the bounds at `lambda` and every constant used.
#[derive(Debug, Serialize)]
pub struct BoundsReport {
    /// Problem name.
    pub name: Option<String>,
    /// `certified` or `not_certified` (residual check of the Lyapunov/Riccati solves).
    pub status: Certification,
    /// Scaled residual of the ARE solution `P*`.
    pub riccati_residual: f64,
    /// The bounds at `lambda`.
    #[serde(flatten)]
    pub at: BoundsAt,
    /// The constants.
    #[serde(flatten)]
    pub constants: Bounds,
}

/// `f64` or "not finite".
fn opt(v: Option<f64>) -> String {
    v.map_or("not finite (lambda >= lambda*)".to_string(), table::num)
}

/// Several numbers, comma-separated.
fn nums(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| table::num(*v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `value` with a related constant `name = other` in parentheses.
fn with(value: String, name: &str, other: f64) -> String {
    format!("{value} ({name} = {})", table::num(other))
}

/// Tables for a bounds report.
pub fn report_text(r: &BoundsReport) -> String {
    let c = &r.constants;
    let a = &r.at;
    let mut out = String::new();
    out.push_str(&format!(
        "Trade-off limits (Section III) at lambda = {}, epsilon = {} ({}):\n",
        table::num(a.lambda),
        table::num(c.epsilon),
        c.time_domain.describe()
    ));
    out.push_str(&table::key_values(&[
        ("Lemma 1: f(lambda) >= ||K - K*||", table::num(a.f)),
        (
            "Theorem 2.1: J_1 = tr(WV) >=",
            with(table::num(a.trace_lower_bound), "J_1(0)", c.j1_0),
        ),
        (
            "Theorem 2.2: T = tr(W_eps^-1 V^-1) <=",
            with(opt(a.trace_inverse_upper_bound), "T(0)", c.t0),
        ),
        ("Proposition 1: T <=", table::num(a.proposition1_bound)),
        (
            "Theorem 2.2 finite for lambda <",
            with(
                format!("lambda* = {}", table::num(c.lambda_star)),
                "f*",
                c.f_star,
            ),
        ),
        (
            "Theorem 2.2 a(lambda), b(lambda)",
            nums(&[a.theorem2_a, a.theorem2_b]),
        ),
    ]));
    out.push_str("Constants:\n");
    out.push_str(&table::key_values(&[
        ("||Z*||", table::num(c.norm_zstar)),
        ("tr(Z*)", table::num(c.trace_zstar)),
        ("lambda_min(Z*)", table::num(c.min_eig_zstar)),
        ("||U*||", table::num(c.norm_ustar)),
        ("tr(S*)", table::num(c.trace_sstar)),
        ("||B||", table::num(c.norm_b)),
        ("lambda_min(R)", table::num(c.min_eig_r)),
        (
            "||V||, ||V^-1||, kappa(V)",
            nums(&[c.norm_v, c.norm_vinv, c.kappa_v]),
        ),
        ("tr(V^-1)", table::num(c.trace_vinv)),
        ("||A + BK*||", table::num(c.norm_closed_loop_star)),
        (
            "tr(W_eps^0), tr((W_eps^0)^-1)",
            nums(&[c.trace_weps0, c.trace_weps0_inv]),
        ),
        (
            if c.discrete.is_some() {
                "alpha (a = alpha h), beta (b = 1 - beta h)"
            } else {
                "alpha (a = alpha f), beta (b = 1 - beta f)"
            },
            nums(&[c.theorem2_alpha, c.theorem2_beta]),
        ),
        ("Lyapunov residual", format!("{:.2e}", c.lyapunov_residual)),
        ("Riccati residual", format!("{:.2e}", r.riccati_residual)),
    ]));
    if let Some(d) = &c.discrete {
        out.push_str(&format!(
            "Discrete-time constants ({}; Lemma 1d, Theorem 2d, Proposition 1d of \
             docs/discrete-time.md, h = ||B|| f (2 ||A + BK*|| + ||B|| f)):\n",
            c.time_domain.describe()
        ));
        out.push_str(&table::key_values(&[
            ("lambda_min(R + B'P*B)", table::num(d.min_eig_rhat)),
            ("lambda_min(V)", table::num(d.min_eig_v)),
            ("||Z* (A + BK*)'||", table::num(d.norm_zstar_mstar_t)),
            (
                "sigma_min(A + BK*)",
                table::num(d.sigma_min_closed_loop_star),
            ),
        ]));
    }
    out
}

/// Run `advobs bounds`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let lambda = positive_param("lambda", args.lambda, problem.design.lambda, None)?;
    let epsilon = common::epsilon(args.epsilon, &problem)?;
    let nominal = common::nominal_of(&problem, &args.file)?;
    let constants = Bounds::new(&problem, &nominal, epsilon)
        .map_err(|e| CliError::Failed(format!("computing the bounds' constants: {e}")))?;
    let verdict = constants.verdict(&nominal);
    let ok = verdict.is_certified();
    let report = BoundsReport {
        name: problem.name.clone(),
        status: verdict.certification(),
        riccati_residual: nominal.riccati_residual,
        at: constants.at(lambda),
        constants,
    };
    if args.json {
        println!("{}", to_json(&report)?);
    } else {
        print!("{}", report_text(&report));
        common::print_status(ok, "", "a residual check failed");
    }
    Ok(Outcome::of(&verdict))
}
