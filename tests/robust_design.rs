//! `ngdctl design --robust` (issue 29, item 4; docs/theory.md (g)): Theorem 1 at the nominal
//! plant plus the vertex LMIs at every corner of the `[[uncertain]]` box. Against CVXPY's
//! programs in tests/fixtures/robust_design.json (`python3 tools/make_fixtures.py --only
//! robust`), every vertex LMI re-checked independently (tests/support/verify.rs), the robust
//! gain over the box by `ngdctl robust`'s analysis, a planted non-robust gain refused, the
//! infeasible case naming its corner (exit 5), and the bad combinations.

use crate::common::*;
use crate::support::verify::{verify_design, verify_vertices};
use nalgebra::DMatrix;
use ngdctl::ngd::{self, NgdDesign, NgdParams, Objective};
use ngdctl::{plant, riccati, robust};
use serde_json::Value;
use std::path::Path;

fn uncertain_qube_path() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("plants/qube_servo2_uncertain.toml")
        .display()
        .to_string()
}

/// A plant file of the fixture's plant `tag` (the random plant has no file of its own).
fn fixture_plant(fx: &Value, tag: &str, dir: &Path) -> plant::Plant {
    if tag == "qube" {
        return plant::load(Some(Path::new(&uncertain_qube_path()))).unwrap();
    }
    let p = &fx["plants"][tag];
    let rows = |v: &Value| serde_json::to_string(v).unwrap();
    let mut toml = format!(
        "name = \"{tag}\"\nsample_time = 1.0\nA = {}\nB = {}\nW = {}\nx0 = {}\n",
        rows(&p["A"]),
        rows(&p["B"]),
        rows(&p["W"]),
        rows(&p["x0"][0])
    );
    for u in p["uncertain"].as_array().unwrap() {
        toml += &format!(
            "[[uncertain]]\nname = {}\nrange = {}\nA = {}\nB = {}\n",
            u["name"],
            u["range"],
            rows(&u["A"]),
            rows(&u["B"])
        );
    }
    let path = dir.join(format!("{tag}.toml"));
    std::fs::write(&path, toml).unwrap();
    plant::load(Some(&path)).unwrap()
}

fn corners(p: &plant::Plant) -> Vec<(DMatrix<f64>, DMatrix<f64>)> {
    p.robust_corners().into_iter().map(|c| (c.a, c.b)).collect()
}

fn design(p: &plant::Plant, alpha: f64, lambda: f64, objective: Objective) -> ngdctl::error::Result<NgdDesign> {
    let opts = ngd::DesignOptions {
        objective,
        ..Default::default()
    };
    ngd::design(p, NgdParams::new(alpha, lambda).unwrap(), &opts)
}

fn cost(p: &plant::Plant) -> Objective {
    Objective::Cost(riccati::LqrWeights::new(
        DMatrix::identity(p.n(), p.n()),
        DMatrix::identity(p.m(), p.m()),
    ))
}

/// The cost optimum of the robust program is unique (CVXPY's KKT-polished point, Jacobian
/// full rank): ngdctl's refined gain equals CVXPY's, measured within 4.1e-14 on the uncertain
/// QUBE (λ = 0.99, where the vertex LMI of corner 10 binds) and 1.6e-15 on the random plant
/// (λ = 0.8, corners 0 and 3 bind); asserted to 1e-9. Feasible has no unique point: CVXPY's
/// point passes ngdctl's certificate, vertex LMIs included, and ngdctl's own point passes the
/// independent re-check; on the QUBE both are Clarabel's, and the gains agree to 1e-6.
#[test]
fn robust_programs_match_cvxpy() {
    let fx = fixture("robust_design.json");
    let dir = tempfile::tempdir().unwrap();
    for tag in ["qube", "random"] {
        let p = fixture_plant(&fx, tag, dir.path()).robust().unwrap();
        let c = case(&fx, |c| c["name"] == format!("{tag}_cost"));
        assert_eq!(c["status"], "optimal", "{tag}");
        let (alpha, lambda) = (c["alpha"].as_f64().unwrap(), c["lambda"].as_f64().unwrap());
        let d = design(&p, alpha, lambda, cost(&p)).unwrap();
        let dk = rel(&d.k, &mat(&c["K"]));
        eprintln!("{tag} cost: K within {dk:.2e} of CVXPY's");
        assert!(dk < 1e-9, "{tag}: K {} vs CVXPY {}", d.k, mat(&c["K"]));
        assert!(d.certificate.vertices.as_ref().unwrap().passed);
        verify_vertices(&corners(&p), lambda, &d.y, &d.f, &d.k).unwrap();

        let c = case(&fx, |c| c["name"] == format!("{tag}_feasible"));
        assert_eq!(c["status"], "optimal", "{tag}");
        let (alpha, lambda) = (c["alpha"].as_f64().unwrap(), c["lambda"].as_f64().unwrap());
        let point = ngd::Variables {
            y: mat(&c["Y"]),
            f: mat(&c["F"]),
            sigma: mat(&c["Sigma"]),
            m: mat(&c["M"]),
        };
        let params = NgdParams::new(alpha, lambda).unwrap();
        let theirs = ngd::certify(&p, params, point, None, &Default::default()).expect("CVXPY's point certifies");
        let v = theirs.certificate.vertices.as_ref().unwrap();
        assert!(v.passed && v.corners.len() == corners(&p).len(), "{tag}");
        let ours = design(&p, alpha, lambda, Objective::Feasible).unwrap();
        verify_design(&p, &ours).unwrap();
        verify_vertices(&corners(&p), lambda, &ours.y, &ours.f, &ours.k).unwrap();
        if tag == "qube" {
            assert!(rel(&ours.k, &mat(&c["K"])) < 1e-6, "{} vs {}", ours.k, mat(&c["K"]));
        }
    }
}

/// Every objective's robust design on the uncertain QUBE: the vertex LMIs re-checked
/// independently at all 16 corners, and the gain analysed by `ngdctl robust`'s own code
/// (robust::common_lyapunov: a common quadratic Lyapunov function of the corner loops at the
/// design's λ) and 3000 seeded samples of the box, each with ρ ≤ √λ. The smallest λ certified
/// over the box (robust::over_set), robust design against the nominal one, are the numbers
/// docs/theory.md (g) quotes: feasible 0.978484 against 0.983570, cost 0.980828 against
/// 0.991414, effort 0.977999 against none (the nominal effort gain has ρ = 1.0086 at a corner).
#[test]
fn every_objective_is_robust_over_the_box() {
    let nominal = plant::load(Some(Path::new(&uncertain_qube_path()))).unwrap();
    let p = nominal.robust().unwrap();
    let unc = p.uncertainty.clone().unwrap();
    let quoted = [(0.978484, Some(0.983570)), (0.980828, Some(0.991414)), (0.977999, None)];
    for (objective, (robust_lambda, nominal_lambda)) in [Objective::Feasible, cost(&p), Objective::Effort]
        .into_iter()
        .zip(quoted)
    {
        let name = objective.name();
        let d = design(&p, 0.018, 0.99, objective.clone()).unwrap();
        let dn = design(&nominal, 0.018, 0.99, objective).unwrap();
        let over = |k| robust::over_set(&nominal, &unc, k, 500).unwrap().certified_lambda;
        let (r, n) = (over(&d.k).unwrap(), over(&dn.k));
        eprintln!("{name}: certified over the box at {r} (robust design), {n:?} (nominal design)");
        assert!((r - robust_lambda).abs() < 2e-5, "{name}: {r}");
        match (n, nominal_lambda) {
            (Some(n), Some(q)) => assert!((n - q).abs() < 2e-5, "{name}: nominal {n}"),
            (None, None) => {}
            other => panic!("{name}: nominal {other:?}"),
        }
        let v = d.certificate.vertices.as_ref().expect("a robust certificate");
        assert!(v.passed && v.corners.len() == 16, "{name}");
        let eigs = verify_vertices(&corners(&p), 0.99, &d.y, &d.f, &d.k).unwrap();
        assert_eq!(eigs.len(), 16);
        // Clarabel names itself: ngd-ipm has no rows for the vertex LMIs.
        assert!(
            d.attempts
                .iter()
                .all(|a| a.settings.solver() != Some(ngd::SolverChoice::Ipm)),
            "{name}"
        );
        let loops: Vec<DMatrix<f64>> = corners(&p).iter().map(|(a, b)| a + b * &d.k).collect();
        assert!(robust::common_lyapunov(&loops, 0.99).unwrap().is_some(), "{name}");
        let x0 = &p.x0[0];
        for i in 0..3000 {
            let delta = robust::sample_delta(&unc, 0, i);
            let s = robust::evaluate(&unc, (&p.a, &p.b, &d.k), x0, 10, i, delta).unwrap();
            assert!(s.rho <= 0.99f64.sqrt(), "{name}: sample {i} rho {}", s.rho);
        }
    }
}

/// A planted non-robust gain: the nominal effort design at α = 0.018, λ = 0.99 is unstable at
/// a corner of the box (ρ = 1.0086 measured), so its point, certified on the nominal plant,
/// is refused on the robust plant, the failure naming a vertex LMI; and the robust effort
/// design is certified there. With the vertex check computed but not failing the certificate
/// (measured by disabling that line of `ngd::certify`) this test fails: `certify` returns Ok
/// with `vertices.passed = false`, every corner's block negative (down to −0.0192 at corner 9).
#[test]
fn a_planted_non_robust_gain_is_refused() {
    let nominal = plant::load(Some(Path::new(&uncertain_qube_path()))).unwrap();
    let d = design(&nominal, 0.018, 0.99, Objective::Effort).unwrap();
    assert!(d.certificate.vertices.is_none());
    let worst = corners(&nominal.robust().unwrap())
        .iter()
        .map(|(a, b)| ngdctl::linalg::spectral_radius(&(a + b * &d.k)).unwrap())
        .fold(0.0, f64::max);
    assert!(worst > 1.0, "the planted gain is unstable somewhere: {worst}");
    let point = ngd::Variables {
        y: d.y.clone(),
        f: d.f.clone(),
        sigma: d.sigma.clone(),
        m: d.m.clone(),
    };
    let robust_plant = nominal.robust().unwrap();
    let err = ngd::certify(&robust_plant, d.params, point, Some(&d.k), &Default::default()).unwrap_err();
    assert!(err.contains("vertex LMI at corner"), "{err}");
    assert!(verify_vertices(&corners(&robust_plant), 0.99, &d.y, &d.f, &d.k).is_err());
}

/// Where no robust design exists the error names a corner and the constraint (exit 5): on the
/// uncertain QUBE at λ = 0.9 Clarabel certifies infeasibility of Theorem 1 plus corner 1's
/// vertex LMI alone (measured: 12 of the 16 corners alone are infeasible; the nominal plant
/// alone is feasible at every λ).
#[test]
fn an_infeasible_robust_design_names_a_corner() {
    let dir = tempfile::tempdir().unwrap();
    let q = uncertain_qube_path();
    let args = ["design", &q, "--alpha", "0.018", "--lambda", "0.9", "--robust", "-q"];
    let err = assert_clean_failure(
        dir.path(),
        &args,
        5,
        "contraction at lambda = 0.9 at the corner pendulum_mass = ",
    );
    assert!(err.contains("Clarabel's certificate of infeasibility"), "{err}");
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "nothing written"
    );
}

/// `--robust` on a plant without `[[uncertain]]` is a one-line usage error (exit 2); with
/// --solver ipm the design is Clarabel's, and the report says so.
#[test]
fn robust_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let nominal = Path::new(env!("CARGO_MANIFEST_DIR")).join("plants/qube_servo2.toml");
    let nominal = nominal.to_str().unwrap();
    assert_clean_failure(
        dir.path(),
        &["design", nominal, "--alpha", "0.018", "--robust"],
        2,
        "--robust: ",
    );
    assert_clean_failure(
        dir.path(),
        &["design", "--alpha", "0.018", "--robust"],
        2,
        "no [[uncertain]]",
    );
    let q = uncertain_qube_path();
    let o = run_in(
        dir.path(),
        &[
            "design",
            &q,
            "--alpha",
            "0.018",
            "--robust",
            "--objective",
            "cost",
            "--solver",
            "ipm",
            "--format",
            "json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["solver"]["name"], "Clarabel");
    let r = &s["robust"];
    assert!(r["method"].as_str().unwrap().contains("ngd-ipm has no rows"));
    assert_eq!(r["corners"].as_array().unwrap().len(), 16);
    // The robust gain is certified over the box at a smaller λ than the nominal cost design
    // (measured 0.980828 and 0.991414: the nominal optimum leaves no room at the corners).
    let lam = |k: &str| r[k]["over_set"]["certified_lambda"].as_f64().unwrap();
    assert!(lam("robust_design") < 0.99 && lam("nominal_design") > lam("robust_design"));
    assert!(dir
        .path()
        .join("out/qube_servo2_uncertain/ngd-cost-alpha-0.018-robust/summary.json")
        .exists());
}

/// `--lambda min --robust`: the smallest λ with a robust design, certified at every corner;
/// measured 0.977087 on the uncertain QUBE at α = 0.018 (the nominal design at that λ is
/// certified over the box only at 0.97647, by the free common Lyapunov function).
#[test]
fn min_lambda_with_robust() {
    let p = plant::load(Some(Path::new(&uncertain_qube_path())))
        .unwrap()
        .robust()
        .unwrap();
    let m = ngd::min_lambda(&p, 0.018, &Default::default()).unwrap();
    let d = &m.design;
    assert_eq!(m.kind, ngd::MinLambdaKind::Robust);
    assert!((d.params.lambda - 0.977087).abs() < 2e-5, "{}", d.params.lambda);
    verify_vertices(&corners(&p), d.params.lambda, &d.y, &d.f, &d.k).unwrap();
    // docs/theory.md (g): the free common Lyapunov function certifies this gain lower.
    let unc = p.uncertainty.clone().unwrap();
    let free = robust::over_set(&p, &unc, &d.k, 500).unwrap().certified_lambda.unwrap();
    assert!((free - 0.95858).abs() < 5e-5, "{free}");
    // A smaller λ has no design (the bracket's lower end).
    let below = m.lower.unwrap_or(d.params.lambda * 0.999);
    assert!(design(&p, 0.018, below * 0.9999, Objective::Feasible).is_err());
}

/// `--robust --track`: the integrators of the augmented plant carry the plant's uncertainty
/// (no parameter moves C, so A_z(δ) = [[A(δ), 0], [−Ts C_t, I]], B_z(δ) = [[B(δ)], [0]]), and
/// the written gain contracts at every corner of the box: ρ ≤ √λ recomputed here from the
/// plant file's A_i, B_i and gain.csv (λ = 0.995: at 0.99 the box has no common design with
/// the integrator, measured exit 5). Before the integrators kept the uncertainty, `--track`
/// dropped it and `--robust` refused the plant ("declares no [[uncertain]] parameters").
#[test]
fn robust_tracking_design_contracts_at_every_corner() {
    let dir = tempfile::tempdir().unwrap();
    let q = uncertain_qube_path();
    let o = run_in(
        dir.path(),
        &[
            "design", &q, "--alpha", "0.018", "--lambda", "0.995", "--robust", "--track", "theta", "--out", "r",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let (_, k) = read_csv_matrix(&dir.path().join("r/gain.csv"));
    assert_eq!(k.ncols(), 5);
    let p = plant::load(Some(Path::new(&q))).unwrap().robust().unwrap();
    let ts = p.sample_time;
    let mut worst: f64 = 0.0;
    for (a, b) in corners(&p) {
        let az = DMatrix::from_fn(5, 5, |i, j| match (i < 4, j < 4) {
            (true, true) => a[(i, j)],
            (false, true) if j == 0 => -ts,
            (false, false) => 1.0,
            _ => 0.0,
        });
        let bz = DMatrix::from_fn(5, 1, |i, _| if i < 4 { b[(i, 0)] } else { 0.0 });
        worst = worst.max(ngdctl::linalg::spectral_radius(&(&az + &bz * &k)).unwrap());
    }
    assert!(worst <= 0.995f64.sqrt(), "worst corner rho {worst}");
    assert!(worst > 0.99, "{worst}");
}
