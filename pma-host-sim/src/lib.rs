//! # pma-host-sim
//!
//! Joins `pma-core` and `pma-plant` in a fixed-step closed loop.
