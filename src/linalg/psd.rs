//! Symmetric positive (semi)definite helpers.
//!
//! Large matrices go through `faer` (blocked tridiagonal reduction / blocked Cholesky), small ones
//! through `nalgebra`; the results are the same to rounding.

use super::dense::{as_faer, from_faer};
use crate::Mat;

/// Order above which `faer` kernels are used.
const FAER_MIN_N: usize = 64;

/// Symmetric PSD square root `M^{1/2}` (eigenvalues below zero, from rounding, are clipped to 0).
/// All NaN if `m` has a NaN or infinite entry, or if the eigenvalue iteration does not converge.
pub fn sym_sqrt(m: &Mat) -> Mat {
    if m.is_empty() {
        return m.clone();
    }
    let s = super::symmetrize(m);
    if s.nrows() >= FAER_MIN_N
        && let Ok(e) = as_faer(&s).self_adjoint_eigen(faer::Side::Lower)
    {
        let u = e.U();
        let d = e.S().column_vector();
        let mut ud = u.to_owned();
        for j in 0..ud.ncols() {
            let w = d[j].max(0.0).sqrt();
            for i in 0..ud.nrows() {
                ud[(i, j)] *= w;
            }
        }
        return super::symmetrize(&from_faer((&ud * u.transpose()).as_ref()));
    }
    // nalgebra's `symmetric_eigen()` iterates without a cap; NaN/inf entries have no root.
    let n = s.nrows();
    let e = if super::is_finite(&s) {
        s.try_symmetric_eigen(f64::EPSILON, 100 * n.max(10))
    } else {
        None
    };
    let Some(e) = e else {
        return Mat::from_element(n, n, f64::NAN);
    };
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
    let s = super::symmetrize(m);
    let inv = if s.nrows() >= FAER_MIN_N {
        use faer::linalg::solvers::DenseSolveCore;
        let llt = as_faer(&s).llt(faer::Side::Lower).ok()?;
        from_faer(llt.inverse().as_ref())
    } else {
        nalgebra::Cholesky::new(s)?.inverse()
    };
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Both kernels (`nalgebra` below FAER_MIN_N, `faer` above) give a square root and an inverse.
    #[test]
    fn sqrt_and_inverse_both_sizes() {
        for n in [5, FAER_MIN_N + 3] {
            let b = Mat::from_fn(n, n, |i, j| ((i * 31 + j * 17) % 13) as f64 / 13.0 - 0.5);
            let m = &b * b.transpose() + Mat::identity(n, n);
            let r = sym_sqrt(&m);
            assert!((&r * &r - &m).norm() < 1e-12 * m.norm(), "n = {n}");
            let mi = spd_inverse(&m).unwrap();
            assert!((&mi * &m - Mat::identity(n, n)).norm() < 1e-12, "n = {n}");
            assert!(spd_inverse(&(-&m)).is_none());
        }
    }
}
