//! The files every controller writes (gain, eigenvalues, P, Σ∞, trajectory, summary) and
//! the stdout rendering shared by the commands.

use super::options::Output;
use super::Format;
use crate::error::Result;
use crate::export::{self, csv, json, svg, FileSet, Wait};
use crate::margins::Margins;
use crate::plant::Plant;
use crate::report::{
    ControllerReport, ControllerSummary, Eigenvalue, Envelope, PlantReport, TrackingReport, TrajectoryReport,
    SIGN_CONVENTION,
};
use crate::sim::Trajectory;
use nalgebra::{Complex, DMatrix};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// What a controller contributes to its output folder.
pub struct ControllerResult<'a> {
    pub plant: &'a Plant,
    /// u = K x.
    pub k: &'a DMatrix<f64>,
    pub eigenvalues: &'a [Complex<f64>],
    pub p: &'a DMatrix<f64>,
    pub stationary_covariance: &'a DMatrix<f64>,
    /// Extra matrices written beside the common ones: file name, column names (the header
    /// row) and the matrix, e.g. (`sigma.csv`, states, Σ) or (`r.csv`, inputs, R).
    pub extra_matrices: Vec<(&'static str, &'a [String], &'a DMatrix<f64>)>,
    /// The command that writes the folder (summary.json's `command`).
    pub command: &'static str,
    /// Controller-specific part of summary.json.
    pub summary: ControllerReport<'a>,
    /// Legend label in figures (the folder name, e.g. `ngd-alpha-0.018`).
    pub label: String,
    /// √λ for NGD designs: drawn as a circle on the eigenvalue map.
    pub contraction_radius: Option<f64>,
    /// Stability margins at the plant input ([`margins`]).
    pub margins: Margins,
}

/// The margins of u = K x on the plant; a numerical failure becomes a document that says so
/// (status `not computed: …`), never a failed command.
pub fn margins(plant: &Plant, k: &DMatrix<f64>) -> Margins {
    crate::margins::analyse(&plant.a, &plant.b, k, plant.sample_time, &plant.inputs)
        .unwrap_or_else(|e| Margins::not_computed(&e.to_string()))
}

/// The margins section of a text report.
pub fn margins_text(plant: &Plant, m: &Margins) -> String {
    use crate::format::{sig, sig_or_inf};
    let mut s = "margins (loop broken at the plant input, u = K x):\n".to_string();
    if m.status != "computed" {
        return s + &match m.closed_loop_stable || !m.spectral_radius.is_finite() {
            true => format!("  {}\n", m.status),
            false => format!(
                "  none: the closed loop is unstable (rho = {}), margins are not meaningful\n",
                sig(m.spectral_radius)
            ),
        };
    }
    let disk = |d: &crate::margins::DiskMargin| {
        format!(
            "disk margin {} (balanced; >= {} guaranteed): gain x[{}, {}], phase +-{} deg",
            sig(d.alpha),
            sig(d.alpha_lower_bound),
            sig(d.gain_lower),
            sig_or_inf(d.gain_upper),
            sig(d.phase_deg)
        )
    };
    for l in &m.loops {
        let name = if plant.m() > 1 {
            format!(" {} (others closed)", l.input)
        } else {
            String::new()
        };
        s += &format!("  loop{name}: {}\n", disk(&l.disk));
        s += &format!(
            "    gain margin lower {} upper {}, phase margin {} deg at {} rad/s, delay margin {} samples\n",
            l.gain_margin_lower.map_or("none (down to 0)".into(), sig),
            sig_or_inf(l.gain_margin_upper),
            sig_or_inf(l.phase_margin_deg),
            sig_or_inf(l.phase_margin_frequency),
            sig_or_inf(l.delay_margin_samples)
        );
    }
    if let Some(d) = &m.simultaneous {
        s += &format!("  all inputs at once: {}\n", disk(d));
    }
    if let Some(r) = &m.stability_radius {
        s += &format!(
            "  complex stability radius of A+BK: {} at {} rad/s\n",
            sig(r.value),
            sig(r.frequency)
        );
    }
    s
}

/// The tracking section of a text report: K_x and K_i of integral action, or N̄; empty for a
/// plant that tracks nothing (or a feedforward that does not exist: files() reports that).
pub fn tracking_text(plant: &Plant, k: &DMatrix<f64>) -> String {
    let (Some(t), Ok(Some(g))) = (&plant.tracking, crate::tracking::reference_gains(plant, k)) else {
        return String::new();
    };
    let list = |m: &DMatrix<f64>| {
        let rows: Vec<String> = m
            .row_iter()
            .map(|r| r.iter().map(|x| crate::format::sig(*x)).collect::<Vec<_>>().join(", "))
            .collect();
        format!("[{}]", rows.join("; "))
    };
    let outputs = t.names.join(", ");
    match (&g.k_x, &g.k_i, &g.n_bar) {
        (Some(k_x), Some(k_i), _) => format!(
            "tracking {outputs} with integral action (xi[k+1] = xi[k] + Ts (r - y)): u = K_x x + K_i xi, K_x = {}, K_i = {} (k_x.csv, k_i.csv)\n",
            list(k_x),
            list(k_i)
        ),
        (_, _, Some(n_bar)) => format!(
            "tracking {outputs} by feedforward: u = K x + N_bar r, N_bar = [(C_t + D_t K) (I - A - BK)^-1 B + D_t]^-1 = {} (feedforward.csv)\n",
            list(n_bar)
        ),
        _ => String::new(),
    }
}

/// compare's metrics.csv columns of the margins ([`margin_cells`]).
pub const MARGIN_COLUMNS: [&str; 6] = [
    "disk_margin",
    "gain_margin_lower",
    "gain_margin_upper",
    "phase_margin_deg",
    "delay_margin_samples",
    "stability_radius",
];

/// The [`MARGIN_COLUMNS`] cells: [`Margins::worst`], `inf` for an infinite margin, empty for
/// an unstable loop.
pub fn margin_cells(m: &Margins) -> Vec<String> {
    use crate::format::{or_inf, shortest};
    match m.worst() {
        None => vec![String::new(); MARGIN_COLUMNS.len()],
        Some(w) => vec![
            shortest(w.disk_margin),
            shortest(w.gain_margin_lower),
            or_inf(w.gain_margin_upper),
            or_inf(w.phase_margin_deg),
            or_inf(w.delay_margin_samples),
            shortest(w.stability_radius),
        ],
    }
}

/// Builds the file set of one controller; summary.json comes last and lists the files.
/// With tracking also k_x.csv and k_i.csv (integral action) or feedforward.csv (N̄, one
/// column per tracked output); a feedforward that does not exist is the error.
pub fn files(r: &ControllerResult, tr: &Trajectory, output: &Output) -> Result<(FileSet, Value)> {
    let plant = r.plant;
    let mut fs = FileSet::new();
    fs.add("gain.csv", csv::matrix(&plant.states, r.k));
    let gains = crate::tracking::reference_gains(plant, r.k)?;
    if let (Some(t), Some(g)) = (&plant.tracking, &gains) {
        if let (Some(k_x), Some(k_i)) = (&g.k_x, &g.k_i) {
            fs.add("k_x.csv", csv::matrix(&plant.states[..t.n_x()], k_x));
            fs.add("k_i.csv", csv::matrix(&plant.states[t.n_x()..], k_i));
        }
        if let Some(n_bar) = &g.n_bar {
            fs.add("feedforward.csv", csv::matrix(&t.names, n_bar));
        }
    }
    fs.add("closed_loop_eigenvalues.csv", csv::eigenvalues(r.eigenvalues));
    fs.add("p.csv", csv::matrix(&plant.states, r.p));
    fs.add(
        "stationary_covariance.csv",
        csv::matrix(&plant.states, r.stationary_covariance),
    );
    for (name, columns, m) in &r.extra_matrices {
        fs.add(*name, csv::matrix(columns, m));
    }
    fs.add("trajectory.csv", csv::trajectory(&plant.states, &plant.inputs, tr));
    if output.plot {
        let meta = svg::PlantMeta::from(plant);
        fs.add(
            "trajectory.svg",
            svg::trajectory_figure(&meta, &[(r.label.as_str(), tr)], None, output.plot_size),
        );
        fs.add(
            "eigenvalues.svg",
            svg::eigenvalue_map(
                &[(r.label.as_str(), r.eigenvalues)],
                r.contraction_radius,
                output.plot_size,
            ),
        );
        if let Some(figure) = nyquist(r, output) {
            fs.add("nyquist.svg", figure);
        }
    }
    let mut summary = json::value(&ControllerSummary {
        envelope: Envelope::new(r.command),
        sign_convention: SIGN_CONVENTION,
        plant: PlantReport::new(plant),
        gain: r.k,
        closed_loop_eigenvalues: Eigenvalue::all(r.eigenvalues),
        trajectory: TrajectoryReport {
            steps: output.steps,
            sample_time: plant.sample_time,
            x0: &plant.x0[0],
        },
        margins: &r.margins,
        tracking: plant
            .tracking
            .as_ref()
            .zip(gains.as_ref())
            .map(|(t, g)| TrackingReport::new(t, g)),
        controller: &r.summary,
    });
    fs.add_marker(&mut summary);
    Ok((fs, summary))
}

/// nyquist.svg: every input loop's Nyquist curve with its disk margin's exclusion disk;
/// None when the margins were not computed (an unstable loop, a numerical failure).
fn nyquist(r: &ControllerResult, output: &Output) -> Option<String> {
    let plant = r.plant;
    if r.margins.status != "computed" {
        return None;
    }
    let curves = crate::margins::nyquist(&plant.a, &plant.b, r.k, plant.sample_time, &plant.inputs).ok()?;
    let loops: Vec<svg::NyquistLoop> = curves
        .iter()
        .zip(&r.margins.loops)
        .map(|(c, m)| svg::NyquistLoop {
            input: &c.input,
            points: &c.points,
            disk: crate::margins::exclusion_disk(m.disk.alpha),
            alpha: m.disk.alpha,
        })
        .collect();
    Some(svg::nyquist_figure(&loops, output.plot_size))
}

/// Writes a controller's files, with its trajectory `tr`, to `--out` or
/// `out/<plant>/<folder>/`, and returns the folder and summary.json.
pub fn write(r: &ControllerResult, tr: &Trajectory, output: &Output, folder: &str) -> Result<(PathBuf, Value)> {
    let (fs, summary) = files(r, tr, output)?;
    let dir = output.dir_or_default(r.plant, folder);
    commit(output, &[(dir.clone(), &fs)])?;
    Ok((dir, summary))
}

/// Commits result folders ([`export::commit_with`]). When another ngdctl is writing one of
/// them it waits, saying so once on stderr, or with `--no-wait` fails at once (exit code 8).
pub fn commit(output: &Output, sets: &[(PathBuf, &FileSet)]) -> Result<Vec<PathBuf>> {
    let notice = |dir: &Path| {
        eprintln!(
            "ngdctl: waiting for {} (another ngdctl is writing it)",
            crate::error::printable(&dir.display().to_string())
        )
    };
    let wait = if output.no_wait {
        Wait::Fail
    } else {
        Wait::Block(&notice)
    };
    export::commit_with(sets, wait)
}

/// Prints either the human text (built lazily) or the JSON summary, unless --quiet. A closed
/// pipe (`ngdctl design | head`) is not an error.
pub fn print(output: &Output, summary: &Value, text: impl FnOnce() -> String) -> Result<()> {
    if output.quiet {
        return Ok(());
    }
    let out = match output.format {
        Format::Json => json::to_string(summary),
        Format::Text => text(),
    };
    super::write_stdout(out.as_bytes())
}

/// A matrix as an aligned text table with row and column labels.
pub fn matrix_table(rows: &[String], cols: &[String], m: &DMatrix<f64>) -> String {
    let cells: Vec<Vec<String>> = m
        .row_iter()
        .map(|r| r.iter().map(|x| format!("{:.6}", x)).collect())
        .collect();
    let lw = rows.iter().map(|s| s.len()).max().unwrap_or(0);
    let cw = cols
        .iter()
        .map(|s| s.chars().count())
        .chain(cells.iter().flatten().map(|s| s.len()))
        .max()
        .unwrap_or(0);
    let mut out = format!("  {:lw$}", "");
    for c in cols {
        out += &format!("  {c:>cw$}");
    }
    out.push('\n');
    for (r, row) in rows.iter().zip(&cells) {
        out += &format!("  {r:lw$}");
        for c in row {
            out += &format!("  {c:>cw$}");
        }
        out.push('\n');
    }
    out
}

/// A unit after a number, ` V`, or nothing for a quantity without a unit.
pub fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Eigenvalues as a comma-separated list, real ones without an imaginary part.
pub fn eigen_list(eigs: &[Complex<f64>]) -> String {
    eigs.iter()
        .map(|z| crate::plant::format_complex(*z))
        .collect::<Vec<_>>()
        .join(", ")
}
