//! ngdctl: natural gradient descent (NGD) control design, as a library behind the
//! `ngdctl` command line.
//!
//! Data flows one way (docs/architecture.md):
//!
//! - [`plant::load`] (or [`plant::parse`] + [`plant::validate`]) gives a validated
//!   [`plant::Plant`]: discrete-time A, B, W (continuous-time files are discretised by
//!   [`c2d`]), names, units and x0.
//! - [`ngd::design`] solves Theorem 1 for (α, λ): each step of [`ngd::retry_sequence`] builds
//!   the conic program ([`ngd::sdp`]), runs the solver ([`ngd::solve`]) and hands the point to
//!   [`ngd::certify`], which polishes it ([`ngd::polish`]) and judges it with our own checks
//!   ([`ngd::certificate::evaluate`]); if no solver point certifies, the solver-free
//!   construction of [`ngd::construction`] is tried. The result, [`ngd::NgdDesign`], holds
//!   K (u = K x), Y, F, Σ, M, P, the closed-loop eigenvalues, the true covariance Σ∞, the
//!   certificate and every attempt. [`ngd::certify_gain`] asks the same question of a given
//!   gain; [`ngd::min_lambda`] bisects on λ; [`ngd::sweep`] maps designs over an α grid.
//! - [`riccati::dare`] solves the DARE for the stabilizing P and the LQR gain (the baseline).
//! - [`sim::simulate`] gives the noise-free trajectory from x0; [`metrics`] summarises it.
//! - [`controller::Realisation`] is the whole output-feedback controller (Kalman estimator,
//!   integrator, gain) from [y; r] to u; [`closed_loop::simulate`] runs it on the plant with
//!   saturation and seeded noise, against the references of [`reference`].
//! - [`report`] holds the typed JSON documents; [`export`] writes CSV, JSON and SVG files
//!   into an output folder atomically.
//!
//! ```no_run
//! use ngdctl::ngd::{self, DesignOptions, NgdParams};
//! let plant = ngdctl::plant::load(None)?; // the bundled QUBE-Servo 2 model
//! let d = ngd::design(&plant, NgdParams::new(0.018, 0.99)?, &DesignOptions::default())?;
//! assert!(d.certificate.passed);
//! println!("K = {}", d.k); // u = K x
//! # Ok::<(), ngdctl::Error>(())
//! ```
//!
//! Sign convention everywhere: the policy is `u = K x` (the paper's). MATLAB's and
//! python-control's `dlqr` return a gain for `u = −K x`.

pub mod c2d;
pub mod cli;
pub mod closed_loop;
pub mod controllability;
pub mod controller;
pub mod error;
pub mod export;
pub mod format;
pub mod grid;
pub mod kalman;
pub mod limits;
pub mod linalg;
pub mod margins;
pub mod metrics;
pub mod ngd;
pub mod plant;
pub mod reference;
pub mod report;
pub mod riccati;
pub mod robust;
pub mod sim;
pub mod tracking;
pub mod uncertainty;
pub mod weights;

pub use error::{Error, Result};

// BLAS/LAPACK provider for Clarabel's SDP path, linked here so the symbols resolve:
// by default the pure-Rust crates/faer-lapack (dgemm_, dsyevr_, ... on faer); with
// `--features openblas` that crate exports nothing and links Debian's OpenBLAS instead.
extern crate faer_lapack as _;
