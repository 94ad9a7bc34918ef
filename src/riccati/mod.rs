//! The LQR baseline: the discrete algebraic Riccati equation (DARE) of the cost
//! Σ xᵀQx + 2xᵀNu + uᵀRu for x[k+1] = A x[k] + B u[k],
//!
//! P = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ),
//!
//! its stabilizing solution P and the gain K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ) for the policy
//! u = K x (the paper's sign). MATLAB's and python-control's `dlqr` return −K (their policy
//! is u = −K x). [`dare`] returns what python-control's `dare` returns (P, the closed-loop
//! eigenvalues, the gain) with the method that produced P and its residual; [`dlqr`] adds the
//! closed loop and its stationary covariance for a [`Plant`]. docs/lqr.md describes the
//! methods and when each runs.
//!
//! Methods: the structured doubling algorithm (default) or the plain fixed-point iteration
//! ([`iterate`]), each followed by Newton–Kleinman–Hewer polishing, when R ≻ 0; and the
//! robust path ([`Method::Newton`]): Newton–Hewer from the stabilizing gain of a regularized
//! problem, which finds the stabilizing solution whenever the iterations head elsewhere
//! (Q not seeing an unstable mode), R is singular, or they fail.

pub mod iterate;
mod newton;
mod pencil;
mod popov;
mod problem;

use crate::error::{Error, Result};
use crate::linalg;
use crate::plant::{format_complex, require_unstable_modes_controllable, Plant, UNIT_CIRCLE_TOL};
use nalgebra::{Complex, DMatrix};
pub use popov::PopovMin;
use problem::{unscale, Problem};
use serde::Serialize;

/// Relative tolerance for "Q and R are symmetric": max|M − Mᵀ| ≤ SYM_TOL·max|M|.
pub const SYM_TOL: f64 = 1e-9;

/// A symmetric weight is treated as positive semidefinite when λ_min ≥ −DEF_TOL·max|λ|, and
/// R as positive definite (so the iterations may use R⁻¹) when λ_min(R) > DEF_TOL·max|λ(R)|.
pub const DEF_TOL: f64 = 1e-12;

/// Largest final relative residual accepted as converged when `tol` is not reached.
pub const ACCEPT_RESIDUAL: f64 = 1e-9;

/// The Popov function counts as singular at θ when ψ(θ) ≤ POPOV_TOL (ψ: the smallest
/// relative change of the joint weight that makes Φ(e^{iθ}) singular; docs/lqr.md).
pub const POPOV_TOL: f64 = 1e-14;

/// A result with ρ(A + BK) ≥ [`near_circle`] is checked for a unit-circle eigenvalue of the
/// pencil before it is accepted: Newton–Hewer converging to a non-stabilizing limit on the
/// circle stops at ρ ≈ 1 − √tol, so the margin is max(NEAR_CIRCLE_MARGIN, 10√tol).
pub const NEAR_CIRCLE_MARGIN: f64 = 1e-6;

/// 1 − max([`NEAR_CIRCLE_MARGIN`], 10√tol) for the target relative residual `tol`.
pub fn near_circle(tol: f64) -> f64 {
    1.0 - NEAR_CIRCLE_MARGIN.max(10.0 * tol.max(0.0).sqrt())
}

/// DARE method: the one asked for, and (in [`DareSolution::method`]) the one that produced P.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Structured doubling algorithm (quadratic convergence), then Newton polish; needs R ≻ 0.
    #[default]
    Doubling,
    /// Fixed-point iteration P ← F(P) from P₀ = Q (linear), then Newton polish; needs R ≻ 0.
    Plain,
    /// Newton–Kleinman–Hewer from the stabilizing gain of a regularized problem (the robust
    /// path: any R with R + BᵀPB ≻ 0 at the solution).
    Newton,
    /// The extended pencil's deflating subspace for the eigenvalues inside the unit circle,
    /// by inverse-free spectral divide and conquer, then Newton polish: any DARE with a
    /// stabilizing solution, indefinite weights included. The last resort when the others
    /// fail (the command line's `--riccati` does not offer it).
    Pencil,
}

impl Method {
    /// `"doubling"`, `"plain"` or `"newton"`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Doubling => "doubling",
            Method::Plain => "plain",
            Method::Newton => "newton",
            Method::Pencil => "pencil",
        }
    }

    /// What [`DareSolution::passes`] counts for this method.
    pub fn pass_unit(self) -> &'static str {
        match self {
            Method::Doubling => "doubling passes",
            Method::Plain => "plain steps",
            Method::Newton => "doubling passes for the starting gain",
            Method::Pencil => "divide-and-conquer steps",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "doubling" => Ok(Method::Doubling),
            "plain" => Ok(Method::Plain),
            "newton" => Ok(Method::Newton),
            "pencil" => Ok(Method::Pencil),
            _ => Err(Error::Usage(format!(
                "unknown DARE method \"{s}\" (expected doubling, plain, newton or pencil)"
            ))),
        }
    }
}

/// LQR weights of the stage cost xᵀQx + 2xᵀNu + uᵀRu: Q n×n and R m×m symmetric, N n×m
/// (`None` is N = 0). [`dare`] needs only that a stabilizing solution exists with
/// R + BᵀPB ≻ 0; ngdctl's command line also requires [[Q, N], [Nᵀ, R]] ⪰ 0
/// ([`check_joint_psd`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LqrWeights {
    /// State weight Q (n×n, symmetric).
    pub q: DMatrix<f64>,
    /// Input weight R (m×m, symmetric; may be singular).
    pub r: DMatrix<f64>,
    /// Cross weight N (n×m) of 2xᵀNu; `None` is zero.
    pub n: Option<DMatrix<f64>>,
}

impl LqrWeights {
    /// Q and R without cross term.
    pub fn new(q: DMatrix<f64>, r: DMatrix<f64>) -> Self {
        LqrWeights { q, r, n: None }
    }

    /// N, or the n×m zero matrix when absent.
    pub fn cross(&self) -> DMatrix<f64> {
        self.n
            .clone()
            .unwrap_or_else(|| DMatrix::zeros(self.q.nrows(), self.r.nrows()))
    }
}

/// Iteration limits and the target relative residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DareOptions {
    /// Target relative residual (default 1e-15, near the rounding level, which SciPy's own
    /// DAREX test tolerances ask for). A final residual above
    /// max(tol, [`ACCEPT_RESIDUAL`]) is an error.
    pub tol: f64,
    /// Cap on doubling passes (default 100).
    pub max_passes: usize,
    /// Cap on plain steps (default 1 000 000).
    pub max_plain_steps: usize,
    /// Cap on Newton–Kleinman–Hewer polishing steps (default 5).
    pub max_newton: usize,
    /// Cap on Newton–Hewer steps of the robust path (default 100).
    pub max_newton_robust: usize,
    /// Cap on divide-and-conquer steps of the pencil path ([`Method::Pencil`], the last
    /// resort; default 80; 0 leaves it out unless asked for).
    pub max_pencil_steps: usize,
}

impl Default for DareOptions {
    fn default() -> Self {
        DareOptions {
            tol: 1e-15,
            max_passes: 100,
            max_plain_steps: 1_000_000,
            max_newton: 5,
            max_newton_robust: 100,
            max_pencil_steps: 80,
        }
    }
}

/// The stabilizing DARE solution, the LQR gain and the closed-loop eigenvalues (python-control's
/// `dare` returns the same three: X = P, L = the eigenvalues, G = −K).
#[derive(Debug, Clone)]
pub struct DareSolution {
    /// n×n stabilizing solution P (symmetric).
    pub p: DMatrix<f64>,
    /// m×n gain K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ) for u = K x (python-control's `dlqr` gives −K).
    pub k: DMatrix<f64>,
    /// Eigenvalues of A + BK by descending modulus, all inside the unit circle.
    pub eigenvalues: Vec<Complex<f64>>,
    /// The method that produced P.
    pub method: Method,
    /// The method asked for.
    pub requested: Method,
    /// Why the requested method did not produce P (`None` when it did).
    pub fallback: Option<String>,
    /// Doubling passes or plain steps ([`Method::pass_unit`]).
    pub passes: usize,
    /// Newton–Kleinman–Hewer steps (polishing steps kept, plus the robust path's steps).
    pub newton_steps: usize,
    /// Final relative residual ‖F(P) − P‖_F/‖P‖_F, see [`residual`].
    pub residual: f64,
    /// Relative residual before Newton: after doubling/plain, or of the first Newton
    /// iterate of the robust path.
    pub residual_before_newton: f64,
    /// ρ(A + BK) < 1.
    pub closed_loop_radius: f64,
}

/// The scalar diagnostics of a [`DareSolution`] (the `dare` block of summary.json).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DareStats {
    /// The method that produced P: "doubling", "plain" or "newton".
    pub method: Method,
    /// The method asked for (`--riccati`).
    pub requested_method: Method,
    /// Why the requested method did not produce P; null when it did.
    pub fallback_reason: Option<String>,
    /// Doubling passes, plain steps, or (newton) doubling passes for the starting gain.
    pub passes: usize,
    /// Newton–Kleinman–Hewer steps.
    pub newton_steps: usize,
    /// Final relative residual ‖F(P) − P‖_F / ‖P‖_F in the original units.
    pub residual: f64,
    /// Relative residual before the Newton steps.
    pub residual_before_newton: f64,
    /// ρ(A + BK).
    pub closed_loop_radius: f64,
}

impl DareSolution {
    /// The scalar diagnostics.
    pub fn stats(&self) -> DareStats {
        DareStats {
            method: self.method,
            requested_method: self.requested,
            fallback_reason: self.fallback.clone(),
            passes: self.passes,
            newton_steps: self.newton_steps,
            residual: self.residual,
            residual_before_newton: self.residual_before_newton,
            closed_loop_radius: self.closed_loop_radius,
        }
    }
}

/// An LQR controller for a plant: the DARE solution, the closed loop and its stationary
/// covariance.
#[derive(Debug, Clone)]
pub struct LqrDesign {
    /// The weights it was designed for.
    pub weights: LqrWeights,
    /// P, K (u = K x), the closed-loop eigenvalues and the solver's diagnostics.
    pub solution: DareSolution,
    /// A + BK.
    pub closed_loop: DMatrix<f64>,
    /// Σ∞ = (A + BK) Σ∞ (A + BK)ᵀ + W (state unit²).
    pub stationary_covariance: DMatrix<f64>,
}

/// The LQR design of `plant` for `weights`: [`dare`], then A + BK and Σ∞.
pub fn dlqr(plant: &Plant, weights: &LqrWeights, method: Method, opts: &DareOptions) -> Result<LqrDesign> {
    let solution = dare(&plant.a, &plant.b, weights, method, opts)?;
    let closed_loop = &plant.a + &plant.b * &solution.k;
    let stationary_covariance = linalg::dlyap(&closed_loop, &plant.w)?;
    Ok(LqrDesign {
        weights: weights.clone(),
        solution,
        closed_loop,
        stationary_covariance,
    })
}

/// Checks that Q is n×n, R m×m and N n×m (the one shape check of every entry point: the
/// solver, the command line's weights and the plant file's `[lqr.NAME]` tables). `what`
/// prefixes the message, e.g. `LQR weights`.
pub fn check_shapes(what: &str, w: &LqrWeights, n: usize, m: usize) -> Result<()> {
    let zero = DMatrix::zeros(n, m);
    for (name, mat, shape) in [
        ("Q", &w.q, (n, n)),
        ("R", &w.r, (m, m)),
        ("N", w.n.as_ref().unwrap_or(&zero), (n, m)),
    ] {
        if mat.shape() != shape {
            return Err(Error::Usage(format!(
                "{what}: {name} is {}x{}, expected {}x{} (the plant has n = {n} states, m = {m} inputs)",
                mat.nrows(),
                mat.ncols(),
                shape.0,
                shape.1
            )));
        }
    }
    Ok(())
}

/// Whether max|M − Mᵀ| ≤ [`SYM_TOL`]·max|M|; the error names the matrix and the asymmetry.
pub fn check_symmetric(what: &str, name: &str, m: &DMatrix<f64>) -> Result<()> {
    let asym = (m - m.transpose()).amax();
    if asym > SYM_TOL * m.amax() {
        return Err(Error::Usage(format!(
            "{what}: {name} is not symmetric (max |{name} − {name}ᵀ| = {asym:.3e}, more than {SYM_TOL:.0e} × max |{name}|)"
        )));
    }
    Ok(())
}

/// The command line's rule for an LQR *cost*: Q, R symmetric and the joint weight
/// [[Q, N], [Nᵀ, R]] positive semidefinite (λ_min ≥ −[`DEF_TOL`]·max|λ|); R may be singular.
/// [`dare`] itself needs no definiteness: it solves every DARE with a stabilizing solution.
pub fn check_joint_psd(what: &str, w: &LqrWeights) -> Result<()> {
    check_symmetric(what, "Q", &w.q)?;
    check_symmetric(what, "R", &w.r)?;
    let j = linalg::block2(&w.q, &w.cross(), &w.cross().transpose(), &w.r);
    let e = linalg::sym_eigenvalues(&j)?;
    let (min, max) = (e[0], e.amax());
    if min < -DEF_TOL * max {
        let joint = if w.n.is_some() {
            "[[Q, N], [Nᵀ, R]]"
        } else {
            "diag(Q, R)"
        };
        let which = match (linalg::min_eigenvalue_sym(&w.q)?, linalg::min_eigenvalue_sym(&w.r)?) {
            (q, _) if q < -DEF_TOL * max => format!("Q is not positive semidefinite (smallest eigenvalue {q:.3e})"),
            (_, r) if r < -DEF_TOL * max => format!("R is not positive semidefinite (smallest eigenvalue {r:.3e})"),
            _ => format!("the joint weight {joint} is not positive semidefinite (smallest eigenvalue {min:.3e})"),
        };
        return Err(Error::Usage(format!(
            "{what}: {which}; an LQR cost needs a positive semidefinite joint weight [[Q, N], [Nᵀ, R]] (otherwise the cost is not bounded below for every input sequence, and the DARE's stabilizing solution need not be its minimum)"
        )));
    }
    Ok(())
}

/// What validation learned about the weights.
struct Structure {
    /// R ≻ 0 (λ_min(R) > DEF_TOL·max|λ(R)|): the iterations may run.
    r_definite: bool,
    /// R ≻ 0 and J ⪰ 0: the unit-circle condition was decided exactly before solving (no
    /// unit-circle mode of A − BR⁻¹Nᵀ unobserved by Q − NR⁻¹Nᵀ), so a failed solve needs
    /// no search for a pencil eigenvalue on the circle.
    circle_checked: bool,
    /// J = [[Q, N], [Nᵀ, R]] ⪰ 0: then R + BᵀPB ≻ 0 at the stabilizing solution; for an
    /// indefinite J it need only be nonsingular.
    joint_psd: bool,
}

/// Solves the DARE for the stabilizing P and returns K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ) (u = K x).
///
/// The requested iteration runs when R ≻ 0 (on the problem without N, u = v − R⁻¹Nᵀx); when
/// it fails, ends on a non-stabilizing solution, or R is singular, the robust path
/// ([`Method::Newton`]) runs and [`DareSolution::fallback`] says why. Every result is
/// checked in the original units: relative residual ≤ max(tol, [`ACCEPT_RESIDUAL`]),
/// ρ(A + BK) < 1 and R + BᵀPB ≻ 0.
///
/// Errors: shapes, non-finite entries and asymmetric Q or R are [`Error::Usage`]; an
/// uncontrollable mode with |λ| ≥ 1 − [`UNIT_CIRCLE_TOL`] is [`Error::NotStabilizable`]
/// (with `file` = "dare"); for a positive semidefinite joint weight with R ≻ 0, a unit-circle
/// mode of A − BR⁻¹Nᵀ unobserved by Q − NR⁻¹Nᵀ (then no stabilizing solution exists) is
/// [`Error::Infeasible`]. When R is singular or J indefinite and a solve fails or ends with
/// ρ(A + BK) ≥ [`near_circle`], the extended pencil is searched for a unit-circle eigenvalue
/// (a unit-circle mode of A unobserved by [Q, N], an input with Bv = 0, Nv = 0, Rv = 0, or a
/// singular Popov function, [`POPOV_TOL`]); one found is [`Error::Infeasible`] naming it. No method reaching the
/// residual, without such evidence, is [`Error::Numerical`].
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    weights: &LqrWeights,
    method: Method,
    opts: &DareOptions,
) -> Result<DareSolution> {
    let pr = Problem {
        a: a.clone(),
        b: b.clone(),
        q: weights.q.clone(),
        r: weights.r.clone(),
        n: weights.n.clone(),
    };
    let structure = validate(&pr)?;
    // Solved in balanced state units (x = T x̂, T diagonal of powers of two from Osborne's
    // balancing of A): every floating-point product scales exactly, but the iterations'
    // stopping tests and pivoting no longer see entries 10¹² apart (tests/properties.rs found
    // integrator chains in units 10^±3 apart on which the doubling stalled at 1e-4).
    let t = linalg::osborne(a, &vec![0.0; a.nrows()]);
    let hat = pr.scaled(&t);
    let psd = structure.joint_psd;
    let mut fallback = None;
    let mut solved = None;
    if matches!(method, Method::Doubling | Method::Plain) {
        if !structure.r_definite {
            fallback = Some(format!("{method} needs R ≻ 0 and R is singular"));
        } else {
            match iterated(&pr, &hat, &t, method, opts, psd) {
                Ok(sol) => solved = Some(Ok(sol)),
                Err(Error::Numerical(m)) => fallback = Some(m),
                Err(e) => return Err(e),
            }
        }
    }
    if solved.is_none() && method != Method::Pencil {
        solved = Some(robust(&pr, &hat, &t, opts, fallback.take(), psd));
    }
    // The last resort (and the method asked for with `Method::Pencil`): the pencil's
    // deflating subspace, which needs no definiteness at all.
    let solved = match solved {
        Some(Err(Error::Numerical(m))) if opts.max_pencil_steps > 0 => via_pencil(&pr, &hat, &t, opts, Some(m), psd),
        None => via_pencil(&pr, &hat, &t, opts, fallback, psd),
        Some(done) => done,
    }
    .map(|s| DareSolution { requested: method, ..s });
    // The pencil's own certificate (a singular V₁) comes after the more specific ones.
    let solved = match solved {
        Err(Error::Infeasible(m)) if !structure.circle_checked => match unit_circle_evidence(&pr, &hat, &[]) {
            Err(e @ Error::Infeasible(_)) => Err(e),
            _ => Err(Error::Infeasible(m)),
        },
        other => other,
    };
    judged(&pr, &hat, &structure, near_circle(opts.tol), solved)
}

/// The generalized DARE with a nonsingular E,
///
/// EᵀPE = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ),
///
/// (python-control's `dare(A, B, Q, R, S, E)` and SciPy's `solve_discrete_are(..., e=E, s=S)`,
/// with S = N), for the stabilizing P: the generalized eigenvalues of (A + BK, E) inside
/// the unit circle, K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ). `None` is E = I ([`dare`]).
///
/// Reduced exactly to a standard DARE: with Ã = E⁻¹A, B̃ = E⁻¹B and Y = EᵀPE,
/// AᵀPA = ÃᵀYÃ, AᵀPB = ÃᵀYB̃ and BᵀPB = B̃ᵀYB̃, so the equation is the standard DARE
/// Y = Q + ÃᵀYÃ − (ÃᵀYB̃ + N)(R + B̃ᵀYB̃)⁻¹(B̃ᵀYÃ + Nᵀ) with the same weights and the same
/// gain, whose closed loop Ã + B̃K = E⁻¹(A + BK) has the generalized eigenvalues of
/// (A + BK, E). Then P = E⁻ᵀYE⁻¹. The returned `eigenvalues` are those generalized
/// eigenvalues, and `residual` is the generalized equation's own relative residual
/// ‖F(P) − EᵀPE‖_F / ‖EᵀPE‖_F in the original data.
///
/// Errors: those of [`dare`] (for Ã, B̃), and [`Error::Usage`] for an E of the wrong shape,
/// with a non-finite entry, or singular (relative σ_min(E) ≤ ε).
pub fn dare_generalized(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    e: Option<&DMatrix<f64>>,
    weights: &LqrWeights,
    method: Method,
    opts: &DareOptions,
) -> Result<DareSolution> {
    let Some(e) = e else {
        return dare(a, b, weights, method, opts);
    };
    let n = a.nrows();
    if e.shape() != (n, n) || !a.is_square() {
        return Err(Error::Usage(format!(
            "dare: E is {}x{}, expected {n}x{n} like A",
            e.nrows(),
            e.ncols()
        )));
    }
    if !linalg::all_finite(e) {
        return Err(Error::Usage("dare: E has a non-finite entry".into()));
    }
    let sv = linalg::singular_values(e)?;
    let rel = sv.last().copied().unwrap_or(0.0) / sv.first().copied().unwrap_or(0.0).max(f64::MIN_POSITIVE);
    if rel.is_nan() || rel <= linalg::EPS {
        return Err(Error::Usage(format!(
            "dare: E is singular (relative σ_min = {rel:.1e}); the generalized DARE needs a nonsingular E"
        )));
    }
    if b.nrows() != n {
        // Let dare() report the shape of B in its own words.
        return dare(a, b, weights, method, opts);
    }
    let lu = e.clone().lu();
    let singular = || Error::Usage("dare: E is singular".into());
    let a_t = lu.solve(a).ok_or_else(singular)?;
    let b_t = lu.solve(b).ok_or_else(singular)?;
    let mut sol = dare(&a_t, &b_t, weights, method, opts)?;
    // P = E⁻ᵀYE⁻¹: M = E⁻ᵀY, then P = (E⁻ᵀMᵀ)ᵀ.
    let lut = e.transpose().lu();
    let m = lut.solve(&sol.p).ok_or_else(singular)?;
    let p = linalg::symmetrize(&lut.solve(&m.transpose()).ok_or_else(singular)?.transpose());
    let pr = problem_of(a, b, weights);
    let ete = e.transpose() * &p * e;
    let residual = problem::relative_residual(&pr.map(&p)?, &ete);
    let accept = opts.tol.max(ACCEPT_RESIDUAL);
    if residual > accept {
        return Err(Error::Numerical(format!(
            "generalized DARE: relative residual {residual:.3e} > {accept:.0e} after P = E⁻ᵀYE⁻¹ (E is ill-conditioned: relative σ_min = {rel:.1e})"
        )));
    }
    // K is the reduced problem's (the same gain: B̃ᵀYB̃ = BᵀPB and B̃ᵀYÃ = BᵀPA), the one
    // whose closed loop gave the eigenvalues.
    sol.p = p;
    sol.residual = residual;
    Ok(sol)
}

/// The pencil path ([`pencil`]) in balanced units, Newton polish in balanced and then
/// original units, and the final checks; `fallback` is why the earlier methods did not
/// produce P (kept in the result, or prefixed to an error).
fn via_pencil(
    pr: &Problem,
    hat: &Problem,
    t: &[f64],
    opts: &DareOptions,
    fallback: Option<String>,
    psd: bool,
) -> Result<DareSolution> {
    let why = |m: String| match &fallback {
        Some(f) => format!("{f}; then {m}"),
        None => m,
    };
    let numerical = |e: Error| match e {
        Error::Numerical(m) => Error::Numerical(why(m)),
        e => e,
    };
    let res = pencil::solve(hat, opts.max_pencil_steps.max(1)).map_err(numerical)?;
    let before_h = hat.residual(&res.p)?;
    let before = pr.residual(&unscale(&res.p, t))?;
    let (ph, steps_h, _) = newton::polish(hat, res.p, before_h, opts).map_err(numerical)?;
    let p = unscale(&ph, t);
    let r = pr.residual(&p)?;
    let (p, steps, residual) = newton::polish(pr, p, r, opts).map_err(numerical)?;
    let accept = opts.tol.max(ACCEPT_RESIDUAL);
    if residual > accept {
        return Err(Error::Numerical(why(format!(
            "DARE (pencil) did not converge: relative residual {residual:.3e} > {accept:.0e} after {} divide-and-conquer steps and {} Newton steps",
            res.steps,
            steps_h + steps
        ))));
    }
    let mut sol =
        finish(pr, p, Method::Pencil, res.steps, steps_h + steps, residual, before, psd).map_err(numerical)?;
    sol.fallback = fallback;
    Ok(sol)
}

/// A solve's outcome, unless a unit-circle eigenvalue of the pencil is found when R is
/// singular or J indefinite (the solve failed, or ρ(A + BK) ≥ `near`): then
/// [`Error::Infeasible`]; a failure without one keeps its message plus the smallest ψ.
fn judged(
    pr: &Problem,
    hat: &Problem,
    structure: &Structure,
    near: f64,
    solved: Result<DareSolution>,
) -> Result<DareSolution> {
    match solved {
        Ok(sol) if sol.closed_loop_radius < near || structure.circle_checked => Ok(sol),
        Ok(sol) => {
            let hints: Vec<_> = sol.eigenvalues.iter().copied().filter(|z| z.norm() >= near).collect();
            match unit_circle_evidence(pr, hat, &hints) {
                Err(e @ Error::Infeasible(_)) => Err(e),
                // No evidence, or the search itself failed: the checked result stands.
                _ => Ok(sol),
            }
        }
        Err(Error::Numerical(m)) if !structure.circle_checked => match unit_circle_evidence(pr, hat, &[]) {
            Err(e @ Error::Infeasible(_)) => Err(e),
            Ok(min) => Err(Error::Numerical(format!(
                "{m}; the Popov function is nonsingular on the unit circle (smallest ψ = {:.1e} at θ = {:.6} rad, > {POPOV_TOL:.0e})",
                min.psi, min.theta
            ))),
            Err(_) => Err(Error::Numerical(m)),
        },
        Err(e) => Err(e),
    }
}

/// The search for a unit-circle eigenvalue of the extended symplectic pencil, run (when R is
/// singular or J indefinite) after a solve failed or ended with ρ(A + BK) ≥ [`near_circle`]
/// (`hints`: the closed-loop eigenvalues beyond it, whose angles are searched too). Three certificates, each of which
/// proves that no stabilizing solution exists ([`Error::Infeasible`]): a unit-circle mode of
/// A unobserved by the cost (Qx = 0, Nᵀx = 0: (x, 0, 0) is an eigenvector of the pencil),
/// an input that neither acts nor costs ([`require_inputs_act_or_cost`]), or a θ with
/// ψ(θ) ≤ [`POPOV_TOL`] (Φ(e^{iθ}) singular, [`popov`]). Otherwise returns the
/// smallest ψ found.
fn unit_circle_evidence(pr: &Problem, hat: &Problem, hints: &[Complex<f64>]) -> Result<popov::PopovMin> {
    let cost = match &pr.n {
        Some(n) => DMatrix::from_fn(pr.q.nrows(), pr.q.ncols() + n.ncols(), |i, j| match j < pr.q.ncols() {
            true => pr.q[(i, j)],
            false => n[(i, j - pr.q.ncols())],
        }),
        None => pr.q.clone(),
    };
    let what = if pr.n.is_some() { "[Q, N]" } else { "Q" };
    require_unit_circle_modes_observed(&pr.a, &cost, what, &linalg::eigenvalues(&pr.a)?)?;
    require_inputs_act_or_cost(pr)?;
    let angles: Vec<f64> = hints.iter().map(|z| z.arg()).collect();
    let min = popov::popov_min(hat, &angles)?;
    if min.psi <= POPOV_TOL {
        return Err(Error::Infeasible(format!(
            "no stabilizing DARE solution exists: the Popov function Φ(e^{{iθ}}) is singular at θ = {:.6} rad (ψ = {:.1e} ≤ {POPOV_TOL:.0e}), so the extended symplectic pencil has the eigenvalue {} on the unit circle",
            min.theta,
            min.psi,
            format_complex(Complex::from_polar(1.0, min.theta))
        )));
    }
    Ok(min)
}

/// Doubling or plain iteration on the problem without N, Newton polish in balanced and then
/// original units, and the final checks.
fn iterated(
    pr: &Problem,
    hat: &Problem,
    t: &[f64],
    method: Method,
    opts: &DareOptions,
    psd: bool,
) -> Result<DareSolution> {
    let (plain_hat, _) = hat.without_cross()?;
    let (ph, passes, before_h) = match method {
        Method::Plain => iterate::plain(&plain_hat, opts)?,
        _ => iterate::doubling(&plain_hat, opts)?,
    };
    let balanced = t.iter().any(|&x| x != 1.0) || pr.n.is_some();
    // The iterate before Newton, kept only when Newton will run (for its residual below).
    let pre_newton = (balanced && before_h > opts.tol).then(|| unscale(&ph, t));
    let before_h = match pr.n {
        Some(_) => hat.residual(&ph)?,
        None => before_h,
    };
    let (ph, steps_h, res_h) = newton::polish(hat, ph, before_h, opts)?;
    let p = unscale(&ph, t);
    let res = match balanced {
        true => pr.residual(&p)?,
        false => res_h,
    };
    // Without balancing or N the problem is the same one: a second polish would repeat the
    // last (failed) step.
    let (p, steps, residual) = match balanced {
        true => newton::polish(pr, p, res, opts)?,
        false => (p, 0, res),
    };
    let newton_steps = steps_h + steps;
    // Both residuals in the original units: without a Newton step they are the same.
    let before = match (&pre_newton, newton_steps) {
        (_, 0) => residual,
        (Some(p0), _) => pr.residual(p0)?,
        (None, _) => before_h,
    };
    let accept = opts.tol.max(ACCEPT_RESIDUAL);
    if residual > accept {
        return Err(Error::Numerical(format!(
            "DARE ({method}) did not converge: relative residual {residual:.3e} > {accept:.0e} after {passes} {} and {newton_steps} Newton steps",
            method.pass_unit()
        )));
    }
    finish(pr, p, method, passes, newton_steps, residual, before, psd)
}

/// The robust path in balanced units, polished in the original units.
fn robust(
    pr: &Problem,
    hat: &Problem,
    t: &[f64],
    opts: &DareOptions,
    fallback: Option<String>,
    psd: bool,
) -> Result<DareSolution> {
    let accept = opts.tol.max(ACCEPT_RESIDUAL);
    let why = |m: String| match &fallback {
        Some(f) => format!("{f}; then {m}"),
        None => m,
    };
    let rob = newton::robust(hat, opts, accept).map_err(|e| match e {
        Error::Numerical(m) => Error::Numerical(why(format!("DARE (newton): {m}"))),
        e => e,
    })?;
    let p = unscale(&rob.p, t);
    let res = pr.residual(&p)?;
    let (p, steps, residual) = newton::polish(pr, p, res, opts)?;
    if residual > accept {
        let rho = pr
            .gain(&p)
            .and_then(|k| linalg::spectral_radius(&(&pr.a + &pr.b * k)))
            .unwrap_or(f64::NAN);
        return Err(Error::Numerical(why(format!(
            "DARE (newton) found no stabilizing solution: relative residual {residual:.3e} > {accept:.0e} after {} Newton–Hewer steps, ρ(A + BK) = {rho:.9}",
            rob.steps
        ))));
    }
    let mut sol = finish(
        pr,
        p,
        Method::Newton,
        rob.start_passes,
        rob.steps + steps,
        residual,
        rob.first_residual,
        psd,
    )
    .map_err(|e| match e {
        Error::Numerical(m) => Error::Numerical(why(m)),
        e => e,
    })?;
    sol.fallback = fallback;
    Ok(sol)
}

/// The gain, the closed loop and the checks every result passes: ρ(A + BK) < 1 and, for a
/// positive semidefinite joint weight (`psd`), R + BᵀPB ≻ 0 (the Riccati map's inverse exists
/// and the minimum is a minimum); for an indefinite one R + BᵀPB nonsingular (the equation
/// is defined; the stationary point need not be a minimum).
#[allow(clippy::too_many_arguments)]
fn finish(
    pr: &Problem,
    p: DMatrix<f64>,
    method: Method,
    passes: usize,
    newton_steps: usize,
    residual: f64,
    residual_before_newton: f64,
    psd: bool,
) -> Result<DareSolution> {
    let k = pr.gain(&p)?;
    let eigenvalues = linalg::eigenvalues(&(&pr.a + &pr.b * &k))?;
    let closed_loop_radius = eigenvalues.first().map_or(0.0, |z| z.norm());
    if closed_loop_radius >= 1.0 {
        return Err(Error::Numerical(format!(
            "DARE ({method}): the solution does not stabilize: ρ(A + BK) = {closed_loop_radius:.9}"
        )));
    }
    let s = linalg::symmetrize(&(&pr.r + pr.b.transpose() * &p * &pr.b));
    let es = linalg::sym_eigenvalues(&s)?;
    let smin = es[0];
    if psd && smin <= DEF_TOL * s.amax() {
        return Err(Error::Numerical(format!(
            "DARE ({method}): R + BᵀPB is not positive definite at the solution (smallest eigenvalue {smin:.3e})"
        )));
    }
    let smallest = es.iter().fold(f64::INFINITY, |acc, x| acc.min(x.abs()));
    if !psd && smallest <= DEF_TOL * es.amax() {
        return Err(Error::Numerical(format!(
            "DARE ({method}): R + BᵀPB is singular at the solution (smallest |eigenvalue| {smallest:.3e})"
        )));
    }
    Ok(DareSolution {
        p,
        k,
        eigenvalues,
        method,
        requested: method,
        fallback: None,
        passes,
        newton_steps,
        residual,
        residual_before_newton,
        closed_loop_radius,
    })
}

/// K = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ), the gain of u = K x for a given P.
pub fn gain(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights, p: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    problem_of(a, b, w).gain(p)
}

/// The smallest ψ(θ) = σ_min(Yᴴ J Y)/‖J‖₂ over the unit circle (Y an orthonormal basis of
/// the range of [G(θ); I], G(θ) = (e^{iθ}I − A)⁻¹B, in the solver's balanced state units)
/// and where: Φ(e^{iθ}) is singular, and the extended pencil has the eigenvalue e^{iθ},
/// exactly when ψ(θ) = 0. [`dare`] calls ψ ≤ [`POPOV_TOL`] singular. Shapes are not checked
/// here (use [`check_shapes`]).
pub fn popov_min(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights) -> Result<PopovMin> {
    let t = linalg::osborne(a, &vec![0.0; a.nrows()]);
    popov::popov_min(&problem_of(a, b, w).scaled(&t), &[])
}

/// Relative DARE residual ‖F(P) − P‖_F / max(‖P‖_F, f64::MIN_POSITIVE) with
/// F(P) = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ).
pub fn residual(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights, p: &DMatrix<f64>) -> Result<f64> {
    problem_of(a, b, w).residual(p)
}

/// [`residual`] without cross term.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<f64> {
    residual(a, b, &LqrWeights::new(q.clone(), r.clone()), p)
}

fn problem_of(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights) -> Problem {
    Problem {
        a: a.clone(),
        b: b.clone(),
        q: w.q.clone(),
        r: w.r.clone(),
        n: w.n.clone(),
    }
}

fn validate(pr: &Problem) -> Result<Structure> {
    let usage = |msg: String| Err(Error::Usage(msg));
    let (a, b) = (&pr.a, &pr.b);
    let (n, m) = (a.nrows(), b.ncols());
    if !a.is_square() || n == 0 {
        return usage(format!(
            "dare: A is {}x{}, expected a nonempty square matrix",
            a.nrows(),
            a.ncols()
        ));
    }
    if b.nrows() != n || m == 0 {
        return usage(format!(
            "dare: B is {}x{}, expected {n}xm with m ≥ 1",
            b.nrows(),
            b.ncols()
        ));
    }
    let w = LqrWeights {
        q: pr.q.clone(),
        r: pr.r.clone(),
        n: pr.n.clone(),
    };
    check_shapes("LQR weights", &w, n, m)?;
    let cross = w.cross();
    for (name, mat) in [("A", a), ("B", b), ("Q", &w.q), ("R", &w.r), ("N", &cross)] {
        if !linalg::all_finite(mat) {
            return usage(format!("dare: {name} has a non-finite entry"));
        }
    }
    check_symmetric("LQR weights", "Q", &w.q)?;
    check_symmetric("LQR weights", "R", &w.r)?;
    let er = linalg::sym_eigenvalues(&w.r)?;
    let r_definite = er[0] > DEF_TOL * er.amax();
    // PBH tests only where they can fail: unstable modes for (A, B).
    let eigs = require_unstable_modes_controllable(a, b, "dare")?;
    // For J ⪰ 0 and R ≻ 0 a stabilizing solution exists iff no unit-circle mode of
    // Ã = A − BR⁻¹Nᵀ is unobserved by Q̃ = Q − NR⁻¹Nᵀ ⪰ 0 (for N = 0: Ã = A, checked only
    // when A has an eigenvalue near the circle).
    // Without N, J ⪰ 0 ⇔ Q ⪰ 0 (R ≻ 0 here), an n×n instead of an (n+m)×(n+m) eigenproblem.
    let psd = |m: &DMatrix<f64>| linalg::sym_eigenvalues(m).map(|e| e[0] >= -DEF_TOL * e.amax());
    let joint_psd = match (r_definite, &pr.n) {
        (true, None) => psd(&pr.q)?,
        _ => psd(&pr.joint_weight())?,
    };
    let circle_checked = r_definite && joint_psd;
    if circle_checked {
        let (plain, _) = pr.without_cross()?;
        let near = |z: &Complex<f64>| (z.norm() - 1.0).abs() <= 1e-6;
        let candidates = match pr.n {
            None if !eigs.iter().any(near) => Vec::new(),
            _ => linalg::eigenvalues(&plain.a)?,
        };
        require_unit_circle_modes_observed(&plain.a, &plain.q, "Q", &candidates)?;
    }
    Ok(Structure {
        r_definite,
        circle_checked,
        joint_psd,
    })
}

/// [`Error::Infeasible`] when an input direction v has Bv = 0, Nv = 0 and Rv = 0 (relative
/// σ_min([B; N; R]) ≤ [`POPOV_TOL`]): then (R + BᵀPB)v = 0 for every P, the DARE is not
/// defined, and the pencil is singular (Φ(θ)v = 0 at every θ).
fn require_inputs_act_or_cost(pr: &Problem) -> Result<()> {
    let (n, m) = (pr.q.nrows(), pr.r.nrows());
    let mut bnr = DMatrix::zeros(2 * n + m, m);
    bnr.view_mut((0, 0), (n, m)).copy_from(&pr.b);
    if let Some(cross) = &pr.n {
        bnr.view_mut((n, 0), (n, m)).copy_from(cross);
    }
    bnr.view_mut((2 * n, 0), (m, m)).copy_from(&pr.r);
    let sv = linalg::singular_values(&bnr)?;
    let rel = sv.last().copied().unwrap_or(0.0) / sv[0].max(f64::MIN_POSITIVE);
    if rel <= POPOV_TOL {
        return Err(Error::Infeasible(format!(
            "no stabilizing DARE solution exists: R + BᵀPB is singular for every P (an input direction v with Bv = 0, Nv = 0, Rv = 0: relative σ_min([B; N; R]) = {rel:.1e})"
        )));
    }
    Ok(())
}

/// [`Error::Infeasible`] when a unit-circle eigenvalue of `a` (among `eigs`) is unobserved
/// by `q` (n×k, named `what` in the message; PBH on [Aᵀ − λ̄I, q]; ker Q = ker Q^½), in
/// balanced units.
fn require_unit_circle_modes_observed(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    what: &str,
    eigs: &[Complex<f64>],
) -> Result<()> {
    let on_circle: Vec<_> = eigs
        .iter()
        .copied()
        .filter(|z| (z.norm() - 1.0).abs() <= UNIT_CIRCLE_TOL)
        .collect();
    if on_circle.is_empty() {
        return Ok(());
    }
    // Unobservable modes of (A, Q): rank [A − λI; Q] < n ⇔ rank [Aᵀ − λ̄I, Q] < n, the PBH
    // test of (Aᵀ, Q); eig(Aᵀ) = eig(A) is closed under conjugation. In balanced units, as
    // the stabilizability test (tests/properties.rs found integrator chains in units 10^±3
    // apart called unobservable by a generic Q).
    let (at, qt) = crate::plant::pbh_units(&a.transpose(), q);
    for mode in linalg::pbh_modes_at(&at, &qt, &on_circle)? {
        if mode.relative_sigma_min <= linalg::PBH_TOL {
            return Err(Error::Infeasible(format!(
                "no stabilizing DARE solution exists: {what} does not observe the unit-circle mode at {} (PBH on [Aᵀ − λ̄I, {what}]: relative σ_min = {:.1e})",
                format_complex(mode.eigenvalue),
                mode.relative_sigma_min
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_plant() -> (DMatrix<f64>, DMatrix<f64>) {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 0.0073, 0.0094, 0.0, //
                0.0, 1.012, -0.0006, 0.01, //
                0.0, 1.43, 0.89, 0.0026, //
                0.0, 2.55, -0.12, 1.00,
            ],
        );
        let b = DMatrix::from_column_slice(4, 1, &[0.0024, 0.0024, 0.48, 0.47]);
        (a, b)
    }

    fn weights(q: f64, r: f64) -> LqrWeights {
        LqrWeights::new(DMatrix::identity(4, 4) * q, DMatrix::from_element(1, 1, r))
    }

    /// The DARE residual written out independently, with an explicit inverse.
    fn residual_explicit(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights, p: &DMatrix<f64>) -> f64 {
        let s_inv = (&w.r + b.transpose() * p * b).try_inverse().unwrap();
        let f = &w.q + a.transpose() * p * a - a.transpose() * p * b * s_inv * b.transpose() * p * a;
        (f - p).norm() / p.norm()
    }

    fn rel(x: &DMatrix<f64>, y: &DMatrix<f64>) -> f64 {
        (x - y).norm() / y.norm()
    }

    /// A matrix of tests/fixtures/dare.json (an array of rows).
    fn fixture_matrix(v: &serde_json::Value) -> DMatrix<f64> {
        let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
        DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    }

    /// The fixture case `name` of tests/fixtures/dare.json (SciPy's solve_discrete_are, made
    /// by tools/make_fixtures.py): (A, B, weights, P, K) with K = −(R + BᵀPB)⁻¹BᵀPA, the
    /// negative of python-control's dlqr gain.
    fn scipy_case(name: &str) -> (DMatrix<f64>, DMatrix<f64>, LqrWeights, DMatrix<f64>, DMatrix<f64>) {
        let all: serde_json::Value = serde_json::from_str(include_str!("../../tests/fixtures/dare.json")).unwrap();
        let c = all["cases"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap();
        let m = |k: &str| fixture_matrix(&c[k]);
        (m("A"), m("B"), LqrWeights::new(m("Q"), m("R")), m("P"), m("K"))
    }

    #[test]
    fn paper_weights_doubling_meets_targets() {
        let (paper_a, paper_b) = paper_plant();
        for (case, name) in ["qube_q0.001_r100", "qube_q1_r1", "qube_q5000_r0.001"]
            .into_iter()
            .enumerate()
        {
            let (a, b, w, p_ref, k_ref) = scipy_case(name);
            assert!(
                a == paper_a && b == paper_b,
                "{name}: the fixture's plant is the paper's"
            );
            let sol = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap();
            let res = residual_explicit(&a, &b, &w, &sol.p);
            assert!(res <= 1e-12, "{name}: residual {res:e}");
            assert!(sol.residual <= 1e-12, "reported residual {:e}", sol.residual);
            // scipy's own relative residual is ~1e-13 on case 0, so compare at 1e-9.
            assert!(rel(&sol.p, &p_ref) <= 1e-9, "P differs by {:e}", rel(&sol.p, &p_ref));
            assert!(rel(&sol.k, &k_ref) <= 1e-9, "K differs by {:e}", rel(&sol.k, &k_ref));
            // K = −(R + BᵀPB)⁻¹BᵀPA, recomputed with an explicit inverse.
            let k = -(&w.r + b.transpose() * &sol.p * &b).try_inverse().unwrap() * b.transpose() * &sol.p * &a;
            assert!(rel(&sol.k, &k) <= 1e-12);
            assert!(sol.closed_loop_radius < 1.0);
            assert!(linalg::spectral_radius(&(&a + &b * &sol.k)).unwrap() < 1.0);
            assert!(linalg::min_eigenvalue_sym(&sol.p).unwrap() > 0.0);
            assert!(sol.p == sol.p.transpose());
            if case == 0 {
                assert!(sol.passes < 40, "{} doubling passes", sol.passes);
            }
        }
    }

    #[test]
    fn plain_agrees_with_doubling() {
        let (a, b) = paper_plant();
        let w = weights(1.0, 1.0);
        let opts = DareOptions::default();
        let d = dare(&a, &b, &w, Method::Doubling, &opts).unwrap();
        let p = dare(&a, &b, &w, Method::Plain, &opts).unwrap();
        assert_eq!(p.method, Method::Plain);
        assert!(rel(&p.p, &d.p) <= 1e-9, "{:e}", rel(&p.p, &d.p));
        assert!(residual_explicit(&a, &b, &w, &p.p) <= 1e-12);
        assert!(p.passes > d.passes);
    }

    #[test]
    fn plain_without_newton_reaches_tol_on_its_own() {
        let (a, b) = paper_plant();
        let w = weights(1.0, 1.0);
        let opts = DareOptions {
            max_newton: 0,
            tol: 1e-12,
            ..DareOptions::default()
        };
        let sol = dare(&a, &b, &w, Method::Plain, &opts).unwrap();
        assert_eq!(sol.newton_steps, 0);
        assert_eq!(sol.residual, sol.residual_before_newton);
        assert!(sol.residual <= 1e-12, "{sol:?}");
        assert!(residual_explicit(&a, &b, &w, &sol.p) <= 1e-12);
    }

    /// b²P² + (r − a²r − qb²)P − qr = 0, positive root.
    fn scalar_closed_form(a: f64, b: f64, q: f64, r: f64) -> f64 {
        let (c2, c1, c0) = (b * b, r - a * a * r - q * b * b, -q * r);
        (-c1 + (c1 * c1 - 4.0 * c2 * c0).sqrt()) / (2.0 * c2)
    }

    #[test]
    fn scalar_matches_closed_form() {
        // The error in P is about residual/(1 − (a + bk)²); the last case has a closed-loop
        // pole at 0.9968, so it needs a residual well below the default tol for 1e-12 in P.
        let cases = [
            (1.2, 0.5, 2.0, 3.0, 1e-13),
            (0.5, 1.0, 1.0, 1.0, 1e-13),
            (-3.0, 2.0, 0.5, 0.2, 1e-13),
            (1.0, 0.1, 0.01, 10.0, 1e-16),
        ];
        for (a, b, q, r, tol) in cases {
            let exact = scalar_closed_form(a, b, q, r);
            let w = LqrWeights::new(DMatrix::from_element(1, 1, q), DMatrix::from_element(1, 1, r));
            let (am, bm) = (DMatrix::from_element(1, 1, a), DMatrix::from_element(1, 1, b));
            let opts = DareOptions {
                tol,
                ..DareOptions::default()
            };
            for method in [Method::Doubling, Method::Plain] {
                let sol = dare(&am, &bm, &w, method, &opts).unwrap();
                let p = sol.p[(0, 0)];
                assert!((p - exact).abs() <= 1e-12 * exact, "{method} a={a}: {p} vs {exact}");
                let k = -a * b * exact / (r + b * b * exact);
                assert!((sol.k[(0, 0)] - k).abs() <= 1e-12 * k.abs());
            }
        }
    }

    #[test]
    fn newton_polishes_a_truncated_doubling() {
        let (a, b) = paper_plant();
        let w = weights(1.0, 1.0);
        let opts = DareOptions {
            max_passes: 8,
            ..DareOptions::default()
        };
        let sol = dare(&a, &b, &w, Method::Doubling, &opts).unwrap();
        assert_eq!(sol.passes, 8);
        assert!(sol.newton_steps >= 1);
        assert!(sol.residual_before_newton > 1e-6, "{:e}", sol.residual_before_newton);
        assert!(residual_explicit(&a, &b, &w, &sol.p) <= 1e-12);
    }

    #[test]
    fn non_convergence_names_passes_and_residual() {
        let (a, b) = paper_plant();
        let opts = DareOptions {
            max_passes: 2,
            max_newton: 0,
            max_pencil_steps: 0,
            ..DareOptions::default()
        };
        let err = dare(&a, &b, &weights(0.001, 100.0), Method::Doubling, &opts).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::Numerical(_)), "{msg}");
        assert!(msg.contains("2 doubling passes") && msg.contains("residual"), "{msg}");
        // With the pencil path (the default) the starved iterations are rescued, and the
        // result says why.
        let opts = DareOptions {
            max_pencil_steps: 80,
            ..opts
        };
        let sol = dare(&a, &b, &weights(0.001, 100.0), Method::Doubling, &opts).unwrap();
        assert_eq!(sol.method, Method::Pencil);
        assert!(
            sol.fallback.as_deref().unwrap().contains("2 doubling passes"),
            "{:?}",
            sol.fallback
        );
        assert!(residual_explicit(&a, &b, &weights(0.001, 100.0), &sol.p) <= 1e-12);
    }

    fn usage_err(a: &DMatrix<f64>, b: &DMatrix<f64>, q: DMatrix<f64>, r: DMatrix<f64>) -> String {
        match dare(a, b, &LqrWeights::new(q, r), Method::Doubling, &DareOptions::default()) {
            Err(Error::Usage(msg)) => msg,
            other => panic!("expected a usage error, got {other:?}"),
        }
    }

    #[test]
    fn rejects_bad_shapes_and_asymmetry_but_not_singular_or_indefinite_weights() {
        let (a, b) = paper_plant();
        let i4 = DMatrix::<f64>::identity(4, 4);
        let one = DMatrix::from_element(1, 1, 1.0);
        let mut q = i4.clone();
        q[(0, 1)] = 0.1;
        let msg = usage_err(&a, &b, q, one.clone());
        assert!(msg.contains("Q is not symmetric"), "{msg}");
        let msg = usage_err(&a, &b, DMatrix::identity(3, 3), one.clone());
        assert!(msg.contains("Q is 3x3, expected 4x4"), "{msg}");
        let msg = usage_err(&a, &b, i4.clone(), DMatrix::identity(2, 2));
        assert!(msg.contains("R is 2x2, expected 1x1"), "{msg}");
        let msg = usage_err(&a, &DMatrix::zeros(3, 1), i4.clone(), one.clone());
        assert!(msg.contains("B is 3x1"), "{msg}");
        let msg = usage_err(&DMatrix::zeros(4, 3), &b, i4.clone(), one.clone());
        assert!(msg.contains("A is 4x3"), "{msg}");
        let mut w = LqrWeights::new(i4.clone(), one.clone());
        w.n = Some(DMatrix::zeros(4, 2));
        let e = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap_err();
        assert!(e.to_string().contains("N is 4x2, expected 4x1"), "{e}");
        w.n = Some(DMatrix::from_element(4, 1, f64::NAN));
        let e = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap_err();
        assert!(e.to_string().contains("N has a non-finite entry"), "{e}");
        // R = 0 is legitimate (R + BᵀPB ≻ 0 at the solution): the robust path solves it.
        let w = LqrWeights::new(i4, DMatrix::zeros(1, 1));
        let sol = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap();
        assert_eq!(sol.method, Method::Newton);
        assert!(
            sol.fallback.as_deref().unwrap().contains("R is singular"),
            "{:?}",
            sol.fallback
        );
        assert!(residual_explicit(&a, &b, &w, &sol.p) <= 1e-12);
        // The command line's rule is separate: joint weight ⪰ 0.
        let bad = LqrWeights::new(
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 1.0, -0.5, 1.0])),
            one.clone(),
        );
        let msg = check_joint_psd("w", &bad).unwrap_err().to_string();
        assert!(msg.contains("Q is not positive semidefinite"), "{msg}");
        let mut bad = LqrWeights::new(DMatrix::identity(4, 4), one.clone());
        bad.n = Some(DMatrix::from_element(4, 1, 1.0));
        let msg = check_joint_psd("w", &bad).unwrap_err().to_string();
        assert!(
            msg.contains("the joint weight [[Q, N], [Nᵀ, R]] is not positive semidefinite"),
            "{msg}"
        );
        bad.n = Some(DMatrix::from_element(4, 1, 0.5));
        check_joint_psd("w", &bad).unwrap();
    }

    #[test]
    fn rejects_unstabilizable() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.5, 0.5]));
        let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
        let w = LqrWeights::new(DMatrix::identity(2, 2), DMatrix::identity(1, 1));
        match dare(&a, &b, &w, Method::Doubling, &DareOptions::default()) {
            Err(e @ Error::NotStabilizable { .. }) => {
                assert!(e.to_string().contains("1.500000"), "{e}")
            }
            other => panic!("expected not stabilizable, got {other:?}"),
        }
    }

    #[test]
    fn rejects_unobservable_unit_circle_mode_as_infeasible() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.5]));
        let b = DMatrix::identity(2, 2);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
        let w = LqrWeights::new(q.clone(), DMatrix::identity(2, 2));
        match dare(&a, &b, &w, Method::Doubling, &DareOptions::default()) {
            Err(e @ Error::Infeasible(_)) => {
                assert!(e.to_string().contains("unit-circle mode at 1.000000"), "{e}");
                assert_eq!(e.exit_code(), 5);
            }
            other => panic!("expected infeasible, got {other:?}"),
        }
        // The same Q is fine once the unobserved mode is strictly stable.
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.9, 0.5]));
        let sol = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap();
        // Decoupled scalar problems: P = diag(0, closed form for a = 0.5, b = q = r = 1).
        assert!(sol.p[(0, 0)].abs() <= 1e-15);
        assert!((sol.p[(1, 1)] - scalar_closed_form(0.5, 1.0, 1.0, 1.0)).abs() <= 1e-12);
    }

    #[test]
    fn singular_r_and_an_unobserved_unit_circle_mode_is_infeasible() {
        // R = diag(1, 0) is singular, so validation cannot test Ã, Q̃; the diagnosis after
        // the failed solve finds the mode at 1 that Q and N do not see.
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.5]));
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.0]));
        let mut w = LqrWeights::new(q, r);
        w.n = Some(DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.5, 0.0]));
        check_joint_psd("w", &w).unwrap();
        match dare(
            &a,
            &DMatrix::identity(2, 2),
            &w,
            Method::Doubling,
            &DareOptions::default(),
        ) {
            Err(e @ Error::Infeasible(_)) => {
                assert!(
                    e.to_string()
                        .contains("[Q, N] does not observe the unit-circle mode at 1.000000"),
                    "{e}"
                )
            }
            other => panic!("expected infeasible, got {other:?}"),
        }
    }

    #[test]
    fn a_failed_solve_without_a_unit_circle_eigenvalue_stays_a_numerical_failure() {
        let (a, b) = paper_plant();
        let opts = DareOptions {
            max_newton_robust: 1,
            max_newton: 0,
            max_pencil_steps: 0,
            ..DareOptions::default()
        };
        // R = 0: the unit-circle condition is not decided before solving, so the failure is
        // diagnosed (and, with no pencil eigenvalue on the circle, stays exit 1).
        match dare(&a, &b, &weights(1.0, 0.0), Method::Newton, &opts) {
            Err(e @ Error::Numerical(_)) => {
                let msg = e.to_string();
                assert_eq!(e.exit_code(), 1);
                assert!(
                    msg.contains("the Popov function is nonsingular on the unit circle (smallest ψ = "),
                    "{msg}"
                );
            }
            other => panic!("expected a numerical failure, got {other:?}"),
        }
    }

    #[test]
    fn an_input_that_neither_acts_nor_costs_is_infeasible() {
        // B's two columns are equal and R = [[1, 1], [1, 1]]: v = (1, −1) has Bv = 0, Rv = 0.
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.5, 0.5]));
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let w = LqrWeights::new(DMatrix::identity(2, 2), DMatrix::from_element(2, 2, 1.0));
        check_joint_psd("w", &w).unwrap();
        match dare(&a, &b, &w, Method::Doubling, &DareOptions::default()) {
            Err(e @ Error::Infeasible(_)) => {
                assert!(e.to_string().contains("R + BᵀPB is singular for every P"), "{e}")
            }
            other => panic!("expected infeasible, got {other:?}"),
        }
    }

    /// The example: Q does not see the unstable mode 1.5, so both iterations head
    /// for a non-stabilizing solution; SciPy's solve_discrete_are 1.17 gives this P and the
    /// closed-loop eigenvalues 0.234 and 0.667 (also in tests/fixtures/dare_robust.json).
    #[test]
    fn unobserved_unstable_mode_gives_the_stabilizing_solution() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.5, 0.5]));
        let b = DMatrix::from_column_slice(2, 1, &[1.0, 1.0]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
        let w = LqrWeights::new(q, DMatrix::identity(1, 1));
        for method in [Method::Doubling, Method::Plain, Method::Newton] {
            let sol = dare(&a, &b, &w, method, &DareOptions::default()).unwrap();
            assert_eq!(sol.method, Method::Newton, "{method}");
            assert_eq!(sol.requested, method);
            assert_eq!(sol.fallback.is_some(), method != Method::Newton);
            assert!(residual_explicit(&a, &b, &w, &sol.p) <= 1e-13, "{method}");
            let mut ev: Vec<f64> = sol.eigenvalues.iter().map(|z| z.re).collect();
            ev.sort_by(f64::total_cmp);
            assert!((ev[0] - 0.234).abs() < 5e-4 && (ev[1] - 0.667).abs() < 5e-4, "{ev:?}");
            assert!(sol.eigenvalues.iter().all(|z| z.im == 0.0));
        }
    }

    /// The pencil path alone reaches the iterations' solutions: the paper's weights, R = 0,
    /// the unobserved unstable mode, and an indefinite Q (mateqn_test.py's first test_dare).
    #[test]
    fn pencil_agrees_with_doubling_and_solves_indefinite_weights() {
        let (a, b) = paper_plant();
        let opts = DareOptions::default();
        for w in [weights(1.0, 1.0), weights(5000.0, 0.001), weights(1.0, 0.0)] {
            let d = dare(&a, &b, &w, Method::Doubling, &opts).unwrap();
            let p = dare(&a, &b, &w, Method::Pencil, &opts).unwrap();
            assert_eq!(p.method, Method::Pencil);
            assert!(rel(&p.p, &d.p) <= 1e-9, "{:e}", rel(&p.p, &d.p));
        }
        let a = DMatrix::from_row_slice(2, 2, &[-0.6, 0.0, -0.1, -0.4]);
        let b = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 0.0, 1.0]);
        let w = LqrWeights::new(
            DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 0.0]),
            DMatrix::identity(2, 2),
        );
        assert!(check_joint_psd("w", &w).is_err());
        for method in [Method::Doubling, Method::Newton, Method::Pencil] {
            let sol = dare(&a, &b, &w, method, &opts).unwrap();
            assert!(residual_explicit(&a, &b, &w, &sol.p) <= 1e-14, "{method}");
            assert!(sol.closed_loop_radius < 1.0);
        }
    }

    #[test]
    fn method_parses_and_defaults_to_doubling() {
        assert_eq!(Method::default(), Method::Doubling);
        assert_eq!("plain".parse::<Method>().unwrap(), Method::Plain);
        assert_eq!(" Doubling ".parse::<Method>().unwrap(), Method::Doubling);
        assert_eq!("newton".parse::<Method>().unwrap(), Method::Newton);
        assert_eq!("pencil".parse::<Method>().unwrap(), Method::Pencil);
        assert!("qz".parse::<Method>().is_err());
    }
}
