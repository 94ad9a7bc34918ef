//! Newton–Kleinman–Hewer for the DARE with cross term, and the robust path that starts it
//! from a stabilizing gain.
//!
//! One step from a gain K with ρ(A + BK) < 1: P is the cost of the policy u = K x,
//! P = (A + BK)ᵀP(A + BK) + Q + NK + KᵀNᵀ + KᵀRK (a Stein equation, [`linalg::dlyap`]),
//! and the next gain is K(P) = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ). For a positive semidefinite joint
//! weight [[Q, N], [Nᵀ, R]] (Hewer 1971): every gain stays stabilizing, the P decrease
//! monotonically to the largest solution of the DARE, and that solution is the stabilizing
//! one whenever a stabilizing solution exists. Neither R ≻ 0 nor detectability of
//! (Q^½, A) is needed, only R + BᵀPB ≻ 0 along the way. Convergence is quadratic near the
//! solution.

use super::iterate;
use super::problem::Problem;
use super::DareOptions;
use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::DMatrix;

/// One Newton–Hewer step from the gain K: the cost P of u = K x, or the reason there is
/// none (A + BK not stable).
fn policy_cost(pr: &Problem, k: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let a_k = &pr.a + &pr.b * k;
    stein_transposed(&a_k, &pr.stage_weight(k))
}

/// X = AᵀXA + W by [`linalg::dlyap`]; if that fails, the same equation under the reversal
/// permutation J (Y = JXJ solves Y = (JAᵀJ)Y(JAᵀJ)ᵀ + JWJ exactly): nalgebra's Schur
/// iteration, used for the stability check, does not converge on some lower-triangular
/// nilpotent matrices (the closed loop of DAREX 15, a 100-state shift) but does on their
/// reversal.
fn stein_transposed(a: &DMatrix<f64>, w: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let at = a.transpose();
    linalg::dlyap(&at, w).or_else(|e| {
        let n = a.nrows();
        let flip = |m: &DMatrix<f64>| DMatrix::from_fn(n, n, |i, j| m[(n - 1 - i, n - 1 - j)]);
        linalg::dlyap(&flip(&at), &flip(w)).map(|y| flip(&y)).map_err(|_| e)
    })
}

/// The polish after an iteration: Newton steps from P while the residual exceeds `tol` and
/// twice [`rounding_floor`], each kept only if it lowers the residual (at most `max_newton`). Returns P, the steps
/// kept and the residual.
pub(super) fn polish(
    pr: &Problem,
    mut p: DMatrix<f64>,
    mut res: f64,
    opts: &DareOptions,
) -> Result<(DMatrix<f64>, usize, f64)> {
    let mut steps = 0;
    let target = opts.tol.max(2.0 * rounding_floor(pr, &p));
    while res > target && steps < opts.max_newton {
        // A non-stabilizing K (possible from a poor start) ends the polish.
        let Ok(p_new) = policy_cost(pr, &pr.gain(&p)?) else {
            break;
        };
        let res_new = pr.residual(&p_new)?;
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

/// ε·(‖Q‖_F/‖P‖_F + 2‖A‖_F² + 1): about the relative residual that rounding leaves on the
/// exact solution (the terms of F(P) are of size ‖Q‖, ‖AᵀPA‖ ≤ ‖A‖²‖P‖ and ‖P‖). A Newton
/// step cannot go much below it, so the polish does not try (each try costs a Stein
/// solve, several times a doubling pass).
fn rounding_floor(pr: &Problem, p: &DMatrix<f64>) -> f64 {
    let pn = p.norm().max(f64::MIN_POSITIVE);
    linalg::EPS * (pr.q.norm() / pn + 2.0 * pr.a.norm_squared() + 1.0)
}

/// What the robust path did.
#[derive(Debug, Clone)]
pub(super) struct Robust {
    pub p: DMatrix<f64>,
    /// Newton steps taken from the starting gain.
    pub steps: usize,
    /// Relative residual of the first Newton iterate (the cost of the starting gain).
    pub first_residual: f64,
    /// Doubling passes spent on the regularized problem.
    pub start_passes: usize,
}

/// The regularized problem behind the starting gain: the joint weight
/// J + diag(δ_x I, δ_u I) with δ_x = max(‖Q‖_F, ‖R‖_F/‖B‖_F², ‖N‖_F/‖B‖_F) (1 when all
/// vanish) and δ_u = δ_x‖B‖_F² (the same size once u is measured through B), doubled until
/// the regularized joint weight has a Cholesky factor. It is then positive definite, so its
/// DARE has a stabilizing solution (Q̃ ≻ 0 observes every mode) that doubling finds, and the
/// gain of that solution stabilizes (A, B).
fn regularized(pr: &Problem) -> Problem {
    let bb = pr.b.norm_squared().max(f64::MIN_POSITIVE);
    let nn = pr.n.as_ref().map_or(0.0, |n| n.norm());
    let mut dx = pr.q.norm().max(pr.r.norm() / bb).max(nn / bb.sqrt());
    if !(dx > 0.0 && dx.is_finite()) {
        dx = 1.0;
    }
    let (nx, m) = (pr.q.nrows(), pr.r.nrows());
    let j = pr.joint_weight();
    for _ in 0..64 {
        let mut jr = j.clone();
        for i in 0..nx + m {
            jr[(i, i)] += if i < nx { dx } else { dx * bb };
        }
        if jr.clone().cholesky().is_some() {
            break;
        }
        dx *= 2.0;
    }
    let mut reg = pr.clone();
    reg.q += DMatrix::identity(nx, nx) * dx;
    reg.r += DMatrix::identity(m, m) * (dx * bb);
    reg
}

/// The robust path: the stabilizing gain of [`regularized`] (doubling), then Newton–Hewer on
/// the true problem from that gain until the residual reaches `tol`, or settles at a level
/// ≤ `accept` (two steps without a new best), or `max_newton_robust` steps. Returns the
/// iterate of least residual.
pub(super) fn robust(pr: &Problem, opts: &DareOptions, accept: f64) -> Result<Robust> {
    let reg = regularized(pr);
    let (plain_reg, shift) = reg.without_cross()?;
    let (p_reg, start_passes, _) = iterate::doubling(&plain_reg, opts)?;
    let mut k = plain_reg.gain(&p_reg)?;
    if let Some(s) = &shift {
        k -= s;
    }
    let mut best: Option<(DMatrix<f64>, f64)> = None;
    let (mut steps, mut stall, mut first_residual) = (0, 0, f64::INFINITY);
    while steps < opts.max_newton_robust {
        let p = policy_cost(pr, &k).map_err(|e| {
            let rho = linalg::spectral_radius(&(&pr.a + &pr.b * &k)).unwrap_or(f64::NAN);
            Error::Numerical(format!(
                "Newton–Hewer step {}: no policy cost for ρ(A + BK) = {rho:.9} ({e})",
                steps + 1
            ))
        })?;
        steps += 1;
        let res = pr.residual(&p)?;
        if steps == 1 {
            first_residual = res;
        }
        k = pr.gain(&p)?;
        if best.as_ref().map_or(true, |b| res < b.1) {
            best = Some((p, res));
            stall = 0;
        } else {
            stall += 1;
        }
        let best_res = best.as_ref().map_or(f64::INFINITY, |b| b.1);
        if best_res <= opts.tol || (best_res <= accept && stall >= 2) {
            break;
        }
    }
    let (p, _) = best.ok_or_else(|| Error::Numerical("Newton–Hewer took no step".into()))?;
    Ok(Robust {
        p,
        steps,
        first_residual,
        start_passes,
    })
}
