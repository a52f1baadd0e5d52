//! The tables of the controller's inputs and outputs.

use super::{enum_from, flag, integer, Field, Kind};
use crate::signals::{DriveEvent, FaultFlags, Inputs, Mode, Outputs, MAX_UNITS};

/// The controller's inputs ([`Inputs`]).
pub static INPUTS: [Field<Inputs>; 26] = [
    field!(
        real,
        "traction_power_request_w",
        "traction_power_request_w",
        "W",
        "Traction power requested at the gearbox inputs, all units, + drive, - brake",
        1,
        |s, _| s.traction_power_request_w
    ),
    field!(
        real,
        "vehicle_speed_mps",
        "vehicle_speed_mps",
        "m/s",
        "Vehicle speed, >= 0",
        1,
        |s, _| s.vehicle_speed_mps
    ),
    field!(
        real,
        "grade_rad",
        "grade_rad",
        "rad",
        "Track grade at the present position, + uphill (route database)",
        1,
        |s, _| s.grade_rad
    ),
    field!(
        real,
        "engine_speed_radps",
        "units.engine_speed_radps",
        "rad/s",
        "Engine crankshaft speed of unit i",
        MAX_UNITS,
        |s, i| s.units[i].engine_speed_radps
    ),
    field!(
        real,
        "mg_speed_radps",
        "units.mg_speed_radps",
        "rad/s",
        "MG shaft (gearbox input) speed of unit i",
        MAX_UNITS,
        |s, i| s.units[i].mg_speed_radps
    ),
    field!(
        bool,
        "engine_running",
        "units.engine_running",
        "Engine of unit i is running",
        MAX_UNITS,
        |s, i| s.units[i].engine_running
    ),
    field!(
        bool,
        "engine_fault",
        "units.engine_fault",
        "Engine of unit i reports a failure",
        MAX_UNITS,
        |s, i| s.units[i].engine_fault
    ),
    field!(
        real,
        "engine_max_power_w",
        "units.engine_max_power_w",
        "W",
        "Engine full-load brake power of unit i at its present speed, >= 0",
        MAX_UNITS,
        |s, i| s.units[i].engine_max_power_w
    ),
    field!(
        real,
        "pto_power_w",
        "units.pto_power_w",
        "W",
        "Mechanical auxiliary (PTO) power on the engine shaft of unit i, >= 0",
        MAX_UNITS,
        |s, i| s.units[i].pto_power_w
    ),
    field!(
        real,
        "mg_max_motor_power_w",
        "units.mg_max_motor_power_w",
        "W",
        "Present maximum MG motor power of unit i (overload and derating included), >= 0",
        MAX_UNITS,
        |s, i| s.units[i].mg_max_motor_power_w
    ),
    field!(
        real,
        "mg_max_generator_power_w",
        "units.mg_max_generator_power_w",
        "W",
        "Present maximum MG generator power magnitude of unit i, >= 0",
        MAX_UNITS,
        |s, i| s.units[i].mg_max_generator_power_w
    ),
    field!(
        real,
        "mg_temperature_k",
        "units.mg_temperature_k",
        "K",
        "MG winding temperature of unit i",
        MAX_UNITS,
        |s, i| s.units[i].mg_temperature_k
    ),
    field!(
        bool,
        "mg_derated",
        "units.mg_derated",
        "MG of unit i is thermally derated",
        MAX_UNITS,
        |s, i| s.units[i].mg_derated
    ),
    field!(
        bool,
        "mg_fault",
        "units.mg_fault",
        "MG or inverter of unit i reports a failure",
        MAX_UNITS,
        |s, i| s.units[i].mg_fault
    ),
    field!(
        real,
        "gearbox_max_power_w",
        "units.gearbox_max_power_w",
        "W",
        "Gearbox input power limit of unit i when driving, >= 0",
        MAX_UNITS,
        |s, i| s.units[i].gearbox_max_power_w
    ),
    field!(
        real,
        "gearbox_min_power_w",
        "units.gearbox_min_power_w",
        "W",
        "Gearbox input power limit of unit i when braking, <= 0",
        MAX_UNITS,
        |s, i| s.units[i].gearbox_min_power_w
    ),
    field!(
        int(u8, 0, u8::MAX),
        "gear",
        "units.gear",
        "Engaged gear of unit i, 0 = neutral, 1..6",
        MAX_UNITS,
        |s, i| s.units[i].gear
    ),
    field!(
        bool,
        "clutch_closed",
        "units.clutch_closed",
        "Clutch between engine and MG of unit i is closed",
        MAX_UNITS,
        |s, i| s.units[i].clutch_closed
    ),
    field!(
        real,
        "battery_soc",
        "batteries.soc",
        "",
        "State of charge of battery i, fraction 0..1",
        MAX_UNITS,
        |s, i| s.batteries[i].soc
    ),
    field!(
        real,
        "battery_voltage_v",
        "batteries.voltage_v",
        "V",
        "Terminal voltage of battery i",
        MAX_UNITS,
        |s, i| s.batteries[i].voltage_v
    ),
    field!(
        real,
        "battery_current_a",
        "batteries.current_a",
        "A",
        "Terminal current of battery i, + discharging",
        MAX_UNITS,
        |s, i| s.batteries[i].current_a
    ),
    field!(
        real,
        "battery_max_discharge_current_a",
        "batteries.max_discharge_current_a",
        "A",
        "Present maximum discharge current of battery i, >= 0",
        MAX_UNITS,
        |s, i| s.batteries[i].max_discharge_current_a
    ),
    field!(
        real,
        "battery_max_charge_current_a",
        "batteries.max_charge_current_a",
        "A",
        "Present maximum charge current magnitude of battery i, >= 0",
        MAX_UNITS,
        |s, i| s.batteries[i].max_charge_current_a
    ),
    field!(
        bool,
        "battery_connected",
        "batteries.connected",
        "Main contactor of battery i closed",
        MAX_UNITS,
        |s, i| s.batteries[i].connected
    ),
    field!(
        bool,
        "battery_fault",
        "batteries.fault",
        "Battery management system of battery i reports a failure",
        MAX_UNITS,
        |s, i| s.batteries[i].fault
    ),
    field!(
        real,
        "battery_aux_power_w",
        "batteries.aux_power_w",
        "W",
        "Electric auxiliary power on the DC link of battery i, >= 0",
        MAX_UNITS,
        |s, i| s.batteries[i].aux_power_w
    ),
];

/// The controller's outputs ([`Outputs`]): the commands first (see
/// [`super::is_command`]), then the mode, faults and diagnostics.
pub static OUTPUTS: [Field<Outputs>; 22] = [
    field!(
        real,
        "engine_power_w",
        "units.engine_power_w",
        "W",
        "Engine gross brake power demand of unit i (PTO included), >= 0",
        MAX_UNITS,
        |s, i| s.units[i].engine_power_w
    ),
    field!(
        real,
        "mg_power_w",
        "units.mg_power_w",
        "W",
        "MG mechanical power demand of unit i, + motor, - generator",
        MAX_UNITS,
        |s, i| s.units[i].mg_power_w
    ),
    field!(
        bool,
        "engine_on",
        "units.engine_on",
        "Engine of unit i requested to run",
        MAX_UNITS,
        |s, i| s.units[i].engine_on
    ),
    field!(
        bool,
        "clutch_closed_request",
        "units.clutch_closed",
        "Clutch between engine and MG of unit i requested closed",
        MAX_UNITS,
        |s, i| s.units[i].clutch_closed
    ),
    field!(
        int(u8, 0, u8::MAX),
        "gear_request",
        "units.gear_request",
        "Requested gear of unit i, 0 = neutral, 1..6",
        MAX_UNITS,
        |s, i| s.units[i].gear_request
    ),
    field!(
        real,
        "friction_brake_power_w",
        "friction_brake_power_w",
        "W",
        "Braking power the electric path cannot take, for the friction brakes, >= 0",
        1,
        |s, _| s.friction_brake_power_w
    ),
    field!(
        real,
        "propelling_demand_w",
        "propelling_demand_w",
        "W",
        "Propelling demand P_D of this step (eq. 21)",
        1,
        |s, _| s.propelling_demand_w
    ),
    Field {
        name: "mode",
        path: "mode",
        unit: "",
        description: "Operation mode: 0 pure_ice, 1 combined, 2 pure_electric, 3 charge, \
                      4 recuperation, 5 normal_halt, 6 halt_charge, 7 start_stop, 8 safe",
        kind: Kind::Integer,
        count: 1,
        get: |s, _| s.mode.index() as f64,
        set: |s, _, v| {
            s.mode = enum_from(&Mode::ALL, v)?;
            Ok(())
        },
    },
    Field {
        name: "drive_event",
        path: "drive_event",
        unit: "",
        description: "Drive event: 0 halt, 1 acceleration, 2 cruising, 3 deceleration",
        kind: Kind::Integer,
        count: 1,
        get: |s, _| s.drive_event.index() as f64,
        set: |s, _, v| {
            s.drive_event = enum_from(&DriveEvent::ALL, v)?;
            Ok(())
        },
    },
    Field {
        name: "faults",
        path: "faults",
        unit: "",
        description: "Fault flags raised this step, a bit set (pma_core::signals::FaultFlags)",
        kind: Kind::Integer,
        count: 1,
        get: |s, _| f64::from(s.faults.0),
        set: |s, _, v| {
            s.faults = FaultFlags(integer(v, 0.0, f64::from(i32::MAX))? as u32);
            Ok(())
        },
    },
    field!(
        real,
        "psi",
        "diagnostics.psi",
        "",
        "Chosen power split ratio psi = P_ICE / P_D (eq. 21)",
        1,
        |s, _| s.diagnostics.psi
    ),
    field!(
        real,
        "psi_min",
        "diagnostics.psi_min",
        "",
        "Lower end of the feasible split range",
        1,
        |s, _| s.diagnostics.psi_min
    ),
    field!(
        real,
        "psi_max",
        "diagnostics.psi_max",
        "",
        "Upper end of the feasible split range",
        1,
        |s, _| s.diagnostics.psi_max
    ),
    field!(
        real,
        "omega_max",
        "diagnostics.omega_max",
        "",
        "Best power supply efficiency Omega_max (eqs. 23, 27)",
        1,
        |s, _| s.diagnostics.omega_max
    ),
    field!(
        real,
        "charge_factor",
        "diagnostics.charge_factor",
        "",
        "Energy-cost-equivalent charge factor (eqs. 28-31)",
        1,
        |s, _| s.diagnostics.charge_factor
    ),
    field!(
        real,
        "soc_rec_calc",
        "diagnostics.soc_rec_calc",
        "",
        "Predicted recuperated SOC (eq. 32), fraction",
        1,
        |s, _| s.diagnostics.soc_rec_calc
    ),
    field!(
        real,
        "f_rec",
        "diagnostics.f_rec",
        "",
        "Recuperation correction factor F_Rec (eq. 33)",
        1,
        |s, _| s.diagnostics.f_rec
    ),
    field!(
        bool,
        "charge_trigger",
        "diagnostics.charge_trigger",
        "SOC control charge trigger active",
        1,
        |s, _| s.diagnostics.charge_trigger
    ),
    field!(
        int(u16, 0, u16::MAX),
        "candidates",
        "diagnostics.candidates",
        "Number of candidate splits evaluated this step",
        1,
        |s, _| s.diagnostics.candidates
    ),
    field!(
        real,
        "traction_power_w",
        "diagnostics.traction_power_w",
        "W",
        "Traction the commanded split delivers at the gearbox inputs",
        1,
        |s, _| s.diagnostics.traction_power_w
    ),
    field!(
        real,
        "battery_power_w",
        "diagnostics.battery_power_w",
        "W",
        "Battery terminal power the controller predicts, all batteries, + discharging",
        1,
        |s, _| s.diagnostics.battery_power_w
    ),
    field!(
        real,
        "fuel_power_w",
        "diagnostics.fuel_power_w",
        "W",
        "Fuel power the controller predicts for the commanded split",
        1,
        |s, _| s.diagnostics.fuel_power_w
    ),
];
