// The hexapod model of docs/MODEL.md, one invocation per instance, the time loop
// inside the kernel. Dispatched by src/backend/gpu/kernel.rs, which prepends a
// prelude that defines the precision, the accumulator slots, the generated
// `struct Params` and shaders/trig.wgsl (the `one` and the polynomial
// trigonometry p_*), and appends shaders/leg.wgsl (the leg step) and
// shaders/events.wgsl (the event location):
//
//   alias real = f32;  (or f64)
//   const REAL_MAX: real = <largest finite value>;
//   const PIO2_1, PIO2_2, PIO2_3: real = <π/2 in three parts>;
//   fn m_sin / m_cos / m_atan2 / m_acos   (the polynomial p_* functions
//                                          below, in both precisions: SPIR-V
//                                          GLSL.std.450 has no f64
//                                          trigonometry, and Mesa's f32 acos
//                                          and atan2 are too coarse)
//   const MAX_PARTS, EDGE, GRAZE_BAND     (model::events) and HALVINGS
//
// A step is cut at its events (docs/MODEL.md §8 item 6): `part` evaluates
// items 1–5 up to q̈ at the part's start (leg), finds the first crossing of
// the ground or the gain threshold over the update of all that is left of
// the step (first_event), then adds the part's contributions weighted by
// its duration and updates the state over it (finish); at most MAX_PARTS
// parts, the fallen check at the first part and the divergence check after
// the last, per step as before.
//
// Precision care (f32):
// - hip x is stored relative to the moving nominal hip, x_rel = x_H − (X_i +
//   V_F·t), updated with x_rel += h·(ẋ_H − V_F) over each part of h
//   seconds; the contact anchor is stored as x_F_rel at touchdown plus the
//   touchdown step k_c and its fraction s_c, so that x_F − x_A = x_F_rel(t)
//   − a0 + V_F·(k − k_c + s − s_c)·Δt is formed from small numbers only;
// - the desired foot is formed relative to the desired hip from the local
//   phase s alone (foot_relative of src/model/gait.rs);
// - the cycle phase frac(k·Δt/T) comes from exact partial products: Δt/T is
//   split on the host into r0 + r1 + r2 (r0, r1 with 12 significant bits),
//   k into k_hi·4096 + k_lo (12-bit halves, k < 2^24), so that k_hi·4096·r0,
//   k_hi·4096·r1, k_lo·r0 and k_lo·r1 are exact; the fractional part of each
//   is taken before summing; a part starting at the fraction s of step k
//   adds s·Δt/T to that;
// - positions, velocities and the index sums are compensated sums (hi + lo,
//   Fast2Sum). Mesa folds (t − s) − y to zero, so t is multiplied by `one`,
//   a 1.0 read from the uniform buffer, which the compiler cannot see
//   through (WGPU-NOTES.md);
// - the foot height over a part, for the events, is that of the state the
//   part would be cut at, computed as the update and foot_kinematics
//   compute it (path_height in shaders/events.wgsl).

// struct Params (one instance's parameters) is generated on the host from
// the one list of src/model/engine_params.rs and prepended
// (gpu::layout::params_wgsl).

// Per leg i, coordinate c in [x_rel, y_H, θ1, θ2]: index 4·i + c.
struct State {
    q: array<real, 24>,
    q_lo: array<real, 24>,
    v: array<real, 24>,
    v_lo: array<real, 24>,
    // at the touchdown of leg i, [6·i ..]: x_rel, its lo part, θ1, its lo
    // part, θ2, its lo part (the anchor, kept as the state that put it there)
    touch: array<real, 36>,
    // the fraction of its step at which foot i touched down (the touchdown
    // is at (touchdown[i] + touch_s[i])·Δt: steps are cut at their events)
    touch_s: array<real, 6>,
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
    // the steps watched at each end of the evaluation window for the edge
    // peak (docs/MODEL.md §11, model::params::Windows::edge)
    n_edge: u32,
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
    // the peak |tau_C| over the evaluation window's interior and over its
    // edge zones (docs/MODEL.md §11)
    tau_inner: real,
    tau_edge: real,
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

// (the leg step, leg() and its named steps, is in shaders/leg.wgsl)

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

// Part n of step k (the fraction s of the step done, `left` to go), items
// 1–5 at its start, the cycle fraction at t = (k + s)·Δt from fk, that of
// t_k: returns its duration θ as a fraction of `left` (1: the last part),
// after adding its contributions (weighted by its duration) and updating
// the state over it; *sane: whether the new state is finite. At the first
// part of a step whose start q_k is fallen it only sets the status.
fn part(p: Params, fk: real, k: u32, s: real, left: real, n: u32, eval: bool, at_edge: bool,
        sane: ptr<function, bool>, st: ptr<function, State>, ctl: ptr<function, Control>,
        acc: ptr<function, Acc>) -> real {
    let f = fract(fk + s * ((p.r0 + p.r1) + p.r2));
    let first = k == 0u && n == 1u;
    // 2. body compliance (F_RH) from the hip states, summed in the
    // reference's order of edges
    let f01 = edge(st, p, 0u, 1u);
    let f12 = edge(st, p, 1u, 2u);
    let f34 = edge(st, p, 3u, 4u);
    let f45 = edge(st, p, 4u, 5u);
    let f03 = edge(st, p, 0u, 3u);
    let f14 = edge(st, p, 1u, 4u);
    let f25 = edge(st, p, 2u, 5u);
    let l0 = leg(0u, p, p.phase[0], f, k, s, first, f01 + f03, st, ctl);
    let l1 = leg(1u, p, p.phase[1], f, k, s, first, (f12 - f01) + f14, st, ctl);
    let l2 = leg(2u, p, p.phase[2], f, k, s, first, f25 - f12, st, ctl);
    let l3 = leg(3u, p, p.phase[3], f, k, s, first, f34 - f03, st, ctl);
    let l4 = leg(4u, p, p.phase[4], f, k, s, first, (f45 - f34) - f14, st, ctl);
    let l5 = leg(5u, p, p.phase[5], f, k, s, first, -f45 - f25, st, ctl);
    // q_k (the update of step k − 1) at the first part: fallen
    // (docs/MODEL.md §9); the step is not done
    if n == 1u && k > 0u {
        let clear = min(min(min(l0.clear, l1.clear), min(l2.clear, l3.clear)), min(l4.clear, l5.clear));
        (*acc).min_clear = min((*acc).min_clear, clear);
        if clear < 0.0 {
            (*ctl).status = STATUS_FALLEN;
            (*ctl).stop_step = k;
            return 1.0;
        }
    }
    (*ctl).contact = select(0u, 1u, l0.contact) | select(0u, 2u, l1.contact)
        | select(0u, 4u, l2.contact) | select(0u, 8u, l3.contact)
        | select(0u, 16u, l4.contact) | select(0u, 32u, l5.contact);
    // the first crossing over the update of all that is left (the last
    // part is never cut)
    var theta: real = 1.0;
    if n < MAX_PARTS {
        theta = first_event(p, foot_path(0u, st, l0, left), foot_path(1u, st, l1, left),
                            foot_path(2u, st, l2, left), foot_path(3u, st, l3, left),
                            foot_path(4u, st, l4, left), foot_path(5u, st, l5, left), EDGE / left);
    }
    // the part: the share w of the step, h seconds
    let w = theta * left;
    let h = w * p.dt;
    if eval {
        acc_add(acc, ACC_ENERGY, (((((l0.energy + l1.energy) + l2.energy) + l3.energy) + l4.energy) + l5.energy) * h);
        acc_add(acc, ACC_TORQUE, (((((l0.torque_sq + l1.torque_sq) + l2.torque_sq) + l3.torque_sq) + l4.torque_sq) + l5.torque_sq) * h);
        acc_add(acc, ACC_HIP_FORCE, (((((l0.force_sq + l1.force_sq) + l2.force_sq) + l3.force_sq) + l4.force_sq) + l5.force_sq) * h);
    }
    // the peaks of the edge zones and of the interior (docs/MODEL.md §11)
    let tau = max(max(max(l0.tau, l1.tau), max(l2.tau, l3.tau)), max(l4.tau, l5.tau));
    if at_edge {
        (*acc).tau_edge = max((*acc).tau_edge, tau);
    } else if eval {
        (*acc).tau_inner = max((*acc).tau_inner, tau);
    }
    // leg i's state is not read again in this part (F_RH and the paths came
    // first); every leg is updated (no short-circuit)
    let s0 = finish(0u, p, eval, l0, h, w, st, acc);
    let s1 = finish(1u, p, eval, l1, h, w, st, acc);
    let s2 = finish(2u, p, eval, l2, h, w, st, acc);
    let s3 = finish(3u, p, eval, l3, h, w, st, acc);
    let s4 = finish(4u, p, eval, l4, h, w, st, acc);
    let s5 = finish(5u, p, eval, l5, h, w, st, acc);
    *sane = s0 && s1 && s2 && s3 && s4 && s5;
    return theta;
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
    if ctl.status != STATUS_RUNNING || ctl.k >= ctl.n_total {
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
        let eval = k >= ctl.n_warm;
        let at_edge = k + ctl.n_edge >= ctl.n_total
            || (k + ctl.n_edge >= ctl.n_warm && k < ctl.n_warm + ctl.n_edge);
        // the step in parts cut at its events (docs/MODEL.md §8 item 6,
        // shaders/events.wgsl): s of it done, `left` to go (fractions of Δt)
        let fk = cycle_fraction(p.r0, p.r1, p.r2, k);
        var sane = true;
        var s: real = 0.0;
        var left: real = 1.0;
        for (var n = 1u; n <= MAX_PARTS; n++) {
            let theta = part(p, fk, k, s, left, n, eval, at_edge, &sane, &st, &ctl, &acc);
            if theta == 1.0 {
                break;
            }
            s += theta * left;
            left -= theta * left;
        }
        if ctl.status == STATUS_FALLEN {
            break;
        }
        ctl.k = k + 1u;
        if !sane {
            ctl.status = STATUS_DIVERGED;
            ctl.stop_step = k + 1u;
            break;
        }
    }
    // the final state q_N (checked once: later dispatches return early)
    if ctl.status == STATUS_RUNNING && ctl.k == ctl.n_total {
        let c = clearance(&st, p);
        acc.min_clear = min(acc.min_clear, c);
        if c < 0.0 {
            ctl.status = STATUS_FALLEN;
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
