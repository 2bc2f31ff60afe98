//! The wgpu/WGSL engine: every instance of a batch is one shader invocation
//! that runs the model's time loop (docs/MODEL.md) in f32 or f64; the state stays
//! on the device between dispatches and is read back once at the end.
//!
//! - `GpuContext` (here): instance, adapter, device, queue and pipelines,
//!   opened once; `GpuBackend` runs batches on it;
//! - `layout`: the host mirrors of the WGSL structs;
//! - `kernel`: the wrapper of `shaders/hexapod.wgsl` (source, pipelines,
//!   the buffers kept across sub-batches, the dispatch loop, read-back).
//!
//! Precision (f32): x is kept relative to the moving nominal hip, the cycle
//! phase comes from exact partial products of the integer step, positions,
//! velocities and index sums are compensated (hi + lo) sums guarded by a
//! uniform `one`, the foot position is formed as a compensated sum, and the
//! ground spring's stretch as a difference of states; trigonometry is the
//! shader's own (Mesa's f32 acos/atan2 are ~1e-5 rad approximations). The
//! step-0 contact decisions are made on the host in f64, because the initial
//! stance feet lie exactly on y = 0 up to rounding (see `layout::first_contact`).
//! Each step is cut at its events (docs/MODEL.md §8 item 6,
//! `shaders/events.wgsl`), the foot height of a candidate cut computed as
//! the update and the foot kinematics will compute it.
//!
//! Batches are split into sub-batches that fit max_storage_buffer_binding_size
//! and max_compute_workgroups_per_dimension (or the lower limits of
//! `GpuOptions`); each dispatch advances every instance by at most
//! `MAX_STEPS_PER_DISPATCH` steps and each instance stops at its own window
//! end or at divergence. Many dispatches go into one submit, sized at run
//! time to about 50 ms of device work per blocking wait (`kernel::Pacer`);
//! progress and the stop flag are answered at those waits, and the results
//! are copied back in the encoder of the last dispatch.

#[cfg(test)]
mod helper_tests;
pub mod kernel;
pub mod layout;
#[cfg(test)]
mod twin_tests;

use crate::backend::batch::{Backend, Batch, InstanceResult, RunContext};
use crate::backend::options::{BackendOptions, Precision};
use crate::error::SimError;
use crate::model::params::Windows;
use layout::{
    GpuControl, GpuParams, GpuState, Real, STATUS_DIVERGED, STATUS_FALLEN, STATUS_RUNNING,
};

/// The most loop iterations llvmpipe (lavapipe) runs in one invocation: it
/// stops a shader's loops after 65535 iterations in all, counting the inner
/// loops.
const LOOP_LIMIT: u32 = 65535;

/// The most loop iterations of one step of the kernel: the step itself, its
/// parts (`model::events::MAX_PARTS`), and at every part but the last the
/// bisection of its events (`kernel::halvings`, f64's being the most).
const LOOPS_PER_STEP: u32 = {
    use crate::model::events::MAX_PARTS;
    1 + MAX_PARTS + (MAX_PARTS - 1) * kernel::halvings(Precision::F64)
};

/// The most steps one dispatch advances an instance: as many as stay inside
/// llvmpipe's loop limit even when every part of every step is cut (226);
/// a dispatch stays short on any device.
pub(crate) const MAX_STEPS_PER_DISPATCH: u32 = LOOP_LIMIT / LOOPS_PER_STEP;

/// The fewest steps one dispatch advances an instance. Each dispatch loads
/// and stores every instance's state, which few steps amortise badly; but a
/// huge sub-batch on a slow device must still keep each dispatch to a
/// fraction of a second (`work_per_dispatch`), so the floor is one step.
pub(crate) const MIN_STEPS_PER_DISPATCH: u32 = 1;

/// Engine options beyond `BackendOptions` (mostly for tests and benches).
#[derive(Clone, Debug)]
pub struct GpuOptions {
    /// Instance-steps per dispatch (bounds the time of one dispatch); the
    /// steps per dispatch are this divided by max(instances, 64), within
    /// [MIN_STEPS_PER_DISPATCH, MAX_STEPS_PER_DISPATCH]. The default, 2^20,
    /// is about 0.5 s on lavapipe (~2e6 instance-steps/s on 2 cores). Many
    /// dispatches go into one submit (see `kernel::Pacer`).
    pub work_per_dispatch: u64,
    /// Overrides (lowers) the device's max_storage_buffer_binding_size when
    /// splitting a batch into sub-batches.
    pub max_binding_size: Option<u64>,
    /// Overrides (lowers) the device's max_compute_workgroups_per_dimension.
    pub max_workgroups: Option<u32>,
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            work_per_dispatch: 1 << 20,
            max_binding_size: None,
            max_workgroups: None,
        }
    }
}

/// One adapter as `hexsweep info` shows it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AdapterReport {
    /// Its index in wgpu's enumeration, the number `--adapter` takes.
    pub index: usize,
    /// The adapter's name, such as the GPU model or `llvmpipe`.
    pub name: String,
    /// The graphics API wgpu reaches it through (`Vulkan`, `Metal`, `Dx12`, `Gl`).
    pub backend: String,
    /// wgpu's device type: `DiscreteGpu`, `IntegratedGpu`, `VirtualGpu`, `Cpu` (software) or
    /// `Other`.
    pub device_type: String,
    /// The driver's name, as the adapter reports it.
    pub driver: String,
    /// The driver's version or other details, as the adapter reports them.
    pub driver_info: String,
    /// Whether the adapter offers SHADER_F64, which `--precision f64` needs.
    pub shader_f64: bool,
    /// The largest storage-buffer binding, bytes: it bounds the instances of one sub-batch.
    pub max_storage_buffer_binding_size: u64,
    /// The largest buffer the adapter can create, bytes.
    pub max_buffer_size: u64,
    /// The most workgroups of one dispatch along a dimension: it also bounds a sub-batch.
    pub max_compute_workgroups_per_dimension: u32,
    /// The most invocations (threads) of one workgroup.
    pub max_compute_invocations_per_workgroup: u32,
}

fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

fn enumerate(inst: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all().with_env()))
}

/// The adapters wgpu finds, in the order `--adapter` indexes them.
pub fn list_adapters() -> Vec<AdapterReport> {
    enumerate(&instance())
        .iter()
        .enumerate()
        .map(|(index, a)| {
            let info = a.get_info();
            let l = a.limits();
            AdapterReport {
                index,
                name: info.name,
                backend: format!("{:?}", info.backend),
                device_type: format!("{:?}", info.device_type),
                driver: info.driver,
                driver_info: info.driver_info,
                shader_f64: a.features().contains(wgpu::Features::SHADER_F64),
                max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
                max_buffer_size: l.max_buffer_size,
                max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
                max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
            }
        })
        .collect()
}

fn rank(a: &wgpu::Adapter, precision: Precision) -> (bool, u8, u8) {
    let info = a.get_info();
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 4,
        wgpu::DeviceType::IntegratedGpu => 3,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 1,
        wgpu::DeviceType::Other => 0,
    };
    let api = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 1,
        _ => 0,
    };
    let f64_ok = precision == Precision::F32 || a.features().contains(wgpu::Features::SHADER_F64);
    (f64_ok, kind, api)
}

/// The device context: instance, adapter, device, queue and the compiled
/// pipelines of one precision, created once and used by every batch.
pub struct GpuContext {
    /// The wgpu instance the adapter was found through.
    pub instance: wgpu::Instance,
    /// The adapter chosen (by `--adapter`, or the best one).
    pub adapter: wgpu::Adapter,
    /// The logical device opened on the adapter, which owns the buffers and pipelines.
    pub device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    /// The compiled step kernel of `shaders/hexapod.wgsl`, in `precision`.
    pub kernel: kernel::Kernel,
    /// The adapter's name, API, device type and driver.
    pub info: wgpu::AdapterInfo,
    pub(crate) limits: wgpu::Limits,
    /// The precision the kernel was compiled in (f32, or f64 with SHADER_F64).
    pub precision: Precision,
}

impl GpuContext {
    /// Opens a device: `opts.adapter` picks one by its index in
    /// `list_adapters`; otherwise the best (hardware first, one offering
    /// SHADER_F64 when f64 is asked for). `hardware_only` refuses software
    /// adapters (device type Cpu).
    pub fn new(opts: &BackendOptions, hardware_only: bool) -> Result<Self, SimError> {
        let inst = instance();
        let mut adapters = enumerate(&inst);
        if adapters.is_empty() {
            return Err(SimError::Unavailable("no GPU adapter found".into()));
        }
        let adapter = match opts.adapter {
            Some(i) => {
                if i >= adapters.len() {
                    return Err(SimError::Unavailable(format!(
                        "adapter {i} does not exist ({} found; see `hexsweep info`)",
                        adapters.len()
                    )));
                }
                adapters.swap_remove(i)
            }
            None => {
                let best = (0..adapters.len())
                    .max_by_key(|&i| rank(&adapters[i], opts.precision))
                    .unwrap_or(0);
                adapters.swap_remove(best)
            }
        };
        let info = adapter.get_info();
        if hardware_only && info.device_type == wgpu::DeviceType::Cpu {
            return Err(SimError::Unavailable(format!(
                "only a software adapter: {} ({:?})",
                info.name, info.backend
            )));
        }
        let mut features = wgpu::Features::empty();
        if opts.precision == Precision::F64 {
            if !adapter.features().contains(wgpu::Features::SHADER_F64) {
                return Err(SimError::Unavailable(format!(
                    "f64 precision needs SHADER_F64, which adapter {} ({:?}) does not offer",
                    info.name, info.backend
                )));
            }
            features |= wgpu::Features::SHADER_F64;
        }
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hexsweep"),
            required_features: features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| SimError::Gpu(format!("request_device on {}: {e}", info.name)))?;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let kernel = kernel::Kernel::new(&device, opts.precision);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(SimError::Gpu(format!("shader compilation: {e}")));
        }
        Ok(GpuContext {
            instance: inst,
            adapter,
            device,
            queue,
            kernel,
            info,
            limits,
            precision: opts.precision,
        })
    }
}

/// What runs share: the buffers (grown when a sub-batch needs more room)
/// and the pacing of the submits.
#[derive(Default)]
struct RunState {
    buffers: Option<kernel::StepBuffers>,
    pacer: kernel::Pacer,
}

/// The wgpu/WGSL backend on one adapter, in one precision.
pub struct GpuBackend {
    ctx: GpuContext,
    options: GpuOptions,
    state: std::sync::Mutex<RunState>,
}

impl GpuBackend {
    /// Any adapter (software ones included): `opts.adapter` picks one by
    /// its index in `list_adapters`; otherwise the best (hardware first,
    /// one offering SHADER_F64 when f64 is asked for).
    pub fn new(opts: &BackendOptions) -> Result<Self, SimError> {
        Self::with_options(opts, GpuOptions::default(), false)
    }

    /// Like `new`, but refuses software adapters (device type Cpu), for
    /// `--backend auto`.
    pub(crate) fn new_hardware(opts: &BackendOptions) -> Result<Self, SimError> {
        Self::with_options(opts, GpuOptions::default(), true)
    }

    /// `new` (or `new_hardware` when `hardware_only`) with engine options.
    pub fn with_options(
        opts: &BackendOptions,
        options: GpuOptions,
        hardware_only: bool,
    ) -> Result<Self, SimError> {
        Self::from_context(GpuContext::new(opts, hardware_only)?, options)
    }

    /// The backend on an open device context (warms its pipelines up).
    pub(crate) fn from_context(ctx: GpuContext, options: GpuOptions) -> Result<Self, SimError> {
        let backend = GpuBackend {
            ctx,
            options,
            state: Default::default(),
        };
        backend.warm_up()?;
        Ok(backend)
    }

    /// The device context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Runs both entry points once: drivers such as lavapipe compile a
    /// pipeline at its first dispatch (seconds for this kernel), which then
    /// happens here and not in the first batch.
    fn warm_up(&self) -> Result<(), SimError> {
        self.probe_compensated_sum(1)?;
        let sim = crate::model::params::SimSettings {
            dt: 1e-3,
            warmup_cycles: 0.0,
            eval_cycles: 1e-3,
        };
        let batch = Batch::new(sim, vec![crate::model::params::Params::default()]);
        self.run(&batch, &|_| {})?;
        Ok(())
    }

    /// The precision this backend's kernel runs in.
    pub fn precision(&self) -> Precision {
        self.ctx.precision
    }

    /// The adapter's name, API, device type and driver (as `hexsweep info` shows them).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.ctx.info
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, RunState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Blocking waits on the device so far (one per submit of the step
    /// kernel, the warm-up's included).
    pub fn waits(&self) -> u64 {
        self.lock().pacer.waits
    }

    /// Dispatches of the step kernel so far (the warm-up's included).
    pub fn dispatches(&self) -> u64 {
        self.lock().pacer.dispatches
    }

    /// The largest number of instances one sub-batch holds.
    pub fn max_sub_batch<R: Real>(&self) -> usize {
        let limits = &self.ctx.limits;
        let binding = self
            .options
            .max_binding_size
            .map_or(limits.max_storage_buffer_binding_size, |m| {
                m.min(limits.max_storage_buffer_binding_size)
            })
            .min(limits.max_buffer_size);
        let groups = self
            .options
            .max_workgroups
            .map_or(limits.max_compute_workgroups_per_dimension, |m| {
                m.min(limits.max_compute_workgroups_per_dimension)
            });
        let by_binding = (binding / layout::max_instance_bytes::<R>()) as usize;
        by_binding
            .min(groups as usize * kernel::WORKGROUP_SIZE)
            .max(1)
    }

    /// Runs the kernel's compensated-sum probe (1.0 + steps·1e-8); returns
    /// (hi, lo). For the test that catches the compensation being folded.
    pub fn probe_compensated_sum(&self, steps: u32) -> Result<(f64, f64), SimError> {
        let c = &self.ctx;
        match c.precision {
            Precision::F32 => kernel::probe_sum::<f32>(&c.device, &c.queue, &c.kernel, steps),
            Precision::F64 => kernel::probe_sum::<f64>(&c.device, &c.queue, &c.kernel, steps),
        }
    }

    fn run_typed<R: Real>(
        &self,
        batch: &Batch,
        ctx: RunContext,
    ) -> Result<Vec<InstanceResult>, SimError> {
        let dt = batch.sim.dt;
        let windows: Vec<Windows> = (0..batch.instances.len())
            .map(|i| batch.windows(i))
            .collect();
        if let Some((i, w)) = windows
            .iter()
            .enumerate()
            .find(|(_, w)| w.total() >= 1 << 24)
        {
            return Err(SimError::Gpu(format!(
                "instance {i} needs {} steps; the GPU engine handles fewer than 2^24 per instance",
                w.total()
            )));
        }
        let per = self.max_sub_batch::<R>();
        let largest = per.min(batch.instances.len());
        let mut guard = self.lock();
        let state = &mut *guard;
        if state.buffers.as_ref().is_none_or(|b| b.capacity < largest) {
            state.buffers = None;
            state.buffers = Some(kernel::StepBuffers::new::<R>(
                &self.ctx.device,
                &self.ctx.kernel,
                largest,
            ));
        }
        let bufs = state.buffers.as_ref().expect("allocated above");
        let stop = || ctx.stopped();
        let mut out = Vec::with_capacity(batch.instances.len());
        for start in (0..batch.instances.len()).step_by(per) {
            let end = (start + per).min(batch.instances.len());
            let ps = &batch.instances[start..end];
            let params: Vec<GpuParams<R>> = ps.iter().map(|p| GpuParams::new(p, dt)).collect();
            let states: Vec<GpuState<R>> = ps.iter().map(GpuState::initial).collect();
            let controls: Vec<GpuControl> = windows[start..end]
                .iter()
                .zip(ps)
                .map(|(w, p)| GpuControl {
                    n_warm: w.warmup as u32,
                    n_total: w.total() as u32,
                    n_edge: w.edge as u32,
                    first_contact: layout::first_contact(p),
                    ..Default::default()
                })
                .collect();
            let n = params.len() as u64;
            let steps = (self.options.work_per_dispatch / n.max(64))
                .clamp(MIN_STEPS_PER_DISPATCH as u64, MAX_STEPS_PER_DISPATCH as u64);
            let r = kernel::run_sub_batch(
                &self.ctx.device,
                &self.ctx.queue,
                &self.ctx.kernel,
                bufs,
                &mut state.pacer,
                &params,
                &states,
                &controls,
                steps as u32,
                ctx.progress,
                &stop,
            )?;
            for (j, (c, a)) in r.controls.iter().zip(&r.accs).enumerate() {
                let w = windows[start + j];
                if c.status == STATUS_RUNNING && c.k as u64 != w.total() {
                    return Err(SimError::Gpu(format!(
                        "instance {}: the kernel stopped at step {} of {} (the driver cut its loop)",
                        start + j,
                        c.k,
                        w.total()
                    )));
                }
                let clear = a.min_clear.to_f64();
                let at = c.stop_step as f64 * dt;
                out.push(match c.status {
                    STATUS_RUNNING => InstanceResult::finished(
                        a.to_sums().finish(&ps[j], &batch.sim, w.eval),
                        clear,
                        w.total() as f64 * dt,
                    )
                    .with_peaks(a.peaks()),
                    STATUS_DIVERGED => InstanceResult::diverged(at, clear),
                    STATUS_FALLEN => InstanceResult::fallen(at, clear),
                    s => {
                        return Err(SimError::Gpu(format!(
                            "instance {}: the kernel returned status {s}",
                            start + j
                        )))
                    }
                });
            }
        }
        Ok(out)
    }
}

impl Backend for GpuBackend {
    fn kind(&self) -> Option<crate::backend::batch::BackendKind> {
        Some(crate::backend::batch::BackendKind::Gpu)
    }

    fn describe(&self) -> String {
        format!(
            "gpu ({}, {:?}, {:?}, {})",
            self.ctx.info.name,
            self.ctx.info.backend,
            self.ctx.info.device_type,
            match self.ctx.precision {
                Precision::F32 => "f32",
                Precision::F64 => "f64",
            }
        )
    }

    fn is_f32(&self) -> bool {
        self.ctx.precision == Precision::F32
    }

    /// The description: the adapter and the arithmetic change results;
    /// the GPU engine has no thread count.
    fn identity(&self) -> String {
        self.describe()
    }

    fn chunk_hint(&self) -> crate::backend::batch::ChunkHint {
        crate::backend::batch::ChunkHint {
            resident: Some(match self.ctx.precision {
                Precision::F32 => self.max_sub_batch::<f32>(),
                Precision::F64 => self.max_sub_batch::<f64>(),
            }),
            brisk_steps: None,
        }
    }

    fn run_in(&self, batch: &Batch, ctx: RunContext) -> Result<Vec<InstanceResult>, SimError> {
        if batch.instances.is_empty() {
            return Ok(Vec::new());
        }
        let scope = self
            .ctx
            .device
            .push_error_scope(wgpu::ErrorFilter::Validation);
        let r = match self.ctx.precision {
            Precision::F32 => self.run_typed::<f32>(batch, ctx),
            Precision::F64 => self.run_typed::<f64>(batch, ctx),
        };
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(SimError::Gpu(format!("validation: {e}")));
        }
        r
    }
}
