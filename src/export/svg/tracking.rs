//! The whole controller's closed loop (`ngdctl controller`): the paper's stacked panels on a
//! shared time axis, with the reference drawn: one panel per tracked output (the true
//! output and its reference, dotted), one per state (true state and the controller's
//! estimate), one per input (commanded and applied, the saturation limits dashed).

use super::*;
use crate::closed_loop::Run;

/// Names and units of the tracked outputs, for their panels.
#[derive(Debug, Clone, Copy)]
pub struct TrackedMeta<'a> {
    /// Output names, one per tracked output.
    pub names: &'a [String],
    /// Their units.
    pub units: &'a [String],
}

/// The figure of `run` (module doc); `size` defaults to [`PlotSize::trajectory`] for its
/// number of panels.
pub fn tracking_figure(meta: &PlantMeta, tracked: TrackedMeta, run: &Run, size: Option<PlotSize>) -> String {
    let [first, second] = [color(0, 2), color(1, 2)];
    let time = |k: usize| k as f64 * run.sample_time;
    let line = |col: Vec<f64>, color| LineSpec {
        points: col.into_iter().enumerate().map(|(k, y)| (time(k), y)).collect(),
        color,
        width: SERIES_WIDTH,
        markers: false,
    };
    let column = |m: &nalgebra::DMatrix<f64>, j: usize| -> Vec<f64> { m.column(j).iter().copied().collect() };
    let mut panels = Vec::new();
    for j in 0..run.reference.ncols() {
        panels.push(PanelSpec {
            name: tracked.names[j].clone(),
            unit: tracked.units.get(j).cloned().unwrap_or_default(),
            lines: vec![
                line(column(&run.tracked, j), first),
                line(column(&run.reference, j), DOTTED),
            ],
            ..Default::default()
        });
    }
    for j in 0..run.states.ncols() {
        panels.push(PanelSpec {
            name: meta.states[j].clone(),
            unit: meta.state_units.get(j).cloned().unwrap_or_default(),
            lines: vec![
                line(column(&run.states, j), first),
                line(column(&run.estimates, j), second),
            ],
            ..Default::default()
        });
    }
    for i in 0..run.applied.ncols() {
        let mut p = PanelSpec {
            name: meta.inputs[i].clone(),
            unit: meta.input_units.get(i).cloned().unwrap_or_default(),
            lines: vec![
                line(column(&run.commanded, i), second),
                line(column(&run.applied, i), first),
            ],
            ..Default::default()
        };
        if let Some(&l) = meta.input_limits.get(i).filter(|l| l.is_finite()) {
            p.hlines = vec![(l, DASHED), (-l, DASHED)];
        }
        panels.push(p);
    }
    let entry = |label: &str, color| LegendEntry {
        label: label.into(),
        color,
        glyph: Glyph::Line,
    };
    let mut legend = vec![
        entry("true (output, state); applied input", first),
        entry("estimate; commanded input", second),
    ];
    if run.reference.ncols() > 0 {
        legend.push(entry("reference", DOTTED));
    }
    if panels.iter().any(|p| !p.hlines.is_empty()) {
        legend.push(entry("input limit", DASHED));
    }
    let size = size.unwrap_or_else(|| PlotSize::trajectory(panels.len()));
    let t_end = time(run.states.nrows().saturating_sub(1));
    let x_range = if t_end > 0.0 { (0.0, t_end) } else { (0.0, 1.0) };
    stacked(size, &legend, x_range, "time (s)", panels)
}
