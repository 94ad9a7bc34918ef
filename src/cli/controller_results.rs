//! The whole controller from a state-feedback gain, shared by `controller` and `compare`:
//! the options of the closed-loop simulation (`--reference`, `--estimator`, `--duration`),
//! the Kalman filter, the realisation, the run and its metrics, and the files of a
//! controller folder (realisation CSVs, controller.json, C99 files, closed_loop.csv).

use super::options::Output;
use crate::closed_loop::{self, Run, Tracking};
use crate::controller::{self, EstimatorForm, Realisation};
use crate::error::{Error, Result};
use crate::export::{c_code, csv, json, svg, FileSet};
use crate::format::shortest;
use crate::kalman::{self, Kalman};
use crate::plant::Plant;
use crate::reference::{self, Reference, Source};
use crate::report::{
    Eigenvalue, RealisationReport, ReferenceRunReport, SignalReport, REALISATION_EQUATIONS, SIGN_CONVENTION,
};
use clap::{Args, ValueEnum};
use nalgebra::DMatrix;
use serde_json::Value;

/// `--estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EstimatorArg {
    /// x̂[k|k] from y[k] (MATLAB kalman's M).
    Current,
    /// x̂[k|k−1] (python-control dlqe's L).
    Predictor,
}

/// The closed-loop options of `controller` (and `compare --reference`).
#[derive(Debug, Clone, Args)]
pub struct LoopArgs {
    /// Reference of a tracked output, repeatable: square:OUTPUT,amplitude=A,period=P ·
    /// step:OUTPUT,amplitude=A[,start=T] · sine:OUTPUT,amplitude=A,period=P (optional
    /// offset=, start=; A in the output's unit or deg for a rad output, P and T in s or ms) ·
    /// @FILE.csv (header k or t, then one column per tracked output).
    #[arg(long = "reference", value_name = "SPEC", allow_negative_numbers = true)]
    pub reference: Vec<String>,
    /// The Kalman estimator's form: current (u[k] uses y[k]) or predictor (y up to k − 1).
    #[arg(long, value_enum, default_value_t = EstimatorArg::Current)]
    pub estimator: EstimatorArg,
    /// Length of the closed-loop simulation in seconds (instead of --steps; rounded to whole samples).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub duration: Option<f64>,
}

/// [`LoopArgs`] checked: the parsed references, the form, the number of steps.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    /// The `--reference` values, parsed.
    pub sources: Vec<Source>,
    /// The estimator form.
    pub form: EstimatorForm,
    /// N: the simulation has N + 1 samples.
    pub steps: usize,
}

impl LoopArgs {
    /// Parses the references and resolves `--duration` at the plant's Ts (else `steps`).
    pub fn check(&self, plant: &Plant, steps: usize) -> Result<LoopOptions> {
        let sources = self
            .reference
            .iter()
            .map(|s| reference::parse(s))
            .collect::<Result<Vec<_>>>()?;
        let steps = match self.duration {
            None => steps,
            Some(d) if d.is_finite() && d > 0.0 => {
                let n = (d / plant.sample_time).round();
                if !(1.0..=super::MAX_STEPS as f64).contains(&n) {
                    return Err(Error::Usage(format!(
                        "--duration {d}: {n} samples at Ts = {} s, expected 1 to {}",
                        plant.sample_time,
                        super::MAX_STEPS
                    )));
                }
                n as usize
            }
            Some(d) => {
                return Err(Error::Usage(format!(
                    "--duration: must be a finite number of seconds > 0, got {d}"
                )))
            }
        };
        let form = match self.estimator {
            EstimatorArg::Current => EstimatorForm::Current,
            EstimatorArg::Predictor => EstimatorForm::Predictor,
        };
        Ok(LoopOptions { sources, form, steps })
    }
}

/// The whole controller on gain K and what it did in the loop.
pub struct Rig {
    /// The Kalman filter of the plant's measured outputs.
    pub kalman: Kalman,
    /// The tracking gains used.
    pub tracking: controller::Tracking,
    /// The realisation.
    pub realisation: Realisation,
    /// The sampled references.
    pub reference: Reference,
    /// The closed-loop run.
    pub run: Run,
    /// Its metrics.
    pub metrics: Tracking,
}

/// Integral action the gain was designed with (`--track`): the tracked outputs (indices
/// into y) and K_i.
pub struct Integral {
    /// The tracked outputs, in the order of K_i's columns.
    pub outputs: Vec<usize>,
    /// K_i (m×t).
    pub k_i: DMatrix<f64>,
}

/// Builds and simulates the controller on K (K_x with `integral`): the Kalman filter, the
/// reference path (the integrators of `integral`, whose outputs must be exactly those with a
/// reference, else the feedforward N̄ of [`crate::tracking::feedforward`]), the realisation,
/// the run with noise from `seed` (None: noise-free).
pub fn rig(
    plant: &Plant,
    k: &DMatrix<f64>,
    opts: &LoopOptions,
    seed: Option<u64>,
    integral: Option<Integral>,
) -> Result<Rig> {
    let meas = kalman::measurement(plant)?;
    let kalman = kalman::design(plant)?;
    let mut reference = reference::sample(
        &opts.sources,
        &meas.outputs,
        &meas.output_units,
        opts.steps,
        plant.sample_time,
    )?;
    let tracking = match integral {
        Some(Integral { outputs, k_i }) => {
            reference = reorder(reference, &outputs, &meas.outputs)?;
            controller::Tracking {
                outputs,
                integral: Some(k_i),
                feedforward: None,
            }
        }
        None if reference.outputs.is_empty() => controller::Tracking::default(),
        None => {
            let t = crate::tracking::tracking(plant, &reference.outputs, false)?;
            let n_bar = crate::tracking::feedforward(&plant.a, &plant.b, k, &t, "--reference")?;
            controller::Tracking {
                outputs: reference.outputs.clone(),
                integral: None,
                feedforward: Some(n_bar),
            }
        }
    };
    let realisation = Realisation::new(plant, &kalman, k, &tracking, opts.form)?;
    let run = closed_loop::simulate(plant, &realisation, &reference.values, seed)?;
    let metrics = closed_loop::tracking(&run, &plant.limits.inputs);
    Ok(Rig {
        kalman,
        tracking,
        realisation,
        reference,
        run,
        metrics,
    })
}

/// The references in the order of the integrators' outputs; a tracked output without a
/// reference, or a reference of an untracked output, is a usage error.
fn reorder(r: Reference, outputs: &[usize], names: &[String]) -> Result<Reference> {
    let list = |v: &[usize]| v.iter().map(|&i| names[i].as_str()).collect::<Vec<_>>().join(",");
    let mut sorted = (r.outputs.clone(), outputs.to_vec());
    sorted.0.sort_unstable();
    sorted.1.sort_unstable();
    if sorted.0 != sorted.1 {
        return Err(Error::Usage(format!(
            "--reference: --track {} needs one reference for each tracked output, got references for [{}]",
            list(outputs),
            list(&r.outputs)
        )));
    }
    let cols: Vec<usize> = outputs
        .iter()
        .map(|o| r.outputs.iter().position(|x| x == o).unwrap_or(0))
        .collect();
    Ok(Reference {
        values: DMatrix::from_fn(r.values.nrows(), cols.len(), |k, j| r.values[(k, cols[j])]),
        specs: cols.iter().map(|&c| r.specs[c].clone()).collect(),
        outputs: outputs.to_vec(),
    })
}

/// Names and units of q, [y; r] and u.
struct Signals {
    state: Vec<SignalReport>,
    inputs: Vec<SignalReport>,
    outputs: Vec<SignalReport>,
    references: Vec<SignalReport>,
}

fn signal(name: impl Into<String>, unit: impl Into<String>) -> SignalReport {
    SignalReport {
        name: name.into(),
        unit: unit.into(),
    }
}

fn signals(plant: &Plant, rig: &Rig) -> Signals {
    let meas = plant.measurement.as_ref().expect("rig has C");
    let tracked = &rig.reference.outputs;
    let mut state: Vec<SignalReport> = (0..plant.n())
        .map(|i| signal(format!("xhat_{}", plant.states[i]), plant.state_units[i].clone()))
        .collect();
    let integrators = if rig.tracking.integral.is_some() {
        tracked.as_slice()
    } else {
        &[]
    };
    state.extend(integrators.iter().map(|&i| {
        let unit = &meas.output_units[i];
        signal(
            format!("int_e_{}", meas.outputs[i]),
            if unit.is_empty() {
                "s".into()
            } else {
                format!("{unit}·s")
            },
        )
    }));
    let references: Vec<SignalReport> = tracked
        .iter()
        .map(|&i| signal(format!("r_{}", meas.outputs[i]), meas.output_units[i].clone()))
        .collect();
    let mut inputs: Vec<SignalReport> = (0..meas.p())
        .map(|i| signal(meas.outputs[i].clone(), meas.output_units[i].clone()))
        .collect();
    inputs.extend(references.iter().cloned());
    let outputs = (0..plant.m())
        .map(|i| signal(plant.inputs[i].clone(), plant.input_units[i].clone()))
        .collect();
    Signals {
        state,
        inputs,
        outputs,
        references,
    }
}

fn names(s: &[SignalReport]) -> Vec<String> {
    s.iter().map(|x| x.name.clone()).collect()
}

fn rows_of(m: &Option<DMatrix<f64>>) -> Option<Vec<Vec<f64>>> {
    m.as_ref()
        .map(|m| m.row_iter().map(|r| r.iter().copied().collect()).collect())
}

/// controller.json's document (the realisation, its poles and units).
pub fn realisation_report<'a>(plant: &'a Plant, rig: &'a Rig, k: &'a DMatrix<f64>) -> Result<RealisationReport<'a>> {
    let r = &rig.realisation;
    let s = signals(plant, rig);
    let mut cl = crate::linalg::eigenvalues(&controller::closed_loop_matrix(plant, r)?)?;
    cl.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    let sf = crate::linalg::eigenvalues(&controller::state_feedback_matrix(plant, k, &rig.tracking)?)?;
    let mut sep: Vec<_> = sf.into_iter().chain(rig.kalman.poles.iter().copied()).collect();
    sep.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    Ok(RealisationReport {
        sample_time: r.sample_time,
        sign_convention: SIGN_CONVENTION,
        estimator: r.form.name(),
        equations: REALISATION_EQUATIONS,
        state: s.state,
        inputs: s.inputs,
        outputs: s.outputs,
        u_max: &r.u_max,
        a: &r.a,
        b: &r.b,
        c: &r.c,
        d: &r.d,
        e: &r.e,
        gain: k,
        integral_gain: rows_of(&rig.tracking.integral),
        feedforward: rows_of(&rig.tracking.feedforward),
        estimator_gain: match r.form {
            EstimatorForm::Current => &rig.kalman.current_gain,
            EstimatorForm::Predictor => &rig.kalman.predictor_gain,
        },
        closed_loop_poles: Eigenvalue::all(&cl),
        separation_poles: Eigenvalue::all(&sep),
        c_files: [C_HEADER, C_SOURCE],
    })
}

/// The C header's file name.
pub const C_HEADER: &str = "ngdctl_controller.h";
/// The C source's file name.
pub const C_SOURCE: &str = "ngdctl_controller.c";

/// The metrics as reported, with the tracked outputs' names.
pub fn tracking_report(plant: &Plant, rig: &Rig) -> ReferenceRunReport {
    let meas = plant.measurement.as_ref().expect("rig has C");
    ReferenceRunReport {
        outputs: rig.reference.outputs.iter().map(|&i| meas.outputs[i].clone()).collect(),
        metrics: rig.metrics.clone(),
    }
}

/// Adds the controller's files to `fs`: controller_{a,b,c,d,e}.csv, controller.json, the C
/// files, closed_loop.csv (and closed_loop.svg with --plot); returns controller.json's value.
pub fn add_files(fs: &mut FileSet, plant: &Plant, rig: &Rig, k: &DMatrix<f64>, output: &Output) -> Result<Value> {
    let r = &rig.realisation;
    let report = realisation_report(plant, rig, k)?;
    let (q, w, u) = (names(&report.state), names(&report.inputs), names(&report.outputs));
    fs.add("controller_a.csv", csv::matrix(&q, &r.a));
    fs.add("controller_b.csv", csv::matrix(&w, &r.b));
    fs.add("controller_c.csv", csv::matrix(&q, &r.c));
    fs.add("controller_d.csv", csv::matrix(&w, &r.d));
    fs.add("controller_e.csv", csv::matrix(&u, &r.e));
    let doc = json::value(&report);
    fs.add("controller.json", json::to_string(&doc));
    let s = signals(plant, rig);
    let labels = c_code::Labels {
        plant: format!("{} ({})", plant.name, plant.origin),
        outputs: s
            .inputs
            .iter()
            .take(r.p)
            .map(|x| (x.name.as_str(), x.unit.as_str()))
            .collect(),
        references: s.references.iter().map(|x| (x.name.clone(), x.unit.as_str())).collect(),
        inputs: s.outputs.iter().map(|x| (x.name.as_str(), x.unit.as_str())).collect(),
        states: s.state.iter().map(|x| (x.name.clone(), x.unit.clone())).collect(),
    };
    let version = env!("CARGO_PKG_VERSION");
    fs.add(C_HEADER, c_code::header(r, &labels, version));
    fs.add(C_SOURCE, c_code::source(r, &labels, version));
    fs.add("closed_loop.csv", closed_loop_csv(plant, rig, &s));
    if output.plot {
        let meta = svg::PlantMeta::from(plant);
        let meas = plant.measurement.as_ref().expect("rig has C");
        let tracked_names: Vec<String> = rig.reference.outputs.iter().map(|&i| meas.outputs[i].clone()).collect();
        let tracked_units: Vec<String> = rig
            .reference
            .outputs
            .iter()
            .map(|&i| meas.output_units[i].clone())
            .collect();
        let tm = svg::TrackedMeta {
            names: &tracked_names,
            units: &tracked_units,
        };
        fs.add(
            "closed_loop.svg",
            svg::tracking_figure(&meta, tm, &rig.run, output.plot_size),
        );
    }
    Ok(doc)
}

/// closed_loop.csv: `k, t`, the true state, the estimate (`xhat_…`), the integrators
/// (`int_e_…`, named as `tracking::Tracking::integrator_names`), the measured outputs (`y_…`), the references (`r_…`), the commanded (`u_cmd_…`)
/// and applied (`u_…`) inputs; every number round-trip exact.
fn closed_loop_csv(plant: &Plant, rig: &Rig, s: &Signals) -> String {
    let run = &rig.run;
    let meas = plant.measurement.as_ref().expect("rig has C");
    let mut header: Vec<String> = vec!["k".into(), "t".into()];
    header.extend(plant.states.iter().cloned());
    header.extend(names(&s.state));
    header.extend(meas.outputs.iter().map(|o| format!("y_{o}")));
    header.extend(names(&s.references));
    header.extend(plant.inputs.iter().map(|u| format!("u_cmd_{u}")));
    header.extend(plant.inputs.iter().map(|u| format!("u_{u}")));
    let head: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = (0..run.states.nrows())
        .map(|k| {
            let mut row = vec![k.to_string(), shortest(k as f64 * run.sample_time)];
            for m in [
                &run.states,
                &run.estimates,
                &run.integrators,
                &run.measured,
                &run.reference,
                &run.commanded,
                &run.applied,
            ] {
                row.extend(m.row(k).iter().map(|x| shortest(*x)));
            }
            row
        })
        .collect();
    csv::table(&head, &rows)
}
