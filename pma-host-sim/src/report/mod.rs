//! The reports of DESIGN §7: run summaries (JSON), time series (CSV), plots
//! (SVG) and the output files they go to. Nothing here runs a simulation;
//! every other layer may use these types.

pub mod output;
pub mod plots;
pub mod series;
pub mod summary;
pub mod trace;
