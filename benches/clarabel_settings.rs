//! Clarabel settings trials on Theorem 1 (issue 7): for each plant and formulation, the
//! conic program of `ngd::sdp::build` solved under variants of the settings ngd::design
//! uses (threads, iterative refinement, KKT solver), interleaved rep by rep so that a noisy
//! machine affects all variants alike. Prints the median of build + solve per variant, its
//! ratio to the baseline (Clarabel's defaults with the faer solver and the static
//! regularisation of ngd::design's successful attempt) and whether the point still passes
//! the certificate (polished as ngd::design does).
//!
//!     cargo bench --bench clarabel_settings -- [--n 4,8,16] [--reps 5] [--bundled]
//!         [--formulations full,reduced] [--variants 0,1,2,3,4]
//!
//! (`--variants` picks rows of VARIANTS by index; qdldl, index 4, takes minutes at n ≥ 24.)
//! Index 5 turns Clarabel's chordal decomposition off (the PSD cones here are dense).
//!
//! Not a criterion bench: a few long solves per variant, medians printed as a table.

mod common;

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};
use common::root;
use ngdctl::ngd::{self, certificate, sdp, Formulation, NgdParams};
use ngdctl::plant::{self, Plant};
use std::time::Instant;

const ALPHA: f64 = 0.01;
const LAMBDA: f64 = 0.99;

#[derive(Clone, Copy)]
struct Variant {
    name: &'static str,
    threads: u32,
    method: &'static str,
    refinement: bool,
    chordal: bool,
}

const VARIANTS: [Variant; 6] = [
    Variant {
        name: "baseline (faer, threads 0, refinement on)",
        threads: 0,
        method: "faer",
        refinement: true,
        chordal: true,
    },
    Variant {
        name: "max_threads 1",
        threads: 1,
        method: "faer",
        refinement: true,
        chordal: true,
    },
    Variant {
        name: "max_threads 2",
        threads: 2,
        method: "faer",
        refinement: true,
        chordal: true,
    },
    Variant {
        name: "iterative_refinement_enable false",
        threads: 0,
        method: "faer",
        refinement: false,
        chordal: true,
    },
    Variant {
        name: "direct_solve_method qdldl",
        threads: 0,
        method: "qdldl",
        refinement: true,
        chordal: true,
    },
    Variant {
        name: "chordal_decomposition_enable false",
        threads: 0,
        method: "faer",
        refinement: true,
        chordal: false,
    },
];

/// (seconds, status, iterations, certified)
fn run(p: &Plant, form: Formulation, reg: f64, v: Variant) -> (f64, String, u32, bool) {
    let t0 = Instant::now();
    let data = sdp::build(&p.a, &p.b, &p.w, ALPHA, LAMBDA, None, form, None, None);
    let settings = DefaultSettings {
        max_threads: v.threads,
        direct_solve_method: v.method.to_string(),
        static_regularization_constant: reg,
        iterative_refinement_enable: v.refinement,
        chordal_decomposition_enable: v.chordal,
        max_iter: 400,
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&data.p, &data.q, &data.a, &data.b, &data.cones, settings).unwrap();
    solver.solve();
    let secs = t0.elapsed().as_secs_f64();
    let sol = &solver.solution;
    let ok = matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) && {
        let v = sdp::read_point(&data.layout, &sol.x, &p.a, &p.b, &p.w, ALPHA);
        match nalgebra::Cholesky::new(v.y.clone()) {
            Some(ch) => {
                let k = ch.solve(&v.f.transpose()).transpose();
                let ngd::Variables { y, f, sigma, m } = ngd::polish(p, ALPHA, &k, v);
                let pt = (
                    certificate::Problem {
                        a: &p.a,
                        b: &p.b,
                        w: &p.w,
                        alpha: ALPHA,
                        lambda: LAMBDA,
                    },
                    ngdctl::ngd::Variables {
                        y: y.clone(),
                        f: f.clone(),
                        sigma: sigma.clone(),
                        m: m.clone(),
                    },
                    k.clone(),
                );
                certificate::evaluate(&pt.0, &pt.1, &pt.2, &Default::default())
                    .map(|c| c.certificate.passed)
                    .unwrap_or(false)
            }
            None => false,
        }
    };
    (secs, format!("{:?}", sol.status), sol.iterations, ok)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let sizes: Vec<usize> = get("--n")
        .unwrap_or_else(|| "4,8,16,24".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let reps: usize = get("--reps").map(|s| s.parse().unwrap()).unwrap_or(5);
    let forms: Vec<Formulation> = get("--formulations")
        .unwrap_or_else(|| "full,reduced".into())
        .split(',')
        .map(|f| match f {
            "full" => Formulation::Full,
            "reduced" => Formulation::Reduced,
            other => panic!("--formulations: unknown {other}"),
        })
        .collect();
    let picked: Vec<usize> = get("--variants")
        .map(|v| v.split(',').map(|i| i.parse().unwrap()).collect())
        .unwrap_or_else(|| (0..VARIANTS.len()).collect());
    assert!(picked.contains(&0), "--variants must include 0 (the baseline)");
    let mut plants = Vec::new();
    if args.iter().any(|a| a == "--bundled") {
        plants.push(plant::load(None).unwrap());
    }
    for n in sizes {
        plants.push(plant::load(Some(&root().join(format!("bench/problems/ngd_random_n{n}.toml")))).unwrap());
    }
    println!("| plant | formulation | variant | median build+solve | vs baseline | status, iterations | certified |");
    println!("|---|---|---|---|---|---|---|");
    for p in &plants {
        for &form in &forms {
            // The static regularisation of ngd::design's successful attempt for this problem.
            let d = ngd::design(
                p,
                NgdParams::new(ALPHA, LAMBDA).unwrap(),
                &ngd::DesignOptions {
                    formulation: form,
                    ..Default::default()
                },
            )
            .unwrap();
            let reg = match &d.attempts.last().unwrap().settings {
                ngd::Step::Clarabel(cfg) => cfg.static_regularization_constant,
                other => panic!("{}: no Clarabel point ({})", p.name, other.label()),
            };
            let mut times = vec![Vec::new(); VARIANTS.len()];
            let mut last = vec![(String::new(), 0, false); VARIANTS.len()];
            for rep in 0..reps {
                for k in 0..picked.len() {
                    // Rotate the order each rep.
                    let i = picked[(k + rep) % picked.len()];
                    let (t, s, it, ok) = run(p, form, reg, VARIANTS[i]);
                    times[i].push(t);
                    last[i] = (s, it, ok);
                }
            }
            let base = median(times[0].clone());
            for (i, v) in VARIANTS.iter().enumerate().filter(|(i, _)| picked.contains(i)) {
                let m = median(times[i].clone());
                let (s, it, ok) = &last[i];
                println!(
                    "| {} | {:?} (reg {reg:.0e}) | {} | {:.2} ms | {:.2} | {s}, {it} | {ok} |",
                    p.name,
                    form,
                    v.name,
                    m * 1e3,
                    m / base
                );
            }
        }
    }
    println!("\n{reps} reps per variant, interleaved; medians of wall time (build + Clarabel setup + solve).");
}
