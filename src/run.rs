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

use crate::backend::batch::{Backend, Batch, InstanceResult, Status};
use crate::error::{Error, IntegrityError};
use crate::model::config::resolved_config_json;
use crate::model::params::Value;
use crate::report::plot::{self, Scatter};
use crate::store::chunked;
use crate::store::manifest::{rfc3339, Manifest, SegmentRecord, ShardRecord};
use crate::store::shard::Shard;
use crate::sweep::step_check;

use crate::report::progress::ProgressReport;
use crate::report::sweep_plots::draw_plots;
use crate::store::outdir::{
    check_out_dir, check_shard_parent, holds_results, previous_outputs, write_atomically,
};
use crate::sweep::job::{describe_instance, fingerprint, Job};
use crate::sweep::plan::PlotPlan;

/// A summary of a finished run.
#[derive(Clone, Debug)]
pub struct Summary {
    pub instances: usize,
    pub diverged: usize,
    pub fallen: usize,
    /// The step check of the run (None with `--no-step-check`).
    pub step_check: Option<crate::sweep::step_check::StepCheck>,
    /// Warnings of the step check and the spot checks (also printed).
    pub warnings: Vec<String>,
    pub instance_steps: u64,
    /// The instance-steps this process computed (less after a resume).
    pub instance_steps_run: u64,
    pub wall_s: f64,
    pub files: Vec<String>,
    pub notes: Vec<String>,
    /// One result per instance, in sweep order.
    pub results: Vec<InstanceResult>,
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
    /// Let `resume` continue on another engine (backend, precision) than
    /// the run was started on; the manifest then records each chunk's.
    pub allow_mixed: bool,
}

/// Default chunk size, in instance-steps: a few seconds on a CPU, well under
/// a second on a GPU; each chunk is made durable before the next starts.
pub const CHUNK_INSTANCE_STEPS: u64 = 200_000_000;

/// Runs a checked job on `backend`, writing into `dir`.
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
    let interrupted = chunked::read_progress(dir).ok().flatten();
    if opts.resume {
        if interrupted.is_none() && holds_results(dir) {
            if dir.join("results.csv").exists() && dir.join("manifest.json").exists() {
                let same = Manifest::read(dir).is_ok_and(|m| m.config_hash == fp);
                if !same {
                    return Err(IntegrityError::new(
                        dir.display(),
                        "holds the complete results of a different config or sweep; --resume refuses it (use --force to replace them)",
                    )
                    .into());
                }
                return Err(Error::AlreadyComplete(dir.display().to_string()));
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
    let full = &job.expanded.batch;
    let total = full.instances.len();
    let ids = match opts.shard {
        Some(sh) => sh.range(total),
        None => 0..total,
    };
    let describe = |id: usize| describe_instance(job, id);
    // sim.dt = "auto": the ladder on a sample of the whole sweep (every
    // shard samples the same instances, so every shard picks the same dt)
    let mut sim = full.sim.clone();
    let ladder_start = Instant::now();
    let ladder = if job.cfg.step.auto_dt {
        let n = if opts.step_samples > 0 {
            opts.step_samples
        } else {
            step_check::DEFAULT_SAMPLES
        };
        let l = crate::sweep::ladder::choose_dt(
            backend,
            &job.expanded.points,
            &full.instances,
            &sim,
            &job.cfg.step,
            n,
        )
        .map_err(Error::Sim)?;
        eprintln!("{}", l.summary_line());
        sim.dt = l.dt;
        Some(l)
    } else {
        None
    };
    let ladder_s = ladder_start.elapsed().as_secs_f64();
    // a shard (or a run at the step "auto" chose) copies its instances; an
    // unsharded run at the config's step uses the job's own
    let own_batch;
    let batch: &Batch = if opts.shard.is_some() || sim != full.sim {
        own_batch = Batch::new(sim.clone(), full.instances[ids.clone()].to_vec());
        &own_batch
    } else {
        full
    };
    let points = &job.expanded.points[ids.clone()];
    let n = batch.instances.len();
    let steps = batch.instance_steps();
    let per_instance = (steps / n.max(1) as u64).max(1);
    let chunk = opts
        .chunk
        .unwrap_or_else(|| (CHUNK_INSTANCE_STEPS / per_instance).clamp(64, 1 << 20) as usize);
    let t0 = SystemTime::now();
    let start = Instant::now();
    let report = ProgressReport::new(
        steps,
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
        header: crate::store::results::results_header(job.keys()),
        chunk,
        fingerprint: fp.clone(),
        allow_mixed: opts.allow_mixed,
    };
    let first = ids.start;
    let row =
        |i: usize, r: &InstanceResult| crate::store::results::results_row(first + i, &points[i], r);
    let outcome = run.run(
        backend,
        opts.fallback,
        batch,
        &row,
        opts.resume && interrupted.is_some(),
        opts.stop.unwrap_or(&never),
        &|s| report.advance(s),
    );
    report.finish();
    let (segments, computed) = match outcome {
        Ok(chunked::Outcome::Complete { segments, computed }) => (segments, computed),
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
    let steps_run: u64 = (n - computed.min(n)..n)
        .map(|i| batch.windows(i).total())
        .sum();
    let wall = start.elapsed().as_secs_f64();
    let t1 = SystemTime::now();
    let rpath = dir.join("results.csv");
    let text = std::fs::read_to_string(&rpath).map_err(|e| Error::io(&rpath, e))?;
    let table = crate::store::results::parse_results(&text, &rpath.display().to_string())?;
    if table.ids != ids.clone().collect::<Vec<_>>() {
        return Err(Error::Io {
            path: rpath.display().to_string(),
            message: "the ids written are not those of the sweep, each once, in order".into(),
        });
    }
    let results = table.results;
    // the step check (for "auto", the ladder's last rung is this dt's check)
    let check_start = Instant::now();
    let check = match (&ladder, opts.step_samples) {
        (Some(l), _) => Some(l.chosen().clone()),
        (None, 0) => None,
        (None, n) => Some(
            step_check::check_run(
                backend,
                points,
                &batch.instances,
                &results,
                first,
                &sim,
                job.cfg.step.rtol,
                n,
            )
            .map_err(Error::Sim)?,
        ),
    };
    let check_s = check_start.elapsed().as_secs_f64();
    let mut warnings = Vec::new();
    if let Some(c) = &check {
        eprintln!("{}", c.summary_line(&describe));
        warnings.extend(c.warning(&describe));
    }
    // f32 spot checks on an f64 backend
    let verify = match opts.verify_backend {
        Some(vb) if opts.verify > 0 && backend.is_f32() => {
            let local = step_check::sample_ids(points, opts.verify);
            let sids: Vec<usize> = local.iter().map(|&j| first + j).collect();
            let sample: Vec<_> = local.iter().map(|&j| batch.instances[j].clone()).collect();
            let mine: Vec<InstanceResult> = local.iter().map(|&j| results[j]).collect();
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
    let verdict = check.as_ref().map(|c| c.verdict());
    for f in old {
        if f.file_name().is_some_and(|n| n != "results.csv") {
            let _ = std::fs::remove_file(f);
        }
    }
    let mut files = vec!["results.csv".to_string()];
    let mut notes = Vec::new();
    // plots (a shard's are drawn by `merge`, over the whole sweep)
    if opts.shard.is_some() {
        notes.push("a shard: plots are drawn by `hexsweep merge`".into());
    } else {
        match draw_plots(job, &results, dir, sim.dt, verdict.as_deref()) {
            Ok(mut f) => files.append(&mut f),
            Err(Error::Plot(e)) => notes.push(format!("plots failed: {e}")),
            Err(e) => return Err(e),
        }
        if let PlotPlan::None(why) = &job.plan {
            notes.push(format!("no plots: {why}"));
        }
    }
    // pareto
    if let (Some((a, b)), None) = (job.pareto, opts.shard) {
        let front = crate::sweep::tune::pareto_front(&results, a, b);
        let pts: Vec<Vec<Value>> = front
            .iter()
            .map(|&i| job.expanded.points[i].clone())
            .collect();
        let res: Vec<InstanceResult> = front.iter().map(|&i| results[i]).collect();
        write_atomically(&dir.join("pareto.csv"), |w| {
            crate::store::results::write_results(w, job.keys(), &pts, &res, Some(&front))
                .map_err(|e| e.to_string())
        })?;
        files.push("pareto.csv".into());
        let sc: Scatter = crate::report::pareto::scatter(
            job.keys(),
            &job.expanded.points,
            &results,
            &front,
            a,
            b,
        );
        plot::scatter(&dir.join("pareto.png"), &sc)?;
        files.extend(plot::written("pareto.png"));
    }
    let count = |s: Status| results.iter().filter(|r| r.status == s).count();
    let (diverged, fallen) = (count(Status::Diverged), count(Status::Fallen));
    files.push("manifest.json".into());
    let step_json = check.as_ref().map(|c| {
        let mut v = c.to_json();
        if let Some(o) = v.as_object_mut() {
            o.insert(
                "wall_s".into(),
                (if ladder.is_some() { ladder_s } else { check_s }).into(),
            );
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
        dt: Some(sim.dt),
        dt_per_shard: None,
        diverged,
        fallen,
        step_check: step_json.unwrap_or_default(),
        dt_auto: serde_json::to_value(&ladder).map_err(|e| Error::io(dir, e))?,
        verify: serde_json::to_value(&verify).map_err(|e| Error::io(dir, e))?,
        warnings: warnings.clone(),
        instance_steps: steps,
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
    };
    chunked::fault("before-manifest");
    manifest.write(dir)?;
    chunked::finish(dir).map_err(|e| Error::io(dir, e))?;
    Ok(Summary {
        instances: n,
        diverged,
        fallen,
        step_check: check,
        warnings,
        instance_steps: steps,
        instance_steps_run: steps_run,
        wall_s: wall,
        files,
        notes,
        results,
    })
}
