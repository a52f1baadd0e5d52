//! The batteries' DC links in a sub-step: the battery limits cut the MG
//! power (the auxiliaries are served first), then the battery currents, the
//! SOC and the ledger.

use super::scratch::Scratch;
use super::Train;
use crate::battery::Battery;
use crate::config::MAX_UNITS;

/// What the limits stage leaves for the booking at the end of the sub-step
/// (the entries of the train's batteries; kept by the train between steps,
/// every entry read is written first).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct DcLink {
    /// Auxiliary power served per battery, W.
    aux_served_w: [f64; MAX_UNITS],
    /// `(U_OC, R_discharge, R_charge)` per battery at the sub-step's start.
    circuit: [(f64, f64, f64); MAX_UNITS],
    /// MG electric power on each battery after the cuts, W.
    mg_power_w: [f64; MAX_UNITS],
}

impl Train {
    /// MG electric power of the units on battery `b`, W.
    #[inline]
    fn mg_power_on_battery_w(&self, s: &[Scratch; MAX_UNITS], b: usize) -> f64 {
        (0..self.units.len())
            .filter(|&k| self.units[k].cfg.battery == Some(b))
            .map(|k| s[k].pe)
            .sum()
    }

    /// Cuts the MG torques of the units on each battery until the battery's
    /// power limits hold with the auxiliaries served first (at most four
    /// passes, the MG losses depend on the torque); flags the cuts.
    pub(super) fn dc_link_limits(&mut self, s: &mut [Scratch; MAX_UNITS], dc: &mut DcLink) {
        let n = self.units.len();
        let nb = self.batteries.len();
        for b in 0..nb {
            dc.circuit[b] = self.batteries[b].circuit();
            let lim = self.batteries[b].limits();
            let aux = self.aux_per_battery_w;
            // the MG power of `s` as it stands (`None` after a cut)
            let mut fresh = None;
            for _ in 0..4 {
                let p_mg = self.mg_power_on_battery_w(s, b);
                let p = p_mg + aux;
                let target = if p > lim.max_power_w && p_mg > 0.0 {
                    (lim.max_power_w - aux).max(0.0)
                } else if p < lim.min_power_w && p_mg < 0.0 {
                    lim.min_power_w - aux
                } else {
                    fresh = Some(p_mg);
                    break;
                };
                self.meas.batteries[b].saturated = true;
                let scale = if p_mg != 0.0 {
                    (target / p_mg).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                for k in 0..n {
                    if self.units[k].cfg.battery == Some(b) {
                        let u = &mut self.units[k];
                        self.meas.units[k].mg_saturated = true;
                        s[k].mm *= scale * 0.999_999;
                        let ws = u.shaft_speed_radps;
                        if let Some(mc) = &u.cfg.motor_generator {
                            s[k].pe = mc.electric_power_w(ws, s[k].mm * ws);
                        }
                    }
                }
            }
            let p_mg = fresh.unwrap_or_else(|| self.mg_power_on_battery_w(s, b));
            dc.mg_power_w[b] = p_mg;
            dc.aux_served_w[b] = aux.min((lim.max_power_w - p_mg).max(0.0));
            if dc.aux_served_w[b] < aux {
                self.meas.batteries[b].saturated = true;
            }
        }
    }

    /// Battery currents, voltages and SOC over the sub-step `h` s and their
    /// ledger entries (the MG powers as the limits stage left them: nothing
    /// changes them in between). A battery configured as battery 0, in its
    /// state and with its load, takes battery 0's new state (the same values;
    /// its ledger entries are booked as its own).
    pub(super) fn book_batteries(&mut self, dc: &DcLink, h: f64) {
        let nb = self.batteries.len();
        let mut twin = [false; MAX_UNITS];
        for b in 1..nb {
            twin[b] = self.twin_battery_cfg[b]
                && self.batteries[b].same_state(&self.batteries[0])
                && dc.mg_power_w[b].to_bits() == dc.mg_power_w[0].to_bits()
                && dc.aux_served_w[b].to_bits() == dc.aux_served_w[0].to_bits()
                && same_circuit(dc.circuit[b], dc.circuit[0]);
        }
        let mut i0 = 0.0;
        for b in 0..nb {
            let p_mg = dc.mg_power_w[b];
            let aux = self.aux_per_battery_w;
            let served = dc.aux_served_w[b];
            let p = p_mg + served;
            let (u_oc, rd, rc) = dc.circuit[b];
            let rr = if p > 0.0 { rd } else { rc };
            let i = if twin[b] {
                i0
            } else {
                Battery::current_with(u_oc, rr, p)
            };
            let l = &mut self.ledger;
            l.battery_terminal_j += p * h;
            l.battery_internal_loss_j += rr * i * i * h;
            l.battery_chemical_j += p * h + rr * i * i * h;
            l.aux_electric_j += served * h;
            l.aux_unserved_j += (aux - served) * h;
            if twin[b] {
                let (first, rest) = self.batteries.split_at_mut(1);
                rest[b - 1].copy_state_from(&first[0]);
            } else {
                let bat = &mut self.batteries[b];
                bat.current_a = i;
                bat.voltage_v = u_oc - rr * i;
                bat.set_soc(bat.soc - i * h / bat.cfg.capacity_as());
            }
            if b == 0 {
                i0 = i;
            }
            self.meas.batteries[b].resistance_ohm = rr;
            self.meas.batteries[b].aux_power_w = served;
        }
    }
}

/// Two batteries' `(U_OC, R_dis, R_chg)` are the same bit for bit.
#[inline]
fn same_circuit(a: (f64, f64, f64), b: (f64, f64, f64)) -> bool {
    a.0.to_bits() == b.0.to_bits()
        && a.1.to_bits() == b.1.to_bits()
        && a.2.to_bits() == b.2.to_bits()
}
