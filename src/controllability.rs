//! What `ngdctl plant check` reports about a validated plant: the stability class of each
//! open-loop mode, the rank and conditioning of the controllability matrix
//! C = [B, AB, …, A^{n−1}B], the PBH margin of every mode, and the spectrum of the noise
//! covariance. Computed here once; the report and the text only describe it.

use crate::error::Result;
use crate::linalg::{self, PbhMode};
use crate::plant::{self, Plant, UNIT_CIRCLE_TOL};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// Where an open-loop eigenvalue z lies relative to the unit circle, with the tolerance
/// [`UNIT_CIRCLE_TOL`] that also decides which modes the PBH stabilizability test requires.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeClass {
    /// |z| > 1 + tol: the mode grows.
    Unstable,
    /// 1 − tol ≤ |z| ≤ 1 + tol: on the unit circle.
    Marginal,
    /// |z| < 1 − tol: the mode decays.
    Stable,
}

impl ModeClass {
    /// The class of eigenvalue `z`.
    pub fn of(z: Complex<f64>) -> Self {
        let r = z.norm();
        if r > 1.0 + UNIT_CIRCLE_TOL {
            ModeClass::Unstable
        } else if r >= 1.0 - UNIT_CIRCLE_TOL {
            ModeClass::Marginal
        } else {
            ModeClass::Stable
        }
    }

    /// The lowercase name used in reports (`unstable`, `marginal`, `stable`).
    pub fn name(self) -> &'static str {
        match self {
            ModeClass::Unstable => "unstable",
            ModeClass::Marginal => "marginal",
            ModeClass::Stable => "stable",
        }
    }
}

/// Rank and conditioning of C = [B, AB, …, A^{n−1}B] and the PBH test of every mode.
#[derive(Debug, Clone)]
pub struct Controllability {
    /// Singular values of C, descending; `None` when forming C overflows.
    pub singular_values: Option<Vec<f64>>,
    /// Numerical rank: σᵢ > max(n, nm)·ε·σ₁ (numpy's matrix_rank rule).
    pub rank: Option<usize>,
    /// σ₁/σₙ (∞ when rank < n).
    pub condition: Option<f64>,
    /// Modes of A with their PBH margin σ_min([A − λI, B]) / max(1, ‖[A B]‖₂).
    pub modes: Vec<PbhMode>,
    /// Modes at or below the PBH tolerance ([`plant::uncontrollable_modes`]).
    pub uncontrollable: Vec<PbhMode>,
}

/// C = [B, AB, …, A^{n−1}B] (n × nm).
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, m) = b.shape();
    let mut c = DMatrix::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        c.view_mut((0, k * m), (n, m)).copy_from(&block);
        block = a * &block;
    }
    c
}

impl Controllability {
    /// The controllability analysis of (A, B).
    pub fn of(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Self> {
        let (n, m) = b.shape();
        let c = controllability_matrix(a, b);
        let singular_values = if linalg::all_finite(&c) {
            Some(linalg::singular_values(&c)?)
        } else {
            None
        };
        let rank = singular_values.as_ref().map(|s| {
            let tol = (n.max(n * m) as f64) * linalg::EPS * s.first().copied().unwrap_or(0.0);
            s.iter().filter(|&&x| x > tol).count()
        });
        let condition = singular_values.as_ref().map(|s| match (s.first(), s.get(n - 1)) {
            (Some(&hi), Some(&lo)) if lo > 0.0 && rank == Some(n) => hi / lo,
            _ => f64::INFINITY,
        });
        Ok(Controllability {
            singular_values,
            rank,
            condition,
            modes: linalg::pbh_modes(a, b)?,
            uncontrollable: plant::uncontrollable_modes(a, b)?,
        })
    }
}

/// Smallest and largest eigenvalue of a symmetric matrix and their ratio (∞ when the
/// smallest is not positive).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectrumRange {
    /// λ_min.
    pub min: f64,
    /// λ_max.
    pub max: f64,
    /// λ_max / λ_min, or ∞.
    pub condition: f64,
}

impl SpectrumRange {
    /// The range of the symmetric matrix `w`.
    pub fn of(w: &DMatrix<f64>) -> Result<Self> {
        let ev = linalg::sym_eigenvalues(w)?;
        let (min, max) = (ev[0], ev[ev.len() - 1]);
        let condition = if min > 0.0 { max / min } else { f64::INFINITY };
        Ok(SpectrumRange { min, max, condition })
    }
}

/// Condition numbers above this make the rank of C (or W's inverse) meaningless in double
/// precision: `plant check` warns.
pub const ILL_CONDITIONED: f64 = 1e12;

/// Everything `plant check` reports about a plant, computed once for both output formats.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Eigenvalues of A (the discrete-time matrix every result uses).
    pub eigenvalues: Vec<Complex<f64>>,
    /// Eigenvalues s of the continuous-time Ac (1/s) for a continuous-time file.
    pub continuous_eigenvalues: Option<Vec<Complex<f64>>>,
    /// Controllability of (A, B).
    pub controllability: Controllability,
    /// Spectrum of the per-step noise covariance W.
    pub noise: SpectrumRange,
    /// Spectrum of the noise intensity Wc (per second) for a continuous-time file.
    pub intensity: Option<SpectrumRange>,
    /// The plant's warnings followed by the analysis' own (overflow, ill-conditioning).
    pub warnings: Vec<String>,
}

impl Analysis {
    /// Analyses a validated plant.
    pub fn of(plant: &Plant) -> Result<Self> {
        let eigenvalues = linalg::eigenvalues(&plant.a)?;
        let disc = plant.discretisation.as_ref();
        let continuous_eigenvalues = disc.map(|d| linalg::eigenvalues(&d.ac)).transpose()?;
        let controllability = Controllability::of(&plant.a, &plant.b)?;
        let noise = SpectrumRange::of(&plant.w)?;
        let intensity = disc.map(|d| SpectrumRange::of(&d.wc)).transpose()?;
        let mut warnings = plant.warnings.clone();
        warnings.extend(conditioning_warnings(plant, &controllability, noise));
        Ok(Analysis {
            eigenvalues,
            continuous_eigenvalues,
            controllability,
            noise,
            intensity,
            warnings,
        })
    }

    /// Number of open-loop modes of the given class.
    pub fn count(&self, class: ModeClass) -> usize {
        self.eigenvalues.iter().filter(|z| ModeClass::of(**z) == class).count()
    }

    /// ρ(A).
    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max)
    }
}

/// Warnings about a controllability matrix that overflows or cannot be trusted, and about
/// an ill-conditioned W.
fn conditioning_warnings(plant: &Plant, c: &Controllability, noise: SpectrumRange) -> Vec<String> {
    let n = plant.n();
    let origin = &plant.origin;
    let mut warnings = Vec::new();
    match (c.rank, c.condition) {
        (None, _) => warnings.push(format!(
            "{origin}: the controllability matrix [B, AB, …, A^{}B] overflows double precision; the PBH test still decides stabilizability",
            n - 1
        )),
        (Some(r), _) if r < n && c.uncontrollable.is_empty() => warnings.push(format!(
            "{origin}: the controllability matrix has numerical rank {r} < {n}, but every mode passes the PBH test: C is too ill-conditioned to be trusted"
        )),
        (_, Some(k)) if k.is_finite() && k > ILL_CONDITIONED => warnings.push(format!(
            "{origin}: the controllability matrix is ill-conditioned (condition number {k:.2e}); weakly controllable directions need large gains"
        )),
        _ => {}
    }
    if noise.condition > ILL_CONDITIONED {
        warnings.push(format!(
            "{origin}: W is ill-conditioned (condition number {:.2e})",
            noise.condition
        ));
    }
    warnings
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn controllability_of_a_double_integrator() {
        // A = [[1, T], [0, 1]], B = [T²/2, T]: C = [[T²/2, 3T²/2], [T, T]], rank 2.
        let t = 0.1;
        let a = DMatrix::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[t * t / 2.0, t]);
        let c = controllability_matrix(&a, &b);
        assert_eq!(c, DMatrix::from_row_slice(2, 2, &[t * t / 2.0, 1.5 * t * t, t, t]));
        let r = Controllability::of(&a, &b).unwrap();
        assert_eq!(r.rank, Some(2));
        // σ₁/σ₂ of C by the closed form for a 2x2: σ₁σ₂ = |det C|, σ₁² + σ₂² = ‖C‖_F².
        let det = (c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)]).abs();
        let f2 = c.norm_squared();
        let s1 = ((f2 + (f2 * f2 - 4.0 * det * det).sqrt()) / 2.0).sqrt();
        let cond = s1 * s1 / det;
        assert!(
            (r.condition.unwrap() - cond).abs() <= 1e-10 * cond,
            "{:?} vs {cond}",
            r.condition
        );
        // An uncontrollable pair: rank 1, condition ∞.
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let r = Controllability::of(&a, &b).unwrap();
        assert_eq!(r.rank, Some(1));
        assert_eq!(r.condition, Some(f64::INFINITY));
        assert_eq!(r.uncontrollable.len(), 2);
    }

    #[test]
    fn mode_classes() {
        assert_eq!(ModeClass::of(Complex::new(1.2, 0.0)), ModeClass::Unstable);
        assert_eq!(ModeClass::of(Complex::new(0.0, 1.0)), ModeClass::Marginal);
        assert_eq!(ModeClass::of(Complex::new(1.0 + 1e-12, 0.0)), ModeClass::Marginal);
        assert_eq!(ModeClass::of(Complex::new(0.5, 0.5)), ModeClass::Stable);
        assert_eq!(ModeClass::Marginal.name(), "marginal");
    }

    #[test]
    fn spectrum_range_of_a_diagonal_and_a_singular_matrix() {
        let w = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![4.0, 1e-3, 2.0]));
        let s = SpectrumRange::of(&w).unwrap();
        assert_eq!((s.min, s.max), (1e-3, 4.0));
        assert!((s.condition - 4e3).abs() < 1e-9);
        let z = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!(SpectrumRange::of(&z).unwrap().condition, f64::INFINITY);
    }
}
