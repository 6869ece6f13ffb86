//! Stein (discrete-time Lyapunov) equations `M X M' - X + Q = 0` and `M'XM - X + Q = 0`, by a
//! Bartels–Stewart-type method on the real Schur form.
//!
//! Written by hand: neither `nalgebra` nor `faer` ships a Stein solver. These are the discrete
//! twins of [`super::lyapunov`] (`docs/discrete-time.md`): for a closed loop `M = A + BK` of
//! `x_{k+1} = A x_k + B u_k`, `M'PM - P + Q + K'RK = 0` is the LQ cost matrix and
//! `M'WM - W + C'C = 0` the observability Gramian (the discrete analogues of the paper's
//! eqs. (3) and (5)).
//!
//! **Method** (Barraud 1977; Kitagawa 1977): `M = U T U'` by `nalgebra`'s real Schur
//! decomposition (`T` quasi-upper-triangular, 1x1 and 2x2 diagonal blocks), then
//! `T Y T' - Y + U'QU = 0` is solved column block by column block from the last, and
//! `X = U Y U'`. For the column block `J` (columns after it known), with
//! `G = Y(:, >J) T(J, >J)'` the equation reads `T Z T_JJ' - Z = -F(:, J) - T G` for
//! `Z = Y(:, J)`, and `Z` follows by back substitution over the row blocks `I`:
//! `T_II Z_I T_JJ' - Z_I = D_I - sum_{K > I} T_IK (Z_K T_JJ')`, each a Kronecker system
//! `(T_JJ (x) T_II - I) vec(Z_I) = vec(D_I)` of order at most 4 (complete pivoting). About
//! `1.5 n^3` flops for the triangular stage plus the four products with `U`; the Schur
//! decomposition dominates (it is unblocked in `nalgebra`: ~0.3 s at n = 500).
//!
//! The operator `X -> M X M' - X` is singular exactly when `M` has eigenvalues with
//! `l_i l_j = 1`; such a pivot (below `64 eps` times the largest entry of the small system) is
//! the typed error
//! [`LinalgError::SteinSingular`]. Every solution carries its relative residual, recomputed from
//! `M`, like [`super::Lyapunov`].
//!
//! There is no large-`n` iterative path (the Lyapunov solver's sign function has the Smith /
//! squared-Smith iteration as its discrete analogue, which needs `log2(log eps / log rho(M))`
//! doublings and is not backward stable; it does not beat the Schur route below n ~ 1000 for
//! spectral radii near 1).

use super::schur::{
    RealSchur, axpy, block_eigenvalues, blocks, diag_block, kron_system, real_schur, solve_pivoted,
};
use super::{LinalgError, SolvedEquation, check_finite, check_square};
use crate::Mat;

/// Which algorithm produced a Stein solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SteinMethod {
    /// Bartels–Stewart-type back substitution on the real Schur form.
    BartelsStewart,
}

/// A solved Stein equation with its evidence (the discrete twin of [`super::Lyapunov`]):
/// [`SolvedEquation::residual`] is the relative residual
/// `||M X M' - X + Q||_F / (||M||_F^2 ||X||_F + ||X||_F + ||Q||_F)` of the equation actually
/// solved (for [`stein_adjoint`], of `M'XM - X + Q = 0`).
pub type Stein = SolvedEquation<SteinMethod>;

/// Solve `M X M' - X + Q = 0` (MATLAB's `dlyap(M, Q)` convention; the controllability form).
///
/// Fails with [`LinalgError::SteinSingular`] when `M` has eigenvalues with `l_i l_j ~ 1`. When
/// `Q` is symmetric the returned `X` is exactly symmetric.
pub fn stein(m: &Mat, q: &Mat) -> Result<Stein, LinalgError> {
    SteinSolver::new(m)?.solve(q)
}

/// Solve `M'XM - X + Q = 0` (the observability / cost form: the discrete eqs. (3) and (5)).
pub fn stein_adjoint(m: &Mat, q: &Mat) -> Result<Stein, LinalgError> {
    SteinSolver::adjoint(m)?.solve(q)
}

/// Relative residual of `M X M' - X + Q = 0` (see [`Stein::residual`]).
pub fn stein_residual(m: &Mat, x: &Mat, q: &Mat) -> f64 {
    let mx = super::dense::matmul(m, x);
    let r = super::dense::matmul(&mx, &m.transpose()) - x + q;
    let mn = m.norm();
    let scale = mn * mn * x.norm() + x.norm() + q.norm();
    if scale == 0.0 { 0.0 } else { r.norm() / scale }
}

/// A factorised Stein operator `X -> M X M' - X`, reusable for several right-hand sides.
///
/// `SteinSolver::new(m)?.solve(q)` is [`stein`]; `SteinSolver::adjoint(m)` serves
/// `M'XM - X + Q = 0` like [`stein_adjoint`]; [`SteinSolver::pair`] builds both from one Schur
/// decomposition.
#[derive(Debug, Clone)]
pub struct SteinSolver {
    /// The `M` of `M X M' - X + Q = 0` (already transposed for [`SteinSolver::adjoint`]).
    m: Mat,
    /// Schur vectors: `M = U T U'`.
    u: Mat,
    /// Quasi-upper-triangular Schur factor.
    t: Mat,
}

impl SteinSolver {
    /// Factorise `M` for `M X M' - X + Q = 0`.
    pub fn new(m: &Mat) -> Result<Self, LinalgError> {
        check_input(m)?;
        Self::from_owned(m.clone())
    }

    /// Factorise `M` for the adjoint equation `M'XM - X + Q = 0`.
    pub fn adjoint(m: &Mat) -> Result<Self, LinalgError> {
        check_input(m)?;
        Self::from_owned(m.transpose())
    }

    /// Factorise `M` once for both `M X M' - X + Q = 0` and `M'XM - X + Q = 0`; returns
    /// `(forward, adjoint)`.
    ///
    /// One real Schur form `M = U T U'` serves both: with `J` the reversal permutation,
    /// `M' = (U J) (J T' J) (U J)'` and `J T' J` is again quasi-upper-triangular (the same 2x2
    /// blocks in reverse order), so the adjoint costs an `O(n^2)` copy.
    pub fn pair(m: &Mat) -> Result<(Self, Self), LinalgError> {
        check_input(m)?;
        let forward = Self::from_owned(m.clone())?;
        let n = m.nrows();
        let rev = |i: usize| n - 1 - i;
        let adjoint = Self {
            m: m.transpose(),
            u: Mat::from_fn(n, n, |i, j| forward.u[(i, rev(j))]),
            t: Mat::from_fn(n, n, |i, j| forward.t[(rev(j), rev(i))]),
        };
        Ok((forward, adjoint))
    }

    fn from_owned(m: Mat) -> Result<Self, LinalgError> {
        let n = m.nrows();
        if n == 0 {
            return Ok(Self {
                m,
                u: Mat::zeros(0, 0),
                t: Mat::zeros(0, 0),
            });
        }
        let RealSchur { u, t } = real_schur(&m, "real Schur decomposition (Stein)")?;
        Ok(Self { m, u, t })
    }

    /// Order of `M`.
    pub fn dim(&self) -> usize {
        self.m.nrows()
    }

    /// Spectral radius of `M`, read off the Schur form's diagonal blocks.
    pub fn spectral_radius(&self) -> f64 {
        spectral_radius_quasi_triangular(&self.t)
    }

    /// Whether `M` is Schur stable (spectral radius < 1), read off the Schur form.
    pub fn is_schur_stable(&self) -> bool {
        self.spectral_radius() < 1.0
    }

    /// The eigenvalues of `M` read off the Schur form (unsorted; the same for
    /// [`SteinSolver::adjoint`]); `None` when one is not finite.
    pub fn schur_eigenvalues(&self) -> Option<Vec<(f64, f64)>> {
        let ev = block_eigenvalues(&self.t);
        (ev.iter().all(|e| e.0.is_finite() && e.1.is_finite())
            && super::eig::consistent_with_trace(&self.m, &ev))
        .then_some(ev)
    }

    /// Solve the factorised equation for the right-hand side `Q`.
    pub fn solve(&self, q: &Mat) -> Result<Stein, LinalgError> {
        let n = self.dim();
        check_square(q, n, "Q (Stein)")?;
        check_finite(q, "Q (Stein)")?;
        if n == 0 {
            return Ok(Stein {
                x: Mat::zeros(0, 0),
                residual: 0.0,
                method: SteinMethod::BartelsStewart,
            });
        }
        let symmetric = (q - q.transpose()).norm() <= 1e-14 * q.norm();
        let mm = super::dense::matmul;
        let u = &self.u;
        let f = mm(&mm(&u.transpose(), q), u);
        let f = if symmetric { super::symmetrize(&f) } else { f };
        let y = solve_quasi_triangular(&self.t, &f)?;
        let uy = mm(u, &y);
        let x = if symmetric {
            // Y is symmetric (to rounding): U Y U' = U (U Y)'.
            super::symmetrize(&mm(u, &uy.transpose()))
        } else {
            mm(&uy, &u.transpose())
        };
        if !super::is_finite(&x) {
            return Err(LinalgError::SteinSingular);
        }
        let residual = stein_residual(&self.m, &x, q);
        Ok(Stein {
            x,
            residual,
            method: SteinMethod::BartelsStewart,
        })
    }
}

fn check_input(m: &Mat) -> Result<(), LinalgError> {
    check_square(m, m.nrows(), "M (Stein)")?;
    check_finite(m, "M (Stein)")
}

/// Largest eigenvalue modulus of a real quasi-upper-triangular matrix (0 when empty).
fn spectral_radius_quasi_triangular(t: &Mat) -> f64 {
    block_eigenvalues(t)
        .iter()
        .map(|&(re, im)| re.hypot(im))
        .fold(0.0, f64::max)
}

/// Solve `T Y T' - Y + F = 0` for quasi-upper-triangular `T` on the column-major storage (module
/// docs), column block by column block from the last.
fn solve_quasi_triangular(t: &Mat, f: &Mat) -> Result<Mat, LinalgError> {
    let n = t.nrows();
    let bl = blocks(t);
    let ts = t.as_slice();
    // `y` holds the right-hand side -F and is overwritten by the solution.
    let mut y: Vec<f64> = f.as_slice().iter().map(|v| -v).collect();
    let mut g = vec![0.0; 2 * n];
    let mut tg = vec![0.0; 2 * n];
    for &(j0, sj) in bl.iter().rev() {
        let after = j0 + sj;
        let (head, tail) = y.split_at_mut(after * n);
        let cols = &mut head[j0 * n..];
        // G(:, jj) = sum_{l >= after} Y(:, l) T(j0 + jj, l)
        g[..sj * n].iter_mut().for_each(|v| *v = 0.0);
        for l in after..n {
            let yl = &tail[(l - after) * n..(l - after + 1) * n];
            for jj in 0..sj {
                let coef = ts[(j0 + jj) + l * n];
                if coef != 0.0 {
                    axpy(coef, yl, &mut g[jj * n..(jj + 1) * n]);
                }
            }
        }
        // D = rhs(:, J) - T G (T quasi-upper: column k has rows 0..=k+1).
        if after < n {
            tg[..sj * n].iter_mut().for_each(|v| *v = 0.0);
            for jj in 0..sj {
                let gcol = &g[jj * n..(jj + 1) * n];
                let out = &mut tg[jj * n..(jj + 1) * n];
                for (k, &gk) in gcol.iter().enumerate() {
                    if gk != 0.0 {
                        let rows = (k + 2).min(n);
                        axpy(gk, &ts[k * n..k * n + rows], &mut out[..rows]);
                    }
                }
            }
            for (c, v) in cols[..sj * n].iter_mut().zip(&tg[..sj * n]) {
                *c -= v;
            }
        }
        let tjj = diag_block(ts, n, j0, sj);
        // Back substitution over the row blocks, last first.
        for &(i0, si) in bl.iter().rev() {
            let tii = diag_block(ts, n, i0, si);
            let mut r = [0.0; 4];
            for b in 0..sj {
                for i in 0..si {
                    r[b * si + i] = cols[b * n + i0 + i];
                }
            }
            small_stein(&tii, si, &tjj, sj, &mut r)?;
            for b in 0..sj {
                for i in 0..si {
                    cols[b * n + i0 + i] = r[b * si + i];
                }
            }
            if i0 == 0 {
                continue;
            }
            // W = Z_I T_JJ' (si x sj); rhs(0..i0, :) -= T(0..i0, I) W.
            let mut w = [0.0; 4];
            for b in 0..sj {
                for i in 0..si {
                    let mut s = 0.0;
                    for a in 0..sj {
                        s += r[a * si + i] * tjj[b * 2 + a];
                    }
                    w[b * si + i] = s;
                }
            }
            for b in 0..sj {
                for i in 0..si {
                    let coef = w[b * si + i];
                    if coef != 0.0 {
                        let tcol = &ts[(i0 + i) * n..(i0 + i) * n + i0];
                        axpy(-coef, tcol, &mut cols[b * n..b * n + i0]);
                    }
                }
            }
        }
    }
    Ok(Mat::from_vec(n, n, y))
}

/// Solve `Tii Z Tjj' - Z = R` (orders `si, sj <= 2`; blocks row-major as `[t00, t01, t10, t11]`,
/// `R`/`Z` as `vec` in `r`) through `(Tjj (x) Tii - I) vec(Z) = vec(R)`, by Gaussian elimination
/// with complete pivoting. A pivot below `64 eps` times the largest entry of the system (as
/// LAPACK's `dlasy2`) means `l_i l_j ~ 1`: [`LinalgError::SteinSingular`].
fn small_stein(
    tii: &[f64; 4],
    si: usize,
    tjj: &[f64; 4],
    sj: usize,
    r: &mut [f64; 4],
) -> Result<(), LinalgError> {
    let amax = |t: &[f64; 4]| t.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tol = 64.0 * f64::EPSILON * (amax(tii) * amax(tjj)).max(1.0);
    if si == 1 && sj == 1 {
        let d = tii[0] * tjj[0] - 1.0;
        if !(d.abs() > tol) {
            return Err(LinalgError::SteinSingular);
        }
        r[0] /= d;
        return Ok(());
    }
    // Row (b, i) <-> Z(i, b); column (a, j) <-> Z(j, a): Tjj(b, a) Tii(i, j) - delta.
    let m = kron_system(tii, si, tjj, sj, |tij, tba, ab, ij| {
        tba * tij - f64::from(u8::from(ab && ij))
    });
    if solve_pivoted(m, si * sj, r, tol) {
        Ok(())
    } else {
        Err(LinalgError::SteinSingular)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    /// A matrix with real eigenvalues and complex pairs, spectral radius < 1.
    fn mixed(n: usize, seed: f64) -> Mat {
        Mat::from_fn(n, n, |i, j| {
            let (x, y) = (i as f64, j as f64);
            0.25 * (seed * x + 0.7 * y).sin()
                + if i == j { 0.3 } else { 0.0 }
                + if j == i + 1 { 0.4 } else { 0.0 }
                - if i == j + 1 { 0.4 } else { 0.0 }
        }) / 1.5
    }

    /// Scalar closed form `x = q / (1 - m^2)` (also for `|m| > 1`, where the series diverges but
    /// the equation is still uniquely solvable).
    #[test]
    fn scalar_closed_form() {
        for (m, q) in [(0.5, 1.0), (-0.9, 2.0), (2.0, 3.0), (0.0, 1.5)] {
            let s = stein(&dmatrix![m], &dmatrix![q]).unwrap();
            let want = q / (1.0 - m * m);
            assert!((s.x[(0, 0)] - want).abs() <= 1e-15 * want.abs(), "{m}");
            let s = stein_adjoint(&dmatrix![m], &dmatrix![q]).unwrap();
            assert!((s.x[(0, 0)] - want).abs() <= 1e-15 * want.abs(), "{m}");
        }
    }

    #[test]
    fn forward_and_adjoint_residuals_with_complex_blocks() {
        for (n, seed) in [
            (1usize, 1.0),
            (2, 2.0),
            (5, 3.0),
            (9, 4.0),
            (17, 5.0),
            (40, 6.0),
        ] {
            let m = mixed(n, seed);
            let s = SteinSolver::new(&m).unwrap();
            let q_gen = Mat::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 - 2.0);
            let q_sym = &q_gen + q_gen.transpose();
            for q in [&q_gen, &q_sym] {
                let x = s.solve(q).unwrap();
                let r = stein_residual(&m, &x.x, q);
                assert!(r < 1e-14, "n = {n}: {r:.2e}");
                assert!((x.residual - r).abs() < 1e-16);
                let xa = stein_adjoint(&m, q).unwrap();
                let ra = stein_residual(&m.transpose(), &xa.x, q);
                assert!(ra < 1e-14, "n = {n}: adjoint {ra:.2e}");
            }
            assert_eq!(
                stein(&m, &q_sym).unwrap().x,
                stein(&m, &q_sym).unwrap().x.transpose()
            );
        }
    }

    #[test]
    fn pair_shares_the_schur_form() {
        let n = 11;
        let m = mixed(n, 1.3) * 1.8; // some eigenvalues outside the unit disc
        let (fwd, adj) = SteinSolver::pair(&m).unwrap();
        assert!(
            blocks(&fwd.t).iter().any(|&(_, s)| s == 2),
            "no complex pair"
        );
        assert_eq!(fwd.spectral_radius(), adj.spectral_radius());
        let q = Mat::from_fn(n, n, |i, j| 1.0 / (1.0 + (i + j) as f64));
        let xf = fwd.solve(&q).unwrap().x;
        let xa = adj.solve(&q).unwrap().x;
        assert!(stein_residual(&m, &xf, &q) < 1e-13);
        assert!(stein_residual(&m.transpose(), &xa, &q) < 1e-13);
        let xa2 = stein_adjoint(&m, &q).unwrap().x;
        assert!((&xa - &xa2).norm() <= 1e-12 * xa2.norm());
    }

    #[test]
    fn spectral_radius_from_schur() {
        // Rotation by 0.3 rad scaled by 0.9, and a real eigenvalue -0.95.
        let (c, s) = (0.3f64.cos() * 0.9, 0.3f64.sin() * 0.9);
        let m = dmatrix![c, -s, 0.1; s, c, 0.2; 0.0, 0.0, -0.95];
        let solver = SteinSolver::new(&m).unwrap();
        assert!((solver.spectral_radius() - 0.95).abs() < 1e-14);
        assert!(solver.is_schur_stable());
        let solver = SteinSolver::new(&(m * 1.1)).unwrap();
        assert!(!solver.is_schur_stable());
    }

    #[test]
    fn empty_matrices() {
        let e = Mat::zeros(0, 0);
        assert_eq!(stein(&e, &e).unwrap().x.shape(), (0, 0));
        let (f, a) = SteinSolver::pair(&e).unwrap();
        assert_eq!(a.solve(&e).unwrap().x.shape(), (0, 0));
        assert_eq!(f.spectral_radius(), 0.0);
    }

    #[test]
    fn singular_operator_is_an_error() {
        // Eigenvalues 2 and 1/2: l1 l2 = 1.
        let m = dmatrix![2.0, 1.0; 0.0, 0.5];
        assert_eq!(
            stein(&m, &Mat::identity(2, 2)).unwrap_err(),
            LinalgError::SteinSingular
        );
        // A rotation (|l| = 1: l conj(l) = 1).
        let m = dmatrix![0.6, -0.8; 0.8, 0.6];
        assert_eq!(
            stein_adjoint(&m, &Mat::identity(2, 2)).unwrap_err(),
            LinalgError::SteinSingular
        );
        // Eigenvalue -1 (l^2 = 1).
        assert_eq!(
            stein(&dmatrix![-1.0], &dmatrix![1.0]).unwrap_err(),
            LinalgError::SteinSingular
        );
    }
}
