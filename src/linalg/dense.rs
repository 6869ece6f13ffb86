//! Small dense helpers: norms, symmetrisation, inverses, conversions.

use crate::Mat;

/// Size above which inverses are computed by `faer` (blocked, parallel) instead of `nalgebra`.
const FAER_THRESHOLD: usize = 48;

/// `true` when every entry is finite.
pub fn is_finite(m: &Mat) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// `(M + M') / 2`.
pub fn symmetrize(m: &Mat) -> Mat {
    (m + m.transpose()) * 0.5
}

/// Spectral norm (largest singular value); 0 for empty matrices.
///
/// Large matrices use `faer`'s singular values (bidiagonal divide and conquer, much faster than
/// `nalgebra`'s SVD at n ~ 1000); if that fails to converge, `nalgebra`'s SVD is the fallback.
pub fn spectral_norm(m: &Mat) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    if m.nrows().min(m.ncols()) > FAER_THRESHOLD
        && let Ok(sv) = as_faer(m).singular_values()
    {
        return sv.iter().cloned().fold(0.0, f64::max);
    }
    let svd = m.clone().svd(false, false);
    svd.singular_values.iter().cloned().fold(0.0, f64::max)
}

/// `||a - b||_F / max(||b||_F, tiny)`.
pub fn rel_diff(a: &Mat, b: &Mat) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

/// Rows of `m` as nested vectors (the JSON convention: matrices are lists of rows).
pub fn to_rows(m: &Mat) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Build a matrix from rows; `None` if ragged.
pub fn from_rows(rows: &[Vec<f64>]) -> Option<Mat> {
    let n = rows.len();
    let m = rows.first().map_or(0, |r| r.len());
    if rows.iter().any(|r| r.len() != m) {
        return None;
    }
    Some(Mat::from_fn(n, m, |i, j| rows[i][j]))
}

/// Inverse by LU with partial pivoting; `None` when singular or the result is not finite.
///
/// Large matrices go through `faer`'s blocked LU (several times faster than `nalgebra` at n = 1000).
pub fn inverse(m: &Mat) -> Option<Mat> {
    let n = m.nrows();
    if n != m.ncols() {
        return None;
    }
    let inv = if n > FAER_THRESHOLD {
        use faer::linalg::solvers::DenseSolveCore;
        from_faer(as_faer(m).partial_piv_lu().inverse().as_ref())
    } else {
        m.clone().try_inverse()?
    };
    if is_finite(&inv) { Some(inv) } else { None }
}

/// Matrix product through `faer` for large operands, `nalgebra` otherwise.
pub fn matmul(a: &Mat, b: &Mat) -> Mat {
    let (n, k, m) = (a.nrows(), a.ncols(), b.ncols());
    if n.min(k).min(m) > FAER_THRESHOLD * 2 {
        from_faer((as_faer(a) * as_faer(b)).as_ref())
    } else {
        a * b
    }
}

/// `serde` helper: serialise a matrix as a list of rows.
pub fn serialize_rows<S: serde::Serializer>(m: &Mat, s: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&to_rows(m), s)
}

/// Zero-copy `faer` view of a matrix (both libraries store columns contiguously).
pub fn as_faer(m: &Mat) -> faer::MatRef<'_, f64> {
    faer::MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

/// Copy a `faer` matrix (any strides) into a [`Mat`].
pub fn from_faer(m: faer::MatRef<'_, f64>) -> Mat {
    Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// Copy the strictly lower triangle of a square `faer` matrix onto the upper one, in tiles (a
/// plain transpose loop strides through memory).
pub fn mirror_lower(s: &mut faer::Mat<f64>) {
    const TILE: usize = 64;
    let nn = s.nrows();
    for jb in (0..nn).step_by(TILE) {
        for ib in (jb..nn).step_by(TILE) {
            for j in jb..(jb + TILE).min(nn) {
                for i in ib.max(j + 1)..(ib + TILE).min(nn) {
                    s[(j, i)] = s[(i, j)];
                }
            }
        }
    }
}
