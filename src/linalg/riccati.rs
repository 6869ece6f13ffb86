//! Continuous algebraic Riccati equation `A'X + XA - X G X + Q = 0` (`G = B R^-1 B'`), stabilizing
//! solution (the paper's ARE for `P*`, eq. (6), `eq:realARE`).
//!
//! Method, and why:
//! 1. **Scaling.** `X = s Y` with `s = sqrt(||Q|| / ||G||)`: `Y` solves the CARE with `sG`, `Q/s`,
//!    whose Hamiltonian has balanced off-diagonal blocks (CAREX 2.6 has `||Q|| ||G||^-1 ~ 1e12`).
//!    The scaled residual below is invariant under this scaling.
//! 2. **Matrix sign function** of the Hamiltonian `H = [A, -G; -Q, -A']` by the Newton iteration
//!    `Z <- (c Z + (c Z)^-1) / 2` with determinant scaling `c = |det Z|^(-1/2n)` (Byers 1987;
//!    `log|det Z|` comes free from the factorisation). It yields the stable invariant subspace
//!    without eigenvalue reordering (which neither `nalgebra` nor `faer` offers, so Laub's Schur
//!    method is out of reach), and it is all dense inverses, which `faer` runs blocked and in
//!    parallel. The iteration runs on the symmetric `W = J Z` (`hamiltonian_sign`), so every
//!    iterate stays exactly Hamiltonian and large problems can use a symmetric inverse at half
//!    the flops of LU: by block Cholesky elimination while the iterate's blocks are definite
//!    (`Q > 0`), else Bunch–Kaufman (`super::sign_kernels`). It fails to converge exactly when `H`
//!    has eigenvalues on the imaginary axis, i.e. when no stabilizing solution exists.
//! 3. **Subspace to X**: the least-squares solution of `[S12; S22 + I] X = -[S11 + I; S21]` (QR),
//!    symmetrised.
//! 4. **Newton–Kleinman refinement with exact line search** (Benner & Byers 1998): the Newton
//!    correction `N` solves `(A - GX)'N + N(A - GX) + Res(X) = 0` (one Lyapunov solve); the step
//!    `X + tN` minimises `||Res(X + tN)||_F = ||(1 - t) Res(X) - t^2 N G N||_F` over `t in [0, 2]`,
//!    which keeps the iteration convergent where plain Newton overshoots (poorly conditioned
//!    problems, and [`care_warm`] from a far-away stabilizing guess). Refinement stops at the
//!    rounding level `10 n eps` ([`RiccatiRefinement::target_residual`]).
//! 5. **Certification**: a result is returned only if `A - GX` is Hurwitz and the scaled residual
//!    is below [`RiccatiRefinement::residual_tolerance`]; otherwise a typed error.
//!
//! The scaled residual `||Res||_F / (||A'X||_F + ||XA||_F + ||XGX||_F + ||Q||_F)` stays meaningful
//! for badly scaled problems (the plain `||Res|| / ||X||` does not, CAREX 2.6); `XGX` is evaluated
//! through the factor of `G` (`residual_parts`).
//!
//! Cost at n = 1000 (m = 500): ~7 sign iterations on the 2000 x 2000 `W`, each one symmetric
//! inverse (~N^3 flops, 0.2 s); see `benches/linalg.rs`.

use super::dense::{from_faer, matmul};
use super::lyapunov::LyapunovSolver;
use super::riccati_shared::RiccatiRefinement;
use super::sign_kernels::{SYMMETRIC_KERNEL_MIN_N, SignKernel};
use super::{LinalgError, check_finite, check_square, symmetrize};
use crate::Mat;
use faer::linalg::solvers::SolveLstsqCore;
use std::sync::Arc;
use std::time::Instant;

/// Relative asymmetry `||M - M'||_F / ||M||_F` above which `Q` or `R` is rejected.
pub const SYMMETRY_TOL: f64 = 1e-10;

/// `R` is refused as singular when `lambda_min(R) <= R_PD_TOL * lambda_max(R)` (the problem
/// files' `PD_TOL`).
pub const R_PD_TOL: f64 = 1e-14;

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
    /// Sign-function iterations used (0 for [`care_warm`]).
    pub sign_iterations: usize,
    /// Newton–Kleinman steps used.
    pub newton_steps: usize,
    /// The scalar `s` of the scaling `X = s Y` (1 when scaling is off).
    pub scaling: f64,
    /// Wall-clock seconds spent.
    pub seconds: f64,
    /// The closed loop `A - B gain` factorised for its Lyapunov equations, kept from the
    /// stability check from `n =` [`super::lyapunov::SIGN_MAX_N`] on (where that check reads the
    /// eigenvalues off the Schur form of [`LyapunovSolver::pair`]); `None` below.
    pub closed_loop: Option<FactorisedClosedLoop>,
}

/// The closed loop `M = A - B gain` of a CARE solution with its Lyapunov solvers (one real Schur
/// form for both, [`LyapunovSolver::pair`]), so that a caller solving Lyapunov equations on the
/// same closed loop (the dual search: `S` and `W` at every multiplier) does not factorise it a
/// second time.
#[derive(Debug, Clone)]
pub struct FactorisedClosedLoop {
    /// `M = A - B gain`.
    pub m: Mat,
    /// Solver of `M X + X M' + Q = 0`.
    pub forward: Arc<LyapunovSolver>,
    /// Solver of `M'X + XM + Q = 0`.
    pub adjoint: Arc<LyapunovSolver>,
}

/// The largest real part of the eigenvalues of the closed loop `m`, and from
/// [`super::lyapunov::SIGN_MAX_N`] on its factorisation: there the Schur form of
/// [`LyapunovSolver::pair`] costs about what an eigenvalue decomposition does, and its
/// eigenvalues are read off it.
fn closed_loop_stability(m: Mat) -> (f64, Option<FactorisedClosedLoop>) {
    if m.nrows() >= super::lyapunov::SIGN_MAX_N
        && super::eig::moderate_entries(&m)
        && let Ok((forward, adjoint)) = LyapunovSolver::pair(&m)
        && let Some(ev) = forward.schur_eigenvalues()
    {
        let max_real = super::eig::max_real_part(&ev);
        let (forward, adjoint) = (Arc::new(forward), Arc::new(adjoint));
        return (
            max_real,
            Some(FactorisedClosedLoop {
                m,
                forward,
                adjoint,
            }),
        );
    }
    (super::max_real_eigenvalue(&m), None)
}

/// Settings of the CARE solver.
#[derive(Debug, Clone)]
pub struct CareSettings {
    /// Maximum sign-function iterations.
    pub max_sign_iterations: usize,
    /// Acceptance and Newton–Kleinman refinement (the scaling is `X = s Y`, module docs, step
    /// 1).
    pub refinement: RiccatiRefinement,
}

impl Default for CareSettings {
    fn default() -> Self {
        Self {
            max_sign_iterations: 100,
            refinement: RiccatiRefinement {
                max_newton_steps: 40,
                ..RiccatiRefinement::default()
            },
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

/// `G = B R^-1 B'`, formed as `F F'` with `F = B L^-T`, `L L' = R` (Cholesky): exactly symmetric
/// and positive semidefinite.
pub fn riccati_g(b: &Mat, r: &Mat) -> Result<Mat, LinalgError> {
    let (f, _) = g_factor(b, r)?;
    Ok(symmetrize(&matmul(&f, &f.transpose())))
}

fn cholesky(r: &Mat) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>, LinalgError> {
    let ev = super::sym_eigenvalues(r);
    let (max, min) = (
        ev.first().copied().unwrap_or(0.0),
        ev.last().copied().unwrap_or(0.0),
    );
    let not_pd = LinalgError::NotPositive {
        what: "R",
        kind: "",
        min_eig: min,
    };
    // A singular R (e.g. rank-deficient PSD) can pass Cholesky on a rounding-level pivot; the
    // CARE solved would then be for a different R, with a residual that looks perfect.
    if !r.is_empty() && (min.is_nan() || min <= R_PD_TOL * max) {
        return Err(not_pd);
    }
    nalgebra::Cholesky::new(symmetrize(r)).ok_or(not_pd)
}

/// Residual matrix `A'X + XA - XGX + Q` and the scaled residual (module docs), with `G = F F'`.
///
/// `XGX` is evaluated as `(XF)(XF)'`: with a nearly singular `R` (CAREX 2.2) the explicit
/// `G = B R^-1 B'` is huge and nearly rank deficient, and `X G X` formed from it cancels
/// catastrophically (a residual floor ~1e-9 there, against ~1e-13 in factored form).
fn residual_parts(a: &Mat, f: &Mat, q: &Mat, x: &Mat) -> (Mat, f64) {
    let xa = matmul(x, a);
    let z = matmul(x, f);
    let xgx = matmul(&z, &z.transpose());
    let res = symmetrize(&(&xa + xa.transpose() - &xgx + q));
    let scale = 2.0 * xa.norm() + xgx.norm() + q.norm();
    let rel = if scale == 0.0 {
        0.0
    } else {
        res.norm() / scale
    };
    (res, rel)
}

/// `G = F F'` with `F = B L^-T`, `L L' = R` (Cholesky); returns `(F, L)`.
fn g_factor(b: &Mat, r: &Mat) -> Result<(Mat, Mat), LinalgError> {
    let l = cholesky(r)?.l();
    let lt_inv_bt = l
        .solve_lower_triangular(&b.transpose())
        .ok_or(LinalgError::Singular { what: "R" })?;
    Ok((lt_inv_bt.transpose(), l))
}

/// Scaled CARE residual for a candidate symmetric `X` with an explicit `G` (module docs).
pub fn care_residual(a: &Mat, g: &Mat, q: &Mat, x: &Mat) -> f64 {
    let x = symmetrize(x);
    let xa = matmul(&x, a);
    let xgx = matmul(&matmul(&x, g), &x);
    let res = &xa + xa.transpose() - &xgx + q;
    let scale = 2.0 * xa.norm() + xgx.norm() + q.norm();
    if scale == 0.0 {
        0.0
    } else {
        res.norm() / scale
    }
}

/// Validated inputs: `G = F F'`, its factor `F`, the Cholesky factor `L` of `R`, symmetrised `Q`.
struct Problem {
    g: Mat,
    f: Mat,
    l: Mat,
    q: Mat,
}

fn validate(a: &Mat, b: &Mat, q: &Mat, r: &Mat) -> Result<Problem, LinalgError> {
    super::riccati_shared::check_dimensions(a, b, q, r)?;
    for (mat, what) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        check_finite(mat, what)?;
    }
    super::riccati_shared::check_symmetric(q, r)?;
    let (f, l) = g_factor(b, r)?;
    Ok(Problem {
        g: symmetrize(&matmul(&f, &f.transpose())),
        f,
        l,
        q: symmetrize(q),
    })
}

/// Solve the CARE with explicit settings.
pub fn care_with(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    settings: &CareSettings,
) -> Result<Care, LinalgError> {
    let start = Instant::now();
    let Problem { g, f, l, q } = validate(a, b, q, r)?;
    let n = a.nrows();
    if n == 0 {
        return Ok(Care {
            x: Mat::zeros(0, 0),
            gain: Mat::zeros(b.ncols(), 0),
            residual: 0.0,
            max_real_closed_loop: f64::NEG_INFINITY,
            sign_iterations: 0,
            newton_steps: 0,
            scaling: 1.0,
            seconds: 0.0,
            closed_loop: None,
        });
    }
    let (gn, qn) = (g.norm(), q.norm());
    let s = if settings.refinement.scale && gn > 0.0 && qn > 0.0 {
        (qn / gn).sqrt()
    } else {
        1.0
    };
    let (gs, fs, qs) = (&g * s, &f * s.sqrt(), &q / s);
    let attempt = |kernel: SignKernel| -> Result<Care, LinalgError> {
        let (w, its) = hamiltonian_sign(a, &gs, &qs, settings.max_sign_iterations, kernel)?;
        let y = graph_solution(&w, n)?;
        let (y, steps) = newton_refine(a, &fs, &qs, y, settings, (false, None))?;
        finish((a, b), &f, &l, &q, y * s, s, its, steps, settings, start)
    };
    if n >= SYMMETRIC_KERNEL_MIN_N {
        // Block Cholesky first (it needs Q > 0), then Bunch–Kaufman, then LU.
        if let Ok(care) = attempt(SignKernel::BlockCholesky) {
            return Ok(care);
        }
        match attempt(SignKernel::Symmetric) {
            Err(LinalgError::NoStabilizingSolution { .. }) => {}
            other => return other,
        }
    }
    attempt(SignKernel::Lu)
}

/// Solve the CARE by Newton–Kleinman with exact line search from a stabilizing guess `x0`
/// (`A - G x0` Hurwitz), with default settings.
///
/// For continuation in a parameter: when `x0` is the solution of a nearby problem this costs a
/// few Lyapunov solves (typically 2-4 Newton steps) instead of a sign-function iteration on the
/// `2n x 2n` Hamiltonian. That pays off while the Lyapunov solves use Bartels–Stewart
/// (n < [`super::lyapunov::SIGN_MIN_N`]); in the sign-function range of the Lyapunov solver
/// (up to [`super::lyapunov::SIGN_MAX_N`]) a Lyapunov solve costs about two Hamiltonian sign
/// steps, so [`care`] is as fast unless `x0` is within one or two Newton steps (measured at
/// n = 1000 with the sign-function Lyapunov solver: 3 steps from the solution for `0.95 Q`
/// cost 1.6x a cold [`care`]; from n = 700 on the Lyapunov solves are Bartels–Stewart on
/// faer's blocked Schur form again).
/// Fails with [`LinalgError::NoStabilizingSolution`] if `x0` is not stabilizing and
/// [`LinalgError::NotConverged`] if the residual target is not reached.
pub fn care_warm(a: &Mat, b: &Mat, q: &Mat, r: &Mat, x0: &Mat) -> Result<Care, LinalgError> {
    care_warm_with(a, b, q, r, x0, &CareSettings::default())
}

/// [`care_warm`] with explicit settings.
pub fn care_warm_with(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    x0: &Mat,
    settings: &CareSettings,
) -> Result<Care, LinalgError> {
    care_warm_impl((a, b, q, r), x0, None, settings)
}

/// [`care_warm`] when the closed loop `A - G x0` is close to one already factorised, `near` (the
/// closed loop of a nearby problem's solution in a continuation): the first Newton–Kleinman
/// step solves its Lyapunov equation on `near`'s Schur form by defect correction
/// ([`DEFECT_CORRECTION_SWEEPS`] sweeps at most, each one solve on the old form) instead of
/// factorising `A - G x0`; when the corrections do not contract it factorises as
/// [`care_warm`] does. The result is certified as [`care_warm`]'s is (its own closed loop is
/// factorised for the stability check).
pub fn care_warm_near(
    (a, b, q, r): (&Mat, &Mat, &Mat, &Mat),
    x0: &Mat,
    near: &FactorisedClosedLoop,
) -> Result<Care, LinalgError> {
    care_warm_impl((a, b, q, r), x0, Some(near), &CareSettings::default())
}

fn care_warm_impl(
    (a, b, q, r): (&Mat, &Mat, &Mat, &Mat),
    x0: &Mat,
    near: Option<&FactorisedClosedLoop>,
    settings: &CareSettings,
) -> Result<Care, LinalgError> {
    let start = Instant::now();
    let Problem { f, l, q, .. } = validate(a, b, q, r)?;
    let n = a.nrows();
    check_square(x0, n, "X0")?;
    check_finite(x0, "X0")?;
    if let Some(near) = near {
        check_square(&near.m, n, "the nearby closed loop")?;
    }
    let (x, newton_steps) = newton_refine(a, &f, &q, symmetrize(x0), settings, (true, near))?;
    finish((a, b), &f, &l, &q, x, 1.0, 0, newton_steps, settings, start)
}

/// Most defect-correction sweeps of [`care_warm_near`]'s first Newton step.
pub const DEFECT_CORRECTION_SWEEPS: usize = 4;

/// The Newton–Kleinman correction `N` of `M'N + NM + Res = 0` (`M = m`) from the factorisation
/// of a nearby closed loop `near.m`: with `D = M - near.m`, `N_{j+1}` solves
/// `near.m' N + N near.m + (Res + D'N_j + N_j D) = 0`, which converges (linearly, at the rate
/// `~ ||D|| ||L_near^-1||`) when the two closed loops are close. Stops when the last correction
/// is below `eta` relative (an inexact Newton step: its error adds `~ eta ||Res||` to the next
/// residual); `None` when the corrections do not contract by a factor 4 a sweep or have not
/// reached `eta` in [`DEFECT_CORRECTION_SWEEPS`] sweeps.
fn defect_correction(near: &FactorisedClosedLoop, m: &Mat, res: &Mat, eta: f64) -> Option<Mat> {
    let d = m - &near.m;
    // Unverified solves: the step is judged by the CARE residual it leaves.
    let mut x = symmetrize(&near.adjoint.solve_unverified(res).ok()?);
    let mut prev_change = f64::INFINITY;
    for _ in 0..DEFECT_CORRECTION_SWEEPS {
        let xd = matmul(&x, &d);
        let rhs = res + &xd + xd.transpose();
        let xn = symmetrize(&near.adjoint.solve_unverified(&rhs).ok()?);
        let change = super::dense::frobenius_norm(&(&xn - &x)) / super::dense::frobenius_norm(&xn);
        x = xn;
        if !change.is_finite() || change > 0.25 * prev_change {
            return None;
        }
        if change <= eta {
            return Some(x);
        }
        prev_change = change;
    }
    None
}

/// Certify a candidate (stabilizing, small residual) and assemble the result.
#[allow(clippy::too_many_arguments)]
fn finish(
    (a, b): (&Mat, &Mat),
    f: &Mat,
    l: &Mat,
    q: &Mat,
    x: Mat,
    scaling: f64,
    sign_iterations: usize,
    newton_steps: usize,
    settings: &CareSettings,
    start: Instant,
) -> Result<Care, LinalgError> {
    let x = symmetrize(&x);
    if !super::is_finite(&x) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: "the computed solution is not finite".into(),
        });
    }
    let (_, residual) = residual_parts(a, f, q, &x);
    // gain = R^-1 B'X = L^-T (F'X)
    let gain = l
        .transpose()
        .solve_upper_triangular(&matmul(&f.transpose(), &x))
        .ok_or(LinalgError::Singular { what: "R" })?;
    // The closed loop of the returned gain, formed as `metrics::closed_loop` forms `A + BK` for
    // `K = -gain` (bit for bit), so that the metrics of that gain can reuse its factorisation.
    let (max_real, factorised) = closed_loop_stability(a + b * (-&gain));
    if max_real.is_nan() || max_real >= 0.0 {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the computed solution leaves the closed loop with an eigenvalue of real part \
                 {max_real:.3e} >= 0"
            ),
        });
    }
    settings.refinement.accept(residual)?;
    Ok(Care {
        x,
        gain,
        residual,
        max_real_closed_loop: max_real,
        sign_iterations,
        newton_steps,
        scaling,
        seconds: start.elapsed().as_secs_f64(),
        closed_loop: factorised,
    })
}

/// `A - G X = A - F (X F)'`.
fn closed_loop(a: &Mat, f: &Mat, x: &Mat) -> Mat {
    a - matmul(f, &matmul(x, f).transpose())
}

/// Sign of the Hamiltonian `H = [A, -G; -Q, -A']` by the determinant-scaled Newton iteration,
/// carried out on the symmetric `W = J H = [-Q, -A'; -A, G]` (`J = [0, I; -I, 0]`): `Z = J^-1 W`
/// gives `Z^-1 = W^-1 J`, so `W <- (c W + J W^-1 J / c) / 2`, and `W^-1` is symmetric
/// indefinite. Returns `W_inf = J sign(H)` and the iteration count.
fn hamiltonian_sign(
    a: &Mat,
    g: &Mat,
    q: &Mat,
    max_iterations: usize,
    kernel: SignKernel,
) -> Result<(faer::Mat<f64>, usize), LinalgError> {
    let n = a.nrows();
    let nn = 2 * n;
    let mut w = faer::Mat::<f64>::from_fn(nn, nn, |i, j| match (i < n, j < n) {
        (true, true) => -q[(i, j)],
        (true, false) => -a[(j - n, i)],
        (false, true) => -a[(i - n, j)],
        (false, false) => g[(i - n, j - n)],
    });
    let singular = || LinalgError::NoStabilizingSolution {
        reason: "the Hamiltonian is singular (an eigenvalue at 0: (A, B) not stabilizable or \
                 (A, Q) has an unobservable mode on the imaginary axis)"
            .into(),
    };
    let mut scale = true;
    let mut prev_change = f64::INFINITY;
    let mut change = f64::INFINITY;
    let mut last = false;
    let mut converged = false;
    let mut iterations = 0;
    for k in 1..=max_iterations {
        iterations = k;
        let inv = kernel.invert(&w, n).ok_or_else(singular)?;
        let c = if scale {
            (-inv.logdet / nn as f64).exp()
        } else {
            1.0
        };
        if !(c.is_finite() && c > 0.0) {
            return Err(singular());
        }
        // (J M J)(i, j) = sigma(i, j) M(tau(i), tau(j)): tau swaps the halves, sigma = -1 on the
        // diagonal blocks; with the permuted storage, M(r, c) = s(perm[r], perm[c]).
        let idx: Vec<usize> = (0..nn)
            .map(|i| inv.perm[if i < n { i + n } else { i - n }])
            .collect();
        let (hc, hic) = (0.5 * c, 0.5 / c);
        let (mut diff2, mut norm2) = (0.0f64, 0.0f64);
        for j in 0..nn {
            let scol = inv.s.col_as_slice(idx[j]);
            let wcol = w.col_as_slice_mut(j);
            for (i, wij) in wcol.iter_mut().enumerate() {
                let sigma = if (i < n) == (j < n) { -hic } else { hic };
                let v = hc * *wij + sigma * scol[idx[i]];
                diff2 += (v - *wij) * (v - *wij);
                norm2 += v * v;
                *wij = v;
            }
        }
        if !(norm2.is_finite() && diff2.is_finite()) {
            return Err(singular());
        }
        change = (diff2 / norm2).sqrt();
        if change < 1e-2 {
            scale = false;
        }
        // Quadratic convergence: the error of the new iterate is ~ change^2, at rounding level
        // once change <= 1e-10; below 1e-6 one more step gets there. Stagnation of a small
        // change is the rounding floor.
        if last || change <= 1e-10 {
            converged = true;
            break;
        }
        if change < 1e-6 || (prev_change < 1e-4 && change > 0.5 * prev_change) {
            last = true;
        }
        prev_change = change;
    }
    if !converged || change > 1e-6 {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the Hamiltonian has eigenvalues on or near the imaginary axis (sign iteration \
                 did not converge in {iterations} steps, last relative change {change:.1e})"
            ),
        });
    }
    Ok((w, iterations))
}

/// `X` from `W = J S` (`S = sign(H) = [-W21, -W22; W11, W12]`): the least-squares solution of
/// `[S12; S22 + I] X = -[S11 + I; S21]`, i.e. `[-W22; W12 + I] X = [W21 - I; -W11]`.
fn graph_solution(w: &faer::Mat<f64>, n: usize) -> Result<Mat, LinalgError> {
    let nn = 2 * n;
    let lhs = faer::Mat::<f64>::from_fn(nn, n, |i, j| {
        if i < n {
            -w[(n + i, n + j)]
        } else {
            w[(i - n, n + j)] + if i - n == j { 1.0 } else { 0.0 }
        }
    });
    let mut rhs = faer::Mat::<f64>::from_fn(nn, n, |i, j| {
        if i < n {
            w[(n + i, j)] - if i == j { 1.0 } else { 0.0 }
        } else {
            -w[(i - n, j)]
        }
    });
    let no_graph = || LinalgError::NoStabilizingSolution {
        reason: "the stable invariant subspace has no graph form (X would be unbounded: (A, B) \
                 is not stabilizable)"
            .into(),
    };
    let rank_ok = |diag: &mut dyn Iterator<Item = f64>| {
        let (mut rmax, mut rmin) = (0.0f64, f64::INFINITY);
        for d in diag {
            rmax = rmax.max(d.abs());
            rmin = rmin.min(d.abs());
        }
        !rmin.is_nan() && rmin > 4.0 * f64::EPSILON * rmax
    };
    let x = if nn < super::dense::PAR_MIN_N {
        // Small: nalgebra's sequential QR (faer's would spawn rayon tasks).
        let qr = from_faer(lhs.as_ref()).qr();
        let r = qr.r();
        if !rank_ok(&mut (0..n).map(|i| r[(i, i)])) {
            return Err(no_graph());
        }
        let qt_rhs = qr.q().transpose() * from_faer(rhs.as_ref());
        r.solve_upper_triangular(&qt_rhs).ok_or_else(no_graph)?
    } else {
        let qr = lhs.qr();
        let r = qr.R();
        if !rank_ok(&mut (0..n).map(|i| r[(i, i)])) {
            return Err(no_graph());
        }
        qr.solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
        from_faer(rhs.as_ref().subrows(0, n))
    };
    Ok(symmetrize(&x))
}

/// Minimiser over `t in [0, 2]` of `f(t) = ||(1 - t) R - t^2 V||_F^2`
/// `= alpha (1-t)^2 - 2 beta (1-t) t^2 + gamma t^4` (Benner & Byers 1998).
fn exact_line_search(alpha: f64, beta: f64, gamma: f64) -> f64 {
    let f = |t: f64| alpha * (1.0 - t).powi(2) - 2.0 * beta * (1.0 - t) * t * t + gamma * t.powi(4);
    let df = |t: f64| {
        -2.0 * alpha * (1.0 - t) - 2.0 * beta * (2.0 * t - 3.0 * t * t) + 4.0 * gamma * t.powi(3)
    };
    // f' is a cubic: bracket its sign changes on a grid, bisect, keep the best critical point.
    let mut best = (1.0, f(1.0));
    if f(2.0) < best.1 {
        best = (2.0, f(2.0));
    }
    const STEPS: usize = 64;
    let mut t0 = 0.0;
    let mut d0 = df(t0);
    for k in 1..=STEPS {
        let t1 = 2.0 * k as f64 / STEPS as f64;
        let d1 = df(t1);
        if d0 < 0.0 && d1 >= 0.0 {
            let (mut lo, mut hi) = (t0, t1);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if df(mid) < 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let t = 0.5 * (lo + hi);
            if f(t) < best.1 {
                best = (t, f(t));
            }
        }
        (t0, d0) = (t1, d1);
    }
    best.0
}

/// The step `X + t N` of the Newton correction `nk` with the exact line search, its residual
/// matrix and scaled residual; `None` if not finite.
fn line_search_step(
    a: &Mat,
    f: &Mat,
    q: &Mat,
    x: &Mat,
    res: &Mat,
    nk: Mat,
) -> Option<(Mat, Mat, f64)> {
    let nf = matmul(&nk, f);
    let v = matmul(&nf, &nf.transpose());
    let t = exact_line_search(res.norm_squared(), res.dot(&v), v.norm_squared());
    let xn = x + &nk * t;
    let (rn_mat, rn) = residual_parts(a, f, q, &xn);
    rn.is_finite().then_some((xn, rn_mat, rn))
}

/// Newton–Kleinman steps with exact line search from `x` (module docs, step 4). Each step
/// factorises the new closed loop: a chord step (reusing an old factorisation) would converge only
/// linearly, and with the sign-function Lyapunov solver a right-hand side costs as much as the
/// factorisation. The exception is the first step of [`care_warm_near`], whose closed loop is
/// within a small perturbation of `near`'s ([`defect_correction`]).
///
/// `warm`: `x` comes from the caller ([`care_warm`]), so it must be stabilizing and the
/// residual tolerance must be reached; otherwise this refines the sign-function solution and
/// stops when a Newton step no longer gains a factor 2 (the rounding floor).
fn newton_refine(
    a: &Mat,
    f: &Mat,
    q: &Mat,
    mut x: Mat,
    settings: &CareSettings,
    (warm, near): (bool, Option<&FactorisedClosedLoop>),
) -> Result<(Mat, usize), LinalgError> {
    let n = a.nrows();
    let target = settings.refinement.target(n);
    let (mut res, mut residual) = residual_parts(a, f, q, &x);
    let mut steps = 0;
    while steps < settings.refinement.max_newton_steps {
        if residual.is_nan() || residual <= target {
            break;
        }
        let m = closed_loop(a, f, &x);
        if steps == 0
            && let Some(near) = near
            // Accurate enough that the step's error leaves a residual below a tenth of the
            // target.
            && let Some(nk) = defect_correction(near, &m, &res, (0.1 * target / residual).max(1e-12))
            && let Some(next) = line_search_step(a, f, q, &x, &res, nk)
            && next.2 < residual
        {
            (x, res, residual) = next;
            steps += 1;
            continue;
        }
        let solver = match LyapunovSolver::adjoint(&m) {
            Ok(s) if s.is_hurwitz() => s,
            Ok(_) if warm && steps == 0 => {
                return Err(LinalgError::NoStabilizingSolution {
                    reason: "the initial guess X0 is not stabilizing (A - G X0 is not Hurwitz)"
                        .into(),
                });
            }
            Err(e) if warm && steps == 0 => return Err(e),
            _ => break,
        };
        let Ok(step) = solver.solve(&res) else { break };
        let Some((xn, rn_mat, rn)) = line_search_step(a, f, q, &x, &res, symmetrize(&step.x))
        else {
            break;
        };
        if rn.is_nan() || rn >= residual {
            break;
        }
        let ratio = rn / residual;
        x = xn;
        res = rn_mat;
        residual = rn;
        steps += 1;
        if !warm && ratio > 0.5 {
            break;
        }
    }
    if warm && (residual.is_nan() || residual > settings.refinement.residual_tolerance) {
        return Err(LinalgError::NotConverged {
            what: "Newton-Kleinman iteration (care_warm)",
            iterations: steps,
        });
    }
    Ok((x, steps))
}

#[cfg(test)]
mod tests {
    use super::super::riccati_shared::assert_no_stabilizing_solution;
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
        let s = care(
            &dmatrix![0.0],
            &dmatrix![1.0],
            &dmatrix![10.0],
            &dmatrix![2.0],
        )
        .unwrap();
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

    /// Scalar CARE `2ax - x^2 g + q = 0`: closed form `x = (a + sqrt(a^2 + gq)) / g`.
    #[test]
    fn warm_start_from_far_guess() {
        let (a, g, q) = (1.0f64, 1.0, 1.0);
        let exact = (a + (a * a + g * q).sqrt()) / g;
        // x0 = 100 is stabilizing (a - g x0 < 0) but far: plain Newton's first step halves it.
        let s = care_warm(
            &dmatrix![a],
            &dmatrix![1.0],
            &dmatrix![q],
            &dmatrix![1.0],
            &dmatrix![100.0],
        )
        .unwrap();
        assert!((s.x[(0, 0)] - exact).abs() < 1e-12, "{}", s.x);
        assert_eq!(s.sign_iterations, 0);
        // x0 = 0.5 leaves a - g x0 > 0: refused.
        let e = care_warm(
            &dmatrix![a],
            &dmatrix![1.0],
            &dmatrix![q],
            &dmatrix![1.0],
            &dmatrix![0.5],
        )
        .unwrap_err();
        assert_no_stabilizing_solution(&e);
    }

    /// Both inversion kernels of the sign iteration give the same stabilizing solution.
    #[test]
    fn sign_kernels_agree() {
        use rand::{Rng, SeedableRng};
        let n = SYMMETRIC_KERNEL_MIN_N + 2;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut randn = |r, c| {
            Mat::from_fn(r, c, |_, _| {
                rng.sample::<f64, _>(rand_distr::StandardNormal)
            })
        };
        let a = randn(n, n) / (n as f64).sqrt();
        let b = randn(n, n / 3);
        let q = Mat::identity(n, n);
        let Problem { g, f, .. } = validate(&a, &b, &q, &Mat::identity(n / 3, n / 3)).unwrap();
        let x: Vec<Mat> = [
            SignKernel::Lu,
            SignKernel::Symmetric,
            SignKernel::BlockCholesky,
        ]
        .iter()
        .map(|&k| {
            let (w, _) = hamiltonian_sign(&a, &g, &q, 100, k).unwrap();
            graph_solution(&w, n).unwrap()
        })
        .collect();
        assert!((&x[0] - &x[1]).norm() < 1e-10 * x[0].norm());
        assert!((&x[0] - &x[2]).norm() < 1e-10 * x[0].norm());
        assert!(residual_parts(&a, &f, &q, &x[1]).1 < 1e-12);
        assert!(residual_parts(&a, &f, &q, &x[2]).1 < 1e-12);
        let s = care(&a, &b, &q, &Mat::identity(n / 3, n / 3)).unwrap();
        assert!((&s.x - &x[0]).norm() < 1e-10 * x[0].norm());
    }

    /// An unstable mode that no input reaches: no stabilizing solution, a typed error.
    #[test]
    fn unstabilizable_is_refused() {
        let a = dmatrix![1.0, 0.0; 0.0, -1.0];
        let b = dmatrix![0.0; 1.0];
        let e = care(&a, &b, &Mat::identity(2, 2), &dmatrix![1.0]).unwrap_err();
        assert_no_stabilizing_solution(&e);
        // R not positive definite.
        let e = care(&a, &b, &Mat::identity(2, 2), &dmatrix![-1.0]).unwrap_err();
        assert!(matches!(e, LinalgError::NotPositive { .. }), "{e:?}");
    }

    /// A warm start on a nearby closed loop's factorisation (defect correction) against the cold
    /// solver: the same solution, in one or two Newton steps.
    #[test]
    fn warm_start_near_matches_cold() {
        use rand::{Rng, SeedableRng};
        let n = 30;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut randn = |r, c| {
            Mat::from_fn(r, c, |_, _| {
                rng.sample::<f64, _>(rand_distr::StandardNormal)
            })
        };
        let a = randn(n, n) / (n as f64).sqrt();
        let b = randn(n, 4);
        let r = Mat::identity(4, 4);
        let q0 = Mat::identity(n, n);
        let c = randn(3, n);
        let s0 = care(&a, &b, &q0, &r).unwrap();
        let m = &a + &b * (-&s0.gain);
        let (fwd, adj) = LyapunovSolver::pair(&m).unwrap();
        let near = FactorisedClosedLoop {
            m,
            forward: Arc::new(fwd),
            adjoint: Arc::new(adj),
        };
        let q1 = &q0 + c.transpose() * &c * 1e-6;
        let cold = care(&a, &b, &q1, &r).unwrap();
        let warm = care_warm_near((&a, &b, &q1, &r), &s0.x, &near).unwrap();
        assert!((&warm.x - &cold.x).norm() < 1e-11 * cold.x.norm());
        assert!(warm.newton_steps <= 2, "{}", warm.newton_steps);
        assert!(warm.residual <= 1e-13, "{}", warm.residual);
    }

    #[test]
    fn line_search_minimises_the_quartic() {
        // R = 1, V = 0: f = (1 - t)^2, minimum at t = 1.
        assert!((exact_line_search(1.0, 0.0, 0.0) - 1.0).abs() < 1e-12);
        // Brute force on a grid for a case with V != 0.
        let (al, be, ga) = (1.0, 3.0, 4.0);
        let f = |t: f64| al * (1.0 - t).powi(2) - 2.0 * be * (1.0 - t) * t * t + ga * t.powi(4);
        let t = exact_line_search(al, be, ga);
        let grid_min = (0..=20000)
            .map(|k| f(2.0 * k as f64 / 20000.0))
            .fold(f64::INFINITY, f64::min);
        assert!(f(t) <= grid_min + 1e-12);
    }
}
