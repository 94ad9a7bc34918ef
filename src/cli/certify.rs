//! `ngdctl certify`: is a given gain (from any controller) representable in the NGD form of
//! Theorem 1 at this α and λ? Exit 0 with the certificate, or 9 with the reason.

use super::options::{self, Output};
use super::outputs::{self, ControllerResult};
use super::Common;
use crate::error::{Error, Result};
use crate::ngd::{self, NgdParams};
use crate::plant::Plant;
use crate::report::ControllerReport;
use clap::{Args, ValueEnum};
use nalgebra::DMatrix;
use std::path::{Path, PathBuf};

/// The sign convention of the gain file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GainSign {
    /// u = K x (ngdctl's and the paper's convention).
    Plus,
    /// u = −K x (MATLAB's and python-control's dlqr): the file's K is negated.
    Minus,
}

#[derive(Debug, Args)]
pub struct CertifyArgs {
    #[command(flatten)]
    pub common: Common,
    /// Gain file: a CSV with m rows of n numbers, optionally under a header row of the
    /// plant's state names (as written by `ngdctl design` or `ngdctl lqr`).
    #[arg(long, value_name = "FILE")]
    pub gain: PathBuf,
    /// Sign convention of the file's K.
    #[arg(long, value_enum, default_value_t = GainSign::Plus)]
    pub gain_sign: GainSign,
    /// Step size α > 0.
    #[arg(long, allow_negative_numbers = true)]
    pub alpha: f64,
    /// Contraction rate 0 < λ < 1.
    #[arg(long, default_value_t = ngd::DEFAULT_LAMBDA, allow_negative_numbers = true)]
    pub lambda: f64,
    #[command(flatten)]
    pub solver: super::ngd_results::SolverArg,
    #[command(flatten)]
    pub limits: super::limit_args::LimitArgs,
}

/// Reads an m×n gain CSV; errors name the file, the row/column and the problem.
pub fn read_gain(path: &Path, plant: &Plant) -> Result<DMatrix<f64>> {
    let file = path.display().to_string();
    let err = |field: String, problem: String| Error::plant(&file, field, problem);
    let text = std::fs::read_to_string(path).map_err(|e| err("file".into(), format!("cannot read: {e}")))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| err(format!("row {}", i + 1), format!("not CSV: {e}")))?;
        let numeric: Option<Vec<f64>> = rec.iter().map(|c| c.parse::<f64>().ok()).collect();
        match numeric {
            Some(v) => {
                if let Some(j) = v.iter().position(|x| !x.is_finite()) {
                    return Err(err(
                        format!("row {}, column {}", i + 1, j + 1),
                        "not a finite number".into(),
                    ));
                }
                rows.push(v)
            }
            None if i == 0 => {
                let names: Vec<&str> = rec.iter().collect();
                if names != plant.states.iter().map(String::as_str).collect::<Vec<_>>() {
                    return Err(err(
                        "header".into(),
                        format!("names {names:?}, but the plant's states are {:?}", plant.states),
                    ));
                }
            }
            None => {
                let j = rec.iter().position(|c| c.parse::<f64>().is_err()).unwrap_or(0);
                return Err(err(
                    format!("row {}, column {}", i + 1, j + 1),
                    format!("expected a number, found {:?}", rec.get(j).unwrap_or("")),
                ));
            }
        }
    }
    let (m, n) = (plant.m(), plant.n());
    if rows.len() != m {
        return Err(err(
            "K".into(),
            format!("has {} rows of numbers, the plant has m = {m} inputs", rows.len()),
        ));
    }
    if let Some((i, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
        return Err(err(
            format!("row {}", i + 1),
            format!("has {} entries, the plant has n = {n} states", r.len()),
        ));
    }
    Ok(DMatrix::from_fn(m, n, |i, j| rows[i][j]))
}

/// `certify`'s arguments, checked: the plant with its limits, the gain read from its file
/// in the u = K x convention, (α, λ), the solver options and the output settings.
struct CertifyRun {
    plant: Plant,
    /// The gain file as given (named in the report and summary.json).
    gain_file: PathBuf,
    /// The file's gain, negated for `--gain-sign minus`.
    k: DMatrix<f64>,
    params: NgdParams,
    opts: ngd::DesignOptions,
    output: Output,
}

impl CertifyRun {
    /// Checks α and λ, loads the plant, then reads the gain against the plant's m and n.
    fn from_args(args: CertifyArgs) -> Result<Self> {
        let params = super::ngd_results::params(args.alpha, args.lambda)?;
        let (plant, output) = options::load(args.common, Some(&args.limits), None)?;
        let mut k = read_gain(&args.gain, &plant)?;
        if args.gain_sign == GainSign::Minus {
            k = -k;
        }
        let opts = options::design_options(args.solver, None, false, output.progress, ngd::Objective::Feasible);
        Ok(CertifyRun {
            plant,
            gain_file: args.gain,
            k,
            params,
            opts,
            output,
        })
    }
}

pub fn run(args: CertifyArgs) -> Result<()> {
    let CertifyRun {
        plant,
        gain_file,
        k,
        params,
        opts,
        output,
    } = CertifyRun::from_args(args)?;
    let d = ngd::certify_gain(&plant, &k, params, &opts)?;
    let mut result: ControllerResult = super::ngd_results::controller_result(&plant, &d);
    result.command = "certify";
    if let ControllerReport::Ngd(r) = &mut result.summary {
        r.status = "ngd-representable";
        r.gain_file = Some(gain_file.display().to_string());
    }
    let folder = format!("certify-alpha-{}", crate::format::shortest(params.alpha));
    let tr = crate::sim::from_x0(&plant, &d.k, output.steps);
    let (dir, summary) = outputs::write(&result, &tr, &output, &folder)?;
    outputs::print(&output, &summary, || {
        format!(
            "gain {} IS representable in the NGD form of Theorem 1 at alpha = {}, lambda = {}\n{}",
            gain_file.display(),
            params.alpha,
            params.lambda,
            super::ngd_results::text(&plant, &d, &result.margins, &dir)
        )
    })?;
    Ok(())
}
