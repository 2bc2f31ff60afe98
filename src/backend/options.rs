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
        found.ok_or_else(|| format!("{s:?}: expected {}", one_of(Self::ALL.map(|c| c.1))))
    }
}

/// `"a", "b" or "c"`: the names a value may take, from their table.
pub(crate) fn one_of<const N: usize>(names: [&str; N]) -> String {
    let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match quoted.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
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
