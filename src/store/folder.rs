//! A run's output folder, opened for one run: checked, created if need be,
//! locked for the whole run, and cleaned up on drop when the run made it
//! and failed before anything in it was worth keeping.

use std::path::{Path, PathBuf};

use crate::error::{Arg, Error, IntegrityError};
use crate::store::chunked::{self, ProgressRecord};
use crate::store::columnar::Format;
use crate::store::lock::DirLock;
use crate::store::outdir::{check_out_dir, check_shard_parent, holds_results, previous_outputs};
use crate::store::shard::Shard;
use crate::sweep::job::Job;

/// What a run asks of its folder.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FolderPolicy {
    /// Replace the results of an earlier run.
    pub force: bool,
    /// Continue an interrupted run (or start one if none is there).
    pub resume: bool,
    /// The run's shard (its folder is `BASE/shard-K-of-N`).
    pub shard: Option<Shard>,
}

/// An output folder held by one run. Dropped, it releases its lock; if the
/// run created it and `discard` was called, it also removes what the run
/// wrote (the partial results and the progress record) and the folder, if
/// that leaves it empty.
#[derive(Debug)]
pub(crate) struct RunFolder {
    dir: PathBuf,
    created: bool,
    discard: bool,
    lock: Option<DirLock>,
    /// The interrupted run found there (a progress record).
    pub interrupted: Option<ProgressRecord>,
    /// With `force`: the outputs of the earlier run, removed once this one
    /// has its results.
    old: Vec<PathBuf>,
}

impl RunFolder {
    /// Opens the folder of `job` under `base` for a run: refuses a folder
    /// that holds another run's results (without `force`), an interrupted
    /// run (without `resume` or `force`), a finished run on `resume`, and
    /// anything it cannot prove; creates and locks it; with `force`, takes
    /// the manifest and results of the earlier run away first (so it no
    /// longer looks complete).
    pub fn open(base: &Path, job: &Job, policy: FolderPolicy) -> Result<RunFolder, Error> {
        let dir = match policy.shard {
            Some(sh) => base.join(sh.dir_name()),
            None => base.to_path_buf(),
        };
        if policy.shard.is_some() {
            check_shard_parent(base)?;
        }
        if dir.exists() && !dir.is_dir() {
            check_out_dir(&dir, policy.force)?;
        }
        // the folder is this run's alone from here on
        let created = !dir.exists();
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let lock = match crate::store::lock::lock_dir(&dir) {
            Ok(l) => l,
            Err(e) => {
                if created {
                    let _ = std::fs::remove_dir(&dir);
                }
                return Err(e.into());
            }
        };
        let mut folder = RunFolder {
            dir,
            created,
            discard: false,
            lock: Some(lock),
            interrupted: None,
            old: Vec::new(),
        };
        folder.check(job, policy)?;
        Ok(folder)
    }

    /// What the (locked) folder holds, against the policy.
    fn check(&mut self, job: &Job, policy: FolderPolicy) -> Result<(), Error> {
        let dir = self.dir.as_path();
        // an unreadable record proves nothing: --resume refuses it (exit 3)
        self.interrupted = match chunked::read_progress(dir) {
            Ok(r) => r,
            Err(e) if policy.resume => return Err(e),
            Err(_) => None,
        };
        if policy.resume {
            if self.interrupted.is_none() && holds_results(dir) {
                return Err(refuse_resume(dir, job, policy.shard));
            }
        } else {
            check_out_dir(dir, policy.force)?;
            if self.interrupted.is_some() && !policy.force {
                return Err(Error::Occupied {
                    path: dir.display().to_string(),
                    message: crate::store::outdir::interrupted_here(),
                });
            }
        }
        if policy.force {
            // an old run no longer looks complete once its manifest is gone
            let mut keep = vec![PathBuf::from(&job.file)];
            if let Some(p) = job.definition.get("points").and_then(|p| p.as_str()) {
                keep.push(PathBuf::from(p));
            }
            self.old = previous_outputs(dir, &keep)?;
            let _ = std::fs::remove_file(dir.join("manifest.json"));
            for f in [Format::Csv, Format::Parquet] {
                let _ = std::fs::remove_file(dir.join(f.file()));
            }
        }
        Ok(())
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Whether the run continues an interrupted one found here.
    pub fn resumes(&self, resume: bool) -> bool {
        resume && self.interrupted.is_some()
    }

    /// Marks what the run wrote for removal on drop (a run that failed
    /// before anything was worth keeping); a folder it did not create keeps
    /// everything.
    pub(crate) fn discard(&mut self) {
        self.discard = true;
    }

    /// The earlier run's outputs (with `force`) are removed, but for the
    /// results file of `format`, which is now this run's.
    pub(crate) fn remove_old_outputs(&mut self, format: Format) {
        for f in std::mem::take(&mut self.old) {
            if f.file_name().is_some_and(|n| n != format.file()) {
                let _ = std::fs::remove_file(f);
            }
        }
    }
}

impl Drop for RunFolder {
    fn drop(&mut self) {
        if self.created && self.discard {
            let _ = std::fs::remove_file(self.dir.join(chunked::PARTIAL));
            let _ = std::fs::remove_file(self.dir.join(chunked::PROGRESS));
            self.lock.take();
            let _ = std::fs::remove_dir(&self.dir); // only if now empty
        }
    }
}

/// Why `resume` refuses a folder that holds results and no progress record.
fn refuse_resume(dir: &Path, job: &Job, shard: Option<Shard>) -> Error {
    if crate::store::outdir::results_file_in(dir).is_some() && dir.join("manifest.json").exists() {
        return crate::store::outdir::check_finished(
            dir,
            &crate::sweep::job::fingerprint(job),
            shard,
            job.expanded.len(),
        );
    }
    if !dir.join("manifest.json").exists() && crate::store::mark::merge_mark_accounts(dir) {
        return IntegrityError::new(
            dir.display(),
            crate::error::text!(
                crate::store::mark::merge_again(dir),
                "; ",
                Arg::Resume,
                " and ",
                Arg::Force,
                " do not replace it"
            ),
        )
        .into();
    }
    // a results.csv without its manifest, or a manifest without its results,
    // and no record: not a state this tool leaves
    IntegrityError::new(
        dir.display(),
        crate::error::text!(
            "holds a results.csv or manifest.json without the other and no progress.json: not a run hexsweep can resume or prove; ",
            Arg::Resume,
            " will not replace it (use ",
            Arg::Force,
            ", or another folder)"
        ),
    )
    .into()
}
