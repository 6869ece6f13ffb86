//! LR-ADI for the Lyapunov equation `F X + X F' + G G' = 0` with a sparse `F = A` (or `A'`)
//! plus a low-rank term: `F = A + BK` or `(A + BK)' = A' + K'B'` (the paper's closed loops,
//! eqs. (3), (5) and Lemma 1), with `X = Z Z'` never formed.
//!
//! Method (Benner, Kürschner, Saak, "Efficient handling of complex shift parameters in the
//! low-rank ADI method", Numer. Algorithms 2013; Li and White 2002): with `W_0 = G` and shifts
//! `p_j` in the open left half-plane,
//!
//! ```text
//! V_j = (F + p_j I)^-1 W_{j-1}
//! real p_j:    W_j = W_{j-1} - 2 p_j V_j,                   Z += [sqrt(-2 p_j) V_j]
//! complex p_j (with conj(p_j) as the next shift, one complex solve for both):
//!     g = 2 sqrt(-Re p_j),  d = Re p_j / Im p_j,
//!     W_{j+1} = W_{j-1} + g^2 (Re V_j + d Im V_j),
//!     Z += [g (Re V_j + d Im V_j),  g sqrt(d^2 + 1) Im V_j]
//! ```
//!
//! so `Z` and `W` stay real. The residual is exactly `F X_j + X_j F' + G G' = W_j W_j'` for any
//! shift sequence, so the stopping rule `||W_j' W_j||_2 <= tol ||G' G||_2` costs a small Gram
//! matrix. Shifts are self-generating projection shifts (Benner, Kürschner, Saak, ETNA 2014):
//! the eigenvalues of `F` projected onto the span of the last block `V_j` (unstable Ritz
//! values are reflected into the left half-plane), recomputed whenever the previous batch is
//! used up; the first batch comes from the span of `G`. Solves with `F + pI` go through the
//! [`ShiftPool`] (cached sparse LU of `A + pI`) and Sherman–Morrison–Woodbury for the low-rank
//! term.
//!
//! The result is compressed (QR + SVD truncation) and its residual is **recomputed from the
//! returned factor** in low-rank form, `R = [FZ, Z, G] [[0, I, 0], [I, 0, 0], [0, 0, I]]
//! [FZ, Z, G]'`, whose 2-norm is that of a small matrix after a QR of the tall block: the
//! evidence does not rely on the iteration's own bookkeeping.

use super::LowRankError;
use super::dense::{all_finite, eigenvalues, gram_norm2, hcat, lowrank_sym_norm, orth, to_faer};
use super::sparse::{ShiftPool, Solved, apply};
use crate::Mat;
use faer::linalg::solvers::Solve;
use faer::{MatRef, c64};
use std::collections::VecDeque;
use std::time::Instant;

/// The operator `F = op(A) + U V'` of a Lyapunov equation, `op(A) = A` or `A'`.
#[derive(Debug, Clone)]
pub struct Operator {
    transpose: bool,
    u: faer::Mat<f64>,
    v: faer::Mat<f64>,
}

impl Operator {
    /// `F = A`.
    pub fn a(n: usize) -> Self {
        Self {
            transpose: false,
            u: faer::Mat::zeros(n, 0),
            v: faer::Mat::zeros(n, 0),
        }
    }

    /// `F = A'`.
    pub fn a_transpose(n: usize) -> Self {
        Self {
            transpose: true,
            ..Self::a(n)
        }
    }

    /// `F = A + B K` (paper convention `u = Kx`; `K` is `m x n`).
    pub fn closed_loop(b: &Mat, k: &Mat) -> Self {
        Self {
            transpose: false,
            u: to_faer(b),
            v: to_faer(&k.transpose()),
        }
    }

    /// `F = (A + B K)' = A' + K' B'`: the operator of the cost and Gramian equations (3), (5).
    pub fn closed_loop_adjoint(b: &Mat, k: &Mat) -> Self {
        Self {
            transpose: true,
            u: to_faer(&k.transpose()),
            v: to_faer(b),
        }
    }

    /// `F = op(A) + U V'` from its parts (`U`, `V` are `n x m`).
    pub(crate) fn from_parts(transpose: bool, u: faer::Mat<f64>, v: faer::Mat<f64>) -> Self {
        Self { transpose, u, v }
    }

    /// Order `n`.
    pub fn n(&self) -> usize {
        self.u.nrows()
    }

    /// `F X`.
    pub fn apply(&self, pool: &ShiftPool, x: MatRef<'_, f64>) -> faer::Mat<f64> {
        let mut y = apply(pool.a(), x, self.transpose);
        if self.u.ncols() > 0 {
            let vx = self.v.transpose() * x;
            y += &self.u * &vx;
        }
        y
    }

    /// `(F + pI)^-1 W` by solves with `op(A) + pI` and Sherman–Morrison–Woodbury; returns the
    /// shift actually used (see [`ShiftPool`]).
    pub(crate) fn shifted_solve(
        &self,
        pool: &mut ShiftPool,
        shift: c64,
        w: MatRef<'_, f64>,
    ) -> Result<(c64, Solved), LowRankError> {
        let k = w.ncols();
        let m = self.u.ncols();
        if m == 0 {
            return pool.solve(shift, self.transpose, w);
        }
        let rhs = hcat(&[w, self.u.as_ref()], w.nrows());
        let (used, x) = pool.solve(shift, self.transpose, rhs.as_ref())?;
        let singular = || LowRankError::Factorization {
            re: used.re,
            im: used.im,
            reason: "the Sherman–Morrison–Woodbury capacitance matrix is singular (F + pI is \
                     singular)"
                .into(),
        };
        let out = match x {
            Solved::Real(x) => {
                let y = x.subcols(0, k);
                let nn = x.subcols(k, m);
                let s = faer::Mat::<f64>::identity(m, m) + self.v.transpose() * nn;
                let t = self.v.transpose() * y;
                let st = s.partial_piv_lu().solve(&t);
                let v = y - nn * &st;
                if !all_finite(v.as_ref()) {
                    return Err(singular());
                }
                Solved::Real(v)
            }
            Solved::Complex(x) => {
                let vc = faer::Mat::<c64>::from_fn(self.v.nrows(), m, |i, j| {
                    c64::new(self.v[(i, j)], 0.0)
                });
                let y = x.subcols(0, k);
                let nn = x.subcols(k, m);
                let s = faer::Mat::<c64>::identity(m, m) + vc.transpose() * nn;
                let t = vc.transpose() * y;
                let st = s.partial_piv_lu().solve(&t);
                let v = y - nn * &st;
                if !v
                    .col_iter()
                    .all(|c| c.iter().all(|z| z.re.is_finite() && z.im.is_finite()))
                {
                    return Err(singular());
                }
                Solved::Complex(v)
            }
        };
        Ok((used, out))
    }

    /// Projection shifts: eigenvalues of `Q' F Q` for an orthonormal basis `Q` of `span(X)`,
    /// reflected into the open left half-plane, one per conjugate pair (imaginary part >= 0),
    /// sorted by decreasing modulus. Empty when `X` has no usable columns.
    pub(crate) fn projection_shifts(&self, pool: &ShiftPool, x: MatRef<'_, f64>) -> Vec<c64> {
        let q = orth(x);
        if q.ncols() == 0 {
            return Vec::new();
        }
        let fq = self.apply(pool, q.as_ref());
        let h = q.transpose() * &fq;
        stable_shifts(eigenvalues(h.as_ref()))
    }
}

/// Reflect into the open left half-plane, keep one of each conjugate pair, drop zeros and
/// non-finite values, treat relatively tiny imaginary parts as zero; sort by decreasing modulus.
pub(crate) fn stable_shifts(ev: Vec<c64>) -> Vec<c64> {
    let mut out: Vec<c64> = Vec::new();
    for e in ev {
        if !(e.re.is_finite() && e.im.is_finite()) || e.norm() == 0.0 {
            continue;
        }
        let mut s = c64::new(-e.re.abs(), e.im.abs());
        if s.re == 0.0 {
            continue;
        }
        if s.im <= 1e-8 * s.norm() {
            s.im = 0.0;
        }
        if !out.iter().any(|t| (t - s).norm() <= 1e-12 * s.norm()) {
            out.push(s);
        }
    }
    out.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    out
}

/// Settings of [`lyap_lr`].
#[derive(Debug, Clone)]
pub struct AdiSettings {
    /// Stop when `||W' W||_2 <= tolerance * ||G' G||_2` (the normalised residual).
    pub tolerance: f64,
    /// Maximum ADI steps (a complex pair counts as two).
    pub max_iterations: usize,
    /// Column compression of the result: drop singular directions with
    /// `s_i^2 <= truncation * s_1^2` (see [`super::dense::compress`]).
    pub truncation: f64,
    /// Accept the result only if the residual recomputed from the returned factor is within
    /// this factor of `max(tolerance, rounding floor)`.
    pub check_factor: f64,
}

impl Default for AdiSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 1000,
            truncation: 1e-16,
            check_factor: 100.0,
        }
    }
}

/// A low-rank Lyapunov solution `X = Z Z'` with its evidence.
#[derive(Debug, Clone)]
pub struct LowRankLyapunov {
    /// The factor `Z` (`n x rank`).
    pub z: Mat,
    /// `||F X + X F' + G G'||_2 / ||G G'||_2`, recomputed from the returned `Z`.
    pub residual: f64,
    /// The rounding floor of that residual: `eps (2 ||F Z|| ||Z|| + ||G||^2) / ||G||^2`
    /// (Frobenius norms; a residual below it cannot be resolved in floating point).
    pub residual_floor: f64,
    /// The iteration's own estimate `||W' W||_2 / ||G' G||_2` when it stopped.
    pub adi_residual: f64,
    /// ADI steps (a complex pair counts as two).
    pub iterations: usize,
    /// Columns of `Z` before compression.
    pub raw_rank: usize,
    /// The shifts used (after snapping to cached factorisations).
    pub shifts: Vec<c64>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

impl LowRankLyapunov {
    /// The rank of the returned factor.
    pub fn rank(&self) -> usize {
        self.z.ncols()
    }
}

/// Solve `F X + X F' + G G' = 0` for a Hurwitz `F` by LR-ADI (module docs). `G` is `n x k`.
///
/// Errors: [`LowRankError::Dimension`]/[`LowRankError::NonFinite`] for bad `G`,
/// [`LowRankError::NotConverged`] when the tolerance is not reached (including divergence, which
/// happens when `F` is not Hurwitz), [`LowRankError::Check`] when the recomputed residual
/// disagrees with the iteration's.
pub fn lyap_lr(
    pool: &mut ShiftPool,
    op: &Operator,
    g: &Mat,
    settings: &AdiSettings,
) -> Result<LowRankLyapunov, LowRankError> {
    let n = pool.n();
    if op.n() != n {
        return Err(LowRankError::Dimension {
            what: "Lyapunov operator".into(),
            expected: format!("{n} rows"),
            got: format!("{} rows", op.n()),
        });
    }
    super::dense::check_matrix(g, "G (Lyapunov right-hand side factor)", Some(n), None)?;
    let g = to_faer(g);
    lyap_lr_faer(pool, op, g.as_ref(), settings)
}

pub(crate) fn lyap_lr_faer(
    pool: &mut ShiftPool,
    op: &Operator,
    g: MatRef<'_, f64>,
    settings: &AdiSettings,
) -> Result<LowRankLyapunov, LowRankError> {
    let start = Instant::now();
    let n = pool.n();
    let res0 = gram_norm2(g);
    if res0 == 0.0 || g.ncols() == 0 {
        return Ok(LowRankLyapunov {
            z: Mat::zeros(n, 0),
            residual: 0.0,
            residual_floor: 0.0,
            adi_residual: 0.0,
            iterations: 0,
            raw_rank: 0,
            shifts: Vec::new(),
            seconds: start.elapsed().as_secs_f64(),
        });
    }
    let mut w = g.to_owned();
    let mut blocks: Vec<faer::Mat<f64>> = Vec::new();
    let mut queue: VecDeque<c64> = op.projection_shifts(pool, g).into();
    if queue.is_empty() {
        let fg = op.apply(pool, g);
        queue = op
            .projection_shifts(pool, hcat(&[g, fg.as_ref()], n).as_ref())
            .into();
    }
    if queue.is_empty() {
        return Err(LowRankError::NotConverged {
            what: "LR-ADI",
            iterations: 0,
            residual: 1.0,
            tolerance: settings.tolerance,
            hint: "; no projection shift could be computed (F has no eigenvalue off the \
                   imaginary axis on span{G, FG})"
                .into(),
        });
    }
    let mut shifts_used = Vec::new();
    let mut iterations = 0;
    let mut res = 1.0;
    let mut last_shifts: Vec<c64> = queue.iter().cloned().collect();
    while res > settings.tolerance {
        if iterations >= settings.max_iterations || !(res < 1e12) {
            let hint = if !(res < 1e12) {
                "; the residual diverged: F is probably not Hurwitz".to_string()
            } else {
                String::new()
            };
            return Err(LowRankError::NotConverged {
                what: "LR-ADI",
                iterations,
                residual: res,
                tolerance: settings.tolerance,
                hint,
            });
        }
        let shift = match queue.pop_front() {
            Some(s) => s,
            None => {
                // unwrap: at least one block exists once a shift has been used.
                let last = blocks.last().unwrap();
                let mut fresh = op.projection_shifts(pool, last.as_ref());
                if fresh.is_empty() {
                    fresh = last_shifts.clone();
                }
                last_shifts = fresh.clone();
                queue = fresh.into();
                // unwrap: `fresh` is non-empty (last_shifts started non-empty).
                queue.pop_front().unwrap()
            }
        };
        let (used, v) = op.shifted_solve(pool, shift, w.as_ref())?;
        shifts_used.push(used);
        match v {
            Solved::Real(v) => {
                let p = used.re;
                w += faer::Scale(-2.0 * p) * &v;
                blocks.push(faer::Scale((-2.0 * p).sqrt()) * &v);
                iterations += 1;
            }
            Solved::Complex(v) => {
                let vr = faer::Mat::<f64>::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)].re);
                let vi = faer::Mat::<f64>::from_fn(v.nrows(), v.ncols(), |i, j| v[(i, j)].im);
                let gam = 2.0 * (-used.re).sqrt();
                let d = used.re / used.im;
                let t = &vr + faer::Scale(d) * &vi;
                w += faer::Scale(gam * gam) * &t;
                blocks.push(faer::Scale(gam) * &t);
                blocks.push(faer::Scale(gam * (d * d + 1.0).sqrt()) * &vi);
                iterations += 2;
            }
        }
        res = gram_norm2(w.as_ref()) / res0;
    }
    let refs: Vec<MatRef<'_, f64>> = blocks.iter().map(|b| b.as_ref()).collect();
    let zraw = hcat(&refs, n);
    drop(blocks);
    let raw_rank = zraw.ncols();
    let z = super::dense::compress(zraw.as_ref(), settings.truncation);
    drop(zraw);
    let (residual, floor) = residual_of(pool, op, z.as_ref(), g, res0);
    let accept = settings.check_factor * settings.tolerance.max(floor);
    LowRankError::check_residual("LR-ADI", residual, accept, res, floor)?;
    Ok(LowRankLyapunov {
        z: super::dense::to_mat(z.as_ref()),
        residual,
        residual_floor: floor,
        adi_residual: res,
        iterations,
        raw_rank,
        shifts: shifts_used,
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// `(||F ZZ' + ZZ'F' + GG'||_2 / ||GG'||_2, rounding floor)` in low-rank form (module docs).
pub(crate) fn residual_of(
    pool: &ShiftPool,
    op: &Operator,
    z: MatRef<'_, f64>,
    g: MatRef<'_, f64>,
    gg: f64,
) -> (f64, f64) {
    let n = z.nrows();
    let (r, k) = (z.ncols(), g.ncols());
    let fz = op.apply(pool, z);
    let u = hcat(&[fz.as_ref(), z, g], n);
    let dim = 2 * r + k;
    let m = faer::Mat::<f64>::from_fn(dim, dim, |i, j| {
        if (i < r && j >= r && j < 2 * r && j - r == i)
            || (j < r && i >= r && i < 2 * r && i - r == j)
            || (i >= 2 * r && i == j)
        {
            1.0
        } else {
            0.0
        }
    });
    let res = lowrank_sym_norm(u.as_ref(), m.as_ref()) / gg;
    let floor = f64::EPSILON * (2.0 * fz.norm_l2() * z.norm_l2() + g.norm_l2() * g.norm_l2())
        / g.norm_l2().powi(2).max(f64::MIN_POSITIVE);
    (res, floor)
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

    /// A stable non-normal matrix with complex eigenvalues (tridiagonal convection–diffusion).
    fn convection(n: usize) -> Mat {
        Mat::from_fn(n, n, |i, j| {
            if i == j {
                -2.0 - 0.01 * i as f64
            } else if j == i + 1 {
                1.0 + 1.5
            } else if i == j + 1 {
                1.0 - 1.5
            } else {
                0.0
            }
        })
    }

    /// LR-ADI on `op` (whose dense matrix is `f`) and `G`, against the dense `lyap(f, GG')`:
    /// the low-rank solve, its `X = ZZ'` and the relative difference `||X - X_dense|| /
    /// ||X_dense||`.
    fn against_dense(
        pool: &mut ShiftPool,
        op: &Operator,
        f: &Mat,
        g: &Mat,
    ) -> (LowRankLyapunov, Mat, f64) {
        let lr = lyap_lr(pool, op, g, &AdiSettings::default()).unwrap();
        let x = &lr.z * lr.z.transpose();
        let dense = crate::linalg::lyap(f, &(g * g.transpose())).unwrap();
        let rel = (&x - &dense.x).norm() / dense.x.norm();
        (lr, x, rel)
    }

    #[test]
    fn lr_adi_matches_dense_lyap_real_and_complex_shifts() {
        let n = 60;
        for (name, a) in [
            ("convection", convection(n)),
            ("sym", {
                let c = convection(n);
                (&c + c.transpose()) * 0.5
            }),
        ] {
            let g = random(n, 2, 7);
            let mut pool = ShiftPool::new(&from_dense(&a), ShiftPoolSettings::default()).unwrap();
            for (transpose, op) in [(false, Operator::a(n)), (true, Operator::a_transpose(n))] {
                let f = if transpose { a.transpose() } else { a.clone() };
                let (lr, x, rel) = against_dense(&mut pool, &op, &f, &g);
                assert!(rel < 1e-9, "{name} transpose={transpose}: rel {rel:e}");
                let r = &f * &x + &x * f.transpose() + &g * g.transpose();
                let rr = crate::linalg::spectral_norm(&r)
                    / crate::linalg::spectral_norm(&(&g * g.transpose()));
                assert!(rr < 1e-10, "{name}: dense residual {rr:e}");
                assert!(lr.residual < 1e-10, "{name}: {:e}", lr.residual);
                assert!((lr.residual - rr).abs() < 1e-11, "{} vs {rr}", lr.residual);
                if name == "convection" {
                    assert!(
                        lr.shifts.iter().any(|s| s.im != 0.0),
                        "complex shifts expected"
                    );
                }
            }
        }
    }

    #[test]
    fn closed_loop_operators_use_woodbury() {
        let n = 50;
        let a = convection(n);
        let b = random(n, 2, 3);
        let k = random(2, n, 4) * 0.1;
        let g = random(n, 3, 5);
        let mut pool = ShiftPool::new(&from_dense(&a), ShiftPoolSettings::default()).unwrap();
        let f = &a + &b * &k;
        assert!(crate::linalg::max_real_eigenvalue(&f) < 0.0);
        for (adjoint, op) in [
            (false, Operator::closed_loop(&b, &k)),
            (true, Operator::closed_loop_adjoint(&b, &k)),
        ] {
            let ff = if adjoint { f.transpose() } else { f.clone() };
            let (_, _, rel) = against_dense(&mut pool, &op, &ff, &g);
            assert!(rel < 1e-9, "adjoint={adjoint}: {rel:e}");
        }
    }

    #[test]
    fn unstable_operator_is_reported() {
        let n = 20;
        let mut a = convection(n);
        a[(0, 0)] = 5.0;
        let g = random(n, 1, 9);
        let mut pool = ShiftPool::new(&from_dense(&a), ShiftPoolSettings::default()).unwrap();
        let settings = AdiSettings {
            max_iterations: 200,
            ..Default::default()
        };
        match lyap_lr(&mut pool, &Operator::a(n), &g, &settings) {
            Err(LowRankError::NotConverged { .. }) => {}
            other => panic!("expected NotConverged, got {other:?}"),
        }
    }
}
