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
//!
//! A message never spells a command-line flag: where it names what the
//! user can do (resume, replace, allow mixed engines) or where a value came
//! from (an override), it holds an `Arg` in a `Text`, and each front end
//! renders the error in its own words (`render`, with its `Words`): the
//! command line as `--resume`, Python as `resume=True`. `Display` uses the
//! library's neutral `Plain` words.

use std::fmt;

use thiserror::Error;

mod message;

pub use message::{Arg, Part, Plain, Text, Words};

/// A `Text` of words and arguments: `text!("continue with ", Arg::Resume)`;
/// each piece is a `&str`, a `String`, an `Arg`, an `(Arg, value)` or a
/// `Part`.
macro_rules! text {
    ($($p:expr),* $(,)?) => {
        $crate::error::Text::from_parts(vec![$($crate::error::Part::from($p)),*])
    };
}
pub(crate) use text;

/// A configuration error: always names the file (or the argument, such as
/// an override), and where it can, the key and the value. Reported before
/// anything is simulated.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// A file that cannot be used: a config or points file that cannot be read, or an
    /// animation's output path that is refused.
    Io {
        /// The path of the file, as the user gave it.
        file: String,
        /// What went wrong: the system's error, or why the path is refused.
        message: Text,
    },
    /// A file that is not valid TOML.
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
    Key {
        /// The file the key came from (or the argument: `Arg::Set`, a flag).
        file: Text,
        /// The dotted key, such as `control.kp` (with the instance in a batch).
        key: Text,
        /// The offending value, as written.
        value: String,
        /// What is wrong, such as the rule it breaks or a "did you mean" hint.
        message: Text,
    },
}

impl ConfigError {
    /// The error of `key = value` in `file` (or an argument, such as
    /// `Arg::Set`).
    pub fn key(
        file: impl Into<Text>,
        key: impl Into<Text>,
        value: impl std::fmt::Display,
        message: impl Into<Text>,
    ) -> Self {
        ConfigError::Key {
            file: file.into(),
            key: key.into(),
            value: value.to_string(),
            message: message.into(),
        }
    }

    /// The same error, its key's value given by the argument `origin`
    /// rather than a file (a key error; the others are a file's own).
    pub fn at(self, origin: Arg) -> Self {
        match self {
            ConfigError::Key {
                key,
                value,
                message,
                ..
            } => ConfigError::Key {
                file: origin.into(),
                key,
                value,
                message,
            },
            other => other,
        }
    }

    /// The error's message, its arguments unrendered.
    pub fn text(&self) -> Text {
        match self {
            ConfigError::Io { file, message } => {
                text!(format!("{file}: cannot read: ")).append(message.clone())
            }
            ConfigError::Syntax {
                file,
                line,
                message,
            } => {
                let at = line.map(|l| format!(":{l}")).unwrap_or_default();
                format!("{file}{at}: invalid TOML: {message}").into()
            }
            ConfigError::Key {
                file,
                key,
                value,
                message,
            } => (file.clone().then(": ").append(key.clone()))
                .then(format!(" = {value}: "))
                .append(message.clone()),
        }
    }

    /// The error in a front end's words.
    pub fn render(&self, w: &dyn Words) -> String {
        self.text().render(w)
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&Plain))
    }
}

/// An error raised while simulating a batch.
#[derive(Debug, Error)]
pub enum SimError {
    /// The batch's configuration was refused (exit 2 as an `Error`).
    Config(#[from] ConfigError),
    /// The GPU failed while in use: device request, shader compilation,
    /// polling or mapping a buffer, or validation.
    Gpu(String),
    /// The backend cannot run here: no (hardware) GPU adapter, no SHADER_F64
    /// for f64, an instruction set the CPU lacks, threads that cannot start.
    Unavailable(String),
    /// An I/O error met while running a batch.
    Io(#[from] std::io::Error),
    /// The caller's stop flag was set (Ctrl-C): the run ended at a wait,
    /// its results dropped.
    Stopped,
}

impl SimError {
    /// The error's message, its arguments unrendered.
    pub fn text(&self) -> Text {
        match self {
            SimError::Config(c) => c.text(),
            SimError::Gpu(m) => format!("GPU backend: {m}").into(),
            SimError::Unavailable(m) => format!("backend unavailable: {m}").into(),
            SimError::Io(e) => format!("I/O: {e}").into(),
            SimError::Stopped => "stopped at the request of the caller".into(),
        }
    }

    /// The error in a front end's words.
    pub fn render(&self, w: &dyn Words) -> String {
        self.text().render(w)
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&Plain))
    }
}

/// An integrity refusal: the output folder is in use, or holds something
/// this tool did not write or cannot prove (a foreign or corrupt output).
/// Nothing was changed. Exit status 3 in the command line.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{path}: {message}")]
pub struct IntegrityError {
    /// The folder or file refused.
    pub path: String,
    /// Why it is refused (in use, foreign, corrupt), and what to do.
    pub message: Text,
}

impl IntegrityError {
    /// The refusal of `path`, saying why in `message`.
    pub fn new(path: impl std::fmt::Display, message: impl Into<Text>) -> Self {
        IntegrityError {
            path: path.to_string(),
            message: message.into(),
        }
    }

    /// The refusal's message, its arguments unrendered.
    pub fn text(&self) -> Text {
        text!(format!("{}: ", self.path)).append(self.message.clone())
    }

    /// The refusal in a front end's words.
    pub fn render(&self, w: &dyn Words) -> String {
        self.text().render(w)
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
    Config(#[from] ConfigError),
    /// A backend failed (exit 1; 2 when it is a configuration error).
    Sim(#[from] SimError),
    /// An output folder in use, foreign or corrupt (exit 3).
    Integrity(#[from] IntegrityError),
    /// Bad input that is not a configuration: a results file, a shard, an
    /// output or figure folder in the wrong state (exit 2).
    Input {
        /// The input file or folder.
        path: String,
        /// What is wrong with it, and what to do.
        message: Text,
    },
    /// A file or folder could not be read or written (exit 1): its real
    /// path and the system's error, kept as the source.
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
    Output {
        /// The output file.
        path: String,
        /// The encoder's or serialiser's error, or what changed.
        message: Text,
    },
    /// A folder in a state this run will not go on from, such as an
    /// interrupted run without `Arg::Resume` (exit 1).
    Occupied {
        /// The output folder.
        path: String,
        /// Its state, and how to go on (such as `Arg::Resume`).
        message: Text,
    },
    /// A figure could not be drawn (exit 1).
    Plot(#[from] PlotError),
    /// A record of an interrupted run that cannot be continued (exit 1).
    Resume(String),
    /// `Arg::Resume` on a run that is already complete (exit 1).
    AlreadyComplete(String),
    /// The user answered no (exit 1).
    Declined(String),
    /// An error with what was being done said first (its exit status is
    /// that of the error).
    Context {
        /// What was being done, such as "merge failed".
        what: String,
        /// The error itself, which gives the exit status.
        source: Box<Error>,
    },
    /// Stopped by Ctrl-C between chunks (exit 130); to go on with
    /// `Arg::Resume`.
    Interrupted {
        /// The output folder, to be resumed.
        dir: String,
        /// The instances whose results are on disk.
        done: usize,
        /// The instances of the whole run (or shard).
        total: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render(&Plain))
    }
}

impl Error {
    /// The error's message, its arguments unrendered (to be said in a
    /// front end's words, or kept in another error's).
    pub fn text(&self) -> Text {
        match self {
            Error::Config(c) => c.text(),
            Error::Sim(s) => s.text(),
            Error::Integrity(i) => i.text(),
            Error::Input { path, message }
            | Error::Output { path, message }
            | Error::Occupied { path, message } => {
                text!(format!("{path}: ")).append(message.clone())
            }
            Error::Io { path, source } => format!("{path}: {source}").into(),
            Error::Plot(p) => p.to_string().into(),
            Error::Resume(m) | Error::Declined(m) => m.as_str().into(),
            Error::AlreadyComplete(dir) => {
                format!("{dir}: already complete; nothing to resume").into()
            }
            Error::Context { what, source } => text!(format!("{what}: ")).append(source.text()),
            Error::Interrupted { dir, done, total } => text!(
                format!("{dir}: interrupted after {done} of {total} instances; continue with "),
                Arg::Resume
            ),
        }
    }

    /// The error in a front end's words (its arguments as that front end
    /// spells them); `Display` is this in the library's `Plain` words.
    pub fn render(&self, w: &dyn Words) -> String {
        self.text().render(w)
    }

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
            message: e.to_string().into(),
        }
    }

    /// This error said as an output's at `path` (its message kept, its
    /// arguments unrendered).
    pub fn as_output(self, path: impl AsRef<std::path::Path>) -> Self {
        Error::Output {
            path: path.as_ref().display().to_string(),
            message: self.text(),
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
    pub fn input(path: impl AsRef<std::path::Path>, message: impl Into<Text>) -> Self {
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
        assert!(i.to_string().ends_with("continue with `resume`"), "{i}");
        // kept in another error, the argument is still an argument
        let o = Error::Interrupted {
            dir: "d".into(),
            done: 1,
            total: 2,
        }
        .as_output("out");
        assert_eq!(o.exit_code(), 1);
        assert!(
            matches!(&o, Error::Output { message, .. } if message.names(Arg::Resume)),
            "{o:?}"
        );
        assert_eq!(
            o.to_string(),
            "out: d: interrupted after 1 of 2 instances; continue with `resume`"
        );
        let k = ConfigError::key("c.toml", "control.kp", -1, "must be >= 0").at(Arg::Set);
        assert_eq!(k.to_string(), "`set`: control.kp = -1: must be >= 0");
    }
}
