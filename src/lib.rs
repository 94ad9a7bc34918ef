//! ngdctl: natural gradient descent (NGD) control design.
//!
//! Data flows one way: plant file → [`plant::Plant`] → [`ngd::synthesize`] →
//! [`ngd::certify`] → [`sim`] → [`export`]. The LQR baseline lives in [`riccati`].
//!
//! Sign convention everywhere: the policy is `u = K x` (the paper's). MATLAB's and
//! python-control's `dlqr` return a gain for `u = −K x`.

pub mod c2d;
pub mod cli;
pub mod controllability;
pub mod error;
pub mod export;
pub mod format;
pub mod grid;
pub mod linalg;
pub mod metrics;
pub mod ngd;
pub mod plant;
pub mod report;
pub mod riccati;
pub mod sim;
pub mod weights;

pub use error::{Error, Result};

// BLAS/LAPACK provider for Clarabel's SDP path, linked here so the symbols resolve:
// by default the pure-Rust crates/faer-lapack (dgemm_, dsyevr_, ... on faer); with
// `--features openblas` that crate exports nothing and links Debian's OpenBLAS instead.
extern crate faer_lapack as _;
