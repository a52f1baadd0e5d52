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

use crate::check::positive_finite;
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
        positive_finite(&[
            ("max_input_torque_nm", self.max_input_torque_nm),
            ("max_input_power_w", self.max_input_power_w),
            ("input_inertia_kgm2", self.input_inertia_kgm2),
            ("max_input_speed_radps", self.max_input_speed_radps),
        ])?;
        Ok(())
    }
}

/// The gearbox's laws in the coupled step: shifts, input limits and traction
/// control, and eq. (6) with the differential.
impl GearboxConfig {
    /// Overall ratio `i_GR i_Dif` of `gear` with the differential ratio,
    /// `None` for neutral or a gear that does not exist.
    #[inline]
    pub fn total_ratio(&self, gear: u8, differential_ratio: f64) -> Option<f64> {
        self.ratio(gear).map(|r| r * differential_ratio)
    }

    /// The transmission control's answer to a gear request `requested` with
    /// `engaged` in: `(gear, overall ratio, refused)` at the vehicle speed
    /// `speed_mps`. A shift into a locked gear that would put the input above
    /// `max_input_speed_radps` is refused (the gear stays); a gear that does
    /// not exist means neutral (ratio 0); both are flagged.
    pub fn shift(
        &self,
        requested: u8,
        engaged: u8,
        speed_mps: f64,
        wheel_radius_m: f64,
        differential_ratio: f64,
    ) -> (u8, f64, bool) {
        let mut ratio = self.total_ratio(requested, differential_ratio);
        let mut refused = false;
        if let Some(rt) = ratio {
            if requested >= 2
                && requested != engaged
                && speed_mps * rt / wheel_radius_m > self.max_input_speed_radps
            {
                ratio = self.total_ratio(engaged, differential_ratio);
                refused = true;
            }
        }
        match ratio {
            Some(rt) if !refused => (requested, rt, false),
            Some(rt) => (engaged, rt, true),
            None => (0, 0.0, refused || requested != 0),
        }
    }

    /// Input torque limits `(driving, braking)`, magnitudes, N·m, at the
    /// input speed `speed_radps`: the gearbox's torque and power limits and,
    /// in a locked gear (2 and up), traction control ([`Traction`]).
    #[inline]
    pub fn input_torque_limits_nm(&self, gear: u8, speed_radps: f64, t: &Traction) -> (f64, f64) {
        self.input_torque_limits_with_nm(gear, speed_radps, t.wheel_torque_quotients())
    }

    /// [`GearboxConfig::input_torque_limits_nm`] with the traction's
    /// [`Traction::wheel_torque_quotients`] given (the same values).
    #[inline]
    pub fn input_torque_limits_with_nm(
        &self,
        gear: u8,
        speed_radps: f64,
        (drive_nm, brake_nm): (f64, f64),
    ) -> (f64, f64) {
        let lim = self
            .max_input_torque_nm
            .min(crate::shaft::torque_for_power_nm(
                self.max_input_power_w,
                speed_radps,
            ));
        if gear >= 2 {
            (lim.min(drive_nm), lim.min(brake_nm))
        } else {
            (lim, lim)
        }
    }

    /// Input power limits `(driving >= 0, braking <= 0)`, W, reported for the
    /// next step at the input speed `speed_radps` (floored as in
    /// [`crate::shaft`]): torque and power limits and the adhesion share as in
    /// [`GearboxConfig::input_torque_limits_nm`], in first gear through the
    /// converter's present torque ratio `converter_torque_ratio` (1 in the
    /// locked gears); none in neutral.
    pub fn input_power_limits_w(
        &self,
        gear: u8,
        speed_radps: f64,
        t: &Traction,
        converter_torque_ratio: f64,
    ) -> (f64, f64) {
        self.input_power_limits_with_w(
            gear,
            speed_radps,
            t,
            converter_torque_ratio,
            t.wheel_torque_quotients(),
        )
    }

    /// [`GearboxConfig::input_power_limits_w`] with the traction's
    /// [`Traction::wheel_torque_quotients`] given (the same values; the
    /// drive quotient is the adhesion torque itself when the converter's
    /// torque ratio is 1).
    #[inline]
    pub fn input_power_limits_with_w(
        &self,
        gear: u8,
        speed_radps: f64,
        t: &Traction,
        converter_torque_ratio: f64,
        (drive_nm, brake_nm): (f64, f64),
    ) -> (f64, f64) {
        if gear == 0 {
            return (0.0, 0.0);
        }
        let ws = crate::shaft::torque_speed_radps(speed_radps);
        let base = self.max_input_power_w.min(self.max_input_torque_nm * ws);
        // (i η)·1 is i η exactly: a torque ratio of 1 gives the drive quotient
        let m_adh = if converter_torque_ratio == 1.0 {
            drive_nm
        } else {
            let fr = t.force_share_n * t.wheel_radius_m;
            fr / (t.total_ratio * t.eta * converter_torque_ratio)
        };
        (base.min(m_adh * ws), -base.min(brake_nm * ws))
    }
}

/// Traction control of one unit: its share of the adhesion force reflected
/// to the gearbox input through the overall ratio and the driveline
/// efficiency (on the side of the power flow).
#[derive(Clone, Copy, Debug)]
pub struct Traction {
    /// The unit's share of the adhesion force, N.
    pub force_share_n: f64,
    /// Wheel radius, m.
    pub wheel_radius_m: f64,
    /// Overall ratio `i_GR i_Dif`.
    pub total_ratio: f64,
    /// Driveline efficiency `η_GR η_Dif`.
    pub eta: f64,
}

impl Traction {
    /// `(F r/(i η), F r η/i)`, N·m: the adhesion share as a gearbox input
    /// torque when driving and when braking (constant while the gear and the
    /// number of engaged units stay).
    #[inline]
    pub fn wheel_torque_quotients(&self) -> (f64, f64) {
        let fr = self.force_share_n * self.wheel_radius_m;
        (
            fr / (self.total_ratio * self.eta),
            fr * self.eta / self.total_ratio,
        )
    }

    /// [`Traction::wheel_torque_quotients`] through `memo`, which holds
    /// them for one gear and force share of a unit whose ratio and
    /// efficiency depend on the gear alone (the same values).
    #[inline]
    pub(crate) fn wheel_torque_quotients_memo(
        &self,
        gear: u8,
        memo: &mut Option<(u8, u64, (f64, f64))>,
    ) -> (f64, f64) {
        let key = self.force_share_n.to_bits();
        match *memo {
            Some((g, k, q)) if g == gear && k == key => q,
            _ => {
                let q = self.wheel_torque_quotients();
                *memo = Some((gear, key, q));
                q
            }
        }
    }
}

/// Cuts the input torques to the limits `(lim_drive, lim_brake)` of
/// [`GearboxConfig::input_torque_limits_nm`]: an excess when driving comes
/// off the MG's motor torque `mg_nm` first, then off the engine torque
/// `engine_nm` (which acts only with the clutch closed: `None` when open); an
/// excess when braking off the MG's generator torque. `engine_net_nm` is the
/// engine's net torque on the input (brake torque less its auxiliaries, 0
/// with the clutch open). Returns whether a limit cut.
#[inline]
pub fn cut_input_torques(
    (lim_drive, lim_brake): (f64, f64),
    engine_net_nm: f64,
    mg_nm: &mut f64,
    engine_nm: Option<&mut f64>,
) -> bool {
    let total = engine_net_nm + *mg_nm;
    if total > lim_drive {
        let mut excess = total - lim_drive;
        if *mg_nm > 0.0 {
            let d = excess.min(*mg_nm);
            *mg_nm -= d;
            excess -= d;
        }
        if let (true, Some(me)) = (excess > 0.0, engine_nm) {
            *me = (*me - excess).max(0.0);
        }
        true
    } else if total < -lim_brake && *mg_nm < 0.0 {
        let d = (-lim_brake - total).min(-*mg_nm);
        *mg_nm += d;
        true
    } else {
        false
    }
}

/// Wheel force of a gearbox-side torque `torque_nm` through the overall
/// ratio and the driveline efficiency `eta`, N (eqs. 2 and 6): `M i / r · η`
/// when the input drives, `M i / (r η)` when the wheels drive the input.
#[inline]
pub fn wheel_force_n(torque_nm: f64, total_ratio: f64, wheel_radius_m: f64, eta: f64) -> f64 {
    if torque_nm >= 0.0 {
        torque_nm * total_ratio / wheel_radius_m * eta
    } else {
        torque_nm * total_ratio / (wheel_radius_m * eta)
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
