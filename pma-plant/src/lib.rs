//! # pma-plant
//!
//! Std physics of the hybrid power units, the vehicle, the driver and the
//! track that the controller is tested against. It knows nothing of
//! `pma-core` (DESIGN §2); its sign conventions are those of
//! `pma-core::signals` (mechanical power + drives the gearbox input; engine
//! power is gross brake power incl. PTO, `>= 0`; MG + motor / − generator;
//! battery current + discharging; electric auxiliaries load the DC link).

pub mod auxiliaries;
pub mod battery;
pub mod clutch;
pub mod config;
pub mod driver;
pub mod energy;
pub mod engine;
pub mod gearbox;
pub mod motor_generator;
pub mod power_unit;
pub mod reference_drive;
pub mod schedule;
pub mod table;
pub mod torque_converter;
pub mod track;
pub mod train;
pub mod vehicle;

pub use config::{ConfigError, PowerUnitConfig, Topology, TrainConfig};
pub use driver::{Driver, DriverOutput, DriverPhase};
pub use energy::EnergyLedger;
pub use power_unit::{UnitCommand, UnitMeasurements};
pub use schedule::{BrakingStyle, Capability, DriveProfile, Timetable};
pub use track::{AltitudePoint, SpeedLimit, Stop, Track, TrackError};
pub use train::{BatteryMeasurements, Train, TrainCommand, TrainMeasurements};
