//! Signals: the controller's inputs and outputs, their units and their signs.
//!
//! This module is the one place where the sign conventions of the whole project
//! are stated (DESIGN §3). The publication mixes conventions (its eqs. 15, 16
//! and 25 disagree on the sign of the battery current); we do not.
//!
//! * **Units**: SI everywhere. Power in W, speed in m/s or rad/s, temperature
//!   in K, current in A, voltage in V. SOC is a fraction `0.0..=1.0`.
//! * **Mechanical power** is positive when it drives the gearbox input shaft.
//!   An engine's power is its gross brake power (the PTO it carries included),
//!   `>= 0`. A motor/generator's (MG) power is positive in motor mode and
//!   negative in generator mode.
//! * **Propelling demand** `P_D = P_ICE + P_MG` (eq. 21) is the traction power
//!   at the gearbox input plus the mechanical auxiliaries (PTO) that the engine
//!   shaft must carry. With the clutch open (pure electric, recuperation) the
//!   engines idle carrying only their PTO (`P_ICE = P_PTO`) and `P_MG` is the
//!   traction; with the engines off (start/stop) there is no PTO and
//!   `P_D = P_MG`. Braking the MGs cannot take is
//!   [`Outputs::friction_brake_power_w`].
//! * **Battery** terminal power and current are positive when
//!   **discharging**, negative when charging.
//! * **MG electric power**: motor mode `Pe = P_mech / η_MG`; generator mode
//!   `Pe = P_mech · η_MG` (both negative-or-positive with `P_mech`), so electric
//!   power drawn from the DC link is positive in motor mode.
//! * Electric auxiliaries load the DC link: `P_bat_terminal = Pe_MG + Pe_AUX`.
//! * **Traction request** is the power requested at the gearbox input shafts,
//!   summed over all power units: positive to drive, negative to brake.
//!
//! All structs are plain `Copy` data. With the `serde` feature they derive
//! `Serialize`/`Deserialize` for the wire (postcard frames, see the firmware).

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// Largest number of power units (engine + MG + gearbox) the controller can
/// handle. The case study has two; the arrays are bounded so the worst case is
/// measurable.
pub const MAX_UNITS: usize = 4;

/// Drive event of Table 3, derived from the traction request and the speed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum DriveEvent {
    /// Vehicle at standstill, no traction request.
    #[default]
    Halt,
    /// High positive traction request (`P_Trac ++`).
    Acceleration,
    /// Moderate positive traction request (`P_Trac +`).
    Cruising,
    /// Negative traction request (`P_Trac -`), braking.
    Deceleration,
}

impl DriveEvent {
    /// Number of drive events.
    pub const COUNT: usize = 4;
    /// Every drive event, in declaration order.
    pub const ALL: [DriveEvent; DriveEvent::COUNT] = [
        DriveEvent::Halt,
        DriveEvent::Acceleration,
        DriveEvent::Cruising,
        DriveEvent::Deceleration,
    ];
    /// Stable snake_case name for reports and JSON.
    pub const fn name(self) -> &'static str {
        match self {
            DriveEvent::Halt => "halt",
            DriveEvent::Acceleration => "acceleration",
            DriveEvent::Cruising => "cruising",
            DriveEvent::Deceleration => "deceleration",
        }
    }
    /// Index into [`DriveEvent::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Hybrid operation mode of Table 3 (plus the fault fallback).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Mode {
    /// Traction from the engines only; the MGs generate the auxiliary power.
    PureIce,
    /// Traction shared by engines and MGs (both positive).
    Combined,
    /// Traction from the MGs only, clutch open, engine idling or off.
    PureElectric,
    /// Cruising with raised engine load; the MGs charge the battery.
    Charge,
    /// Braking: clutch open, engine at idle, MGs recuperate.
    Recuperation,
    /// Standstill, engine carries PTO and auxiliaries.
    #[default]
    NormalHalt,
    /// Standstill, engine load raised to charge the battery.
    HaltCharge,
    /// Standstill with the engine switched off, auxiliaries from the battery.
    StartStop,
    /// Fault fallback: pure ICE on the healthy engines, MG torque zero.
    Safe,
}

impl Mode {
    /// Number of modes (for mode-share tables).
    pub const COUNT: usize = 9;
    /// Every mode, in declaration order.
    pub const ALL: [Mode; Mode::COUNT] = [
        Mode::PureIce,
        Mode::Combined,
        Mode::PureElectric,
        Mode::Charge,
        Mode::Recuperation,
        Mode::NormalHalt,
        Mode::HaltCharge,
        Mode::StartStop,
        Mode::Safe,
    ];
    /// Stable snake_case name for reports and JSON.
    pub const fn name(self) -> &'static str {
        match self {
            Mode::PureIce => "pure_ice",
            Mode::Combined => "combined",
            Mode::PureElectric => "pure_electric",
            Mode::Charge => "charge",
            Mode::Recuperation => "recuperation",
            Mode::NormalHalt => "normal_halt",
            Mode::HaltCharge => "halt_charge",
            Mode::StartStop => "start_stop",
            Mode::Safe => "safe",
        }
    }
    /// Index into [`Mode::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// What one power unit reports: measured speeds and the present limits of its
/// components (the "min/max values" every component compound provides, §3).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct UnitInputs {
    /// Engine crankshaft speed ω_ICE, rad/s.
    pub engine_speed_radps: f32,
    /// MG shaft speed ω_MG (= gearbox input speed), rad/s.
    pub mg_speed_radps: f32,
    /// Engine is running (fuelled, above cranking speed).
    pub engine_running: bool,
    /// Engine control unit reports a failure: it can deliver nothing.
    pub engine_fault: bool,
    /// Engine full-load brake power at its present speed, W, `>= 0`
    /// (0 when stopped or failed).
    pub engine_max_power_w: f32,
    /// Mechanical auxiliary (PTO) power the engine shaft carries at its present
    /// speed, W, `>= 0`.
    pub pto_power_w: f32,
    /// MG present maximum motor (mechanical) power, W, `>= 0`, overload and
    /// thermal derating included.
    pub mg_max_motor_power_w: f32,
    /// MG present maximum generator (mechanical) power magnitude, W, `>= 0`.
    pub mg_max_generator_power_w: f32,
    /// MG winding temperature, K.
    pub mg_temperature_k: f32,
    /// MG has left overload mode and is thermally derated.
    pub mg_derated: bool,
    /// MG or inverter reports a failure: no MG torque.
    pub mg_fault: bool,
    /// Gearbox input power limit when driving, W, `>= 0` (P_GR^max).
    pub gearbox_max_power_w: f32,
    /// Gearbox input power limit when braking, W, `<= 0` (P_GR^min).
    pub gearbox_min_power_w: f32,
    /// Engaged gear, `0` = neutral, `1..=6`.
    pub gear: u8,
    /// Clutch between engine and MG is closed.
    pub clutch_closed: bool,
}

/// What one battery (with its management system) reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BatteryInputs {
    /// State of charge estimate, fraction `0..=1`.
    pub soc: f32,
    /// Terminal voltage U_BAT, V.
    pub voltage_v: f32,
    /// Terminal current I_BAT, A, positive when discharging.
    pub current_a: f32,
    /// Present maximum discharge current, A, `>= 0`.
    pub max_discharge_current_a: f32,
    /// Present maximum charge current magnitude, A, `>= 0`.
    pub max_charge_current_a: f32,
    /// Main contactor closed: the battery is on the DC link.
    pub connected: bool,
    /// Battery management system reports a failure.
    pub fault: bool,
    /// Electric auxiliary power on this battery's DC link, W, `>= 0`.
    pub aux_power_w: f32,
}

/// Everything the controller reads in one step (Fig. 8 inputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Inputs {
    /// Traction power requested at the gearbox input shafts, summed over all
    /// units, W: positive to drive, negative to brake (P_Trac).
    pub traction_power_request_w: f32,
    /// Vehicle speed, m/s, `>= 0`.
    pub vehicle_speed_mps: f32,
    /// Track grade α at the vehicle's present position, rad, positive uphill
    /// (a DMU knows it from its route database; the present value only, no
    /// preview). Read by the recuperation prediction (eq. 32 with eq. 1's
    /// `m·g·sin α`).
    pub grade_rad: f32,
    /// Per-unit signals; only the first `Params::units` entries are read.
    pub units: [UnitInputs; MAX_UNITS],
    /// Per-battery signals; with a shared battery only entry 0 is read,
    /// otherwise battery `i` belongs to unit `i`.
    pub batteries: [BatteryInputs; MAX_UNITS],
}

/// What the controller commands to one power unit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct UnitOutputs {
    /// Engine gross brake power demand P_ICE, W, `>= 0` (includes the PTO).
    /// With the clutch open the engine runs on its idle governor and this is
    /// the PTO power it carries.
    pub engine_power_w: f32,
    /// MG mechanical power demand P_MG, W: positive motor, negative generator.
    pub mg_power_w: f32,
    /// Engine requested to run (false: start/stop has switched it off).
    pub engine_on: bool,
    /// Clutch between engine and MG requested closed.
    pub clutch_closed: bool,
    /// Requested gear, `0` = neutral, `1..=6`.
    pub gear_request: u8,
}

/// Fault and diagnostic flags, a bit set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct FaultFlags(pub u32);

impl FaultFlags {
    /// A non-finite input was replaced by a safe value.
    pub const NON_FINITE_INPUT: u32 = 1 << 0;
    /// An input was outside its physical range and was saturated.
    pub const OUT_OF_RANGE_INPUT: u32 = 1 << 1;
    /// An engine reported a failure.
    pub const ENGINE_FAULT: u32 = 1 << 2;
    /// An MG reported a failure.
    pub const MG_FAULT: u32 = 1 << 3;
    /// A battery reported a failure or is disconnected.
    pub const BATTERY_FAULT: u32 = 1 << 4;
    /// The SOC estimate is implausible (stuck, jumping, or inconsistent with current).
    pub const SOC_IMPLAUSIBLE: u32 = 1 << 5;
    /// The battery current signal is implausible.
    pub const CURRENT_SENSOR_FAULT: u32 = 1 << 6;
    /// The engaged gear does not follow the request.
    pub const GEAR_SIGNAL_FAULT: u32 = 1 << 7;
    /// The MG is thermally derated.
    pub const MG_DERATED: u32 = 1 << 8;
    /// The demand could not be met within the reported limits.
    pub const DEMAND_INFEASIBLE: u32 = 1 << 9;
    /// No valid input frame arrived in time (set by the link, not the core).
    pub const LINK_TIMEOUT: u32 = 1 << 10;
    /// The controller is in its safe fallback mode.
    pub const SAFE_MODE: u32 = 1 << 11;

    /// Number of defined flags.
    pub const COUNT: usize = 12;
    /// Every flag with its stable report name (the constant's name), in bit
    /// order.
    pub const NAMES: [(u32, &'static str); FaultFlags::COUNT] = [
        (FaultFlags::NON_FINITE_INPUT, "NON_FINITE_INPUT"),
        (FaultFlags::OUT_OF_RANGE_INPUT, "OUT_OF_RANGE_INPUT"),
        (FaultFlags::ENGINE_FAULT, "ENGINE_FAULT"),
        (FaultFlags::MG_FAULT, "MG_FAULT"),
        (FaultFlags::BATTERY_FAULT, "BATTERY_FAULT"),
        (FaultFlags::SOC_IMPLAUSIBLE, "SOC_IMPLAUSIBLE"),
        (FaultFlags::CURRENT_SENSOR_FAULT, "CURRENT_SENSOR_FAULT"),
        (FaultFlags::GEAR_SIGNAL_FAULT, "GEAR_SIGNAL_FAULT"),
        (FaultFlags::MG_DERATED, "MG_DERATED"),
        (FaultFlags::DEMAND_INFEASIBLE, "DEMAND_INFEASIBLE"),
        (FaultFlags::LINK_TIMEOUT, "LINK_TIMEOUT"),
        (FaultFlags::SAFE_MODE, "SAFE_MODE"),
    ];

    /// Names of the flags set, in [`FaultFlags::NAMES`] order.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        FaultFlags::NAMES
            .into_iter()
            .filter(move |(bit, _)| self.0 & bit != 0)
            .map(|(_, name)| name)
    }

    /// True when `flag` (one of the constants) is set.
    pub const fn contains(self, flag: u32) -> bool {
        self.0 & flag != 0
    }
    /// Sets `flag`.
    pub fn insert(&mut self, flag: u32) {
        self.0 |= flag;
    }
}

/// Diagnostics of one step (Fig. 8 outputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Diagnostics {
    /// Chosen power split ratio ψ = P_ICE / P_D (eq. 21), or 0 when P_D = 0.
    pub psi: f32,
    /// Feasible split range ψ_min, ψ_max of this step.
    pub psi_min: f32,
    /// See [`Diagnostics::psi_min`].
    pub psi_max: f32,
    /// Best power supply efficiency Ω^max (eqs. 23, 27).
    pub omega_max: f32,
    /// Energy-cost-equivalent charge factor ϱ (eqs. 28–31).
    pub charge_factor: f32,
    /// Predicted recuperated SOC, SOC_Rec^calc (eq. 32), fraction.
    pub soc_rec_calc: f32,
    /// Recuperation correction factor F_Rec (eq. 33).
    pub f_rec: f32,
    /// SOC control charge trigger (eq. 32ff state machine) active.
    pub charge_trigger: bool,
    /// Number of candidate splits evaluated this step.
    pub candidates: u16,
    /// Traction the commanded split delivers at the gearbox input shafts
    /// (`P_D − P_PTO` carried by the engines), W; with the friction brake
    /// power it adds up to the (saturated) traction request.
    pub traction_power_w: f32,
    /// Battery terminal power the controller's model predicts for the
    /// commanded split, summed over the batteries, W (+ discharging).
    pub battery_power_w: f32,
    /// Fuel power the controller's model predicts for the commanded split, W.
    pub fuel_power_w: f32,
}

/// Everything the controller writes in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Outputs {
    /// Per-unit commands; only the first `Params::units` entries are meaningful,
    /// the rest are zero.
    pub units: [UnitOutputs; MAX_UNITS],
    /// Braking power the electric path cannot take, W, `>= 0`, to be applied by
    /// the friction brakes (brake blending).
    pub friction_brake_power_w: f32,
    /// Propelling demand P_D of this step, W (eq. 21).
    pub propelling_demand_w: f32,
    /// Operation mode.
    pub mode: Mode,
    /// Drive event.
    pub drive_event: DriveEvent,
    /// Fault flags raised this step.
    pub faults: FaultFlags,
    /// Diagnostics.
    pub diagnostics: Diagnostics,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_event_table_follows_the_enum() {
        for (i, e) in DriveEvent::ALL.into_iter().enumerate() {
            assert_eq!(e.index(), i);
        }
        assert_eq!(DriveEvent::Deceleration.name(), "deceleration");
    }

    #[test]
    fn fault_flag_names_cover_every_bit_once() {
        let mut all = 0u32;
        for (k, (bit, _)) in FaultFlags::NAMES.into_iter().enumerate() {
            assert_eq!(bit, 1 << k, "bit order");
            all |= bit;
        }
        assert_eq!(all, (1 << FaultFlags::COUNT) - 1);
        let f = FaultFlags(FaultFlags::ENGINE_FAULT | FaultFlags::SAFE_MODE | (1 << 31));
        let names: [&str; 2] = ["ENGINE_FAULT", "SAFE_MODE"];
        assert!(f.names().eq(names));
    }
}
