//! `ngdctl kalman`: the steady-state Kalman filter of the plant's measured outputs
//! ([`crate::kalman::design`]): both gains, both error covariances and the estimator poles,
//! written to `out/<plant>/kalman/`.

use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::Result;
use crate::export::{csv, json, svg, FileSet};
use crate::kalman::{self, Kalman};
use crate::plant::{Measurement, Plant};
use crate::report::{Eigenvalue, Envelope, KalmanReport, Model, PlantReport, KALMAN_FORMS};
use clap::Args;
use serde_json::Value;

#[derive(Debug, Args)]
pub struct KalmanArgs {
    #[command(flatten)]
    pub common: Common,
}

/// `kalman`'s arguments, checked: the plant (it must have C and V) and the output settings.
struct KalmanRun {
    plant: Plant,
    output: Output,
}

impl KalmanRun {
    fn from_args(args: KalmanArgs) -> Result<Self> {
        let (plant, output) = options::load(args.common, None, None)?;
        Ok(KalmanRun { plant, output })
    }
}

pub fn run(args: KalmanArgs) -> Result<()> {
    let KalmanRun { plant, output } = KalmanRun::from_args(args)?;
    let meas = kalman::measurement(&plant)?;
    let k = kalman::design(&plant)?;
    let (fs, summary) = files(&plant, meas, &k, &output);
    let dir = output.dir_or_default(&plant, "kalman");
    outputs::commit(&output, &[(dir.clone(), &fs)])?;
    outputs::print(&output, &summary, || text(&plant, meas, &k, &dir))
}

/// The folder's files; summary.json comes last and lists them.
fn files(plant: &Plant, meas: &Measurement, k: &Kalman, output: &Output) -> (FileSet, Value) {
    let mut fs = FileSet::new();
    fs.add(
        "kalman_gain_predictor.csv",
        csv::matrix(&meas.outputs, &k.predictor_gain),
    );
    fs.add("kalman_gain_current.csv", csv::matrix(&meas.outputs, &k.current_gain));
    fs.add(
        "error_covariance_prior.csv",
        csv::matrix(&plant.states, &k.prior_covariance),
    );
    fs.add(
        "error_covariance_posterior.csv",
        csv::matrix(&plant.states, &k.posterior_covariance),
    );
    fs.add("estimator_poles.csv", csv::eigenvalues(&k.poles));
    if output.plot {
        fs.add(
            "estimator_poles.svg",
            svg::eigenvalue_map(&[("kalman", k.poles.as_slice())], None, output.plot_size),
        );
    }
    let mut summary = json::value(&KalmanReport {
        envelope: Envelope::new("kalman"),
        plant: PlantReport::new(plant),
        model: Model::of(plant),
        outputs: &meas.outputs,
        output_units: &meas.output_units,
        c: &meas.c,
        d: &meas.d,
        v: &meas.v,
        forms: KALMAN_FORMS,
        gain_predictor: &k.predictor_gain,
        gain_current: &k.current_gain,
        error_covariance_prior: &k.prior_covariance,
        error_covariance_posterior: &k.posterior_covariance,
        innovation_covariance: &k.innovation_covariance,
        estimator_poles: Eigenvalue::all(&k.poles),
        estimator_spectral_radius: k.poles.first().map_or(0.0, |z| z.norm()),
        unobservable_modes: k.unobservable.iter().map(|m| m.eigenvalue.into()).collect(),
        dare: k.dare.clone(),
    });
    fs.add_marker(&mut summary);
    (fs, summary)
}

/// The text report: both gains, the error standard deviations and the poles.
fn text(plant: &Plant, meas: &Measurement, k: &Kalman, dir: &std::path::Path) -> String {
    let mut t = format!(
        "Kalman filter: {} ({}), outputs {}\n",
        plant.name,
        plant.origin,
        meas.outputs.join(", ")
    );
    t += "predictor gain L_p (xhat[k+1|k] = A xhat + B u + L_p (y - C xhat - D u); python-control dlqe's L):\n";
    t += &outputs::matrix_table(&plant.states, &meas.outputs, &k.predictor_gain);
    t += "current-estimator gain M (xhat[k|k] = xhat[k|k-1] + M (y - C xhat - D u); MATLAB dlqe's M):\n";
    t += &outputs::matrix_table(&plant.states, &meas.outputs, &k.current_gain);
    let sd = |m: &nalgebra::DMatrix<f64>| {
        (0..m.nrows())
            .map(|i| format!("{} {}", plant.states[i], crate::format::sig(m[(i, i)].max(0.0).sqrt())))
            .collect::<Vec<_>>()
            .join(", ")
    };
    t += &format!("error std. dev. a priori sqrt(diag P): {}\n", sd(&k.prior_covariance));
    t += &format!(
        "error std. dev. a posteriori sqrt(diag Z): {}\n",
        sd(&k.posterior_covariance)
    );
    t += &format!("estimator poles eig(A - L_p C): {}\n", outputs::eigen_list(&k.poles));
    t += &format!(
        "DARE (dual, {}): relative residual {:.3e}\n",
        k.dare.method, k.dare.residual
    );
    t += &format!("wrote {}\n", dir.display());
    t
}
