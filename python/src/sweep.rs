//! `sweep`: the config's `[sweep]` or a points CSV, through the library's
//! pipeline: in memory, or into a folder (the CLI's files).

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::DEFAULT_SAMPLES;
use hexsweep::{run_job_with, RunOptions};
use hexsweep::{Job, JobOptions};

use crate::config::NativeConfig;
use crate::convert::{point_columns, record_dict, result_dict, Outcome};
use crate::engine::{detached, Engine};
use crate::errors::{config_err, run_err};
use crate::run::{in_memory, Checks};

/// The config's `[sweep]` (or a points CSV): in memory, or with `out`
/// into `out` as `hexsweep sweep` writes it; with `frame=false` (and
/// `out`) the run keeps no rows (a chunk at a time, as the CLI's) and
/// returns its record alone.
#[pyfunction]
#[pyo3(signature = (engine, config, points=None, out=None, force=false, resume=false, step_check=true, progress=None, chunk=None, verify=8, frame=true, output_format=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    engine: &Engine,
    config: &NativeConfig,
    points: Option<String>,
    out: Option<String>,
    force: bool,
    resume: bool,
    step_check: bool,
    progress: Option<Bound<'py, PyAny>>,
    chunk: Option<usize>,
    verify: usize,
    frame: bool,
    output_format: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    if chunk == Some(0) {
        return Err(crate::errors::ConfigError::new_err(
            "chunk=0: expected a whole number of instances, 1 or more",
        ));
    }
    let format = output_format
        .map(|f| hexsweep::Format::parse(&f))
        .transpose()
        .map_err(|m| crate::errors::ConfigError::new_err(format!("output_format={m}")))?;
    if format.is_some() && out.is_none() {
        return Err(crate::errors::ConfigError::new_err(
            "output_format: needs out=DIR (a sweep in memory writes no file; its DataFrame is the table)",
        ));
    }
    let file = config.file.clone().unwrap_or_else(|| "(defaults)".into());
    let opts = JobOptions {
        points: points.map(Into::into),
        ..JobOptions::default()
    };
    let job = Job::new(config.cfg.clone(), &file, &opts).map_err(config_err)?;
    let checks = Checks {
        step_samples: match step_check {
            true => DEFAULT_SAMPLES,
            false => 0,
        },
        verify,
    };
    let d = match &out {
        None => in_memory(py, &job, engine, progress, checks)?,
        Some(dir) => {
            let dirs = Folder {
                dir: Path::new(dir),
                force,
                resume,
                chunk,
                frame,
                format,
            };
            into_folder(py, &job, &dirs, engine, progress, checks)?
        }
    };
    d.set_item("__keys__", job.keys().to_vec())?;
    if !frame {
        return Ok(d);
    }
    let points = job.expanded.points.all();
    d.set_item("__points__", point_columns(py, job.keys(), &points)?)?;
    Ok(d)
}

/// Where and how a sweep into a folder runs.
struct Folder<'a> {
    dir: &'a Path,
    force: bool,
    resume: bool,
    chunk: Option<usize>,
    /// Keep every row for the DataFrame (else a chunk at a time).
    frame: bool,
    /// The results table's format (None: CSV, or a resumed run's).
    format: Option<hexsweep::Format>,
}

/// The sweep into a folder (durable chunks, results.csv, manifest.json,
/// plots), every result kept for the DataFrame (with `frame`).
fn into_folder<'py>(
    py: Python<'py>,
    job: &Job,
    folder: &Folder,
    engine: &Engine,
    progress: Option<Bound<'py, PyAny>>,
    checks: Checks,
) -> PyResult<Bound<'py, PyDict>> {
    let b = engine.backend.as_ref();
    let (summary, seen) = detached(py, &engine.stop, progress.as_ref(), |obs| {
        let opts = RunOptions {
            force: folder.force,
            resume: folder.resume,
            chunk: folder.chunk,
            stop: Some(&engine.stop),
            step_samples: checks.step_samples,
            verify: checks.verify,
            verify_backend: engine.verifier.as_deref(),
            keep_results: folder.frame,
            observer: Some(obs),
            output_format: folder.format,
            ..RunOptions::default()
        };
        run_job_with(job, b, folder.dir, &opts)
    })?;
    let s = match summary {
        // `resume=True` of this very run, finished and verified: the
        // Python side reads its results back (as `hexsweep sweep --resume`
        // exits 0 with "already complete")
        Err(hexsweep::Error::AlreadyComplete(dir)) => {
            let d = PyDict::new(py);
            d.set_item("__already_complete__", dir)?;
            d.set_item("__instances__", job.expanded.len())?;
            return Ok(d);
        }
        other => other.map_err(run_err)?,
    };
    let out = Outcome {
        summary: &s,
        kind: crate::engine::kind_name(b),
        backend: b.describe(),
        f32: b.is_f32(),
        warnings: seen.warnings(),
    };
    let d = match folder.frame {
        true => result_dict(py, &out)?,
        false => record_dict(py, &out)?,
    };
    d.set_item("__files__", s.manifest.files.clone())?;
    d.set_item("__notes__", s.manifest.notes.clone())?;
    Ok(d)
}
