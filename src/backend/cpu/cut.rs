//! The cut of a part (docs/MODEL.md §8 item 6): each lane's first event,
//! from the search on lanes (`events::leg_events`) and, for the lanes it
//! hands over, the model's scalar search. Apart from `kernel.rs`, which
//! calls it through `Block`, and from `events.rs`, which it uses.

use super::events::Part;
use super::kernel::Block;
use super::lanes::{M, V, W};
use crate::model::events::{part_edge, LegPath, Levels};
use crate::model::N_LEGS;

impl Block {
    /// The first event of each lane: `first`, the earliest the vector
    /// search found (`events::leg_events`), and the scalar search's
    /// (`lane_event`, with the cosines and sines `trig` of each leg's θ1
    /// and θ1 + θ2 from its kinematics) over the legs `scalar` leaves to
    /// it. The lanes cut, and the fraction of the part each takes (1 where
    /// uncut).
    pub(super) fn cut<const F: u8>(
        &self,
        qdds: &[[V<F>; 4]; N_LEGS],
        trig: &[[V<F>; 4]; N_LEGS],
        scalar: &[M; N_LEGS],
        first: V<F>,
        part: &Part,
    ) -> (M, [f64; W]) {
        let mut theta = first.0;
        let any = scalar.iter().fold(M::FALSE, |a, &m| a | m);
        if any.any() {
            for (l, t) in theta.iter_mut().enumerate() {
                if any.get(l) {
                    let legs = scalar.map(|m| m.get(l));
                    let exact = self.lane_event(l, legs, qdds, trig, part.left[l]);
                    *t = t.min(exact.unwrap_or(1.0));
                }
            }
        }
        (M::from_fn(|l| theta[l] < 1.0), theta)
    }

    /// The exact first event of lane `l` (`Levels::leg_event`, the earliest
    /// over the legs of `legs`: the vector test flags every leg the exact
    /// one would cut) over an update of `h` seconds from the block's
    /// current state at the accelerations `qdds` (per leg, [ẍ, ÿ, θ̈1, θ̈2]).
    fn lane_event<const F: u8>(
        &self,
        l: usize,
        legs: [bool; N_LEGS],
        qdds: &[[V<F>; 4]; N_LEGS],
        trig: &[[V<F>; 4]; N_LEGS],
        h: f64,
    ) -> Option<f64> {
        let p = &self.p;
        let levels = Levels {
            l1: p.l1.0[l],
            l2: p.l2.0[l],
            foot_threshold: p.foot_threshold.0[l],
        };
        let edge = part_edge(self.dt, h);
        (0..N_LEGS)
            .filter(|&i| legs[i])
            .filter_map(|i| {
                let path = LegPath {
                    q: [
                        self.y[i].0[l] + p.body_height.0[l],
                        self.t1[i].0[l],
                        self.t2[i].0[l],
                    ],
                    qd: [self.vy[i].0[l], self.w1[i].0[l], self.w2[i].0[l]],
                    qdd: [qdds[i][1].0[l], qdds[i][2].0[l], qdds[i][3].0[l]],
                };
                let [c1, s1, c12, s12] = trig[i].map(|v| v.0[l]);
                levels.leg_event_from(&path, [(c1, s1), (c12, s12)], h, edge)
            })
            .min_by(f64::total_cmp)
    }
}
