//! A gain over an uncertain plant (docs/theory.md (g)): the closed loops at the corners of
//! the parameter box, a common quadratic Lyapunov certificate of contraction over the whole
//! set where one exists, and seeded samples of the set.
//!
//! *Certificate.* For A_cl(δ) = A(δ) + B(δ)K, affine in δ, Y ≻ 0 with
//! [[λY, A_v Y], [Y A_vᵀ, Y]] ⪰ 0 at every corner v is an LMI affine in A_v, so it holds at
//! every convex combination, i.e. at every δ in the box: A_cl(δ) Y A_cl(δ)ᵀ ⪯ λY, hence
//! ρ(A_cl(δ)) ≤ √λ for the whole set. The blocks are judged for the written Y as every
//! certificate is (`ngd::certificate::scaled_psd`, the stated rounding bound).
//!
//! *Samples.* Sample i draws u ∈ [0, 1)^k from ChaCha8 seeded with `seed` on stream i, so
//! it depends on (seed, i) only: any split of 0..N into shards gives the same samples.

use crate::error::{Error, Result};
use crate::ngd::certificate::{scaled_psd, DEFAULT_PSD_ROUNDING};
use crate::uncertainty::Uncertainty;
use crate::{linalg, sim};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The SDP asks for contraction at λ(1 − MARGIN), so that a point on its boundary still
/// certifies at λ for the written numbers.
pub const MARGIN: f64 = 1e-6;

/// A common quadratic Lyapunov function of the corner closed loops at λ, certified.
#[derive(Debug, Clone)]
pub struct CommonLyapunov {
    /// The λ proven: ρ(A_cl(δ)) ≤ √λ for every δ in the box.
    pub lambda: f64,
    /// Y (n×n, positive definite).
    pub y: DMatrix<f64>,
    /// Per corner, the smallest eigenvalue of the scaled block [[λY, A_v Y], [Y A_vᵀ, Y]].
    pub min_eig: Vec<f64>,
    /// Per corner, its rounding bound τ; certified when every min_eig ≥ τ.
    pub rounding: Vec<f64>,
}

/// Upper-triangle index of Y_ij (either order) among n(n+1)/2 variables, by columns.
fn y_index(i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    j * (j + 1) / 2 + i
}

/// Clarabel's rows of the PSD cone of the d×d symmetric affine matrix entry(r, c) =
/// (terms, constant): s = svec(entry) = b − A x (upper triangle by columns, √2 off the
/// diagonal).
fn push_psd(
    rows: &mut (Vec<usize>, Vec<usize>, Vec<f64>, Vec<f64>),
    d: usize,
    entry: impl Fn(usize, usize) -> (Vec<(usize, f64)>, f64),
) {
    for c in 0..d {
        for r in 0..=c {
            let scale = if r == c { 1.0 } else { std::f64::consts::SQRT_2 };
            let (terms, constant) = entry(r, c);
            let row = rows.3.len();
            for (col, v) in terms {
                rows.0.push(row);
                rows.1.push(col);
                rows.2.push(-v * scale);
            }
            rows.3.push(constant * scale);
        }
    }
}

/// Y ⪰ I with [[λY, A_v Y], [Y A_vᵀ, Y]] ⪰ 0 at every corner, minimising tr Y, solved by
/// Clarabel; None when it returns no point. Y ⪰ I only fixes the scale (the conditions
/// are homogeneous in Y).
fn solve_common(corners: &[DMatrix<f64>], lambda: f64) -> Option<DMatrix<f64>> {
    let n = corners.first()?.nrows();
    let nv = n * (n + 1) / 2;
    let mut rows = (vec![], vec![], vec![], vec![]);
    let mut cones = Vec::new();
    let y = |i: usize, j: usize| (vec![(y_index(i, j), 1.0)], 0.0);
    push_psd(&mut rows, n, |r, c| {
        (vec![(y_index(r, c), 1.0)], if r == c { -1.0 } else { 0.0 })
    });
    cones.push(SupportedConeT::PSDTriangleConeT(n));
    for a in corners {
        // (A Y)_rc = Σ_k A_rk Y_kc.
        let ay = |r: usize, c: usize| ((0..n).map(|k| (y_index(k, c), a[(r, k)])).collect(), 0.0);
        push_psd(&mut rows, 2 * n, |r, c| match (r < n, c < n) {
            (true, true) => (vec![(y_index(r, c), lambda)], 0.0),
            (true, false) => ay(r, c - n),
            (false, true) => ay(c, r - n),
            (false, false) => y(r - n, c - n),
        });
        cones.push(SupportedConeT::PSDTriangleConeT(2 * n));
    }
    let q: Vec<f64> = (0..nv)
        .map(|l| if (0..n).any(|i| y_index(i, i) == l) { 1.0 } else { 0.0 })
        .collect();
    let a = CscMatrix::new_from_triplets(rows.3.len(), nv, rows.0, rows.1, rows.2);
    let settings = DefaultSettings {
        verbose: false,
        max_threads: 1,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&CscMatrix::zeros((nv, nv)), &q, &a, &rows.3, &cones, settings).ok()?;
    solver.solve();
    let ok = matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    );
    let x = &solver.solution.x;
    ok.then(|| DMatrix::from_fn(n, n, |i, j| x[y_index(i, j)]))
}

/// The certificate at λ for the given Y: every corner's scaled block above its rounding bound
/// and Y positive definite (scaled). None when some check fails.
fn certify(corners: &[DMatrix<f64>], lambda: f64, y: DMatrix<f64>) -> Result<Option<CommonLyapunov>> {
    let n = y.nrows();
    let y = linalg::symmetrize(&y);
    let (y_abs, nf) = (y.abs(), n as f64);
    let (y_eig, y_tau) = scaled_psd(&y, &y_abs, DEFAULT_PSD_ROUNDING)?;
    if y_eig < y_tau {
        return Ok(None);
    }
    let (mut min_eig, mut rounding) = (Vec::new(), Vec::new());
    for a in corners {
        let ay = a * &y;
        let block = linalg::block2(&(&y * lambda), &ay, &ay.transpose(), &y);
        let ay_mag = a.abs() * &y_abs * nf;
        let mag = linalg::block2(&(&y_abs * lambda), &ay_mag, &ay_mag.transpose(), &y_abs);
        let (e, tau) = scaled_psd(&block, &mag, DEFAULT_PSD_ROUNDING)?;
        min_eig.push(e);
        rounding.push(tau);
    }
    let ok = min_eig.iter().zip(&rounding).all(|(e, t)| e >= t);
    Ok(ok.then_some(CommonLyapunov {
        lambda,
        y,
        min_eig,
        rounding,
    }))
}

/// The certified common Lyapunov function of the corner closed loops at λ, None when none
/// is found (not a proof that none exists).
pub fn common_lyapunov(corners: &[DMatrix<f64>], lambda: f64) -> Result<Option<CommonLyapunov>> {
    match solve_common(corners, lambda * (1.0 - MARGIN)) {
        Some(y) => certify(corners, lambda, y),
        None => Ok(None),
    }
}

/// Bisection steps of [`smallest_common_lambda`] (the bracket (ρ_max², 1] shrinks 2^-30).
pub const BISECTION_STEPS: usize = 30;

/// The smallest λ ∈ (max_v ρ(A_v)², 1) at which a common certificate is found, by bisection
/// (the condition is monotone in λ: a Y for λ serves every larger λ); None when none is
/// found at λ = 1 − 1e-9.
pub fn smallest_common_lambda(corners: &[DMatrix<f64>]) -> Result<Option<CommonLyapunov>> {
    let rho2 = corners
        .iter()
        .map(|a| linalg::spectral_radius(a).map(|r| r * r))
        .collect::<Result<Vec<_>>>()?;
    let mut lo = rho2.iter().copied().fold(0.0, f64::max);
    let mut hi = 1.0 - 1e-9;
    if lo >= hi {
        return Ok(None);
    }
    let Some(mut best) = common_lyapunov(corners, hi)? else {
        return Ok(None);
    };
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        match common_lyapunov(corners, mid)? {
            Some(c) => (best, hi) = (c, mid),
            None => lo = mid,
        }
    }
    Ok(Some(best))
}

/// What a gain does over a plant's uncertainty box (docs/theory.md (g)): the smallest λ at
/// which a common quadratic Lyapunov function of the corner loops is certified
/// ([`smallest_common_lambda`]), the corners' spectral radii, and the peak |u| of the
/// noise-free response from the first x0 at the nominal plant and at every corner.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OverSet {
    /// The smallest λ certified on the whole box (ρ(A(δ)+B(δ)K) ≤ √λ for every δ); None
    /// when no common certificate is found below 1.
    pub certified_lambda: Option<f64>,
    /// max over the corners of ρ(A_v + B_vK).
    pub worst_corner_rho: f64,
    /// The corner with [`OverSet::worst_corner_rho`] (its index, bit i: parameter i at hi).
    pub worst_rho_corner: usize,
    /// max_k ‖u[k]‖_∞ from x0 at the nominal plant over the horizon.
    pub peak_u_nominal: f64,
    /// The largest such peak over the corners.
    pub peak_u_worst_corner: f64,
    /// The corner with [`OverSet::peak_u_worst_corner`].
    pub worst_peak_corner: usize,
}

/// [`OverSet`] of the gain `k` (u = K x) over the plant's box, responses over `steps` steps.
pub fn over_set(plant: &crate::plant::Plant, unc: &Uncertainty, k: &DMatrix<f64>, steps: usize) -> Result<OverSet> {
    let x0 = &plant.x0[0];
    let corners = unc.corner_plants(&plant.a, &plant.b);
    let loops: Vec<DMatrix<f64>> = corners.iter().map(|c| &c.a + &c.b * k).collect();
    let certified_lambda = smallest_common_lambda(&loops)?.map(|c| c.lambda);
    let peak = |a: &DMatrix<f64>, b: &DMatrix<f64>| sim::simulate(a, b, k, x0, steps, 1.0).inputs.amax();
    let (mut worst_rho, mut worst_rho_corner, mut worst_peak, mut worst_peak_corner) = (0.0, 0, 0.0, 0);
    for (c, l) in corners.iter().zip(&loops) {
        let rho = linalg::spectral_radius(l)?;
        if rho > worst_rho {
            (worst_rho, worst_rho_corner) = (rho, c.index);
        }
        let p = peak(&c.a, &c.b);
        if p > worst_peak || p.is_nan() {
            (worst_peak, worst_peak_corner) = (p, c.index);
        }
    }
    Ok(OverSet {
        certified_lambda,
        worst_corner_rho: worst_rho,
        worst_rho_corner,
        peak_u_nominal: peak(&plant.a, &plant.b),
        peak_u_worst_corner: worst_peak,
        worst_peak_corner,
    })
}

/// One sampled plant and what the gain does there.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Its index i (it depends on (seed, i) only).
    pub index: u64,
    /// δ.
    pub delta: Vec<f64>,
    /// ρ(A(δ) + B(δ)K).
    pub rho: f64,
    /// max_k ‖u[k]‖_∞ of the noise-free response from the first x0 over the horizon.
    pub peak_u: f64,
}

/// δ of sample `index`: u ~ U[0, 1)^k from ChaCha8 seeded with `seed`, stream `index`.
pub fn sample_delta(unc: &Uncertainty, seed: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let u: Vec<f64> = unc.parameters.iter().map(|_| rng.gen::<f64>()).collect();
    unc.at_unit(&u)
}

/// What the gain `k` does at δ: ρ of the closed loop and the peak input from `x0` over
/// `steps` steps.
pub fn evaluate(
    unc: &Uncertainty,
    (a, b, k): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    x0: &DVector<f64>,
    steps: usize,
    index: u64,
    delta: Vec<f64>,
) -> Result<Sample> {
    let (ad, bd) = unc.plant_at(a, b, &delta);
    let rho = linalg::spectral_radius(&(&ad + &bd * k))?;
    let tr = sim::simulate(&ad, &bd, k, x0, steps, 1.0);
    let peak_u = tr.inputs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !peak_u.is_finite() && rho < 1.0 {
        return Err(Error::Numerical(format!(
            "sample {index}: non-finite response of a stable loop"
        )));
    }
    Ok(Sample {
        index,
        delta,
        rho,
        peak_u,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scalar loops a_v: the smallest common λ is max a_v² (Y = 1 serves).
    #[test]
    fn scalar_corners_give_the_largest_square() {
        let corners = [DMatrix::from_element(1, 1, 0.4), DMatrix::from_element(1, 1, -0.6)];
        let c = smallest_common_lambda(&corners).unwrap().unwrap();
        assert!((c.lambda - 0.36).abs() < 1e-6, "{}", c.lambda);
        assert!(common_lyapunov(&corners, 0.3).unwrap().is_none());
    }

    /// Two stable loops with no common quadratic Lyapunov function: each is nilpotent
    /// (ρ = 0), but their average [[0, 5], [5, 0]]/2 has ρ = 2.5, so no Y works for λ < 1
    /// and none is reported (rather than a false certificate).
    #[test]
    fn no_common_certificate_when_the_hull_is_unstable() {
        let a1 = DMatrix::from_row_slice(2, 2, &[0.0, 5.0, 0.0, 0.0]);
        let a2 = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 5.0, 0.0]);
        assert!(smallest_common_lambda(&[a1, a2]).unwrap().is_none());
    }

    #[test]
    fn samples_depend_on_seed_and_index_only() {
        let unc = Uncertainty {
            parameters: vec![crate::uncertainty::Parameter {
                name: "p".into(),
                lo: -1.0,
                hi: 2.0,
                a: DMatrix::from_element(1, 1, 1.0),
                b: DMatrix::zeros(1, 1),
            }],
        };
        let d = sample_delta(&unc, 5, 7);
        assert_eq!(d, sample_delta(&unc, 5, 7));
        assert_ne!(d, sample_delta(&unc, 5, 8));
        assert_ne!(d, sample_delta(&unc, 6, 7));
        assert!((-1.0..2.0).contains(&d[0]));
    }
}
