//! The real Schur form and the quasi-triangular kernels shared by the Bartels–Stewart solvers of
//! the Lyapunov equations (eqs. (3), (5)) and of their discrete twins, the Stein equations.
//!
//! Written by hand: nalgebra and faer expose the Schur form but no solver on it.

use super::LinalgError;
use super::dense::{as_faer, from_faer};
use crate::Mat;

/// A real Schur form `A = U T U'` (`U` orthogonal, `T` quasi-upper-triangular with 1x1 and 2x2
/// diagonal blocks).
#[derive(Debug, Clone)]
pub(crate) struct RealSchur {
    /// The orthogonal factor.
    pub u: Mat,
    /// The quasi-upper-triangular factor.
    pub t: Mat,
}

/// The real Schur form `A = U T U'` by nalgebra's Francis QR; when that does not converge (it
/// fails on Penzl's heat matrix at `n = 144`, whose spectrum is highly degenerate) and `A` is
/// exactly symmetric, by faer's symmetric eigendecomposition (`T` diagonal, a valid real Schur
/// form). A non-symmetric `A` on which nalgebra fails stays an error naming `what`.
pub(crate) fn real_schur(a: &Mat, what: &'static str) -> Result<RealSchur, LinalgError> {
    let n = a.nrows();
    let cap = 100 * n.max(10);
    if let Some(schur) = a.clone().try_schur(f64::EPSILON, cap) {
        let (u, t) = schur.unpack();
        return Ok(RealSchur { u, t });
    }
    let not_converged = LinalgError::NotConverged {
        what,
        iterations: cap,
    };
    if !(0..n).all(|i| (0..i).all(|j| a[(i, j)] == a[(j, i)])) {
        return Err(not_converged);
    }
    let eig = as_faer(a)
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| not_converged.clone())?;
    let lambda = eig.S().column_vector();
    if (0..n).any(|i| !lambda[i].is_finite()) {
        return Err(not_converged);
    }
    let t = Mat::from_fn(n, n, |i, j| if i == j { lambda[i] } else { 0.0 });
    Ok(RealSchur {
        u: from_faer(eig.U()),
        t,
    })
}

/// Diagonal blocks `(start, size)` of a real quasi-upper-triangular matrix.
pub(crate) fn blocks(t: &Mat) -> Vec<(usize, usize)> {
    let n = t.nrows();
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            out.push((i, 2));
            i += 2;
        } else {
            out.push((i, 1));
            i += 1;
        }
    }
    out
}

/// The eigenvalues `(re, im)` of a real quasi-upper-triangular matrix, read off its diagonal
/// blocks (a 2x2 block with real eigenvalues, which a Schur form does not leave, gives both).
pub(crate) fn block_eigenvalues(t: &Mat) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(t.nrows());
    for (i, s) in blocks(t) {
        if s == 1 {
            out.push((t[(i, i)], 0.0));
            continue;
        }
        let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
        let mid = 0.5 * (a + d);
        let disc = (a - d) * (a - d) + 4.0 * b * c;
        if disc < 0.0 {
            // Complex pair: |l|^2 = det, so im^2 = det - mid^2.
            let im = ((a * d - b * c) - mid * mid).max(0.0).sqrt();
            out.push((mid, im));
            out.push((mid, -im));
        } else {
            let h = 0.5 * disc.sqrt();
            out.push((mid + h, 0.0));
            out.push((mid - h, 0.0));
        }
    }
    out
}

/// `y += alpha x`.
#[inline]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// The diagonal block of `T` at `i0` (order `si <= 2`), row-major as `[t00, t01, t10, t11]`.
#[inline]
pub(crate) fn diag_block(ts: &[f64], n: usize, i0: usize, si: usize) -> [f64; 4] {
    let at = |i: usize, j: usize| if si == 2 { ts[i + j * n] } else { 0.0 };
    [
        ts[i0 + i0 * n],
        at(i0, i0 + 1),
        at(i0 + 1, i0),
        at(i0 + 1, i0 + 1),
    ]
}

/// The Kronecker matrix of a small block equation: entry `[(b, i)][(a, j)]` is
/// `entry(tii[i][j], tjj[b][a], a == b, i == j)` (orders `si, sj <= 2`, blocks row-major).
pub(crate) fn kron_system(
    tii: &[f64; 4],
    si: usize,
    tjj: &[f64; 4],
    sj: usize,
    entry: impl Fn(f64, f64, bool, bool) -> f64,
) -> [[f64; 4]; 4] {
    let mut m = [[0.0f64; 4]; 4];
    for b in 0..sj {
        for a in 0..sj {
            for i in 0..si {
                for j in 0..si {
                    m[b * si + i][a * si + j] =
                        entry(tii[i * 2 + j], tjj[b * 2 + a], a == b, i == j);
                }
            }
        }
    }
    m
}

/// Solve the `k x k` system `m z = r` (`k <= 4`, `r` overwritten by `z`) by Gaussian elimination
/// with complete pivoting; `false` (and `r` unspecified) when a pivot is not above `tol`.
pub(crate) fn solve_pivoted(mut m: [[f64; 4]; 4], k: usize, r: &mut [f64; 4], tol: f64) -> bool {
    let mut perm = [0usize, 1, 2, 3];
    for p in 0..k {
        let (mut pi, mut pj, mut best) = (p, p, -1.0);
        for (i, row) in m.iter().enumerate().take(k).skip(p) {
            for (j, v) in row.iter().enumerate().take(k).skip(p) {
                if v.abs() > best {
                    (pi, pj, best) = (i, j, v.abs());
                }
            }
        }
        if !(best > tol) {
            return false;
        }
        m.swap(p, pi);
        r.swap(p, pi);
        if pj != p {
            for row in m.iter_mut() {
                row.swap(p, pj);
            }
            perm.swap(p, pj);
        }
        for i in p + 1..k {
            let l = m[i][p] / m[p][p];
            if l != 0.0 {
                let (top, rest) = m.split_at_mut(i);
                for (x, y) in rest[0][p..k].iter_mut().zip(&top[p][p..k]) {
                    *x -= l * y;
                }
                r[i] -= l * r[p];
            }
        }
    }
    let mut z = [0.0; 4];
    for p in (0..k).rev() {
        let mut s = r[p];
        for j in p + 1..k {
            s -= m[p][j] * z[j];
        }
        z[p] = s / m[p][p];
    }
    for p in 0..k {
        r[perm[p]] = z[p];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn block_eigenvalues_match_the_closed_forms() {
        // [[1, -2], [1, 1]]: 1 +- i sqrt(2); then a 1x1 block 3.
        let t = dmatrix![1.0, -2.0, 5.0; 1.0, 1.0, 0.5; 0.0, 0.0, 3.0];
        let e = block_eigenvalues(&t);
        assert_eq!(blocks(&t), vec![(0, 2), (2, 1)]);
        assert!((e[0].0 - 1.0).abs() < 1e-15 && (e[0].1 - 2f64.sqrt()).abs() < 1e-15);
        assert!((e[1].1 + 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(e[2], (3.0, 0.0));
    }

    #[test]
    fn solve_pivoted_solves_and_detects_singularity() {
        let mut m = [[0.0; 4]; 4];
        m[0] = [0.0, 2.0, 0.0, 0.0];
        m[1] = [1.0, 0.0, 0.0, 0.0];
        m[2] = [0.0, 0.0, 4.0, 1.0];
        m[3] = [0.0, 0.0, 1.0, 3.0];
        let mut r = [2.0, 3.0, 5.0, 4.0];
        assert!(solve_pivoted(m, 4, &mut r, 1e-14));
        // x0 = 3, x1 = 1, [[4,1],[1,3]] [x2,x3] = [5,4] -> x2 = 1, x3 = 1.
        for (x, want) in r.iter().zip([3.0, 1.0, 1.0, 1.0]) {
            assert!((x - want).abs() < 1e-14, "{r:?}");
        }
        m[3] = [0.0, 0.0, 4.0, 1.0];
        assert!(!solve_pivoted(m, 4, &mut [1.0; 4], 1e-14));
    }
}
