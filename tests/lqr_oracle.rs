//! The LQR baseline against independent references: tests/fixtures/dare.json, made by
//! tools/make_fixtures.py with scipy.linalg.solve_discrete_are (P) and python-control's
//! dlqr (K_python, for u = −K x). Each case stores A, B, Q, R, P, K (ngdctl's sign,
//! u = K x, K = −(R + BᵀPB)⁻¹BᵀPA) and K_python = −K.

use crate::common::*;
use nalgebra::DMatrix;
use ngdctl::riccati::{dare, dare_residual, DareOptions, LqrWeights, Method};

/// Agreement required with the fixtures, ‖X − X_ref‖_F / ‖X_ref‖_F.
const REL_TOL: f64 = 1e-9;

struct Case {
    name: String,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    w: LqrWeights,
    p: DMatrix<f64>,
    k: DMatrix<f64>,
    k_python: DMatrix<f64>,
}

fn cases() -> Vec<Case> {
    let f = fixture("dare.json");
    f["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| Case {
            name: c["name"].as_str().unwrap().to_string(),
            a: mat(&c["A"]),
            b: mat(&c["B"]),
            w: LqrWeights {
                q: mat(&c["Q"]),
                r: mat(&c["R"]),
                n: None,
            },
            p: mat(&c["P"]),
            k: mat(&c["K"]),
            k_python: mat(&c["K_python"]),
        })
        .collect()
}

#[test]
fn fixture_covers_the_paper_and_random_plants() {
    let names: Vec<String> = cases().into_iter().map(|c| c.name).collect();
    for want in ["qube_q0.001_r100", "qube_q1_r1", "qube_q5000_r0.001"] {
        assert!(names.iter().any(|n| n == want), "{want} missing from {names:?}");
    }
    let dims: Vec<usize> = cases()
        .iter()
        .filter(|c| c.name.starts_with("random"))
        .map(|c| c.a.nrows())
        .collect();
    assert_eq!(dims, [2, 3, 5, 8, 12, 20, 30, 50]);
}

#[test]
fn p_and_k_match_scipy_and_python_control_for_every_case() {
    for method in [Method::Doubling, Method::Plain] {
        for c in cases() {
            let sol = dare(&c.a, &c.b, &c.w, method, &DareOptions::default())
                .unwrap_or_else(|e| panic!("{} ({method}): {e}", c.name));
            let (dp, dk) = (rel(&sol.p, &c.p), rel(&sol.k, &c.k));
            assert!(dp <= REL_TOL, "{} ({method}): P differs by {dp:e}", c.name);
            assert!(dk <= REL_TOL, "{} ({method}): K differs by {dk:e}", c.name);
            // Sign convention: python-control's gain is −K.
            let dpy = rel(&(-&sol.k), &c.k_python);
            assert!(dpy <= REL_TOL, "{} ({method}): −K vs K_python {dpy:e}", c.name);
            assert!(sol.closed_loop_radius < 1.0, "{}", c.name);
        }
    }
}

/// README: "the paper's three weight pairs reach relative residuals ≤ 1e-13".
#[test]
fn paper_pairs_reach_1e_13_and_the_slow_case_needs_few_passes() {
    for c in cases().into_iter().filter(|c| c.name.starts_with("qube_")) {
        let sol = dare(&c.a, &c.b, &c.w, Method::Doubling, &DareOptions::default()).unwrap();
        // The reported residual, and the same quantity recomputed by the library function.
        assert!(sol.residual <= 1e-13, "{}: residual {:e}", c.name, sol.residual);
        let again = dare_residual(&c.a, &c.b, &c.w.q, &c.w.r, &sol.p).unwrap();
        assert!(again <= 1e-13, "{}: recomputed residual {again:e}", c.name);
        assert_eq!(sol.method, Method::Doubling);
        if c.name == "qube_q0.001_r100" {
            // Closed-loop pole 0.99984: the plain iteration needs ~45 000 steps here.
            assert!(sol.passes < 40, "{} doubling passes", sol.passes);
        }
        eprintln!(
            "{}: {} passes, {} Newton steps, residual {:.3e} (before Newton {:.3e})",
            c.name, sol.passes, sol.newton_steps, sol.residual, sol.residual_before_newton
        );
    }
}

#[test]
fn plain_iteration_on_the_paper_pairs_also_reaches_1e_12() {
    for c in cases().into_iter().filter(|c| c.name.starts_with("qube_")) {
        let sol = dare(&c.a, &c.b, &c.w, Method::Plain, &DareOptions::default()).unwrap();
        assert!(sol.residual <= 1e-12, "{}: residual {:e}", c.name, sol.residual);
        assert!(rel(&sol.p, &c.p) <= REL_TOL, "{}", c.name);
    }
}
