//! Figure 4 of the paper (Section V-B): the adversary's estimation errors `e = x - x_hat` and
//! the running LQ cost, one row per gain, plus the CSV files and the RMS tables of the same
//! runs. Shared by `advobs simulate`, `advobs compare` and `advobs reproduce`.
//!
//! A row of [`figure4`] has the estimation errors of every state over the whole run, optionally
//! the same errors after the observer's transient on a zoomed axis (the noise-driven part, where
//! the designs differ), and the running cost. Axes are shared down each column so the rows can be
//! compared.
//!
//! A discrete-time run ([`Trajectory::sampled`]) is drawn as what it is, a sequence of samples:
//! each series is a staircase (the value `e_k` held on `[k dt, (k + 1) dt)`, the way the
//! adversary's estimate stands between two readings) with a marker at every sample when there
//! are at most [`MAX_MARKERS`] of them; the time axis is `t = k dt` and the cost panel shows
//! the running sum of the stage costs.

use super::paper::Table;
use super::plot::tick_label;
use super::plot::{self, Figure, LegendPosition, Panel, Series};
use crate::adversary::experiment::Setup;
use crate::adversary::{Summary, Trajectory};
use crate::model::Problem;
use std::fmt::Write as _;

/// Largest number of states that get a legend entry each (beyond, the lines are unlabelled:
/// the colours of [`plot::PALETTE`] would repeat).
pub const MAX_LEGEND_STATES: usize = plot::PALETTE.len();

/// Largest number of points drawn per series (longer runs are thinned evenly; the CSV keeps
/// every sample).
pub const MAX_PLOT_POINTS: usize = 5000;

/// Largest number of samples of a discrete-time series that get a marker each.
pub const MAX_MARKERS: usize = 120;

/// One gain's run, as plotted and tabulated.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Label in titles and tables, e.g. `"K* (nominal)"`.
    pub label: &'a str,
    /// Short tag for CSV column names, e.g. `"nominal"` (no commas).
    pub tag: &'a str,
    /// The trajectory.
    pub trajectory: &'a Trajectory,
}

pub use super::format::{sig3, subscript, superscript};

/// Range of `vals` padded by 6% on each side (`None` when empty or constant).
fn padded_range(vals: &mut dyn Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    (lo.is_finite() && hi > lo).then(|| {
        let pad = 0.06 * (hi - lo);
        (lo - pad, hi + pad)
    })
}

/// Indices of at most [`MAX_PLOT_POINTS`] samples, evenly spaced, always with the last one.
fn thinned(len: usize) -> Vec<usize> {
    if len <= MAX_PLOT_POINTS {
        return (0..len).collect();
    }
    let stride = len.div_ceil(MAX_PLOT_POINTS);
    let mut idx: Vec<usize> = (0..len).step_by(stride).collect();
    if idx.last() != Some(&(len - 1)) {
        idx.push(len - 1);
    }
    idx
}

/// The series of one signal `value(k)` of `tr` at the samples `idx`: a line through the points
/// in continuous time; in discrete time a staircase (each sample held until the next one) plus,
/// for at most [`MAX_MARKERS`] samples, an unlabelled marker series at the samples.
fn signal(
    label: String,
    color: plot::Rgb,
    tr: &Trajectory,
    idx: &[usize],
    value: impl Fn(usize) -> f64,
) -> Vec<Series> {
    let points: Vec<(f64, f64)> = idx.iter().map(|&k| (tr.t[k], value(k))).collect();
    if !tr.sampled {
        return vec![Series::line(label, points).with_color(color)];
    }
    let mut stairs = Vec::with_capacity(2 * points.len());
    for (j, &(t, v)) in points.iter().enumerate() {
        stairs.push((t, v));
        if let Some(&(t_next, _)) = points.get(j + 1) {
            stairs.push((t_next, v));
        }
    }
    let mut out = vec![Series::line(label, stairs).with_color(color)];
    if points.len() <= MAX_MARKERS {
        out.push(Series::markers("", points, plot::Marker::Circle).with_color(color));
    }
    out
}

/// Time-axis label: `time t`, or `time t = k dt` for a discrete-time run.
fn time_label(tr: &Trajectory) -> String {
    if tr.sampled {
        format!("time t = k·dt (dt = {})", plot::tick_label(tr.step))
    } else {
        "time t".into()
    }
}

/// Power of ten (a multiple of 3) to show the zoomed errors in: `-3` for errors of order
/// `1e-3 .. 1`, `0` for errors of order one or more.
fn zoom_exponent(max_abs: f64) -> i32 {
    if !(max_abs.is_finite() && max_abs > 0.0) || max_abs >= 1.0 {
        return 0;
    }
    let e = max_abs.log10().floor() as i32;
    3 * e.div_euclid(3)
}

/// Figure 4: one row per run with the estimation errors per state, optionally (with
/// `zoom_from = Some(t)`) the errors for `t >= zoom_from` on a zoomed axis, and the running cost.
///
/// Rows are lettered (a), (b), ... when there is more than one run. Axes are shared down each
/// column. `title` goes over the whole figure.
pub fn figure4(title: Option<String>, runs: &[Run], zoom_from: Option<f64>) -> Figure {
    let t_end = runs
        .iter()
        .filter_map(|r| r.trajectory.t.last().copied())
        .fold(0.0f64, f64::max);
    let zoom_from = zoom_from.filter(|z| z.is_finite() && *z > 0.0 && *z < t_end);
    let full = padded_range(
        &mut runs
            .iter()
            .flat_map(|r| r.trajectory.error.iter().flatten().copied()),
    );
    let zoomed = |r: &Run<'_>, z: f64| -> Vec<usize> {
        (0..r.trajectory.t.len())
            .filter(|&k| r.trajectory.t[k] >= z)
            .collect()
    };
    let zoom = zoom_from.and_then(|z| {
        padded_range(&mut runs.iter().flat_map(|r| {
            zoomed(r, z)
                .into_iter()
                .flat_map(|k| r.trajectory.error[k].iter().copied())
        }))
    });
    let exponent = zoom.map_or(0, |(lo, hi)| zoom_exponent(lo.abs().max(hi.abs())));
    let scale = 10f64.powi(-exponent);
    let cost = padded_range(&mut runs.iter().flat_map(|r| r.trajectory.cost.iter().copied()));
    let lettered = runs.len() > 1;
    let mut panels = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let tr = run.trajectory;
        let prefix = if lettered {
            let letter = char::from_u32('a' as u32 + (i as u32 % 26)).unwrap_or('?');
            format!("({letter}) {}", run.label)
        } else {
            run.label.to_string()
        };
        let n = tr.error.first().map_or(0, |r| r.len());
        let label = |s: usize| {
            if n <= MAX_LEGEND_STATES {
                format!("e{}", subscript(s + 1))
            } else {
                String::new()
            }
        };
        let idx = thinned(tr.t.len());
        let color = |s: usize| plot::PALETTE[s % plot::PALETTE.len()];
        // A panel of this run against time, titled `what`.
        let panel = |what: String, y_label: String, legend| {
            Panel::new(format!("{prefix}: {what}"), time_label(tr), y_label).with_legend(legend)
        };
        // The label for a sampled run, else the continuous one.
        let by_domain = |sampled: &str, continuous: &str| {
            if tr.sampled { sampled } else { continuous }.to_string()
        };
        let mut e = panel(
            "estimation errors".into(),
            by_domain("e_k = x_k − x̂_k", "e(t) = x(t) − x̂(t)"),
            LegendPosition::UpperRight,
        );
        for s in 0..n {
            e = e.with_all(signal(label(s), color(s), tr, &idx, |k| tr.error[k][s]));
        }
        // Room above the data for the legend.
        e.y_range = full.map(|(lo, hi)| (lo, hi + 0.25 * (hi - lo)));
        panels.push(e);
        if let Some(z0) = zoom_from {
            let y_label = if exponent == 0 {
                "e(t)".to_string()
            } else {
                format!("e(t)  (×10{})", superscript(exponent))
            };
            let mut z = panel(
                format!("errors for t ≥ {} (zoom)", plot::tick_label(z0)),
                y_label,
                LegendPosition::UpperRight,
            );
            let zk = zoomed(run, z0);
            let keep: Vec<usize> = thinned(zk.len()).into_iter().map(|j| zk[j]).collect();
            for s in 0..n {
                z = z.with_all(signal(label(s), color(s), tr, &keep, |k| {
                    scale * tr.error[k][s]
                }));
            }
            z.y_range = zoom.map(|(lo, hi)| (scale * lo, scale * (hi + 0.45 * (hi - lo))));
            z.x_range = Some((z0, t_end));
            panels.push(z);
        }
        let mut c = panel(
            "running cost".into(),
            by_domain("Σ_{j<k} x'Qx + 2x'Nu + u'Ru", "∫ x'Qx + u'Ru dt"),
            LegendPosition::LowerRight,
        );
        let cost_label = by_domain("J_k", "J(t)");
        c = c.with_all(signal(cost_label, plot::PALETTE[7], tr, &idx, |k| {
            tr.cost[k]
        }));
        c.y_range = cost;
        panels.push(c);
    }
    Figure {
        title,
        panels,
        columns: if zoom_from.is_some() { 3 } else { 2 },
        panel_size: (560, 340),
    }
}

/// One run as CSV: `t, x1..xn, xhat1..xhatn, e1..en, cost`, one row per time sample (numbers
/// in Rust's shortest round-trip form, so the file reproduces the run exactly).
pub fn simulation_csv(tr: &Trajectory) -> String {
    let n = tr.x.first().map_or(0, |r| r.len());
    let mut s = String::from("t");
    for prefix in ["x", "xhat", "e"] {
        for i in 1..=n {
            let _ = write!(s, ",{prefix}{i}");
        }
    }
    s.push_str(",cost\n");
    for k in 0..tr.t.len() {
        let _ = write!(s, "{}", tr.t[k]);
        for row in [&tr.x[k], &tr.x_hat[k], &tr.error[k]] {
            for v in row {
                let _ = write!(s, ",{v:e}");
            }
        }
        let _ = writeln!(s, ",{:e}", tr.cost[k]);
    }
    s
}

/// Several runs on the same time grid as CSV: `t`, then for each run `{tag}_e1..{tag}_en,
/// {tag}_cost` (rows up to the shortest run).
pub fn runs_csv(runs: &[Run]) -> String {
    let mut s = String::from("t");
    for r in runs {
        let n = r.trajectory.error.first().map_or(0, |e| e.len());
        for k in 1..=n {
            let _ = write!(s, ",{}_e{k}", r.tag);
        }
        let _ = write!(s, ",{}_cost", r.tag);
    }
    s.push('\n');
    let rows = runs.iter().map(|r| r.trajectory.t.len()).min().unwrap_or(0);
    for k in 0..rows {
        let _ = write!(s, "{}", runs[0].trajectory.t[k]);
        for r in runs {
            for v in &r.trajectory.error[k] {
                let _ = write!(s, ",{v:e}");
            }
            let _ = write!(s, ",{:e}", r.trajectory.cost[k]);
        }
        s.push('\n');
    }
    s
}

/// Which RMS of a [`Summary`] a table shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Window {
    /// Over the whole run (includes the transient from `e(0) = x(0)`).
    Whole,
    /// Over `t >= t_end / 2` (the noise-driven part).
    SecondHalf,
}

impl Window {
    fn pick(self, s: &Summary) -> &[f64] {
        match self {
            Window::Whole => &s.rms_error_per_state,
            Window::SecondHalf => &s.rms_error_second_half_per_state,
        }
    }
}

/// One run's summary as a table: a row per state with its RMS error over the whole run, over
/// the second half, and its peak error.
pub fn summary_table(summary: &Summary, t_end: f64) -> Table {
    let half = plot::tick_label(t_end / 2.0);
    Table {
        caption: None,
        header: vec![
            "state".into(),
            "RMS error".into(),
            format!("RMS error (t ≥ {half})"),
            "peak error".into(),
        ],
        rows: (0..summary.rms_error_per_state.len())
            .map(|i| {
                vec![
                    format!("x{}", i + 1),
                    sig3(summary.rms_error_per_state[i]),
                    sig3(summary.rms_error_second_half_per_state[i]),
                    sig3(summary.peak_error_per_state[i]),
                ]
            })
            .collect(),
        reference_rows: vec![],
    }
}

/// RMS estimation errors of several runs: a row per state, a column per run, and after every
/// run but the `reference` one a `ratio` column (its RMS over the reference run's). A last row
/// holds the running cost at `t_end` (its ratio too).
pub fn rms_table(runs: &[(&str, &Summary)], reference: usize, window: Window, t_end: f64) -> Table {
    let mut header = vec!["state".to_string()];
    for (i, (label, _)) in runs.iter().enumerate() {
        header.push(label.to_string());
        if i != reference {
            header.push("ratio".into());
        }
    }
    let n = runs
        .iter()
        .map(|(_, s)| window.pick(s).len())
        .max()
        .unwrap_or(0);
    let cell = |v: Option<&f64>| v.map_or("—".to_string(), |v| sig3(*v));
    let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => format!("{}×", sig3(a / b)),
        _ => "—".to_string(),
    };
    let reference_summary = runs.get(reference).map(|(_, s)| *s);
    let mut rows = Vec::with_capacity(n + 1);
    for i in 0..n {
        let mut row = vec![format!("x{}", i + 1)];
        let r = reference_summary.and_then(|s| window.pick(s).get(i).copied());
        for (j, (_, s)) in runs.iter().enumerate() {
            let v = window.pick(s).get(i);
            row.push(cell(v));
            if j != reference {
                row.push(ratio(v.copied(), r));
            }
        }
        rows.push(row);
    }
    let mut row = vec![format!("cost J({})", plot::tick_label(t_end))];
    for (j, (_, s)) in runs.iter().enumerate() {
        row.push(sig3(s.final_cost));
        if j != reference {
            row.push(ratio(
                Some(s.final_cost),
                reference_summary.map(|r| r.final_cost),
            ));
        }
    }
    rows.push(row);
    Table {
        caption: None,
        header,
        rows,
        reference_rows: vec![],
    }
}

/// A [`Table`] as aligned plain text (for the terminal).
pub fn table_text(t: &Table) -> String {
    super::table::grid(&t.header, &t.rows)
}

/// Poles as `-15, -5, -1+2i, -1-2i`.
pub fn pole_list(poles: &[(f64, f64)]) -> String {
    poles
        .iter()
        .map(|&(re, im)| {
            if im == 0.0 {
                tick_label(re)
            } else {
                format!(
                    "{}{}{}i",
                    tick_label(re),
                    if im < 0.0 { "-" } else { "+" },
                    tick_label(im.abs())
                )
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The observer poles for a figure title: the list, or where they come from when it is long.
pub fn poles_title(setup: &Setup) -> String {
    if setup.poles.len() <= 6 {
        pole_list(&setup.poles)
    } else {
        setup.poles_source.clone()
    }
}

/// The observer and noise description line printed by both commands; it says the time domain.
pub fn setup_text(problem: &Problem, setup: &Setup, step: f64) -> String {
    let s = &setup.settings;
    let x0 = setup
        .x0
        .iter()
        .map(|v| sig3(*v))
        .collect::<Vec<_>>()
        .join(", ");
    let (observer, run) = match setup.time_domain.dt() {
        None => (
            "Luenberger observer".to_string(),
            format!(
                "Continuous time: exact first-order-hold simulation on t in [0, {}] with step {}",
                tick_label(s.t_end),
                tick_label(step)
            ),
        ),
        Some(dt) => (
            "discrete Luenberger observer x_hat_{k+1} = (A + BK) x_hat_k + L (y_k - C x_hat_k)"
                .to_string(),
            format!(
                "Discrete time (dt = {}): the exact recursion x_{{k+1}} = (A + BK) x_k on the \
                 samples t = k dt in [0, {}], noise sampled at t = k dt",
                tick_label(dt),
                tick_label(s.t_end)
            ),
        ),
    };
    format!(
        "Adversary: {observer} with poles {} ({}), from x_hat(0) = 0.\n\
         Noise: {} sinusoids per sensor, amplitude {}, frequencies in (0, {}], seed {}.\n\
         x(0) = [{x0}] ({}).\n\
         {run} (n = {}, {} sensors).\n",
        pole_list(&setup.poles),
        setup.poles_source,
        s.noise.count,
        tick_label(s.noise.magnitude),
        sig3(s.noise.max_freq_hz),
        s.seed,
        setup.x0_source,
        problem.n(),
        problem.p(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subscripts_and_superscripts() {
        for (got, want) in [
            (subscript(12), "₁₂"),
            (superscript(-3), "⁻³"),
            (superscript(6), "⁶"),
        ] {
            assert_eq!(got, want);
        }
    }

    #[test]
    fn zoom_exponent_is_a_multiple_of_three() {
        for (x, want) in [(0.02, -3), (0.0009, -6), (0.5, -3), (3.0, 0), (0.0, 0)] {
            assert_eq!(zoom_exponent(x), want, "zoom_exponent({x})");
        }
    }

    #[test]
    fn thinning_keeps_the_ends() {
        let idx = thinned(20001);
        assert!(idx.len() <= MAX_PLOT_POINTS + 1);
        assert_eq!(idx[0], 0);
        assert_eq!(*idx.last().unwrap(), 20000);
        assert_eq!(thinned(10), (0..10).collect::<Vec<_>>());
    }
}
