//! Eigenvalue summaries: symmetric spectra and closed-loop (general) spectra.

use crate::Mat;
use nalgebra::Complex;

/// Order above which eigenvalues are computed by `faer` (blocked Hessenberg/tridiagonal reduction
/// and multishift QR with aggressive early deflation: 0.35 s for a general n = 1000 matrix,
/// against 2.5 s for `nalgebra`'s unblocked Schur decomposition).
const FAER_EIG_MIN_N: usize = 64;

/// Eigenvalues of the symmetric part of `m`, in descending order.
pub fn sym_eigenvalues(m: &Mat) -> Vec<f64> {
    if m.is_empty() {
        return Vec::new();
    }
    let s = super::symmetrize(m);
    if s.nrows() >= FAER_EIG_MIN_N
        && let Ok(mut ev) = super::dense::as_faer(&s).self_adjoint_eigenvalues(faer::Side::Lower)
    {
        ev.sort_by(|a, b| b.total_cmp(a));
        return ev;
    }
    let mut ev: Vec<f64> = s.symmetric_eigenvalues().iter().cloned().collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    ev
}

/// Eigenvalues of a general square matrix as `(re, im)`, sorted by real part, then imaginary part.
///
/// Returns `None` if the QR iteration of the Schur decomposition fails to converge.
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
    let s = if amax > 1e150 || (amax > 0.0 && amax < 1e-150) {
        amax
    } else {
        1.0
    };
    let scaled;
    let m = if s == 1.0 {
        m
    } else {
        scaled = m / s;
        &scaled
    };
    let mut out: Vec<(f64, f64)> = if m.nrows() >= FAER_EIG_MIN_N {
        faer_eigenvalues(m)?
    } else {
        let cap = 100 * m.nrows().max(10);
        let schur = m.clone().try_schur(f64::EPSILON, cap)?;
        let ev = schur.complex_eigenvalues();
        ev.iter().map(|c: &Complex<f64>| (c.re, c.im)).collect()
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

/// Largest real part of the eigenvalues (the closed-loop stability margin is its negative).
/// `+inf` when the eigenvalues cannot be computed.
pub fn max_real_eigenvalue(m: &Mat) -> f64 {
    match closed_loop_eigenvalues(m) {
        Some(ev) => ev.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max),
        None => f64::INFINITY,
    }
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
