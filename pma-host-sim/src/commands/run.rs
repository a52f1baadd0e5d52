//! `pma-host-sim run`: one strategy on one track and train, with or without
//! injected faults, as a [`RunRequest`] (the run `pma.run` makes of the same
//! arguments).

use crate::case_study::run_label;
use crate::cli::RunArgs;
use crate::controller::Hooked;
use crate::report::output::{is_stdout, write_output};
use crate::report::summary::Summary;
use crate::report::trace::TraceWriter;
use crate::report::{plots, series};
use crate::request::{ConfigSource, Prepared, RunRequest, RunResult, RunSummary};
use crate::sim;
use crate::strategies::pma::PmaStrategy;
use crate::strategy::{StartStop, StrategySpec};
use anyhow::{bail, Context, Result};
use indicatif::ProgressBar;
use std::fmt::Write as _;
use std::path::Path;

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

/// The run these arguments name (the same [`RunRequest`] as `pma.run`'s).
pub fn request(a: &RunArgs) -> RunRequest {
    let mut overrides = toml::Table::new();
    if let Some(t) = a.topology {
        overrides.insert("topology".into(), toml::Value::String(t.as_str().into()));
    }
    RunRequest {
        overrides,
        strategy: a.strategy.as_str().to_string(),
        start_stop: a.start_stop.map(StartStop::from),
        scenario: a.scenario.spec(),
        config: a.config.clone().map(ConfigSource::File),
        faults: a.faults.clone(),
        sample_period_s: a.sample_period,
        ..RunRequest::new(a.strategy.as_str())
    }
}

/// `pma-host-sim run` (with `--fault`: the fault figures in the terminal
/// lines and the JSON).
///
/// # Errors
/// Bad input, a fault that does not fit the train, a failed run, or outputs
/// that cannot be written.
pub fn run(a: &RunArgs) -> Result<()> {
    let req = request(a);
    let prepared = req.prepare()?;
    let bar = sim::progress_bar(
        crate::plant_glue::scheduled_duration_s(&prepared.scenario.timetable),
        prepared.spec.name(),
    );
    let out = match &a.trace {
        None => req.execute_prepared(prepared, Some(&bar))?,
        Some(path) => {
            if !a.faults.is_empty() {
                bail!("--trace records a fault-free run; leave out --fault");
            }
            traced(&prepared, path, &bar)?
        }
    };
    let s = out.summary.summary();
    let mut text = describe(s);
    if let RunSummary::Faults(f) = &out.summary {
        let _ = writeln!(
            text,
            "faults {}: delay {:+.0} s against the timetable; flags raised: {}",
            f.faults.join(" "),
            f.delay_s,
            if f.fault_flags_raised.is_empty() {
                "none".to_string()
            } else {
                f.fault_flags_raised.join(", ")
            }
        );
    }
    if is_stdout(a.json.as_deref()) {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let label = run_label(s);
        if matches!(out.summary, RunSummary::Faults(_)) {
            let label = format!("{label}-faults");
            series::write_csv(&dir.join(format!("{label}.csv")), &out.series)?;
            eprintln!("wrote {label}.csv to {}", dir.display());
        } else {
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
    }
    if let Some(path) = &a.json {
        write_output(path, &out.summary.to_json_pretty()?)?;
    }
    Ok(())
}

/// The fault-free PMA run with every step's controller outputs written to
/// `path` (the `--trace` format of [`crate::report::trace`]).
///
/// # Errors
/// A strategy other than `pma`, parameters that do not validate, a failed
/// run, or a trace that cannot be written.
fn traced(p: &Prepared, path: &Path, bar: &ProgressBar) -> Result<RunResult> {
    let StrategySpec::Pma(ss) = &p.spec else {
        bail!(
            "--trace records the PMA controller's outputs: it needs --strategy pma, not `{}`",
            p.spec.name()
        );
    };
    let base = p.params.as_ref().unwrap_or(&p.scenario.calibration.params);
    let valid = crate::strategies::pma_params(base, *ss)?;
    let mut trace = TraceWriter::create(path)?;
    let controller = Hooked {
        inner: pma_core::Pma::<64>::new(valid),
        hook: |_: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| trace.record(o),
    };
    let mut strategy = PmaStrategy::new(controller, &valid);
    let out = sim::run(&p.scenario, &mut strategy, Some(bar))?;
    let steps = trace.finish()?;
    eprintln!(
        "wrote {steps} steps of controller outputs to {}",
        path.display()
    );
    Ok(RunResult {
        summary: RunSummary::Plain(out.summary),
        series: out.series,
    })
}
