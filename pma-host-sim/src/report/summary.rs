//! Run summaries: the JSON objects of DESIGN §7 (`run --json`, `case-study --json`).
//!
//! Every figure is in SI units except where the name says otherwise (`_l` for
//! litres, `_pct` for percent). SOC values are fractions `0..=1`.

use pma_core::signals::Mode;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Tolerance of the constraint check, W: a demand may exceed a reported limit
/// by at most `CONSTRAINT_TOL_ABS_W + CONSTRAINT_TOL_REL · |limit|` (f32
/// rounding in the controller is ≈ 0.03 W at 400 kW), and `P_ICE + P_MG` may
/// differ from `P_D` by as much when the demand is feasible.
pub const CONSTRAINT_TOL_ABS_W: f64 = 1.0;
/// Relative part of the constraint tolerance, see [`CONSTRAINT_TOL_ABS_W`].
pub const CONSTRAINT_TOL_REL: f64 = 1e-4;

/// The summary of one closed-loop run (DESIGN §7, `run --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Strategy name (`conventional`, `pma`, `rule`, ...).
    pub strategy: String,
    /// Start/stop variant of the PMA (`off`, `halt`, `always`); `off` for others.
    pub start_stop: String,
    /// Track name.
    pub track: String,
    /// Vehicle (train configuration) name.
    pub vehicle: String,
    /// Controller period Ts, s.
    pub dt_s: f64,
    /// Distance driven, m.
    pub distance_m: f64,
    /// Duration of the journey (first departure to last arrival plus dwells), s.
    pub duration_s: f64,
    /// Duration the timetable allows, s.
    pub scheduled_duration_s: f64,
    /// Fuel burnt, L.
    pub fuel_l: f64,
    /// Fuel burnt, kg.
    pub fuel_kg: f64,
    /// Corrected fuel consumption FC_Cor = fuel + λ·(SOC_start − SOC_end) (eqs. 17–19), L.
    pub fc_cor_l: f64,
    /// Fuel equivalent factor λ of eq. (19), kg per unit SOC (fraction), summed
    /// over the batteries.
    pub lambda_kg_per_soc: f64,
    /// SOC at the start (capacity-weighted mean over the batteries), fraction.
    pub soc_start: f64,
    /// SOC at the end, fraction.
    pub soc_end: f64,
    /// Lowest SOC during the run, fraction.
    pub soc_min: f64,
    /// Highest SOC during the run, fraction.
    pub soc_max: f64,
    /// SOC target of the SOC control, fraction.
    pub soc_target: f64,
    /// Largest |SOC − SOC_target| at the arrival at a halt (end of each drive
    /// sequence, as in the publication's Fig. 10a), fraction; 0 for a train
    /// without battery (whose SOC figures are all 0).
    pub max_soc_dev_at_halts: f64,
    /// Fractions of the acceleration + cruising time spent in each mode
    /// (keys: [`Mode::name`]); they sum to 1 when that time is non-zero.
    pub mode_share: BTreeMap<String, f64>,
    /// Time spent accelerating or cruising, s (the denominator of `mode_share`).
    pub traction_time_s: f64,
    /// Time the engines ran (summed over engines), s.
    pub engine_on_time_s: f64,
    /// Mechanical energy the MGs took from the driveline while the driver
    /// braked (measured MG power, generator side), J.
    pub recuperated_j: f64,
    /// Commanded friction-brake energy, J.
    pub friction_brake_j: f64,
    /// |energy-ledger residual| / fuel chemical energy over the journey.
    pub energy_balance_rel_error: f64,
    /// Steps in which a demand left the limits reported by the plant that step,
    /// or `P_ICE + P_MG ≠ P_D` while the demand was feasible (tolerance
    /// [`CONSTRAINT_TOL_ABS_W`] + [`CONSTRAINT_TOL_REL`]·|limit|).
    pub constraint_violations: u64,
    /// Driver periods in which the speed exceeded the speed limit (the
    /// driver's own count, no tolerance).
    pub speed_limit_violations: u64,
    /// Steps in which the controller raised any fault flag.
    pub fault_steps: u64,
    /// Controller steps.
    pub steps: u64,
    /// Wall-clock time of the run, s (the only non-deterministic field).
    pub wall_s: f64,
}

impl Summary {
    /// A copy with `wall_s` zeroed: two runs on the same inputs compare equal
    /// (bit for bit) this way.
    pub fn deterministic(&self) -> Summary {
        Summary {
            wall_s: 0.0,
            ..self.clone()
        }
    }

    /// Share of pure-electric driving in the acceleration + cruising time.
    pub fn pure_electric_share(&self) -> f64 {
        self.mode_share
            .get(Mode::PureElectric.name())
            .copied()
            .unwrap_or(0.0)
    }

    /// Real-time factor: simulated duration / wall-clock time.
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.duration_s / self.wall_s
        } else {
            f64::INFINITY
        }
    }
}

/// Relative reduction of `new` against `base`, percent (positive = less fuel).
pub fn reduction_pct(base: f64, new: f64) -> f64 {
    if base == 0.0 {
        0.0
    } else {
        100.0 * (base - new) / base
    }
}

/// The reduction from `from` to `new` in points of `base`, percent
/// (positive = less fuel).
pub fn reduction_points_pct(base: f64, from: f64, new: f64) -> f64 {
    if base == 0.0 {
        0.0
    } else {
        100.0 * (from - new) / base
    }
}

/// The case study's JSON (DESIGN §7, `case-study --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseStudySummary {
    /// Conventional, hybrid, hybrid with start/stop at halt, hybrid with
    /// start/stop also while cruising, in this order.
    pub runs: Vec<Summary>,
    /// FC_Cor reduction of the hybrid against conventional, percent of the
    /// conventional FC_Cor.
    pub reduction_hybrid_pct: f64,
    /// Further FC_Cor reduction of start/stop at halt (against the hybrid),
    /// in points of the conventional FC_Cor (the publication's base:
    /// 32.8 L · (1 − 0.213 − 0.025) = 25.0 L), percent.
    pub reduction_start_stop_halt_pct: f64,
    /// Further FC_Cor reduction of start/stop also while cruising (against
    /// start/stop at halt), in points of the conventional FC_Cor, percent.
    pub reduction_start_stop_cruise_pct: f64,
    /// The same step as [`CaseStudySummary::reduction_start_stop_halt_pct`]
    /// relative to the hybrid's FC_Cor, percent.
    pub reduction_start_stop_halt_vs_hybrid_pct: f64,
    /// The same step as [`CaseStudySummary::reduction_start_stop_cruise_pct`]
    /// relative to start/stop at halt's FC_Cor, percent.
    pub reduction_start_stop_cruise_vs_halt_pct: f64,
}

impl CaseStudySummary {
    /// Builds the case-study summary from its four runs (order as in [`CaseStudySummary::runs`]).
    pub fn new(
        conventional: Summary,
        hybrid: Summary,
        ss_halt: Summary,
        ss_always: Summary,
    ) -> Self {
        let base = conventional.fc_cor_l;
        let points = |from: f64, to: f64| reduction_points_pct(base, from, to);
        CaseStudySummary {
            reduction_hybrid_pct: reduction_pct(base, hybrid.fc_cor_l),
            reduction_start_stop_halt_pct: points(hybrid.fc_cor_l, ss_halt.fc_cor_l),
            reduction_start_stop_cruise_pct: points(ss_halt.fc_cor_l, ss_always.fc_cor_l),
            reduction_start_stop_halt_vs_hybrid_pct: reduction_pct(
                hybrid.fc_cor_l,
                ss_halt.fc_cor_l,
            ),
            reduction_start_stop_cruise_vs_halt_pct: reduction_pct(
                ss_halt.fc_cor_l,
                ss_always.fc_cor_l,
            ),
            runs: vec![conventional, hybrid, ss_halt, ss_always],
        }
    }

    /// A copy with every `wall_s` zeroed (see [`Summary::deterministic`]).
    pub fn deterministic(&self) -> CaseStudySummary {
        CaseStudySummary {
            runs: self.runs.iter().map(Summary::deterministic).collect(),
            ..self.clone()
        }
    }
}

/// Figures of the reference publication's case study (Schalk & Aschemann 2017, §5).
pub mod publication {
    /// Conventional (diesel) fuel, L.
    pub const CONVENTIONAL_L: f64 = 32.8;
    /// Hybrid FC_Cor, L.
    pub const HYBRID_L: f64 = 25.8;
    /// Hybrid reduction against conventional, percent.
    pub const REDUCTION_HYBRID_PCT: f64 = 21.3;
    /// Start/stop at halt: FC_Cor, L.
    pub const START_STOP_HALT_L: f64 = 25.0;
    /// Start/stop at halt: further reduction, points of the conventional
    /// consumption (32.8 · (1 − 0.213 − 0.025) = 25.0 L), percent.
    pub const REDUCTION_START_STOP_HALT_PCT: f64 = 2.5;
    /// Start/stop also while cruising: further reduction, points of the
    /// conventional consumption, percent.
    pub const REDUCTION_START_STOP_CRUISE_PCT: f64 = 1.2;
    /// Largest SOC deviation from the target at halts, percentage points.
    pub const MAX_SOC_DEV_AT_HALTS_PCT: f64 = 0.59;
    /// SOC target, fraction.
    pub const SOC_TARGET: f64 = 0.55;
    /// Pure-electric share of acceleration + cruising time, percent.
    pub const PURE_ELECTRIC_SHARE_PCT: f64 = 56.0;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The publication's figures on its base: 32.8 L conventional, 25.8 L
    /// hybrid (21.3 %), 25.0 L with start/stop at halt (2.5 points of the
    /// conventional: 0.8/32.8 = 2.44 %, against 0.8/25.8 = 3.10 % of the
    /// hybrid).
    #[test]
    fn start_stop_reductions_are_points_of_the_conventional() {
        assert!((reduction_pct(32.8, 25.8) - 21.341).abs() < 1e-3);
        assert!((reduction_points_pct(32.8, 25.8, 25.0) - 2.439).abs() < 1e-3);
        assert!((reduction_points_pct(32.8, 25.0, 24.6) - 1.220).abs() < 1e-3);
        assert!((reduction_pct(25.8, 25.0) - 3.101).abs() < 1e-3);
        assert_eq!(reduction_points_pct(0.0, 1.0, 0.5), 0.0);
    }

    #[test]
    fn reduction_is_relative_to_base() {
        assert!((reduction_pct(32.8, 25.8) - 21.341_463).abs() < 1e-5);
        assert_eq!(reduction_pct(0.0, 1.0), 0.0);
        assert!(reduction_pct(10.0, 11.0) < 0.0);
    }
}
