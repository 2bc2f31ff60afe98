//! The one list of the engines' per-instance constants: every field of the
//! GPU's `GpuParams<R>` (and so of the WGSL `struct Params`, whose text is
//! generated from it and spliced into the shader source at load time) and of
//! the CPU's `BlockParams`, each listed once with its doc and how it is
//! computed from `Params` (in f64), in the manner of the accumulator slots of
//! `indices`.
//!
//! `engine_params!(consumer)` hands the list to a consumer macro:
//! `gpu::layout` generates `GpuParams<R>`, its constructor and the WGSL
//! struct from the `both`, `gpu` and `per_leg` sections;
//! `cpu::block_params` generates `BlockParams` from the `both`, `cpu` and
//! `per_leg` sections. A scalar is `|p: &Params, dt: f64| -> f64`, a per-leg
//! field `|p: &Params, i: usize| -> f64` (six values). The CPU's three
//! block-level fields that are not f64 lanes (the profile as a mask, Δt/T in
//! f64, the tripod flag) are written out in `cpu::block_params`.

use super::dynamics::LegInertia;
use super::params::Params;

/// The list (see the module doc).
macro_rules! engine_params {
    ($then:ident) => {
        $then! {
            both {
                /// L1 (m)
                l1: |p, _| p.l1,
                /// L2 (m)
                l2: |p, _| p.l2,
                /// K_bx, body stiffness along x
                body_kx: |p, _| p.body_kx,
                /// K_by
                body_ky: |p, _| p.body_ky,
                /// B_bx, body damping along x
                body_bx: |p, _| p.body_bx,
                /// B_by
                body_by: |p, _| p.body_by,
                /// K_gx, ground stiffness along x
                ground_kx: |p, _| p.ground_kx,
                /// K_gy
                ground_ky: |p, _| p.ground_ky,
                /// B_gx, ground damping along x
                ground_bx: |p, _| p.ground_bx,
                /// B_gy
                ground_by: |p, _| p.ground_by,
                /// L_S, stride
                step_length: |p, _| p.step_length,
                /// V_F, forward velocity
                velocity: |p, _| p.velocity,
                /// H_B, body height
                body_height: |p, _| p.body_height,
                /// Kp
                kp: |p, _| p.kp,
                /// Kd
                kd: |p, _| p.kd,
                /// Kf above the foot threshold
                kf_high: |p, _| p.kf_high,
                /// Kf at or below the foot threshold
                kf_low: |p, _| p.kf_low,
                /// y_F0, the foot threshold of the gain schedule
                foot_threshold: |p, _| p.foot_threshold,
                /// τ_max
                tau_max: |p, _| p.tau_max,
            }
            gpu {
                /// M1
                m1: |p, _| p.m1,
                /// M2
                m2: |p, _| p.m2,
                /// M = m_h + M1 + M2
                m_total: |p, _| $crate::model::engine_params::m_total(p),
                /// I1
                i1: |p, _| $crate::model::dynamics::LegInertia::new(p).i1,
                /// I2
                i2: |p, _| $crate::model::dynamics::LegInertia::new(p).i2,
                /// β, duty factor
                beta: |p, _| p.duty_factor,
                /// foot clearance
                foot_clearance: |p, _| p.foot_clearance,
                /// O, foot offset
                foot_offset: |p, _| p.foot_offset,
                /// S_P, stroke pitch
                stroke_pitch: |p, _| p.stroke_pitch,
                /// t_T = (1 − β)·T
                t_transfer: |p, _| (1.0 - p.duty_factor) * p.cycle_time(),
                /// Δt
                dt: |_, dt| dt,
                /// Δt / T = r0 + r1 + r2 (`split_ratio`)
                r0: |p, dt| $crate::model::engine_params::split_ratio(dt / p.cycle_time())[0],
                /// r1
                r1: |p, dt| $crate::model::engine_params::split_ratio(dt / p.cycle_time())[1],
                /// r2
                r2: |p, dt| $crate::model::engine_params::split_ratio(dt / p.cycle_time())[2],
                /// 0: cycloid, 1: sinusoid
                profile: |p, _| $crate::model::engine_params::profile_code(p),
            }
            cpu {
                /// 1 / (2·a·b)
                inv_2ab: |p, _| 1.0 / (2.0 * p.l1 * p.l2),
                /// a² + b²
                a2b2: |p, _| p.l1 * p.l1 + p.l2 * p.l2,
                /// a·b
                ab: |p, _| p.l1 * p.l2,
                /// 1 / M
                inv_m: |p, _| 1.0 / $crate::model::engine_params::m_total(p),
                /// M·g
                mg: |p, _| $crate::model::engine_params::m_total(p) * $crate::model::G,
                /// H_x1 = ka·c1 + kb·c12, H_x2 = kb·c12 (likewise y with sines)
                ka: |p, _| $crate::model::engine_params::ka(p),
                /// kb
                kb: |p, _| $crate::model::engine_params::kb(p),
                /// M2·a·b/2
                kh: |p, _| $crate::model::engine_params::kab(p) / 2.0,
                /// Schur complement S = C − BᵀB/M = [[s11c + s11k·c2, s12c + s12k·c2], [·, s22]]
                s11c: |p, _| {
                    use $crate::model::engine_params::{h11c, ka, kb, m_total};
                    h11c(p) - (ka(p) * ka(p) + kb(p) * kb(p)) / m_total(p)
                },
                /// s11k
                s11k: |p, _| {
                    use $crate::model::engine_params::{ka, kab, kb, m_total};
                    kab(p) - 2.0 * ka(p) * kb(p) / m_total(p)
                },
                /// s12c
                s12c: |p, _| {
                    use $crate::model::engine_params::{h12c, kb, m_total};
                    h12c(p) - kb(p) * kb(p) / m_total(p)
                },
                /// s12k
                s12k: |p, _| {
                    use $crate::model::engine_params::{ka, kab, kb, m_total};
                    kab(p) / 2.0 - ka(p) * kb(p) / m_total(p)
                },
                /// s22
                s22: |p, _| {
                    use $crate::model::engine_params::{h12c, kb, m_total};
                    h12c(p) - kb(p) * kb(p) / m_total(p)
                },
                /// V_F·Δt
                vf_dt: |p, dt| p.velocity * dt,
                /// fc / 2
                half_fc: |p, _| p.foot_clearance / 2.0,
                /// fc·π
                fc_pi: |p, _| p.foot_clearance * std::f64::consts::PI,
                /// 2·fc
                two_fc: |p, _| 2.0 * p.foot_clearance,
                /// fc / π
                fc_over_pi: |p, _| p.foot_clearance / std::f64::consts::PI,
                /// 4·fc
                four_fc: |p, _| 4.0 * p.foot_clearance,
                /// O − L_S·β/2
                base0: |p, _| p.foot_offset - p.step_length * p.duty_factor / 2.0,
                /// 1 − β
                transfer: |p, _| 1.0 - p.duty_factor,
                /// 1 / (1 − β)
                inv_transfer: |p, _| 1.0 / (1.0 - p.duty_factor),
                /// 1 / t_T
                inv_tt: |p, _| 1.0 / ((1.0 - p.duty_factor) * p.cycle_time()),
            }
            per_leg {
                /// φ_i, the phase of leg i
                phase: |p, i| $crate::model::gait::phase(i, p.duty_factor),
            }
        }
    };
}
pub(crate) use engine_params;

/// M = m_h + M1 + M2.
pub(crate) fn m_total(p: &Params) -> f64 {
    LegInertia::new(p).m_total
}

/// M1·a/2 + M2·a: H_x1 = ka·c1 + kb·c12.
pub(crate) fn ka(p: &Params) -> f64 {
    p.m1 * p.l1 / 2.0 + p.m2 * p.l1
}

/// M2·b/2.
pub(crate) fn kb(p: &Params) -> f64 {
    p.m2 * p.l2 / 2.0
}

/// M2·a·b: H11 = h11c + kab·c2, H12 = h12c + kab/2·c2, H22 = h12c.
pub(crate) fn kab(p: &Params) -> f64 {
    p.m2 * p.l1 * p.l2
}

/// The constant part of H11.
pub(crate) fn h11c(p: &Params) -> f64 {
    let i = LegInertia::new(p);
    i.i1 + p.m1 * p.l1 * p.l1 / 4.0 + i.i2 + p.m2 * (p.l1 * p.l1 + p.l2 * p.l2 / 4.0)
}

/// H22, the constant part of H12.
pub(crate) fn h12c(p: &Params) -> f64 {
    LegInertia::new(p).i2 + p.m2 * p.l2 * p.l2 / 4.0
}

/// The swing profile as a number: 0 cycloid, 1 sinusoid.
pub(crate) fn profile_code(p: &Params) -> f64 {
    match p.profile {
        super::params::Profile::Cycloid => 0.0,
        super::params::Profile::Sinusoid => 1.0,
    }
}

/// Evaluates a scalar of the list (gives its closure its types).
pub(crate) fn scalar(f: impl Fn(&Params, f64) -> f64, p: &Params, dt: f64) -> f64 {
    f(p, dt)
}

/// Evaluates a per-leg field of the list for leg i.
pub(crate) fn per_leg(f: impl Fn(&Params, usize) -> f64, p: &Params, i: usize) -> f64 {
    f(p, i)
}

/// Splits r > 0 into r0 + r1 + r2 with r0 and r1 of 12 significant bits
/// (so that k·r0 and k·r1 are exact for 12-bit k), r2 the rest: the GPU's
/// exact cycle phase (`cycle_fraction` in shaders/hexapod.wgsl).
pub(crate) fn split_ratio(r: f64) -> [f64; 3] {
    fn top12(x: f64) -> f64 {
        if x == 0.0 {
            return 0.0;
        }
        let e = x.abs().log2().floor();
        let scale = (11.0 - e).exp2();
        let mut y = (x * scale).trunc();
        // guard against log2 rounding: keep y within 12 bits
        while y.abs() >= 4096.0 {
            y = (y / 2.0).trunc() * 2.0;
            if y.abs() >= 4096.0 {
                return top12(x / 2.0) * 2.0;
            }
        }
        y / scale
    }
    let r0 = top12(r);
    let r1 = top12(r - r0);
    let r2 = r - r0 - r1;
    [r0, r1, r2]
}
