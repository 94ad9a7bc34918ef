//! The IPM against Clarabel on the same formulation, both through ngdctl's polish and
//! certificate (a certified design each time).
//!
//!     nice cargo bench -p ngd-ipm --bench ipm                      # criterion: bundled, n = 16
//!     NGD_IPM_LARGE=32 NGD_IPM_REPS=3 nice cargo bench -p ngd-ipm --bench ipm   # interleaved
//!     NGD_IPM_LARGE=64 NGD_IPM_ONLY_IPM=1 ...                      # IPM only (n = 64, 96, 128)
//!     NGD_IPM_GAINS=1 ...                                          # K differences, paper's α
//!     NGD_IPM_FORM=reduced ...    # one formulation only (NGD_IPM_LARGE)
//!     NGD_IPM_NO_POLISH=1 ...     # certify the IPM's point without ngdctl's polish (n ≥ 64)
//!
//! NGD_IPM_LARGE runs the solvers alternately (Clarabel, IPM, Clarabel, IPM, …) NGD_IPM_REPS
//! times and prints the medians, so load changes on the shared machine hit both.

#[path = "../tests/support/mod.rs"]
mod support;

use criterion::{criterion_group, BenchmarkId, Criterion, SamplingMode};
use ngd_ipm::{Formulation, Settings, Status};
use ngdctl::ngd::{self, DesignOptions, NgdParams};
use ngdctl::plant::Plant;
use std::time::{Duration, Instant};
use support::*;

const ALPHA: f64 = 0.01;
const LAMBDA: f64 = 0.99;
const FORMS: [(Formulation, ngd::Formulation, &str); 2] = [
    (Formulation::Full, ngd::Formulation::Full, "full"),
    (Formulation::Reduced, ngd::Formulation::Reduced, "reduced"),
];

fn load(n: usize) -> Plant {
    match n {
        4 => plant(None),
        64 | 96 | 128 => {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("problems/ngd_random_n{n}.toml"));
            ngdctl::plant::load(Some(&p)).unwrap()
        }
        n => plant(Some(n)),
    }
}

/// A certified design by the IPM: solve, then ngdctl's polish and certificate; also the
/// iterations and the solver's own time (setup + iterations, seconds).
fn ipm_design(p: &Plant, alpha: f64, f: Formulation) -> (Verdict, u32, f64) {
    let sol = ngd_ipm::solve(&problem(p, alpha, LAMBDA, f), &Settings::default());
    assert!(
        matches!(sol.status, Status::Solved | Status::AlmostSolved),
        "{}: {:?}",
        p.name,
        sol.status
    );
    let polish = !std::env::var("NGD_IPM_NO_POLISH").is_ok_and(|v| v == "1");
    let v = verify_with(p, alpha, LAMBDA, &sol, polish).expect("a point");
    assert!(v.passed(LAMBDA), "{}: {v:?}", p.name);
    (v, sol.iterations, sol.setup_time + sol.solve_time)
}

fn clarabel_design(p: &Plant, alpha: f64, f: ngd::Formulation) -> ngd::NgdDesign {
    let opts = DesignOptions {
        formulation: f,
        ..Default::default()
    };
    ngd::design(p, NgdParams::new(alpha, LAMBDA).unwrap(), &opts).unwrap()
}

fn designs(c: &mut Criterion) {
    let mut g = c.benchmark_group("ipm_vs_clarabel");
    for n in [4, 16] {
        let p = load(n);
        if n >= 16 {
            g.sample_size(10)
                .sampling_mode(SamplingMode::Flat)
                .warm_up_time(Duration::from_millis(1))
                .measurement_time(Duration::from_secs(2));
        } else {
            g.sample_size(30)
                .warm_up_time(Duration::from_secs(1))
                .measurement_time(Duration::from_secs(3));
        }
        for (fi, fc, label) in FORMS {
            g.bench_with_input(BenchmarkId::new(format!("clarabel_{label}"), &p.name), &p, |b, p| {
                b.iter(|| clarabel_design(p, ALPHA, fc))
            });
            g.bench_with_input(BenchmarkId::new(format!("ipm_{label}"), &p.name), &p, |b, p| {
                b.iter(|| ipm_design(p, ALPHA, fi))
            });
        }
    }
    g.finish();
}

/// Seconds as "12.345 s", or "1.234 ms" below a second.
fn time(t: f64) -> String {
    if t < 1.0 {
        format!("{:.3} ms", t * 1e3)
    } else {
        format!("{t:.3} s")
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn large(sizes: &str) {
    let reps: usize = std::env::var("NGD_IPM_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let only_ipm = std::env::var("NGD_IPM_ONLY_IPM").is_ok_and(|v| v == "1");
    let only_form = std::env::var("NGD_IPM_FORM").ok();
    for n in sizes.split(',').map(|s| s.trim().parse::<usize>().unwrap()) {
        let p = load(n);
        for (fi, fc, label) in FORMS {
            if only_form.as_deref().is_some_and(|f| f != label) {
                continue;
            }
            let (mut tc, mut ti, mut ts) = (vec![], vec![], vec![]);
            let mut iters = 0;
            for _ in 0..reps {
                if !only_ipm {
                    let t0 = Instant::now();
                    let d = clarabel_design(&p, ALPHA, fc);
                    tc.push(t0.elapsed().as_secs_f64());
                    assert!(d.certificate.passed);
                }
                let t0 = Instant::now();
                let (_, it, solver) = ipm_design(&p, ALPHA, fi);
                ti.push(t0.elapsed().as_secs_f64());
                ts.push(solver);
                iters = it;
            }
            let (mi, ms) = (median(ti.clone()), median(ts));
            let runs = |t: &[f64]| if reps <= 20 { format!(" {t:.3?}") } else { String::new() };
            if only_ipm {
                println!(
                    "n = {n} {label}: ipm {} certified design, of which the IPM {} ({iters} iterations; runs{})",
                    time(mi),
                    time(ms),
                    runs(&ti)
                );
            } else {
                let mc = median(tc.clone());
                println!(
                    "n = {n} {label}: clarabel {}, ipm {} (IPM itself {}, {iters} iterations), ratio {:.2}x (runs clarabel{}, ipm{})",
                    time(mc),
                    time(mi),
                    time(ms),
                    mc / mi,
                    runs(&tc),
                    runs(&ti)
                );
            }
        }
    }
}

/// ‖K_ipm − K_clarabel‖_F / ‖K_clarabel‖_F on the bundled plant at the paper's α.
fn gains() {
    let p = load(4);
    for alpha in [0.01, 0.018, 0.025] {
        for (fi, fc, label) in FORMS {
            let (v, _, _) = ipm_design(&p, alpha, fi);
            let d = clarabel_design(&p, alpha, fc);
            let rel = (&v.k - &d.k).norm() / d.k.norm();
            let rho_c = d.certificate.spectral_radius;
            println!(
                "alpha = {alpha} {label}: |K_ipm - K_clarabel|/|K_clarabel| = {rel:.3e}; rho(A+BK) ipm {:.6}, clarabel {rho_c:.6}; K_ipm = {:.4?}, K_clarabel = {:.4?}",
                v.rho,
                v.k.as_slice(),
                d.k.as_slice()
            );
        }
    }
}

criterion_group!(benches, designs);

fn main() {
    if let Ok(s) = std::env::var("NGD_IPM_LARGE") {
        large(&s);
    } else if std::env::var("NGD_IPM_GAINS").is_ok_and(|v| v == "1") {
        gains();
    } else {
        benches();
        Criterion::default().configure_from_args().final_summary();
    }
}
