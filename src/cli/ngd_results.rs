//! How an NGD design becomes output, shared by `design`, `certify`, `sweep` and `compare`:
//! the `--solver` and `--formulation` options, the default folder, the files and
//! summary.json fields of a design, and its text report. (Commands do not call each other;
//! what they share lives here.)

use super::outputs::{self, ControllerResult};
use super::Common;
use crate::ngd::certificate::{Check, LimitCertificate};
use crate::ngd::{self, NgdDesign, NgdParams};
use crate::plant::Plant;
use crate::report::{ControllerReport, NgdReport};
use clap::Args;

/// `--solver`, shared by `design`, `sweep`, `certify` and `compare`.
#[derive(Debug, Clone, Copy, Args)]
pub struct SolverArg {
    /// The conic solver tried first; the other one follows it in the retry sequence
    /// (docs/solver.md). Every point is polished and certified the same way.
    #[arg(long = "solver", value_enum, default_value_t = SolverName::Clarabel)]
    pub name: SolverName,
}

/// `--solver`: the command line's mirror of [`ngd::SolverChoice`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SolverName {
    /// Clarabel (the default).
    Clarabel,
    /// ngd-ipm, the structure-exploiting interior-point method (much faster from n ≈ 16).
    Ipm,
}

impl From<SolverArg> for ngd::SolverChoice {
    fn from(s: SolverArg) -> Self {
        match s.name {
            SolverName::Clarabel => ngd::SolverChoice::Clarabel,
            SolverName::Ipm => ngd::SolverChoice::Ipm,
        }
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

/// The folder of a design, `ngd-alpha-<α>[-lambda-<λ>]` (λ only when not the default); also
/// its label in figures and in compare's tables.
pub fn folder_name(p: NgdParams) -> String {
    let mut name = format!("ngd-alpha-{}", crate::format::shortest(p.alpha));
    if p.lambda != ngd::DEFAULT_LAMBDA {
        name += &format!("-lambda-{}", crate::format::shortest(p.lambda));
    }
    name
}

/// Files and summary fields of an NGD design.
pub fn controller_result<'a>(plant: &'a Plant, d: &'a NgdDesign) -> ControllerResult<'a> {
    ControllerResult {
        plant,
        label: folder_name(d.params),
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
    }
}

/// The human-readable report of a certified design.
pub fn text(plant: &Plant, d: &NgdDesign, dir: &std::path::Path) -> String {
    let c = &d.certificate;
    let mut s = format!(
        "NGD design: {} ({}), alpha = {}, lambda = {}\n",
        plant.name, plant.origin, d.params.alpha, d.params.lambda
    );
    s += "gain K (u = K x; MATLAB/python-control dlqr use u = -K x):\n";
    s += &outputs::matrix_table(&plant.inputs, &plant.states, &d.k);
    s += &format!("closed-loop eigenvalues: {}\n", outputs::eigen_list(&d.eigenvalues));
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
        ngd::Step::Solver(cfg) => format!(
            "solver: {} ({}), {}, {} iterations, {:.1} ms",
            cfg.solver.name(),
            cfg.label,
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
