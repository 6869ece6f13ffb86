//! The CARE with a cross term, `A'X + XA - (XB + S) R^-1 (B'X + S') + Q = 0`, as a thin wrapper
//! around [`super::care`].
//!
//! Expanding the product, the equation is the plain CARE for `A_S = A - B R^-1 S'` and
//! `Q_S = Q - S R^-1 S'`: `A_S'X + XA_S - X B R^-1 B' X + Q_S = 0`, with the same residual
//! matrix. The LQ cost `x'Qx + 2x'Su + u'Ru` has the optimal control `u = -R^-1 (B'X + S') x`.
//! `R^-1 S'` is formed by Cholesky (`R` must be symmetric positive definite, as for the CARE).

use super::riccati::{Care, CareSettings, care_with};
use super::{LinalgError, check_finite, check_shape, check_square, symmetrize};
use crate::Mat;

/// Solve the CARE with cross term `S` (n x m) for its stabilizing solution (default settings).
///
/// The returned [`Care::gain`] is `R^-1 (B'X + S')` (the `u = -gain x` convention) and
/// [`Care::max_real_closed_loop`] is that of `A - B gain`; [`Care::residual`] is the scaled
/// residual of the equivalent plain CARE for `A - B R^-1 S'`, `Q - S R^-1 S'` (same residual
/// matrix, module docs).
pub fn care_cross(a: &Mat, b: &Mat, q: &Mat, r: &Mat, s: &Mat) -> Result<Care, LinalgError> {
    care_cross_with(a, b, q, r, s, &CareSettings::default())
}

/// [`care_cross`] with explicit settings.
pub fn care_cross_with(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: &Mat,
    settings: &CareSettings,
) -> Result<Care, LinalgError> {
    let (n, m) = (a.nrows(), b.ncols());
    check_shape(s, n, m, "S")?;
    check_finite(s, "S")?;
    check_square(r, m, "R")?;
    check_finite(r, "R")?;
    if m == 0 {
        // No inputs, no cross term (nalgebra's solvers panic on 0 x 0 systems).
        return care_with(a, b, q, r, settings);
    }
    let not_pd = || LinalgError::NotPositive {
        what: "R",
        kind: "",
        min_eig: super::psd::min_sym_eigenvalue(r),
    };
    // R^-1 S' by Cholesky (care_with checks R's symmetry and definiteness the same way).
    let ch = nalgebra::Cholesky::new(symmetrize(r)).ok_or_else(not_pd)?;
    let rinv_st = ch.solve(&s.transpose());
    if a.nrows() != n || a.ncols() != n || b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "A, B",
            expected: format!("A {n}x{n}, B {n}x{m}"),
            got: format!(
                "A {}x{}, B {}x{}",
                a.nrows(),
                a.ncols(),
                b.nrows(),
                b.ncols()
            ),
        });
    }
    let a_s = a - b * &rinv_st;
    let q_s = symmetrize(&(q - s * &rinv_st));
    let mut sol = care_with(&a_s, b, &q_s, r, settings)?;
    // gain = R^-1 B'X + R^-1 S'.
    sol.gain += &rinv_st;
    Ok(sol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    /// Scalar closed form: `2ax - (xb + s)^2 / r + q = 0` has the stabilizing root
    /// `x = (r(a - bs/r) + sqrt(r^2 (a - bs/r)^2 + b^2 (qr - s^2))) / b^2`.
    #[test]
    fn scalar_closed_form() {
        let (a, b, q, r, s) = (0.5f64, 2.0f64, 3.0f64, 1.5f64, 0.7f64);
        let a_s = a - b * s / r;
        let x = (r * a_s + (r * r * a_s * a_s + b * b * (q * r - s * s)).sqrt()) / (b * b);
        let sol = care_cross(
            &dmatrix![a],
            &dmatrix![b],
            &dmatrix![q],
            &dmatrix![r],
            &dmatrix![s],
        )
        .unwrap();
        assert!((sol.x[(0, 0)] - x).abs() < 1e-13 * x, "{} vs {x}", sol.x);
        let res = 2.0 * a * x - (x * b + s).powi(2) / r + q;
        assert!(res.abs() < 1e-12);
        assert!((sol.gain[(0, 0)] - (b * x + s) / r).abs() < 1e-13);
        assert!(sol.max_real_closed_loop < 0.0);
    }

    #[test]
    fn bad_shapes_and_no_inputs() {
        let a = dmatrix![-1.0, 0.0; 0.0, -2.0];
        let e = care_cross(
            &a,
            &Mat::zeros(2, 1),
            &Mat::identity(2, 2),
            &dmatrix![1.0],
            &Mat::zeros(3, 1),
        );
        assert!(
            matches!(e, Err(LinalgError::Dimension { what: "S", .. })),
            "{e:?}"
        );
        let e = care_cross(
            &a,
            &Mat::zeros(2, 1),
            &Mat::identity(2, 2),
            &dmatrix![-1.0],
            &Mat::zeros(2, 1),
        );
        assert!(matches!(e, Err(LinalgError::NotPositive { .. })), "{e:?}");
        let r = care_cross(
            &a,
            &Mat::zeros(2, 0),
            &Mat::identity(2, 2),
            &Mat::zeros(0, 0),
            &Mat::zeros(2, 0),
        );
        // Whatever the plain CARE does with m = 0, the wrapper must not panic.
        let _ = r;
    }
}
