//! `--track NAMES` and `--feedforward NAMES` of `design`, `lqr` and `compare`: the outputs
//! (rows of the plant's C) that follow a set-point r, by integral action on the augmented
//! plant ([`crate::tracking::augment`]) or by the feedforward N̄ of u = K x + N̄ r
//! ([`crate::tracking::feedforward`]). Parsed by clap (comma-separated names or 1-based
//! indices), resolved against the plant once it is loaded.

use crate::error::{Error, Result};
use crate::plant::Plant;
use crate::tracking;
use clap::Args;

/// `--track` and `--feedforward`.
#[derive(Debug, Clone, Default, Args)]
pub struct TrackArgs {
    /// Outputs that follow a set-point with integral action, comma-separated names or 1-based
    /// indices of the plant's outputs (rows of C): the design is for the augmented plant
    /// z = [x; ξ], ξ[k+1] = ξ[k] + Ts (r[k] − y_t[k]) (MATLAB lqi's form), u = K_x x + K_i ξ;
    /// the LQR integrator weight is the spec's Qi. Needs C in the plant file.
    #[arg(long, value_name = "NAMES", value_delimiter = ',', conflicts_with = "feedforward")]
    pub track: Vec<String>,
    /// Outputs that follow a set-point by the reference feedforward of the unaugmented loop,
    /// u = K x + N̄ r with N̄ = [(C_t + D_t K)(I − A − BK)⁻¹ B + D_t]⁻¹ (as many outputs as inputs):
    /// feedforward.csv and summary.json's N_bar. Needs C in the plant file.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub feedforward: Vec<String>,
}

impl TrackArgs {
    /// The plant augmented for `--track`, carrying the feedforward's outputs for
    /// `--feedforward`, or as it is. A name error names the option (exit code 2); a plant
    /// without C is exit code 3, a transmission zero at z = 1 exit code 4 (`--track`) or 3.
    pub fn apply(&self, plant: Plant) -> Result<Plant> {
        if !self.track.is_empty() {
            let outputs = tracking::resolve(&plant, &self.track).map_err(named("--track", &self.track))?;
            return tracking::augment(&plant, &outputs);
        }
        if !self.feedforward.is_empty() {
            let given = &self.feedforward;
            let outputs = tracking::resolve(&plant, given).map_err(named("--feedforward", given))?;
            return tracking::with_feedforward(&plant, &outputs).map_err(named("--feedforward", given));
        }
        Ok(plant)
    }
}

/// A usage error of the library names the option and its value (`--track gamma: …`); other
/// errors (a plant without C, a zero at z = 1) are the plant's and stay as they are.
fn named<'a>(option: &'a str, given: &'a [String]) -> impl Fn(Error) -> Error + 'a {
    move |e| match e {
        Error::Usage(m) => Error::Usage(format!("{option} {}: {m}", given.join(","))),
        e => e,
    }
}
