//! A sweep end to end, the only pipeline: the job checked and sized, the
//! place of its rows claimed (a folder opened and locked, `store::folder`;
//! or memory: `run::sink`), the chunks computed into it by the step policy
//! (`store::chunk_compute`, `sweep::policy`), the rows collected (`report::collect`),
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
use crate::error::Error;
use crate::observe::{RunObserver, Silent, Warning, WarningKind};
use crate::report::collect::{Collected, Wants};
use crate::report::outputs::{write_outputs, Outputs};
use crate::report::sweep_plots::step_label;
use crate::store::chunk_compute::{Chunks, Outcome};
use crate::store::columnar::Format;
use crate::store::folder::FolderPolicy;
use crate::store::manifest::Manifest;
use crate::store::record::RunRecord;
use crate::store::shard::Shard;
use crate::store::sink::Segment;
use crate::store::sizing::{chunk_for, memory_use};
use crate::store::source::{ChunkSource, SweepSlice};
use crate::sweep::checks::{CheckRun, Checks, Samples};
use crate::sweep::job::Job;
use crate::sweep::policy::StepPolicy;
use crate::sweep::refine::{LevelRun, Refined};

mod sink;
use sink::{FolderSink, MemorySink, RunSink};

/// A summary of a finished run: its record (`manifest`, as manifest.json
/// holds it: the counts, the work, the files), what the checks found, and
/// the rows.
#[derive(Clone, Debug)]
pub struct Summary {
    /// The step check of the run (None with `--no-step-check`).
    pub step_check: Option<crate::sweep::step_check::StepCheck>,
    /// What the per-instance refinement found (`sim.dt = "auto"`).
    pub tally: Option<crate::sweep::tally::Tally>,
    /// The f32 spot checks.
    pub verify: Option<crate::sweep::verify::Verify>,
    /// Warnings of the step check and the spot checks (also told to the
    /// observer).
    pub warnings: Vec<Warning>,
    /// The whole call's wall time: computing, checks and outputs (the
    /// computing's alone is `manifest.wall_s`).
    pub total_wall_s: f64,
    /// One result per instance, in sweep order, with
    /// `RunOptions::keep_results` or in memory (empty otherwise).
    pub results: Vec<InstanceResult>,
    /// Each row's step, evidence and work, in sweep order, with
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
    /// How each row's step is chosen, instead of the job's own policy
    /// (`Job::policy`): another estimator under trial, or a test's double.
    pub policy: Option<&'a dyn StepPolicy>,
    /// The format of the results table of a run into a folder
    /// (`results.csv`, or `results.parquet` written from it once verified;
    /// None: CSV, or on a resume the interrupted run's).
    pub output_format: Option<Format>,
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
/// durable chunks (`store::chunked`): a run killed at any point resumes
/// with `opts.resume`, and `results.csv` exists only once complete.
pub fn run_job_with(
    job: &Job,
    backend: &dyn Backend,
    base: &Path,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let own = job.policy();
    let policy = opts.policy.unwrap_or(own.as_dyn());
    let folder = FolderPolicy {
        force: opts.force,
        resume: opts.resume,
        shard: opts.shard,
    };
    let evidence = policy.judged_by().is_some();
    let mut sink = FolderSink::new(
        job,
        base,
        folder,
        (evidence, opts.output_format),
        opts.allow_mixed,
        opts.observer(),
    );
    pipeline(job, backend, policy, &mut sink, opts)
}

/// Runs a checked job on `backend` in memory: the same chunks, checks and
/// record as a run into a folder, every row returned, nothing written.
/// A stop (Ctrl-C) ends it with `SimError::Stopped`.
pub fn run_in_memory(
    job: &Job,
    backend: &dyn Backend,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let own = job.policy();
    let policy = opts.policy.unwrap_or(own.as_dyn());
    pipeline(job, backend, policy, &mut MemorySink::default(), opts)
}

/// The phases of a run, in order, into `sink`.
fn pipeline(
    job: &Job,
    backend: &dyn Backend,
    policy: &dyn StepPolicy,
    sink: &mut dyn RunSink,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let call = Instant::now();
    let obs = opts.observer();
    let plan = RunPlan::new(job, backend, policy, opts, sink.holds_rows())?;
    sink.claim()?;
    if let Some(w) = job.expanded.stability_warning() {
        obs.warning(&Warning::new(WarningKind::StabilityLimit, w));
    }
    obs.started(plan.label, plan.ids.len() as u64, plan.min_work);
    obs.bounded(plan.max_work);
    let ran = plan.compute(backend, sink, opts)?;
    let mut kept = plan.collect(sink)?;
    if kept.diverged > 0 {
        obs.warning(&diverged_warning(kept.diverged, plan.ids.len()));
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
        stop: opts.stop,
    }
    .run(kept.tally.clone(), &ran.levels)?;
    obs.finished();
    let outputs = sink.outputs(&mut |dir| plan.outputs(dir, &kept, &checks, obs, opts.stop))?;
    let record = plan.record(&ran, &kept, &checks, outputs, sink.checksum()?);
    let manifest = record.manifest()?;
    sink.commit(&manifest)?;
    let rows = sink.rows(&mut kept);
    Ok(plan.summary(rows, checks, manifest, call))
}

/// The warning of a run whose rows diverged.
fn diverged_warning(diverged: usize, rows: usize) -> Warning {
    Warning::new(
        WarningKind::Unreliable,
        format!(
            "{diverged} of {rows} rows diverged (a state or an index sum not finite, or an index beyond {:e}): they report no indices and are marked diverged in results.csv",
            crate::backend::batch::ABSURD_INDEX
        ),
    )
}

/// What a run is, decided before anything is created: its ids, its chunk
/// (within the memory there is), its step policy, its samples.
struct RunPlan<'a> {
    job: &'a Job,
    label: &'a str,
    ids: Range<usize>,
    chunk: usize,
    /// How each row's step is chosen.
    policy: &'a dyn StepPolicy,
    /// The instance-steps of the rows at the job's step.
    steps: u64,
    /// The least work the run does (as the policy says).
    min_work: u64,
    /// The most it can do, its step check included (progress's total).
    max_work: u64,
    samples: Samples,
    /// Every row is wanted back (`RunOptions::keep_results`).
    keep_results: bool,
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
    start: SystemTime,
    end: SystemTime,
    wall_s: f64,
}

impl<'a> RunPlan<'a> {
    fn new(
        job: &'a Job,
        backend: &dyn Backend,
        policy: &'a dyn StepPolicy,
        opts: &'a RunOptions,
        holds_rows: bool,
    ) -> Result<Self, Error> {
        let ex = &job.expanded;
        let ids = opts.shard.map_or(0..ex.len(), |sh| sh.range(ex.len()));
        let chunk = opts
            .chunk
            .unwrap_or_else(|| chunk_for(job, backend, opts.shard));
        // refused before anything is created if it cannot fit
        crate::sweep::expand::check_memory(
            &memory_use(
                job,
                opts.shard,
                Some(chunk),
                opts.keep_results || holds_rows,
            ),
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
        // a policy that judges each row has its evidence: no sampled check
        let step_samples = match policy.judged_by() {
            Some(_) => 0,
            None => opts.step_samples,
        };
        let samples = Samples::choose(job, ids.clone(), step_samples, verify);
        let check_work = crate::sweep::checks::step_check_work(&samples, ex, &ex.sim);
        Ok(RunPlan {
            job,
            label: opts.label.unwrap_or(match opts.shard {
                Some(_) => "shard",
                None => "sweep",
            }),
            samples,
            max_work: policy.work_bound(steps).saturating_add(check_work),
            ids,
            chunk,
            policy,
            steps,
            min_work: policy.work_least(steps),
            keep_results: opts.keep_results,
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

    /// The chunks, into the sink; a stop ends the run with the sink's
    /// error (a folder's: continue with resume).
    fn compute(
        &self,
        backend: &dyn Backend,
        sink: &mut dyn RunSink,
        opts: &RunOptions,
    ) -> Result<Ran, Error> {
        let (start, clock) = (SystemTime::now(), Instant::now());
        let chunks = Chunks {
            chunk: self.chunk,
            policy: self.policy,
            observer: opts.observer(),
            stop: opts.stop,
        };
        let outcome = chunks.run(backend, opts.fallback, &self.source(), sink);
        match outcome {
            Ok(Outcome::Complete {
                segments,
                computed,
                levels,
            }) => Ok(Ran {
                segments,
                computed,
                levels,
                start,
                end: SystemTime::now(),
                wall_s: clock.elapsed().as_secs_f64(),
            }),
            Ok(Outcome::Interrupted { done, total }) => Err(sink.stopped(done, total)),
            Err(e) => Err(sink.failed(e)),
        }
    }

    /// One pass over the rows, keeping what the plots, the Pareto front
    /// and the checks need.
    fn collect(&self, sink: &dyn RunSink) -> Result<Collected, Error> {
        let whole = self.shard.is_none();
        let wants = Wants {
            plots: whole,
            pareto: self.job.pareto.filter(|_| whole),
            samples: self.samples.wanted.clone(),
            all: self.keep_results,
            tally: Some(self.policy),
        };
        sink.collect(self.job, self.ids.clone(), &wants)
    }

    /// The plots and the Pareto front in `dir`, beside the results.
    fn outputs(
        &self,
        dir: &Path,
        kept: &Collected,
        checks: &Checks,
        obs: &dyn RunObserver,
        stop: Option<&AtomicBool>,
    ) -> Result<Outputs, Error> {
        let never = AtomicBool::new(false);
        write_outputs(
            self.job,
            kept,
            dir,
            self.shard.is_some(),
            crate::report::outputs::Subtitle {
                dt: &step_label(self.job, checks.tally.as_ref()),
                verdict: checks.verdict().as_deref(),
            },
            obs,
            stop.unwrap_or(&never),
        )
    }

    /// The run's record: what ran, when, what the checks found.
    fn record<'r>(
        &'r self,
        ran: &'r Ran,
        kept: &Collected,
        checks: &'r Checks,
        outputs: Outputs,
        results_sha256: Option<String>,
    ) -> RunRecord<'r> {
        let n = self.ids.len();
        // the work of this process alone (a resume recovers the rest)
        let steps_run = match ran.levels.is_empty() {
            false => ran.levels.iter().map(|l| l.instance_steps).sum(),
            true => self.source().steps(n - ran.computed.min(n)..n),
        };
        RunRecord {
            job: self.job,
            backend: self.backend.clone(),
            shard: self.shard,
            ids: self.ids.clone(),
            start: ran.start,
            end: ran.end,
            chunk: self.chunk,
            dt: self
                .policy
                .judged_by()
                .is_none()
                .then_some(self.job.expanded.sim.dt),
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
        }
    }

    /// What the caller gets back.
    fn summary(
        &self,
        rows: Vec<Refined>,
        checks: Checks,
        manifest: Manifest,
        call: Instant,
    ) -> Summary {
        Summary {
            step_check: checks.step_check,
            tally: checks.tally,
            verify: checks.verify,
            warnings: checks.warnings,
            total_wall_s: call.elapsed().as_secs_f64(),
            results: rows.iter().map(|r| r.result).collect(),
            refined: rows,
            manifest,
        }
    }
}
