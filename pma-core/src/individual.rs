//! Individually operated power units ([`Topology::Individual`], the
//! publication's outlook): only as many engines run coupled as the power
//! needs; the others idle declutched carrying their PTO, or, with the
//! start/stop machinery (start/stop `halt` or `always`), are stopped
//! (engine off, clutch open, no fuel, their PTO off with them).
//!
//! # Why the fewest engines
//! Every engine of a unit runs on the same Willans line at the gearbox input
//! speed (eq. 24, `P_fuel = a·P_b + b`, the units are identical and in the
//! same gear). `k` coupled engines carrying `P` burn `a·P + k·b` whatever the
//! split between them, so among the splits of one candidate the fewest
//! engines that can carry `P`
//! ([`crate::split::SystemModel::engines_needed`]) are the cheapest, by `b`
//! per engine left out, less the idle fuel of an idling
//! spare (`a_idle·P_PTO + b_idle`) or nothing when the spare is stopped.
//! Unequal shares between the coupled engines cost the same fuel on these
//! lines; the coupled engines share in proportion to their available power.
//! So the one-engine split is part of every candidate's evaluation and the
//! candidate vector (its `K`) is unchanged.
//!
//! The MGs keep equal shares: with a battery per unit an unequal share
//! drains one battery and fills the other, which the SOC control of the
//! mean SOC does not see.
//!
//! # Which engine runs
//! The distribution ([`crate::distribution::distribute`]) chooses the
//! coupled engines by their available power; [`assign_engines`] then gives
//! the running roles to engines already running (then to those spinning up;
//! within each, the distribution's choice first), so a stopped engine is not
//! started while a running one would be stopped, and stops the rest. A role
//! moved to another unit keeps its shaft power (that unit carries its own
//! PTO on top).

use crate::distribution::UnitShare;
use crate::efficiency::EngineAtSpeed;
use crate::params::{StartStop, Topology};
use crate::power_vector::Candidate;
use crate::signals::{UnitInputs, UnitOutputs, MAX_UNITS};

/// Engines the power does not need are stopped rather than idled: with
/// individual operation and the start/stop machinery (`halt`, `always`).
#[inline]
pub const fn spare_engines_stopped(topology: Topology, start_stop: StartStop) -> bool {
    matches!(topology, Topology::Individual) && !matches!(start_stop, StartStop::Off)
}

/// Fuel power (before the clamp at 0), W, of a clutch-closed candidate
/// `c` in individual operation with `k` of the `engines` coupled (`k` from
/// [`crate::split::SystemModel::engines_needed`], `1 ≤ k ≤ engines`), each
/// carrying its share of the PTO, at `a·P_run + k·b` on `engine`'s line; the
/// `engines − k` others idle on their governor with their PTO, each
/// `a_idle·P_PTO/n + b_idle` on `engine_idle`'s line, or are stopped
/// (`spare_stopped`: nothing).
#[inline(always)]
pub fn coupled_fuel_w(
    engine: &EngineAtSpeed,
    engine_idle: &EngineAtSpeed,
    engines: usize,
    k: usize,
    spare_stopped: bool,
    c: &Candidate,
) -> f32 {
    let n = engines as f32;
    let idle = (engines - k) as f32;
    let pto_each = c.pto_w / n;
    let p_run = c.p_ice_w - idle * pto_each;
    let running = engine.slope * p_run + k as f32 * engine.offset_w;
    if spare_stopped {
        running
    } else {
        running + idle * (engine_idle.slope * pto_each + engine_idle.offset_w)
    }
}

/// The summed engine limit, W, for the halt rule
/// ([`crate::power_vector::halt`]) in neutral, where each MG generates
/// only with its own engine and the MGs keep equal shares: the limit at
/// which the MG share of every unit with an MG stays within its own engine's
/// `(1 − reserve)·P_ICE^max` less its own PTO (of the first `n` `shares`).
/// An engine just restarted at idle reports less than one that ran on, so
/// the sum of the engines' limits (the individual driving limit) would ask
/// that unit's MG for more than its engine gives: it drags the engine below
/// idle. A unit with an MG but no engine caps the shares at 0.
#[inline]
pub fn halt_engine_limit_w(shares: &[UnitShare; MAX_UNITS], n: usize, reserve: f32) -> f32 {
    let n = if n > MAX_UNITS { MAX_UNITS } else { n };
    let mut mgs = 0usize;
    let mut cap = f32::INFINITY;
    let mut pto = 0.0f32;
    let mut i = 0;
    while i < n {
        let sh = &shares[i];
        if sh.engine {
            pto += sh.pto_w;
        }
        if sh.mg {
            mgs += 1;
            let own = if sh.engine {
                (1.0 - reserve) * sh.engine_max_w - sh.pto_w
            } else {
                0.0
            };
            if own < cap {
                cap = own;
            }
        }
        i += 1;
    }
    let gen = if mgs > 0 && cap > 0.0 {
        mgs as f32 * cap
    } else {
        0.0
    };
    (gen + pto) / (1.0 - reserve)
}

/// Preference of unit `u`'s engine for a running role: running, spinning
/// up (cranking), stopped.
#[inline]
fn readiness(u: &UnitInputs) -> u8 {
    if u.engine_running {
        2
    } else if u.engine_speed_radps > 1.0 {
        1
    } else {
        0
    }
}

/// Gives the engine roles of the distributed `out` (first `n` units) to
/// the engines best placed to take them and, when `stop_spare`, keeps only
/// `wanted` engines on (at least the coupled ones): the others are stopped
/// (engine off, clutch open, no power). Units without an engine command
/// (`engine_on` false in `out`) take no role. The totals are unchanged
/// except for the PTO of the stopped engines (which stops with them).
pub fn assign_engines(
    out: &mut [UnitOutputs; MAX_UNITS],
    x: &[UnitInputs; MAX_UNITS],
    n: usize,
    wanted: usize,
    stop_spare: bool,
) {
    let n = if n > MAX_UNITS { MAX_UNITS } else { n };
    // the engine units, best placed first: by readiness, within it the
    // distribution's coupled ones first, then by index (so with every
    // engine running the distribution's choice stands)
    let mut order = [0usize; MAX_UNITS];
    let mut engines = 0usize;
    let mut rank = 6u8;
    while rank > 0 {
        rank -= 1;
        let mut i = 0;
        while i < n {
            let o = &out[i];
            // (each unit has one rank: `engines` stays below MAX_UNITS; the
            // bound keeps the store free of a panic path)
            if o.engine_on
                && 2 * readiness(&x[i]) + o.clutch_closed as u8 == rank
                && engines < MAX_UNITS
            {
                order[engines] = i;
                engines += 1;
            }
            i += 1;
        }
    }
    // the coupled roles, as the power each puts on the shaft (its engine
    // power less the PTO of the unit it was given to)
    let mut shaft = [0.0f32; MAX_UNITS];
    let mut coupled = 0usize;
    let mut i = 0;
    while i < n {
        let o = &out[i];
        if o.engine_on && o.clutch_closed {
            shaft[coupled] = o.engine_power_w - x[i].pto_power_w;
            coupled += 1;
        }
        i += 1;
    }
    let keep = if stop_spare {
        let w = if wanted > coupled { wanted } else { coupled };
        if w > engines {
            engines
        } else {
            w
        }
    } else {
        engines
    };
    let mut r = 0;
    while r < engines {
        // (`order` holds unit indices below `n`; `get` keeps the release
        // firmware free of a bounds-check panic)
        let u = order[r];
        let (Some(o), Some(xu)) = (out.get_mut(u), x.get(u)) else {
            break;
        };
        let pto = xu.pto_power_w;
        if r < coupled {
            o.engine_power_w = pto + shaft[r];
            o.clutch_closed = true;
        } else if r < keep {
            // idles declutched carrying its PTO
            o.engine_power_w = pto;
            o.clutch_closed = false;
        } else {
            o.engine_on = false;
            o.clutch_closed = false;
            o.engine_power_w = 0.0;
        }
        r += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distribution::{distribute, UnitShare};
    use crate::efficiency::{BatteryAtSoc, MgAtSpeed, MgGroup};
    use crate::split::SystemModel;
    const VT: crate::maps::Maps = crate::maps::Maps::vt642();

    /// The engine speed axis node 6 of the VT642 map: 62.831852 + 6 ×
    /// 10.471975 = 125.663702 rad/s (1200 min⁻¹).
    const W6: f32 = 125.663_7;

    fn model(individual: bool, stopped: bool) -> SystemModel {
        SystemModel {
            engine: EngineAtSpeed::new(&VT, W6),
            engine_idle: EngineAtSpeed::new(&VT, 62.831_852),
            engines: 2,
            mg: MgGroup::new(&VT, W6, 2),
            battery: BatteryAtSoc::new(&VT, 0.55, 181.0, 12.07, 2.0),
            aux_w: 30e3,
            individual,
            engine_single_max_w: 390e3,
            spare_engines_stopped: stopped,
        }
    }

    /// One engine carrying the load against two at half load, from the
    /// Willans lines of the VT642 map (maps/vt642.rs, node 6 of the speed
    /// axis: k = 280.23007 W/(N·m), b = 21,150 W; idle node 0: k =
    /// 147.02654 W/(N·m), b = 10,000 W). P_ICE = 200 kW with 20 kW of PTO
    /// (10 kW per engine):
    /// * both coupled: a = 280.23007/125.6637 = 2.229 99, fuel = a·200 kW +
    ///   2·21.15 kW = 445.998 + 42.300 = 488.298 kW;
    /// * one coupled, one idling with its PTO: a·190 kW + 21.15 kW + (2.340 02
    ///   ·10 kW + 10 kW) = 423.698 + 21.150 + 33.400 = 478.248 kW (−10.05 kW);
    /// * one coupled, the other stopped (its PTO off): 423.698 + 21.150 =
    ///   444.848 kW (−43.45 kW).
    #[test]
    fn one_engine_burns_less_than_two_at_half_load() {
        let c = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 0.0,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let a = 280.230_07 / W6;
        let a_idle = 147.026_54 / 62.831_852;
        let two = a * 200e3 + 2.0 * 21_150.0;
        let idling = a * 190e3 + 21_150.0 + (a_idle * 10e3 + 10_000.0);
        let stopped = a * 190e3 + 21_150.0;
        assert!((two - 488_298.0).abs() < 5.0, "{two}");
        assert!((idling - 478_248.0).abs() < 5.0, "{idling}");
        assert!((stopped - 444_848.0).abs() < 5.0, "{stopped}");
        let sync = model(false, false).evaluate(&c);
        let ind = model(true, false).evaluate(&c);
        let off = model(true, true).evaluate(&c);
        assert_eq!((sync.engines_coupled, ind.engines_coupled), (2, 1));
        assert!((sync.fuel_power_w - two).abs() < 2.0);
        assert!((ind.fuel_power_w - idling).abs() < 2.0);
        assert!((off.fuel_power_w - stopped).abs() < 2.0);
        // above one engine's 390 kW both are coupled: individual = synchronous
        let big = Candidate {
            p_ice_w: 500e3,
            ..c
        };
        assert_eq!(model(true, true).evaluate(&big).engines_coupled, 2);
        assert_eq!(
            model(true, true).evaluate(&big).fuel_power_w,
            model(false, false).evaluate(&big).fuel_power_w
        );
    }

    /// Deterministic pseudo-random numbers in `[lo, hi)` (xorshift).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self, lo: f32, hi: f32) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
        }
    }

    /// For random candidates inside the summed limits, after the
    /// distribution and [`assign_engines`]: every unit inside its own engine
    /// (at least its PTO when coupled, at most its available power), MG and
    /// gearbox limits; exactly `engines_needed` engines coupled, running ones
    /// preferred; a stopped engine has no power and an open clutch; the
    /// engines' total is the candidate's less the stopped engines' PTO; the
    /// MG shares sum to P_MG and their electric powers plus the auxiliaries
    /// give the battery terminal power the optimiser evaluated (the DC-link
    /// balance).
    #[test]
    fn every_unit_inside_its_limits() {
        let mut r = Rng(0x9E37_79B9_7F4A_7C15);
        let speed = 150.0;
        let at = MgAtSpeed::new(&VT, speed);
        let mut stopped_seen = 0;
        for case in 0..4000 {
            let stop = case % 2 == 0;
            let mut m = model(true, stop);
            m.engine = EngineAtSpeed::new(&VT, speed);
            m.mg = MgGroup::new(&VT, speed, 2);
            let emax = 390e3;
            let pto = r.next(0.0, 15e3);
            let share = UnitShare {
                engine: true,
                engine_max_w: emax,
                pto_w: pto,
                mg: true,
                gearbox_max_w: 700e3,
                gearbox_min_w: -700e3,
                mg_motor_max_w: 300e3,
                mg_generator_max_w: 300e3,
                ..UnitShare::default()
            };
            let shares = [share, share, UnitShare::default(), UnitShare::default()];
            let p_mg = r.next(-300e3, 300e3);
            let p_ice = r.next(2.0 * pto, 2.0 * emax);
            let c = Candidate {
                p_ice_w: p_ice,
                p_mg_w: p_mg,
                pto_w: 2.0 * pto,
                clutch_closed: true,
                engine_on: true,
            };
            let mut x = [crate::signals::UnitInputs::default(); MAX_UNITS];
            // which engines run now: both, one of them, or none
            let running = case % 4;
            x[0].engine_running = running == 0 || running == 1;
            x[1].engine_running = running == 0 || running == 2;
            x[0].pto_power_w = pto;
            x[1].pto_power_w = pto;
            let k = m.engines_needed(c.p_ice_w);
            let mut out = distribute(&c, k, &shares, 2, Topology::Individual, 3, &at);
            assign_engines(&mut out, &x, 2, k, stop);
            let coupled = out
                .iter()
                .filter(|o| o.engine_on && o.clutch_closed)
                .count();
            assert_eq!(coupled, k, "case {case}");
            assert_eq!(m.evaluate(&c).engines_coupled as usize, k);
            if k == 1 && running == 2 {
                assert!(
                    out[1].clutch_closed,
                    "case {case}: the running engine couples"
                );
            }
            let mut sum_ice = 0.0;
            let mut stopped_pto = 0.0;
            for (i, o) in out.iter().enumerate().take(2) {
                assert!(o.mg_power_w.abs() <= 300e3 + 1.0, "case {case}");
                assert!(o.engine_power_w <= emax + 1.0, "case {case} unit {i}");
                let through = o.mg_power_w
                    + if o.clutch_closed {
                        o.engine_power_w - pto
                    } else {
                        0.0
                    };
                assert!(through.abs() <= 700e3 + 1.0, "case {case}");
                if o.engine_on && o.clutch_closed {
                    assert!(o.engine_power_w >= pto - 1e-3, "case {case}");
                } else if o.engine_on {
                    assert!((o.engine_power_w - pto).abs() < 1.0, "case {case}");
                } else {
                    assert_eq!((o.engine_power_w, o.clutch_closed), (0.0, false));
                    stopped_pto += pto;
                    stopped_seen += 1;
                }
                sum_ice += o.engine_power_w;
            }
            let any_stopped = out.iter().take(2).any(|o| !o.engine_on);
            assert_eq!(any_stopped, stop && k == 1, "case {case}");
            assert!(
                (sum_ice - (c.p_ice_w - stopped_pto)).abs() < 1.0,
                "case {case}: {sum_ice} vs {}",
                c.p_ice_w - stopped_pto
            );
            let sum_mg = out[0].mg_power_w + out[1].mg_power_w;
            assert!((sum_mg - p_mg).abs() < 1.0);
            let pe_units = at.electric_power_w(out[0].mg_power_w)
                + at.electric_power_w(out[1].mg_power_w)
                + m.aux_w;
            let pt = m.evaluate(&c).battery_terminal_w;
            assert!(
                (pe_units - pt).abs() < 1e-3 * pt.abs() + 10.0,
                "case {case}: {pe_units} vs {pt}"
            );
        }
        assert!(stopped_seen > 500, "{stopped_seen}");
    }

    /// Without the start/stop machinery nothing is stopped; with it the
    /// spare is stopped only in individual operation.
    #[test]
    fn spare_stopped_only_with_start_stop_and_individual() {
        assert!(!spare_engines_stopped(Topology::Individual, StartStop::Off));
        assert!(spare_engines_stopped(Topology::Individual, StartStop::Halt));
        assert!(spare_engines_stopped(
            Topology::Individual,
            StartStop::Always
        ));
        assert!(!spare_engines_stopped(
            Topology::Synchronous,
            StartStop::Always
        ));
        // a stopped engine is started only when the power needs it: k = 1
        // keeps the running unit 1 and leaves unit 0 off
        let c = Candidate {
            p_ice_w: 100e3,
            p_mg_w: 0.0,
            pto_w: 10e3,
            clutch_closed: true,
            engine_on: true,
        };
        let s = UnitShare {
            engine: true,
            engine_max_w: 390e3,
            pto_w: 5e3,
            mg: true,
            gearbox_max_w: 1e6,
            gearbox_min_w: -1e6,
            mg_motor_max_w: 300e3,
            mg_generator_max_w: 300e3,
            ..UnitShare::default()
        };
        let mut shares = [s; MAX_UNITS];
        shares[0].engine_max_w = 395e3; // the distribution would take unit 0
        let mut x = [crate::signals::UnitInputs::default(); MAX_UNITS];
        x[0].pto_power_w = 5e3;
        x[1].pto_power_w = 5e3;
        x[1].engine_running = true;
        let at = MgAtSpeed::new(&VT, 150.0);
        let mut out = distribute(&c, 1, &shares, 2, Topology::Individual, 2, &at);
        assert!(out[0].clutch_closed && !out[1].clutch_closed);
        assign_engines(&mut out, &x, 2, 1, true);
        assert!(!out[0].engine_on && out[1].engine_on && out[1].clutch_closed);
        assert_eq!(out[1].engine_power_w, 95e3);
        // Unequal PTOs, both running, the distribution couples unit 1 (more
        // power): nothing moves, and a role moved to a unit with another PTO
        // keeps its shaft power (unit 0 stopped before, 3,270 W PTO, takes
        // unit 1's 90 kW to the shaft: 93,270 W).
        let mut sh = shares;
        sh[0].engine_max_w = 380e3;
        sh[0].pto_w = 3270.0;
        sh[1].pto_w = 3000.0;
        x[0].pto_power_w = 3270.0;
        x[1].pto_power_w = 3000.0;
        x[0].engine_running = true;
        let c = Candidate {
            p_ice_w: 96_270.0,
            pto_w: 6270.0,
            ..c
        };
        let mut out = distribute(&c, 1, &sh, 2, Topology::Individual, 2, &at);
        let before = out;
        assign_engines(&mut out, &x, 2, 1, false);
        assert_eq!(out, before);
        assert!(out[1].clutch_closed && out[1].engine_power_w == 93e3);
        x[1].engine_running = false;
        assign_engines(&mut out, &x, 2, 1, true);
        assert!(out[0].clutch_closed && !out[1].engine_on);
        assert_eq!(out[0].engine_power_w, 93_270.0);
    }

    /// The halt limit by hand, reserve 0.1, 10 kW of PTO per engine, at the
    /// halt rule's worst case: unit 0's engine just restarted and still
    /// below idle speed reports 30 kW, unit 1's 150 kW.
    /// * Each MG may generate `min(0.9·30 − 10, 0.9·150 − 10) = min(17, 125)
    ///   = 17 kW`; two MGs 34 kW, the limit `(34 + 20)/0.9 = 60 kW` (the
    ///   summed limits, 180 kW, would let the MGs generate `0.9·180 − 20 =
    ///   142 kW: the 130 kW electric wanted, about 139 kW mechanical, fits
    ///   under it, and unit 0's engine is asked for about 80 kW of its 30 kW).
    /// * With that limit the halt rule charging 100 kW on 30 kW of
    ///   auxiliaries generates 34 kW mechanical at the MGs, the engines
    ///   give `0.9·60 = 54 kW`, and unit 0's engine carries `10 + 17 = 27 kW
    ///   = 0.9·30 kW`.
    /// * Both at 150 kW: `(2·125 + 20)/0.9 = 300 kW`, the summed limits.
    /// * Unit 1's MG out: only unit 0's generates, `(17 + 20)/0.9 =
    ///   41.111 kW`.
    /// * Unit 1's engine out (its MG has no engine to generate with): no MG
    ///   generates, `10/0.9 = 11.111 kW` (unit 0's PTO only).
    /// * The restarted engine at 5 kW, below its PTO/0.9: no generation,
    ///   `20/0.9 = 22.222 kW`.
    #[test]
    fn halt_limit_is_the_weakest_units_share() {
        use crate::power_vector::{halt, Limits};
        let s = UnitShare {
            engine: true,
            engine_max_w: 150e3,
            pto_w: 10e3,
            mg: true,
            ..UnitShare::default()
        };
        let mut sh = [s; MAX_UNITS];
        sh[0].engine_max_w = 30e3;
        let close = |a: f32, b: f32| (a - b).abs() < 0.5;
        let l = halt_engine_limit_w(&sh, 2, 0.1);
        assert!(close(l, 60e3), "{l}");
        let lim = Limits {
            ice_max_w: l,
            pto_w: 20e3,
            aux_w: 30e3,
            mg_motor_max_w: 600e3,
            mg_generator_max_w: 600e3,
            mg_electric_max_w: 370e3,
            mg_electric_min_w: -430e3,
            gearbox_max_w: 1.2e6,
            gearbox_min_w: -1.2e6,
            ..Limits::default()
        };
        let mg = MgGroup::new(&VT, W6, 2);
        let h = halt(&lim, 100e3, true, &mg);
        assert!(close(h.p_mg_w, -34e3) && close(h.p_ice_w, 54e3), "{h:?}");
        let unit0 = s.pto_w - h.p_mg_w / 2.0;
        assert!(close(unit0, 27e3) && unit0 <= 0.9 * 30e3 + 0.5, "{unit0}");
        // the summed limits would have overloaded unit 0's engine
        let h = halt(
            &Limits {
                ice_max_w: 180e3,
                ..lim
            },
            100e3,
            true,
            &mg,
        );
        let unit0 = s.pto_w - h.p_mg_w / 2.0;
        assert!(-h.p_mg_w < 142e3 && unit0 > 2.0 * 30e3, "{h:?}");

        let full = [s; MAX_UNITS];
        assert!(close(halt_engine_limit_w(&full, 2, 0.1), 300e3));
        let mut no_mg = sh;
        no_mg[1].mg = false;
        assert!(close(halt_engine_limit_w(&no_mg, 2, 0.1), 41_111.1));
        let mut no_engine = sh;
        no_engine[1].engine = false;
        assert!(close(halt_engine_limit_w(&no_engine, 2, 0.1), 11_111.1));
        let mut weak = sh;
        weak[0].engine_max_w = 5e3;
        assert!(close(halt_engine_limit_w(&weak, 2, 0.1), 22_222.2));
        // only the first `n` units count
        assert!(close(halt_engine_limit_w(&sh, 1, 0.1), (17e3 + 10e3) / 0.9));
    }
}
