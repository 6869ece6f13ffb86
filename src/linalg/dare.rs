//! Discrete algebraic Riccati equation with a cross term,
//! `A'XA - X - (A'XB + S)(R + B'XB)^-1 (B'XA + S') + Q = 0`, stabilizing solution (the discrete
//! twin of the paper's ARE, eq. (6); `docs/discrete-time.md`).
//!
//! Written by hand: neither `nalgebra` nor `faer` has a Riccati solver, and the standard route
//! (Van Dooren's extended pencil with an *ordered* QZ decomposition, as in SLICOT `SB02OD` and
//! `scipy.linalg.solve_discrete_are`) needs eigenvalue reordering, which neither crate offers.
//!
//! Method, and why:
//! 1. **Scaling.** `(Q, S, R) / s` with `s = max(||Q||_F, ||S||_F, ||R||_F)`: `X / s` solves the
//!    scaled equation (every term is homogeneous of degree 1 in `(X, Q, S, R)`), so DAREX 2.4
//!    (`Q = R = eps I`) is the `eps = 1` problem. The scaled residual below is invariant.
//! 2. **Shift, for a singular or ill-conditioned `R`.** `R` may be singular (DAREX 1.1 has
//!    `R = 0`, 1.2 a rank-one `R`): only `R + B'XB` has to be invertible, so `R^-1` is never
//!    formed in the equation itself. For any symmetric `Z`, `X = Y + Z` turns the DARE into the
//!    DARE for `Y` with `R~ = R + B'ZB`, `S~ = S + A'ZB`, `Q~ = Q + A'ZA - Z` (expand the
//!    definition). With `Z = gamma I`, `gamma = 1 / ||B||_2^2` (the scaled weights have norm
//!    ~1), `R~` is positive definite whenever `R >= 0` and `B` has full column rank. The shift is
//!    used only when `lambda_min(R) <= 1e-8 lambda_max(R)`; other shifts are tried if the first
//!    attempt fails.
//! 3. **Structured doubling** (SDA; Chu, Fan, Lin & Wang 2004): with `A_0 = A - B R^-1 S'`,
//!    `G_0 = B R^-1 B'` (formed as `F F'`, `F = B L^-T`, `L L' = R`) and `H_0 = Q - S R^-1 S'`,
//!    `A_{k+1} = A_k (I + G_k H_k)^-1 A_k`, `G_{k+1} = G_k + A_k (I + G_k H_k)^-1 G_k A_k'`,
//!    `H_{k+1} = H_k + A_k' H_k (I + G_k H_k)^-1 A_k`. `H_k` converges quadratically to the
//!    stabilizing solution when the symplectic pencil has no eigenvalue on the unit circle
//!    (`A_k = O(M^(2^k))` for the closed loop `M`): about `log2(1 / (1 - rho(M)))` steps, 38 for
//!    DAREX 2.5 at `tau = 1e10` (closed-loop pole `1 - 2.2e-10`). It works on the symplectic
//!    structure directly, without eigenvalue reordering, with one `n x n` LU per step; it is
//!    all dense products, which `faer` runs blocked and in parallel. It reaches the DAREX
//!    closed forms to ~1e-10 where the QZ route loses digits (`tests/darex.rs`). The Cayley
//!    transform to the CARE solver was the alternative; it needs `I + A` invertible and forms
//!    `G`, `Q` of the transformed CARE through inverses that are ill-conditioned exactly when
//!    `A` has an eigenvalue near `-1` (DAREX 1.7).
//! 4. **Newton (Hewer) refinement with backtracking** on the unshifted, scaled equation: with
//!    `K = (R + B'XB)^-1 (B'XA + S')` and `M = A - BK`, the Fréchet derivative of the residual
//!    is `N -> M'NM - N`, so the Newton step solves the Stein equation
//!    `M'NM - N + Res(X) = 0` ([`super::stein`]); the step `X + tN` takes the first
//!    `t in {1, 1/2, 1/4, 1/8}` that lowers the scaled residual. It stops at the rounding level
//!    `10 n eps` or when a step no longer gains a factor 2.
//! 5. **Certification and evidence.** A result is returned only if the closed loop `A - B gain`
//!    is Schur stable (its spectral radius from the eigenvalues, and the Stein operator of `M`
//!    solvable to working precision), the scaled residual is below
//!    [`RiccatiRefinement::residual_tolerance`] and the error estimate is below 1. The error estimate
//!    is first order: `X^ - X = L^-1(Res(X^))` with `L(N) = M'NM - N`, and for a Schur-stable
//!    `M` the map `L^-1` is positive, so its norm on symmetric matrices is
//!    `||Xi||_2` with `M' Xi M - Xi + I = 0` (one more Stein solve; [`Dare::stein_condition`]).
//!    [`Dare::error_estimate`] is `||Xi||_2 (||Res||_F + 4 eps (s_res + ||R_x|| ||K||^2)) /
//!    ||X||_2`, where `s_res` is the residual's scale (below) and `R_x = R + B'XB`: the residual
//!    evaluated in floating point is uncertain by about that much (the second term is the
//!    backward error of the solve with `R_x`). A small residual alone does not certify the answer (DAREX
//!    2.5 at `tau = 1e10` has a closed-loop pole at `1 - 2.2e-10`), the estimate does. It is a
//!    normwise estimate, pessimistic for badly scaled problems; the same estimate in the
//!    coordinates where `X` has unit diagonal (`scaled_error_estimate`) is sharp there (DAREX
//!    2.3 at `eps = 1e12`: `cond(X) = 1e24`, plain estimate > 1, scaled ~1e-15), and the
//!    smaller of the two is reported.
//!
//! The scaled residual is `||Res||_F / (||A'XA||_F + ||X||_F + ||F'K||_F + ||Q||_F)` with
//! `F = B'XA + S'`, `K = (R + B'XB)^-1 F`.

use super::dense::{as_faer, from_faer, matmul};
use super::riccati_shared::RiccatiRefinement;
use super::stein::SteinSolver;
use super::{LinalgError, check_finite, check_shape, symmetrize};
use crate::Mat;
use std::time::Instant;

/// A stabilizing DARE solution with its evidence.
#[derive(Debug, Clone)]
pub struct Dare {
    /// The stabilizing solution `X` (symmetric).
    pub x: Mat,
    /// The gain `(R + B'XB)^-1 (B'XA + S')` in the `u = -gain x` convention (the paper's sign
    /// convention is `K* = -gain`, see [`crate::lqr::dlqr`]).
    pub gain: Mat,
    /// Scaled relative residual (module docs).
    pub residual: f64,
    /// Spectral radius of the closed loop `A - B gain` (below 1: stabilizing).
    pub spectral_radius: f64,
    /// `||Xi||_2` with `M' Xi M - Xi + I = 0`, `M = A - B gain`: the norm of the inverse
    /// linearised Riccati operator, for the scaled problem (module docs, step 5).
    pub stein_condition: f64,
    /// First-order estimate of the relative error `||X^ - X||_2 / ||X||_2` (module docs,
    /// step 5).
    pub error_estimate: f64,
    /// Doubling steps used.
    pub doubling_iterations: usize,
    /// Newton steps used.
    pub newton_steps: usize,
    /// The scalar `s` of the scaling `(Q, S, R) / s` (1 when scaling is off).
    pub scaling: f64,
    /// The shift `gamma` of `X = Y + gamma s I` used by the doubling (0: no shift).
    pub shift: f64,
    /// Wall-clock seconds spent.
    pub seconds: f64,
}

/// Settings of the DARE solver.
#[derive(Debug, Clone)]
pub struct DareSettings {
    /// Maximum doubling steps.
    pub max_doubling_iterations: usize,
    /// Acceptance and Newton refinement after the doubling (the scaling is `(Q, S, R) / s`,
    /// module docs, step 1).
    pub refinement: RiccatiRefinement,
}

impl Default for DareSettings {
    fn default() -> Self {
        Self {
            max_doubling_iterations: 100,
            refinement: RiccatiRefinement::default(),
        }
    }
}

/// Solve the DARE without cross term (`S = 0`) for its stabilizing solution, default settings.
///
/// `Q` may be any symmetric matrix and `R` any symmetric matrix for which `R + B'XB` is
/// invertible at the solution (DAREX 1.1 has `R = 0`).
pub fn dare(a: &Mat, b: &Mat, q: &Mat, r: &Mat) -> Result<Dare, LinalgError> {
    dare_with(a, b, q, r, None, &DareSettings::default())
}

/// Solve the DARE with cross term `S` (n x m), default settings.
pub fn dare_cross(a: &Mat, b: &Mat, q: &Mat, r: &Mat, s: &Mat) -> Result<Dare, LinalgError> {
    dare_with(a, b, q, r, Some(s), &DareSettings::default())
}

/// Scaled residual (module docs) of a candidate `X` for the DARE; NaN when `R + B'XB` is
/// singular or the shapes do not fit.
pub fn dare_residual(a: &Mat, b: &Mat, q: &Mat, r: &Mat, s: Option<&Mat>, x: &Mat) -> f64 {
    let n = a.nrows();
    let zero = Mat::zeros(n, b.ncols());
    let s = s.unwrap_or(&zero);
    if x.nrows() != n || x.ncols() != n || s.nrows() != n || s.ncols() != b.ncols() {
        return f64::NAN;
    }
    match evaluate(a, b, q, r, s, &symmetrize(x)) {
        Some(e) => e.residual,
        None => f64::NAN,
    }
}

/// Validated, symmetrised inputs.
struct Problem {
    q: Mat,
    r: Mat,
    s: Mat,
}

fn validate(a: &Mat, b: &Mat, q: &Mat, r: &Mat, s: Option<&Mat>) -> Result<Problem, LinalgError> {
    let (n, m) = super::riccati_shared::check_dimensions(a, b, q, r)?;
    let s = match s {
        Some(s) => {
            check_shape(s, n, m, "S")?;
            s.clone()
        }
        None => Mat::zeros(n, m),
    };
    for (mat, what) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R"), (&s, "S")] {
        check_finite(mat, what)?;
    }
    // As for the CARE: a non-symmetric Q or R would be silently symmetrised.
    super::riccati_shared::check_symmetric(q, r)?;
    Ok(Problem {
        q: symmetrize(q),
        r: symmetrize(r),
        s,
    })
}

/// Solve the DARE (cross term `s`, `None` for 0) with explicit settings.
pub fn dare_with(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: Option<&Mat>,
    settings: &DareSettings,
) -> Result<Dare, LinalgError> {
    let start = Instant::now();
    let Problem { q, r, s } = validate(a, b, q, r, s)?;
    let n = a.nrows();
    let m = b.ncols();
    if n == 0 {
        return Ok(Dare {
            x: Mat::zeros(0, 0),
            gain: Mat::zeros(m, 0),
            residual: 0.0,
            spectral_radius: 0.0,
            stein_condition: 0.0,
            error_estimate: 0.0,
            doubling_iterations: 0,
            newton_steps: 0,
            scaling: 1.0,
            shift: 0.0,
            seconds: 0.0,
        });
    }
    if m == 0 {
        // No inputs: the DARE is the Stein equation A'XA - X + Q = 0 (stabilizing iff A is
        // Schur stable, which the certification checks).
        let x0 = SteinSolver::adjoint(a)?.solve(&q).map_err(|e| match e {
            LinalgError::SteinSingular => LinalgError::NoStabilizingSolution {
                reason: "no inputs and A has eigenvalues with l_i l_j = 1".into(),
            },
            e => e,
        })?;
        let mut d = refine_and_certify(a, b, &q, &r, &s, x0.x, 0, settings)?;
        d.seconds = start.elapsed().as_secs_f64();
        return Ok(d);
    }
    let w = q.norm().max(s.norm()).max(r.norm());
    let scaling = if settings.refinement.scale && w > 0.0 && w.is_finite() {
        w
    } else {
        1.0
    };
    let (qs, rs, ss) = (&q / scaling, &r / scaling, &s / scaling);
    // Shifts to try (module docs, step 2).
    let ev = super::sym_eigenvalues(&rs);
    let (rmax, rmin) = (
        ev.first().copied().unwrap_or(0.0),
        ev.last().copied().unwrap_or(0.0),
    );
    let well_conditioned = m == 0 || (rmin > 1e-8 * rmax && rmin > 0.0);
    let bn = super::spectral_norm(b);
    let g1 = if bn > 0.0 { 1.0 / (bn * bn) } else { 0.0 };
    let shifts: Vec<f64> = if well_conditioned {
        vec![0.0, g1]
    } else if g1 > 0.0 {
        vec![g1, 10.0 * g1, 0.1 * g1]
    } else {
        vec![0.0]
    };
    let mut first_err = None;
    for &gamma in &shifts {
        let attempt = doubling_start(a, b, &qs, &rs, &ss, gamma)
            .and_then(|y0| doubling(y0, settings.max_doubling_iterations))
            .and_then(|(y, its)| {
                let x0 = y + Mat::identity(n, n) * gamma;
                refine_and_certify(a, b, &qs, &rs, &ss, x0, its, settings)
            });
        match attempt {
            Ok(mut d) => {
                d.x *= scaling;
                // Undoing the scaling can overflow a solution near f64::MAX (fuzz regression
                // `dare_cross_nonfinite_solution`).
                if !(super::is_finite(&d.x) && super::is_finite(&d.gain)) {
                    first_err.get_or_insert(LinalgError::NoStabilizingSolution {
                        reason: "the solution overflows double precision".into(),
                    });
                    continue;
                }
                d.scaling = scaling;
                d.shift = gamma;
                d.seconds = start.elapsed().as_secs_f64();
                return Ok(d);
            }
            Err(e) => {
                first_err.get_or_insert(e);
            }
        }
    }
    // unwrap: `shifts` is never empty, so at least one attempt stored its error.
    Err(first_err.unwrap())
}

/// `(A_0, G_0, H_0)` of the doubling for the shifted data (module docs, steps 2 and 3).
fn doubling_start(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: &Mat,
    gamma: f64,
) -> Result<(Mat, Mat, Mat), LinalgError> {
    let n = a.nrows();
    let (rt, st, qt) = if gamma == 0.0 {
        (r.clone(), s.clone(), q.clone())
    } else {
        let at = a.transpose();
        (
            symmetrize(&(r + b.transpose() * b * gamma)),
            s + &at * b * gamma,
            symmetrize(&(q + matmul(&at, a) * gamma - Mat::identity(n, n) * gamma)),
        )
    };
    if let Some(ch) = nalgebra::Cholesky::new(rt.clone()) {
        // G = F F' with F = B L^-T; E = L^-1 S'; A_0 = A - F E; H_0 = Q - E'E.
        let l = ch.l();
        let singular = LinalgError::Singular {
            what: "R + B'ZB (doubling shift)",
        };
        let f = l
            .solve_lower_triangular(&b.transpose())
            .ok_or(singular.clone())?
            .transpose();
        let e = l.solve_lower_triangular(&st.transpose()).ok_or(singular)?;
        let a0 = a - &f * &e;
        let g0 = symmetrize(&matmul(&f, &f.transpose()));
        let h0 = symmetrize(&(qt - e.transpose() * &e));
        return Ok((a0, g0, h0));
    }
    // Indefinite R~: LU.
    let lu = rt.clone().lu();
    let singular = LinalgError::Singular {
        what: "R + B'ZB (doubling shift)",
    };
    let rb = lu.solve(&b.transpose()).ok_or(singular.clone())?;
    let rs = lu.solve(&st.transpose()).ok_or(singular)?;
    let a0 = a - b * &rs;
    let g0 = symmetrize(&(b * rb));
    let h0 = symmetrize(&(qt - &st * rs));
    Ok((a0, g0, h0))
}

/// `W^-1 [X1, X2]` by LU with partial pivoting (`faer` for large `W`); `None` if singular.
fn lu_solve2(w: &Mat, x1: &Mat, x2: &Mat) -> Option<(Mat, Mat)> {
    let n = w.nrows();
    let rhs = Mat::from_fn(
        n,
        2 * n,
        |i, j| {
            if j < n { x1[(i, j)] } else { x2[(i, j - n)] }
        },
    );
    let sol = if n > 48 {
        use faer::linalg::solvers::Solve;
        let lu = as_faer(w).partial_piv_lu();
        from_faer(lu.solve(as_faer(&rhs)).as_ref())
    } else {
        w.clone().lu().solve(&rhs)?
    };
    if !super::is_finite(&sol) {
        return None;
    }
    Some((
        sol.columns(0, n).into_owned(),
        sol.columns(n, n).into_owned(),
    ))
}

/// The structured doubling iteration (module docs, step 3); returns `H_inf` and the steps.
fn doubling(
    (mut ak, mut gk, mut hk): (Mat, Mat, Mat),
    max_iterations: usize,
) -> Result<(Mat, usize), LinalgError> {
    let n = ak.nrows();
    let eye = Mat::identity(n, n);
    let mut change = f64::INFINITY;
    for k in 1..=max_iterations {
        let w = &eye + matmul(&gk, &hk);
        let (y1, y2) =
            lu_solve2(&w, &ak, &gk).ok_or_else(|| LinalgError::NoStabilizingSolution {
                reason: format!(
                    "the doubling iteration broke down at step {k} (I + G_k H_k is singular)"
                ),
            })?;
        let akt = ak.transpose();
        let hn = symmetrize(&(&hk + matmul(&akt, &matmul(&hk, &y1))));
        let gn = symmetrize(&(&gk + matmul(&matmul(&ak, &y2), &akt)));
        let an = matmul(&ak, &y1);
        if !(super::is_finite(&hn) && super::is_finite(&gn) && super::is_finite(&an)) {
            return Err(LinalgError::NoStabilizingSolution {
                reason: format!(
                    "the doubling iteration diverged at step {k} ((A, B) not stabilizable, or \
                     the symplectic pencil has eigenvalues on the unit circle)"
                ),
            });
        }
        let hnorm = hn.norm();
        change = if hnorm > 0.0 {
            (&hn - &hk).norm() / hnorm
        } else {
            (&hn - &hk).norm()
        };
        (ak, gk, hk) = (an, gn, hn);
        // Quadratic convergence: A_k = O(M^(2^k)); once it is at rounding level against the
        // accumulated H, further steps change nothing.
        if change <= 4.0 * f64::EPSILON || ak.norm() <= f64::EPSILON {
            return Ok((hk, k));
        }
    }
    if change <= 1e-8 {
        // At the rounding floor without meeting the strict test: let Newton and the
        // certification decide.
        return Ok((hk, max_iterations));
    }
    Err(LinalgError::NoStabilizingSolution {
        reason: format!(
            "the doubling iteration did not converge in {max_iterations} steps (last relative \
             change {change:.1e}: the symplectic pencil has eigenvalues on or near the unit \
             circle)"
        ),
    })
}

/// Residual and closed loop of a candidate `X` (scaled data).
struct Evaluated {
    /// Symmetrised residual matrix.
    res: Mat,
    /// Scaled residual.
    residual: f64,
    /// Its scale `||A'XA|| + ||X|| + ||F'K|| + ||Q||`.
    scale: f64,
    /// `F = B'XA + S'`.
    f: Mat,
    /// `R + B'XB`.
    rx: Mat,
    /// `K = (R + B'XB)^-1 F`.
    k: Mat,
    /// `M = A - B K`.
    m: Mat,
}

fn evaluate(a: &Mat, b: &Mat, q: &Mat, r: &Mat, s: &Mat, x: &Mat) -> Option<Evaluated> {
    let xa = matmul(x, a);
    let axa = matmul(&a.transpose(), &xa);
    let xb = matmul(x, b);
    let f = matmul(&b.transpose(), &xa) + s.transpose();
    let rx = symmetrize(&(r + matmul(&b.transpose(), &xb)));
    // nalgebra's solvers panic on 0 x 0 systems: no inputs, no gain.
    let k = if b.ncols() == 0 {
        Mat::zeros(0, x.nrows())
    } else {
        rx.clone().lu().solve(&f)?
    };
    if !super::is_finite(&k) {
        return None;
    }
    let fk = symmetrize(&matmul(&f.transpose(), &k));
    let res = symmetrize(&(&axa - x - &fk + q));
    // Frobenius norms safe from underflow: nalgebra's squares entries below 1e-154 to 0, and
    // a scale of 0 read as "residual 0" for a solution ~1e-189 that was off by 2e-4
    // (`discrete/dare_residual_norm_underflow`).
    let fro = super::dense::frobenius_norm;
    let scale = fro(&axa) + fro(x) + fro(&fk) + fro(q);
    let residual = if scale == 0.0 {
        fro(&res)
    } else {
        fro(&res) / scale
    };
    let m = a - matmul(b, &k);
    Some(Evaluated {
        res,
        residual,
        scale,
        f,
        rx,
        k,
        m,
    })
}

/// `num / den` for an error estimate: 0 when nothing is uncertain, `inf` when `den` is 0.
fn relative(num: f64, den: f64) -> f64 {
    if num == 0.0 {
        0.0
    } else if den > 0.0 {
        num / den
    } else {
        f64::INFINITY
    }
}

/// The error estimate of step 5 in the coordinates `x = D z`, `D = diag(x_ii^-1/2)`, where
/// `D X D` has unit diagonal (module docs): `D (X^ - X) D = L~^-1(D Res D)` for the Stein operator
/// of `D^-1 M D`, whose `Xi~ = D Y D` with `M'YM - Y + D^-2 = 0` (the same factorisation), and
/// the residual's rounding uncertainty is componentwise, `4 eps D T D` with
/// `T = |A'||X||A| + |X| + |F'||K| + |K'||R_x||K| + |Q|`. Mapped back, `||X^ - X||_2 <= ||D^-1||_2^2
/// ||D (X^ - X) D||_2`. For badly scaled problems (DAREX 2.3: `X = diag(1, 1 + eps^2)`) this is
/// sharp where the plain estimate is not. `None` if `X` has no positive diagonal.
fn scaled_error_estimate(
    a: &Mat,
    x: &Mat,
    q: &Mat,
    ev: &Evaluated,
    solver: &SteinSolver,
) -> Option<f64> {
    let n = x.nrows();
    let dmax = (0..n).map(|i| x[(i, i)].abs()).fold(0.0, f64::max);
    if !(dmax > 0.0 && dmax.is_finite()) {
        return None;
    }
    // d_i = x_ii^-1/2, floored at eps max x_ii.
    let d: Vec<f64> = (0..n)
        .map(|i| 1.0 / x[(i, i)].abs().max(f64::EPSILON * dmax).sqrt())
        .collect();
    let dinv2 = d.iter().map(|v| 1.0 / (v * v)).fold(0.0, f64::max);
    let scale = |m: &Mat| Mat::from_fn(n, n, |i, j| d[i] * m[(i, j)] * d[j]);
    let y = solver
        .solve(&Mat::from_diagonal(&crate::Vector::from_iterator(
            n,
            d.iter().map(|v| 1.0 / (v * v)),
        )))
        .ok()?;
    let xi = super::spectral_norm(&scale(&y.x));
    let abs = |m: &Mat| m.abs();
    let aa = abs(a);
    let t = matmul(&aa.transpose(), &matmul(&abs(x), &aa))
        + abs(x)
        + matmul(&abs(&ev.f).transpose(), &abs(&ev.k))
        + matmul(&abs(&ev.k).transpose(), &matmul(&abs(&ev.rx), &abs(&ev.k)))
        + abs(q);
    let floor = 4.0 * f64::EPSILON * scale(&t).norm();
    let num = xi * (scale(&ev.res).norm() + floor) * dinv2;
    Some(relative(num, super::spectral_norm(x)))
}

/// Newton refinement (module docs, step 4) and certification (step 5) on the scaled data.
#[allow(clippy::too_many_arguments)]
fn refine_and_certify(
    a: &Mat,
    b: &Mat,
    q: &Mat,
    r: &Mat,
    s: &Mat,
    mut x: Mat,
    doubling_iterations: usize,
    settings: &DareSettings,
) -> Result<Dare, LinalgError> {
    let n = a.nrows();
    let target = settings.refinement.target(n);
    let singular_rx = || LinalgError::NoStabilizingSolution {
        reason: "R + B'XB is singular at the computed solution".into(),
    };
    x = symmetrize(&x);
    let mut ev = evaluate(a, b, q, r, s, &x).ok_or_else(singular_rx)?;
    let mut newton_steps = 0;
    let mut done = false;
    let solver = loop {
        let solver = SteinSolver::adjoint(&ev.m)?;
        if done
            || ev.residual.is_nan()
            || ev.residual <= target
            || newton_steps >= settings.refinement.max_newton_steps
            || !solver.is_schur_stable()
        {
            break solver;
        }
        let Ok(step) = solver.solve(&ev.res) else {
            break solver;
        };
        let nk = symmetrize(&step.x);
        let mut accepted = None;
        let mut t = 1.0;
        for _ in 0..4 {
            let xt = &x + &nk * t;
            if let Some(et) = evaluate(a, b, q, r, s, &xt)
                && et.residual < ev.residual
            {
                accepted = Some((xt, et));
                break;
            }
            t *= 0.5;
        }
        let Some((xt, et)) = accepted else {
            break solver;
        };
        let ratio = et.residual / ev.residual;
        x = xt;
        ev = et;
        newton_steps += 1;
        done = !(ratio <= 0.5);
    };
    if !super::is_finite(&x) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: "the computed solution is not finite".into(),
        });
    }
    // The gain solves with `R + B'XB`: singular to working precision (an indefinite
    // `[Q S; S' R]` can make it so), the gain is rounding noise however small the residual
    // looks (fuzz regression `discrete/dare_cross_indefinite_weight`: `R + B'XB = 4e-16`).
    if b.ncols() > 0 {
        let rx_scale = r.norm() + b.norm_squared() * x.norm();
        let rx_min = super::sym_eigenvalues(&ev.rx)
            .iter()
            .fold(f64::INFINITY, |m, v| m.min(v.abs()));
        if !(rx_min > 1e-12 * rx_scale) {
            return Err(singular_rx());
        }
    }
    let spectral_radius = match super::closed_loop_eigenvalues(&ev.m) {
        Some(e) => e.iter().map(|&(re, im)| re.hypot(im)).fold(0.0, f64::max),
        None => f64::INFINITY,
    };
    if !(spectral_radius < 1.0) || !solver.is_schur_stable() {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the computed solution leaves the closed loop with spectral radius \
                 {spectral_radius:.6e} >= 1"
            ),
        });
    }
    settings.refinement.accept(ev.residual)?;
    let xi =
        solver
            .solve(&Mat::identity(n, n))
            .map_err(|_| LinalgError::NoStabilizingSolution {
                reason: format!(
                    "the closed loop has eigenvalues on the unit circle to working precision \
                 (spectral radius {spectral_radius:.17})"
                ),
            })?;
    let stein_condition = super::spectral_norm(&xi.x);
    let xnorm = super::spectral_norm(&x);
    // The computed F'K carries the solve's backward error in R + B'XB: K'(delta R_x)K.
    let solve_floor = super::spectral_norm(&ev.rx) * ev.k.norm_squared();
    let plain = relative(
        stein_condition * (ev.res.norm() + 4.0 * f64::EPSILON * (ev.scale + solve_floor)),
        xnorm,
    );
    let scaled = scaled_error_estimate(a, &x, q, &ev, &solver).unwrap_or(f64::INFINITY);
    let error_estimate = plain.min(scaled);
    if !(error_estimate < 1.0) {
        return Err(LinalgError::NoStabilizingSolution {
            reason: format!(
                "the computed solution has no correct digit (first-order error estimate \
                 {error_estimate:.1e}; the closed loop's spectral radius is \
                 {spectral_radius:.17})"
            ),
        });
    }
    Ok(Dare {
        x,
        gain: ev.k,
        residual: ev.residual,
        spectral_radius,
        stein_condition,
        error_estimate,
        doubling_iterations,
        newton_steps,
        scaling: 1.0,
        shift: 0.0,
        seconds: 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::super::riccati_shared::assert_no_stabilizing_solution;
    use super::*;
    use nalgebra::dmatrix;

    /// Scalar DARE `a^2 x - x - a^2 b^2 x^2 / (r + b^2 x) + q = 0`: the positive root of
    /// `b^2 x^2 + (r (1 - a^2) - q b^2) x - q r = 0`.
    #[test]
    fn scalar_closed_form() {
        for (a, b, q, r) in [
            (0.5f64, 1.0f64, 1.0f64, 1.0f64),
            (2.0, 1.0, 1.0, 1.0),
            (1.0, 0.5, 2.0, 3.0),
            (-3.0, 2.0, 0.5, 1e-3),
        ] {
            let (bb, c1, c0) = (b * b, r * (1.0 - a * a) - q * b * b, -q * r);
            let x = (-c1 + (c1 * c1 - 4.0 * bb * c0).sqrt()) / (2.0 * bb);
            let d = dare(&dmatrix![a], &dmatrix![b], &dmatrix![q], &dmatrix![r]).unwrap();
            assert!((d.x[(0, 0)] - x).abs() <= 1e-14 * x, "{a}: {} vs {x}", d.x);
            let k = a * b * x / (r + b * b * x);
            assert!((d.gain[(0, 0)] - k).abs() <= 1e-13 * k.abs().max(1.0));
            assert!((d.spectral_radius - (a - b * k).abs()).abs() < 1e-14);
            assert!(d.error_estimate < 1e-13, "{}", d.error_estimate);
        }
    }

    /// The shift identity of step 2: `X = Y + Z` maps the DARE to the one for `Y` with
    /// `R + B'ZB`, `S + A'ZB`, `Q + A'ZA - Z`; checked through the residual function.
    #[test]
    fn shift_identity() {
        let a = dmatrix![0.9, 0.3, 0.0; -0.2, 1.1, 0.4; 0.1, 0.0, 0.7];
        let b = dmatrix![1.0, 0.0; 0.5, 1.0; 0.0, 2.0];
        let q = dmatrix![2.0, 0.1, 0.0; 0.1, 1.0, 0.2; 0.0, 0.2, 1.5];
        let r = dmatrix![1.0, 0.2; 0.2, 0.5];
        let s = dmatrix![0.1, 0.0; 0.0, 0.2; 0.3, 0.1];
        let z = dmatrix![0.5, 0.1, 0.0; 0.1, 0.3, 0.0; 0.0, 0.0, 0.2];
        let y = dmatrix![1.0, 0.2, 0.1; 0.2, 2.0, 0.3; 0.1, 0.3, 1.0];
        let x = &y + &z;
        let full = evaluate(&a, &b, &q, &r, &s, &x).unwrap().res;
        let rt = &r + b.transpose() * &z * &b;
        let st = &s + a.transpose() * &z * &b;
        let qt = &q + a.transpose() * &z * &a - &z;
        let shifted = evaluate(&a, &b, &qt, &rt, &st, &y).unwrap().res;
        assert!((full - shifted).norm() < 1e-13);
    }

    /// `R = 0` (DAREX 1.1 in miniature) and an unstabilizable unstable mode.
    #[test]
    fn singular_r_and_unstabilizable() {
        let a = dmatrix![2.0, -1.0; 1.0, 0.0];
        let b = dmatrix![1.0; 0.0];
        let d = dare(&a, &b, &dmatrix![0.0, 0.0; 0.0, 1.0], &dmatrix![0.0]).unwrap();
        assert!((&d.x - Mat::identity(2, 2)).norm() < 1e-12, "{}", d.x);
        let a = dmatrix![1.5, 0.0; 0.0, 0.5];
        let b = dmatrix![0.0; 1.0];
        let e = dare(&a, &b, &Mat::identity(2, 2), &dmatrix![1.0]).unwrap_err();
        assert_no_stabilizing_solution(&e);
    }

    /// No inputs (`m = 0`): the DARE is the Stein equation `A'XA - X + Q = 0`; stabilizing
    /// only for Schur-stable `A`.
    #[test]
    fn no_inputs_is_a_stein_equation() {
        let a = dmatrix![0.5, 0.0; 0.0, -0.3];
        let d = dare(
            &a,
            &Mat::zeros(2, 0),
            &Mat::identity(2, 2),
            &Mat::zeros(0, 0),
        )
        .unwrap();
        let want = dmatrix![1.0 / 0.75, 0.0; 0.0, 1.0 / 0.91];
        assert!((&d.x - want).norm() < 1e-14, "{}", d.x);
        assert_eq!(d.gain.shape(), (0, 2));
        let e = dare(
            &(a * 3.0),
            &Mat::zeros(2, 0),
            &Mat::identity(2, 2),
            &Mat::zeros(0, 0),
        )
        .unwrap_err();
        assert_no_stabilizing_solution(&e);
    }

    /// An uncontrollable, unobservable mode on the unit circle: the equation has solutions but
    /// none is stabilizing.
    #[test]
    fn unit_circle_mode_is_refused() {
        let a = dmatrix![1.0, 0.0; 0.0, 0.5];
        let b = dmatrix![0.0; 1.0];
        let q = dmatrix![0.0, 0.0; 0.0, 1.0];
        let e = dare(&a, &b, &q, &dmatrix![1.0]).unwrap_err();
        assert_no_stabilizing_solution(&e);
    }
}
