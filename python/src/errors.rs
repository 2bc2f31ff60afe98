//! The library's errors as Python exceptions, by their variant: bad input
//! is `ConfigError` (a `ValueError`), an integrity refusal
//! `IntegrityError`, Ctrl-C `KeyboardInterrupt`, anything else
//! `RuntimeError`; each message in Python's words (`PyWords`: the
//! arguments it names as this package's parameters, such as
//! `resume=True`, an instance as a row).

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use hexsweep::{Arg, Error, SimError, Words};

// the module Python reports (`hexsweep.ConfigError`, as it is imported)
create_exception!(
    hexsweep,
    ConfigError,
    PyValueError,
    "A bad configuration, key or value: the message is the hexsweep CLI's one-line message, in Python's words."
);
create_exception!(
    hexsweep,
    IntegrityError,
    PyRuntimeError,
    "An output folder in use by another run, or holding a foreign or corrupt output; nothing was changed."
);

/// Python's words for what the library's messages name: an argument as
/// the parameter of this package that gives it (`overrides` for the
/// command line's overrides), an instance of a run as the row at its
/// position.
pub(crate) struct PyWords;

/// The parameter's name in Python (the command line's own, in Python's
/// spelling, for the arguments only the command line takes).
fn parameter(a: Arg) -> &'static str {
    match a {
        Arg::Set => "overrides",
        Arg::AllowMixed => "allow_mixed",
        Arg::SweepDt => "sweep_dt",
        Arg::OutputFormat => "output_format",
        a => a.name(),
    }
}

impl Words for PyWords {
    fn arg(&self, a: Arg) -> String {
        match a {
            Arg::Resume | Arg::Force => format!("{}=True", parameter(a)),
            // a remedy of the command line alone: Python's sweep mixes no
            // engines
            Arg::AllowMixed => "the command line's allow-mixed option".into(),
            a => parameter(a).into(),
        }
    }
    fn arg_value(&self, a: Arg, value: &str) -> String {
        match a {
            Arg::Points | Arg::Backend | Arg::Precision | Arg::Out | Arg::OutputFormat => {
                format!("{}={value:?}", parameter(a))
            }
            Arg::Chunk | Arg::Threads => format!("{}={value}", parameter(a)),
            a => format!("{} {value}", parameter(a)),
        }
    }
    fn instance(&self, i: usize) -> String {
        format!("row {i}")
    }
}

/// How Python's messages name each argument of the library's messages:
/// (its neutral name, as given, with the value `V`), for the tests.
#[pyfunction]
pub(crate) fn arg_words() -> Vec<(&'static str, String, String)> {
    Arg::ALL
        .iter()
        .map(|&a| (a.name(), PyWords.arg(a), PyWords.arg_value(a, "V")))
        .collect()
}

pub(crate) fn config_err(e: hexsweep::ConfigError) -> PyErr {
    // one line, as the CLI prints it after `error: `, in Python's words
    ConfigError::new_err(hexsweep::one_line(&e.render(&PyWords)))
}

pub(crate) fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::Config(c) => config_err(c),
        SimError::Stopped => PyKeyboardInterrupt::new_err("stopped (Ctrl-C)"),
        other => PyRuntimeError::new_err(other.render(&PyWords)),
    }
}

/// The Python exception of each kind of library error.
enum Class {
    Config,
    Integrity,
    Interrupt,
    Runtime,
}

/// The exception class of an error, by its variant (a `Context` by the
/// error it wraps).
fn class_of(e: &Error) -> Class {
    match e {
        Error::Config(_) | Error::Sim(SimError::Config(_)) | Error::Input { .. } => Class::Config,
        Error::Integrity(_) => Class::Integrity,
        Error::Interrupted { .. } | Error::Sim(SimError::Stopped) => Class::Interrupt,
        Error::Context { source, .. } => class_of(source),
        Error::Sim(_)
        | Error::Io { .. }
        | Error::Output { .. }
        | Error::Occupied { .. }
        | Error::Plot(_)
        | Error::Resume(_)
        | Error::AlreadyComplete(_)
        | Error::Declined(_) => Class::Runtime,
    }
}

/// The library's error as a Python exception, by its variant: bad input
/// is `ConfigError`, an integrity refusal `IntegrityError`, Ctrl-C
/// `KeyboardInterrupt`, anything else `RuntimeError`.
pub(crate) fn run_err(e: Error) -> PyErr {
    match e {
        Error::Config(c) => config_err(c),
        Error::Sim(s) => sim_err(s),
        e => {
            let m = e.render(&PyWords);
            match class_of(&e) {
                Class::Config => ConfigError::new_err(m),
                Class::Integrity => IntegrityError::new_err(m),
                Class::Interrupt => PyKeyboardInterrupt::new_err(m),
                Class::Runtime => PyRuntimeError::new_err(m),
            }
        }
    }
}
