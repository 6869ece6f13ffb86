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

/// Spectral norm (largest singular value); 0 for empty matrices, NaN if an entry is NaN, `+inf`
/// if an entry is infinite.
///
/// Large matrices use `faer`'s singular values (bidiagonal divide and conquer, much faster than
/// `nalgebra`'s SVD at n ~ 1000); if that fails to converge, `nalgebra`'s SVD is the fallback.
pub fn spectral_norm(m: &Mat) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    if !is_finite(m) {
        // nalgebra's SVD panics ("Singular value was NaN") or never returns on NaN/inf entries.
        return if m.iter().any(|x| x.is_nan()) {
            f64::NAN
        } else {
            f64::INFINITY
        };
    }
    if m.nrows().min(m.ncols()) > FAER_THRESHOLD
        && let Ok(sv) = as_faer(m).singular_values()
    {
        return sv.iter().cloned().fold(0.0, f64::max);
    }
    // nalgebra's `svd()` iterates without a cap: capped, with faer as the fallback.
    let cap = 100 * m.nrows().max(m.ncols()).max(10);
    match m.clone().try_svd(false, false, f64::EPSILON, cap) {
        Some(svd) => svd.singular_values.iter().cloned().fold(0.0, f64::max),
        None => as_faer(m)
            .singular_values()
            .map_or(f64::NAN, |sv| sv.iter().cloned().fold(0.0, f64::max)),
    }
}

/// `tr(A B) = sum_ij A_ij B_ji` in `O(n m)` flops, without forming the product (an `n x n`
/// product for one trace costs `2n^3`: at n = 1000 the metrics of one gain spent 0.9 s in them).
///
/// ```
/// use advobs::linalg::dense::trace_product;
/// let a = nalgebra::dmatrix![1.0, 2.0; 3.0, 4.0];
/// let b = nalgebra::dmatrix![5.0, 6.0; 7.0, 8.0];
/// assert_eq!(trace_product(&a, &b), (&a * &b).trace());
/// ```
///
/// # Panics
/// If the shapes do not match (`A` is `n x m` and `B` is `m x n`), as the product would.
pub fn trace_product(a: &Mat, b: &Mat) -> f64 {
    assert!(
        a.nrows() == b.ncols() && a.ncols() == b.nrows(),
        "trace_product: {}x{} times {}x{}",
        a.nrows(),
        a.ncols(),
        b.nrows(),
        b.ncols()
    );
    // Column j of A against row j of B.
    (0..a.ncols())
        .map(|j| {
            a.column(j)
                .iter()
                .enumerate()
                .map(|(i, &x)| x * b[(j, i)])
                .sum::<f64>()
        })
        .sum()
}

/// Frobenius norm without underflow or overflow: `s ||m / s||_F` with `s = max |m_ij|`
/// (`nalgebra`'s `norm()` squares the entries, so entries below ~1e-154 count as 0 and entries
/// above ~1e154 overflow). NaN for a NaN entry, `+inf` for an infinite one.
pub fn frobenius_norm(m: &Mat) -> f64 {
    let s = m.iter().fold(0.0f64, |acc, v| {
        if v.is_nan() {
            f64::NAN
        } else {
            acc.max(v.abs())
        }
    });
    if s == 0.0 || !s.is_finite() {
        return s;
    }
    s * (m / s).norm()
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
        from_faer(lu_inverse(as_faer(m))?.0.as_ref())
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

/// Zero-copy mutable `faer` view of a matrix.
pub(crate) fn as_faer_mut(m: &mut Mat) -> faer::MatMut<'_, f64> {
    let (r, c) = (m.nrows(), m.ncols());
    faer::MatMut::from_column_major_slice_mut(m.as_mut_slice(), r, c)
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

/// Order below which `faer` kernels run sequentially: on small operands rayon's task overhead,
/// and contention on a busy 2-core machine, cost more than the parallel speed-up (measured 3x on
/// a 100 x 100 sign iteration).
pub const PAR_MIN_N: usize = 192;

/// Parallelism for a `faer` kernel on operands of order `n` (see [`PAR_MIN_N`]).
pub fn par_for(n: usize) -> faer::Par {
    if n < PAR_MIN_N {
        faer::Par::Seq
    } else {
        faer::get_global_parallelism()
    }
}

/// Inverse of a square matrix by `faer`'s LU with partial pivoting, with `log|det|`; `None` when
/// a pivot is zero or the result is not finite.
pub fn lu_inverse(m: faer::MatRef<'_, f64>) -> Option<(faer::Mat<f64>, f64)> {
    use faer::linalg::lu::partial_pivoting::{factor, inverse};
    let n = m.nrows();
    let par = par_for(n);
    let mut lu = m.to_owned();
    let (mut fwd, mut bwd) = (vec![0usize; n], vec![0usize; n]);
    let mut mem = faer::dyn_stack::MemBuffer::new(
        factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default())
            .or(inverse::inverse_scratch::<usize, f64>(n, par)),
    );
    let stack = faer::dyn_stack::MemStack::new(&mut mem);
    let (_, perm) = factor::lu_in_place(
        lu.as_mut(),
        &mut fwd,
        &mut bwd,
        par,
        stack,
        Default::default(),
    );
    let mut logdet = 0.0;
    for i in 0..n {
        let d = lu[(i, i)].abs();
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        logdet += d.ln();
    }
    let mut out = faer::Mat::<f64>::zeros(n, n);
    inverse::inverse(out.as_mut(), lu.as_ref(), lu.as_ref(), perm, par, stack);
    let finite = (0..n).all(|j| out.col_as_slice(j).iter().all(|v| v.is_finite()));
    finite.then_some((out, logdet))
}

#[cfg(test)]
mod frobenius_tests {
    use super::*;

    /// The safe norm agrees with the closed form where nalgebra's underflows or overflows.
    #[test]
    fn frobenius_norm_without_underflow() {
        for scale in [1e-200, 1e-160, 1.0, 1e160, 1e200] {
            let m = Mat::from_row_slice(2, 2, &[3.0, 0.0, 0.0, -4.0]) * scale;
            let want = 5.0 * scale;
            assert!((frobenius_norm(&m) - want).abs() <= 4.0 * f64::EPSILON * want);
        }
        assert_eq!(frobenius_norm(&Mat::zeros(2, 2)), 0.0);
        assert!(frobenius_norm(&Mat::from_element(1, 1, f64::NAN)).is_nan());
        assert_eq!(
            frobenius_norm(&Mat::from_element(1, 1, f64::INFINITY)),
            f64::INFINITY
        );
    }
}
