//! One block of `W` instances stepped together (structure of arrays, f64
//! lanes), following `reference::ReferenceSim::step` and docs/MODEL.md §8
//! exactly, in a frame that moves with the nominal hips so that the state keeps
//! its precision along the walk:
//!
//! - x = x_H − X_i − V_F·t_k and v_x = ẋ_H − V_F (the update
//!   x_{k+1} = x_k + Δt·v_{x,k+1} is exact in this frame), y = y_H − H_B;
//! - the foot's x is kept in the same frame; the anchor is the foot's x at
//!   touchdown in the frame of that step plus the number of steps since
//!   touchdown, so x_F − x_A = x_F,rel − x_A,rel + V_F·Δt·n;
//! - the desired foot relative to the desired hip depends only on the local
//!   phase s (`model::gait::foot_relative`), and s comes from the integer
//!   step k in f64.
//!
//! Index sums are accumulated per step across the legs, over blocks of 256
//! steps, then across blocks (pairwise-like summation in f64).

#![allow(clippy::needless_range_loop)]

use super::block_params::BlockParams;
use super::lanes::{Lanes, E, M, V, W};
use super::math::{atan2, sincos, sincos_quarter};
use crate::backend::batch::Status;
use crate::model::gait::{desired_foot, desired_hip};
use crate::model::indices::IndexSums;
use crate::model::params::Windows;
use crate::model::params::{Params, SimSettings};
use crate::model::state::desired_joints;
use crate::model::{G, N_LEGS};

/// Steps per accumulation block (and between progress reports).
pub const CHUNK: u64 = 256;

// Accumulator slots: energy, torque², hip force², then err² [leg][4]
// (model::indices, shared with the GPU engine).
use crate::model::indices::{
    ACC_ENERGY as A_ENERGY, ACC_ERR as A_ERR, ACC_HIP_FORCE as A_HIP, ACC_TORQUE as A_TORQUE, N_ACC,
};

/// frac(k·Δt/T) per lane: the phase of the cycle at t_k = k·Δt, from the
/// integer k in f64 (exact k, one rounding of Δt/T and of the product), so
/// that it stays accurate for large k (absolute error below 2e-11 at
/// k = 1e10, Δt/T = 1e-5).
#[inline(always)]
pub fn cycle_phase<const F: u8>(k: u64, dt_over_t: &[f64; W]) -> V<F> {
    let mut c0 = [0.0 as E; W];
    for (c, d) in c0.iter_mut().zip(dt_over_t) {
        const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
        let t = k as f64 * d;
        let r = (t + MAGIC) - MAGIC;
        let fl = if r > t { r - 1.0 } else { r };
        *c = (t - fl) as E;
    }
    V(c0)
}

/// Solves H·q̈ = r for one leg, H = [[M·I2, B], [Bᵀ, C]] with
/// B = [[h_x1, h_x2], [h_y1, h_y2]], through the Schur complement
/// S = C − BᵀB/M = [[s11, s12], [s12, s22]] (given): S·θ̈ = r_θ − Bᵀ·r_xy/M,
/// then q̈_xy = (r_xy − B·θ̈)/M. `h` = [h_x1, h_x2, h_y1, h_y2], `sc` =
/// [s11, s12, s22], `r` = [r_x, r_y, r_1, r_2]; returns [ẍ, ÿ, θ̈1, θ̈2].
#[inline(always)]
pub fn solve_leg<const F: u8>(inv_m: V<F>, h: [V<F>; 4], sc: [V<F>; 3], r: [V<F>; 4]) -> [V<F>; 4] {
    let [hx1, hx2, hy1, hy2] = h;
    let [s11, s12, s22] = sc;
    let [rx, ry, r1, r2] = r;
    let u1 = r1 - hx1.mul_add(rx, hy1 * ry) * inv_m;
    let u2 = r2 - hx2.mul_add(rx, hy2 * ry) * inv_m;
    let idet = V::splat(1.0) / s11.mul_add(s22, -(s12 * s12));
    let a1 = s22.mul_add(u1, -(s12 * u2)) * idet;
    let a2 = s11.mul_add(u2, -(s12 * u1)) * idet;
    let ax = (rx - hx1.mul_add(a1, hx2 * a2)) * inv_m;
    let ay = (ry - hy1.mul_add(a1, hy2 * a2)) * inv_m;
    [ax, ay, a1, a2]
}

/// The desired trajectories and joints of one leg at step k (docs/MODEL.md
/// §3 and §4), from the cycle phase `c0` and the leg's phase φ:
/// [θ1d, θ2d, θ̇1d, θ̇2d, r_x, r_y], r being the desired foot relative to the
/// desired hip.
#[inline(always)]
fn desired_leg<const F: u8>(p: &BlockParams, c0: V<F>, phi: &Lanes) -> [V<F>; 6] {
    let s = |x: &Lanes| V::<F>::load(x);
    let zero = V::<F>::splat(0.0);
    let one = V::<F>::splat(1.0);
    let (a, b) = (s(&p.a), s(&p.b));
    let hb = s(&p.hb);
    let (ls, vf) = (s(&p.ls), s(&p.vf));
    // 1. desired foot relative to the desired hip, at the local phase
    let sph = c0 - s(phi);
    let sph = sph.lt(zero).select(sph + one, sph);
    let transfer = sph.lt(s(&p.transfer));
    let u = sph * s(&p.inv_transfer);
    let (sn, cs) = sincos_quarter(u * 4.0);
    let base = ls.neg_mul_add(sph, s(&p.base0));
    let one_m_cs = one - cs;
    let xt = ls.mul_add(
        sn.neg_mul_add(V::splat(0.5 / std::f64::consts::PI), u),
        base,
    );
    let inv_tt = s(&p.inv_tt);
    let vxt = (ls * one_m_cs).mul_add(inv_tt, -vf);
    // cycloid
    let yc = s(&p.half_fc) * one_m_cs;
    let dyc = s(&p.fc_pi) * sn;
    // sinusoid: u' = min(u, 1 − u), σ = −1 for u ≥ ½
    let neg = u.ge(V::splat(0.5));
    let up = u.min(one - u);
    let sig_s = neg.select(-sn, sn);
    let ys = s(&p.two_fc).mul_add(up, -(s(&p.fc_over_pi) * sig_s * cs));
    let dys_abs = s(&p.four_fc) * sn * sn;
    let dys = neg.select(-dys_abs, dys_abs);
    let sinus = p.sinusoid;
    let ysw = sinus.select(ys, yc);
    let dysw = sinus.select(dys, dyc);
    let rx = transfer.select(xt, base + ls);
    let ry = transfer.select(ysw, zero) - hb;
    let vrx = transfer.select(vxt, -vf);
    let vry = transfer.select(dysw * inv_tt, zero);

    // IK (section 4). θ2d = −acos(c2) = −atan2(√(1 − c2²), c2);
    // θ1d = α − γ, α = atan2(r_x, −r_y), γ = atan2(b·sin θ2d, a + b·c2),
    // whose sine and cosine follow from those of α and γ without
    // trigonometry; θ1d is their atan2, taken in (−π/2, 3π/2) (α is
    // in (−π/2, π/2) since the foot is below the hip, γ in [−π, 0]).
    let d2 = rx.mul_add(rx, ry * ry);
    let c2d = ((d2 - s(&p.a2b2)) * s(&p.inv_2ab)).clamp(-one, one);
    let sin2 = ((one - c2d) * (one + c2d)).sqrt();
    let th2d = -atan2(sin2, c2d);
    let s2d = -sin2;
    let k1 = b.mul_add(c2d, a);
    let k2 = b * s2d;
    let inv_d2 = one / d2;
    let s1d = rx.mul_add(k1, ry * k2) * inv_d2;
    let c1d = (-ry).mul_add(k1, rx * k2) * inv_d2;
    let th1d = atan2(s1d, c1d);
    let th1d = th1d
        .lt(V::splat(-std::f64::consts::FRAC_PI_2))
        .select(th1d + std::f64::consts::TAU, th1d);
    let s12d = s1d.mul_add(c2d, c1d * s2d);
    let c12d = c1d.mul_add(c2d, -(s1d * s2d));
    let j11 = a.mul_add(c1d, b * c12d);
    let j12 = b * c12d;
    let j21 = a.mul_add(s1d, b * s12d);
    let j22 = b * s12d;
    let inv_det = one / (s(&p.ab) * s2d);
    let thd1 = j22.mul_add(vrx, -(j12 * vry)) * inv_det;
    let thd2 = j11.mul_add(vry, -(j21 * vrx)) * inv_det;
    [th1d, th2d, thd1, thd2, rx, ry]
}

/// The state, windows and accumulators of one block.
#[derive(Clone, Debug)]
pub struct Block {
    pub p: BlockParams,
    pub dt: E,
    pub x: [Lanes; N_LEGS],
    pub y: [Lanes; N_LEGS],
    pub t1: [Lanes; N_LEGS],
    pub t2: [Lanes; N_LEGS],
    pub vx: [Lanes; N_LEGS],
    pub vy: [Lanes; N_LEGS],
    pub w1: [Lanes; N_LEGS],
    pub w2: [Lanes; N_LEGS],
    pub anchor: [Lanes; N_LEGS],
    pub nc: [Lanes; N_LEGS],
    pub contact: [M; N_LEGS],
    /// Windows per lane; padding lanes have total 0.
    pub warmup: [u64; W],
    pub total: [u64; W],
    /// The step k at which a lane stopped (t = (k + 1)·Δt) and why
    /// (`Status::Diverged` or `Status::Fallen`), if it did.
    pub stopped: [Option<(u64, Status)>; W],
    /// The lowest hip or knee height over the states q_1 … q_stop seen so far.
    pub min_clear: [f64; W],
    part: [Lanes; N_ACC],
    sums: [[f64; W]; N_ACC],
    tau_peak: Lanes,
}

impl Block {
    /// A block of up to `W` instances (`ps` non-empty, at most `W`); the
    /// remaining lanes are padding (copies of the last instance that never
    /// run).
    pub fn new(ps: &[&Params], sim: &SimSettings) -> Self {
        assert!(!ps.is_empty() && ps.len() <= W);
        let mut padded: Vec<&Params> = ps.to_vec();
        while padded.len() < W {
            padded.push(ps[ps.len() - 1]);
        }
        let p = BlockParams::new(&padded, sim.dt);
        let mut b = Block {
            p,
            dt: sim.dt as E,
            x: [Lanes::ZERO; N_LEGS],
            y: [Lanes::ZERO; N_LEGS],
            t1: [Lanes::ZERO; N_LEGS],
            t2: [Lanes::ZERO; N_LEGS],
            vx: [Lanes::ZERO; N_LEGS],
            vy: [Lanes::ZERO; N_LEGS],
            w1: [Lanes::ZERO; N_LEGS],
            w2: [Lanes::ZERO; N_LEGS],
            anchor: [Lanes::ZERO; N_LEGS],
            nc: [Lanes::ZERO; N_LEGS],
            contact: [M::FALSE; N_LEGS],
            warmup: [0; W],
            total: [0; W],
            stopped: [None; W],
            min_clear: [f64::NAN; W],
            part: [Lanes::ZERO; N_ACC],
            sums: [[0.0; W]; N_ACC],
            tau_peak: Lanes::ZERO,
        };
        for (l, pp) in padded.iter().enumerate() {
            // initial state: hips at their desired positions and velocities
            // (x = y = v = 0 in the moving frame), joints from the IK at t = 0
            for i in 0..N_LEGS {
                let hip = desired_hip(pp, i, 0.0);
                let foot = desired_foot(pp, i, 0.0);
                let (th, thd) = desired_joints(pp, &hip, &foot);
                b.t1[i].0[l] = th.x as E;
                b.t2[i].0[l] = th.y as E;
                b.w1[i].0[l] = thd.x as E;
                b.w2[i].0[l] = thd.y as E;
            }
            if l < ps.len() {
                let w = Windows::new(pp, sim);
                b.warmup[l] = w.warmup;
                b.total[l] = w.total();
            }
        }
        b
    }

    /// The number of steps the block runs (the longest lane).
    pub fn steps(&self) -> u64 {
        self.total.iter().copied().max().unwrap_or(0)
    }

    /// Lanes still running at step k.
    fn live(&self, k: u64) -> M {
        M::from_fn(|l| k < self.total[l] && self.stopped[l].is_none())
    }

    /// Lanes whose state at the start of step k, q_k, is still to be checked
    /// for `fallen` (1 ≤ k ≤ total: q_k is the update of step k − 1).
    fn checked(&self, k: u64) -> M {
        M::from_fn(|l| k >= 1 && k <= self.total[l] && self.stopped[l].is_none())
    }

    /// Checks the state q_k held now (after the update of step k − 1) for
    /// the lanes of `lanes`, with `clear` its hip/knee clearance.
    fn check_clearance(&mut self, k: u64, lanes: M, clear: &[E; W]) {
        for l in 0..W {
            if lanes.get(l) {
                let c = clear[l];
                self.min_clear[l] = self.min_clear[l].min(c);
                if c < 0.0 {
                    self.stopped[l] = Some((k - 1, Status::Fallen));
                }
            }
        }
    }

    /// After the last step: checks the final state of the lanes that ran to
    /// the block's last step (the others were checked at the start of the
    /// step after their end).
    pub fn check_final(&mut self) {
        let n = self.steps();
        for l in 0..W {
            if n >= 1 && self.total[l] == n && self.stopped[l].is_none() {
                let legs =
                    (0..N_LEGS).map(|i| ((self.y[i].0[l] + self.p.hb.0[l]), self.t1[i].0[l]));
                let c = crate::model::state::clearance(self.p.a.0[l], legs);
                self.min_clear[l] = self.min_clear[l].min(c);
                if c < 0.0 {
                    self.stopped[l] = Some((n - 1, Status::Fallen));
                }
            }
        }
    }

    /// The index sums of lane l (after the run).
    pub fn sums(&self, l: usize) -> IndexSums {
        let dt = self.dt;
        let mut s = IndexSums {
            energy: self.sums[A_ENERGY][l] * dt,
            torque_sq: self.sums[A_TORQUE][l] * dt,
            hip_force_sq: self.sums[A_HIP][l] * dt,
            tau_peak: self.tau_peak.0[l],
            err_sq: [[0.0; 4]; N_LEGS],
        };
        for i in 0..N_LEGS {
            for c in 0..4 {
                s.err_sq[i][c] = self.sums[A_ERR + 4 * i + c][l];
            }
        }
        s
    }

    fn flush(&mut self) {
        for (s, p) in self.sums.iter_mut().zip(self.part.iter_mut()) {
            for l in 0..W {
                s[l] += p.0[l];
            }
            *p = Lanes::ZERO;
        }
    }

    /// Runs steps [k0, k1) (k1 − k0 ≤ CHUNK), flushing the partial
    /// sums at the end. Returns the instance-steps done by live lanes.
    #[inline(always)]
    pub fn run_chunk<const F: u8>(&mut self, k0: u64, k1: u64) -> u64 {
        let mut done = 0;
        for l in 0..W {
            let end = self.total[l].min(k1);
            if self.stopped[l].is_none() && end > k0 {
                done += end - k0;
            }
        }
        for k in k0..k1 {
            let ev = M::from_fn(|l| k >= self.warmup[l] && k < self.total[l]);
            // steps outside every lane's window skip the index work
            let (bad, clear) = match (ev.any(), self.p.tripod) {
                (true, true) => self.step::<F, true, true>(k, ev),
                (true, false) => self.step::<F, true, false>(k, ev),
                (false, true) => self.step::<F, false, true>(k, ev),
                (false, false) => self.step::<F, false, false>(k, ev),
            };
            // statuses, first event wins: q_k (the update of step k − 1)
            // fallen, then q_{k+1} (this step's update) diverged
            let checked = self.checked(k);
            if checked.any() {
                self.check_clearance(k, checked, &clear.0);
            }
            if bad.any() {
                let live = self.live(k);
                for l in 0..W {
                    if bad.get(l) && live.get(l) {
                        self.stopped[l] = Some((k, Status::Diverged));
                    }
                }
            }
        }
        self.flush();
        done
    }

    /// Whether every lane has finished (its final state checked) or
    /// stopped by step k.
    pub fn finished(&self, k: u64) -> bool {
        !self.checked(k).any() && !self.live(k).any()
    }

    /// Step k (docs/MODEL.md §8): items 1–5, with the indices accumulated
    /// in the lanes of `ev`. Returns the lanes whose new state is not finite,
    /// and the hip/knee clearance of the state the step started from (q_k).
    #[inline(always)]
    fn step<const F: u8, const ACC: bool, const TRIPOD: bool>(
        &mut self,
        k: u64,
        ev: M,
    ) -> (M, V<F>) {
        let p = &self.p;
        let s = |x: &Lanes| V::<F>::load(x);
        let zero = V::<F>::splat(0.0);
        let one = V::<F>::splat(1.0);
        let dt = V::<F>::splat(self.dt);

        // phase of the cycle at t_k, from the integer k
        let c0 = cycle_phase::<F>(k, &p.dt_over_t);

        // body compliance from the hips before the update
        let mut fhx = [zero; N_LEGS];
        let mut fhy = [zero; N_LEGS];
        let (kbx, kby, bbx, bby) = (s(&p.kbx), s(&p.kby), s(&p.bbx), s(&p.bby));
        for &(i, j) in crate::model::forces::BODY_EDGES.iter() {
            let ex = s(&self.x[i]) - s(&self.x[j]);
            let ey = s(&self.y[i]) - s(&self.y[j]);
            let evx = s(&self.vx[i]) - s(&self.vx[j]);
            let evy = s(&self.vy[i]) - s(&self.vy[j]);
            let fx = -(kbx.mul_add(ex, bbx * evx));
            let fy = -(kby.mul_add(ey, bby * evy));
            fhx[i] = fhx[i] + fx;
            fhy[i] = fhy[i] + fy;
            fhx[j] = fhx[j] - fx;
            fhy[j] = fhy[j] - fy;
        }

        let (a, b) = (s(&p.a), s(&p.b));
        let (ka, kb, kh) = (s(&p.ka), s(&p.kb), s(&p.kh));
        let inv_m = s(&p.inv_m);
        let hb = s(&p.hb);
        let vf = s(&p.vf);
        let mut e_energy = zero;
        let mut e_torque = zero;
        let mut e_hip = zero;
        let mut e_peak = zero;
        let mut bad = M::FALSE;
        let mut clear = V::<F>::splat(E::INFINITY);
        let tripod = if TRIPOD {
            [desired_leg(p, c0, &p.phi[0]), desired_leg(p, c0, &p.phi[1])]
        } else {
            [[zero; 6]; 2]
        };

        for i in 0..N_LEGS {
            // 1. desired trajectories and IK at t_k (shared by legs of equal
            // phase in tripod blocks)
            let [th1d, th2d, thd1, thd2, rx, ry] = if TRIPOD {
                tripod[i % 2]
            } else {
                desired_leg(p, c0, &p.phi[i])
            };

            // 2. the leg's state, foot, contact, ground force
            let x = s(&self.x[i]);
            let y = s(&self.y[i]);
            let t1 = s(&self.t1[i]);
            let t2 = s(&self.t2[i]);
            let vx = s(&self.vx[i]);
            let vy = s(&self.vy[i]);
            let w1 = s(&self.w1[i]);
            let w2 = s(&self.w2[i]);
            let (s1, c1) = sincos(t1);
            let (s12, c12) = sincos(t1 + t2);
            // the lowest of hip and knee: y_H and y_H − a·c1
            let yh = y + hb;
            clear = clear.min(yh.min((-a).mul_add(c1, yh)));
            let c2 = c12.mul_add(c1, s12 * s1);
            let s2 = s12.mul_add(c1, -(c12 * s1));
            let j13 = a.mul_add(c1, b * c12);
            let j14 = b * c12;
            let j23 = a.mul_add(s1, b * s12);
            let j24 = b * s12;
            let fx = x + j23;
            let fy = (hb - j13) + y;
            let vfx = j14.mul_add(w2, j13.mul_add(w1, vx + vf));
            let vfy = j24.mul_add(w2, j23.mul_add(w1, vy));
            let now = fy.lt(zero);
            let new = now & !self.contact[i];
            let anchor = new.select(fx, s(&self.anchor[i]));
            let nc = new.select(zero, s(&self.nc[i]));
            let dxa = s(&p.vf_dt).mul_add(nc, fx - anchor);
            let fgx = now.select(-(s(&p.kgx).mul_add(dxa, s(&p.bgx) * vfx)), zero);
            let fgy = now.select((-(s(&p.kgy).mul_add(fy, s(&p.bgy) * vfy))).max(zero), zero);
            anchor.store(&mut self.anchor[i]);
            (nc + one).store(&mut self.nc[i]);
            self.contact[i] = now;

            // 3. control
            let (kp, kd) = (s(&p.kp), s(&p.kd));
            let tpd1 = kp.mul_add(th1d - t1, kd * (thd1 - w1));
            let tpd2 = kp.mul_add(th2d - t2, kd * (thd2 - w2));
            let tf1 = j13.mul_add(fgx, j23 * fgy);
            let tf2 = j14.mul_add(fgx, j24 * fgy);
            let kf = fy.le(s(&p.yf0)).select(s(&p.kf_low), s(&p.kf_high));
            let tc1 = kf * (tpd1 - tf1);
            let tc2 = kf * (tpd2 - tf2);
            let tmax = s(&p.tau_max);
            let tm1 = tc1.clamp(-tmax, tmax);
            let tm2 = tc2.clamp(-tmax, tmax);

            // 4. indices (the window mask is applied below)
            if ACC {
                e_energy = e_energy + (tm1 * w1).abs() + (tm2 * w2).abs();
                e_torque = tm1.mul_add(tm1, tm2.mul_add(tm2, e_torque));
                e_hip = fhx[i].mul_add(fhx[i], fhy[i].mul_add(fhy[i], e_hip));
                e_peak = e_peak.max(tc1.abs()).max(tc2.abs());
                let errs = [x, y, rx - fx, (ry + hb) - fy];
                for (c, e) in errs.iter().enumerate() {
                    let slot = &mut self.part[A_ERR + 4 * i + c];
                    ev.select(e.mul_add(*e, s(slot)), s(slot)).store(slot);
                }
            }

            // 5. dynamics: H·q̈ = τ + J_Hᵀ·F_RH + J_Fᵀ·F_RF − c − g, by the
            // Schur complement of the hip block M·I2
            let hx1 = ka.mul_add(c1, kb * c12);
            let hx2 = kb * c12;
            let hy1 = ka.mul_add(s1, kb * s12);
            let hy2 = kb * s12;
            let w1sq = w1 * w1;
            let om = w1 + w2;
            let omsq = om * om;
            let cx = -(ka * s1).mul_add(w1sq, kb * s12 * omsq);
            let cy = (ka * c1).mul_add(w1sq, kb * c12 * omsq);
            let khs2 = kh * s2;
            let cq1 = -(khs2 * (w1 + w1 + w2) * w2);
            let cq2 = khs2 * w1sq;
            let rxx = fhx[i] + fgx - cx;
            let ryy = fhy[i] + fgy - cy - s(&p.mg);
            let r1 = tm1 + tf1 - cq1 - hy1 * G as E;
            let r2 = tm2 + tf2 - cq2 - hy2 * G as E;
            let s11 = s(&p.s11k).mul_add(c2, s(&p.s11c));
            let s12 = s(&p.s12k).mul_add(c2, s(&p.s12c));
            let [ax, ay, a1, a2] = solve_leg(
                inv_m,
                [hx1, hx2, hy1, hy2],
                [s11, s12, s(&p.s22)],
                [rxx, ryy, r1, r2],
            );
            let vx = dt.mul_add(ax, vx);
            let vy = dt.mul_add(ay, vy);
            let w1 = dt.mul_add(a1, w1);
            let w2 = dt.mul_add(a2, w2);
            let x = dt.mul_add(vx, x);
            let y = dt.mul_add(vy, y);
            let t1 = dt.mul_add(w1, t1);
            let t2 = dt.mul_add(w2, t2);
            let sum = ((x + y) + (t1 + t2)) + ((vx + vy) + (w1 + w2));
            bad = bad | !sum.is_finite();
            x.store(&mut self.x[i]);
            y.store(&mut self.y[i]);
            t1.store(&mut self.t1[i]);
            t2.store(&mut self.t2[i]);
            vx.store(&mut self.vx[i]);
            vy.store(&mut self.vy[i]);
            w1.store(&mut self.w1[i]);
            w2.store(&mut self.w2[i]);
        }
        if ACC {
            for (slot, e) in [(A_ENERGY, e_energy), (A_TORQUE, e_torque), (A_HIP, e_hip)] {
                let acc = &mut self.part[slot];
                ev.select(s(acc) + e, s(acc)).store(acc);
            }
            let tp = s(&self.tau_peak);
            ev.select(tp.max(e_peak), tp).store(&mut self.tau_peak);
        }
        (bad, clear)
    }
}

#[cfg(test)]
#[path = "kernel_tests.rs"]
mod tests;
