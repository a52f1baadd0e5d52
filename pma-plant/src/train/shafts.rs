//! The end of a sub-step per unit: the new shaft speeds (locked gears follow
//! the vehicle, the converter shaft its semi-implicit step, neutral and the
//! open engine their eq. 4) and the energy ledger with the same torques and
//! the mid-step speeds: fuel (eq. 3), PTO and aux generator, MG, converter,
//! gearbox and differential (η on the side of the power flow).

use super::substep::Scratch;
use super::Train;
use crate::config::MAX_UNITS;
use crate::power_unit::UnitCommand;

impl Train {
    /// Advances the shafts of every unit over the sub-step `h` s in which the
    /// vehicle reached `v1` m/s over `dist` m, and books the units' energy
    /// flows; `recuperating`: the wheels brake electrically (MG energy fed
    /// back while generating is counted as recuperated).
    pub(super) fn advance_shafts(
        &mut self,
        s: &mut [Scratch; MAX_UNITS],
        cmds: &[UnitCommand; MAX_UNITS],
        h: f64,
        v1: f64,
        dist: f64,
        recuperating: bool,
    ) {
        let n = self.units.len();
        let r = self.cfg.vehicle.wheel_radius_m;
        for k in 0..n {
            let sc = &mut s[k];
            let eta_gr = self.units[k].cfg.gearbox.efficiency;
            let eta_d = self.cfg.vehicle.differential_efficiency;
            let u = &mut self.units[k];
            let um = &mut self.meas.units[k];
            let l = &mut self.ledger;
            let we0 = u.engine_speed_radps;
            let ws0 = u.shaft_speed_radps;
            let js = u.shaft_inertia_kgm2();
            let je = u.engine_inertia_kgm2();
            // new shaft speed and mean shaft speed over the sub-step
            let (ws1, ws_mean) = if u.gear >= 2 {
                (v1 * sc.ratio / r, sc.ratio * dist / (r * h))
            } else {
                let j = js + if u.clutch_closed { je } else { 0.0 };
                let w1 = if u.gear == 1 {
                    sc.ws1
                } else {
                    ws0 + h * (sc.min - sc.mimp) / j
                };
                if w1 < 0.0 {
                    // the shaft stops: book the imbalance of the clamp as a shaft event
                    let work = (sc.min - sc.mimp) * 0.5 * ws0 * h;
                    l.shaft_events_j += work + 0.5 * j * ws0 * ws0;
                    (0.0, 0.5 * ws0)
                } else {
                    (w1, 0.5 * (ws0 + w1))
                }
            };
            let (we1, we_mean) = if u.clutch_closed {
                (ws1, ws_mean)
            } else if u.engine_running() {
                let w1 = (we0 + h * (sc.me - sc.mpto - sc.mag) / je).max(0.0);
                (w1, 0.5 * (we0 + w1))
            } else {
                (0.0, 0.0)
            };
            // engine
            if let (Some(e), true) = (&u.cfg.engine, u.engine_running()) {
                let mdot = e.fuel_rate_near_kgps(we0, sc.me, &mut u.hints.fuel);
                let chem = mdot * e.lower_heating_value_jpkg * h;
                let brake = sc.me * we_mean * h;
                l.fuel_kg += mdot * h;
                l.fuel_chemical_j += chem;
                l.engine_brake_j += brake;
                l.engine_loss_j += chem - brake;
                l.pto_j += sc.mpto * we_mean * h;
                let ag_shaft = sc.mag * we_mean * h;
                l.aux_generator_loss_j += ag_shaft - sc.ag_elec_w * h;
                l.aux_electric_j += sc.ag_elec_w * h;
                um.fuel_rate_kgps = mdot;
            } else {
                um.fuel_rate_kgps = 0.0;
                if u.cfg.aux_generator {
                    l.aux_unserved_j += self.aux_per_generator_w * h;
                }
            }
            // MG
            let mech = sc.mm * ws_mean * h;
            let elec = sc.pe * h;
            l.mg_mechanical_j += mech;
            l.mg_electric_j += elec;
            l.mg_loss_j += elec - mech;
            sc.mg_loss_j = elec - mech;
            if sc.pe < 0.0 && cmds[k].mg_power_w < 0.0 && recuperating {
                l.recuperated_j -= elec;
            }
            // driveline
            let (w_in, m_out) = match u.gear {
                0 => (0.0, 0.0),
                1 => {
                    let w_imp = sc.mimp * ws_mean * h;
                    let w_t = sc.mturb * sc.ratio * dist / r;
                    l.converter_loss_j += w_imp - w_t;
                    l.driveline_loss_j += w_imp - w_t;
                    (w_t, sc.mturb)
                }
                _ => (sc.min * ws_mean * h, sc.min),
            };
            if m_out >= 0.0 {
                let gbl = (1.0 - eta_gr) * w_in;
                let dl = (1.0 - eta_d) * eta_gr * w_in;
                l.gearbox_loss_j += gbl;
                l.differential_loss_j += dl;
                l.driveline_loss_j += gbl + dl;
            } else {
                let ww = -sc.force * dist;
                let dl = (1.0 - eta_d) * ww;
                let gbl = (1.0 - eta_gr) * eta_d * ww;
                l.gearbox_loss_j += gbl;
                l.differential_loss_j += dl;
                l.driveline_loss_j += gbl + dl;
            }
            u.shaft_speed_radps = ws1;
            u.engine_speed_radps = we1;
            um.engine_power_w = sc.me * we0;
            um.mg_power_w = sc.mm * ws0;
            um.engine_operating_point = (we0, sc.me);
            um.mg_operating_point = (ws0, sc.mm);
            um.mg_electric_power_w = sc.pe;
        }
    }
}
