//! Small dense linear-algebra helpers on nalgebra: symmetry and definiteness tests,
//! eigenvalues with bounded iteration counts (never a hang on bad data), the discrete
//! Lyapunov (Stein) equation and the PBH rank test.

use crate::error::{Error, Result};
use nalgebra::{Complex, DMatrix, DVector};

/// Machine epsilon for f64.
pub const EPS: f64 = f64::EPSILON;

/// Iteration cap for the QR-type eigenvalue and SVD loops.
const MAX_ITER: usize = 10_000;

/// The matrix with the given rows; None when the rows are ragged or there are none.
pub fn from_rows(rows: &[Vec<f64>]) -> Option<DMatrix<f64>> {
    let ncols = rows.first()?.len();
    rows.iter()
        .all(|r| r.len() == ncols)
        .then(|| DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
}

/// Whether every entry of `m` is finite.
pub fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

/// ‖M − Mᵀ‖_max ≤ tol·max(1, ‖M‖_max).
pub fn is_symmetric(m: &DMatrix<f64>, tol: f64) -> bool {
    if !m.is_square() {
        return false;
    }
    let scale = m.amax().max(1.0);
    (m - m.transpose()).amax() <= tol * scale
}

/// (M + Mᵀ)/2.
pub fn symmetrize(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// Eigenvalues of a symmetric matrix (only its symmetric part is used), ascending.
pub fn sym_eigenvalues(m: &DMatrix<f64>) -> Result<DVector<f64>> {
    if m.nrows() == 0 {
        return Ok(DVector::zeros(0));
    }
    if !all_finite(m) {
        return Err(Error::Numerical("symmetric eigenvalues of a non-finite matrix".into()));
    }
    let e = nalgebra::SymmetricEigen::try_new(symmetrize(m), EPS, MAX_ITER)
        .ok_or_else(|| Error::Numerical("symmetric eigenvalue iteration did not converge".into()))?;
    let mut v: Vec<f64> = e.eigenvalues.iter().copied().collect();
    v.sort_by(f64::total_cmp);
    Ok(DVector::from_vec(v))
}

/// Smallest eigenvalue of the symmetric part of `m` (+∞ for an empty matrix).
pub fn min_eigenvalue_sym(m: &DMatrix<f64>) -> Result<f64> {
    Ok(sym_eigenvalues(m)?.iter().copied().fold(f64::INFINITY, f64::min))
}

/// Eigenvalues of a general square matrix, sorted by descending modulus, then descending
/// real part, then descending imaginary part (so conjugate pairs are adjacent, + first).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>> {
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    if !all_finite(m) {
        return Err(Error::Numerical("eigenvalues of a non-finite matrix".into()));
    }
    // Balanced first, as LAPACK's dgeev does: D⁻¹MD with D of powers of two has exactly
    // the same eigenvalues, and the QR iteration converges on it where it may not on a
    // matrix whose entries span many orders of magnitude (tests/properties.rs found one).
    let d = osborne(m, &vec![0.0; m.nrows()]);
    let balanced = DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / d[i] * d[j]);
    let s = nalgebra::Schur::try_new(balanced, EPS, MAX_ITER)
        .ok_or_else(|| Error::Numerical("Schur iteration did not converge".into()))?;
    let mut v: Vec<Complex<f64>> = s.complex_eigenvalues().iter().copied().collect();
    v.sort_by(|a, b| {
        b.norm()
            .total_cmp(&a.norm())
            .then(b.re.total_cmp(&a.re))
            .then(b.im.total_cmp(&a.im))
    });
    Ok(v)
}

/// Osborne's balancing in powers of two (as LAPACK's dgebal): d with D = diag(d) such that
/// D⁻¹ A D has each state's off-diagonal row and column norms about equal. `row_extra[i]` is
/// a squared norm added to row i before scaling (it scales as 1/dᵢ², like an input column
/// entering state i). Exact: forming D⁻¹ A D only changes exponents.
pub fn osborne(a: &DMatrix<f64>, row_extra: &[f64]) -> Vec<f64> {
    let n = a.nrows();
    let mut t = vec![1.0; n];
    for _sweep in 0..30 {
        let mut changed = false;
        for i in 0..n {
            let (mut c, mut r) = (0.0f64, 0.0f64);
            for j in 0..n {
                if j != i {
                    c += (a[(j, i)] * t[i] / t[j]).powi(2);
                    r += (a[(i, j)] * t[j] / t[i]).powi(2);
                }
            }
            r += row_extra[i] / (t[i] * t[i]);
            let (c, r) = (c.sqrt(), r.sqrt());
            if c == 0.0 || r == 0.0 || !(c.is_finite() && r.is_finite()) {
                continue;
            }
            // Scaling t[i] by f multiplies column i by f and row i by 1/f.
            let f = pow2((r / c).sqrt());
            if f != 1.0 && (c * f).powi(2) + (r / f).powi(2) < 0.95 * (c * c + r * r) {
                t[i] *= f;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    t
}

/// A diagonal, power-of-two change of state and input coordinates and noise level.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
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
        let t = osborne(a, &noise_rows);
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
}

/// Nearest power of two to x > 0 (1 for anything else).
pub fn pow2(x: f64) -> f64 {
    if x.is_finite() && x > 0.0 {
        2f64.powi(x.log2().round().clamp(-1000.0, 1000.0) as i32)
    } else {
        1.0
    }
}

/// ρ(M) = max |λᵢ(M)|.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64> {
    Ok(eigenvalues(m)?.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// Singular values of a (possibly complex) matrix, descending.
pub fn singular_values<T: nalgebra::ComplexField<RealField = f64>>(m: &DMatrix<T>) -> Result<Vec<f64>> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Ok(Vec::new());
    }
    let svd = nalgebra::SVD::try_new(m.clone(), false, false, EPS, MAX_ITER)
        .ok_or_else(|| Error::Numerical("SVD iteration did not converge".into()))?;
    let mut v: Vec<f64> = svd.singular_values.iter().copied().collect();
    v.sort_by(|a, b| b.total_cmp(a));
    Ok(v)
}

/// Spectral norm ‖M‖₂ (largest singular value).
pub fn norm2(m: &DMatrix<f64>) -> Result<f64> {
    Ok(singular_values(m)?.first().copied().unwrap_or(0.0))
}

/// Solves the discrete Lyapunov (Stein) equation X = A X Aᵀ + Q for X, the convention of
/// python-control's `dlyap(A, Q)`. Requires ρ(A) < 1. Uses Smith's doubling iteration
/// (X ← X + Aₖ X Aₖᵀ, Aₖ ← Aₖ²) followed by two steps of iterative refinement on the
/// residual, so the relative residual is near machine precision even when ρ(A) ≈ 1.
pub fn dlyap(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    if !a.is_square() || q.shape() != (n, n) {
        return Err(Error::Numerical(format!(
            "dlyap: A is {}x{} and Q is {}x{}",
            a.nrows(),
            a.ncols(),
            q.nrows(),
            q.ncols()
        )));
    }
    let rho = spectral_radius(a)?;
    if rho >= 1.0 {
        return Err(Error::Numerical(format!(
            "dlyap: the closed loop is not stable (spectral radius {rho:.6})"
        )));
    }
    let mut x = smith(a, q)?;
    for _ in 0..2 {
        let r = a * &x * a.transpose() + q - &x;
        x += smith(a, &r)?;
    }
    Ok(symmetrize_if(q, x))
}

/// Keeps X exactly symmetric when Q is symmetric.
fn symmetrize_if(q: &DMatrix<f64>, x: DMatrix<f64>) -> DMatrix<f64> {
    if is_symmetric(q, 0.0) {
        symmetrize(&x)
    } else {
        x
    }
}

/// Smith doubling for X = A X Aᵀ + Q, assuming ρ(A) < 1.
fn smith(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let mut ak = a.clone();
    let mut x = q.clone();
    for _ in 0..200 {
        let step = &ak * &x * ak.transpose();
        x += &step;
        ak = &ak * &ak;
        if !all_finite(&x) {
            break;
        }
        if step.amax() <= EPS * x.amax() && ak.amax() <= EPS {
            return Ok(x);
        }
        if ak.amax() == 0.0 {
            return Ok(x);
        }
    }
    if all_finite(&x) && ak.amax() <= 1e-8 {
        return Ok(x);
    }
    Err(Error::Numerical("dlyap: Smith iteration did not converge".into()))
}

/// One mode of the Popov–Belevitch–Hautus test: an eigenvalue λ of A and
/// σ_min([A − λI, B]) relative to ‖[A, B]‖₂.
#[derive(Debug, Clone, Copy)]
pub struct PbhMode {
    /// The eigenvalue λ of A.
    pub eigenvalue: Complex<f64>,
    /// σ_min([A − λI, B]) / max(1, ‖[A, B]‖₂).
    pub relative_sigma_min: f64,
}

/// Relative PBH tolerance: a mode is uncontrollable when σ_min([A − λI, B]) ≤ this × max(1, ‖[A B]‖₂).
pub const PBH_TOL: f64 = 1e-9;

/// The PBH test for every eigenvalue of A: λ is controllable iff rank [A − λI, B] = n.
pub fn pbh_modes(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<Vec<PbhMode>> {
    pbh_modes_at(a, b, &eigenvalues(a)?)
}

/// The PBH test at the given eigenvalues of A only (one complex SVD each, O(n³)), for
/// callers that need some modes only (e.g. the unstable ones): same values as
/// [`pbh_modes`] for those modes.
pub fn pbh_modes_at(a: &DMatrix<f64>, b: &DMatrix<f64>, eigenvalues: &[Complex<f64>]) -> Result<Vec<PbhMode>> {
    let n = a.nrows();
    if eigenvalues.is_empty() {
        return Ok(Vec::new());
    }
    let mut ab = DMatrix::zeros(n, n + b.ncols());
    ab.view_mut((0, 0), (n, n)).copy_from(a);
    ab.view_mut((0, n), (n, b.ncols())).copy_from(b);
    let scale = norm2(&ab)?.max(1.0);
    let mut modes = Vec::new();
    for &lambda in eigenvalues {
        let mut mc: DMatrix<Complex<f64>> = ab.map(|x| Complex::new(x, 0.0));
        for i in 0..n {
            mc[(i, i)] -= lambda;
        }
        let sigma = singular_values(&mc)?.get(n.saturating_sub(1)).copied().unwrap_or(0.0);
        modes.push(PbhMode {
            eigenvalue: lambda,
            relative_sigma_min: sigma / scale,
        });
    }
    Ok(modes)
}

/// The modes among `eigenvalues` (of A) that may fail the PBH test, with their exact
/// [`pbh_modes_at`] values; every other given mode certainly passes it
/// (σ_min([A − λI, B]) > [`PBH_TOL`]·max(1, ‖[A, B]‖₂)).
///
/// The proof for a mode is a Cholesky factorization of G − δI, G = (A − λI)(A − λI)ᴴ + BBᵀ
/// (so λ_min(G) = σ_min²), formed in O(n²) per mode as AAᵀ + BBᵀ − Re λ·(A + Aᵀ) + |λ|²I +
/// i·Im λ·(A − Aᵀ), with δ = (PBH_TOL·max(1, ‖[A, B]‖_F))² plus a bound on the rounding of
/// forming and factorizing G. It succeeds when σ_min is well above the tolerance (the usual
/// case); only the other modes get the SVD. A conjugate pair has one σ_min and is tested
/// once (the first of the two given is kept).
pub fn pbh_suspect_modes(a: &DMatrix<f64>, b: &DMatrix<f64>, eigenvalues: &[Complex<f64>]) -> Result<Vec<PbhMode>> {
    let n = a.nrows();
    let mut seen: Vec<Complex<f64>> = Vec::new();
    let mut todo: Vec<Complex<f64>> = Vec::new();
    for &z in eigenvalues {
        if z.im != 0.0 && seen.iter().any(|s| *s == z.conj()) {
            continue;
        }
        seen.push(z);
        todo.push(z);
    }
    if todo.is_empty() {
        return Ok(Vec::new());
    }
    let gram = a * a.transpose() + b * b.transpose();
    let sym = a + a.transpose();
    let skew = a - a.transpose();
    let fro = (a.norm_squared() + b.norm_squared()).sqrt();
    let tau = PBH_TOL * fro.max(1.0);
    let m = b.ncols() as f64;
    let nf = n as f64;
    let mut suspects = Vec::new();
    for z in todo {
        let g_norm = (fro + z.norm()).powi(2);
        let delta = tau * tau + (2.0 * (nf + 1.0).powi(2) + nf + m + 3.0) * EPS * g_norm;
        let mut re = &gram - &sym * z.re;
        for i in 0..n {
            re[(i, i)] += z.norm_sqr() - delta;
        }
        let proved = if z.im == 0.0 {
            nalgebra::Cholesky::new(re).is_some()
        } else {
            let g = DMatrix::from_fn(n, n, |i, j| Complex::new(re[(i, j)], z.im * skew[(i, j)]));
            nalgebra::Cholesky::new(g).is_some()
        };
        if !proved {
            suspects.push(z);
        }
    }
    pbh_modes_at(a, b, &suspects)
}

/// Places `blocks` (row-major grid of equal-size square blocks) into one matrix.
pub fn block2(a11: &DMatrix<f64>, a12: &DMatrix<f64>, a21: &DMatrix<f64>, a22: &DMatrix<f64>) -> DMatrix<f64> {
    let (r1, c1) = a11.shape();
    let (r2, c2) = a22.shape();
    let mut m = DMatrix::zeros(r1 + r2, c1 + c2);
    m.view_mut((0, 0), (r1, c1)).copy_from(a11);
    m.view_mut((0, c1), (r1, c2)).copy_from(a12);
    m.view_mut((r1, 0), (r2, c1)).copy_from(a21);
    m.view_mut((r1, c1), (r2, c2)).copy_from(a22);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dlyap_scalar_matches_closed_form() {
        // x = a² x + q  ⇒  x = q / (1 − a²)
        let a = DMatrix::from_element(1, 1, 0.999);
        let q = DMatrix::from_element(1, 1, 2.0);
        let x = dlyap(&a, &q).unwrap();
        let exact = 2.0 / (1.0 - 0.999f64 * 0.999);
        assert!((x[(0, 0)] - exact).abs() <= 1e-12 * exact);
    }

    #[test]
    fn dlyap_residual_is_small_for_a_near_unit_circle() {
        let a = DMatrix::from_row_slice(3, 3, &[0.9999, 0.5, 0.0, 0.0, 0.99, 0.3, 0.0, -0.2, 0.5]);
        let q = DMatrix::identity(3, 3);
        let x = dlyap(&a, &q).unwrap();
        let r = &a * &x * a.transpose() + &q - &x;
        assert!(r.amax() <= 1e-12 * x.amax(), "residual {}", r.amax());
    }

    #[test]
    fn dlyap_rejects_unstable() {
        let a = DMatrix::from_element(1, 1, 1.0);
        assert!(dlyap(&a, &DMatrix::identity(1, 1)).is_err());
    }

    #[test]
    fn eigenvalues_of_rotation_are_a_conjugate_pair() {
        let (c, s) = (0.6f64, 0.8f64);
        let m = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        let e = eigenvalues(&m).unwrap();
        assert!((e[0].re - 0.6).abs() < 1e-14 && (e[0].im - 0.8).abs() < 1e-14);
        assert!((e[1].im + 0.8).abs() < 1e-14);
        assert!((spectral_radius(&m).unwrap() - 1.0).abs() < 1e-14);
    }

    #[test]
    fn eigenvalues_reject_nan_without_hanging() {
        let m = DMatrix::from_element(2, 2, f64::NAN);
        assert!(eigenvalues(&m).is_err());
        assert!(sym_eigenvalues(&m).is_err());
    }

    #[test]
    fn pbh_suspects_are_exactly_the_failing_modes() {
        // Controllable except the mode at 1.5 (B has no component on it), which is found
        // with the same σ_min as pbh_modes; a conjugate pair counts once.
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.9, -0.4, 0.0, 0.0, 0.4, 0.9, 0.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.2,
            ],
        );
        let b = DMatrix::from_row_slice(4, 1, &[1.0, 0.3, 0.0, 1.0]);
        let eigs = eigenvalues(&a).unwrap();
        let all = pbh_modes(&a, &b).unwrap();
        let sus = pbh_suspect_modes(&a, &b, &eigs).unwrap();
        assert_eq!(sus.len(), 1);
        assert!((sus[0].eigenvalue.re - 1.5).abs() < 1e-12);
        let same = all.iter().find(|m| (m.eigenvalue.re - 1.5).abs() < 1e-12).unwrap();
        assert_eq!(sus[0].relative_sigma_min, same.relative_sigma_min);
        // A nearly uncontrollable mode (σ_min ≈ 1e-12) is a suspect, not proved controllable.
        let mut b2 = b.clone();
        b2[(2, 0)] = 1e-12;
        let sus = pbh_suspect_modes(&a, &b2, &eigs).unwrap();
        assert!(sus
            .iter()
            .any(|m| (m.eigenvalue.re - 1.5).abs() < 1e-12 && m.relative_sigma_min <= PBH_TOL));
    }

    #[test]
    fn pbh_finds_uncontrollable_mode() {
        // Second state is decoupled from the input and unstable.
        let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.0, 0.0, 1.5]);
        let b = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let modes = pbh_modes(&a, &b).unwrap();
        let bad: Vec<_> = modes.iter().filter(|m| m.relative_sigma_min <= PBH_TOL).collect();
        assert_eq!(bad.len(), 1);
        assert!((bad[0].eigenvalue.re - 1.5).abs() < 1e-12);
    }
}
