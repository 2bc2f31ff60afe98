//! Host mirrors of the WGSL structs of `shaders/hexapod.wgsl`.
//!
//! Every struct holds scalars of one type only (`real`, i.e. f32 or f64, or
//! u32), so that its WGSL layout is the fields back to back with no padding,
//! in both precisions; `#[repr(C)]` gives the same on the host. The tests
//! check sizes and offsets against naga's layout of the WGSL structs.

use bytemuck::{Pod, Zeroable};

use crate::model::gait::hip_offset;
use crate::model::params::Params;
use crate::model::N_LEGS;

/// The shader's `real`: f32 or f64.
pub trait Real: Pod + Copy + Default + PartialEq + std::fmt::Debug + Send + Sync + 'static {
    /// The value rounded to this precision (a plain cast for f32).
    fn from_f64(x: f64) -> Self;
    /// The value widened to f64 (exact).
    fn to_f64(self) -> f64;
}

impl Real for f32 {
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Real for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
}

/// The WGSL spelling of a host field's type (for the layout tests).
#[cfg(test)]
pub(crate) trait WgslType {
    fn wgsl() -> String;
}

#[cfg(test)]
impl WgslType for f32 {
    fn wgsl() -> String {
        "f32".into()
    }
}

#[cfg(test)]
impl WgslType for f64 {
    fn wgsl() -> String {
        "f64".into()
    }
}

#[cfg(test)]
impl WgslType for u32 {
    fn wgsl() -> String {
        "u32".into()
    }
}

#[cfg(test)]
impl<T: WgslType, const N: usize> WgslType for [T; N] {
    fn wgsl() -> String {
        format!("array<{}, {N}>", T::wgsl())
    }
}

/// The WGSL type of the field `get` reads.
#[cfg(test)]
pub(crate) fn field_wgsl<S, T: WgslType>(_get: impl Fn(&S) -> &T) -> String {
    T::wgsl()
}

/// A struct's host members in declaration order: (name, byte offset, WGSL
/// type), e.g. `host_members!(GpuControl { n_warm, n_total })`.
#[cfg(test)]
macro_rules! host_members {
    ($ty:ty { $($f:ident),* $(,)? }) => {
        vec![$((
            stringify!($f).to_string(),
            std::mem::offset_of!($ty, $f),
            $crate::backend::gpu::layout::field_wgsl(|s: &$ty| &s.$f),
        )),*]
    };
}
#[cfg(test)]
pub(crate) use host_members;

/// Generates `GpuParams<R>` (WGSL `Params`: one instance's parameters, with
/// derived constants), its constructor, its member list and the WGSL struct
/// text from the one list of `model::engine_params` (its `both`, `gpu` and
/// `per_leg` sections, in that order).
macro_rules! gpu_params {
    (
        both { $( $(#[doc = $bd:literal])* $bn:ident : $be:expr ),* $(,)? }
        gpu { $( $(#[doc = $gd:literal])* $gn:ident : $ge:expr ),* $(,)? }
        cpu { $( $(#[doc = $cd:literal])* $cn:ident : $ce:expr ),* $(,)? }
        per_leg { $( $(#[doc = $ld:literal])* $ln:ident : $le:expr ),* $(,)? }
    ) => {
        /// WGSL `Params`: one instance's parameters, with derived constants
        /// (generated from `model::engine_params`).
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub(crate) struct GpuParams<R> {
            $( $(#[doc = $bd])* pub $bn: R, )*
            $( $(#[doc = $gd])* pub $gn: R, )*
            $( $(#[doc = $ld])* pub $ln: [R; N_LEGS], )*
        }

        impl<R: Real> GpuParams<R> {
            /// The parameters of one instance, derived constants computed in f64.
            pub fn new(p: &Params, dt: f64) -> Self {
                use crate::model::engine_params::{per_leg, scalar};
                let f = R::from_f64;
                GpuParams {
                    $( $bn: f(scalar($be, p, dt)), )*
                    $( $gn: f(scalar($ge, p, dt)), )*
                    $( $ln: std::array::from_fn(|i| f(per_leg($le, p, i))), )*
                }
            }
        }

        /// The members of WGSL `Params` in order: (name, WGSL type, doc).
        pub(crate) const PARAMS_MEMBERS: &[(&str, &str, &str)] = &[
            $( (stringify!($bn), "real", concat!($($bd,)* "")), )*
            $( (stringify!($gn), "real", concat!($($gd,)* "")), )*
            $( (stringify!($ln), "array<real, 6>", concat!($($ld,)* "")), )*
        ];

        /// The host members of `GpuParams<R>`: (name, offset, WGSL type).
        #[cfg(test)]
        pub(crate) fn params_host_members<R: Real + WgslType>() -> Vec<(String, usize, String)> {
            host_members!(GpuParams<R> { $($bn,)* $($gn,)* $($ln,)* })
        }
    };
}
crate::model::engine_params::engine_params!(gpu_params);

const _: () = assert!(N_LEGS == 6, "PARAMS_MEMBERS spells array<real, 6>");

/// The WGSL `struct Params`, generated from `PARAMS_MEMBERS` (spliced into
/// the shader source by `kernel::source`).
pub(crate) fn params_wgsl() -> String {
    let mut s = String::from(
        "// One instance's parameters, generated from model::engine_params\n\
         // (host mirror: gpu::layout::GpuParams).\n\
         struct Params {\n",
    );
    for (name, ty, doc) in PARAMS_MEMBERS {
        if !doc.is_empty() {
            s.push_str(&format!("    //{doc}\n"));
        }
        s.push_str(&format!("    {name}: {ty},\n"));
    }
    s.push_str("}\n");
    s
}

/// WGSL `State`: q = [x_rel, y_H, θ1, θ2] per leg (index 4·i + c), its
/// velocity, the low parts of both (compensated sums), and per leg the state
/// at its last touchdown (x_rel, θ1, θ2, each hi and lo), which stands for
/// the contact anchor, and the fraction of its step at which it touched down
/// (steps are cut at their events, docs/MODEL.md §8 item 6).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuState<R> {
    /// The high parts of q, per leg [x_rel, y_H, θ1, θ2] at index 4·i + c (x_rel = x_H − (X_i +
    /// V_F·t_k)), m and rad.
    pub q: [R; 24],
    pub(crate) q_lo: [R; 24],
    /// The high parts of q̇ at the same indices (ẋ_H, not relative), m/s and rad/s.
    pub v: [R; 24],
    pub(crate) v_lo: [R; 24],
    pub(crate) touch: [R; 6 * N_LEGS],
    /// The touchdown's fraction of its step, per leg (at
    /// (`GpuControl::touchdown` + this)·Δt).
    pub(crate) touch_s: [R; N_LEGS],
}

/// WGSL `Acc`: the compensated index sums (value = sum + lo) and tau_p.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GpuAcc<R> {
    pub sum: [R; N_SUMS],
    pub lo: [R; N_SUMS],
    pub(crate) tau_peak: R,
    /// The lowest hip or knee height over the states after every update.
    pub(crate) min_clear: R,
    /// The peak |τ_C| over the evaluation window's interior and over its
    /// edge zones (docs/MODEL.md §11).
    pub(crate) tau_inner: R,
    pub(crate) tau_edge: R,
}

/// Number of compensated sums: energy, torque², hip force², 6 × 4 errors.
pub(crate) const N_SUMS: usize = crate::model::indices::N_ACC;

/// `GpuControl::status` of an instance still running, or that ran to the
/// end (the same codes in WGSL, spliced in by `kernel::status_codes`).
pub(crate) const STATUS_RUNNING: u32 = 0;
/// `GpuControl::status` of an instance whose state became non-finite.
pub(crate) const STATUS_DIVERGED: u32 = 1;
/// `GpuControl::status` of an instance with a hip or a knee below the ground.
pub(crate) const STATUS_FALLEN: u32 = 2;

/// WGSL `Control`: windows, step counter, status and contact flags.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub(crate) struct GpuControl {
    pub(crate) n_warm: u32,
    pub(crate) n_total: u32,
    pub k: u32,
    /// `STATUS_RUNNING` (running or ok), `STATUS_DIVERGED` or `STATUS_FALLEN`.
    pub status: u32,
    /// k + 1 of the step whose update stopped the instance.
    pub(crate) stop_step: u32,
    pub contact: u32,
    pub(crate) touchdown: [u32; N_LEGS],
    /// Bit i: foot i is in contact at step 0. The stance feet of the
    /// initial state lie on y = 0 up to rounding, so the decision y_F < 0 at
    /// step 0 is made here, in f64 exactly as the reference makes it.
    pub(crate) first_contact: u32,
    /// The steps watched at each end of the evaluation window (`Windows::edge`).
    pub(crate) n_edge: u32,
}

/// The contact mask of step 0: foot i in contact when its y_F < 0 in the f64
/// initial state (computed as the reference computes it).
pub(crate) fn first_contact(p: &Params) -> u32 {
    crate::model::state::initial_state(p)
        .iter()
        .enumerate()
        .filter(|(_, l)| crate::model::kinematics::foot_position(p.l1, p.l2, &l.q).y < 0.0)
        .fold(0, |m, (i, _)| m | (1 << i))
}

/// WGSL `Globals` (uniform).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct GpuGlobals {
    pub(crate) n_inst: u32,
    pub steps: u32,
    pub(crate) pad: u32,
    /// Always 1.0: hides the identity of the compensated sums from the
    /// shader compiler.
    pub one: f32,
}

// SAFETY: each struct is repr(C) with fields of the one type R (f32 or f64,
// both Pod) or arrays of it, so there is no padding and every bit pattern is
// valid.
unsafe impl<R: Real> Zeroable for GpuParams<R> {}
unsafe impl<R: Real> Pod for GpuParams<R> {}
unsafe impl<R: Real> Zeroable for GpuState<R> {}
unsafe impl<R: Real> Pod for GpuState<R> {}
unsafe impl<R: Real> Zeroable for GpuAcc<R> {}
unsafe impl<R: Real> Pod for GpuAcc<R> {}

#[cfg(test)]
use crate::model::engine_params::split_ratio;

impl<R: Real> GpuState<R> {
    /// The initial state of docs/MODEL.md §8 (computed in f64 by the
    /// reference), x relative to the nominal hip, split into hi + lo.
    pub fn initial(p: &Params) -> Self {
        let legs = crate::model::state::initial_state(p);
        let mut s = GpuState {
            q: [R::default(); 24],
            q_lo: [R::default(); 24],
            v: [R::default(); 24],
            v_lo: [R::default(); 24],
            touch: [R::default(); 6 * N_LEGS],
            touch_s: [R::default(); N_LEGS],
        };
        for (i, leg) in legs.iter().enumerate() {
            for c in 0..4 {
                let mut q = leg.q[c];
                if c == 0 {
                    q -= hip_offset(p, i);
                }
                let (hi, lo) = split(q);
                s.q[4 * i + c] = hi;
                s.q_lo[4 * i + c] = lo;
                let (hi, lo) = split(leg.qd[c]);
                s.v[4 * i + c] = hi;
                s.v_lo[4 * i + c] = lo;
            }
        }
        s
    }
}

fn split<R: Real>(x: f64) -> (R, R) {
    let hi = R::from_f64(x);
    (hi, R::from_f64(x - hi.to_f64()))
}

impl<R: Real> GpuAcc<R> {
    pub fn zero() -> Self {
        GpuAcc {
            sum: [R::default(); N_SUMS],
            lo: [R::default(); N_SUMS],
            tau_peak: R::default(),
            min_clear: R::from_f64(1e30),
            tau_inner: R::default(),
            tau_edge: R::default(),
        }
    }
    /// The interior and edge peaks of |τ_C|.
    pub(crate) fn peaks(self) -> crate::model::indices::EdgePeaks {
        crate::model::indices::EdgePeaks {
            inner: self.tau_inner.to_f64(),
            edge: self.tau_edge.to_f64(),
        }
    }
    /// The sums as `IndexSums` (hi + lo in f64).
    pub(crate) fn to_sums(self) -> crate::model::indices::IndexSums {
        let v = |n: usize| self.sum[n].to_f64() + self.lo[n].to_f64();
        crate::model::indices::IndexSums::from_slots(
            &std::array::from_fn(v),
            self.tau_peak.to_f64(),
        )
    }
}

/// The byte size of the largest per-instance struct.
pub(crate) fn max_instance_bytes<R: Real>() -> u64 {
    [
        std::mem::size_of::<GpuParams<R>>(),
        std::mem::size_of::<GpuState<R>>(),
        std::mem::size_of::<GpuAcc<R>>(),
        std::mem::size_of::<GpuControl>(),
    ]
    .into_iter()
    .max()
    .unwrap_or(0) as u64
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    #[test]
    fn sizes_are_the_fields_back_to_back() {
        assert_eq!(size_of::<GpuParams<f32>>(), 40 * 4);
        assert_eq!(size_of::<GpuParams<f64>>(), 40 * 8);
        assert_eq!(size_of::<GpuState<f32>>(), 138 * 4);
        assert_eq!(size_of::<GpuState<f64>>(), 138 * 8);
        assert_eq!(size_of::<GpuAcc<f32>>(), 58 * 4);
        assert_eq!(size_of::<GpuAcc<f64>>(), 58 * 8);
        assert_eq!(size_of::<GpuControl>(), 56);
        assert_eq!(size_of::<GpuGlobals>(), 16);
        assert_eq!(offset_of!(GpuParams<f64>, phase), 34 * 8);
        assert_eq!(offset_of!(GpuState<f32>, touch), 96 * 4);
        assert_eq!(offset_of!(GpuState<f64>, touch_s), 132 * 8);
        assert_eq!(offset_of!(GpuAcc<f64>, tau_peak), 54 * 8);
        assert_eq!(offset_of!(GpuAcc<f32>, min_clear), 55 * 4);
        assert_eq!(offset_of!(GpuAcc<f64>, tau_edge), 57 * 8);
        assert_eq!(offset_of!(GpuControl, touchdown), 24);
        assert_eq!(offset_of!(GpuGlobals, one), 12);
    }

    #[test]
    fn ratio_split_is_exact_with_short_parts() {
        for r in [1e-5, 1e-4 / 1.234567, 1.0 / 3.0, 7.77e-6] {
            let [r0, r1, r2] = split_ratio(r);
            assert_eq!(r0 + r1 + r2, r);
            for part in [r0, r1] {
                let m = part.abs() * (11.0 - part.abs().log2().floor()).exp2();
                assert!(m == m.trunc() && m < 4096.0, "{part} has > 12 bits");
                assert_eq!(part as f32 as f64, part);
            }
            // k_hi·4096·r0 etc. are exact in f32
            let k_hi = 4095.0f32 * 4096.0;
            assert_eq!((k_hi * r0 as f32) as f64, k_hi as f64 * r0);
            assert_eq!((k_hi * r1 as f32) as f64, k_hi as f64 * r1);
        }
    }
}
