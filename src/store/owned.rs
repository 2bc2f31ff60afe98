//! The record of what a command other than `sweep` wrote into a folder
//! (`figures`' files, `tune`'s round folders): `DIR/.hexsweep-COMMAND.json`,
//! a list of names. As with a sweep's manifest, `--force` replaces only what
//! such a record accounts for; a file that merely has an output's name is
//! refused, before anything is written.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, IntegrityError};

/// What one command wrote into a folder, by name.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct OwnedRecord {
    /// The command that wrote them (`figures`, `tune`).
    pub command: String,
    /// The version of hexsweep that wrote the record.
    pub hexsweep_version: String,
    /// The names (in the folder, no path) of the files or folders it wrote.
    pub names: Vec<String>,
}

impl OwnedRecord {
    /// Whether the record accounts for `name`.
    pub fn owns(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }
}

/// The path of `command`'s record in `dir`.
pub fn record_path(dir: &Path, command: &str) -> PathBuf {
    dir.join(format!(".hexsweep-{command}.json"))
}

/// The record `command` left in `dir`: `Ok(None)` when there is none, an
/// integrity refusal when the file by that name is not such a record.
pub fn read_record(dir: &Path, command: &str) -> Result<Option<OwnedRecord>, IntegrityError> {
    let path = record_path(dir, command);
    let Some(text) = crate::store::manifest::read_record_text(&path)? else {
        return Ok(None);
    };
    match serde_json::from_str::<OwnedRecord>(&text) {
        Ok(r) if r.command == command => Ok(Some(r)),
        _ => Err(IntegrityError::new(
            path.display(),
            format!("is not a record of `hexsweep {command}`; it and the files it may name are left alone (remove it yourself to use this folder)"),
        )),
    }
}

/// Writes `command`'s record of `names` into `dir` (atomically).
pub fn write_record(dir: &Path, command: &str, names: &[String]) -> Result<(), Error> {
    let r = OwnedRecord {
        command: command.into(),
        hexsweep_version: env!("CARGO_PKG_VERSION").into(),
        names: names.to_vec(),
    };
    let path = record_path(dir, command);
    let text = serde_json::to_string_pretty(&r).map_err(|e| Error::output(&path, e))?;
    crate::store::atomic::write_atomic(&path, text.as_bytes())
}

/// The files of a finished or interrupted run's folder that hexsweep
/// accounts for (as `sweep --force` decides: its own manifest's files, the
/// fixed outputs, its progress record), for removing the whole folder; an
/// integrity refusal for a folder in use by another run, one whose results
/// no record of hexsweep accounts for, or one that holds anything else
/// (nothing is removed then).
pub fn run_outputs(dir: &Path) -> Result<Vec<PathBuf>, IntegrityError> {
    crate::store::lock::check_free(dir)?;
    let mut v = crate::store::outdir::previous_outputs(dir, &[])?;
    for f in [
        crate::store::chunked::PROGRESS,
        crate::store::chunked::PARTIAL,
    ] {
        let p = dir.join(f);
        if !v.contains(&p) {
            v.push(p);
        }
    }
    let rd = std::fs::read_dir(dir)
        .map_err(|e| IntegrityError::new(dir.display(), format!("unreadable: {e}")))?;
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let temporary = crate::store::atomic::temporary_target(&name)
            .is_some_and(crate::store::outdir::is_own_output);
        let file = e.file_type().is_ok_and(|t| t.is_file());
        let listed = v.contains(&e.path()) && file;
        if !(listed || temporary || name == crate::store::lock::LOCK_FILE) {
            return Err(IntegrityError::new(
                e.path().display(),
                "no record of hexsweep accounts for it; the folder it is in is not removed (remove it yourself)",
            ));
        }
    }
    Ok(v)
}

/// Removes a run's folder as `run_outputs` found it: those files (regular
/// files only), then the folder if that leaves it empty (a user's file in
/// it is kept, and so is the folder). Returns whether the folder is gone.
pub fn remove_run_folder(dir: &Path, files: &[PathBuf]) -> bool {
    for f in files {
        if std::fs::symlink_metadata(f).is_ok_and(|m| m.file_type().is_file()) {
            let _ = std::fs::remove_file(f);
        }
    }
    crate::store::outdir::remove_stale_temporaries(dir);
    std::fs::remove_dir(dir).is_ok() || !dir.exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_record_reads_back_and_a_foreign_file_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(read_record(dir.path(), "figures").unwrap(), None);
        write_record(dir.path(), "figures", &["fig03.png".into()]).unwrap();
        let r = read_record(dir.path(), "figures").unwrap().unwrap();
        assert!(r.owns("fig03.png") && !r.owns("fig04.png"));
        assert!(read_record(dir.path(), "tune").unwrap().is_none());
        std::fs::write(
            record_path(dir.path(), "tune"),
            "{\"command\": \"figures\"}",
        )
        .unwrap();
        assert!(read_record(dir.path(), "tune").is_err());
    }
}
