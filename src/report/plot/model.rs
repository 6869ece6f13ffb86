//! The figure description: a [`Figure`] of [`Panel`]s holding [`Series`] and [`VLine`]s, with
//! their styles. Plain data; `render.rs` draws it.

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

    /// Add several series, in order.
    pub fn with_all(mut self, series: impl IntoIterator<Item = Series>) -> Panel {
        self.series.extend(series);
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

/// Height of the figure title band, in pixels.
const TITLE_HEIGHT: u32 = 40;
