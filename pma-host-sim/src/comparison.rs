//! `compare`'s journeys: every strategy (the PMA and the baselines) on one
//! track and train, with the same timetable, the DP's profile recorded by
//! the PMA run and the ECMS factor tuned to end at the start SOC.

use crate::baselines::compare::Comparison;
use crate::baselines::run::{aecms_strategy, dp_strategy, plan_dp, tune_ecms, DpSettings};
use crate::report::series::Sample;
use crate::sim::{self, RunOutput, Scenario};
use crate::strategy::{StartStop, StrategySpec};
use anyhow::Result;
use pma_core::params::Topology;

/// A run's time series with its strategy name.
pub type NamedSeries = (String, Vec<Sample>);

/// Every strategy of `compare` on one scenario, in the table's order:
/// conventional, rule, pma, pma-route, ecms, aecms, dp, the strategies that have a
/// start/stop variant (pma, pma-route, ecms, aecms, dp: their candidate splits at halt
/// and, with `always`, in pure electric) with `start_stop`. Returns the
/// comparison and each run's time series.
///
/// # Errors
/// Any failing run, tuning or DP.
pub fn compare(
    sc: &Scenario,
    settings: &DpSettings,
    start_stop: StartStop,
    show_progress: bool,
) -> Result<(Comparison, Vec<NamedSeries>)> {
    compare_in(sc, settings, start_stop, None, show_progress)
}

/// [`compare`] with the power units operated as `topology` (pma,
/// pma-route, ecms, aecms and dp; conventional and rule run as the vehicle
/// is); `None`: the vehicle's own topology.
///
/// # Errors
/// Any failing run, tuning or DP; a topology the vehicle cannot run (see
/// [`crate::calibration::check_fits`]) or the baselines refuse.
pub fn compare_in(
    sc: &Scenario,
    settings: &DpSettings,
    start_stop: StartStop,
    topology: Option<Topology>,
    show_progress: bool,
) -> Result<(Comparison, Vec<NamedSeries>)> {
    let params = {
        let mut p = *sc.calibration.params.params();
        p.start_stop = start_stop;
        if let Some(t) = topology {
            p.topology = t;
            crate::calibration::check_fits(&p, &sc.train, sc.dt_s, "compare --topology")?;
        }
        crate::calibration::validate(&p, "controller parameters")?
    };
    let bar = |label: &str| {
        show_progress.then(|| {
            sim::progress_bar(
                crate::plant_glue::scheduled_duration_s(&sc.timetable),
                label,
            )
        })
    };
    let mut outs: Vec<RunOutput> = Vec::new();
    for spec in [StrategySpec::Conventional, StrategySpec::Rule] {
        let mut st = crate::strategies::build(&spec, sc, None)?;
        let b = bar(spec.name());
        outs.push(sim::run(sc, &mut st, b.as_ref())?);
    }
    // The pma run also records the DP's profile.
    let plan = plan_dp(sc, &params, settings)?;
    if params.topology == Topology::Individual {
        // the DP's profile is the synchronous PMA's: pma runs as asked
        let mut st = crate::strategies::build(&StrategySpec::Pma(start_stop), sc, Some(&params))?;
        let b = bar("pma");
        outs.push(sim::run(sc, &mut st, b.as_ref())?);
    } else {
        outs.push(plan.pma_run.clone());
    }
    let route_params = topology.map(|_| params);
    let mut st = crate::strategies::build(
        &StrategySpec::PmaRoute(start_stop),
        sc,
        route_params.as_ref(),
    )?;
    let b = bar("pma-route");
    outs.push(sim::run(sc, &mut st, b.as_ref())?);
    let tuning = tune_ecms(sc, &params)?;
    let ecms_factor = tuning.best.s;
    let ecms_tried = tuning.tried.clone();
    outs.push(tuning.best.result);
    let mut st = aecms_strategy(&params);
    let b = bar("aecms");
    outs.push(sim::run(sc, &mut st, b.as_ref())?);
    let mut st = dp_strategy(&plan, &params)?;
    let b = bar("dp");
    outs.push(sim::run(sc, &mut st, b.as_ref())?);
    let series = outs
        .iter()
        .map(|o| (o.summary.strategy.clone(), o.series.clone()))
        .collect();
    let cmp = Comparison::new(
        outs.into_iter().map(|o| o.summary).collect(),
        Some(ecms_factor),
        ecms_tried,
        Some(plan.report),
    );
    Ok((cmp, series))
}
