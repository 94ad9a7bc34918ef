//! The module graph points one way (docs/architecture.md): every `crate::X` path in a
//! source file names a module of the same or a lower layer, `export` calls no mathematics,
//! and no command module of `cli` names another command module. Read from the source text
//! (test modules excluded), so a new backwards edge fails here with the file and the path.

use std::path::Path;

/// Layers from the bottom: a module may name modules of its own layer or below.
const LAYERS: &[&[&str]] = &[
    &["error", "format", "grid", "linalg"],
    &["c2d", "plant", "controllability", "limits", "uncertainty", "tracking"],
    &["ngd", "riccati", "weights", "lqr", "kalman", "controller"],
    &["sim", "metrics", "margins", "robust", "closed_loop", "reference"],
    &["report"],
    &["export"],
    &["cli"],
];

/// Modules whose functions `export` may not call: it formats reports and values and does no
/// mathematics (it may name their data types, e.g. `sim::Trajectory`).
const MATHEMATICS: &[&str] = &[
    "sim",
    "metrics",
    "margins",
    "robust",
    "ngd",
    "riccati",
    "kalman",
    "linalg",
    "controllability",
    "c2d",
    "controller",
    "closed_loop",
];

/// The command modules of `cli`, which name only the shared ones (mod, options, outputs…).
const COMMANDS: &[&str] = &[
    "certify",
    "compare",
    "completions",
    "controller",
    "design",
    "kalman",
    "lqr",
    "plant",
    "robust",
    "sweep",
];

fn layer(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The source text without `#[cfg(test)]` modules (they may use anything).
fn non_test_source(text: &str) -> String {
    match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => text[..i].to_string(),
        None => text.to_string(),
    }
}

/// `(top-level module of the file, cli command of the file if any)` for a path under src/.
fn owner(rel: &Path) -> (String, Option<String>) {
    let parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    let top = parts[0].clone();
    let command = (top == "cli" && parts.len() > 1).then(|| parts[1].clone());
    (top, command)
}

/// Every module named as `crate::X` (and `super::X` inside cli) in `text`.
fn named(text: &str, prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        rest = &rest[i + prefix.len()..];
        let ident = |s: &str| -> String {
            s.chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect()
        };
        if let Some(group) = rest.strip_prefix('{') {
            // `crate::{a::b, c}`: the first segment of each item (nested groups are rare).
            let inner = &group[..group.find('}').unwrap_or(group.len())];
            out.extend(
                inner
                    .split(',')
                    .map(|item| ident(item.trim()))
                    .filter(|n| !n.is_empty()),
            );
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                out.push(name);
            }
        }
    }
    out.sort();
    out.dedup();
    out
}

/// Every `module::function(` (a lowercase name followed by a parenthesis) of the given
/// modules in `text`, e.g. `sim::simulate(`.
fn function_calls(text: &str, modules: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    for m in modules {
        let pat = format!("{m}::");
        for (i, _) in text.match_indices(&pat) {
            let before = text[..i].chars().next_back();
            if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                continue; // part of a longer name
            }
            let rest = &text[i + pat.len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            let lower = name.chars().next().is_some_and(|c| c.is_ascii_lowercase());
            if lower && rest[name.len()..].starts_with('(') {
                out.push(format!("{m}::{name}"));
            }
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn modules_name_only_their_own_layer_or_lower_ones() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut violations = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).unwrap();
        let (top, command) = owner(rel);
        if ["lib", "main"].contains(&top.as_str()) {
            continue;
        }
        let own = layer(&top).unwrap_or_else(|| panic!("src/{}: module {top} has no layer in LAYERS", rel.display()));
        let text = non_test_source(&std::fs::read_to_string(file).unwrap());
        for m in named(&text, "crate::") {
            match layer(&m) {
                Some(l) if l > own => {
                    violations.push(format!("src/{}: names crate::{m} (a higher layer)", rel.display()))
                }
                None if m != "Error" && m != "Result" => {
                    violations.push(format!("src/{}: names crate::{m}, which has no layer", rel.display()))
                }
                _ => {}
            }
        }
        if top == "export" {
            for call in function_calls(&text, MATHEMATICS) {
                violations.push(format!("src/{}: export calls {call} (mathematics)", rel.display()));
            }
        }
        if let Some(cmd) = command {
            for m in named(&text, "super::") {
                if COMMANDS.contains(&m.as_str()) && m != cmd {
                    violations.push(format!("src/{}: command {cmd} names command {m}", rel.display()));
                }
            }
        }
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

/// Every text file git tracks (docs, sources, tools, fixtures), so a merge that left its
/// conflict markers in a page cannot land: docs/architecture.md carried one for a day.
fn tracked_text_files() -> Vec<std::path::PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::process::Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        .expect("git ls-files");
    assert!(out.status.success(), "git ls-files failed");
    out.stdout
        .split(|b| *b == 0)
        .filter(|p| !p.is_empty())
        .map(|p| root.join(String::from_utf8_lossy(p).as_ref()))
        .filter(|p| p.is_file())
        .collect()
}

#[test]
fn no_tracked_file_holds_a_merge_conflict_marker() {
    let mut hits = Vec::new();
    for file in tracked_text_files() {
        let Ok(text) = std::fs::read_to_string(&file) else {
            continue;
        };
        // A bare `=======` is also a setext heading's underline: a marker only inside a conflict.
        let mut open = false;
        for (i, line) in text.lines().enumerate() {
            open |= line.starts_with("<<<<<<< ");
            let marker = line.starts_with("<<<<<<< ") || line.starts_with(">>>>>>> ") || (open && line == "=======");
            if marker {
                hits.push(format!("{}:{}: {line}", file.display(), i + 1));
            }
        }
    }
    assert!(hits.is_empty(), "merge-conflict markers:\n{}", hits.join("\n"));
}
