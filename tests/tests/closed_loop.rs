//! The closed loop's seams on the one-way journey: the PMA behind a
//! recording controller (what processor-in-the-loop uses), replay
//! determinism, the controller's limits on every recorded step, and the
//! other strategies and topologies in the same loop.

use pma_core::signals::{FaultFlags, Inputs, Outputs};
use pma_host_sim::controller::Recording;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::{self, pma::PmaStrategy};
use pma_host_sim::strategy::{StartStop, StrategySpec};

fn scenario(vehicle: &str) -> Scenario {
    let spec = ScenarioSpec {
        track: "staudenbahn-oneway".into(),
        vehicle: vehicle.into(),
        ..ScenarioSpec::default()
    };
    match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => panic!("{vehicle}: {e:#}"),
    }
}

/// Every demand inside the limits the controller was given (its own view).
fn within_limits(i: &Inputs, o: &Outputs, units: usize) -> bool {
    let tol = |l: f32| 1.0 + 1e-4 * l.abs();
    (0..units).all(|k| {
        let (u, c) = (&i.units[k], &o.units[k]);
        c.mg_power_w <= u.mg_max_motor_power_w + tol(u.mg_max_motor_power_w)
            && c.mg_power_w >= -u.mg_max_generator_power_w - tol(u.mg_max_generator_power_w)
            && c.engine_power_w >= 0.0
            && (!c.clutch_closed
                || !c.engine_on
                || c.engine_power_w <= u.engine_max_power_w + tol(u.engine_max_power_w))
    }) && o.friction_brake_power_w >= 0.0
}

#[test]
fn recorded_pma_journey_replays_bit_identically_within_limits() {
    let sc = scenario("vt642-hybrid");
    let mut p = *sc.calibration.params.params();
    p.start_stop = StartStop::Halt;
    let params = match p.validate() {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    };
    let mut st = PmaStrategy::new(Recording::new(pma_core::Pma::<64>::new(params)), &params);
    let out = match sim::run(&sc, &mut st, None) {
        Ok(o) => o,
        Err(e) => panic!("{e:#}"),
    };
    let log = st.into_controller().log;
    assert_eq!(log.len() as u64, out.summary.steps);
    assert_eq!(out.summary.constraint_violations, 0);
    assert_eq!(out.summary.start_stop, "halt");
    // The host core is deterministic: a fresh controller fed the recorded
    // inputs gives the recorded outputs, bit for bit.
    let mut fresh = pma_core::Pma::<64>::new(params);
    let mut mismatches = 0;
    for (i, o) in &log {
        if fresh.step(i) != *o {
            mismatches += 1;
        }
    }
    assert_eq!(mismatches, 0);
    // Every output respects the limits in its inputs, and no step is unsafe.
    let bad = log
        .iter()
        .filter(|(i, o)| !within_limits(i, o, params.units))
        .count();
    assert_eq!(bad, 0);
    assert!(log
        .iter()
        .all(|(_, o)| !o.faults.contains(FaultFlags::SAFE_MODE)));
    // Start/stop at halt switched the engines off at some halts.
    assert!(log.iter().any(|(_, o)| !o.units[0].engine_on));
}

#[test]
fn strategies_and_topologies_run_in_the_same_loop() {
    for (vehicle, spec) in [
        ("vt642-hybrid", StrategySpec::Rule),
        ("vt642-hybrid", StrategySpec::Conventional),
        ("vt642-shared-battery", StrategySpec::Pma(StartStop::Off)),
    ] {
        let sc = scenario(vehicle);
        let mut st = match strategies::build(&spec, &sc, None) {
            Ok(s) => s,
            Err(e) => panic!("{vehicle} {spec:?}: {e:#}"),
        };
        let s = match sim::run(&sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{vehicle} {spec:?}: {e:#}"),
        };
        eprintln!(
            "{vehicle} {}: fuel {:.2} L, FC_Cor {:.2} L, SOC end {:.2} %, violations {}/{}, E-bal {:.1e}",
            s.strategy,
            s.fuel_l,
            s.fc_cor_l,
            s.soc_end * 100.0,
            s.constraint_violations,
            s.speed_limit_violations,
            s.energy_balance_rel_error
        );
        assert_eq!(s.constraint_violations, 0, "{vehicle} {spec:?}");
        assert_eq!(s.speed_limit_violations, 0, "{vehicle} {spec:?}");
        assert!(s.energy_balance_rel_error < 0.005, "{vehicle} {spec:?}");
        assert!(
            s.duration_s <= 1.02 * s.scheduled_duration_s,
            "{vehicle} {spec:?}"
        );
    }
}

/// Known core bug: with one engine removed the
/// core checks the *sum* of the units' gearbox limits and gives the unit with
/// the engine its MG share plus the engine's power, beyond that unit's own
/// gearbox limit (≈ 17,600 steps on the one-way journey, while accelerating).
#[test]
fn one_engine_topology_respects_every_limit() {
    let sc = scenario("vt642-one-engine");
    let mut st = match strategies::build(&StrategySpec::Pma(StartStop::Off), &sc, None) {
        Ok(s) => s,
        Err(e) => panic!("{e:#}"),
    };
    let s = match sim::run(&sc, &mut st, None) {
        Ok(o) => o.summary,
        Err(e) => panic!("{e:#}"),
    };
    assert_eq!(s.constraint_violations, 0);
    assert_eq!(s.speed_limit_violations, 0);
    assert!(s.energy_balance_rel_error < 0.005);
}

#[test]
fn the_pma_refuses_a_train_without_battery() {
    let sc = scenario("vt642-diesel");
    let e = strategies::build(&StrategySpec::Pma(StartStop::Off), &sc, None)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("needs a hybrid vehicle"), "{e}");
}

/// The baselines with one engine removed (the harness's candidates fit each
/// unit's own gearbox, its MG shares are rebalanced like the PMA's): the
/// non-causal ecms and the DP finish the one-way journey inside every limit
/// and charge-sustaining (before, the dp replay ended in the PMA's safe mode
/// with an empty battery, and equal MG shares overloaded the engine unit's
/// gearbox in first gear).
#[test]
fn baselines_run_with_one_engine_removed_inside_every_limit() {
    let sc = scenario("vt642-one-engine");
    for name in ["ecms", "dp"] {
        let spec = StrategySpec::Baseline(name.into(), StartStop::Off);
        let mut st = match strategies::build(&spec, &sc, None) {
            Ok(s) => s,
            Err(e) => panic!("{name}: {e:#}"),
        };
        let s = match sim::run(&sc, &mut st, None) {
            Ok(o) => o.summary,
            Err(e) => panic!("{name}: {e:#}"),
        };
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
    }
}

/// With one engine removed the DP's plan is what its replay does: the
/// quasi-static model prices the MGs at the shares the harness commands
/// (`shares::mg_shares`: at a launch in first gear and at every halt the
/// engine's unit takes other shares than the unit without engine) and takes
/// the halts at idle (the profile run's engine spins up through them). The
/// shares never make one unit's gearbox brake the wheels while the other's
/// drives them in a locked gear (equal MG shares of a charging split did:
/// the circulating power passed both drivelines, `1/η − η` = 16.4 % of it
/// lost, which neither the models nor the request see), and the profile's
/// traction is taken without the PMA's own circulating power
/// (`Driveline::equal_share_w`); in first gear the shares load both
/// converters equally. The replay's corrected fuel is within 0.2 % of the
/// forward pass's fuel plus the FC_Cor correction of its end SOC (measured
/// 16.632 kg planned, 16.653 kg replayed, +0.12 %; −0.36 % before, when the
/// profile's circulation made the plan pessimistic), it burns less than
/// 16.75 kg FC_Cor (17.320 kg before), and at most one step in a thousand
/// in a locked gear circulates power (10 of 164,544).
#[test]
fn dp_plan_and_replay_agree_with_one_engine_removed() {
    use pma_host_sim::baselines::dp::DpOptions;
    use pma_host_sim::baselines::run::{self, DpSettings};
    let sc = scenario("vt642-one-engine");
    let params = sc.calibration.params;
    let settings = DpSettings {
        options: DpOptions {
            progress: false,
            ..DpSettings::default().options
        },
        ..DpSettings::default()
    };
    let plan = match run::plan_dp(&sc, &params, &settings) {
        Ok(p) => p,
        Err(e) => panic!("DP: {e:#}"),
    };
    let mut st = match run::dp_strategy(&plan, &params) {
        Ok(s) => s,
        Err(e) => panic!("dp strategy: {e:#}"),
    };
    // Steps in which, in a locked gear, one unit's gearbox input drives
    // (> 1 kW) while another's brakes (< −1 kW), as the plant delivers it.
    let mut circulating = 0u64;
    let mut locked = 0u64;
    let s = match sim::run_with_plant_hook(&sc, &mut st, None, |train| {
        let m = train.measurements();
        let input = |u: &pma_plant::power_unit::UnitMeasurements| {
            let engine = if u.clutch_closed {
                u.engine_power_w - u.pto_power_w
            } else {
                0.0
            };
            engine + u.mg_power_w
        };
        if m.units.iter().all(|u| u.gear >= 2) {
            locked += 1;
            let drives = m.units.iter().any(|u| input(u) > 1e3);
            let brakes = m.units.iter().any(|u| input(u) < -1e3);
            if drives && brakes {
                circulating += 1;
            }
        }
    }) {
        Ok(o) => o.summary,
        Err(e) => panic!("dp replay: {e:#}"),
    };
    let d = &plan.report;
    let planned_kg =
        d.predicted_fuel_kg + d.lambda_kg_per_soc * (s.soc_start - d.predicted_soc_end);
    let replay_kg = s.fc_cor_l * (s.fuel_kg / s.fuel_l);
    let rel = replay_kg / planned_kg - 1.0;
    eprintln!(
        "dp with one engine removed: planned {planned_kg:.3} kg (λ {:.2} kg per unit SOC), replayed {replay_kg:.3} kg ({:+.2} %); {circulating} of {locked} steps in a locked gear with power circulating between the units",
        d.lambda_kg_per_soc,
        100.0 * rel
    );
    assert!(
        rel.abs() < 0.002,
        "dp replay FC_Cor {replay_kg:.3} kg vs planned {planned_kg:.3} kg ({:+.2} %)",
        100.0 * rel
    );
    assert!(replay_kg < 16.75, "dp replay FC_Cor {replay_kg:.3} kg");
    assert!(locked > 100_000, "{locked} steps in a locked gear");
    assert!(
        circulating * 1000 < locked,
        "{circulating} of {locked} steps with power circulating between the units"
    );
    assert!((s.soc_end - s.soc_start).abs() <= 0.01);
}
