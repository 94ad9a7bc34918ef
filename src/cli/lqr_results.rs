//! How an LQR controller becomes output, shared by `lqr` and `compare`: the `--riccati`
//! option, parsing and solving `--lqr` specs, the default folder, the files and
//! summary.json fields, and the text report.

use super::outputs::{self, ControllerResult};
use crate::error::{Error, Result};
use crate::format;
use crate::plant::Plant;
use crate::report::{ControllerReport, LqrReport};
use crate::riccati::{self, DareOptions, LqrDesign, Method};
use crate::weights::{self, WeightSpec};
use clap::{Args, ValueEnum};
use std::path::Path;

/// `--riccati`, shared by `lqr` and `compare`.
#[derive(Debug, Args)]
pub struct RiccatiArg {
    /// DARE method: structured doubling (quadratic convergence) or the plain fixed-point
    /// iteration (linear), both polished by Newton–Kleinman–Hewer; where they cannot give
    /// the stabilizing solution (R singular, Q blind to an unstable mode) the robust path
    /// runs and summary.json says so. `newton` runs the robust path directly: Newton–Hewer
    /// from the stabilizing gain of a regularized problem.
    #[arg(long = "riccati", value_enum, default_value_t = RiccatiChoice::Doubling)]
    pub method: RiccatiChoice,
}

/// The values of `--riccati`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RiccatiChoice {
    Doubling,
    Plain,
    Newton,
}

impl RiccatiArg {
    pub fn method(&self) -> Method {
        match self.method {
            RiccatiChoice::Doubling => Method::Doubling,
            RiccatiChoice::Plain => Method::Plain,
            RiccatiChoice::Newton => Method::Newton,
        }
    }
}

/// One solved LQR controller: the spec and the library's design.
pub struct LqrController {
    pub spec: WeightSpec,
    pub design: LqrDesign,
}

/// A weight spec's usage error as the error of the flag that gave it: the library's
/// `weights "<spec>": …` becomes `<flag> "<spec>": …`.
pub fn weights_error(flag: &str, e: Error) -> Error {
    match e {
        Error::Usage(m) => Error::Usage(match m.strip_prefix(weights::SUBJECT) {
            Some(rest) => format!("{flag}{rest}"),
            None => format!("{flag}: {m}"),
        }),
        other => other,
    }
}

/// Parses every `--lqr` value; two specs with the same label (the same weights) are an error.
pub fn parse_specs(raw: &[String]) -> Result<Vec<WeightSpec>> {
    let mut specs: Vec<WeightSpec> = Vec::with_capacity(raw.len());
    for (s, text) in raw.iter().map(|s| (weights::parse_weight_spec(s), s)) {
        let s = s.map_err(|e| weights_error("--lqr", e))?;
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

/// Resolves the spec for the plant (a weight problem is a usage error) and designs the
/// controller ([`riccati::dlqr`]); solver errors name the spec.
pub fn solve(plant: &Plant, spec: &WeightSpec, method: Method) -> Result<LqrController> {
    let weights = spec.resolve(plant).map_err(|e| weights_error("--lqr", e))?;
    let design = riccati::dlqr(plant, &weights, method, &DareOptions::default()).map_err(|e| match e {
        Error::Usage(m) => Error::Usage(format!("--lqr \"{spec}\": {m}")),
        Error::Numerical(m) => Error::Numerical(format!("--lqr \"{spec}\": {m}")),
        Error::Infeasible(m) => Error::Infeasible(format!("--lqr \"{spec}\": {m}")),
        e => e,
    })?;
    Ok(LqrController {
        spec: spec.clone(),
        design,
    })
}

/// Files and summary fields of an LQR controller (`command` is "lqr"; compare overrides it).
pub fn controller_result<'a>(plant: &'a Plant, c: &'a LqrController) -> ControllerResult<'a> {
    let d = &c.design;
    let s = &d.solution;
    // q.csv has the states as its columns, like p.csv; r.csv and n.csv the inputs (R is
    // m×m, N is n×m), so each reads back with `@file` as the same matrix.
    let mut extra_matrices = Vec::new();
    if c.spec.is_full() {
        extra_matrices.push(("q.csv", &plant.states[..], &d.weights.q));
        extra_matrices.push(("r.csv", &plant.inputs[..], &d.weights.r));
        if let Some(n) = &d.weights.n {
            extra_matrices.push(("n.csv", &plant.inputs[..], n));
        }
    }
    ControllerResult {
        plant,
        label: folder_name(&c.spec),
        contraction_radius: None,
        k: &s.k,
        eigenvalues: &s.eigenvalues,
        p: &s.p,
        stationary_covariance: &d.stationary_covariance,
        extra_matrices,
        command: "lqr",
        summary: ControllerReport::Lqr(LqrReport::new(&c.spec, d)),
        margins: outputs::margins(plant, &s.k),
    }
}

/// The human-readable report of one LQR controller with its margins.
pub fn text(plant: &Plant, c: &LqrController, margins: &crate::margins::Margins, dir: &Path) -> String {
    let s = &c.design.solution;
    let mut t = format!("LQR: {} ({}), {}\n", plant.name, plant.origin, c.spec);
    t += "gain K (u = K x; MATLAB/python-control dlqr use u = -K x):\n";
    t += &outputs::matrix_table(&plant.inputs, &plant.states, &s.k);
    t += &format!("closed-loop eigenvalues: {}\n", outputs::eigen_list(&s.eigenvalues));
    t += &format!("spectral radius rho(A+BK) = {:.9}\n", s.closed_loop_radius);
    let unit = s.method.pass_unit();
    if let Some(why) = &s.fallback {
        t += &format!(
            "DARE: {} did not give the stabilizing solution ({why}); solved by newton\n",
            s.requested
        );
    }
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
        format::sig(c.design.stationary_covariance.trace())
    );
    t += &outputs::margins_text(plant, margins);
    t += &outputs::tracking_text(plant, &c.design.solution.k);
    t += &format!("wrote {}\n", dir.display());
    t
}
