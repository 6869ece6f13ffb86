//! Continuous Lyapunov equations `A X + X A' + Q = 0`: Bartels–Stewart, and the matrix sign
//! function for large Hurwitz `A`.
//!
//! Written by hand: neither `nalgebra` nor `faer` ships a Lyapunov/Sylvester solver.
//!
//! - **Bartels–Stewart** (the reference method, backward stable, any `A` without eigenvalue pairs
//!   `l_i + l_j = 0`): the real Schur form `A = U T U'` ([`super::schur::real_schur`]: nalgebra's
//!   Francis QR below n = 64, faer's blocked Hessenberg reduction and multishift QR above); the
//!   quasi-triangular equation `T Y + Y T' + U'QU = 0` is solved column block by column block
//!   (1x1 and 2x2 diagonal blocks, each a Kronecker system of order at most 4, solved on the
//!   stack) below [`RECSY_MIN_N`], by the recursive blocked solver of [`super::recsy`] (level 3,
//!   faer products) above; and `X = U Y U'`.
//! - **Sign function** (Roberts 1971; used when `A` is Hurwitz and
//!   [`SIGN_MIN_N`] `<= n <` [`SIGN_MAX_N`]): the Newton iteration
//!   `A_{k+1} = (c A_k + A_k^-1 / c) / 2`, `Q_{k+1} = (c Q_k + A_k^-1 Q_k A_k^-T / c) / 2`
//!   (determinant scaling `c = |det A_k|^(-1/n)`) converges quadratically to `A_inf = -I`,
//!   `Q_inf = 2X`. It is all LU inverses and products, which `faer` runs blocked and in parallel:
//!   faster than Bartels–Stewart in that range, but each right-hand side costs a product pair per
//!   iterate, so from [`SIGN_MAX_N`] on the blocked Schur form wins. It is not backward stable
//!   for far-from-normal `A`, so every result is residual-checked, refined by defect correction
//!   with the same stored iterates, and recomputed by Bartels–Stewart if the residual stays
//!   above [`SIGN_ACCEPT_RESIDUAL`].
//!
//! [`LyapunovSolver`] keeps the factorisation of `A` (the Schur form, or the sign iterates
//! `(c_k, A_k^-1)`), so several right-hand sides with the same `A` (a closed loop's cost and
//! Gramian) pay for it once.

use super::dense::{as_faer, from_faer};
use super::schur::{
    RealSchur, axpy, block_eigenvalues, diag_block, kron_system, real_schur, solve_pivoted,
};
use super::{LinalgError, SolvedEquation, check_finite, check_square};
use crate::Mat;
use std::sync::{Arc, OnceLock};

/// Smallest order at which a Hurwitz `A` is solved by the sign function (measured crossover;
/// below it the Schur decomposition is cheap and Bartels–Stewart, backward stable for any `A`,
/// is the safer choice).
pub const SIGN_MIN_N: usize = 160;
/// Order from which Bartels–Stewart, with faer's blocked Schur form and the recursive blocked
/// triangular solver ([`RECSY_MIN_N`]), is again the first choice for Hurwitz `A` (measured
/// twice at load 6-9 on the 2-core machine, so roughly: n = 500, sign function 0.13-0.21 s +
/// 0.07-0.2 s per right-hand side against Schur 0.25 s + 0.03-0.1 s; n = 1000, sign 1.2 s +
/// 1.15 s per right-hand side against Schur 1.5 s + 0.45-0.7 s). The sign function serves
/// `SIGN_MIN_N <= n < SIGN_MAX_N`.
pub const SIGN_MAX_N: usize = 700;
/// A sign-function solution whose relative residual exceeds this after refinement is recomputed
/// by Bartels–Stewart.
pub const SIGN_ACCEPT_RESIDUAL: f64 = 1e-12;
/// Sign-function results are refined (defect correction) while their residual exceeds this.
const SIGN_REFINE_ABOVE: f64 = 1e-14;
/// Order from which the triangular stage of Bartels–Stewart is the recursive blocked solver of
/// [`super::recsy`] (level 3) instead of the column-block kernel (level 2).
pub const RECSY_MIN_N: usize = 128;
/// Iteration cap of the sign function (it needs ~6-12 steps when it converges at all).
const SIGN_MAX_ITERATIONS: usize = 60;

/// Which algorithm produced a Lyapunov solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LyapunovMethod {
    /// Bartels–Stewart on the real Schur form.
    BartelsStewart,
    /// Scaled Newton iteration for the matrix sign function (Hurwitz `A` only).
    SignFunction,
}

/// A solved Lyapunov equation with its evidence: [`SolvedEquation::residual`] is the relative
/// residual `||A X + X A' + Q||_F / (2 ||A||_F ||X||_F + ||Q||_F)` of the equation actually
/// solved (for [`lyap_adjoint`], of `A'X + XA + Q = 0`).
pub type Lyapunov = SolvedEquation<LyapunovMethod>;

/// Solve `A X + X A' + Q = 0` (MATLAB's `lyap(A, Q)` convention).
///
/// Fails with [`LinalgError::LyapunovSingular`] when `A` has eigenvalues `l_i + l_j ~ 0`. When `Q`
/// is symmetric the returned `X` is exactly symmetric.
pub fn lyap(a: &Mat, q: &Mat) -> Result<Lyapunov, LinalgError> {
    LyapunovSolver::new(a)?.solve(q)
}

/// Solve `A' X + X A + Q = 0` (the observability / cost form used by the paper's eqs. (3), (5)).
pub fn lyap_adjoint(a: &Mat, q: &Mat) -> Result<Lyapunov, LinalgError> {
    LyapunovSolver::adjoint(a)?.solve(q)
}

/// Relative residual of `A X + X A' + Q = 0`.
pub fn lyap_residual(a: &Mat, x: &Mat, q: &Mat) -> f64 {
    let r = super::dense::matmul(a, x) + super::dense::matmul(x, &a.transpose()) + q;
    let scale = 2.0 * a.norm() * x.norm() + q.norm();
    if scale == 0.0 { 0.0 } else { r.norm() / scale }
}

/// A factorised Lyapunov operator `X -> A X + X A'`, reusable for several right-hand sides.
///
/// `LyapunovSolver::new(a)?.solve(q)` is [`lyap`]; `LyapunovSolver::adjoint(a)` serves
/// `A'X + XA + Q = 0` like [`lyap_adjoint`].
#[derive(Debug)]
pub struct LyapunovSolver {
    /// The `A` of `A X + X A' + Q = 0` (already transposed for [`LyapunovSolver::adjoint`]).
    a: Mat,
    /// Sign-function iterates when `A` is large and Hurwitz (shared by the two solvers of
    /// [`LyapunovSolver::pair`]).
    sign: Option<Arc<SignIterates>>,
    /// The shared iterates are those of `A'` (their inverses are used transposed).
    sign_transposed: bool,
    /// Real Schur form, computed eagerly when the sign function is not used, lazily for fallback.
    schur: OnceLock<Result<RealSchur, LinalgError>>,
}

#[derive(Debug)]
struct SignIterates {
    /// `(c_k, A_k^-1)` of every Newton step.
    steps: Vec<(f64, faer::Mat<f64>)>,
}

impl LyapunovSolver {
    /// Factorise `A` for `A X + X A' + Q = 0`.
    pub fn new(a: &Mat) -> Result<Self, LinalgError> {
        let n = a.nrows();
        check_square(a, n, "A (Lyapunov)")?;
        check_finite(a, "A (Lyapunov)")?;
        Self::from_owned(a.clone())
    }

    /// Factorise `A` for the adjoint equation `A'X + XA + Q = 0`.
    pub fn adjoint(a: &Mat) -> Result<Self, LinalgError> {
        let n = a.nrows();
        check_square(a, n, "A (Lyapunov)")?;
        check_finite(a, "A (Lyapunov)")?;
        Self::from_owned(a.transpose())
    }

    /// Factorise `A` for `A X + X A' + Q = 0` with a chosen method, whatever the size (for
    /// cross-checks and benchmarks). The sign function fails with
    /// [`LinalgError::NotConverged`] unless `A` is Hurwitz; its solutions still fall back to
    /// Bartels–Stewart when their residual is poor.
    pub fn with_method(a: &Mat, method: LyapunovMethod) -> Result<Self, LinalgError> {
        let n = a.nrows();
        check_square(a, n, "A (Lyapunov)")?;
        check_finite(a, "A (Lyapunov)")?;
        let sign = match method {
            LyapunovMethod::SignFunction => Some(Arc::new(sign_iterates(a).ok_or(
                LinalgError::NotConverged {
                    what: "sign-function Lyapunov iteration (A not Hurwitz?)",
                    iterations: SIGN_MAX_ITERATIONS,
                },
            )?)),
            LyapunovMethod::BartelsStewart => None,
        };
        let solver = Self {
            a: a.clone(),
            sign,
            sign_transposed: false,
            schur: OnceLock::new(),
        };
        if solver.sign.is_none() {
            solver.schur()?;
        }
        Ok(solver)
    }

    /// Factorise `A` once for both `A X + X A' + Q = 0` and `A'X + XA + Q = 0`; returns
    /// `(forward, adjoint)`, equivalent to `(LyapunovSolver::new(a)?, LyapunovSolver::adjoint(a)?)`.
    ///
    /// Outside [`SIGN_MIN_N`]`..`[`SIGN_MAX_N`] one real Schur form `A = U T U'` serves both:
    /// with `J` the reversal permutation, `A' = (U J) (J T' J) (U J)'` and `J T' J` is again
    /// quasi-upper-triangular (same 2x2 blocks, in reverse order), so the adjoint costs an
    /// `O(n^2)` copy instead of a second Schur decomposition (the dominant cost of a solver). In
    /// that range one sign iteration serves both: the iterates of `A'` are the transposes of
    /// those of `A` (`(A_k')^-1 = (A_k^-1)'`), so the adjoint solver reads the same inverses
    /// transposed; when `A` is not Hurwitz both share one Schur form as above.
    pub fn pair(a: &Mat) -> Result<(Self, Self), LinalgError> {
        let n = a.nrows();
        check_square(a, n, "A (Lyapunov)")?;
        check_finite(a, "A (Lyapunov)")?;
        let sign_pair = |sign: Arc<SignIterates>| {
            let forward = Self {
                a: a.clone(),
                sign: Some(Arc::clone(&sign)),
                sign_transposed: false,
                schur: OnceLock::new(),
            };
            let adjoint = Self {
                a: a.transpose(),
                sign: Some(sign),
                sign_transposed: true,
                schur: OnceLock::new(),
            };
            (forward, adjoint)
        };
        if uses_sign(n)
            && let Some(sign) = sign_iterates(a).map(Arc::new)
        {
            return Ok(sign_pair(sign));
        }
        // Outside the sign function's range: the Schur form, or the sign function when the QR
        // iteration does not converge (nalgebra's fails on Penzl's heat closed loops at
        // n = 100) and A is Hurwitz.
        let RealSchur { u, t } = match real_schur(a, "real Schur decomposition") {
            Ok(s) => s,
            Err(e) => {
                return sign_iterates(a).map(|s| sign_pair(Arc::new(s))).ok_or(e);
            }
        };
        let rev = |i: usize| n - 1 - i;
        let t_adj = Mat::from_fn(n, n, |i, j| t[(rev(j), rev(i))]);
        let u_adj = Mat::from_fn(n, n, |i, j| u[(i, rev(j))]);
        let adjoint = Self {
            a: a.transpose(),
            sign: None,
            sign_transposed: false,
            schur: OnceLock::from(Ok(RealSchur { u: u_adj, t: t_adj })),
        };
        let forward = Self {
            a: a.clone(),
            sign: None,
            sign_transposed: false,
            schur: OnceLock::from(Ok(RealSchur { u, t })),
        };
        Ok((forward, adjoint))
    }

    fn from_owned(a: Mat) -> Result<Self, LinalgError> {
        let sign = if uses_sign(a.nrows()) {
            sign_iterates(&a).map(Arc::new)
        } else {
            None
        };
        let mut solver = Self {
            a,
            sign,
            sign_transposed: false,
            schur: OnceLock::new(),
        };
        if solver.sign.is_none()
            && let Err(e) = solver.schur()
        {
            // nalgebra's Francis QR did not converge: the sign function, when A is Hurwitz.
            solver.sign = Some(Arc::new(sign_iterates(&solver.a).ok_or(e)?));
        }
        Ok(solver)
    }

    /// Order of `A`.
    pub fn dim(&self) -> usize {
        self.a.nrows()
    }

    /// The method [`LyapunovSolver::solve`] tries first.
    pub fn method(&self) -> LyapunovMethod {
        if self.sign.is_some() {
            LyapunovMethod::SignFunction
        } else {
            LyapunovMethod::BartelsStewart
        }
    }

    /// Whether `A` is Hurwitz: known from the sign iteration (it converged to `-I`) or read off
    /// the Schur form's diagonal blocks.
    pub fn is_hurwitz(&self) -> bool {
        if self.sign.is_some() {
            return true;
        }
        match self.schur() {
            Ok(s) => max_real_quasi_triangular(&s.t) < 0.0,
            Err(_) => false,
        }
    }

    fn schur(&self) -> Result<&RealSchur, LinalgError> {
        self.schur
            .get_or_init(|| real_schur(&self.a, "real Schur decomposition"))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// The eigenvalues of `A` read off the real Schur form when this solver has computed one
    /// (unsorted; the same for [`LyapunovSolver::adjoint`]), so that a caller needs no second
    /// eigenvalue decomposition; `None` for the sign-function iterates or non-finite values.
    pub fn schur_eigenvalues(&self) -> Option<Vec<(f64, f64)>> {
        let schur = self.schur.get()?.as_ref().ok()?;
        let ev = block_eigenvalues(&schur.t);
        (ev.iter().all(|e| e.0.is_finite() && e.1.is_finite())
            && super::eig::consistent_with_trace(&self.a, &ev))
        .then_some(ev)
    }

    /// Solve the factorised equation for the right-hand side `Q`.
    pub fn solve(&self, q: &Mat) -> Result<Lyapunov, LinalgError> {
        let n = self.dim();
        check_square(q, n, "Q (Lyapunov)")?;
        check_finite(q, "Q (Lyapunov)")?;
        if n == 0 {
            return Ok(Lyapunov {
                x: Mat::zeros(0, 0),
                residual: 0.0,
                method: LyapunovMethod::BartelsStewart,
            });
        }
        let symmetric = (q - q.transpose()).norm() <= 1e-14 * q.norm();
        if let Some(sign) = &self.sign
            && let Some(sol) = self.solve_sign(sign, q, symmetric)
            && sol.residual <= SIGN_ACCEPT_RESIDUAL
        {
            return Ok(sol);
        }
        self.solve_schur(q, symmetric)
    }

    /// The solution alone, without its residual (a matrix product and four norms, a sixth of a
    /// solve at n = 1000), for intermediate solves whose results are verified later (the dual
    /// search's steps: its answer's metrics are recomputed with residuals). Bartels–Stewart when
    /// this solver has a Schur form; otherwise [`LyapunovSolver::solve`], whose sign-function path
    /// needs the residual to accept its result.
    pub fn solve_unverified(&self, q: &Mat) -> Result<Mat, LinalgError> {
        let n = self.dim();
        check_square(q, n, "Q (Lyapunov)")?;
        check_finite(q, "Q (Lyapunov)")?;
        if self.sign.is_some() || n == 0 {
            return self.solve(q).map(|s| s.x);
        }
        let symmetric = (q - q.transpose()).norm() <= 1e-14 * q.norm();
        self.schur_solution(q, symmetric)
    }

    fn schur_solution(&self, q: &Mat, symmetric: bool) -> Result<Mat, LinalgError> {
        let RealSchur { u, t } = self.schur()?;
        let x = if t.nrows() >= RECSY_MIN_N {
            solve_schur_blocked(u, t, q, symmetric)?
        } else {
            solve_schur_small(u, t, q, symmetric)?
        };
        if !super::is_finite(&x) {
            return Err(LinalgError::LyapunovSingular);
        }
        Ok(x)
    }

    fn solve_schur(&self, q: &Mat, symmetric: bool) -> Result<Lyapunov, LinalgError> {
        let x = self.schur_solution(q, symmetric)?;
        let residual = if symmetric {
            // A X + X A' = (A X) + (A X)' for symmetric X: one product instead of two.
            let ax = if x.nrows() < SIGN_MIN_N {
                &self.a * &x
            } else {
                super::dense::matmul(&self.a, &x)
            };
            let r = &ax + ax.transpose() + q;
            let scale = 2.0 * self.a.norm() * x.norm() + q.norm();
            if scale == 0.0 { 0.0 } else { r.norm() / scale }
        } else {
            lyap_residual(&self.a, &x, q)
        };
        Ok(Lyapunov {
            x,
            residual,
            method: LyapunovMethod::BartelsStewart,
        })
    }

    /// Sign-function solution with defect-correction refinement; `None` if it is not finite.
    fn solve_sign(&self, sign: &SignIterates, q: &Mat, symmetric: bool) -> Option<Lyapunov> {
        let a = as_faer(&self.a);
        let qf = as_faer(q);
        let tr = self.sign_transposed;
        let mut x = sign.apply(qf, symmetric, tr);
        let mut res = faer_residual(a, x.as_ref(), qf);
        let mut residual = res.1;
        for _ in 0..3 {
            if residual.is_nan() || residual <= SIGN_REFINE_ABOVE {
                break;
            }
            // A E + E A' + R = 0 with R the residual of X; X + E solves the original equation.
            let e = sign.apply(res.0.as_ref(), symmetric, tr);
            let xn = &x + &e;
            let rn = faer_residual(a, xn.as_ref(), qf);
            if rn.1.is_nan() || rn.1 >= residual {
                break;
            }
            x = xn;
            res = rn;
            residual = res.1;
        }
        if !residual.is_finite() {
            return None;
        }
        let mut x = from_faer(x.as_ref());
        if symmetric {
            x = super::symmetrize(&x);
        }
        Some(Lyapunov {
            x,
            residual,
            method: LyapunovMethod::SignFunction,
        })
    }
}

impl SignIterates {
    /// Run the `Q` recursion through the stored iterates and return `X = Q_inf / 2`. For
    /// symmetric `Q` only the lower half of `A_k^-1 Q_k A_k^-T` is formed (a quarter fewer flops).
    /// `transposed`: run it for `A'` (whose iterates' inverses are the transposes of these).
    fn apply(&self, q: faer::MatRef<'_, f64>, symmetric: bool, transposed: bool) -> faer::Mat<f64> {
        use faer::linalg::matmul::triangular::{self, BlockStructure};
        let n = q.nrows();
        let par = super::dense::par_for(n);
        let mut qk = q.to_owned();
        let mut t = faer::Mat::<f64>::zeros(n, n);
        let mut m = faer::Mat::<f64>::zeros(n, n);
        for (c, inv) in &self.steps {
            let inv = if transposed {
                inv.as_ref().transpose()
            } else {
                inv.as_ref()
            };
            faer::linalg::matmul::matmul(t.as_mut(), faer::Accum::Replace, inv, &qk, 1.0, par);
            if symmetric {
                triangular::matmul(
                    m.as_mut(),
                    BlockStructure::TriangularLower,
                    faer::Accum::Replace,
                    &t,
                    BlockStructure::Rectangular,
                    inv.transpose(),
                    BlockStructure::Rectangular,
                    1.0,
                    par,
                );
                super::dense::mirror_lower(&mut m);
            } else {
                faer::linalg::matmul::matmul(
                    m.as_mut(),
                    faer::Accum::Replace,
                    &t,
                    inv.transpose(),
                    1.0,
                    par,
                );
            }
            let (hc, hic) = (0.5 * c, 0.5 / c);
            for j in 0..n {
                for (x, y) in qk.col_as_slice_mut(j).iter_mut().zip(m.col_as_slice(j)) {
                    *x = hc * *x + hic * y;
                }
            }
        }
        faer::Scale(0.5) * &qk
    }
}

/// Residual matrix and relative residual of `A X + X A' + Q = 0`, in `faer`.
fn faer_residual(
    a: faer::MatRef<'_, f64>,
    x: faer::MatRef<'_, f64>,
    q: faer::MatRef<'_, f64>,
) -> (faer::Mat<f64>, f64) {
    let r = a * x + x * a.transpose() + q;
    let scale = 2.0 * a.norm_l2() * x.norm_l2() + q.norm_l2();
    let rel = if scale == 0.0 {
        0.0
    } else {
        r.norm_l2() / scale
    };
    (r, rel)
}

/// Scaled Newton sign iteration on `A`; `None` unless it converges to `-I` (`A` Hurwitz).
fn sign_iterates(a: &Mat) -> Option<SignIterates> {
    let n = a.nrows();
    let mut ak = as_faer(a).to_owned();
    let eye = faer::Mat::<f64>::identity(n, n);
    let sqrt_n = (n as f64).sqrt();
    let mut steps = Vec::new();
    let mut scale = true;
    let mut prev_dist = f64::INFINITY;
    let mut last = false;
    for _ in 0..SIGN_MAX_ITERATIONS {
        let (inv, logdet) = super::dense::lu_inverse(ak.as_ref())?;
        let c = if scale {
            (-logdet / n as f64).exp()
        } else {
            1.0
        };
        if !(c.is_finite() && c > 0.0) {
            return None;
        }
        let next = faer::Scale(0.5 * c) * &ak + faer::Scale(0.5 / c) * &inv;
        if !next.norm_l2().is_finite() {
            return None;
        }
        steps.push((c, inv));
        let change = (&next - &ak).norm_l2() / next.norm_l2();
        let dist = (&next + &eye).norm_l2() / sqrt_n;
        ak = next;
        if change < 1e-2 {
            scale = false;
        }
        if last || dist <= 1e-14 {
            return (dist < 1e-9).then_some(SignIterates { steps });
        }
        // Quadratic convergence: once the distance to -I is below 1e-7 one more step reaches
        // rounding level. Stagnation near convergence is the rounding floor.
        if dist < 1e-7 || (prev_dist < 1e-4 && dist > 0.5 * prev_dist) {
            last = true;
        }
        // Converged to a sign matrix other than -I: A is not Hurwitz.
        if change < 1e-10 && dist > 1e-3 {
            return None;
        }
        prev_dist = dist;
    }
    None
}

/// `X = U Y U'` with `T Y + Y T' + U'QU = 0` by the column-block kernels (small `n`).
fn solve_schur_small(u: &Mat, t: &Mat, q: &Mat, symmetric: bool) -> Result<Mat, LinalgError> {
    // nalgebra's product is the faster one at this size (measured 0.08 ms vs 0.14 ms at
    // n = 100; `tr_mul` is 10x slower than an explicit transpose).
    let ut = u.transpose();
    let f = &ut * q * u;
    let y = if symmetric {
        solve_quasi_triangular(t, &super::symmetrize(&f), true)?
    } else {
        solve_quasi_triangular(t, &f, false)?
    };
    let uy = u * &y;
    Ok(if symmetric {
        // Y is symmetric too: U Y U' = U (U Y)'.
        super::symmetrize(&(u * uy.transpose()))
    } else {
        uy * ut
    })
}

/// `X = U Y U'` with `T Y + Y T' + U'QU = 0` by the recursive blocked solver of
/// [`super::recsy`] and faer's parallel products (large `n`). For symmetric `Q` the outer
/// products form only lower triangles (`3n^3` instead of `4n^3` flops each way).
fn solve_schur_blocked(u: &Mat, t: &Mat, q: &Mat, symmetric: bool) -> Result<Mat, LinalgError> {
    use faer::linalg::matmul::{matmul, triangular};
    let n = t.nrows();
    let par = super::dense::par_for(n);
    let (uf, qf, tf) = (as_faer(u), as_faer(q), as_faer(t));
    let tol = triangular_tol(t);
    let mut tmp = faer::Mat::<f64>::zeros(n, n);
    let mut y = faer::Mat::<f64>::zeros(n, n);
    // Y <- -U'QU, then T Y + Y T' = -U'QU in place.
    matmul(tmp.as_mut(), faer::Accum::Replace, qf, uf, 1.0, par);
    if symmetric {
        triangular::matmul(
            y.as_mut(),
            triangular::BlockStructure::TriangularLower,
            faer::Accum::Replace,
            uf.transpose(),
            triangular::BlockStructure::Rectangular,
            &tmp,
            triangular::BlockStructure::Rectangular,
            -1.0,
            par,
        );
        super::dense::mirror_lower(&mut y);
        super::recsy::lyap_sym(tf, y.as_mut(), tol, par)?;
    } else {
        matmul(
            y.as_mut(),
            faer::Accum::Replace,
            uf.transpose(),
            &tmp,
            -1.0,
            par,
        );
        super::recsy::sylvester(tf, tf, y.as_mut(), tol, par)?;
    }
    matmul(tmp.as_mut(), faer::Accum::Replace, uf, &y, 1.0, par);
    let mut x = faer::Mat::<f64>::zeros(n, n);
    if symmetric {
        triangular::matmul(
            x.as_mut(),
            triangular::BlockStructure::TriangularLower,
            faer::Accum::Replace,
            &tmp,
            triangular::BlockStructure::Rectangular,
            uf.transpose(),
            triangular::BlockStructure::Rectangular,
            1.0,
            par,
        );
        super::dense::mirror_lower(&mut x);
    } else {
        matmul(
            x.as_mut(),
            faer::Accum::Replace,
            &tmp,
            uf.transpose(),
            1.0,
            par,
        );
    }
    Ok(from_faer(x.as_ref()))
}

/// Whether a Hurwitz `A` of order `n` is solved by the sign function first
/// ([`SIGN_MIN_N`] `<= n <` [`SIGN_MAX_N`]).
fn uses_sign(n: usize) -> bool {
    (SIGN_MIN_N..SIGN_MAX_N).contains(&n)
}

/// Largest real part of the eigenvalues of a real quasi-upper-triangular matrix.
fn max_real_quasi_triangular(t: &Mat) -> f64 {
    block_eigenvalues(t)
        .iter()
        .map(|e| e.0)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The tolerance `64 eps max|T_ij|` below which a diagonal system of the quasi-triangular
/// solvers counts as singular.
fn triangular_tol(t: &Mat) -> f64 {
    64.0 * f64::EPSILON
        * t.iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE)
}

/// Solve `T Y + Y T' + F = 0` for quasi-upper-triangular `T` by the column-block kernel
/// ([`super::recsy`]'s leaf solver with `A = B = T`), working on the column-major storage
/// (no per-block allocation). `symmetric` (for symmetric `F`, so `Y` is symmetric): column
/// block `J` only solves rows `0..after` (its rows below are row `J` of the later columns,
/// already known), which halves the flops; the result is exactly symmetric outside the diagonal
/// blocks.
fn solve_quasi_triangular(t: &Mat, f: &Mat, symmetric: bool) -> Result<Mat, LinalgError> {
    let mut y = -f;
    let tf = as_faer(t);
    let yf = super::dense::as_faer_mut(&mut y);
    super::recsy::leaf_sylvester(tf, tf, yf, triangular_tol(t), symmetric)?;
    Ok(y)
}

/// `T Z + Z Tjj' = rhs` for the column block `cols` (`sj` columns of length `n`, overwritten by
/// `Z`) by back substitution over the row blocks `bl` (last first) of quasi-triangular `T`.
pub(crate) fn back_substitute(
    ts: &[f64],
    n: usize,
    bl: &[(usize, usize)],
    cols: &mut [f64],
    sj: usize,
    tjj: &[f64; 4],
    tol: f64,
) -> Result<(), LinalgError> {
    for &(i0, si) in bl.iter().rev() {
        let tii = diag_block(ts, n, i0, si);
        // r[b * si + i] = rhs(i0 + i, b)
        let mut r = [0.0; 4];
        for b in 0..sj {
            for i in 0..si {
                r[b * si + i] = cols[b * n + i0 + i];
            }
        }
        small_sylvester(&tii, si, tjj, sj, &mut r, tol)?;
        for b in 0..sj {
            for i in 0..si {
                cols[b * n + i0 + i] = r[b * si + i];
            }
        }
        // rhs(0..i0, :) -= T(0..i0, ib) Z
        if i0 > 0 {
            for b in 0..sj {
                for i in 0..si {
                    let coef = r[b * si + i];
                    if coef != 0.0 {
                        let tcol = &ts[(i0 + i) * n..(i0 + i) * n + i0];
                        axpy(-coef, tcol, &mut cols[b * n..b * n + i0]);
                    }
                }
            }
        }
    }
    Ok(())
}

/// Solve `Tii Z + Z Tjj' = R` (orders `si, sj <= 2`; blocks stored row-major as `[t00, t01, t10,
/// t11]`, `R`/`Z` as `vec` in `r`) through its Kronecker form
/// `(I (x) Tii + Tjj (x) I) vec(Z) = vec(R)`, by Gaussian elimination with complete pivoting.
fn small_sylvester(
    tii: &[f64; 4],
    si: usize,
    tjj: &[f64; 4],
    sj: usize,
    r: &mut [f64; 4],
    tol: f64,
) -> Result<(), LinalgError> {
    if si == 1 && sj == 1 {
        let d = tii[0] + tjj[0];
        if d.abs() <= tol {
            return Err(LinalgError::LyapunovSingular);
        }
        r[0] /= d;
        return Ok(());
    }
    // Row (b, i), column (a, j): delta_ab Tii(i, j) + delta_ij Tjj(b, a).
    let m = kron_system(tii, si, tjj, sj, |tij, tba, ab, ij| {
        f64::from(u8::from(ab)) * tij + f64::from(u8::from(ij)) * tba
    });
    if solve_pivoted(m, si * sj, r, tol) {
        Ok(())
    } else {
        Err(LinalgError::LyapunovSingular)
    }
}

#[cfg(test)]
#[path = "lyapunov_tests.rs"]
mod tests;
