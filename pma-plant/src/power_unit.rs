//! One parallel hybrid power unit (Fig. 2): engine, clutch, MG, torque-converter
//! gearbox, with its state, its commands and what it reports.
//!
//! The step itself couples the units through the vehicle and the batteries and
//! lives in [`crate::train`].

use crate::config::PowerUnitConfig;
use crate::engine::EngineState;
use crate::motor_generator::MgThermal;
use crate::table::{LookupMemo, SegmentHint};
use crate::torque_converter::ConverterHints;

/// What the controller commands to one power unit (pma-core `UnitOutputs`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitCommand {
    /// Engine requested to run.
    pub engine_on: bool,
    /// Engine gross brake power demand, W, `>= 0` (includes the PTO). With the
    /// clutch open the engine runs on its idle governor and this is ignored.
    pub engine_power_w: f64,
    /// MG mechanical power demand, W: + motor, − generator.
    pub mg_power_w: f64,
    /// Clutch between engine and MG closed.
    pub clutch_closed: bool,
    /// Gear, `0` = neutral, `1..=6` (1 = torque converter).
    pub gear: u8,
}

/// What one power unit reports after a step: sensors and the present limits of
/// its components (what they can deliver now).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitMeasurements {
    /// Engine crankshaft speed, rad/s.
    pub engine_speed_radps: f64,
    /// MG shaft = gearbox input (impeller) speed, rad/s.
    pub mg_speed_radps: f64,
    /// Converter turbine speed (gearbox side of gear 1), rad/s; equals the MG
    /// speed in a locked gear.
    pub turbine_speed_radps: f64,
    /// Engine fuelled and turning.
    pub engine_running: bool,
    /// Engine is cranking (start requested, not yet running).
    pub engine_starting: bool,
    /// Engine failed (or removed): it delivers nothing.
    pub engine_fault: bool,
    /// Engine full-load brake power at its present speed, W (0 when off or failed).
    pub engine_max_power_w: f64,
    /// Engine full-load brake power at the present MG (gearbox input) speed,
    /// W: what it could deliver with the clutch closed now (0 when off, failed
    /// or that speed is outside its range).
    pub engine_max_power_at_mg_speed_w: f64,
    /// Mechanical auxiliary power the engine shaft carries now, W, `>= 0`:
    /// the PTO plus, in the diesel reference, the auxiliary generator's shaft power.
    pub pto_power_w: f64,
    /// Part of `pto_power_w` taken by the engine-driven aux generator, W.
    pub aux_generator_shaft_power_w: f64,
    /// MG present maximum motor power (mechanical), W, `>= 0`, overload and derating included.
    pub mg_max_motor_power_w: f64,
    /// MG present maximum generator power magnitude (mechanical), W, `>= 0`.
    pub mg_max_generator_power_w: f64,
    /// MG winding temperature, K.
    pub mg_temperature_k: f64,
    /// MG left its overload mode (derated to the continuous rating or below).
    pub mg_derated: bool,
    /// MG failed (or absent): no torque.
    pub mg_fault: bool,
    /// Gearbox input power limit when driving, W, `>= 0` (torque, power and
    /// adhesion limits at the present speeds).
    pub gearbox_max_power_w: f64,
    /// Gearbox input power limit when braking, W, `<= 0`.
    pub gearbox_min_power_w: f64,
    /// Engaged gear, 0 = neutral.
    pub gear: u8,
    /// Clutch closed.
    pub clutch_closed: bool,
    /// Engine gross brake power delivered (last sub-step), W.
    pub engine_power_w: f64,
    /// MG mechanical power delivered (last sub-step), W.
    pub mg_power_w: f64,
    /// MG electric power drawn from the DC link (last sub-step), W.
    pub mg_electric_power_w: f64,
    /// Engine fuel mass flow (last sub-step), kg/s.
    pub fuel_rate_kgps: f64,
    /// Operating point of the engine in the last sub-step: crankshaft speed
    /// at its start, rad/s (the speed the fuel map was read at), and brake
    /// torque, N·m (`engine_power_w` is their product).
    pub engine_operating_point: (f64, f64),
    /// Operating point of the MG in the last sub-step: shaft speed at its
    /// start, rad/s (the speed the loss map was read at), and torque, N·m
    /// (+ motor; `mg_power_w` is their product).
    pub mg_operating_point: (f64, f64),
    /// The engine command was outside what the engine could deliver this step.
    pub engine_saturated: bool,
    /// The MG command was outside the MG's (or its battery's) limits this step.
    pub mg_saturated: bool,
    /// Gearbox torque/power or adhesion limit cut the input torque this step.
    pub gearbox_saturated: bool,
    /// The clutch command could not be followed (engine off/starting, anti-stall).
    pub clutch_overridden: bool,
    /// The gear command did not exist (replaced by neutral) or would have
    /// over-sped the input shaft (refused, the gear stays).
    pub gear_invalid: bool,
}

/// State of one power unit.
#[derive(Clone, Debug)]
pub struct PowerUnit {
    /// Parameters.
    pub cfg: PowerUnitConfig,
    /// Engine state.
    pub engine_state: EngineState,
    /// Engine speed, rad/s.
    pub engine_speed_radps: f64,
    /// MG/gearbox input speed, rad/s.
    pub shaft_speed_radps: f64,
    /// Engaged gear.
    pub gear: u8,
    /// Clutch state.
    pub clutch_closed: bool,
    /// MG thermal state.
    pub thermal: Option<MgThermal>,
    /// Injected engine failure.
    pub engine_fault: bool,
    /// Injected MG failure.
    pub mg_fault: bool,
    /// Where this unit's table lookups landed last (the plant's step starts
    /// each search there).
    pub(crate) hints: UnitHints,
}

/// The segments of a unit's tables where the step's lookups landed last
/// ([`crate::table::SegmentHint`]): the speeds and torques move little from
/// one step to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct UnitHints {
    /// Full-load curve at the engine speed (read at the end of a step and
    /// again, mostly at the same speed, at the start of the next).
    pub full_load_engine: LookupMemo,
    /// Full-load curve at the gearbox input speed (the clutch-closed limit).
    pub full_load_shaft: LookupMemo,
    /// PTO curve at the engine speed.
    pub pto: LookupMemo,
    /// `(bits of −Δt·α_w A'/m'c, e^that)`: the MG's thermal decay over the
    /// last step (the same for every step of one period).
    pub thermal_decay: Option<(u64, f64)>,
    /// `(gear, bits of the adhesion share, its wheel-torque quotients)`
    /// ([`crate::gearbox::Traction::wheel_torque_quotients`]: the same while
    /// the gear and the number of engaged units stay).
    pub traction: Option<(u8, u64, (f64, f64))>,
    /// Fuel map (speed, torque).
    pub fuel: [SegmentHint; 2],
    /// MG loss map (speed, torque).
    pub mg_loss: [SegmentHint; 2],
    /// The converter's tables.
    pub converter: ConverterHints,
}

impl PowerUnit {
    /// A unit at rest: engine off, neutral, clutch open.
    pub fn new(cfg: &PowerUnitConfig) -> Self {
        let thermal = cfg.motor_generator.as_ref().map(MgThermal::new);
        Self {
            cfg: cfg.clone(),
            engine_state: EngineState::Off,
            engine_speed_radps: 0.0,
            shaft_speed_radps: 0.0,
            gear: 0,
            clutch_closed: false,
            thermal,
            engine_fault: cfg.engine.is_none(),
            mg_fault: cfg.motor_generator.is_none(),
            hints: UnitHints::default(),
        }
    }

    /// Engine running (fuelled, turning).
    #[inline]
    pub fn engine_running(&self) -> bool {
        matches!(self.engine_state, EngineState::Running) && !self.engine_fault
    }

    /// Inertia of the MG rotor and gearbox input (impeller), kg·m².
    #[inline]
    pub fn shaft_inertia_kgm2(&self) -> f64 {
        self.cfg.gearbox.input_inertia_kgm2
            + self
                .cfg
                .motor_generator
                .as_ref()
                .map_or(0.0, |m| m.inertia_kgm2)
    }

    /// Engine inertia, kg·m² (0 without engine).
    #[inline]
    pub fn engine_inertia_kgm2(&self) -> f64 {
        self.cfg.engine.as_ref().map_or(0.0, |e| e.inertia_kgm2)
    }

    /// Kinetic energy of the unit's shafts, J.
    #[inline]
    pub fn shaft_kinetic_j(&self) -> f64 {
        0.5 * self.shaft_inertia_kgm2() * self.shaft_speed_radps * self.shaft_speed_radps
            + 0.5 * self.engine_inertia_kgm2() * self.engine_speed_radps * self.engine_speed_radps
    }
}
