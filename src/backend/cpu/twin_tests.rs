//! Twin tests of the named leg steps (`leg.rs`) against the model's f64
//! functions of the same names (docs/ARCHITECTURE.md, "One leg step, three
//! engines"): each step on portable lanes, eight instances of different
//! parameters, on random states, compared with the model on the same inputs.
//! The error measure is |got − want| / max(1, |want|) (absolute for small
//! values, relative for large ones).

use nalgebra::{Vector2, Vector4};

use super::block_params::BlockParams;
use super::lanes::{Lanes, M, PORTABLE, V, W};
use super::leg::{
    accelerations, accumulate, body_forces, cascade, desired_joints, foot_kinematics, ground_force,
    integrate, ContactLanes, DesiredJoints, Foot, LegLanes, StepSums,
};
use crate::backend::twin_check::Worst;
use crate::model::dynamics::LegInertia;
use crate::model::gait::{foot_relative, hip_offset, Desired};
use crate::model::indices::{IndexSums, LegSample};
use crate::model::params::{Params, Profile};
use crate::model::N_LEGS;

/// Polynomial trigonometry and reformulated IK against std and the model's
/// two-atan2 form.
const DESIRED_JOINTS_TOL: f64 = 1e-12;
/// The model forms the edges' extensions from absolute hips (x_H ~ 1 m,
/// K_bx = 1e5 N/m: ~1e5·2e-16 N on forces that may be ~1 N).
const BODY_FORCES_TOL: f64 = 1e-10;
const FOOT_KINEMATICS_TOL: f64 = 1e-14;
/// The anchor kept in the moving frame (x_F − x_A = x_F,rel − x_A,rel +
/// V_F·Δt·n) against the model's absolute anchor.
const GROUND_FORCE_TOL: f64 = 1e-11;
const CASCADE_TOL: f64 = 1e-12;
const ACCUMULATE_TOL: f64 = 1e-14;
/// The Schur-complement solve with precomputed constants against
/// nalgebra's Cholesky.
const ACCELERATIONS_TOL: f64 = 1e-12;
const INTEGRATE_TOL: f64 = 1e-15;

type P = V<0>;

/// Eight instances of different geometry, gait and gains.
fn params() -> Vec<Params> {
    (0..W)
        .map(|l| {
            let f = l as f64;
            Params {
                l1: 0.5 + 0.01 * f,
                l2: 0.5 - 0.005 * f,
                m1: 1.0 + 0.1 * f,
                m2: 1.0 + 0.07 * f,
                body_mass: 60.0 + 3.0 * f,
                duty_factor: [0.5, 0.55, 0.6, 0.75][l % 4],
                velocity: 0.8 + 0.05 * f,
                foot_clearance: 0.05 + 0.01 * f,
                foot_offset: 0.02 * (f - 3.0),
                profile: if l % 2 == 0 {
                    Profile::Cycloid
                } else {
                    Profile::Sinusoid
                },
                kp: 1500.0 + 100.0 * f,
                kd: 40.0 + 2.0 * f,
                kf_high: 0.9,
                kf_low: 0.5 + 0.05 * f,
                ..Params::default()
            }
        })
        .collect()
}

fn block(ps: &[Params], dt: f64) -> BlockParams {
    let refs: Vec<&Params> = ps.iter().collect();
    BlockParams::new(&refs, dt)
}

/// A xorshift stream of uniform numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    /// One value per lane, uniform in [lo, hi).
    fn lanes(&mut self, lo: f64, hi: f64) -> P {
        V(std::array::from_fn(|_| self.range(lo, hi)))
    }
}

/// A random leg state in the moving frame, near the walking posture.
fn random_leg(rng: &mut Rng) -> LegLanes<0> {
    LegLanes {
        q: [
            rng.lanes(-0.05, 0.05),
            rng.lanes(-0.1, 0.1),
            rng.lanes(-0.8, 0.8),
            rng.lanes(-2.2, -0.2),
        ],
        v: [
            rng.lanes(-0.5, 0.5),
            rng.lanes(-0.5, 0.5),
            rng.lanes(-6.0, 6.0),
            rng.lanes(-6.0, 6.0),
        ],
    }
}

/// Lane l of a leg as the model's absolute q, q̇ (hip x relative to the
/// nominal hip, which the model's functions do not depend on).
fn model_leg(p: &Params, leg: &LegLanes<0>, l: usize) -> (Vector4<f64>, Vector4<f64>) {
    let [x, y, t1, t2] = leg.q.map(|v| v.0[l]);
    let [vx, vy, w1, w2] = leg.v.map(|v| v.0[l]);
    (
        Vector4::new(x, y + p.body_height, t1, t2),
        Vector4::new(vx + p.velocity, vy, w1, w2),
    )
}

/// What the trials of a step share: eight instances, their block at step
/// dt, and a seeded random stream.
struct Twin<'a> {
    ps: &'a [Params],
    bp: &'a BlockParams,
    dt: f64,
    rng: Rng,
}

/// One trial of a step: inputs drawn from the stream, the step run on the
/// lanes, each lane compared with the model.
type Trial = fn(&mut Twin, usize, &mut Worst);

/// Runs `trials` trials of step `name` at step `dt` from stream `seed`,
/// failing if its worst error is over `tol`.
fn check_twin(name: &str, tol: f64, dt: f64, seed: u64, trials: usize, trial: Trial) {
    let ps = params();
    let bp = block(&ps, dt);
    let mut t = Twin {
        ps: &ps,
        bp: &bp,
        dt,
        rng: Rng(seed),
    };
    let mut w = Worst::new(name, tol);
    for n in 0..trials {
        trial(&mut t, n, &mut w);
    }
    w.finish();
}

/// The twin tests, one line a step: test, trial, step name, tolerance,
/// dt, seed, trials.
macro_rules! twin_tests {
    ($($test:ident: $trial:ident, $step:literal, $tol:expr, $dt:expr, $seed:expr, $trials:expr;)*) => {$(
        #[test]
        fn $test() {
            check_twin($step, $tol, $dt, $seed, $trials, $trial);
        }
    )*};
}

twin_tests! {
    desired_joints_should_match_reference: desired_joints_trial, "desired_joints", DESIRED_JOINTS_TOL, 1e-5, 0, 4000;
    body_forces_should_match_reference: body_forces_trial, "body_forces", BODY_FORCES_TOL, 1e-5, 0x1234_5678_9abc_def1, 200;
    foot_kinematics_should_match_reference: foot_kinematics_trial, "foot_kinematics", FOOT_KINEMATICS_TOL, 1e-5, 0x2545_f491_4f6c_dd1d, 500;
    ground_force_should_match_reference: ground_force_trial, "ground_force", GROUND_FORCE_TOL, 1e-4, 0x9e37_79b9_7f4a_7c15, 2000;
    cascade_should_match_reference: cascade_trial, "cascade", CASCADE_TOL, 1e-5, 0x0bad_cafe_1234_5678, 1000;
    accumulate_should_match_reference: accumulate_trial, "accumulate", ACCUMULATE_TOL, 1e-4, 0x5151_7e7e_a5a5_3c3c, 500;
    accelerations_should_match_reference: accelerations_trial, "accelerations", ACCELERATIONS_TOL, 1e-5, 0x7777_1111_3333_9999, 1000;
    integrate_should_match_reference: integrate_trial, "integrate", INTEGRATE_TOL, 1e-5, 0x0123_4567_89ab_cdef, 1000;
}

/// One trial of `desired_joints`.
fn desired_joints_trial(t: &mut Twin, n: usize, w: &mut Worst) {
    let zero_phase = Lanes::ZERO;
    let s = n as f64 / 4000.0;
    let d = desired_joints::<PORTABLE>(t.bp, V::splat(s), &zero_phase);
    for (l, p) in t.ps.iter().enumerate() {
        let hip = Desired {
            pos: Vector2::zeros(),
            vel: Vector2::zeros(),
        };
        let foot = foot_relative(p, s);
        let (th, thd) = crate::model::state::desired_joints(p, &hip, &foot);
        let got = [d.th1, d.th2, d.w1, d.w2, d.rx, d.ry].map(|v| v.0[l]);
        let want = [th.x, th.y, thd.x, thd.y, foot.pos.x, foot.pos.y];
        for c in 0..6 {
            w.add(got[c], want[c], || format!("s = {s}, lane {l}, output {c}"));
        }
    }
}

/// One trial of `body_forces`.
fn body_forces_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let pos: [[Lanes; N_LEGS]; 2] =
        std::array::from_fn(|_| std::array::from_fn(|_| Lanes(t.rng.lanes(-0.02, 0.02).0)));
    let vel: [[Lanes; N_LEGS]; 2] =
        std::array::from_fn(|_| std::array::from_fn(|_| Lanes(t.rng.lanes(-0.3, 0.3).0)));
    let (fx, fy) = body_forces::<PORTABLE>(t.bp, [&pos[0], &pos[1]], [&vel[0], &vel[1]]);
    for (l, p) in t.ps.iter().enumerate() {
        let hp = std::array::from_fn(|i| {
            Vector2::new(
                pos[0][i].0[l] + hip_offset(p, i),
                pos[1][i].0[l] + p.body_height,
            )
        });
        let hv = std::array::from_fn(|i| Vector2::new(vel[0][i].0[l] + p.velocity, vel[1][i].0[l]));
        let want = crate::model::forces::body_forces(p, &hp, &hv);
        for i in 0..N_LEGS {
            let at = || format!("trial {trial}, lane {l}, hip {i}");
            w.add(fx[i].0[l], want[i].x, at);
            w.add(fy[i].0[l], want[i].y, at);
        }
    }
}

/// One trial of `foot_kinematics`.
fn foot_kinematics_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let leg = random_leg(&mut t.rng);
    let ft = foot_kinematics::<PORTABLE>(t.bp, &leg);
    for (l, p) in t.ps.iter().enumerate() {
        let (q, qd) = model_leg(p, &leg, l);
        let fk = crate::model::kinematics::foot_kinematics(p.l1, p.l2, &q, &qd);
        let clear = crate::model::state::clearance(p.l1, [(q[1], q[2])]);
        let got = [
            ft.fx, ft.fy, ft.vfx, ft.vfy, ft.j13, ft.j14, ft.j23, ft.j24, ft.s2, ft.c2, ft.clear,
        ]
        .map(|v| v.0[l]);
        let jf = fk.jacobian;
        let want = [
            fk.pos.x,
            fk.pos.y,
            fk.vel.x,
            fk.vel.y,
            jf[(0, 2)],
            jf[(0, 3)],
            jf[(1, 2)],
            jf[(1, 3)],
            q[3].sin(),
            q[3].cos(),
            clear,
        ];
        for c in 0..got.len() {
            w.add(got[c], want[c], || {
                format!("trial {trial}, lane {l}, output {c}")
            });
        }
    }
}

/// A foot with only the position and velocity set (what `ground_force`
/// reads).
fn foot_at(fx: P, fy: P, vfx: P, vfy: P) -> Foot<0> {
    let z = P::splat(0.0);
    Foot {
        s1: z,
        c1: z,
        s12: z,
        c12: z,
        s2: z,
        c2: z,
        j13: z,
        j14: z,
        j23: z,
        j24: z,
        fx,
        fy,
        vfx,
        vfy,
        clear: z,
    }
}

/// One trial of `ground_force`.
fn ground_force_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let ft = foot_at(
        t.rng.lanes(-0.3, 0.3),
        t.rng.lanes(-2e-3, 1e-3),
        t.rng.lanes(-0.5, 0.5),
        t.rng.lanes(-0.5, 0.5),
    );
    let before = M::from_fn(|l| !(trial + l).is_multiple_of(3));
    let mut contact = before;
    let mut anchor = Lanes(t.rng.lanes(-0.3, 0.3).0);
    let mut nc = Lanes(std::array::from_fn(|_| (t.rng.next() * 5000.0).floor()));
    let (anchor0, nc0) = (anchor, nc);
    let c = ContactLanes {
        contact: &mut contact,
        anchor: &mut anchor,
        nc: &mut nc,
    };
    let [gx, gy] = ground_force::<PORTABLE>(t.bp, &ft, c);
    for (l, p) in t.ps.iter().enumerate() {
        let mut mc = crate::model::forces::Contact {
            in_contact: before.get(l),
            anchor_x: anchor0.0[l] - p.velocity * t.dt * nc0.0[l],
        };
        let pf = Vector2::new(ft.fx.0[l], ft.fy.0[l]);
        let vf = Vector2::new(ft.vfx.0[l], ft.vfy.0[l]);
        let want = crate::model::forces::ground_force(p, &mut mc, pf, vf);
        let at = || format!("trial {trial}, lane {l}");
        w.add(gx.0[l], want.x, at);
        w.add(gy.0[l], want.y, at);
        assert_eq!(
            contact.get(l),
            mc.in_contact,
            "ground_force: contact, {}",
            at()
        );
        if mc.in_contact && !before.get(l) {
            assert_eq!(anchor.0[l], pf.x, "ground_force: new anchor, {}", at());
            assert_eq!(
                nc.0[l],
                1.0,
                "ground_force: steps since touchdown, {}",
                at()
            );
        }
    }
}

/// One trial of `cascade`.
fn cascade_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let leg = random_leg(&mut t.rng);
    let ft = foot_kinematics::<PORTABLE>(t.bp, &leg);
    let d = DesiredJoints {
        th1: leg.q[2] + t.rng.lanes(-0.1, 0.1),
        th2: leg.q[3] + t.rng.lanes(-0.1, 0.1),
        w1: t.rng.lanes(-6.0, 6.0),
        w2: t.rng.lanes(-6.0, 6.0),
        ..DesiredJoints::ZERO
    };
    let fg = [t.rng.lanes(-300.0, 300.0), t.rng.lanes(0.0, 900.0)];
    let tq = cascade::<PORTABLE>(t.bp, &d, &leg, &ft, fg);
    for (l, p) in t.ps.iter().enumerate() {
        let (q, qd) = model_leg(p, &leg, l);
        let jf = crate::model::kinematics::foot_jacobian(p.l1, p.l2, &q);
        let want = crate::model::control::cascade(
            p,
            Vector2::new(d.th1.0[l], d.th2.0[l]),
            Vector2::new(d.w1.0[l], d.w2.0[l]),
            Vector2::new(q[2], q[3]),
            Vector2::new(qd[2], qd[3]),
            &jf,
            Vector2::new(fg[0].0[l], fg[1].0[l]),
            ft.fy.0[l],
        );
        for j in 0..2 {
            let at = || format!("trial {trial}, lane {l}, joint {j}");
            w.add(tq.demanded[j].0[l], want.demanded[j], at);
            w.add(tq.applied[j].0[l], want.applied[j], at);
        }
    }
}

/// One trial of `accumulate`.
fn accumulate_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let leg = random_leg(&mut t.rng);
    let ft = foot_kinematics::<PORTABLE>(t.bp, &leg);
    let d = DesiredJoints {
        rx: ft.fx + t.rng.lanes(-0.01, 0.01),
        ry: ft.fy - V::load(&t.bp.body_height) + t.rng.lanes(-0.01, 0.01),
        ..DesiredJoints::ZERO
    };
    let fg = [t.rng.lanes(-300.0, 300.0), t.rng.lanes(0.0, 900.0)];
    let tq = cascade::<PORTABLE>(t.bp, &d, &leg, &ft, fg);
    let fh = [t.rng.lanes(-500.0, 500.0), t.rng.lanes(-500.0, 500.0)];
    let z = P::splat(0.0);
    let mut sums = StepSums {
        energy: z,
        torque: z,
        hip: z,
        peak: z,
    };
    let mut err = [Lanes::ZERO; 4];
    let ev = M::from_fn(|_| true);
    accumulate::<PORTABLE>(t.bp, &mut sums, &mut err, ev, &d, &leg, &ft, &tq, fh);
    for (l, p) in t.ps.iter().enumerate() {
        let (q, _) = model_leg(p, &leg, l);
        let hb = p.body_height;
        let (fx, fy) = (ft.fx.0[l], ft.fy.0[l]);
        let sample = LegSample {
            applied: tq.applied.map(|v| v.0[l]),
            demanded: tq.demanded.map(|v| v.0[l]),
            theta_dot: [leg.v[2].0[l], leg.v[3].0[l]],
            f_body: fh.map(|v| v.0[l]),
            errors: [
                0.0 - leg.q[0].0[l],
                hb - q[1],
                d.rx.0[l] - fx,
                (d.ry.0[l] + hb) - fy,
            ],
        };
        let mut want = IndexSums::default();
        crate::model::indices::accumulate(&mut want, 0, &sample, t.dt);
        let at = || format!("trial {trial}, lane {l}");
        w.add(sums.energy.0[l] * t.dt, want.energy, at);
        w.add(sums.torque.0[l] * t.dt, want.torque_sq, at);
        w.add(sums.hip.0[l] * t.dt, want.hip_force_sq, at);
        w.add(sums.peak.0[l], want.tau_peak, at);
        for (c, e) in err.iter().enumerate().take(4) {
            w.add(e.0[l], want.err_sq[0][c], at);
        }
    }
}

/// One trial of `accelerations`.
fn accelerations_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let leg = random_leg(&mut t.rng);
    let ft = foot_kinematics::<PORTABLE>(t.bp, &leg);
    let d = DesiredJoints {
        th1: leg.q[2] + t.rng.lanes(-0.1, 0.1),
        th2: leg.q[3] + t.rng.lanes(-0.1, 0.1),
        ..DesiredJoints::ZERO
    };
    let fg = [t.rng.lanes(-300.0, 300.0), t.rng.lanes(0.0, 900.0)];
    let fh = [t.rng.lanes(-500.0, 500.0), t.rng.lanes(-500.0, 500.0)];
    let tq = cascade::<PORTABLE>(t.bp, &d, &leg, &ft, fg);
    let qdd = accelerations::<PORTABLE>(t.bp, &leg, &ft, &tq, fh, fg);
    for (l, p) in t.ps.iter().enumerate() {
        let (q, qd) = model_leg(p, &leg, l);
        let want = crate::model::dynamics::accelerations(
            &LegInertia::new(p),
            &q,
            &qd,
            Vector2::new(tq.applied[0].0[l], tq.applied[1].0[l]),
            Vector2::new(fh[0].0[l], fh[1].0[l]),
            Vector2::new(fg[0].0[l], fg[1].0[l]),
        );
        // relative to the largest component (q̈ mixes scales)
        let scale = want.amax().max(1.0);
        for c in 0..4 {
            w.add(qdd[c].0[l] / scale, want[c] / scale, || {
                format!("trial {trial}, lane {l}, component {c}")
            });
        }
    }
}

/// One trial of `integrate`.
fn integrate_trial(t: &mut Twin, trial: usize, w: &mut Worst) {
    let dt = t.rng.range(1e-6, 1e-3);
    let leg = random_leg(&mut t.rng);
    let qdd = [(); 4].map(|_| t.rng.lanes(-500.0, 500.0));
    let new = integrate::<PORTABLE>(P::splat(dt), &leg, qdd);
    for l in 0..W {
        let mut q = Vector4::from(leg.q.map(|v| v.0[l]));
        let mut qd = Vector4::from(leg.v.map(|v| v.0[l]));
        let a = Vector4::from(qdd.map(|v| v.0[l]));
        crate::model::dynamics::integrate(&mut q, &mut qd, &a, dt);
        for c in 0..4 {
            let at = || format!("trial {trial}, lane {l}, coordinate {c}");
            w.add(new.q[c].0[l], q[c], at);
            w.add(new.v[c].0[l], qd[c], at);
        }
    }
}

#[path = "twin_tests_events.rs"]
mod events;
