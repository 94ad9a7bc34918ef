//! NGD designs over a grid of α, in parallel (the library half of `ngdctl sweep`).

use crate::error::{Error, Result};
use crate::ngd::{self, NgdDesign, NgdParams};
use rayon::prelude::*;

/// One sweep point: α and its design or the reason it failed.
pub struct GridPoint {
    /// The step size of this point.
    pub alpha: f64,
    /// The certified design, or why there is none.
    pub outcome: Result<NgdDesign>,
    /// Wall time of the whole design (all attempts), seconds.
    pub time: f64,
}

impl GridPoint {
    /// "certified", "infeasible" or "failed".
    pub fn status(&self) -> &'static str {
        match &self.outcome {
            Ok(_) => "certified",
            Err(Error::Infeasible(_)) => "infeasible",
            Err(_) => "failed",
        }
    }
}

/// Runs every α in parallel (one Clarabel thread each), returning points in α order.
pub fn run_grid(
    plant: &crate::plant::Plant,
    alphas: &[f64],
    lambda: f64,
    formulation: ngd::Formulation,
    progress: &indicatif::ProgressBar,
) -> Vec<GridPoint> {
    let opts = ngd::DesignOptions {
        formulation,
        ..Default::default()
    };
    run_grid_with(plant, alphas, lambda, &opts, progress)
}

/// [`run_grid`] with the given options (their `max_threads` is set to 1 per design).
pub fn run_grid_with(
    plant: &crate::plant::Plant,
    alphas: &[f64],
    lambda: f64,
    opts: &ngd::DesignOptions,
    progress: &indicatif::ProgressBar,
) -> Vec<GridPoint> {
    let opts = ngd::DesignOptions {
        max_threads: 1,
        ..opts.clone()
    };
    alphas
        .par_iter()
        .map(|&alpha| {
            let t0 = std::time::Instant::now();
            let outcome = NgdParams::new(alpha, lambda).and_then(|p| ngd::design(plant, p, &opts));
            progress.inc(1);
            GridPoint {
                alpha,
                outcome,
                time: t0.elapsed().as_secs_f64(),
            }
        })
        .collect()
}
