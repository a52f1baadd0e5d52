//! Controller parameters: what the PMA knows about its vehicle, validated once.
//!
//! [`Params`] is plain data (units in every field name), loadable from TOML on
//! the host through the `serde` feature. [`Params::validate`] checks every
//! field once, off the hot path, and returns [`ValidParams`], the only thing
//! [`crate::Pma::new`] accepts. The defaults ([`Params::vt642`]) are the case
//! study of the publication (Tables 1 and 2) completed with the public
//! reference values of DESIGN §5; where a value is our choice it says so.

use core::fmt;

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::maps::{MapRule, Maps};
use crate::signals::MAX_UNITS;

/// Number of forward gears of the gearbox (ZF EcoLife: 6).
pub const GEARS: usize = 6;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f32 = 9.806_65;

/// Lowest recuperation correction factor F_Rec (eq. 33) the SOC control's
/// adaptation may reach, and the lowest [`Params::f_rec_initial`] (our sanity
/// bound), -.
pub const F_REC_MIN: f32 = 0.1;
/// Highest F_Rec the adaptation may reach, and the highest
/// [`Params::f_rec_initial`] (our sanity bound), -.
pub const F_REC_MAX: f32 = 3.0;

/// rpm → rad/s.
const RPM: f32 = core::f32::consts::PI / 30.0;

/// The `vt642-hybrid` driver's brake power at the gearbox inputs, W: per
/// unit min(1.5 × 200 kW, (300 A × 672.9 V + 15 kW)/0.94) = 230.7 kW
/// (the plant's `BrakingStyle::for_train`; a host test checks it is the
/// calibration of the preset).
pub const RECUPERATION_BRAKE_POWER_W: f32 = 461_396.0;
/// The `vt642-hybrid` Pe_Rec^mean, W: per unit the MG's electric output at
/// 230.7 kW and its rated speed, 217.2 kW, within 300 A × U_OC(SOC_Trg),
/// less the 15 kW of auxiliaries (checked like the brake power).
pub const RECUPERATION_POWER_MEAN_W: f32 = 404_000.0;

/// When the engine may be switched off (§4.2, Fig. 11b).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum StartStop {
    /// The engines always run.
    #[default]
    Off,
    /// Engines off at halt (auxiliaries from the battery) while SOC allows.
    Halt,
    /// Engines off at halt and during pure-electric cruising.
    Always,
}

/// How the power units are linked and operated (§2.1, §4.3, Fig. 3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Topology {
    /// Identical units, one battery each, operated synchronously: the engine
    /// and MG demands are split equally (the case study).
    #[default]
    Synchronous,
    /// All MGs on one DC link with one battery (`Inputs::batteries[0]`);
    /// engines and MGs share their demands equally.
    SharedBattery,
    /// Shared battery and the engine of the last unit removed (Fig. 3): that
    /// unit has an MG only; its engine inputs are ignored.
    OneEngineRemoved,
    /// Units on a common DC link (batteries in parallel), operated
    /// individually: the controller chooses how many engines run and shares
    /// the demand between them (the publication's outlook).
    Individual,
}

impl Topology {
    /// True when the MGs share one battery (`Inputs::batteries[0]`).
    pub const fn shared_battery(self) -> bool {
        matches!(self, Topology::SharedBattery | Topology::OneEngineRemoved)
    }
}

/// Controller parameters (units in the names). See [`Params::vt642`] for the
/// defaults and their sources.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Params {
    // ---- configuration ----
    /// Number of power units, `1..=MAX_UNITS`.
    pub units: usize,
    /// How the units are linked and operated.
    pub topology: Topology,
    /// Start/stop strategy.
    pub start_stop: StartStop,
    /// Controller period T_s, s (default 0.01).
    pub ts_s: f32,

    // ---- vehicle (Table 2; the controller's own copy for eq. 1) ----
    /// Vehicle mass m, kg.
    pub vehicle_mass_kg: f32,
    /// Rolling (track) resistance coefficient c_r, -.
    pub rolling_resistance_coeff: f32,
    /// Aerodynamic drag coefficient c_D, -.
    pub drag_coeff: f32,
    /// Frontal area A, m².
    pub frontal_area_m2: f32,
    /// Air density ρ, kg/m³.
    pub air_density_kgpm3: f32,
    /// Dynamic rolling radius r_dyn, m.
    pub wheel_radius_m: f32,
    /// Differential ratio i_Dif, -.
    pub differential_ratio: f32,
    /// Differential efficiency η_Dif, -.
    pub differential_efficiency: f32,
    /// Rotating-mass factor (1 + θ_red/(m r_dyn²)), -.
    pub rotating_mass_factor: f32,
    /// Maximum vehicle speed, m/s.
    pub max_speed_mps: f32,

    // ---- gearbox ----
    /// Gear ratios i_GR of gears 1..=6, -, strictly decreasing.
    pub gear_ratios: [f32; GEARS],
    /// Gearbox efficiency η_GR (constant, §3.1.3), -.
    pub gearbox_efficiency: f32,
    /// Gearbox input speed above which the selector shifts up at low load, rad/s.
    pub upshift_speed_low_load_radps: f32,
    /// Gearbox input speed above which the selector shifts up at full load, rad/s.
    pub upshift_speed_full_load_radps: f32,
    /// Gearbox input speed below which the selector shifts down, rad/s.
    pub downshift_speed_radps: f32,
    /// Time the engaged gear may differ from the request before the gear
    /// signal is flagged implausible, s.
    pub gear_shift_timeout_s: f32,

    // ---- engine (per unit) ----
    /// Engine idle speed, rad/s.
    pub engine_idle_speed_radps: f32,
    /// Engine rated speed, rad/s.
    pub engine_rated_speed_radps: f32,
    /// Engine maximum speed, rad/s.
    pub engine_max_speed_radps: f32,
    /// Engine rated power, W.
    pub engine_rated_power_w: f32,
    /// Lower heating value of the fuel H_u, J/kg.
    pub fuel_lower_heating_value_jpkg: f32,
    /// Fuel density, kg/L (for reports in litres).
    pub fuel_density_kgpl: f32,

    // ---- motor/generator (per unit) ----
    /// MG rated continuous power, W.
    pub mg_rated_power_w: f32,
    /// MG rated (base) speed, rad/s.
    pub mg_rated_speed_radps: f32,
    /// MG maximum speed, rad/s.
    pub mg_max_speed_radps: f32,
    /// MG overload factor (power in overload / continuous power), -.
    pub mg_overload_factor: f32,

    // ---- battery (per unit, or the shared one) ----
    /// Battery capacity C_BAT, A·h (eq. 14).
    pub battery_capacity_ah: f32,
    /// Cells in series n_ser (eq. 13), -.
    pub battery_cells_series: u16,
    /// Battery current limit magnitude (charge and discharge), A.
    pub battery_max_current_a: f32,
    /// Lower SOC bound SOC_min, fraction.
    pub soc_min: f32,
    /// Upper SOC bound SOC_max, fraction.
    pub soc_max: f32,
    /// SOC hysteresis: after reaching a bound, the forbidden direction is
    /// allowed again once SOC is this far inside, fraction.
    pub soc_hysteresis: f32,
    /// Lowest SOC at which start/stop may run the auxiliaries from the
    /// battery, fraction (`>= soc_min`).
    pub start_stop_soc_min: f32,

    // ---- drive-event classification (Table 3) with hysteresis ----
    /// Speed below which the vehicle may be at halt, m/s.
    pub halt_speed_mps: f32,
    /// Speed above which the vehicle has left the halt, m/s.
    pub halt_exit_speed_mps: f32,
    /// Traction request above which a halt ends (start), W.
    pub start_power_w: f32,
    /// Braking request magnitude above which deceleration begins, W.
    pub brake_enter_power_w: f32,
    /// Braking request magnitude below which deceleration ends, W.
    pub brake_exit_power_w: f32,
    /// Implied acceleration above which the event is acceleration, m/s².
    pub acceleration_enter_mps2: f32,
    /// Implied acceleration below which acceleration falls back to cruising, m/s².
    pub acceleration_exit_mps2: f32,

    /// Clutch hysteresis of the split optimisation: a candidate with the
    /// other clutch state (pure electric ↔ coupled) replaces the best one of
    /// the present state only when its Ω is larger by this fraction, -
    /// (no clutch and engine-start chatter at the boundary; 0 disables).
    pub clutch_switch_margin: f32,

    // ---- energy-cost-equivalent charge factor (eqs. 28-31) ----
    /// Lower bound of ϱ, η_chrg^min, -.
    pub charge_factor_min: f32,
    /// ϱ at start (1: the battery was charged from free sources), -.
    pub charge_factor_initial: f32,

    // ---- SOC control (eqs. 32-34) ----
    /// SOC control on.
    pub soc_control: bool,
    /// Target SOC SOC_Trg, fraction.
    pub soc_target: f32,
    /// Charge trigger sets when SOC < SOC_Trg − SOC_Rec^calc − this band, fraction.
    pub soc_trigger_band: f32,
    /// Brake power of the driver's hybrid braking law (constant power at the
    /// gearbox inputs, §2.2), total, W, for the brake-trajectory prediction:
    /// the plant driver's value (calibrated from the vehicle data).
    pub recuperation_brake_power_w: f32,
    /// Deceleration cap of the driver's braking law, m/s² (the same source).
    pub brake_deceleration_max_mps2: f32,
    /// Mean electric recuperation power into the batteries Pe_Rec^mean,
    /// total, W (eq. 32): the MGs' electric output at the brake power less
    /// the auxiliaries, within the batteries' charge limit (calibrated).
    pub recuperation_power_mean_w: f32,
    /// Initial recuperation correction factor F_Rec^0, -, in
    /// [`F_REC_MIN`]`..=`[`F_REC_MAX`].
    pub f_rec_initial: f32,
    /// Least battery charging power in Charge Mode while the trigger is set, total, W.
    pub charge_mode_min_power_w: f32,
    /// Battery charging power at the halt charging operation point, total,
    /// W (optimised offline from the vehicle's maps by the host calibration,
    /// `pma-host-sim` `halt_point`).
    pub halt_charge_power_w: f32,
    /// Charging efficiency at the halt charging point η_chrg^op (eq. 19) of
    /// this parameter set's start/stop variant, -: above normal halt with
    /// start/stop off, of the whole engine fuel with start/stop.
    pub halt_charge_efficiency: f32,

    // ---- plausibility ----
    /// Window over which SOC is compared with the integrated current, s.
    pub soc_plausibility_window_s: f32,
    /// Tolerated SOC deviation over one window, fraction.
    pub soc_plausibility_tolerance: f32,
    /// Tolerated terminal-voltage deviation from U_OC − R_i·I, relative to U_OC, -.
    pub voltage_plausibility_tolerance: f32,
    /// Time a plausibility violation must persist before it is flagged, s.
    pub plausibility_debounce_s: f32,
    /// Time every fault must have been absent before Safe mode is left, s.
    pub safe_mode_exit_s: f32,

    // ---- component maps (the vehicle's own data, [`crate::maps`]) ----
    /// Engine fuel map, MG loss map, battery cell tables.
    ///
    /// Vehicle data, not a tuning value: not serialised (neither in a
    /// parameter TOML nor on the wire). The host calibration samples them
    /// from the vehicle it drives; a decoded `Params` (the firmware's
    /// `Configure` frame, a TOML file) holds the generated
    /// [`Maps::vt642`], the maps the firmware is built with. Keeping the
    /// maps off the wire keeps the firmware's decode path within its stack
    /// budget (DESIGN §9); the PiL host refuses a vehicle whose maps differ.
    #[cfg_attr(feature = "serde", serde(skip, default = "Maps::vt642"))]
    pub maps: Maps,
}

impl Default for Params {
    fn default() -> Self {
        Self::vt642()
    }
}

impl Params {
    /// The case study: Siemens Desiro VT642 with two synchronous hybrid power
    /// units (Tables 1, 2) completed from DESIGN §5.
    ///
    /// Our choices (not in the publication): gear ratios (geometric, spread
    /// 5.47, top gear 0.80 so 120 km/h is 1750 rpm), SOC window 0.30..0.80,
    /// ϱ bounds, thresholds of the drive events and of the plausibility
    /// checks, the recuperation powers (2 × 200 kW MG brake power).
    /// `battery_cells_series = 181`: 181 × 3.697 V (OCV at 50 % SOC) = 669 V.
    pub const fn vt642() -> Self {
        Params {
            units: 2,
            topology: Topology::Synchronous,
            start_stop: StartStop::Off,
            ts_s: 0.01,
            vehicle_mass_kg: 83_000.0,
            rolling_resistance_coeff: 0.001,
            drag_coeff: 0.8,
            frontal_area_m2: 10.8,
            air_density_kgpm3: 1.2,
            wheel_radius_m: 0.38,
            differential_ratio: 2.59,
            differential_efficiency: 0.95,
            rotating_mass_factor: 1.08,
            max_speed_mps: 120.0 / 3.6,
            gear_ratios: [4.376, 3.115, 2.217, 1.578, 1.123, 0.800],
            gearbox_efficiency: 0.97,
            upshift_speed_low_load_radps: 1300.0 * RPM,
            upshift_speed_full_load_radps: 1750.0 * RPM,
            downshift_speed_radps: 900.0 * RPM,
            gear_shift_timeout_s: 2.0,
            engine_idle_speed_radps: 600.0 * RPM,
            engine_rated_speed_radps: 1800.0 * RPM,
            engine_max_speed_radps: 2100.0 * RPM,
            engine_rated_power_w: 390_000.0,
            fuel_lower_heating_value_jpkg: 42.8e6,
            fuel_density_kgpl: 0.84,
            mg_rated_power_w: 200_000.0,
            mg_rated_speed_radps: 1600.0 * RPM,
            mg_max_speed_radps: 3200.0 * RPM,
            mg_overload_factor: 1.5,
            battery_capacity_ah: 90.0,
            battery_cells_series: 181,
            battery_max_current_a: 300.0,
            soc_min: 0.30,
            soc_max: 0.80,
            soc_hysteresis: 0.02,
            start_stop_soc_min: 0.35,
            halt_speed_mps: 0.1,
            halt_exit_speed_mps: 0.5,
            start_power_w: 2_000.0,
            brake_enter_power_w: 5_000.0,
            brake_exit_power_w: 1_000.0,
            acceleration_enter_mps2: 0.15,
            acceleration_exit_mps2: 0.08,
            clutch_switch_margin: 0.02,
            charge_factor_min: 0.25,
            charge_factor_initial: 1.0,
            soc_control: true,
            soc_target: 0.55,
            soc_trigger_band: 0.005,
            recuperation_brake_power_w: RECUPERATION_BRAKE_POWER_W,
            brake_deceleration_max_mps2: 1.0,
            recuperation_power_mean_w: RECUPERATION_POWER_MEAN_W,
            f_rec_initial: 1.0,
            charge_mode_min_power_w: 40_000.0,
            halt_charge_power_w: 75_340.0,
            halt_charge_efficiency: 0.3842,
            soc_plausibility_window_s: 10.0,
            soc_plausibility_tolerance: 0.005,
            voltage_plausibility_tolerance: 0.10,
            plausibility_debounce_s: 0.5,
            safe_mode_exit_s: 1.0,
            maps: Maps::vt642(),
        }
    }

    /// Checks every field and returns the validated parameters.
    ///
    /// # Errors
    /// The first violated rule, naming the parameter: see [`ParamError`].
    pub fn validate(&self) -> Result<ValidParams, ParamError> {
        use ParamError as E;
        use Rule as R;
        let p = self;
        if p.units == 0 || p.units > MAX_UNITS {
            return Err(E::new("units", R::OutOfRange));
        }
        if p.topology == Topology::OneEngineRemoved && p.units < 2 {
            return Err(E::new("units", R::TooFewForTopology));
        }
        if p.topology == Topology::Individual && p.units < 2 {
            return Err(E::new("units", R::TooFewForTopology));
        }
        pos("ts_s", p.ts_s)?;
        if p.ts_s > 1.0 {
            return Err(E::new("ts_s", R::OutOfRange));
        }
        pos("vehicle_mass_kg", p.vehicle_mass_kg)?;
        nonneg("rolling_resistance_coeff", p.rolling_resistance_coeff)?;
        nonneg("drag_coeff", p.drag_coeff)?;
        nonneg("frontal_area_m2", p.frontal_area_m2)?;
        nonneg("air_density_kgpm3", p.air_density_kgpm3)?;
        pos("wheel_radius_m", p.wheel_radius_m)?;
        pos("differential_ratio", p.differential_ratio)?;
        fraction_pos("differential_efficiency", p.differential_efficiency)?;
        pos("rotating_mass_factor", p.rotating_mass_factor)?;
        if p.rotating_mass_factor < 1.0 {
            return Err(E::new("rotating_mass_factor", R::OutOfRange));
        }
        pos("max_speed_mps", p.max_speed_mps)?;
        let mut prev = f32::INFINITY;
        for &r in p.gear_ratios.iter() {
            pos("gear_ratios", r)?;
            if r >= prev {
                return Err(E::new("gear_ratios", R::NotDecreasing));
            }
            prev = r;
        }
        fraction_pos("gearbox_efficiency", p.gearbox_efficiency)?;
        pos("downshift_speed_radps", p.downshift_speed_radps)?;
        pos(
            "upshift_speed_low_load_radps",
            p.upshift_speed_low_load_radps,
        )?;
        pos(
            "upshift_speed_full_load_radps",
            p.upshift_speed_full_load_radps,
        )?;
        if p.upshift_speed_full_load_radps < p.upshift_speed_low_load_radps {
            return Err(E::new("upshift_speed_full_load_radps", R::Order));
        }
        // An upshift must not land below the downshift speed (no hunting).
        let mut max_step = 1.0f32;
        for g in 1..GEARS {
            let s = p.gear_ratios[g - 1] / p.gear_ratios[g];
            if s > max_step {
                max_step = s;
            }
        }
        if p.upshift_speed_low_load_radps / max_step <= p.downshift_speed_radps {
            return Err(E::new("downshift_speed_radps", R::Order));
        }
        pos("gear_shift_timeout_s", p.gear_shift_timeout_s)?;
        pos("engine_idle_speed_radps", p.engine_idle_speed_radps)?;
        if p.engine_rated_speed_radps <= p.engine_idle_speed_radps {
            return Err(E::new("engine_rated_speed_radps", R::Order));
        }
        if p.engine_max_speed_radps < p.engine_rated_speed_radps {
            return Err(E::new("engine_max_speed_radps", R::Order));
        }
        if p.upshift_speed_full_load_radps > p.engine_max_speed_radps {
            return Err(E::new("upshift_speed_full_load_radps", R::Order));
        }
        pos("engine_rated_power_w", p.engine_rated_power_w)?;
        pos(
            "fuel_lower_heating_value_jpkg",
            p.fuel_lower_heating_value_jpkg,
        )?;
        pos("fuel_density_kgpl", p.fuel_density_kgpl)?;
        pos("mg_rated_power_w", p.mg_rated_power_w)?;
        pos("mg_rated_speed_radps", p.mg_rated_speed_radps)?;
        if p.mg_max_speed_radps < p.mg_rated_speed_radps {
            return Err(E::new("mg_max_speed_radps", R::Order));
        }
        pos("mg_overload_factor", p.mg_overload_factor)?;
        if p.mg_overload_factor < 1.0 {
            return Err(E::new("mg_overload_factor", R::OutOfRange));
        }
        pos("battery_capacity_ah", p.battery_capacity_ah)?;
        if p.battery_cells_series == 0 {
            return Err(E::new("battery_cells_series", R::NotPositive));
        }
        pos("battery_max_current_a", p.battery_max_current_a)?;
        fraction("soc_min", p.soc_min)?;
        fraction("soc_max", p.soc_max)?;
        if p.soc_max <= p.soc_min {
            return Err(E::new("soc_max", R::Order));
        }
        nonneg("soc_hysteresis", p.soc_hysteresis)?;
        if 2.0 * p.soc_hysteresis >= p.soc_max - p.soc_min {
            return Err(E::new("soc_hysteresis", R::OutOfRange));
        }
        fraction("start_stop_soc_min", p.start_stop_soc_min)?;
        if p.start_stop_soc_min < p.soc_min || p.start_stop_soc_min > p.soc_max {
            return Err(E::new("start_stop_soc_min", R::Order));
        }
        pos("halt_speed_mps", p.halt_speed_mps)?;
        if p.halt_exit_speed_mps <= p.halt_speed_mps {
            return Err(E::new("halt_exit_speed_mps", R::Order));
        }
        nonneg("start_power_w", p.start_power_w)?;
        nonneg("brake_exit_power_w", p.brake_exit_power_w)?;
        if p.brake_enter_power_w <= p.brake_exit_power_w {
            return Err(E::new("brake_enter_power_w", R::Order));
        }
        nonneg("acceleration_exit_mps2", p.acceleration_exit_mps2)?;
        if p.acceleration_enter_mps2 <= p.acceleration_exit_mps2 {
            return Err(E::new("acceleration_enter_mps2", R::Order));
        }
        fraction("clutch_switch_margin", p.clutch_switch_margin)?;
        fraction_pos("charge_factor_min", p.charge_factor_min)?;
        fraction_pos("charge_factor_initial", p.charge_factor_initial)?;
        if p.charge_factor_initial < p.charge_factor_min {
            return Err(E::new("charge_factor_initial", R::Order));
        }
        fraction("soc_target", p.soc_target)?;
        if p.soc_target < p.soc_min || p.soc_target > p.soc_max {
            return Err(E::new("soc_target", R::Order));
        }
        nonneg("soc_trigger_band", p.soc_trigger_band)?;
        pos("recuperation_brake_power_w", p.recuperation_brake_power_w)?;
        pos("brake_deceleration_max_mps2", p.brake_deceleration_max_mps2)?;
        nonneg("recuperation_power_mean_w", p.recuperation_power_mean_w)?;
        pos("f_rec_initial", p.f_rec_initial)?;
        if p.f_rec_initial < F_REC_MIN || p.f_rec_initial > F_REC_MAX {
            return Err(E::new("f_rec_initial", R::OutOfRange));
        }
        nonneg("charge_mode_min_power_w", p.charge_mode_min_power_w)?;
        nonneg("halt_charge_power_w", p.halt_charge_power_w)?;
        fraction_pos("halt_charge_efficiency", p.halt_charge_efficiency)?;
        pos("soc_plausibility_window_s", p.soc_plausibility_window_s)?;
        pos("soc_plausibility_tolerance", p.soc_plausibility_tolerance)?;
        pos(
            "voltage_plausibility_tolerance",
            p.voltage_plausibility_tolerance,
        )?;
        nonneg("plausibility_debounce_s", p.plausibility_debounce_s)?;
        nonneg("safe_mode_exit_s", p.safe_mode_exit_s)?;
        p.maps.check().map_err(|(name, rule)| {
            E::new(
                name,
                match rule {
                    MapRule::NotFinite => R::NotFinite,
                    MapRule::NotPositive => R::NotPositive,
                    MapRule::NotIncreasing => R::NotIncreasing,
                    MapRule::Axis | MapRule::TorqueAxisStart => R::OutOfRange,
                },
            )
        })?;
        Ok(ValidParams::derive(*p))
    }
}

fn pos(name: &'static str, x: f32) -> Result<(), ParamError> {
    if !x.is_finite() {
        Err(ParamError::new(name, Rule::NotFinite))
    } else if x <= 0.0 {
        Err(ParamError::new(name, Rule::NotPositive))
    } else {
        Ok(())
    }
}

fn nonneg(name: &'static str, x: f32) -> Result<(), ParamError> {
    if !x.is_finite() {
        Err(ParamError::new(name, Rule::NotFinite))
    } else if x < 0.0 {
        Err(ParamError::new(name, Rule::Negative))
    } else {
        Ok(())
    }
}

fn fraction(name: &'static str, x: f32) -> Result<(), ParamError> {
    nonneg(name, x)?;
    if x > 1.0 {
        Err(ParamError::new(name, Rule::NotFraction))
    } else {
        Ok(())
    }
}

fn fraction_pos(name: &'static str, x: f32) -> Result<(), ParamError> {
    pos(name, x)?;
    if x > 1.0 {
        Err(ParamError::new(name, Rule::NotFraction))
    } else {
        Ok(())
    }
}

/// The rule a parameter broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Rule {
    /// NaN or infinite.
    NotFinite,
    /// Must be `> 0`.
    NotPositive,
    /// Must be `>= 0`.
    Negative,
    /// Must be a fraction in `0..=1`.
    NotFraction,
    /// Outside its allowed range (see the field's doc).
    OutOfRange,
    /// Must be strictly decreasing.
    NotDecreasing,
    /// Must be strictly increasing.
    NotIncreasing,
    /// Inconsistent with a related parameter (see the field's doc).
    Order,
    /// The topology needs more units.
    TooFewForTopology,
}

impl Rule {
    /// Human-readable rule.
    pub const fn text(self) -> &'static str {
        match self {
            Rule::NotFinite => "must be finite",
            Rule::NotPositive => "must be > 0",
            Rule::Negative => "must be >= 0",
            Rule::NotFraction => "must be a fraction in 0..=1",
            Rule::OutOfRange => "is outside its allowed range",
            Rule::NotDecreasing => "must be strictly decreasing",
            Rule::NotIncreasing => "must be strictly increasing",
            Rule::Order => "is inconsistent with a related parameter (see its doc)",
            Rule::TooFewForTopology => "is too small for the chosen topology",
        }
    }
}

/// A parameter that failed validation: its field name and the rule broken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ParamError {
    /// Field name in [`Params`].
    pub parameter: &'static str,
    /// Rule it broke.
    pub rule: Rule,
}

impl ParamError {
    const fn new(parameter: &'static str, rule: Rule) -> Self {
        ParamError { parameter, rule }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter `{}` {}", self.parameter, self.rule.text())
    }
}

impl core::error::Error for ParamError {}

/// Validated parameters plus the constants derived from them once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidParams {
    p: Params,
    /// Energy storable in one battery between SOC 0 and 1, E_BAT^100, J.
    pub battery_energy_100_j: f32,
    /// Battery charge capacity, A·s (C).
    pub battery_capacity_as: f32,
    /// Pack resistance per cell-table ohm: n_ser × (C_cell / C_BAT), -.
    pub battery_resistance_scale: f32,
    /// Number of batteries (1 with a shared battery).
    pub batteries: usize,
}

impl ValidParams {
    fn derive(p: Params) -> Self {
        let n_ser = p.battery_cells_series as f32;
        let capacity_as = p.battery_capacity_ah * 3600.0;
        ValidParams {
            p,
            battery_energy_100_j: n_ser * capacity_as * p.maps.cell_ocv_mean_v(),
            battery_capacity_as: capacity_as,
            battery_resistance_scale: n_ser * p.maps.cell_capacity_ah / p.battery_capacity_ah,
            batteries: if p.topology.shared_battery() {
                1
            } else {
                p.units
            },
        }
    }

    /// The validated parameters.
    pub const fn params(&self) -> &Params {
        &self.p
    }

    /// E_BAT^100 of all batteries together, J.
    pub fn battery_energy_100_total_j(&self) -> f32 {
        self.battery_energy_100_j * self.batteries as f32
    }

    /// λ of eq. (19) for the whole vehicle, kg of fuel per unit of (mean)
    /// SOC: `E_BAT^100,total / (H_u · η_chrg^op)`. Use with
    /// [`crate::corrected_fuel::fc_cor_kg`].
    pub fn fuel_equivalent_kg_per_soc(&self) -> f32 {
        self.lambda_per_battery_kg_per_soc() * self.batteries as f32
    }

    /// λ of eq. (19) for one battery, kg of fuel per unit of its SOC:
    /// `E_BAT^100 / (H_u · η_chrg^op)` (the one place λ is computed).
    pub fn lambda_per_battery_kg_per_soc(&self) -> f32 {
        crate::corrected_fuel::lambda_kg_per_soc(
            self.battery_energy_100_j,
            self.p.fuel_lower_heating_value_jpkg,
            self.p.halt_charge_efficiency,
        )
    }
}

impl core::ops::Deref for ValidParams {
    type Target = Params;
    fn deref(&self) -> &Params {
        &self.p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate() {
        assert!(Params::vt642().validate().is_ok());
        assert_eq!(Params::default(), Params::vt642());
    }

    #[test]
    fn errors_name_the_parameter() {
        let mut p = Params::vt642();
        p.units = 0;
        let e = p.validate().unwrap_err();
        assert_eq!(e.parameter, "units");
        assert_eq!(e.rule, Rule::OutOfRange);
        let mut p = Params::vt642();
        p.soc_max = 0.2;
        assert_eq!(
            p.validate().unwrap_err(),
            ParamError::new("soc_max", Rule::Order)
        );
        let mut p = Params::vt642();
        p.ts_s = f32::NAN;
        assert_eq!(
            p.validate().unwrap_err(),
            ParamError::new("ts_s", Rule::NotFinite)
        );
        let mut p = Params::vt642();
        p.gear_ratios[3] = p.gear_ratios[2];
        assert_eq!(
            p.validate().unwrap_err(),
            ParamError::new("gear_ratios", Rule::NotDecreasing)
        );
        let mut p = Params::vt642();
        p.topology = Topology::OneEngineRemoved;
        p.units = 1;
        assert_eq!(
            p.validate().unwrap_err(),
            ParamError::new("units", Rule::TooFewForTopology)
        );
    }

    #[test]
    fn nominal_voltage_is_670_v_at_half_soc() {
        // 181 cells × 3.697 V (PyBaMM OCV at 50 %) = 669.2 V.
        let u = 181.0 * Params::vt642().maps.cell_ocv_at_v(0.5);
        assert!((u - 669.157).abs() < 0.01, "{u}");
    }

    #[test]
    fn energy_and_lambda_of_the_case_study() {
        let v = Params::vt642().validate().unwrap();
        // 181 cells × 324 000 A·s × 3.73445 V = 218.99 MJ per battery (60.8 kWh)
        assert!(
            (v.battery_energy_100_j - 218.99e6).abs() < 0.05e6,
            "{}",
            v.battery_energy_100_j
        );
        assert!((v.battery_energy_100_total_j() - 437.98e6).abs() < 0.1e6);
        // λ = 437.98 MJ / (42.8 MJ/kg · 0.3842) = 26.64 kg per unit SOC (0.27 kg/%)
        assert!((v.fuel_equivalent_kg_per_soc() - 26.64).abs() < 0.02);
        // pack resistance scale n_ser·6/90
        assert!((v.battery_resistance_scale - 181.0 * 6.0 / 90.0).abs() < 1e-4);
    }

    #[test]
    fn top_gear_reaches_120_kmh_below_rated_speed() {
        let p = Params::vt642();
        let spread = p.gear_ratios[0] / p.gear_ratios[5];
        assert!((spread - 5.47).abs() < 0.01, "{spread}");
        // 120 km/h: wheel 33.33/0.38 rad/s, × i_Dif × i_6.
        let w = p.max_speed_mps / p.wheel_radius_m * p.differential_ratio * p.gear_ratios[5];
        let rpm = w / RPM;
        assert!(rpm > 1700.0 && rpm < 1800.0, "{rpm}");
    }
}
