//! What to run: the `[sweep]` definition (`def`), its points (`points`,
//! `points_csv`), the validated batch (`expand`), ranking (`tune`), the
//! estimate of a run's time (`estimate`), how each row's step is chosen
//! (`policy`: a fixed `sim.dt`, or `sim.dt = "auto"`'s ladder in `refine`,
//! its tally in `tally`), the one comparison of three steps (`trend`), the
//! sampled step-size check (`step_check`), and the f32 spot checks
//! (`verify`).

pub mod checks;
pub mod def;
pub mod estimate;
pub mod expand;
pub mod job;
pub mod plan;
pub mod points;
pub mod points_csv;
pub mod policy;
pub mod refine;
pub mod step_check;
pub mod tally;
pub mod trend;
pub mod tune;
pub mod verify;

#[cfg(test)]
mod tests;
