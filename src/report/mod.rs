//! What a person sees: plot primitives (`plot`), the paper's figures
//! (`figures`, with Fig. 1 from `animate`'s geometry), simulation traces
//! (`trace`), and the robot walking (`animate`: GIF, filmstrip).

pub mod animate;
pub mod figures;
pub mod plot;
pub mod progress;
pub mod sweep_plots;
pub mod trace;
