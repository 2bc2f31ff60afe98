//! Event location inside a step (docs/MODEL.md §8, item 6): the instant a
//! foot crosses the ground y = 0 (touchdown, lift-off) or the gain
//! threshold y_F0 (Kf_low ↔ Kf_high) inside an update.
//!
//! Within one update the accelerations are fixed by the state the update
//! starts from, so the state after any fraction θ of an update of h seconds
//! is exactly the semi-implicit Euler update over θ·h:
//! q(θ) = q₀ + θh·(q̇₀ + θh·q̈). A step is cut at the first crossing θ of
//! any foot (found by bisection on the foot height of q(θ), just past the
//! level, on its new side), the forces, contacts and gains re-evaluated
//! there, and the rest of the step treated the same way, at most
//! `MAX_PARTS` parts. The functions here are scalar f64, one leg at a time;
//! the reference and the batched CPU engine call them alike (the CPU engine
//! for the lanes its vector test finds near a level), the WGSL engine has
//! their f32 twin in `shaders/leg.wgsl`.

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

/// The bisection stops when the bracket is this narrow (a fraction of the
/// part).
const BISECT_TOL: f64 = 1e-12;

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
        let y = |theta: f64| path.foot_height(self.l1, self.l2, theta * h);
        let (y0, y1) = (y(0.0), y(1.0));
        let mut first: Option<f64> = None;
        for (ground, level) in [(true, 0.0), (false, self.foot_threshold)] {
            let below = self.below(ground, y0);
            let past = |v: f64| match below {
                true => y(v) - level > PAST,
                false => level - y(v) > PAST,
            };
            let near = (y0 - level).abs().min((y1 - level).abs()) < GRAZE_BAND;
            let hi = match past(1.0) {
                true => Some(1.0),
                false if near => graze(y0, y(0.5), y1, level).filter(|&v| past(v)),
                false => None,
            };
            let Some(hi) = hi else { continue };
            let theta = bisect(past, hi);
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

/// The smallest fraction in (0, hi] at which `past` holds, by bisection
/// (to 1e-12 of the part), `past(hi)` assumed; the fraction returned is on
/// the far side.
fn bisect(past: impl Fn(f64) -> bool, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, hi);
    while hi - lo > BISECT_TOL {
        let mid = 0.5 * (lo + hi);
        if past(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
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
