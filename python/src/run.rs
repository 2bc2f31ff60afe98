//! `run`: given points through the library's sweep pipeline, in memory.

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::{run_in_memory, RunOptions};
use hexsweep::{Job, JobOptions};

use crate::config::NativeConfig;
use crate::convert::{points_table, result_dict, Outcome};
use crate::engine::{detached, Engine};
use crate::errors::{config_err, run_err};

/// Runs the given points (one column per key, `n` rows) on a backend in
/// memory, the sweep's pipeline (the refinement of `sim.dt = "auto"`, or a
/// fixed step and its sampled check of `step_samples` instances): the
/// columns of results.csv after the keys, `__attrs__`, `__warnings__` and
/// `__manifest__`.
#[pyfunction]
#[pyo3(signature = (engine, config, keys, columns, n, progress=None, step_samples=32))]
pub(crate) fn run<'py>(
    py: Python<'py>,
    engine: &Engine,
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    progress: Option<Bound<'py, PyAny>>,
    step_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let table = points_table(&keys, &columns, n)?;
    // the points replace any [sweep] table of the config
    let mut cfg = config.cfg.clone();
    cfg.sweep = None;
    let file = config.file.clone().unwrap_or_else(|| "(defaults)".into());
    let job = Job::new(
        cfg,
        &file,
        &JobOptions {
            points: Some("points".into()),
            points_table: Some(table),
            ..JobOptions::default()
        },
    )
    .map_err(|e| config_err(rows(e)))?;
    in_memory(py, &job, engine, progress, step_samples)
}

/// The library numbers an instance of a points file `(instance N)`; to
/// Python it is the row at position N, as everywhere else in `run`.
fn rows(e: hexsweep::ConfigError) -> hexsweep::ConfigError {
    match e {
        hexsweep::ConfigError::Key {
            file,
            key,
            value,
            message,
        } => hexsweep::ConfigError::Key {
            file,
            key: key.replace("(instance ", "(row "),
            value,
            message,
        },
        e => e,
    }
}

/// Instances per chunk for a call that answers Ctrl-C within about a
/// second: the GPU engine answers it at its waits (its default chunk); the
/// CPU engines between chunks, so theirs are about half a second of work
/// (about 4e6 instance-steps per core on the cpu backend, 2e5 on the
/// reference).
fn answering_chunk(job: &Job, backend: &dyn hexsweep::Backend) -> Option<usize> {
    use hexsweep::BackendKind;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64;
    let budget = match backend.kind() {
        BackendKind::Gpu => return None,
        BackendKind::Cpu => 4_000_000 * cores,
        BackendKind::Reference => 200_000,
    };
    let ex = &job.expanded;
    let per_instance = (ex.stats.instance_steps / ex.len().max(1) as u64).max(1);
    Some((budget / per_instance).max(1) as usize)
}

/// A job through the pipeline in memory, on a thread of its own (Ctrl-C
/// answered within about a second), as the dict `run` returns.
pub(crate) fn in_memory<'py>(
    py: Python<'py>,
    job: &Job,
    engine: &Engine,
    progress: Option<Bound<'py, PyAny>>,
    step_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let b = engine.backend.as_ref();
    let chunk = answering_chunk(job, b);
    let (summary, seen) = detached(py, &engine.stop, progress.as_ref(), |obs| {
        let opts = RunOptions {
            chunk,
            stop: Some(&engine.stop),
            step_samples,
            observer: Some(obs),
            ..RunOptions::default()
        };
        run_in_memory(job, b, &opts)
    })?;
    let summary = summary.map_err(run_err)?;
    let out = Outcome {
        summary: &summary,
        backend: b.describe(),
        f32: b.is_f32(),
        dt: (!job.cfg.step.auto_dt).then_some(job.expanded.sim.dt),
        warnings: seen.warnings(),
    };
    result_dict(py, &out)
}
