//! Where a run's rows live, as the phases after the chunk loop see it: a
//! `RunSink` takes the chunks' rows (`store::sink::RowSink`) and answers
//! the pipeline's questions — claim the place, read the rows back, write
//! the outputs beside them, make the record durable — so that no phase asks
//! whether it runs into a folder or in memory. `FolderSink` is a durable
//! run folder (`store::folder`, `store::chunked`); `MemorySink` holds the
//! rows of a run without a folder (the Python bindings, `tune`,
//! `figures`).

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::error::{Error, SimError};
use crate::observe::RunObserver;
use crate::report::collect::{Collected, Wants};
use crate::report::outputs::Outputs;
use crate::store::chunked::{self, ChunkedRun, RowFields};
use crate::store::columnar::Format;
use crate::store::folder::{FolderPolicy, RunFolder};
use crate::store::manifest::Manifest;
use crate::store::sink::{extend_segments, Opened, RowSink, Segment};
use crate::sweep::job::Job;
use crate::sweep::refine::Refined;

/// Writes the outputs into a folder.
pub(crate) type WriteOutputs<'w> = dyn FnMut(&Path) -> Result<Outputs, Error> + 'w;

/// A run's rows, as the pipeline's phases see them.
pub(crate) trait RunSink: RowSink {
    /// Claims the place the rows go (a folder: opened and locked as its
    /// policy says), once the run is checked: before, nothing is created.
    fn claim(&mut self) -> Result<(), Error>;

    /// Whether every row stays in memory (the memory check counts them).
    fn holds_rows(&self) -> bool;

    /// The error a run stopped after `done` of its `total` rows ends with.
    fn stopped(&self, done: usize, total: usize) -> Error;

    /// The error a failed chunk loop ends with.
    fn failed(&mut self, e: Error) -> Error;

    /// One pass over the rows (sweep ids `ids`), keeping what `wants` asks
    /// of this sink's rows.
    fn collect(&self, job: &Job, ids: Range<usize>, wants: &Wants) -> Result<Collected, Error>;

    /// The outputs beside the rows, made by `write` (none in memory).
    fn outputs(&mut self, write: &mut WriteOutputs) -> Result<Outputs, Error>;

    /// The SHA-256 of the published rows, as verified when published.
    fn checksum(&self) -> Result<Option<String>, Error>;

    /// Makes the run's record durable: the run is then complete.
    fn commit(&mut self, manifest: &Manifest) -> Result<(), Error>;

    /// Every row, in order, for the caller (a folder's, as `kept` has
    /// them: with `RunOptions::keep_results`).
    fn rows(&mut self, kept: &mut Collected) -> Vec<Refined>;
}

/// A durable run folder (or its shard's).
pub(crate) struct FolderSink<'a> {
    job: &'a Job,
    base: PathBuf,
    policy: FolderPolicy,
    /// The rows carry evidence (results.csv's evidence columns).
    evidence: bool,
    /// The format of the results table (None: an interrupted run's on a
    /// resume, else CSV).
    format: Option<Format>,
    allow_mixed: bool,
    observer: &'a dyn RunObserver,
    folder: Option<RunFolder>,
    durable: Option<ChunkedRun<'a>>,
}

impl<'a> FolderSink<'a> {
    /// A run of `job` into `base` (its shard's folder, with
    /// `policy.shard`), its rows with evidence columns when `evidence`.
    pub(crate) fn new(
        job: &'a Job,
        base: &Path,
        policy: FolderPolicy,
        (evidence, format): (bool, Option<Format>),
        allow_mixed: bool,
        observer: &'a dyn RunObserver,
    ) -> Self {
        FolderSink {
            job,
            base: base.to_path_buf(),
            policy,
            evidence,
            format,
            allow_mixed,
            observer,
            folder: None,
            durable: None,
        }
    }

    fn folder(&self) -> &RunFolder {
        self.folder.as_ref().expect("claimed")
    }

    fn durable(&mut self) -> &mut ChunkedRun<'a> {
        self.durable.as_mut().expect("claimed")
    }

    /// The format of the results table, as the run resolved it.
    fn format(&self) -> Format {
        self.durable.as_ref().expect("claimed").format()
    }
}

impl<'a> RowSink for FolderSink<'a> {
    fn open(&mut self, total: usize, engine: &str) -> Result<Opened, Error> {
        self.durable().open(total, engine)
    }

    fn push(&mut self, ids: Range<usize>, rows: Vec<Refined>, engine: &str) -> Result<(), Error> {
        self.durable().push(ids, rows, engine)
    }

    fn close(&mut self) -> Result<Vec<Segment>, Error> {
        self.durable().close()
    }
}

/// The job's expanded points, borrowed by the row formatter of the folder.
fn row_of(job: &Job, first: usize) -> RowFields<'_> {
    let ex = &job.expanded;
    Box::new(move |i, r| crate::store::results::refined_row(first + i, &ex.point(first + i), r))
}

impl<'a> RunSink for FolderSink<'a> {
    fn claim(&mut self) -> Result<(), Error> {
        let job = self.job;
        let folder = RunFolder::open(&self.base, job, self.policy)?;
        let first = self
            .policy
            .shard
            .map_or(0, |sh| sh.range(job.expanded.len()).start);
        let mut durable = ChunkedRun::new(
            folder.dir().to_path_buf(),
            crate::store::results::results_header_with(job.keys(), self.evidence),
            crate::sweep::job::fingerprint(job),
            row_of(job, first),
            self.observer,
        );
        durable.plan = serde_json::json!({
            "sweep": job.definition,
            "swept_keys": job.keys(),
            "config": crate::model::config::resolved_config_json(&job.cfg),
        });
        durable.allow_mixed = self.allow_mixed;
        durable.format = self.format;
        durable.resume = folder.resumes(self.policy.resume);
        self.folder = Some(folder);
        self.durable = Some(durable);
        Ok(())
    }

    fn holds_rows(&self) -> bool {
        false
    }

    fn stopped(&self, done: usize, total: usize) -> Error {
        Error::Interrupted {
            dir: self.folder().dir().display().to_string(),
            done,
            total,
        }
    }

    fn failed(&mut self, e: Error) -> Error {
        let dir = self.folder().dir().to_path_buf();
        match e {
            Error::Sim(e) if !self.policy.resume => {
                if let Some(f) = self.folder.as_mut() {
                    f.discard();
                }
                e.into()
            }
            e @ Error::Integrity(_) => e,
            // said as this run's folder's error (the path first)
            e @ Error::Io { .. } => e,
            e => e.as_output(&dir),
        }
    }

    fn collect(&self, job: &Job, ids: Range<usize>, wants: &Wants) -> Result<Collected, Error> {
        let path = self.folder().dir().join(self.format().file());
        crate::report::collect::collect(job, &path, ids, wants).map_err(|e| match e {
            // a file this run wrote and verified that does not read back
            Error::Input { path, message } => Error::Output { path, message },
            e => e,
        })
    }

    fn outputs(&mut self, write: &mut WriteOutputs) -> Result<Outputs, Error> {
        let format = self.format();
        let folder = self.folder.as_mut().expect("claimed");
        folder.remove_old_outputs(format);
        let mut outputs = write(folder.dir())?;
        outputs.files.insert(0, format.file().into());
        outputs.files.push("manifest.json".into());
        Ok(outputs)
    }

    fn checksum(&self) -> Result<Option<String>, Error> {
        chunked::completed_checksum(self.folder().dir())
    }

    fn commit(&mut self, manifest: &Manifest) -> Result<(), Error> {
        let dir = self.folder().dir();
        crate::store::fault::fault("before-manifest");
        manifest.write(dir)?;
        chunked::finish(dir)
    }

    fn rows(&mut self, kept: &mut Collected) -> Vec<Refined> {
        std::mem::take(&mut kept.all_refined)
    }
}

/// The rows of a run without a folder, held in memory.
#[derive(Default)]
pub(crate) struct MemorySink {
    rows: Vec<Refined>,
    segments: Vec<Segment>,
}

impl RowSink for MemorySink {
    fn open(&mut self, total: usize, _engine: &str) -> Result<Opened, Error> {
        self.rows = Vec::with_capacity(total);
        Ok(Opened::At(0))
    }

    fn push(&mut self, ids: Range<usize>, rows: Vec<Refined>, engine: &str) -> Result<(), Error> {
        extend_segments(&mut self.segments, ids, engine);
        self.rows.extend(rows);
        Ok(())
    }

    fn close(&mut self) -> Result<Vec<Segment>, Error> {
        Ok(std::mem::take(&mut self.segments))
    }
}

impl RunSink for MemorySink {
    fn claim(&mut self) -> Result<(), Error> {
        Ok(())
    }

    fn holds_rows(&self) -> bool {
        true
    }

    /// In memory there is nothing to resume: a stop is `SimError::Stopped`.
    fn stopped(&self, _done: usize, _total: usize) -> Error {
        SimError::Stopped.into()
    }

    fn failed(&mut self, e: Error) -> Error {
        e
    }

    /// The rows are all held already: no plots, no front and no copy of
    /// them are kept.
    fn collect(&self, job: &Job, ids: Range<usize>, wants: &Wants) -> Result<Collected, Error> {
        let wants = Wants {
            plots: false,
            pareto: None,
            all: false,
            ..wants.clone()
        };
        crate::report::collect::collect_memory(job, &self.rows, ids, &wants)
    }

    fn outputs(&mut self, _write: &mut WriteOutputs) -> Result<Outputs, Error> {
        Ok(Outputs::default())
    }

    fn checksum(&self) -> Result<Option<String>, Error> {
        Ok(None)
    }

    fn commit(&mut self, _manifest: &Manifest) -> Result<(), Error> {
        Ok(())
    }

    fn rows(&mut self, _kept: &mut Collected) -> Vec<Refined> {
        std::mem::take(&mut self.rows)
    }
}
