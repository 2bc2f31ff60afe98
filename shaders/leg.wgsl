// The leg step of shaders/hexapod.wgsl: leg() and the named steps it is
// made of, appended to the kernel source by src/backend/gpu/kernel.rs (WGSL
// declarations are order-independent; this file uses the kernel's structs
// State, Control, Acc and Params, and its helpers swing, acc_add, is_finite,
// two_sum, p_sincos2 and the m_* trigonometry). The event location of a
// part (first_event and its steps) is in shaders/events.wgsl.

// One leg over one part of a step, before its update: what it adds to the
// sums (energy, torque², hip force², before the part's duration; the peak
// |τ_C| and the hip and foot errors, before their weight), its q̈, and the
// foot height and contact at the part's start.
struct LegOut {
    energy: real,
    torque_sq: real,
    force_sq: real,
    // max(|τ_C1|, |τ_C2|)
    tau: real,
    // [x_H, y_H, x_F, y_F] desired − actual
    err: vec4<real>,
    qdd: vec4<real>,
    // the foot height y_F (hi + lo folded) at the part's start
    fy: real,
    contact: bool,
    // min(y_H, y_K) of the state the part started from
    clear: real,
}

// ------------------------------------------ the leg step, one named step each
// (the vocabulary of docs/ARCHITECTURE.md: the same names in src/model, the
// CPU's src/backend/cpu/leg.rs and here). Each is called with a constant leg
// index i, so that after inlining every array index is a constant.

// The desired joints θd, θ̇d and the desired foot relative to the desired hip
// (r_x, y_Fd): docs/MODEL.md §3–4.
struct DesiredJoints {
    th1: real,
    th2: real,
    w1: real,
    w2: real,
    rx: real,
    yfd: real,
}

// Desired trajectories (relative to the desired hip) and IK at the cycle
// fraction f for a leg of phase phi.
fn desired_joints(p: Params, phi: real, f: real) -> DesiredJoints {
    let a = p.l1;
    let b = p.l2;
    let s = fract(f - phi);
    let base = p.foot_offset - p.step_length * (s + 0.5 * p.beta);
    var rx: real;
    var yfd: real;
    var rvx: real;
    var rvy: real;
    if s < 1.0 - p.beta {
        let u = s / (1.0 - p.beta);
        let sw = swing(u, p.foot_clearance, p.profile);
        rx = base + p.step_length * sw.x;
        yfd = sw.z;
        rvx = p.step_length * sw.y / p.t_transfer - p.velocity;
        rvy = sw.w / p.t_transfer;
    } else {
        rx = base + p.step_length;
        yfd = 0.0;
        rvx = -p.velocity;
        rvy = 0.0;
    }
    let ry = yfd - p.body_height;
    let cos2d = clamp((rx * rx + ry * ry - a * a - b * b) / (2.0 * a * b), -1.0, 1.0);
    let th2d = -m_acos(cos2d);
    let s2d = m_sin(th2d);
    let c2d = m_cos(th2d);
    let th1d = m_atan2(rx, -ry) - m_atan2(b * s2d, a + b * c2d);
    let s1d = m_sin(th1d);
    let c1d = m_cos(th1d);
    let s12d = m_sin(th1d + th2d);
    let c12d = m_cos(th1d + th2d);
    let j00 = a * c1d + b * c12d;
    let j01 = b * c12d;
    let j10 = a * s1d + b * s12d;
    let j11 = b * s12d;
    let det = j00 * j11 - j01 * j10;
    let w1d = (j11 * rvx - j01 * rvy) / det;
    let w2d = (-j10 * rvx + j00 * rvy) / det;
    return DesiredJoints(th1d, th2d, w1d, w2d, rx, yfd);
}

// The foot of leg i's state: sines and cosines, the Jacobian J_r
// [[jx1, jx2], [jy1, jy2]], the foot (x relative to the nominal hip, as hi +
// lo sums) and its velocity, and min(y_H, y_K).
struct Foot {
    s1: real,
    c1: real,
    s12: real,
    c12: real,
    s2: real,
    c2: real,
    jx1: real,
    jx2: real,
    jy1: real,
    jy2: real,
    fxr: real,
    fy: real,
    fvx: real,
    fvy: real,
    clear: real,
}

fn foot_kinematics(i: u32, p: Params, st: ptr<function, State>) -> Foot {
    let o = 4u * i;
    let a = p.l1;
    let b = p.l2;
    let xr = (*st).q[o];
    let yh = (*st).q[o + 1u];
    let th1 = (*st).q[o + 2u];
    let th2 = (*st).q[o + 3u];
    let vx = (*st).v[o];
    let vy = (*st).v[o + 1u];
    let w1 = (*st).v[o + 2u];
    let w2 = (*st).v[o + 3u];
    let sc1 = p_sincos2(th1);
    let th12 = two_sum(th1, th2);
    let sc12 = p_sincos2(th12.x);
    let s1 = sc1.x;
    let c1 = sc1.z;
    let s12 = sc12.x;
    let c12 = sc12.z;
    let s2 = m_sin(th2);
    let c2 = m_cos(th2);
    let jx1 = a * c1 + b * c12;
    let jx2 = b * c12;
    let jy1 = a * s1 + b * s12;
    let jy2 = b * s12;
    // the foot as hi + lo sums: the low parts of the state, of θ1 + θ2 and
    // of the sines and cosines enter to first order
    let d1 = (*st).q_lo[o + 2u];
    let d12 = (d1 + (*st).q_lo[o + 3u]) + th12.y;
    let fx1 = two_sum(a * s1, b * s12);
    let fx2 = two_sum(xr, fx1.x);
    let fxr = fx2.x + (((fx1.y + fx2.y) + (*st).q_lo[o])
        + (a * (sc1.y + c1 * d1) + b * (sc12.y + c12 * d12)));
    let fy1 = two_sum(yh, -(a * c1));
    let clear = min(yh, fy1.x + (fy1.y + (*st).q_lo[o + 1u]));
    let fy = foot_y(p, vec3<real>(yh, th1, th2), vec3<real>((*st).q_lo[o + 1u], d1, (*st).q_lo[o + 3u]));
    let fvx = vx + jx1 * w1 + jx2 * w2;
    let fvy = vy + jy1 * w1 + jy2 * w2;
    return Foot(s1, c1, s12, c12, s2, c2, jx1, jx2, jy1, jy2, fxr, fy, fvx, fvy, clear);
}

// The foot height y_F of [y_H, θ1, θ2] held as hi + lo (q, lo) as a
// compensated sum: the low parts of the state, of θ1 + θ2 and of the sines
// and cosines enter to first order. foot_kinematics and the event location
// (path_height) both use it, so that the foot height a part is cut at is
// the one the next part starts from, to the last bit.
fn foot_y(p: Params, q: vec3<real>, lo: vec3<real>) -> real {
    let a = p.l1;
    let b = p.l2;
    let sc1 = p_sincos2(q.y);
    let th12 = two_sum(q.y, q.z);
    let sc12 = p_sincos2(th12.x);
    let d12 = (lo.y + lo.z) + th12.y;
    let fy1 = two_sum(q.x, -(a * sc1.z));
    let fy2 = two_sum(fy1.x, -(b * sc12.z));
    return fy2.x + (((fy1.y + fy2.y) + lo.x)
        - (a * (sc1.w - sc1.x * lo.y) + b * (sc12.w - sc12.x * d12)));
}

// F_RF of leg i and its contact flag.
struct Ground {
    gx: real,
    gy: real,
    contact: bool,
}

// Contact, anchor (the state at touchdown) and F_RF of leg i at the start
// of a part of step k, the fraction s of the step in (docs/MODEL.md §8 item
// 6: a touchdown inside a step sets the anchor there). At the first part of
// step 0 (`first`) the contact is the host's f64 decision.
fn ground_force(i: u32, p: Params, k: u32, s: real, first: bool, ft: Foot,
                st: ptr<function, State>, ctl: ptr<function, Control>) -> Ground {
    let o = 4u * i;
    let a = p.l1;
    let b = p.l2;
    let xr = (*st).q[o];
    let th1 = (*st).q[o + 2u];
    let th2 = (*st).q[o + 3u];
    let now = select(ft.fy < 0.0, ((*ctl).first_contact & (1u << i)) != 0u, first);
    let before = ((*ctl).contact & (1u << i)) != 0u;
    let t = 6u * i;
    if now && !before {
        (*st).touch[t] = xr;
        (*st).touch[t + 1u] = (*st).q_lo[o];
        (*st).touch[t + 2u] = th1;
        (*st).touch[t + 3u] = (*st).q_lo[o + 2u];
        (*st).touch[t + 4u] = th2;
        (*st).touch[t + 5u] = (*st).q_lo[o + 3u];
        (*ctl).touchdown[i] = k;
        (*st).touch_s[i] = s;
    }
    var gx: real;
    var gy: real;
    gx = 0.0;
    gy = 0.0;
    if now {
        // x_F − x_A as a difference of states: the hip's displacement plus
        // sin A − sin B = 2·cos((A + B)/2)·sin((A − B)/2) for each link, so
        // that its error scales with the displacement since touchdown, not
        // with |x_F| (in f32 an anchor error of ~3e-8 m biases the ground
        // spring for the whole stance and shifts the indices by ~1e-3)
        let dx = (xr - (*st).touch[t]) + ((*st).q_lo[o] - (*st).touch[t + 1u]);
        let d1 = (th1 - (*st).touch[t + 2u]) + ((*st).q_lo[o + 2u] - (*st).touch[t + 3u]);
        let d2 = (th2 - (*st).touch[t + 4u]) + ((*st).q_lo[o + 3u] - (*st).touch[t + 5u]);
        let d12 = d1 + d2;
        let t12 = (*st).touch[t + 2u] + (*st).touch[t + 4u];
        let link = a * (2.0 * m_cos((*st).touch[t + 2u] + 0.5 * d1) * m_sin(0.5 * d1))
            + b * (2.0 * m_cos(t12 + 0.5 * d12) * m_sin(0.5 * d12));
        // V_F·(t − t_c), t − t_c = (k − k_c + s − s_c)·Δt
        let since = real(k - (*ctl).touchdown[i]) + (s - (*st).touch_s[i]);
        let dxa = (dx + link) + p.velocity * (since * p.dt);
        gx = -p.ground_kx * dxa - p.ground_bx * ft.fvx;
        gy = max(0.0, -p.ground_ky * ft.fy - p.ground_by * ft.fvy);
    }
    return Ground(gx, gy, now);
}

// τ_C (tc) and τ_m (tm) of one leg.
struct Torques {
    tc1: real,
    tc2: real,
    tm1: real,
    tm2: real,
}

// The cascade controller (docs/MODEL.md §7) at the joints θ, θ̇.
fn cascade(p: Params, d: DesiredJoints, th1: real, th2: real, w1: real, w2: real,
           ft: Foot, g: Ground) -> Torques {
    let pd1 = p.kp * (d.th1 - th1) + p.kd * (d.w1 - w1);
    let pd2 = p.kp * (d.th2 - th2) + p.kd * (d.w2 - w2);
    let tf1 = ft.jx1 * g.gx + ft.jy1 * g.gy;
    let tf2 = ft.jx2 * g.gx + ft.jy2 * g.gy;
    let kf = select(p.kf_high, p.kf_low, ft.fy <= p.foot_threshold);
    let tc1 = kf * (pd1 - tf1);
    let tc2 = kf * (pd2 - tf2);
    let tm1 = clamp(tc1, -p.tau_max, p.tau_max);
    let tm2 = clamp(tc2, -p.tau_max, p.tau_max);
    return Torques(tc1, tc2, tm1, tm2);
}

// What leg i's part adds to the sums (*out: energy, torque², hip force²,
// before the part's duration; the peak |τ_C| and the errors of hip x
// relative to the nominal hip, hip y, foot x and y, before their weight;
// `weigh` adds them).
fn accumulate(tq: Torques, w1: real, w2: real, fh: vec2<real>, xr: real, yh: real,
              p: Params, d: DesiredJoints, ft: Foot, out: ptr<function, LegOut>) {
    (*out).energy = abs(tq.tm1 * w1) + abs(tq.tm2 * w2);
    (*out).torque_sq = tq.tm1 * tq.tm1 + tq.tm2 * tq.tm2;
    (*out).force_sq = fh.x * fh.x + fh.y * fh.y;
    (*out).tau = max(abs(tq.tc1), abs(tq.tc2));
    (*out).err = vec4<real>(-xr, p.body_height - yh, d.rx - ft.fxr, d.yfd - ft.fy);
}

// In the evaluation window: tau_p and leg i's squared errors, weighted by w
// (the part's share h/Δt of the step: the errors count once per step,
// docs/MODEL.md §9).
fn weigh(i: u32, eval: bool, out: LegOut, w: real, acc: ptr<function, Acc>) {
    let o = 4u * i;
    if eval {
        (*acc).tau_peak = max((*acc).tau_peak, out.tau);
        let e = out.err;
        acc_add(acc, ACC_ERR + o, w * (e.x * e.x));
        acc_add(acc, ACC_ERR + 1u + o, w * (e.y * e.y));
        acc_add(acc, ACC_ERR + 2u + o, w * (e.z * e.z));
        acc_add(acc, ACC_ERR + 3u + o, w * (e.w * e.w));
    }
}

// q̈ of one leg (docs/MODEL.md §8 item 5): H = [[M·I2, B], [Bᵀ, C]], solved
// by the Schur complement S = C − BᵀB/M.
fn accelerations(p: Params, ft: Foot, w1: real, w2: real, fh: vec2<real>, g: Ground,
                 tq: Torques) -> vec4<real> {
    let a = p.l1;
    let b = p.l2;
    let m1 = p.m1;
    let m2 = p.m2;
    let mt = p.m_total;
    let s1 = ft.s1;
    let c1 = ft.c1;
    let s12 = ft.s12;
    let c12 = ft.c12;
    let s2 = ft.s2;
    let c2 = ft.c2;
    let gx = g.gx;
    let gy = g.gy;
    let hx1 = m1 * (0.5 * a) * c1 + m2 * (a * c1 + (0.5 * b) * c12);
    let hx2 = m2 * (0.5 * b) * c12;
    let hy1 = m1 * (0.5 * a) * s1 + m2 * (a * s1 + (0.5 * b) * s12);
    let hy2 = m2 * (0.5 * b) * s12;
    let h11 = p.i1 + m1 * a * a * 0.25 + p.i2 + m2 * (a * a + b * b * 0.25 + a * b * c2);
    let h12 = p.i2 + m2 * (b * b * 0.25 + (0.5 * a * b) * c2);
    let h22 = p.i2 + m2 * b * b * 0.25;
    let om = w1 + w2;
    let cx = -m1 * (0.5 * a) * s1 * w1 * w1 - m2 * (a * s1 * w1 * w1 + (0.5 * b) * s12 * om * om);
    let cy = m1 * (0.5 * a) * c1 * w1 * w1 + m2 * (a * c1 * w1 * w1 + (0.5 * b) * c12 * om * om);
    let cc1 = -m2 * (0.5 * a * b) * s2 * (2.0 * w1 * w2 + w2 * w2);
    let cc2 = m2 * (0.5 * a * b) * s2 * w1 * w1;
    let g1 = G * (m1 * (0.5 * a) * s1 + m2 * (a * s1 + (0.5 * b) * s12));
    let g2 = G * m2 * (0.5 * b) * s12;
    let rhx = fh.x + gx - cx;
    let rhy = fh.y + gy - cy - mt * G;
    let rh1 = tq.tm1 + ft.jx1 * gx + ft.jy1 * gy - cc1 - g1;
    let rh2 = tq.tm2 + ft.jx2 * gx + ft.jy2 * gy - cc2 - g2;
    let sa11 = h11 - (hx1 * hx1 + hy1 * hy1) / mt;
    let sa12 = h12 - (hx1 * hx2 + hy1 * hy2) / mt;
    let sa22 = h22 - (hx2 * hx2 + hy2 * hy2) / mt;
    let r1 = rh1 - (hx1 * rhx + hy1 * rhy) / mt;
    let r2 = rh2 - (hx2 * rhx + hy2 * rhy) / mt;
    let sdet = sa11 * sa22 - sa12 * sa12;
    let a1 = (sa22 * r1 - sa12 * r2) / sdet;
    let a2 = (sa11 * r2 - sa12 * r1) / sdet;
    return vec4<real>((rhx - hx1 * a1 - hx2 * a2) / mt, (rhy - hy1 * a1 - hy2 * a2) / mt, a1, a2);
}

// Semi-implicit Euler of leg i over dt seconds (Δt, or a part of it; x
// relative to the moving nominal hip), as compensated sums; returns whether
// the new state is finite.
fn integrate(i: u32, p: Params, qdd: vec4<real>, dt: real, st: ptr<function, State>) -> bool {
    let o = 4u * i;
    let vel0 = vec4<real>((*st).v[o], (*st).v[o + 1u], (*st).v[o + 2u], (*st).v[o + 3u]);
    let vlo0 = vec4<real>((*st).v_lo[o], (*st).v_lo[o + 1u], (*st).v_lo[o + 2u], (*st).v_lo[o + 3u]);
    let q0 = vec4<real>((*st).q[o], (*st).q[o + 1u], (*st).q[o + 2u], (*st).q[o + 3u]);
    let qlo0 = vec4<real>((*st).q_lo[o], (*st).q_lo[o + 1u], (*st).q_lo[o + 2u], (*st).q_lo[o + 3u]);
    let vy4 = dt * qdd + vlo0;
    let vt = vel0 + vy4;
    let vlo = vy4 - (vt * one - vel0);
    let rel = vec4<real>(p.velocity, 0.0, 0.0, 0.0);
    let qy4 = dt * (vt - rel) + qlo0;
    let qt = q0 + qy4;
    let qlo = qy4 - (qt * one - q0);
    (*st).v[o] = vt.x;
    (*st).v[o + 1u] = vt.y;
    (*st).v[o + 2u] = vt.z;
    (*st).v[o + 3u] = vt.w;
    (*st).v_lo[o] = vlo.x;
    (*st).v_lo[o + 1u] = vlo.y;
    (*st).v_lo[o + 2u] = vlo.z;
    (*st).v_lo[o + 3u] = vlo.w;
    (*st).q[o] = qt.x;
    (*st).q[o + 1u] = qt.y;
    (*st).q[o + 2u] = qt.z;
    (*st).q[o + 3u] = qt.w;
    (*st).q_lo[o] = qlo.x;
    (*st).q_lo[o + 1u] = qlo.y;
    (*st).q_lo[o + 2u] = qlo.z;
    (*st).q_lo[o + 3u] = qlo.w;
    return is_finite(qt.x) && is_finite(qt.y) && is_finite(qt.z) && is_finite(qt.w)
        && is_finite(vt.x) && is_finite(vt.y) && is_finite(vt.z) && is_finite(vt.w);
}

// Items 1–5 of leg i up to q̈ at the start of a part of step k (cycle
// fraction f, the fraction s of the step in; `first`: the first part of
// step 0), with F_RH = fh formed from the states at the part's start, one
// named step after the other. Its contributions are kept in the LegOut;
// `finish` weighs them and integrates once the part's duration is known.
fn leg(i: u32, p: Params, phi: real, f: real, k: u32, s: real, first: bool, fh: vec2<real>,
       st: ptr<function, State>, ctl: ptr<function, Control>) -> LegOut {
    let o = 4u * i;
    var out: LegOut;
    // the state the part starts from
    let xr = (*st).q[o];
    let yh = (*st).q[o + 1u];
    let th1 = (*st).q[o + 2u];
    let th2 = (*st).q[o + 3u];
    let w1 = (*st).v[o + 2u];
    let w2 = (*st).v[o + 3u];
    // 1. desired trajectories (relative to the desired hip) and IK
    let d = desired_joints(p, phi, f);
    // 2. foot, contact, ground force
    let ft = foot_kinematics(i, p, st);
    out.clear = ft.clear;
    out.fy = ft.fy;
    let g = ground_force(i, p, k, s, first, ft, st, ctl);
    out.contact = g.contact;
    // 3. control
    let tq = cascade(p, d, th1, th2, w1, w2, ft, g);
    // 4. indices (added by `finish`)
    accumulate(tq, w1, w2, fh, xr, yh, p, d, ft, &out);
    // 5. dynamics: q̈ (the update waits for the part's duration)
    out.qdd = accelerations(p, ft, w1, w2, fh, g, tq);
    return out;
}

// The end of leg i's part of h seconds, weight w = h/Δt: tau_p and the
// weighted squared errors (`weigh`), then semi-implicit Euler over h;
// returns whether the new state is finite.
fn finish(i: u32, p: Params, eval: bool, out: LegOut, h: real, w: real,
          st: ptr<function, State>, acc: ptr<function, Acc>) -> bool {
    weigh(i, eval, out, w, acc);
    return integrate(i, p, out.qdd, h, st);
}
