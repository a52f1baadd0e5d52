//! The end of a sub-step per unit: the new shaft speeds (locked gears follow
//! the vehicle, the converter shaft its semi-implicit step, neutral and the
//! open engine their eq. 4) and the energy ledger with the same torques and
//! the mid-step speeds: fuel (eq. 3), PTO and aux generator, MG, converter,
//! gearbox and differential (η on the side of the power flow).

use super::scratch::Scratch;
use super::Train;
use crate::config::MAX_UNITS;
use crate::energy::EnergyLedger;
use crate::power_unit::{PowerUnit, UnitCommand};

/// One unit's sub-step: its new speeds and every term it books, in the
/// order they are booked ([`Flows::book`]).
#[derive(Clone, Copy)]
struct Flows {
    /// Shaft and engine speed at the end, rad/s.
    ws1: f64,
    we1: f64,
    /// The clamp of a stopping free shaft, J (a shaft event).
    shaft_stop_j: Option<f64>,
    /// The engine's terms (running) or the unserved auxiliaries of an
    /// aux generator whose engine is off.
    engine: EngineFlows,
    /// Fuel mass flow, kg/s (0 when not running).
    mdot: f64,
    /// MG mechanical and electric energy, J.
    mg_mech_j: f64,
    mg_elec_j: f64,
    /// The MG energy counts as recuperated.
    recuperated: bool,
    /// Converter loss, J (first gear).
    converter_j: Option<f64>,
    /// Gearbox and differential losses, J.
    gearbox_j: f64,
    differential_j: f64,
}

#[derive(Clone, Copy)]
enum EngineFlows {
    Running {
        fuel_kg: f64,
        chem_j: f64,
        brake_j: f64,
        pto_j: f64,
        ag_shaft_j: f64,
        ag_elec_j: f64,
    },
    Off {
        aux_unserved_j: Option<f64>,
    },
}

impl Flows {
    /// Books the terms into `l` and the end state into `u` and its
    /// measurements `um`, with the sub-step's torques `sc` (whose MG loss it
    /// sets).
    #[inline]
    fn book(
        &self,
        l: &mut EnergyLedger,
        u: &mut PowerUnit,
        um: &mut crate::power_unit::UnitMeasurements,
        sc: &mut Scratch,
    ) {
        let we0 = u.engine_speed_radps;
        let ws0 = u.shaft_speed_radps;
        if let Some(e) = self.shaft_stop_j {
            l.shaft_events_j += e;
        }
        match self.engine {
            EngineFlows::Running {
                fuel_kg,
                chem_j,
                brake_j,
                pto_j,
                ag_shaft_j,
                ag_elec_j,
            } => {
                l.fuel_kg += fuel_kg;
                l.fuel_chemical_j += chem_j;
                l.engine_brake_j += brake_j;
                l.engine_loss_j += chem_j - brake_j;
                l.pto_j += pto_j;
                l.aux_generator_loss_j += ag_shaft_j - ag_elec_j;
                l.aux_electric_j += ag_elec_j;
            }
            EngineFlows::Off { aux_unserved_j } => {
                if let Some(e) = aux_unserved_j {
                    l.aux_unserved_j += e;
                }
            }
        }
        um.fuel_rate_kgps = self.mdot;
        let (mech, elec) = (self.mg_mech_j, self.mg_elec_j);
        l.mg_mechanical_j += mech;
        l.mg_electric_j += elec;
        l.mg_loss_j += elec - mech;
        sc.mg_loss_j = elec - mech;
        if self.recuperated {
            l.recuperated_j -= elec;
        }
        if let Some(c) = self.converter_j {
            l.converter_loss_j += c;
            l.driveline_loss_j += c;
        }
        l.gearbox_loss_j += self.gearbox_j;
        l.differential_loss_j += self.differential_j;
        l.driveline_loss_j += self.gearbox_j + self.differential_j;
        u.shaft_speed_radps = self.ws1;
        u.engine_speed_radps = self.we1;
        um.engine_power_w = sc.me * we0;
        um.mg_power_w = sc.mm * ws0;
        um.engine_operating_point = (we0, sc.me);
        um.mg_operating_point = (ws0, sc.mm);
        um.mg_electric_power_w = sc.pe;
    }
}

impl Train {
    /// Advances the shafts of every unit over the sub-step `h` s in which the
    /// vehicle reached `v1` m/s over `dist` m, and books the units' energy
    /// flows; `recuperating`: the wheels brake electrically (MG energy fed
    /// back while generating is counted as recuperated). A twin of unit 0
    /// (`twins`) books unit 0's flows.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn advance_shafts(
        &mut self,
        s: &mut [Scratch; MAX_UNITS],
        cmds: &[UnitCommand; MAX_UNITS],
        h: f64,
        v1: f64,
        dist: f64,
        recuperating: bool,
        twins: &[bool; MAX_UNITS],
    ) {
        let n = self.units.len();
        if n == 0 {
            return;
        }
        // unit 0's flows, booked for it and for its twins (unit 0 is no twin)
        let f0 = self.unit_flows(0, &s[0], &cmds[0], h, v1, dist, recuperating);
        f0.book(
            &mut self.ledger,
            &mut self.units[0],
            &mut self.meas.units[0],
            &mut s[0],
        );
        for k in 1..n {
            let f;
            let f = if twins[k] {
                &f0
            } else {
                f = self.unit_flows(k, &s[k], &cmds[k], h, v1, dist, recuperating);
                &f
            };
            f.book(
                &mut self.ledger,
                &mut self.units[k],
                &mut self.meas.units[k],
                &mut s[k],
            );
        }
    }

    /// Unit `k`'s flows over the sub-step (see [`Train::advance_shafts`]).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn unit_flows(
        &mut self,
        k: usize,
        sc: &Scratch,
        cmd: &UnitCommand,
        h: f64,
        v1: f64,
        dist: f64,
        recuperating: bool,
    ) -> Flows {
        let r = self.cfg.vehicle.wheel_radius_m;
        let eta_gr = self.units[k].cfg.gearbox.efficiency;
        let eta_d = self.cfg.vehicle.differential_efficiency;
        let aux_per_generator_w = self.aux_per_generator_w;
        let u = &mut self.units[k];
        let we0 = u.engine_speed_radps;
        let ws0 = u.shaft_speed_radps;
        let js = u.shaft_inertia_kgm2();
        let je = u.engine_inertia_kgm2();
        let mut shaft_stop_j = None;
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
                shaft_stop_j = Some(work + 0.5 * j * ws0 * ws0);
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
        let (engine, mdot) = if let (Some(e), true) = (&u.cfg.engine, u.engine_running()) {
            let mdot = e.fuel_rate_near_kgps(we0, sc.me, &mut u.hints.fuel);
            (
                EngineFlows::Running {
                    fuel_kg: mdot * h,
                    chem_j: mdot * e.lower_heating_value_jpkg * h,
                    brake_j: sc.me * we_mean * h,
                    pto_j: sc.mpto * we_mean * h,
                    ag_shaft_j: sc.mag * we_mean * h,
                    ag_elec_j: sc.ag_elec_w * h,
                },
                mdot,
            )
        } else {
            (
                EngineFlows::Off {
                    aux_unserved_j: u.cfg.aux_generator.then_some(aux_per_generator_w * h),
                },
                0.0,
            )
        };
        // MG
        let mg_mech_j = sc.mm * ws_mean * h;
        let mg_elec_j = sc.pe * h;
        let recuperated = sc.pe < 0.0 && cmd.mg_power_w < 0.0 && recuperating;
        // driveline
        let mut converter_j = None;
        let (w_in, m_out) = match u.gear {
            0 => (0.0, 0.0),
            1 => {
                let w_imp = sc.mimp * ws_mean * h;
                let w_t = sc.mturb * sc.ratio * dist / r;
                converter_j = Some(w_imp - w_t);
                (w_t, sc.mturb)
            }
            _ => (sc.min * ws_mean * h, sc.min),
        };
        let (gearbox_j, differential_j) = if m_out >= 0.0 {
            ((1.0 - eta_gr) * w_in, (1.0 - eta_d) * eta_gr * w_in)
        } else {
            let ww = -sc.force * dist;
            ((1.0 - eta_gr) * eta_d * ww, (1.0 - eta_d) * ww)
        };
        Flows {
            ws1,
            we1,
            shaft_stop_j,
            engine,
            mdot,
            mg_mech_j,
            mg_elec_j,
            recuperated,
            converter_j,
            gearbox_j,
            differential_j,
        }
    }
}
