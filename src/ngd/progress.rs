//! The progress line of one solver step (issue 19): once the step has run for
//! [`PROGRESS_AFTER`] seconds, a spinner on stderr shows the solver, the retry step's label,
//! the iteration, the primal and dual residuals, the absolute duality gap and the elapsed
//! time. indicatif draws it only when stderr is a terminal; stdout is never touched.

use super::PROGRESS_AFTER;
use crate::format;
use std::time::Instant;

/// The progress line of one solver step. Cheap to clone (the bar is shared), so a clone can
/// move into a solver's callback.
#[derive(Clone)]
pub struct Progress {
    /// The spinner, when progress was asked for.
    bar: Option<indicatif::ProgressBar>,
    /// When the step started.
    start: Instant,
    /// "solver (step label)", e.g. "Clarabel (faer, balanced data)".
    label: String,
}

impl Progress {
    /// A progress line for the step `label` of `solver`, started now; drawn only when `show`.
    pub fn new(show: bool, solver: &str, label: &str) -> Self {
        let bar = show.then(|| {
            let b = indicatif::ProgressBar::new_spinner();
            b.set_style(indicatif::ProgressStyle::with_template("{msg}").expect("a valid template"));
            b
        });
        Progress {
            bar,
            start: Instant::now(),
            label: format!("{solver} ({label})"),
        }
    }

    /// Reports an iteration: its number, the primal and dual residuals and the absolute
    /// duality gap (each in the solver's own normalisation). Shown once the step has run for
    /// [`PROGRESS_AFTER`] seconds.
    pub fn update(&self, iteration: u32, primal_residual: f64, dual_residual: f64, gap: f64) {
        let Some(bar) = &self.bar else { return };
        let elapsed = self.start.elapsed().as_secs_f64();
        if elapsed >= PROGRESS_AFTER {
            bar.set_message(message(
                &self.label,
                iteration,
                [primal_residual, dual_residual, gap],
                elapsed,
            ));
        }
    }

    /// Clears the line (the step is over).
    pub fn finish(self) {
        if let Some(bar) = self.bar {
            bar.finish_and_clear();
        }
    }
}

/// The text of the progress line: residuals and gap in [`format::sci`], the elapsed time
/// to a tenth of a second.
fn message(label: &str, iteration: u32, [primal, dual, gap]: [f64; 3], elapsed: f64) -> String {
    format!(
        "{label}: iteration {iteration}, primal residual {}, dual residual {}, gap {}, {} s",
        format::sci(primal),
        format::sci(dual),
        format::sci(gap),
        format::short((elapsed * 10.0).round() / 10.0)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_names_the_step_and_the_numbers() {
        assert_eq!(
            message("Clarabel (faer)", 12, [3.2516e-7, 1.0e-9, f64::NAN], 2.04),
            "Clarabel (faer): iteration 12, primal residual 3.252e-7, dual residual 1.000e-9, gap inf, 2 s"
        );
    }

    #[test]
    fn without_progress_nothing_is_drawn() {
        let p = Progress::new(false, "ngd-ipm", "ipm");
        assert!(p.bar.is_none());
        p.update(1, 1.0, 1.0, 1.0);
        p.finish();
    }
}
