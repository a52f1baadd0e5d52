//! Stage 2 of the step, one sub-step: torques from the commands within the
//! components' limits, the DC link ([`super::dc_link`]), the driveline
//! forces, the vehicle's eq. (1), then the shafts and the ledger
//! ([`super::shafts`]).

use super::scratch::Scratch;
use super::Train;
use crate::config::MAX_UNITS;
use crate::gearbox::{cut_input_torques, wheel_force_n, Traction};
use crate::power_unit::UnitCommand;
use crate::shaft::torque_for_power_nm;

impl Train {
    pub(super) fn substep(
        &mut self,
        h: f64,
        cmds: &[UnitCommand; MAX_UNITS],
        grade: f64,
        fb_cmd: f64,
        s: &mut [Scratch; MAX_UNITS],
        dc: &mut super::dc_link::DcLink,
    ) -> [bool; MAX_UNITS] {
        let twins = self.unit_twins(cmds);
        self.torques(cmds, s, &twins);
        self.dc_link_limits(s, dc);
        // the battery limits may have cut a twin's MG otherwise than unit 0's
        let mut twins = twins;
        for k in 1..self.units.len() {
            twins[k] &=
                s[k].mm.to_bits() == s[0].mm.to_bits() && s[k].pe.to_bits() == s[0].pe.to_bits();
        }
        let (f_raw, m_eff) = self.driveline_forces(s, h, &twins);
        let f_adh = self.cfg.vehicle.max_tractive_force_n;
        let f_drive = if f_raw > f_adh { f_adh } else { f_raw };

        // vehicle, eq. (1); sin/cos of the grade cached (piecewise constant along a track)
        if grade != self.grade_trig.0 {
            self.grade_trig = crate::vehicle::grade_trig(grade);
        }
        let (_, sin_a, cos_a) = self.grade_trig;
        let v0 = self.speed;
        let mo = self
            .cfg
            .vehicle
            .advance(v0, f_drive, fb_cmd, m_eff, (sin_a, cos_a), h);
        let dist = mo.distance_m;
        let moving = dist > 0.0;
        let drag_w = if v0 > 0.0 { mo.drag_n } else { 0.0 };
        let l = &mut self.ledger;
        if moving {
            l.rolling_resistance_j += mo.rolling_n * dist;
            l.aero_drag_j += drag_w * dist;
            l.resistance_j += (mo.rolling_n + drag_w) * dist;
            l.potential_j += mo.grade_n * dist;
            l.friction_brake_j += fb_cmd * dist;
            l.wheel_slip_j += (f_raw - f_drive) * dist;
            l.driveline_loss_j += (f_raw - f_drive) * dist;
        }
        self.wheel_force = f_drive;
        self.fb_force = if v0 <= 0.0 && !moving {
            fb_cmd.max(0.0)
        } else {
            fb_cmd
        };
        self.speed = mo.speed_mps;
        self.position += dist;

        let recuperating = fb_cmd >= 0.0 && f_drive < 0.0;
        self.advance_shafts(s, cmds, h, mo.speed_mps, dist, recuperating, &twins);
        self.book_batteries(dc, h);
        twins
    }

    /// Torques from the commands at the present speeds within the limits of
    /// the converter, the MG, the engine's governor and the gearbox, written
    /// into `s` (every entry reset first); a twin of unit 0 (`twins`) takes
    /// unit 0's.
    fn torques(
        &mut self,
        cmds: &[UnitCommand; MAX_UNITS],
        s: &mut [Scratch; MAX_UNITS],
        twins: &[bool; MAX_UNITS],
    ) {
        let n = self.units.len();
        let veh = &self.cfg.vehicle;
        let r = veh.wheel_radius_m;
        let v0 = self.speed;
        let f_share = self.f_share;
        let gen_eff = self.cfg.auxiliaries.generator_efficiency;
        // unit 0's cuts of the MG, engine and gearbox torques (for its twins)
        let mut cuts0 = [false; 3];
        for k in 0..n {
            if twins[k] {
                s[k] = s[0];
                let um = &mut self.meas.units[k];
                um.mg_saturated |= cuts0[0];
                um.engine_saturated |= cuts0[1];
                um.gearbox_saturated |= cuts0[2];
                continue;
            }
            // every entry reset first (a twin's is overwritten with unit 0's)
            s[k] = Scratch::default();
            let mut cuts = [false; 3];
            let c = cmds[k];
            let eta = self.driveline_efficiency(k);
            let ratio = self.total_ratio(k, self.units[k].gear).unwrap_or(0.0);
            let u = &mut self.units[k];
            let um = &mut self.meas.units[k];
            let sc = &mut s[k];
            sc.ratio = ratio;
            let we = u.engine_speed_radps;
            let ws = u.shaft_speed_radps;
            let gear = u.gear;
            // converter torques (depend on speeds only)
            if gear == 1 {
                let wt = v0 * ratio / r;
                let (mi, mt) =
                    u.cfg
                        .torque_converter
                        .torques_near_nm(ws, wt, &mut u.hints.converter);
                sc.mimp = mi;
                sc.mturb = mt;
            }
            // MG
            if let (Some(mc), Some(th), false) = (&u.cfg.motor_generator, &u.thermal, u.mg_fault) {
                let (m, cut) = th.torque_for_power_nm(mc, c.mg_power_w, ws);
                cuts[0] = cut;
                sc.mm = m;
            } else if c.mg_power_w != 0.0 {
                cuts[0] = true;
            }
            // engine and its auxiliaries
            if let (Some(e), true) = (&u.cfg.engine, u.engine_running()) {
                sc.mpto = torque_for_power_nm(u.cfg.pto.power_near_w(we, &mut u.hints.pto), we);
                if u.cfg.aux_generator {
                    sc.ag_elec_w = self.aux_per_generator_w;
                    sc.mag = torque_for_power_nm(self.aux_per_generator_w / gen_eff, we);
                }
                if u.clutch_closed {
                    let hold = (gear <= 1)
                        .then(|| (sc.mpto + sc.mag + sc.mimp - sc.mm, u.shaft_inertia_kgm2()));
                    let (m, cut) = e.coupled_torque_near_nm(
                        we,
                        c.engine_power_w,
                        hold,
                        &mut u.hints.full_load_engine,
                    );
                    cuts[1] = cut;
                    sc.me = m;
                } else {
                    sc.me =
                        e.idle_torque_near_nm(we, sc.mpto + sc.mag, &mut u.hints.full_load_engine);
                }
            }
            // gearbox torque/power limits and traction control (locked gears)
            if gear >= 1 {
                let t = Traction {
                    force_share_n: f_share,
                    wheel_radius_m: r,
                    total_ratio: ratio,
                    eta,
                };
                let q = t.wheel_torque_quotients_memo(gear, &mut u.hints.traction);
                let lims = u.cfg.gearbox.input_torque_limits_with_nm(gear, ws, q);
                let eng_net = sc.engine_net_nm(u.clutch_closed);
                let me = u.clutch_closed.then_some(&mut sc.me);
                cuts[2] = cut_input_torques(lims, eng_net, &mut sc.mm, me);
            }
            if let Some(mc) = &u.cfg.motor_generator {
                sc.pe = mc.electric_power_near_w(ws, sc.mm * ws, &mut u.hints.mg_loss);
            }
            um.mg_saturated |= cuts[0];
            um.engine_saturated |= cuts[1];
            um.gearbox_saturated |= cuts[2];
            if k == 0 {
                cuts0 = cuts;
            }
        }
    }

    /// Gearbox input torques, the converter shafts (semi-implicit) and the
    /// wheel forces; returns the summed wheel force before adhesion, N, and
    /// the equivalent mass with the locked shafts reflected, kg.
    fn driveline_forces(
        &self,
        s: &mut [Scratch; MAX_UNITS],
        h: f64,
        twins: &[bool; MAX_UNITS],
    ) -> (f64, f64) {
        let veh = &self.cfg.vehicle;
        let r = veh.wheel_radius_m;
        let v0 = self.speed;
        let mut f_drive = 0.0;
        let mut m_eff = self.m_eq;
        // unit 0's reflected inertia (for its twins)
        let mut m_add0 = None;
        for (k, u) in self.units.iter().enumerate() {
            if twins[k] {
                // `s[k]` is `s[0]` up to what unit 0's pass below wrote (the
                // twins are the same after the DC link's cuts)
                let (first, rest) = s.split_at_mut(k);
                let (s0, sk) = (&first[0], &mut rest[0]);
                sk.min = s0.min;
                sk.mimp = s0.mimp;
                sk.mturb = s0.mturb;
                sk.ws1 = s0.ws1;
                sk.force = s0.force;
                if let Some(a) = m_add0 {
                    m_eff += a;
                }
                f_drive += sk.force;
                continue;
            }
            let sc = &mut s[k];
            let eta = u.cfg.gearbox.efficiency * veh.differential_efficiency;
            sc.min = sc.engine_net_nm(u.clutch_closed) + sc.mm;
            let j = u.shaft_inertia_kgm2()
                + if u.clutch_closed {
                    u.engine_inertia_kgm2()
                } else {
                    0.0
                };
            let m_out = match u.gear {
                0 => 0.0,
                1 => {
                    let wt = v0 * sc.ratio / r;
                    let (w1, mi, mt) = u.cfg.torque_converter.semi_implicit_step(
                        u.shaft_speed_radps,
                        wt,
                        sc.mimp,
                        sc.mturb,
                        sc.min,
                        j,
                        h,
                    );
                    sc.mimp = mi;
                    sc.mturb = mt;
                    sc.ws1 = w1;
                    sc.mturb
                }
                _ => {
                    let a = j * (sc.ratio / r) * (sc.ratio / r);
                    m_eff += a;
                    if k == 0 {
                        m_add0 = Some(a);
                    }
                    sc.min
                }
            };
            sc.force = wheel_force_n(m_out, sc.ratio, r, eta);
            f_drive += sc.force;
        }
        (f_drive, m_eff)
    }
}
