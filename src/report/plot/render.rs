//! Drawing a [`Figure`] with plotters, and the SVG/PNG writers.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

use super::PlotError;
use super::axis::{
    drawable, lin_coord, log_coord, panel_ranges, snap_spacing, snap_to_zero, tick_label,
};
use super::model::{Figure, LegendPosition, Line, Marker, PALETTE, Panel, Placement, Rgb};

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

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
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
            // The style of `m`'s element: `style` when the series uses marker `m`, else hidden.
            let only = |m: Marker, style: ShapeStyle| if marker == m { style } else { off };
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
                + Rectangle::new([(8, -4), (16, 4)], only(Marker::Square, color.filled()))
                + TriangleMarker::new((12, 0), 6, only(Marker::Triangle, color.filled()))
                + Cross::new((12, 0), 6, only(Marker::Cross, color.stroke_width(2)))
        }
    }};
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
