//! The Rust wrapper of `shaders/hexapod.wgsl`: builds the source for a
//! precision, compiles the pipelines and dispatches the time loop in chunks.

use std::borrow::Cow;

use wgpu::util::DeviceExt;

use super::layout::{GpuAcc, GpuControl, GpuGlobals, GpuParams, GpuState, Real};
use crate::backend::options::Precision;
use crate::error::SimError;

/// Invocations per workgroup of `step_chunk` (its `@workgroup_size`).
pub(crate) const WORKGROUP_SIZE: usize = 64;

/// The kernel source, shared by both precisions.
pub(crate) const HEXAPOD_WGSL: &str = include_str!("../../../shaders/hexapod.wgsl");
/// The leg step and its named steps (appended to the kernel).
pub(crate) const LEG_WGSL: &str = include_str!("../../../shaders/leg.wgsl");
/// The polynomial trigonometry the kernel uses (prepended to it).
pub(crate) const TRIG_WGSL: &str = include_str!("../../../shaders/trig.wgsl");
/// The event location inside a step (appended to the kernel).
pub(crate) const EVENTS_WGSL: &str = include_str!("../../../shaders/events.wgsl");

/// The halvings of the WGSL bisection of an event (`shaders/events.wgsl`):
/// f64 brackets to 2^-40 < 1e-12 of the part, as `model::events` bisects;
/// f32 to 2^-24, its resolution below 1.
pub(crate) const fn halvings(precision: Precision) -> u32 {
    match precision {
        Precision::F32 => 24,
        Precision::F64 => 40,
    }
}

/// How far beyond a level a foot must end a part (or turn, grazing) for
/// the part to be cut, m: `model::events::PAST` in f64; in f32 the
/// resolution of its foot height, 1e-8 m. A foot resting on the ground
/// crosses y = 0 by nanometres every few steps; f32 cannot place such a
/// crossing, and cutting at it adds noise that chattering stances amplify:
/// on the 72 instances of the parity set at dt = 1e-4 (lavapipe, against
/// the reference) the worst eps_xH error is 2.1e-3 with PAST, 1.2e-3 with
/// 1e-8 m and 3.1e-3 with 1e-7 m (too many real cuts left out).
pub(crate) fn depth(precision: Precision) -> f64 {
    match precision {
        Precision::F32 => 1e-8,
        Precision::F64 => crate::model::events::PAST,
    }
}

/// The constants of `model::events` (and the halvings and cut depth of
/// `precision`) as WGSL constants.
pub(crate) fn event_constants(precision: Precision) -> String {
    use crate::model::events::{EDGE, GRAZE_BAND, MAX_PARTS, PAST};
    format!(
        "const MAX_PARTS: u32 = {MAX_PARTS}u;\n\
         const EDGE: real = {EDGE:?};\n\
         const GRAZE_BAND: real = {GRAZE_BAND:?};\n\
         const PAST: real = {PAST:?};\n\
         const HALVINGS: u32 = {}u;\n\
         const DEPTH: real = {:?};\n",
        halvings(precision),
        depth(precision)
    )
}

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

/// The accumulator slots of `model::indices` as WGSL constants.
pub(crate) fn accumulator_slots() -> String {
    use crate::model::indices::{ACC_ENERGY, ACC_ERR, ACC_HIP_FORCE, ACC_TORQUE, N_ACC};
    format!(
        "const ACC_ENERGY: u32 = {ACC_ENERGY}u;\n\
         const ACC_TORQUE: u32 = {ACC_TORQUE}u;\n\
         const ACC_HIP_FORCE: u32 = {ACC_HIP_FORCE}u;\n\
         const ACC_ERR: u32 = {ACC_ERR}u;\n\
         const N_ACC: u32 = {N_ACC}u;\n"
    )
}

/// The status codes of `layout` as WGSL constants.
pub(crate) fn status_codes() -> String {
    use super::layout::{STATUS_DIVERGED, STATUS_FALLEN, STATUS_RUNNING};
    format!(
        "const STATUS_RUNNING: u32 = {STATUS_RUNNING}u;\n\
         const STATUS_DIVERGED: u32 = {STATUS_DIVERGED}u;\n\
         const STATUS_FALLEN: u32 = {STATUS_FALLEN}u;\n"
    )
}

/// The complete WGSL source of the kernel in `precision`: the precision
/// prelude, the accumulator slots, status codes and event constants, `struct
/// Params` (generated from `model::engine_params`, `layout::params_wgsl`),
/// the trigonometry, the kernel, its leg step and its event location.
pub fn source(precision: Precision) -> String {
    format!(
        "{}\n{}\n{}\n{}\n{}\n{}\n{}\n{}\n{}",
        prelude(precision),
        accumulator_slots(),
        status_codes(),
        event_constants(precision),
        super::layout::params_wgsl(),
        TRIG_WGSL,
        HEXAPOD_WGSL,
        LEG_WGSL,
        EVENTS_WGSL
    )
}

/// The compiled pipelines of one precision on one device.
pub struct Kernel {
    /// The `step_chunk` entry point: advances every instance of a sub-batch by a dispatch's steps.
    pub step: wgpu::ComputePipeline,
    /// The `probe_sum` entry point: a compensated sum of 1.0 + steps·1e-8, to catch a driver
    /// folding the compensation away.
    pub probe: wgpu::ComputePipeline,
}

impl Kernel {
    /// Compiles `source(precision)` on `device` and creates both pipelines.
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

fn storage(device: &wgpu::Device, label: &str, size: u64, copy_src: bool) -> wgpu::Buffer {
    let mut usage = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
    if copy_src {
        usage |= wgpu::BufferUsages::COPY_SRC;
    }
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(4),
        usage,
        mapped_at_creation: false,
    })
}

fn staging(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(4),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

fn poll_wait(device: &wgpu::Device) -> Result<(), SimError> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| SimError::Gpu(format!("poll: {e}")))
}

/// Maps each staging buffer (whose copies were submitted), waits once, and
/// returns the first `bytes` of each.
fn map_read(
    device: &wgpu::Device,
    reads: &[(&wgpu::Buffer, u64)],
) -> Result<Vec<Vec<u8>>, SimError> {
    let mut pending = Vec::with_capacity(reads.len());
    for (buf, bytes) in reads {
        let slice = buf.slice(..*bytes);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        pending.push((slice, rx));
    }
    poll_wait(device)?;
    let mut out = Vec::with_capacity(reads.len());
    for ((slice, rx), (buf, _)) in pending.into_iter().zip(reads) {
        rx.recv()
            .map_err(|e| SimError::Gpu(format!("map: {e}")))?
            .map_err(|e| SimError::Gpu(format!("map: {e}")))?;
        let view = slice
            .get_mapped_range()
            .map_err(|e| SimError::Gpu(format!("mapped range: {e}")))?;
        out.push(view.to_vec());
        drop(view);
        buf.unmap();
    }
    Ok(out)
}

/// The step kernel's buffers and bind group for up to `capacity` instances,
/// allocated once and kept across sub-batches (and batches): a sub-batch
/// only writes its data into them (`queue.write_buffer`).
pub(crate) struct StepBuffers {
    pub(crate) capacity: usize,
    globals: wgpu::Buffer,
    params: wgpu::Buffer,
    states: wgpu::Buffer,
    controls: wgpu::Buffer,
    accs: wgpu::Buffer,
    controls_read: wgpu::Buffer,
    accs_read: wgpu::Buffer,
    bind: wgpu::BindGroup,
}

impl StepBuffers {
    pub fn new<R: Real>(device: &wgpu::Device, kernel: &Kernel, capacity: usize) -> StepBuffers {
        use std::mem::size_of;
        let n = capacity.max(1) as u64;
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: size_of::<GpuGlobals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let params = storage(
            device,
            "params",
            n * size_of::<GpuParams<R>>() as u64,
            false,
        );
        let states = storage(device, "states", n * size_of::<GpuState<R>>() as u64, false);
        let controls = storage(device, "controls", n * size_of::<GpuControl>() as u64, true);
        let accs = storage(device, "accs", n * size_of::<GpuAcc<R>>() as u64, true);
        let controls_read = staging(device, "controls read", n * size_of::<GpuControl>() as u64);
        let accs_read = staging(device, "accs read", n * size_of::<GpuAcc<R>>() as u64);
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hexapod"),
            layout: &kernel.step.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: controls.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: accs.as_entire_binding(),
                },
            ],
        });
        StepBuffers {
            capacity,
            globals,
            params,
            states,
            controls,
            accs,
            controls_read,
            accs_read,
            bind,
        }
    }
}

/// The GPU work one submit aims at between two blocking waits.
pub(crate) const TARGET_SECONDS_PER_SUBMIT: f64 = 0.05;
/// The most dispatches encoded in one submit.
pub(crate) const MAX_DISPATCHES_PER_SUBMIT: u32 = 256;
/// The most the dispatches per submit grow from one submit to the next.
const MAX_GROWTH: u32 = 8;

/// Sizes the submits at run time: the first submit of each sub-batch holds
/// one dispatch; every wait measures the wall time per lane-step
/// (workgroups × WORKGROUP_SIZE × steps per dispatch), from which the next
/// submit gets as many dispatches as fill about `TARGET_SECONDS_PER_SUBMIT`
/// (growing at most `MAX_GROWTH`-fold per submit, at most
/// `MAX_DISPATCHES_PER_SUBMIT`). The measurement is not carried from one
/// sub-batch to the next: a sub-batch whose instances stopped early (or the
/// tiny warm-up) would make the next one's first submit far too long.
/// Also counts the dispatches and the blocking waits.
#[derive(Debug, Default)]
pub(crate) struct Pacer {
    seconds_per_lane_step: Option<f64>,
    /// Dispatches of the step kernel so far.
    pub dispatches: u64,
    /// Blocking waits (one per submit) of the step kernel so far.
    pub waits: u64,
}

impl Pacer {
    fn dispatches_per_submit(&self, lane_steps: f64, previous: Option<u32>) -> u32 {
        let want = match self.seconds_per_lane_step {
            None => 1,
            Some(r) => {
                let per_dispatch = r * lane_steps;
                if per_dispatch > 0.0 {
                    (TARGET_SECONDS_PER_SUBMIT / per_dispatch)
                        .clamp(1.0, MAX_DISPATCHES_PER_SUBMIT as f64) as u32
                } else {
                    MAX_DISPATCHES_PER_SUBMIT
                }
            }
        };
        let want = match previous {
            Some(p) => want.min(p.saturating_mul(MAX_GROWTH)),
            None => want,
        };
        want.clamp(1, MAX_DISPATCHES_PER_SUBMIT)
    }

    fn record(&mut self, seconds: f64, dispatches: u32, lane_steps: f64) {
        self.dispatches += dispatches as u64;
        self.waits += 1;
        if dispatches > 0 && lane_steps > 0.0 && seconds > 0.0 {
            self.seconds_per_lane_step = Some(seconds / (dispatches as f64 * lane_steps));
        }
    }
}

/// What one sub-batch returns: the control words and the accumulators.
pub(crate) struct SubBatchOut<R: Real> {
    pub(crate) controls: Vec<GpuControl>,
    pub(crate) accs: Vec<GpuAcc<R>>,
}

/// Runs one sub-batch to its end in `bufs` (whose capacity must hold it):
/// writes its data, dispatches chunks of `steps_per_dispatch` steps, many
/// per submit (sized by `pacer`; the state stays on the device), and copies
/// the results back in the encoder of the last dispatch. At each wait it
/// reports progress and asks `stop`; a `true` ends the run with an error.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_sub_batch<R: Real>(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    kernel: &Kernel,
    bufs: &StepBuffers,
    pacer: &mut Pacer,
    params: &[GpuParams<R>],
    states: &[GpuState<R>],
    controls: &[GpuControl],
    steps_per_dispatch: u32,
    progress: &dyn Fn(u64),
    stop: &dyn Fn() -> bool,
) -> Result<SubBatchOut<R>, SimError> {
    let n = params.len();
    assert!(n <= bufs.capacity && n == states.len() && n == controls.len());
    let globals = GpuGlobals {
        n_inst: n as u32,
        steps: steps_per_dispatch,
        pad: 0,
        one: 1.0,
    };
    let accs0 = vec![GpuAcc::<R>::zero(); n];
    queue.write_buffer(&bufs.globals, 0, bytemuck::bytes_of(&globals));
    queue.write_buffer(&bufs.params, 0, bytemuck::cast_slice(params));
    queue.write_buffer(&bufs.states, 0, bytemuck::cast_slice(states));
    queue.write_buffer(&bufs.controls, 0, bytemuck::cast_slice(controls));
    queue.write_buffer(&bufs.accs, 0, bytemuck::cast_slice(&accs0));
    let control_bytes = (n * std::mem::size_of::<GpuControl>()) as u64;
    let acc_bytes = (n * std::mem::size_of::<GpuAcc<R>>()) as u64;

    let workgroups = n.div_ceil(WORKGROUP_SIZE) as u32;
    let lane_steps = workgroups as f64 * WORKGROUP_SIZE as f64 * steps_per_dispatch as f64;
    let longest = controls.iter().map(|c| c.n_total).max().unwrap_or(0);
    let total = longest.div_ceil(steps_per_dispatch);
    pacer.seconds_per_lane_step = None;
    let mut issued = 0u32;
    let mut previous = None;
    let mut done = 0u32;
    loop {
        let count = pacer
            .dispatches_per_submit(lane_steps, previous)
            .min(total - issued);
        let last = issued + count == total;
        let mut enc = device.create_command_encoder(&Default::default());
        if count > 0 {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&kernel.step);
            pass.set_bind_group(0, &bufs.bind, &[]);
            for _ in 0..count {
                pass.dispatch_workgroups(workgroups, 1, 1);
            }
        }
        if last {
            enc.copy_buffer_to_buffer(&bufs.controls, 0, &bufs.controls_read, 0, control_bytes);
            enc.copy_buffer_to_buffer(&bufs.accs, 0, &bufs.accs_read, 0, acc_bytes);
        }
        let t0 = std::time::Instant::now();
        queue.submit([enc.finish()]);
        let read = if last {
            Some(map_read(
                device,
                &[
                    (&bufs.controls_read, control_bytes),
                    (&bufs.accs_read, acc_bytes),
                ],
            )?)
        } else {
            poll_wait(device)?;
            None
        };
        pacer.record(t0.elapsed().as_secs_f64(), count, lane_steps);
        previous = Some(count);
        issued += count;
        let next = done
            .saturating_add(count.saturating_mul(steps_per_dispatch))
            .min(longest);
        let advanced: u64 = controls
            .iter()
            .map(|c| (next.min(c.n_total) - done.min(c.n_total)) as u64)
            .sum();
        if advanced > 0 {
            progress(advanced);
        }
        done = next;
        if let Some(read) = read {
            return Ok(SubBatchOut {
                controls: bytemuck::pod_collect_to_vec(&read[0]),
                accs: bytemuck::pod_collect_to_vec(&read[1]),
            });
        }
        if stop() {
            return Err(SimError::Stopped);
        }
    }
}

/// Runs the `probe_sum` entry point: adds 1e-8 to 1.0 `steps` times with the
/// kernel's compensated sum; returns (hi, lo).
pub(crate) fn probe_sum<R: Real>(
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
    let bytes = std::mem::size_of::<GpuAcc<R>>() as u64;
    let ab = storage(device, "accs", bytes, true);
    queue.write_buffer(&ab, 0, bytemuck::cast_slice(&[GpuAcc::<R>::zero()]));
    let rb = staging(device, "accs read", bytes);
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
    enc.copy_buffer_to_buffer(&ab, 0, &rb, 0, bytes);
    queue.submit([enc.finish()]);
    let read = map_read(device, &[(&rb, bytes)])?;
    let acc: Vec<GpuAcc<R>> = bytemuck::pod_collect_to_vec(&read[0]);
    Ok((acc[0].sum[0].to_f64(), acc[0].lo[0].to_f64()))
}

#[cfg(test)]
#[path = "kernel_tests.rs"]
mod tests;
