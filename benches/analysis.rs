//! The cost of the analysis ngdctl adds to every design: the stability margins at the plant
//! input (`margins::analyse`, run by design, lqr, certify and compare for every controller)
//! against the NGD design itself on the bundled plant, and the robust analysis of
//! `ngdctl robust` on plants/qube_servo2_uncertain.toml (n = 4, 16 corners): the common
//! quadratic Lyapunov certificate at λ = 0.99, the bisection for the smallest certified λ, and
//! one batch of 1000 seeded samples (ρ and the peak input over 500 steps from the first x0),
//! so that 10⁵ samples cost 100 × that batch per core.
//!
//!     cargo bench --bench analysis
// criterion_main! below defines an undocumented `pub fn main`.
#![allow(missing_docs)]

mod common;

use common::root;
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};
use nalgebra::DMatrix;
use ngdctl::ngd::{self, DesignOptions, NgdParams};
use ngdctl::{margins, plant, robust};
use std::hint::black_box;
use std::time::Duration;

/// The samples of one batch (docs/benchmarks.md scales it to 10⁵).
const BATCH: u64 = 1000;
/// `ngdctl robust`'s default horizon (`--steps`).
const STEPS: usize = 500;

fn margins_vs_design(c: &mut Criterion) {
    let p = plant::load(None).unwrap();
    let params = NgdParams::new(0.018, 0.99).unwrap();
    let opts = DesignOptions::default();
    let k = ngd::design(&p, params, &opts).unwrap().k.clone();
    let mut group = c.benchmark_group("analysis");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    group.bench_function("design_qube_alpha0.018", |b| {
        b.iter(|| black_box(ngd::design(black_box(&p), params, &opts).unwrap()))
    });
    group.bench_function("margins_qube_alpha0.018", |b| {
        b.iter(|| black_box(margins::analyse(&p.a, &p.b, black_box(&k), p.sample_time, &p.inputs).unwrap()))
    });
    group.finish();
}

fn robust_analysis(c: &mut Criterion) {
    let path = root().join("plants/qube_servo2_uncertain.toml");
    let p = plant::load(Some(&path)).unwrap();
    let unc = p.uncertainty.clone().expect("[[uncertain]] tables");
    let k = ngd::design(&p, NgdParams::new(0.018, 0.99).unwrap(), &DesignOptions::default())
        .unwrap()
        .k
        .clone();
    let acl: Vec<DMatrix<f64>> = unc
        .corners()
        .iter()
        .map(|d| {
            let (a, b) = unc.plant_at(&p.a, &p.b, d);
            a + b * &k
        })
        .collect();
    let mut group = c.benchmark_group("robust");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(2));
    group.bench_function("certificate_lambda0.99", |b| {
        b.iter(|| {
            black_box(
                robust::common_lyapunov(black_box(&acl), 0.99)
                    .unwrap()
                    .expect("certified"),
            )
        })
    });
    group.bench_function("smallest_lambda", |b| {
        b.iter(|| {
            black_box(
                robust::smallest_common_lambda(black_box(&acl))
                    .unwrap()
                    .expect("certified"),
            )
        })
    });
    group.bench_function("samples_1000", |b| {
        b.iter(|| {
            for i in 0..BATCH {
                let delta = robust::sample_delta(&unc, 0, i);
                black_box(robust::evaluate(&unc, (&p.a, &p.b, &k), &p.x0[0], STEPS, i, delta).unwrap());
            }
        })
    });
    group.finish();
}

criterion_group!(benches, margins_vs_design, robust_analysis);
criterion_main!(benches);
