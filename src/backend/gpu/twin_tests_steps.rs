//! The twin tests of `twin_tests` for the steps after the foot: ground
//! force, cascade, accumulate, accelerations, integrate. Each struct input
//! (`Foot`, `DesiredJoints`, `Torques`) is built from the model's f64 values
//! rounded to the precision, so that only the step's own arithmetic is
//! compared.

use super::*;
use nalgebra::Matrix2x4;

/// The model's values rounded to the precision.
fn rounded<const N: usize>(precision: Precision, v: [f64; N]) -> [f64; N] {
    v.map(|x| as_real(precision, x))
}

step_twins! {
    ground_force_should_match_reference: GROUND_FORCE;
    cascade_should_match_reference: CASCADE;
    accumulate_should_match_reference: ACCUMULATE;
    accelerations_should_match_reference: ACCELERATIONS;
    integrate_should_match_reference: INTEGRATE;
}

/// The foot's state held (q, q̇) and the anchor's (q as hi + lo).
type HeldState = ((Vector4<f64>, Vector4<f64>), Vector4<f64>);

const GROUND_FORCE: StepTwin<HeldState> = StepTwin {
    name: "ground_force",
    tol: GROUND_FORCE_TOL,
    dt: 1e-4,
    seed: 0x9e37_79b9_7f4a_7c15,
    rows: 600,
    n_in: 21,
    n_out: 5,
    body: |np| {
        let mut touch = String::new();
        for j in 0..6 {
            touch.push_str(&format!("st.touch[{j}] = a[{}];\n", np + 12 + j));
        }
        format!(
            "{}{}{touch}var ctl: Control;\n\
             ctl.touchdown[0] = u32(a[{}]);\n\
             ctl.contact = u32(a[{}]);\n\
             let ft = foot_kinematics(0u, p, &st);\n\
             let g = ground_force(0u, p, u32(a[{}]), real(0.0), false, ft, &st, &ctl);\n\
             o[0] = g.gx; o[1] = g.gy; o[2] = select(real(0.0), real(1.0), g.contact); \
             o[3] = st.touch[0]; o[4] = real(ctl.touchdown[0]);",
            params_from_inputs(),
            state_from_inputs(np, false),
            np + 19,
            np + 20,
            np + 18
        )
    },
    draw: |precision, p, rng, r| {
        let (mut q, qd) = random_state(rng);
        // the foot's height, away from 0 so that both decide alike
        let fy = rng.range(1e-4, 3e-3) * if r % 3 == 0 { 1.0 } else { -1.0 };
        q[1] = fy - foot_from_hip(p.l1, p.l2, q[2], q[3]).y;
        let tq = Vector4::new(
            q[0] - rng.range(0.0, 0.02),
            0.0,
            q[2] - rng.range(-0.05, 0.05),
            q[3] - rng.range(-0.05, 0.05),
        );
        let steps = (rng.range(0.0, 3000.0)).floor();
        let k = 5000.0;
        let before = (r % 2) as f64;
        let mut v = state_inputs(precision, &q, &qd);
        for c in [0, 2, 3] {
            let (h, l) = split(precision, tq[c]);
            v.extend([h, l]);
        }
        v.extend([k, k - steps, before]);
        (v, (held(precision, &q, &qd), held(precision, &tq, &qd).0))
    },
    check: |row, w| {
        let (((q, qd), tq), p, precision) = (row.case, row.p, row.precision);
        let (n, r) = (row.n, row.r);
        let steps = row.inputs[18] - row.inputs[19];
        let before = row.inputs[20] != 0.0;
        let fk = foot_kinematics(p.l1, p.l2, q, qd);
        let vf = as_real(precision, p.velocity);
        let dtr = as_real(precision, row.dt);
        let pf = Vector2::new(fk.pos.x + vf * (steps * dtr), fk.pos.y);
        let anchor = tq[0] + foot_from_hip(p.l1, p.l2, tq[2], tq[3]).x;
        let mut c = crate::model::forces::Contact {
            in_contact: before,
            anchor_x: anchor,
        };
        let want = crate::model::forces::ground_force(p, &mut c, pf, fk.vel);
        let got = row.got;
        let at = || format!("instance {n}, row {r}");
        w.add_scaled(got[0], want.x, 1e3, at);
        w.add_scaled(got[1], want.y, 1e3, at);
        assert_eq!(
            got[2] != 0.0,
            c.in_contact,
            "ground_force: contact, {}",
            at()
        );
        if c.in_contact && !before {
            let x_hi = row.inputs[0];
            assert_eq!(got[3], x_hi, "ground_force: anchor state, {}", at());
            assert_eq!(got[4], 5000.0, "ground_force: touchdown step, {}", at());
        }
    },
};

/// The cascade's inputs: desired joints, joint state, foot, ground force.
type CascadeCase = ([f64; 6], [f64; 4], [f64; 15], [f64; 2]);

const CASCADE: StepTwin<CascadeCase> = StepTwin {
    name: "cascade",
    tol: CASCADE_TOL,
    dt: 1e-4,
    seed: 0x0bad_cafe_1234_5678,
    rows: 500,
    n_in: 27,
    n_out: 4,
    body: |np| {
        format!(
            "{}let d = {};\nlet ft = {};\nlet g = Ground(a[{}], a[{}], true);\n\
             let tq = cascade(p, d, a[{}], a[{}], a[{}], a[{}], ft, g);\n\
             o[0] = tq.tc1; o[1] = tq.tc2; o[2] = tq.tm1; o[3] = tq.tm2;",
            params_from_inputs(),
            ctor("DesiredJoints", np, 6),
            ctor("Foot", np + 10, 15),
            np + 25,
            np + 26,
            np + 6,
            np + 7,
            np + 8,
            np + 9
        )
    },
    draw: |precision, p, rng, _| {
        let (q, qd) = random_state(rng);
        let d = rounded(
            precision,
            [
                q[2] + rng.range(-0.1, 0.1),
                q[3] + rng.range(-0.1, 0.1),
                rng.range(-6.0, 6.0),
                rng.range(-6.0, 6.0),
                0.0,
                0.0,
            ],
        );
        let th = rounded(precision, [q[2], q[3], qd[2], qd[3]]);
        let mut f = foot_values(p, &q, &qd);
        f[11] = rng.range(-0.01, 0.03); // y_F across the threshold
        let f = rounded(precision, f);
        let g = rounded(precision, [rng.range(-300.0, 300.0), rng.range(0.0, 900.0)]);
        let v = [&d[..], &th, &f, &g].concat();
        (v, (d, th, f, g))
    },
    check: |row, w| {
        let ((d, th, f, g), n, r) = (row.case, row.n, row.r);
        let jf = Matrix2x4::new(1.0, 0.0, f[6], f[7], 0.0, 1.0, f[8], f[9]);
        let want = crate::model::control::cascade(
            row.p,
            Vector2::new(d[0], d[1]),
            Vector2::new(d[2], d[3]),
            Vector2::new(th[0], th[1]),
            Vector2::new(th[2], th[3]),
            &jf,
            Vector2::new(g[0], g[1]),
            f[11],
        );
        let want = [
            want.demanded.x,
            want.demanded.y,
            want.applied.x,
            want.applied.y,
        ];
        for (c, want) in want.iter().enumerate() {
            w.add_scaled(row.got[c], *want, 100.0, || {
                format!("instance {n}, row {r}, output {c}")
            });
        }
    },
};

/// The accumulation's inputs: torques, the rest of the sample, desired
/// joints, foot.
type AccumulateCase = ([f64; 4], [f64; 6], [f64; 6], [f64; 15]);

const ACCUMULATE: StepTwin<AccumulateCase> = StepTwin {
    name: "accumulate",
    tol: ACCUMULATE_TOL,
    dt: 1e-4,
    seed: 0x5151_7e7e_a5a5_3c3c,
    rows: 500,
    n_in: 31,
    n_out: 8,
    body: |np| {
        format!(
            "{}var acc: Acc;\nvar out: LegOut;\n\
             accumulate({}, a[{}], a[{}], vec2<real>(a[{}], a[{}]), a[{}], a[{}], p, \
             {}, {}, &out);\n\
             weigh(0u, true, out, real(1.0), &acc);\n\
             o[0] = out.energy; o[1] = out.torque_sq; o[2] = out.force_sq; o[3] = acc.tau_peak;\n\
             for (var c = 0u; c < 4u; c++) {{ o[4u + c] = acc.sum[ACC_ERR + c] + acc.lo[ACC_ERR + c]; }}",
            params_from_inputs(),
            ctor("Torques", np, 4),
            np + 4,
            np + 5,
            np + 6,
            np + 7,
            np + 8,
            np + 9,
            ctor("DesiredJoints", np + 10, 6),
            ctor("Foot", np + 16, 15)
        )
    },
    draw: |precision, p, rng, _| {
        let (q, qd) = random_state(rng);
        let f = rounded(precision, foot_values(p, &q, &qd));
        let tq = rounded(precision, [(); 4].map(|_| rng.range(-500.0, 500.0)));
        let rest = rounded(
            precision,
            [
                qd[2],
                qd[3],
                rng.range(-500.0, 500.0),
                rng.range(-500.0, 500.0),
                q[0],
                q[1],
            ],
        );
        let d = rounded(
            precision,
            [
                0.0,
                0.0,
                0.0,
                0.0,
                f[10] + rng.range(-0.01, 0.01),
                f[11] + 0.01,
            ],
        );
        let v = [&tq[..], &rest, &d, &f].concat();
        (v, (tq, rest, d, f))
    },
    check: |row, w| {
        let ((tq, rest, d, f), n, r) = (row.case, row.n, row.r);
        let hb = as_real(row.precision, row.p.body_height);
        let sample = LegSample {
            applied: [tq[2], tq[3]],
            demanded: [tq[0], tq[1]],
            theta_dot: [rest[0], rest[1]],
            f_body: [rest[2], rest[3]],
            errors: [0.0 - rest[4], hb - rest[5], d[4] - f[10], d[5] - f[11]],
        };
        // Δt = 1: the shader's per-step quantities before Δt
        let mut s = IndexSums::default();
        crate::model::indices::accumulate(&mut s, 0, &sample, 1.0);
        let want = [s.energy, s.torque_sq, s.hip_force_sq, s.tau_peak];
        for (c, want) in want.iter().enumerate() {
            w.add_scaled(row.got[c], *want, 1.0, || {
                format!("instance {n}, row {r}, output {c}")
            });
        }
        for c in 0..4 {
            w.add_scaled(row.got[4 + c], s.err_sq[0][c], 1e-6, || {
                format!("instance {n}, row {r}, error {c}")
            });
        }
    },
};

/// The accelerations' inputs: q, q̇, the rest (joint rates, hip and ground
/// forces), torques.
type AccelerationsCase = (Vector4<f64>, Vector4<f64>, [f64; 6], [f64; 4]);

const ACCELERATIONS: StepTwin<AccelerationsCase> = StepTwin {
    name: "accelerations",
    tol: ACCELERATIONS_TOL,
    dt: 1e-4,
    seed: 0x7777_1111_3333_9999,
    rows: 500,
    n_in: 25,
    n_out: 4,
    body: |np| {
        format!(
            "{}let qdd = accelerations(p, {}, a[{}], a[{}], vec2<real>(a[{}], a[{}]), \
             Ground(a[{}], a[{}], true), {});\n\
             o[0] = qdd.x; o[1] = qdd.y; o[2] = qdd.z; o[3] = qdd.w;",
            params_from_inputs(),
            ctor("Foot", np, 15),
            np + 15,
            np + 16,
            np + 17,
            np + 18,
            np + 19,
            np + 20,
            ctor("Torques", np + 21, 4)
        )
    },
    draw: |precision, p, rng, _| {
        let (q, qd) = random_state(rng);
        let f = rounded(precision, foot_values(p, &q, &qd));
        let rest = rounded(
            precision,
            [
                qd[2],
                qd[3],
                rng.range(-500.0, 500.0),
                rng.range(-500.0, 500.0),
                rng.range(-300.0, 300.0),
                rng.range(0.0, 900.0),
            ],
        );
        let tq = rounded(precision, [(); 4].map(|_| rng.range(-400.0, 400.0)));
        let v = [&f[..], &rest, &tq].concat();
        (v, (q, qd, rest, tq))
    },
    check: |row, w| {
        let ((q, qd, rest, tq), n, r) = (row.case, row.n, row.r);
        let qd = Vector4::new(qd[0], qd[1], rest[0], rest[1]);
        let want = crate::model::dynamics::accelerations(
            &LegInertia::new(row.p),
            q,
            &qd,
            Vector2::new(tq[2], tq[3]),
            Vector2::new(rest[2], rest[3]),
            Vector2::new(rest[4], rest[5]),
        );
        let scale = want.amax().max(1.0);
        for (c, want) in want.iter().enumerate() {
            w.add_scaled(row.got[c], *want, scale, || {
                format!("instance {n}, row {r}, component {c}")
            });
        }
    },
};

const INTEGRATE: StepTwin<(Vector4<f64>, Vector4<f64>, Vector4<f64>)> = StepTwin {
    name: "integrate",
    tol: INTEGRATE_TOL,
    dt: 1e-4,
    seed: 0x0123_4567_89ab_cdef,
    rows: 500,
    n_in: 20,
    n_out: 17,
    body: |np| {
        format!(
            "{}{}let sane = integrate(0u, p, vec4<real>(a[{}], a[{}], a[{}], a[{}]), p.dt, &st);\n\
             for (var c = 0u; c < 4u; c++) {{\n\
                 o[c] = st.q[c]; o[4u + c] = st.q_lo[c]; o[8u + c] = st.v[c]; o[12u + c] = st.v_lo[c];\n\
             }}\n\
             o[16] = select(real(0.0), real(1.0), sane);",
            params_from_inputs(),
            state_from_inputs(np, true),
            np + 16,
            np + 17,
            np + 18,
            np + 19
        )
    },
    draw: |precision, _, rng, _| {
        let (q, qd) = random_state(rng);
        let qdd = rounded(precision, [(); 4].map(|_| rng.range(-500.0, 500.0)));
        let (qh, ql): (Vec<f64>, Vec<f64>) = q.iter().map(|&x| split(precision, x)).unzip();
        let (vh, vl): (Vec<f64>, Vec<f64>) = qd.iter().map(|&x| split(precision, x)).unzip();
        let v = [&qh[..], &ql, &vh, &vl, &qdd].concat();
        let sum = |h: &[f64], l: &[f64]| Vector4::from_fn(|c, _| h[c] + l[c]);
        (v, (sum(&qh, &ql), sum(&vh, &vl), Vector4::from(qdd)))
    },
    check: |row, w| {
        let ((q, qd, qdd), n, r) = (row.case, row.n, row.r);
        let dtr = as_real(row.precision, row.dt);
        let (mut q, mut qd) = (*q, *qd);
        crate::model::dynamics::integrate(&mut q, &mut qd, qdd, dtr);
        // the shader's x is relative to the moving nominal hip
        q[0] -= dtr * as_real(row.precision, row.p.velocity);
        let got = row.got;
        assert_eq!(got[16], 1.0, "integrate: not sane, instance {n}, row {r}");
        for c in 0..4 {
            let at = || format!("instance {n}, row {r}, coordinate {c}");
            w.add_scaled(got[c] + got[4 + c], q[c], 1.0, at);
            w.add_scaled(got[8 + c] + got[12 + c], qd[c], 1.0, at);
        }
    },
};
