//! Trajectory figures: one panel per state and per input on a shared time axis (the
//! paper's Figures 2 and 3), optionally with ±2σ bands.

use super::*;

/// The paper's layout: one panel per state, then one per input, stacked on a shared time
/// axis in seconds; every series a labelled line of the same colour in every panel; the
/// legend in rows above the panels. `band`, when given, holds one per-time standard
/// deviation per series (shaped like its trajectory: see [`crate::sim::stationary_sigma`] and
/// [`crate::sim::propagated_sigma`]) and shades mean ± 2σ. `size` defaults to [`PlotSize::trajectory`].
pub fn trajectory_figure(
    meta: &PlantMeta,
    series: &[(&str, &Trajectory)],
    band: Option<&[Trajectory]>,
    size: Option<PlotSize>,
) -> String {
    let n = meta.states.len();
    let m = meta.inputs.len();
    let count = series.len();
    let size = size.unwrap_or_else(|| PlotSize::trajectory(n + m));
    let mut panels = Vec::with_capacity(n + m);
    for p in 0..n + m {
        let (name, unit) = if p < n {
            (
                meta.states[p].as_str(),
                meta.state_units.get(p).map_or("", |s| s.as_str()),
            )
        } else {
            (
                meta.inputs[p - n].as_str(),
                meta.input_units.get(p - n).map_or("", |s| s.as_str()),
            )
        };
        let column = |tr: &Trajectory| -> Vec<f64> {
            let mat = if p < n { &tr.states } else { &tr.inputs };
            let c = if p < n { p } else { p - n };
            if c < mat.ncols() {
                mat.column(c).iter().copied().collect()
            } else {
                Vec::new()
            }
        };
        let mut panel = PanelSpec {
            name: name.to_string(),
            unit: unit.to_string(),
            ..Default::default()
        };
        for (i, (_, tr)) in series.iter().enumerate() {
            let ys = column(tr);
            let pts: Vec<(f64, f64)> = ys.iter().enumerate().map(|(k, &y)| (tr.time(k), y)).collect();
            if let Some(sig) = band.and_then(|b| b.get(i)) {
                let s = column(sig);
                let len = s.len().min(ys.len());
                let upper: Vec<(f64, f64)> = (0..len).map(|k| (tr.time(k), ys[k] + 2.0 * s[k])).collect();
                let lower: Vec<(f64, f64)> = (0..len).map(|k| (tr.time(k), ys[k] - 2.0 * s[k])).collect();
                panel.bands.push(BandSpec {
                    upper,
                    lower,
                    color: color(i, count),
                });
            }
            panel.lines.push(LineSpec {
                points: pts,
                color: color(i, count),
                width: SERIES_WIDTH,
                markers: false,
            });
        }
        panels.push(panel);
    }
    let mut legend = series_entries(series, |_| Glyph::Line);
    if band.is_some_and(|b| !b.is_empty()) {
        legend.push(LegendEntry {
            label: "mean ± 2σ".into(),
            color: BAND_LEGEND,
            glyph: Glyph::Patch,
        });
    }
    let t_end = series
        .iter()
        .map(|(_, tr)| tr.time(tr.len().saturating_sub(1)))
        .fold(0.0, f64::max);
    let x_range = if t_end > 0.0 { (0.0, t_end) } else { (0.0, 1.0) };
    stacked(size, &legend, x_range, "time (s)", panels)
}
