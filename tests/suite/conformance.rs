//! One conformance suite, instantiated for every batched backend: each must
//! match the f64 reference on the shared catalogue of problems within the
//! tolerances named in `common`.

use crate::common;

use common::*;
use hexsweep::backend::batch::{Backend, Batch};

/// Instantiates the suite for a backend. `$make` is an expression giving
/// `Option<Box<dyn Backend>>` (None: skipped, with the reason printed), and
/// `$tol`, `$tol_tau` the tolerances, `$cond_factor` the allowance on
/// ill-conditioned instances in units of their own sensitivity.
macro_rules! conformance_suite {
    ($name:ident, $make:expr, $tol:expr, $tol_tau:expr, $cond_factor:expr, $f64_exact:expr) => {
        mod $name {
            use super::*;

            fn backend() -> Option<Box<dyn Backend>> {
                $make
            }

            #[test]
            fn parity_set_should_match_reference() {
                let Some(b) = backend() else { return };
                let case = &parity_cases().0;
                let got = b.run(&case.batch, &|_| {}).expect("backend run");
                let want = &case.reference;
                assert_parity(
                    concat!(stringify!($name), " dt=1e-4"),
                    &got,
                    &want,
                    $tol,
                    $tol_tau,
                );
                assert_peaks_match(
                    concat!(stringify!($name), " dt=1e-4"),
                    &got,
                    case,
                    $tol_tau,
                    $cond_factor,
                );
            }

            #[test]
            fn fine_step_should_match_reference() {
                let Some(b) = backend() else { return };
                let case = &fine_cases().0;
                let got = b.run(&case.batch, &|_| {}).expect("backend run");
                let want = &case.reference;
                assert_parity(
                    concat!(stringify!($name), " dt=1e-5"),
                    &got,
                    &want,
                    $tol,
                    $tol_tau,
                );
                assert_peaks_match(
                    concat!(stringify!($name), " dt=1e-5"),
                    &got,
                    case,
                    $tol_tau,
                    $cond_factor,
                );
            }

            #[test]
            fn ill_conditioned_instances_should_match_within_their_conditioning() {
                let Some(b) = backend() else { return };
                for case in [&parity_cases().1, &fine_cases().1] {
                    let got = b.run(&case.batch, &|_| {}).expect("backend run");
                    assert_within_conditioning(
                        stringify!($name),
                        &got,
                        case,
                        $tol,
                        $tol_tau,
                        $cond_factor,
                    );
                }
            }

            #[test]
            fn fallen_instances_should_match_reference() {
                let Some(b) = backend() else { return };
                assert_fallen_match(stringify!($name), b.as_ref(), $f64_exact);
            }

            #[test]
            fn diverging_instances_should_stop_alone() {
                let Some(b) = backend() else { return };
                let (mixed, unstable) = mixed_batch();
                let stable = Batch::new(parity_sim(), stable_instances());
                let alone = b.run(&stable, &|_| {}).expect("run");
                let together = b.run(&mixed, &|_| {}).expect("run");
                let want = reference_results(&mixed);
                assert_divergence_isolated(&together, &alone, &want, &unstable);
            }
        }
    };
}

conformance_suite!(
    gpu_f32,
    gpu_backend(hexsweep::backend::options::Precision::F32),
    PARITY_REL_TOL,
    TAU_P_REL_TOL,
    F32_CONDITIONING_FACTOR,
    false
);
// In f64 the WGSL engine's own event search (the six legs' brackets halved
// together, `shaders/events.wgsl`) cuts within ~1e-12 of a part of the
// model's, and chattering stances amplify that (2e-4 at dt = 1e-4, 2e-5 at
// 1e-5 before the end of a run): it is held to the cpu engine's tolerances,
// the search itself to 1e-9 by its twin test.
conformance_suite!(
    gpu_f64,
    gpu_backend(hexsweep::backend::options::Precision::F64),
    PARITY_REL_TOL,
    TAU_P_REL_TOL,
    F32_CONDITIONING_FACTOR,
    true
);

// The CPU backend computes in f64 lanes but with its own trigonometry and
// operation order; it is held to the f32 parity tolerances.
conformance_suite!(
    cpu,
    Some(Box::new(
        hexsweep::backend::cpu::CpuBackend::new(2).unwrap()
    )),
    PARITY_REL_TOL,
    TAU_P_REL_TOL,
    F32_CONDITIONING_FACTOR,
    true
);
