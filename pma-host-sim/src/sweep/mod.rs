//! Parameter sweeps: one closed-loop run per point of a Cartesian grid
//! ([`grid`]), over the machine's cores (rayon) or, from Python, on a Dask
//! cluster (one [`Task`] per point, as JSON text, so that tasks and rows
//! pickle as plain strings).
//!
//! Each point is a [`RunRequest`] built from the [`Base`] and the point's
//! values ([`request`]), so a point is exactly the `pma-host-sim run` (or
//! `pma.run`) of the same arguments. A point that fails is a [`Row`] with its
//! error; the sweep goes on.

pub mod grid;
pub mod report;

pub use grid::{Grid, Point};

use crate::request::{parse_faults, ConfigSource, RunRequest};
use crate::scenario::{self, ScenarioSpec};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::io::IsTerminal;

/// Controller parameters under every point: a TOML file or a table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ConfigArg {
    /// A controller-parameter TOML file.
    Path(String),
    /// The same fields as a table (JSON object).
    Table(serde_json::Map<String, Value>),
}

/// What every point shares (the grid file's scalars, `pma.sweep`'s keyword
/// arguments); a grid key of the same name replaces it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Base {
    /// Track: embedded name or TOML file.
    pub track: String,
    /// Vehicle: embedded name or TOML file.
    pub vehicle: String,
    /// Strategy name.
    pub strategy: String,
    /// Start/stop variant (`off`, `halt`, `always`); `None`: the parameters'.
    pub start_stop: Option<String>,
    /// Controller period, s; `None`: each point's [`study_dt_s`] of its
    /// strategy.
    pub dt: Option<f64>,
    /// Initial SOC, fraction; `None`: each point's SOC target.
    pub soc0: Option<f64>,
    /// Controller parameters over the vehicle's calibration.
    pub config: Option<ConfigArg>,
    /// `--fault` specifications.
    pub faults: Vec<String>,
}

impl Default for Base {
    fn default() -> Self {
        Base {
            track: scenario::DEFAULT_TRACK.into(),
            vehicle: scenario::DEFAULT_VEHICLE.into(),
            strategy: "pma".into(),
            start_stop: None,
            dt: None,
            soc0: None,
            config: None,
            faults: Vec::new(),
        }
    }
}

impl Base {
    /// Checks what can be checked without loading files: strategy,
    /// start/stop, numbers, faults.
    ///
    /// # Errors
    /// The first bad entry, named.
    pub fn check(&self) -> Result<()> {
        let r = request(self, &[])?;
        crate::scenario::check_numbers(&r.scenario)?;
        crate::strategy::StrategySpec::parse(&r.strategy, r.start_stop.unwrap_or_default())?;
        Ok(())
    }
}

fn number(key: &str, v: &Value) -> Result<f64> {
    v.as_f64()
        .with_context(|| format!("grid key `{key}`: value {v} is not a number"))
}

fn string(key: &str, v: &Value) -> Result<String> {
    v.as_str()
        .map(str::to_string)
        .with_context(|| format!("grid key `{key}`: value {v} is not a string"))
}

/// The controller period a sweep point runs at when neither the base nor
/// the grid sets `dt`, s: the largest of 10, 20, 50, 100, 200 ms whose FC_Cor
/// stayed within 0.1 % of the 10 ms run on the default journey,
/// Oldenburg–Quakenbrück and the Alsternordbahn (`cargo xtask dt-study`,
/// README "The study step"): `pma` 200 ms, `aecms` 100 ms, `conventional`
/// 20 ms; `rule` (−0.13 % at 20 ms) and the strategies not measured (`ecms`,
/// `dp`) 10 ms.
pub fn study_dt_s(strategy: &str) -> f64 {
    match strategy {
        "pma" => 0.2,
        "aecms" => 0.1,
        "conventional" => 0.02,
        _ => scenario::DEFAULT_DT_S,
    }
}

/// The run of one point: the base with the point's values set.
///
/// # Errors
/// A value of the wrong type (not after [`Grid::new`]), a bad start/stop
/// name, a config table or fault that does not parse.
pub fn request(base: &Base, point: &[(String, Value)]) -> Result<RunRequest> {
    let mut r = RunRequest::new(&base.strategy);
    r.scenario = ScenarioSpec {
        track: base.track.clone(),
        vehicle: base.vehicle.clone(),
        dt_s: base.dt.unwrap_or(scenario::DEFAULT_DT_S),
        soc0: base.soc0,
    };
    r.start_stop = base
        .start_stop
        .as_deref()
        .map(grid::parse_start_stop)
        .transpose()?;
    r.config = match &base.config {
        None => None,
        Some(ConfigArg::Path(p)) => Some(ConfigSource::File(p.into())),
        Some(ConfigArg::Table(m)) => Some(ConfigSource::Table {
            table: toml::Table::try_from(m).context("config: not a table of parameters")?,
            source: "config".into(),
        }),
    };
    r.faults = parse_faults(&base.faults)?;
    let mut dt_given = base.dt.is_some();
    for (key, v) in point {
        match key.as_str() {
            "strategy" => r.strategy = string(key, v)?,
            "start_stop" => r.start_stop = Some(grid::parse_start_stop(&string(key, v)?)?),
            "track" => r.scenario.track = string(key, v)?,
            "vehicle" => r.scenario.vehicle = string(key, v)?,
            "dt" => {
                r.scenario.dt_s = number(key, v)?;
                dt_given = true;
            }
            "soc0" => r.scenario.soc0 = Some(number(key, v)?),
            "battery_capacity_ah" => r.sizing.battery_capacity_ah = Some(number(key, v)?),
            "mg_rated_power_w" => r.sizing.mg_rated_power_w = Some(number(key, v)?),
            _ => {
                let t = toml::Value::try_from(v)
                    .with_context(|| format!("grid key `{key}`: value {v}"))?;
                r.overrides.insert(key.clone(), t);
            }
        }
    }
    if !dt_given {
        r.scenario.dt_s = study_dt_s(&r.strategy);
    }
    Ok(r)
}

/// One point to run, as shipped to a worker.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Task {
    /// What every point shares.
    pub base: Base,
    /// This point's values.
    pub point: Point,
}

/// The result of one point: its values, the run summary (the `run --json`
/// object) or the error that stopped it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The point's values, in the grid's order.
    pub point: Point,
    /// The run summary; `None` when the point failed.
    pub summary: Option<Value>,
    /// The one-line error; `None` when the run succeeded.
    pub error: Option<String>,
}

/// The one-line form of an error (the command line's `error: …` text).
pub fn one_line(e: &anyhow::Error) -> String {
    format!("{e:#}").replace('\n', " ")
}

/// Runs one task; never fails: an error (or a panic) becomes the row's error.
pub fn run_task(task: &Task) -> Row {
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| -> Result<Value> {
        let out = request(&task.base, &task.point)?.execute(None)?;
        serde_json::to_value(&out.summary).context("cannot encode the summary")
    }));
    let (summary, error) = match result {
        Ok(Ok(s)) => (Some(s), None),
        Ok(Err(e)) => (None, Some(one_line(&e))),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            (None, Some(format!("the run panicked: {msg}")))
        }
    };
    Row {
        point: task.point.clone(),
        summary,
        error,
    }
}

/// Runs one task given as JSON text and returns its row as JSON text (the
/// worker side of a distributed sweep).
///
/// # Errors
/// Text that is not a task.
pub fn run_task_json(task: &str) -> Result<String> {
    let task: Task = serde_json::from_str(task).context("not a sweep task")?;
    serde_json::to_string(&run_task(&task)).context("cannot encode the row")
}

/// The tasks of a sweep, in the grid's point order.
///
/// # Errors
/// A bad base (see [`Base::check`]).
pub fn tasks(base: &Base, grid: &Grid) -> Result<Vec<Task>> {
    base.check()?;
    Ok(grid
        .points()
        .into_iter()
        .map(|point| Task {
            base: base.clone(),
            point,
        })
        .collect())
}

/// A progress bar over the points on stderr (hidden unless `show` and
/// stderr is a terminal).
pub fn progress_bar(points: usize, show: bool) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(points as u64), ProgressDrawTarget::hidden());
    if show && std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} points, {elapsed} (eta {eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
    }
    bar
}

/// Runs every point of `grid` on `threads` worker threads (0: one per core)
/// and returns the rows in point order (independent of scheduling: each run
/// is deterministic).
///
/// # Errors
/// A bad base, or the thread pool cannot be built; failing points are rows.
pub fn run(base: &Base, grid: &Grid, threads: usize, progress: bool) -> Result<Vec<Row>> {
    let tasks = tasks(base, grid)?;
    if tasks.is_empty() {
        bail!("the grid has no points");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the sweep's threads")?;
    let bar = progress_bar(tasks.len(), progress);
    let rows = pool.install(|| {
        tasks
            .par_iter()
            .map(|t| {
                let row = run_task(t);
                bar.inc(1);
                row
            })
            .collect()
    });
    bar.finish_and_clear();
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn base() -> Base {
        Base {
            track: "staudenbahn-oneway".into(),
            dt: Some(0.05),
            ..Base::default()
        }
    }

    #[test]
    fn a_point_is_the_run_of_the_same_arguments() {
        let g = Grid::new(vec![("soc_target".into(), json!([0.6]))]).unwrap();
        let rows = run(&base(), &g, 1, false).unwrap();
        let mut r = RunRequest::new("pma");
        r.scenario.track = "staudenbahn-oneway".into();
        r.scenario.dt_s = 0.05;
        r.overrides
            .insert("soc_target".into(), toml::Value::Float(0.6));
        let alone = r.execute(None).unwrap();
        let mut want = serde_json::to_value(&alone.summary).unwrap();
        let mut got = rows[0].summary.clone().unwrap();
        want["wall_s"] = json!(0.0);
        got["wall_s"] = json!(0.0);
        assert_eq!(got, want);
        assert_eq!(got["soc_start"], json!(f64::from(0.6f32)));
    }

    #[test]
    fn a_failing_point_is_a_row_and_the_others_run() {
        let g = Grid::new(vec![
            ("soc_target".into(), json!([0.55, 1.5])),
            (
                "track".into(),
                json!(["staudenbahn-oneway", "/no/such/track.toml"]),
            ),
        ])
        .unwrap();
        let rows = run(&base(), &g, 2, false).unwrap();
        assert_eq!(rows.len(), 4);
        assert!(rows[0].error.is_none() && rows[0].summary.is_some());
        assert!(rows[1]
            .error
            .as_deref()
            .unwrap()
            .contains("/no/such/track.toml"));
        for r in &rows[2..] {
            let e = r.error.as_deref().unwrap();
            assert!(e.contains("soc_target") || e.contains("track"), "{e}");
            assert!(!e.contains('\n'));
        }
    }

    #[test]
    fn tasks_and_rows_round_trip_as_json() {
        let g = Grid::new(vec![("battery_capacity_ah".into(), json!([60]))]).unwrap();
        let t = &tasks(&base(), &g).unwrap()[0];
        let text = serde_json::to_string(t).unwrap();
        assert_eq!(&serde_json::from_str::<Task>(&text).unwrap(), t);
        let row: Row = serde_json::from_str(&run_task_json(&text).unwrap()).unwrap();
        assert!(row.error.is_none(), "{:?}", row.error);
        assert!(run_task_json("{}").is_err());
    }

    #[test]
    fn a_point_without_dt_runs_at_its_strategys_study_period() {
        let b = Base::default();
        assert_eq!(b.dt, None);
        let at = |point: &[(String, Value)]| request(&b, point).unwrap().scenario.dt_s;
        assert_eq!(at(&[]), 0.2);
        assert_eq!(at(&[("strategy".into(), json!("aecms"))]), 0.1);
        assert_eq!(at(&[("strategy".into(), json!("conventional"))]), 0.02);
        assert_eq!(at(&[("strategy".into(), json!("rule"))]), 0.01);
        assert_eq!(at(&[("dt".into(), json!(0.05))]), 0.05);
        let fixed = Base {
            dt: Some(0.01),
            ..Base::default()
        };
        assert_eq!(request(&fixed, &[]).unwrap().scenario.dt_s, 0.01);
    }

    #[test]
    fn a_bad_base_fails_the_sweep() {
        let g = Grid::default();
        let bad = Base {
            start_stop: Some("sometimes".into()),
            ..base()
        };
        assert!(run(&bad, &g, 1, false)
            .unwrap_err()
            .to_string()
            .contains("sometimes"));
        let bad = Base {
            faults: vec!["engine".into()],
            ..base()
        };
        assert!(run(&bad, &g, 1, false)
            .unwrap_err()
            .to_string()
            .contains("--fault"));
    }
}
