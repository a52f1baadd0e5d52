//! Battery identification from a log (publication §3.2.1): the charge and
//! discharge internal-resistance tables `R_i(SOC)` of a battery fitted so
//! that the battery model, driven by the logged current, reproduces the
//! logged voltage.
//!
//! * [`log`]: the log (a `run --out` CSV or a bench log) read and checked;
//! * [`model`]: the plant's battery model (eqs. 12–16) driven by current;
//! * [`fit`]: Brent's method per table node, Gauss–Seidel sweeps;
//! * [`report`]: the table of nodes, the `[[batteries]]` TOML section;
//! * [`plot`]: measured vs fitted voltage and SOC over time (like Fig. 6b).
//!
//! The entry point is the plain function [`fit_battery`]: log in, fitted
//! battery and report out.
//!
//! ```no_run
//! use pma_host_sim::identification::{fit_battery, log::BatteryLog, FitOptions};
//! let log = BatteryLog::read_csv("run/pma-off.csv".as_ref(), 0)?;
//! let prior = pma_plant::TrainConfig::preset("vt642-hybrid").unwrap().batteries[0].clone();
//! let fit = fit_battery(&log, &prior, &FitOptions::default())?;
//! println!("RMS voltage error {:.3} V", fit.rms_voltage_fit_v);
//! print!("{}", pma_host_sim::identification::report::batteries_toml(&fit));
//! # Ok::<(), anyhow::Error>(())
//! ```

pub mod fit;
pub mod log;
pub mod model;
pub mod plot;
pub mod report;

pub use fit::{Direction, FitOptions, Sweeps};

use anyhow::{anyhow, Result};
use log::BatteryLog;
use pma_plant::battery::BatteryConfig;
use serde::Serialize;

/// What became of one table node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum NodeStatus {
    /// Fitted to the rows it acts on.
    Fitted,
    /// The log never visits it (no row with a current of the table's
    /// direction within the node's interpolation range): left at the prior.
    NotVisited,
    /// The best value lies at the edge of the range the vehicle format
    /// accepts (`CELL_RESISTANCE_RANGE_OHM`): the log asks for more.
    AtBound,
}

impl NodeStatus {
    /// Kebab-case name.
    pub const fn name(self) -> &'static str {
        match self {
            NodeStatus::Fitted => "fitted",
            NodeStatus::NotVisited => "not visited (prior kept)",
            NodeStatus::AtBound => "at bound",
        }
    }
}

/// One node of a fitted table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NodeFit {
    /// The table.
    pub direction: Direction,
    /// SOC of the node, fraction.
    pub soc: f64,
    /// Cell resistance before the fit, Ω.
    pub prior_ohm: f64,
    /// Cell resistance after the fit, Ω.
    pub fitted_ohm: f64,
    /// Rows the node acts on (interpolation weight > 0 and a current of the
    /// table's direction).
    pub rows: usize,
    /// Sum of the node's interpolation weights over those rows (rows at the
    /// node count 1, rows half-way to a neighbour ½).
    pub weight: f64,
    /// Weighted RMS of the voltage residual (log − fitted model) on those rows, V.
    pub rms_residual_v: f64,
    /// Weighted mean of that residual, V.
    pub mean_residual_v: f64,
    /// Fitted, not visited, or at a bound.
    pub status: NodeStatus,
}

/// The model over the log's rows, for plots and the Python binding.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FitTrace {
    /// Time, s.
    pub time_s: Vec<f64>,
    /// Logged terminal voltage, V.
    pub voltage_log_v: Vec<f64>,
    /// Model voltage with the fitted tables, V.
    pub voltage_fit_v: Vec<f64>,
    /// Model voltage with the prior tables, V.
    pub voltage_prior_v: Vec<f64>,
    /// Logged SOC, fraction.
    pub soc_log: Vec<f64>,
    /// Model SOC (eq. 16 on the logged current), fraction.
    pub soc_model: Vec<f64>,
}

/// The result of [`fit_battery`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BatteryFit {
    /// The log's source (file name).
    pub log: String,
    /// Battery index of the log's columns.
    pub battery: usize,
    /// Rows of the log.
    pub rows: usize,
    /// Time the log covers, s.
    pub duration_s: f64,
    /// Lowest and highest logged SOC, fraction (the range covered).
    pub soc_log_range: (f64, f64),
    /// Lowest and highest model SOC, fraction (the range the tables were
    /// evaluated on).
    pub soc_model_range: (f64, f64),
    /// RMS voltage error of the prior tables, V.
    pub rms_voltage_prior_v: f64,
    /// RMS voltage error of the fitted tables, V.
    pub rms_voltage_fit_v: f64,
    /// Largest voltage error of the fitted tables, V.
    pub max_abs_voltage_error_v: f64,
    /// RMS of model SOC − logged SOC, fraction.
    pub rms_soc_deviation: f64,
    /// Largest |model SOC − logged SOC|, fraction.
    pub max_soc_deviation: f64,
    /// How the Gauss–Seidel sweeps ended.
    pub sweeps: Sweeps,
    /// Every node of both tables (discharge first, then charge, by SOC).
    pub nodes: Vec<NodeFit>,
    /// The prior battery with the fitted tables (the `[[batteries]]` entry).
    pub battery_config: BatteryConfig,
    /// The model over the rows (not serialised).
    #[serde(skip)]
    pub trace: FitTrace,
}

impl BatteryFit {
    /// Nodes of one table.
    pub fn table(&self, d: Direction) -> impl Iterator<Item = &NodeFit> {
        self.nodes.iter().filter(move |n| n.direction == d)
    }
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// What `fit-battery` fits: the rows of battery `battery` in the log at
/// `log_path` and that battery of `vehicle` (an embedded name or a TOML file)
/// as the prior.
///
/// # Errors
/// A bad vehicle, a battery index the vehicle does not have, or a bad log.
pub fn load_inputs(
    log_path: &std::path::Path,
    battery: usize,
    vehicle: &str,
) -> Result<(BatteryLog, BatteryConfig)> {
    let train = crate::scenario::load_vehicle(vehicle)?;
    let Some(prior) = train.batteries.get(battery) else {
        return Err(anyhow!(
            "--battery {battery}: vehicle `{vehicle}` has {} batter{} (indices from 0)",
            train.batteries.len(),
            if train.batteries.len() == 1 {
                "y"
            } else {
                "ies"
            }
        ));
    };
    Ok((BatteryLog::read_csv(log_path, battery)?, prior.clone()))
}

/// Fits the charge and discharge `R_i(SOC)` tables of `prior` (its cells,
/// capacity, OCV and SOC nodes kept) to `log`: the model is driven by the
/// logged current from the logged initial SOC, and the voltage deviation is
/// minimised node by node with Brent's method, swept until the tables settle
/// ([`fit`]). Nodes the log never visits keep their prior and are flagged.
///
/// # Errors
/// A prior the vehicle format rejects, a log in which no node is visited
/// (no current at all), or Brent's method failing.
pub fn fit_battery(
    log: &BatteryLog,
    prior: &BatteryConfig,
    opts: &FitOptions,
) -> Result<BatteryFit> {
    prior
        .check()
        .map_err(|(f, r)| anyhow!("prior battery: {f}: {r}"))?;
    let soc = model::soc_trajectory(prior, log);
    let fit::TableFit {
        cfg: fitted,
        nodes: rows,
        results,
        sweeps,
    } = fit::fit_tables(prior, log, &soc, opts)?;
    if results.iter().all(Option::is_none) {
        return Err(anyhow!(
            "{}: column `{}`: the current is zero in every row, so no resistance can be fitted",
            log.source_name,
            BatteryLog::columns(log.battery)[2]
        ));
    }
    let v_fit = model::voltage_trajectory(&fitted, log, &soc);
    let v_prior = model::voltage_trajectory(prior, log, &soc);
    let resid: Vec<f64> = log
        .voltage_v
        .iter()
        .zip(&v_fit)
        .map(|(a, b)| a - b)
        .collect();
    let nodes = rows
        .iter()
        .zip(&results)
        .map(|(nr, res)| {
            let axis = match nr.direction {
                Direction::Discharge => &prior.cell_resistance_discharge,
                Direction::Charge => &prior.cell_resistance_charge,
            };
            let fitted_y = match nr.direction {
                Direction::Discharge => &fitted.cell_resistance_discharge.y,
                Direction::Charge => &fitted.cell_resistance_charge.y,
            };
            let weight: f64 = nr.w_self.iter().sum();
            let (mut s1, mut s2) = (0.0, 0.0);
            for (&k, &w) in nr.rows.iter().zip(&nr.w_self) {
                s1 += w * resid[k];
                s2 += w * resid[k] * resid[k];
            }
            let (mean, rms) = if weight > 0.0 {
                (s1 / weight, (s2 / weight).sqrt())
            } else {
                (0.0, 0.0)
            };
            NodeFit {
                direction: nr.direction,
                soc: axis.x[nr.node],
                prior_ohm: axis.y[nr.node],
                fitted_ohm: fitted_y[nr.node],
                rows: nr.rows.len(),
                weight,
                rms_residual_v: rms,
                mean_residual_v: mean,
                status: match res {
                    None => NodeStatus::NotVisited,
                    Some(r) if r.at_bound => NodeStatus::AtBound,
                    Some(_) => NodeStatus::Fitted,
                },
            }
        })
        .collect();
    let soc_dev = model::rms_difference(&soc, &log.soc);
    let max_soc_dev = soc
        .iter()
        .zip(&log.soc)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    Ok(BatteryFit {
        log: log.source_name.clone(),
        battery: log.battery,
        rows: log.len(),
        duration_s: log.duration_s(),
        soc_log_range: range(&log.soc),
        soc_model_range: range(&soc),
        rms_voltage_prior_v: model::rms_difference(&log.voltage_v, &v_prior),
        rms_voltage_fit_v: model::rms_difference(&log.voltage_v, &v_fit),
        max_abs_voltage_error_v: resid.iter().map(|r| r.abs()).fold(0.0, f64::max),
        rms_soc_deviation: soc_dev,
        max_soc_deviation: max_soc_dev,
        sweeps,
        nodes,
        battery_config: fitted,
        trace: FitTrace {
            time_s: log.time_s.clone(),
            voltage_log_v: log.voltage_v.clone(),
            voltage_fit_v: v_fit,
            voltage_prior_v: v_prior,
            soc_log: log.soc.clone(),
            soc_model: soc,
        },
    })
}
