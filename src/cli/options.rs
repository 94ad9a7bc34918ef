//! From parsed arguments to validated options, the pieces every command shares (ripgrep's
//! `lowargs` → `hiargs`). The clap structs of each command are the low arguments; each
//! command turns them, once and at its top, into one `…Run` value that holds what it needs
//! already checked and built: the plant with `--u-max` / `--x-max` applied, the design
//! parameters and [`ngd::DesignOptions`], and the [`Output`] settings. After that a
//! command only calls the library and prints.

use super::limit_args::LimitArgs;
use super::ngd_results::{shows_progress, FormulationArg, SolverArg};
use super::track_args::TrackArgs;
use super::{Common, Format, MAX_STEPS};
use crate::error::{Error, Result};
use crate::export::svg::PlotSize;
use crate::ngd;
use crate::plant::Plant;
use std::path::PathBuf;

/// Where and how a command writes its files and prints: the output half of [`Common`].
#[derive(Debug, Clone)]
pub struct Output {
    /// `--out`: the output folder; None for the command's default folder.
    pub dir: Option<PathBuf>,
    /// `--steps`: simulation steps of trajectory.csv (t = k·Ts), at most [`MAX_STEPS`].
    pub steps: usize,
    /// `--quiet`: print nothing on stdout.
    pub quiet: bool,
    /// `--format`: what stdout gets.
    pub format: Format,
    /// `--plot`: also write the SVG figures.
    pub plot: bool,
    /// `--plot-size`: the figures' size in CSS pixels (None: the default size).
    pub plot_size: Option<PlotSize>,
    /// `--no-wait`: fail at once when another ngdctl is writing an output folder.
    pub no_wait: bool,
    /// Whether long solves show progress on stderr ([`shows_progress`]).
    pub progress: bool,
}

impl Output {
    /// `--out`, or the command's [`default_dir`] `out/<plant>/<folder>/`.
    pub fn dir_or_default(&self, plant: &Plant, folder: &str) -> PathBuf {
        self.dir.clone().unwrap_or_else(|| default_dir(plant, folder))
    }
}

/// `out/<plant name>/<folder>/` under the working directory: where a result goes without
/// `--out`.
pub fn default_dir(plant: &Plant, folder: &str) -> PathBuf {
    PathBuf::from("out").join(&plant.name).join(folder)
}

/// Checks `--steps`, loads the plant (its warnings go to stderr), lays `--u-max` / `--x-max`
/// over the file's limits (`limits`: None for a command without them), then applies
/// `--track` (the augmented plant) or `--feedforward` (`track`: None for a command without
/// them) and returns the plant with the output settings.
pub fn load(common: Common, limits: Option<&LimitArgs>, track: Option<&TrackArgs>) -> Result<(Plant, Output)> {
    if common.steps > MAX_STEPS {
        return Err(Error::Usage(format!(
            "--steps: at most {MAX_STEPS}, got {}",
            common.steps
        )));
    }
    let mut plant = crate::plant::load(common.plant.as_deref())?;
    for w in &plant.warnings {
        eprintln!("ngdctl: warning: {}", crate::error::printable(&w.to_string()));
    }
    if let Some(limits) = limits {
        limits.apply(&mut plant)?;
    }
    if let Some(track) = track {
        plant = track.apply(plant)?;
    }
    let progress = shows_progress(&common);
    let output = Output {
        dir: common.out,
        steps: common.steps,
        quiet: common.quiet,
        format: common.format,
        plot: common.plot,
        plot_size: common.plot_size,
        no_wait: common.no_wait,
        progress,
    };
    Ok((plant, output))
}

/// The [`ngd::DesignOptions`] of the solver flags: `--solver` (every NGD command has it),
/// `--formulation` and `--verbose-solver` where the command has them (None / false: the
/// library's default), and whether solves show progress.
pub fn design_options(
    solver: SolverArg,
    formulation: Option<FormulationArg>,
    verbose: bool,
    progress: bool,
    objective: ngd::Objective,
) -> ngd::DesignOptions {
    let default = ngd::DesignOptions::default();
    ngd::DesignOptions {
        verbose,
        formulation: formulation.map_or(default.formulation, Into::into),
        solver: solver.choice(&objective),
        progress,
        objective,
        ..default
    }
}
