//! Writing a file in place of another, safely: a temporary file under a
//! name no user file has (`.NAME.<pid>.<random>.tmp`, created exclusively,
//! so an existing file is never opened for truncation), fsynced, then
//! renamed over `NAME`; and only a regular file (or nothing) is ever
//! replaced (a device, pipe, socket, folder or link is refused).

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::Error;

/// Refuses to replace `path` unless it is a regular file or absent:
/// renaming over a device node, a pipe or a link would replace it with a
/// regular file. Bad input (exit 2) naming the path.
pub fn check_replaceable(path: &Path) -> Result<(), Error> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Error::io(path, e)),
        Ok(m) if m.file_type().is_file() => Ok(()),
        Ok(m) => Err(Error::input(
            path,
            format!(
                "is {}, not a regular file: hexsweep replaces only regular files (choose another name)",
                kind_of(&m.file_type())
            ),
        )),
    }
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_fifo() {
            return "a pipe";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "something else"
    }
}

fn random_word() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed));
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.finish()
}

/// A fresh temporary name beside `path`: `.NAME.<pid>.<random>.tmp`.
pub(crate) fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(
        ".{name}.{}.{:016x}.tmp",
        std::process::id(),
        random_word()
    ))
}

/// The name a temporary file of `temporary_name` stands for (`NAME`), if
/// `file` is one.
pub(crate) fn temporary_target(file: &str) -> Option<&str> {
    let rest = file.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (rest, random) = rest.rsplit_once('.')?;
    let (name, pid) = rest.rsplit_once('.')?;
    let ok = random.len() == 16
        && random.bytes().all(|b| b.is_ascii_hexdigit())
        && !pid.is_empty()
        && pid.bytes().all(|b| b.is_ascii_digit())
        && !name.is_empty();
    ok.then_some(name)
}

/// Creates a temporary file beside `path`, exclusively (never an existing
/// file): the file and its name.
pub(crate) fn create_temporary(path: &Path) -> Result<(File, PathBuf), Error> {
    let mut last = None;
    for _ in 0..16 {
        let tmp = temporary_name(path);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((f, tmp)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => {
                check_folder(path)?;
                return Err(Error::io(path, e));
            }
        }
    }
    Err(Error::output(
        path,
        format!("no free temporary name beside it: {}", last.expect("a try")),
    ))
}

/// Refuses a file to be written whose folder does not exist: bad input
/// (exit 2) naming `path` as given and the missing folder (never the
/// temporary file that could not be made beside it).
pub fn check_folder(path: &Path) -> Result<(), Error> {
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(parent) if !parent.is_dir() => Err(Error::input(
            path,
            format!(
                "its folder {} {} (create it first, or choose another path)",
                parent.display(),
                if parent.exists() {
                    "is not a folder"
                } else {
                    "does not exist"
                }
            ),
        )),
        _ => Ok(()),
    }
}

fn sync_dir(path: &Path) {
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
}

/// Writes `path` atomically: `write` fills a temporary file (created
/// exclusively), which is fsynced and renamed over `path`; on any error it
/// is removed, and `path` is as it was. Only a regular file is replaced.
pub fn write_with<W>(path: &Path, write: W) -> Result<(), Error>
where
    W: FnOnce(&mut std::io::BufWriter<File>, &Path) -> Result<(), Error>,
{
    check_replaceable(path)?;
    let (f, tmp) = create_temporary(path)?;
    let done = (|| {
        let mut w = std::io::BufWriter::new(f);
        write(&mut w, &tmp)?;
        w.flush().map_err(|e| Error::io(&tmp, e))?;
        let f = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(&tmp, e))?;
        drop(f);
        // checked again: it may have been replaced while we wrote
        check_replaceable(path)?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    } else {
        sync_dir(path);
    }
    done
}

/// Writes `bytes` to `path` atomically (as `write_with`).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_with(path, |w, tmp| {
        w.write_all(bytes).map_err(|e| Error::io(tmp, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_are_fresh_and_recognised() {
        let a = temporary_name(Path::new("d/results.csv"));
        let b = temporary_name(Path::new("d/results.csv"));
        assert_ne!(a, b);
        let name = a.file_name().unwrap().to_str().unwrap();
        assert!(name.starts_with(".results.csv.") && name.ends_with(".tmp"));
        assert_eq!(temporary_target(name), Some("results.csv"));
        for odd in ["results.tmp", ".x.tmp", ".x.12.zz.tmp", "x.csv.part"] {
            assert_eq!(temporary_target(odd), None, "{odd}");
        }
    }

    #[test]
    fn only_a_regular_file_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert_eq!(write_atomic(&sub, b"x").unwrap_err().exit_code(), 2);
        // nothing but the two names is left
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
