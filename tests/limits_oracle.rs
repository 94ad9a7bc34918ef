//! The smallest λ under limits against CVXPY + Clarabel (tests/fixtures/limits.json, made by
//! `tools/make_fixtures.py --only limits`): issue 16 item 7 (iii) and (iv).
//!
//! CVXPY's `lambda_hi` is a verified point (its LMIs, ρ(A+BK) ≤ √λ and the noise-free peaks
//! re-checked in numpy), so the minimum λ* ≤ hi; `lambda_infeasible` carries Clarabel's
//! infeasibility certificate, so λ* > it; its `lambda_lo` is not certified (Clarabel stops
//! with NumericalError at some feasible λ near the minimum).

use crate::common::fixture;
use crate::common::mat;
use ngdctl::error::Error;
use ngdctl::ngd::certificate::Tolerances;
use ngdctl::ngd::{self, DesignOptions, MinLambda, MinLambdaKind, NgdParams, Variables};
use ngdctl::plant::Plant;
use serde_json::Value;

/// Neither lower end is certified: the fixture's bisection counts a step where Clarabel stops
/// without a point as infeasible, and ngdctl's decides a step by a relaxation (every limit
/// scaled by γ, min γ) and a feasibility walk; both can call a feasible λ near the minimum
/// infeasible. Measured: ngdctl's λ lies 3.6e-5 above (2 V), 3.0e-5 below (5 V) and 8.9e-5
/// above (10 V) CVXPY's hi (1.5e-4 above at 10 V with Clarabel's faer KKT solver first), and
/// CVXPY's point at each hi passes ngdctl's own certificate
/// (`cvxpy_points_certify_with_ngdctls_certificate`), so ngdctl's bracket can miss the minimum
/// by up to 9e-5 beyond its width there. This allowance is 2e-4.
const BISECTION_GAP: f64 = 2e-4;

/// One case of the fixture.
struct Case {
    name: String,
    alpha: f64,
    plant: Plant,
    feasible: bool,
    lo: f64,
    hi: f64,
    infeasible_at: Option<f64>,
}

fn limit_list(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap_or(f64::INFINITY))
        .collect()
}

fn cases() -> Vec<Case> {
    let fx = fixture("limits.json");
    fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let mut plant = ngdctl::plant::load(None).unwrap();
            let x0: Vec<f64> = serde_json::from_value(c["x0"][0].clone()).unwrap();
            assert_eq!(plant.x0[0].as_slice(), x0.as_slice(), "the fixture's x0 is the plant's");
            plant.limits.inputs = limit_list(&c["input_limits"]);
            plant.limits.states = limit_list(&c["state_limits"]);
            Case {
                name: c["name"].as_str().unwrap().to_string(),
                alpha: c["alpha"].as_f64().unwrap(),
                plant,
                feasible: c["feasible_at_start"].as_bool().unwrap(),
                lo: c["lambda_lo"].as_f64().unwrap(),
                hi: c["lambda_hi"].as_f64().unwrap(),
                infeasible_at: c["lambda_infeasible"].as_f64(),
            }
        })
        .collect()
}

fn case(name: &str) -> Case {
    cases().into_iter().find(|c| c.name == name).unwrap()
}

/// Our min λ for a case, with its certificate checked: passed, limits present, every
/// peak/limit ≤ 1 + 1e-6 (the certificate's limit_peak tolerance), kind Limited.
fn ours(c: &Case) -> MinLambda {
    let m = ngd::min_lambda(&c.plant, c.alpha, &DesignOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", c.name));
    let cert = &m.design.certificate;
    assert!(cert.passed, "{}: certificate failed", c.name);
    assert_eq!(m.kind, MinLambdaKind::Limited, "{}", c.name);
    let lim = cert
        .limits
        .as_ref()
        .unwrap_or_else(|| panic!("{}: no limit certificate", c.name));
    let ratios: Vec<f64> = lim
        .input_ratios
        .iter()
        .chain(&lim.state_ratios)
        .flatten()
        .copied()
        .collect();
    assert!(!ratios.is_empty(), "{}", c.name);
    for r in &ratios {
        assert!(*r <= 1.0 + 1e-6, "{}: peak/limit {r}", c.name);
    }
    m
}

/// λ ours vs CVXPY's: ours above CVXPY's certified infeasible λ, and |ours − CVXPY's hi|
/// within the two brackets (hi − lo of each) plus [`BISECTION_GAP`]. Returns (ours, our
/// bracket width).
fn compare(c: &Case) -> (f64, f64) {
    let m = ours(c);
    let lam = m.design.params.lambda;
    let (ours_br, cvx_br) = (lam - m.bisection_lower, c.hi - c.lo);
    eprintln!(
        "{}: ours {lam:.6} (lower {:.6}, {} solves, binding {:?}); CVXPY [{:.6}, {:.6}], infeasible at {:?}",
        c.name, m.bisection_lower, m.solves, m.binding, c.lo, c.hi, c.infeasible_at
    );
    if let Some(inf) = c.infeasible_at {
        assert!(lam > inf, "{}: ours {lam} at or below CVXPY's infeasible {inf}", c.name);
    }
    let tol = ours_br + cvx_br + BISECTION_GAP;
    assert!(
        (lam - c.hi).abs() <= tol,
        "{}: ours {lam}, CVXPY {} (tol {tol})",
        c.name,
        c.hi
    );
    (lam, ours_br)
}

/// CVXPY's point (Y, F, Σ, M) at its hi for case `name`, with Σ rescaled to step size
/// `alpha` (Σ·α_case/α keeps (E): 2αΣ is unchanged), judged by ngdctl's certificate (limits
/// included, default tolerances) at that λ.
fn certify_cvxpy_point(name: &str, alpha: f64) -> Result<(), String> {
    let c = case(name);
    let fx = fixture("limits.json");
    let fc = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == name)
        .unwrap();
    let point = Variables {
        y: mat(&fc["Y"]),
        f: mat(&fc["F"]),
        sigma: mat(&fc["Sigma"]) * (c.alpha / alpha),
        m: mat(&fc["M"]),
    };
    let params = NgdParams::new(alpha, c.hi).unwrap();
    let d = ngd::certify(&c.plant, params, point, None, &Tolerances::default())?;
    assert!(d.certificate.limits.is_some(), "{name}");
    Ok(())
}

#[test]
fn min_lambda_under_input_limits_matches_cvxpy() {
    for name in ["u2_alpha0.018", "u5_alpha0.018", "u10_alpha0.018"] {
        compare(&case(name));
    }
}

#[test]
fn min_lambda_under_a_state_limit_matches_cvxpy() {
    let c = case("u10_theta1_alpha0.018");
    let (lam, ours_br) = compare(&c);
    // Here CVXPY's bracket is certified at both ends (6.1e-5 wide): ours agrees with it to
    // within the two brackets, without the allowance.
    assert!(c.hi - c.infeasible_at.unwrap() < 1e-4);
    assert!(
        (lam - c.hi).abs() <= ours_br + (c.hi - c.lo),
        "ours {lam}, CVXPY {}",
        c.hi
    );
    // θ ≤ 0.5 rad: CVXPY has an infeasibility certificate at λ = 0.9999; so do we, naming it.
    let c = case("u10_theta0.5_alpha0.018");
    assert!(!c.feasible);
    match ngd::min_lambda(&c.plant, c.alpha, &DesignOptions::default()) {
        Err(Error::Infeasible(msg)) => assert!(msg.contains("theta"), "{msg}"),
        other => panic!("expected infeasible, got {:?}", other.map(|m| m.design.params.lambda)),
    }
}

#[test]
fn cvxpy_points_certify_with_ngdctls_certificate() {
    // So λ* ≤ CVXPY's hi by our certificate too.
    for name in ["u2_alpha0.018", "u5_alpha0.018", "u10_alpha0.018"] {
        certify_cvxpy_point(name, 0.018).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn min_lambda_never_falls_as_the_input_limit_shrinks() {
    let lams: Vec<(f64, f64)> = ["u10_alpha0.018", "u5_alpha0.018", "u2_alpha0.018"]
        .iter()
        .map(|n| {
            let m = ours(&case(n));
            (m.design.params.lambda, m.design.params.lambda - m.bisection_lower)
        })
        .collect();
    for w in lams.windows(2) {
        // λ*(ū) is non-increasing in ū; each value is λ* to within its bracket.
        assert!(w[1].0 >= w[0].0 - w[0].1, "{lams:?}");
    }
}

/// docs/theory.md (e): with limits a point feasible at α is feasible at every α' < α (Σ
/// scaled by α/α', the same Y, F, M), so min λ never falls as α grows; the other way the
/// scaling breaks on Σ ⪰ W.
#[test]
fn a_limited_point_carries_to_smaller_alpha_but_not_to_larger() {
    for alpha in [10.0, 1.0, 0.018] {
        certify_cvxpy_point("u10_alpha10", alpha).unwrap_or_else(|e| panic!("alpha {alpha}: {e}"));
    }
    let err = certify_cvxpy_point("u10_alpha0.018", 10.0).unwrap_err();
    assert!(err.contains("[[Σ−W, Z], [Z, M]]"), "{err}");
}
