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
    /// The folder, canonical (its entry in `HELD`).
    dir: PathBuf,
}

/// The locks this process holds: the folder (canonical), the thread that
/// took it, and the lock file's identity (device and inode on Unix).
type Held = Vec<(PathBuf, std::thread::ThreadId, (u64, u64))>;

static HELD: std::sync::Mutex<Held> = std::sync::Mutex::new(Vec::new());

fn held() -> std::sync::MutexGuard<'static, Held> {
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

/// The identity of an open file (device, inode; 0 where the system has none).
fn identity(f: &File) -> (u64, u64) {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        f.metadata().map_or((0, 0), |m| (m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = f;
        (0, 0)
    }
}

/// The identity of the file at `path`, None when there is none.
fn identity_at(path: &Path) -> Option<(u64, u64)> {
    let m = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        Some((0, 0))
    }
}

/// Before a run publishes into `dir` (renames its results into place,
/// writes its manifest): when this thread holds the lock of `dir`, its
/// file must still be there and be the file it locked. A lock removed (or
/// replaced) while held lets another run into the folder, so nothing is
/// published: an integrity refusal (exit 3). A folder this thread did not
/// lock is not checked.
pub fn check_held(dir: &Path) -> Result<(), IntegrityError> {
    let Ok(canon) = dir.canonicalize() else {
        return Ok(());
    };
    let me = std::thread::current().id();
    let want = held()
        .iter()
        .find(|(d, t, _)| *d == canon && *t == me)
        .map(|(_, _, id)| *id);
    let Some(want) = want else {
        return Ok(());
    };
    if identity_at(&dir.join(LOCK_FILE)) == Some(want) {
        return Ok(());
    }
    Err(IntegrityError::new(
        dir.join(LOCK_FILE).display(),
        crate::error::text!(
            "was removed or replaced while this run held it: another run may be writing into the folder; nothing is published (make sure no other hexsweep runs there, then run again with ",
            crate::error::Arg::Resume,
            ")"
        ),
    ))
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
        let canon = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
        held().push((canon.clone(), std::thread::current().id(), identity(&file)));
        return Ok(DirLock {
            file: Some(file),
            path,
            dir: canon,
        });
    }
    Err(IntegrityError::new(
        dir.display(),
        "cannot lock: the lock file keeps changing",
    ))
}

/// Refuses when another process holds the lock of `dir` (a run in
/// progress there). Writes nothing: a stale lock file is left as it is.
pub fn check_free(dir: &Path) -> Result<(), IntegrityError> {
    match holder(dir) {
        None => Ok(()),
        Some(pid) => Err(IntegrityError::new(
            dir.display(),
            format!("in use by another hexsweep run (pid {pid}); wait for it to end, or stop it"),
        )),
    }
}

/// The pid (as its lock file says, or `unknown`) of the process that holds
/// the lock of `dir`, or None when none does. Read-only: the file is opened
/// for reading and locked shared for an instant, so a stale file stays.
pub fn holder(dir: &Path) -> Option<String> {
    let mut file = File::open(dir.join(LOCK_FILE)).ok()?;
    match file.try_lock_shared() {
        Ok(()) => None,
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = file.read_to_string(&mut text);
            let pid = text.trim();
            Some(if pid.is_empty() {
                "unknown".into()
            } else {
                pid.to_string()
            })
        }
        Err(std::fs::TryLockError::Error(_)) => None,
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        if let Some(file) = &self.file {
            let id = identity(file);
            held().retain(|(d, _, i)| !(*d == self.dir && *i == id));
            // removed while still held, so no other process can have
            // locked it; a file that is no longer ours (ours was removed,
            // another run's took its place) is left to its holder
            if same_file(file, &self.path) {
                let _ = std::fs::remove_file(&self.path);
            }
        }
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

    #[test]
    fn a_lock_removed_while_held_is_noticed_and_another_runs_lock_is_left() {
        let dir = tempfile::tempdir().unwrap();
        let l = lock_dir(dir.path()).unwrap();
        check_held(dir.path()).unwrap();
        std::fs::remove_file(dir.path().join(LOCK_FILE)).unwrap();
        let e = check_held(dir.path()).unwrap_err().to_string();
        assert!(e.contains("removed or replaced"), "{e}");
        // another holder's file in its place: still not ours, and ours, dropped, leaves it
        std::fs::write(dir.path().join(LOCK_FILE), "123").unwrap();
        assert!(check_held(dir.path()).is_err());
        drop(l);
        assert!(dir.path().join(LOCK_FILE).exists());
        check_held(dir.path()).unwrap();
    }
}
