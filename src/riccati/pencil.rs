//! The stable deflating subspace of the DARE's extended pencil, by the inverse-free spectral
//! divide-and-conquer iteration (Malyshev 1993; Bai, Demmel & Gu, *Inverse free parallel
//! spectral divide and conquer algorithms for nonsymmetric eigenproblems*, Numer. Math. 1997):
//! the method for weights the iterations have no theory for (an indefinite joint weight).
//!
//! The pencil is λJ − H with
//!
//!   H = [[A, 0, B], [−Q, I, −N], [Nᵀ, 0, R]],  J = [[I, 0, 0], [0, Aᵀ, 0], [0, −Bᵀ, 0]]
//!
//! (the one SciPy's `solve_discrete_are` factors by QZ). If P is the stabilizing solution with
//! gain K (u = K x), the columns of V = [I; P; K] span its right deflating subspace for the n
//! eigenvalues inside the unit circle (those of A + BK): H V = J V (A + BK), by the three
//! block rows of the DARE. Conversely, from any basis V = [V₁; V₂; V₃] of that subspace,
//! P = V₂V₁⁻¹ when V₁ is invertible; when the subspace has dimension n and V₁ is singular no
//! stabilizing solution exists.
//!
//! The iteration needs neither an ordered Schur form nor an inverse: with A₀ = H, B₀ = J and
//! the QR factorization [Bₖ; −Aₖ] = Q [Rₖ; 0], Q = [[Q₁₁, Q₁₂], [Q₂₁, Q₂₂]],
//!
//!   Aₖ₊₁ = Q₁₂ᵀAₖ,  Bₖ₊₁ = Q₂₂ᵀBₖ,
//!
//! so that Bₖ⁻¹Aₖ = (B₀⁻¹A₀)^(2ᵏ) wherever B₀ is invertible: the pencil's eigenvalues are
//! squared at every step, those inside the circle go to 0 and those outside (the infinite ones
//! included) to ∞. (Aₖ + Bₖ)⁻¹Bₖ then converges to the spectral projector onto the inside
//! subspace, whose range is the null space of the limit of Aₖ: V is read off the right
//! singular vectors of Aₖ for its n smallest singular values. Each step is one QR
//! factorization of a (4n + 2m) × (2n + m) matrix, backward stable; convergence is quadratic
//! once the squared eigenvalues separate, at a rate set by the eigenvalues closest to the
//! circle.

use super::problem::Problem;
use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::DMatrix;

/// Relative σ_min(V₁) at or below which V₁ counts as singular (then no stabilizing solution
/// exists, if the subspace is separated).
pub(super) const SINGULAR_V1: f64 = 1e-14;

/// Iteration cap of the SVD (as in `linalg`).
const SVD_MAX_ITER: usize = 10_000;

/// What the pencil iteration produced.
#[derive(Debug, Clone)]
pub(super) struct PencilResult {
    /// P = V₂V₁⁻¹ (symmetrized).
    pub p: DMatrix<f64>,
    /// Divide-and-conquer steps.
    pub steps: usize,
}

/// The stabilizing solution from the pencil's inside deflating subspace, or why not:
/// [`Error::Infeasible`] when the subspace is separated (its n singular values of Aₖ are
/// negligible next to the others) and V₁ is singular, [`Error::Numerical`] otherwise.
/// At most `max_steps` divide-and-conquer steps (an eigenvalue at 1 − 10⁻¹⁰ needs about 40).
pub(super) fn solve(pr: &Problem, max_steps: usize) -> Result<PencilResult> {
    let (n, m) = (pr.a.nrows(), pr.b.ncols());
    let nn = 2 * n + m;
    let mut h = DMatrix::<f64>::zeros(nn, nn);
    let mut j = DMatrix::<f64>::zeros(nn, nn);
    h.view_mut((0, 0), (n, n)).copy_from(&pr.a);
    h.view_mut((0, 2 * n), (n, m)).copy_from(&pr.b);
    h.view_mut((n, 0), (n, n)).copy_from(&(-&pr.q));
    h.view_mut((n, n), (n, n)).fill_with_identity();
    if let Some(cross) = &pr.n {
        h.view_mut((n, 2 * n), (n, m)).copy_from(&(-cross));
        h.view_mut((2 * n, 0), (m, n)).copy_from(&cross.transpose());
    }
    h.view_mut((2 * n, 2 * n), (m, m)).copy_from(&pr.r);
    j.view_mut((0, 0), (n, n)).fill_with_identity();
    j.view_mut((n, n), (n, n)).copy_from(&pr.a.transpose());
    j.view_mut((2 * n, n), (m, n)).copy_from(&(-pr.b.transpose()));
    // Equilibration by powers of two (exact): rows of [H, J] and columns of [H; J] to unit
    // size. Both are changes of basis of the pencil's equations and variables, so the
    // deflating subspace is the same after undoing the column scaling on V.
    let cols = pow2_scales(nn, |c| {
        (0..nn)
            .map(|i| h[(i, c)].abs().max(j[(i, c)].abs()))
            .fold(0.0, f64::max)
    });
    for (c, &scale) in cols.iter().enumerate() {
        h.column_mut(c).scale_mut(scale);
        j.column_mut(c).scale_mut(scale);
    }
    let rows = pow2_scales(nn, |r| {
        (0..nn)
            .map(|k| h[(r, k)].abs().max(j[(r, k)].abs()))
            .fold(0.0, f64::max)
    });
    for (r, &scale) in rows.iter().enumerate() {
        h.row_mut(r).scale_mut(scale);
        j.row_mut(r).scale_mut(scale);
    }
    if !(linalg::all_finite(&h) && linalg::all_finite(&j)) {
        return Err(Error::Numerical("DARE (pencil): non-finite pencil".into()));
    }

    let (mut ak, mut bk) = (h, j);
    let mut r_prev: Option<DMatrix<f64>> = None;
    let mut steps = 0;
    while steps < max_steps {
        let mut stacked = DMatrix::<f64>::zeros(2 * nn, nn);
        stacked.view_mut((0, 0), (nn, nn)).copy_from(&bk);
        stacked.view_mut((nn, 0), (nn, nn)).copy_from(&(-&ak));
        let qr = stacked.qr();
        // Rows nn..2nn of Qᵀ are [Q₁₂ᵀ, Q₂₂ᵀ]: applied to diag(Aₖ, Bₖ) they give Aₖ₊₁, Bₖ₊₁.
        let mut blocks = DMatrix::<f64>::zeros(2 * nn, 2 * nn);
        blocks.view_mut((0, 0), (nn, nn)).copy_from(&ak);
        blocks.view_mut((nn, nn), (nn, nn)).copy_from(&bk);
        qr.q_tr_mul(&mut blocks);
        ak = blocks.view((nn, 0), (nn, nn)).into_owned();
        bk = blocks.view((nn, nn), (nn, nn)).into_owned();
        steps += 1;
        if !(linalg::all_finite(&ak) && linalg::all_finite(&bk)) {
            return Err(Error::Numerical(format!(
                "DARE (pencil): non-finite iterate at step {steps}"
            )));
        }
        // Bai–Demmel–Gu's test: the R factor has settled (its rows up to sign: Householder
        // signs follow the columns).
        let r = qr.r().abs();
        let settled = r_prev
            .as_ref()
            .is_some_and(|rp| (&r - rp).norm() <= 10.0 * linalg::EPS * (nn as f64) * r.norm());
        r_prev = Some(r);
        if settled {
            break;
        }
    }
    // The null space of Aₖ: right singular vectors of its n smallest singular values.
    let svd = nalgebra::SVD::try_new(ak, false, true, linalg::EPS, SVD_MAX_ITER)
        .ok_or_else(|| Error::Numerical("DARE (pencil): SVD iteration did not converge".into()))?;
    let vt = svd
        .v_t
        .ok_or_else(|| Error::Numerical("DARE (pencil): no singular vectors".into()))?;
    let mut order: Vec<usize> = (0..nn).collect();
    order.sort_by(|&x, &y| svd.singular_values[y].total_cmp(&svd.singular_values[x]));
    let sv = |k: usize| svd.singular_values[order[k]];
    // Separation: the n smallest singular values (the inside subspace) against the rest.
    let big = sv(nn - n - 1);
    let small = sv(nn - n);
    let separation = small / big.max(f64::MIN_POSITIVE);
    // NaN (a non-finite SVD) fails too.
    if separation.is_nan() || separation > 1e-8 {
        return Err(Error::Numerical(format!(
            "DARE (pencil): the inside deflating subspace did not separate after {steps} steps (σ ratio {separation:.1e}): an eigenvalue of the pencil is on or near the unit circle"
        )));
    }
    let v = DMatrix::from_fn(nn, n, |i, c| vt[(order[nn - n + c], i)] * cols[i]);
    let v1 = v.view((0, 0), (n, n)).into_owned();
    let v2 = v.view((n, 0), (n, n)).into_owned();
    let s1 = linalg::singular_values(&v1)?;
    let rel = s1.last().copied().unwrap_or(0.0) / s1[0].max(f64::MIN_POSITIVE);
    if rel <= SINGULAR_V1 {
        return Err(Error::Infeasible(format!(
            "no stabilizing DARE solution exists: the extended pencil's deflating subspace for the eigenvalues inside the unit circle has a singular state block V₁ (relative σ_min = {rel:.1e}), so P = V₂V₁⁻¹ does not exist"
        )));
    }
    // P = V₂V₁⁻¹: solve V₁ᵀPᵀ = V₂ᵀ.
    let pt = v1
        .transpose()
        .lu()
        .solve(&v2.transpose())
        .ok_or_else(|| Error::Numerical("DARE (pencil): V₁ is singular".into()))?;
    let p = linalg::symmetrize(&pt.transpose());
    if !linalg::all_finite(&p) {
        return Err(Error::Numerical("DARE (pencil): non-finite solution".into()));
    }
    Ok(PencilResult { p, steps })
}

/// The power of two nearest 1/size(i) (1 for a zero or non-finite size).
fn pow2_scales(len: usize, size: impl Fn(usize) -> f64) -> Vec<f64> {
    (0..len)
        .map(|i| {
            let s = size(i);
            match s > 0.0 && s.is_finite() {
                true => linalg::pow2(1.0 / s),
                false => 1.0,
            }
        })
        .collect()
}
