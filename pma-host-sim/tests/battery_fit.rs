//! Battery identification (publication §3.2.1) on logs the plant wrote: the
//! default journey (Staudenbahn, `vt642-hybrid`, `pma`), logged every
//! controller step, fitted from a deliberately wrong prior (discharge table
//! ×1.5, charge table ×0.6) must return the tables the plant ran with at the
//! visited nodes: within 2 % noise-free, within 5 % with seeded Gaussian noise
//! of 2 V on the voltage. And `fit-battery` on the command line: one-line
//! errors on bad logs, a `[[batteries]]` section the vehicle format reads.

use pma_host_sim::identification::{
    fit_battery, log::BatteryLog, report, BatteryFit, Direction, FitOptions, NodeStatus,
};
use pma_host_sim::report::series::Sample;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies;
use pma_host_sim::strategy::{StartStop, StrategySpec};
use pma_plant::battery::BatteryConfig;
use proptest::prelude::Rng;
use proptest::test_runner::{RngAlgorithm, TestRng};
use std::process::Command;
use std::sync::OnceLock;

/// The default journey's series, sampled every controller step, and the
/// battery 0 the plant ran with.
fn journey() -> &'static (Vec<Sample>, BatteryConfig) {
    static J: OnceLock<(Vec<Sample>, BatteryConfig)> = OnceLock::new();
    J.get_or_init(|| {
        let mut sc = Scenario::load(&ScenarioSpec::default()).expect("default scenario");
        sc.sample_period_s = sc.dt_s;
        let mut pma =
            strategies::build(&StrategySpec::Pma(StartStop::Off), &sc, None).expect("pma strategy");
        let out = sim::run(&sc, &mut pma, None).expect("journey");
        (out.series, sc.train.batteries[0].clone())
    })
}

fn log_of(series: &[Sample], voltage_noise: impl Fn(usize) -> f64) -> BatteryLog {
    let b = |s: &Sample| s.batteries[0];
    BatteryLog::from_columns(
        "journey",
        0,
        series.iter().map(|s| s.time_s).collect(),
        series
            .iter()
            .enumerate()
            .map(|(k, s)| b(s).voltage_v + voltage_noise(k))
            .collect(),
        series.iter().map(|s| b(s).current_a).collect(),
        series.iter().map(|s| b(s).soc).collect(),
    )
    .expect("the plant's log is valid")
}

fn wrong_prior(truth: &BatteryConfig) -> BatteryConfig {
    let mut p = truth.clone();
    p.cell_resistance_discharge
        .y
        .iter_mut()
        .for_each(|r| *r *= 1.5);
    p.cell_resistance_charge
        .y
        .iter_mut()
        .for_each(|r| *r *= 0.6);
    p
}

fn truth_at(truth: &BatteryConfig, d: Direction, soc: f64) -> f64 {
    let t = match d {
        Direction::Discharge => &truth.cell_resistance_discharge,
        Direction::Charge => &truth.cell_resistance_charge,
    };
    let j = t.x.iter().position(|&x| x == soc).expect("node");
    t.y[j]
}

/// Every visited node within `tol` of the plant's table; unvisited nodes keep
/// the (wrong) prior and are flagged; the journey visits at least two nodes
/// of each table, where the prior is 40 % or 50 % off.
fn check(fit: &BatteryFit, truth: &BatteryConfig, prior: &BatteryConfig, tol: f64) {
    for d in [Direction::Discharge, Direction::Charge] {
        let mut visited = 0;
        for n in fit.table(d) {
            let want = truth_at(truth, d, n.soc);
            let was = truth_at(prior, d, n.soc);
            assert_eq!(n.prior_ohm, was);
            match n.status {
                NodeStatus::Fitted => {
                    visited += 1;
                    assert!((was / want - 1.0).abs() >= 0.4);
                    let err = n.fitted_ohm / want - 1.0;
                    assert!(
                        err.abs() < tol,
                        "{} node at SOC {}: fitted {:.4} mΩ vs {:.4} mΩ ({:+.2} %)",
                        d.name(),
                        n.soc,
                        n.fitted_ohm * 1e3,
                        want * 1e3,
                        err * 100.0
                    );
                }
                NodeStatus::NotVisited => {
                    assert_eq!(n.rows, 0);
                    assert_eq!(n.fitted_ohm, was);
                    // outside the SOC range the journey covered
                    let (lo, hi) = fit.soc_model_range;
                    assert!(n.soc < lo - 0.1 || n.soc > hi + 0.1, "{}", n.soc);
                }
                NodeStatus::AtBound => panic!("{} node at SOC {} at a bound", d.name(), n.soc),
            }
        }
        assert!(visited >= 2, "{}: only {visited} nodes visited", d.name());
    }
    assert!(fit.sweeps.settled, "{:?}", fit.sweeps);
    assert!(fit.battery_config.check().is_ok());
}

#[test]
fn a_noise_free_plant_log_is_fitted_back_within_2_percent() {
    let (series, truth) = journey();
    let prior = wrong_prior(truth);
    let log = log_of(series, |_| 0.0);
    let fit = fit_battery(&log, &prior, &FitOptions::default()).expect("fit");
    eprint!("{}", report::table(&fit));
    check(&fit, truth, &prior, 0.02);
    // the wrong prior is visible in the voltage, the fitted tables are not
    assert!(fit.rms_voltage_prior_v > 1.0, "{}", fit.rms_voltage_prior_v);
    assert!(fit.rms_voltage_fit_v < 0.01, "{}", fit.rms_voltage_fit_v);
    // logged every step, the model SOC follows the plant's (eq. 16)
    assert!(fit.max_soc_deviation < 1e-4, "{}", fit.max_soc_deviation);
}

/// Standard normal numbers from a seeded ChaCha generator (proptest's
/// `TestRng`), Box–Muller: `√(−2 ln u₁) cos(2π u₂)` with `u` uniform in (0, 1).
fn gaussian(rng: &mut TestRng) -> f64 {
    let mut u = || ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let (u1, u2): (f64, f64) = (u(), u());
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[test]
fn a_plant_log_with_2_v_of_noise_is_fitted_back_within_5_percent() {
    let (series, truth) = journey();
    let prior = wrong_prior(truth);
    let mut rng = TestRng::from_seed(RngAlgorithm::ChaCha, &[18; 32]);
    let noise: Vec<f64> = (0..series.len())
        .map(|_| 2.0 * gaussian(&mut rng))
        .collect();
    let sd = (noise.iter().map(|n| n * n).sum::<f64>() / noise.len() as f64).sqrt();
    assert!((sd - 2.0).abs() < 0.02, "noise sd {sd}");
    let log = log_of(series, |k| noise[k]);
    let fit = fit_battery(&log, &prior, &FitOptions::default()).expect("fit");
    eprint!("{}", report::table(&fit));
    check(&fit, truth, &prior, 0.05);
    // with the right tables only the noise is left
    assert!(
        (fit.rms_voltage_fit_v / sd - 1.0).abs() < 0.01,
        "{} vs {sd}",
        fit.rms_voltage_fit_v
    );
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pma-battery-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir.join(name)
}

fn fit_cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pma-host-sim"))
        .arg("fit-battery")
        .args(args)
        .output()
        .expect("run the binary")
}

#[test]
fn the_command_writes_a_batteries_section_the_vehicle_format_reads() {
    let (series, truth) = journey();
    // every 100th step: the 1 s rows `run --out` writes by default
    let rows: Vec<Sample> = series.iter().step_by(100).cloned().collect();
    let csv = tmp("journey.csv");
    pma_host_sim::report::series::write_csv(&csv, &rows).expect("csv");
    let toml_path = tmp("fitted.toml");
    let out = fit_cli(&[
        "--log",
        csv.to_str().unwrap(),
        "--battery",
        "1",
        "--out",
        toml_path.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("RMS voltage error"), "{stdout}");
    assert!(stdout.contains("| discharge | 60 |"), "{stdout}");
    assert!(stdout.contains("not visited (prior kept)"), "{stdout}");
    let text = std::fs::read_to_string(&toml_path).expect("toml written");
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Section {
        batteries: Vec<BatteryConfig>,
    }
    let s: Section = toml::from_str(&text).expect("a [[batteries]] section");
    assert_eq!(s.batteries.len(), 1);
    let fitted = &s.batteries[0];
    let mut train = pma_plant::TrainConfig::preset("vt642-hybrid").unwrap();
    train.batteries[1] = fitted.clone();
    pma_plant::TrainConfig::from_toml_str(&train.to_toml_string(), "fitted-train.toml")
        .expect("the vehicle format accepts the fitted battery");
    // cells, capacity, OCV and the SOC nodes come from the vehicle
    assert_eq!(fitted.cell_ocv, truth.cell_ocv);
    assert_eq!(fitted.cells_in_series, truth.cells_in_series);
    assert_eq!(
        fitted.cell_resistance_charge.x,
        truth.cell_resistance_charge.x
    );
}

#[test]
fn bad_logs_end_the_command_with_one_line_naming_file_and_column() {
    let head = "time_s,battery0_voltage_v,battery0_current_a,battery0_soc\n";
    let rows = |edit: &dyn Fn(usize) -> Option<String>| {
        let mut t = head.to_string();
        for k in 0..20 {
            t.push_str(&edit(k).unwrap_or_else(|| format!("{k}.0,670.0,{}.0,0.55\n", 10 * k)));
        }
        t
    };
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "missing.csv",
            "time_s,battery0_voltage_v,battery0_soc\n0,670,0.5\n".into(),
            "battery0_current_a",
        ),
        (
            "backwards.csv",
            rows(&|k| (k == 7).then(|| "3.0,670.0,1.0,0.55\n".to_string())),
            "time_s",
        ),
        (
            "nan.csv",
            rows(&|k| (k == 3).then(|| "3.0,NaN,1.0,0.55\n".to_string())),
            "battery0_voltage_v",
        ),
        (
            "short.csv",
            format!("{head}0,670,1,0.5\n1,670,1,0.5\n"),
            "time_s",
        ),
    ];
    for (name, text, column) in cases {
        let p = tmp(name);
        std::fs::write(&p, text).expect("write");
        let out = fit_cli(&["--log", p.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: exit 0");
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
        assert_eq!(errors.len(), 1, "{name}: {stderr}");
        assert!(
            !stderr
                .lines()
                .any(|l| !l.starts_with("error") && !l.trim().is_empty()),
            "{name}: {stderr}"
        );
        assert!(errors[0].contains(name), "{name}: {stderr}");
        assert!(
            errors[0].contains(&format!("column `{column}`")),
            "{name}: {stderr}"
        );
    }
    // a battery the vehicle does not have
    let p = tmp("ok.csv");
    std::fs::write(&p, rows(&|_| None)).expect("write");
    let out = fit_cli(&["--log", p.to_str().unwrap(), "--battery", "2"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.starts_with("error: --battery 2"), "{stderr}");
}
