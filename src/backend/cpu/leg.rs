//! The named steps of one leg's step on lanes (docs/MODEL.md §8), each the
//! twin of a model function of the same name (the table in
//! docs/ARCHITECTURE.md, "One leg step, three engines"): `desired_joints`,
//! `body_forces`, `foot_kinematics`, `ground_force`, `cascade`,
//! `accumulate`, `accelerations` (with `solve_leg`) and `integrate`.
//! `Block::step` calls them in this order; all are `#[inline(always)]`, so
//! the compiled step is the one long lane loop it was before the split.
//!
//! Frame (see `kernel`): x = x_H − X_i − V_F·t_k, v_x = ẋ_H − V_F,
//! y = y_H − H_B; the foot's x is in the same frame.

use super::block_params::BlockParams;
use super::lanes::{Lanes, E, M, V};
use super::math::{atan2, sincos, sincos_quarter};
use crate::model::{G, N_LEGS};

/// The desired joints of one leg at one step, and the desired foot
/// relative to the desired hip.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DesiredJoints<const F: u8> {
    /// θ1d, θ2d
    pub th1: V<F>,
    pub th2: V<F>,
    /// θ̇1d, θ̇2d
    pub(crate) w1: V<F>,
    pub(crate) w2: V<F>,
    /// r = p_Fd − p_Hd
    pub(crate) rx: V<F>,
    pub(crate) ry: V<F>,
}

impl<const F: u8> DesiredJoints<F> {
    pub(crate) const ZERO: Self = {
        let z = V([0.0; super::lanes::W]);
        DesiredJoints {
            th1: z,
            th2: z,
            w1: z,
            w2: z,
            rx: z,
            ry: z,
        }
    };
}

/// Desired trajectories and IK (docs/MODEL.md §3 and §4; the model's
/// `state::desired_joints` of `gait::foot_relative`), from the cycle phase
/// `c0` and the leg's phase φ.
#[inline(always)]
pub(crate) fn desired_joints<const F: u8>(
    p: &BlockParams,
    c0: V<F>,
    phi: &Lanes,
) -> DesiredJoints<F> {
    let s = |x: &Lanes| V::<F>::load(x);
    let zero = V::<F>::splat(0.0);
    let one = V::<F>::splat(1.0);
    let (a, b) = (s(&p.l1), s(&p.l2));
    let hb = s(&p.body_height);
    let (ls, vf) = (s(&p.step_length), s(&p.velocity));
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
    DesiredJoints {
        th1: th1d,
        th2: th2d,
        w1: thd1,
        w2: thd2,
        rx,
        ry,
    }
}

/// F_RH of every hip from the hips before the update (the model's
/// `forces::body_forces`), summed over `BODY_EDGES` in its order:
/// ([F_x; 6], [F_y; 6]).
#[inline(always)]
pub(crate) fn body_forces<const F: u8>(
    p: &BlockParams,
    pos: [&[Lanes; N_LEGS]; 2],
    vel: [&[Lanes; N_LEGS]; 2],
) -> ([V<F>; N_LEGS], [V<F>; N_LEGS]) {
    let s = |x: &Lanes| V::<F>::load(x);
    let [x, y] = pos;
    let [vx, vy] = vel;
    let zero = V::<F>::splat(0.0);
    let mut fhx = [zero; N_LEGS];
    let mut fhy = [zero; N_LEGS];
    let (kbx, kby) = (s(&p.body_kx), s(&p.body_ky));
    let (bbx, bby) = (s(&p.body_bx), s(&p.body_by));
    for &(i, j) in crate::model::forces::BODY_EDGES.iter() {
        let ex = s(&x[i]) - s(&x[j]);
        let ey = s(&y[i]) - s(&y[j]);
        let evx = s(&vx[i]) - s(&vx[j]);
        let evy = s(&vy[i]) - s(&vy[j]);
        let fx = -(kbx.mul_add(ex, bbx * evx));
        let fy = -(kby.mul_add(ey, bby * evy));
        fhx[i] = fhx[i] + fx;
        fhy[i] = fhy[i] + fy;
        fhx[j] = fhx[j] - fx;
        fhy[j] = fhy[j] - fy;
    }
    (fhx, fhy)
}

/// One leg's state on lanes: q = [x, y, θ1, θ2] and q̇ = [v_x, v_y, θ̇1, θ̇2]
/// in the moving frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LegLanes<const F: u8> {
    pub q: [V<F>; 4],
    pub v: [V<F>; 4],
}

/// The foot of a leg's state: the sines and cosines of the joints, the
/// Jacobian J_r = [[j13, j14], [j23, j24]], the foot's position (x in the
/// moving frame, y absolute) and velocity (absolute), and min(y_H, y_K).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Foot<const F: u8> {
    pub s1: V<F>,
    pub(crate) c1: V<F>,
    pub(crate) s12: V<F>,
    pub(crate) c12: V<F>,
    pub s2: V<F>,
    pub(crate) c2: V<F>,
    pub(crate) j13: V<F>,
    pub(crate) j14: V<F>,
    pub(crate) j23: V<F>,
    pub(crate) j24: V<F>,
    pub(crate) fx: V<F>,
    pub fy: V<F>,
    pub(crate) vfx: V<F>,
    pub(crate) vfy: V<F>,
    /// the lowest of hip and knee: min(y_H, y_H − a·c1)
    pub clear: V<F>,
}

/// Foot position, velocity and Jacobian of the state (the model's
/// `kinematics::foot_kinematics`), and the hip/knee clearance.
#[inline(always)]
pub(crate) fn foot_kinematics<const F: u8>(p: &BlockParams, leg: &LegLanes<F>) -> Foot<F> {
    let s = |x: &Lanes| V::<F>::load(x);
    let (a, b) = (s(&p.l1), s(&p.l2));
    let hb = s(&p.body_height);
    let [x, y, t1, t2] = leg.q;
    let [vx, vy, w1, w2] = leg.v;
    let (s1, c1) = sincos(t1);
    let (s12, c12) = sincos(t1 + t2);
    // the lowest of hip and knee: y_H and y_H − a·c1
    let yh = y + hb;
    let clear = yh.min((-a).mul_add(c1, yh));
    let c2 = c12.mul_add(c1, s12 * s1);
    let s2 = s12.mul_add(c1, -(c12 * s1));
    let j13 = a.mul_add(c1, b * c12);
    let j14 = b * c12;
    let j23 = a.mul_add(s1, b * s12);
    let j24 = b * s12;
    let fx = x + j23;
    let fy = (hb - j13) + y;
    let vfx = j14.mul_add(w2, j13.mul_add(w1, vx + s(&p.velocity)));
    let vfy = j24.mul_add(w2, j23.mul_add(w1, vy));
    Foot {
        s1,
        c1,
        s12,
        c12,
        s2,
        c2,
        j13,
        j14,
        j23,
        j24,
        fx,
        fy,
        vfx,
        vfy,
        clear,
    }
}

/// A foot's contact: whether it was in contact at the last step, its
/// anchor (the foot's x at touchdown, in the frame of that step) and the
/// steps since touchdown.
pub(crate) struct ContactLanes<'a> {
    pub contact: &'a mut M,
    pub anchor: &'a mut Lanes,
    pub(crate) nc: &'a mut Lanes,
}

/// Contact, anchor and F_RF (the model's `forces::ground_force`):
/// x_F − x_A = x_F,rel − x_A,rel + V_F·Δt·n. Returns [F_x, F_y].
#[inline(always)]
pub(crate) fn ground_force<const F: u8>(
    p: &BlockParams,
    foot: &Foot<F>,
    c: ContactLanes,
) -> [V<F>; 2] {
    let s = |x: &Lanes| V::<F>::load(x);
    let zero = V::<F>::splat(0.0);
    let one = V::<F>::splat(1.0);
    let (fx, fy) = (foot.fx, foot.fy);
    let now = fy.lt(zero);
    let new = now & !*c.contact;
    let anchor = new.select(fx, s(c.anchor));
    let nc = new.select(zero, s(c.nc));
    let dxa = s(&p.vf_dt).mul_add(nc, fx - anchor);
    let (kgx, bgx) = (s(&p.ground_kx), s(&p.ground_bx));
    let (kgy, bgy) = (s(&p.ground_ky), s(&p.ground_by));
    let fgx = now.select(-(kgx.mul_add(dxa, bgx * foot.vfx)), zero);
    let fgy = now.select((-(kgy.mul_add(fy, bgy * foot.vfy))).max(zero), zero);
    anchor.store(c.anchor);
    (nc + one).store(c.nc);
    *c.contact = now;
    [fgx, fgy]
}

/// One leg's torques: τ_F (rows θ1, θ2 of J_Fᵀ·F_RF), τ_C and τ_m.
#[derive(Clone, Copy, Debug)]
pub struct Torques<const F: u8> {
    pub(crate) tf: [V<F>; 2],
    pub demanded: [V<F>; 2],
    pub applied: [V<F>; 2],
}

/// The cascade controller (the model's `control::cascade`): τ_C =
/// Kf·(τ_PD − τ_F), τ_m = clamp(τ_C, ±τ_max).
#[inline(always)]
pub fn cascade<const F: u8>(
    p: &BlockParams,
    d: &DesiredJoints<F>,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    fg: [V<F>; 2],
) -> Torques<F> {
    let s = |x: &Lanes| V::<F>::load(x);
    let [_, _, t1, t2] = leg.q;
    let [_, _, w1, w2] = leg.v;
    let [fgx, fgy] = fg;
    let (kp, kd) = (s(&p.kp), s(&p.kd));
    let tpd1 = kp.mul_add(d.th1 - t1, kd * (d.w1 - w1));
    let tpd2 = kp.mul_add(d.th2 - t2, kd * (d.w2 - w2));
    let tf1 = foot.j13.mul_add(fgx, foot.j23 * fgy);
    let tf2 = foot.j14.mul_add(fgx, foot.j24 * fgy);
    let kf = foot
        .fy
        .le(s(&p.foot_threshold))
        .select(s(&p.kf_low), s(&p.kf_high));
    let tc1 = kf * (tpd1 - tf1);
    let tc2 = kf * (tpd2 - tf2);
    let tmax = s(&p.tau_max);
    let tm1 = tc1.clamp(-tmax, tmax);
    let tm2 = tc2.clamp(-tmax, tmax);
    Torques {
        tf: [tf1, tf2],
        demanded: [tc1, tc2],
        applied: [tm1, tm2],
    }
}

/// A step's sums over the legs (before Δt): Σ|τ_m·θ̇|, Σ τ_m², Σ |F_RH|²,
/// and max |τ_C|.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepSums<const F: u8> {
    pub energy: V<F>,
    pub(crate) torque: V<F>,
    pub hip: V<F>,
    pub peak: V<F>,
}

/// Adds one leg to the step's sums and its squared errors [x_H, y_H, x_F,
/// y_F] to its four error slots `err` in the lanes of `ev` (the model's
/// `indices::accumulate`, without its Δt, which the block applies).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn accumulate<const F: u8>(
    p: &BlockParams,
    sums: &mut StepSums<F>,
    err: &mut [Lanes],
    ev: M,
    d: &DesiredJoints<F>,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    tq: &Torques<F>,
    fh: [V<F>; 2],
) {
    let s = |x: &Lanes| V::<F>::load(x);
    let [x, y, _, _] = leg.q;
    let [_, _, w1, w2] = leg.v;
    let [tm1, tm2] = tq.applied;
    let [tc1, tc2] = tq.demanded;
    let [fhx, fhy] = fh;
    sums.energy = sums.energy + (tm1 * w1).abs() + (tm2 * w2).abs();
    sums.torque = tm1.mul_add(tm1, tm2.mul_add(tm2, sums.torque));
    sums.hip = fhx.mul_add(fhx, fhy.mul_add(fhy, sums.hip));
    sums.peak = sums.peak.max(tc1.abs()).max(tc2.abs());
    let hb = s(&p.body_height);
    let errs = [x, y, d.rx - foot.fx, (d.ry + hb) - foot.fy];
    for (slot, e) in err.iter_mut().zip(errs.iter()) {
        ev.select(e.mul_add(*e, s(slot)), s(slot)).store(slot);
    }
}

/// Solves H·q̈ = r for one leg, H = [[M·I2, B], [Bᵀ, C]] with
/// B = [[h_x1, h_x2], [h_y1, h_y2]], through the Schur complement
/// S = C − BᵀB/M = [[s11, s12], [s12, s22]] (given): S·θ̈ = r_θ − Bᵀ·r_xy/M,
/// then q̈_xy = (r_xy − B·θ̈)/M. `h` = [h_x1, h_x2, h_y1, h_y2], `sc` =
/// [s11, s12, s22], `r` = [r_x, r_y, r_1, r_2]; returns [ẍ, ÿ, θ̈1, θ̈2].
#[inline(always)]
pub(crate) fn solve_leg<const F: u8>(
    inv_m: V<F>,
    h: [V<F>; 4],
    sc: [V<F>; 3],
    r: [V<F>; 4],
) -> [V<F>; 4] {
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

/// The accelerations of docs/MODEL.md §8 item 5 (the model's
/// `dynamics::accelerations`): H·q̈ = τ + J_Hᵀ·F_RH + J_Fᵀ·F_RF − c − g,
/// solved by the Schur complement of the hip block M·I2 (`solve_leg`).
#[inline(always)]
pub(crate) fn accelerations<const F: u8>(
    p: &BlockParams,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    tq: &Torques<F>,
    fh: [V<F>; 2],
    fg: [V<F>; 2],
) -> [V<F>; 4] {
    let s = |x: &Lanes| V::<F>::load(x);
    let (ka, kb, kh) = (s(&p.ka), s(&p.kb), s(&p.kh));
    let (s1, c1, s12, c12) = (foot.s1, foot.c1, foot.s12, foot.c12);
    let [_, _, w1, w2] = leg.v;
    let hx1 = ka.mul_add(c1, kb * c12);
    let hx2 = kb * c12;
    let hy1 = ka.mul_add(s1, kb * s12);
    let hy2 = kb * s12;
    let w1sq = w1 * w1;
    let om = w1 + w2;
    let omsq = om * om;
    let cx = -(ka * s1).mul_add(w1sq, kb * s12 * omsq);
    let cy = (ka * c1).mul_add(w1sq, kb * c12 * omsq);
    let khs2 = kh * foot.s2;
    let cq1 = -(khs2 * (w1 + w1 + w2) * w2);
    let cq2 = khs2 * w1sq;
    let rxx = fh[0] + fg[0] - cx;
    let ryy = fh[1] + fg[1] - cy - s(&p.mg);
    let r1 = tq.applied[0] + tq.tf[0] - cq1 - hy1 * G as E;
    let r2 = tq.applied[1] + tq.tf[1] - cq2 - hy2 * G as E;
    let s11 = s(&p.s11k).mul_add(foot.c2, s(&p.s11c));
    let s12 = s(&p.s12k).mul_add(foot.c2, s(&p.s12c));
    solve_leg(
        s(&p.inv_m),
        [hx1, hx2, hy1, hy2],
        [s11, s12, s(&p.s22)],
        [rxx, ryy, r1, r2],
    )
}

/// Semi-implicit Euler (the model's `dynamics::integrate`): q̇ += Δt·q̈,
/// then q += Δt·q̇ (exact in the moving frame, see `kernel`).
#[inline(always)]
pub(crate) fn integrate<const F: u8>(dt: V<F>, leg: &LegLanes<F>, qdd: [V<F>; 4]) -> LegLanes<F> {
    let [x, y, t1, t2] = leg.q;
    let [vx, vy, w1, w2] = leg.v;
    let [ax, ay, a1, a2] = qdd;
    let vx = dt.mul_add(ax, vx);
    let vy = dt.mul_add(ay, vy);
    let w1 = dt.mul_add(a1, w1);
    let w2 = dt.mul_add(a2, w2);
    let x = dt.mul_add(vx, x);
    let y = dt.mul_add(vy, y);
    let t1 = dt.mul_add(w1, t1);
    let t2 = dt.mul_add(w2, t2);
    LegLanes {
        q: [x, y, t1, t2],
        v: [vx, vy, w1, w2],
    }
}
