//! Safe mode: when it is entered and left (stage 2 of [`super::Pma::step`])
//! and the split it commands instead of the optimisation (stage 5): pure ICE
//! on the healthy engines, the MGs of the batteries still on the DC link
//! holding those batteries' power at zero.

use super::{fmax, fmin, Situation, State};
use crate::params::ValidParams;
use crate::power_vector::{self, Candidate};
use crate::signals::{DriveEvent, FaultFlags};

/// Enters Safe mode on `safe_cause` (a battery faulty, disconnected or
/// implausible) and leaves it after `safe_mode_exit_s` without one; returns
/// whether it is active this step.
#[inline(always)]
pub(super) fn latch(p: &ValidParams, s: &mut State, safe_cause: bool) -> bool {
    let ts = p.ts_s;
    if safe_cause {
        s.safe = true;
        s.safe_clear_s = 0.0;
    } else if s.safe {
        s.safe_clear_s += ts;
        if s.safe_clear_s >= p.safe_mode_exit_s {
            s.safe = false;
        }
    }
    s.safe
}

/// The split of a step in Safe mode.
#[inline(always)]
pub(super) fn split(sit: &Situation, flags: &mut FaultFlags) -> Candidate {
    let (p, a, lim, mg) = (sit.p, sit.a, &sit.a.lim, &sit.model.mg);
    let (event, p_req, pto_running) = (sit.event, sit.p_req, sit.pto_running);
    let (all_running, electric) = (sit.all_running, sit.electric);
    let on = a.engines > 0;
    // The MGs on the batteries still connected generate those batteries'
    // auxiliaries (the pure-ICE point of Table 3: battery power 0); they
    // need a running engine (or braking) to do so.
    let hold = if electric {
        fmax(mg.mechanical_power_w(-lim.aux_w), -lim.mg_generator_max_w)
    } else {
        0.0
    };
    let hold_coupled = if a.engines_running > 0 { hold } else { 0.0 };
    match event {
        DriveEvent::Deceleration => {
            // braking recuperates the auxiliaries, never harder than
            // requested, and only while the shaft turns above the
            // engine's idle speed (declutched in 1st gear the MG would
            // otherwise brake the converter's impeller below it, and the
            // engine could not carry even its PTO when it couples again)
            let req = fmax(fmin(p_req, 0.0), fmin(lim.gearbox_min_w, 0.0));
            let rec = if a.mg_speed_radps >= p.engine_idle_speed_radps {
                fmin(fmax(hold, req), 0.0)
            } else {
                0.0
            };
            Candidate {
                p_ice_w: pto_running,
                p_mg_w: rec,
                pto_w: pto_running,
                clutch_closed: false,
                engine_on: on,
            }
        }
        DriveEvent::Halt => {
            // as a normal halt: the engine carries the PTO and, through
            // the MGs, the auxiliaries (with its governor reserve)
            let ice = fmax(
                lim.ice_max_w * (1.0 - power_vector::HALT_GOVERNOR_RESERVE),
                pto_running,
            );
            let p_mg = fmax(hold_coupled, pto_running - ice);
            Candidate {
                p_ice_w: pto_running - p_mg,
                p_mg_w: p_mg,
                pto_w: pto_running,
                clutch_closed: true,
                engine_on: on,
            }
        }
        _ => {
            let want = fmax(fmin(p_req, lim.gearbox_max_w), 0.0) + lim.pto_w - hold_coupled;
            let p_ice = fmin(want, lim.ice_max_w);
            // cut by the engines or by the gearbox limit, or
            // engines still starting
            if p_ice < want - 1.0 || p_req > lim.gearbox_max_w + 1.0 || !all_running {
                flags.insert(FaultFlags::DEMAND_INFEASIBLE);
            }
            // the auxiliaries first: traction never below 0
            let p_mg = fmax(hold_coupled, lim.pto_w - p_ice);
            Candidate {
                p_ice_w: p_ice,
                p_mg_w: fmin(p_mg, 0.0),
                pto_w: lim.pto_w,
                clutch_closed: true,
                engine_on: on,
            }
        }
    }
}
