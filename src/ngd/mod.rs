//! Natural gradient descent control (Theorem 1 of the paper): find symmetric Y, Σ, M and
//! F (m×n) with
//!
//! ```text
//! A Y + B F = Y − 2αΣ,
//! [[λY, Z], [Z, Y]] ⪰ 0,  [[Σ − W, Z], [Z, M]] ⪰ 0,  [[M, Y], [Y, Σ]] ⪰ 0,  Z = Y − 2αΣ,
//! ```
//!
//! then K = F Y⁻¹ (u = K x), P = Y⁻¹ and A + BK = I − 2αΣP. Solved with Clarabel, then
//! certified by [`certify`] (polish, then [`certificate::evaluate_with_limits`]).

pub mod attempt;
pub mod certificate;
pub mod construction;
pub mod kkt;
pub mod limited;
pub mod objective;
pub mod polish;
pub mod progress;
pub mod recovery;
pub mod sdp;
pub mod solve;
pub mod sweep;

pub use attempt::{retry_sequence, Attempt, ClarabelStep, Construction, IpmStep, Kkt, SolverChoice, Status, Step};
pub use objective::{Achieved, Objective};
pub use polish::polish;
pub use sdp::Formulation;
pub use solve::solve;

use crate::error::{Error, Result};
use crate::plant::Plant;
use certificate::{Certificate, Problem, Tolerances};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// The variables (Y, F, Σ, M) of Theorem 1: Y, Σ, M n×n symmetric, F m×n.
#[derive(Debug, Clone, PartialEq)]
pub struct Variables {
    /// Y = P⁻¹.
    pub y: DMatrix<f64>,
    /// F = K Y.
    pub f: DMatrix<f64>,
    /// Σ (the design variable, not the closed-loop covariance).
    pub sigma: DMatrix<f64>,
    /// M.
    pub m: DMatrix<f64>,
}

/// Design parameters: step size α > 0 and contraction rate 0 < λ < 1.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NgdParams {
    /// Step size α > 0 of the natural gradient flow.
    pub alpha: f64,
    /// Contraction rate λ ∈ (0, 1): Theorem 1 gives ρ(A + BK) ≤ √λ.
    pub lambda: f64,
}

/// The paper's λ.
pub const DEFAULT_LAMBDA: f64 = 0.99;

impl NgdParams {
    /// Checks α > 0 finite and 0 < λ < 1. The errors name the parameter (`alpha: …`,
    /// `lambda: …`), not a command-line flag: the CLI adds its `--`.
    pub fn new(alpha: f64, lambda: f64) -> Result<Self> {
        if !alpha.is_finite() || alpha <= 0.0 {
            return Err(Error::Usage(format!("alpha: must be a finite number > 0, got {alpha}")));
        }
        if !lambda.is_finite() || lambda <= 0.0 || lambda >= 1.0 {
            return Err(Error::Usage(format!(
                "lambda: must be in the open interval (0, 1), got {lambda}"
            )));
        }
        Ok(NgdParams { alpha, lambda })
    }
}

/// A point that passed the certificate ([`certify`]): the numbers of a design, without
/// where they came from.
#[derive(Debug, Clone)]
pub struct Certified {
    /// α and λ.
    pub params: NgdParams,
    /// Y = P⁻¹ (n×n), the polished point.
    pub y: DMatrix<f64>,
    /// F = K Y (m×n).
    pub f: DMatrix<f64>,
    /// Σ, the design variable of Theorem 1 (not the closed-loop covariance).
    pub sigma: DMatrix<f64>,
    /// M (n×n).
    pub m: DMatrix<f64>,
    /// K = F Y⁻¹ (m×n), for u = K x.
    pub k: DMatrix<f64>,
    /// P = Y⁻¹.
    pub p: DMatrix<f64>,
    /// A + BK.
    pub closed_loop: DMatrix<f64>,
    /// Eigenvalues of A + BK, by descending modulus.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W, the true closed-loop covariance.
    pub stationary_covariance: DMatrix<f64>,
    /// Our own checks of the point, every one passed.
    pub certificate: Certificate,
}

/// A certified NGD design: the certified point ([`Certified`], whose fields it derefs to)
/// and how it was found.
#[derive(Debug, Clone)]
pub struct NgdDesign {
    /// The certified numbers.
    pub point: Certified,
    /// Every attempt, in order; the last one produced this design.
    pub attempts: Vec<Attempt>,
    /// The conic program that was solved.
    pub formulation: Formulation,
    /// What the design's objective achieved (None for [`Objective::Feasible`]).
    pub achieved: Option<Achieved>,
}

impl NgdDesign {
    /// The design of `point`, found by the last of `attempts`.
    pub fn new(point: Certified, attempts: Vec<Attempt>, formulation: Formulation, achieved: Option<Achieved>) -> Self {
        NgdDesign {
            point,
            attempts,
            formulation,
            achieved,
        }
    }
}

impl std::ops::Deref for NgdDesign {
    type Target = Certified;
    fn deref(&self) -> &Certified {
        &self.point
    }
}

/// Options for [`design`] and [`certify_gain`].
#[derive(Debug, Clone)]
pub struct DesignOptions {
    /// The certificate's limits.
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
    /// Whether a design may end with the solver-free pole-placement fallback
    /// ([`construction::fallback`]) when no solver point certifies (default true; false
    /// shows what Clarabel alone reaches).
    pub fallback: bool,
    /// Whether [`certify_gain`] rejects a gain by its closed-loop spectrum before any
    /// point is sought (default true; false hands every gain to the construction and the
    /// conic program, to show that they find no certifiable point either).
    pub spectrum_precheck: bool,
    /// The solver tried first; the other one follows in the retry sequence
    /// ([`retry_sequence`]). Default Clarabel.
    pub solver: SolverChoice,
    /// ngd-ipm's iteration limit, when not its default (200); for tests that make its step
    /// fail.
    pub ipm_max_iter: Option<u32>,
    /// What the design optimises ([`Objective`]; default [`Objective::Feasible`], Theorem 1
    /// alone). An optimum is solved in the reduced form by the steps that support it
    /// ([`Step::supports`]) and never ends with the solver-free construction (a constructed
    /// point is not the optimum).
    pub objective: Objective,
    /// Show each solver step's progress on stderr ([`progress::Progress`]: solver, step
    /// label, iteration, residuals, gap, elapsed time) once it has run for
    /// [`PROGRESS_AFTER`], for Clarabel's and ngd-ipm's steps and the relaxation solves of
    /// the minimal λ; drawn only when stderr is a terminal. Default false (the CLI sets it
    /// unless --quiet or --format json).
    pub progress: bool,
}

/// How long a solve runs before [`DesignOptions::progress`] shows anything, seconds.
pub const PROGRESS_AFTER: f64 = 0.5;

impl Default for DesignOptions {
    fn default() -> Self {
        DesignOptions {
            tolerances: Tolerances::default(),
            verbose: false,
            max_threads: 0,
            formulation: Formulation::Full,
            iterative_refinement: None,
            fallback: true,
            spectrum_precheck: true,
            solver: SolverChoice::Clarabel,
            ipm_max_iter: None,
            progress: false,
            objective: Objective::Feasible,
        }
    }
}

impl DesignOptions {
    /// Whether Clarabel refines its KKT solves (see [`DesignOptions::iterative_refinement`]).
    pub fn refinement(&self) -> bool {
        self.iterative_refinement
            .unwrap_or(self.formulation == Formulation::Full)
    }
}

/// Solves Theorem 1 for `plant` and certifies the result, walking the retry sequence until
/// a point passes the certificate. Errors: [`Error::Infeasible`] when a solver proves
/// infeasibility, [`Error::CertificateFailed`] when points were returned but none
/// certified, [`Error::SolverFailed`] otherwise.
///
/// With limits (`plant.limits.is_active()`, docs/theory.md (e)) the program has the limit
/// constraints too, the certificate checks them ([`certificate::LimitCertificate`]), and an
/// infeasible problem's error names the limit whose removal restores feasibility
/// ([`limited::explain_infeasible`]).
///
/// A robust plant ([`Plant::robust`], docs/theory.md (g)) adds the vertex LMIs of
/// [`sdp::VertexRows`] (solved by Clarabel only: ngd-ipm has no rows for them) and their
/// check ([`certificate::evaluate_vertices`]); when no design exists the error names the
/// corner that prevents it ([`explain_robust`]).
pub fn design(plant: &Plant, params: NgdParams, opts: &DesignOptions) -> Result<NgdDesign> {
    match unexplained(plant, params, opts) {
        Err(e @ (Error::Infeasible(_) | Error::SolverFailed(_) | Error::CertificateFailed(_)))
            if !plant.robust.is_empty() =>
        {
            Err(explain_robust(plant, params, opts, e)?)
        }
        other => other,
    }
}

/// Why a robust design failed, by solving Theorem 1 with one corner's vertex LMI at a time
/// (docs/theory.md (g), "When no robust design exists"): the nominal plant's own error when
/// it alone has no design; else the first corner that alone has none, named by its δ, with
/// the constraint (contraction at λ, or the limits where the corner contracts without
/// them); else that no single corner prevents it. Infeasible (exit 5) unless the nominal
/// plant's own error says otherwise.
pub fn explain_robust(plant: &Plant, params: NgdParams, opts: &DesignOptions, err: Error) -> Result<Error> {
    let with = |robust: Vec<usize>, p: &Plant| Plant { robust, ..p.clone() };
    let fails = |p: &Plant| match unexplained(p, params, opts) {
        Ok(_) => Ok(None),
        Err(e @ (Error::Infeasible(_) | Error::SolverFailed(_) | Error::CertificateFailed(_))) => Ok(Some(e)),
        Err(e) => Err(e),
    };
    let at = format!("alpha = {}, lambda = {}", params.alpha, params.lambda);
    if let Some(e) = fails(&with(Vec::new(), plant))? {
        return Ok(e);
    }
    let unc = plant.uncertainty.clone().unwrap_or_default();
    let corners = plant.robust_corners();
    let mut blocking = Vec::new();
    for c in &corners {
        if let Some(e) = fails(&with(vec![c.index], plant))? {
            blocking.push((c, e));
        }
    }
    let Some((c, e)) = blocking.first() else {
        return Ok(Error::Infeasible(format!(
            "no robust design for {at}: Theorem 1 with the vertex LMI of each of the {} corners alone has a certified design, but not with all of them together, so no single corner prevents it ({err})",
            corners.len()
        )));
    };
    let how = match e {
        Error::Infeasible(_) => "Clarabel's certificate of infeasibility",
        _ => "no certified point found, not a proof",
    };
    let unlimited = Plant {
        limits: crate::limits::Limits::unlimited(plant.n(), plant.m()),
        ..with(vec![c.index], plant)
    };
    let constraint = match plant.limits.is_active() && fails(&unlimited)?.is_none() {
        true => format!("the limits with contraction at lambda = {}", params.lambda),
        false => format!("contraction at lambda = {}", params.lambda),
    };
    let more = match blocking.len() {
        1 => String::new(),
        k => format!("; {} more corners alone have none either", k - 1),
    };
    Ok(Error::Infeasible(format!(
        "no robust design for {at}: {constraint} at the corner {} (corner {} of {}) has no design even beside the nominal plant alone ({how}){more}",
        unc.describe(&c.delta),
        c.index,
        corners.len()
    )))
}

/// [`design`] without the robust explanation (the bisections call it at every step).
fn unexplained(plant: &Plant, params: NgdParams, opts: &DesignOptions) -> Result<NgdDesign> {
    if opts.objective == Objective::Effort {
        return effort_design(plant, params, opts);
    }
    match solve_refined(plant, params, opts, None) {
        Err(e @ (Error::Infeasible(_) | Error::SolverFailed(_) | Error::CertificateFailed(_)))
            if plant.limits.is_active() =>
        {
            // The explanation is about Theorem 1's feasible set under the limits, which every
            // objective shares.
            let feasible = DesignOptions {
                objective: Objective::Feasible,
                ..opts.clone()
            };
            Err(limited::explain_infeasible(plant, params, &feasible, e)?)
        }
        other => other,
    }
}

/// [`Objective::Effort`] in its two stages: τ₀ = min tr(W⁻¹Y) ([`Objective::Spread`]), then
/// min γ with tr(W⁻¹Y) ≤ [`objective::EFFORT_SPREAD`]·τ₀ ([`Objective::EffortWithin`]). The
/// design lists both stages' attempts.
fn effort_design(plant: &Plant, params: NgdParams, opts: &DesignOptions) -> Result<NgdDesign> {
    let stage = |objective| {
        unexplained(
            plant,
            params,
            &DesignOptions {
                objective,
                ..opts.clone()
            },
        )
    };
    let spread = stage(Objective::Spread)?;
    let tau0 = objective::spread(plant, &spread.y);
    let mut d = stage(Objective::EffortWithin(objective::EFFORT_SPREAD * tau0))?;
    let mut attempts = spread.attempts;
    attempts.append(&mut d.attempts);
    d.attempts = attempts;
    Ok(d)
}

/// [`synthesize`]; when that finds no certified solver point with iterative refinement off
/// (SolverFailed or CertificateFailed, or only the solver-free fallback point; Clarabel's
/// infeasibility certificates do not depend on it), [`synthesize`] again with it on, keeping the
/// first result unless the second pass has a certified solver point.
pub(crate) fn solve_refined(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<NgdDesign> {
    let from_solver = |d: &NgdDesign| d.attempts.last().is_some_and(Attempt::from_solver);
    let refined = || {
        synthesize(
            plant,
            params,
            &DesignOptions {
                iterative_refinement: Some(true),
                ..opts.clone()
            },
            fixed_gain,
        )
    };
    match synthesize(plant, params, opts, fixed_gain) {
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
            "gain K is {}x{}, the plant needs {}x{} (m x n)",
            k.nrows(),
            k.ncols(),
            plant.m(),
            plant.n()
        )));
    }
    let acl = &plant.a + &plant.b * k;
    let eigs = crate::linalg::eigenvalues(&acl)?;
    let rho = eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let structural = opts.tolerances.spectrum_reason(&eigs, params.lambda);
    if let (Some(reason), true) = (&structural, opts.spectrum_precheck) {
        return Err(Error::NotRepresentable(reason.clone()));
    }
    // First the solver-free construction (in the plant's units, then in balanced units when
    // balancing changes anything); the certificate judges it like any other point.
    let balance = recovery::Scaling::balance(&plant.a, &plant.b, &plant.w);
    let scalings = match balance.is_identity() {
        true => vec![None],
        false => vec![None, Some(&balance)],
    };
    for scaling in scalings {
        let construction = Construction {
            label: "eigenvector basis (no solver)".into(),
            method: "eigenvector basis",
            poles: Vec::new(),
            balanced: scaling.is_some(),
        };
        if let (attempt, Some(point)) =
            construction::attempt(plant, Ok(k), params, construction, &opts.tolerances, scaling)
        {
            return Ok(NgdDesign::new(point, vec![attempt], Formulation::Full, None));
        }
    }
    solve_refined(plant, params, opts, Some(k)).map_err(|e| match e {
        Error::Infeasible(m) | Error::SolverFailed(m) | Error::CertificateFailed(m) => Error::NotRepresentable(match structural {
            Some(reason) => format!("{reason}; neither the construction nor the conic program found a certified point either: {m}"),
            None => format!(
                "the spectrum of A+BK is real with rho = {rho:.6} <= sqrt(lambda), but neither the eigenvector construction nor the conic program found a point that passes the certificate (A+BK may be defective or too ill-conditioned to certify): {m}"
            ),
        }),
        other => other,
    })
}

/// Result of [`min_lambda`]: the certified design at the smallest λ the bisection certified
/// numerically (not a smallest feasible λ: for a controllable plant the infimum is 0,
/// docs/theory.md (d)).
#[derive(Debug, Clone)]
pub struct MinLambda {
    /// How each λ was decided and which solver the design came from, one sentence.
    pub method: String,
    /// The design at the smallest certified λ: the tightest λ the written gain certifies
    /// at, rounded up to [`MinLambda::digits`] significant digits ([`tighten`]).
    pub design: NgdDesign,
    /// The largest λ at which the bisection found no design, when it lies below the
    /// design's λ (None when the written gain certifies at or below it). Not an
    /// infeasibility proof unless [`MinLambda::lower_proof`] says so.
    pub lower: Option<f64>,
    /// Why no design exists at `lower`, when the theory proves it (an uncontrollable mode
    /// outside √lower, docs/theory.md (d)); None: `lower` is only where no solve certified.
    pub lower_proof: Option<String>,
    /// The bisection's own bracket (bisection_lower, bisection_upper]: where its last solve
    /// found no design, and the λ its design was solved at, before [`tighten`].
    pub bisection_lower: f64,
    /// See [`MinLambda::bisection_lower`].
    pub bisection_upper: f64,
    /// Significant digits the bracket supports: λ is printed, and the folder named, with
    /// these (the bracket's width is at least one unit of the last digit).
    pub digits: usize,
    /// Number of designs solved during the bisection.
    pub solves: usize,
    /// The width of the final bracket (lower, design λ]. Without limits the bisection's stop
    /// width [`MIN_LAMBDA_TOL`]; with limits λ − lower: at most
    /// [`limited::LIMITED_REL_TOL`]·λ, or more when the design at the bisection's upper end
    /// did not certify and λ was moved up until one did.
    pub tolerance: f64,
    /// Limited: the smallest λ with a design under the plant's limits, exact up to the
    /// bracket (a quasi-convex problem); Numerical: no limit is active, the infimum is 0
    /// (docs/theory.md (d)) and the value is only where the numerics stop.
    pub kind: MinLambdaKind,
    /// The limits that bind at the minimum (those without which a smaller λ is feasible),
    /// human-readable, e.g. "input u (|u| ≤ 10 V)"; empty for Numerical.
    pub binding: Vec<String>,
}

/// What a bisection on λ found, before [`tighten`] reports it as a [`MinLambda`].
#[derive(Debug, Clone)]
pub struct Bisection {
    /// See [`MinLambda::method`].
    pub method: String,
    /// The certified design at the bracket's upper end.
    pub design: NgdDesign,
    /// The bracket's lower end: where the last solve found no design (0 when none did).
    pub lower: f64,
    /// See [`MinLambda::solves`].
    pub solves: usize,
    /// See [`MinLambda::tolerance`].
    pub tolerance: f64,
    /// See [`MinLambda::kind`].
    pub kind: MinLambdaKind,
    /// See [`MinLambda::binding`].
    pub binding: Vec<String>,
}

/// What the λ of [`MinLambda`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MinLambdaKind {
    /// With limits: the smallest λ under the limits, to the bisection's bracket.
    Limited,
    /// Without limits: the smallest λ certified numerically; the infimum is 0.
    Numerical,
    /// Without limits, robust (docs/theory.md (g)): the smallest λ with a certified design
    /// whose vertex LMIs hold at every corner; a real minimum (the set of such λ is an
    /// interval, as in (e)), to the bisection's bracket, each step decided by a solve.
    Robust,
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
///
/// With limits this is [`limited::min_lambda`]: a real minimum, [`MinLambdaKind::Limited`].
pub fn min_lambda(plant: &Plant, alpha: f64, opts: &DesignOptions) -> Result<MinLambda> {
    let m = match plant.limits.is_active() {
        true => limited::min_lambda(plant, alpha, opts)?,
        false => numerical_min_lambda(plant, alpha, opts)?,
    };
    tighten(plant, alpha, opts, m)
}

/// Significant digits that resolve a bracket of width `width` at `value`: the last one
/// has the unit of the largest power of ten ≤ width.
pub fn bracket_digits(value: f64, width: f64) -> usize {
    if !(value > 0.0 && width > 0.0 && value.is_finite() && width.is_finite()) {
        return 17;
    }
    let d = value.log10().floor() - width.log10().floor() + 1.0;
    d.clamp(1.0, 17.0) as usize
}

/// The smallest decimal with `digits` significant digits that is ≥ x (x > 0), as the f64
/// nearest to it, moved up by one unit of the last digit if that rounded below x.
pub fn round_up(x: f64, digits: usize) -> f64 {
    let e = x.log10().floor() as i32;
    let p = digits as i32 - 1 - e;
    let mut c = (x * 10f64.powi(p)).ceil();
    loop {
        let v: f64 = format!("{c}e{}", -p).parse().unwrap_or(x);
        if v >= x {
            return v;
        }
        c += 1.0;
    }
}

/// The reported end of a bisection, the first that certifies of: the written gain at
/// ρ(A+BK)² rounded up to the bracket's digits, then at the bisection's λ rounded up
/// ([`certify_gain`], for the same K), then the design's own point at that rounded λ (it
/// satisfies Theorem 1 and the limits at every larger λ, up to rounding); when none does,
/// the bisection's design as it is, with its λ's every digit ([`MinLambda::digits`] 17).
/// The lower end is kept only below the reported λ, and is proven only by the theory
/// ([`feasibility`]).
fn tighten(plant: &Plant, alpha: f64, opts: &DesignOptions, b: Bisection) -> Result<MinLambda> {
    let hi = b.design.params.lambda;
    let mut digits = bracket_digits(hi, b.tolerance);
    let rho2 = round_up(
        b.design.certificate.spectral_radius.powi(2).max(f64::MIN_POSITIVE),
        digits,
    );
    let at_hi = round_up(hi, digits).min(MAX_LAMBDA);
    let candidates = match rho2 < at_hi {
        true => vec![rho2, at_hi],
        false => vec![at_hi],
    };
    let mut found = None;
    for lambda in candidates {
        if let Ok(mut d) = certify_gain(plant, &b.design.k, NgdParams::new(alpha, lambda)?, opts) {
            let mut attempts = b.design.attempts.clone();
            attempts.append(&mut d.attempts);
            d.attempts = attempts;
            found = Some(d);
            break;
        }
    }
    if found.is_none() {
        let d = &b.design;
        let v = Variables {
            y: d.y.clone(),
            f: d.f.clone(),
            sigma: d.sigma.clone(),
            m: d.m.clone(),
        };
        if let Ok(point) = certify(plant, NgdParams::new(alpha, at_hi)?, v, Some(&d.k), &opts.tolerances) {
            found = Some(NgdDesign::new(
                point,
                d.attempts.clone(),
                d.formulation,
                d.achieved.clone(),
            ));
        }
    }
    let design = match found {
        Some(d) => d,
        None => {
            digits = 17;
            b.design
        }
    };
    let lower = Some(b.lower).filter(|&lo| lo > 0.0 && lo < design.params.lambda);
    let lower_proof = lower.and_then(|lo| match feasibility(plant, lo) {
        Feasibility::Infeasible(reason) => Some(reason),
        _ => None,
    });
    Ok(MinLambda {
        method: b.method,
        design,
        lower,
        lower_proof,
        bisection_lower: b.lower,
        bisection_upper: hi,
        digits,
        solves: b.solves,
        tolerance: b.tolerance,
        kind: b.kind,
        binding: b.binding,
    })
}

/// [`min_lambda`] without limits: the bisection on where designs stop certifying.
fn numerical_min_lambda(plant: &Plant, alpha: f64, opts: &DesignOptions) -> Result<Bisection> {
    let mut solves = 1;
    let mut best = design(plant, NgdParams::new(alpha, MAX_LAMBDA)?, opts).map_err(|e| match e {
        Error::Infeasible(m) => Error::Infeasible(format!("not even lambda = {MAX_LAMBDA} is feasible: {m}")),
        other => other,
    })?;
    // The certified design at λ has ρ² ≤ λ, so ρ² is also feasible: start the bracket there.
    let mut hi = best.certificate.spectral_radius.powi(2).max(f64::MIN_POSITIVE);
    if hi < MAX_LAMBDA {
        match unexplained(plant, NgdParams::new(alpha, hi)?, opts) {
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
        match unexplained(plant, NgdParams::new(alpha, mid)?, opts) {
            Ok(d) => {
                hi = mid;
                best = d;
            }
            Err(Error::Infeasible(_)) | Err(Error::SolverFailed(_)) | Err(Error::CertificateFailed(_)) => lo = mid,
            Err(e) => return Err(e),
        }
    }
    Ok(Bisection {
        method: format!(
            "bisection on lambda; each step a design by the retry sequence with {} first, certified",
            opts.solver.name()
        ),
        design: best,
        lower: lo,
        solves,
        tolerance: MIN_LAMBDA_TOL,
        kind: match plant.robust.is_empty() {
            true => MinLambdaKind::Numerical,
            false => MinLambdaKind::Robust,
        },
        binding: Vec::new(),
    })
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
pub const FEASIBILITY_MARGIN: f64 = 1e-6;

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

/// Solves Theorem 1 (optionally with F = K Y) and certifies: the theory's verdict on the
/// uncontrollable modes first ([`feasibility`]), then the solver steps of
/// [`retry_sequence`] ([`solve::walk`]), then for a free gain the solver-free fallback
/// ([`construction::fallback`]). Every step is recorded in the design's `attempts`; when
/// none certifies, the error says what the steps reported (docs/solver.md).
fn synthesize(
    plant: &Plant,
    params: NgdParams,
    opts: &DesignOptions,
    fixed_gain: Option<&DMatrix<f64>>,
) -> Result<NgdDesign> {
    let at = format!("alpha = {}, lambda = {}", params.alpha, params.lambda);
    let structure = match (fixed_gain, feasibility(plant, params.lambda)) {
        // The theory's "feasible" is for Theorem 1 without limits.
        // Nor with the vertex LMIs of a robust design.
        (None, Feasibility::Feasible) if plant.limits.is_active() || !plant.robust.is_empty() => Feasibility::Undecided,
        (None, f) => f,
        (Some(_), _) => Feasibility::Undecided,
    };
    if let Feasibility::Infeasible(reason) = &structure {
        return Err(Error::Infeasible(format!(
            "Theorem 1 has no solution for {at}: {reason}"
        )));
    }
    let balance = recovery::Scaling::balance(&plant.a, &plant.b, &plant.w);
    // ngd-ipm has no rows for a robust design's vertex LMIs: Clarabel's steps solve it.
    let steps: Vec<Step> = retry_sequence(opts.solver)
        .into_iter()
        .filter(|s| s.supports(&opts.objective))
        .filter(|s| plant.robust.is_empty() || s.solver() != Some(SolverChoice::Ipm))
        .collect();
    let mut walk = solve::walk(plant, params, opts, &steps, &balance, fixed_gain)?;
    let optimum = opts.objective.is_optimum();
    if let Some((point, achieved)) = walk.design.take() {
        let formulation = match optimum {
            true => Formulation::Reduced,
            false => opts.formulation,
        };
        return Ok(NgdDesign::new(point, walk.attempts, formulation, achieved));
    }
    if fixed_gain.is_none() && plant.limits.is_active() && !optimum {
        // Near the smallest λ the feasibility solves fail where the relaxation's optimum,
        // rescaled, still certifies (docs/solver.md, "Limits").
        let (attempts, point) = limited::relaxed_design(plant, params, opts, &mut 0)?;
        walk.attempts.extend(attempts);
        if let Some(point) = point {
            return Ok(NgdDesign::new(point, walk.attempts, Formulation::Reduced, None));
        }
    }
    // A pole placement knows no corners: it is not tried for a robust design.
    if fixed_gain.is_none() && opts.fallback && !optimum && plant.robust.is_empty() {
        if let Some(point) = construction::fallback(plant, params, &opts.tolerances, &balance, &mut walk.attempts) {
            return Ok(NgdDesign::new(point, walk.attempts, opts.formulation, None));
        }
    }
    Err(no_design(plant, &at, &structure, &walk))
}

/// The error when no step certified (docs/solver.md, "Rules"). A rejected constructed
/// point does not make a solver failure exit 7 (it is not the solver's point).
fn no_design(plant: &Plant, at: &str, structure: &Feasibility, walk: &solve::Walk) -> Error {
    let tried = walk
        .attempts
        .iter()
        .map(Attempt::summary)
        .collect::<Vec<_>>()
        .join(", ");
    if walk.claimed_infeasible && *structure == Feasibility::Feasible {
        Error::SolverFailed(format!(
            "no certified point for {at}, although Theorem 1 is feasible here by docs/theory.md (d) ({}); the solver's report of infeasibility is then a numerical failure (tried: {tried})",
            if plant.uncontrollable.is_empty() {
                "the plant passed the controllability test".to_string()
            } else {
                "every uncontrollable mode is real and inside sqrt(lambda), and feasibility holds unless their block is defective, which no tolerance-free test tells".to_string()
            }
        ))
    } else if walk.claimed_infeasible {
        let by = walk
            .attempts
            .iter()
            .filter(|a| a.status.is_infeasible() || a.status.is_almost_infeasible())
            .find_map(|a| a.settings.solver().map(SolverChoice::name))
            .unwrap_or("solver");
        Error::Infeasible(format!(
            "Theorem 1 has no solution for {at} ({by} certificate of primal infeasibility; tried: {tried})"
        ))
    } else if let Some(reason) = &walk.certificate_failure {
        Error::CertificateFailed(format!("{at}: {reason} (tried: {tried})"))
    } else {
        Error::SolverFailed(format!("no usable point for {at} (tried: {tried})"))
    }
}

/// Judges a point (from any source): K = F Y⁻¹ (or the given gain, certified as given),
/// the residuals of the point as it is, [`polish`], P = Y⁻¹ and the certificate of
/// [`certificate::evaluate`] on the original data. Knows no solver. Err(reason) when Y is
/// not positive definite or a check fails.
pub fn certify(
    plant: &Plant,
    params: NgdParams,
    point: Variables,
    fixed_gain: Option<&DMatrix<f64>>,
    tol: &Tolerances,
) -> std::result::Result<Certified, String> {
    let problem = Problem {
        a: &plant.a,
        b: &plant.b,
        w: &plant.w,
        alpha: params.alpha,
        lambda: params.lambda,
    };
    let before = certificate::residuals(&problem, &point, tol.psd_rounding_factor).map_err(|e| e.to_string())?;
    let chol = nalgebra::Cholesky::new(crate::linalg::symmetrize(&point.y)).ok_or("Y is not positive definite")?;
    // K = F Y⁻¹ ⇔ Y Kᵀ = Fᵀ (Y symmetric). A given gain is certified as given.
    let k = match fixed_gain {
        Some(k) => k.clone(),
        None => chol.solve(&point.f.transpose()).transpose(),
    };
    let v = polish(plant, params.alpha, &k, point);
    let chol = nalgebra::Cholesky::new(v.y.clone()).ok_or("Y is not positive definite after polishing")?;
    let p = crate::linalg::symmetrize(&chol.inverse());
    let limits = certificate::LimitProblem::of(plant);
    let mut e = certificate::evaluate_with_limits(&problem, limits.as_ref(), &v, &k, tol).map_err(|e| e.to_string())?;
    e.certificate.before_polish = Some(before);
    e.certificate.vertices =
        certificate::evaluate_vertices(plant, &v, &k, params.lambda, tol).map_err(|e| e.to_string())?;
    if e.certificate.vertices.as_ref().is_some_and(|c| !c.passed) {
        e.certificate.passed = false;
    }
    if !e.certificate.passed {
        return Err(e.certificate.failures());
    }
    Ok(Certified {
        params,
        y: v.y,
        f: v.f,
        sigma: v.sigma,
        m: v.m,
        k,
        p,
        closed_loop: e.closed_loop,
        eigenvalues: e.eigenvalues,
        stationary_covariance: e.stationary_covariance,
        certificate: e.certificate,
    })
}
