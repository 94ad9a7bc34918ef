//! Property tests over random stabilizable plants (issue 8): n from 1 to 16, m from 1 to n,
//! three families, random α, λ and noise scale. Every NGD design either ends certified, with
//! the certificate re-verified here from Y, F, Σ, M and K alone (tests/support/verify.rs),
//! or fails with a one-line message and exit code 6 or 7 (no certified point) or 5
//! (infeasible), and 5 only where the theory does not say Theorem 1 is feasible
//! (`ngd::feasibility`). Every LQR solve meets the documented residual bound, recomputed
//! here from P, or (only where the DARE is beyond double precision) reports exit 1. Every
//! well-posed DARE with a positive semidefinite joint weight (N ≠ 0, Q blind to unstable
//! modes, singular R) gives its stabilizing solution with every method (issue 15).
//!
//! Cases: see `crate::common::proptest_config` (fixed seed; 40 designs with
//! `NGDCTL_FULL_TESTS=1`, else 10; 200 LQR solves). A failing
//! case prints its inputs; proptest keeps it in `tests/properties.proptest-regressions`.
//!
//! `NGDCTL_PROPERTIES_SOLVER=ipm` (issue 19's reliability run, opt-in) runs every NGD
//! design with ngd-ipm first ([`SolverChoice::Ipm`]) under the same checks, and prints per
//! case whether ngd-ipm's step alone certified it, or why not and what certified it
//! instead; the per-family failure allowance then is not enforced (the outcomes are the
//! measurement).

use crate::support::verify;

use nalgebra::DMatrix;
use ngdctl::ngd::{self, NgdDesign, NgdParams, SolverChoice};
use ngdctl::plant::{MatrixOrScalar, Plant, PlantSpec};
use ngdctl::riccati::{self, DareOptions, LqrWeights, Method};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// How a random plant is built.
#[derive(Debug, Clone, Copy)]
enum Family {
    /// Gaussian A with spectral radius ≈ s ∈ [0.5, 1.3] and Gaussian B: controllable.
    Generic,
    /// A block-triangular plant whose last ⌈n/3⌉ states B cannot reach, with a stable
    /// uncontrollable block (|modes| ≤ 0.8; symmetric, so real, or not): stabilizable, and
    /// NGD-feasible only when those modes are real and within √λ.
    Uncontrollable { symmetric: bool },
    /// A chain of discretised integrators in states scaled by 10^[−3, 3]: controllable and
    /// badly scaled (the case the balancing steps exist for).
    ScaledChain,
}

fn gaussian(rng: &mut ChaCha8Rng, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |_, _| rng.sample::<f64, _>(StandardNormal))
}

/// (A, B, W) of the family for a seed.
fn plant(n: usize, m: usize, family: Family, seed: u64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (a, b) = match family {
        Family::Generic => {
            let s: f64 = rng.gen_range(0.5..1.3);
            (
                gaussian(&mut rng, n, n) * (s / (n as f64).sqrt()),
                gaussian(&mut rng, n, m),
            )
        }
        Family::Uncontrollable { symmetric } => {
            let k = n.div_ceil(3).min(n - 1); // uncontrollable states (none when n = 1)
            let c = n - k;
            let mut a = gaussian(&mut rng, n, n) * (1.1 / (n as f64).sqrt());
            let mut a22 = gaussian(&mut rng, k, k);
            if symmetric {
                a22 = (&a22 + a22.transpose()) * 0.5;
            }
            if k > 0 {
                let rho = a22.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
                a22 *= 0.8 * rng.gen_range(0.1..1.0) / rho.max(1e-12);
            }
            a.view_mut((c, 0), (k, c)).fill(0.0);
            a.view_mut((c, c), (k, k)).copy_from(&a22);
            let mut b = gaussian(&mut rng, n, m.min(c));
            b.view_mut((c, 0), (k, m.min(c))).fill(0.0);
            let b = if m > c {
                // More inputs than controllable states: the extra columns reach them too.
                let mut wide = DMatrix::zeros(n, m);
                wide.view_mut((0, 0), (n, c)).copy_from(&b);
                let extra = gaussian(&mut rng, c, m - c);
                wide.view_mut((0, c), (c, m - c)).copy_from(&extra);
                wide
            } else {
                b
            };
            (a, b)
        }
        Family::ScaledChain => {
            let dt: f64 = rng.gen_range(0.01..0.5);
            let mut a = DMatrix::identity(n, n);
            for i in 0..n - 1 {
                a[(i, i + 1)] = dt;
            }
            let mut b = gaussian(&mut rng, n, m) * 0.1;
            b[(n - 1, 0)] = dt; // the chain is driven from its last state
            let s: Vec<f64> = (0..n).map(|_| 10f64.powf(rng.gen_range(-3.0..3.0))).collect();
            let a = DMatrix::from_fn(n, n, |i, j| s[i] * a[(i, j)] / s[j]);
            let b = DMatrix::from_fn(n, m, |i, j| s[i] * b[(i, j)]);
            (a, b)
        }
    };
    let l = gaussian(&mut rng, n, n);
    let w = (&l * l.transpose() / n as f64 + DMatrix::identity(n, n) * 1e-3) * 10f64.powf(rng.gen_range(-4.0..1.0));
    (a, b, w)
}

fn rows(x: &DMatrix<f64>) -> Vec<Vec<f64>> {
    x.row_iter().map(|r| r.iter().cloned().collect()).collect()
}

/// The plant through the same validation as a plant file.
fn validated(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &DMatrix<f64>) -> Plant {
    let spec = PlantSpec {
        name: Some("random".into()),
        sample_time: Some(0.1),
        a: Some(rows(a)),
        b: Some(rows(b)),
        w: Some(MatrixOrScalar::Matrix(rows(w))),
        ..Default::default()
    };
    ngdctl::plant::validate(spec, "random.toml").unwrap_or_else(|e| panic!("a stabilizable plant was refused: {e}"))
}

fn family() -> impl Strategy<Value = Family> {
    prop_oneof![
        2 => Just(Family::Generic),
        1 => any::<bool>().prop_map(|symmetric| Family::Uncontrollable { symmetric }),
        1 => Just(Family::ScaledChain),
    ]
}

/// (n, m, family, seed) with n ∈ [1, 16], m ∈ [1, n].
fn shape() -> impl Strategy<Value = (usize, usize, Family, u64)> {
    (1usize..=16).prop_flat_map(|n| (Just(n), 1..=n, family(), any::<u64>()))
}

/// The most designs per family that may end without a certified point although the theory
/// says Theorem 1 is feasible (every step, solver and fallback, failed), with the reason.
/// Measured on the fixed seed: the full run (40 designs: 24 Generic, 11 ScaledChain,
/// 5 Uncontrollable) prints the table at its end; only the two ScaledChain failures below.
fn allowed_failures(family: Family) -> usize {
    match family {
        // Controllable, well scaled: every design must certify.
        Family::Generic => 0,
        // Feasible cases (real uncontrollable modes inside √λ): must certify.
        Family::Uncontrollable { .. } => 0,
        // Badly scaled integrator chains: the full run has two with n = 14 (m = 1 and 3) on
        // which Clarabel fails in every configuration and no placed pole set gives a point
        // the certificate accepts (exit 6; docs/solver.md, "Known limit").
        Family::ScaledChain => SCALED_CHAIN_FAILURES,
    }
}

/// See [`allowed_failures`].
const SCALED_CHAIN_FAILURES: usize = 2;

/// The solver the NGD designs try first: Clarabel (the default), or ngd-ipm with
/// `NGDCTL_PROPERTIES_SOLVER=ipm`.
fn first_solver() -> SolverChoice {
    match std::env::var("NGDCTL_PROPERTIES_SOLVER").as_deref() {
        Err(_) | Ok("clarabel") => SolverChoice::Clarabel,
        Ok("ipm") => SolverChoice::Ipm,
        Ok(other) => panic!("NGDCTL_PROPERTIES_SOLVER: ipm or clarabel, got {other:?}"),
    }
}

/// With ngd-ipm first, what became of its step: "ipm alone" when it certified the design
/// by itself, else "fell back" or "exit N" with ngd-ipm's status and reason (for a failed
/// design from a rerun of the step alone: the error does not carry the attempts).
fn ipm_outcome(
    p: &Plant,
    params: NgdParams,
    opts: &ngd::DesignOptions,
    result: &ngdctl::error::Result<NgdDesign>,
) -> (&'static str, String) {
    let why = |a: &ngd::Attempt| match &a.failure {
        Some(f) => format!("ngd-ipm {} ({f})", a.status),
        None => format!("ngd-ipm {}", a.status),
    };
    match result {
        Ok(d) if d.attempts.len() == 1 && d.attempts[0].certified == Some(true) => {
            ("ipm alone", format!("{} iterations", d.attempts[0].iterations))
        }
        Ok(d) => (
            "fell back",
            format!(
                "{}; certified by {}",
                why(&d.attempts[0]),
                d.attempts.last().unwrap().summary()
            ),
        ),
        Err(e) => {
            let steps = ngd::retry_sequence(SolverChoice::Ipm);
            let Some(ngd::Step::Ipm(cfg)) = steps.iter().find(|s| matches!(s, ngd::Step::Ipm(_))) else {
                panic!("the retry sequence has an ngd-ipm step")
            };
            let (mut attempt, point) = ngd::solve::solve_ipm(p, params, opts, cfg, None);
            if let Some(v) = point {
                attempt.failure = ngd::certify(p, params, v, None, &opts.tolerances).err();
                attempt.failure.get_or_insert_with(|| "certified when run alone".into());
            }
            let code = match e.exit_code() {
                5 => "exit 5",
                6 => "exit 6",
                _ => "exit 7",
            };
            let msg = e.to_string();
            let msg = msg.split(" (tried:").next().unwrap_or_default();
            (code, format!("{}; {msg}", why(&attempt)))
        }
    }
}

/// Every NGD design on a random stabilizable plant either ends certified, with the
/// certificate re-verified here from Y, F, Σ, M and K alone (tests/support/verify.rs) and
/// its gain accepted by `certify_gain` at the same α and λ (what `ngdctl certify` runs on
/// the written gain.csv, whose numbers round-trip exactly), or fails with one line and exit
/// 5–7; exit 5 only where the theory does not say feasible; and where the theory says
/// feasible, at most [`allowed_failures`] per family end without a certified design.
#[test]
fn every_ngd_design_is_certified_where_the_theory_says_feasible() {
    let cases = crate::common::proptest_config(10, 40, 20261213).cases as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let mut failures: Vec<(String, String)> = Vec::new();
    let mut count = std::collections::BTreeMap::<String, (usize, usize)>::new();
    let solver = first_solver();
    let mut ipm_outcomes = std::collections::BTreeMap::<&str, Vec<String>>::new();
    for _ in 0..cases {
        let n: usize = rng.gen_range(1..=16);
        let m: usize = rng.gen_range(1..=n);
        let family = match rng.gen_range(0..4) {
            0 | 1 => Family::Generic,
            2 => Family::Uncontrollable { symmetric: rng.gen() },
            _ => Family::ScaledChain,
        };
        let seed: u64 = rng.gen();
        let alpha = 10f64.powf(rng.gen_range(-3.0..0.0));
        let lambda: f64 = rng.gen_range(0.3..0.999);
        let (a, b, w) = plant(n, m, family, seed);
        let p = validated(&a, &b, &w);
        let params = NgdParams::new(alpha, lambda).unwrap();
        let opts = ngd::DesignOptions {
            max_threads: 1,
            solver,
            ..Default::default()
        };
        let t0 = std::time::Instant::now();
        let result = ngd::design(&p, params, &opts);
        let case = format!("n = {n:2}, m = {m:2}, {family:?}, seed {seed}, α = {alpha:.3e}, λ = {lambda:.3}");
        if solver == SolverChoice::Ipm {
            let (class, detail) = ipm_outcome(&p, params, &opts, &result);
            eprintln!("{case}: {class}: {detail}");
            ipm_outcomes.entry(class).or_default().push(format!("{case}: {detail}"));
        }
        eprintln!(
            "{case}: {} in {:.2} s",
            match &result {
                Ok(d) => format!(
                    "certified after {} attempts ({})",
                    d.attempts.len(),
                    d.attempts.last().unwrap().summary()
                ),
                Err(e) => format!("exit {}: {e}", e.exit_code()),
            },
            t0.elapsed().as_secs_f64()
        );
        let feasible = ngd::feasibility(&p, lambda) == ngd::Feasibility::Feasible;
        let key = format!("{family:?}").split(' ').next().unwrap().to_string();
        let entry = count.entry(key).or_default();
        entry.0 += 1;
        match result {
            Ok(d) => {
                assert!(d.certificate.passed, "{case}: {:?}", d.certificate);
                let v = verify::verify_design(&p, &d);
                assert!(v.is_ok(), "{case}: independent check: {v:?}");
                assert!(d
                    .k
                    .iter()
                    .all(|x| ngdctl::format::shortest(*x).parse::<f64>() == Ok(*x)));
                let c = ngd::certify_gain(&p, &d.k, params, &opts);
                assert!(
                    c.is_ok(),
                    "{case}: design's gain refused by certify: {}",
                    c.unwrap_err()
                );
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(!msg.is_empty() && !msg.contains('\n'), "{msg:?}");
                // The theory decides first (docs/theory.md (d)): a proven infeasible λ is exit 5
                // before any solve, a feasible one can only fail numerically (6: no usable
                // point, 7: no point certified), an undecided one may be any of them.
                let want: &[i32] = match ngd::feasibility(&p, lambda) {
                    ngd::Feasibility::Infeasible(_) => &[5],
                    ngd::Feasibility::Feasible => &[6, 7],
                    ngd::Feasibility::Undecided => &[5, 6, 7],
                };
                assert!(
                    want.contains(&e.exit_code()),
                    "{case}: exit {}, expected {want:?}: {msg}",
                    e.exit_code()
                );
                if feasible {
                    entry.1 += 1;
                    failures.push((case, msg));
                    let allowed = allowed_failures(family);
                    assert!(
                        entry.1 <= allowed,
                        "{family:?}: {} feasible designs failed, {allowed} allowed: {failures:#?}",
                        entry.1
                    );
                }
            }
        }
    }
    eprintln!("family: designs, feasible but not certified");
    for (family, (n, failed)) in &count {
        eprintln!("  {family:<16} {n:3} {failed:3}");
    }
    if solver == SolverChoice::Ipm {
        eprintln!("ngd-ipm first, {cases} designs:");
        for (class, cases) in &ipm_outcomes {
            eprintln!("  {class}: {}", cases.len());
            if *class != "ipm alone" {
                cases.iter().for_each(|c| eprintln!("    {c}"));
            }
        }
    }
}

/// ‖F(P) − P‖_F / ‖P‖_F with F(P) = Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA, by LU, independently
/// of the crate's residual.
fn dare_residual(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let s = r + b.transpose() * p * b;
    let x = s.lu().solve(&(b.transpose() * p * a)).expect("R + BᵀPB is invertible");
    let f = q + a.transpose() * p * a - a.transpose() * p * b * x;
    (f - p).norm() / p.norm()
}

proptest! {
    #![proptest_config(crate::common::proptest_config(200, 200, 20261213))]

    #[test]
    fn every_lqr_meets_its_residual_bound(
        (n, m, family, seed) in shape(),
        rank_q in 1usize..=16,
        method in prop_oneof![Just(Method::Doubling), Just(Method::Plain)],
    ) {
        let (a, b, _) = plant(n, m, family, seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
        // Q = CᵀC of rank ≤ n (singular when rank_q < n), R = DᵀD + 0.1·I.
        let c = gaussian(&mut rng, rank_q.min(n), n);
        let d = gaussian(&mut rng, m, m);
        let weights = LqrWeights {
            q: c.transpose() * &c,
            r: d.transpose() * &d + DMatrix::identity(m, m) * 0.1,
            n: None,
        };
        let opts = DareOptions::default();
        let sol = riccati::dare(&a, &b, &weights, method, &opts);
        let sol = match sol {
            Ok(s) => s,
            Err(e) => {
                // A reported failure (exit 1, one line) instead of a result above the bound:
                // the plain iteration may run out of steps on a slow plant, and the scaled
                // integrator chains include DAREs beyond double precision (n = 13, m = 1:
                // cond(P) ≈ 9e14, where SciPy's solve_discrete_are returns a residual of
                // 3.9e-8 without a word). The well-conditioned families must solve.
                let msg = e.to_string();
                prop_assert!(e.exit_code() == 1 && !msg.contains('\n'), "{msg}");
                prop_assert!(
                    method == Method::Plain || matches!(family, Family::ScaledChain),
                    "{family:?} n = {n}, m = {m}: {msg}"
                );
                return Ok(());
            }
        };
        let bound = opts.tol.max(riccati::ACCEPT_RESIDUAL);
        prop_assert!(sol.residual <= bound, "reported residual {:e}", sol.residual);
        let res = dare_residual(&a, &b, &weights.q, &weights.r, &sol.p);
        prop_assert!(res <= bound, "{family:?} n = {n}: recomputed residual {res:e}");
        let rho = (&a + &b * &sol.k).complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
        prop_assert!(rho < 1.0, "ρ(A + BK) = {rho}");
        let asym = (&sol.p - sol.p.transpose()).norm() / sol.p.norm();
        prop_assert!(asym <= 1e-12, "P asymmetric by {asym:e}");
    }
}

/// The DARE residual with cross term, written out here with an LU solve (independent of
/// the library's Cholesky-first map).
fn dare_residual_n(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights, p: &DMatrix<f64>) -> f64 {
    let n = w.cross();
    let g = b.transpose() * p * a + n.transpose();
    let x = (&w.r + b.transpose() * p * b)
        .lu()
        .solve(&g)
        .expect("R + BᵀPB is invertible");
    let f = &w.q + a.transpose() * p * a - g.transpose() * x;
    (f - p).norm() / p.norm()
}

/// A plant A = T diag(λ) T⁻¹ with real modes |λ| ∈ [0.1, 0.9] ∪ [1.1, 1.8] (at most m
/// unstable, one in every three modes: several unstable modes close together with fewer
/// inputs make the DARE ill-conditioned beyond double precision — the full run found n = 7,
/// m = 1 with three modes near −1.59, PBH margin 5.6e-4, where Newton stalls at 1e-8),
/// T = I + 0.3 G/√n, random B; a joint weight [[Q, N], [Nᵀ, R]] = diag(T⁻ᵀ, I) CᵀC diag(T⁻¹, I)
/// ⪰ 0 where C's columns for `blind` unstable modes are zero (Q and N do not see them) and,
/// with `free_input`, the column of input 0 too (R singular: a free input channel).
fn weighted_plant(
    n: usize,
    m: usize,
    seed: u64,
    blind: bool,
    free_input: bool,
) -> (DMatrix<f64>, DMatrix<f64>, LqrWeights, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let lambdas: Vec<f64> = (0..n)
        .map(|i| {
            let mag = if i % 3 == 0 && i / 3 < m {
                rng.gen_range(1.1..1.8)
            } else {
                rng.gen_range(0.1..0.9)
            };
            if rng.gen_bool(0.5) {
                mag
            } else {
                -mag
            }
        })
        .collect();
    let t = DMatrix::identity(n, n) + gaussian(&mut rng, n, n) * (0.3 / (n as f64).sqrt());
    let t_inv = t.clone().try_inverse().expect("T invertible");
    let a = &t * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(lambdas.clone())) * &t_inv;
    let b = gaussian(&mut rng, n, m);
    let rows = n + m;
    let mut c = gaussian(&mut rng, rows, n + m);
    let mut unobserved = 0;
    for (i, l) in lambdas.iter().enumerate() {
        if blind && l.abs() > 1.0 {
            c.column_mut(i).fill(0.0);
            unobserved += 1;
        }
    }
    if free_input {
        c.column_mut(n).fill(0.0);
    }
    let jz = c.transpose() * &c;
    let mut lift = DMatrix::identity(n + m, n + m);
    lift.view_mut((0, 0), (n, n)).copy_from(&t_inv);
    let j = lift.transpose() * jz * &lift;
    let j = (&j + j.transpose()) * 0.5;
    let w = LqrWeights {
        q: j.view((0, 0), (n, n)).into_owned(),
        r: j.view((n, n), (m, m)).into_owned(),
        n: Some(j.view((0, n), (n, m)).into_owned()),
    };
    (a, b, w, unobserved)
}

proptest! {
    #![proptest_config(crate::common::proptest_config(64, 256, 20261216))]

    /// Issue 15: every well-posed DARE gives its stabilizing solution, for positive
    /// semidefinite joint weights with N ≠ 0, Q blind to unstable modes, and singular R,
    /// with every method asked for.
    #[test]
    fn every_well_posed_dare_gives_the_stabilizing_solution(
        n in 1usize..=8,
        m in 1usize..=3,
        seed in any::<u64>(),
        blind in any::<bool>(),
        free_input in any::<bool>(),
        method in prop_oneof![Just(Method::Doubling), Just(Method::Plain), Just(Method::Newton)],
    ) {
        // A free input together with blind unstable modes can make the cost of every
        // stabilizing policy zero in some direction (R + BᵀPB singular: no solution), so the
        // two are drawn separately.
        let free_input = free_input && !blind;
        let (a, b, w, unobserved) = weighted_plant(n, m, seed, blind, free_input);
        riccati::check_joint_psd("w", &w).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let sol = riccati::dare(&a, &b, &w, method, &DareOptions::default());
        let sol = sol.map_err(|e| TestCaseError::fail(format!(
            "n = {n}, m = {m}, blind {blind} ({unobserved} unobserved), free input {free_input}, {method}: {e}"
        )))?;
        let res = dare_residual_n(&a, &b, &w, &sol.p);
        prop_assert!(res <= riccati::ACCEPT_RESIDUAL, "recomputed residual {res:e}");
        prop_assert!(sol.residual <= riccati::ACCEPT_RESIDUAL);
        let rho = (&a + &b * &sol.k).complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
        prop_assert!(rho < 1.0, "ρ(A + BK) = {rho}");
        let s = &w.r + b.transpose() * &sol.p * &b;
        prop_assert!(s.clone().cholesky().is_some(), "R + BᵀPB not positive definite");
        // K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ), recomputed.
        let k = -s.lu().solve(&(b.transpose() * &sol.p * &a + w.cross().transpose())).unwrap();
        prop_assert!((&k - &sol.k).norm() <= 1e-8 * k.norm().max(1.0));
        if free_input {
            prop_assert_eq!(sol.method, Method::Newton, "R is singular: only the robust path can run");
        }
        prop_assert_eq!(sol.fallback.is_some(), sol.method != method);
    }
}
