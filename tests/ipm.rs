//! `--solver ipm` (issue 19): ngd-ipm in the retry sequence, behind the same polish and
//! certificate as Clarabel, with Clarabel as its fallback.

use crate::common::*;
use nalgebra::DMatrix;
use ngdctl::ngd::{self, NgdParams, SolverChoice};
use ngdctl::{plant, riccati};
use serde_json::Value;

fn qube() -> plant::Plant {
    plant::load(None).unwrap()
}

/// The LQR gain (u = K x) for Q = qI, R = rI (the paper's LQR gains).
fn lqr(p: &plant::Plant, q: f64, r: f64) -> DMatrix<f64> {
    let w = riccati::LqrWeights::new(DMatrix::identity(4, 4) * q, DMatrix::identity(1, 1) * r);
    riccati::dare(&p.a, &p.b, &w, riccati::Method::Doubling, &Default::default())
        .unwrap()
        .k
}

fn summary(dir: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn ipm() -> ngd::DesignOptions {
    ngd::DesignOptions {
        solver: SolverChoice::Ipm,
        ..Default::default()
    }
}

#[test]
fn design_with_the_ipm_certifies_and_summary_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["design", "--alpha", "0.018", "--solver", "ipm", "--out", "r", "--quiet"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s = summary(&dir.path().join("r"));
    assert_eq!(s["status"], "certified");
    assert_eq!(s["certificate"]["passed"], true);
    assert_eq!(s["solver"]["name"], "ngd-ipm");
    assert_eq!(s["solver"]["status"], "Solved");
    let attempts = s["solver"]["attempts"].as_array().unwrap();
    assert_eq!(attempts.len(), 1, "{attempts:?}");
    assert_eq!(attempts[0]["settings"]["label"], "ipm");
    assert_eq!(attempts[0]["settings"]["solver"], "ipm");
    // The IPM's iterates satisfy the equality by construction (its null-space lifting).
    let before = s["certificate"]["before_polish"]["equality_residual"].as_f64().unwrap();
    assert!(before < 1e-12, "{before}");
    // The default names Clarabel.
    let o = run_in(dir.path(), &["design", "--alpha", "0.018", "--out", "c", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(summary(&dir.path().join("c"))["solver"]["name"], "Clarabel");
}

#[test]
fn reduced_formulation_with_the_ipm_certifies() {
    let opts = ngd::DesignOptions {
        formulation: ngd::Formulation::Reduced,
        ..ipm()
    };
    let d = ngd::design(&qube(), NgdParams::new(0.018, 0.99).unwrap(), &opts).unwrap();
    assert!(d.certificate.passed);
    assert_eq!(d.attempts.len(), 1);
    assert_eq!(d.attempts[0].settings.label(), "ipm");
    assert!(d.certificate.spectral_radius <= 0.99f64.sqrt());
}

/// With the IPM stopped after one iteration, its step returns no point to certify and
/// Clarabel's first step produces the design.
#[test]
fn a_failed_ipm_step_falls_back_to_clarabel() {
    let opts = ngd::DesignOptions {
        ipm_max_iter: Some(1),
        ..ipm()
    };
    let d = ngd::design(&qube(), NgdParams::new(0.018, 0.99).unwrap(), &opts).unwrap();
    assert!(d.certificate.passed);
    assert_eq!(d.attempts.len(), 2, "{:?}", d.attempts);
    assert_eq!(d.attempts[0].settings.label(), "ipm");
    assert_eq!(d.attempts[0].status, ngd::Status::MaxIterations);
    assert_eq!(d.attempts[0].iterations, 1);
    assert_eq!(d.attempts[0].certified, None);
    assert_eq!(d.attempts[1].settings.label(), "faer");
    assert_eq!(d.attempts[1].certified, Some(true));
}

/// A fixed gain with complex closed-loop poles (the paper's LQR gain for Q = I, R = 1) has
/// no Theorem 1 point (docs/theory.md (a)): with the spectrum pre-check off, the IPM step
/// and every Clarabel step run and nothing is certified.
#[test]
fn the_ipm_certifies_no_gain_with_complex_poles() {
    let p = qube();
    let k = lqr(&p, 1.0, 1.0);
    let opts = ngd::DesignOptions {
        spectrum_precheck: false,
        ..ipm()
    };
    let e = ngd::certify_gain(&p, &k, NgdParams::new(0.018, 0.99).unwrap(), &opts).unwrap_err();
    assert_eq!(e.exit_code(), 9, "{e}");
    let msg = e.to_string();
    assert!(msg.contains("complex eigenvalues") && msg.contains("ipm →"), "{msg}");
}

/// `certify --solver ipm` and `certify` agree on accept/reject: the paper's three LQR gains
/// are rejected (exit 9), an NGD gain is accepted.
#[test]
fn certify_with_the_ipm_agrees_with_clarabel_on_the_paper_gains() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(run_in(d, &["design", "--alpha", "0.01", "--quiet"]).status.success());
    let mut gains = vec!["out/qube_servo2/ngd-alpha-0.01/gain.csv".to_string()];
    for (spec, label) in [
        ("Q=0.001I,R=100", "q0.001i-r100"),
        ("Q=I,R=1", "q1i-r1"),
        ("Q=5000I,R=0.001", "q5000i-r0.001"),
    ] {
        let o = run_in(d, &["lqr", "--lqr", spec, "--quiet"]);
        assert!(o.status.success(), "{}", text(&o).1);
        gains.push(format!("out/qube_servo2/lqr-{label}/gain.csv"));
    }
    for (i, gain) in gains.iter().enumerate() {
        assert!(d.join(gain).exists(), "{gain}: {:?}", tree(d));
        let mut codes = Vec::new();
        for (j, solver) in ["clarabel", "ipm"].iter().enumerate() {
            let out = format!("c{i}{j}");
            let o = run_in(
                d,
                &[
                    "certify", "--gain", gain, "--alpha", "0.018", "--solver", solver, "--quiet", "--out", &out,
                ],
            );
            codes.push(o.status.code());
        }
        assert_eq!(codes[0], codes[1], "{gain}");
        assert_eq!(codes[0], Some(if i == 0 { 0 } else { 9 }), "{gain}");
    }
}

/// A plant ngd-ipm alone does not certify (crates/ngd-ipm/README.md, "Limitations"): with
/// `--solver ipm` its step comes first, fails, and a later step produces the design.
#[test]
fn the_retry_falls_back_from_the_ipm_on_a_plant_it_fails() {
    let fx = fixture("random_plants.json");
    let case = case(&fx, |c| c["name"] == "single_input_n14_m1_40");
    let m = |v: &Value| serde_json::to_string(v).unwrap();
    let toml = format!(
        "name = \"n14\"\nsample_time = 0.1\nA = {}\nB = {}\nW = {}\n",
        m(&case["A"]),
        m(&case["B"]),
        m(&case["W"])
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.toml"), toml).unwrap();
    let o = run_in(
        dir.path(),
        &[
            "design", "p.toml", "--alpha", "0.018", "--solver", "ipm", "--steps", "5", "--out", "r", "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s = summary(&dir.path().join("r"));
    let attempts = s["solver"]["attempts"].as_array().unwrap();
    assert!(attempts.len() >= 2, "{attempts:?}");
    assert_eq!(attempts[0]["settings"]["label"], "ipm");
    assert_ne!(attempts[0]["certified"], true, "{:?}", attempts[0]);
    assert_eq!(attempts.last().unwrap()["certified"], true);
    assert_ne!(s["solver"]["name"], "ngd-ipm");
}

/// `sweep --solver ipm` names the IPM in its method column.
#[test]
fn sweep_with_the_ipm_names_it_per_point() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "sweep",
            "--alpha",
            "0.01,0.018",
            "--solver",
            "ipm",
            "--out",
            "s",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let (header, rows) = read_csv_rows(&dir.path().join("s/sweep.csv"));
    let col = header.iter().position(|h| h == "method").unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r[col] == "ipm"), "{rows:?}");
}

/// The progress display is for terminals only: a design that runs for over 0.5 s (n = 32)
/// with stderr a pipe writes nothing there.
#[test]
fn no_progress_reaches_a_non_terminal_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let plant = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/problems/ngd_random_n32.toml");
    let o = run_in(
        dir.path(),
        &[
            "design",
            plant.to_str().unwrap(),
            "--alpha",
            "0.018",
            "--solver",
            "ipm",
            "--steps",
            "5",
            "--out",
            "r",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(err, "", "stderr");
    assert!(!out.contains("primal residual"), "{out}");
    assert!(out.contains("solver: ngd-ipm (ipm), Solved"), "{out}");
}
