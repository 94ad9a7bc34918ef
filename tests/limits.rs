//! Designs under actuator and state limits (issue 16 item 7, docs/theory.md (e)): (i) a
//! design with ū certifies and its noise-free response from x0 stays within ū, and a limit
//! too small is infeasible and named; (ii) for random plants and limits, min λ certifies
//! and its lower end is infeasible; (iv) shrinking ū never lowers min λ. The measured
//! numbers are printed (`--nocapture`) for comparison with the CVXPY fixtures.

use nalgebra::DMatrix;
use ngdctl::error::Error;
use ngdctl::ngd::{self, DesignOptions, MinLambdaKind, NgdParams, SolverChoice};
use ngdctl::plant::Plant;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::time::Instant;

const ALPHA: f64 = 0.018;

fn qube_with_u_max(u: f64) -> Plant {
    let mut p = ngdctl::plant::load(None).unwrap();
    p.limits.inputs = vec![u];
    p
}

/// A design at λ = 0.99 under |u| ≤ 10 V certifies every limit check, and an independent
/// 5000-step simulation from x0 never asks for more than 10 V.
#[test]
fn a_design_under_an_input_limit_keeps_its_response_inside() {
    let p = qube_with_u_max(10.0);
    let d = ngd::design(&p, NgdParams::new(ALPHA, 0.99).unwrap(), &DesignOptions::default()).unwrap();
    assert!(d.certificate.passed, "{}", d.certificate.failures());
    let lc = d.certificate.limits.as_ref().expect("limits are active");
    assert!(lc.passed);
    assert_eq!(lc.input_limits, vec![Some(10.0)]);
    assert_eq!(lc.state_limits, vec![None; 4]);
    assert_eq!(
        (lc.x0_checks.len(), lc.input_checks.len(), lc.state_checks.len()),
        (1, 1, 0)
    );
    assert!(lc
        .x0_checks
        .iter()
        .chain(&lc.input_checks)
        .chain(&lc.peak_checks)
        .all(|c| c.passed));
    assert!(lc.peaks.decayed);
    let tr = ngdctl::sim::simulate(&p.a, &p.b, &d.k, &p.x0[0], 5000, p.sample_time);
    let peak = tr.inputs.amax();
    assert!(peak <= 10.0, "peak |u| = {peak} V");
    assert!(
        (peak - lc.peaks.inputs[0]).abs() <= 1e-9 * peak,
        "{peak} vs {}",
        lc.peaks.inputs[0]
    );
    assert!(lc
        .tightest
        .as_deref()
        .unwrap()
        .starts_with("input u (|u| ≤ 10 V): peak/limit"));
    println!("lambda 0.99, 10 V: K = {}, peak |u| = {peak:.4} V", d.k);
}

/// The same plant without limits: no limit part, and the certificate's JSON has no key
/// for it (outputs without limits are unchanged).
#[test]
fn without_limits_there_is_no_limit_certificate() {
    let p = ngdctl::plant::load(None).unwrap();
    let d = ngd::design(&p, NgdParams::new(ALPHA, 0.99).unwrap(), &DesignOptions::default()).unwrap();
    assert!(d.certificate.limits.is_none());
    assert!(serde_json::to_value(&d.certificate).unwrap().get("limits").is_none());
}

/// 1 µV cannot hold a 0.1 rad offset against W = 1e-4 I: infeasible (exit 5), and the
/// message names the input limit and says that the limits, not the plant, are the cause.
#[test]
fn a_tiny_input_limit_is_infeasible_and_named() {
    let p = qube_with_u_max(1e-6);
    let e = ngd::design(&p, NgdParams::new(ALPHA, 0.99).unwrap(), &DesignOptions::default()).unwrap_err();
    let Error::Infeasible(m) = &e else {
        panic!("expected Infeasible, got {e}")
    };
    assert_eq!(e.exit_code(), 5);
    assert!(m.contains("the binding limit is input u (|u| ≤ 0.000001 V)"), "{m}");
    assert!(
        m.contains("the limits make the problem infeasible, not the plant"),
        "{m}"
    );
}

/// With limits `--solver ipm` runs ngd-ipm's step first, with the limit blocks (issue 19):
/// at λ = 0.99 under 10 V it is the one attempt, Solved and certified with its limit checks.
#[test]
fn ipm_with_limits_designs_in_its_first_step() {
    let p = qube_with_u_max(10.0);
    let opts = DesignOptions {
        solver: SolverChoice::Ipm,
        ..Default::default()
    };
    let d = ngd::design(&p, NgdParams::new(ALPHA, 0.99).unwrap(), &opts).unwrap();
    assert_eq!(d.attempts.len(), 1, "{:?}", d.attempts);
    let a = &d.attempts[0];
    assert_eq!(a.settings.label(), "ipm");
    assert_eq!((a.status, a.certified), (ngd::Status::Solved, Some(true)));
    assert!(d.certificate.limits.as_ref().is_some_and(|l| l.passed));
}

/// Min λ under |u| ≤ ū for ū = 10, 5, 2 V on the bundled plant (x0 = [0, 0.1, 0, 0]): each
/// certified with its limit checks, Limited, the input limit binding, the bracket within
/// a few tolerances, and λ non-decreasing as ū shrinks (within the brackets).
#[test]
fn min_lambda_under_a_shrinking_input_limit_never_decreases() {
    let mut last: Option<(f64, f64)> = None;
    for u in [10.0, 5.0, 2.0] {
        let p = qube_with_u_max(u);
        let t0 = Instant::now();
        let m = ngd::min_lambda(&p, ALPHA, &DesignOptions::default()).unwrap();
        let l = m.design.params.lambda;
        println!(
            "u_max = {u} V: min lambda {l:.6} (lower {:.6}, tolerance {:.1e}), {} solves, {:.3} s, binding {:?}, {:?}, via {}",
            m.bisection_lower,
            m.tolerance,
            m.solves,
            t0.elapsed().as_secs_f64(),
            m.binding,
            m.design.certificate.limits.as_ref().unwrap().tightest,
            m.design.attempts.last().unwrap().summary()
        );
        assert_eq!(m.kind, MinLambdaKind::Limited);
        assert!(m.design.certificate.passed);
        assert!(m.design.certificate.limits.as_ref().unwrap().passed);
        assert_eq!(m.binding, vec![format!("input u (|u| ≤ {u} V)")]);
        // The bracket is (lower, λ] of width `tolerance`: 1e-4·λ from the bisection, or wider
        // when the design at its upper end did not certify (OpenBLAS at 10 V: 4.9e-4).
        assert!(
            m.bisection_lower < m.bisection_upper
                && (m.bisection_upper - m.bisection_lower - m.tolerance).abs() <= 1e-15
                && m.tolerance <= 1e-3 * l
                && l <= ngd::round_up(m.bisection_upper, m.digits),
            "{} {l} {}",
            m.bisection_lower,
            m.tolerance
        );
        if let Some((prev, tol)) = last {
            assert!(l >= prev - tol, "min lambda {l} at {u} V below {prev}");
        }
        last = Some((l, m.tolerance));
    }
}

/// Without limits the bisection's result is only numerical (the infimum is 0).
#[test]
fn min_lambda_without_limits_is_numerical() {
    let mut p = ngdctl::plant::load(None).unwrap();
    p.limits = ngdctl::limits::Limits::unlimited(4, 1);
    let opts = DesignOptions {
        fallback: false,
        ipm_max_iter: Some(1),
        ..Default::default()
    };
    let m = ngd::min_lambda(&p, ALPHA, &opts).unwrap();
    assert_eq!(m.kind, MinLambdaKind::Numerical);
    assert!(m.binding.is_empty());
    assert_eq!(serde_json::to_value(m.kind).unwrap(), "numerical");
}

fn gaussian(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.sample::<f64, _>(StandardNormal))
}

fn toml_rows(x: &DMatrix<f64>) -> String {
    let rows: Vec<String> = x
        .row_iter()
        .map(|r| {
            format!(
                "[{}]",
                r.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

/// A random 3-state, 1-input plant (through the plant-file validation) with a random x0 and
/// input limit.
fn random_plant(seed: u64, dir: &std::path::Path) -> Plant {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = 3;
    let a = gaussian(&mut rng, n, n) * (rng.gen_range(0.6..1.2) / (n as f64).sqrt());
    let b = gaussian(&mut rng, n, 1);
    let x0 = gaussian(&mut rng, 1, n);
    let u_max: f64 = rng.gen_range(0.5..5.0);
    let text = format!(
        "name = \"random\"\nsample_time = 0.1\nA = {}\nB = {}\nW = 1e-3\nx0 = {}\ninput_limits = [{u_max}]\n",
        toml_rows(&a),
        toml_rows(&b),
        &toml_rows(&x0)[1..toml_rows(&x0).len() - 1]
    );
    let path = dir.join(format!("random{seed}.toml"));
    std::fs::write(&path, text).unwrap();
    ngdctl::plant::load(Some(&path)).unwrap()
}

/// For random controllable plants and input limits: min λ's design certifies (limits
/// included), and at its lower end (λ − bracket) a design is infeasible: Error::Infeasible
/// from the relaxation (Clarabel's optimum γ* > 1) or a solver, naming the limit.
#[test]
fn min_lambda_for_random_plants_is_certified_and_its_lower_end_infeasible() {
    let dir = tempfile::tempdir().unwrap();
    for seed in [1u64, 2, 3] {
        let p = random_plant(seed, dir.path());
        if !p.uncontrollable.is_empty() {
            continue;
        }
        let opts = DesignOptions::default();
        let m = ngd::min_lambda(&p, ALPHA, &opts).unwrap();
        let l = m.design.params.lambda;
        println!(
            "seed {seed}: u_max {:.4}, min lambda {l:.6}, lower {:.6}, tolerance {:.1e}, {} solves, binding {:?}",
            p.limits.inputs[0], m.bisection_lower, m.tolerance, m.solves, m.binding
        );
        assert!(m.design.certificate.passed && m.design.certificate.limits.as_ref().unwrap().passed);
        assert!(
            (m.bisection_upper - m.bisection_lower - m.tolerance).abs() <= 1e-15
                && l <= ngd::round_up(m.bisection_upper, m.digits),
            "{} {l} {}",
            m.bisection_lower,
            m.tolerance
        );
        if let Some(lo) = m.lower {
            let e = ngd::design(&p, NgdParams::new(ALPHA, lo).unwrap(), &opts).unwrap_err();
            assert!(matches!(e, Error::Infeasible(_)), "seed {seed}: {e}");
            assert!(e.to_string().contains("input u1"), "{e}");
        }
    }
}

/// The limit checks can fail: the point certified under 10 V, judged under 1 V, fails its
/// input LMI and its simulated peak (the peak is about 4.5 V from x0).
#[test]
fn the_limit_checks_reject_a_point_outside_the_limit() {
    let p = qube_with_u_max(10.0);
    let params = NgdParams::new(ALPHA, 0.99).unwrap();
    let d = ngd::design(&p, params, &DesignOptions::default()).unwrap();
    let point = ngd::Variables {
        y: d.y.clone(),
        f: d.f.clone(),
        sigma: d.sigma.clone(),
        m: d.m.clone(),
    };
    let tight = qube_with_u_max(1.0);
    let reason = ngd::certify(&tight, params, point, Some(&d.k), &Default::default()).unwrap_err();
    assert!(
        reason.contains("input u (|u| ≤ 1 V): [[u^2, f_i], [f_i^T, Y]]"),
        "{reason}"
    );
    assert!(
        reason.contains("input u (|u| ≤ 1 V): simulated noise-free peak/limit"),
        "{reason}"
    );
}

/// `certify` with limits: a gain designed under 10 V is certified under 10 V, limits
/// included; under 1 V no point represents it within the limit (exit 9).
#[test]
fn certify_gain_checks_the_limits_too() {
    let p = qube_with_u_max(10.0);
    let params = NgdParams::new(ALPHA, 0.99).unwrap();
    let d = ngd::design(&p, params, &DesignOptions::default()).unwrap();
    let c = ngd::certify_gain(&p, &d.k, params, &DesignOptions::default()).unwrap();
    assert!(c.certificate.limits.as_ref().is_some_and(|l| l.passed));
    let e = ngd::certify_gain(&qube_with_u_max(1.0), &d.k, params, &DesignOptions::default()).unwrap_err();
    assert_eq!(e.exit_code(), 9, "{e}");
}
