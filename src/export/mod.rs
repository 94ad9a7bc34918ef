//! Exporters, one submodule per format, and atomic writing of result folders.
//!
//! A result folder is complete exactly when its `summary.json` (the [`MARKER`]) exists: the
//! marker lists the folder's files with their sizes and SHA-256 digests
//! ([`FileSet::add_marker`]) and is the last file renamed into place. [`commit_all`] locks
//! every result folder first ([`lock`]: one writer per folder at a time, several folders
//! in one fixed order), writes every file of every folder under a temporary name
//! (`.NAME.tmp-PID`, synced), checks that each folder is still the one it locked, then
//! removes the old markers, renames the new files into place, deletes the files the old
//! marker listed that the new result does not have, and renames the new markers last. So a
//! process killed at any moment leaves each folder either with its previous complete result
//! (marker and all its files), with the new complete result, or with no marker; a visible
//! file is always whole, from one run or the other; and two processes writing the same
//! folder at once leave one run's result, never a mix.

pub mod c_code;
pub mod csv;
pub mod json;
pub mod lock;
pub mod svg;

pub use lock::{Wait, LOCK_FILE};

use crate::error::{Error, Result};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file whose presence marks a folder's result as complete; it lists the other files.
pub const MARKER: &str = "summary.json";

/// The marker key listing the subfolders a result owns (compare's controller folders):
/// when a new result is committed into the folder, each subfolder its old marker owned and
/// the new one does not is locked and emptied of its result (its marker first, then the
/// files that marker listed; the folder and its lock file stay, so that a writer waiting
/// for that lock is not left with a removed folder), in the same commit, so a folder never
/// shows two runs' controllers side by side.
pub const OWNED: &str = "folders";

/// A set of files to be written together into one folder.
#[derive(Debug, Default)]
pub struct FileSet {
    files: Vec<(String, Vec<u8>)>,
}

impl FileSet {
    /// An empty file set.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds a file (name relative to the output folder).
    pub fn add(&mut self, name: impl Into<String>, contents: impl Into<Vec<u8>>) {
        self.files.push((name.into(), contents.into()));
    }
    /// File names in insertion order.
    pub fn names(&self) -> Vec<String> {
        self.files.iter().map(|(n, _)| n.clone()).collect()
    }
    /// Size and SHA-256 of every file added so far, in insertion order.
    pub fn checksums(&self) -> Vec<Checksum> {
        self.files
            .iter()
            .map(|(name, bytes)| Checksum {
                file: name.clone(),
                bytes: bytes.len() as u64,
                sha256: format!("{:x}", Sha256::digest(bytes)),
            })
            .collect()
    }
    /// Adds the [`MARKER`], `summary` as JSON, after setting its `files` (every file name,
    /// the marker last) and `checksums` (size and digest of every other file) keys; call
    /// it after the last other file. `summary` is then exactly the marker's content.
    pub fn add_marker(&mut self, summary: &mut serde_json::Value) {
        let mut names = self.names();
        names.push(MARKER.into());
        summary["files"] = serde_json::Value::from(names);
        summary["checksums"] = serde_json::to_value(self.checksums()).unwrap_or_default();
        self.add(MARKER, json::to_string(summary));
    }
    /// [`commit_all`] for this one folder.
    pub fn commit(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        commit_all(&[(dir.to_path_buf(), self)])
    }
}

/// One entry of a marker's `checksums` list: a reader checks a folder with
/// `sha256sum -c` (docs/outputs.md) to know that every file is the marker's run's.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Checksum {
    /// File name, relative to the folder.
    pub file: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256 of the file's bytes, 64 lowercase hexadecimal digits.
    pub sha256: String,
}

/// Writes several folders as one result (see the module documentation for the order),
/// waiting silently while another process writes one of them ([`commit_with`]).
pub fn commit_all(sets: &[(PathBuf, &FileSet)]) -> Result<Vec<PathBuf>> {
    commit_with(sets, Wait::QUIET)
}

/// Writes several folders as one result (see the module documentation for the order).
/// Before anything is written it refuses a folder, or an ancestor of one, that exists as
/// something other than a directory, and a file name that is an existing directory; then
/// it locks the result folders, waiting or failing as `wait` says when another process
/// holds one. If a write fails, or a folder was removed or replaced, before the first
/// rename, the temporary files are removed and nothing else has changed. Returns the
/// final paths, folder by folder.
pub fn commit_with(sets: &[(PathBuf, &FileSet)], wait: Wait) -> Result<Vec<PathBuf>> {
    commit_steps(sets, wait, &mut || true)
}

/// One staged file: its temporary and final path.
struct Staged {
    tmp: PathBuf,
    fin: PathBuf,
    marker: bool,
}

/// [`commit_with`] with `go` asked before each change to the file system after the folders
/// exist and are locked, and once between staging and the first rename; when it answers
/// false the commit stops there without cleaning up, as a killed process would (used by
/// the tests to check every intermediate state, and to change the folders meanwhile).
fn commit_steps(sets: &[(PathBuf, &FileSet)], wait: Wait, go: &mut dyn FnMut() -> bool) -> Result<Vec<PathBuf>> {
    for (dir, _) in sets {
        if let Some(p) = dir.ancestors().find(|p| p.exists()).filter(|p| !p.is_dir()) {
            return Err(Error::output(p, "exists and is not a directory"));
        }
    }
    for (dir, _) in sets {
        std::fs::create_dir_all(dir).map_err(|e| Error::output(dir, format!("cannot create folder: {e}")))?;
    }
    let results: Vec<&Path> = sets
        .iter()
        .filter(|(_, fs)| fs.files.iter().any(|(n, _)| n == MARKER))
        .map(|(dir, _)| dir.as_path())
        .collect();
    // Held until this function returns: through the last rename.
    let locks = lock::lock_all(&results, wait)?;
    // The subfolders an old marker owns that the new result does not (read under the lock
    // of their parent), locked too: a writer of one of them finishes first. Another
    // compare into the parent cannot hold one meanwhile: it locks the parent first (paths
    // are locked in sorted order), and this process holds it.
    let orphans: Vec<Vec<PathBuf>> = sets
        .iter()
        .map(|(dir, fs)| match fs.files.iter().any(|(n, _)| n == MARKER) {
            true => stale_folders(dir, fs),
            false => vec![],
        })
        .collect();
    let orphan_dirs: Vec<&Path> = orphans.iter().flatten().map(PathBuf::as_path).collect();
    let _orphan_locks = lock::lock_all(&orphan_dirs, wait)?;
    for (dir, fs) in sets {
        for (name, _) in &fs.files {
            if dir.join(name).is_dir() {
                return Err(Error::output(dir.join(name), "is a directory"));
            }
            remove_dead_temporaries(dir, name);
        }
    }
    let pid = std::process::id();
    let mut staged: Vec<Vec<Staged>> = Vec::new();
    let mut stale: Vec<Vec<PathBuf>> = Vec::new();
    let mut written: Vec<PathBuf> = Vec::new();
    let result = (|| {
        for (dir, fs) in sets {
            let mut folder = Vec::new();
            for (name, bytes) in &fs.files {
                let fin = dir.join(name);
                let tmp = dir.join(format!(".{name}.tmp-{pid}"));
                if !go() {
                    return Ok(false);
                }
                written.push(tmp.clone());
                let mut f =
                    std::fs::File::create(&tmp).map_err(|e| Error::output(&fin, format!("cannot write: {e}")))?;
                f.write_all(bytes)
                    .and_then(|_| f.sync_all())
                    .map_err(|e| Error::output(&fin, format!("cannot write: {e}")))?;
                folder.push(Staged {
                    tmp,
                    fin,
                    marker: name == MARKER,
                });
            }
            let has_marker = folder.iter().any(|s| s.marker);
            let new: Vec<&str> = fs.files.iter().map(|(n, _)| n.as_str()).collect();
            stale.push(if has_marker { stale_files(dir, &new) } else { vec![] });
            staged.push(folder);
        }
        if !go() {
            return Ok(false);
        }
        for l in &locks {
            l.check()?;
        }
        Ok(true)
    })();
    match result {
        Err(e) => {
            for tmp in &written {
                let _ = std::fs::remove_file(tmp);
            }
            return Err(e);
        }
        Ok(false) => return Ok(vec![]),
        Ok(true) => {}
    }
    let rename = |s: &Staged| {
        std::fs::rename(&s.tmp, &s.fin).map_err(|e| Error::output(&s.fin, format!("cannot rename into place: {e}")))
    };
    // 1. The old results stop being complete, the orphaned subfolders' too.
    for ((dir, _), folder) in sets.iter().zip(&staged) {
        let old = dir.join(MARKER);
        if folder.iter().any(|s| s.marker) && old.is_file() {
            if !go() {
                return Ok(vec![]);
            }
            std::fs::remove_file(&old).map_err(|e| Error::output(&old, format!("cannot remove: {e}")))?;
        }
    }
    let mut orphan_files: Vec<Vec<PathBuf>> = Vec::new();
    for sub in orphans.iter().flatten() {
        // The files its marker listed, read before the marker goes.
        orphan_files.push(stale_files(sub, &[]));
        let marker = sub.join(MARKER);
        if marker.is_file() {
            if !go() {
                return Ok(vec![]);
            }
            std::fs::remove_file(&marker).map_err(|e| Error::output(&marker, format!("cannot remove: {e}")))?;
        }
    }
    // 2. The new files replace the old ones; files only the old result had are removed.
    for (folder, old) in staged.iter().zip(&stale) {
        for s in folder.iter().filter(|s| !s.marker) {
            if !go() {
                return Ok(vec![]);
            }
            rename(s)?;
        }
        for f in old {
            if !go() {
                return Ok(vec![]);
            }
            std::fs::remove_file(f).map_err(|e| Error::output(f, format!("cannot remove: {e}")))?;
        }
    }
    for files in &orphan_files {
        for f in files {
            if !go() {
                return Ok(vec![]);
            }
            std::fs::remove_file(f).map_err(|e| Error::output(f, format!("cannot remove: {e}")))?;
        }
    }
    // 3. The markers, in folder order: each folder's result is now complete.
    for folder in &staged {
        for s in folder.iter().filter(|s| s.marker) {
            if !go() {
                return Ok(vec![]);
            }
            rename(s)?;
        }
    }
    for (dir, _) in sets {
        // Makes the renames durable where the platform allows opening a folder.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(staged.into_iter().flatten().map(|s| s.fin).collect())
}

/// Files listed in `dir`'s current marker that the new result (`new` names) does not
/// contain: plain names of regular files only, so a marker can never point elsewhere.
fn stale_files(dir: &Path, new: &[&str]) -> Vec<PathBuf> {
    let Ok(text) = std::fs::read_to_string(dir.join(MARKER)) else {
        return vec![];
    };
    let Ok(doc) = serde_json::from_str::<serde_json::Value>(&text) else {
        return vec![];
    };
    let Some(list) = doc.get("files").and_then(|f| f.as_array()) else {
        return vec![];
    };
    list.iter()
        .filter_map(|v| v.as_str())
        .filter(|n| plain_name(n) && *n != MARKER && !new.contains(n))
        .map(|n| dir.join(n))
        .filter(|p| p.symlink_metadata().is_ok_and(|m| m.is_file()))
        .collect()
}

/// Subfolders of `dir` that its current marker owns ([`OWNED`]) and the new result `fs`
/// does not: plain names of real directories (not symbolic links) only.
fn stale_folders(dir: &Path, fs: &FileSet) -> Vec<PathBuf> {
    let owned = |text: &[u8]| -> Vec<String> {
        serde_json::from_slice::<serde_json::Value>(text)
            .ok()
            .and_then(|doc| doc.get(OWNED).and_then(|f| f.as_array()).cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|v| v.as_str().map(str::to_string))
            .collect()
    };
    let Ok(old) = std::fs::read(dir.join(MARKER)) else {
        return vec![];
    };
    let new = fs
        .files
        .iter()
        .find(|(n, _)| n == MARKER)
        .map(|(_, b)| owned(b))
        .unwrap_or_default();
    owned(&old)
        .into_iter()
        .filter(|n| plain_name(n) && !new.contains(n))
        .map(|n| dir.join(n))
        .filter(|p| p.symlink_metadata().is_ok_and(|m| m.is_dir()))
        .collect()
}

/// A single path component that is not hidden: no separators, not `.` or `..`.
fn plain_name(n: &str) -> bool {
    !n.is_empty() && !n.starts_with('.') && !n.contains(['/', '\\']) && Path::new(n).components().count() == 1
}

/// Removes `.NAME.tmp-PID` files left in `dir` by a process that no longer runs (killed
/// mid-commit). Only where `/proc` tells which processes run; elsewhere they stay.
fn remove_dead_temporaries(dir: &Path, name: &str) {
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return;
    }
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(pid) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        if pid
            .parse::<u32>()
            .is_ok_and(|p| p != std::process::id() && !Path::new("/proc").join(pid).exists())
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_writes_all_files_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("a/b");
        let mut fs = FileSet::new();
        fs.add("x.csv", "1\n");
        fs.add("summary.json", "{}");
        fs.commit(&out).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        assert_eq!(names, [LOCK_FILE, "summary.json", "x.csv"]);
        assert_eq!(std::fs::read_to_string(out.join("x.csv")).unwrap(), "1\n");
    }

    /// Names and contents of the visible (not hidden) files of `dir`.
    fn visible(dir: &Path) -> std::collections::BTreeMap<String, String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap())
            .filter(|e| !e.file_name().to_string_lossy().starts_with('.') && e.path().is_file())
            .map(|e| {
                (
                    e.file_name().into_string().unwrap(),
                    std::fs::read_to_string(e.path()).unwrap(),
                )
            })
            .collect()
    }

    /// A result as a commit would write it: the marker lists the files.
    fn result(tag: &str, names: &[&str]) -> FileSet {
        let mut fs = FileSet::new();
        for n in names {
            fs.add(*n, format!("{tag} {n}"));
        }
        let mut all: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        all.push(MARKER.into());
        fs.add(MARKER, serde_json::json!({"run": tag, "files": all}).to_string());
        fs
    }

    /// Checks the commit contract in one folder: every visible file is whole and from the
    /// old or the new run (or the user's own); with a marker present, the folder holds
    /// exactly the files that marker lists, all from the marker's run.
    fn check_folder(dir: &Path, user: &str) -> Option<String> {
        let files = visible(dir);
        assert_eq!(
            files.get("notes.txt").map(String::as_str),
            Some(user),
            "the user's file is untouched"
        );
        for (n, text) in files.iter().filter(|(n, _)| *n != "notes.txt" && *n != MARKER) {
            assert!(
                text == &format!("old {n}") || text == &format!("new {n}"),
                "{n}: {text:?}"
            );
        }
        let marker = files.get(MARKER)?;
        let doc: serde_json::Value = serde_json::from_str(marker).expect("the marker is whole");
        let run = doc["run"].as_str().unwrap().to_string();
        let mut listed: Vec<String> = doc["files"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        listed.push("notes.txt".into());
        listed.sort();
        let present: Vec<String> = files.keys().cloned().collect();
        assert_eq!(present, listed, "a marked folder holds exactly its marker's files");
        for n in files.keys().filter(|n| *n != "notes.txt" && *n != MARKER) {
            assert_eq!(files[n], format!("{run} {n}"), "{n} is from the marker's run");
        }
        Some(run)
    }

    #[test]
    fn a_commit_stopped_at_any_step_leaves_the_old_result_the_new_one_or_no_marker() {
        // Old result: a.csv, b.csv, old.svg; new result: a.csv, b.csv, c.csv (old.svg stale).
        // Two folders, as `compare` writes them (a subfolder, then the top folder).
        let old_names = ["a.csv", "b.csv", "old.svg"];
        let new_names = ["a.csv", "b.csv", "c.csv"];
        let mut seen = std::collections::BTreeSet::new();
        let mut stop = 0;
        loop {
            let root = tempfile::tempdir().unwrap();
            let dirs = [root.path().join("top/sub"), root.path().join("top")];
            let old = [result("old", &old_names), result("old", &old_names)];
            commit_all(&[(dirs[0].clone(), &old[0]), (dirs[1].clone(), &old[1])]).unwrap();
            for d in &dirs {
                std::fs::write(d.join("notes.txt"), "mine").unwrap();
            }
            let new = [result("new", &new_names), result("new", &new_names)];
            let mut steps = 0;
            let sets = [(dirs[0].clone(), &new[0]), (dirs[1].clone(), &new[1])];
            let finished = !commit_steps(&sets, Wait::Fail, &mut || {
                steps += 1;
                steps <= stop
            })
            .unwrap()
            .is_empty();
            let runs: Vec<Option<String>> = dirs.iter().map(|d| check_folder(d, "mine")).collect();
            // The top folder is marked new only once the subfolder is.
            if runs[1].as_deref() == Some("new") {
                assert_eq!(runs[0].as_deref(), Some("new"), "stopped after {stop} steps");
            }
            seen.insert(runs.clone());
            if finished {
                assert_eq!(runs, [Some("new".to_string()), Some("new".to_string())]);
                let hidden: Vec<_> = std::fs::read_dir(&dirs[1])
                    .unwrap()
                    .map(|e| e.unwrap().file_name().into_string().unwrap())
                    .filter(|n| n.starts_with('.') && n != LOCK_FILE)
                    .collect();
                assert!(hidden.is_empty(), "{hidden:?}");
                break;
            }
            stop += 1;
        }
        // 8 temporary files, the check that the folders are still there, 2 marker removals,
        // 6 renames, 2 stale removals, 2 markers.
        assert_eq!(stop, 21);
        let old = Some("old".to_string());
        let new = Some("new".to_string());
        assert!(seen.contains(&vec![old.clone(), old.clone()]));
        assert!(seen.contains(&vec![None, None]));
        assert!(seen.contains(&vec![new.clone(), None]));
        assert!(seen.contains(&vec![new.clone(), new.clone()]));
    }

    /// Old results in folders `a` and `b`, then a new commit of both during which `fault`
    /// changes `a` between staging and the first rename. The commit must fail with exit
    /// code 8 naming the folder, and leave `b` with its old result and no temporaries.
    fn fault_between_staging_and_commit(fault: impl Fn(&Path)) -> (tempfile::TempDir, Error) {
        let root = tempfile::tempdir().unwrap();
        let dirs = [root.path().join("a"), root.path().join("b")];
        let old = [result("old", &["a.csv"]), result("old", &["a.csv"])];
        commit_all(&[(dirs[0].clone(), &old[0]), (dirs[1].clone(), &old[1])]).unwrap();
        std::fs::write(dirs[1].join("notes.txt"), "mine").unwrap();
        let new = [result("new", &["a.csv", "b.csv"]), result("new", &["a.csv", "b.csv"])];
        let sets = [(dirs[0].clone(), &new[0]), (dirs[1].clone(), &new[1])];
        let mut steps = 0;
        let err = commit_steps(&sets, Wait::Fail, &mut || {
            steps += 1;
            if steps == 7 {
                // 6 temporaries staged: the folders change before the commit starts.
                fault(&dirs[0]);
            }
            true
        })
        .unwrap_err();
        assert_eq!(err.exit_code(), 8);
        assert!(
            err.to_string()
                .ends_with("/a: was removed or replaced while ngdctl was writing it"),
            "{err}"
        );
        assert_eq!(check_folder(&dirs[1], "mine").as_deref(), Some("old"));
        let hidden: Vec<String> = std::fs::read_dir(&dirs[1])
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.starts_with('.') && n != LOCK_FILE)
            .collect();
        assert!(hidden.is_empty(), "temporaries left: {hidden:?}");
        (root, err)
    }

    #[test]
    fn a_folder_removed_between_staging_and_commit_fails_and_the_others_keep_their_result() {
        let (root, _) = fault_between_staging_and_commit(|d| std::fs::remove_dir_all(d).unwrap());
        assert!(!root.path().join("a").exists(), "the removed folder was made again");
    }

    #[test]
    fn a_folder_replaced_by_a_file_between_staging_and_commit_fails_and_the_file_stays() {
        let (root, _) = fault_between_staging_and_commit(|d| {
            std::fs::remove_dir_all(d).unwrap();
            std::fs::write(d, "a user's file").unwrap();
        });
        assert_eq!(std::fs::read_to_string(root.path().join("a")).unwrap(), "a user's file");
    }

    #[test]
    fn a_folder_replaced_by_another_folder_between_staging_and_commit_fails() {
        let (root, _) = fault_between_staging_and_commit(|d| {
            std::fs::remove_dir_all(d).unwrap();
            std::fs::create_dir(d).unwrap();
        });
        let left: Vec<_> = std::fs::read_dir(root.path().join("a")).unwrap().collect();
        assert!(left.is_empty(), "wrote into the new folder: {left:?}");
    }

    #[test]
    fn the_marker_lists_every_other_file_with_its_size_and_sha256() {
        let mut fs = FileSet::new();
        fs.add("abc.csv", "abc");
        fs.add("empty.csv", "");
        let mut summary = serde_json::json!({"alpha": 0.018});
        fs.add_marker(&mut summary);
        // FIPS 180-2 test vectors.
        let want = serde_json::json!([
            {"file": "abc.csv", "bytes": 3,
             "sha256": "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"},
            {"file": "empty.csv", "bytes": 0,
             "sha256": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"},
        ]);
        assert_eq!(summary["checksums"], want);
        assert_eq!(
            summary["files"],
            serde_json::json!(["abc.csv", "empty.csv", "summary.json"])
        );
        let (name, bytes) = fs.files.last().unwrap();
        assert_eq!(name, MARKER);
        assert_eq!(serde_json::from_slice::<serde_json::Value>(bytes).unwrap(), summary);
    }

    #[test]
    fn temporaries_of_a_dead_process_are_removed_by_the_next_commit() {
        let dir = tempfile::tempdir().unwrap();
        // PIDs above the kernel's pid_max (2^22) never run.
        std::fs::write(dir.path().join(".a.csv.tmp-99999999"), "partial").unwrap();
        std::fs::write(dir.path().join(".other.tmp-99999999"), "not ours to judge").unwrap();
        let mut fs = FileSet::new();
        fs.add("a.csv", "1\n");
        fs.commit(dir.path()).unwrap();
        assert!(!dir.path().join(".a.csv.tmp-99999999").exists());
        assert!(dir.path().join(".other.tmp-99999999").exists());
    }

    #[test]
    fn a_marker_cannot_make_a_commit_delete_outside_its_folder() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("out");
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(root.path().join("precious"), "keep").unwrap();
        std::fs::write(dir.join(".hidden"), "keep").unwrap();
        let listed = ["../precious", ".hidden", "/etc/passwd", "", "."];
        std::fs::write(dir.join(MARKER), serde_json::json!({"files": listed}).to_string()).unwrap();
        result("new", &["a.csv"]).commit(&dir).unwrap();
        assert_eq!(std::fs::read_to_string(root.path().join("precious")).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(dir.join(".hidden")).unwrap(), "keep");
        assert!(Path::new("/etc/passwd").exists());
    }

    #[test]
    fn commit_into_a_file_fails_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("f");
        std::fs::write(&file, "keep").unwrap();
        let mut fs = FileSet::new();
        fs.add("x.csv", "1\n");
        let err = fs.commit(&file).unwrap_err();
        assert_eq!(err.exit_code(), 8);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    }

    #[test]
    fn a_failed_write_leaves_previous_results_untouched() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("x.csv"), "old").unwrap();
        std::fs::create_dir(dir.path().join("y.csv")).unwrap(); // a folder where a file must go
        let mut fs = FileSet::new();
        fs.add("x.csv", "new");
        fs.add("y.csv", "new");
        assert!(fs.commit(dir.path()).is_err());
        assert_eq!(std::fs::read_to_string(dir.path().join("x.csv")).unwrap(), "old");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n.to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }
}
