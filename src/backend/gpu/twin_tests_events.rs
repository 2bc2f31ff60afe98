//! The twin test of the event location of `shaders/events.wgsl` (its
//! `first_event`, with the brackets, graze and halvings it is made of)
//! against `model::events::Levels` (`leg_event` for one leg, five idle
//! legs beside it; `first_event` for six), on constructed leg paths (a
//! crossing of either level, a graze across one and back, none, a crossing
//! just inside and just outside the edge) and random ones.

use super::*;
use crate::model::events::{LegPath, Levels, EDGE};

step_twins! {
    first_event_should_match_reference: FIRST_EVENT;
}

/// The fraction θ of a part, absolute: the error of the foot height over
/// the foot's travel per part at the crossing. f32: the foot height of the
/// f32 state (foot_y) is good to ~1e-8 m, and the feet here cross at ≥ 1e-4
/// m per part (a braked graze at down to half that); the halvings resolve
/// 2^-24. f64: the model accepts a fraction once the foot is within 1e-15 m
/// of `PAST` beyond the level (`model::events::locate`), 2e-11 of a part
/// at the slowest crossing here (5e-5 m per part); the halvings resolve
/// 2^-40.
const FIRST_EVENT_TOL: Tol = Tol {
    f32: 2e-4,
    f64: 1e-9,
};

/// The inputs of one leg's `FootPath`.
const PATH_INPUTS: usize = 17;

/// What a row is: its six paths (one tested and five idle, or six), the
/// part's duration h, the edge, and whether all six are compared.
#[derive(Clone, Copy)]
struct EventCase {
    paths: [LegPath; 6],
    h: f64,
    edge: f64,
    six: bool,
}

/// An idle leg: the foot 1 m up, at rest (no level near).
const IDLE: LegPath = LegPath {
    q: [2.0, 0.0, 0.0],
    qd: [0.0; 3],
    qdd: [0.0; 3],
};

/// The levels as the shader holds them (the links and y_F0 rounded).
fn levels(precision: Precision, p: &Params) -> Levels {
    Levels {
        l1: as_real(precision, p.l1),
        l2: as_real(precision, p.l2),
        foot_threshold: as_real(precision, p.foot_threshold),
    }
}

/// A foot straight below its hip (θ1 = θ2 = 0) starting at height `y0`,
/// moving at `v` m/s with acceleration `acc`.
fn vertical(lv: &Levels, y0: f64, v: f64, acc: f64) -> LegPath {
    LegPath {
        q: [y0 + lv.l1 + lv.l2, 0.0, 0.0],
        qd: [v, 0.0, 0.0],
        qdd: [acc, 0.0, 0.0],
    }
}

/// A random leg (the walking posture) whose foot crosses `level` at about
/// the fraction u of a part of h seconds, at 0.5–2 m/s up or down.
fn crossing(rng: &mut Rng, lv: &Levels, level: f64, h: f64) -> LegPath {
    let (q, qd) = random_state(rng);
    let (th1, th12) = (q[2], q[2] + q[3]);
    let links = lv.l1 * th1.sin() * qd[2] + lv.l2 * th12.sin() * (qd[2] + qd[3]);
    let sign = if rng.range(0.0, 1.0) < 0.5 { -1.0 } else { 1.0 };
    let v = sign * rng.range(0.5, 2.0);
    let u = rng.range(0.05, 0.95);
    let foot = foot_from_hip(lv.l1, lv.l2, th1, q[3]).y;
    LegPath {
        q: [level - v * h * u - foot, th1, q[3]],
        qd: [v - links, qd[2], qd[3]],
        qdd: [
            rng.range(-20.0, 20.0),
            rng.range(-200.0, 200.0),
            rng.range(-200.0, 200.0),
        ],
    }
}

/// A foot `e` above `level` (up to 0.5 mm) thrown down at 0.5–1 m/s and
/// braked so that it turns inside the part, past the level, and comes back.
fn grazing(rng: &mut Rng, lv: &Levels, level: f64, h: f64) -> LegPath {
    let (v, tau) = (rng.range(0.5, 1.0), rng.range(0.25, 0.6));
    // the lowest point, v·h·τ/2 below the start, is 20–80 % of it past
    let drop = 0.5 * v * h * tau;
    let e = drop * rng.range(0.2, 0.8);
    vertical(lv, level + e.min(5e-4), -v, v / (h * tau))
}

/// The row's paths, part and edge for kind `r % 6` (see the module).
fn event_case(precision: Precision, p: &Params, rng: &mut Rng, r: usize) -> EventCase {
    let lv = levels(precision, p);
    let h = rng.range(2e-4, 1e-3);
    let level = if (r / 6).is_multiple_of(2) {
        0.0
    } else {
        lv.foot_threshold
    };
    let mut c = EventCase {
        paths: [IDLE; 6],
        h,
        edge: EDGE,
        six: false,
    };
    c.paths[0] = match r % 6 {
        0 | 1 => crossing(rng, &lv, level, h),
        2 => grazing(rng, &lv, level, h),
        // well above the threshold, moving: no crossing
        3 => {
            let path = crossing(rng, &lv, 0.0, h);
            LegPath {
                q: [path.q[0] + rng.range(0.03, 0.1), path.q[1], path.q[2]],
                ..path
            }
        }
        // a crossing at half the edge (none) or at 3 edges (found)
        4 => {
            c.edge = if (r / 12).is_multiple_of(2) {
                EDGE
            } else {
                10.0 * EDGE
            };
            let u = if (r / 24).is_multiple_of(2) { 0.5 } else { 3.0 };
            let v = rng.range(0.3, 1.0);
            vertical(&lv, level + v * h * u * c.edge, -v, 0.0)
        }
        // six legs, crossing the ground and the threshold in turn
        _ => {
            c.six = true;
            crossing(rng, &lv, 0.0, h)
        }
    };
    if c.six {
        for i in 1..6 {
            let level = if i % 2 == 0 { 0.0 } else { lv.foot_threshold };
            c.paths[i] = crossing(rng, &lv, level, h);
        }
    }
    c
}

/// The inputs of one `FootPath` of a part of h seconds (Δt = `dt`): the
/// state as hi + lo, the accelerations, the foot height at the start and
/// the fraction of Δt, rounded.
fn path_inputs(
    precision: Precision,
    lv: &Levels,
    path: &LegPath,
    h: f64,
    dt: f64,
) -> [f64; PATH_INPUTS] {
    let mut v = [0.0; PATH_INPUTS];
    for c in 0..3 {
        (v[c], v[3 + c]) = split(precision, path.q[c]);
        (v[6 + c], v[9 + c]) = split(precision, path.qd[c]);
        v[12 + c] = as_real(precision, path.qdd[c]);
    }
    v[15] = as_real(precision, path.foot_height(lv.l1, lv.l2, 0.0));
    v[16] = as_real(precision, h / dt);
    v
}

/// `FootPath(...)` of leg i's inputs at k.
fn foot_path_ctor(k: usize) -> String {
    let v3 = |j: usize| {
        format!(
            "vec3<real>(a[{}], a[{}], a[{}])",
            k + j,
            k + j + 1,
            k + j + 2
        )
    };
    format!(
        "FootPath({}, {}, {}, {}, {}, a[{}], a[{}])",
        v3(0),
        v3(3),
        v3(6),
        v3(9),
        v3(12),
        k + 15,
        k + 16
    )
}

const FIRST_EVENT: StepTwin<EventCase> = StepTwin {
    name: "first_event",
    tol: FIRST_EVENT_TOL,
    dt: 1e-3,
    seed: 0x3c6e_f372_fe94_f82b,
    rows: 480,
    n_in: 6 * PATH_INPUTS + 1,
    n_out: 1,
    body: |np| {
        let paths: Vec<String> = (0..6)
            .map(|i| foot_path_ctor(np + PATH_INPUTS * i))
            .collect();
        format!(
            "{}o[0] = first_event(p, {}, a[{}]);",
            params_from_inputs(),
            paths.join(", "),
            np + 6 * PATH_INPUTS
        )
    },
    draw: |precision, p, rng, r| {
        let c = event_case(precision, p, rng, r);
        let lv = levels(precision, p);
        let mut v: Vec<f64> = c
            .paths
            .iter()
            .flat_map(|path| path_inputs(precision, &lv, path, c.h, 1e-3))
            .collect();
        v.push(as_real(precision, c.edge));
        (v, c)
    },
    check: |row, w| {
        let (c, n, r) = (row.case, row.n, row.r);
        let lv = levels(row.precision, row.p);
        let want = match c.six {
            true => lv.first_event(&c.paths, c.h, c.edge),
            false => lv.leg_event(&c.paths[0], c.h, c.edge),
        };
        let kind = ["crossing", "crossing", "graze", "none", "edge", "six legs"][r % 6];
        w.add_scaled(row.got[0], want.unwrap_or(1.0), 1.0, || {
            format!("instance {n}, row {r} ({kind}): want {want:?}")
        });
    },
};
