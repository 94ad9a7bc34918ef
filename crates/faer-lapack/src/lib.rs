//! # faer-lapack
//!
//! A pure-Rust provider of exactly the Fortran BLAS/LAPACK symbols that Clarabel's `sdp`
//! feature calls (through the `blas`/`lapack` → `blas-sys`/`lapack-sys` crates), implemented
//! on [faer](https://docs.rs/faer) 0.21 — the version Clarabel's `faer-sparse` feature
//! already brings in. Linking this crate (`extern crate faer_lapack as _;`) makes a Clarabel
//! SDP build self-contained: no system BLAS, LAPACK or Fortran runtime.
//!
//! ## Exported symbols (both precisions, as Clarabel instantiates `f32` and `f64`)
//!
//! | BLAS                      | LAPACK                                          |
//! |---------------------------|-------------------------------------------------|
//! | `sgemm_`  `dgemm_`        | `ssyevr_` `dsyevr_` (RANGE = A, V, I)           |
//! | `sgemv_`  `dgemv_`        | `spotrf_` `dpotrf_`, `spotrs_` `dpotrs_`        |
//! | `ssymv_`  `dsymv_`        | `sgesdd_` `dgesdd_`, `sgesvd_` `dgesvd_`        |
//! | `ssyrk_`  `dsyrk_`        | `sgesv_`  `dgesv_`                              |
//! | `ssyr2k_` `dsyr2k_`       |                                                 |
//!
//! ## ABI
//!
//! Fortran calling convention as declared by `blas-sys` 0.7 / `lapack-sys` 0.14: every
//! argument by pointer, `INTEGER` = `c_int` (LP64), `CHARACTER*1` = pointer to one byte,
//! column-major arrays. Those declarations pass **no hidden string-length arguments**, and
//! neither do these definitions; a caller that appends them (gfortran-compiled code) is
//! still served correctly, since trailing arguments are ignored under the C ABI.
//!
//! ## Contract
//!
//! Argument checks (order and INFO codes), quick returns, `LWORK = -1` / `LIWORK = -1`
//! workspace queries and minimum workspace sizes follow reference BLAS / LAPACK 3.12.
//! Illegal arguments are reported like XERBLA (message on stderr, `INFO = -i`, return,
//! nothing else written). No panic ever crosses the FFI boundary: arguments are validated
//! first, and a panic that would still happen is caught, reported and turned into
//! `INFO =` [`INTERNAL_ERROR`] (LAPACK routines) or NaN output (BLAS routines).
//! Small problems run sequentially (`Par::Seq`); see [`util::par_for`].
//!
//! ## Features
//!
//! `openblas`: compile the exports out and link the system OpenBLAS instead (the
//! `#[export_name]` attributes disappear, so there is no silent symbol override).
//! The Rust functions below stay callable by path either way, which is how the
//! tests compare this implementation with OpenBLAS in that configuration.

#![allow(clippy::missing_safety_doc)]

pub mod blas;
pub mod lapack;
pub mod small;
pub mod util;

pub use util::{take_last_error, INTERNAL_ERROR};

#[cfg(feature = "openblas")]
extern crate openblas_src as _;

use std::ffi::c_char;
use util::Int;

/// `true` when this build exports the Fortran symbols (feature `openblas` off).
pub const EXPORTS_SYMBOLS: bool = cfg!(not(feature = "openblas"));

macro_rules! export {
    ($( $sym:literal $fname:ident $name:literal $m:ident :: $f:ident [$T:ty] ( $($a:ident : $t:ty),* $(,)? ) )*) => {$(
        #[doc = concat!("Fortran `", $sym, "` (exported under that name unless feature `openblas`).")]
        #[cfg_attr(not(feature = "openblas"), export_name = $sym)]
        #[allow(clippy::too_many_arguments)]
        pub unsafe extern "C" fn $fname($($a: $t),*) {
            unsafe { $m::$f::<$T>($name, $($a),*) }
        }
    )*};
}

export! {
    "dgemm_" dgemm_ "DGEMM" blas::gemm [f64] (transa: *const c_char, transb: *const c_char,
        m: *const Int, n: *const Int, k: *const Int, alpha: *const f64, a: *const f64,
        lda: *const Int, b: *const f64, ldb: *const Int, beta: *const f64, c: *mut f64,
        ldc: *const Int)
    "sgemm_" sgemm_ "SGEMM" blas::gemm [f32] (transa: *const c_char, transb: *const c_char,
        m: *const Int, n: *const Int, k: *const Int, alpha: *const f32, a: *const f32,
        lda: *const Int, b: *const f32, ldb: *const Int, beta: *const f32, c: *mut f32,
        ldc: *const Int)

    "dgemv_" dgemv_ "DGEMV" blas::gemv [f64] (trans: *const c_char, m: *const Int,
        n: *const Int, alpha: *const f64, a: *const f64, lda: *const Int, x: *const f64,
        incx: *const Int, beta: *const f64, y: *mut f64, incy: *const Int)
    "sgemv_" sgemv_ "SGEMV" blas::gemv [f32] (trans: *const c_char, m: *const Int,
        n: *const Int, alpha: *const f32, a: *const f32, lda: *const Int, x: *const f32,
        incx: *const Int, beta: *const f32, y: *mut f32, incy: *const Int)

    "dsymv_" dsymv_ "DSYMV" blas::symv [f64] (uplo: *const c_char, n: *const Int,
        alpha: *const f64, a: *const f64, lda: *const Int, x: *const f64, incx: *const Int,
        beta: *const f64, y: *mut f64, incy: *const Int)
    "ssymv_" ssymv_ "SSYMV" blas::symv [f32] (uplo: *const c_char, n: *const Int,
        alpha: *const f32, a: *const f32, lda: *const Int, x: *const f32, incx: *const Int,
        beta: *const f32, y: *mut f32, incy: *const Int)

    "dsyrk_" dsyrk_ "DSYRK" blas::syrk [f64] (uplo: *const c_char, trans: *const c_char,
        n: *const Int, k: *const Int, alpha: *const f64, a: *const f64, lda: *const Int,
        beta: *const f64, c: *mut f64, ldc: *const Int)
    "ssyrk_" ssyrk_ "SSYRK" blas::syrk [f32] (uplo: *const c_char, trans: *const c_char,
        n: *const Int, k: *const Int, alpha: *const f32, a: *const f32, lda: *const Int,
        beta: *const f32, c: *mut f32, ldc: *const Int)

    "dsyr2k_" dsyr2k_ "DSYR2K" blas::syr2k [f64] (uplo: *const c_char, trans: *const c_char,
        n: *const Int, k: *const Int, alpha: *const f64, a: *const f64, lda: *const Int,
        b: *const f64, ldb: *const Int, beta: *const f64, c: *mut f64, ldc: *const Int)
    "ssyr2k_" ssyr2k_ "SSYR2K" blas::syr2k [f32] (uplo: *const c_char, trans: *const c_char,
        n: *const Int, k: *const Int, alpha: *const f32, a: *const f32, lda: *const Int,
        b: *const f32, ldb: *const Int, beta: *const f32, c: *mut f32, ldc: *const Int)

    "dpotrf_" dpotrf_ "DPOTRF" lapack::potrf [f64] (uplo: *const c_char, n: *const Int,
        a: *mut f64, lda: *const Int, info: *mut Int)
    "spotrf_" spotrf_ "SPOTRF" lapack::potrf [f32] (uplo: *const c_char, n: *const Int,
        a: *mut f32, lda: *const Int, info: *mut Int)

    "dpotrs_" dpotrs_ "DPOTRS" lapack::potrs [f64] (uplo: *const c_char, n: *const Int,
        nrhs: *const Int, a: *const f64, lda: *const Int, b: *mut f64, ldb: *const Int,
        info: *mut Int)
    "spotrs_" spotrs_ "SPOTRS" lapack::potrs [f32] (uplo: *const c_char, n: *const Int,
        nrhs: *const Int, a: *const f32, lda: *const Int, b: *mut f32, ldb: *const Int,
        info: *mut Int)

    "dgesv_" dgesv_ "DGESV" lapack::gesv [f64] (n: *const Int, nrhs: *const Int, a: *mut f64,
        lda: *const Int, ipiv: *mut Int, b: *mut f64, ldb: *const Int, info: *mut Int)
    "sgesv_" sgesv_ "SGESV" lapack::gesv [f32] (n: *const Int, nrhs: *const Int, a: *mut f32,
        lda: *const Int, ipiv: *mut Int, b: *mut f32, ldb: *const Int, info: *mut Int)

    "dsyevr_" dsyevr_ "DSYEVR" lapack::syevr [f64] (jobz: *const c_char, range: *const c_char,
        uplo: *const c_char, n: *const Int, a: *mut f64, lda: *const Int, vl: *const f64,
        vu: *const f64, il: *const Int, iu: *const Int, abstol: *const f64, m: *mut Int,
        w: *mut f64, z: *mut f64, ldz: *const Int, isuppz: *mut Int, work: *mut f64,
        lwork: *const Int, iwork: *mut Int, liwork: *const Int, info: *mut Int)
    "ssyevr_" ssyevr_ "SSYEVR" lapack::syevr [f32] (jobz: *const c_char, range: *const c_char,
        uplo: *const c_char, n: *const Int, a: *mut f32, lda: *const Int, vl: *const f32,
        vu: *const f32, il: *const Int, iu: *const Int, abstol: *const f32, m: *mut Int,
        w: *mut f32, z: *mut f32, ldz: *const Int, isuppz: *mut Int, work: *mut f32,
        lwork: *const Int, iwork: *mut Int, liwork: *const Int, info: *mut Int)

    "dgesdd_" dgesdd_ "DGESDD" lapack::gesdd [f64] (jobz: *const c_char, m: *const Int,
        n: *const Int, a: *mut f64, lda: *const Int, s: *mut f64, u: *mut f64,
        ldu: *const Int, vt: *mut f64, ldvt: *const Int, work: *mut f64, lwork: *const Int,
        iwork: *mut Int, info: *mut Int)
    "sgesdd_" sgesdd_ "SGESDD" lapack::gesdd [f32] (jobz: *const c_char, m: *const Int,
        n: *const Int, a: *mut f32, lda: *const Int, s: *mut f32, u: *mut f32,
        ldu: *const Int, vt: *mut f32, ldvt: *const Int, work: *mut f32, lwork: *const Int,
        iwork: *mut Int, info: *mut Int)

    "dgesvd_" dgesvd_ "DGESVD" lapack::gesvd [f64] (jobu: *const c_char, jobvt: *const c_char,
        m: *const Int, n: *const Int, a: *mut f64, lda: *const Int, s: *mut f64, u: *mut f64,
        ldu: *const Int, vt: *mut f64, ldvt: *const Int, work: *mut f64, lwork: *const Int,
        info: *mut Int)
    "sgesvd_" sgesvd_ "SGESVD" lapack::gesvd [f32] (jobu: *const c_char, jobvt: *const c_char,
        m: *const Int, n: *const Int, a: *mut f32, lda: *const Int, s: *mut f32, u: *mut f32,
        ldu: *const Int, vt: *mut f32, ldvt: *const Int, work: *mut f32, lwork: *const Int,
        info: *mut Int)
}
