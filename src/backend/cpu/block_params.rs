//! The per-lane constants of a block of instances, derived from their
//! `Params` once per run (the CPU twin of the GPU's `GpuParams`).

use super::lanes::{Lanes, E, M, W};
use crate::model::dynamics::LegInertia;
use crate::model::gait::phase;
use crate::model::params::{Params, Profile};
use crate::model::{G, N_LEGS};

/// Whether legs 0, 2, 4 share one phase and 1, 3, 5 another (β = ½).
pub fn is_tripod(p: &Params) -> bool {
    let f = |i: usize| phase(i, p.duty_factor).to_bits();
    f(0) == f(2) && f(2) == f(4) && f(1) == f(3) && f(3) == f(5)
}

/// Per-lane constants derived from `Params`.
#[derive(Clone, Debug)]
pub struct BlockParams {
    pub a: Lanes,
    pub b: Lanes,
    pub inv_2ab: Lanes,
    pub a2b2: Lanes,
    pub ab: Lanes,
    pub inv_m: Lanes,
    pub mg: Lanes,
    /// H_x1 = ka·c1 + kb·c12, H_x2 = kb·c12 (likewise y with sines)
    pub ka: Lanes,
    pub kb: Lanes,
    /// M2·a·b/2
    pub kh: Lanes,
    /// Schur complement S = C − BᵀB/M = [[s11c + s11k·c2, s12c + s12k·c2], [·, s22]]
    pub s11c: Lanes,
    pub s11k: Lanes,
    pub s12c: Lanes,
    pub s12k: Lanes,
    pub s22: Lanes,
    pub kgx: Lanes,
    pub kgy: Lanes,
    pub bgx: Lanes,
    pub bgy: Lanes,
    pub kbx: Lanes,
    pub kby: Lanes,
    pub bbx: Lanes,
    pub bby: Lanes,
    pub kp: Lanes,
    pub kd: Lanes,
    pub kf_low: Lanes,
    pub kf_high: Lanes,
    pub yf0: Lanes,
    pub tau_max: Lanes,
    pub ls: Lanes,
    pub vf: Lanes,
    pub vf_dt: Lanes,
    pub half_fc: Lanes,
    pub fc_pi: Lanes,
    pub two_fc: Lanes,
    pub fc_over_pi: Lanes,
    pub four_fc: Lanes,
    /// O − L_S·β/2
    pub base0: Lanes,
    /// 1 − β
    pub transfer: Lanes,
    pub inv_transfer: Lanes,
    /// 1 / t_T
    pub inv_tt: Lanes,
    pub hb: Lanes,
    pub sinusoid: M,
    pub phi: [Lanes; N_LEGS],
    /// Δt / T per lane, in f64 (the phase of step k is k·Δt/T).
    pub dt_over_t: [f64; W],
    /// Whether in every lane legs 0, 2, 4 share one phase and 1, 3, 5
    /// another (β = ½, the tripod): their desired joints are then computed
    /// once per group (the same arithmetic on the same inputs, so the same
    /// bits as leg by leg).
    pub tripod: bool,
}

fn lanes_of(ps: &[&Params], f: impl Fn(&Params) -> f64) -> Lanes {
    let mut r = [0.0 as E; W];
    for (l, p) in ps.iter().enumerate() {
        r[l] = f(p) as E;
    }
    Lanes(r)
}

impl BlockParams {
    /// `ps` has exactly `W` entries (pad with copies).
    pub fn new(ps: &[&Params], dt: f64) -> Self {
        assert_eq!(ps.len(), W);
        let l = |f: &dyn Fn(&Params) -> f64| lanes_of(ps, f);
        // the mass properties of the model (m_h + M1 + M2, I1, I2)
        let mt = |p: &Params| LegInertia::new(p).m_total;
        let ka = |p: &Params| p.m1 * p.l1 / 2.0 + p.m2 * p.l1;
        let kb = |p: &Params| p.m2 * p.l2 / 2.0;
        let i2 = |p: &Params| LegInertia::new(p).i2;
        // H11 = h11c + kab·c2, H12 = h12c + kab/2·c2, H22 = h12c
        let h11c = |p: &Params| {
            LegInertia::new(p).i1
                + p.m1 * p.l1 * p.l1 / 4.0
                + i2(p)
                + p.m2 * (p.l1 * p.l1 + p.l2 * p.l2 / 4.0)
        };
        let h12c = |p: &Params| i2(p) + p.m2 * p.l2 * p.l2 / 4.0;
        let kab = |p: &Params| p.m2 * p.l1 * p.l2;
        let mut phi = [Lanes::ZERO; N_LEGS];
        for (i, ph) in phi.iter_mut().enumerate() {
            *ph = l(&|p| phase(i, p.duty_factor));
        }
        let mut dt_over_t = [0.0; W];
        for (d, p) in dt_over_t.iter_mut().zip(ps) {
            *d = dt / p.cycle_time();
        }
        BlockParams {
            a: l(&|p| p.l1),
            b: l(&|p| p.l2),
            inv_2ab: l(&|p| 1.0 / (2.0 * p.l1 * p.l2)),
            a2b2: l(&|p| p.l1 * p.l1 + p.l2 * p.l2),
            ab: l(&|p| p.l1 * p.l2),
            inv_m: l(&|p| 1.0 / mt(p)),
            mg: l(&|p| mt(p) * G),
            ka: l(&ka),
            kb: l(&kb),
            kh: l(&|p| kab(p) / 2.0),
            s11c: l(&|p| h11c(p) - (ka(p) * ka(p) + kb(p) * kb(p)) / mt(p)),
            s11k: l(&|p| kab(p) - 2.0 * ka(p) * kb(p) / mt(p)),
            s12c: l(&|p| h12c(p) - kb(p) * kb(p) / mt(p)),
            s12k: l(&|p| kab(p) / 2.0 - ka(p) * kb(p) / mt(p)),
            s22: l(&|p| h12c(p) - kb(p) * kb(p) / mt(p)),
            kgx: l(&|p| p.ground_kx),
            kgy: l(&|p| p.ground_ky),
            bgx: l(&|p| p.ground_bx),
            bgy: l(&|p| p.ground_by),
            kbx: l(&|p| p.body_kx),
            kby: l(&|p| p.body_ky),
            bbx: l(&|p| p.body_bx),
            bby: l(&|p| p.body_by),
            kp: l(&|p| p.kp),
            kd: l(&|p| p.kd),
            kf_low: l(&|p| p.kf_low),
            kf_high: l(&|p| p.kf_high),
            yf0: l(&|p| p.foot_threshold),
            tau_max: l(&|p| p.tau_max),
            ls: l(&|p| p.step_length),
            vf: l(&|p| p.velocity),
            vf_dt: l(&|p| p.velocity * dt),
            half_fc: l(&|p| p.foot_clearance / 2.0),
            fc_pi: l(&|p| p.foot_clearance * std::f64::consts::PI),
            two_fc: l(&|p| 2.0 * p.foot_clearance),
            fc_over_pi: l(&|p| p.foot_clearance / std::f64::consts::PI),
            four_fc: l(&|p| 4.0 * p.foot_clearance),
            base0: l(&|p| p.foot_offset - p.step_length * p.duty_factor / 2.0),
            transfer: l(&|p| 1.0 - p.duty_factor),
            inv_transfer: l(&|p| 1.0 / (1.0 - p.duty_factor)),
            inv_tt: l(&|p| 1.0 / ((1.0 - p.duty_factor) * p.cycle_time())),
            hb: l(&|p| p.body_height),
            sinusoid: M::from_fn(|i| ps[i].profile == Profile::Sinusoid),
            tripod: ps.iter().all(|p| is_tripod(p)),
            phi,
            dt_over_t,
        }
    }
}
