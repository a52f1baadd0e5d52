//! Twin units: a unit configured as unit 0, in unit 0's state bit for bit and
//! commanded as unit 0 computes what unit 0 computes, so the step takes
//! unit 0's torques, flows and measurements for it instead of computing them
//! again (the synchronous topologies command every unit alike). The energy
//! ledger still books every unit's terms, in the same order, so the results
//! are the same bit for bit as computing each unit. The same for a battery
//! configured as battery 0, in its state and with the same load.

use super::Train;
use crate::config::{PowerUnitConfig, MAX_UNITS};
use crate::engine::EngineState;
use crate::power_unit::{PowerUnit, UnitCommand};

/// The configuration without the battery index, for comparison: `Debug`
/// tells `-0.0` from `0.0` and prints NaN, so equal text means the same
/// values bit for bit.
fn config_text(c: &PowerUnitConfig) -> String {
    let mut c = c.clone();
    c.battery = c.battery.map(|_| 0);
    format!("{c:?}")
}

/// The same command bit for bit.
#[inline]
fn same_command(a: &UnitCommand, b: &UnitCommand) -> bool {
    a.engine_on == b.engine_on
        && a.engine_power_w.to_bits() == b.engine_power_w.to_bits()
        && a.mg_power_w.to_bits() == b.mg_power_w.to_bits()
        && a.clutch_closed == b.clutch_closed
        && a.gear == b.gear
}

/// The same state bit for bit (what a unit's step and measurements read of
/// it; the table hints only speed lookups up).
#[inline]
pub(super) fn same_state(a: &PowerUnit, b: &PowerUnit) -> bool {
    let engine = match (a.engine_state, b.engine_state) {
        (EngineState::Off, EngineState::Off) | (EngineState::Running, EngineState::Running) => true,
        (EngineState::Starting { remaining_s: x }, EngineState::Starting { remaining_s: y }) => {
            x.to_bits() == y.to_bits()
        }
        _ => false,
    };
    let thermal = match (&a.thermal, &b.thermal) {
        (None, None) => true,
        (Some(x), Some(y)) => {
            x.temperature_k.to_bits() == y.temperature_k.to_bits() && x.derated == y.derated
        }
        _ => false,
    };
    engine
        && thermal
        && a.engine_speed_radps.to_bits() == b.engine_speed_radps.to_bits()
        && a.shaft_speed_radps.to_bits() == b.shaft_speed_radps.to_bits()
        && a.gear == b.gear
        && a.clutch_closed == b.clutch_closed
        && a.engine_fault == b.engine_fault
        && a.mg_fault == b.mg_fault
}

impl Train {
    /// Recomputes which units and batteries are configured as unit 0 and
    /// battery 0 (after construction and after a configuration change).
    pub(super) fn update_twin_configs(&mut self) {
        let n = self.units.len();
        let nb = self.batteries.len();
        let bat_text: Vec<String> = self
            .batteries
            .iter()
            .map(|b| format!("{:?}", b.cfg))
            .collect();
        self.twin_battery_cfg = [false; MAX_UNITS];
        for b in 1..nb.min(MAX_UNITS) {
            self.twin_battery_cfg[b] = bat_text[b] == bat_text[0];
        }
        self.twin_cfg = [false; MAX_UNITS];
        if n == 0 {
            return;
        }
        let first = config_text(&self.units[0].cfg);
        let bat0 = self.units[0].cfg.battery;
        for k in 1..n.min(MAX_UNITS) {
            let bat_k = self.units[k].cfg.battery;
            let battery_alike = match (bat0, bat_k) {
                (None, None) => true,
                (Some(a), Some(b)) => a == b || bat_text[b] == bat_text[a],
                _ => false,
            };
            self.twin_cfg[k] = battery_alike && config_text(&self.units[k].cfg) == first;
        }
    }

    /// Per unit: a twin of unit 0 now (configuration, state, command under
    /// `cmds`); unit 0 is no twin of itself.
    #[inline]
    pub(super) fn unit_twins(&self, cmds: &[UnitCommand; MAX_UNITS]) -> [bool; MAX_UNITS] {
        let mut t = [false; MAX_UNITS];
        for k in 1..self.units.len() {
            t[k] = self.twin_cfg[k]
                && same_command(&cmds[k], &cmds[0])
                && same_state(&self.units[k], &self.units[0]);
        }
        t
    }

    /// Per unit: a twin of unit 0 for the measurements (configuration,
    /// state, and its battery's fault as unit 0's battery's); `stepped`:
    /// the units known to be twins in configuration and state (stepped alike
    /// from the same state), whose state is not compared again.
    #[inline]
    pub(super) fn measurement_twins(&self, stepped: &[bool; MAX_UNITS]) -> [bool; MAX_UNITS] {
        let mut t = [false; MAX_UNITS];
        let fault_of = |u: &PowerUnit| u.cfg.battery.map(|b| self.batteries[b].fault);
        for k in 1..self.units.len() {
            t[k] = (stepped[k] || (self.twin_cfg[k] && same_state(&self.units[k], &self.units[0])))
                && fault_of(&self.units[k]) == fault_of(&self.units[0]);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrainConfig;
    use crate::train::TrainCommand;

    /// A drive with the units commanded alike (twins), through neutral, the
    /// converter and the locked gears, braking into the battery limits, and
    /// from step 2000 apart now and then (the twins part: their MG
    /// temperatures and SOCs differ from then on).
    fn command(step: usize) -> TrainCommand {
        let gear = match step {
            0..=99 => 0,
            100..=699 => 1,
            700..=1499 => 2,
            _ => 3,
        };
        let mg = match step % 400 {
            0..=299 => 150e3,
            _ => -400e3,
        };
        let mut cmd = TrainCommand::idle(2);
        for (k, u) in cmd.units.iter_mut().enumerate() {
            u.engine_on = step > 20;
            u.clutch_closed = step > 150;
            u.gear = gear;
            u.engine_power_w = 120e3;
            u.mg_power_w = mg;
            if k == 1 && step >= 2000 && step % 9 == 4 {
                u.mg_power_w = 0.5 * mg;
            }
        }
        cmd
    }

    fn run(cfg: &TrainConfig, use_twins: bool, dt_s: f64) -> Vec<String> {
        let mut t = Train::new(cfg, 0.55).unwrap();
        if !use_twins {
            t.twin_cfg = [false; MAX_UNITS];
            t.twin_battery_cfg = [false; MAX_UNITS];
        }
        let mut log = Vec::new();
        let mut alike = 0;
        for step in 0..2500 {
            t.step(dt_s, &command(step), 0.004);
            log.push(format!("{:?} {:?}", t.measurements_ref(), t.energy()));
            if same_state(&t.units[1], &t.units[0]) {
                alike += 1;
            }
        }
        assert!(
            (1990..2010).contains(&alike),
            "the units were alike in {alike} steps"
        );
        log
    }

    #[test]
    fn twins_step_as_every_unit_computed() {
        for name in ["vt642-hybrid", "vt642-shared-battery"] {
            let cfg = TrainConfig::preset(name).unwrap();
            let t = Train::new(&cfg, 0.55).unwrap();
            assert!(t.twin_cfg[1], "{name}: unit 1 is configured as unit 0");
            // one sub-step per step, and five in first gear
            for dt_s in [0.01, 0.05] {
                let (with, without) = (run(&cfg, true, dt_s), run(&cfg, false, dt_s));
                for (k, (a, b)) in with.iter().zip(without.iter()).enumerate() {
                    assert_eq!(a, b, "{name}, dt {dt_s} s: step {k}");
                }
            }
        }
    }

    #[test]
    fn a_changed_unit_is_no_twin() {
        let cfg = TrainConfig::preset("vt642-hybrid").unwrap();
        let mut t = Train::new(&cfg, 0.55).unwrap();
        assert!(t.twin_cfg[1] && t.twin_battery_cfg[1]);
        t.set_mg_cooling_factor(1, 0.5);
        assert!(!t.twin_cfg[1]);
        let mut other = cfg.clone();
        other.batteries[1].cells_in_parallel += 1;
        let t = Train::new(&other, 0.55).unwrap();
        assert!(!t.twin_battery_cfg[1] && !t.twin_cfg[1]);
    }
}
