//! A finished sweep folder opened for reading by a front end (the Python
//! package's `load` and `iter_chunks`): the checks that `plot`, `animate
//! DIR` and `serve` make of a folder before they read it, in one place.

use std::path::Path;

use crate::error::{Arg, Error, IntegrityError};
use crate::store::manifest::{load_finished, Manifest};
use crate::sweep::job::Job;

/// Opens the finished sweep (or merge) in `dir` for reading: no run holds
/// the folder's lock (a run in progress is refused, naming its pid), no
/// run is unfinished there (a progress record not complete, or without a
/// manifest: an interrupted run, to be continued with `--resume`), its
/// manifest.json is one hexsweep wrote, results.csv matches the checksum
/// that manifest records, and its points and config give the recorded
/// fingerprint (`load_finished`). The refusals of an unfinished, foreign,
/// changed or unreadable folder are integrity refusals naming the file.
///
/// Returns the sweep's job (its config with the `[sweep]`, its keys and
/// points) and the manifest; the caller reads results.csv (whose rows it
/// may hash again as it parses them, against `results_sha256`).
pub fn open_finished(dir: &Path) -> Result<(Job, Manifest), Error> {
    crate::store::lock::check_free(dir)?;
    let record = crate::store::chunked::read_progress(dir)?;
    let manifest = crate::store::outdir::own_manifest(dir)?;
    if let Some(r) = record.filter(|r| !r.complete || manifest.is_none()) {
        let done = format!(
            "holds a run that has not finished (its {}: {} of {} instances durable{}): it is not read (continue it with ",
            crate::store::chunked::PROGRESS,
            r.done,
            r.total,
            if manifest.is_none() {
                ", no manifest.json yet"
            } else {
                ""
            }
        );
        return Err(IntegrityError::new(
            dir.display(),
            crate::error::text!(done, Arg::Resume, ")"),
        )
        .into());
    }
    load_finished(dir, None, Vec::new())
}
