//! The two Riccati iterations for a problem without cross term and with R ≻ 0: the
//! structured doubling algorithm and the plain fixed-point iteration. Both return their
//! best iterate, which [`super::newton`] polishes.

use super::problem::{relative_residual, Problem};
use super::{DareOptions, ACCEPT_RESIDUAL};
use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::DMatrix;

/// Doubling stops after this many consecutive judged passes without a new best residual.
const STALL_PASSES: usize = 3;
/// Relative change of the doubling iterate below which its residual is judged.
const SETTLED: f64 = 1e-6;

/// Plain iteration stops after this many consecutive steps without a new best residual.
const STALL_STEPS: usize = 1000;

/// Structured doubling: A₀ = A, G₀ = BR⁻¹Bᵀ, H₀ = Q, W = I + GₖHₖ,
/// Aₖ₊₁ = AₖW⁻¹Aₖ, Gₖ₊₁ = Gₖ + AₖW⁻¹GₖAₖᵀ, Hₖ₊₁ = Hₖ + AₖᵀHₖW⁻¹Aₖ → P.
/// Returns the best Hₖ, the passes done and its residual.
pub(super) fn doubling(pr: &Problem, opts: &DareOptions) -> Result<(DMatrix<f64>, usize, f64)> {
    let (a, b, q, r) = (&pr.a, &pr.b, &pr.q, &pr.r);
    let n = a.nrows();
    let rinv_bt = r
        .clone()
        .cholesky()
        .ok_or_else(|| Error::Numerical("R is not positive definite".into()))?
        .solve(&b.transpose());
    let mut g = linalg::symmetrize(&(b * rinv_bt));
    let mut h = q.clone();
    let mut ak = a.clone();
    let mut best = (h.clone(), pr.residual(&h)?);
    let (mut passes, mut stall) = (0, 0);
    loop {
        if best.1 <= opts.tol || stall >= STALL_PASSES {
            // A small residual is not enough: while a slow closed-loop mode has not
            // converged, H can sit for many passes near a non-stabilizing solution of the
            // DARE (found by tests/properties.rs: a weakly controllable integrator). Such
            // an iterate is not a result: it is dropped and the doubling goes on.
            if pr.stabilizes(&best.0) {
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
            let res = pr.residual(&h)?;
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
        false => pr.residual(&best.0)?,
    };
    Ok((best.0, passes, res))
}

/// Plain iteration P ← F(P) from P₀ = Q; the residual of P is ‖F(P) − P‖, so it costs
/// nothing extra. Stops at tol, after [`STALL_STEPS`] steps without improvement, or at
/// `max_plain_steps`. Returns the best iterate, the steps done and its residual.
pub(super) fn plain(pr: &Problem, opts: &DareOptions) -> Result<(DMatrix<f64>, usize, f64)> {
    let mut p = pr.q.clone();
    let mut best: Option<(DMatrix<f64>, f64, bool)> = None;
    let (mut steps, mut stall) = (0, 0);
    loop {
        let f = pr.map(&p)?;
        let res = relative_residual(&f, &p);
        // As in the doubling: an iterate near a non-stabilizing solution can have a tiny
        // residual for many steps; a stabilizing one is preferred, and only a stabilizing
        // best can stall. Stability is checked only for candidates that could be accepted.
        let stable = res <= ACCEPT_RESIDUAL.max(opts.tol) && pr.stabilizes(&p);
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
