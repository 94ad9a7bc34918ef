//! ngd-ipm with actuator and state limits (issue 19 with the limits of issue 16): the CLI
//! design under 10 V certified by ngd-ipm, its noise-free response simulated here inside
//! the limit; `--lambda min --solver ipm` against CVXPY's fixture (tests/fixtures/limits.json),
//! with its bisection still decided by Clarabel's relaxation and saying so.

use crate::common::*;
use nalgebra::DVector;
use ngdctl::ngd::{self, DesignOptions, MinLambdaKind, SolverChoice};
use serde_json::Value;

const ALPHA: f64 = 0.018;

fn summary(dir: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// `design --solver ipm --u-max 10 --alpha 0.018`: certified by ngd-ipm's first step
/// (summary.json names ngd-ipm, one attempt), every limit check passed, and an independent
/// 5000-step simulation of u = K x from x0 with the printed gain peaks below 10 V, at the
/// certificate's own peak.
#[test]
fn cli_design_under_10_v_is_certified_by_the_ipm() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "design", "--solver", "ipm", "--u-max", "10", "--alpha", "0.018", "--out", "r", "--quiet",
    ];
    let o = run_in(dir.path(), &args);
    assert!(o.status.success(), "{}", text(&o).1);
    let s = summary(&dir.path().join("r"));
    assert_eq!(s["status"], "certified");
    assert_eq!(s["certificate"]["passed"], true);
    assert_eq!(s["solver"]["name"], "ngd-ipm");
    let attempts = s["solver"]["attempts"].as_array().unwrap();
    assert_eq!(attempts.len(), 1, "{attempts:?}");
    assert_eq!(attempts[0]["settings"]["label"], "ipm");
    let lim = &s["certificate"]["limits"];
    assert_eq!(lim["passed"], true);
    assert_eq!(lim["input_limits"], serde_json::json!([10.0]));
    let p = ngdctl::plant::load(None).unwrap();
    let k = mat(&s["gain"]);
    assert_eq!(k.shape(), (1, 4));
    let acl = &p.a + &p.b * &k;
    let mut x: DVector<f64> = p.x0[0].clone();
    let mut peak = 0.0f64;
    for _ in 0..5000 {
        peak = peak.max((&k * &x).amax());
        x = &acl * x;
    }
    let certified = lim["peaks"]["inputs"][0].as_f64().unwrap();
    println!("ngd-ipm under 10 V: K = {k}, simulated peak |u| = {peak:.6} V (certificate {certified:.6})");
    assert!(peak <= 10.0, "peak |u| = {peak} V");
    assert!((peak - certified).abs() <= 1e-9 * peak, "{peak} vs {certified}");
    assert!(x.amax() < 1e-12 * p.x0[0].amax(), "decayed: {x}");
}

/// `--lambda min` with ngd-ipm first, for ū = 10, 5, 2 V: Limited, certified, the input
/// binding, within CVXPY's hi by the two brackets plus the 2e-4 allowance of
/// tests/limits_oracle.rs (both bisections' lower ends are unproven), above CVXPY's
/// certified infeasible λ; the design's first attempt is ngd-ipm's (listed also when it
/// failed and Clarabel's step produced the point), and the method says the steps were
/// Clarabel's relaxation.
#[test]
fn min_lambda_with_the_ipm_matches_cvxpy() {
    let fx = fixture("limits.json");
    let opts = DesignOptions {
        solver: SolverChoice::Ipm,
        ..Default::default()
    };
    for name in ["u10_alpha0.018", "u5_alpha0.018", "u2_alpha0.018"] {
        let c = case(&fx, |c| c["name"] == name);
        let mut p = ngdctl::plant::load(None).unwrap();
        p.limits.inputs = vec![c["input_limits"][0].as_f64().unwrap()];
        let (lo, hi) = (c["lambda_lo"].as_f64().unwrap(), c["lambda_hi"].as_f64().unwrap());
        let m = ngd::min_lambda(&p, ALPHA, &opts).unwrap();
        let lam = m.design.params.lambda;
        let first = &m.design.attempts[0];
        println!(
            "{name}: ngd-ipm first {lam:.6} (lower {:.6}, {} solves, first attempt {} {}), CVXPY ({lo:.6}, {hi:.6}]",
            m.bisection_lower,
            m.solves,
            first.settings.label(),
            first.status
        );
        assert_eq!(m.kind, MinLambdaKind::Limited);
        assert!(m.design.certificate.passed);
        assert_eq!(m.binding, vec![format!("input u (|u| ≤ {} V)", p.limits.inputs[0])]);
        let tol = (lam - m.bisection_lower).abs() + (hi - lo) + 2e-4;
        assert!((lam - hi).abs() <= tol, "{name}: {lam} vs CVXPY {hi} (tol {tol})");
        assert!(lam > c["lambda_infeasible"].as_f64().unwrap());
        assert_eq!(first.settings.label(), "ipm", "{:?}", m.design.attempts);
        assert!(m.method.contains("Clarabel's relaxation of the limits"), "{}", m.method);
        assert!(m.method.contains("ngd-ipm first"), "{}", m.method);
    }
}

/// The reduced formulation's Σ − W ⪰ δW under limits is the same δ in both solvers.
#[test]
fn both_solvers_use_the_same_reduced_margin() {
    assert_eq!(ngd_ipm::theorem1::REDUCED_LIMIT_MARGIN, ngd::sdp::REDUCED_LIMIT_MARGIN);
}

/// The library design under 5 V at λ = 0.95 with ngd-ipm first, in both formulations:
/// certified in ngd-ipm's step, and its ellipsoid bound √(f Y⁻¹ fᵀ) on |u| (recomputed here
/// in the plant's units) at most 5 V.
#[test]
fn library_design_under_5_v_in_both_formulations() {
    let mut p = ngdctl::plant::load(None).unwrap();
    p.limits.inputs = vec![5.0];
    for f in [ngd::Formulation::Full, ngd::Formulation::Reduced] {
        let opts = DesignOptions {
            solver: SolverChoice::Ipm,
            formulation: f,
            ..Default::default()
        };
        let d = ngd::design(&p, ngd::NgdParams::new(ALPHA, 0.95).unwrap(), &opts).unwrap();
        assert_eq!(d.attempts[0].settings.label(), "ipm");
        assert_eq!(d.attempts[0].certified, Some(true), "{f:?}: {:?}", d.attempts[0]);
        // (U) in the plant's units: f Y⁻¹ fᵀ ≤ ū².
        let yinv = nalgebra::Cholesky::new(d.y.clone()).unwrap().inverse();
        let row: DVector<f64> = d.f.row(0).transpose();
        let bound = row.dot(&(&yinv * &row)).sqrt();
        println!("{f:?}: certified bound on |u| {bound:.6} V");
        assert!(bound <= 5.0 * (1.0 + 1e-9), "{f:?}: {bound}");
    }
}
