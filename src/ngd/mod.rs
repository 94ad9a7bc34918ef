//! Natural gradient descent control (Theorem 1 of the paper): find symmetric Y, Σ, M and
//! F (m×n) with
//!
//! ```text
//! A Y + B F = Y − 2αΣ,
//! [[λY, Z], [Z, Y]] ⪰ 0,  [[Σ − W, Z], [Z, M]] ⪰ 0,  [[M, Y], [Y, Σ]] ⪰ 0,  Z = Y − 2αΣ,
//! ```
//!
//! then K = F Y⁻¹ (u = K x), P = Y⁻¹ and A + BK = I − 2αΣP. Solved with Clarabel, then
//! certified by [`certificate::certify`].

pub mod certificate;
pub mod recovery;
pub mod sdp;
pub mod sweep;

pub use sdp::Formulation;

use crate::error::{Error, Result};
use crate::plant::Plant;
use certificate::{Certificate, Point, Tolerances};
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;
use std::time::Instant;

/// Design parameters: step size α > 0 and contraction rate 0 < λ < 1.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NgdParams {
    pub alpha: f64,
    pub lambda: f64,
}

/// The paper's λ.
pub const DEFAULT_LAMBDA: f64 = 0.99;

impl NgdParams {
    /// Checks α > 0 finite and 0 < λ < 1.
    pub fn new(alpha: f64, lambda: f64) -> Result<Self> {
        if !alpha.is_finite() || alpha <= 0.0 {
            return Err(Error::Usage(format!(
                "--alpha: must be a finite number > 0, got {alpha}"
            )));
        }
        if !lambda.is_finite() || lambda <= 0.0 || lambda >= 1.0 {
            return Err(Error::Usage(format!(
                "--lambda: must be in the open interval (0, 1), got {lambda}"
            )));
        }
        Ok(NgdParams { alpha, lambda })
    }
}

/// One solver configuration of the retry sequence.
#[derive(Debug, Clone, Serialize)]
pub struct SolverConfig {
    pub label: &'static str,
    pub direct_solve_method: &'static str,
    pub static_regularization_constant: f64,
    pub max_iter: u32,
    /// Whether the data is rescaled first ([`recovery::Scaling::balance`], exact).
    pub balanced: bool,
}

/// The documented retry sequence (docs/solver.md): Clarabel's defaults with the faer
/// solver, the same on balanced data, then larger static regularisation (which cures
/// NumericalError at the first iteration), qdldl, and regularisation on balanced data. A
/// balanced step whose scaling is the identity is skipped. After the sequence, [`design`]
/// tries solver-free points from [`recovery::placement_gain`].
pub fn retry_sequence() -> Vec<SolverConfig> {
    let cfg = |label, direct_solve_method, static_regularization_constant, max_iter, balanced| SolverConfig {
        label,
        direct_solve_method,
        static_regularization_constant,
        max_iter,
        balanced,
    };
    vec![
        cfg("faer", "faer", 1e-8, 200, false),
        cfg("faer, balanced data", "faer", 1e-8, 200, true),
        cfg("faer, static regularization 1e-6", "faer", 1e-6, 400, false),
        cfg("faer, static regularization 1e-4", "faer", 1e-4, 400, false),
        cfg("qdldl, static regularization 1e-6", "qdldl", 1e-6, 400, false),
        cfg(
            "faer, balanced data, static regularization 1e-6",
            "faer",
            1e-6,
            400,
            true,
        ),
    ]
}

/// What one attempt produced.
#[derive(Debug, Clone, Serialize)]
pub struct Attempt {
    pub settings: SolverConfig,
    /// Clarabel's status, e.g. "Solved", "PrimalInfeasible", "NumericalError".
    pub status: String,
    pub iterations: u32,
    /// Wall time of building + solving, seconds.
    pub solve_time: f64,
    /// Whether our certificate accepted the point (None when no point was returned).
    pub certified: Option<bool>,
    /// The failed checks when the certificate rejected the point.
    pub failure: Option<String>,
    /// The exact rescaling the solver saw, for a balanced step (the point was mapped back
    /// before certification on the original data).
    pub scaling: Option<recovery::Scaling>,
}

/// A certified NGD design.
#[derive(Debug, Clone)]
pub struct NgdDesign {
    pub params: NgdParams,
    pub y: DMatrix<f64>,
    pub f: DMatrix<f64>,
    pub sigma: DMatrix<f64>,
    pub m: DMatrix<f64>,
    /// K = F Y⁻¹ (m×n), for u = K x.
    pub k: DMatrix<f64>,
    /// P = Y⁻¹.
    pub p: DMatrix<f64>,
    pub closed_loop: DMatrix<f64>,
    /// Eigenvalues of A + BK, by descending modulus.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W, the true closed-loop covariance.
    pub stationary_covariance: DMatrix<f64>,
    pub certificate: Certificate,
    /// Every attempt, in order; the last one produced this design.
    pub attempts: Vec<Attempt>,
    /// The conic program that was solved.
    pub formulation: Formulation,
}

/// Options for [`design`].
#[derive(Debug, Clone, Default)]
pub struct DesignOptions {
    pub tolerances: Tolerances,
    /// Print Clarabel's iteration log (to stderr).
    pub verbose: bool,
    /// Clarabel's `max_threads` (0: its default, all cores; sweeps use 1 per design).
    pub max_threads: u32,
    /// Which equivalent conic program to solve (see [`sdp::Formulation`]).
    pub formulation: sdp::Formulation,
    /// Clarabel's `iterative_refinement_enable` for the KKT solves; `None` (the default):
    /// on for [`Formulation::Full`] (Clarabel's default, so the point stays the one CVXPY +
    /// Clarabel return, which tests/design_oracle.rs checks), off for
    /// [`Formulation::Reduced`]. With the static regularisation the refinement costs many
    /// extra triangular solves per iteration: off measured 1.1–1.2× faster at n = 4 and
    /// 2–2.5× at n = 16 with the same iteration counts (docs/benchmarks.md). Off moves the
    /// returned point within the feasible set (not the tolerances: every point is still
    /// certified). When no attempt of the retry sequence gives a certified solver point with
    /// it off, [`design`] and [`certify_gain`] walk the sequence again with it on (the design
    /// then lists the attempts of that second pass).
    pub iterative_refinement: Option<bool>,
}

impl DesignOptions {
    /// Whether Clarabel refines its KKT solves (see [`DesignOptions::iterative_refinement`]).
    pub fn refinement(&self) -> bool {
        self.iterative_refinement
            .unwrap_or(self.formulation == Formulation::Full)
    }
}

/// Solves Theorem 1 for `plant` and certifies the result, walking the retry sequence until
/// a point passes the certificate. Errors: [`Error::Infeasible`] when Clarabel proves
/// infeasibility, [`Error::CertificateFailed`] when points were returned but none
/// certified, [`Error::SolverFailed`] otherwise.
pub fn design(plant: &Plant, params: NgdParams, opts: &DesignOptions) -> Result<NgdDesign> {
    solve_refined(plant, params, opts, None)
}

/// [`solve`]; when that finds no certified solver point with iterative refinement off
/// (SolverFailed or CertificateFailed, or only the solver-free fallback point; Clarabel's
/// infeasibility certificates do not depend on it), [`solve`] again with it on, keeping the
/// first result unless the second pass has a certified solver point.
fn solve_refined(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<NgdDesign> {
    let from_solver = |d: &NgdDesign| d.attempts.last().is_some_and(|a| a.status != "Constructed");
    let refined = || {
        solve(
            plant,
            params,
            &DesignOptions {
                iterative_refinement: Some(true),
                ..opts.clone()
            },
            fixed_gain,
        )
    };
    match solve(plant, params, opts, fixed_gain) {
        Err(Error::SolverFailed(_) | Error::CertificateFailed(_)) if !opts.refinement() => refined(),
        Ok(d) if !opts.refinement() && !from_solver(&d) => match refined() {
            Ok(d2) if from_solver(&d2) => Ok(d2),
            _ => Ok(d),
        },
        other => other,
    }
}

/// Searches for Y, Σ, M (with F = K Y) satisfying Theorem 1 for a given gain K (u = K x),
/// and certifies the result for that K. When no certified point is found, the error is
/// [`Error::NotRepresentable`] with the structural reason where one applies: by
/// docs/theory.md (c), K is representable exactly when A + BK is diagonalizable with real
/// eigenvalues and ρ(A+BK) ≤ √λ.
pub fn certify_gain(plant: &Plant, k: &DMatrix<f64>, params: NgdParams, opts: &DesignOptions) -> Result<NgdDesign> {
    if k.shape() != (plant.m(), plant.n()) {
        return Err(Error::Usage(format!(
            "--gain: K is {}x{}, the plant needs {}x{} (m x n)",
            k.nrows(),
            k.ncols(),
            plant.m(),
            plant.n()
        )));
    }
    let acl = &plant.a + &plant.b * k;
    let eigs = crate::linalg::eigenvalues(&acl)?;
    let rho = eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let max_im = eigs.iter().map(|z| z.im.abs()).fold(0.0, f64::max);
    let structural = if max_im > 1e-9 * rho.max(1.0) {
        let z = eigs.iter().find(|z| z.im.abs() == max_im).copied().unwrap_or_default();
        Some(format!(
            "A+BK has complex eigenvalues ({}), but every NGD closed loop I − 2αΣP is self-adjoint in the P inner product and so has a real spectrum",
            crate::plant::format_complex(z)
        ))
    } else if rho > params.lambda.sqrt() {
        Some(format!(
            "rho(A+BK) = {rho:.6} exceeds sqrt(lambda) = {:.6}",
            params.lambda.sqrt()
        ))
    } else {
        None
    };
    if let Some(reason) = structural {
        return Err(Error::NotRepresentable(reason));
    }
    // First the solver-free construction; the certificate judges it like any other point.
    if let Some(Ok(d)) = constructive(
        plant,
        k,
        params,
        "constructive (eigenvector basis, no solver)",
        &opts.tolerances,
        None,
    )
    .map(|(_, d)| d)
    {
        return Ok(d);
    }
    solve_refined(plant, params, opts, Some(k)).map_err(|e| match e {
        Error::Infeasible(m) | Error::SolverFailed(m) | Error::CertificateFailed(m) => Error::NotRepresentable(format!(
            "the spectrum of A+BK is real with rho = {rho:.6} <= sqrt(lambda), but no certified Y, Sigma, M with F = KY was found, so A+BK is (numerically) not diagonalizable: {m}"
        )),
        other => other,
    })
}

/// Result of [`min_lambda`]: the certified design at the smallest feasible λ found.
#[derive(Debug, Clone)]
pub struct MinLambda {
    pub design: NgdDesign,
    /// Largest λ found infeasible (or uncertifiable): the minimum lies in (lower, design λ].
    pub lower: f64,
    /// Number of designs solved during the bisection.
    pub solves: usize,
    /// Bisection stops when the bracket is narrower than this.
    pub tolerance: f64,
}

/// Tolerance on λ of the bisection in [`min_lambda`].
pub const MIN_LAMBDA_TOL: f64 = 1e-6;

/// Largest λ tried by [`min_lambda`] (λ must be < 1).
pub const MAX_LAMBDA: f64 = 1.0 - 1e-9;

/// Fastest contraction: bisection on λ ∈ (0, 1) for the smallest λ at which the solver
/// returns a certified design at this α, to within [`MIN_LAMBDA_TOL`]. Every design
/// returned is certified; but by docs/theory.md (d) Theorem 1 is feasible for every λ above
/// the squared modulus of the slowest uncontrollable mode (for a controllable plant: every
/// λ > 0): the λ found is set by how far the retry sequence (with its pole-placement
/// fallback) can still certify, not by the plant.
pub fn min_lambda(plant: &Plant, alpha: f64, opts: &DesignOptions) -> Result<MinLambda> {
    let mut solves = 1;
    let mut best = design(plant, NgdParams::new(alpha, MAX_LAMBDA)?, opts).map_err(|e| match e {
        Error::Infeasible(m) => Error::Infeasible(format!("not even lambda = {MAX_LAMBDA} is feasible: {m}")),
        other => other,
    })?;
    // The certified design at λ has ρ² ≤ λ, so ρ² is also feasible: start the bracket there.
    let mut hi = best.certificate.spectral_radius.powi(2).max(f64::MIN_POSITIVE);
    if hi < MAX_LAMBDA {
        match design(plant, NgdParams::new(alpha, hi)?, opts) {
            Ok(d) => best = d,
            Err(_) => hi = MAX_LAMBDA,
        }
        solves += 1;
    } else {
        hi = MAX_LAMBDA;
    }
    let mut lo = 0.0;
    while hi - lo > MIN_LAMBDA_TOL {
        let mid = 0.5 * (lo + hi);
        solves += 1;
        match design(plant, NgdParams::new(alpha, mid)?, opts) {
            Ok(d) => {
                hi = mid;
                best = d;
            }
            Err(Error::Infeasible(_)) | Err(Error::SolverFailed(_)) | Err(Error::CertificateFailed(_)) => lo = mid,
            Err(e) => return Err(e),
        }
    }
    Ok(MinLambda {
        design: best,
        lower: lo,
        solves,
        tolerance: MIN_LAMBDA_TOL,
    })
}

/// The solver-free point of [`construct`] for the gain K (u = K x, original coordinates),
/// certified on the original data: the attempt record, and the design (its `attempts`
/// holding just that record) or the certificate's reason. With a `scaling` the point is
/// built for the balanced plant and mapped back exactly, like a balanced solver step.
/// None when no point can be built (complex or defective spectrum of A + BK).
fn constructive(
    plant: &Plant,
    k: &DMatrix<f64>,
    params: NgdParams,
    label: &'static str,
    tol: &Tolerances,
    scaling: Option<&recovery::Scaling>,
) -> Option<(Attempt, std::result::Result<NgdDesign, String>)> {
    let t0 = Instant::now();
    let (y, f, sigma, m) = match scaling {
        None => construct(plant, k, params.alpha)?,
        Some(s) => {
            let (y, f, sigma, m) = construct(&s.plant(plant), &s.gain_to_scaled(k), params.alpha)?;
            s.unscale(&y, &f, &sigma, &m)
        }
    };
    let result = finish(plant, params, y, f, sigma, m, Some(k), tol);
    let attempt = Attempt {
        settings: SolverConfig {
            label,
            direct_solve_method: "none",
            static_regularization_constant: 0.0,
            max_iter: 0,
            balanced: scaling.is_some(),
        },
        status: "Constructed".into(),
        iterations: 0,
        solve_time: t0.elapsed().as_secs_f64(),
        certified: Some(result.is_ok()),
        failure: result.as_ref().err().cloned(),
        scaling: scaling.cloned(),
    };
    let result = result.map(|mut d| {
        d.attempts = vec![attempt.clone()];
        d
    });
    Some((attempt, result))
}

/// What the theory says about feasibility before any solver runs (docs/theory.md): every
/// NGD closed loop has a real spectrum inside √λ ((a)), no gain moves an uncontrollable
/// mode, and with those modes real and inside √λ Theorem 1 is feasible ((d); for a
/// controllable plant: every λ ∈ (0, 1)).
#[derive(Debug, Clone, PartialEq)]
pub enum Feasibility {
    /// Feasible (every uncontrollable mode real and strictly inside √λ, or none), unless
    /// the uncontrollable block is defective, which no tolerance-free test tells.
    Feasible,
    /// Infeasible, with the reason: an uncontrollable mode is complex or outside √λ.
    Infeasible(String),
    /// An uncontrollable mode within rounding of √λ or of the real axis: the solver decides.
    Undecided,
}

/// Relative margin of [`feasibility`]: |Im μ| above it is complex, below 1e-3 of it real;
/// |μ| beyond √λ·(1 ± it) is outside (inside).
const FEASIBILITY_MARGIN: f64 = 1e-6;

/// [`Feasibility`] of Theorem 1 for the plant's uncontrollable modes and λ.
pub fn feasibility(plant: &Plant, lambda: f64) -> Feasibility {
    let r = lambda.sqrt();
    let mut verdict = Feasibility::Feasible;
    for mode in &plant.uncontrollable {
        let z = mode.eigenvalue;
        let at = crate::plant::format_complex(z);
        if z.im.abs() > FEASIBILITY_MARGIN * z.norm().max(1e-300) {
            return Feasibility::Infeasible(format!(
                "the uncontrollable mode at {at} is complex, and no gain moves it, but every NGD closed loop has a real spectrum (docs/theory.md (a))"
            ));
        }
        if z.norm() > r * (1.0 + FEASIBILITY_MARGIN) {
            return Feasibility::Infeasible(format!(
                "the uncontrollable mode at {at} has |λ| = {:.9} > sqrt(lambda) = {r:.9}, and no gain moves it",
                z.norm()
            ));
        }
        if z.im.abs() > 1e-3 * FEASIBILITY_MARGIN * z.norm() || z.norm() > r * (1.0 - FEASIBILITY_MARGIN) {
            verdict = Feasibility::Undecided;
        }
    }
    verdict
}

/// Solves Theorem 1 (optionally with F = K Y) and certifies, walking the retry sequence;
/// for a free gain, then the solver-free point of a pole-placement gain. Clarabel's
/// PrimalInfeasible on balanced data (or data that balancing leaves unchanged) ends the
/// sequence; on unbalanced data it only skips to the balanced steps, because Clarabel
/// reports it for feasible but badly scaled plants (docs/solver.md). AlmostPrimalInfeasible
/// ends nothing, but both are reported as infeasibility when no point certifies.
fn solve(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<NgdDesign> {
    let at = format!("alpha = {}, lambda = {}", params.alpha, params.lambda);
    let structure = match fixed_gain {
        None => feasibility(plant, params.lambda),
        Some(_) => Feasibility::Undecided,
    };
    if let Feasibility::Infeasible(reason) = &structure {
        return Err(Error::Infeasible(format!(
            "Theorem 1 has no solution for {at}: {reason}"
        )));
    }
    let mut attempts: Vec<Attempt> = Vec::new();
    let mut infeasible = false;
    let mut almost_infeasible = false;
    let mut last_cert_failure = None;
    let balance = recovery::Scaling::balance(&plant.a, &plant.b, &plant.w);
    for cfg in retry_sequence() {
        if cfg.balanced && balance.is_identity() || infeasible && !cfg.balanced {
            continue;
        }
        let t0 = Instant::now();
        let scaling = cfg.balanced.then_some(&balance);
        let scaled = scaling.map(|s| {
            (
                s.apply(&plant.a, &plant.b, &plant.w),
                fixed_gain.map(|k| s.gain_to_scaled(k)),
            )
        });
        let ((a, b, w), gain) = match &scaled {
            Some(((a, b, w), k)) => ((a, b, w), k.as_ref()),
            None => ((&plant.a, &plant.b, &plant.w), fixed_gain),
        };
        let data = sdp::build(a, b, w, params.alpha, params.lambda, gain, opts.formulation);
        let settings = DefaultSettings {
            max_threads: opts.max_threads,
            direct_solve_method: cfg.direct_solve_method.to_string(),
            static_regularization_constant: cfg.static_regularization_constant,
            max_iter: cfg.max_iter,
            verbose: opts.verbose,
            iterative_refinement_enable: opts.refinement(),
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&data.p, &data.q, &data.a, &data.b, &data.cones, settings)
            .map_err(|e| Error::SolverFailed(format!("Clarabel rejected the problem: {e}")))?;
        if opts.verbose {
            // Clarabel logs to stdout by default; stdout is reserved for results.
            clarabel::io::ConfigurablePrintTarget::print_to_stream(&mut solver, Box::new(std::io::stderr()));
        }
        solver.solve();
        let sol = &solver.solution;
        let mut attempt = Attempt {
            settings: cfg.clone(),
            status: format!("{:?}", sol.status),
            iterations: sol.iterations,
            solve_time: t0.elapsed().as_secs_f64(),
            certified: None,
            failure: None,
            scaling: scaling.cloned(),
        };
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let (y, f, sigma, m) = sdp::read_point(&data.layout, &sol.x, a, b, w, params.alpha);
                let (y, f, sigma, m) = match scaling {
                    Some(s) => s.unscale(&y, &f, &sigma, &m),
                    None => (y, f, sigma, m),
                };
                match finish(plant, params, y, f, sigma, m, fixed_gain, &opts.tolerances) {
                    Ok(mut d) => {
                        attempt.certified = Some(true);
                        attempts.push(attempt);
                        d.attempts = attempts;
                        d.formulation = opts.formulation;
                        return Ok(d);
                    }
                    Err(reason) => {
                        attempt.certified = Some(false);
                        attempt.failure = Some(reason.clone());
                        last_cert_failure = Some(reason);
                    }
                }
            }
            SolverStatus::PrimalInfeasible => infeasible = true,
            SolverStatus::AlmostPrimalInfeasible => almost_infeasible = true,
            _ => {}
        }
        attempts.push(attempt);
        if infeasible && (cfg.balanced || balance.is_identity()) {
            break;
        }
    }
    if fixed_gain.is_none() {
        // Balanced units first (better conditioned eigenvectors for badly scaled plants).
        let scalings = match balance.is_identity() {
            true => vec![None],
            false => vec![Some(&balance), None],
        };
        let tries = recovery::PLACEMENTS
            .into_iter()
            .flat_map(|p| scalings.iter().map(move |s| (p, *s)));
        for ((label, chebyshev, c), scaling) in tries {
            let poles = recovery::placement_poles(plant.n(), params.lambda, chebyshev, c);
            let gain = match scaling {
                None => recovery::placement_gain(plant, &poles),
                Some(s) => recovery::placement_gain(&s.plant(plant), &poles).map(|k| s.gain_from_scaled(&k)),
            };
            let Some((attempt, result)) =
                gain.and_then(|k| constructive(plant, &k, params, label, &opts.tolerances, scaling))
            else {
                continue;
            };
            attempts.push(attempt);
            // Not a solver's point: a rejected one does not turn a solver failure into exit code 7.
            if let Ok(mut d) = result {
                d.attempts = attempts;
                d.formulation = opts.formulation;
                return Ok(d);
            }
        }
    }
    let claimed_infeasible = infeasible || almost_infeasible;
    let tried = attempts
        .iter()
        .map(|a| match (a.status.as_str(), a.settings.balanced) {
            ("Constructed", true) => format!("{}, balanced data → {}", a.settings.label, a.status),
            _ => format!("{} → {}", a.settings.label, a.status),
        })
        .collect::<Vec<_>>()
        .join(", ");
    Err(if claimed_infeasible && structure == Feasibility::Feasible {
        Error::SolverFailed(format!(
            "no certified point for {at}, although Theorem 1 is feasible here ({}; docs/theory.md (d)); Clarabel's report of infeasibility is a numerical failure (tried: {tried})",
            if plant.uncontrollable.is_empty() {
                "the plant is controllable".to_string()
            } else {
                "every uncontrollable mode is real and inside sqrt(lambda)".to_string()
            }
        ))
    } else if claimed_infeasible {
        Error::Infeasible(format!(
            "Theorem 1 has no solution for {at} (Clarabel certificate of primal infeasibility; tried: {tried})"
        ))
    } else if let Some(reason) = last_cert_failure {
        Error::CertificateFailed(format!("{at}: {reason} (tried: {tried})"))
    } else {
        Error::SolverFailed(format!("no usable point for {at} (tried: {tried})"))
    })
}

/// K = F Y⁻¹ (or the given gain), then [`polish`], P = Y⁻¹ and the certificate;
/// Err(reason) when Y is not positive definite or a check fails.
#[allow(clippy::too_many_arguments)]
fn finish(
    plant: &Plant,
    params: NgdParams,
    y: DMatrix<f64>,
    f: DMatrix<f64>,
    sigma: DMatrix<f64>,
    m: DMatrix<f64>,
    fixed_gain: Option<&DMatrix<f64>>,
    tol: &Tolerances,
) -> std::result::Result<NgdDesign, String> {
    let chol = nalgebra::Cholesky::new(y.clone()).ok_or("Y is not positive definite")?;
    // K = F Y⁻¹ ⇔ Y Kᵀ = Fᵀ (Y symmetric). A given gain is certified as given.
    let k = match fixed_gain {
        Some(k) => k.clone(),
        None => chol.solve(&f.transpose()).transpose(),
    };
    let (y, f, sigma) = polish(plant, params.alpha, &k, y, f, sigma);
    let chol = nalgebra::Cholesky::new(y.clone()).ok_or("Y is not positive definite after polishing")?;
    let p = crate::linalg::symmetrize(&chol.inverse());
    let pt = Point {
        a: &plant.a,
        b: &plant.b,
        w: &plant.w,
        alpha: params.alpha,
        lambda: params.lambda,
        y: &y,
        f: &f,
        sigma: &sigma,
        m: &m,
        k: &k,
    };
    let c = certificate::certify(&pt, tol).map_err(|e| e.to_string())?;
    if !c.certificate.passed {
        return Err(c.certificate.failures());
    }
    Ok(NgdDesign {
        params,
        y,
        f,
        sigma,
        m,
        k,
        p,
        closed_loop: c.closed_loop,
        eigenvalues: c.eigenvalues,
        stationary_covariance: c.stationary_covariance,
        certificate: c.certificate,
        attempts: Vec::new(),
        formulation: Formulation::Full,
    })
}

/// Makes the equality of Theorem 1 hold to rounding for the gain K, so that the identity
/// A + BK = I − 2αΣP is exact rather than off by (residual)·P, which matters when P = Y⁻¹ is
/// ill-conditioned. With A_cl = A + BK it projects Y (least-norm change, in the coordinates
/// of its upper triangle) onto the subspace {Y = Yᵀ : A_cl Y symmetric}, then sets
/// F = K Y and Σ = (I − A_cl) Y / (2α). M is kept. The change is of the size of the solver's
/// residual; the certificate then re-checks every LMI on the polished point. If the
/// projection cannot be computed, the solver's point is returned unchanged.
pub fn polish(
    plant: &Plant,
    alpha: f64,
    k: &DMatrix<f64>,
    y: DMatrix<f64>,
    f: DMatrix<f64>,
    sigma: DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = plant.n();
    let acl = &plant.a + &plant.b * k;
    // E δ = c: the strict upper triangle of A_cl Y − Y A_clᵀ (antisymmetric) must vanish.
    let strict = |x: &DMatrix<f64>| -> Vec<f64> {
        (0..n)
            .flat_map(|c| (0..c).map(move |r| (r, c)))
            .map(|(r, c)| x[(r, c)])
            .collect()
    };
    let comm = |x: &DMatrix<f64>| &acl * x - x * acl.transpose();
    let neq = n * (n - 1) / 2;
    let nvar = n * (n + 1) / 2;
    if neq == 0 {
        let ys = y.clone();
        let sig = crate::linalg::symmetrize(&((DMatrix::identity(n, n) - &acl) * &ys / (2.0 * alpha)));
        return (ys, k * &y, sig);
    }
    let mut e = DMatrix::zeros(neq, nvar);
    let mut col = 0;
    for j in 0..n {
        for i in 0..=j {
            let mut basis = DMatrix::zeros(n, n);
            basis[(i, j)] = 1.0;
            basis[(j, i)] = 1.0;
            e.set_column(col, &nalgebra::DVector::from_vec(strict(&comm(&basis))));
            col += 1;
        }
    }
    let c = nalgebra::DVector::from_vec(strict(&comm(&y)));
    let scale = e.amax().max(f64::MIN_POSITIVE);
    let Some(svd) = nalgebra::SVD::try_new(e, true, true, crate::linalg::EPS, 10_000) else {
        return (y, f, sigma);
    };
    let Ok(delta) = svd.solve(&c, 1e-12 * scale) else {
        return (y, f, sigma);
    };
    let mut y2 = y.clone();
    let mut idx = 0;
    for j in 0..n {
        for i in 0..=j {
            y2[(i, j)] -= delta[idx];
            if i != j {
                y2[(j, i)] -= delta[idx];
            }
            idx += 1;
        }
    }
    if !crate::linalg::all_finite(&y2) {
        return (y, f, sigma);
    }
    let sig = crate::linalg::symmetrize(&((DMatrix::identity(n, n) - &acl) * &y2 / (2.0 * alpha)));
    let f2 = k * &y2;
    (y2, f2, sig)
}

/// A feasible point of Theorem 1 for a given gain K, built without a solver (the proof of
/// docs/theory.md (c)). Requires A_cl = A + BK = V D V⁻¹ with D real, |dᵢ| < 1:
/// Y₀ = V Vᵀ (so A_cl Y₀ = V D Vᵀ is symmetric), Σ₀ = (I − A_cl) Y₀ / (2α) = V (I − D) Vᵀ/(2α),
/// M₀ = 2 Y₀ Σ₀⁻¹ Y₀, then everything is scaled by c so that c (Σ₀ − ½ A_cl Σ₀ A_clᵀ) ⪰ 2W,
/// which makes LMI 2 hold with margin (Σ₀ − ½ A_cl Σ₀ A_clᵀ = V (I−D)(I − ½D²) Vᵀ/(2α) ≻ 0).
/// Returns None when the eigenvectors cannot be found (complex or defective spectrum).
pub fn construct(
    plant: &Plant,
    k: &DMatrix<f64>,
    alpha: f64,
) -> Option<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    let n = plant.n();
    let acl = &plant.a + &plant.b * k;
    let v = real_eigenvectors(&acl)?;
    let y0 = &v * v.transpose();
    let sigma0 = crate::linalg::symmetrize(&((DMatrix::identity(n, n) - &acl) * &y0 / (2.0 * alpha)));
    let s_chol = nalgebra::Cholesky::new(sigma0.clone())?;
    let m0 = crate::linalg::symmetrize(&(&y0 * s_chol.solve(&y0) * 2.0));
    let g = crate::linalg::symmetrize(&(&sigma0 - &acl * &sigma0 * acl.transpose() * 0.5));
    let l = nalgebra::Cholesky::new(g)?.l();
    let li = l.try_inverse()?;
    let c = 2.0
        * crate::linalg::sym_eigenvalues(&(&li * &plant.w * li.transpose()))
            .ok()?
            .max();
    if !(c.is_finite() && c > 0.0) {
        return None;
    }
    let y = y0 * c;
    Some((y.clone(), k * &y, sigma0 * c, m0 * c))
}

/// V with A V = V D, D real diagonal, columns of unit norm; None for a complex spectrum or
/// when an eigenvalue's numerical null space is smaller than its multiplicity (defective).
fn real_eigenvectors(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eigs = crate::linalg::eigenvalues(a).ok()?;
    let scale = a.amax().max(1.0);
    if eigs.iter().any(|z| z.im.abs() > 1e-9 * scale) {
        return None;
    }
    let mut mu: Vec<f64> = eigs.iter().map(|z| z.re).collect();
    mu.sort_by(f64::total_cmp);
    let mut v = DMatrix::zeros(n, n);
    let mut col = 0;
    let mut i = 0;
    while i < n {
        // A cluster of (numerically) repeated eigenvalues.
        let mut j = i + 1;
        while j < n && mu[j] - mu[j - 1] <= 1e-8 * scale {
            j += 1;
        }
        let mult = j - i;
        let center = mu[i..j].iter().sum::<f64>() / mult as f64;
        let shifted = a - DMatrix::identity(n, n) * center;
        let svd = nalgebra::SVD::try_new(shifted, false, true, crate::linalg::EPS, 10_000)?;
        let vt = svd.v_t?;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&p, &q| svd.singular_values[p].total_cmp(&svd.singular_values[q]));
        for &idx in order.iter().take(mult) {
            if svd.singular_values[idx] > 1e-6 * scale {
                return None;
            }
            v.set_column(col, &vt.row(idx).transpose());
            col += 1;
        }
        i = j;
    }
    // A (numerically) singular V means the eigenvectors do not span: defective.
    let sv = crate::linalg::singular_values(&v).ok()?;
    (sv.last().copied().unwrap_or(0.0) > 1e-10 * sv[0]).then_some(v)
}
