//! Dense kernels on tall `n x k` blocks (faer): orthonormal bases, column compression, and
//! norms of low-rank symmetric matrices `U M U'` without forming them.

use crate::Mat;
use faer::{MatRef, c64};

/// Copy a `nalgebra` matrix into a `faer` one.
pub fn to_faer(m: &Mat) -> faer::Mat<f64> {
    crate::linalg::dense::as_faer(m).to_owned()
}

/// Copy a `faer` matrix into a `nalgebra` one.
pub fn to_mat(m: MatRef<'_, f64>) -> Mat {
    crate::linalg::dense::from_faer(m)
}

/// `[X1, X2, ...]` (all with the same number of rows).
pub fn hcat(blocks: &[MatRef<'_, f64>], nrows: usize) -> faer::Mat<f64> {
    let k: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = faer::Mat::<f64>::zeros(nrows, k);
    let mut at = 0;
    for b in blocks {
        out.as_mut().subcols_mut(at, b.ncols()).copy_from(b);
        at += b.ncols();
    }
    out
}

/// The `R` factor of a thin QR of `u` (`k x k`, `k = ncols`; Householder, so `R'R = U'U`
/// to working precision without squaring the condition number).
pub fn qr_r(u: MatRef<'_, f64>) -> faer::Mat<f64> {
    if u.ncols() == 0 || u.nrows() == 0 {
        return faer::Mat::zeros(0, u.ncols());
    }
    let qr = u.qr();
    qr.thin_R().to_owned()
}

/// An orthonormal basis of the range of `x` (columns whose pivot falls below `1e-12` of the
/// largest are dropped), by QR with column pivoting.
pub fn orth(x: MatRef<'_, f64>) -> faer::Mat<f64> {
    let k = x.ncols().min(x.nrows());
    if k == 0 {
        return faer::Mat::zeros(x.nrows(), 0);
    }
    let qr = x.col_piv_qr();
    let r = qr.thin_R();
    let d0 = r[(0, 0)].abs();
    if !(d0 > 0.0) || !d0.is_finite() {
        return faer::Mat::zeros(x.nrows(), 0);
    }
    let rank = (0..k).take_while(|&i| r[(i, i)].abs() > 1e-12 * d0).count();
    let q = qr.compute_thin_Q();
    q.subcols(0, rank).to_owned()
}

/// Largest absolute eigenvalue of a small symmetric matrix (its spectral norm); NaN if it
/// cannot be computed.
pub fn sym_norm2(m: MatRef<'_, f64>) -> f64 {
    if m.nrows() == 0 {
        return 0.0;
    }
    let s = faer::Mat::<f64>::from_fn(m.nrows(), m.ncols(), |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    match s.self_adjoint_eigenvalues(faer::Side::Lower) {
        Ok(ev) => ev.iter().fold(0.0f64, |a, &v| a.max(v.abs())),
        Err(_) => f64::NAN,
    }
}

/// `||W'W||_2 = sigma_max(W)^2`.
pub fn gram_norm2(w: MatRef<'_, f64>) -> f64 {
    if w.ncols() == 0 {
        return 0.0;
    }
    sym_norm2((w.transpose() * w).as_ref())
}

/// `||U M U'||_2` for a tall `U` (`n x k`) and a symmetric `k x k` `M`, from the `R` factor
/// of `U = QR`: `||U M U'||_2 = ||R M R'||_2`.
pub fn lowrank_sym_norm(u: MatRef<'_, f64>, m: MatRef<'_, f64>) -> f64 {
    if u.ncols() == 0 {
        return 0.0;
    }
    let r = qr_r(u);
    let k = r.nrows();
    // R is k x ncols when nrows < ncols (wide U): still R M R' is the compressed form.
    let rm = &r * m;
    let core = &rm * r.transpose();
    debug_assert_eq!(core.nrows(), k);
    sym_norm2(core.as_ref())
}

/// Compress `Z` (`n x r`) to `Z_c` with `Z_c Z_c' ~ Z Z'`: thin QR `Z = Q T`, SVD `T = U S V'`,
/// keep the singular values with `s_i^2 > tol * s_1^2`; `Z_c = Q U_k S_k`. The dropped part has
/// `||Z Z' - Z_c Z_c'||_2 <= tol * ||Z Z'||_2`.
pub fn compress(z: MatRef<'_, f64>, tol: f64) -> faer::Mat<f64> {
    let (n, r) = (z.nrows(), z.ncols());
    if r == 0 || n == 0 {
        return faer::Mat::zeros(n, 0);
    }
    let qr = z.qr();
    let t = qr.thin_R().to_owned();
    let Ok(svd) = t.thin_svd() else {
        return z.to_owned();
    };
    let s = svd.S().column_vector();
    let s1 = s[0];
    if !(s1 > 0.0) {
        return faer::Mat::zeros(n, 0);
    }
    let keep = (0..s.nrows())
        .take_while(|&i| s[i] * s[i] > tol * s1 * s1)
        .count();
    let q = qr.compute_thin_Q();
    let mut us = svd.U().subcols(0, keep).to_owned();
    for j in 0..keep {
        let sj = s[j];
        us.col_mut(j).iter_mut().for_each(|v| *v *= sj);
    }
    &q * &us
}

/// Eigenvalues of a small real matrix (empty on failure).
pub fn eigenvalues(m: MatRef<'_, f64>) -> Vec<c64> {
    if m.nrows() == 0 {
        return Vec::new();
    }
    m.eigenvalues().unwrap_or_default()
}

/// `true` when every entry of a `faer` matrix is finite.
pub fn all_finite(m: MatRef<'_, f64>) -> bool {
    m.col_iter().all(|c| c.iter().all(|v| v.is_finite()))
}

/// Check a `nalgebra` matrix for shape `rows x cols` (`None`: any) and finite entries.
pub fn check_matrix(
    m: &Mat,
    what: &str,
    rows: Option<usize>,
    cols: Option<usize>,
) -> Result<(), super::LowRankError> {
    let bad_rows = rows.is_some_and(|r| r != m.nrows());
    let bad_cols = cols.is_some_and(|c| c != m.ncols());
    if bad_rows || bad_cols {
        let show = |x: Option<usize>| x.map_or("any".to_string(), |v| v.to_string());
        return Err(super::LowRankError::Dimension {
            what: what.to_string(),
            expected: format!("{}x{}", show(rows), show(cols)),
            got: format!("{}x{}", m.nrows(), m.ncols()),
        });
    }
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(super::LowRankError::NonFinite {
                    what: what.to_string(),
                    row: i + 1,
                    col: j + 1,
                });
            }
        }
    }
    Ok(())
}
