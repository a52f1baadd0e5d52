//! # pma-plant
//!
//! Std physics of the hybrid power units, the vehicle, the driver and the
//! track that the controller is tested against (Schalk & Aschemann 2017,
//! §3.1 and §2.2; DESIGN §5, §6). It knows nothing of `pma-core` (DESIGN §2);
//! its sign conventions are those of `pma-core::signals`: mechanical power +
//! drives the gearbox input; engine power is gross brake power incl. PTO,
//! `>= 0`; MG + motor / − generator, motor `Pe = P/η`, generator `Pe = P·η`;
//! battery current + discharging; electric auxiliaries load the DC link. SI
//! units, SOC a fraction.
//!
//! ## Modules (physical parts)
//! [`vehicle`] (eqs. 1, 2), [`engine`] (3, 4), [`auxiliaries`] (PTO Fig. 4b,
//! electric aux), [`clutch`], [`gearbox`] (5, 6), [`torque_converter`] (7, 8),
//! [`motor_generator`] (9–11), [`battery`] (12–16), [`shaft`] (power ↔
//! torque), [`power_unit`], [`train`] (the coupled step, by stage), [`energy`]
//! (ledger), [`track`], [`schedule`] (timetable, drive profile), [`driver`],
//! [`config`] (presets, TOML), [`faults`], [`reference_drive`] (the plant's
//! own pure-ICE command for its tests), [`table`], [`bisection`],
//! [`toml_error`] (one-line TOML errors).
//!
//! ## API
//! * [`TrainConfig`]: `PRESETS`, `preset`, `from_toml_str(text, source)`,
//!   `from_file`, `to_toml_string`, `validate`; [`Topology`] =
//!   `BatteryPerUnit | SharedBattery | OneEngineRemoved | Diesel`.
//! * [`Train`]: `new(cfg, soc0)`, `step(dt_s, &TrainCommand, grade_rad)`,
//!   `measurements()`, the allocation-free `measurements_into(&mut _)` and
//!   `measurements_ref()` (no copy),
//!   `energy()`, `speed_mps()`, `position_m()`, `time_s()`, `fuel_kg()`,
//!   `fuel_l()`, `gearbox_input_power_for_wheel_force(force_n)` and its inverse
//!   `wheel_force_for_gearbox_input_power(power_w)`; initial conditions
//!   `set_engines_running()`, `set_speed_mps()`; fault injection
//!   `set_engine_fault`, `set_mg_fault`, `set_battery_fault`,
//!   `set_mg_cooling_factor`, `set_aux_load_factor`.
//! * [`TrainCommand`]: per-unit [`UnitCommand`]s, `friction_brake_power_w` (at
//!   the wheels, converted with `P / max(v, 1 m/s)`) and
//!   `friction_brake_force_n` (the driver's holding/halting brake).
//! * [`UnitMeasurements`]: speeds (engine, MG, turbine), engine state and
//!   limits (`engine_max_power_w`, `engine_max_power_at_mg_speed_w`: what the
//!   engine could give with the clutch closed now; `pto_power_w` with
//!   `aux_generator_shaft_power_w` inside it for the diesel), MG limits,
//!   temperature and electric power, gearbox power limits, `fuel_rate_kgps`,
//!   the last sub-step's `engine_operating_point` and `mg_operating_point`
//!   (speed, torque: where the fuel and loss maps were read) and the
//!   saturation flags `engine_saturated`, `mg_saturated`,
//!   `gearbox_saturated`, `clutch_overridden`, `gear_invalid`;
//!   [`TrainMeasurements`]: time, speed, position, `acceleration_mps2`,
//!   `wheel_force_n`, `friction_brake_force_n`, `saturated`,
//!   `saturated_steps`; [`BatteryMeasurements`]: SOC, voltages, current, the
//!   current and DC power limits, `resistance_ohm`, `saturated`.
//! * [`Track`]: `EMBEDDED`, `embedded`, `from_toml_str`, `from_file`,
//!   `to_toml_string`, `validate`, `grade_rad`, `altitude_m`,
//!   `speed_limit_mps`, `length_m`; errors are [`TrackError`] (file, entry, rule).
//! * [`schedule`]: [`Capability`] (planning model), [`BrakingStyle`],
//!   [`Timetable`] (`new(track, &conventional_capability)`,
//!   `for_track(track, cfg)`, `journey_time_s`), [`DriveProfile`]
//!   (`new(track, &timetable, &capability, style)`).
//! * [`Driver`]: `new(track, &timetable, profile, &capability)`,
//!   `step(dt_s, position_m, speed_mps, grade_rad) -> DriverOutput` (wheel
//!   force request, holding brake, phase), `manual_wheel_force_n(notch,
//!   speed)` (driver-controlled traction into the same wheel-force path),
//!   `speed_limit_violations()`, `finished()`, `run_times_s()`.
//!
//! ```
//! use pma_plant::{Train, TrainCommand, TrainConfig, UnitCommand};
//! let cfg = TrainConfig::preset("vt642-hybrid").unwrap();
//! let mut train = Train::new(&cfg, 0.55)?;
//! train.set_engines_running();
//! let mut cmd = TrainCommand::idle(train.unit_count());
//! for c in cmd.units.iter_mut() {
//!     *c = UnitCommand { engine_on: true, engine_power_w: 0.0, mg_power_w: 50e3, clutch_closed: false, gear: 1 };
//! }
//! for _ in 0..500 {
//!     train.step(0.01, &cmd, 0.0);
//! }
//! assert!(train.speed_mps() > 0.0);
//! assert!(train.energy().relative_error() < 1e-9);
//! # Ok::<(), pma_plant::ConfigError>(())
//! ```

pub mod auxiliaries;
pub mod battery;
pub mod bisection;
pub mod check;
pub mod clutch;
pub mod config;
pub mod driver;
pub mod energy;
pub mod engine;
pub mod faults;
pub mod gearbox;
pub mod motor_generator;
pub mod power_unit;
pub mod reference_drive;
pub mod schedule;
pub mod shaft;
pub mod table;
pub mod toml_error;
pub mod torque_converter;
pub mod track;
pub mod train;
pub mod vehicle;

pub use config::{ConfigError, PowerUnitConfig, Topology, TrainConfig};
pub use driver::{Driver, DriverOutput, DriverPhase};
pub use energy::EnergyLedger;
pub use power_unit::{UnitCommand, UnitMeasurements};
pub use schedule::{BrakingStyle, Capability, DriveProfile, Timetable};
pub use track::{AltitudePoint, SegmentCache, SpeedLimit, Stop, Track, TrackError};
pub use train::{BatteryMeasurements, RequestHint, Train, TrainCommand, TrainMeasurements};
