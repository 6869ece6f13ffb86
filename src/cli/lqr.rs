//! `advobs lqr FILE [--json]`: the nominal design and the adversary's metrics at `K*`.

use super::common::{self, load_any, to_json};
use super::{CliError, Outcome};
use crate::design::lowrank::LowRankMetrics;
use crate::metrics::{self, GainMetrics};
use crate::model::LoadedProblem;
use crate::report::table;
use crate::verdict::Certification;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `advobs lqr`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Regularisation epsilon for tr(W_eps^-1 V^-1) (default: the file's [design] epsilon).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// JSON output of `advobs lqr`: the metrics of `K*` (on a sparse problem, `M` =
/// [`LowRankMetrics`]: the same keys, dense-only quantities `null`, the low-rank evidence under
/// `evidence.low_rank`).
#[derive(Debug, Serialize)]
pub struct LqrReport<M = GainMetrics> {
    /// Problem name.
    pub name: Option<String>,
    /// `certified` or `not_certified`.
    pub status: Certification,
    /// The metrics of `K*`.
    #[serde(flatten)]
    pub metrics: M,
}

/// JSON output of `advobs lqr` on a sparse problem.
pub type LowRankLqrReport = LqrReport<LowRankMetrics>;

/// Print a nominal design: its JSON report, or the `heading`, the tables `text` of its metrics
/// and the status line (`failed`: what failed when it is not certified).
fn print_nominal<M: Serialize>(
    json: bool,
    report: LqrReport<M>,
    heading: String,
    text: fn(&M) -> String,
    failed: &str,
) -> Result<(), CliError> {
    if json {
        println!("{}", to_json(&report)?);
    } else {
        println!("{heading}");
        print!("{}", text(&report.metrics));
        common::print_status(report.status.is_certified(), "", failed);
    }
    Ok(())
}

/// Largest `n` for which the sparse tables print `K` in full.
const PRINT_K_MAX_N: usize = 12;

/// Tables for one gain's metrics on a sparse problem (shared by `lqr` and `design`): the rows of
/// [`metrics_text`] that exist in low-rank form, and the low-rank solves.
pub fn low_rank_metrics_text(m: &LowRankMetrics) -> String {
    let mut out = String::new();
    if m.n <= PRINT_K_MAX_N {
        out.push_str(&table::titled_matrix("K", &m.k));
    } else {
        out.push_str(&format!(
            "K ({}x{}): ||K||_F = {} (the entries are in the JSON, --json / --out)\n",
            m.k.nrows(),
            m.k.ncols(),
            table::num(m.k.norm())
        ));
    }
    out.push_str(&format!(
        "A + BK, P, W: not formed (sparse problem, n = {}; P and W are kept as low-rank factors)\n",
        m.n
    ));
    out.push_str(&performance_text(m.lq_cost, m.lq_cost_optimal, m.lq_excess));
    out.push_str("Adversary's observability:\n");
    let eig: Vec<String> = m
        .gramian_eigenvalues
        .iter()
        .take(8)
        .map(|v| table::num(*v))
        .collect();
    let more = m.gramian_eigenvalues.len().saturating_sub(8);
    let mut eig = eig.join(", ");
    if more > 0 {
        eig.push_str(&format!(", ... ({more} more nonzero)"));
    }
    out.push_str(&table::key_values(&[
        ("tr(W V)", table::num(m.trace_wv)),
        ("tr(W)", table::num(m.trace_w)),
        ("tr(W^-1 V^-1)", "inf (W and V are low rank)".to_string()),
        ("eig(W)", eig),
    ]));
    out.push_str("Evidence:\n");
    let ev = &m.evidence;
    out.push_str(&table::key_values(&[
        ("Riccati residual", format!("{:.2e}", ev.riccati_residual)),
        ("Lyapunov residual", format!("{:.2e}", ev.lyapunov_residual)),
        (
            "stability of A + BK",
            "certified by the converged Lyapunov solves (eigenvalues not computed)".to_string(),
        ),
        (
            "J_s two ways",
            format!("{:.2e} relative difference", ev.low_rank.cost_consistency),
        ),
    ]));
    let lr = &ev.low_rank;
    let solves = [
        ("nominal CARE (RADI)", Some(&lr.nominal_riccati)),
        ("CARE at nu* (RADI)", lr.riccati.as_ref()),
        ("Lemma 1 excess (LR-ADI)", lr.excess_lyapunov.as_ref()),
        ("cost P (LR-ADI)", Some(&lr.cost_lyapunov)),
        ("Gramian W (LR-ADI)", lr.gramian_lyapunov.as_ref()),
    ];
    let header = [
        "low-rank solve",
        "residual",
        "rank",
        "iterations",
        "shifts",
        "seconds",
    ];
    let rows: Vec<Vec<String>> = solves
        .iter()
        .filter_map(|(name, e)| {
            e.map(|e| {
                vec![
                    name.to_string(),
                    format!("{:.2e}", e.residual),
                    e.rank.to_string(),
                    e.iterations.to_string(),
                    e.distinct_shifts.to_string(),
                    format!("{:.3}", e.seconds),
                ]
            })
        })
        .collect();
    out.push_str(&table::grid(&header, &rows));
    out.push_str(&format!(
        "  sparse LU factorisations {}, solves {}\n",
        lr.pool.factorizations, lr.pool.solves
    ));
    out
}

/// Tables for one gain's metrics (shared by `lqr` and `design`).
pub fn metrics_text(m: &GainMetrics) -> String {
    let mut out = String::new();
    out.push_str(&format!("Time domain: {}\n", time_domain_text(m)));
    out.push_str(&table::titled_matrix("K", &m.k));
    out.push_str(&table::titled_matrix("A + BK", &m.closed_loop));
    out.push_str(&table::titled_matrix("P", &m.p));
    out.push_str(&performance_text(m.lq_cost, m.lq_cost_optimal, m.lq_excess));
    out.push_str("Adversary's observability:\n");
    let opt = |v: Option<f64>| v.map_or("inf (W singular)".to_string(), table::num);
    let mut rows = vec![
        ("tr(W V)", table::num(m.trace_wv)),
        ("tr(W)", table::num(m.trace_w)),
        ("tr(W^-1 V^-1)", opt(m.trace_winv_vinv)),
    ];
    if let Some(eps) = m.epsilon {
        rows.push((
            "tr(W_eps^-1 V^-1)",
            format!("{} (eps = {})", opt(m.trace_weps_inv_vinv), table::num(eps)),
        ));
    }
    let eig: Vec<String> = m
        .gramian_eigenvalues
        .iter()
        .map(|v| table::num(*v))
        .collect();
    rows.push(("eig(W)", eig.join(", ")));
    rows.push((
        "eig(A + BK)",
        table::complex_list(&m.closed_loop_eigenvalues),
    ));
    out.push_str(&table::key_values(&rows));
    out.push_str("Evidence:\n");
    let margin = match m.evidence.spectral_radius {
        Some(rho) => (
            "spectral radius of A + BK",
            format!("{rho:.6e} (Schur stable: < 1)"),
        ),
        None => (
            "max Re eig(A + BK)",
            format!("{:.4e}", m.evidence.max_real_closed_loop_eigenvalue),
        ),
    };
    let (riccati, lyapunov) = if m.time_domain.is_discrete() {
        ("DARE residual", "Stein residual")
    } else {
        ("Riccati residual", "Lyapunov residual")
    };
    out.push_str(&table::key_values(&[
        (riccati, format!("{:.2e}", m.evidence.riccati_residual)),
        (lyapunov, format!("{:.2e}", m.evidence.lyapunov_residual)),
        margin,
    ]));
    out
}

/// `continuous time` or `discrete time, dt = 0.05` for a gain's metrics.
pub fn time_domain_text(m: &GainMetrics) -> String {
    m.time_domain.describe()
}

/// Run `advobs lqr`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = match load_any(&args.file)? {
        LoadedProblem::Dense(p) => p,
        LoadedProblem::Sparse(sp) => {
            let m = crate::design::lowrank::lqr_sparse(&sp.problem)
                .map_err(|e| CliError::Failed(format!("{}: {e}", args.file.display())))?;
            let verdict = crate::verdict::Verdict::from_reasons(m.evidence.check());
            let heading = format!(
                "Nominal LQR design for {} (sparse, low-rank: n = {}, m = {}, p = {})",
                sp.name.as_deref().unwrap_or("problem"),
                sp.problem.n(),
                sp.problem.m(),
                sp.problem.p()
            );
            let report = LqrReport {
                name: sp.name.clone(),
                status: verdict.certification(),
                metrics: m,
            };
            let text = low_rank_metrics_text;
            print_nominal(args.json, report, heading, text, "residual check failed")?;
            return Ok(Outcome::of(&verdict));
        }
    };
    let epsilon = match args.epsilon.or(problem.design.epsilon) {
        Some(e) if !(e.is_finite() && e > 0.0) => {
            return Err(CliError::Input(format!(
                "--epsilon must be a positive finite number, got {e}"
            )));
        }
        e => e,
    };
    let nominal = common::nominal_of(&problem, &args.file)?;
    let m = metrics::evaluate(&problem, &nominal, &nominal.k, epsilon)
        .map_err(|e| CliError::Failed(format!("evaluating K*: {e}")))?;
    let verdict = m.evidence.verdict();
    let heading = format!(
        "Nominal {} design for {} (n = {}, m = {}, p = {}; {})",
        if problem.is_discrete() { "DLQR" } else { "LQR" },
        problem.name.as_deref().unwrap_or("problem"),
        problem.n(),
        problem.m(),
        problem.p(),
        problem.time_domain.describe()
    );
    let report = LqrReport {
        name: problem.name.clone(),
        status: verdict.certification(),
        metrics: m,
    };
    let failed = "residual or stability check failed";
    print_nominal(args.json, report, heading, metrics_text, failed)?;
    Ok(Outcome::of(&verdict))
}

/// The `Performance:` table: `J_s(K)`, `J*` and the excess.
fn performance_text(lq_cost: f64, lq_cost_optimal: f64, lq_excess: f64) -> String {
    let mut out = "Performance:\n".to_string();
    out.push_str(&table::key_values(&[
        ("J_s(K) = tr(PV)", table::num(lq_cost)),
        ("J* = tr(P*V)", table::num(lq_cost_optimal)),
        ("excess tr((P-P*)V)", table::num(lq_excess)),
    ]));
    out
}
