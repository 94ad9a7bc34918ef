//! Shared by benches/ngd.rs and benches/lqr.rs: where the problems are and where the
//! accuracy of each benchmarked result is written for bench/compare.py. Each bench uses a
//! subset of these helpers.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// target/bench-accuracy/<name>.json: what the benchmarked call returned, checked once
/// outside the timing loop.
pub fn write_accuracy(name: &str, value: serde_json::Value) {
    let dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("bench-accuracy");
    std::fs::create_dir_all(&dir).expect("create target/bench-accuracy");
    std::fs::write(
        dir.join(format!("{name}.json")),
        serde_json::to_string_pretty(&value).unwrap(),
    )
    .expect("write accuracy file");
}

/// An integer from the environment, or `default`.
pub fn env_usize(key: &str, default: usize) -> usize {
    std::env::var(key).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// A JSON array of rows as a matrix (the layout of bench/problems/*.json).
pub fn mat(v: &serde_json::Value) -> nalgebra::DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("an array of rows of numbers");
    ngdctl::linalg::from_rows(&rows).expect("a non-empty array of equal-length rows")
}
