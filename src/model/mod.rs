//! The hexapod model of `docs/MODEL.md`, in f64, one module per equation group.
//! This is the reference every backend is compared with: it favours clarity
//! (nalgebra, one function per equation) over speed.

pub mod config;
pub mod control;
pub mod dynamics;
pub(crate) mod engine_params;
pub mod events;
pub mod forces;
pub mod gait;
pub mod indices;
pub mod keys;
pub mod kinematics;
pub mod params;
pub mod stability;
pub mod state;
pub mod validate;

/// Number of legs.
pub const N_LEGS: usize = 6;
/// Gravity, m/s² (docs/MODEL.md §2).
pub(crate) const G: f64 = 9.81;

/// row(i) = i mod 3 (0 front, 2 rear).
pub fn row(i: usize) -> usize {
    i % 3
}

/// side(i) = i div 3 (0 left, 1 right).
pub(crate) fn side(i: usize) -> usize {
    i / 3
}
