//! `ngdctl controller`: the whole discrete controller (Kalman estimator + reference
//! feedforward + gain) built on an NGD (`--alpha`) or LQR (`--lqr`) gain, as a realisation
//! (CSV, controller.json) and C99 files, simulated on the plant with saturation and seeded
//! noise against the `--reference` signals; written to `out/<plant>/controller-<design>/`.

use super::controller_results::{self as results, LoopArgs, LoopOptions};
use super::lqr_results::{self, RiccatiArg};
use super::ngd_results::{self, SolverArg};
use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::{Error, Result};
use crate::export::{json, FileSet};
use crate::format::sig;
use crate::ngd::{self, NgdParams};
use crate::plant::Plant;
use crate::report::{
    ClosedLoopSimReport, ControllerRunReport, Envelope, PlantReport, CLOSED_LOOP_NOISE, SATURATION_NOTE,
};
use crate::weights::WeightSpec;
use clap::Args;
use nalgebra::DMatrix;

#[derive(Debug, Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub common: Common,
    /// Build on the NGD design at this step size α > 0 (Theorem 1, as `design`).
    #[arg(
        long,
        allow_negative_numbers = true,
        required_unless_present = "lqr",
        conflicts_with = "lqr"
    )]
    pub alpha: Option<f64>,
    /// Contraction rate 0 < λ < 1 of the NGD design (needs --alpha). [default: 0.99]
    #[arg(long, allow_negative_numbers = true, requires = "alpha")]
    pub lambda: Option<f64>,
    /// Build on the LQR gain of these weights (the --lqr grammar of `ngdctl lqr`).
    #[arg(long, value_name = "SPEC", allow_negative_numbers = true)]
    pub lqr: Option<String>,
    #[command(flatten)]
    pub closed_loop: LoopArgs,
    /// Outputs with integral action (comma-separated names or 1-based indices): the gain is
    /// designed on the augmented plant (as `design --track`; for --lqr the spec's Qi weights
    /// the integrators), and each needs a --reference.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub track: Vec<String>,
    /// Seed of the process and measurement noise (ChaCha8).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulate without noise (w = 0, v = 0).
    #[arg(long, conflicts_with = "seed")]
    pub no_noise: bool,
    #[command(flatten)]
    pub solver: SolverArg,
    #[command(flatten)]
    pub riccati: RiccatiArg,
    #[command(flatten)]
    pub limits: super::limit_args::LimitArgs,
}

/// Which gain the controller is built on.
enum Design {
    Ngd(NgdParams, ngd::DesignOptions),
    Lqr(WeightSpec, crate::riccati::Method),
}

/// `controller`'s arguments, checked.
struct ControllerRun {
    plant: Plant,
    design: Design,
    loop_opts: LoopOptions,
    /// `--track`: the outputs with integral action.
    track: Option<Vec<usize>>,
    seed: Option<u64>,
    output: Output,
}

impl ControllerRun {
    fn from_args(args: ControllerArgs) -> Result<Self> {
        let (plant, output) = options::load(args.common, Some(&args.limits), None)?;
        crate::kalman::measurement(&plant)?;
        let design = match (args.alpha, &args.lqr) {
            (Some(alpha), None) => {
                let params = ngd_results::params(alpha, args.lambda.unwrap_or(ngd::DEFAULT_LAMBDA))?;
                let opts = options::design_options(args.solver, None, false, output.progress, ngd::Objective::Feasible);
                Design::Ngd(params, opts)
            }
            (None, Some(spec)) => {
                let spec = lqr_results::parse_specs(std::slice::from_ref(spec))?.remove(0);
                Design::Lqr(spec, args.riccati.method())
            }
            _ => return Err(Error::Usage("give exactly one of --alpha and --lqr".into())),
        };
        let loop_opts = args.closed_loop.check(&plant, output.steps)?;
        let track = match args.track.is_empty() {
            true => None,
            false => Some(crate::tracking::resolve(&plant, &args.track).map_err(|e| match e {
                Error::Usage(m) => Error::Usage(format!("--track {}: {m}", args.track.join(","))),
                e => e,
            })?),
        };
        Ok(ControllerRun {
            track,
            plant,
            design,
            loop_opts,
            seed: (!args.no_noise).then_some(args.seed),
            output,
        })
    }
}

pub fn run(args: ControllerArgs) -> Result<()> {
    let ControllerRun {
        plant,
        design,
        loop_opts,
        track,
        seed,
        output,
    } = ControllerRun::from_args(args)?;
    let (label, k, integral) = match &track {
        None => {
            let (label, k) = gain(&plant, design)?;
            (label, k, None)
        }
        Some(outputs) => {
            let aug = crate::tracking::augment(&plant, outputs)?;
            let (label, k_z) = gain(&aug, design)?;
            let (k_x, k_i) = aug.tracking.as_ref().expect("augmented").split(&k_z);
            let outputs = outputs.clone();
            (label, k_x, Some(results::Integral { outputs, k_i }))
        }
    };
    let rig = results::rig(&plant, &k, &loop_opts, seed, integral)?;
    let mut fs = FileSet::new();
    let doc = results::add_files(&mut fs, &plant, &rig, &k, &output)?;
    let realisation = results::realisation_report(&plant, &rig, &k)?;
    let tracking = results::tracking_report(&plant, &rig);
    let mut summary = json::value(&ControllerRunReport {
        envelope: Envelope::new("controller"),
        plant: PlantReport::new(&plant),
        design: label.clone(),
        realisation,
        simulation: ClosedLoopSimReport {
            steps: loop_opts.steps,
            duration: loop_opts.steps as f64 * plant.sample_time,
            seed,
            noise: CLOSED_LOOP_NOISE,
            references: rig.reference.specs.clone(),
            saturation: SATURATION_NOTE,
        },
        reference_run: tracking.clone(),
    });
    debug_assert_eq!(summary["realisation"], doc);
    fs.add_marker(&mut summary);
    // With integral action the controller is another one: its own folder, named like the
    // augmented plant of `design --track` (`…-track-<outputs>`).
    let folder = match &track {
        None => format!("controller-{label}"),
        Some(outputs) => {
            let names = &crate::kalman::measurement(&plant)?.outputs;
            let tracked: Vec<&str> = outputs.iter().map(|&i| names[i].as_str()).collect();
            format!("controller-{label}-track-{}", tracked.join("-"))
        }
    };
    let dir = output.dir_or_default(&plant, &folder);
    outputs::commit(&output, &[(dir.clone(), &fs)])?;
    outputs::print(&output, &summary, || text(&plant, &label, &rig, &tracking, seed, &dir))
}

/// The design's folder label and gain K (u = K x).
fn gain(plant: &Plant, design: Design) -> Result<(String, DMatrix<f64>)> {
    Ok(match design {
        Design::Ngd(params, opts) => {
            let d = ngd::design(plant, params, &opts)?;
            (
                ngd_results::folder_name(d.params, ngd_results::objective_name(&d)),
                d.k.clone(),
            )
        }
        Design::Lqr(spec, method) => {
            let c = lqr_results::solve(plant, &spec, method)?;
            (lqr_results::folder_name(&spec), c.design.solution.k)
        }
    })
}

/// The text report: the realisation's size and poles, the run's metrics, the folder.
fn text(
    plant: &Plant,
    label: &str,
    rig: &results::Rig,
    t: &crate::report::ReferenceRunReport,
    seed: Option<u64>,
    dir: &std::path::Path,
) -> String {
    let r = &rig.realisation;
    let mut s = format!(
        "controller: {} on {label} ({}), {} estimator, Ts = {} s; state q ({} entries: the estimate{}), inputs [y; r] ({} + {}), outputs u ({})\n",
        plant.name,
        plant.origin,
        r.form.name(),
        plant.sample_time,
        r.order(),
        if r.order() > r.n { ", then the integrators" } else { "" },
        r.p,
        r.tracked.len(),
        plant.m()
    );
    let limits: Vec<String> = r.u_max.iter().map(|u| sig(*u)).collect();
    s += &format!(
        "saturation at u_max = [{}] ({}): the LMI guarantees do not cover it when the estimate errs\n",
        limits.join(", "),
        plant.input_units.join(", ")
    );
    for (j, name) in t.outputs.iter().enumerate() {
        let unit = outputs::unit_suffix(
            &plant
                .measurement
                .as_ref()
                .map_or(String::new(), |m| m.output_units[rig.reference.outputs[j]].clone()),
        );
        s += &format!(
            "  {name}: tracking error RMS {}{unit}, max {}{unit}; overshoot {}; settling (2 %) {}\n",
            sig(t.metrics.error_rms[j]),
            sig(t.metrics.error_max[j]),
            t.metrics.overshoot[j].map_or("none (no step)".into(), |o| format!("{} %", sig(100.0 * o))),
            t.metrics.settling_time[j].map_or("not settled".into(), |x| format!("{} s", sig(x))),
        );
    }
    for (i, name) in plant.inputs.iter().enumerate() {
        s += &format!(
            "  {name}: peak commanded {}{u}, applied {}{u}\n",
            sig(t.metrics.peak_commanded[i]),
            sig(t.metrics.peak_applied[i]),
            u = outputs::unit_suffix(&plant.input_units[i])
        );
    }
    s += &format!(
        "  saturated at {} % of the samples\n",
        sig(100.0 * t.metrics.saturated_fraction)
    );
    s += &format!(
        "  {}\n",
        match seed {
            Some(seed) => format!("noise: w ~ N(0, W), v ~ N(0, V) from seed {seed}"),
            None => "noise-free (--no-noise)".into(),
        }
    );
    s += &format!("wrote {}\n", dir.display());
    s
}
