//! Small safe helpers shared by the BLAS and LAPACK front ends: the scalar
//! trait, argument decoding, bounds-checked conversion of slices into faer
//! views, and the `vzeroupper` guard.
//!
//! The only `unsafe` code in this module is in the view constructors, which
//! check that the slice covers every element the view can address before
//! handing the pointer to faer, and in the `vzeroupper` instruction.

use core::ffi::{c_char, c_int};
use faer::{MatMut, MatRef};

/// Real scalar types for which the routines are exported (`f32`, `f64`).
pub trait Real:
    faer::traits::RealField
    + Copy
    + PartialOrd
    + core::ops::Neg<Output = Self>
    + core::fmt::Debug
    + Send
    + Sync
    + 'static
{
    /// `0`
    const ZERO: Self;
    /// `1`
    const ONE: Self;
    /// Absolute value.
    fn fabs(self) -> Self;
    /// Square root.
    fn fsqrt(self) -> Self;
    /// `true` for NaN.
    fn fnan(self) -> bool;
    /// `true` unless NaN or infinite.
    fn ffinite(self) -> bool;
    /// A workspace size as a float, rounded *up* so that converting it back
    /// to an integer never yields less than `n` (LAPACK's `sroundup_lwork`).
    fn work_size(n: usize) -> Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn fabs(self) -> Self {
        self.abs()
    }
    #[inline(always)]
    fn fsqrt(self) -> Self {
        self.sqrt()
    }
    #[inline(always)]
    fn fnan(self) -> bool {
        self.is_nan()
    }
    #[inline(always)]
    fn ffinite(self) -> bool {
        self.is_finite()
    }
    fn work_size(n: usize) -> Self {
        let mut x = n as f64;
        while (x as u128) < n as u128 {
            x = x.next_up();
        }
        x
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    #[inline(always)]
    fn fabs(self) -> Self {
        self.abs()
    }
    #[inline(always)]
    fn fsqrt(self) -> Self {
        self.sqrt()
    }
    #[inline(always)]
    fn fnan(self) -> bool {
        self.is_nan()
    }
    #[inline(always)]
    fn ffinite(self) -> bool {
        self.is_finite()
    }
    fn work_size(n: usize) -> Self {
        let mut x = n as f32;
        while (x as u128) < n as u128 {
            x = x.next_up();
        }
        x
    }
}

/// Reads a Fortran `CHARACTER*1` argument, upper-cased (`LSAME` is case
/// insensitive). A null pointer reads as `0`, which no routine accepts.
///
/// # Safety
/// `p` is null or valid for reading one `c_char`.
#[inline(always)]
pub(crate) unsafe fn rd_char(p: *const c_char) -> u8 {
    if p.is_null() {
        0
    } else {
        // SAFETY: non-null, and valid for reads by the caller's contract.
        (unsafe { *p } as u8).to_ascii_uppercase()
    }
}

/// Reads an `INTEGER` argument. A null pointer reads as `c_int::MIN`, which
/// is rejected wherever a dimension, leading dimension, index or workspace
/// size is expected (and is not the `-1` of a workspace query); increments
/// are checked for null separately.
///
/// # Safety
/// `p` is null or valid for reading one `c_int`.
#[inline(always)]
pub(crate) unsafe fn rd_int(p: *const c_int) -> c_int {
    if p.is_null() {
        c_int::MIN
    } else {
        // SAFETY: non-null, and valid for reads by the caller's contract.
        unsafe { *p }
    }
}

/// Reads a scalar argument (`ALPHA`, `BETA`, `VL`, ...); `None` if null.
///
/// # Safety
/// `p` is null or valid for reading one `T`.
#[inline(always)]
pub(crate) unsafe fn rd_val<T: Copy>(p: *const T) -> Option<T> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-null, and valid for reads by the caller's contract.
        Some(unsafe { *p })
    }
}

/// Number of elements a column-major `rows x cols` array with leading
/// dimension `ld` spans (`0` if it is empty).
#[inline(always)]
pub(crate) fn span(rows: usize, cols: usize, ld: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (cols - 1) * ld + rows
    }
}

/// Number of elements a strided vector of logical length `n` spans.
#[inline(always)]
pub(crate) fn vspan(n: usize, inc: isize) -> usize {
    if n == 0 {
        0
    } else {
        (n - 1) * inc.unsigned_abs() + 1
    }
}

/// Offset of logical element `i` of a strided vector of length `n` (the
/// reference BLAS convention: for a negative increment the vector starts at
/// the *end* of the array).
#[inline(always)]
pub(crate) fn voff(i: usize, n: usize, inc: isize) -> usize {
    if inc > 0 {
        i * inc as usize
    } else {
        (n - 1 - i) * inc.unsigned_abs()
    }
}

/// Builds a slice from a pointer and a length; an empty slice if `len == 0`
/// (the pointer may then be null or dangling).
///
/// # Safety
/// If `len > 0`, `p` must be non-null, aligned and valid for reads of `len`
/// elements for `'a`, and not mutated through other pointers during `'a`.
#[inline(always)]
pub(crate) unsafe fn slice<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 {
        &[]
    } else {
        // SAFETY: forwarded to the caller.
        unsafe { core::slice::from_raw_parts(p, len) }
    }
}

/// Mutable version of [`slice`].
///
/// # Safety
/// If `len > 0`, `p` must be non-null, aligned and valid for reads and
/// writes of `len` elements for `'a`, and not accessed through any other
/// pointer during `'a`.
#[inline(always)]
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 {
        &mut []
    } else {
        // SAFETY: forwarded to the caller.
        unsafe { core::slice::from_raw_parts_mut(p, len) }
    }
}

/// A faer view of a column-major `rows x cols` matrix stored in `s` with
/// leading dimension `ld`.
#[inline]
pub(crate) fn mat_ref<T>(s: &[T], rows: usize, cols: usize, ld: usize) -> MatRef<'_, T> {
    assert!(rows == 0 || cols == 0 || (ld >= rows && s.len() >= span(rows, cols, ld)));
    // SAFETY: every element (i, j), i < rows, j < cols, lies at offset
    // i + j * ld < span(rows, cols, ld) <= s.len(), so the view only
    // addresses elements of `s`, and borrows it for its lifetime. An empty
    // slice's pointer is dangling but non-null, as faer requires.
    unsafe { MatRef::from_raw_parts(s.as_ptr(), rows, cols, 1, ld as isize) }
}

/// Mutable version of [`mat_ref`].
#[inline]
pub(crate) fn mat_mut<T>(s: &mut [T], rows: usize, cols: usize, ld: usize) -> MatMut<'_, T> {
    assert!(rows == 0 || cols == 0 || (ld >= rows && s.len() >= span(rows, cols, ld)));
    // SAFETY: as in `mat_ref`; distinct (i, j) map to distinct offsets
    // because ld >= rows, and the view holds the unique borrow of `s`.
    unsafe { MatMut::from_raw_parts_mut(s.as_mut_ptr(), rows, cols, 1, ld as isize) }
}

/// Issues `vzeroupper` when dropped, on x86_64 CPUs with AVX.
///
/// faer's AVX/AVX-512 kernels may return with dirty upper halves of the
/// vector registers; legacy-SSE code running afterwards (such as clarabel's
/// own loops, compiled for the x86_64 baseline) then pays a state-transition
/// penalty on every SSE instruction, which was measured to make clarabel
/// about 2x slower. Every exported function holds one of these guards.
pub(crate) struct ZeroUpper;

impl Drop for ZeroUpper {
    #[inline(always)]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        {
            // `is_x86_feature_detected!` caches the CPUID result in a static,
            // so this is one relaxed atomic load.
            if std::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU supports AVX, so `vzeroupper` is a valid
                // instruction. It only zeroes bits 128.. of the vector
                // registers; declaring the C ABI's caller-saved registers
                // (which include all xmm/ymm registers on SysV) as clobbered
                // tells the compiler no vector value survives it.
                unsafe {
                    core::arch::asm!(
                        "vzeroupper",
                        clobber_abi("C"),
                        options(nomem, nostack, preserves_flags)
                    );
                }
            }
        }
    }
}

/// Runs `f`, turning a panic (which must not unwind through an
/// `extern "C"` function, where it would abort the process) into `on_panic`.
#[inline]
pub(crate) fn no_unwind<R>(on_panic: R, f: impl FnOnce() -> R) -> R {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or(on_panic)
}

/// `max(1, n)` as used in LAPACK's leading-dimension checks.
#[inline(always)]
pub(crate) fn max1(n: c_int) -> c_int {
    n.max(1)
}
