//! Continuous Lyapunov equations `A X + X A' + Q = 0` by Bartels–Stewart on the real Schur form.
//!
//! Written by hand: neither `nalgebra` nor `faer` ships a Lyapunov/Sylvester solver. The real
//! Schur form `A = U T U'` comes from `nalgebra`; the quasi-triangular equation
//! `T Y + Y T' + U'QU = 0` is solved column block by column block (1x1 and 2x2 diagonal blocks,
//! each a Kronecker system of order at most 4), and `X = U Y U'`. The method is backward stable.

use super::{LinalgError, check_finite, check_square};
use crate::Mat;

/// A solved Lyapunov equation with its evidence.
#[derive(Debug, Clone)]
pub struct Lyapunov {
    /// The solution `X`.
    pub x: Mat,
    /// Relative residual `||A X + X A' + Q||_F / (2 ||A||_F ||X||_F + ||Q||_F)`.
    pub residual: f64,
}

/// Solve `A X + X A' + Q = 0` (MATLAB's `lyap(A, Q)` convention).
///
/// Fails with [`LinalgError::LyapunovSingular`] when `A` has eigenvalues `l_i + l_j ~ 0`. When `Q`
/// is symmetric the returned `X` is exactly symmetric.
pub fn lyap(a: &Mat, q: &Mat) -> Result<Lyapunov, LinalgError> {
    let n = a.nrows();
    check_square(a, n, "A (Lyapunov)")?;
    check_square(q, n, "Q (Lyapunov)")?;
    check_finite(a, "A (Lyapunov)")?;
    check_finite(q, "Q (Lyapunov)")?;
    if n == 0 {
        return Ok(Lyapunov {
            x: Mat::zeros(0, 0),
            residual: 0.0,
        });
    }
    let schur = a
        .clone()
        .try_schur(f64::EPSILON, 0)
        .ok_or(LinalgError::NotConverged {
            what: "real Schur decomposition",
            iterations: 0,
        })?;
    let (u, t) = schur.unpack();
    let f = u.transpose() * q * &u;
    let y = solve_quasi_triangular(&t, &f)?;
    let mut x = &u * y * u.transpose();
    let symmetric_q = (q - q.transpose()).norm() <= 1e-14 * q.norm();
    if symmetric_q {
        x = super::symmetrize(&x);
    }
    if !super::is_finite(&x) {
        return Err(LinalgError::LyapunovSingular);
    }
    let residual = lyap_residual(a, &x, q);
    Ok(Lyapunov { x, residual })
}

/// Solve `A' X + X A + Q = 0` (the observability / cost form used by the paper's eqs. (3), (5)).
pub fn lyap_adjoint(a: &Mat, q: &Mat) -> Result<Lyapunov, LinalgError> {
    lyap(&a.transpose(), q)
}

/// Relative residual of `A X + X A' + Q = 0`.
pub fn lyap_residual(a: &Mat, x: &Mat, q: &Mat) -> f64 {
    let r = a * x + x * a.transpose() + q;
    let scale = 2.0 * a.norm() * x.norm() + q.norm();
    if scale == 0.0 { 0.0 } else { r.norm() / scale }
}

/// Diagonal blocks `(start, size)` of a real quasi-upper-triangular matrix.
fn blocks(t: &Mat) -> Vec<(usize, usize)> {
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

/// Solve `T Y + Y T' + F = 0` for quasi-upper-triangular `T`.
fn solve_quasi_triangular(t: &Mat, f: &Mat) -> Result<Mat, LinalgError> {
    let n = t.nrows();
    let bl = blocks(t);
    let tnorm = t.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
    let tol = 64.0 * f64::EPSILON * tnorm;
    let mut y = Mat::zeros(n, n);
    for &(j0, sj) in bl.iter().rev() {
        let after = j0 + sj;
        // rhs = -F[:, jb] - Y[:, after..] T[jb, after..]'
        let mut rhs: Mat = -f.columns(j0, sj).into_owned();
        if after < n {
            let na = n - after;
            rhs -= y.columns(after, na) * t.view((j0, after), (sj, na)).transpose();
        }
        // Solve T Z + Z S = rhs with S = T[jb, jb]' by back substitution over row blocks.
        let tjj = t.view((j0, j0), (sj, sj)).into_owned();
        for &(i0, si) in bl.iter().rev() {
            let tii = t.view((i0, i0), (si, si)).into_owned();
            let r = rhs.view((i0, 0), (si, sj)).into_owned();
            let z = small_sylvester(&tii, &tjj, &r, tol)?;
            // rhs[0..i0, :] -= T[0..i0, ib] * Z_i
            if i0 > 0 {
                let upd = t.view((0, i0), (i0, si)) * &z;
                let mut top = rhs.view_mut((0, 0), (i0, sj));
                top -= upd;
            }
            rhs.view_mut((i0, 0), (si, sj)).copy_from(&z);
        }
        y.columns_mut(j0, sj).copy_from(&rhs);
    }
    Ok(y)
}

/// Solve `Tii Z + Z Tjj' = R` (order <= 2 each) through its Kronecker form
/// `(I (x) Tii + Tjj (x) I) vec(Z) = vec(R)`.
fn small_sylvester(tii: &Mat, tjj: &Mat, r: &Mat, tol: f64) -> Result<Mat, LinalgError> {
    let (si, sj) = (tii.nrows(), tjj.nrows());
    if si == 1 && sj == 1 {
        let d = tii[(0, 0)] + tjj[(0, 0)];
        if d.abs() <= tol {
            return Err(LinalgError::LyapunovSingular);
        }
        return Ok(Mat::from_element(1, 1, r[(0, 0)] / d));
    }
    let k = si * sj;
    let mut m = Mat::zeros(k, k);
    for b in 0..sj {
        for a in 0..sj {
            for i in 0..si {
                for j in 0..si {
                    let mut v = 0.0;
                    if a == b {
                        v += tii[(i, j)];
                    }
                    if i == j {
                        v += tjj[(b, a)];
                    }
                    m[(b * si + i, a * si + j)] = v;
                }
            }
        }
    }
    let rhs = nalgebra::DVector::from_column_slice(r.as_slice());
    let lu = m.full_piv_lu();
    let u = lu.u();
    let min_piv = (0..k).map(|i| u[(i, i)].abs()).fold(f64::INFINITY, f64::min);
    if min_piv <= tol {
        return Err(LinalgError::LyapunovSingular);
    }
    let sol = lu.solve(&rhs).ok_or(LinalgError::LyapunovSingular)?;
    Ok(Mat::from_column_slice(si, sj, sol.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn matlab_lyap_example() {
        // MATLAB `lyap` documentation: A = [1 2; -3 -4], Q = [3 1; 1 1].
        let a = dmatrix![1.0, 2.0; -3.0, -4.0];
        let q = dmatrix![3.0, 1.0; 1.0, 1.0];
        let s = lyap(&a, &q).unwrap();
        let want = dmatrix![6.1667, -3.8333; -3.8333, 3.0];
        assert!((s.x - want).abs().max() < 1e-4);
        assert!(s.residual < 1e-14);
    }

    #[test]
    fn complex_eigenvalues_and_nonsymmetric_q() {
        let a = dmatrix![-1.0, 5.0, 0.3; -5.0, -1.0, 0.2; 0.1, 0.0, -2.0];
        let q = dmatrix![1.0, 2.0, 0.0; 0.5, 1.0, 0.3; 0.0, -1.0, 2.0];
        let s = lyap(&a, &q).unwrap();
        assert!(s.residual < 1e-14, "{}", s.residual);
    }

    #[test]
    fn singular_operator_is_an_error() {
        let a = dmatrix![0.0, 1.0; -1.0, 0.0]; // eigenvalues +-i: l1 + l2 = 0
        let q = Mat::identity(2, 2);
        assert_eq!(lyap(&a, &q).unwrap_err(), LinalgError::LyapunovSingular);
    }
}
