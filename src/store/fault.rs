//! Fault injection for tests: `HEXSWEEP_FAULT=<point>[:N]` stops the process
//! at a named point of the store (the N-th time it is reached), so that the
//! kill windows are tested at named points, not by timing.

use std::sync::atomic::{AtomicUsize, Ordering};

/// The environment variable naming a fault-injection point.
pub(crate) const FAULT_VAR: &str = "HEXSWEEP_FAULT";

/// Aborts the process (as abruptly as a kill) when `HEXSWEEP_FAULT` names
/// `point` (`point` or `point:N`, the N-th time it is reached; N from 1).
pub fn fault(point: &str) {
    static HITS: AtomicUsize = AtomicUsize::new(0);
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
