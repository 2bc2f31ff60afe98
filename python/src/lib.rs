//! hexsweep._native: the PyO3 layer under the `hexsweep` Python package.
//! It calls the library (never the binary); the package's Python code turns
//! what it returns into DataFrames.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use hexsweep::backend::select::{BackendChoice, BackendOptions, Precision};
use hexsweep::model::keys::{key_kind, KeyKind, KEYS};
use hexsweep::model::params::Value;
use hexsweep::run::{self as sweep_run, Job, JobOptions, RunError, RunOptions};
use hexsweep::sweep::step_check;
use hexsweep::{Backend, Batch, InstanceResult, Status, INDEX_NAMES};

create_exception!(
    _native,
    ConfigError,
    PyValueError,
    "A bad configuration, key or value: the message is the hexsweep CLI's one-line message."
);
create_exception!(
    _native,
    IntegrityError,
    PyRuntimeError,
    "An output folder in use by another run, or holding a foreign or corrupt output; nothing was changed."
);

fn config_err(e: hexsweep::ConfigError) -> PyErr {
    // one line, as the CLI prints it after `error: `
    ConfigError::new_err(hexsweep::error::one_line(&e.to_string()))
}

fn sim_err(e: hexsweep::SimError) -> PyErr {
    match e {
        hexsweep::SimError::Config(c) => config_err(c),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

fn run_err(e: RunError) -> PyErr {
    match e {
        RunError::Config(c) => config_err(c),
        RunError::Sim(s) => sim_err(s),
        RunError::Integrity(i) => IntegrityError::new_err(i.to_string()),
        RunError::Interrupted { .. } => PyKeyboardInterrupt::new_err(e.to_string()),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// A backend that may be shared with the thread that runs a sweep.
type SyncBackend = Box<dyn Backend + Send + Sync>;

/// `backends::select`, with the concrete types kept `Send + Sync`.
fn select(choice: &str, precision: &str, threads: usize) -> PyResult<SyncBackend> {
    let choice = match choice {
        "auto" => BackendChoice::Auto,
        "gpu" => BackendChoice::Gpu,
        "cpu" => BackendChoice::Cpu,
        "reference" => BackendChoice::Reference,
        other => {
            return Err(PyValueError::new_err(format!(
                "backend={other:?}: expected \"auto\", \"gpu\", \"cpu\" or \"reference\""
            )))
        }
    };
    let precision = match precision {
        "f32" => Precision::F32,
        "f64" => Precision::F64,
        other => {
            return Err(PyValueError::new_err(format!(
                "precision={other:?}: expected \"f32\" or \"f64\""
            )))
        }
    };
    let opts = BackendOptions {
        threads,
        precision,
        adapter: None,
    };
    Ok(match choice {
        BackendChoice::Reference => Box::new(hexsweep::backend::reference::ReferenceBackend),
        BackendChoice::Cpu => {
            Box::new(hexsweep::backend::cpu::CpuBackend::new(threads).map_err(sim_err)?)
        }
        BackendChoice::Gpu => {
            Box::new(hexsweep::backend::gpu::GpuBackend::new(&opts).map_err(sim_err)?)
        }
        BackendChoice::Auto => match hexsweep::backend::gpu::GpuBackend::new_hardware(&opts) {
            Ok(g) => Box::new(g),
            Err(_) => Box::new(hexsweep::backend::cpu::CpuBackend::new(threads).map_err(sim_err)?),
        },
    })
}

/// A configuration: the library's `Config` and the file it came from.
#[pyclass(name = "NativeConfig", module = "hexsweep._native")]
#[derive(Clone)]
pub struct NativeConfig {
    cfg: hexsweep::Config,
    file: Option<String>,
}

fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Num(x) => x.into_pyobject(py)?.into_any(),
        Value::Profile(p) => p.as_str().into_pyobject(py)?.into_any(),
    })
}

#[pymethods]
impl NativeConfig {
    /// The defaults (the paper's robot).
    #[new]
    fn new() -> Self {
        NativeConfig {
            cfg: hexsweep::Config::default(),
            file: None,
        }
    }

    /// Reads and validates a TOML config (the CLI's `Config::load`).
    #[staticmethod]
    fn load(path: &str) -> PyResult<Self> {
        let cfg = hexsweep::Config::load(Path::new(path), &[]).map_err(config_err)?;
        Ok(NativeConfig {
            cfg,
            file: Some(path.to_string()),
        })
    }

    /// Parses TOML text; `file` names it in errors.
    #[staticmethod]
    fn from_toml(text: &str, file: &str) -> PyResult<Self> {
        let mut cfg = hexsweep::Config::from_toml_str(text, file).map_err(config_err)?;
        cfg.resolve_auto_dt();
        cfg.validate(file).map_err(config_err)?;
        Ok(NativeConfig {
            cfg,
            file: Some(file.to_string()),
        })
    }

    /// A copy with `KEY=VALUE` overrides applied as `--set` applies them,
    /// validated (errors are the CLI's `--set` messages).
    fn with_sets(&self, sets: Vec<String>) -> PyResult<Self> {
        let mut cfg = self.cfg.clone();
        let file = self.file.clone().unwrap_or_else(|| "--set".to_string());
        let alone = cfg.validate(&file);
        for s in &sets {
            cfg.apply_set(s).map_err(config_err)?;
        }
        cfg.resolve_auto_dt();
        match cfg.validate(&file) {
            Ok(()) => {}
            Err(hexsweep::ConfigError::Key {
                key,
                value,
                message,
                ..
            }) if alone.is_ok() => {
                let message = match &self.file {
                    Some(f) => format!("{message} (over {f})"),
                    None => message,
                };
                return Err(config_err(hexsweep::ConfigError::Key {
                    file: "--set".into(),
                    key,
                    value,
                    message,
                }));
            }
            Err(e) => return Err(config_err(e)),
        }
        Ok(NativeConfig {
            cfg,
            file: self.file.clone(),
        })
    }

    /// Validates the config (raises ConfigError).
    fn validate(&self) -> PyResult<()> {
        self.cfg
            .validate(self.file.as_deref().unwrap_or("(defaults)"))
            .map_err(config_err)
    }

    /// The value of one key.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        if key == "sim.dt" && self.cfg.step.auto_dt {
            return Ok("auto".into_pyobject(py)?.into_any());
        }
        match self.cfg.get(key) {
            Some(v) => value_to_py(py, &v),
            None => Err(ConfigError::new_err(format!(
                "{key}: {}",
                hexsweep::model::keys::unknown_key_message(key)
            ))),
        }
    }

    /// Every key and its value.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for k in KEYS.iter().map(|key| key.name) {
            d.set_item(k, self.get(py, k)?)?;
        }
        Ok(d)
    }

    /// The file the config was read from (None: the defaults).
    #[getter]
    fn file(&self) -> Option<String> {
        self.file.clone()
    }

    /// Whether a `[sweep]` table is present.
    #[getter]
    fn has_sweep(&self) -> bool {
        self.cfg.sweep.is_some()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.cfg == other.cfg
    }
}

/// The library's config keys, their kinds and defaults.
#[pyfunction]
fn keys<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let cfg = NativeConfig::new();
    let out = PyList::empty(py);
    for key in KEYS {
        let k = key.name;
        let kind = match key.kind {
            KeyKind::Number => "number",
            KeyKind::Profile => "profile",
            KeyKind::Global => "global",
        };
        out.append((k, kind, cfg.get(py, k)?))?;
    }
    Ok(out)
}

/// The GPU adapters wgpu finds, as JSON (as `hexsweep info --json`).
#[pyfunction]
fn adapters_json(py: Python<'_>) -> PyResult<String> {
    let a = py.detach(hexsweep::backend::gpu::list_adapters);
    serde_json::to_string(&a).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Formats a number as the points CSV carries it (a round trip).
fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x}")
    }
}

/// The points as the text of a points CSV: the keys, then one row per
/// instance. `columns` holds one float64 array (numbers) or one list of
/// strings (`gait.profile`) per key, each of `n` rows.
fn points_text(keys: &[String], columns: &[Bound<'_, PyAny>], n: usize) -> PyResult<String> {
    enum Col<'a> {
        Num(PyReadonlyArray1<'a, f64>),
        Str(Vec<String>),
    }
    let mut cols = Vec::with_capacity(columns.len());
    for c in columns {
        if let Ok(a) = c.extract::<PyReadonlyArray1<f64>>() {
            cols.push(Col::Num(a));
        } else {
            cols.push(Col::Str(c.extract::<Vec<String>>()?));
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let werr = |e: csv::Error| PyRuntimeError::new_err(e.to_string());
    w.write_record(keys).map_err(werr)?;
    let slices: Vec<Option<&[f64]>> = cols
        .iter()
        .map(|c| match c {
            Col::Num(a) => a.as_slice().ok(),
            Col::Str(_) => None,
        })
        .collect();
    let mut row: Vec<String> = Vec::with_capacity(keys.len());
    for i in 0..n {
        row.clear();
        for (c, s) in cols.iter().zip(&slices) {
            row.push(match (c, s) {
                (_, Some(s)) => fmt_num(s[i]),
                (Col::Num(a), None) => fmt_num(*a.get(i).unwrap_or(&f64::NAN)),
                (Col::Str(v), None) => v[i].clone(),
            });
        }
        w.write_record(&row).map_err(werr)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// The text of the points CSV `run` builds (for tests and for the CLI).
#[pyfunction]
fn points_csv(keys: Vec<String>, columns: Vec<Bound<'_, PyAny>>, n: usize) -> PyResult<String> {
    points_text(&keys, &columns, n)
}

/// What a chunked run returns.
struct Outcome {
    results: Vec<InstanceResult>,
    dt: f64,
    ladder: Option<String>,
    /// The step check (JSON, as manifest.json's `step_check`).
    check: Option<String>,
    wall_s: f64,
    instance_steps: u64,
}

/// Runs `batch` on `backend` in chunks of about `target` seconds, the GIL
/// released while each computes; between chunks, `progress(done, total)` and
/// a check for signals (Ctrl-C raises KeyboardInterrupt).
fn run_chunked(
    py: Python<'_>,
    backend: &SyncBackend,
    batch: &Batch,
    points: &[Vec<Value>],
    auto_dt: Option<&hexsweep::StepSettings>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Outcome> {
    let start = Instant::now();
    let mut sim = batch.sim.clone();
    let mut ladder = None;
    let mut check = None;
    if let Some(step) = auto_dt {
        // sim.dt = "auto": the ladder on a sample, as the CLI's sweep does
        let b: &(dyn Backend + Send + Sync) = backend.as_ref();
        let l = py
            .detach(|| {
                step_check::choose_dt(
                    b,
                    points,
                    &batch.instances,
                    &sim,
                    step,
                    step_check::DEFAULT_SAMPLES,
                )
            })
            .map_err(sim_err)?;
        sim.dt = l.dt;
        ladder = Some(l.summary_line());
        check = Some(l.chosen().to_json().to_string());
        py.check_signals()?;
    }
    let full = Batch::new(sim.clone(), Vec::new());
    let n = batch.instances.len();
    let steps: Vec<u64> = (0..n)
        .map(|i| hexsweep::model::params::Windows::new(&batch.instances[i], &sim).total())
        .collect();
    let total: u64 = steps.iter().sum();
    let mut results = Vec::with_capacity(n);
    let done = AtomicU64::new(0);
    // the first chunk is about a second of one core's work; the next ones
    // are sized from the rate measured to about 0.7 s
    let mut budget: u64 = 10_000_000;
    let target = 0.7;
    let mut i = 0;
    while i < n {
        let mut j = i;
        let mut work = 0u64;
        while j < n && (j == i || work + steps[j] <= budget) {
            work += steps[j];
            j += 1;
        }
        let chunk = Batch {
            sim: full.sim.clone(),
            instances: batch.instances[i..j].to_vec(),
        };
        let b: &(dyn Backend + Send + Sync) = backend.as_ref();
        let t = Instant::now();
        let counter = &done;
        let r = py
            .detach(|| {
                b.run(&chunk, &|s| {
                    counter.fetch_add(s, Ordering::Relaxed);
                })
            })
            .map_err(sim_err)?;
        let took = t.elapsed().as_secs_f64().max(1e-6);
        results.extend(r);
        let rate = work as f64 / took;
        budget = ((rate * target) as u64).max(100_000);
        i = j;
        py.check_signals()?;
        if let Some(cb) = progress {
            let d: u64 = steps[..i].iter().sum();
            cb.call1((d, total))?;
        }
    }
    Ok(Outcome {
        results,
        dt: sim.dt,
        ladder,
        check,
        wall_s: start.elapsed().as_secs_f64(),
        instance_steps: total,
    })
}

fn status_code(s: Status) -> u8 {
    match s {
        Status::Ok => 0,
        Status::Diverged => 1,
        Status::Fallen => 2,
    }
}

/// The per-instance columns of results.csv (after `id` and the keys).
fn result_dict<'py>(
    py: Python<'py>,
    backend: &SyncBackend,
    out: &Outcome,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = out.results.len();
    for (c, name) in INDEX_NAMES.iter().enumerate() {
        let v: Vec<f64> = out
            .results
            .iter()
            .map(|r| r.indices.map(|ix| ix.to_array()[c]).unwrap_or(f64::NAN))
            .collect();
        d.set_item(*name, PyArray1::from_vec(py, v))?;
    }
    let codes: Vec<u8> = out.results.iter().map(|r| status_code(r.status)).collect();
    d.set_item("status", PyArray1::from_vec(py, codes))?;
    let stopped: Vec<f64> = out
        .results
        .iter()
        .map(|r| r.stopped_at.unwrap_or(f64::NAN))
        .collect();
    d.set_item("stopped_at", PyArray1::from_vec(py, stopped))?;
    let clear: Vec<f64> = out
        .results
        .iter()
        .map(|r| {
            if r.min_clearance.is_finite() {
                r.min_clearance
            } else {
                f64::NAN
            }
        })
        .collect();
    d.set_item("min_clearance", PyArray1::from_vec(py, clear))?;
    let attrs = PyDict::new(py);
    attrs.set_item("backend", backend.describe())?;
    attrs.set_item("f32", backend.is_f32())?;
    attrs.set_item("dt", out.dt)?;
    attrs.set_item("wall_s", out.wall_s)?;
    attrs.set_item("instances", n)?;
    attrs.set_item("instance_steps", out.instance_steps)?;
    attrs.set_item(
        "instance_steps_per_s",
        out.instance_steps as f64 / out.wall_s.max(1e-9),
    )?;
    attrs.set_item("step_ladder", out.ladder.clone())?;
    match &out.check {
        Some(c) => {
            let v = py.import("json")?.call_method1("loads", (c.as_str(),))?;
            attrs.set_item("step_check", v)?;
        }
        None => attrs.set_item("step_check", py.None())?,
    }
    d.set_item("__attrs__", attrs)?;
    Ok(d)
}

/// Runs the given points on a backend: the columns of results.csv after
/// the keys, as NumPy arrays (status as codes 0 ok, 1 diverged, 2 fallen),
/// and `__attrs__`.
#[pyfunction]
#[pyo3(signature = (config, keys, columns, n, backend="auto", precision="f32", threads=0, progress=None, step_samples=32))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    backend: &str,
    precision: &str,
    threads: usize,
    progress: Option<Bound<'py, PyAny>>,
    step_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let text = points_text(&keys, &columns, n)?;
    let pts = hexsweep::sweep::points_csv::parse_points_csv(&text, "points").map_err(config_err)?;
    hexsweep::sweep::expand::check_memory(pts.points.len(), pts.keys.len(), "points", "(rows)")
        .map_err(config_err)?;
    let ex = hexsweep::sweep::expand::expand(&config.cfg, &pts.keys, pts.points, "points")
        .map_err(config_err)?;
    let b = select(backend, precision, threads)?;
    let auto = config.cfg.step.auto_dt.then_some(&config.cfg.step);
    let mut out = run_chunked(py, &b, &ex.batch, &ex.points, auto, progress.as_ref())?;
    if out.check.is_none() && step_samples > 0 {
        // the step check of the CLI's sweeps: the sample rerun at dt/2, dt/4
        let sim = hexsweep::SimSettings {
            dt: out.dt,
            ..ex.batch.sim.clone()
        };
        let bb: &(dyn Backend + Send + Sync) = b.as_ref();
        let c = py
            .detach(|| {
                step_check::check_run(
                    bb,
                    &ex.points,
                    &ex.batch.instances,
                    &out.results,
                    0,
                    &sim,
                    config.cfg.step.rtol,
                    step_samples,
                )
            })
            .map_err(sim_err)?;
        out.check = Some(c.to_json().to_string());
        py.check_signals()?;
    }
    result_dict(py, &b, &out)
}

/// One robot on the reference: the indices, status, stopped_at and
/// min_clearance, and with `trace_every` its trace (header, rows).
#[pyfunction]
#[pyo3(signature = (config, trace_every=None))]
fn simulate<'py>(
    py: Python<'py>,
    config: &NativeConfig,
    trace_every: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config.cfg.clone();
    let start = Instant::now();
    let mut ladder = None;
    if cfg.step.auto_dt {
        let b = hexsweep::backend::reference::ReferenceBackend;
        let params = vec![cfg.params.clone()];
        let l = py
            .detach(|| step_check::choose_dt(&b, &[vec![]], &params, &cfg.sim, &cfg.step, 1))
            .map_err(sim_err)?;
        cfg.sim.dt = l.dt;
        ladder = Some(l.summary_line());
    }
    let every = trace_every.map(|e| e.max(1));
    let stop = AtomicBool::new(false);
    let (r, rows) = py.detach(|| {
        let mut rows: Vec<f64> = Vec::new();
        let r = hexsweep::backend::reference::simulate_observed(&cfg.params, &cfg.sim, |rec| {
            if let Some(e) = every {
                if rec.k % e == 0 {
                    rows.extend(
                        hexsweep::report::trace::row(rec)
                            .iter()
                            .map(|s| s.parse::<f64>().unwrap_or(f64::NAN)),
                    );
                }
            }
            let _ = stop.load(Ordering::Relaxed);
        });
        (r, rows)
    });
    py.check_signals()?;
    let d = PyDict::new(py);
    for (c, name) in INDEX_NAMES.iter().enumerate() {
        d.set_item(
            *name,
            r.indices.map(|ix| ix.to_array()[c]).unwrap_or(f64::NAN),
        )?;
    }
    d.set_item("status", r.status.as_str())?;
    d.set_item("stopped_at", r.stopped_at.unwrap_or(f64::NAN))?;
    d.set_item(
        "min_clearance",
        if r.min_clearance.is_finite() {
            r.min_clearance
        } else {
            f64::NAN
        },
    )?;
    d.set_item("dt", cfg.sim.dt)?;
    d.set_item("wall_s", start.elapsed().as_secs_f64())?;
    d.set_item("step_ladder", ladder)?;
    if every.is_some() {
        let header = hexsweep::report::trace::header();
        let w = header.len();
        let m = rows.len() / w;
        let arr = PyArray1::from_vec(py, rows).reshape([m, w])?;
        let arr: Bound<'py, PyArray2<f64>> = arr;
        d.set_item("trace_columns", header)?;
        d.set_item("trace", arr)?;
    }
    Ok(d)
}

/// Points of a finished or in-memory sweep as columns: float64 arrays, or
/// lists of strings for `gait.profile`.
fn point_columns<'py>(
    py: Python<'py>,
    keys: &[String],
    points: &[Vec<Value>],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (a, k) in keys.iter().enumerate() {
        if key_kind(k) == Some(KeyKind::Profile) {
            let v: Vec<String> = points.iter().map(|p| p[a].to_string()).collect();
            d.set_item(k, v)?;
        } else {
            let v: Vec<f64> = points
                .iter()
                .map(|p| match p[a] {
                    Value::Num(x) => x,
                    Value::Profile(_) => f64::NAN,
                })
                .collect();
            d.set_item(k, PyArray1::from_vec(py, v))?;
        }
    }
    Ok(d)
}

/// The config's `[sweep]` (or a points CSV): in memory, or with `out`
/// through the library's sweep runner into `out` (the CLI's files).
#[pyfunction]
#[pyo3(signature = (config, points=None, out=None, backend="auto", precision="f32", threads=0, force=false, resume=false, step_check=true, progress=None, chunk=None))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    config: &NativeConfig,
    points: Option<String>,
    out: Option<String>,
    backend: &str,
    precision: &str,
    threads: usize,
    force: bool,
    resume: bool,
    step_check: bool,
    progress: Option<Bound<'py, PyAny>>,
    chunk: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let file = config.file.clone().unwrap_or_else(|| "(defaults)".into());
    let job = Job::new(
        config.cfg.clone(),
        &file,
        &JobOptions {
            points: points.map(Into::into),
            ..JobOptions::default()
        },
    )
    .map_err(config_err)?;
    let b = select(backend, precision, threads)?;
    let Some(out) = out else {
        let auto = job.cfg.step.auto_dt.then_some(&job.cfg.step);
        let o = run_chunked(
            py,
            &b,
            &job.expanded.batch,
            &job.expanded.points,
            auto,
            progress.as_ref(),
        )?;
        let d = result_dict(py, &b, &o)?;
        d.set_item(
            "__points__",
            point_columns(py, job.keys(), &job.expanded.points)?,
        )?;
        d.set_item("__keys__", job.keys().to_vec())?;
        return Ok(d);
    };
    let dir = Path::new(&out).to_path_buf();
    // progress=False: the runner's report on stderr is off for this run
    let quiet = progress.is_some_and(|p| !p.is_truthy().unwrap_or(false))
        && std::env::var_os("HEXSWEEP_NO_PROGRESS").is_none();
    if quiet {
        std::env::set_var("HEXSWEEP_NO_PROGRESS", "1");
    }
    let stop = AtomicBool::new(false);
    let bref: &(dyn Backend + Send + Sync) = b.as_ref();
    let mut interrupted: Option<PyErr> = None;
    let summary = std::thread::scope(|s| {
        let h = s.spawn(|| {
            sweep_run::run_job_with(
                &job,
                bref,
                &dir,
                &RunOptions {
                    force,
                    resume,
                    chunk,
                    stop: Some(&stop),
                    step_samples: if step_check {
                        step_check::DEFAULT_SAMPLES
                    } else {
                        0
                    },
                    ..RunOptions::default()
                },
            )
        });
        while !h.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    interrupted = Some(e);
                }
            }
        }
        h.join()
    });
    if quiet {
        std::env::remove_var("HEXSWEEP_NO_PROGRESS");
    }
    let summary = match summary {
        Ok(s) => s,
        Err(_) => return Err(PyRuntimeError::new_err("the sweep's thread panicked")),
    };
    if let Some(e) = interrupted {
        return Err(e);
    }
    let s = summary.map_err(run_err)?;
    let o = Outcome {
        results: s.results.clone(),
        // the step used (with "auto", the ladder's: its check is at that dt)
        dt: s
            .step_check
            .as_ref()
            .map_or(job.expanded.batch.sim.dt, |c| c.dt),
        ladder: None,
        check: s.step_check.as_ref().map(|c| c.to_json().to_string()),
        wall_s: s.wall_s,
        instance_steps: s.instance_steps,
    };
    let d = result_dict(py, &b, &o)?;
    d.set_item(
        "__points__",
        point_columns(py, job.keys(), &job.expanded.points)?,
    )?;
    d.set_item("__keys__", job.keys().to_vec())?;
    d.set_item("__files__", s.files.clone())?;
    d.set_item("__notes__", s.notes.clone())?;
    Ok(d)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("IntegrityError", m.py().get_type::<IntegrityError>())?;
    m.add_class::<NativeConfig>()?;
    m.add_function(wrap_pyfunction!(keys, m)?)?;
    m.add_function(wrap_pyfunction!(adapters_json, m)?)?;
    m.add_function(wrap_pyfunction!(points_csv, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add("INDEX_NAMES", INDEX_NAMES.to_vec())?;
    Ok(())
}
