//! Baseline strategies in the same harness as the PMA (publication §1.2,
//! DESIGN §7): `ecms` (constant equivalence factor, tuned non-causally to
//! sustain charge), `aecms` (causal, SOC-feedback adapted factor) and `dp`
//! (dynamic programming over SOC: the global optimum, non-causal), plus the
//! `compare` table of all strategies.
//!
//! * [`dp`]: the generic DP algorithm (backward recursion with interpolated
//!   cost-to-go, forward pass), independent of the vehicle.

pub mod compare;
pub mod dp;
pub mod dp_strategy;
pub mod ecms;
pub mod equivalence;
pub mod harness;
pub mod plant_model;
pub mod quasi_static;
pub mod run;
