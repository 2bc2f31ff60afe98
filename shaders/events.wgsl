// Event location inside a step (docs/MODEL.md §8 item 6): the f32/f64 twin
// of src/model/events.rs, appended to the kernel by src/backend/gpu/kernel.rs
// with its constants MAX_PARTS, EDGE, GRAZE_BAND (those of model::events)
// HALVINGS (the bisection's halvings, per precision) and DEPTH (how far
// past a level a foot must end a part to cut it, kernel.rs `depth`). Within a part the
// accelerations are fixed, so the state after a fraction θ of a part of h
// seconds is q₀ + θh·(q̇₀ + θh·q̈) exactly (semi-implicit Euler over θh);
// the part is cut at the first θ at which a foot crosses the ground y = 0
// (side y < 0) or the gain threshold y_F0 (side y ≤ y_F0).
//
// One difference from the model, for the loop limit of llvmpipe (it counts
// every iteration of every loop of an invocation, src/backend/gpu/mod.rs):
// the candidates of all six legs are bisected together, HALVINGS halvings
// in one loop, instead of one loop per candidate; each bracket is halved
// exactly as the model's `bisect` halves it.
//
// The foot height at a fraction θ is computed as the kernel will compute
// it if the part is cut there: the compensated update of `integrate` over
// θ·left·Δt (the same operations, in the same order), then `foot_y`, the
// foot height of foot_kinematics. The state a part is cut at is then on
// the level's new side to the last bit, as the model's is (its update and
// its bisection compute the same numbers): with any other formula the two
// round differently by more than the bisection's ~1e-12 m past the level,
// about half the cut states would still be on the old side, and the
// touchdown or the gain switch would wait for the next step.

// One leg over one part: [y_H, θ1, θ2] at its start as hi + lo (q, q_lo)
// and their rates (v, v_lo), the fixed accelerations, the foot height at
// the start (foot_kinematics' y_F, the one the contact and the gain saw)
// and the fraction of Δt the update spans.
struct FootPath {
    q: vec3<real>,
    q_lo: vec3<real>,
    v: vec3<real>,
    v_lo: vec3<real>,
    qdd: vec3<real>,
    y0: real,
    left: real,
}

// Leg i's path over the `left` of the step from the state `st` (read
// before the part's update) at the accelerations of `out`.
fn foot_path(i: u32, st: ptr<function, State>, out: LegOut, left: real) -> FootPath {
    let o = 4u * i;
    let q = vec3<real>((*st).q[o + 1u], (*st).q[o + 2u], (*st).q[o + 3u]);
    let q_lo = vec3<real>((*st).q_lo[o + 1u], (*st).q_lo[o + 2u], (*st).q_lo[o + 3u]);
    let v = vec3<real>((*st).v[o + 1u], (*st).v[o + 2u], (*st).v[o + 3u]);
    let v_lo = vec3<real>((*st).v_lo[o + 1u], (*st).v_lo[o + 2u], (*st).v_lo[o + 3u]);
    return FootPath(q, q_lo, v, v_lo, out.qdd.yzw, out.fy, left);
}

// The foot height after the fraction theta of the update: `integrate`'s
// compensated update over h = (θ·left)·Δt (h as `part` forms it), then
// foot_y.
fn path_height(fp: FootPath, p: Params, theta: real) -> real {
    let h = (theta * fp.left) * p.dt;
    let vy = h * fp.qdd + fp.v_lo;
    let vt = fp.v + vy;
    let qy = h * vt + fp.q_lo;
    let qt = fp.q + qy;
    let qlo = qy - (qt * one - fp.q);
    return foot_y(p, qt, qlo);
}

// Whether height y is on the contact side of the ground (y < 0) or the
// Kf_low side of the threshold (y ≤ level).
fn below(ground: bool, level: real, y: real) -> bool {
    return select(y <= level, y < 0.0, ground);
}

// Whether height y is at least PAST beyond `level` on the other side than
// a foot that started `below` it (model::events: a cut puts the foot that
// far past the level, so that the rest of the step starts on its new side
// whatever the rounding).
fn past(below0: bool, level: real, y: real) -> bool {
    return select(level - y > PAST, y - level > PAST, below0);
}

// Whether height y is at least DEPTH beyond `level` on the other side than
// a foot that started `below` it: the test for a cut (DEPTH is PAST in f64,
// the f32 foot height's resolution in f32: src/backend/gpu/kernel.rs
// `depth`); the cut itself is then placed PAST beyond.
fn deep(below0: bool, level: real, y: real) -> bool {
    return select(level - y > DEPTH, y - level > DEPTH, below0);
}

// A graze (model::events::graze): the height, nearly a quadratic in θ
// through y0, ym, y1 at θ = 0, ½, 1, turns inside the part beyond `level`
// and back. The turning fraction, or 0 (none; NaN fails the tests too).
fn graze(y0: real, ym: real, y1: real, level: real) -> real {
    let curve = 2.0 * (y1 + y0) - 4.0 * ym;
    let slope = y1 - y0 - curve;
    let turn = -slope / (2.0 * curve);
    let at = y0 + slope * turn + curve * turn * turn;
    let across = (y0 - level < 0.0) != (at - level < 0.0);
    return select(0.0, turn, turn > 0.0 && turn < 1.0 && across);
}

// The upper end of the bracket one level's crossing is bisected in: 1 for a
// side change over the part, the turn of a graze confirmed by the height
// there, 0 for none (`near`: the foot starts or ends within GRAZE_BAND).
fn level_bracket(fp: FootPath, p: Params, ym: real, y1: real, ground: bool, level: real,
                 near: bool) -> real {
    let side0 = below(ground, level, fp.y0);
    if deep(side0, level, y1) {
        return 1.0;
    }
    if near {
        let turn = graze(fp.y0, ym, y1, level);
        if turn > 0.0 && deep(side0, level, path_height(fp, p, turn)) {
            return turn;
        }
    }
    return 0.0;
}

// The brackets (lo, hi) of the ground's and the threshold's crossings, as
// (lo_g, hi_g, lo_t, hi_t); hi = 0: no crossing of that level.
fn brackets(fp: FootPath, p: Params) -> vec4<real> {
    let y1 = path_height(fp, p, 1.0);
    let yt = p.foot_threshold;
    let near_g = min(abs(fp.y0), abs(y1)) < GRAZE_BAND;
    let near_t = min(abs(fp.y0 - yt), abs(y1 - yt)) < GRAZE_BAND;
    var ym = y1;
    if near_g || near_t {
        ym = path_height(fp, p, 0.5);
    }
    let hg = level_bracket(fp, p, ym, y1, true, 0.0, near_g);
    let ht = level_bracket(fp, p, ym, y1, false, yt, near_t);
    return vec4<real>(0.0, hg, 0.0, ht);
}

// One halving of each live bracket: the half whose upper end is past the
// level (PAST beyond it, on the other side than at θ = 0) is kept.
fn halve(fp: FootPath, p: Params, br: vec4<real>) -> vec4<real> {
    var b = br;
    if b.y > 0.0 {
        let m = 0.5 * (b.x + b.y);
        if past(below(true, 0.0, fp.y0), 0.0, path_height(fp, p, m)) {
            b.y = m;
        } else {
            b.x = m;
        }
    }
    if b.w > 0.0 {
        let yt = p.foot_threshold;
        let m = 0.5 * (b.z + b.w);
        if past(below(false, yt, fp.y0), yt, path_height(fp, p, m)) {
            b.w = m;
        } else {
            b.z = m;
        }
    }
    return b;
}

// The earliest crossing of a leg's bisected brackets inside (edge, 1 − edge),
// or 1 (none).
fn event_of(br: vec4<real>, edge: real) -> real {
    var theta: real = 1.0;
    if br.y > edge && br.y < 1.0 - edge {
        theta = br.y;
    }
    if br.w > edge && br.w < 1.0 - edge {
        theta = min(theta, br.w);
    }
    return theta;
}

// The first event of a part over the six legs' paths (Levels::first_event),
// as a fraction of the update of what is left, or 1 (none); `edge` is
// EDGE·Δt over that (model::events::part_edge).
fn first_event(p: Params, f0: FootPath, f1: FootPath, f2: FootPath, f3: FootPath,
               f4: FootPath, f5: FootPath, edge: real) -> real {
    var b0 = brackets(f0, p);
    var b1 = brackets(f1, p);
    var b2 = brackets(f2, p);
    var b3 = brackets(f3, p);
    var b4 = brackets(f4, p);
    var b5 = brackets(f5, p);
    let live = max(max(max(b0.y, b0.w), max(b1.y, b1.w)), max(max(b2.y, b2.w), max(b3.y, b3.w)));
    if max(live, max(max(b4.y, b4.w), max(b5.y, b5.w))) > 0.0 {
        for (var n = 0u; n < HALVINGS; n++) {
            b0 = halve(f0, p, b0);
            b1 = halve(f1, p, b1);
            b2 = halve(f2, p, b2);
            b3 = halve(f3, p, b3);
            b4 = halve(f4, p, b4);
            b5 = halve(f5, p, b5);
        }
    }
    return min(min(min(event_of(b0, edge), event_of(b1, edge)), min(event_of(b2, edge), event_of(b3, edge))),
               min(event_of(b4, edge), event_of(b5, edge)));
}
