//! BLAS routines: `?gemm`, `?gemv`, `?symv`, `?syrk`, `?syr2k`.
//!
//! Argument checking follows the reference BLAS: an invalid argument (the
//! reference implementation would call `XERBLA` and stop) makes the routine
//! return without touching any array. Quick returns, the `ALPHA = 0` and
//! `BETA = 0` shortcuts (`BETA = 0` means the output is *not read*, so NaNs
//! in it do not propagate) and the negative-increment convention are those
//! of the reference BLAS.

use crate::export::export;
use crate::util::{
    Real, mat_mut, mat_ref, max1, rd_char, rd_int, rd_val, slice, slice_mut, span, voff, vspan,
};
use core::ffi::{c_char, c_int};
use faer::linalg::matmul::triangular::{self as tri, BlockStructure};
use faer::{Accum, Par};

#[inline(always)]
fn is_trans(t: u8) -> bool {
    matches!(t, b'N' | b'T' | b'C')
}

#[inline(always)]
fn is_uplo(u: u8) -> bool {
    matches!(u, b'U' | b'L')
}

/// `true` if a pointer is usable for an array spanning `len` elements: null
/// is accepted only for empty arrays.
#[inline(always)]
pub(crate) fn ptr_ok<T>(p: *const T, len: usize) -> bool {
    len == 0 || !p.is_null()
}

/// Dot product with four accumulators (lets the compiler vectorize).
#[inline]
pub(crate) fn dot<T: Real>(x: &[T], y: &[T]) -> T {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [T::ZERO; 4];
    let xc = x.chunks_exact(4);
    let yc = y.chunks_exact(4);
    let (xr, yr) = (xc.remainder(), yc.remainder());
    for (a, b) in xc.zip(yc) {
        acc[0] += a[0] * b[0];
        acc[1] += a[1] * b[1];
        acc[2] += a[2] * b[2];
        acc[3] += a[3] * b[3];
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (a, b) in xr.iter().zip(yr) {
        s += *a * *b;
    }
    s
}

/// `y += t * x`.
#[inline]
pub(crate) fn axpy<T: Real>(t: T, x: &[T], y: &mut [T]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += t * *xi;
    }
}

/// `C := beta * C` on a column-major `m x n` block, without reading `C`
/// when `beta == 0`.
pub(crate) fn scale_mat<T: Real>(c: &mut [T], m: usize, n: usize, ldc: usize, beta: T) {
    if beta == T::ONE {
        return;
    }
    for j in 0..n {
        let col = &mut c[j * ldc..j * ldc + m];
        if beta == T::ZERO {
            col.fill(T::ZERO);
        } else {
            col.iter_mut().for_each(|v| *v *= beta);
        }
    }
}

/// Rows of column `j` in the `upper`/lower triangle of an `n x n` matrix.
#[inline(always)]
fn tri_rows(upper: bool, j: usize, n: usize) -> core::ops::Range<usize> {
    if upper { 0..j + 1 } else { j..n }
}

/// `C := beta * C` on the `upper`/lower triangle of an `n x n` matrix.
fn scale_tri<T: Real>(c: &mut [T], n: usize, ldc: usize, upper: bool, beta: T) {
    if beta == T::ONE {
        return;
    }
    for j in 0..n {
        let r = tri_rows(upper, j, n);
        let col = &mut c[j * ldc + r.start..j * ldc + r.end];
        if beta == T::ZERO {
            col.fill(T::ZERO);
        } else {
            col.iter_mut().for_each(|v| *v *= beta);
        }
    }
}

/// Copies a strided vector into a contiguous one.
fn gather<T: Real>(x: &[T], n: usize, inc: isize) -> Vec<T> {
    (0..n).map(|i| x[voff(i, n, inc)]).collect()
}

// ---------------------------------------------------------------------------
// ?gemm
// ---------------------------------------------------------------------------

/// Generic `?gemm`.
///
/// # Safety
/// Every pointer is valid for the accesses the reference BLAS `?GEMM` makes
/// with these arguments (arrays may be null only if empty).
#[allow(clippy::too_many_arguments)]
unsafe fn gemm<T: Real>(
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    b: *const T,
    ldb: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (ta, tb, m, n, k, lda, ldb, ldc, alpha, beta) = unsafe {
        (
            rd_char(transa),
            rd_char(transb),
            rd_int(m),
            rd_int(n),
            rd_int(k),
            rd_int(lda),
            rd_int(ldb),
            rd_int(ldc),
            rd_val(alpha),
            rd_val(beta),
        )
    };
    let nota = ta == b'N';
    let notb = tb == b'N';
    let nrowa = if nota { m } else { k };
    let nrowb = if notb { k } else { n };
    let bad = !is_trans(ta)
        || !is_trans(tb)
        || m < 0
        || n < 0
        || k < 0
        || alpha.is_none()
        || lda < max1(nrowa)
        || ldb < max1(nrowb)
        || beta.is_none()
        || ldc < max1(m);
    if bad {
        return;
    }
    // unwrap: `bad` above returned early when alpha or beta is None (a null pointer).
    let (alpha, beta) = (alpha.unwrap(), beta.unwrap());
    let (m, n, k) = (m as usize, n as usize, k as usize);
    let (lda, ldb, ldc) = (lda as usize, ldb as usize, ldc as usize);
    if m == 0 || n == 0 || ((alpha == T::ZERO || k == 0) && beta == T::ONE) {
        return;
    }
    let (ar, ac) = if nota { (m, k) } else { (k, m) };
    let (br, bc) = if notb { (k, n) } else { (n, k) };
    let (la, lb, lc) = (span(ar, ac, lda), span(br, bc, ldb), span(m, n, ldc));
    let uses_ab = alpha != T::ZERO && k != 0;
    if !ptr_ok(c, lc) || (uses_ab && (!ptr_ok(a, la) || !ptr_ok(b, lb))) {
        return;
    }
    // SAFETY: C spans `lc` elements (contract) and does not alias A or B.
    let c = unsafe { slice_mut(c, lc) };
    scale_mat(c, m, n, ldc, beta);
    if !uses_ab {
        return;
    }
    // SAFETY: A and B span `la` / `lb` elements and are only read.
    let (a, b) = unsafe { (slice(a, la), slice(b, lb)) };
    gemm_acc(nota, notb, m, n, k, alpha, a, lda, b, ldb, c, ldc);
}

/// `C += alpha * op(A) * op(B)` on slices.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm_acc<T: Real>(
    nota: bool,
    notb: bool,
    m: usize,
    n: usize,
    k: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    b: &[T],
    ldb: usize,
    c: &mut [T],
    ldc: usize,
) {
    let av = if nota {
        mat_ref(a, m, k, lda)
    } else {
        mat_ref(a, k, m, lda).transpose()
    };
    let bv = if notb {
        mat_ref(b, k, n, ldb)
    } else {
        mat_ref(b, n, k, ldb).transpose()
    };
    let cv = mat_mut(c, m, n, ldc);
    faer::linalg::matmul::matmul(cv, Accum::Add, av, bv, alpha, Par::Seq);
}

export! {
    /// `C := alpha * op(A) * op(B) + beta * C` (BLAS `?GEMM`).
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the reads and
    /// writes the reference BLAS makes with the same arguments; `C` must not
    /// alias `A` or `B`. Arrays may be null only when empty. Invalid
    /// arguments make the routine return without touching memory.
    sgemm_, dgemm_ => gemm(
        transa: *const c_char,
        transb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const R,
        a: *const R,
        lda: *const c_int,
        b: *const R,
        ldb: *const c_int,
        beta: *const R,
        c: *mut R,
        ldc: *const c_int,
    );
}

// ---------------------------------------------------------------------------
// ?gemv
// ---------------------------------------------------------------------------

/// Generic `?gemv`.
///
/// # Safety
/// As for the exported `?gemv_`.
#[allow(clippy::too_many_arguments)]
unsafe fn gemv<T: Real>(
    trans: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    x: *const T,
    incx: *const c_int,
    beta: *const T,
    y: *mut T,
    incy: *const c_int,
) {
    let (incx_p_null, incy_p_null) = (incx.is_null(), incy.is_null());
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (t, m, n, lda, incx, incy, alpha, beta) = unsafe {
        (
            rd_char(trans),
            rd_int(m),
            rd_int(n),
            rd_int(lda),
            rd_int(incx),
            rd_int(incy),
            rd_val(alpha),
            rd_val(beta),
        )
    };
    let bad = !is_trans(t)
        || m < 0
        || n < 0
        || alpha.is_none()
        || lda < max1(m)
        || incx == 0
        || incx_p_null
        || beta.is_none()
        || incy == 0
        || incy_p_null;
    if bad {
        return;
    }
    // unwrap: `bad` above returned early when alpha or beta is None (a null pointer).
    let (alpha, beta) = (alpha.unwrap(), beta.unwrap());
    let (m, n, lda) = (m as usize, n as usize, lda as usize);
    let (incx, incy) = (incx as isize, incy as isize);
    if m == 0 || n == 0 || (alpha == T::ZERO && beta == T::ONE) {
        return;
    }
    let notrans = t == b'N';
    let (lenx, leny) = if notrans { (n, m) } else { (m, n) };
    let (la, lx, ly) = (span(m, n, lda), vspan(lenx, incx), vspan(leny, incy));
    let uses_ax = alpha != T::ZERO;
    if !ptr_ok(y, ly) || (uses_ax && (!ptr_ok(a, la) || !ptr_ok(x, lx))) {
        return;
    }
    // SAFETY: y spans `ly` elements (contract) and does not alias A or x.
    let y = unsafe { slice_mut(y, ly) };
    // y := beta * y (not read if beta == 0)
    if beta != T::ONE {
        for i in 0..leny {
            let yi = &mut y[voff(i, leny, incy)];
            *yi = if beta == T::ZERO { T::ZERO } else { beta * *yi };
        }
    }
    if !uses_ax {
        return;
    }
    // SAFETY: A and x span `la` / `lx` elements and are only read.
    let (a, x) = unsafe { (slice(a, la), slice(x, lx)) };
    let xc;
    let x = if incx == 1 {
        x
    } else {
        xc = gather(x, lenx, incx);
        &xc[..]
    };
    if incy == 1 {
        gemv_acc(notrans, m, n, alpha, a, lda, x, y);
    } else {
        let mut yc = gather(y, leny, incy);
        gemv_acc(notrans, m, n, alpha, a, lda, x, &mut yc);
        for (i, v) in yc.into_iter().enumerate() {
            y[voff(i, leny, incy)] = v;
        }
    }
}

/// `y += alpha * op(A) * x` with contiguous `x`, `y`.
#[allow(clippy::too_many_arguments)]
fn gemv_acc<T: Real>(
    notrans: bool,
    m: usize,
    n: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    x: &[T],
    y: &mut [T],
) {
    let av = if notrans {
        mat_ref(a, m, n, lda)
    } else {
        mat_ref(a, m, n, lda).transpose()
    };
    let xv = mat_ref(x, x.len(), 1, x.len().max(1));
    let yl = y.len();
    let yv = mat_mut(y, yl, 1, yl.max(1));
    faer::linalg::matmul::matmul(yv, Accum::Add, av, xv, alpha, Par::Seq);
}

export! {
    /// `y := alpha * op(A) * x + beta * y` (BLAS `?GEMV`), increments of
    /// either sign.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the reads and
    /// writes the reference BLAS makes with the same arguments; `y` must not
    /// alias `A` or `x`. Arrays may be null only when empty. Invalid
    /// arguments make the routine return without touching memory.
    sgemv_, dgemv_ => gemv(
        trans: *const c_char,
        m: *const c_int,
        n: *const c_int,
        alpha: *const R,
        a: *const R,
        lda: *const c_int,
        x: *const R,
        incx: *const c_int,
        beta: *const R,
        y: *mut R,
        incy: *const c_int,
    );
}

// ---------------------------------------------------------------------------
// ?symv
// ---------------------------------------------------------------------------

/// Generic `?symv`.
///
/// # Safety
/// As for the exported `?symv_`.
#[allow(clippy::too_many_arguments)]
unsafe fn symv<T: Real>(
    uplo: *const c_char,
    n: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    x: *const T,
    incx: *const c_int,
    beta: *const T,
    y: *mut T,
    incy: *const c_int,
) {
    let (incx_p_null, incy_p_null) = (incx.is_null(), incy.is_null());
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (u, n, lda, incx, incy, alpha, beta) = unsafe {
        (
            rd_char(uplo),
            rd_int(n),
            rd_int(lda),
            rd_int(incx),
            rd_int(incy),
            rd_val(alpha),
            rd_val(beta),
        )
    };
    let bad = !is_uplo(u)
        || n < 0
        || alpha.is_none()
        || lda < max1(n)
        || incx == 0
        || incx_p_null
        || beta.is_none()
        || incy == 0
        || incy_p_null;
    if bad {
        return;
    }
    // unwrap: `bad` above returned early when alpha or beta is None (a null pointer).
    let (alpha, beta) = (alpha.unwrap(), beta.unwrap());
    let (n, lda) = (n as usize, lda as usize);
    let (incx, incy) = (incx as isize, incy as isize);
    if n == 0 || (alpha == T::ZERO && beta == T::ONE) {
        return;
    }
    let (la, lx, ly) = (span(n, n, lda), vspan(n, incx), vspan(n, incy));
    let uses_ax = alpha != T::ZERO;
    if !ptr_ok(y, ly) || (uses_ax && (!ptr_ok(a, la) || !ptr_ok(x, lx))) {
        return;
    }
    // SAFETY: y spans `ly` elements (contract) and does not alias A or x.
    let y = unsafe { slice_mut(y, ly) };
    if beta != T::ONE {
        for i in 0..n {
            let yi = &mut y[voff(i, n, incy)];
            *yi = if beta == T::ZERO { T::ZERO } else { beta * *yi };
        }
    }
    if !uses_ax {
        return;
    }
    // SAFETY: A and x span `la` / `lx` elements and are only read.
    let (a, x) = unsafe { (slice(a, la), slice(x, lx)) };
    let xc;
    let x = if incx == 1 {
        x
    } else {
        xc = gather(x, n, incx);
        &xc[..]
    };
    let upper = u == b'U';
    if incy == 1 {
        symv_acc(upper, n, alpha, a, lda, x, y);
    } else {
        let mut yc = gather(y, n, incy);
        symv_acc(upper, n, alpha, a, lda, x, &mut yc);
        for (i, v) in yc.into_iter().enumerate() {
            y[voff(i, n, incy)] = v;
        }
    }
}

/// `y += alpha * A * x`, `A` symmetric given by one triangle, contiguous
/// vectors. Blocked: diagonal blocks with a fused loop, the off-diagonal
/// panels (each used twice, as `A_IJ` and `A_IJ'`) with faer's matvec.
fn symv_acc<T: Real>(upper: bool, n: usize, alpha: T, a: &[T], lda: usize, x: &[T], y: &mut [T]) {
    const NB: usize = 64;
    let mut js = 0;
    while js < n {
        let je = (js + NB).min(n);
        let w = je - js;
        for j in js..je {
            let t1 = alpha * x[j];
            let rows = if upper { js..j } else { j + 1..je };
            let col = &a[j * lda + rows.start..j * lda + rows.end];
            let t2 = axpy_dot(t1, col, &x[rows.clone()], &mut y[rows]);
            y[j] += t1 * a[j + j * lda] + alpha * t2;
        }
        // off-diagonal panel P (rows `pr` of columns js..je):
        // y[pr] += alpha P x[js..je], y[js..je] += alpha P' x[pr]
        let pr = if upper { 0..js } else { je..n };
        if !pr.is_empty() {
            let p = mat_ref(&a[js * lda + pr.start..], pr.len(), w, lda);
            let (xs, xp) = (&x[js..je], &x[pr.clone()]);
            let (yp, yd) = if upper {
                let (y1, y2) = y.split_at_mut(js); // y[..js] | y[js..]
                (y1, &mut y2[..w])
            } else {
                let (y1, y2) = y.split_at_mut(je); // y[..je] | y[je..]
                (y2, &mut y1[js..])
            };
            matvec(yp, alpha, p, xs);
            matvec(yd, alpha, p.transpose(), xp);
        }
        js = je;
    }
}

/// `y += alpha * A x` with faer.
fn matvec<T: Real>(y: &mut [T], alpha: T, a: faer::MatRef<'_, T>, x: &[T]) {
    let (m, k) = (y.len(), x.len());
    let yv = mat_mut(y, m, 1, m.max(1));
    let xv = mat_ref(x, k, 1, k.max(1));
    faer::linalg::matmul::matmul(yv, Accum::Add, a, xv, alpha, Par::Seq);
}

/// `y += t * col` and returns `col . x` in one pass.
#[inline]
fn axpy_dot<T: Real>(t: T, col: &[T], x: &[T], y: &mut [T]) -> T {
    let n = col.len();
    let (col, x, y) = (&col[..n], &x[..n], &mut y[..n]);
    let mut acc = [T::ZERO; 4];
    let split = n - n % 4;
    let (c4, cr) = col.split_at(split);
    let (x4, xr) = x.split_at(split);
    let (y4, yr) = y.split_at_mut(split);
    for ((c, xx), yy) in c4
        .chunks_exact(4)
        .zip(x4.chunks_exact(4))
        .zip(y4.chunks_exact_mut(4))
    {
        for l in 0..4 {
            yy[l] += t * c[l];
            acc[l] += c[l] * xx[l];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for ((c, xx), yy) in cr.iter().zip(xr).zip(yr.iter_mut()) {
        *yy += t * *c;
        s += *c * *xx;
    }
    s
}

export! {
    /// `y := alpha * A * x + beta * y`, `A` symmetric, only the `UPLO`
    /// triangle referenced (BLAS `?SYMV`), increments of either sign.
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the reads and
    /// writes the reference BLAS makes with the same arguments; `y` must not
    /// alias `A` or `x`. Arrays may be null only when empty. Invalid
    /// arguments make the routine return without touching memory.
    ssymv_, dsymv_ => symv(
        uplo: *const c_char,
        n: *const c_int,
        alpha: *const R,
        a: *const R,
        lda: *const c_int,
        x: *const R,
        incx: *const c_int,
        beta: *const R,
        y: *mut R,
        incy: *const c_int,
    );
}

// ---------------------------------------------------------------------------
// ?syrk / ?syr2k
// ---------------------------------------------------------------------------

/// Generic `?syrk`.
///
/// # Safety
/// As for the exported `?syrk_`.
#[allow(clippy::too_many_arguments)]
unsafe fn syrk<T: Real>(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (u, t, n, k, lda, ldc, alpha, beta) = unsafe {
        (
            rd_char(uplo),
            rd_char(trans),
            rd_int(n),
            rd_int(k),
            rd_int(lda),
            rd_int(ldc),
            rd_val(alpha),
            rd_val(beta),
        )
    };
    let notrans = t == b'N';
    let nrowa = if notrans { n } else { k };
    let bad = !is_uplo(u)
        || !is_trans(t)
        || n < 0
        || k < 0
        || alpha.is_none()
        || lda < max1(nrowa)
        || beta.is_none()
        || ldc < max1(n);
    if bad {
        return;
    }
    // unwrap: `bad` above returned early when alpha or beta is None (a null pointer).
    let (alpha, beta) = (alpha.unwrap(), beta.unwrap());
    let (n, k, lda, ldc) = (n as usize, k as usize, lda as usize, ldc as usize);
    if n == 0 || ((alpha == T::ZERO || k == 0) && beta == T::ONE) {
        return;
    }
    let (ar, ac) = if notrans { (n, k) } else { (k, n) };
    let (la, lc) = (span(ar, ac, lda), span(n, n, ldc));
    let uses_a = alpha != T::ZERO && k != 0;
    if !ptr_ok(c, lc) || (uses_a && !ptr_ok(a, la)) {
        return;
    }
    let upper = u == b'U';
    // SAFETY: C spans `lc` elements (contract) and does not alias A.
    let c = unsafe { slice_mut(c, lc) };
    scale_tri(c, n, ldc, upper, beta);
    if !uses_a {
        return;
    }
    // SAFETY: A spans `la` elements and is only read.
    let a = unsafe { slice(a, la) };
    let av = if notrans {
        mat_ref(a, n, k, lda)
    } else {
        mat_ref(a, k, n, lda).transpose()
    };
    let st = if upper {
        BlockStructure::TriangularUpper
    } else {
        BlockStructure::TriangularLower
    };
    let rect = BlockStructure::Rectangular;
    let cv = mat_mut(c, n, n, ldc);
    tri::matmul(
        cv,
        st,
        Accum::Add,
        av,
        rect,
        av.transpose(),
        rect,
        alpha,
        Par::Seq,
    );
}

export! {
    /// `C := alpha * A * A' + beta * C` (`TRANS = 'N'`) or
    /// `C := alpha * A' * A + beta * C` (`'T'`/`'C'`), only the `UPLO`
    /// triangle of `C` referenced (BLAS `?SYRK`).
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the reads and
    /// writes the reference BLAS makes with the same arguments; `C` must not
    /// alias `A`. Arrays may be null only when empty. Invalid arguments make
    /// the routine return without touching memory.
    ssyrk_, dsyrk_ => syrk(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const R,
        a: *const R,
        lda: *const c_int,
        beta: *const R,
        c: *mut R,
        ldc: *const c_int,
    );
}

/// Generic `?syr2k`.
///
/// # Safety
/// As for the exported `?syr2k_`.
#[allow(clippy::too_many_arguments)]
unsafe fn syr2k<T: Real>(
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    b: *const T,
    ldb: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: scalar arguments are null or valid for reads (contract).
    let (u, t, n, k, lda, ldb, ldc, alpha, beta) = unsafe {
        (
            rd_char(uplo),
            rd_char(trans),
            rd_int(n),
            rd_int(k),
            rd_int(lda),
            rd_int(ldb),
            rd_int(ldc),
            rd_val(alpha),
            rd_val(beta),
        )
    };
    let notrans = t == b'N';
    let nrowa = if notrans { n } else { k };
    let bad = !is_uplo(u)
        || !is_trans(t)
        || n < 0
        || k < 0
        || alpha.is_none()
        || lda < max1(nrowa)
        || ldb < max1(nrowa)
        || beta.is_none()
        || ldc < max1(n);
    if bad {
        return;
    }
    // unwrap: `bad` above returned early when alpha or beta is None (a null pointer).
    let (alpha, beta) = (alpha.unwrap(), beta.unwrap());
    let (n, k) = (n as usize, k as usize);
    let (lda, ldb, ldc) = (lda as usize, ldb as usize, ldc as usize);
    if n == 0 || ((alpha == T::ZERO || k == 0) && beta == T::ONE) {
        return;
    }
    let (ar, ac) = if notrans { (n, k) } else { (k, n) };
    let (la, lb, lc) = (span(ar, ac, lda), span(ar, ac, ldb), span(n, n, ldc));
    let uses_ab = alpha != T::ZERO && k != 0;
    if !ptr_ok(c, lc) || (uses_ab && (!ptr_ok(a, la) || !ptr_ok(b, lb))) {
        return;
    }
    let upper = u == b'U';
    // SAFETY: C spans `lc` elements (contract) and does not alias A or B.
    let c = unsafe { slice_mut(c, lc) };
    scale_tri(c, n, ldc, upper, beta);
    if !uses_ab {
        return;
    }
    // SAFETY: A and B span `la` / `lb` elements and are only read.
    let (a, b) = unsafe { (slice(a, la), slice(b, lb)) };
    let (av, bv) = if notrans {
        (mat_ref(a, n, k, lda), mat_ref(b, n, k, ldb))
    } else {
        (
            mat_ref(a, k, n, lda).transpose(),
            mat_ref(b, k, n, ldb).transpose(),
        )
    };
    let st = if upper {
        BlockStructure::TriangularUpper
    } else {
        BlockStructure::TriangularLower
    };
    let rect = BlockStructure::Rectangular;
    let mut cv = mat_mut(c, n, n, ldc);
    tri::matmul(
        cv.as_mut(),
        st,
        Accum::Add,
        av,
        rect,
        bv.transpose(),
        rect,
        alpha,
        Par::Seq,
    );
    tri::matmul(
        cv,
        st,
        Accum::Add,
        bv,
        rect,
        av.transpose(),
        rect,
        alpha,
        Par::Seq,
    );
}

export! {
    /// `C := alpha * (A * B' + B * A') + beta * C` (`TRANS = 'N'`) or
    /// `C := alpha * (A' * B + B' * A) + beta * C` (`'T'`/`'C'`), only the
    /// `UPLO` triangle of `C` referenced (BLAS `?SYR2K`).
    ///
    /// # Safety
    /// Fortran calling convention without hidden string lengths: every
    /// argument is passed by pointer and must be valid for the reads and
    /// writes the reference BLAS makes with the same arguments; `C` must not
    /// alias `A` or `B`. Arrays may be null only when empty. Invalid
    /// arguments make the routine return without touching memory.
    ssyr2k_, dsyr2k_ => syr2k(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const R,
        a: *const R,
        lda: *const c_int,
        b: *const R,
        ldb: *const c_int,
        beta: *const R,
        c: *mut R,
        ldc: *const c_int,
    );
}
