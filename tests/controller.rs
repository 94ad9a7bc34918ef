//! The whole controller (src/controller.rs, src/closed_loop.rs, `ngdctl controller`):
//! - against tests/fixtures/controller.json (tools/make_fixtures.py `--only controller`):
//!   python-control's dlqr/dlqe gains, the controller's defining equations run sample by
//!   sample in NumPy (current and predictor form, feedforward and integral action, D ≠ 0,
//!   saturation), and the separation principle's poles;
//! - the generated C99 files, compiled with `cc` and driven with ngdctl's own simulated y, r,
//!   reproduce ngdctl's u sample by sample to 1e-12;
//! - the command's files and its one-line errors.

use crate::common::*;
use nalgebra::{Complex, DMatrix, DVector};
use ngdctl::controller::{self, EstimatorForm, Realisation, Tracking};
use ngdctl::plant::Plant;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Agreement with the NumPy recursion, |u − u_ref| ≤ TOL·max(1, |u_ref|): our Kalman gains
/// differ from python-control's by ~1e-12 relative (tests/kalman.rs).
const TOL: f64 = 1e-9;

/// The C code against ngdctl's own simulation (the issue's "to 1e-12").
const C_TOL: f64 = 1e-12;

fn opt_mat(v: &Value) -> Option<DMatrix<f64>> {
    (!v.is_null()).then(|| mat(v))
}

/// The bundled plant with the case's D and input limit.
fn plant_of(c: &Value) -> Plant {
    let mut plant = ngdctl::plant::load(None).unwrap();
    plant.measurement.as_mut().unwrap().d = mat(&c["D"]);
    plant.limits.inputs = vec![c["u_max"].as_f64().unwrap_or(f64::INFINITY)];
    plant
}

fn tracking_of(c: &Value) -> Tracking {
    Tracking {
        outputs: serde_json::from_value(c["tracked"].clone()).unwrap(),
        integral: opt_mat(&c["K_i"]),
        feedforward: opt_mat(&c["N_bar"]),
    }
}

fn form_of(c: &Value) -> EstimatorForm {
    match c["form"].as_str().unwrap() {
        "current" => EstimatorForm::Current,
        _ => EstimatorForm::Predictor,
    }
}

fn realisation_of(c: &Value) -> (Plant, Realisation) {
    let plant = plant_of(c);
    let k = ngdctl::kalman::design(&plant).unwrap();
    let r = Realisation::new(&plant, &k, &mat(&c["K_x"]), &tracking_of(c), form_of(c)).unwrap();
    (plant, r)
}

fn row(m: &DMatrix<f64>, k: usize) -> DVector<f64> {
    m.row(k).transpose()
}

#[test]
fn the_realisation_reproduces_the_defining_equations_sample_by_sample() {
    let fx = fixture("controller.json");
    for c in fx["cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let (_, r) = realisation_of(c);
        let (y, rr) = (mat(&c["Y"]), mat(&c["R"]));
        let (uc, ua) = (mat(&c["u_commanded"]), mat(&c["u_applied"]));
        let mut q = r.initial();
        let mut saturated = 0;
        for k in 0..y.nrows() {
            let s = r.step(&q, &row(&y, k), &row(&rr, k));
            for (got, want, what) in [
                (s.commanded[0], uc[(k, 0)], "commanded"),
                (s.applied[0], ua[(k, 0)], "applied"),
            ] {
                assert!(
                    (got - want).abs() <= TOL * want.abs().max(1.0),
                    "{name}: u {what} at k = {k}: {got} vs NumPy's {want}"
                );
            }
            saturated += usize::from(s.applied[0] != s.commanded[0]);
            q = s.next;
        }
        assert_eq!(saturated as u64, c["saturated_samples"].as_u64().unwrap(), "{name}");
    }
}

#[test]
fn closed_loop_poles_are_the_separation_principles() {
    let fx = fixture("controller.json");
    for c in fx["cases"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let (plant, r) = realisation_of(c);
        let ours = ngdctl::linalg::eigenvalues(&controller::closed_loop_matrix(&plant, &r).unwrap()).unwrap();
        let re: Vec<f64> = serde_json::from_value(c["separation_poles"]["re"].clone()).unwrap();
        let im: Vec<f64> = serde_json::from_value(c["separation_poles"]["im"].clone()).unwrap();
        assert_eq!(ours.len(), re.len(), "{name}");
        for z in re.into_iter().zip(im).map(|(a, b)| Complex::new(a, b)) {
            let d = ours.iter().map(|p| (p - z).norm()).fold(f64::INFINITY, f64::min);
            assert!(d <= 1e-9, "{name}: pole {z} missed by {d:e}: {ours:?}");
        }
        // And the library's own separation matrix gives the state-feedback half.
        let sf = controller::state_feedback_matrix(&plant, &mat(&c["K_x"]), &tracking_of(c)).unwrap();
        assert_eq!(sf.nrows(), r.order());
    }
}

#[test]
fn feedforward_matches_the_dc_gain_inverse() {
    let fx = fixture("controller.json");
    let c = &fx["cases"][0];
    let plant = plant_of(c);
    let t = ngdctl::tracking::tracking(&plant, &[0], false).unwrap();
    let nbar = ngdctl::tracking::feedforward(&plant.a, &plant.b, &mat(&c["K_x"]), &t, "t").unwrap();
    assert!(rel(&nbar, &mat(&c["N_bar"])) <= 1e-12, "{nbar} vs {}", c["N_bar"]);
}

/// A C driver: reads NY + NR numbers per sample from stdin, prints the applied and
/// commanded u of each sample with %.17g.
const DRIVER: &str = r#"#include <stdio.h>
#include "ngdctl_controller.h"
int main(void)
{
    ngdctl_state s;
    double y[NGDCTL_NY], r[NGDCTL_NR + 1], u[NGDCTL_NU], uc[NGDCTL_NU];
    int i;
    ngdctl_init(&s);
    for (;;) {
        for (i = 0; i < NGDCTL_NY; i++) {
            if (scanf("%lf", &y[i]) != 1) {
                return 0;
            }
        }
        for (i = 0; i < NGDCTL_NR; i++) {
            if (scanf("%lf", &r[i]) != 1) {
                return 1;
            }
        }
        ngdctl_step(&s, y, r, u, uc);
        for (i = 0; i < NGDCTL_NU; i++) {
            printf("%.17g %.17g ", u[i], uc[i]);
        }
        printf("\n");
    }
}
"#;

/// Compiles `dir`'s C files with the driver (`cc -std=c99 -pedantic -Wall -Wextra
/// -Werror`), feeds it `input` and returns (applied, commanded) per sample.
fn run_c(dir: &Path, input: &str) -> Vec<(f64, f64)> {
    std::fs::write(dir.join("driver.c"), DRIVER).unwrap();
    let exe = dir.join("driver");
    let o = Command::new("cc")
        .args(["-std=c99", "-O2", "-pedantic", "-Wall", "-Wextra", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("driver.c"))
        .arg(dir.join("ngdctl_controller.c"))
        .arg("-lm")
        .output()
        .expect("cc runs (install gcc)");
    assert!(o.status.success(), "cc: {}", String::from_utf8_lossy(&o.stderr));
    let path = dir.join("input.txt");
    std::fs::write(&path, input).unwrap();
    let o = Command::new(&exe)
        .stdin(std::fs::File::open(&path).unwrap())
        .output()
        .unwrap();
    assert!(o.status.success());
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect()
}

#[test]
fn the_c_code_reproduces_ngdctls_simulation_to_1e_12() {
    let tmp = tempfile::tempdir().unwrap();
    let args = [
        "controller",
        "--lqr",
        "Q=5000I,R=0.001",
        "--u-max",
        "1",
        "--reference",
        "square:theta,amplitude=30deg,period=2s",
        "--duration",
        "4",
        "--seed",
        "3",
        "--out",
        "c",
        "-q",
    ];
    let o = run_in(tmp.path(), &args);
    assert!(o.status.success(), "{}", text(&o).1);
    let dir = tmp.path().join("c");
    let (h, rows) = read_csv_rows(&dir.join("closed_loop.csv"));
    let col = |name: &str| {
        h.iter()
            .position(|x| x == name)
            .unwrap_or_else(|| panic!("{name} in {h:?}"))
    };
    let (y0, y1, r0, u, uc) = (
        col("y_theta"),
        col("y_delta"),
        col("r_theta"),
        col("u_u"),
        col("u_cmd_u"),
    );
    let input: String = rows
        .iter()
        .map(|r| format!("{} {} {}\n", r[y0], r[y1], r[r0]))
        .collect();
    let c = run_c(&dir, &input);
    assert_eq!(c.len(), rows.len());
    let (mut worst, mut saturated) = (0.0f64, 0);
    for (k, (r, (ca, cc))) in rows.iter().zip(&c).enumerate() {
        let (ra, rc): (f64, f64) = (r[u].parse().unwrap(), r[uc].parse().unwrap());
        worst = worst.max((ca - ra).abs()).max((cc - rc).abs());
        assert!(
            (ca - ra).abs() <= C_TOL && (cc - rc).abs() <= C_TOL,
            "k = {k}: C {ca}/{cc}, ngdctl {ra}/{rc}"
        );
        saturated += usize::from(ra != rc);
    }
    // The run exercises the saturation (E_c): this LQR gain commands up to 6.2 V.
    assert!(saturated >= 20, "{saturated} saturated samples");
    eprintln!(
        "C vs ngdctl: max |du| = {worst:e} over {} samples, {saturated} saturated",
        rows.len()
    );
}

#[test]
fn the_c_code_of_a_predictor_with_integrators_and_feedthrough_matches_the_library() {
    let fx = fixture("controller.json");
    let c = fx["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "lqi_predictor_integral_D")
        .unwrap();
    let (plant, mut r) = realisation_of(c);
    r.u_max = vec![0.3];
    let tmp = tempfile::tempdir().unwrap();
    let labels = ngdctl::export::c_code::Labels {
        plant: "test".into(),
        outputs: vec![("theta", "rad"), ("delta", "rad")],
        references: vec![("r_theta".into(), "rad")],
        inputs: vec![("u", "V")],
        states: (0..r.order()).map(|i| (format!("q{i}"), String::new())).collect(),
    };
    std::fs::write(
        tmp.path().join("ngdctl_controller.h"),
        ngdctl::export::c_code::header(&r, &labels, "test"),
    )
    .unwrap();
    std::fs::write(
        tmp.path().join("ngdctl_controller.c"),
        ngdctl::export::c_code::source(&r, &labels, "test"),
    )
    .unwrap();
    let (y, rr) = (mat(&c["Y"]), mat(&c["R"]));
    let input: String = (0..y.nrows())
        .map(|k| format!("{:e} {:e} {:e}\n", y[(k, 0)], y[(k, 1)], rr[(k, 0)]))
        .collect();
    let out = run_c(tmp.path(), &input);
    let mut q = r.initial();
    let mut saturated = 0;
    for (k, (ca, cc)) in out.iter().enumerate() {
        let s = r.step(&q, &row(&y, k), &row(&rr, k));
        assert!(
            (ca - s.applied[0]).abs() <= C_TOL && (cc - s.commanded[0]).abs() <= C_TOL,
            "k = {k}"
        );
        saturated += usize::from(s.applied[0] != s.commanded[0]);
        q = s.next;
    }
    assert_eq!(r.order(), plant.n() + 1, "one integrator");
    assert!(saturated > 0);
    // The current form would make u depend on itself through D u: refused.
    let k = ngdctl::kalman::design(&plant).unwrap();
    let e = Realisation::new(&plant, &k, &mat(&c["K_x"]), &tracking_of(c), EstimatorForm::Current).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("--estimator current: the plant's D is not zero"),
        "{e}"
    );
}

#[test]
fn the_command_writes_the_realisation_the_c_files_and_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let base = [
        "controller",
        "--alpha",
        "0.018",
        "--u-max",
        "10",
        "--reference",
        "step:theta,amplitude=30deg",
    ];
    let o = run_in(
        tmp.path(),
        &[&base[..], &["--duration", "20", "--no-noise", "--plot", "--out", "a"]].concat(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let dir = tmp.path().join("a");
    let files = tree(&dir);
    for f in [
        "closed_loop.csv",
        "closed_loop.svg",
        "controller.json",
        "controller_a.csv",
        "controller_b.csv",
        "controller_c.csv",
        "controller_d.csv",
        "controller_e.csv",
        "ngdctl_controller.c",
        "ngdctl_controller.h",
        "summary.json",
    ] {
        assert!(files.contains(&f.to_string()), "{f} in {files:?}");
    }
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("controller.json")).unwrap()).unwrap();
    assert_eq!(s["realisation"], doc);
    assert_eq!(doc["sample_time"], 0.01);
    assert_eq!(doc["estimator"], "current");
    assert_eq!(doc["inputs"][2]["name"], "r_theta");
    // Noise-free, the 30° step on theta is tracked: the error decays below 2 % of the step
    // (the α = 0.018 design's slowest pole is 0.994, so this takes seconds).
    let settle = s["reference_run"]["settling_time"][0].as_f64().unwrap();
    assert!(settle > 1.0 && settle < 20.0, "{settle}");
    let (h, rows) = read_csv_rows(&dir.join("closed_loop.csv"));
    let last = rows.last().unwrap();
    let th: f64 = last[h.iter().position(|x| x == "theta").unwrap()].parse().unwrap();
    assert!((th - 30f64.to_radians()).abs() <= 0.02 * 30f64.to_radians(), "{th}");
    assert_eq!(rows.len(), 2001);
    // The closed-loop poles are the separation principle's (the unsaturated loop).
    let abs = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|p| p["abs"].as_f64().unwrap())
            .collect()
    };
    let (cl, sep) = (abs(&doc["closed_loop_poles"]), abs(&doc["separation_poles"]));
    assert_eq!(cl.len(), sep.len());
    for (a, b) in cl.iter().zip(&sep) {
        assert!((a - b).abs() <= 1e-9, "{cl:?} vs {sep:?}");
    }
    // The same seed gives the same noisy run, another seed another one.
    let noisy = |seed: &str, out: &str| {
        let o = run_in(tmp.path(), &[&base[..], &["--seed", seed, "--out", out, "-q"]].concat());
        assert!(o.status.success());
        std::fs::read_to_string(tmp.path().join(out).join("closed_loop.csv")).unwrap()
    };
    assert_eq!(noisy("1", "n1"), noisy("1", "n1b"));
    assert_ne!(noisy("1", "n1"), noisy("2", "n2"));
}

#[test]
fn bad_references_and_plants_are_one_line_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("short.csv"), "t,theta\n0,0.1\n0.01,0.2\n").unwrap();
    std::fs::write(dir.join("badt.csv"), "t,theta\n0,0.1\n0.02,0.2\n").unwrap();
    std::fs::write(dir.join("nan.csv"), "k,theta\n0,0.1\n1,nan\n").unwrap();
    std::fs::write(dir.join("unknown.csv"), "k,alpha\n0,0.1\n").unwrap();
    std::fs::write(
        dir.join("nc.toml"),
        "name = \"nc\"\nsample_time = 0.01\nA = [[0.5]]\nB = [[1.0]]\nW = 1.0\nx0 = [1.0]\n",
    )
    .unwrap();
    let lqr = ["controller", "--lqr", "Q=I,R=1", "--duration", "0.05"];
    let cases: &[(&[&str], i32, &str)] = &[
        (
            &["--reference", "square:alpha,amplitude=1,period=2"],
            2,
            "unknown output \"alpha\" (the plant's measured outputs: theta, delta)",
        ),
        (
            &["--reference", "square:theta,amplitude=30x,period=2"],
            2,
            "amplitude: expected a finite number, found \"30x\"",
        ),
        (
            &["--reference", "square:theta,amplitude=nan,period=2"],
            2,
            "amplitude: expected a finite number",
        ),
        (
            &["--reference", "square:theta,amplitude=1"],
            2,
            "period= is required for square and sine",
        ),
        (&["--reference", "ramp:theta,amplitude=1"], 2, "unknown kind \"ramp\""),
        (
            &["--reference", "@short.csv"],
            2,
            "short.csv: has 2 samples, the simulation needs 6",
        ),
        (&["--reference", "@badt.csv"], 2, "badt.csv: row 3, t: expected 0.01"),
        (
            &["--reference", "@nan.csv"],
            2,
            "nan.csv: row 3, theta: expected a finite number, found \"nan\"",
        ),
        (
            &["--reference", "@unknown.csv"],
            2,
            "unknown.csv: header: unknown output \"alpha\"",
        ),
        (
            &["--reference", "@missing.csv"],
            2,
            "missing.csv: cannot read the reference file",
        ),
        (
            &[
                "--reference",
                "step:theta,amplitude=1",
                "--reference",
                "step:theta,amplitude=2",
            ],
            2,
            "has a reference already",
        ),
        (
            &["nc.toml"],
            3,
            "nc.toml: C: missing: an estimator needs the measured outputs",
        ),
    ];
    for (extra, code, want) in cases {
        assert_clean_failure(dir, &[&lqr[..], extra].concat(), *code, want);
    }
    assert_clean_failure(
        dir,
        &["controller", "--alpha", "0.018", "--lqr", "Q=I,R=1"],
        2,
        "cannot be used with",
    );
    assert_clean_failure(
        dir,
        &["controller", "--alpha", "0.018", "--duration", "-1"],
        2,
        "--duration: must be a finite number of seconds > 0",
    );
    assert_clean_failure(
        dir,
        &["controller", "--reference", "step:theta,amplitude=1"],
        2,
        "--alpha",
    );
    assert!(!dir.join("out").exists(), "nothing written");
}

#[test]
fn track_adds_integrators_that_remove_the_steady_state_error() {
    let tmp = tempfile::tempdir().unwrap();
    let args = [
        "controller",
        "--lqr",
        "Q=I,R=1",
        "--track",
        "theta",
        "--reference",
        "step:theta,amplitude=0.2",
        "--duration",
        "20",
        "--no-noise",
        "--out",
        "t",
        "-q",
    ];
    let o = run_in(tmp.path(), &args);
    assert!(o.status.success(), "{}", text(&o).1);
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("t/controller.json")).unwrap()).unwrap();
    assert_eq!(doc["state"][4]["name"], "int_e_theta");
    assert_eq!(doc["state"][4]["unit"], "rad·s");
    assert!(doc["feedforward"].is_null() && doc["integral_gain"].is_array());
    let (h, rows) = read_csv_rows(&tmp.path().join("t/closed_loop.csv"));
    let th: f64 = rows.last().unwrap()[h.iter().position(|x| x == "theta").unwrap()]
        .parse()
        .unwrap();
    assert!((th - 0.2).abs() <= 1e-4, "theta(20 s) = {th}");
    assert_clean_failure(
        tmp.path(),
        &[
            "controller",
            "--lqr",
            "Q=I,R=1",
            "--track",
            "theta",
            "--reference",
            "step:delta,amplitude=0.1",
        ],
        2,
        "--track theta needs one reference for each tracked output, got references for [delta]",
    );
    // With and without integral action they are two controllers: two default folders (the
    // second run overwrote the first before).
    for extra in [
        &[][..],
        &["--track", "theta", "--reference", "step:theta,amplitude=0.2"][..],
    ] {
        let mut a = vec!["controller", "--lqr", "Q=I,R=1", "--no-noise", "-q"];
        a.extend_from_slice(extra);
        let o = run_in(tmp.path(), &a);
        assert!(o.status.success(), "{}", text(&o).1);
    }
    for folder in ["controller-lqr-q1i-r1", "controller-lqr-q1i-r1-track-theta"] {
        let json = tmp.path().join("out/qube_servo2").join(folder).join("controller.json");
        assert!(json.is_file(), "{}", json.display());
    }
}
