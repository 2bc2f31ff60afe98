//! `simulate`: one robot on the reference.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::INDEX_NAMES;

use crate::config::NativeConfig;
use crate::errors::sim_err;

/// One robot on the reference: the indices, status, stopped_at and
/// min_clearance, and with `trace_every` its trace (header, rows).
#[pyfunction]
#[pyo3(signature = (config, trace_every=None))]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    config: &NativeConfig,
    trace_every: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config.cfg.clone();
    let start = Instant::now();
    let mut ladder = None;
    if cfg.step.auto_dt {
        let b = hexsweep::ReferenceBackend;
        let s = hexsweep::RefineSettings::new(&cfg.step, false);
        let r = py
            .detach(|| hexsweep::refine_one(&b, &cfg.params, &cfg.sim, &s))
            .map_err(sim_err)?;
        cfg.sim.dt = r.dt;
        ladder = Some(hexsweep::describe_one(&r, &s));
    }
    let every = trace_every.map(|e| e.max(1));
    let stop = AtomicBool::new(false);
    let (r, rows) = py.detach(|| {
        let mut rows: Vec<f64> = Vec::new();
        let r = hexsweep::simulate_observed(&cfg.params, &cfg.sim, |rec| {
            if let Some(e) = every {
                if rec.k % e == 0 {
                    rows.extend(
                        hexsweep::trace_row(rec)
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
        let header = hexsweep::trace_header();
        let w = header.len();
        let m = rows.len() / w;
        let arr = PyArray1::from_vec(py, rows).reshape([m, w])?;
        let arr: Bound<'py, PyArray2<f64>> = arr;
        d.set_item("trace_columns", header)?;
        d.set_item("trace", arr)?;
    }
    Ok(d)
}
