//! Rough timing of the exported routines against direct faer calls around
//! the small-size thresholds (used to choose them):
//! `cargo run --release -p advobs-lapack --example crossover`.

use advobs_lapack::*;
use core::ffi::c_char;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Accum, Mat, Par};
use std::time::Instant;

fn time(mut f: impl FnMut()) -> f64 {
    // warm up, then repeat until ~20 ms
    f();
    let mut reps = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        let el = t.elapsed().as_secs_f64();
        if el > 0.02 {
            return el / reps as f64 * 1e9;
        }
        reps *= 2;
    }
}

fn main() {
    let nn = b'N' as c_char;
    let tt = b'T' as c_char;
    let lo = b'L' as c_char;
    println!("gemm NN / TN (ns): n, exported NN, faer NN, exported TN, faer TN");
    for n in [4usize, 8, 12, 16, 20, 24, 28, 32, 48, 64] {
        let a: Vec<f64> = (0..n * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let b = a.clone();
        let mut c = vec![0.0; n * n];
        let ni = n as i32;
        let (al, be) = (1.0f64, 1.0f64);
        let t1 = time(|| unsafe {
            dgemm_(
                &nn,
                &nn,
                &ni,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                b.as_ptr(),
                &ni,
                &be,
                c.as_mut_ptr(),
                &ni,
            )
        });
        let am = Mat::<f64>::from_fn(n, n, |i, j| a[i + j * n]);
        let mut cm = Mat::<f64>::zeros(n, n);
        let t2 = time(|| {
            faer::linalg::matmul::matmul(
                cm.as_mut(),
                Accum::Add,
                am.as_ref(),
                am.as_ref(),
                1.0,
                Par::Seq,
            )
        });
        let t3 = time(|| unsafe {
            dgemm_(
                &tt,
                &nn,
                &ni,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                b.as_ptr(),
                &ni,
                &be,
                c.as_mut_ptr(),
                &ni,
            )
        });
        let t4 = time(|| {
            faer::linalg::matmul::matmul(
                cm.as_mut(),
                Accum::Add,
                am.transpose(),
                am.as_ref(),
                1.0,
                Par::Seq,
            )
        });
        println!("{n:4} {t1:10.0} {t2:10.0} {t3:10.0} {t4:10.0}");
    }
    println!("gemv N / T (ns): n, exported N, faer N, exported T, faer T");
    for n in [16usize, 32, 48, 64, 96, 128] {
        let a: Vec<f64> = (0..n * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let x = vec![1.0f64; n];
        let mut y = vec![0.0f64; n];
        let ni = n as i32;
        let one = 1i32;
        let (al, be) = (1.0f64, 1.0f64);
        let t1 = time(|| unsafe {
            dgemv_(
                &nn,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                x.as_ptr(),
                &one,
                &be,
                y.as_mut_ptr(),
                &one,
            )
        });
        let am = Mat::<f64>::from_fn(n, n, |i, j| a[i + j * n]);
        let xm = Mat::<f64>::from_fn(n, 1, |i, _| x[i]);
        let mut ym = Mat::<f64>::zeros(n, 1);
        let t2 = time(|| {
            faer::linalg::matmul::matmul(
                ym.as_mut(),
                Accum::Add,
                am.as_ref(),
                xm.as_ref(),
                1.0,
                Par::Seq,
            )
        });
        let t3 = time(|| unsafe {
            dgemv_(
                &tt,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                x.as_ptr(),
                &one,
                &be,
                y.as_mut_ptr(),
                &one,
            )
        });
        let t4 = time(|| {
            faer::linalg::matmul::matmul(
                ym.as_mut(),
                Accum::Add,
                am.transpose(),
                xm.as_ref(),
                1.0,
                Par::Seq,
            )
        });
        let t5 = time(|| unsafe {
            dsymv_(
                &lo,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                x.as_ptr(),
                &one,
                &be,
                y.as_mut_ptr(),
                &one,
            )
        });
        println!("{n:4} {t1:10.0} {t2:10.0} {t3:10.0} {t4:10.0}   symv {t5:10.0}");
    }
    println!("syrk NT-lower (ns): n=k, exported");
    for n in [8usize, 16, 24, 32, 48, 64] {
        let a: Vec<f64> = (0..n * n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut c = vec![0.0; n * n];
        let ni = n as i32;
        let (al, be) = (1.0f64, 1.0f64);
        let t1 = time(|| unsafe {
            dsyrk_(
                &lo,
                &nn,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                &be,
                c.as_mut_ptr(),
                &ni,
            )
        });
        let t2 = time(|| unsafe {
            dsyr2k_(
                &lo,
                &nn,
                &ni,
                &ni,
                &al,
                a.as_ptr(),
                &ni,
                a.as_ptr(),
                &ni,
                &be,
                c.as_mut_ptr(),
                &ni,
            )
        });
        println!("{n:4} syrk {t1:10.0} syr2k {t2:10.0}");
    }
    println!(
        "potrf L / getrf (ns): n, exported potrf, faer llt (+copy), exported gesv(nrhs=1), faer lu (+copy)"
    );
    for n in [8usize, 16, 24, 32, 48, 64, 96] {
        let spd = Mat::<f64>::from_fn(n, n, |i, j| {
            if i == j {
                n as f64 + 1.0
            } else {
                1.0 / (1.0 + (i + j) as f64)
            }
        });
        let a0: Vec<f64> = (0..n * n).map(|k| spd[(k % n, k / n)]).collect();
        let mut a = a0.clone();
        let ni = n as i32;
        let mut info = 0;
        let t1 = time(|| {
            a.copy_from_slice(&a0);
            unsafe { dpotrf_(&lo, &ni, a.as_mut_ptr(), &ni, &mut info) };
        });
        let t2 = time(|| {
            let mut l = spd.clone();
            let mut mem = MemBuffer::new(
                faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
                    n,
                    Par::Seq,
                    Default::default(),
                ),
            );
            let _ = faer::linalg::cholesky::llt::factor::cholesky_in_place(
                l.as_mut(),
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            );
        });
        let mut ipiv = vec![0i32; n];
        let mut b = vec![1.0f64; n];
        let one = 1i32;
        let t3 = time(|| {
            a.copy_from_slice(&a0);
            unsafe {
                dgesv_(
                    &ni,
                    &one,
                    a.as_mut_ptr(),
                    &ni,
                    ipiv.as_mut_ptr(),
                    b.as_mut_ptr(),
                    &ni,
                    &mut info,
                )
            };
        });
        let t4 = time(|| {
            let mut l = spd.clone();
            let mut p = vec![0usize; n];
            let mut pi = vec![0usize; n];
            let mut mem = MemBuffer::new(
                faer::linalg::lu::partial_pivoting::factor::lu_in_place_scratch::<usize, f64>(
                    n,
                    n,
                    Par::Seq,
                    Default::default(),
                ),
            );
            let _ = faer::linalg::lu::partial_pivoting::factor::lu_in_place(
                l.as_mut(),
                &mut p,
                &mut pi,
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            );
        });
        println!("{n:4} {t1:10.0} {t2:10.0} {t3:10.0} {t4:10.0}");
    }
    println!("syevr N / V (ns): n, exported N, exported V");
    for n in [3usize, 6, 10, 20, 50, 100] {
        let sym = Mat::<f64>::from_fn(n, n, |i, j| {
            1.0 / (1.0 + i as f64 + j as f64) + if i == j { 1.0 } else { 0.0 }
        });
        let a0: Vec<f64> = (0..n * n).map(|k| sym[(k % n, k / n)]).collect();
        let mut a = a0.clone();
        let ni = n as i32;
        let (mut w, mut z) = (vec![0.0; n], vec![0.0; n * n]);
        let mut isuppz = vec![0i32; 2 * n];
        let mut work = vec![0.0; 26 * n];
        let mut iwork = vec![0i32; 10 * n];
        let (lw, liw) = (26 * ni, 10 * ni);
        let (mut m, mut info) = (0, 0);
        let (va, u) = (b'A' as c_char, b'U' as c_char);
        let (zero, izero, abstol) = (0.0f64, 0i32, -1.0f64);
        let mut run = |jobz: u8| {
            let jz = jobz as c_char;
            time(|| unsafe {
                dsyevr_(
                    &jz,
                    &va,
                    &u,
                    &ni,
                    a.as_mut_ptr(),
                    &ni,
                    &zero,
                    &zero,
                    &izero,
                    &izero,
                    &abstol,
                    &mut m,
                    w.as_mut_ptr(),
                    z.as_mut_ptr(),
                    &ni,
                    isuppz.as_mut_ptr(),
                    work.as_mut_ptr(),
                    &lw,
                    iwork.as_mut_ptr(),
                    &liw,
                    &mut info,
                )
            })
        };
        let t1 = run(b'N');
        let t2 = run(b'V');
        println!("{n:4} {t1:10.0} {t2:10.0}");
    }
}
