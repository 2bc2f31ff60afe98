//! Analytic properties of the f64 reference model and the trends of
//! docs/MODEL.md §14.

use hexsweep::backend::batch::Status;
use hexsweep::backend::reference::{simulate, ReferenceSim};
use hexsweep::model::dynamics::{
    coriolis, kinetic_energy, mass_matrix, potential_energy, LegInertia,
};
use hexsweep::model::forces::body_spring_energy;
use hexsweep::model::kinematics::{foot_from_hip, inverse_kinematics};
use hexsweep::model::params::{Params, Profile, SimSettings};
use hexsweep::model::N_LEGS;
use hexsweep::Indices;
use nalgebra::{Matrix4, Vector2, Vector4};
use rand::{Rng, SeedableRng};

fn rng(seed: u64) -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(seed)
}

#[test]
fn ik_round_trip_returns_the_target_with_a_forward_knee() {
    let mut r = rng(1);
    let mut n = 0;
    while n < 20_000 {
        let (l1, l2): (f64, f64) = (r.random_range(0.2..1.0), r.random_range(0.2..1.0));
        let target = Vector2::new(r.random_range(-2.0..2.0), r.random_range(-2.0..0.5));
        let d = target.norm();
        // strictly reachable, away from the singular full extension / fold
        if d > 0.999 * (l1 + l2) || d < 1.001 * (l1 - l2).abs() + 1e-3 {
            continue;
        }
        let (th1, th2) = inverse_kinematics(l1, l2, target).expect("reachable");
        let back = foot_from_hip(l1, l2, th1, th2);
        assert!(
            (back - target).norm() < 1e-12,
            "target {target:?}: back {back:?}"
        );
        assert!(th2 < 0.0, "forward knee means θ2 < 0, got {th2}");
        n += 1;
    }
    assert!(inverse_kinematics(0.5, 0.5, Vector2::new(0.0, -1.01)).is_none());
}

fn random_q(r: &mut impl Rng) -> Vector4<f64> {
    Vector4::new(
        r.random_range(-3.0..3.0),
        r.random_range(0.0..2.0),
        r.random_range(-3.2..3.2),
        r.random_range(-3.2..3.2),
    )
}

fn random_inertia(r: &mut impl Rng) -> LegInertia {
    LegInertia::new(&Params {
        l1: r.random_range(0.2..1.0),
        l2: r.random_range(0.2..1.0),
        m1: r.random_range(0.1..5.0),
        m2: r.random_range(0.1..5.0),
        body_mass: r.random_range(10.0..200.0),
        ..Params::default()
    })
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut r = rng(2);
    for _ in 0..10_000 {
        let l = random_inertia(&mut r);
        let h = mass_matrix(&l, &random_q(&mut r));
        assert_eq!(h, h.transpose());
        let eig = h.symmetric_eigenvalues();
        assert!(
            eig.min() > 0.0,
            "H not positive definite: eigenvalues {eig:?}"
        );
    }
}

/// c(q, q̇) from the Christoffel symbols of H, with ∂H/∂q by central
/// differences: c_i = Σ_jk ½(∂H_ij/∂q_k + ∂H_ik/∂q_j − ∂H_jk/∂q_i)·q̇_j·q̇_k.
fn coriolis_from_christoffel(l: &LegInertia, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vector4<f64> {
    let h = 1e-6;
    let dh: Vec<Matrix4<f64>> = (0..4)
        .map(|k| {
            let mut qp = *q;
            let mut qm = *q;
            qp[k] += h;
            qm[k] -= h;
            (mass_matrix(l, &qp) - mass_matrix(l, &qm)) / (2.0 * h)
        })
        .collect();
    Vector4::from_fn(|i, _| {
        let mut c = 0.0;
        for j in 0..4 {
            for k in 0..4 {
                c += 0.5 * (dh[k][(i, j)] + dh[j][(i, k)] - dh[i][(j, k)]) * qd[j] * qd[k];
            }
        }
        c
    })
}

#[test]
fn coriolis_matches_the_christoffel_symbols_of_h() {
    let mut r = rng(3);
    for _ in 0..2_000 {
        let l = random_inertia(&mut r);
        let q = random_q(&mut r);
        let qd = Vector4::from_fn(|_, _| r.random_range(-5.0..5.0));
        let got = coriolis(&l, &q, &qd);
        let want = coriolis_from_christoffel(&l, &q, &qd);
        let scale = want.norm().max(1e-3);
        assert!(
            (got - want).norm() <= 1e-6 * scale,
            "c(q, q̇) = {got:?}, Christoffel: {want:?}"
        );
    }
}

/// The robot with ground, control and all damping off: a conservative system.
fn conservative() -> Params {
    Params {
        ground_kx: 0.0,
        ground_ky: 0.0,
        ground_bx: 0.0,
        ground_by: 0.0,
        body_bx: 0.0,
        body_by: 0.0,
        kp: 0.0,
        kd: 0.0,
        ..Params::default()
    }
}

fn total_energy(s: &ReferenceSim) -> f64 {
    let hips: [Vector2<f64>; N_LEGS] =
        std::array::from_fn(|i| Vector2::new(s.legs[i].q[0], s.legs[i].q[1]));
    let legs: f64 = s
        .legs
        .iter()
        .map(|l| kinetic_energy(&s.inertia, &l.q, &l.qd) + potential_energy(&s.inertia, &l.q))
        .sum();
    legs + body_spring_energy(&s.p, &hips)
}

/// Largest |E(t) − E(0)| over `duration` seconds of a robot falling with its
/// legs swinging freely and its body springs excited.
fn energy_drift(dt: f64, duration: f64) -> (f64, f64) {
    let p = conservative();
    let mut s = ReferenceSim::new(&p, dt);
    // excite the body springs and the joints
    s.legs[0].q[1] += 0.01;
    s.legs[4].q[0] -= 0.005;
    s.legs[2].qd[2] += 2.0;
    s.legs[3].qd[3] -= 3.0;
    let e0 = total_energy(&s);
    let mut worst: f64 = 0.0;
    for _ in 0..(duration / dt).round() as u64 {
        s.step();
        assert!(s.is_sane(), "state became non-finite");
        worst = worst.max((total_energy(&s) - e0).abs());
    }
    (worst, e0)
}

#[test]
fn energy_is_conserved_to_first_order_with_dissipation_off() {
    let (d1, e0) = energy_drift(1e-4, 0.25);
    let (d2, _) = energy_drift(5e-5, 0.25);
    let (d3, _) = energy_drift(2.5e-5, 0.25);
    println!(
        "energy drift: dt=1e-4 {d1:.3e} J, 5e-5 {d2:.3e} J, 2.5e-5 {d3:.3e} J (E0 = {e0:.3} J)"
    );
    // bounded: a small fraction of the energy that changes form (the fall
    // turns about 300 J of potential energy into kinetic energy)
    assert!(d1 < 0.5, "drift {d1} J at dt = 1e-4");
    // first order: halving dt roughly halves the drift
    for (a, b) in [(d1, d2), (d2, d3)] {
        let ratio = a / b;
        assert!(
            (1.6..2.5).contains(&ratio),
            "drift ratio {ratio} when halving dt"
        );
    }
}

#[test]
fn standing_robot_settles_at_body_height_and_carries_its_weight() {
    let p = Params::default();
    let dt = 1e-4;
    let mut s = ReferenceSim::new(&p, dt).with_frozen_trajectory();
    let settle = (2.0 / dt) as u64;
    let measure = (0.2 / dt) as u64;
    for _ in 0..settle {
        s.step();
    }
    let (mut fy, mut yh, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..measure {
        let rec = s.step();
        fy += rec.legs.iter().map(|l| l.f_ground.y).sum::<f64>();
        yh += rec.legs.iter().map(|l| l.hip.y).sum::<f64>() / 6.0;
        n += 1.0;
        assert!(
            rec.legs.iter().all(|l| l.in_contact),
            "every foot stays on the ground"
        );
    }
    let (fy, yh) = (fy / n, yh / n);
    let weight = (p.body_mass + 6.0 * (p.m1 + p.m2)) * 9.81;
    println!("standing: mean ΣF_y = {fy:.3} N (weight {weight:.3} N), mean y_H = {yh:.5} m");
    assert!(
        (fy - weight).abs() < 0.01 * weight,
        "ΣF_y {fy} vs weight {weight}"
    );
    assert!((yh - p.body_height).abs() < 0.02, "hip height {yh}");
}

fn run(p: Params) -> Indices {
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    };
    let r = simulate(&p, &sim);
    assert_eq!(r.status, Status::Ok, "{p:?}");
    r.indices.unwrap()
}

fn scheduled(kf_low: f64) -> Params {
    Params {
        kf_low,
        kf_high: 0.9,
        foot_threshold: 0.01,
        ..Params::default()
    }
}

#[test]
fn cycloid_beats_sinusoid() {
    let c = run(Params::default());
    let s = run(Params {
        profile: Profile::Sinusoid,
        ..Params::default()
    });
    assert!(c.eps_xh < s.eps_xh, "eps_xH {} vs {}", c.eps_xh, s.eps_xh);
    assert!(c.eps_xf < s.eps_xf, "eps_xF {} vs {}", c.eps_xf, s.eps_xf);
    assert!(c.tau_p < s.tau_p, "tau_p {} vs {}", c.tau_p, s.tau_p);
}

#[test]
fn high_kf_low_tracks_better_and_costs_more_than_the_scheduled_case() {
    let hi = run(scheduled(0.9));
    let lo = run(scheduled(0.4));
    for (name, a, b) in [
        ("eps_xH", hi.eps_xh, lo.eps_xh),
        ("eps_yH", hi.eps_yh, lo.eps_yh),
        ("eps_xF", hi.eps_xf, lo.eps_xf),
        ("eps_yF", hi.eps_yf, lo.eps_yf),
    ] {
        assert!(a < b, "{name}: {a} at 0.9 should be below {b} at 0.4");
    }
    for (name, a, b) in [
        ("E_av", hi.e_av, lo.e_av),
        ("T_L", hi.t_l, lo.t_l),
        ("tau_p", hi.tau_p, lo.tau_p),
    ] {
        assert!(a > b, "{name}: {a} at 0.9 should be above {b} at 0.4");
    }
}

#[test]
fn torque_peak_rises_and_vertical_hip_error_falls_with_kf_low() {
    let grid = [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8];
    let ix: Vec<Indices> = grid.iter().map(|&k| run(scheduled(k))).collect();
    for w in ix.windows(2) {
        assert!(w[1].tau_p > w[0].tau_p, "tau_p must rise over [0.2, 0.8]");
    }
    for w in ix[..5].windows(2) {
        assert!(
            w[1].eps_yh < w[0].eps_yh,
            "eps_yH must fall over [0.2, 0.6]"
        );
    }
}

#[test]
fn tiny_kf_low_collapses_the_robot() {
    let sim = SimSettings {
        dt: 1e-4,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    };
    let nominal = run(scheduled(0.9));
    for k in [0.0, 0.02, 0.05] {
        let r = simulate(&scheduled(k), &sim);
        let collapsed = match r.indices {
            None => r.status != Status::Ok,
            Some(ix) => ix.eps_xh > 20.0 * nominal.eps_xh,
        };
        assert!(collapsed, "kf_low = {k}: {r:?}");
    }
}

use crate::common;

#[test]
fn reference_diverging_instances_stop_alone() {
    use hexsweep::backend::batch::{Backend, Batch};
    let b = hexsweep::backend::reference::ReferenceBackend::new();
    let (mixed, unstable) = common::mixed_batch();
    let together = b.run(&mixed, &|_| {}).unwrap();
    let alone = b
        .run(
            &Batch::new(common::parity_sim(), common::stable_instances()),
            &|_| {},
        )
        .unwrap();
    // the reference's own divergence times, stepped serially
    let serial: Vec<_> = mixed
        .instances
        .iter()
        .map(|p| simulate(p, &mixed.sim))
        .collect();
    common::assert_divergence_isolated(&together, &alone, &serial, &unstable);
    for &i in &unstable {
        println!(
            "instance {i} diverged at t = {:?} s",
            together[i].stopped_at
        );
    }
}

#[test]
fn reference_marks_the_collapse_edge_fallen() {
    common::assert_fallen_match(
        "reference",
        &hexsweep::backend::reference::ReferenceBackend::new(),
        true,
    );
}

#[test]
fn a_knee_through_the_ground_is_fallen_even_with_the_hips_up() {
    // Kf_low = 0.07 at dt = 1e-5: the hips stay well above the ground while
    // a knee goes through it
    let sim = SimSettings {
        dt: 1e-5,
        warmup_cycles: 1.0,
        eval_cycles: 1.0,
    };
    let p = scheduled(0.07);
    let mut s = hexsweep::backend::reference::ReferenceSim::new(&p, sim.dt);
    let r = simulate(&p, &sim);
    assert_eq!(r.status, Status::Fallen, "{r:?}");
    let steps = (r.stopped_at.unwrap() / sim.dt).round() as u64;
    for _ in 0..steps {
        s.step();
    }
    let lowest_hip = s.legs.iter().map(|l| l.q[1]).fold(f64::INFINITY, f64::min);
    assert!(lowest_hip > 0.05, "hips at {lowest_hip} m");
    assert!(s.clearance() < 0.0);
    assert_eq!(s.clearance(), r.min_clearance);
}
