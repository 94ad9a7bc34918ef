//! `ngdctl plant check` and `ngdctl plant new` end to end, and a continuous-time plant
//! designed end to end. References: numpy's PBH margin, controllability rank and open-loop
//! spectral radius in tests/fixtures/dare.json, and closed forms.

use crate::common::{assert_clean_failure, case, fixture, mat, run_in, text, tree};
use nalgebra::DMatrix;
use serde_json::Value;
use std::path::Path;

fn json_of(cwd: &Path, args: &[&str]) -> Value {
    let o = run_in(cwd, args);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: not one JSON document ({e}): {out}"))
}

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p).display().to_string()
}

fn rows(m: &Value) -> String {
    serde_json::to_string(m).unwrap()
}

#[test]
fn check_reports_the_bundled_plant() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["plant", "check"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "{err}");
    for want in [
        "plant qube_servo2 (<bundled qube_servo2>): valid",
        "n = 4 states",
        "m = 1 input",
        "1.140246",
        "unstable",
        "marginal",
        "rank 4 of 4",
        "controllable (every mode passes PBH)",
        "warnings: none",
    ] {
        assert!(out.contains(want), "missing {want:?} in\n{out}");
    }
    assert!(tree(dir.path()).is_empty(), "plant check wrote files");

    let j = json_of(dir.path(), &["plant", "check", "--format", "json"]);
    assert_eq!(j["command"], "plant check");
    assert_eq!(j["valid"], true);
    assert_eq!(j["plant"]["name"], "qube_servo2");
    assert_eq!(j["plant"]["time"], "discrete");
    assert!(j["plant"]["discretisation"].is_null());
    assert_eq!(mat(&j["A"])[(2, 1)], 1.43);
    // numpy's open-loop spectral radius of the same A (dare.json, qube cases).
    let fx = fixture("dare.json");
    let qube = case(&fx, |c| c["plant"] == "qube_servo2");
    let rho = j["open_loop"]["spectral_radius"].as_f64().unwrap();
    assert!(
        (rho - qube["open_loop_spectral_radius"].as_f64().unwrap()).abs() <= 1e-12,
        "{rho}"
    );
    assert_eq!(j["open_loop"]["unstable"], 1);
    assert_eq!(j["open_loop"]["marginal"], 1);
    assert_eq!(j["controllability"]["rank"], 4);
    assert_eq!(j["controllability"]["controllable"], true);
    assert_eq!(j["noise"]["covariance_condition_number"].as_f64(), Some(1.0));
    assert_eq!(j["warnings"].as_array().unwrap().len(), 0);
}

/// The random controllable plants of dare.json (n = 2..50): the smallest PBH margin over
/// the modes and the rank of [B, AB, …] against numpy (same definitions: σ_min([A − μI, B])
/// / max(1, ‖[A B]‖₂), and numpy.linalg.matrix_rank's tolerance), and the count of modes
/// with |λ| ≥ 1.
#[test]
fn check_matches_numpy_pbh_and_rank_on_random_plants() {
    let dir = tempfile::tempdir().unwrap();
    let fx = fixture("dare.json");
    let mut n_checked = 0;
    for c in fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["plant"] == "random")
    {
        let n = c["n"].as_u64().unwrap();
        let file = dir.path().join(format!("r{n}.toml"));
        std::fs::write(
            &file,
            format!(
                "name = 'r{n}'\nsample_time = 1\nA = {}\nB = {}\nW = 1\n",
                rows(&c["A"]),
                rows(&c["B"])
            ),
        )
        .unwrap();
        let j = json_of(
            dir.path(),
            &["plant", "check", file.to_str().unwrap(), "--format", "json"],
        );
        let modes = j["open_loop"]["eigenvalues"].as_array().unwrap();
        let min_pbh = modes
            .iter()
            .map(|m| m["pbh_relative_sigma_min"].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        let want = c["pbh_min_sigma"].as_f64().unwrap();
        assert!(
            (min_pbh - want).abs() <= 1e-8 * want.max(1e-3),
            "n = {n}: PBH {min_pbh:e} vs numpy {want:e}"
        );
        assert_eq!(j["controllability"]["rank"], c["ctrb_numerical_rank"], "n = {n}");
        let not_stable = j["open_loop"]["unstable"].as_u64().unwrap() + j["open_loop"]["marginal"].as_u64().unwrap();
        assert_eq!(not_stable, c["n_unstable_open_loop"].as_u64().unwrap(), "n = {n}");
        let rho = j["open_loop"]["spectral_radius"].as_f64().unwrap();
        assert!(
            (rho - c["open_loop_spectral_radius"].as_f64().unwrap()).abs() <= 1e-10,
            "n = {n}"
        );
        n_checked += 1;
    }
    assert_eq!(n_checked, 8);
}

/// Double integrator A = [[1, T], [0, 1]], B = [T²/2, T]: C = [[T²/2, 3T²/2], [T, T]], whose
/// condition number follows from σ₁σ₂ = |det C| = T³ and σ₁² + σ₂² = ‖C‖_F².
#[test]
fn check_condition_number_of_a_double_integrator() {
    let dir = tempfile::tempdir().unwrap();
    let t: f64 = 0.1;
    std::fs::write(
        dir.path().join("di.toml"),
        format!(
            "name='di'\nsample_time={t}\nA=[[1,{t}],[0,1]]\nB=[[{}],[{t}]]\nW=1e-4\n",
            t * t / 2.0
        ),
    )
    .unwrap();
    let j = json_of(dir.path(), &["plant", "check", "di.toml", "--format", "json"]);
    let (det, f2) = (t.powi(3), (t * t / 2.0).powi(2) + (1.5 * t * t).powi(2) + 2.0 * t * t);
    let s1sq = (f2 + (f2 * f2 - 4.0 * det * det).sqrt()) / 2.0;
    let cond = s1sq / det;
    let got = j["controllability"]["condition_number"].as_f64().unwrap();
    assert!((got - cond).abs() <= 1e-10 * cond, "{got} vs {cond}");
    assert_eq!(j["open_loop"]["marginal"], 2);
    // Both modes sit at z = 1: the PBH margin is σ_min([A − I, B]) / ‖[A B]‖₂, nonzero.
    assert!(
        j["open_loop"]["eigenvalues"][0]["pbh_relative_sigma_min"]
            .as_f64()
            .unwrap()
            > 1e-4
    );
}

#[test]
fn check_of_a_continuous_plant_shows_both_models() {
    let dir = tempfile::tempdir().unwrap();
    let file = repo("plants/qube_servo2_continuous.toml");
    let j = json_of(dir.path(), &["plant", "check", &file, "--format", "json"]);
    assert_eq!(j["plant"]["time"], "continuous");
    let d = &j["plant"]["discretisation"];
    assert_eq!(d["method"], "zoh");
    assert_eq!(d["noise_method"], "van_loan");
    assert_eq!(mat(&d["A"]), mat(&j["A"]));
    // The continuous eigenvalues map onto the discrete ones by z = e^{s Ts}.
    let mut s: Vec<f64> = j["open_loop"]["continuous_eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e["re"].as_f64().unwrap() * 0.01).exp())
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    let z: Vec<f64> = j["open_loop"]["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["abs"].as_f64().unwrap())
        .collect();
    for (a, b) in s.iter().zip(&z) {
        assert!((a - b).abs() <= 1e-12, "{s:?} vs {z:?}");
    }
    assert!((j["noise"]["intensity_min_eigenvalue"].as_f64().unwrap() - 0.01).abs() < 1e-15);
    let o = run_in(dir.path(), &["plant", "check", &file]);
    let (out, _) = text(&o);
    assert!(
        out.contains("continuous time, discretised by zero-order hold at Ts = 0.01 s"),
        "{out}"
    );
    assert!(
        out.contains(
            "continuous-time eigenvalues s of A (1/s; z = e^(s Ts)): -30.052081, 10.550319, -6.118620, 0.000000"
        ),
        "{out}"
    );
}

#[test]
fn check_refuses_bad_files_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    assert_clean_failure(
        dir.path(),
        &["plant", "check", "nope.toml"],
        3,
        "nope.toml: file: cannot read: no such file",
    );
    std::fs::write(
        dir.path().join("u.toml"),
        "name='u'\nsample_time=1\nA=[[2,0],[0,0.5]]\nB=[[0],[1]]\nW=1\n",
    )
    .unwrap();
    assert_clean_failure(
        dir.path(),
        &["plant", "check", "u.toml", "--format", "json"],
        4,
        "u.toml: A, B: not stabilizable",
    );
    std::fs::write(
        dir.path().join("c.toml"),
        "name='c'\ntime='continuous'\nsample_time=0.1\nA=[[0,1],[0,0]]\nB=[[0],[1]]\nW=[[1,0],[0,0]]\n",
    )
    .unwrap();
    assert_clean_failure(
        dir.path(),
        &["plant", "check", "c.toml"],
        3,
        "c.toml: W: the discretised noise covariance Wd",
    );
    // A stable uncontrollable mode is a warning in the report (stdout), not an error.
    std::fs::write(
        dir.path().join("w.toml"),
        "name='w'\nsample_time=1\nA=[[2,0],[0,0.5]]\nB=[[1],[0]]\nW=1\n",
    )
    .unwrap();
    let j = json_of(dir.path(), &["plant", "check", "w.toml", "--format", "json"]);
    assert_eq!(j["controllability"]["controllable"], false);
    assert_eq!(j["controllability"]["rank"], 1);
    assert!(j["controllability"]["condition_number"].is_null());
    assert!(j["warnings"][0]
        .as_str()
        .unwrap()
        .contains("the stable mode at 0.500000 is uncontrollable"));
}

#[test]
fn new_writes_a_template_that_checks_and_never_overwrites_silently() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["plant", "new", "pend", "--states", "4", "--inputs", "2"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        out.starts_with("wrote pend.toml: a discrete-time template with 4 states and 2 inputs"),
        "{out}"
    );
    assert_eq!(tree(dir.path()), ["pend.toml"]);
    let j = json_of(dir.path(), &["plant", "check", "pend.toml", "--format", "json"]);
    assert_eq!((j["plant"]["n"].as_u64(), j["plant"]["m"].as_u64()), (Some(4), Some(2)));
    assert_eq!(j["plant"]["name"], "pend");
    assert_eq!(j["controllability"]["rank"], 4);
    let p = ngdctl::plant::load(Some(&dir.path().join("pend.toml"))).unwrap();
    assert_eq!(p.w, DMatrix::identity(4, 4) * 1e-4);

    // Existing file: refused (exit 8) and left as it was; --force replaces it.
    std::fs::write(dir.path().join("pend.toml"), "keep").unwrap();
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "pend"],
        8,
        "pend.toml: exists; pass --force to overwrite it",
    );
    assert_eq!(std::fs::read_to_string(dir.path().join("pend.toml")).unwrap(), "keep");
    let j = json_of(dir.path(), &["plant", "new", "pend", "--force", "--format", "json"]);
    assert_eq!(j["command"], "plant new");
    assert_eq!(j["file"], "pend.toml");
    assert_eq!((j["n"].as_u64(), j["m"].as_u64()), (Some(2), Some(1)));
    assert!(std::fs::read_to_string(dir.path().join("pend.toml"))
        .unwrap()
        .contains("name = \"pend\""));
    assert_eq!(tree(dir.path()), ["pend.toml"], "temporary files left behind");

    // Continuous time, into a new folder.
    let o = run_in(
        dir.path(),
        &[
            "plant",
            "new",
            "motor",
            "--time",
            "continuous",
            "--sample-time",
            "0.001",
            "--out",
            "plants/motor.toml",
            "-q",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    assert!(o.stdout.is_empty());
    let j = json_of(dir.path(), &["plant", "check", "plants/motor.toml", "--format", "json"]);
    assert_eq!(j["plant"]["time"], "continuous");
    assert_eq!(j["plant"]["sample_time"].as_f64(), Some(0.001));
    // ZOH of the chain ẋ₁ = x₂, ẋ₂ = u: Ad = [[1, T], [0, 1]], Bd = [T²/2, T].
    let t = 0.001;
    assert!((mat(&j["A"]) - DMatrix::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0])).amax() <= 1e-16);
    assert!((mat(&j["B"]) - DMatrix::from_row_slice(2, 1, &[t * t / 2.0, t])).amax() <= 1e-18);
}

#[test]
fn new_refuses_bad_arguments_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "a/b"],
        2,
        "NAME: \"a/b\" must be 1 to 64 characters",
    );
    assert_clean_failure(dir.path(), &["plant", "new", ".hidden"], 2, "NAME:");
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "p", "--states", "0"],
        2,
        "expected an integer from 1 to 256",
    );
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "p", "--inputs", "300"],
        2,
        "expected an integer from 1 to 256",
    );
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "p", "--sample-time", "-1"],
        2,
        "--sample-time: must be a finite number of seconds > 0",
    );
    assert_clean_failure(
        dir.path(),
        &["plant", "new", "p", "--sample-time", "nan"],
        2,
        "--sample-time",
    );
    std::fs::create_dir(dir.path().join("d.toml")).unwrap();
    assert_clean_failure(dir.path(), &["plant", "new", "d"], 8, "d.toml");
    // Without a subcommand: clap's help on stderr (as for a bare `ngdctl`), exit 2.
    let o = run_in(dir.path(), &["plant"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(o.stdout.is_empty() && text(&o).1.contains("Usage: ngdctl plant <COMMAND>"));
    assert_eq!(tree(dir.path()), Vec::<String>::new());
}

/// The continuous-time QUBE-Servo 2 file designs end to end: the summary records the
/// discretisation, and the gain stabilises the discretised plant as certified.
#[test]
fn continuous_plant_designs_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let file = repo("plants/qube_servo2_continuous.toml");
    let j = json_of(dir.path(), &["design", &file, "--alpha", "0.018", "--format", "json"]);
    assert_eq!(j["certificate"]["passed"], true);
    let p = &j["plant"];
    assert_eq!(p["time"], "continuous");
    let d = &p["discretisation"];
    let (ad, bd) = (mat(&d["A"]), mat(&d["B"]));
    let (ac, bc) = (mat(&d["A_continuous"]), mat(&d["B_continuous"]));
    let (ad2, bd2) = ngdctl::c2d::zoh(&ac, &bc, 0.01).unwrap();
    assert!((&ad - ad2).amax() == 0.0 && (&bd - bd2).amax() == 0.0);
    let k = mat(&j["gain"]);
    let rho = ngdctl::linalg::spectral_radius(&(&ad + &bd * &k)).unwrap();
    assert!(rho <= 0.99f64.sqrt() + 1e-12, "rho = {rho}");
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(
            dir.path()
                .join("out/qube_servo2_continuous/ngd-alpha-0.018/summary.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(summary["plant"], j["plant"]);
}

/// Every TOML example in docs/plant-format.md is a valid plant file.
#[test]
fn plant_format_examples_validate() {
    let doc = std::fs::read_to_string(repo("docs/plant-format.md")).unwrap();
    let blocks: Vec<&str> = doc
        .split("```toml\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap())
        .collect();
    assert!(blocks.len() >= 2, "examples not found");
    for b in blocks {
        let p = ngdctl::plant::parse(b, "example").and_then(|s| ngdctl::plant::validate(s, "example"));
        assert!(p.is_ok(), "{b}: {}", p.unwrap_err());
    }
}
