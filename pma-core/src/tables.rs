//! Static maps of the controller, `const` data with axes and units.
//!
//! Sources (public reference values, DESIGN §5). The plant builds its own
//! `f64` maps from the same values independently (controller model vs plant
//! truth), so a modelling error here shows up as a control error, not as a
//! silently shared assumption.
//!
//! * **Engine** ([`ENGINE_WILLANS`]): fuel power over brake power is a
//!   Willans line at each speed, `P_fuel = a(n)·P_b + b(n)`. ADVISOR FC_CI330
//!   (12.7 L, 330 kW) fitted: `2.12·P_b + 44.8 kW` at 1800 rpm and
//!   `2.23·P_b + 17.9 kW` at 1200 rpm. Scaled to 390 kW at 1800 rpm (the MTU
//!   6H1800): the slope is kept (it is an inverse marginal efficiency), the
//!   offset (friction) scales with size × 390/330. Between and beyond the two
//!   speeds: slope linear in speed, offset `b(n) = b(1800)·(n/1800)^2.263`
//!   (the power law through both offsets). Check: at 1800 rpm, 390 kW the
//!   efficiency is 390/(2.12·390 + 52.9) = 44.3 %, bsfc 189.7 g/kWh at
//!   H_u = 42.8 MJ/kg, matching FC_CI330's best 189.5 g/kWh.
//!   A Willans line *is* a bsfc map: `bsfc = 3.6e9/(H_u·η)` g/kWh with
//!   `η = P_b/P_fuel` ([`crate::efficiency::bsfc_g_per_kwh`]). It is stored as
//!   fuel power because η → 0 at zero load makes `P/η` ill-conditioned.
//! * **MG + inverter** ([`MG_LOSS_W`]): electric loss power over speed and
//!   torque, valid in both quadrants: `P_loss = 800 W + 14.26 W·s/rad·ω +
//!   8.955e-3 W/(N·m)²·T²` (iron + switching ∝ ω, copper ∝ T²), calibrated so
//!   that at the rated 1600 rpm the efficiency peaks at 94 % (ADVISOR
//!   MC_PM100_UQM peak) at 50 % of the rated 200 kW, is 0.86 at 10 % load
//!   (FASTSim large-motor part load: 0.83 at no load rising to 0.94 at
//!   40–60 %), 92.6 % at rated and 90.4 % at the ×1.5 overload. Motor mode
//!   `Pe = P + P_loss` (η = P/(P + P_loss)); generator mode `Pe = P + P_loss`
//!   with `P < 0` (η = (|P| − P_loss)/|P|): the same loss map gives the
//!   physically consistent efficiencies of both quadrants.
//! * **Battery cell** ([`CELL_OCV_V`], [`CELL_R_DISCHARGE_OHM`],
//!   [`CELL_R_CHARGE_OHM`]): OCV per cell of the PyBaMM ECM example; internal
//!   resistance of the ADVISOR ESS_LI7 6 A·h cell at 25 °C, given at SOC
//!   0/10/20/40/60/80/100 % and resampled linearly onto the uniform 10 % grid
//!   (exact: the original points lie on the grid, the values in between are
//!   the original linear interpolation). A pack of `n_ser` cells in series
//!   and capacity `C` has `U_OC = n_ser·U_cell` (eq. 13) and
//!   `R_i = n_ser·R_cell·6 A·h/C` (eq. 14: `C/6 A·h` cells in parallel).

use crate::interp::{Uniform1, Uniform2};

/// Capacity of the cell whose resistance is tabulated (ADVISOR ESS_LI7), A·h.
pub const CELL_REFERENCE_CAPACITY_AH: f32 = 6.0;

/// Willans-line slope `a` (-) over engine speed, rad/s axis from 600 rpm
/// (62.83 rad/s) in steps of 300 rpm (31.42 rad/s) to 2100 rpm.
pub const ENGINE_WILLANS_SLOPE: Uniform1<6> = Uniform1 {
    x0: 62.831_85,
    dx: 31.415_926,
    y: [2.340, 2.285, 2.230, 2.175, 2.120, 2.065],
};

/// Willans-line offset `b` (fuel power at zero brake power), W, over engine
/// speed (same axis as [`ENGINE_WILLANS_SLOPE`]).
pub const ENGINE_WILLANS_OFFSET_W: Uniform1<6> = Uniform1 {
    x0: 62.831_85,
    dx: 31.415_926,
    y: [4_430.0, 10_980.0, 21_160.0, 35_020.0, 52_950.0, 74_980.0],
};

/// Both engine tables, slope then offset.
pub const ENGINE_WILLANS: (Uniform1<6>, Uniform1<6>) =
    (ENGINE_WILLANS_SLOPE, ENGINE_WILLANS_OFFSET_W);

/// Torque grid step of [`MG_LOSS_W`], N·m.
pub const MG_TORQUE_STEP_NM: f32 = 225.0;
/// Speed grid step of [`MG_LOSS_W`], rad/s (400 rpm).
pub const MG_SPEED_STEP_RADPS: f32 = 41.887_9;

/// MG + inverter electric loss power, W, over speed (rows: 0..=3200 rpm in
/// 400 rpm steps, rad/s) and torque magnitude (columns: 0..=1800 N·m in
/// 225 N·m steps), both quadrants. Rated torque 1194 N·m, overload 1790 N·m.
pub const MG_LOSS_W: Uniform2<9, 9> = Uniform2 {
    x0: 0.0,
    dx: MG_SPEED_STEP_RADPS,
    y0: 0.0,
    dy: MG_TORQUE_STEP_NM,
    z: [
        [
            800.0, 1253.4, 2613.5, 4880.3, 8053.9, 12134.3, 17121.3, 23015.1, 29815.7,
        ],
        [
            1397.5, 1850.9, 3211.0, 5477.8, 8651.4, 12731.8, 17718.8, 23612.6, 30413.2,
        ],
        [
            1995.0, 2448.4, 3808.5, 6075.3, 9248.9, 13329.3, 18316.3, 24210.1, 31010.7,
        ],
        [
            2592.5, 3045.9, 4406.0, 6672.8, 9846.4, 13926.8, 18913.8, 24807.6, 31608.2,
        ],
        [
            3190.0, 3643.4, 5003.5, 7270.3, 10443.9, 14524.3, 19511.3, 25405.1, 32205.7,
        ],
        [
            3787.5, 4240.9, 5601.0, 7867.8, 11041.4, 15121.8, 20108.8, 26002.6, 32803.2,
        ],
        [
            4385.0, 4838.4, 6198.5, 8465.3, 11638.9, 15719.3, 20706.3, 26600.1, 33400.7,
        ],
        [
            4982.5, 5435.9, 6796.0, 9062.8, 12236.4, 16316.8, 21303.8, 27197.6, 33998.2,
        ],
        [
            5580.0, 6033.4, 7393.5, 9660.3, 12833.9, 16914.3, 21901.3, 27795.1, 34595.7,
        ],
    ],
};

/// Open-circuit voltage per cell, V, over SOC 0..=1 in steps of 0.1
/// (PyBaMM ECM example).
pub const CELL_OCV_V: Uniform1<11> = Uniform1 {
    x0: 0.0,
    dx: 0.1,
    y: [
        3.200, 3.494, 3.575, 3.625, 3.655, 3.697, 3.768, 3.854, 3.937, 4.046, 4.187,
    ],
};

/// Discharge internal resistance of the 6 A·h cell, Ω, over SOC 0..=1 in
/// steps of 0.1 (ADVISOR ESS_LI7, 25 °C; 30/50/70/90 % resampled).
pub const CELL_R_DISCHARGE_OHM: Uniform1<11> = Uniform1 {
    x0: 0.0,
    dx: 0.1,
    y: [
        72.0e-3, 15.2e-3, 8.4e-3, 6.65e-3, 4.9e-3, 5.0e-3, 5.1e-3, 5.3e-3, 5.5e-3, 5.6e-3, 5.7e-3,
    ],
};

/// Charge internal resistance of the 6 A·h cell, Ω, over SOC 0..=1 in steps
/// of 0.1 (ADVISOR ESS_LI7, 25 °C; 30/50/70/90 % resampled).
pub const CELL_R_CHARGE_OHM: Uniform1<11> = Uniform1 {
    x0: 0.0,
    dx: 0.1,
    y: [
        12.4e-3, 6.8e-3, 5.4e-3, 4.9e-3, 4.4e-3, 4.5e-3, 4.6e-3, 5.2e-3, 5.8e-3, 5.8e-3, 5.8e-3,
    ],
};

/// Torque-converter speed-ratio axis (turbine/impeller speed), - (ADVISOR
/// TX_ZF5HP590AT, Allison TC-419 data). Not used by the controller (the
/// plant models the converter); kept with the other public maps.
pub const TC_SPEED_RATIO: [f32; 7] = [0.0, 0.1, 0.3, 0.55, 0.85, 0.9, 1.0];

/// Torque-converter torque ratio i_HTC over [`TC_SPEED_RATIO`], -.
pub const TC_TORQUE_RATIO: [f32; 7] = [2.02, 1.88, 1.60, 1.32, 1.04, 1.0, 1.0];

/// Torque-converter capacity factor at stall K_HTC, rad/s/√(N·m).
pub const TC_STALL_CAPACITY_FACTOR: f32 = 5.76;

/// Cell OCV at `soc` (fraction), V, clamped to the table.
pub fn cell_ocv_v(soc: f32) -> f32 {
    CELL_OCV_V.eval(soc)
}

/// Mean cell OCV over SOC 0..=1 (exact integral of the piecewise-linear
/// table), V: `E_BAT^100 = n_ser · C · this`.
pub fn cell_ocv_mean_v() -> f32 {
    cell_ocv_integral_v(1.0)
}

/// `∫_0^(i·ΔSOC) U_cell(s) ds` at the grid points of [`CELL_OCV_V`], V
/// (trapezoids of the piecewise-linear table, summed at compile time).
pub const CELL_OCV_INTEGRAL_V: [f32; 11] = {
    let y = &CELL_OCV_V.y;
    let mut acc = [0.0f32; 11];
    let mut i = 1;
    while i < acc.len() {
        acc[i] = acc[i - 1] + 0.5 * (y[i - 1] + y[i]) * CELL_OCV_V.dx;
        i += 1;
    }
    acc
};

/// `∫_0^soc U_cell(s) ds`, V (fraction of charge × volt), exact for the
/// piecewise-linear table; `soc` clamped to 0..=1: the whole intervals
/// below `soc` from [`CELL_OCV_INTEGRAL_V`], the trapezoid of the last one.
pub fn cell_ocv_integral_v(soc: f32) -> f32 {
    let (i, t) = crate::interp::cell(CELL_OCV_V.x0, 1.0 / CELL_OCV_V.dx, 11, soc);
    let y = &CELL_OCV_V.y;
    let ya = y[i];
    let yh = ya + (y[i + 1] - ya) * t;
    CELL_OCV_INTEGRAL_V[i] + 0.5 * (ya + yh) * (t * CELL_OCV_V.dx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interp::strictly_increasing;

    #[test]
    fn tables_are_valid_and_physical() {
        assert!(ENGINE_WILLANS_SLOPE.is_valid() && ENGINE_WILLANS_OFFSET_W.is_valid());
        assert!(MG_LOSS_W.is_valid());
        assert!(
            CELL_OCV_V.is_valid()
                && CELL_R_CHARGE_OHM.is_valid()
                && CELL_R_DISCHARGE_OHM.is_valid()
        );
        // OCV increases with SOC; resistances and losses positive; slopes > 1
        // (marginal engine efficiency < 100 %).
        assert!(strictly_increasing(&CELL_OCV_V.y));
        assert!(CELL_R_CHARGE_OHM
            .y
            .iter()
            .chain(CELL_R_DISCHARGE_OHM.y.iter())
            .all(|&r| r > 0.0));
        assert!(ENGINE_WILLANS_SLOPE.y.iter().all(|&a| a > 1.0));
        assert!(strictly_increasing(&ENGINE_WILLANS_OFFSET_W.y));
        for row in MG_LOSS_W.z.iter() {
            assert!(strictly_increasing(row));
        }
    }

    #[test]
    fn torque_converter_table_is_valid() {
        assert!(strictly_increasing(&TC_SPEED_RATIO));
        // torque ratio falls to 1 (coupling point) and never below
        assert!(TC_TORQUE_RATIO.windows(2).all(|w| w[1] <= w[0]));
        assert!(TC_TORQUE_RATIO.iter().all(|&r| r >= 1.0));
        // half-way 0.3..0.55: (1.60 + 1.32)/2 = 1.46
        let r = crate::interp::interp1(&TC_SPEED_RATIO, &TC_TORQUE_RATIO, 0.425);
        assert!((r - 1.46).abs() < 1e-5);
    }

    #[test]
    fn willans_matches_source_points() {
        // 1800 rpm and 1200 rpm are grid points: the source lines exactly.
        let w1800 = 1800.0 * core::f32::consts::PI / 30.0;
        let w1200 = 1200.0 * core::f32::consts::PI / 30.0;
        assert!((ENGINE_WILLANS_SLOPE.eval(w1800) - 2.12).abs() < 1e-4);
        assert!((ENGINE_WILLANS_SLOPE.eval(w1200) - 2.23).abs() < 1e-4);
        // offsets: 44.8 kW × 390/330 = 52.95 kW; 17.9 × 390/330 = 21.15 kW
        assert!((ENGINE_WILLANS_OFFSET_W.eval(w1800) - 52_945.0).abs() < 10.0);
        assert!((ENGINE_WILLANS_OFFSET_W.eval(w1200) - 21_155.0).abs() < 10.0);
    }

    #[test]
    fn ocv_integral_hand_values() {
        // first interval: (3.2 + 3.494)/2 × 0.1 = 0.3347
        assert!((cell_ocv_integral_v(0.1) - 0.3347).abs() < 1e-5);
        // half of the first interval: U(0.05) = 3.347; (3.2+3.347)/2×0.05
        assert!((cell_ocv_integral_v(0.05) - 0.163_675).abs() < 1e-5);
        // whole table: trapezoid sum = 3.73445 V
        assert!((cell_ocv_mean_v() - 3.73445).abs() < 1e-4);
        assert_eq!(cell_ocv_integral_v(-1.0), 0.0);
        assert!((cell_ocv_integral_v(7.0) - cell_ocv_mean_v()).abs() < 1e-6);
    }

    #[test]
    fn mg_loss_table_follows_its_formula() {
        // 1600 rpm row (index 4), 1125 N·m (index 5): 800 + 14.264·167.55 + 8.955e-3·1125²
        let w = 4.0 * MG_SPEED_STEP_RADPS;
        let l = 800.0 + 14.264 * w + 8.955e-3 * 1125.0 * 1125.0;
        assert!((MG_LOSS_W.eval(w, 1125.0) - l).abs() < 5.0, "{l}");
    }
}
