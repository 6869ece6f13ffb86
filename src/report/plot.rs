//! A small generic line-plot API over `plotters`: a [`Figure`] is a grid of [`Panel`]s, each with
//! linear or logarithmic axes, [`Series`] (lines, dashed lines, markers) with a legend, and
//! optional vertical reference lines; rendered to SVG ([`to_svg_string`], [`write_svg`]) and PNG
//! ([`write_png`]).
//!
//! Text is drawn with DejaVu Sans embedded in the binary (the `dejavu` crate; Bitstream Vera
//! licence) through plotters' pure-Rust `ab_glyph` font path, so PNGs render their labels on a
//! machine without any system fonts (no fontconfig, no font-kit). SVGs name the `sans-serif`
//! family and leave glyphs to the viewer.
//!
//! Points that cannot be drawn (non-finite, or non-positive on a log axis) break a line into
//! separate segments; they are never silently joined across.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Errors of the plotting layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The backend failed to draw or to write the file.
    #[error("plotting failed: {0}")]
    Backend(String),
    /// The figure description is unusable.
    #[error("invalid figure: {0}")]
    Invalid(String),
}

/// An RGB colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

/// The default colour cycle (colour-blind friendly, Okabe–Ito).
pub const PALETTE: [Rgb; 8] = [
    Rgb(0, 114, 178),
    Rgb(213, 94, 0),
    Rgb(0, 158, 115),
    Rgb(204, 121, 167),
    Rgb(230, 159, 0),
    Rgb(86, 180, 233),
    Rgb(120, 120, 120),
    Rgb(0, 0, 0),
];

/// A line style.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    /// No line (markers only).
    None,
    /// A solid line.
    Solid,
    /// A dashed line.
    Dashed,
    /// A dotted line.
    Dotted,
}

/// A marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// No marker.
    None,
    /// A filled circle.
    Circle,
    /// An open circle.
    OpenCircle,
    /// A filled square.
    Square,
    /// A filled triangle.
    Triangle,
    /// A cross (×).
    Cross,
}

/// Where a series' points are placed vertically.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// At their `(x, y)` values.
    Data,
    /// At their `x` values, along the bottom edge of the panel (a "rug"; `y` is ignored): marks
    /// events such as failed points that have no `y` value.
    Bottom,
}

/// One data series.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (empty: not shown in the legend).
    pub label: String,
    /// The points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub line: Line,
    /// Marker shape.
    pub marker: Marker,
    /// Colour (`None`: the next one of [`PALETTE`]).
    pub color: Option<Rgb>,
    /// Line width in pixels.
    pub width: u32,
    /// Vertical placement.
    pub placement: Placement,
}

impl Series {
    /// A solid line without markers.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            line: Line::Solid,
            marker: Marker::None,
            color: None,
            width: 2,
            placement: Placement::Data,
        }
    }

    /// Markers only.
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>, marker: Marker) -> Series {
        Series {
            line: Line::None,
            marker,
            ..Series::line(label, points)
        }
    }

    /// Set the line style.
    pub fn with_line(mut self, line: Line) -> Series {
        self.line = line;
        self
    }

    /// Set the marker.
    pub fn with_marker(mut self, marker: Marker) -> Series {
        self.marker = marker;
        self
    }

    /// Set the colour.
    pub fn with_color(mut self, color: Rgb) -> Series {
        self.color = Some(color);
        self
    }

    /// Place the points along the bottom edge (see [`Placement::Bottom`]).
    pub fn at_bottom(mut self) -> Series {
        self.placement = Placement::Bottom;
        self
    }
}

/// A vertical reference line across a panel.
#[derive(Debug, Clone)]
pub struct VLine {
    /// Its `x`.
    pub x: f64,
    /// Legend entry (empty: none).
    pub label: String,
    /// Colour.
    pub color: Rgb,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPosition {
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
}

/// One panel: axes, series, reference lines.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// Fixed x range (`None`: from the data).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (`None`: from the data).
    pub y_range: Option<(f64, f64)>,
    /// The series, drawn in order.
    pub series: Vec<Series>,
    /// Vertical reference lines.
    pub vlines: Vec<VLine>,
    /// Legend position.
    pub legend: LegendPosition,
    /// Extra room above the data, as a fraction of the y axis' span (on the log scale for a
    /// log axis), e.g. to keep a legend clear of the data; ignored with a fixed `y_range`.
    pub headroom: f64,
}

impl Panel {
    /// An empty panel with linear axes.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Panel {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_log: false,
            y_log: false,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            vlines: Vec::new(),
            legend: LegendPosition::UpperRight,
            headroom: 0.0,
        }
    }

    /// Set the axis scales.
    pub fn log_axes(mut self, x_log: bool, y_log: bool) -> Panel {
        self.x_log = x_log;
        self.y_log = y_log;
        self
    }

    /// Add a series.
    pub fn with_series(mut self, s: Series) -> Panel {
        self.series.push(s);
        self
    }

    /// Set the legend position.
    pub fn with_legend(mut self, pos: LegendPosition) -> Panel {
        self.legend = pos;
        self
    }

    /// Set the headroom above the data (see [`Panel::headroom`]).
    pub fn with_headroom(mut self, fraction: f64) -> Panel {
        self.headroom = fraction;
        self
    }
}

/// A figure: panels on a grid of `columns` columns, each `panel_size` pixels.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Optional title over the whole figure.
    pub title: Option<String>,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Number of columns of the grid (at least 1).
    pub columns: usize,
    /// Size of one panel in pixels `(width, height)`.
    pub panel_size: (u32, u32),
}

impl Figure {
    /// A figure of `panels` side by side, 640 x 480 pixels each.
    pub fn row(title: Option<String>, panels: Vec<Panel>) -> Figure {
        let columns = panels.len().max(1);
        Figure {
            title,
            panels,
            columns,
            panel_size: (640, 480),
        }
    }

    /// Total size in pixels.
    pub fn size(&self) -> (u32, u32) {
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let title = if self.title.is_some() {
            TITLE_HEIGHT
        } else {
            0
        };
        (
            self.panel_size.0 * cols as u32,
            self.panel_size.1 * rows as u32 + title,
        )
    }
}

const TITLE_HEIGHT: u32 = 40;

/// A point in backend (pixel) coordinates.
type Px = (i32, i32);
const FONT: &str = "sans-serif";

/// Register the embedded font with plotters (once per process).
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font shipped by the `dejavu` crate; a failure would
        // only leave text undrawn, which the PNG checks in the tests would catch.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Format a tick value compactly: decimals for moderate magnitudes, `1e-5` style otherwise.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        // Keep at most 4 significant digits.
        let sig = format!("{:.3e}", v).parse::<f64>().unwrap_or(v);
        let t = format!("{sig:.6}");
        let t = t.trim_end_matches('0').trim_end_matches('.').to_string();
        if t.len() < s.len() { t } else { s.to_string() }
    } else {
        let s = format!("{v:.2e}");
        // 1.00e-5 -> 1e-5, 2.50e3 -> 2.5e3
        match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn drawable(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// Data range of one axis over all series (and vlines for x), padded.
fn axis_range(values: &[f64], log: bool) -> (f64, f64) {
    let vals: Vec<f64> = values
        .iter()
        .copied()
        .filter(|v| drawable(*v, log))
        .collect();
    if vals.is_empty() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if log {
        let (l, h) = (lo.log10(), hi.log10());
        let (l, h) = if h - l < 1e-12 {
            (l - 0.5, h + 0.5)
        } else {
            let pad = 0.05 * (h - l);
            (l - pad, h + pad)
        };
        (10f64.powf(l), 10f64.powf(h))
    } else if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

/// Split points into drawable runs.
fn segments(points: &[(f64, f64)], x_log: bool, y_log: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        if drawable(x, x_log) && drawable(y, y_log) {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn be<E: std::fmt::Debug>(e: E) -> PlotError {
    PlotError::Backend(format!("{e:?}"))
}

/// The legend glyph of a series: a closure from the legend's anchor (pixels) to a composed
/// element. All variants have the same type (unused parts are transparent), because plotters'
/// type-erased elements would force `'static` backends.
macro_rules! legend_glyph {
    ($line:expr, $marker:expr, $color:expr, $width:expr) => {{
        let (line, marker, color, width): (Line, Marker, RGBColor, u32) =
            ($line, $marker, $color, $width);
        move |(x, y): Px| {
            let on: ShapeStyle = color.stroke_width(width);
            let off: ShapeStyle = TRANSPARENT.into();
            let (p1, p2, p3): (Vec<Px>, Vec<Px>, Vec<Px>) = match line {
                Line::None => (vec![], vec![], vec![]),
                Line::Solid => (vec![(0, 0), (24, 0)], vec![], vec![]),
                Line::Dashed => (
                    vec![(0, 0), (7, 0)],
                    vec![(12, 0), (19, 0)],
                    vec![(24, 0), (24, 0)],
                ),
                Line::Dotted => (
                    vec![(0, 0), (3, 0)],
                    vec![(10, 0), (13, 0)],
                    vec![(20, 0), (23, 0)],
                ),
            };
            let pick = |m: Marker| marker == m;
            let circle_style: ShapeStyle = match marker {
                Marker::Circle => color.filled(),
                Marker::OpenCircle => color.stroke_width(2),
                _ => off,
            };
            EmptyElement::at((x, y))
                + PathElement::new(p1, on)
                + PathElement::new(p2, on)
                + PathElement::new(p3, on)
                + Circle::new((12, 0), 5, circle_style)
                + Rectangle::new(
                    [(8, -4), (16, 4)],
                    if pick(Marker::Square) {
                        color.filled()
                    } else {
                        off
                    },
                )
                + TriangleMarker::new(
                    (12, 0),
                    6,
                    if pick(Marker::Triangle) {
                        color.filled()
                    } else {
                        off
                    },
                )
                + Cross::new(
                    (12, 0),
                    6,
                    if pick(Marker::Cross) {
                        color.stroke_width(2)
                    } else {
                        off
                    },
                )
        }
    }};
}

/// A base-10 logarithmic axis with readable ticks: powers of ten, with the mantissas
/// `1, 2, 5` (or `1..9`) when few decades are shown, and plain linear ticks for ranges narrower
/// than a decade (plotters' own log axis labels only the powers of ten).
#[derive(Debug, Clone, Copy)]
pub struct Log10Axis {
    lo: f64,
    hi: f64,
}

impl Log10Axis {
    /// The axis over `[lo, hi]` (`0 < lo < hi`).
    pub fn new(lo: f64, hi: f64) -> Log10Axis {
        Log10Axis { lo, hi }
    }

    /// Tick values in `[lo, hi]`, at most `max` of them (at least two when possible).
    pub fn ticks(&self, max: usize) -> Vec<f64> {
        let (lo, hi) = (self.lo, self.hi);
        let max = max.max(2);
        let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        let within = |v: f64| v >= lo * (1.0 - 1e-12) && v <= hi * (1.0 + 1e-12);
        let with_mantissas = |ms: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            for e in e0..=e1 {
                for m in ms {
                    let v = m * 10f64.powi(e);
                    if within(v) {
                        out.push(v);
                    }
                }
            }
            out
        };
        let sets: [&[f64]; 4] = [
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
            &[1.0, 2.0, 3.0, 5.0],
            &[1.0, 2.0, 5.0],
            &[1.0],
        ];
        for ms in sets {
            let t = with_mantissas(ms);
            if t.len() <= max {
                if t.len() >= 2 {
                    return t;
                }
                // Too narrow for mantissa ticks: linear ticks inside the range.
                return linear_ticks(lo, hi, max.min(6));
            }
        }
        // Many decades: every k-th power of ten.
        let decades = (e1 - e0).max(1) as usize;
        let k = decades.div_ceil(max.max(1)).max(1) as i32;
        let start = e0 + (k - e0.rem_euclid(k)) % k;
        (start..=e1)
            .step_by(k as usize)
            .map(|e| 10f64.powi(e))
            .filter(|v| within(*v))
            .collect()
    }
}

/// "Nice" linear ticks (steps of 1, 2 or 5 times a power of ten) in `[lo, hi]`.
pub fn linear_ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    let span = hi - lo;
    if span.is_nan() || span <= 0.0 {
        return vec![lo];
    }
    let raw = span / max.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| span / s <= max as f64)
        .unwrap_or(10.0 * p);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|i| snap_to_zero(i as f64 * step, step))
        .collect()
}

/// `v`, or exactly 0 when `|v|` is within `1e-9 * spacing` of zero: tick generators that step
/// from an arbitrary start (plotters' own linear axes) land on `3.47e-18` instead of 0.
pub fn snap_to_zero(v: f64, spacing: f64) -> f64 {
    if v.abs() <= 1e-9 * spacing.abs() {
        0.0
    } else {
        v
    }
}

/// Spacing bound used to snap a linear axis' ticks to zero: the axis span over the largest
/// number of labels requested (8), divided by 10 so it never exceeds the true tick spacing.
fn snap_spacing(range: (f64, f64), log: bool) -> f64 {
    if log {
        0.0
    } else {
        (range.1 - range.0).abs() / 80.0
    }
}

impl Ranged for Log10Axis {
    type FormatOption = plotters::coord::ranged1d::NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (l, h) = (self.lo.log10(), self.hi.log10());
        let v = if *value > 0.0 {
            value.log10()
        } else {
            l - 1e3 * (h - l)
        };
        let t = (v - l) / (h - l);
        let px = f64::from(limit.0) + t * f64::from(limit.1 - limit.0);
        px.clamp(-1e7, 1e7).round() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        self.ticks(hint.max_num_points())
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Log10Axis {
    fn format(value: &f64) -> String {
        tick_label(*value)
    }
}

fn log_coord(r: (f64, f64)) -> Log10Axis {
    Log10Axis::new(r.0, r.1)
}

fn lin_coord(r: (f64, f64)) -> RangedCoordf64 {
    (r.0..r.1).into()
}

/// Resolved ranges of a panel.
fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut xs: Vec<f64> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .collect();
    xs.extend(panel.vlines.iter().map(|v| v.x));
    let ys: Vec<f64> = panel
        .series
        .iter()
        .filter(|s| s.placement == Placement::Data)
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .collect();
    let xr = panel
        .x_range
        .unwrap_or_else(|| axis_range(&xs, panel.x_log));
    let yr = panel.y_range.unwrap_or_else(|| {
        let (lo, hi) = axis_range(&ys, panel.y_log);
        let h = panel.headroom.max(0.0);
        if panel.y_log {
            (lo, hi * (hi / lo).powf(h))
        } else {
            (lo, hi + h * (hi - lo))
        }
    });
    (xr, yr)
}

fn draw_panel_on<'a, DB, X, Y>(
    area: &'a DrawingArea<DB, Shift>,
    panel: &Panel,
    x: X,
    y: Y,
    (xr, yr): ((f64, f64), (f64, f64)),
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 20).into_font().style(FontStyle::Bold))
        .margin(12)
        .margin_right(24)
        .x_label_area_size(52)
        .y_label_area_size(78)
        .build_cartesian_2d(x, y)
        .map_err(be)?;
    let (x_snap, y_snap) = (snap_spacing(xr, panel.x_log), snap_spacing(yr, panel.y_log));
    let x_fmt = |v: &f64| tick_label(snap_to_zero(*v, x_snap));
    let y_fmt = |v: &f64| tick_label(snap_to_zero(*v, y_snap));
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .x_labels(8)
        .y_labels(8)
        .light_line_style(RGBColor(0, 0, 0).mix(0.05))
        .bold_line_style(RGBColor(0, 0, 0).mix(0.15))
        .draw()
        .map_err(be)?;

    // Height of the bottom "rug" in data coordinates.
    let rug_y = if panel.y_log {
        yr.0 * (yr.1 / yr.0).powf(0.03)
    } else {
        yr.0 + 0.03 * (yr.1 - yr.0)
    };
    let mut any_label = false;
    let mut color_idx = 0usize;
    for s in &panel.series {
        let color = rgb(s.color.unwrap_or_else(|| {
            let c = PALETTE[color_idx % PALETTE.len()];
            color_idx += 1;
            c
        }));
        let pts: Vec<(f64, f64)> = match s.placement {
            Placement::Data => s.points.clone(),
            Placement::Bottom => s.points.iter().map(|p| (p.0, rug_y)).collect(),
        };
        let segs = segments(&pts, panel.x_log, panel.y_log);
        let style = color.stroke_width(s.width);
        // The legend entry goes on the marker series when there is one, else on the first line
        // segment.
        let mut labelled = s.label.is_empty();
        for seg in &segs {
            let anno = match s.line {
                Line::None => None,
                Line::Solid => Some(
                    chart
                        .draw_series(LineSeries::new(seg.iter().copied(), style))
                        .map_err(be)?,
                ),
                Line::Dashed | Line::Dotted => {
                    let (len, gap) = if s.line == Line::Dashed {
                        (8, 5)
                    } else {
                        (2, 4)
                    };
                    Some(
                        chart
                            .draw_series(DashedLineSeries::new(
                                seg.iter().copied(),
                                len,
                                gap,
                                style,
                            ))
                            .map_err(be)?,
                    )
                }
            };
            if let Some(a) = anno
                && !labelled
                && s.marker == Marker::None
            {
                a.label(s.label.as_str())
                    .legend(legend_glyph!(s.line, s.marker, color, s.width));
                labelled = true;
                any_label = true;
            }
        }
        if s.marker != Marker::None {
            let all: Vec<(f64, f64)> = segs.iter().flatten().copied().collect();
            let a = match s.marker {
                Marker::None | Marker::Circle => chart
                    .draw_series(all.into_iter().map(|c| Circle::new(c, 5, color.filled())))
                    .map_err(be)?,
                Marker::OpenCircle => chart
                    .draw_series(
                        all.into_iter()
                            .map(|c| Circle::new(c, 5, color.stroke_width(2))),
                    )
                    .map_err(be)?,
                Marker::Square => chart
                    .draw_series(all.into_iter().map(|c| {
                        EmptyElement::at(c) + Rectangle::new([(-4, -4), (4, 4)], color.filled())
                    }))
                    .map_err(be)?,
                Marker::Triangle => chart
                    .draw_series(
                        all.into_iter()
                            .map(|c| TriangleMarker::new(c, 6, color.filled())),
                    )
                    .map_err(be)?,
                Marker::Cross => chart
                    .draw_series(
                        all.into_iter()
                            .map(|c| Cross::new(c, 6, color.stroke_width(2))),
                    )
                    .map_err(be)?,
            };
            if !labelled && !segs.is_empty() {
                a.label(s.label.as_str())
                    .legend(legend_glyph!(s.line, s.marker, color, s.width));
                labelled = true;
                any_label = true;
            }
        }
        if !labelled {
            // Keep the legend entry even when nothing is drawable (e.g. a bound that is
            // nowhere finite): the reader learns the series exists.
            let a = chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(be)?;
            a.label(format!("{} (no finite points)", s.label))
                .legend(legend_glyph!(s.line, s.marker, color, s.width));
            any_label = true;
        }
    }
    for v in &panel.vlines {
        if !drawable(v.x, panel.x_log) {
            continue;
        }
        let color = rgb(v.color);
        let a = chart
            .draw_series(DashedLineSeries::new(
                vec![(v.x, yr.0), (v.x, yr.1)],
                3,
                4,
                color.stroke_width(2),
            ))
            .map_err(be)?;
        if !v.label.is_empty() {
            a.label(v.label.as_str())
                .legend(legend_glyph!(Line::Dotted, Marker::None, color, 2));
            any_label = true;
        }
    }
    if any_label {
        let pos = match panel.legend {
            LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
            LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
            LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
            LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
        };
        chart
            .configure_series_labels()
            .position(pos)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(0, 0, 0).mix(0.4))
            .draw()
            .map_err(be)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), PlotError> {
    let (xr, yr) = panel_ranges(panel);
    if !(xr.0 < xr.1 && yr.0 < yr.1) {
        return Err(PlotError::Invalid(format!(
            "panel '{}': empty axis range x {xr:?}, y {yr:?}",
            panel.title
        )));
    }
    if (panel.x_log && xr.0 <= 0.0) || (panel.y_log && yr.0 <= 0.0) {
        return Err(PlotError::Invalid(format!(
            "panel '{}': a log axis needs a positive range",
            panel.title
        )));
    }
    match (panel.x_log, panel.y_log) {
        (false, false) => draw_panel_on(area, panel, lin_coord(xr), lin_coord(yr), (xr, yr)),
        (true, false) => draw_panel_on(area, panel, log_coord(xr), lin_coord(yr), (xr, yr)),
        (false, true) => draw_panel_on(area, panel, lin_coord(xr), log_coord(yr), (xr, yr)),
        (true, true) => draw_panel_on(area, panel, log_coord(xr), log_coord(yr), (xr, yr)),
    }
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), PlotError> {
    if fig.panels.is_empty() {
        return Err(PlotError::Invalid(
            "a figure needs at least one panel".into(),
        ));
    }
    root.fill(&WHITE).map_err(be)?;
    let body = match &fig.title {
        Some(t) => {
            // Shrink the title to fit the width (about 0.6 em per character).
            let width = f64::from(fig.size().0);
            let size = (width / (0.6 * t.chars().count().max(1) as f64)).clamp(12.0, 24.0);
            root.titled(t, (FONT, size).into_font().style(FontStyle::Bold))
                .map_err(be)?
        }
        None => root.clone(),
    };
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().div_ceil(cols);
    let areas = body.split_evenly((rows, cols));
    for (panel, area) in fig.panels.iter().zip(areas.iter()) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(be)?;
    Ok(())
}

/// Render a figure as an SVG document.
pub fn to_svg_string(fig: &Figure) -> Result<String, PlotError> {
    register_fonts();
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, fig.size()).into_drawing_area();
        draw_figure(root, fig)?;
    }
    Ok(s)
}

/// Write a figure as SVG to `path`.
pub fn write_svg(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    let s = to_svg_string(fig)?;
    std::fs::write(path, s).map_err(|e| PlotError::Backend(format!("{}: {e}", path.display())))
}

/// Render a figure as RGB pixels (`width * height * 3` bytes, row-major), e.g. for tests.
pub fn to_rgb_pixels(fig: &Figure) -> Result<(Vec<u8>, (u32, u32)), PlotError> {
    register_fonts();
    let (w, h) = fig.size();
    let mut buf = vec![0u8; (w as usize) * (h as usize) * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_figure(root, fig)?;
    }
    Ok((buf, (w, h)))
}

/// Write a figure as PNG to `path`.
pub fn write_png(fig: &Figure, path: &Path) -> Result<(), PlotError> {
    register_fonts();
    let root = BitMapBackend::new(path, fig.size()).into_drawing_area();
    draw_figure(root, fig)
}

/// Write `stem.svg` and `stem.png` (e.g. `out/tradeoff` -> `out/tradeoff.svg`, `out/tradeoff.png`).
pub fn write_svg_and_png(fig: &Figure, stem: &Path) -> Result<(), PlotError> {
    write_svg(fig, &stem.with_extension("svg"))?;
    write_png(fig, &stem.with_extension("png"))
}
