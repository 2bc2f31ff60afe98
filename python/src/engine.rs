//! The engines, as the library selects them, and a call into the library
//! on a thread of its own: the GIL released, Ctrl-C turned into the
//! library's stop flag, progress and warnings gathered by an observer.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use hexsweep::Backend;
use hexsweep::BackendChoice;
use hexsweep::{BackendOptions, Precision};
use hexsweep::{RunObserver, Warning};

use crate::errors::{sim_err, ConfigError, PyWords};

/// How many times this process has probed the GPU adapters (a `Simulator`
/// probes once, when it is made).
static PROBES: AtomicU64 = AtomicU64::new(0);

/// Counts one probe of the GPU adapters.
pub(crate) fn probed() {
    PROBES.fetch_add(1, Ordering::Relaxed);
}

/// The GPU adapter probes of this process so far.
#[pyfunction]
pub(crate) fn probe_count() -> u64 {
    PROBES.load(Ordering::Relaxed)
}

/// An engine kept warm between calls (its GPU device and buffers, its
/// thread pool), with the stop flag it answers inside a run.
#[pyclass(name = "NativeEngine", module = "hexsweep._native", frozen)]
pub(crate) struct Engine {
    pub(crate) backend: Box<dyn Backend>,
    /// The f64 engine of an f32 engine's spot checks (the cpu backend, as
    /// the CLI's `--verify`), answering the same stop flag.
    pub(crate) verifier: Option<Box<dyn Backend>>,
    pub(crate) stop: Arc<AtomicBool>,
    /// The CPU threads asked for (0: all cores).
    pub(crate) threads: usize,
    /// Seconds it took to make (the adapter probe, the device, the
    /// kernels' compilation).
    setup_s: f64,
    /// What `auto` chose and why, in the library's words (the engine's
    /// one line for a backend named outright).
    chosen: String,
}

#[pymethods]
impl Engine {
    /// The engine `backend=` and `precision=` name, with `threads` CPU
    /// threads (0: all cores); `auto` and `gpu` probe the adapters once.
    #[new]
    #[pyo3(signature = (backend="auto", precision="f32", threads=0))]
    fn new(py: Python<'_>, backend: &str, precision: &str, threads: usize) -> PyResult<Self> {
        let bad = |arg: &str, m: String| ConfigError::new_err(format!("{arg}={m}"));
        let choice: BackendChoice = backend.parse().map_err(|m| bad("backend", m))?;
        let precision: Precision = precision.parse().map_err(|m| bad("precision", m))?;
        let stop = Arc::new(AtomicBool::new(false));
        let opts = BackendOptions {
            threads,
            precision,
            adapter: None,
        };
        // the library's one thread rule, before any thread starts
        opts.check().map_err(|e| match e {
            hexsweep::ConfigError::Key { value, message, .. } => bad(
                "threads",
                format!(
                    "{value}: {}",
                    message.render(&PyWords).replace("0 means", "None means")
                ),
            ),
            e => crate::errors::config_err(e),
        })?;
        if matches!(choice, BackendChoice::Auto | BackendChoice::Gpu) {
            probed();
        }
        let t0 = std::time::Instant::now();
        let told = hexsweep::Collect::default();
        let backend = py
            .detach(|| hexsweep::select_observed(choice, &opts, &told))
            .map_err(sim_err)?;
        let verifier = match backend.is_f32() {
            true => Some(hexsweep::select(BackendChoice::Cpu, &opts).map_err(sim_err)?),
            false => None,
        };
        // `auto` tells its choice in one line; a backend named outright none
        let chosen = told
            .lines()
            .pop()
            .unwrap_or_else(|| format!("backend: {}", backend.describe()));
        Ok(Engine {
            backend,
            verifier,
            stop,
            threads,
            setup_s: t0.elapsed().as_secs_f64(),
            chosen,
        })
    }

    /// Seconds it took to make this engine (the adapter probe, the GPU
    /// device and the kernels' compilation; the thread pool).
    #[getter]
    fn setup_s(&self) -> f64 {
        self.setup_s
    }

    /// What `backend="auto"` chose and why (`backend: cpu (2 threads, ...)
    /// (no hardware GPU: ...)`), or the engine named outright.
    #[getter]
    fn chosen(&self) -> &str {
        &self.chosen
    }

    /// The engine, in one line (`cpu (2 threads)`, the GPU adapter, ...).
    fn describe(&self) -> String {
        self.backend.describe()
    }

    /// `reference`, `cpu` or `gpu` (an engine is always one of the
    /// three: `select` made it).
    #[getter]
    fn kind(&self) -> Option<&'static str> {
        kind_name(self.backend.as_ref())
    }

    /// Whether it computes in f32.
    #[getter]
    fn f32(&self) -> bool {
        self.backend.is_f32()
    }

    /// The bare engine's time (s) for the given points (one column per
    /// key, `n` rows): one `Backend::run` of their batch, timed around
    /// that call alone (no pipeline, no checks, no conversion), for the
    /// overhead benchmark (benches/python_overhead.py).
    fn time_batch<'py>(
        &self,
        py: Python<'py>,
        config: &crate::config::NativeConfig,
        keys: Vec<String>,
        columns: Vec<Bound<'py, PyAny>>,
        n: usize,
    ) -> PyResult<f64> {
        let job = crate::convert::points_job(config, &keys, &columns, n)?;
        let batch = job.expanded.full_batch();
        let b = self.backend.as_ref();
        py.detach(|| {
            let t = std::time::Instant::now();
            let ctx = hexsweep::RunContext::new(&|_| {});
            b.run_in(&batch, ctx.stopping_on(Some(&*self.stop)))
                .map(|_| t.elapsed().as_secs_f64())
        })
        .map_err(sim_err)
    }
}

/// `reference`, `cpu` or `gpu`: the value of `backend=` that names it
/// (None for an engine outside the three).
pub(crate) fn kind_name(b: &dyn Backend) -> Option<&'static str> {
    b.kind().map(hexsweep::BackendKind::name)
}

/// What a call tells Python: instance-steps done and known, the warnings.
#[derive(Default)]
pub(crate) struct Gathered {
    done: AtomicU64,
    total: AtomicU64,
    /// The most work the call can take (`RunObserver::bounded`).
    bound: AtomicU64,
    stage: Mutex<String>,
    warnings: Mutex<Vec<Warning>>,
}

impl Gathered {
    /// (instance-steps done, the call's total): the bound once told (a
    /// total that does not move), else the work announced so far.
    fn now(&self) -> (u64, u64) {
        let known = self.total.load(Ordering::Relaxed);
        let bound = self.bound.load(Ordering::Relaxed);
        (self.done.load(Ordering::Relaxed), known.max(bound))
    }

    /// The warnings, in order, as (kind, message).
    pub(crate) fn warnings(&self) -> Vec<(String, String)> {
        let w = self.warnings.lock().map(|w| w.clone()).unwrap_or_default();
        w.into_iter()
            .map(|w| (w.kind.as_str().to_string(), w.message))
            .collect()
    }
}

impl RunObserver for Gathered {
    fn started(&self, _label: &str, _instances: u64, instance_steps: u64) {
        self.total.fetch_add(instance_steps, Ordering::Relaxed);
    }
    fn grow(&self, instance_steps: u64) {
        self.total.fetch_add(instance_steps, Ordering::Relaxed);
    }
    fn bounded(&self, instance_steps: u64) {
        self.bound.fetch_max(instance_steps, Ordering::Relaxed);
    }
    fn stage(&self, what: &str) {
        if let Ok(mut s) = self.stage.lock() {
            what.clone_into(&mut s);
        }
    }
    fn advance(&self, instance_steps: u64) {
        self.done.fetch_add(instance_steps, Ordering::Relaxed);
    }
    fn warning(&self, warning: &Warning) {
        if let Ok(mut w) = self.warnings.lock() {
            w.push(warning.clone());
        }
    }
}

/// Runs `f` on a thread of its own, the GIL released. Until it returns,
/// the calling thread checks for signals every 50 ms (Ctrl-C sets `stop`,
/// and raises KeyboardInterrupt once `f` has returned) and calls
/// `progress(done, total)` when the work done has changed. A call that
/// ends sooner returns at once (no polling delay).
pub(crate) fn detached<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    progress: Option<&Bound<'_, PyAny>>,
    f: impl FnOnce(&Gathered) -> T + Send,
) -> PyResult<(T, Gathered)> {
    // a stop of an earlier call is not this one's
    stop.store(false, Ordering::SeqCst);
    let seen = Gathered::default();
    let mut interrupted: Option<PyErr> = None;
    let mut shown = (u64::MAX, 0u64, String::new());
    let ended = (Mutex::new(false), Condvar::new());
    let out = std::thread::scope(|s| -> PyResult<T> {
        let h = s.spawn(|| {
            let r = f(&seen);
            if let Ok(mut e) = ended.0.lock() {
                *e = true;
            }
            ended.1.notify_all();
            r
        });
        loop {
            let done = py.detach(|| {
                let e = ended.0.lock().unwrap_or_else(|p| p.into_inner());
                let (e, _) = ended
                    .1
                    .wait_timeout_while(e, Duration::from_millis(50), |e| !*e)
                    .unwrap_or_else(|p| p.into_inner());
                *e
            });
            if done || h.is_finished() {
                break;
            }
            if interrupted.is_some() {
                continue;
            }
            if let Err(e) = py.check_signals() {
                stop.store(true, Ordering::SeqCst);
                interrupted = Some(e);
                continue;
            }
            let (done, total) = seen.now();
            let stage = seen.stage.lock().map(|s| s.clone()).unwrap_or_default();
            // a new stage is told at once (the step check counts its work at its end)
            let now = (done, total, stage);
            if let Some(cb) = progress.filter(|_| now != shown) {
                shown = now.clone();
                // never all of it while the call runs (levels may remain)
                let total = total.max(done.saturating_add(1));
                if let Err(e) = cb.call1((done.min(total - 1), total, now.2)) {
                    stop.store(true, Ordering::SeqCst);
                    interrupted = Some(e);
                }
            }
        }
        h.join()
            .map_err(|_| PyRuntimeError::new_err("the run's thread panicked"))
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    Ok((out?, seen))
}
