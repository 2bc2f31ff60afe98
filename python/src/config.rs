//! The `NativeConfig` class and the library's config keys.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use hexsweep::{Arg, Value};
use hexsweep::{KeyKind, KEYS};

use crate::errors::{config_err, ConfigError};

/// A configuration: the library's `Config` and the file it came from.
#[pyclass(name = "NativeConfig", module = "hexsweep._native")]
#[derive(Clone)]
pub struct NativeConfig {
    pub(crate) cfg: hexsweep::Config,
    pub(crate) file: Option<String>,
}

fn value_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Num(x) => x.into_pyobject(py)?.into_any(),
        Value::Profile(p) => p.as_str().into_pyobject(py)?.into_any(),
    })
}

#[pymethods]
impl NativeConfig {
    /// The defaults (the paper's robot).
    #[new]
    fn new() -> Self {
        NativeConfig {
            cfg: hexsweep::Config::default(),
            file: None,
        }
    }

    /// Reads and validates a TOML config (the CLI's `Config::load`).
    #[staticmethod]
    fn load(path: &str) -> PyResult<Self> {
        let cfg = hexsweep::Config::load(Path::new(path), &[]).map_err(config_err)?;
        Ok(NativeConfig {
            cfg,
            file: Some(path.to_string()),
        })
    }

    /// Parses TOML text; `file` names it in errors.
    #[staticmethod]
    fn from_toml(text: &str, file: &str) -> PyResult<Self> {
        let mut cfg = hexsweep::Config::from_toml_str(text, file).map_err(config_err)?;
        cfg.resolve_auto_dt();
        cfg.validate(file).map_err(config_err)?;
        Ok(NativeConfig {
            cfg,
            file: Some(file.to_string()),
        })
    }

    /// A copy with `KEY=VALUE` overrides applied as the CLI's `--set`
    /// applies them, validated (errors are its messages, in Python's words).
    fn with_sets(&self, sets: Vec<String>) -> PyResult<Self> {
        let mut cfg = self.cfg.clone();
        // without a file, what is wrong came from the overrides
        let validate = |cfg: &hexsweep::Config| match &self.file {
            Some(f) => cfg.validate(f),
            None => cfg.validate("").map_err(|e| e.at(Arg::Set)),
        };
        let alone = validate(&cfg);
        for s in &sets {
            cfg.apply_set(s).map_err(config_err)?;
        }
        cfg.resolve_auto_dt();
        match validate(&cfg) {
            Ok(()) => {}
            Err(hexsweep::ConfigError::Key {
                key,
                value,
                message,
                ..
            }) if alone.is_ok() => {
                let message = match &self.file {
                    Some(f) => message.then(format!(" (over {f})")),
                    None => message,
                };
                return Err(config_err(hexsweep::ConfigError::Key {
                    file: Arg::Set.into(),
                    key,
                    value,
                    message,
                }));
            }
            Err(e) => return Err(config_err(e)),
        }
        Ok(NativeConfig {
            cfg,
            file: self.file.clone(),
        })
    }

    /// Validates the config (raises ConfigError).
    fn validate(&self) -> PyResult<()> {
        self.cfg
            .validate(self.file.as_deref().unwrap_or("(defaults)"))
            .map_err(config_err)
    }

    /// The value of one key.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        if key == "sim.dt" && self.cfg.step.auto_dt {
            return Ok("auto".into_pyobject(py)?.into_any());
        }
        match self.cfg.get(key) {
            Some(v) => value_to_py(py, &v),
            None => Err(ConfigError::new_err(format!(
                "{key}: {}",
                hexsweep::unknown_key_message(key)
            ))),
        }
    }

    /// Every key and its value.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for k in KEYS.iter().map(|key| key.name) {
            d.set_item(k, self.get(py, k)?)?;
        }
        Ok(d)
    }

    /// The file the config was read from (None: the defaults).
    #[getter]
    fn file(&self) -> Option<String> {
        self.file.clone()
    }

    /// Whether a `[sweep]` table is present.
    #[getter]
    fn has_sweep(&self) -> bool {
        self.cfg.sweep.is_some()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.cfg == other.cfg
    }
}

/// The library's config keys: name, kind, default, unit, meaning and rule,
/// from the key table itself (`hexsweep.keys()` shows them).
#[pyfunction]
pub(crate) fn keys<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let cfg = NativeConfig::new();
    let out = PyList::empty(py);
    for key in KEYS {
        let k = key.name;
        let kind = match key.kind {
            KeyKind::Number => "number",
            KeyKind::Profile => "profile",
            KeyKind::Global => "global",
        };
        // the key table's own words: Python's key docs are not a copy
        out.append((
            k,
            kind,
            cfg.get(py, k)?,
            key.unit,
            key.help,
            key.rule_text(),
        ))?;
    }
    Ok(out)
}

/// Each key's axis label as the CLI's plots write it (`Key::label`: the
/// symbol, the key and its unit, `K_p (control.kp, N·m/rad)`).
#[pyfunction]
pub(crate) fn key_labels() -> Vec<(&'static str, String)> {
    KEYS.iter().map(|k| (k.name, k.label())).collect()
}

/// The key a name resembles and how (`hexsweep::model::keys::resembled_key`),
/// or None: the one rule for dict keys, DataFrame columns and the CLI's
/// `--points` columns.
#[pyfunction]
pub(crate) fn resembled_key(name: &str) -> Option<(&'static str, String)> {
    hexsweep::resembled_key(name)
}
