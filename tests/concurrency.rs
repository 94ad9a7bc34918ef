//! Concurrent writers of one result folder (issue 17): ngdctl processes writing the same
//! folder at once take turns on its lock (`export::lock`), so after any number of them the
//! folder holds exactly one run's result, checked as a reader would: every file's size and
//! SHA-256 match `summary.json`'s `checksums`, and the numbers agree with each other and
//! with a reference run of the same α. Also: `--no-wait`, the waiting notice, a killed lock
//! holder, and the write faults (read-only folder, unwritable lock file) through the binary;
//! the folder removed or replaced between staging and commit is `export::tests`.
#![cfg(unix)]

use crate::common::*;
use ngdctl::export::LOCK_FILE;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// The folder's files (lock file and subfolders left out) and their bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != LOCK_FILE && !e.path().is_dir())
        .map(|e| (e.file_name().into_string().unwrap(), std::fs::read(e.path()).unwrap()))
        .collect()
}

/// The reader's check: the folder holds exactly the files its summary.json lists (and the
/// lock file), and each has the listed size and SHA-256. Returns the summary.
fn check_folder(dir: &Path) -> Value {
    let files = snapshot(dir);
    let summary: Value = serde_json::from_slice(&files["summary.json"]).expect("summary.json is whole JSON");
    let listed: Vec<&str> = summary["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let present: Vec<&str> = files.keys().map(String::as_str).collect();
    let mut sorted = listed.clone();
    sorted.sort();
    assert_eq!(present, sorted, "{}: files present vs listed", dir.display());
    let sums = summary["checksums"].as_array().unwrap();
    assert_eq!(sums.len() + 1, listed.len(), "every file but the marker has a checksum");
    for s in sums {
        let name = s["file"].as_str().unwrap();
        let bytes = &files[name];
        assert_eq!(s["bytes"].as_u64(), Some(bytes.len() as u64), "{name}: size");
        assert_eq!(
            s["sha256"].as_str().unwrap(),
            format!("{:x}", Sha256::digest(bytes)),
            "{}/{name} is not the file summary.json describes: a mixed folder",
            dir.display()
        );
    }
    summary
}

/// `check_folder` for a design's folder, plus: the gain and eigenvalues in summary.json
/// equal those in the CSVs, and gain.csv is byte for byte the reference run's for the
/// summary's α. Returns that α.
fn check_design(dir: &Path, reference: &BTreeMap<String, Vec<u8>>) -> String {
    let s = check_folder(dir);
    let alpha = ngdctl::format::shortest(s["alpha"].as_f64().unwrap());
    let (_, k) = read_csv_matrix(&dir.join("gain.csv"));
    assert_eq!(k, mat(&s["gain"]), "summary's gain vs gain.csv");
    let (_, eig) = read_csv_matrix(&dir.join("closed_loop_eigenvalues.csv"));
    for (i, z) in s["closed_loop_eigenvalues"].as_array().unwrap().iter().enumerate() {
        assert_eq!(
            (eig[(i, 0)], eig[(i, 1)]),
            (z["re"].as_f64().unwrap(), z["im"].as_f64().unwrap())
        );
    }
    let want = reference
        .get(&alpha)
        .unwrap_or_else(|| panic!("α = {alpha} was not run"));
    assert!(
        std::fs::read(dir.join("gain.csv")).unwrap() == *want,
        "gain.csv is not the α = {alpha} gain"
    );
    alpha
}

/// gain.csv of a sequential design run for each α.
fn reference_gains(root: &Path, alphas: &[&str]) -> BTreeMap<String, Vec<u8>> {
    alphas
        .iter()
        .map(|a| {
            let out = format!("ref-{a}");
            let o = run_in(root, &["design", "--alpha", a, "--out", &out, "-q"]);
            assert!(o.status.success(), "{}", text(&o).1);
            (a.to_string(), std::fs::read(root.join(out).join("gain.csv")).unwrap())
        })
        .collect()
}

fn spawn(root: &Path, args: &[&str]) -> Child {
    Command::new(bin())
        .args(args)
        .current_dir(root)
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for a writer; it must succeed, and its stderr is nothing or the one waiting
/// notice for `out`. Returns whether it waited.
fn finish(child: Child, out: &str) -> bool {
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "a concurrent writer failed: {err}");
    let notice = format!("ngdctl: waiting for {out} (another ngdctl is writing it)\n");
    assert!(err.is_empty() || err == notice, "stderr: {err:?}");
    !err.is_empty()
}

#[test]
fn concurrent_designs_into_one_folder_always_leave_exactly_one_runs_result() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let alphas = ["0.01", "0.018", "0.025"];
    let reference = reference_gains(root, &alphas);
    let rounds = if full_tests() { 50 } else { 8 };
    let mut winners: BTreeMap<String, usize> = BTreeMap::new();
    let mut waited = 0;
    for _ in 0..rounds {
        let writers: Vec<Child> = alphas
            .iter()
            .map(|a| spawn(root, &["design", "--alpha", a, "--out", "conc", "-q"]))
            .collect();
        waited += writers.into_iter().map(|c| finish(c, "conc") as usize).sum::<usize>();
        *winners.entry(check_design(&root.join("conc"), &reference)).or_default() += 1;
    }
    println!(
        "{rounds} rounds of {} writers: last writer by α {winners:?}; {waited} runs waited",
        alphas.len()
    );
}

#[test]
fn concurrent_compares_into_one_folder_leave_one_runs_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let alphas = ["0.01", "0.018", "0.025"];
    let rounds = if full_tests() { 15 } else { 3 };
    for _ in 0..rounds {
        let writers: Vec<Child> = alphas
            .iter()
            .map(|a| {
                spawn(
                    root,
                    &[
                        "compare", "--alpha", a, "--lqr", "Q=I,R=1", "--steps", "200", "--out", "c", "-q",
                    ],
                )
            })
            .collect();
        writers.into_iter().for_each(|c| {
            finish(c, "c");
        });
        // The compare folder and every controller folder it names are one run's.
        let top = check_folder(&root.join("c"));
        let controllers = top["controllers"].as_array().unwrap();
        assert_eq!(controllers.len(), 2);
        for c in controllers {
            let dir = root.join("c").join(c["folder"].as_str().unwrap());
            let sub = check_folder(&dir);
            assert_eq!(sub["gain"], c["gain"], "{}: gain vs the compare summary", dir.display());
            assert_eq!(mat(&c["gain"]), read_csv_matrix(&dir.join("gain.csv")).1);
            if c["kind"] == "ngd" {
                assert_eq!(sub["alpha"], c["alpha"]);
            }
        }
    }
}

/// The first line `r` gives within `secs` seconds, and `r` for the rest.
fn line_within<R: Read + Send + 'static>(r: R, secs: u64) -> (String, BufReader<R>) {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(r);
        let mut line = String::new();
        r.read_line(&mut line).unwrap();
        let _ = tx.send((line, r));
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("no line within the time limit")
}

#[test]
fn a_killed_lock_holder_does_not_block_the_next_run() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let reference = reference_gains(root, &["0.025"]);
    let o = run_in(root, &["design", "--alpha", "0.018", "--out", "held", "-q"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let before = snapshot(&root.join("held"));

    // Another process holds the folder's lock: util-linux's flock(1) takes the same flock(2)
    // lock on the same file as ngdctl (-o: only flock itself holds it, so killing it frees it).
    let lock_file = root.join("held").join(LOCK_FILE);
    let mut holder = Command::new("flock")
        .args(["-x", "-o"])
        .arg(&lock_file)
        .args(["-c", "echo locked; sleep 60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(holder.stdout.take().unwrap());
    let mut line = String::new();
    while line.trim() != "locked" {
        line.clear();
        assert!(out.read_line(&mut line).unwrap() > 0, "the lock holder ended");
    }

    // --no-wait: exit 8 at once, one line, nothing written.
    let o = run_in(
        root,
        &["design", "--alpha", "0.025", "--out", "held", "--no-wait", "-q"],
    );
    assert_eq!(o.status.code(), Some(8));
    assert_eq!(
        text(&o).1,
        "ngdctl: error: held: another ngdctl is writing it (--no-wait)\n"
    );
    assert!(snapshot(&root.join("held")) == before, "--no-wait changed the folder");

    // Without it: the notice once, then waiting, with the folder untouched meanwhile.
    let mut waiter = spawn(root, &["design", "--alpha", "0.025", "--out", "held", "-q"]);
    let (first, mut rest) = line_within(waiter.stderr.take().unwrap(), 120);
    assert_eq!(first, "ngdctl: waiting for held (another ngdctl is writing it)\n");
    std::thread::sleep(Duration::from_millis(300));
    assert!(waiter.try_wait().unwrap().is_none(), "did not wait for the lock");
    assert!(snapshot(&root.join("held")) == before, "wrote while the lock was held");

    holder.kill().unwrap(); // SIGKILL: the kernel releases the lock
    holder.wait().unwrap();
    let status = waiter.wait().unwrap();
    let mut tail = String::new();
    rest.read_to_string(&mut tail).unwrap();
    assert!(status.success() && tail.is_empty(), "{status:?}: {tail}");
    assert_eq!(check_design(&root.join("held"), &reference), "0.025");

    // Nothing holds the lock any more: --no-wait succeeds.
    let o = run_in(
        root,
        &["design", "--alpha", "0.025", "--out", "held", "--no-wait", "-q"],
    );
    assert!(o.status.success(), "{}", text(&o).1);
}

/// Makes `path` unwritable for this process: `chattr +i` (which stops root too; e2fsprogs,
/// installed by .ci/run), else chmod a-w (enough for a user other than root). Panics when
/// writes still succeed: the fault must be tested, never skipped.
fn freeze(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let chattr = Command::new("chattr")
        .arg("+i")
        .arg(path)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !chattr {
        let mode = if path.is_dir() { 0o555 } else { 0o444 };
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
    }
    let writable = if path.is_dir() {
        let probe = path.join("probe");
        let ok = std::fs::write(&probe, "x").is_ok();
        let _ = std::fs::remove_file(probe);
        ok
    } else {
        std::fs::OpenOptions::new().write(true).open(path).is_ok()
    };
    if writable {
        thaw(path);
        panic!(
            "{}: neither chattr +i nor chmod a-w makes it unwritable here (as root, chattr from e2fsprogs on a file system with the immutable attribute is needed)",
            path.display()
        );
    }
}

fn thaw(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    let _ = Command::new("chattr")
        .arg("-i")
        .arg(path)
        .stderr(Stdio::null())
        .status();
    let mode = if path.is_dir() { 0o755 } else { 0o644 };
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

/// A new design into `out` fails with exit 8 and one line containing `want`, and the
/// folder (a previous result) is byte for byte what it was, with no temporaries.
fn fails_cleanly(root: &Path, out: &str, want: &str) {
    let before = snapshot(&root.join(out));
    let o = run_in(root, &["design", "--alpha", "0.025", "--out", out, "-q"]);
    let err = text(&o).1;
    assert_eq!(o.status.code(), Some(8), "{err}");
    assert!(
        err.starts_with("ngdctl: error: ") && err.lines().count() == 1,
        "{err:?}"
    );
    assert!(err.contains(want), "{err:?} lacks {want:?}");
    assert!(snapshot(&root.join(out)) == before, "the previous result changed");
}

#[test]
fn a_read_only_output_folder_fails_with_exit_8_and_keeps_its_result() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    for (lock_file_exists, want) in [
        (true, "ro/gain.csv: cannot write"),
        (false, "cannot open the lock file"),
    ] {
        let o = run_in(root, &["design", "--alpha", "0.018", "--out", "ro", "-q"]);
        assert!(o.status.success(), "{}", text(&o).1);
        if !lock_file_exists {
            std::fs::remove_file(root.join("ro").join(LOCK_FILE)).unwrap();
        }
        freeze(&root.join("ro"));
        fails_cleanly(root, "ro", want);
        thaw(&root.join("ro"));
        check_folder(&root.join("ro"));
    }
}

#[test]
fn an_unwritable_lock_file_fails_with_exit_8_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    let o = run_in(root, &["design", "--alpha", "0.018", "--out", "d", "-q"]);
    assert!(o.status.success(), "{}", text(&o).1);
    let lock_file = root.join("d").join(LOCK_FILE);
    let want = "d/.ngdctl.lock: cannot open the lock file";
    freeze(&lock_file);
    fails_cleanly(root, "d", want);
    thaw(&lock_file);
    // A folder where the lock file should be cannot be opened for writing, even by root.
    std::fs::remove_file(&lock_file).unwrap();
    std::fs::create_dir(&lock_file).unwrap();
    fails_cleanly(root, "d", want);
    check_folder(&root.join("d"));
}
