//! # pma-core
//!
//! The causal, optimisation-based power management algorithm (PMA) of Schalk &
//! Aschemann (Energies 2017, "A Causal and Real-Time Capable Power Management
//! Algorithm for Off-Highway Hybrid Propulsion Systems") as a `#![no_std]`,
//! allocation-free, panic-free, fixed-step controller.
//!
//! Sign conventions and units of every signal: [`signals`].
#![no_std]
#![forbid(unsafe_code)]

pub mod charge_factor;
pub mod corrected_fuel;
pub mod distribution;
pub mod drive_event;
pub mod efficiency;
pub mod faults;
pub mod gear;
pub mod interp;
pub mod modes;
pub mod params;
mod pma;
pub mod power_vector;
pub mod signals;
pub mod soc_control;
pub mod split;
pub mod tables;

pub use pma::Pma;
#[cfg(feature = "serde")]
pub mod wire;
