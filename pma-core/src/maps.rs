//! The component maps the controller reads (eq. 24: the engine's fuel map;
//! η_MG from the MG + inverter loss map; η_BAT from the cell's OCV and R_i):
//! plain data in [`crate::params::Params::maps`], on uniform grids.
//!
//! There is one source of component data: the vehicle's (the plant's
//! presets and the vehicle TOML, `pma-plant`). The host calibration
//! (`pma-host-sim`, `calibration::maps_for`) samples the vehicle's maps at
//! the nodes of these grids; the firmware's default ([`Maps::vt642`], in
//! `maps/vt642.rs`) is generated from the `vt642-hybrid` preset by
//! `cargo xtask codegen` (a test of `pma-host-sim` fails when it is stale),
//! and the PiL host sends the calibrated maps with the parameters
//! (`Configure`). Never a second, hand-made copy.
//!
//! * **Engine**: fuel power at the speed nodes as an affine function of the
//!   brake torque, `P_fuel(ω_i, M) = k_i·M + b_i` (W; `k_i` in W per N·m).
//!   Between speed nodes `k` and `b` are interpolated linearly, which is the
//!   bilinear interpolation of a fuel map that is affine in torque at each
//!   speed (a Willans line: the presets' maps are); a map that is not is
//!   fitted per speed by least squares and the calibration reports the
//!   largest deviation. At a brake power `P` and speed `ω`:
//!   `P_fuel = (k(ω)/ω)·P + b(ω)`. The full-load curve is not a table here:
//!   the engine reports its present limit ([`crate::signals::UnitInputs`]).
//! * **MG + inverter**: electric loss power over shaft speed and torque
//!   magnitude, the same for both quadrants (motor `Pe = P + P_loss`,
//!   generator `Pe = P + P_loss` with `P < 0`), bilinear like the plant.
//! * **Battery cell**: OCV and the discharge/charge internal resistance over
//!   SOC 0..=1 on [`CELL_SOC_POINTS`] points; the pack has `n_ser` cells in
//!   series (eq. 13) and `C_BAT / cell_capacity_ah` strings in parallel
//!   (eq. 14), `R_i = n_ser·R_cell·cell_capacity_ah/C_BAT`.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::interp::{cell, lerp_uniform};

mod vt642;

/// Speed nodes of the engine map.
pub const ENGINE_SPEED_POINTS: usize = 15;
/// Speed nodes of the MG loss map.
pub const MG_SPEED_POINTS: usize = 9;
/// Torque nodes of the MG loss map.
pub const MG_TORQUE_POINTS: usize = 9;
/// SOC nodes of the cell tables (0, 0.1, …, 1).
pub const CELL_SOC_POINTS: usize = 11;

/// A uniform axis: `first, first + step, …`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Axis {
    /// First node, in the axis' unit.
    pub first: f32,
    /// Step between nodes, `> 0`, in the axis' unit.
    pub step: f32,
}

impl Axis {
    /// Node `i`.
    pub fn at(&self, i: usize) -> f32 {
        self.first + self.step * i as f32
    }

    fn is_valid(&self) -> bool {
        self.first.is_finite() && self.step.is_finite() && self.step > 0.0
    }
}

/// The controller's component maps (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Maps {
    /// Engine speed nodes, rad/s.
    pub engine_speed_radps: Axis,
    /// Fuel power per N·m of brake torque `k_i` at the speed nodes, W/(N·m).
    pub engine_fuel_power_per_torque_wpnm: [f32; ENGINE_SPEED_POINTS],
    /// Fuel power at zero brake torque `b_i` at the speed nodes, W.
    pub engine_fuel_power_at_zero_torque_w: [f32; ENGINE_SPEED_POINTS],
    /// MG shaft speed nodes (magnitude), rad/s.
    pub mg_speed_radps: Axis,
    /// MG torque nodes (magnitude), N·m; the first must be 0.
    pub mg_torque_nm: Axis,
    /// MG + inverter electric loss power, W, `[speed][torque]`.
    pub mg_loss_w: [[f32; MG_TORQUE_POINTS]; MG_SPEED_POINTS],
    /// Cell open-circuit voltage over SOC 0, 0.1, …, 1, V.
    pub cell_ocv_v: [f32; CELL_SOC_POINTS],
    /// Cell discharge resistance over SOC, Ω.
    pub cell_resistance_discharge_ohm: [f32; CELL_SOC_POINTS],
    /// Cell charge resistance over SOC, Ω.
    pub cell_resistance_charge_ohm: [f32; CELL_SOC_POINTS],
    /// Capacity of the cell whose resistance is tabulated, A·h.
    pub cell_capacity_ah: f32,
}

impl Default for Maps {
    fn default() -> Self {
        Self::vt642()
    }
}

/// Step of the SOC axis of the cell tables.
pub const CELL_SOC_STEP: f32 = 0.1;

/// Why a map is rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum MapRule {
    /// An axis is not finite or its step not positive.
    Axis,
    /// A value is not finite.
    NotFinite,
    /// A value must be positive (loss, resistance, voltage, capacity).
    NotPositive,
    /// The OCV must increase with SOC.
    NotIncreasing,
    /// The MG torque axis must start at 0.
    TorqueAxisStart,
}

impl Maps {
    /// The maps of the `vt642-hybrid` preset (generated, see module docs).
    pub const fn vt642() -> Self {
        vt642::VT642
    }

    /// Checks every table; names the field that breaks a rule.
    ///
    /// # Errors
    /// The field name and the rule broken.
    pub fn check(&self) -> Result<(), (&'static str, MapRule)> {
        for (n, a) in [
            ("maps.engine_speed_radps", &self.engine_speed_radps),
            ("maps.mg_speed_radps", &self.mg_speed_radps),
            ("maps.mg_torque_nm", &self.mg_torque_nm),
        ] {
            if !a.is_valid() {
                return Err((n, MapRule::Axis));
            }
        }
        if self.mg_torque_nm.first != 0.0 {
            return Err(("maps.mg_torque_nm", MapRule::TorqueAxisStart));
        }
        finite(
            "maps.engine_fuel_power_per_torque_wpnm",
            &self.engine_fuel_power_per_torque_wpnm,
        )?;
        finite(
            "maps.engine_fuel_power_at_zero_torque_w",
            &self.engine_fuel_power_at_zero_torque_w,
        )?;
        for row in self.mg_loss_w.iter() {
            positive("maps.mg_loss_w", row)?;
        }
        positive("maps.cell_ocv_v", &self.cell_ocv_v)?;
        let mut k = 0;
        while k + 1 < CELL_SOC_POINTS {
            if self.cell_ocv_v[k + 1] <= self.cell_ocv_v[k] {
                return Err(("maps.cell_ocv_v", MapRule::NotIncreasing));
            }
            k += 1;
        }
        positive(
            "maps.cell_resistance_discharge_ohm",
            &self.cell_resistance_discharge_ohm,
        )?;
        positive(
            "maps.cell_resistance_charge_ohm",
            &self.cell_resistance_charge_ohm,
        )?;
        positive("maps.cell_capacity_ah", &[self.cell_capacity_ah])?;
        Ok(())
    }

    /// `(k, b)` of the engine's fuel line at `speed_radps` (clamped to the
    /// axis): `P_fuel = k·M + b`, W/(N·m) and W.
    #[inline]
    pub fn engine_fuel_line(&self, speed_radps: f32) -> (f32, f32) {
        let a = &self.engine_speed_radps;
        let (i, t) = cell(a.first, 1.0 / a.step, ENGINE_SPEED_POINTS, speed_radps);
        let k = &self.engine_fuel_power_per_torque_wpnm;
        let b = &self.engine_fuel_power_at_zero_torque_w;
        (k[i] + (k[i + 1] - k[i]) * t, b[i] + (b[i + 1] - b[i]) * t)
    }

    /// Fuel power of one engine at brake torque `torque_nm` and speed, W
    /// (the map itself; the hot path uses [`crate::efficiency::EngineAtSpeed`]).
    pub fn engine_fuel_power_w(&self, speed_radps: f32, torque_nm: f32) -> f32 {
        let (k, b) = self.engine_fuel_line(speed_radps);
        k * torque_nm + b
    }

    /// The MG loss row at `speed_radps` (magnitude, clamped): losses at the
    /// torque nodes, W.
    pub fn mg_loss_row_w(&self, speed_radps: f32) -> [f32; MG_TORQUE_POINTS] {
        let a = &self.mg_speed_radps;
        let (i, t) = cell(a.first, 1.0 / a.step, MG_SPEED_POINTS, speed_radps);
        let mut y = [0.0f32; MG_TORQUE_POINTS];
        let mut j = 0;
        while j < MG_TORQUE_POINTS {
            let lo = self.mg_loss_w[i][j];
            y[j] = lo + (self.mg_loss_w[i + 1][j] - lo) * t;
            j += 1;
        }
        y
    }

    /// MG + inverter loss at a speed and torque magnitude (bilinear,
    /// clamped), W.
    pub fn mg_loss_at_w(&self, speed_radps: f32, torque_nm: f32) -> f32 {
        let row = self.mg_loss_row_w(speed_radps);
        let a = &self.mg_torque_nm;
        lerp_uniform(&row, a.first, 1.0 / a.step, libm::fabsf(torque_nm))
    }

    /// Cell OCV at `soc` (clamped), V.
    pub fn cell_ocv_at_v(&self, soc: f32) -> f32 {
        lerp_uniform(&self.cell_ocv_v, 0.0, 1.0 / CELL_SOC_STEP, soc)
    }

    /// `∫_0^soc U_cell(s) ds`, V (fraction of charge × volt), exact for the
    /// piecewise-linear table; `soc` clamped to 0..=1.
    pub fn cell_ocv_integral_v(&self, soc: f32) -> f32 {
        let (i, t) = cell(0.0, 1.0 / CELL_SOC_STEP, CELL_SOC_POINTS, soc);
        let y = &self.cell_ocv_v;
        let mut acc = 0.0f32;
        let mut k = 0;
        while k + 1 < CELL_SOC_POINTS {
            if k < i {
                acc += 0.5 * (y[k] + y[k + 1]) * CELL_SOC_STEP;
            }
            k += 1;
        }
        let ya = y[i];
        let yh = ya + (y[i + 1] - ya) * t;
        acc + 0.5 * (ya + yh) * (t * CELL_SOC_STEP)
    }

    /// Mean cell OCV over SOC 0..=1, V: `E_BAT^100 = n_ser · C · this`.
    pub fn cell_ocv_mean_v(&self) -> f32 {
        self.cell_ocv_integral_v(1.0)
    }
}

fn finite(name: &'static str, v: &[f32]) -> Result<(), (&'static str, MapRule)> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err((name, MapRule::NotFinite))
    }
}

fn positive(name: &'static str, v: &[f32]) -> Result<(), (&'static str, MapRule)> {
    finite(name, v)?;
    if v.iter().all(|&x| x > 0.0) {
        Ok(())
    } else {
        Err((name, MapRule::NotPositive))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_preset_maps_are_valid() {
        assert_eq!(Maps::vt642().check(), Ok(()));
    }

    #[test]
    fn ocv_integral_hand_values() {
        let mut m = Maps::vt642();
        m.cell_ocv_v = [
            3.200, 3.494, 3.575, 3.625, 3.655, 3.697, 3.768, 3.854, 3.937, 4.046, 4.187,
        ];
        // first interval: (3.2 + 3.494)/2 × 0.1 = 0.3347
        assert!((m.cell_ocv_integral_v(0.1) - 0.3347).abs() < 1e-5);
        // half of the first interval: U(0.05) = 3.347; (3.2+3.347)/2×0.05
        assert!((m.cell_ocv_integral_v(0.05) - 0.163_675).abs() < 1e-5);
        // whole table: trapezoid sum = 3.73445 V
        assert!((m.cell_ocv_mean_v() - 3.73445).abs() < 1e-4);
        assert_eq!(m.cell_ocv_integral_v(-1.0), 0.0);
        assert!((m.cell_ocv_integral_v(7.0) - m.cell_ocv_mean_v()).abs() < 1e-6);
    }

    #[test]
    fn fuel_line_is_linear_between_speed_nodes() {
        let m = Maps::vt642();
        let a = m.engine_speed_radps;
        let (k0, b0) = m.engine_fuel_line(a.at(3));
        let (k1, b1) = m.engine_fuel_line(a.at(4));
        let (k, b) = m.engine_fuel_line(0.25 * a.at(3) + 0.75 * a.at(4));
        assert!((k - (0.25 * k0 + 0.75 * k1)).abs() < 1e-3 * k.abs());
        assert!((b - (0.25 * b0 + 0.75 * b1)).abs() < 1e-3 * b.abs());
        assert_eq!(m.engine_fuel_power_w(a.at(3), 0.0), b0);
    }

    #[test]
    fn check_names_the_table() {
        let mut m = Maps::vt642();
        m.cell_ocv_v[4] = m.cell_ocv_v[3];
        assert_eq!(m.check(), Err(("maps.cell_ocv_v", MapRule::NotIncreasing)));
        let mut m = Maps::vt642();
        m.mg_loss_w[2][3] = f32::NAN;
        assert_eq!(m.check(), Err(("maps.mg_loss_w", MapRule::NotFinite)));
        let mut m = Maps::vt642();
        m.mg_torque_nm.first = 10.0;
        assert_eq!(
            m.check(),
            Err(("maps.mg_torque_nm", MapRule::TorqueAxisStart))
        );
    }
}
