//! Axes: the data range of a panel, tick values (linear and base-10 logarithmic) and tick
//! labels.

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;

use super::model::{Panel, Placement};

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

pub(super) fn drawable(v: f64, log: bool) -> bool {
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
pub(super) fn snap_spacing(range: (f64, f64), log: bool) -> f64 {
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

pub(super) fn log_coord(r: (f64, f64)) -> Log10Axis {
    Log10Axis::new(r.0, r.1)
}

pub(super) fn lin_coord(r: (f64, f64)) -> RangedCoordf64 {
    (r.0..r.1).into()
}

/// Resolved ranges of a panel.
pub(super) fn panel_ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// `got` and `want` agree entry by entry to a relative `1e-14` (the ticks are products
    /// `i * step` and powers of ten, exact up to one rounding).
    fn assert_ticks(got: &[f64], want: &[f64]) {
        assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g - w).abs() <= 1e-14 * w.abs().max(1.0),
                "{got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn tick_label_is_compact() {
        let cases = [
            (0.0, "0"),
            (-0.0, "0"),
            (1.0, "1"),
            (0.5, "0.5"),
            (-2.0, "-2"),
            (25000.0, "25000"),
            // Rounding noise of a computed tick is dropped.
            (0.1 + 0.2, "0.3"),
            (0.001234, "0.001234"),
            // At most 4 significant digits: 1234.5678 -> 1235.
            (1234.5678, "1235"),
            // Outside [1e-3, 1e5): mantissa with at most 2 decimals, no trailing zeros.
            (1e-5, "1e-5"),
            (2.5e5, "2.5e5"),
            (123456789.0, "1.23e8"),
            (-3e-7, "-3e-7"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ];
        for (x, want) in cases {
            assert_eq!(tick_label(x), want, "tick_label({x})");
        }
    }

    #[test]
    fn log10_ticks_pick_mantissas_by_room() {
        // 1..1000 with room for 10 ticks: the mantissas 1, 2, 5 in each decade (10 values).
        assert_ticks(
            &Log10Axis::new(1.0, 1000.0).ticks(10),
            &[1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0],
        );
        // Room for 13: 1, 2, 3, 5 per decade plus 1000 (13 values).
        assert_ticks(
            &Log10Axis::new(1.0, 1000.0).ticks(13),
            &[
                1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 30.0, 50.0, 100.0, 200.0, 300.0, 500.0, 1000.0,
            ],
        );
        // Room for 4: the powers of ten only.
        assert_ticks(
            &Log10Axis::new(1.0, 1000.0).ticks(4),
            &[1.0, 10.0, 100.0, 1000.0],
        );
        // Within one decade, room for 9: the mantissas 2..9 of 10^-1 (8 values).
        assert_ticks(
            &Log10Axis::new(0.2, 0.9).ticks(9),
            &[0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9],
        );
        // 20 decades, at most 5 ticks: every 4th power of ten, aligned to multiples of 4.
        assert_ticks(
            &Log10Axis::new(1e-10, 1e10).ticks(5),
            &[1e-8, 1e-4, 1.0, 1e4, 1e8],
        );
        // Narrower than any mantissa pair (no 1..9 x 10^k inside): linear ticks, step 0.2.
        assert_ticks(&Log10Axis::new(2.1, 2.9).ticks(10), &[2.2, 2.4, 2.6, 2.8]);
    }

    #[test]
    fn linear_ticks_step_by_1_2_5() {
        // Span 1, at most 5 ticks: step 0.2 (0.1 would give 10).
        assert_ticks(&linear_ticks(0.0, 1.0, 5), &[0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        // Span 2, at most 4: step 0.5.
        assert_ticks(&linear_ticks(-1.0, 1.0, 4), &[-1.0, -0.5, 0.0, 0.5, 1.0]);
        // Span 70, at most 8: step 10 (5 would give 14), from the first multiple inside.
        assert_ticks(
            &linear_ticks(-33.0, 37.0, 8),
            &[-30.0, -20.0, -10.0, 0.0, 10.0, 20.0, 30.0],
        );
        // An empty or NaN span: just `lo`.
        assert_eq!(linear_ticks(3.0, 3.0, 5), vec![3.0]);
        assert_eq!(linear_ticks(3.0, 1.0, 5), vec![3.0]);
        assert_eq!(linear_ticks(f64::NAN, 1.0, 5).len(), 1);
    }

    #[test]
    fn snap_to_zero_only_within_a_billionth_of_the_spacing() {
        assert_eq!(snap_to_zero(3.47e-18, 0.1), 0.0);
        assert_eq!(snap_to_zero(-5e-11, 0.1), 0.0);
        assert_eq!(snap_to_zero(-2e-10, 0.1), -2e-10);
        assert_eq!(snap_to_zero(0.05, 0.1), 0.05);
        assert_eq!(snap_to_zero(1e-12, -0.1), 0.0);
        assert_eq!(snap_to_zero(1e-12, 0.0), 1e-12);
        assert_eq!(snap_to_zero(0.0, 0.0), 0.0);
    }
}
