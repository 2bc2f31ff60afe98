//! Points and results between Python (NumPy arrays, lists) and the library.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use hexsweep::PointsCsv;
use hexsweep::Summary;
use hexsweep::{key_kind, unknown_key_message, KeyKind};
use hexsweep::{Job, JobOptions};
use hexsweep::{Profile, Value};
use hexsweep::{Status, INDEX_NAMES};

use crate::config::NativeConfig;
use crate::errors::config_err;

/// The job of the given points over `config` (its `[sweep]` table, if
/// any, replaced by them); errors name the row by its position
/// (`errors::PyWords`).
pub(crate) fn points_job(
    config: &NativeConfig,
    keys: &[String],
    columns: &[Bound<'_, PyAny>],
    n: usize,
) -> PyResult<Job> {
    let table = points_table(keys, columns, n)?;
    let mut cfg = config.cfg.clone();
    cfg.sweep = None;
    let file = config.file.clone().unwrap_or_else(|| "(defaults)".into());
    Job::new(
        cfg,
        &file,
        &JobOptions {
            points: Some("points".into()),
            points_table: Some(table),
            ..JobOptions::default()
        },
    )
    .map_err(config_err)
}

/// One column of points from Python: float64 numbers, or strings.
enum Column<'a> {
    Num(PyReadonlyArray1<'a, f64>),
    Str(Vec<String>),
}

/// The error of row `row` (its position, from 0) of column `key`.
fn bad_value(key: &str, row: usize, value: impl std::fmt::Display, message: &str) -> PyErr {
    config_err(hexsweep::ConfigError::key(
        "points",
        format!("{key} (row {row})"),
        value,
        message,
    ))
}

/// The points as the library takes them: one column of values per key,
/// each of `n` rows (`columns` holds one float64 array, or one list of
/// strings for `gait.profile`, per key). Unknown and global keys, values
/// that are not finite and profiles that are not one are `ConfigError`s
/// naming the key and the row's position.
pub(crate) fn points_table(
    keys: &[String],
    columns: &[Bound<'_, PyAny>],
    n: usize,
) -> PyResult<PointsCsv> {
    let mut out = Vec::with_capacity(keys.len());
    for (k, c) in keys.iter().zip(columns) {
        let col = match c.extract::<PyReadonlyArray1<f64>>() {
            Ok(a) => Column::Num(a),
            Err(_) => Column::Str(c.extract::<Vec<String>>()?),
        };
        let kind = match key_kind(k) {
            None => {
                return Err(config_err(hexsweep::ConfigError::key(
                    "points",
                    "column",
                    k,
                    unknown_key_message(k),
                )))
            }
            Some(KeyKind::Global) => return Err(config_err(hexsweep::ConfigError::key(
                "points",
                "column",
                k,
                "a global key (sim.*) cannot vary per instance: give it in the config, or as dt=",
            ))),
            Some(kind) => kind,
        };
        out.push(column_values(k, kind, &col, n)?);
    }
    Ok(PointsCsv {
        keys: keys.to_vec(),
        columns: out,
    })
}

/// The `n` values of one column of key `k`.
fn column_values(k: &str, kind: KeyKind, col: &Column, n: usize) -> PyResult<Vec<Value>> {
    let mut values = Vec::with_capacity(n);
    match (kind, col) {
        (KeyKind::Profile, Column::Str(v)) => {
            for (row, s) in v.iter().enumerate().take(n) {
                let p = Profile::parse(s.trim_matches('"'))
                    .ok_or_else(|| bad_value(k, row, s, "expected \"cycloid\" or \"sinusoid\""))?;
                values.push(Value::Profile(p));
            }
        }
        (KeyKind::Profile, Column::Num(_)) => {
            return Err(bad_value(
                k,
                0,
                "a number",
                "expected \"cycloid\" or \"sinusoid\"",
            ))
        }
        (_, Column::Num(a)) => {
            let a = a.as_array();
            for (row, &x) in a.iter().enumerate().take(n) {
                if !x.is_finite() {
                    return Err(bad_value(k, row, x, "must be finite"));
                }
                values.push(Value::Num(x));
            }
        }
        (_, Column::Str(v)) => {
            let s = v.first().map_or("", |s| s.as_str());
            return Err(bad_value(k, 0, s, "expected a number"));
        }
    }
    if values.len() != n {
        return Err(bad_value(
            k,
            values.len(),
            "(missing)",
            "fewer rows than the other columns",
        ));
    }
    Ok(values)
}

/// What a run gives Python (`result_dict`).
pub(crate) struct Outcome<'a> {
    pub(crate) summary: &'a Summary,
    /// The engine's kind (`cpu`, `gpu`, `reference`), name and arithmetic.
    pub(crate) kind: Option<&'static str>,
    pub(crate) backend: String,
    pub(crate) f32: bool,
    /// The warnings told during the run, as (kind, message).
    pub(crate) warnings: Vec<(String, String)>,
}

/// The refinement's columns of results.csv (`dt`, `instance_steps` where
/// every row knows its work, `accuracy`, `err_est`, `err_index`,
/// `nonconv`, `dt_needed`, each index's `<index>_verdict` and
/// `<index>_err`), for a refined run.
pub(crate) fn evidence_columns(d: &Bound<'_, PyDict>, rows: &[hexsweep::Refined]) -> PyResult<()> {
    let py = d.py();
    let ev: Vec<_> = rows.iter().map(|r| r.evidence).collect();
    d.set_item(
        "dt",
        PyArray1::from_vec(py, rows.iter().map(|r| r.dt).collect()),
    )?;
    if let Some(work) = rows
        .iter()
        .map(|r| r.instance_steps)
        .collect::<Option<Vec<u64>>>()
    {
        d.set_item("instance_steps", PyArray1::from_vec(py, work))?;
    }
    let text = |f: &dyn Fn(&hexsweep::Evidence) -> String| -> Vec<String> {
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
    d.set_item("nonconv", text(&|e| e.erratic_names().join(" ")))?;
    let number = |f: &dyn Fn(&hexsweep::Evidence) -> Option<f64>| -> Vec<f64> {
        ev.iter()
            .map(|e| e.as_ref().and_then(f).unwrap_or(f64::NAN))
            .collect()
    };
    d.set_item(
        "dt_needed",
        PyArray1::from_vec(py, number(&|e| e.dt_needed)),
    )?;
    // each index's verdict and estimate (results.csv's `<index>_verdict`, `<index>_err`)
    for (k, name) in INDEX_NAMES.iter().enumerate() {
        let verdict = text(&|e| e.indices[k].verdict.as_str().to_string());
        d.set_item(format!("{name}_verdict"), verdict)?;
        let err = PyArray1::from_vec(py, number(&|e| e.indices[k].err));
        d.set_item(format!("{name}_err"), err)?;
    }
    Ok(())
}

pub(crate) fn status_code(s: Status) -> u8 {
    match s {
        Status::Ok => 0,
        Status::Diverged => 1,
        Status::Fallen => 2,
    }
}

/// The per-instance columns of results.csv (after `id` and the keys), as
/// NumPy arrays (status as codes 0 ok, 1 diverged, 2 fallen), and
/// `__attrs__` (`summary_attrs`), `__warnings__`, `__manifest__` (JSON).
pub(crate) fn result_dict<'py>(py: Python<'py>, out: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let s = out.summary;
    let d = PyDict::new(py);
    for (c, name) in INDEX_NAMES.iter().enumerate() {
        let v: Vec<f64> = s
            .results
            .iter()
            .map(|r| r.indices.map(|ix| ix.to_array()[c]).unwrap_or(f64::NAN))
            .collect();
        d.set_item(*name, PyArray1::from_vec(py, v))?;
    }
    let codes: Vec<u8> = s.results.iter().map(|r| status_code(r.status)).collect();
    d.set_item("status", PyArray1::from_vec(py, codes))?;
    let stopped: Vec<f64> = s
        .results
        .iter()
        .map(|r| r.stopped_at.unwrap_or(f64::NAN))
        .collect();
    d.set_item("stopped_at", PyArray1::from_vec(py, stopped))?;
    let clear: Vec<f64> = s
        .results
        .iter()
        .map(|r| match r.min_clearance.is_finite() {
            true => r.min_clearance,
            false => f64::NAN,
        })
        .collect();
    d.set_item("min_clearance", PyArray1::from_vec(py, clear))?;
    if s.refined.iter().any(|r| r.evidence.is_some()) {
        evidence_columns(&d, &s.refined)?;
    }
    record_into(&d, out)?;
    Ok(d)
}

/// A run's record without its rows (`sweep(..., frame=False)`: a run that
/// kept no results): `__attrs__`, `__manifest__`, `__warnings__`.
pub(crate) fn record_dict<'py>(py: Python<'py>, out: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    record_into(&d, out)?;
    Ok(d)
}

fn record_into(d: &Bound<'_, PyDict>, out: &Outcome) -> PyResult<()> {
    let s = out.summary;
    d.set_item("__attrs__", summary_attrs(d.py(), out)?)?;
    let manifest = serde_json::to_value(&s.manifest).unwrap_or_default();
    d.set_item("__manifest__", manifest.to_string())?;
    d.set_item("__warnings__", out.warnings.clone())?;
    Ok(())
}

/// The run's summary for `df.attrs`: flat, a few hundred bytes (pandas
/// copies attrs with every derived frame): the engine, its arithmetic, the
/// step (or the range of the rows' steps), the counts of statuses and
/// verdicts, the wall times (the checks included) and the throughput. The
/// full record is the manifest (`last_run()`, `full_record=True`).
fn summary_attrs<'py>(py: Python<'py>, out: &Outcome) -> PyResult<Bound<'py, PyDict>> {
    let s = out.summary;
    let a = PyDict::new(py);
    a.set_item("backend", out.kind)?;
    a.set_item("engine", &out.backend)?;
    a.set_item("precision", if out.f32 { "f32" } else { "f64" })?;
    a.set_item("dt", s.manifest.dt)?;
    let (lo, hi) = step_range(s);
    a.set_item("dt_min", lo)?;
    a.set_item("dt_max", hi)?;
    a.set_item("instances", s.manifest.instances)?;
    a.set_item(
        "ok",
        s.manifest.instances - s.manifest.diverged - s.manifest.fallen,
    )?;
    a.set_item("diverged", s.manifest.diverged)?;
    a.set_item("fallen", s.manifest.fallen)?;
    if s.manifest.dt.is_none() {
        for acc in hexsweep::Accuracy::ALL {
            a.set_item(acc.as_str(), verdict_count(s, acc))?;
        }
        // the (row, index) pairs of the rows with values, and those within rtol
        if let Some(t) = &s.tally {
            let (pairs, within) = t.pairs();
            a.set_item("pairs", pairs)?;
            a.set_item("pairs_within_rtol", within)?;
        }
    }
    a.set_item(
        "step_check_converged",
        s.step_check.as_ref().map(|c| c.converged),
    )?;
    a.set_item(
        "verify_within_tolerance",
        s.verify.as_ref().map(|v| v.within_tolerance),
    )?;
    a.set_item("warnings", out.warnings.len())?;
    // the whole call: the chunks, the step check, the spot checks, the outputs
    a.set_item("wall_s", s.total_wall_s)?;
    a.set_item("compute_wall_s", s.manifest.wall_s)?;
    a.set_item("instance_steps", s.manifest.instance_steps)?;
    a.set_item(
        "instance_steps_per_s",
        s.manifest.instance_steps_run as f64 / s.total_wall_s.max(1e-9),
    )?;
    Ok(a)
}

/// The rows' steps, lowest and highest: the run's fixed step; of a
/// refined run, over its rows (or, when it kept none, over the steps its
/// tally reports rows at).
fn step_range(s: &Summary) -> (Option<f64>, Option<f64>) {
    if let Some(dt) = s.manifest.dt {
        return (Some(dt), Some(dt));
    }
    let dts: Vec<f64> = match (s.refined.is_empty(), &s.tally) {
        (true, Some(t)) => t
            .levels
            .iter()
            .filter(|l| l.reported > 0)
            .map(|l| l.dt)
            .collect(),
        _ => s.refined.iter().map(|r| r.dt).collect(),
    };
    let lo = dts.iter().copied().reduce(f64::min);
    (lo, dts.into_iter().reduce(f64::max))
}

/// The rows of verdict `acc`: over the rows kept, or (a run that kept
/// none) as its tally counts them.
fn verdict_count(s: &Summary, acc: hexsweep::Accuracy) -> u64 {
    use hexsweep::Accuracy;
    match (s.refined.is_empty(), &s.tally) {
        (true, Some(t)) => match acc {
            Accuracy::WithinRtol => t.within_rtol,
            Accuracy::NeedsFinerStep => t.needs_finer_step,
            Accuracy::Erratic => t.erratic,
        },
        _ => s
            .refined
            .iter()
            .filter(|r| r.evidence.is_some_and(|e| e.accuracy == acc))
            .count() as u64,
    }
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
