//! The conventional reference (§5): pure ICE with the conventional drive
//! strategy; the electric auxiliaries come from a generator driven by the
//! engine.
//!
//! On a hybrid train the MG plays the engine-driven generator: the clutch
//! stays closed and the MG generates exactly the electric auxiliary power, so
//! the battery neither helps nor stores (a feedback on the measured battery
//! power keeps its power at zero; SOC stays where it started). While braking
//! and at halt the gearbox is in neutral, so the engine, idling, drives the
//! generator and the friction brakes take the whole braking power: no energy
//! is recuperated. On a train without MGs the auxiliaries are the plant's
//! business (its alternator) and the MG commands are zero.

use super::{uncontrolled_step, UnitGears, MG_EFFICIENCY_ESTIMATE};
use crate::strategy::{DriveStyle, Identity, Request, StartStop, StepInfo, Strategy};
use pma_core::params::ValidParams;
use pma_core::signals::{DriveEvent, Mode};
use pma_plant::{TrainCommand, TrainMeasurements, UnitCommand};

/// Time constant of the battery-power feedback, s.
const BATTERY_FEEDBACK_TAU_S: f64 = 2.0;

/// The conventional strategy.
#[derive(Clone, Debug)]
pub struct Conventional {
    shift: UnitGears,
    /// Per battery: extra generator power that cancels the measured battery power, W.
    trim_w: Vec<f64>,
    soc_target: f64,
}

impl Conventional {
    /// The strategy for a train calibrated as `p`.
    pub fn new(p: &ValidParams) -> Self {
        Conventional {
            shift: UnitGears::new(p),
            trim_w: Vec::new(),
            soc_target: f64::from(p.soc_target),
        }
    }
}

impl Strategy for Conventional {
    fn identity(&self) -> Identity {
        Identity {
            name: "conventional",
            start_stop: StartStop::Off,
            drive_style: DriveStyle::Conventional,
            soc_target: self.soc_target,
        }
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        let n = m.units.len().max(1);
        let event = request.drive_event;
        if self.trim_w.len() != m.batteries.len() {
            self.trim_w = vec![0.0; m.batteries.len()];
        }
        // Battery-power feedback: generate what the battery delivers.
        let k = (dt_s / BATTERY_FEEDBACK_TAU_S).min(1.0);
        for (t, b) in self.trim_w.iter_mut().zip(m.batteries.iter()) {
            *t += k * b.voltage_v * b.current_a;
        }
        let share = request.traction_power_w / n as f64;
        let traction = share > 0.0 && event != DriveEvent::Halt;
        let mut infeasible = false;
        let mut units = Vec::with_capacity(n);
        let mut friction = if request.traction_power_w < 0.0 {
            -request.traction_power_w
        } else {
            0.0
        };
        // Batteries per unit: one each, or one shared by every unit.
        let per_battery_units = if m.batteries.len() == 1 { n } else { 1 };
        for (i, u) in m.units.iter().enumerate() {
            let bi = if m.batteries.len() == 1 { 0 } else { i };
            // What the engine can carry beyond its PTO (nothing while it starts).
            let engine_limit = crate::mapping::engine_limit_w(m, u);
            let engine_room = if u.engine_running {
                (engine_limit - u.pto_power_w).max(0.0)
            } else {
                0.0
            };
            let gen_mech = match m.batteries.get(bi) {
                Some(b) if !u.mg_fault && u.mg_max_generator_power_w > 0.0 => {
                    let e = (b.aux_power_w + self.trim_w[bi]) / per_battery_units as f64;
                    (e / MG_EFFICIENCY_ESTIMATE)
                        .clamp(0.0, u.mg_max_generator_power_w)
                        .min(engine_room)
                }
                _ => 0.0,
            };
            let gear = self.shift.select(i, m, u, share, event == DriveEvent::Halt);
            let (gear, shaft) = if traction {
                let room = (engine_room - gen_mech).max(0.0);
                let want = share.min(u.gearbox_max_power_w.max(0.0));
                if want < share || room < want {
                    infeasible = true;
                }
                (gear, want.min(room))
            } else {
                (0, 0.0)
            };
            let engine = (shaft + u.pto_power_w + gen_mech).clamp(0.0, engine_limit.max(0.0));
            units.push(UnitCommand {
                engine_on: true,
                engine_power_w: engine,
                mg_power_w: -gen_mech,
                clutch_closed: true,
                gear,
            });
        }
        if !traction && request.traction_power_w > 0.0 {
            // A small positive request at standstill (the driver releasing the
            // brakes): nothing to deliver yet.
            friction = 0.0;
        }
        let mode = if event == DriveEvent::Halt {
            Mode::NormalHalt
        } else {
            Mode::PureIce
        };
        uncontrolled_step(units, friction, mode, event, infeasible)
    }
}
