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
use hexsweep::error::{ConfigError, SimError};
use hexsweep::reference;
use hexsweep::trace::TraceWriter;

#[derive(Parser, Debug)]
#[command(
    name = "hexsweep",
    version,
    about = "Batched hexapod simulation: dense landscapes of walking-robot performance indices"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate one robot and print its eight indices.
    Simulate {
        /// TOML config (keys of MODEL.md section 2; all optional).
        config: PathBuf,
        /// Override a config key, e.g. --set control.kf_low=0.4 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// Write a time-series CSV (reference model) to this file.
        #[arg(long, value_name = "FILE.csv")]
        trace: Option<PathBuf>,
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
}

/// Options of the batched backends, shared by every command that simulates.
#[derive(clap::Args, Debug, Clone)]
struct EngineArgs {
    /// CPU threads for the cpu backend (default: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// GPU arithmetic (f64 needs the adapter's SHADER_F64).
    #[arg(long, value_enum, default_value_t = Precision::F32)]
    precision: Precision,
    /// GPU adapter index, as listed by `hexsweep info`.
    #[arg(long)]
    adapter: Option<usize>,
}

impl EngineArgs {
    fn options(&self) -> BackendOptions {
        BackendOptions {
            threads: self.threads,
            precision: self.precision,
            adapter: self.adapter,
        }
    }
}

/// Exit status 2 for bad input, 1 for anything else.
fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let bad_input = e.chain().any(|c| {
                c.is::<ConfigError>()
                    || matches!(c.downcast_ref::<SimError>(), Some(SimError::Config(_)))
            });
            eprintln!("error: {e:#}");
            ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

fn load_config(path: &Path, sets: &[String]) -> Result<Config, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: file.clone(),
        message: e.to_string(),
    })?;
    let mut cfg = Config::from_toml_str(&text, &file)?;
    for s in sets {
        cfg.apply_set(s)?;
    }
    cfg.validate(&file)?;
    Ok(cfg)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate {
            config,
            set,
            json,
            trace,
            every,
            backend,
            engine,
        } => {
            let cfg = load_config(&config, &set)?;
            if let Some(w) =
                hexsweep::stability::batch_warning(std::slice::from_ref(&cfg.params), cfg.sim.dt)
            {
                eprintln!("warning: {w}");
            }
            let start = Instant::now();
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
        if let Some(t) = r.diverged_at {
            let _ = write!(out, "  (at t = {t:.5} s)");
        }
        let _ = writeln!(out);
        eprintln!("wall time {wall_s:.3} s");
    }
}
