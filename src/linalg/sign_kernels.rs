//! The inverses of the sign iteration of the CARE (`super::riccati`, method step 2): the
//! symmetric `W = J Z` of every Hamiltonian iterate `Z` is inverted by LU, by Bunch–Kaufman, or
//! by block Cholesky elimination.
//!
//! Written by hand on faer's kernels: faer has the factorisations but no inverse of a symmetric
//! indefinite matrix and no block elimination.

/// How the sign iteration inverts the symmetric `W = J Z`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SignKernel {
    /// LU with partial pivoting, `2N^3` flops: the most robust (it keeps the sign of Hamiltonian
    /// eigenvalues ~1e-9 ||H|| from the origin, CAREX 2.4 at eps = 1e-9, where Bunch–Kaufman
    /// loses it).
    Lu,
    /// Bunch–Kaufman (rook pivoting), `N^3` flops: ~1.4x faster at n = 1000.
    Symmetric,
    /// Two Cholesky factorisations of `n x n` blocks ([`block_cholesky_inverse`]), also `N^3`
    /// flops but all in Cholesky, triangular solves and products, which run near the machine's
    /// peak (faer's Bunch–Kaufman factorisation runs at a fifth of it); Bunch–Kaufman for a step
    /// whose blocks are not definite.
    BlockCholesky,
}

impl SignKernel {
    /// `W^-1` and `log|det W|` for the symmetric `W = J Z` of order `2n`; `None` if singular.
    pub(super) fn invert(self, w: &faer::Mat<f64>, n: usize) -> Option<SymInverse> {
        match self {
            SignKernel::Lu => lu_inverse(w),
            SignKernel::Symmetric => sym_inverse(w),
            SignKernel::BlockCholesky => block_cholesky_inverse(w, n).or_else(|| sym_inverse(w)),
        }
    }
}

/// Order from which the sign iteration uses [`SignKernel::Symmetric`] first.
pub(super) const SYMMETRIC_KERNEL_MIN_N: usize = 128;

/// A symmetric inverse in permuted storage: `W^-1(r, c) = s(perm[r], perm[c])`, with
/// `log|det W|`.
pub(super) struct SymInverse {
    /// The inverse, permuted.
    pub(super) s: faer::Mat<f64>,
    /// The permutation.
    pub(super) perm: Vec<usize>,
    /// `log|det W|`.
    pub(super) logdet: f64,
}

/// Inverse (symmetrised) and `log|det W|` by LU; `None` if singular.
fn lu_inverse(w: &faer::Mat<f64>) -> Option<SymInverse> {
    let nn = w.nrows();
    let (mut s, logdet) = super::dense::lu_inverse(w.as_ref())?;
    for j in 0..nn {
        for i in j + 1..nn {
            let v = 0.5 * (s[(i, j)] + s[(j, i)]);
            s[(i, j)] = v;
            s[(j, i)] = v;
        }
    }
    Some(SymInverse {
        s,
        perm: (0..nn).collect(),
        logdet,
    })
}

/// Inverse of a symmetric (indefinite) matrix from its Bunch–Kaufman factorisation with rook
/// pivoting, `P W P' = L B L'`; `None` if `W` is singular.
///
/// `W^-1 = P' L^-T B^-1 L^-1 P`: the unit-triangular inverse, the block-diagonal scaling and the
/// triangular product (lower half only) cost `N^3` flops against `2N^3` for an LU-based inverse,
/// and the result is exactly symmetric. `P` is returned, not applied.
fn sym_inverse(w: &faer::Mat<f64>) -> Option<SymInverse> {
    use faer::linalg::cholesky::lblt::factor::{
        LbltParams, PivotingStrategy, cholesky_in_place, cholesky_in_place_scratch,
    };
    use faer::linalg::matmul::triangular::{BlockStructure, matmul};
    let nn = w.nrows();
    let par = super::dense::par_for(nn);
    let mut params: LbltParams = faer::Auto::<f64>::auto();
    params.pivoting = PivotingStrategy::Rook;
    let mut l = w.clone();
    let mut subdiag = faer::diag::Diag::<f64>::zeros(nn);
    let (mut fwd, mut bwd) = (vec![0usize; nn], vec![0usize; nn]);
    let mut mem = faer::dyn_stack::MemBuffer::new(cholesky_in_place_scratch::<usize, f64>(
        nn,
        par,
        params.into(),
    ));
    cholesky_in_place(
        l.as_mut(),
        subdiag.as_mut(),
        &mut fwd,
        &mut bwd,
        par,
        faer::dyn_stack::MemStack::new(&mut mem),
        params.into(),
    );
    let sd = subdiag.column_vector();
    // B^-1 blocks `(p, q, r, is_2x2)` and log|det B| (L is unit triangular).
    let mut binv = vec![(0.0, 0.0, 0.0, false); nn];
    let mut logdet = 0.0;
    let mut i = 0;
    while i < nn {
        if sd[i] == 0.0 || i + 1 == nn {
            let d = l[(i, i)];
            if !(d != 0.0 && d.is_finite()) {
                return None;
            }
            logdet += d.abs().ln();
            binv[i] = (1.0 / d, 0.0, 0.0, false);
            i += 1;
        } else {
            let (a, b, c) = (l[(i, i)], sd[i], l[(i + 1, i + 1)]);
            let det = a * c - b * b;
            if !(det != 0.0 && det.is_finite()) {
                return None;
            }
            logdet += det.abs().ln();
            binv[i] = (c / det, -b / det, a / det, true);
            i += 2;
        }
    }
    let mut linv = faer::Mat::<f64>::zeros(nn, nn);
    faer::linalg::triangular_inverse::invert_unit_lower_triangular(linv.as_mut(), l.as_ref(), par);
    drop(l);
    // M = B^-1 L^-1, column by column (L^-1 is unit lower triangular; its stored diagonal and
    // upper part are not read).
    let mut m = faer::Mat::<f64>::zeros(nn, nn);
    for j in 0..nn {
        let lcol = linv.col_as_slice(j);
        let mcol = m.col_as_slice_mut(j);
        let lij = |i: usize| match i.cmp(&j) {
            std::cmp::Ordering::Less => 0.0,
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Greater => lcol[i],
        };
        let mut i = if j > 0 && binv[j - 1].3 { j - 1 } else { j };
        while i < nn {
            let (p, q, r, two) = binv[i];
            if two {
                let (x, y) = (lij(i), lij(i + 1));
                mcol[i] = p * x + q * y;
                mcol[i + 1] = q * x + r * y;
                i += 2;
            } else {
                mcol[i] = p * lij(i);
                i += 1;
            }
        }
    }
    // S = L^-T M (lower half), then mirrored.
    let mut s = faer::Mat::<f64>::zeros(nn, nn);
    matmul(
        s.as_mut(),
        BlockStructure::TriangularLower,
        faer::Accum::Replace,
        linv.transpose(),
        BlockStructure::UnitTriangularUpper,
        m.as_ref(),
        BlockStructure::Rectangular,
        1.0,
        par,
    );
    super::dense::mirror_lower(&mut s);
    Some(SymInverse {
        s,
        perm: bwd,
        logdet,
    })
}

/// `W^-1` by block elimination when both diagonal blocks of the iterate are definite; `None`
/// when a Cholesky factorisation fails (then the caller uses Bunch–Kaufman).
///
/// Every Hamiltonian iterate of the sign iteration keeps the form `Z = [A_k, -G_k; -Q_k, -A_k']`
/// with `Q_k, G_k` positive semidefinite when `Q, G` are (the Newton iteration preserves the
/// definiteness of the off-diagonal blocks, Byers 1987), so `W = J Z = [-Q_k, -A_k'; -A_k, G_k]`
/// has a negative definite `(1, 1)` block (for `Q > 0`) and the positive definite Schur
/// complement `S = G_k + A_k Q_k^-1 A_k'`. With `Q_k = L L'`, `S = M M'`, `H = L^-1 A_k'` and
/// `P = M^-1 A_k Q_k^-1`,
///
/// ```text
/// W^-1 = [-Q_k^-1 + P'P, -(M^-T P)'; -M^-T P, S^-1],   |det W| = det Q_k det S,
/// ```
///
/// about `8 n^3 = N^3` flops, like Bunch–Kaufman, but at the speed of Cholesky and triangular
/// solves (measured at n = 1000, N = 2000: 0.11 s against 0.26 s a step).
fn block_cholesky_inverse(w: &faer::Mat<f64>, n: usize) -> Option<SymInverse> {
    use faer::linalg::matmul::matmul;
    use faer::linalg::solvers::DenseSolveCore;
    use faer::linalg::triangular_solve::{
        solve_lower_triangular_in_place, solve_upper_triangular_in_place,
    };
    let nn = 2 * n;
    let par = super::dense::par_for(nn);
    let q = faer::Mat::<f64>::from_fn(n, n, |i, j| -w[(i, j)]);
    let llt_q = q.llt(faer::Side::Lower).ok()?;
    let l = llt_q.L();
    // H = L^-1 A' with A = -W21, so A' = -W12.
    let mut h = faer::Mat::<f64>::from_fn(n, n, |i, j| -w[(i, n + j)]);
    solve_lower_triangular_in_place(l, h.as_mut(), par);
    // S = G + H'H.
    let mut sc = faer::Mat::<f64>::from_fn(n, n, |i, j| w[(n + i, n + j)]);
    matmul(sc.as_mut(), faer::Accum::Add, h.transpose(), &h, 1.0, par);
    let llt_s = sc.llt(faer::Side::Lower).ok()?;
    let m = llt_s.L();
    // E' = L^-T H = Q^-1 A'; P = M^-1 E.
    solve_upper_triangular_in_place(l.transpose(), h.as_mut(), par);
    let mut p = h.transpose().to_owned();
    drop(h);
    solve_lower_triangular_in_place(m, p.as_mut(), par);
    let mut logdet = 0.0;
    for i in 0..n {
        let (dl, dm) = (l[(i, i)], m[(i, i)]);
        if !(dl > 0.0 && dm > 0.0) {
            return None;
        }
        logdet += 2.0 * (dl.ln() + dm.ln());
    }
    let mut s = faer::Mat::<f64>::zeros(nn, nn);
    // (1, 1): P'P - Q^-1.
    let qinv = llt_q.inverse();
    s.as_mut()
        .submatrix_mut(0, 0, n, n)
        .copy_from(faer::Scale(-1.0) * &qinv);
    drop(qinv);
    matmul(
        s.as_mut().submatrix_mut(0, 0, n, n),
        faer::Accum::Add,
        p.transpose(),
        &p,
        1.0,
        par,
    );
    // (2, 1): -M^-T P.
    solve_upper_triangular_in_place(m.transpose(), p.as_mut(), par);
    let sinv = llt_s.inverse();
    for j in 0..n {
        for i in 0..n {
            s[(n + i, j)] = -p[(i, j)];
            s[(j, n + i)] = -p[(i, j)];
            s[(n + i, n + j)] = sinv[(i, j)];
        }
    }
    let finite = (0..nn).all(|j| s.col_as_slice(j).iter().all(|v| v.is_finite()));
    finite.then(|| SymInverse {
        s,
        perm: (0..nn).collect(),
        logdet,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Block Cholesky against LU on a `W = [-Q, -A'; -A, G]` (`Q > 0`, `G >= 0` singular): the
    /// same inverse (`W W^-1 = I`) and `log|det W|`; and `None` when `Q` is indefinite.
    #[test]
    fn block_cholesky_matches_lu() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let n = 9;
        let mut randn = |r: usize, c: usize| {
            faer::Mat::<f64>::from_fn(r, c, |_, _| {
                rng.sample::<f64, _>(rand_distr::StandardNormal)
            })
        };
        let a = randn(n, n);
        let b = randn(n, 3);
        let c = randn(n, n);
        let q = &c * c.transpose() + faer::Mat::<f64>::identity(n, n);
        let g = &b * b.transpose();
        let w = faer::Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, true) => -q[(i, j)],
            (true, false) => -a[(j - n, i)],
            (false, true) => -a[(i - n, j)],
            (false, false) => g[(i - n, j - n)],
        });
        let block = block_cholesky_inverse(&w, n).unwrap();
        let lu = lu_inverse(&w).unwrap();
        let eye = faer::Mat::<f64>::identity(2 * n, 2 * n);
        let err = (&w * &block.s - &eye).norm_l2();
        assert!(err < 1e-10, "{err}");
        assert!((&block.s - &lu.s).norm_l2() < 1e-10 * lu.s.norm_l2());
        assert!((block.logdet - lu.logdet).abs() < 1e-10 * lu.logdet.abs().max(1.0));
        // An indefinite (1, 1) block: no block elimination.
        let mut w2 = w.clone();
        w2[(0, 0)] = 1.0;
        assert!(block_cholesky_inverse(&w2, n).is_none());
    }
}
