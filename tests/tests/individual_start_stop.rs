//! Individually operated units with start/stop (`Topology::Individual`,
//! spare engines stopped) on a whole journey, against synchronous
//! operation with the same start/stop variant: no fault and no safe mode,
//! every unit's engine carrying its own MG's generation at halts (where an
//! engine just restarted reports less than one that ran on), no stopped
//! spare started to idle through a braking, charge sustained, FC_Cor near
//! synchronous operation's.
//!
//! The short `alsternordbahn` (15.1 km, 13 stops: many restarts) keeps it
//! quick in the release profile.

use pma_core::params::Topology;
use pma_core::signals::{FaultFlags, Inputs, Mode, Outputs};
use pma_host_sim::controller::Hooked;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::pma::PmaStrategy;
use pma_host_sim::strategy::StartStop;
use pma_host_sim::Summary;

/// What the hook counts over a journey.
#[derive(Debug, Default)]
struct Seen {
    /// Steps with a fault flag other than `DEMAND_INFEASIBLE` (which
    /// synchronous operation raises as often).
    faults: u64,
    /// Steps in safe mode.
    safe: u64,
    /// Unit-steps outside the unit's own engine, MG or engine-carries-MG
    /// limits.
    over_limits: u64,
    /// Halt steps, engines coupled in neutral, whose engines report limits
    /// more than 10 % apart (the case the halt limit is for).
    unequal_halts: u64,
    /// Driving steps with one engine coupled and the other stopped.
    one_stopped: u64,
    /// Braking steps with more engines on than were running (at least one):
    /// a stopped spare started to idle through the braking.
    braking_starts: u64,
    /// Braking steps with one engine idling and the other stopped.
    braking_one: u64,
}

fn scenario() -> Scenario {
    let spec = ScenarioSpec {
        track: "alsternordbahn".into(),
        vehicle: "vt642-hybrid".into(),
        ..ScenarioSpec::default()
    };
    match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => panic!("{e:#}"),
    }
}

fn observe(seen: &mut Seen, i: &Inputs, o: &Outputs) {
    let others = o.faults.0 & !FaultFlags::DEMAND_INFEASIBLE;
    seen.faults += u64::from(others != 0);
    seen.safe += u64::from(o.mode == Mode::Safe);
    let tol = |l: f32| 1.0 + 1e-4 * l.abs();
    let halt = matches!(o.mode, Mode::NormalHalt | Mode::HaltCharge);
    for k in 0..2 {
        let (u, c) = (&i.units[k], &o.units[k]);
        let coupled = c.clutch_closed && c.engine_on;
        let mut bad = c.mg_power_w > u.mg_max_motor_power_w + tol(u.mg_max_motor_power_w)
            || c.mg_power_w < -u.mg_max_generator_power_w - tol(u.mg_max_generator_power_w)
            || c.engine_power_w < 0.0
            || (coupled && c.engine_power_w > u.engine_max_power_w + tol(u.engine_max_power_w));
        // In neutral the engine drives its own PTO and its own MG only:
        // P_ICE,k = P_PTO,k − P_MG,k.
        if halt && coupled && u.engine_running {
            bad |= c.engine_power_w + c.mg_power_w < u.pto_power_w - tol(u.pto_power_w);
        }
        seen.over_limits += u64::from(bad);
    }
    let (a, b) = (i.units[0].engine_max_power_w, i.units[1].engine_max_power_w);
    let coupled = |k: usize| o.units[k].clutch_closed && o.units[k].engine_on;
    if halt && coupled(0) && coupled(1) && (a - b).abs() > 0.1 * a.max(b) {
        seen.unequal_halts += 1;
    }
    let on = (0..2).filter(|&k| o.units[k].engine_on).count();
    if o.mode == Mode::Recuperation {
        let running = (0..2).filter(|&k| i.units[k].engine_running).count();
        seen.braking_starts += u64::from(on > running.max(1));
        seen.braking_one += u64::from(on == 1);
    } else if !halt && (coupled(0) != coupled(1)) && on == 1 {
        seen.one_stopped += 1;
    }
}

fn run(sc: &Scenario, topology: Topology, start_stop: StartStop) -> (Summary, Seen) {
    let mut p = *sc.calibration.params.params();
    p.topology = topology;
    p.start_stop = start_stop;
    let params = match p.validate() {
        Ok(v) => v,
        Err(e) => panic!("{topology:?} {start_stop:?}: {e}"),
    };
    let mut seen = Seen::default();
    let summary = {
        let hook = |i: &Inputs, o: &Outputs| observe(&mut seen, i, o);
        let inner = pma_core::Pma::<64>::new(params);
        let mut st = PmaStrategy::new(Hooked { inner, hook }, &params);
        match sim::run(sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{topology:?} {start_stop:?}: {e:#}"),
        }
    };
    (summary, seen)
}

#[test]
fn individual_with_start_stop_runs_without_fault_and_near_synchronous() {
    let sc = scenario();
    for ss in [StartStop::Halt, StartStop::Always] {
        let (sync, _) = run(&sc, Topology::Synchronous, ss);
        let (ind, seen) = run(&sc, Topology::Individual, ss);
        let d_fc = ind.fc_cor_l / sync.fc_cor_l - 1.0;
        eprintln!(
            "{ss:?}: FC_Cor sync {:.3} L, individual {:.3} L ({:+.2} %), SOC end {:.2} %, {seen:?}",
            sync.fc_cor_l,
            ind.fc_cor_l,
            100.0 * d_fc,
            100.0 * ind.soc_end
        );
        assert_eq!(seen.faults, 0, "{ss:?}");
        assert_eq!(seen.safe, 0, "{ss:?}");
        assert_eq!(seen.over_limits, 0, "{ss:?}");
        assert_eq!(seen.braking_starts, 0, "{ss:?}");
        assert_eq!(ind.constraint_violations, 0, "{ss:?}");
        assert_eq!(ind.speed_limit_violations, 0, "{ss:?}");
        assert!(ind.energy_balance_rel_error < 0.005, "{ss:?}");
        // the journey exercised both things individual operation adds
        assert!(seen.unequal_halts > 0, "{ss:?}: {seen:?}");
        assert!(seen.one_stopped > 1000, "{ss:?}: {seen:?}");
        assert!(seen.braking_one > 1000, "{ss:?}: {seen:?}");
        // charge-sustaining, within 1 percentage point of the start
        assert!(
            (ind.soc_end - ind.soc_start).abs() < 0.01,
            "{ss:?}: {}",
            ind.soc_end
        );
        // measured −2.00 % (halt), +0.56 % (always); the failed runs
        // ended at +77 % and +83 %
        assert!(d_fc.abs() < 0.03, "{ss:?}: {d_fc}");
    }
}
