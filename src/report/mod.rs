//! What a person sees: plot primitives (`plot`), the paper's figures
//! (`figures`, with Fig. 1 from `animate`'s geometry), simulation traces
//! (`trace`), the robot walking (`animate`: GIF, filmstrip), and the
//! Pareto figure of a sweep (`pareto`).

pub mod animate;
pub mod collect;
pub mod figures;
pub mod outputs;
pub mod pareto;
pub mod plot;

pub mod sweep_plots;
pub mod trace;
