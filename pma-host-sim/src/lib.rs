//! # pma-host-sim
//!
//! Joins `pma-core` and `pma-plant` in a fixed-step closed loop.

pub mod baselines;
pub mod plots;
pub mod series;
pub mod summary;
