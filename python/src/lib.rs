//! hexsweep._native: the PyO3 layer under the `hexsweep` Python package.
//! It calls the library (never the binary); the package's Python code turns
//! what it returns into DataFrames.
//!
//! `config`: the `NativeConfig` class and the keys; `convert`: points and
//! results between Python (NumPy) and the library; `engine`: the backends
//! and a call into the library on a thread of its own (Ctrl-C, progress,
//! warnings); `run`, `simulate`, `sweep`, `traces` and `serve`: the
//! functions of those names; `folder`: a finished folder, verified.
//! Every sweep goes through the library's one pipeline (`hexsweep::run`).

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use hexsweep::{INDEX_NAMES, INDEX_UNITS};

use errors::{ConfigError, IntegrityError};

mod config;
mod convert;
mod engine;
mod errors;
mod folder;
mod run;
mod serve;
mod simulate;
mod sweep;
mod traces;

/// The GPU adapters wgpu finds, as JSON (as `hexsweep info --json`).
#[pyfunction]
fn adapters_json(py: Python<'_>) -> PyResult<String> {
    engine::probed();
    let a = py.detach(hexsweep::list_adapters);
    serde_json::to_string(&a).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("IntegrityError", m.py().get_type::<IntegrityError>())?;
    m.add_class::<config::NativeConfig>()?;
    m.add_class::<engine::Engine>()?;
    m.add_class::<serve::Server>()?;
    m.add_class::<folder::ResultsReader>()?;
    m.add_function(wrap_pyfunction!(engine::probe_count, m)?)?;
    m.add_function(wrap_pyfunction!(config::keys, m)?)?;
    m.add_function(wrap_pyfunction!(config::resembled_key, m)?)?;
    m.add_function(wrap_pyfunction!(config::key_labels, m)?)?;
    m.add_function(wrap_pyfunction!(adapters_json, m)?)?;
    m.add_function(wrap_pyfunction!(errors::arg_words, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::estimate, m)?)?;
    m.add_function(wrap_pyfunction!(run::sample_rows, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(folder::finished, m)?)?;
    m.add_function(wrap_pyfunction!(traces::traces, m)?)?;
    m.add_function(wrap_pyfunction!(serve::serve, m)?)?;
    m.add_function(wrap_pyfunction!(serve::serve_frame, m)?)?;
    m.add("INDEX_NAMES", INDEX_NAMES.to_vec())?;
    // (name, symbol, unit) per index, in the order of INDEX_NAMES
    let units: Vec<(&str, &str, &str)> = INDEX_NAMES
        .iter()
        .zip(INDEX_UNITS)
        .map(|(n, (s, u))| (*n, s, u))
        .collect();
    m.add("INDEX_UNITS", units)?;
    m.add("TRACE_COLUMNS", hexsweep::trace_header())?;
    Ok(())
}
