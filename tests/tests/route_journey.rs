//! `pma-route` against the DP on a short embedded line (alsternordbahn,
//! 15 km, 13 stops, start/stop off): charge-sustaining, below the
//! publication's PMA, and its gaps to the DP where they were measured
//! (README "pma-route": +0.22 % in FC_Cor and +0.76 % in fuel with the
//! default departures `no-launch-boost,boost-above-plan=0,
//! no-halt-charging,charge-in-acceleration,charge-at-full-load,
//! stop-in-braking` (the last acts with start/stop `always` only, and the
//! final braking in the plan over braking descents only: neither moves
//! these figures, nor does `engines-carry-climbs`, measured with and
//! without) against
//! `compare`'s DP settings, used here too; +2.27 % and +1.65 % with the
//! earlier default `charge-in-acceleration,no-halt-charging`), within ±0.3
//! points.

use pma_core::params::ValidParams;
use pma_host_sim::baselines::dp::DpOptions;
use pma_host_sim::baselines::run::{self, DpPlan, DpSettings};
use pma_host_sim::report::summary::Summary;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategy::{StartStop, StrategySpec};

/// `track` with the default train.
fn scenario(track: &str) -> Scenario {
    Scenario::load(&ScenarioSpec {
        track: track.into(),
        ..ScenarioSpec::default()
    })
    .expect(track)
}

/// The DP over `sc` with `compare`'s settings (no progress bar): its plan
/// and its replay's summary.
fn dp_plan_and_replay(sc: &Scenario, params: &ValidParams) -> (DpPlan, Summary) {
    let settings = DpSettings {
        options: DpOptions {
            progress: false,
            ..DpSettings::default().options
        },
        ..DpSettings::default()
    };
    let plan = run::plan_dp(sc, params, &settings).expect("DP");
    let mut st = run::dp_strategy(&plan, params).expect("dp strategy");
    let dp = sim::run(sc, &mut st, None).expect("dp replay").summary;
    (plan, dp)
}

#[test]
fn pma_route_is_charge_sustaining_and_its_gap_to_dp_is_as_measured() {
    let sc = scenario("alsternordbahn");
    let params = sc.calibration.params;
    let (plan, dp) = dp_plan_and_replay(&sc, &params);
    let pma = plan.pma_run.summary.clone();
    let mut st =
        pma_host_sim::strategies::build(&StrategySpec::PmaRoute(StartStop::Off), &sc, None)
            .expect("pma-route");
    let r = sim::run(&sc, &mut st, None).expect("pma-route run").summary;
    assert_eq!(r.strategy, "pma-route");
    assert!(
        (r.soc_end - r.soc_start).abs() <= 0.01,
        "not charge-sustaining: {} → {}",
        r.soc_start,
        r.soc_end
    );
    let gap = |x: f64, d: f64| 100.0 * (x / d - 1.0);
    let (g_cor, g_fuel) = (gap(r.fc_cor_l, dp.fc_cor_l), gap(r.fuel_l, dp.fuel_l));
    assert!((g_cor - 0.22).abs() <= 0.3, "FC_Cor gap {g_cor:+.2} %");
    assert!((g_fuel - 0.76).abs() <= 0.3, "fuel gap {g_fuel:+.2} %");
    assert!(
        r.fc_cor_l < pma.fc_cor_l,
        "{} vs pma {}",
        r.fc_cor_l,
        pma.fc_cor_l
    );
}

/// With one engine removed the engines cannot carry a launch and the
/// trigger's charge together: the forced charge while accelerating must not
/// take the traction (before, on a climb in first gear it did, the train
/// never left first gear, the journey took twice its schedule and the
/// battery ran empty into safe mode). pma-route with start/stop off on the
/// one-way journey keeps to its timetable like pma and stays
/// charge-sustaining.
#[test]
fn pma_route_with_one_engine_keeps_its_timetable_and_its_soc() {
    let sc = Scenario::load(&ScenarioSpec {
        track: "staudenbahn-oneway".into(),
        vehicle: "vt642-one-engine".into(),
        ..ScenarioSpec::default()
    })
    .expect("one-way journey, one engine");
    let run = |spec: StrategySpec| {
        let mut st = pma_host_sim::strategies::build(&spec, &sc, None).expect("strategy");
        sim::run(&sc, &mut st, None).expect("run").summary
    };
    let pma = run(StrategySpec::Pma(StartStop::Off));
    let r = run(StrategySpec::PmaRoute(StartStop::Off));
    assert!(
        r.duration_s <= pma.duration_s + 2.0,
        "pma-route {} s, pma {} s",
        r.duration_s,
        pma.duration_s
    );
    assert!(
        (r.soc_end - r.soc_start).abs() <= 0.01 && r.soc_min > 0.4,
        "SOC {} → {} (min {})",
        r.soc_start,
        r.soc_end,
        r.soc_min
    );
    assert_eq!(r.constraint_violations, 0);
}

/// pma-route stops the engines while braking with start/stop `always`
/// (`stop-in-braking`); the DP may do the same (a braking split with the
/// engines off is feasible from running), so it stays the lower bound. On
/// the summit line, where the DP braked 1,030 engine-seconds with its
/// engines idling when it was held to "braking keeps the engines as they
/// are", pma-route was 1.81 % below it in FC_Cor (11.824 against 12.042 L);
/// with the choice the DP is below pma-route, charge-sustaining, and its
/// engines run less while braking than before (README "pma-route",
/// fairness).
#[test]
fn dp_stays_below_pma_route_with_stop_in_braking_on_the_summit_line() {
    let sc = scenario("allgaeu-immenstadt-lindau");
    let params = {
        let mut p = *sc.calibration.params.params();
        p.start_stop = pma_core::params::StartStop::Always;
        pma_host_sim::calibration::validate(&p, "controller parameters").expect("params")
    };
    let (_, dp) = dp_plan_and_replay(&sc, &params);
    let mut st =
        pma_host_sim::strategies::build(&StrategySpec::PmaRoute(StartStop::Always), &sc, None)
            .expect("pma-route");
    let r = sim::run(&sc, &mut st, None).expect("pma-route run").summary;
    assert!(
        (dp.soc_end - dp.soc_start).abs() <= 0.01,
        "dp not charge-sustaining: {} → {}",
        dp.soc_start,
        dp.soc_end
    );
    assert!(
        dp.fc_cor_l < r.fc_cor_l,
        "dp {:.3} L not below pma-route {:.3} L",
        dp.fc_cor_l,
        r.fc_cor_l
    );
}

/// The DP's replay and pma-route with `config` and with `without` (start/stop
/// `ss` for both, `compare`'s DP settings) on `track`, each pma-route run
/// asserted charge-sustaining (|SOC_end − SOC_start| ≤ 1 point): `(dp, with,
/// without)`.
fn dp_and_route_with_and_without(
    track: &str,
    ss: StartStop,
    config: pma_core::route::RouteConfig,
    without: pma_core::route::RouteConfig,
) -> (Summary, Summary, Summary) {
    use pma_host_sim::strategies::pma_route::PmaRoute;
    let sc = scenario(track);
    let params = pma_host_sim::strategies::pma_params(&sc.calibration.params, ss).unwrap();
    let (_, dp) = dp_plan_and_replay(&sc, &params);
    let route = |config| {
        let mut st = PmaRoute::new(params, config, sc.track.clone());
        let r = sim::run(&sc, &mut st, None).expect("pma-route run").summary;
        assert!(
            (r.soc_end - r.soc_start).abs() <= 0.01,
            "{track}: not charge-sustaining: {} → {}",
            r.soc_start,
            r.soc_end
        );
        r
    };
    (dp, route(config), route(without))
}

/// Gap of `x` to `d`, %.
fn gap(x: f64, d: f64) -> f64 {
    100.0 * (x / d - 1.0)
}

/// `charge-on-climbs` (README "pma-route", charging on loaded climbs) on
/// Vogelsbergbahn, the one embedded line with climbs the MGs cannot carry
/// at the limit (start/stop off): with the default departures pma-route is
/// charge-sustaining and within 1 % of the DP in FC_Cor and fuel (measured
/// +0.92 % / +0.65 %), and without the switch its FC_Cor is higher (75.999
/// against 75.928 L, +1.02 %: outside 1 %). Measured before
/// `descent-drain` and `leg-budget`, so both runs leave those off (with
/// both on, the run without `charge-on-climbs` is +0.97 %).
#[test]
fn charge_on_climbs_brings_vogelsbergbahn_within_one_percent_of_the_dp() {
    use pma_host_sim::strategies::pma_route::DEFAULT_CONFIG;
    const { assert!(DEFAULT_CONFIG.charge_on_climbs) };
    let before = pma_core::route::RouteConfig {
        descent_drain: false,
        leg_budget: false,
        ..DEFAULT_CONFIG
    };
    let (dp, on, off) = dp_and_route_with_and_without(
        "vogelsbergbahn",
        StartStop::Off,
        before,
        pma_core::route::RouteConfig {
            charge_on_climbs: false,
            ..before
        },
    );
    let (g_cor, g_fuel) = (gap(on.fc_cor_l, dp.fc_cor_l), gap(on.fuel_l, dp.fuel_l));
    assert!(
        g_cor <= 1.0 && g_fuel <= 1.0,
        "{g_cor:+.2} % / {g_fuel:+.2} %"
    );
    assert!(
        off.fc_cor_l > on.fc_cor_l && gap(off.fc_cor_l, dp.fc_cor_l) > 1.0,
        "without: {} L, with: {} L, dp {} L",
        off.fc_cor_l,
        on.fc_cor_l,
        dp.fc_cor_l
    );
}

/// `engines-carry-climbs` (README "pma-route", engines carrying the climbs)
/// on the summit line (allgaeu-immenstadt-lindau, start/stop off): without
/// it the plan lets the climbs the MGs can carry consume the return of the
/// long descent after them, asks for SOC_Trg at the foot, and the trigger
/// charges on the 7 km level approach; with it the descent's return is held
/// from before the climbs and spent on the approach. Measured against the
/// DP (`compare`'s settings): FC_Cor +0.84 % with it (14.474 L), +1.46 %
/// without (14.563 L), both charge-sustaining; within ±0.3 points, and
/// with it below without. Measured before `descent-drain`, so both runs
/// leave that switch off.
#[test]
fn engines_carry_climbs_spends_the_descents_return_before_the_summit() {
    use pma_host_sim::strategies::pma_route::DEFAULT_CONFIG;
    const { assert!(DEFAULT_CONFIG.engines_carry_climbs) };
    let before = pma_core::route::RouteConfig {
        descent_drain: false,
        leg_budget: false,
        ..DEFAULT_CONFIG
    };
    let (dp, on, off) = dp_and_route_with_and_without(
        "allgaeu-immenstadt-lindau",
        StartStop::Off,
        before,
        pma_core::route::RouteConfig {
            engines_carry_climbs: false,
            ..before
        },
    );
    let (g_on, g_off) = (
        gap(on.fc_cor_l, dp.fc_cor_l),
        gap(off.fc_cor_l, dp.fc_cor_l),
    );
    assert!((g_on - 0.84).abs() <= 0.3, "with: FC_Cor gap {g_on:+.2} %");
    assert!(
        (g_off - 1.46).abs() <= 0.3,
        "without: FC_Cor gap {g_off:+.2} %"
    );
    assert!(
        on.fc_cor_l < off.fc_cor_l,
        "with: {} L, without: {} L",
        on.fc_cor_l,
        off.fc_cor_l
    );
}

/// `descent-drain` (README "pma-route", the auxiliaries on braking
/// descents) on the summit line (allgaeu-immenstadt-lindau) with start/stop
/// `halt`: the last 21 km into Lindau are a braking descent that returns
/// less than the auxiliaries draw. Without the switch the plan counts it 0,
/// holds room for the whole final braking at its top, and pma-route ends
/// the line 0.37 point below its start SOC (0.5463), FC_Cor +1.36 % above
/// the DP; with it the final braking refills the drain first in the plan,
/// and pma-route is within 1 % of the DP in FC_Cor and in fuel (measured
/// +0.84 % / +0.53 %, end SOC 0.5527). Measured before `leg-budget`, so
/// both runs leave that switch off.
#[test]
fn descent_drain_brings_the_summit_line_with_halt_within_one_percent_of_the_dp() {
    use pma_host_sim::strategies::pma_route::DEFAULT_CONFIG;
    const { assert!(DEFAULT_CONFIG.descent_drain) };
    let before = pma_core::route::RouteConfig {
        leg_budget: false,
        ..DEFAULT_CONFIG
    };
    let (dp, on, off) = dp_and_route_with_and_without(
        "allgaeu-immenstadt-lindau",
        StartStop::Halt,
        before,
        pma_core::route::RouteConfig {
            descent_drain: false,
            ..before
        },
    );
    let (g_cor, g_fuel) = (gap(on.fc_cor_l, dp.fc_cor_l), gap(on.fuel_l, dp.fuel_l));
    assert!(
        g_cor <= 1.0 && g_fuel <= 1.0,
        "with: {g_cor:+.2} % / {g_fuel:+.2} %"
    );
    assert!(
        gap(off.fc_cor_l, dp.fc_cor_l) > 1.0 && off.soc_end < on.soc_end,
        "without: {} L (SOC {}), with: {} L (SOC {}), dp {} L",
        off.fc_cor_l,
        off.soc_end,
        on.fc_cor_l,
        on.soc_end,
        dp.fc_cor_l
    );
}

/// `leg-budget` (README "pma-route", the launch boost from the leg's
/// surplus) on the summit line with start/stop `always`: without it the
/// launches boost from the battery whenever the SOC is above the plan, and
/// on the long level and climbing legs the trigger refills that from fuel
/// while cruising (FC_Cor +1.08 % above the DP); with it the boost is cut
/// where the leg's pure-electric need would use that SOC anyway, and
/// pma-route is within 1 % of the DP in FC_Cor and fuel (measured +0.74 % /
/// −0.27 %, end SOC 0.5505).
#[test]
fn leg_budget_brings_the_summit_line_with_always_within_one_percent_of_the_dp() {
    use pma_host_sim::strategies::pma_route::DEFAULT_CONFIG;
    const { assert!(DEFAULT_CONFIG.leg_budget) };
    let (dp, on, off) = dp_and_route_with_and_without(
        "allgaeu-immenstadt-lindau",
        StartStop::Always,
        DEFAULT_CONFIG,
        pma_core::route::RouteConfig {
            leg_budget: false,
            ..DEFAULT_CONFIG
        },
    );
    let (g_cor, g_fuel) = (gap(on.fc_cor_l, dp.fc_cor_l), gap(on.fuel_l, dp.fuel_l));
    assert!(
        g_cor <= 1.0 && g_fuel <= 1.0,
        "with: {g_cor:+.2} % / {g_fuel:+.2} %"
    );
    assert!(
        gap(off.fc_cor_l, dp.fc_cor_l) > 1.0 && off.fc_cor_l > on.fc_cor_l,
        "without: {} L, with: {} L, dp {} L",
        off.fc_cor_l,
        on.fc_cor_l,
        dp.fc_cor_l
    );
}
