//! `ngdctl sweep`, `ngdctl certify` and `design --lambda min` end to end.

use crate::common::*;

#[test]
fn sweep_of_fifty_alphas_is_certified_in_order_with_both_sensitivities() {
    let dir = tempfile::tempdir().unwrap();
    let plant = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("plants/qube_servo2.toml");
    let o = run_in(
        dir.path(),
        &["sweep", plant.to_str().unwrap(), "--alpha", "0.005:0.05:50"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("50 of 50 certified"), "{out}");
    let folder = dir.path().join("out/qube_servo2/sweep");
    let mut r = csv::Reader::from_path(folder.join("sweep.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 50);
    let alphas: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert!(alphas.windows(2).all(|w| w[0] < w[1]));
    assert!((alphas[0] - 0.005).abs() < 1e-15 && (alphas[49] - 0.05).abs() < 1e-15);
    for row in &rows {
        assert_eq!(&row[1], "certified");
        let rho: f64 = row[2].parse().unwrap();
        let margin: f64 = row[5].parse().unwrap();
        let bound: f64 = row[4].parse().unwrap();
        let alpha: f64 = row[0].parse().unwrap();
        assert!(rho <= 0.99f64.sqrt());
        assert!(margin < 1.0 && (margin - alpha / bound).abs() <= 1e-12 * margin.max(1.0));
    }
    // eigenvalues.csv: 4 per α; paper sensitivity = −2μ; the finite difference is the
    // central difference of the neighbouring rows' eigenvalues.
    let mut r = csv::Reader::from_path(folder.join("eigenvalues.csv")).unwrap();
    let e: Vec<Vec<f64>> = r
        .records()
        .map(|x| x.unwrap().iter().map(|v| v.parse().unwrap_or(f64::NAN)).collect())
        .collect();
    assert_eq!(e.len(), 200);
    for row in &e {
        assert_eq!(row[3], 0.0, "NGD spectra are real");
        assert!((row[6] + 2.0 * row[5]).abs() <= 1e-15 * row[5].abs().max(1.0));
        assert!(
            (row[2] - (1.0 - 2.0 * row[0] * row[5])).abs() <= 1e-8,
            "identity at alpha {}",
            row[0]
        );
    }
    let at = |j: usize, i: usize| e[j * 4 + i][2];
    for j in 1..49 {
        for i in 0..4 {
            let fd = (at(j + 1, i) - at(j - 1, i)) / (alphas[j + 1] - alphas[j - 1]);
            assert!((e[j * 4 + i][7] - fd).abs() <= 1e-9 * fd.abs().max(1.0));
        }
    }
}

#[test]
fn sweep_reports_bad_grids_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["sweep", "--alpha", "0.01:0.02:x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).1.contains("COUNT must be a whole number"));
    assert!(!dir.path().join("out").exists());
    let o = run_in(
        dir.path(),
        &["sweep", "--alpha-log", "1e-3:1e-1:3", "--format", "json", "--out", "s"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["points"], 3);
    assert!((v["rows"][1]["alpha"].as_f64().unwrap() - 1e-2).abs() <= 1e-15);
}

#[test]
fn certify_accepts_an_ngd_gain_at_another_alpha_and_rejects_complex_lqr() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(run_in(d, &["design", "--alpha", "0.01", "--quiet"]).status.success());
    let o = run_in(
        d,
        &[
            "certify",
            "--gain",
            "out/qube_servo2/ngd-alpha-0.01/gain.csv",
            "--alpha",
            "0.5",
            "--out",
            "c",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("IS representable"), "{out}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("c/summary.json")).unwrap()).unwrap();
    assert_eq!(s["certificate"]["passed"], true);
    assert_eq!(s["alpha"], 0.5);

    assert!(run_in(d, &["lqr", "--lqr", "Q=I,R=1", "--quiet"]).status.success());
    let o = run_in(
        d,
        &[
            "certify",
            "--gain",
            "out/qube_servo2/lqr-q1i-r1/gain.csv",
            "--alpha",
            "0.018",
            "--out",
            "c2",
        ],
    );
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(9), "{err}");
    assert!(err.contains("complex eigenvalues"), "{err}");
    assert_eq!(err.lines().count(), 1);
    assert!(!d.join("c2").exists());

    // A MATLAB-sign gain file without a header: the negated NGD gain.
    let (_, k) = read_csv_matrix(&d.join("out/qube_servo2/ngd-alpha-0.01/gain.csv"));
    let neg: Vec<String> = k.iter().map(|x| (-x).to_string()).collect();
    std::fs::write(d.join("k_matlab.csv"), neg.join(",") + "\n").unwrap();
    let o = run_in(
        d,
        &[
            "certify",
            "--gain",
            "k_matlab.csv",
            "--gain-sign",
            "minus",
            "--alpha",
            "0.01",
            "--quiet",
            "--out",
            "c3",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let o = run_in(
        d,
        &[
            "certify",
            "--gain",
            "k_matlab.csv",
            "--alpha",
            "0.01",
            "--quiet",
            "--out",
            "c4",
        ],
    );
    // Exit 9 exactly: not representable. (assert_ne!(code, Some(0)) also passed on a panic.)
    assert_eq!(
        o.status.code(),
        Some(9),
        "the un-negated MATLAB gain destabilises the plant: {}",
        text(&o).1
    );

    std::fs::write(d.join("bad.csv"), "theta,delta,theta_dot,delta_dot\n1,2,x,4\n").unwrap();
    let o = run_in(d, &["certify", "--gain", "bad.csv", "--alpha", "0.01"]);
    assert_eq!(o.status.code(), Some(3));
    assert!(
        text(&o).1.contains("bad.csv: row 2, column 3: expected a number"),
        "{}",
        text(&o).1
    );
}

#[test]
fn design_lambda_min_returns_a_certified_bracketed_design() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "design", "--alpha", "0.018", "--lambda", "min", "--format", "json", "--out", "m",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let lambda = v["lambda"].as_f64().unwrap();
    let b = &v["lambda_min_bisection"];
    let (lo, hi) = (
        b["bisection_lower"].as_f64().unwrap(),
        b["bisection_upper"].as_f64().unwrap(),
    );
    assert!(hi - lo <= 1e-6 && lambda < 0.99, "({lo}, {hi}], {lambda}");
    // The reported λ: at most the bisection's end rounded up to the digits its 1e-6
    // bracket supports, and ρ(A+BK) ≤ √λ for the written gain.
    let digits = b["digits"].as_u64().unwrap() as usize;
    assert!(lambda <= ngdctl::ngd::round_up(hi, digits), "{lambda} vs {hi}");
    assert!(v["certificate"]["spectral_radius"].as_f64().unwrap() <= lambda.sqrt());
    let o = run_in(dir.path(), &["design", "--alpha", "0.018", "--lambda", "fast"]);
    assert_eq!(o.status.code(), Some(2));
}

/// Text content of every `<text>` element of an SVG file (which must parse as XML).
fn svg_texts(path: &std::path::Path) -> Vec<String> {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc = roxmltree::Document::parse(&s).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").to_string())
        .collect()
}

#[test]
fn plot_writes_the_figures_of_each_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run_in(d, &["compare", "--plot", "--quiet", "--steps", "100", "--out", "c"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let labels = [
        "ngd-alpha-0.01",
        "ngd-alpha-0.018",
        "ngd-alpha-0.025",
        "lqr-q0.001i-r100",
        "lqr-q1i-r1",
        "lqr-q5000i-r0.001",
    ];
    for (file, want) in [
        ("trajectories_ngd.svg", &labels[..3]),
        ("trajectories_lqr.svg", &labels[3..]),
        ("trajectories_all.svg", &labels[..]),
    ] {
        let texts = svg_texts(&d.join("c").join(file));
        for l in want {
            assert_eq!(texts.iter().filter(|t| t == l).count(), 1, "{file}: legend entry {l}");
        }
        assert_eq!(
            texts.iter().filter(|t| labels.contains(&t.as_str())).count(),
            want.len(),
            "{file}"
        );
        assert!(
            texts.iter().any(|t| t == "delta (rad)") && texts.iter().any(|t| t == "u (V)"),
            "{file}: axis labels"
        );
    }
    let o = run_in(
        d,
        &[
            "design",
            "--alpha",
            "0.018",
            "--plot",
            "--plot-size",
            "500x800",
            "--quiet",
            "--out",
            "g",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    for f in ["trajectory.svg", "eigenvalues.svg"] {
        let s = std::fs::read_to_string(d.join("g").join(f)).unwrap();
        assert!(roxmltree::Document::parse(&s).is_ok(), "{f}");
    }
    assert!(std::fs::read_to_string(d.join("g/trajectory.svg"))
        .unwrap()
        .contains("width=\"500\""));
    let o = run_in(
        d,
        &["sweep", "--alpha", "0.01:0.03:5", "--plot", "--quiet", "--out", "s"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(!svg_texts(&d.join("s/sweep.svg")).is_empty());
    let o = run_in(d, &["design", "--alpha", "0.018", "--plot-size", "10x10", "--plot"]);
    assert_eq!(o.status.code(), Some(2));
}

/// At λ = 0.5 on the bundled plant Clarabel certifies some α and not others, so the sweep
/// mixes solver points and constructed ones. The `method` column says which, a constructed
/// gain does not depend on α (its eigenvalues are the same at every such α, so its finite
/// differences are 0), and Corollary 1's finite differences are taken only between
/// neighbours of the same method: a point whose neighbours are all of the other method has
/// none. (Before: no method column, and differences were taken across the switch.)
#[test]
fn finite_differences_only_between_points_of_the_same_method() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "sweep",
        "--alpha",
        "0.005:0.05:10",
        "--lambda",
        "0.2",
        "--out",
        "s",
        "--quiet",
    ];
    let o = run_in(dir.path(), &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |f: &str| -> Vec<Vec<String>> {
        let t = std::fs::read_to_string(dir.path().join("s").join(f)).unwrap();
        let mut r = csv::Reader::from_reader(t.as_bytes());
        r.records()
            .map(|x| x.unwrap().iter().map(String::from).collect())
            .collect()
    };
    let rows = read("sweep.csv");
    let methods: Vec<String> = rows.iter().map(|r| r[12].clone()).collect();
    assert!(
        methods.iter().any(|m| m != "constructive") && methods.iter().any(|m| m == "constructive"),
        "the test needs both kinds: {methods:?}"
    );
    let eig = read("eigenvalues.csv");
    let n = eig.len() / rows.len();
    for (j, m) in methods.iter().enumerate() {
        let same = |k: Option<usize>| k.and_then(|k| methods.get(k)).is_some_and(|x| x == m);
        let has_neighbour = same(j.checked_sub(1)) || same(Some(j + 1));
        for i in 0..n {
            let fd = &eig[j * n + i][7];
            assert_eq!(
                !fd.is_empty(),
                has_neighbour,
                "alpha row {j} ({m}), index {i}: {fd:?} {methods:?}"
            );
            if m == "constructive" && has_neighbour {
                assert_eq!(fd.parse::<f64>().unwrap(), 0.0, "row {j}, index {i}");
            }
        }
    }
    let constructed: Vec<&Vec<String>> = (0..rows.len())
        .filter(|&j| methods[j] == "constructive")
        .map(|j| &eig[j * n])
        .collect();
    assert!(constructed.windows(2).all(|w| w[0][2] == w[1][2]), "{constructed:?}");
}
