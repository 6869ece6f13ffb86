//! LAPACK routines: `?syevr`, `?potrf`, `?potrs`, `?gesdd`, `?gesvd`,
//! `?gesv`.
//!
//! Every routine validates its arguments in LAPACK's order and reports the
//! first bad one as `INFO = -i` *before* touching any array; a null pointer
//! for an array that the call would access counts as a bad argument. A panic
//! inside faer (which would otherwise abort the process, since it cannot
//! unwind through `extern "C"`) is reported as a positive `INFO`.

use crate::blas::{axpy, dot, ptr_ok};
use crate::export::export;
use crate::util::{
    Real, mat_mut, mat_ref, max1, no_unwind, rd_char, rd_int, rd_val, slice, slice_mut, span,
};
use core::ffi::{c_char, c_int};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::svd::ComputeSvdVectors;
use faer::{Mat, MatRef, Par};

/// Writes `info` through `p` if non-null.
///
/// # Safety
/// `p` is null or valid for writing one `c_int`.
#[inline(always)]
unsafe fn set_info(p: *mut c_int, info: c_int) {
    if !p.is_null() {
        // SAFETY: non-null and valid for writes (contract).
        unsafe { *p = info };
    }
}

/// Sizes below which hand-written loops are used instead of faer.
const SMALL_CHOL: usize = 32;
const SMALL_LU: usize = 24;
const SMALL_SOLVE: usize = 32 * 32 * 32;

// ---------------------------------------------------------------------------
// ?syevr
// ---------------------------------------------------------------------------

/// Generic `?syevr`.
///
/// # Safety
/// As for the exported `?syevr_`.
#[allow(clippy::too_many_arguments)]
unsafe fn syevr<T: Real>(
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    vl: *const T,
    vu: *const T,
    il: *const c_int,
    iu: *const c_int,
    abstol: *const T,
    m: *mut c_int,
    w: *mut T,
    z: *mut T,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut T,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    let _ = abstol; // faer chooses its own (full-accuracy) tolerance
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (jz, rg, ul, n, lda, ldz, lwork, liwork) = unsafe {
        (
            rd_char(jobz),
            rd_char(range),
            rd_char(uplo),
            rd_int(n),
            rd_int(lda),
            rd_int(ldz),
            rd_int(lwork),
            rd_int(liwork),
        )
    };
    let wantz = jz == b'V';
    let (alleig, valeig, indeig) = (rg == b'A', rg == b'V', rg == b'I');
    let lower = ul == b'L';
    let lquery = lwork == -1 || liwork == -1;
    let lwmin = max1(26 * n.max(0));
    let liwmin = max1(10 * n.max(0));
    let nu = n.max(0) as usize;
    // Range bounds are only read when used.
    let mut bounds: (T, T) = (T::ZERO, T::ZERO);
    let mut idx: (c_int, c_int) = (1, n.max(0));
    let mut e = 0;
    if !(wantz || jz == b'N') {
        e = -1;
    } else if !(alleig || valeig || indeig) {
        e = -2;
    } else if !(lower || ul == b'U') {
        e = -3;
    } else if n < 0 {
        e = -4;
    } else if !ptr_ok(a, span(nu, nu, lda.max(0) as usize)) {
        e = -5;
    } else if lda < max1(n) {
        e = -6;
    } else if valeig {
        // SAFETY: null or valid for reads (contract).
        match unsafe { (rd_val(vl), rd_val(vu)) } {
            (None, _) => e = -7,
            (_, None) => e = -8,
            (Some(l), Some(u)) => {
                if n > 0 && u <= l {
                    e = -8;
                }
                bounds = (l, u);
            }
        }
    } else if indeig {
        // SAFETY: null or valid for reads (contract).
        let (l, u) = unsafe { (rd_int(il), rd_int(iu)) };
        if l < 1 || l > max1(n) {
            e = -9;
        } else if u < n.min(l) || u > n {
            e = -10;
        }
        idx = (l, u);
    }
    if e == 0 {
        if m.is_null() {
            e = -12;
        } else if !ptr_ok(w, nu) {
            e = -13;
        } else if wantz && !ptr_ok(z, nu) {
            e = -14;
        } else if ldz < 1 || (wantz && ldz < n) {
            e = -15;
        } else if wantz && !ptr_ok(isuppz, nu) {
            e = -16;
        } else if work.is_null() {
            e = -17;
        } else if lwork < lwmin && !lquery {
            e = -18;
        } else if iwork.is_null() {
            e = -19;
        } else if liwork < liwmin && !lquery {
            e = -20;
        }
    }
    if e != 0 {
        // SAFETY: info is null or valid for writes (contract).
        unsafe { set_info(info, e) };
        return;
    }
    // SAFETY: work and iwork are non-null and hold at least one element.
    unsafe {
        *work = T::work_size(lwmin as usize);
        *iwork = liwmin;
        *m = 0;
        set_info(info, 0);
    }
    if lquery || n == 0 {
        return;
    }
    let (n, lda, ldz) = (nu, lda as usize, ldz as usize);
    // SAFETY: A spans span(n, n, lda) elements (contract); it is only read
    // (LAPACK allows it to be destroyed, we leave it intact).
    let a = unsafe { slice(a as *const T, span(n, n, lda)) };
    let av = mat_ref(a, n, n, lda);
    let av = if lower { av } else { av.transpose() };
    let res = no_unwind(Err(n as c_int + 1), || sym_evd(av, wantz));
    let (vals, vecs) = match res {
        Ok(r) => r,
        Err(i) => {
            // SAFETY: as above.
            unsafe { set_info(info, i) };
            return;
        }
    };
    let (lo, hi) = if alleig {
        (0, n)
    } else if indeig {
        (idx.0 as usize - 1, idx.1 as usize)
    } else {
        let lo = vals.iter().position(|&x| x > bounds.0).unwrap_or(n);
        let hi = vals
            .iter()
            .rposition(|&x| x <= bounds.1)
            .map_or(0, |i| i + 1);
        (lo, hi.max(lo))
    };
    let cnt = hi - lo;
    // SAFETY: m is non-null (checked).
    unsafe { *m = cnt as c_int };
    // SAFETY: W holds n >= cnt elements (contract) and aliases nothing else.
    let wv = unsafe { slice_mut(w, cnt) };
    wv.copy_from_slice(&vals[lo..hi]);
    if let Some(u) = vecs {
        // SAFETY: Z has ldz >= n rows and at least max(1, M) columns, ISUPPZ
        // at least 2 * max(1, M) elements (contract).
        let (zs, sup) = unsafe { (slice_mut(z, span(n, cnt, ldz)), slice_mut(isuppz, 2 * cnt)) };
        for (c, j) in (lo..hi).enumerate() {
            let col = &mut zs[c * ldz..c * ldz + n];
            for (i, zi) in col.iter_mut().enumerate() {
                *zi = u[(i, j)];
            }
            let first = col.iter().position(|&x| x != T::ZERO).unwrap_or(0);
            let last = col.iter().rposition(|&x| x != T::ZERO).unwrap_or(0);
            sup[2 * c] = first as c_int + 1;
            sup[2 * c + 1] = last as c_int + 1;
        }
    }
}

/// Eigenvalues (ascending) and optionally eigenvectors of the symmetric
/// matrix whose lower triangle is `a`.
#[allow(clippy::type_complexity)]
fn sym_evd<T: Real>(a: MatRef<'_, T>, wantz: bool) -> Result<(Vec<T>, Option<Mat<T>>), c_int> {
    use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
    let n = a.nrows();
    // faer may not terminate sensibly on non-finite input; LAPACK returns
    // garbage there. Report it as a failure to converge.
    for j in 0..n {
        for i in j..n {
            if !a[(i, j)].ffinite() {
                return Err(1);
            }
        }
    }
    let par = Par::Seq;
    let cv = if wantz {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let mut s = Diag::<T>::zeros(n);
    let mut u = if wantz {
        Some(Mat::<T>::zeros(n, n))
    } else {
        None
    };
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<T>(
        n,
        cv,
        par,
        Default::default(),
    ));
    self_adjoint_evd(
        a,
        s.as_mut(),
        u.as_mut().map(|u| u.as_mut()),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|_| 1)?;
    let vals: Vec<T> = (0..n).map(|i| s.column_vector()[i]).collect();
    Ok((vals, u))
}

export! {
    /// Selected eigenvalues and, optionally, eigenvectors of a real
    /// symmetric matrix (LAPACK `?SYEVR`).
    ///
    /// All `JOBZ` (`'N'`, `'V'`), `RANGE` (`'A'`, `'V'`, `'I'`) and `UPLO`
    /// options are supported. Eigenvalues are returned in ascending order in
    /// `W(1:M)`, eigenvectors in the first `M` columns of `Z`, and `ISUPPZ`
    /// holds each eigenvector's first and last nonzero row. `ABSTOL` is
    /// ignored (faer always computes to full accuracy), `A` is left intact,
    /// and `Z` is not touched when `JOBZ = 'N'`. The workspace is allocated
    /// internally; `LWORK >= max(1, 26N)` and `LIWORK >= max(1, 10N)` are
    /// still checked as in LAPACK (`INFO = -18` / `-20`), and a query
    /// (`LWORK = -1` or `LIWORK = -1`) returns those sizes. A non-finite
    /// entry in the referenced triangle gives `INFO = 1`.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments; output arrays must not alias
    /// each other or `A`. Arrays may be null only when empty; `WORK` and
    /// `IWORK` always need one element.
    ssyevr_, dsyevr_ => syevr(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut R,
        lda: *const c_int,
        vl: *const R,
        vu: *const R,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const R,
        m: *mut c_int,
        w: *mut R,
        z: *mut R,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut R,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
}

// ---------------------------------------------------------------------------
// ?potrf / ?potrs
// ---------------------------------------------------------------------------

/// Generic `?potrf`.
///
/// # Safety
/// As for the exported `?potrf_`.
unsafe fn potrf<T: Real>(
    uplo: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (ul, n, lda) = unsafe { (rd_char(uplo), rd_int(n), rd_int(lda)) };
    let e = if !matches!(ul, b'U' | b'L') {
        -1
    } else if n < 0 {
        -2
    } else if !ptr_ok(a, span(n as usize, n as usize, lda.max(0) as usize)) {
        -3
    } else if lda < max1(n) {
        -4
    } else {
        0
    };
    // SAFETY: info is null or valid for writes (contract).
    unsafe { set_info(info, e) };
    if e != 0 || n == 0 {
        return;
    }
    let (n, lda) = (n as usize, lda as usize);
    // SAFETY: A spans span(n, n, lda) elements (contract).
    let a = unsafe { slice_mut(a, span(n, n, lda)) };
    let r = no_unwind(n as c_int + 1, || chol(ul == b'U', n, a, lda));
    // SAFETY: as above.
    unsafe { set_info(info, r) };
}

/// Cholesky factorization of the `upper`/lower triangle, in place; only that
/// triangle is read or written. Returns LAPACK's `INFO`.
fn chol<T: Real>(upper: bool, n: usize, a: &mut [T], lda: usize) -> c_int {
    if n <= SMALL_CHOL {
        return chol_small(upper, n, a, lda);
    }
    use faer::linalg::cholesky::llt::factor::{
        LltError, cholesky_in_place, cholesky_in_place_scratch,
    };
    // faer writes scratch into the strict upper triangle of its input, which
    // LAPACK leaves untouched (and callers rely on that): factor a copy of
    // the triangle (as a lower one) and write back only the triangle.
    let mut l = Mat::<T>::zeros(n, n);
    for j in 0..n {
        for i in j..n {
            l[(i, j)] = if upper {
                a[j + i * lda]
            } else {
                a[i + j * lda]
            };
        }
    }
    let par = Par::Seq;
    let mut mem = MemBuffer::new(cholesky_in_place_scratch::<T>(n, par, Default::default()));
    let r = cholesky_in_place(
        l.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    );
    match r {
        Ok(_) => {
            for j in 0..n {
                for i in j..n {
                    if upper {
                        a[j + i * lda] = l[(i, j)];
                    } else {
                        a[i + j * lda] = l[(i, j)];
                    }
                }
            }
            0
        }
        // A is left unchanged on failure.
        Err(LltError::NonPositivePivot { index }) => index as c_int + 1,
    }
}

/// Unblocked Cholesky (LAPACK `?POTF2` semantics, including the partially
/// factored matrix and the index of the failing minor).
fn chol_small<T: Real>(upper: bool, n: usize, a: &mut [T], lda: usize) -> c_int {
    if upper {
        // A = U' U, column j of U computed from columns 0..j.
        for j in 0..n {
            let (left, right) = a.split_at_mut(j * lda);
            let colj = &mut right[..n];
            for i in 0..j {
                // U(i, j) = (A(i, j) - U(0..i, i)' U(0..i, j)) / U(i, i)
                let ui = &left[i * lda..i * lda + i];
                let s = colj[i] - dot(ui, &colj[..i]);
                colj[i] = s / left[i + i * lda];
            }
            let ajj = colj[j] - dot(&colj[..j], &colj[..j]);
            if ajj <= T::ZERO || ajj.fnan() {
                colj[j] = ajj;
                return j as c_int + 1;
            }
            colj[j] = ajj.fsqrt();
        }
    } else {
        // A = L L', right-looking by columns.
        for j in 0..n {
            let (left, right) = a.split_at_mut(j * lda);
            let colj = &mut right[..n];
            // colj(j..n) -= L(j..n, 0..j) * L(j, 0..j)'
            for l in 0..j {
                let t = left[j + l * lda];
                axpy(-t, &left[l * lda + j..l * lda + n], &mut colj[j..n]);
            }
            let ajj = colj[j];
            if ajj <= T::ZERO || ajj.fnan() {
                return j as c_int + 1;
            }
            let d = ajj.fsqrt();
            colj[j] = d;
            colj[j + 1..n].iter_mut().for_each(|v| *v /= d);
        }
    }
    0
}

export! {
    /// Cholesky factorization `A = U' U` (`UPLO = 'U'`) or `A = L L'`
    /// (`'L'`) of a symmetric positive definite matrix (LAPACK `?POTRF`).
    ///
    /// Only the `UPLO` triangle is read or written: the other strict
    /// triangle is left untouched, as in LAPACK. `INFO = k > 0` if the
    /// leading minor of order `k` is not positive definite (then the
    /// triangle holds a partial factorization for `N <= 32`, and is left
    /// unchanged for larger `N`).
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments. `A` may be null only if `N = 0`.
    spotrf_, dpotrf_ => potrf(
        uplo: *const c_char,
        n: *const c_int,
        a: *mut R,
        lda: *const c_int,
        info: *mut c_int,
    );
}

/// Generic `?potrs`.
///
/// # Safety
/// As for the exported `?potrs_`.
#[allow(clippy::too_many_arguments)]
unsafe fn potrs<T: Real>(
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const T,
    lda: *const c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (ul, n, nrhs, lda, ldb) = unsafe {
        (
            rd_char(uplo),
            rd_int(n),
            rd_int(nrhs),
            rd_int(lda),
            rd_int(ldb),
        )
    };
    let nn = n.max(0) as usize;
    let nr = nrhs.max(0) as usize;
    let e = if !matches!(ul, b'U' | b'L') {
        -1
    } else if n < 0 {
        -2
    } else if nrhs < 0 {
        -3
    } else if nr > 0 && !ptr_ok(a, span(nn, nn, lda.max(0) as usize)) {
        -4
    } else if lda < max1(n) {
        -5
    } else if !ptr_ok(b, span(nn, nr, ldb.max(0) as usize)) {
        -6
    } else if ldb < max1(n) {
        -7
    } else {
        0
    };
    // SAFETY: info is null or valid for writes (contract).
    unsafe { set_info(info, e) };
    if e != 0 || n == 0 || nrhs == 0 {
        return;
    }
    let (lda, ldb) = (lda as usize, ldb as usize);
    // SAFETY: A and B span the given sizes (contract) and do not alias.
    let (a, b) = unsafe { (slice(a, span(nn, nn, lda)), slice_mut(b, span(nn, nr, ldb))) };
    let upper = ul == b'U';
    // `?POTRS` has no positive INFO; an internal panic is reported as N + 1.
    let r = no_unwind(n + 1, || {
        chol_solve(upper, nn, nr, a, lda, b, ldb);
        0
    });
    // SAFETY: as above.
    unsafe { set_info(info, r) };
}

/// Solves `A X = B` given the Cholesky factor in the `upper`/lower triangle.
fn chol_solve<T: Real>(
    upper: bool,
    n: usize,
    nrhs: usize,
    a: &[T],
    lda: usize,
    b: &mut [T],
    ldb: usize,
) {
    if n * n * nrhs > SMALL_SOLVE {
        use faer::linalg::triangular_solve::{
            solve_lower_triangular_in_place, solve_upper_triangular_in_place,
        };
        let f = mat_ref(a, n, n, lda);
        let mut bv = mat_mut(b, n, nrhs, ldb);
        let l = if upper { f.transpose() } else { f };
        // A = L L': solve L Y = B, then L' X = Y.
        solve_lower_triangular_in_place(l, bv.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(l.transpose(), bv, Par::Seq);
        return;
    }
    for r in 0..nrhs {
        let x = &mut b[r * ldb..r * ldb + n];
        if upper {
            // U' y = b (U' lower, columns of U are rows of U')
            for j in 0..n {
                let col = &a[j * lda..j * lda + j];
                x[j] = (x[j] - dot(col, &x[..j])) / a[j + j * lda];
            }
            // U x = y
            for j in (0..n).rev() {
                x[j] /= a[j + j * lda];
                let t = x[j];
                axpy(-t, &a[j * lda..j * lda + j], &mut x[..j]);
            }
        } else {
            // L y = b
            for j in 0..n {
                x[j] /= a[j + j * lda];
                let t = x[j];
                axpy(-t, &a[j * lda + j + 1..j * lda + n], &mut x[j + 1..n]);
            }
            // L' x = y
            for j in (0..n).rev() {
                let col = &a[j * lda + j + 1..j * lda + n];
                x[j] = (x[j] - dot(col, &x[j + 1..n])) / a[j + j * lda];
            }
        }
    }
}

export! {
    /// Solves `A X = B` with the Cholesky factorization computed by
    /// `?POTRF` (LAPACK `?POTRS`); only the `UPLO` triangle of `A` is read.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments; `B` must not alias `A`. Arrays
    /// may be null only when empty.
    spotrs_, dpotrs_ => potrs(
        uplo: *const c_char,
        n: *const c_int,
        nrhs: *const c_int,
        a: *const R,
        lda: *const c_int,
        b: *mut R,
        ldb: *const c_int,
        info: *mut c_int,
    );
}

// ---------------------------------------------------------------------------
// ?gesv
// ---------------------------------------------------------------------------

/// Generic `?gesv`.
///
/// # Safety
/// As for the exported `?gesv_`.
#[allow(clippy::too_many_arguments)]
unsafe fn gesv<T: Real>(
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut T,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (n, nrhs, lda, ldb) = unsafe { (rd_int(n), rd_int(nrhs), rd_int(lda), rd_int(ldb)) };
    let nn = n.max(0) as usize;
    let nr = nrhs.max(0) as usize;
    let e = if n < 0 {
        -1
    } else if nrhs < 0 {
        -2
    } else if !ptr_ok(a, span(nn, nn, lda.max(0) as usize)) {
        -3
    } else if lda < max1(n) {
        -4
    } else if !ptr_ok(ipiv, nn) {
        -5
    } else if !ptr_ok(b, span(nn, nr, ldb.max(0) as usize)) {
        -6
    } else if ldb < max1(n) {
        -7
    } else {
        0
    };
    // SAFETY: info is null or valid for writes (contract).
    unsafe { set_info(info, e) };
    if e != 0 || n == 0 {
        return;
    }
    let (lda, ldb) = (lda as usize, ldb as usize);
    // SAFETY: A, IPIV and B span the given sizes (contract) and are
    // pairwise distinct.
    let (a, ipiv, b) = unsafe {
        (
            slice_mut(a, span(nn, nn, lda)),
            slice_mut(ipiv, nn),
            slice_mut(b, span(nn, nr, ldb)),
        )
    };
    let r = no_unwind(n + 1, || {
        let r = lu(nn, a, lda, ipiv);
        if r == 0 {
            lu_solve(nn, nr, a, lda, ipiv, b, ldb);
        }
        r
    });
    // SAFETY: as above.
    unsafe { set_info(info, r) };
}

/// LU factorization with partial pivoting in place (LAPACK `?GETRF`
/// semantics: `ipiv` 1-based row interchanges, `INFO = i` for the first
/// exactly zero `U(i, i)`, factorization completed anyway).
fn lu<T: Real>(n: usize, a: &mut [T], lda: usize, ipiv: &mut [c_int]) -> c_int {
    if n > SMALL_LU {
        use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
        let mut f = mat_ref(a, n, n, lda).to_owned();
        let mut perm = vec![0usize; n];
        let mut perm_inv = vec![0usize; n];
        let par = Par::Seq;
        let mut mem = MemBuffer::new(lu_in_place_scratch::<usize, T>(
            n,
            n,
            par,
            Default::default(),
        ));
        let _ = lu_in_place(
            f.as_mut(),
            &mut perm,
            &mut perm_inv,
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        // faer divides by zero pivots, LAPACK skips them: for an exactly
        // singular matrix redo it LAPACK's way (A is still intact).
        if (0..n).all(|i| f[(i, i)] != T::ZERO) {
            mat_mut(a, n, n, lda).copy_from(&f);
            perm_to_ipiv(&perm, ipiv);
            return 0;
        }
    }
    lu_small(n, a, lda, ipiv)
}

/// Converts faer's row permutation (`P A` row `i` = `A` row `perm[i]`) into
/// LAPACK's sequence of interchanges.
fn perm_to_ipiv(perm: &[usize], ipiv: &mut [c_int]) {
    let n = perm.len();
    let mut cur: Vec<usize> = (0..n).collect(); // original row at position i
    let mut pos: Vec<usize> = (0..n).collect(); // position of original row r
    for k in 0..n {
        let p = pos[perm[k]];
        ipiv[k] = p as c_int + 1;
        cur.swap(k, p);
        pos[cur[k]] = k;
        pos[cur[p]] = p;
    }
}

/// Unblocked right-looking LU (LAPACK `?GETF2`).
fn lu_small<T: Real>(n: usize, a: &mut [T], lda: usize, ipiv: &mut [c_int]) -> c_int {
    let mut info = 0;
    for j in 0..n {
        // first index of the largest |a(i, j)|, i >= j (IDAMAX)
        let col = &a[j * lda + j..j * lda + n];
        let mut p = 0;
        let mut best = col[0].fabs();
        for (i, v) in col.iter().enumerate().skip(1) {
            if v.fabs() > best {
                best = v.fabs();
                p = i;
            }
        }
        let p = p + j;
        ipiv[j] = p as c_int + 1;
        if a[p + j * lda] != T::ZERO {
            if p != j {
                for c in 0..n {
                    a.swap(j + c * lda, p + c * lda);
                }
            }
            let d = a[j + j * lda];
            a[j * lda + j + 1..j * lda + n]
                .iter_mut()
                .for_each(|v| *v /= d);
        } else if info == 0 {
            info = j as c_int + 1;
        }
        if j + 1 == n {
            break;
        }
        // trailing update A(j+1.., j+1..) -= L(j+1.., j) U(j, j+1..)
        let (left, right) = a.split_at_mut((j + 1) * lda);
        let lcol = &left[j * lda + j + 1..j * lda + n];
        for c in 0..n - j - 1 {
            let colc = &mut right[c * lda..c * lda + n];
            let t = colc[j];
            axpy(-t, lcol, &mut colc[j + 1..n]);
        }
    }
    info
}

/// Solves `A X = B` given the factorization from [`lu`] (`?GETRS`, `'N'`).
fn lu_solve<T: Real>(
    n: usize,
    nrhs: usize,
    a: &[T],
    lda: usize,
    ipiv: &[c_int],
    b: &mut [T],
    ldb: usize,
) {
    for r in 0..nrhs {
        let x = &mut b[r * ldb..r * ldb + n];
        for (k, &p) in ipiv.iter().enumerate() {
            x.swap(k, p as usize - 1);
        }
    }
    if n * n * nrhs > SMALL_SOLVE {
        use faer::linalg::triangular_solve::{
            solve_unit_lower_triangular_in_place, solve_upper_triangular_in_place,
        };
        let f = mat_ref(a, n, n, lda);
        let mut bv = mat_mut(b, n, nrhs, ldb);
        solve_unit_lower_triangular_in_place(f, bv.as_mut(), Par::Seq);
        solve_upper_triangular_in_place(f, bv, Par::Seq);
        return;
    }
    for r in 0..nrhs {
        let x = &mut b[r * ldb..r * ldb + n];
        for j in 0..n {
            let t = x[j];
            axpy(-t, &a[j * lda + j + 1..j * lda + n], &mut x[j + 1..n]);
        }
        for j in (0..n).rev() {
            x[j] /= a[j + j * lda];
            let t = x[j];
            axpy(-t, &a[j * lda..j * lda + j], &mut x[..j]);
        }
    }
}

export! {
    /// Solves `A X = B` by LU factorization with partial pivoting (LAPACK
    /// `?GESV`). On exit `A` holds `L` and `U`, `IPIV` the 1-based row
    /// interchanges, `B` the solution; `INFO = i > 0` if `U(i, i)` is
    /// exactly zero (then `B` is not overwritten).
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments; `A`, `IPIV` and `B` must not
    /// alias. Arrays may be null only when empty.
    sgesv_, dgesv_ => gesv(
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut R,
        lda: *const c_int,
        ipiv: *mut c_int,
        b: *mut R,
        ldb: *const c_int,
        info: *mut c_int,
    );
}

// ---------------------------------------------------------------------------
// ?gesdd / ?gesvd
// ---------------------------------------------------------------------------

/// What to compute of one factor of the SVD and where to put it.
#[derive(Copy, Clone, PartialEq, Eq, Debug)]
enum Job {
    /// all columns of U (rows of V') into U (VT)
    All,
    /// the first min(m, n) into U (VT)
    Some,
    /// the first min(m, n) into A
    Over,
    /// nothing
    None,
}

impl Job {
    fn parse(c: u8) -> Option<Job> {
        match c {
            b'A' => Some(Job::All),
            b'S' => Some(Job::Some),
            b'O' => Some(Job::Over),
            b'N' => Some(Job::None),
            _ => None,
        }
    }
    fn compute(self) -> ComputeSvdVectors {
        match self {
            Job::All => ComputeSvdVectors::Full,
            Job::Some | Job::Over => ComputeSvdVectors::Thin,
            Job::None => ComputeSvdVectors::No,
        }
    }
}

/// Computes the SVD and stores it LAPACK style. `a` is `m x n` (ld `lda`);
/// `ju`/`jv` say where U and V' go. Returns `INFO` (0 or 1 for no
/// convergence).
#[allow(clippy::too_many_arguments)]
fn svd_store<T: Real>(
    m: usize,
    n: usize,
    a: &mut [T],
    lda: usize,
    s: &mut [T],
    ju: Job,
    u: &mut [T],
    ldu: usize,
    jv: Job,
    vt: &mut [T],
    ldvt: usize,
) -> c_int {
    use faer::linalg::svd::{svd, svd_scratch};
    let mn = m.min(n);
    let (cu, cv) = (ju.compute(), jv.compute());
    let ucols = if ju == Job::All { m } else { mn };
    let vcols = if jv == Job::All { n } else { mn };
    let mut sd = Diag::<T>::zeros(mn);
    let mut um = if ju == Job::None {
        None
    } else {
        Some(Mat::<T>::zeros(m, ucols))
    };
    let mut vm = if jv == Job::None {
        None
    } else {
        Some(Mat::<T>::zeros(n, vcols))
    };
    let par = Par::Seq;
    {
        let av = mat_ref(a, m, n, lda);
        let mut mem = MemBuffer::new(svd_scratch::<T>(m, n, cu, cv, par, Default::default()));
        let r = svd(
            av,
            sd.as_mut(),
            um.as_mut().map(|x| x.as_mut()),
            vm.as_mut().map(|x| x.as_mut()),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if r.is_err() {
            return 1;
        }
    }
    for (i, si) in s.iter_mut().enumerate().take(mn) {
        *si = sd.column_vector()[i];
    }
    if let Some(um) = um {
        let (dst, ld) = if ju == Job::Over {
            (&mut *a, lda)
        } else {
            (&mut *u, ldu)
        };
        mat_mut(dst, m, ucols, ld).copy_from(&um);
    }
    if let Some(vm) = vm {
        let (dst, ld) = if jv == Job::Over {
            (&mut *a, lda)
        } else {
            (&mut *vt, ldvt)
        };
        mat_mut(dst, vcols, n, ld).copy_from(vm.transpose());
    }
    0
}

/// `true` if the `m x n` matrix has a NaN.
fn has_nan<T: Real>(a: &[T], m: usize, n: usize, lda: usize) -> bool {
    (0..n).any(|j| a[j * lda..j * lda + m].iter().any(|v| v.fnan()))
}

/// `true` if the `m x n` matrix has a NaN or infinity.
fn has_nonfinite<T: Real>(a: &[T], m: usize, n: usize, lda: usize) -> bool {
    (0..n).any(|j| a[j * lda..j * lda + m].iter().any(|v| !v.ffinite()))
}

/// Generic `?gesdd`.
///
/// # Safety
/// As for the exported `?gesdd_`.
#[allow(clippy::too_many_arguments)]
unsafe fn gesdd<T: Real>(
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    s: *mut T,
    u: *mut T,
    ldu: *const c_int,
    vt: *mut T,
    ldvt: *const c_int,
    work: *mut T,
    lwork: *const c_int,
    iwork: *mut c_int,
    info: *mut c_int,
) {
    let _ = iwork; // workspace is allocated internally
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (jz, m, n, lda, ldu, ldvt, lwork) = unsafe {
        (
            rd_char(jobz),
            rd_int(m),
            rd_int(n),
            rd_int(lda),
            rd_int(ldu),
            rd_int(ldvt),
            rd_int(lwork),
        )
    };
    let job = Job::parse(jz);
    let (mu, nu) = (m.max(0) as usize, n.max(0) as usize);
    let (mn, mx) = (mu.min(nu), mu.max(nu));
    let lquery = lwork == -1;
    // Where U and V' go for each JOBZ.
    let (ju, jv) = match job {
        Some(Job::All) => (Job::All, Job::All),
        Some(Job::Some) => (Job::Some, Job::Some),
        Some(Job::Over) if mu >= nu => (Job::Over, Job::All),
        Some(Job::Over) => (Job::All, Job::Over),
        _ => (Job::None, Job::None),
    };
    let urows_cols = match ju {
        Job::All => (mu, mu),
        Job::Some => (mu, mn),
        _ => (0, 0),
    };
    let vt_rows_cols = match jv {
        Job::All => (nu, nu),
        Job::Some => (mn, nu),
        _ => (0, 0),
    };
    let (mn64, mx64) = (mn as i64, mx as i64);
    let (minwrk, optwrk) = if mn == 0 {
        (1, 1)
    } else {
        match job {
            Some(Job::None) => (8 * mn64, 3 * mn64 + mx64.max(7 * mn64)),
            Some(Job::Over) => (
                4 * mn64 * mn64 + 7 * mn64,
                3 * mn64 + mx64.max(5 * mn64 * mn64 + 4 * mn64),
            ),
            Some(Job::Some) => (3 * mn64 * mn64 + 7 * mn64, 4 * mn64 * mn64 + 7 * mn64),
            _ => (
                3 * mn64 * mn64 + 7 * mn64,
                4 * mn64 * mn64 + 6 * mn64 + mx64,
            ),
        }
    };
    let e = if job.is_none() {
        -1
    } else if m < 0 {
        -2
    } else if n < 0 {
        -3
    } else if !ptr_ok(a, span(mu, nu, lda.max(0) as usize)) {
        -4
    } else if lda < max1(m) {
        -5
    } else if !ptr_ok(s, mn) {
        -6
    } else if !ptr_ok(u, urows_cols.0 * urows_cols.1) {
        -7
    } else if ldu < 1 || (matches!(ju, Job::All | Job::Some) && ldu < m) {
        -8
    } else if !ptr_ok(vt, vt_rows_cols.0 * vt_rows_cols.1) {
        -9
    } else if ldvt < 1
        || (matches!(jv, Job::All | Job::Some) && (ldvt as i64) < vt_rows_cols.0 as i64)
    {
        -10
    } else if work.is_null() {
        -11
    } else if (lwork as i64) < minwrk && !lquery {
        -12
    } else {
        0
    };
    // SAFETY: info is null or valid for writes (contract).
    unsafe { set_info(info, e) };
    if e != 0 {
        return;
    }
    // SAFETY: work holds at least one element.
    unsafe { *work = T::work_size(optwrk as usize) };
    if lquery || mn == 0 {
        return;
    }
    let (lda, ldu, ldvt) = (lda as usize, ldu as usize, ldvt as usize);
    // SAFETY: the arrays span these sizes (contract) and do not alias.
    let (a, s, u, vt) = unsafe {
        (
            slice_mut(a, span(mu, nu, lda)),
            slice_mut(s, mn),
            slice_mut(u, span(urows_cols.0, urows_cols.1, ldu)),
            slice_mut(vt, span(vt_rows_cols.0, vt_rows_cols.1, ldvt)),
        )
    };
    // LAPACK >= 3.7 rejects NaN input with INFO = -4.
    if has_nan(a, mu, nu, lda) {
        // SAFETY: as above.
        unsafe { set_info(info, -4) };
        return;
    }
    if has_nonfinite(a, mu, nu, lda) {
        // SAFETY: as above.
        unsafe { set_info(info, 1) };
        return;
    }
    let r = no_unwind(1, || svd_store(mu, nu, a, lda, s, ju, u, ldu, jv, vt, ldvt));
    // SAFETY: as above.
    unsafe { set_info(info, r) };
}

export! {
    /// Singular value decomposition `A = U S V'` (LAPACK `?GESDD`).
    ///
    /// All `JOBZ` options (`'A'`, `'S'`, `'O'`, `'N'`) are supported;
    /// singular values are returned in descending order. `A` is left intact
    /// except for `JOBZ = 'O'` (where it receives U or V' as in LAPACK).
    /// The workspace is allocated internally: a query (`LWORK = -1`) returns
    /// the size LAPACK documents, and `LWORK` is rejected (`INFO = -12`)
    /// only below the smallest minimum of any LAPACK code path. `IWORK` is
    /// not used. `INFO = -4` for NaN input (as LAPACK 3.7+), `1` for
    /// infinite input or no convergence.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments; arrays must not alias. Arrays
    /// may be null only when empty or not referenced for this `JOBZ`;
    /// `WORK` always needs one element.
    sgesdd_, dgesdd_ => gesdd(
        jobz: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut R,
        lda: *const c_int,
        s: *mut R,
        u: *mut R,
        ldu: *const c_int,
        vt: *mut R,
        ldvt: *const c_int,
        work: *mut R,
        lwork: *const c_int,
        iwork: *mut c_int,
        info: *mut c_int,
    );
}

/// Generic `?gesvd`.
///
/// # Safety
/// As for the exported `?gesvd_`.
#[allow(clippy::too_many_arguments)]
unsafe fn gesvd<T: Real>(
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    s: *mut T,
    u: *mut T,
    ldu: *const c_int,
    vt: *mut T,
    ldvt: *const c_int,
    work: *mut T,
    lwork: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (cu, cv, m, n, lda, ldu, ldvt, lwork) = unsafe {
        (
            rd_char(jobu),
            rd_char(jobvt),
            rd_int(m),
            rd_int(n),
            rd_int(lda),
            rd_int(ldu),
            rd_int(ldvt),
            rd_int(lwork),
        )
    };
    let (ju, jv) = (Job::parse(cu), Job::parse(cv));
    let (mu, nu) = (m.max(0) as usize, n.max(0) as usize);
    let (mn, mx) = (mu.min(nu), mu.max(nu));
    let lquery = lwork == -1;
    let ushape = match ju {
        Some(Job::All) => (mu, mu),
        Some(Job::Some) => (mu, mn),
        _ => (0, 0),
    };
    let vshape = match jv {
        Some(Job::All) => (nu, nu),
        Some(Job::Some) => (mn, nu),
        _ => (0, 0),
    };
    let (minwrk, optwrk) = if mn == 0 {
        (1, 1)
    } else {
        (
            5 * mn as i64,
            (3 * mn as i64 + mx as i64).max(5 * mn as i64),
        )
    };
    let e = if ju.is_none() {
        -1
    } else if jv.is_none() || (ju == Some(Job::Over) && jv == Some(Job::Over)) {
        -2
    } else if m < 0 {
        -3
    } else if n < 0 {
        -4
    } else if !ptr_ok(a, span(mu, nu, lda.max(0) as usize)) {
        -5
    } else if lda < max1(m) {
        -6
    } else if !ptr_ok(s, mn) {
        -7
    } else if !ptr_ok(u, ushape.0 * ushape.1) {
        -8
    } else if ldu < 1 || (matches!(ju, Some(Job::All | Job::Some)) && ldu < m) {
        -9
    } else if !ptr_ok(vt, vshape.0 * vshape.1) {
        -10
    } else if ldvt < 1 || (matches!(jv, Some(Job::All | Job::Some)) && (ldvt as usize) < vshape.0) {
        -11
    } else if work.is_null() {
        -12
    } else if (lwork as i64) < minwrk && !lquery {
        -13
    } else {
        0
    };
    // SAFETY: info is null or valid for writes (contract).
    unsafe { set_info(info, e) };
    if e != 0 {
        return;
    }
    // SAFETY: work holds at least one element.
    unsafe { *work = T::work_size(optwrk as usize) };
    if lquery || mn == 0 {
        return;
    }
    // unwrap: a None job is INFO = -1 / -2 above, which returned early (e != 0).
    let (ju, jv) = (ju.unwrap(), jv.unwrap());
    let (lda, ldu, ldvt) = (lda as usize, ldu as usize, ldvt as usize);
    // SAFETY: the arrays span these sizes (contract) and do not alias.
    let (a, s, u, vt) = unsafe {
        (
            slice_mut(a, span(mu, nu, lda)),
            slice_mut(s, mn),
            slice_mut(u, span(ushape.0, ushape.1, ldu)),
            slice_mut(vt, span(vshape.0, vshape.1, ldvt)),
        )
    };
    if has_nonfinite(a, mu, nu, lda) {
        // SAFETY: as above.
        unsafe { set_info(info, mn as c_int) };
        return;
    }
    let r = no_unwind(mn as c_int, || {
        svd_store(mu, nu, a, lda, s, ju, u, ldu, jv, vt, ldvt)
    });
    // SAFETY: as above.
    unsafe { set_info(info, if r == 0 { 0 } else { mn as c_int }) };
}

export! {
    /// Singular value decomposition `A = U S V'` (LAPACK `?GESVD`).
    ///
    /// All `JOBU`/`JOBVT` combinations (`'A'`, `'S'`, `'O'`, `'N'`, not both
    /// `'O'`) are supported; singular values are returned in descending
    /// order. `A` is left intact unless one job is `'O'`. The workspace is
    /// allocated internally; `LWORK >= max(1, 5 min(M, N))` is checked
    /// (`INFO = -13`) and a query returns `max(3 min(M,N) + max(M,N),
    /// 5 min(M,N))`. `INFO = min(M, N)` for non-finite input or no
    /// convergence.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the accesses
    /// LAPACK makes with the same arguments; arrays must not alias. Arrays
    /// may be null only when empty or not referenced for these jobs; `WORK`
    /// always needs one element.
    sgesvd_, dgesvd_ => gesvd(
        jobu: *const c_char,
        jobvt: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut R,
        lda: *const c_int,
        s: *mut R,
        u: *mut R,
        ldu: *const c_int,
        vt: *mut R,
        ldvt: *const c_int,
        work: *mut R,
        lwork: *const c_int,
        info: *mut c_int,
    );
}
