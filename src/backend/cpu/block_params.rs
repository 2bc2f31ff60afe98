//! The per-lane constants of a block of instances, derived from their
//! `Params` once per run (the CPU twin of the GPU's `GpuParams`).

use super::lanes::{Lanes, E, M, W};
use crate::model::gait::phase;
use crate::model::params::{Params, Profile};
use crate::model::N_LEGS;

/// Whether legs 0, 2, 4 share one phase and 1, 3, 5 another (β = ½).
pub(crate) fn is_tripod(p: &Params) -> bool {
    let f = |i: usize| phase(i, p.duty_factor).to_bits();
    f(0) == f(2) && f(2) == f(4) && f(1) == f(3) && f(3) == f(5)
}

/// Generates `BlockParams` (per-lane constants derived from `Params`) from
/// the one list of `model::engine_params` (its `both`, `cpu` and `per_leg`
/// sections), with the three block-level fields that are not f64 lanes.
macro_rules! block_params {
    (
        both { $( $(#[doc = $bd:literal])* $bn:ident : $be:expr ),* $(,)? }
        gpu { $( $(#[doc = $gd:literal])* $gn:ident : $ge:expr ),* $(,)? }
        cpu { $( $(#[doc = $cd:literal])* $cn:ident : $ce:expr ),* $(,)? }
        per_leg { $( $(#[doc = $ld:literal])* $ln:ident : $le:expr ),* $(,)? }
    ) => {
        /// Per-lane constants derived from `Params` (generated from
        /// `model::engine_params`).
        #[derive(Clone, Debug)]
        pub(crate) struct BlockParams {
            $( $(#[doc = $bd])* pub $bn: Lanes, )*
            $( $(#[doc = $cd])* pub $cn: Lanes, )*
            $( $(#[doc = $ld])* pub $ln: [Lanes; N_LEGS], )*
            /// The swing profile of each lane is the sinusoid.
            pub sinusoid: M,
            /// Δt / T per lane, in f64 (the phase of step k is k·Δt/T).
            pub(crate) dt_over_t: [f64; W],
            /// Whether in every lane legs 0, 2, 4 share one phase and 1, 3, 5
            /// another (β = ½, the tripod): their desired joints are then computed
            /// once per group (the same arithmetic on the same inputs, so the same
            /// bits as leg by leg).
            pub tripod: bool,
        }

        impl BlockParams {
            /// `ps` has exactly `W` entries (pad with copies).
            pub fn new(ps: &[&Params], dt: f64) -> Self {
                use crate::model::engine_params::{per_leg, scalar};
                assert_eq!(ps.len(), W);
                let mut dt_over_t = [0.0; W];
                for (d, p) in dt_over_t.iter_mut().zip(ps) {
                    *d = dt / p.cycle_time();
                }
                BlockParams {
                    $( $bn: lanes_of(ps, |p| scalar($be, p, dt)), )*
                    $( $cn: lanes_of(ps, |p| scalar($ce, p, dt)), )*
                    $( $ln: std::array::from_fn(|i| lanes_of(ps, |p| per_leg($le, p, i))), )*
                    sinusoid: M::from_fn(|i| ps[i].profile == Profile::Sinusoid),
                    tripod: ps.iter().all(|p| is_tripod(p)),
                    dt_over_t,
                }
            }
        }
    };
}
crate::model::engine_params::engine_params!(block_params);

fn lanes_of(ps: &[&Params], f: impl Fn(&Params) -> f64) -> Lanes {
    let mut r = [0.0 as E; W];
    for (l, p) in ps.iter().enumerate() {
        r[l] = f(p) as E;
    }
    Lanes(r)
}
