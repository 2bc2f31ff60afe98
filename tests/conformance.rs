//! One conformance suite, instantiated for every batched backend: each must
//! match the f64 reference on the shared catalogue of problems within the
//! tolerances named in `common`.

mod common;

use common::*;
use hexsweep::batch::Backend;

/// Instantiates the suite for a backend. `$make` is an expression giving
/// `Option<Box<dyn Backend>>` (None: skipped, with the reason printed), and
/// `$tol`, `$tol_tau` the tolerances.
macro_rules! conformance_suite {
    ($name:ident, $make:expr, $tol:expr, $tol_tau:expr) => {
        mod $name {
            use super::*;

            fn backend() -> Option<Box<dyn Backend>> {
                $make
            }

            #[test]
            fn parity_set_should_match_reference() {
                let Some(b) = backend() else { return };
                let batch = parity_batch();
                let got = b.run(&batch, &|_| {}).expect("backend run");
                let want = reference_results(&batch);
                assert_parity(
                    concat!(stringify!($name), " dt=1e-4"),
                    &got,
                    &want,
                    $tol,
                    $tol_tau,
                );
            }

            #[test]
            fn fine_step_should_match_reference() {
                let Some(b) = backend() else { return };
                let batch = fine_batch();
                let got = b.run(&batch, &|_| {}).expect("backend run");
                let want = reference_results(&batch);
                assert_parity(
                    concat!(stringify!($name), " dt=1e-5"),
                    &got,
                    &want,
                    $tol,
                    $tol_tau,
                );
            }
        }
    };
}

// Backends instantiate the suite here, e.g.
// conformance_suite!(cpu, Some(Box::new(hexsweep::cpu::CpuBackend::new(2).unwrap())), PARITY_REL_TOL, TAU_P_REL_TOL);
#[allow(unused_imports)]
use conformance_suite;

conformance_suite!(
    cpu,
    Some(Box::new(hexsweep::cpu::CpuBackend::new(2).unwrap())),
    PARITY_REL_TOL,
    TAU_P_REL_TOL
);
