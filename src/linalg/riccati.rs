//! Continuous algebraic Riccati equation `A'X + XA - X B R^-1 B' X + Q = 0`, stabilizing solution.
//!
//! Method: the matrix sign function of the Hamiltonian `H = [A, -G; -Q, -A']`
//! (`G = B R^-1 B'`), by the scaled Newton iteration `Z <- (Z/c + c Z^-1)/2`, gives the stable
//! invariant subspace without eigenvalue reordering (which `nalgebra` cannot do, so Laub's Schur
//! method would need a hand-written reordering). `X` is then the least-squares solution of
//! `[S12; S22 + I] X = -[S11 + I; S21]`, and Newton–Kleinman steps (one Lyapunov solve each)
//! refine it to full accuracy. The iteration is all matrix inversions and products, which run
//! at BLAS-3 speed on large problems (see [`super::dense::inverse`]).
//!
//! Evidence: the scaled residual
//! `||Res||_F / (||A'X||_F + ||XA||_F + ||XGX||_F + ||Q||_F)`, which stays meaningful for badly
//! scaled problems (CAREX 2.6), and the closed-loop spectrum `A - G X`, which must be Hurwitz.

use super::{LinalgError, check_finite, check_square, inverse, lyap_adjoint, symmetrize};
use crate::Mat;

/// A stabilizing CARE solution with its evidence.
#[derive(Debug, Clone)]
pub struct Care {
    /// The stabilizing solution `X` (symmetric).
    pub x: Mat,
    /// LQR gain `R^-1 B' X` in the `u = -Kx` convention (the paper's `K* = -gain`).
    pub gain: Mat,
    /// Scaled relative residual (see the module docs).
    pub residual: f64,
    /// Largest real part of the eigenvalues of `A - B gain` (negative: stabilizing).
    pub max_real_closed_loop: f64,
    /// Sign-function iterations used.
    pub sign_iterations: usize,
    /// Newton–Kleinman refinement steps used.
    pub newton_steps: usize,
}

/// Settings of the CARE solver.
#[derive(Debug, Clone)]
pub struct CareSettings {
    /// Maximum sign-function iterations.
    pub max_sign_iterations: usize,
    /// Maximum Newton–Kleinman refinement steps.
    pub max_newton_steps: usize,
    /// Accept the solution when the scaled residual is below this.
    pub residual_tolerance: f64,
}

impl Default for CareSettings {
    fn default() -> Self {
        Self {
            max_sign_iterations: 100,
            max_newton_steps: 8,
            residual_tolerance: 1e-10,
        }
    }
}

/// Solve the CARE for its stabilizing solution with default settings.
///
/// `Q` may be any symmetric matrix (CAREX 1.3, 1.4 have indefinite `Q`); `R` must be symmetric
/// positive definite.
pub fn care(a: &Mat, b: &Mat, q: &Mat, r: &Mat) -> Result<Care, LinalgError> {
    care_with(a, b, q, r, &CareSettings::default())
}

/// `G = B R^-1 B'` with `R` factored by Cholesky.
pub fn riccati_g(b: &Mat, r: &Mat) -> Result<Mat, LinalgError> {
    let chol = nalgebra::Cholesky::new(symmetrize(r)).ok_or(LinalgError::NotPositive {
        what: "R",
        kind: "",
        min_eig: super::min_sym_eigenvalue(r),
    })?;
    let rinv_bt = chol.solve(&b.transpose());
    Ok(symmetrize(&(b * rinv_bt)))
}

/// Scaled CARE residual for a candidate `X`.
pub fn care_residual(a: &Mat, g: &Mat, q: &Mat, x: &Mat) -> f64 {
    let atx = a.transpose() * x;
    let xa = x * a;
    let xgx = x * g * x;
    let res = &atx + &xa - &xgx + q;
    let scale = atx.norm() + xa.norm() + xgx.norm() + q.norm();
    if scale == 0.0 { 0.0 } else { res.norm() / scale }
}

/// Solve the CARE with explicit settings.
pub fn care_with(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    settings: &CareSettings,
) -> Result<Care, LinalgError> {
    let n = a.nrows();
    check_square(a, n, "A")?;
    if b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{} rows", b.nrows()),
        });
    }
    let m = b.ncols();
    check_square(q, n, "Q")?;
    check_square(r, m, "R")?;
    for (mat, what) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        check_finite(mat, what)?;
    }
    let g = riccati_g(b, r)?;
    let q = symmetrize(q);
    if n == 0 {
        return Ok(Care {
            x: Mat::zeros(0, 0),
            gain: Mat::zeros(m, 0),
            residual: 0.0,
            max_real_closed_loop: f64::NEG_INFINITY,
            sign_iterations: 0,
            newton_steps: 0,
        });
    }

    // --- sign function of the Hamiltonian ---
    let mut h = Mat::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut z = h;
    let mut iterations = 0;
    let mut converged = false;
    let mut scale = true;
    for k in 0..settings.max_sign_iterations {
        iterations = k + 1;
        let zi = inverse(&z).ok_or_else(|| LinalgError::NoStabilizingSolution {
            reason: "the Hamiltonian is singular (an eigenvalue at 0: (A, B) not stabilizable \
                     or (A, Q) has an unobservable mode on the imaginary axis)"
                .into(),
        })?;
        let c = if scale {
            (zi.norm() / z.norm()).sqrt()
        } else {
            1.0
        };
        let znew = (&z * c + &zi * (1.0 / c)) * 0.5;
        let change = (&znew - &z).norm() / znew.norm();
        z = znew;
        if change < 1e-2 {
            scale = false;
        }
        if change < 1e-13 * (2 * n) as f64 {
            converged = true;
            break;
        }
    }
    // A sign matrix squares to the identity: test it rather than trusting the step size.
    let z2 = &z * &z;
    let sign_defect = (&z2 - Mat::identity(2 * n, 2 * n)).norm() / (2.0 * n as f64).sqrt();
    if !(converged || sign_defect < 1e-6) || !super::is_finite(&z) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the Hamiltonian has eigenvalues on or near the imaginary axis (sign iteration \
                 did not converge in {iterations} steps, ||S^2 - I|| = {sign_defect:.1e})"
            ),
        });
    }

    // --- X from the stable invariant subspace: [S12; S22 + I] X = -[S11 + I; S21] ---
    let mut lhs = Mat::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(z.view((n, n), (n, n)) + Mat::identity(n, n)));
    let mut rhs = Mat::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(z.view((0, 0), (n, n)) + Mat::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    let qr = lhs.qr();
    let qt_rhs = qr.q().transpose() * rhs;
    let rr = qr.r();
    let rmax = (0..n).map(|i| rr[(i, i)].abs()).fold(0.0, f64::max);
    let rmin = (0..n).map(|i| rr[(i, i)].abs()).fold(f64::INFINITY, f64::min);
    if rmin <= 1e-13 * rmax {
        return Err(LinalgError::NoStabilizingSolution {
            reason: "the stable invariant subspace has no graph form (X would be unbounded: \
                     (A, B) is not stabilizable)"
                .into(),
        });
    }
    let mut x = rr
        .solve_upper_triangular(&qt_rhs)
        .ok_or(LinalgError::NoStabilizingSolution {
            reason: "singular subspace basis".into(),
        })?;
    x = symmetrize(&x);

    // --- Newton–Kleinman refinement ---
    let mut residual = care_residual(a, &g, &q, &x);
    let mut newton_steps = 0;
    for _ in 0..settings.max_newton_steps {
        if residual < 1e-15 {
            break;
        }
        let ac = a - &g * &x;
        if super::max_real_eigenvalue(&ac) >= 0.0 {
            break;
        }
        let rhs = &q + &x * &g * &x;
        let Ok(step) = lyap_adjoint(&ac, &rhs) else {
            break;
        };
        let xn = symmetrize(&step.x);
        let rn = care_residual(a, &g, &q, &xn);
        if !(rn < residual) {
            break;
        }
        newton_steps += 1;
        let gain_ratio = rn / residual;
        x = xn;
        residual = rn;
        if gain_ratio > 0.5 {
            break;
        }
    }

    let ac = a - &g * &x;
    let max_real = super::max_real_eigenvalue(&ac);
    if !(max_real < 0.0) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the computed solution leaves the closed loop with an eigenvalue of real part \
                 {max_real:.3e} >= 0"
            ),
        });
    }
    if !(residual <= settings.residual_tolerance.max(1e-8)) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!("the best solution has scaled residual {residual:.1e}"),
        });
    }
    let chol = nalgebra::Cholesky::new(symmetrize(r)).ok_or(LinalgError::NotPositive {
        what: "R",
        kind: "",
        min_eig: super::min_sym_eigenvalue(r),
    })?;
    let gain = chol.solve(&(b.transpose() * &x));
    Ok(Care {
        x,
        gain,
        residual,
        max_real_closed_loop: max_real,
        sign_iterations: iterations,
        newton_steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn matlab_care_example() {
        let a = dmatrix![-3.0, 2.0; 1.0, 1.0];
        let b = dmatrix![0.0; 1.0];
        let c = dmatrix![1.0, -1.0];
        let q = c.transpose() * &c;
        let r = dmatrix![3.0];
        let s = care(&a, &b, &q, &r).unwrap();
        let want = dmatrix![0.5895, 1.8216; 1.8216, 8.8188];
        assert!((&s.x - want).abs().max() < 1e-4, "{}", s.x);
        let ev = crate::linalg::closed_loop_eigenvalues(&(a - b * &s.gain)).unwrap();
        assert!((ev[0].0 + 3.5026).abs() < 1e-4 && (ev[1].0 + 1.4370).abs() < 1e-4);
    }

    #[test]
    fn scalar_lqr() {
        let s = care(&dmatrix![0.0], &dmatrix![1.0], &dmatrix![10.0], &dmatrix![2.0]).unwrap();
        assert!((s.x[(0, 0)] - 20f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn carex_1_1() {
        let s = care(
            &dmatrix![0.0, 1.0; 0.0, 0.0],
            &dmatrix![0.0; 1.0],
            &dmatrix![1.0, 0.0; 0.0, 2.0],
            &dmatrix![1.0],
        )
        .unwrap();
        assert!((s.x - dmatrix![2.0, 1.0; 1.0, 2.0]).norm() < 1e-12);
    }
}
