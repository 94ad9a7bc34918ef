//! One DARE instance (A, B, Q, R, N) and the maps every solver shares: the gain, the
//! Riccati map and its residual, the change of state units and the change of input
//! variables that removes N.

use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::DMatrix;

/// The DARE of the cost Σ xᵀQx + 2xᵀNu + uᵀRu for x[k+1] = A x[k] + B u[k]:
///
/// P = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ),
///
/// with N = 0 when `n` is `None` (then no product with N is formed).
#[derive(Debug, Clone)]
pub(crate) struct Problem {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub n: Option<DMatrix<f64>>,
}

impl Problem {
    /// K(P) = −(R + BᵀPB)⁻¹(BᵀPA + Nᵀ), the gain of u = K x (Cholesky solve, LU fallback).
    /// An error when R + BᵀPB is singular.
    pub fn gain(&self, p: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let s = linalg::symmetrize(&(&self.r + self.b.transpose() * p * &self.b));
        let mut rhs = self.b.transpose() * p * &self.a;
        if let Some(n) = &self.n {
            rhs += n.transpose();
        }
        let x = match s.clone().cholesky() {
            Some(c) => c.solve(&rhs),
            None => s
                .lu()
                .solve(&rhs)
                .ok_or_else(|| Error::Numerical("R + BᵀPB is singular".into()))?,
        };
        Ok(-x)
    }

    /// F(P) = Q + AᵀPA + (BᵀPA + Nᵀ)ᵀK(P), which equals the right-hand side of the DARE.
    pub fn map(&self, p: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let k = self.gain(p)?;
        let pa = p * &self.a;
        let mut cross = self.b.transpose() * &pa;
        if let Some(n) = &self.n {
            cross += n.transpose();
        }
        Ok(&self.q + self.a.transpose() * &pa + cross.transpose() * k)
    }

    /// Relative residual ‖F(P) − P‖_F / max(‖P‖_F, f64::MIN_POSITIVE) (+∞ if not finite).
    pub fn residual(&self, p: &DMatrix<f64>) -> Result<f64> {
        Ok(relative_residual(&self.map(p)?, p))
    }

    /// The stage weight of the policy u = K x: Q + NK + KᵀNᵀ + KᵀRK (symmetrized).
    pub fn stage_weight(&self, k: &DMatrix<f64>) -> DMatrix<f64> {
        let mut w = &self.q + k.transpose() * &self.r * k;
        if let Some(n) = &self.n {
            let nk = n * k;
            w += &nk + nk.transpose();
        }
        linalg::symmetrize(&w)
    }

    /// Whether the gain of P stabilizes: ρ(A + B K(P)) < 1.
    pub fn stabilizes(&self, p: &DMatrix<f64>) -> bool {
        self.gain(p)
            .and_then(|k| linalg::spectral_radius(&(&self.a + &self.b * k)))
            .is_ok_and(|rho| rho < 1.0)
    }

    /// The same problem in the state units x = T x̂, T = diag(t): Â = T⁻¹AT, B̂ = T⁻¹B,
    /// Q̂ = TQT, N̂ = TN; its solution is P̂ = TPT (see [`unscale`]). With powers of two for
    /// t every product is exact.
    pub fn scaled(&self, t: &[f64]) -> Problem {
        Problem {
            a: scale(&self.a, |i, j| t[j] / t[i]),
            b: scale(&self.b, |i, _| 1.0 / t[i]),
            q: scale(&self.q, |i, j| t[i] * t[j]),
            r: self.r.clone(),
            n: self.n.as_ref().map(|n| scale(n, |i, _| t[i])),
        }
    }

    /// The problem without N, for R ≻ 0: u = v − R⁻¹Nᵀx gives A − BR⁻¹Nᵀ, Q − NR⁻¹Nᵀ and
    /// the same P; a gain K̃ of the new problem is K̃ − R⁻¹Nᵀ here. Returns the new problem
    /// and R⁻¹Nᵀ (`None` when N is absent). An error when R has no Cholesky factor.
    pub fn without_cross(&self) -> Result<(Problem, Option<DMatrix<f64>>)> {
        let Some(n) = &self.n else {
            return Ok((self.clone(), None));
        };
        let chol = self
            .r
            .clone()
            .cholesky()
            .ok_or_else(|| Error::Numerical("R is not positive definite".into()))?;
        let rinv_nt = chol.solve(&n.transpose());
        let p = Problem {
            a: &self.a - &self.b * &rinv_nt,
            b: self.b.clone(),
            q: linalg::symmetrize(&(&self.q - n * &rinv_nt)),
            r: self.r.clone(),
            n: None,
        };
        Ok((p, Some(rinv_nt)))
    }

    /// The joint weight [[Q, N], [Nᵀ, R]].
    pub fn joint_weight(&self) -> DMatrix<f64> {
        let (nx, m) = (self.q.nrows(), self.r.nrows());
        let zero = DMatrix::zeros(nx, m);
        let n = self.n.as_ref().unwrap_or(&zero);
        linalg::block2(&self.q, n, &n.transpose(), &self.r)
    }
}

/// P = T⁻¹P̂T⁻¹ from the solution P̂ of [`Problem::scaled`].
pub(crate) fn unscale(ph: &DMatrix<f64>, t: &[f64]) -> DMatrix<f64> {
    scale(ph, |i, j| 1.0 / (t[i] * t[j]))
}

fn scale(x: &DMatrix<f64>, f: impl Fn(usize, usize) -> f64) -> DMatrix<f64> {
    DMatrix::from_fn(x.nrows(), x.ncols(), |i, j| x[(i, j)] * f(i, j))
}

/// ‖F − P‖_F / max(‖P‖_F, f64::MIN_POSITIVE), +∞ when not finite.
pub(crate) fn relative_residual(f: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    let res = (f - p).norm() / p.norm().max(f64::MIN_POSITIVE);
    if res.is_finite() {
        res
    } else {
        f64::INFINITY
    }
}
