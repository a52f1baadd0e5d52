//! The baselines with individually operated units (`Topology::Individual`,
//! start/stop off) on the one-way journey: dp and ecms choose among the
//! synchronous splits and the one-engine splits (one engine coupled, the
//! other idling declutched with its PTO, equal MG shares), each unit inside
//! its own limits. Before the per-unit engine check (equal engine shares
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
}

impl Counting {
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
        let info = self.inner.command_into(m, request, dt_s, cmd);
        self.count(cmd, request);
        info
    }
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
        };
        let s = match sim::run(&sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{name}: {e:#}"),
        };
        eprintln!(
            "{name} individual: FC_Cor {:.3} L, fuel {:.3} L, SOC {:.4} → {:.4} (min {:.4}), one engine coupled in {} of {} driving steps, violations {}",
            s.fc_cor_l,
            s.fuel_l,
            s.soc_start,
            s.soc_end,
            s.soc_min,
            st.one_engine,
            st.driving,
            s.constraint_violations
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

/// With start/stop the spare would be stopped: the DP has no engine state
/// per unit, so the baselines refuse, saying why.
#[test]
fn baselines_refuse_individual_with_start_stop() {
    let sc = scenario();
    for ss in [StartStop::Halt, StartStop::Always] {
        let p = params(&sc, Topology::Individual, ss);
        for name in ["dp", "ecms", "aecms"] {
            let spec = StrategySpec::Baseline(name.into(), ss);
            match strategies::build(&spec, &sc, Some(&p)) {
                Ok(_) => panic!("{name} {ss:?}: individual with start/stop taken"),
                Err(e) => {
                    let m = format!("{e:#}");
                    assert!(
                        m.contains("only with start/stop off")
                            && m.contains("engine state per unit"),
                        "{name} {ss:?}: {m}"
                    );
                }
            }
        }
    }
}
