//! Acceleration and cruising (stage 5 of [`super::Pma::step`]): the power
//! vector ([`crate::power_vector`]) and the Ω optimisation ([`crate::split`]),
//! and start/stop (stage 6): a coupled split that needs an engine that is
//! not running yet starts it and drives electrically meanwhile.

use super::{fmax, fmin, Decision, Situation, State};
use crate::modes::{classify_split, ModeSet, ModeState};
use crate::params::StartStop;
use crate::power_vector::{self, Candidate, Permissions, PowerVector};
use crate::signals::{DriveEvent, FaultFlags, Mode};
use crate::soc_control::SocControlOut;
use crate::split::optimise_with_hysteresis;

/// The optimised split of an acceleration or cruising step with `K` grid
/// candidates.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn split<const K: usize>(
    sit: &Situation,
    s: &State,
    set: ModeSet,
    ms: &ModeState,
    soc_out: &SocControlOut,
    mg_range: (f32, f32, bool),
    flags: &mut FaultFlags,
) -> Decision {
    let (p, a, lim, model, mg) = (sit.p, sit.a, &sit.a.lim, sit.model, &sit.model.mg);
    let (event, p_req, pto_running) = (sit.event, sit.p_req, sit.pto_running);
    let (all_running, electric) = (sit.all_running, sit.electric);
    let route = &s.route;
    let accelerating = event == DriveEvent::Acceleration;
    let rho = if route.enabled {
        let r = route.rho(s.rho.rho, a.soc_mean, s.soc_ctl.soc_target);
        if accelerating {
            r * route.config.acceleration_rho_scale
        } else {
            r
        }
    } else {
        s.rho.rho
    };
    let mut omega_max = 0.0f32;
    let mut evaluated = 0u16;
    // route mode may charge while accelerating too (a departure from Table 3)
    let charge_event = event == DriveEvent::Cruising
        || (route.enabled
            && route.config.charge_in_acceleration
            && event == DriveEvent::Acceleration);
    let mut forced = soc_out.trigger && charge_event && set.contains(Mode::Charge);
    let perm = Permissions {
        engine: a.engines > 0,
        discharge: electric && s.window.discharge_ok(),
        charge: set.contains(Mode::Charge),
        pure_electric: set.contains(Mode::PureElectric),
        engine_off_in_pure_electric: (p.start_stop == StartStop::Always && ms.start_stop_soc_ok)
            || a.engines == 0,
        forced_charge_w: if forced && !(route.enabled && route.config.no_forced_charge_floor) {
            p.charge_mode_min_power_w
        } else {
            0.0
        },
    };
    // the pure-ICE point once (the route mode may define the vector twice)
    let p_mg_ice = power_vector::pure_ice_mg_w(lim, mg);
    let mut pv: PowerVector =
        power_vector::define_with_points(p_req, lim, &perm, mg, mg_range, p_mg_ice, K);
    if route.enabled && accelerating && perm.forced_charge_w > 0.0 {
        // The trigger's charge while accelerating only where it leaves the
        // traction as it is: where the engines cannot carry the launch and
        // the charge (one engine removed, a climb in first gear), the
        // forced charge would take traction and the train could not
        // accelerate out of the gear.
        let free = Permissions {
            forced_charge_w: 0.0,
            ..perm
        };
        let pv_free =
            power_vector::define_with_points(p_req, lim, &free, mg, mg_range, p_mg_ice, K);
        if pv.traction_w < pv_free.traction_w - 1.0 {
            pv = pv_free;
            forced = false;
        }
    }
    if route.enabled && accelerating && !pv.is_empty() && pv.mg_hi_w >= pv.mg_lo_w {
        if forced && route.config.charge_at_full_load {
            // the engines at full load, the MGs take the rest (as much
            // charge as the limits allow): a departure from Table 3
            pv.mg_hi_w = pv.mg_lo_w;
            pv.pure_electric = None;
            pv.pure_ice = None;
        } else if route.config.no_launch_boost
            && a.mgs > 0
            && (a.soc_mean <= s.soc_ctl.soc_target + route.config.boost_above_plan || route.leg_cut)
        {
            // the MGs discharge only for what the engines cannot deliver
            pv.mg_hi_w = fmin(pv.mg_hi_w, fmax(pv.mg_lo_w, p_mg_ice));
        }
    }
    let planned_traction = Some(pv.traction_w);
    if pv.limited {
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
    }
    let psi_range = Some(pv.psi_range());
    let present = if s.prev_traction_split {
        Some(s.prev_clutch_closed)
    } else {
        None
    };
    let mut c = match optimise_with_hysteresis(&pv, model, rho, present, p.clutch_switch_margin) {
        Some(ch) => {
            omega_max = ch.omega_max;
            evaluated = ch.evaluated;
            ch.candidate
        }
        None => Candidate::default(),
    };
    // Individual operation with the spare engines stopped: the split needs
    // only the engines it couples (one to idle for a declutched split).
    let wanted = individual_wanted(model, &c);
    let enough = if model.spare_engines_stopped {
        a.engines_running >= wanted
    } else {
        all_running
    };
    let mut starting = false;
    if c.engine_on && c.clutch_closed && !enough {
        // Start the engines; drive electrically until they run.
        let hi = if perm.discharge {
            fmax(
                fmin(
                    lim.mg_motor_max_w,
                    mg.mechanical_power_w(lim.mg_electric_max_w),
                ),
                0.0,
            )
        } else {
            0.0
        };
        let p_mg = fmin(pv.traction_w, hi);
        if p_mg < pv.traction_w - 1.0 {
            flags.insert(FaultFlags::DEMAND_INFEASIBLE);
        }
        c = Candidate {
            p_ice_w: pto_running,
            p_mg_w: p_mg,
            pto_w: pto_running,
            clutch_closed: false,
            engine_on: true,
        };
        starting = true;
    }
    let mode = if pv.is_empty() {
        // No engine and no battery power: nothing can be
        // commanded (both fallbacks are gone), MG torque 0.
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
        flags.insert(FaultFlags::SAFE_MODE);
        Mode::Safe
    } else if c.clutch_closed {
        classify_split(true, model.evaluate(&c).battery_terminal_w)
    } else if starting
        && (!electric
            || model.evaluate(&c).battery_terminal_w
                > fmax(lim.mg_electric_max_w + lim.aux_w, 0.0) + 1.0)
    {
        // Engines starting and the battery cannot carry even the
        // auxiliaries: not a pure electric mode; report the mode
        // the engines are started for.
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
        Mode::PureIce
    } else {
        Mode::PureElectric
    };
    Decision {
        mode,
        cand: c,
        omega_max,
        evaluated,
        psi_range,
        planned_traction,
        engines_wanted: wanted as u8,
    }
}

/// Engines candidate `c` needs running when the spare engines are stopped
/// ([`crate::individual`]): those it couples, one for a declutched split
/// with the engines on; 0 otherwise (the distribution's choice stands).
#[inline(always)]
fn individual_wanted(model: &crate::split::SystemModel, c: &Candidate) -> usize {
    if !model.spare_engines_stopped || !c.engine_on {
        0
    } else if c.clutch_closed {
        model.engines_needed(c.p_ice_w)
    } else {
        1
    }
}
