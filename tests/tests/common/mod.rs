//! Shared checks of the workspace tests.
#![allow(dead_code)]

use pma_core::signals::{Inputs, Outputs};

/// The charge factor's law (eqs. 28–31) checked on every step of a closed
/// loop, from the controller's inputs and outputs alone: ϱ is updated in
/// step k from the battery currents measured in its inputs, with the fuel of
/// eq. 31 counted only when the previous command charged with the engine
/// (clutch closed, engine on, MGs generating, battery power < 0, fuel > 0).
/// * every connected battery discharging (I > 0): ϱ held bit for bit;
/// * every connected battery charging without engine charging in the previous
///   command (recuperation, or the engine only covering the auxiliaries): ϱ
///   does not fall (it rises while below 1 inside the window, by as much as
///   the account's f32 resolution shows). The held value is re-read from the
///   account at the next charge, which the f32 subtractions of the discharge
///   moved by at most 4 ε per discharging step: that much of a fall is
///   rounding, not fuel;
/// * engine charging counted: ϱ falls whenever the increment's charging
///   efficiency is below it (counted, not asserted per step: the increment
///   ratio is the controller's own η_ICE·η_MG).
#[derive(Debug, Default)]
pub struct RhoLaw {
    prev: Option<Outputs>,
    /// Batteries the controller reads (1 for a shared battery).
    pub batteries: usize,
    /// SOC window of the controller.
    pub soc_window: (f32, f32),
    /// Steps with every battery discharging (ϱ must be held).
    pub held: u64,
    /// Steps charging without engine fuel in which ϱ rose.
    pub risen: u64,
    /// Steps charging without engine fuel in which ϱ stayed (at 1, outside
    /// the window, or a charge below the account's resolution).
    pub free_at_bound: u64,
    /// Steps charging with engine fuel counted in which ϱ fell.
    pub fell: u64,
    /// Steps charging with engine fuel counted.
    pub engine_charging: u64,
    /// Law violations (the first few, described).
    pub violations: Vec<String>,
    /// Number of law violations.
    pub violation_count: u64,
    /// Discharging steps since the last charge.
    discharge_run: u64,
    /// Lowest and highest ϱ seen.
    pub range: (f32, f32),
}

impl RhoLaw {
    /// A checker for `batteries` batteries and the SOC window `(min, max)`.
    pub fn new(batteries: usize, soc_window: (f32, f32)) -> Self {
        RhoLaw {
            batteries,
            soc_window,
            range: (f32::INFINITY, f32::NEG_INFINITY),
            ..RhoLaw::default()
        }
    }

    /// Starts counting afresh (the last step is kept: the law continues).
    pub fn reset_counts(&mut self) {
        let prev = self.prev.take();
        let discharge_run = self.discharge_run;
        *self = RhoLaw {
            prev,
            discharge_run,
            ..RhoLaw::new(self.batteries, self.soc_window)
        };
    }

    fn violation(&mut self, what: String) {
        self.violation_count += 1;
        if self.violations.len() < 8 {
            self.violations.push(what);
        }
    }

    /// One controller step.
    pub fn observe(&mut self, x: &Inputs, o: &Outputs) {
        let rho = o.diagnostics.charge_factor;
        self.range = (self.range.0.min(rho), self.range.1.max(rho));
        let Some(prev) = self.prev.replace(*o) else {
            return;
        };
        let before = prev.diagnostics.charge_factor;
        let bats = &x.batteries[..self.batteries];
        if bats.iter().any(|b| !b.connected || b.fault) {
            return;
        }
        let soc = bats.iter().map(|b| b.soc).sum::<f32>() / self.batteries as f32;
        let in_window = soc >= self.soc_window.0 && soc <= self.soc_window.1;
        let p_mg: f32 = prev.units.iter().map(|u| u.mg_power_w).sum();
        let d = &prev.diagnostics;
        let engine_charged = prev.units[0].clutch_closed
            && prev.units[0].engine_on
            && d.battery_power_w < 0.0
            && p_mg < 0.0
            && d.fuel_power_w > 0.0;
        let discharging = bats.iter().all(|b| b.current_a > 0.0);
        let run = self.discharge_run;
        self.discharge_run = if discharging { run + 1 } else { 0 };
        if discharging {
            self.held += 1;
            if rho != before {
                self.violation(format!("discharging: ϱ {before} → {rho}"));
            }
        } else if bats.iter().all(|b| b.current_a < 0.0) {
            if !engine_charged {
                // free charge: ϱ never falls; it rises while below 1 inside
                // the window (unless the charge is below the f32 resolution
                // of the account, e.g. the µA of a balanced halt)
                // a held ϱ is re-read from E*_BAT/E*_ChrgFuel at the next
                // charge; each f32 subtraction of a discharge moves that
                // ratio by at most 2 ulp (2 × 2^-24 relative each side)
                let drift = (run as f32 + 1.0) * 4.0 * f32::EPSILON * before;
                if rho < before - drift {
                    let i: Vec<f32> = bats.iter().map(|b| b.current_a).collect();
                    self.violation(format!(
                        "charging without fuel: ϱ {before} → {rho}, I {i:?} A, previous {:?} clutch {} engine {} P_ICE {} W P_bat {} W P_MG {p_mg} W, now {:?}",
                        prev.mode,
                        prev.units[0].clutch_closed,
                        prev.units[0].engine_on,
                        prev.units.iter().map(|u| u.engine_power_w).sum::<f32>(),
                        d.battery_power_w,
                        o.mode
                    ));
                } else if rho > before {
                    self.risen += 1;
                } else {
                    self.free_at_bound += 1;
                }
            } else if in_window {
                self.engine_charging += 1;
                if rho < before {
                    self.fell += 1;
                }
            }
        }
    }
}
