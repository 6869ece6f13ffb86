//! Eigenvalue summaries: symmetric spectra and closed-loop (general) spectra.

use crate::Mat;
use nalgebra::Complex;

/// Eigenvalues of the symmetric part of `m`, in descending order.
pub fn sym_eigenvalues(m: &Mat) -> Vec<f64> {
    if m.is_empty() {
        return Vec::new();
    }
    let s = super::symmetrize(m);
    let mut ev: Vec<f64> = s.symmetric_eigenvalues().iter().cloned().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    ev
}

/// Eigenvalues of a general square matrix as `(re, im)`, sorted by real part, then imaginary part.
///
/// Returns `None` if the QR iteration of the Schur decomposition fails to converge.
pub fn closed_loop_eigenvalues(m: &Mat) -> Option<Vec<(f64, f64)>> {
    if m.is_empty() {
        return Some(Vec::new());
    }
    if !super::is_finite(m) {
        return None;
    }
    let schur = m.clone().try_schur(f64::EPSILON, 0)?;
    let ev = schur.complex_eigenvalues();
    let mut out: Vec<(f64, f64)> = ev.iter().map(|c: &Complex<f64>| (c.re, c.im)).collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Some(out)
}

/// Largest real part of the eigenvalues (the closed-loop stability margin is its negative).
/// `+inf` when the eigenvalues cannot be computed.
pub fn max_real_eigenvalue(m: &Mat) -> f64 {
    match closed_loop_eigenvalues(m) {
        Some(ev) => ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max),
        None => f64::INFINITY,
    }
}
