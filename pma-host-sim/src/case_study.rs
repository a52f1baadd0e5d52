//! The publication's case study (§5): conventional, hybrid, hybrid with
//! start/stop at halt, hybrid with start/stop also while cruising, on one
//! track and train, with a table beside the publication's figures.

use crate::report::plots::{self, Bar};
use crate::report::series::{self, Sample};
use crate::report::summary::{publication as publ, CaseStudySummary, Summary};
use crate::sim::{self, RunOutput, Scenario};
use crate::strategies;
use crate::strategy::{start_stop_name, StartStop, StrategySpec};
use anyhow::{Context, Result};
use indicatif::MultiProgress;
use pma_core::signals::Mode;
use std::fmt::Write as _;
use std::path::Path;

/// The four runs of the case study, in the order of [`CaseStudySummary::runs`].
pub const RUNS: [StrategySpec; 4] = [
    StrategySpec::Conventional,
    StrategySpec::Pma(StartStop::Off),
    StrategySpec::Pma(StartStop::Halt),
    StrategySpec::Pma(StartStop::Always),
];

/// File stem of a run's outputs: `conventional`, `pma-off`, `pma-halt`, ...
pub fn run_label(s: &Summary) -> String {
    if s.strategy == "pma" {
        format!("pma-{}", s.start_stop)
    } else {
        s.strategy.clone()
    }
}

/// The case study's results: summary plus each run's time series.
#[derive(Clone, Debug)]
pub struct CaseStudy {
    /// The JSON of DESIGN §7.
    pub summary: CaseStudySummary,
    /// The four runs (same order as `summary.runs`).
    pub runs: Vec<RunOutput>,
}

/// The conventional reference vehicle of the case study by default: the same
/// vehicle with engines only and engine-driven auxiliary generators.
pub const DEFAULT_CONVENTIONAL_VEHICLE: &str = "vt642-diesel";

/// The conventional reference's scenario for a hybrid `scenario`: the same
/// track and period with the train `vehicle` (a name or a file). The
/// timetable of both is the conventional train's (DESIGN §6: one timetable
/// for every strategy, from the conventional technical minimum), so this
/// replaces `scenario`'s timetable too.
///
/// # Errors
/// The vehicle cannot be loaded or calibrated.
pub fn conventional_scenario(scenario: &mut Scenario, vehicle: &str) -> Result<Scenario> {
    let train = crate::scenario::load_vehicle(vehicle)?;
    let mut conv = scenario.with_train(&crate::scenario::display_name(vehicle), train)?;
    conv.timetable = crate::plant_glue::timetable(&conv.track, &conv.train)?;
    scenario.timetable = conv.timetable.clone();
    Ok(conv)
}

/// Runs the four runs of the case study, in parallel (each run is
/// deterministic and independent, so the results do not depend on
/// scheduling): the conventional strategy on `conventional`, the PMA variants
/// on `scenario` (same track and timetable).
///
/// # Errors
/// A run fails (see [`sim::run`]).
pub fn run(scenario: &Scenario, conventional: &Scenario, show_progress: bool) -> Result<CaseStudy> {
    let multi = MultiProgress::new();
    let results: Vec<Result<RunOutput>> = std::thread::scope(|s| {
        let handles: Vec<_> = RUNS
            .iter()
            .map(|spec| {
                let bar = if show_progress {
                    let label = match spec {
                        StrategySpec::Pma(ss) => {
                            format!("pma, start/stop {}", start_stop_name(*ss))
                        }
                        other => other.name().to_string(),
                    };
                    Some(multi.add(sim::progress_bar(
                        crate::plant_glue::scheduled_duration_s(&scenario.timetable),
                        &label,
                    )))
                } else {
                    None
                };
                let sc = if *spec == StrategySpec::Conventional {
                    conventional
                } else {
                    scenario
                };
                s.spawn(move || -> Result<RunOutput> {
                    let mut strategy = strategies::build(spec, sc, None)?;
                    sim::run(sc, &mut strategy, bar.as_ref())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a case-study run panicked")))
            })
            .collect()
    });
    let mut runs = Vec::with_capacity(4);
    for r in results {
        runs.push(r?);
    }
    let s: Vec<Summary> = runs.iter().map(|r| r.summary.clone()).collect();
    let summary = CaseStudySummary::new(s[0].clone(), s[1].clone(), s[2].clone(), s[3].clone());
    Ok(CaseStudy { summary, runs })
}

/// A row of the comparison table: label, (ours, decimals), unit, and the
/// publication's figure with its decimals where it states one.
type TableRow<'a> = (&'a str, (f64, usize), &'a str, Option<(f64, usize)>);

/// The comparison table (our figures beside the publication's).
pub fn table(cs: &CaseStudySummary) -> String {
    let r = &cs.runs;
    let (conv, hyb, ssh, ssa) = (&r[0], &r[1], &r[2], &r[3]);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "Case study on `{}` ({:.1} km, {:.0} s scheduled), hybrid `{}`, conventional `{}`, Ts = {} ms",
        hyb.track,
        hyb.distance_m / 1000.0,
        hyb.scheduled_duration_s,
        hyb.vehicle,
        conv.vehicle,
        hyb.dt_s * 1000.0
    );
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "{:<44} {:>18} {:>18}",
        "", "this simulation", "publication"
    );
    let rows: [TableRow<'_>; 11] = [
        (
            "conventional (pure ICE): fuel",
            (conv.fc_cor_l, 2),
            "L",
            Some((publ::CONVENTIONAL_L, 1)),
        ),
        (
            "hybrid PMA: FC_Cor",
            (hyb.fc_cor_l, 2),
            "L",
            Some((publ::HYBRID_L, 1)),
        ),
        (
            "  reduction vs conventional",
            (-cs.reduction_hybrid_pct, 2),
            "%",
            Some((-publ::REDUCTION_HYBRID_PCT, 1)),
        ),
        (
            "hybrid + start/stop at halt: FC_Cor",
            (ssh.fc_cor_l, 2),
            "L",
            Some((publ::START_STOP_HALT_L, 1)),
        ),
        (
            "  further reduction, points of conventional",
            (-cs.reduction_start_stop_halt_pct, 2),
            "%",
            Some((-publ::REDUCTION_START_STOP_HALT_PCT, 1)),
        ),
        (
            "  (relative to the hybrid)",
            (-cs.reduction_start_stop_halt_vs_hybrid_pct, 2),
            "%",
            None,
        ),
        (
            "hybrid + start/stop also cruising: FC_Cor",
            (ssa.fc_cor_l, 2),
            "L",
            None,
        ),
        (
            "  further reduction, points of conventional",
            (-cs.reduction_start_stop_cruise_pct, 2),
            "%",
            Some((-publ::REDUCTION_START_STOP_CRUISE_PCT, 1)),
        ),
        (
            "  (relative to start/stop at halt)",
            (-cs.reduction_start_stop_cruise_vs_halt_pct, 2),
            "%",
            None,
        ),
        (
            "max |SOC − target| at halts (hybrid)",
            (hyb.max_soc_dev_at_halts * 100.0, 2),
            "%",
            Some((publ::MAX_SOC_DEV_AT_HALTS_PCT, 2)),
        ),
        (
            "pure electric, share of acc. + cruising",
            (hyb.pure_electric_share() * 100.0, 1),
            "%",
            Some((publ::PURE_ELECTRIC_SHARE_PCT, 1)),
        ),
    ];
    for (label, (ours, digits), unit, publication) in rows {
        let _ = write!(t, "{label:<44} {ours:>16.digits$} {unit} ");
        let _ = match publication {
            Some((value, d)) => writeln!(t, "{value:>16.d$} {unit}"),
            None => writeln!(t, "{:>18}", "-"),
        };
    }
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "{:<14} {:>8} {:>8} {:>7} {:>7} {:>7} {:>9} {:>6} {:>6} {:>9} {:>8}",
        "run",
        "fuel L",
        "FC_Cor L",
        "SOC0 %",
        "SOCend",
        "L/km",
        "E-bal",
        "c.v.",
        "s.l.v.",
        "steps",
        "×RT"
    );
    for s in r {
        let _ = writeln!(
            t,
            "{:<14} {:>8.2} {:>8.2} {:>7.2} {:>7.2} {:>7.3} {:>9.2e} {:>6} {:>6} {:>9} {:>8.0}",
            run_label(s),
            s.fuel_l,
            s.fc_cor_l,
            s.soc_start * 100.0,
            s.soc_end * 100.0,
            s.fuel_l / (s.distance_m / 1000.0).max(1e-9),
            s.energy_balance_rel_error,
            s.constraint_violations,
            s.speed_limit_violations,
            s.steps,
            s.real_time_factor()
        );
    }
    let _ = writeln!(
        t,
        "(E-bal: energy-balance residual / fuel energy; c.v./s.l.v.: constraint / speed-limit violations; ×RT: simulated / wall time)"
    );
    t
}

/// Mode-share bars (percent) of a run, Table 3 modes that occur in traction.
pub fn mode_bars(s: &Summary) -> Vec<Bar> {
    [
        Mode::PureIce,
        Mode::Combined,
        Mode::PureElectric,
        Mode::Charge,
        Mode::Safe,
    ]
    .iter()
    .map(|m| Bar {
        label: m.name().to_string(),
        value: 100.0 * s.mode_share.get(m.name()).copied().unwrap_or(0.0),
        alternate: false,
    })
    .collect()
}

/// Writes each run's CSV and Figs. 9–11 into `dir`.
///
/// # Errors
/// The directory or a file cannot be written.
pub fn write_outputs(dir: &Path, cs: &CaseStudy) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for r in &cs.runs {
        series::write_csv(
            &dir.join(format!("{}.csv", run_label(&r.summary))),
            &r.series,
        )?;
    }
    let conv: &[Sample] = &cs.runs[0].series;
    let hyb: &[Sample] = &cs.runs[1].series;
    plots::fig9(
        &dir.join("fig9.svg"),
        &[("conventional", conv), ("hybrid", hyb)],
    )?;
    plots::fig10(&dir.join("fig10.svg"), hyb)?;
    let s = &cs.summary;
    let bar = |label: &str, value: f64, alternate: bool| Bar {
        label: label.to_string(),
        value,
        alternate,
    };
    let reductions = vec![
        bar("hybrid", s.reduction_hybrid_pct, false),
        bar("hybrid [paper]", publ::REDUCTION_HYBRID_PCT, true),
        bar("s/s halt", s.reduction_start_stop_halt_pct, false),
        bar(
            "s/s halt [paper]",
            publ::REDUCTION_START_STOP_HALT_PCT,
            true,
        ),
        bar("s/s cruise", s.reduction_start_stop_cruise_pct, false),
        bar(
            "s/s cruise [paper]",
            publ::REDUCTION_START_STOP_CRUISE_PCT,
            true,
        ),
    ];
    plots::fig11(&dir.join("fig11.svg"), &mode_bars(&s.runs[1]), &reductions)?;
    Ok(())
}
