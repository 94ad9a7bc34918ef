//! Numerical failure recovery for the NGD solve: an exact rescaling of the problem data
//! ([`Scaling`]) and a solver-free fallback gain ([`placement_gain`]). See docs/solver.md.
//!
//! # Scaling is exact
//!
//! Take an invertible T (n×n, state coordinates x = T x̂), an invertible S (m×m, inputs
//! u = S û) and s > 0 (noise level), and set
//!
//! ```text
//! Â = T⁻¹ A T,   B̂ = T⁻¹ B S,   Ŵ = T⁻¹ W T⁻ᵀ / s.
//! ```
//!
//! Then (Ŷ, F̂, Σ̂, M̂) satisfies Theorem 1 for (Â, B̂, Ŵ) exactly when
//!
//! ```text
//! Y = s·T Ŷ Tᵀ,   F = s·S F̂ Tᵀ,   Σ = s·T Σ̂ Tᵀ,   M = s·T M̂ Tᵀ
//! ```
//!
//! satisfies it for (A, B, W), with the same α and λ:
//!
//! - (E): A Y + B F − Y + 2αΣ = s·T (Â Ŷ + B̂ F̂ − Ŷ + 2αΣ̂) Tᵀ, since A T = T Â and
//!   B S = T B̂; one side vanishes exactly when the other does.
//! - Z = Y − 2αΣ = s·T Ẑ Tᵀ and Σ − W = s·T (Σ̂ − Ŵ) Tᵀ, so each of the three LMI blocks
//!   is s·diag(T, T)·(its hatted block)·diag(T, T)ᵀ, a congruence (T invertible, s > 0),
//!   which preserves positive semidefiniteness in both directions.
//! - K = F Y⁻¹ = S F̂ Tᵀ T⁻ᵀ Ŷ⁻¹ T⁻¹ = S K̂ T⁻¹, and A + B K = T (Â + B̂ K̂) T⁻¹: the same
//!   closed-loop spectrum.
//!
//! ngdctl uses diagonal T and S whose entries, like s, are powers of two, so forming the
//! scaled data and mapping the point back only change exponents: no rounding at all
//! (barring overflow, which the plant's entry limit rules out). The certificate is computed
//! afterwards on the original A, B, W from the mapped-back point, like for any other attempt.

use crate::linalg::pow2;
use crate::plant::Plant;
use nalgebra::DMatrix;
use serde::Serialize;

/// A diagonal, power-of-two change of state and input coordinates and noise level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scaling {
    /// Diagonal of T (x = T x̂).
    pub t: Vec<f64>,
    /// Diagonal of S (u = S û).
    pub s_in: Vec<f64>,
    /// Noise scale s (Ŵ = T⁻¹ W T⁻ᵀ / s).
    pub noise: f64,
}

impl Scaling {
    /// Balances the plant: T equilibrates A's off-diagonal row and column norms together with
    /// the noise (Osborne's iteration in powers of two, as LAPACK's dgebal, with the noise
    /// standard deviation √Wᵢᵢ/‖diag W‖∞^½ counted in row i),
    /// S gives B̂ columns of unit norm, and s gives Ŵ unit largest diagonal entry.
    pub fn balance(a: &DMatrix<f64>, b: &DMatrix<f64>, w: &DMatrix<f64>) -> Scaling {
        let (n, m) = (a.nrows(), b.ncols());
        let w_max = (0..n).map(|i| w[(i, i)]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
        let noise_rows: Vec<f64> = (0..n).map(|i| (w[(i, i)] / w_max).max(0.0)).collect();
        let t = crate::linalg::osborne(a, &noise_rows);
        let s_in = (0..m)
            .map(|j| pow2(1.0 / (0..n).map(|i| (b[(i, j)] / t[i]).powi(2)).sum::<f64>().sqrt()))
            .collect();
        let noise = pow2((0..n).map(|i| w[(i, i)] / (t[i] * t[i])).fold(0.0, f64::max));
        Scaling { t, s_in, noise }
    }

    /// Whether this scaling changes nothing (then a scaled attempt would repeat an unscaled one).
    pub fn is_identity(&self) -> bool {
        self.noise == 1.0 && self.t.iter().chain(&self.s_in).all(|&x| x == 1.0)
    }

    /// (Â, B̂, Ŵ) = (T⁻¹ A T, T⁻¹ B S, T⁻¹ W T⁻ᵀ / s).
    pub fn apply(
        &self,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        w: &DMatrix<f64>,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let t = &self.t;
        let ah = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] / t[i] * t[j]);
        let bh = DMatrix::from_fn(b.nrows(), b.ncols(), |i, j| b[(i, j)] / t[i] * self.s_in[j]);
        let wh = DMatrix::from_fn(w.nrows(), w.ncols(), |i, j| w[(i, j)] / t[i] / t[j] / self.noise);
        (ah, bh, wh)
    }

    /// A gain for the original coordinates in the scaled ones: K̂ = S⁻¹ K T.
    pub fn gain_to_scaled(&self, k: &DMatrix<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] / self.s_in[i] * self.t[j])
    }

    /// A gain of the scaled coordinates in the original ones: K = S K̂ T⁻¹.
    pub fn gain_from_scaled(&self, k: &DMatrix<f64>) -> DMatrix<f64> {
        DMatrix::from_fn(k.nrows(), k.ncols(), |i, j| k[(i, j)] * self.s_in[i] / self.t[j])
    }

    /// The plant in the scaled coordinates (same names and metadata).
    pub fn plant(&self, p: &Plant) -> Plant {
        let (a, b, w) = self.apply(&p.a, &p.b, &p.w);
        Plant { a, b, w, ..p.clone() }
    }

    /// Maps a point of the scaled problem back: (s·TŶTᵀ, s·SF̂Tᵀ, s·TΣ̂Tᵀ, s·TM̂Tᵀ).
    pub fn unscale(
        &self,
        y: &DMatrix<f64>,
        f: &DMatrix<f64>,
        sigma: &DMatrix<f64>,
        m: &DMatrix<f64>,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let (t, s) = (&self.t, self.noise);
        let sym = |x: &DMatrix<f64>| DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * t[i] * t[j] * s);
        let fb = DMatrix::from_fn(f.nrows(), f.ncols(), |i, j| f[(i, j)] * self.s_in[i] * t[j] * s);
        (sym(y), fb, sym(sigma), sym(m))
    }
}

/// The pole sets tried in turn by the constructive step, with their attempt labels: n poles
/// evenly spaced on [−r, r] or at the Chebyshev points r·cos((2i+1)π/(2n)), r = c·√λ. Which
/// one gives the best conditioned eigenvector matrix (and so a point the certificate
/// accepts) depends on the plant.
pub const PLACEMENTS: [(&str, bool, f64); 4] = [
    (
        "constructive (poles at Chebyshev points of [-0.99, 0.99] sqrt(lambda), no solver)",
        true,
        0.99,
    ),
    (
        "constructive (poles evenly on [-0.99, 0.99] sqrt(lambda), no solver)",
        false,
        0.99,
    ),
    (
        "constructive (poles at Chebyshev points of [-0.9, 0.9] sqrt(lambda), no solver)",
        true,
        0.9,
    ),
    (
        "constructive (poles evenly on [-0.9, 0.9] sqrt(lambda), no solver)",
        false,
        0.9,
    ),
];

/// The n poles of a [`PLACEMENTS`] entry.
pub fn placement_poles(n: usize, lambda: f64, chebyshev: bool, c: f64) -> Vec<f64> {
    let r = c * lambda.sqrt();
    (0..n)
        .map(|i| match (n, chebyshev) {
            (1, _) => 0.0,
            (_, true) => r * ((2 * i + 1) as f64 * std::f64::consts::PI / (2 * n) as f64).cos(),
            (_, false) => -r + 2.0 * r * i as f64 / (n - 1) as f64,
        })
        .collect()
}

/// A gain with the given real, distinct closed-loop poles (inside √λ), for the solver-free
/// fallback (docs/theory.md (c) then builds a feasible point from it). The eigenvector for
/// μᵢ is vᵢ = (μᵢI − A)⁻¹ B gᵢ with input direction gᵢ = e_(i mod m), and K solves
/// K vᵢ = gᵢ, so (A + BK) vᵢ = μᵢ vᵢ. None when some μᵢI − A or V is singular (e.g. an
/// uncontrollable mode, which no gain moves).
pub fn placement_gain(plant: &Plant, poles: &[f64]) -> Option<DMatrix<f64>> {
    let (n, m) = (plant.n(), plant.m());
    let mut v = DMatrix::zeros(n, n);
    let mut g = DMatrix::zeros(m, n);
    for (i, &mu) in poles.iter().enumerate() {
        let x = (DMatrix::identity(n, n) * mu - &plant.a)
            .lu()
            .solve(&plant.b.column(i % m).into_owned())?;
        let norm = x.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        v.set_column(i, &(x / norm));
        g[(i % m, i)] = 1.0 / norm;
    }
    let k = v.transpose().lu().solve(&g.transpose())?.transpose();
    crate::linalg::all_finite(&k).then_some(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_undoes_a_power_of_two_change_of_units() {
        let a0 = DMatrix::from_row_slice(3, 3, &[0.9, 0.3, -0.2, 0.1, 1.1, 0.4, -0.3, 0.2, 0.7]);
        let b0 = DMatrix::from_row_slice(3, 1, &[1.0, 0.5, -0.7]);
        let d = [1.0, 1024.0, 1.0 / 4096.0];
        let a = DMatrix::from_fn(3, 3, |i, j| a0[(i, j)] * d[i] / d[j]);
        let b = DMatrix::from_fn(3, 1, |i, j| b0[(i, j)] * d[i]);
        let w = DMatrix::from_fn(3, 3, |i, j| if i == j { d[i] * d[i] } else { 0.0 });
        let sc = Scaling::balance(&a, &b, &w);
        let (ah, _, wh) = sc.apply(&a, &b, &w);
        // The balanced A has entries within a factor 4 of the well-scaled A0's magnitudes.
        let spread = |x: &DMatrix<f64>| {
            let v: Vec<f64> = x.iter().filter(|v| **v != 0.0).map(|v| v.abs()).collect();
            v.iter().cloned().fold(0.0, f64::max) / v.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        assert!(spread(&a) > 1e6);
        assert!(spread(&ah) < 4.0 * spread(&a0), "{ah}");
        assert!(wh.diagonal().iter().all(|&x| (0.25..=4.0).contains(&x)), "{wh}");
    }

    #[test]
    fn scaling_and_unscaling_are_exact() {
        let a = DMatrix::from_row_slice(2, 2, &[1e3, 0.3, -7e-3, 0.9]);
        let b = DMatrix::from_row_slice(2, 2, &[5e2, 1.0, 3.0, 1e-2]);
        let w = DMatrix::from_row_slice(2, 2, &[1e4, 2.0, 2.0, 1e-3]);
        let sc = Scaling::balance(&a, &b, &w);
        assert!(!sc.is_identity());
        assert!(sc
            .t
            .iter()
            .chain(&sc.s_in)
            .chain(&[sc.noise])
            .all(|x| x.log2().fract() == 0.0));
        let (ah, bh, wh) = sc.apply(&a, &b, &w);
        let y = DMatrix::from_row_slice(2, 2, &[2.0, 0.1, 0.1, 3.0]);
        let f = DMatrix::from_row_slice(2, 2, &[0.3, -1.0, 2.0, 0.7]);
        let (y0, f0, s0, m0) = sc.unscale(&y, &f, &y, &y);
        // A Y + B F − Y = s·T (Â Ŷ + B̂ F̂ − Ŷ) Tᵀ, bit for bit up to the rounding of the products.
        let lhs = &a * &y0 + &b * &f0 - &y0;
        let (rhs, _, _, _) = sc.unscale(&(&ah * &y + &bh * &f - &y), &f, &y, &y);
        assert!((&lhs - &rhs).amax() <= 1e-12 * lhs.amax(), "{lhs} {rhs}");
        let (w_back, _, _, _) = sc.unscale(&wh, &f, &y, &y);
        assert_eq!(w_back, w);
        assert_eq!(s0, y0);
        assert_eq!(m0, y0);
        assert!(Scaling {
            t: vec![1.0; 2],
            s_in: vec![1.0; 2],
            noise: 1.0
        }
        .is_identity());
    }
}
