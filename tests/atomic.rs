//! Atomic outputs under interruption (issue 8): `ngdctl design` is killed with SIGKILL at
//! staggered moments while it replaces a previous result, and after every kill the output
//! folder must hold the previous complete result, the new complete result, or no
//! `summary.json` (the completeness marker), with every visible file whole and from one of
//! the two runs. The step-by-step version of the same contract (every intermediate state of
//! a commit, two folders) is `export::tests` in the library.
#![cfg(unix)]

use crate::common::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

/// Visible files of a folder and their bytes; hidden names (temporaries) separately; the
/// lock file not at all.
fn snapshot(dir: &Path) -> (BTreeMap<String, Vec<u8>>, Vec<String>) {
    let mut files = BTreeMap::new();
    let mut hidden = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().into_string().unwrap();
        if name == ngdctl::export::LOCK_FILE {
            continue;
        } else if name.starts_with('.') {
            hidden.push(name);
        } else {
            files.insert(name, std::fs::read(e.path()).unwrap());
        }
    }
    (files, hidden)
}

fn copy_folder(from: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// Whether two versions of a file are the same result: bytes, except that summary.json is
/// compared as JSON without its timing keys (`*_time`, `*_time_s`), which differ between runs.
fn same(name: &str, a: &[u8], b: &[u8]) -> bool {
    fn untimed(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(o) => {
                o.retain(|k, _| !k.ends_with("time_s") && !k.ends_with("_time"));
                o.values_mut().for_each(untimed);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(untimed),
            _ => {}
        }
    }
    if name != "summary.json" {
        return a == b;
    }
    let parse = |x: &[u8]| {
        let mut v: serde_json::Value = serde_json::from_slice(x).expect("summary.json is whole JSON");
        untimed(&mut v);
        v
    };
    parse(a) == parse(b)
}

/// `files` is exactly the result `want` (same names, same contents).
fn is(files: &BTreeMap<String, Vec<u8>>, want: &BTreeMap<String, Vec<u8>>) -> bool {
    files.len() == want.len() && files.iter().all(|(n, b)| want.get(n).is_some_and(|w| same(n, b, w)))
}

/// Which complete result the folder holds ("old", "new") or "none"; panics on any
/// violation of the contract.
fn classify(
    files: &BTreeMap<String, Vec<u8>>,
    old: &BTreeMap<String, Vec<u8>>,
    new: &BTreeMap<String, Vec<u8>>,
) -> &'static str {
    for (name, bytes) in files {
        let from = |r: &BTreeMap<String, Vec<u8>>| r.get(name).is_some_and(|w| same(name, bytes, w));
        assert!(
            from(old) || from(new),
            "{name} ({} bytes) is neither the old nor the new file: a partial write is visible",
            bytes.len()
        );
    }
    match files.get("summary.json") {
        None => "none",
        Some(s) if same("summary.json", s, &old["summary.json"]) => {
            assert!(
                is(files, old),
                "the old marker with files that are not all the old result's"
            );
            "old"
        }
        Some(_) => {
            assert!(
                is(files, new),
                "the new marker with files that are not all the new result's"
            );
            "new"
        }
    }
}

#[test]
fn sigkill_while_replacing_a_result_leaves_the_old_result_the_new_one_or_no_marker() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let plant = Path::new(env!("CARGO_MANIFEST_DIR")).join("plants/qube_servo2.toml");
    let plant = plant.to_str().unwrap();
    // The previous result has figures (files the new one lacks, so they must disappear);
    // the new one has a 300 000-step trajectory (~20 MB), so writing takes a while.
    let old_args = [
        "design", plant, "--alpha", "0.018", "--steps", "1000", "--plot", "-q", "--out",
    ];
    let new_args = ["design", plant, "--alpha", "0.025", "--steps", "300000", "-q", "--out"];
    let run = |args: &[&str], out: &str| {
        let o = run_in(root, &[args, &[out]].concat());
        assert!(o.status.success(), "{}", text(&o).1);
    };
    run(&old_args, "old");
    let t0 = Instant::now();
    run(&new_args, "new");
    let full = t0.elapsed();
    let (old, _) = snapshot(&root.join("old"));
    let (new, _) = snapshot(&root.join("new"));
    assert!(old.contains_key("trajectory.svg") && !new.contains_key("trajectory.svg"));

    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut mid_write = 0;
    let dest = root.join("dest");
    let trials = 80;
    // Staggered kill times over 0 … 1.1 × the time of a whole run; if that hit the writing
    // too rarely, a round over 0.6 … 1.0 × (where the files are written); and if the killed
    // runs were slower than the timed one (a loaded machine), a round over 0.5 … 3 ×.
    let rounds = [(0.0, 1.1), (0.6, 0.4), (0.5, 2.5)];
    for i in 0..rounds.len() * trials {
        copy_folder(&root.join("old"), &dest);
        let (from, span) = rounds[i / trials];
        let k = (i % trials) as f64;
        let delay = full.mul_f64(from + span * (k + 0.5) / trials as f64);
        let mut child = Command::new(bin())
            .args(new_args)
            .arg(&dest)
            .current_dir(root)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        let _ = child.kill(); // SIGKILL; fails only if it has already exited
        child.wait().unwrap();
        let (files, hidden) = snapshot(&dest);
        let state = classify(&files, &old, &new);
        if !hidden.is_empty() {
            mid_write += 1;
        }
        *counts
            .entry(format!(
                "{state}{}",
                if hidden.is_empty() { "" } else { "+temporaries" }
            ))
            .or_default() += 1;
        if mid_write >= 5 && counts.contains_key("new") && i >= 20 || (i + 1) % trials == 0 && mid_write > 0 {
            break;
        }
    }
    println!("whole run {full:?}; states after the kills: {counts:?}");
    assert!(
        mid_write >= 1,
        "no kill landed while files were being written: {counts:?}"
    );

    // The next run completes the folder and removes the killed run's temporaries.
    run(&new_args, dest.to_str().unwrap());
    let (files, hidden) = snapshot(&dest);
    assert_eq!(classify(&files, &old, &new), "new");
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
}
