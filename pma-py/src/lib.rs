//! `pma._native`: the Rust side of the `pma` Python package (PyO3).
//!
//! Every function takes plain arguments and returns JSON text or bytes that
//! the Python layer (`python/pma/__init__.py`) turns into dicts, numpy arrays
//! and DataFrames, so that the values are exactly those of the command line's
//! JSON (the same serialiser) and everything pickles. Runs release the GIL
//! ([`Python::detach`]); an error is a `ValueError` with the command line's
//! one-line message.

use pma_host_sim::report::series::{self, Column};
use pma_host_sim::request::{parse_faults, ConfigSource, RunRequest};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sweep::{self, Base, Grid};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyList};
use serde_json::Value;

/// An error as the command line prints it (without `error: `).
fn value_error(e: &anyhow::Error) -> PyErr {
    PyValueError::new_err(sweep::one_line(e))
}

fn py_result<T>(r: anyhow::Result<T>) -> PyResult<T> {
    r.map_err(|e| value_error(&e))
}

fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> PyResult<T> {
    serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    py_result(serde_json::to_string(v).map_err(anyhow::Error::from))
}

fn start_stop(s: Option<&str>) -> PyResult<Option<pma_host_sim::strategy::StartStop>> {
    py_result(s.map(sweep::grid::parse_start_stop).transpose())
}

/// Time-series columns as `(name, dtype, data)`.
type Columns = Vec<(String, &'static str, Py<PyAny>)>;

/// Runs one closed loop. `config_path` and `config_json` (a JSON object of
/// controller parameters) are exclusive. Returns the summary as JSON text
/// and the time-series columns as `(name, dtype, data)`: `<f8`/`<i8` columns
/// as little-endian bytes, `str` columns as lists of names.
#[pyfunction(name = "run")]
#[pyo3(signature = (strategy, track, vehicle, start_stop, dt, soc0, config_path, config_json, faults))]
#[allow(clippy::too_many_arguments)]
fn run_one(
    py: Python<'_>,
    strategy: &str,
    track: &str,
    vehicle: &str,
    start_stop: Option<&str>,
    dt: f64,
    soc0: Option<f64>,
    config_path: Option<String>,
    config_json: Option<String>,
    faults: Vec<String>,
) -> PyResult<(String, Columns)> {
    let mut req = RunRequest::new(strategy);
    req.start_stop = self::start_stop(start_stop)?;
    req.scenario = ScenarioSpec {
        track: track.into(),
        vehicle: vehicle.into(),
        dt_s: dt,
        soc0,
    };
    req.config = match (config_path, config_json) {
        (Some(p), _) => Some(ConfigSource::File(p.into())),
        (None, Some(j)) => {
            let m: serde_json::Map<String, Value> = parse_json(&j, "config")?;
            let table = py_result(
                toml::Table::try_from(m)
                    .map_err(|e| anyhow::anyhow!("config: not a table of parameters: {e}")),
            )?;
            Some(ConfigSource::Table {
                table,
                source: "config".into(),
            })
        }
        (None, None) => None,
    };
    req.faults = py_result(parse_faults(&faults))?;
    let out = py_result(py.detach(|| req.execute(None)))?;
    let summary = py_result(out.summary.to_json_pretty())?;
    let mut cols = Vec::new();
    for (name, col) in series::columns(&out.series) {
        let (dtype, data): (&'static str, Py<PyAny>) = match col {
            Column::F64(v) => {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                ("<f8", PyBytes::new(py, &bytes).into_any().unbind())
            }
            Column::Int(v) => {
                let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
                ("<i8", PyBytes::new(py, &bytes).into_any().unbind())
            }
            Column::Str(v) => ("str", PyList::new(py, v)?.into_any().unbind()),
        };
        cols.push((name, dtype, data));
    }
    Ok((summary, cols))
}

/// The case study (`case-study --json` text).
#[pyfunction]
fn case_study(
    py: Python<'_>,
    track: &str,
    vehicle: &str,
    conventional_vehicle: &str,
    dt: f64,
    soc0: Option<f64>,
) -> PyResult<String> {
    let spec = ScenarioSpec {
        track: track.into(),
        vehicle: vehicle.into(),
        dt_s: dt,
        soc0,
    };
    let conv = conventional_vehicle.to_string();
    let cs = py_result(py.detach(move || -> anyhow::Result<_> {
        let mut sc = pma_host_sim::sim::Scenario::load(&spec)?;
        let conv = pma_host_sim::case_study::conventional_scenario(&mut sc, &conv)?;
        pma_host_sim::case_study::run(&sc, &conv, false)
    }))?;
    py_result(serde_json::to_string_pretty(&cs.summary).map_err(anyhow::Error::from))
}

/// Every strategy on one track and train (`compare --json` text).
#[pyfunction]
fn compare(
    py: Python<'_>,
    track: &str,
    vehicle: &str,
    start_stop: &str,
    dt: f64,
    soc0: Option<f64>,
) -> PyResult<String> {
    let ss = self::start_stop(Some(start_stop))?.unwrap_or_default();
    let spec = ScenarioSpec {
        track: track.into(),
        vehicle: vehicle.into(),
        dt_s: dt,
        soc0,
    };
    let cmp = py_result(py.detach(move || -> anyhow::Result<_> {
        let sc = pma_host_sim::sim::Scenario::load(&spec)?;
        let settings = pma_host_sim::baselines::run::DpSettings::default();
        Ok(pma_host_sim::compare(&sc, &settings, ss, false)?.0)
    }))?;
    py_result(serde_json::to_string_pretty(&cmp).map_err(anyhow::Error::from))
}

/// Names of the embedded tracks.
#[pyfunction]
fn tracks() -> Vec<&'static str> {
    pma_plant::Track::EMBEDDED.to_vec()
}

/// Names of the embedded vehicles.
#[pyfunction]
fn vehicles() -> Vec<&'static str> {
    pma_plant::TrainConfig::PRESETS.to_vec()
}

/// The controller parameters calibrated for `vehicle` (`params` as JSON).
#[pyfunction]
fn params(vehicle: &str, start_stop: &str) -> PyResult<String> {
    let ss = self::start_stop(Some(start_stop))?.unwrap_or_default();
    let train = py_result(pma_host_sim::scenario::load_vehicle(vehicle))?;
    let p = py_result(pma_host_sim::calibration::params_for(&train, ss))?;
    to_json(&p)
}

/// A track (name or file), validated, as JSON.
#[pyfunction]
fn load_track(track: &str) -> PyResult<String> {
    to_json(&py_result(pma_host_sim::scenario::load_track(track))?)
}

/// A vehicle (name or file), validated, as JSON.
#[pyfunction]
fn load_vehicle(vehicle: &str) -> PyResult<String> {
    to_json(&py_result(pma_host_sim::scenario::load_vehicle(vehicle))?)
}

fn base_and_grid(base_json: &str, axes_json: &str) -> PyResult<(Base, Grid)> {
    let base: Base = parse_json(base_json, "sweep arguments")?;
    let axes: Vec<(String, Value)> = parse_json(axes_json, "grid")?;
    let grid = py_result(Grid::new(axes))?;
    Ok((base, grid))
}

/// The tasks of a sweep as JSON texts, in point order (checks the grid and
/// the base first).
#[pyfunction]
fn sweep_tasks(base_json: &str, axes_json: &str) -> PyResult<Vec<String>> {
    let (base, grid) = base_and_grid(base_json, axes_json)?;
    let tasks = py_result(sweep::tasks(&base, &grid))?;
    tasks.iter().map(to_json).collect()
}

/// Runs one task (JSON text) and returns its flat record as JSON text; a
/// failed run is a record with its `error`.
#[pyfunction]
fn run_task(py: Python<'_>, task_json: &str) -> PyResult<String> {
    let task: sweep::Task = parse_json(task_json, "sweep task")?;
    let row = py.detach(|| sweep::run_task(&task));
    to_json(&row.flat())
}

/// Runs a sweep in this process on `threads` threads (0: one per core) and
/// returns the flat records as a JSON list.
#[pyfunction(name = "sweep")]
fn sweep_in_process(
    py: Python<'_>,
    base_json: &str,
    axes_json: &str,
    threads: usize,
    progress: bool,
) -> PyResult<String> {
    let (base, grid) = base_and_grid(base_json, axes_json)?;
    let rows = py_result(py.detach(|| sweep::run(&base, &grid, threads, progress)))?;
    let flat: Vec<_> = rows.iter().map(|r| r.flat()).collect();
    to_json(&flat)
}

/// Fits battery `battery`'s R_i(SOC) tables to the log at `log` from
/// `vehicle`'s battery (`fit-battery --json` text and the `--out` TOML).
#[pyfunction]
fn fit_battery(
    py: Python<'_>,
    log: &str,
    battery: usize,
    vehicle: &str,
) -> PyResult<(String, String)> {
    use pma_host_sim::identification::{self, report, FitOptions};
    let (log, vehicle) = (std::path::PathBuf::from(log), vehicle.to_string());
    let fit = py_result(py.detach(move || -> anyhow::Result<_> {
        let (log, prior) = identification::load_inputs(&log, battery, &vehicle)?;
        identification::fit_battery(&log, &prior, &FitOptions::default())
    }))?;
    let json = py_result(serde_json::to_string_pretty(&fit).map_err(anyhow::Error::from))?;
    Ok((json, report::batteries_toml(&fit)))
}

/// The grid file format (the `sweep --help` text).
#[pyfunction]
fn grid_file_help() -> &'static str {
    sweep::grid::GRID_FILE_HELP
}

/// The Rust extension of the `pma` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_one, m)?)?;
    m.add_function(wrap_pyfunction!(case_study, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(tracks, m)?)?;
    m.add_function(wrap_pyfunction!(vehicles, m)?)?;
    m.add_function(wrap_pyfunction!(params, m)?)?;
    m.add_function(wrap_pyfunction!(load_track, m)?)?;
    m.add_function(wrap_pyfunction!(load_vehicle, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_tasks, m)?)?;
    m.add_function(wrap_pyfunction!(run_task, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_in_process, m)?)?;
    m.add_function(wrap_pyfunction!(grid_file_help, m)?)?;
    m.add_function(wrap_pyfunction!(fit_battery, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
