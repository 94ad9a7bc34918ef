//! `ngdctl plant check`: validate a plant file and report its structure (dimensions,
//! open-loop eigenvalues, controllability, noise); `ngdctl plant new`: write a commented
//! template plant file that validates as written.

use super::{write_stdout, Format};
use crate::controllability::{Analysis, ModeClass, SpectrumRange};
use crate::error::{Error, Result};
use crate::export::{json, FileSet};
use crate::format;
use crate::linalg::{self, PbhMode};
use crate::plant::{self, Plant, MAX_DIM};
use crate::report::{Envelope, PlantCheckReport, PlantNewReport, TimeDomain};
use clap::{Args, Subcommand, ValueEnum};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct PlantArgs {
    #[command(subcommand)]
    pub command: PlantCommand,
}

#[derive(Debug, Subcommand)]
pub enum PlantCommand {
    /// Validate a plant file and print its dimensions, open-loop eigenvalues,
    /// controllability (rank and condition of [B, AB, …], PBH per mode) and noise summary.
    #[command(
        after_help = "Examples:\n  ngdctl plant check plants/qube_servo2.toml\n  ngdctl plant check plants/qube_servo2_continuous.toml --format json\n  ngdctl plant check            # the bundled QUBE-Servo 2 model\n\nExit code 0: valid; 3: the file is rejected (FILE: FIELD: PROBLEM on stderr); 4: not stabilizable."
    )]
    Check(CheckArgs),
    /// Write a commented template plant file (placeholder matrices that validate) to edit.
    #[command(
        after_help = "Examples:\n  ngdctl plant new my_pendulum --states 4 --inputs 1\n  ngdctl plant new motor --states 2 --time continuous --sample-time 0.001 --out plants/motor.toml\n  ngdctl plant new my_pendulum --force          # overwrite my_pendulum.toml\n\nThe file is written atomically (temporary file, then rename) and never over an existing\nfile unless --force is given (exit code 8 otherwise)."
    )]
    New(NewArgs),
}

/// `--format` and `--quiet` of the `plant` commands.
#[derive(Debug, Args)]
pub struct Report {
    /// Print nothing on stdout (errors still go to stderr).
    #[arg(long, short)]
    pub quiet: bool,
    /// What to print on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

impl Report {
    /// Prints the text (built lazily) or the JSON document, unless --quiet.
    fn print(&self, doc: &impl serde::Serialize, text: impl FnOnce() -> String) -> Result<()> {
        match (self.quiet, self.format) {
            (true, _) => Ok(()),
            (false, Format::Json) => write_stdout(json::document(doc).as_bytes()),
            (false, Format::Text) => write_stdout(text().as_bytes()),
        }
    }
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Plant file (TOML). Default: the bundled QUBE-Servo 2 model.
    pub plant: Option<PathBuf>,
    #[command(flatten)]
    pub report: Report,
}

/// `--time` of `plant new`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeArg {
    /// x[k+1] = A x[k] + B u[k] + w[k], W the noise covariance per step.
    Discrete,
    /// dx/dt = A x + B u + w(t), W the noise intensity per second; discretised by ZOH.
    Continuous,
}

#[derive(Debug, Args)]
pub struct NewArgs {
    /// Plant name (the file's `name`: 1–64 characters from A-Z a-z 0-9 . _ -).
    pub name: String,
    /// Number of states n.
    #[arg(long, default_value_t = 2, value_name = "N", value_parser = parse_dim)]
    pub states: usize,
    /// Number of inputs m.
    #[arg(long, default_value_t = 1, value_name = "M", value_parser = parse_dim)]
    pub inputs: usize,
    /// Whether the file gives discrete- or continuous-time matrices.
    #[arg(long, value_enum, default_value_t = TimeArg::Discrete)]
    pub time: TimeArg,
    /// Sample time Ts in seconds.
    #[arg(long, default_value_t = 0.01, value_name = "TS", allow_negative_numbers = true)]
    pub sample_time: f64,
    /// File to write. Default: NAME.toml in the working directory.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Overwrite FILE if it exists.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub report: Report,
}

fn parse_dim(s: &str) -> std::result::Result<usize, String> {
    match s.parse::<usize>() {
        Ok(v) if (1..=MAX_DIM).contains(&v) => Ok(v),
        _ => Err(format!("expected an integer from 1 to {MAX_DIM}, found {s:?}")),
    }
}

pub fn run(args: PlantArgs) -> Result<()> {
    match args.command {
        PlantCommand::Check(a) => check(a),
        PlantCommand::New(a) => new(a),
    }
}

// ---------------------------------------------------------------------------------------
// plant check

fn check(args: CheckArgs) -> Result<()> {
    let plant = plant::load(args.plant.as_deref())?;
    let analysis = Analysis::of(&plant)?;
    let report = PlantCheckReport::new(&plant, &analysis);
    args.report.print(&report, || check_text(&plant, &analysis))
}

fn with_units(names: &[String], units: &[String]) -> String {
    names
        .iter()
        .zip(units)
        .map(|(n, u)| if u.is_empty() { n.clone() } else { format!("{n} [{u}]") })
        .collect::<Vec<_>>()
        .join(", ")
}

/// `plant check`'s report: the plant's structure, its open-loop modes, controllability,
/// noise, limits and warnings.
fn check_text(p: &Plant, r: &Analysis) -> String {
    let mut s = structure_text(p);
    s += &modes_text(p, r);
    s += &controllability_text(p, r);
    s += &noise_text(p, r);
    if let Some(l) = super::limit_args::describe(p) {
        s += &l;
        s.push('\n');
    }
    if r.warnings.is_empty() {
        s += "warnings: none\n";
    } else {
        s += "warnings:\n";
        for w in &r.warnings {
            s += &format!("  {w}\n");
        }
    }
    s
}

/// Name, origin and description; time domain and sample time; states and inputs.
fn structure_text(p: &Plant) -> String {
    let (n, m) = (p.n(), p.m());
    let mut s = format!("plant {} ({}): valid\n", p.name, p.origin);
    if let Some(d) = &p.description {
        s += &format!("  {d}\n");
    }
    match &p.discretisation {
        None => s += &format!("  discrete time, Ts = {} s\n", p.sample_time),
        Some(d) => {
            s += &format!(
                "  continuous time, discretised by zero-order hold at Ts = {} s (noise: Van Loan{})\n",
                p.sample_time,
                if d.noise_doublings > 0 {
                    format!(" over Ts/2^{}, then {} doublings", d.noise_doublings, d.noise_doublings)
                } else {
                    String::new()
                }
            );
        }
    }
    s += &format!(
        "  n = {}: {}\n",
        count(n, "state"),
        with_units(&p.states, &p.state_units)
    );
    s += &format!(
        "  m = {}: {}\n",
        count(m, "input"),
        with_units(&p.inputs, &p.input_units)
    );
    s
}

/// `1 state`, `4 states`.
fn count(k: usize, noun: &str) -> String {
    format!("{k} {noun}{}", if k == 1 { "" } else { "s" })
}

/// The open-loop eigenvalues with |z|, class and PBH margin, the continuous-time ones, and
/// the counts by class.
fn modes_text(p: &Plant, r: &Analysis) -> String {
    let what = if p.discretisation.is_some() {
        "Ad = e^(A Ts)"
    } else {
        "A"
    };
    let mut s = format!("open-loop eigenvalues of {what} (PBH margin: sigma_min([A - zI, B]) / max(1, ||[A B]||), uncontrollable at <= {:.0e}):\n", linalg::PBH_TOL);
    let cw = r
        .eigenvalues
        .iter()
        .map(|z| plant::format_complex(*z).len())
        .max()
        .unwrap_or(0)
        .max(10);
    s += &format!(
        "  {:<cw$}  {:>10}  {:<8}  {:>10}\n",
        "eigenvalue", "|z|", "class", "PBH margin"
    );
    for mode in &r.controllability.modes {
        let z = mode.eigenvalue;
        s += &format!(
            "  {:<cw$}  {:>10.6}  {:<8}  {:>10.2e}\n",
            plant::format_complex(z),
            z.norm(),
            ModeClass::of(z).name(),
            mode.relative_sigma_min
        );
    }
    if let Some(e) = &r.continuous_eigenvalues {
        s += &format!(
            "  continuous-time eigenvalues s of A (1/s; z = e^(s Ts)): {}\n",
            super::outputs::eigen_list(e)
        );
    }
    s += &format!(
        "  spectral radius {:.6}: {} unstable, {} marginal, {} stable\n",
        r.spectral_radius(),
        r.count(ModeClass::Unstable),
        r.count(ModeClass::Marginal),
        r.count(ModeClass::Stable)
    );
    s
}

/// The controllability matrix's rank and condition, PBH on the modes that need control, and
/// the verdict.
fn controllability_text(p: &Plant, r: &Analysis) -> String {
    let c = &r.controllability;
    let n = p.n();
    let mut s = String::from("controllability:\n");
    match (&c.singular_values, c.rank) {
        (Some(sv), Some(rank)) => {
            s += &format!(
                "  [B, AB, ..., A^{}B]: rank {rank} of {n}, condition number {} (singular values {} ... {})\n",
                n - 1,
                format::sci(c.condition.unwrap_or(f64::INFINITY)),
                format::sci(sv[0]),
                format::sci(sv[(n - 1).min(sv.len() - 1)])
            );
        }
        _ => s += &format!("  [B, AB, ..., A^{}B]: overflows double precision\n", n - 1),
    }
    let needed: Vec<&PbhMode> = c
        .modes
        .iter()
        .filter(|m| ModeClass::of(m.eigenvalue) != ModeClass::Stable)
        .collect();
    match needed.iter().map(|m| m.relative_sigma_min).reduce(f64::min) {
        Some(worst) => {
            s += &format!("  PBH, unstable and marginal modes: all controllable (smallest margin {worst:.2e})\n")
        }
        None => s += "  PBH: no unstable or marginal mode\n",
    }
    s += if c.uncontrollable.is_empty() {
        "  controllable (every mode passes PBH), hence stabilizable\n"
    } else {
        "  stabilizable, not controllable (see warnings)\n"
    };
    s
}

/// The noise covariance's spectrum (and the continuous-time intensity's).
fn noise_text(p: &Plant, r: &Analysis) -> String {
    let (lo, hi, k) = (r.noise.min, r.noise.max, r.noise.condition);
    let mut s = format!(
        "noise covariance W{}: eigenvalues in [{}, {}], condition number {}\n",
        if p.discretisation.is_some() {
            " = Wd (per step)"
        } else {
            ""
        },
        format::sci(lo),
        format::sci(hi),
        format::sci(k)
    );
    if let Some(SpectrumRange { min: lo, max: hi, .. }) = r.intensity {
        s += &format!(
            "noise intensity Wc (per second): eigenvalues in [{}, {}]\n",
            format::sci(lo),
            format::sci(hi)
        );
    }
    s
}

// ---------------------------------------------------------------------------------------
// plant new

fn toml_matrix(m: &DMatrix<f64>) -> String {
    let mut s = String::from("[\n");
    for row in m.row_iter() {
        s += &format!(
            "  [{}],\n",
            row.iter().map(|&x| format::toml(x)).collect::<Vec<_>>().join(", ")
        );
    }
    s.push(']');
    s
}

fn toml_strings(v: &[String]) -> String {
    format!(
        "[{}]",
        v.iter().map(|s| format!("{s:?}")).collect::<Vec<_>>().join(", ")
    )
}

/// The placeholder model of a template: a chain of n integrators ẋᵢ = xᵢ₊₁, ẋₙ = u₁, with
/// input j > 1 entering state n − j (cyclically). Continuous time: (A, B) = (shift, E);
/// discrete time: its Euler discretisation (I + Ts·shift, Ts·E). Controllable from u₁.
pub fn placeholder(n: usize, m: usize, time: TimeArg, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let shift = DMatrix::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
    let e = DMatrix::from_fn(n, m, |i, j| if i == (n - 1 + n * m - j) % n { 1.0 } else { 0.0 });
    match time {
        TimeArg::Continuous => (shift, e),
        TimeArg::Discrete => (DMatrix::identity(n, n) + shift * ts, e * ts),
    }
}

/// Placeholder noise: 1e-4·I per step (discrete) or 0.01·I per second (continuous).
pub const TEMPLATE_W: [f64; 2] = [1e-4, 1e-2];

/// The commented template file.
pub fn template(name: &str, n: usize, m: usize, time: TimeArg, ts: f64) -> String {
    let (a, b) = placeholder(n, m, time, ts);
    let states: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
    let inputs: Vec<String> = (1..=m).map(|i| format!("u{i}")).collect();
    let empty = |k: usize| vec![String::new(); k];
    let (model, time_s, a_doc, b_doc, w_doc, w) = match time {
        TimeArg::Discrete => (
            "x[k+1] = A x[k] + B u[k] + w[k],  w[k] ~ N(0, W),  sampled every sample_time seconds",
            "discrete",
            "State matrix A (n x n), one row per line.",
            "Input matrix B (n x m).",
            "Process-noise covariance W per step (n x n, symmetric positive definite), or a\n# number s meaning s*I. In state units squared.",
            TEMPLATE_W[0],
        ),
        TimeArg::Continuous => (
            "dx/dt = A x + B u + w(t),  E[w(t) w(s)'] = W delta(t - s); ngdctl discretises it\n# by zero-order hold at sample_time (A -> e^(A Ts), W -> Van Loan's integral)",
            "continuous",
            "Continuous-time state matrix A (n x n, 1/s), one row per line.",
            "Continuous-time input matrix B (n x m).",
            "Noise intensity W per second (n x n, symmetric positive semidefinite), or a number\n# s meaning s*I. In state units squared per second; the discretised covariance must be\n# positive definite (the noise must reach every state).",
            TEMPLATE_W[1],
        ),
    };
    format!(
        "# ngdctl plant file (format: docs/plant-format.md), written by `ngdctl plant new`.\n\
         # Model: {model}.\n\
         #\n\
         # The matrices are PLACEHOLDERS, a chain of {n} integrators driven by u1: replace A, B\n\
         # and W with your model, then run `ngdctl plant check <this file>`.\n\
         \n\
         # Short name, 1-64 characters from A-Z a-z 0-9 . _ - ; names the output folder out/<name>/.\n\
         name = {name:?}\n\
         # Free text, copied to summary.json.\n\
         description = \"template from ngdctl plant new: replace the placeholder model\"\n\
         # \"discrete\" or \"continuous\" (default \"discrete\").\n\
         time = {time_s:?}\n\
         # Sample time Ts in seconds.\n\
         sample_time = {ts}\n\
         \n\
         # State and input names (CSV headers; unique, non-empty) and their units.\n\
         states = {states}\n\
         state_units = {state_units}\n\
         inputs = {inputs}\n\
         input_units = {input_units}\n\
         \n\
         # {a_doc}\n\
         A = {a}\n\
         \n\
         # {b_doc}\n\
         B = {b}\n\
         \n\
         # {w_doc}\n\
         W = {w}\n\
         \n\
         # Initial state of the noise-free trajectories (default: 0.1 in every state).\n\
         x0 = [{x0}]\n",
        ts = format::toml(ts),
        states = toml_strings(&states),
        state_units = toml_strings(&empty(n)),
        inputs = toml_strings(&inputs),
        input_units = toml_strings(&empty(m)),
        a = toml_matrix(&a),
        b = toml_matrix(&b),
        w = format::toml(w),
        x0 = vec![format::toml(plant::DEFAULT_X0); n].join(", "),
    )
}

/// `plant new`'s arguments, checked: the template text, validated as any plant file, the
/// plant it describes, and where it goes.
struct NewRun {
    path: PathBuf,
    text: String,
    plant: Plant,
    force: bool,
    report: Report,
}

impl NewRun {
    /// Checks --sample-time, writes the template in memory and validates it. The template goes
    /// through the same validation as any plant file, so a bad NAME or --sample-time is
    /// refused with the plant-file rule, as a usage error.
    fn from_args(args: NewArgs) -> Result<Self> {
        let ts = args.sample_time;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::Usage(format!(
                "--sample-time: must be a finite number of seconds > 0, got {ts}"
            )));
        }
        let path = args.out.unwrap_or_else(|| PathBuf::from(format!("{}.toml", args.name)));
        let text = template(&args.name, args.states, args.inputs, args.time, ts);
        let origin = path.display().to_string();
        let plant = plant::parse(&text, &origin)
            .and_then(|s| plant::validate(s, &origin))
            .map_err(|e| match e {
                Error::Plant { field, problem, .. } if field == "name" => Error::Usage(format!("NAME: {problem}")),
                e => Error::Usage(format!("--sample-time {ts}: the template does not validate: {e}")),
            })?;
        Ok(NewRun {
            path,
            text,
            plant,
            force: args.force,
            report: args.report,
        })
    }
}

fn new(args: NewArgs) -> Result<()> {
    let run = NewRun::from_args(args)?;
    let (path, plant) = (&run.path, &run.plant);
    if path.exists() && !run.force {
        return Err(Error::output(path, "exists; pass --force to overwrite it"));
    }
    write_file(path, &run.text)?;
    let origin = path.display().to_string();
    let report = PlantNewReport {
        envelope: Envelope::new("plant new"),
        file: &origin,
        name: &plant.name,
        time: TimeDomain::of(plant),
        n: plant.n(),
        m: plant.m(),
        sample_time: plant.sample_time,
    };
    run.report.print(&report, || {
        format!(
            "wrote {origin}: a {}-time template with {} and {} (placeholder matrices); edit A, B and W, then run: ngdctl plant check {origin}\n",
            match report.time {
                TimeDomain::Continuous => "continuous",
                TimeDomain::Discrete => "discrete",
            },
            count(plant.n(), "state"),
            count(plant.m(), "input"),
        )
    })
}

/// Writes one file atomically: a temporary file beside it, renamed into place.
fn write_file(path: &Path, text: &str) -> Result<()> {
    let name = path.file_name().ok_or_else(|| Error::output(path, "not a file name"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut fs = FileSet::new();
    fs.add(name.to_string_lossy(), text);
    fs.commit(&dir).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c2d::Discretisation;

    fn template_plant(
        name: &str,
        n: usize,
        m: usize,
        time: TimeArg,
        ts: f64,
    ) -> Result<(Plant, Option<Discretisation>)> {
        let p = plant::validate(plant::parse(&template(name, n, m, time, ts), "template")?, "template")?;
        let d = p.discretisation.clone();
        Ok((p, d))
    }

    #[test]
    fn templates_parse_and_validate_for_every_shape_and_time() {
        for time in [TimeArg::Discrete, TimeArg::Continuous] {
            for (n, m) in [(1, 1), (2, 1), (4, 1), (3, 2), (2, 3), (6, 6), (12, 4)] {
                let (p, d) = template_plant("t", n, m, time, 0.01).unwrap_or_else(|e| panic!("{n}x{m} {time:?}: {e}"));
                assert_eq!((p.n(), p.m()), (n, m));
                assert!(p.warnings.is_empty(), "{:?}", p.warnings);
                assert_eq!(d.is_some(), time == TimeArg::Continuous);
                // Controllable from u1 alone: every mode passes PBH, and C has full numerical
                // rank while its conditioning (about Ts^-(n-1)) allows it.
                let c = crate::controllability::Controllability::of(&p.a, &p.b).unwrap();
                assert!(c.uncontrollable.is_empty(), "{n}x{m} {time:?}");
                if n <= 6 {
                    assert_eq!(c.rank, Some(n), "{n}x{m} {time:?}");
                }
            }
        }
    }

    #[test]
    fn template_is_commented_and_round_trips_numbers() {
        let t = template("motor", 2, 1, TimeArg::Discrete, 0.001);
        assert!(
            t.contains("name = \"motor\"") && t.contains("time = \"discrete\"") && t.contains("sample_time = 0.001")
        );
        assert!(t.contains("A = [\n  [1.0, 0.001],\n  [0.0, 1.0],\n]"), "{t}");
        assert!(t.lines().filter(|l| l.starts_with('#')).count() >= 10);
        let c = template("motor", 2, 1, TimeArg::Continuous, 0.001);
        assert!(
            c.contains("A = [\n  [0.0, 1.0],\n  [0.0, 0.0],\n]") && c.contains("W = 0.01"),
            "{c}"
        );
    }
}
