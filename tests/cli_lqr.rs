//! `ngdctl lqr` and `ngdctl compare` end to end: files, formats, numbers checked against
//! the fixtures or recomputed here from the written files, exit codes, no partial output.

use crate::common::*;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::path::Path;

const LQR_FILES: [&str; 6] = [
    "closed_loop_eigenvalues.csv",
    "gain.csv",
    "p.csv",
    "stationary_covariance.csv",
    "summary.json",
    "trajectory.csv",
];

const PAPER_FOLDERS: [&str; 6] = [
    "lqr-q0.001i-r100",
    "lqr-q1i-r1",
    "lqr-q5000i-r0.001",
    "ngd-alpha-0.01",
    "ngd-alpha-0.018",
    "ngd-alpha-0.025",
];

fn json_file(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The fixture case (scipy P, K in our sign) of the given name.
fn dare_case(name: &str) -> (DMatrix<f64>, DMatrix<f64>) {
    let f = fixture("dare.json");
    let c = case(&f, |c| c["name"] == name);
    (mat(&c["P"]), mat(&c["K"]))
}

/// Files of `dir` directly below it, and its sub-folders with their files.
fn folder_files(dir: &Path, sub: &str) -> Vec<String> {
    tree(&dir.join(sub))
}

#[test]
fn lqr_writes_every_file_and_matches_the_oracle() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["lqr", "--lqr", "Q=I,R=1"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.is_empty(), "{err}");
    assert!(out.contains("u = K x"), "{out}");
    assert!(
        out.contains("DARE (doubling):") && out.contains("relative residual"),
        "{out}"
    );
    let folder = dir.path().join("out/qube_servo2/lqr-q1i-r1");
    assert_eq!(tree(&folder), LQR_FILES);

    let (p_ref, k_ref) = dare_case("qube_q1_r1");
    let (header, k) = read_csv_matrix(&folder.join("gain.csv"));
    assert_eq!(header, ["theta", "delta", "theta_dot", "delta_dot"]);
    assert!(rel(&k, &k_ref) <= 1e-9, "K differs by {:e}", rel(&k, &k_ref));
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    assert!(rel(&p, &p_ref) <= 1e-9, "P differs by {:e}", rel(&p, &p_ref));

    // Σ∞ solves the Lyapunov equation of the written closed loop.
    let plant = ngdctl::plant::load(None).unwrap();
    let acl = &plant.a + &plant.b * &k;
    let (_, s_inf) = read_csv_matrix(&folder.join("stationary_covariance.csv"));
    let resid = &acl * &s_inf * acl.transpose() + &plant.w - &s_inf;
    assert!(resid.norm() <= 1e-12 * s_inf.norm());

    // Eigenvalues: moduli descending, the largest is ρ(A + BK).
    let (eh, eig) = read_csv_matrix(&folder.join("closed_loop_eigenvalues.csv"));
    assert_eq!(eh, ["re", "im", "abs"]);
    let rho = ngdctl::linalg::spectral_radius(&acl).unwrap();
    assert!((eig[(0, 2)] - rho).abs() <= 1e-12);

    let s = json_file(&folder.join("summary.json"));
    assert_eq!(s["command"], "lqr");
    assert_eq!(s["status"], "converged");
    assert_eq!(s["dare"]["method"], "doubling");
    assert!(s["dare"]["passes"].as_u64().unwrap() >= 1);
    assert!(s["dare"]["newton_steps"].as_u64().is_some());
    assert!(s["dare"]["residual"].as_f64().unwrap() <= 1e-12);
    assert!(s["dare"]["residual_before_newton"].as_f64().unwrap() >= s["dare"]["residual"].as_f64().unwrap());
    assert_eq!(mat(&s["weights"]["Q"]), DMatrix::identity(4, 4));
    assert_eq!(mat(&s["weights"]["R"]), DMatrix::identity(1, 1));
    assert_eq!(s["weights"]["label"], "q1i-r1");
    assert_eq!(s["files"].as_array().unwrap().len(), 6);

    // Trajectory: 501 rows from x0, x[k+1] = (A+BK) x[k], u = K x.
    let (th, rows) = read_csv_matrix(&folder.join("trajectory.csv"));
    assert_eq!(th, ["k", "t", "theta", "delta", "theta_dot", "delta_dot", "u"]);
    assert_eq!(rows.nrows(), 501);
    let x0 = DVector::from_iterator(4, rows.row(0).columns(2, 4).iter().copied());
    assert_eq!(x0.as_slice(), &[0.0, 0.1, 0.0, 0.0]);
    let x1 = &acl * &x0;
    for i in 0..4 {
        assert!((rows[(1, 2 + i)] - x1[i]).abs() <= 1e-15);
    }
    assert!((rows[(0, 6)] - (&k * &x0)[0]).abs() <= 1e-15);
}

#[test]
fn several_specs_get_one_folder_each_and_the_paper_targets() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "lqr",
            "--lqr",
            "Q=0.001I,R=100",
            "--lqr",
            "Q=5000*I,R=0.001",
            "--out",
            "r",
            "--format",
            "json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc.as_array().unwrap().len(), 2);
    let r = dir.path().join("r");
    assert_eq!(
        tree(&r),
        LQR_FILES
            .iter()
            .map(|f| format!("lqr-q0.001i-r100/{f}"))
            .chain(LQR_FILES.iter().map(|f| format!("lqr-q5000i-r0.001/{f}")))
            .collect::<Vec<_>>()
    );
    for (sub, case) in [
        ("lqr-q0.001i-r100", "qube_q0.001_r100"),
        ("lqr-q5000i-r0.001", "qube_q5000_r0.001"),
    ] {
        let s = json_file(&r.join(sub).join("summary.json"));
        let res = s["dare"]["residual"].as_f64().unwrap();
        assert!(res <= 1e-12, "{sub}: residual {res:e}");
        let (p_ref, k_ref) = dare_case(case);
        let (_, k) = read_csv_matrix(&r.join(sub).join("gain.csv"));
        let (_, p) = read_csv_matrix(&r.join(sub).join("p.csv"));
        assert!(rel(&k, &k_ref) <= 1e-9 && rel(&p, &p_ref) <= 1e-9, "{sub}");
    }
    let slow = json_file(&r.join("lqr-q0.001i-r100/summary.json"));
    assert!(slow["dare"]["passes"].as_u64().unwrap() < 40);
    assert!(slow["weights"]["Q"][0][0].as_f64().unwrap() == 0.001);
}

#[test]
fn plain_riccati_agrees_and_one_spec_with_out_uses_the_folder_itself() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "lqr",
            "--lqr",
            "Q=I,R=1",
            "--riccati",
            "plain",
            "--out",
            "p",
            "--steps",
            "10",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(o.stdout.is_empty());
    let p = dir.path().join("p");
    assert_eq!(tree(&p), LQR_FILES);
    let s = json_file(&p.join("summary.json"));
    assert_eq!(s["dare"]["method"], "plain");
    assert!(s["dare"]["passes"].as_u64().unwrap() > 100);
    let (_, k) = read_csv_matrix(&p.join("gain.csv"));
    assert!(rel(&k, &dare_case("qube_q1_r1").1) <= 1e-9);
    assert_eq!(
        std::fs::read_to_string(p.join("trajectory.csv"))
            .unwrap()
            .lines()
            .count(),
        12
    );
}

/// Column `name` of metrics.csv, for the row of `controller`.
fn cell<'a>(header: &[String], rows: &'a [Vec<String>], controller: &str, name: &str) -> &'a str {
    let j = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    &rows
        .iter()
        .find(|r| r[0] == controller)
        .unwrap_or_else(|| panic!("no row {controller}"))[j]
}

fn num(header: &[String], rows: &[Vec<String>], controller: &str, name: &str) -> f64 {
    cell(header, rows, controller, name).parse().unwrap()
}

#[test]
fn compare_writes_six_controllers_metrics_and_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["compare", "--out", "c", "--steps", "300"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    for label in PAPER_FOLDERS {
        assert!(out.contains(label), "{out}");
    }
    assert!(
        out.contains("spectral radius") && out.contains("control energy"),
        "{out}"
    );
    let c = dir.path().join("c");
    let mut want: Vec<String> = vec!["metrics.csv".into(), "summary.json".into(), "trajectories.csv".into()];
    for f in PAPER_FOLDERS {
        let files: &[&str] = if f.starts_with("ngd") { &NGD_FILES } else { &LQR_FILES };
        want.extend(files.iter().map(|x| format!("{f}/{x}")));
        assert_eq!(folder_files(&c, f), files, "{f}");
    }
    want.sort();
    assert_eq!(tree(&c), want);

    let (h, rows) = read_csv_rows(&c.join("metrics.csv"));
    assert_eq!(rows.len(), 6);
    assert_eq!(
        &h[..6],
        [
            "controller",
            "kind",
            "alpha",
            "lambda",
            "lqr_weights",
            "spectral_radius"
        ]
    );
    assert!(h.contains(&"settling_time_delta".to_string()) && h.contains(&"peak_abs_u".to_string()));
    assert_eq!(h.last().unwrap(), "stability_radius");
    // The margin columns against python-control/NumPy (tests/fixtures/margins.json): ngdctl's
    // own DARE gain for Q = I, R = 1 equals scipy's to 1e-9, so its margins agree to ~1e-8.
    let f = fixture("margins.json");
    let lqr = case(&f, |c| c["name"] == "qube_lqr_q1_r1");
    for (column, want) in [
        ("disk_margin", &lqr["loops"][0]["numpy"]["alpha"]),
        ("gain_margin_lower", &lqr["loops"][0]["numpy"]["gain_margin_lower"]),
        ("gain_margin_upper", &lqr["loops"][0]["numpy"]["gain_margin_upper"]),
        ("phase_margin_deg", &lqr["loops"][0]["numpy"]["phase_margin_deg"]),
        (
            "delay_margin_samples",
            &lqr["loops"][0]["numpy"]["delay_margin_samples"],
        ),
        ("stability_radius", &lqr["stability_radius"]["value"]),
    ] {
        let (x, want) = (num(&h, &rows, "lqr-q1i-r1", column), want.as_f64().unwrap());
        assert!((x - want).abs() <= 1e-7 * want, "{column}: {x} vs {want}");
    }
    // The text table's margin rows, 6 significant digits, column 5 = lqr-q1i-r1.
    for (row, want) in [
        ("disk margin (plant input)", &lqr["loops"][0]["numpy"]["alpha"]),
        ("phase margin [deg]", &lqr["loops"][0]["numpy"]["phase_margin_deg"]),
        ("stability radius of A+BK", &lqr["stability_radius"]["value"]),
    ] {
        let line = out
            .lines()
            .find(|l| l.starts_with(row))
            .unwrap_or_else(|| panic!("no row {row}:\n{out}"));
        let cells: Vec<&str> = line[row.len()..].split_whitespace().collect();
        assert_eq!(cells.len(), 6, "{line}");
        let (x, want): (f64, f64) = (cells[4].parse().unwrap(), want.as_f64().unwrap());
        assert!((x - want).abs() <= 5e-6 * want, "{row}: {x} vs {want}");
    }
    let kinds: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(kinds, ["ngd", "ngd", "ngd", "lqr", "lqr", "lqr"]);
    assert_eq!(cell(&h, &rows, "ngd-alpha-0.018", "alpha"), "0.018");
    assert_eq!(cell(&h, &rows, "lqr-q5000i-r0.001", "lqr_weights"), "Q=5000I,R=0.001");
    assert_eq!(cell(&h, &rows, "lqr-q1i-r1", "trace_sigma_design"), "");

    // Recompute the metrics of every controller from its own written files.
    let plant = ngdctl::plant::load(None).unwrap();
    let (th, traj) = read_csv_rows(&c.join("trajectories.csv"));
    assert_eq!(
        th,
        ["controller", "k", "t", "theta", "delta", "theta_dot", "delta_dot", "u"]
    );
    assert_eq!(traj.len(), 6 * 301);
    for f in PAPER_FOLDERS {
        let (_, k) = read_csv_matrix(&c.join(f).join("gain.csv"));
        let acl = &plant.a + &plant.b * &k;
        let rho = ngdctl::linalg::spectral_radius(&acl).unwrap();
        assert!((num(&h, &rows, f, "spectral_radius") - rho).abs() <= 1e-12, "{f}");
        let sigma = ngdctl::linalg::dlyap(&acl, &plant.w).unwrap();
        let tr = num(&h, &rows, f, "trace_sigma_inf");
        assert!((tr - sigma.trace()).abs() <= 1e-10 * tr, "{f}");
        // E[x'x + u'u] = tr((I + K'K)Σ∞), and its ratio to LQR's tr(PW) for Q = I, R = I
        // (0.8054529089004975, SciPy's DARE in tests/fixtures/objectives.json).
        let stationary = (sigma.clone() + k.transpose() * &k * &sigma).trace();
        let got = num(&h, &rows, f, "stationary_cost");
        assert!(
            (got - stationary).abs() <= 1e-10 * stationary,
            "{f}: {got} vs {stationary}"
        );
        let price = num(&h, &rows, f, "price_vs_lqr");
        assert!(
            (price - stationary / 0.8054529089004975).abs() <= 1e-9 * price,
            "{f}: {price}"
        );
        assert!(
            price >= 1.0 - 1e-12,
            "{f}: LQR is the best linear state feedback, price {price}"
        );
        // The poles, largest modulus first, as Python's complex() reads them.
        let mut want = ngdctl::linalg::eigenvalues(&acl).unwrap();
        want.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
        let poles = cell(&h, &rows, f, "closed_loop_poles");
        let got: Vec<f64> = poles.split(";").map(num_complex_abs).collect();
        assert_eq!(got.len(), 4, "{f}: {poles}");
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w.norm()).abs() <= 1e-12, "{f}: {poles}");
        }
        // Σ‖u‖², Σ xᵀx + uᵀu (default cost Q = I, R = I) and peaks from trajectories.csv.
        let mine: Vec<Vec<f64>> = traj
            .iter()
            .filter(|r| r[0] == f)
            .map(|r| r[3..].iter().map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(mine.len(), 301);
        let energy: f64 = mine.iter().map(|r| r[4] * r[4]).sum();
        let cost: f64 = mine.iter().map(|r| r.iter().map(|x| x * x).sum::<f64>()).sum();
        let peak_u = mine.iter().map(|r| r[4].abs()).fold(0.0, f64::max);
        let peak_theta = mine.iter().map(|r| r[0].abs()).fold(0.0, f64::max);
        assert!(
            (num(&h, &rows, f, "control_energy") - energy).abs() <= 1e-12 * energy,
            "{f}"
        );
        assert!(
            (num(&h, &rows, f, "quadratic_cost") - cost).abs() <= 1e-12 * cost,
            "{f}"
        );
        assert_eq!(num(&h, &rows, f, "peak_abs_u"), peak_u, "{f}");
        assert_eq!(num(&h, &rows, f, "peak_abs_theta"), peak_theta, "{f}");
        // 2 % settling time of delta: the first k after which |δ| ≤ 0.02 max |δ|.
        let d: Vec<f64> = mine.iter().map(|r| r[1].abs()).collect();
        let band = 0.02 * d.iter().copied().fold(0.0, f64::max);
        let ks = (0..d.len()).find(|&k| d[k..].iter().all(|&x| x <= band));
        let got = cell(&h, &rows, f, "settling_time_delta");
        match ks {
            Some(k) => assert!(
                (got.parse::<f64>().unwrap() - k as f64 * 0.01).abs() < 1e-12,
                "{f}: {got}"
            ),
            None => assert_eq!(got, "inf", "{f}"),
        }
        // The trajectory in trajectories.csv is the controller's trajectory.csv.
        let (_, own) = read_csv_matrix(&c.join(f).join("trajectory.csv"));
        assert_eq!(own.nrows(), 301);
        assert_eq!(own[(300, 6)], mine[300][4]);
    }
    // NGD: trace of the design Σ from sigma.csv.
    let (_, sigma) = read_csv_matrix(&c.join("ngd-alpha-0.01/sigma.csv"));
    assert!((num(&h, &rows, "ngd-alpha-0.01", "trace_sigma_design") - sigma.trace()).abs() <= 1e-12 * sigma.trace());
    let s = json_file(&c.join("summary.json"));
    assert_eq!(s["command"], "compare");
    assert_eq!(s["controllers"].as_array().unwrap().len(), 6);
    assert_eq!(s["cost"]["spec"], "Q=I,R=I");
    assert!(s["noise"].is_null());
    assert_eq!(json_file(&c.join("ngd-alpha-0.01/summary.json"))["command"], "compare");
}

#[test]
fn compare_with_one_lqr_works_as_typed() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["compare", "--lqr", "Q=I,R=1"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let c = dir.path().join("out/qube_servo2/compare");
    let subs: Vec<String> = std::fs::read_dir(&c)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().into_string().unwrap())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(
        subs,
        ["lqr-q1i-r1", "ngd-alpha-0.01", "ngd-alpha-0.018", "ngd-alpha-0.025"]
    );
    let (_, rows) = read_csv_rows(&c.join("metrics.csv"));
    assert_eq!(rows.len(), 4);
    assert_eq!(
        std::fs::read_to_string(c.join("trajectories.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 4 * 501
    );
}

#[test]
fn compare_cost_weights_and_alpha_list() {
    // With the cost equal to the LQR weights, the cost over a long horizon is x0ᵀ P x0.
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "compare", "--alpha", "0.02", "--lqr", "Q=I,R=1", "--cost", "Q=I,R=1", "--steps", "5000", "--out", "c",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let c = dir.path().join("c");
    let (h, rows) = read_csv_rows(&c.join("metrics.csv"));
    assert_eq!(
        rows.iter().map(|r| r[0].as_str()).collect::<Vec<_>>(),
        ["ngd-alpha-0.02", "lqr-q1i-r1"]
    );
    let (p, _) = dare_case("qube_q1_r1");
    let x0 = DVector::from_column_slice(&[0.0, 0.1, 0.0, 0.0]);
    let j = (x0.transpose() * &p * &x0)[0];
    let got = num(&h, &rows, "lqr-q1i-r1", "quadratic_cost");
    assert!((got - j).abs() <= 1e-9 * j, "{got} vs x0'Px0 = {j}");
    // LQR is optimal for its own cost: NGD's cost is not lower.
    assert!(num(&h, &rows, "ngd-alpha-0.02", "quadratic_cost") >= got);
    // A different cost changes only the cost column.
    let o = run_in(
        dir.path(),
        &[
            "compare",
            "--alpha",
            "0.02",
            "--lqr",
            "Q=I,R=1",
            "--cost",
            "Q=diag(0,1,0,0),R=1,N=[[0],[0.5],[0],[0]]",
            "--steps",
            "5000",
            "--out",
            "d",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    // The cost with a cross term: Σ d² + 2·0.5·d·u + u².
    let (h3, rows3) = read_csv_rows(&dir.path().join("d/metrics.csv"));
    let (_, traj) = read_csv_rows(&dir.path().join("d/trajectories.csv"));
    let want: f64 = traj
        .iter()
        .filter(|r| r[0] == "lqr-q1i-r1")
        .map(|r| {
            let (d, u): (f64, f64) = (r[4].parse().unwrap(), r[7].parse().unwrap());
            d * d + d * u + u * u
        })
        .sum();
    let got = num(&h3, &rows3, "lqr-q1i-r1", "quadratic_cost");
    assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
    let s = json_file(&dir.path().join("d/summary.json"));
    assert_eq!(
        mat(&s["cost"]["N"]),
        DMatrix::from_column_slice(4, 1, &[0.0, 0.5, 0.0, 0.0])
    );
    let o = run_in(
        dir.path(),
        &[
            "compare",
            "--alpha",
            "0.02",
            "--lqr",
            "Q=I,R=1",
            "--cost",
            "Q=diag(0,1,0,0),R=1e-9",
            "--steps",
            "5000",
            "--out",
            "d",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let (h2, rows2) = read_csv_rows(&dir.path().join("d/metrics.csv"));
    let (_, traj) = read_csv_rows(&dir.path().join("d/trajectories.csv"));
    let want: f64 = traj
        .iter()
        .filter(|r| r[0] == "lqr-q1i-r1")
        .map(|r| {
            let (d, u): (f64, f64) = (r[4].parse().unwrap(), r[7].parse().unwrap());
            d * d + 1e-9 * u * u
        })
        .sum();
    let got = num(&h2, &rows2, "lqr-q1i-r1", "quadratic_cost");
    assert!((got - want).abs() <= 1e-12 * want);
    assert_eq!(
        num(&h2, &rows2, "lqr-q1i-r1", "control_energy"),
        num(&h, &rows, "lqr-q1i-r1", "control_energy")
    );
}

#[test]
fn noise_runs_are_reproducible_and_close_to_sigma_inf() {
    let dir = tempfile::tempdir().unwrap();
    // Scalar plant a = 0.5, b = 1, W = 1: every controller's closed loop is fast, so the
    // window k = 1000..=2000 is stationary and trace_cov_expected = trace Σ∞ to 1e-12.
    std::fs::write(
        dir.path().join("s.toml"),
        "name='s'\nsample_time=0.1\nA=[[0.5]]\nB=[[1]]\nW=1\nx0=[1]\n",
    )
    .unwrap();
    let args = [
        "compare", "s.toml", "--alpha", "0.1", "--lqr", "Q=I,R=1", "--noise", "--seed", "11", "--runs", "20",
        "--steps", "2000",
    ];
    let run = |out: &str| {
        let mut a = args.to_vec();
        a.extend(["--out", out, "-q"]);
        let o = run_in(dir.path(), &a);
        assert!(o.status.success(), "{}", text(&o).1);
        std::fs::read(dir.path().join(out).join("metrics.csv")).unwrap()
    };
    let (m1, m2) = (run("n1"), run("n2"));
    assert_eq!(m1, m2, "the same seed must give bit-identical metrics.csv");
    let (h, rows) = read_csv_rows(&dir.path().join("n1/metrics.csv"));
    for col in ["trace_cov_empirical", "trace_cov_expected", "noise_seed", "noise_runs"] {
        assert!(h.contains(&col.to_string()), "{col} missing from {h:?}");
    }
    for f in ["ngd-alpha-0.1", "lqr-q1i-r1"] {
        let a_cl = num(&h, &rows, f, "spectral_radius");
        let s_inf = num(&h, &rows, f, "trace_sigma_inf");
        assert!((s_inf - 1.0 / (1.0 - a_cl * a_cl)).abs() <= 1e-12 * s_inf, "{f}");
        assert!((num(&h, &rows, f, "trace_cov_expected") - s_inf).abs() <= 1e-12 * s_inf);
        // Standard error of the pooled second moment of an AR(1) with pole a over R·L
        // samples: Σ∞·√(2(1 + a²)/((1 − a²)·R·L)); allow 4 of them.
        let se = s_inf * (2.0 * (1.0 + a_cl * a_cl) / ((1.0 - a_cl * a_cl) * 20.0 * 1001.0)).sqrt();
        let emp = num(&h, &rows, f, "trace_cov_empirical");
        assert!(
            (emp - s_inf).abs() <= 4.0 * se,
            "{f}: empirical {emp} vs {s_inf} (se {se})"
        );
        assert_eq!(cell(&h, &rows, f, "noise_seed"), "11");
    }
    // Another seed gives other numbers.
    let mut a = args.to_vec();
    a[8] = "12";
    a.extend(["--out", "n3", "-q"]);
    assert!(run_in(dir.path(), &a).status.success());
    assert_ne!(std::fs::read(dir.path().join("n3/metrics.csv")).unwrap(), m1);
}

/// Each bad spec or option: exit code, a one-line message pointing at the token, no files.
#[test]
fn bad_specs_and_options_fail_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a_file"), "x").unwrap();
    std::fs::write(d.join("nan.csv"), "1,nan\nnan,1\n").unwrap();
    let cases: &[(&[&str], i32, &str)] = &[
        (
            &["lqr", "--lqr", "Q=I,R=abc"],
            2,
            "--lqr \"Q=I,R=abc\": R: expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"abc\" at column 7",
        ),
        (
            &["lqr", "--lqr", "S=1"],
            2,
            "--lqr \"S=1\": unknown key \"S\" at column 1 (expected Q, R, N or Qi)",
        ),
        (&["lqr", "--lqr", "Q=I,Q=2I"], 2, "Q: given twice (columns 1 and 5)"),
        (&["lqr", "--lqr", "Q="], 2, "Q: empty value at column 3"),
        (
            &["lqr", "--lqr", "Q=-1"],
            2,
            "Q: s·I and diag entries must be ≥ 0, found -1 at column 3",
        ),
        (
            &["lqr", "--lqr", "R=-1"],
            2,
            "R: s·I and diag entries must be ≥ 0, found -1 at column 3",
        ),
        (
            &["lqr", "--lqr", "Q=[[1,2,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"],
            2,
            "Q is not symmetric",
        ),
        (
            &["lqr", "--lqr", "Q=[[1,2,0,0],[2,1,0,0],[0,0,1,0],[0,0,0,1]]"],
            2,
            "Q is not positive semidefinite",
        ),
        (
            &["lqr", "--lqr", "N=[[2],[0],[0],[0]]"],
            2,
            "the joint weight [[Q, N], [Nᵀ, R]] is not positive semidefinite",
        ),
        (&["lqr", "--lqr", "Q=[[1,0],[0,1]]"], 2, "Q is 2x2, expected 4x4"),
        (&["lqr", "--lqr", "N=[[1,0,0,0]]"], 2, "N is 1x4, expected 4x1"),
        (&["lqr", "--lqr", "Q=[[1,nan]]"], 2, "Q: expected a number in a matrix row"),
        (&["lqr", "--lqr", "Q=@nan.csv"], 2, "Q: nan.csv: line 1, column 2: NaN is not finite"),
        (&["lqr", "--lqr", "Q=@missing.csv"], 2, "Q: missing.csv: cannot read: no such file"),
        (&["lqr", "--lqr", "fast"], 2, "<bundled qube_servo2> has no [lqr.fast] table (it has none)"),
        (
            &["lqr", "--lqr", "Q=diag(1,2"],
            2,
            "Q: unexpected \"\" at column 11 after a diag entry",
        ),
        (
            &["lqr", "--lqr", "Q=2I3"],
            2,
            "Q: unexpected \"I3\" at column 4 after the number",
        ),
        (&["lqr", "--lqr", ""], 2, "empty weight spec"),
        (
            &["lqr", "--lqr", "Q=diag(1,2)"],
            2,
            "Q: diag has 2 entries, expected 4 (the plant has n = 4 states)",
        ),
        (
            &["lqr", "--lqr", "R=diag(1,2)"],
            2,
            "R: diag has 2 entries, expected 1 (the plant has m = 1 inputs)",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--lqr", "Q=1I,R=1"],
            2,
            "the same weights as an earlier --lqr",
        ),
        (
            &["lqr", "--lqr", "Q=diag(0,1,1,1)"],
            5,
            "Q does not observe the unit-circle mode at 1.000000",
        ),
        (&["lqr"], 2, "--lqr"),
        (
            &["lqr", "--lqr", "Q=I", "--riccati", "qz"],
            2,
            "invalid value 'qz'",
        ),
        (
            &["lqr", "missing.toml", "--lqr", "Q=I"],
            3,
            "missing.toml: file: cannot read: no such file",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--out", "a_file"],
            8,
            "exists and is not a directory",
        ),
        (
            &["compare", "--lqr", "Q=I,R=x"],
            2,
            "--lqr \"Q=I,R=x\": R: expected a number",
        ),
        (
            &["compare", "--lqr", "Q=diag(1,1,1)"],
            2,
            "Q: diag has 3 entries, expected 4",
        ),
        (
            &["compare", "--cost", "Q=x"],
            2,
            "--cost \"Q=x\": Q: expected a number, I, s*I, diag(...), a matrix [[...]] or @FILE, found \"x\" at column 3",
        ),
        (
            &["compare", "--cost", "R=diag(1,2)"],
            2,
            "--cost \"Q=I,R=diag(1,2)\": R: diag has 2 entries, expected 1",
        ),
        (&["compare", "--alpha", "0.01,abc"], 2, "invalid value 'abc'"),
        (
            &["compare", "--alpha", "0"],
            2,
            "--alpha: must be a finite number > 0, got 0",
        ),
        (
            &["compare", "--alpha", "0.01,-1"],
            2,
            "--alpha: must be a finite number > 0, got -1",
        ),
        (&["compare", "--alpha", "0.01,0.01"], 2, "--alpha: 0.01 is given twice"),
        (
            &["compare", "--lambda", "1"],
            2,
            "--lambda: must be in the open interval (0, 1)",
        ),
        (&["compare", "--seed", "3"], 2, "--noise"),
        (&["compare", "--runs", "3"], 2, "--noise"),
        (
            &["compare", "--noise", "--runs", "0"],
            2,
            "--runs: must be between 1 and 100000, got 0",
        ),
        (&["compare", "--noise", "--steps", "0"], 2, "--noise needs --steps"),
        (&["compare", "--noise", "--seed", "-1"], 2, "invalid value '-1'"),
        // Fails after the NGD designs and the first LQR: still nothing written.
        (
            &["compare", "--lqr", "Q=I,R=1", "--lqr", "Q=diag(0,1,1,1)"],
            5,
            "Q does not observe the unit-circle mode",
        ),
        (
            &["compare", "--cost", "Q=[[1,2,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"],
            2,
            "--cost \"Q=[[1,2,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],R=I\": Q is not symmetric",
        ),
        (
            &["compare", "--lqr", "Q=I,R=1", "--out", "a_file"],
            8,
            "exists and is not a directory",
        ),
        (
            &["compare", "--lqr", "Q=I,R=1", "--out", "a_file/sub"],
            8,
            "exists and is not a directory",
        ),
    ];
    // Several specs where the second folder is taken by a file: neither folder is written.
    std::fs::create_dir(d.join("r")).unwrap();
    std::fs::write(d.join("r/lqr-q1i-r1"), "x").unwrap();
    assert_clean_failure(
        d,
        &["lqr", "--lqr", "Q=5000I,R=0.001", "--lqr", "Q=I,R=1", "--out", "r"],
        8,
        "exists and is not a directory",
    );
    assert_eq!(tree(&d.join("r")), ["lqr-q1i-r1"]);
    std::fs::remove_dir_all(d.join("r")).unwrap();
    for (args, code, want) in cases {
        assert_clean_failure(d, args, *code, want);
        assert!(!d.join("out").exists(), "{args:?} wrote output");
        assert_eq!(tree(d), ["a_file", "nan.csv"], "{args:?} wrote files");
    }
}

/// A darex.json case by name.
fn darex(name: &str) -> Value {
    case(&fixture("darex.json"), |c| c["name"] == name).clone()
}

/// A plant file with the case's A and B (W = I), plus `extra` TOML.
fn plant_file(dir: &Path, c: &Value, extra: &str) -> String {
    let m = |v: &Value| serde_json::to_string(v).unwrap();
    let text = format!(
        "name = \"p\"\nsample_time = 0.1\nA = {}\nB = {}\nW = 1\n{extra}",
        m(&c["A"]),
        m(&c["B"])
    );
    std::fs::write(dir.join("p.toml"), text).unwrap();
    "p.toml".into()
}

/// Runs `ngdctl lqr` successfully and returns the one folder it wrote and its summary.
fn lqr_folder(dir: &Path, args: &[&str]) -> (std::path::PathBuf, Value) {
    let o = run_in(dir, args);
    let (_, err) = text(&o);
    assert!(o.status.success(), "{args:?}: {err}");
    let root = dir.join("out/p");
    let mut folders: Vec<String> = tree(&root)
        .iter()
        .map(|f| f.split('/').next().unwrap().to_string())
        .collect();
    folders.dedup();
    assert_eq!(folders.len(), 1, "{folders:?}");
    let folder = root.join(&folders[0]);
    let summary = json_file(&folder.join("summary.json"));
    (folder, summary)
}

#[test]
fn full_q_matches_scipy_on_darex_1() {
    let dir = tempfile::tempdir().unwrap();
    let c = darex("scipy_case_4"); // DAREX 1: Q = [[9, 6], [6, 4]], R = 1.
    let plant = plant_file(dir.path(), &c, "");
    let (folder, s) = lqr_folder(dir.path(), &["lqr", &plant, "--lqr", "Q=[[9,6],[6,4]],R=1"]);
    let label = folder.file_name().unwrap().to_string_lossy().to_string();
    assert!(
        label.starts_with("lqr-qm") && label.ends_with("-r1") && label.len() == 17,
        "{label}"
    );
    let mut want: Vec<String> = LQR_FILES.iter().map(|s| s.to_string()).collect();
    want.extend(["q.csv".into(), "r.csv".into()]);
    want.sort();
    assert_eq!(tree(&folder), want);
    let (_, q) = read_csv_matrix(&folder.join("q.csv"));
    assert_eq!(q, mat(&c["Q"]));
    let (header, r) = read_csv_matrix(&folder.join("r.csv"));
    assert_eq!((header, r), (vec!["u1".to_string()], DMatrix::from_element(1, 1, 1.0)));
    assert_eq!(mat(&s["weights"]["Q"]), mat(&c["Q"]));
    assert_eq!(s["weights"]["spec"], "Q=[[9,6],[6,4]],R=I");
    assert_eq!(s["weights"]["origin"], "inline");
    assert!(s["weights"]["N"].is_null());
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    assert!(
        rel(&p, &mat(&c["P_scipy"])) <= 1e-9,
        "{:e}",
        rel(&p, &mat(&c["P_scipy"]))
    );
    assert_eq!(s["dare"]["method"], "doubling");
    assert!(s["dare"]["residual"].as_f64().unwrap() <= 1e-12);
    // The same run again: the same folder (deterministic label).
    let (again, _) = lqr_folder(dir.path(), &["lqr", &plant, "--lqr", "Q=[[9,6],[6,4]],R=1"]);
    assert_eq!(again, folder);
}

#[test]
fn singular_r_is_solved_and_the_report_names_the_method() {
    let dir = tempfile::tempdir().unwrap();
    let c = darex("scipy_case_6"); // DAREX 3: Q = diag(0, 1), R = 0.
    let plant = plant_file(dir.path(), &c, "");
    let o = run_in(dir.path(), &["lqr", &plant, "--lqr", "Q=diag(0,1),R=0"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("DARE: doubling did not give the stabilizing solution"),
        "{out}"
    );
    assert!(out.contains("DARE (newton):"), "{out}");
    let folder = dir.path().join("out/p/lqr-qdiag0_1-r0");
    let s = json_file(&folder.join("summary.json"));
    assert_eq!(s["dare"]["method"], "newton");
    assert_eq!(s["dare"]["requested_method"], "doubling");
    assert!(
        s["dare"]["fallback_reason"].as_str().unwrap().contains("R is singular"),
        "{s}"
    );
    assert!(s["dare"]["residual"].as_f64().unwrap() <= 1e-13);
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    assert!(rel(&p, &mat(&c["P_scipy"])) <= 1e-9);
    // Diagonal weights: no q.csv.
    assert_eq!(tree(&folder), LQR_FILES);
}

#[test]
fn weights_from_files_with_cross_term_match_python_control() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let c = darex("qube_cross");
    let plant = plant_file(d, &c, "");
    let csv = |name: &str, v: &Value| {
        let m = mat(v);
        let rows: Vec<String> = m
            .row_iter()
            .map(|r| r.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(","))
            .collect();
        std::fs::write(d.join(name), format!("{}\n", rows.join("\n"))).unwrap();
    };
    csv("q.csv", &c["Q"]);
    csv("n.csv", &c["N"]);
    std::fs::write(d.join("r.toml"), "R = [[1.0]]\n").unwrap();
    for method in ["doubling", "plain", "newton"] {
        let (folder, s) = lqr_folder(
            d,
            &[
                "lqr",
                &plant,
                "--lqr",
                "Q=@q.csv,R=@r.toml,N=@n.csv",
                "--riccati",
                method,
            ],
        );
        assert_eq!(s["weights"]["origin"], "file");
        assert_eq!(s["weights"]["spec"], "Q=@q.csv,R=@r.toml,N=@n.csv");
        assert_eq!(mat(&s["weights"]["N"]), mat(&c["N"]));
        assert_eq!(s["dare"]["method"], method);
        // The weights are written back (R and N with the inputs as columns) and read again
        // with @file as the same matrices.
        for (file, key) in [("q.csv", "Q"), ("r.csv", "R"), ("n.csv", "N")] {
            let (header, m) = read_csv_matrix(&folder.join(file));
            assert_eq!(m, mat(&c[key]), "{file}");
            assert_eq!(header.len(), m.ncols(), "{file}");
        }
        let (_, k) = read_csv_matrix(&folder.join("gain.csv"));
        let dk = rel(&(-&k), &mat(&c["K_python"]));
        assert!(dk <= 1e-9, "{method}: −K vs python-control dlqr(A, B, Q, R, N): {dk:e}");
        std::fs::remove_dir_all(d.join("out")).unwrap();
    }
}

#[test]
fn plant_file_weights_and_the_unobserved_unstable_mode() {
    let dir = tempfile::tempdir().unwrap();
    let c = darex("unobserved_unstable_mode");
    let tables = "[lqr.blind]\nQ = [[0, 0], [0, 1]]\nR = 1\n";
    let plant = plant_file(dir.path(), &c, tables);
    let (folder, s) = lqr_folder(dir.path(), &["lqr", &plant, "--lqr", "blind"]);
    assert_eq!(folder.file_name().unwrap(), "lqr-blind");
    assert_eq!(s["weights"]["origin"], "plant");
    assert_eq!(s["dare"]["method"], "newton");
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    assert!(rel(&p, &mat(&c["P_scipy"])) <= 1e-9);
    let (_, eig) = read_csv_matrix(&folder.join("closed_loop_eigenvalues.csv"));
    let mut re: Vec<f64> = eig.column(0).iter().copied().collect();
    re.sort_by(f64::total_cmp);
    assert_eq!(format!("{:.3} {:.3}", re[0], re[1]), "0.234 0.667");
    // The same weights inline give the same numbers in their own folder.
    let o = run_in(dir.path(), &["lqr", &plant, "--lqr", "Q=diag(0,1),R=1"]);
    assert!(o.status.success());
    let (_, p2) = read_csv_matrix(&dir.path().join("out/p/lqr-qdiag0_1-r1/p.csv"));
    assert!(rel(&p2, &p) <= 1e-12);
    // A bad table is a usage error naming the table.
    let bad = plant_file(dir.path(), &c, "[lqr.bad]\nQ = [[1, 2], [0, 1]]\n");
    assert_clean_failure(
        dir.path(),
        &["lqr", &bad, "--lqr", "bad"],
        2,
        "--lqr \"bad\" ([lqr.bad] in p.toml): Q is not symmetric",
    );
}

/// A singular R (R = 0) whose Popov function vanishes on the unit circle: y = x2 − x1 of
/// A = [[0, 1], [−1, 2.5]] (poles 2, 0.5), B = [0; 1] has a transmission zero at z = 1, so
/// with Q = CᵀC the extended pencil has the (double) eigenvalue 1 and no stabilizing
/// solution exists (SciPy 1.17 returns P = Q, whose closed loop has the eigenvalue 1.0,
/// without a warning; tests/lqr_oracle.rs has the library side). Exit 5 with the reason,
/// nothing written; the zero moved to 1.1 is well posed and solved.
#[test]
fn popov_zero_on_the_unit_circle_is_exit_5_with_the_angle() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let c = serde_json::json!({"A": [[0.0, 1.0], [-1.0, 2.5]], "B": [[0.0], [1.0]]});
    let plant = plant_file(d, &c, "");
    for method in ["doubling", "newton"] {
        assert_clean_failure(
            d,
            &["lqr", &plant, "--lqr", "Q=[[1,-1],[-1,1]],R=0", "--riccati", method],
            5,
            "infeasible: --lqr \"Q=[[1,-1],[-1,1]],R=0\": no stabilizing DARE solution exists: the Popov function Φ(e^{iθ}) is singular at θ = 0.000000 rad",
        );
        assert!(!d.join("out").exists(), "{method} wrote output");
    }
    let (folder, s) = lqr_folder(d, &["lqr", &plant, "--lqr", "Q=[[1.21,-1.1],[-1.1,1]],R=0"]);
    assert_eq!(s["dare"]["method"], "newton");
    let (_, p) = read_csv_matrix(&folder.join("p.csv"));
    // SciPy 1.17: P = [[1.21, −1.1], [−1.1, 1.21]].
    let want = DMatrix::from_row_slice(2, 2, &[1.21, -1.1, -1.1, 1.21]);
    assert!(rel(&p, &want) <= 1e-9, "{:e}", rel(&p, &want));
}

/// `compare` owns its folder (issue 28, point 4): a second run with other controllers leaves
/// exactly its own controller folders beside its metrics.csv, the first run's others gone.
#[test]
fn a_second_compare_removes_the_first_runs_other_controllers() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["compare", "--u-max", "2", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let root = dir.path().join("out/qube_servo2/compare");
    assert!(root.join("lqr-q0.001i-r100/summary.json").is_file());
    std::fs::write(root.join("notes.txt"), "mine").unwrap();
    std::fs::write(root.join("lqr-q5000i-r0.001/mine.txt"), "mine").unwrap();
    let o = run_in(dir.path(), &["compare", "--lqr", "Q=I,R=1", "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let metrics = std::fs::read_to_string(root.join("metrics.csv")).unwrap();
    let listed: Vec<&str> = metrics.lines().skip(1).filter_map(|l| l.split(',').next()).collect();
    let mut results: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("summary.json").is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    results.sort();
    let mut want: Vec<String> = listed.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(results, want, "metrics.csv lists {listed:?}");
    assert_eq!(listed.len(), 4, "{listed:?}");
    // The first run's other controllers are emptied of their results (only the hidden lock
    // file stays); a file ngdctl did not write stays too.
    let visible: Vec<_> = std::fs::read_dir(root.join("lqr-q0.001i-r100"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    assert!(visible.is_empty(), "{visible:?}");
    assert!(!root.join("lqr-q5000i-r0.001/summary.json").exists());
    assert!(!root.join("lqr-q5000i-r0.001/gain.csv").exists());
    assert_eq!(
        std::fs::read_to_string(root.join("lqr-q5000i-r0.001/mine.txt")).unwrap(),
        "mine"
    );
    assert_eq!(std::fs::read_to_string(root.join("notes.txt")).unwrap(), "mine");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(root.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["folders"].as_array().unwrap().len(), 4);
}

/// The plant is read before the weight specs' @FILEs: with both plant.toml and q.csv missing
/// the error is the plant's (exit 3), for `lqr` and `compare` alike.
#[test]
fn a_missing_plant_is_reported_before_a_missing_weight_file() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["lqr", "plant.toml", "--lqr", "Q=@q.csv"][..],
        &["compare", "plant.toml", "--lqr", "Q=@q.csv"],
    ] {
        let o = run_in(dir.path(), args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{args:?}: {err}");
        assert!(err.starts_with("ngdctl: error: plant.toml: "), "{err}");
    }
}

/// |z| of a pole written as `re`, `re+imj` or `re-imj`.
fn num_complex_abs(z: &str) -> f64 {
    let z = z.trim_end_matches('j');
    let cut = z[1..]
        .find(['+', '-'])
        .map(|i| i + 1)
        .filter(|&i| !z[..i].ends_with('e'));
    match cut {
        Some(i) => {
            let (re, im): (f64, f64) = (z[..i].parse().unwrap(), z[i..].parse().unwrap());
            re.hypot(im)
        }
        None => z.parse::<f64>().unwrap().abs(),
    }
}
