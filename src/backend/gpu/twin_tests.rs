//! Twin tests of the named leg steps of `shaders/leg.wgsl` against the
//! model's f64 functions of the same names (docs/ARCHITECTURE.md, "One leg
//! step, three engines"), the way `helper_tests` tests the WGSL helpers:
//! each step is called from a small test entry point appended to the
//! production source, on leg 0, with `Params` filled from the host's
//! `GpuParams` (member by member, from the generated member list), and its
//! outputs are compared with the model on the same inputs. Without an
//! adapter the tests skip (printing why); under CI=true they fail.
//!
//! The event location (`shaders/events.wgsl`) has its twin test in
//! `twin_tests_events.rs`.
//!
//! The error measure is |got − want| / max(scale, |want|), `scale` the
//! magnitude of the quantity (1 for angles and lengths, the force or
//! torque scale for forces and torques).

use nalgebra::{Vector2, Vector4};

use super::helper_tests::{as_real, context, grid, run, PRECISIONS};
use super::layout::{GpuParams, PARAMS_MEMBERS};
use crate::backend::options::Precision;
use crate::backend::twin_check::Worst;
use crate::model::dynamics::LegInertia;
use crate::model::gait::{foot_relative, Desired};
use crate::model::indices::{IndexSums, LegSample};
use crate::model::kinematics::{foot_from_hip, foot_kinematics};
use crate::model::params::{Params, Profile};

/// A tolerance per precision.
struct Tol {
    f32: f64,
    f64: f64,
}

impl Tol {
    fn of(&self, precision: Precision) -> f64 {
        match precision {
            Precision::F32 => self.f32,
            Precision::F64 => self.f64,
        }
    }
}

/// f32: the polynomial trigonometry and the IK in single precision; the
/// joint velocities divide by det J_r.
const DESIRED_JOINTS_TOL: Tol = Tol {
    f32: 1e-5,
    f64: 1e-12,
};
/// f32: the foot velocity, J_r·θ̇ with θ̇ up to 6 rad/s.
const FOOT_KINEMATICS_TOL: Tol = Tol {
    f32: 2e-6,
    f64: 1e-14,
};
/// Relative to 1e3 N: F_y = −K_gy·y_F, K_gy = 1e6 N/m, amplifies the f32
/// rounding of y_F.
const GROUND_FORCE_TOL: Tol = Tol {
    f32: 1e-4,
    f64: 1e-11,
};
/// Relative to 100 N·m.
const CASCADE_TOL: Tol = Tol {
    f32: 1e-6,
    f64: 1e-13,
};
const ACCUMULATE_TOL: Tol = Tol {
    f32: 1e-6,
    f64: 1e-13,
};
/// Relative to the largest |q̈| (the Schur solve in f32).
const ACCELERATIONS_TOL: Tol = Tol {
    f32: 1e-5,
    f64: 1e-12,
};
/// The compensated sums keep q and q̇ but Δt·q̈ is rounded once (f32:
/// Δt·q̈ ~ 0.05 m/s, an ulp 4e-9).
const INTEGRATE_TOL: Tol = Tol {
    f32: 1e-8,
    f64: 1e-15,
};

/// The worst error of WGSL function `name` in `precision`, against its
/// tolerance in that precision.
fn worst(name: &str, tol: &Tol, precision: Precision) -> Worst {
    Worst::new(format!("{precision:?}: WGSL {name}"), tol.of(precision))
}

/// Four instances of different geometry, gait and gains.
fn params() -> Vec<Params> {
    (0..4)
        .map(|l| {
            let f = l as f64;
            Params {
                l1: 0.5 + 0.02 * f,
                l2: 0.5 - 0.01 * f,
                m1: 1.0 + 0.2 * f,
                m2: 1.0 + 0.1 * f,
                body_mass: 60.0 + 5.0 * f,
                duty_factor: [0.5, 0.55, 0.6, 0.75][l],
                velocity: 0.8 + 0.1 * f,
                foot_clearance: 0.05 + 0.02 * f,
                foot_offset: 0.03 * (f - 1.5),
                profile: if l % 2 == 0 {
                    Profile::Cycloid
                } else {
                    Profile::Sinusoid
                },
                kf_low: 0.5 + 0.1 * f,
                ..Params::default()
            }
        })
        .collect()
}

/// The number of inputs `Params` takes.
fn n_params() -> usize {
    PARAMS_MEMBERS
        .iter()
        .map(|(_, ty, _)| if *ty == "real" { 1 } else { 6 })
        .sum()
}

/// WGSL filling `var p: Params` from a[0 ..], member by member.
fn params_from_inputs() -> String {
    let mut s = String::from("var p: Params;\n");
    let mut k = 0;
    for (name, ty, _) in PARAMS_MEMBERS {
        if *ty == "real" {
            s.push_str(&format!("p.{name} = a[{k}];\n"));
            k += 1;
        } else {
            for j in 0..6 {
                s.push_str(&format!("p.{name}[{j}] = a[{k}];\n"));
                k += 1;
            }
        }
    }
    s
}

/// The inputs of `Params` for one instance (f64; the harness rounds them).
fn param_inputs(p: &Params, dt: f64) -> Vec<f64> {
    let g = GpuParams::<f64>::new(p, dt);
    let v: &[f64] = bytemuck::cast_slice(std::slice::from_ref(&g));
    assert_eq!(v.len(), n_params());
    v.to_vec()
}

/// `Name(a[k], …, a[k + n − 1])`: a struct built from n inputs at k.
fn ctor(name: &str, k: usize, n: usize) -> String {
    let args: Vec<String> = (k..k + n).map(|j| format!("a[{j}]")).collect();
    format!("{name}({})", args.join(", "))
}

/// A xorshift stream of uniform numbers in [lo, hi).
struct Rng(u64);

impl Rng {
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// x as hi + lo in the precision (lo = 0 in f64).
fn split(precision: Precision, x: f64) -> (f64, f64) {
    let hi = as_real(precision, x);
    (hi, as_real(precision, x - hi))
}

/// A random leg state near the walking posture: q (x relative to the
/// nominal hip) and q̇ (absolute).
fn random_state(rng: &mut Rng) -> (Vector4<f64>, Vector4<f64>) {
    (
        Vector4::new(
            rng.range(-0.05, 0.05),
            rng.range(0.8, 1.0),
            rng.range(-0.8, 0.8),
            rng.range(-2.2, -0.2),
        ),
        Vector4::new(
            rng.range(0.5, 1.5),
            rng.range(-0.5, 0.5),
            rng.range(-6.0, 6.0),
            rng.range(-6.0, 6.0),
        ),
    )
}

/// The WGSL `Foot` of a state, in f64 in its member order.
fn foot_values(p: &Params, q: &Vector4<f64>, qd: &Vector4<f64>) -> [f64; 15] {
    let fk = foot_kinematics(p.l1, p.l2, q, qd);
    let j = fk.jacobian;
    let clear = crate::model::state::clearance(p.l1, [(q[1], q[2])]);
    [
        q[2].sin(),
        q[2].cos(),
        (q[2] + q[3]).sin(),
        (q[2] + q[3]).cos(),
        q[3].sin(),
        q[3].cos(),
        j[(0, 2)],
        j[(0, 3)],
        j[(1, 2)],
        j[(1, 3)],
        fk.pos.x,
        fk.pos.y,
        fk.vel.x,
        fk.vel.y,
        clear,
    ]
}

/// One WGSL step's twin test: the test body calling it, the inputs of each
/// row after `Params` (`rows` per instance, drawn in order from one
/// stream) and the comparison of each row's outputs with the model.
struct StepTwin<C> {
    name: &'static str,
    tol: Tol,
    dt: f64,
    seed: u64,
    rows: usize,
    n_in: usize,
    n_out: usize,
    body: fn(usize) -> String,
    draw: Draw<C>,
    check: fn(&Row<C>, &mut Worst),
}

/// Draws row `r` of an instance: its inputs after `Params`, and what the
/// check needs.
type Draw<C> = fn(Precision, &Params, &mut Rng, usize) -> (Vec<f64>, C);

/// One row: its instance `n`, its index `r` over all rows, its inputs
/// after `Params`, what `draw` kept, and the shader's outputs.
struct Row<'a, C> {
    precision: Precision,
    p: &'a Params,
    dt: f64,
    n: usize,
    r: usize,
    inputs: &'a [f64],
    case: &'a C,
    got: &'a [f64],
}

/// Runs a step's twin test in each precision (skipping without an
/// adapter), failing if its worst error is over the tolerance.
fn check_step<C>(t: &StepTwin<C>) {
    let np = n_params();
    let body = (t.body)(np);
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        let ps = params();
        let mut rng = Rng(t.seed);
        let (mut rows, mut cases) = (Vec::new(), Vec::new());
        for (n, p) in ps.iter().enumerate() {
            let pin = param_inputs(p, t.dt);
            for r in 0..t.rows {
                let (inputs, case) = (t.draw)(precision, p, &mut rng, r);
                assert_eq!(inputs.len(), t.n_in, "{}: inputs", t.name);
                rows.extend(&pin);
                rows.extend(inputs);
                cases.push((n, case));
            }
        }
        let got = run(&ctx, np + t.n_in, t.n_out, &body, &rows);
        let mut w = worst(t.name, &t.tol, precision);
        for (r, (n, case)) in cases.iter().enumerate() {
            let row = Row {
                precision,
                p: &ps[*n],
                dt: t.dt,
                n: *n,
                r,
                inputs: &rows[(np + t.n_in) * r + np..][..t.n_in],
                case,
                got: &got[t.n_out * r..][..t.n_out],
            };
            (t.check)(&row, &mut w);
        }
        w.finish();
    }
}

/// The twin tests of the steps, one line a step: test, twin.
macro_rules! step_twins {
    ($($test:ident: $twin:expr;)*) => {$(
        #[test]
        fn $test() {
            check_step(&$twin);
        }
    )*};
}

step_twins! {
    desired_joints_should_match_reference: DESIRED_JOINTS;
    foot_kinematics_should_match_reference: FOOT_KINEMATICS;
}

const DESIRED_JOINTS: StepTwin<f64> = StepTwin {
    name: "desired_joints",
    tol: DESIRED_JOINTS_TOL,
    dt: 1e-4,
    seed: 0,
    rows: 1000,
    n_in: 2,
    n_out: 6,
    body: |np| {
        format!(
            "{}let d = desired_joints(p, a[{np}], a[{}]);\n\
             o[0] = d.th1; o[1] = d.th2; o[2] = d.w1; o[3] = d.w2; o[4] = d.rx; o[5] = d.yfd;",
            params_from_inputs(),
            np + 1
        )
    },
    draw: |precision, _, _, m| {
        let s = as_real(precision, grid(0.0, 0.9995, 1000)[m]);
        (vec![0.0, s], s)
    },
    check: |row, w| {
        let (p, s, n) = (row.p, *row.case, row.n);
        let zero = Desired {
            pos: Vector2::zeros(),
            vel: Vector2::zeros(),
        };
        let foot = foot_relative(p, s);
        let (th, thd) = crate::model::state::desired_joints(p, &zero, &foot);
        let want = [
            th.x,
            th.y,
            thd.x,
            thd.y,
            foot.pos.x,
            foot.pos.y + p.body_height,
        ];
        for (c, want) in want.iter().enumerate() {
            w.add_scaled(row.got[c], *want, 1.0, || {
                format!("instance {n}, s = {s}, output {c}")
            });
        }
    },
};

/// WGSL filling leg 0 of `var st: State` from a[k ..]: q, q_lo, v (and
/// v_lo when `with_vlo`).
fn state_from_inputs(k: usize, with_vlo: bool) -> String {
    let mut s = String::from("var st: State;\n");
    let arrays: &[&str] = if with_vlo {
        &["q", "q_lo", "v", "v_lo"]
    } else {
        &["q", "q_lo", "v"]
    };
    for (n, arr) in arrays.iter().enumerate() {
        for c in 0..4 {
            s.push_str(&format!("st.{arr}[{c}] = a[{}];\n", k + 4 * n + c));
        }
    }
    s
}

/// The inputs of `state_from_inputs(_, false)`: q as hi + lo, then q̇.
fn state_inputs(precision: Precision, q: &Vector4<f64>, qd: &Vector4<f64>) -> Vec<f64> {
    let hl: Vec<(f64, f64)> = q.iter().map(|&x| split(precision, x)).collect();
    let mut v: Vec<f64> = hl.iter().map(|h| h.0).collect();
    v.extend(hl.iter().map(|h| h.1));
    v.extend(qd.iter().map(|&x| as_real(precision, x)));
    v
}

/// q as the shader holds it (hi + lo), q̇ as it holds it.
fn held(precision: Precision, q: &Vector4<f64>, qd: &Vector4<f64>) -> (Vector4<f64>, Vector4<f64>) {
    (
        q.map(|x| {
            let (h, l) = split(precision, x);
            h + l
        }),
        qd.map(|x| as_real(precision, x)),
    )
}

const FOOT_KINEMATICS: StepTwin<(Vector4<f64>, Vector4<f64>)> = StepTwin {
    name: "foot_kinematics",
    tol: FOOT_KINEMATICS_TOL,
    dt: 1e-4,
    seed: 0x2545_f491_4f6c_dd1d,
    rows: 500,
    n_in: 12,
    n_out: 11,
    body: |np| {
        format!(
            "{}{}let ft = foot_kinematics(0u, p, &st);\n\
             o[0] = ft.fxr; o[1] = ft.fy; o[2] = ft.fvx; o[3] = ft.fvy; o[4] = ft.jx1; \
             o[5] = ft.jx2; o[6] = ft.jy1; o[7] = ft.jy2; o[8] = ft.s2; o[9] = ft.c2; \
             o[10] = ft.clear;",
            params_from_inputs(),
            state_from_inputs(np, false)
        )
    },
    draw: |precision, _, rng, _| {
        let (q, qd) = random_state(rng);
        (state_inputs(precision, &q, &qd), held(precision, &q, &qd))
    },
    check: |row, w| {
        let ((q, qd), n, r) = (row.case, row.n, row.r);
        let f = foot_values(row.p, q, qd);
        let want = [
            f[10], f[11], f[12], f[13], f[6], f[7], f[8], f[9], f[4], f[5], f[14],
        ];
        for (c, want) in want.iter().enumerate() {
            w.add_scaled(row.got[c], *want, 1.0, || {
                format!("instance {n}, row {r}, output {c}")
            });
        }
    },
};

#[path = "twin_tests_steps.rs"]
mod steps;

#[path = "twin_tests_events.rs"]
mod events;
