//! The LQR baseline: the discrete algebraic Riccati equation (DARE)
//!
//! P = Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA,
//!
//! and the gain K = −(R + BᵀPB)⁻¹BᵀPA for the policy u = K x (the paper's sign).
//! MATLAB's and python-control's `dlqr` return −K (their policy is u = −K x).
//!
//! Two solvers, both followed by Newton–Kleinman–Hewer polishing: the structured
//! doubling algorithm (default) and the plain fixed-point iteration.

use crate::error::{Error, Result};
use crate::linalg;
use crate::plant::{format_complex, require_unstable_modes_controllable, UNIT_CIRCLE_TOL};
use nalgebra::DMatrix;
use serde::Serialize;

/// Relative tolerance for "Q and R are symmetric" (see [`linalg::is_symmetric`]).
pub const SYM_TOL: f64 = 1e-12;

/// Q is PSD when λ_min(Q) ≥ −DEF_TOL·max|λ(Q)|; R is PD when λ_min(R) > DEF_TOL·max|λ(R)|.
pub const DEF_TOL: f64 = 1e-12;

/// Largest final relative residual accepted as converged when `tol` is not reached.
pub const ACCEPT_RESIDUAL: f64 = 1e-9;

/// Doubling stops after this many consecutive judged passes without a new best residual.
const STALL_PASSES: usize = 3;
/// Relative change of the doubling iterate below which its residual is judged.
const SETTLED: f64 = 1e-6;

/// Plain iteration stops after this many consecutive steps without a new best residual.
const STALL_STEPS: usize = 1000;

/// DARE solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Structured doubling algorithm (quadratic convergence).
    #[default]
    Doubling,
    /// Fixed-point iteration P ← Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA from P₀ = Q (linear).
    Plain,
}

impl Method {
    /// `"doubling"` or `"plain"`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Doubling => "doubling",
            Method::Plain => "plain",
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
            _ => Err(Error::Usage(format!(
                "unknown DARE method \"{s}\" (expected doubling or plain)"
            ))),
        }
    }
}

/// LQR weights: stage cost xᵀQx + uᵀRu, Q n×n symmetric PSD, R m×m symmetric PD.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrWeights {
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
}

/// Iteration limits and the target relative residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DareOptions {
    /// Target relative residual (default 1e-13). A final residual above
    /// max(tol, [`ACCEPT_RESIDUAL`]) is an error.
    pub tol: f64,
    /// Cap on doubling passes (default 100).
    pub max_passes: usize,
    /// Cap on plain steps (default 1 000 000).
    pub max_plain_steps: usize,
    /// Cap on Newton–Kleinman–Hewer steps (default 5).
    pub max_newton: usize,
}

impl Default for DareOptions {
    fn default() -> Self {
        DareOptions {
            tol: 1e-13,
            max_passes: 100,
            max_plain_steps: 1_000_000,
            max_newton: 5,
        }
    }
}

/// The stabilizing DARE solution and the LQR gain.
#[derive(Debug, Clone)]
pub struct DareSolution {
    /// n×n stabilizing solution P (symmetric PSD).
    pub p: DMatrix<f64>,
    /// m×n gain K = −(R + BᵀPB)⁻¹BᵀPA for u = K x (python-control's `dlqr` gives −K).
    pub k: DMatrix<f64>,
    pub method: Method,
    /// Doubling passes, or plain steps.
    pub passes: usize,
    /// Newton–Kleinman–Hewer steps kept (each lowered the residual).
    pub newton_steps: usize,
    /// Final relative residual, see [`dare_residual`].
    pub residual: f64,
    /// Relative residual after doubling/plain, before the Newton polish.
    pub residual_before_newton: f64,
    /// ρ(A + BK) < 1.
    pub closed_loop_radius: f64,
}

/// The scalar diagnostics of a [`DareSolution`], for JSON summaries.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DareStats {
    pub method: Method,
    pub passes: usize,
    pub newton_steps: usize,
    pub residual: f64,
    pub residual_before_newton: f64,
    pub closed_loop_radius: f64,
}

impl DareSolution {
    /// The scalar diagnostics.
    pub fn stats(&self) -> DareStats {
        DareStats {
            method: self.method,
            passes: self.passes,
            newton_steps: self.newton_steps,
            residual: self.residual,
            residual_before_newton: self.residual_before_newton,
            closed_loop_radius: self.closed_loop_radius,
        }
    }
}

/// Solves the DARE for the stabilizing P and returns K = −(R + BᵀPB)⁻¹BᵀPA (u = K x).
///
/// Validates shapes, Q = Qᵀ ⪰ 0, R = Rᵀ ≻ 0, (A, B) stabilizable and (A, Q^½) without
/// unobservable modes on the unit circle (PBH on [Aᵀ − λ̄I, Q]; ker Q = ker Q^½).
/// Weight and shape problems are [`Error::Usage`], an uncontrollable mode with
/// |λ| ≥ 1 − [`UNIT_CIRCLE_TOL`] is [`Error::NotStabilizable`] (with `file` = "dare"),
/// and non-convergence is [`Error::Numerical`].
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    weights: &LqrWeights,
    method: Method,
    opts: &DareOptions,
) -> Result<DareSolution> {
    validate(a, b, weights)?;
    let (q, r) = (&weights.q, &weights.r);
    // Solved in balanced state units (x = T x̂, T diagonal of powers of two from Osborne's
    // balancing of A): Â = T⁻¹AT, B̂ = T⁻¹B, Q̂ = TQT and P = T⁻¹P̂T⁻¹ exactly, and every
    // floating-point product scales exactly too, but the iterations' stopping tests and
    // pivoting no longer see entries 10¹² apart (tests/properties.rs found integrator chains
    // in units 10^±3 apart on which the doubling stalled at a residual of 1e-4).
    let t = linalg::osborne(a, &vec![0.0; a.nrows()]);
    let scaled = |x: &DMatrix<f64>, f: &dyn Fn(usize, usize) -> f64| {
        DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * f(i, j))
    };
    let ah = scaled(a, &|i, j| t[j] / t[i]);
    let bh = scaled(b, &|i, _| 1.0 / t[i]);
    let qh = scaled(q, &|i, j| t[i] * t[j]);
    let balanced = t.iter().any(|&x| x != 1.0);
    let unscale = |ph: &DMatrix<f64>| scaled(ph, &|i, j| 1.0 / (t[i] * t[j]));
    let (ph, passes, before_h) = match method {
        Method::Doubling => doubling(&ah, &bh, &qh, r, opts)?,
        Method::Plain => plain(&ah, &bh, &qh, r, opts)?,
    };
    // The iterate before Newton, kept only when Newton will run (for its residual below).
    let pre_newton = (balanced && before_h > opts.tol).then(|| unscale(&ph));
    let (ph, steps_h, res_h) = newton(&ah, &bh, &qh, r, ph, before_h, opts)?;
    let p = unscale(&ph);
    let res = match balanced {
        true => dare_residual(a, b, q, r, &p)?,
        false => res_h,
    };
    let (p, steps, residual) = newton(a, b, q, r, p, res, opts)?;
    let newton_steps = steps_h + steps;
    // Both residuals in the original units: without a Newton step they are the same.
    let before = match (&pre_newton, newton_steps) {
        (_, 0) => residual,
        (Some(p0), _) => dare_residual(a, b, q, r, p0)?,
        (None, _) => before_h,
    };
    let unit = match method {
        Method::Doubling => "doubling passes",
        Method::Plain => "plain steps",
    };
    let accept = opts.tol.max(ACCEPT_RESIDUAL);
    if residual > accept {
        return Err(Error::Numerical(format!(
            "DARE ({method}) did not converge: relative residual {residual:.3e} > {accept:.0e} after {passes} {unit} and {newton_steps} Newton steps"
        )));
    }
    let k = lqr_gain(a, b, r, &p)?;
    let closed_loop_radius = linalg::spectral_radius(&(a + b * &k))?;
    if closed_loop_radius >= 1.0 {
        return Err(Error::Numerical(format!(
            "DARE ({method}): the solution does not stabilize: ρ(A + BK) = {closed_loop_radius:.9}"
        )));
    }
    Ok(DareSolution {
        p,
        k,
        method,
        passes,
        newton_steps,
        residual,
        residual_before_newton: before,
        closed_loop_radius,
    })
}

/// K = −(R + BᵀPB)⁻¹BᵀPA (Cholesky solve, LU fallback), the gain for u = K x.
pub fn lqr_gain(a: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let s = linalg::symmetrize(&(r + b.transpose() * p * b));
    let bpa = b.transpose() * p * a;
    let x = match s.clone().cholesky() {
        Some(c) => c.solve(&bpa),
        None => s
            .lu()
            .solve(&bpa)
            .ok_or_else(|| Error::Numerical("R + BᵀPB is singular".into()))?,
    };
    Ok(-x)
}

/// F(P) = Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA, formed as Q + AᵀPA + (BᵀPA)ᵀK.
fn riccati_map(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let k = lqr_gain(a, b, r, p)?;
    let pa = p * a;
    Ok(q + a.transpose() * &pa + (b.transpose() * pa).transpose() * k)
}

/// Relative DARE residual ‖F(P) − P‖_F / max(‖P‖_F, f64::MIN_POSITIVE).
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<f64> {
    let f = riccati_map(a, b, q, r, p)?;
    Ok(relative_residual(&f, p))
}

fn relative_residual(f: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let res = (f - p).norm() / p.norm().max(f64::MIN_POSITIVE);
    if res.is_finite() {
        res
    } else {
        f64::INFINITY
    }
}

fn validate(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &LqrWeights) -> Result<()> {
    let usage = |msg: String| Err(Error::Usage(msg));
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
    for (name, mat, dim) in [("Q", &w.q, n), ("R", &w.r, m)] {
        if mat.shape() != (dim, dim) {
            return usage(format!(
                "LQR weights: {name} is {}x{}, expected {dim}x{dim}",
                mat.nrows(),
                mat.ncols()
            ));
        }
    }
    for (name, mat) in [("A", a), ("B", b), ("Q", &w.q), ("R", &w.r)] {
        if !linalg::all_finite(mat) {
            return usage(format!("dare: {name} has a non-finite entry"));
        }
    }
    for (name, mat) in [("Q", &w.q), ("R", &w.r)] {
        if !linalg::is_symmetric(mat, SYM_TOL) {
            return usage(format!(
                "LQR weights: {name} is not symmetric (max |{name} − {name}ᵀ| = {:.3e})",
                (mat - mat.transpose()).amax()
            ));
        }
    }
    let eq = linalg::sym_eigenvalues(&w.q)?;
    let (qmin, qmax) = (eq[0], eq.amax());
    if qmin < -DEF_TOL * qmax {
        return usage(format!(
            "LQR weights: Q is not positive semidefinite (smallest eigenvalue {qmin:.3e})"
        ));
    }
    let er = linalg::sym_eigenvalues(&w.r)?;
    let (rmin, rmax) = (er[0], er.amax());
    if rmin <= DEF_TOL * rmax {
        return usage(format!(
            "LQR weights: R is not positive definite (smallest eigenvalue {rmin:.3e})"
        ));
    }
    // PBH tests only where they can fail: unstable modes for (A, B), unit-circle modes for
    // (A, Q).
    let eigs = require_unstable_modes_controllable(a, b, "dare")?;
    // Unobservable modes of (A, Q): rank [A − λI; Q] < n ⇔ rank [Aᵀ − λ̄I, Q] < n, the
    // PBH test of (Aᵀ, Q); eig(Aᵀ) = eig(A) is closed under conjugation.
    // (Aᵀ's own eigenvalues, as before, but only computed when A has one near the circle.)
    let on_circle: Vec<_> = if eigs.iter().any(|z| (z.norm() - 1.0).abs() <= 1e-6) {
        linalg::eigenvalues(&a.transpose())?
            .into_iter()
            .filter(|z| (z.norm() - 1.0).abs() <= UNIT_CIRCLE_TOL)
            .collect()
    } else {
        Vec::new()
    };
    // In balanced units, as the stabilizability test: observability does not depend on
    // the state units, but the relative σ_min does (tests/properties.rs found integrator
    // chains in units 10^±3 apart called unobservable by a generic Q).
    let (at, qt) = crate::plant::pbh_units(&a.transpose(), &w.q);
    for mode in linalg::pbh_modes_at(&at, &qt, &on_circle)? {
        let z = mode.eigenvalue;
        if (z.norm() - 1.0).abs() <= UNIT_CIRCLE_TOL && mode.relative_sigma_min <= linalg::PBH_TOL {
            return usage(format!(
                "LQR weights: Q does not observe the unit-circle mode at {} (PBH on [Aᵀ − λ̄I, Q]: relative σ_min = {:.1e}); no stabilizing DARE solution exists",
                format_complex(z),
                mode.relative_sigma_min
            ));
        }
    }
    Ok(())
}

/// Structured doubling: A₀ = A, G₀ = BR⁻¹Bᵀ, H₀ = Q, W = I + GₖHₖ,
/// Aₖ₊₁ = AₖW⁻¹Aₖ, Gₖ₊₁ = Gₖ + AₖW⁻¹GₖAₖᵀ, Hₖ₊₁ = Hₖ + AₖᵀHₖW⁻¹Aₖ → P.
/// Returns the best Hₖ, the passes done and its residual.
fn doubling(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opts: &DareOptions,
) -> Result<(DMatrix<f64>, usize, f64)> {
    let n = a.nrows();
    let rinv_bt = r
        .clone()
        .cholesky()
        .ok_or_else(|| Error::Numerical("R is not positive definite".into()))?
        .solve(&b.transpose());
    let mut g = linalg::symmetrize(&(b * rinv_bt));
    let mut h = q.clone();
    let mut ak = a.clone();
    let mut best = (h.clone(), dare_residual(a, b, q, r, &h)?);
    let (mut passes, mut stall) = (0, 0);
    loop {
        if best.1 <= opts.tol || stall >= STALL_PASSES {
            // A small residual is not enough: while a slow closed-loop mode has not
            // converged, H can sit for many passes near a non-stabilizing solution of the
            // DARE (found by tests/properties.rs: a weakly controllable integrator). Such
            // an iterate is not a result: it is dropped and the doubling goes on.
            if stabilizes(a, b, r, &best.0) {
                break;
            }
            best.1 = f64::INFINITY;
            stall = 0;
        }
        if passes >= opts.max_passes {
            break;
        }
        let lu = (DMatrix::identity(n, n) + &g * &h).lu();
        let singular = || Error::Numerical(format!("doubling pass {}: I + GH is singular", passes + 1));
        let w_a = lu.solve(&ak).ok_or_else(singular)?;
        let w_g = lu.solve(&g).ok_or_else(singular)?;
        let a_next = &ak * &w_a;
        g = linalg::symmetrize(&(&g + &ak * w_g * ak.transpose()));
        let h_next = linalg::symmetrize(&(&h + ak.transpose() * &h * w_a));
        ak = a_next;
        passes += 1;
        if !(linalg::all_finite(&h_next) && linalg::all_finite(&g) && linalg::all_finite(&ak)) {
            return Err(Error::Numerical(format!(
                "DARE (doubling): non-finite iterate at pass {passes} (best relative residual {:.3e})",
                best.1
            )));
        }
        // The residual of H_k is not monotone while A_k still matters (it can grow for
        // several passes before the quadratic phase), so it is only judged once the
        // iterates settle: ‖H_k+1 − H_k‖ ≤ SETTLED·‖H_k+1‖, or every 8th pass.
        let change = (&h_next - &h).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        h = h_next;
        if change <= SETTLED || passes % 8 == 0 {
            let res = dare_residual(a, b, q, r, &h)?;
            if res < best.1 {
                best = (h.clone(), res);
                stall = 0;
            } else {
                stall += 1;
            }
        }
    }
    // A dropped (non-stabilizing) best still reports its real residual.
    let res = match best.1.is_finite() {
        true => best.1,
        false => dare_residual(a, b, q, r, &best.0)?,
    };
    Ok((best.0, passes, res))
}

/// Whether the gain of P stabilizes: ρ(A + B K(P)) < 1.
fn stabilizes(a: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> bool {
    lqr_gain(a, b, r, p)
        .and_then(|k| linalg::spectral_radius(&(a + b * k)))
        .is_ok_and(|rho| rho < 1.0)
}

/// Plain iteration P ← F(P) from P₀ = Q; the residual of P is ‖F(P) − P‖, so it costs
/// nothing extra. Stops at tol, after [`STALL_STEPS`] steps without improvement, or at
/// `max_plain_steps`. Returns the best iterate, the steps done and its residual.
fn plain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opts: &DareOptions,
) -> Result<(DMatrix<f64>, usize, f64)> {
    let mut p = q.clone();
    let mut best: Option<(DMatrix<f64>, f64, bool)> = None;
    let (mut steps, mut stall) = (0, 0);
    loop {
        let f = riccati_map(a, b, q, r, &p)?;
        let res = relative_residual(&f, &p);
        // As in the doubling: an iterate near a non-stabilizing solution can have a tiny
        // residual for many steps; a stabilizing one is preferred, and only a stabilizing
        // best can stall. Stability is checked only for candidates that could be accepted.
        let stable = res <= ACCEPT_RESIDUAL.max(opts.tol) && stabilizes(a, b, r, &p);
        let better = match &best {
            None => true,
            Some((_, r0, s0)) => (stable && !s0) || (stable == *s0 && res < *r0),
        };
        if better {
            best = Some((p, res, stable));
            stall = 0;
        } else if best.as_ref().is_some_and(|b| b.2) {
            stall += 1;
        }
        if (res <= opts.tol && stable) || steps >= opts.max_plain_steps || stall >= STALL_STEPS {
            break;
        }
        if !linalg::all_finite(&f) {
            return Err(Error::Numerical(format!(
                "DARE (plain): non-finite iterate at step {}",
                steps + 1
            )));
        }
        p = linalg::symmetrize(&f);
        steps += 1;
    }
    let (p, res, _) = best.expect("at least one residual evaluated");
    Ok((p, steps, res))
}

/// Newton–Kleinman–Hewer: K = −(R + BᵀPB)⁻¹BᵀPA, A_K = A + BK, P ← solution of
/// P = A_KᵀPA_K + Q + KᵀRK (`dlyap(A_Kᵀ, ·)`); a step is kept only if it lowers the
/// residual. Returns P, the steps kept and the residual.
fn newton(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    mut p: DMatrix<f64>,
    mut res: f64,
    opts: &DareOptions,
) -> Result<(DMatrix<f64>, usize, f64)> {
    let mut steps = 0;
    while res > opts.tol && steps < opts.max_newton {
        let k = lqr_gain(a, b, r, &p)?;
        let a_k = a + b * &k;
        let rhs = linalg::symmetrize(&(q + k.transpose() * r * &k));
        // A non-stabilizing K (possible from a poor start) ends the polish.
        let Ok(p_new) = linalg::dlyap(&a_k.transpose(), &rhs) else {
            break;
        };
        let res_new = dare_residual(a, b, q, r, &p_new)?;
        if res_new < res {
            p = p_new;
            res = res_new;
            steps += 1;
        } else {
            break;
        }
    }
    Ok((p, steps, res))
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
        LqrWeights {
            q: DMatrix::identity(4, 4) * q,
            r: DMatrix::from_element(1, 1, r),
        }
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

    /// Reference P (scipy.linalg.solve_discrete_are 1.17) and K = −(R + BᵀPB)⁻¹BᵀPA
    /// (the negative of python-control's dlqr gain), for the paper's three weights.
    fn scipy_reference(case: usize) -> (f64, f64, [f64; 16], [f64; 4]) {
        match case {
            0 => (
                0.001,
                100.0,
                [
                    6.30955881363452,
                    -37.64422210793571,
                    2.785745350278894,
                    -3.4522619973281863,
                    -37.64422210793571,
                    90967.2023219528,
                    -3307.82991189802,
                    6429.917609477581,
                    2.785745350278894,
                    -3307.82991189802,
                    120.61318345633215,
                    -233.9942154588395,
                    -3.4522619973281863,
                    6429.917609477581,
                    -233.9942154588395,
                    454.5975105145757,
                ],
                [
                    0.0027730900038688733,
                    -14.490291333680004,
                    0.5261545536772968,
                    -1.0238228415737012,
                ],
            ),
            1 => (
                1.0,
                1.0,
                [
                    126.17387819268687,
                    -379.68801296565084,
                    30.433830672239225,
                    -32.9375474976842,
                    -379.68801296565084,
                    7835.942130044604,
                    -522.9123806161558,
                    614.6716086969368,
                    30.433830672239225,
                    -522.9123806161558,
                    39.980171356723936,
                    -43.92769466273627,
                    -32.9375474976842,
                    614.6716086969368,
                    -43.92769466273627,
                    52.43290941095987,
                ],
                [
                    0.6752912503021047,
                    -29.78409545049243,
                    1.3631642493426053,
                    -2.5105655111316127,
                ],
            ),
            _ => (
                5000.0,
                0.001,
                [
                    613863.7084962123,
                    -1682782.073415534,
                    138668.31778178265,
                    -143975.3463353641,
                    -1682782.073415534,
                    30617290.707693882,
                    -2219802.3871846627,
                    2362623.0115452074,
                    138668.31778178265,
                    -2219802.3871846627,
                    180431.5924482956,
                    -185710.90459611075,
                    -143975.3463353641,
                    2362623.0115452074,
                    -185710.90459611075,
                    201669.0798790735,
                ],
                [
                    1.3612760403666697,
                    -50.24568381515869,
                    2.3968027286429576,
                    -4.4833035889409905,
                ],
            ),
        }
    }

    #[test]
    fn paper_weights_doubling_meets_targets() {
        let (a, b) = paper_plant();
        for case in 0..3 {
            let (q, r, p_ref, k_ref) = scipy_reference(case);
            let w = weights(q, r);
            let sol = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap();
            let res = residual_explicit(&a, &b, &w, &sol.p);
            assert!(res <= 1e-12, "Q={q}I R={r}: residual {res:e}");
            assert!(sol.residual <= 1e-12, "reported residual {:e}", sol.residual);
            // scipy's own relative residual is ~1e-13 on case 0, so compare at 1e-9.
            let p_ref = DMatrix::from_row_slice(4, 4, &p_ref);
            let k_ref = DMatrix::from_row_slice(1, 4, &k_ref);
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
            let w = LqrWeights {
                q: DMatrix::from_element(1, 1, q),
                r: DMatrix::from_element(1, 1, r),
            };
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
            ..DareOptions::default()
        };
        let err = dare(&a, &b, &weights(0.001, 100.0), Method::Doubling, &opts).unwrap_err();
        let msg = err.to_string();
        assert!(matches!(err, Error::Numerical(_)), "{msg}");
        assert!(msg.contains("2 doubling passes") && msg.contains("residual"), "{msg}");
    }

    fn usage_err(a: &DMatrix<f64>, b: &DMatrix<f64>, q: DMatrix<f64>, r: DMatrix<f64>) -> String {
        match dare(a, b, &LqrWeights { q, r }, Method::Doubling, &DareOptions::default()) {
            Err(Error::Usage(msg)) => msg,
            other => panic!("expected a usage error, got {other:?}"),
        }
    }

    #[test]
    fn rejects_bad_weights() {
        let (a, b) = paper_plant();
        let i4 = DMatrix::<f64>::identity(4, 4);
        let one = DMatrix::from_element(1, 1, 1.0);
        let msg = usage_err(&a, &b, i4.clone(), DMatrix::from_element(1, 1, 0.0));
        assert!(msg.contains("R is not positive definite"), "{msg}");
        let msg = usage_err(&a, &b, i4.clone(), DMatrix::from_element(1, 1, -1.0));
        assert!(msg.contains("R is not positive definite"), "{msg}");
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 1.0, -0.5, 1.0]));
        let msg = usage_err(&a, &b, q, one.clone());
        assert!(msg.contains("Q is not positive semidefinite"), "{msg}");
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
        let msg = usage_err(&DMatrix::zeros(4, 3), &b, i4, one);
        assert!(msg.contains("A is 4x3"), "{msg}");
    }

    #[test]
    fn rejects_unstabilizable() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.5, 0.5]));
        let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
        let w = LqrWeights {
            q: DMatrix::identity(2, 2),
            r: DMatrix::identity(1, 1),
        };
        match dare(&a, &b, &w, Method::Doubling, &DareOptions::default()) {
            Err(e @ Error::NotStabilizable { .. }) => {
                assert!(e.to_string().contains("1.500000"), "{e}")
            }
            other => panic!("expected not stabilizable, got {other:?}"),
        }
    }

    #[test]
    fn rejects_unobservable_unit_circle_mode() {
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.5]));
        let b = DMatrix::identity(2, 2);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
        let msg = usage_err(&a, &b, q, DMatrix::identity(2, 2));
        assert!(msg.contains("unit-circle mode at 1.000000"), "{msg}");
        // The same Q is fine once the unobserved mode is strictly stable.
        let a = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.9, 0.5]));
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.0, 1.0]));
        let w = LqrWeights {
            q,
            r: DMatrix::identity(2, 2),
        };
        let sol = dare(&a, &b, &w, Method::Doubling, &DareOptions::default()).unwrap();
        // Decoupled scalar problems: P = diag(0, closed form for a = 0.5, b = q = r = 1).
        assert!(sol.p[(0, 0)].abs() <= 1e-15);
        assert!((sol.p[(1, 1)] - scalar_closed_form(0.5, 1.0, 1.0, 1.0)).abs() <= 1e-12);
    }

    #[test]
    fn method_parses_and_defaults_to_doubling() {
        assert_eq!(Method::default(), Method::Doubling);
        assert_eq!("plain".parse::<Method>().unwrap(), Method::Plain);
        assert_eq!(" Doubling ".parse::<Method>().unwrap(), Method::Doubling);
        assert!("newton".parse::<Method>().is_err());
    }
}
