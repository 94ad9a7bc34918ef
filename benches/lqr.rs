//! LQR: riccati::dare (structured doubling + Newton–Kleinman–Hewer polish, input checks
//! included) on the bundled plant (Q = I, R = 1) and on the random plants of
//! bench/problems/lqr_random.json (n = 4, 16, 64, 128; Q = I, R = I), as bench/compare.py runs
//! SciPy's solve_discrete_are and python-control's dlqr on them. The relative residual
//! ‖F(P) − P‖_F/‖P‖_F ≤ 1e-12 is asserted once per problem, outside the timing loop.
//! `lqr/doubling_tol1e-13` repeats the random plants with the default tolerance of before
//! (1e-13, now 1e-15), for the cost of the tighter default. `lqr/darex/<case>` times the
//! default solve of each DAREX case of tests/fixtures/darex.json (SciPy's test suite), whose
//! residual is asserted against SciPy's tolerance in tests/darex.rs.
//!
//!     cargo bench --bench lqr
// criterion_main! below defines an undocumented `pub fn main`.
#![allow(missing_docs)]

mod common;

use common::mat;
use common::{root, write_accuracy};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use nalgebra::DMatrix;
use ngdctl::riccati::{self, DareOptions, LqrWeights, Method};
use serde_json::{json, Value};
use std::hint::black_box;
use std::time::Duration;

fn cases() -> Vec<(String, DMatrix<f64>, DMatrix<f64>, LqrWeights)> {
    let qube = ngdctl::plant::load(None).unwrap();
    let mut v = vec![(
        "qube_servo2".to_string(),
        qube.a.clone(),
        qube.b.clone(),
        LqrWeights {
            q: DMatrix::identity(4, 4),
            r: DMatrix::identity(1, 1),
            n: None,
        },
    )];
    let text =
        std::fs::read_to_string(root().join("bench/problems/lqr_random.json")).expect("bench/problems/lqr_random.json");
    let doc: Value = serde_json::from_str(&text).unwrap();
    for c in doc["cases"].as_array().unwrap() {
        let (n, m) = (c["n"].as_u64().unwrap() as usize, c["m"].as_u64().unwrap() as usize);
        let w = LqrWeights {
            q: DMatrix::identity(n, n) * c["q"].as_f64().unwrap(),
            r: DMatrix::identity(m, m) * c["r"].as_f64().unwrap(),
            n: None,
        };
        v.push((c["name"].as_str().unwrap().to_string(), mat(&c["A"]), mat(&c["B"]), w));
    }
    v
}

/// The DAREX cases of tests/fixtures/darex.json that carry SciPy's test tolerance.
fn darex_cases() -> Vec<(String, DMatrix<f64>, DMatrix<f64>, LqrWeights)> {
    let text = std::fs::read_to_string(root().join("tests/fixtures/darex.json")).expect("tests/fixtures/darex.json");
    let doc: Value = serde_json::from_str(&text).unwrap();
    doc["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c.get("scipy_test_tolerance").is_some())
        .map(|c| {
            let w = LqrWeights {
                q: mat(&c["Q"]),
                r: mat(&c["R"]),
                n: None,
            };
            (c["name"].as_str().unwrap().to_string(), mat(&c["A"]), mat(&c["B"]), w)
        })
        .collect()
}

fn lqr(c: &mut Criterion) {
    let opts = DareOptions::default();
    let mut group = c.benchmark_group("lqr");
    for (name, a, b, w) in darex_cases() {
        group.sample_size(30).measurement_time(Duration::from_secs(2));
        let sol = riccati::dare(&a, &b, &w, Method::Doubling, &opts).unwrap();
        write_accuracy(
            &format!("darex_{name}"),
            json!({"residual": sol.residual, "method": sol.method, "passes": sol.passes, "newton_steps": sol.newton_steps}),
        );
        group.bench_with_input(BenchmarkId::new("darex", &name), &(a, b, w), |bch, (a, b, w)| {
            bch.iter(|| black_box(riccati::dare(black_box(a), b, w, Method::Doubling, &opts).unwrap()))
        });
    }
    let old = DareOptions {
        tol: 1e-13,
        ..DareOptions::default()
    };
    for (name, a, b, w) in cases() {
        let n = a.nrows();
        group
            .sample_size(if n >= 64 { 20 } else { 50 })
            .measurement_time(Duration::from_secs(if n >= 64 { 6 } else { 3 }));
        group.bench_with_input(
            BenchmarkId::new("doubling_tol1e-13", &name),
            &(a, b, w),
            |bch, (a, b, w)| bch.iter(|| black_box(riccati::dare(black_box(a), b, w, Method::Doubling, &old).unwrap())),
        );
    }
    for (name, a, b, w) in cases() {
        let n = a.nrows();
        group
            .sample_size(if n >= 64 { 20 } else { 50 })
            .measurement_time(Duration::from_secs(if n >= 64 { 6 } else { 3 }));
        let mut checked = false;
        group.bench_with_input(BenchmarkId::new("doubling", &name), &(a, b, w), |bch, (a, b, w)| {
            if !checked {
                let sol = riccati::dare(a, b, w, Method::Doubling, &opts).unwrap();
                let res = riccati::dare_residual(a, b, &w.q, &w.r, &sol.p).unwrap();
                assert!(res <= 1e-12, "{name}: relative residual {res:e} > 1e-12");
                write_accuracy(&format!("lqr_{name}"), json!({"residual": res, "passes": sol.passes, "newton_steps": sol.newton_steps, "closed_loop_radius": sol.closed_loop_radius}));
                checked = true;
            }
            bch.iter(|| black_box(riccati::dare(black_box(a), b, w, Method::Doubling, &opts).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, lqr);
criterion_main!(benches);
