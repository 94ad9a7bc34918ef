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
use std::path::PathBuf;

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
        Some(ngd::Step::Solver(cfg)) if cfg.solver == ngd::SolverChoice::Ipm => "ipm",
        Some(ngd::Step::Solver(_)) => "clarabel",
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

/// `sweep`'s arguments, checked: the α grid and λ (every (α, λ) a valid
/// [`NgdParams`]), the plant with its limits, the solver options and the output settings.
struct SweepRun {
    plant: Plant,
    alphas: Vec<f64>,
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
        for &alpha in &alphas {
            NgdParams::new(alpha, args.lambda)?;
        }
        let bar = std::io::stderr().is_terminal() && !args.common.quiet;
        let (plant, output) = options::load(args.common, Some(&args.limits))?;
        // The bar counts points; the per-solve progress of `design` stays off in a sweep.
        let opts = options::design_options(args.solver, Some(args.formulation), false, false);
        Ok(SweepRun {
            plant,
            alphas,
            lambda: args.lambda,
            opts,
            bar,
            output,
        })
    }
}

pub fn run(args: SweepArgs) -> Result<()> {
    let run = SweepRun::from_args(args)?;
    let plant = &run.plant;
    let progress = match run.bar {
        true => indicatif::ProgressBar::new(run.alphas.len() as u64),
        false => indicatif::ProgressBar::hidden(),
    };
    let t0 = std::time::Instant::now();
    let points = run_grid_with(plant, &run.alphas, run.lambda, &run.opts, &progress);
    progress.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();

    let limited = plant.limits.is_active();
    let mut rows = Vec::new();
    let mut eig_rows = Vec::new();
    let mut json_rows = Vec::new();
    for (j, p) in points.iter().enumerate() {
        let d = p.outcome.as_ref().ok();
        let c = d.map(|d| &d.certificate);
        let message = p.outcome.as_ref().err().map(|e| e.to_string()).unwrap_or_default();
        let k_norm = d.and_then(|d| crate::linalg::norm2(&d.k).ok());
        rows.push(vec![
            shortest(p.alpha),
            p.status().to_string(),
            optional(c.map(|c| c.spectral_radius)),
            optional(c.map(|c| c.rho_sigma_p)),
            optional(c.map(|c| c.alpha_bound)),
            optional(c.map(|c| c.alpha_margin)),
            optional(k_norm),
            optional(c.map(|c| c.trace_sigma)),
            optional(c.map(|c| c.trace_stationary)),
            optional(d.and_then(|d| d.attempts.last()).map(|a| a.iterations as f64)),
            shortest(p.time),
            message.clone(),
            method(p).unwrap_or_default().to_string(),
        ]);
        let (u_ratio, x_ratio) = max_ratios(d);
        if limited {
            rows.last_mut()
                .expect("pushed above")
                .extend([optional(u_ratio), optional(x_ratio)]);
        }
        json_rows.push(SweepRowReport {
            alpha: p.alpha,
            status: p.status(),
            spectral_radius: c.map(|c| c.spectral_radius),
            rho_sigma_p: c.map(|c| c.rho_sigma_p),
            alpha_bound: c.map(|c| c.alpha_bound),
            alpha_margin: c.map(|c| c.alpha_margin),
            gain_norm: k_norm,
            trace_sigma: c.map(|c| c.trace_sigma),
            trace_stationary: c.map(|c| c.trace_stationary),
            solve_time_s: p.time,
            message: (!message.is_empty()).then_some(message),
            method: method(p),
            eigenvalues: d.map(|d| Eigenvalue::all(&d.eigenvalues)),
            limits: limited.then(|| SweepLimitUse {
                max_input_ratio: u_ratio,
                max_state_ratio: x_ratio,
                tightest: c.and_then(|c| c.limits.as_ref()).and_then(|l| l.tightest.as_deref()),
            }),
        });
        if let Some(d) = d {
            for (i, (z, mu)) in eigen_pairs(d).into_iter().enumerate() {
                eig_rows.push(vec![
                    shortest(p.alpha),
                    (i + 1).to_string(),
                    shortest(z.re),
                    shortest(z.im),
                    shortest(z.norm()),
                    shortest(mu),
                    shortest(-2.0 * mu),
                    optional(finite_difference(&points, j, i)),
                ]);
            }
        }
    }
    let failed = points.iter().filter(|p| p.outcome.is_err()).count();
    let mut header = vec![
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
    if limited {
        header.extend(["max_input_ratio", "max_state_ratio"]);
    }
    let eig_header = [
        "alpha",
        "index",
        "re",
        "im",
        "abs",
        "sigma_p_eigenvalue",
        "paper_sensitivity",
        "finite_difference_sensitivity",
    ];
    let mut fs = FileSet::new();
    fs.add("sweep.csv", csv::table(&header, &rows));
    fs.add("eigenvalues.csv", csv::table(&eig_header, &eig_rows));
    if run.output.plot {
        fs.add("sweep.svg", figure(&points, run.lambda, &run.output));
    }
    let mut summary = json::value(&SweepReport {
        envelope: Envelope::new("sweep"),
        plant: PlantReport::new(plant),
        lambda: run.lambda,
        points: points.len(),
        certified: points.len() - failed,
        failed,
        wall_time_s: wall,
        rows: json_rows,
        limits: LimitsReport::of(plant),
    });
    fs.add_marker(&mut summary);
    let dir = run
        .output
        .dir
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&plant.name).join("sweep"));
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

/// Columns of a sweep row before the limit ratios (present only with limits).
const LIMIT_COLUMNS: usize = 13;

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

fn text(points: &[GridPoint], rows: &[Vec<String>], dir: &std::path::Path, wall: f64) -> String {
    // With limits, two columns before `method`: the largest peak/limit of the inputs and of the states.
    let limited = rows.first().is_some_and(|r| r.len() > LIMIT_COLUMNS);
    let num = |x: &str| {
        x.parse::<f64>()
            .map(|v| format!("{v:.6}"))
            .unwrap_or_else(|_| "-".into())
    };
    let ratios = |u: &str, x: &str| match limited {
        true => format!(" {u:>10} {x:>10}"),
        false => String::new(),
    };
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
        ratios("u/limit", "x/limit"),
        "method"
    );
    let step = points.len().div_ceil(MAX_PRINTED).max(1);
    for (p, r) in points.iter().zip(rows).step_by(step) {
        let limit_cells = match limited {
            true => ratios(&num(&r[LIMIT_COLUMNS]), &num(&r[LIMIT_COLUMNS + 1])),
            false => String::new(),
        };
        s += &format!(
            "{:>12} {:>10} {:>10} {:>12} {:>12} {:>10.4} {:>10} {:>10} {:>8.1}{limit_cells}  {}\n",
            shortest(p.alpha),
            p.status(),
            num(&r[2]),
            num(&r[5]),
            num(&r[4]),
            r[6].parse::<f64>().unwrap_or(f64::NAN),
            num(&r[7]),
            num(&r[8]),
            p.time * 1e3,
            method(p).unwrap_or("-")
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
