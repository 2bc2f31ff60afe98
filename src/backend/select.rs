//! Backend selection: `--backend auto|gpu|cpu|reference`.

use crate::backend::batch::Backend;
use crate::backend::options::BackendOptions;
use crate::backend::reference::ReferenceBackend;
use crate::error::SimError;
use crate::observe::{RunObserver, Silent};

/// The backend a command asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BackendChoice {
    /// A hardware GPU when one exists, else the CPU backend.
    Auto,
    /// The wgpu/WGSL engine (any adapter, software ones included).
    Gpu,
    /// The batched CPU backend (all cores).
    Cpu,
    /// The f64 reference (slow, exact).
    Reference,
}

impl BackendChoice {
    /// Every choice with its name and a one-line description (what
    /// `--help` lists).
    pub const ALL: [(BackendChoice, &'static str, &'static str); 4] = [
        (
            BackendChoice::Auto,
            "auto",
            "A hardware GPU when one exists, else the CPU backend",
        ),
        (
            BackendChoice::Gpu,
            "gpu",
            "The wgpu/WGSL engine (any adapter, software ones included)",
        ),
        (
            BackendChoice::Cpu,
            "cpu",
            "The batched CPU backend (all cores)",
        ),
        (
            BackendChoice::Reference,
            "reference",
            "The f64 reference (slow, exact)",
        ),
    ];

    /// The choice's name, as parsed by `FromStr`.
    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|c| c.0 == self).map_or("", |c| c.1)
    }
}

impl std::str::FromStr for BackendChoice {
    type Err = String;
    /// `auto`, `gpu`, `cpu` or `reference`.
    fn from_str(s: &str) -> Result<Self, String> {
        let found = Self::ALL.iter().find(|c| c.1 == s).map(|c| c.0);
        found.ok_or_else(|| format!("{s:?}: expected \"auto\", \"gpu\", \"cpu\" or \"reference\""))
    }
}

/// Builds the backend asked for. `auto` takes the GPU engine on a hardware
/// adapter and otherwise the CPU backend (a software adapter such as
/// lavapipe is slower than the CPU backend on the same cores).
pub fn select(choice: BackendChoice, opts: &BackendOptions) -> Result<Box<dyn Backend>, SimError> {
    select_observed(choice, opts, &Silent)
}

/// As `select`; `auto` tells the observer which engine it took, and why,
/// in one line.
pub fn select_observed(
    choice: BackendChoice,
    opts: &BackendOptions,
    observer: &dyn RunObserver,
) -> Result<Box<dyn Backend>, SimError> {
    opts.check()?;
    match choice {
        BackendChoice::Reference => Ok(Box::new(ReferenceBackend::with_stop(opts.stop.clone()))),
        BackendChoice::Cpu => Ok(Box::new(
            crate::backend::cpu::CpuBackend::new(opts.threads)?.with_stop(opts.stop.clone()),
        )),
        BackendChoice::Gpu => Ok(Box::new(crate::backend::gpu::GpuBackend::new(opts)?)),
        BackendChoice::Auto => match crate::backend::gpu::GpuBackend::new_hardware(opts) {
            Ok(g) => {
                observer.info(&format!("backend: gpu ({})", g.describe()));
                Ok(Box::new(g))
            }
            Err(why) => {
                let cpu = crate::backend::cpu::CpuBackend::new(opts.threads)?
                    .with_stop(opts.stop.clone());
                observer.info(&format!(
                    "backend: {} (no hardware GPU: {why})",
                    cpu.describe()
                ));
                Ok(Box::new(cpu))
            }
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::batch::BackendKind;

    #[test]
    fn selected_backends_say_their_kind() {
        let opts = BackendOptions::default();
        let kind = |c| select(c, &opts).map(|b| b.kind());
        assert_eq!(
            kind(BackendChoice::Reference).unwrap(),
            BackendKind::Reference
        );
        assert_eq!(kind(BackendChoice::Cpu).unwrap(), BackendKind::Cpu);
        // auto: a hardware GPU, or else the CPU backend
        if let Ok(k) = kind(BackendChoice::Auto) {
            assert_ne!(k, BackendKind::Reference);
        }
    }
}
