//! What a run tells as it goes: its progress, the step it took, the checks'
//! verdicts and its warnings, as events to a [`RunObserver`] given in the
//! run's options. The library never prints: the CLI prints the events
//! (`src/cli/observer.rs`), the Python bindings turn them into progress
//! bars and `warnings.warn`, a test collects them.

use std::fmt;
use std::sync::Mutex;

/// What a warning is about. The Python bindings raise each kind as its own
/// subclass of `hexsweep.HexsweepWarning`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WarningKind {
    /// `sim.dt` above some instance's explicit stability limit.
    StabilityLimit,
    /// Rows not within `sim.rtol` (the refinement), or a sampled step check
    /// that did not converge.
    NotConverged,
    /// Indices that are not to be trusted (one robot's refinement that
    /// ended unconverged or non-convergent).
    Unreliable,
    /// The f32 spot checks differ from f64 beyond their tolerance.
    F32Verify,
    /// A resumed run recomputes what it could not prove.
    Recovery,
    /// An engine failed and another took over the remaining chunks.
    Fallback,
    /// A plot could not be drawn (the results are complete).
    Plot,
}

impl WarningKind {
    /// The kind's name, as the Python bindings and `--json` spell it.
    pub fn as_str(self) -> &'static str {
        match self {
            WarningKind::StabilityLimit => "stability_limit",
            WarningKind::NotConverged => "not_converged",
            WarningKind::Unreliable => "unreliable",
            WarningKind::F32Verify => "f32_verify",
            WarningKind::Recovery => "recovery",
            WarningKind::Fallback => "fallback",
            WarningKind::Plot => "plot",
        }
    }
}

/// A warning: its kind and its message (one line, without `warning: `).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// What the warning is about (its Python warning class).
    pub kind: WarningKind,
    /// The warning's text, one line, without the leading `warning: `.
    pub message: String,
}

impl Warning {
    /// A warning of `kind`; a leading `warning: ` of `text` is dropped.
    pub fn new(kind: WarningKind, text: impl Into<String>) -> Self {
        let text = text.into();
        let message = match text.strip_prefix("warning: ") {
            Some(m) => m.to_string(),
            None => text,
        };
        Warning { kind, message }
    }
}

/// `warning: MESSAGE`, as the CLI prints it and manifest.json records it.
impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "warning: {}", self.message)
    }
}

/// Receives a run's events. Every method has a default that ignores the
/// event, so an observer implements only what it shows.
///
/// Progress comes in instance-steps: `started` gives the work known at the
/// start (the whole call, checks included as far as they are known),
/// `grow` adds work announced later (a refinement level starting, a check),
/// and `advance` counts work done. `finished` ends the call's progress.
pub trait RunObserver: Sync {
    /// A call starts: `label` (`sweep`, `shard`, `tune`, `figures`,
    /// `simulate`), its instances and the instance-steps known so far.
    fn started(&self, _label: &str, _instances: u64, _instance_steps: u64) {}
    /// The most instance-steps the call can take, checks included (told
    /// once, after `started`): a progress display's total, so that its
    /// share never goes back; a refined run usually takes less (its rows
    /// stop at the step where they agree), and ends at 100 % when it
    /// succeeds.
    fn bounded(&self, _instance_steps: u64) {}
    /// What the call is doing now, for a progress display's label:
    /// `level 2/5 (dt 5.000e-5 s)` of a refinement, `step check`.
    fn stage(&self, _what: &str) {}
    /// More instance-steps to do than announced so far.
    fn grow(&self, _instance_steps: u64) {}
    /// Instance-steps done.
    fn advance(&self, _instance_steps: u64) {}
    /// The call's computing is over (its outputs follow).
    fn finished(&self) {}
    /// A line of information: the backend chosen, the step a run took, a
    /// check's verdict.
    fn info(&self, _line: &str) {}
    /// A warning.
    fn warning(&self, _warning: &Warning) {}
}

/// An observer that ignores every event.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl RunObserver for Silent {}

/// An observer that keeps the information lines and warnings it is given
/// (for tests, and for callers that show them later).
#[derive(Debug, Default)]
pub struct Collect {
    /// The information lines told to `RunObserver::info`, in order.
    pub lines: Mutex<Vec<String>>,
    /// The warnings told to `RunObserver::warning`, in order.
    pub warnings: Mutex<Vec<Warning>>,
}

impl Collect {
    /// The warnings so far.
    pub fn warnings(&self) -> Vec<Warning> {
        self.warnings.lock().map(|w| w.clone()).unwrap_or_default()
    }
    /// The information lines so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().map(|l| l.clone()).unwrap_or_default()
    }
}

impl RunObserver for Collect {
    fn info(&self, line: &str) {
        if let Ok(mut l) = self.lines.lock() {
            l.push(line.to_string());
        }
    }
    fn warning(&self, warning: &Warning) {
        if let Ok(mut w) = self.warnings.lock() {
            w.push(warning.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warning_drops_and_restores_its_prefix() {
        let w = Warning::new(WarningKind::Plot, "warning: E_av.png not drawn");
        assert_eq!(w.message, "E_av.png not drawn");
        assert_eq!(w.to_string(), "warning: E_av.png not drawn");
        let c = Collect::default();
        c.warning(&w);
        c.info("backend: cpu");
        assert_eq!(c.warnings(), vec![w]);
        assert_eq!(c.lines(), vec!["backend: cpu".to_string()]);
    }
}
