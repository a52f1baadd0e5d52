//! Stage 7 of [`super::Pma::step`]: the gear ([`crate::gear`]), the split
//! distributed over the units ([`crate::distribution`]), every demand
//! clamped to the limit its unit reported, the gearbox limits enforced, and
//! the friction brakes given what the powertrain cannot take.

use super::{finite_or_zero, fmax, fmin, Decision, Situation, State};
use crate::distribution::{distribute, enforce_gearbox_limits};
use crate::individual;
use crate::params::Topology;
use crate::signals::{DriveEvent, FaultFlags, Inputs, UnitOutputs, MAX_UNITS};

/// The unit commands of a step and their sums.
pub(super) struct Commands {
    /// Per-unit commands (zero past the units).
    pub(super) units: [UnitOutputs; MAX_UNITS],
    /// Engine power commanded, summed, W.
    pub(super) sum_ice: f32,
    /// MG mechanical power commanded, summed, W.
    pub(super) sum_mg: f32,
    /// PTO power carried by running engines, W.
    pub(super) pto_carried: f32,
    /// Propelling demand P_D, W.
    pub(super) p_d: f32,
    /// Traction at the gearbox input shafts, W.
    pub(super) traction: f32,
    /// Braking left to the friction brakes, W, `>= 0`.
    pub(super) friction: f32,
}

/// Turns the decision into unit commands within the reported limits.
#[inline(always)]
pub(super) fn command(
    sit: &Situation,
    s: &mut State,
    x: &Inputs,
    d: &Decision,
    n: usize,
    safe: bool,
    flags: &mut FaultFlags,
) -> Commands {
    let (p, a, lim, model, mg) = (sit.p, sit.a, &sit.a.lim, sit.model, &sit.model.mg);
    let (event, p_req) = (sit.event, sit.p_req);
    let v = x.vehicle_speed_mps;
    let (cand, planned_traction) = (d.cand, d.planned_traction);
    let installed = lim.ice_max_w + lim.mg_motor_max_w;
    let load = if installed > 0.0 {
        p_req / installed
    } else {
        1.0
    };
    let gear = s.gear.select(v, load, event == DriveEvent::Halt);
    // In neutral (halt) each MG has only its own engine to generate with:
    // individual units are then run as synchronous ones.
    let topology = match (p.topology, gear) {
        (Topology::Individual, 0) => Topology::Synchronous,
        (t, _) => t,
    };
    let coupled = if topology == Topology::Individual {
        model.engines_needed(cand.p_ice_w)
    } else {
        a.engines
    };
    let mut units = distribute(&cand, coupled, &a.shares, n, topology, gear, &mg.at);
    if topology == Topology::Individual {
        // (a halt, decided by rules, keeps every engine as distributed)
        let wanted = d.engines_wanted as usize;
        let stop = model.spare_engines_stopped && !safe && wanted > 0;
        individual::assign_engines(&mut units, &x.units, n, wanted, stop);
    }
    let mut mg_free = [false; MAX_UNITS];
    let mut i = 0;
    while i < MAX_UNITS {
        let o: &mut UnitOutputs = &mut units[i];
        if i < n {
            let u = &x.units[i];
            // Never command more than the unit reported it can do now.
            let e_max = if u.engine_running {
                u.engine_max_power_w
            } else {
                0.0
            };
            if o.clutch_closed
                && o.engine_on
                && u.engine_running
                && e_max < u.pto_power_w
                && o.engine_power_w <= u.pto_power_w
            {
                // Asked for no traction, and at this gearbox input speed the
                // engine cannot even carry its PTO coupled (below its idle
                // speed, e.g. creeping in 1st gear): declutched it idles on
                // its governor with its PTO instead of dragging the shaft.
                // (its demand stays within the reported limit: the governor
                // carries the PTO)
                o.clutch_closed = false;
            }
            o.engine_power_w = fmax(fmin(finite_or_zero(o.engine_power_w), e_max), 0.0);
            o.mg_power_w = fmax(
                fmin(finite_or_zero(o.mg_power_w), u.mg_max_motor_power_w),
                -u.mg_max_generator_power_w,
            );
            mg_free[i] = a.shares[i].mg && !safe;
        } else {
            *o = UnitOutputs::default();
        }
        i += 1;
    }
    if enforce_gearbox_limits(&mut units, &x.units, &mg_free, n) {
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
    }
    let mut sum_ice = 0.0f32;
    let mut sum_mg = 0.0f32;
    let mut pto_carried = 0.0f32;
    i = 0;
    while i < n && i < MAX_UNITS {
        let o = &units[i];
        if o.engine_on && o.engine_power_w > 0.0 {
            pto_carried += fmin(x.units[i].pto_power_w, o.engine_power_w);
        }
        sum_ice += o.engine_power_w;
        sum_mg += o.mg_power_w;
        s.last_gear_request[i] = o.gear_request;
        i += 1;
    }
    let p_d = sum_ice + sum_mg;
    let traction = p_d - pto_carried;
    if let Some(t) = planned_traction {
        // a unit limit below the planned share (e.g. an engine still
        // declutched at idle, or starting) cut the traction: say so
        if traction < t - 1.0 - 1e-4 * t {
            flags.insert(FaultFlags::DEMAND_INFEASIBLE);
        }
    }
    // Braking the powertrain cannot take goes to the friction brakes.
    let friction = if p_req < 0.0 {
        fmax(traction - p_req, 0.0)
    } else {
        0.0
    };
    Commands {
        units,
        sum_ice,
        sum_mg,
        pto_carried,
        p_d,
        traction,
        friction,
    }
}
