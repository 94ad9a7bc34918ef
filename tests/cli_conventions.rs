//! Command-line conventions: --version, --help with examples for every subcommand, shell
//! completions, the man page, colour only when allowed, --format json printing exactly one
//! JSON document on stdout for every command, and docs/cli.md naming every option.

use crate::common::{assert_clean_failure, bin, run_in, text};
use clap::CommandFactory;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// Every subcommand path below the root, e.g. ["plant", "check"], with its clap Command.
fn subcommands() -> Vec<(Vec<String>, clap::Command)> {
    fn walk(prefix: &[String], cmd: &clap::Command, out: &mut Vec<(Vec<String>, clap::Command)>) {
        for sub in cmd.get_subcommands().filter(|s| s.get_name() != "help") {
            let mut path = prefix.to_vec();
            path.push(sub.get_name().to_string());
            out.push((path.clone(), sub.clone()));
            walk(&path, sub, out);
        }
    }
    let mut cmd = ngdctl::cli::Cli::command();
    cmd.build();
    let mut out = Vec::new();
    walk(&[], &cmd, &mut out);
    out
}

/// The command-line spelling of each argument: `--long`, or the value name of a positional.
fn spellings(cmd: &clap::Command) -> Vec<String> {
    cmd.get_arguments()
        .filter(|a| a.get_id() != "help" && a.get_id() != "version")
        .map(|a| match a.get_long() {
            Some(l) => format!("--{l}"),
            None => a
                .get_value_names()
                .and_then(|v| v.first())
                .map(|v| v.to_string())
                .unwrap_or_else(|| a.get_id().to_string().to_uppercase()),
        })
        .collect()
}

#[test]
fn version_prints_the_cargo_version() {
    let dir = tempfile::tempdir().unwrap();
    for flag in ["--version", "-V"] {
        let o = run_in(dir.path(), &[flag]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{err}");
        assert_eq!(out, format!("ngdctl {}\n", env!("CARGO_PKG_VERSION")));
    }
    // propagate_version: subcommands know it too.
    let o = run_in(dir.path(), &["plant", "check", "--version"]);
    assert!(text(&o).0.contains(env!("CARGO_PKG_VERSION")));
}

#[test]
fn every_subcommand_has_help_with_examples_and_every_option() {
    let dir = tempfile::tempdir().unwrap();
    let subs = subcommands();
    let names: Vec<String> = subs.iter().map(|(p, _)| p.join(" ")).collect();
    for want in [
        "design",
        "lqr",
        "compare",
        "sweep",
        "certify",
        "plant",
        "plant check",
        "plant new",
        "completions",
        "man",
    ] {
        assert!(names.iter().any(|n| n == want), "no subcommand {want:?} in {names:?}");
    }
    let root = run_in(dir.path(), &["--help"]);
    let (out, _) = text(&root);
    assert_eq!(root.status.code(), Some(0));
    assert!(out.contains("Examples:") && out.contains("Exit codes:"), "{out}");
    for (path, cmd) in &subs {
        let help = cmd.get_after_help().map(|s| s.to_string()).unwrap_or_default();
        assert!(
            help.starts_with("Examples:\n  ngdctl "),
            "`ngdctl {}` has no examples in after_help",
            path.join(" ")
        );
        let mut args: Vec<&str> = path.iter().map(String::as_str).collect();
        args.push("--help");
        let o = run_in(dir.path(), &args);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: help went to stderr");
        assert!(out.contains("Examples:"), "{args:?}");
        for s in spellings(cmd) {
            assert!(out.contains(&s), "{args:?}: --help does not show {s}");
        }
    }
}

#[test]
fn completions_name_every_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let subs = subcommands();
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = run_in(dir.path(), &["completions", shell]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{shell}: {err}");
        assert!(err.is_empty());
        for (path, _) in &subs {
            let last = path.last().unwrap();
            assert!(out.contains(last.as_str()), "{shell} completion lacks {last}");
        }
        for opt in ["--alpha", "--format", "--lqr", "--states", "--force"] {
            assert!(
                out.contains(opt.trim_start_matches('-')),
                "{shell} completion lacks {opt}"
            );
        }
        match shell {
            "bash" => assert!(out.contains("complete -F _ngdctl") && out.starts_with("_ngdctl()")),
            "zsh" => assert!(out.starts_with("#compdef ngdctl")),
            "fish" => assert!(out.contains("complete -c ngdctl")),
            _ => {}
        }
        // Where the shell is installed, it must parse the script without running it.
        let check: Option<&[&str]> = match shell {
            "bash" => Some(&["bash", "-n"]),
            "zsh" => Some(&["zsh", "-n"]),
            "fish" => Some(&["fish", "--no-execute"]),
            _ => None,
        };
        if let Some(cmd) = check {
            let file = dir.path().join(format!("ngdctl.{shell}"));
            std::fs::write(&file, &out).unwrap();
            if let Ok(o) = Command::new(cmd[0]).args(&cmd[1..]).arg(&file).output() {
                assert!(
                    o.status.success(),
                    "{shell} -n rejects the script: {}",
                    String::from_utf8_lossy(&o.stderr)
                );
            }
        }
    }
    assert_clean_failure(dir.path(), &["completions", "tcsh"], 2, "invalid value 'tcsh'");
}

#[test]
fn man_page_has_a_title_and_every_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &["man"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains(".TH ngdctl 1"), "{out}");
    assert!(out.contains(&format!("ngdctl {}", env!("CARGO_PKG_VERSION"))));
    for sub in [
        "design",
        "lqr",
        "compare",
        "sweep",
        "certify",
        "plant",
        "completions",
        "man",
    ] {
        assert!(out.contains(&format!("ngdctl\\-{sub}(1)")), "man page lacks {sub}");
    }
    // --dir: one page per command, each a roff page with its own title.
    let o = run_in(dir.path(), &["man", "--dir", "man1"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    assert!(o.stdout.is_empty());
    let mut pages = crate::common::tree(&dir.path().join("man1"));
    pages.sort();
    let mut want: Vec<String> = subcommands()
        .iter()
        .map(|(p, _)| format!("ngdctl-{}.1", p.join("-")))
        .collect();
    want.push("ngdctl.1".into());
    want.sort();
    assert_eq!(pages, want);
    let check = std::fs::read_to_string(dir.path().join("man1/ngdctl-plant-check.1")).unwrap();
    assert!(
        check.contains(".TH ngdctl-plant-check 1") && check.contains("\\-\\-format"),
        "{check}"
    );
    assert!(check.contains("Examples:"), "after_help examples missing from the page");
}

/// clap styles help and errors only on a terminal and never under NO_COLOR; piped output,
/// as in every other test, is plain. CLICOLOR_FORCE shows styling is there to suppress.
#[test]
fn colour_only_when_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |env: &[(&str, &str)], args: &[&str]| {
        let mut c = Command::new(bin());
        c.args(args)
            .current_dir(dir.path())
            .env_remove("NO_COLOR")
            .env_remove("CLICOLOR_FORCE")
            .env_remove("CLICOLOR");
        for (k, v) in env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let esc = |s: &str| s.contains('\u{1b}');
    let (plain, _) = run(&[], &["design", "--help"]);
    assert!(!esc(&plain), "piped help is coloured");
    let (forced, _) = run(&[("CLICOLOR_FORCE", "1")], &["design", "--help"]);
    assert!(esc(&forced), "CLICOLOR_FORCE=1 should style the help");
    let (no_color, _) = run(&[("CLICOLOR_FORCE", "1"), ("NO_COLOR", "1")], &["design", "--help"]);
    assert!(!esc(&no_color), "NO_COLOR=1 must win");
    let (_, err) = run(&[("CLICOLOR_FORCE", "1")], &["design", "--alpha"]);
    assert!(!esc(&err), "usage errors are one plain line: {err:?}");
    let (out, _) = run(&[("CLICOLOR_FORCE", "1")], &["plant", "check"]);
    assert!(!esc(&out), "results are never coloured");
}

/// Runs a command with `--format json` and returns its one JSON document; stdout must hold
/// exactly one (no text before or after), stderr no error.
fn one_json_document(cwd: &Path, args: &[&str]) -> Value {
    let o = run_in(cwd, args);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
    assert!(!err.contains("error"), "{args:?}: {err}");
    let docs: Vec<Value> = serde_json::Deserializer::from_str(&out)
        .into_iter::<Value>()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON ({e}): {out}"));
    assert_eq!(docs.len(), 1, "{args:?}: {} JSON documents on stdout", docs.len());
    docs.into_iter().next().unwrap()
}

#[test]
fn format_json_prints_one_document_for_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let design = one_json_document(d, &["design", "--alpha", "0.018", "--format", "json"]);
    assert_eq!(design["command"], "design");
    assert_eq!(design["plant"]["name"], "qube_servo2");
    let on_disk: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/qube_servo2/ngd-alpha-0.018/summary.json")).unwrap())
            .unwrap();
    assert_eq!(design, on_disk, "--format json must print summary.json");

    let lqr = one_json_document(d, &["lqr", "--lqr", "Q=I,R=1", "--format", "json"]);
    assert_eq!(lqr["command"], "lqr");
    let two = one_json_document(
        d,
        &["lqr", "--lqr", "Q=I,R=1", "--lqr", "Q=0.001I,R=100", "--format", "json"],
    );
    assert_eq!(two.as_array().map(Vec::len), Some(2), "several --lqr: one array");

    let cmp = one_json_document(
        d,
        &["compare", "--alpha", "0.018", "--lqr", "Q=I,R=1", "--format", "json"],
    );
    assert_eq!(cmp["command"], "compare");

    let sweep = one_json_document(d, &["sweep", "--alpha", "0.01,0.018", "--format", "json"]);
    assert_eq!(sweep["command"], "sweep");
    assert_eq!(sweep["rows"].as_array().map(Vec::len), Some(2));

    let gain = d.join("out/qube_servo2/ngd-alpha-0.018/gain.csv");
    let cert = one_json_document(
        d,
        &[
            "certify",
            "--gain",
            gain.to_str().unwrap(),
            "--alpha",
            "0.018",
            "--format",
            "json",
        ],
    );
    assert_eq!(cert["command"], "certify");
    assert_eq!(cert["status"], "ngd-representable");

    let check = one_json_document(d, &["plant", "check", "--format", "json"]);
    assert_eq!(check["command"], "plant check");
    let new = one_json_document(d, &["plant", "new", "tmpl", "--format", "json"]);
    assert_eq!(new["command"], "plant new");

    // --quiet wins over --format json: nothing on stdout.
    let o = run_in(
        d,
        &[
            "design", "--alpha", "0.018", "--format", "json", "--quiet", "--out", "q",
        ],
    );
    assert_eq!(o.status.code(), Some(0));
    assert!(o.stdout.is_empty());
    // Clarabel's log goes to stderr, so --verbose-solver keeps stdout one JSON document.
    let o = run_in(
        d,
        &[
            "design",
            "--alpha",
            "0.018",
            "--verbose-solver",
            "--format",
            "json",
            "--out",
            "v",
        ],
    );
    assert_eq!(o.status.code(), Some(0));
    let doc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(doc["alpha"], 0.018);
    assert!(String::from_utf8_lossy(&o.stderr).contains("Clarabel"));
    // A failing command prints no document at all: the error is one line on stderr.
    assert_clean_failure(d, &["design", "--alpha", "-1", "--format", "json"], 2, "alpha");
}

/// docs/cli.md has a section `## ngdctl <command>` for every subcommand, and each section
/// names every option and positional argument clap knows for it.
#[test]
fn cli_doc_names_every_command_and_option() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md")).unwrap();
    let sections: Vec<(&str, &str)> = {
        let mut v = Vec::new();
        let starts: Vec<usize> = doc.match_indices("\n## ").map(|(i, _)| i + 1).collect();
        for (k, &s) in starts.iter().enumerate() {
            let end = starts.get(k + 1).copied().unwrap_or(doc.len());
            let body = &doc[s..end];
            let title = body
                .lines()
                .next()
                .unwrap()
                .trim_start_matches("## ")
                .trim()
                .trim_matches('`');
            v.push((title, body));
        }
        v
    };
    for (path, cmd) in subcommands() {
        let title = format!("ngdctl {}", path.join(" "));
        let body = sections
            .iter()
            .find(|(t, _)| *t == title)
            .map(|(_, b)| *b)
            .unwrap_or_else(|| panic!("docs/cli.md has no section \"## {title}\""));
        for s in spellings(&cmd) {
            assert!(
                body.contains(&format!("`{s}")),
                "docs/cli.md, {title}: option {s} is not documented"
            );
        }
    }
    for global in ["--help", "--version"] {
        assert!(doc.contains(global), "docs/cli.md does not mention {global}");
    }
}
