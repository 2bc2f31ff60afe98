//! Chunked, durable, resumable execution of a batch into a results CSV.
//!
//! A run writes `DIR/results.csv.partial`, appending one chunk of rows at a
//! time and fsync'ing it, then records its progress in `DIR/progress.json`
//! (written to a temporary file, fsync'ed and renamed over the old record).
//! The record holds the number of instances done and the byte length of the
//! partial file at that point, so a run killed at any moment (SIGKILL
//! included) resumes from its last record: the partial file is truncated to
//! the recorded length, the instances after it are run again, and every id
//! appears exactly once. When the last chunk is durable the partial file is
//! renamed to `results.csv` and the record removed: a `results.csv` exists
//! only when it is complete.
//!
//! A stop flag (Ctrl-C) is honoured between chunks. A backend error on a
//! chunk (a lost GPU, say) switches to the fallback backend, when one is
//! given, for that chunk and the rest.

use std::fs::{self, File, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use crate::batch::{Backend, Batch, InstanceResult, Progress};
use crate::error::SimError;

/// The partial results file.
pub const PARTIAL: &str = "results.csv.partial";
/// The progress record.
pub const PROGRESS: &str = "progress.json";
/// The complete results file.
pub const RESULTS: &str = "results.csv";

/// The durable progress of a run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProgressRecord {
    /// Fingerprint of what is being run (config hash); a resume must match.
    pub fingerprint: String,
    /// Instances in the whole run.
    pub total: usize,
    /// Instances whose rows are durable in the partial file.
    pub done: usize,
    /// Byte length of the partial file holding exactly those rows.
    pub bytes: u64,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Every instance ran; `results.csv` is complete.
    Complete,
    /// Stopped between chunks; `--resume` continues.
    Interrupted { done: usize, total: usize },
}

/// Errors of a chunked run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Resume(String),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename,
/// fsync of the directory).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    let tmp = path.with_extension("tmp");
    {
        let mut f = File::create(&tmp).map_err(io(&tmp))?;
        f.write_all(bytes).map_err(io(&tmp))?;
        f.sync_all().map_err(io(&tmp))?;
    }
    fs::rename(&tmp, path).map_err(io(path))?;
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Reads the progress record of `dir`, if any.
pub fn read_progress(dir: &Path) -> Result<Option<ProgressRecord>, RunError> {
    let path = dir.join(PROGRESS);
    match fs::read(&path) {
        Ok(bytes) => serde_json::from_slice(&bytes).map(Some).map_err(|e| {
            RunError::Resume(format!(
                "{}: unreadable progress record: {e}",
                path.display()
            ))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(io(&path)(e)),
    }
}

/// A chunked run of one batch into `dir`.
pub struct ChunkedRun<'a> {
    pub dir: &'a Path,
    /// The CSV header.
    pub header: Vec<String>,
    /// Instances per chunk.
    pub chunk: usize,
    /// What is being run (a resume must match it).
    pub fingerprint: String,
}

impl ChunkedRun<'_> {
    /// Runs (or, with `resume`, continues) the batch. `row(i, result)` gives
    /// the CSV fields of instance `i`. `progress` is told of instance-steps
    /// done, by the backend as it goes (and at once for the instances
    /// recovered on resume).
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        backend: &dyn Backend,
        fallback: Option<&dyn Backend>,
        batch: &Batch,
        row: &dyn Fn(usize, &InstanceResult) -> Vec<String>,
        resume: bool,
        stop: &AtomicBool,
        progress: Progress,
    ) -> Result<Outcome, RunError> {
        let total = batch.instances.len();
        let partial_path = self.dir.join(PARTIAL);
        let (mut done, mut file) = match (resume, read_progress(self.dir)?) {
            (true, Some(rec)) => {
                if rec.fingerprint != self.fingerprint || rec.total != total {
                    return Err(RunError::Resume(format!(
                        "{}: the interrupted run was made from another config or sweep (fingerprint {}, {} instances; now {}, {})",
                        self.dir.display(),
                        rec.fingerprint,
                        rec.total,
                        self.fingerprint,
                        total
                    )));
                }
                let mut f = OpenOptions::new()
                    .write(true)
                    .open(&partial_path)
                    .map_err(io(&partial_path))?;
                f.set_len(rec.bytes).map_err(io(&partial_path))?;
                f.seek(SeekFrom::End(0)).map_err(io(&partial_path))?;
                let recovered = Batch::new(
                    batch.sim.clone(),
                    batch.instances[..rec.done.min(total)].to_vec(),
                );
                progress(recovered.instance_steps());
                (rec.done, f)
            }
            (true, None) => {
                return Err(RunError::Resume(format!(
                    "{}: nothing to resume (no {PROGRESS})",
                    self.dir.display()
                )))
            }
            (false, _) => {
                let mut f = File::create(&partial_path).map_err(io(&partial_path))?;
                let mut w = csv::Writer::from_writer(Vec::new());
                w.write_record(&self.header)
                    .map_err(|e| io(&partial_path)(e.into()))?;
                let bytes = w
                    .into_inner()
                    .map_err(|e| io(&partial_path)(e.into_error()))?;
                f.write_all(&bytes).map_err(io(&partial_path))?;
                f.sync_all().map_err(io(&partial_path))?;
                self.record(total, 0, bytes.len() as u64)?;
                (0, f)
            }
        };
        let mut active: &dyn Backend = backend;
        while done < total {
            if stop.load(Ordering::SeqCst) {
                return Ok(Outcome::Interrupted { done, total });
            }
            let end = (done + self.chunk.max(1)).min(total);
            let sub = Batch::new(batch.sim.clone(), batch.instances[done..end].to_vec());
            let results = match active.run(&sub, progress) {
                Ok(r) => r,
                Err(e) => match fallback {
                    Some(fb) if !std::ptr::addr_eq(active, fb) => {
                        eprintln!(
                            "warning: {} failed ({e}); running the remaining {} instances on {}",
                            active.describe(),
                            total - done,
                            fb.describe()
                        );
                        active = fb;
                        fb.run(&sub, progress)?
                    }
                    _ => return Err(e.into()),
                },
            };
            if results.len() != sub.instances.len() {
                return Err(SimError::Unavailable(format!(
                    "{} returned {} results for {} instances",
                    active.describe(),
                    results.len(),
                    sub.instances.len()
                ))
                .into());
            }
            let mut w = csv::Writer::from_writer(Vec::new());
            for (k, r) in results.iter().enumerate() {
                w.write_record(row(done + k, r))
                    .map_err(|e| io(&partial_path)(e.into()))?;
            }
            let bytes = w
                .into_inner()
                .map_err(|e| io(&partial_path)(e.into_error()))?;
            file.write_all(&bytes).map_err(io(&partial_path))?;
            file.sync_all().map_err(io(&partial_path))?;
            let len = file.stream_position().map_err(io(&partial_path))?;
            done = end;
            self.record(total, done, len)?;
        }
        drop(file);
        let results_path = self.dir.join(RESULTS);
        fs::rename(&partial_path, &results_path).map_err(io(&results_path))?;
        fs::remove_file(self.dir.join(PROGRESS)).map_err(io(&self.dir.join(PROGRESS)))?;
        Ok(Outcome::Complete)
    }

    fn record(&self, total: usize, done: usize, bytes: u64) -> Result<(), RunError> {
        let rec = ProgressRecord {
            fingerprint: self.fingerprint.clone(),
            total,
            done,
            bytes,
        };
        let json = serde_json::to_vec_pretty(&rec).expect("serialisable");
        write_atomic(&self.dir.join(PROGRESS), &json)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::parity_set;
    use crate::config::SimSettings;
    use std::sync::atomic::AtomicUsize;

    /// A backend that returns canned results and can be told to fail.
    struct Fake {
        fail_after: Option<usize>,
        calls: AtomicUsize,
    }
    impl Backend for Fake {
        fn describe(&self) -> String {
            "fake".into()
        }
        fn run(&self, batch: &Batch, _p: Progress) -> Result<Vec<InstanceResult>, SimError> {
            let n = self.calls.fetch_add(1, Ordering::SeqCst);
            if self.fail_after.is_some_and(|k| n >= k) {
                return Err(SimError::Gpu("device lost".into()));
            }
            Ok(batch
                .instances
                .iter()
                .map(|p| InstanceResult::diverged(p.kp, 0.1))
                .collect())
        }
    }

    fn batch(n: usize) -> Batch {
        Batch::new(SimSettings::default(), parity_set(n, 1))
    }

    fn row(i: usize, r: &InstanceResult) -> Vec<String> {
        vec![i.to_string(), format!("{}", r.stopped_at.unwrap())]
    }

    fn run(
        dir: &Path,
        b: &dyn Backend,
        fb: Option<&dyn Backend>,
        resume: bool,
        stop: &AtomicBool,
    ) -> Result<Outcome, RunError> {
        ChunkedRun {
            dir,
            header: vec!["id".into(), "x".into()],
            chunk: 3,
            fingerprint: "abc".into(),
        }
        .run(b, fb, &batch(10), &row, resume, stop, &|_| {})
    }

    #[test]
    fn complete_run_writes_every_row_once_and_no_progress_record() {
        let dir = tempfile::tempdir().unwrap();
        let b = Fake {
            fail_after: None,
            calls: AtomicUsize::new(0),
        };
        assert_eq!(
            run(dir.path(), &b, None, false, &AtomicBool::new(false)).unwrap(),
            Outcome::Complete
        );
        let text = fs::read_to_string(dir.path().join(RESULTS)).unwrap();
        assert_eq!(text.lines().count(), 11);
        assert!(!dir.path().join(PROGRESS).exists() && !dir.path().join(PARTIAL).exists());
        assert_eq!(b.calls.load(Ordering::SeqCst), 4);
    }

    #[test]
    fn interrupted_run_resumes_to_the_same_file() {
        let dir = tempfile::tempdir().unwrap();
        let full = tempfile::tempdir().unwrap();
        let b = Fake {
            fail_after: None,
            calls: AtomicUsize::new(0),
        };
        run(full.path(), &b, None, false, &AtomicBool::new(false)).unwrap();
        // a failing backend without fallback stops after two chunks
        let failing = Fake {
            fail_after: Some(2),
            calls: AtomicUsize::new(0),
        };
        assert!(run(dir.path(), &failing, None, false, &AtomicBool::new(false)).is_err());
        let rec = read_progress(dir.path()).unwrap().unwrap();
        assert_eq!(rec.done, 6);
        // garbage after the recorded length (a torn write) is discarded
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join(PARTIAL))
            .unwrap();
        f.write_all(b"6,torn").unwrap();
        assert!(!dir.path().join(RESULTS).exists());
        assert_eq!(
            run(dir.path(), &b, None, true, &AtomicBool::new(false)).unwrap(),
            Outcome::Complete
        );
        assert_eq!(
            fs::read_to_string(dir.path().join(RESULTS)).unwrap(),
            fs::read_to_string(full.path().join(RESULTS)).unwrap()
        );
    }

    #[test]
    fn stop_flag_interrupts_between_chunks() {
        let dir = tempfile::tempdir().unwrap();
        let b = Fake {
            fail_after: None,
            calls: AtomicUsize::new(0),
        };
        let out = run(dir.path(), &b, None, false, &AtomicBool::new(true)).unwrap();
        assert_eq!(out, Outcome::Interrupted { done: 0, total: 10 });
        assert!(read_progress(dir.path()).unwrap().is_some());
    }

    #[test]
    fn resume_refuses_another_fingerprint() {
        let dir = tempfile::tempdir().unwrap();
        let b = Fake {
            fail_after: None,
            calls: AtomicUsize::new(0),
        };
        run(dir.path(), &b, None, false, &AtomicBool::new(true)).unwrap();
        let e = ChunkedRun {
            dir: dir.path(),
            header: vec!["id".into(), "x".into()],
            chunk: 3,
            fingerprint: "other".into(),
        }
        .run(
            &b,
            None,
            &batch(10),
            &row,
            true,
            &AtomicBool::new(false),
            &|_| {},
        )
        .unwrap_err();
        assert!(e.to_string().contains("another config"), "{e}");
    }

    #[test]
    fn a_failing_backend_hands_the_rest_to_the_fallback() {
        let dir = tempfile::tempdir().unwrap();
        let gpu = Fake {
            fail_after: Some(1),
            calls: AtomicUsize::new(0),
        };
        let cpu = Fake {
            fail_after: None,
            calls: AtomicUsize::new(0),
        };
        assert_eq!(
            run(dir.path(), &gpu, Some(&cpu), false, &AtomicBool::new(false)).unwrap(),
            Outcome::Complete
        );
        assert_eq!(gpu.calls.load(Ordering::SeqCst), 2);
        assert_eq!(cpu.calls.load(Ordering::SeqCst), 3);
        let text = fs::read_to_string(dir.path().join(RESULTS)).unwrap();
        let ids: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap())
            .collect();
        assert_eq!(ids, (0..10).map(|i| i.to_string()).collect::<Vec<_>>());
    }
}
