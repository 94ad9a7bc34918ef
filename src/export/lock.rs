//! Advisory locks that serialise the writers of a result folder.
//!
//! Every result folder (one whose file set has a `summary.json`) has a lock file,
//! [`LOCK_FILE`], inside it. A commit takes an exclusive advisory lock on it (`flock` on
//! Unix, `LockFileEx` on Windows, through the `fs4` crate) before it stages anything and
//! holds it until the last rename, so two ngdctl processes writing the same folder take
//! turns instead of interleaving their renames. The lock belongs to the open file: the
//! kernel releases it when the process exits or is killed, so a dead writer never blocks
//! the next one, and the file itself stays (removing it would let two writers lock two
//! different files of the same name).
//!
//! A commit of several folders locks them in one fixed order, their canonical paths
//! sorted, so that two commits sharing folders cannot each hold one the other waits for.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};

/// The lock file inside every result folder (hidden, never listed in `summary.json`).
pub const LOCK_FILE: &str = ".ngdctl.lock";

/// What a commit does when another process holds a folder's lock.
#[derive(Clone, Copy)]
pub enum Wait<'a> {
    /// Waits until the lock is free; the function is called once, with the folder, before
    /// the first wait (the command line prints "waiting for …").
    Block(&'a dyn Fn(&Path)),
    /// Fails at once with an output error (exit code 8): `--no-wait`.
    Fail,
}

impl Wait<'_> {
    /// Waits silently.
    pub const QUIET: Wait<'static> = Wait::Block(&silent);
}

/// The notice of [`Wait::QUIET`]: none.
fn silent(_: &Path) {}

/// An exclusive lock on one folder, held until dropped or until the process ends.
#[derive(Debug)]
pub struct FolderLock {
    /// The folder as the caller named it (for messages).
    dir: PathBuf,
    /// The open lock file; closing it releases the lock.
    file: File,
}

impl FolderLock {
    /// Fails with an output error unless `dir` is still a folder whose lock file is the
    /// one this lock holds: a folder removed, or replaced by a file or another folder,
    /// since it was locked is not written into.
    pub fn check(&self) -> Result<()> {
        let moved = || Error::output(&self.dir, "was removed or replaced while ngdctl was writing it");
        if !self.dir.is_dir() {
            return Err(moved());
        }
        match same_file(&self.file, &self.dir.join(LOCK_FILE)) {
            true => Ok(()),
            false => Err(moved()),
        }
    }
}

/// Locks every folder of `dirs` (which must exist), in the order of their canonical
/// paths, each once however often it is listed. With [`Wait::Block`] the notice is given
/// at most once, for the first folder that is busy.
pub fn lock_all(dirs: &[&Path], wait: Wait) -> Result<Vec<FolderLock>> {
    let mut keyed = Vec::new();
    for dir in dirs {
        let key = std::fs::canonicalize(dir).map_err(|e| Error::output(dir, format!("cannot resolve: {e}")))?;
        keyed.push((key, *dir));
    }
    keyed.sort();
    keyed.dedup_by(|a, b| a.0 == b.0);
    let mut noticed = false;
    let mut locks = Vec::with_capacity(keyed.len());
    for (_, dir) in keyed {
        locks.push(lock(dir, wait, &mut noticed)?);
    }
    // Released in reverse order (a Vec drops front to back): a folder's subfolders before
    // the folder, so a writer that takes the folder next never waits for a subfolder.
    locks.reverse();
    Ok(locks)
}

/// Locks one folder. If the lock file was replaced while this process waited for it
/// (the folder removed and made again by another run), the new one is locked instead.
fn lock(dir: &Path, wait: Wait, noticed: &mut bool) -> Result<FolderLock> {
    let path = dir.join(LOCK_FILE);
    loop {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| Error::output(&path, format!("cannot open the lock file: {e}")))?;
        match fs4::FileExt::try_lock(&file) {
            Ok(()) => {}
            Err(fs4::TryLockError::WouldBlock) => match wait {
                Wait::Fail => return Err(Error::output(dir, "another ngdctl is writing it (--no-wait)")),
                Wait::Block(notice) => {
                    if !std::mem::replace(noticed, true) {
                        notice(dir);
                    }
                    fs4::FileExt::lock(&file).map_err(|e| Error::output(&path, format!("cannot lock: {e}")))?;
                }
            },
            Err(fs4::TryLockError::Error(e)) => return Err(Error::output(&path, format!("cannot lock: {e}"))),
        }
        if same_file(&file, &path) {
            return Ok(FolderLock {
                dir: dir.to_path_buf(),
                file,
            });
        }
    }
}

/// Whether `path` names the open file `file` (same device and inode).
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Whether `path` still exists (elsewhere an open file cannot be removed or replaced).
#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.is_file()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_lock_makes_a_no_wait_lock_fail_and_a_waiting_one_give_one_notice() {
        let root = tempfile::tempdir().unwrap();
        let (a, b) = (root.path().join("a"), root.path().join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        let held = lock_all(&[&b], Wait::Fail).unwrap();
        let err = lock_all(&[&a, &b], Wait::Fail).unwrap_err();
        assert_eq!(err.exit_code(), 8);
        assert!(
            err.to_string().ends_with("b: another ngdctl is writing it (--no-wait)"),
            "{err}"
        );
        let notices = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|s| {
            let waiter = s.spawn(|| {
                let record = |d: &Path| notices.lock().unwrap().push(d.to_path_buf());
                lock_all(&[&b, &a, &b], Wait::Block(&record)).map(|l| l.len())
            });
            while notices.lock().unwrap().is_empty() {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            assert!(!waiter.is_finished(), "took a held lock");
            drop(held);
            assert_eq!(waiter.join().unwrap().unwrap(), 2, "each folder locked once");
        });
        assert_eq!(*notices.lock().unwrap(), [b]);
    }

    #[test]
    fn folders_are_locked_in_canonical_order_so_a_waiting_commit_holds_nothing_else() {
        // Two commits of {a, b} listing them in opposite orders cannot deadlock: both lock
        // a first. Here a is held, and a commit listing [b, a] must wait for a without
        // having taken b (listed order would take b and then wait: a deadlock with a
        // commit of [a, b]).
        let root = tempfile::tempdir().unwrap();
        let (a, b) = (root.path().join("a"), root.path().join("b"));
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        let held = lock_all(&[&a], Wait::Fail).unwrap();
        let waiting_for = std::sync::Mutex::new(None);
        std::thread::scope(|s| {
            let waiter = s.spawn(|| {
                let record = |d: &Path| *waiting_for.lock().unwrap() = Some(d.to_path_buf());
                lock_all(&[&b, &a], Wait::Block(&record)).map(|l| l.len())
            });
            while waiting_for.lock().unwrap().is_none() {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            let b_free = lock_all(&[&b], Wait::Fail).map(drop);
            drop(held);
            assert_eq!(waiter.join().unwrap().unwrap(), 2);
            assert_eq!(waiting_for.lock().unwrap().as_deref(), Some(a.as_path()));
            b_free.expect("the commit waiting for a holds b");
        });
    }

    #[test]
    fn a_lock_file_that_cannot_be_opened_is_an_output_error() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join(LOCK_FILE)).unwrap(); // unopenable, even for root
        let err = lock_all(&[dir.path()], Wait::QUIET).unwrap_err();
        assert_eq!(err.exit_code(), 8);
        assert!(
            err.to_string().contains(".ngdctl.lock: cannot open the lock file"),
            "{err}"
        );
    }

    #[test]
    fn a_removed_folder_fails_the_check() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("d");
        std::fs::create_dir(&dir).unwrap();
        let locks = lock_all(&[&dir], Wait::Fail).unwrap();
        locks[0].check().unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::create_dir(&dir).unwrap();
        let err = locks[0].check().unwrap_err();
        assert!(err
            .to_string()
            .ends_with("was removed or replaced while ngdctl was writing it"));
    }
}
