//! How an NGD design becomes output, shared by `design`, `certify`, `sweep` and `compare`:
//! the `--solver` and `--formulation` options, the default folder, the files and
//! summary.json fields of a design, and its text report. (Commands do not call each other;
//! what they share lives here.)

use super::outputs::{self, ControllerResult};
use super::Common;
use crate::error::{Error, Result};
use crate::ngd::certificate::{Check, LimitCertificate};
use crate::ngd::{self, NgdDesign, NgdParams};
use crate::plant::Plant;
use crate::report::{ControllerReport, NgdReport};
use clap::Args;

/// `--solver`, shared by `design`, `sweep`, `certify` and `compare`.
#[derive(Debug, Clone, Copy, Args)]
pub struct SolverArg {
    /// The conic solver tried first; the other one follows it in the retry sequence
    /// (docs/solver.md). Every point is polished and certified the same way. [default:
    /// clarabel for --objective feasible (the paper's point, which depends on the solver);
    /// ipm for an objective program, whose optimum both solvers agree on: ngd-ipm reaches a
    /// certified optimum where Clarabel's points fail the certificate (docs/solver.md)]
    #[arg(long = "solver", value_enum)]
    pub name: Option<SolverName>,
}

/// `--solver`: the command line's mirror of [`ngd::SolverChoice`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverName {
    /// Clarabel (the default).
    Clarabel,
    /// ngd-ipm, the structure-exploiting interior-point method (much faster from n ≈ 16).
    Ipm,
}

impl SolverArg {
    /// The solver tried first for `objective`: the one given, else [`default_solver`].
    pub fn choice(self, objective: &ngd::Objective) -> ngd::SolverChoice {
        match self.name {
            Some(SolverName::Clarabel) => ngd::SolverChoice::Clarabel,
            Some(SolverName::Ipm) => ngd::SolverChoice::Ipm,
            None => default_solver(objective),
        }
    }
}

/// The solver tried first when `--solver` is not given: Clarabel for Theorem 1 alone (its
/// point is the paper's and CVXPY's, and tests/design_oracle.rs checks it), ngd-ipm for an
/// objective program. Measured (docs/solver.md, "Objectives"): on the bundled cost program
/// both reach the same optimum (J within 8e-8) in about the same time (7–9 ms), while on the
/// cart plant and at λ = 0.9 only ngd-ipm's point certifies (Clarabel's stop with ρ above
/// √λ), and ngd-ipm is the faster solver from n ≈ 16 on.
pub fn default_solver(objective: &ngd::Objective) -> ngd::SolverChoice {
    match objective.is_optimum() {
        true => ngd::SolverChoice::Ipm,
        false => ngd::SolverChoice::Clarabel,
    }
}

/// `--formulation`: the command line's mirror of [`ngd::Formulation`] (the library type
/// knows no argument parser).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormulationArg {
    /// Theorem 1 exactly as printed: Y, Σ, M, F.
    Full,
    /// Σ eliminated and M dropped (Σ ⪰ W instead of the two M-blocks); M rebuilt after.
    Reduced,
}

impl From<FormulationArg> for ngd::Formulation {
    fn from(f: FormulationArg) -> Self {
        match f {
            FormulationArg::Full => ngd::Formulation::Full,
            FormulationArg::Reduced => ngd::Formulation::Reduced,
        }
    }
}

/// Whether long solves show progress (issue 19): stderr is a terminal, and neither --quiet
/// nor --format json.
pub fn shows_progress(common: &Common) -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && !common.quiet && !matches!(common.format, super::Format::Json)
}

/// `--objective`, shared by `design`, `sweep` and `compare`.
#[derive(Debug, Clone, Copy, Args)]
pub struct ObjectiveArg {
    /// What the design answers (docs/theory.md (f)): `feasible`, Theorem 1 alone (the paper's
    /// program: whichever feasible point the solver reaches, so it depends on the solver);
    /// `cost`, the smallest guaranteed stationary cost E[x'Qx + 2x'Nu + u'Ru] under --cost
    /// (an optimum, the same from every solver); `effort`, the smallest guaranteed peak of
    /// every input over the x0 set, in units of its limit, among designs whose invariant
    /// ellipsoid is at most 10 times the smallest (tr(W⁻¹Y)); `fastest`, the smallest λ under
    /// the limits (as --lambda min; without limits there is no finite answer).
    #[arg(long = "objective", id = "objective", value_enum, default_value_t = ObjectiveName::Feasible)]
    pub name: ObjectiveName,
}

/// `--objective`'s values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectiveName {
    /// Theorem 1 alone (the paper's point; solver-dependent).
    Feasible,
    /// The smallest guaranteed stationary cost under --cost.
    Cost,
    /// The smallest guaranteed peak input over the x0 set (with the tr(W⁻¹Y) cap).
    Effort,
    /// The smallest λ under the limits.
    Fastest,
}

/// The library objective of `name` (`fastest` is a bisection over `feasible` designs),
/// with the cost weights resolved for `plant` from `cost` (default [`DEFAULT_COST`]).
pub fn objective(name: ObjectiveName, cost: Option<&str>, plant: &Plant) -> crate::error::Result<ngd::Objective> {
    use crate::error::Error;
    if cost.is_some() && name != ObjectiveName::Cost {
        return Err(Error::Usage(format!(
            "--cost: weights the cost objective, but --objective is {}; add --objective cost",
            name.as_str()
        )));
    }
    Ok(match name {
        ObjectiveName::Feasible | ObjectiveName::Fastest => ngd::Objective::Feasible,
        ObjectiveName::Effort => ngd::Objective::Effort,
        ObjectiveName::Cost => ngd::Objective::Cost(cost_weights(cost.unwrap_or(DEFAULT_COST), plant)?),
    })
}

impl ObjectiveName {
    /// Its name on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ObjectiveName::Feasible => "feasible",
            ObjectiveName::Cost => "cost",
            ObjectiveName::Effort => "effort",
            ObjectiveName::Fastest => "fastest",
        }
    }
}

/// [`NgdParams::new`] with its errors naming the command's flags (`--alpha: …`).
pub fn params(alpha: f64, lambda: f64) -> crate::error::Result<NgdParams> {
    NgdParams::new(alpha, lambda).map_err(|e| match e {
        crate::error::Error::Usage(m) => crate::error::Error::Usage(format!("--{m}")),
        other => other,
    })
}

/// Weights of the cost objective (and compare's cost metric) when `--cost` is not given.
pub const DEFAULT_COST: &str = "Q=I,R=I";

/// `--cost SPEC` resolved for the plant, errors naming `--cost` (the parser says `--lqr`).
pub fn cost_weights(spec: &str, plant: &Plant) -> crate::error::Result<crate::riccati::LqrWeights> {
    let parsed = crate::weights::parse_weight_spec(spec).map_err(cost_error)?;
    parsed.resolve(plant).map_err(cost_error)
}

/// Maps a weight-spec error to name `--cost` instead of `--lqr`.
pub fn cost_error(e: crate::error::Error) -> crate::error::Error {
    super::lqr_results::weights_error("--cost", e)
}

/// The folder of a design, `ngd[-<objective>]-alpha-<α>[-lambda-<λ>]` (the objective for an
/// optimum, λ only when not the default); also its label in figures and in compare's tables.
pub fn folder_name(p: NgdParams, objective: &str) -> String {
    let prefix = match objective {
        "feasible" => "ngd".to_string(),
        name => format!("ngd-{name}"),
    };
    let mut name = format!("{prefix}-alpha-{}", crate::format::shortest(p.alpha));
    if p.lambda != ngd::DEFAULT_LAMBDA {
        name += &format!("-lambda-{}", crate::format::shortest(p.lambda));
    }
    name
}

/// The objective a design answered ("feasible" for Theorem 1 alone).
pub fn objective_name(d: &NgdDesign) -> &'static str {
    d.achieved.as_ref().map_or("feasible", |a| a.objective)
}

/// Files and summary fields of an NGD design.
pub fn controller_result<'a>(plant: &'a Plant, d: &'a NgdDesign) -> ControllerResult<'a> {
    ControllerResult {
        plant,
        label: folder_name(d.params, objective_name(d)),
        contraction_radius: Some(d.params.lambda.sqrt()),
        k: &d.k,
        eigenvalues: &d.eigenvalues,
        p: &d.p,
        stationary_covariance: &d.stationary_covariance,
        extra_matrices: vec![
            ("sigma.csv", &plant.states, &d.sigma),
            ("y.csv", &plant.states, &d.y),
            ("f.csv", &plant.states, &d.f),
            ("m.csv", &plant.states, &d.m),
        ],
        command: "design",
        summary: ControllerReport::Ngd(NgdReport::new(d)),
        margins: outputs::margins(plant, &d.k),
    }
}

/// The objective lines of a design's report: the question it answers and what it achieved.
pub fn objective_text(plant: &Plant, d: &NgdDesign) -> String {
    let Some(a) = &d.achieved else {
        return format!("objective: feasible. {}\n", crate::report::FEASIBLE_MEANING);
    };
    let mut s = match &a.refinement {
        Some(r) => format!(
            "objective: {} ({})\n  refined on the active face: KKT residual {} relative (solver's point: {}), {} Newton steps, active ranks {}{}\n",
            a.objective,
            crate::report::REFINED_MEANING,
            crate::format::sci(r.residual),
            crate::format::sci(r.residual_before),
            r.iterations,
            r.ranks.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
            match r.min_singular_value {
                Some(sv) => format!("; smallest singular value of its Jacobian {} (an isolated, hence unique, optimum: numerical evidence)", crate::format::sci(sv)),
                None => String::new(),
            }
        ),
        None => format!("objective: {} ({})\n", a.objective, crate::report::OPTIMUM_MEANING),
    };
    if let Some(c) = &a.cost {
        s += &match c.bound_proven {
            true => "  guaranteed stationary cost".to_string(),
            false => format!(
                "  stationary cost bound NOT PROVEN for the written numbers ((C) min eigenvalue {} < rounding bound {}):",
                crate::format::sci(c.bound_lmi_min_eig),
                crate::format::sci(c.bound_lmi_rounding)
            ),
        };
        s += &format!(
            " E[x'Qx + 2x'Nu + u'Ru] <= {} (the bound minimised; {}x the true cost)\n  true stationary cost of this gain (from Sigma_inf): {}\n  LQR optimum for the same weights, tr(P W): {}; price of the NGD structure (true / LQR): {}\n",
            crate::format::sig(c.bound),
            crate::format::sig(c.bound_over_true),
            crate::format::sig(c.true_cost),
            crate::format::sig(c.lqr_optimum),
            crate::format::sig(c.price),
        );
    }
    if let Some(e) = &a.effort {
        for (i, (peak, scale)) in e.guaranteed_peak.iter().zip(&e.scales).enumerate() {
            s += &format!(
                "  guaranteed peak |{}| <= {} over every noise-free trajectory from the x0 set ({} of its scale {})\n",
                plant.inputs[i],
                crate::format::sig(*peak),
                crate::format::sig(peak / scale),
                crate::format::sig(*scale),
            );
        }
    }
    s
}

/// The human-readable report of a certified design with its margins.
pub fn text(plant: &Plant, d: &NgdDesign, margins: &crate::margins::Margins, dir: &std::path::Path) -> String {
    let c = &d.certificate;
    let mut s = format!(
        "NGD design: {} ({}), alpha = {}, lambda = {}\n",
        plant.name, plant.origin, d.params.alpha, d.params.lambda
    );
    s += "gain K (u = K x; MATLAB/python-control dlqr use u = -K x):\n";
    s += &outputs::matrix_table(&plant.inputs, &plant.states, &d.k);
    s += &format!("closed-loop eigenvalues: {}\n", outputs::eigen_list(&d.eigenvalues));
    s += &objective_text(plant, d);
    s += &format!("certificate: {}\n", if c.passed { "PASSED" } else { "FAILED" });
    for ch in &c.checks {
        s += &check_line(ch, CHECK_NAME_WIDTH);
    }
    s += &format!("  Theorem 2 bound on alpha: 1/rho(Sigma P) = {:.6}\n", c.alpha_bound);
    s += &format!(
        "  trace Sigma (design) = {:.6}, trace Sigma_inf (true stationary covariance) = {:.6}, ||Sigma - Sigma_inf||/||Sigma_inf|| = {:.3}\n",
        c.trace_sigma, c.trace_stationary, c.sigma_vs_stationary_relative
    );
    if let Some(raw) = &c.before_polish {
        s += &format!(
            "  before polishing (the point as returned): equality residual {:.3e}, LMI min eigenvalues (scaled) {:.3e}, {:.3e}, {:.3e}, asymmetry {:.1e}\n",
            raw.equality_residual,
            raw.lmi_min_eig_scaled[0],
            raw.lmi_min_eig_scaled[1],
            raw.lmi_min_eig_scaled[2],
            raw.asymmetry
        );
    }
    s += &format!(
        "  kappa(Y) = {:.3e} (the eigenvalue-identity limit grows with its square root); ||L^-1 (A+BK) L - (I - 2 alpha L^-1 Sigma L^-T)|| = {:.3e} (Y = L L^T)\n",
        c.y_condition, c.eigen_identity_basis_error
    );
    if let Some(l) = &c.limits {
        s += &limits_text(plant, l);
    }
    if let Some(a) = d.attempts.last() {
        s += &method_line(a, d.attempts.len());
    }
    s += &outputs::margins_text(plant, margins);
    s += &outputs::tracking_text(plant, &d.k);
    s += &format!("wrote {}\n", dir.display());
    s
}

/// What produced the point: the construction (its poles) or the solver (its status and
/// iterations), its time, and which attempt of the retry sequence (of `attempts`) it was.
fn method_line(a: &ngd::Attempt, attempts: usize) -> String {
    let mut s = match &a.settings {
        ngd::Step::Construction(con) => format!(
            "method: {}{} (no solver; docs/theory.md (c)){}, {:.1} ms",
            con.method,
            match con.poles.is_empty() {
                true => String::new(),
                false => format!(
                    " at poles {}",
                    outputs::eigen_list(
                        &con.poles
                            .iter()
                            .map(|&p| nalgebra::Complex::new(p, 0.0))
                            .collect::<Vec<_>>()
                    )
                ),
            },
            if con.balanced { ", built in balanced units" } else { "" },
            a.solve_time * 1e3
        ),
        step => format!(
            "solver: {} ({}), {}, {} iterations, {:.1} ms",
            step.solver().map_or("none", ngd::SolverChoice::name),
            step.label(),
            a.status,
            a.iterations,
            a.solve_time * 1e3
        ),
    };
    if attempts > 1 {
        s += &format!(" (attempt {attempts} of the retry sequence)");
    }
    s.push('\n');
    s
}

/// Width of the name column of the certificate table.
const CHECK_NAME_WIDTH: usize = 52;

/// One line of the certificate table: name, value, relation, limit, verdict.
fn check_line(ch: &Check, width: usize) -> String {
    format!(
        "  {:<width$} {:>12.4e} {} {:.3e}  {}\n",
        ch.name,
        ch.value,
        ch.relation,
        ch.limit,
        match (ch.informative, ch.passed) {
            (false, _) => "uninformative (limit above 1% of rho)",
            (true, true) => "ok",
            (true, false) => "FAIL",
        }
    )
}

/// The limits section of a design's report: the limits and the x0 set, the LMI and the
/// simulation checks, the peak of every limited input and state against its limit, the
/// tightest limit, and what is guaranteed (docs/theory.md (e)).
fn limits_text(plant: &Plant, l: &LimitCertificate) -> String {
    let mut s = format!(
        "{}\n",
        super::limit_args::describe(plant).unwrap_or_else(|| "limits: none".into())
    );
    let checks = || {
        l.x0_checks
            .iter()
            .chain(&l.input_checks)
            .chain(&l.state_checks)
            .chain(&l.peak_checks)
    };
    let width = checks()
        .map(|ch| ch.name.chars().count())
        .fold(CHECK_NAME_WIDTH, usize::max);
    for ch in checks() {
        s += &check_line(ch, width);
    }
    let peaks = plant
        .inputs
        .iter()
        .zip(&plant.input_units)
        .zip(l.peaks.inputs.iter().zip(&l.input_ratios))
        .chain(
            plant
                .states
                .iter()
                .zip(&plant.state_units)
                .zip(l.peaks.states.iter().zip(&l.state_ratios)),
        );
    for ((name, u), (peak, ratio)) in peaks {
        if let Some(r) = ratio {
            s += &format!(
                "  peak |{name}| = {}{} = {} of its limit (noise-free, over the x0 set)\n",
                crate::format::sig_trim(*peak),
                outputs::unit_suffix(u),
                crate::format::sig_trim(*r)
            );
        }
    }
    if let Some(t) = &l.tightest {
        s += &format!("  tightest: {t}\n");
    }
    s
}

/// From this n on, the text report of a full-formulation design suggests the reduced one.
pub const REDUCED_HINT_N: usize = 16;

/// The paper's step sizes, the default NGD designs of `compare` and `robust`.
pub const PAPER_ALPHAS: [f64; 3] = [0.01, 0.018, 0.025];

/// Checks and de-duplicates an `--alpha` list (the paper's set when empty): one folder per
/// α, so an α given twice is a usage error.
pub fn alpha_list(given: &[f64], lambda: f64) -> Result<Vec<NgdParams>> {
    let list: &[f64] = if given.is_empty() { &PAPER_ALPHAS } else { given };
    let mut out: Vec<NgdParams> = Vec::new();
    for &a in list {
        let p = params(a, lambda)?;
        if out.iter().any(|q| q.alpha == a) {
            return Err(Error::Usage(format!("--alpha: {a} is given twice")));
        }
        out.push(p);
    }
    Ok(out)
}
