//! Progress of long solves (issue 19): shown on a terminal stderr once a solver step has
//! run for 0.5 s (solver, step label, iteration, residuals, gap, elapsed time), for
//! Clarabel's and ngd-ipm's steps and the relaxation solves of `--lambda min`; never on
//! stdout, never on a non-terminal stderr, not with --quiet or --format json. The terminal
//! runs use util-linux `script` for a pseudo-terminal, with stdout redirected to a file; a
//! machine without it fails them (Debian's bsdutils, which .ci/run installs).

use crate::common::*;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// bench/problems' random plant of order n (n = 16: Clarabel's full design takes over a
/// second; n = 32: so does ngd-ipm's).
fn bench_plant(n: usize) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("bench/problems/ngd_random_n{n}.toml"))
        .to_str()
        .unwrap()
        .to_string()
}

/// A scratch folder for a terminal run; panics where util-linux `script` is missing (a
/// test that needs a tool fails without it, it does not skip).
fn terminal_dir() -> tempfile::TempDir {
    let has_script = Command::new("script")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        has_script,
        "util-linux `script` is needed for the terminal tests: apt-get install bsdutils"
    );
    tempfile::tempdir().unwrap()
}

/// The text a terminal received (stderr; stdout went to `stdout`), and the exit status
/// (None when stopped early).
struct PtyRun {
    terminal: String,
    stdout: String,
    success: Option<bool>,
}

/// Runs ngdctl with `args` in `cwd` under `script` (stderr a pseudo-terminal, stdout a
/// file). With `until`, stops the run as soon as the terminal shows that text, or after
/// five minutes: SIGTERM to ngdctl (script's child, the shell having exec'd it), then to
/// `script`. ngdctl runs in a session of its own there, so ending `script` alone left it
/// running (a `--lambda min` bisection went on for minutes after the test).
fn run_on_terminal(cwd: &Path, args: &[&str], until: Option<&str>) -> PtyRun {
    let quote = |s: &str| format!("'{}'", s.replace('\'', r"'\''"));
    let out: PathBuf = cwd.join("stdout.txt");
    let cmd = format!(
        "exec {} {} > {}",
        quote(bin().to_str().unwrap()),
        args.iter().map(|a| quote(a)).collect::<Vec<_>>().join(" "),
        quote(out.to_str().unwrap())
    );
    let mut child = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .current_dir(cwd)
        .env("TERM", "xterm")
        .env("NO_COLOR", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let reader = {
        let (seen, mut pipe) = (seen.clone(), child.stdout.take().unwrap());
        std::thread::spawn(move || {
            let mut buf = [0u8; 4096];
            while let Ok(k @ 1..) = pipe.read(&mut buf) {
                seen.lock().unwrap().extend_from_slice(&buf[..k]);
            }
        })
    };
    let t0 = Instant::now();
    let success = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break Some(status.success());
        }
        let text = String::from_utf8_lossy(&seen.lock().unwrap()).into_owned();
        if until.is_some_and(|u| text.contains(u)) || t0.elapsed() > Duration::from_secs(300) {
            for pid in children(child.id()) {
                Command::new("kill").arg(pid.to_string()).status().unwrap();
            }
            Command::new("kill").arg(child.id().to_string()).status().unwrap();
            child.wait().unwrap();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    reader.join().unwrap();
    let terminal = String::from_utf8_lossy(&seen.lock().unwrap()).into_owned();
    PtyRun {
        terminal,
        stdout: std::fs::read_to_string(&out).unwrap_or_default(),
        success,
    }
}

/// The processes whose parent is `pid` (from /proc/<pid>/stat's fourth field).
fn children(pid: u32) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return vec![];
    };
    entries
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|p| {
            std::fs::read_to_string(format!("/proc/{p}/stat")).is_ok_and(|stat| {
                // pid (comm) state ppid …; comm may hold spaces, so split after the last ')'.
                stat.rsplit_once(')')
                    .and_then(|(_, rest)| rest.split_whitespace().nth(1)?.parse::<u32>().ok())
                    == Some(pid)
            })
        })
        .collect()
}

/// Stdout without the solver's timing (the one line that differs from run to run).
fn without_timing(stdout: &str) -> String {
    stdout
        .lines()
        .filter(|l| !l.starts_with("solver:"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Off a terminal nothing is drawn: a design of over a second with stderr a pipe leaves
/// stderr empty, in text and in JSON (whose stdout still parses).
#[test]
fn a_pipe_gets_no_progress() {
    let dir = tempfile::tempdir().unwrap();
    let plant = bench_plant(16);
    for format in ["text", "json"] {
        let o = run_in(
            dir.path(),
            &["design", &plant, "--alpha", "0.01", "--out", format, "--format", format],
        );
        let (out, err) = text(&o);
        assert!(o.status.success(), "{err}");
        assert_eq!(err, "", "stderr ({format})");
        assert!(!out.contains("iteration "), "{out}");
        if format == "json" {
            serde_json::from_str::<serde_json::Value>(&out).expect("stdout is one JSON document");
        }
    }
}

/// On a terminal, Clarabel's steps show the step label and the numbers; stdout (a file) is
/// the same as off a terminal, apart from the solver's timing line.
#[test]
fn a_terminal_shows_clarabels_step_iteration_and_residuals() {
    let dir = terminal_dir();
    let plant = bench_plant(16);
    let args = ["design", plant.as_str(), "--alpha", "0.01", "--out", "r"];
    let pty = run_on_terminal(dir.path(), &args, None);
    assert_eq!(pty.success, Some(true), "{}", pty.terminal);
    let t = &pty.terminal;
    assert!(t.contains("Clarabel (faer"), "{t}");
    for part in [": iteration ", ", primal residual ", ", dual residual ", ", gap ", " s"] {
        assert!(t.contains(part), "{part:?} in {t}");
    }
    assert!(
        !pty.stdout.contains("iteration ") && !pty.stdout.contains('\u{1b}'),
        "{}",
        pty.stdout
    );
    let o = run_in(dir.path(), &["design", &plant, "--alpha", "0.01", "--out", "piped"]);
    let piped = text(&o).0.replace("wrote piped", "wrote r");
    assert_eq!(without_timing(&pty.stdout), without_timing(&piped));
}

/// ngd-ipm's steps show theirs too (n = 32 with an input limit: 24 iterations, about 2.3 s
/// of solve on an idle machine; the unlimited reduced design, 0.4 s there, finished before
/// the line was due).
#[test]
fn a_terminal_shows_ngd_ipms_progress() {
    let dir = terminal_dir();
    let plant = bench_plant(32);
    let args = [
        "design", &plant, "--alpha", "0.01", "--solver", "ipm", "--u-max", "0.366", "--out", "r",
    ];
    let pty = run_on_terminal(dir.path(), &args, None);
    assert_eq!(pty.success, Some(true), "{}", pty.terminal);
    assert!(pty.terminal.contains("ngd-ipm (ipm): iteration "), "{}", pty.terminal);
    assert!(
        pty.stdout.contains("solver: ngd-ipm (ipm)") && !pty.stdout.contains("iteration "),
        "{}",
        pty.stdout
    );
}

/// The relaxation solves of `--lambda min` under a limit show their step (stopped once
/// seen: the bisection takes minutes at n = 16).
#[test]
fn a_terminal_shows_the_relaxation_solves_of_lambda_min() {
    let dir = terminal_dir();
    let plant = bench_plant(16);
    let args = [
        "design", &plant, "--alpha", "0.01", "--u-max", "1", "--lambda", "min", "--out", "r",
    ];
    let want = "Clarabel (faer, relaxed limits (min gamma)): iteration ";
    let pty = run_on_terminal(dir.path(), &args, Some(want));
    assert!(pty.terminal.contains(want), "{}", pty.terminal);
    assert_eq!(pty.stdout, "", "nothing on stdout before the result");
}

/// --quiet and --format json draw nothing, even on a terminal.
#[test]
fn quiet_and_json_draw_nothing_on_a_terminal() {
    let dir = terminal_dir();
    let plant = bench_plant(16);
    for (flag, out) in [("--quiet", "q"), ("--format=json", "j")] {
        let pty = run_on_terminal(
            dir.path(),
            &["design", &plant, "--alpha", "0.01", "--out", out, flag],
            None,
        );
        assert_eq!(pty.success, Some(true), "{flag}: {}", pty.terminal);
        assert!(!pty.terminal.contains("iteration "), "{flag}: {}", pty.terminal);
        if flag == "--format=json" {
            serde_json::from_str::<serde_json::Value>(&pty.stdout).expect("stdout is one JSON document");
        }
    }
}
