//! The table of the controller parameters.

use super::{enum_from, enum_index, flag, integer, Field, Kind, START_STOPS, TOPOLOGIES};
use crate::params::{Params, GEARS};

/// A real scalar parameter named after its field.
macro_rules! preal {
    ($f:ident, $unit:literal, $desc:literal) => {
        field!(
            real,
            stringify!($f),
            stringify!($f),
            $unit,
            $desc,
            1,
            |s, _| s.$f
        )
    };
}

/// The controller parameters ([`Params`]), validated together by
/// [`Params::validate`] (a table write checks the type only).
pub static PARAMS: [Field<Params>; 62] = [
    field!(
        int(usize, 0, i32::MAX),
        "units",
        "units",
        "Number of power units, 1..4",
        1,
        |s, _| s.units
    ),
    Field {
        name: "topology",
        path: "topology",
        unit: "",
        description: "How the units are linked: 0 synchronous, 1 shared_battery, \
                      2 one_engine_removed, 3 individual",
        kind: Kind::Integer,
        count: 1,
        get: |s, _| enum_index(&TOPOLOGIES, &s.topology),
        set: |s, _, v| {
            s.topology = enum_from(&TOPOLOGIES, v)?;
            Ok(())
        },
    },
    Field {
        name: "start_stop",
        path: "start_stop",
        unit: "",
        description: "Start/stop: 0 off, 1 at halts, 2 at halts and pure-electric cruising",
        kind: Kind::Integer,
        count: 1,
        get: |s, _| enum_index(&START_STOPS, &s.start_stop),
        set: |s, _, v| {
            s.start_stop = enum_from(&START_STOPS, v)?;
            Ok(())
        },
    },
    preal!(ts_s, "s", "Controller period Ts"),
    preal!(vehicle_mass_kg, "kg", "Vehicle mass m"),
    preal!(
        rolling_resistance_coeff,
        "",
        "Rolling resistance coefficient c_r"
    ),
    preal!(drag_coeff, "", "Aerodynamic drag coefficient c_D"),
    preal!(frontal_area_m2, "m2", "Frontal area A"),
    preal!(air_density_kgpm3, "kg/m3", "Air density"),
    preal!(wheel_radius_m, "m", "Dynamic rolling radius r_dyn"),
    preal!(differential_ratio, "", "Differential ratio i_Dif"),
    preal!(
        differential_efficiency,
        "",
        "Differential efficiency eta_Dif"
    ),
    preal!(
        rotating_mass_factor,
        "",
        "Rotating-mass factor 1 + theta_red/(m r_dyn^2), >= 1"
    ),
    preal!(max_speed_mps, "m/s", "Maximum vehicle speed"),
    field!(
        real,
        "gear_ratios",
        "gear_ratios",
        "",
        "Gear ratio of gear i+1, strictly decreasing",
        GEARS,
        |s, i| s.gear_ratios[i]
    ),
    preal!(gearbox_efficiency, "", "Gearbox efficiency eta_GR"),
    preal!(
        upshift_speed_low_load_radps,
        "rad/s",
        "Gearbox input speed above which the selector shifts up at low load"
    ),
    preal!(
        upshift_speed_full_load_radps,
        "rad/s",
        "Gearbox input speed above which the selector shifts up at full load"
    ),
    preal!(
        downshift_speed_radps,
        "rad/s",
        "Gearbox input speed below which the selector shifts down"
    ),
    preal!(
        gear_shift_timeout_s,
        "s",
        "Time the engaged gear may differ from the request before it is flagged"
    ),
    preal!(engine_idle_speed_radps, "rad/s", "Engine idle speed"),
    preal!(engine_rated_speed_radps, "rad/s", "Engine rated speed"),
    preal!(engine_max_speed_radps, "rad/s", "Engine maximum speed"),
    preal!(engine_rated_power_w, "W", "Engine rated power"),
    preal!(
        fuel_lower_heating_value_jpkg,
        "J/kg",
        "Lower heating value of the fuel H_u"
    ),
    preal!(fuel_density_kgpl, "kg/L", "Fuel density"),
    preal!(mg_rated_power_w, "W", "MG rated continuous power"),
    preal!(mg_rated_speed_radps, "rad/s", "MG rated (base) speed"),
    preal!(mg_max_speed_radps, "rad/s", "MG maximum speed"),
    preal!(mg_overload_factor, "", "MG overload factor, >= 1"),
    preal!(battery_capacity_ah, "Ah", "Battery capacity C_BAT (eq. 14)"),
    field!(
        int(u16, 0, u16::MAX),
        "battery_cells_series",
        "battery_cells_series",
        "Battery cells in series n_ser (eq. 13)",
        1,
        |s, _| s.battery_cells_series
    ),
    preal!(
        battery_max_current_a,
        "A",
        "Battery current limit magnitude, charge and discharge"
    ),
    preal!(soc_min, "", "Lower SOC bound SOC_min, fraction"),
    preal!(soc_max, "", "Upper SOC bound SOC_max, fraction"),
    preal!(soc_hysteresis, "", "SOC hysteresis at the bounds, fraction"),
    preal!(
        start_stop_soc_min,
        "",
        "Lowest SOC at which start/stop may run the auxiliaries from the battery"
    ),
    preal!(
        halt_speed_mps,
        "m/s",
        "Speed below which the vehicle may be at halt"
    ),
    preal!(
        halt_exit_speed_mps,
        "m/s",
        "Speed above which the vehicle has left the halt"
    ),
    preal!(
        start_power_w,
        "W",
        "Traction request above which a halt ends"
    ),
    preal!(
        brake_enter_power_w,
        "W",
        "Braking request magnitude above which deceleration begins"
    ),
    preal!(
        brake_exit_power_w,
        "W",
        "Braking request magnitude below which deceleration ends"
    ),
    preal!(
        acceleration_enter_mps2,
        "m/s2",
        "Implied acceleration above which the event is acceleration"
    ),
    preal!(
        acceleration_exit_mps2,
        "m/s2",
        "Implied acceleration below which acceleration falls back to cruising"
    ),
    preal!(
        clutch_switch_margin,
        "",
        "Relative Omega margin before the split changes the clutch state"
    ),
    preal!(
        charge_factor_min,
        "",
        "Lower bound of the charge factor, eta_chrg^min"
    ),
    preal!(charge_factor_initial, "", "Charge factor at start"),
    field!(
        bool,
        "soc_control",
        "soc_control",
        "SOC control (eqs. 32-34) on",
        1,
        |s, _| s.soc_control
    ),
    preal!(soc_target, "", "Target SOC SOC_Trg, fraction"),
    preal!(
        soc_trigger_band,
        "",
        "Charge trigger band below SOC_Trg - SOC_Rec^calc, fraction"
    ),
    preal!(
        recuperation_brake_power_w,
        "W",
        "Brake power of the driver's braking law at the gearbox inputs, total (eq. 32)"
    ),
    preal!(
        brake_deceleration_max_mps2,
        "m/s2",
        "Deceleration cap of the driver's braking law (eq. 32)"
    ),
    preal!(
        recuperation_power_mean_w,
        "W",
        "Mean electric recuperation power into the batteries (eq. 32), total"
    ),
    preal!(
        f_rec_initial,
        "",
        "Initial recuperation correction factor F_Rec^0"
    ),
    preal!(
        charge_mode_min_power_w,
        "W",
        "Least battery charging power in Charge Mode while triggered, total"
    ),
    preal!(
        halt_charge_power_w,
        "W",
        "Battery charging power at the halt charging point, total"
    ),
    preal!(
        halt_charge_efficiency,
        "",
        "Charging efficiency at the halt charging point (eq. 19)"
    ),
    preal!(
        soc_plausibility_window_s,
        "s",
        "Window of the SOC plausibility check"
    ),
    preal!(
        soc_plausibility_tolerance,
        "",
        "Tolerated SOC deviation over one window, fraction"
    ),
    preal!(
        voltage_plausibility_tolerance,
        "",
        "Tolerated terminal-voltage deviation, relative to U_OC"
    ),
    preal!(
        plausibility_debounce_s,
        "s",
        "Time a plausibility violation must persist before it is flagged"
    ),
    preal!(
        safe_mode_exit_s,
        "s",
        "Time every fault must have been absent before Safe mode is left"
    ),
];
