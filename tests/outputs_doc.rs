//! Every key of every JSON document ngdctl writes is documented in docs/outputs.md: the
//! commands below run on the bundled plant (with limits, `--lambda min`, a continuous-time
//! file, several `--lqr` specs), each `summary.json` and `--format json` document is walked
//! recursively, and every object key must appear in the page as a code span (`key`, or a
//! word of one such as `certificate.limits` or `open_loop.spectral_radius`). A new field
//! without documentation fails here with its JSON path.

use crate::common::{run_in, text};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The words of every `code span` of the page (split at anything that cannot be in a key).
fn documented_words(page: &str) -> BTreeSet<String> {
    page.split('`')
        .skip(1)
        .step_by(2)
        .flat_map(|span| span.split(|c: char| !(c.is_alphanumeric() || c == '_')))
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

/// Every object key under `v`, with the first JSON path it was seen at.
fn keys(v: &Value, path: &str, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                let p = format!("{path}.{k}");
                out.entry(k.clone()).or_insert_with(|| p.clone());
                keys(child, &p, out);
            }
        }
        Value::Array(items) => items.iter().for_each(|x| keys(x, &format!("{path}[]"), out)),
        _ => {}
    }
}

/// Runs `args` in `dir` (must succeed) and returns its stdout as JSON.
fn json_of(dir: &Path, args: &[&str]) -> Value {
    let o = run_in(dir, args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {out}"))
}

/// Every `summary.json` below `dir`.
fn summaries(dir: &Path, out: &mut Vec<(String, Value)>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            summaries(&p, out);
        } else if p.file_name().is_some_and(|n| n == "summary.json") {
            let v = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            out.push((p.display().to_string(), v));
        }
    }
}

#[test]
fn every_json_key_is_documented_in_outputs_md() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/outputs.md")).unwrap();
    let words = documented_words(&page);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let continuous = root.join("plants/qube_servo2_continuous.toml");
    let cart_limits = root.join("plants/cart_limits.toml");
    let uncertain = root.join("plants/qube_servo2_uncertain.toml");
    let mut docs: Vec<(String, Value)> = Vec::new();
    let runs: Vec<Vec<String>> = vec![
        vec!["design", "--alpha", "0.018", "--out", "d"],
        vec![
            "design", "--alpha", "0.018", "--u-max", "10", "--lambda", "min", "--out", "dmin",
        ],
        vec!["design", "--alpha", "0.018", "--x-max", "10", "--out", "dx"],
        vec!["design", "--alpha", "0.018", "--track", "theta", "--out", "dt"],
        vec!["lqr", "--lqr", "Q=I,R=1", "--feedforward", "theta", "--out", "lf"],
        vec!["design", "--alpha", "0.018", "--objective", "cost", "--out", "dc"],
        vec!["design", "--alpha", "0.018", "--objective", "effort", "--out", "de"],
        vec!["certify", "--gain", "d/gain.csv", "--alpha", "0.018", "--out", "c"],
        vec![
            "lqr",
            "--lqr",
            "Q=I,R=1",
            "--lqr",
            "Q=diag(1,2,3,4),R=0.5,N=0",
            "--out",
            "l",
        ],
        vec![
            "compare", "--alpha", "0.018", "--u-max", "10", "--noise", "--out", "cmp",
        ],
        vec!["sweep", "--alpha", "0.01:0.03:3", "--u-max", "10", "--out", "s"],
        vec![
            "robust",
            uncertain.to_str().unwrap(),
            "--alpha",
            "0.018",
            "--samples",
            "20",
            "--shard",
            "1/2",
            "--out",
            "rob",
        ],
        vec![
            "design",
            uncertain.to_str().unwrap(),
            "--alpha",
            "0.018",
            "--robust",
            "--out",
            "drob",
        ],
        vec!["kalman", "--out", "k"],
        vec![
            "controller",
            "--alpha",
            "0.018",
            "--reference",
            "square:theta,amplitude=30deg,period=2s",
            "--duration",
            "1",
            "--out",
            "ctl",
        ],
        vec![
            "compare",
            "--alpha",
            "0.018",
            "--lqr",
            "Q=I,R=1",
            "--reference",
            "step:theta,amplitude=0.1",
            "--out",
            "cmpr",
        ],
        vec!["plant", "check"],
        vec!["plant", "check", continuous.to_str().unwrap()],
        vec!["plant", "check", cart_limits.to_str().unwrap()],
        vec!["plant", "new", "new_plant", "--states", "2", "--inputs", "1"],
    ]
    .into_iter()
    .map(|r| r.into_iter().map(String::from).collect())
    .collect();
    for run in &runs {
        let mut args: Vec<&str> = run.iter().map(String::as_str).collect();
        args.extend(["--format", "json"]);
        docs.push((run.join(" "), json_of(dir, &args)));
    }
    summaries(dir, &mut docs);
    let mut missing = BTreeMap::new();
    for (source, doc) in &docs {
        let mut found = BTreeMap::new();
        keys(doc, "", &mut found);
        for (k, path) in found {
            if !words.contains(&k) {
                missing.entry(k).or_insert(format!("{source}: {path}"));
            }
        }
    }
    assert!(docs.len() > runs.len(), "no summary.json was written");
    assert!(
        missing.is_empty(),
        "JSON keys not documented in docs/outputs.md (as `key`):\n{}",
        missing
            .iter()
            .map(|(k, at)| format!("  {k}  (first at {at})"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
