//! Every strategy keeps every speed limit from its first metre: on the
//! default journey and on each embedded line where the line speed drops,
//! no controller period starts with the train above the limit in force at
//! its position. The limit is looked up here from the track's
//! `speed_limits` table (the section whose `from_m` is the last at or before
//! the position), independently of the driver, its profile and its target,
//! and the state is read from the plant itself at the start of every period
//! (`sim::run_with_plant_hook`). The run summary's `speed_limit_violations`
//! (what `run`, `compare` and `case-study` print) must count the same.
//!
//! Two cases outside the presets can make a planner or a driver overshoot and
//! so show the check can fail: a vehicle whose friction brake cannot give the
//! conventional comfort deceleration (before the planner capped it by the
//! brake force, the conventional train of a 60 kN brake was over the 80 km/h
//! limit of Oldenburg–Quakenbrück for 150 periods), and a long controller
//! period (at Ts = 1 s the period's request carried the train past the
//! 80 km/h limit while accelerating, 1 period before the driver's step-ahead
//! guard).
//!
//! The 20 journeys at Ts = 10 ms (four tracks, five strategies, `ecms` tuned
//! by its bisection over whole journeys) take about 3 min on a shared 2-core
//! machine (test profile, opt-level 3).

use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies;
use pma_host_sim::strategy::{StartStop, StrategySpec};
use pma_plant::track::lines;
use pma_plant::{Track, TrainConfig};

/// The limit in force at `position_m`, m/s, from the track's table.
fn limit_from_track_mps(track: &Track, position_m: f64) -> f64 {
    let mut kmh = track.speed_limits[0].kmh;
    for l in &track.speed_limits {
        if l.from_m <= position_m {
            kmh = l.kmh;
        }
    }
    kmh / 3.6
}

/// Periods that started above the limit, and the smallest margin (limit −
/// speed, m/s) over the journey.
struct Overs {
    periods: u64,
    min_margin_mps: f64,
    reported: u64,
}

fn strategy_specs() -> Vec<StrategySpec> {
    vec![
        StrategySpec::Conventional,
        StrategySpec::Rule,
        StrategySpec::Pma(StartStop::Off),
        StrategySpec::Baseline("ecms".into(), StartStop::Off),
        StrategySpec::Baseline("aecms".into(), StartStop::Off),
    ]
}

fn overs(sc: &Scenario, spec: &StrategySpec) -> Overs {
    let mut st = strategies::build(spec, sc, None)
        .unwrap_or_else(|e| panic!("{} {}: {e:#}", sc.track_name, spec.name()));
    let track = sc.track.clone();
    let mut periods = 0u64;
    let mut min_margin_mps = f64::INFINITY;
    let out = sim::run_with_plant_hook(sc, &mut st, None, |train| {
        let margin = limit_from_track_mps(&track, train.position_m()) - train.speed_mps();
        min_margin_mps = min_margin_mps.min(margin);
        if margin < -1e-9 {
            periods += 1;
        }
    })
    .unwrap_or_else(|e| panic!("{} {}: {e:#}", sc.track_name, spec.name()));
    Overs {
        periods,
        min_margin_mps,
        reported: out.summary.speed_limit_violations,
    }
}

fn check(sc: &Scenario, spec: &StrategySpec) {
    let o = overs(sc, spec);
    eprintln!(
        "{} {} dt {} s: {} periods over the limit (summary {}), smallest margin {:.3} m/s",
        sc.track_name,
        spec.name(),
        sc.dt_s,
        o.periods,
        o.reported,
        o.min_margin_mps
    );
    assert_eq!(
        o.reported,
        o.periods,
        "{} {}: the summary counts what the track says",
        sc.track_name,
        spec.name()
    );
    assert_eq!(
        o.periods,
        0,
        "{} {}: above the limit (smallest margin {} m/s)",
        sc.track_name,
        spec.name(),
        o.min_margin_mps
    );
}

fn scenario(track: &str, dt_s: f64) -> Scenario {
    let spec = ScenarioSpec {
        track: track.into(),
        dt_s,
        ..ScenarioSpec::default()
    };
    Scenario::load(&spec).unwrap_or_else(|e| panic!("{track}: {e:#}"))
}

/// The embedded lines whose line speed drops somewhere, and the default
/// journey.
fn tracks_with_a_drop() -> Vec<String> {
    let mut names = vec![ScenarioSpec::default().track];
    for name in [
        lines::ALLGAEU,
        lines::OLDENBURG,
        lines::ALSTERNORDBAHN,
        lines::VOGELSBERGBAHN,
    ] {
        let t = Track::embedded(name).unwrap();
        if t.speed_limits.windows(2).any(|w| w[1].kmh < w[0].kmh) {
            names.push(name.to_string());
        }
    }
    names
}

#[test]
fn the_lines_with_a_drop_are_the_three_and_the_check_sees_each_drop() {
    let names = tracks_with_a_drop();
    assert_eq!(
        names[1..],
        [lines::ALLGAEU, lines::OLDENBURG, lines::VOGELSBERGBAHN]
    );
    // hand: Oldenburg–Quakenbrück drops from 120 to 80 km/h at 45.0 km
    let t = Track::embedded(lines::OLDENBURG).unwrap();
    assert_eq!(limit_from_track_mps(&t, 44_999.9), 120.0 / 3.6);
    assert_eq!(limit_from_track_mps(&t, 45_000.0), 80.0 / 3.6);
    assert_eq!(limit_from_track_mps(&t, 0.0), 80.0 / 3.6);
}

#[test]
fn every_strategy_keeps_every_limit_on_the_lines_with_a_drop() {
    for track in tracks_with_a_drop() {
        let sc = scenario(&track, 0.01);
        for spec in strategy_specs() {
            check(&sc, &spec);
        }
    }
}

#[test]
fn a_weak_friction_brake_still_keeps_the_limits() {
    // 60 kN: below m_eq · 1 m/s² (83 t · 1.08 = 89.6 t), so the comfort
    // deceleration is out of the friction brake's reach
    let base = scenario(lines::OLDENBURG, 0.01);
    let mut train = TrainConfig::preset("vt642-hybrid").unwrap();
    train.vehicle.max_friction_brake_force_n = 60_000.0;
    assert!(train.vehicle.max_friction_brake_force_n < train.vehicle.equivalent_mass_kg());
    for track in [lines::OLDENBURG, lines::ALLGAEU] {
        let t = Track::embedded(track).unwrap();
        let sc = Scenario::new(
            track.into(),
            "vt642-hybrid, 60 kN friction brake".into(),
            t,
            train.clone(),
            base.dt_s,
            None,
        )
        .unwrap();
        for spec in [
            StrategySpec::Conventional,
            StrategySpec::Pma(StartStop::Off),
        ] {
            check(&sc, &spec);
        }
    }
}

#[test]
fn a_long_controller_period_still_keeps_the_limits() {
    for dt_s in [0.5, 1.0] {
        let sc = scenario(lines::OLDENBURG, dt_s);
        for spec in [
            StrategySpec::Conventional,
            StrategySpec::Pma(StartStop::Off),
        ] {
            check(&sc, &spec);
        }
    }
}
