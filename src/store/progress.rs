//! The progress record of a chunked run (`progress.json`, `store::chunked`):
//! how much of the partial file is durable and proven (its length and
//! SHA-256 at each chunk boundary), which engine made which ids, and once
//! the run is complete, the results file it published; read, proven
//! against the partial file, and removed when the run's outputs are
//! durable.

use std::fs::{self, File};
use std::io::{BufReader, Read};
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{Arg, Error, IntegrityError};
use crate::store::columnar::Format;
use crate::store::sink::Segment;

/// The progress record.
pub(crate) const PROGRESS: &str = "progress.json";

/// A chunk boundary: the partial file's first `bytes` bytes (hash `sha256`)
/// hold the header and the rows of the first `done` instances.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct Checkpoint {
    pub done: usize,
    pub bytes: u64,
    pub(crate) sha256: String,
}

/// The durable progress of a run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct ProgressRecord {
    /// Fingerprint of what is being run (config hash); a resume must match.
    pub fingerprint: String,
    /// Instances in the whole run.
    pub total: usize,
    /// Instances whose rows are durable in the partial file.
    pub done: usize,
    /// Byte length of the partial file holding exactly those rows.
    pub bytes: u64,
    /// SHA-256 of those bytes.
    #[serde(default)]
    pub(crate) sha256: String,
    /// The engine (backend and precision) the run was started on.
    #[serde(default)]
    pub engine: String,
    /// Earlier boundaries (the first is the header), thinned to at most
    /// `MAX_CHECKPOINTS`.
    #[serde(default)]
    pub(crate) checkpoints: Vec<Checkpoint>,
    /// Which engine computed which ids.
    #[serde(default)]
    pub segments: Vec<Segment>,
    /// `results.csv` is in place and verified; the caller's outputs are not
    /// yet written.
    #[serde(default)]
    pub complete: bool,
    /// What the run sweeps, for readers of a folder in progress (`serve`):
    /// `{"sweep", "swept_keys", "config"}` as its manifest will hold them.
    #[serde(default, skip_serializing_if = "serde_json::Value::is_null")]
    pub plan: serde_json::Value,
    /// The format of the results table the run publishes (a record of an
    /// earlier version: CSV).
    #[serde(default, skip_serializing_if = "is_csv")]
    pub format: Format,
    /// The published results.parquet (`Format::Parquet`): its length and
    /// SHA-256, recorded once it was written from the verified partial
    /// file, before that was removed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) columnar: Option<Published>,
}

fn is_csv(f: &Format) -> bool {
    *f == Format::Csv
}

/// A published results file: its length and SHA-256.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct Published {
    pub bytes: u64,
    pub sha256: String,
}

/// Boundaries kept in a record (older ones are thinned out, every other).
pub(crate) const MAX_CHECKPOINTS: usize = 512;

pub(super) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::io(path, source)
}

pub(super) fn hex(d: impl AsRef<[u8]>) -> String {
    d.as_ref().iter().map(|b| format!("{b:02x}")).collect()
}

pub(super) fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Reads the progress record of `dir`, if any. A record that is there but
/// cannot be read (empty, truncated, garbage, a field missing, as in a
/// record of another version) is an integrity refusal naming the file:
/// nothing can be proven from it, so nothing may be kept or deleted by it.
pub(crate) fn read_progress(dir: &Path) -> Result<Option<ProgressRecord>, Error> {
    let path = dir.join(PROGRESS);
    match fs::read(&path) {
        Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| {
            IntegrityError::new(
                path.display(),
                crate::error::text!(
                    format!("unreadable progress record ({}): what the folder holds cannot be proven; nothing was changed (move the folder's files away, or replace the run with ", crate::error::one_line(&e.to_string())),
                    Arg::Force,
                    ")"
                ),
            )
            .into()
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IntegrityError::new(path.display(), format!("unreadable progress record: {e}")).into()),
    }
}

/// The SHA-256 of a complete run's results file (`results.csv`, or the
/// `results.parquet` written from it), as its record (written when the
/// file was verified and put in place) says.
pub(crate) fn completed_checksum(dir: &Path) -> Result<Option<String>, Error> {
    Ok(read_progress(dir)?
        .filter(|r| r.complete && !r.sha256.is_empty())
        .map(|r| match r.columnar {
            Some(p) => p.sha256,
            None => r.sha256,
        }))
}

/// Removes the progress record once the caller's outputs are durable: the
/// run is then complete.
pub fn finish(dir: &Path) -> Result<(), Error> {
    let p = dir.join(PROGRESS);
    match fs::remove_file(&p) {
        Ok(()) => {
            sync_dir(dir);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io(&p)(e)),
    }
}

/// The longest prefix of `path` that a record proves: hashes the file and
/// returns the last boundary (of the record's checkpoints and its end)
/// whose length and hash match, with the hasher state at that point.
pub(super) fn proven_prefix(
    path: &Path,
    rec: &ProgressRecord,
) -> Result<Option<(Checkpoint, Sha256)>, Error> {
    let mut bounds: Vec<Checkpoint> = rec.checkpoints.clone();
    if !rec.sha256.is_empty() {
        bounds.push(Checkpoint {
            done: rec.done,
            bytes: rec.bytes,
            sha256: rec.sha256.clone(),
        });
    }
    bounds.sort_by_key(|c| c.bytes);
    bounds.dedup();
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io(path)(e)),
    };
    let len = file.metadata().map_err(io(path))?.len();
    let mut rd = BufReader::with_capacity(1 << 20, file);
    let mut h = Sha256::new();
    let mut at: u64 = 0;
    let mut best = None;
    let mut buf = vec![0u8; 1 << 20];
    for b in bounds.iter().filter(|b| b.bytes <= len) {
        while at < b.bytes {
            let want = ((b.bytes - at) as usize).min(buf.len());
            rd.read_exact(&mut buf[..want]).map_err(io(path))?;
            h.update(&buf[..want]);
            at += want as u64;
        }
        if hex(h.clone().finalize()) == b.sha256 {
            best = Some((b.clone(), h.clone()));
        }
    }
    Ok(best)
}

/// Hashes the whole of `path`: its length and SHA-256.
pub(super) fn hash_file(path: &Path) -> Result<(u64, String), Error> {
    let file = File::open(path).map_err(io(path))?;
    let mut rd = BufReader::with_capacity(1 << 20, file);
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    let mut n = 0u64;
    loop {
        let k = rd.read(&mut buf).map_err(io(path))?;
        if k == 0 {
            break;
        }
        h.update(&buf[..k]);
        n += k as u64;
    }
    Ok((n, hex(h.finalize())))
}
