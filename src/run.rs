//! A sweep end to end, the only pipeline: the job checked and sized, the
//! output folder opened and locked (`store::folder`), the chunks computed
//! (`store::chunked`, or in memory), the rows collected (`report::collect`),
//! the checks after the run (`sweep::checks`), the plots and Pareto front
//! (`report::outputs`), and the manifest assembled from the run's record
//! (`store::record`) and written last, so an interrupted run leaves nothing
//! that looks complete.
//!
//! A run into a folder (`run_job_with`) is what `hexsweep sweep` does; a run
//! in memory (`run_in_memory`) is the same pipeline without the folder, its
//! rows returned (the Python bindings, `tune`, `figures`). What happens is
//! told to the observer of the options; the library prints nothing.

use std::ops::Range;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime};

use crate::backend::batch::{Backend, InstanceResult};
use crate::error::{Error, SimError};
use crate::observe::{RunObserver, Silent, Warning, WarningKind};
use crate::report::collect::{Collected, Wants};
use crate::store::chunked::{self, Chunks, Outcome, Segment};
use crate::store::folder::{FolderPolicy, RunFolder};
use crate::store::manifest::Manifest;
use crate::store::record::RunRecord;
use crate::store::shard::Shard;
use crate::store::source::{ChunkSource, SweepSlice};
use crate::sweep::checks::{CheckRun, Checks, Samples};
use crate::sweep::refine::{LevelRun, RefineSettings, Refined};

pub use crate::report::outputs::plot_failed;
use crate::report::outputs::{write_outputs, Outputs};
use crate::report::sweep_plots::step_label;
pub(crate) use crate::store::sizing::chunk_for;
pub use crate::store::sizing::memory_use;
use crate::sweep::job::Job;

/// A summary of a finished run.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The instances of the run (a shard's, for a shard).
    pub instances: usize,
    /// How many of them ended `diverged`.
    pub diverged: usize,
    /// How many of them ended `fallen`.
    pub fallen: usize,
    /// The step check of the run (None with `--no-step-check`).
    pub step_check: Option<crate::sweep::step_check::StepCheck>,
    /// What the per-instance refinement found (`sim.dt = "auto"`).
    pub tally: Option<crate::sweep::tally::Tally>,
    /// The f32 spot checks.
    pub verify: Option<crate::sweep::verify::Verify>,
    /// Warnings of the step check and the spot checks (also told to the
    /// observer).
    pub warnings: Vec<Warning>,
    /// The instance-steps of every row (every level run, for `sim.dt = "auto"`).
    pub instance_steps: u64,
    /// The instance-steps this process computed (less after a resume).
    pub instance_steps_run: u64,
    /// The computing's wall time.
    pub wall_s: f64,
    /// The whole call's wall time: computing, checks and outputs.
    pub total_wall_s: f64,
    /// The files written into the folder (empty for a run in memory).
    pub files: Vec<String>,
    /// Notes on the outputs, such as why there are no plots or why they were thinned.
    pub notes: Vec<String>,
    /// One result per instance, in sweep order, with
    /// `RunOptions::keep_results` or in memory (empty otherwise).
    pub results: Vec<InstanceResult>,
    /// Each row's step and evidence, in sweep order, with
    /// `RunOptions::keep_results` or in memory (empty otherwise).
    pub refined: Vec<Refined>,
    /// The run's record, as manifest.json holds it (in memory too).
    pub manifest: Manifest,
}

/// How a sweep runs: durability, resumption, sharding, fallback, checks,
/// and who is told.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Replace the results of an earlier run.
    pub force: bool,
    /// Continue an interrupted run (or start one if none is there).
    pub resume: bool,
    /// Instances per durable chunk (None: about `CHUNK_INSTANCE_STEPS`).
    pub chunk: Option<usize>,
    /// Run only this shard, into `DIR/shard-K-of-N`.
    pub shard: Option<Shard>,
    /// The backend that takes over the remaining chunks if `backend` fails.
    pub fallback: Option<&'a dyn Backend>,
    /// Set (by Ctrl-C) to stop after the current chunk.
    pub stop: Option<&'a AtomicBool>,
    /// The step-size check: instances sampled and rerun at dt/2 and dt/4
    /// (0: no check; `sim.dt = "auto"` has each row's evidence instead).
    pub step_samples: usize,
    /// f32 spot checks: instances of an f32 run rerun on `verify_backend`
    /// (0: none).
    pub verify: usize,
    /// The f64 backend of the spot checks.
    pub verify_backend: Option<&'a dyn Backend>,
    /// Keep every result in `Summary::results` (a run in memory always
    /// does); otherwise the run holds a chunk at a time.
    pub keep_results: bool,
    /// Let `resume` continue on another engine (backend, precision) than
    /// the run was started on; the manifest then records each chunk's.
    pub allow_mixed: bool,
    /// Told of the progress, the checks' verdicts and the warnings (None:
    /// nobody).
    pub observer: Option<&'a dyn RunObserver>,
    /// The word the progress is labelled with (None: `sweep`, or `shard`).
    pub label: Option<&'a str>,
}

impl RunOptions<'_> {
    fn observer(&self) -> &dyn RunObserver {
        self.observer.unwrap_or(&Silent)
    }
}

/// Runs a checked job on `backend`, writing into `dir`, every result kept
/// in `Summary::results`.
pub fn run_job(
    job: &Job,
    backend: &dyn Backend,
    dir: &Path,
    force: bool,
) -> Result<Summary, Error> {
    let opts = RunOptions {
        force,
        keep_results: true,
        ..RunOptions::default()
    };
    run_job_with(job, backend, dir, &opts)
}

/// Runs a checked job on `backend` into `base` (or its shard's folder), in
/// durable chunks (`chunked::ChunkedRun`): a run killed at any point resumes
/// with `opts.resume`, and `results.csv` exists only once complete.
pub fn run_job_with(
    job: &Job,
    backend: &dyn Backend,
    base: &Path,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    pipeline(job, backend, Some(base), opts)
}

/// Runs a checked job on `backend` in memory: the same chunks, checks and
/// record as a run into a folder, every row returned, nothing written.
/// A stop (Ctrl-C) ends it with `SimError::Stopped`.
pub fn run_in_memory(
    job: &Job,
    backend: &dyn Backend,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    pipeline(job, backend, None, opts)
}

/// The phases of a run, in order.
fn pipeline(
    job: &Job,
    backend: &dyn Backend,
    base: Option<&Path>,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let call = Instant::now();
    let obs = opts.observer();
    let plan = RunPlan::new(job, backend, opts, base.is_none())?;
    let policy = FolderPolicy {
        force: opts.force,
        resume: opts.resume,
        shard: opts.shard,
    };
    let mut folder = base.map(|b| RunFolder::open(b, job, policy)).transpose()?;
    if let Some(w) = job.expanded.stability_warning() {
        obs.warning(&Warning::new(WarningKind::StabilityLimit, w));
    }
    obs.started(plan.label, plan.ids.len() as u64, plan.min_work);
    let ran = plan.compute(backend, folder.as_mut(), opts)?;
    let kept = plan.collect(folder.as_ref(), &ran.rows)?;
    if kept.diverged > 0 {
        obs.warning(&Warning::new(
            WarningKind::Unreliable,
            format!(
                "{} of {} rows diverged (a state or an index sum not finite, or an index beyond {:e}): they report no indices and are marked diverged in results.csv",
                kept.diverged,
                plan.ids.len(),
                crate::backend::batch::ABSURD_INDEX
            ),
        ));
    }
    let checks = CheckRun {
        job,
        backend,
        verify_backend: opts.verify_backend,
        sim: &job.expanded.sim,
        samples: &plan.samples,
        sampled: &kept.sampled,
        sampled_dt: &kept.sampled_dt,
        observer: obs,
    }
    .run(kept.tally.clone(), &ran.levels)?;
    obs.finished();
    let outputs = match folder.as_mut() {
        Some(f) => plan.outputs(f, &kept, &checks, obs, opts.stop)?,
        None => Outputs::default(),
    };
    let record = plan.record(&ran, &kept, &checks, outputs, folder.as_ref())?;
    let manifest = record.manifest()?;
    if let Some(f) = &folder {
        chunked::fault("before-manifest");
        manifest.write(f.dir())?;
        chunked::finish(f.dir())?;
    }
    Ok(plan.summary(ran, kept, checks, manifest, call))
}

/// What a run is, decided before anything is created: its ids, its chunk
/// (within the memory there is), its step, its samples.
struct RunPlan<'a> {
    job: &'a Job,
    label: &'a str,
    ids: Range<usize>,
    chunk: usize,
    /// The instance-steps of the rows at the job's step.
    steps: u64,
    /// The least work the run does (`"auto"`: three steps at least).
    min_work: u64,
    samples: Samples,
    keep_all: bool,
    /// The engine computes in f32 (its noise floor is higher).
    f32: bool,
    shard: Option<Shard>,
    /// The engine's name (`Backend::describe`).
    backend: String,
}

/// What the chunks made.
struct Ran {
    segments: Vec<Segment>,
    /// Instances computed by this process.
    computed: usize,
    levels: Vec<LevelRun>,
    /// In memory: every row (empty for a folder, whose rows are its file).
    rows: Vec<Refined>,
    start: SystemTime,
    end: SystemTime,
    wall_s: f64,
}

impl<'a> RunPlan<'a> {
    fn new(
        job: &'a Job,
        backend: &dyn Backend,
        opts: &'a RunOptions,
        in_memory: bool,
    ) -> Result<Self, Error> {
        let ex = &job.expanded;
        let ids = opts.shard.map_or(0..ex.len(), |sh| sh.range(ex.len()));
        let chunk = opts
            .chunk
            .unwrap_or_else(|| chunk_for(job, backend, opts.shard));
        let keep_all = opts.keep_results || in_memory;
        // refused before anything is created if it cannot fit
        crate::sweep::expand::check_memory(
            &memory_use(job, opts.shard, Some(chunk), keep_all),
            &job.file,
            "sweep",
        )?;
        let steps = match opts.shard {
            None => ex.stats.instance_steps,
            Some(_) => ex.steps(ids.clone(), &ex.sim),
        };
        let verify = match opts.verify_backend {
            Some(_) if backend.is_f32() => opts.verify,
            _ => 0,
        };
        Ok(RunPlan {
            job,
            label: opts.label.unwrap_or(match opts.shard {
                Some(_) => "shard",
                None => "sweep",
            }),
            samples: Samples::choose(job, ids.clone(), opts.step_samples, verify),
            ids,
            chunk,
            steps,
            min_work: job.work_least(steps),
            keep_all,
            f32: backend.is_f32(),
            shard: opts.shard,
            backend: backend.describe(),
        })
    }

    fn source(&self) -> SweepSlice<'a> {
        SweepSlice {
            expanded: &self.job.expanded,
            ids: self.ids.clone(),
            sim: self.job.expanded.sim.clone(),
        }
    }

    fn chunks<'o>(&self, obs: &'o dyn RunObserver) -> Chunks<'o> {
        let auto = self.job.cfg.step.auto_dt;
        Chunks {
            chunk: self.chunk,
            refine: auto.then(|| self.job.cfg.step.clone()),
            observer: obs,
        }
    }

    /// The chunks, into the folder (durable, resumable) or in memory.
    fn compute(
        &self,
        backend: &dyn Backend,
        folder: Option<&mut RunFolder>,
        opts: &RunOptions,
    ) -> Result<Ran, Error> {
        let never = AtomicBool::new(false);
        let stop = opts.stop.unwrap_or(&never);
        let (start, clock) = (SystemTime::now(), Instant::now());
        let chunks = self.chunks(opts.observer());
        let (outcome, rows) = match folder {
            None => {
                let m = chunks.run_in_memory(backend, opts.fallback, &self.source(), stop)?;
                (Ok(m.outcome), m.rows)
            }
            Some(f) => (
                self.compute_into(f, chunks, backend, opts, stop),
                Vec::new(),
            ),
        };
        let (segments, computed, levels) = match outcome? {
            Outcome::Complete {
                segments,
                computed,
                levels,
            } => (segments, computed, levels),
            // in memory: nothing to resume
            Outcome::Interrupted { .. } => return Err(SimError::Stopped.into()),
        };
        Ok(Ran {
            segments,
            computed,
            levels,
            rows,
            start,
            end: SystemTime::now(),
            wall_s: clock.elapsed().as_secs_f64(),
        })
    }

    /// The chunks into the folder's `results.csv`; a stop is
    /// `Error::Interrupted` (continue with `--resume`).
    fn compute_into(
        &self,
        folder: &mut RunFolder,
        chunks: Chunks,
        backend: &dyn Backend,
        opts: &RunOptions,
        stop: &AtomicBool,
    ) -> Result<Outcome, Error> {
        let job = self.job;
        let auto = job.cfg.step.auto_dt;
        let dir = folder.dir().to_path_buf();
        let run = chunked::ChunkedRun {
            dir: &dir,
            header: crate::store::results::results_header_with(job.keys(), auto),
            fingerprint: crate::sweep::job::fingerprint(job),
            allow_mixed: opts.allow_mixed,
            chunks,
        };
        let (first, ex) = (self.ids.start, &job.expanded);
        let row = |i: usize, r: &Refined| {
            crate::store::results::refined_row(first + i, &ex.point(first + i), r)
        };
        let resumes = folder.resumes(opts.resume);
        match run.run(backend, opts.fallback, &self.source(), &row, resumes, stop) {
            Ok(Outcome::Interrupted { done, total }) => Err(Error::Interrupted {
                dir: dir.display().to_string(),
                done,
                total,
            }),
            Ok(o) => Ok(o),
            Err(Error::Sim(e)) if !opts.resume => {
                folder.discard();
                Err(e.into())
            }
            Err(e @ Error::Integrity(_)) => Err(e),
            // said as this run's folder's error (the path first)
            Err(e @ Error::Io { .. }) => Err(e),
            Err(e) => Err(e.as_output(&dir)),
        }
    }

    /// One pass over the rows (the folder's `results.csv`, or memory),
    /// keeping what the plots, the Pareto front and the checks need.
    fn collect(&self, folder: Option<&RunFolder>, rows: &[Refined]) -> Result<Collected, Error> {
        let job = self.job;
        let on_disk = folder.is_some();
        let whole = on_disk && self.shard.is_none();
        let wants = Wants {
            plots: whole,
            pareto: job.pareto.filter(|_| whole),
            samples: self.samples.wanted.clone(),
            // in memory the rows are all held already
            all: self.keep_all && on_disk,
            tally: job
                .cfg
                .step
                .auto_dt
                .then(|| RefineSettings::new(&job.cfg.step, self.f32)),
        };
        let ids = self.ids.clone();
        match folder {
            None => crate::report::collect::collect_memory(job, rows, ids, &wants),
            Some(f) => {
                let path = f.dir().join("results.csv");
                crate::report::collect::collect(job, &path, ids, &wants).map_err(|e| match e {
                    // a file this run wrote and verified that does not read back
                    Error::Input { path, message } => Error::Output { path, message },
                    e => e,
                })
            }
        }
    }

    /// The plots and the Pareto front beside the results (after the old
    /// run's outputs, with `force`, are gone).
    fn outputs(
        &self,
        folder: &mut RunFolder,
        kept: &Collected,
        checks: &Checks,
        obs: &dyn RunObserver,
        stop: Option<&AtomicBool>,
    ) -> Result<Outputs, Error> {
        folder.remove_old_outputs();
        let never = AtomicBool::new(false);
        let mut outputs = write_outputs(
            self.job,
            kept,
            folder.dir(),
            self.shard.is_some(),
            crate::report::outputs::Subtitle {
                dt: &step_label(self.job, checks.tally.as_ref()),
                verdict: checks.verdict().as_deref(),
            },
            obs,
            stop.unwrap_or(&never),
        )?;
        outputs.files.push("manifest.json".into());
        Ok(outputs)
    }

    /// The run's record: what ran, when, what the checks found.
    fn record<'r>(
        &'r self,
        ran: &'r Ran,
        kept: &Collected,
        checks: &'r Checks,
        outputs: Outputs,
        folder: Option<&RunFolder>,
    ) -> Result<RunRecord<'r>, Error> {
        let auto = self.job.cfg.step.auto_dt;
        let n = self.ids.len();
        // the work of this process alone (a resume recovers the rest)
        let steps_run = match auto {
            true => ran.levels.iter().map(|l| l.instance_steps).sum(),
            false => self.source().steps(n - ran.computed.min(n)..n),
        };
        let results_sha256 = match folder {
            Some(f) => chunked::completed_checksum(f.dir())?,
            None => None,
        };
        Ok(RunRecord {
            job: self.job,
            backend: self.backend.clone(),
            shard: self.shard,
            ids: self.ids.clone(),
            start: ran.start,
            end: ran.end,
            chunk: self.chunk,
            dt: (!auto).then_some(self.job.expanded.sim.dt),
            diverged: kept.diverged,
            fallen: kept.fallen,
            checks,
            instance_steps: checks
                .tally
                .as_ref()
                .map_or(self.steps, |t| t.instance_steps),
            instance_steps_run: steps_run,
            wall_s: ran.wall_s,
            segments: &ran.segments,
            files: outputs.files,
            notes: outputs.notes,
            missing_plots: outputs.missing_plots,
            results_sha256,
        })
    }

    /// What the caller gets back.
    fn summary(
        &self,
        ran: Ran,
        kept: Collected,
        checks: Checks,
        manifest: Manifest,
        call: Instant,
    ) -> Summary {
        // in memory the rows are the run's; from a folder, what was kept
        let (results, refined) = match ran.rows.is_empty() {
            true => (kept.all, kept.all_refined),
            false => (ran.rows.iter().map(|r| r.result).collect(), ran.rows),
        };
        Summary {
            instances: self.ids.len(),
            diverged: kept.diverged,
            fallen: kept.fallen,
            step_check: checks.step_check,
            tally: checks.tally,
            verify: checks.verify,
            warnings: checks.warnings,
            instance_steps: manifest.instance_steps,
            instance_steps_run: manifest.instance_steps_run,
            wall_s: ran.wall_s,
            total_wall_s: call.elapsed().as_secs_f64(),
            files: manifest.files.clone(),
            notes: manifest.notes.clone(),
            results,
            refined,
            manifest,
        }
    }
}
