//! One home for how numbers, indices and method names are written in tables, figures and
//! reports.

use crate::design::Method;

/// A number compactly: 6 decimals for magnitudes in `[1e-3, 1e5)`, else 4-digit scientific
/// (the CLI's tables).
pub fn num(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else if !v.is_finite() {
        format!("{v}")
    } else if (1e-3..1e5).contains(&v.abs()) {
        format!("{v:.6}")
    } else {
        format!("{v:.4e}")
    }
}

/// `v` to `digits` significant digits, fixed point for magnitudes in `[lo, hi)`, scientific
/// outside; `0` as `"0"`, non-finite as `"—"`.
pub fn sig_in(v: f64, digits: usize, lo: f64, hi: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return "—".into();
    }
    let a = v.abs();
    if !(lo..hi).contains(&a) {
        return format!("{:.*e}", digits.saturating_sub(1), v);
    }
    let mag = a.log10().floor() as i32;
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

/// `v` to `digits` significant digits (fixed point in `[1e-4, 1e7)`): the reproduction report.
pub fn sig(v: f64, digits: usize) -> String {
    sig_in(v, digits, 1e-4, 1e7)
}

/// `v` to 3 significant digits (fixed point in `[1e-3, 1e5)`): the simulation tables.
pub fn sig3(v: f64) -> String {
    sig_in(v, 3, 1e-3, 1e5)
}

/// `i` as Unicode subscript digits, e.g. `12 -> "₁₂"`.
pub fn subscript(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| {
            c.to_digit(10)
                .and_then(|d| char::from_u32(0x2080 + d))
                .unwrap_or(c)
        })
        .collect()
}

/// `k` as Unicode superscript, e.g. `-3 -> "⁻³"`.
pub fn superscript(k: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if k < 0 {
        s.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        if let Some(d) = c.to_digit(10) {
            s.push(DIGITS[d as usize]);
        }
    }
    s
}

/// A matrix on one line with `decimals` decimals, e.g. `[[-0.4472, 0.3095], [-0.4472, -0.6905]]`.
pub fn matrix_inline(m: &crate::Mat, decimals: usize) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            let cells: Vec<String> = (0..m.ncols())
                .map(|j| format!("{:.decimals$}", m[(i, j)]))
                .collect();
            format!("[{}]", cells.join(", "))
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

/// A method's name in figure legends and report prose.
pub fn method_label(m: Method) -> &'static str {
    match m {
        Method::Dual => "dual method",
        Method::Sdp => "Algorithm 1, SDP",
        Method::Ccp => "Algorithm 2, CCP",
        Method::Gradient => "gradient method",
        Method::DualLowRank => "dual method, low-rank",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(0.805505716, 4), "0.8055");
        assert_eq!(sig(20003.9, 6), "20003.9");
        assert_eq!(sig(3.3843e-4, 3), "0.000338");
        assert_eq!(sig(2.5e-5, 2), "2.5e-5");
        assert_eq!(sig3(0.00453), "0.00453");
        assert_eq!(sig3(2.5e-5), "2.50e-5");
        assert_eq!(sig3(f64::NAN), "—");
        assert_eq!(num(0.860917), "0.860917");
        assert_eq!(num(2.2204e-16), "2.2204e-16");
        assert_eq!(subscript(12), "₁₂");
        assert_eq!(superscript(-3), "⁻³");
        let m = crate::Mat::from_row_slice(2, 2, &[-0.44721, 0.30949, -0.4472, -0.69051]);
        assert_eq!(
            matrix_inline(&m, 4),
            "[[-0.4472, 0.3095], [-0.4472, -0.6905]]"
        );
    }
}
