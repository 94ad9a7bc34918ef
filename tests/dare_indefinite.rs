//! The DARE solver on what SciPy's `solve_discrete_are` solves beyond an LQR cost (issue 31):
//! indefinite Q, R or joint weight [[Q, N], [Nᵀ, R]], and a nonsingular E (the generalized
//! DARE EᵀPE = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ)). tests/fixtures/
//! dare_indefinite.json, made by `tools/make_fixtures.py --only dare_indefinite`, holds
//! python-control's mateqn_test.py cases (test_dare, test_dare_g, test_dare_g2) and random
//! indefinite weights, with SciPy's P where SciPy returns a stabilizing solution, the
//! eigenvalues inside the unit circle of SciPy's extended pencil (scipy.linalg.eig), and
//! `expect = infeasible` where that pencil has an eigenvalue on the unit circle.
//!
//! Required of ngdctl, for the default method, the robust path and the pencil:
//! - a case to solve: the generalized residual ≤ 1e-11 (recomputed here; the reported one
//!   ≤ max(1e-12, 10× SciPy's)), ρ < 1, the
//!   closed-loop eigenvalues those of the pencil (1e-9), P within 1e-9 of SciPy's where SciPy
//!   has one (cases where SciPy's own symplectic check fails are solved too);
//! - an infeasible case: [`Error::Infeasible`] (exit 5), never a result.

use crate::common::*;
use nalgebra::{Complex, DMatrix};
use ngdctl::riccati::{dare_generalized, DareOptions, DareSolution, LqrWeights, Method};
use ngdctl::Error;
use serde_json::Value;

fn cases() -> Vec<Value> {
    fixture("dare_indefinite.json")["cases"].as_array().unwrap().clone()
}

fn weights(c: &Value) -> LqrWeights {
    LqrWeights {
        q: mat(&c["Q"]),
        r: mat(&c["R"]),
        n: c.get("N").map(mat),
    }
}

fn solve(c: &Value, method: Method) -> ngdctl::Result<DareSolution> {
    let e = c.get("E").map(mat);
    dare_generalized(
        &mat(&c["A"]),
        &mat(&c["B"]),
        e.as_ref(),
        &weights(c),
        method,
        &DareOptions::default(),
    )
}

/// ‖F(P) − EᵀPE‖_F / ‖EᵀPE‖_F, written out with an LU solve.
fn generalized_residual(c: &Value, p: &DMatrix<f64>) -> f64 {
    let (a, b, w) = (mat(&c["A"]), mat(&c["B"]), weights(c));
    let n = a.nrows();
    let e = c.get("E").map(mat).unwrap_or_else(|| DMatrix::identity(n, n));
    let cross = w.cross();
    let g = b.transpose() * p * &a + cross.transpose();
    let x = (&w.r + b.transpose() * p * &b).lu().solve(&g).unwrap();
    let f = &w.q + a.transpose() * p * &a - g.transpose() * x;
    let ete = e.transpose() * p * e;
    (f - &ete).norm() / ete.norm()
}

fn eigs(v: &Value) -> Vec<Complex<f64>> {
    let re = v["re"].as_array().unwrap();
    let im = v["im"].as_array().unwrap();
    re.iter()
        .zip(im)
        .map(|(r, i)| Complex::new(r.as_f64().unwrap(), i.as_f64().unwrap()))
        .collect()
}

/// Every eigenvalue of `x` within `tol` of a distinct one of `y`.
fn same_spectrum(x: &[Complex<f64>], y: &[Complex<f64>], tol: f64) -> bool {
    let mut left = y.to_vec();
    x.len() == y.len()
        && x.iter().all(|z| {
            let (i, d) = left
                .iter()
                .enumerate()
                .map(|(i, w)| (i, (z - w).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            left.remove(i);
            d <= tol
        })
}

const METHODS: [Method; 3] = [Method::Doubling, Method::Newton, Method::Pencil];

#[test]
fn fixture_covers_every_kind() {
    let cs = cases();
    let count = |f: &dyn Fn(&Value) -> bool| cs.iter().filter(|c| f(c)).count();
    assert!(count(&|c| c["expect"] == "infeasible") >= 4);
    assert!(count(&|c| c["expect"] == "solve" && c["P_scipy"].is_null()) >= 4);
    assert!(count(&|c| c.get("E").is_some()) >= 6);
    assert!(count(&|c| c["joint_min_eig"].as_f64().unwrap() < -0.1) >= 15);
    assert!(count(&|c| c["q_min_eig"].as_f64().unwrap() < -0.1) >= 10);
}

#[test]
fn solvable_cases_match_scipy_for_every_method() {
    let mut produced = std::collections::BTreeMap::<String, usize>::new();
    for c in cases().iter().filter(|c| c["expect"] == "solve") {
        let name = c["name"].as_str().unwrap();
        let want = eigs(&c["closed_loop_eigenvalues"]);
        for method in METHODS {
            let sol = solve(c, method).unwrap_or_else(|e| panic!("{name} ({method}): {e}"));
            *produced.entry(format!("{method}->{}", sol.method)).or_default() += 1;
            // The residual's rounding floor grows with cond(R + BᵀPB) (1.2e4 on random_Q_scipy_1,
            // where SciPy's own residual is 5.4e-14): 1e-11 recomputed, and the reported one
            // within 10× SciPy's.
            let res = generalized_residual(c, &sol.p);
            assert!(res <= 1e-11, "{name} ({method}): residual {res:e}");
            let target = c["residual_scipy"].as_f64().map_or(1e-12, |r| (10.0 * r).max(1e-12));
            assert!(
                sol.residual <= target,
                "{name} ({method}): reported residual {:e} > {target:e}",
                sol.residual
            );
            assert!(sol.closed_loop_radius < 1.0, "{name} ({method})");
            assert!(
                same_spectrum(&sol.eigenvalues, &want, 1e-9),
                "{name} ({method}): eigenvalues {:?} vs the pencil's {want:?}",
                sol.eigenvalues
            );
            assert!(sol.p == sol.p.transpose(), "{name}: P symmetric");
            if !c["P_scipy"].is_null() {
                let dp = rel(&sol.p, &mat(&c["P_scipy"]));
                assert!(dp <= 1e-9, "{name} ({method}): P differs from SciPy's by {dp:e}");
                let k_ref = mat(&c["K"]);
                let dk = (&sol.k - &k_ref).amax() / k_ref.amax().max(1.0);
                assert!(dk <= 1e-9, "{name} ({method}): K differs by {dk:e}");
            }
        }
    }
    // Which method produced P, per requested method (printed with --nocapture).
    println!("requested->produced: {produced:?}");
}

#[test]
fn infeasible_cases_are_exit_5_for_every_method() {
    for c in cases().iter().filter(|c| c["expect"] == "infeasible") {
        let name = c["name"].as_str().unwrap();
        for method in METHODS {
            match solve(c, method) {
                Err(e @ Error::Infeasible(_)) => {
                    assert_eq!(e.exit_code(), 5);
                    assert!(
                        e.to_string().contains("no stabilizing DARE solution exists"),
                        "{name}: {e}"
                    );
                }
                other => panic!("{name} ({method}): expected infeasible, got {other:?}"),
            }
        }
    }
}

#[test]
fn generalized_e_is_the_scaled_standard_problem() {
    // E = cI: EᵀPE = c²P, so P(E) = P(A/c, B/c)/c² exactly, with the same gain.
    let c = cases().into_iter().find(|c| c["name"] == "mateqn_dare_1").unwrap();
    let (a, b, w) = (mat(&c["A"]), mat(&c["B"]), weights(&c));
    let e = DMatrix::identity(2, 2) * 3.0;
    let opts = DareOptions::default();
    let gen = dare_generalized(&a, &b, Some(&e), &w, Method::Doubling, &opts).unwrap();
    let std = dare_generalized(&(&a / 3.0), &(&b / 3.0), None, &w, Method::Doubling, &opts).unwrap();
    assert!(
        rel(&(gen.p.clone() * 9.0), &std.p) <= 1e-13,
        "{:e}",
        rel(&(gen.p * 9.0), &std.p)
    );
    assert!(rel(&gen.k, &std.k) <= 1e-13);
}

#[test]
fn a_bad_e_is_a_usage_error() {
    let c = cases().into_iter().find(|c| c["name"] == "mateqn_dare_1").unwrap();
    let (a, b, w) = (mat(&c["A"]), mat(&c["B"]), weights(&c));
    let opts = DareOptions::default();
    for (e, want) in [
        (DMatrix::zeros(2, 2), "E is singular"),
        (DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]), "E is singular"),
        (DMatrix::identity(3, 3), "E is 3x3, expected 2x2"),
        (DMatrix::from_element(2, 2, f64::NAN), "E has a non-finite entry"),
    ] {
        match dare_generalized(&a, &b, Some(&e), &w, Method::Doubling, &opts) {
            Err(err @ Error::Usage(_)) => assert!(err.to_string().contains(want), "{err}"),
            other => panic!("expected a usage error ({want}), got {other:?}"),
        }
    }
}
