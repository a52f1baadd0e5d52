//! The internal-resistance tables fitted to a log (§3.2.1): Brent's method
//! (`argmin`'s [`BrentOpt`]) on one table node at a time, swept over all
//! nodes Gauss–Seidel style until the tables settle.
//!
//! The cost is the sum of squared voltage deviations between the log and the
//! model driven by the logged current ([`super::model`]). Node `j` of a table
//! enters the model through its interpolation weight `φ_j(SOC)` (the table
//! evaluated with 1 at node `j` and 0 elsewhere, so the weights are the
//! plant's own interpolation); only the rows with `φ_j > 0` and a current of
//! the table's direction depend on it. With the other nodes held, the residual
//! of such a row is `a_k + b_k R_j` (eq. 12), and Brent minimises
//! `Σ (a_k + b_k R_j)²` over the range the vehicle format accepts,
//! [`CELL_RESISTANCE_RANGE_OHM`]. Neighbouring nodes share rows, so one pass
//! is not enough: sweeps repeat until the largest relative change of a node
//! in a sweep is below [`FitOptions::tolerance`].
//!
//! The SOC term of the publication's objective does not depend on the
//! resistances when the model is driven by current (eq. 16); its deviation is
//! reported ([`super::BatteryFit::rms_soc_deviation`]) as the check of the
//! capacity and the current's sign.

use super::log::BatteryLog;
use anyhow::{bail, Context, Result};
use argmin::core::{CostFunction, Executor, TerminationReason, TerminationStatus};
use argmin::solver::brent::BrentOpt;
use pma_plant::battery::{BatteryConfig, CELL_RESISTANCE_RANGE_OHM};
use pma_plant::table::Table1;
use serde::Serialize;

/// Settings of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// The tables have settled when no node changes by more than this
    /// fraction of its value in a sweep.
    pub tolerance: f64,
    /// Most sweeps over the nodes.
    pub max_sweeps: usize,
    /// Most Brent iterations per node and sweep.
    pub brent_max_iters: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            tolerance: 1e-6,
            max_sweeps: 2000,
            brent_max_iters: 200,
        }
    }
}

/// Which table a node belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// `cell_resistance_discharge` (rows with current > 0).
    Discharge,
    /// `cell_resistance_charge` (rows with current < 0).
    Charge,
}

impl Direction {
    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            Direction::Discharge => "discharge",
            Direction::Charge => "charge",
        }
    }

    fn table(self, cfg: &BatteryConfig) -> &Table1 {
        match self {
            Direction::Discharge => &cfg.cell_resistance_discharge,
            Direction::Charge => &cfg.cell_resistance_charge,
        }
    }

    fn table_mut(self, cfg: &mut BatteryConfig) -> &mut Table1 {
        match self {
            Direction::Discharge => &mut cfg.cell_resistance_discharge,
            Direction::Charge => &mut cfg.cell_resistance_charge,
        }
    }

    fn has(self, current_a: f64) -> bool {
        match self {
            Direction::Discharge => current_a > 0.0,
            Direction::Charge => current_a < 0.0,
        }
    }
}

/// The rows one node acts on, with the interpolation weights of the node and
/// of its neighbours there.
#[derive(Clone, Debug)]
pub(crate) struct NodeRows {
    pub direction: Direction,
    /// Index of the node in its table.
    pub node: usize,
    /// Row indices into the log.
    pub rows: Vec<usize>,
    /// `φ_j` at those rows.
    pub w_self: Vec<f64>,
    /// `φ_{j−1}` (0 for the first node).
    pub w_left: Vec<f64>,
    /// `φ_{j+1}` (0 for the last node).
    pub w_right: Vec<f64>,
}

pub(crate) fn node_rows(cfg: &BatteryConfig, log: &BatteryLog, soc: &[f64]) -> Vec<NodeRows> {
    let mut out = Vec::new();
    for dir in [Direction::Discharge, Direction::Charge] {
        let axis = &dir.table(cfg).x;
        let n = axis.len();
        for j in 0..n {
            let basis = |i: usize| {
                let mut y = vec![0.0; n];
                y[i] = 1.0;
                Table1::new(axis, &y)
            };
            let me = basis(j);
            let left = (j > 0).then(|| basis(j - 1));
            let right = (j + 1 < n).then(|| basis(j + 1));
            let mut nr = NodeRows {
                direction: dir,
                node: j,
                rows: Vec::new(),
                w_self: Vec::new(),
                w_left: Vec::new(),
                w_right: Vec::new(),
            };
            for (k, (&s, &i)) in soc.iter().zip(&log.current_a).enumerate() {
                let w = me.eval(s);
                if w > 0.0 && dir.has(i) {
                    nr.rows.push(k);
                    nr.w_self.push(w);
                    nr.w_left.push(left.as_ref().map_or(0.0, |t| t.eval(s)));
                    nr.w_right.push(right.as_ref().map_or(0.0, |t| t.eval(s)));
                }
            }
            out.push(nr);
        }
    }
    out
}

/// `Σ (a_k + b_k x)²`: the squared voltage deviation of one node's rows.
struct NodeCost<'a> {
    a: &'a [f64],
    b: &'a [f64],
}

impl CostFunction for NodeCost<'_> {
    type Param = f64;
    type Output = f64;

    fn cost(&self, x: &f64) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self
            .a
            .iter()
            .zip(self.b)
            .map(|(a, b)| {
                let r = a + b * x;
                r * r
            })
            .sum())
    }
}

/// How the sweeps ended.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sweeps {
    /// Sweeps done.
    pub sweeps: usize,
    /// The tables settled within [`FitOptions::max_sweeps`].
    pub settled: bool,
    /// Largest relative change of a node in the last sweep.
    pub last_change: f64,
}

/// What the fit found for one node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NodeResult {
    pub value_ohm: f64,
    pub at_bound: bool,
}

/// What [`fit_tables`] returns.
#[derive(Clone, Debug)]
pub(crate) struct TableFit {
    /// The prior with the fitted tables.
    pub cfg: BatteryConfig,
    /// Every node of both tables with its rows.
    pub nodes: Vec<NodeRows>,
    /// The result per node (same order); `None` for a node without rows.
    pub results: Vec<Option<NodeResult>>,
    /// How the sweeps ended.
    pub sweeps: Sweeps,
}

/// Fits the visited nodes of both tables of `prior` to the log on the model's
/// SOC trajectory `soc`.
///
/// # Errors
/// Brent's method failing to converge on a node.
pub(crate) fn fit_tables(
    prior: &BatteryConfig,
    log: &BatteryLog,
    soc: &[f64],
    opts: &FitOptions,
) -> Result<TableFit> {
    let nodes = node_rows(prior, log, soc);
    let kappa = prior.cells_in_series as f64 / prior.cells_in_parallel as f64;
    // Residual of row k: V_k − U_OC(SOC_k) + κ R_cell(SOC_k) I_k.
    let c: Vec<f64> = log
        .voltage_v
        .iter()
        .zip(soc)
        .map(|(v, &s)| v - prior.ocv_v(s))
        .collect();
    let g: Vec<f64> = log.current_a.iter().map(|i| kappa * i).collect();
    let (lo, hi) = CELL_RESISTANCE_RANGE_OHM;
    let (eps, t_abs) = (f64::EPSILON.sqrt(), 1e-12);
    let mut cfg = prior.clone();
    let mut results: Vec<Option<NodeResult>> = vec![None; nodes.len()];
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut sweeps = Sweeps {
        sweeps: 0,
        settled: false,
        last_change: f64::INFINITY,
    };
    while sweeps.sweeps < opts.max_sweeps {
        let mut change: f64 = 0.0;
        for (n, res) in nodes.iter().zip(results.iter_mut()) {
            if n.rows.is_empty() {
                continue;
            }
            let y = n.direction.table(&cfg).y.clone();
            let left = if n.node > 0 { y[n.node - 1] } else { 0.0 };
            let right = y.get(n.node + 1).copied().unwrap_or(0.0);
            a.clear();
            b.clear();
            for (idx, &k) in n.rows.iter().enumerate() {
                a.push(c[k] + g[k] * (n.w_left[idx] * left + n.w_right[idx] * right));
                b.push(g[k] * n.w_self[idx]);
            }
            let cost = NodeCost { a: &a, b: &b };
            let solver = BrentOpt::new(lo, hi).set_tolerance(eps, t_abs);
            let run = Executor::new(cost, solver)
                .configure(|s| s.max_iters(opts.brent_max_iters))
                .run()
                .with_context(|| {
                    format!(
                        "Brent's method on the {} node at SOC {}",
                        n.direction.name(),
                        n.direction.table(&cfg).x[n.node]
                    )
                })?;
            let state = run.state();
            if state.termination_status
                != TerminationStatus::Terminated(TerminationReason::SolverConverged)
            {
                bail!(
                    "Brent's method on the {} node at SOC {} did not converge within {} iterations ({:?})",
                    n.direction.name(),
                    n.direction.table(&cfg).x[n.node],
                    opts.brent_max_iters,
                    state.termination_status
                );
            }
            let Some(x) = state.best_param else {
                bail!("Brent's method returned no parameter");
            };
            let old = y[n.node];
            change = change.max((x - old).abs() / old.abs().max(lo));
            n.direction.table_mut(&mut cfg).y[n.node] = x;
            let tol = eps * x.abs() + t_abs;
            *res = Some(NodeResult {
                value_ohm: x,
                at_bound: x - lo < 10.0 * tol || hi - x < 10.0 * tol,
            });
        }
        sweeps.sweeps += 1;
        sweeps.last_change = change;
        if change < opts.tolerance {
            sweeps.settled = true;
            break;
        }
    }
    Ok(TableFit {
        cfg,
        nodes,
        results,
        sweeps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identification::model;

    /// A synthetic log of the model itself: a current square wave that sweeps
    /// the SOC from 70 % down to 30 % and back.
    fn synthetic(truth: &BatteryConfig) -> BatteryLog {
        let n = 4000;
        let dt = 2.0;
        let c = truth.capacity_as();
        let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        // 0.4 of the capacity over half the log each way
        let i_mag = 0.4 * c / (n as f64 / 2.0 * dt);
        let i: Vec<f64> = (0..n)
            .map(|k| {
                let base = if k < n / 2 { i_mag } else { -i_mag };
                // ripple so that both signs appear in each half
                base + if k % 4 == 0 { -1.5 * base } else { 0.5 * base }
            })
            .collect();
        let tmp = BatteryLog::from_columns(
            "synthetic",
            0,
            t.clone(),
            vec![1.0; n],
            i.clone(),
            vec![0.7; n],
        )
        .unwrap();
        let soc = model::soc_trajectory(truth, &tmp);
        let v = model::voltage_trajectory(truth, &tmp, &soc);
        let soc_log = soc.iter().map(|s| s.clamp(0.0, 1.0)).collect();
        BatteryLog::from_columns("synthetic", 0, t, v, i, soc_log).unwrap()
    }

    #[test]
    fn recovers_the_tables_of_a_synthetic_log_from_a_wrong_prior() {
        let truth = BatteryConfig::vt642_pack();
        let log = synthetic(&truth);
        let soc = model::soc_trajectory(&truth, &log);
        let (smin, smax) = soc
            .iter()
            .fold((1.0f64, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
        assert!(smin < 0.31 && smax > 0.69, "{smin} {smax}");
        let mut prior = truth.clone();
        prior
            .cell_resistance_discharge
            .y
            .iter_mut()
            .for_each(|r| *r *= 1.5);
        prior
            .cell_resistance_charge
            .y
            .iter_mut()
            .for_each(|r| *r *= 0.6);
        let TableFit {
            cfg: fit,
            nodes,
            results: res,
            sweeps,
        } = fit_tables(&prior, &log, &soc, &FitOptions::default()).unwrap();
        assert!(sweeps.settled, "{sweeps:?}");
        for (n, r) in nodes.iter().zip(&res) {
            let x = n.direction.table(&truth).x[n.node];
            let want = n.direction.table(&truth).y[n.node];
            let got = n.direction.table(&fit).y[n.node];
            // the sweep visits SOC 0.3..0.7: nodes 0.2, 0.4, 0.6, 0.8 in both tables
            let visited = (0.2..=0.8).contains(&x);
            assert_eq!(!n.rows.is_empty(), visited, "{x}");
            if visited {
                assert!(((got - want) / want).abs() < 1e-4, "{x}: {got} vs {want}");
                assert!(!r.unwrap().at_bound);
            } else {
                assert_eq!(got, n.direction.table(&prior).y[n.node]);
                assert!(r.is_none());
            }
        }
    }
}
