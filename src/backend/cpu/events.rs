//! Event location on lanes (docs/MODEL.md §8 item 6, `model::events`): a
//! vector test per leg that finds the lanes where a foot may cross the
//! ground or the gain threshold y_F0 inside the update (`may_cross`), then
//! for those lanes the model's exact search, on lanes (`leg_events`: the
//! same trials as the scalar `Levels::leg_event`, lane by lane), which
//! hands the rare lanes it does not cover (a graze candidate, a joint
//! turning more than 0.1 rad) to the scalar search (`cut.rs`, `Block::cut`).
//!
//! Both evaluate the foot height with the start's sines and cosines
//! rotated by the small angle the joint turns through (a Taylor series to
//! δ⁷, exact to ~1e-12 m for |δ| ≤ 0.1 rad). The vector test is looser than
//! the exact one by a band of 1e-9 m, so that it never misses a crossing
//! the exact test would cut. Each lane then takes the rest of its step in
//! the block's next pass (`Part`), beside the lanes that start their next
//! step.

use super::block_params::BlockParams;
use super::lanes::{Lanes, M, V, W};
use super::leg::{Foot, LegLanes};
use crate::model::events::{BISECT_TOL, GAP_TOL, GRAZE_BAND, PAST};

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

/// The foot height and its rate after `th` seconds (per lane) of an update
/// at the accelerations `qdd` from leg state `leg` (foot `foot`):
/// q(t) = q₀ + t·(q̇₀ + t·q̈), the vector twin of `model::events`'
/// `Heights::at` (the start's cosines turned by `rotate`, valid while no
/// joint turns more than `TURN_MAX`).
#[inline(always)]
fn height_rate<const F: u8>(
    p: &BlockParams,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    qdd: &[V<F>; 4],
    th: V<F>,
) -> (V<F>, V<F>) {
    let s = |x: &Lanes| V::<F>::load(x);
    let moved = |c: usize| th * th.mul_add(qdd[c], leg.v[c]);
    let rate = |c: usize| (th + th).mul_add(qdd[c], leg.v[c]);
    let d1 = moved(2);
    let d12 = d1 + moved(3);
    let (c1, s1) = rotate(foot.c1, foot.s1, d1);
    let (c12, s12) = rotate(foot.c12, foot.s12, d12);
    let yh = (leg.q[1] + s(&p.body_height)) + moved(1);
    let (l1, l2) = (s(&p.l1), s(&p.l2));
    let y = yh - l1.mul_add(c1, l2 * c12);
    let r1 = rate(2);
    let dy = (l2 * s12).mul_add(r1 + rate(3), (l1 * s1).mul_add(r1, rate(1)));
    (y, dy)
}

/// The foot height after the fraction `theta` of an update of `h` seconds
/// (`height_rate`).
#[inline(always)]
fn height_at<const F: u8>(
    p: &BlockParams,
    leg: &LegLanes<F>,
    foot: &Foot<F>,
    qdd: &[V<F>; 4],
    h: V<F>,
    theta: f64,
) -> V<F> {
    height_rate(p, leg, foot, qdd, h * V::splat(theta)).0
}

/// A graze candidate at `level` from the foot heights y0, ym, y1 at the
/// start, middle and end of the update: the quadratic through them turns
/// inside the update (loosely) and beyond the level, to within `BAND`
/// (looser than `model::events::graze`).
#[inline(always)]
fn graze_candidate<const F: u8>(y0: V<F>, ym: V<F>, y1: V<F>, level: V<F>) -> M {
    let band = V::<F>::splat(BAND);
    let curve = V::<F>::splat(2.0) * (y1 + y0) - V::splat(4.0) * ym;
    let slope = (y1 - y0) - curve;
    let turn = -slope / (V::splat(2.0) * curve);
    let at = curve.mul_add(turn * turn, slope.mul_add(turn, y0));
    let inside = turn.gt(V::splat(-0.01)) & turn.lt(V::splat(1.01));
    inside & ((y0 - level) * (at - level)).le(band * band)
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
        out = out | cross | (near & graze_candidate(y0, ym, y1, level));
    }
    out
}

/// The most a joint may turn over an update for `rotate` (the scalar
/// search's own limit for its series), rad.
const TURN_MAX: f64 = 0.1;

/// The exact search of `model::events::Levels::leg_event` on lanes, for
/// the lanes `lanes` of one leg over an update of `h` seconds at `qdd`:
/// per lane the earliest fraction θ ∈ (edge, 1 − edge) at which the foot
/// is `PAST` beyond a level it started on the other side of (1 where
/// none), and the lanes it leaves to the scalar search: a graze candidate
/// (a foot that turns inside the update, a few in 10⁵ cuts) or a joint
/// turning more than `TURN_MAX`. The same trials as the scalar search
/// (`locate_lanes`), lane by lane, in the engine's rounding.
#[inline(always)]
pub(crate) fn leg_events<const F: u8>(
    p: &BlockParams,
    (leg, foot, qdd): (&LegLanes<F>, &Foot<F>, &[V<F>; 4]),
    h: V<F>,
    edge: V<F>,
    lanes: M,
) -> (V<F>, M) {
    let zero = V::<F>::splat(0.0);
    let one = V::<F>::splat(1.0);
    let past = V::<F>::splat(PAST);
    let (y0, dy0) = height_rate(p, leg, foot, qdd, zero);
    let y1 = height_at(p, leg, foot, qdd, h, 1.0);
    let moved = |r: V<F>, a: V<F>| h * h.mul_add(a.abs(), r.abs());
    let turn = V::splat(TURN_MAX);
    let big =
        moved(leg.v[2], qdd[2]).gt(turn) | moved(leg.v[2] + leg.v[3], qdd[2] + qdd[3]).gt(turn);
    let mut scalar = lanes & big;
    let mut first = one;
    let threshold = V::<F>::load(&p.foot_threshold);
    for (ground, level) in [(true, zero), (false, threshold)] {
        let below = if ground { y0.lt(level) } else { y0.le(level) };
        let sign = below.select(one, -one);
        let g0 = sign * (y0 - level) - past;
        let g1 = sign * (y1 - level) - past;
        let cross = lanes & g1.gt(zero);
        let near = (y0 - level)
            .abs()
            .min((y1 - level).abs())
            .lt(V::splat(GRAZE_BAND));
        let maybe = lanes & !cross & near;
        if maybe.any() {
            let ym = height_at(p, leg, foot, qdd, h, 0.5);
            scalar = scalar | (maybe & graze_candidate(y0, ym, y1, level));
        }
        let search = cross & !scalar;
        if !search.any() {
            continue;
        }
        let gap = Gap {
            p,
            path: (leg, foot, qdd),
            h,
            sign,
            level,
        };
        let theta = locate_lanes(&gap, (g0, sign * dy0 * h, g1), search);
        let ok = search & theta.gt(edge) & theta.lt(one - edge);
        first = ok.select(first.min(theta), first);
    }
    (first, scalar)
}

/// One leg's distance beyond a level less `PAST` along an update, the
/// side being given by `sign` (1: below the level at the start).
struct Gap<'a, const F: u8> {
    p: &'a BlockParams,
    path: (&'a LegLanes<F>, &'a Foot<F>, &'a [V<F>; 4]),
    h: V<F>,
    sign: V<F>,
    level: V<F>,
}

impl<const F: u8> Gap<'_, F> {
    /// The gap after the fraction `theta` of the update, and its rate per
    /// fraction (a method, not a closure, so that it inlines into the
    /// kernel's instruction set).
    #[inline(always)]
    fn at(&self, theta: V<F>) -> (V<F>, V<F>) {
        let (leg, foot, qdd) = self.path;
        let (y, dy) = height_rate(self.p, leg, foot, qdd, self.h * theta);
        let past = V::<F>::splat(PAST);
        (self.sign * (y - self.level) - past, self.sign * dy * self.h)
    }
}

/// `model::events::locate` on lanes (its first trial, then Newton steps
/// kept inside the bracket, each lane stopping where the scalar search
/// would): the root in (0, 1] of `gap` for the lanes `lanes`, given its
/// value g0 (negative) and rate r0 at 0 and its value g1 (positive) at 1.
#[inline(always)]
fn locate_lanes<const F: u8>(gap: &Gap<'_, F>, (g0, r0, g1): (V<F>, V<F>, V<F>), lanes: M) -> V<F> {
    let zero = V::<F>::splat(0.0);
    let one = V::<F>::splat(1.0);
    let half = V::<F>::splat(0.5 * BISECT_TOL);
    let (mut lo, mut hi) = (zero, one);
    // the quadratic's root (`model::events::first_trial` with hi = 1)
    let c = (g1 - g0) - r0;
    let disc = r0.mul_add(r0, V::splat(-4.0) * c * g0);
    let denom = r0 + disc.max(zero).sqrt();
    let quad = disc.ge(zero) & denom.gt(zero);
    let mut next = quad.select(V::splat(-2.0) * g0 / denom, g0 / (g0 - g1));
    let (mut out, mut pending) = (one, lanes);
    for _ in 0..100 {
        let narrow = pending & (hi - lo).le(V::splat(BISECT_TOL));
        out = narrow.select(hi, out);
        pending = pending & !narrow;
        if !pending.any() {
            return out;
        }
        let inside = next.gt(lo) & next.lt(hi);
        let theta = inside.select(next.clamp(lo + half, hi - half), (lo + hi) * 0.5);
        let (g, rate) = gap.at(theta);
        let far = g.gt(zero);
        let accept = pending & far & g.le(V::splat(GAP_TOL));
        out = accept.select(theta, out);
        pending = pending & !accept;
        hi = (pending & far).select(theta, hi);
        lo = (pending & !far).select(theta, lo);
        next = theta - (g - V::splat(0.5 * GAP_TOL)) / rate;
    }
    pending.select(hi, out)
}

/// Where each lane is inside its step: the part it takes next starts
/// `offset` steps after t_k and lasts `left` seconds, and is its `n`-th
/// (1 to `MAX_PARTS`, the last never cut); `active` the lanes that take it
/// (those with work left in the chunk), `detect` those whose events are
/// looked for (the running ones, before their last part).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Part {
    pub offset: [f64; W],
    pub left: [f64; W],
    pub active: M,
    pub detect: M,
    pub n: [u32; W],
}

impl Part {
    /// Every lane at the start of a step of `dt` (the masks set by the
    /// caller).
    pub(crate) fn first(dt: f64) -> Part {
        Part {
            offset: [0.0; W],
            left: [dt; W],
            active: M::FALSE,
            detect: M::FALSE,
            n: [1; W],
        }
    }

    /// After this part: the lanes `cut` at the fractions `theta` of it take
    /// the rest of their step, those that `ended` theirs start the next, a
    /// step being `dt`.
    pub(crate) fn next(&self, cut: M, ended: M, theta: &[f64; W], dt: f64) -> Part {
        let mut next = *self;
        for (l, t) in theta.iter().enumerate() {
            if cut.get(l) {
                let h = t * self.left[l];
                next.offset[l] += h / dt;
                next.left[l] -= h;
                next.n[l] += 1;
            } else if ended.get(l) {
                next.offset[l] = 0.0;
                next.left[l] = dt;
                next.n[l] = 1;
            }
        }
        next
    }
}
