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
