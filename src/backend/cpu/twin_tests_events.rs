//! Twin tests of event location on lanes (`events.rs`) against the
//! model's exact scalar search (`model::events::Levels::leg_event`), on
//! legs whose feet start within 2 mm of the ground or of y_F0, moving and
//! accelerating hard, over steps of 1e-5 to 1e-3 s.

use super::super::events::{leg_events, may_cross};
use super::*;
use crate::model::events::{LegPath, Levels, GAP_TOL, PAST};

/// The vector search's fractions against the scalar search's: the two
/// accept any fraction at which the foot is between `PAST` and `PAST` +
/// `GAP_TOL` beyond (to 1e-15 m, in their own rounding), which at the
/// slowest feet here (~1e-5 m per part) spans ~1e-10 of the part.
const LEG_EVENTS_THETA_TOL: f64 = 1e-9;

/// One random leg of eight lanes near a level (the ground in even trials,
/// y_F0 in odd ones), its accelerations, foot and step.
fn near_a_level(
    rng: &mut Rng,
    bp: &BlockParams,
    trial: usize,
) -> (LegLanes<0>, [P; 4], Foot<0>, f64) {
    let mut leg = random_leg(rng);
    let h = [1e-5, 1e-4, 1e-3][trial % 3];
    let qdd = [
        rng.lanes(-50.0, 50.0),
        rng.lanes(-300.0, 300.0),
        rng.lanes(-400.0, 400.0),
        rng.lanes(-400.0, 400.0),
    ];
    // the hip height that puts the foot near a level
    let target =
        rng.lanes(-2e-3, 2e-3) + V::load(&bp.foot_threshold) * P::splat((trial % 2) as f64);
    let lift = foot_kinematics::<PORTABLE>(bp, &leg).fy - leg.q[1];
    leg.q[1] = target - lift;
    let ft = foot_kinematics::<PORTABLE>(bp, &leg);
    (leg, qdd, ft, h)
}

/// Lane l of `leg` as the model's leg path, and its levels.
fn lane_path(p: &Params, leg: &LegLanes<0>, qdd: &[P; 4], l: usize) -> (LegPath, Levels) {
    let path = LegPath {
        q: [leg.q[1].0[l] + p.body_height, leg.q[2].0[l], leg.q[3].0[l]],
        qd: [leg.v[1].0[l], leg.v[2].0[l], leg.v[3].0[l]],
        qdd: [qdd[1].0[l], qdd[2].0[l], qdd[3].0[l]],
    };
    let levels = Levels {
        l1: p.l1,
        l2: p.l2,
        foot_threshold: p.foot_threshold,
    };
    (path, levels)
}

/// `events::may_cross`, the vector test of event location, against the
/// exact search (edge 0: every crossing counts): it never misses a lane
/// the exact test cuts, and it lets most of the others through uncut.
#[test]
fn may_cross_never_misses_an_event() {
    let ps = params();
    let bp = block(&ps, 1e-4);
    let mut rng = Rng(0x5eed_e7e7_0000_0001);
    let (mut events, mut flagged, mut lanes) = (0, 0, 0);
    for trial in 0..3000 {
        let (leg, qdd, ft, h) = near_a_level(&mut rng, &bp, trial);
        let near = may_cross::<PORTABLE>(&bp, &leg, &ft, &qdd, P::splat(h));
        for (l, p) in ps.iter().enumerate() {
            let (path, levels) = lane_path(p, &leg, &qdd, l);
            let exact = levels.leg_event(&path, h, 0.0);
            assert!(
                exact.is_none() || near.get(l),
                "trial {trial}, lane {l}: an event at {exact:?} of {h} s missed, {path:?}"
            );
            events += usize::from(exact.is_some());
            flagged += usize::from(near.get(l));
            lanes += 1;
        }
    }
    assert!(
        events > lanes / 10,
        "too few events to test: {events} of {lanes}"
    );
    assert!(
        flagged < events + (lanes - events) / 2,
        "{flagged} flagged of {lanes} ({events} cut)"
    );
}

/// `events::leg_events`, the exact search on lanes, against the scalar
/// one on the lanes `may_cross` flags: where it does not hand a lane to
/// the scalar search it finds the same events (none where there is none)
/// at fractions within `LEG_EVENTS_THETA_TOL`, with the foot `PAST` beyond
/// its level to 1e-14 m; and it hands over few lanes.
#[test]
fn leg_events_match_the_exact_search() {
    let ps = params();
    let bp = block(&ps, 1e-4);
    let mut rng = Rng(0x5eed_e7e7_0000_0002);
    let (mut events, mut handed, mut worst) = (0, 0, 0.0_f64);
    for trial in 0..3000 {
        let (leg, qdd, ft, h) = near_a_level(&mut rng, &bp, trial);
        let near = may_cross::<PORTABLE>(&bp, &leg, &ft, &qdd, P::splat(h));
        let edge = P::splat(0.0);
        let (theta, scalar) =
            leg_events::<PORTABLE>(&bp, (&leg, &ft, &qdd), P::splat(h), edge, near);
        for (l, p) in ps.iter().enumerate() {
            let (path, levels) = lane_path(p, &leg, &qdd, l);
            let exact = levels.leg_event(&path, h, 0.0);
            events += usize::from(exact.is_some());
            if scalar.get(l) || !near.get(l) {
                handed += usize::from(scalar.get(l) && exact.is_some());
                continue;
            }
            let at = || {
                format!(
                    "trial {trial}, lane {l}: {exact:?} against {}, {path:?}",
                    theta.0[l]
                )
            };
            let Some(want) = exact else {
                assert_eq!(theta.0[l], 1.0, "{}", at());
                continue;
            };
            let got = theta.0[l];
            worst = worst.max((got - want).abs());
            assert!((got - want).abs() <= LEG_EVENTS_THETA_TOL, "{}", at());
            let y = path.foot_height(p.l1, p.l2, got * h);
            let beyond = y.abs().min((y - p.foot_threshold).abs());
            assert!(
                (beyond - PAST).abs() <= GAP_TOL + 1e-14,
                "{}: the foot {beyond:e} m from its level",
                at()
            );
        }
    }
    assert!(events > 2000, "too few events to test: {events}");
    assert!(
        handed * 20 < events,
        "{handed} of {events} events left to the scalar search (worst fraction {worst:e})"
    );
}
