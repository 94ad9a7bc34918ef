//! Helpers shared by the integration tests: fixture loading, certifying a given point and
//! running the binary.

use nalgebra::DMatrix;
use ngdctl::ngd::certificate;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Parses tests/fixtures/<name>.
pub fn fixture(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The first entry of a fixture's `cases` array for which `pick` holds (panics if none).
pub fn case(fixture: &Value, pick: impl Fn(&Value) -> bool) -> &Value {
    fixture["cases"].as_array().unwrap().iter().find(|c| pick(c)).unwrap()
}

/// A JSON array of rows as a matrix.
pub fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("an array of rows of numbers");
    ngdctl::linalg::from_rows(&rows).expect("a non-empty array of equal-length rows")
}

/// ‖a − b‖_F / ‖b‖_F.
pub fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

/// The certificate of the point (Y, F, Σ, M) = `point` with gain K = `k` for Theorem 1 on
/// the plant (A, B, W) = `plant` at (α, λ) = `at`, to the tolerances `tol` (panics on a
/// numerical failure: the callers' points are all evaluable).
pub fn certify_point(
    (a, b, w): (&DMatrix<f64>, &DMatrix<f64>, &DMatrix<f64>),
    (alpha, lambda): (f64, f64),
    [y, f, sigma, m]: [DMatrix<f64>; 4],
    k: &DMatrix<f64>,
    tol: &certificate::Tolerances,
) -> certificate::Certificate {
    let problem = certificate::Problem { a, b, w, alpha, lambda };
    let point = ngdctl::ngd::Variables { y, f, sigma, m };
    certificate::evaluate(&problem, &point, k, tol).unwrap().certificate
}

/// The ngdctl binary built for this test run.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_ngdctl"))
}

/// Runs ngdctl with `args` in `cwd`, with RUST_BACKTRACE=1 so a panic would show.
pub fn run_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(cwd)
        .env("RUST_BACKTRACE", "1")
        .env("NO_COLOR", "1")
        .output()
        .unwrap()
}

/// Stdout and stderr as strings.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Reads a matrix CSV written by ngdctl (header row, then numbers).
pub fn read_csv_matrix(path: &Path) -> (Vec<String>, DMatrix<f64>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows: Vec<Vec<f64>> = r
        .records()
        .map(|rec| rec.unwrap().iter().map(|x| x.parse().unwrap()).collect())
        .collect();
    let ncols = rows.first().map_or(0, Vec::len);
    (header, DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j]))
}

/// Every file below `dir` except the result folders' lock files, relative paths, sorted.
pub fn tree(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    fn walk(base: &Path, d: &Path, out: &mut Vec<String>) {
        if let Ok(rd) = std::fs::read_dir(d) {
            for e in rd.flatten() {
                let p = e.path();
                if e.file_name() == ngdctl::export::LOCK_FILE {
                    // Every result folder's lock file (hidden; see export::lock).
                    continue;
                }
                if p.is_dir() {
                    walk(base, &p, out);
                } else {
                    out.push(p.strip_prefix(base).unwrap().display().to_string());
                }
            }
        }
    }
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Reads any CSV written by ngdctl: the header and every record as strings.
pub fn read_csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

/// Runs ngdctl in `cwd` and asserts a clean failure: exit `code`, one line on stderr
/// starting "ngdctl: error: " and containing `want`, no panic, nothing on stdout.
pub fn assert_clean_failure(cwd: &Path, args: &[&str], code: i32, want: &str) -> String {
    let o = run_in(cwd, args);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.contains(want), "{args:?}: got {err:?}, want {want:?}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("ngdctl: error: "), "{args:?}: {err}");
    assert!(out.is_empty(), "{args:?}: {out}");
    err
}

/// The files of one NGD design folder (`ngdctl design`), sorted.
pub const NGD_FILES: [&str; 10] = [
    "closed_loop_eigenvalues.csv",
    "f.csv",
    "gain.csv",
    "m.csv",
    "p.csv",
    "sigma.csv",
    "stationary_covariance.csv",
    "summary.json",
    "trajectory.csv",
    "y.csv",
];

/// Whether the long randomised suites run their full counts: `NGDCTL_FULL_TESTS=1` (set by
/// `.ci/run`). Without it they run a reduced count, so a newcomer's test run takes minutes.
pub fn full_tests() -> bool {
    std::env::var("NGDCTL_FULL_TESTS").is_ok_and(|v| v == "1")
}

/// Proptest settings shared by the property tests: `full` cases with [`full_tests`], else
/// `quick` (`NGDCTL_PROPTEST_CASES` overrides both), from the fixed seed `seed`, so CI runs
/// the same inputs every time;
/// `NGDCTL_PROPTEST_SEED=S` picks another seed and `random` a new one each run (proptest
/// prints a failing input and keeps it in the test's `.proptest-regressions` file).
pub fn proptest_config(quick: u32, full: u32, seed: u64) -> proptest::test_runner::Config {
    use proptest::test_runner::RngSeed;
    let cases = std::env::var("NGDCTL_PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(if full_tests() { full } else { quick });
    let rng_seed = match std::env::var("NGDCTL_PROPTEST_SEED").as_deref() {
        Ok("random") => RngSeed::Random,
        Ok(s) => RngSeed::Fixed(s.parse().expect("NGDCTL_PROPTEST_SEED: a u64 or random")),
        Err(_) => RngSeed::Fixed(seed),
    };
    proptest::test_runner::Config {
        cases,
        rng_seed,
        ..Default::default()
    }
}
