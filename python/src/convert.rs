//! Points and results between Python (NumPy arrays, lists) and the library.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::model::keys::{key_kind, KeyKind};
use hexsweep::model::params::Value;
use hexsweep::{InstanceResult, Status, INDEX_NAMES};

use crate::run::SyncBackend;

/// Formats a number as the points CSV carries it (a round trip).
pub(crate) fn fmt_num(x: f64) -> String {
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
pub(crate) fn points_text(
    keys: &[String],
    columns: &[Bound<'_, PyAny>],
    n: usize,
) -> PyResult<String> {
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
pub(crate) fn points_csv(
    keys: Vec<String>,
    columns: Vec<Bound<'_, PyAny>>,
    n: usize,
) -> PyResult<String> {
    points_text(&keys, &columns, n)
}

/// What a chunked run returns.
pub(crate) struct Outcome {
    pub(crate) results: Vec<InstanceResult>,
    pub(crate) dt: f64,
    pub(crate) ladder: Option<String>,
    /// The step check (JSON, as manifest.json's `step_check`).
    pub(crate) check: Option<String>,
    pub(crate) wall_s: f64,
    pub(crate) instance_steps: u64,
    /// `sim.dt = "auto"`: each row's step and evidence (empty otherwise).
    pub(crate) refined: Vec<hexsweep::sweep::refine::Refined>,
    /// The refinement's tally (JSON, as manifest.json's `dt_auto`).
    pub(crate) tally: Option<String>,
}

/// The refinement's columns of results.csv (`dt`, `accuracy`, `err_est`,
/// `err_index`, `nonconv`), for a refined run.
fn evidence_columns(
    d: &Bound<'_, PyDict>,
    rows: &[hexsweep::sweep::refine::Refined],
) -> PyResult<()> {
    let py = d.py();
    let ev: Vec<_> = rows.iter().map(|r| r.evidence).collect();
    d.set_item(
        "dt",
        PyArray1::from_vec(py, rows.iter().map(|r| r.dt).collect()),
    )?;
    let text = |f: &dyn Fn(&hexsweep::sweep::refine::Evidence) -> String| -> Vec<String> {
        ev.iter()
            .map(|e| e.as_ref().map(f).unwrap_or_default())
            .collect()
    };
    d.set_item("accuracy", text(&|e| e.accuracy.as_str().to_string()))?;
    let est: Vec<f64> = ev
        .iter()
        .map(|e| e.and_then(|e| e.err_est).unwrap_or(f64::NAN))
        .collect();
    d.set_item("err_est", PyArray1::from_vec(py, est))?;
    d.set_item(
        "err_index",
        text(&|e| match e.err_index {
            Some(k) => INDEX_NAMES[k as usize].to_string(),
            None if e.status_changed => "status".into(),
            None => String::new(),
        }),
    )?;
    d.set_item("nonconv", text(&|e| e.non_convergent_names().join(" ")))?;
    Ok(())
}

pub(crate) fn status_code(s: Status) -> u8 {
    match s {
        Status::Ok => 0,
        Status::Diverged => 1,
        Status::Fallen => 2,
    }
}

/// The per-instance columns of results.csv (after `id` and the keys).
pub(crate) fn result_dict<'py>(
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
    if out.refined.iter().any(|r| r.evidence.is_some()) {
        evidence_columns(&d, &out.refined)?;
    }
    let attrs = PyDict::new(py);
    attrs.set_item("backend", backend.describe())?;
    attrs.set_item("f32", backend.is_f32())?;
    if out.refined.is_empty() {
        attrs.set_item("dt", out.dt)?;
    } else {
        attrs.set_item("dt", py.None())?;
    }
    attrs.set_item("wall_s", out.wall_s)?;
    attrs.set_item("instances", n)?;
    attrs.set_item("instance_steps", out.instance_steps)?;
    attrs.set_item(
        "instance_steps_per_s",
        out.instance_steps as f64 / out.wall_s.max(1e-9),
    )?;
    attrs.set_item("step_ladder", out.ladder.clone())?;
    for (name, json) in [("step_check", &out.check), ("dt_auto", &out.tally)] {
        match json {
            Some(c) => {
                let v = py.import("json")?.call_method1("loads", (c.as_str(),))?;
                attrs.set_item(name, v)?;
            }
            None => attrs.set_item(name, py.None())?,
        }
    }
    d.set_item("__attrs__", attrs)?;
    Ok(d)
}

/// Points of a finished or in-memory sweep as columns: float64 arrays, or
/// lists of strings for `gait.profile`.
pub(crate) fn point_columns<'py>(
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
