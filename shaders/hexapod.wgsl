// The hexapod model of docs/MODEL.md, one invocation per instance, the time loop
// inside the kernel. Dispatched by src/backend/gpu/kernel.rs, which prepends a
// prelude that defines the precision and shaders/trig.wgsl (the `one` and
// the polynomial trigonometry p_*):
//
//   alias real = f32;  (or f64)
//   const REAL_MAX: real = <largest finite value>;
//   const PIO2_1, PIO2_2, PIO2_3: real = <π/2 in three parts>;
//   fn m_sin / m_cos / m_atan2 / m_acos   (the polynomial p_* functions
//                                          below, in both precisions: SPIR-V
//                                          GLSL.std.450 has no f64
//                                          trigonometry, and Mesa's f32 acos
//                                          and atan2 are too coarse)
//
// Precision care (f32):
// - hip x is stored relative to the moving nominal hip, x_rel = x_H − (X_i +
//   V_F·t_k), updated with x_rel += Δt·(ẋ_H − V_F); the contact anchor is
//   stored as x_F_rel at touchdown plus the touchdown step, so that
//   x_F − x_A = x_F_rel(k) − a0 + V_F·(k − k_c)·Δt is formed from small
//   numbers only;
// - the desired foot is formed relative to the desired hip from the local
//   phase s alone (foot_relative of src/model/gait.rs);
// - the cycle phase frac(k·Δt/T) comes from exact partial products: Δt/T is
//   split on the host into r0 + r1 + r2 (r0, r1 with 12 significant bits),
//   k into k_hi·4096 + k_lo (12-bit halves, k < 2^24), so that k_hi·4096·r0,
//   k_hi·4096·r1, k_lo·r0 and k_lo·r1 are exact; the fractional part of each
//   is taken before summing;
// - positions, velocities and the index sums are compensated sums (hi + lo,
//   Fast2Sum). Mesa folds (t − s) − y to zero, so t is multiplied by `one`,
//   a 1.0 read from the uniform buffer, which the compiler cannot see
//   through (WGPU-NOTES.md).

struct Params {
    l1: real,
    l2: real,
    m1: real,
    m2: real,
    m_total: real,
    i1: real,
    i2: real,
    body_kx: real,
    body_ky: real,
    body_bx: real,
    body_by: real,
    ground_kx: real,
    ground_ky: real,
    ground_bx: real,
    ground_by: real,
    beta: real,
    step_length: real,
    velocity: real,
    body_height: real,
    foot_clearance: real,
    foot_offset: real,
    stroke_pitch: real,
    kp: real,
    kd: real,
    kf_high: real,
    kf_low: real,
    foot_threshold: real,
    tau_max: real,
    t_transfer: real,
    dt: real,
    // dt / T = r0 + r1 + r2
    r0: real,
    r1: real,
    r2: real,
    // 0: cycloid, 1: sinusoid
    profile: real,
    phase: array<real, 6>,
}

// Per leg i, coordinate c in [x_rel, y_H, θ1, θ2]: index 4·i + c.
struct State {
    q: array<real, 24>,
    q_lo: array<real, 24>,
    v: array<real, 24>,
    v_lo: array<real, 24>,
    // at the touchdown of leg i, [6·i ..]: x_rel, its lo part, θ1, its lo
    // part, θ2, its lo part (the anchor, kept as the state that put it there)
    touch: array<real, 36>,
}

struct Control {
    n_warm: u32,
    n_total: u32,
    // the next step
    k: u32,
    // 0 running or ok, 1 diverged, 2 fallen
    status: u32,
    // the step count k + 1 of the step whose update stopped the instance
    stop_step: u32,
    // bit i: foot i was in contact at the last step
    contact: u32,
    // touchdown step of each foot
    touchdown: array<u32, 6>,
    // bit i: foot i is in contact at step 0, decided on the host from the
    // f64 initial state (its stance feet lie on y = 0 up to rounding)
    first_contact: u32,
}

// Sums (value = sum + lo) at the slots of model::indices, prepended by the
// host: ACC_ENERGY, ACC_TORQUE, ACC_HIP_FORCE, then at ACC_ERR + 4·i + c the
// squared errors of leg i, c in [x_H, y_H, x_F, y_F]; N_ACC slots in all.
struct Acc {
    sum: array<real, N_ACC>,
    lo: array<real, N_ACC>,
    tau_peak: real,
    // the lowest hip or knee height over the states after every update
    min_clear: real,
}

struct Globals {
    n_inst: u32,
    steps: u32,
    pad: u32,
    one: f32,
}

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var<storage, read> params: array<Params>;
@group(0) @binding(2) var<storage, read_write> states: array<State>;
@group(0) @binding(3) var<storage, read_write> controls: array<Control>;
@group(0) @binding(4) var<storage, read_write> accs: array<Acc>;

const G: real = 9.81;

// ------------------------------------------------------ compensated sums

// (comp_add and two_sum, the compensated sums, are in shaders/trig.wgsl)

// acc.sum[n] + acc.lo[n] += x
fn acc_add(acc: ptr<function, Acc>, n: u32, x: real) {
    let r = comp_add((*acc).sum[n], (*acc).lo[n], x);
    (*acc).sum[n] = r.x;
    (*acc).lo[n] = r.y;
}

fn is_finite(x: real) -> bool {
    return abs(x) <= REAL_MAX;
}

// -------------------------------------------------------------- the model

// The swing shape over the transfer at u in [0, 1):
// (x / L_S, d(x / L_S)/du, y, dy/du).
fn swing(u: real, fc: real, profile: real) -> vec4<real> {
    let a = TWO_PI * u;
    let sa = m_sin(a);
    let ca = m_cos(a);
    let x = u - sa / TWO_PI;
    let dx = 1.0 - ca;
    if profile < 0.5 {
        return vec4<real>(x, dx, 0.5 * fc * (1.0 - ca), fc * PI * sa);
    }
    var up = u;
    var sigma: real = 1.0;
    if u >= 0.5 {
        up = 1.0 - u;
        sigma = -1.0;
    }
    let b = 2.0 * TWO_PI * up;
    let y = 2.0 * fc * up - fc / TWO_PI * m_sin(b);
    let dy = sigma * 2.0 * fc * (1.0 - m_cos(b));
    return vec4<real>(x, dx, y, dy);
}

// frac(k·Δt/T) from exact partial products (see the header).
fn cycle_fraction(r0: real, r1: real, r2: real, k: u32) -> real {
    let k_hi = real(k >> 12u) * 4096.0;
    let k_lo = real(k & 4095u);
    let a = fract(fract(k_hi * r0) + fract(k_lo * r0));
    let b = fract(fract(k_hi * r1) + fract(k_lo * r1));
    return fract(fract(a + b) + real(k) * r2);
}

// The body spring–dashpot of edge (i, j): the force on hip i (−it on j).
// e = p_Hi − p_Hj − [X_i − X_j, 0] = [x_rel,i − x_rel,j, y_i − y_j].
fn edge(st: ptr<function, State>, p: Params, i: u32, j: u32) -> vec2<real> {
    let ex = (*st).q[4u * i] - (*st).q[4u * j];
    let ey = (*st).q[4u * i + 1u] - (*st).q[4u * j + 1u];
    let evx = (*st).v[4u * i] - (*st).v[4u * j];
    let evy = (*st).v[4u * i + 1u] - (*st).v[4u * j + 1u];
    return vec2<real>(-p.body_kx * ex - p.body_bx * evx, -p.body_ky * ey - p.body_by * evy);
}

// What one leg adds to the step's sums: energy, torque², hip force² (the
// squared errors go straight to the accumulator), and whether its state
// stayed sane.
struct LegOut {
    energy: real,
    torque_sq: real,
    force_sq: real,
    sane: bool,
    contact: bool,
    // min(y_H, y_K) of the state the step started from
    clear: real,
}

// Step k of leg i (docs/MODEL.md §8, items 1–5) with F_RH = fh already
// formed from the states before the step. Called with a constant i, so that
// after inlining every array index is a constant (no indexed local memory).
fn leg(i: u32, p: Params, phi: real, f: real, k: u32, eval: bool, fh: vec2<real>,
       st: ptr<function, State>, ctl: ptr<function, Control>, acc: ptr<function, Acc>) -> LegOut {
    let o = 4u * i;
    let a = p.l1;
    let b = p.l2;
    let m1 = p.m1;
    let m2 = p.m2;
    let mt = p.m_total;
    let dt = p.dt;
    var out: LegOut;

    // 1. desired trajectories (relative to the desired hip) and IK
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

    // 2. foot, contact, ground force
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
    out.clear = min(yh, fy1.x + (fy1.y + (*st).q_lo[o + 1u]));
    let fy2 = two_sum(fy1.x, -(b * c12));
    let fy = fy2.x + (((fy1.y + fy2.y) + (*st).q_lo[o + 1u])
        - (a * (sc1.w - s1 * d1) + b * (sc12.w - s12 * d12)));
    let fvx = vx + jx1 * w1 + jx2 * w2;
    let fvy = vy + jy1 * w1 + jy2 * w2;
    let now = select(fy < 0.0, ((*ctl).first_contact & (1u << i)) != 0u, k == 0u);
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
    }
    out.contact = now;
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
        let dxa = (dx + link) + p.velocity * (real(k - (*ctl).touchdown[i]) * dt);
        gx = -p.ground_kx * dxa - p.ground_bx * fvx;
        gy = max(0.0, -p.ground_ky * fy - p.ground_by * fvy);
    }

    // 3. control
    let pd1 = p.kp * (th1d - th1) + p.kd * (w1d - w1);
    let pd2 = p.kp * (th2d - th2) + p.kd * (w2d - w2);
    let tf1 = jx1 * gx + jy1 * gy;
    let tf2 = jx2 * gx + jy2 * gy;
    let kf = select(p.kf_high, p.kf_low, fy <= p.foot_threshold);
    let tc1 = kf * (pd1 - tf1);
    let tc2 = kf * (pd2 - tf2);
    let tm1 = clamp(tc1, -p.tau_max, p.tau_max);
    let tm2 = clamp(tc2, -p.tau_max, p.tau_max);

    // 4. indices
    out.energy = abs(tm1 * w1) + abs(tm2 * w2);
    out.torque_sq = tm1 * tm1 + tm2 * tm2;
    out.force_sq = fh.x * fh.x + fh.y * fh.y;
    if eval {
        (*acc).tau_peak = max((*acc).tau_peak, max(abs(tc1), abs(tc2)));
        let e0 = -xr;
        let e1 = p.body_height - yh;
        let e2 = rx - fxr;
        let e3 = yfd - fy;
        acc_add(acc, ACC_ERR + o, e0 * e0);
        acc_add(acc, ACC_ERR + 1u + o, e1 * e1);
        acc_add(acc, ACC_ERR + 2u + o, e2 * e2);
        acc_add(acc, ACC_ERR + 3u + o, e3 * e3);
    }

    // 5. dynamics: H = [[M·I2, B], [Bᵀ, C]], solved by the Schur
    // complement S = C − BᵀB/M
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
    let rh1 = tm1 + jx1 * gx + jy1 * gy - cc1 - g1;
    let rh2 = tm2 + jx2 * gx + jy2 * gy - cc2 - g2;
    let sa11 = h11 - (hx1 * hx1 + hy1 * hy1) / mt;
    let sa12 = h12 - (hx1 * hx2 + hy1 * hy2) / mt;
    let sa22 = h22 - (hx2 * hx2 + hy2 * hy2) / mt;
    let r1 = rh1 - (hx1 * rhx + hy1 * rhy) / mt;
    let r2 = rh2 - (hx2 * rhx + hy2 * rhy) / mt;
    let sdet = sa11 * sa22 - sa12 * sa12;
    let a1 = (sa22 * r1 - sa12 * r2) / sdet;
    let a2 = (sa11 * r2 - sa12 * r1) / sdet;
    let qdd = vec4<real>((rhx - hx1 * a1 - hx2 * a2) / mt, (rhy - hy1 * a1 - hy2 * a2) / mt, a1, a2);

    // semi-implicit Euler (x relative to the moving nominal hip); leg i's
    // state is not read again in this step (F_RH came first)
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
    out.sane = is_finite(qt.x) && is_finite(qt.y) && is_finite(qt.z) && is_finite(qt.w)
        && is_finite(vt.x) && is_finite(vt.y) && is_finite(vt.z) && is_finite(vt.w)
;
    return out;
}

// The lowest hip or knee height of the current state (after the last step).
// Constant indices only (no indexed local memory).
fn leg_clearance(st: ptr<function, State>, p: Params, o: u32) -> real {
    let yh = (*st).q[o + 1u];
    return min(yh, yh - p.l1 * m_cos((*st).q[o + 2u]));
}

fn clearance(st: ptr<function, State>, p: Params) -> real {
    return min(min(min(leg_clearance(st, p, 0u), leg_clearance(st, p, 4u)),
                   min(leg_clearance(st, p, 8u), leg_clearance(st, p, 12u))),
               min(leg_clearance(st, p, 16u), leg_clearance(st, p, 20u)));
}

@compute @workgroup_size(64)
fn step_chunk(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x;
    if idx >= globals.n_inst {
        return;
    }
    one = real(globals.one);
    let p = params[idx];
    var ctl = controls[idx];
    if ctl.status != 0u || ctl.k >= ctl.n_total {
        return;
    }
    var st = states[idx];
    var acc = accs[idx];
    let k_end = min(ctl.n_total, ctl.k + globals.steps);

    loop {
        if ctl.k >= k_end {
            break;
        }
        let k = ctl.k;
        let f = cycle_fraction(p.r0, p.r1, p.r2, k);
        let eval = k >= ctl.n_warm;

        // 2. body compliance (F_RH) from the hip states, summed in the
        // reference's order of edges
        let f01 = edge(&st, p, 0u, 1u);
        let f12 = edge(&st, p, 1u, 2u);
        let f34 = edge(&st, p, 3u, 4u);
        let f45 = edge(&st, p, 4u, 5u);
        let f03 = edge(&st, p, 0u, 3u);
        let f14 = edge(&st, p, 1u, 4u);
        let f25 = edge(&st, p, 2u, 5u);
        let fh0 = f01 + f03;
        let fh1 = (f12 - f01) + f14;
        let fh2 = f25 - f12;
        let fh3 = f34 - f03;
        let fh4 = (f45 - f34) - f14;
        let fh5 = -f45 - f25;

        let l0 = leg(0u, p, p.phase[0], f, k, eval, fh0, &st, &ctl, &acc);
        let l1 = leg(1u, p, p.phase[1], f, k, eval, fh1, &st, &ctl, &acc);
        let l2 = leg(2u, p, p.phase[2], f, k, eval, fh2, &st, &ctl, &acc);
        let l3 = leg(3u, p, p.phase[3], f, k, eval, fh3, &st, &ctl, &acc);
        let l4 = leg(4u, p, p.phase[4], f, k, eval, fh4, &st, &ctl, &acc);
        let l5 = leg(5u, p, p.phase[5], f, k, eval, fh5, &st, &ctl, &acc);
        // q_k, the update of step k − 1: fallen (docs/MODEL.md §9)
        let clear = min(min(min(l0.clear, l1.clear), min(l2.clear, l3.clear)), min(l4.clear, l5.clear));
        if k > 0u {
            acc.min_clear = min(acc.min_clear, clear);
            if clear < 0.0 {
                ctl.status = 2u;
                ctl.stop_step = k;
                break;
            }
        }
        ctl.contact = select(0u, 1u, l0.contact) | select(0u, 2u, l1.contact)
            | select(0u, 4u, l2.contact) | select(0u, 8u, l3.contact)
            | select(0u, 16u, l4.contact) | select(0u, 32u, l5.contact);
        if eval {
            let dt = p.dt;
            acc_add(&acc, ACC_ENERGY, (((((l0.energy + l1.energy) + l2.energy) + l3.energy) + l4.energy) + l5.energy) * dt);
            acc_add(&acc, ACC_TORQUE, (((((l0.torque_sq + l1.torque_sq) + l2.torque_sq) + l3.torque_sq) + l4.torque_sq) + l5.torque_sq) * dt);
            acc_add(&acc, ACC_HIP_FORCE, (((((l0.force_sq + l1.force_sq) + l2.force_sq) + l3.force_sq) + l4.force_sq) + l5.force_sq) * dt);
        }
        ctl.k = k + 1u;
        if !(l0.sane && l1.sane && l2.sane && l3.sane && l4.sane && l5.sane) {
            ctl.status = 1u;
            ctl.stop_step = k + 1u;
            break;
        }
    }
    // the final state q_N (checked once: later dispatches return early)
    if ctl.status == 0u && ctl.k == ctl.n_total {
        let c = clearance(&st, p);
        acc.min_clear = min(acc.min_clear, c);
        if c < 0.0 {
            ctl.status = 2u;
            ctl.stop_step = ctl.n_total;
        }
    }

    states[idx] = st;
    controls[idx] = ctl;
    accs[idx] = acc;
}

// A probe of the compensated sum as compiled by the driver: adds `globals.one`
// · 1e-8 to 1.0, globals.steps times, into accs[0].sum[0] (+ lo[0]). A naive
// f32 sum would stay at exactly 1.0.
@compute @workgroup_size(1)
fn probe_sum(@builtin(global_invocation_id) gid: vec3<u32>) {
    one = real(globals.one);
    var hi: real = 1.0;
    var lo: real = 0.0;
    let x = real(1e-8) * one;
    for (var n = 0u; n < globals.steps; n++) {
        let r = comp_add(hi, lo, x);
        hi = r.x;
        lo = r.y;
    }
    accs[0].sum[0] = hi;
    accs[0].lo[0] = lo;
}
