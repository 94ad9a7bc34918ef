//! The certificate: every claim about an NGD design re-checked by our own code from the
//! point (Y, F, Σ, M) and the gain K, on the original plant data, independent of how the
//! point was found. [`evaluate`] computes it; [`super::certify`] polishes a point first.

use super::Variables;
use crate::error::Result;
use crate::linalg;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// Tolerances of the certificate, shared by `design` and `certify` (one set, defined once).
/// Scale-free: residuals and eigenvalues are relative.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Tolerances {
    /// ‖AY + BF − Y + 2αΣ‖_F / (‖A‖‖Y‖ + ‖B‖‖F‖ + ‖Y‖ + 2α‖Σ‖) (Frobenius norms).
    pub equality: f64,
    /// λ_min(D^-½·block·D^-½) ≥ τ − lmi for each LMI block (Theorem 1's three and the
    /// limits'), D = the block's diagonal and τ its floating-point rounding bound
    /// ([`scaled_psd`]). The default 0 makes a pass a proof that the block built from the
    /// written numbers is positive semidefinite; a positive value accepts a deficit (only for
    /// judging reference points, never a default).
    pub lmi: f64,
    /// The constant c of the eigensolver's backward error c·d·ε·‖X‖ in every rounding bound
    /// ([`rounding_bound`]).
    pub psd_rounding_factor: f64,
    /// ρ̂(A + BK) ≤ √λ + spectral_radius − b, b the Bauer–Fike bound on the error of the
    /// computed eigenvalues (see [`Tolerances::eigen_identity`]); the default 0 asks for
    /// ρ ≤ √λ beyond rounding.
    pub spectral_radius: f64,
    /// max |Im λᵢ(A + BK)| ≤ imaginary·max(1, ρ(A + BK)).
    pub imaginary: f64,
    /// max |λᵢ(A+BK) − (1 − 2α λᵢ(ΣP))| ≤ eigen_identity + e_b + rounding, where e_b is the
    /// basis error ‖L⁻¹(A+BK)L − (I − 2αL⁻¹ΣL⁻ᵀ)‖₂ (Y = LLᵀ; Bauer–Fike for the symmetric
    /// I − 2αL⁻¹ΣL⁻ᵀ) and rounding is the Bauer–Fike bound on the eigenvalue error of A+BK from
    /// floating point,
    /// `eigen_rounding_factor`·ε·√κ₂(Ŷ)·max(1, ‖D⁻¹(A+BK)D‖₂) with Ŷ = D⁻¹YD⁻¹, D the powers
    /// of two nearest √diag(Y) (the eigenvalues are computed from D⁻¹(A+BK)D, whose
    /// eigenvector matrix D⁻¹Y^½Q has condition number √κ₂(Ŷ)). The same bound b is taken
    /// off √λ in the spectral-radius check.
    pub eigen_identity: f64,
    /// See [`Tolerances::eigen_identity`].
    pub eigen_rounding_factor: f64,
    /// The eigenvalue-identity check is reported as uninformative (it could not fail for
    /// any error that matters) when its limit exceeds this fraction of ρ(A+BK).
    pub informative_fraction: f64,
    /// max over Y, Σ, M of ‖X − Xᵀ‖_F / ‖X‖_F, before anything is symmetrised.
    pub symmetry: f64,
    /// ‖F − KY‖_F / (‖K‖_F ‖Y‖_F).
    pub gain_consistency: f64,
    /// With limits: simulated noise-free peak / limit ≤ 1 + limit_peak for every finite
    /// limit (docs/theory.md (e); the LMIs imply ≤ 1, this allows for their tolerance).
    pub limit_peak: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            equality: 1e-9,
            lmi: 0.0,
            psd_rounding_factor: DEFAULT_PSD_ROUNDING,
            spectral_radius: 0.0,
            imaginary: 1e-9,
            eigen_identity: 1e-8,
            eigen_rounding_factor: 1e3,
            informative_fraction: 1e-2,
            symmetry: 1e-12,
            gain_consistency: 1e-9,
            limit_peak: 1e-6,
        }
    }
}

impl Tolerances {
    /// Why no NGD point can exist for a closed loop with these eigenvalues (docs/theory.md
    /// (a)): a complex eigenvalue or ρ beyond √λ, judged with the same thresholds as the
    /// certificate's checks. None when the spectrum is admissible.
    pub fn spectrum_reason(&self, eigenvalues: &[Complex<f64>], lambda: f64) -> Option<String> {
        let rho = eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let max_im = eigenvalues.iter().map(|z| z.im.abs()).fold(0.0, f64::max);
        if max_im > self.imaginary * rho.max(1.0) {
            let z = eigenvalues
                .iter()
                .find(|z| z.im.abs() == max_im)
                .copied()
                .unwrap_or_default();
            Some(format!(
                "A+BK has complex eigenvalues ({}), but every NGD closed loop I − 2αΣP is self-adjoint in the P inner product and so has a real spectrum",
                crate::plant::format_complex(z)
            ))
        } else if rho > lambda.sqrt() + self.spectral_radius {
            Some(format!(
                "rho(A+BK) = {rho:.6} exceeds sqrt(lambda) = {:.6}",
                lambda.sqrt()
            ))
        } else {
            None
        }
    }
}

/// How a check's value is compared with its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Relation {
    /// value ≤ limit.
    #[serde(rename = "≤")]
    AtMost,
    /// value ≥ limit.
    #[serde(rename = "≥")]
    AtLeast,
    /// value < limit.
    #[serde(rename = "<")]
    Below,
    /// value > limit.
    #[serde(rename = ">")]
    Above,
}

impl Relation {
    /// Whether `value` stands in this relation to `limit` (false for NaN).
    pub fn holds(self, value: f64, limit: f64) -> bool {
        match self {
            Relation::AtMost => value <= limit,
            Relation::AtLeast => value >= limit,
            Relation::Below => value < limit,
            Relation::Above => value > limit,
        }
    }
}

impl std::fmt::Display for Relation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Relation::AtMost => "≤",
            Relation::AtLeast => "≥",
            Relation::Below => "<",
            Relation::Above => ">",
        })
    }
}

/// One named check: `value` compared with `limit`.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// The computed value.
    pub value: f64,
    /// The limit it is held to.
    pub limit: f64,
    /// How value and limit are compared.
    pub relation: Relation,
    /// Whether the check passed (an uninformative check does not fail the certificate).
    pub passed: bool,
    /// False when the limit is so loose that the comparison could not have failed for any
    /// error that matters (see [`Tolerances::informative_fraction`]); reported as such,
    /// never as "ok".
    pub informative: bool,
}

impl Check {
    fn new(name: impl Into<String>, value: f64, relation: Relation, limit: f64) -> Check {
        Check {
            name: name.into(),
            value,
            limit,
            relation,
            passed: relation.holds(value, limit),
            informative: true,
        }
    }
}

/// The residuals of Theorem 1 at a point, before any polishing or symmetrisation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Residuals {
    /// Relative residual of A Y + B F = Y − 2αΣ (as [`Tolerances::equality`]).
    pub equality_residual: f64,
    /// λ_min(D^-½·block·D^-½) of the three LMI blocks (as [`Tolerances::lmi`]).
    pub lmi_min_eig_scaled: [f64; 3],
    /// The rounding bound τ of each (scaled) block ([`rounding_bound`]): a block is proven
    /// positive semidefinite when its scaled minimum eigenvalue is at least τ.
    pub lmi_rounding: [f64; 3],
    /// max over Y, Σ, M of ‖X − Xᵀ‖_F / ‖X‖_F.
    pub asymmetry: f64,
}

/// Everything the certificate computed.
#[derive(Debug, Clone, Serialize)]
pub struct Certificate {
    /// Whether every check passed.
    pub passed: bool,
    /// The checks, in order.
    pub checks: Vec<Check>,
    /// Relative residual of A Y + B F = Y − 2αΣ at the certified (polished) point.
    pub equality_residual: f64,
    /// λ_min(D^-½·block·D^-½) of [[λY, Z],[Z, Y]], [[Σ−W, Z],[Z, M]], [[M, Y],[Y, Σ]], D the
    /// block's diagonal: each block judged in its own units, so a large ‖M‖ cannot hide a
    /// violation in Σ − W.
    pub lmi_min_eig_scaled: [f64; 3],
    /// The rounding bound τ of each scaled block ([`rounding_bound`]): each block built from
    /// the written numbers is proven positive semidefinite by λ_min(scaled) ≥ τ.
    pub lmi_rounding: [f64; 3],
    /// λ_min of the same blocks, unscaled.
    pub lmi_min_eig: [f64; 3],
    /// The same residuals at the point before polishing (the solver's or the
    /// construction's point as returned); None when the certificate was computed on a
    /// point given as it is.
    pub before_polish: Option<Residuals>,
    /// max over Y, Σ, M of ‖X − Xᵀ‖_F / ‖X‖_F of the certified point.
    pub asymmetry: f64,
    /// ‖F − KY‖_F / (‖K‖_F ‖Y‖_F) of the certified point.
    pub gain_consistency: f64,
    /// λ_min(Y): Y (and so P = Y⁻¹) must be positive definite.
    pub y_min_eig: f64,
    /// ρ(A + BK).
    pub spectral_radius: f64,
    /// √λ.
    pub sqrt_lambda: f64,
    /// max |Im λᵢ(A+BK)|: zero in exact arithmetic (A+BK is P-self-adjoint).
    pub max_imag_closed_loop: f64,
    /// ‖L⁻¹(A+BK)L − (I − 2α L⁻¹ΣL⁻ᵀ)‖₂ with Y = LLᵀ: how far A+BK is from I − 2αΣP in
    /// the basis where the right side is symmetric, i.e. ‖P^½-weighted residual‖, which is
    /// about κ(Y) times the relative equality residual; reported, not checked.
    pub eigen_identity_basis_error: f64,
    /// max |λᵢ(A+BK) − (1 − 2α λᵢ(ΣP))| after sorting both.
    pub eigen_identity_error: f64,
    /// The limit it was held to (see [`Tolerances::eigen_identity`]); it grows with √κ(Y).
    pub eigen_identity_limit: f64,
    /// κ₂(Y) = λ_max(Y)/λ_min(Y).
    pub y_condition: f64,
    /// Eigenvalues of ΣP, ascending (real and positive: ΣP ~ P^½ Σ P^½).
    pub sigma_p_eigenvalues: Vec<f64>,
    /// ρ(ΣP).
    pub rho_sigma_p: f64,
    /// Theorem 2's bound 1/ρ(ΣP) on α.
    pub alpha_bound: f64,
    /// α·ρ(ΣP) (< 1 required).
    pub alpha_margin: f64,
    /// ‖Σ − Σ∞‖_F / ‖Σ∞‖_F, where Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W.
    pub sigma_vs_stationary_relative: f64,
    /// λ_min(Σ − Σ∞): the LMIs do not force Σ ⪰ Σ∞; reported, not checked.
    pub sigma_minus_stationary_min_eig: f64,
    /// trace Σ (the design variable).
    pub trace_sigma: f64,
    /// trace Σ∞ (the true stationary covariance).
    pub trace_stationary: f64,
    /// The limit part (docs/theory.md (e)); None (and absent from the JSON) when no limit
    /// is active.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitCertificate>,
    /// The robust part (docs/theory.md (g)): the vertex LMIs at every corner of the
    /// uncertainty box; None (and absent from the JSON) for a nominal design.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertices: Option<VertexCertificate>,
}

/// The vertex LMIs of a robust design, judged for the written Y and F: at every corner v,
/// [[λY, G_v], [G_vᵀ, Y]] ⪰ 0 with G_v = A_vY + B_vF, proven by its scaled minimum eigenvalue
/// at or above its rounding bound ([`scaled_psd`]). All of them together prove
/// ρ(A(δ) + B(δ)K) ≤ √λ on the whole box (docs/theory.md (g)).
#[derive(Debug, Clone, Serialize)]
pub struct VertexCertificate {
    /// Whether every corner's check passed.
    pub passed: bool,
    /// The λ the blocks were built with (the design's).
    pub lambda: f64,
    /// One per corner: its index, δ and the check.
    pub corners: Vec<VertexCheck>,
    /// The smallest scaled minimum eigenvalue less its rounding bound over the corners (≥ 0
    /// when all pass), and the corner where it is.
    pub worst_margin: f64,
    /// Index of the corner with [`VertexCertificate::worst_margin`].
    pub worst_corner: usize,
}

/// One corner's vertex LMI.
#[derive(Debug, Clone, Serialize)]
pub struct VertexCheck {
    /// The corner's index (bit i set: parameter i at its upper end).
    pub index: usize,
    /// δ at the corner, per parameter (file order).
    pub delta: Vec<f64>,
    /// ρ(A_v + B_vK): at most √λ when the check passes.
    pub spectral_radius: f64,
    /// λ_min of the scaled block, compared with its rounding bound τ.
    pub check: Check,
}

/// The vertex LMIs of [`VertexCertificate`] for the point (Y, F) and gain K at λ, over the
/// plant's robust corners ([`crate::plant::Plant::robust_corners`]); None for a nominal
/// design. Entry magnitudes: |λY|, (n + m)(|A_v||Y| + |B_v||F|) (a dot product of n + m
/// terms rounds by at most (n + m)ε times the sum of their magnitudes) and |Y|.
pub fn evaluate_vertices(
    plant: &crate::plant::Plant,
    v: &Variables,
    k: &DMatrix<f64>,
    lambda: f64,
    tol: &Tolerances,
) -> Result<Option<VertexCertificate>> {
    let (Some(unc), corners) = (&plant.uncertainty, plant.robust_corners()) else {
        return Ok(None);
    };
    if corners.is_empty() {
        return Ok(None);
    }
    let y = linalg::symmetrize(&v.y);
    let y_abs = y.abs();
    let terms = (plant.n() + plant.m()) as f64;
    let mut out = Vec::new();
    for c in &corners {
        let g = &c.a * &y + &c.b * &v.f;
        let block = linalg::block2(&(&y * lambda), &g, &g.transpose(), &y);
        let g_mag = (c.a.abs() * &y_abs + c.b.abs() * v.f.abs()) * terms;
        let mag = linalg::block2(&(&y_abs * lambda), &g_mag, &g_mag.transpose(), &y_abs);
        let (e, tau) = scaled_psd(&block, &mag, tol.psd_rounding_factor)?;
        let name = format!(
            "vertex LMI at corner {} ({}): scaled min eig",
            c.index,
            unc.describe(&c.delta)
        );
        out.push(VertexCheck {
            index: c.index,
            delta: c.delta.clone(),
            spectral_radius: linalg::spectral_radius(&(&c.a + &c.b * k))?,
            check: Check::new(name, e, Relation::AtLeast, tau - tol.lmi),
        });
    }
    let (worst_corner, worst_margin) = out
        .iter()
        .map(|c| (c.index, c.check.value - c.check.limit))
        .fold((0, f64::INFINITY), |w, c| if c.1 < w.1 { c } else { w });
    Ok(Some(VertexCertificate {
        passed: out.iter().all(|c| c.check.passed),
        lambda,
        corners: out,
        worst_margin,
        worst_corner,
    }))
}

/// The limit part of the certificate (docs/theory.md (e)); None in [`Certificate`] when no
/// limit is active. Every check must pass for the certificate to pass.
#[derive(Debug, Clone, Serialize)]
pub struct LimitCertificate {
    /// Whether every check below passed.
    pub passed: bool,
    /// The plant's input limits ū_i as used, input units (JSON: null for unlimited).
    pub input_limits: Vec<Option<f64>>,
    /// The plant's state limits x̄_j as used, state units (JSON: null for unlimited).
    pub state_limits: Vec<Option<f64>>,
    /// The initial states the guarantee is for.
    pub x0: Vec<Vec<f64>>,
    /// One Check per x0 point: [[1, x0ᵀ], [x0, Y]] ⪰ 0 (scaled min eigenvalue ≥ −tol).
    pub x0_checks: Vec<Check>,
    /// One Check per finite input limit: [[ū_i², f_i], [f_iᵀ, Y]] ⪰ 0 (scaled min
    /// eigenvalue ≥ −tol).
    pub input_checks: Vec<Check>,
    /// One Check per finite state limit: Y_jj ≤ x̄_j², as the scaled min eigenvalue of
    /// [[x̄_j², Y_jj], [Y_jj, Y_jj]], which is 1 − √Y_jj / x̄_j (≥ −tol).
    pub state_checks: Vec<Check>,
    /// The simulated noise-free response from every x0 ([`crate::limits::peaks`]).
    pub peaks: crate::limits::Peaks,
    /// peak |u_i| / ū_i per input (None: unlimited); each must be ≤ 1 + tol.
    pub input_ratios: Vec<Option<f64>>,
    /// peak |x_j| / x̄_j per state (None: unlimited); each must be ≤ 1 + tol.
    pub state_ratios: Vec<Option<f64>>,
    /// The checks of the simulation: one per finite limit (peak/limit ≤ 1 + tol) and one that
    /// every response decayed (so the peaks are those of the whole trajectory).
    pub peak_checks: Vec<Check>,
    /// The limit closest to binding, e.g. "input u (|u| ≤ 10 V): peak/limit 0.998".
    pub tightest: Option<String>,
}

/// The data a point is judged against: the plant's A, B, W and the parameters.
pub struct Problem<'a> {
    /// A (n×n).
    pub a: &'a DMatrix<f64>,
    /// B (n×m).
    pub b: &'a DMatrix<f64>,
    /// W (n×n).
    pub w: &'a DMatrix<f64>,
    /// α.
    pub alpha: f64,
    /// λ.
    pub lambda: f64,
}

/// The limits a point is judged against (docs/theory.md (e)): the plant's limits, its x0
/// set, and the names and units that the messages use.
pub struct LimitProblem<'a> {
    /// ū and x̄ (+∞: unlimited).
    pub limits: &'a crate::limits::Limits,
    /// The initial states.
    pub x0: &'a [DVector<f64>],
    /// Input names.
    pub inputs: &'a [String],
    /// Input units.
    pub input_units: &'a [String],
    /// State names.
    pub states: &'a [String],
    /// State units.
    pub state_units: &'a [String],
}

/// Which limit: input i or state j.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// Input i (|u_i| ≤ ū_i).
    Input(usize),
    /// State j (|x_j| ≤ x̄_j).
    State(usize),
}

impl<'a> LimitProblem<'a> {
    /// The plant's limits; None when no limit is active.
    pub fn of(plant: &'a crate::plant::Plant) -> Option<Self> {
        plant.limits.is_active().then_some(LimitProblem {
            limits: &plant.limits,
            x0: &plant.x0,
            inputs: &plant.inputs,
            input_units: &plant.input_units,
            states: &plant.states,
            state_units: &plant.state_units,
        })
    }

    /// Every finite limit, inputs first.
    pub fn finite(&self) -> Vec<Which> {
        let ins = self.limits.finite_inputs().map(|(i, _)| Which::Input(i));
        ins.chain(self.limits.finite_states().map(|(j, _)| Which::State(j)))
            .collect()
    }

    /// The limit as a reader names it, e.g. "input u (|u| ≤ 10 V)".
    pub fn label(&self, which: Which) -> String {
        let (kind, names, units, values, i) = match which {
            Which::Input(i) => ("input", self.inputs, self.input_units, &self.limits.inputs, i),
            Which::State(j) => ("state", self.states, self.state_units, &self.limits.states, j),
        };
        let name = names.get(i).cloned().unwrap_or_else(|| format!("{}", i + 1));
        let unit = units
            .get(i)
            .filter(|u| !u.is_empty())
            .map(|u| format!(" {u}"))
            .unwrap_or_default();
        format!("{kind} {name} (|{name}| ≤ {}{unit})", values[i])
    }
}

/// The limit part of the certificate for the point `v`, gain K and closed loop A + BK: each
/// limit LMI checked on the point (scaled minimum eigenvalue ≥ −tol.lmi, as (L1)–(L3)), and
/// the noise-free responses from the x0 set simulated ([`crate::limits::peaks`]) and held
/// to peak/limit ≤ 1 + tol.limit_peak, every response decayed.
pub fn evaluate_limits(
    lp: &LimitProblem,
    v: &Variables,
    k: &DMatrix<f64>,
    closed_loop: &DMatrix<f64>,
    tol: &Tolerances,
) -> Result<LimitCertificate> {
    let n = v.y.nrows();
    let bordered = |corner: f64, row: &dyn Fn(usize) -> f64, y: &DMatrix<f64>| {
        DMatrix::from_fn(n + 1, n + 1, |r, c| match (r, c) {
            (0, 0) => corner,
            (0, j) => row(j - 1),
            (i, 0) => row(i - 1),
            (i, j) => y[(i - 1, j - 1)],
        })
    };
    let y_abs = v.y.abs();
    // The block from the written numbers, proven PSD when λ̂_min ≥ τ ([`scaled_psd`]).
    let psd = |name: String, x: DMatrix<f64>, mag: DMatrix<f64>| -> Result<Check> {
        let (e, tau) = scaled_psd(&x, &mag, tol.psd_rounding_factor)?;
        Ok(Check::new(name, e, Relation::AtLeast, tau - tol.lmi))
    };
    let mut x0_checks = Vec::new();
    for (p, x) in lp.x0.iter().enumerate() {
        let name = format!(
            "x0 point {} inside: [[1, x0^T], [x0, Y]] min eigenvalue (scaled)",
            p + 1
        );
        let (blk, mag) = (bordered(1.0, &|j| x[j], &v.y), bordered(1.0, &|j| x[j].abs(), &y_abs));
        x0_checks.push(psd(name, blk, mag)?);
    }
    let mut input_checks = Vec::new();
    for (i, u) in lp.limits.finite_inputs() {
        let name = format!(
            "{}: [[u^2, f_i], [f_i^T, Y]] min eigenvalue (scaled)",
            lp.label(Which::Input(i))
        );
        let blk = bordered(u * u, &|j| v.f[(i, j)], &v.y);
        input_checks.push(psd(name, blk, bordered(u * u, &|j| v.f[(i, j)].abs(), &y_abs))?);
    }
    let mut state_checks = Vec::new();
    for (j, x) in lp.limits.finite_states() {
        let yjj = v.y[(j, j)];
        let blk = DMatrix::from_row_slice(2, 2, &[x * x, yjj, yjj, yjj]);
        let name = format!("{}: Y_jj <= x^2, min eigenvalue (scaled)", lp.label(Which::State(j)));
        state_checks.push(psd(name, blk.clone(), blk.abs())?);
    }
    let peaks = crate::limits::peaks(closed_loop, k, lp.x0);
    let input_ratios = peaks.input_ratios(lp.limits);
    let state_ratios = peaks.state_ratios(lp.limits);
    let mut peak_checks = Vec::new();
    let mut tightest: Option<(f64, String)> = None;
    let ratios = input_ratios.iter().enumerate().map(|(i, r)| (Which::Input(i), r));
    for (which, r) in ratios.chain(state_ratios.iter().enumerate().map(|(j, r)| (Which::State(j), r))) {
        let Some(r) = *r else { continue };
        let label = lp.label(which);
        let name = format!("{label}: simulated noise-free peak/limit");
        peak_checks.push(Check::new(name, r, Relation::AtMost, 1.0 + tol.limit_peak));
        if !tightest.as_ref().is_some_and(|(best, _)| r <= *best) {
            tightest = Some((r, format!("{label}: peak/limit {r:.3}")));
        }
    }
    let mut decay = Check::new(
        "noise-free responses from x0 decayed (steps simulated)",
        peaks.steps as f64,
        Relation::AtMost,
        crate::limits::MAX_STEPS as f64,
    );
    decay.passed = peaks.decayed;
    peak_checks.push(decay);
    let passed = [&x0_checks, &input_checks, &state_checks, &peak_checks]
        .iter()
        .all(|cs| cs.iter().all(|c| c.passed));
    let opt = |v: &[f64]| v.iter().map(|x| x.is_finite().then_some(*x)).collect();
    Ok(LimitCertificate {
        passed,
        input_limits: opt(&lp.limits.inputs),
        state_limits: opt(&lp.limits.states),
        x0: lp.x0.iter().map(|x| x.iter().copied().collect()).collect(),
        x0_checks,
        input_checks,
        state_checks,
        peaks,
        input_ratios,
        state_ratios,
        peak_checks,
        tightest: tightest.map(|t| t.1),
    })
}

/// The certificate and the quantities derived on the way.
pub struct Evaluation {
    /// The certificate.
    pub certificate: Certificate,
    /// A + BK.
    pub closed_loop: DMatrix<f64>,
    /// Eigenvalues of A + BK.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Σ∞ (NaN when A + BK is not stable).
    pub stationary_covariance: DMatrix<f64>,
}

/// The default [`Tolerances::psd_rounding_factor`].
pub const DEFAULT_PSD_ROUNDING: f64 = 10.0;

/// The floating-point bound τ = (c·d + 3)·ε·‖|X|‖_F on |λ̂_min − λ_min| for a symmetric d×d
/// matrix X formed in floating point from exact numbers, `mag_fro` = ‖|X|‖_F with |X| the
/// entrywise sum of the magnitudes of the terms forming each entry (e.g. |Y| + 2α|Σ| for
/// Z = Y − 2αΣ). By Weyl's theorem the computed smallest eigenvalue is within ‖E‖₂ of the
/// exact one for any symmetric perturbation E; here E is the formation and scaling error
/// (at most three roundings per entry, ≤ 3ε|X| entrywise) plus the symmetric eigensolver's
/// backward error (≤ c·d·ε·‖X‖₂ for Householder tridiagonalisation and implicit QR), and
/// ‖·‖₂ ≤ ‖·‖_F. So λ̂_min ≥ τ proves λ_min ≥ 0 for the exact matrix, up to the constant
/// c of the backward-error model ([`Tolerances::psd_rounding_factor`]).
pub fn rounding_bound(mag_fro: f64, d: usize, c: f64) -> f64 {
    (c * d as f64 + 3.0) * linalg::EPS * mag_fro
}

/// (λ̂_min(D^-½ X D^-½), τ) for the symmetric block X with entry magnitudes `mag` (as in
/// [`rounding_bound`]), D = diag(X) (each entry floored at 1e-300·max diag, so a zero or
/// negative diagonal entry shows as a large negative value): the block in the units that
/// give it a unit diagonal, invariant under X → TXTᵀ for diagonal T (a change of units, e.g.
/// the balancing). λ̂ ≥ τ proves the exact block positive semidefinite.
pub fn scaled_psd(x: &DMatrix<f64>, mag: &DMatrix<f64>, c: f64) -> Result<(f64, f64)> {
    let n = x.nrows();
    let dmax = (0..n).map(|i| x[(i, i)]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    let d: Vec<f64> = (0..n).map(|i| 1.0 / x[(i, i)].max(1e-300 * dmax).sqrt()).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| x[(i, j)] * d[i] * d[j]);
    let mag = DMatrix::from_fn(n, n, |i, j| mag[(i, j)] * d[i] * d[j]);
    Ok((linalg::min_eigenvalue_sym(&scaled)?, rounding_bound(mag.norm(), n, c)))
}

/// max over the matrices of ‖X − Xᵀ‖_F / ‖X‖_F (0 for zero matrices).
fn asymmetry(xs: &[&DMatrix<f64>]) -> f64 {
    xs.iter()
        .map(|x| (*x - x.transpose()).norm() / x.norm().max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max)
}

/// The three LMI blocks of Theorem 1 at a point, each with its entry magnitudes (the
/// sum of |terms| forming each entry, for [`rounding_bound`]).
fn blocks(pb: &Problem, v: &Variables) -> [(DMatrix<f64>, DMatrix<f64>); 3] {
    let z = &v.y - &v.sigma * (2.0 * pb.alpha);
    let (y, s, m) = (v.y.abs(), v.sigma.abs(), v.m.abs());
    let zm = &y + &s * (2.0 * pb.alpha);
    [
        (
            linalg::block2(&(&v.y * pb.lambda), &z, &z, &v.y),
            linalg::block2(&(&y * pb.lambda), &zm, &zm, &y),
        ),
        (
            linalg::block2(&(&v.sigma - pb.w), &z, &z, &v.m),
            linalg::block2(&(&s + pb.w.abs()), &zm, &zm, &m),
        ),
        (
            linalg::block2(&v.m, &v.y, &v.y, &v.sigma),
            linalg::block2(&m, &y, &y, &s),
        ),
    ]
}

/// The equality residual, scaled LMI minimum eigenvalues and asymmetry of a point as it is.
/// `c` is [`Tolerances::psd_rounding_factor`].
pub fn residuals(pb: &Problem, v: &Variables, c: f64) -> Result<Residuals> {
    let fro = |x: &DMatrix<f64>| x.norm();
    let (a, b) = (pb.a, pb.b);
    let resid = a * &v.y + b * &v.f - &v.y + &v.sigma * (2.0 * pb.alpha);
    let scale = fro(a) * fro(&v.y) + fro(b) * fro(&v.f) + fro(&v.y) + 2.0 * pb.alpha * fro(&v.sigma);
    let (mut lmi, mut rounding) = ([0.0; 3], [0.0; 3]);
    for (i, (blk, mag)) in blocks(pb, v).iter().enumerate() {
        (lmi[i], rounding[i]) = scaled_psd(blk, mag, c)?;
    }
    Ok(Residuals {
        equality_residual: fro(&resid) / scale.max(f64::MIN_POSITIVE),
        lmi_min_eig_scaled: lmi,
        lmi_rounding: rounding,
        asymmetry: asymmetry(&[&v.y, &v.sigma, &v.m]),
    })
}

/// Eigenvalues of ΣP (as L⁻¹ΣL⁻ᵀ, Y = LLᵀ, ascending) and the symmetric-basis error
/// ‖L⁻¹ A_cl L − (I − 2α L⁻¹ΣL⁻ᵀ)‖₂; NaN where Y has no Cholesky factor.
fn symmetric_basis(y: &DMatrix<f64>, sigma: &DMatrix<f64>, acl: &DMatrix<f64>, alpha: f64) -> Result<(Vec<f64>, f64)> {
    let n = y.nrows();
    let nan = Ok((vec![f64::NAN; n], f64::NAN));
    let Some(ch) = nalgebra::Cholesky::new(linalg::symmetrize(y)) else {
        return nan;
    };
    let l = ch.l();
    let Some(li) = l.clone().try_inverse() else {
        return nan;
    };
    let sym = &li * sigma * li.transpose();
    if !linalg::all_finite(&sym) {
        return nan;
    }
    let diff = &li * acl * &l - (DMatrix::identity(n, n) - &sym * (2.0 * alpha));
    let err = if linalg::all_finite(&diff) {
        linalg::norm2(&diff)?
    } else {
        f64::NAN
    };
    Ok((linalg::sym_eigenvalues(&sym)?.iter().copied().collect(), err))
}

/// Checks Theorem 1's constraints on the point as given (asymmetry included), F = KY,
/// ρ(A+BK) ≤ √λ with a real spectrum, the identity A+BK = I − 2αΣP in the symmetric basis,
/// Theorem 2's α < 1/ρ(ΣP), and computes the true stationary covariance Σ∞. Numerical
/// failures inside (e.g. an unstable closed loop for Σ∞) fail the certificate.
pub fn evaluate(pb: &Problem, v: &Variables, k: &DMatrix<f64>, tol: &Tolerances) -> Result<Evaluation> {
    evaluate_with_limits(pb, None, v, k, tol)
}

/// The closed loop's spectrum against Theorem 1's identity A + BK = I − 2αΣP.
struct Spectrum {
    closed_loop: DMatrix<f64>,
    eigenvalues: Vec<Complex<f64>>,
    spectral_radius: f64,
    max_imag: f64,
    /// Eigenvalues of ΣP, ascending, and ρ(ΣP).
    sigma_p: Vec<f64>,
    rho_sigma_p: f64,
    /// ‖L⁻¹ A_cl L − (I − 2α L⁻¹ΣL⁻ᵀ)‖₂, Y = LLᵀ.
    basis_error: f64,
    /// max |λᵢ(A+BK) − (1 − 2α λᵢ(ΣP))| after sorting, and the limit it is held to.
    identity_error: f64,
    identity_limit: f64,
    /// The Bauer–Fike bound on the error of A+BK's computed eigenvalues (see
    /// [`Tolerances::eigen_identity`]).
    eigen_rounding: f64,
}

/// [`Spectrum`] of A + BK at the point, with the eigenvalue-identity limit of
/// [`Tolerances::eigen_identity`]. The eigenvalues are those of D⁻¹(A+BK)D, D the powers of
/// two nearest √diag(Y) (an exact similarity), whose eigenvector matrix D⁻¹Y^½Q has
/// condition number √κ₂(D⁻¹YD⁻¹): the Bauer–Fike bound then does not grow with the plant's
/// units.
fn spectrum(pb: &Problem, v: &Variables, k: &DMatrix<f64>, tol: &Tolerances) -> Result<Spectrum> {
    let closed_loop = pb.a + pb.b * k;
    let n = closed_loop.nrows();
    let d: Vec<f64> = (0..n)
        .map(|i| match v.y[(i, i)] {
            y if y > 0.0 && y.is_finite() => 2f64.powi(((0.5 * y.log2()).round() as i32).clamp(-1000, 1000)),
            _ => 1.0,
        })
        .collect();
    let scaled_loop = DMatrix::from_fn(n, n, |i, j| closed_loop[(i, j)] / d[i] * d[j]);
    let scaled_y = DMatrix::from_fn(n, n, |i, j| v.y[(i, j)] / (d[i] * d[j]));
    let y_eigs = linalg::sym_eigenvalues(&scaled_y)?;
    let scaled_condition = y_eigs[n - 1] / y_eigs[0];
    let eigenvalues = linalg::eigenvalues(&scaled_loop)?;
    let spectral_radius = eigenvalues.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let max_imag = eigenvalues.iter().map(|z| z.im.abs()).fold(0.0, f64::max);
    let (sigma_p, basis_error) = symmetric_basis(&v.y, &v.sigma, &closed_loop, pb.alpha)?;
    let rho_sigma_p = sigma_p.iter().fold(0.0f64, |acc, x| acc.max(x.abs()));
    let mut predicted: Vec<f64> = sigma_p.iter().map(|mu| 1.0 - 2.0 * pb.alpha * mu).collect();
    predicted.sort_by(f64::total_cmp);
    let mut actual = eigenvalues.clone();
    actual.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    let identity_error = actual
        .iter()
        .zip(&predicted)
        .map(|(z, p)| (z - Complex::new(*p, 0.0)).norm())
        .fold(0.0, f64::max);
    let eigen_rounding =
        tol.eigen_rounding_factor * linalg::EPS * scaled_condition.abs().sqrt() * linalg::norm2(&scaled_loop)?.max(1.0);
    // Bauer–Fike in the basis L (Y = LLᵀ): L⁻¹(A+BK)L = S + E with S = I − 2αL⁻¹ΣL⁻ᵀ
    // symmetric, so every eigenvalue of A+BK is within ‖E‖₂ (the basis error) of one of S.
    let identity_limit = tol.eigen_identity + eigen_rounding + basis_error;
    Ok(Spectrum {
        closed_loop,
        eigenvalues,
        spectral_radius,
        max_imag,
        sigma_p,
        rho_sigma_p,
        basis_error,
        identity_error,
        identity_limit,
        eigen_rounding,
    })
}

/// The checks of Theorem 1 and Theorem 2 on the point (in the order the reports print
/// them), from its residuals, F = KY consistency, λ_min(Y), the spectrum and whether Σ∞
/// exists.
fn theorem_checks(
    pb: &Problem,
    raw: &Residuals,
    gain_consistency: f64,
    (y_min_eig, y_rounding): (f64, f64),
    sp: &Spectrum,
    stationary_exists: bool,
    tol: &Tolerances,
) -> Vec<Check> {
    use Relation::*;
    let mut eigen_check = Check::new(
        "eig(A+BK) = 1 - 2 alpha eig(Sigma P): max error",
        sp.identity_error,
        AtMost,
        sp.identity_limit,
    );
    // A limit beyond a fraction of the eigenvalues it guards cannot tell a right spectrum
    // from a wrong one: say so (κ(Y) and the basis error are reported beside it).
    // An uninformative check proves nothing, so it does not pass.
    if sp.identity_limit.is_nan() || sp.identity_limit > tol.informative_fraction * sp.spectral_radius {
        eigen_check.informative = false;
        eigen_check.passed = false;
    }
    let [l1, l2, l3] = raw.lmi_min_eig_scaled;
    let [t1, t2, t3] = raw.lmi_rounding.map(|t| t - tol.lmi);
    let rho = sp.spectral_radius;
    let mut stationary = Check::new("stationary covariance exists (rho < 1)", rho, Below, 1.0);
    stationary.passed &= stationary_exists;
    vec![
        Check::new(
            "equality residual (relative)",
            raw.equality_residual,
            AtMost,
            tol.equality,
        ),
        Check::new("LMI 1 [[λY, Z], [Z, Y]] min eigenvalue (scaled)", l1, AtLeast, t1),
        Check::new("LMI 2 [[Σ−W, Z], [Z, M]] min eigenvalue (scaled)", l2, AtLeast, t2),
        Check::new("LMI 3 [[M, Y], [Y, Σ]] min eigenvalue (scaled)", l3, AtLeast, t3),
        Check::new(
            "Y, Sigma, M symmetric: max ||X - X^T||/||X||",
            raw.asymmetry,
            AtMost,
            tol.symmetry,
        ),
        Check::new(
            "F = K Y: ||F - K Y||/(||K|| ||Y||)",
            gain_consistency,
            AtMost,
            tol.gain_consistency,
        ),
        Check::new(
            "Y positive definite: min eigenvalue (scaled)",
            y_min_eig,
            AtLeast,
            y_rounding,
        ),
        Check::new(
            "spectral radius of A+BK vs sqrt(lambda)",
            rho,
            AtMost,
            pb.lambda.sqrt() + tol.spectral_radius - sp.eigen_rounding,
        ),
        Check::new(
            "real spectrum: max |Im eig(A+BK)|",
            sp.max_imag,
            AtMost,
            tol.imaginary * rho.max(1.0),
        ),
        eigen_check,
        Check::new("Theorem 2: alpha * rho(Sigma P)", pb.alpha * sp.rho_sigma_p, Below, 1.0),
        stationary,
    ]
}

/// [`evaluate`], and with `limits` the limit part ([`evaluate_limits`]) in
/// [`Certificate::limits`]; the certificate passes only if that passes too.
pub fn evaluate_with_limits(
    pb: &Problem,
    limits: Option<&LimitProblem>,
    v: &Variables,
    k: &DMatrix<f64>,
    tol: &Tolerances,
) -> Result<Evaluation> {
    let n = pb.a.nrows();
    let (s, w) = (&v.sigma, pb.w);
    let raw = residuals(pb, v, tol.psd_rounding_factor)?;
    let mut lmi_min_eig = [0.0; 3];
    for (slot, (blk, _)) in lmi_min_eig.iter_mut().zip(blocks(pb, v)) {
        *slot = linalg::min_eigenvalue_sym(&blk)?;
    }
    let gain_consistency = (&v.f - k * &v.y).norm() / (k.norm() * v.y.norm()).max(f64::MIN_POSITIVE);
    let y_eigs = linalg::sym_eigenvalues(&v.y)?;
    let (y_min_eig, y_condition) = (y_eigs[0], y_eigs[n - 1] / y_eigs[0]);
    let y_scaled = scaled_psd(&v.y, &v.y.abs(), tol.psd_rounding_factor)?;
    let sp = spectrum(pb, v, k, tol)?;
    let stationary = linalg::dlyap(&sp.closed_loop, w).unwrap_or_else(|_| DMatrix::from_element(n, n, f64::NAN));
    let sigma_minus_min = match linalg::all_finite(&stationary) {
        true => linalg::min_eigenvalue_sym(&(s - &stationary))?,
        false => f64::NAN,
    };
    let checks = theorem_checks(
        pb,
        &raw,
        gain_consistency,
        y_scaled,
        &sp,
        linalg::all_finite(&stationary),
        tol,
    );
    let limits = match limits {
        Some(lp) => Some(evaluate_limits(lp, v, k, &sp.closed_loop, tol)?),
        None => None,
    };
    let passed = checks.iter().all(|c| c.passed) && limits.as_ref().map_or(true, |l| l.passed);
    Ok(Evaluation {
        certificate: Certificate {
            passed,
            checks,
            equality_residual: raw.equality_residual,
            lmi_min_eig_scaled: raw.lmi_min_eig_scaled,
            lmi_rounding: raw.lmi_rounding,
            lmi_min_eig,
            before_polish: None,
            asymmetry: raw.asymmetry,
            gain_consistency,
            y_min_eig,
            spectral_radius: sp.spectral_radius,
            sqrt_lambda: pb.lambda.sqrt(),
            max_imag_closed_loop: sp.max_imag,
            eigen_identity_basis_error: sp.basis_error,
            eigen_identity_error: sp.identity_error,
            eigen_identity_limit: sp.identity_limit,
            y_condition,
            rho_sigma_p: sp.rho_sigma_p,
            alpha_bound: 1.0 / sp.rho_sigma_p,
            alpha_margin: pb.alpha * sp.rho_sigma_p,
            sigma_p_eigenvalues: sp.sigma_p,
            sigma_vs_stationary_relative: (s - &stationary).norm() / stationary.norm(),
            sigma_minus_stationary_min_eig: sigma_minus_min,
            trace_sigma: s.trace(),
            trace_stationary: stationary.trace(),
            limits,
            vertices: None,
        },
        closed_loop: sp.closed_loop,
        eigenvalues: sp.eigenvalues,
        stationary_covariance: stationary,
    })
}

impl Certificate {
    /// The failed checks, one phrase each, for an error message.
    pub fn failures(&self) -> String {
        let limit_checks = self.limits.iter().flat_map(|l| {
            l.x0_checks
                .iter()
                .chain(&l.input_checks)
                .chain(&l.state_checks)
                .chain(&l.peak_checks)
        });
        let vertex_checks = self.vertices.iter().flat_map(|v| v.corners.iter().map(|c| &c.check));
        self.checks
            .iter()
            .chain(limit_checks)
            .chain(vertex_checks)
            .filter(|c| !c.passed)
            .map(|c| format!("{} = {:.3e} (needs {} {:.3e})", c.name, c.value, c.relation, c.limit))
            .collect::<Vec<_>>()
            .join("; ")
    }
}
