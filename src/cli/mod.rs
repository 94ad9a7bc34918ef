//! The command line: clap definitions, turning arguments into validated options once
//! ([`options`]), printing, and mapping errors to the documented exit codes ([`crate::Error::exit_code`]).

mod certify;
mod compare;
mod completions;
mod controller;
mod controller_results;
mod design;
mod kalman;
mod limit_args;
mod lqr;
mod lqr_results;
mod ngd_results;
mod options;
mod outputs;
mod plant;
mod robust;
mod sweep;
mod track_args;

use crate::error::{Error, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Natural gradient descent control design: certified state-feedback gains from the SDP
/// of Theorem 1, with an LQR baseline. Policy sign: u = K x (MATLAB's and
/// python-control's dlqr use u = −K x).
#[derive(Debug, Parser)]
#[command(
    name = "ngdctl",
    version,
    about,
    long_about = None,
    propagate_version = true,
    // Help and usage errors are styled only when the stream is a terminal, and never when
    // NO_COLOR is set (clap's auto detection). Nothing else ngdctl prints is coloured.
    color = clap::ColorChoice::Auto,
    after_help = "Examples:\n  ngdctl design --alpha 0.018\n  ngdctl compare --noise --seed 1\n  ngdctl plant check my_plant.toml\n  ngdctl plant new my_plant --states 4 --inputs 1\n  ngdctl completions bash > ~/.local/share/bash-completion/completions/ngdctl\n  ngdctl man > ngdctl.1\n\nResults go to stdout (--format json: one JSON document), errors to stderr as one line.\nExit codes: 0 ok, 1 numerical failure, 2 usage, 3 plant file, 4 not stabilizable (kalman: not detectable), 5 infeasible,\n6 solver failed, 7 certificate failed, 8 output, 9 not NGD-representable, 10 partial sweep failure."
)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands of ngdctl.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Synthesise and certify an NGD gain (Theorem 1) and write it with its trajectory.
    #[command(
        after_help = "Examples:\n  ngdctl design --alpha 0.018\n  ngdctl design --alpha 0.018 --u-max 10 --lambda min\n  ngdctl design plants/qube_servo2.toml --alpha 0.018 --lambda 0.99 --out results/\n  ngdctl design --alpha 0.02 --format json --quiet\n  ngdctl design --alpha 0.018 --track theta        # integral action on the arm angle\n  ngdctl design --alpha 0.018 --feedforward theta  # the N-bar reference feedforward\n  ngdctl design plants/qube_servo2_uncertain.toml --alpha 0.018 --robust"
    )]
    Design(design::DesignArgs),
    /// Discrete LQR gains from the Riccati equation (doubling + Newton), one folder per --lqr spec.
    #[command(
        after_help = "Examples:\n  ngdctl lqr --lqr Q=I,R=1\n  ngdctl lqr plants/qube_servo2.toml --lqr Q=0.001I,R=100 --lqr Q=5000*I,R=0.001 --out results/\n  ngdctl lqr --lqr Q=diag(1,1,10,10),R=0.1 --riccati plain --format json\n  ngdctl lqr --track theta --lqr Q=I,R=1,Qi=100\n\nSign: u = K x with K = -(R + B'PB)^-1 B'PA; MATLAB's and python-control's dlqr return -K."
    )]
    Lqr(lqr::LqrArgs),
    /// The steady-state Kalman filter of the plant's measured outputs (C, V): gains, error covariances, poles.
    #[command(
        after_help = "Examples:\n  ngdctl kalman\n  ngdctl kalman plants/qube_servo2.toml --out results/kalman --format json\n\nThe plant file needs C and V (docs/plant-format.md). python-control's dlqe returns the predictor gain L_p; MATLAB's dlqe the current-estimator gain M = P C' (C P C' + V)^-1, L_p = A M.\nExit codes: 3 plant file without C or with a bad C, D, V; 4 (A, C) not detectable."
    )]
    Kalman(kalman::KalmanArgs),
    /// The whole controller (Kalman estimator + integrators or reference feedforward + gain) as a realisation and C99 code, simulated with saturation and noise.
    #[command(
        after_help = "Examples:\n  ngdctl controller --alpha 0.018 --u-max 10 --reference square:theta,amplitude=30deg,period=2s --duration 4\n  ngdctl controller --lqr Q=I,R=1 --estimator predictor --no-noise --plot\n  ngdctl controller --alpha 0.018 --track theta --reference square:theta,amplitude=30deg,period=2s\n  ngdctl controller plants/qube_servo2.toml --alpha 0.018 --reference @reference.csv --seed 7\n\nWrites controller_{a,b,c,d,e}.csv, controller.json, ngdctl_controller.h/.c and closed_loop.csv. Sign: u = K x.\nExit codes: 2 bad --reference or options, 3 plant file without C or V, 4 not stabilizable or not detectable."
    )]
    Controller(controller::ControllerArgs),
    /// NGD for each alpha and LQR for each spec on one plant: folders, metrics.csv, trajectories.csv.
    #[command(
        after_help = "Examples:\n  ngdctl compare\n  ngdctl compare --lqr Q=I,R=1\n  ngdctl compare plants/qube_servo2.toml --alpha 0.01,0.02 --lqr Q=I,R=1 --lqr Q=5000I,R=0.001 --cost Q=diag(1,1,0,0),R=0.01\n  ngdctl compare --noise --seed 1 --runs 50 --steps 2000 --out results/compare\n  ngdctl compare --u-max 2          # which controllers keep |u| <= 2 V from x0\n  ngdctl compare --track theta --lqr Q=I,R=1,Qi=100\n\nDefaults: alpha in {0.01, 0.018, 0.025} and the LQR pairs (Q=0.001I,R=100), (Q=I,R=1), (Q=5000I,R=0.001), as in the paper."
    )]
    Compare(compare::CompareArgs),
    /// NGD designs over a grid of α (in parallel): ρ, Theorem 2's bound, Corollary 1's sensitivity.
    #[command(
        after_help = "Examples:\n  ngdctl sweep --alpha 0.005:0.05:50\n  ngdctl sweep plants/qube_servo2.toml --alpha-log 1e-3:1:100 --out sweep/\n  ngdctl sweep --alpha 0.01,0.018,0.025 --format json"
    )]
    Sweep(sweep::SweepArgs),
    /// NGD and LQR gains over the plant file's uncertain parameters: corners, a robust certificate, samples.
    #[command(
        after_help = "Examples:\n  ngdctl robust plants/qube_servo2_uncertain.toml\n  ngdctl robust plants/qube_servo2_uncertain.toml --alpha 0.018 --lqr Q=I,R=1 --samples 100000\n  ngdctl robust plants/qube_servo2_uncertain.toml --samples 1000000 --shard 3/8 --out shard3\n\nSample i depends on (seed, i) only: `ngdctl robust-merge` joins the shards' samples.csv."
    )]
    Robust(robust::RobustArgs),
    /// Join the samples.csv of `ngdctl robust --shard K/S` runs into the file one process writes.
    #[command(
        name = "robust-merge",
        after_help = "Examples:\n  ngdctl robust-merge shard0 shard1 shard2 --output samples.csv\n  parallel ngdctl robust plants/qube_servo2_uncertain.toml --shard {}/4 --out s{} -q ::: 0 1 2 3 && ngdctl robust-merge s0 s1 s2 s3 --output samples.csv"
    )]
    RobustMerge(robust::MergeArgs),
    /// Test whether a given gain (e.g. an LQR gain.csv) admits the NGD form of Theorem 1.
    #[command(
        after_help = "Examples:\n  ngdctl certify --gain out/qube_servo2/ngd-alpha-0.01/gain.csv --alpha 0.5\n  ngdctl certify --gain out/qube_servo2/lqr-q1i-r1/gain.csv --alpha 0.018\n  ngdctl certify --gain K_matlab.csv --gain-sign minus --alpha 0.018\n\nExit code 0: representable (the certificate is written); 9: not representable, with the reason."
    )]
    Certify(certify::CertifyArgs),
    /// Check a plant file (dimensions, eigenvalues, controllability, noise) or write a template.
    #[command(
        after_help = "Examples:\n  ngdctl plant check plants/qube_servo2.toml\n  ngdctl plant check plants/qube_servo2_continuous.toml --format json\n  ngdctl plant new my_plant --states 4 --inputs 1\n  ngdctl plant new motor --time continuous --out plants/motor.toml"
    )]
    Plant(plant::PlantArgs),
    /// Print a shell completion script.
    #[command(
        after_help = "Examples:\n  ngdctl completions bash > ~/.local/share/bash-completion/completions/ngdctl\n  ngdctl completions zsh > ~/.zfunc/_ngdctl      # with fpath+=(~/.zfunc) in ~/.zshrc\n  ngdctl completions fish > ~/.config/fish/completions/ngdctl.fish"
    )]
    Completions(completions::CompletionsArgs),
    /// Print the man page ngdctl.1 (roff), or write one page per command with --dir.
    #[command(
        after_help = "Examples:\n  ngdctl man | man -l -\n  ngdctl man > ngdctl.1\n  ngdctl man --dir /usr/local/share/man/man1"
    )]
    Man(completions::ManArgs),
}

/// Output format of stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum Format {
    /// A short human-readable table.
    #[default]
    Text,
    /// One JSON document: the content of summary.json (plant check/new: their report).
    Json,
}

/// Options shared by every command that reads a plant and writes results.
#[derive(Debug, Args)]
pub struct Common {
    /// Plant file (TOML). Default: the bundled QUBE-Servo 2 model.
    pub plant: Option<PathBuf>,
    /// Output folder. Default: out/<plant name>/<controller>/ under the working directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Number of simulation steps for trajectory.csv (t = k·Ts).
    #[arg(long, default_value_t = 500, value_name = "N")]
    pub steps: usize,
    /// Print nothing on stdout (errors still go to stderr).
    #[arg(long, short)]
    pub quiet: bool,
    /// What to print on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Also write SVG figures beside the CSVs (trajectory panels, eigenvalue map, sweep loci).
    #[arg(long)]
    pub plot: bool,
    /// Figure size in CSS pixels at 96 dpi, WIDTHxHEIGHT (default: a 3.5 in paper column,
    /// height by number of panels).
    #[arg(long, value_name = "WxH", requires = "plot")]
    pub plot_size: Option<crate::export::svg::PlotSize>,
    /// When another ngdctl is writing an output folder, fail at once (exit code 8) instead
    /// of waiting for it.
    #[arg(long)]
    pub no_wait: bool,
}

/// Largest accepted --steps (the trajectory is held in memory).
pub const MAX_STEPS: usize = 10_000_000;

/// Parses the arguments, runs the command and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    match run(cli) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("ngdctl: error: {e}");
            e.exit_code()
        }
    }
}

/// Help and version go to stdout with exit 0; a usage error becomes one line on stderr
/// (clap's message with its lines joined) and exit code 2.
fn usage_error(e: clap::Error) -> i32 {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            2
        } else {
            0
        };
    }
    let rendered = e.render().to_string();
    let msg: Vec<&str> = rendered
        .lines()
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    let msg = msg.join(" ");
    let msg = msg.strip_prefix("error: ").unwrap_or(&msg);
    eprintln!("ngdctl: error: {} (see ngdctl --help)", crate::error::printable(msg));
    2
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Design(args) => design::run(args),
        Command::Lqr(args) => lqr::run(args),
        Command::Kalman(args) => kalman::run(args),
        Command::Controller(args) => controller::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Robust(args) => robust::run(args),
        Command::RobustMerge(args) => robust::merge(args),
        Command::Certify(args) => certify::run(args),
        Command::Plant(args) => plant::run(args),
        Command::Completions(args) => completions::completions(args),
        Command::Man(args) => completions::man(args),
    }
}

/// Writes `bytes` to stdout. A closed pipe (`ngdctl … | head`) ends the output quietly;
/// any other write failure is an output error (exit code 8), never a panic.
pub(crate) fn write_stdout(bytes: &[u8]) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|_| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::output("<stdout>", e)),
        _ => Ok(()),
    }
}
