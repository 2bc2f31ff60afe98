//! `serve(dir)`: the server of `hexsweep serve` on a thread of its own
//! (the library's `serve_folder`: the folder verified before it listens,
//! loopback by default, read-only); the returned `Server` holds the URL
//! and stops it within a second.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::thread::JoinHandle;

use crate::errors::run_err;

type Serving = JoinHandle<Result<(), hexsweep::Error>>;

/// A running server: its `url`; `stop()` ends it.
#[pyclass(module = "hexsweep._native")]
pub struct Server {
    url: String,
    stop: Arc<AtomicBool>,
    thread: Option<Serving>,
}

#[pymethods]
impl Server {
    /// The page's address, `http://127.0.0.1:PORT/`.
    #[getter]
    fn url(&self) -> String {
        self.url.clone()
    }

    /// Whether it still serves.
    #[getter]
    fn running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the server (within a second) and waits for it; a second call
    /// does nothing.
    fn stop(&mut self, py: Python<'_>) -> PyResult<()> {
        self.stop.store(true, Ordering::Relaxed);
        match self.thread.take() {
            Some(t) => joined(py, t),
            None => Ok(()),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// The server thread's end: its error, or a panic, as Python's.
fn joined(py: Python<'_>, t: Serving) -> PyResult<()> {
    match py.detach(|| t.join()) {
        Ok(r) => r.map_err(run_err),
        Err(_) => Err(PyRuntimeError::new_err("the server's thread panicked")),
    }
}

/// The address `host` names (127.0.0.1 when None).
fn host_of(host: Option<String>) -> PyResult<IpAddr> {
    match host {
        None => Ok(IpAddr::from([127, 0, 0, 1])),
        Some(h) => h.parse().map_err(|_| {
            crate::errors::ConfigError::new_err(format!(
                "host = {h:?}: not an IP address (e.g. 127.0.0.1 or ::1)"
            ))
        }),
    }
}

/// Serves the sweep folder `dir` (finished, or a sweep's in progress) on
/// `host` (127.0.0.1) and `port` (0: a free one) until `stop()`; returns
/// once it listens, or raises what refused the folder or the address.
#[pyfunction]
#[pyo3(signature = (dir, port = 0, host = None))]
pub fn serve(py: Python<'_>, dir: PathBuf, port: u16, host: Option<String>) -> PyResult<Server> {
    let mut opts = hexsweep::ServeOptions::new(dir);
    opts.host = host_of(host)?;
    opts.port = port;
    start(py, opts)
}

/// Serves the rows of a run in memory (`csv`: results.csv's columns, the
/// header first) under the name `label`, their robots traced from
/// `config` with each row's swept `keys` and step.
#[pyfunction]
#[pyo3(signature = (csv, config, keys, backend, label, port = 0, host = None))]
#[allow(clippy::too_many_arguments)]
pub fn serve_frame(
    py: Python<'_>,
    csv: String,
    config: &crate::config::NativeConfig,
    keys: Vec<String>,
    backend: String,
    label: String,
    port: u16,
    host: Option<String>,
) -> PyResult<Server> {
    let mut opts = hexsweep::ServeOptions::new(PathBuf::from(label));
    opts.host = host_of(host)?;
    opts.port = port;
    opts.memory = Some(hexsweep::ServeMemory {
        csv,
        config: config.cfg.clone(),
        keys,
        backend,
    });
    start(py, opts)
}

/// Starts the server of `opts` on a thread of its own and waits (the GIL
/// released) until it listens.
fn start(py: Python<'_>, opts: hexsweep::ServeOptions) -> PyResult<Server> {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel::<SocketAddr>();
    let flag = stop.clone();
    let thread = std::thread::spawn(move || {
        hexsweep::serve_folder(&opts, flag, |addr| {
            let _ = tx.send(addr);
        })
    });
    match py.detach(move || rx.recv()) {
        Ok(addr) => Ok(Server {
            url: format!("http://{addr}/"),
            stop,
            thread: Some(thread),
        }),
        // the thread ended before it listened: its error
        Err(_) => {
            joined(py, thread)?;
            Err(PyRuntimeError::new_err(
                "the server ended before it listened",
            ))
        }
    }
}
