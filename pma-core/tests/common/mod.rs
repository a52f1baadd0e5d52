//! Shared helpers of the integration tests: a nominal, self-consistent set
//! of inputs for the case study (two units, battery per unit).
#![allow(dead_code)]

use pma_core::maps::Maps;
use pma_core::params::{Params, ValidParams};
use pma_core::signals::{BatteryInputs, Inputs, UnitInputs, MAX_UNITS};

/// The preset's component maps (what `Params::vt642()` holds).
pub const VT: Maps = Maps::vt642();

/// Cell OCV of the preset's maps, V.
pub fn cell_ocv_v(soc: f32) -> f32 {
    VT.cell_ocv_at_v(soc)
}

pub const RPM: f32 = core::f32::consts::PI / 30.0;

pub fn params() -> ValidParams {
    Params::vt642().validate().unwrap()
}

/// Two running, healthy units at `v_mps` in a fitting gear, batteries at `soc`
/// (terminal voltage consistent with zero current).
pub fn nominal(v_mps: f32, request_w: f32, soc: f32) -> Inputs {
    let p = Params::vt642();
    let shaft = if v_mps > 0.5 {
        // gear chosen like the selector would roughly: keep 1200..1750 rpm
        let mut w = 0.0;
        for g in 0..6 {
            w = v_mps * p.differential_ratio / p.wheel_radius_m * p.gear_ratios[g];
            if w < 1600.0 * RPM {
                break;
            }
        }
        w.max(p.engine_idle_speed_radps)
    } else {
        p.engine_idle_speed_radps
    };
    let u = UnitInputs {
        engine_speed_radps: shaft,
        mg_speed_radps: shaft,
        engine_running: true,
        engine_fault: false,
        engine_max_power_w: 350e3,
        pto_power_w: 10e3,
        mg_max_motor_power_w: 300e3,
        mg_max_generator_power_w: 300e3,
        mg_temperature_k: 330.0,
        mg_derated: false,
        mg_fault: false,
        gearbox_max_power_w: 600e3,
        gearbox_min_power_w: -600e3,
        gear: 0,
        clutch_closed: true,
    };
    let b = BatteryInputs {
        soc,
        voltage_v: 181.0 * cell_ocv_v(soc),
        current_a: 0.0,
        max_discharge_current_a: 300.0,
        max_charge_current_a: 300.0,
        connected: true,
        fault: false,
        aux_power_w: 15e3,
    };
    let mut x = Inputs {
        traction_power_request_w: request_w,
        vehicle_speed_mps: v_mps,
        grade_rad: 0.0,
        units: [UnitInputs::default(); MAX_UNITS],
        batteries: [BatteryInputs::default(); MAX_UNITS],
    };
    x.units[0] = u;
    x.units[1] = u;
    x.batteries[0] = b;
    x.batteries[1] = b;
    x
}

/// Copies last step's gear requests into the engaged gears (an ideal gearbox).
pub fn follow_gears(x: &mut Inputs, out: &pma_core::signals::Outputs) {
    for i in 0..MAX_UNITS {
        x.units[i].gear = out.units[i].gear_request;
    }
}
