//! The baselines on the default journey (Staudenbahn round trip, VT642
//! hybrid): dp is the lowest corrected fuel of all strategies, refining its
//! SOC grid does not raise its corrected fuel by more than the stated
//! discretisation error, and the baselines keep the limits and close the
//! energy balance.
//!
//! Heavy: the whole comparison (about 20 journeys and two DP solutions) runs
//! once per test binary (`OnceLock`), on a coarse-but-valid SOC grid.

use pma_host_sim::baselines::compare::Comparison;
use pma_host_sim::baselines::dp::DpOptions;
use pma_host_sim::baselines::run::{self, DpSettings};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategy::StartStop;
use std::sync::OnceLock;

/// SOC grid of the tests: 0.2 % SOC spacing over 0.30–0.80.
const COARSE_POINTS: usize = 251;
/// The refined grid: 0.1 % spacing (the default).
const FINE_POINTS: usize = 501;

fn settings(points: usize) -> DpSettings {
    DpSettings {
        stage_s: 1.0,
        soc_points: points,
        options: DpOptions {
            threads: 2,
            progress: false,
            infeasible_cost: Some(run::DP_INFEASIBLE_COST_KG),
        },
        end_band_soc: 0.0,
    }
}

fn scenario() -> &'static Scenario {
    static SC: OnceLock<Scenario> = OnceLock::new();
    SC.get_or_init(|| Scenario::load(&ScenarioSpec::default()).expect("default scenario"))
}

fn comparison() -> &'static Comparison {
    static CMP: OnceLock<Comparison> = OnceLock::new();
    CMP.get_or_init(|| {
        pma_host_sim::compare(scenario(), &settings(COARSE_POINTS), StartStop::Off, false)
            .expect("compare on the default journey")
            .0
    })
}

/// dp's corrected fuel and its DP report on the fine grid.
fn fine_dp() -> &'static (f64, f64) {
    static FINE: OnceLock<(f64, f64)> = OnceLock::new();
    FINE.get_or_init(|| {
        let sc = scenario();
        let params = sc.calibration.params;
        let plan = run::plan_dp(sc, &params, &settings(FINE_POINTS)).expect("fine DP");
        let mut st = run::dp_strategy(&plan, &params).expect("dp strategy");
        let out = sim::run(sc, &mut st, None).expect("dp replay");
        (out.summary.fc_cor_l, plan.report.predicted_cost_kg)
    })
}

/// dp is the optimum of its quasi-static model, replayed through the plant
/// as a feedback policy: its corrected fuel is strictly the lowest of all
/// strategies (no tolerance: a causal strategy beating it is a bug), and the
/// replay realises what the DP planned: the plant's corrected fuel of the
/// replay is within 1 % of the forward pass's fuel plus the FC_Cor
/// correction of its end SOC (a harness that does not carry out the DP's
/// splits, as one that kept the PMA's split whenever the demand exceeded the
/// limits at a launch, fails here by 1.6 %).
#[test]
fn dp_has_the_lowest_corrected_fuel() {
    let c = comparison();
    let names: Vec<&str> = c.rows.iter().map(|r| r.strategy.as_str()).collect();
    assert_eq!(
        names,
        [
            "conventional",
            "rule",
            "pma",
            "pma-route",
            "ecms",
            "aecms",
            "dp"
        ]
    );
    let dp = c.row("dp").unwrap();
    for r in c.rows.iter().filter(|r| r.strategy != "dp") {
        assert!(
            r.fc_cor_l > dp.fc_cor_l,
            "{} has fc_cor {:.4} L, not above dp's {:.4} L:\n{}",
            r.strategy,
            r.fc_cor_l,
            dp.fc_cor_l,
            c.table()
        );
    }
    let d = c.dp.as_ref().unwrap();
    let s = c.runs.iter().find(|s| s.strategy == "dp").unwrap();
    let planned_kg =
        d.predicted_fuel_kg + d.lambda_kg_per_soc * (s.soc_start - d.predicted_soc_end);
    let replay_kg = s.fc_cor_l * (s.fuel_kg / s.fuel_l);
    assert!(
        (replay_kg - planned_kg).abs() < 0.01 * planned_kg,
        "dp replay FC_Cor {replay_kg:.3} kg vs planned {planned_kg:.3} kg"
    );
    // dp ends at its start SOC (steep end penalty, up to the grid spacing
    // and the replay's deviation): within 0.5 percentage points.
    assert!(
        (s.soc_end - s.soc_start).abs() < 0.005,
        "dp end SOC {} vs {}",
        s.soc_end,
        s.soc_start
    );
    eprintln!("{}", c.table());
}

/// The PMA's gap to dp in FC_Cor as the README reports it: measured
/// +2.45 % (`compare`, 501 SOC points) on the default journey; here on the
/// coarse grid, asserted within ±0.5 points so that a regression fails.
/// (The target, ≤ 2 %, is not reached: see the README's analysis.)
#[test]
fn pma_gap_to_dp_is_the_reported_one() {
    let c = comparison();
    let dp = c.row("dp").unwrap().fc_cor_l;
    let gap = |name: &str| 100.0 * (c.row(name).unwrap().fc_cor_l - dp) / dp;
    let (pma, aecms) = (gap("pma"), gap("aecms"));
    eprintln!("gap to dp: pma {pma:+.2} %, aecms {aecms:+.2} %");
    assert!((pma - 2.45).abs() < 0.5, "pma gap {pma:.2} %");
}

#[test]
fn ecms_is_charge_sustaining_and_aecms_tracks_the_target() {
    let c = comparison();
    let e = c.runs.iter().find(|s| s.strategy == "ecms").unwrap();
    // The tuning stops at 0.1 points or after its journeys: at most 0.5 points.
    assert!(
        (e.soc_end - e.soc_start).abs() < 0.005,
        "ecms {} vs {}",
        e.soc_end,
        e.soc_start
    );
    let factor = c.ecms_factor.unwrap();
    assert!(factor > 0.5 && factor < 10.0, "{factor}");
    let a = c.runs.iter().find(|s| s.strategy == "aecms").unwrap();
    assert!(
        (a.soc_end - a.soc_target).abs() < 0.03,
        "aecms end SOC {}",
        a.soc_end
    );
}

#[test]
fn baselines_keep_limits_and_close_the_energy_balance() {
    // The baselines of this crate; the others have their own tests.
    for s in comparison()
        .runs
        .iter()
        .filter(|s| ["ecms", "aecms", "dp"].contains(&s.strategy.as_str()))
    {
        assert_eq!(s.constraint_violations, 0, "{}", s.strategy);
        assert_eq!(s.speed_limit_violations, 0, "{}", s.strategy);
        assert!(
            s.energy_balance_rel_error < 0.005,
            "{}: {}",
            s.strategy,
            s.energy_balance_rel_error
        );
        assert!(
            s.soc_min >= 0.3 - 1e-3 && s.soc_max <= 0.8 + 1e-3,
            "{}",
            s.strategy
        );
    }
}

/// Discretisation error of the DP (stated): the a-posteriori interpolation
/// error |J_0(SOC_0) − cost of the forward pass| on the coarse grid plus the
/// replay noise, bounded here by 0.5 % of dp's corrected fuel. Refining the
/// grid from 0.2 % to 0.1 % SOC spacing must not raise dp's corrected fuel
/// by more than that.
#[test]
fn refining_the_soc_grid_does_not_raise_dp_fuel() {
    let c = comparison();
    let coarse = c.row("dp").unwrap().fc_cor_l;
    let d = c.dp.as_ref().unwrap();
    let interp_err_kg = (d.value_kg - d.predicted_cost_kg).abs();
    let (fine, _) = *fine_dp();
    let tol = 0.005 * coarse;
    eprintln!(
        "dp fc_cor: {COARSE_POINTS} points {coarse:.4} L, {FINE_POINTS} points {fine:.4} L; \
         coarse-grid interpolation error |J_0 - forward cost| = {interp_err_kg:.4} kg"
    );
    assert!(
        fine <= coarse + tol,
        "fine grid dp {fine:.4} L > coarse {coarse:.4} L + {tol:.4} L (interpolation error {interp_err_kg:.4} kg)"
    );
}

/// Start/stop is honoured: the dp of `run --strategy dp --start-stop halt`
/// plans on the halt start/stop option (its profile run is the PMA with the
/// same option), reports it, switches the engines off at halts, and is below
/// that PMA run.
#[test]
fn dp_honours_start_stop_at_halts() {
    let sc = scenario();
    let mut p = *sc.calibration.params.params();
    p.start_stop = StartStop::Halt;
    let params = p.validate().expect("halt params");
    let plan = run::plan_dp(sc, &params, &settings(COARSE_POINTS)).expect("DP with start/stop");
    let pma = &plan.pma_run.summary;
    assert_eq!(pma.start_stop, "halt");
    let mut st = run::dp_strategy(&plan, &params).expect("dp strategy");
    let out = sim::run(sc, &mut st, None).expect("dp replay");
    let s = &out.summary;
    assert_eq!(s.start_stop, "halt");
    // Engines off at halts: two engines, ~840 s of dwells in the ~4060 s
    // journey; without start/stop the engine-on time is twice the journey
    // time, with it at least 1000 s less.
    assert!(
        s.engine_on_time_s < 2.0 * s.duration_s - 1000.0,
        "engine on {:.0} s of {:.0} s",
        s.engine_on_time_s,
        s.duration_s
    );
    assert!(
        s.fc_cor_l < pma.fc_cor_l,
        "dp {:.3} L vs pma (halt) {:.3} L",
        s.fc_cor_l,
        pma.fc_cor_l
    );
    assert_eq!(s.constraint_violations, 0);
}
