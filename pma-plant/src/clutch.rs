//! Clutch between engine and MG (Fig. 2).
//!
//! Closed: engine and MG turn together at the gearbox input speed. Open: the
//! engine runs on its idle governor carrying its PTO (and, in the diesel
//! reference, the auxiliary generator) and the MG drives the gearbox alone.
//! Engagement is modelled as an instant synchronisation: the kinetic energy
//! that the slipping clutch would exchange is booked in the energy ledger's
//! `shaft_events_j`. Interlocks (physics, not control): the clutch stays open
//! while the engine is off or starting, and opens (anti-stall) when the locked
//! driveline would pull the engine below 90 % of its idle speed; both are
//! counted as saturations.

use crate::engine::EngineConfig;
use crate::power_unit::PowerUnit;

/// Fraction of the idle speed below which a closed clutch opens (anti-stall).
pub const ANTI_STALL_FRACTION: f64 = 0.9;

/// Applies the clutch command `closed` to unit `u` (after its engine state
/// and gear of this step are set) with the interlocks of the module doc; on
/// engagement the shafts are synchronised: in a locked gear the engine
/// follows the gearbox input, in converter or neutral both meet at their
/// momentum-weighted speed (the kinetic-energy difference is the caller's
/// shaft event). Returns whether the command was overridden.
pub fn actuate(u: &mut PowerUnit, closed: bool) -> bool {
    let running = u.engine_running();
    let was_closed = u.clutch_closed;
    let mut engaged = closed && running;
    let mut overridden = closed && !running;
    if engaged {
        let idle = u.cfg.engine.as_ref().map_or(0.0, |e| e.idle_speed_radps);
        if u.gear >= 2 {
            if u.shaft_speed_radps < ANTI_STALL_FRACTION * idle {
                engaged = false;
                overridden = true;
            } else {
                u.engine_speed_radps = u.shaft_speed_radps;
            }
        } else if !was_closed {
            let je = u.engine_inertia_kgm2();
            let js = u.shaft_inertia_kgm2();
            let w = (je * u.engine_speed_radps + js * u.shaft_speed_radps) / (je + js);
            u.engine_speed_radps = w;
            u.shaft_speed_radps = w;
        } else {
            u.engine_speed_radps = u.shaft_speed_radps;
        }
    }
    u.clutch_closed = engaged;
    overridden
}

/// Full-load brake power the running engine `e` could give with the clutch
/// closed now, W: at the gearbox input speed `shaft_radps` (its own speed
/// `engine_radps` when they are equal, where `engine_max_power_w` is that
/// power already), 0 where the anti-stall interlock would open the clutch.
/// The full-load curve is read through `hint` ([`crate::table::LookupMemo`]).
pub fn engine_max_power_closed_w(
    e: &EngineConfig,
    engine_radps: f64,
    shaft_radps: f64,
    engine_max_power_w: f64,
    hint: &mut crate::table::LookupMemo,
) -> f64 {
    if shaft_radps == engine_radps {
        engine_max_power_w
    } else if shaft_radps >= ANTI_STALL_FRACTION * e.idle_speed_radps {
        e.full_load_power_near_w(shaft_radps, hint)
    } else {
        0.0
    }
}
