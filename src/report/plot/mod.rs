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
//!
//! Files: `model.rs` (the figure description: [`Figure`], [`Panel`], [`Series`], styles),
//! `axis.rs` (axis ranges, tick values and tick labels) and `render.rs` (drawing with plotters
//! and writing SVG/PNG).

mod axis;
mod model;
mod render;

pub use axis::{Log10Axis, linear_ticks, snap_to_zero, tick_label};
pub use model::{
    Figure, LegendPosition, Line, Marker, PALETTE, Panel, Placement, Rgb, Series, VLine,
};
pub use render::{
    register_fonts, to_rgb_pixels, to_svg_string, write_png, write_svg, write_svg_and_png,
};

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
