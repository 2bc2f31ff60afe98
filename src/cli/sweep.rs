//! `hexsweep sweep`: a sweep, its results, manifest and plots.

use super::shared::Result;
use std::path::{Path, PathBuf};

use hexsweep::backend::select::{self, BackendChoice};
use hexsweep::error::ConfigError;
use hexsweep::model::config::Config;
use hexsweep::observe::{RunObserver, Warning, WarningKind};
use hexsweep::run::{self};
use hexsweep::store::shard::Shard;
use hexsweep::sweep::expand::human_bytes;
use hexsweep::sweep::job::{Job, JobOptions};
use hexsweep::Error;

use super::progress::Printer;

use super::shared::{backend_parser, format_parser, EngineArgs};

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// TOML config with a [sweep] table (docs/MODEL.md §12 keys and the
    /// sweep definition).
    pub config: PathBuf,
    /// Output directory.
    #[arg(short = 'o', long, value_name = "DIR")]
    pub out: PathBuf,
    /// Backend: auto (GPU if any, else CPU), gpu, cpu or reference.
    #[arg(long, value_parser = backend_parser(), default_value = "auto")]
    pub backend: BackendChoice,
    /// Override a config key, e.g. --set sim.dt=1e-4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Run exactly the rows of this CSV (header: config keys) instead of
    /// the [sweep] table.
    #[arg(long, value_name = "FILE.csv")]
    pub points: Option<PathBuf>,
    /// The axis (KEY) or two axes (KEY,KEY) to plot; others fixed.
    #[arg(long, value_name = "KEY[,KEY]")]
    pub map: Option<String>,
    /// The value at which a non-plotted axis is fixed (default: its first).
    #[arg(long, value_name = "KEY=VALUE")]
    pub fix: Vec<String>,
    /// Write pareto.csv and pareto.png for two minimised indices.
    #[arg(long, value_name = "IDX,IDX")]
    pub pareto: Option<String>,
    /// Replace the results of an earlier run in DIR.
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    /// Continue an interrupted run in DIR from its last durable chunk (or
    /// start it, if it never ran).
    #[arg(long)]
    pub resume: bool,
    /// Instances per durable chunk (default: about 2e8 instance-steps).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=hexsweep::sweep::def::MAX_INSTANCES as u64))]
    pub chunk: Option<u64>,
    /// The results table's format: csv (results.csv) or parquet
    /// (results.parquet, the same columns, written from the verified CSV
    /// once the run is complete). Default: csv, or with --resume the
    /// interrupted run's.
    #[arg(long, value_name = "FORMAT", value_parser = format_parser())]
    pub output_format: Option<hexsweep::Format>,
    /// With --resume: continue on another backend or precision than the run
    /// was started on (the manifest records each chunk's).
    #[arg(long, requires = "resume")]
    pub allow_mixed: bool,
    /// No progress report on stderr.
    #[arg(short = 'q', long)]
    pub quiet: bool,
    /// Print the closing summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Run only shard K of N (K = 0..N-1, contiguous ids) into
    /// DIR/shard-K-of-N; default: from SLURM_ARRAY_TASK_* or
    /// JOB_COMPLETION_INDEX when set.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// The shard count of a Kubernetes indexed Job (else HEXSWEEP_SHARDS).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Run a large sweep without asking.
    #[arg(long)]
    pub yes: bool,
    /// Say what the run would take (its instances, instance-steps, memory
    /// and time at the engine's rate, measured now on the sweep's first
    /// instances) and stop: nothing is computed or written.
    #[arg(long)]
    pub dry_run: bool,
    /// Skip the step-size check (a sample rerun at dt/2 and dt/4; see
    /// docs/MODEL.md, "Step size and trust").
    #[arg(long)]
    pub no_step_check: bool,
    /// Instances the step-size check samples, spread over the sweep; the
    /// extremes (the first and last instance, each numeric axis's lowest
    /// and highest) are always among them, so a small N may sample more
    /// than N.
    #[arg(long, value_name = "N", default_value_t = hexsweep::sweep::step_check::DEFAULT_SAMPLES as u64,
          value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub step_samples: u64,
    /// f32 spot checks: on a gpu f32 run, rerun K sampled instances on the
    /// f64 cpu backend and record the differences (0: skip).
    #[arg(long, value_name = "K", default_value_t = hexsweep::sweep::verify::DEFAULT_VERIFY as u64,
          value_parser = clap::value_parser!(u64).range(0..=100_000))]
    pub verify: u64,
    /// Then animate instance ID of the finished sweep into
    /// DIR/animate-ID.gif (as `hexsweep animate DIR --id ID`).
    #[arg(long, value_name = "ID")]
    pub animate: Option<usize>,
    /// Then serve the finished sweep's folder (as `hexsweep serve DIR`),
    /// opening its page in the browser when the standard output is a
    /// terminal; Ctrl-C stops the server.
    #[arg(long)]
    pub serve: bool,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn cmd_sweep(a: SweepArgs) -> Result<()> {
    a.engine.check()?;
    let printer = Printer::new(a.quiet);
    let file = a.config.display().to_string();
    let (job, shard) = load_job(&a, &file)?;
    let target = match shard {
        Some(sh) => a.out.join(sh.dir_name()),
        None => a.out.clone(),
    };
    check_animate_id(a.animate, &job, shard)?;
    if a.dry_run {
        return dry_run(&a, &job, shard, &printer, &file);
    }
    // a run in progress there is named before anything else is said
    hexsweep::store::lock::check_free(&target)?;
    if !a.resume {
        hexsweep::store::outdir::check_out_dir(&target, a.force)?;
    }
    // said before the run is confirmed (the run says it again: printed once)
    if let Some(w) = job.expanded.stability_warning() {
        printer.warning(&Warning::new(WarningKind::StabilityLimit, w));
    }
    let opts = a.engine.options();
    let b = select::select_observed(a.backend, &opts, &printer)?;
    let announce = check_size(&a, &job, shard, b.as_ref(), &file)?;
    // with `auto`, a GPU that fails mid-run hands the remaining chunks to the CPU
    let fallback = match (
        a.backend,
        b.kind() == Some(hexsweep::backend::batch::BackendKind::Cpu),
    ) {
        (BackendChoice::Auto, false) => {
            Some(hexsweep::backend::cpu::CpuBackend::new(opts.threads)?)
        }
        _ => None,
    };
    eprintln!("{announce}");
    // f32 spot checks rerun on the f64 cpu backend
    let verifier = if b.is_f32() && a.verify > 0 {
        Some(hexsweep::backend::cpu::CpuBackend::new(opts.threads)?)
    } else {
        None
    };
    let stop = install_stop_flag();
    let run = run::run_job_with(
        &job,
        b.as_ref(),
        &a.out,
        &run::RunOptions {
            force: a.force,
            resume: a.resume,
            chunk: a.chunk.map(|c| c as usize),
            shard,
            fallback: fallback.as_ref().map(|f| f as &dyn hexsweep::Backend),
            stop: Some(&*stop),
            step_samples: if a.no_step_check {
                0
            } else {
                a.step_samples as usize
            },
            verify: a.verify as usize,
            verify_backend: verifier.as_ref().map(|v| v as &dyn hexsweep::Backend),
            allow_mixed: a.allow_mixed,
            keep_results: false,
            observer: Some(&printer),
            label: None,
            policy: None,
            output_format: a.output_format,
        },
    );
    let animate = a.animate.map(|id| hexsweep::report::animate::Request {
        target: target.clone(),
        id: Some(id),
        force: true,
        ..Default::default()
    });
    report_run(run, &target, a.json)?;
    if let Some(req) = animate {
        super::animate::cmd_animate(req, a.json)?;
    }
    match a.serve {
        true => {
            use std::io::IsTerminal;
            super::serve::cmd_serve(
                hexsweep::serve::Options::new(target),
                std::io::stdout().is_terminal(),
            )
        }
        false => Ok(()),
    }
}

/// The job of the config (and `--points`), and the shard to run (flags and
/// environment only; a shard draws no plots), said when there is one.
fn load_job(a: &SweepArgs, file: &str) -> Result<(Job, Option<Shard>)> {
    let cfg = Config::load(&a.config, &a.set)?;
    let shard =
        hexsweep::store::shard::detect(a.shard.as_deref(), a.shards, &|k| std::env::var(k).ok())?;
    let job = Job::new(
        cfg,
        file,
        &JobOptions {
            points: a.points.clone(),
            map: a.map.clone(),
            fix: a.fix.clone(),
            pareto: a.pareto.clone(),
            sets: a.set.clone(),
            sharded: shard.is_some(),
            points_table: None,
        },
    )?;
    if let Some((sh, source)) = shard {
        let ids = sh.range(job.expanded.len());
        eprintln!(
            "shard {sh} from {}: ids {}..{} of {}",
            source.text().render(&super::words::CliWords),
            ids.start,
            ids.end,
            job.expanded.len()
        );
    }
    Ok((job, shard.map(|(sh, _)| sh)))
}

/// `--animate ID`: an instance of the whole sweep, not of a shard.
fn check_animate_id(animate: Option<usize>, job: &Job, shard: Option<Shard>) -> Result<()> {
    let Some(id) = animate else {
        return Ok(());
    };
    let n = job.expanded.len();
    if id >= n || shard.is_some() {
        return Err(ConfigError::key(
            "--animate",
            "animate",
            id,
            if shard.is_some() {
                "animates a whole sweep, not a shard (run animate DIR --id N after merge)"
                    .to_string()
            } else {
                format!("the sweep has {n} instances (0 to {})", n - 1)
            },
        )
        .into());
    }
    Ok(())
}

/// Checks what the run holds in memory (a chunk at a time, the plots' rows,
/// and what grows with the sweep: a hypercube's permutations, a points
/// file) and asks before a large run; returns the line that announces it.
fn check_size(
    a: &SweepArgs,
    job: &Job,
    shard: Option<Shard>,
    b: &dyn hexsweep::Backend,
    file: &str,
) -> Result<String> {
    let ids = match shard {
        Some(sh) => sh.range(job.expanded.len()),
        None => 0..job.expanded.len(),
    };
    let steps = match shard {
        Some(_) => job.expanded.steps(ids.clone(), &job.expanded.sim),
        None => job.expanded.stats.instance_steps,
    };
    let memory =
        hexsweep::store::sizing::memory_use(job, shard, a.chunk.map(|c| c as usize), false);
    let chunk = memory.chunk;
    hexsweep::sweep::expand::check_memory(&memory, file, "sweep")?;
    let memory = human_bytes(memory.bytes());
    // "auto": the worst case (every instance refined down to sim.dt_min)
    let bound = job.work_bound(steps);
    confirm_large_run(b, job, bound, &memory, a.yes)?;
    let least = job.work_least(steps);
    let finest = job.cfg.step.finest_dt();
    let work = match job.cfg.step.auto_dt {
        true if least < bound => format!(
            "{least} to {bound} instance-steps: three levels at least, each level down to sim.dt_min = {finest:e} s at most"
        ),
        true => format!(
            "{bound} instance-steps: every level from sim.dt_max down to sim.dt_min = {finest:e} s"
        ),
        false => format!("{steps} instance-steps"),
    };
    Ok(format!(
        "sweep: {} instances ({work}, about {memory} of memory, {} per chunk) on {}",
        ids.len(),
        chunk.min(ids.len()),
        b.describe()
    ))
}

/// `--dry-run`: the run's work, memory and time, estimated on the chosen
/// engine (a calibration of a fraction of a second); nothing is written.
fn dry_run(
    a: &SweepArgs,
    job: &Job,
    shard: Option<Shard>,
    printer: &Printer,
    file: &str,
) -> Result<()> {
    let b = select::select_observed(a.backend, &a.engine.options(), printer)?;
    let ids = shard.map_or(0..job.expanded.len(), |sh| sh.range(job.expanded.len()));
    let memory =
        hexsweep::store::sizing::memory_use(job, shard, a.chunk.map(|c| c as usize), false);
    hexsweep::sweep::expand::check_memory(&memory, file, "sweep")?;
    let samples = match a.no_step_check {
        true => 0,
        false => a.step_samples as usize,
    };
    let e = hexsweep::sweep::estimate::estimate(job, b.as_ref(), ids, samples)?;
    if a.json {
        let mut v = serde_json::to_value(&e).map_err(|e| Error::output("standard output", e))?;
        v["memory_bytes"] = memory.bytes().into();
        v["chunk"] = memory.chunk.into();
        println!("{v}");
    } else {
        println!(
            "dry run: {}; about {} of memory, {} per chunk; nothing was computed or written",
            e.line(),
            human_bytes(memory.bytes()),
            memory.chunk.min(e.instances)
        );
    }
    Ok(())
}

/// The closing summary of a run (or of a run already complete), as text on
/// stderr and the files on stdout, or as one JSON object on stdout.
fn report_run(run: Result<run::Summary>, target: &Path, json: bool) -> Result<()> {
    match run {
        Ok(s) if json => {
            for n in &s.manifest.notes {
                eprintln!("note: {n}");
            }
            println!(
                "{}",
                serde_json::json!({
                    "dir": target.display().to_string(),
                    "instances": s.manifest.instances,
                    "diverged": s.manifest.diverged,
                    "instance_steps": s.manifest.instance_steps,
                    "instance_steps_run": s.manifest.instance_steps_run,
                    "wall_s": s.manifest.wall_s,
                    "instance_steps_per_s": s.manifest.instance_steps_run as f64 / s.manifest.wall_s.max(1e-9),
                    "files": s.manifest.files,
                    "notes": s.manifest.notes,
                })
            );
            Ok(())
        }
        Ok(s) => {
            print_summary(&s, target);
            Ok(())
        }
        Err(Error::AlreadyComplete(dir)) => {
            eprintln!("{dir}: already complete; nothing to resume");
            if json {
                // the summary of the finished run, from its manifest
                let m = hexsweep::store::manifest::Manifest::read(target)?;
                println!(
                    "{}",
                    serde_json::json!({
                        "dir": target.display().to_string(),
                        "already_complete": true,
                        "instances": m.instances,
                        "diverged": m.diverged,
                        "fallen": m.fallen,
                        "instance_steps": m.instance_steps,
                        "instance_steps_run": 0,
                        "wall_s": m.wall_s,
                        "files": m.files,
                        "notes": m.notes,
                    })
                );
            }
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// The flag Ctrl-C sets: every engine answers it within a second (the
/// chunk under way is dropped, the durable ones stay); a
/// second Ctrl-C ends the process at once (the last durable chunk stays).
pub fn install_stop_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    super::shared::install_stop_flag_saying("stopping within a second: the chunk under way is dropped and computed again on --resume (Ctrl-C again to stop now)")
}

/// Above `CONFIRM_INSTANCE_STEPS`, states the estimated time on the chosen
/// backend and asks (or, without a terminal, requires --yes).
pub fn confirm_large_run(
    b: &dyn hexsweep::Backend,
    job: &Job,
    steps: u64,
    memory: &str,
    yes: bool,
) -> Result<()> {
    use std::io::IsTerminal;
    if steps <= hexsweep::sweep::estimate::CONFIRM_INSTANCE_STEPS || yes {
        return Ok(());
    }
    let probe = job
        .expanded
        .batch(0..job.expanded.len().min(1024), &job.expanded.sim);
    let rate = hexsweep::sweep::estimate::calibrate(b, &probe)?;
    let eta = hexsweep::sweep::estimate::human_duration(steps as f64 / rate);
    eprintln!(
        "this sweep is {steps:.3e} instance-steps: about {eta} on {} ({rate:.2e} instance-steps/s measured), and about {memory} of memory",
        b.describe(),
    );
    if !std::io::stdin().is_terminal() {
        return Err(ConfigError::key(
            "sweep",
            "instance-steps",
            format!("{steps}"),
            format!("a run of about {eta}: pass --yes to start it without a terminal"),
        )
        .into());
    }
    eprint!("start it? [y/N] ");
    let mut answer = String::new();
    std::io::stdin()
        .read_line(&mut answer)
        .map_err(|e| hexsweep::Error::io("stdin", e))?;
    if !matches!(answer.trim(), "y" | "Y" | "yes") {
        return Err(hexsweep::Error::Declined("not started".into()));
    }
    Ok(())
}

pub fn print_summary(s: &run::Summary, dir: &Path) {
    let resumed = if s.manifest.instance_steps_run < s.manifest.instance_steps {
        format!(
            " ({} run now, the rest recovered from the interrupted run)",
            s.manifest.instance_steps_run
        )
    } else {
        String::new()
    };
    eprintln!(
        "{} instances ({} fallen, {} diverged), {} instance-steps{resumed} in {:.2} s ({:.3e} instance-steps/s)",
        s.manifest.instances,
        s.manifest.fallen,
        s.manifest.diverged,
        s.manifest.instance_steps,
        s.manifest.wall_s,
        s.manifest.instance_steps_run as f64 / s.manifest.wall_s.max(1e-9)
    );
    for n in &s.manifest.notes {
        eprintln!("note: {n}");
    }
    println!("{}: {}", dir.display(), s.manifest.files.join(", "));
}
