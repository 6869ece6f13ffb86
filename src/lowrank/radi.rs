//! The low-rank CARE `A'X + XA - X B R^-1 B' X + Cq'Cq = 0` (the paper's ARE for `P*`,
//! eq:realARE, with `Q = Cq'Cq`) by the RADI iteration.
//!
//! Method (Benner, Bujanović, Kürschner, Saak, "RADI: a low-rank ADI-type algorithm for large
//! scale algebraic Riccati equations", Numer. Math. 2018, Algorithm 2; structure as in pyMOR's
//! `lrradi`, code written here). With `Bh = B L^-T` (`R = L L'`), the residual factor
//! `R_0 = Cq'`, the feedback `K_0 = X_0 Bh = 0`, and a shift `s` in the open left half-plane:
//!
//! ```text
//! V = sqrt(-2 Re s) (A' - K Bh' + s I)^-1 R          (sparse solve + Woodbury)
//! real s:   Y~ = I - (V'Bh)(V'Bh)' / (2 s)
//!           R += sqrt(-2 s) V Y~^-1,   K += V Y~^-1 (V'Bh),   Z += [V], Y = diag(Y, Y~)
//! ```
//!
//! and for a complex `s` one complex solve yields the real block `[Re V, Im V]` of the pair
//! `s, conj(s)` with a `2p x 2p` `Y~` (Section 4.4 of the paper), so `Z`, `Y`, `R`, `K` stay
//! real. Then `X_k = Z Y^-1 Z'` and the residual is exactly `R(X_k) = R_k R_k'`, so the
//! stopping rule `||R_k' R_k||_2 <= tol ||Cq Cq'||_2` (the normalised residual
//! `||R(X)|| / ||Cq'Cq||`) costs a small Gram matrix. The iterates increase monotonically to
//! the stabilizing solution when `A` is Hurwitz (`X_0 = 0`; an unstable `A` needs a stabilizing
//! initial feedback, which this solver does not take).
//!
//! Shifts: residual Hamiltonian shifts (Section 4.3 of the paper): the Hamiltonian of the
//! residual equation projected onto the span of the last few columns of `Z`; of its stable
//! eigenvalues, the one whose eigenvector `[x; y]` maximises `||y||^2 / |x'y|` is the next
//! shift. Solves go through the [`ShiftPool`], which may snap it to a cached factorisation.
//!
//! The returned factor is `Z L_Y^-T` (`Y = L_Y L_Y'`, block by block), compressed; the gain is
//! recomputed from it, `K = -R^-1 B' X` (the paper's convention), and the residual is recomputed
//! from it in low-rank form: `R(X) = U M U'` with `U = [A'Z, Z, Cq']` and
//! `M = [[0, I, 0], [I, -(Z'Bh)(Z'Bh)', 0], [0, 0, I]]`.

use super::LowRankError;
use super::adi::Operator;
use super::dense::{all_finite, gram_norm2, hcat, lowrank_sym_norm, orth, to_faer, to_mat};
use super::sparse::{ShiftPool, Solved, apply};
use crate::Mat;
use faer::linalg::solvers::DenseSolveCore;
use faer::{MatRef, c64};
use std::time::Instant;

/// Settings of [`care_lr`].
#[derive(Debug, Clone)]
pub struct RadiSettings {
    /// Stop when `||R(X)||_2 <= tolerance * ||Cq'Cq||_2`.
    pub tolerance: f64,
    /// Maximum RADI steps (a complex pair counts as two).
    pub max_iterations: usize,
    /// Columns of `Z` (rounded to a multiple of the residual's) spanning the projected
    /// Hamiltonian of the shift computation.
    pub shift_subspace: usize,
    /// Column compression of the result (see [`super::dense::compress`]).
    pub truncation: f64,
    /// Accept the result only if the residual recomputed from the returned factor is within
    /// this factor of `max(tolerance, rounding floor)`.
    pub check_factor: f64,
}

impl Default for RadiSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 1000,
            shift_subspace: 6,
            truncation: 1e-16,
            check_factor: 100.0,
        }
    }
}

/// A low-rank stabilizing CARE solution `X = Z Z'` with its evidence.
#[derive(Debug, Clone)]
pub struct LowRankCare {
    /// The factor `Z` (`n x rank`).
    pub z: Mat,
    /// The gain in the paper's convention: `K = -R^-1 B' X` (`u = Kx`), recomputed from `Z`.
    pub k: Mat,
    /// `||R(X)||_2 / ||Cq'Cq||_2`, recomputed from the returned `Z` in low-rank form.
    pub residual: f64,
    /// The rounding floor of that residual:
    /// `eps (2 ||A'Z|| ||Z|| + ||Z'Bh||^2 + ||Cq||^2) / ||Cq||^2` (Frobenius norms).
    pub residual_floor: f64,
    /// The iteration's own `||R_k' R_k||_2 / ||Cq Cq'||_2` when it stopped.
    pub radi_residual: f64,
    /// RADI steps (a complex pair counts as two).
    pub iterations: usize,
    /// Columns of `Z` before compression.
    pub raw_rank: usize,
    /// The shifts used (after snapping).
    pub shifts: Vec<c64>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

impl LowRankCare {
    /// Rank of the returned factor.
    pub fn rank(&self) -> usize {
        self.z.ncols()
    }
}

/// `Bh = B L^-T` with `R = L L'` (Cholesky); returns `(Bh, L)`. `R` must be symmetric positive
/// definite.
pub(crate) fn b_hat(b: &Mat, r: &Mat) -> Result<(faer::Mat<f64>, Mat), LowRankError> {
    let m = b.ncols();
    super::dense::check_matrix(r, "R", Some(m), Some(m))?;
    let asym = (r - r.transpose()).norm();
    if asym > 1e-12 * r.norm() {
        return Err(LowRankError::RNotPositive {
            reason: format!("R is not symmetric (||R - R'||_F = {asym:.3e})"),
        });
    }
    let ev = crate::linalg::sym_eigenvalues(r);
    let (max, min) = (
        ev.first().copied().unwrap_or(0.0),
        ev.last().copied().unwrap_or(0.0),
    );
    if !(min > crate::linalg::riccati::R_PD_TOL * max) {
        return Err(LowRankError::RNotPositive {
            reason: format!("smallest eigenvalue {min:.3e} (largest {max:.3e})"),
        });
    }
    let chol = nalgebra::Cholesky::new(crate::linalg::symmetrize(r)).ok_or_else(|| {
        LowRankError::RNotPositive {
            reason: "Cholesky factorisation failed".into(),
        }
    })?;
    let l = chol.l();
    // Bh' = L^-1 B'
    let bht =
        l.solve_lower_triangular(&b.transpose())
            .ok_or_else(|| LowRankError::RNotPositive {
                reason: "R is singular".into(),
            })?;
    Ok((to_faer(&bht.transpose()), l))
}

/// Solve the CARE `A'X + XA - X B R^-1 B' X + Cq'Cq = 0` for its stabilizing solution in
/// low-rank form by RADI (module docs). `A` (in `pool`) must be Hurwitz; `B` is `n x m`, `Cq`
/// is `q x n`, `R` is `m x m` symmetric positive definite.
pub fn care_lr(
    pool: &mut ShiftPool,
    b: &Mat,
    cq: &Mat,
    r: &Mat,
    settings: &RadiSettings,
) -> Result<LowRankCare, LowRankError> {
    let n = pool.n();
    super::dense::check_matrix(b, "B", Some(n), None)?;
    super::dense::check_matrix(cq, "Cq", None, Some(n))?;
    let (bh, l) = b_hat(b, r)?;
    let c0 = to_faer(&cq.transpose());
    care_lr_faer(pool, bh.as_ref(), &l, c0.as_ref(), settings)
}

/// The residual Hamiltonian shift (module docs) on `span(x)`; `None` when it has no stable
/// eigenvalue.
fn hamiltonian_shift(
    pool: &ShiftPool,
    bh: MatRef<'_, f64>,
    k: MatRef<'_, f64>,
    rf: MatRef<'_, f64>,
    x: MatRef<'_, f64>,
) -> Option<c64> {
    let q = orth(x);
    let l = q.ncols();
    if l == 0 {
        return None;
    }
    let aq = apply(pool.a(), q.as_ref(), false);
    let qb = q.transpose() * bh;
    let qk = q.transpose() * k;
    let at = q.transpose() * &aq - &qb * qk.transpose();
    let g = &qb * qb.transpose();
    let qr = q.transpose() * rf;
    let rr = &qr * qr.transpose();
    let h = faer::Mat::<f64>::from_fn(2 * l, 2 * l, |i, j| match (i < l, j < l) {
        (true, true) => at[(i, j)],
        (true, false) => g[(i, j - l)],
        (false, true) => rr[(i - l, j)],
        (false, false) => -at[(j - l, i - l)],
    });
    let eig = h.eigen().ok()?;
    let (u, s) = (eig.U(), eig.S().column_vector());
    let mut best: Option<(f64, c64)> = None;
    for i in 0..2 * l {
        let lam = s[i];
        if !(lam.re < 0.0) || !lam.im.is_finite() {
            continue;
        }
        let (mut yy, mut xy) = (0.0, c64::new(0.0, 0.0));
        for t in 0..l {
            let (xt, yt) = (u[(t, i)], u[(t + l, i)]);
            yy += yt.norm_sqr();
            xy += xt * yt;
        }
        let val = yy / xy.norm();
        let val = if val.is_finite() { val } else { f64::MAX };
        if best.is_none_or(|(b, _)| val > b) {
            best = Some((val, lam));
        }
    }
    best.map(|(_, s)| {
        let mut s = c64::new(s.re, s.im.abs());
        if s.im <= 1e-8 * s.norm() {
            s.im = 0.0;
        }
        s
    })
}

/// The RADI state: `X = Z Y^-1 Z'`, residual factor `R`, feedback `K = X Bh`.
pub(crate) struct RadiState {
    z: Vec<faer::Mat<f64>>,
    y: Vec<faer::Mat<f64>>,
    rf: faer::Mat<f64>,
    k: faer::Mat<f64>,
    iterations: usize,
    shifts: Vec<c64>,
}

pub(crate) fn care_lr_faer(
    pool: &mut ShiftPool,
    bh: MatRef<'_, f64>,
    l: &Mat,
    c0: MatRef<'_, f64>,
    settings: &RadiSettings,
) -> Result<LowRankCare, LowRankError> {
    let start = Instant::now();
    let n = pool.n();
    let m = bh.ncols();
    let res0 = gram_norm2(c0);
    let mut st = RadiState {
        z: Vec::new(),
        y: Vec::new(),
        rf: c0.to_owned(),
        k: faer::Mat::zeros(n, m),
        iterations: 0,
        shifts: Vec::new(),
    };
    if res0 == 0.0 || c0.ncols() == 0 {
        return finish(pool, st, bh, l, c0, res0, 0.0, settings, start);
    }
    let p = c0.ncols();
    let mut res = 1.0;
    let mut shift = hamiltonian_shift(pool, bh, st.k.as_ref(), st.rf.as_ref(), c0);
    let mut last_good: Option<c64> = shift;
    while res > settings.tolerance {
        if st.iterations >= settings.max_iterations || !(res < 1e12) {
            return Err(LowRankError::NotConverged {
                what: "RADI (low-rank CARE)",
                iterations: st.iterations,
                residual: res,
                tolerance: settings.tolerance,
                hint: if !(res < 1e12) {
                    "; the residual diverged (is A Hurwitz? RADI starts from X = 0)".into()
                } else {
                    String::new()
                },
            });
        }
        let s = match shift.or(last_good) {
            Some(s) => s,
            None => {
                return Err(LowRankError::NotConverged {
                    what: "RADI (low-rank CARE)",
                    iterations: st.iterations,
                    residual: res,
                    tolerance: settings.tolerance,
                    hint: "; the projected Hamiltonian has no stable eigenvalue to use as a \
                           shift"
                        .into(),
                });
            }
        };
        step(pool, &mut st, bh, s)?;
        res = gram_norm2(st.rf.as_ref()) / res0;
        // Next shift from the last `shift_subspace` columns of Z.
        let cols = (settings.shift_subspace / p).max(1) * p;
        let total: usize = st.z.iter().map(|b| b.ncols()).sum();
        let take = cols.min(total);
        let mut parts: Vec<MatRef<'_, f64>> = Vec::new();
        let mut need = take;
        for b in st.z.iter().rev() {
            if need == 0 {
                break;
            }
            let c = b.ncols().min(need);
            parts.push(b.as_ref().subcols(b.ncols() - c, c));
            need -= c;
        }
        let x = hcat(&parts, n);
        shift = hamiltonian_shift(pool, bh, st.k.as_ref(), st.rf.as_ref(), x.as_ref());
        if shift.is_some() {
            last_good = shift;
        }
    }
    finish(pool, st, bh, l, c0, res0, res, settings, start)
}

/// One RADI step with shift `s` (module docs; complex shifts as in the paper's Section 4.4).
fn step(
    pool: &mut ShiftPool,
    st: &mut RadiState,
    bh: MatRef<'_, f64>,
    s: c64,
) -> Result<(), LowRankError> {
    let p = st.rf.ncols();
    // Operator A' - K Bh' (transpose of A - Bh K').
    let op = Operator::from_parts(true, faer::Scale(-1.0) * &st.k, bh.to_owned());
    let (s, v) = op.shifted_solve(pool, s, st.rf.as_ref())?;
    st.shifts.push(s);
    let scale = (-2.0 * s.re).sqrt();
    let bad = |what: &str| LowRankError::NotConverged {
        what: "RADI (low-rank CARE)",
        iterations: st.iterations,
        residual: f64::NAN,
        tolerance: 0.0,
        hint: format!("; {what}"),
    };
    match v {
        Solved::Real(v) => {
            let v = faer::Scale(scale) * &v;
            let vb = v.transpose() * bh;
            let yt = faer::Mat::<f64>::identity(p, p)
                - faer::Scale(1.0 / (2.0 * s.re)) * (&vb * vb.transpose());
            let yinv = yt.partial_piv_lu().inverse();
            let vy = &v * &yinv;
            if !all_finite(vy.as_ref()) {
                return Err(bad("non-finite update"));
            }
            st.rf += faer::Scale(scale) * &vy;
            st.k += &vy * &vb;
            st.z.push(v);
            st.y.push(yt);
            st.iterations += 1;
        }
        Solved::Complex(v) => {
            let vr = faer::Mat::<f64>::from_fn(v.nrows(), p, |i, j| scale * v[(i, j)].re);
            let vi = faer::Mat::<f64>::from_fn(v.nrows(), p, |i, j| scale * v[(i, j)].im);
            let vrb = vr.transpose() * bh;
            let vib = vi.transpose() * bh;
            let sa = s.norm();
            let (cr, ci) = (s.re / sa, s.im / sa);
            let m = bh.ncols();
            let f1 = faer::Mat::<f64>::from_fn(2 * p, m, |i, j| {
                if i < p {
                    -cr * vrb[(i, j)] - ci * vib[(i, j)]
                } else {
                    ci * vrb[(i - p, j)] - cr * vib[(i - p, j)]
                }
            });
            let f2 = faer::Mat::<f64>::from_fn(2 * p, m, |i, j| {
                if i < p { vrb[(i, j)] } else { vib[(i - p, j)] }
            });
            let f3 = faer::Mat::<f64>::from_fn(2 * p, p, |i, j| {
                let d = if i % p == j { 1.0 } else { 0.0 };
                if i < p { ci * d } else { cr * d }
            });
            let base = faer::Mat::<f64>::from_fn(2 * p, 2 * p, |i, j| {
                if i != j {
                    0.0
                } else if i < p {
                    1.0
                } else {
                    0.5
                }
            });
            let yt = base
                - faer::Scale(1.0 / (4.0 * s.re)) * (&f1 * f1.transpose())
                - faer::Scale(1.0 / (4.0 * s.re)) * (&f2 * f2.transpose())
                - faer::Scale(0.5) * (&f3 * f3.transpose());
            let yinv = yt.partial_piv_lu().inverse();
            let vv = hcat(&[vr.as_ref(), vi.as_ref()], v.nrows());
            let vy = &vv * &yinv;
            if !all_finite(vy.as_ref()) {
                return Err(bad("non-finite update"));
            }
            st.rf += faer::Scale(scale) * vy.subcols(0, p);
            st.k += &vy * &f2;
            st.z.push(vv);
            st.y.push(yt);
            st.iterations += 2;
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn finish(
    pool: &ShiftPool,
    st: RadiState,
    bh: MatRef<'_, f64>,
    l: &Mat,
    c0: MatRef<'_, f64>,
    res0: f64,
    radi_residual: f64,
    settings: &RadiSettings,
    start: Instant,
) -> Result<LowRankCare, LowRankError> {
    let n = pool.n();
    // Z L_Y^-T block by block (Y~ symmetric positive definite).
    let mut blocks = Vec::with_capacity(st.z.len());
    for (zb, yb) in st.z.iter().zip(&st.y) {
        let ys = faer::Mat::<f64>::from_fn(yb.nrows(), yb.ncols(), |i, j| {
            0.5 * (yb[(i, j)] + yb[(j, i)])
        });
        let chol = ys.llt(faer::Side::Lower).map_err(|_| LowRankError::Check {
            what: "RADI (low-rank CARE)",
            message: "a block of Y is not positive definite (rounding broke the iteration)".into(),
        })?;
        let lyt = chol.L().to_owned();
        // Z_b L^-T: solve L X' = Z_b'.
        let mut xt = zb.transpose().to_owned();
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            lyt.as_ref(),
            xt.as_mut(),
            faer::Par::Seq,
        );
        blocks.push(xt.transpose().to_owned());
    }
    let refs: Vec<MatRef<'_, f64>> = blocks.iter().map(|b| b.as_ref()).collect();
    let zraw = hcat(&refs, n);
    drop(blocks);
    let raw_rank = zraw.ncols();
    let z = super::dense::compress(zraw.as_ref(), settings.truncation);
    drop(zraw);
    // K = -R^-1 B' Z Z' = -L^-T (Bh' Z) Z'.
    let bz = bh.transpose() * &z; // m x r
    let kh = &bz * z.transpose(); // m x n  (= Bh' X)
    let lt = l.transpose();
    let kh = to_mat(kh.as_ref());
    let k = -lt
        .solve_upper_triangular(&kh)
        .ok_or_else(|| LowRankError::RNotPositive {
            reason: "R is singular".into(),
        })?;
    // Residual in low-rank form.
    let (residual, floor) = if res0 == 0.0 {
        (0.0, 0.0)
    } else {
        let r = z.ncols();
        let q = c0.ncols();
        let az = apply(pool.a(), z.as_ref(), true);
        let u = hcat(&[az.as_ref(), z.as_ref(), c0], n);
        let dim = 2 * r + q;
        let zbt = z.transpose() * bh;
        let g = &zbt * zbt.transpose();
        let mm = faer::Mat::<f64>::from_fn(dim, dim, |i, j| {
            if i < r && j >= r && j < 2 * r {
                if j - r == i { 1.0 } else { 0.0 }
            } else if j < r && i >= r && i < 2 * r {
                if i - r == j { 1.0 } else { 0.0 }
            } else if i >= r && i < 2 * r && j >= r && j < 2 * r {
                -g[(i - r, j - r)]
            } else if i >= 2 * r && i == j {
                1.0
            } else {
                0.0
            }
        });
        let res = lowrank_sym_norm(u.as_ref(), mm.as_ref()) / res0;
        let c2 = c0.norm_l2().powi(2);
        let floor = f64::EPSILON * (2.0 * az.norm_l2() * z.norm_l2() + zbt.norm_l2().powi(2) + c2)
            / c2.max(f64::MIN_POSITIVE);
        (res, floor)
    };
    let accept = settings.check_factor * settings.tolerance.max(floor);
    LowRankError::check_residual(
        "RADI (low-rank CARE)",
        residual,
        accept,
        radi_residual,
        floor,
    )?;
    Ok(LowRankCare {
        z: to_mat(z.as_ref()),
        k,
        residual,
        residual_floor: floor,
        radi_residual,
        iterations: st.iterations,
        raw_rank,
        shifts: st.shifts,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lowrank::sparse::{ShiftPoolSettings, from_dense};

    fn random(n: usize, k: usize, seed: u64) -> Mat {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Mat::from_fn(n, k, |_, _| StandardNormal.sample(&mut rng))
    }

    fn convection(n: usize, c: f64) -> Mat {
        Mat::from_fn(n, n, |i, j| {
            if i == j {
                -2.0 - 0.01 * i as f64
            } else if j == i + 1 {
                1.0 + c
            } else if i == j + 1 {
                1.0 - c
            } else {
                0.0
            }
        })
    }

    #[test]
    fn radi_matches_dense_care() {
        let n = 60;
        for c in [0.0, 1.5] {
            let a = convection(n, c);
            let b = random(n, 2, 11);
            let cq = random(3, n, 12);
            let r = Mat::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
            let mut pool = ShiftPool::new(&from_dense(&a), ShiftPoolSettings::default()).unwrap();
            let lr = care_lr(&mut pool, &b, &cq, &r, &RadiSettings::default()).unwrap();
            let q = cq.transpose() * &cq;
            let dense = crate::linalg::care(&a, &b, &q, &r).unwrap();
            let x = &lr.z * lr.z.transpose();
            let rel = (&x - &dense.x).norm() / dense.x.norm();
            assert!(rel < 1e-9, "c = {c}: X rel {rel:e}");
            let kd = -&dense.gain;
            let relk = (&lr.k - &kd).norm() / kd.norm();
            assert!(relk < 1e-9, "c = {c}: K rel {relk:e}");
            // Residual recomputed densely from the factor.
            let g = &b * r.clone().try_inverse().unwrap() * b.transpose();
            let res = a.transpose() * &x + &x * &a - &x * &g * &x + &q;
            let rr = crate::linalg::spectral_norm(&res) / crate::linalg::spectral_norm(&q);
            assert!(rr < 1e-10, "dense residual {rr:e}");
            assert!((lr.residual - rr).abs() < 1e-11, "{} vs {rr}", lr.residual);
            if c > 0.0 {
                assert!(
                    lr.shifts.iter().any(|s| s.im != 0.0),
                    "complex shifts expected"
                );
            }
        }
    }
}
