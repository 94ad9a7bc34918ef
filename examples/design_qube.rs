//! Designs an NGD controller for the bundled QUBE-Servo 2 model from Rust code, prints its
//! gain and certificate, and compares it with the LQR gain for Q = I, R = 1.
//!
//!     cargo run --release --example design_qube
//!
//! Sign convention: u = K x for both gains (MATLAB's and python-control's `dlqr` return −K).

use nalgebra::DMatrix;
use ngdctl::ngd::{self, DesignOptions, NgdParams};
use ngdctl::riccati::{self, DareOptions, LqrWeights, Method};

fn main() -> ngdctl::Result<()> {
    let plant = ngdctl::plant::load(None)?;
    let (n, m) = (plant.n(), plant.m());

    // Theorem 1 at α = 0.018, λ = 0.99: solved, polished and certified.
    let design = ngd::design(&plant, NgdParams::new(0.018, 0.99)?, &DesignOptions::default())?;
    let c = &design.certificate;
    println!("NGD (alpha = 0.018, lambda = 0.99), u = K x");
    println!("  K = {}", row(&design.k));
    println!(
        "  rho(A+BK) = {:.6} <= sqrt(lambda) = {:.6}; certificate passed: {}",
        c.spectral_radius,
        0.99f64.sqrt(),
        c.passed
    );
    println!(
        "  trace Sigma (design variable) = {:.4}, trace Sigma_inf (true covariance) = {:.4}",
        design.sigma.trace(),
        design.stationary_covariance.trace()
    );

    // The LQR baseline by structured doubling and Newton polish.
    let weights = LqrWeights::new(DMatrix::identity(n, n), DMatrix::identity(m, m));
    let lqr = riccati::dare(&plant.a, &plant.b, &weights, Method::Doubling, &DareOptions::default())?;
    println!("LQR (Q = I, R = 1), u = K x");
    println!("  K = {}", row(&lqr.k));
    println!(
        "  rho(A+BK) = {:.6}; relative DARE residual {:.1e}",
        lqr.closed_loop_radius, lqr.residual
    );

    // Is the LQR gain NGD-representable at the same α and λ? (docs/theory.md (c))
    match ngd::certify_gain(&plant, &lqr.k, NgdParams::new(0.018, 0.99)?, &DesignOptions::default()) {
        Ok(_) => println!("  the LQR gain is NGD-representable at alpha = 0.018, lambda = 0.99"),
        Err(e) => println!("  {e}"),
    }
    Ok(())
}

/// The rows of `k` as `[a, b, …]`, rows separated by `;`.
fn row(k: &DMatrix<f64>) -> String {
    let rows: Vec<String> = k
        .row_iter()
        .map(|r| r.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", "))
        .collect();
    format!("[{}]", rows.join("; "))
}
