//! The output folder's policy: which files are this tool's, whether a folder
//! holds an earlier or interrupted run, what `--force` may delete (only
//! what this tool wrote and recognises), and atomic writes.

use crate::store::manifest::Manifest;
use std::path::{Path, PathBuf};

use crate::error::{Arg, Error, IntegrityError};
use crate::model::indices::INDEX_NAMES;
use crate::store::chunked;

const OUTPUTS: [&str; 6] = [
    "results.csv",
    "results.parquet",
    "manifest.json",
    "pareto.csv",
    "pareto.png",
    "pareto.svg",
];

use crate::store::mark::MERGE_MARK;

/// What a folder holding an interrupted run says: continue it, or replace it.
pub(crate) fn interrupted_here() -> crate::error::Text {
    crate::error::text!(
        "holds an interrupted run (continue it with ",
        Arg::Resume,
        ", or replace it with ",
        Arg::Force,
        ")"
    )
}

/// Whether `dir` holds the results of an earlier run.
pub(crate) fn holds_results(dir: &Path) -> bool {
    OUTPUTS[..3].iter().any(|f| dir.join(f).exists())
}

/// The results file of `dir` that is there (`results.csv` before
/// `results.parquet`), if any.
pub(crate) fn results_file_in(dir: &Path) -> Option<PathBuf> {
    OUTPUTS[..2]
        .iter()
        .map(|f| dir.join(f))
        .find(|p| p.exists())
}

/// Whether a file name is one that this tool writes into an output folder.
pub fn is_own_output(name: &str) -> bool {
    OUTPUTS.contains(&name)
        || INDEX_NAMES
            .iter()
            .any(|n| name == format!("{n}.png") || name == format!("{n}.svg"))
        || name == chunked::PARTIAL
        || name == chunked::PROGRESS
        || name == "results.tmp"
        || name == MERGE_MARK
        || crate::store::atomic::temporary_target(name).is_some_and(is_own_output)
        || name
            .strip_prefix("animate-")
            .and_then(|n| n.strip_suffix(".gif"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// The manifest of `dir` when it is one this tool wrote (one that parses as
/// a `Manifest` of a known `command`): `Ok(None)` when there is none,
/// an integrity refusal when there is another file by that name.
pub(crate) fn own_manifest(dir: &Path) -> Result<Option<Manifest>, IntegrityError> {
    let path = dir.join("manifest.json");
    let Some(text) = crate::store::manifest::read_record_text(&path)? else {
        return Ok(None);
    };
    match Manifest::parse(&text) {
        Ok(m) if Manifest::COMMANDS.contains(&m.command.as_str()) => Ok(Some(m)),
        _ => Err(IntegrityError::new(
            path.display(),
            "was not written by hexsweep; it and the files it may list are left alone (remove them yourself to use this folder)",
        )),
    }
}

/// The files of an earlier run that `--force` may delete: the fixed outputs
/// and those its (own) manifest lists, but only names this tool writes, and
/// never the files of the job being run (its config or points file).
pub(crate) fn previous_outputs(
    dir: &Path,
    keep: &[PathBuf],
) -> Result<Vec<PathBuf>, IntegrityError> {
    let manifest = own_manifest(dir)?;
    let progress = chunked::read_progress(dir).ok().flatten();
    let results = results_file_in(dir);
    if let (None, None, Some(results)) = (&manifest, &progress, &results) {
        if crate::store::mark::merge_mark_accounts(dir) {
            return Err(IntegrityError::new(
                dir.display(),
                crate::error::text!(
                    crate::store::mark::merge_again(dir),
                    "; ",
                    Arg::Force,
                    " will not delete it"
                ),
            ));
        }
        return Err(IntegrityError::new(
            results.display(),
            crate::error::text!(
                "no manifest.json or progress.json of hexsweep accounts for it; ",
                Arg::Force,
                " will not delete it (remove it yourself)"
            ),
        ));
    }
    let mut names: Vec<String> = OUTPUTS.iter().map(|f| f.to_string()).collect();
    if let Some(m) = &manifest {
        names.extend(m.files.iter().cloned());
    }
    let keep: Vec<PathBuf> = keep.iter().filter_map(|k| k.canonicalize().ok()).collect();
    let mut v = Vec::new();
    for n in names {
        if !is_own_output(&n) {
            continue;
        }
        let p = dir.join(&n);
        if p.canonicalize().is_ok_and(|c| keep.contains(&c)) {
            continue;
        }
        if !v.contains(&p) {
            v.push(p);
        }
    }
    Ok(v)
}

/// Checks the output directory before anything runs: an existing directory
/// with results, or with an interrupted run, is refused unless `force`.
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "exists and is not a directory".into(),
        });
    }
    if !force && dir.join(chunked::PROGRESS).exists() {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: interrupted_here(),
        });
    }
    if holds_results(dir) && !force {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: crate::error::text!(
                "holds the results of an earlier run (use ",
                Arg::Force,
                " to replace them)"
            ),
        });
    }
    Ok(())
}

/// `--resume` of a folder holding a finished run: `AlreadyComplete` when it
/// is this very run (the same fingerprint, the same shard, and a
/// results.csv that matches its checksum), else an integrity refusal that
/// names what the folder holds.
pub(crate) fn check_finished(
    dir: &Path,
    fp: &str,
    shard: Option<crate::store::shard::Shard>,
    total: usize,
) -> Error {
    let m = match Manifest::read(dir) {
        Ok(m) if m.config_hash == fp => m,
        Ok(_) => {
            return IntegrityError::new(
                dir.display(),
                crate::error::text!(
                    "holds the complete results of a different config or sweep; ",
                    Arg::Resume,
                    " refuses it (use ",
                    Arg::Force,
                    " to replace them)"
                ),
            )
            .into()
        }
        // not "another config": what it is cannot be told
        Err(e) => {
            return IntegrityError::new(
                dir.display(),
                crate::error::text!(
                    "holds results whose manifest.json cannot be read, so ",
                    Arg::Resume,
                    format!(" cannot tell whether they are this run's: {e}")
                ),
            )
            .into()
        }
    };
    let want = shard.map(|sh| {
        let ids = sh.range(total);
        crate::store::manifest::ShardRecord {
            index: sh.index,
            count: sh.count,
            ids: [ids.start, ids.end],
        }
    });
    if m.shard != want {
        let held = |s: &Option<crate::store::manifest::ShardRecord>| match s {
            Some(s) => format!(
                "shard {}/{} (ids {}..{} of {total})",
                s.index, s.count, s.ids[0], s.ids[1]
            ),
            None => format!("the whole sweep (ids 0..{total})"),
        };
        return IntegrityError::new(
            dir.display(),
            crate::error::text!(
                format!(
                    "holds the finished results of {} of this sweep, not {}: nothing to resume here (for a shard, pass ",
                    held(&m.shard),
                    held(&want)
                ),
                (Arg::Shard, "K/N"),
                " and the parent folder as ",
                Arg::Out,
                ")"
            ),
        )
        .into();
    }
    match crate::store::manifest::verify_results(dir, &m) {
        Ok(()) => Error::AlreadyComplete(dir.display().to_string()),
        Err(e) => e,
    }
}

/// A shard's parent folder must not hold the results of an unsharded run
/// (a later `merge` would replace them).
pub(crate) fn check_shard_parent(base: &Path) -> Result<(), IntegrityError> {
    let m = own_manifest(base)?;
    let merged = match &m {
        Some(m) => m.command == "merge",
        // a merge stopped before its manifest
        None => base.join(MERGE_MARK).is_file() && crate::store::mark::merge_mark_accounts(base),
    };
    if !merged
        && (m.is_some() || results_file_in(base).is_some() || base.join(chunked::PROGRESS).exists())
    {
        return Err(IntegrityError::new(
            base.display(),
            "holds the results of an unsharded run; its shards (and their merge) would replace them: give the shards a folder of their own",
        ));
    }
    Ok(())
}

/// Writes `path` atomically: `write` fills a buffer that `chunked::write_atomic`
/// puts in place (temporary file, fsync, rename).
pub(crate) fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut Vec<u8>) -> Result<(), String>,
) -> Result<(), Error> {
    let mut bytes = Vec::new();
    write(&mut bytes).map_err(|e| Error::output(path, e))?;
    crate::store::atomic::write_atomic(path, &bytes)
}

/// Writes `path` atomically, streaming: `write` fills a buffered temporary
/// file (a fresh name, created exclusively: `store::atomic`), which is
/// synced and renamed into place; on any error it is removed, and nothing
/// is at `path` that was not complete. Only a regular file is replaced.
pub(crate) fn write_streamed(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<(), Error>,
) -> Result<(), Error> {
    crate::store::atomic::write_with(path, |w, _| write(w))
}

/// Removes the temporary files this tool left in `dir` (a process killed
/// mid-write): `.NAME.<pid>.<random>.tmp` of a name it writes. Call it
/// only with the folder's lock held (no other run is writing them).
pub(crate) fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let own = crate::store::atomic::temporary_target(&name).is_some_and(is_own_output);
        if own && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
