//! Typed errors of the library and the binary (no `anyhow`: the one `Error`
//! below carries the exit status).
//!
//! `Error` is the one error of a command: every library error converts into
//! it, and it carries the exit status the command line gives it
//! (`Error::exit_code`: 0 ok, 1 runtime failure, 2 bad input, 3 integrity
//! refusal, 130 interrupted). The finer types below it say what went wrong
//! where: `ConfigError` (a key, a value, a file), `SimError` (a backend),
//! `IntegrityError` (an output folder this tool will not touch), `PlotError`
//! (a figure).

use thiserror::Error;

/// A configuration error: always names the file (or `--set`), and where it
/// can, the key and the value. Reported before anything is simulated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// A file that cannot be used: a config or points file that cannot be read, or an
    /// animation's output path that is refused.
    #[error("{file}: cannot read: {message}")]
    Io {
        /// The path of the file, as the user gave it.
        file: String,
        /// What went wrong: the system's error, or why the path is refused.
        message: String,
    },
    /// A file that is not valid TOML.
    #[error("{file}{}: invalid TOML: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Syntax {
        /// The path of the TOML file.
        file: String,
        /// The 1-based line of the error, when the parser gave a position.
        line: Option<usize>,
        /// The parser's message.
        message: String,
    },
    /// A key that is unknown, or whose value breaks its rule (made by
    /// `ConfigError::key`).
    #[error("{file}: {key} = {value}: {message}")]
    Key {
        /// The file the key came from (or `--set`, or a flag).
        file: String,
        /// The dotted key, such as `control.kp` (with the instance in a batch).
        key: String,
        /// The offending value, as written.
        value: String,
        /// What is wrong, such as the rule it breaks or a "did you mean" hint.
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
    /// The batch's configuration was refused (exit 2 as an `Error`).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The GPU failed while in use: device request, shader compilation,
    /// polling or mapping a buffer, or validation.
    #[error("GPU backend: {0}")]
    Gpu(String),
    /// The backend cannot run here: no (hardware) GPU adapter, no SHADER_F64
    /// for f64, an instruction set the CPU lacks, threads that cannot start.
    #[error("backend unavailable: {0}")]
    Unavailable(String),
    /// An I/O error met while running a batch.
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The caller's stop flag was set (Ctrl-C): the run ended at a wait,
    /// its results dropped.
    #[error("stopped at the request of the caller")]
    Stopped,
}

/// An integrity refusal: the output folder is in use, or holds something
/// this tool did not write or cannot prove (a foreign or corrupt output).
/// Nothing was changed. Exit status 3 in the command line.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{path}: {message}")]
pub struct IntegrityError {
    /// The folder or file refused.
    pub path: String,
    /// Why it is refused (in use, foreign, corrupt).
    pub message: String,
}

impl IntegrityError {
    /// The refusal of `path`, saying why in `message`.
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

/// A plotting error (drawing or writing the PNG).
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    /// The figure's output path.
    pub path: String,
    /// The drawing backend's or encoder's error, as text.
    pub message: String,
}

/// The error of a command, with its exit status (`exit_code`).
#[derive(Debug, Error)]
pub enum Error {
    /// A configuration error (exit 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A backend failed (exit 1; 2 when it is a configuration error).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An output folder in use, foreign or corrupt (exit 3).
    #[error(transparent)]
    Integrity(#[from] IntegrityError),
    /// Bad input that is not a configuration: a results file, a shard, an
    /// output or figure folder in the wrong state (exit 2).
    #[error("{path}: {message}")]
    Input {
        /// The input file or folder.
        path: String,
        /// What is wrong with it.
        message: String,
    },
    /// A file or folder could not be read or written (exit 1): its real
    /// path and the system's error, kept as the source.
    #[error("{path}: {source}")]
    Io {
        /// The real path of the file or folder.
        path: String,
        /// The system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file this tool made that cannot be written or read back as it
    /// should (an encoder's or serialiser's error, a file changed under a
    /// run) (exit 1).
    #[error("{path}: {message}")]
    Output {
        /// The output file.
        path: String,
        /// The encoder's or serialiser's error, or what changed.
        message: String,
    },
    /// A folder in a state this run will not go on from, such as an
    /// interrupted run without `--resume` (exit 1).
    #[error("{path}: {message}")]
    Occupied {
        /// The output folder.
        path: String,
        /// Its state, and how to go on (such as `--resume`).
        message: String,
    },
    /// A figure could not be drawn (exit 1).
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A record of an interrupted run that cannot be continued (exit 1).
    #[error("{0}")]
    Resume(String),
    /// `--resume` on a run that is already complete (exit 1).
    #[error("{0}: already complete; nothing to resume")]
    AlreadyComplete(String),
    /// The user answered no (exit 1).
    #[error("{0}")]
    Declined(String),
    /// An error with what was being done said first (its exit status is
    /// that of the error).
    #[error("{what}: {source}")]
    Context {
        /// What was being done, such as "merge failed".
        what: String,
        /// The error itself, which gives the exit status.
        source: Box<Error>,
    },
    /// Stopped by Ctrl-C between chunks (exit 130).
    #[error("{dir}: interrupted after {done} of {total} instances; continue with --resume")]
    Interrupted {
        /// The output folder, to be resumed.
        dir: String,
        /// The instances whose results are on disk.
        done: usize,
        /// The instances of the whole run (or shard).
        total: usize,
    },
}

impl Error {
    /// The exit status of the command line for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Config(_) | Error::Sim(SimError::Config(_)) | Error::Input { .. } => 2,
            Error::Integrity(_) => 3,
            Error::Interrupted { .. } => 130,
            Error::Context { source, .. } => source.exit_code(),
            Error::Sim(_)
            | Error::Io { .. }
            | Error::Output { .. }
            | Error::Occupied { .. }
            | Error::Plot(_)
            | Error::Resume(_)
            | Error::AlreadyComplete(_)
            | Error::Declined(_) => 1,
        }
    }

    /// A file error naming the path, the system's error kept as the source.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }

    /// An output that cannot be made or read back as it should, naming the
    /// path.
    pub fn output(path: impl AsRef<std::path::Path>, e: impl std::fmt::Display) -> Self {
        Error::Output {
            path: path.as_ref().display().to_string(),
            message: e.to_string(),
        }
    }

    /// The same error, and exit status, with `what` said first.
    pub fn context(self, what: impl std::fmt::Display) -> Self {
        Error::Context {
            what: what.to_string(),
            source: Box::new(self),
        }
    }

    /// Bad (non-configuration) input naming the path.
    pub fn input(path: impl AsRef<std::path::Path>, message: impl Into<String>) -> Self {
        Error::Input {
            path: path.as_ref().display().to_string(),
            message: message.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_follow_the_convention() {
        let cfg = ConfigError::key("c.toml", "control.kp", -1, "must be >= 0");
        assert_eq!(Error::from(cfg.clone()).exit_code(), 2);
        assert_eq!(Error::from(SimError::Config(cfg)).exit_code(), 2);
        assert_eq!(Error::from(SimError::Gpu("lost".into())).exit_code(), 1);
        assert_eq!(Error::input("r.csv", "bad header").exit_code(), 2);
        let disk_full = std::io::Error::other("disk full");
        let e = Error::io("r.csv", disk_full);
        assert_eq!(e.exit_code(), 1);
        assert_eq!(e.to_string(), "r.csv: disk full");
        assert!(
            std::error::Error::source(&e).is_some(),
            "the source is kept"
        );
        assert_eq!(
            Error::from(IntegrityError::new("d", "in use")).exit_code(),
            3
        );
        let i = Error::Interrupted {
            dir: "d".into(),
            done: 1,
            total: 2,
        };
        assert_eq!(i.exit_code(), 130);
        let c = Error::from(IntegrityError::new("d", "in use")).context("merge failed");
        assert_eq!(c.exit_code(), 3);
        assert_eq!(c.to_string(), "merge failed: d: in use");
        assert!(i.to_string().contains("--resume"));
    }
}
