//! `advobs certify FILE --gain K.json [--subsets "1,3;1,5" | --max-size N] [--epsilon E] [--json]`:
//! Proposition 3 as a certificate. The problem file's `C` is the superset of the adversary's
//! possible sensors; for every listed subset `C_hat` of its rows the designed `K` satisfies
//! `tr(W_hat V) <= tr(W V)` and `tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1)`.

use super::common::{self, load_problem, to_json};
use super::{CliError, Outcome};
use crate::Mat;
use crate::bounds::{self, CERTIFY_TOLERANCE, Certificate, MAX_SUBSETS};
use crate::report::table;
use crate::verdict::Certification;
use serde::Serialize;
use std::path::PathBuf;

/// Arguments of `advobs certify`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML); its C is the superset of the adversary's possible sensors.
    pub file: PathBuf,
    /// The gain: the JSON written by `advobs design --json` / `--out` (its "K" key, a list of
    /// rows), or a bare {"K": [[...], ...]}.
    #[arg(long)]
    pub gain: PathBuf,
    /// Subsets of C's rows to check, 1-based, rows separated by ',' and subsets by ';'
    /// (e.g. "1,3;1,5"). Default: every nonempty proper subset (see --max-size).
    #[arg(long, conflicts_with = "max_size")]
    pub subsets: Option<String>,
    /// Check every nonempty proper subset with at most N rows.
    #[arg(long)]
    pub max_size: Option<usize>,
    /// Regularisation epsilon for tr(W_eps^-1 V^-1) (default: the file's, else 1e-4).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// JSON output of `advobs certify`.
#[derive(Debug, Serialize)]
pub struct CertifyReport {
    /// Problem name.
    pub name: Option<String>,
    /// `certified` when every inequality of Proposition 3 holds, else `not_certified`.
    pub status: Certification,
    /// The inequalities checked, in words.
    pub inequalities: [&'static str; 3],
    /// The gain checked.
    #[serde(rename = "K", serialize_with = "crate::linalg::dense::serialize_rows")]
    pub k: Mat,
    /// Scaled residual of the ARE solution `P*` (the excess is measured against it).
    pub riccati_residual: f64,
    /// The certificate.
    #[serde(flatten)]
    pub certificate: Certificate,
}

const INEQUALITIES: [&str; 3] = [
    "tr(W_hat V) <= tr(W V)            (J_o1(K; C_hat) <= J_o1(K; C))",
    "tr(W_hat^-1 V^-1) >= tr(W^-1 V^-1) (J_o2(K; C_hat) <= J_o2(K; C), J_o2 = -tr(W^-1 V^-1))",
    "tr(W_eps_hat^-1 V^-1) >= tr(W_eps^-1 V^-1)",
];

/// Parse `--subsets "1,3;1,5"` (1-based) into 0-based row lists for `p` sensors.
pub fn parse_subsets(text: &str, p: usize) -> Result<Vec<Vec<usize>>, CliError> {
    let mut out = Vec::new();
    for (si, part) in text.split(';').enumerate() {
        let part = part.trim();
        if part.is_empty() {
            return Err(CliError::Input(format!(
                "--subsets: subset {} is empty (rows are separated by ',' and subsets by ';')",
                si + 1
            )));
        }
        let mut rows = Vec::new();
        for tok in part.split(',') {
            let tok = tok.trim();
            let r: usize = tok.parse().map_err(|_| {
                CliError::Input(format!(
                    "--subsets: '{tok}' in subset {} is not a row number (rows are 1-based)",
                    si + 1
                ))
            })?;
            if r == 0 || r > p {
                return Err(CliError::Input(format!(
                    "--subsets: row {r} in subset {} is out of range 1..={p} (C has {p} rows)",
                    si + 1
                )));
            }
            if rows.contains(&(r - 1)) {
                return Err(CliError::Input(format!(
                    "--subsets: row {r} repeated in subset {}",
                    si + 1
                )));
            }
            rows.push(r - 1);
        }
        rows.sort_unstable();
        out.push(rows);
    }
    Ok(out)
}

fn inv_text(v: Option<f64>) -> String {
    v.map_or("inf (W singular)".to_string(), table::num)
}

fn mark(ok: bool) -> String {
    if ok { "yes".into() } else { "NO".into() }
}

fn rows_text(rows: &[usize]) -> String {
    let r: Vec<String> = rows.iter().map(|r| r.to_string()).collect();
    format!("{{{}}}", r.join(","))
}

/// Tables for a certificate.
pub fn report_text(r: &CertifyReport) -> String {
    let c = &r.certificate;
    let mut out = String::new();
    out.push_str(&format!(
        "Proposition 3 certificate: K against subsets of the {} rows of C (epsilon = {}).\n",
        c.superset.rows.len(),
        table::num(c.epsilon)
    ));
    out.push_str(&table::key_values(&[
        ("excess tr((P-P*)V)", table::num(c.lq_excess)),
        (
            "max Re eig(A + BK)",
            format!("{:.4e}", c.max_real_closed_loop_eigenvalue),
        ),
    ]));
    out.push_str("For every subset C_hat of C's rows:\n");
    for i in INEQUALITIES {
        out.push_str(&format!("  {i}\n"));
    }
    let header = [
        "rows",
        "tr(WV)",
        "<= C",
        "tr(W^-1 V^-1)",
        ">= C",
        "tr(W_eps^-1 V^-1)",
        ">= C",
    ];
    let mut rows = vec![vec![
        format!("{} (C)", rows_text(&c.superset.rows)),
        table::num(c.superset.trace_wv),
        "".into(),
        inv_text(c.superset.trace_winv_vinv),
        "".into(),
        inv_text(c.superset.trace_weps_inv_vinv),
        "".into(),
    ]];
    for s in &c.subsets {
        rows.push(vec![
            rows_text(&s.metrics.rows),
            table::num(s.metrics.trace_wv),
            mark(s.trace_holds),
            inv_text(s.metrics.trace_winv_vinv),
            mark(s.trace_inverse_holds),
            inv_text(s.metrics.trace_weps_inv_vinv),
            mark(s.trace_eps_inverse_holds),
        ]);
    }
    out.push_str(&table::grid(&header, &rows));
    out
}

/// Run `advobs certify`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let epsilon = common::epsilon(args.epsilon, &problem)?;
    let k = common::read_gain(&args.gain, problem.m(), problem.n())?;
    let p = problem.p();
    let subsets = match (&args.subsets, args.max_size) {
        (Some(text), _) => parse_subsets(text, p)?,
        (None, max) => {
            let max = max.unwrap_or(p.saturating_sub(1).max(1));
            if max == 0 {
                return Err(CliError::Input("--max-size must be at least 1".into()));
            }
            bounds::nonempty_subsets(p, max, MAX_SUBSETS).ok_or_else(|| {
                CliError::Input(format!(
                    "C has {p} rows: more than {MAX_SUBSETS} subsets; lower --max-size or list \
                     --subsets"
                ))
            })?
        }
    };
    let nominal = common::nominal_of(&problem, &args.file)?;
    let certificate = bounds::certify(&problem, &nominal, &k, &subsets, epsilon, CERTIFY_TOLERANCE)
        .map_err(|e| match e {
            bounds::BoundsError::Analysis(a) => {
                CliError::Input(format!("{}: {a}", args.gain.display()))
            }
            e => CliError::Failed(format!("certificate: {e}")),
        })?;
    let verdict = certificate.verdict(&nominal);
    let ok = verdict.is_certified();
    let report = CertifyReport {
        name: problem.name.clone(),
        status: verdict.certification(),
        inequalities: INEQUALITIES,
        k,
        riccati_residual: nominal.riccati_residual,
        certificate,
    };
    if args.json {
        println!("{}", to_json(&report)?);
    } else {
        print!("{}", report_text(&report));
        if report.certificate.subsets.is_empty() {
            println!("(C has a single row: there is no proper subset to check)");
        }
        common::print_status(
            ok,
            " (every inequality holds)",
            "an inequality or a residual check failed; see the table",
        );
    }
    Ok(Outcome::of(&verdict))
}
