//! The backends, and the chunked run of given points (`run`).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::backend::options::{BackendOptions, Precision};
use hexsweep::backend::select::BackendChoice;
use hexsweep::model::params::Value;
use hexsweep::sweep::refine::RefineSettings;
use hexsweep::sweep::step_check;
use hexsweep::{Backend, Batch};

use crate::config::NativeConfig;
use crate::convert::{points_text, result_dict, Outcome};
use crate::{config_err, sim_err};

/// A backend that may be shared with the thread that runs a sweep.
pub(crate) type SyncBackend = Box<dyn Backend + Send + Sync>;

/// `backends::select`, with the concrete types kept `Send + Sync`.
pub(crate) fn select(choice: &str, precision: &str, threads: usize) -> PyResult<SyncBackend> {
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
        stop: None,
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

/// Runs `batch` on `backend` in chunks of about `target` seconds, the GIL
/// released while each computes; between chunks, `progress(done, total)` and
/// a check for signals (Ctrl-C raises KeyboardInterrupt).
pub(crate) fn run_chunked(
    py: Python<'_>,
    backend: &SyncBackend,
    batch: &Batch,
    points: &[Vec<Value>],
    auto_dt: Option<&hexsweep::StepSettings>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<Outcome> {
    let _ = points;
    let start = Instant::now();
    let sim = batch.sim.clone();
    // sim.dt = "auto": each chunk refined per instance, as the CLI's sweep
    let refine = auto_dt.map(|step| RefineSettings::new(step, backend.is_f32()));
    let mut refined = Vec::new();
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
        let count = |s: u64| {
            counter.fetch_add(s, Ordering::Relaxed);
        };
        let r = match &refine {
            None => py.detach(|| b.run(&chunk, &count)).map_err(sim_err)?,
            Some(s) => {
                let rows = py
                    .detach(|| hexsweep::sweep::refine::run(b, &chunk, s, &count, &|_| {}))
                    .map_err(sim_err)?
                    .0;
                let r = rows.iter().map(|r| r.result).collect();
                refined.extend(rows);
                r
            }
        };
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
    let tally = refine
        .as_ref()
        .map(|s| hexsweep::sweep::tally::Tally::of_rows(&refined, &batch.instances, &sim, s));
    Ok(Outcome {
        results,
        dt: sim.dt,
        ladder: tally.as_ref().map(|t| t.summary_line()),
        check: None,
        wall_s: start.elapsed().as_secs_f64(),
        instance_steps: tally.as_ref().map_or(total, |t| t.instance_steps),
        refined,
        tally: tally.map(|t| serde_json::to_string(&t).unwrap_or_default()),
    })
}

/// Runs the given points on a backend: the columns of results.csv after
/// the keys, as NumPy arrays (status as codes 0 ok, 1 diverged, 2 fallen),
/// and `__attrs__`.
#[pyfunction]
#[pyo3(signature = (config, keys, columns, n, backend="auto", precision="f32", threads=0, progress=None, step_samples=32))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<'py>(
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
    // every point, instance and result is held (they are returned)
    let memory = hexsweep::sweep::expand::MemoryUse {
        keep_results: true,
        // the columns, and the rows made from them
        ..hexsweep::sweep::expand::MemoryUse::new(
            pts.len(),
            pts.keys.len(),
            (pts.len()
                * (2 * pts.keys.len() * std::mem::size_of::<hexsweep::model::params::Value>() + 24))
                as u64,
        )
    };
    hexsweep::sweep::expand::check_memory(&memory, "points", "(rows)").map_err(config_err)?;
    let keys = pts.keys.clone();
    let ex = hexsweep::sweep::expand::expand(
        &config.cfg,
        &keys,
        hexsweep::sweep::points::PointSet::columns(pts.columns),
        "points",
    )
    .map_err(config_err)?;
    let b = select(backend, precision, threads)?;
    let auto = config.cfg.step.auto_dt.then_some(&config.cfg.step);
    let batch = ex.full_batch();
    let points = ex.points.all();
    let mut out = run_chunked(py, &b, &batch, &points, auto, progress.as_ref())?;
    // a fixed step's sampled check ("auto" has each row's evidence)
    if auto.is_none() && step_samples > 0 {
        // the step check of the CLI's sweeps: the sample rerun at dt/2, dt/4
        let sim = hexsweep::SimSettings {
            dt: out.dt,
            ..batch.sim.clone()
        };
        let bb: &(dyn Backend + Send + Sync) = b.as_ref();
        let ids = step_check::sample_ids(&points, step_samples);
        let sample = ids.iter().map(|&i| batch.instances[i].clone()).collect();
        let mine = ids.iter().map(|&i| out.results[i]).collect();
        let c = py
            .detach(|| step_check::check_run(bb, &ids, sample, mine, &sim, config.cfg.step.rtol))
            .map_err(sim_err)?;
        out.check = Some(c.to_json().to_string());
        py.check_signals()?;
    }
    result_dict(py, &b, &out)
}
