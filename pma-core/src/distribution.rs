//! Distribution of the power demand over the power units (§4.3, Fig. 8).
//!
//! The optimisation works on totals (`P_ICE` is the sum of the engine
//! demands, `P_MG` of the MG demands). This block splits them:
//!
//! * [`Topology::Synchronous`], [`Topology::SharedBattery`],
//!   [`Topology::OneEngineRemoved`]: equal shares among the engines that
//!   take part and among the MGs that take part (the case study: identical
//!   demands in both units). The limits were aggregated as `count × the
//!   smallest unit limit`, so every share is inside its unit's limit.
//! * [`Topology::Individual`] (the outlook): only as many engines run
//!   coupled as the power needs ([`crate::split::SystemModel::engines_needed`]),
//!   those with the largest available power; they share the coupled power in
//!   proportion to their available power. The others idle declutched
//!   carrying their own PTO. The MGs share equally.
//!
//! A unit whose engine is absent or failed gets engine power 0, engine off,
//! clutch open; a unit whose MG (or its battery) is not available gets MG
//! power 0.

use crate::params::Topology;
use crate::power_vector::Candidate;
use crate::signals::{UnitOutputs, MAX_UNITS};

/// What the distribution needs to know about one unit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitShare {
    /// The engine takes part (present and healthy).
    pub engine: bool,
    /// Available engine power used for planning, W.
    pub engine_max_w: f32,
    /// PTO the engine carries, W.
    pub pto_w: f32,
    /// The MG takes part (healthy, with a healthy battery, not in Safe mode).
    pub mg: bool,
}

/// Splits the total `c` over the first `n` units. `coupled` is the number
/// of engines that run coupled (individual operation; otherwise all).
pub fn distribute(
    c: &Candidate,
    coupled: usize,
    units: &[UnitShare; MAX_UNITS],
    n: usize,
    topology: Topology,
    gear: u8,
) -> [UnitOutputs; MAX_UNITS] {
    let n = if n > MAX_UNITS { MAX_UNITS } else { n };
    let mut out = [UnitOutputs::default(); MAX_UNITS];
    let mut g = 0usize;
    let mut m = 0usize;
    let mut i = 0;
    while i < n {
        g += units[i].engine as usize;
        m += units[i].mg as usize;
        out[i].gear_request = gear;
        i += 1;
    }
    // Which engines run coupled.
    let mut is_coupled = [false; MAX_UNITS];
    if c.engine_on && c.clutch_closed && g > 0 {
        let k = if topology == Topology::Individual {
            coupled.clamp(1, g)
        } else {
            g
        };
        // pick k engines with the largest available power (bounded selection)
        let mut picked = 0;
        while picked < k {
            let mut best = MAX_UNITS;
            let mut j = 0;
            while j < n {
                if units[j].engine
                    && !is_coupled[j]
                    && (best == MAX_UNITS || units[j].engine_max_w > units[best].engine_max_w)
                {
                    best = j;
                }
                j += 1;
            }
            if best == MAX_UNITS {
                break;
            }
            is_coupled[best] = true;
            picked += 1;
        }
    }
    // Power of the idling engines (their PTO), and the coupled share.
    let mut idle_pto = 0.0f32;
    let mut coupled_max = 0.0f32;
    let mut coupled_n = 0usize;
    i = 0;
    while i < n {
        if units[i].engine && c.engine_on {
            if is_coupled[i] {
                coupled_max += units[i].engine_max_w;
                coupled_n += 1;
            } else {
                idle_pto += units[i].pto_w;
            }
        }
        i += 1;
    }
    let p_coupled = c.p_ice_w - if coupled_n > 0 { idle_pto } else { 0.0 };
    i = 0;
    while i < n {
        let u = &units[i];
        let o = &mut out[i];
        if u.engine && c.engine_on {
            o.engine_on = true;
            if is_coupled[i] {
                o.clutch_closed = true;
                o.engine_power_w = if topology == Topology::Individual && coupled_max > 0.0 {
                    p_coupled * u.engine_max_w / coupled_max
                } else {
                    p_coupled / coupled_n as f32
                };
            } else if coupled_n == 0 && g > 0 {
                // all declutched: each carries its own share of the PTO total
                o.engine_power_w = if idle_pto > 0.0 {
                    c.p_ice_w * u.pto_w / idle_pto
                } else {
                    c.p_ice_w / g as f32
                };
            } else {
                o.engine_power_w = u.pto_w;
            }
        }
        if u.mg && m > 0 {
            o.mg_power_w = c.p_mg_w / m as f32;
        }
        i += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn units() -> [UnitShare; MAX_UNITS] {
        let u = UnitShare {
            engine: true,
            engine_max_w: 390e3,
            pto_w: 10e3,
            mg: true,
        };
        [u, u, UnitShare::default(), UnitShare::default()]
    }

    #[test]
    fn synchronous_equal_shares_sum_to_total() {
        let c = Candidate {
            p_ice_w: 300e3,
            p_mg_w: 100e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(&c, 2, &units(), 2, Topology::Synchronous, 3);
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (150e3, 150e3));
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (50e3, 50e3));
        assert!(o[0].clutch_closed && o[1].clutch_closed && o[0].engine_on);
        assert_eq!(o[1].gear_request, 3);
        assert_eq!(o[2], UnitOutputs::default());
    }

    #[test]
    fn individual_runs_one_engine_and_idles_the_other() {
        let c = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 0.0,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let mut u = units();
        u[1].engine_max_w = 380e3;
        let o = distribute(&c, 1, &u, 2, Topology::Individual, 2);
        // unit 0 has more power: coupled with 200 − 10 (idle PTO of unit 1)
        assert_eq!(o[0].engine_power_w, 190e3);
        assert!(o[0].clutch_closed && !o[1].clutch_closed);
        assert_eq!(o[1].engine_power_w, 10e3);
        assert!(o[1].engine_on);
    }

    #[test]
    fn one_engine_removed_and_clutch_open() {
        let mut u = units();
        u[1].engine = false;
        let c = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 300e3,
            pto_w: 10e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(&c, 1, &u, 2, Topology::OneEngineRemoved, 2);
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (200e3, 0.0));
        assert!(!o[1].engine_on && !o[1].clutch_closed);
        assert_eq!(o[0].mg_power_w + o[1].mg_power_w, 300e3);
        // pure electric with the engines idling: each carries its PTO
        let c = Candidate {
            p_ice_w: 20e3,
            p_mg_w: 100e3,
            pto_w: 20e3,
            clutch_closed: false,
            engine_on: true,
        };
        let o = distribute(&c, 2, &units(), 2, Topology::Synchronous, 2);
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (10e3, 10e3));
        assert!(!o[0].clutch_closed);
    }
}
