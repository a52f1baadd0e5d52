//! The two translations between plant and controller: plant measurements →
//! the controller's [`Inputs`], and the controller's [`Outputs`] → the plant's
//! [`TrainCommand`]. Both are plain field copies (f64 ↔ f32); the sign and unit
//! conventions of the plant and of [`pma_core::signals`] are the same (battery
//! current positive when discharging, MG power positive in motor mode, engine
//! power gross brake power including the PTO), so nothing is converted here,
//! with two documented choices:
//!
//! * **Engine limit**: the controller's `engine_max_power_w` is the plant's
//!   `engine_max_power_at_mg_speed_w` (what the engine can deliver with the
//!   clutch closed at the present gearbox input speed, which is what a split
//!   decides) while the train moves, and the full-load power at the engine's
//!   own speed at standstill (where a closed clutch in neutral brings the MG
//!   to the engine's speed). See [`engine_limit_w`].
//! * **Friction brake**: the controller's `friction_brake_power_w` is the
//!   braking power the electric path cannot take, on the scale of the
//!   traction request (gearbox input); the plant applies it at the wheels.
//!   The difference is the driveline loss on that share (≤ 8 %); the driver's
//!   speed control absorbs it.

use pma_core::signals::{BatteryInputs, Inputs, Outputs, UnitInputs, MAX_UNITS};
use pma_plant::{TrainCommand, TrainMeasurements, UnitCommand, UnitMeasurements};

/// The controller's inputs for this step: every unit's and battery's sensor
/// values and present limits, the traction power request at the gearbox
/// inputs (W, summed over the units, + drive, − brake) and the track grade at
/// the train's present position (rad, + uphill; the route database's value).
///
/// Units and batteries beyond [`MAX_UNITS`] are not representable; the
/// calibration refuses such trains before a run starts
/// ([`crate::calibration::params_for`]).
pub fn inputs_from_measurements(
    m: &TrainMeasurements,
    traction_request_w: f64,
    grade_rad: f64,
) -> Inputs {
    let mut inputs = Inputs::default();
    inputs_into(m, traction_request_w, grade_rad, &mut inputs);
    inputs
}

/// [`inputs_from_measurements`] written into `inputs` (every field; the
/// entries beyond the train's units and batteries become the defaults), so
/// that the closed loop fills the controller's record in place.
#[inline]
pub fn inputs_into(
    m: &TrainMeasurements,
    traction_request_w: f64,
    grade_rad: f64,
    inputs: &mut Inputs,
) {
    inputs_into_configured(m, traction_request_w, grade_rad, inputs);
    for dst in inputs.units.iter_mut().skip(m.units.len()) {
        *dst = UnitInputs::default();
    }
    for dst in inputs.batteries.iter_mut().skip(m.batteries.len()) {
        *dst = BatteryInputs::default();
    }
}

/// [`inputs_into`] without the entries beyond the train's units and
/// batteries, which are left as they are: for a record whose entries there
/// already are the defaults and stay so (the controller's stages touch only
/// the configured units and batteries), so every field ends as
/// [`inputs_into`] writes it.
#[inline]
pub fn inputs_into_configured(
    m: &TrainMeasurements,
    traction_request_w: f64,
    grade_rad: f64,
    inputs: &mut Inputs,
) {
    inputs.traction_power_request_w = traction_request_w as f32;
    inputs.vehicle_speed_mps = m.speed_mps as f32;
    inputs.grade_rad = grade_rad as f32;
    for (dst, u) in inputs.units.iter_mut().zip(m.units.iter()) {
        *dst = UnitInputs {
            engine_speed_radps: u.engine_speed_radps as f32,
            mg_speed_radps: u.mg_speed_radps as f32,
            engine_running: u.engine_running,
            engine_fault: u.engine_fault,
            engine_max_power_w: engine_limit_w(m, u) as f32,
            pto_power_w: u.pto_power_w as f32,
            mg_max_motor_power_w: u.mg_max_motor_power_w as f32,
            mg_max_generator_power_w: u.mg_max_generator_power_w as f32,
            mg_temperature_k: u.mg_temperature_k as f32,
            mg_derated: u.mg_derated,
            mg_fault: u.mg_fault,
            gearbox_max_power_w: u.gearbox_max_power_w as f32,
            gearbox_min_power_w: u.gearbox_min_power_w as f32,
            gear: u.gear,
            clutch_closed: u.clutch_closed,
        };
    }
    for (dst, b) in inputs.batteries.iter_mut().zip(m.batteries.iter()) {
        *dst = BatteryInputs {
            soc: b.soc as f32,
            voltage_v: b.voltage_v as f32,
            current_a: b.current_a as f32,
            max_discharge_current_a: b.max_discharge_current_a as f32,
            max_charge_current_a: b.max_charge_current_a as f32,
            connected: b.connected,
            fault: b.fault,
            aux_power_w: b.aux_power_w as f32,
        };
    }
}

/// Speed below which the train counts as standing for [`engine_limit_w`], m/s.
pub const STANDSTILL_MPS: f64 = 0.1;

/// The engine power limit the controller is given (and checked against), W.
pub fn engine_limit_w(m: &TrainMeasurements, u: &UnitMeasurements) -> f64 {
    if m.speed_mps < STANDSTILL_MPS {
        u.engine_max_power_w
    } else {
        u.engine_max_power_at_mg_speed_w
    }
}

/// The plant command for the controller's outputs, for a train of `units`
/// power units (`units <= MAX_UNITS`).
pub fn command_from_outputs(o: &Outputs, units: usize) -> TrainCommand {
    let mut cmd = TrainCommand::default();
    command_into(o, units, &mut cmd);
    cmd
}

/// [`command_from_outputs`] written into `cmd` (its vector reused: no
/// allocation once it has held `units` entries).
#[inline]
pub fn command_into(o: &Outputs, units: usize, cmd: &mut TrainCommand) {
    cmd.units.clear();
    cmd.units.extend(
        o.units
            .iter()
            .take(units.min(MAX_UNITS))
            .map(|u| UnitCommand {
                engine_on: u.engine_on,
                engine_power_w: f64::from(u.engine_power_w),
                mg_power_w: f64::from(u.mg_power_w),
                clutch_closed: u.clutch_closed,
                gear: u.gear_request,
            }),
    );
    cmd.friction_brake_power_w = f64::from(o.friction_brake_power_w);
    cmd.friction_brake_force_n = 0.0;
}
