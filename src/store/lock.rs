//! An exclusive advisory lock on an output folder, held for a whole run, so
//! that two runs (or a run and a merge) never write into one folder at once.
//!
//! The lock is `DIR/.hexsweep.lock`, locked with the operating system's
//! advisory file lock (`File::try_lock`: `flock` on Unix, `LockFileEx` on
//! Windows) and holding the holder's pid. The lock dies with the process
//! (a `kill -9` included), so a stale file never blocks a later run; the file
//! is removed when the run ends.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::IntegrityError;

/// The lock file's name inside the folder.
pub(crate) const LOCK_FILE: &str = ".hexsweep.lock";

/// A held lock; released (and its file removed) on drop.
#[derive(Debug)]
pub struct DirLock {
    file: Option<File>,
    path: PathBuf,
}

fn same_file(a: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (a.metadata(), std::fs::metadata(path)) {
            (Ok(x), Ok(y)) => x.ino() == y.ino() && x.dev() == y.dev(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = a;
        path.exists()
    }
}

/// Takes the lock of `dir` (which must exist), or refuses with the pid of
/// the process that holds it.
pub fn lock_dir(dir: &Path) -> Result<DirLock, IntegrityError> {
    let path = dir.join(LOCK_FILE);
    let fail = |e: std::io::Error| IntegrityError::new(path.display(), format!("cannot lock: {e}"));
    for _ in 0..8 {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(fail)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                let holder = text.trim();
                return Err(IntegrityError::new(
                    dir.display(),
                    format!(
                        "in use by another hexsweep run (pid {}); wait for it to end, or stop it",
                        if holder.is_empty() { "unknown" } else { holder }
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(fail(e)),
        }
        // the holder before us may have removed the file as we opened it
        if !same_file(&file, &path) {
            continue;
        }
        file.set_len(0).map_err(fail)?;
        file.seek(SeekFrom::Start(0)).map_err(fail)?;
        write!(file, "{}", std::process::id()).map_err(fail)?;
        let _ = file.sync_all();
        return Ok(DirLock {
            file: Some(file),
            path,
        });
    }
    Err(IntegrityError::new(
        dir.display(),
        "cannot lock: the lock file keeps changing",
    ))
}

/// Refuses when another process holds the lock of `dir` (a run in
/// progress there); takes and releases it otherwise.
pub fn check_free(dir: &Path) -> Result<(), IntegrityError> {
    if dir.is_dir() && dir.join(LOCK_FILE).exists() {
        lock_dir(dir).map(drop)
    } else {
        Ok(())
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // removed while still held, so no other process can have locked it
        let _ = std::fs::remove_file(&self.path);
        drop(self.file.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_with_the_holder_pid_and_released_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let l = lock_dir(dir.path()).unwrap();
        let e = lock_dir(dir.path()).unwrap_err().to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
        drop(l);
        assert!(!dir.path().join(LOCK_FILE).exists());
        let _again = lock_dir(dir.path()).unwrap();
    }
}
