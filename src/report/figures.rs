//! The paper's figures built from the engines' results: Figure 1 (the values of Problems 1 and 2
//! against `lambda`, with the lower bounds of Theorem 2 and Proposition 1) and Figure 2 (Lemma 1's
//! `f(lambda)` with the measured gain distances), from a [`SweepReport`]; Figure 3 (the Gramian's
//! eigenvalues along Algorithm 2's iterations), from a design's history. Figure 4's layout is in
//! [`super::trajectories`].

use super::format;
use super::plot::{self, Figure, LegendPosition, Line, Marker, Panel, Rgb, Series, VLine};
use crate::design::IterationRecord;
use crate::sweep::{ObjectiveOutcome, SweepPoint, SweepReport, lambda_grid};
use crate::verdict::Certification;
use std::fmt::Write as _;

const C_DATA: Rgb = Rgb(0, 114, 178);
const C_BOUND: Rgb = Rgb(213, 94, 0);
const C_PROP: Rgb = Rgb(0, 158, 115);
const C_FAIL: Rgb = Rgb(200, 0, 0);
const C_WARN: Rgb = Rgb(230, 159, 0);
const C_STAR: Rgb = Rgb(120, 120, 120);
const C_EXTRA: Rgb = Rgb(204, 121, 167);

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

/// A curve `(lambda, bound(lambda))` over `grid` (a bound of Section III), drawn `line` in
/// `color`.
fn bound_curve(
    label: &str,
    grid: &[f64],
    bound: impl Fn(f64) -> f64,
    line: Line,
    color: Rgb,
) -> Series {
    Series::line(label, grid.iter().map(|&l| (l, bound(l))).collect())
        .with_line(line)
        .with_color(color)
}

/// The vertical line at `lambda*` (Theorem 2.2) when it lies in `[lo, hi]`.
fn lambda_star_line(
    lambda_star: f64,
    (lo, hi): (f64, f64),
    label: String,
    color: Rgb,
) -> Option<VLine> {
    (lambda_star >= lo && lambda_star <= hi).then_some(VLine {
        x: lambda_star,
        label,
        color,
    })
}

/// Markers of the points whose design ended with `status` (legend `"{what} (n of N)"`).
fn status_markers(
    what: &str,
    points: Vec<(f64, f64)>,
    total: usize,
    marker: Marker,
    color: Rgb,
) -> Option<Series> {
    (!points.is_empty()).then(|| {
        Series::markers(
            format!("{what} ({} of {total})", points.len()),
            points,
            marker,
        )
        .with_color(color)
    })
}

/// Figure 1: the values of Problems 1 and 2 and their bounds against lambda.
pub fn tradeoff_figure(report: &SweepReport) -> Figure {
    let pts = &report.points;
    let lo = pts.first().map_or(1e-3, |p| p.lambda);
    let hi = pts.last().map_or(1.0, |p| p.lambda).max(lo * 1.0001);
    let grid = dense_grid(lo, hi, 200);
    let b = &report.constants;
    let mut panels = Vec::new();
    // The objective's values as a line (a failed point breaks the line, NaN, rather than being
    // bridged), and markers on the points not certified (at their value) and failed (at the
    // bottom).
    let with_values = |label: String,
                       value: fn(&SweepPoint) -> Option<f64>,
                       sel: fn(&SweepPoint) -> Option<&ObjectiveOutcome>| {
        let data = pts
            .iter()
            .map(|p| (p.lambda, value(p).unwrap_or(f64::NAN)))
            .collect();
        let line = Series::line(label, data)
            .with_marker(Marker::Circle)
            .with_color(C_DATA);
        let with = |status| {
            pts.iter()
                .filter_map(move |p| sel(p).filter(|o| o.status == status).map(|o| (p, o)))
        };
        let bad = with(Certification::NotCertified)
            .filter_map(|(p, o)| o.value.map(|v| (p.lambda, v)))
            .collect();
        let failed = with(Certification::Failed)
            .map(|(p, _)| (p.lambda, 0.0))
            .collect();
        let bad = status_markers("not certified", bad, pts.len(), Marker::OpenCircle, C_WARN);
        let failed = status_markers("design failed", failed, pts.len(), Marker::Cross, C_FAIL)
            .map(Series::at_bottom);
        let flagged: Vec<Series> = [bad, failed].into_iter().flatten().collect();
        (line, flagged)
    };
    if let Some(m) = report.trace_method {
        let (line, flagged) = with_values(
            format!("J₁(λ) ({})", format::method_label(m)),
            |p| p.j1,
            trace_of,
        );
        let mut panel = Panel::new("Problem 1: min tr(WV)", "trade-off λ", "J₁(λ) = min tr(WV)")
            .log_axes(true, false)
            .with_legend(LegendPosition::UpperRight)
            .with_series(line)
            .with_series(bound_curve(
                "Theorem 2.1 lower bound",
                &grid,
                |l| b.trace_lower_bound(l),
                Line::Dashed,
                C_BOUND,
            ));
        panel = panel.with_all(flagged);
        panels.push(panel);
    }
    if let Some(m) = report.trace_inverse_method {
        let (line, flagged) = with_values(
            format!("T(λ) ({})", format::method_label(m)),
            |p| p.t,
            inverse_of,
        );
        let mut panel = Panel::new(
            "Problem 2: max T = tr(W_ε⁻¹V⁻¹) = −J₂",
            "trade-off λ",
            "T(λ) = −J₂(λ)",
        )
        .log_axes(true, true)
        .with_legend(LegendPosition::UpperLeft)
        .with_headroom(0.45)
        .with_series(line)
        .with_series(bound_curve(
            "Theorem 2.2 upper bound (λ < λ*)",
            &grid,
            |l| b.trace_inverse_upper_bound(l).unwrap_or(f64::NAN),
            Line::Dashed,
            C_BOUND,
        ))
        .with_series(bound_curve(
            "Proposition 1 upper bound",
            &grid,
            |l| b.proposition1_bound(l),
            Line::Dotted,
            C_PROP,
        ));
        let label = format!("λ* = {}", plot::tick_label(b.lambda_star));
        panel
            .vlines
            .extend(lambda_star_line(b.lambda_star, (lo, hi), label, C_STAR));
        panel = panel.with_all(flagged);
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
        .with_series(bound_curve(
            "√(λ/q): O(√λ) as λ → 0",
            &grid,
            |l| (l / q).sqrt(),
            Line::Dashed,
            C_STAR,
        ));
    if c > 0.0 {
        panel = panel.with_series(bound_curve(
            "2cλ/q: O(λ) as λ → ∞",
            &grid,
            |l| 2.0 * c * l / q,
            Line::Dotted,
            C_STAR,
        ));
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
    let label = format!("λ* = {} (Theorem 2.2)", plot::tick_label(b.lambda_star));
    panel
        .vlines
        .extend(lambda_star_line(b.lambda_star, (lo_w, hi_w), label, C_WARN));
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

/// Figure 1 as the reproduction report draws it: [`tradeoff_figure`] titled `title`, with
/// Problem 2's line labelled `trace_inverse_label` and, when given, a second method's certified
/// values of `T` at the same `lambda`s (`extra`: legend label and outcomes, one per point) as
/// extra markers.
pub fn figure1(
    report: &SweepReport,
    title: &str,
    trace_inverse_label: &str,
    extra: Option<(&str, &[ObjectiveOutcome])>,
) -> Figure {
    let mut fig = tradeoff_figure(report);
    fig.title = Some(title.to_string());
    if let Some(p2) = fig.panels.get_mut(1) {
        if let Some(first) = p2.series.first_mut() {
            first.label = trace_inverse_label.into();
        }
        if let Some((label, outcomes)) = extra {
            let pts: Vec<(f64, f64)> = report
                .points
                .iter()
                .zip(outcomes)
                .filter(|(_, o)| o.status.is_certified())
                .filter_map(|(p, o)| o.value.map(|t| (p.lambda, t)))
                .collect();
            p2.series.insert(
                1,
                Series::markers(label, pts, Marker::Triangle).with_color(C_EXTRA),
            );
        }
    }
    fig
}

/// Figure 2 as the reproduction report draws it: [`f_figure`] titled `title`.
pub fn figure2(report: &SweepReport, title: &str) -> Figure {
    let mut fig = f_figure(report);
    fig.title = Some(title.to_string());
    fig
}

/// Figure 3: the eigenvalues `lambda_i(W)` (left, log scale) and `tr(W^-1)` with Problem 2's
/// objective `T` (right) along the iterations `history` of Algorithm 2.
pub fn figure3(history: &[IterationRecord], title: &str) -> Figure {
    let h = history;
    let n = h.first().map_or(0, |x| x.gramian_eigenvalues.len());
    let mut eig = Panel::new(
        "Eigenvalues λᵢ(W) of the observability Gramian",
        "iteration j of Algorithm 2",
        "λᵢ(W)",
    )
    .log_axes(false, true)
    .with_legend(LegendPosition::LowerLeft);
    for i in 0..n {
        let pts: Vec<(f64, f64)> = h
            .iter()
            .map(|x| {
                (
                    x.iteration as f64,
                    x.gramian_eigenvalues.get(i).copied().unwrap_or(f64::NAN),
                )
            })
            .collect();
        eig = eig.with_series(
            Series::line(format!("λ{}", format::subscript(i + 1)), pts)
                .with_color(plot::PALETTE[i % plot::PALETTE.len()]),
        );
    }
    let tr = Panel::new(
        "Trace of the inverse Gramian",
        "iteration j of Algorithm 2",
        "tr(W⁻¹)",
    )
    .log_axes(false, true)
    .with_legend(LegendPosition::LowerRight)
    .with_series(
        Series::line(
            "tr(W⁻¹)",
            h.iter()
                .map(|x| (x.iteration as f64, x.trace_winv.unwrap_or(f64::NAN)))
                .collect(),
        )
        .with_color(plot::PALETTE[0]),
    )
    .with_series(
        Series::line(
            "T = tr(W_ε⁻¹V⁻¹) (Problem 2's objective)",
            h.iter().map(|x| (x.iteration as f64, x.t)).collect(),
        )
        .with_line(Line::Dashed)
        .with_color(plot::PALETTE[1]),
    );
    Figure::row(Some(title.to_string()), vec![eig, tr])
}

/// Figure 3's data as CSV: one row per iteration with the eigenvalues of `W`, `tr(W^-1)`, `T`,
/// `tr(Y)`, the excess and feasibility (empty cells for undefined values).
pub fn figure3_csv(history: &[IterationRecord]) -> String {
    let n = history.first().map_or(0, |x| x.gramian_eigenvalues.len());
    let mut s = String::from("iteration");
    for i in 0..n {
        let _ = write!(s, ",lambda_{}", i + 1);
    }
    s.push_str(",trace_Winv,T,trace_Y,lq_excess,feasible\n");
    for x in history {
        s.push_str(&x.iteration.to_string());
        for v in &x.gramian_eigenvalues {
            let _ = write!(s, ",{v:e}");
        }
        let _ = writeln!(
            s,
            ",{},{:e},{},{:e},{}",
            x.trace_winv.map_or(String::new(), |v| format!("{v:e}")),
            x.t,
            x.trace_y.map_or(String::new(), |v| format!("{v:e}")),
            x.lq_excess,
            x.feasible
        );
    }
    s
}
