//! The real Schur form and the quasi-triangular kernels shared by the Bartels–Stewart solvers of
//! the Lyapunov equations (eqs. (3), (5)) and of their discrete twins, the Stein equations.
//!
//! Written by hand: nalgebra and faer expose the Schur form but no solver on it. The Schur form
//! itself is nalgebra's (small `A`) or faer's blocked Hessenberg reduction with the multishift QR
//! of the `advobs-schur` crate (large `A`).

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

/// Order from which [`real_schur`] uses faer's blocked, parallel Hessenberg reduction and the
/// multishift QR with aggressive early deflation ([`faer_schur`]) instead of nalgebra's
/// unblocked Francis QR (the threshold of faer's eigenvalues in [`super::eig`]; measured at
/// n = 1000: 1.5 s for `U` and `T` at load 6-9 on the 2-core machine, against 2.5 s quoted for
/// nalgebra's; below 75 faer's QR is its unblocked double-shift kernel `lahqr`).
pub(crate) const FAER_SCHUR_MIN_N: usize = 64;

/// The real Schur form `A = U T U'`: from [`FAER_SCHUR_MIN_N`] on by faer's kernels
/// ([`faer_schur`]), below it by nalgebra's Francis QR; each falls back to the other when it does
/// not converge. When neither converges (nalgebra fails on Penzl's heat matrix at `n = 144`,
/// whose spectrum is highly degenerate) and `A` is exactly symmetric, by faer's symmetric
/// eigendecomposition (`T` diagonal, a valid real Schur form). A non-symmetric `A` on which both
/// fail stays an error naming `what`.
///
/// Either way `T` is in the form the kernels below expect: zero below the subdiagonal, a nonzero
/// subdiagonal entry `T(i+1, i)` only inside a 2x2 diagonal block ([`blocks`]), never two in a row.
pub(crate) fn real_schur(a: &Mat, what: &'static str) -> Result<RealSchur, LinalgError> {
    let n = a.nrows();
    let cap = 100 * n.max(10);
    let nalgebra = || {
        a.clone().try_schur(f64::EPSILON, cap).and_then(|schur| {
            let (mut u, mut t) = schur.unpack();
            standardise_blocks(&mut t, &mut u)?;
            Some(RealSchur { u, t })
        })
    };
    let found = if n >= FAER_SCHUR_MIN_N {
        faer_schur(a).or_else(nalgebra)
    } else {
        nalgebra().or_else(|| faer_schur(a))
    };
    if let Some(schur) = found {
        return Ok(schur);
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

/// The real Schur form by faer's kernels: the blocked, parallel Householder reduction to
/// Hessenberg form `A = Q H Q'` (`faer::linalg::evd::hessenberg`), `Q` formed by the blocked
/// Householder application, then the multishift QR with aggressive early deflation on `H`
/// accumulating into `Q` (LAPACK's `DHSEQR`; the `advobs-schur` crate, vendored from faer, which
/// keeps it private). `None` when the QR iteration does not converge or the result is not finite.
///
/// The multishift QR leaves stale entries below the subdiagonal (it never reads them); they are
/// zeroed. A 2x2 block whose eigenvalues are real, or that is not in the standard form
/// `[[a, b], [c, a]]` with `b c < 0`, is standardised by `DLANV2` (the rotation applied to `T`
/// and `U`), as LAPACK's `DHSEQR` leaves them; a result with two consecutive nonzero subdiagonal
/// entries is refused.
pub(crate) fn faer_schur(a: &Mat) -> Option<RealSchur> {
    let (z, h) = advobs_schur::real_schur(as_faer(a), super::dense::par_for(a.nrows()))?;
    let mut t = from_faer(h.as_ref());
    let mut u = from_faer(z.as_ref());
    standardise_blocks(&mut t, &mut u)?;
    (super::is_finite(&t) && super::is_finite(&u)).then_some(RealSchur { u, t })
}

/// Bring every 2x2 diagonal block of the quasi-triangular `t` into the standard form of LAPACK's
/// `DLANV2` (complex pair: equal diagonal, off-diagonal entries of opposite signs; real pair:
/// split into two 1x1 blocks), applying each rotation to `t` and to the columns of `u`; `None` if
/// two consecutive subdiagonal entries are nonzero (not a quasi-triangular matrix).
fn standardise_blocks(t: &mut Mat, u: &mut Mat) -> Option<()> {
    let n = t.nrows();
    let mut i = 0;
    while i + 1 < n {
        if t[(i + 1, i)] == 0.0 {
            i += 1;
            continue;
        }
        if i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
            return None;
        }
        let (a, b, c, d) = (t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
        if a == d && (b > 0.0) != (c > 0.0) && b != 0.0 {
            i += 2;
            continue;
        }
        let ((a, b, c, d), (cs, sn)) = advobs_schur::standardise_2x2(a, b, c, d);
        // [x_i; x_{i+1}] <- [cs, sn; -sn, cs] [x_i; x_{i+1}] on the rows right of the block, the
        // transposed rotation on the columns above it and on U (DLAHQR's updates).
        for j in i + 2..n {
            let (p, q) = (t[(i, j)], t[(i + 1, j)]);
            t[(i, j)] = cs * p + sn * q;
            t[(i + 1, j)] = cs * q - sn * p;
        }
        let rot_cols = |m: &mut Mat, rows: usize| {
            for r in 0..rows {
                let (p, q) = (m[(r, i)], m[(r, i + 1)]);
                m[(r, i)] = cs * p + sn * q;
                m[(r, i + 1)] = cs * q - sn * p;
            }
        };
        rot_cols(t, i);
        rot_cols(u, n);
        t[(i, i)] = a;
        t[(i, i + 1)] = b;
        t[(i + 1, i)] = c;
        t[(i + 1, i + 1)] = d;
        i += if c == 0.0 { 1 } else { 2 };
    }
    Some(())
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

    /// The Schur-form contract checked from `A` itself: `U` orthogonal, `U T U' = A`, `T`
    /// quasi-triangular with standardised 2x2 blocks (equal diagonal, off-diagonal entries of
    /// opposite signs: a complex pair), and its eigenvalues those of faer's eigenvalue routine.
    fn check_schur(a: &Mat, s: &RealSchur, tol: f64) {
        check_schur_form(a, s, tol);
        check_schur_eigenvalues(a, s);
    }

    fn check_schur_form(a: &Mat, s: &RealSchur, tol: f64) {
        let n = a.nrows();
        let (u, t) = (&s.u, &s.t);
        let orth = (u.transpose() * u - Mat::identity(n, n)).norm();
        assert!(orth <= tol * (n as f64).sqrt(), "U'U - I: {orth:e}");
        let back = (u * t * u.transpose() - a).norm();
        assert!(back <= tol * a.norm(), "U T U' - A: {back:e}");
        for j in 0..n {
            for i in j + 2..n {
                assert_eq!(t[(i, j)], 0.0, "T({i}, {j})");
            }
        }
        for (i, size) in blocks(t) {
            if size == 2 {
                assert!(i + 2 >= n || t[(i + 2, i + 1)] == 0.0);
                assert_eq!(t[(i, i)], t[(i + 1, i + 1)], "block at {i}");
                assert!(t[(i, i + 1)] * t[(i + 1, i)] < 0.0, "block at {i}");
            }
        }
    }

    fn check_schur_eigenvalues(a: &Mat, s: &RealSchur) {
        let t = &s.t;
        let mut want: Vec<(f64, f64)> = crate::linalg::closed_loop_eigenvalues(a).unwrap();
        let mut got = block_eigenvalues(t);
        let key = |x: &(f64, f64), y: &(f64, f64)| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1));
        want.sort_by(key);
        got.sort_by(key);
        let scale = a.norm();
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g.0 - w.0).abs() + (g.1 - w.1).abs() <= 1e-8 * scale,
                "{g:?} vs {w:?}"
            );
        }
    }

    /// faer's multishift QR (the large-`n` path) on random matrices with many complex pairs
    /// (n = 150 and 300, above the blocked-QR threshold), a Hessenberg-structured one, a
    /// symmetric one (all 1x1 blocks) and one with a Jordan-like defective block; nalgebra's
    /// path below the threshold.
    #[test]
    fn faer_schur_meets_the_contract() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [1usize, 2, 3, 20, 150, 300] {
            let a = Mat::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let s = faer_schur(&a).unwrap();
            check_schur(&a, &s, 1e-13);
            assert!(n < 20 || blocks(&s.t).iter().filter(|b| b.1 == 2).count() >= 3);
            check_schur(&a, &real_schur(&a, "test").unwrap(), 1e-13);
        }
        let n = 120;
        let sym = {
            let g = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            &g + g.transpose()
        };
        let s = real_schur(&sym, "test").unwrap();
        check_schur(&sym, &s, 1e-13);
        // Real spectrum (its repeated zero eigenvalues may leave a 2x2 block with a
        // rounding-level imaginary part).
        let im = block_eigenvalues(&s.t)
            .iter()
            .fold(0.0f64, |m, e| m.max(e.1.abs()));
        assert!(im <= 1e-12 * sym.norm(), "{im:e}");
        // Upper Hessenberg with a rotation-like coupling, and a defective shift plus noise.
        let hess = Mat::from_fn(n, n, |i, j| {
            if i > j + 1 {
                0.0
            } else if i == j + 1 {
                -1.0
            } else {
                1.0 / (1.0 + (j - i) as f64)
            }
        });
        check_schur(&hess, &real_schur(&hess, "test").unwrap(), 1e-13);
        let jordan = Mat::from_fn(n, n, |i, j| {
            if j == i + 1 {
                1.0
            } else if i == j {
                -2.0
            } else {
                1e-3 * ((i * 5 + j) % 7) as f64
            }
        });
        // (its eigenvalues are too sensitive to compare with another routine's)
        check_schur_form(&jordan, &real_schur(&jordan, "test").unwrap(), 1e-12);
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
