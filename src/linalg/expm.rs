//! The matrix exponential `e^A` that reports failure instead of panicking.
//!
//! Written by hand because `nalgebra`'s `Matrix::exp` unwraps the LU solve of its Padé
//! denominator and so panics when that solve fails (a fuzzed zero-order hold with
//! `||B|| ~ 1e28`, `tests/data/fuzz/discrete/zoh_exp_pade_panic`); here every failure is `None`.
//!
//! Algorithm: scaling and squaring with a diagonal Padé approximant of degree 3, 5, 7, 9 or 13
//! (Al-Mohy & Higham 2009, "A new scaling and squaring algorithm for the matrix exponential",
//! Algorithm 3.1, with the exact 1-norms of the powers `A^4, A^6, A^8, A^10` in place of their
//! estimates, without the `ell` correction, and with `||A||_1` as the fallback when a power
//! overflows), after a diagonal balancing by powers of 2 ([`balance`], exact in floating point).
//! Choosing the degree and the scaling from `||A^k||^(1/k)` rather than `||A||` avoids the
//! overscaling of Higham 2005 on the non-normal block-triangular matrices of Van Loan's
//! integrals, where `||A^k||^(1/k)` is far below `||A||`.

use crate::Mat;

/// `theta_m` of Al-Mohy & Higham 2009, Table 3.1 (backward error below `2^-53`).
const THETA: [(usize, f64); 5] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_23e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068e0),
    (13, 4.25),
];

/// Padé coefficients `b_0..b_m` of the `[m/m]` approximant of `e^x`.
fn coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[
            17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0,
        ],
        9 => &[
            17643225600.0,
            8821612800.0,
            2075673600.0,
            302702400.0,
            30270240.0,
            2162160.0,
            110880.0,
            3960.0,
            90.0,
            1.0,
        ],
        _ => &[
            64764752532480000.0,
            32382376266240000.0,
            7771770303897600.0,
            1187353796428800.0,
            129060195264000.0,
            10559470521600.0,
            670442572800.0,
            33522128640.0,
            1323241920.0,
            40840800.0,
            960960.0,
            16380.0,
            182.0,
            1.0,
        ],
    }
}

/// Induced 1-norm (largest absolute column sum).
fn norm1(a: &Mat) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `e^A` by scaling and squaring after a diagonal balancing (module docs); `None` when `A` is not
/// square or not finite, the Padé denominator is singular, or the result is not finite.
pub fn expm(a: &Mat) -> Option<Mat> {
    let n = a.nrows();
    if a.ncols() != n || !super::dense::is_finite(a) {
        return None;
    }
    if n == 0 {
        return Some(Mat::zeros(0, 0));
    }
    // e^A = D e^{D^-1 A D} D^-1.
    let (b, d) = balance(a);
    let mut x = scaled_pade(&b)?;
    for j in 0..n {
        for i in 0..n {
            x[(i, j)] *= d[i] / d[j];
        }
    }
    super::dense::is_finite(&x).then_some(x)
}

/// `e^A` by scaling and squaring with the degree and scaling of Al-Mohy & Higham (module docs).
fn scaled_pade(a: &Mat) -> Option<Mat> {
    let n = a.nrows();
    let eye = Mat::identity(n, n);
    let a2 = a * a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let root = |m: &Mat, k: i32| norm1(m).powf(1.0 / f64::from(k));
    let (d4, d6) = (root(&a4, 4), root(&a6, 6));
    // Degrees 3-9 on A itself, the smallest whose theta bounds eta.
    let eta1 = d4.max(d6);
    for &(m, theta) in &THETA[..2] {
        if eta1 <= theta {
            return pade_low(a, &a2, &a4, &a6, m);
        }
    }
    let a8 = &a4 * &a4;
    let d8 = root(&a8, 8);
    let eta3 = d6.max(d8);
    for &(m, theta) in &THETA[2..4] {
        if eta3 <= theta {
            return pade_low(a, &a2, &a4, &a6, m);
        }
    }
    let d10 = root(&(&a4 * &a6), 10);
    let eta5 = eta3.min(d8.max(d10));
    // A power that overflowed (or is NaN) makes eta meaningless: fall back to ||A||_1.
    let eta = if eta5.is_finite() { eta5 } else { norm1(a) };
    let s = (eta / THETA[4].1).log2().ceil().max(0.0);
    // 2^-s stays a normal number.
    if !s.is_finite() || s > 1000.0 {
        return None;
    }
    let s = s as i32;
    let x = if s == 0 {
        pade13(a, &a2, &a4, &a6, &eye)?
    } else {
        let c = 2f64.powi(-s);
        let (b, b2, b4, b6) = (a * c, &a2 * (c * c), &a4 * c.powi(4), &a6 * c.powi(6));
        let (b2, b4, b6) = if super::dense::is_finite(&b2)
            && super::dense::is_finite(&b4)
            && super::dense::is_finite(&b6)
            && b6.iter().any(|v| *v != 0.0)
        {
            (b2, b4, b6)
        } else {
            // The unscaled powers overflowed (or underflowed): form them from the scaled A.
            let b2 = &b * &b;
            let b4 = &b2 * &b2;
            let b6 = &b4 * &b2;
            (b2, b4, b6)
        };
        let mut x = pade13(&b, &b2, &b4, &b6, &eye)?;
        for _ in 0..s {
            x = &x * &x;
        }
        x
    };
    super::dense::is_finite(&x).then_some(x)
}

/// `r_m(A) = (V - U)^-1 (V + U)` for `m <= 9` (Higham 2005, eq. (2.3)).
fn pade_low(a: &Mat, a2: &Mat, a4: &Mat, a6: &Mat, m: usize) -> Option<Mat> {
    let b = coefficients(m);
    let n = a.nrows();
    let mut powers = vec![Mat::identity(n, n), a2.clone(), a4.clone(), a6.clone()];
    if m == 9 {
        powers.push(a4 * a4);
    }
    let mut u_inner = Mat::zeros(n, n);
    let mut v = Mat::zeros(n, n);
    for (j, p) in powers.iter().enumerate().take(m / 2 + 1) {
        u_inner += p * b[2 * j + 1];
        v += p * b[2 * j];
    }
    solve(&(a * u_inner), &v)
}

/// `r_13(A)` (Higham 2005, eq. (2.4)), from `A`, `A^2`, `A^4`, `A^6`.
fn pade13(a: &Mat, a2: &Mat, a4: &Mat, a6: &Mat, eye: &Mat) -> Option<Mat> {
    let b = coefficients(13);
    let u_hi = a6 * (a6 * b[13] + a4 * b[11] + a2 * b[9]);
    let u = a * (u_hi + a6 * b[7] + a4 * b[5] + a2 * b[3] + eye * b[1]);
    let v_hi = a6 * (a6 * b[12] + a4 * b[10] + a2 * b[8]);
    let v = v_hi + a6 * b[6] + a4 * b[4] + a2 * b[2] + eye * b[0];
    solve(&u, &v)
}

/// `(V - U)^-1 (V + U)`, `None` when the denominator is singular or the inputs are not finite.
///
/// By LU with partial pivoting, and again with complete pivoting when a pivot vanishes.
fn solve(u: &Mat, v: &Mat) -> Option<Mat> {
    let (p, q) = (v + u, v - u);
    if !(super::dense::is_finite(&p) && super::dense::is_finite(&q)) {
        return None;
    }
    q.clone()
        .lu()
        .solve(&p)
        .or_else(|| q.full_piv_lu().solve(&p))
        .filter(super::dense::is_finite)
}

/// Off-diagonal 1-norms of column `i` and row `i`.
fn off_norms(a: &Mat, i: usize) -> (f64, f64) {
    let (mut c, mut r) = (0.0, 0.0);
    for j in (0..a.nrows()).filter(|&j| j != i) {
        c += a[(j, i)].abs();
        r += a[(i, j)].abs();
    }
    (c, r)
}

/// Scale index `i` by `f` (a power of 2): column `i` times `f`, row `i` over `f`.
fn scale_index(a: &mut Mat, d: &mut [f64], i: usize, f: f64) {
    a.column_mut(i).scale_mut(f);
    a.row_mut(i).scale_mut(1.0 / f);
    d[i] *= f;
}

/// A power of 2 near `x > 0`, its exponent clamped to `+-500`.
fn pow2(x: f64) -> f64 {
    2f64.powi(x.log2().round().clamp(-500.0, 500.0) as i32)
}

/// Diagonal balancing `D^-1 A D` by powers of 2 (exact in floating point): Parlett & Reinsch's
/// iteration (as LAPACK's `dgebal`, scaling only) on the indices whose off-diagonal row and
/// column are both nonzero, and for an index whose row (or column) is zero, the scaling that
/// brings its column (row) to the size of the rest. The latter is what a Van Loan or
/// zero-order-hold matrix `[[A, B], [0, 0]]` with `||B|| >> ||A||` needs: unbalanced, the
/// Padé denominator of `tests/data/fuzz/discrete/zoh_exp_pade_panic` spans 24 orders of
/// magnitude and the squarings overflow. Returns `D^-1 A D` and the diagonal of `D`.
pub(crate) fn balance(a: &Mat) -> (Mat, Vec<f64>) {
    let n = a.nrows();
    let mut b = a.clone();
    let mut d = vec![1.0; n];
    let parlett_reinsch = |b: &mut Mat, d: &mut [f64]| {
        for _ in 0..40 {
            let mut changed = false;
            for i in 0..n {
                let (c, r) = off_norms(b, i);
                if c == 0.0 || r == 0.0 {
                    continue;
                }
                let f = pow2((r / c).sqrt());
                if f != 1.0 && c * f + r / f < 0.95 * (c + r) {
                    scale_index(b, d, i, f);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
    };
    parlett_reinsch(&mut b, &mut d);
    let norms: Vec<(f64, f64)> = (0..n).map(|i| off_norms(&b, i)).collect();
    let reference = norms
        .iter()
        .filter(|(c, r)| *c > 0.0 && *r > 0.0)
        .map(|(c, r)| c.max(*r))
        .fold(0.0, f64::max);
    let t = if reference > 0.0 { reference } else { 1.0 };
    for i in 0..n {
        // Current norms: an earlier index's scaling changed this row and column.
        let (c, r) = off_norms(&b, i);
        if r == 0.0 && c > 0.0 {
            scale_index(&mut b, &mut d, i, pow2(t / c));
        } else if c == 0.0 && r > 0.0 {
            scale_index(&mut b, &mut d, i, pow2(r / t));
        }
    }
    parlett_reinsch(&mut b, &mut d);
    (b, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `e^{At}` of a 2x2 rotation generator is the rotation (closed form).
    #[test]
    fn rotation_closed_form() {
        for t in [1e-6, 0.3, 2.0, 40.0] {
            let a = Mat::from_row_slice(2, 2, &[0.0, t, -t, 0.0]);
            let e = expm(&a).unwrap();
            let want = Mat::from_row_slice(2, 2, &[t.cos(), t.sin(), -t.sin(), t.cos()]);
            assert!((e - want).norm() <= 1e-13 * t.max(1.0), "t = {t}");
        }
    }

    /// A Jordan block: `e^{[[l, 1], [0, l]]} = e^l [[1, 1], [0, 1]]`; and a nilpotent block with
    /// a huge off-diagonal, `e^{[[0, b], [0, 0]]} = [[1, b], [0, 1]]` exactly.
    #[test]
    fn jordan_and_nilpotent_closed_forms() {
        for l in [-30.0, -1.0, 0.0, 0.5, 5.0] {
            let e = expm(&Mat::from_row_slice(2, 2, &[l, 1.0, 0.0, l])).unwrap();
            let want = Mat::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]) * f64::exp(l);
            let err = (e - &want).norm() / want.norm();
            // The relative condition number of e^A is about ||A||.
            assert!(
                err <= 16.0 * f64::EPSILON * (1.0 + l.abs()),
                "l = {l}: {err:e}"
            );
        }
        let e = expm(&Mat::from_row_slice(2, 2, &[0.0, 1e28, 0.0, 0.0])).unwrap();
        let want = Mat::from_row_slice(2, 2, &[1.0, 1e28, 0.0, 1.0]);
        assert!((e - &want).norm() <= 4.0 * f64::EPSILON * want.norm());
    }

    /// Every degree path agrees with a diagonalisable closed form `S diag(e^l) S^-1`, and
    /// `e^A e^-A = I`.
    #[test]
    fn degrees_agree_with_eigen_closed_form() {
        let s = Mat::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 3.0]);
        let s_inv = s.clone().try_inverse().unwrap();
        for scale in [1e-4, 1e-2, 0.3, 1.0, 3.0, 20.0, 200.0] {
            let l = [-scale, 0.5 * scale, -2.0 * scale];
            let d = Mat::from_diagonal(&crate::Vector::from_row_slice(&l));
            let a = &s * d * &s_inv;
            let ed =
                Mat::from_diagonal(&crate::Vector::from_iterator(3, l.iter().map(|x| x.exp())));
            let want = &s * ed * &s_inv;
            let e = expm(&a).unwrap();
            let err = (&e - &want).norm() / want.norm();
            assert!(err <= 1e-12, "scale = {scale}: {err:e}");
            if scale <= 3.0 {
                let back = &e * expm(&-&a).unwrap();
                assert!(
                    (back - Mat::identity(3, 3)).norm() <= 1e-9,
                    "scale = {scale}"
                );
            }
        }
    }

    /// Failure is `None`, never a panic: NaN, infinite or overflowing input, a non-square matrix.
    #[test]
    fn failures_are_none() {
        assert!(expm(&Mat::from_row_slice(1, 1, &[f64::NAN])).is_none());
        assert!(expm(&Mat::from_row_slice(1, 1, &[f64::INFINITY])).is_none());
        assert!(expm(&Mat::from_row_slice(1, 1, &[1000.0])).is_none());
        assert!(expm(&Mat::from_row_slice(2, 2, &[1e300, 1e300, -1e300, 1e300])).is_none());
        assert!(expm(&Mat::zeros(2, 3)).is_none());
        assert_eq!(expm(&Mat::zeros(3, 3)), Some(Mat::identity(3, 3)));
        assert_eq!(expm(&Mat::zeros(0, 0)), Some(Mat::zeros(0, 0)));
    }

    /// The balancing is an exact similarity by powers of 2, and it brings the huge off-diagonal
    /// block of a zero-order-hold generator `[[A, B], [0, 0]]` to the size of `A`.
    #[test]
    fn balancing_is_exact_and_levels_a_huge_block() {
        let a = Mat::from_row_slice(3, 3, &[-1.0, 2.0, 3e28, 0.5, -2.0, -1e28, 0.0, 0.0, 0.0]);
        let (b, d) = balance(&a);
        for i in 0..3 {
            assert_eq!(d[i], 2f64.powi(d[i].log2() as i32), "d = {d:?}");
            for j in 0..3 {
                assert_eq!(b[(i, j)], a[(i, j)] * d[j] / d[i]);
            }
        }
        assert!(b.amax() <= 8.0, "{b}");
        // e^{[[A, B], [0, 0]]} = [[e^A, A^-1 (e^A - I) B], [0, I]] for invertible A.
        let e = expm(&a).unwrap();
        let top = a.view((0, 0), (2, 2)).into_owned();
        let et = expm(&top).unwrap();
        let want = top.clone().try_inverse().unwrap()
            * (&et - Mat::identity(2, 2))
            * a.view((0, 2), (2, 1));
        assert!((e.view((0, 0), (2, 2)) - &et).norm() <= 1e-15);
        assert!((e.view((0, 2), (2, 1)) - &want).norm() <= 1e-14 * want.norm());
        assert_eq!(e[(2, 2)], 1.0);
    }

    /// A tiny off-diagonal entry (`[[a, b], [0, 0]]`, `a = -8e-6`, `b = -9.8e-88`, the fuzzed
    /// zero-order hold `discrete/zoh_balance_stale_norms`) is levelled without overshooting:
    /// the (1, 2) entry is the closed form `b (e^a - 1) / a` to rounding.
    #[test]
    fn tiny_off_diagonal_entry_closed_form() {
        let (a, b) = (-8e-6f64, -9.783592741853236e-88);
        let e = expm(&Mat::from_row_slice(2, 2, &[a, b, 0.0, 0.0])).unwrap();
        let want = b * (a.exp_m1() / a);
        assert!(
            (e[(0, 1)] - want).abs() <= 4.0 * f64::EPSILON * want.abs(),
            "{e}"
        );
        assert!((e[(0, 0)] - a.exp()).abs() <= 2.0 * f64::EPSILON);
        assert_eq!(e[(1, 1)], 1.0);
    }
}
