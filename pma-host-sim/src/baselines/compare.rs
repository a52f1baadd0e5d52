//! The `compare` subcommand: every strategy on one track and train, with the
//! DP optimum as the yardstick (DESIGN §7).
//!
//! Table columns: `fuel_l` (fuel burnt), `fc_cor_l` (corrected fuel, eqs.
//! 17–19, so that runs ending at different SOC compare fairly), `soc_end`,
//! the charge-sustaining mark (`cs`: `|SOC_end − SOC_start| <= 1` point;
//! `*` after `soc_end` when not), and the gaps to dp in FC_Cor,
//! `100 · (fc_cor_l − fc_cor_l(dp)) / fc_cor_l(dp)`, and in fuel burnt,
//! `100 · (fuel_l − fuel_l(dp)) / fuel_l(dp)`, in percent (a run that is not
//! charge-sustaining may show a small FC_Cor gap while it burns more fuel). `--json` writes [`Comparison`]; `--out DIR` writes
//! `soc_over_distance.svg` and the table as `compare.csv`.

use crate::report::plots::{err, legend, line_chart};
use crate::report::series::Sample;
use crate::report::summary::Summary;
use anyhow::Result;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One row of the comparison table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    /// Strategy name.
    pub strategy: String,
    /// Start/stop variant of the run (`off` for strategies without one).
    pub start_stop: String,
    /// Fuel burnt, L.
    pub fuel_l: f64,
    /// Corrected fuel FC_Cor (eqs. 17–19), L.
    pub fc_cor_l: f64,
    /// End SOC, fraction.
    pub soc_end: f64,
    /// `fc_cor_l` above dp's, percent (`None` without a dp run).
    pub gap_to_dp_pct: Option<f64>,
    /// `fuel_l` above dp's, percent (`None` without a dp run).
    pub fuel_gap_to_dp_pct: Option<f64>,
    /// Start SOC, fraction.
    pub soc_start: f64,
    /// Whether the run is charge-sustaining: `|soc_end − soc_start| <=`
    /// [`CHARGE_SUSTAINING_TOL`]. A run that is not has an FC_Cor that
    /// credits (or charges) its SOC difference at λ of eq. (19): a gap to dp
    /// in FC_Cor is then not a fuel saving.
    pub charge_sustaining: bool,
}

/// Largest `|SOC_end − SOC_start|` of a charge-sustaining run, fraction
/// (1 percentage point).
pub const CHARGE_SUSTAINING_TOL: f64 = 0.01;

/// Whether a run from `soc_start` to `soc_end` is charge-sustaining.
pub fn is_charge_sustaining(soc_start: f64, soc_end: f64) -> bool {
    (soc_end - soc_start).abs() <= CHARGE_SUSTAINING_TOL
}

/// What the DP computed, for the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DpReport {
    /// DP stages (one per `stage_s`).
    pub stages: usize,
    /// Stage length, s.
    pub stage_s: f64,
    /// SOC grid points.
    pub soc_points: usize,
    /// SOC grid range, fractions.
    pub soc_range: [f64; 2],
    /// Control candidates per traction stage.
    pub candidates: usize,
    /// Fuel of the DP's own (quasi-static) forward pass, kg.
    pub predicted_fuel_kg: f64,
    /// End SOC of the DP's forward pass, fraction.
    pub predicted_soc_end: f64,
    /// Fuel plus terminal cost of the forward pass (the policy's cost in the
    /// quasi-static model, evaluated at the actual off-grid SOC), kg.
    pub predicted_cost_kg: f64,
    /// The interpolated cost-to-go at the start, J_0(SOC_0), kg; its
    /// difference to `predicted_cost_kg` is the a-posteriori interpolation
    /// (discretisation) error of the SOC grid.
    pub value_kg: f64,
    /// Marginal value of charge at the start, `−dJ_0/dSOC` (central
    /// difference over ±1 % SOC), kg per unit SOC: compare with λ of
    /// eq. (19), which FC_Cor charges for ending below the start SOC.
    pub marginal_kg_per_soc: f64,
    /// λ of eq. (19) over all batteries, kg per unit SOC.
    pub lambda_kg_per_soc: f64,
    /// Half-width of the band around the start SOC in which the end SOC
    /// was free (FC_Cor's correction as terminal cost), fraction; 0: the
    /// end held at the start SOC (`compare --dp-end-band`).
    pub end_band_soc: f64,
    /// Fuel of the profile run's own (pma) commands in the quasi-static
    /// model, kg: against the profile run's plant fuel it shows the model
    /// error of the quasi-static model (the plant's transients, PTO at the
    /// actual engine speed, converter slip).
    pub profile_fuel_qs_kg: f64,
    /// Fuel of the profile run (pma) in the plant, kg.
    pub profile_fuel_plant_kg: f64,
    /// Wall time of the backward recursion, s.
    pub backward_s: f64,
    /// Bytes of the cost-to-go table.
    pub cost_to_go_bytes: usize,
}

/// The `compare --json` document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Every run's summary, in the table's order.
    pub runs: Vec<Summary>,
    /// The table.
    pub rows: Vec<CompareRow>,
    /// Constant ECMS equivalence factor found by the (non-causal) bisection.
    pub ecms_factor: Option<f64>,
    /// Every factor the ECMS tuning tried, with its end-SOC error.
    pub ecms_tuning: Vec<(f64, f64)>,
    /// The DP's figures.
    pub dp: Option<DpReport>,
}

/// Gap of `fc_cor_l` to `dp_fc_cor_l`, percent.
pub fn gap_pct(fc_cor_l: f64, dp_fc_cor_l: f64) -> f64 {
    100.0 * (fc_cor_l - dp_fc_cor_l) / dp_fc_cor_l
}

impl Comparison {
    /// Builds the table from the runs; the gap refers to the run named `dp`.
    pub fn new(
        runs: Vec<Summary>,
        ecms_factor: Option<f64>,
        ecms_tuning: Vec<(f64, f64)>,
        dp: Option<DpReport>,
    ) -> Self {
        let dp_run = runs.iter().find(|r| r.strategy == "dp");
        let dp_fc = dp_run.map(|r| r.fc_cor_l);
        let dp_fuel = dp_run.map(|r| r.fuel_l);
        let rows = runs
            .iter()
            .map(|r| CompareRow {
                strategy: r.strategy.clone(),
                start_stop: r.start_stop.clone(),
                fuel_l: r.fuel_l,
                fc_cor_l: r.fc_cor_l,
                soc_end: r.soc_end,
                gap_to_dp_pct: dp_fc.map(|d| gap_pct(r.fc_cor_l, d)),
                fuel_gap_to_dp_pct: dp_fuel.map(|d| gap_pct(r.fuel_l, d)),
                soc_start: r.soc_start,
                charge_sustaining: is_charge_sustaining(r.soc_start, r.soc_end),
            })
            .collect();
        Comparison {
            runs,
            rows,
            ecms_factor,
            ecms_tuning,
            dp,
        }
    }

    /// The row of `strategy`.
    pub fn row(&self, strategy: &str) -> Option<&CompareRow> {
        self.rows.iter().find(|r| r.strategy == strategy)
    }

    /// A copy with every `wall_s` and DP timing zeroed (bit-identical on reruns).
    pub fn deterministic(&self) -> Comparison {
        let mut c = self.clone();
        c.runs = c.runs.iter().map(Summary::deterministic).collect();
        if let Some(d) = c.dp.as_mut() {
            d.backward_s = 0.0;
        }
        c
    }

    /// The printed table. A run that is not charge-sustaining is marked `*`
    /// after its end SOC (and `no` in the `cs` column).
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<14} {:>10} {:>9} {:>9} {:>9} {:>3} {:>13} {:>11}",
            "strategy",
            "start_stop",
            "fuel_l",
            "fc_cor_l",
            "soc_end",
            "cs",
            "gap_fc_cor_%",
            "gap_fuel_%"
        );
        let pct = |g: Option<f64>| g.map_or_else(|| "-".to_string(), |g| format!("{g:+.2}"));
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{:<14} {:>10} {:>9.3} {:>9.3} {:>8.4}{} {:>3} {:>13} {:>11}",
                r.strategy,
                r.start_stop,
                r.fuel_l,
                r.fc_cor_l,
                r.soc_end,
                if r.charge_sustaining { " " } else { "*" },
                if r.charge_sustaining { "yes" } else { "no" },
                pct(r.gap_to_dp_pct),
                pct(r.fuel_gap_to_dp_pct)
            );
        }
        if self.rows.iter().any(|r| !r.charge_sustaining) {
            let _ = writeln!(
                s,
                "* not charge-sustaining (|SOC_end − SOC_start| > {:.0} point): its FC_Cor credits or charges \
                 the SOC difference at λ, so an FC_Cor gap is not a fuel saving",
                CHARGE_SUSTAINING_TOL * 100.0
            );
        }
        if let Some(sf) = self.ecms_factor {
            let _ = writeln!(
                s,
                "ecms: constant equivalence factor s = {sf:.4} found by bisection over {} whole journeys \
                 so that the journey ends at its start SOC (non-causal tuning)",
                self.ecms_tuning.len()
            );
        }
        if let Some(d) = &self.dp {
            let _ = writeln!(
                s,
                "dp: {} stages of {} s, {} SOC points over [{:.2}, {:.2}], {} candidates; backward pass {:.1} s, \
                 cost-to-go {:.1} MB; quasi-static forward pass {:.3} kg fuel, end SOC {:.4} (non-causal)",
                d.stages,
                d.stage_s,
                d.soc_points,
                d.soc_range[0],
                d.soc_range[1],
                d.candidates,
                d.backward_s,
                d.cost_to_go_bytes as f64 / 1e6,
                d.predicted_fuel_kg,
                d.predicted_soc_end
            );
            if d.end_band_soc > 0.0 {
                let _ = writeln!(
                    s,
                    "dp: end SOC free within ±{:.2} points of the start (FC_Cor's correction as terminal cost)",
                    100.0 * d.end_band_soc
                );
            }
        }
        s
    }
}

/// Header of the table CSV ([`Comparison::write_csv`]).
pub const CSV_HEADER: &str = "strategy,start_stop,fuel_l,fc_cor_l,soc_start,soc_end,charge_sustaining,gap_fc_cor_pct,gap_fuel_pct";

impl Comparison {
    /// The table as CSV ([`CSV_HEADER`]; an empty gap without a dp run).
    pub fn csv(&self) -> String {
        let mut s = String::from(CSV_HEADER);
        s.push('\n');
        let pct = |g: Option<f64>| g.map_or_else(String::new, |g| format!("{g:.4}"));
        for r in &self.rows {
            let _ = writeln!(
                s,
                "{},{},{:.4},{:.4},{:.5},{:.5},{},{},{}",
                r.strategy,
                r.start_stop,
                r.fuel_l,
                r.fc_cor_l,
                r.soc_start,
                r.soc_end,
                r.charge_sustaining,
                pct(r.gap_to_dp_pct),
                pct(r.fuel_gap_to_dp_pct)
            );
        }
        s
    }
}

/// Plots SOC over distance for every `(strategy, samples)` pair (SVG, same
/// style as the host-sim figures).
pub fn plot_soc_over_distance(path: &Path, runs: &[(String, Vec<Sample>)]) -> Result<()> {
    const WIDTH: u32 = 1100;
    const HEIGHT: u32 = 560;
    let e = err(path);
    let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let xmax = runs
        .iter()
        .flat_map(|(_, s)| s.last())
        .map(|s| s.position_m / 1000.0)
        .fold(1.0, f64::max);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in runs.iter().flat_map(|(_, s)| s.iter()) {
        lo = lo.min(s.soc * 100.0);
        hi = hi.max(s.soc * 100.0);
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 100.0);
    }
    let pad = ((hi - lo) * 0.08).max(0.5);
    let mut c = line_chart(
        &root,
        path,
        ("SOC over distance, all strategies", 22),
        (0.0..xmax, "distance [km]"),
        ((lo - pad)..(hi + pad), "SOC [%]"),
    )?;
    let palette = [
        BLUE,
        RED,
        GREEN,
        MAGENTA,
        CYAN,
        BLACK,
        RGBColor(230, 140, 0),
    ];
    for (i, (name, samples)) in runs.iter().enumerate() {
        let color = palette[i % palette.len()];
        let width = if name == "dp" { 3 } else { 2 };
        c.draw_series(LineSeries::new(
            samples
                .iter()
                .map(|s| (s.position_m / 1000.0, s.soc * 100.0)),
            color.stroke_width(width),
        ))
        .map_err(&e)?
        .label(name.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    legend(&mut c, path, Some(SeriesLabelPosition::UpperRight))?;
    root.present().map_err(&e)?;
    Ok(())
}
