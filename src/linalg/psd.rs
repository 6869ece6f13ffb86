//! Symmetric positive (semi)definite helpers.

use crate::Mat;

/// Symmetric PSD square root `M^{1/2}` (eigenvalues below zero, from rounding, are clipped to 0).
pub fn sym_sqrt(m: &Mat) -> Mat {
    if m.is_empty() {
        return m.clone();
    }
    let e = super::symmetrize(m).symmetric_eigen();
    let d = e.eigenvalues.map(|v| v.max(0.0).sqrt());
    let u = &e.eigenvectors;
    super::symmetrize(&(u * Mat::from_diagonal(&d) * u.transpose()))
}

/// Smallest eigenvalue of the symmetric part of `m` (`+inf` for an empty matrix).
pub fn min_sym_eigenvalue(m: &Mat) -> f64 {
    super::sym_eigenvalues(m)
        .last()
        .cloned()
        .unwrap_or(f64::INFINITY)
}

/// Inverse of a symmetric positive definite matrix by Cholesky; `None` if not positive definite.
pub fn spd_inverse(m: &Mat) -> Option<Mat> {
    let c = nalgebra::Cholesky::new(super::symmetrize(m))?;
    let inv = c.inverse();
    if super::is_finite(&inv) {
        Some(super::symmetrize(&inv))
    } else {
        None
    }
}

/// Relative asymmetry `||M - M'||_F / ||M||_F` (0 for a zero matrix).
pub fn asymmetry(m: &Mat) -> f64 {
    let n = m.norm();
    if n == 0.0 {
        0.0
    } else {
        (m - m.transpose()).norm() / n
    }
}
