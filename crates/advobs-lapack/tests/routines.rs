//! Every exported routine against naive references on seeded random
//! inputs, called through the `blas` / `lapack` wrapper crates (whose
//! `blas-sys` / `lapack-sys` extern declarations resolve to this crate's
//! symbols), in both precisions. The shared body is `common/body.rs`,
//! included once per precision with the element type `F` and the wrapper
//! functions aliased to precision-free names.
#![allow(
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    clippy::unnecessary_cast, // casts are needed for the f32 instantiation
    clippy::type_complexity
)]

use advobs_lapack as _;

mod double {
    type F = f64;
    const EPS: f64 = f64::EPSILON;
    use blas::{dgemm as gemm, dgemv as gemv, dsymv as symv, dsyr2k as syr2k, dsyrk as syrk};
    use lapack::{
        dgesdd as gesdd, dgesv as gesv, dgesvd as gesvd, dpotrf as potrf, dpotrs as potrs,
        dsyevr as syevr,
    };
    include!("common/body.rs");
}

mod single {
    type F = f32;
    const EPS: f64 = f32::EPSILON as f64;
    use blas::{sgemm as gemm, sgemv as gemv, ssymv as symv, ssyr2k as syr2k, ssyrk as syrk};
    use lapack::{
        sgesdd as gesdd, sgesv as gesv, sgesvd as gesvd, spotrf as potrf, spotrs as potrs,
        ssyevr as syevr,
    };
    include!("common/body.rs");
}
