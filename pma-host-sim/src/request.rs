//! One closed-loop run as a caller names it: strategy, start/stop variant,
//! track, vehicle, period, initial SOC, controller parameters, faults, and
//! the vehicle sizing of a study. `pma-host-sim run`, the Python package's
//! `pma.run` and every point of a sweep ([`crate::sweep`]) go through
//! [`RunRequest::execute`], so they are the same run for the same arguments.
//!
//! The controller parameters are, in this order: calibrated from the (sized)
//! vehicle ([`crate::calibration::Calibration::for_train`]), then the fields of
//! the `config` (a TOML file or a table), then [`RunRequest::overrides`]. The
//! start/stop variant is [`RunRequest::start_stop`] when given, else the
//! parameters' `start_stop`. The initial SOC is [`ScenarioSpec::soc0`] when
//! given, else the SOC target of those parameters.

use crate::calibration;
use crate::fault_injection::{FaultSpec, FaultSummary};
use crate::report::series::Sample;
use crate::report::summary::Summary;
use crate::scenario::ScenarioSpec;
use crate::sim::{self, Scenario};
use crate::sizing::Sizing;
use crate::strategy::{StartStop, StrategySpec};
use anyhow::{Context, Result};
use indicatif::ProgressBar;
use pma_core::params::ValidParams;
use serde::Serialize;
use std::path::PathBuf;

/// Where the controller parameters of `run --config` come from.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigSource {
    /// A controller-parameter TOML file (the format `pma-host-sim params` prints).
    File(PathBuf),
    /// The same fields as a table; `source` names it in errors.
    Table {
        /// The fields.
        table: toml::Table,
        /// Name for error messages (e.g. `config`).
        source: String,
    },
}

/// A run as named by its caller (see the module doc for the precedence).
#[derive(Clone, Debug, PartialEq)]
pub struct RunRequest {
    /// Strategy name (`conventional`, `pma`, `rule`, `ecms`, ...).
    pub strategy: String,
    /// Start/stop variant; `None`: the parameters' `start_stop` (off unless a
    /// config sets it).
    pub start_stop: Option<StartStop>,
    /// Track, vehicle, period and initial SOC.
    pub scenario: ScenarioSpec,
    /// Controller parameters over the vehicle's calibration.
    pub config: Option<ConfigSource>,
    /// Controller parameters set after `config` (a sweep's grid values).
    pub overrides: toml::Table,
    /// Vehicle sizing applied before the calibration.
    pub sizing: Sizing,
    /// Faults to inject (`--fault` specifications).
    pub faults: Vec<FaultSpec>,
    /// Sampling period of the time series, s (`--sample-period`).
    pub sample_period_s: f64,
}

impl RunRequest {
    /// The default run of `strategy`: default track, vehicle and period.
    pub fn new(strategy: &str) -> RunRequest {
        RunRequest {
            strategy: strategy.to_string(),
            start_stop: None,
            scenario: ScenarioSpec::default(),
            config: None,
            overrides: toml::Table::new(),
            sizing: Sizing::default(),
            faults: Vec::new(),
            sample_period_s: sim::DEFAULT_SAMPLE_PERIOD_S,
        }
    }
}

/// The summary of a run: DESIGN §7's, with the fault figures when faults
/// were injected (serialised as the `run --json` object either way).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum RunSummary {
    /// A run without faults.
    Plain(Summary),
    /// A run with faults.
    Faults(FaultSummary),
}

impl RunSummary {
    /// The summary of DESIGN §7 (inside the fault summary, if any).
    pub fn summary(&self) -> &Summary {
        match self {
            RunSummary::Plain(s) => s,
            RunSummary::Faults(f) => &f.summary,
        }
    }

    /// The `run --json` text.
    ///
    /// # Errors
    /// Serialisation failure (not expected).
    pub fn to_json_pretty(&self) -> Result<String> {
        serde_json::to_string_pretty(self).context("cannot encode JSON")
    }
}

/// A finished run: its summary and sampled time series.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// The summary.
    pub summary: RunSummary,
    /// The time series (the `run --out` CSV rows).
    pub series: Vec<Sample>,
}

/// A request resolved into what the closed loop needs.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The strategy with its start/stop variant.
    pub spec: StrategySpec,
    /// The scenario (sized train, calibration, timetable, initial SOC).
    pub scenario: Scenario,
    /// Controller parameters when a config or overrides changed the
    /// calibration (`None`: the calibration's own).
    pub params: Option<ValidParams>,
}

impl RunRequest {
    /// Loads and checks everything the run needs, without running it.
    ///
    /// # Errors
    /// An unknown strategy, track or vehicle, an unreadable or invalid file,
    /// a number out of range, parameters breaking a rule, a config that does
    /// not fit the vehicle, or a fault that does not fit the train (each
    /// message names the file or argument, the entry and the rule).
    pub fn prepare(&self) -> Result<Prepared> {
        let mut spec = StrategySpec::parse(&self.strategy, self.start_stop.unwrap_or_default())?;
        crate::scenario::check_numbers(&self.scenario)?;
        if !(self.sample_period_s.is_finite() && self.sample_period_s > 0.0) {
            anyhow::bail!(
                "--sample-period {}: the sampling period must be > 0 s",
                self.sample_period_s
            );
        }
        let track = crate::scenario::load_track(&self.scenario.track)?;
        let mut train = crate::scenario::load_vehicle(&self.scenario.vehicle)?;
        if !self.sizing.is_empty() {
            self.sizing.apply(&mut train)?;
        }
        let mut scenario = Scenario::new(
            crate::scenario::display_name(&self.scenario.track),
            crate::scenario::display_name(&self.scenario.vehicle),
            track,
            train,
            self.scenario.dt_s,
            self.scenario.soc0,
        )?;
        scenario.sample_period_s = self.sample_period_s;
        for f in &self.faults {
            f.check(&scenario.train)?;
        }
        let base = scenario.calibration.params;
        let (with_config, source) = match &self.config {
            None => (base, "controller parameters".to_string()),
            Some(ConfigSource::File(path)) => (
                calibration::load_params_over(path, base.params())?,
                path.display().to_string(),
            ),
            Some(ConfigSource::Table { table, source }) => (
                calibration::params_over(base.params(), table, source)?,
                source.clone(),
            ),
        };
        let params = if self.overrides.is_empty() {
            with_config
        } else {
            calibration::params_over(with_config.params(), &self.overrides, "grid")?
        };
        let changed = self.config.is_some() || !self.overrides.is_empty();
        if changed {
            calibration::check_fits(&params, &scenario.train, scenario.dt_s, &source)?;
            if let (StrategySpec::Pma(ss) | StrategySpec::Baseline(_, ss), None) =
                (&mut spec, self.start_stop)
            {
                *ss = params.start_stop;
            }
            if self.scenario.soc0.is_none() {
                scenario.soc0 = f64::from(params.soc_target);
            }
        }
        Ok(Prepared {
            spec,
            scenario,
            params: changed.then_some(params),
        })
    }

    /// Runs the request; `progress` (if any) advances in simulated seconds.
    ///
    /// # Errors
    /// As [`RunRequest::prepare`], or a failed run (see [`sim::run`]).
    pub fn execute(&self, progress: Option<&ProgressBar>) -> Result<RunResult> {
        self.execute_prepared(self.prepare()?, progress)
    }

    /// Runs what [`RunRequest::prepare`] returned for this request.
    ///
    /// # Errors
    /// A strategy that cannot be built, or a failed run (see [`sim::run`]).
    pub fn execute_prepared(
        &self,
        p: Prepared,
        progress: Option<&ProgressBar>,
    ) -> Result<RunResult> {
        let mut strategy = crate::strategies::build(&p.spec, &p.scenario, p.params.as_ref())?;
        if self.faults.is_empty() {
            let out = sim::run(&p.scenario, &mut strategy, progress)?;
            Ok(RunResult {
                summary: RunSummary::Plain(out.summary),
                series: out.series,
            })
        } else {
            let out = crate::fault_injection::run(&p.scenario, strategy, &self.faults, progress)?;
            Ok(RunResult {
                summary: RunSummary::Faults(out.summary),
                series: out.run.series,
            })
        }
    }
}

/// Parses `--fault` specifications given as text, with the command line's
/// message for a bad one.
///
/// # Errors
/// The first specification that does not parse.
pub fn parse_faults<S: AsRef<str>>(specs: &[S]) -> Result<Vec<FaultSpec>> {
    specs
        .iter()
        .map(|s| {
            let s = s.as_ref();
            crate::fault_injection::parse_spec(s)
                .map_err(|e| anyhow::anyhow!("invalid value '{s}' for '--fault <SPEC>': {e}"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oneway(strategy: &str) -> RunRequest {
        let mut r = RunRequest::new(strategy);
        r.scenario.track = "staudenbahn-oneway".into();
        r.scenario.dt_s = 0.05;
        r
    }

    #[test]
    fn overrides_reach_the_controller_and_the_start_soc() {
        let mut r = oneway("pma");
        r.overrides
            .insert("soc_target".into(), toml::Value::Float(0.6));
        let p = r.prepare().unwrap();
        let params = p.params.unwrap();
        assert_eq!(params.soc_target, 0.6);
        assert_eq!(p.scenario.soc0, f64::from(0.6f32));
        // An explicit initial SOC stands.
        r.scenario.soc0 = Some(0.5);
        assert_eq!(r.prepare().unwrap().scenario.soc0, 0.5);
    }

    #[test]
    fn start_stop_comes_from_the_parameters_unless_given() {
        let mut r = oneway("pma");
        r.overrides
            .insert("start_stop".into(), toml::Value::String("halt".into()));
        assert_eq!(
            r.prepare().unwrap().spec,
            StrategySpec::Pma(StartStop::Halt)
        );
        r.start_stop = Some(StartStop::Always);
        assert_eq!(
            r.prepare().unwrap().spec,
            StrategySpec::Pma(StartStop::Always)
        );
    }

    #[test]
    fn bad_overrides_are_named() {
        let mut r = oneway("pma");
        r.overrides
            .insert("soc_traget".into(), toml::Value::Float(0.6));
        let e = r.prepare().unwrap_err().to_string();
        assert!(
            e.contains("grid: `soc_traget` is not a controller parameter"),
            "{e}"
        );
        let mut r = oneway("pma");
        r.overrides
            .insert("soc_max".into(), toml::Value::Boolean(true));
        let e = r.prepare().unwrap_err().to_string();
        assert!(
            e.contains("`soc_max`") && e.contains("expected a float"),
            "{e}"
        );
        let mut r = oneway("pma");
        r.overrides
            .insert("soc_target".into(), toml::Value::Float(1.5));
        let e = r.prepare().unwrap_err().to_string();
        assert!(e.contains("soc_target"), "{e}");
    }

    #[test]
    fn a_config_table_is_a_config_file() {
        let dir = std::env::temp_dir().join(format!("pma-request-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.toml");
        std::fs::write(&path, "soc_target = 0.5\nstart_stop = \"halt\"\n").unwrap();
        let mut a = oneway("pma");
        a.config = Some(ConfigSource::File(path));
        let mut b = oneway("pma");
        let mut t = toml::Table::new();
        t.insert("soc_target".into(), toml::Value::Float(0.5));
        t.insert("start_stop".into(), toml::Value::String("halt".into()));
        b.config = Some(ConfigSource::Table {
            table: t,
            source: "config".into(),
        });
        let (pa, pb) = (a.prepare().unwrap(), b.prepare().unwrap());
        assert_eq!(pa.params, pb.params);
        assert_eq!(pa.spec, pb.spec);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_fault_text_reads_like_the_command_line() {
        let e = parse_faults(&["engine"]).unwrap_err().to_string();
        assert!(
            e.starts_with("invalid value 'engine' for '--fault <SPEC>'"),
            "{e}"
        );
        assert_eq!(parse_faults(&["aux-step:2x"]).unwrap().len(), 1);
    }
}
