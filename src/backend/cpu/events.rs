//! Event location on lanes (docs/MODEL.md §8 item 6, `model::events`): a
//! vector test per leg that finds the lanes where a foot may cross the
//! ground or the gain threshold y_F0 inside the update (`may_cross`), then
//! for those lanes only the model's exact scalar search (`Block::cut`).
//!
//! The vector test evaluates the foot height at the end and the middle of
//! the update with the start's sines and cosines rotated by the small angle
//! the joint turns through (a Taylor series to δ⁷, exact to ~1e-12 m for
//! |δ| ≤ 0.1 rad), and is looser than the exact test by a band of 1e-9 m,
//! so that it never misses a crossing the exact test would cut.

use super::block_params::BlockParams;
use super::lanes::{Lanes, M, V, W};
use super::leg::{Foot, LegLanes};
use crate::model::events::GRAZE_BAND;

/// The vector test's allowance on the foot height (m) over the exact one.
const BAND: f64 = 1e-9;

/// (cos(x + δ), sin(x + δ)) from (cos x, sin x) and a small δ.
#[inline(always)]
fn rotate<const F: u8>(c: V<F>, s: V<F>, d: V<F>) -> (V<F>, V<F>) {
    let d2 = d * d;
    let one = V::<F>::splat(1.0);
    // cos δ = 1 − δ²/2 + δ⁴/24 − δ⁶/720, sin δ = δ(1 − δ²/6 + δ⁴/120 − δ⁶/5040)
    let cd = d2.mul_add(
        d2.mul_add(
            d2.mul_add(V::splat(-1.0 / 720.0), V::splat(1.0 / 24.0)),
            V::splat(-0.5),
        ),
        one,
    );
    let sd = d * d2.mul_add(
        d2.mul_add(
            d2.mul_add(V::splat(-1.0 / 5040.0), V::splat(1.0 / 120.0)),
            V::splat(-1.0 / 6.0),
        ),
        one,
    );
    (c.mul_add(cd, -(s * sd)), s.mul_add(cd, c * sd))
}

/// The foot height after the fraction `theta` of an update of `h` seconds
/// at the accelerations `qdd` from leg state `leg` (foot `foot`):
/// q(θ) = q₀ + θh·(q̇₀ + θh·q̈).
#[inline(always)]
fn height_at<const F: u8>(
    p: &BlockParams,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    qdd: &[V<F>; 4],
    h: V<F>,
    theta: f64,
) -> V<F> {
    let s = |x: &Lanes| V::<F>::load(x);
    let th = h * V::splat(theta);
    let moved = |c: usize| th * th.mul_add(qdd[c], leg.v[c]);
    let d1 = moved(2);
    let d12 = d1 + moved(3);
    let (c1, _) = rotate(foot.c1, foot.s1, d1);
    let (c12, _) = rotate(foot.c12, foot.s12, d12);
    let yh = (leg.q[1] + s(&p.body_height)) + moved(1);
    yh - s(&p.l1).mul_add(c1, s(&p.l2) * c12)
}

/// The lanes where the foot of `leg` may cross the ground (y < 0) or the
/// threshold (y ≤ y_F0) during an update of `h` seconds at `qdd`: a side
/// change between the start and the end, an end within `BAND` of a level,
/// or a graze candidate (`model::events::graze`, loosened by `BAND`).
#[inline(always)]
pub(crate) fn may_cross<const F: u8>(
    p: &BlockParams,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    qdd: &[V<F>; 4],
    h: V<F>,
) -> M {
    let y0 = foot.fy;
    let band = V::<F>::splat(BAND);
    // a cheap bound first: over the update a coordinate moves at most
    // h·(|q̇| + h·|q̈|), the foot height at most Δy_H + L1·Δθ1 +
    // L2·Δ(θ1 + θ2) (|d cos θ| ≤ |dθ|); a foot farther than that from
    // both levels crosses neither (most legs, most steps)
    let s = |x: &Lanes| V::<F>::load(x);
    let moved = |r: V<F>, a: V<F>| h * h.mul_add(a.abs(), r.abs());
    let turn12 = moved(leg.v[2] + leg.v[3], qdd[2] + qdd[3]);
    let reach = s(&p.l1).mul_add(moved(leg.v[2], qdd[2]), s(&p.l2) * turn12)
        + moved(leg.v[1], qdd[1])
        + band;
    let threshold = s(&p.foot_threshold);
    if !(y0.abs().lt(reach) | (y0 - threshold).abs().lt(reach)).any() {
        return M::FALSE;
    }
    let y1 = height_at(p, leg, foot, qdd, h, 1.0);
    let ym = height_at(p, leg, foot, qdd, h, 0.5);
    let zero = V::<F>::splat(0.0);
    let mut out = M::FALSE;
    for (ground, level) in [(true, zero), (false, threshold)] {
        let below = |y: V<F>| if ground { y.lt(level) } else { y.le(level) };
        let (b0, b1) = (below(y0), below(y1));
        let cross = (b0 & !b1) | (b1 & !b0) | (y1 - level).abs().lt(band);
        let near = (y0 - level)
            .abs()
            .min((y1 - level).abs())
            .lt(V::splat(GRAZE_BAND));
        let curve = V::<F>::splat(2.0) * (y1 + y0) - V::splat(4.0) * ym;
        let slope = (y1 - y0) - curve;
        let turn = -slope / (V::splat(2.0) * curve);
        let at = curve.mul_add(turn * turn, slope.mul_add(turn, y0));
        let inside = turn.gt(V::splat(-0.01)) & turn.lt(V::splat(1.01));
        let across = ((y0 - level) * (at - level)).le(band * band);
        out = out | cross | (near & inside & across);
    }
    out
}

/// Where each lane is inside step k: the part it takes next starts
/// `offset` steps after t_k and lasts `left` seconds; `active` the lanes
/// that take it (every lane for the first part, the cut ones after),
/// `detect` those whose events are looked for (the running ones).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Part {
    pub offset: [f64; W],
    pub left: [f64; W],
    pub active: M,
    pub detect: M,
    /// The part's number, 1 to `MAX_PARTS` (the last is never cut).
    pub n: u32,
}

impl Part {
    /// The first part: the whole step of `dt`, every lane, events looked
    /// for in the lanes of `live`.
    pub(crate) fn first(dt: f64, live: M) -> Part {
        Part {
            offset: [0.0; W],
            left: [dt; W],
            active: M::from_fn(|_| true),
            detect: live,
            n: 1,
        }
    }

    /// The part after this one for the lanes `cut` at the fractions
    /// `theta` of it, a step being `dt`.
    pub(crate) fn rest(&self, cut: M, theta: &[f64; W], dt: f64) -> Part {
        let mut next = Part {
            active: cut,
            detect: cut,
            n: self.n + 1,
            ..*self
        };
        for (l, t) in theta.iter().enumerate() {
            if cut.get(l) {
                let h = t * self.left[l];
                next.offset[l] += h / dt;
                next.left[l] -= h;
            }
        }
        next
    }
}
