//! What to run: the `[sweep]` definition and its points (`def`), the
//! estimate of a run's time (`estimate`), the step-size check and
//! `sim.dt = "auto"` (`step_check`), and the f32 spot checks (`verify`).

pub mod def;
pub mod estimate;
pub mod step_check;
pub mod verify;
