//! The DP's engine state against the plant's start/stop model (hand checks),
//! and the DP below every causal strategy with start/stop on a short line.

use pma_core::signals::Mode;
use pma_host_sim::baselines::dp::DpOptions;
use pma_host_sim::baselines::quasi_static::{
    crank_stages, engine_cranking, engine_step, engine_step_with, Split, ENGINE_OFF, ENGINE_ON,
};
use pma_host_sim::baselines::run::{self, DpSettings};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::Scenario;
use pma_host_sim::strategy::StartStop;
use pma_plant::engine::{EngineConfig, EngineState};

fn split(on: bool, closed: bool, follows: bool) -> Split {
    Split {
        engine_power_w: 0.0,
        mg_power_w: 0.0,
        engine_on: on,
        clutch_closed: closed,
        friction_brake_w: 0.0,
        mode: if follows {
            Mode::Recuperation
        } else {
            Mode::PureElectric
        },
        follows_engine: follows,
        spare_stopped: false,
        keeps_engines: false,
    }
}

/// The plant's start (pma-plant `EngineState::commanded`, fuel only while
/// `Running`, `train::shafts`): the MTU 6H 1800's `start_time_s` = 1 s at a
/// step of 0.25 s is Off → Starting 0.75 → 0.5 → 0.25 → Running, four steps
/// without fuel and without engine torque. By hand the DP's start at stages
/// of 0.25 s is ⌈1 / 0.25⌉ = 4 cranking stages at zero fuel (only declutched
/// splits), then running, and the first fuelled stage is the fifth; at 1 s
/// stages one; a 1.5 s start at 1 s stages two.
#[test]
fn start_is_charged_as_the_plant_charges() {
    let e = EngineConfig::mtu_6h1800();
    assert_eq!(e.start_time_s, 1.0);
    let mut speed = 0.0;
    let mut s = EngineState::Off;
    let mut plant_states = Vec::new();
    for _ in 0..5 {
        s = s.commanded(&e, true, 0.25, &mut speed);
        plant_states.push(matches!(s, EngineState::Running));
    }
    assert_eq!(plant_states, [false, false, false, true, true]);
    assert_eq!(speed, e.idle_speed_radps);

    assert_eq!(crank_stages(e.start_time_s, 0.25), 4);
    assert_eq!(crank_stages(e.start_time_s, 1.0), 1);
    assert_eq!(crank_stages(1.5, 1.0), 2);
    assert_eq!(crank_stages(0.0, 1.0), 0);

    // The DP with 4 cranking stages, a declutched split with the engines on
    // from stopped: four unfuelled stages (the fourth ends running), then
    // fuel; a coupled split is infeasible until the engine runs.
    let declutched = split(true, false, false);
    let coupled = split(true, true, false);
    let crank = Some(4);
    let mut mode = ENGINE_OFF;
    let mut dp_states = Vec::new();
    let mut fuelled = Vec::new();
    for _ in 0..5 {
        if mode != ENGINE_ON {
            assert!(engine_step(crank, mode, &coupled).is_none(), "mode {mode}");
        }
        let (next, f) = engine_step(crank, mode, &declutched).unwrap();
        fuelled.push(f);
        mode = next;
        dp_states.push(mode == ENGINE_ON);
    }
    assert_eq!(dp_states, plant_states);
    assert_eq!(fuelled, [false, false, false, false, true]);
    // A stop is immediate and free, as in the plant.
    assert_eq!(
        engine_step(crank, ENGINE_ON, &split(false, false, false)),
        Some((ENGINE_OFF, false))
    );
    assert_eq!(
        EngineState::Running.commanded(&e, false, 0.25, &mut speed),
        EngineState::Off
    );
    assert_eq!(speed, 0.0);
}

/// Braking with start/stop while cruising keeps the engines as they are
/// (the PMA's rule-based recuperation) or stops the running ones (pma-route's
/// `stop-in-braking`; the DP keeps every freedom a strategy uses): from
/// running the split with the engines on (fuelled, still running after) and
/// the one with them off (no fuel, stopped after), from stopped or cranking
/// only the one with them off (no fuel, stopped after, a start in progress
/// dropped), and no start request while braking.
#[test]
fn braking_keeps_or_stops_the_engines_never_starts_them() {
    let on = split(true, false, true);
    let off = split(false, false, true);
    let crank = Some(2);
    assert_eq!(engine_step(crank, ENGINE_ON, &on), Some((ENGINE_ON, true)));
    assert_eq!(
        engine_step(crank, ENGINE_ON, &off),
        Some((ENGINE_OFF, false))
    );
    assert_eq!(
        engine_step(crank, ENGINE_OFF, &off),
        Some((ENGINE_OFF, false))
    );
    assert_eq!(engine_step(crank, ENGINE_OFF, &on), None);
    assert_eq!(
        engine_step(crank, engine_cranking(2), &off),
        Some((ENGINE_OFF, false))
    );
    assert_eq!(engine_step(crank, engine_cranking(2), &on), None);
    assert_eq!(engine_step_with(crank, ENGINE_OFF, &off, true), None);
    assert_eq!(engine_step_with(crank, ENGINE_ON, &off, true), None);
}

fn short_line() -> Scenario {
    Scenario::load(&ScenarioSpec {
        track: "alsternordbahn".into(),
        ..ScenarioSpec::default()
    })
    .expect("alsternordbahn")
}

/// On the shortest embedded line (Alsternordbahn, 15 km, 13 stops) the DP
/// (coarse grid, 0.2 % SOC) has a lower FC_Cor than every causal strategy
/// (conventional, rule, pma, aecms) with start/stop at halts and while
/// cruising, and ends within one point of its start SOC.
#[test]
fn dp_is_below_every_causal_strategy_on_a_short_line() {
    let sc = short_line();
    let settings = DpSettings {
        stage_s: 1.0,
        soc_points: 251,
        options: DpOptions {
            threads: 2,
            progress: false,
            infeasible_cost: Some(run::DP_INFEASIBLE_COST_KG),
        },
        end_band_soc: 0.0,
    };
    for ss in [StartStop::Halt, StartStop::Always] {
        let (c, _) = pma_host_sim::compare(&sc, &settings, ss, false).expect("compare");
        let dp = c.row("dp").unwrap();
        assert!(dp.charge_sustaining, "{ss:?}: dp\n{}", c.table());
        for name in ["conventional", "rule", "pma", "aecms"] {
            let r = c.row(name).unwrap();
            assert!(
                r.fc_cor_l > dp.fc_cor_l,
                "{ss:?}: {name} {:.3} L not above dp {:.3} L\n{}",
                r.fc_cor_l,
                dp.fc_cor_l,
                c.table()
            );
        }
    }
}
