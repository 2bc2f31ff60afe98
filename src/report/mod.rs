//! What a person sees: plot primitives (`plot`), the paper's figures
//! (`figures`) and simulation traces (`trace`).

pub mod figures;
pub mod plot;
pub mod trace;
