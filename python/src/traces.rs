//! `traces`: the time series of many robots at once, each bit for bit the
//! trace `simulate` gives of it alone.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::RefineSettings;
use hexsweep::{human_bytes, memory_limit};
use hexsweep::{record_many, Recording, Trace};

use crate::config::NativeConfig;
use crate::convert::points_job;
use crate::convert::{evidence_columns, status_code};
use crate::engine::{detached, Engine};
use crate::errors::{sim_err, ConfigError};
use crate::simulate::count;

/// The traces of the given points (one column per key, `n` rows), every
/// `every`-th step of the trace columns at `columns` (positions in the
/// trace header): `data` of shape (n, times, len(columns)), NaN after an
/// instance's last kept step; `rows` (kept steps per instance), `dt`,
/// `status`, `stopped_at` per instance; `time` (s) when every instance has
/// the same step. Computed on the f64 reference stepping (as `simulate`,
/// whatever the engine), the instances in parallel on the engine's
/// `threads`; Ctrl-C answered within about a millisecond.
#[pyfunction]
#[pyo3(signature = (engine, config, keys, columns, n, every, trace_columns))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn traces<'py>(
    py: Python<'py>,
    engine: &Engine,
    config: &NativeConfig,
    keys: Vec<String>,
    columns: Vec<Bound<'py, PyAny>>,
    n: usize,
    every: u64,
    trace_columns: Vec<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let every = count("every", every)?;
    if let Some(&c) = trace_columns.iter().find(|&&c| c >= hexsweep::TRACE_WIDTH) {
        return Err(ConfigError::new_err(format!(
            "columns: position {c} is past the trace's {} columns",
            hexsweep::TRACE_WIDTH
        )));
    }
    let job = points_job(config, &keys, &columns, n)?;
    let ex = &job.expanded;
    let width = trace_columns.len().max(1);
    // kept steps at the first step tried (the least of a refined run)
    let kept = ex.stats.instance_steps / every + ex.len() as u64;
    let bytes = kept.saturating_mul(width as u64 * 16);
    if let Some(limit) = memory_limit().filter(|&l| bytes > l / 2) {
        return Err(ConfigError::new_err(format!(
            "traces: {} for {} instances every {every} steps, more than half of the {} available: raise every= or choose fewer columns=",
            human_bytes(bytes),
            ex.len(),
            human_bytes(limit)
        )));
    }
    let refine = job
        .cfg
        .step
        .auto_dt
        .then(|| RefineSettings::new(&job.cfg.step, false));
    let instances = ex.instances(0..ex.len());
    let how = Recording {
        every,
        columns: &trace_columns,
        threads: engine.threads,
        stop: Some(engine.stop.clone()),
    };
    let (got, _) = detached(py, &engine.stop, None, |_| {
        record_many(&instances, &ex.sim, refine.as_ref(), &how)
    })?;
    let got = got.map_err(sim_err)?;
    let d = traces_dict(py, &got, every, trace_columns.len())?;
    verdicts(&d, &got, refine.as_ref())?;
    Ok(d)
}

/// A refined call's verdicts (`sim.dt = "auto"`): each robot's `accuracy`,
/// `err_est`, `err_index`, `nonconv` (as a sweep's rows), and in
/// `__warnings__` the `unreliable` warning `simulate` gives, naming the
/// rows whose refinement ended not within `sim.rtol`.
fn verdicts(d: &Bound<'_, PyDict>, got: &[Trace], refine: Option<&RefineSettings>) -> PyResult<()> {
    let mut warnings: Vec<(&str, String)> = Vec::new();
    if let Some(s) = refine {
        let rows: Vec<hexsweep::Refined> = got
            .iter()
            .map(|t| hexsweep::Refined {
                result: t.result,
                dt: t.dt,
                evidence: t.evidence,
                instance_steps: None,
            })
            .collect();
        evidence_columns(d, &rows)?;
        let bad: Vec<usize> = (0..got.len())
            .filter(|&i| {
                got[i]
                    .evidence
                    .is_some_and(|e| e.accuracy != hexsweep::Accuracy::WithinRtol)
            })
            .collect();
        if !bad.is_empty() {
            let mut named: Vec<String> = bad.iter().take(8).map(|i| i.to_string()).collect();
            if bad.len() > 8 {
                named.push("...".into());
            }
            warnings.push((
                "unreliable",
                format!(
                    "traces: {} of {} robots (rows {}) not within sim.rtol = {} on every index (see accuracy, and each index's <index>_verdict and <index>_err)",
                    bad.len(),
                    got.len(),
                    named.join(", "),
                    hexsweep::percent(s.rtol)
                ),
            ));
        }
    }
    d.set_item("__warnings__", warnings)?;
    Ok(())
}

/// The traces as the dict `traces` returns.
fn traces_dict<'py>(
    py: Python<'py>,
    got: &[Trace],
    every: u64,
    width: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let n = got.len();
    let times = got.iter().map(|t| t.rows).max().unwrap_or(0);
    let mut data = vec![f64::NAN; n * times * width];
    for (i, t) in got.iter().enumerate() {
        let at = i * times * width;
        data[at..at + t.data.len()].copy_from_slice(&t.data);
    }
    let d = PyDict::new(py);
    let arr = PyArray1::from_vec(py, data).reshape([n, times, width])?;
    d.set_item("data", arr)?;
    let rows: Vec<u64> = got.iter().map(|t| t.rows as u64).collect();
    d.set_item("rows", PyArray1::from_vec(py, rows))?;
    let dts: Vec<f64> = got.iter().map(|t| t.dt).collect();
    // the step's times exactly as a trace's `t` (k·dt), when one step serves all
    let shared = dts.first().filter(|&&dt| dts.iter().all(|&x| x == dt));
    let time = shared.map(|&dt| {
        let t: Vec<f64> = (0..times as u64).map(|j| (j * every) as f64 * dt).collect();
        PyArray1::from_vec(py, t)
    });
    d.set_item("time", time)?;
    d.set_item("dt", PyArray1::from_vec(py, dts))?;
    let codes: Vec<u8> = got.iter().map(|t| status_code(t.result.status)).collect();
    d.set_item("status", PyArray1::from_vec(py, codes))?;
    let stopped: Vec<f64> = got
        .iter()
        .map(|t| t.result.stopped_at.unwrap_or(f64::NAN))
        .collect();
    d.set_item("stopped_at", PyArray1::from_vec(py, stopped))?;
    d.set_item("header", hexsweep::trace_header())?;
    Ok(d)
}
