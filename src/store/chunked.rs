//! Chunked, durable, resumable execution of a batch into a results CSV.
//!
//! A run writes `DIR/results.csv.partial`, appending one chunk of rows at a
//! time and fsync'ing it, then records its progress in `DIR/progress.json`
//! (written to a temporary file, fsync'ed and renamed over the old record).
//! The record holds the number of instances done, the byte length of the
//! partial file at that point and the SHA-256 of those bytes, with the same
//! for a (thinned) list of earlier chunk boundaries, and which backend made
//! which ids. A run killed at any moment (SIGKILL included) resumes from the
//! longest prefix it can prove: the partial file is hashed, the last
//! boundary whose hash matches is kept, the rest is cut off and run again.
//! Nothing that cannot be proven is kept (a shortened, padded or edited
//! file recomputes from the last good boundary), and every id appears
//! exactly once, in order.
//!
//! When the last chunk is durable the partial file is re-read and checked
//! against the record, and only then renamed to `results.csv`; the record
//! is marked complete and stays until the caller's outputs (the manifest)
//! are written (`finish`), so a kill between the two is resumed without
//! recomputing anything.
//!
//! A stop flag (Ctrl-C) is honoured between chunks. A backend error on a
//! chunk (a lost GPU, say) switches to the fallback backend, when one is
//! given, for that chunk and the rest.
//!
//! `HEXSWEEP_FAULT=<point>[:N]` makes the process abort at a named point
//! (the N-th time it is reached), for the tests of the kill windows.

use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use crate::error::{Arg, Error, IntegrityError};
use crate::observe::{RunObserver, Warning, WarningKind};
use crate::store::atomic::write_atomic;
use crate::store::columnar::{Format, PARQUET};
use crate::store::fault::fault;
pub use crate::store::progress::finish;
pub(crate) use crate::store::progress::{
    completed_checksum, read_progress, Checkpoint, ProgressRecord, Published, MAX_CHECKPOINTS,
    PROGRESS,
};
use crate::store::progress::{hash_file, hex, io, proven_prefix, sync_dir};
use crate::store::sink::{Opened, RowSink, Segment};
use crate::sweep::refine::Refined;

/// The partial results file.
pub(crate) const PARTIAL: &str = "results.csv.partial";
/// The complete results file.
pub(crate) const RESULTS: &str = "results.csv";

/// Writes `dst` (a results.parquet) atomically from the verified CSV at
/// `src` (a run's partial file, a merge's results.csv): its length and
/// SHA-256, taken as it is written.
pub(crate) fn write_columnar(src: &Path, dst: &Path) -> Result<Published, Error> {
    let mut published = None;
    crate::store::atomic::write_with(dst, |w, _| {
        let mut h = crate::store::results::HashingWriter::new(w);
        crate::store::columnar::write_parquet(src, &mut h, dst)?;
        published = Some(Published {
            bytes: h.bytes(),
            sha256: h.checksum(),
        });
        Ok(())
    })?;
    Ok(published.expect("written"))
}

/// The CSV fields of the row of run position `i`.
pub(crate) type RowFields<'a> = Box<dyn Fn(usize, &Refined) -> Vec<String> + 'a>;

/// The durable rows of a chunked run in `dir`: the sink (`RowSink`) that
/// appends each chunk to the partial file, records it, and on `close`
/// verifies the file and renames it to `results.csv`.
pub(crate) struct ChunkedRun<'a> {
    pub dir: PathBuf,
    /// The CSV header.
    pub header: Vec<String>,
    /// What is being run (a resume must match it).
    pub fingerprint: String,
    /// Let a resume continue on another engine (backend or precision) than
    /// the one the run was started on.
    pub allow_mixed: bool,
    /// Continue from what the folder's record proves (else start afresh).
    pub resume: bool,
    /// The CSV fields of the row of run position `i`.
    pub row: RowFields<'a>,
    /// What the run sweeps (`ProgressRecord::plan`).
    pub plan: serde_json::Value,
    /// Told of what a resume recovers and what it cannot prove.
    pub observer: &'a dyn RunObserver,
    /// The format of the results table published (`close`); None: on a
    /// resume, the interrupted run's, else CSV.
    pub format: Option<Format>,
    /// The partial file and its record, once open.
    open: Option<(Store, File)>,
}

impl<'a> ChunkedRun<'a> {
    /// The durable rows of a run into `dir` with this `header` and
    /// `fingerprint`, each row's fields made by `row`: a fresh run (set
    /// `resume` to continue one) on one engine (set `allow_mixed` to allow
    /// others).
    pub(crate) fn new(
        dir: PathBuf,
        header: Vec<String>,
        fingerprint: String,
        row: RowFields<'a>,
        observer: &'a dyn RunObserver,
    ) -> Self {
        ChunkedRun {
            dir,
            header,
            fingerprint,
            allow_mixed: false,
            resume: false,
            row,
            plan: serde_json::Value::Null,
            observer,
            format: None,
            open: None,
        }
    }
}

/// The state of a run in progress.
struct Store {
    rec: ProgressRecord,
    hasher: Sha256,
}

impl Store {
    fn checkpoint(&mut self, done: usize, bytes: u64) {
        let c = Checkpoint {
            done,
            bytes,
            sha256: hex(self.hasher.clone().finalize()),
        };
        self.rec.done = done;
        self.rec.bytes = bytes;
        self.rec.sha256 = c.sha256.clone();
        self.rec.checkpoints.push(c);
        if self.rec.checkpoints.len() > MAX_CHECKPOINTS {
            let last = self.rec.checkpoints.pop().expect("non-empty");
            let kept: Vec<Checkpoint> = self.rec.checkpoints.iter().step_by(2).cloned().collect();
            self.rec.checkpoints = kept;
            self.rec.checkpoints.push(last);
        }
    }

    fn computed(&mut self, start: usize, end: usize, engine: &str) {
        crate::store::sink::extend_segments(&mut self.rec.segments, start..end, engine);
    }

    /// Forgets everything after instance `done`.
    fn cut(&mut self, done: usize) {
        self.rec.checkpoints.retain(|c| c.done <= done);
        self.rec.segments.retain(|s| s.start < done);
        if let Some(s) = self.rec.segments.last_mut() {
            s.end = s.end.min(done);
        }
    }
}

impl ChunkedRun<'_> {
    /// The format of the results table published.
    pub(crate) fn format(&self) -> Format {
        self.format.unwrap_or_default()
    }

    fn header_bytes(&self) -> Result<Vec<u8>, Error> {
        let p = self.dir.join(PARTIAL);
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header).map_err(|e| io(&p)(e.into()))?;
        w.into_inner().map_err(|e| io(&p)(e.into_error()))
    }

    fn record(&self, rec: &ProgressRecord) -> Result<(), Error> {
        let json = serde_json::to_vec_pretty(rec).expect("serialisable");
        write_atomic(&self.dir.join(PROGRESS), &json)
    }

    /// A fresh partial file holding the header, and its record.
    fn fresh(&self, total: usize, engine: &str) -> Result<(Store, File), Error> {
        let partial_path = self.dir.join(PARTIAL);
        // no record may outlive the file it describes
        finish(&self.dir)?;
        let header = self.header_bytes()?;
        let mut f = File::create(&partial_path).map_err(io(&partial_path))?;
        f.write_all(&header).map_err(io(&partial_path))?;
        f.sync_all().map_err(io(&partial_path))?;
        fault("fresh-partial");
        let mut store = Store {
            rec: ProgressRecord {
                fingerprint: self.fingerprint.clone(),
                total,
                done: 0,
                bytes: 0,
                sha256: String::new(),
                engine: engine.to_string(),
                checkpoints: Vec::new(),
                segments: Vec::new(),
                complete: false,
                plan: self.plan.clone(),
                format: self.format(),
                columnar: None,
            },
            hasher: Sha256::new(),
        };
        store.hasher.update(&header);
        store.checkpoint(0, header.len() as u64);
        self.record(&store.rec)?;
        Ok((store, f))
    }

    /// The partial file and its record: fresh, or (with `resume`) what an
    /// interrupted run's record proves (`Err(segments)`: it was complete).
    fn open_file(
        &self,
        total: usize,
        engine: &str,
        resume: bool,
    ) -> Result<Result<(Store, File), Vec<Segment>>, Error> {
        if !resume {
            return self.fresh(total, engine).map(Ok);
        }
        let Some(rec) = read_progress(&self.dir)? else {
            return Err(Error::Resume(format!(
                "{}: nothing to resume (no {PROGRESS})",
                self.dir.display()
            )));
        };
        self.resume(rec, total, engine)
    }

    /// Refuses a record of another config or sweep, or (unless mixed
    /// engines are allowed) of another engine.
    fn check_record(&self, rec: &ProgressRecord, total: usize, engine: &str) -> Result<(), Error> {
        if rec.fingerprint != self.fingerprint || rec.total != total {
            return Err(IntegrityError::new(
                self.dir.display(),
                format!(
                    "the interrupted run was made from another config or sweep (fingerprint {}, {} instances; now {}, {})",
                    rec.fingerprint, rec.total, self.fingerprint, total
                ),
            )
            .into());
        }
        if rec.format != self.format() {
            return Err(IntegrityError::new(
                self.dir.display(),
                crate::error::text!(
                    format!(
                        "the interrupted run writes its results as {}, not {} (resume it with ",
                        rec.format.as_str(),
                        self.format().as_str()
                    ),
                    (Arg::OutputFormat, rec.format.as_str()),
                    ")"
                ),
            )
            .into());
        }
        if !rec.engine.is_empty() && rec.engine != engine && !self.allow_mixed {
            return Err(IntegrityError::new(
                self.dir.display(),
                crate::error::text!(
                    format!("the interrupted run was started on {}; resuming it on {engine} would mix engines in one results.csv (resume with the original ", rec.engine),
                    Arg::Backend,
                    "/",
                    Arg::Precision,
                    ", or pass ",
                    Arg::AllowMixed,
                    " to record each chunk's engine in the manifest)"
                ),
            )
            .into());
        }
        Ok(())
    }

    /// Continues from a record: keeps only what the record proves.
    fn resume(
        &self,
        rec: ProgressRecord,
        total: usize,
        engine: &str,
    ) -> Result<Result<(Store, File), Vec<Segment>>, Error> {
        let partial_path = self.dir.join(PARTIAL);
        let results_path = self.dir.join(RESULTS);
        self.check_record(&rec, total, engine)?;
        if let Some(segments) = self.published_columnar(&rec, total)? {
            return Ok(Err(segments));
        }
        // a kill after the final rename: results.csv, verified, is complete
        if self.format() == Format::Csv && results_path.exists() && !partial_path.exists() {
            let (len, sha) = hash_file(&results_path)?;
            if rec.done == total && len == rec.bytes && sha == rec.sha256 {
                let mut rec = rec;
                rec.complete = true;
                self.record(&rec)?;
                return Ok(Err(rec.segments));
            }
            // not provably complete: back to a partial file, checked below
            fs::rename(&results_path, &partial_path).map_err(io(&partial_path))?;
        }
        let header = self.header_bytes()?;
        let starts_with_header = {
            let mut buf = vec![0u8; header.len()];
            File::open(&partial_path)
                .and_then(|mut f| f.read_exact(&mut buf))
                .is_ok()
                && buf == header
        };
        let proven = if starts_with_header {
            proven_prefix(&partial_path, &rec)?
        } else {
            None
        };
        let Some((cp, hasher)) = proven.filter(|(c, _)| c.bytes >= header.len() as u64) else {
            self.observer.warning(&Warning::new(
                WarningKind::Recovery,
                format!(
                    "{}: nothing in it can be proven against {PROGRESS} (shortened, edited or from another version); recomputing from the start",
                    partial_path.display()
                ),
            ));
            let mut engine_rec = engine.to_string();
            if !rec.engine.is_empty() && self.allow_mixed {
                engine_rec = rec.engine.clone();
            }
            return self.fresh(total, &engine_rec).map(Ok);
        };
        if cp.done < rec.done {
            self.observer.warning(&Warning::new(
                WarningKind::Recovery,
                format!(
                    "{}: only the first {} of the {} recorded instances could be proven (the rest was shortened or changed); recomputing from there",
                    partial_path.display(),
                    cp.done,
                    rec.done
                ),
            ));
        }
        let mut f = OpenOptions::new()
            .write(true)
            .open(&partial_path)
            .map_err(io(&partial_path))?;
        f.set_len(cp.bytes).map_err(io(&partial_path))?;
        f.sync_all().map_err(io(&partial_path))?;
        f.seek(SeekFrom::End(0)).map_err(io(&partial_path))?;
        let mut store = Store { rec, hasher };
        store.rec.complete = false;
        store.rec.columnar = None;
        store.rec.plan = self.plan.clone();
        store.cut(cp.done);
        store.rec.done = cp.done;
        store.rec.bytes = cp.bytes;
        store.rec.sha256 = cp.sha256.clone();
        if store.rec.checkpoints.last() != Some(&cp) {
            store.rec.checkpoints.push(cp);
        }
        self.record(&store.rec)?;
        Ok(Ok((store, f)))
    }

    /// Appends the rows of ids `ids` to the partial file, makes them
    /// durable and records them (the fault points `chunk-torn`,
    /// `chunk-written` and `chunk-durable` are the windows between).
    fn append(
        &self,
        store: &mut Store,
        file: &mut File,
        ids: std::ops::Range<usize>,
        rows: &mut dyn Iterator<Item = Vec<String>>,
        engine: &str,
    ) -> Result<(), Error> {
        let partial_path = self.dir.join(PARTIAL);
        let mut w = csv::Writer::from_writer(Vec::new());
        // each row written as it is made: a chunk's rows are never all held
        for r in rows {
            w.write_record(&r)
                .map_err(|e| io(&partial_path)(e.into()))?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| io(&partial_path)(e.into_error()))?;
        let half = bytes.len() / 2;
        file.write_all(&bytes[..half]).map_err(io(&partial_path))?;
        fault("chunk-torn");
        file.write_all(&bytes[half..]).map_err(io(&partial_path))?;
        file.sync_all().map_err(io(&partial_path))?;
        fault("chunk-written");
        let len = file.stream_position().map_err(io(&partial_path))?;
        if len != store.rec.bytes + bytes.len() as u64 {
            return Err(IntegrityError::new(
                partial_path.display(),
                format!(
                    "is {len} bytes long after a chunk, expected {}: another process wrote into it",
                    store.rec.bytes + bytes.len() as u64
                ),
            )
            .into());
        }
        store.hasher.update(&bytes);
        store.computed(ids.start, ids.end, engine);
        store.checkpoint(ids.end, len);
        self.record(&store.rec)?;
        fault("chunk-durable");
        Ok(())
    }

    /// A Parquet run's published results.parquet, when its record proves
    /// it (its length and hash): what is left of the partial file is
    /// removed, and the record marked complete (`Some(segments)`). `None`
    /// when there is none to prove, or it does not match (it is then
    /// written again from the partial file, if that can be proven).
    fn published_columnar(
        &self,
        rec: &ProgressRecord,
        total: usize,
    ) -> Result<Option<Vec<Segment>>, Error> {
        let path = self.dir.join(PARQUET);
        let Some(p) = rec
            .columnar
            .as_ref()
            .filter(|_| rec.done == total && path.is_file())
        else {
            return Ok(None);
        };
        if hash_file(&path)? != (p.bytes, p.sha256.clone()) {
            return Ok(None);
        }
        let partial = self.dir.join(PARTIAL);
        if partial.exists() {
            fs::remove_file(&partial).map_err(io(&partial))?;
            sync_dir(&self.dir);
        }
        let mut rec = rec.clone();
        rec.complete = true;
        self.record(&rec)?;
        Ok(Some(rec.segments))
    }

    /// Writes results.parquet from the verified partial file, records its
    /// length and hash (the record marked complete), then removes the
    /// partial file: a kill anywhere between is resumed from what the
    /// record proves (the fault points `parquet-written` and
    /// `parquet-recorded`).
    fn publish_columnar(&self, store: &mut Store) -> Result<(), Error> {
        let partial = self.dir.join(PARTIAL);
        let published = write_columnar(&partial, &self.dir.join(PARQUET))?;
        fault("parquet-written");
        store.rec.columnar = Some(published);
        store.rec.complete = true;
        self.record(&store.rec)?;
        fault("parquet-recorded");
        fs::remove_file(&partial).map_err(io(&partial))?;
        sync_dir(&self.dir);
        Ok(())
    }

    /// Verifies the partial file against its record and renames it to
    /// `results.csv` (the record marked complete), or writes
    /// results.parquet from it (`Format::Parquet`).
    fn publish(&self, mut store: Store, file: File) -> Result<Vec<Segment>, Error> {
        let partial_path = self.dir.join(PARTIAL);
        drop(file);
        // never rename what is not verified: the file on disk must be what
        // this run wrote and recorded
        let (len, sha) = hash_file(&partial_path)?;
        if len != store.rec.bytes || sha != store.rec.sha256 {
            return Err(IntegrityError::new(
                partial_path.display(),
                crate::error::text!(
                    format!("does not match its record ({len} bytes, expected {}; or another hash): changed by another process; not renamed to {RESULTS} (run again with ", store.rec.bytes),
                    Arg::Resume,
                    ")"
                ),
            )
            .into());
        }
        let results_path = self.dir.join(RESULTS);
        fault("before-rename");
        // the folder must still be this run's alone
        crate::store::lock::check_held(&self.dir)?;
        if self.format() == Format::Parquet {
            self.publish_columnar(&mut store)?;
            return Ok(store.rec.segments);
        }
        fs::rename(&partial_path, &results_path).map_err(io(&results_path))?;
        sync_dir(&self.dir);
        fault("after-rename");
        store.rec.complete = true;
        self.record(&store.rec)?;
        Ok(store.rec.segments)
    }
}

impl RowSink for ChunkedRun<'_> {
    /// Opens the partial file: fresh, or (with `resume`) what the record
    /// proves, or a complete run's `results.csv` as it is.
    fn open(&mut self, total: usize, engine: &str) -> Result<Opened, Error> {
        if self.format.is_none() && self.resume {
            // the interrupted run's format, unless one is asked for
            self.format = read_progress(&self.dir)?.map(|r| r.format);
        }
        match self.open_file(total, engine, self.resume)? {
            Ok((store, file)) => {
                let done = store.rec.done;
                self.open = Some((store, file));
                Ok(Opened::At(done))
            }
            Err(segments) => Ok(Opened::Complete(segments)),
        }
    }

    /// Appends the rows as one durable chunk.
    fn push(&mut self, ids: Range<usize>, rows: Vec<Refined>, engine: &str) -> Result<(), Error> {
        // each row's fields are made as it is written, not held for the chunk
        let start = ids.start;
        let mut text = rows
            .iter()
            .enumerate()
            .map(|(k, r)| (self.row)(start + k, r));
        let (mut store, mut file) = self.open.take().expect("push after open");
        let appended = self.append(&mut store, &mut file, ids, &mut text, engine);
        self.open = Some((store, file));
        appended
    }

    fn close(&mut self) -> Result<Vec<Segment>, Error> {
        let (store, file) = self.open.take().expect("close after open");
        self.publish(store, file)
    }
}

#[cfg(test)]
#[path = "chunked_tests.rs"]
mod tests;
