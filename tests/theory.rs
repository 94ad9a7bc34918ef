//! The claims of docs/theory.md, each tested numerically on the paper's plant.

use crate::common::*;
use nalgebra::DMatrix;
use ngdctl::ngd::{self, NgdParams};
use ngdctl::{linalg, plant, riccati};

fn qube() -> plant::Plant {
    plant::load(None).unwrap()
}

fn lqr(p: &plant::Plant, q: f64, r: f64) -> DMatrix<f64> {
    let w = riccati::LqrWeights {
        q: DMatrix::identity(4, 4) * q,
        r: DMatrix::identity(1, 1) * r,
        n: None,
    };
    riccati::dare(&p.a, &p.b, &w, riccati::Method::Doubling, &Default::default())
        .unwrap()
        .k
}

/// (a) A+BK = I − 2αΣP is self-adjoint in ⟨x, y⟩_P = xᵀPy: P·A_cl is symmetric, the
/// spectrum is real, and ‖A_cl‖_P = ρ(A_cl), so LMI 1 (A_clᵀ P A_cl ⪯ λP) is exactly ρ ≤ √λ.
#[test]
fn a_closed_loop_is_self_adjoint_in_the_p_inner_product() {
    let p = qube();
    for alpha in [0.01, 0.018, 0.025] {
        let d = ngd::design(&p, NgdParams::new(alpha, 0.99).unwrap(), &Default::default()).unwrap();
        let pa = &d.p * &d.closed_loop;
        assert!((&pa - pa.transpose()).norm() <= 1e-9 * pa.norm(), "alpha {alpha}");
        assert!(d.certificate.max_imag_closed_loop == 0.0 || d.certificate.max_imag_closed_loop < 1e-12);
        // ‖A_cl‖_P² = λ_max(P^{-½} A_clᵀ P A_cl P^{-½}) = λ_max of L⁻¹ (A_clᵀ P A_cl) L⁻ᵀ with P = L Lᵀ.
        let l = nalgebra::Cholesky::new(d.p.clone()).unwrap().l();
        let li = l.try_inverse().unwrap();
        let g = &li * d.closed_loop.transpose() * &d.p * &d.closed_loop * li.transpose();
        let norm_p = linalg::sym_eigenvalues(&g).unwrap().max().sqrt();
        assert!(
            (norm_p - d.certificate.spectral_radius).abs() <= 1e-9,
            "{norm_p} vs {}",
            d.certificate.spectral_radius
        );
    }
}

/// (a) consequence: for a fixed gain the first LMI is feasible exactly down to λ = ρ².
#[test]
fn a_a_fixed_ngd_gain_certifies_down_to_rho_squared() {
    let p = qube();
    let d = ngd::design(&p, NgdParams::new(0.018, 0.99).unwrap(), &Default::default()).unwrap();
    let rho2 = d.certificate.spectral_radius.powi(2);
    assert!(ngd::certify_gain(
        &p,
        &d.k,
        NgdParams::new(0.018, rho2 * (1.0 + 1e-6)).unwrap(),
        &Default::default()
    )
    .is_ok());
    let e = ngd::certify_gain(
        &p,
        &d.k,
        NgdParams::new(0.018, rho2 * (1.0 - 1e-3)).unwrap(),
        &Default::default(),
    )
    .unwrap_err();
    assert_eq!(e.exit_code(), 9, "{e}");
}

/// (b) The map (Y, F, Σ, M) ↦ (tY, tF, Σ, t²M), t = α'/α, sends a feasible point at α to a
/// feasible point at α' with the same K; and (cY, cF, cΣ, cM) is feasible for cW.
#[test]
fn b_scaling_maps_feasible_points_between_alphas_and_noise_levels() {
    let p = qube();
    let d = ngd::design(&p, NgdParams::new(0.01, 0.99).unwrap(), &Default::default()).unwrap();
    for alpha2 in [1e-4, 0.5, 10.0] {
        let t = alpha2 / 0.01;
        let (y, f, m) = (&d.y * t, &d.f * t, &d.m * (t * t));
        let point = [y, f, d.sigma.clone(), m];
        let c = certify_point((&p.a, &p.b, &p.w), (alpha2, 0.99), point, &d.k, &Default::default());
        assert!(c.passed, "alpha' {alpha2}: {}", c.failures());
        // α·ρ(ΣP) and so the closed-loop spectrum are invariant.
        assert!((c.alpha_margin - d.certificate.alpha_margin).abs() <= 1e-9);
    }
    let c = 1e3;
    let w = &p.w * c;
    let point = [&d.y * c, &d.f * c, &d.sigma * c, &d.m * c];
    assert!(certify_point((&p.a, &p.b, &w), (0.01, 0.99), point, &d.k, &Default::default()).passed);
}

/// (b) through the solver: a gain designed at α = 0.01 certifies at α = 0.5 (and 1e-3).
#[test]
fn b_a_gain_designed_at_one_alpha_certifies_at_others() {
    let p = qube();
    let d = ngd::design(&p, NgdParams::new(0.01, 0.99).unwrap(), &Default::default()).unwrap();
    for alpha2 in [0.5, 1e-3] {
        let c = ngd::certify_gain(&p, &d.k, NgdParams::new(alpha2, 0.99).unwrap(), &Default::default()).unwrap();
        assert!(c.certificate.passed);
        assert!(rel(&c.k, &d.k) == 0.0);
    }
}

/// (c) The paper's Q = I, R = 1 LQR gain has complex closed-loop poles, so it is not
/// NGD-representable at any α.
#[test]
fn c_lqr_gain_with_complex_poles_does_not_certify() {
    let p = qube();
    let k = lqr(&p, 1.0, 1.0);
    let eig = linalg::eigenvalues(&(&p.a + &p.b * &k)).unwrap();
    assert!(eig.iter().any(|z| z.im.abs() > 1e-3), "{eig:?}");
    for alpha in [0.01, 0.5] {
        let e = ngd::certify_gain(&p, &k, NgdParams::new(alpha, 0.99).unwrap(), &Default::default()).unwrap_err();
        assert_eq!(e.exit_code(), 9);
        assert!(e.to_string().contains("complex eigenvalues"), "{e}");
    }
}

/// (c) The Q = 0.001·I, R = 100 LQR gain has a real, diagonalizable closed loop with
/// ρ ≈ 0.99984: it is representable exactly when √λ ≥ ρ.
#[test]
fn c_lqr_gain_with_real_poles_certifies_when_sqrt_lambda_covers_rho() {
    let p = qube();
    let k = lqr(&p, 0.001, 100.0);
    let rho = linalg::spectral_radius(&(&p.a + &p.b * &k)).unwrap();
    assert!(rho > 0.99f64.sqrt());
    let e = ngd::certify_gain(&p, &k, NgdParams::new(0.018, 0.99).unwrap(), &Default::default()).unwrap_err();
    assert_eq!(e.exit_code(), 9);
    let lambda = (rho * rho + 1.0) / 2.0; // strictly between ρ² and 1
    let d = ngd::certify_gain(&p, &k, NgdParams::new(0.018, lambda).unwrap(), &Default::default()).unwrap();
    assert!(d.certificate.passed && d.certificate.spectral_radius <= lambda.sqrt());
}

/// Fastest contraction (docs/theory.md (d), numbers quoted there to their printed
/// precision): Clarabel alone (the fallback off) stops at λ = 0.50, 0.55, 0.47 for
/// α = 0.01, 0.018, 0.025, a λ that differs between α values although the feasible set does
/// not; with the solver-free pole-placement fallback the bisection reaches 0.0299, 0.0309,
/// 0.0285 (where κ(Y) ≈ 1e15 leaves no margin above the certificate's rounding bounds). Every result is certified with its bracket within tolerance. A pole-placement
/// gain with ρ² = 0.25 certifies independently.
#[test]
fn min_lambda_is_certified_and_approaches_zero_for_a_controllable_plant() {
    let p = qube();
    let alone = ngd::DesignOptions {
        fallback: false,
        // Clarabel alone: the ngd-ipm step after Clarabel's stops at once (docs/solver.md).
        ipm_max_iter: Some(1),
        ..Default::default()
    };
    for (alpha, solver_alone, with_fallback) in [
        (0.01, "0.50", "0.0299"),
        (0.018, "0.55", "0.0309"),
        (0.025, "0.47", "0.0285"),
    ] {
        for (opts, want) in [(&alone, solver_alone), (&ngd::DesignOptions::default(), with_fallback)] {
            let a = ngd::min_lambda(&p, alpha, opts).unwrap();
            let l = a.design.params.lambda;
            assert!(a.bisection_upper - a.bisection_lower <= ngd::MIN_LAMBDA_TOL);
            assert!(l <= ngd::round_up(a.bisection_upper, a.digits));
            assert!(a.design.certificate.passed);
            assert!(a.design.certificate.spectral_radius <= l.sqrt() + 1e-9);
            let shown = if want.len() == 4 {
                format!("{l:.2}")
            } else {
                format!("{l:.4}")
            };
            // Where the numerics give out depends on the BLAS underneath: the quoted digits
            // are the default pure-Rust backend's (docs/theory.md says so); with OpenBLAS
            // they move (with the fallback 0.0048 at α = 0.01 and 0.0047 at α = 0.018, where
            // the pure-Rust backend stops at 0.0040 and 0.0031), so there only the order of
            // magnitude is checked: within a factor 4 of the quoted value.
            if cfg!(feature = "openblas") {
                let quoted: f64 = want.parse().unwrap();
                assert!(
                    l > 0.25 * quoted && l < 4.0 * quoted,
                    "alpha {alpha}, openblas: {l} vs {want}"
                );
            } else {
                assert_eq!(shown, want, "alpha {alpha}, fallback {}: {l}", opts.fallback);
            }
            // The gain comes from a pole placement exactly when the fallback is on (the
            // final attempt may be the eigenvector construction that re-certifies that gain
            // at the rounded λ).
            let placed = a.design.attempts.iter().any(|t| {
                t.certified == Some(true)
                    && matches!(&t.settings, ngd::Step::Construction(c) if c.method == "pole placement")
            });
            assert_eq!(placed, opts.fallback, "alpha {alpha}: {:?}", a.design.attempts);
        }
    }
    let k = ackermann(&p.a, &p.b, &[0.5, 0.4, 0.3, 0.2]);
    assert!(ngd::certify_gain(&p, &k, NgdParams::new(0.018, 0.26).unwrap(), &Default::default()).is_ok());
}

/// docs/theory.md, numerical notes and "The design Σ is not the closed-loop covariance":
/// at the paper's three α the eigenvalue identity holds to below 1e-13; at α = 0.018 trace
/// Σ ≈ 6.1 and trace Σ∞ ≈ 0.64; CVXPY's min-trace(Σ) point (fixture) has trace Σ = 0.54
/// and trace Σ∞ = 6.73 (recomputed here from its K).
#[test]
fn quoted_identity_error_and_traces() {
    let p = qube();
    for alpha in [0.01, 0.018, 0.025] {
        let d = ngd::design(&p, NgdParams::new(alpha, 0.99).unwrap(), &Default::default()).unwrap();
        assert!(
            d.certificate.eigen_identity_error < 1e-13,
            "{alpha}: {}",
            d.certificate.eigen_identity_error
        );
        if alpha == 0.018 {
            assert_eq!(format!("{:.1}", d.certificate.trace_sigma), "6.1");
            assert_eq!(format!("{:.2}", d.certificate.trace_stationary), "0.64");
        }
    }
    let fx = fixture("ngd_qube.json");
    let case = case(&fx, |c| c["objective"] == "min_trace_sigma");
    let k = mat(&case["K"]);
    let sinf = linalg::dlyap(&(&p.a + &p.b * &k), &p.w).unwrap();
    assert_eq!(format!("{:.2}", mat(&case["Sigma"]).trace()), "0.54");
    assert_eq!(format!("{:.2}", sinf.trace()), "6.73");
}

/// (a), through the conic program itself: with the spectrum pre-check of `certify_gain`
/// bypassed, gains with complex closed-loop poles (the paper's LQR gains) reach the
/// eigenvector construction and every Clarabel step with F = K Y, and none of them yields a
/// point the certificate accepts. Likewise a gain with ρ(A+BK) > √λ.
#[test]
fn a_the_conic_program_finds_no_point_for_complex_poles() {
    let p = qube();
    let bypass = ngd::DesignOptions {
        spectrum_precheck: false,
        ..Default::default()
    };
    for (q, r) in [(1.0, 1.0), (5000.0, 0.001)] {
        let k = lqr(&p, q, r);
        let eig = linalg::eigenvalues(&(&p.a + &p.b * &k)).unwrap();
        assert!(eig.iter().any(|z| z.im.abs() > 1e-3), "{eig:?}");
        for alpha in [0.01, 0.5] {
            let e = ngd::certify_gain(&p, &k, NgdParams::new(alpha, 0.99).unwrap(), &bypass).unwrap_err();
            assert_eq!(e.exit_code(), 9, "{e}");
            let msg = e.to_string();
            assert!(msg.contains("complex eigenvalues"), "{msg}");
            // The conic program ran: its steps are listed.
            assert!(
                msg.contains("neither the construction nor the conic program") && msg.contains("faer →"),
                "{msg}"
            );
        }
    }
    let k = lqr(&p, 0.001, 100.0);
    let e = ngd::certify_gain(&p, &k, NgdParams::new(0.018, 0.99).unwrap(), &bypass).unwrap_err();
    assert_eq!(e.exit_code(), 9);
    assert!(
        e.to_string().contains("exceeds sqrt(lambda)") && e.to_string().contains("faer →"),
        "{e}"
    );
}

/// Ackermann's formula for a single-input plant: the gain K (u = K x) placing the
/// eigenvalues of A + BK at `poles`.
fn ackermann(a: &DMatrix<f64>, b: &DMatrix<f64>, poles: &[f64]) -> DMatrix<f64> {
    let n = a.nrows();
    let mut ctrb = DMatrix::zeros(n, n);
    let mut col = b.clone();
    for j in 0..n {
        ctrb.set_column(j, &col.column(0));
        col = a * col;
    }
    let mut phi = DMatrix::identity(n, n);
    for &p in poles {
        phi = &phi * (a - DMatrix::identity(n, n) * p);
    }
    let mut en = DMatrix::zeros(1, n);
    en[(0, n - 1)] = 1.0;
    -(en * ctrb.try_inverse().unwrap() * phi)
}

/// (d) Theorem 1 is feasible far below the λ where the solver's bisection stops: any gain
/// with a real, distinct closed-loop spectrum inside √λ is representable, and for a
/// controllable single-input plant pole placement reaches any such spectrum.
#[test]
fn d_pole_placement_gains_certify_at_small_lambda() {
    let p = qube();
    for (poles, lambda) in [([0.9, 0.8, 0.7, 0.6], 0.82), ([0.5, 0.4, 0.3, 0.2], 0.26)] {
        let k = ackermann(&p.a, &p.b, &poles);
        let eig = linalg::eigenvalues(&(&p.a + &p.b * &k)).unwrap();
        for (z, want) in eig.iter().zip(poles) {
            assert!((z.re - want).abs() < 1e-6 && z.im.abs() < 1e-6, "{eig:?}");
        }
        let d = ngd::certify_gain(&p, &k, NgdParams::new(0.018, lambda).unwrap(), &Default::default());
        let d = d.unwrap_or_else(|e| panic!("poles {poles:?}, lambda {lambda}: {e}"));
        assert!(d.certificate.spectral_radius <= lambda.sqrt());
    }
}

/// A bracket's lower end is a proof only where the theory gives one (docs/theory.md (d)):
/// with an uncontrollable mode at 0.6 no λ < 0.36 is feasible, and a lower end below that
/// says "proven"; on the controllable bundled plant the lower end is labelled as no proof.
#[test]
fn min_lambda_lower_end_is_proven_only_by_the_theory() {
    let real = with_uncontrollable_block([0.6, 0.0, 0.0, 0.3]);
    let m = ngd::min_lambda(&real, 0.018, &Default::default()).unwrap();
    let l = m.design.params.lambda;
    let text = ngdctl::report::min_lambda_meaning(&real, &m);
    assert!(l > 0.36 && l < 0.37, "{l}: {text}");
    match (m.lower, &m.lower_proof) {
        (Some(lo), Some(proof)) => {
            assert!(lo < 0.36 && proof.contains("0.600000"), "{lo}: {proof}");
            assert!(text.contains("(proven: "), "{text}");
        }
        (Some(lo), None) => {
            assert!(lo >= 0.36 * (1.0 - ngd::FEASIBILITY_MARGIN), "{lo} unproven: {text}");
            assert!(text.contains("(not a proof of infeasibility"), "{text}");
        }
        (None, _) => panic!("no lower end: {text}"),
    }
    let q = qube();
    let m = ngd::min_lambda(&q, 0.018, &Default::default()).unwrap();
    assert!(m.lower_proof.is_none());
    assert!(ngdctl::report::min_lambda_meaning(&q, &m).contains("(not a proof of infeasibility"));
}

/// A plant with a controllable 2-state part and an uncontrollable block `a22` (2×2).
fn with_uncontrollable_block(a22: [f64; 4]) -> plant::Plant {
    let text = format!(
        "name = \"u\"\nsample_time = 0.01\nA = [[1.1, 0.3, 0.2, 0.1], [0.0, 0.9, 0.1, 0.2], [0.0, 0.0, {}, {}], [0.0, 0.0, {}, {}]]\nB = [[0.0], [1.0], [0.0], [0.0]]\nW = 0.01\n",
        a22[0], a22[1], a22[2], a22[3]
    );
    plant::validate(plant::parse(&text, "u.toml").unwrap(), "u.toml").unwrap()
}

/// (d) with uncontrollable modes: feasible exactly for real modes inside √λ. The verdict
/// comes before any solve, and a design agrees with it.
#[test]
fn d_uncontrollable_modes_decide_feasibility_before_the_solver() {
    use ngd::Feasibility;
    // Complex pair 0.5 ± 0.2i: infeasible at every λ, reported without a solve.
    let complex = with_uncontrollable_block([0.5, 0.2, -0.2, 0.5]);
    assert_eq!(complex.uncontrollable.len(), 2);
    for lambda in [0.3, 0.99] {
        assert!(matches!(ngd::feasibility(&complex, lambda), Feasibility::Infeasible(r) if r.contains("complex")));
        let t0 = std::time::Instant::now();
        let e = ngd::design(&complex, NgdParams::new(0.018, lambda).unwrap(), &Default::default()).unwrap_err();
        assert_eq!(e.exit_code(), 5, "{e}");
        assert!(e.to_string().contains("0.500000+0.200000i is complex"), "{e}");
        assert!(t0.elapsed().as_secs_f64() < 1.0, "no solver should run");
    }
    // Real modes 0.6 and 0.3: infeasible for λ < 0.36, feasible above, undecided at 0.36.
    let real = with_uncontrollable_block([0.6, 0.0, 0.0, 0.3]);
    assert!(matches!(ngd::feasibility(&real, 0.3), Feasibility::Infeasible(r) if r.contains("0.600000")));
    assert_eq!(ngd::feasibility(&real, 0.36), Feasibility::Undecided);
    assert_eq!(ngd::feasibility(&real, 0.5), Feasibility::Feasible);
    let d = ngd::design(&real, NgdParams::new(0.018, 0.5).unwrap(), &Default::default()).unwrap();
    assert!(d.certificate.passed && d.certificate.spectral_radius <= 0.5f64.sqrt() + 1e-9);
    assert_eq!(
        ngd::design(&real, NgdParams::new(0.018, 0.3).unwrap(), &Default::default())
            .unwrap_err()
            .exit_code(),
        5
    );
    // A controllable plant: feasible at every λ.
    assert_eq!(ngd::feasibility(&qube(), 1e-6), Feasibility::Feasible);
}

/// The reduced formulation returns a point whose gain barely moves with α (the sentence
/// `ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE`, quoted in the help, README and docs/cli.md):
/// over α = 0.005 to 0.05 on the bundled plant ‖K(α) − K(0.018)‖/‖K(0.018)‖ stays below
/// 7.4 %, while the full formulation's reaches 52 %. Both admit the same gains (docs/solver.md).
#[test]
fn reduced_gain_barely_moves_with_alpha() {
    let p = qube();
    let alphas = [0.005, 0.01, 0.018, 0.025, 0.05];
    let spread = |formulation| {
        let opts = ngd::DesignOptions {
            formulation,
            ..Default::default()
        };
        let ks: Vec<DMatrix<f64>> = alphas
            .iter()
            .map(|&a| {
                ngd::design(&p, NgdParams::new(a, 0.99).unwrap(), &opts)
                    .unwrap()
                    .point
                    .k
            })
            .collect();
        ks.iter()
            .map(|k| (k - &ks[2]).norm() / ks[2].norm())
            .fold(0.0, f64::max)
    };
    let reduced = spread(ngd::Formulation::Reduced);
    let full = spread(ngd::Formulation::Full);
    assert!(
        reduced < 0.074 && format!("{:.1}", reduced * 100.0) == "7.4",
        "{reduced}"
    );
    assert_eq!(format!("{:.0}", full * 100.0), "52", "{full}");
    assert!(
        ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE.contains("below 7.4 %")
            && ngdctl::ngd::sdp::REDUCED_ALPHA_NOTE.contains("52 %")
    );
}

/// The table of docs/theory.md (g), "Does the step size quantify robustness?", is what its
/// first command prints: ρ, disk margin and phase margin of every row, parsed from the page,
/// against compare's metrics.csv (to the quoted digits), and the smallest certified λ over the
/// uncertain box of the two ends of the α range from `ngdctl robust`.
#[test]
fn g_the_step_size_table_is_what_the_commands_print() {
    let page =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/theory.md")).unwrap();
    let rows: &[(&str, &str)] = &[
        ("NGD feasible α = 0.005", "ngd-alpha-0.005"),
        ("NGD feasible α = 0.01", "ngd-alpha-0.01"),
        ("NGD feasible α = 0.018", "ngd-alpha-0.018"),
        ("NGD feasible α = 0.025", "ngd-alpha-0.025"),
        ("NGD feasible α = 0.05", "ngd-alpha-0.05"),
        ("NGD feasible α = 0.1", "ngd-alpha-0.1"),
        ("LQR Q = 0.001 I, R = 100", "lqr-q0.001i-r100"),
        ("LQR Q = I, R = 10", "lqr-q1i-r10"),
        ("LQR Q = I, R = 1", "lqr-q1i-r1"),
        ("LQR Q = I, R = 0.1", "lqr-q1i-r0.1"),
        ("LQR Q = 5000 I, R = 0.001", "lqr-q5000i-r0.001"),
    ];
    let quoted = |label: &str| -> Vec<String> {
        let line = page
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("docs/theory.md has no row {label}"));
        line.split('|')
            .map(|c| c.trim().to_string())
            .filter(|c| !c.is_empty())
            .collect()
    };
    let number = |cell: &str| -> f64 {
        cell.trim_end_matches('°')
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "compare",
        "--alpha",
        "0.005,0.01,0.018,0.025,0.05,0.1",
        "--lqr",
        "Q=0.001I,R=100",
        "--lqr",
        "Q=I,R=10",
        "--lqr",
        "Q=I,R=1",
        "--lqr",
        "Q=I,R=0.1",
        "--lqr",
        "Q=5000I,R=0.001",
        "--out",
        "c",
        "--steps",
        "10",
        "--quiet",
    ];
    let o = run_in(dir.path(), &args);
    assert!(o.status.success(), "{}", text(&o).1);
    let (h, csv) = read_csv_rows(&dir.path().join("c/metrics.csv"));
    let col = |name: &str| h.iter().position(|x| x == name).unwrap();
    for (label, folder) in rows {
        let q = quoted(label);
        let row = csv
            .iter()
            .find(|r| r[0] == *folder)
            .unwrap_or_else(|| panic!("{folder}"));
        for (cell, column) in [(1, "spectral_radius"), (2, "disk_margin"), (4, "phase_margin_deg")] {
            let (doc, got): (f64, f64) = (number(&q[cell]), row[col(column)].parse().unwrap());
            // Half a unit of the last digit the page quotes; a feasible design is whichever
            // point the solver's path reaches (theory (f)), and that path moves with the BLAS
            // (with OpenBLAS the disk margin at α = 0.018 is 0.701718): 1e-4 relative there.
            let digits = q[cell].trim_end_matches('°').split('.').nth(1).map_or(0, str::len) as i32;
            let quoted_digits = 0.5 * 10f64.powi(-digits) * (1.0 + 1e-9);
            let tol = match label.starts_with("NGD feasible") {
                true => quoted_digits.max(1e-4 * got.abs()),
                false => quoted_digits,
            };
            assert!((doc - got).abs() <= tol, "{label} {column}: page {doc}, command {got}");
        }
    }
    let unc = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("plants/qube_servo2_uncertain.toml");
    let o = run_in(
        dir.path(),
        &[
            "robust",
            unc.to_str().unwrap(),
            "--alpha",
            "0.005,0.1",
            "--lqr",
            "Q=I,R=1",
            "--samples",
            "10",
            "--format",
            "json",
            "--out",
            "r",
        ],
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for (i, label) in ["NGD feasible α = 0.005", "NGD feasible α = 0.1", "LQR Q = I, R = 1"]
        .iter()
        .enumerate()
    {
        let doc = number(&quoted(label)[7]);
        let got = s["controllers"][i]["smallest_certified_lambda"]
            .as_f64()
            .unwrap_or_else(|| panic!("{}", s["controllers"][i]));
        // The bisection's last certified step moves with the BLAS (tests/robust.rs): 2e-5.
        assert!((doc - got).abs() <= 2e-5, "{label}: page {doc}, command {got}");
    }
}
