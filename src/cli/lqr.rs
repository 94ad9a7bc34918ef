//! `ngdctl lqr`: discrete LQR gains from the DARE ([`crate::riccati::dlqr`]), one folder per
//! `--lqr` spec, written in the same files and formats as `design`, plus q.csv, r.csv and
//! n.csv (and the full Q, R, N in summary.json) when the weights are more than s·I and
//! diagonal matrices.

use super::lqr_results::{self as results, RiccatiArg};
use super::options::{self, Output};
use super::outputs;
use super::Common;
use crate::error::Result;
use crate::plant::Plant;
use crate::riccati::Method;
use crate::weights::WeightSpec;
use clap::Args;
use serde_json::Value;

#[derive(Debug, Args)]
pub struct LqrArgs {
    #[command(flatten)]
    pub common: Common,
    /// LQR weights, one controller per value: Q=I,R=1 · Q=0.001I,R=100 · Q=5000*I ·
    /// Q=diag(1,1,10,10),R=0.1 · Q=[[9,6],[6,4]],R=0,N=[[0.1],[0]] · Q=@q.csv,R=@r.toml ·
    /// NAME (the plant file's [lqr.NAME] table). A missing Q or R is I, a missing N zero;
    /// cost Σ xᵀQx + 2xᵀNu + uᵀRu with [[Q, N], [Nᵀ, R]] ⪰ 0 (R may be singular).
    #[arg(long = "lqr", value_name = "SPEC", required = true, allow_negative_numbers = true)]
    pub lqr: Vec<String>,
    #[command(flatten)]
    pub riccati: RiccatiArg,
    #[command(flatten)]
    pub track: super::track_args::TrackArgs,
}

/// `lqr`'s arguments, checked: the plant first (a missing plant file is exit 3 even when a
/// spec's @FILE is missing too), then the weight specs, the DARE method and the output
/// settings.
struct LqrRun {
    plant: Plant,
    specs: Vec<WeightSpec>,
    method: Method,
    output: Output,
}

impl LqrRun {
    fn from_args(args: LqrArgs) -> Result<Self> {
        let (plant, output) = options::load(args.common, None, Some(&args.track))?;
        let specs = results::parse_specs(&args.lqr)?;
        Ok(LqrRun {
            plant,
            specs,
            method: args.riccati.method(),
            output,
        })
    }
}

pub fn run(args: LqrArgs) -> Result<()> {
    let LqrRun {
        plant,
        specs,
        method,
        output,
    } = LqrRun::from_args(args)?;
    // Everything is solved before anything is written.
    let controllers = specs
        .iter()
        .map(|s| results::solve(&plant, s, method))
        .collect::<Result<Vec<_>>>()?;
    let several = controllers.len() > 1;
    let mut staged = Vec::new();
    for c in &controllers {
        let dir = match (&output.dir, several) {
            (Some(out), false) => out.clone(),
            (Some(out), true) => out.join(results::folder_name(&c.spec)),
            (None, _) => options::default_dir(&plant, &results::folder_name(&c.spec)),
        };
        let result = results::controller_result(&plant, c);
        let tr = crate::sim::from_x0(&plant, &c.design.solution.k, output.steps);
        let (fs, summary) = outputs::files(&result, &tr, &output)?;
        staged.push((dir, fs, summary, result.margins));
    }
    outputs::commit(
        &output,
        &staged.iter().map(|(d, fs, ..)| (d.clone(), fs)).collect::<Vec<_>>(),
    )?;
    let summaries: Vec<Value> = staged.iter().map(|(_, _, s, _)| s.clone()).collect();
    let doc = if several {
        Value::Array(summaries.clone())
    } else {
        summaries[0].clone()
    };
    outputs::print(&output, &doc, || {
        controllers
            .iter()
            .zip(&staged)
            .map(|(c, (dir, _, _, margins))| results::text(&plant, c, margins, dir))
            .collect::<Vec<_>>()
            .join("\n")
    })?;
    Ok(())
}
