//! The bad-input corpus (tests/corpus/cases.toml, inputs in tests/corpus/files/) through the
//! binary, plus generated inputs (a 300-state plant, a file over the size limit, an
//! unwritable output folder). Every case: the exact exit code, the message fragment, exactly
//! one stderr line starting "ngdctl: error: ", no "panicked" with RUST_BACKTRACE=1, nothing
//! on stdout and no file created in the working folder.

use crate::common::*;
use std::path::{Path, PathBuf};

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

/// Runs one case in a fresh folder holding `a_file` (a regular file, for --out cases) and
/// the case's input, and checks that the folder holds exactly those afterwards.
fn run_case(name: &str, file: Option<(&str, &[u8])>, args: &[String], code: i32, message: &str) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a_file"), "x").unwrap();
    let mut before = vec!["a_file".to_string()];
    if let Some((fname, bytes)) = file {
        std::fs::write(d.join(fname), bytes).unwrap();
        before.push(fname.to_string());
    }
    before.sort();
    let args: Vec<String> = args
        .iter()
        .map(|a| a.replace("{file}", file.map_or("", |f| f.0)))
        .collect();
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let t0 = std::time::Instant::now();
    let o = run_in(d, &argv);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(code), "{name}: {args:?}: {err}");
    assert!(err.contains(message), "{name}: got {err:?}, want {message:?}");
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{name}: {err}"
    );
    assert_eq!(err.lines().count(), 1, "{name}: {err}");
    assert!(
        !err[..err.len() - 1].chars().any(char::is_control),
        "{name}: a control character reaches the terminal: {err:?}"
    );
    assert!(
        err.starts_with("ngdctl: error: ") && err.ends_with('\n'),
        "{name}: {err}"
    );
    assert!(out.is_empty(), "{name}: {out}");
    assert_eq!(tree(d), before, "{name}: files were created");
    // Bad input fails before any solve: fast even in the test profile.
    assert!(t0.elapsed().as_secs_f64() < 20.0, "{name}: took {:?}", t0.elapsed());
}

#[test]
fn every_corpus_case_fails_cleanly() {
    let manifest: toml::Table = std::fs::read_to_string(corpus_dir().join("cases.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let cases = manifest["case"].as_array().unwrap();
    assert!(cases.len() >= 100, "{}", cases.len());
    let mut names = std::collections::HashSet::new();
    for c in cases {
        let name = c["name"].as_str().unwrap();
        assert!(names.insert(name), "duplicate case name {name}");
        let args: Vec<String> = c["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap().to_string())
            .collect();
        let file = c.get("file").map(|f| {
            let f = f.as_str().unwrap();
            (f, std::fs::read(corpus_dir().join("files").join(f)).unwrap())
        });
        let code = c["code"].as_integer().unwrap() as i32;
        run_case(
            name,
            file.as_ref().map(|(f, b)| (*f, b.as_slice())),
            &args,
            code,
            c["message"].as_str().unwrap(),
        );
    }
    // Every input file is used by some case.
    for e in std::fs::read_dir(corpus_dir().join("files")).unwrap() {
        let f = e.unwrap().file_name().into_string().unwrap();
        assert!(
            cases.iter().any(|c| c.get("file").and_then(|x| x.as_str()) == Some(&f)),
            "unused corpus file {f}"
        );
    }
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// A plant matrix of n rows, as TOML.
fn toml_matrix(n: usize, m: usize, f: impl Fn(usize, usize) -> f64) -> String {
    let rows: Vec<String> = (0..n)
        .map(|i| {
            format!(
                "[{}]",
                (0..m).map(|j| format!("{}", f(i, j))).collect::<Vec<_>>().join(",")
            )
        })
        .collect();
    format!("[{}]", rows.join(",\n"))
}

#[test]
fn a_300_state_plant_fails_fast_with_the_size_limit() {
    let n = 300;
    let text = format!(
        "name = 'big'\nsample_time = 0.1\nA = {}\nB = {}\nW = 1\n",
        toml_matrix(n, n, |i, j| if i == j {
            0.5
        } else {
            0.001 * ((i * 7 + j * 13) % 17) as f64
        }),
        toml_matrix(n, 1, |_, _| 1.0)
    );
    let t0 = std::time::Instant::now();
    run_case(
        "n = 300",
        Some(("big.toml", text.as_bytes())),
        &args(&["design", "{file}", "--alpha", "0.018"]),
        3,
        "big.toml: A: 300 states exceed the limit of 256",
    );
    assert!(t0.elapsed().as_secs_f64() < 10.0, "{:?}", t0.elapsed());
    // 300 inputs on a small plant, likewise.
    let text = format!(
        "name = 'wide'\nsample_time = 0.1\nA = [[0.5]]\nB = {}\nW = 1\n",
        toml_matrix(1, 300, |_, _| 1.0)
    );
    run_case(
        "m = 300",
        Some(("wide.toml", text.as_bytes())),
        &args(&["lqr", "{file}", "--lqr", "Q=I,R=1"]),
        3,
        "wide.toml: B: 300 inputs exceed the limit of 256",
    );
}

#[test]
fn a_very_large_file_is_refused_before_parsing() {
    // 17 MiB of valid TOML (a comment line repeated): over the 16 MiB limit.
    let line = "# padding padding padding padding padding padding padding padding padding padding\n";
    let mut text = String::from("name = 'p'\n");
    while text.len() <= 17 * 1024 * 1024 {
        text.push_str(line);
    }
    let t0 = std::time::Instant::now();
    run_case(
        "17 MiB file",
        Some(("large.toml", text.as_bytes())),
        &args(&["design", "{file}", "--alpha", "0.018"]),
        3,
        "large.toml: file: too large (more than 16777216 bytes",
    );
    assert!(t0.elapsed().as_secs_f64() < 10.0, "{:?}", t0.elapsed());
    // A file just under the limit is parsed (and fails on its content, not its size).
    text.truncate(15 * 1024 * 1024);
    text.truncate(text.rfind('\n').unwrap() + 1);
    run_case(
        "15 MiB file",
        Some(("large.toml", text.as_bytes())),
        &args(&["design", "{file}", "--alpha", "0.018"]),
        3,
        "large.toml: sample_time: missing",
    );
}

/// An output folder that cannot be written: chmod 0555 stops writes for ordinary users; as
/// root (CI) it does not, so there the folder is one under /proc, where nobody can create
/// folders. Either way: exit 8, one line, nothing left behind.
#[test]
fn an_unwritable_output_folder_is_an_output_error() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let chmod_works = std::fs::write(ro.join("probe"), "x").is_err();
    let _ = std::fs::remove_file(ro.join("probe"));
    let out = if chmod_works {
        ro.join("res").display().to_string()
    } else {
        eprintln!("running as root: chmod 0555 does not stop writes, using a folder under /proc instead");
        "/proc/ngdctl-corpus-test/res".to_string()
    };
    for cmd in [&["design", "--alpha", "0.018"][..], &["lqr", "--lqr", "Q=I,R=1"][..]] {
        let mut a = args(cmd);
        a.extend(args(&["--out", &out]));
        run_case("unwritable --out", None, &a, 8, &out);
    }
    if chmod_works {
        assert_eq!(std::fs::read_dir(&ro).unwrap().count(), 0);
    }
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
}
