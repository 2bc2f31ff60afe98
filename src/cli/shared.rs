//! What the commands share: the engine's flags, the process's stop flag and
//! the result type.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use hexsweep::backend::options::{BackendOptions, Precision};
use hexsweep::backend::select::BackendChoice;
use hexsweep::error::ConfigError;

/// clap's parser of a `--backend` value: the library's choices, each with
/// its line of help (the library itself knows nothing of clap).
pub fn backend_parser() -> impl TypedValueParser<Value = BackendChoice> {
    choice_parser(&BackendChoice::ALL)
}

/// clap's parser of a `--precision` value.
pub fn precision_parser() -> impl TypedValueParser<Value = Precision> {
    choice_parser(&Precision::ALL)
}

/// clap's parser of an `--output-format` value.
pub fn format_parser() -> impl TypedValueParser<Value = hexsweep::Format> {
    choice_parser(&hexsweep::Format::ALL)
}

fn choice_parser<T: Copy + Send + Sync + 'static>(
    all: &'static [(T, &'static str, &'static str)],
) -> impl TypedValueParser<Value = T> {
    let values = all.iter().map(|&(_, name, help)| match help {
        "" => PossibleValue::new(name),
        _ => PossibleValue::new(name).help(help),
    });
    PossibleValuesParser::new(values).map(move |s| {
        let found = all.iter().find(|c| c.1 == s);
        found.expect("clap accepts only the possible values").0
    })
}

/// Options of the batched backends, shared by every command that simulates.
#[derive(clap::Args, Debug, Clone)]
pub struct EngineArgs {
    /// CPU threads for the cpu backend (default: all cores; at most
    /// hexsweep::backend::options::MAX_THREADS_PER_CORE times the cores).
    #[arg(short = 'j', long, default_value_t = 0)]
    pub threads: usize,
    /// GPU arithmetic (f64 needs the adapter's SHADER_F64).
    #[arg(long, value_parser = precision_parser(), default_value = "f32")]
    pub precision: Precision,
    /// GPU adapter index, as listed by `hexsweep info`.
    #[arg(long)]
    pub adapter: Option<usize>,
}

impl EngineArgs {
    pub fn options(&self) -> BackendOptions {
        BackendOptions {
            threads: self.threads,
            precision: self.precision,
            adapter: self.adapter,
        }
    }

    /// Checks `--threads` against the machine (the library's one rule).
    pub fn check(&self) -> std::result::Result<(), ConfigError> {
        self.options().check()
    }
}

/// The process's stop flag: set by the Ctrl-C handler of a sweep
/// (`sweep::install_stop_flag`), handed to each run it stops
/// (`RunOptions::stop`, a plot's or a merge's drawing).
pub fn stop_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    static STOP: std::sync::OnceLock<std::sync::Arc<std::sync::atomic::AtomicBool>> =
        std::sync::OnceLock::new();
    STOP.get_or_init(Default::default).clone()
}

/// `sweep::install_stop_flag`, saying `what` at the first Ctrl-C.
pub fn install_stop_flag_saying(
    what: &'static str,
) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::Ordering;
    // the handler is installed once per process; each phase (a sweep, then
    // the server of `sweep --serve`) says its own words
    static WHAT: std::sync::Mutex<&str> = std::sync::Mutex::new("");
    *WHAT.lock().unwrap_or_else(|e| e.into_inner()) = what;
    let stop = stop_flag();
    let flag = stop.clone();
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\n{}", WHAT.lock().unwrap_or_else(|e| e.into_inner()));
    });
    stop
}

/// The result of a command: its error is the library's one error type,
/// which carries the exit status (`hexsweep::Error::exit_code`).
pub type Result<T = ()> = std::result::Result<T, hexsweep::Error>;

/// The backend asked for; `auto` says on stderr which it took, and why.
pub fn select_backend(
    choice: hexsweep::backend::select::BackendChoice,
    opts: &BackendOptions,
) -> Result<Box<dyn hexsweep::Backend>> {
    let printer = super::progress::Printer::new(true);
    Ok(hexsweep::backend::select::select_observed(
        choice, opts, &printer,
    )?)
}

/// A write to the standard output that failed (a closed pipe).
pub fn stdout(e: std::io::Error) -> hexsweep::Error {
    hexsweep::Error::io("standard output", e)
}
