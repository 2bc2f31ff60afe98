//! `run`: given points through the library's sweep pipeline, in memory.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::Job;
use hexsweep::{run_in_memory, RunOptions};

use crate::config::NativeConfig;
use crate::convert::{points_job, result_dict, Outcome};
use crate::engine::{detached, Engine};
use crate::errors::run_err;

/// Runs the given points (one column per key, `n` rows) on a backend in
/// memory, the sweep's pipeline (the refinement of `sim.dt = "auto"`, or a
/// fixed step and its sampled check of `step_samples` instances; on an f32
/// engine the spot checks of `verify` instances on the f64 cpu backend):
/// the columns of results.csv after the keys, `__attrs__`, `__warnings__`
/// and `__manifest__`.
#[pyfunction]
#[pyo3(signature = (engine, config, keys, columns, n, progress=None, step_samples=32, verify=8))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn run<'py>(
    py: Python<'py>,
    engine: &Engine,
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    progress: Option<Bound<'py, PyAny>>,
    step_samples: usize,
    verify: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let job = points_job(config, &keys, &columns, n)?;
    let checks = Checks {
        step_samples,
        verify,
    };
    in_memory(py, &job, engine, progress, checks)
}

/// What a run of the points (or, with no keys, the config's `[sweep]`)
/// would take on the engine, as JSON (`hexsweep::Estimate`): instances,
/// the least and most instance-steps, the engine's measured rate, seconds;
/// nothing of the run is computed (the calibration: a fraction of a
/// second, the GIL released).
#[pyfunction]
#[pyo3(signature = (engine, config, keys, columns, n, step_samples=32))]
pub(crate) fn estimate<'py>(
    py: Python<'py>,
    engine: &Engine,
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    step_samples: usize,
) -> PyResult<String> {
    let job = match keys.is_empty() {
        true => {
            let file = config.file.clone().unwrap_or_else(|| "(defaults)".into());
            Job::new(config.cfg.clone(), &file, &hexsweep::JobOptions::default())
                .map_err(crate::errors::config_err)?
        }
        false => points_job(config, &keys, &columns, n)?,
    };
    let b = engine.backend.as_ref();
    let e = py
        .detach(|| hexsweep::estimate(&job, b, 0..job.expanded.len(), step_samples))
        .map_err(crate::errors::sim_err)?;
    serde_json::to_string(&e).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// The rows (positions from 0) a run of the points samples for a check of
/// `samples` points (the step check's, or the f32 spot checks'), as the
/// library chooses them: what a Dask run's check task reruns.
#[pyfunction]
pub(crate) fn sample_rows<'py>(
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    samples: usize,
) -> PyResult<Vec<usize>> {
    let job = points_job(config, &keys, &columns, n)?;
    Ok(hexsweep::sample_range(&job.expanded.points, 0..n, samples))
}

/// The checks after a run: the step check's samples, the f32 spot checks.
#[derive(Clone, Copy)]
pub(crate) struct Checks {
    pub(crate) step_samples: usize,
    pub(crate) verify: usize,
}

/// A job through the pipeline in memory, on a thread of its own (Ctrl-C
/// answered within about a second), as the dict `run` returns.
pub(crate) fn in_memory<'py>(
    py: Python<'py>,
    job: &Job,
    engine: &Engine,
    progress: Option<Bound<'py, PyAny>>,
    checks: Checks,
) -> PyResult<Bound<'py, PyDict>> {
    let b = engine.backend.as_ref();
    let chunk = hexsweep::brisk_chunk(job, b);
    let (summary, seen) = detached(py, &engine.stop, progress.as_ref(), |obs| {
        let opts = RunOptions {
            chunk,
            stop: Some(&engine.stop),
            step_samples: checks.step_samples,
            verify: checks.verify,
            verify_backend: engine.verifier.as_deref(),
            observer: Some(obs),
            ..RunOptions::default()
        };
        run_in_memory(job, b, &opts)
    })?;
    let summary = summary.map_err(run_err)?;
    let out = Outcome {
        summary: &summary,
        kind: crate::engine::kind_name(b),
        backend: b.describe(),
        f32: b.is_f32(),
        warnings: seen.warnings(),
    };
    result_dict(py, &out)
}
