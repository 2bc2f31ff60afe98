//! Options that shape a backend (threads, adapter, precision), shared by
//! the engines and by `select`.

/// Arithmetic of the GPU engine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// Single precision (the default): runs on any adapter, with compensated sums for accuracy.
    #[default]
    F32,
    /// Needs the adapter's SHADER_F64 feature.
    F64,
}

impl Precision {
    /// Every precision with its name and a one-line description.
    pub const ALL: [(Precision, &'static str, &'static str); 2] = [
        (Precision::F32, "f32", ""),
        (
            Precision::F64,
            "f64",
            "Needs the adapter's SHADER_F64 feature",
        ),
    ];
}

impl std::str::FromStr for Precision {
    type Err = String;
    /// `f32` or `f64`.
    fn from_str(s: &str) -> Result<Self, String> {
        let found = Self::ALL.iter().find(|c| c.1 == s).map(|c| c.0);
        found.ok_or_else(|| format!("{s:?}: expected \"f32\" or \"f64\""))
    }
}

/// Options that shape a backend.
#[derive(Clone, Debug, Default)]
pub struct BackendOptions {
    /// CPU threads (0: all cores).
    pub threads: usize,
    /// GPU arithmetic.
    pub precision: Precision,
    /// GPU adapter index (as listed by `hexsweep info`); None: the best.
    pub adapter: Option<usize>,
    /// Set (by Ctrl-C) to stop: every engine answers it inside a run with
    /// `SimError::Stopped` (the reference every `reference::STOP_EVERY`
    /// steps, the cpu backend between `CHUNK`-step chunks of a block, the
    /// GPU engine at its waits), the chunked run also between chunks.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// More CPU threads than this many times the cores are refused (by every
/// front end: `--threads`, Python's `threads=`, a trace's threads).
pub const MAX_THREADS_PER_CORE: usize = 4;

impl BackendOptions {
    /// Checks the thread count against the machine: at most
    /// `MAX_THREADS_PER_CORE` times its cores (0 means all cores). `select`
    /// checks it, so no front end can start thousands of OS threads.
    pub fn check(&self) -> Result<(), crate::error::ConfigError> {
        check_threads(self.threads)
    }
}

/// The thread rule of `BackendOptions::check`, for any count of threads.
pub(crate) fn check_threads(threads: usize) -> Result<(), crate::error::ConfigError> {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    if threads > MAX_THREADS_PER_CORE * cores {
        return Err(crate::error::ConfigError::key(
            crate::error::Arg::Threads,
            "threads",
            threads,
            format!(
                "more than {MAX_THREADS_PER_CORE} × the {cores} cores of this machine (0 means all cores)"
            ),
        ));
    }
    Ok(())
}
