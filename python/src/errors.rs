//! The library's errors as Python exceptions: bad input is `ConfigError`
//! (a `ValueError`), an integrity refusal `IntegrityError`, Ctrl-C
//! `KeyboardInterrupt`, anything else `RuntimeError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use hexsweep::Error;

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

/// The command line's words in a message and their Python equivalents
/// (longest first, so that `--no-step-check` is not read as a prefix).
const PYTHON_WORDS: &[(&str, &str)] = &[
    ("--no-step-check", "step_check=False"),
    ("--precision", "precision="),
    ("--backend", "backend="),
    ("--threads", "threads="),
    ("--resume", "resume=True"),
    ("--points", "points="),
    ("--verify", "verify="),
    ("--force", "force=True"),
    ("--chunk", "chunk="),
    ("--set", "overrides"),
    ("--dt", "dt="),
    // an instance of a run from Python is the row at that position
    ("(instance ", "(row "),
];

/// A library message in Python's words: argument names for the command
/// line's flags, rows for instances.
#[pyfunction]
pub(crate) fn python_words(message: &str) -> String {
    let mut m = message.to_string();
    for (cli, py) in PYTHON_WORDS {
        m = m.replace(cli, py);
    }
    m
}

pub(crate) fn config_err(e: hexsweep::ConfigError) -> PyErr {
    // one line, as the CLI prints it after `error: `, in Python's words
    ConfigError::new_err(python_words(&hexsweep::one_line(&e.to_string())))
}

pub(crate) fn sim_err(e: hexsweep::SimError) -> PyErr {
    match e {
        hexsweep::SimError::Config(c) => config_err(c),
        hexsweep::SimError::Stopped => PyKeyboardInterrupt::new_err("stopped (Ctrl-C)"),
        other => PyRuntimeError::new_err(python_words(&other.to_string())),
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
            2 => ConfigError::new_err(python_words(&e.to_string())),
            3 => IntegrityError::new_err(python_words(&e.to_string())),
            130 => PyKeyboardInterrupt::new_err(python_words(&e.to_string())),
            _ => PyRuntimeError::new_err(python_words(&e.to_string())),
        },
    }
}
