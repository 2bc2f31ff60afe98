//! `hexsweep simulate`: one robot, its eight indices (and a trace).

use super::shared::Result;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use hexsweep::backend::batch::{Batch, InstanceResult};
use hexsweep::backend::reference;
use hexsweep::backend::select::BackendChoice;
use hexsweep::model::config::Config;
use hexsweep::model::indices::{INDEX_NAMES, N_INDICES};
use hexsweep::report::trace::TraceWriter;

use super::shared::{backend_parser, EngineArgs};

#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// TOML config (keys of docs/MODEL.md §12; all optional).
    pub config: PathBuf,
    /// Override a config key, e.g. --set control.kf_low=0.4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write a time-series CSV (reference model) to this file: t, then per
    /// leg i the desired and actual hip (xHd_i, yHd_i, xH_i, yH_i, m) and
    /// foot (xFd_i … yF_i, m), joint angles (th1d_i, th2d_i, th1_i, th2_i,
    /// rad), demanded and applied torques (tauC1_i … taum2_i, N·m), ground
    /// force (Fx_i, Fy_i, N) and contact (0/1); every column with its
    /// sign convention in docs/TRACE.md. `-` writes it to the standard
    /// output (the indices then go to the standard error). Only a regular
    /// file is ever replaced (with --force).
    #[arg(long, value_name = "FILE.csv")]
    pub trace: Option<PathBuf>,
    /// Replace FILE.csv of --trace if it exists.
    #[arg(long)]
    pub force: bool,
    /// Write every N-th step to the trace.
    #[arg(long, value_name = "N", default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    pub every: u64,
    /// Backend: reference (default for one robot), auto, gpu or cpu.
    #[arg(long, value_parser = backend_parser(), default_value = "reference")]
    pub backend: BackendChoice,
    #[command(flatten)]
    pub engine: EngineArgs,
}

pub fn cmd_simulate(a: SimulateArgs) -> Result<()> {
    let SimulateArgs {
        config,
        set,
        json,
        trace,
        force,
        every,
        backend,
        engine,
    } = a;
    engine.check()?;
    let mut cfg = Config::load(&config, &set)?;
    if let Some(path) = trace.as_ref().filter(|p| p.as_os_str() != "-") {
        if path.is_dir() {
            return Err(hexsweep::Error::Input {
                path: path.display().to_string(),
                message: "is a directory, not a trace file".into(),
            });
        }
        // its folder exists (checked before the run, not at its end)
        hexsweep::store::atomic::check_folder(path)?;
        // only a regular file is replaced (never a device or a pipe)
        hexsweep::store::atomic::check_replaceable(path)?;
        if path.exists() && !force {
            return Err(hexsweep::Error::Input {
                path: path.display().to_string(),
                message: "exists: --trace does not replace a file without --force".into(),
            });
        }
        if path.is_dir() {
            return Err(hexsweep::Error::Input {
                path: path.display().to_string(),
                message: "is a directory, not a trace file".into(),
            });
        }
    }
    let one = std::slice::from_ref(&cfg.params);
    let warning = match cfg.step.auto_dt {
        true => hexsweep::auto_batch_warning(one, cfg.step.finest_dt()),
        false => hexsweep::batch_warning(one, cfg.sim.dt),
    };
    if let Some(w) = warning {
        eprintln!("warning: {w}");
    }
    let start = Instant::now();
    let mut evidence = None;
    if cfg.step.auto_dt {
        // sim.dt = "auto": this robot refined on its own evidence, as in a sweep
        use hexsweep::sweep::refine;
        let b = super::shared::select_backend(backend, &engine.options())?;
        let s = refine::RefineSettings::new(&cfg.step, b.is_f32());
        let r = refine::refine_one(b.as_ref(), &cfg.params, &cfg.sim, &s, None)?;
        eprintln!("{}", refine::describe_one(&r, &s));
        if r.evidence
            .is_some_and(|e| e.accuracy != refine::Accuracy::WithinRtol)
        {
            eprintln!(
                "warning: not within sim.rtol = {} on every index: each index not within it is marked below with its verdict and estimate",
                hexsweep::sweep::step_check::percent(s.rtol)
            );
        }
        cfg.sim.dt = r.dt;
        evidence = r.evidence;
    }
    let to_stdout = trace.as_ref().is_some_and(|p| p.as_os_str() == "-");
    let result = if let Some(path) = trace {
        simulate_with_trace(&cfg, &path, every)?
    } else {
        let b = super::shared::select_backend(backend, &engine.options())?;
        let batch = Batch::new(cfg.sim.clone(), vec![cfg.params.clone()]);
        b.run(&batch, &|_| {})?.remove(0)
    };
    let wall = start.elapsed().as_secs_f64();
    let refined = hexsweep::Refined {
        result,
        dt: cfg.sim.dt,
        evidence,
        instance_steps: None,
    };
    print_result(&refined, json, wall, to_stdout);
    Ok(())
}

/// A file error naming `p`.
fn io(p: &Path) -> impl Fn(std::io::Error) -> hexsweep::Error + '_ {
    move |e| hexsweep::Error::io(p, e)
}

/// Runs the reference with a trace, written to a temporary file (a fresh
/// name, created exclusively) renamed into place at the end (an
/// interrupted run leaves no trace that looks complete); `-` writes it to
/// the standard output.
fn simulate_with_trace(cfg: &Config, path: &Path, every: u64) -> Result<InstanceResult> {
    if path.as_os_str() == "-" {
        let mut res = None;
        let out = std::io::stdout().lock();
        trace_into(
            cfg,
            std::io::BufWriter::new(out),
            every,
            Path::new("standard output"),
            &mut res,
        )?;
        return Ok(res.expect("simulated"));
    }
    let mut res = None;
    hexsweep::store::atomic::write_with(path, |w, tmp| trace_into(cfg, w, every, tmp, &mut res))?;
    Ok(res.expect("simulated"))
}

/// Simulates `cfg` on the reference, its trace written into `w`.
fn trace_into<W: Write>(
    cfg: &Config,
    w: W,
    every: u64,
    name: &Path,
    res: &mut Option<InstanceResult>,
) -> Result<()> {
    let mut w = TraceWriter::new(w, every).map_err(|e| hexsweep::Error::output(name, e))?;
    let mut err = None;
    let r = reference::simulate_observed(&cfg.params, &cfg.sim, |rec| {
        if err.is_none() {
            if let Err(e) = w.observe(rec) {
                err = Some(e);
            }
        }
    });
    if let Some(e) = err {
        return Err(hexsweep::Error::output(name, e));
    }
    w.finish().map_err(io(name))?.flush().map_err(io(name))?;
    *res = Some(r);
    Ok(())
}

/// What the text output adds to an index not within rtol, e.g.
/// `  ± 12 % (erratic)` or `  (needs a finer step, est. 3 %)`.
fn index_note(e: &hexsweep::sweep::refine::IndexEvidence) -> String {
    let pc = hexsweep::sweep::step_check::percent;
    match (e.verdict, e.err) {
        (hexsweep::Accuracy::Erratic, Some(x)) => format!("  ± {} (erratic)", pc(x)),
        (v, Some(x)) => format!("  ({}, est. {})", v.words(), pc(x)),
        (v, None) => format!("  ({})", v.words()),
    }
}

/// Prints the indices on the standard output (on the standard error when
/// the trace went to the standard output).
fn print_result(refined: &hexsweep::Refined, json: bool, wall_s: f64, to_stderr: bool) {
    let r = &refined.result;
    let values: Vec<Option<f64>> = match &r.indices {
        Some(ix) => ix.to_array().iter().map(|v| Some(*v)).collect(),
        None => vec![None; N_INDICES],
    };
    let mut out: Box<dyn Write> = if to_stderr {
        Box::new(std::io::stderr().lock())
    } else {
        Box::new(std::io::stdout().lock())
    };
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
        // the step it ran at, and with "auto" the refinement's verdict
        obj.insert("dt".into(), refined.dt.into());
        if let Some(e) = &refined.evidence {
            obj.insert("accuracy".into(), e.accuracy.as_str().into());
            obj.insert(
                "err_est".into(),
                e.err_est
                    .filter(|v| v.is_finite())
                    .map(serde_json::Value::from)
                    .unwrap_or(serde_json::Value::Null),
            );
            obj.insert("nonconv".into(), e.erratic_names().join(" ").into());
            obj.insert(
                "dt_needed".into(),
                e.dt_needed.map(serde_json::Value::from).unwrap_or_default(),
            );
            // each index's verdict and estimate
            for (name, ie) in INDEX_NAMES.iter().zip(&e.indices) {
                obj.insert(format!("{name}_verdict"), ie.verdict.as_str().into());
                let err = ie.err.filter(|v| v.is_finite());
                obj.insert(
                    format!("{name}_err"),
                    err.map(Into::into).unwrap_or_default(),
                );
            }
        }
        let _ = writeln!(out, "{}", serde_json::Value::Object(obj));
    } else {
        let units = ["J/m", "N·m·s^½/m", "N·s^½/m", "N·m", "m", "m", "m", "m"];
        for (k, ((name, v), unit)) in INDEX_NAMES.iter().zip(&values).zip(units).enumerate() {
            match v {
                Some(v) => {
                    // with "auto", an index not within rtol says so, with its estimate
                    let note = refined
                        .evidence
                        .filter(|e| !e.index_within(k))
                        .map(|e| index_note(&e.indices[k]))
                        .unwrap_or_default();
                    let _ = writeln!(out, "{name:<7} {v:>14.6e}  {unit}{note}");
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
