//! `ngdctl lqr`: discrete LQR gains from the DARE (structured doubling or the plain
//! iteration, polished by Newton–Kleinman–Hewer), one folder per `--lqr` spec, written in
//! the same files and formats as `design`.

use super::outputs::{self, ControllerResult};
use super::Common;
use crate::error::{Error, Result};
use crate::linalg;
use crate::plant::Plant;
use crate::riccati::{self, DareOptions, DareSolution, LqrWeights, Method};
use crate::weights::{self, WeightSpec};
use clap::{Args, ValueEnum};
use nalgebra::{Complex, DMatrix};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct LqrArgs {
    #[command(flatten)]
    pub common: Common,
    /// LQR weights, one controller per value: Q=I,R=1 · Q=0.001I,R=100 · Q=5000*I ·
    /// Q=diag(1,1,10,10),R=0.1 · R=diag(…) for several inputs. A missing Q or R is I.
    #[arg(long = "lqr", value_name = "SPEC", required = true, allow_negative_numbers = true)]
    pub lqr: Vec<String>,
    #[command(flatten)]
    pub riccati: RiccatiArg,
}

/// `--riccati`, shared by `lqr` and `compare`.
#[derive(Debug, Args)]
pub struct RiccatiArg {
    /// DARE solver: structured doubling (quadratic convergence) or the plain fixed-point
    /// iteration (linear); both end with Newton–Kleinman–Hewer polishing.
    #[arg(long = "riccati", value_enum, default_value_t = RiccatiChoice::Doubling)]
    pub method: RiccatiChoice,
}

/// The values of `--riccati`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RiccatiChoice {
    Doubling,
    Plain,
}

impl RiccatiArg {
    pub fn method(&self) -> Method {
        match self.method {
            RiccatiChoice::Doubling => Method::Doubling,
            RiccatiChoice::Plain => Method::Plain,
        }
    }
}

/// One solved LQR controller.
pub struct LqrController {
    pub spec: WeightSpec,
    pub weights: LqrWeights,
    pub solution: DareSolution,
    /// A + BK.
    pub closed_loop: DMatrix<f64>,
    /// Eigenvalues of A + BK, by descending modulus.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Σ∞ = (A+BK) Σ∞ (A+BK)ᵀ + W.
    pub stationary_covariance: DMatrix<f64>,
}

/// Parses every `--lqr` value; two specs with the same label (the same weights) are an error.
pub fn parse_specs(raw: &[String]) -> Result<Vec<WeightSpec>> {
    let mut specs: Vec<WeightSpec> = Vec::with_capacity(raw.len());
    for (s, text) in raw.iter().map(|s| (weights::parse_weight_spec(s), s)) {
        let s = s?;
        if let Some(prev) = specs.iter().find(|p| p.label == s.label) {
            return Err(Error::Usage(format!(
                "--lqr \"{text}\": the same weights as an earlier --lqr ({prev}); each controller needs its own folder lqr-{}",
                s.label
            )));
        }
        specs.push(s);
    }
    Ok(specs)
}

/// Folder name `lqr-<label>`.
pub fn folder_name(spec: &WeightSpec) -> String {
    format!("lqr-{}", spec.label)
}

/// out/<plant>/lqr-<label>/.
pub fn default_dir(plant: &Plant, spec: &WeightSpec) -> PathBuf {
    PathBuf::from("out").join(&plant.name).join(folder_name(spec))
}

/// Builds the weights for the plant's dimensions (a size mismatch is a usage error), solves
/// the DARE and the closed-loop stationary covariance.
pub fn solve(plant: &Plant, spec: &WeightSpec, method: Method) -> Result<LqrController> {
    let weights = spec.to_weights(plant.n(), plant.m())?;
    let solution =
        riccati::dare(&plant.a, &plant.b, &weights, method, &DareOptions::default()).map_err(|e| match e {
            Error::Usage(m) => Error::Usage(format!("--lqr \"{spec}\": {m}")),
            Error::Numerical(m) => Error::Numerical(format!("--lqr \"{spec}\": {m}")),
            e => e,
        })?;
    let closed_loop = &plant.a + &plant.b * &solution.k;
    let eigenvalues = linalg::eigenvalues(&closed_loop)?;
    let stationary_covariance = linalg::dlyap(&closed_loop, &plant.w)?;
    Ok(LqrController {
        spec: spec.clone(),
        weights,
        solution,
        closed_loop,
        eigenvalues,
        stationary_covariance,
    })
}

/// Files and summary fields of an LQR controller (`command` is "lqr"; compare overrides it).
pub fn controller_result<'a>(plant: &'a Plant, c: &'a LqrController) -> ControllerResult<'a> {
    let s = &c.solution;
    ControllerResult {
        plant,
        label: folder_name(&c.spec),
        contraction_radius: None,
        k: &s.k,
        eigenvalues: &c.eigenvalues,
        p: &s.p,
        stationary_covariance: &c.stationary_covariance,
        extra_matrices: Vec::new(),
        summary: json!({
            "command": "lqr",
            "controller": "lqr",
            "status": "converged",
            "weights": {
                "spec": c.spec.to_string(),
                "label": c.spec.label,
                "Q": crate::export::json::matrix(&c.weights.q),
                "R": crate::export::json::matrix(&c.weights.r),
            },
            "dare": s.stats(),
            "spectral_radius": s.closed_loop_radius,
            "trace_stationary_covariance": c.stationary_covariance.trace(),
            "note": "K = -(R + B^T P B)^-1 B^T P A for u = K x; MATLAB's and python-control's dlqr return -K. p.csv is the stabilizing DARE solution P; stationary_covariance.csv is Sigma_inf = (A+BK) Sigma_inf (A+BK)^T + W",
        }),
    }
}

pub fn run(args: LqrArgs) -> Result<()> {
    let specs = parse_specs(&args.lqr)?;
    let plant = args.common.load_plant()?;
    let method = args.riccati.method();
    // Everything is solved before anything is written.
    let controllers = specs
        .iter()
        .map(|s| solve(&plant, s, method))
        .collect::<Result<Vec<_>>>()?;
    let several = controllers.len() > 1;
    let mut staged = Vec::new();
    for c in &controllers {
        let dir = match (&args.common.out, several) {
            (Some(out), false) => out.clone(),
            (Some(out), true) => out.join(folder_name(&c.spec)),
            (None, _) => default_dir(&plant, &c.spec),
        };
        let result = controller_result(&plant, c);
        let tr = crate::sim::from_x0(&plant, &c.solution.k, args.common.steps);
        let (fs, summary) = outputs::files(&result, &tr, &args.common);
        staged.push((dir, fs, summary));
    }
    outputs::commit(
        &args.common,
        &staged.iter().map(|(d, fs, _)| (d.clone(), fs)).collect::<Vec<_>>(),
    )?;
    let summaries: Vec<Value> = staged.iter().map(|(_, _, s)| s.clone()).collect();
    let doc = if several {
        Value::Array(summaries.clone())
    } else {
        summaries[0].clone()
    };
    outputs::print(&args.common, &doc, || {
        controllers
            .iter()
            .zip(&staged)
            .map(|(c, (dir, _, _))| text(&plant, c, dir))
            .collect::<Vec<_>>()
            .join("\n")
    })?;
    Ok(())
}

/// The human-readable report of one LQR controller.
pub fn text(plant: &Plant, c: &LqrController, dir: &Path) -> String {
    let s = &c.solution;
    let mut t = format!("LQR: {} ({}), {}\n", plant.name, plant.origin, c.spec);
    t += "gain K (u = K x; MATLAB/python-control dlqr use u = -K x):\n";
    t += &outputs::matrix_table(&plant.inputs, &plant.states, &s.k);
    t += &format!("closed-loop eigenvalues: {}\n", outputs::eigen_list(&c.eigenvalues));
    t += &format!("spectral radius rho(A+BK) = {:.9}\n", s.closed_loop_radius);
    let unit = match s.method {
        Method::Doubling => "passes",
        Method::Plain => "steps",
    };
    t += &format!(
        "DARE ({}): {} {unit}, {} Newton step{}, relative residual {:.3e} (before Newton {:.3e})\n",
        s.method,
        s.passes,
        s.newton_steps,
        if s.newton_steps == 1 { "" } else { "s" },
        s.residual,
        s.residual_before_newton
    );
    t += &format!(
        "trace Sigma_inf (stationary covariance) = {}\n",
        sig(c.stationary_covariance.trace())
    );
    t += &format!("wrote {}\n", dir.display());
    t
}

/// Six significant digits, exponent form outside [1e-3, 1e6) (for text tables).
pub fn sig(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.5e}")
    }
}
