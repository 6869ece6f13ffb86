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
    let n = a.nrows();
    super::check_square(a, n, "A")?;
    if b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{}x{}", b.nrows(), b.ncols()),
        });
    }
    super::check_finite(a, "A")?;
    super::check_finite(b, "B")?;
    if n == 0 {
        return Ok(Vec::new());
    }
    let eig = super::closed_loop_eigenvalues(a).ok_or(LinalgError::NotConverged {
        what: "Schur decomposition of A (PBH test)",
        iterations: 0,
    })?;
    let scale = frobenius(a, b).max(f64::MIN_POSITIVE);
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
    let margin = STABILITY_MARGIN * a.norm().max(1.0);
    Ok(uncontrollable_modes(a, b, tol)?
        .into_iter()
        .filter(|l| l.0 >= -margin)
        .collect())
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
    let n = a.nrows();
    super::check_square(a, n, "A")?;
    if b.nrows() != n {
        return Err(LinalgError::Dimension {
            what: "B",
            expected: format!("{n} rows"),
            got: format!("{}x{}", b.nrows(), b.ncols()),
        });
    }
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
