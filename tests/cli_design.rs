//! `ngdctl design` end to end: files, formats, exit codes, no partial output.

use crate::common::*;

#[test]
fn design_on_the_bundled_plant_writes_every_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["design", "--alpha", "0.018"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("certificate: PASSED"), "{out}");
    assert!(out.contains("u = K x"));
    let folder = dir.path().join("out/qube_servo2/ngd-alpha-0.018");
    assert_eq!(tree(&folder), NGD_FILES);

    let (header, k) = read_csv_matrix(&folder.join("gain.csv"));
    assert_eq!(header, ["theta", "delta", "theta_dot", "delta_dot"]);
    assert_eq!(k.shape(), (1, 4));
    // The written gain is stable with ρ ≤ √0.99, recomputed here from the CSV.
    let plant = ngdctl::plant::load(None).unwrap();
    let acl = &plant.a + &plant.b * &k;
    let rho = ngdctl::linalg::spectral_radius(&acl).unwrap();
    assert!(rho <= 0.99f64.sqrt(), "rho {rho}");
    // K = F Y⁻¹ from the written F and Y, and P = Y⁻¹.
    let (_, y) = read_csv_matrix(&folder.join("y.csv"));
    let (_, f) = read_csv_matrix(&folder.join("f.csv"));
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    assert!(rel(&(&f * y.clone().try_inverse().unwrap()), &k) <= 1e-10);
    assert!(rel(&(&y * &p), &nalgebra::DMatrix::identity(4, 4)) <= 1e-9);
    // Σ∞ solves the Lyapunov equation of the written closed loop.
    let (_, s_inf) = read_csv_matrix(&folder.join("stationary_covariance.csv"));
    let resid = &acl * &s_inf * acl.transpose() + &plant.w - &s_inf;
    assert!(resid.norm() <= 1e-12 * s_inf.norm());

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["alpha"], 0.018);
    assert_eq!(summary["lambda"], 0.99);
    assert_eq!(summary["status"], "certified");
    assert_eq!(summary["certificate"]["passed"], true);
    assert_eq!(summary["solver"]["status"], "Solved");
    assert!((summary["certificate"]["spectral_radius"].as_f64().unwrap() - rho).abs() < 1e-12);

    // Trajectory: 501 rows, x0 first, x[k+1] = (A+BK) x[k].
    let mut r = csv::Reader::from_path(folder.join("trajectory.csv")).unwrap();
    assert_eq!(
        r.headers().unwrap().iter().collect::<Vec<_>>(),
        ["k", "t", "theta", "delta", "theta_dot", "delta_dot", "u"]
    );
    let rows: Vec<Vec<f64>> = r
        .records()
        .map(|x| x.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 501);
    assert_eq!(&rows[0][2..6], &[0.0, 0.1, 0.0, 0.0]);
    assert!((rows[500][1] - 5.0).abs() < 1e-12);
    let x1 = &acl * nalgebra::DVector::from_column_slice(&rows[0][2..6]);
    for i in 0..4 {
        assert!((rows[1][2 + i] - x1[i]).abs() <= 1e-15);
    }
}

#[test]
fn json_format_prints_the_summary_and_quiet_prints_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["design", "--alpha", "0.01", "--format", "json", "--out", "r"],
    );
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["alpha"], 0.01);
    let q = run_in(dir.path(), &["design", "--alpha", "0.01", "--quiet", "--out", "r2"]);
    assert!(q.status.success());
    assert!(q.stdout.is_empty());
    assert_eq!(tree(&dir.path().join("r2")), NGD_FILES);
}

#[test]
fn a_plant_file_and_lambda_name_the_folder() {
    let dir = tempfile::tempdir().unwrap();
    let plant = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("plants/qube_servo2.toml");
    let o = run_in(
        dir.path(),
        &[
            "design",
            plant.to_str().unwrap(),
            "--alpha",
            "0.025",
            "--lambda",
            "0.98",
            "--steps",
            "10",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let folder = dir.path().join("out/qube_servo2/ngd-alpha-0.025-lambda-0.98");
    let (_, k) = read_csv_matrix(&folder.join("gain.csv"));
    let plant = ngdctl::plant::load(None).unwrap();
    assert!(ngdctl::linalg::spectral_radius(&(&plant.a + &plant.b * &k)).unwrap() <= 0.98f64.sqrt());
    assert_eq!(
        std::fs::read_to_string(folder.join("trajectory.csv"))
            .unwrap()
            .lines()
            .count(),
        12
    );
}

/// Each bad input: its exit code, a one-line message fragment, no panic, no files.
#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bad.toml"), "name = 'p'\nA = [[1, 2]\n").unwrap();
    std::fs::write(
        d.join("ragged.toml"),
        "name='p'\nsample_time=0.1\nA=[[1,0],[0]]\nB=[[1],[1]]\nW=1\n",
    )
    .unwrap();
    std::fs::write(
        d.join("unstab.toml"),
        "name='p'\nsample_time=0.1\nA=[[2,0],[0,0.5]]\nB=[[0],[1]]\nW=1\n",
    )
    .unwrap();
    std::fs::write(d.join("a_file"), "x").unwrap();
    let cases: &[(&[&str], i32, &str)] = &[
        (&["design", "--alpha", "0"], 2, "--alpha: must be a finite number > 0"),
        (
            &["design", "--alpha", "-0.1"],
            2,
            "--alpha: must be a finite number > 0",
        ),
        (&["design", "--alpha", "NaN"], 2, "--alpha: must be a finite number > 0"),
        (&["design", "--alpha", "inf"], 2, "--alpha"),
        (&["design", "--alpha", "abc"], 2, "invalid value 'abc'"),
        (
            &["design", "--alpha", "0.01", "--lambda", "1"],
            2,
            "--lambda: must be in the open interval (0, 1)",
        ),
        (&["design", "--alpha", "0.01", "--lambda", "0"], 2, "--lambda"),
        (&["design"], 2, "--alpha"),
        (
            &["design", "missing.toml", "--alpha", "0.01"],
            3,
            "missing.toml: file: cannot read: no such file",
        ),
        (
            &["design", "bad.toml", "--alpha", "0.01"],
            3,
            "bad.toml: line 3, column 1: malformed TOML",
        ),
        (
            &["design", "ragged.toml", "--alpha", "0.01"],
            3,
            "ragged.toml: A: ragged rows",
        ),
        (
            &["design", "unstab.toml", "--alpha", "0.01"],
            4,
            "unstab.toml: A, B: not stabilizable",
        ),
        (
            &["design", "--alpha", "0.01", "--out", "a_file"],
            8,
            "exists and is not a directory",
        ),
    ];
    for (args, code, want) in cases {
        let o = run_in(d, args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("ngdctl: error: "), "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert!(!d.join("out").exists(), "{args:?} wrote output");
    }
}

/// From n = 16 on, the text report of a full-formulation design suggests the reduced one
/// (docs/benchmarks.md: 4–5× faster there); never for small plants or when already reduced.
#[test]
fn large_full_designs_suggest_the_reduced_formulation() {
    let dir = tempfile::tempdir().unwrap();
    let n16 = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/problems/ngd_random_n16.toml");
    let n16 = n16.to_str().unwrap();
    let hint = "hint: --formulation reduced";
    for (args, want) in [
        (vec!["design", n16, "--alpha", "0.01", "--out", "a"], true),
        (
            vec![
                "design",
                n16,
                "--alpha",
                "0.01",
                "--out",
                "b",
                "--formulation",
                "reduced",
            ],
            false,
        ),
        (vec!["design", "--alpha", "0.018", "--out", "c"], false),
    ] {
        let o = run_in(dir.path(), &args);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{args:?}: {err}");
        assert_eq!(out.contains(hint), want, "{args:?}: {out}");
        assert_eq!(out.contains("about 4x faster at this size"), want, "{args:?}: {out}");
        // The hint says how little the reduced gain moves with α, in the words of the help.
        assert_eq!(out.contains(ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE), want, "{out}");
    }
    // With ngd-ipm first the hint quotes ngd-ipm's measured ratio, not Clarabel's.
    let o = run_in(
        dir.path(),
        &["design", n16, "--alpha", "0.01", "--out", "d", "--solver", "ipm"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "--solver ipm: {err}");
    assert!(out.contains("about 1.5-2.5x faster with ngd-ipm (n = 32-64)"), "{out}");
    assert!(!out.contains("4x"), "{out}");
    let (help, _) = text(&run_in(dir.path(), &["design", "--help"]));
    assert!(
        help.replace(['\n', ' '], "").contains(
            &ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE
                .trim_end_matches('.')
                .replace(' ', "")
        ),
        "{help}"
    );
    for doc in ["README.md", "docs/cli.md"] {
        let t = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(doc)).unwrap();
        assert!(
            t.replace('\n', " ").contains(ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE),
            "{doc}"
        );
    }
}

/// When no solver point certifies (the bundled plant at λ = 0.4: Clarabel fails in every
/// configuration), the design comes from the pole-placement construction and says so: no
/// solver, the method and its non-negative poles, never "Clarabel". (Before: summary.json
/// said "name": "Clarabel", "status": "Constructed".)
#[test]
fn a_constructed_design_is_reported_as_its_own_method() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["design", "--alpha", "0.018", "--lambda", "0.4", "--out", "c"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("method: pole placement at poles") && out.contains("(no solver"),
        "{out}"
    );
    assert!(!out.contains("solver: Clarabel"), "{out}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("c/summary.json")).unwrap()).unwrap();
    let solver = &s["solver"];
    assert_eq!(solver["name"], "none", "{solver}");
    assert_eq!(solver["method"], "pole placement");
    assert_eq!(solver["status"], "Constructed");
    let poles: Vec<f64> = solver["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_f64().unwrap())
        .collect();
    assert_eq!(poles.len(), 4);
    assert!(poles.iter().all(|&p| (0.0..0.4f64.sqrt()).contains(&p)), "{poles:?}");
    let last = solver["attempts"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(last["settings"]["solver"], "none");
}
