//! # pma-fmu
//!
//! FMI 2.0 co-simulation FMUs of the PMA and of its plant, as one shared
//! library with a hand-written C API ([`api`]):
//!
//! * `pma.fmu` — the `pma-core` controller ([`controller`]): every field of
//!   `Inputs` an input, every field of `Outputs` an output, every controller
//!   parameter a parameter (validated at `fmi2ExitInitializationMode`); a
//!   `fmi2DoStep` of n·Ts runs n controller steps.
//! * `pma_plant.fmu` — the `pma-plant` train with its driver on a track
//!   ([`plant`]): the controller's commands in, its measurements out, under
//!   the same names, plus position, speed, SOC and fuel.
//!
//! Names, units, descriptions and types come from
//! [`pma_core::fields`]; [`variables`] lays them out and
//! [`model_description`] writes `modelDescription.xml` with a GUID tied to
//! this build. `cargo xtask fmu` builds both FMUs, `cargo xtask fmu --check`
//! validates them with FMPy and runs them in a closed loop against
//! `pma-host-sim run`.

pub mod api;
pub mod controller;
pub mod instance;
pub mod model_description;
pub mod plant;
pub mod types;
pub mod variables;
