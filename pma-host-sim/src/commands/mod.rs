//! One module per subcommand of `pma-host-sim` (the top layer): each reads
//! its [`crate::cli`] arguments, calls the library below, and prints or
//! writes the reports. `main.rs` parses the command line and dispatches here.

pub mod case_study;
pub mod compare;
pub mod fit_battery;
pub mod params;
pub mod pil;
pub mod run;
pub mod sweep;
pub mod tracks;
pub mod vehicles;
