//! The WGSL helpers of `shaders/hexapod.wgsl` against their Rust twins, as
//! dimforge's wgmath tests its shaders: each helper is wrapped in a small
//! test entry point appended to the production source (so the production
//! functions are what runs), dispatched on the adapter, and its results are
//! compared with the Rust function on the same inputs. Without an adapter
//! the tests skip (printing why); under CI=true they fail.

use std::borrow::Cow;

use wgpu::util::DeviceExt;

use super::kernel::source;
use super::layout::{GpuGlobals, Real};
use super::GpuContext;
use crate::backend::cpu::lanes::{V, W};
use crate::backend::cpu::math;
use crate::backend::options::{BackendOptions, Precision};
use crate::model::engine_params::split_ratio;
use crate::model::params::{Params, Profile};

/// A device in `precision`, or None (skipping) when there is none.
pub(super) fn context(precision: Precision) -> Option<GpuContext> {
    let opts = BackendOptions {
        precision,
        ..Default::default()
    };
    match GpuContext::new(&opts, false) {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
                panic!("CI=true and no GPU adapter: {e}");
            }
            eprintln!("skipping: no GPU adapter ({e})");
            None
        }
    }
}

/// Runs `body` once per row of `inputs` (rows of `n_in` values, `a[j]` in
/// the body, as `real`); the body writes `n_out` values with `put(j, v)`.
fn run_helper<R: Real>(
    ctx: &GpuContext,
    n_in: usize,
    n_out: usize,
    body: &str,
    inputs: &[f64],
) -> Vec<f64> {
    assert_eq!(inputs.len() % n_in, 0);
    let rows = inputs.len() / n_in;
    let wgsl = format!(
        "{}\n\
         @group(0) @binding(5) var<storage, read> t_in: array<real>;\n\
         @group(0) @binding(6) var<storage, read_write> t_out: array<real>;\n\
         @compute @workgroup_size(64)\n\
         fn t_main(@builtin(global_invocation_id) gid: vec3<u32>) {{\n\
             let i = gid.x;\n\
             if i >= globals.n_inst {{ return; }}\n\
             one = real(globals.one);\n\
             var a: array<real, {n_in}>;\n\
             for (var j = 0u; j < {n_in}u; j++) {{ a[j] = t_in[{n_in}u * i + j]; }}\n\
             var o: array<real, {n_out}>;\n\
             {body}\n\
             for (var j = 0u; j < {n_out}u; j++) {{ t_out[{n_out}u * i + j] = o[j]; }}\n\
         }}\n",
        source(ctx.precision)
    );
    let device = &ctx.device;
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("helper test"),
        source: wgpu::ShaderSource::Wgsl(Cow::Owned(wgsl)),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("t_main"),
        layout: None,
        module: &module,
        entry_point: Some("t_main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let globals = GpuGlobals {
        n_inst: rows as u32,
        steps: 0,
        pad: 0,
        one: 1.0,
    };
    let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("globals"),
        contents: bytemuck::bytes_of(&globals),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let typed: Vec<R> = inputs.iter().map(|&x| R::from_f64(x)).collect();
    let ib = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("t_in"),
        contents: bytemuck::cast_slice(&typed),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_bytes = (rows * n_out * std::mem::size_of::<R>()) as u64;
    let ob = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("t_out"),
        size: out_bytes,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let rb = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("t_out read"),
        size: out_bytes,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("helper test"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: ub.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 5,
                resource: ib.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 6,
                resource: ob.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(rows.div_ceil(64) as u32, 1, 1);
    }
    enc.copy_buffer_to_buffer(&ob, 0, &rb, 0, out_bytes);
    ctx.queue.submit([enc.finish()]);
    let slice = rb.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    rx.recv().expect("map").expect("map");
    let out: Vec<R> = bytemuck::pod_collect_to_vec(&slice.get_mapped_range().expect("range"));
    rb.unmap();
    if let Some(e) = pollster::block_on(scope.pop()) {
        panic!("helper test kernel: {e}");
    }
    out.into_iter().map(R::to_f64).collect()
}

pub(super) fn run(
    ctx: &GpuContext,
    n_in: usize,
    n_out: usize,
    body: &str,
    inputs: &[f64],
) -> Vec<f64> {
    match ctx.precision {
        Precision::F32 => run_helper::<f32>(ctx, n_in, n_out, body, inputs),
        Precision::F64 => run_helper::<f64>(ctx, n_in, n_out, body, inputs),
    }
}

/// The inputs as the shader sees them (rounded to f32 in f32).
pub(super) fn as_real(precision: Precision, x: f64) -> f64 {
    match precision {
        Precision::F32 => x as f32 as f64,
        Precision::F64 => x,
    }
}

pub(super) fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// A Rust lane function applied to one value.
fn lane1(f: impl Fn(V<0>) -> V<0>, x: f64) -> f64 {
    f(V::splat(x)).0[0]
}

pub(super) const PRECISIONS: [Precision; 2] = [Precision::F32, Precision::F64];

/// The largest |got − want| and where.
fn worst(xs: &[f64], got: &[f64], want: impl Fn(f64) -> f64) -> (f64, f64) {
    xs.iter()
        .zip(got)
        .map(|(&x, &g)| ((g - want(x)).abs(), x))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn sin_and_cos_match_the_cpu_twin() {
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        let xs: Vec<f64> = grid(-20.0, 20.0, 4001)
            .into_iter()
            .map(|x| as_real(precision, x))
            .collect();
        let sin = run(&ctx, 1, 1, "o[0] = m_sin(a[0]);", &xs);
        let cos = run(&ctx, 1, 1, "o[0] = m_cos(a[0]);", &xs);
        let (es, at_s) = worst(&xs, &sin, |x| lane1(|v| math::sincos(v).0, x));
        let (ec, at_c) = worst(&xs, &cos, |x| lane1(|v| math::sincos(v).1, x));
        println!("{precision:?}: m_sin worst {es:.2e} at {at_s}, m_cos worst {ec:.2e} at {at_c}");
        let tol = match precision {
            Precision::F32 => 2.5e-7,
            Precision::F64 => 1e-15,
        };
        assert!(
            es <= tol && ec <= tol,
            "{precision:?}: sin {es:e} at {at_s}, cos {ec:e} at {at_c}"
        );
    }
}

#[test]
fn atan2_and_acos_match_the_cpu_twin() {
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        // every octant, the axes and the origin
        let mut yx = Vec::new();
        for r in [1e-3, 0.3, 1.0, 7.0] {
            for t in grid(-std::f64::consts::PI, std::f64::consts::PI, 721) {
                yx.push(as_real(precision, r * t.sin()));
                yx.push(as_real(precision, r * t.cos()));
            }
        }
        for (y, x) in [
            (0.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (2.0, 2.0),
        ] {
            yx.push(y);
            yx.push(x);
        }
        let got = run(&ctx, 2, 1, "o[0] = m_atan2(a[0], a[1]);", &yx);
        let mut worst_atan2 = (0.0f64, (0.0, 0.0));
        for (i, g) in got.iter().enumerate() {
            let (y, x) = (yx[2 * i], yx[2 * i + 1]);
            let want = math::atan2(V::<0>::splat(y), V::splat(x)).0[0];
            // ±π are the same angle
            let mut e = (g - want).abs();
            if y == 0.0 && x < 0.0 {
                e = e.min((g.abs() - want.abs()).abs());
            }
            if e > worst_atan2.0 {
                worst_atan2 = (e, (y, x));
            }
        }
        let xs: Vec<f64> = grid(-1.0, 1.0, 2001)
            .into_iter()
            .map(|x| as_real(precision, x))
            .collect();
        let acos = run(&ctx, 1, 1, "o[0] = m_acos(a[0]);", &xs);
        let (ea, at_a) = worst(&xs, &acos, |x| lane1(math::acos, x));
        println!(
            "{precision:?}: m_atan2 worst {:.2e} at (y, x) = {:?}, m_acos worst {ea:.2e} at {at_a}",
            worst_atan2.0, worst_atan2.1
        );
        // acos near ±1 is ill-conditioned in its argument: √(1 − x²)
        let (tol, tol_acos) = match precision {
            Precision::F32 => (5e-7, 1e-6),
            Precision::F64 => (2e-15, 4e-15),
        };
        assert!(
            worst_atan2.0 <= tol,
            "{precision:?}: atan2 {:?}",
            worst_atan2
        );
        assert!(ea <= tol_acos, "{precision:?}: acos {ea:e} at {at_a}");
    }
}

#[test]
fn cycle_fraction_matches_the_cpu_cycle_phase() {
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        let mut rows = Vec::new();
        let mut want = Vec::new();
        for d in [1e-4 / 0.9, 1e-5 / 1.3, 2.5e-4 / 0.77, 1.0 / 3.0e3] {
            let [r0, r1, r2] = split_ratio(d);
            let cpu_d = [d; W];
            for k in [
                0u64, 1, 7, 4095, 4096, 4097, 123_456, 1_000_003, 8_388_607, 16_777_215,
            ] {
                rows.extend([
                    as_real(precision, r0),
                    as_real(precision, r1),
                    as_real(precision, r2),
                    k as f64,
                ]);
                want.push(crate::backend::cpu::kernel::cycle_phase::<0>(k, &cpu_d).0[0]);
            }
        }
        let got = run(
            &ctx,
            4,
            1,
            "o[0] = cycle_fraction(a[0], a[1], a[2], u32(a[3]));",
            &rows,
        );
        let mut worst = (0.0f64, 0usize);
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            let e = (g - w).abs();
            let e = e.min(1.0 - e); // the fraction wraps at 1
            assert!((0.0..1.0).contains(g), "row {i}: {g} outside [0, 1)");
            if e > worst.0 {
                worst = (e, i);
            }
        }
        println!(
            "{precision:?}: cycle_fraction worst {:.2e} (row {})",
            worst.0, worst.1
        );
        let tol = match precision {
            Precision::F32 => 3e-7,
            Precision::F64 => 1e-12,
        };
        assert!(
            worst.0 <= tol,
            "{precision:?}: cycle_fraction {:e} at row {}",
            worst.0,
            worst.1
        );
    }
}

#[test]
fn swing_matches_the_model() {
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        let mut worst = (0.0f64, 0.0, 0usize);
        for (profile, code) in [(Profile::Cycloid, 0.0), (Profile::Sinusoid, 1.0)] {
            let fc = 0.07;
            let p = Params {
                foot_clearance: fc,
                profile,
                ..Params::default()
            };
            let us: Vec<f64> = grid(0.0, 0.999, 1000)
                .into_iter()
                .map(|u| as_real(precision, u))
                .collect();
            let rows: Vec<f64> = us
                .iter()
                .flat_map(|&u| [u, as_real(precision, fc), code])
                .collect();
            let got = run(
                &ctx,
                3,
                4,
                "let s = swing(a[0], a[1], a[2]); o[0] = s.x; o[1] = s.y; o[2] = s.z; o[3] = s.w;",
                &rows,
            );
            for (i, &u) in us.iter().enumerate() {
                let (x, dx, y, dy) = crate::model::gait::swing(&p, u);
                for (c, w) in [x, dx, y, dy].into_iter().enumerate() {
                    let e = (got[4 * i + c] - w).abs();
                    if e > worst.0 {
                        worst = (e, u, c);
                    }
                }
            }
        }
        println!(
            "{precision:?}: swing worst {:.2e} at u = {} (component {})",
            worst.0, worst.1, worst.2
        );
        // the components are O(1) (dy/du up to 2·2·fc)
        let tol = match precision {
            Precision::F32 => 1e-6,
            Precision::F64 => 4e-15,
        };
        assert!(worst.0 <= tol, "{precision:?}: swing {worst:?}");
    }
}

/// TwoSum and Fast2Sum in Rust, the twins of `two_sum` and `comp_add`.
fn two_sum<R: Real + std::ops::Add<Output = R> + std::ops::Sub<Output = R>>(a: R, b: R) -> (R, R) {
    let t = a + b;
    let bb = t - a;
    (t, (a - (t - bb)) + (b - bb))
}

fn comp_add<R: Real + std::ops::Add<Output = R> + std::ops::Sub<Output = R>>(
    hi: R,
    lo: R,
    x: R,
) -> (R, R) {
    let y = x + lo;
    let t = hi + y;
    (t, y - (t - hi))
}

fn check_sums<R: Real + std::ops::Add<Output = R> + std::ops::Sub<Output = R>>(ctx: &GpuContext) {
    let mut rng = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut ab = Vec::new();
    let mut hlx = Vec::new();
    for _ in 0..2000 {
        let a = R::from_f64((next() - 0.5) * 10f64.powf(6.0 * next() - 2.0));
        let b = R::from_f64((next() - 0.5) * 10f64.powf(6.0 * next() - 2.0));
        ab.extend([a.to_f64(), b.to_f64()]);
        // hi + lo normalised (|lo| well below an ulp of hi), x smaller than hi
        let hi = R::from_f64(1.0 + 100.0 * next());
        let (h, l) = two_sum(hi, R::from_f64(1e-9 * (next() - 0.5)));
        let x = R::from_f64((next() - 0.5) * 10f64.powf(-8.0 * next()));
        hlx.extend([h.to_f64(), l.to_f64(), x.to_f64()]);
    }
    let got = run(
        ctx,
        2,
        2,
        "let r = two_sum(a[0], a[1]); o[0] = r.x; o[1] = r.y;",
        &ab,
    );
    for i in 0..ab.len() / 2 {
        let (a, b) = (R::from_f64(ab[2 * i]), R::from_f64(ab[2 * i + 1]));
        let (t, e) = two_sum(a, b);
        assert_eq!(
            (got[2 * i], got[2 * i + 1]),
            (t.to_f64(), e.to_f64()),
            "{:?}: two_sum({a:?}, {b:?})",
            ctx.precision
        );
    }
    let got = run(
        ctx,
        3,
        2,
        "let r = comp_add(a[0], a[1], a[2]); o[0] = r.x; o[1] = r.y;",
        &hlx,
    );
    for i in 0..hlx.len() / 3 {
        let [h, l, x] = [0, 1, 2].map(|j| R::from_f64(hlx[3 * i + j]));
        let (t, e) = comp_add(h, l, x);
        assert_eq!(
            (got[2 * i], got[2 * i + 1]),
            (t.to_f64(), e.to_f64()),
            "{:?}: comp_add({h:?}, {l:?}, {x:?})",
            ctx.precision
        );
    }
    // the compensation is really there (a folded one gives lo = 0)
    assert!(
        (0..hlx.len() / 3).any(|i| got[2 * i + 1] != 0.0),
        "{:?}: comp_add's lo is always 0",
        ctx.precision
    );
}

#[test]
fn compensated_sums_match_the_rust_twins_bit_for_bit() {
    for precision in PRECISIONS {
        let Some(ctx) = context(precision) else {
            return;
        };
        match precision {
            Precision::F32 => check_sums::<f32>(&ctx),
            Precision::F64 => check_sums::<f64>(&ctx),
        }
        println!("{precision:?}: two_sum and comp_add bit-identical to Rust");
    }
}
