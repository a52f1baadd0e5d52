//! The rules of Table 3 where nothing is optimised (stage 5 of
//! [`super::Pma::step`]): deceleration recuperates, a halt idles, charges or
//! (start/stop) switches the engines off.

use super::{Decision, Situation};
use crate::individual;
use crate::modes::{halt_mode, ModeSet};
use crate::params::{StartStop, Topology};
use crate::power_vector::{self, Candidate, Limits, HALT_GOVERNOR_RESERVE};
use crate::signals::Mode;

/// Deceleration: recuperation, the engines idling declutched (or kept off
/// when start/stop has them off). Individual units with the spare engines
/// stopped keep only the engines already running idling (at least one when
/// the engines are on): braking needs no engine, so a stopped spare is not
/// started for it.
#[inline(always)]
pub(super) fn deceleration(sit: &Situation, charge_ok: bool, stop: bool) -> Decision {
    let (p, a, lim, mg) = (sit.p, sit.a, &sit.a.lim, &sit.model.mg);
    // `stop`: route mode's `stop_in_braking` (start/stop `always`, its SOC
    // condition met): the engines stop instead of staying as they are
    let keep_off = p.start_stop == StartStop::Always && (a.engines_running == 0 || stop);
    let on = a.engines > 0 && !keep_off;
    // (the friction share is recomputed below from the clamped outputs)
    let (c, _friction) =
        power_vector::recuperation(sit.p_req, lim, charge_ok, sit.electric, on, mg);
    let engines_wanted = if on && sit.model.spare_engines_stopped {
        a.engines_running.max(1).min(a.engines) as u8
    } else {
        0
    };
    Decision {
        engines_wanted,
        ..Decision::rule(Mode::Recuperation, c)
    }
}

/// Halt: normal halt, halt charge (the SOC-control trigger) or start/stop.
#[inline(always)]
pub(super) fn halt(
    sit: &Situation,
    set: ModeSet,
    trigger: bool,
    discharge_locked: bool,
) -> Decision {
    let (p, mg) = (sit.p, &sit.model.mg);
    // In neutral each MG generates with its own engine only: individual
    // units, whose engines may report unequal limits (one just restarted),
    // are limited as equal shares of the weakest ([`individual`]).
    let lim = &Limits {
        ice_max_w: if p.topology == Topology::Individual {
            individual::halt_engine_limit_w(&sit.a.shares, p.units, HALT_GOVERNOR_RESERVE)
        } else {
            sit.a.lim.ice_max_w
        },
        ..sit.a.lim
    };
    let (all_running, electric, pto_running) = (sit.all_running, sit.electric, sit.pto_running);
    let hm = halt_mode(set, trigger, discharge_locked);
    let cand = match hm {
        Mode::HaltCharge | Mode::NormalHalt => {
            let charge = if hm == Mode::HaltCharge {
                p.halt_charge_power_w
            } else {
                0.0
            };
            if all_running {
                power_vector::halt(lim, charge, electric, mg)
            } else {
                // starting the engines; auxiliaries from the battery meanwhile
                Candidate {
                    p_ice_w: pto_running,
                    p_mg_w: 0.0,
                    pto_w: pto_running,
                    clutch_closed: true,
                    engine_on: true,
                }
            }
        }
        _ => Candidate {
            p_ice_w: 0.0,
            p_mg_w: 0.0,
            pto_w: 0.0,
            clutch_closed: false,
            engine_on: false,
        },
    };
    Decision::rule(hm, cand)
}
