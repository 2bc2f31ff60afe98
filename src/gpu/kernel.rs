//! The Rust wrapper of `shaders/hexapod.wgsl`: builds the source for a
//! precision, compiles the pipelines and dispatches the time loop in chunks.

use std::borrow::Cow;

use wgpu::util::DeviceExt;

use super::layout::{GpuAcc, GpuControl, GpuGlobals, GpuParams, GpuState, Real};
use crate::backends::Precision;
use crate::error::SimError;

/// Invocations per workgroup of `step_chunk` (its `@workgroup_size`).
pub const WORKGROUP_SIZE: usize = 64;

/// The kernel source, shared by both precisions.
pub const HEXAPOD_WGSL: &str = include_str!("../../shaders/hexapod.wgsl");

/// The precision prelude: the `real` alias, its largest finite value and the
/// trigonometric functions. Both precisions use the shader's own polynomial
/// functions (`p_*`): SPIR-V GLSL.std.450 has no f64 trigonometry, and in
/// f32 Mesa's `acos`/`atan2` are approximations whose error (~1e-5 rad)
/// shifted the indices by ~3e-3 relative (measured on lavapipe), while the
/// polynomial ones bring f32 within ~1e-5 of the reference.
pub fn prelude(precision: Precision) -> String {
    // π/2 in three parts for the argument reduction: fdlibm's for f64,
    // Cephes' (8 and 13 significant bits, then the rest) for f32
    let (ty, max, pio2) = match precision {
        Precision::F32 => (
            "f32",
            "3.40282346638528859811704183484516925e38",
            [
                "1.5703125",
                "4.837512969970703125e-4",
                "7.54978995489188216e-8",
            ],
        ),
        Precision::F64 => (
            "f64",
            "1.7976931348623157e308",
            [
                "1.57079632673412561417e+00",
                "6.07710050650619224932e-11",
                "2.02226624879595063154e-21",
            ],
        ),
    };
    let [p1, p2, p3] = pio2;
    format!(
        "alias real = {ty};\n\
         const REAL_MAX: real = {max};\n\
         const PIO2_1: real = {p1};\n\
         const PIO2_2: real = {p2};\n\
         const PIO2_3: real = {p3};\n\
         fn m_sin(x: real) -> real {{ return p_sin(x); }}\n\
         fn m_cos(x: real) -> real {{ return p_cos(x); }}\n\
         fn m_atan2(y: real, x: real) -> real {{ return p_atan2(y, x); }}\n\
         fn m_acos(x: real) -> real {{ return p_acos(x); }}\n"
    )
}

/// The complete WGSL source of the kernel in `precision`.
pub fn source(precision: Precision) -> String {
    format!("{}\n{}", prelude(precision), HEXAPOD_WGSL)
}

/// The compiled pipelines of one precision on one device.
pub struct Kernel {
    pub step: wgpu::ComputePipeline,
    pub probe: wgpu::ComputePipeline,
}

impl Kernel {
    pub fn new(device: &wgpu::Device, precision: Precision) -> Kernel {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("hexapod.wgsl"),
            source: wgpu::ShaderSource::Wgsl(Cow::Owned(source(precision))),
        });
        let make = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Kernel {
            step: make("step_chunk"),
            probe: make("probe_sum"),
        }
    }
}

fn storage(device: &wgpu::Device, label: &str, bytes: &[u8], copy_src: bool) -> wgpu::Buffer {
    let mut usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
    if copy_src {
        usage |= wgpu::BufferUsages::COPY_SRC;
    }
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage,
    })
}

/// Copies `src` back to the host.
pub fn read_back<T: bytemuck::Pod>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    src: &wgpu::Buffer,
    count: usize,
) -> Result<Vec<T>, SimError> {
    let size = (count * std::mem::size_of::<T>()) as u64;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("staging"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
    queue.submit([enc.finish()]);
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| SimError::Gpu(format!("poll: {e}")))?;
    rx.recv()
        .map_err(|e| SimError::Gpu(format!("map: {e}")))?
        .map_err(|e| SimError::Gpu(format!("map: {e}")))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| SimError::Gpu(format!("mapped range: {e}")))?;
    let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
    drop(view);
    staging.unmap();
    Ok(out)
}

/// What one sub-batch returns: the control words and the accumulators.
pub struct SubBatchOut<R: Real> {
    pub controls: Vec<GpuControl>,
    pub accs: Vec<GpuAcc<R>>,
}

/// Runs one sub-batch to its end: uploads, dispatches chunks of
/// `steps_per_dispatch` steps (state stays on the device), reads back once.
#[allow(clippy::too_many_arguments)]
pub fn run_sub_batch<R: Real>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    kernel: &Kernel,
    params: &[GpuParams<R>],
    states: &[GpuState<R>],
    controls: &[GpuControl],
    steps_per_dispatch: u32,
    progress: &dyn Fn(u64),
) -> Result<SubBatchOut<R>, SimError> {
    let n = params.len();
    let accs0 = vec![GpuAcc::<R>::zero(); n];
    let globals = GpuGlobals {
        n_inst: n as u32,
        steps: steps_per_dispatch,
        pad: 0,
        one: 1.0,
    };
    let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("globals"),
        contents: bytemuck::bytes_of(&globals),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let pb = storage(device, "params", bytemuck::cast_slice(params), false);
    let sb = storage(device, "states", bytemuck::cast_slice(states), false);
    let cb = storage(device, "controls", bytemuck::cast_slice(controls), true);
    let ab = storage(device, "accs", bytemuck::cast_slice(&accs0), true);
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("hexapod"),
        layout: &kernel.step.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: ub.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: pb.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: sb.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: cb.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: ab.as_entire_binding(),
            },
        ],
    });
    let workgroups = n.div_ceil(WORKGROUP_SIZE) as u32;
    let longest = controls.iter().map(|c| c.n_total).max().unwrap_or(0);
    let mut done = 0u32;
    while done < longest {
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&kernel.step);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(workgroups, 1, 1);
        }
        queue.submit([enc.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| SimError::Gpu(format!("poll: {e}")))?;
        let next = done.saturating_add(steps_per_dispatch).min(longest);
        let advanced: u64 = controls
            .iter()
            .map(|c| (next.min(c.n_total) - done.min(c.n_total)) as u64)
            .sum();
        progress(advanced);
        done = next;
    }
    Ok(SubBatchOut {
        controls: read_back(device, queue, &cb, n)?,
        accs: read_back(device, queue, &ab, n)?,
    })
}

/// Runs the `probe_sum` entry point: adds 1e-8 to 1.0 `steps` times with the
/// kernel's compensated sum; returns (hi, lo).
pub fn probe_sum<R: Real>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    kernel: &Kernel,
    steps: u32,
) -> Result<(f64, f64), SimError> {
    let globals = GpuGlobals {
        n_inst: 1,
        steps,
        pad: 0,
        one: 1.0,
    };
    let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("globals"),
        contents: bytemuck::bytes_of(&globals),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let ab = storage(
        device,
        "accs",
        bytemuck::cast_slice(&[GpuAcc::<R>::zero()]),
        true,
    );
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &kernel.probe.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: ub.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 4,
                resource: ab.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&kernel.probe);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }
    queue.submit([enc.finish()]);
    let acc: Vec<GpuAcc<R>> = read_back(device, queue, &ab, 1)?;
    Ok((acc[0].sum[0].to_f64(), acc[0].lo[0].to_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use naga::valid::{Capabilities, ValidationFlags, Validator};

    fn module(precision: Precision) -> naga::Module {
        let src = source(precision);
        naga::front::wgsl::parse_str(&src)
            .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&src)))
    }

    fn validate(precision: Precision) -> naga::Module {
        let m = module(precision);
        let caps = match precision {
            Precision::F32 => Capabilities::empty(),
            Precision::F64 => Capabilities::FLOAT64,
        };
        Validator::new(ValidationFlags::all(), caps)
            .validate(&m)
            .unwrap_or_else(|e| panic!("{precision:?}: {}", e.emit_to_string(&source(precision))));
        m
    }

    #[test]
    fn wgsl_validates_in_f32() {
        validate(Precision::F32);
    }

    #[test]
    fn wgsl_validates_in_f64() {
        validate(Precision::F64);
    }

    #[test]
    fn f64_variant_needs_the_float64_capability() {
        let m = module(Precision::F64);
        assert!(
            Validator::new(ValidationFlags::all(), Capabilities::empty())
                .validate(&m)
                .is_err()
        );
    }

    /// The size and member offsets naga gives each WGSL struct.
    fn naga_struct(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(m.to_ctx()).expect("layout");
        for (h, ty) in m.types.iter() {
            if ty.name.as_deref() == Some(name) {
                if let naga::TypeInner::Struct { members, span } = &ty.inner {
                    assert_eq!(layouter[h].size, *span);
                    return (
                        *span,
                        members
                            .iter()
                            .map(|mb| (mb.name.clone().unwrap_or_default(), mb.offset))
                            .collect(),
                    );
                }
            }
        }
        panic!("no struct {name}");
    }

    fn check_layout<R: Real>(precision: Precision) {
        use std::mem::{offset_of, size_of};
        let m = module(precision);
        let off = |v: &[(String, u32)], f: &str| -> usize {
            v.iter()
                .find(|(n, _)| n == f)
                .map(|(_, o)| *o as usize)
                .unwrap_or_else(|| panic!("no member {f}"))
        };
        let (span, mb) = naga_struct(&m, "Params");
        assert_eq!(span as usize, size_of::<GpuParams<R>>());
        assert_eq!(mb.len(), 35);
        // every scalar member back to back, in the host's field order
        for (n, (_, o)) in mb.iter().enumerate() {
            assert_eq!(*o as usize, n * size_of::<R>());
        }
        assert_eq!(off(&mb, "r0"), offset_of!(GpuParams<R>, r0));
        assert_eq!(off(&mb, "dt"), offset_of!(GpuParams<R>, dt));
        assert_eq!(off(&mb, "profile"), offset_of!(GpuParams<R>, profile));
        assert_eq!(off(&mb, "phase"), offset_of!(GpuParams<R>, phase));
        let (span, mb) = naga_struct(&m, "State");
        assert_eq!(span as usize, size_of::<GpuState<R>>());
        for f in ["q", "q_lo", "v", "v_lo", "touch"] {
            let rust = match f {
                "q" => offset_of!(GpuState<R>, q),
                "q_lo" => offset_of!(GpuState<R>, q_lo),
                "v" => offset_of!(GpuState<R>, v),
                "v_lo" => offset_of!(GpuState<R>, v_lo),
                _ => offset_of!(GpuState<R>, touch),
            };
            assert_eq!(off(&mb, f), rust, "State.{f}");
        }
        let (span, mb) = naga_struct(&m, "Acc");
        assert_eq!(span as usize, size_of::<GpuAcc<R>>());
        assert_eq!(off(&mb, "lo"), offset_of!(GpuAcc<R>, lo));
        assert_eq!(off(&mb, "tau_peak"), offset_of!(GpuAcc<R>, tau_peak));
        assert_eq!(off(&mb, "min_clear"), offset_of!(GpuAcc<R>, min_clear));
        let (span, mb) = naga_struct(&m, "Control");
        assert_eq!(span as usize, size_of::<GpuControl>());
        assert_eq!(off(&mb, "k"), offset_of!(GpuControl, k));
        assert_eq!(off(&mb, "status"), offset_of!(GpuControl, status));
        assert_eq!(
            off(&mb, "stop_step"),
            offset_of!(GpuControl, stop_step)
        );
        assert_eq!(off(&mb, "touchdown"), offset_of!(GpuControl, touchdown));
        let (span, mb) = naga_struct(&m, "Globals");
        assert_eq!(span as usize, size_of::<GpuGlobals>());
        assert_eq!(off(&mb, "steps"), offset_of!(GpuGlobals, steps));
        assert_eq!(off(&mb, "one"), offset_of!(GpuGlobals, one));
    }

    #[test]
    fn host_structs_match_naga_layout_f32() {
        check_layout::<f32>(Precision::F32);
    }

    #[test]
    fn host_structs_match_naga_layout_f64() {
        check_layout::<f64>(Precision::F64);
    }
}
