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

pub mod signals;
#[cfg(feature = "serde")]
pub mod wire;
