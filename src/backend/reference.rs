//! The f64 reference: docs/MODEL.md implemented step by step, one instance at a
//! time, with nalgebra. Slow and clear; every other backend is checked
//! against it.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{Vector2, Vector4};

use crate::backend::batch::{Backend, Batch, InstanceResult};
use crate::error::SimError;
use crate::model::control::{cascade, Torques};
use crate::model::dynamics::{accelerations, integrate, LegInertia};
use crate::model::events::{part_edge, LegPath, Levels, MAX_PARTS};
use crate::model::forces::{body_forces, ground_force};
use crate::model::gait::{desired_foot, desired_hip, Desired};
use crate::model::indices::{EdgePeaks, IndexSums, LegSample};
use crate::model::kinematics::foot_kinematics;
use crate::model::params::{Params, SimSettings};
use crate::model::params::{PeakZone, Windows};
use crate::model::state::{clearance, desired_joints, initial_state, LegState};
use crate::model::N_LEGS;

/// Everything computed for one leg in one step, before the update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegRecord {
    pub(crate) hip_d: Desired,
    pub(crate) foot_d: Desired,
    pub(crate) theta_d: Vector2<f64>,
    pub(crate) theta_d_dot: Vector2<f64>,
    /// The actual hip position p_H = (x_H, y_H), m, from q_k.
    pub hip: Vector2<f64>,
    /// The actual foot position p_F, m, from q_k.
    pub foot: Vector2<f64>,
    pub(crate) foot_vel: Vector2<f64>,
    pub(crate) theta: Vector2<f64>,
    pub(crate) theta_dot: Vector2<f64>,
    /// The demanded τ_C and applied τ_m joint torques, N·m.
    pub torques: Torques,
    /// The ground force F_RF on the foot, N (zero out of contact).
    pub f_ground: Vector2<f64>,
    pub(crate) f_body: Vector2<f64>,
    /// Whether the foot is in contact with the ground (y_F < 0) at this step.
    pub in_contact: bool,
}

/// One step's record: t_k and the six legs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// The step's index k.
    pub k: u64,
    /// Its time t_k = k·Δt, s.
    pub t: f64,
    /// What was computed for each leg, legs 0…5.
    pub legs: [LegRecord; N_LEGS],
}

/// One instance simulated by the reference.
#[derive(Clone, Debug)]
pub struct ReferenceSim {
    /// The instance's parameters.
    pub p: Params,
    /// The leg's constant inertial parameters, computed once from `p`.
    pub inertia: LegInertia,
    /// The integration step Δt, s.
    pub dt: f64,
    /// The state of each leg (q, q̇ and its contact), legs 0…5.
    pub legs: [LegState; N_LEGS],
    /// The index of the next step.
    pub k: u64,
    /// Evaluate the desired trajectories at t = 0 at every step (standing).
    pub(crate) frozen_trajectory: bool,
}

impl ReferenceSim {
    /// The initial state of docs/MODEL.md §8: hips at their desired
    /// positions and velocities, joints from the IK at t = 0, no contact.
    pub fn new(p: &Params, dt: f64) -> Self {
        let legs = initial_state(p);
        ReferenceSim {
            p: p.clone(),
            inertia: LegInertia::new(p),
            dt,
            legs,
            k: 0,
            frozen_trajectory: false,
        }
    }

    /// Desired trajectories are those of t = 0 at every step.
    pub fn with_frozen_trajectory(mut self) -> Self {
        self.frozen_trajectory = true;
        self
    }

    /// Whether every component of the state (q, q̇) is finite.
    pub fn is_sane(&self) -> bool {
        self.legs
            .iter()
            .all(|l| l.q.iter().chain(l.qd.iter()).all(|v| v.is_finite()))
    }

    /// The lowest hip or knee height of the current state (m).
    pub fn clearance(&self) -> f64 {
        clearance(self.p.l1, self.legs.iter().map(|l| (l.q[1], l.q[2])))
    }

    /// Performs step k (docs/MODEL.md §8, items 1–3, 5 and 6: split at
    /// its events) and returns the quantities of its start, t_k (those of
    /// its first part).
    pub fn step(&mut self) -> StepRecord {
        let mut first = None;
        self.step_with(|rec, _| {
            first.get_or_insert(*rec);
        });
        first.expect("a step has a first part")
    }

    /// Performs step k located at its events (docs/MODEL.md §8 item 6,
    /// `model::events`), calling `part` with the record of each part and its
    /// duration in seconds, the first part first (its record is that of
    /// t_k). The parts' durations add up to Δt.
    pub fn step_with(&mut self, mut part: impl FnMut(&StepRecord, f64)) {
        let dt = self.dt;
        let (mut t, mut left) = (self.k as f64 * dt, dt);
        for n in 1..=MAX_PARTS {
            let (rec, qdd) = self.prepare(t);
            let theta = match n < MAX_PARTS {
                true => self.first_event(&qdd, left),
                false => None,
            };
            let h = theta.map_or(left, |theta| theta * left);
            part(&rec, h);
            self.update(&qdd, h);
            if theta.is_none() {
                break;
            }
            t += h;
            left -= h;
        }
        self.k += 1;
    }

    /// Step k as one update, without event location (the step of the
    /// model before docs/MODEL.md §8 item 6; `examples/event_location.rs`
    /// compares the two).
    pub fn step_plain(&mut self) -> StepRecord {
        let rec = self.advance(self.k as f64 * self.dt, self.dt);
        self.k += 1;
        rec
    }

    /// The first event of an update of `h` seconds from the current state
    /// at the accelerations `qdd` (`model::events`), a fraction of `h`.
    fn first_event(&self, qdd: &[Vector4<f64>; N_LEGS], h: f64) -> Option<f64> {
        let paths: [LegPath; N_LEGS] = std::array::from_fn(|i| {
            let (q, qd, a) = (&self.legs[i].q, &self.legs[i].qd, &qdd[i]);
            LegPath {
                q: [q[1], q[2], q[3]],
                qd: [qd[1], qd[2], qd[3]],
                qdd: [a[1], a[2], a[3]],
            }
        });
        let levels = Levels {
            l1: self.p.l1,
            l2: self.p.l2,
            foot_threshold: self.p.foot_threshold,
        };
        levels.first_event(&paths, h, part_edge(self.dt, h))
    }

    /// Items 1–3 and 5 of an update of `h` seconds from the current state,
    /// the desired trajectories taken at time `t`; `k` is left as it is.
    /// `step_plain` is `advance(k·Δt, Δt)`.
    pub fn advance(&mut self, t: f64, h: f64) -> StepRecord {
        let (rec, qdd) = self.prepare(t);
        self.update(&qdd, h);
        rec
    }

    /// Items 1–3 and the accelerations of item 5 at the current state, the
    /// desired trajectories taken at time `t` (the contacts are updated):
    /// the record and each leg's q̈.
    fn prepare(&mut self, t: f64) -> (StepRecord, [Vector4<f64>; N_LEGS]) {
        let p = &self.p;
        let k = self.k;
        let t_traj = if self.frozen_trajectory { 0.0 } else { t };
        // 2. body compliance from the hip states
        let hip_pos: [Vector2<f64>; N_LEGS] =
            std::array::from_fn(|i| self.legs[i].q.fixed_rows::<2>(0).into());
        let hip_vel: [Vector2<f64>; N_LEGS] =
            std::array::from_fn(|i| self.legs[i].qd.fixed_rows::<2>(0).into());
        let f_body = body_forces(p, &hip_pos, &hip_vel);
        let legs: [LegRecord; N_LEGS] = std::array::from_fn(|i| {
            let leg = &mut self.legs[i];
            // 1. desired trajectories and IK at t_k
            let hip_d = desired_hip(p, i, t_traj);
            let foot_d = desired_foot(p, i, t_traj);
            let (theta_d, theta_d_dot) = desired_joints(p, &hip_d, &foot_d);
            // 2. foot position and velocity, contact, ground force
            let fk = foot_kinematics(p.l1, p.l2, &leg.q, &leg.qd);
            let (jf, foot, foot_vel) = (fk.jacobian, fk.pos, fk.vel);
            let f_ground = ground_force(p, &mut leg.contact, foot, foot_vel);
            // 3. control
            let theta = Vector2::new(leg.q[2], leg.q[3]);
            let theta_dot = Vector2::new(leg.qd[2], leg.qd[3]);
            let torques = cascade(
                p,
                theta_d,
                theta_d_dot,
                theta,
                theta_dot,
                &jf,
                f_ground,
                foot.y,
            );
            LegRecord {
                hip_d,
                foot_d,
                theta_d,
                theta_d_dot,
                hip: hip_pos[i],
                foot,
                foot_vel,
                theta,
                theta_dot,
                torques,
                f_ground,
                f_body: f_body[i],
                in_contact: leg.contact.in_contact,
            }
        });
        // 5. accelerations
        let qdd = std::array::from_fn(|i| {
            let (leg, rec) = (&self.legs[i], &legs[i]);
            accelerations(
                &self.inertia,
                &leg.q,
                &leg.qd,
                rec.torques.applied,
                rec.f_body,
                rec.f_ground,
            )
        });
        (StepRecord { k, t, legs }, qdd)
    }

    /// Item 5's semi-implicit Euler update over `h` seconds at the
    /// accelerations `qdd`.
    fn update(&mut self, qdd: &[Vector4<f64>; N_LEGS], h: f64) {
        for (leg, a) in self.legs.iter_mut().zip(qdd) {
            integrate(&mut leg.q, &mut leg.qd, a, h);
        }
    }
}

/// Adds one step's contributions to the index sums (docs/MODEL.md §9), leg
/// by leg (`model::indices::accumulate`).
pub fn accumulate(sums: &mut IndexSums, rec: &StepRecord, dt: f64) {
    for (i, l) in rec.legs.iter().enumerate() {
        crate::model::indices::accumulate(sums, i, &leg_sample(l), dt);
    }
}

/// The peak |τ_C| of a step's (or part's) record, over every leg and joint.
pub fn peak_demanded(rec: &StepRecord) -> f64 {
    rec.legs
        .iter()
        .flat_map(|l| leg_sample(l).demanded)
        .fold(0.0, |m, t| m.max(t.abs()))
}

/// As `accumulate` for a part of a step (`ReferenceSim::advance`) of `h`
/// seconds: the Δt-weighted sums take `h`, and the squared errors, which
/// count once per step (docs/MODEL.md §9), take `weight` (h/Δt).
pub fn accumulate_part(sums: &mut IndexSums, rec: &StepRecord, h: f64, weight: f64) {
    for (i, l) in rec.legs.iter().enumerate() {
        let mut sample = leg_sample(l);
        let errors = std::mem::take(&mut sample.errors);
        crate::model::indices::accumulate(sums, i, &sample, h);
        for (sq, e) in sums.err_sq[i].iter_mut().zip(errors) {
            *sq += weight * e * e;
        }
    }
}

/// What leg record `l` contributes to the index sums.
fn leg_sample(l: &LegRecord) -> LegSample {
    LegSample {
        applied: l.torques.applied.into(),
        demanded: l.torques.demanded.into(),
        theta_dot: l.theta_dot.into(),
        f_body: l.f_body.into(),
        errors: [
            l.hip_d.pos.x - l.hip.x,
            l.hip_d.pos.y - l.hip.y,
            l.foot_d.pos.x - l.foot.x,
            l.foot_d.pos.y - l.foot.y,
        ],
    }
}

/// Steps between two looks at a stop flag (about a millisecond of the
/// reference's work).
pub const STOP_EVERY: u64 = 512;

/// Simulates one instance with the reference, calling `observe` with every
/// step's record (that of its start t_k, for traces).
pub fn simulate_observed(
    p: &Params,
    sim: &SimSettings,
    observe: impl FnMut(&StepRecord),
) -> InstanceResult {
    match simulate_until(p, sim, None, observe) {
        Ok(r) => r,
        // no stop flag: nothing stops it
        Err(_) => unreachable!("a simulation without a stop flag stopped"),
    }
}

/// As `simulate_observed`, looking at `stop` every `STOP_EVERY` steps: once
/// it is set the simulation ends with `SimError::Stopped` (within about a
/// millisecond).
pub fn simulate_until(
    p: &Params,
    sim: &SimSettings,
    stop: Option<&AtomicBool>,
    mut observe: impl FnMut(&StepRecord),
) -> Result<InstanceResult, SimError> {
    let w = Windows::new(p, sim);
    let mut s = ReferenceSim::new(p, sim.dt);
    let mut sums = IndexSums::default();
    let mut min_clearance = f64::NAN;
    let mut peaks = EdgePeaks::default();
    for k in 0..w.total() {
        if k % STOP_EVERY == 0 && stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Err(SimError::Stopped);
        }
        let eval = w.in_eval(k);
        let zone = w.peak_zone(k);
        let mut first = true;
        s.step_with(|rec, h| {
            if std::mem::take(&mut first) {
                observe(rec);
            }
            if eval {
                accumulate_part(&mut sums, rec, h, h / sim.dt);
            }
            if zone != PeakZone::Outside {
                peaks.add(zone, peak_demanded(rec));
            }
        });
        // status after the update, first event wins (docs/MODEL.md §9)
        let at = (k + 1) as f64 * sim.dt;
        if !s.is_sane() {
            return Ok(InstanceResult::diverged(at, min_clearance));
        }
        let c = s.clearance();
        min_clearance = min_clearance.min(c);
        if c < 0.0 {
            return Ok(InstanceResult::fallen(at, min_clearance));
        }
    }
    Ok(InstanceResult::finished(
        sums.finish(p, sim, w.eval),
        min_clearance,
        w.total() as f64 * sim.dt,
    )
    .with_peaks(peaks))
}

/// Simulates one instance with the reference.
pub fn simulate(p: &Params, sim: &SimSettings) -> InstanceResult {
    simulate_observed(p, sim, |_| {})
}

/// The reference as a backend: instances in parallel (rayon), each one
/// stepped exactly as above. A run's stop flag (`RunContext::stop`) ends it
/// with `SimError::Stopped` within about a millisecond of the flag's being
/// set, inside an instance too.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReferenceBackend;

/// About half a second of the reference's work, in instance-steps
/// (`ChunkHint::brisk_steps`).
const BRISK_STEPS: u64 = 200_000;

impl ReferenceBackend {
    /// The reference.
    pub fn new() -> Self {
        ReferenceBackend
    }
}

impl Backend for ReferenceBackend {
    fn kind(&self) -> Option<crate::backend::batch::BackendKind> {
        Some(crate::backend::batch::BackendKind::Reference)
    }

    fn describe(&self) -> String {
        "reference (f64, nalgebra)".to_string()
    }

    fn identity(&self) -> String {
        self.describe()
    }

    fn chunk_hint(&self) -> crate::backend::batch::ChunkHint {
        crate::backend::batch::ChunkHint {
            resident: None,
            brisk_steps: Some(BRISK_STEPS),
        }
    }

    fn run_in(
        &self,
        batch: &Batch,
        ctx: crate::backend::batch::RunContext,
    ) -> Result<Vec<InstanceResult>, SimError> {
        use rayon::prelude::*;
        batch
            .instances
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let r = simulate_until(p, &batch.sim, ctx.stop, |_| {})?;
                (ctx.progress)(batch.windows(i).total());
                Ok(r)
            })
            .collect()
    }
}
