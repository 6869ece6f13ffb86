//! Pure-Rust BLAS/LAPACK symbols, implemented on [`faer`], for the few
//! routines that [clarabel](https://crates.io/crates/clarabel)'s `sdp`
//! feature (PSD cones) needs.
//!
//! # Why
//!
//! clarabel's `sdp` feature calls Fortran BLAS/LAPACK through the
//! `blas`/`lapack` wrapper crates, and every `blas-src`/`lapack-src` backend
//! on crates.io needs a download, a Fortran compiler or a system library.
//! This project builds with nothing but the Rust toolchain, so this crate
//! defines the symbols itself. Enable clarabel with
//! `features = ["sdp", "blas-src", "lapack-src"]` and *no* backend feature:
//! `blas-src`/`lapack-src` are then empty crates and the linker resolves the
//! Fortran symbols to the ones below.
//!
//! # Symbols
//!
//! Each in an `s` (`f32`) and a `d` (`f64`) version, `extern "C"`,
//! `#[no_mangle]`, LP64 (`INTEGER` = `i32`), every argument by pointer as
//! Fortran passes it, and no hidden string-length arguments (exactly the
//! declarations of the `blas-sys` / `lapack-sys` crates):
//!
//! | BLAS | LAPACK |
//! |------|--------|
//! | [`sgemm_`]/[`dgemm_`], [`sgemv_`]/[`dgemv_`], [`ssymv_`]/[`dsymv_`] | [`ssyevr_`]/[`dsyevr_`], [`spotrf_`]/[`dpotrf_`], [`spotrs_`]/[`dpotrs_`] |
//! | [`ssyrk_`]/[`dsyrk_`], [`ssyr2k_`]/[`dsyr2k_`] | [`sgesdd_`]/[`dgesdd_`], [`sgesvd_`]/[`dgesvd_`], [`sgesv_`]/[`dgesv_`] |
//!
//! The routines implement the general reference contract (transposes,
//! triangles, leading dimensions larger than the row count, increments of
//! either sign, `BETA = 0` meaning the output is not read, workspace
//! queries), not only the cases clarabel uses. Arguments are validated
//! before any array is touched: the BLAS routines then simply return (the
//! reference BLAS would call `XERBLA` and stop; we must not abort), the
//! LAPACK routines set `INFO = -i` for the first bad argument `i`. Options
//! that are not implemented are listed in each routine's documentation;
//! currently every option of these routines is implemented (`ABSTOL` of
//! `?SYEVR` is ignored, faer always computes to full accuracy).
//!
//! # Linking: `use advobs_lapack as _;`
//!
//! Nothing in Rust code calls these functions by path, so rustc would not
//! link this crate at all and the link fails with undefined `dgemm_` etc.
//! Every binary, test or example that (transitively) uses clarabel's `sdp`
//! feature must reference the crate, e.g. once in the library root:
//!
//! ```
//! use advobs_lapack as _;
//! ```
//!
//! # Notes
//!
//! * **Untouched triangles.** `?potrf` reads and writes only the `UPLO`
//!   triangle, as LAPACK does. faer's in-place Cholesky uses the strict
//!   upper triangle as scratch, and clarabel relies on LAPACK's behaviour,
//!   so the triangle is factored in a copy and only it is written back.
//!   `?syrk`, `?syr2k`, `?symv`, `?potrs` and `?syevr` likewise never read or
//!   write the other triangle.
//! * **`vzeroupper`.** faer's AVX kernels can return with dirty upper halves
//!   of the vector registers, which made clarabel's own (SSE) code about 2x
//!   slower in a measurement. On x86_64 CPUs with AVX every exported
//!   function therefore executes `vzeroupper` before returning.
//! * **Performance.** The level-3 BLAS and `?gemv` always go to faer's
//!   matmul (its small-matrix kernels beat plain loops already at 4x4);
//!   `?symv` runs fused loops on 64x64 diagonal blocks and faer on the
//!   off-diagonal panels; Cholesky (`N <= 32`), LU (`N <= 24`) and small
//!   triangular solves use plain loops, larger ones faer's Cholesky, LU and
//!   triangular solves; `?syevr`, `?gesdd` and `?gesvd` use faer's
//!   self-adjoint eigendecomposition and SVD. Everything is single threaded
//!   ([`faer::Par::Seq`]). Caller-provided workspace arrays are not used
//!   (faer allocates its own), but their sizes are checked as LAPACK does.
//!   `examples/crossover.rs` times the routines around these thresholds.
//! * **Safety.** This is the only crate of the project allowed to use
//!   `unsafe`: it is confined to reading the pointer arguments, turning them
//!   into bounds-checked slices and faer views, and `vzeroupper`.
#![deny(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]

mod export;
mod util;

pub mod blas;
pub mod lapack;

pub use blas::{dgemm_, dgemv_, dsymv_, dsyr2k_, dsyrk_, sgemm_, sgemv_, ssymv_, ssyr2k_, ssyrk_};
pub use lapack::{
    dgesdd_, dgesv_, dgesvd_, dpotrf_, dpotrs_, dsyevr_, sgesdd_, sgesv_, sgesvd_, spotrf_,
    spotrs_, ssyevr_,
};
