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
        found.ok_or_else(|| {
            let names = Self::ALL.map(|c| c.1);
            format!("{s:?}: expected {}", crate::backend::options::one_of(names))
        })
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
        BackendChoice::Reference => Ok(Box::new(ReferenceBackend::new())),
        BackendChoice::Cpu => Ok(Box::new(crate::backend::cpu::CpuBackend::new(
            opts.threads,
        )?)),
        BackendChoice::Gpu => Ok(Box::new(crate::backend::gpu::GpuBackend::new(opts)?)),
        BackendChoice::Auto => match crate::backend::gpu::GpuBackend::new_hardware(opts) {
            Ok(g) => {
                observer.info(&format!("backend: gpu ({})", g.describe()));
                Ok(Box::new(g))
            }
            Err(why) => {
                let cpu = crate::backend::cpu::CpuBackend::new(opts.threads)?;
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
            Some(BackendKind::Reference)
        );
        assert_eq!(kind(BackendChoice::Cpu).unwrap(), Some(BackendKind::Cpu));
        // auto: a hardware GPU, or else the CPU backend
        if let Ok(k) = kind(BackendChoice::Auto) {
            assert!(k.is_some() && k != Some(BackendKind::Reference), "{k:?}");
        }
    }

    #[test]
    fn the_refusals_name_the_choices_of_their_table() {
        let e = "cuda".parse::<BackendChoice>().unwrap_err();
        assert_eq!(e, r#""cuda": expected "auto", "gpu", "cpu" or "reference""#);
        for (_, name, _) in BackendChoice::ALL {
            assert!(e.contains(&format!("{name:?}")), "{e}");
            assert_eq!(name.parse::<BackendChoice>().unwrap().name(), name);
        }
        let p = "f16"
            .parse::<crate::backend::options::Precision>()
            .unwrap_err();
        assert_eq!(p, r#""f16": expected "f32" or "f64""#);
    }

    #[test]
    fn an_engines_identity_leaves_out_its_thread_count() {
        let one = crate::backend::cpu::CpuBackend::new(1).unwrap();
        let two = crate::backend::cpu::CpuBackend::new(2).unwrap();
        assert_ne!(one.describe(), two.describe());
        assert_eq!(one.identity(), two.identity());
        assert!(!one.identity().contains("thread"), "{}", one.identity());
        assert_eq!(
            ReferenceBackend::new().identity(),
            "reference (f64, nalgebra)"
        );
    }
}
