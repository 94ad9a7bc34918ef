//! Input and state limits end to end (issue 16): `--u-max` / `--x-max` validation, the plant
//! file's `input_limits` / `state_limits` / multi-point `x0` errors, `design --lambda min`
//! under limits, the honest wording without them, and `compare`'s report of every
//! controller's peaks against the limits. Peaks are recomputed here from the written gains.

use crate::common::*;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::path::Path;

/// The bundled plant file without its comments and x0, to which a test appends lines.
fn bundled_without_x0() -> String {
    include_str!("../plants/qube_servo2.toml")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("x0"))
        .collect::<Vec<_>>()
        .join("\n")
}

fn write_plant(dir: &Path, name: &str, extra: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, format!("{}\n{extra}\n", bundled_without_x0())).unwrap();
    name.to_string()
}

fn summary(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// max over k ≥ 0 of |K x[k]| and of |x[k]| (per state) along x[k+1] = (A + BK) x[k] from
/// x0, simulated until ‖x‖∞ falls below 1e-13 of its start: an independent recomputation.
fn peaks(k: &DMatrix<f64>, x0: &DVector<f64>) -> (f64, Vec<f64>) {
    let plant = ngdctl::plant::load(None).unwrap();
    let acl = &plant.a + &plant.b * k;
    let (mut x, mut pu, mut px) = (x0.clone(), 0.0f64, vec![0.0f64; 4]);
    for _ in 0..2_000_000 {
        pu = pu.max((k * &x).amax());
        for (p, v) in px.iter_mut().zip(x.iter()) {
            *p = p.max(v.abs());
        }
        if x.amax() < 1e-13 * x0.amax() {
            break;
        }
        x = &acl * x;
    }
    (pu, px)
}

fn gain(v: &Value) -> DMatrix<f64> {
    mat(v)
}

#[test]
fn bad_limit_options_are_usage_errors_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (
            &["design", "--alpha", "0.018", "--u-max", "0"],
            "--u-max <LIST>': entry 1: a limit must be a number > 0 or inf",
        ),
        (
            &["design", "--alpha", "0.018", "--u-max", "-10"],
            "--u-max <LIST>': entry 1: a limit must be a number > 0",
        ),
        (&["design", "--alpha", "0.018", "--u-max", "nan"], "--u-max <LIST>'"),
        (
            &["design", "--alpha", "0.018", "--u-max", "ten"],
            "expected comma-separated numbers > 0 or inf, found \"ten\"",
        ),
        (
            &["design", "--alpha", "0.018", "--u-max", "10,10"],
            "--u-max 10,10: has 2 entries, expected 1 (or one for all) (the plant has m = 1)",
        ),
        (
            &["design", "--alpha", "0.018", "--x-max", "1,2"],
            "--x-max 1,2: has 2 entries, expected 4 (or one for all) (the plant has n = 4)",
        ),
        (
            &["sweep", "--alpha", "0.01,0.02", "--x-max", "0.5,inf,0"],
            "--x-max <LIST>': entry 3",
        ),
        (
            &["compare", "--u-max", "1,inf"],
            "--u-max 1,inf: has 2 entries, expected 1",
        ),
        (
            &["certify", "--gain", "missing.csv", "--alpha", "0.018", "--u-max", "0,"],
            "--u-max <LIST>'",
        ),
    ];
    for (args, want) in cases {
        assert_clean_failure(dir.path(), args, 2, want);
    }
    assert!(!dir.path().join("out").exists(), "{:?}", tree(dir.path()));
}

#[test]
fn plant_file_limit_errors_name_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "input_limits = [0.0]",
            "bad.toml: input_limits: entry 1: a limit must be a number > 0 or inf (unlimited), got 0",
        ),
        (
            "input_limits = [10.0, 5.0]",
            "bad.toml: input_limits: has 2 entries, expected 1",
        ),
        (
            "input_limits = 10",
            "bad.toml: input_limits: expected an array of numbers (or inf), found an integer",
        ),
        (
            "state_limits = [-1.0, inf, inf, inf]",
            "bad.toml: state_limits: entry 1: a limit must be a number > 0 or inf (unlimited), got -1",
        ),
        (
            "state_limits = [nan, inf, inf, inf]",
            "bad.toml: state_limits: entry 1: not a finite number (NaN)",
        ),
        (
            "state_limits = [1.0, inf]",
            "bad.toml: state_limits: has 2 entries, expected 4",
        ),
        (
            "x0 = [[0.0, 0.1, 0.0, 0.0], [1.0, 2.0]]",
            "bad.toml: x0: ragged rows: row 2 has 2 entries, row 1 has 4",
        ),
        ("x0 = []", "bad.toml: x0: has 0 entries, expected 4"),
    ];
    for (extra, want) in cases {
        let f = write_plant(dir.path(), "bad.toml", extra);
        for cmd in [&["design", &f, "--alpha", "0.018"][..], &["plant", "check", &f]] {
            assert_clean_failure(dir.path(), cmd, 3, want);
        }
    }
    assert!(!dir.path().join("out").exists());
}

/// `design --u-max 10 --lambda min` on the bundled plant: the smallest λ under the limit,
/// the binding limit named, a certificate whose every peak ratio is ≤ 1, and a written gain
/// whose noise-free response from x0 stays within 10 V (recomputed here). The same limit
/// from a plant file's `input_limits` gives the same result.
#[test]
fn min_lambda_under_an_input_limit_names_the_binding_limit() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "design", "--alpha", "0.018", "--u-max", "10", "--lambda", "min", "--out", "cli",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    // ρ² = 0.888903 and the lower end 0.88892 with the pure-Rust backend, 0.888962 and 0.88879
    // with OpenBLAS: the digits that both share are asked for.
    assert!(
        out.contains(
            "smallest λ found under the limits: 0.8890 (the written gain certifies at this λ, its ρ(A+BK)² = 0.8889"
        ) && out.contains("; no design found at λ = 0.888")
            && out.contains("(not a proof of infeasibility: Clarabel's relaxation of the limits found no γ ≤ 1 there"),
        "{out}"
    );
    assert!(
        out.contains("binding at the lower end (the invariant-ellipsoid bound of the limit over the x0 set, a sufficient condition, not the trajectory's own peak): input u (|u| ≤ 10 V): trajectory peak 4.50"),
        "{out}"
    );
    assert!(dir.path().join("cli").exists() && out.contains("wrote cli"), "{out}");
    assert!(out.contains("limits: |u| <= 10 V; x0 set: [0, 0.1, 0, 0]"), "{out}");
    assert!(out.contains("with noise they are not guaranteed"), "{out}");
    assert!(!out.to_lowercase().contains("smallest feasible"), "{out}");

    let s = summary(&dir.path().join("cli/summary.json"));
    let b = &s["lambda_min_bisection"];
    assert_eq!(b["kind"], "limited");
    assert_eq!(b["binding"][0], "input u (|u| ≤ 10 V)");
    let (lo, hi) = (b["lower"].as_f64().unwrap(), b["upper"].as_f64().unwrap());
    assert_eq!(hi, s["lambda"].as_f64().unwrap());
    // The bisection's bracket: 1e-4·λ, wider when λ was moved up (docs/solver.md); it
    // supports 4 significant digits, and λ is the written gain's ρ² rounded up to them.
    let width = b["tolerance"].as_f64().unwrap();
    let (b_lo, b_hi) = (
        b["bisection_lower"].as_f64().unwrap(),
        b["bisection_upper"].as_f64().unwrap(),
    );
    assert!(
        (b_hi - b_lo - width).abs() <= 1e-15 && width <= 1e-3 * b_hi,
        "({b_lo}, {b_hi}]"
    );
    assert_eq!(b["digits"], 4);
    assert_eq!(b["lower_proven"], false);
    assert!(b["lower_proof"].is_null());
    assert!(lo == b_lo && lo < hi, "lower {lo}, upper {hi}");
    let rho = s["closed_loop_eigenvalues"][0]["abs"].as_f64().unwrap_or(f64::NAN);
    assert_eq!(hi, ngdctl::ngd::round_up(rho * rho, 4), "rho^2 = {}", rho * rho);
    // The README's 0.8890 (the numerical minimum without limits is 0.030).
    assert_eq!(hi, 0.889);
    // README's K ≈ [5.28, −44.99, 2.67, −3.74] (3–4 significant digits) and ρ = 0.9428: to
    // 0.2 %, the quoted digits' rounding with room for the backend (measured: within 1e-4).
    let k: Vec<f64> = s["gain"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (got, quoted) in k.iter().zip([5.28, -44.99, 2.67, -3.74]) {
        assert!((got - quoted).abs() <= 2e-3 * quoted.abs(), "K {k:?}");
    }
    assert!((rho - 0.9428).abs() < 1e-4, "rho {rho}");
    let c = &s["certificate"]["limits"];
    assert_eq!(c["passed"], true);
    assert_eq!(c["input_limits"][0], 10.0);
    assert!(c["state_limits"].as_array().unwrap().iter().all(Value::is_null));
    for r in c["input_ratios"].as_array().unwrap().iter().filter_map(Value::as_f64) {
        assert!(r <= 1.0 + 1e-6, "ratio {r}");
    }
    for list in ["x0_checks", "input_checks", "peak_checks"] {
        assert!(
            c[list].as_array().unwrap().iter().all(|ch| ch["passed"] == true),
            "{list}"
        );
    }
    // Independently: the written gain's noise-free peak from x0 is within 10 V, and equals
    // the certificate's peak.
    let k = gain(&s["gain"]);
    let (pu, _) = peaks(&k, &DVector::from_vec(vec![0.0, 0.1, 0.0, 0.0]));
    assert!(pu <= 10.0 * (1.0 + 1e-9), "peak {pu} V");
    let cert_peak = c["peaks"]["inputs"][0].as_f64().unwrap();
    assert!((pu - cert_peak).abs() <= 1e-9 * pu, "{pu} vs {cert_peak}");
    assert!((c["input_ratios"][0].as_f64().unwrap() - pu / 10.0).abs() <= 1e-9);
    // ρ(A+BK)² ≤ λ: the contraction the certificate promises.
    let rho = s["certificate"]["spectral_radius"].as_f64().unwrap();
    assert!(rho * rho <= hi * (1.0 + 1e-9), "{rho} {hi}");

    // The same limit from the plant file.
    let f = write_plant(
        dir.path(),
        "limited.toml",
        "input_limits = [10.0]\nx0 = [0.0, 0.1, 0.0, 0.0]",
    );
    let o = run_in(
        dir.path(),
        &[
            "design", &f, "--alpha", "0.018", "--lambda", "min", "--out", "file", "--format", "json", "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let t = summary(&dir.path().join("file/summary.json"));
    assert_eq!(t["lambda_min_bisection"]["kind"], "limited");
    assert_eq!(t["lambda"], s["lambda"]);
    assert_eq!(t["gain"], s["gain"]);
}

/// Without limits `--lambda min` is only where the numerics stop: no output, help text or
/// man page calls it the smallest feasible λ, and summary.json says `numerical`.
#[test]
fn without_limits_min_lambda_is_called_numerical_and_never_smallest_feasible() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["design", "--alpha", "0.018", "--lambda", "min", "--out", "m"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("smallest λ certified numerically: ")
            && out.contains("the infimum is 0 for this plant; add --u-max or input_limits for a real minimum"),
        "{out}"
    );
    let json = std::fs::read_to_string(dir.path().join("m/summary.json")).unwrap();
    let s: Value = serde_json::from_str(&json).unwrap();
    assert_eq!(s["lambda_min_bisection"]["kind"], "numerical");
    assert_eq!(s["lambda_min_bisection"]["binding"], serde_json::json!([]));
    // Where the numerics stop, as quoted in the README (0.031 with the pure-Rust backend):
    // far below any real limit, and its lower end is labelled as no proof.
    assert!(s["lambda"].as_f64().unwrap() < 0.1, "{}", s["lambda"]);
    assert!(
        out.contains("(not a proof of infeasibility: no solve certified there, though Theorem 1 is feasible for every λ above the infimum, docs/theory.md (d))"),
        "{out}"
    );
    assert_eq!(s["lambda_min_bisection"]["lower_proven"], false);
    assert!(s["certificate"].get("limits").is_none());
    let mut everything = out + &err + &json;
    for args in [
        &["design", "--help"][..],
        &["sweep", "--help"],
        &["compare", "--help"],
        &["certify", "--help"],
        &["--help"],
        &["man"],
    ] {
        let o = run_in(dir.path(), args);
        everything += &text(&o).0;
    }
    assert!(everything.contains("--u-max") && everything.contains("--x-max"));
    for shell in ["bash", "zsh", "fish"] {
        let script = text(&run_in(dir.path(), &["completions", shell])).0;
        assert!(script.contains("u-max") && script.contains("x-max"), "{shell}");
    }
    assert!(
        !everything.to_lowercase().contains("smallest feasible"),
        "found 'smallest feasible'"
    );
}

/// `compare --u-max 2`: every controller's noise-free peak from x0 against 2 V, recomputed
/// here from its gain. The paper's LQR pairs Q=I,R=1 (peak 2.98 V) and Q=5000I,R=0.001
/// (5.02 V) violate it and are reported so; Q=0.001I,R=100 (1.45 V) and the NGD designs
/// (designed under the limit) respect it. With `--u-max 10` all six respect it.
#[test]
fn compare_reports_each_controllers_peak_against_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["compare", "--u-max", "2", "--out", "c2"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let s = summary(&dir.path().join("c2/summary.json"));
    assert_eq!(s["limits"]["input_limits"][0], 2.0);
    let x0 = DVector::from_vec(vec![0.0, 0.1, 0.0, 0.0]);
    let mut violating = Vec::new();
    for c in s["controllers"].as_array().unwrap() {
        let label = c["label"].as_str().unwrap();
        let (pu, px) = peaks(&gain(&c["gain"]), &x0);
        let l = &c["limits"];
        let ratio = l["input_ratios"][0].as_f64().unwrap();
        assert!(
            (ratio - pu / 2.0).abs() <= 1e-9 * ratio,
            "{label}: {ratio} vs {}",
            pu / 2.0
        );
        let peak_x: Vec<f64> = l["peak_abs_state"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (a, b) in peak_x.iter().zip(&px) {
            assert!((a - b).abs() <= 1e-9 * b.max(1e-300), "{label}: {a} vs {b}");
        }
        assert_eq!(
            l["violates"].as_bool().unwrap(),
            pu > 2.0 * (1.0 + 1e-6),
            "{label}: {pu}"
        );
        if c["kind"] == "ngd" {
            assert!(ratio <= 1.0 + 1e-6, "{label}: {ratio}");
        }
        if l["violates"] == true {
            violating.push(label.to_string());
            let v = l["violations"][0].as_str().unwrap();
            assert!(v.starts_with("u: ") && v.ends_with("× the limit"), "{v}");
        }
    }
    assert_eq!(violating, ["lqr-q1i-r1", "lqr-q5000i-r0.001"]);
    let q5000 = &s["controllers"][5];
    assert!((q5000["limits"]["input_ratios"][0].as_f64().unwrap() - 5.02457 / 2.0).abs() < 1e-4);
    assert!(out.contains("lqr-q5000i-r0.001 violates u: 2.5123× the limit"), "{out}");
    assert!(out.contains("lqr-q1i-r1 violates u: 1.4892× the limit"), "{out}");
    let (header, rows) = read_csv_rows(&dir.path().join("c2/metrics.csv"));
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    let flagged: Vec<&str> = rows
        .iter()
        .filter(|r| r[col("violates_limits")] == "true")
        .map(|r| r[0].as_str())
        .collect();
    assert_eq!(flagged, ["lqr-q1i-r1", "lqr-q5000i-r0.001"]);
    assert_eq!(rows[5][col("limit_violations")], "u: 2.5123× the limit");

    let o = run_in(dir.path(), &["compare", "--u-max", "10", "--out", "c10"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let s = summary(&dir.path().join("c10/summary.json"));
    for c in s["controllers"].as_array().unwrap() {
        assert_eq!(c["limits"]["violates"], false, "{}", c["label"]);
    }
    // The LQR peaks quoted in the README (1.45, 2.98, 5.02 V); they do not depend on a solver.
    for (i, want) in [(3, 1.44903), (4, 2.97841), (5, 5.02457)] {
        let got = s["controllers"][i]["limits"]["peak_abs_input"][0].as_f64().unwrap();
        assert!((got - want).abs() < 1e-5, "{i}: {got}");
    }
    assert!(text(&o).0.contains("within the limits (noise-free)"));
}

/// With `--noise`, the fraction of noisy samples outside the limits is reported per
/// controller as outside the noise-free guarantee; without limits compare has no limit
/// columns at all. Measured with |theta| <= 0.5 rad, α = 0.018, 4 runs of 500 steps: the
/// NGD design (noise-free peak 0.354 of the limit) has 0.0015 of its noisy samples outside,
/// the slow LQR Q=0.001I,R=100 (noise-free 1.174: violating) 0.50.
#[test]
fn compare_with_noise_reports_the_fraction_outside_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "compare",
            "--x-max",
            "0.5,inf,inf,inf",
            "--alpha",
            "0.018",
            "--noise",
            "--runs",
            "4",
            "--out",
            "n",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("samples outside the limits (noise)"), "{out}");
    assert!(out.contains("outside the noise-free guarantee"), "{out}");
    let s = summary(&dir.path().join("n/summary.json"));
    let c = s["controllers"].as_array().unwrap();
    let fraction = |i: usize| c[i]["limits"]["noise_fraction_outside"].as_f64().unwrap();
    assert_eq!(c[0]["label"], "ngd-alpha-0.018");
    assert_eq!(c[0]["limits"]["violates"], false);
    assert!(fraction(0) > 0.0 && fraction(0) < 0.05, "{}", fraction(0));
    assert_eq!(c[1]["label"], "lqr-q0.001i-r100");
    assert_eq!(c[1]["limits"]["violates"], true);
    assert!(fraction(1) > 0.3 && fraction(1) < 0.7, "{}", fraction(1));
    for i in 0..c.len() {
        // Samples are counted over 4 runs of 501: the fraction is a multiple of 1/2004.
        let count = fraction(i) * 2004.0;
        assert!((count - count.round()).abs() < 1e-9, "{count}");
    }
    let (header, _) = read_csv_rows(&dir.path().join("n/metrics.csv"));
    assert!(header.iter().any(|h| h == "fraction_outside_limits"));
    assert!(header.iter().any(|h| h == "limit_ratio_theta"));

    let o = run_in(dir.path(), &["compare", "--out", "plain"]);
    assert!(o.status.success());
    let (header, _) = read_csv_rows(&dir.path().join("plain/metrics.csv"));
    assert!(!header.iter().any(|h| h.contains("limit")), "{header:?}");
    assert!(summary(&dir.path().join("plain/summary.json")).get("limits").is_none());
}

/// `sweep --u-max`: per-α peak ratios beside the status; every certified point's ≤ 1.
#[test]
fn sweep_with_a_limit_reports_peak_ratios_per_alpha() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["sweep", "--alpha", "0.005,0.018,0.05", "--u-max", "10", "--out", "s"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("u/limit") && out.contains("limits: |u| <= 10 V"), "{out}");
    let (header, rows) = read_csv_rows(&dir.path().join("s/sweep.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for r in &rows {
        assert_eq!(r[col("status")], "certified");
        let u: f64 = r[col("max_input_ratio")].parse().unwrap();
        assert!(u > 0.0 && u <= 1.0 + 1e-6, "{u}");
        assert_eq!(r[col("max_state_ratio")], "");
    }
    let s = summary(&dir.path().join("s/sweep.csv").with_file_name("summary.json"));
    assert_eq!(s["limits"]["input_limits"][0], 10.0);
    assert!(s["rows"][0]["tightest"].as_str().unwrap().starts_with("input u"));
}

/// `certify --u-max`: the limit checks of the given gain; an NGD gain designed under 2 V
/// passes them at 2 V.
#[test]
fn certify_with_a_limit_reports_the_limit_checks() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &["design", "--alpha", "0.018", "--u-max", "2", "--out", "d", "-q"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let o = run_in(
        dir.path(),
        &[
            "certify",
            "--gain",
            "d/gain.csv",
            "--alpha",
            "0.018",
            "--u-max",
            "2",
            "--out",
            "c",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("IS representable") && out.contains("limits: |u| <= 2 V"),
        "{out}"
    );
    assert!(out.contains("input u (|u| ≤ 2 V)"), "{out}");
    let s = summary(&dir.path().join("c/summary.json"));
    assert_eq!(s["certificate"]["limits"]["passed"], true);
    assert!(s["certificate"]["limits"]["input_ratios"][0].as_f64().unwrap() <= 1.0 + 1e-6);
}

/// The example of docs/plant-format.md: both limits bind at the smallest λ under them, every
/// x0 point is inside, and the peaks quoted there (4.65 N, 0.3 m/s) are the written gain's,
/// recomputed here from each of the three x0 points.
#[test]
fn the_cart_example_binds_both_limits() {
    let dir = tempfile::tempdir().unwrap();
    let plant = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("plants/cart_limits.toml");
    let o = run_in(
        dir.path(),
        &[
            "design",
            plant.to_str().unwrap(),
            "--alpha",
            "0.018",
            "--lambda",
            "min",
            "--out",
            "c",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("not the trajectory's own peak): input force (|force| ≤ 5 N): trajectory peak 4.65, state velocity (|velocity| ≤ 0.5 m/s): trajectory peak 0.300"),
        "{out}"
    );
    let s = summary(&dir.path().join("c/summary.json"));
    let lambda = s["lambda"].as_f64().unwrap();
    // docs/plant-format.md's 0.97718, to the bracket's width (1e-4·λ).
    assert!((lambda - 0.97718).abs() <= 1e-4 * lambda, "{lambda}");
    assert_eq!(s["lambda_min_bisection"]["digits"], 5);
    let c = &s["certificate"]["limits"];
    assert_eq!(c["x0_checks"].as_array().unwrap().len(), 3);
    let p = ngdctl::plant::load(Some(&plant)).unwrap();
    let k = gain(&s["gain"]);
    let acl = &p.a + &p.b * &k;
    let (mut pu, mut pv) = (0.0f64, 0.0f64);
    for x0 in &p.x0 {
        let mut x = x0.clone();
        for _ in 0..100_000 {
            pu = pu.max((&k * &x).amax());
            pv = pv.max(x[1].abs());
            x = &acl * x;
        }
    }
    assert!(pu <= 5.0 * (1.0 + 1e-9) && pv <= 0.5, "{pu} {pv}");
    assert!((pu - 4.646).abs() < 0.05 && (pv - 0.3).abs() < 1e-12, "{pu} {pv}");
    assert!((c["input_ratios"][0].as_f64().unwrap() - pu / 5.0).abs() < 1e-9);

    // plant check reports the file's limits and x0 set; the bundled plant has none.
    let (out, _) = text(&run_in(dir.path(), &["plant", "check", plant.to_str().unwrap()]));
    assert!(
        out.contains("limits: |force| <= 5 N, |velocity| <= 0.5 m/s; x0 set: [0.2, 0], [-0.2, 0], [0, 0.3]"),
        "{out}"
    );
    let j: Value = serde_json::from_str(
        &text(&run_in(
            dir.path(),
            &["plant", "check", plant.to_str().unwrap(), "--format", "json"],
        ))
        .0,
    )
    .unwrap();
    assert_eq!(j["limits"]["state_limits"], serde_json::json!([null, 0.5]));
    assert_eq!(j["limits"]["x0"].as_array().unwrap().len(), 3);
    let j: Value = serde_json::from_str(&text(&run_in(dir.path(), &["plant", "check", "--format", "json"])).0).unwrap();
    assert!(j.get("limits").is_none());
}
