//! Event location inside a step (docs/MODEL.md §8, item 6): the instant a
//! foot crosses the ground y = 0 (touchdown, lift-off) or the gain
//! threshold y_F0 (Kf_low ↔ Kf_high) inside an update.
//!
//! Within one update the accelerations are fixed by the state the update
//! starts from, so the state after any fraction θ of an update of h seconds
//! is exactly the semi-implicit Euler update over θ·h:
//! q(θ) = q₀ + θh·(q̇₀ + θh·q̈). A step is cut at the first crossing θ of
//! any foot (the root of the foot height of q(θ) `PAST` beyond the
//! level, on its new side), the forces, contacts and gains re-evaluated
//! there, and the rest of the step treated the same way, at most
//! `MAX_PARTS` parts. The functions here are scalar f64, one leg at a time;
//! the reference and the batched CPU engine call them alike (the CPU engine
//! for the lanes its vector test finds near a level), the WGSL engine has
//! their f32/f64 twin in `shaders/events.wgsl`.

use super::kinematics::foot_from_hip;

/// The most parts one step is split into (the last part is never cut).
pub const MAX_PARTS: u32 = 8;

/// Crossings closer than this fraction of Δt to either end of a part split
/// nothing (a foot resting on a level, whose side flips with rounding, would
/// otherwise split every part: a sliding, Zeno-like chatter).
pub const EDGE: f64 = 1e-3;

/// A graze (a foot that dips across a level and back inside one update) is
/// looked for only when the foot starts or ends this close to the level, m.
pub const GRAZE_BAND: f64 = 1e-3;

/// A cut puts the foot this far past the level, m: far beyond the rounding
/// of the foot height (~1e-15 m in f64), so that every engine sees the foot
/// on its new side when the rest of the step starts, and far below anything
/// the model resolves (the ground spring holds 1e-3 N at this depth).
pub const PAST: f64 = 1e-9;

/// The search (`locate`) stops when the bracket is this narrow (a
/// fraction of the part) ...
pub(crate) const BISECT_TOL: f64 = 1e-12;

/// ... or when the foot is within this of `PAST` beyond the level, m:
/// twenty times the foot height's rounding (~5e-17 m), which makes a
/// narrower bracket meaningless where the foot moves slowly, and small
/// enough that engines whose inputs differ by rounding accept fractions
/// that differ by little more.
pub(crate) const GAP_TOL: f64 = 1e-15;

/// One leg over one update: the hip height y_H and the joint angles θ1, θ2
/// at its start (`q`), their rates (`qd`) and the fixed accelerations
/// (`qdd`), each as [y_H, θ1, θ2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegPath {
    /// [y_H, θ1, θ2] at the start, m and rad.
    pub q: [f64; 3],
    /// Their rates, m/s and rad/s.
    pub qd: [f64; 3],
    /// Their accelerations, fixed over the update.
    pub qdd: [f64; 3],
}

impl LegPath {
    /// The foot height after `h` seconds of the update (links `l1`, `l2`).
    pub fn foot_height(&self, l1: f64, l2: f64, h: f64) -> f64 {
        let q: [f64; 3] = std::array::from_fn(|c| self.q[c] + h * (self.qd[c] + h * self.qdd[c]));
        q[0] + foot_from_hip(l1, l2, q[1], q[2]).y
    }
}

/// The foot height along one update, for the search: the start's cosines
/// and sines turned by the angle each joint moves (`turned`), so that an
/// evaluation takes no trigonometry.
struct Heights {
    path: LegPath,
    l1: f64,
    l2: f64,
    /// (cos, sin) of θ1 and of θ1 + θ2 at the start.
    start: [(f64, f64); 2],
}

/// (cos, sin) of θ1 and of θ1 + θ2 at the start of a `LegPath`.
pub type StartTrig = [(f64, f64); 2];

impl LegPath {
    /// The start's `StartTrig`, by libm.
    pub fn start_trig(&self) -> StartTrig {
        let (s1, c1) = self.q[1].sin_cos();
        let (s12, c12) = (self.q[1] + self.q[2]).sin_cos();
        [(c1, s1), (c12, s12)]
    }
}

impl Heights {
    fn new(path: &LegPath, start: StartTrig, l1: f64, l2: f64) -> Heights {
        Heights {
            path: *path,
            l1,
            l2,
            start,
        }
    }

    /// `LegPath::foot_height` after `h` seconds (to ~1e-15 m), and its
    /// rate, m/s.
    fn at(&self, h: f64) -> (f64, f64) {
        let p = &self.path;
        let moved = |c: usize| h * (p.qd[c] + h * p.qdd[c]);
        let rate = |c: usize| p.qd[c] + 2.0 * h * p.qdd[c];
        let d1 = moved(1);
        let d12 = d1 + moved(2);
        let a = [p.q[1], p.q[1] + p.q[2]];
        let (c1, s1) = turned(self.start[0], a[0], d1);
        let (c12, s12) = turned(self.start[1], a[1], d12);
        let y = (p.q[0] + moved(0)) - (self.l1 * c1 + self.l2 * c12);
        let dy = rate(0) + self.l1 * s1 * rate(1) + self.l2 * s12 * (rate(1) + rate(2));
        (y, dy)
    }
}

/// (cos, sin) of a + d from (cos a, sin a): for |d| ≤ 0.1 rad the
/// angle-sum formulas with the Taylor series of cos d and sin d
/// (truncation below 3e-13, and below 1e-20 for the |d| < 0.01 of any
/// usual step), else libm.
fn turned((c, s): (f64, f64), a: f64, d: f64) -> (f64, f64) {
    if d.abs() > 0.1 {
        let (s, c) = (a + d).sin_cos();
        return (c, s);
    }
    let d2 = d * d;
    let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
    let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
    (c * cd - s * sd, s * cd + c * sd)
}

/// The geometry an event is located with: the links and the gain threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levels {
    /// The thigh length L1, m.
    pub l1: f64,
    /// The shank length L2, m.
    pub l2: f64,
    /// `control.foot_threshold`, y_F0, m.
    pub foot_threshold: f64,
}

impl Levels {
    /// Whether height `y` is on the contact side of the ground (y < 0) or
    /// the Kf_low side of the threshold (y ≤ y_F0).
    fn below(&self, ground: bool, y: f64) -> bool {
        match ground {
            true => y < 0.0,
            false => y <= self.foot_threshold,
        }
    }

    /// The earliest fraction θ ∈ (edge, 1 − edge) of an update of `h`
    /// seconds at which leg `path` crosses the ground or the threshold, or
    /// None. A crossing is a foot that ends the update (or, grazing, turns
    /// inside it) at least `PAST` beyond a level it started on the other
    /// side of; θ is the first fraction at which it is that far.
    pub fn leg_event(&self, path: &LegPath, h: f64, edge: f64) -> Option<f64> {
        self.leg_event_from(path, path.start_trig(), h, edge)
    }

    /// `leg_event` given the start's cosines and sines (`start`, to within
    /// rounding of `LegPath::start_trig`: the CPU engine has them from its
    /// own kinematics).
    pub fn leg_event_from(
        &self,
        path: &LegPath,
        start: StartTrig,
        h: f64,
        edge: f64,
    ) -> Option<f64> {
        let heights = Heights::new(path, start, self.l1, self.l2);
        let y = |theta: f64| heights.at(theta * h).0;
        let (y0, dy0) = heights.at(0.0);
        let y1 = y(1.0);
        let mut first: Option<f64> = None;
        for (ground, level) in [(true, 0.0), (false, self.foot_threshold)] {
            let below = self.below(ground, y0);
            // the foot's distance beyond the level less PAST, and its rate
            // per fraction of the update
            let sign = if below { 1.0 } else { -1.0 };
            let gap = |theta: f64| {
                let (y, dy) = heights.at(theta * h);
                (sign * (y - level) - PAST, sign * dy * h)
            };
            let g0 = sign * (y0 - level) - PAST;
            let near = (y0 - level).abs().min((y1 - level).abs()) < GRAZE_BAND;
            let g1 = sign * (y1 - level) - PAST;
            let hi = match g1 > 0.0 {
                true => Some((1.0, g1)),
                false if near => graze(y0, y(0.5), y1, level)
                    .map(|v| (v, gap(v).0))
                    .filter(|&(_, g)| g > 0.0),
                false => None,
            };
            let Some((hi, ghi)) = hi else { continue };
            let theta = locate(gap, (g0, sign * dy0 * h, hi, ghi));
            if theta > edge && theta < 1.0 - edge && first.is_none_or(|f| theta < f) {
                first = Some(theta);
            }
        }
        first
    }

    /// The earliest event of any leg of `paths` (`leg_event`).
    pub fn first_event(&self, paths: &[LegPath], h: f64, edge: f64) -> Option<f64> {
        paths
            .iter()
            .filter_map(|path| self.leg_event(path, h, edge))
            .min_by(f64::total_cmp)
    }
}

/// A graze: the foot height, nearly a quadratic in θ (fitted through its
/// values y0, ym, y1 at θ = 0, ½, 1), turns inside the part beyond `level`
/// and back. The turning fraction (NaN or outside (0, 1): None).
pub fn graze(y0: f64, ym: f64, y1: f64, level: f64) -> Option<f64> {
    let curve = 2.0 * (y1 + y0) - 4.0 * ym;
    let slope = y1 - y0 - curve;
    let turn = -slope / (2.0 * curve);
    let at = y0 + slope * turn + curve * turn * turn;
    let across = (y0 - level).signum() != (at - level).signum();
    (turn > 0.0 && turn < 1.0 && across).then_some(turn)
}

/// The smallest fraction in (0, hi] at which the foot is `PAST` beyond
/// the level: the root of `gap` (the foot's distance beyond less `PAST`,
/// and its rate per fraction), given its value g0 (negative) and rate r0
/// at 0 and its value ghi at `hi` (positive). A first trial at the
/// quadratic's root (`first_trial`), then Newton steps aimed at
/// the middle of the acceptance (0, `GAP_TOL`], each kept inside the
/// bracket (a halving where one would leave it); it stops at a fraction
/// whose gap is accepted (to 1e-15 m), or when the bracket is 1e-12 of the part wide
/// (the foot height's rounding can hide a narrower root). Two or three
/// evaluations where bisection takes 40. The fraction returned is on the
/// far side.
fn locate(gap: impl Fn(f64) -> (f64, f64), (g0, r0, hi, ghi): (f64, f64, f64, f64)) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    let half = 0.5 * BISECT_TOL;
    let mut next = first_trial(g0, r0, hi, ghi);
    for _ in 0..100 {
        if hi - lo <= BISECT_TOL {
            break;
        }
        let theta = match next > lo && next < hi {
            true => next.clamp(lo + half, hi - half),
            false => 0.5 * (lo + hi),
        };
        let (g, rate) = gap(theta);
        if g > 0.0 && g <= GAP_TOL {
            return theta;
        }
        match g > 0.0 {
            true => hi = theta,
            false => lo = theta,
        }
        next = theta - (g - 0.5 * GAP_TOL) / rate;
    }
    hi
}

/// The first trial of `locate`: the smallest root in (0, hi) of the
/// quadratic with the gap's value g0 (negative) and rate r0 at 0 and its
/// value ghi at `hi` (the foot height is a quadratic in θ but for the
/// small turn of its joints' cosines, so this lands within rounding of the
/// root where a chord lands anywhere: a foot chattering on the ground turns
/// inside the update), else the chord's.
fn first_trial(g0: f64, r0: f64, hi: f64, ghi: f64) -> f64 {
    let c = (ghi - g0 - r0 * hi) / (hi * hi);
    let disc = r0 * r0 - 4.0 * c * g0;
    let denom = r0 + disc.max(0.0).sqrt();
    match disc >= 0.0 && denom > 0.0 {
        true => -2.0 * g0 / denom,
        false => hi * (g0 / (g0 - ghi)),
    }
}

/// The edge of a part of `left` seconds of a step of `dt`: `EDGE` of the
/// step, as a fraction of the part.
pub fn part_edge(dt: f64, left: f64) -> f64 {
    EDGE * dt / left
}

#[cfg(test)]
mod tests {
    use super::*;

    const LEVELS: Levels = Levels {
        l1: 0.5,
        l2: 0.5,
        foot_threshold: 0.01,
    };

    /// A leg whose foot starts `y0` above the ground, hip straight above
    /// it (θ1 = θ2 = 0: the foot is y_H − L1 − L2), falling at `v` m/s.
    fn falling(y0: f64, v: f64) -> LegPath {
        LegPath {
            q: [y0 + 1.0, 0.0, 0.0],
            qd: [-v, 0.0, 0.0],
            qdd: [0.0; 3],
        }
    }

    #[test]
    fn the_search_heights_match_the_foot_height() {
        let path = LegPath {
            q: [0.3, 0.4, -0.9],
            qd: [-0.2, 3.0, -5.0],
            qdd: [4.0, -200.0, 300.0],
        };
        let heights = Heights::new(&path, path.start_trig(), 0.11, 0.13);
        // small turns by the series, the last (d ≈ 0.45 rad) by libm
        for h in [0.0, 1e-6, 1e-4, 3e-3, 0.05] {
            let (exact, fast) = (path.foot_height(0.11, 0.13, h), heights.at(h).0);
            approx::assert_abs_diff_eq!(fast, exact, epsilon = 1e-15);
            // the rate, against a central difference
            let e = 1e-7;
            let dy = (path.foot_height(0.11, 0.13, h + e) - path.foot_height(0.11, 0.13, h - e))
                / (2.0 * e);
            approx::assert_relative_eq!(heights.at(h).1, dy, max_relative = 1e-6);
        }
    }

    #[test]
    fn a_falling_foot_is_cut_where_it_crosses_each_level() {
        // 2 cm above the ground, 1 m/s down, h = 30 ms: the threshold at
        // 10 ms, the ground at 20 ms
        let path = falling(0.02, 1.0);
        let theta = LEVELS.leg_event(&path, 0.03, EDGE).unwrap();
        approx::assert_abs_diff_eq!(theta, 1.0 / 3.0, epsilon = 1e-7);
        // `PAST` beyond the level, on its new side
        let y = path.foot_height(0.5, 0.5, theta * 0.03);
        assert!(y < 0.01 - PAST && y > 0.01 - 2.0 * PAST, "{y}");
        // from the threshold on, the ground is next
        let after = falling(0.01 - 1e-9, 1.0);
        let theta = LEVELS.leg_event(&after, 0.03, EDGE).unwrap();
        approx::assert_abs_diff_eq!(theta * 0.03, 0.01, epsilon = 1e-8);
        assert!(after.foot_height(0.5, 0.5, theta * 0.03) < 0.0);
    }

    #[test]
    fn no_event_without_a_crossing_or_at_the_edges() {
        assert_eq!(LEVELS.leg_event(&falling(0.5, 1.0), 0.01, EDGE), None);
        // the threshold crossed at 0.08 % of the part: inside the edge
        let edge = falling(0.010004, 1.0);
        assert_eq!(LEVELS.leg_event(&edge, 0.005, EDGE), None);
        let theta = LEVELS.leg_event(&edge, 0.005, 1e-4).unwrap();
        approx::assert_abs_diff_eq!(theta, 8e-4, epsilon = 1e-6);
    }

    #[test]
    fn a_graze_across_the_ground_and_back_is_found() {
        // 0.1 mm up, thrown down at 0.1 m/s and braked over 20 ms: the lowest
        // point (−0.15 mm at 5 ms) is under the ground
        let path = LegPath {
            q: [1.0001, 0.0, 0.0],
            qd: [-0.1, 0.0, 0.0],
            qdd: [10.0, 0.0, 0.0],
        };
        let y = |h: f64| path.foot_height(0.5, 0.5, h);
        assert!(y(0.0) > 0.0 && y(0.02) > 0.0 && y(0.005) < 0.0);
        let theta = LEVELS.leg_event(&path, 0.02, EDGE).unwrap();
        assert!(y(theta * 0.02) < -PAST && y((theta - 1e-6) * 0.02) > -PAST);
        // the earliest leg wins
        let later = falling(0.019, 1.0);
        let both = LEVELS.first_event(&[later, path], 0.02, EDGE).unwrap();
        assert_eq!(both, theta);
    }
}
