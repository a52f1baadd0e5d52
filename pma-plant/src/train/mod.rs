//! The train: vehicle + power units + batteries + auxiliaries, stepped with a
//! fixed period (the closed loop's Ts).
//!
//! # One step ([`Train::step`])
//! 1. **Discrete commands** ([`commands`], once per step): engine on/off (start takes
//!    `start_time_s`), gear (instant shift; a gear that does not exist means
//!    neutral and is flagged), clutch (interlocks of [`crate::clutch`]). Shaft
//!    speeds are synchronised instantly and the kinetic-energy difference is
//!    booked in `shaft_events_j`.
//! 2. **Sub-steps** ([`substep`]): while any unit is in gear 1 (converter) the step is split
//!    into sub-steps of at most [`CONVERTER_SUBSTEP_S`] (10 ms, so one at the
//!    default Ts). The converter shaft (eq. 4 with engine + MG + impeller
//!    inertia against the stiff impeller torque of eq. 7) is integrated
//!    semi-implicitly, the impeller torque linearised in the impeller speed
//!    (`M(ω1) ≈ M(ω0) + ∂M/∂ω (ω1 − ω0)`, slope by a finite difference), which
//!    is stable at any step; the sub-step bounds the linearisation error when
//!    the host steps with a longer period.
//!    Each sub-step: torques from the power commands at the present speeds,
//!    saturated at the physical limits (full-load curve and governor of
//!    [`crate::engine`], MG torque/power with overload/derating of
//!    [`crate::motor_generator`], gearbox torque/power and adhesion via
//!    traction control of [`crate::gearbox`], battery current/voltage limits
//!    with the auxiliaries served first in [`dc_link`]); the vehicle's eq. (1)
//!    ([`crate::vehicle`]) with the locked shafts' inertia reflected into the
//!    mass; the free shafts' eq. (4); the energy ledger with the same torques
//!    and mid-step speeds ([`shafts`]).
//! 3. **MG thermal model** (eq. 9, exact over the step) and the
//!    [`measurements`] with the limits valid for the next step.
//!
//! A unit configured, in state and commanded as unit 0 bit for bit (the
//! synchronous topologies command every unit alike) takes unit 0's results
//! instead of computing them again, and so does a battery like battery 0
//! ([`twins`]); the ledger books every unit's terms in order, so the results
//! are the same bit for bit.
//!
//! [`wheel_force`] converts between wheel force and gearbox-input power for
//! the drive strategy.
//!
//! The vehicle never rolls backwards: at standstill a holding brake keeps it
//! when the drive cannot overcome grade and rolling resistance; a stop inside
//! a sub-step is resolved exactly (the sub-step is split at v = 0).
//!
//! `step` never fails and never panics: a non-finite or negative command is
//! replaced by 0 and counted as a saturation; a non-positive `dt_s` is ignored.

// The step couples units, batteries and scratch arrays by index on purpose.
#![allow(clippy::needless_range_loop)]

mod commands;
mod dc_link;
mod measurements;
mod scratch;
mod shafts;
mod substep;
mod twins;
mod wheel_force;

use crate::battery::Battery;
use crate::config::{TrainConfig, MAX_UNITS};
use crate::energy::EnergyLedger;
use crate::engine::EngineState;
use crate::power_unit::{PowerUnit, UnitCommand, UnitMeasurements};
use crate::vehicle::GRAVITY_MPS2;
use crate::ConfigError;

pub use crate::shaft::MIN_TORQUE_SPEED_RADPS;
pub use wheel_force::RequestHint;

/// Longest sub-step while a converter (or neutral) shaft is free, s.
pub const CONVERTER_SUBSTEP_S: f64 = 0.01;

/// Speed below which the friction-brake *power* command is converted to a
/// force at this speed, m/s.
pub const MIN_BRAKE_SPEED_MPS: f64 = 1.0;

/// What the controller (and the driver's brake) command for one step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainCommand {
    /// Per-unit commands; missing entries mean "all off".
    pub units: Vec<UnitCommand>,
    /// Friction-brake power at the wheels, W, `>= 0`; converted to a force
    /// `P / max(v, 1 m/s)`.
    pub friction_brake_power_w: f64,
    /// Additional friction-brake force, N, `>= 0` (e.g. to hold at a stop).
    pub friction_brake_force_n: f64,
}

impl TrainCommand {
    /// All units off, no brake, for `n` units.
    pub fn idle(n: usize) -> Self {
        Self {
            units: vec![UnitCommand::default(); n],
            friction_brake_power_w: 0.0,
            friction_brake_force_n: 0.0,
        }
    }
}

/// What one battery (with its management system) reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryMeasurements {
    /// State of charge, fraction 0..=1.
    pub soc: f64,
    /// Terminal voltage, V.
    pub voltage_v: f64,
    /// Open-circuit voltage, V.
    pub ocv_v: f64,
    /// Terminal current, A, + discharging.
    pub current_a: f64,
    /// Present maximum discharge current, A, `>= 0`.
    pub max_discharge_current_a: f64,
    /// Present maximum charge current magnitude, A, `>= 0`.
    pub max_charge_current_a: f64,
    /// Present maximum discharge DC power, W, `>= 0`.
    pub max_discharge_power_w: f64,
    /// Present maximum charge DC power magnitude, W, `>= 0`.
    pub max_charge_power_w: f64,
    /// Contactor closed (on the DC link).
    pub connected: bool,
    /// Battery management reports a failure.
    pub fault: bool,
    /// Electric auxiliary power on this battery's DC link, W, `>= 0`.
    pub aux_power_w: f64,
    /// Internal resistance used this step, Ω.
    pub resistance_ohm: f64,
    /// Battery limits cut the MG power (or the auxiliaries) this step.
    pub saturated: bool,
}

/// Sensors and present component limits after a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainMeasurements {
    /// Simulated time, s.
    pub time_s: f64,
    /// Vehicle speed, m/s, `>= 0`.
    pub speed_mps: f64,
    /// Position along the journey, m.
    pub position_m: f64,
    /// Mean acceleration over the last step, m/s².
    pub acceleration_mps2: f64,
    /// Driveline wheel force of the last sub-step, N (+ traction).
    pub wheel_force_n: f64,
    /// Friction-brake force applied in the last sub-step, N, `>= 0`.
    pub friction_brake_force_n: f64,
    /// Electric auxiliary power of the vehicle, W.
    pub aux_power_w: f64,
    /// Per unit.
    pub units: Vec<UnitMeasurements>,
    /// Per battery (empty for the diesel reference).
    pub batteries: Vec<BatteryMeasurements>,
    /// Steps so far in which any command had to be saturated by the plant.
    pub saturated_steps: u64,
    /// A command was saturated in the last step (see the per-unit flags).
    pub saturated: bool,
}

/// The simulated train.
#[derive(Clone, Debug)]
pub struct Train {
    cfg: TrainConfig,
    units: Vec<PowerUnit>,
    batteries: Vec<Battery>,
    /// What the train reports ([`Train::measurements_ref`]): written by the
    /// step's stages, completed by `update_measurements`.
    meas: TrainMeasurements,
    aux_per_battery_w: f64,
    aux_per_generator_w: f64,
    m_eq: f64,
    /// The adhesion limit's share of each engaged unit, N (kept current with
    /// the gears: [`Train::force_share_n`]).
    f_share: f64,
    speed: f64,
    position: f64,
    time: f64,
    accel: f64,
    wheel_force: f64,
    fb_force: f64,
    ledger: EnergyLedger,
    ke0: f64,
    /// The shafts' kinetic energy in the present state, J, when known: set at
    /// the end of a step (which computes it for the ledger), cleared by
    /// whatever changes a shaft speed otherwise; the next step's discrete
    /// commands start from it instead of computing it again.
    shafts_ke_j: Option<f64>,
    saturated_steps: u64,
    saturated: bool,
    identical_drivelines: bool,
    /// Per unit: its configuration is unit 0's (its battery index aside) and
    /// its battery, if any, is configured as unit 0's ([`twins`]).
    twin_cfg: [bool; MAX_UNITS],
    /// Per battery: configured as battery 0.
    twin_battery_cfg: [bool; MAX_UNITS],
    grade_trig: (f64, f64, f64),
    /// The step's working arrays, kept between steps (taken out of the
    /// train while it steps; `None` before the first step): no per-step
    /// zeroing of arrays whose entries are written before they are read.
    scratch: Option<Box<StepScratch>>,
}

/// The working arrays of [`Train::step`].
#[derive(Clone, Debug, Default)]
struct StepScratch {
    /// The sanitised unit commands (the entries past the units stay default).
    cmds: [UnitCommand; MAX_UNITS],
    /// Per-unit torques and powers of the sub-step (reset by each sub-step).
    s: [scratch::Scratch; MAX_UNITS],
    /// The DC links of the sub-step.
    dc: dc_link::DcLink,
}

impl Train {
    /// A train at rest at position 0: engines off, neutral, clutches open, every
    /// battery at `soc0` (fraction), MGs at their initial temperature.
    pub fn new(cfg: &TrainConfig, soc0: f64) -> Result<Train, ConfigError> {
        cfg.validate()?;
        if !soc0.is_finite() || !(0.0..=1.0).contains(&soc0) {
            return Err(ConfigError {
                source_name: cfg.name.clone(),
                entry: "soc0".into(),
                rule: format!("initial SOC must be a fraction in 0..=1 (got {soc0})"),
            });
        }
        let units: Vec<PowerUnit> = cfg.units.iter().map(PowerUnit::new).collect();
        let batteries: Vec<Battery> = cfg
            .batteries
            .iter()
            .map(|b| Battery::new(b, soc0))
            .collect();
        let gens = cfg.units.iter().filter(|u| u.aux_generator).count();
        let aux = cfg.auxiliaries.electric_power_w;
        let mut t = Train {
            meas: TrainMeasurements {
                units: vec![UnitMeasurements::default(); units.len()],
                batteries: vec![BatteryMeasurements::default(); batteries.len()],
                ..TrainMeasurements::default()
            },
            aux_per_battery_w: if batteries.is_empty() {
                0.0
            } else {
                aux / batteries.len() as f64
            },
            aux_per_generator_w: if gens == 0 { 0.0 } else { aux / gens as f64 },
            m_eq: cfg.vehicle.equivalent_mass_kg(),
            f_share: 0.0,
            cfg: cfg.clone(),
            units,
            batteries,
            speed: 0.0,
            position: 0.0,
            time: 0.0,
            accel: 0.0,
            wheel_force: 0.0,
            fb_force: 0.0,
            ledger: EnergyLedger::default(),
            ke0: 0.0,
            shafts_ke_j: None,
            saturated_steps: 0,
            saturated: false,
            grade_trig: (0.0, 0.0, 1.0),
            twin_cfg: [false; MAX_UNITS],
            twin_battery_cfg: [false; MAX_UNITS],
            scratch: None,
            identical_drivelines: cfg.units.iter().all(|u| {
                u.gearbox == cfg.units[0].gearbox
                    && u.torque_converter == cfg.units[0].torque_converter
            }),
        };
        t.f_share = t.force_share_n();
        t.update_twin_configs();
        t.ke0 = t.kinetic_energy_j();
        t.update_measurements();
        Ok(t)
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// Vehicle speed, m/s.
    pub fn speed_mps(&self) -> f64 {
        self.speed
    }

    /// Position along the journey, m.
    pub fn position_m(&self) -> f64 {
        self.position
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.time
    }

    /// Fuel burnt so far, kg.
    pub fn fuel_kg(&self) -> f64 {
        self.ledger.fuel_kg
    }

    /// Fuel burnt so far, L (at the first engine's fuel density).
    pub fn fuel_l(&self) -> f64 {
        let rho = self
            .cfg
            .units
            .iter()
            .find_map(|u| u.engine.as_ref().map(|e| e.fuel_density_kgpl))
            .unwrap_or(0.835);
        self.ledger.fuel_kg / rho
    }

    /// Running energy bookkeeping, J.
    pub fn energy(&self) -> &EnergyLedger {
        &self.ledger
    }

    /// Acceleration over the last step, m/s².
    pub fn acceleration_mps2(&self) -> f64 {
        self.accel
    }

    /// Distance-weighted grade force helper: `m g sin α`, N.
    pub fn grade_force_n(&self, grade_rad: f64) -> f64 {
        self.cfg.vehicle.mass_kg * GRAVITY_MPS2 * grade_rad.sin()
    }

    /// Number of power units.
    pub fn unit_count(&self) -> usize {
        self.units.len()
    }

    /// The power units' states.
    pub fn units(&self) -> &[PowerUnit] {
        &self.units
    }

    /// The batteries' states.
    pub fn batteries(&self) -> &[Battery] {
        &self.batteries
    }

    /// Injects (or clears) an engine failure on unit `unit` (ignored if out of range).
    pub fn set_engine_fault(&mut self, unit: usize, fault: bool) {
        if let Some(u) = self.units.get_mut(unit) {
            u.engine_fault = fault || u.cfg.engine.is_none();
        }
    }

    /// Injects (or clears) an MG/inverter failure on unit `unit`.
    pub fn set_mg_fault(&mut self, unit: usize, fault: bool) {
        if let Some(u) = self.units.get_mut(unit) {
            u.mg_fault = fault || u.cfg.motor_generator.is_none();
        }
    }

    /// Injects (or clears) a battery failure (contactor open).
    pub fn set_battery_fault(&mut self, battery: usize, fault: bool) {
        if let Some(b) = self.batteries.get_mut(battery) {
            b.fault = fault;
        }
    }

    /// MG cooling failure ([`crate::faults`]): unit `unit`'s cooling
    /// conductance becomes `factor` (`0 < factor <= 1`, else ignored) times
    /// its configured value.
    pub fn set_mg_cooling_factor(&mut self, unit: usize, factor: f64) {
        let base = self
            .cfg
            .units
            .get(unit)
            .and_then(|u| u.motor_generator.as_ref())
            .map(|m| m.cooling_conductance_wpk);
        if let (Some(u), Some(g)) = (self.units.get_mut(unit), base) {
            if let Some(mc) = u.cfg.motor_generator.as_mut() {
                if factor.is_finite() && factor > 0.0 && factor <= 1.0 {
                    mc.cooling_conductance_wpk = g * factor;
                }
            }
        }
        self.update_twin_configs();
    }

    /// Auxiliary load step ([`crate::faults`]): the electric auxiliary load
    /// becomes `factor` (finite, `>= 0`, else ignored) times its configured value.
    pub fn set_aux_load_factor(&mut self, factor: f64) {
        if !(factor.is_finite() && factor >= 0.0) {
            return;
        }
        let aux = self.cfg.auxiliaries.electric_power_w * factor;
        let nb = self.batteries.len();
        let gens = self.cfg.units.iter().filter(|u| u.aux_generator).count();
        self.aux_per_battery_w = if nb == 0 { 0.0 } else { aux / nb as f64 };
        self.aux_per_generator_w = if gens == 0 { 0.0 } else { aux / gens as f64 };
    }

    /// Initial condition: sets the vehicle speed (m/s, `>= 0`, finite; other
    /// values are ignored) with every locked shaft following it, and restarts
    /// the kinetic-energy reference of the ledger. For tests and for starting a
    /// run at speed; not a control input.
    pub fn set_speed_mps(&mut self, speed_mps: f64) {
        if !(speed_mps.is_finite() && speed_mps >= 0.0) {
            return;
        }
        self.speed = speed_mps;
        let r = self.cfg.vehicle.wheel_radius_m;
        for k in 0..self.units.len() {
            if let Some(ratio) = self.total_ratio(k, self.units[k].gear) {
                if self.units[k].gear >= 2 {
                    self.units[k].shaft_speed_radps = speed_mps * ratio / r;
                    if self.units[k].clutch_closed {
                        self.units[k].engine_speed_radps = self.units[k].shaft_speed_radps;
                    }
                }
            }
        }
        self.ke0 = self.kinetic_energy_j() - self.ledger.kinetic_j;
        self.shafts_ke_j = None;
        self.update_measurements();
    }

    /// Initial condition: every healthy engine running at idle with the
    /// clutch open (as after the start before departure), without the start
    /// time. The shafts' kinetic energy enters the ledger's reference.
    pub fn set_engines_running(&mut self) {
        for u in self.units.iter_mut() {
            if let (Some(e), false) = (&u.cfg.engine, u.engine_fault) {
                u.engine_state = EngineState::Running;
                u.engine_speed_radps = e.idle_speed_radps;
                u.clutch_closed = false;
            }
        }
        self.ke0 = self.kinetic_energy_j() - self.ledger.kinetic_j;
        self.shafts_ke_j = None;
        self.update_measurements();
    }

    /// Total kinetic energy: vehicle (with its rotating-mass factor) plus all
    /// shafts, J.
    pub fn kinetic_energy_j(&self) -> f64 {
        0.5 * self.m_eq * self.speed * self.speed
            + self.units.iter().map(|u| u.shaft_kinetic_j()).sum::<f64>()
    }

    fn shafts_kinetic_j(&self) -> f64 {
        self.units.iter().map(|u| u.shaft_kinetic_j()).sum()
    }

    /// Overall driveline ratio `i_GR i_Dif` of a unit in `gear`.
    #[inline]
    fn total_ratio(&self, k: usize, gear: u8) -> Option<f64> {
        self.units[k]
            .cfg
            .gearbox
            .total_ratio(gear, self.cfg.vehicle.differential_ratio)
    }

    #[inline]
    fn driveline_efficiency(&self, k: usize) -> f64 {
        self.units[k].cfg.gearbox.efficiency * self.cfg.vehicle.differential_efficiency
    }

    fn engaged_units(&self) -> usize {
        self.units.iter().filter(|u| u.gear >= 1).count().max(1)
    }

    /// The adhesion limit shared by the engaged units (at least one), N.
    fn force_share_n(&self) -> f64 {
        self.cfg.vehicle.max_tractive_force_n / self.engaged_units() as f64
    }

    /// Advances the train by `dt_s` with the command `cmd` on a track grade
    /// `grade_rad` (+ uphill). See the module doc.
    pub fn step(&mut self, dt_s: f64, cmd: &TrainCommand, grade_rad: f64) {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return;
        }
        let mut scratch = self.scratch.take().unwrap_or_default();
        let StepScratch { cmds, s, dc } = &mut *scratch;
        let commands::Sanitised {
            grade_rad: grade,
            friction_brake_n: fb_cmd,
            mut saturated,
        } = self.sanitise(cmd, grade_rad, cmds);
        self.clear_saturation_flags();

        // 1. discrete commands
        self.apply_discrete_commands(cmds, dt_s);

        // 2. sub-steps
        let n = self.units.len();
        let free = self.units.iter().any(|u| u.gear == 1);
        let nsub = if free {
            ((dt_s / CONVERTER_SUBSTEP_S - 1e-9).ceil() as usize).clamp(1, 100)
        } else {
            1
        };
        let h = dt_s / nsub as f64;
        let mut mg_loss = [0.0; MAX_UNITS];
        let v_start = self.speed;
        // twins of unit 0 in every sub-step (so also in their MG losses)
        let mut twins = [true; MAX_UNITS];
        for _ in 0..nsub {
            let t = self.substep(h, cmds, grade, fb_cmd, s, dc);
            for k in 0..n {
                twins[k] &= t[k];
            }
            for k in 0..n {
                mg_loss[k] += s[k].mg_loss_j;
            }
        }
        self.scratch = Some(scratch);
        self.time += dt_s;
        self.accel = (self.speed - v_start) / dt_s;

        // 3. thermal, measurements
        for k in 0..n {
            let u = &mut self.units[k];
            if let (Some(th), Some(mc)) = (u.thermal.as_mut(), u.cfg.motor_generator.as_ref()) {
                // the decay's `exp` once per period and conductance
                let x = crate::motor_generator::MgThermal::decay_exponent(mc, dt_s);
                let decay = match u.hints.thermal_decay {
                    Some((bits, d)) if bits == x.to_bits() => d,
                    _ => {
                        let d = x.exp();
                        u.hints.thermal_decay = Some((x.to_bits(), d));
                        d
                    }
                };
                th.step_decayed(mc, (mg_loss[k] / dt_s).max(0.0), decay);
            }
        }
        // `kinetic_energy_j` with the shafts' part kept for the next step
        let shafts = self.shafts_kinetic_j();
        self.ledger.kinetic_j = (0.5 * self.m_eq * self.speed * self.speed + shafts) - self.ke0;
        self.shafts_ke_j = Some(shafts);
        for m in &self.meas.units {
            saturated |= m.engine_saturated
                || m.mg_saturated
                || m.gearbox_saturated
                || m.clutch_overridden
                || m.gear_invalid;
        }
        saturated |= self.meas.batteries.iter().any(|b| b.saturated);
        self.saturated = saturated;
        if saturated {
            self.saturated_steps += 1;
        }
        // twins through every sub-step stay twins through the thermal step
        self.update_measurements_after(&twins);
    }
}
