//! The real Schur form `A = U T U'` of a dense real matrix at large order, by faer's kernels:
//! the blocked, parallel Householder reduction to Hessenberg form
//! (`faer::linalg::evd::hessenberg`), the blocked formation of its orthogonal factor, and the
//! small-bulge multishift QR algorithm with aggressive early deflation (LAPACK's `DHSEQR`) on the
//! Hessenberg matrix, accumulating into that factor.
//!
//! # Why a crate of its own
//!
//! faer 0.24 runs exactly this inside its eigendecomposition but keeps the QR stage private
//! (`pub(crate) mod real_schur`), and its public eigendecomposition returns eigenvectors, not the
//! Schur form. [`multishift`] is faer's file, vendored unchanged but for its imports (see its
//! header). It uses `unsafe` (faer's own `const_cast` of workspace views into the matrix it
//! works on), which the `advobs` crate forbids; here it is confined to that vendored file, and
//! [`real_schur`] is safe.
//!
//! The caller gets `T` exactly as `DHSEQR` leaves it: quasi-upper-triangular with 1x1 and 2x2
//! diagonal blocks, the 2x2 blocks standardised by `DLANV2` where the QR deflated them, zeros
//! below the subdiagonal (stale entries there are cleared). [`standardise_2x2`] exposes `DLANV2`
//! for a caller that wants to re-standardise.

#[rustfmt::skip]
pub mod multishift;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::{evd, householder};
use faer::{Mat, MatRef, Par};

/// The real Schur form `A = U T U'`; `None` when the QR iteration does not converge (faer's
/// iteration cap, `30 max(10, n)` sweeps) or `A` has a non-finite entry. Returns `(U, T)`.
///
/// `par`: the parallelism of the blocked stages (`Par::Seq` for small matrices).
pub fn real_schur(a: MatRef<'_, f64>, par: Par) -> Option<(Mat<f64>, Mat<f64>)> {
    let n = a.nrows();
    assert_eq!(a.ncols(), n, "real_schur: A must be square");
    if n == 0 {
        return Some((Mat::zeros(0, 0), Mat::zeros(0, 0)));
    }
    for j in 0..n {
        for i in 0..n {
            if !a[(i, j)].is_finite() {
                return None;
            }
        }
    }
    let bs = faer::linalg::qr::no_pivoting::factor::recommended_block_size::<f64>(n - 1, n - 1);
    let params: evd::SchurParams = faer::Auto::<f64>::auto();
    let mut mem = MemBuffer::new(StackReq::any_of(&[
        evd::hessenberg::hessenberg_in_place_scratch::<f64>(n, bs, par, Default::default()),
        householder::apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(
            n - 1,
            bs,
            n - 1,
        ),
        evd::schur::multishift_qr_scratch::<f64>(n, n, true, true, par, params),
    ]));
    let stack = MemStack::new(&mut mem);
    let mut h = a.to_owned();
    let mut z = Mat::<f64>::identity(n, n);
    if n > 1 {
        let mut hh = Mat::<f64>::zeros(bs, n - 1);
        evd::hessenberg::hessenberg_in_place(
            h.as_mut(),
            hh.as_mut(),
            par,
            stack,
            Default::default(),
        );
        householder::apply_block_householder_sequence_on_the_right_in_place_with_conj(
            h.as_ref().submatrix(1, 0, n - 1, n - 1),
            hh.as_ref(),
            faer::Conj::No,
            z.as_mut().submatrix_mut(1, 1, n - 1, n - 1),
            par,
            stack,
        );
        clear_below_subdiagonal(&mut h);
    }
    let (mut w_re, mut w_im) = (faer::Col::<f64>::zeros(n), faer::Col::<f64>::zeros(n));
    let (info, _, _) = multishift::multishift_qr(
        true,
        h.as_mut(),
        Some(z.as_mut()),
        w_re.as_mut(),
        w_im.as_mut(),
        0,
        n,
        par,
        stack,
        params,
    );
    if info != 0 {
        return None;
    }
    clear_below_subdiagonal(&mut h);
    Some((z, h))
}

fn clear_below_subdiagonal(h: &mut Mat<f64>) {
    let n = h.nrows();
    for j in 0..n {
        for i in j + 2..n {
            h[(i, j)] = 0.0;
        }
    }
}

/// LAPACK's `DLANV2`: the standardised Schur form of the 2x2 block `[[a, b], [c, d]]` and the
/// rotation `(cs, sn)` that produces it: `[[a', b'], [c', d']] = G' [[a, b], [c, d]] G` with
/// `G = [[cs, -sn], [sn, cs]]`; either `c' = 0` (real eigenvalues) or `a' = d'` and
/// `b' c' < 0` (a complex pair).
pub fn standardise_2x2(a: f64, b: f64, c: f64, d: f64) -> ((f64, f64, f64, f64), (f64, f64)) {
    let (block, _, _, rot) = multishift::lahqr_schur22(a, b, c, d);
    (block, rot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `U` orthogonal, `U T U' = A`, `T` quasi-triangular, at orders below and above faer's
    /// blocking threshold (75), with complex pairs.
    #[test]
    fn schur_form_reconstructs_a() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for n in [1usize, 2, 5, 40, 200] {
            let a = Mat::<f64>::from_fn(n, n, |_, _| rng.random::<f64>() - 0.5);
            let (u, t) = real_schur(a.as_ref(), Par::Seq).unwrap();
            let orth = (u.transpose() * &u - Mat::<f64>::identity(n, n)).norm_l2();
            assert!(orth < 1e-13 * (n as f64).sqrt(), "n = {n}: {orth:e}");
            let back = (&u * &t * u.transpose() - &a).norm_l2();
            assert!(back < 1e-13 * a.norm_l2(), "n = {n}: {back:e}");
            for i in 2..n {
                assert!(
                    !(t[(i, i - 1)] != 0.0 && t[(i - 1, i - 2)] != 0.0),
                    "n = {n}"
                );
            }
        }
    }

    /// `DLANV2` on a block with real eigenvalues splits it; on a complex pair it equalises the
    /// diagonal; the rotation is a similarity (trace and determinant preserved).
    #[test]
    fn standardise_2x2_is_a_similarity() {
        for (a, b, c, d) in [(1.0, 2.0, 3.0, 4.0), (1.0, -5.0, 2.0, 3.0)] {
            let ((a2, b2, c2, d2), (cs, sn)) = standardise_2x2(a, b, c, d);
            assert!((cs * cs + sn * sn - 1.0).abs() < 1e-15);
            assert!((a2 + d2 - (a + d)).abs() < 1e-13);
            assert!((a2 * d2 - b2 * c2 - (a * d - b * c)).abs() < 1e-12);
            assert!(c2 == 0.0 || (a2 == d2 && b2 * c2 < 0.0));
        }
    }
}
