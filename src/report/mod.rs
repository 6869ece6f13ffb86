//! Human-readable output: aligned tables (and, elsewhere in this module, figures and reports).

pub mod figures;
pub mod format;
pub mod output;
pub mod paper;
pub mod plot;
pub mod table;
pub mod trajectories;
