//! The `hexsweep` command line.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Parser, Subcommand};

use hexsweep::backends::{self, BackendChoice, BackendOptions, Precision};
use hexsweep::batch::{Batch, InstanceResult, INDEX_NAMES};
use hexsweep::config::Config;
use hexsweep::error::{ConfigError, IntegrityError, SimError};
use hexsweep::reference;
use hexsweep::trace::TraceWriter;
// sweep, figures and tune commands
use hexsweep::config::Value;
use hexsweep::figures;
use hexsweep::sweep_run::{self, Job, JobOptions, RunError};

#[derive(Parser, Debug)]
#[command(
    name = "hexsweep",
    version,
    about = "Batched hexapod simulation: dense landscapes of walking-robot performance indices",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Formats of every plot: png, svg or png,svg (SVG beside each PNG,
    /// text as text).
    #[arg(long, global = true, value_name = "png,svg", default_value = "png,svg",
          value_parser = hexsweep::plot::parse_formats)]
    format: hexsweep::plot::Formats,
}

/// The exit statuses, as `--help` states them.
const EXIT_CODES: &str =
    "Exit status: 0 ok; 1 runtime failure; 2 bad input (config, flags, values); \
3 integrity refusal (a folder in use by another run, a foreign or corrupt output, a mixed resume); \
130 interrupted (continue with --resume).";

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate one robot and print its eight indices.
    Simulate {
        /// TOML config (keys of docs/MODEL.md §12; all optional).
        config: PathBuf,
        /// Override a config key, e.g. --set control.kf_low=0.4 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Write a time-series CSV (reference model) to this file: t, then per
        /// leg i the desired and actual hip (xHd_i, yHd_i, xH_i, yH_i, m) and
        /// foot (xFd_i … yF_i, m), joint angles (th1d_i, th2d_i, th1_i, th2_i,
        /// rad), demanded and applied torques (tauC1_i … taum2_i, N·m), ground
        /// force (Fx_i, Fy_i, N) and contact (0/1); every column with its
        /// sign convention in docs/TRACE.md.
        #[arg(long, value_name = "FILE.csv")]
        trace: Option<PathBuf>,
        /// Replace FILE.csv of --trace if it exists.
        #[arg(long)]
        force: bool,
        /// Write every N-th step to the trace.
        #[arg(long, value_name = "N", default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
        every: u64,
        /// Backend: reference (default for one robot), auto, gpu or cpu.
        #[arg(long, value_enum, default_value_t = BackendChoice::Reference)]
        backend: BackendChoice,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// Measure throughput (instance-steps per second) on the paper's robot.
    Bench {
        /// Backends to measure (repeatable; default: cpu, and gpu when an adapter exists).
        #[arg(long = "backend", value_enum)]
        backends: Vec<BackendChoice>,
        /// Instance counts (repeatable; default 1, 64, 1024, 16384, 131072).
        #[arg(long = "instances", value_parser = clap::value_parser!(u64).range(1..))]
        instances: Vec<u64>,
        /// Steps per run.
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        /// Step size.
        #[arg(long, default_value_t = 1e-5)]
        dt: f64,
        /// Timed runs per measurement (the best is kept).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        repeats: u64,
        /// One JSON object per measurement, one per line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        engine: EngineArgs,
    },
    /// List the GPU adapters wgpu finds (the indices `--adapter` takes).
    Info {
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Run a sweep (the config's [sweep] table, or --points) and write
    /// results.csv, manifest.json and one PNG per index into DIR.
    Sweep(SweepArgs),
    /// Draw the paper's Figs. 3-14 into DIR.
    Figures(FiguresArgs),
    /// Animate one robot as a GIF (or two or three, stacked, with
    /// --compare), or draw a PNG + SVG filmstrip of chosen instants
    /// (--frames); see docs/ANIMATE.md.
    Animate(AnimateArgs),
    /// Brute-force tuning over the config's [sweep] grid: the gains that
    /// minimise the hip error J = eps_xH^2 + eps_yH^2.
    Tune(TuneArgs),
    /// Merge the shards of a sweep (DIR/shard-K-of-N/) into DIR/results.csv,
    /// manifest.json and the plots, after checking every shard is present,
    /// complete and made from the same config.
    Merge {
        /// The --out directory the shards were written under.
        dir: PathBuf,
    },
    /// Re-draw the plots of a finished sweep from DIR/manifest.json and
    /// DIR/results.csv (e.g. with another --map/--fix), without simulating.
    Plot {
        /// A sweep's output directory.
        dir: PathBuf,
        /// The axis (KEY) or two axes (KEY,KEY) to plot; others fixed.
        #[arg(long, value_name = "KEY[,KEY]")]
        map: Option<String>,
        /// The value at which a non-plotted axis is fixed (default: its first).
        #[arg(long, value_name = "KEY=VALUE")]
        fix: Vec<String>,
        /// Draw into this folder instead of DIR (DIR is left as it is).
        #[arg(short = 'o', long, value_name = "OTHER")]
        out: Option<PathBuf>,
        /// Replace plots already in OTHER.
        #[arg(long)]
        force: bool,
    },
}

#[derive(clap::Args, Debug)]
struct SweepArgs {
    /// TOML config with a [sweep] table (docs/MODEL.md §12 keys and the
    /// sweep definition).
    config: PathBuf,
    /// Output directory.
    #[arg(short = 'o', long, value_name = "DIR")]
    out: PathBuf,
    /// Backend: auto (GPU if any, else CPU), gpu, cpu or reference.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// Override a config key, e.g. --set sim.dt=1e-4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Run exactly the rows of this CSV (header: config keys) instead of
    /// the [sweep] table.
    #[arg(long, value_name = "FILE.csv")]
    points: Option<PathBuf>,
    /// The axis (KEY) or two axes (KEY,KEY) to plot; others fixed.
    #[arg(long, value_name = "KEY[,KEY]")]
    map: Option<String>,
    /// The value at which a non-plotted axis is fixed (default: its first).
    #[arg(long, value_name = "KEY=VALUE")]
    fix: Vec<String>,
    /// Write pareto.csv and pareto.png for two minimised indices.
    #[arg(long, value_name = "IDX,IDX")]
    pareto: Option<String>,
    /// Replace the results of an earlier run in DIR.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Continue an interrupted run in DIR from its last durable chunk (or
    /// start it, if it never ran).
    #[arg(long)]
    resume: bool,
    /// Instances per durable chunk (default: about 2e8 instance-steps).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=hexsweep::sweep::MAX_INSTANCES as u64))]
    chunk: Option<u64>,
    /// With --resume: continue on another backend or precision than the run
    /// was started on (the manifest records each chunk's).
    #[arg(long, requires = "resume")]
    allow_mixed: bool,
    /// No progress report on stderr.
    #[arg(short = 'q', long)]
    quiet: bool,
    /// Print the closing summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Run only shard K of N (K = 0..N-1, contiguous ids) into
    /// DIR/shard-K-of-N; default: from SLURM_ARRAY_TASK_* or
    /// JOB_COMPLETION_INDEX when set.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// The shard count of a Kubernetes indexed Job (else HEXSWEEP_SHARDS).
    #[arg(long, value_name = "N")]
    shards: Option<usize>,
    /// Run a large sweep without asking.
    #[arg(long)]
    yes: bool,
    /// Skip the step-size check (a sample rerun at dt/2 and dt/4; see
    /// docs/MODEL.md, "Step size and trust").
    #[arg(long)]
    no_step_check: bool,
    /// Instances the step-size check samples.
    #[arg(long, value_name = "N", default_value_t = hexsweep::step_check::DEFAULT_SAMPLES as u64,
          value_parser = clap::value_parser!(u64).range(1..=100_000))]
    step_samples: u64,
    /// f32 spot checks: on a gpu f32 run, rerun K sampled instances on the
    /// f64 cpu backend and record the differences (0: skip).
    #[arg(long, value_name = "K", default_value_t = hexsweep::verify::DEFAULT_VERIFY as u64,
          value_parser = clap::value_parser!(u64).range(0..=100_000))]
    verify: u64,
    /// Then animate instance ID of the finished sweep into
    /// DIR/animate-ID.gif (as `hexsweep animate DIR --id ID`).
    #[arg(long, value_name = "ID")]
    animate: Option<usize>,
    #[command(flatten)]
    engine: EngineArgs,
}

#[derive(clap::Args, Debug)]
struct AnimateArgs {
    /// A TOML config, or a finished sweep's output folder (with --id).
    target: PathBuf,
    /// The instance of the sweep folder to animate (its id in results.csv).
    #[arg(long, value_name = "N")]
    id: Option<usize>,
    /// Override a config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output file (default walk.gif, or DIR/animate-N.gif for a sweep
    /// folder; a filmstrip is written as .png and .svg).
    #[arg(short = 'o', long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
    /// Frames per second of playback (1 to 50).
    #[arg(long, value_name = "N", default_value_t = 25)]
    fps: u32,
    /// Playback speed: simulated seconds per second of playback.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    speed: f64,
    /// Start of the time window (simulated s; default 0).
    #[arg(long, value_name = "T")]
    from: Option<f64>,
    /// End of the time window (simulated s; default the config's run).
    #[arg(long, value_name = "T")]
    to: Option<f64>,
    /// The leg whose joint torques the caption shows (0 to 5).
    #[arg(long, value_name = "N", default_value_t = 0)]
    leg: usize,
    /// A filmstrip of these instants (PNG + SVG) instead of a GIF.
    #[arg(long, value_name = "T1,T2,...")]
    frames: Option<String>,
    /// The same robot under two or three values of one key, stacked.
    #[arg(long, value_name = "KEY=V1,V2[,V3]")]
    compare: Option<String>,
}

#[derive(clap::Args, Debug)]
struct FiguresArgs {
    /// Output directory.
    #[arg(short = 'o', long, value_name = "DIR")]
    out: PathBuf,
    /// Base config (default: the paper's parameters).
    #[arg(long, value_name = "CONFIG")]
    config: Option<PathBuf>,
    /// Override a config key for every figure (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Backend of the Kf_low sweep of Figs. 7-10.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// Points of the Kf_low sweep (0 to 0.9 inclusive) of Figs. 7-10.
    #[arg(long, default_value_t = 46, value_parser = clap::value_parser!(u64).range(2..))]
    kf_steps: u64,
    /// Time step of the Kf_low sweep of Figs. 7-10.
    #[arg(long, default_value_t = 1e-4)]
    sweep_dt: f64,
    /// Replace figures already in DIR.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    engine: EngineArgs,
}

#[derive(clap::Args, Debug)]
struct TuneArgs {
    /// TOML config whose [sweep] grid spans the gains to try.
    config: PathBuf,
    /// Backend: auto, gpu, cpu or reference.
    #[arg(long, value_enum, default_value_t = BackendChoice::Auto)]
    backend: BackendChoice,
    /// Override a config key (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// How many of the best points to print.
    #[arg(long, default_value_t = 10)]
    top: usize,
    /// Also write results.csv, manifest.json and plots into DIR.
    #[arg(short = 'o', long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Replace the results of an earlier run in DIR.
    #[arg(long)]
    force: bool,
    /// Then N rounds of a finer grid around the best point (each numeric
    /// axis narrowed to the best value's neighbours, as many values).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=20))]
    refine: u64,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    engine: EngineArgs,
}

/// Options of the batched backends, shared by every command that simulates.
#[derive(clap::Args, Debug, Clone)]
struct EngineArgs {
    /// CPU threads for the cpu backend (default: all cores; at most
    /// MAX_THREADS_PER_CORE times the cores).
    #[arg(short = 'j', long, default_value_t = 0)]
    threads: usize,
    /// GPU arithmetic (f64 needs the adapter's SHADER_F64).
    #[arg(long, value_enum, default_value_t = Precision::F32)]
    precision: Precision,
    /// GPU adapter index, as listed by `hexsweep info`.
    #[arg(long)]
    adapter: Option<usize>,
}

/// `--threads` above this many times the cores is refused.
const MAX_THREADS_PER_CORE: usize = 4;

impl EngineArgs {
    fn options(&self) -> BackendOptions {
        BackendOptions {
            threads: self.threads,
            precision: self.precision,
            adapter: self.adapter,
        }
    }

    /// Checks `--threads` against the machine.
    fn check(&self) -> Result<(), ConfigError> {
        let cores = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        if self.threads > MAX_THREADS_PER_CORE * cores {
            return Err(ConfigError::Key {
                file: "--threads".into(),
                key: "threads".into(),
                value: self.threads.to_string(),
                message: format!(
                    "more than {MAX_THREADS_PER_CORE} × the {cores} cores of this machine (0 means all cores)"
                ),
            });
        }
        Ok(())
    }
}

/// Whether an error (or its causes) is an integrity refusal.
fn is_integrity(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<IntegrityError>()
            || c.downcast_ref::<hexsweep::merge::MergeError>()
                .is_some_and(|m| m.integrity)
    })
}

/// Exit status (see `EXIT_CODES`): 0 ok, 1 runtime failure, 2 bad input,
/// 3 integrity refusal, 130 interrupted.
fn main() -> ExitCode {
    // Mesa's drivers print a notice when XDG_RUNTIME_DIR is unset: give the
    // process a private one
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let d = std::env::temp_dir().join(format!("hexsweep-runtime-{}", std::process::id()));
        if std::fs::create_dir_all(&d).is_ok() {
            #[cfg(unix)]
            {
                use std::os::unix::fs::PermissionsExt;
                let _ = std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700));
            }
            // set before any other thread is started
            std::env::set_var("XDG_RUNTIME_DIR", &d);
        }
    }
    let cli = Cli::parse();
    let outcome = run(cli);
    if let Some(d) = std::env::var_os("XDG_RUNTIME_DIR") {
        let d = PathBuf::from(d);
        if d.file_name().is_some_and(|n| {
            n.to_string_lossy() == format!("hexsweep-runtime-{}", std::process::id())
        }) {
            let _ = std::fs::remove_dir_all(&d);
        }
    }
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(RunError::Interrupted { .. }) = e.downcast_ref::<RunError>() {
                eprintln!("{e}");
                return ExitCode::from(130);
            }
            let bad_input = e.chain().any(|c| {
                c.is::<ConfigError>()
                    || matches!(c.downcast_ref::<SimError>(), Some(SimError::Config(_)))
            });
            eprintln!("error: {}", hexsweep::error::one_line(&format!("{e:#}")));
            ExitCode::from(if is_integrity(&e) {
                3
            } else if bad_input {
                2
            } else {
                1
            })
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    hexsweep::plot::set_formats(cli.format);
    match cli.command {
        Command::Simulate {
            config,
            set,
            json,
            trace,
            force,
            every,
            backend,
            engine,
        } => {
            engine.check()?;
            let mut cfg = Config::load(&config, &set)?;
            if let Some(path) = &trace {
                if path.exists() && !force {
                    anyhow::bail!(ConfigError::Io {
                        file: path.display().to_string(),
                        message: "exists: --trace does not replace a file without --force".into(),
                    });
                }
                if path.is_dir() {
                    anyhow::bail!(ConfigError::Io {
                        file: path.display().to_string(),
                        message: "is a directory, not a trace file".into(),
                    });
                }
            }
            if let Some(w) =
                hexsweep::stability::batch_warning(std::slice::from_ref(&cfg.params), cfg.sim.dt)
            {
                eprintln!("warning: {w}");
            }
            let start = Instant::now();
            if cfg.step.auto_dt {
                // sim.dt = "auto": the ladder on this one robot
                use hexsweep::step_check;
                let b = backends::select(backend, &engine.options())?;
                let l = step_check::choose_dt(
                    b.as_ref(),
                    &[vec![]],
                    std::slice::from_ref(&cfg.params),
                    &cfg.sim,
                    &cfg.step,
                    1,
                )?;
                eprintln!("{}", l.summary_line());
                eprintln!("{}", l.chosen().summary_line(&|_| String::new()));
                if let Some(w) = l.chosen().warning(&|_| String::new()) {
                    eprintln!("{w}");
                }
                cfg.sim.dt = l.dt;
            }
            let result = if let Some(path) = trace {
                simulate_with_trace(&cfg, &path, every)?
            } else {
                let b = backends::select(backend, &engine.options())?;
                let batch = Batch::new(cfg.sim.clone(), vec![cfg.params.clone()]);
                b.run(&batch, &|_| {})?.remove(0)
            };
            let wall = start.elapsed().as_secs_f64();
            print_result(&result, json, wall);
            Ok(())
        }
        Command::Bench {
            backends,
            instances,
            steps,
            dt,
            repeats,
            json,
            engine,
        } => bench(
            backends,
            instances,
            steps,
            dt,
            repeats as usize,
            json,
            &engine,
        ),
        Command::Info { json } => {
            print_adapters(json);
            Ok(())
        }
        Command::Sweep(args) => cmd_sweep(args),
        Command::Figures(args) => cmd_figures(args),
        Command::Animate(a) => cmd_animate(
            hexsweep::animate::Request {
                target: a.target,
                id: a.id,
                sets: a.set,
                out: a.out,
                force: a.force,
                fps: a.fps,
                speed: a.speed,
                from: a.from,
                to: a.to,
                leg: a.leg,
                frames: a.frames,
                compare: a.compare,
            },
            false,
        ),
        Command::Tune(args) => cmd_tune(args),
        Command::Merge { dir } => {
            let _lock = if dir.is_dir() {
                Some(hexsweep::lock::lock_dir(&dir)?)
            } else {
                None
            };
            let m = hexsweep::merge::merge(&dir)?;
            let files = match sweep_run::replot(&dir, None, Vec::new()) {
                Ok(f) => f,
                Err(e) => {
                    // a failed merge leaves nothing that looks complete
                    for f in ["manifest.json", "results.csv"] {
                        let _ = std::fs::remove_file(dir.join(f));
                    }
                    for n in INDEX_NAMES {
                        let _ = std::fs::remove_file(dir.join(format!("{n}.png")));
                        let _ = std::fs::remove_file(dir.join(format!("{n}.svg")));
                    }
                    return Err(lift(e)
                        .context(format!("{}: merge failed; nothing written", dir.display())));
                }
            };
            let mut manifest = m.manifest;
            if let Some(list) = manifest.get_mut("files").and_then(|f| f.as_array_mut()) {
                list.extend(files.iter().map(|f| serde_json::Value::from(f.as_str())));
            }
            let text = serde_json::to_string_pretty(&manifest)? + "\n";
            hexsweep::runner::write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
            eprintln!("merged {} shards: {} instances", m.shards, m.instances);
            println!(
                "{}: results.csv, manifest.json, {}",
                dir.display(),
                files.join(", ")
            );
            Ok(())
        }
        Command::Plot {
            dir,
            map,
            fix,
            out,
            force,
        } => {
            let target = out.clone().unwrap_or_else(|| dir.clone());
            if out.is_some() && !force {
                // plots of another drawing are not replaced without --force
                if let Some(f) = std::fs::read_dir(&target).ok().and_then(|r| {
                    r.filter_map(|e| e.ok())
                        .map(|e| e.file_name().to_string_lossy().to_string())
                        .find(|n| {
                            sweep_run::is_own_output(n)
                                && (n.ends_with(".png") || n.ends_with(".svg"))
                        })
                }) {
                    anyhow::bail!(ConfigError::Io {
                        file: target.join(f).display().to_string(),
                        message: "exists: plot --out does not replace plots without --force".into(),
                    });
                }
            }
            let files = sweep_run::replot_into(&dir, &target, map, fix).map_err(lift)?;
            println!("{}: {}", target.display(), files.join(", "));
            Ok(())
        }
    }
}

fn print_adapters(json: bool) {
    let adapters = hexsweep::gpu::list_adapters();
    let mut out = std::io::stdout().lock();
    if json {
        let _ = writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&adapters).unwrap_or_default()
        );
        return;
    }
    if adapters.is_empty() {
        let _ = writeln!(out, "no GPU adapter found (the cpu backend still works)");
        return;
    }
    for a in &adapters {
        let _ = writeln!(
            out,
            "[{}] {} ({}, {}), driver {} {}\n    SHADER_F64: {}  max_storage_buffer_binding_size: {}  \
             max_buffer_size: {}  max_compute_workgroups_per_dimension: {}  \
             max_compute_invocations_per_workgroup: {}",
            a.index,
            a.name,
            a.backend,
            a.device_type,
            a.driver,
            a.driver_info,
            if a.shader_f64 { "yes" } else { "no" },
            a.max_storage_buffer_binding_size,
            a.max_buffer_size,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
}

fn bench(
    choices: Vec<BackendChoice>,
    instances: Vec<u64>,
    steps: u64,
    dt: f64,
    repeats: usize,
    json: bool,
    engine: &EngineArgs,
) -> anyhow::Result<()> {
    engine.check()?;
    if !(dt > 0.0 && dt <= 0.01) {
        anyhow::bail!(ConfigError::Key {
            file: "--dt".into(),
            key: "sim.dt".into(),
            value: dt.to_string(),
            message: "must be in (0, 0.01]".into()
        });
    }
    let sizes: Vec<usize> = if instances.is_empty() {
        hexsweep::bench::DEFAULT_INSTANCES.to_vec()
    } else {
        instances.iter().map(|&n| n as usize).collect()
    };
    let explicit = !choices.is_empty();
    let choices = if explicit {
        choices
    } else {
        vec![BackendChoice::Cpu, BackendChoice::Gpu]
    };
    let opts = engine.options();
    if !json {
        println!(
            "{:<10} {:>9} {:>7} {:>14} {:>9}  adapter",
            "backend", "instances", "steps", "inst-steps/s", "wall s"
        );
    }
    for choice in choices {
        let backend = match backends::select(choice, &opts) {
            Ok(b) => b,
            Err(e) if !explicit => {
                eprintln!("bench: skipping {choice:?}: {e}");
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        let label = format!("{choice:?}").to_lowercase();
        for &n in &sizes {
            let m = hexsweep::bench::measure(backend.as_ref(), &label, n, steps, dt, repeats)?;
            if json {
                println!("{}", serde_json::to_string(&m)?);
            } else {
                println!(
                    "{:<10} {:>9} {:>7} {:>14.4e} {:>9.3}  {}",
                    m.backend, m.instances, m.steps, m.instance_steps_per_s, m.wall_s, m.adapter
                );
            }
        }
    }
    Ok(())
}

/// Runs the reference with a trace, written to a temporary file renamed into
/// place at the end (an interrupted run leaves no trace that looks complete).
fn simulate_with_trace(cfg: &Config, path: &Path, every: u64) -> anyhow::Result<InstanceResult> {
    let tmp = path.with_extension("csv.part");
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let mut w = TraceWriter::new(std::io::BufWriter::new(file), every)?;
    let mut err = None;
    let r = reference::simulate_observed(&cfg.params, &cfg.sim, |rec| {
        if err.is_none() {
            if let Err(e) = w.observe(rec) {
                err = Some(e);
            }
        }
    });
    if let Some(e) = err {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).context(format!("writing {}", tmp.display()));
    }
    w.finish()?
        .into_inner()
        .map_err(|e| e.into_error())?
        .sync_all()?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(r)
}

fn print_result(r: &InstanceResult, json: bool, wall_s: f64) {
    let values: Vec<Option<f64>> = match &r.indices {
        Some(ix) => ix.to_array().iter().map(|v| Some(*v)).collect(),
        None => vec![None; 8],
    };
    let mut out = std::io::stdout().lock();
    if json {
        let mut obj = serde_json::Map::new();
        for (name, v) in INDEX_NAMES.iter().zip(&values) {
            obj.insert(
                name.to_string(),
                v.map(serde_json::Value::from)
                    .unwrap_or(serde_json::Value::Null),
            );
        }
        obj.insert("status".into(), r.status.as_str().into());
        obj.insert(
            "stopped_at".into(),
            r.stopped_at
                .map(serde_json::Value::from)
                .unwrap_or(serde_json::Value::Null),
        );
        obj.insert(
            "min_clearance".into(),
            if r.min_clearance.is_finite() {
                r.min_clearance.into()
            } else {
                serde_json::Value::Null
            },
        );
        let _ = writeln!(out, "{}", serde_json::Value::Object(obj));
    } else {
        let units = ["J/m", "N·m·s^½/m", "N·s^½/m", "N·m", "m", "m", "m", "m"];
        for ((name, v), unit) in INDEX_NAMES.iter().zip(&values).zip(units) {
            match v {
                Some(v) => {
                    let _ = writeln!(out, "{name:<7} {v:>14.6e}  {unit}");
                }
                None => {
                    let _ = writeln!(out, "{name:<7} {:>14}", "-");
                }
            }
        }
        let _ = write!(out, "status  {:>14}", r.status.as_str());
        if let Some(t) = r.stopped_at {
            let _ = write!(out, "  (at t = {t:.5} s)");
        }
        let _ = writeln!(out);
        if r.min_clearance.is_finite() {
            let _ = writeln!(
                out,
                "min_clearance {:>8.4}  m (lowest hip or knee)",
                r.min_clearance
            );
        }
        eprintln!("wall time {wall_s:.3} s");
    }
}

/// A sweep-run error as anyhow, keeping ConfigError visible (exit status 2).
fn lift(e: RunError) -> anyhow::Error {
    match e {
        RunError::Config(c) => anyhow::Error::from(c),
        RunError::Sim(s) => anyhow::Error::from(s),
        RunError::Integrity(i) => anyhow::Error::from(i),
        other => anyhow::Error::from(other),
    }
}

fn cmd_sweep(a: SweepArgs) -> anyhow::Result<()> {
    a.engine.check()?;
    if a.quiet {
        // no other thread is running yet
        std::env::set_var("HEXSWEEP_NO_PROGRESS", "1");
    }
    let file = a.config.display().to_string();
    let cfg = Config::load(&a.config, &a.set)?;
    let job = Job::new(
        cfg,
        &file,
        &JobOptions {
            points: a.points.clone(),
            map: a.map.clone(),
            fix: a.fix.clone(),
            pareto: a.pareto.clone(),
            sets: a.set.clone(),
        },
    )?;
    let shard = hexsweep::shard::detect(a.shard.as_deref(), a.shards, &|k| std::env::var(k).ok())?;
    if let Some((sh, source)) = shard {
        let ids = sh.range(job.expanded.batch.instances.len());
        eprintln!(
            "shard {sh} from {source}: ids {}..{} of {}",
            ids.start,
            ids.end,
            job.expanded.batch.instances.len()
        );
    }
    let shard = shard.map(|(sh, _)| sh);
    let target = match shard {
        Some(sh) => a.out.join(sh.dir_name()),
        None => a.out.clone(),
    };
    if let Some(id) = a.animate {
        let n = job.expanded.batch.instances.len();
        if id >= n || shard.is_some() {
            anyhow::bail!(ConfigError::Key {
                file: "--animate".into(),
                key: "animate".into(),
                value: id.to_string(),
                message: if shard.is_some() {
                    "animates a whole sweep, not a shard (run animate DIR --id N after merge)"
                        .into()
                } else {
                    format!("the sweep has {n} instances (0 to {})", n - 1)
                },
            });
        }
    }
    // a run in progress there is named before anything else is said
    hexsweep::lock::check_free(&target)?;
    if !a.resume {
        sweep_run::check_out_dir(&target, a.force)?;
    }
    if let Some(w) =
        hexsweep::stability::batch_warning(&job.expanded.batch.instances, job.expanded.batch.sim.dt)
    {
        eprintln!("warning: {w}");
    }
    let opts = a.engine.options();
    let b = backends::select(a.backend, &opts)?;
    let steps = match shard {
        Some(sh) => {
            let ids = sh.range(job.expanded.batch.instances.len());
            Batch::new(
                job.expanded.batch.sim.clone(),
                job.expanded.batch.instances[ids].to_vec(),
            )
            .instance_steps()
        }
        None => job.expanded.batch.instance_steps(),
    };
    confirm_large_run(b.as_ref(), &job.expanded.batch, steps, a.yes)?;
    // with `auto`, a GPU that fails mid-run hands the remaining chunks to the CPU
    let fallback = match (a.backend, b.kind() == hexsweep::batch::BackendKind::Cpu) {
        (BackendChoice::Auto, false) => Some(hexsweep::cpu::CpuBackend::new(opts.threads)?),
        _ => None,
    };
    eprintln!(
        "sweep: {} instances ({} instance-steps, about {} of memory) on {}",
        job.expanded.batch.instances.len(),
        steps,
        hexsweep::sweep::human_bytes(hexsweep::sweep::memory_estimate(
            job.expanded.batch.instances.len(),
            job.keys().len()
        )),
        b.describe()
    );
    // f32 spot checks rerun on the f64 cpu backend
    let verifier = if b.is_f32() && a.verify > 0 {
        Some(hexsweep::cpu::CpuBackend::new(opts.threads)?)
    } else {
        None
    };
    let stop = install_stop_flag();
    let run = sweep_run::run_job_with(
        &job,
        b.as_ref(),
        &a.out,
        &sweep_run::RunOptions {
            force: a.force,
            resume: a.resume,
            chunk: a.chunk.map(|c| c as usize),
            shard,
            fallback: fallback.as_ref().map(|f| f as &dyn hexsweep::Backend),
            stop: Some(stop),
            step_samples: if a.no_step_check {
                0
            } else {
                a.step_samples as usize
            },
            verify: a.verify as usize,
            verify_backend: verifier.as_ref().map(|v| v as &dyn hexsweep::Backend),
            allow_mixed: a.allow_mixed,
        },
    );
    let animate = a.animate.map(|id| hexsweep::animate::Request {
        target: target.clone(),
        id: Some(id),
        force: true,
        ..Default::default()
    });
    let done = match run {
        Ok(s) if a.json => {
            for n in &s.notes {
                eprintln!("note: {n}");
            }
            println!(
                "{}",
                serde_json::json!({
                    "dir": target.display().to_string(),
                    "instances": s.instances,
                    "diverged": s.diverged,
                    "instance_steps": s.instance_steps,
                    "instance_steps_run": s.instance_steps_run,
                    "wall_s": s.wall_s,
                    "instance_steps_per_s": s.instance_steps_run as f64 / s.wall_s.max(1e-9),
                    "files": s.files,
                    "notes": s.notes,
                })
            );
            Ok(())
        }
        Ok(s) => {
            print_summary(&s, &target);
            Ok(())
        }
        Err(RunError::AlreadyComplete(dir)) => {
            eprintln!("{dir}: already complete; nothing to resume");
            Ok(())
        }
        Err(e) => Err(lift(e)),
    };
    done?;
    match animate {
        Some(req) => cmd_animate(req, a.json),
        None => Ok(()),
    }
}

/// The flag Ctrl-C sets: a sweep stops cleanly after its current chunk; a
/// second Ctrl-C ends the process at once (the last durable chunk stays).
fn install_stop_flag() -> &'static std::sync::atomic::AtomicBool {
    use std::sync::atomic::{AtomicBool, Ordering};
    static STOP: AtomicBool = AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nstopping after the current chunk (Ctrl-C again to stop now)");
    });
    &STOP
}

/// Above `CONFIRM_INSTANCE_STEPS`, states the estimated time on the chosen
/// backend and asks (or, without a terminal, requires --yes).
fn confirm_large_run(
    b: &dyn hexsweep::Backend,
    batch: &Batch,
    steps: u64,
    yes: bool,
) -> anyhow::Result<()> {
    use std::io::IsTerminal;
    if steps <= hexsweep::estimate::CONFIRM_INSTANCE_STEPS || yes {
        return Ok(());
    }
    let rate = hexsweep::estimate::calibrate(b, batch)?;
    let eta = hexsweep::estimate::human_duration(steps as f64 / rate);
    eprintln!(
        "this sweep is {steps:.3e} instance-steps: about {eta} on {} ({rate:.2e} instance-steps/s measured), and about {} of memory",
        b.describe(),
        hexsweep::sweep::human_bytes(hexsweep::sweep::memory_estimate(
            batch.instances.len(),
            0
        ))
    );
    if !std::io::stdin().is_terminal() {
        anyhow::bail!(ConfigError::Key {
            file: "sweep".into(),
            key: "instance-steps".into(),
            value: format!("{steps}"),
            message: format!("a run of about {eta}: pass --yes to start it without a terminal"),
        });
    }
    eprint!("start it? [y/N] ");
    let mut answer = String::new();
    std::io::stdin().read_line(&mut answer)?;
    if !matches!(answer.trim(), "y" | "Y" | "yes") {
        anyhow::bail!("not started");
    }
    Ok(())
}

fn print_summary(s: &sweep_run::Summary, dir: &Path) {
    let resumed = if s.instance_steps_run < s.instance_steps {
        format!(
            " ({} run now, the rest recovered from the interrupted run)",
            s.instance_steps_run
        )
    } else {
        String::new()
    };
    eprintln!(
        "{} instances ({} fallen, {} diverged), {} instance-steps{resumed} in {:.2} s ({:.3e} instance-steps/s)",
        s.instances,
        s.fallen,
        s.diverged,
        s.instance_steps,
        s.wall_s,
        s.instance_steps_run as f64 / s.wall_s.max(1e-9)
    );
    for n in &s.notes {
        eprintln!("note: {n}");
    }
    println!("{}: {}", dir.display(), s.files.join(", "));
}

fn cmd_tune(a: TuneArgs) -> anyhow::Result<()> {
    a.engine.check()?;
    let file = a.config.display().to_string();
    let cfg = Config::load(&a.config, &a.set)?;
    let job_opts = JobOptions {
        sets: a.set.clone(),
        ..JobOptions::default()
    };
    let mut job = Job::new(cfg.clone(), &file, &job_opts)?;
    if let Some(out) = &a.out {
        hexsweep::lock::check_free(out)?;
        sweep_run::check_out_dir(out, a.force)?;
    }
    let b = backends::select(a.backend, &a.engine.options())?;
    let mut out = std::io::stdout().lock();
    let mut rounds = Vec::new();
    let mut best_json = serde_json::Value::Null;
    for round in 0..=a.refine {
        let batch = job.expanded.batch.clone();
        eprintln!(
            "tune{}: {} instances ({} instance-steps) on {}",
            if a.refine > 0 {
                format!(" round {} of {}", round + 1, a.refine + 1)
            } else {
                String::new()
            },
            batch.instances.len(),
            batch.instance_steps(),
            b.describe()
        );
        let start = Instant::now();
        let results = match (&a.out, round) {
            (Some(dir), 0) => {
                let s = sweep_run::run_job(&job, b.as_ref(), dir, a.force).map_err(lift)?;
                if !a.json {
                    print_summary(&s, dir);
                }
                s.results
            }
            _ => {
                let report = sweep_run::ProgressReport::new(
                    batch.instance_steps(),
                    batch.instances.len() as u64,
                    "tune",
                );
                let r = b.run(&batch, &|s| report.advance(s))?;
                report.finish();
                r
            }
        };
        let wall = start.elapsed().as_secs_f64();
        let ranked = sweep_run::rank(&results);
        let keys = job.keys().to_vec();
        let n_div = results.iter().filter(|r| r.indices.is_none()).count();
        let best = ranked.first();
        // an optimum on the grid's edge may lie outside it
        let edge: Vec<(String, String)> = best
            .map(|best| sweep_run::edge_axes(&job, best.id))
            .unwrap_or_default();
        for (k, which) in &edge {
            eprintln!(
                "warning: the best point lies on the edge of the grid: {k} = {} is its {which} value; the optimum may lie outside (widen the axis{})",
                fmt_value(&job.expanded.points[best.expect("edge of a best point").id]
                    [keys.iter().position(|x| x == k).expect("an axis")]),
                if a.refine == 0 { ", or use --refine N" } else { "" }
            );
        }
        let point_json = |id: usize| -> serde_json::Value {
            keys.iter()
                .zip(&job.expanded.points[id])
                .map(|(k, v)| (k.clone(), hexsweep::sweep::value_json(v)))
                .collect::<serde_json::Map<_, _>>()
                .into()
        };
        if a.json {
            let ranking: Vec<serde_json::Value> = ranked
                .iter()
                .take(a.top)
                .enumerate()
                .map(|(i, r)| {
                    let ix = results[r.id].indices.expect("ranked instances are ok");
                    let mut o = serde_json::json!({"rank": i + 1, "id": r.id, "point": point_json(r.id), "J": r.objective});
                    for (name, v) in INDEX_NAMES.iter().zip(ix.to_array()) {
                        o[*name] = v.into();
                    }
                    o
                })
                .collect();
            best_json = ranking.first().cloned().unwrap_or(serde_json::Value::Null);
            rounds.push(serde_json::json!({
                "instances": results.len(),
                "diverged": n_div,
                "wall_s": wall,
                "backend": b.describe(),
                "ranking": ranking,
                "best_on_edge": edge.iter().map(|(k, _)| k.clone()).collect::<Vec<_>>(),
            }));
        } else {
            print_ranking(
                &mut out,
                &job,
                &results,
                &ranked,
                a.top,
                wall,
                &b.describe(),
            )?;
        }
        if round < a.refine {
            let Some(best) = best else { break };
            let mut next = job.cfg.clone();
            next.sweep = Some(sweep_run::refined_grid(&job, best.id));
            job = Job::new(next, &file, &job_opts)?;
        }
    }
    // the paper's gains at the same settings, for comparison
    let paper = reference_point(&cfg).indices;
    if a.json {
        let mut o = serde_json::json!({
            "objective": "J = eps_xH^2 + eps_yH^2 (m^2), lower is better",
            "rounds": rounds,
            "best": best_json,
        });
        if let Some(ix) = paper {
            o["paper"] = serde_json::json!({
                "J": ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh,
                "eps_xH": ix.eps_xh, "eps_yH": ix.eps_yh, "E_av": ix.e_av, "tau_p": ix.tau_p,
            });
        }
        writeln!(out, "{o}")?;
    } else if let Some(ix) = paper {
        writeln!(
            out,
            "paper's gains (kp = 2000, kd = 50, kf = 0.9) at the same settings: J = {:.6e} m^2 (eps_xH {:.4e}, eps_yH {:.4e}, E_av {:.4e}, tau_p {:.4e})",
            ix.eps_xh * ix.eps_xh + ix.eps_yh * ix.eps_yh,
            ix.eps_xh,
            ix.eps_yh,
            ix.e_av,
            ix.tau_p
        )?;
    }
    Ok(())
}

/// The ranking table and the best point of one round of `tune`.
fn print_ranking(
    out: &mut impl Write,
    job: &Job,
    results: &[InstanceResult],
    ranked: &[sweep_run::Ranked],
    top: usize,
    wall: f64,
    backend: &str,
) -> anyhow::Result<()> {
    let keys = job.keys();
    let n_div = results.iter().filter(|r| r.indices.is_none()).count();
    writeln!(
        out,
        "objective J = eps_xH^2 + eps_yH^2 (m^2), lower is better; {} instances, {} fallen or diverged (excluded), {:.1} s on {}",
        results.len(),
        n_div,
        wall,
        backend
    )?;
    let head: Vec<String> = keys
        .iter()
        .cloned()
        .chain([
            "J".to_string(),
            "eps_xH".into(),
            "eps_yH".into(),
            "E_av".into(),
            "tau_p".into(),
        ])
        .collect();
    writeln!(
        out,
        "rank {}",
        head.iter().map(|h| format!("{h:>16}")).collect::<String>()
    )?;
    for (i, r) in ranked.iter().take(top).enumerate() {
        let ix = results[r.id].indices.expect("ranked instances are ok");
        let mut cols: Vec<String> = job.expanded.points[r.id]
            .iter()
            .map(|v| format!("{:>16}", fmt_value(v)))
            .collect();
        for v in [r.objective, ix.eps_xh, ix.eps_yh, ix.e_av, ix.tau_p] {
            cols.push(format!("{v:>16.6e}"));
        }
        writeln!(out, "{:>4} {}", i + 1, cols.concat())?;
    }
    match ranked.first() {
        None => writeln!(out, "no instance stayed up: every point fell or diverged")?,
        Some(best) => {
            writeln!(out, "\nbest point (instance {}):", best.id)?;
            for (k, v) in keys.iter().zip(&job.expanded.points[best.id]) {
                writeln!(out, "  {k} = {}", fmt_value(v))?;
            }
            writeln!(out, "  J = {:.6e} m^2", best.objective)?;
            let ix = results[best.id].indices.expect("ok");
            for (name, v) in INDEX_NAMES.iter().zip(ix.to_array()) {
                writeln!(out, "  {name:<7} {v:>14.6e}")?;
            }
        }
    }
    Ok(())
}

fn fmt_value(v: &Value) -> String {
    match v {
        Value::Num(x) => format!("{x:.6}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string(),
        Value::Profile(p) => p.to_string(),
    }
}

/// The paper's gains (Kp 2000, Kd 50, Kf 0.9 unscheduled) on the config's
/// other settings, simulated with the reference.
fn reference_point(cfg: &Config) -> InstanceResult {
    let mut p = cfg.params.clone();
    p.kp = 2000.0;
    p.kd = 50.0;
    p.kf_low = 0.9;
    p.kf_high = 0.9;
    reference::simulate(&p, &cfg.sim)
}

/// `hexsweep animate`; the closing line goes to stderr when `quiet_stdout`
/// (after `sweep --json`, whose stdout is one JSON object).
fn cmd_animate(req: hexsweep::animate::Request, quiet_stdout: bool) -> anyhow::Result<()> {
    let s = hexsweep::animate::run(&req).map_err(lift)?;
    for w in &s.warnings {
        eprintln!("warning: {w}");
    }
    for (label, stop) in &s.runs {
        if let Some(stop) = stop {
            eprintln!("{label}: {}", stop.text());
        }
    }
    let names: Vec<String> = s.files.iter().map(|f| f.display().to_string()).collect();
    let line = format!(
        "{}: {} frame{}, {}x{} px, {:.1} KiB, wall time {:.2} s",
        names.join(", "),
        s.frames,
        if s.frames == 1 { "" } else { "s" },
        s.width,
        s.height,
        s.bytes as f64 / 1024.0,
        s.wall_s
    );
    if quiet_stdout {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
    Ok(())
}

fn cmd_figures(a: FiguresArgs) -> anyhow::Result<()> {
    a.engine.check()?;
    let cfg = match &a.config {
        Some(p) => Config::load(p, &a.set)?,
        None => {
            let mut cfg = Config::default();
            for s in &a.set {
                cfg.apply_set(s)?;
            }
            cfg.validate("--set")?;
            cfg
        }
    };
    let opts = figures::FigureOptions {
        kf_steps: a.kf_steps as usize,
        sweep_dt: a.sweep_dt,
    };
    figures::check(&cfg, &opts)?;
    figures::check_out_dir(&a.out, a.force)?;
    let b = backends::select(a.backend, &a.engine.options())?;
    let files = figures::draw_all(&cfg, &opts, b.as_ref(), &a.out).map_err(lift)?;
    println!("{}: {}", a.out.display(), files.join(", "));
    Ok(())
}
