//! Host benchmarks against the real-time budget of DESIGN §9: a closed-loop
//! hybrid journey at Ts = 10 ms must run at least 10,000× faster than real
//! time on one core, i.e. one loop period (controller + plant) within 1 µs.
//!
//! * `core_step/typical`, `core_step/worst`: one `Pma::<64>::step` while
//!   cruising at 70 km/h (typical), and on the slowest of four situations
//!   (accelerating with a large request, braking, charging below the SOC
//!   target, cruising), chosen by timing each before the measurement;
//! * `plant_step/hybrid`: one 10 ms step of the two-unit hybrid train;
//! * `journey/<strategy>_staudenbahn`: the whole default journey with each
//!   causal strategy (conventional, pma, rule, ecms, aecms), and the pma
//!   journey per step (`journey/pma_staudenbahn#step`: the closed-loop step,
//!   driver + plant + PMA + bookkeeping, against 0.5 µs = 20,000× real
//!   time); the DP's backward pass is timed by the `dp` bench.
//!
//! Run with `cargo xtask bench` (prints each figure against its budget) or
//! `cargo bench -p pma-host-sim --bench realtime`. The budgets are written to
//! `<criterion dir>/pma-budgets.tsv` for `cargo xtask bench` to read.

use criterion::{criterion_group, Criterion};
use pma_core::signals::{BatteryInputs, Inputs, UnitInputs};
use pma_host_sim::baselines::ecms::Ecms;
use pma_host_sim::baselines::run;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies;
use pma_host_sim::strategy::{StartStop, Strategy, StrategySpec};
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

/// One loop period's budget, ns: Ts / 10,000.
const STEP_BUDGET_NS: f64 = 0.010 / 10_000.0 * 1e9;
/// The closed-loop step's target, ns: 20,000× real time at Ts = 10 ms.
const CLOSED_LOOP_STEP_BUDGET_NS: f64 = 500.0;
const RPM: f32 = core::f32::consts::PI / 30.0;

fn criterion_dir() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target"))
        .join("criterion")
}

fn unit(speed_radps: f32, gear: u8) -> UnitInputs {
    UnitInputs {
        engine_speed_radps: speed_radps,
        mg_speed_radps: speed_radps,
        engine_running: true,
        engine_fault: false,
        engine_max_power_w: 390_000.0,
        pto_power_w: 15_000.0,
        mg_max_motor_power_w: 300_000.0,
        mg_max_generator_power_w: 300_000.0,
        mg_temperature_k: 330.0,
        mg_derated: false,
        mg_fault: false,
        gearbox_max_power_w: 450_000.0,
        gearbox_min_power_w: -450_000.0,
        gear,
        clutch_closed: true,
    }
}

fn battery(soc: f32) -> BatteryInputs {
    BatteryInputs {
        soc,
        voltage_v: 670.0,
        current_a: 0.0,
        max_discharge_current_a: 300.0,
        max_charge_current_a: 300.0,
        connected: true,
        fault: false,
        aux_power_w: 15_000.0,
    }
}

/// Cruising at 70 km/h in fifth gear with a moderate request.
fn typical_inputs() -> Inputs {
    let mut i = Inputs {
        traction_power_request_w: 120_000.0,
        vehicle_speed_mps: 70.0 / 3.6,
        ..Inputs::default()
    };
    i.units[0] = unit(1400.0 * RPM, 5);
    i.units[1] = unit(1400.0 * RPM, 5);
    i.batteries[0] = battery(0.55);
    i.batteries[1] = battery(0.55);
    i
}

/// Accelerating at 40 km/h with a large request, SOC below target (charge
/// trigger), every split between pure ICE and full MG feasible.
fn worst_inputs() -> Inputs {
    let mut i = Inputs {
        traction_power_request_w: 600_000.0,
        vehicle_speed_mps: 40.0 / 3.6,
        ..Inputs::default()
    };
    i.units[0] = unit(1600.0 * RPM, 3);
    i.units[1] = unit(1600.0 * RPM, 3);
    i.batteries[0] = battery(0.45);
    i.batteries[1] = battery(0.45);
    i
}

/// Braking at 50 km/h: recuperation, the MGs at their generator limits.
fn braking_inputs() -> Inputs {
    let mut i = typical_inputs();
    i.traction_power_request_w = -500_000.0;
    i.vehicle_speed_mps = 50.0 / 3.6;
    i
}

/// Cruising with the SOC well below target (charge trigger, Charge Mode).
fn charging_inputs() -> Inputs {
    let mut i = typical_inputs();
    i.batteries[0] = battery(0.40);
    i.batteries[1] = battery(0.40);
    i
}

/// The slowest of the candidate input sets, timed over 20,000 steps each
/// after settling (the core's worst case is a property of its code paths;
/// this picks the heaviest of the journey's situations).
fn slowest(params: pma_core::params::ValidParams) -> (&'static str, Inputs) {
    let sets = [
        ("accelerate", worst_inputs()),
        ("brake", braking_inputs()),
        ("charge", charging_inputs()),
        ("cruise", typical_inputs()),
    ];
    let mut best = ("cruise", typical_inputs(), 0.0);
    for (name, inputs) in sets {
        let mut pma = pma_core::Pma::<64>::new(params);
        for _ in 0..1000 {
            black_box(pma.step(&inputs));
        }
        let t0 = std::time::Instant::now();
        for _ in 0..20_000 {
            black_box(pma.step(black_box(&inputs)));
        }
        let t = t0.elapsed().as_secs_f64();
        if t > best.2 {
            best = (name, inputs, t);
        }
    }
    (best.0, best.1)
}

fn core_step(c: &mut Criterion) {
    let params = match pma_core::params::Params::vt642().validate() {
        Ok(p) => p,
        Err(e) => panic!("default parameters: {e}"),
    };
    let (worst_name, worst) = slowest(params);
    eprintln!("core_step/worst: the slowest input set is `{worst_name}`");
    let mut g = c.benchmark_group("core_step");
    for (name, inputs) in [("typical", typical_inputs()), ("worst", worst)] {
        let mut pma = pma_core::Pma::<64>::new(params);
        // Settle the drive-event and SOC-control state on these inputs.
        for _ in 0..1000 {
            black_box(pma.step(&inputs));
        }
        g.bench_function(name, |b| b.iter(|| black_box(pma.step(black_box(&inputs)))));
    }
    g.finish();
}

fn scenario() -> Scenario {
    match Scenario::load(&ScenarioSpec::default()) {
        Ok(s) => s,
        Err(e) => panic!("default scenario: {e:#}"),
    }
}

fn plant_step(c: &mut Criterion) {
    let sc = scenario();
    let mut g = c.benchmark_group("plant_step");
    let mut train = match pma_plant::Train::new(&sc.train, sc.soc0) {
        Ok(t) => t,
        Err(e) => panic!("train: {e}"),
    };
    let cmd = pma_host_sim::plant_glue::cruise_command(&sc.train, 60_000.0);
    // Accelerate to a cruising state first.
    for _ in 0..3000 {
        train.step(sc.dt_s, &cmd, 0.0);
    }
    g.bench_function("hybrid", |b| {
        b.iter(|| {
            train.step(sc.dt_s, black_box(&cmd), black_box(0.0));
        })
    });
    g.finish();
}

/// The strategies of the whole-journey benchmark: `(id, spec)`.
fn journey_strategies() -> Vec<(&'static str, StrategySpec)> {
    vec![
        ("conventional", StrategySpec::Conventional),
        ("pma", StrategySpec::Pma(StartStop::Off)),
        ("rule", StrategySpec::Rule),
        (
            "ecms",
            StrategySpec::Baseline("ecms".into(), StartStop::Off),
        ),
        (
            "aecms",
            StrategySpec::Baseline("aecms".into(), StartStop::Off),
        ),
    ]
}

fn journey(c: &mut Criterion) {
    let sc = scenario();
    let params = sc.calibration.params;
    // The non-causal ECMS tunes its equivalence factor over whole journeys
    // when built: tuned once here, outside every timed run.
    let ecms_s = match run::tune_ecms(&sc, &params) {
        Ok(t) => t.best.s,
        Err(e) => panic!("ecms tuning: {e:#}"),
    };
    let mut g = c.benchmark_group("journey");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(15));
    for (id, spec) in journey_strategies() {
        let build = || -> Box<dyn Strategy> {
            if id == "ecms" {
                return Box::new(run::BaselineStrategy::new(
                    "ecms",
                    &params,
                    Ecms { s: ecms_s },
                ));
            }
            match strategies::build(&spec, &sc, None) {
                Ok(s) => s,
                Err(e) => panic!("strategy {id}: {e:#}"),
            }
        };
        // One untimed run for the journey's simulated duration (the budget).
        let (duration_s, steps) = match sim::run(&sc, &mut build(), None) {
            Ok(o) => (o.summary.duration_s, o.summary.steps),
            Err(e) => panic!("journey {id}: {e:#}"),
        };
        write_budget(
            &format!("journey/{id}_staudenbahn"),
            duration_s / 10_000.0 * 1e9,
            &format!(
                "whole journey, {id} ({duration_s:.0} s simulated, {steps} steps) ≥ 10,000× real time"
            ),
            None,
        );
        if id == "pma" {
            // the same runs per step: the closed-loop step (driver + plant +
            // PMA + bookkeeping) against its 20,000× target
            write_budget(
                &format!("journey/{id}_staudenbahn#step"),
                CLOSED_LOOP_STEP_BUDGET_NS,
                &format!("closed-loop step, {id} (the journey's mean / {steps} steps) ≥ 20,000× real time"),
                Some(steps),
            );
        }
        // The strategy is built outside the timed part.
        g.bench_function(format!("{id}_staudenbahn"), |b| {
            b.iter_batched(
                build,
                |mut s| match sim::run(&sc, &mut s, None) {
                    Ok(o) => black_box(o.summary.fc_cor_l),
                    Err(e) => panic!("journey {id}: {e:#}"),
                },
                criterion::BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// Appends (or replaces) one budget line of `pma-budgets.tsv`; `per`: the
/// estimate of `id`'s part before `#` is divided by it (a per-step figure).
fn write_budget(id: &str, budget_ns: f64, what: &str, per: Option<u64>) {
    let dir = criterion_dir();
    let path = dir.join("pma-budgets.tsv");
    let _ = std::fs::create_dir_all(&dir);
    let old = std::fs::read_to_string(&path).unwrap_or_default();
    let mut lines: Vec<String> = old
        .lines()
        .filter(|l| !l.starts_with(&format!("{id}\t")))
        .map(String::from)
        .collect();
    lines.push(match per {
        Some(n) => format!("{id}\t{budget_ns}\t{what}\t{n}"),
        None => format!("{id}\t{budget_ns}\t{what}"),
    });
    let _ = std::fs::write(&path, lines.join("\n") + "\n");
}

criterion_group!(benches, core_step, plant_step, journey);

fn main() {
    write_budget(
        "core_step/typical",
        STEP_BUDGET_NS,
        "one loop period (Ts/10,000) for the core alone, cruising",
        None,
    );
    write_budget(
        "core_step/worst",
        STEP_BUDGET_NS,
        "one loop period (Ts/10,000) for the core alone, worst case",
        None,
    );
    write_budget(
        "plant_step/hybrid",
        STEP_BUDGET_NS,
        "one loop period (Ts/10,000) for the plant alone",
        None,
    );
    benches();
    Criterion::default().configure_from_args().final_summary();
}
