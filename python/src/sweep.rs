//! `sweep`: the config's `[sweep]` or a points CSV, in memory or into a folder.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::run::{self, RunOptions};
use hexsweep::sweep::job::{Job, JobOptions};
use hexsweep::sweep::step_check;
use hexsweep::Backend;

use crate::config::NativeConfig;
use crate::convert::{point_columns, result_dict, Outcome};
use crate::run::{run_chunked, select};
use crate::{config_err, run_err};

/// The config's `[sweep]` (or a points CSV): in memory, or with `out`
/// through the library's sweep runner into `out` (the CLI's files).
#[pyfunction]
#[pyo3(signature = (config, points=None, out=None, backend="auto", precision="f32", threads=0, force=false, resume=false, step_check=true, progress=None, chunk=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep<'py>(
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
    // every point and result is returned, so all are held
    hexsweep::sweep::expand::check_memory(&job.expanded.memory_all_kept(), &file, "sweep")
        .map_err(config_err)?;
    let points = job.expanded.points.all();
    let Some(out) = out else {
        let auto = job.cfg.step.auto_dt.then_some(&job.cfg.step);
        let o = run_chunked(
            py,
            &b,
            &job.expanded.full_batch(),
            &points,
            auto,
            progress.as_ref(),
        )?;
        let d = result_dict(py, &b, &o)?;
        d.set_item("__points__", point_columns(py, job.keys(), &points)?)?;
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
            run::run_job_with(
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
                    keep_results: true,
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
        dt: s.step_check.as_ref().map_or(job.expanded.sim.dt, |c| c.dt),
        ladder: None,
        check: s.step_check.as_ref().map(|c| c.to_json().to_string()),
        wall_s: s.wall_s,
        instance_steps: s.instance_steps,
        refined: if job.cfg.step.auto_dt {
            s.refined.clone()
        } else {
            Vec::new()
        },
        tally: s
            .tally
            .as_ref()
            .map(|t| serde_json::to_string(t).unwrap_or_default()),
    };
    let d = result_dict(py, &b, &o)?;
    d.set_item("__points__", point_columns(py, job.keys(), &points)?)?;
    d.set_item("__keys__", job.keys().to_vec())?;
    d.set_item("__files__", s.files.clone())?;
    d.set_item("__notes__", s.notes.clone())?;
    Ok(d)
}
