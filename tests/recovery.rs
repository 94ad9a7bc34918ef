//! Numerical failure recovery on 50 committed random plants (tests/fixtures/random_plants.json,
//! made by `python3 tools/make_fixtures.py --only random_plants`, which also records what
//! CVXPY + Clarabel does on each): every one must end certified, the certificate re-verified
//! here on the plant's original data, and the recovery steps recorded in summary.json.

use crate::support::verify;

use crate::common::*;
use ngdctl::ngd::{self, NgdParams};
use ngdctl::plant::{MatrixOrScalar, Plant, PlantSpec};
use rayon::prelude::*;
use serde_json::Value;

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect()
}

/// The fixture's plant, through the same validation as a plant file.
fn plant(case: &Value) -> Plant {
    let name = case["name"].as_str().unwrap();
    let spec = PlantSpec {
        name: Some(name.into()),
        sample_time: Some(0.1),
        a: Some(rows(&case["A"])),
        b: Some(rows(&case["B"])),
        w: Some(MatrixOrScalar::Matrix(rows(&case["W"]))),
        ..Default::default()
    };
    ngdctl::plant::validate(spec, name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The plant as a TOML file (numbers in shortest round-trip form).
fn toml(case: &Value) -> String {
    let m = |v: &Value| serde_json::to_string(v).unwrap();
    format!(
        "name = {:?}\nsample_time = 0.1\nA = {}\nB = {}\nW = {}\n",
        case["name"].as_str().unwrap(),
        m(&case["A"]),
        m(&case["B"]),
        m(&case["W"])
    )
}

#[test]
fn fifty_random_plants_all_end_certified() {
    let fx = fixture("random_plants.json");
    let (alpha, lambda) = (fx["alpha"].as_f64().unwrap(), fx["lambda"].as_f64().unwrap());
    let cases = fx["cases"].as_array().unwrap();
    assert!(cases.len() >= 50, "{} plants", cases.len());
    let ns: Vec<u64> = cases.iter().map(|c| c["n"].as_u64().unwrap()).collect();
    assert_eq!((ns.iter().min(), ns.iter().max()), (Some(&2), Some(&20)));
    let params = NgdParams::new(alpha, lambda).unwrap();
    let opts = ngd::DesignOptions {
        max_threads: 1,
        ..Default::default()
    };
    // The reduced run (without NGDCTL_FULL_TESTS=1) designs the plants with n <= 8 only.
    let full = crate::common::full_tests();
    let cases: Vec<&Value> = cases.iter().filter(|c| full || c["n"].as_u64().unwrap() <= 8).collect();
    let results: Vec<_> = cases
        .par_iter()
        .map(|c| {
            let p = plant(c);
            let t0 = std::time::Instant::now();
            let d = ngd::design(&p, params, &opts);
            (p, d, t0.elapsed().as_secs_f64())
        })
        .collect();
    let mut failures = Vec::new();
    let (mut default_failed, mut balanced, mut constructive) = (0, 0, 0);
    println!(
        "{:<24} {:>6} {:<16} {:<8} residuals, attempts",
        "plant", "time", "cvxpy", "rho"
    );
    for (c, (p, d, time)) in cases.iter().zip(&results) {
        let name = c["name"].as_str().unwrap();
        let d = match d {
            Ok(d) => d,
            Err(e) => {
                failures.push(format!("{name}: {e}"));
                continue;
            }
        };
        let v = match verify::verify_design(p, d) {
            Ok(v) => v,
            Err(e) => {
                failures.push(format!("{name}: the re-verification failed: {e}"));
                continue;
            }
        };
        assert!(d.certificate.passed);
        let last = d.attempts.last().unwrap();
        assert_eq!(last.certified, Some(true), "{name}");
        if d.attempts.len() > 1 {
            default_failed += 1;
            // Every earlier attempt is recorded as not certified, with Clarabel's status.
            assert!(
                d.attempts[..d.attempts.len() - 1]
                    .iter()
                    .all(|a| a.certified != Some(true)),
                "{name}"
            );
        }
        if last.settings.balanced() {
            balanced += 1;
            let s = last.scaling.as_ref().expect("the scaling is recorded");
            assert!(!s.is_identity(), "{name}");
        }
        if !last.from_solver() {
            constructive += 1;
        }
        let steps: Vec<String> = d.attempts.iter().map(|a| a.summary()).collect();
        println!(
            "{name:<24} {time:>6.2} {:<16} {:<8.6} eq {:.1e} lmi {:.1e} {}",
            c["cvxpy_status"].as_str().unwrap(),
            v.rho,
            v.equality_residual,
            v.lmi_relative.iter().copied().fold(f64::INFINITY, f64::min),
            steps.join("; ")
        );
    }
    println!("{} plants: {default_failed} needed recovery ({balanced} by balanced data, {constructive} by the constructive step)", cases.len());
    assert!(
        failures.is_empty(),
        "{} of {} not certified:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // The whole set exercises the recovery: Clarabel's defaults fail on some plants, and
    // both the scaled solve and the constructive fallback are needed.
    if full {
        assert!(default_failed >= 5, "{default_failed}");
        assert!(balanced >= 1 && constructive >= 1, "{balanced} {constructive}");
    }
}

/// The recovery steps reach summary.json: a plant on which Clarabel's defaults fail, through
/// the binary. The written gain is re-checked against the original plant.
#[test]
fn recovery_steps_are_recorded_in_summary_json() {
    let fx = fixture("random_plants.json");
    let case = case(&fx, |c| c["family"] == "units" && c["n"] == 8);
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.toml"), toml(case)).unwrap();
    let o = run_in(
        dir.path(),
        &[
            "design", "p.toml", "--alpha", "0.018", "--steps", "5", "--out", "r", "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/summary.json")).unwrap()).unwrap();
    let attempts = s["solver"]["attempts"].as_array().unwrap();
    assert!(attempts.len() >= 2, "{attempts:?}");
    assert_ne!(attempts[0]["status"], "Solved");
    assert_eq!(attempts[0]["settings"]["label"], "faer");
    let last = attempts.last().unwrap();
    assert_eq!(last["certified"], true);
    assert_eq!(last["settings"]["balanced"], true);
    let t = last["scaling"]["t"].as_array().unwrap();
    assert_eq!(t.len(), 8);
    assert!(
        t.iter().all(|x| x.as_f64().unwrap().log2().fract() == 0.0),
        "powers of two: {t:?}"
    );
    assert_eq!(s["status"], "certified");
    // The written K stabilizes the ORIGINAL plant with rho <= sqrt(0.99).
    let p = plant(case);
    let (_, k) = read_csv_matrix(&dir.path().join("r/gain.csv"));
    let rho = (&p.a + &p.b * &k)
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    assert!(rho <= 0.99f64.sqrt() + 1e-9, "{rho}");
}

/// A fallback step that could build no gain (here: an uncontrollable state makes every
/// eigenvector matrix of the placement singular) is recorded in `attempts` with its reason,
/// not skipped (docs/solver.md: every step taken is recorded).
#[test]
fn fallback_steps_without_a_gain_are_recorded() {
    let text = "name = \"u\"\nsample_time = 0.01\nA = [[0.5, 0.1], [0.0, 0.3]]\nB = [[1.0], [0.0]]\nW = 0.01\n";
    let p = ngdctl::plant::validate(ngdctl::plant::parse(text, "u.toml").unwrap(), "u.toml").unwrap();
    let params = ngdctl::ngd::NgdParams::new(0.018, 0.99).unwrap();
    let balance = ngdctl::linalg::Scaling::balance(&p.a, &p.b, &p.w);
    let mut attempts = Vec::new();
    let d = ngdctl::ngd::construction::fallback(&p, params, &Default::default(), &balance, &mut attempts);
    assert!(d.is_none());
    let per_set = if balance.is_identity() { 1 } else { 2 };
    assert_eq!(attempts.len(), ngdctl::ngd::construction::PLACEMENTS.len() * per_set);
    for a in &attempts {
        assert_eq!(a.status, ngdctl::ngd::Status::NotConstructed, "{a:?}");
        assert!(!a.from_solver() && a.certified.is_none());
        assert!(
            a.failure.as_deref().is_some_and(|f| f.contains("no gain was built")),
            "{a:?}"
        );
    }
}
