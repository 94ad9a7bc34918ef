//! `ngdctl design`: synthesise, certify, simulate and write one NGD design.

use super::ngd_results::{self as results, FormulationArg, ObjectiveArg, ObjectiveName, SolverArg};
use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::Result;
use crate::ngd::{self, NgdParams};
use crate::plant::Plant;
use crate::report::ControllerReport;
use crate::report::MinLambdaReport;
use clap::Args;

#[derive(Debug, Args)]
pub struct DesignArgs {
    #[command(flatten)]
    pub common: Common,
    /// Step size α > 0 of the natural gradient update.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: f64,
    /// Contraction rate 0 < λ < 1 (Theorem 1 then guarantees ρ(A+BK) ≤ √λ), or `min`:
    /// bisection on λ to 1e-6. With limits (--u-max, --x-max, or the plant file's) `min` is
    /// the smallest λ under the limits and names the binding limit; without them every λ in
    /// (0, 1) is feasible for a controllable plant, and `min` is only the smallest λ
    /// certified numerically (the infimum is 0; add --u-max or input_limits for a real
    /// minimum). [default: 0.99]
    #[arg(long, value_parser = parse_lambda, allow_negative_numbers = true)]
    pub lambda: Option<Lambda>,
    /// Print Clarabel's iteration log (on stderr).
    #[arg(long)]
    pub verbose_solver: bool,
    /// The conic program solved: `full` is Theorem 1 as printed (Y, Σ, M, F); `reduced`
    /// eliminates Σ and M (same admissible gains, about 2.5x faster, a different point).
    /// The reduced formulation's gain barely moves with α: on the bundled plant, over α = 0.005 to 0.05, ‖K(α) − K(0.018)‖/‖K(0.018)‖ stays below 7.4 % (the full formulation's reaches 52 %).
    /// Only for --objective feasible (an objective program is always solved in the reduced
    /// form). [default: full]
    #[arg(long, value_enum)]
    pub formulation: Option<FormulationArg>,
    #[command(flatten)]
    pub solver: SolverArg,
    #[command(flatten)]
    pub objective: ObjectiveArg,
    /// Weights of `--objective cost`: E[x'Qx + 2x'Nu + u'Ru], same syntax as --lqr
    /// (full matrices, @FILE, a plant file's NAME) [default: Q=I,R=I].
    #[arg(long, value_name = "SPEC", allow_negative_numbers = true)]
    pub cost: Option<String>,
    #[command(flatten)]
    pub limits: super::limit_args::LimitArgs,
    #[command(flatten)]
    pub track: super::track_args::TrackArgs,
}

/// `--lambda`: a value or `min`.
#[derive(Debug, Clone, Copy)]
pub enum Lambda {
    Value(f64),
    Min,
}

fn parse_lambda(s: &str) -> std::result::Result<Lambda, String> {
    if s.eq_ignore_ascii_case("min") {
        return Ok(Lambda::Min);
    }
    s.parse()
        .map(Lambda::Value)
        .map_err(|_| format!("expected a number in (0, 1) or `min`, found {s:?}"))
}

/// What `design` computes: a design at a given λ, or the smallest λ (`--lambda min`).
#[derive(Debug, Clone, Copy)]
enum Target {
    /// One design at (α, λ).
    At(NgdParams),
    /// Bisection on λ at this α ([`ngd::min_lambda`]).
    MinLambda { alpha: f64 },
    /// `--objective fastest` without a finite limit: there is no smallest λ (the infimum 0
    /// is not attained, docs/theory.md (d)), so nothing is designed.
    NoFastest,
}

/// What `--objective fastest` reports without limits.
pub const NO_FASTEST: &str = "objective fastest: no finite answer. Without input or state limits every lambda in (0, 1) is feasible for a controllable plant (docs/theory.md (d)): the infimum is 0 and no design attains it, so nothing was designed or written. Add --u-max, --x-max or the plant file's limits for a real minimum (--lambda min reports where the numerics stop instead).";

/// `design`'s arguments, checked: the plant with its limits, what to solve and how, and
/// where the results go.
struct DesignRun {
    plant: Plant,
    target: Target,
    /// `--objective fastest` (reported as that objective).
    fastest: bool,
    opts: ngd::DesignOptions,
    output: Output,
}

impl DesignRun {
    /// Checks α and λ before the plant is read, then loads it.
    fn from_args(args: DesignArgs) -> Result<Self> {
        let lambda = match args.lambda {
            Some(Lambda::Value(l)) => l,
            Some(Lambda::Min) | None => ngd::DEFAULT_LAMBDA,
        };
        let params = results::params(args.alpha, lambda)?;
        let name = args.objective.name;
        let fastest = name == ObjectiveName::Fastest;
        if let (Some(Lambda::Min), ObjectiveName::Cost | ObjectiveName::Effort) = (args.lambda, name) {
            return Err(crate::error::Error::Usage(format!(
                "--lambda min asks for the fastest design, which is --objective fastest, not {}",
                name.as_str()
            )));
        }
        if fastest && matches!(args.lambda, Some(Lambda::Value(_))) {
            return Err(crate::error::Error::Usage(
                "--objective fastest looks for the smallest λ itself: drop --lambda".into(),
            ));
        }
        if name != ObjectiveName::Feasible && !fastest && args.formulation.is_some() {
            return Err(crate::error::Error::Usage(format!(
                "--formulation: applies to --objective feasible only (the {} program is always solved in the reduced form, docs/theory.md (f))",
                name.as_str()
            )));
        }
        let (plant, output) = options::load(args.common, Some(&args.limits), Some(&args.track))?;
        let target = match (args.lambda, fastest) {
            (Some(Lambda::Min), _) => Target::MinLambda { alpha: params.alpha },
            (_, true) if plant.limits.is_active() => Target::MinLambda { alpha: params.alpha },
            (_, true) => Target::NoFastest,
            (_, false) => Target::At(params),
        };
        let objective = results::objective(name, args.cost.as_deref(), &plant)?;
        let opts = options::design_options(
            args.solver,
            Some(args.formulation.unwrap_or(FormulationArg::Full)),
            args.verbose_solver,
            output.progress,
            objective,
        );
        Ok(DesignRun {
            plant,
            target,
            fastest,
            opts,
            output,
        })
    }
}

pub fn run(args: DesignArgs) -> Result<()> {
    let DesignRun {
        plant,
        target,
        opts,
        output,
        fastest,
    } = DesignRun::from_args(args)?;
    let (d, bisection) = match target {
        Target::NoFastest => {
            let summary = serde_json::json!({
                "command": "design",
                "objective": "fastest",
                "lambda": serde_json::Value::Null,
                "answer": "none",
                "reason": NO_FASTEST,
            });
            return outputs::print(&output, &summary, || format!("{NO_FASTEST}\n"));
        }
        Target::At(params) => (ngd::design(&plant, params, &opts)?, None),
        Target::MinLambda { alpha } => {
            let m = ngd::min_lambda(&plant, alpha, &opts)?;
            (m.design.clone(), Some(m))
        }
    };
    let mut result = results::controller_result(&plant, &d);
    let report = bisection.as_ref().map(|m| MinLambdaReport::new(&plant, m));
    if let ControllerReport::Ngd(r) = &mut result.summary {
        r.lambda_min_bisection = report.clone();
        if fastest {
            r.objective = "fastest";
        }
    }
    let tr = crate::sim::from_x0(&plant, &d.k, output.steps);
    let label = results::folder_name(d.params, results::objective_name(&d));
    let (dir, summary) = outputs::write(&result, &tr, &output, &label)?;
    outputs::print(&output, &summary, || {
        let mut s = results::text(&plant, &d, &result.margins, &dir);
        if d.achieved.as_ref().is_some_and(|a| a.effort.is_some()) {
            let peaks: Vec<String> = (0..plant.m())
                .map(|i| crate::format::sig(tr.inputs.column(i).amax()))
                .collect();
            s += &format!(
                "  simulated noise-free peak |u| from x0 over {} steps: {}\n",
                output.steps,
                peaks.join(", ")
            );
        }
        if let Some(r) = &report {
            s += &r.meaning;
            s.push('\n');
        }
        if opts.formulation == ngd::Formulation::Full && plant.n() >= results::REDUCED_HINT_N {
            // Measured in docs/benchmarks.md: Clarabel 4–5× at n = 16–32; ngd-ipm 1.45× at
            // n = 32 and 2.5× at n = 64. The same admissible gains either way.
            let speed = match opts.solver {
                ngd::SolverChoice::Clarabel => "about 4x faster at this size",
                ngd::SolverChoice::Ipm => "about 1.5-2.5x faster with ngd-ipm (n = 32-64)",
            };
            s += &format!("hint: --formulation reduced solves the same Theorem 1 feasible set {speed} (it returns a different point of it; docs/solver.md). {}\n", ngd::sdp::REDUCED_ALPHA_NOTE);
        }
        s
    })?;
    Ok(())
}
