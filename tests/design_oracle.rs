//! NGD designs on the paper's plant against CVXPY + Clarabel (tests/fixtures/ngd_qube.json,
//! made by tools/make_fixtures.py).

use crate::common::*;
use ngdctl::ngd::{self, NgdParams};

/// The three paper α values: our certified design against CVXPY's.
///
/// Theorem 1 is a feasibility problem with many solutions, so agreement is not implied by
/// correctness. Both sides hand the same zero-objective problem to Clarabel, which returns a
/// point near the analytic centre of the same feasible set; the two problem encodings differ
/// (variable order, CVXPY's canonicalisation), so the points agree only to solver accuracy.
/// Tolerances: K to 1e-3 relative, closed-loop eigenvalues to 1e-4 absolute; the certificate
/// (which is what makes a design valid) is checked to its own tolerances.
#[test]
fn paper_alphas_match_cvxpy_and_certify() {
    let fx = fixture("ngd_qube.json");
    let plant = ngdctl::plant::load(None).unwrap();
    assert_eq!(plant.a, mat(&fx["plant"]["A"]));
    assert_eq!(plant.w, mat(&fx["plant"]["W"]));
    let mut seen = 0;
    for case in fx["cases"].as_array().unwrap() {
        if case["objective"] != "feasibility" {
            continue;
        }
        seen += 1;
        let alpha = case["alpha"].as_f64().unwrap();
        let d = ngd::design(&plant, NgdParams::new(alpha, 0.99).unwrap(), &Default::default()).unwrap();
        let c = &d.certificate;
        assert!(c.passed);
        assert!(
            c.spectral_radius <= 0.99f64.sqrt(),
            "alpha {alpha}: rho {}",
            c.spectral_radius
        );
        assert!(
            c.eigen_identity_error <= 1e-8,
            "alpha {alpha}: identity error {}",
            c.eigen_identity_error
        );
        assert!(c.alpha_margin < 1.0);
        let k_ref = mat(&case["K"]);
        assert!(rel(&d.k, &k_ref) <= 1e-3, "alpha {alpha}: K {} vs {}", d.k, k_ref);
        let re: Vec<f64> = case["closed_loop_eigs"]["re"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for (ours, theirs) in d.eigenvalues.iter().zip(&re) {
            assert!(
                (ours.re - theirs).abs() <= 1e-4 && ours.im.abs() <= 1e-9,
                "alpha {alpha}: {ours} vs {theirs}"
            );
        }
        // The true stationary covariance: our dlyap against scipy's, to 1e-9 relative.
        let s_inf = mat(&case["Sigma_inf"]);
        let ours_inf = ngdctl::linalg::dlyap(&(&plant.a + &plant.b * &k_ref), &plant.w).unwrap();
        assert!(rel(&ours_inf, &s_inf) <= 1e-9);
    }
    assert_eq!(seen, 3);
}

/// CVXPY's own points pass our certificate (it is not tuned to our solver's output), and
/// the min-trace(Σ) point on the boundary passes with the solver's accuracy.
#[test]
fn cvxpy_points_pass_our_certificate() {
    let fx = fixture("ngd_qube.json");
    let plant = ngdctl::plant::load(None).unwrap();
    for case in fx["cases"].as_array().unwrap() {
        let (y, f, s, m, k) = (
            mat(&case["Y"]),
            mat(&case["F"]),
            mat(&case["Sigma"]),
            mat(&case["M"]),
            mat(&case["K"]),
        );
        let alpha = case["alpha"].as_f64().unwrap();
        // The boundary point is accurate only to CVXPY's 1e-8 tolerance, and there P = Y⁻¹ is
        // ill-conditioned, so the eigenvalue identity (error ≈ ‖residual‖·‖P‖) holds to 1e-4 only.
        let boundary = case["objective"] == "min_trace_sigma";
        let tol = if boundary {
            ngd::certificate::Tolerances {
                equality: 1e-7,
                lmi: 1e-7,
                spectral_radius: 1e-7,
                eigen_identity: 1e-4,
                ..Default::default()
            }
        } else {
            Default::default()
        };
        let c = certify_point((&plant.a, &plant.b, &plant.w), (alpha, 0.99), [y, f, s, m], &k, &tol);
        assert!(c.passed, "{}: {}", case["objective"], c.failures());
        let want = case["alpha_rho_sigma_p"].as_f64().unwrap();
        assert!(
            (c.alpha_margin - want).abs() <= 1e-6 * want.max(1.0),
            "{} vs {want}",
            c.alpha_margin
        );
    }
}

/// A perturbed point must fail: the certificate is not a rubber stamp.
#[test]
fn certificate_rejects_a_perturbed_gain() {
    let fx = fixture("ngd_qube.json");
    let plant = ngdctl::plant::load(None).unwrap();
    let case = &fx["cases"][1];
    let (y, mut f, s, m) = (mat(&case["Y"]), mat(&case["F"]), mat(&case["Sigma"]), mat(&case["M"]));
    f[(0, 1)] *= 1.01;
    let k = &f * y.clone().try_inverse().unwrap();
    let c = certify_point(
        (&plant.a, &plant.b, &plant.w),
        (0.018, 0.99),
        [y, f, s, m],
        &k,
        &Default::default(),
    );
    assert!(!c.passed);
    assert!(c.failures().contains("equality residual"), "{}", c.failures());
}

/// eig(A+BK) = 1 − 2α eig(ΣP) and real spectra, at several α and λ.
#[test]
fn eigenvalue_identity_and_real_spectrum() {
    let plant = ngdctl::plant::load(None).unwrap();
    for (alpha, lambda) in [(0.005, 0.99), (0.05, 0.99), (0.018, 0.9), (1.0, 0.95)] {
        let d = ngd::design(&plant, NgdParams::new(alpha, lambda).unwrap(), &Default::default()).unwrap();
        let c = &d.certificate;
        assert!(
            c.eigen_identity_error <= 1e-8,
            "{alpha}, {lambda}: {}",
            c.eigen_identity_error
        );
        assert!(c.max_imag_closed_loop <= 1e-9);
        assert!(c.spectral_radius <= lambda.sqrt() + 1e-9);
        // Independent recomputation of ρ from the written gain.
        let rho = ngdctl::linalg::spectral_radius(&(&plant.a + &plant.b * &d.k)).unwrap();
        assert!((rho - c.spectral_radius).abs() <= 1e-12);
    }
}

#[test]
fn parameters_are_validated() {
    for (a, l) in [
        (0.0, 0.99),
        (-1.0, 0.99),
        (f64::NAN, 0.99),
        (f64::INFINITY, 0.99),
        (0.01, 0.0),
        (0.01, 1.0),
        (0.01, f64::NAN),
        (0.01, 1.5),
    ] {
        let e = NgdParams::new(a, l).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{a} {l}");
    }
}

/// The reduced formulation (Σ eliminated, M dropped; src/ngd/sdp.rs) certifies at the paper's
/// α values against the full Theorem 1 certificate. Its solver point is nearly the same gain
/// at every α — as docs/theory.md (b) predicts for a problem whose only α-dependence is the
/// scale of W — while the full formulation's point moves with α. Observed on this plant:
/// ‖K(0.025) − K(0.01)‖/‖K(0.01)‖ ≈ 0.06 reduced vs ≈ 0.48 full; asserted with margin.
#[test]
fn reduced_formulation_certifies_and_its_gain_barely_moves_with_alpha() {
    let plant = ngdctl::plant::load(None).unwrap();
    let gains = |f: ngd::Formulation| -> Vec<nalgebra::DMatrix<f64>> {
        [0.01, 0.018, 0.025]
            .iter()
            .map(|&a| {
                let opts = ngd::DesignOptions {
                    formulation: f,
                    ..Default::default()
                };
                let d = ngd::design(&plant, NgdParams::new(a, 0.99).unwrap(), &opts).unwrap();
                assert!(d.certificate.passed && d.certificate.eigen_identity_error <= 1e-8);
                d.point.k
            })
            .collect()
    };
    let reduced = gains(ngd::Formulation::Reduced);
    let full = gains(ngd::Formulation::Full);
    assert!(
        rel(&reduced[2], &reduced[0]) < 0.15,
        "{}",
        rel(&reduced[2], &reduced[0])
    );
    assert!(rel(&full[2], &full[0]) > 0.3, "{}", rel(&full[2], &full[0]));
}
