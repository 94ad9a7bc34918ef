//! `ngdctl robust`: NGD designs (per α) and LQR gains (per spec), made on the nominal plant,
//! analysed over the plant file's uncertainty set (`[[uncertain]]`): ρ at every corner, a
//! common quadratic Lyapunov certificate of contraction on the whole box (`robust`), and N
//! seeded samples, which `--shard K/S` splits deterministically (`ngdctl robust-merge`
//! joins the shards' samples.csv into the file one process writes).

use super::lqr_results::{self as lqr, RiccatiArg};
use super::ngd_results as design;
use super::options::{self, Output};
use super::{outputs, Common};
use crate::error::{Error, Result};
use crate::export::{csv, json, FileSet};
use crate::format;
use crate::ngd::{self, NgdParams};
use crate::plant::Plant;
use crate::report::{
    Envelope, RobustControllerReport, RobustParameter, RobustReport, RobustSampled, RobustSampling, RobustWorst,
    SIGN_CONVENTION,
};
use crate::robust::{self, Sample};
use crate::uncertainty::Uncertainty;
use clap::Args;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::path::PathBuf;

/// The default number of samples.
pub const DEFAULT_SAMPLES: u64 = 1000;

#[derive(Debug, Args)]
pub struct RobustArgs {
    #[command(flatten)]
    pub common: Common,
    /// NGD step sizes α > 0 of the nominal designs [default: 0.01,0.018,0.025].
    #[arg(long, value_name = "LIST", value_delimiter = ',', allow_negative_numbers = true)]
    pub alpha: Vec<f64>,
    /// Contraction rate 0 < λ < 1: of the NGD designs and of the certificate asked for.
    #[arg(long, default_value_t = ngd::DEFAULT_LAMBDA, allow_negative_numbers = true)]
    pub lambda: f64,
    /// LQR weights, one controller per value (as for `ngdctl lqr`) [default: Q=I,R=1].
    #[arg(long = "lqr", value_name = "SPEC", allow_negative_numbers = true)]
    pub lqr: Vec<String>,
    #[command(flatten)]
    pub riccati: RiccatiArg,
    /// Samples of the uncertainty set, i = 0..N (sample i depends on (seed, i) only).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SAMPLES)]
    pub samples: u64,
    /// Seed of the samples (ChaCha8).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Evaluate only shard K of S (0 ≤ K < S): the indices [⌊K·N/S⌋, ⌊(K+1)·N/S⌋).
    #[arg(long, value_name = "K/S", allow_hyphen_values = true)]
    pub shard: Option<String>,
    #[command(flatten)]
    pub solver: super::ngd_results::SolverArg,
}

/// The checked command line.
struct RobustRun {
    plant: Plant,
    uncertainty: Uncertainty,
    params: Vec<NgdParams>,
    lambda: f64,
    specs: Vec<crate::weights::WeightSpec>,
    method: crate::riccati::Method,
    samples: u64,
    seed: u64,
    shard: Option<(u64, u64)>,
    opts: ngd::DesignOptions,
    output: Output,
}

/// `K/S` with 0 ≤ K < S, S ≥ 1.
fn parse_shard(text: &str) -> Result<(u64, u64)> {
    let bad = || Error::Usage(format!("--shard {text:?}: expected K/S with 0 <= K < S, e.g. 3/8"));
    let (k, s) = text.split_once('/').ok_or_else(bad)?;
    let (k, s): (u64, u64) = (
        k.trim().parse().map_err(|_| bad())?,
        s.trim().parse().map_err(|_| bad())?,
    );
    (k < s).then_some((k, s)).ok_or_else(bad)
}

impl RobustRun {
    fn from_args(args: RobustArgs) -> Result<Self> {
        let params = design::alpha_list(&args.alpha, args.lambda)?;
        let shard = args.shard.as_deref().map(parse_shard).transpose()?;
        if args.samples > MAX_SAMPLES {
            return Err(Error::Usage(format!(
                "--samples: at most {MAX_SAMPLES}, got {}",
                args.samples
            )));
        }
        let raw = if args.lqr.is_empty() {
            vec!["Q=I,R=1".to_string()]
        } else {
            args.lqr.clone()
        };
        let (plant, output) = options::load(args.common, None, None)?;
        let uncertainty = plant.uncertainty.clone().ok_or_else(|| {
            Error::plant(
                &plant.origin,
                "uncertain",
                "missing: ngdctl robust needs [[uncertain]] tables (docs/plant-format.md, \"Uncertain parameters\")",
            )
        })?;
        let specs = lqr::parse_specs(&raw)?;
        let opts = options::design_options(args.solver, None, false, output.progress, ngd::Objective::Feasible);
        Ok(RobustRun {
            plant,
            uncertainty,
            params,
            lambda: args.lambda,
            specs,
            method: args.riccati.method(),
            samples: args.samples,
            seed: args.seed,
            shard,
            opts,
            output,
        })
    }

    /// The sample indices of this run.
    fn range(&self) -> (u64, u64) {
        match self.shard {
            None => (0, self.samples),
            Some((k, s)) => {
                let at = |k: u64| (k as u128 * self.samples as u128 / s as u128) as u64;
                (at(k), at(k + 1))
            }
        }
    }
}

/// Largest accepted `--samples`.
pub const MAX_SAMPLES: u64 = 1 << 40;

/// A controller: its label and gain (designed on the nominal plant).
struct Controller {
    label: String,
    k: DMatrix<f64>,
}

pub fn run(args: RobustArgs) -> Result<()> {
    let run = RobustRun::from_args(args)?;
    let mut controllers = Vec::new();
    for p in &run.params {
        let d = ngd::design(&run.plant, *p, &run.opts)?;
        let label = design::folder_name(*p, design::objective_name(&d));
        controllers.push(Controller { label, k: d.k.clone() });
    }
    for s in &run.specs {
        let c = lqr::solve(&run.plant, s, run.method)?;
        controllers.push(Controller {
            label: lqr::folder_name(&c.spec),
            k: c.design.solution.k.clone(),
        });
    }
    let (first, end) = run.range();
    let mut reports = Vec::new();
    let mut samples: Vec<Vec<Sample>> = Vec::new();
    for c in &controllers {
        let s = sampled(&run, &c.k, first, end)?;
        reports.push(analyse(&run, c, &s)?);
        samples.push(s);
    }
    let root = run.output.dir_or_default(&run.plant, "robust");
    let mut fs = FileSet::new();
    fs.add("samples.csv", samples_csv(&run.uncertainty, &controllers, &samples));
    let report = RobustReport {
        envelope: Envelope::new("robust"),
        sign_convention: SIGN_CONVENTION,
        plant: run.plant.name.clone(),
        parameters: run
            .uncertainty
            .parameters
            .iter()
            .map(|p| RobustParameter {
                name: p.name.clone(),
                lo: p.lo,
                hi: p.hi,
            })
            .collect(),
        lambda: run.lambda,
        samples: RobustSampling {
            count: run.samples,
            seed: run.seed,
            shard: run.shard.map(|(k, s)| format!("{k}/{s}")),
            first,
            end,
            steps: run.output.steps,
        },
        controllers: reports,
    };
    let mut summary = json::value(&report);
    fs.add_marker(&mut summary);
    outputs::commit(&run.output, &[(root.clone(), &fs)])?;
    outputs::print(&run.output, &summary, || text(&report, &root))?;
    Ok(())
}

/// The samples [first, end) for the gain k, in index order (evaluated in parallel: each
/// sample depends only on (seed, i), so the result does not depend on the thread count).
fn sampled(run: &RobustRun, k: &DMatrix<f64>, first: u64, end: u64) -> Result<Vec<Sample>> {
    let x0 = &run.plant.x0[0];
    (first..end)
        .into_par_iter()
        .map(|i| {
            let delta = robust::sample_delta(&run.uncertainty, run.seed, i);
            robust::evaluate(
                &run.uncertainty,
                (&run.plant.a, &run.plant.b, k),
                x0,
                run.output.steps,
                i,
                delta,
            )
        })
        .collect()
}

/// Corners, certificate and sample summary of one controller.
fn analyse(run: &RobustRun, c: &Controller, samples: &[Sample]) -> Result<RobustControllerReport> {
    let (a, b, u) = (&run.plant.a, &run.plant.b, &run.uncertainty);
    let corners = u.corners();
    let acl: Vec<DMatrix<f64>> = corners
        .iter()
        .map(|d| {
            let (ad, bd) = u.plant_at(a, b, d);
            ad + bd * &c.k
        })
        .collect();
    let corner_rho = acl
        .iter()
        .map(crate::linalg::spectral_radius)
        .collect::<Result<Vec<_>>>()?;
    let w = (0..corner_rho.len())
        .max_by(|&i, &j| corner_rho[i].total_cmp(&corner_rho[j]))
        .unwrap_or(0);
    let at_lambda = robust::common_lyapunov(&acl, run.lambda)?;
    let smallest = robust::smallest_common_lambda(&acl)?;
    let sqrt_l = run.lambda.sqrt();
    let n = samples.len() as f64;
    let worst = samples.iter().max_by(|x, y| x.rho.total_cmp(&y.rho));
    Ok(RobustControllerReport {
        label: c.label.clone(),
        gain: c.k.clone(),
        nominal_rho: crate::linalg::spectral_radius(&(a + b * &c.k))?,
        worst_corner: RobustWorst {
            rho: corner_rho[w],
            delta: corners[w].clone(),
            index: None,
        },
        corner_rho,
        certified_at_lambda: at_lambda.is_some(),
        smallest_certified_lambda: smallest.as_ref().map(|s| s.lambda),
        certificate_min_eig: smallest.as_ref().map_or(vec![], |s| s.min_eig.clone()),
        certificate_rounding: smallest.as_ref().map_or(vec![], |s| s.rounding.clone()),
        sampled: RobustSampled {
            count: samples.len() as u64,
            stable: samples.iter().filter(|s| s.rho < 1.0).count() as f64 / n.max(1.0),
            contracting: samples.iter().filter(|s| s.rho <= sqrt_l).count() as f64 / n.max(1.0),
            worst: worst.map(|s| RobustWorst {
                rho: s.rho,
                delta: s.delta.clone(),
                index: Some(s.index),
            }),
            worst_peak_u: samples.iter().map(|s| s.peak_u).reduce(f64::max),
        },
    })
}

/// samples.csv: `index, controller, <δ per parameter>, rho, peak_u`, sorted by index then
/// controller, every number in shortest round-trip form, so that shards concatenate into
/// the whole file.
fn samples_csv(u: &Uncertainty, controllers: &[Controller], samples: &[Vec<Sample>]) -> String {
    let mut header: Vec<String> = vec!["index".into(), "controller".into()];
    header.extend(u.parameters.iter().map(|p| format!("delta_{}", p.name)));
    header.extend(["rho".into(), "peak_u".into()]);
    let count = samples.first().map_or(0, Vec::len);
    let mut rows = Vec::with_capacity(count * controllers.len());
    for i in 0..count {
        for (c, s) in controllers.iter().zip(samples) {
            let s = &s[i];
            let mut r = vec![s.index.to_string(), c.label.clone()];
            r.extend(s.delta.iter().map(|d| format::shortest(*d)));
            r.extend([format::shortest(s.rho), format::shortest(s.peak_u)]);
            rows.push(r);
        }
    }
    let refs: Vec<&str> = header.iter().map(String::as_str).collect();
    csv::table(&refs, &rows)
}

/// The text report: per controller the corners, the certificate and the samples.
fn text(r: &RobustReport, root: &std::path::Path) -> String {
    let names: Vec<String> = r
        .parameters
        .iter()
        .map(|p| format!("{} in [{}, {}]", p.name, p.lo, p.hi))
        .collect();
    let mut t = format!(
        "robust: {} over {} corners and samples {}..{} of {} (seed {}), lambda = {}\n  parameters: {}\n",
        r.plant,
        1usize << r.parameters.len(),
        r.samples.first,
        r.samples.end,
        r.samples.count,
        r.samples.seed,
        r.lambda,
        names.join(", ")
    );
    for c in &r.controllers {
        t += &format!(
            "{}: nominal rho {}, worst corner rho {}\n  certificate (common quadratic Lyapunov function over the box): {}\n",
            c.label,
            format::sig(c.nominal_rho),
            format::sig(c.worst_corner.rho),
            match (c.certified_at_lambda, c.smallest_certified_lambda) {
                (true, Some(l)) => format!("rho <= sqrt(lambda) PROVEN on the whole set at lambda = {}; smallest certified lambda {}", r.lambda, format::sig(l)),
                (false, Some(l)) => format!("not at lambda = {} ; smallest certified lambda {} (rho <= {} on the whole set)", r.lambda, format::sig(l), format::sig(l.sqrt())),
                (_, None) => "none found below lambda = 1 (not a proof of instability: the corners or samples below may show it)".into(),
            }
        );
        let s = &c.sampled;
        if let Some(w) = &s.worst {
            t += &format!(
                "  samples: {} evaluated, stable {}, contracting at lambda {}, worst rho {} (sample {}), worst peak |u| {}\n",
                s.count,
                format::sig(s.stable),
                format::sig(s.contracting),
                format::sig(w.rho),
                w.index.unwrap_or(0),
                s.worst_peak_u.map_or("-".into(), format::sig)
            );
        }
    }
    t += &format!("wrote {} (samples.csv, summary.json)\n", root.display());
    t
}

/// `ngdctl robust-merge`: the shards' samples.csv, in the order given, into one file.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shards' output folders (each with samples.csv), in shard order.
    #[arg(required = true, value_name = "SHARD_DIR")]
    pub shards: Vec<PathBuf>,
    /// The merged samples.csv to write.
    #[arg(long, value_name = "FILE")]
    pub output: PathBuf,
}

/// Joins the shards' samples.csv: the same header in every shard, and the indices of shard
/// j continuing those of shard j − 1 from 0, so the result is the file of one process.
pub fn merge(args: MergeArgs) -> Result<()> {
    let mut header: Option<String> = None;
    let (mut out, mut next) = (String::new(), 0u64);
    for dir in &args.shards {
        let path = dir.join("samples.csv");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::output(path.display().to_string(), crate::plant::io_problem(&e)))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or_default().to_string();
        match &header {
            None => {
                out += &h;
                out.push('\n');
                header = Some(h);
            }
            Some(first) if *first != h => {
                return Err(Error::Usage(format!(
                    "{}: another header than the first shard's",
                    path.display()
                )))
            }
            Some(_) => {}
        }
        let mut last = None;
        for line in lines {
            let i: u64 = line
                .split(',')
                .next()
                .and_then(|x| x.parse().ok())
                .ok_or_else(|| Error::Usage(format!("{}: a row without an index: {line:?}", path.display())))?;
            if i != next && Some(i) != last {
                return Err(Error::Usage(format!(
                    "{}: sample {i} where {next} was expected (shards must be given in order, none missing)",
                    path.display()
                )));
            }
            if Some(i) != last {
                (last, next) = (Some(i), i + 1);
            }
            out += line;
            out.push('\n');
        }
    }
    // Staged beside the target and renamed, so a reader never sees half a file.
    let tmp = args.output.with_extension(format!("csv.tmp-{}", std::process::id()));
    let fail = |e: std::io::Error| Error::output(args.output.display().to_string(), crate::plant::io_problem(&e));
    std::fs::write(&tmp, out.as_bytes()).map_err(fail)?;
    std::fs::rename(&tmp, &args.output).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e)
    })
}
