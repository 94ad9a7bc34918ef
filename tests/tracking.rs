//! Set-point tracking (src/tracking.rs, `--track`, `--feedforward`) against independent
//! references: tests/fixtures/tracking.json, made by tools/make_fixtures.py `--only tracking`
//! (the augmented plant built in NumPy; its LQR gain by SciPy's DARE and, without
//! feedthrough, by python-control's `dlqr(..., integral_action=C_t)` mapped to ngdctl's
//! integrator ξ = −Ts z; N̄ of the plain LQR gain in NumPy). Then the NGD design of the
//! augmented plant (feasible and `cost`) certified and re-verified independently, the closed
//! loops simulated to zero steady-state error, the CLI files, and one-line errors.

use crate::common::*;
use crate::support::verify;
use nalgebra::{DMatrix, DVector};
use ngdctl::plant::Plant;
use ngdctl::riccati::{self, LqrWeights, Method};
use ngdctl::tracking;
use serde_json::Value;

/// Agreement required with the references, ‖X − X_ref‖_F / ‖X_ref‖_F.
const REL_TOL: f64 = 1e-9;

fn cases() -> Vec<Value> {
    fixture("tracking.json")["cases"].as_array().unwrap().clone()
}

fn plant_of(c: &Value) -> Plant {
    let name = c["name"].as_str().unwrap();
    let spec = ngdctl::plant::parse(c["toml"].as_str().unwrap(), name).unwrap();
    ngdctl::plant::validate(spec, name).unwrap()
}

fn rows(c: &Value, key: &str) -> Vec<usize> {
    serde_json::from_value(c[key].clone()).unwrap()
}

/// `[[a,b],[c,d]]` with round-trip numbers, for a weight spec.
fn spec_matrix(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = m
        .row_iter()
        .map(|r| format!("[{}]", r.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",")))
        .collect();
    format!("[{}]", rows.join(","))
}

/// The LQR gain of the augmented plant for the case's Q, R and Qi, written as a `--lqr` spec
/// (so the Qi path of the weight grammar is what builds Q_z).
fn augmented_lqr(c: &Value, aug: &Plant) -> DMatrix<f64> {
    let spec = format!(
        "Q={},R={},Qi={}",
        spec_matrix(&mat(&c["Q"])),
        spec_matrix(&mat(&c["R"])),
        spec_matrix(&mat(&c["Qi"]))
    );
    let w = ngdctl::weights::parse_weight_spec(&spec).unwrap().resolve(aug).unwrap();
    riccati::dlqr(aug, &w, Method::Doubling, &Default::default())
        .unwrap()
        .solution
        .k
}

fn assert_close(name: &str, what: &str, got: &DMatrix<f64>, want: &Value) {
    let r = rel(got, &mat(want));
    assert!(r <= REL_TOL, "{name}: {what} differs by {r:e} (relative)\n got {got}");
}

#[test]
fn augmented_plant_matches_numpy() {
    for c in cases() {
        let name = c["name"].as_str().unwrap();
        let aug = tracking::augment(&plant_of(&c), &rows(&c, "rows")).unwrap();
        for (got, key) in [(&aug.a, "A_z"), (&aug.b, "B_z"), (&aug.w, "W_z")] {
            let want = mat(&c[key]);
            assert!(
                (got - &want).amax() <= 1e-15 * want.amax(),
                "{name}: {key}\n{got}\n{want}"
            );
        }
    }
}

#[test]
fn integral_lqr_matches_python_control_and_scipy() {
    let mut python_control = 0;
    for c in cases() {
        let name = c["name"].as_str().unwrap();
        let aug = tracking::augment(&plant_of(&c), &rows(&c, "rows")).unwrap();
        let k = augmented_lqr(&c, &aug);
        let (k_x, k_i) = aug.tracking.as_ref().unwrap().split(&k);
        assert_close(name, "K_x vs scipy", &k_x, &c["K_x_scipy"]);
        assert_close(name, "K_i vs scipy", &k_i, &c["K_i_scipy"]);
        if c.get("K_x_python_control").is_some() {
            assert_close(name, "K_x vs python-control", &k_x, &c["K_x_python_control"]);
            assert_close(name, "K_i vs python-control", &k_i, &c["K_i_python_control"]);
            python_control += 1;
        }
    }
    assert_eq!(python_control, 2, "the bundled plant and the random plant without D");
}

/// The plant with the case's feedforward outputs, and its plain LQR gain for (Q, R).
fn feedforward_lqr(p: &Plant, c: &Value) -> (Plant, DMatrix<f64>) {
    let f = tracking::with_feedforward(p, &rows(c, "feedforward_rows")).unwrap();
    let w = LqrWeights::new(mat(&c["Q"]), mat(&c["R"]));
    let k = riccati::dlqr(&f, &w, Method::Doubling, &Default::default())
        .unwrap()
        .solution
        .k;
    (f, k)
}

#[test]
fn feedforward_matches_numpy() {
    for c in cases() {
        let name = c["name"].as_str().unwrap();
        let p = plant_of(&c);
        let (f, k) = feedforward_lqr(&p, &c);
        assert_close(name, "K (plain LQR) vs python-control", &k, &c["K_lqr"]);
        let g = tracking::reference_gains(&f, &k).unwrap().unwrap();
        assert_close(name, "N_bar vs NumPy", g.n_bar.as_ref().unwrap(), &c["N_bar"]);
    }
}

/// y_t after `steps` of the loop z+ = (A + B K) z + G r, u = K z, from z = 0 at constant r:
/// G = [0; Ts I] with integral action, B N̄ with the feedforward (then u = K x + N̄ r).
fn settle(p: &Plant, k: &DMatrix<f64>, r: &DVector<f64>, steps: usize) -> DVector<f64> {
    let t = p.tracking.as_ref().unwrap();
    let n = p.n();
    let (g, u_r) = match t.integral {
        true => {
            let mut g = DMatrix::zeros(n, t.p());
            g.view_mut((t.n_x(), 0), (t.p(), t.p())).fill_with_identity();
            (g * t.sample_time, DMatrix::zeros(p.m(), t.p()))
        }
        false => {
            let n_bar = tracking::feedforward(&p.a, &p.b, k, t, "test").unwrap();
            (&p.b * &n_bar, n_bar)
        }
    };
    let acl = &p.a + &p.b * k;
    let mut z = DVector::zeros(n);
    for _ in 0..steps {
        z = &acl * &z + &g * r;
    }
    let u = k * &z + &u_r * r;
    &t.c_t * z.rows(0, t.n_x()) + &t.d_t * u
}

fn assert_reaches(name: &str, p: &Plant, k: &DMatrix<f64>, steps: usize) {
    let t = p.tracking.as_ref().unwrap();
    let r = DVector::from_fn(t.p(), |i, _| 0.1 * (i as f64 + 1.0));
    let y = settle(p, k, &r, steps);
    let e = (&y - &r).amax();
    assert!(e <= 1e-9, "{name}: steady-state error {e:e}: y = {y}, r = {r}");
}

#[test]
fn closed_loops_reach_the_reference_with_zero_steady_state_error() {
    for c in cases() {
        let name = c["name"].as_str().unwrap();
        let p = plant_of(&c);
        let aug = tracking::augment(&p, &rows(&c, "rows")).unwrap();
        assert_reaches(&format!("{name} integral LQR"), &aug, &augmented_lqr(&c, &aug), 20_000);
        let (f, k) = feedforward_lqr(&p, &c);
        assert_reaches(&format!("{name} feedforward"), &f, &k, 20_000);
    }
}

#[test]
fn ngd_designs_of_the_augmented_plant_certify_and_track() {
    use ngdctl::ngd::{self, DesignOptions, NgdParams, Objective};
    let p = ngdctl::plant::load(None).unwrap();
    let aug = tracking::augment(&p, &[0]).unwrap();
    let cost = ngdctl::weights::parse_weight_spec("Q=I,R=1,Qi=100")
        .unwrap()
        .resolve(&aug)
        .unwrap();
    for objective in [Objective::Feasible, Objective::Cost(cost)] {
        let what = objective.name();
        let opts = DesignOptions {
            objective,
            ..Default::default()
        };
        let d = ngd::design(&aug, NgdParams::new(0.018, 0.99).unwrap(), &opts).unwrap();
        assert!(d.certificate.passed, "{what}");
        let v = verify::verify_design(&aug, &d).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert!(v.rho <= 0.99f64.sqrt(), "{what}: rho {}", v.rho);
        assert_eq!(d.k.ncols(), 5);
        // ρ ≈ 0.995: 0.995^20000 ≈ 1e-44, far below the 1e-9 asked.
        assert_reaches(&format!("NGD {what}"), &aug, &d.k, 20_000);
    }
}

#[test]
fn cli_writes_the_augmented_gain_and_its_split() {
    let dir = tempfile::tempdir().unwrap();
    let c = cases().into_iter().next().unwrap();
    let o = run_in(
        dir.path(),
        &["lqr", "--track", "theta", "--lqr", "Q=I,R=1,Qi=100", "--out", "o", "-q"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let (header, k) = read_csv_matrix(&dir.path().join("o/gain.csv"));
    assert_eq!(header, ["theta", "delta", "theta_dot", "delta_dot", "int_e_theta"]);
    assert_close(
        "cli",
        "gain.csv's K_i",
        &k.columns(4, 1).into_owned(),
        &c["K_i_python_control"],
    );
    let (header, k_i) = read_csv_matrix(&dir.path().join("o/k_i.csv"));
    assert_eq!(header, ["int_e_theta"]);
    assert_close("cli", "k_i.csv", &k_i, &c["K_i_python_control"]);
    let (_, k_x) = read_csv_matrix(&dir.path().join("o/k_x.csv"));
    assert_close("cli", "k_x.csv", &k_x, &c["K_x_python_control"]);
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(s["tracking"]["mode"], "integral");
    assert_eq!(s["plant"]["states"][4], "int_e_theta");
    assert_eq!(s["plant"]["state_units"][4], "rad·s");
    assert_close(
        "cli",
        "summary K_i",
        &mat(&s["tracking"]["K_i"]),
        &c["K_i_python_control"],
    );

    let o = run_in(
        dir.path(),
        &["lqr", "--feedforward", "theta", "--lqr", "Q=I,R=1", "--out", "f", "-q"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let (header, n_bar) = read_csv_matrix(&dir.path().join("f/feedforward.csv"));
    assert_eq!(header, ["theta"]);
    assert_close("cli", "feedforward.csv", &n_bar, &c["N_bar"]);
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("f/summary.json")).unwrap()).unwrap();
    assert_eq!(s["tracking"]["mode"], "feedforward");
    assert!(s["tracking"]["K_i"].is_null());
}

#[test]
fn bad_tracking_input_is_one_line_with_its_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("noc.toml"),
        "name='p'\nsample_time=0.1\nA=[[0.5,1],[0,2]]\nB=[[0],[1]]\nW=1\n",
    )
    .unwrap();
    // A controllable plant whose output y = 5 x1 − 2 x2 has DC gain 5/0.5 − 2/0.2 = 0: a
    // transmission zero at z = 1.
    std::fs::write(
        dir.path().join("zero.toml"),
        "name='z'\nsample_time=1\nA=[[0.5,0],[0,0.8]]\nB=[[1],[1]]\nW=1\nC=[[5,-2]]\nV=1\noutputs=['diff']\n",
    )
    .unwrap();
    let cases: [(&[&str], i32, &str); 9] = [
        (
            &["lqr", "noc.toml", "--lqr", "Q=I", "--track", "y1"],
            3,
            "noc.toml: C: missing",
        ),
        (
            &["design", "--alpha", "0.018", "--track", "gamma"],
            2,
            "--track gamma: \"gamma\": no such output",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--track", "3"],
            2,
            "--track 3: 3: no output 3 (the plant has 2 outputs",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--track", "theta,1"],
            2,
            "output theta given twice",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--track", "theta,delta"],
            4,
            "not stabilizable: tracking 2 outputs",
        ),
        (
            &["lqr", "zero.toml", "--lqr", "Q=I", "--track", "diff"],
            4,
            "zero.toml: A, B: not stabilizable: the tracked output diff has a transmission zero at z = 1",
        ),
        (
            &["compare", "zero.toml", "--feedforward", "diff"],
            3,
            "zero.toml: C: the tracked output diff has a transmission zero at z = 1",
        ),
        (
            &["lqr", "--lqr", "Q=I,Qi=5"],
            2,
            "Qi: the integrators' weight is for a plant with integral action",
        ),
        (
            &["lqr", "--lqr", "Q=I", "--track", "theta", "--feedforward", "theta"],
            2,
            "cannot be used with",
        ),
    ];
    for (args, code, want) in cases {
        assert_clean_failure(dir.path(), args, code, want);
    }
    assert!(!dir.path().join("out").exists(), "nothing is written on an error");
}
