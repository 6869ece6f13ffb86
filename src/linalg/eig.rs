//! Eigenvalue summaries: symmetric spectra and closed-loop (general) spectra.

use crate::{Mat, Vector};
use nalgebra::Complex;

/// Order above which eigenvalues are computed by `faer` (blocked Hessenberg/tridiagonal reduction
/// and multishift QR with aggressive early deflation: 0.35 s for a general n = 1000 matrix,
/// against 2.5 s for `nalgebra`'s unblocked Schur decomposition).
const FAER_EIG_MIN_N: usize = 64;

/// Iteration cap of nalgebra's QR iterations, per unit of the order (`max_niter = CAP * n`,
/// at least `CAP * 10`; `CAP * n + 1000` for the general eigenvalues). nalgebra's own `schur()`,
/// `complex_eigenvalues()` and `symmetric_eigenvalues()` pass `max_niter = 0`, "no limit": its
/// Schur iteration has no exceptional shifts and cycles for ever on e.g. the 3 x 3 nilpotent
/// lower shift or a 10-cycle permutation matrix (`tests/hardening.rs`,
/// `eigenvalues_of_matrices_that_stall_qr`).
const QR_CAP_PER_N: usize = 100;

/// Spectral norm `max |lambda_i|` of a symmetric matrix from its eigenvalues
/// ([`sym_eigenvalues`]; `max |m_ii|` for a diagonal one), a fraction of the cost of the SVD of
/// [`super::spectral_norm`] (at n = 1000 the two SVDs of the dual search's multiplier scale took
/// 0.9 s). NaN for a NaN entry, `+inf` for an infinite one, like [`super::spectral_norm`].
///
/// ```
/// let m = nalgebra::dmatrix![2.0, 1.0; 1.0, -3.0];
/// let want = advobs::linalg::spectral_norm(&m);
/// assert!((advobs::linalg::eig::sym_spectral_norm(&m) - want).abs() < 1e-14 * want);
/// ```
pub fn sym_spectral_norm(m: &Mat) -> f64 {
    if !super::is_finite(m) {
        return super::spectral_norm(m);
    }
    let n = m.nrows();
    if (0..n).all(|j| (0..n).all(|i| i == j || m[(i, j)] == 0.0)) {
        return m.diagonal().iter().fold(0.0, |acc, v| acc.max(v.abs()));
    }
    let ev = sym_eigenvalues(m);
    if ev.iter().any(|v| v.is_nan()) {
        return f64::NAN;
    }
    ev.iter().fold(0.0, |acc, v| acc.max(v.abs()))
}

/// Eigenvalues of the symmetric part of `m`, in descending order.
///
/// All NaN when `m` has a NaN or infinite entry (its spectrum is undefined) or, which has not been
/// seen, when neither nalgebra's capped QR iteration nor faer's converges. Where `(m + m') / 2`
/// overflows (entries near `f64::MAX`) the symmetric part is formed as `m / 2 + m' / 2`.
pub fn sym_eigenvalues(m: &Mat) -> Vec<f64> {
    if m.is_empty() {
        return Vec::new();
    }
    let n = m.nrows();
    let mut s = super::symmetrize(m);
    if !super::is_finite(&s) && super::is_finite(m) {
        s = m * 0.5 + m.transpose() * 0.5;
    }
    if !super::is_finite(&s) {
        return vec![f64::NAN; n];
    }
    let faer = |s: &Mat| {
        super::dense::as_faer(s)
            .self_adjoint_eigenvalues(faer::Side::Lower)
            .ok()
    };
    let nalgebra = |s: &Mat| {
        s.clone()
            .try_symmetric_eigen(f64::EPSILON, QR_CAP_PER_N * n.max(10))
            .map(|e| e.eigenvalues.iter().cloned().collect::<Vec<f64>>())
    };
    let ev = if n >= FAER_EIG_MIN_N {
        faer(&s).or_else(|| nalgebra(&s))
    } else {
        nalgebra(&s).or_else(|| faer(&s))
    };
    let Some(mut ev) = ev else {
        return vec![f64::NAN; n];
    };
    ev.sort_by(|a, b| b.total_cmp(a));
    ev
}

/// Eigenvalues of a general square matrix as `(re, im)`, sorted by real part, then imaginary part:
/// the crate's one general eigenvalue routine (closed loops, PBH tests, pole placement).
///
/// Small matrices (order below 64) use nalgebra's real Schur decomposition with a capped number
/// of QR steps. Its iteration has no exceptional shifts and can cycle for ever on some matrices
/// with repeated eigenvalues (the 3 x 3 nilpotent lower shift, a closed loop with a triple
/// pole), so on failure the transpose and two orthogonally similar matrices (same spectrum) are
/// tried, then the same with a looser deflation threshold, and finally faer's QR algorithm
/// (LAPACK-style, with exceptional shifts and its own cap). Large matrices go to faer first and
/// to nalgebra only if faer fails. Entries far from 1 in magnitude
/// (beyond `1e+-150`) would overflow inside the QR iteration (the discriminant of a 2 x 2 block
/// at ~1e165 gives NaN imaginary parts; fuzz regression `place_huge_closed_loop_nan_poles`):
/// the eigenvalues are computed for `m / max|m_ij|` and scaled back.
///
/// Returns `None` only if every method fails, or for NaN/inf entries.
pub fn closed_loop_eigenvalues(m: &Mat) -> Option<Vec<(f64, f64)>> {
    if m.is_empty() {
        return Some(Vec::new());
    }
    if !super::is_finite(m) {
        return None;
    }
    // Entries far from 1 in magnitude overflow (or underflow) inside the QR iteration: solve for
    // m / s, whose eigenvalues are those of m divided by s.
    let amax = m.amax();
    let s = if moderate_entries(m) { 1.0 } else { amax };
    let scaled;
    let m = if s == 1.0 {
        m
    } else {
        scaled = m / s;
        &scaled
    };
    let mut out: Vec<(f64, f64)> = if m.nrows() >= FAER_EIG_MIN_N {
        faer_eigenvalues(m).or_else(|| nalgebra_eigenvalues(m))?
    } else {
        nalgebra_eigenvalues(m).or_else(|| faer_eigenvalues(m))?
    };
    if s != 1.0 {
        for e in &mut out {
            *e = (e.0 * s, e.1 * s);
        }
    }
    if out.iter().any(|e| !(e.0.is_finite() && e.1.is_finite())) {
        return None;
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    Some(out)
}

/// `true` when the largest entry of `m` is within `1e+-150` of 1 (or `m` is zero): the range
/// where a QR iteration on `m` itself neither overflows nor underflows, so eigenvalues read off
/// any real Schur form of `m` are as good as [`closed_loop_eigenvalues`]' (which rescales
/// outside it).
pub fn moderate_entries(m: &Mat) -> bool {
    let amax = m.amax();
    amax == 0.0 || (1e-150..=1e150).contains(&amax)
}

/// `true` when the eigenvalues `ev` of `m` sum to its trace up to a backward-stable
/// decomposition's rounding (`1e3 n eps ||m||_F`, and the imaginary parts to zero).
///
/// A real Schur form is an orthogonal similarity, so it keeps the trace to rounding; nalgebra's
/// does not always (`solvers/nalgebra_schur_trace`: `[[-8, -17], [-1.2e-159, -8]]` came back as
/// `-8.0000041` twice, off the trace by 8e-6), and such a result is refused.
pub(crate) fn consistent_with_trace(m: &Mat, ev: &[(f64, f64)]) -> bool {
    let (re, im) = ev.iter().fold((0.0, 0.0), |(r, i), e| (r + e.0, i + e.1));
    let tol = 1e3 * m.nrows().max(1) as f64 * f64::EPSILON * m.norm();
    ev.len() == m.nrows() && (re - m.trace()).abs() <= tol && im.abs() <= tol
}

/// Eigenvalues by nalgebra's real Schur decomposition, capped at `100 n + 1000` QR steps, tried
/// on `m`, `m'`, `H1 m H1` and `H2 m H2` (`H1`, `H2` Householder reflections: orthogonally
/// similar, so the same spectrum) with the deflation threshold `eps`, then `16 eps` and
/// `256 eps` (still a backward error of ~1e-14); the first finite result wins. Unsorted.
fn nalgebra_eigenvalues(m: &Mat) -> Option<Vec<(f64, f64)>> {
    let n = m.nrows();
    let limit = QR_CAP_PER_N * n + 1000;
    // Built on demand: the first candidate almost always converges.
    let candidate = |k: usize| -> Mat {
        let v = match k {
            0 => return m.clone(),
            1 => return m.transpose(),
            2 => Vector::from_fn(n, |i, _| (i + 1) as f64),
            _ => Vector::from_fn(n, |i, _| if i % 2 == 0 { 1.0 } else { -0.5 }),
        };
        let v = v.normalize();
        let h = Mat::identity(n, n) - &v * v.transpose() * 2.0;
        &h * m * &h
    };
    for eps in [1.0, 16.0, 256.0].map(|k| k * f64::EPSILON) {
        for k in 0..4 {
            let Some(schur) = candidate(k).try_schur(eps, limit) else {
                continue;
            };
            let out: Vec<(f64, f64)> = schur
                .complex_eigenvalues()
                .iter()
                .map(|z: &Complex<f64>| (z.re, z.im))
                .collect();
            if out.iter().all(|z| z.0.is_finite() && z.1.is_finite())
                && consistent_with_trace(m, &out)
            {
                return Some(out);
            }
        }
    }
    None
}

/// Largest real part of a list of eigenvalues (`-inf` for none).
pub(crate) fn max_real_part(ev: &[(f64, f64)]) -> f64 {
    ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max)
}

/// Largest real part of the eigenvalues (the closed-loop stability margin is its negative).
/// `+inf` when the eigenvalues cannot be computed.
pub fn max_real_eigenvalue(m: &Mat) -> f64 {
    closed_loop_eigenvalues(m).map_or(f64::INFINITY, |ev| max_real_part(&ev))
}

/// Eigenvalues by `faer` (Hessenberg reduction and multishift QR, no eigenvectors), with the
/// parallelism chosen by size ([`super::dense::par_for`]).
fn faer_eigenvalues(m: &Mat) -> Option<Vec<(f64, f64)>> {
    use faer::linalg::evd::{self, ComputeEigenvectors};
    let n = m.nrows();
    let par = super::dense::par_for(n);
    let mut re = faer::diag::Diag::<f64>::zeros(n);
    let mut im = faer::diag::Diag::<f64>::zeros(n);
    let mut mem = faer::dyn_stack::MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        par,
        Default::default(),
    ));
    evd::evd_real(
        super::dense::as_faer(m),
        re.as_mut(),
        im.as_mut(),
        None,
        None,
        par,
        faer::dyn_stack::MemStack::new(&mut mem),
        Default::default(),
    )
    .ok()?;
    let (re, im) = (re.column_vector(), im.column_vector());
    Some((0..n).map(|i| (re[i], im[i])).collect())
}

#[cfg(test)]
mod trace_tests {
    use super::*;

    /// nalgebra's real Schur form of `[[-8, -17], [-1.2e-159, -8]]` (a closed loop of the fuzzed
    /// placement `solvers/nalgebra_schur_trace`) has `-8.0000041` twice on its diagonal, which is
    /// not a similarity (trace `-16`); the eigenvalues are `-8 +- 1.4e-79` (closed form), and
    /// the result must sum to the trace.
    #[test]
    fn eigenvalues_keep_the_trace() {
        let m = Mat::from_row_slice(2, 2, &[-8.0, -17.0, -1.2083472498478558e-159, -8.0]);
        let ev = closed_loop_eigenvalues(&m).unwrap();
        for e in &ev {
            assert!((e.0 + 8.0).abs() <= 1e-12 && e.1.abs() <= 1e-12, "{ev:?}");
        }
        assert!(consistent_with_trace(&m, &ev));
        assert!(!consistent_with_trace(&m, &[(-8.000004133261877, 0.0); 2]));
    }
}
