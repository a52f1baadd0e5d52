//! The baselines with individually operated units (`Topology::Individual`)
//! on the one-way journey: dp and ecms choose among the synchronous splits
//! and the one-engine splits (one engine coupled, the other idling
//! declutched with its PTO, or with start/stop `halt`/`always` stopped, as
//! the PMA stops it), each unit inside its own limits, the MG shares moved
//! so that no power circulates between the units and the batteries stay
//! together. Before the per-unit engine check (equal engine shares
//! against each engine's own limit) the dp replay broke a limit in 1,074
//! steps of the default journey: an engine declutched at a launch reports
//! no power below its anti-stall speed, the summed limits did not see it.
//!
//! Run optimised: `cargo test --release -p pma-tests --test baselines_individual`.

use pma_core::params::{StartStop, Topology, ValidParams};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies;
use pma_host_sim::strategy::{Identity, Request, StepInfo, Strategy, StrategySpec};
use pma_plant::{TrainCommand, TrainMeasurements};

fn scenario() -> Scenario {
    let spec = ScenarioSpec {
        track: "staudenbahn-oneway".into(),
        vehicle: "vt642-hybrid".into(),
        ..ScenarioSpec::default()
    };
    match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => panic!("{e:#}"),
    }
}

fn params(sc: &Scenario, topology: Topology, start_stop: StartStop) -> ValidParams {
    let mut p = *sc.calibration.params.params();
    p.topology = topology;
    p.start_stop = start_stop;
    match p.validate() {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    }
}

/// The strategy under test, counting the commands with one engine coupled
/// and the other running declutched (in gear, driving), and those with the
/// two units' engines commanded alike.
struct Counting {
    inner: Box<dyn Strategy>,
    one_engine: u64,
    driving: u64,
    /// Measured steps in a locked gear (both units in gear 2 or above).
    locked: u64,
    /// Of those, steps in which one unit's gearbox input drives (> 1 kW)
    /// while the other's brakes (< −1 kW): power circulating between the
    /// units through the rails.
    circulating: u64,
    /// The largest SOC difference between the two batteries, fraction.
    spread: f64,
}

impl Counting {
    fn measure(&mut self, m: &TrainMeasurements) {
        if let [a, b] = m.batteries.as_slice() {
            self.spread = self.spread.max((a.soc - b.soc).abs());
        }
        if m.units.len() != 2 || m.units.iter().any(|u| u.gear < 2) {
            return;
        }
        self.locked += 1;
        let input = |u: &pma_plant::power_unit::UnitMeasurements| {
            let engine = if u.clutch_closed {
                u.engine_power_w - u.pto_power_w
            } else {
                0.0
            };
            engine + u.mg_power_w
        };
        let drives = m.units.iter().any(|u| input(u) > 1e3);
        let brakes = m.units.iter().any(|u| input(u) < -1e3);
        if drives && brakes {
            self.circulating += 1;
        }
    }

    fn count(&mut self, cmd: &TrainCommand, request: &Request) {
        if request.traction_power_w <= 0.0 || cmd.units.len() != 2 {
            return;
        }
        let (a, b) = (&cmd.units[0], &cmd.units[1]);
        if a.gear == 0 || !(a.engine_on && b.engine_on) {
            return;
        }
        self.driving += 1;
        if a.clutch_closed != b.clutch_closed {
            self.one_engine += 1;
        }
    }
}

impl Strategy for Counting {
    fn identity(&self) -> Identity {
        self.inner.identity()
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        self.measure(m);
        let (c, info) = self.inner.command(m, request, dt_s);
        self.count(&c, request);
        (c, info)
    }
    fn command_into(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
        cmd: &mut TrainCommand,
    ) -> StepInfo {
        self.measure(m);
        let info = self.inner.command_into(m, request, dt_s, cmd);
        self.count(cmd, request);
        info
    }
}

/// The most the two batteries' SOC may differ on the one-way journey, fraction.
const SPREAD_MAX: f64 = 0.05;

/// Enough locked-gear steps for the circulation count to mean something.
fn locked_ok(locked: u64) -> bool {
    locked > 100_000
}

#[test]
fn dp_and_ecms_run_individually_inside_every_limit_and_charge_sustaining() {
    let sc = scenario();
    let p = params(&sc, Topology::Individual, StartStop::Off);
    for name in ["dp", "ecms"] {
        let spec = StrategySpec::Baseline(name.into(), StartStop::Off);
        let inner = match strategies::build(&spec, &sc, Some(&p)) {
            Ok(s) => s,
            Err(e) => panic!("{name}: {e:#}"),
        };
        let mut st = Counting {
            inner,
            one_engine: 0,
            driving: 0,
            locked: 0,
            circulating: 0,
            spread: 0.0,
        };
        let s = match sim::run(&sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{name}: {e:#}"),
        };
        eprintln!(
            "{name} individual: FC_Cor {:.3} L, fuel {:.3} L, SOC {:.4} → {:.4} (min {:.4}), one engine coupled in {} of {} driving steps, violations {}, {} of {} locked-gear steps circulating power, batteries up to {:.4} apart",
            s.fc_cor_l,
            s.fuel_l,
            s.soc_start,
            s.soc_end,
            s.soc_min,
            st.one_engine,
            st.driving,
            s.constraint_violations,
            st.circulating,
            st.locked,
            st.spread
        );
        // no power circulates between the units: a charging split with one
        // engine coupled has the coupled unit's MG generate, not the
        // declutched one's from the wheels (equal MG shares circulated in
        // 68,431 of 292,179 locked-gear steps of the default journey)
        assert!(locked_ok(st.locked), "{name}: {} locked steps", st.locked);
        assert!(
            st.circulating * 1000 < st.locked,
            "{name}: {} of {} locked-gear steps with power circulating between the units",
            st.circulating,
            st.locked
        );
        // and the batteries stay together: the coupled role goes to the
        // unit with the emptier battery
        assert!(
            st.spread < SPREAD_MAX,
            "{name}: batteries {} apart",
            st.spread
        );
        assert_eq!(s.constraint_violations, 0, "{name}");
        assert_eq!(s.speed_limit_violations, 0, "{name}");
        assert!(s.energy_balance_rel_error < 0.005, "{name}");
        assert!(
            (s.soc_end - s.soc_start).abs() <= 0.01,
            "{name}: SOC {} -> {}",
            s.soc_start,
            s.soc_end
        );
        assert!(s.soc_min > 0.3, "{name}: SOC fell to {}", s.soc_min);
        // the one-engine splits are used, not only offered: in at least a
        // tenth of the driving steps one engine is coupled
        assert!(
            st.one_engine * 10 >= st.driving && st.driving > 0,
            "{name}: one engine in {} of {} steps",
            st.one_engine,
            st.driving
        );
    }
}

/// What a start/stop run commanded, step by step, against what the plant
/// reported before the command.
#[derive(Default, Debug)]
struct Engines {
    /// Traction steps (gear engaged) with one engine coupled and the other
    /// commanded off.
    spare_stopped: u64,
    /// Traction steps with both engines commanded on.
    both_on: u64,
    /// Steps in which an engine the plant reported not running was
    /// commanded coupled in gear (the plant cannot couple it).
    coupled_not_running: u64,
    /// Steps in which a stopped or cranking engine was commanded on while
    /// the other was running (the spare's start).
    spare_starts: u64,
}

struct Watching {
    inner: Box<dyn Strategy>,
    seen: Engines,
}

impl Watching {
    fn watch(&mut self, m: &TrainMeasurements, cmd: &TrainCommand) {
        if cmd.units.len() != 2 || m.units.len() != 2 {
            return;
        }
        for (c, u) in cmd.units.iter().zip(&m.units) {
            if c.gear > 0 && c.engine_on && c.clutch_closed && !u.engine_running {
                self.seen.coupled_not_running += 1;
            }
        }
        let (a, b) = (&cmd.units[0], &cmd.units[1]);
        if a.gear > 0 {
            if a.engine_on != b.engine_on && (a.clutch_closed || b.clutch_closed) {
                self.seen.spare_stopped += 1;
            }
            if a.engine_on && b.engine_on {
                self.seen.both_on += 1;
            }
        }
        let running = |k: usize| m.units[k].engine_running;
        for k in 0..2 {
            if cmd.units[k].engine_on && !running(k) && running(1 - k) {
                self.seen.spare_starts += 1;
            }
        }
    }
}

impl Strategy for Watching {
    fn identity(&self) -> Identity {
        self.inner.identity()
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        let (c, info) = self.inner.command(m, request, dt_s);
        self.watch(m, &c);
        (c, info)
    }
    fn command_into(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
        cmd: &mut TrainCommand,
    ) -> StepInfo {
        let info = self.inner.command_into(m, request, dt_s, cmd);
        self.watch(m, cmd);
        info
    }
}

/// With start/stop `always` the spare engine is stopped, as the PMA stops
/// it, and the DP's engine state counts the running engines: dp and ecms
/// run inside every limit, charge-sustaining, the spare stopped in a share
/// of the traction steps and started again before it is coupled (no
/// stopped engine is ever commanded coupled in gear), and the DP, the
/// yardstick, is at or below ecms in FC_Cor.
#[test]
fn dp_and_ecms_stop_the_spare_with_start_stop() {
    let sc = scenario();
    let ss = StartStop::Always;
    let p = params(&sc, Topology::Individual, ss);
    let mut fc_cor = Vec::new();
    for name in ["dp", "ecms"] {
        let spec = StrategySpec::Baseline(name.into(), ss);
        let inner = match strategies::build(&spec, &sc, Some(&p)) {
            Ok(s) => s,
            Err(e) => panic!("{name}: {e:#}"),
        };
        let mut st = Watching {
            inner,
            seen: Engines::default(),
        };
        let s = match sim::run(&sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{name}: {e:#}"),
        };
        let e = &st.seen;
        eprintln!(
            "{name} individual {ss:?}: FC_Cor {:.3} L, fuel {:.3} L, SOC {:.4} → {:.4} (min {:.4}), violations {}, safe share {:?}, {e:?}",
            s.fc_cor_l,
            s.fuel_l,
            s.soc_start,
            s.soc_end,
            s.soc_min,
            s.constraint_violations,
            s.mode_share.get("safe"),
        );
        assert_eq!(s.constraint_violations, 0, "{name}");
        assert_eq!(s.speed_limit_violations, 0, "{name}");
        assert!(s.energy_balance_rel_error < 0.005, "{name}");
        assert!(
            (s.soc_end - s.soc_start).abs() <= 0.01,
            "{name}: SOC {} -> {}",
            s.soc_start,
            s.soc_end
        );
        assert!(s.soc_min > 0.3, "{name}: SOC fell to {}", s.soc_min);
        assert_eq!(e.coupled_not_running, 0, "{name}: {e:?}");
        // the stopped spare is used, not only offered, and started again
        assert!(
            e.spare_stopped * 10 >= e.both_on + e.spare_stopped && e.spare_starts > 0,
            "{name}: {e:?}"
        );
        fc_cor.push(s.fc_cor_l);
    }
    assert!(
        fc_cor[0] <= fc_cor[1],
        "dp {} L above ecms {} L in FC_Cor",
        fc_cor[0],
        fc_cor[1]
    );
}

/// Nothing is refused any more: every baseline takes individual operation
/// with every start/stop variant (aecms is built without a run).
#[test]
fn baselines_take_individual_with_every_start_stop() {
    let sc = scenario();
    for ss in [StartStop::Off, StartStop::Halt, StartStop::Always] {
        let p = params(&sc, Topology::Individual, ss);
        if let Err(e) = pma_host_sim::baselines::harness::check_topology(&p) {
            panic!("{ss:?}: {e:#}");
        }
        let spec = StrategySpec::Baseline("aecms".into(), ss);
        if let Err(e) = strategies::build(&spec, &sc, Some(&p)) {
            panic!("aecms {ss:?}: {e:#}");
        }
    }
}
