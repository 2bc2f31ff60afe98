//! hexsweep._native: the PyO3 layer under the `hexsweep` Python package.
//! It calls the library (never the binary); the package's Python code turns
//! what it returns into DataFrames.
//!
//! `config`: the `NativeConfig` class and the keys; `convert`: points and
//! results between Python (NumPy) and the library; `engine`: the backends
//! and a call into the library on a thread of its own (Ctrl-C, progress,
//! warnings); `run`, `simulate` and `sweep`: the functions of those names.
//! Every sweep goes through the library's one pipeline (`hexsweep::run`).

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use hexsweep::Error;
use hexsweep::INDEX_NAMES;

mod config;
mod convert;
mod engine;
mod run;
mod simulate;
mod sweep;

create_exception!(
    _native,
    ConfigError,
    PyValueError,
    "A bad configuration, key or value: the message is the hexsweep CLI's one-line message."
);
create_exception!(
    _native,
    IntegrityError,
    PyRuntimeError,
    "An output folder in use by another run, or holding a foreign or corrupt output; nothing was changed."
);

pub(crate) fn config_err(e: hexsweep::ConfigError) -> PyErr {
    // one line, as the CLI prints it after `error: `
    ConfigError::new_err(hexsweep::error::one_line(&e.to_string()))
}

pub(crate) fn sim_err(e: hexsweep::SimError) -> PyErr {
    match e {
        hexsweep::SimError::Config(c) => config_err(c),
        other => PyRuntimeError::new_err(other.to_string()),
    }
}

/// The library's error as a Python exception, by its exit status: bad
/// input is `ConfigError`, an integrity refusal `IntegrityError`, Ctrl-C
/// `KeyboardInterrupt`, anything else `RuntimeError`.
pub(crate) fn run_err(e: Error) -> PyErr {
    match e {
        Error::Config(c) => config_err(c),
        Error::Sim(s) => sim_err(s),
        e => match e.exit_code() {
            2 => ConfigError::new_err(e.to_string()),
            3 => IntegrityError::new_err(e.to_string()),
            130 => PyKeyboardInterrupt::new_err(e.to_string()),
            _ => PyRuntimeError::new_err(e.to_string()),
        },
    }
}

/// The GPU adapters wgpu finds, as JSON (as `hexsweep info --json`).
#[pyfunction]
fn adapters_json(py: Python<'_>) -> PyResult<String> {
    engine::probed();
    let a = py.detach(hexsweep::backend::gpu::list_adapters);
    serde_json::to_string(&a).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("IntegrityError", m.py().get_type::<IntegrityError>())?;
    m.add_class::<config::NativeConfig>()?;
    m.add_class::<engine::Engine>()?;
    m.add_function(wrap_pyfunction!(engine::probe_count, m)?)?;
    m.add_function(wrap_pyfunction!(config::keys, m)?)?;
    m.add_function(wrap_pyfunction!(adapters_json, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add("INDEX_NAMES", INDEX_NAMES.to_vec())?;
    Ok(())
}
