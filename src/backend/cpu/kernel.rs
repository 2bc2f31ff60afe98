//! One block of `W` instances stepped together (structure of arrays, f64
//! lanes), following `reference::ReferenceSim::step` and docs/MODEL.md §8
//! exactly, in a frame that moves with the nominal hips so that the state keeps
//! its precision along the walk:
//!
//! - x = x_H − X_i − V_F·t_k and v_x = ẋ_H − V_F (the update
//!   x_{k+1} = x_k + Δt·v_{x,k+1} is exact in this frame), y = y_H − H_B;
//! - the foot's x is kept in the same frame; the anchor is the foot's x at
//!   touchdown in the frame of that step plus the number of steps since
//!   touchdown, so x_F − x_A = x_F,rel − x_A,rel + V_F·Δt·n;
//! - the desired foot relative to the desired hip depends only on the local
//!   phase s (`model::gait::foot_relative`), and s comes from the integer
//!   step k in f64.
//!
//! Index sums are accumulated per step across the legs, over blocks of 256
//! steps, then across blocks (pairwise-like summation in f64).

#![allow(clippy::needless_range_loop)]

use super::block_params::BlockParams;
use super::events::{leg_events, may_cross, Part};
use super::lanes::{Lanes, E, M, V, W};
use super::leg::{
    accelerations, accumulate, body_forces, cascade, desired_joints, foot_kinematics, ground_force,
    integrate, ContactLanes, DesiredJoints, LegLanes, StepSums,
};
use crate::backend::batch::Status;
use crate::model::events::{part_edge, MAX_PARTS};
use crate::model::gait::{desired_foot, desired_hip};
use crate::model::indices::{EdgePeaks, IndexSums};
use crate::model::params::Windows;
use crate::model::params::{Params, SimSettings};
use crate::model::N_LEGS;

/// Steps per accumulation block (and between progress reports).
pub(crate) const CHUNK: u64 = 256;

// Accumulator slots: energy, torque², hip force², then err² [leg][4]
// (model::indices, shared with the GPU engine).
use crate::model::indices::{
    ACC_ENERGY as A_ENERGY, ACC_ERR as A_ERR, ACC_HIP_FORCE as A_HIP, ACC_TORQUE as A_TORQUE, N_ACC,
};

/// frac(k·Δt/T) per lane: the phase of the cycle at t_k = k·Δt, from the
/// integer k in f64 (exact k, one rounding of Δt/T and of the product), so
/// that it stays accurate for large k (absolute error below 2e-11 at
/// k = 1e10, Δt/T = 1e-5).
#[cfg(test)]
#[inline(always)]
pub(crate) fn cycle_phase<const F: u8>(k: u64, dt_over_t: &[f64; W]) -> V<F> {
    lane_phase([k; W], dt_over_t)
}

/// `cycle_phase` with each lane at its own step `ks[l]`.
#[inline(always)]
fn lane_phase<const F: u8>(ks: [u64; W], dt_over_t: &[f64; W]) -> V<F> {
    let mut c0 = [0.0 as E; W];
    for ((c, d), k) in c0.iter_mut().zip(dt_over_t).zip(ks) {
        const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5·2^52
        let t = k as f64 * d;
        let r = (t + MAGIC) - MAGIC;
        let fl = if r > t { r - 1.0 } else { r };
        *c = (t - fl) as E;
    }
    V(c0)
}

/// The cycle phase `c0` of t_k moved on by each lane's `part.offset` steps,
/// in [0, 1).
#[inline(always)]
fn shifted_phase<const F: u8>(c0: V<F>, part: &Part, dt_over_t: &[f64; W]) -> V<F> {
    V(std::array::from_fn(|l| {
        let c = c0.0[l] + part.offset[l] * dt_over_t[l];
        if c >= 1.0 {
            c - 1.0
        } else {
            c
        }
    }))
}

/// Stores leg i's new state into the lanes of `mask` only (the later parts
/// of a step split at an event, `events::Part`).
macro_rules! store_leg_masked {
    ($b:ident, $i:expr, $leg:expr, $mask:expr) => {{
        let [x, y, t1, t2] = $leg.q;
        let [vx, vy, w1, w2] = $leg.v;
        let m = $mask;
        for (v, slot) in [
            (x, &mut $b.x[$i]),
            (y, &mut $b.y[$i]),
            (t1, &mut $b.t1[$i]),
            (t2, &mut $b.t2[$i]),
            (vx, &mut $b.vx[$i]),
            (vy, &mut $b.vy[$i]),
            (w1, &mut $b.w1[$i]),
            (w2, &mut $b.w2[$i]),
        ] {
            m.select(v, V::load(slot)).store(slot);
        }
    }};
}

/// What one part of a step found: the lanes whose new state is not finite,
/// the hip/knee clearance of the state it started from, and the lanes cut
/// at an event with the fraction of the part they took.
struct PartOut<const F: u8> {
    bad: M,
    clear: V<F>,
    cut: M,
    theta: [f64; W],
}

/// The state, windows and accumulators of one block.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    pub p: BlockParams,
    pub dt: E,
    pub x: [Lanes; N_LEGS],
    pub y: [Lanes; N_LEGS],
    pub t1: [Lanes; N_LEGS],
    pub(crate) t2: [Lanes; N_LEGS],
    pub(crate) vx: [Lanes; N_LEGS],
    pub(crate) vy: [Lanes; N_LEGS],
    pub(crate) w1: [Lanes; N_LEGS],
    pub(crate) w2: [Lanes; N_LEGS],
    pub anchor: [Lanes; N_LEGS],
    pub(crate) nc: [Lanes; N_LEGS],
    pub contact: [M; N_LEGS],
    /// Windows per lane; padding lanes have total 0.
    pub(crate) warmup: [u64; W],
    pub total: [u64; W],
    /// The steps watched at each end of the evaluation window (`Windows::edge`).
    pub(crate) edge: [u64; W],
    /// The step k at which a lane stopped (t = (k + 1)·Δt) and why
    /// (`Status::Diverged` or `Status::Fallen`), if it did.
    pub stopped: [Option<(u64, Status)>; W],
    /// The lowest hip or knee height over the states q_1 … q_stop seen so far.
    pub(crate) min_clear: [f64; W],
    part: [Lanes; N_ACC],
    sums: [[f64; W]; N_ACC],
    tau_peak: Lanes,
    /// The interior and edge peaks of |τ_C| (docs/MODEL.md §11).
    tau_inner: Lanes,
    tau_edge: Lanes,
}

impl Block {
    /// A block of up to `W` instances (`ps` non-empty, at most `W`); the
    /// remaining lanes are padding (copies of the last instance that never
    /// run).
    pub fn new(ps: &[&Params], sim: &SimSettings) -> Self {
        assert!(!ps.is_empty() && ps.len() <= W);
        let mut padded: Vec<&Params> = ps.to_vec();
        while padded.len() < W {
            padded.push(ps[ps.len() - 1]);
        }
        let p = BlockParams::new(&padded, sim.dt);
        let mut b = Block {
            p,
            dt: sim.dt as E,
            x: [Lanes::ZERO; N_LEGS],
            y: [Lanes::ZERO; N_LEGS],
            t1: [Lanes::ZERO; N_LEGS],
            t2: [Lanes::ZERO; N_LEGS],
            vx: [Lanes::ZERO; N_LEGS],
            vy: [Lanes::ZERO; N_LEGS],
            w1: [Lanes::ZERO; N_LEGS],
            w2: [Lanes::ZERO; N_LEGS],
            anchor: [Lanes::ZERO; N_LEGS],
            nc: [Lanes::ZERO; N_LEGS],
            contact: [M::FALSE; N_LEGS],
            warmup: [0; W],
            total: [0; W],
            edge: [0; W],
            stopped: [None; W],
            min_clear: [f64::NAN; W],
            part: [Lanes::ZERO; N_ACC],
            sums: [[0.0; W]; N_ACC],
            tau_peak: Lanes::ZERO,
            tau_inner: Lanes::ZERO,
            tau_edge: Lanes::ZERO,
        };
        for (l, pp) in padded.iter().enumerate() {
            // initial state: hips at their desired positions and velocities
            // (x = y = v = 0 in the moving frame), joints from the IK at t = 0
            for i in 0..N_LEGS {
                let hip = desired_hip(pp, i, 0.0);
                let foot = desired_foot(pp, i, 0.0);
                let (th, thd) = crate::model::state::desired_joints(pp, &hip, &foot);
                b.t1[i].0[l] = th.x as E;
                b.t2[i].0[l] = th.y as E;
                b.w1[i].0[l] = thd.x as E;
                b.w2[i].0[l] = thd.y as E;
            }
            if l < ps.len() {
                let w = Windows::new(pp, sim);
                b.warmup[l] = w.warmup;
                b.total[l] = w.total();
                b.edge[l] = w.edge;
            }
        }
        b
    }

    /// The number of steps the block runs (the longest lane).
    pub fn steps(&self) -> u64 {
        self.total.iter().copied().max().unwrap_or(0)
    }

    /// Whether lane l is still running at step k.
    fn live_at(&self, k: u64, l: usize) -> bool {
        k < self.total[l] && self.stopped[l].is_none()
    }

    /// Whether lane l's state at the start of step k, q_k, is still to be
    /// checked for `fallen` (1 ≤ k ≤ total: q_k is the update of step
    /// k − 1).
    fn checked_at(&self, k: u64, l: usize) -> bool {
        k >= 1 && k <= self.total[l] && self.stopped[l].is_none()
    }

    /// Whether lane l has anything to do at step k: run it, or check q_k.
    fn due(&self, k: u64, l: usize) -> bool {
        self.live_at(k, l) || self.checked_at(k, l)
    }

    /// Lanes still running at step k.
    fn live(&self, k: u64) -> M {
        M::from_fn(|l| self.live_at(k, l))
    }

    /// Lanes whose q_k is still to be checked (`checked_at`).
    fn checked(&self, k: u64) -> M {
        M::from_fn(|l| self.checked_at(k, l))
    }

    /// Checks the state q_k held now (after the update of step k − 1,
    /// k = at[l]) for the lanes of `lanes`, with `clear` its hip/knee
    /// clearance.
    fn check_clearance(&mut self, at: &[u64; W], lanes: M, clear: &[E; W]) {
        for l in 0..W {
            if lanes.get(l) {
                let c = clear[l];
                self.min_clear[l] = self.min_clear[l].min(c);
                if c < 0.0 {
                    self.stopped[l] = Some((at[l] - 1, Status::Fallen));
                }
            }
        }
    }

    /// After the last step: checks the final state of the lanes that ran to
    /// the block's last step (the others were checked at the start of the
    /// step after their end).
    pub(crate) fn check_final(&mut self) {
        let n = self.steps();
        for l in 0..W {
            if n >= 1 && self.total[l] == n && self.stopped[l].is_none() {
                let legs = (0..N_LEGS)
                    .map(|i| ((self.y[i].0[l] + self.p.body_height.0[l]), self.t1[i].0[l]));
                let c = crate::model::state::clearance(self.p.l1.0[l], legs);
                self.min_clear[l] = self.min_clear[l].min(c);
                if c < 0.0 {
                    self.stopped[l] = Some((n - 1, Status::Fallen));
                }
            }
        }
    }

    /// The index sums of lane l (after the run).
    pub fn sums(&self, l: usize) -> IndexSums {
        // the kernel sums the Δt-weighted slots (those below A_ERR) without their Δt
        let slot = |n: usize| {
            if n < A_ERR {
                self.sums[n][l] * self.dt
            } else {
                self.sums[n][l]
            }
        };
        IndexSums::from_slots(&std::array::from_fn(slot), self.tau_peak.0[l])
    }

    /// The interior and edge peaks of lane l (after the run).
    pub fn peaks(&self, l: usize) -> EdgePeaks {
        EdgePeaks {
            inner: self.tau_inner.0[l],
            edge: self.tau_edge.0[l],
        }
    }

    /// Whether lane l's step k lies in an edge zone (`Windows::peak_zone`).
    fn at_edge(&self, k: u64, l: usize) -> bool {
        crate::model::params::at_edge(k, self.warmup[l], self.total[l], self.edge[l])
    }

    fn flush(&mut self) {
        for (s, p) in self.sums.iter_mut().zip(self.part.iter_mut()) {
            for l in 0..W {
                s[l] += p.0[l];
            }
            *p = Lanes::ZERO;
        }
    }

    /// Runs steps [k0, k1) (k1 − k0 ≤ CHUNK), flushing the partial
    /// sums at the end. Returns the instance-steps done by live lanes.
    ///
    /// The lanes step on their own, each at its step `at[l]`: a lane whose
    /// step is cut at an event takes the rest of it in the next pass while
    /// the others take their next step (a lane's arithmetic does not depend
    /// on the others'), so that a pass idles only the lanes that have
    /// reached k1 (or stopped).
    #[inline(always)]
    pub(crate) fn run_chunk<const F: u8>(&mut self, k0: u64, k1: u64) -> u64 {
        let mut done = 0;
        for l in 0..W {
            let end = self.total[l].min(k1);
            if self.stopped[l].is_none() && end > k0 {
                done += end - k0;
            }
        }
        let mut at = [k0; W];
        let mut part = Part::first(self.dt);
        let mut bad = M::FALSE;
        loop {
            let todo = M::from_fn(|l| at[l] < k1 && self.due(at[l], l));
            if !todo.any() {
                break;
            }
            let live = M::from_fn(|l| self.live_at(at[l], l));
            // steps outside every lane's window and edge zones skip the
            // index work
            let ev = todo & M::from_fn(|l| at[l] >= self.warmup[l] && at[l] < self.total[l]);
            let zones = Zones {
                ev,
                edge: todo & M::from_fn(|l| at[l] < self.total[l] && self.at_edge(at[l], l)),
            };
            part.active = todo;
            part.detect = todo & live & M::from_fn(|l| part.n[l] < MAX_PARTS);
            let out = match ((ev | zones.edge).any(), self.p.tripod) {
                (true, true) => self.step::<F, true, true>(&at, zones, &part),
                (true, false) => self.step::<F, true, false>(&at, zones, &part),
                (false, true) => self.step::<F, false, true>(&at, zones, &part),
                (false, false) => self.step::<F, false, false>(&at, zones, &part),
            };
            bad = bad | (out.bad & todo);
            // statuses, first event wins: q_k (the update of step k − 1)
            // fallen, then q_{k+1} (this step's update) diverged
            let fresh = todo & M::from_fn(|l| part.n[l] == 1 && self.checked_at(at[l], l));
            if fresh.any() {
                self.check_clearance(&at, fresh, &out.clear.0);
            }
            let ended = todo & !out.cut;
            for l in 0..W {
                if ended.get(l) {
                    if bad.get(l) && self.live_at(at[l], l) {
                        self.stopped[l] = Some((at[l], Status::Diverged));
                    }
                    at[l] += 1;
                }
            }
            bad = bad & !ended;
            part = part.next(out.cut & todo, ended, &out.theta, self.dt);
        }
        self.flush();
        done
    }

    /// Whether every lane has finished (its final state checked) or
    /// stopped by step k.
    pub fn finished(&self, k: u64) -> bool {
        !self.checked(k).any() && !self.live(k).any()
    }

    /// Leg i's state, loaded into lanes.
    #[inline(always)]
    fn leg<const F: u8>(&self, i: usize) -> LegLanes<F> {
        let s = |x: &Lanes| V::<F>::load(x);
        LegLanes {
            q: [s(&self.x[i]), s(&self.y[i]), s(&self.t1[i]), s(&self.t2[i])],
            v: [
                s(&self.vx[i]),
                s(&self.vy[i]),
                s(&self.w1[i]),
                s(&self.w2[i]),
            ],
        }
    }

    /// One part of step k (docs/MODEL.md §8): items 1–3 and the
    /// accelerations for every leg, the first event of the lanes whose foot
    /// may cross a level (item 6, `events`), then item 5's update over the
    /// part (cut at the event) and the indices of the lanes of `zones.ev`
    /// weighted by the part's length, the peaks those of `zones`
    /// (`finish_part`).
    #[inline(always)]
    fn step<const F: u8, const ACC: bool, const TRIPOD: bool>(
        &mut self,
        at: &[u64; W],
        zones: Zones,
        part: &Part,
    ) -> PartOut<F> {
        let p = &self.p;
        let s = |x: &Lanes| V::<F>::load(x);
        let zero = V::<F>::splat(0.0);
        // phase of the cycle at the part's start, from each lane's integer
        // k and the steps its earlier parts took (none in a fresh step)
        let c0 = lane_phase::<F>(*at, &p.dt_over_t);
        let (c0, h) = (shifted_phase(c0, part, &p.dt_over_t), V(part.left));

        // body compliance from the hips before the update
        let (fhx, fhy) = body_forces::<F>(p, [&self.x, &self.y], [&self.vx, &self.vy]);

        let mut sums = StepSums {
            energy: zero,
            torque: zero,
            hip: zero,
            peak: zero,
        };
        let mut errs = [Lanes::ZERO; 4 * N_LEGS];
        let mut qdds = [[zero; 4]; N_LEGS];
        let mut trig = [[zero; 4]; N_LEGS];
        let mut scalar = [M::FALSE; N_LEGS];
        let mut first_cut = V::<F>::splat(1.0);
        let edge = V(part.left.map(|left| part_edge(self.dt, left)));
        let mut clear = V::<F>::splat(E::INFINITY);
        let tripod = if TRIPOD {
            [
                desired_joints(p, c0, &p.phase[0]),
                desired_joints(p, c0, &p.phase[1]),
            ]
        } else {
            [DesiredJoints::ZERO; 2]
        };

        for i in 0..N_LEGS {
            // 1. desired trajectories and IK at t_k (shared by legs of equal
            // phase in tripod blocks)
            let d = if TRIPOD {
                tripod[i % 2]
            } else {
                desired_joints(p, c0, &p.phase[i])
            };

            // 2. the leg's state, foot, contact, ground force (the lanes that
            // do not take a later part keep their contact)
            let leg = self.leg::<F>(i);
            let foot = foot_kinematics(p, &leg);
            clear = clear.min(foot.clear);
            let kept = (self.contact[i], self.anchor[i], self.nc[i]);
            let contact = ContactLanes {
                contact: &mut self.contact[i],
                anchor: &mut self.anchor[i],
                nc: &mut self.nc[i],
            };
            let fg = ground_force(p, &foot, contact);
            let a = part.active;
            self.contact[i] = (self.contact[i] & a) | (kept.0 & !a);
            a.select(s(&self.anchor[i]), s(&kept.1))
                .store(&mut self.anchor[i]);
            a.select(s(&self.nc[i]), s(&kept.2)).store(&mut self.nc[i]);

            // 3. control
            let tq = cascade(p, &d, &leg, &foot, fg);

            // 4. indices (weighted and masked in `finish_part`)
            let fh = [fhx[i], fhy[i]];
            if ACC {
                let err = &mut errs[4 * i..4 * i + 4];
                accumulate(p, &mut sums, err, zones.ev, &d, &leg, &foot, &tq, fh);
            }

            // 5. the accelerations (the update waits for the cut)
            qdds[i] = accelerations(p, &leg, &foot, &tq, fh, fg);
            if part.detect.any() {
                let near = may_cross(p, &leg, &foot, &qdds[i], h) & part.detect;
                if near.any() {
                    let (t, sc) = leg_events(p, (&leg, &foot, &qdds[i]), h, edge, near);
                    first_cut = first_cut.min(t);
                    if sc.any() {
                        scalar[i] = sc;
                        trig[i] = [foot.c1, foot.s1, foot.c12, foot.s12];
                    }
                }
            }
        }
        let (cut, theta) = self.cut(&qdds, &trig, &scalar, first_cut, part);
        let (bad, w) = self.update_part(&qdds, h, cut, &theta, part);
        if ACC {
            self.finish_part(zones.within(part.active), w, &sums, &errs);
        }
        PartOut {
            bad,
            clear,
            cut,
            theta,
        }
    }

    /// Item 5 of a part: the semi-implicit Euler update of every leg over
    /// the part, cut at `theta` in the lanes of `cut`, and the steps since
    /// touchdown moved on by the part. The lanes whose new state is not
    /// finite, and the part's length in steps.
    #[inline(always)]
    fn update_part<const F: u8>(
        &mut self,
        qdds: &[[V<F>; 4]; N_LEGS],
        h: V<F>,
        cut: M,
        theta: &[f64; W],
        part: &Part,
    ) -> (M, V<F>) {
        let s = |x: &Lanes| V::<F>::load(x);
        let h = match cut.any() {
            true => h * V(*theta),
            false => h,
        };
        let mut bad = M::FALSE;
        for i in 0..N_LEGS {
            let new = integrate(h, &self.leg::<F>(i), qdds[i]);
            let [x, y, t1, t2] = new.q;
            let [vx, vy, w1, w2] = new.v;
            let sum = ((x + y) + (t1 + t2)) + ((vx + vy) + (w1 + w2));
            bad = bad | !sum.is_finite();
            store_leg_masked!(self, i, new, part.active);
        }
        let w = h / V::splat(self.dt);
        // ground_force counted the part as one step since touchdown (a
        // whole step adds 0)
        for nc in self.nc.iter_mut() {
            part.active
                .select(s(nc) + (w - V::splat(1.0)), s(nc))
                .store(nc);
        }
        (bad, w)
    }

    /// Adds a part's sums and squared errors, weighted by its length in
    /// steps `w` (h/Δt), to the lanes of `zones.ev`, and its peak torque
    /// (to tau_p there, to the edge or interior peak by `zones.edge`).
    #[inline(always)]
    fn finish_part<const F: u8>(
        &mut self,
        zones: Zones,
        w: V<F>,
        sums: &StepSums<F>,
        errs: &[Lanes; 4 * N_LEGS],
    ) {
        let s = |x: &Lanes| V::<F>::load(x);
        let acc = zones.ev;
        for (slot, e) in [
            (A_ENERGY, sums.energy),
            (A_TORQUE, sums.torque),
            (A_HIP, sums.hip),
        ] {
            let a = &mut self.part[slot];
            acc.select(w.mul_add(e, s(a)), s(a)).store(a);
        }
        for (a, e) in self.part[A_ERR..A_ERR + 4 * N_LEGS].iter_mut().zip(errs) {
            acc.select(w.mul_add(s(e), s(a)), s(a)).store(a);
        }
        let tp = s(&self.tau_peak);
        acc.select(tp.max(sums.peak), tp).store(&mut self.tau_peak);
        let (te, ti) = (s(&self.tau_edge), s(&self.tau_inner));
        zones
            .edge
            .select(te.max(sums.peak), te)
            .store(&mut self.tau_edge);
        (acc & !zones.edge)
            .select(ti.max(sums.peak), ti)
            .store(&mut self.tau_inner);
    }
}

/// The lanes of a pass whose part counts: in the evaluation window (`ev`:
/// the sums, tau_p) and in an edge zone of it (`edge`: the edge peak; the
/// rest of `ev` the interior peak), docs/MODEL.md §11.
#[derive(Clone, Copy)]
struct Zones {
    ev: M,
    edge: M,
}

impl Zones {
    /// The zones restricted to `lanes`.
    fn within(self, lanes: M) -> Zones {
        Zones {
            ev: self.ev & lanes,
            edge: self.edge & lanes,
        }
    }
}

#[cfg(test)]
#[path = "kernel_tests.rs"]
mod tests;
