//! Six-speed automatic gearbox (§3.1.3, eqs. 5, 6).
//!
//! Eq. (5): `M_GR = M_ICE + M_PTO + M_MG` (PTO torque negative in the
//! publication's sign; here `M_ICE − M_PTO + M_MG`). Eq. (6):
//! `M_GR,out = η_GR i_GR M_GR` when the input drives; when the wheels drive
//! the input (braking) the efficiency is on the other side,
//! `M_GR,out = i_GR M_GR / η_GR`. Gear 1 runs through the hydrodynamic torque
//! converter ([`crate::torque_converter`]); gears 2–6 are locked up.
//!
//! **Ratios** (ZF EcoLife: 6 gears, spread 5.47; individual ratios not
//! public): 4.4854, 3.1916, 2.2710, 1.6159, 1.1498, 0.8200, a geometric
//! progression with step 5.47^(1/5) = 1.4054. Why: top gear 0.82 puts 120
//! km/h at 1778 rpm, just below the 1800 rpm rated speed (full power at top
//! speed, DESIGN §5); a constant step makes every upshift at 1800 rpm land at
//! 1281 rpm, on the engine's torque plateau, so full-load acceleration never
//! leaves the 1280–1800 rpm band. Efficiency η_GR = 0.97 (constant, as in the
//! publication).
//!
//! A shift into a locked gear that would put the input above
//! `max_input_speed_radps` is refused (the gear stays, flagged as invalid).
//!
//! Limits: input torque 3,500 N·m and input power 650 kW (assumed; above the
//! 390 kW engine plus 300 kW MG overload only at the adhesion limit the
//! vehicle's traction control cuts in first).

use serde::{Deserialize, Serialize};

/// Gearbox parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearboxConfig {
    /// Gear ratios i_GR of gears 1..=n (input speed / output speed), decreasing.
    pub ratios: Vec<f64>,
    /// Constant efficiency η_GR, (0, 1].
    pub efficiency: f64,
    /// Largest input torque magnitude, N·m.
    pub max_input_torque_nm: f64,
    /// Largest input power magnitude, W.
    pub max_input_power_w: f64,
    /// Inertia of the input shaft and the converter impeller, kg·m².
    pub input_inertia_kgm2: f64,
    /// Highest input speed a shift may produce, rad/s: the transmission
    /// control refuses a shift into a locked gear above it (2400 rpm, the MG's
    /// maximum speed).
    pub max_input_speed_radps: f64,
}

impl GearboxConfig {
    /// The documented EcoLife-like ratios (module doc).
    pub fn ecolife() -> Self {
        let step = 5.47_f64.powf(0.2);
        let top = 0.82;
        let ratios = (0..6).map(|k| top * step.powi(5 - k)).collect();
        Self {
            ratios,
            efficiency: 0.97,
            max_input_torque_nm: 3500.0,
            max_input_power_w: 650e3,
            input_inertia_kgm2: 0.8,
            max_input_speed_radps: 2400.0 * crate::engine::RPM,
        }
    }

    /// Number of forward gears.
    pub fn gears(&self) -> u8 {
        self.ratios.len() as u8
    }

    /// Ratio of `gear` (1-based), `None` for neutral or a gear that does not exist.
    #[inline]
    pub fn ratio(&self, gear: u8) -> Option<f64> {
        if gear == 0 {
            None
        } else {
            self.ratios.get(gear as usize - 1).copied()
        }
    }

    /// Checks the fields.
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.ratios.is_empty() || self.ratios.len() > 16 {
            return Err(("ratios".into(), "needs 1 to 16 gears".into()));
        }
        for (k, r) in self.ratios.iter().enumerate() {
            if !r.is_finite() || *r <= 0.0 {
                return Err((
                    "ratios".into(),
                    format!("ratio of gear {} must be finite and > 0", k + 1),
                ));
            }
            if k > 0 && *r >= self.ratios[k - 1] {
                return Err((
                    "ratios".into(),
                    format!("ratio of gear {} must be below gear {}", k + 1, k),
                ));
            }
        }
        let e = self.efficiency;
        if !e.is_finite() || e <= 0.0 || e > 1.0 {
            return Err(("efficiency".into(), format!("must be in (0, 1] (got {e})")));
        }
        for (k, v) in [
            ("max_input_torque_nm", self.max_input_torque_nm),
            ("max_input_power_w", self.max_input_power_w),
            ("input_inertia_kgm2", self.input_inertia_kgm2),
            ("max_input_speed_radps", self.max_input_speed_radps),
        ] {
            if !v.is_finite() || v <= 0.0 {
                return Err((k.into(), format!("must be finite and > 0 (got {v})")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_and_top_speed() {
        let g = GearboxConfig::ecolife();
        let spread = g.ratios[0] / g.ratios[5];
        assert!((spread - 5.47).abs() < 1e-9);
        // 120 km/h in 6th: ω_in = v i_GR i_Dif / r
        let w = 120.0 / 3.6 * g.ratios[5] * 2.59 / 0.38;
        let rpm = w / crate::engine::RPM;
        assert!((1770.0..1800.0).contains(&rpm), "{rpm}");
    }
}
