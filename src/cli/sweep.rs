//! `advobs sweep FILE [--objective trace|trace-inverse|both] [--method ...] [--lambda-min 1e-3
//! --lambda-max 1 --points 20] [--log] [--epsilon E] [--delta D] --out DIR`: Problems 1 and 2
//! over a range of `lambda` against the limits of Section III (the paper's Figures 1 and 2).
//!
//! Every `(lambda, problem)` pair is solved independently, in parallel (rayon). A point whose
//! design fails is recorded with its error (table, JSON, CSV, and a marker in the figure's
//! legend); it never stops the sweep. Writes `DIR/sweep.json`, `DIR/sweep.csv`,
//! `DIR/tradeoff.{svg,png}` (Figure 1) and `DIR/f_lambda.{svg,png}` (Figure 2). Exit 0 when every
//! point is certified (converged design, checked evidence, and the bounds verified on the
//! designed gain), 1 otherwise (the files are still written).

use super::common::{load_problem, positive_param, to_json};
use super::design::{Params, certified, solve};
use super::{CliError, Outcome};
use crate::Mat;
use crate::bounds::Bounds;
use crate::design::{Method, Objective, Status};
use crate::linalg;
use crate::lqr::Lqr;
use crate::metrics;
use crate::model::Problem;
use crate::report::plot::{self, Figure, LegendPosition, Line, Marker, Panel, Rgb, Series, VLine};
use crate::report::table;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Relative slack allowed when checking a bound on a designed gain (solver tolerance).
pub const BOUND_TOLERANCE: f64 = 1e-7;

/// Which problems a sweep solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SweepObjective {
    /// Problem 1 only.
    Trace,
    /// Problem 2 only.
    TraceInverse,
    /// Both problems.
    Both,
}

impl SweepObjective {
    fn objectives(self) -> Vec<Objective> {
        match self {
            SweepObjective::Trace => vec![Objective::Trace],
            SweepObjective::TraceInverse => vec![Objective::TraceInverse],
            SweepObjective::Both => vec![Objective::Trace, Objective::TraceInverse],
        }
    }
}

/// Arguments of `advobs sweep`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Problem file (TOML).
    pub file: PathBuf,
    /// Which problems to solve at every lambda.
    #[arg(long, value_enum, default_value = "both")]
    pub objective: SweepObjective,
    /// Algorithms, repeatable: `dual` (default) or `sdp` (Algorithm 1) for Problem 1, `ccp`
    /// (Algorithm 2, default) or `gradient` for Problem 2; e.g. `--method sdp --method gradient`.
    #[arg(long, value_enum)]
    pub method: Vec<Method>,
    /// Smallest lambda.
    #[arg(long, default_value_t = 1e-3)]
    pub lambda_min: f64,
    /// Largest lambda.
    #[arg(long, default_value_t = 1.0)]
    pub lambda_max: f64,
    /// Number of lambda values.
    #[arg(long, default_value_t = 20)]
    pub points: usize,
    /// Space the lambda values logarithmically (default: linearly).
    #[arg(long)]
    pub log: bool,
    /// Regularisation epsilon of Problem 2 (default: the file's, else 1e-4).
    #[arg(long)]
    pub epsilon: Option<f64>,
    /// CCP stopping tolerance delta (default: the file's, else 1e-3).
    #[arg(long)]
    pub delta: Option<f64>,
    /// Iteration limit of the iterative methods.
    #[arg(long)]
    pub max_iterations: Option<usize>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the sweep's JSON on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// The outcome of one problem at one lambda.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectiveOutcome {
    /// The algorithm used.
    pub method: Method,
    /// `certified`, `not_certified` or `failed`.
    pub status: &'static str,
    /// The design's own status, when it returned a result.
    pub design_status: Option<Status>,
    /// The objective at the designed `K`: `J_1 = tr(W V)` or `T = tr(W_eps^-1 V^-1)`.
    pub value: Option<f64>,
    /// `tr((P - P*) V)` of the designed `K`.
    pub lq_excess: Option<f64>,
    /// `||K - K*||` of the designed `K`.
    pub gain_distance: Option<f64>,
    /// The `lambda` the bounds were checked at: `max(lambda, excess)`.
    pub checked_lambda: Option<f64>,
    /// Lemma 1 on the designed gain: `||K - K*|| <= f(checked_lambda)`.
    pub lemma1_holds: Option<bool>,
    /// Theorem 2 / Proposition 1 on the designed gain (`J_1 >= bound 1`, or `T <=` both bounds).
    pub bound_holds: Option<bool>,
    /// Solver iterations.
    pub iterations: Option<usize>,
    /// Wall-clock seconds of this design.
    pub seconds: f64,
    /// The error, for a failed design.
    pub message: Option<String>,
    /// The design's notes.
    pub notes: Vec<String>,
    /// The designed gain (paper convention `u = K x`).
    #[serde(rename = "K", serialize_with = "serialize_opt_rows")]
    pub k: Option<Mat>,
    /// Residuals and stability margin of the designed gain's metrics (`None` for a failed design).
    pub evidence: Option<metrics::Evidence>,
}

fn serialize_opt_rows<S: serde::Serializer>(m: &Option<Mat>, s: S) -> Result<S::Ok, S::Error> {
    match m {
        Some(m) => linalg::dense::serialize_rows(m, s),
        None => s.serialize_none(),
    }
}

/// One lambda of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    /// Trade-off parameter.
    pub lambda: f64,
    /// Lemma 1's `f(lambda)`.
    pub f: f64,
    /// Problem 1's value `J_1(lambda)` found (`None` if not solved or failed).
    #[serde(rename = "J_1")]
    pub j1: Option<f64>,
    /// Theorem 2.1: `J_1(lambda) >= trace_lower_bound`.
    pub trace_lower_bound: f64,
    /// Problem 2's value `T(lambda) = -J_2(lambda)` found.
    #[serde(rename = "T")]
    pub t: Option<f64>,
    /// Theorem 2.2 on `T` (`None`: not finite, `lambda >= lambda*`).
    pub trace_inverse_upper_bound: Option<f64>,
    /// Proposition 1 on `T`.
    pub proposition1_bound: f64,
    /// `certified` (every problem solved here is certified), `not_certified` or `failed`.
    pub status: &'static str,
    /// Problem 1's outcome.
    pub trace: Option<ObjectiveOutcome>,
    /// Problem 2's outcome.
    pub trace_inverse: Option<ObjectiveOutcome>,
}

/// The JSON of a sweep (`DIR/sweep.json`).
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport {
    /// Problem name.
    pub name: Option<String>,
    /// `certified` when every point is.
    pub status: &'static str,
    /// Which problems were solved.
    pub objective: SweepObjective,
    /// Problem 1's method (if solved).
    pub trace_method: Option<Method>,
    /// Problem 2's method (if solved).
    pub trace_inverse_method: Option<Method>,
    /// Regularisation of Problem 2.
    pub epsilon: f64,
    /// CCP tolerance.
    pub delta: f64,
    /// The bounds' constants (including `lambda_star`).
    pub constants: Bounds,
    /// `lambda*` of Theorem 2.2 (also in `constants`).
    pub lambda_star: f64,
    /// The points, in increasing lambda.
    pub points: Vec<SweepPoint>,
    /// Number of certified points.
    pub certified_points: usize,
    /// Number of points with a failed design.
    pub failed_points: usize,
    /// Wall-clock seconds of the whole sweep (designs in parallel).
    pub wall_seconds: f64,
    /// Worker threads used.
    pub threads: usize,
}

/// The lambda grid: `points` values from `min` to `max`, linear or logarithmic.
pub fn lambda_grid(min: f64, max: f64, points: usize, log: bool) -> Vec<f64> {
    if points <= 1 {
        return vec![min];
    }
    (0..points)
        .map(|i| {
            let t = i as f64 / (points - 1) as f64;
            if i == points - 1 {
                max
            } else if log {
                (min.ln() + t * (max.ln() - min.ln())).exp()
            } else {
                min + t * (max - min)
            }
        })
        .collect()
}

/// Assign the `--method` flags to the problems they solve.
fn methods(args: &Args) -> Result<(Method, Method), CliError> {
    let (mut trace, mut inv) = (None, None);
    for &m in &args.method {
        let slot = match m {
            Method::Dual | Method::Sdp => &mut trace,
            Method::Ccp | Method::Gradient => &mut inv,
        };
        if slot.is_some_and(|prev| prev != m) {
            return Err(CliError::Input(format!(
                "--method given twice for Problem {}",
                if matches!(m, Method::Dual | Method::Sdp) {
                    1
                } else {
                    2
                }
            )));
        }
        *slot = Some(m);
    }
    let objs = args.objective.objectives();
    if trace.is_some() && !objs.contains(&Objective::Trace) {
        return Err(CliError::Input(
            "--method dual/sdp solves Problem 1, which --objective trace-inverse does not sweep"
                .into(),
        ));
    }
    if inv.is_some() && !objs.contains(&Objective::TraceInverse) {
        return Err(CliError::Input(
            "--method ccp/gradient solves Problem 2, which --objective trace does not sweep".into(),
        ));
    }
    Ok((trace.unwrap_or(Method::Dual), inv.unwrap_or(Method::Ccp)))
}

/// `T = tr(W_eps^-1 V^-1)` for `K`, recomputed by a Lyapunov solve.
fn trace_inverse_of(problem: &Problem, k: &Mat, epsilon: f64) -> Option<f64> {
    let (m, _) = metrics::stabilizing_closed_loop(&problem.a, &problem.b, k).ok()?;
    let we = metrics::regularized_gramian(&m, &problem.c, epsilon).ok()?;
    metrics::trace_inverse(&linalg::symmetrize(&we.x), &problem.v)
}

/// Solve one problem at one lambda and check the bounds on the designed gain.
fn solve_point(
    problem: &Problem,
    nominal: &Lqr,
    bounds: &Bounds,
    objective: Objective,
    method: Method,
    params: Params,
) -> ObjectiveOutcome {
    let start = Instant::now();
    let result = solve(problem, nominal, objective, Some(method), params);
    let seconds = start.elapsed().as_secs_f64();
    let r = match result {
        Ok(r) => r,
        Err(e) => {
            return ObjectiveOutcome {
                method,
                status: "failed",
                design_status: None,
                value: None,
                lq_excess: None,
                gain_distance: None,
                checked_lambda: None,
                lemma1_holds: None,
                bound_holds: None,
                iterations: None,
                seconds,
                message: Some(e.to_string()),
                notes: vec![],
                k: None,
                evidence: None,
            };
        }
    };
    let k = r.metrics.k.clone();
    let excess = crate::bounds::lq_excess(problem, nominal, &k).unwrap_or(r.metrics.lq_excess);
    let lam = params.lambda.max(excess);
    let at = bounds.at(lam);
    let dist = linalg::spectral_norm(&(&k - &nominal.k));
    let lemma1 = dist <= at.f * (1.0 + BOUND_TOLERANCE);
    let (value, bound_ok) = match objective {
        Objective::Trace => {
            let v = r.metrics.trace_wv;
            (Some(v), v >= at.trace_lower_bound * (1.0 - BOUND_TOLERANCE))
        }
        Objective::TraceInverse => match trace_inverse_of(problem, &k, params.epsilon) {
            Some(t) => {
                let thm = at
                    .trace_inverse_upper_bound
                    .is_none_or(|b| t <= b * (1.0 + BOUND_TOLERANCE));
                let prop = t <= at.proposition1_bound * (1.0 + BOUND_TOLERANCE);
                (Some(t), thm && prop)
            }
            None => (None, false),
        },
    };
    let ok = certified(&r) && lemma1 && bound_ok;
    let mut notes = r.notes.clone();
    if !lemma1 {
        notes.push(format!(
            "Lemma 1 violated on the designed gain: ||K - K*|| = {dist:e} > f = {:e}",
            at.f
        ));
    }
    if !bound_ok {
        notes.push("a Section III bound is violated on the designed gain".into());
    }
    ObjectiveOutcome {
        method,
        status: if ok { "certified" } else { "not_certified" },
        design_status: Some(r.status),
        value,
        lq_excess: Some(excess),
        gain_distance: Some(dist),
        checked_lambda: Some(lam),
        lemma1_holds: Some(lemma1),
        bound_holds: Some(bound_ok),
        iterations: Some(r.solver.iterations),
        seconds,
        message: None,
        notes,
        k: Some(k),
        evidence: Some(r.metrics.evidence.clone()),
    }
}

fn point_status(outcomes: &[&Option<ObjectiveOutcome>]) -> &'static str {
    let present: Vec<&ObjectiveOutcome> = outcomes.iter().filter_map(|o| o.as_ref()).collect();
    if present.iter().any(|o| o.status == "failed") {
        "failed"
    } else if present.iter().all(|o| o.status == "certified") {
        "certified"
    } else {
        "not_certified"
    }
}

/// Run the sweep (library part of `advobs sweep`, without writing files).
#[allow(clippy::too_many_arguments)]
pub fn run_sweep(
    problem: &Problem,
    nominal: &Lqr,
    bounds: &Bounds,
    objective: SweepObjective,
    trace_method: Method,
    inverse_method: Method,
    lambdas: &[f64],
    base: Params,
    progress: &ProgressBar,
) -> Vec<SweepPoint> {
    let objs = objective.objectives();
    let tasks: Vec<(usize, Objective)> = (0..lambdas.len())
        .flat_map(|i| objs.iter().map(move |&o| (i, o)))
        .collect();
    let results: Vec<(usize, Objective, ObjectiveOutcome)> = tasks
        .par_iter()
        .map(|&(i, o)| {
            let method = match o {
                Objective::Trace => trace_method,
                Objective::TraceInverse => inverse_method,
            };
            let params = Params {
                lambda: lambdas[i],
                ..base
            };
            let out = solve_point(problem, nominal, bounds, o, method, params);
            progress.inc(1);
            (i, o, out)
        })
        .collect();
    let mut points: Vec<SweepPoint> = lambdas
        .iter()
        .map(|&l| {
            let at = bounds.at(l);
            SweepPoint {
                lambda: l,
                f: at.f,
                j1: None,
                trace_lower_bound: at.trace_lower_bound,
                t: None,
                trace_inverse_upper_bound: at.trace_inverse_upper_bound,
                proposition1_bound: at.proposition1_bound,
                status: "failed",
                trace: None,
                trace_inverse: None,
            }
        })
        .collect();
    for (i, o, out) in results {
        let p = &mut points[i];
        match o {
            Objective::Trace => {
                p.j1 = out.value;
                p.trace = Some(out);
            }
            Objective::TraceInverse => {
                p.t = out.value;
                p.trace_inverse = Some(out);
            }
        }
    }
    for p in &mut points {
        p.status = point_status(&[&p.trace, &p.trace_inverse]);
    }
    points
}

fn csv_num(v: Option<f64>) -> String {
    v.filter(|x| x.is_finite())
        .map_or(String::new(), |x| format!("{x:e}"))
}

fn csv_quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
}

/// The CSV of a sweep: one row per lambda.
pub fn sweep_csv(points: &[SweepPoint]) -> String {
    let mut s = String::from(
        "lambda,J_1,bound_1,T,bound_2,proposition_1,f,status,status_trace,status_trace_inverse,message\n",
    );
    for p in points {
        let st = |o: &Option<ObjectiveOutcome>| o.as_ref().map_or("", |o| o.status).to_string();
        let msg: Vec<String> = [&p.trace, &p.trace_inverse]
            .iter()
            .filter_map(|o| o.as_ref().and_then(|o| o.message.clone()))
            .collect();
        let _ = writeln!(
            s,
            "{:e},{},{},{},{},{},{:e},{},{},{},{}",
            p.lambda,
            csv_num(p.j1),
            csv_num(Some(p.trace_lower_bound)),
            csv_num(p.t),
            csv_num(p.trace_inverse_upper_bound),
            csv_num(Some(p.proposition1_bound)),
            p.f,
            p.status,
            st(&p.trace),
            st(&p.trace_inverse),
            csv_quote(&msg.join("; "))
        );
    }
    s
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Dual => "dual method",
        Method::Sdp => "Algorithm 1, SDP",
        Method::Ccp => "Algorithm 2, CCP",
        Method::Gradient => "gradient method",
    }
}

const C_DATA: Rgb = Rgb(0, 114, 178);
const C_BOUND: Rgb = Rgb(213, 94, 0);
const C_PROP: Rgb = Rgb(0, 158, 115);
const C_FAIL: Rgb = Rgb(200, 0, 0);
const C_WARN: Rgb = Rgb(230, 159, 0);
const C_STAR: Rgb = Rgb(120, 120, 120);

/// A dense log grid over `[lo, hi]` for drawing the bounds as curves.
fn dense_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    lambda_grid(lo, hi, n, true)
}

fn trace_of(p: &SweepPoint) -> Option<&ObjectiveOutcome> {
    p.trace.as_ref()
}

fn inverse_of(p: &SweepPoint) -> Option<&ObjectiveOutcome> {
    p.trace_inverse.as_ref()
}

/// Figure 1: the values of Problems 1 and 2 and their bounds against lambda.
pub fn tradeoff_figure(report: &SweepReport) -> Figure {
    let pts = &report.points;
    let lo = pts.first().map_or(1e-3, |p| p.lambda);
    let hi = pts.last().map_or(1.0, |p| p.lambda).max(lo * 1.0001);
    let grid = dense_grid(lo, hi, 200);
    let b = &report.constants;
    let mut panels = Vec::new();
    let failed_series = |sel: &dyn Fn(&SweepPoint) -> Option<&ObjectiveOutcome>| {
        let failed: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| sel(p).is_some_and(|o| o.status == "failed"))
            .map(|p| (p.lambda, 0.0))
            .collect();
        (!failed.is_empty()).then(|| {
            Series::markers(
                format!("design failed ({} of {})", failed.len(), pts.len()),
                failed,
                Marker::Cross,
            )
            .with_color(C_FAIL)
            .at_bottom()
        })
    };
    let not_certified = |sel: &dyn Fn(&SweepPoint) -> Option<&ObjectiveOutcome>| {
        let bad: Vec<(f64, f64)> = pts
            .iter()
            .filter_map(|p| {
                sel(p)
                    .filter(|o| o.status == "not_certified")
                    .and_then(|o| o.value.map(|v| (p.lambda, v)))
            })
            .collect();
        (!bad.is_empty()).then(|| {
            Series::markers(
                format!("not certified ({} of {})", bad.len(), pts.len()),
                bad,
                Marker::OpenCircle,
            )
            .with_color(C_WARN)
        })
    };
    if let Some(m) = report.trace_method {
        let sel = trace_of;
        // A failed point breaks the line (NaN) rather than being bridged.
        let data: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.lambda, p.j1.unwrap_or(f64::NAN)))
            .collect();
        let mut panel = Panel::new("Problem 1: min tr(WV)", "trade-off λ", "J₁(λ) = min tr(WV)")
            .log_axes(true, false)
            .with_legend(LegendPosition::UpperRight)
            .with_series(
                Series::line(format!("J₁(λ) ({})", method_name(m)), data)
                    .with_marker(Marker::Circle)
                    .with_color(C_DATA),
            )
            .with_series(
                Series::line(
                    "Theorem 2.1 lower bound",
                    grid.iter().map(|&l| (l, b.trace_lower_bound(l))).collect(),
                )
                .with_line(Line::Dashed)
                .with_color(C_BOUND),
            );
        if let Some(s) = not_certified(&sel) {
            panel = panel.with_series(s);
        }
        if let Some(s) = failed_series(&sel) {
            panel = panel.with_series(s);
        }
        panels.push(panel);
    }
    if let Some(m) = report.trace_inverse_method {
        let sel = inverse_of;
        let data: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| (p.lambda, p.t.unwrap_or(f64::NAN)))
            .collect();
        let mut panel = Panel::new(
            "Problem 2: max T = tr(W_ε⁻¹V⁻¹) = −J₂",
            "trade-off λ",
            "T(λ) = −J₂(λ)",
        )
        .log_axes(true, true)
        .with_legend(LegendPosition::UpperLeft)
        .with_headroom(0.45)
        .with_series(
            Series::line(format!("T(λ) ({})", method_name(m)), data)
                .with_marker(Marker::Circle)
                .with_color(C_DATA),
        )
        .with_series(
            Series::line(
                "Theorem 2.2 upper bound (λ < λ*)",
                grid.iter()
                    .map(|&l| (l, b.trace_inverse_upper_bound(l).unwrap_or(f64::NAN)))
                    .collect(),
            )
            .with_line(Line::Dashed)
            .with_color(C_BOUND),
        )
        .with_series(
            Series::line(
                "Proposition 1 upper bound",
                grid.iter().map(|&l| (l, b.proposition1_bound(l))).collect(),
            )
            .with_line(Line::Dotted)
            .with_color(C_PROP),
        );
        if b.lambda_star >= lo && b.lambda_star <= hi {
            panel.vlines.push(VLine {
                x: b.lambda_star,
                label: format!("λ* = {}", plot::tick_label(b.lambda_star)),
                color: C_STAR,
            });
        }
        if let Some(s) = not_certified(&sel) {
            panel = panel.with_series(s);
        }
        if let Some(s) = failed_series(&sel) {
            panel = panel.with_series(s);
        }
        panels.push(panel);
    }
    let title = format!(
        "{}: observability–performance trade-off (ε = {})",
        report.name.as_deref().unwrap_or("problem"),
        plot::tick_label(report.epsilon)
    );
    Figure::row(Some(title), panels)
}

/// Figure 2: Lemma 1's `f(lambda)` on log-log axes, with its two asymptotes and the measured
/// `||K - K*||` of the designed gains.
pub fn f_figure(report: &SweepReport) -> Figure {
    let b = &report.constants;
    let pts = &report.points;
    let lo = pts.first().map_or(1e-3, |p| p.lambda);
    let hi = pts.last().map_or(1.0, |p| p.lambda).max(lo * 1.0001);
    // Widen the range to show both regimes around the crossover lambda_c = q / (4 c^2)
    // (where sqrt(lambda / q) = 2 c lambda / q), by at most three decades each way.
    let c = b.norm_zstar * b.norm_vinv * b.norm_b;
    let q = b.min_eig_zstar * b.min_eig_r;
    let lc = if c > 0.0 { q / (4.0 * c * c) } else { hi };
    let lo_w = lo.min(lc / 30.0).max(lo / 1e3);
    let hi_w = hi.max(lc * 30.0).min(hi * 1e3);
    let grid = dense_grid(lo_w, hi_w, 300);
    let mut panel = Panel::new("Lemma 1: ||K − K*|| ≤ f(λ)", "trade-off λ", "f(λ)")
        .log_axes(true, true)
        .with_legend(LegendPosition::UpperLeft)
        .with_series(
            Series::line("f(λ)", grid.iter().map(|&l| (l, b.f(l))).collect()).with_color(C_DATA),
        )
        .with_series(
            Series::line(
                "√(λ/q): O(√λ) as λ → 0",
                grid.iter().map(|&l| (l, (l / q).sqrt())).collect(),
            )
            .with_line(Line::Dashed)
            .with_color(C_STAR),
        );
    if c > 0.0 {
        panel = panel.with_series(
            Series::line(
                "2cλ/q: O(λ) as λ → ∞",
                grid.iter().map(|&l| (l, 2.0 * c * l / q)).collect(),
            )
            .with_line(Line::Dotted)
            .with_color(C_STAR),
        );
    }
    let dist = |sel: &dyn Fn(&SweepPoint) -> Option<&ObjectiveOutcome>| -> Vec<(f64, f64)> {
        pts.iter()
            .filter_map(|p| {
                sel(p).and_then(|o| {
                    o.gain_distance
                        .map(|d| (o.checked_lambda.unwrap_or(p.lambda), d))
                })
            })
            .collect()
    };
    if report.trace_method.is_some() {
        let d = dist(&trace_of);
        panel = panel.with_series(
            Series::markers("||K − K*||, Problem 1 designs", d, Marker::Circle).with_color(C_BOUND),
        );
    }
    if report.trace_inverse_method.is_some() {
        let d = dist(&inverse_of);
        panel = panel.with_series(
            Series::markers("||K − K*||, Problem 2 designs", d, Marker::Triangle)
                .with_color(C_PROP),
        );
    }
    if b.lambda_star >= lo_w && b.lambda_star <= hi_w {
        panel.vlines.push(VLine {
            x: b.lambda_star,
            label: format!("λ* = {} (Theorem 2.2)", plot::tick_label(b.lambda_star)),
            color: C_WARN,
        });
    }
    let mut fig = Figure::row(
        Some(format!(
            "{}: the gain-distance bound f(λ) of Lemma 1",
            report.name.as_deref().unwrap_or("problem")
        )),
        vec![panel],
    );
    fig.panel_size = (820, 560);
    fig
}

/// Write `sweep.json`, `sweep.csv` and the figures into `dir`.
pub fn write_outputs(report: &SweepReport, dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::Input(format!("cannot create {}: {e}", dir.display())))?;
    let write = |name: &str, text: &str| -> Result<PathBuf, CliError> {
        let p = dir.join(name);
        std::fs::write(&p, text)
            .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", p.display())))?;
        Ok(p)
    };
    let mut files = vec![
        write("sweep.json", &to_json(report)?)?,
        write("sweep.csv", &sweep_csv(&report.points))?,
    ];
    for (stem, fig) in [
        ("tradeoff", tradeoff_figure(report)),
        ("f_lambda", f_figure(report)),
    ] {
        let p = dir.join(stem);
        plot::write_svg_and_png(&fig, &p)
            .map_err(|e| CliError::Failed(format!("{}: {e}", p.display())))?;
        files.push(p.with_extension("svg"));
        files.push(p.with_extension("png"));
    }
    Ok(files)
}

fn opt_num(v: Option<f64>) -> String {
    v.map_or("-".to_string(), table::num)
}

/// The sweep's table.
pub fn report_text(r: &SweepReport) -> String {
    let header: Vec<String> = [
        "lambda",
        "J_1",
        "bound 1",
        "T",
        "bound 2 (Thm 2)",
        "Prop 1",
        "f",
        "status",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .map(|p| {
            vec![
                table::num(p.lambda),
                if p.trace.is_some() {
                    opt_num(p.j1)
                } else {
                    "".into()
                },
                table::num(p.trace_lower_bound),
                if p.trace_inverse.is_some() {
                    opt_num(p.t)
                } else {
                    "".into()
                },
                p.trace_inverse_upper_bound
                    .map_or("inf".to_string(), table::num),
                table::num(p.proposition1_bound),
                table::num(p.f),
                p.status.to_string(),
            ]
        })
        .collect();
    let mut out = format!(
        "Sweep of {} lambda values ({} threads), epsilon = {}; lambda* (Theorem 2.2) = {}\n",
        r.points.len(),
        r.threads,
        table::num(r.epsilon),
        table::num(r.lambda_star)
    );
    out.push_str(&table::grid(&header, &rows));
    for p in &r.points {
        for o in [&p.trace, &p.trace_inverse].into_iter().flatten() {
            if let Some(m) = &o.message {
                out.push_str(&format!("lambda = {}: {m}\n", table::num(p.lambda)));
            } else if o.status != "certified" {
                out.push_str(&format!(
                    "lambda = {}: {} not certified: {}\n",
                    table::num(p.lambda),
                    method_name(o.method),
                    o.notes.join("; ")
                ));
            }
        }
    }
    out.push_str(&format!(
        "{} of {} points certified, {} failed; wall time {:.2} s\n",
        r.certified_points,
        r.points.len(),
        r.failed_points,
        r.wall_seconds
    ));
    out
}

/// Run `advobs sweep`.
pub fn run(args: Args) -> Result<Outcome, CliError> {
    let problem = load_problem(&args.file)?;
    let (trace_method, inverse_method) = methods(&args)?;
    if !(args.lambda_min.is_finite() && args.lambda_min > 0.0) {
        return Err(CliError::Input(format!(
            "--lambda-min must be a positive finite number, got {}",
            args.lambda_min
        )));
    }
    if !(args.lambda_max.is_finite() && args.lambda_max >= args.lambda_min) {
        return Err(CliError::Input(format!(
            "--lambda-max must be finite and at least --lambda-min ({}), got {}",
            args.lambda_min, args.lambda_max
        )));
    }
    if args.points == 0 {
        return Err(CliError::Input("--points must be at least 1".into()));
    }
    if args.threads == Some(0) {
        return Err(CliError::Input("--threads must be at least 1".into()));
    }
    let epsilon = positive_param("epsilon", args.epsilon, problem.design.epsilon, Some(1e-4))?;
    let delta = positive_param("delta", args.delta, problem.design.delta, Some(1e-3))?;
    let nominal = crate::lqr::lqr_for(&problem)
        .map_err(|e| CliError::Input(format!("{}: {e}", args.file.display())))?;
    let bounds = Bounds::new(&problem, &nominal, epsilon)
        .map_err(|e| CliError::Failed(format!("computing the bounds' constants: {e}")))?;
    let lambdas = lambda_grid(args.lambda_min, args.lambda_max, args.points, args.log);
    let base = Params {
        lambda: args.lambda_min,
        epsilon,
        delta,
        max_iterations: args.max_iterations,
        split: None,
    };
    let objs = args.objective.objectives();
    let ntasks = (lambdas.len() * objs.len()) as u64;
    let progress = if std::io::stderr().is_terminal() {
        let pb = ProgressBar::new(ntasks);
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} sweep [{bar:30}] {pos}/{len} designs, {elapsed} elapsed, ETA {eta}",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let go = || {
        run_sweep(
            &problem,
            &nominal,
            &bounds,
            args.objective,
            trace_method,
            inverse_method,
            &lambdas,
            base,
            &progress,
        )
    };
    let (points, threads) = match args.threads {
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| CliError::Failed(format!("cannot start {n} threads: {e}")))?;
            (pool.install(go), n)
        }
        None => (go(), rayon::current_num_threads()),
    };
    progress.finish_and_clear();
    let wall_seconds = start.elapsed().as_secs_f64();
    let certified_points = points.iter().filter(|p| p.status == "certified").count();
    let failed_points = points.iter().filter(|p| p.status == "failed").count();
    let all_ok = certified_points == points.len();
    let report = SweepReport {
        name: problem.name.clone(),
        status: if all_ok { "certified" } else { "not_certified" },
        objective: args.objective,
        trace_method: objs.contains(&Objective::Trace).then_some(trace_method),
        trace_inverse_method: objs
            .contains(&Objective::TraceInverse)
            .then_some(inverse_method),
        epsilon,
        delta,
        lambda_star: bounds.lambda_star,
        constants: bounds,
        points,
        certified_points,
        failed_points,
        wall_seconds,
        threads,
    };
    let files = write_outputs(&report, &args.out)?;
    if args.json {
        println!("{}", to_json(&report)?);
    } else {
        print!("{}", report_text(&report));
        for f in &files {
            println!("wrote {}", f.display());
        }
        println!(
            "Status: {}",
            if all_ok {
                "certified (every point)"
            } else {
                "NOT certified (see the failed / not certified points)"
            }
        );
    }
    Ok(if all_ok {
        Outcome::Certified
    } else {
        Outcome::NotCertified
    })
}
