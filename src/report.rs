//! The typed reports ngdctl writes as JSON: each is a `Serialize` struct whose fields, with
//! their doc comments, are the schema of a `summary.json` or `--format json` document
//! (docs/outputs.md describes the same fields). Reports only describe results computed in
//! the layers below; `export::json` turns them into text.
//!
//! Matrices serialise as arrays of rows, eigenvalues as `{re, im, abs}`, and non-finite
//! numbers (an infinite condition number) as `null`.

use crate::c2d::Discretisation;
use crate::controllability::{Analysis, ModeClass};
use crate::linalg::PBH_TOL;
use crate::ngd::certificate::Certificate;
use crate::ngd::sdp::Formulation;
use crate::ngd::{Attempt, MinLambda, MinLambdaKind, NgdDesign, Status as AttemptStatus, Step};
use crate::plant::{Plant, UNIT_CIRCLE_TOL};
use crate::riccati::{DareStats, LqrDesign, LqrWeights};
use crate::weights::WeightSpec;
use nalgebra::{Complex, DMatrix};
use serde::{Serialize, Serializer};

/// Serialises a matrix as an array of rows.
pub fn rows<S: Serializer>(m: &DMatrix<f64>, s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(m.row_iter().map(|r| r.iter().copied().collect::<Vec<f64>>()))
}

/// Serialises a vector as an array of numbers.
pub fn vector<S: Serializer>(v: &nalgebra::DVector<f64>, s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter())
}

/// One eigenvalue z.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Eigenvalue {
    /// Re z.
    pub re: f64,
    /// Im z.
    pub im: f64,
    /// |z|.
    pub abs: f64,
}

impl Eigenvalue {
    /// The report of every eigenvalue in `eigs`, in the given order.
    pub fn all(eigs: &[Complex<f64>]) -> Vec<Eigenvalue> {
        eigs.iter().map(|&z| Eigenvalue::from(z)).collect()
    }
}

impl From<Complex<f64>> for Eigenvalue {
    fn from(z: Complex<f64>) -> Self {
        Eigenvalue {
            re: z.re,
            im: z.im,
            abs: z.norm(),
        }
    }
}

/// The keys every document starts with.
#[derive(Debug, Clone, Serialize)]
pub struct Envelope {
    /// The ngdctl version that wrote the document.
    pub ngdctl_version: &'static str,
    /// The command that produced it (`plant check`, `plant new`, …).
    pub command: &'static str,
}

impl Envelope {
    /// The envelope of `command` for this build.
    pub fn new(command: &'static str) -> Self {
        Envelope {
            ngdctl_version: env!("CARGO_PKG_VERSION"),
            command,
        }
    }
}

/// How the file gave the model.
#[derive(Debug, Clone, Copy, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TimeDomain {
    /// x[k+1] = A x[k] + B u[k] + w[k].
    Discrete,
    /// dx/dt = Ac x + Bc u + w(t), discretised by zero-order hold.
    Continuous,
}

impl TimeDomain {
    /// The domain the plant file was written in.
    pub fn of(plant: &Plant) -> Self {
        match plant.discretisation {
            Some(_) => TimeDomain::Continuous,
            None => TimeDomain::Discrete,
        }
    }
}

/// The discrete-time model x[k+1] = A x[k] + B u[k] + w[k], w ~ N(0, W), every result uses.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Model<'a> {
    /// A (n×n).
    #[serde(rename = "A", serialize_with = "rows")]
    pub a: &'a DMatrix<f64>,
    /// B (n×m).
    #[serde(rename = "B", serialize_with = "rows")]
    pub b: &'a DMatrix<f64>,
    /// W (n×n), the per-step noise covariance.
    #[serde(rename = "W", serialize_with = "rows")]
    pub w: &'a DMatrix<f64>,
}

impl<'a> Model<'a> {
    /// The discrete model of `plant`.
    pub fn of(plant: &'a Plant) -> Self {
        Model {
            a: &plant.a,
            b: &plant.b,
            w: &plant.w,
        }
    }
}

/// The continuous-time model of a `time = "continuous"` file and its discretisation.
#[derive(Debug, Clone, Serialize)]
pub struct DiscretisationReport<'a> {
    /// How u is held between samples (`zoh`).
    pub method: &'static str,
    /// How the per-step noise covariance W was computed (`van_loan`).
    pub noise_method: &'static str,
    /// Interval halvings k: Van Loan over Ts/2ᵏ, then k doublings (0: one step).
    pub noise_doublings: u32,
    /// Ts in seconds.
    pub sample_time: f64,
    /// The given Ac (1/s).
    #[serde(rename = "A_continuous", serialize_with = "rows")]
    pub a_continuous: &'a DMatrix<f64>,
    /// The given Bc.
    #[serde(rename = "B_continuous", serialize_with = "rows")]
    pub b_continuous: &'a DMatrix<f64>,
    /// The given noise intensity Wc (state unit² per second).
    #[serde(rename = "W_intensity", serialize_with = "rows")]
    pub w_intensity: &'a DMatrix<f64>,
    /// The discrete A = e^(Ac Ts), B and W every result uses.
    #[serde(flatten)]
    pub discrete: Model<'a>,
}

/// The plant block of every document.
#[derive(Debug, Clone, Serialize)]
pub struct PlantReport<'a> {
    /// Short filesystem-safe name (the default output folder).
    pub name: &'a str,
    /// The file it came from, or `<bundled qube_servo2>`.
    pub origin: &'a str,
    /// The file's description, if any.
    pub description: Option<&'a str>,
    /// How the file gave the model.
    pub time: TimeDomain,
    /// Number of states.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// Ts in seconds.
    pub sample_time: f64,
    /// State names.
    pub states: &'a [String],
    /// Input names.
    pub inputs: &'a [String],
    /// State units (empty strings where none were given).
    pub state_units: &'a [String],
    /// Input units.
    pub input_units: &'a [String],
    /// Initial state of the noise-free trajectories.
    #[serde(serialize_with = "vector")]
    pub x0: &'a nalgebra::DVector<f64>,
    /// Non-fatal findings of validation.
    pub warnings: &'a [String],
    /// For a continuous-time file: the given model and how it was discretised; else null.
    pub discretisation: Option<DiscretisationReport<'a>>,
}

impl<'a> PlantReport<'a> {
    /// The report of a validated plant.
    pub fn new(plant: &'a Plant) -> Self {
        let discretisation = plant
            .discretisation
            .as_ref()
            .map(|d: &'a Discretisation| DiscretisationReport {
                method: Discretisation::METHOD,
                noise_method: Discretisation::NOISE_METHOD,
                noise_doublings: d.noise_doublings,
                sample_time: plant.sample_time,
                a_continuous: &d.ac,
                b_continuous: &d.bc,
                w_intensity: &d.wc,
                discrete: Model::of(plant),
            });
        PlantReport {
            name: &plant.name,
            origin: &plant.origin,
            description: plant.description.as_deref(),
            time: TimeDomain::of(plant),
            n: plant.n(),
            m: plant.m(),
            sample_time: plant.sample_time,
            states: &plant.states,
            inputs: &plant.inputs,
            state_units: &plant.state_units,
            input_units: &plant.input_units,
            x0: &plant.x0[0],
            warnings: &plant.warnings,
            discretisation,
        }
    }
}

/// One open-loop mode in `plant check`.
#[derive(Debug, Clone, Serialize)]
pub struct ModeReport {
    /// The eigenvalue z of A.
    #[serde(flatten)]
    pub eigenvalue: Eigenvalue,
    /// Where z lies relative to the unit circle.
    pub class: ModeClass,
    /// PBH margin σ_min([A − zI, B]) / max(1, ‖[A B]‖₂); uncontrollable at or below 1e-9.
    pub pbh_relative_sigma_min: f64,
}

/// The `open_loop` block of `plant check`.
#[derive(Debug, Clone, Serialize)]
pub struct OpenLoopReport {
    /// Every mode of A.
    pub eigenvalues: Vec<ModeReport>,
    /// ρ(A).
    pub spectral_radius: f64,
    /// Number of unstable modes.
    pub unstable: usize,
    /// Number of modes on the unit circle.
    pub marginal: usize,
    /// Number of stable modes.
    pub stable: usize,
    /// The tolerance of the classes around |z| = 1.
    pub unit_circle_tolerance: f64,
    /// Eigenvalues s of Ac (1/s) for a continuous-time file; else null.
    pub continuous_eigenvalues: Option<Vec<Eigenvalue>>,
}

/// The `controllability` block of `plant check`.
#[derive(Debug, Clone, Serialize)]
pub struct ControllabilityReport {
    /// Which matrix the rank and condition number are of.
    pub matrix: &'static str,
    /// Its numerical rank (null when it overflows).
    pub rank: Option<usize>,
    /// Number of states.
    pub n: usize,
    /// σ₁/σₙ (null when infinite or when the matrix overflows).
    pub condition_number: Option<f64>,
    /// Its singular values, descending (null when it overflows).
    pub singular_values: Option<Vec<f64>>,
    /// The relative PBH tolerance.
    pub pbh_tolerance: f64,
    /// Every mode passes PBH.
    pub controllable: bool,
    /// Every unstable or marginal mode passes PBH (always true for a valid plant).
    pub stabilizable: bool,
    /// The modes at or below the PBH tolerance.
    pub uncontrollable_modes: Vec<Eigenvalue>,
}

/// The `noise` block of `plant check`.
#[derive(Debug, Clone, Serialize)]
pub struct NoiseReport {
    /// λ_min(W).
    pub covariance_min_eigenvalue: f64,
    /// λ_max(W).
    pub covariance_max_eigenvalue: f64,
    /// λ_max/λ_min of W (null when infinite).
    pub covariance_condition_number: f64,
    /// λ_min(Wc) for a continuous-time file; else null.
    pub intensity_min_eigenvalue: Option<f64>,
    /// λ_max(Wc) for a continuous-time file; else null.
    pub intensity_max_eigenvalue: Option<f64>,
}

/// The `plant check --format json` document.
#[derive(Debug, Clone, Serialize)]
pub struct PlantCheckReport<'a> {
    /// Version and command.
    #[serde(flatten)]
    pub envelope: Envelope,
    /// Always true: an invalid file is an error, not a report.
    pub valid: bool,
    /// The plant.
    pub plant: PlantReport<'a>,
    /// The discrete A, B and W.
    #[serde(flatten)]
    pub model: Model<'a>,
    /// Open-loop modes.
    pub open_loop: OpenLoopReport,
    /// Controllability of (A, B).
    pub controllability: ControllabilityReport,
    /// Spectrum of the noise.
    pub noise: NoiseReport,
    /// Validation's and the analysis' warnings.
    pub warnings: &'a [String],
    /// The file's input and state limits and its x0 set, when some limit is finite (the key
    /// is absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsReport<'a>>,
}

impl<'a> PlantCheckReport<'a> {
    /// The report of `plant` and its analysis.
    pub fn new(plant: &'a Plant, r: &'a Analysis) -> Self {
        let c = &r.controllability;
        let eigenvalues = c
            .modes
            .iter()
            .map(|m| ModeReport {
                eigenvalue: m.eigenvalue.into(),
                class: ModeClass::of(m.eigenvalue),
                pbh_relative_sigma_min: m.relative_sigma_min,
            })
            .collect();
        let uncontrollable: Vec<Complex<f64>> = c.uncontrollable.iter().map(|m| m.eigenvalue).collect();
        PlantCheckReport {
            envelope: Envelope::new("plant check"),
            valid: true,
            plant: PlantReport::new(plant),
            model: Model::of(plant),
            open_loop: OpenLoopReport {
                eigenvalues,
                spectral_radius: r.spectral_radius(),
                unstable: r.count(ModeClass::Unstable),
                marginal: r.count(ModeClass::Marginal),
                stable: r.count(ModeClass::Stable),
                unit_circle_tolerance: UNIT_CIRCLE_TOL,
                continuous_eigenvalues: r.continuous_eigenvalues.as_deref().map(Eigenvalue::all),
            },
            controllability: ControllabilityReport {
                matrix: "[B, AB, ..., A^(n-1) B]",
                rank: c.rank,
                n: plant.n(),
                condition_number: c.condition,
                singular_values: c.singular_values.clone(),
                pbh_tolerance: PBH_TOL,
                controllable: c.uncontrollable.is_empty(),
                stabilizable: true,
                uncontrollable_modes: Eigenvalue::all(&uncontrollable),
            },
            noise: NoiseReport {
                covariance_min_eigenvalue: r.noise.min,
                covariance_max_eigenvalue: r.noise.max,
                covariance_condition_number: r.noise.condition,
                intensity_min_eigenvalue: r.intensity.map(|i| i.min),
                intensity_max_eigenvalue: r.intensity.map(|i| i.max),
            },
            warnings: &r.warnings,
            limits: LimitsReport::of(plant),
        }
    }
}

/// The `plant new --format json` document.
#[derive(Debug, Clone, Serialize)]
pub struct PlantNewReport<'a> {
    /// Version and command.
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The file written.
    pub file: &'a str,
    /// The template's plant name.
    pub name: &'a str,
    /// Whether the template gives discrete- or continuous-time matrices.
    pub time: TimeDomain,
    /// Number of states.
    pub n: usize,
    /// Number of inputs.
    pub m: usize,
    /// Ts in seconds.
    pub sample_time: f64,
}

/// The sentence every limit report carries (docs/theory.md (e)).
pub const LIMIT_GUARANTEE: &str =
    "the limits hold for the noise-free response from the x0 set; with noise they are not guaranteed";

/// A peak/limit ratio above 1 + this is a violation: the certificate's own tolerance on
/// the simulated peaks, so a certified design is never reported as violating.
pub fn limit_ratio_tol() -> f64 {
    crate::ngd::certificate::Tolerances::default().limit_peak
}

/// A list of limits for JSON: `null` where unlimited.
pub fn finite_or_null(v: &[f64]) -> Vec<Option<f64>> {
    v.iter().map(|x| x.is_finite().then_some(*x)).collect()
}

/// The limits in force (the plant file's, overridden by `--u-max` / `--x-max`) and the x0
/// set they are guaranteed from: the `limits` block of a summary when some limit is finite.
#[derive(Debug, Clone, Serialize)]
pub struct LimitsReport<'a> {
    /// ū_i per input in input units; null = unlimited.
    pub input_limits: Vec<Option<f64>>,
    /// x̄_j per state in state units; null = unlimited.
    pub state_limits: Vec<Option<f64>>,
    /// Input units (as in the plant block).
    pub input_units: &'a [String],
    /// State units.
    pub state_units: &'a [String],
    /// The initial states (the vertices of the set) the guarantee is for.
    pub x0: Vec<Vec<f64>>,
    /// What is guaranteed: [`LIMIT_GUARANTEE`].
    pub guarantee: &'static str,
}

impl<'a> LimitsReport<'a> {
    /// The report of `plant`'s limits; None when no limit is finite.
    pub fn of(plant: &'a Plant) -> Option<Self> {
        plant.limits.is_active().then(|| LimitsReport {
            input_limits: finite_or_null(&plant.limits.inputs),
            state_limits: finite_or_null(&plant.limits.states),
            input_units: &plant.input_units,
            state_units: &plant.state_units,
            x0: plant.x0.iter().map(|x| x.iter().copied().collect()).collect(),
            guarantee: LIMIT_GUARANTEE,
        })
    }
}

/// One controller's noise-free response from the x0 set against the limits
/// ([`crate::limits::peaks`]), and with `--noise` how often the noisy runs leave them.
#[derive(Debug, Clone, Serialize)]
pub struct LimitUseReport {
    /// max over the x0 set and k ≥ 0 of |u_i[k]|, per input (input units).
    pub peak_abs_input: Vec<f64>,
    /// max over the x0 set and k ≥ 0 of |x_j[k]|, per state (state units).
    pub peak_abs_state: Vec<f64>,
    /// peak/limit per input; null where unlimited.
    pub input_ratios: Vec<Option<f64>>,
    /// peak/limit per state; null where unlimited.
    pub state_ratios: Vec<Option<f64>>,
    /// Whether some ratio exceeds 1 (by more than [`limit_ratio_tol`]).
    pub violates: bool,
    /// One entry per exceeded limit, e.g. `u: 2.1× the limit`.
    pub violations: Vec<String>,
    /// Steps simulated from each x0 (until the response decayed by 1e-12).
    pub steps: usize,
    /// Whether every response decayed (false: a slow or unstable loop; peaks are then of the
    /// simulated horizon only).
    pub decayed: bool,
    /// With `--noise`: the fraction of samples of the noise runs (over runs and k = 0..=N)
    /// with some |u_i| > ū_i or |x_j| > x̄_j: outside the noise-free guarantee. Else null.
    pub noise_fraction_outside: Option<f64>,
}

impl LimitUseReport {
    /// The report of `peaks` against `plant`'s limits.
    pub fn new(plant: &Plant, peaks: &crate::limits::Peaks, noise_fraction_outside: Option<f64>) -> Self {
        let input_ratios = peaks.input_ratios(&plant.limits);
        let state_ratios = peaks.state_ratios(&plant.limits);
        let violations: Vec<String> = plant
            .inputs
            .iter()
            .zip(&input_ratios)
            .chain(plant.states.iter().zip(&state_ratios))
            .filter_map(|(name, r)| {
                r.filter(|r| *r > 1.0 + limit_ratio_tol())
                    .map(|r| format!("{name}: {}× the limit", crate::format::short(r)))
            })
            .collect();
        LimitUseReport {
            peak_abs_input: peaks.inputs.clone(),
            peak_abs_state: peaks.states.clone(),
            input_ratios,
            state_ratios,
            violates: !violations.is_empty(),
            violations,
            steps: peaks.steps,
            decayed: peaks.decayed,
            noise_fraction_outside,
        }
    }

    /// The largest input and state ratio (None when no input / state is limited).
    pub fn max_ratios(&self) -> (Option<f64>, Option<f64>) {
        let max = |v: &[Option<f64>]| v.iter().flatten().copied().reduce(f64::max);
        (max(&self.input_ratios), max(&self.state_ratios))
    }
}

/// `lambda_min_bisection` of a `design --lambda min` summary: what the bisection on λ found.
#[derive(Debug, Clone, Serialize)]
pub struct MinLambdaReport<'a> {
    /// The λ of the design returned: the tightest λ its gain certifies at (ρ(A+BK)² rounded
    /// up to `digits` significant digits, re-certified), or the bisection's end rounded up.
    pub upper: f64,
    /// The largest λ below `upper` at which the bisection found no design (null when the
    /// gain certifies at or below every such λ). Not a proof of infeasibility unless
    /// `lower_proven`.
    pub lower: Option<f64>,
    /// Whether no design exists at `lower`, proven by the theory (`lower_proof`); false:
    /// `lower` is only where no solve certified.
    pub lower_proven: bool,
    /// The proof, when `lower_proven` (an uncontrollable mode outside √lower).
    pub lower_proof: Option<&'a str>,
    /// Where the bisection's last solve found no design (its bracket's lower end).
    pub bisection_lower: f64,
    /// The λ the bisection's design was solved at, before the tightening.
    pub bisection_upper: f64,
    /// Significant digits the bracket supports (`upper` is printed and the folder named with
    /// these).
    pub digits: usize,
    /// The bisection stops when its bracket is narrower than this.
    pub tolerance: f64,
    /// Designs solved during the bisection.
    pub solves: usize,
    /// `limited`: the smallest λ under the limits, exact up to the bracket; `numerical`: no
    /// limit is active, the infimum is not attained (0 for a controllable plant,
    /// docs/theory.md (d)) and the value is only where the numerics stop.
    pub kind: MinLambdaKind,
    /// The limits that bind at the minimum, e.g. `input u (|u| ≤ 10 V)`; empty for `numerical`.
    pub binding: &'a [String],
    /// The same sentence as the text report.
    pub meaning: String,
    /// How each λ was decided and which solver the design came from.
    pub method: &'a str,
}

impl<'a> MinLambdaReport<'a> {
    /// The report of a bisection on `plant`.
    pub fn new(plant: &Plant, m: &'a MinLambda) -> Self {
        MinLambdaReport {
            upper: m.design.params.lambda,
            lower: m.lower,
            lower_proven: m.lower_proof.is_some(),
            lower_proof: m.lower_proof.as_deref(),
            bisection_lower: m.bisection_lower,
            bisection_upper: m.bisection_upper,
            digits: m.digits,
            tolerance: m.tolerance,
            solves: m.solves,
            kind: m.kind,
            binding: &m.binding,
            meaning: min_lambda_meaning(plant, m),
            method: &m.method,
        }
    }
}

/// The one wording of a `--lambda min` result: "smallest λ found under the limits: L (the
/// written gain certifies there; ρ(A+BK)² = …); no design found at λ = lo (not a proof …),
/// N solves; binding: …" with limits, else "smallest λ certified numerically: L (…); the
/// infimum is 0 for this plant; add --u-max or input_limits for a real minimum". λ is
/// printed with the digits the bracket supports.
pub fn min_lambda_meaning(plant: &Plant, m: &MinLambda) -> String {
    let l = crate::format::sig_digits(m.design.params.lambda, m.digits);
    let rho2 = crate::format::sig_digits(m.design.certificate.spectral_radius.powi(2), m.digits + 2);
    let lower = match (m.lower, &m.lower_proof) {
        (None, _) => "the bisection found no λ below it without a design".to_string(),
        (Some(lo), Some(proof)) => format!("infeasible at λ = {} (proven: {proof})", crate::format::shortest(lo)),
        (Some(lo), None) => format!(
            "no design found at λ = {} (not a proof of infeasibility: {})",
            crate::format::sig_digits(lo, m.digits + 1),
            match m.kind {
                MinLambdaKind::Limited => "Clarabel's relaxation of the limits found no γ ≤ 1 there, to its accuracy",
                MinLambdaKind::Numerical => "no solve certified there, though Theorem 1 is feasible for every λ above the infimum, docs/theory.md (d)",
                MinLambdaKind::Robust => "Clarabel found no certified point with every corner's vertex LMI there, to its accuracy",
            }
        ),
    };
    let bracket = format!(
        "the written gain certifies at this λ, its ρ(A+BK)² = {rho2}; {lower}; {} solves",
        m.solves
    );
    match m.kind {
        MinLambdaKind::Limited => format!(
            "smallest λ found under the limits: {l} ({bracket}); binding at the lower end (the invariant-ellipsoid bound of the limit over the x0 set, a sufficient condition, not the trajectory's own peak): {}",
            if m.binding.is_empty() {
                "none found".to_string()
            } else {
                binding_with_peaks(plant, m)
            }
        ),
        MinLambdaKind::Robust => format!(
            "smallest λ robustly certified over the uncertainty box: {l} ({bracket}; every corner's vertex LMI holds at it, so ρ(A(δ)+B(δ)K) ≤ √λ on the whole box, docs/theory.md (g))"
        ),
        MinLambdaKind::Numerical => {
            // No gain moves an uncontrollable mode: the infimum is the largest |z|² of them.
            let inf = plant
                .uncontrollable
                .iter()
                .map(|mode| mode.eigenvalue.norm_sqr())
                .fold(0.0, f64::max);
            format!(
                "smallest λ certified numerically: {l} ({bracket}; the infimum is {} for this plant; add --u-max or input_limits for a real minimum)",
                crate::format::shortest(inf)
            )
        }
    }
}

/// Each binding limit with the written response's own peak beside it, e.g. "input u
/// (|u| ≤ 10 V): trajectory peak 4.50".
fn binding_with_peaks(plant: &Plant, m: &MinLambda) -> String {
    let Some(lp) = crate::ngd::certificate::LimitProblem::of(plant) else {
        return m.binding.join(", ");
    };
    let peaks = m.design.certificate.limits.as_ref().map(|l| &l.peaks);
    m.binding
        .iter()
        .map(|label| {
            let which = lp.finite().into_iter().find(|w| &lp.label(*w) == label);
            let peak = match (which, peaks) {
                (Some(crate::ngd::certificate::Which::Input(i)), Some(p)) => p.inputs.get(i).copied(),
                (Some(crate::ngd::certificate::Which::State(j)), Some(p)) => p.states.get(j).copied(),
                _ => None,
            };
            match peak {
                Some(p) => format!("{label}: trajectory peak {}", crate::format::sig_digits(p, 3)),
                None => label.clone(),
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Serialises an optional matrix as an array of rows, or `null`.
pub fn optional_rows<S: Serializer>(m: &Option<&DMatrix<f64>>, s: S) -> Result<S::Ok, S::Error> {
    match m {
        Some(m) => rows(m, s),
        None => s.serialize_none(),
    }
}

/// The LQR weights of a controller (the cost Σ x'Qx + 2x'Nu + u'Ru).
#[derive(Debug, Clone, Serialize)]
pub struct WeightsReport<'a> {
    /// The `--lqr` spec as given, normalised (`Q=I,R=1`, `plant`, …).
    pub spec: String,
    /// The spec's filesystem-safe label (the `lqr-<label>` folder).
    pub label: &'a str,
    /// Where the weights came from: `inline`, `file` (some matrix from @PATH) or `plant` (a
    /// `[lqr.NAME]` table of the plant file).
    pub origin: &'static str,
    /// Q (n×n), the state weight.
    #[serde(rename = "Q", serialize_with = "rows")]
    pub q: &'a DMatrix<f64>,
    /// R (m×m), the input weight.
    #[serde(rename = "R", serialize_with = "rows")]
    pub r: &'a DMatrix<f64>,
    /// N (n×m), the cross weight; null when zero.
    #[serde(rename = "N", serialize_with = "optional_rows")]
    pub n: Option<&'a DMatrix<f64>>,
}

impl<'a> WeightsReport<'a> {
    /// The report of `spec` resolved to the weights `w`.
    pub fn new(spec: &'a WeightSpec, w: &'a LqrWeights) -> Self {
        WeightsReport {
            spec: spec.to_string(),
            label: &spec.label,
            origin: spec.origin(),
            q: &w.q,
            r: &w.r,
            n: w.n.as_ref(),
        }
    }
}

/// What [`LqrReport::note`] says about the sign convention and the files.
pub const LQR_NOTE: &str = "K = -(R + B^T P B)^-1 (B^T P A + N^T) for u = K x (cost sum x'Qx + 2x'Nu + u'Ru); MATLAB's and python-control's dlqr return -K. p.csv is the stabilizing DARE solution P; stationary_covariance.csv is Sigma_inf = (A+BK) Sigma_inf (A+BK)^T + W";

/// The LQR-specific keys of an LQR controller's summary.json (beside the keys every
/// controller folder has).
#[derive(Debug, Clone, Serialize)]
pub struct LqrReport<'a> {
    /// Always `lqr`.
    pub controller: &'static str,
    /// Always `converged`: a DARE that does not converge is an error, not a report.
    pub status: &'static str,
    /// The weights of the cost.
    pub weights: WeightsReport<'a>,
    /// How the DARE was solved: method, passes, Newton steps, residuals, any fallback.
    pub dare: DareStats,
    /// ρ(A+BK), the closed-loop spectral radius.
    pub spectral_radius: f64,
    /// trace Σ∞, Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W (the stationary covariance, state unit²).
    pub trace_stationary_covariance: f64,
    /// The sign convention and what p.csv and stationary_covariance.csv hold.
    pub note: &'static str,
}

impl<'a> LqrReport<'a> {
    /// The report of the LQR design `d` for `spec`.
    pub fn new(spec: &'a WeightSpec, d: &'a LqrDesign) -> Self {
        LqrReport {
            controller: "lqr",
            status: "converged",
            weights: WeightsReport::new(spec, &d.weights),
            dare: d.solution.stats(),
            spectral_radius: d.solution.closed_loop_radius,
            trace_stationary_covariance: d.stationary_covariance.trace(),
            note: LQR_NOTE,
        }
    }
}

/// One α of `sweep` (a row of summary.json's `rows`; sweep.csv has the same columns).
#[derive(Debug, Clone, Serialize)]
pub struct SweepRowReport<'a> {
    /// The step size α of this point.
    pub alpha: f64,
    /// `certified`, `infeasible` or `failed`.
    pub status: &'static str,
    /// ρ(A+BK) of the certified design; null without one (so for every field below).
    pub spectral_radius: Option<f64>,
    /// ρ(ΣP) (Theorem 2).
    pub rho_sigma_p: Option<f64>,
    /// Theorem 2's bound 1/ρ(ΣP) on α.
    pub alpha_bound: Option<f64>,
    /// α·ρ(ΣP) (< 1 required by Theorem 2).
    pub alpha_margin: Option<f64>,
    /// ‖K‖₂, the spectral norm of the gain.
    pub gain_norm: Option<f64>,
    /// trace Σ of the design variable Σ (not the closed-loop covariance).
    pub trace_sigma: Option<f64>,
    /// trace Σ∞, the true stationary closed-loop covariance.
    pub trace_stationary: Option<f64>,
    /// Wall time of the whole design (all attempts), seconds.
    pub solve_time_s: f64,
    /// Why there is no design (the error's one line); null for a certified point.
    pub message: Option<String>,
    /// What produced the point: `clarabel`, `ipm` or `constructive`; null without a design.
    pub method: Option<&'static str>,
    /// Closed-loop eigenvalues of the design.
    pub eigenvalues: Option<Vec<Eigenvalue>>,
    /// With limits only: how much of each limit the design uses.
    #[serde(flatten)]
    pub limits: Option<SweepLimitUse<'a>>,
}

/// The limit columns of a sweep row (present only when limits are active).
#[derive(Debug, Clone, Serialize)]
pub struct SweepLimitUse<'a> {
    /// Largest peak |u_i| / limit over the inputs; null without a design.
    pub max_input_ratio: Option<f64>,
    /// Largest peak |x_i| / limit over the limited states; null without a design or state limits.
    pub max_state_ratio: Option<f64>,
    /// The limit closest to binding and its peak/limit; null without a design.
    pub tightest: Option<&'a str>,
}

/// summary.json of `sweep`: one design per α at a fixed λ.
#[derive(Debug, Clone, Serialize)]
pub struct SweepReport<'a> {
    /// Version and command (`sweep`).
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The plant every point was designed for.
    pub plant: PlantReport<'a>,
    /// The contraction factor λ of every point.
    pub lambda: f64,
    /// Number of α values.
    pub points: usize,
    /// Points with a certified design.
    pub certified: usize,
    /// Points without one (infeasible or failed).
    pub failed: usize,
    /// Wall time of the whole grid, seconds.
    pub wall_time_s: f64,
    /// One row per α, in grid order.
    pub rows: Vec<SweepRowReport<'a>>,
    /// The active limits and the x0 set they hold for; absent without limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsReport<'a>>,
}

/// What [`NgdReport::note`] says about Σ.
pub const NGD_NOTE: &str = "sigma.csv is the design variable Sigma of Theorem 1, not the closed-loop covariance; stationary_covariance.csv is the true Sigma_inf = (A+BK) Sigma_inf (A+BK)^T + W";

/// How the returned point of an NGD design was produced (summary.json's `solver`).
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum SolverReport<'a> {
    /// A conic solver's point.
    Solver {
        /// `Clarabel` or `ngd-ipm`.
        name: &'static str,
        /// The status of the last attempt.
        status: AttemptStatus,
        /// Its iterations.
        iterations: u32,
        /// Its wall time, seconds.
        solve_time_s: f64,
        /// Every attempt of the retry sequence, in order (docs/solver.md).
        attempts: &'a [Attempt],
    },
    /// A constructed point (no solver ran; docs/theory.md (c)).
    Constructed {
        /// Always `none`.
        name: &'static str,
        /// `pole placement` (a design's fallback) or `eigenvector basis` (`certify`).
        method: &'static str,
        /// The closed-loop poles placed, ascending (empty for a given gain).
        poles: &'a [f64],
        /// Whether it was built in balanced units.
        balanced: bool,
        /// The status of the last attempt.
        status: AttemptStatus,
        /// Its iterations.
        iterations: u32,
        /// Its wall time, seconds.
        solve_time_s: f64,
        /// Every attempt, in order.
        attempts: &'a [Attempt],
    },
    /// No attempt recorded.
    Nothing {
        /// Always `none`.
        name: &'static str,
        /// Every attempt (empty).
        attempts: &'a [Attempt],
    },
}

impl<'a> SolverReport<'a> {
    /// The report of the attempts of `d`, named after the last one.
    pub fn of(d: &'a NgdDesign) -> Self {
        let attempts = &d.attempts[..];
        match attempts.last() {
            Some(a) => match &a.settings {
                Step::Construction(c) => SolverReport::Constructed {
                    name: "none",
                    method: c.method,
                    poles: &c.poles,
                    balanced: c.balanced,
                    status: a.status,
                    iterations: a.iterations,
                    solve_time_s: a.solve_time,
                    attempts,
                },
                step => SolverReport::Solver {
                    name: step.solver().map_or("none", crate::ngd::SolverChoice::name),
                    status: a.status,
                    iterations: a.iterations,
                    solve_time_s: a.solve_time,
                    attempts,
                },
            },
            None => SolverReport::Nothing { name: "none", attempts },
        }
    }
}

/// The NGD-specific keys of an NGD controller's summary.json (`design`, `certify`, and the
/// NGD subfolders of `compare`).
#[derive(Debug, Clone, Serialize)]
pub struct NgdReport<'a> {
    /// Always `ngd`.
    pub controller: &'static str,
    /// The step size α.
    pub alpha: f64,
    /// The contraction factor λ (with `--lambda min`, the smallest one found).
    pub lambda: f64,
    /// `certified` (a design) or `ngd-representable` (`certify` of a given gain).
    pub status: &'static str,
    /// `certify` only: the gain file that was certified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_file: Option<String>,
    /// How the point was produced.
    pub solver: SolverReport<'a>,
    /// Everything the certificate computed (checks, bounds, limits).
    pub certificate: &'a Certificate,
    /// The conic program that was solved (`full` or `reduced`).
    pub formulation: Formulation,
    /// What sigma.csv and stationary_covariance.csv hold.
    pub note: &'static str,
    /// `--lambda min` only: the bisection that found λ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_min_bisection: Option<MinLambdaReport<'a>>,
    /// The question the design answers: `feasible` (Theorem 1 alone), `cost`, `effort` or
    /// `fastest` (docs/theory.md (f)).
    pub objective: &'static str,
    /// For `feasible` and `fastest`: that the point depends on the solver and its settings;
    /// for an optimum: that it is the program's optimum, the same from every solver.
    pub objective_meaning: &'static str,
    /// For `cost` and `effort`: what the objective achieved on the written numbers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub achieved: Option<&'a crate::ngd::Achieved>,
    /// `design --robust` only: the robust design against the nominal one (docs/theory.md (g)).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<Box<RobustDesignReport>>,
}

/// How a robust design was solved: the vertex LMIs have rows in Clarabel's program only.
pub const ROBUST_SOLVER_NOTE: &str = "Theorem 1 with the vertex LMIs at every corner, solved by Clarabel's steps only (ngd-ipm has no rows for the vertex LMIs; with --solver ipm its step is skipped); each corner's LMI re-checked for the written Y and F (certificate.vertices)";

/// `design --robust`: the robust gain and the nominal design of the same command (same α,
/// objective, solver and λ: the robust design's), each analysed over the box.
#[derive(Debug, Clone, Serialize)]
pub struct RobustDesignReport {
    /// How the robust design was solved ([`ROBUST_SOLVER_NOTE`]).
    pub method: &'static str,
    /// The uncertain parameters' names, in the order of every δ.
    pub parameters: Vec<String>,
    /// δ of every corner, by corner index (bit i set: parameter i at its upper end).
    pub corners: Vec<Vec<f64>>,
    /// The robust design: its gain over the box.
    pub robust_design: RobustGainReport,
    /// The nominal design (no vertex LMIs) at the same α and λ: its gain over the box.
    pub nominal_design: RobustGainReport,
}

/// One gain of [`RobustDesignReport`].
#[derive(Debug, Clone, Serialize)]
pub struct RobustGainReport {
    /// λ the design was made at.
    pub lambda: f64,
    /// K (m×n, rows per input), u = K x.
    pub gain: Vec<Vec<f64>>,
    /// What it does over the box: `certified_lambda` (smallest λ of a certified common
    /// quadratic Lyapunov function of the corner loops, null when none below 1),
    /// `worst_corner_rho`, `worst_rho_corner`, `peak_u_nominal`, `peak_u_worst_corner`,
    /// `worst_peak_corner` (peaks from the first x0, input units).
    pub over_set: crate::robust::OverSet,
    /// Margins at the nominal plant (as the folder's `margins`).
    pub margins: crate::margins::Margins,
}

/// `objective_meaning` of a design that answers Theorem 1 alone.
pub const FEASIBLE_MEANING: &str = "Theorem 1 alone is a feasibility problem: this gain is whichever feasible point the solver's path reached, so another solver, version or setting may return another gain for the same command (docs/theory.md (f)); --objective cost or effort asks a question with one answer";

/// `objective_meaning` of an optimum refined on its active face.
pub const REFINED_MEANING: &str = "the optimum of a stated conic program (docs/theory.md (f)), refined by Newton's method on the optimality conditions of its active face: every solver returns this design to rounding (measured on every fixture plant: J within 1e-12 and K within 2e-12 relative across Clarabel, ngd-ipm and CVXPY)";

/// `objective_meaning` of an optimum whose refinement was not accepted.
pub const OPTIMUM_MEANING: &str = "the optimum of a stated conic program (docs/theory.md (f)), not refined (no face gave an accepted refinement, or the program is above its size limit): the solver's point, so the design agrees across solvers only to their tolerance (measured: J to about 1e-7, K to about 1e-4)";

impl<'a> NgdReport<'a> {
    /// The report of the certified design `d`.
    pub fn new(d: &'a NgdDesign) -> Self {
        NgdReport {
            controller: "ngd",
            alpha: d.params.alpha,
            lambda: d.params.lambda,
            status: "certified",
            gain_file: None,
            solver: SolverReport::of(d),
            certificate: &d.certificate,
            formulation: d.formulation,
            note: NGD_NOTE,
            lambda_min_bisection: None,
            objective: d.achieved.as_ref().map_or("feasible", |a| a.objective),
            objective_meaning: match &d.achieved {
                Some(a) if a.refinement.is_some() => REFINED_MEANING,
                Some(_) => OPTIMUM_MEANING,
                None => FEASIBLE_MEANING,
            },
            achieved: d.achieved.as_ref(),
            robust: None,
        }
    }
}

/// The controller-specific keys of a controller folder's summary.json.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum ControllerReport<'a> {
    /// An NGD design.
    Ngd(NgdReport<'a>),
    /// An LQR controller.
    Lqr(LqrReport<'a>),
}

/// The noise-free trajectory the folder's trajectory.csv holds.
#[derive(Debug, Clone, Serialize)]
pub struct TrajectoryReport<'a> {
    /// Number of steps.
    pub steps: usize,
    /// Ts in seconds.
    pub sample_time: f64,
    /// The initial state.
    #[serde(serialize_with = "vector")]
    pub x0: &'a nalgebra::DVector<f64>,
}

/// summary.json of one controller folder (`design`, `certify`, `lqr`, each subfolder of
/// `compare`), before the `files` and `checksums` keys the folder's marker adds.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerSummary<'a> {
    /// Version and the command that wrote the folder.
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The sign convention of `gain`.
    pub sign_convention: &'static str,
    /// The plant.
    pub plant: PlantReport<'a>,
    /// The gain K (m×n) of u = K x.
    #[serde(serialize_with = "rows")]
    pub gain: &'a DMatrix<f64>,
    /// Eigenvalues of A+BK.
    pub closed_loop_eigenvalues: Vec<Eigenvalue>,
    /// The noise-free trajectory of trajectory.csv.
    pub trajectory: TrajectoryReport<'a>,
    /// Stability margins of the loop broken at the plant input (docs/outputs.md, "Margins").
    pub margins: &'a crate::margins::Margins,
    /// The tracked outputs and the reference gains (`--track`, `--feedforward`); null when
    /// the plant tracks nothing.
    pub tracking: Option<TrackingReport<'a>>,
    /// The controller's own keys.
    #[serde(flatten)]
    pub controller: &'a ControllerReport<'a>,
}

/// The set-point tracking of a controller folder (docs/theory.md (h)): integral action on the
/// augmented plant (`gain` is K_z = [K_x, K_i] on z = [x; ξ]) or the feedforward N̄ of
/// u = K x + N̄ r on the plant itself.
#[derive(Debug, Clone, Serialize)]
pub struct TrackingReport<'a> {
    /// `integral` (u = K_x x + K_i ξ, ξ[k+1] = ξ[k] + Ts (r[k] − y_t[k])) or `feedforward`
    /// (u = K x + N̄ r).
    pub mode: &'static str,
    /// The tracked outputs' names, in the order of r.
    pub outputs: &'a [String],
    /// Their 1-based rows of the plant's C.
    pub output_rows: Vec<usize>,
    /// C_t (p_t×n): the tracked rows of C on the plant's n states.
    #[serde(rename = "C_t", serialize_with = "rows")]
    pub c_t: &'a DMatrix<f64>,
    /// D_t (p_t×m): the tracked rows of D.
    #[serde(rename = "D_t", serialize_with = "rows")]
    pub d_t: &'a DMatrix<f64>,
    /// The integrator states' names (`int_e_<output>`, the last p_t states); null for
    /// `feedforward`.
    pub integrator_states: Option<Vec<String>>,
    /// K_x (m×n): the gain on the plant's states; null for `feedforward`.
    #[serde(rename = "K_x", serialize_with = "optional_rows")]
    pub k_x: Option<&'a DMatrix<f64>>,
    /// K_i (m×p_t): the gain on the integrators ξ (input unit per output unit·s); null for
    /// `feedforward`.
    #[serde(rename = "K_i", serialize_with = "optional_rows")]
    pub k_i: Option<&'a DMatrix<f64>>,
    /// N̄ = [(C_t + D_t K)(I − A − BK)⁻¹ B + D_t]⁻¹ (m×p_t, input unit per output unit); null for
    /// `integral`.
    #[serde(rename = "N_bar", serialize_with = "optional_rows")]
    pub n_bar: Option<&'a DMatrix<f64>>,
}

impl<'a> TrackingReport<'a> {
    /// The report of the plant's tracking with the gains `g` of its controller.
    pub fn new(t: &'a crate::tracking::Tracking, g: &'a crate::tracking::ReferenceGains) -> Self {
        TrackingReport {
            mode: if t.integral { "integral" } else { "feedforward" },
            outputs: &t.names,
            output_rows: t.outputs.iter().map(|i| i + 1).collect(),
            c_t: &t.c_t,
            d_t: &t.d_t,
            integrator_states: t.integral.then(|| t.integrator_names()),
            k_x: g.k_x.as_ref(),
            k_i: g.k_i.as_ref(),
            n_bar: g.n_bar.as_ref(),
        }
    }
}

/// The sign convention every controller document states.
pub const SIGN_CONVENTION: &str = "u = K x (MATLAB's and python-control's dlqr use u = -K x)";

/// The deterministic metrics of one controller in `compare` (noise-free response from x0).
#[derive(Debug, Clone, Serialize)]
pub struct CompareMetricsReport<'a> {
    /// ρ(A+BK).
    pub spectral_radius: f64,
    /// Per-state settling time in seconds (the band is `settling_fraction` of the peak); null
    /// where the state has not settled.
    pub settling_time: &'a [Option<f64>],
    /// Per-state max_k |x_i(k)|.
    pub peak_abs_state: &'a [f64],
    /// Per-input max_k |u_j(k)|.
    pub peak_abs_input: &'a [f64],
    /// Σ_k ‖u[k]‖².
    pub control_energy: f64,
    /// Σ_k xᵀQx + uᵀRu under the `cost` weights.
    pub quadratic_cost: f64,
    /// trace Σ∞, the true stationary covariance (state unit²).
    pub trace_sigma_inf: f64,
    /// trace Σ of the NGD design variable (not a covariance); null for LQR.
    pub trace_sigma_design: Option<f64>,
    /// The true stationary cost E[xᵀQx + 2xᵀNu + uᵀRu] = tr((Q + NK + KᵀNᵀ + KᵀRK)Σ∞) under
    /// the `cost` weights, per sample, with the plant's noise.
    pub stationary_cost: f64,
    /// stationary_cost / `lqr_optimum`: the price of this controller against the best linear
    /// state feedback for the same weights (1 for LQR with them); null without an optimum.
    pub price_vs_lqr: Option<f64>,
    /// The eigenvalues of A+BK, largest modulus first.
    pub closed_loop_poles: Vec<Eigenvalue>,
}

/// One λ of compare's price curve: the `--objective cost` design at this λ (the first α)
/// against LQR's optimum for the same weights.
#[derive(Debug, Clone, Serialize)]
pub struct PricePoint {
    /// λ of the design.
    pub lambda: f64,
    /// The true stationary cost of its gain, from Σ∞; null when no design certified.
    pub true_cost: Option<f64>,
    /// Its guaranteed bound J (the minimised objective); null when no design certified.
    pub bound: Option<f64>,
    /// true_cost / LQR's optimum: the price of the NGD structure.
    pub price: Option<f64>,
    /// bound / LQR's optimum.
    pub bound_over_lqr: Option<f64>,
    /// Why there is no design at this λ (the error's one line); null otherwise.
    pub failure: Option<String>,
}

/// The parameters that identify one controller of `compare`.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum CompareControllerKind {
    /// An NGD design.
    Ngd {
        /// The step size α.
        alpha: f64,
        /// The contraction factor λ.
        lambda: f64,
    },
    /// An LQR controller.
    Lqr {
        /// The `--lqr` spec.
        lqr_weights: String,
        /// How its DARE was solved.
        dare: DareStats,
    },
}

/// The empirical noise statistics of one controller (`compare --noise`).
#[derive(Debug, Clone, Serialize)]
pub struct CompareNoiseReport<'a> {
    /// trace Ŝ, the empirical second moment over the window.
    pub trace_cov_empirical: f64,
    /// trace E[Ŝ], its exact expectation for this finite horizon.
    pub trace_cov_expected: f64,
    /// Ŝ (n×n).
    #[serde(serialize_with = "rows")]
    pub covariance_empirical: &'a DMatrix<f64>,
}

/// One controller of `compare` (its own folder has the full summary.json).
#[derive(Debug, Clone, Serialize)]
pub struct CompareControllerReport<'a> {
    /// The controller's label (`ngd-alpha-…`, `lqr-…`).
    pub label: &'a str,
    /// `ngd` or `lqr`.
    pub kind: &'static str,
    /// Its subfolder.
    pub folder: &'a str,
    /// The gain K of u = K x (m×n).
    #[serde(serialize_with = "rows")]
    pub gain: &'a DMatrix<f64>,
    /// The deterministic metrics.
    pub metrics: CompareMetricsReport<'a>,
    /// Stability margins of the loop broken at the plant input, as in its folder.
    pub margins: &'a crate::margins::Margins,
    /// α and λ, or the weights and the DARE statistics.
    #[serde(flatten)]
    pub kind_parameters: CompareControllerKind,
    /// With limits only: how much of each limit the controller uses.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<&'a LimitUseReport>,
    /// With `--reference` only: the whole controller's tracking in the loop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_run: Option<&'a ReferenceRunReport>,
    /// With `--noise` only: the empirical covariance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise: Option<CompareNoiseReport<'a>>,
}

/// How `compare --noise` simulated the noise.
#[derive(Debug, Clone, Serialize)]
pub struct CompareNoiseSetup {
    /// The seed of the generator.
    pub seed: u64,
    /// Number of independent runs.
    pub runs: usize,
    /// Steps per run N.
    pub steps: usize,
    /// First sample of the averaging window, k₀ = ⌈N/2⌉.
    pub window_start: usize,
    /// Samples per run in the window, N − k₀ + 1.
    pub window_len: usize,
    /// The initial state of every run (always `zero`).
    pub x0: &'static str,
    /// How the noise is drawn.
    pub generator: &'static str,
    /// How Ŝ is computed.
    pub estimator: &'static str,
}

/// What [`CompareNoiseSetup::generator`] says.
pub const NOISE_GENERATOR: &str = "ChaCha8Rng::seed_from_u64(seed), stream = run index (0-based); z ~ rand_distr::StandardNormal; w = L z with W = L L^T";
/// What [`CompareNoiseSetup::estimator`] says.
pub const NOISE_ESTIMATOR: &str =
    "S = mean over runs and over k = window_start..=steps of x[k] x[k]^T (second moment about the known mean 0)";

/// summary.json of `compare` (the top folder; each controller's subfolder has its own).
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport<'a> {
    /// Version and command (`compare`).
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The sign convention of every `gain`.
    pub sign_convention: &'static str,
    /// The plant.
    pub plant: PlantReport<'a>,
    /// The noise-free trajectory every controller ran.
    pub trajectory: TrajectoryReport<'a>,
    /// The weights of `quadratic_cost` and `stationary_cost` (`--cost`).
    pub cost: WeightsReport<'a>,
    /// LQR's optimum tr(PW) of the stationary cost for those weights (P the stabilizing DARE
    /// solution); null when the DARE has none.
    pub lqr_optimum: Option<f64>,
    /// With `--objective cost`: the cost design at each λ of the price curve
    /// (price_vs_lambda.csv and .svg); null otherwise.
    pub price_curve: Option<&'a [PricePoint]>,
    /// The settling band as a fraction of each state's peak.
    pub settling_fraction: f64,
    /// How the noise was simulated; null without `--noise`.
    pub noise: Option<CompareNoiseSetup>,
    /// One entry per controller, in table order.
    pub controllers: Vec<CompareControllerReport<'a>>,
    /// The controller subfolders this result owns (`ngd-…`, `lqr-…`): a later run into the
    /// same folder empties the ones it does not write, in the same commit (docs/outputs.md,
    /// "Atomic folders").
    pub folders: Vec<String>,
    /// The active limits and the x0 set they hold for; absent without limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsReport<'a>>,
}

/// `ngdctl robust`'s summary.json: each controller over the plant's uncertainty set.
#[derive(Debug, Clone, Serialize)]
pub struct RobustReport {
    /// Version and command (`robust`).
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The sign convention of every `gain`.
    pub sign_convention: &'static str,
    /// The plant (nominal A, B, W).
    pub plant: String,
    /// The uncertain parameters: `name`, `lo`, `hi`.
    pub parameters: Vec<RobustParameter>,
    /// The λ the certificates are asked for (and the NGD designs made at).
    pub lambda: f64,
    /// The samples: `count` (N), `seed`, `shard` ("K/S" or null), `first` and `end` (the
    /// indices i in [first, end) this run evaluated), `steps` (horizon of the peak input).
    pub samples: RobustSampling,
    /// One entry per controller.
    pub controllers: Vec<RobustControllerReport>,
}

/// One uncertain parameter δ ∈ [lo, hi].
#[derive(Debug, Clone, Serialize)]
pub struct RobustParameter {
    /// Its name.
    pub name: String,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

/// How the uncertainty set was sampled.
#[derive(Debug, Clone, Serialize)]
pub struct RobustSampling {
    /// N, the samples of the whole study.
    pub count: u64,
    /// The seed: sample i depends on (seed, i) only.
    pub seed: u64,
    /// `K/S` with `--shard`, else null.
    pub shard: Option<String>,
    /// First index evaluated here.
    pub first: u64,
    /// One past the last index evaluated here.
    pub end: u64,
    /// Horizon of `peak_u`, steps.
    pub steps: usize,
}

/// One controller of `ngdctl robust`.
#[derive(Debug, Clone, Serialize)]
pub struct RobustControllerReport {
    /// Its label (`ngd-alpha-0.018`, `lqr-q1i-r1`).
    pub label: String,
    /// The gain, u = K x, designed on the nominal plant.
    #[serde(serialize_with = "rows")]
    pub gain: DMatrix<f64>,
    /// ρ(A + BK) at the nominal plant.
    pub nominal_rho: f64,
    /// ρ at every corner of the box, in corner order (corner j takes hi_i where bit i of j
    /// is set).
    pub corner_rho: Vec<f64>,
    /// The largest corner ρ and its δ.
    pub worst_corner: RobustWorst,
    /// Whether a common quadratic Lyapunov function certifies ρ(A_cl(δ)) ≤ √λ on the whole
    /// box at the requested λ.
    pub certified_at_lambda: bool,
    /// The smallest λ at which the bisection (2^-30) found such a certificate: a proven
    /// upper end, the infimum may lie lower. Null when none is found below 1: then no
    /// quadratic certificate was found, which proves nothing either way.
    pub smallest_certified_lambda: Option<f64>,
    /// Per corner, min eigenvalue and rounding bound of the certificate at
    /// `smallest_certified_lambda` (empty when null).
    pub certificate_min_eig: Vec<f64>,
    /// Their rounding bounds τ.
    pub certificate_rounding: Vec<f64>,
    /// The samples of this run: `count`, `stable` (fraction with ρ < 1), `contracting`
    /// (fraction with ρ ≤ √λ), `worst` (largest ρ, its index and δ), `worst_peak_u`.
    pub sampled: RobustSampled,
}

/// A worst case: its ρ, δ and (for a sample) index.
#[derive(Debug, Clone, Serialize)]
pub struct RobustWorst {
    /// ρ(A_cl(δ)).
    pub rho: f64,
    /// δ.
    pub delta: Vec<f64>,
    /// The sample index (null for a corner).
    pub index: Option<u64>,
}

/// What the samples of one controller show.
#[derive(Debug, Clone, Serialize)]
pub struct RobustSampled {
    /// Samples evaluated.
    pub count: u64,
    /// Fraction with ρ < 1.
    pub stable: f64,
    /// Fraction with ρ ≤ √λ.
    pub contracting: f64,
    /// The largest ρ found (null without samples).
    pub worst: Option<RobustWorst>,
    /// The largest peak |u| over the samples (input units; null without samples).
    pub worst_peak_u: Option<f64>,
}
/// summary.json of `ngdctl kalman`: the steady-state Kalman filter of the plant's measured
/// outputs (docs/outputs.md, "kalman"). Gains are n×p, covariances n×n in state unit².
#[derive(Debug, Clone, Serialize)]
pub struct KalmanReport<'a> {
    /// Version and command.
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The plant.
    pub plant: PlantReport<'a>,
    /// The discrete A, B and W the filter is designed for.
    #[serde(flatten)]
    pub model: Model<'a>,
    /// The output names (the columns of the gains).
    pub outputs: &'a [String],
    /// The output units.
    pub output_units: &'a [String],
    /// C (p×n): y = C x + D u + v.
    #[serde(rename = "C", serialize_with = "rows")]
    pub c: &'a DMatrix<f64>,
    /// D (p×m); the gains do not depend on it (it only enters the innovation y − C x̂ − D u).
    #[serde(rename = "D", serialize_with = "rows")]
    pub d: &'a DMatrix<f64>,
    /// V (p×p): the measurement-noise covariance per sample (output unit²).
    #[serde(rename = "V", serialize_with = "rows")]
    pub v: &'a DMatrix<f64>,
    /// The equations of the two forms, in words.
    pub forms: &'static str,
    /// L_p = A P Cᵀ S⁻¹ (n×p): x̂[k+1|k] = A x̂[k|k−1] + B u[k] + L_p (y[k] − C x̂[k|k−1] − D u[k]);
    /// python-control's `dlqe` L and MATLAB's `kalman` L.
    #[serde(serialize_with = "rows")]
    pub gain_predictor: &'a DMatrix<f64>,
    /// M = P Cᵀ S⁻¹ (n×p): x̂[k|k] = x̂[k|k−1] + M (y[k] − C x̂[k|k−1] − D u[k]); MATLAB's
    /// `dlqe` M and `kalman` M. L_p = A M.
    #[serde(serialize_with = "rows")]
    pub gain_current: &'a DMatrix<f64>,
    /// P (n×n): the a-priori error covariance E[(x[k] − x̂[k|k−1])(·)ᵀ], the DARE's solution.
    #[serde(serialize_with = "rows")]
    pub error_covariance_prior: &'a DMatrix<f64>,
    /// Z = P − M C P (n×n): the a-posteriori error covariance E[(x[k] − x̂[k|k])(·)ᵀ].
    #[serde(serialize_with = "rows")]
    pub error_covariance_posterior: &'a DMatrix<f64>,
    /// S = C P Cᵀ + V (p×p): the innovation covariance (output unit²).
    #[serde(serialize_with = "rows")]
    pub innovation_covariance: &'a DMatrix<f64>,
    /// eig(A − L_p C) by descending modulus: the estimator poles (error dynamics of both forms).
    pub estimator_poles: Vec<Eigenvalue>,
    /// max |pole| < 1.
    pub estimator_spectral_radius: f64,
    /// The unobservable modes of (A, C), each strictly stable (detectable, not observable);
    /// the estimator leaves them at their open-loop value.
    pub unobservable_modes: Vec<Eigenvalue>,
    /// The filter DARE's method, iterations and residual (the dual of the LQR `dare` block).
    pub dare: DareStats,
}

/// KalmanReport's `forms`.
pub const KALMAN_FORMS: &str = "predictor: xhat[k+1|k] = A xhat[k|k-1] + B u[k] + L_p (y[k] - C xhat[k|k-1] - D u[k]); current: xhat[k|k] = xhat[k|k-1] + M (y[k] - C xhat[k|k-1] - D u[k]), xhat[k+1|k] = A xhat[k|k] + B u[k]; L_p = A M";

/// A named signal with its unit (a row of the controller's inputs, outputs or state).
#[derive(Debug, Clone, Serialize)]
pub struct SignalReport {
    /// The name (`theta`, `r_theta`, `xhat_theta`, `int_e_theta`).
    pub name: String,
    /// Its unit (empty when the plant file gives none).
    pub unit: String,
}

/// controller.json (and `realisation` in `ngdctl controller`'s summary.json): the whole
/// discrete controller from [y; r] to u, as the lab engineer loads it (docs/outputs.md,
/// "ngdctl controller").
#[derive(Debug, Clone, Serialize)]
pub struct RealisationReport<'a> {
    /// Ts in seconds: the controller runs once per sample.
    pub sample_time: f64,
    /// The policy sign, [`SIGN_CONVENTION`].
    pub sign_convention: &'static str,
    /// `current` (x̂[k|k], MATLAB `kalman`'s M) or `predictor` (x̂[k|k−1], python-control `dlqe`'s L).
    pub estimator: &'static str,
    /// The equations, in words ([`REALISATION_EQUATIONS`]).
    pub equations: &'static str,
    /// The state q in order: the estimate x̂[k|k−1] per plant state, then one integrator per tracked output.
    pub state: Vec<SignalReport>,
    /// The controller's inputs in order: the measured outputs y, then the references r.
    pub inputs: Vec<SignalReport>,
    /// The controller's outputs u (the plant's inputs).
    pub outputs: Vec<SignalReport>,
    /// ū per input: u is clamped to [−ū, ū] (null: unlimited).
    pub u_max: &'a [f64],
    /// A_c.
    #[serde(rename = "A_c", serialize_with = "rows")]
    pub a: &'a DMatrix<f64>,
    /// B_c (columns: y, then r).
    #[serde(rename = "B_c", serialize_with = "rows")]
    pub b: &'a DMatrix<f64>,
    /// C_c.
    #[serde(rename = "C_c", serialize_with = "rows")]
    pub c: &'a DMatrix<f64>,
    /// D_c.
    #[serde(rename = "D_c", serialize_with = "rows")]
    pub d: &'a DMatrix<f64>,
    /// E_c: q[k+1] gets E_c (sat(u) − u), the estimator fed the applied input.
    #[serde(rename = "E_c", serialize_with = "rows")]
    pub e: &'a DMatrix<f64>,
    /// K_x (m×n): u = K_x x̂ + ….
    #[serde(serialize_with = "rows")]
    pub gain: &'a DMatrix<f64>,
    /// K_i (m×t), null without integral action.
    pub integral_gain: Option<Vec<Vec<f64>>>,
    /// N̄ (m×t), the reference feedforward; null without.
    pub feedforward: Option<Vec<Vec<f64>>>,
    /// The Kalman gain used: M (current form) or L_p (predictor form), n×p.
    #[serde(serialize_with = "rows")]
    pub estimator_gain: &'a DMatrix<f64>,
    /// Poles of plant and controller together, unsaturated (eig of A_cl, descending modulus).
    pub closed_loop_poles: Vec<Eigenvalue>,
    /// The separation principle's poles: the state-feedback loop's, then the estimator's.
    pub separation_poles: Vec<Eigenvalue>,
    /// The C99 files that implement it.
    pub c_files: [&'static str; 2],
}

/// RealisationReport's `equations`.
pub const REALISATION_EQUATIONS: &str = "u[k] = C_c q[k] + D_c [y[k]; r[k]]; u_applied = clamp(u[k], -u_max, u_max); q[k+1] = A_c q[k] + B_c [y[k]; r[k]] + E_c (u_applied - u[k]); q[0] = 0; the integrators xi[k+1] = xi[k] + Ts (r[k] - y_t[k]) are not clamped";

/// What the closed-loop run achieved (docs/outputs.md, "ngdctl controller").
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceRunReport {
    /// The tracked outputs, in the order of the per-output lists.
    pub outputs: Vec<String>,
    /// The metrics ([`crate::closed_loop::Tracking`]: errors, overshoot, settling, peaks, saturation).
    #[serde(flatten)]
    pub metrics: crate::closed_loop::Tracking,
}

/// How `ngdctl controller` simulated the loop.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopSimReport {
    /// N: samples k = 0..=N.
    pub steps: usize,
    /// N·Ts, seconds.
    pub duration: f64,
    /// The noise seed, null when noise-free (`--no-noise`).
    pub seed: Option<u64>,
    /// The generator ([`CLOSED_LOOP_NOISE`]).
    pub noise: &'static str,
    /// The `--reference` values, one per tracked output.
    pub references: Vec<String>,
    /// What the saturation means for the guarantees ([`SATURATION_NOTE`]).
    pub saturation: &'static str,
}

/// ClosedLoopSimReport's `noise`.
pub const CLOSED_LOOP_NOISE: &str = "ChaCha8Rng::seed_from_u64(seed); per sample k: p standard normals for v[k], then n for w[k] (rand_distr::StandardNormal); v = L_V z, w = L_W z (Cholesky factors of V, W); x[0] = the plant's x0, q[0] = 0";

/// ClosedLoopSimReport's `saturation`.
pub const SATURATION_NOTE: &str = "the input is clamped to the plant's input limits; the saturation is a nonlinearity that the LMI guarantees (state feedback, no estimation error) do not cover when the estimate errs";

/// summary.json of `ngdctl controller`.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerRunReport<'a> {
    /// Version and command.
    #[serde(flatten)]
    pub envelope: Envelope,
    /// The plant.
    pub plant: PlantReport<'a>,
    /// The state-feedback design the controller is built on: `ngd-alpha-…` or `lqr-…`.
    pub design: String,
    /// The realisation (the content of controller.json).
    pub realisation: RealisationReport<'a>,
    /// The simulation.
    pub simulation: ClosedLoopSimReport,
    /// Its metrics.
    pub reference_run: ReferenceRunReport,
}
