//! Typed errors of the library (`anyhow` is used only in `main`).

use thiserror::Error;

/// A configuration error: always names the file (or `--set`), and where it
/// can, the key and the value. Reported before anything is simulated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}{}: invalid TOML: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Syntax {
        file: String,
        line: Option<usize>,
        message: String,
    },
    #[error("{file}: {key} = {value}: {message}")]
    Key {
        file: String,
        key: String,
        value: String,
        message: String,
    },
}

impl ConfigError {
    /// The error of `key = value` in `file` (or `--set`, or a flag).
    pub fn key(
        file: impl Into<String>,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        message: impl Into<String>,
    ) -> Self {
        ConfigError::Key {
            file: file.into(),
            key: key.into(),
            value: value.to_string(),
            message: message.into(),
        }
    }
}

/// An error raised while simulating a batch.
#[derive(Debug, Error)]
pub enum SimError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("GPU backend: {0}")]
    Gpu(String),
    #[error("backend unavailable: {0}")]
    Unavailable(String),
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
}

/// An integrity refusal: the output folder is in use, or holds something
/// this tool did not write or cannot prove (a foreign or corrupt output).
/// Nothing was changed. Exit status 3 in the command line.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{path}: {message}")]
pub struct IntegrityError {
    pub path: String,
    pub message: String,
}

impl IntegrityError {
    pub fn new(path: impl std::fmt::Display, message: impl Into<String>) -> Self {
        IntegrityError {
            path: path.to_string(),
            message: message.into(),
        }
    }
}

/// Replaces line breaks (and other control characters) by visible escapes,
/// so that an error naming a key or value stays on one line.
pub fn one_line(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    out
}
