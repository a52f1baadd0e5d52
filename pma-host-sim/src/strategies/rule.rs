//! A rule-based baseline (the kind of strategy the publication's earlier PMA
//! version used): an SOC-window thermostat with a power-following engine.
//!
//! * **Traction**: pure electric while the SOC is above the window's lower
//!   edge, the request per unit is below [`ELECTRIC_MAX_FRACTION`] of the MG's
//!   present motor limit and the battery can deliver it; otherwise the engine
//!   follows the request. Below the SOC target the engine adds a charging
//!   power proportional to the SOC deficit (thermostat, up to
//!   [`CHARGE_MAX_W`] per unit); the MG assists when the engine alone cannot
//!   meet the request.
//! * **Braking**: clutch open, engine idling; the MG recuperates what its
//!   generator limit and the battery's charge limit allow (nothing above
//!   `soc_max`), the friction brakes take the rest.
//! * **Halt**: the engine runs the auxiliaries through the MG (charge
//!   neutral), and charges at [`CHARGE_MAX_W`] per unit below the window.
//!
//! Battery power is estimated with the constant MG efficiency
//! [`MG_EFFICIENCY_ESTIMATE`] and kept inside the current limits with a 5 %
//! margin.

use super::{uncontrolled_step, UnitGears, MG_EFFICIENCY_ESTIMATE};
use crate::strategy::{DriveStyle, Identity, Request, StartStop, StepInfo, Strategy};
use pma_core::params::ValidParams;
use pma_core::signals::{DriveEvent, Mode};
use pma_plant::{TrainCommand, TrainMeasurements, UnitCommand};

/// Half-width of the SOC window around the target, fraction.
pub const SOC_WINDOW: f64 = 0.05;
/// Pure electric up to this fraction of the MG's present motor limit, -.
pub const ELECTRIC_MAX_FRACTION: f64 = 0.6;
/// Largest thermostat charging power per unit (mechanical, at the MG), W.
pub const CHARGE_MAX_W: f64 = 60_000.0;
/// Charging power per unit per unit SOC deficit, W.
pub const CHARGE_GAIN_W_PER_SOC: f64 = 2.0e6;
/// Margin kept from the battery current limits, fraction.
const CURRENT_MARGIN: f64 = 0.05;

/// The rule-based strategy.
#[derive(Clone, Debug)]
pub struct Rule {
    shift: UnitGears,
    soc_target: f64,
    soc_max: f64,
}

impl Rule {
    /// The strategy for a train calibrated as `p` (SOC target and upper bound from `p`).
    pub fn new(p: &ValidParams) -> Self {
        Rule {
            shift: UnitGears::new(p),
            soc_target: f64::from(p.soc_target),
            soc_max: f64::from(p.soc_max),
        }
    }
}

impl Strategy for Rule {
    fn identity(&self) -> Identity {
        Identity {
            name: "rule",
            start_stop: StartStop::Off,
            drive_style: DriveStyle::Hybrid,
            soc_target: self.soc_target,
        }
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        _dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        let n = m.units.len().max(1);
        let event = request.drive_event;
        let share = request.traction_power_w / n as f64;
        let shared = m.batteries.len() == 1 && n > 1;
        let mut infeasible = false;
        let mut friction = 0.0;
        let mut units = Vec::with_capacity(n);
        let mut modes = Vec::with_capacity(n);
        for (i, u) in m.units.iter().enumerate() {
            let b = m.batteries.get(if shared { 0 } else { i });
            let users = if shared { n as f64 } else { 1.0 };
            let soc = b.map(|b| b.soc).unwrap_or(0.0);
            let healthy = b.map(|b| b.connected && !b.fault).unwrap_or(false) && !u.mg_fault;
            // Electric power this unit may draw from / push into its battery, W.
            let (dis_w, chg_w, aux_w) = match b {
                Some(b) if healthy => (
                    b.voltage_v * b.max_discharge_current_a * (1.0 - CURRENT_MARGIN) / users,
                    b.voltage_v * b.max_charge_current_a * (1.0 - CURRENT_MARGIN) / users,
                    b.aux_power_w / users,
                ),
                _ => (0.0, 0.0, 0.0),
            };
            // MG mechanical limits that keep the battery inside its limits.
            let motor_max = if healthy {
                u.mg_max_motor_power_w
                    .min(((dis_w - aux_w) * MG_EFFICIENCY_ESTIMATE).max(0.0))
            } else {
                0.0
            };
            let gen_max = if healthy {
                u.mg_max_generator_power_w
                    .min(((chg_w + aux_w) / MG_EFFICIENCY_ESTIMATE).max(0.0))
            } else {
                0.0
            };
            // Generator power that carries the auxiliaries (charge neutral).
            let aux_gen = (aux_w / MG_EFFICIENCY_ESTIMATE).min(gen_max);
            let deficit = (self.soc_target - soc).max(0.0);
            let charge = if healthy {
                (CHARGE_GAIN_W_PER_SOC * deficit).min(CHARGE_MAX_W)
            } else {
                0.0
            };
            let gear = self.shift.select(i, m, u, share, event == DriveEvent::Halt);
            let engine_limit = if u.engine_running {
                crate::mapping::engine_limit_w(m, u)
            } else {
                0.0
            };
            let engine_room = (engine_limit - u.pto_power_w).max(0.0);
            let cmd;
            let mode;
            match event {
                DriveEvent::Acceleration | DriveEvent::Cruising if share > 0.0 => {
                    let want = share.min(u.gearbox_max_power_w.max(0.0));
                    if want < share {
                        infeasible = true;
                    }
                    let electric_ok = healthy
                        && soc > self.soc_target - SOC_WINDOW
                        && want <= ELECTRIC_MAX_FRACTION * u.mg_max_motor_power_w
                        && want <= motor_max;
                    if electric_ok {
                        mode = Mode::PureElectric;
                        cmd = UnitCommand {
                            engine_on: true,
                            engine_power_w: u.pto_power_w.min(u.engine_max_power_w),
                            mg_power_w: want,
                            clutch_closed: false,
                            gear,
                        };
                    } else {
                        // Engine follows; the MG charges (or carries the aux)
                        // from the engine, or assists when the engine is short.
                        let gen = charge.max(aux_gen).min(gen_max);
                        let (engine, mg) = if want + gen <= engine_room {
                            (want + gen, -gen)
                        } else if want <= engine_room {
                            (engine_room, -(engine_room - want))
                        } else {
                            let mg = (want - engine_room).min(motor_max);
                            if engine_room + mg < want - 1e-6 {
                                infeasible = true;
                            }
                            (engine_room, mg)
                        };
                        mode = if mg > 0.0 {
                            Mode::Combined
                        } else if -mg > aux_gen + 1.0 {
                            Mode::Charge
                        } else {
                            Mode::PureIce
                        };
                        cmd = UnitCommand {
                            engine_on: true,
                            engine_power_w: (engine + u.pto_power_w).min(engine_limit),
                            mg_power_w: mg,
                            clutch_closed: true,
                            gear,
                        };
                    }
                }
                DriveEvent::Halt => {
                    let gen = if soc < self.soc_target - SOC_WINDOW {
                        CHARGE_MAX_W.max(aux_gen).min(gen_max)
                    } else {
                        aux_gen
                    };
                    let gen = gen.min(engine_room);
                    mode = if gen > aux_gen {
                        Mode::HaltCharge
                    } else {
                        Mode::NormalHalt
                    };
                    cmd = UnitCommand {
                        engine_on: true,
                        engine_power_w: (gen + u.pto_power_w).min(engine_limit),
                        mg_power_w: -gen,
                        clutch_closed: true,
                        gear: 0,
                    };
                }
                _ => {
                    // Braking or coasting: recuperate what the limits allow.
                    let brake = (-share).max(0.0);
                    let rec_max = if soc < self.soc_max {
                        gen_max.min(-u.gearbox_min_power_w.min(0.0))
                    } else {
                        aux_gen.min(-u.gearbox_min_power_w.min(0.0))
                    };
                    let rec = brake.min(rec_max);
                    friction += brake - rec;
                    mode = Mode::Recuperation;
                    cmd = UnitCommand {
                        engine_on: true,
                        engine_power_w: u.pto_power_w.min(u.engine_max_power_w),
                        mg_power_w: -rec,
                        clutch_closed: false,
                        gear,
                    };
                }
            }
            units.push(cmd);
            modes.push(mode);
        }
        let mode = modes.first().copied().unwrap_or(Mode::NormalHalt);
        uncontrolled_step(units, friction, mode, event, infeasible)
    }
}
