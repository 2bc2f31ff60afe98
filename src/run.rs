//! Running a sweep end to end: the job (points, plot plan, Pareto request)
//! checked before anything is created, the batch run with a progress
//! report, and the outputs: `results.csv`, `manifest.json`, one PNG and SVG per
//! index, and `pareto.csv`/`pareto.png`.
//!
//! Outputs are written to temporary names and renamed at the end, the
//! manifest last, so an interrupted run leaves nothing that looks complete.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Instant, SystemTime};

use crate::backend::batch::{Backend, InstanceResult};
use crate::error::{Error, IntegrityError};
use crate::model::config::resolved_config_json;
use crate::report::collect::Wants;
use crate::store::chunked;
use crate::store::manifest::{rfc3339, Manifest, SegmentRecord, ShardRecord};
use crate::store::shard::Shard;
use crate::store::source::{ChunkSource, SweepSlice};
use crate::sweep::refine::{RefineSettings, Refined};
use crate::sweep::step_check;

pub use crate::report::outputs::plot_failed;
use crate::report::outputs::{write_outputs, Outputs};
use crate::report::progress::ProgressReport;
use crate::report::sweep_plots::step_label;
use crate::store::outdir::{check_out_dir, check_shard_parent, holds_results, previous_outputs};
pub use crate::store::sizing::{chunk_for, default_chunk, memory_use, CHUNK_INSTANCE_STEPS};
use crate::sweep::job::{describe_instance, fingerprint, Job};

/// A summary of a finished run.
#[derive(Clone, Debug)]
pub struct Summary {
    pub instances: usize,
    pub diverged: usize,
    pub fallen: usize,
    /// The step check of the run (None with `--no-step-check`).
    pub step_check: Option<crate::sweep::step_check::StepCheck>,
    /// What the per-instance refinement found (`sim.dt = "auto"`).
    pub tally: Option<crate::sweep::tally::Tally>,
    /// Warnings of the step check and the spot checks (also printed).
    pub warnings: Vec<String>,
    pub instance_steps: u64,
    /// The instance-steps this process computed (less after a resume).
    pub instance_steps_run: u64,
    pub wall_s: f64,
    pub files: Vec<String>,
    pub notes: Vec<String>,
    /// One result per instance, in sweep order, with
    /// `RunOptions::keep_results` (empty otherwise).
    pub results: Vec<InstanceResult>,
    /// Each row's step and evidence, in sweep order, with
    /// `RunOptions::keep_results` (empty otherwise).
    pub refined: Vec<Refined>,
}

/// How a sweep runs: durability, resumption, sharding, fallback.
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
    /// (0: no check; `sim.dt = "auto"` samples `DEFAULT_SAMPLES` then).
    pub step_samples: usize,
    /// f32 spot checks: instances of an f32 run rerun on `verify_backend`
    /// (0: none).
    pub verify: usize,
    /// The f64 backend of the spot checks.
    pub verify_backend: Option<&'a dyn Backend>,
    /// Keep every result in `Summary::results` (the Python bindings,
    /// `tune`); otherwise the run holds a chunk at a time.
    pub keep_results: bool,
    /// Let `resume` continue on another engine (backend, precision) than
    /// the run was started on; the manifest then records each chunk's.
    pub allow_mixed: bool,
}

/// Runs a checked job on `backend`, writing into `dir`, every result kept
/// in `Summary::results`.
pub fn run_job(
    job: &Job,
    backend: &dyn Backend,
    dir: &Path,
    force: bool,
) -> Result<Summary, Error> {
    run_job_with(
        job,
        backend,
        dir,
        &RunOptions {
            force,
            keep_results: true,
            ..RunOptions::default()
        },
    )
}

/// Runs a checked job on `backend` into `dir` (or its shard's directory), in
/// durable chunks (`chunked::ChunkedRun`): a run killed at any point resumes
/// with `opts.resume`, and `results.csv` exists only once complete.
pub fn run_job_with(
    job: &Job,
    backend: &dyn Backend,
    base: &Path,
    opts: &RunOptions,
) -> Result<Summary, Error> {
    let dir_buf = match opts.shard {
        Some(sh) => base.join(sh.dir_name()),
        None => base.to_path_buf(),
    };
    let dir = dir_buf.as_path();
    let chunk = opts
        .chunk
        .unwrap_or_else(|| chunk_for(job, backend, opts.shard));
    // refused before anything is created if it cannot fit
    crate::sweep::expand::check_memory(
        &memory_use(job, opts.shard, Some(chunk), opts.keep_results),
        &job.file,
        "sweep",
    )?;
    let fp = fingerprint(job);
    if opts.shard.is_some() {
        check_shard_parent(base)?;
    }
    if dir.exists() && !dir.is_dir() {
        check_out_dir(dir, opts.force)?;
    }
    // the folder is this run's alone from here on
    let created = !dir.exists();
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let lock = match crate::store::lock::lock_dir(dir) {
        Ok(l) => l,
        Err(e) => {
            if created {
                let _ = std::fs::remove_dir(dir);
            }
            return Err(e.into());
        }
    };
    // an unreadable record proves nothing: --resume refuses it (exit 3)
    let interrupted = match chunked::read_progress(dir) {
        Ok(r) => r,
        Err(e) if opts.resume => return Err(e),
        Err(_) => None,
    };
    if opts.resume {
        if interrupted.is_none() && holds_results(dir) {
            if dir.join("results.csv").exists() && dir.join("manifest.json").exists() {
                return Err(crate::store::outdir::check_finished(
                    dir,
                    &fp,
                    opts.shard,
                    job.expanded.len(),
                ));
            }
            // a results.csv without its manifest, or a manifest without its
            // results, and no record: not a state this tool leaves
            return Err(IntegrityError::new(
                dir.display(),
                "holds a results.csv or manifest.json without the other and no progress.json: not a run hexsweep can resume or prove; --resume will not replace it (use --force, or another folder)",
            )
            .into());
        }
    } else {
        check_out_dir(dir, opts.force)?;
        if interrupted.is_some() && !opts.force {
            return Err(Error::Io {
                path: dir.display().to_string(),
                message: "holds an interrupted run (continue it with --resume, or replace it with --force)".into(),
            });
        }
    }
    let cleanup = move || {
        if created {
            let _ = std::fs::remove_file(dir.join(chunked::PARTIAL));
            let _ = std::fs::remove_file(dir.join(chunked::PROGRESS));
            drop(lock);
            let _ = std::fs::remove_dir(dir); // only if now empty
        }
    };
    // an old run no longer looks complete once its manifest is gone
    let old = if opts.force {
        let mut keep = vec![PathBuf::from(&job.file)];
        if let Some(p) = job.definition.get("points").and_then(|p| p.as_str()) {
            keep.push(PathBuf::from(p));
        }
        previous_outputs(dir, &keep)?
    } else {
        Vec::new()
    };
    if opts.force {
        let _ = std::fs::remove_file(dir.join("manifest.json"));
        let _ = std::fs::remove_file(dir.join("results.csv"));
    }
    let ex = &job.expanded;
    let total = ex.len();
    let ids = match opts.shard {
        Some(sh) => sh.range(total),
        None => 0..total,
    };
    let describe = |id: usize| describe_instance(job, id);
    // sim.dt = "auto": every instance refined on its own evidence, a chunk
    // at a time (`sweep::refine`); its sim.dt is dt_max meanwhile
    let auto = job.cfg.step.auto_dt;
    let sim = ex.sim.clone();
    // the instances are made a chunk at a time
    let source = SweepSlice {
        expanded: ex,
        ids: ids.clone(),
        sim: sim.clone(),
    };
    let n = ids.len();
    let steps = if sim == ex.sim && opts.shard.is_none() {
        ex.stats.instance_steps
    } else {
        source.steps(0..n)
    };
    // "auto" runs dt_max, dt_max/2 and dt_max/4 at least: 7 times the steps
    let min_work = if auto { steps.saturating_mul(7) } else { steps };
    let t0 = SystemTime::now();
    let start = Instant::now();
    let report = ProgressReport::new(
        min_work,
        n as u64,
        if opts.shard.is_some() {
            "shard"
        } else {
            "sweep"
        },
    );
    let never = AtomicBool::new(false);
    let run = chunked::ChunkedRun {
        dir,
        header: crate::store::results::results_header_with(job.keys(), auto),
        chunk,
        fingerprint: fp.clone(),
        allow_mixed: opts.allow_mixed,
        refine: auto.then(|| job.cfg.step.clone()),
    };
    let first = ids.start;
    let row = |i: usize, r: &Refined| {
        crate::store::results::refined_row(first + i, &ex.point(first + i), r)
    };
    let outcome = run.run(
        backend,
        opts.fallback,
        &source,
        &row,
        opts.resume && interrupted.is_some(),
        opts.stop.unwrap_or(&never),
        &chunked::Progressing {
            done: &|s| report.advance(s),
            grow: &|s| report.grow(s),
        },
    );
    report.finish();
    let (segments, computed, levels) = match outcome {
        Ok(chunked::Outcome::Complete {
            segments,
            computed,
            levels,
        }) => (segments, computed, levels),
        Ok(chunked::Outcome::Interrupted { done, total }) => {
            return Err(Error::Interrupted {
                dir: dir.display().to_string(),
                done,
                total,
            })
        }
        Err(Error::Sim(e)) if !opts.resume => {
            cleanup();
            return Err(e.into());
        }
        Err(e @ Error::Integrity(_)) => return Err(e),
        Err(e) => {
            return Err(Error::Io {
                path: dir.display().to_string(),
                message: e.to_string(),
            })
        }
    };
    // the work of this process alone (a resume recovers the rest)
    let steps_run = if auto {
        levels.iter().map(|l| l.instance_steps).sum()
    } else {
        source.steps(n - computed.min(n)..n)
    };
    let wall = start.elapsed().as_secs_f64();
    let t1 = SystemTime::now();
    // the samples of the step check and the spot checks (positions in ids)
    let check_local = match (auto, opts.step_samples) {
        (false, s) if s > 0 => step_check::sample_range(&ex.points, ids.clone(), s),
        _ => Vec::new(),
    };
    let verify_local = match opts.verify_backend {
        Some(_) if opts.verify > 0 && backend.is_f32() => {
            step_check::sample_range(&ex.points, ids.clone(), opts.verify)
        }
        _ => Vec::new(),
    };
    let mut wanted: Vec<usize> = check_local
        .iter()
        .chain(&verify_local)
        .map(|&j| first + j)
        .collect();
    wanted.sort_unstable();
    wanted.dedup();
    // one pass over results.csv, row by row
    let rpath = dir.join("results.csv");
    let kept = crate::report::collect::collect(
        job,
        &rpath,
        ids.clone(),
        &Wants {
            plots: opts.shard.is_none(),
            pareto: job.pareto.filter(|_| opts.shard.is_none()),
            samples: wanted.clone(),
            all: opts.keep_results,
            tally: auto.then(|| RefineSettings::new(&job.cfg.step, backend.is_f32())),
        },
    )
    .map_err(|e| match e {
        // a file this run wrote and verified that does not read back
        Error::Input { path, message } => Error::Io { path, message },
        e => e,
    })?;
    let result_of = |j: usize| -> InstanceResult {
        kept.sampled[wanted.binary_search(&(first + j)).expect("a sampled id")]
    };
    // the sampled step check of a fixed dt ("auto" has each row's evidence)
    let check_start = Instant::now();
    let check = match auto {
        true => None,
        // an empty shard's check is empty and converged (merge counts it)
        false if opts.step_samples == 0 => None,
        false => {
            let sids: Vec<usize> = check_local.iter().map(|&j| first + j).collect();
            Some(
                step_check::check_run(
                    backend,
                    &sids,
                    sids.iter().map(|&i| ex.instance(i)).collect(),
                    check_local.iter().map(|&j| result_of(j)).collect(),
                    &sim,
                    job.cfg.step.rtol,
                )
                .map_err(Error::Sim)?,
            )
        }
    };
    let check_s = check_start.elapsed().as_secs_f64();
    let mut warnings = Vec::new();
    let mut tally = kept.tally.clone();
    if let Some(t) = tally.as_mut() {
        t.add_wall(&levels);
        eprintln!("{}", t.summary_line());
        warnings.extend(t.warning());
    }
    if let Some(c) = &check {
        eprintln!("{}", c.summary_line(&describe));
        warnings.extend(c.warning(&describe));
    }
    // f32 spot checks on an f64 backend
    let verify = match opts.verify_backend {
        Some(vb) if !verify_local.is_empty() => {
            let sids: Vec<usize> = verify_local.iter().map(|&j| first + j).collect();
            let sample: Vec<_> = sids.iter().map(|&i| ex.instance(i)).collect();
            let mine: Vec<InstanceResult> = verify_local.iter().map(|&j| result_of(j)).collect();
            let v = crate::sweep::verify::Verify::run(vb, &sim, sample, &sids, &mine)
                .map_err(Error::Sim)?;
            eprintln!("{}", v.summary_line());
            warnings.extend(v.warning());
            Some(v)
        }
        _ => None,
    };
    for w in &warnings {
        eprintln!("{w}");
    }
    let tally_steps = tally.as_ref().map(|t| t.instance_steps);
    let verdict = match &tally {
        Some(t) => Some(t.verdict()),
        None => check.as_ref().map(|c| c.verdict()),
    };
    for f in old {
        if f.file_name().is_some_and(|n| n != "results.csv") {
            let _ = std::fs::remove_file(f);
        }
    }
    let Outputs {
        mut files,
        notes,
        missing_plots,
    } = write_outputs(
        job,
        &kept,
        dir,
        opts.shard.is_some(),
        &step_label(job, tally.as_ref()),
        verdict.as_deref(),
    )?;
    let (diverged, fallen) = (kept.diverged, kept.fallen);
    files.push("manifest.json".into());
    let step_json = check.as_ref().map(|c| {
        let mut v = c.to_json();
        if let Some(o) = v.as_object_mut() {
            o.insert("wall_s".into(), check_s.into());
        }
        v
    });
    let manifest = Manifest {
        hexsweep_version: env!("CARGO_PKG_VERSION").into(),
        command: "sweep".into(),
        config_file: job.file.clone(),
        config: resolved_config_json(&job.cfg),
        sweep: job.definition.clone(),
        grid_order: "row-major: the first axis varies slowest".into(),
        swept_keys: job.keys().to_vec(),
        backend: backend.describe(),
        config_hash: fp,
        total_instances: total,
        shard: opts.shard.map(|sh| ShardRecord {
            index: sh.index,
            count: sh.count,
            ids: [ids.start, ids.end],
        }),
        start: rfc3339(t0),
        end: rfc3339(t1),
        instances: n,
        dt: (!auto).then_some(sim.dt),
        dt_per_shard: None,
        diverged,
        fallen,
        step_check: step_json.unwrap_or_default(),
        dt_auto: serde_json::to_value(&tally).map_err(|e| Error::io(dir, e))?,
        verify: serde_json::to_value(&verify).map_err(|e| Error::io(dir, e))?,
        warnings: warnings.clone(),
        instance_steps: tally.as_ref().map_or(steps, |t| t.instance_steps),
        wall_s: wall,
        instance_steps_run: steps_run,
        instance_steps_per_s: steps_run as f64 / wall.max(1e-9),
        segments: segments
            .iter()
            .map(|s| SegmentRecord {
                ids: [first + s.start, first + s.end],
                backend: s.backend.clone(),
            })
            .collect(),
        files: files.clone(),
        notes: notes.clone(),
        merged_from: Vec::new(),
        backends: Vec::new(),
        peak_memory_bytes: crate::sweep::expand::peak_memory(),
        chunk: Some(chunk.min(n)),
        results_sha256: chunked::completed_checksum(dir)?,
        missing_plots,
    };
    chunked::fault("before-manifest");
    manifest.write(dir)?;
    chunked::finish(dir).map_err(|e| Error::io(dir, e))?;
    Ok(Summary {
        instances: n,
        diverged,
        fallen,
        step_check: check,
        tally,
        warnings,
        instance_steps: tally_steps.unwrap_or(steps),
        instance_steps_run: steps_run,
        wall_s: wall,
        files,
        notes,
        results: kept.all,
        refined: kept.all_refined,
    })
}
