//! The output folder's policy: which files are this tool's, whether a folder
//! holds an earlier or interrupted run, what `--force` may delete (only
//! what this tool wrote and recognises), and atomic writes.

use crate::store::manifest::Manifest;
use std::path::{Path, PathBuf};

use crate::error::{Error, IntegrityError};
use crate::model::indices::INDEX_NAMES;
use crate::store::chunked;

const OUTPUTS: [&str; 5] = [
    "results.csv",
    "manifest.json",
    "pareto.csv",
    "pareto.png",
    "pareto.svg",
];

/// Whether `dir` holds the results of an earlier run.
pub fn holds_results(dir: &Path) -> bool {
    OUTPUTS[..2].iter().any(|f| dir.join(f).exists())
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
        || name
            .strip_prefix("animate-")
            .and_then(|n| n.strip_suffix(".gif"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
}

/// The manifest of `dir` when it is one this tool wrote (one that parses as
/// a `Manifest` of a known `command`): `Ok(None)` when there is none,
/// an integrity refusal when there is another file by that name.
pub fn own_manifest(dir: &Path) -> Result<Option<Manifest>, IntegrityError> {
    let path = dir.join("manifest.json");
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(IntegrityError::new(
                path.display(),
                format!("unreadable: {e}"),
            ))
        }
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
pub fn previous_outputs(dir: &Path, keep: &[PathBuf]) -> Result<Vec<PathBuf>, IntegrityError> {
    let manifest = own_manifest(dir)?;
    let progress = chunked::read_progress(dir).ok().flatten();
    if manifest.is_none() && progress.is_none() && dir.join("results.csv").exists() {
        return Err(IntegrityError::new(
            dir.join("results.csv").display(),
            "no manifest.json or progress.json of hexsweep accounts for it; --force will not delete it (remove it yourself)",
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
            message:
                "holds an interrupted run (continue it with --resume, or replace it with --force)"
                    .into(),
        });
    }
    if holds_results(dir) && !force {
        return Err(Error::Input {
            path: dir.display().to_string(),
            message: "holds the results of an earlier run (use --force to replace them)".into(),
        });
    }
    Ok(())
}

/// A shard's parent folder must not hold the results of an unsharded run
/// (a later `merge` would replace them).
pub fn check_shard_parent(base: &Path) -> Result<(), IntegrityError> {
    let m = own_manifest(base)?;
    let merged = m.as_ref().is_some_and(|m| m.command == "merge");
    if !merged
        && (m.is_some()
            || base.join("results.csv").exists()
            || base.join(chunked::PROGRESS).exists())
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
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut Vec<u8>) -> Result<(), String>,
) -> Result<(), Error> {
    let mut bytes = Vec::new();
    write(&mut bytes).map_err(|e| Error::io(path, e))?;
    chunked::write_atomic(path, &bytes).map_err(|e| Error::io(path, e))
}

/// The temporary name a streamed file is written under before it is
/// renamed into place (recognised as this tool's, so a kill mid-write
/// leaves nothing foreign behind).
pub fn temporary_name(path: &Path) -> PathBuf {
    path.with_extension("tmp")
}

/// Writes `path` atomically, streaming: `write` fills a buffered temporary
/// file, which is synced and renamed into place; on any error it is
/// removed, and nothing is at `path` that was not complete.
pub fn write_streamed(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> Result<(), Error>,
) -> Result<(), Error> {
    use std::io::Write;
    let tmp = temporary_name(path);
    let done = (|| {
        let f = std::fs::File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut w = std::io::BufWriter::new(f);
        write(&mut w)?;
        w.flush().map_err(|e| Error::io(&tmp, e))?;
        let f = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        f.sync_all().map_err(|e| Error::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    } else if let Some(dir) = path.parent() {
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    done
}
