//! `pma-route` against the DP on a short embedded line (alsternordbahn,
//! 15 km, 13 stops, start/stop off): charge-sustaining, below the
//! publication's PMA, and its gaps to the DP where they were measured
//! (README "pma-route": +0.22 % in FC_Cor and +0.76 % in fuel with the
//! default departures `no-launch-boost,boost-above-plan=0,
//! no-halt-charging,charge-in-acceleration,charge-at-full-load` against
//! `compare`'s DP settings, used here too; +2.27 % and +1.65 % with the
//! earlier default `charge-in-acceleration,no-halt-charging`), within ±0.3
//! points.

use pma_host_sim::baselines::dp::DpOptions;
use pma_host_sim::baselines::run::{self, DpSettings};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategy::{StartStop, StrategySpec};

#[test]
fn pma_route_is_charge_sustaining_and_its_gap_to_dp_is_as_measured() {
    let sc = Scenario::load(&ScenarioSpec {
        track: "alsternordbahn".into(),
        ..ScenarioSpec::default()
    })
    .expect("alsternordbahn");
    let params = sc.calibration.params;
    let settings = DpSettings {
        options: DpOptions {
            progress: false,
            ..DpSettings::default().options
        },
        ..DpSettings::default()
    };
    let plan = run::plan_dp(&sc, &params, &settings).expect("DP");
    let pma = plan.pma_run.summary.clone();
    let mut st = run::dp_strategy(&plan, &params).expect("dp strategy");
    let dp = sim::run(&sc, &mut st, None).expect("dp replay").summary;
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
