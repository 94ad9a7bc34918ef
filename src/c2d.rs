//! Zero-order-hold (ZOH) discretisation of a continuous-time plant
//!
//!   dx/dt = Ac x + Bc u + w(t),   E[w(t) w(s)ᵀ] = Wc δ(t − s),
//!
//! with u held constant over each sample period Ts, into
//!
//!   x[k+1] = Ad x[k] + Bd u[k] + w[k],   w[k] ~ N(0, Wd),
//!   Ad = e^{Ac Ts},   Bd = ∫₀^Ts e^{Ac s} ds · Bc,   Wd = ∫₀^Ts e^{Ac s} Wc e^{Acᵀ s} ds.
//!
//! Units: with time in seconds, Ac is in 1/s, Bc in [x]/([u]·s), Wc (a noise *intensity*,
//! white noise has no finite covariance) in [x]²/s, and Wd (a covariance) in [x]².
//! Ad and Bd come from one block exponential (as scipy.signal.cont2discrete 'zoh'); Wd from
//! Van Loan's block exponential. The matrix exponential is scaling and squaring with a
//! [13/13] Padé approximant (Higham 2005, the algorithm behind scipy.linalg.expm).

use crate::error::{Error, Result};
use crate::linalg;
use nalgebra::DMatrix;

/// What a continuous-time plant file gave, kept beside the discretised matrices.
#[derive(Debug, Clone)]
pub struct Discretisation {
    /// Continuous-time state matrix Ac (1/s).
    pub ac: DMatrix<f64>,
    /// Continuous-time input matrix Bc.
    pub bc: DMatrix<f64>,
    /// Noise intensity Wc (state unit² per second), symmetric positive semidefinite.
    pub wc: DMatrix<f64>,
    /// Interval halvings k used for Wd: Van Loan over Ts/2ᵏ, then k doublings (0: one step).
    pub noise_doublings: u32,
}

impl Discretisation {
    /// How u is held between samples.
    pub const METHOD: &'static str = "zoh";
    /// How Wd is computed.
    pub const NOISE_METHOD: &'static str = "van_loan";
}

/// A discretised plant: Ad, Bd, Wd and the record of how they were obtained.
#[derive(Debug, Clone)]
pub struct Discretised {
    /// Ad = e^(Ac Ts).
    pub ad: DMatrix<f64>,
    /// Bd = ∫₀^Ts e^(Ac s) ds Bc.
    pub bd: DMatrix<f64>,
    /// Wd = ∫₀^Ts e^(Ac s) Wc e^(Acᵀ s) ds, the per-step noise covariance.
    pub wd: DMatrix<f64>,
    /// The continuous-time model and how it was discretised.
    pub record: Discretisation,
}

/// Which matrix a discretisation failure concerns (so a plant file can name its field).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Ad or Bd (the field `A`/`B`).
    Zoh,
    /// Wd (the field `W`).
    Noise,
}

/// Discretises (Ac, Bc, Wc) with period `ts` > 0 seconds. A non-finite result (e^{Ac Ts}
/// overflows) is an `Error::Numerical`, tagged with the [`Part`] it came from.
pub fn discretise(
    ac: &DMatrix<f64>,
    bc: &DMatrix<f64>,
    wc: &DMatrix<f64>,
    ts: f64,
) -> Result<Discretised, (Part, Error)> {
    let (ad, bd) = zoh(ac, bc, ts).map_err(|e| (Part::Zoh, e))?;
    let k = noise_doublings(ac, ts);
    let wd = noise_covariance_with(ac, wc, ts, k).map_err(|e| (Part::Noise, e))?;
    Ok(Discretised {
        ad,
        bd,
        wd,
        record: Discretisation {
            ac: ac.clone(),
            bc: bc.clone(),
            wc: wc.clone(),
            noise_doublings: k,
        },
    })
}

/// Ad = e^{Ac Ts} and Bd = ∫₀^Ts e^{Ac s} ds Bc, read off expm([[Ac, Bc], [0, 0]]·Ts).
pub fn zoh(ac: &DMatrix<f64>, bc: &DMatrix<f64>, ts: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
    let (n, m) = bc.shape();
    check_square("zoh", ac, n)?;
    let block = linalg::block2(&(ac * ts), &(bc * ts), &DMatrix::zeros(m, n), &DMatrix::zeros(m, m));
    let f = expm(&block)?;
    let (ad, bd) = (f.view((0, 0), (n, n)).into_owned(), f.view((0, n), (n, m)).into_owned());
    if !linalg::all_finite(&ad) || !linalg::all_finite(&bd) {
        return Err(Error::Numerical(format!(
            "e^{{A·Ts}} overflows double precision (‖A‖₁·Ts = {:.3e})",
            one_norm(ac) * ts
        )));
    }
    Ok((ad, bd))
}

/// Wd = ∫₀^t e^{Ac s} Wc e^{Acᵀ s} ds by Van Loan in one step: F = expm([[−Ac, Wc], [0, Acᵀ]]·t),
/// Wd = F₂₂ᵀ F₁₂ (symmetrised). Accurate while ‖Ac‖·t is moderate; [`noise_covariance`]
/// handles large ‖Ac‖·Ts.
pub fn van_loan(ac: &DMatrix<f64>, wc: &DMatrix<f64>, t: f64) -> Result<DMatrix<f64>> {
    let n = ac.nrows();
    check_square("van_loan", ac, n)?;
    check_square("van_loan", wc, n)?;
    let block = linalg::block2(&(ac * -t), &(wc * t), &DMatrix::zeros(n, n), &(ac.transpose() * t));
    let f = expm(&block)?;
    let f12 = f.view((0, n), (n, n));
    let f22 = f.view((n, n), (n, n));
    Ok(linalg::symmetrize(&(f22.transpose() * f12)))
}

/// Wd over `ts`: Van Loan over t = ts/2ᵏ with k = [`noise_doublings`], then k doublings
/// W(2t) = W(t) + e^{Ac t} W(t) e^{Acᵀ t} (exact: the integral over [t, 2t] is the one over
/// [0, t] propagated by e^{Ac t}). The halving keeps the growing e^{−Ac t} in the Van Loan
/// block small: in one step, its rounding swamps a stiff Ac's decaying terms.
pub fn noise_covariance(ac: &DMatrix<f64>, wc: &DMatrix<f64>, ts: f64) -> Result<DMatrix<f64>> {
    noise_covariance_with(ac, wc, ts, noise_doublings(ac, ts))
}

/// [`noise_covariance`] with an explicit number of doublings k (k = 0 is plain Van Loan).
pub fn noise_covariance_with(ac: &DMatrix<f64>, wc: &DMatrix<f64>, ts: f64, k: u32) -> Result<DMatrix<f64>> {
    let t = ts / 2f64.powi(k as i32);
    let mut w = van_loan(ac, wc, t)?;
    let mut e = expm(&(ac * t))?;
    for _ in 0..k {
        w = linalg::symmetrize(&(&w + &e * &w * e.transpose()));
        e = &e * &e;
    }
    if !linalg::all_finite(&w) {
        return Err(Error::Numerical(format!(
            "the noise integral ∫ e^{{As}} W e^{{Aᵀs}} ds overflows double precision (‖A‖₁·Ts = {:.3e})",
            one_norm(ac) * ts
        )));
    }
    Ok(w)
}

/// Smallest k ≥ 0 with ‖Ac‖₁·Ts/2ᵏ ≤ 1 (capped at 1100, beyond any finite f64 ratio).
pub fn noise_doublings(ac: &DMatrix<f64>, ts: f64) -> u32 {
    let r = one_norm(ac) * ts;
    if r.is_finite() && r > 1.0 {
        (r.log2().ceil() as u32).min(1100)
    } else {
        0
    }
}

/// ‖M‖₁: the largest column sum of |mᵢⱼ|.
pub fn one_norm(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

fn check_square(what: &str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    if m.shape() != (n, n) {
        return Err(Error::Numerical(format!(
            "{what}: expected a {n}x{n} matrix, got {}x{}",
            m.nrows(),
            m.ncols()
        )));
    }
    Ok(())
}

/// Padé degrees m and the largest ‖A‖₁ θₘ for which rₘ(A) = e^A to unit roundoff (Higham
/// 2005, Table 2.3), for m = 3, 5, 7, 9; above θ₉ the argument is scaled for m = 13.
#[allow(clippy::excessive_precision)] // Higham's published digits, rounded by the compiler
const THETA: [(usize, f64); 4] = [
    (3, 1.495585217958292e-2),
    (5, 2.539398330063230e-1),
    (7, 9.504178996162932e-1),
    (9, 2.097847961257068e0),
];

/// θ₁₃ of Higham 2005.
const THETA_13: f64 = 5.371920351148152;

/// Coefficients b₀ … bₘ of the numerator pₘ(x) = Σ bⱼ xʲ of the [m/m] Padé approximant of eˣ.
fn pade_coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0],
        9 => &[
            17643225600.0,
            8821612800.0,
            2075673600.0,
            302702400.0,
            30270240.0,
            2162160.0,
            110880.0,
            3960.0,
            90.0,
            1.0,
        ],
        _ => &[
            64764752532480000.0,
            32382376266240000.0,
            7771770303897600.0,
            1187353796428800.0,
            129060195264000.0,
            10559470521600.0,
            670442572800.0,
            33522128640.0,
            1323241920.0,
            40840800.0,
            960960.0,
            16380.0,
            182.0,
            1.0,
        ],
    }
}

/// The matrix exponential e^A = Σ Aᵏ/k! by scaling and squaring (Higham 2005): for
/// ‖A‖₁ ≤ θₘ (m = 3, 5, 7, 9) the Padé approximant rₘ(A) = qₘ(A)⁻¹pₘ(A); otherwise
/// e^A = r₁₃(A/2ˢ)^(2ˢ) with s the smallest integer ≥ 0 such that ‖A/2ˢ‖₁ ≤ θ₁₃.
/// A non-finite or non-square A, or a singular denominator, is an `Error::Numerical`;
/// the result may overflow to ±∞ (the caller checks).
pub fn expm(a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    check_square("expm", a, n)?;
    if !linalg::all_finite(a) {
        return Err(Error::Numerical("expm of a non-finite matrix".into()));
    }
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let norm = one_norm(a);
    if let Some(&(m, _)) = THETA.iter().find(|&&(_, theta)| norm <= theta) {
        return pade(a, m);
    }
    let s = ((norm / THETA_13).log2().ceil().max(0.0)) as i32;
    let mut x = pade(&(a * 2f64.powi(-s)), 13)?;
    for _ in 0..s {
        x = &x * &x;
    }
    Ok(x)
}

/// rₘ(A) = (V − U)⁻¹(V + U) with U the odd and V the even part of pₘ(A).
fn pade(a: &DMatrix<f64>, m: usize) -> Result<DMatrix<f64>> {
    let b = pade_coefficients(m);
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let a2 = a * a;
    let (u, v) = if m == 13 {
        // Higham's evaluation with six matrix products.
        let a4 = &a2 * &a2;
        let a6 = &a4 * &a2;
        let u_inner =
            &a6 * (&a6 * b[13] + &a4 * b[11] + &a2 * b[9]) + &a6 * b[7] + &a4 * b[5] + &a2 * b[3] + &id * b[1];
        let v = &a6 * (&a6 * b[12] + &a4 * b[10] + &a2 * b[8]) + &a6 * b[6] + &a4 * b[4] + &a2 * b[2] + &id * b[0];
        (a * u_inner, v)
    } else {
        // Σ over powers A^{2j}: U = A Σ b_{2j+1} A^{2j}, V = Σ b_{2j} A^{2j}.
        let mut p = id.clone();
        let mut u_inner = DMatrix::zeros(n, n);
        let mut v = DMatrix::zeros(n, n);
        for j in 0..=(m / 2) {
            v += &p * b[2 * j];
            u_inner += &p * b[2 * j + 1];
            p = &p * &a2;
        }
        (a * u_inner, v)
    };
    let num = &v + &u;
    (&v - &u)
        .lu()
        .solve(&num)
        .ok_or_else(|| Error::Numerical("expm: singular Padé denominator".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).amax() / b.amax()
    }

    #[test]
    fn expm_of_a_scalar_is_exp_for_every_pade_degree() {
        // One value in each branch: m = 3, 5, 7, 9, 13 and 13 with scaling.
        for x in [0.01, -0.2, 0.9, 2.0, -5.0, 30.0, -700.0] {
            let e = expm(&DMatrix::from_element(1, 1, x)).unwrap()[(0, 0)];
            // exp has condition number |x|; squaring s times multiplies the rounding by about 2ˢ.
            assert!(
                (e - x.exp()).abs() <= 8.0 * (1.0 + x.abs()) * f64::EPSILON * x.exp(),
                "x = {x}: {e} vs {}",
                x.exp()
            );
        }
    }

    #[test]
    fn expm_of_a_rotation_generator_is_a_rotation() {
        // e^{[[0, −w], [w, 0]]} = [[cos w, −sin w], [sin w, cos w]].
        for w in [0.1f64, 1.0, 3.0, 25.0] {
            let r = expm(&DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0])).unwrap();
            let want = DMatrix::from_row_slice(2, 2, &[w.cos(), -w.sin(), w.sin(), w.cos()]);
            assert!((r - want).amax() <= 1e-14 * w.max(1.0), "w = {w}");
        }
    }

    #[test]
    fn expm_of_a_nilpotent_matrix_is_its_finite_series() {
        // N³ = 0: e^N = I + N + N²/2.
        let nil = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 3.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0]);
        let want = DMatrix::identity(3, 3) + &nil + &nil * &nil * 0.5;
        assert!(rel(&expm(&nil).unwrap(), &want) <= 1e-15);
    }

    #[test]
    fn expm_refuses_nan_and_overflow_is_reported_by_zoh() {
        assert!(expm(&DMatrix::from_element(2, 2, f64::NAN)).is_err());
        let a = DMatrix::from_element(1, 1, 1e4);
        let e = zoh(&a, &DMatrix::from_element(1, 1, 1.0), 1.0).unwrap_err().to_string();
        assert!(e.contains("overflows"), "{e}");
    }

    #[test]
    fn doublings_equal_one_step_van_loan() {
        let a = DMatrix::from_row_slice(2, 2, &[-0.3, 1.0, -2.0, -0.5]);
        let w = DMatrix::from_row_slice(2, 2, &[1.0, 0.2, 0.2, 0.5]);
        let one = van_loan(&a, &w, 0.7).unwrap();
        for k in 1..6 {
            assert!(
                rel(&noise_covariance_with(&a, &w, 0.7, k).unwrap(), &one) <= 1e-14,
                "k = {k}"
            );
        }
        assert_eq!(noise_doublings(&a, 0.1), 0);
        assert_eq!(noise_doublings(&a, 10.0), 5); // ‖A‖₁ = 3, 30/2⁵ ≤ 1
    }

    #[test]
    fn stiff_scalar_noise_matches_the_closed_form() {
        // a = −λ: Wd = w (1 − e^{−2λT}) / (2λ), here with λT = 200 and 8 doublings.
        // (tests/c2d.rs has a non-normal stiff case where one-step Van Loan breaks down.)
        let (lambda, w, t) = (2e4, 3.0, 0.01);
        let a = DMatrix::from_element(1, 1, -lambda);
        let wd = noise_covariance(&a, &DMatrix::from_element(1, 1, w), t).unwrap()[(0, 0)];
        let exact = w * (1.0 - (-2.0 * lambda * t).exp()) / (2.0 * lambda);
        assert!((wd - exact).abs() <= 1e-13 * exact, "{wd} vs {exact}");
    }
}
