//! `ngdctl compare`: NGD for each α and LQR for each weight spec on one plant, all simulated
//! from the plant's x0; each controller's folder (as `design` and `lqr` write it) plus
//! `metrics.csv`, `trajectories.csv` and `summary.json` in the compare folder. Everything is
//! computed first and written only when every controller succeeded.

use super::controller_results::{self as rigs, LoopOptions};
use super::lqr_results::{self as lqr, LqrController, RiccatiArg};
use super::ngd_results as design;
use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::{Error, Result};
use crate::export::{csv, json, svg, FileSet};
use crate::format;
use crate::metrics::{self, EmpiricalCovariance, Metrics, NoiseOptions};
use crate::ngd::{self, NgdDesign, NgdParams};
use crate::plant::Plant;
use crate::report::{
    CompareControllerKind, CompareControllerReport, CompareMetricsReport, CompareNoiseReport, CompareNoiseSetup,
    CompareReport, Envelope, LimitUseReport, LimitsReport, PlantReport, PricePoint, ReferenceRunReport,
    TrajectoryReport, WeightsReport, NOISE_ESTIMATOR, NOISE_GENERATOR, SIGN_CONVENTION,
};
use crate::riccati::{LqrWeights, Method};
use crate::sim::{self, Trajectory};
use crate::weights::{self, WeightSpec};
use clap::Args;
use nalgebra::DMatrix;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The paper's LQR weight pairs.
pub const PAPER_LQR: [&str; 3] = ["Q=0.001I,R=100", "Q=I,R=1", "Q=5000I,R=0.001"];

/// Default number of noise runs.
pub const DEFAULT_RUNS: usize = 20;

/// Largest accepted `--runs`.
pub const MAX_RUNS: usize = 100_000;

#[derive(Debug, Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub common: Common,
    /// NGD step sizes α > 0, comma-separated and/or repeated [default: the paper's
    /// 0.01,0.018,0.025].
    #[arg(long, value_name = "LIST", value_delimiter = ',', allow_negative_numbers = true)]
    pub alpha: Vec<f64>,
    /// Contraction rate 0 < λ < 1 of every NGD design.
    #[arg(long, default_value_t = ngd::DEFAULT_LAMBDA, allow_negative_numbers = true)]
    pub lambda: f64,
    /// LQR weights, one controller per value (syntax as for `ngdctl lqr`) [default: the
    /// paper's Q=0.001I,R=100, Q=I,R=1 and Q=5000I,R=0.001].
    #[arg(long = "lqr", value_name = "SPEC", allow_negative_numbers = true)]
    pub lqr: Vec<String>,
    /// Weights of the quadratic-cost metric Σ xᵀQx + 2xᵀNu + uᵀRu, same syntax as --lqr
    /// (including full matrices, @FILE and a plant file's NAME).
    /// With `--objective cost` they are also the weights the NGD designs minimise.
    #[arg(long, value_name = "SPEC", default_value = design::DEFAULT_COST)]
    pub cost: String,
    #[command(flatten)]
    pub objective: design::ObjectiveArg,
    #[command(flatten)]
    pub riccati: RiccatiArg,
    /// Also simulate x[k+1] = (A+BK) x[k] + w[k], w ~ N(0, W), from x[0] = 0 for --steps
    /// steps, and add the empirical covariance trace to metrics.csv.
    #[arg(long)]
    pub noise: bool,
    /// Seed of the noise generator (ChaCha8); the same seed gives bit-identical output.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0,
        requires = "noise",
        allow_negative_numbers = true
    )]
    pub seed: u64,
    /// Number of independent noise runs per controller (the same noise for every controller).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_RUNS, requires = "noise",
        allow_negative_numbers = true)]
    pub runs: usize,
    #[command(flatten)]
    pub solver: super::ngd_results::SolverArg,
    #[command(flatten)]
    pub limits: super::limit_args::LimitArgs,
    #[command(flatten)]
    pub closed_loop: super::controller_results::LoopArgs,
    #[command(flatten)]
    pub track: super::track_args::TrackArgs,
}

/// The controller behind a row.
enum Controller {
    Ngd(Box<NgdDesign>),
    Lqr(Box<LqrController>),
}

/// One controller with its simulation and metrics.
struct Entry {
    /// Folder name and `controller` column: ngd-alpha-…, lqr-….
    label: String,
    controller: Controller,
    trajectory: Trajectory,
    metrics: Metrics,
    noise: Option<EmpiricalCovariance>,
    /// The noise-free peaks from the x0 set against the limits; None when none is finite.
    limits: Option<LimitUseReport>,
    /// Stability margins at the plant input (metrics.csv's margin columns).
    margins: crate::margins::Margins,
    /// With `--reference`: the whole controller (estimator + feedforward + K) in the loop.
    rig: Option<ReferenceRunReport>,
}

impl Entry {
    fn k(&self) -> &DMatrix<f64> {
        match &self.controller {
            Controller::Ngd(d) => &d.k,
            Controller::Lqr(c) => &c.design.solution.k,
        }
    }
    fn kind(&self) -> &'static str {
        match self.controller {
            Controller::Ngd(_) => "ngd",
            Controller::Lqr(_) => "lqr",
        }
    }
    fn trace_sigma_design(&self) -> Option<f64> {
        match &self.controller {
            Controller::Ngd(d) => Some(d.sigma.trace()),
            Controller::Lqr(_) => None,
        }
    }
}

/// `compare`'s arguments, checked: the NGD parameters and LQR specs (both de-duplicated),
/// the cost weights resolved for the plant, the noise runs, the solver options and the
/// output settings.
struct CompareRun {
    plant: Plant,
    /// One (α, λ) per NGD controller.
    params: Vec<NgdParams>,
    /// λ of every NGD design.
    lambda: f64,
    /// One spec per LQR controller.
    specs: Vec<WeightSpec>,
    method: Method,
    /// `--cost` as given and as resolved for the plant.
    cost_spec: WeightSpec,
    cost: LqrWeights,
    /// LQR's optimum tr(PW) of the stationary cost for `cost` (None when the DARE for those
    /// weights has no stabilizing solution: then no price is given).
    lqr_optimum: Option<f64>,
    /// `--noise`: the noise runs (None without it).
    noise: Option<NoiseOptions>,
    opts: ngd::DesignOptions,
    output: Output,
    /// `--reference` (and `--estimator`, `--duration`): the whole-controller runs; None
    /// without a reference.
    closed_loop: Option<LoopOptions>,
}

impl CompareRun {
    /// Arguments first, then the plant, then the weight specs (their @FILEs) and what depends
    /// on the plant (the cost weights).
    fn from_args(args: CompareArgs) -> Result<Self> {
        let params = design::alpha_list(&args.alpha, args.lambda)?;
        let raw: Vec<String> = if args.lqr.is_empty() {
            PAPER_LQR.iter().map(|s| s.to_string()).collect()
        } else {
            args.lqr.clone()
        };
        if args.objective.name == design::ObjectiveName::Fastest {
            return Err(Error::Usage(
                "--objective fastest: compare designs every controller at one λ; ask for the smallest λ with `ngdctl design --objective fastest`".into(),
            ));
        }
        if args.noise && !(1..=MAX_RUNS).contains(&args.runs) {
            return Err(Error::Usage(format!(
                "--runs: must be between 1 and {MAX_RUNS}, got {}",
                args.runs
            )));
        }
        if args.noise && args.common.steps == 0 {
            return Err(Error::Usage("--noise needs --steps ≥ 1".into()));
        }
        // The plant before the specs: a spec's @FILE is read with them, and a missing plant
        // file is reported first (exit 3).
        let (plant, output) = options::load(args.common, Some(&args.limits), Some(&args.track))?;
        let specs = lqr::parse_specs(&raw)?;
        let cost_spec = weights::parse_weight_spec(&args.cost).map_err(design::cost_error)?;
        let cost = cost_spec.resolve(&plant).map_err(design::cost_error)?;
        let noise = args.noise.then_some(NoiseOptions {
            seed: args.seed,
            runs: args.runs,
            steps: output.steps,
        });
        let objective = match args.objective.name {
            design::ObjectiveName::Cost => ngd::Objective::Cost(cost.clone()),
            name => design::objective(name, None, &plant)?,
        };
        let opts = options::design_options(args.solver, None, false, output.progress, objective);
        let lqr_optimum = ngd::objective::lqr_optimum(&plant, &cost).ok();
        let closed_loop = match args.closed_loop.reference.is_empty() {
            true if args.closed_loop.duration.is_some() => {
                return Err(Error::Usage(
                    "--duration: applies to the --reference runs; give --reference".into(),
                ))
            }
            true => None,
            false if plant.tracking.is_some() => {
                return Err(Error::Usage(
                    "--reference: not with --track or --feedforward in compare (ngdctl controller --track runs the integral action)".into(),
                ))
            }
            false => {
                crate::kalman::measurement(&plant)?;
                Some(args.closed_loop.check(&plant, output.steps)?)
            }
        };
        Ok(CompareRun {
            closed_loop,
            lqr_optimum,
            plant,
            params,
            lambda: args.lambda,
            specs,
            method: args.riccati.method(),
            cost_spec,
            cost,
            noise,
            opts,
            output,
        })
    }
}

pub fn run(args: CompareArgs) -> Result<()> {
    let run = CompareRun::from_args(args)?;
    let entries = controllers(&run)?;
    let curve = price_curve(&run)?;
    let root = run.output.dir_or_default(&run.plant, "compare");
    let (sets, summary) = file_sets(&run, &entries, curve.as_deref(), &root)?;
    outputs::commit(
        &run.output,
        &sets.iter().map(|(d, fs)| (d.clone(), fs)).collect::<Vec<_>>(),
    )?;
    outputs::print(&run.output, &summary, || text(&run, &entries, curve.as_deref(), &root))?;
    Ok(())
}

/// Every controller, designed, simulated and measured. LQR first (fast, and where weight
/// errors show up), then the SDPs; the rows list NGD first.
fn controllers(run: &CompareRun) -> Result<Vec<Entry>> {
    let plant = &run.plant;
    let lqrs = run
        .specs
        .iter()
        .map(|s| lqr::solve(plant, s, run.method))
        .collect::<Result<Vec<_>>>()?;
    let mut entries = Vec::new();
    for p in &run.params {
        let d = ngd::design(plant, *p, &run.opts)?;
        let label = design::folder_name(*p, design::objective_name(&d));
        entries.push(entry(run, label, Controller::Ngd(Box::new(d)))?);
    }
    for c in lqrs {
        entries.push(entry(run, lqr::folder_name(&c.spec), Controller::Lqr(Box::new(c)))?);
    }
    Ok(entries)
}

/// The λ of the price curve above the fastest certified λ (the plant's limits) or, without
/// limits, where the infimum is 0: from 0.1, where the bundled plant's price is already
/// above 4, to 0.999.
pub const PRICE_LAMBDAS: [f64; 12] = [0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.97, 0.98, 0.99, 0.995, 0.999];

/// With `--objective cost` and an LQR optimum for the weights: the cost design at the first
/// α for each λ of [`PRICE_LAMBDAS`] above the fastest certified λ under the plant's limits
/// (that λ itself included; all of them without limits), against LQR's optimum. A λ where
/// no design certifies is a point without numbers, with the reason.
fn price_curve(run: &CompareRun) -> Result<Option<Vec<PricePoint>>> {
    let (ngd::Objective::Cost(_), Some(lqr)) = (&run.opts.objective, run.lqr_optimum) else {
        return Ok(None);
    };
    let (plant, alpha) = (&run.plant, run.params[0].alpha);
    let mut lambdas: Vec<f64> = PRICE_LAMBDAS.to_vec();
    if plant.limits.is_active() {
        let feasible = ngd::DesignOptions {
            objective: ngd::Objective::Feasible,
            progress: false,
            ..run.opts.clone()
        };
        let fastest = ngd::min_lambda(plant, alpha, &feasible)?.design.params.lambda;
        lambdas.retain(|&l| l > fastest);
        lambdas.insert(0, fastest);
    }
    let point = |lambda: f64| -> Result<PricePoint> {
        let opts = ngd::DesignOptions {
            progress: false,
            ..run.opts.clone()
        };
        let design = ngd::design(plant, NgdParams::new(alpha, lambda)?, &opts);
        let cost = design
            .as_ref()
            .ok()
            .and_then(|d| d.achieved.as_ref())
            .and_then(|a| a.cost.as_ref());
        Ok(PricePoint {
            lambda,
            true_cost: cost.map(|c| c.true_cost),
            bound: cost.map(|c| c.bound),
            price: cost.map(|c| c.true_cost / lqr),
            bound_over_lqr: cost.map(|c| c.bound / lqr),
            failure: design.err().map(|e| e.to_string()),
        })
    };
    lambdas.into_iter().map(point).collect::<Result<Vec<_>>>().map(Some)
}

/// price_vs_lambda.csv: one row per λ of the curve, empty cells where no design certified.
fn price_csv(curve: &[PricePoint], lqr: f64) -> String {
    let header = [
        "lambda",
        "true_cost",
        "bound",
        "lqr_optimum",
        "price",
        "bound_over_lqr",
        "failure",
    ];
    let opt = |x: Option<f64>| x.map_or(String::new(), format::shortest);
    let rows: Vec<Vec<String>> = curve
        .iter()
        .map(|p| {
            vec![
                format::shortest(p.lambda),
                opt(p.true_cost),
                opt(p.bound),
                format::shortest(lqr),
                opt(p.price),
                opt(p.bound_over_lqr),
                p.failure.clone().unwrap_or_default(),
            ]
        })
        .collect();
    csv::table(&header, &rows)
}

/// One folder per controller and the compare folder (metrics.csv, trajectories.csv, the
/// price curve with `--objective cost`, the figures and summary.json, which is returned too).
fn file_sets(
    run: &CompareRun,
    entries: &[Entry],
    curve: Option<&[PricePoint]>,
    root: &Path,
) -> Result<(Vec<(PathBuf, FileSet)>, Value)> {
    let plant = &run.plant;
    let mut sets: Vec<(PathBuf, FileSet)> = Vec::new();
    for e in entries {
        let mut result = match &e.controller {
            Controller::Ngd(d) => design::controller_result(plant, d),
            Controller::Lqr(c) => lqr::controller_result(plant, c),
        };
        result.command = "compare";
        let (fs, _) = outputs::files(&result, &e.trajectory, &run.output)?;
        sets.push((root.join(&e.label), fs));
    }
    let (header, rows) = metrics_table(plant, entries, run.lqr_optimum);
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    let labelled: Vec<(String, &Trajectory)> = entries.iter().map(|e| (e.label.clone(), &e.trajectory)).collect();
    let mut top = FileSet::new();
    top.add("metrics.csv", csv::table(&header_refs, &rows));
    top.add(
        "trajectories.csv",
        csv::trajectories(&plant.states, &plant.inputs, &labelled),
    );
    if let (Some(c), Some(lqr)) = (curve, run.lqr_optimum) {
        top.add("price_vs_lambda.csv", price_csv(c, lqr));
        if run.output.plot {
            let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
            let lambdas: Vec<f64> = c.iter().map(|p| p.lambda).collect();
            let price: Vec<f64> = c.iter().map(|p| nan(p.price)).collect();
            let bound: Vec<f64> = c.iter().map(|p| nan(p.bound_over_lqr)).collect();
            top.add(
                "price_vs_lambda.svg",
                svg::price_figure(&lambdas, &price, &bound, run.output.plot_size),
            );
        }
    }
    if run.output.plot {
        add_figures(&mut top, plant, entries, run.noise.is_some(), &run.output);
    }
    let mut summary = summary_json(run, entries, curve);
    top.add_marker(&mut summary);
    sets.push((root.to_path_buf(), top));
    Ok((sets, summary))
}

/// The paper's Figure 2/3 layout: NGD designs, LQR designs, and all of them, each a stack
/// of state and input panels; with `--noise` every line gets a ±2σ band from the exactly
/// propagated covariance Σ_k (Σ₀ = 0, tending to Σ∞).
fn add_figures(top: &mut FileSet, plant: &Plant, entries: &[Entry], noise: bool, output: &Output) {
    let meta = svg::PlantMeta::from(plant);
    let bands: Vec<Trajectory> = if noise {
        entries
            .iter()
            .map(|e| sim::propagated_sigma(&plant.a, &plant.b, e.k(), &plant.w, output.steps, plant.sample_time))
            .collect()
    } else {
        Vec::new()
    };
    for (name, pick) in [
        ("trajectories_ngd.svg", Some("ngd")),
        ("trajectories_lqr.svg", Some("lqr")),
        ("trajectories_all.svg", None),
    ] {
        let chosen: Vec<usize> = (0..entries.len())
            .filter(|&i| pick.map_or(true, |k| entries[i].kind() == k))
            .collect();
        if chosen.is_empty() {
            continue;
        }
        let series: Vec<(&str, &Trajectory)> = chosen
            .iter()
            .map(|&i| (entries[i].label.as_str(), &entries[i].trajectory))
            .collect();
        let band: Vec<Trajectory> = if noise {
            chosen.iter().map(|&i| bands[i].clone()).collect()
        } else {
            Vec::new()
        };
        top.add(
            name,
            svg::trajectory_figure(&meta, &series, noise.then_some(band.as_slice()), output.plot_size),
        );
    }
}

/// A controller's trajectory from x0, its metrics under the cost weights, its use of the
/// limits and, with `--noise`, its empirical covariance.
fn entry(run: &CompareRun, label: String, controller: Controller) -> Result<Entry> {
    let (plant, cost, noise) = (&run.plant, &run.cost, run.noise);
    let (k, closed_loop, sigma_inf) = match &controller {
        Controller::Ngd(d) => (&d.k, &d.closed_loop, &d.stationary_covariance),
        Controller::Lqr(c) => (
            &c.design.solution.k,
            &c.design.closed_loop,
            &c.design.stationary_covariance,
        ),
    };
    let trajectory = sim::from_x0(plant, k, run.output.steps);
    let metrics = metrics::evaluate(closed_loop, k, &trajectory, cost, sigma_inf)?;
    let limits = match plant.limits.is_active() {
        false => None,
        true => {
            let peaks = crate::limits::peaks(closed_loop, k, &plant.x0);
            let outside = noise
                .map(|o| metrics::fraction_outside_limits(&plant.a, &plant.b, k, &plant.w, &plant.limits, o))
                .transpose()?;
            Some(LimitUseReport::new(plant, &peaks, outside))
        }
    };
    let noise = noise
        .map(|o| metrics::empirical_covariance(&plant.a, &plant.b, k, &plant.w, o))
        .transpose()?;
    let seed = run.noise.map(|o| o.seed);
    let rig = match &run.closed_loop {
        Some(opts) => Some(rigs::tracking_report(plant, &rigs::rig(plant, k, opts, seed, None)?)),
        None => None,
    };
    Ok(Entry {
        rig,
        label,
        margins: outputs::margins(plant, k),
        controller,
        trajectory,
        metrics,
        noise,
        limits,
    })
}

/// metrics.csv: header and one row per controller. Settling times that did not settle within
/// the horizon are `inf`; cells that do not apply are empty.
fn metrics_table(plant: &Plant, entries: &[Entry], lqr_optimum: Option<f64>) -> (Vec<String>, Vec<Vec<String>>) {
    let noisy = entries.iter().any(|e| e.noise.is_some());
    let rows = entries.iter().map(|e| metrics_row(e, noisy, lqr_optimum)).collect();
    let mut header = metrics_header(plant, noisy);
    if let Some(t) = entries.first().and_then(|e| e.rig.as_ref()) {
        header.extend(tracking_header(plant, t));
    }
    (header, rows)
}

/// The columns of metrics.csv: the noise columns with `--noise`, the limit columns with
/// limits.
fn metrics_header(plant: &Plant, noisy: bool) -> Vec<String> {
    let mut h: Vec<String> = [
        "controller",
        "kind",
        "alpha",
        "lambda",
        "lqr_weights",
        "spectral_radius",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(plant.states.iter().map(|s| format!("settling_time_{s}")));
    h.extend(plant.states.iter().map(|s| format!("peak_abs_{s}")));
    h.extend(plant.inputs.iter().map(|s| format!("peak_abs_{s}")));
    h.extend(
        [
            "control_energy",
            "quadratic_cost",
            "trace_sigma_inf",
            "trace_sigma_design",
            "stationary_cost",
            "price_vs_lqr",
            "closed_loop_poles",
        ]
        .map(String::from),
    );
    h.extend(outputs::MARGIN_COLUMNS.map(String::from));
    if noisy {
        h.extend(["trace_cov_empirical", "trace_cov_expected", "noise_seed", "noise_runs"].map(String::from));
    }
    if plant.limits.is_active() {
        let l = &plant.limits;
        h.extend(
            l.finite_inputs()
                .map(|(i, _)| format!("limit_ratio_{}", plant.inputs[i])),
        );
        h.extend(
            l.finite_states()
                .map(|(j, _)| format!("limit_ratio_{}", plant.states[j])),
        );
        h.extend(["violates_limits", "limit_violations"].map(String::from));
        if noisy {
            h.push("fraction_outside_limits".into());
        }
    }
    h
}

/// One controller's row of metrics.csv (`noisy`: whether the table has the noise columns;
/// `lqr_optimum`: the price's denominator).
fn metrics_row(e: &Entry, noisy: bool, lqr_optimum: Option<f64>) -> Vec<String> {
    let m = &e.metrics;
    let (alpha, lambda, spec) = match &e.controller {
        Controller::Ngd(d) => (
            format::shortest(d.params.alpha),
            format::shortest(d.params.lambda),
            String::new(),
        ),
        Controller::Lqr(c) => (String::new(), String::new(), c.spec.to_string()),
    };
    let mut r = vec![
        e.label.clone(),
        e.kind().into(),
        alpha,
        lambda,
        spec,
        format::shortest(m.spectral_radius),
    ];
    r.extend(m.settling_time.iter().map(|t| t.map_or("inf".into(), format::shortest)));
    r.extend(m.peak_abs_state.iter().map(|x| format::shortest(*x)));
    r.extend(m.peak_abs_input.iter().map(|x| format::shortest(*x)));
    r.push(format::shortest(m.control_energy));
    r.push(format::shortest(m.quadratic_cost));
    r.push(format::shortest(m.trace_stationary_covariance));
    r.push(e.trace_sigma_design().map_or(String::new(), format::shortest));
    r.push(format::shortest(m.stationary_cost));
    r.push(lqr_optimum.map_or(String::new(), |l| format::shortest(m.stationary_cost / l)));
    r.push(
        m.poles
            .iter()
            .map(|z| format::complex_shortest(*z))
            .collect::<Vec<_>>()
            .join(";"),
    );
    r.extend(outputs::margin_cells(&e.margins));
    if let Some(n) = &e.noise {
        r.extend([
            format::shortest(n.trace),
            format::shortest(n.expected_trace),
            n.options.seed.to_string(),
            n.options.runs.to_string(),
        ]);
    }
    if let Some(l) = &e.limits {
        r.extend(
            l.input_ratios
                .iter()
                .chain(&l.state_ratios)
                .flatten()
                .map(|x| format::shortest(*x)),
        );
        r.push(l.violates.to_string());
        r.push(l.violations.join("; "));
        if noisy {
            r.push(format::optional(l.noise_fraction_outside));
        }
    }
    if let Some(t) = &e.rig {
        r.extend(tracking_cells(t));
    }
    r
}

/// The `--reference` columns of metrics.csv: per tracked output o `tracking_error_rms_o`,
/// `tracking_error_max_o`, `overshoot_o`, `tracking_settling_time_o`; per input
/// `peak_commanded_u`, `peak_applied_u`; then `saturated_fraction`.
fn tracking_header(plant: &Plant, t: &ReferenceRunReport) -> Vec<String> {
    let mut h = Vec::new();
    for o in &t.outputs {
        h.extend(
            [
                "tracking_error_rms",
                "tracking_error_max",
                "overshoot",
                "tracking_settling_time",
            ]
            .map(|c| format!("{c}_{o}")),
        );
    }
    for u in &plant.inputs {
        h.extend(["peak_commanded", "peak_applied"].map(|c| format!("{c}_{u}")));
    }
    h.push("saturated_fraction".into());
    h
}

/// One controller's cells under [`tracking_header`] (`inf`: not settled, empty: no step).
fn tracking_cells(t: &ReferenceRunReport) -> Vec<String> {
    let mut r = Vec::new();
    for j in 0..t.outputs.len() {
        r.push(format::shortest(t.metrics.error_rms[j]));
        r.push(format::shortest(t.metrics.error_max[j]));
        r.push(format::optional(t.metrics.overshoot[j]));
        r.push(match (t.metrics.overshoot[j], t.metrics.settling_time[j]) {
            (None, _) => String::new(),
            (Some(_), s) => s.map_or("inf".into(), format::shortest),
        });
    }
    for (c, a) in t.metrics.peak_commanded.iter().zip(&t.metrics.peak_applied) {
        r.push(format::shortest(*c));
        r.push(format::shortest(*a));
    }
    r.push(format::shortest(t.metrics.saturated_fraction));
    r
}

/// compare's summary.json: the setup (plant, trajectory, cost, noise, limits) and one
/// report per controller.
fn summary_json(run: &CompareRun, entries: &[Entry], curve: Option<&[PricePoint]>) -> Value {
    let plant = &run.plant;
    let controllers = entries.iter().map(|e| controller_report(e, run.lqr_optimum)).collect();
    let noise = entries
        .iter()
        .find_map(|e| e.noise.as_ref())
        .map(|n| CompareNoiseSetup {
            seed: n.options.seed,
            runs: n.options.runs,
            steps: n.options.steps,
            window_start: n.window_start,
            window_len: n.window_len,
            x0: "zero",
            generator: NOISE_GENERATOR,
            estimator: NOISE_ESTIMATOR,
        });
    json::value(&CompareReport {
        envelope: Envelope::new("compare"),
        sign_convention: SIGN_CONVENTION,
        plant: PlantReport::new(plant),
        trajectory: TrajectoryReport {
            steps: run.output.steps,
            sample_time: plant.sample_time,
            x0: &plant.x0[0],
        },
        cost: WeightsReport::new(&run.cost_spec, &run.cost),
        lqr_optimum: run.lqr_optimum,
        price_curve: curve,
        settling_fraction: metrics::SETTLING_FRACTION,
        noise,
        controllers,
        folders: entries.iter().map(|e| e.label.clone()).collect(),
        limits: LimitsReport::of(plant),
    })
}

/// One controller of summary.json: its gain, metrics, parameters, limit use and noise.
fn controller_report(e: &Entry, lqr_optimum: Option<f64>) -> CompareControllerReport<'_> {
    let m = &e.metrics;
    CompareControllerReport {
        label: &e.label,
        kind: e.kind(),
        folder: &e.label,
        gain: e.k(),
        metrics: CompareMetricsReport {
            spectral_radius: m.spectral_radius,
            settling_time: &m.settling_time,
            peak_abs_state: &m.peak_abs_state,
            peak_abs_input: &m.peak_abs_input,
            control_energy: m.control_energy,
            quadratic_cost: m.quadratic_cost,
            trace_sigma_inf: m.trace_stationary_covariance,
            trace_sigma_design: e.trace_sigma_design(),
            stationary_cost: m.stationary_cost,
            price_vs_lqr: lqr_optimum.map(|l| m.stationary_cost / l),
            closed_loop_poles: crate::report::Eigenvalue::all(&m.poles),
        },
        margins: &e.margins,
        kind_parameters: match &e.controller {
            Controller::Ngd(d) => CompareControllerKind::Ngd {
                alpha: d.params.alpha,
                lambda: d.params.lambda,
            },
            Controller::Lqr(c) => CompareControllerKind::Lqr {
                lqr_weights: c.spec.to_string(),
                dare: c.design.solution.stats(),
            },
        },
        limits: e.limits.as_ref(),
        reference_run: e.rig.as_ref(),
        noise: e.noise.as_ref().map(|n| CompareNoiseReport {
            trace_cov_empirical: n.trace,
            trace_cov_expected: n.expected_trace,
            covariance_empirical: &n.covariance,
        }),
    }
}

fn unit(u: &str) -> String {
    if u.is_empty() {
        String::new()
    } else {
        format!(" [{u}]")
    }
}

/// The text table lists this many closed-loop poles (metrics.csv has all of them).
const SHOWN_POLES: usize = 8;

/// A labelled row of the text table: one cell per controller.
type TextRow = (String, Vec<String>);

/// The metrics as a table with one column per controller, between the setup lines and the
/// notes on limits.
fn text(run: &CompareRun, entries: &[Entry], curve: Option<&[PricePoint]>, root: &Path) -> String {
    let plant = &run.plant;
    let horizon = run.output.steps as f64 * plant.sample_time;
    let mut t = format!(
        "compare: {} ({}), x0 = {:?}, {} steps ({} s), lambda = {}\n",
        plant.name,
        plant.origin,
        plant.x0[0].as_slice(),
        run.output.steps,
        format::sig_trim(horizon),
        run.lambda
    );
    if let Some(n) = entries.iter().find_map(|e| e.noise.as_ref()) {
        t += &format!(
            "noise: {} runs from x[0] = 0, seed {}, covariance over k = {}..={} of each run\n",
            n.options.runs, n.options.seed, n.window_start, n.options.steps
        );
    }
    if let Some(l) = super::limit_args::describe(plant) {
        t += &l;
        t.push('\n');
    }
    t += &table(entries, &text_rows(run, entries, horizon));
    for e in entries {
        if let Some(l) = e.limits.as_ref().filter(|l| l.violates) {
            t += &format!("{} violates {}\n", e.label, l.violations.join(", "));
        }
    }
    if entries
        .iter()
        .any(|e| e.limits.as_ref().is_some_and(|l| l.noise_fraction_outside.is_some()))
    {
        t += "samples outside the limits (noise): over every run and k = 0..=N, outside the noise-free guarantee\n";
    }
    if let Some(c) = curve {
        t += &price_text(c);
    }
    t += &format!(
        "wrote {} (metrics.csv, trajectories.csv,{} summary.json, one folder per controller)\n",
        root.display(),
        if curve.is_some() { " price_vs_lambda.csv," } else { "" }
    );
    t
}

/// The price curve's lines: the price (true cost / LQR optimum) and the bound's ratio at
/// each λ, or why there is no design there.
fn price_text(curve: &[PricePoint]) -> String {
    let mut t = "price of the NGD structure against lambda (--objective cost at the first alpha; true stationary cost / LQR optimum, guaranteed bound / LQR optimum):\n".to_string();
    for p in curve {
        t += &match (p.price, p.bound_over_lqr) {
            (Some(price), Some(bound)) => format!(
                "  lambda {:<8} price {:<10} bound/LQR {}\n",
                format::sig_trim(p.lambda),
                format::sig(price),
                format::sig(bound)
            ),
            // The error's kind (its text up to the first ':'); the whole line is in the CSV.
            _ => format!(
                "  lambda {:<8} no certified design ({}; price_vs_lambda.csv has the reason)\n",
                format::sig_trim(p.lambda),
                p.failure.as_deref().and_then(|f| f.split(':').next()).unwrap_or("-")
            ),
        };
    }
    t
}

/// The rows of the text table (`horizon`: the simulated time in seconds, printed for a state
/// that did not settle).
fn text_rows(run: &CompareRun, entries: &[Entry], horizon: f64) -> Vec<TextRow> {
    let plant = &run.plant;
    let mut rows: Vec<TextRow> = Vec::new();
    let col = |f: &dyn Fn(&Entry) -> String| entries.iter().map(f).collect::<Vec<_>>();
    rows.push((
        "spectral radius rho(A+BK)".into(),
        col(&|e| format::sig(e.metrics.spectral_radius)),
    ));
    for (i, s) in plant.states.iter().enumerate() {
        rows.push((
            format!("2% settling time {s} [s]"),
            col(&|e| e.metrics.settling_time[i].map_or(format!("> {}", format::sig_trim(horizon)), format::sig_trim)),
        ));
    }
    for (i, s) in plant.states.iter().enumerate() {
        rows.push((
            format!("peak |{s}|{}", unit(&plant.state_units[i])),
            col(&|e| format::sig(e.metrics.peak_abs_state[i])),
        ));
    }
    for (i, s) in plant.inputs.iter().enumerate() {
        rows.push((
            format!("peak |{s}|{}", unit(&plant.input_units[i])),
            col(&|e| format::sig(e.metrics.peak_abs_input[i])),
        ));
    }
    limit_rows(plant, entries, &mut rows);
    tracking_rows(plant, entries, &mut rows);
    rows.push((
        "control energy sum |u|^2".into(),
        col(&|e| format::sig(e.metrics.control_energy)),
    ));
    rows.push((
        format!("cost sum x'Qx + u'Ru ({})", run.cost_spec),
        col(&|e| format::sig(e.metrics.quadratic_cost)),
    ));
    rows.push((
        "trace Sigma_inf".into(),
        col(&|e| format::sig(e.metrics.trace_stationary_covariance)),
    ));
    rows.push((
        format!("stationary cost E[x'Qx + 2x'Nu + u'Ru] ({})", run.cost_spec),
        col(&|e| format::sig(e.metrics.stationary_cost)),
    ));
    if let Some(l) = run.lqr_optimum {
        rows.push((
            format!("price: stationary cost / LQR optimum {}", format::sig(l)),
            col(&|e| format::sig(e.metrics.stationary_cost / l)),
        ));
    }
    for i in 0..plant.n().min(SHOWN_POLES) {
        rows.push((
            format!("closed-loop pole {} (by |z|)", i + 1),
            col(&|e| crate::plant::format_complex(e.metrics.poles[i])),
        ));
    }
    if plant.n() > SHOWN_POLES {
        rows.push((
            format!("closed-loop poles {}..{}", SHOWN_POLES + 1, plant.n()),
            col(&|_| "metrics.csv".into()),
        ));
    }
    margin_rows(entries, &mut rows);
    rows.push((
        "trace Sigma (NGD design)".into(),
        col(&|e| e.trace_sigma_design().map_or("-".into(), format::sig)),
    ));
    if entries.iter().any(|e| e.noise.is_some()) {
        rows.push((
            "trace cov, empirical".into(),
            col(&|e| e.noise.as_ref().map_or("-".into(), |n| format::sig(n.trace))),
        ));
        rows.push((
            "trace cov, expected (same window)".into(),
            col(&|e| e.noise.as_ref().map_or("-".into(), |n| format::sig(n.expected_trace))),
        ));
    }
    rows
}

/// The margins at the plant input ([`crate::margins::Margins::worst`]: the worst loop, all
/// inputs at once for the disk margin), "-" for an unstable loop, "inf" for no limit.
fn margin_rows(entries: &[Entry], rows: &mut Vec<TextRow>) {
    type Cell = fn(&crate::margins::Worst) -> String;
    let cells: [(&str, Cell); 6] = [
        ("disk margin (plant input)", |w| format::sig(w.disk_margin)),
        ("gain margin, lower", |w| format::sig(w.gain_margin_lower)),
        ("gain margin, upper", |w| format::sig_or_inf(w.gain_margin_upper)),
        ("phase margin [deg]", |w| format::sig_or_inf(w.phase_margin_deg)),
        ("delay margin [samples]", |w| format::sig_or_inf(w.delay_margin_samples)),
        ("stability radius of A+BK", |w| format::sig(w.stability_radius)),
    ];
    for (label, cell) in cells {
        let col = entries
            .iter()
            .map(|e| e.margins.worst().map_or("-".into(), |w| cell(&w)))
            .collect();
        rows.push((label.into(), col));
    }
}

/// The table laid out: a header line of the controllers' labels, then each row's label
/// left-aligned and its cells right-aligned in columns of one width.
fn table(entries: &[Entry], rows: &[TextRow]) -> String {
    let lw = rows.iter().map(|(l, _)| l.chars().count()).max().unwrap_or(0);
    let cw = entries
        .iter()
        .map(|e| e.label.len())
        .chain(rows.iter().flat_map(|(_, v)| v.iter().map(|s| s.chars().count())))
        .max()
        .unwrap_or(0);
    let mut t = format!("{:lw$}", "");
    for e in entries {
        t += &format!("  {:>cw$}", e.label);
    }
    t.push('\n');
    for (label, vals) in rows {
        t += &format!("{label}{}", " ".repeat(lw - label.chars().count()));
        for v in vals {
            t += &format!("  {}{v}", " ".repeat(cw - v.chars().count()));
        }
        t.push('\n');
    }
    t
}

/// The text rows of the limits: peak/limit of each limited input and state over the
/// noise-free responses from the x0 set, whether the controller stays within every limit,
/// and with `--noise` the fraction of noisy samples outside them.
fn limit_rows(plant: &Plant, entries: &[Entry], rows: &mut Vec<TextRow>) {
    if !plant.limits.is_active() {
        return;
    }
    let cell = |e: &Entry, f: &dyn Fn(&LimitUseReport) -> Option<f64>| {
        e.limits.as_ref().and_then(f).map_or("-".into(), format::sig)
    };
    let ratio_row = |name: &str, pick: &dyn Fn(&LimitUseReport) -> Option<f64>| {
        (
            format!("peak |{name}| / limit (x0 set)"),
            entries.iter().map(|e| cell(e, pick)).collect::<Vec<_>>(),
        )
    };
    for (i, _) in plant.limits.finite_inputs() {
        rows.push(ratio_row(&plant.inputs[i], &|l| l.input_ratios[i]));
    }
    for (j, _) in plant.limits.finite_states() {
        rows.push(ratio_row(&plant.states[j], &|l| l.state_ratios[j]));
    }
    rows.push((
        "within the limits (noise-free)".into(),
        entries
            .iter()
            .map(|e| match &e.limits {
                Some(l) if l.violates => "VIOLATES".into(),
                Some(_) => "yes".into(),
                None => "-".into(),
            })
            .collect(),
    ));
    if entries.iter().any(|e| e.noise.is_some()) {
        rows.push((
            "samples outside the limits (noise)".into(),
            entries.iter().map(|e| cell(e, &|l| l.noise_fraction_outside)).collect(),
        ));
    }
}

/// With `--reference`: the whole controller's tracking error, overshoot, peak input and
/// saturated fraction, one row each.
fn tracking_rows(plant: &Plant, entries: &[Entry], rows: &mut Vec<TextRow>) {
    let Some(first) = entries.first().and_then(|e| e.rig.as_ref()) else {
        return;
    };
    let col = |f: &dyn Fn(&ReferenceRunReport) -> String| {
        entries
            .iter()
            .map(|e| e.rig.as_ref().map_or("-".into(), f))
            .collect::<Vec<_>>()
    };
    for (j, o) in first.outputs.iter().enumerate() {
        rows.push((
            format!("reference {o}: tracking error RMS"),
            col(&|t| format::sig(t.metrics.error_rms[j])),
        ));
        rows.push((
            format!("reference {o}: tracking error max"),
            col(&|t| format::sig(t.metrics.error_max[j])),
        ));
        rows.push((
            format!("reference {o}: overshoot [%]"),
            col(&|t| t.metrics.overshoot[j].map_or("-".into(), |x| format::sig(100.0 * x))),
        ));
        rows.push((
            format!("reference {o}: 2% settling [s]"),
            col(&|t| t.metrics.settling_time[j].map_or("not settled".into(), format::sig_trim)),
        ));
    }
    for (i, u) in plant.inputs.iter().enumerate() {
        rows.push((
            format!("reference run: peak commanded |{u}|{}", unit(&plant.input_units[i])),
            col(&|t| format::sig(t.metrics.peak_commanded[i])),
        ));
    }
    rows.push((
        "reference run: saturated samples [%]".into(),
        col(&|t| format::sig(100.0 * t.metrics.saturated_fraction)),
    ));
}
