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
