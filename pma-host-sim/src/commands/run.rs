//! `pma-host-sim run`: one strategy on one track and train, with or without
//! injected faults.

use crate::case_study::run_label;
use crate::cli::RunArgs;
use crate::controller::Hooked;
use crate::report::output::{is_stdout, write_output};
use crate::report::summary::Summary;
use crate::report::trace::TraceWriter;
use crate::report::{plots, series};
use crate::sim::{self, Scenario};
use crate::strategies::pma::PmaStrategy;
use crate::strategy::{StartStop, StrategySpec};
use crate::{calibration, fault_injection, strategies};
use anyhow::{bail, Context, Result};
use pma_core::params::ValidParams;
use std::fmt::Write as _;

/// A few lines for the terminal.
pub fn describe(s: &Summary) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "{} (start/stop {}) on `{}` with `{}`: {:.1} km in {:.0} s (scheduled {:.0} s)",
        s.strategy,
        s.start_stop,
        s.track,
        s.vehicle,
        s.distance_m / 1000.0,
        s.duration_s,
        s.scheduled_duration_s
    );
    let _ = writeln!(
        t,
        "fuel {:.3} L, FC_Cor {:.3} L ({:.3} L/km); SOC {:.2} % → {:.2} % (min {:.2}, max {:.2}, target {:.1}); max |SOC − target| at halts {:.2} %",
        s.fuel_l,
        s.fc_cor_l,
        s.fc_cor_l / (s.distance_m / 1000.0).max(1e-9),
        s.soc_start * 100.0,
        s.soc_end * 100.0,
        s.soc_min * 100.0,
        s.soc_max * 100.0,
        s.soc_target * 100.0,
        s.max_soc_dev_at_halts * 100.0
    );
    let shares: Vec<String> = s
        .mode_share
        .iter()
        .filter(|(_, v)| **v > 0.0)
        .map(|(k, v)| format!("{k} {:.1} %", v * 100.0))
        .collect();
    let _ = writeln!(t, "modes in acceleration + cruising: {}", shares.join(", "));
    let _ = writeln!(
        t,
        "energy balance error {:.2e}; constraint violations {}; speed-limit violations {}; {} steps in {:.2} s ({:.0}× real time)",
        s.energy_balance_rel_error,
        s.constraint_violations,
        s.speed_limit_violations,
        s.steps,
        s.wall_s,
        s.real_time_factor()
    );
    t
}

/// The scenario of `run`'s arguments, with its CSV sampling period.
///
/// # Errors
/// As [`Scenario::load`], or a sampling period that is not > 0.
pub fn load_scenario(a: &RunArgs) -> Result<Scenario> {
    if !(a.sample_period.is_finite() && a.sample_period > 0.0) {
        anyhow::bail!(
            "--sample-period {}: the sampling period must be > 0 s",
            a.sample_period
        );
    }
    let mut scenario = Scenario::load(&a.scenario.spec())?;
    scenario.sample_period_s = a.sample_period;
    Ok(scenario)
}

/// `pma-host-sim run`.
///
/// # Errors
/// Bad input, a failed run, or outputs that cannot be written.
pub fn run(a: &RunArgs) -> Result<()> {
    let spec = StrategySpec::new(
        a.strategy,
        a.start_stop.map_or(StartStop::Off, StartStop::from),
    )?;
    let scenario = load_scenario(a)?;
    for f in &a.faults {
        f.check(&scenario.train)?;
    }
    let (spec, params) = configure(a, &scenario, spec)?;
    if !a.faults.is_empty() {
        if a.trace.is_some() {
            bail!("--trace records a fault-free run; leave out --fault");
        }
        return run_with_faults(a, &scenario, &spec, params.as_ref());
    }
    let bar = sim::progress_bar(
        crate::plant_glue::scheduled_duration_s(&scenario.timetable),
        spec.name(),
    );
    let out = match (&a.trace, &spec) {
        (None, _) => {
            let mut strategy = strategies::build(&spec, &scenario, params.as_ref())?;
            sim::run(&scenario, &mut strategy, Some(&bar))?
        }
        (Some(path), StrategySpec::Pma(ss)) => {
            let base = params.as_ref().unwrap_or(&scenario.calibration.params);
            let valid = strategies::pma_params(base, *ss)?;
            let mut trace = TraceWriter::create(path)?;
            let controller = Hooked {
                inner: pma_core::Pma::<64>::new(valid),
                hook: |_: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| {
                    trace.record(o)
                },
            };
            let mut strategy = PmaStrategy::new(controller, &valid);
            let out = sim::run(&scenario, &mut strategy, Some(&bar))?;
            let steps = trace.finish()?;
            eprintln!(
                "wrote {steps} steps of controller outputs to {}",
                path.display()
            );
            out
        }
        (Some(_), other) => bail!(
            "--trace records the PMA controller's outputs: it needs --strategy pma, not `{}`",
            other.name()
        ),
    };
    if is_stdout(a.json.as_deref()) {
        eprint!("{}", describe(&out.summary));
    } else {
        print!("{}", describe(&out.summary));
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let label = run_label(&out.summary);
        series::write_csv(&dir.join(format!("{label}.csv")), &out.series)?;
        plots::fig9(
            &dir.join(format!("{label}-speed.svg")),
            &[(label.as_str(), &out.series)],
        )?;
        plots::fig10(&dir.join(format!("{label}-soc.svg")), &out.series)?;
        eprintln!(
            "wrote {label}.csv, {label}-speed.svg, {label}-soc.svg to {}",
            dir.display()
        );
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&out.summary).context("cannot encode JSON")?;
        write_output(path, &text)?;
    }
    Ok(())
}

/// The controller parameters of `--config` (over the calibration of the
/// vehicle run, checked against its train) and the strategy they run: without
/// `--start-stop`, the file's start/stop variant applies.
///
/// # Errors
/// A bad parameter file, or parameters that do not fit the train.
fn configure(
    a: &RunArgs,
    scenario: &Scenario,
    mut spec: StrategySpec,
) -> Result<(StrategySpec, Option<ValidParams>)> {
    let Some(path) = &a.config else {
        return Ok((spec, None));
    };
    let p = calibration::load_params_over(path, scenario.calibration.params.params())?;
    calibration::check_fits(
        &p,
        &scenario.train,
        scenario.dt_s,
        &path.display().to_string(),
    )?;
    if let (StrategySpec::Pma(ss) | StrategySpec::Baseline(_, ss), None) = (&mut spec, a.start_stop)
    {
        *ss = p.start_stop;
    }
    Ok((spec, Some(p)))
}

/// `pma-host-sim run --fault ...`: as `run`, with the faults, and the
/// fault figures in the terminal lines and the JSON.
///
/// # Errors
/// A failed run, or outputs that cannot be written.
fn run_with_faults(
    a: &RunArgs,
    scenario: &Scenario,
    spec: &StrategySpec,
    params: Option<&ValidParams>,
) -> Result<()> {
    let strategy = strategies::build(spec, scenario, params)?;
    let bar = sim::progress_bar(
        crate::plant_glue::scheduled_duration_s(&scenario.timetable),
        spec.name(),
    );
    let out = fault_injection::run(scenario, strategy, &a.faults, Some(&bar))?;
    let s = &out.summary;
    let mut text = describe(&s.summary);
    let _ = writeln!(
        text,
        "faults {}: delay {:+.0} s against the timetable; flags raised: {}",
        s.faults.join(" "),
        s.delay_s,
        if s.fault_flags_raised.is_empty() {
            "none".to_string()
        } else {
            s.fault_flags_raised.join(", ")
        }
    );
    if is_stdout(a.json.as_deref()) {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let label = format!("{}-faults", run_label(&s.summary));
        series::write_csv(&dir.join(format!("{label}.csv")), &out.run.series)?;
        eprintln!("wrote {label}.csv to {}", dir.display());
    }
    if let Some(path) = &a.json {
        let json = serde_json::to_string_pretty(s).context("cannot encode JSON")?;
        write_output(path, &json)?;
    }
    Ok(())
}
