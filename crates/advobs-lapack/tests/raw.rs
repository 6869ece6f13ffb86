//! Calls the exported symbols directly: null pointers for empty arrays and
//! for bad arguments, `INFO` pointer handling, and the `vzeroupper` guard.

use advobs_lapack::*;
use core::ptr::{null, null_mut};

#[test]
fn null_arrays_allowed_when_empty() {
    let (z, one) = (0i32, 1i32);
    let (alpha, beta) = (1.0f64, 0.0f64);
    let n = b'N' as core::ffi::c_char;
    let u = b'U' as core::ffi::c_char;
    let mut info = 7;
    unsafe {
        dgemm_(
            &n,
            &n,
            &z,
            &z,
            &z,
            &alpha,
            null(),
            &one,
            null(),
            &one,
            &beta,
            null_mut(),
            &one,
        );
        dgemv_(
            &n,
            &z,
            &z,
            &alpha,
            null(),
            &one,
            null(),
            &one,
            &beta,
            null_mut(),
            &one,
        );
        dsymv_(
            &u,
            &z,
            &alpha,
            null(),
            &one,
            null(),
            &one,
            &beta,
            null_mut(),
            &one,
        );
        dsyrk_(
            &u,
            &n,
            &z,
            &z,
            &alpha,
            null(),
            &one,
            &beta,
            null_mut(),
            &one,
        );
        dsyr2k_(
            &u,
            &n,
            &z,
            &z,
            &alpha,
            null(),
            &one,
            null(),
            &one,
            &beta,
            null_mut(),
            &one,
        );
        dpotrf_(&u, &z, null_mut(), &one, &mut info);
        assert_eq!(info, 0);
        info = 7;
        dpotrs_(&u, &z, &one, null(), &one, null_mut(), &one, &mut info);
        assert_eq!(info, 0);
        info = 7;
        dgesv_(
            &z,
            &one,
            null_mut(),
            &one,
            null_mut(),
            null_mut(),
            &one,
            &mut info,
        );
        assert_eq!(info, 0);
    }
    // k = 0 with beta = 0: C zeroed, A and B never read (null).
    let (m2, k0) = (2i32, 0i32);
    let mut c = [f64::NAN; 4];
    unsafe {
        dgemm_(
            &n,
            &n,
            &m2,
            &m2,
            &k0,
            &alpha,
            null(),
            &m2,
            null(),
            &one,
            &beta,
            c.as_mut_ptr(),
            &m2,
        )
    };
    assert_eq!(c, [0.0; 4]);
    // alpha = 0: A and x never read.
    let zero = 0.0f64;
    let mut y = [1.0f64, 2.0];
    let half = 0.5f64;
    unsafe {
        dgemv_(
            &n,
            &m2,
            &m2,
            &zero,
            null(),
            &m2,
            null(),
            &one,
            &half,
            y.as_mut_ptr(),
            &one,
        )
    };
    assert_eq!(y, [0.5, 1.0]);
}

#[test]
fn null_required_arrays_are_bad_arguments() {
    let (two, one) = (2i32, 1i32);
    let u = b'L' as core::ffi::c_char;
    let mut info = 0;
    unsafe { dpotrf_(&u, &two, null_mut(), &two, &mut info) };
    assert_eq!(info, -3);
    let mut a = [4.0f64, 1.0, 1.0, 3.0];
    unsafe {
        dpotrs_(
            &u,
            &two,
            &one,
            a.as_ptr(),
            &two,
            null_mut(),
            &two,
            &mut info,
        )
    };
    assert_eq!(info, -6);
    let mut b = [1.0f64, 2.0];
    unsafe {
        dgesv_(
            &two,
            &one,
            a.as_mut_ptr(),
            &two,
            null_mut(),
            b.as_mut_ptr(),
            &two,
            &mut info,
        )
    };
    assert_eq!(info, -5);
    assert_eq!(a, [4.0, 1.0, 1.0, 3.0]);
    assert_eq!(b, [1.0, 2.0]);
    // a null INFO pointer is tolerated (nothing to report into)
    unsafe { dpotrf_(&u, &two, a.as_mut_ptr(), &two, null_mut()) };
    assert!((a[0] - 2.0).abs() < 1e-15);
    // a null dimension reads as invalid
    unsafe { dpotrf_(&u, null(), a.as_mut_ptr(), &two, &mut info) };
    assert_eq!(info, -2);
}

/// After an exported call that ran faer's AVX kernels, the upper halves of
/// the vector registers must be clean (XINUSE bits 2 and 6 clear).
#[cfg(target_arch = "x86_64")]
#[test]
fn vzeroupper_leaves_avx_state_clean() {
    use core::arch::x86_64::{__cpuid, __cpuid_count};
    if !std::is_x86_feature_detected!("avx") || !std::is_x86_feature_detected!("xsave") {
        return;
    }
    // XGETBV with ECX = 1 (XINUSE) is available if CPUID.(0DH, 1):EAX[2].
    let max_leaf = __cpuid(0).eax;
    if max_leaf < 0xD || __cpuid_count(0xD, 1).eax & 4 == 0 {
        return;
    }
    let n = 200i32;
    let a = vec![0.5f64; (n * n) as usize];
    let mut c = vec![0.0f64; (n * n) as usize];
    let t = b'N' as core::ffi::c_char;
    let (alpha, beta) = (1.0f64, 0.0f64);
    let xinuse: u64;
    unsafe {
        dgemm_(
            &t,
            &t,
            &n,
            &n,
            &n,
            &alpha,
            a.as_ptr(),
            &n,
            a.as_ptr(),
            &n,
            &beta,
            c.as_mut_ptr(),
            &n,
        );
        let (lo, hi): (u32, u32);
        core::arch::asm!("xgetbv", in("ecx") 1u32, out("eax") lo, out("edx") hi, options(nomem, nostack));
        xinuse = (hi as u64) << 32 | lo as u64;
    }
    assert_eq!(c[0], 50.0);
    // bit 2: upper halves of ymm0-15; bit 6: upper 256 bits of zmm0-15
    // (the registers legacy SSE code can touch; zmm16-31 cannot be named by
    // SSE instructions and are not cleared by vzeroupper).
    assert_eq!(
        xinuse & (4 | 64),
        0,
        "upper vector state dirty after dgemm_ (XINUSE = {xinuse:#x})"
    );
}

#[test]
fn null_scalar_arguments_are_rejected() {
    let (two, one) = (2i32, 1i32);
    let n = b'N' as core::ffi::c_char;
    let (alpha, beta) = (1.0f64, 0.0f64);
    let a = [1.0f64, 2.0, 3.0, 4.0];
    let x = [1.0f64, 1.0];
    let mut y = [5.0f64, 6.0];
    // null INCX / INCY / ALPHA: nothing happens
    unsafe {
        dgemv_(
            &n,
            &two,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            x.as_ptr(),
            null(),
            &beta,
            y.as_mut_ptr(),
            &one,
        )
    };
    unsafe {
        dgemv_(
            &n,
            &two,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            x.as_ptr(),
            &one,
            &beta,
            y.as_mut_ptr(),
            null(),
        )
    };
    unsafe {
        dgemv_(
            &n,
            &two,
            &two,
            null(),
            a.as_ptr(),
            &two,
            x.as_ptr(),
            &one,
            &beta,
            y.as_mut_ptr(),
            &one,
        )
    };
    let u = b'U' as core::ffi::c_char;
    unsafe {
        dsymv_(
            &u,
            &two,
            &alpha,
            a.as_ptr(),
            &two,
            null(),
            null(),
            &beta,
            y.as_mut_ptr(),
            &one,
        )
    };
    assert_eq!(y, [5.0, 6.0]);
    // a null LWORK is not a workspace query
    let mut a2 = [2.0f64, 1.0, 1.0, 2.0];
    let (mut w, mut z, mut isuppz) = ([0.0f64; 2], [0.0f64; 4], [0i32; 4]);
    let (mut work, mut iwork) = ([-1.0f64; 52], [-1i32; 20]);
    let (mut m, mut info) = (0, 0);
    let (va, vv) = (b'A' as core::ffi::c_char, b'V' as core::ffi::c_char);
    let (zero, izero, liwork) = (0.0f64, 0i32, 20i32);
    unsafe {
        dsyevr_(
            &vv,
            &va,
            &u,
            &two,
            a2.as_mut_ptr(),
            &two,
            &zero,
            &zero,
            &izero,
            &izero,
            &zero,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &two,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            null(),
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        )
    };
    assert_eq!(info, -18);
    assert_eq!(work[0], -1.0);
}
