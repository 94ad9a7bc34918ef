//! Every call into the `ngdctl` library, in one file (the seam to adapt when the library's
//! API changes). The rest of the binding sees only the types defined or re-exported here:
//! plants are built and validated by `plant::validate` exactly as from a plant file, designs
//! come from `ngd::design` / `ngd::certify_gain` / `ngd::sweep::run_grid`, LQR from
//! `riccati::dare`. Sign convention of every gain here: u = K x (the library's).

use nalgebra::{Complex, DMatrix, DVector};
use ngdctl::limits;
use ngdctl::ngd::{self, NgdParams};
use ngdctl::plant::{self, MatrixOrScalar, PlantSpec};
use ngdctl::riccati;

pub use ngdctl::plant::Plant;
pub use ngdctl::riccati::Method as DareMethod;
pub use ngdctl::Error;

/// The library's result type.
pub type Result<T> = ngdctl::Result<T>;

/// Largest accepted |entry| of an input matrix (the plant file's limit).
pub const MAX_ABS: f64 = plant::MAX_ABS;

/// The paper's λ (the library's default).
pub const DEFAULT_LAMBDA: f64 = ngd::DEFAULT_LAMBDA;

/// The origin named in error messages for a plant given as arrays.
pub const ARRAY_ORIGIN: &str = "<arrays>";

/// Noise covariance W: a matrix, or a scalar s meaning s·I.
pub enum Noise {
    Matrix(DMatrix<f64>),
    Scalar(f64),
}

fn rows(x: &DMatrix<f64>) -> Vec<Vec<f64>> {
    x.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// A discrete-time plant from arrays, through the library's plant-file validation (shapes,
/// W = Wᵀ ≻ 0, stabilizability of (A, B)), with the given limits and x0 set
/// ([`with_limits`]). `sample_time` defaults to 1 s (it does not enter a design).
pub fn plant_from_arrays(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &Noise,
    sample_time: Option<f64>,
    limits: &LimitArgs,
) -> Result<Plant> {
    let spec = PlantSpec {
        name: Some("python".into()),
        sample_time: Some(sample_time.unwrap_or(1.0)),
        a: Some(rows(a)),
        b: Some(rows(b)),
        w: Some(match w {
            Noise::Matrix(m) => MatrixOrScalar::Matrix(rows(m)),
            Noise::Scalar(s) => MatrixOrScalar::Scalar(*s),
        }),
        ..Default::default()
    };
    with_limits(plant::validate(spec, ARRAY_ORIGIN)?, limits)
}

/// The augmented plant of integral action (`ngdctl::tracking::augment`) on the rows
/// `outputs` (0-based) of C of the plant (A, B, W, C, D, V) sampled at `ts`: the plant file's
/// validation of every matrix, then the Rosenbrock check at z = 1.
#[allow(clippy::too_many_arguments)]
pub fn augment(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &Noise,
    c: &DMatrix<f64>,
    d: Option<&DMatrix<f64>>,
    v: &Noise,
    ts: f64,
    outputs: &[usize],
) -> Result<Plant> {
    let plant = measured_plant(a, b, w, c, d, v, ts)?;
    check_rows(&plant, outputs)?;
    ngdctl::tracking::augment(&plant, outputs)
}

/// Every index of `outputs` (0-based) is a row of the plant's C, else a usage error.
fn check_rows(plant: &Plant, outputs: &[usize]) -> Result<()> {
    let p = plant.measurement.as_ref().map_or(0, |y| y.p());
    match outputs.iter().find(|&&i| i >= p) {
        Some(i) => Err(Error::Usage(format!(
            "outputs: no row {i} of C (C has {p} rows; indices are 0-based)"
        ))),
        None => Ok(()),
    }
}

/// The plant (A, B, W, C, D, V) sampled at `ts`, validated as a plant file is.
fn measured_plant(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    w: &Noise,
    c: &DMatrix<f64>,
    d: Option<&DMatrix<f64>>,
    v: &Noise,
    ts: f64,
) -> Result<Plant> {
    let cov = |x: &Noise| match x {
        Noise::Matrix(m) => MatrixOrScalar::Matrix(rows(m)),
        Noise::Scalar(s) => MatrixOrScalar::Scalar(*s),
    };
    let spec = PlantSpec {
        name: Some("python".into()),
        sample_time: Some(ts),
        a: Some(rows(a)),
        b: Some(rows(b)),
        w: Some(cov(w)),
        c: Some(rows(c)),
        d: d.map(rows),
        v: Some(cov(v)),
        ..Default::default()
    };
    plant::validate(spec, ARRAY_ORIGIN)
}

/// The arrays of an output-feedback controller call: the plant x[k+1] = A x + B u + w
/// (w ~ N(0, W)), its outputs y = C x + D u + v (v ~ N(0, V)), Ts and the gain K.
pub struct ControllerData {
    /// A (n×n).
    pub a: DMatrix<f64>,
    /// B (n×m).
    pub b: DMatrix<f64>,
    /// W.
    pub w: Noise,
    /// C (p×n).
    pub c: DMatrix<f64>,
    /// D (p×m; None: zero).
    pub d: Option<DMatrix<f64>>,
    /// V.
    pub v: Noise,
    /// Ts in seconds.
    pub ts: f64,
    /// K, u = K x (or the augmented [K_x, K_i]).
    pub k: DMatrix<f64>,
}

/// The complete output-feedback controller (`ngdctl::controller::Realisation`) of the plant
/// (A, B, W, C, D, V) at `ts` with the steady-state Kalman filter of `kalman::design`, in the
/// estimator form `form` ("current" or "predictor"), saturating at `limits.u_max` (None:
/// unlimited; `limits.x0` the first initial state of a simulation):
/// with `outputs` empty, u = K x̂; with K of m×(n + t) for the t rows `outputs`, integral
/// action u = K_x x̂ + K_i ξ (K = [K_x, K_i], MATLAB lqi's integrator); with K of m×n and
/// `outputs`, the feedforward u = K x̂ + N̄ r (`tracking::feedforward`).
pub fn controller(
    data: &ControllerData,
    outputs: &[usize],
    form: &str,
    limits: &LimitArgs,
) -> Result<(Plant, ngdctl::controller::Realisation)> {
    use ngdctl::controller::{EstimatorForm, Realisation, Tracking};
    let ControllerData {
        a,
        b,
        w,
        c,
        d,
        v,
        ts,
        k,
    } = data;
    let plant = with_limits(measured_plant(a, b, w, c, d.as_ref(), v, *ts)?, limits)?;
    check_rows(&plant, outputs)?;
    let form = match form {
        "current" => EstimatorForm::Current,
        "predictor" => EstimatorForm::Predictor,
        other => {
            return Err(Error::Usage(format!(
                "form: expected current or predictor, got {other:?}"
            )))
        }
    };
    let (n, m, t) = (plant.n(), plant.m(), outputs.len());
    let (k_x, tracking) = match (k.shape(), t) {
        (s, _) if s == (m, n) && t == 0 => (k.clone(), Tracking::default()),
        (s, _) if s == (m, n) => {
            let tr = ngdctl::tracking::tracking(&plant, outputs, false)?;
            let n_bar = ngdctl::tracking::feedforward(&plant.a, &plant.b, k, &tr, "K")?;
            let tracking = Tracking {
                outputs: outputs.to_vec(),
                integral: None,
                feedforward: Some(n_bar),
            };
            (k.clone(), tracking)
        }
        (s, _) if s == (m, n + t) && t > 0 => {
            let tracking = Tracking {
                outputs: outputs.to_vec(),
                integral: Some(k.columns(n, t).into_owned()),
                feedforward: None,
            };
            (k.columns(0, n).into_owned(), tracking)
        }
        _ => {
            return Err(Error::Usage(format!(
                "K must be {m}x{n} (u = K x, or the feedforward with track) or {m}x{} (the augmented gain [K_x, K_i] of track), got {}x{}",
                n + t,
                k.nrows(),
                k.ncols()
            )))
        }
    };
    let kalman = ngdctl::kalman::design(&plant)?;
    let realisation = Realisation::new(&plant, &kalman, &k_x, &tracking, form)?;
    Ok((plant, realisation))
}

/// Input and state limits and initial states given to a call; `None` keeps the plant's.
#[derive(Debug, Clone, Default)]
pub struct LimitArgs {
    /// ū per input (one value: the same for every input; `inf`: unlimited).
    pub u_max: Option<Vec<f64>>,
    /// x̄ per state (one value: the same for every state; `inf`: unlimited).
    pub x_max: Option<Vec<f64>>,
    /// The initial states the limits are guaranteed from (each of length n).
    pub x0: Option<Vec<Vec<f64>>>,
}

/// `plant` with the given limits and x0 set, checked as the CLI checks `--u-max`/`--x-max`
/// (`limits::check_list`: > 0 or inf, one value or one per input/state); a bad value is a
/// usage error naming the argument.
fn with_limits(mut plant: Plant, args: &LimitArgs) -> Result<Plant> {
    let usage = |name: &'static str| move |problem: String| Error::Usage(format!("{name}: {problem}"));
    if let Some(u) = &args.u_max {
        plant.limits.inputs = limits::check_list(u, plant.m(), true).map_err(usage("u_max"))?;
    }
    if let Some(x) = &args.x_max {
        plant.limits.states = limits::check_list(x, plant.n(), true).map_err(usage("x_max"))?;
    }
    if let Some(points) = &args.x0 {
        let n = plant.n();
        for (i, p) in points.iter().enumerate() {
            if p.len() != n {
                return Err(usage("x0")(format!(
                    "point {} has {} entries, expected {n}",
                    i + 1,
                    p.len()
                )));
            }
            if let Some(x) = p.iter().find(|x| !x.is_finite()) {
                return Err(usage("x0")(format!(
                    "point {} has the entry {x}, expected finite numbers",
                    i + 1
                )));
            }
        }
        if points.is_empty() {
            return Err(usage("x0")("expected at least one point".into()));
        }
        plant.x0 = points.iter().map(|p| DVector::from_vec(p.clone())).collect();
    }
    Ok(plant)
}

/// A plant file, read and validated (a continuous-time file is discretised by ZOH).
pub fn load_plant(path: &std::path::Path) -> Result<Plant> {
    plant::load(Some(path))
}

/// The bundled QUBE-Servo 2 plant.
pub fn bundled_plant() -> Result<Plant> {
    plant::load(None)
}

/// The value named `name` among `options` (the CLI's value names), or a UsageError that
/// names `field` and the accepted names.
fn choice<T: Copy>(field: &str, name: &str, options: &[(&str, T)]) -> Result<T> {
    options
        .iter()
        .find(|(n, _)| *n == name)
        .map(|&(_, v)| v)
        .ok_or_else(|| {
            let names: Vec<String> = options.iter().map(|(n, _)| format!("{n:?}")).collect();
            Error::Usage(format!("{field}: expected {}, got {name:?}", names.join(" or ")))
        })
}

/// `"full"` or `"reduced"` (the CLI's `--formulation`).
fn formulation(name: &str) -> Result<ngd::Formulation> {
    choice(
        "formulation",
        name,
        &[("full", ngd::Formulation::Full), ("reduced", ngd::Formulation::Reduced)],
    )
}

/// `"clarabel"` or `"ipm"` (the CLI's `--solver`): the solver tried first; the other one
/// follows in the retry sequence.
fn solver(name: &str) -> Result<ngd::SolverChoice> {
    choice(
        "solver",
        name,
        &[
            ("clarabel", ngd::SolverChoice::Clarabel),
            ("ipm", ngd::SolverChoice::Ipm),
        ],
    )
}

/// One check of the certificate.
pub struct Check {
    pub name: String,
    pub value: f64,
    pub limit: f64,
    pub relation: String,
    pub passed: bool,
}

/// A certified NGD design (from `design` or `certify`), u = K x.
pub struct Design {
    pub alpha: f64,
    pub lambda: f64,
    pub formulation: String,
    pub k: DMatrix<f64>,
    /// Eigenvalues of A + BK, by descending modulus.
    pub poles: Vec<Complex<f64>>,
    pub y: DMatrix<f64>,
    pub f: DMatrix<f64>,
    pub sigma: DMatrix<f64>,
    pub m: DMatrix<f64>,
    pub p: DMatrix<f64>,
    /// Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W.
    pub sigma_inf: DMatrix<f64>,
    pub passed: bool,
    pub checks: Vec<Check>,
    /// The whole certificate as the library serialises it (summary.json's "certificate").
    pub certificate_json: serde_json::Value,
    /// Every solver attempt as the library serialises it (summary.json's "solver.attempts").
    pub attempts_json: serde_json::Value,
    /// The limit part of the certificate (summary.json's "certificate.limits"); null without
    /// limits.
    pub limits_json: serde_json::Value,
    /// The objective's name (`feasible`, `cost`, `effort`).
    pub objective: String,
    /// What the objective achieved (summary.json's "achieved"); null for `feasible`.
    pub achieved_json: serde_json::Value,
}

fn from_library(d: ngd::NgdDesign) -> Design {
    let checks = d
        .certificate
        .checks
        .iter()
        .map(|c| Check {
            name: c.name.to_string(),
            value: c.value,
            limit: c.limit,
            relation: c.relation.to_string(),
            passed: c.passed,
        })
        .collect();
    Design {
        alpha: d.params.alpha,
        lambda: d.params.lambda,
        formulation: match d.formulation {
            ngd::Formulation::Full => "full",
            ngd::Formulation::Reduced => "reduced",
        }
        .to_string(),
        passed: d.certificate.passed,
        checks,
        limits_json: serde_json::to_value(&d.certificate.limits).unwrap_or_default(),
        certificate_json: serde_json::to_value(&d.certificate).unwrap_or_default(),
        attempts_json: serde_json::to_value(&d.attempts).unwrap_or_default(),
        objective: d.achieved.as_ref().map_or("feasible", |a| a.objective).to_string(),
        achieved_json: serde_json::to_value(&d.achieved).unwrap_or_default(),
        k: d.point.k,
        poles: d.point.eigenvalues,
        y: d.point.y,
        f: d.point.f,
        sigma: d.point.sigma,
        m: d.point.m,
        p: d.point.p,
        sigma_inf: d.point.stationary_covariance,
    }
}

/// The question a design answers (the CLI's `--objective`): `"feasible"` (Theorem 1 alone),
/// `"cost"` with the weights (Q, R, N) (default Q = I, R = I, N = 0; checked as `lqr`'s),
/// or `"effort"`. Weights with another objective are a usage error.
pub fn objective(name: &str, weights: Option<Weights>, plant: &Plant) -> Result<ngd::Objective> {
    let (n, m) = (plant.n(), plant.m());
    match (name, weights) {
        ("feasible", None) => Ok(ngd::Objective::Feasible),
        ("effort", None) => Ok(ngd::Objective::Effort),
        ("cost", w) => {
            let w = w.unwrap_or_default();
            let weights = riccati::LqrWeights {
                q: w.q.unwrap_or_else(|| DMatrix::identity(n, n)),
                r: w.r.unwrap_or_else(|| DMatrix::identity(m, m)),
                n: w.n,
            };
            riccati::check_shapes("design", &weights, n, m)?;
            riccati::check_joint_psd("design", &weights)?;
            Ok(ngd::Objective::Cost(weights))
        }
        ("feasible" | "effort", Some(_)) => Err(Error::Usage(format!(
            "Q, R, N: the weights of objective=\"cost\", not of objective={name:?}"
        ))),
        _ => Err(Error::Usage(format!(
            "objective: expected \"feasible\", \"cost\" or \"effort\", got {name:?} (the smallest λ is min_lambda)"
        ))),
    }
}

/// The cost weights given to a call (None: the default).
#[derive(Debug, Clone, Default)]
pub struct Weights {
    pub q: Option<DMatrix<f64>>,
    pub r: Option<DMatrix<f64>>,
    pub n: Option<DMatrix<f64>>,
}

/// Theorem 1 for `plant` at (α, λ) with `objective`, solved and certified (`ngd::design`,
/// default options but the formulation and the first solver). `form` None: `"full"` for
/// `feasible`; an objective program is always the reduced form, so a formulation given with
/// it is a usage error (as the CLI's `--formulation`). `first` None: the CLI's default,
/// Clarabel for `feasible`, ngd-ipm for an objective (docs/solver.md).
pub fn design(
    plant: &Plant,
    alpha: f64,
    lambda: f64,
    form: Option<&str>,
    first: Option<&str>,
    objective: ngd::Objective,
) -> Result<Design> {
    let params = NgdParams::new(alpha, lambda)?;
    let optimum = objective.is_optimum();
    if optimum && form.is_some() {
        return Err(Error::Usage(format!(
            "formulation: objective={:?} is always solved in the reduced form; leave formulation out",
            objective.name()
        )));
    }
    let opts = ngd::DesignOptions {
        formulation: formulation(form.unwrap_or("full"))?,
        solver: solver(first.unwrap_or(if optimum { "ipm" } else { "clarabel" }))?,
        objective,
        ..Default::default()
    };
    ngd::design(plant, params, &opts).map(from_library)
}

/// The result of [`min_lambda`].
pub struct MinLambda {
    /// The certified design at the λ found.
    pub design: Design,
    /// Largest λ below the design's where the bisection found no design (None: none).
    pub lower: Option<f64>,
    /// Whether the theory proves there is no design at `lower`.
    pub lower_proven: bool,
    /// Designs solved by the bisection.
    pub solves: usize,
    /// The bisection's bracket width on λ.
    pub tolerance: f64,
    /// "limited" (a real minimum under the limits) or "numerical" (no limit: the infimum
    /// is 0, docs/theory.md (d); the value is where the numerics stop).
    pub kind: String,
    /// The limits that bind at the minimum, by name; empty without limits.
    pub binding: Vec<String>,
}

/// Bisection on λ for the fastest certified contraction at α (`ngd::min_lambda`).
pub fn min_lambda(plant: &Plant, alpha: f64, form: &str) -> Result<MinLambda> {
    let opts = ngd::DesignOptions {
        formulation: formulation(form)?,
        ..Default::default()
    };
    let m = ngd::min_lambda(plant, alpha, &opts)?;
    Ok(MinLambda {
        kind: serde_json::to_value(m.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        binding: m.binding,
        lower: m.lower,
        lower_proven: m.lower_proof.is_some(),
        solves: m.solves,
        tolerance: m.tolerance,
        design: from_library(m.design),
    })
}

/// Whether the given gain K (u = K x) is NGD-representable at (α, λ) (`ngd::certify_gain`).
pub fn certify(plant: &Plant, k: &DMatrix<f64>, alpha: f64, lambda: f64) -> Result<Design> {
    let params = NgdParams::new(alpha, lambda)?;
    ngd::certify_gain(plant, k, params, &ngd::DesignOptions::default()).map(from_library)
}

/// One point of a sweep.
pub struct SweepPoint {
    pub alpha: f64,
    /// "certified", "infeasible" or "failed" (the library's `Point::status`).
    pub status: &'static str,
    pub outcome: Result<Design>,
    /// Wall time of the design, seconds.
    pub time: f64,
}

/// Designs for every α in parallel, one Clarabel thread each (`ngd::sweep::run_grid`).
pub fn sweep(plant: &Plant, alphas: &[f64], lambda: f64, form: &str) -> Result<Vec<SweepPoint>> {
    let form = formulation(form)?;
    NgdParams::new(1.0, lambda)?;
    let bar = indicatif::ProgressBar::hidden();
    Ok(ngd::sweep::run_grid(plant, alphas, lambda, form, &bar)
        .into_iter()
        .map(|p| SweepPoint {
            alpha: p.alpha,
            status: p.status(),
            time: p.time,
            outcome: p.outcome.map(from_library),
        })
        .collect())
}

/// The stabilizing DARE solution for stage cost xᵀQx + 2xᵀNu + uᵀRu.
pub struct Lqr {
    /// u = K x.
    pub k: DMatrix<f64>,
    /// The stabilizing solution P.
    pub p: DMatrix<f64>,
    /// Eigenvalues of A + BK.
    pub poles: Vec<Complex<f64>>,
}

/// `riccati::dare` with `method` "doubling", "plain" or "newton" and the default options,
/// after the command line's weight checks (symmetric Q and R, [[Q, N], [Nᵀ, R]] ⪰ 0; R may
/// be singular).
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    n: Option<&DMatrix<f64>>,
    method: &str,
) -> Result<Lqr> {
    let method: riccati::Method = method.parse()?;
    let weights = riccati::LqrWeights {
        q: q.clone(),
        r: r.clone(),
        n: n.cloned(),
    };
    riccati::check_shapes("lqr", &weights, a.nrows(), b.ncols())?;
    riccati::check_joint_psd("lqr", &weights)?;
    let sol = riccati::dare(a, b, &weights, method, &riccati::DareOptions::default())?;
    Ok(Lqr {
        k: sol.k,
        p: sol.p,
        poles: sol.eigenvalues,
    })
}

/// For the binding's tests: a library error of the kinds no binding input reaches
/// ("numerical", "certificate", "output", "partial"); None for any other `kind`.
pub fn test_error(kind: &str) -> Option<Error> {
    Some(match kind {
        "numerical" => Error::Numerical("test".into()),
        "certificate" => Error::CertificateFailed("test".into()),
        "output" => Error::output("out", "test"),
        "partial" => Error::PartialFailure("test".into()),
        _ => return None,
    })
}

/// A DARE method by name (`riccati::Method`'s names: "doubling", "plain", "newton",
/// "pencil"); `None` for any other name.
pub fn dare_method(name: &str) -> Option<DareMethod> {
    name.parse().ok()
}

/// [`riccati::check_symmetric`]: `what: NAME is not symmetric (…)`, a usage error.
pub fn check_symmetric(what: &str, name: &str, m: &DMatrix<f64>) -> Result<()> {
    riccati::check_symmetric(what, name, m)
}

/// The stabilizing solution of the (generalized, with `e`) DARE
/// EᵀPE = Q + AᵀPA − (AᵀPB + N)(R + BᵀPB)⁻¹(BᵀPA + Nᵀ) for any symmetric weights with a
/// stabilizing solution (`riccati::dare_generalized`, default options): python-control's
/// and SciPy's `dare`. Shapes and symmetry are the caller's to check first (the binding
/// reports them as python-control does); the library checks them again.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    n: Option<&DMatrix<f64>>,
    e: Option<&DMatrix<f64>>,
    method: DareMethod,
) -> Result<Lqr> {
    let weights = riccati::LqrWeights {
        q: q.clone(),
        r: r.clone(),
        n: n.cloned(),
    };
    let sol = riccati::dare_generalized(a, b, e, &weights, method, &riccati::DareOptions::default())?;
    Ok(Lqr {
        k: sol.k,
        p: sol.p,
        poles: sol.eigenvalues,
    })
}

/// `margins::analyse` of u = K x (ngdctl's sign) with inputs named u1, u2, …, after the
/// shapes are checked: K must be m×n.
pub fn margins(a: &DMatrix<f64>, b: &DMatrix<f64>, k: &DMatrix<f64>, ts: f64) -> Result<ngdctl::margins::Margins> {
    let (n, m) = (a.nrows(), b.ncols());
    if k.shape() != (m, n) {
        return Err(Error::Usage(format!(
            "margins: K must be {m}x{n} (inputs x states), got {}x{}",
            k.nrows(),
            k.ncols()
        )));
    }
    let inputs: Vec<String> = (1..=m).map(|i| format!("u{i}")).collect();
    ngdctl::margins::analyse(a, b, k, ts, &inputs)
}

/// python-control's `dlqe(A, G, C, QN, RN)`: the steady-state Kalman filter for the process
/// noise G·w (w ~ N(0, QN)) and the measurement noise (RN), by `kalman::dlqe` on
/// W = G QN Gᵀ (detectability checked).
pub fn dlqe(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    c: &DMatrix<f64>,
    qn: &DMatrix<f64>,
    rn: &DMatrix<f64>,
) -> Result<ngdctl::kalman::Kalman> {
    let n = a.nrows();
    let shape = |name: &str, m: &DMatrix<f64>, rows: usize, cols: usize| match m.shape() == (rows, cols) {
        true => Ok(()),
        false => Err(Error::Usage(format!(
            "dlqe: {name} must be {rows}x{cols}, got {}x{}",
            m.nrows(),
            m.ncols()
        ))),
    };
    shape("A", a, n, n)?;
    shape("G", g, n, g.ncols())?;
    shape("C", c, c.nrows(), n)?;
    shape("QN", qn, g.ncols(), g.ncols())?;
    shape("RN", rn, c.nrows(), c.nrows())?;
    check_symmetric("dlqe", "QN", qn)?;
    check_symmetric("dlqe", "RN", rn)?;
    let w = g * qn * g.transpose();
    ngdctl::kalman::dlqe(a, &((&w + w.transpose()) * 0.5), c, rn, "dlqe")
}

/// `closed_loop::simulate` of `plant` under `ctrl` for the references `r` ((N + 1)×t) from the
/// plant's first x0, with its metrics at the plant's input limits (`seed` None: noise-free).
pub fn closed_loop(
    plant: &Plant,
    ctrl: &ngdctl::controller::Realisation,
    r: &DMatrix<f64>,
    seed: Option<u64>,
) -> Result<(ngdctl::closed_loop::Run, ngdctl::closed_loop::Tracking)> {
    if r.ncols() != ctrl.tracked.len() {
        return Err(Error::Usage(format!(
            "r: {} columns, expected one per tracked output ({})",
            r.ncols(),
            ctrl.tracked.len()
        )));
    }
    let run = ngdctl::closed_loop::simulate(plant, ctrl, r, seed)?;
    let metrics = ngdctl::closed_loop::tracking(&run, &plant.limits.inputs);
    Ok((run, metrics))
}
