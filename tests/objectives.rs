//! Design objectives (docs/theory.md (f)): the cost and effort optima, what they guarantee on
//! the written numbers, that the cost design does not depend on α, and the command line's
//! objective options and errors.

use crate::common::*;
use nalgebra::DMatrix;
use ngdctl::ngd::{self, NgdDesign, NgdParams, Objective};
use ngdctl::{linalg, plant, riccati};

fn qube() -> plant::Plant {
    plant::load(None).unwrap()
}

fn cost_weights(n: usize, m: usize) -> riccati::LqrWeights {
    riccati::LqrWeights::new(DMatrix::identity(n, n), DMatrix::identity(m, m))
}

fn design(p: &plant::Plant, alpha: f64, lambda: f64, objective: Objective) -> NgdDesign {
    let opts = ngd::DesignOptions {
        objective,
        ..Default::default()
    };
    ngd::design(p, NgdParams::new(alpha, lambda).unwrap(), &opts).unwrap()
}

/// |a − b| / |b|.
fn close(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The numbers docs/theory.md (f) quotes for the bundled plant, and what the bound
/// guarantees on the written point: Y ⪰ Σ∞ (an independent Lyapunov solve), the bound above
/// the true cost, the true cost above LQR's optimum.
#[test]
fn cost_design_on_the_bundled_plant_bounds_its_true_cost() {
    let p = qube();
    let d = design(&p, 0.018, 0.99, Objective::Cost(cost_weights(4, 1)));
    let c = d
        .achieved
        .as_ref()
        .and_then(|a| a.cost.clone())
        .expect("a cost design reports its cost");
    assert!(close(c.bound, 5.35595) < 2e-6, "bound {}", c.bound);
    // The true cost is a function of K, which the solver fixes to ~1e-5 (it moves by 3.9e-6
    // with the OpenBLAS backend); the bound is the optimum's value, fixed to ~1e-7.
    assert!(close(c.true_cost, 0.979855) < 2e-5, "true cost {}", c.true_cost);
    assert!(close(c.lqr_optimum, 0.805453) < 2e-6, "LQR {}", c.lqr_optimum);
    assert!(close(c.price, 1.2165) < 1e-4, "price {}", c.price);
    // Independently: Σ∞ from the Lyapunov equation, Y − Σ∞ ⪰ 0, the bound and true cost.
    let acl = &p.a + &p.b * &d.k;
    let sinf = linalg::dlyap(&acl, &p.w).unwrap();
    let gap = linalg::min_eigenvalue_sym(&linalg::symmetrize(&(&d.y - &sinf))).unwrap();
    assert!(gap > 0.0, "Y - Sigma_inf has eigenvalue {gap:e}");
    let kyk = (&d.k * &d.y * d.k.transpose())[(0, 0)];
    assert!(close(c.bound, d.y.trace() + kyk) < 1e-12);
    let true_cost = sinf.trace() + (&d.k * &sinf * d.k.transpose())[(0, 0)];
    assert!(close(c.true_cost, true_cost) < 1e-9);
    assert!(c.bound > c.true_cost && c.true_cost > c.lqr_optimum);
    assert!(c.bound_lmi_min_eig > 0.0, "{}", c.bound_lmi_min_eig);
    // The optimum lies on (L1)'s boundary, stepped back by the margin: ρ² = λ(1 − δ).
    let rho2 = d.certificate.spectral_radius.powi(2);
    assert!(
        rho2 < 0.99 && close(rho2, 0.99 * (1.0 - ngd::sdp::OBJECTIVE_MARGIN)) < 1e-7,
        "rho^2 {rho2}"
    );
    assert!(d.certificate.passed);
}

/// docs/theory.md (f): for α ≤ 1/4 the cost program does not involve α, so the gains at
/// α = 0.01, 0.018 and 0.1 are one optimum, to the solver's accuracy (Clarabel, tolerance
/// 1e-9: K moves by ~6e-6 relative between solves). At α = 0.3 Σ ⪰ W may bind and is not
/// compared.
#[test]
fn cost_design_does_not_depend_on_alpha() {
    let p = qube();
    let at = |alpha| design(&p, alpha, 0.99, Objective::Cost(cost_weights(4, 1)));
    let base = at(0.018);
    let j0 = base.achieved.as_ref().unwrap().value;
    for alpha in [0.01, 0.1] {
        let d = at(alpha);
        let j = d.achieved.as_ref().unwrap().value;
        assert!(close(j, j0) < 1e-6, "alpha {alpha}: J {j} vs {j0}");
        assert!(rel(&d.k, &base.k) < 2e-5, "alpha {alpha}: K {} vs {}", d.k, base.k);
    }
}

/// The effort program's guarantee holds for the written numbers and bounds the simulated
/// response (without limits the scale is 1, volts). Its value is not compared: the infimum
/// is not attained (tools/README.md), which is why the command line does not offer it.
#[test]
fn effort_design_guarantees_its_peak_and_the_response_stays_below_it() {
    let p = qube();
    let d = design(&p, 0.018, 0.99, Objective::Effort);
    let a = d.achieved.as_ref().unwrap();
    let e = a.effort.as_ref().unwrap();
    assert_eq!(e.scales, vec![1.0]);
    let tr = ngdctl::sim::from_x0(&p, &d.k, 2000);
    let sim = tr.inputs.amax();
    assert!(
        sim <= e.guaranteed_peak[0],
        "simulated {sim} > guaranteed {}",
        e.guaranteed_peak[0]
    );
    // Independently: x0ᵀ Y⁻¹ x0 ≤ 1 and √(x0ᵀPx0 · kYkᵀ) is the reported peak.
    let x0 = &p.x0[0];
    let c = (x0.transpose() * d.y.clone().try_inverse().unwrap() * x0)[(0, 0)];
    assert!(c <= 1.0 + 1e-9, "x0' P x0 = {c}");
    let peak = (c * (&d.k * &d.y * d.k.transpose())[(0, 0)]).sqrt();
    assert!(close(peak, e.guaranteed_peak[0]) < 1e-9);
}

#[test]
fn the_command_line_names_the_objective_it_answered() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["design", "--alpha", "0.018", "--objective", "cost"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("objective: cost"), "{out}");
    assert!(out.contains("price of the NGD structure (true / LQR): 1.21"), "{out}");
    let s = summary(&dir.path().join("out/qube_servo2/ngd-cost-alpha-0.018"));
    assert_eq!(s["objective"], "cost");
    assert!(close(s["achieved"]["cost"]["bound"].as_f64().unwrap(), 5.35595) < 2e-6);
    let o = run_in(dir.path(), &["design", "--alpha", "0.018", "--out", "f"]);
    let (out, _) = text(&o);
    assert!(
        out.contains("objective: feasible. Theorem 1 alone is a feasibility problem"),
        "{out}"
    );
    assert_eq!(summary(&dir.path().join("f"))["objective"], "feasible");
}

#[test]
fn fastest_without_limits_has_no_finite_answer_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["design", "--alpha", "0.018", "--objective", "fastest"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        out.contains("no finite answer") && out.contains("infimum is 0"),
        "{out}"
    );
    assert!(tree(dir.path()).is_empty(), "{:?}", tree(dir.path()));
    let o = run_in(
        dir.path(),
        &[
            "design",
            "--alpha",
            "0.018",
            "--objective",
            "fastest",
            "--format",
            "json",
        ],
    );
    let v: serde_json::Value = serde_json::from_str(&text(&o).0).unwrap();
    assert_eq!(v["answer"], "none");
    assert!(v["lambda"].is_null());
}

#[test]
fn fastest_with_a_limit_is_the_bisection_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[
            "design",
            "--alpha",
            "0.018",
            "--objective",
            "fastest",
            "--u-max",
            "10",
            "--out",
            "r",
            "--quiet",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s = summary(&dir.path().join("r"));
    assert_eq!(s["objective"], "fastest");
    assert!(s["lambda_min_bisection"].is_object(), "{s}");
}

#[test]
fn bad_objective_combinations_are_one_line_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["--cost", "Q=I"],
            "--cost: weights the cost objective, but --objective is feasible",
        ),
        (
            &["--objective", "cost", "--lambda", "min"],
            "--lambda min asks for the fastest design",
        ),
        (
            &["--objective", "fastest", "--lambda", "0.9"],
            "--objective fastest looks for the smallest λ itself",
        ),
        (
            &["--objective", "cost", "--formulation", "full"],
            "--formulation: applies to --objective feasible only",
        ),
        (&["--objective", "cost", "--cost", "Q=abc"], "--cost"),
        (&["--objective", "effort"], "invalid value 'effort' for '--objective"),
    ];
    for (extra, want) in cases {
        let mut args = vec!["design", "--alpha", "0.018"];
        args.extend_from_slice(extra);
        assert_clean_failure(dir.path(), &args, 2, want);
    }
    assert_clean_failure(
        dir.path(),
        &["compare", "--objective", "fastest"],
        2,
        "--objective fastest: compare designs every controller at one λ",
    );
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A fixture case's plant: A, B, W, limits and x0 as stored.
fn fixture_plant(c: &serde_json::Value) -> plant::Plant {
    let mut p = qube();
    p.a = mat(&c["A"]);
    p.b = mat(&c["B"]);
    p.w = mat(&c["W"]);
    let (n, m) = (p.a.nrows(), p.b.ncols());
    let limit = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::INFINITY);
    p.limits.inputs = c["input_limits"]
        .as_array()
        .map_or(vec![], |v| v.iter().map(limit).collect());
    p.limits.states = c["state_limits"]
        .as_array()
        .map_or(vec![], |v| v.iter().map(limit).collect());
    p.x0 = c["x0"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| nalgebra::DVector::from_iterator(n, x.as_array().unwrap().iter().map(|v| v.as_f64().unwrap())))
        .collect();
    p.states = (0..n).map(|i| format!("x{i}")).collect();
    p.inputs = (0..m).map(|i| format!("u{i}")).collect();
    p.uncontrollable = Vec::new();
    p
}

/// The cost optimum against CVXPY + Clarabel (tests/fixtures/objectives.json: the same
/// program without ngdctl's margin δ = 1e-6 on λ and W, KKT-polished to 1e-13): on the
/// bundled plant's cost cases at λ = 0.99 (four α, diagonal weights, a cross term) the
/// objective agrees to 3e-5 relative (the margin moves it by 1.0e-5 where (L1) binds; 2.8e-5
/// for Q = diag(1,1,10,10)) and K to 2e-5. The other plants and λ = 0.9 are not yet solved to
/// a certified point by Clarabel on this program (the certificate refuses them, exit 7).
#[test]
fn cost_optima_match_cvxpy() {
    let fx = fixture("objectives.json");
    let mut worst = (0.0f64, 0.0f64);
    for c in fx["cases"].as_array().unwrap() {
        if c["objective"] != "cost" || c["limits_active"] == true || c["lambda"] != 0.99 || c["plant"] != "qube_servo2"
        {
            continue;
        }
        let p = fixture_plant(c);
        let mut w = riccati::LqrWeights::new(mat(&c["Q"]), mat(&c["R"]));
        w.n = Some(mat(&c["N"]));
        let alpha = c["alpha"].as_f64().unwrap();
        let lambda = c["lambda"].as_f64().unwrap();
        let opts = ngd::DesignOptions {
            objective: Objective::Cost(w),
            ..Default::default()
        };
        let d = match ngd::design(&p, NgdParams::new(alpha, lambda).unwrap(), &opts) {
            Ok(d) => d,
            Err(e) => panic!("{}: {e}", c["name"]),
        };
        let j = d.achieved.as_ref().unwrap().value;
        let want = c["objective_value"].as_f64().unwrap();
        let dk = rel(&d.k, &mat(&c["K"]));
        println!("{}: J {j} vs {want} ({:.1e}), K {dk:.1e}", c["name"], close(j, want));
        worst = (worst.0.max(close(j, want)), worst.1.max(dk));
    }
    println!("worst: J {:.1e}, K {:.1e}", worst.0, worst.1);
    assert!(worst.0 < 3e-5 && worst.1 < 2e-5, "{worst:?}");
}
