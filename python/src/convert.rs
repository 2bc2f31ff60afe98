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
