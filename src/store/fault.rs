//! Fault injection for tests: `HEXSWEEP_FAULT=<point>[:N]` stops the process
//! at a named point of the store (the N-th time it is reached), so that the
//! kill windows are tested at named points, not by timing.
//! `HEXSWEEP_PAUSE=<point>:<file>` pauses it there instead: the process
//! creates `<file>` and waits until the test removes it (what the test does
//! meanwhile, such as removing the folder's lock, happens at that point).
//!
//! Both exist only with the cargo feature `fault-injection`, which `cargo
//! test` turns on (a dev-dependency of the crate on itself): the release
//! binary and the Python extension ignore the variables, and `fault` is an
//! empty function there.

#[cfg(feature = "fault-injection")]
use std::sync::atomic::{AtomicUsize, Ordering};

/// Whether this build injects faults (the `fault-injection` feature: the
/// tests' build only).
pub const ENABLED: bool = cfg!(feature = "fault-injection");

/// The environment variable naming a fault-injection point.
#[cfg(feature = "fault-injection")]
pub(crate) const FAULT_VAR: &str = "HEXSWEEP_FAULT";

/// The environment variable naming a point to pause at, and its file.
#[cfg(feature = "fault-injection")]
pub(crate) const PAUSE_VAR: &str = "HEXSWEEP_PAUSE";

/// Aborts the process (as abruptly as a kill) when `HEXSWEEP_FAULT` names
/// `point` (`point` or `point:N`, the N-th time it is reached; N from 1);
/// pauses it when `HEXSWEEP_PAUSE` names it (`pause`).
#[cfg(feature = "fault-injection")]
pub fn fault(point: &str) {
    static HITS: AtomicUsize = AtomicUsize::new(0);
    pause(point);
    let Ok(spec) = std::env::var(FAULT_VAR) else {
        return;
    };
    let (name, nth) = match spec.split_once(':') {
        Some((n, k)) => (n.to_string(), k.parse::<usize>().unwrap_or(1)),
        None => (spec.clone(), 1),
    };
    if name != point {
        return;
    }
    let hit = HITS.fetch_add(1, Ordering::SeqCst) + 1;
    if hit == nth {
        eprintln!("{FAULT_VAR}: aborting at {point} (hit {hit})");
        std::process::abort();
    }
}

/// Without the `fault-injection` feature: nothing (the variables are ignored).
#[cfg(not(feature = "fault-injection"))]
#[inline(always)]
pub fn fault(_point: &str) {}

/// With `HEXSWEEP_PAUSE=<point>:<file>` naming `point`: creates `<file>`
/// and waits (at most 5 minutes) until it is removed, the first time the
/// point is reached.
#[cfg(feature = "fault-injection")]
fn pause(point: &str) {
    static DONE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    let Ok(spec) = std::env::var(PAUSE_VAR) else {
        return;
    };
    let Some((name, file)) = spec.split_once(':') else {
        return;
    };
    if name != point || DONE.swap(true, Ordering::SeqCst) {
        return;
    }
    let file = std::path::Path::new(file);
    if std::fs::write(file, std::process::id().to_string()).is_err() {
        return;
    }
    let t = std::time::Instant::now();
    while file.exists() && t.elapsed() < std::time::Duration::from_secs(300) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}
