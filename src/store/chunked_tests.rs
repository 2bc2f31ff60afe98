//! Unit tests of `chunked`.

use super::*;
use crate::backend::batch::{Backend, Batch, InstanceResult, RunContext};
use crate::catalogue::parity_set;
use crate::error::SimError;
use crate::model::params::SimSettings;
use crate::store::chunk_compute::{Chunks, Outcome};
use std::path::Path;
use std::sync::atomic::AtomicUsize;
use std::sync::atomic::{AtomicBool, Ordering};

/// A backend that returns canned results and can be told to fail.
struct Fake {
    fail_after: Option<usize>,
    calls: AtomicUsize,
}
impl Backend for Fake {
    fn describe(&self) -> String {
        "fake".into()
    }
    fn run_in(&self, batch: &Batch, _c: RunContext) -> Result<Vec<InstanceResult>, SimError> {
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

fn row(i: usize, r: &Refined) -> Vec<String> {
    vec![i.to_string(), format!("{}", r.result.stopped_at.unwrap())]
}

fn chunks(stop: &AtomicBool) -> Chunks<'_> {
    Chunks {
        chunk: 3,
        policy: &crate::sweep::policy::Fixed,
        observer: &crate::observe::Silent,
        stop: Some(stop),
    }
}

/// The durable rows of a test run into `dir`.
fn sink(dir: &Path, fingerprint: &str, allow_mixed: bool, resume: bool) -> ChunkedRun<'static> {
    let mut s = ChunkedRun::new(
        dir.to_path_buf(),
        vec!["id".into(), "x".into()],
        fingerprint.into(),
        Box::new(row),
        &crate::observe::Silent,
    );
    s.allow_mixed = allow_mixed;
    s.resume = resume;
    s
}

/// The one chunk loop over ten instances into `sink`.
fn go(
    mut sink: ChunkedRun,
    b: &dyn Backend,
    fb: Option<&dyn Backend>,
    stop: &AtomicBool,
) -> Result<Outcome, Error> {
    chunks(stop).run(b, fb, &batch(10), &mut sink)
}

fn run(
    dir: &Path,
    b: &dyn Backend,
    fb: Option<&dyn Backend>,
    resume: bool,
    stop: &AtomicBool,
) -> Result<Outcome, Error> {
    go(sink(dir, "abc", false, resume), b, fb, stop)
}

#[test]
fn complete_run_writes_every_row_once_and_no_progress_record() {
    let dir = tempfile::tempdir().unwrap();
    let b = Fake {
        fail_after: None,
        calls: AtomicUsize::new(0),
    };
    assert!(matches!(
        run(dir.path(), &b, None, false, &AtomicBool::new(false)).unwrap(),
        Outcome::Complete { computed: 10, .. }
    ));
    let text = fs::read_to_string(dir.path().join(RESULTS)).unwrap();
    assert_eq!(text.lines().count(), 11);
    // the record stays, complete, until the caller's outputs are written
    assert!(read_progress(dir.path()).unwrap().unwrap().complete);
    assert!(!dir.path().join(PARTIAL).exists());
    finish(dir.path()).unwrap();
    assert!(!dir.path().join(PROGRESS).exists());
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
    assert!(matches!(
        run(dir.path(), &b, None, true, &AtomicBool::new(false)).unwrap(),
        Outcome::Complete { computed: 4, .. }
    ));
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
    let e = go(
        sink(dir.path(), "other", false, true),
        &b,
        None,
        &AtomicBool::new(false),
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
    assert!(matches!(
        run(dir.path(), &gpu, Some(&cpu), false, &AtomicBool::new(false)).unwrap(),
        Outcome::Complete { .. }
    ));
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

fn interrupted_after_two_chunks(dir: &Path) {
    let failing = Fake {
        fail_after: Some(2),
        calls: AtomicUsize::new(0),
    };
    assert!(run(dir, &failing, None, false, &AtomicBool::new(false)).is_err());
}

fn ok_backend() -> Fake {
    Fake {
        fail_after: None,
        calls: AtomicUsize::new(0),
    }
}

#[test]
fn a_shortened_or_edited_partial_is_cut_to_what_is_proven() {
    let full = tempfile::tempdir().unwrap();
    run(
        full.path(),
        &ok_backend(),
        None,
        false,
        &AtomicBool::new(false),
    )
    .unwrap();
    let want = fs::read(full.path().join(RESULTS)).unwrap();
    for damage in ["truncate", "edit", "delete"] {
        let dir = tempfile::tempdir().unwrap();
        interrupted_after_two_chunks(dir.path());
        let p = dir.path().join(PARTIAL);
        let mut text = fs::read(&p).unwrap();
        match damage {
            "truncate" => text.truncate(text.len() - 3),
            "edit" => {
                let at = text.len() - 2;
                text[at] = if text[at] == b'7' { b'8' } else { b'7' };
            }
            _ => {
                // the last row deleted
                let body = &text[..text.len() - 1];
                let keep = body.iter().rposition(|&b| b == b'\n').unwrap() + 1;
                text.truncate(keep);
            }
        }
        fs::write(&p, &text).unwrap();
        let b = ok_backend();
        let out = run(dir.path(), &b, None, true, &AtomicBool::new(false)).unwrap();
        assert!(matches!(out, Outcome::Complete { .. }), "{damage}");
        let got = fs::read(dir.path().join(RESULTS)).unwrap();
        assert!(!got.contains(&0u8), "{damage}: NUL bytes");
        assert_eq!(got, want, "{damage}");
        // the first chunk (ids 0..3) was proven and kept
        assert_eq!(b.calls.load(Ordering::SeqCst), 3, "{damage}");
    }
}

#[test]
fn a_kill_after_the_final_rename_resumes_without_recomputing() {
    let dir = tempfile::tempdir().unwrap();
    run(
        dir.path(),
        &ok_backend(),
        None,
        false,
        &AtomicBool::new(false),
    )
    .unwrap();
    let mut rec = read_progress(dir.path()).unwrap().unwrap();
    rec.complete = false; // the kill came before the record was updated
    write_atomic(
        &dir.path().join(PROGRESS),
        &serde_json::to_vec(&rec).unwrap(),
    )
    .unwrap();
    let b = ok_backend();
    let out = run(dir.path(), &b, None, true, &AtomicBool::new(false)).unwrap();
    assert!(matches!(out, Outcome::Complete { computed: 0, .. }));
    assert_eq!(b.calls.load(Ordering::SeqCst), 0);
}

struct Other;
impl Backend for Other {
    fn describe(&self) -> String {
        "gpu (fake, f32)".into()
    }
    fn run_in(&self, batch: &Batch, _c: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        ok_backend().run(batch, &|_| {})
    }
}

#[test]
fn resume_on_another_engine_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    interrupted_after_two_chunks(dir.path());
    let mk = |allow_mixed| sink(dir.path(), "abc", allow_mixed, true);
    let never = AtomicBool::new(false);
    let e = go(mk(false), &Other, None, &never).unwrap_err();
    assert!(matches!(e, Error::Integrity(_)), "{e}");
    assert!(e.to_string().contains("started on fake"), "{e}");
    match go(mk(true), &Other, None, &never).unwrap() {
        Outcome::Complete { segments, .. } => assert_eq!(
            segments,
            vec![
                Segment {
                    start: 0,
                    end: 6,
                    backend: "fake".into()
                },
                Segment {
                    start: 6,
                    end: 10,
                    backend: "gpu (fake, f32)".into()
                },
            ]
        ),
        o => panic!("{o:?}"),
    }
}

/// A backend that answers a stop flag inside its run, as the GPU engine
/// does at its waits.
struct StopsInside;
impl Backend for StopsInside {
    // the same engine as `Fake`, so that the resume below is not a mix
    fn describe(&self) -> String {
        "fake".into()
    }
    fn run_in(&self, _batch: &Batch, _c: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        Err(SimError::Stopped)
    }
}

#[test]
fn a_stop_answered_inside_a_chunk_interrupts_and_never_falls_back() {
    let dir = tempfile::tempdir().unwrap();
    let fb = Fake {
        fail_after: None,
        calls: AtomicUsize::new(0),
    };
    let out = run(
        dir.path(),
        &StopsInside,
        Some(&fb),
        false,
        &AtomicBool::new(false),
    )
    .unwrap();
    assert_eq!(out, Outcome::Interrupted { done: 0, total: 10 });
    assert_eq!(
        fb.calls.load(Ordering::SeqCst),
        0,
        "the fallback ran after a stop"
    );
    assert!(!dir.path().join(RESULTS).exists());
    // the interrupted run resumes to completion
    let b = Fake {
        fail_after: None,
        calls: AtomicUsize::new(0),
    };
    let out = run(dir.path(), &b, None, true, &AtomicBool::new(false)).unwrap();
    assert!(
        matches!(out, Outcome::Complete { computed: 10, .. }),
        "{out:?}"
    );
}
