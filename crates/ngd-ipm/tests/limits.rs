//! The IPM with the limit LMIs of ngdctl's docs/theory.md (e) ((X0) per x0 point, (U) per
//! input limit, (S) per state limit): near the minimum λ of CVXPY's fixture
//! (tests/fixtures/limits.json) every returned point passes the independent verifier, the
//! limit ratios and ngdctl's own certificate (LimitCertificate included); a limit no design
//! can meet ends with an infeasibility status and no point.

mod support;

use ngd_ipm::{solve, Formulation, Settings, Status};
use support::*;

const FORMS: [Formulation; 2] = [Formulation::Full, Formulation::Reduced];
const ALPHA: f64 = 0.018;

/// (ū, CVXPY's lambda_hi) of the fixture's three input-limit cases at α = 0.018.
fn fixture_cases() -> Vec<(f64, f64)> {
    let path = root().join("tests/fixtures/limits.json");
    let fx: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let cases: Vec<(f64, f64)> = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["alpha"] == ALPHA && c["state_limits"].as_array().unwrap().iter().all(|v| v.is_null()))
        .filter_map(|c| Some((c["input_limits"][0].as_f64()?, c["lambda_hi"].as_f64()?)))
        .collect();
    assert_eq!(cases.len(), 3, "the 2, 5 and 10 V cases: {cases:?}");
    cases
}

/// At 0.2 % above CVXPY's smallest feasible λ for ū = 10, 5, 2 V the IPM alone solves
/// the limited program in both formulations, and the point certifies with every limit
/// nearly active (the largest limit ratio ≥ 0.97: without the limit blocks the gain at this
/// λ would ask for far more than ū). The bundled plant's balancing is not the identity, so
/// the mapping of x0 and ū into the balanced units is exercised.
#[test]
fn limited_designs_near_the_fixture_minimum_are_certified() {
    let base = plant(None);
    let units = ngd_ipm::theorem1::Units::balance(&base.a, &base.b, &base.w);
    assert!(units.d.iter().any(|&d| d != 1.0), "{units:?}");
    for (u, hi) in fixture_cases() {
        let p = with_u_max(&base, u);
        let lambda = hi * 1.002;
        for f in FORMS {
            let sol = solve(&problem(&p, ALPHA, lambda, f), &Settings::default());
            let v = verify(&p, ALPHA, lambda, &sol).expect("a point");
            println!(
                "{u} V {f:?} lambda {lambda:.6}: {:?} in {} iterations, limit ratios {:?}, rho {:.6}",
                sol.status, sol.iterations, v.limit_ratios, v.rho
            );
            assert_eq!(sol.status, Status::Solved, "{u} V {f:?}: {:?}", sol.message);
            assert!(v.passed(lambda), "{u} V {f:?}: {v:?}");
            assert_eq!(v.limit_ratios.len(), 2, "one x0 point, one input limit");
            let max = v.limit_ratios.iter().cloned().fold(0.0, f64::max);
            assert!((0.97..=1.0 + 1e-7).contains(&max), "{u} V {f:?}: {:?}", v.limit_ratios);
        }
    }
}

/// A state limit and an input limit together: the fixture's case |θ| ≤ 1 rad and
/// |u| ≤ 10 V at 0.2 % above CVXPY's smallest λ (0.95315), both formulations, every limit
/// ratio ≤ 1; and |θ| ≤ 0.5 rad with 10 V (for which CVXPY found no point even at
/// λ = 0.9999) at λ = 0.99 is infeasible without a point.
#[test]
fn state_and_input_limits_together_are_certified() {
    let path = root().join("tests/fixtures/limits.json");
    let fx: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let case = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "u10_theta1_alpha0.018")
        .unwrap();
    let lambda = case["lambda_hi"].as_f64().unwrap() * 1.002;
    let mut p = with_u_max(&plant(None), 10.0);
    p.limits.states = vec![1.0, f64::INFINITY, f64::INFINITY, f64::INFINITY];
    for f in FORMS {
        let sol = solve(&problem(&p, ALPHA, lambda, f), &Settings::default());
        let v = verify(&p, ALPHA, lambda, &sol).expect("a point");
        println!(
            "{f:?} lambda {lambda:.6}: {:?}, limit ratios {:?}",
            sol.status, v.limit_ratios
        );
        assert_eq!(sol.status, Status::Solved, "{f:?}");
        assert!(v.passed(lambda), "{f:?}: {v:?}");
        assert_eq!(v.limit_ratios.len(), 3);
    }
    p.limits.states[0] = 0.5;
    for f in FORMS {
        let sol = solve(&problem(&p, ALPHA, 0.99, f), &Settings::default());
        println!("theta <= 0.5 {f:?}: {:?} ({:?})", sol.status, sol.message);
        assert!(
            sol.status.is_infeasible() && sol.point.is_none(),
            "{f:?}: {:?}",
            sol.status
        );
    }
}

/// Limits no design can meet end with an infeasibility status and no point, never Solved:
/// |u| ≤ 1e-6 V (a full-accuracy certificate in the full formulation at λ = 0.99), and
/// |δ| ≤ 0.05 rad while x0 starts at δ = 0.1 rad ((X0) and (S) contradict each other:
/// Y_δδ ≥ 0.01 > 0.05²), at λ = 0.99 and λ → 1. Below the minimum, at λ = 0.45 (full) and
/// 0.35 (reduced), the three fixture limits have full-accuracy certificates.
#[test]
fn an_impossible_limit_is_infeasible() {
    let base = plant(None);
    let mut narrow = base.clone();
    narrow.limits.states = vec![f64::INFINITY, 0.05, f64::INFINITY, f64::INFINITY];
    let tiny = with_u_max(&base, 1e-6);
    let mut cases = vec![];
    for f in FORMS {
        cases.push((&tiny, 0.99, f));
        cases.push((&narrow, 0.99, f));
        cases.push((&narrow, 0.999999, f));
    }
    for (p, lambda, f) in cases {
        let sol = solve(&problem(p, ALPHA, lambda, f), &Settings::default());
        println!("{f:?} lambda {lambda}: {:?} ({:?})", sol.status, sol.message);
        assert!(sol.status.is_infeasible(), "{f:?} lambda {lambda}: {:?}", sol.status);
        assert!(sol.point.is_none());
    }
    let sol = solve(&problem(&tiny, ALPHA, 0.99, Formulation::Full), &Settings::default());
    assert_eq!(sol.status, Status::PrimalInfeasible);
    for (u, _) in fixture_cases() {
        let p = with_u_max(&base, u);
        for (f, lambda) in [(Formulation::Full, 0.45), (Formulation::Reduced, 0.35)] {
            let sol = solve(&problem(&p, ALPHA, lambda, f), &Settings::default());
            assert_eq!(sol.status, Status::PrimalInfeasible, "{u} V {f:?} lambda {lambda}");
        }
    }
}

/// Limits of the wrong length, ≤ 0, or without an x0 point are rejected before any
/// iteration; all-infinite limits add nothing (the same iterations as no limits).
#[test]
fn bad_limits_are_rejected_and_infinite_ones_add_nothing() {
    let p = plant(None);
    let bad = [
        ngd_ipm::Limits {
            inputs: vec![10.0, 10.0],
            ..Default::default()
        },
        ngd_ipm::Limits {
            inputs: vec![0.0],
            x0: p.x0.clone(),
            ..Default::default()
        },
        ngd_ipm::Limits {
            inputs: vec![10.0],
            ..Default::default()
        },
        ngd_ipm::Limits {
            states: vec![1.0; 4],
            x0: vec![nalgebra::DVector::zeros(3)],
            ..Default::default()
        },
    ];
    for lim in bad {
        let mut pr = problem(&p, ALPHA, 0.99, Formulation::Full);
        pr.limits = lim.clone();
        let sol = solve(&pr, &Settings::default());
        assert_eq!(sol.status, Status::InvalidInput, "{lim:?}");
        println!("{lim:?}: {}", sol.message.as_deref().unwrap());
    }
    let plain = solve(&problem(&p, ALPHA, 0.99, Formulation::Full), &Settings::default());
    let mut pr = problem(&p, ALPHA, 0.99, Formulation::Full);
    pr.limits = ngd_ipm::Limits {
        inputs: vec![f64::INFINITY],
        states: vec![f64::INFINITY; 4],
        x0: p.x0.clone(),
    };
    let inf = solve(&pr, &Settings::default());
    assert_eq!(inf.status, Status::Solved);
    assert_eq!(inf.iterations, plain.iterations);
    assert_eq!(inf.point.unwrap().y, plain.point.unwrap().y);
}

/// How far up the IPM's infeasibility certificates reach for ū = 10, 5, 2 V (README.md,
/// "Limits"; docs/solver.md): by bisection on λ ∈ [0.3, CVXPY's lambda_hi], the largest λ
/// with a full-accuracy `PrimalInfeasible` (measured 0.506 / 0.599 / 0.626 full,
/// 0.416 / 0.541 / 0.605 reduced; checked to ±0.01), far below the minimum; and at CVXPY's
/// verified feasible lambda_hi itself the 5 V and 2 V solves end `AlmostPrimalInfeasible`:
/// a reduced-accuracy certificate is no proof of infeasibility.
#[test]
fn full_accuracy_certificates_stop_far_below_the_minimum() {
    let base = plant(None);
    let measured = [(10.0, [0.506, 0.416]), (5.0, [0.599, 0.541]), (2.0, [0.626, 0.605])];
    for (u, hi) in fixture_cases() {
        let p = with_u_max(&base, u);
        let want = measured.iter().find(|m| m.0 == u).unwrap().1;
        for (f, want) in FORMS.into_iter().zip(want) {
            let status = |l: f64| solve(&problem(&p, ALPHA, l, f), &Settings::default()).status;
            assert_eq!(status(0.3), Status::PrimalInfeasible, "{u} V {f:?}");
            let (mut lo, mut up) = (0.3, hi);
            for _ in 0..14 {
                let mid = 0.5 * (lo + up);
                match status(mid) == Status::PrimalInfeasible {
                    true => lo = mid,
                    false => up = mid,
                }
            }
            let at_hi = status(hi);
            println!("{u} V {f:?}: PrimalInfeasible up to lambda {lo:.4}; at CVXPY's hi {hi:.6}: {at_hi:?}");
            assert!((lo - want).abs() <= 0.01, "{u} V {f:?}: {lo} vs {want}");
            assert!(lo < hi - 0.2, "{u} V {f:?}");
            if u < 10.0 {
                assert_eq!(at_hi, Status::AlmostPrimalInfeasible, "{u} V {f:?}");
            }
        }
    }
}
