//! Popov–Belevitch–Hautus (PBH) tests: controllability, stabilizability and their duals.
//!
//! An eigenvalue `l` of `A` is *uncontrollable* when `rank [A - l I, B] < n` (PBH rank test). The
//! paper's Assumption 1 asks for `(A, B)` controllable; the LQ design of Section II needs at
//! least stabilizability (no uncontrollable eigenvalue with `Re l >= 0`). The rank is decided by
//! the smallest singular value of the complex matrix `[A - l I, B]` relative to `||[A, B]||_F`.
//!
//! Computed eigenvalues of a defective (Jordan) block are only accurate to about
//! `sqrt(eps) ||A||`, which is far larger than the rank tolerance. The eigenvalues are therefore
//! grouped in clusters and each cluster is tested at its mean (which is accurate to about
//! `eps ||A||`, the trace of an invariant subspace being well conditioned) as well as at every
//! member. Testing at extra points can only report a mode as uncontrollable when
//! `[A - l I, B]` is within the tolerance of rank deficiency there, i.e. when the pair is within
//! that distance of an uncontrollable one.

use super::LinalgError;
use crate::Mat;
use nalgebra::{Complex, DMatrix};

/// Default relative rank tolerance of the PBH test: `sigma_min([A - l I, B]) <= tol ||[A, B]||_F`
/// declares the eigenvalue `l` uncontrollable.
pub const DEFAULT_PBH_TOL: f64 = 1e-10;

/// Relative margin (times `max(1, ||A||_F)`) within which an eigenvalue with a slightly negative
/// real part still counts as "on the imaginary axis" for stabilizability/detectability.
pub const STABILITY_MARGIN: f64 = 1e-10;

/// Radius (relative to `max(1, ||A||_F)`) of the single-linkage eigenvalue clusters: a Jordan
/// block of size 3 perturbed by rounding splits by about `eps^(1/3) ~ 6e-6`.
const CLUSTER_RADIUS: f64 = 1e-5;

/// Iteration cap of the complex SVD (it converges in a few sweeps; the cap only prevents hangs).
const SVD_MAX_ITER: usize = 10_000;

/// Eigenvalues `l` of `A`, as `(re, im)`, with `rank [A - l I, B] < n` (PBH rank test; the
/// uncontrollable modes of `(A, B)`).
///
/// Each uncontrollable eigenvalue is reported once, however many times it is repeated in `A`
/// (for a cluster of computed eigenvalues, the cluster's mean or the member at which the rank
/// deficiency is clearest). Complex eigenvalues come with their conjugates. Sorted by real part
/// (descending), then imaginary part. `tol` is the relative rank tolerance (see
/// [`DEFAULT_PBH_TOL`]); `(A, B)` is controllable exactly when the result is empty.
pub fn uncontrollable_modes(a: &Mat, b: &Mat, tol: f64) -> Result<Vec<(f64, f64)>, LinalgError> {
    modes(a, b, tol, a.nrows() >= STAIRCASE_MIN_N, true)
}

/// [`uncontrollable_modes`], screening candidates by the staircase when `screen` is set, and by
/// [`symmetric_modes`] for a symmetric `A` when `symmetric` is set.
fn modes(
    a: &Mat,
    b: &Mat,
    tol: f64,
    screen: bool,
    symmetric: bool,
) -> Result<Vec<(f64, f64)>, LinalgError> {
    let n = check_pair(a, b)?;
    super::check_finite(a, "A")?;
    super::check_finite(b, "B")?;
    if n == 0 {
        return Ok(Vec::new());
    }
    let scale = frobenius(a, b).max(f64::MIN_POSITIVE);
    if symmetric && is_exactly_symmetric(a) {
        return symmetric_modes(a, b, tol * scale);
    }
    // Candidate eigenvalues: all of A's, or for large n only those of the part the controllability
    // staircase leaves uncontrollable (none when it finds the whole space controllable). The PBH
    // test below decides every candidate.
    let staircase = if screen {
        staircase_uncontrollable_part(a, b, STAIRCASE_TOL * scale)?
    } else {
        Staircase::Inconclusive
    };
    let candidates_of = match staircase {
        Staircase::Controllable => return Ok(Vec::new()),
        Staircase::Uncontrollable(a22) => a22,
        Staircase::Inconclusive => a.clone(),
    };
    let eig = super::closed_loop_eigenvalues(&candidates_of).ok_or(LinalgError::NotConverged {
        what: "Schur decomposition of A (PBH test)",
        iterations: 0,
    })?;
    let threshold = tol * scale;
    let radius = CLUSTER_RADIUS * a.norm().max(1.0);
    let mut out = Vec::new();
    for cluster in clusters(&eig, radius) {
        let members: Vec<Complex<f64>> = cluster
            .iter()
            .map(|&k| Complex::new(eig[k].0, eig[k].1))
            .collect();
        let mean = members.iter().sum::<Complex<f64>>() / members.len() as f64;
        let mut candidates = vec![mean];
        if members.len() > 1 {
            candidates.extend(members.iter().copied());
        }
        let mut best: Option<(f64, Complex<f64>)> = None;
        for l in candidates {
            let s = pbh_sigma_min(a, b, l)?;
            if best.is_none_or(|(bs, _)| s < bs) {
                best = Some((s, l));
            }
        }
        if let Some((s, l)) = best
            && s <= threshold
        {
            out.push((l.re, l.im));
        }
    }
    out.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.total_cmp(&y.1)));
    Ok(out)
}

/// Size from which [`uncontrollable_modes`] screens with the controllability staircase: testing
/// every eigenvalue costs one complex `n x (n + m)` SVD each, i.e. hours at n = 1000.
const STAIRCASE_MIN_N: usize = 64;

/// Relative threshold (times `||[A, B]||_F`) of the staircase's rank decisions. Looser than the
/// PBH tolerance on purpose: the staircase only proposes candidates, the PBH test decides them.
const STAIRCASE_TOL: f64 = 1e-7;

/// Largest trusted rounding amplification of the staircase: each step divides the trailing
/// (uncontrollable) part's rounding errors by the step's smallest kept singular value (times
/// `||A||_2`), so a long or badly compressed staircase can see an uncontrollable mode as weakly
/// controllable (Paige 1981). Beyond `eps * amplification > STAIRCASE_TOL / 100` every
/// eigenvalue is tested instead.
const STAIRCASE_MAX_AMPLIFICATION: f64 = STAIRCASE_TOL / 100.0 / f64::EPSILON;

/// Verdict of the staircase screen.
enum Staircase {
    /// The controllable part fills the space.
    Controllable,
    /// The trailing block `A22` left uncontrollable.
    Uncontrollable(Mat),
    /// Too many steps or too small a compression to trust: test every eigenvalue.
    Inconclusive,
}

/// The controllability staircase (as SLICOT `AB01ND` / MATLAB `ctrbf`): orthogonal similarities
/// `A <- H' A H` (Householder reflectors) compress `B`, then each new sub-diagonal block, to full
/// row rank, dropping singular values `<= thr`. Returns `None` when the controllable part fills
/// the space, else the trailing block `A22` whose eigenvalues are the (numerically) uncontrollable
/// modes; [`Staircase::Inconclusive`] beyond [`STAIRCASE_MAX_AMPLIFICATION`]. `O(n^3)` in all
/// (`O(n^2)` per reflector). Written here:
/// neither `nalgebra` nor `faer` has it; `faer`'s thin SVD makes the rank decisions.
fn staircase_uncontrollable_part(a: &Mat, b: &Mat, thr: f64) -> Result<Staircase, LinalgError> {
    use super::dense::{as_faer, from_faer};
    let n = a.nrows();
    let norm_a = super::spectral_norm(a);
    let mut amplification = 1.0;
    let mut a = a.clone();
    let mut z = b.clone();
    let mut off = 0;
    loop {
        let svd = as_faer(&z)
            .thin_svd()
            .map_err(|_| LinalgError::NotConverged {
                what: "SVD of a staircase block (controllability test)",
                iterations: 0,
            })?;
        let sv = svd.S().column_vector();
        let u = from_faer(svd.U());
        let keep: Vec<usize> = (0..sv.nrows())
            .filter(|&i| sv[i] > thr && sv[i].is_finite())
            .take(n - off)
            .collect();
        let r = keep.len();
        if off > 0 && r > 0 {
            let smallest = keep.iter().map(|&i| sv[i]).fold(f64::INFINITY, f64::min);
            amplification *= (norm_a / smallest).max(1.0);
            if !(amplification <= STAIRCASE_MAX_AMPLIFICATION) {
                return Ok(Staircase::Inconclusive);
            }
        }
        if r == 0 {
            return Ok(Staircase::Uncontrollable(
                a.view((off, off), (n - off, n - off)).into_owned(),
            ));
        }
        // Householder QR of the kept left singular vectors; each reflector is applied to A as a
        // similarity on rows/columns off + j...
        let mut u1 = Mat::from_fn(n - off, r, |i, j| u[(i, keep[j])]);
        for j in 0..r {
            let len = n - off - j;
            let mut v = u1.column(j).rows(j, len).into_owned();
            let alpha = v.norm();
            if alpha == 0.0 {
                continue;
            }
            v[0] += if v[0] >= 0.0 { alpha } else { -alpha };
            let beta = 2.0 / v.norm_squared();
            let w = u1.view((j, j), (len, r - j)).tr_mul(&v);
            u1.view_mut((j, j), (len, r - j)).ger(-beta, &v, &w, 1.0);
            let w = a.rows(off + j, len).tr_mul(&v);
            a.rows_mut(off + j, len).ger(-beta, &v, &w, 1.0);
            let w = a.columns(off + j, len) * &v;
            a.columns_mut(off + j, len).ger(-beta, &w, &v, 1.0);
        }
        let prev = off;
        off += r;
        if off >= n {
            return Ok(Staircase::Controllable);
        }
        z = a.view((off, prev), (n - off, r)).into_owned();
    }
}

/// Eigenvalues `l` of `A` with `rank [A' - l I, C'] < n`: the unobservable modes of `(A, C)`
/// (the dual PBH test; see [`uncontrollable_modes`]).
pub fn unobservable_modes(a: &Mat, c: &Mat, tol: f64) -> Result<Vec<(f64, f64)>, LinalgError> {
    if c.ncols() != a.nrows() {
        return Err(LinalgError::Dimension {
            what: "C",
            expected: format!("{} columns", a.nrows()),
            got: format!("{}x{}", c.nrows(), c.ncols()),
        });
    }
    uncontrollable_modes(&a.transpose(), &c.transpose(), tol)
}

/// The uncontrollable modes of `(A, B)` with `Re l >= -STABILITY_MARGIN * max(1, ||A||_F)`:
/// the ones that make `(A, B)` not stabilizable.
pub fn unstable_uncontrollable_modes(
    a: &Mat,
    b: &Mat,
    tol: f64,
) -> Result<Vec<(f64, f64)>, LinalgError> {
    Ok(unstable_of(a, uncontrollable_modes(a, b, tol)?))
}

/// The modes (from [`uncontrollable_modes`] of `(A, B)`) with
/// `Re l >= -STABILITY_MARGIN * max(1, ||A||_F)`.
pub fn unstable_of(a: &Mat, modes: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let margin = STABILITY_MARGIN * a.norm().max(1.0);
    modes.into_iter().filter(|l| l.0 >= -margin).collect()
}

/// `(A, B)` is controllable (Assumption 1): no eigenvalue fails the PBH rank test.
pub fn is_controllable(a: &Mat, b: &Mat, tol: f64) -> Result<bool, LinalgError> {
    Ok(uncontrollable_modes(a, b, tol)?.is_empty())
}

/// `(A, B)` is stabilizable: every uncontrollable eigenvalue has `Re l < 0` (see
/// [`unstable_uncontrollable_modes`] for the margin).
pub fn is_stabilizable(a: &Mat, b: &Mat, tol: f64) -> Result<bool, LinalgError> {
    Ok(unstable_uncontrollable_modes(a, b, tol)?.is_empty())
}

/// `(A, C)` is observable: no eigenvalue fails the dual PBH rank test.
pub fn is_observable(a: &Mat, c: &Mat, tol: f64) -> Result<bool, LinalgError> {
    Ok(unobservable_modes(a, c, tol)?.is_empty())
}

/// `(A, C)` is detectable: every unobservable eigenvalue has `Re l < 0` (same margin as
/// [`is_stabilizable`]).
pub fn is_detectable(a: &Mat, c: &Mat, tol: f64) -> Result<bool, LinalgError> {
    let margin = STABILITY_MARGIN * a.norm().max(1.0);
    Ok(unobservable_modes(a, c, tol)?.iter().all(|l| l.0 < -margin))
}

/// Smallest singular value of `[A - l I, B]` divided by `||[A, B]||_F`: the PBH rank margin at
/// `l = re + i im` (0 means exactly rank deficient).
pub fn pbh_margin(a: &Mat, b: &Mat, l: (f64, f64)) -> Result<f64, LinalgError> {
    let n = check_pair(a, b)?;
    if n == 0 {
        return Ok(f64::INFINITY);
    }
    let scale = frobenius(a, b).max(f64::MIN_POSITIVE);
    Ok(pbh_sigma_min(a, b, Complex::new(l.0, l.1))? / scale)
}

/// `sigma_n([A - l I, B])` for the complex `l` (the `n`-th singular value; `n` = rows).
fn pbh_sigma_min(a: &Mat, b: &Mat, l: Complex<f64>) -> Result<f64, LinalgError> {
    let n = a.nrows();
    let m = b.ncols();
    // Work on [A - lI, B] / s with entries of order 1: with entries near f64::MAX the pencil
    // (or the SVD's intermediate norms) overflows, and nalgebra's SVD panics on NaN.
    let s = a.amax().max(b.amax()).max(l.re.abs()).max(l.im.abs());
    if !(s.is_finite() && l.re.is_finite() && l.im.is_finite()) {
        return Err(LinalgError::NonFinite {
            what: "[A - lI, B] (PBH test)",
        });
    }
    let s = if s > 0.0 { s } else { 1.0 };
    // Entries below 1e-150 (relative) are flushed to zero: they cannot change sigma_min at
    // working precision, and their squares underflow inside the Householder steps (0/0 = NaN).
    let flush = |x: f64| if x.abs() < 1e-150 { 0.0 } else { x };
    let mut pencil = DMatrix::<Complex<f64>>::from_fn(n, n + m, |i, j| {
        if j < n {
            Complex::new(flush(a[(i, j)] / s), 0.0)
        } else {
            Complex::new(flush(b[(i, j - n)] / s), 0.0)
        }
    });
    let l = Complex::new(flush(l.re / s), flush(l.im / s));
    for i in 0..n {
        pencil[(i, i)] -= l;
    }
    let svd = pencil
        .try_svd(false, false, f64::EPSILON, SVD_MAX_ITER)
        .ok_or(LinalgError::NotConverged {
            what: "complex SVD of [A - lI, B] (PBH test)",
            iterations: SVD_MAX_ITER,
        })?;
    // n x (n + m) with m >= 0: exactly n singular values; the smallest decides the rank.
    Ok(s * svd
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min))
}

/// `A == A'` entry for entry (then [`symmetric_modes`] decides the test in `O(n^3)` in all).
fn is_exactly_symmetric(a: &Mat) -> bool {
    let n = a.nrows();
    (0..n).all(|i| (0..i).all(|j| a[(i, j)] == a[(j, i)]))
}

/// The PBH test for a symmetric `A` (the heat and network models): one symmetric
/// eigendecomposition `A = U L U'` and, per eigenvalue `l`, the same `sigma_min([A - lI, B])` as
/// [`pbh_sigma_min`] from the orthogonally equivalent `[L - lI, U'B]` in `O(n m^2)` (module docs of
/// [`symmetric_sigma_min`]), instead of one complex `n x (n + m)` SVD per eigenvalue (`O(n^4)` in
/// all: minutes at `n = 400`, hours at `n = 1600`). The eigenvalues of a symmetric matrix are
/// accurate to `~ eps ||A||` (no Jordan blocks), so every distinct computed eigenvalue is tested
/// itself; `thr` is the absolute rank threshold `tol * ||[A, B]||_F`.
fn symmetric_modes(a: &Mat, b: &Mat, thr: f64) -> Result<Vec<(f64, f64)>, LinalgError> {
    use super::dense::{as_faer, from_faer};
    let n = a.nrows();
    let eig = as_faer(a)
        .self_adjoint_eigen(faer::Side::Lower)
        .map_err(|_| LinalgError::NotConverged {
            what: "symmetric eigendecomposition of A (PBH test)",
            iterations: 0,
        })?;
    let lambda: Vec<f64> = (0..n).map(|i| eig.S().column_vector()[i]).collect();
    if lambda.iter().any(|x| !x.is_finite()) {
        return Err(LinalgError::NonFinite {
            what: "eigenvalues of A (PBH test)",
        });
    }
    let g = from_faer(eig.U()).tr_mul(b);
    // Distinct computed eigenvalues (a repeated eigenvalue is tested once: its copies agree to
    // rounding, far below the rank threshold).
    let dedup = 64.0 * f64::EPSILON * a.norm().max(f64::MIN_POSITIVE);
    let mut sorted = lambda.clone();
    sorted.sort_by(f64::total_cmp);
    let mut candidates: Vec<f64> = Vec::new();
    for l in sorted {
        if candidates.last().is_none_or(|&c| l - c > dedup) {
            candidates.push(l);
        }
    }
    let mut out = Vec::new();
    for l in candidates {
        if symmetric_sigma_min(&lambda, &g, l, thr)? <= thr {
            out.push((l, 0.0));
        }
    }
    out.sort_by(|x, y| y.0.total_cmp(&x.0));
    Ok(out)
}

/// `min(sigma_min([D, G]), rho)` for `D = diag(lambda_i - l)` and `G = U'B` (`n x m`), where
/// `rho = 1e3 thr` (`thr` the rank threshold; only `sigma_min <= thr` matters to the test).
///
/// With `H = D^2 + G G'` (`sigma_min^2 = lambda_min(H)`), split the indices into the near set
/// `N` (`|d_i| <= rho`) and the far set `F`. For `mu < rho^2` the Schur complement of `H - mu I`
/// on `N` is `H_eff(mu) - mu I` with (Woodbury)
/// `H_eff(mu) = D_N^2 + G_N Phi(mu) G_N'`, `Phi(mu) = (I + G_F'(D_F^2 - mu)^-1 G_F)^-1`,
/// so the eigenvalues of `H` below `rho^2` are the fixed points `mu = mu_j(H_eff(mu))`. The
/// smallest is the unique root of the decreasing `mu_1(H_eff(mu)) - mu`; the iteration
/// `mu_{k+1} = mu_1(H_eff(mu_k))` from `0` brackets it alternately and contracts by a factor
/// `~ mu / rho^2`. No square is formed: `Phi = R^-1 R^-T` from the QR factor `R` of
/// `[I; (D_F^2 - mu)^-1/2 G_F]`, and `mu_1(H_eff) = sigma_min([D_N, G_N R^-1])^2` by an SVD of
/// that `|N| x (|N| + m)` matrix, so small singular values keep their absolute accuracy
/// `~ eps ||[A, B]||`. If no root lies below `rho^2`, `sigma_min >= rho` and `rho` is returned.
/// Written here: no crate computes PBH margins.
fn symmetric_sigma_min(lambda: &[f64], g: &Mat, l: f64, thr: f64) -> Result<f64, LinalgError> {
    let rho = (1e3 * thr).max(f64::MIN_POSITIVE);
    let m = g.ncols();
    let near: Vec<usize> = (0..lambda.len())
        .filter(|&i| (lambda[i] - l).abs() <= rho)
        .collect();
    let far: Vec<usize> = (0..lambda.len())
        .filter(|&i| (lambda[i] - l).abs() > rho)
        .collect();
    if near.is_empty() {
        return Ok(rho);
    }
    let not_converged = |what| LinalgError::NotConverged {
        what,
        iterations: 0,
    };
    // sigma_min([D_N, G_N R(mu)^-1]).
    let eval = |mu: f64| -> Result<f64, LinalgError> {
        let mut stacked = Mat::zeros(m + far.len(), m);
        for j in 0..m {
            stacked[(j, j)] = 1.0;
        }
        for (r, &i) in far.iter().enumerate() {
            let d = lambda[i] - l;
            let w = 1.0 / (d * d - mu).sqrt();
            for j in 0..m {
                stacked[(m + r, j)] = g[(i, j)] * w;
            }
        }
        let mut gn = Mat::from_fn(near.len(), m, |r, j| g[(near[r], j)]);
        if m > 0 {
            let rf = stacked.qr().r();
            // G_N R^-1: solve X R = G_N, i.e. R' X' = G_N'.
            let xt = rf
                .transpose()
                .solve_lower_triangular(&gn.transpose())
                .ok_or(not_converged("triangular solve (PBH test)"))?;
            gn = xt.transpose();
        }
        let k = near.len();
        let mut meff = Mat::zeros(k, k + m);
        for (r, &i) in near.iter().enumerate() {
            meff[(r, r)] = lambda[i] - l;
        }
        meff.view_mut((0, k), (k, m)).copy_from(&gn);
        // `G_N R^-1` overflows for huge `G` against a tiny `D_F` (fuzz:
        // `pbh_symmetric_near_block_overflow`); nalgebra's SVD panics on a NaN singular value.
        if !super::is_finite(&meff) {
            return Err(LinalgError::NonFinite {
                what: "the near block of the PBH test",
            });
        }
        let sv = meff
            .try_svd(false, false, f64::EPSILON, SVD_MAX_ITER)
            .ok_or(not_converged("SVD of the near block (PBH test)"))?
            .singular_values;
        Ok(sv.iter().copied().fold(f64::INFINITY, f64::min))
    };
    let mut sigma = 0.0f64;
    for _ in 0..50 {
        let next = eval(sigma * sigma)?;
        if !(next < rho) {
            return Ok(rho);
        }
        let done = (next - sigma).abs() <= 4.0 * f64::EPSILON * next;
        sigma = next;
        if done {
            break;
        }
    }
    Ok(sigma)
}

/// `||[A, B]||_F` without overflow (scaled by the largest entry).
fn frobenius(a: &Mat, b: &Mat) -> f64 {
    let s = a.amax().max(b.amax());
    if s == 0.0 || !s.is_finite() {
        return s;
    }
    s * ((a / s).norm_squared() + (b / s).norm_squared()).sqrt()
}

/// Single-linkage clusters (indices into `eig`) of points closer than `radius`.
fn clusters(eig: &[(f64, f64)], radius: f64) -> Vec<Vec<usize>> {
    let k = eig.len();
    let mut label: Vec<usize> = (0..k).collect();
    fn find(label: &mut [usize], mut i: usize) -> usize {
        while label[i] != i {
            label[i] = label[label[i]];
            i = label[i];
        }
        i
    }
    for i in 0..k {
        for j in (i + 1)..k {
            let d = (eig[i].0 - eig[j].0).hypot(eig[i].1 - eig[j].1);
            if d <= radius {
                let (ri, rj) = (find(&mut label, i), find(&mut label, j));
                if ri != rj {
                    label[rj] = ri;
                }
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut root_of_group: Vec<usize> = Vec::new();
    for i in 0..k {
        let r = find(&mut label, i);
        match root_of_group.iter().position(|&x| x == r) {
            Some(g) => groups[g].push(i),
            None => {
                root_of_group.push(r);
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// `n` after checking that `A` is square (n x n) and `B` has `n` rows.
fn check_pair(a: &Mat, b: &Mat) -> Result<usize, LinalgError> {
    let n = a.nrows();
    super::check_square(a, n, "A")?;
    if b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{}x{}", b.nrows(), b.ncols()),
        });
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: &[&[f64]]) -> Mat {
        let v: Vec<Vec<f64>> = rows.iter().map(|r| r.to_vec()).collect();
        crate::linalg::dense::from_rows(&v).unwrap()
    }

    fn close(x: (f64, f64), y: (f64, f64), tol: f64) -> bool {
        (x.0 - y.0).abs() <= tol && (x.1 - y.1).abs() <= tol
    }

    #[test]
    fn intuitive_example_is_controllable() {
        // Paper, Section V-A: [B, AB] = [[1, 1], [1, 0]] has full rank.
        let a = m(&[&[0.0, 1.0], &[0.0, 0.0]]);
        let b = m(&[&[1.0], &[1.0]]);
        assert!(
            uncontrollable_modes(&a, &b, DEFAULT_PBH_TOL)
                .unwrap()
                .is_empty()
        );
        assert!(is_controllable(&a, &b, DEFAULT_PBH_TOL).unwrap());
        assert!(is_stabilizable(&a, &b, DEFAULT_PBH_TOL).unwrap());
        // The adversary's C = [1 0] observes it (the paper's remark).
        let c = m(&[&[1.0, 0.0]]);
        assert!(is_observable(&a, &c, DEFAULT_PBH_TOL).unwrap());
        // ... and C = [0 1] does not: eigenvalue 0 is unobservable.
        let c2 = m(&[&[0.0, 1.0]]);
        let un = unobservable_modes(&a, &c2, DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1);
        assert!(close(un[0], (0.0, 0.0), 1e-12));
        assert!(!is_detectable(&a, &c2, DEFAULT_PBH_TOL).unwrap());
    }

    #[test]
    fn carex_1_2_is_stabilizable_only() {
        // CAREX 1.2 (Laub 1979 Ex. 2): eigenvalues 1 and -0.5; -0.5 is uncontrollable
        // (left eigenvector w = [1, 1]: w'A = [-0.5, -0.5] = -0.5 w' and w'B = 0).
        let a = m(&[&[4.0, 3.0], &[-4.5, -3.5]]);
        let b = m(&[&[1.0], &[-1.0]]);
        let un = uncontrollable_modes(&a, &b, DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1, "{un:?}");
        assert!(close(un[0], (-0.5, 0.0), 1e-12), "{un:?}");
        assert!(!is_controllable(&a, &b, DEFAULT_PBH_TOL).unwrap());
        assert!(is_stabilizable(&a, &b, DEFAULT_PBH_TOL).unwrap());
    }

    #[test]
    fn carex_2_1_limit_is_not_stabilizable() {
        // CAREX 2.1: A = diag(1, -2), B = [eps; 0]. At eps = 0 the unstable mode 1 is
        // uncontrollable; at the default eps = 1e-6 (and 1e-8) it is still controllable.
        let a = m(&[&[1.0, 0.0], &[0.0, -2.0]]);
        let b0 = m(&[&[0.0], &[0.0]]);
        let un = unstable_uncontrollable_modes(&a, &b0, DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1);
        assert!(close(un[0], (1.0, 0.0), 1e-14));
        assert!(!is_stabilizable(&a, &b0, DEFAULT_PBH_TOL).unwrap());
        // Both modes are uncontrollable with B = 0.
        assert_eq!(
            uncontrollable_modes(&a, &b0, DEFAULT_PBH_TOL)
                .unwrap()
                .len(),
            2
        );
        for eps in [1e-6, 1e-8] {
            let b = m(&[&[eps], &[0.0]]);
            let un = uncontrollable_modes(&a, &b, DEFAULT_PBH_TOL).unwrap();
            assert_eq!(un.len(), 1, "eps = {eps}: {un:?}");
            assert!(close(un[0], (-2.0, 0.0), 1e-14));
            assert!(is_stabilizable(&a, &b, DEFAULT_PBH_TOL).unwrap());
            // The PBH margin at l = 1 is eps / ||[A, B]||_F (closed form).
            let mg = pbh_margin(&a, &b, (1.0, 0.0)).unwrap();
            let scale = (1.0f64 + 4.0 + eps * eps).sqrt();
            assert!((mg - eps / scale).abs() <= 1e-12 * eps);
        }
    }

    #[test]
    fn jordan_blocks() {
        // A single Jordan block at 0 is controllable from its last state, not from its first.
        let a = m(&[&[0.0, 1.0], &[0.0, 0.0]]);
        assert!(is_controllable(&a, &m(&[&[0.0], &[1.0]]), DEFAULT_PBH_TOL).unwrap());
        let un = uncontrollable_modes(&a, &m(&[&[1.0], &[0.0]]), DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1);
        assert!(close(un[0], (0.0, 0.0), 1e-14));
        assert!(!is_stabilizable(&a, &m(&[&[1.0], &[0.0]]), DEFAULT_PBH_TOL).unwrap());

        // Two Jordan blocks for the same eigenvalue (geometric multiplicity 2) cannot be
        // controlled by one input: A = I, B = [1; 1].
        let eye = Mat::identity(2, 2);
        let un = uncontrollable_modes(&eye, &m(&[&[1.0], &[1.0]]), DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1);
        assert!(close(un[0], (1.0, 0.0), 1e-14));

        // A 3x3 Jordan block at 2, hidden by an orthogonal-ish similarity T (its computed
        // eigenvalues split by ~eps^(1/3)); uncontrollable from T e1, controllable from T e3.
        let j = m(&[&[2.0, 1.0, 0.0], &[0.0, 2.0, 1.0], &[0.0, 0.0, 2.0]]);
        let t = m(&[&[1.0, 0.3, -0.2], &[0.1, 1.0, 0.4], &[-0.3, 0.2, 1.0]]);
        let ti = t.clone().try_inverse().unwrap();
        let a3 = &t * &j * &ti;
        let e1 = m(&[&[1.0], &[0.0], &[0.0]]);
        let e3 = m(&[&[0.0], &[0.0], &[1.0]]);
        assert!(is_controllable(&a3, &(&t * &e3), DEFAULT_PBH_TOL).unwrap());
        let un = uncontrollable_modes(&a3, &(&t * &e1), DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 1, "{un:?}");
        assert!(close(un[0], (2.0, 0.0), 1e-8), "{un:?}");
    }

    #[test]
    fn complex_pair_uncontrollable() {
        // Oscillator (eigenvalues +-i) decoupled from a stable controlled state.
        let a = m(&[&[0.0, 1.0, 0.0], &[-1.0, 0.0, 0.0], &[0.0, 0.0, -1.0]]);
        let b = m(&[&[0.0], &[0.0], &[1.0]]);
        let un = uncontrollable_modes(&a, &b, DEFAULT_PBH_TOL).unwrap();
        assert_eq!(un.len(), 2, "{un:?}");
        assert!(close(un[0], (0.0, -1.0), 1e-12) && close(un[1], (0.0, 1.0), 1e-12));
        assert!(!is_stabilizable(&a, &b, DEFAULT_PBH_TOL).unwrap());
    }

    /// n = 90: a controllable random part of size 85 and an uncontrollable part with eigenvalues
    /// 0.5, -1, -4 and -2 +/- 3i, hidden by an orthogonal change of basis. The staircase screen
    /// finds exactly those modes, as the full PBH scan over every eigenvalue does.
    #[test]
    fn staircase_screen_agrees_with_the_full_scan() {
        // 3 inputs: a 29-step staircase, inconclusive, so every eigenvalue is tested;
        // 40 inputs: 3 steps, the screen decides.
        for k in [3, 40] {
            staircase_case(k);
        }
    }

    fn staircase_case(k: usize) {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (n, nc) = (90, 85);
        let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut a0 = Mat::zeros(n, n);
        let mut b0 = Mat::zeros(n, k);
        for i in 0..nc {
            for j in 0..n {
                a0[(i, j)] = g() / (n as f64).sqrt();
            }
            for j in 0..k {
                b0[(i, j)] = g();
            }
        }
        for i in nc..n {
            for j in 0..nc {
                a0[(i, j)] = 0.0;
            }
        }
        let a22 = m(&[
            &[-1.0, 0.3, 0.0, 0.1, 0.2],
            &[0.0, 0.5, 0.4, 0.0, 0.0],
            &[0.0, 0.0, -2.0, 3.0, 0.0],
            &[0.0, 0.0, -3.0, -2.0, 0.0],
            &[0.0, 0.0, 0.0, 0.0, -4.0],
        ]);
        a0.view_mut((nc, nc), (5, 5)).copy_from(&a22);
        let t = Mat::from_fn(n, n, |_, _| g()).qr().q();
        let a = &t * &a0 * t.transpose();
        let b = &t * &b0;
        let thr = STAIRCASE_TOL * frobenius(&a, &b);
        let verdict = staircase_uncontrollable_part(&a, &b, thr).unwrap();
        match (k, verdict) {
            (40, Staircase::Uncontrollable(a22)) => assert_eq!(a22.nrows(), 5),
            (40, _) => panic!("the 3-step staircase should decide"),
            (_, v) => assert!(matches!(v, Staircase::Inconclusive)),
        }
        let fast = modes(&a, &b, DEFAULT_PBH_TOL, true, true).unwrap();
        let full = modes(&a, &b, DEFAULT_PBH_TOL, false, true).unwrap();
        let want = [
            (0.5, 0.0),
            (-1.0, 0.0),
            (-2.0, -3.0),
            (-2.0, 3.0),
            (-4.0, 0.0),
        ];
        for got in [&fast, &full] {
            assert_eq!(got.len(), want.len(), "{got:?}");
            for (x, y) in got.iter().zip(want.iter()) {
                assert!(close(*x, *y, 1e-8), "{got:?}");
            }
        }
        // Controllable (B acts on every block): nothing, by both.
        let b2 = Mat::from_fn(n, k, |_, _| g());
        assert!(
            modes(&a, &b2, DEFAULT_PBH_TOL, true, true)
                .unwrap()
                .is_empty()
        );
        assert!(
            modes(&a, &b2, DEFAULT_PBH_TOL, false, true)
                .unwrap()
                .is_empty()
        );
    }

    /// The symmetric path against the full scan (one complex SVD per eigenvalue) on symmetric
    /// matrices: Penzl's heat model (weakly controllable: its staircase is inconclusive), a
    /// random symmetric `A` with an uncontrollable eigenvalue (`B` orthogonal to its
    /// eigenvector), and `A = -I` (one eigenvalue of multiplicity `n > m`).
    #[test]
    fn symmetric_path_agrees_with_the_full_scan() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let heat = crate::lowrank::generate::heat2d(12, 2, 2).unwrap();
        let a = crate::lowrank::sparse::to_dense(&heat.a);
        let thr = STAIRCASE_TOL * frobenius(&a, &heat.b);
        assert!(matches!(
            staircase_uncontrollable_part(&a, &heat.b, thr).unwrap(),
            Staircase::Inconclusive
        ));
        // The regions of B are placed symmetrically on the grid: dozens of modes are
        // uncontrollable, and both paths find the same ones.
        let fast = uncontrollable_modes(&a, &heat.b, DEFAULT_PBH_TOL).unwrap();
        let full = modes(&a, &heat.b, DEFAULT_PBH_TOL, false, false).unwrap();
        assert!(!full.is_empty());
        assert_eq!(fast.len(), full.len(), "{fast:?} vs {full:?}");
        for (x, y) in fast.iter().zip(full.iter()) {
            assert!(close(*x, *y, 1e-10 * a.norm()), "{fast:?} vs {full:?}");
        }

        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
        let n = 40;
        let u = Mat::from_fn(n, n, |_, _| g()).qr().q();
        let d = Mat::from_diagonal(&nalgebra::DVector::from_fn(n, |i, _| -1.0 - i as f64));
        let a = crate::linalg::symmetrize(&(&u * d * u.transpose()));
        // B orthogonal to the eigenvector of -8 (column 7 of U).
        let mut b0 = Mat::from_fn(n, 2, |_, _| g());
        b0.row_mut(7).fill(0.0);
        let b = &u * b0;
        let fast = uncontrollable_modes(&a, &b, DEFAULT_PBH_TOL).unwrap();
        let full = modes(&a, &b, DEFAULT_PBH_TOL, false, false).unwrap();
        assert_eq!(fast.len(), 1, "{fast:?}");
        assert_eq!(full.len(), 1, "{full:?}");
        assert!(close(fast[0], (-8.0, 0.0), 1e-10) && close(full[0], (-8.0, 0.0), 1e-8));
        let b2 = Mat::from_fn(n, 2, |_, _| g());
        assert!(
            uncontrollable_modes(&a, &b2, DEFAULT_PBH_TOL)
                .unwrap()
                .is_empty()
        );

        let eye = -Mat::identity(5, 5);
        let b = Mat::from_fn(5, 2, |_, _| g());
        let fast = uncontrollable_modes(&eye, &b, DEFAULT_PBH_TOL).unwrap();
        assert_eq!(fast, vec![(-1.0, 0.0)]);
    }

    /// Penzl's heat model at n = 400 (six minutes before the symmetric path): `A` is negative
    /// definite, so every mode the test finds uncontrollable must be stable, and `(A, B)`
    /// stabilizable; the modes found are eigenvalues of `A` at which `[A - lI, B]` is
    /// numerically rank deficient (checked by the full SVD at the first of them).
    #[test]
    fn heat_model_n400_is_stabilizable() {
        let heat = crate::lowrank::generate::heat2d(20, 2, 3).unwrap();
        let a = crate::lowrank::sparse::to_dense(&heat.a);
        let modes = uncontrollable_modes(&a, &heat.b, DEFAULT_PBH_TOL).unwrap();
        assert!(modes.iter().all(|l| l.0 < 0.0 && l.1 == 0.0));
        assert!(is_stabilizable(&a, &heat.b, DEFAULT_PBH_TOL).unwrap());
        if let Some(&l) = modes.first() {
            assert!(pbh_margin(&a, &heat.b, l).unwrap() <= DEFAULT_PBH_TOL);
        }
    }

    #[test]
    fn dimension_and_finiteness_errors() {
        let a = Mat::zeros(2, 2);
        assert!(matches!(
            uncontrollable_modes(&a, &Mat::zeros(3, 1), DEFAULT_PBH_TOL),
            Err(LinalgError::Dimension { .. })
        ));
        assert!(matches!(
            uncontrollable_modes(&Mat::zeros(2, 3), &Mat::zeros(2, 1), DEFAULT_PBH_TOL),
            Err(LinalgError::Dimension { .. })
        ));
        let mut an = a.clone();
        an[(0, 1)] = f64::NAN;
        assert!(matches!(
            uncontrollable_modes(&an, &Mat::zeros(2, 1), DEFAULT_PBH_TOL),
            Err(LinalgError::NonFinite { .. })
        ));
        assert!(
            uncontrollable_modes(&Mat::zeros(0, 0), &Mat::zeros(0, 1), DEFAULT_PBH_TOL)
                .unwrap()
                .is_empty()
        );
    }
}
