//! NGD designs (ngd::design: build, Clarabel solve, polish, certificate) on the bundled
//! plant and on the random plants bench/problems/ngd_random_n{4,8,16,24,32}.toml (made by
//! `python3 bench/compare.py --make-plants`), in both formulations; and the 1000-point α
//! sweep (0.005 to 0.05) on the bundled plant through `ngd::sweep::run_grid` (what `ngdctl sweep` runs).
//!
//!     cargo bench --bench ngd                      # everything
//!     cargo bench --bench ngd -- random_n24        # one plant (criterion filter)
//!
//! Environment: NGDCTL_BENCH_MAX_N (largest random plant, default 32),
//! NGDCTL_BENCH_THREADS (Clarabel max_threads for the single designs, default 0 = all
//! cores, as `ngdctl design`).
// criterion_main! below defines an undocumented `pub fn main`.
#![allow(missing_docs)]

mod common;

use common::{env_usize, root, write_accuracy};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode};
use ngdctl::ngd::{self, DesignOptions, Formulation, NgdParams};
use ngdctl::plant::{self, Plant};
use serde_json::json;
use std::hint::black_box;
use std::time::Duration;

const ALPHA: f64 = 0.01;
const LAMBDA: f64 = 0.99;
const SIZES: [usize; 5] = [4, 8, 16, 24, 32];
const FORMS: [(Formulation, &str); 2] = [(Formulation::Full, "full"), (Formulation::Reduced, "reduced")];
/// The single designs: (criterion name, formulation, DesignOptions::iterative_refinement).
/// `full_norefine` is the full formulation with Clarabel's iterative refinement off (not the
/// default for it, see DesignOptions::iterative_refinement).
const VARIANTS: [(&str, Formulation, Option<bool>); 3] = [
    ("full", Formulation::Full, None),
    ("reduced", Formulation::Reduced, None),
    ("full_norefine", Formulation::Full, Some(false)),
];

fn plants() -> Vec<Plant> {
    let max_n = env_usize("NGDCTL_BENCH_MAX_N", 32);
    let mut v = vec![plant::load(None).expect("bundled plant")];
    for n in SIZES.into_iter().filter(|&n| n <= max_n) {
        let path = root().join(format!("bench/problems/ngd_random_n{n}.toml"));
        v.push(plant::load(Some(&path)).unwrap_or_else(|e| panic!("{}: {e}", path.display())));
    }
    v
}

/// The certificate of one design, for the accuracy columns of bench/compare.py.
fn record(name: &str, d: &ngd::NgdDesign) {
    let c = &d.certificate;
    write_accuracy(
        name,
        json!({
            "certified": c.passed,
            "equality_residual": c.equality_residual,
            "lmi_min_eig_scaled": c.lmi_min_eig_scaled,
            "spectral_radius": c.spectral_radius,
            "attempts": d.attempts.iter().map(|a| json!({"settings": a.settings.label(), "status": a.status, "iterations": a.iterations, "seconds": a.solve_time})).collect::<Vec<_>>(),
        }),
    );
}

fn designs(c: &mut Criterion) {
    let params = NgdParams::new(ALPHA, LAMBDA).unwrap();
    let threads = env_usize("NGDCTL_BENCH_THREADS", 0) as u32;
    let mut group = c.benchmark_group("ngd");
    for p in plants() {
        for (label, formulation, iterative_refinement) in VARIANTS {
            let opts = DesignOptions {
                formulation,
                max_threads: threads,
                iterative_refinement,
                ..Default::default()
            };
            if p.n() >= 16 {
                // Seconds per design: ten samples of one design each.
                group
                    .sample_size(10)
                    .sampling_mode(SamplingMode::Flat)
                    .warm_up_time(Duration::from_millis(1))
                    .measurement_time(Duration::from_secs(1));
            } else {
                group
                    .sample_size(30)
                    .sampling_mode(SamplingMode::Auto)
                    .warm_up_time(Duration::from_secs(1))
                    .measurement_time(Duration::from_secs(4));
            }
            let mut checked = false;
            group.bench_with_input(BenchmarkId::new(label, &p.name), &p, |b, p| {
                if !checked {
                    let d = ngd::design(p, params, &opts).unwrap_or_else(|e| panic!("{} {label}: {e}", p.name));
                    assert!(d.certificate.passed);
                    record(&format!("ngd_{label}_{}", p.name), &d);
                    checked = true;
                }
                b.iter(|| black_box(ngd::design(black_box(p), params, &opts).unwrap()))
            });
        }
    }
    group.finish();
}

fn sweep(c: &mut Criterion) {
    let p = plant::load(None).unwrap();
    let alphas = ngdctl::grid::parse("--alpha", "0.005:0.05:1000", ngdctl::grid::Spacing::Linear).unwrap();
    let hidden = indicatif::ProgressBar::hidden();
    let mut group = c.benchmark_group("sweep");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(1))
        .measurement_time(Duration::from_secs(1));
    for (formulation, label) in FORMS {
        let mut checked = false;
        group.bench_function(label, |b| {
            if !checked {
                let pts = ngdctl::ngd::sweep::run_grid(&p, &alphas, LAMBDA, formulation, &hidden);
                let certified = pts.iter().filter(|x| x.outcome.is_ok()).count();
                write_accuracy(
                    &format!("sweep_{label}"),
                    json!({"points": pts.len(), "certified": certified, "threads": rayon::current_num_threads()}),
                );
                checked = true;
            }
            b.iter(|| black_box(ngdctl::ngd::sweep::run_grid(&p, &alphas, LAMBDA, formulation, &hidden)))
        });
    }
    group.finish();
}

criterion_group!(benches, designs, sweep);
criterion_main!(benches);
