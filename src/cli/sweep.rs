//! `ngdctl sweep`: NGD designs over a grid of α, in parallel, with Corollary 1's predicted
//! eigenvalue sensitivity beside the finite-difference one.

use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::{Error, Result};
use crate::export::{csv, json, FileSet};
use crate::format::{optional, shortest};
use crate::grid::{self, Spacing};
use crate::ngd::sweep::{run_grid_with, GridPoint};
use crate::ngd::{self, NgdDesign, NgdParams};
use crate::plant::Plant;
use crate::report::{Eigenvalue, Envelope, LimitsReport, PlantReport, SweepLimitUse, SweepReport, SweepRowReport};
use clap::Args;
use std::io::IsTerminal;

#[derive(Debug, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub common: Common,
    /// α grid: START:STOP:COUNT (linear, both ends included) or a comma list.
    #[arg(
        long,
        value_name = "SPEC",
        conflicts_with = "alpha_log",
        required_unless_present = "alpha_log"
    )]
    pub alpha: Option<String>,
    /// α grid with logarithmic spacing: START:STOP:COUNT.
    #[arg(long, value_name = "SPEC")]
    pub alpha_log: Option<String>,
    /// Contraction rate 0 < λ < 1 for every design.
    #[arg(long, default_value_t = ngd::DEFAULT_LAMBDA, allow_negative_numbers = true)]
    pub lambda: f64,
    /// The conic program solved (see `ngdctl design --help`).
    #[arg(long, value_enum, default_value_t = super::ngd_results::FormulationArg::Full)]
    pub formulation: super::ngd_results::FormulationArg,
    #[command(flatten)]
    pub solver: super::ngd_results::SolverArg,
    #[command(flatten)]
    pub objective: super::ngd_results::ObjectiveArg,
    /// Weights of `--objective cost`, as for `design` [default: Q=I,R=I].
    #[arg(long, value_name = "SPEC", allow_negative_numbers = true)]
    pub cost: Option<String>,
    #[command(flatten)]
    pub limits: super::limit_args::LimitArgs,
}

/// Real parts of the closed-loop eigenvalues sorted descending, paired with ΣP's
/// eigenvalues ascending (λᵢ = 1 − 2α μᵢ pairs them in these orders).
fn eigen_pairs(d: &NgdDesign) -> Vec<(nalgebra::Complex<f64>, f64)> {
    let mut e = d.eigenvalues.clone();
    e.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    e.into_iter()
        .zip(d.certificate.sigma_p_eigenvalues.iter().copied())
        .collect()
}

/// How a sweep point's design was produced: "clarabel" or "ipm" (a solver point) or
/// "constructive" (the solver-free pole-placement fallback, whose gain does not depend on
/// α); None for a failed point.
fn method(p: &GridPoint) -> Option<&'static str> {
    let d = p.outcome.as_ref().ok()?;
    Some(match d.attempts.last().map(|a| &a.settings) {
        Some(ngd::Step::Ipm(_)) => "ipm",
        Some(ngd::Step::Clarabel(_)) => "clarabel",
        _ => "constructive",
    })
}

/// Finite-difference ∂λᵢ/∂α at point j from its certified neighbours produced by the same
/// method (central where both exist, one-sided at the ends or next to a failed point or a
/// point of the other method): a difference between a solver point and a constructed one
/// would measure the switch of method, not a sensitivity.
fn finite_difference(points: &[GridPoint], j: usize, i: usize) -> Option<f64> {
    let kind = method(&points[j])?;
    let re = |p: &GridPoint| {
        let d = p.outcome.as_ref().ok()?;
        (method(p) == Some(kind)).then(|| eigen_pairs(d)[i].0.re)
    };
    let left = j
        .checked_sub(1)
        .and_then(|l| re(&points[l]).map(|v| (points[l].alpha, v)));
    let right = points.get(j + 1).and_then(|r| re(r).map(|v| (r.alpha, v)));
    let here = re(&points[j]).map(|v| (points[j].alpha, v));
    let ((a0, v0), (a1, v1)) = match (left, here, right) {
        (Some(l), _, Some(r)) => (l, r),
        (Some(l), Some(h), None) => (l, h),
        (None, Some(h), Some(r)) => (h, r),
        _ => return None,
    };
    (a1 != a0).then(|| (v1 - v0) / (a1 - a0))
}

/// `sweep`'s arguments, checked: the grid of (α, λ), the plant with its limits, the solver
/// options and the output settings.
struct SweepRun {
    plant: Plant,
    /// One checked (α, λ) per point, in grid order.
    grid: Vec<NgdParams>,
    /// λ of every point.
    lambda: f64,
    opts: ngd::DesignOptions,
    /// Whether the count of finished points is drawn on stderr (a terminal, not --quiet).
    bar: bool,
    output: Output,
}

impl SweepRun {
    fn from_args(args: SweepArgs) -> Result<Self> {
        let alphas = match (&args.alpha, &args.alpha_log) {
            (Some(s), _) => grid::parse("--alpha", s, Spacing::Linear)?,
            (None, Some(s)) => grid::parse("--alpha-log", s, Spacing::Log)?,
            (None, None) => return Err(Error::Usage("give --alpha or --alpha-log".into())),
        };
        // The grid's values are finite and > 0, so this is where a bad λ is refused.
        let grid = alphas
            .iter()
            .map(|&alpha| super::ngd_results::params(alpha, args.lambda))
            .collect::<Result<Vec<_>>>()?;
        let bar = std::io::stderr().is_terminal() && !args.common.quiet;
        let (plant, output) = options::load(args.common, Some(&args.limits), None)?;
        // The bar counts points; the per-solve progress of `design` stays off in a sweep.
        use super::ngd_results::{objective, ObjectiveName};
        if args.objective.name == ObjectiveName::Fastest {
            return Err(Error::Usage(
                "--objective fastest: a sweep designs at one λ per α; ask for the smallest λ with `ngdctl design --objective fastest`".into(),
            ));
        }
        let objective = objective(args.objective.name, args.cost.as_deref(), &plant)?;
        let opts = options::design_options(args.solver, Some(args.formulation), false, false, objective);
        Ok(SweepRun {
            plant,
            grid,
            lambda: args.lambda,
            opts,
            bar,
            output,
        })
    }
}

pub fn run(args: SweepArgs) -> Result<()> {
    let run = SweepRun::from_args(args)?;
    let (points, wall) = solve(&run);
    let plant = &run.plant;
    let limited = plant.limits.is_active();
    let rows: Vec<SweepRowReport> = points.iter().map(|p| row(p, limited)).collect();
    let mut fs = files(&run, &points, &rows);
    let failed = points.iter().filter(|p| p.outcome.is_err()).count();
    let mut summary = json::value(&SweepReport {
        envelope: Envelope::new("sweep"),
        plant: PlantReport::new(plant),
        lambda: run.lambda,
        points: points.len(),
        certified: points.len() - failed,
        failed,
        wall_time_s: wall,
        rows: rows.clone(),
        limits: LimitsReport::of(plant),
    });
    fs.add_marker(&mut summary);
    let dir = run.output.dir_or_default(plant, "sweep");
    outputs::commit(&run.output, &[(dir.clone(), &fs)])?;
    outputs::print(&run.output, &summary, || {
        let mut s = text(&points, &rows, &dir, wall);
        if let Some(l) = super::limit_args::describe(plant) {
            s = format!("{l}\n{s}");
        }
        s
    })?;
    if failed > 0 {
        return Err(Error::PartialFailure(format!(
            "{failed} of {} sweep points were not certified (see {})",
            points.len(),
            dir.join("sweep.csv").display()
        )));
    }
    Ok(())
}

/// Designs every α of the grid in parallel (a bar on stderr counts them); returns the points
/// in grid order and the wall time in seconds.
fn solve(run: &SweepRun) -> (Vec<GridPoint>, f64) {
    let progress = match run.bar {
        true => indicatif::ProgressBar::new(run.grid.len() as u64),
        false => indicatif::ProgressBar::hidden(),
    };
    let t0 = std::time::Instant::now();
    let alphas: Vec<f64> = run.grid.iter().map(|p| p.alpha).collect();
    let points = run_grid_with(&run.plant, &alphas, run.lambda, &run.opts, &progress);
    progress.finish_and_clear();
    (points, t0.elapsed().as_secs_f64())
}

/// One point's numbers (summary.json's row; sweep.csv and the text table format them).
fn row(p: &GridPoint, limited: bool) -> SweepRowReport<'_> {
    let d = p.outcome.as_ref().ok();
    let c = d.map(|d| &d.certificate);
    let (u_ratio, x_ratio) = max_ratios(d);
    SweepRowReport {
        alpha: p.alpha,
        status: p.status(),
        spectral_radius: c.map(|c| c.spectral_radius),
        rho_sigma_p: c.map(|c| c.rho_sigma_p),
        alpha_bound: c.map(|c| c.alpha_bound),
        alpha_margin: c.map(|c| c.alpha_margin),
        gain_norm: d.and_then(|d| crate::linalg::norm2(&d.k).ok()),
        trace_sigma: c.map(|c| c.trace_sigma),
        trace_stationary: c.map(|c| c.trace_stationary),
        solve_time_s: p.time,
        message: p
            .outcome
            .as_ref()
            .err()
            .map(|e| e.to_string())
            .filter(|m| !m.is_empty()),
        method: method(p),
        eigenvalues: d.map(|d| Eigenvalue::all(&d.eigenvalues)),
        limits: limited.then(|| SweepLimitUse {
            max_input_ratio: u_ratio,
            max_state_ratio: x_ratio,
            tightest: c.and_then(|c| c.limits.as_ref()).and_then(|l| l.tightest.as_deref()),
        }),
    }
}

/// The columns of sweep.csv; [`LIMIT_HEADER`] follows them when limits are active.
const HEADER: [&str; 13] = [
    "alpha",
    "status",
    "spectral_radius",
    "rho_sigma_p",
    "alpha_bound",
    "alpha_margin",
    "gain_norm",
    "trace_sigma",
    "trace_stationary",
    "iterations",
    "solve_time_s",
    "message",
    "method",
];

/// The limit columns of sweep.csv.
const LIMIT_HEADER: [&str; 2] = ["max_input_ratio", "max_state_ratio"];

/// The columns of eigenvalues.csv: one row per certified point and eigenvalue.
const EIGEN_HEADER: [&str; 8] = [
    "alpha",
    "index",
    "re",
    "im",
    "abs",
    "sigma_p_eigenvalue",
    "paper_sensitivity",
    "finite_difference_sensitivity",
];

/// sweep.csv, eigenvalues.csv and with --plot sweep.svg.
fn files(run: &SweepRun, points: &[GridPoint], rows: &[SweepRowReport]) -> FileSet {
    let mut header = HEADER.to_vec();
    if run.plant.limits.is_active() {
        header.extend(LIMIT_HEADER);
    }
    let cells: Vec<Vec<String>> = points.iter().zip(rows).map(|(p, r)| csv_row(p, r)).collect();
    let mut fs = FileSet::new();
    fs.add("sweep.csv", csv::table(&header, &cells));
    fs.add("eigenvalues.csv", csv::table(&EIGEN_HEADER, &eigen_rows(points)));
    if run.output.plot {
        fs.add("sweep.svg", figure(points, run.lambda, &run.output));
    }
    fs
}

/// A row of sweep.csv: the numbers of `r` as text, with the solver's iteration count.
fn csv_row(p: &GridPoint, r: &SweepRowReport) -> Vec<String> {
    let iterations = p
        .outcome
        .as_ref()
        .ok()
        .and_then(|d| d.attempts.last())
        .map(|a| a.iterations as f64);
    let mut cells = vec![
        shortest(r.alpha),
        r.status.to_string(),
        optional(r.spectral_radius),
        optional(r.rho_sigma_p),
        optional(r.alpha_bound),
        optional(r.alpha_margin),
        optional(r.gain_norm),
        optional(r.trace_sigma),
        optional(r.trace_stationary),
        optional(iterations),
        shortest(r.solve_time_s),
        r.message.clone().unwrap_or_default(),
        r.method.unwrap_or_default().to_string(),
    ];
    if let Some(l) = &r.limits {
        cells.extend([optional(l.max_input_ratio), optional(l.max_state_ratio)]);
    }
    cells
}

/// The rows of eigenvalues.csv: per certified point, each closed-loop eigenvalue with its
/// ΣP eigenvalue, Corollary 1's sensitivity −2μ and the finite-difference one.
fn eigen_rows(points: &[GridPoint]) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for (j, p) in points.iter().enumerate() {
        let Ok(d) = &p.outcome else { continue };
        for (i, (z, mu)) in eigen_pairs(d).into_iter().enumerate() {
            rows.push(vec![
                shortest(p.alpha),
                (i + 1).to_string(),
                shortest(z.re),
                shortest(z.im),
                shortest(z.norm()),
                shortest(mu),
                shortest(-2.0 * mu),
                optional(finite_difference(points, j, i)),
            ]);
        }
    }
    rows
}

/// Eigenvalue loci and ρ(A+BK) against α with Theorem 2's margin and √λ (NaN gaps at
/// failed points).
fn figure(points: &[GridPoint], lambda: f64, output: &Output) -> String {
    let alphas: Vec<f64> = points.iter().map(|p| p.alpha).collect();
    let get = |f: &dyn Fn(&NgdDesign) -> f64| -> Vec<f64> {
        points
            .iter()
            .map(|p| p.outcome.as_ref().map(f).unwrap_or(f64::NAN))
            .collect()
    };
    let eigs: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            p.outcome
                .as_ref()
                .map(|d| eigen_pairs(d).iter().map(|(z, _)| z.re).collect())
                .unwrap_or_default()
        })
        .collect();
    let rho = get(&|d| d.certificate.spectral_radius);
    let bound = get(&|d| d.certificate.alpha_bound);
    crate::export::svg::sweep_figure(&alphas, &eigs, &rho, &bound, Some(lambda.sqrt()), output.plot_size)
}

/// The largest peak/limit ratio over the limited inputs and over the limited states of a
/// certified point (None: failed, or nothing of that kind limited).
fn max_ratios(d: Option<&NgdDesign>) -> (Option<f64>, Option<f64>) {
    let Some(l) = d.and_then(|d| d.certificate.limits.as_ref()) else {
        return (None, None);
    };
    let max = |v: &[Option<f64>]| v.iter().flatten().copied().reduce(f64::max);
    (max(&l.input_ratios), max(&l.state_ratios))
}

/// At most this many rows are printed; sweep.csv has all of them.
const MAX_PRINTED: usize = 60;

/// A number of the table with six decimals, `-` where there is none.
fn cell(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), |v| format!("{v:.6}"))
}

/// With limits, two columns before `method`: the largest peak/limit of the inputs and of
/// the states.
fn ratio_cells(limits: Option<(String, String)>) -> String {
    limits.map_or_else(String::new, |(u, x)| format!(" {u:>10} {x:>10}"))
}

/// The printed table (every `step`th row of at most [`MAX_PRINTED`]) and the summary line.
fn text(points: &[GridPoint], rows: &[SweepRowReport], dir: &std::path::Path, wall: f64) -> String {
    let limited = rows.first().is_some_and(|r| r.limits.is_some());
    let mut s = format!(
        "{:>12} {:>10} {:>10} {:>12} {:>12} {:>10} {:>10} {:>10} {:>8}{}  {}\n",
        "alpha",
        "status",
        "rho",
        "a*rho(SP)",
        "1/rho(SP)",
        "||K||",
        "tr Sigma",
        "tr S_inf",
        "ms",
        ratio_cells(limited.then(|| ("u/limit".into(), "x/limit".into()))),
        "method"
    );
    let step = points.len().div_ceil(MAX_PRINTED).max(1);
    for r in rows.iter().step_by(step) {
        let limits = r
            .limits
            .as_ref()
            .map(|l| (cell(l.max_input_ratio), cell(l.max_state_ratio)));
        s += &format!(
            "{:>12} {:>10} {:>10} {:>12} {:>12} {:>10.4} {:>10} {:>10} {:>8.1}{}  {}\n",
            crate::format::sig_trim(r.alpha),
            r.status,
            cell(r.spectral_radius),
            cell(r.alpha_margin),
            cell(r.alpha_bound),
            r.gain_norm.unwrap_or(f64::NAN),
            cell(r.trace_sigma),
            cell(r.trace_stationary),
            r.solve_time_s * 1e3,
            ratio_cells(limits),
            r.method.unwrap_or("-")
        );
    }
    if step > 1 {
        s += &format!(
            "(every {step}th of {} rows shown; all are in sweep.csv)\n",
            points.len()
        );
    }
    let ok = points.iter().filter(|p| p.outcome.is_ok()).count();
    s += &format!(
        "{ok} of {} certified in {:.2} s; wrote {}\n",
        points.len(),
        wall,
        dir.display()
    );
    s
}
