//! `simulate`: one robot on the reference, and its trace.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::Recorder;
use hexsweep::INDEX_NAMES;
use hexsweep::{simulate_until, ReferenceBackend};

use crate::config::NativeConfig;
use crate::engine::detached;
use crate::errors::{sim_err, ConfigError};

/// A count given from Python (`trace_every`, `every`): 1 or more.
pub(crate) fn count(name: &str, v: u64) -> PyResult<u64> {
    match v {
        0 => Err(ConfigError::new_err(format!(
            "{name}=0: expected a whole number of steps, 1 or more"
        ))),
        v => Ok(v),
    }
}

/// One robot on the reference: the indices, status, stopped_at and
/// min_clearance, `__warnings__` (the CLI's: the stability limit, an
/// unreliable refinement), and with `trace_every` its trace. Ctrl-C
/// stops it within about a millisecond of the reference's work
/// (KeyboardInterrupt), the refinement of `sim.dt = "auto"` too.
#[pyfunction]
#[pyo3(signature = (config, trace_every=None))]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    config: &NativeConfig,
    trace_every: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let every = trace_every.map(|e| count("trace_every", e)).transpose()?;
    let mut cfg = config.cfg.clone();
    let start = Instant::now();
    let stop = Arc::new(AtomicBool::new(false));
    let reference = ReferenceBackend::new();
    let columns: Vec<usize> = (0..hexsweep::TRACE_WIDTH).collect();
    let mut warnings: Vec<(&str, String)> = Vec::new();
    let params = std::slice::from_ref(&cfg.params);
    let warning = match cfg.step.auto_dt {
        true => hexsweep::auto_batch_warning(params, cfg.step.finest_dt()),
        false => hexsweep::batch_warning(params, cfg.sim.dt),
    };
    if let Some(w) = warning {
        warnings.push(("stability_limit", w));
    }
    let ((r, ladder, data), _) = detached(py, &stop, None, |_| {
        let mut ladder = None;
        if cfg.step.auto_dt {
            let s = hexsweep::RefineSettings::new(&cfg.step, false);
            let r = hexsweep::refine_one(&reference, &cfg.params, &cfg.sim, &s, Some(&*stop))?;
            cfg.sim.dt = r.dt;
            ladder = Some((hexsweep::describe_one(&r, &s), r.evidence));
            if r.evidence
                .is_some_and(|e| e.accuracy != hexsweep::Accuracy::WithinRtol)
            {
                warnings.push((
                    "unreliable",
                    format!(
                        "not within sim.rtol = {} on every index: each index has its verdict and estimate in the result (<index>_verdict, <index>_err; step_ladder says which)",
                        hexsweep::percent(s.rtol)
                    ),
                ));
            }
        }
        let mut rec = Recorder::new(every.unwrap_or(u64::MAX), &columns);
        let r = simulate_until(&cfg.params, &cfg.sim, Some(&*stop), |s| {
            if every.is_some() {
                rec.observe(s)
            }
        })?;
        Ok((r, ladder, rec.data))
    })
    .and_then(|(r, seen)| Ok((r.map_err(sim_err)?, seen)))?;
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
    d.set_item("step_ladder", ladder.as_ref().map(|l| l.0.clone()))?;
    // "auto": the verdict of the row and of each index, with its estimate
    if let Some(e) = ladder.and_then(|l| l.1) {
        d.set_item("accuracy", e.accuracy.as_str())?;
        d.set_item("dt_needed", e.dt_needed.unwrap_or(f64::NAN))?;
        for (name, ie) in INDEX_NAMES.iter().zip(&e.indices) {
            d.set_item(format!("{name}_verdict"), ie.verdict.as_str())?;
            d.set_item(format!("{name}_err"), ie.err.unwrap_or(f64::NAN))?;
        }
    }
    d.set_item("__warnings__", warnings)?;
    if every.is_some() {
        let m = data.len() / hexsweep::TRACE_WIDTH;
        let arr = PyArray1::from_vec(py, data).reshape([m, hexsweep::TRACE_WIDTH])?;
        d.set_item("trace_columns", hexsweep::trace_header())?;
        d.set_item("trace", arr)?;
    }
    Ok(d)
}
