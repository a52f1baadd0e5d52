//! Permanent-magnet motor/generator with its inverter (§3.1.4, eqs. 9–11).
//!
//! * Loss map (MG and inverter together): electric loss power over shaft
//!   speed and torque magnitude, the same law in both quadrants:
//!   `Pe = P + P_loss(ω, |M|)` (motor: `P/η`; generator, `P < 0`: `P·η`,
//!   pma-core `signals`). The controller reads the same map
//!   (pma-core `maps`).
//! * Thermal model, eq. (9): `m'c dT/dt = Q̇_Loss + Q̇_Cooling`, eq. (11):
//!   `Q̇_Cooling = α_w A' (T_Coolant − T)`. Eq. (10) writes the loss as
//!   `(1 − η) P_MG`; we use the exact loss `|Pe − P_mech|` (it is what the
//!   ledger books; physics wins, the two differ by a factor η in motor mode).
//! * Limits: continuous torque `T_c = P_rated/ω_rated` below the rated speed
//!   and continuous power `P_rated` above it, times the overload factor 1.5
//!   while the winding is below the overload threshold. Once the threshold is
//!   reached the MG is **derated** to its continuous rating until it has cooled
//!   `overload_hysteresis_k` below the threshold; above `derate_start_k` the
//!   continuous rating falls linearly to zero at `derate_zero_k`.
//!
//! Thermal parameters (chosen to meet §3.1.4's rule "steady state at rated
//! continuous power"): coolant 338.15 K (65 °C); steady state at 200 kW /
//! 1600 rpm at 423.15 K (150 °C), hence `α_w A' = Q̇_Loss(rated)/85 K`; a
//! heating time constant `m'c/(α_w A')` of 600 s; overload threshold 433.15 K
//! (160 °C), hysteresis 15 K, derating from 443.15 K to zero at 463.15 K.
//!
//! The default loss map (generic, after DESIGN §5: ADVISOR MC_PM100_UQM peaks
//! at ≈ 94 %, NREL FASTSim large motors 0.83 at light load rising to 0.94 at
//! 40–60 % load) is sampled from a loss model of machine plus inverter,
//! `P_loss = P_0 + k_ω ω + k_ωω ω² + k_T T²` with `P_0` = 1.5 kW, `k_ω` = 5
//! W·s, `k_ωω` = 0.06 W·s², `k_T` = 0.005 W/(N·m)², on a uniform 9 × 9 grid
//! (0..=2400 rpm, 0..=1.5 × the continuous torque); the table is what the
//! plant interpolates (bilinear, clamped).

use crate::check::positive_finite;
use crate::table::{SegmentHint, Table2};
use serde::{Deserialize, Serialize};

/// MG parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorGeneratorConfig {
    /// Rated continuous mechanical power, W (Table 1: 200 kW).
    pub rated_power_w: f64,
    /// Rated speed (corner of the constant-torque range), rad/s (1600 rpm).
    pub rated_speed_radps: f64,
    /// Largest speed, rad/s; no torque above it.
    pub max_speed_radps: f64,
    /// Overload factor on torque and power while below the threshold (1.5).
    pub overload_factor: f64,
    /// Rotor inertia, kg·m².
    pub inertia_kgm2: f64,
    /// Electric loss power of MG + inverter, both quadrants: x shaft speed
    /// magnitude rad/s, y torque magnitude N·m, z W (> 0).
    pub loss_map: Table2,
    /// Heat capacity m'c of eq. (9), J/K.
    pub heat_capacity_jpk: f64,
    /// Cooling conductance α_w A' of eq. (11), W/K.
    pub cooling_conductance_wpk: f64,
    /// Coolant temperature T_Coolant, K.
    pub coolant_temperature_k: f64,
    /// Winding temperature at the start, K.
    pub initial_temperature_k: f64,
    /// Temperature at which the overload mode is switched off, K.
    pub overload_threshold_k: f64,
    /// Cooling below the threshold needed to re-enable the overload, K.
    pub overload_hysteresis_k: f64,
    /// Temperature where the continuous rating starts to fall, K.
    pub derate_start_k: f64,
    /// Temperature where no torque is left, K.
    pub derate_zero_k: f64,
}

/// Loss model of machine + inverter used to generate the default maps, W.
fn loss_model_w(speed_radps: f64, torque_nm: f64) -> f64 {
    1.5e3 + 5.0 * speed_radps + 0.06 * speed_radps * speed_radps + 0.005 * torque_nm * torque_nm
}

impl MotorGeneratorConfig {
    /// 200 kW / 1600 rpm permanent-magnet MG of Table 1 (module doc).
    pub fn pm_200kw() -> Self {
        let rpm = crate::engine::RPM;
        let rated_speed = 1600.0 * rpm;
        let rated_power = 200e3;
        let t_c = rated_power / rated_speed;
        let max_speed = 2400.0 * rpm;
        let speeds: Vec<f64> = (0..9).map(|i| i as f64 * max_speed / 8.0).collect();
        let torques: Vec<f64> = (0..9).map(|j| j as f64 * 1.5 * t_c / 8.0).collect();
        let z = speeds
            .iter()
            .map(|w| torques.iter().map(|t| loss_model_w(*w, *t)).collect())
            .collect();
        let loss_map = Table2 {
            x: speeds,
            y: torques,
            z,
        };
        // loss at the rated point from the interpolated map
        let q_rated = loss_map.eval(rated_speed, t_c);
        let coolant = 338.15;
        let steady = 423.15;
        let g = q_rated / (steady - coolant);
        Self {
            rated_power_w: rated_power,
            rated_speed_radps: rated_speed,
            max_speed_radps: max_speed,
            overload_factor: 1.5,
            inertia_kgm2: 1.2,
            loss_map,
            heat_capacity_jpk: g * 600.0,
            cooling_conductance_wpk: g,
            coolant_temperature_k: coolant,
            initial_temperature_k: coolant,
            overload_threshold_k: 433.15,
            overload_hysteresis_k: 15.0,
            derate_start_k: 443.15,
            derate_zero_k: 463.15,
        }
    }

    /// Continuous torque `P_rated/ω_rated`, N·m.
    #[inline]
    pub fn continuous_torque_nm(&self) -> f64 {
        self.rated_power_w / self.rated_speed_radps
    }

    /// Electric loss power of MG + inverter at a speed and torque (either
    /// sign), W.
    #[inline]
    pub fn loss_w(&self, speed_radps: f64, torque_nm: f64) -> f64 {
        self.loss_map.eval(speed_radps.abs(), torque_nm.abs())
    }

    /// Electric power drawn from the DC link for a mechanical power at a
    /// speed, W: `P + P_loss` (motor `P/η`, generator `P·η`); 0 with no
    /// torque or no speed (inverter off).
    #[inline]
    pub fn electric_power_w(&self, speed_radps: f64, mech_power_w: f64) -> f64 {
        if mech_power_w == 0.0 || speed_radps <= 0.0 {
            return 0.0;
        }
        mech_power_w + self.loss_w(speed_radps, mech_power_w / speed_radps)
    }

    /// [`MotorGeneratorConfig::electric_power_w`] with the loss map searched
    /// from `hints` (the same value).
    #[inline]
    pub fn electric_power_near_w(
        &self,
        speed_radps: f64,
        mech_power_w: f64,
        hints: &mut [SegmentHint; 2],
    ) -> f64 {
        if mech_power_w == 0.0 || speed_radps <= 0.0 {
            return 0.0;
        }
        let torque_nm = mech_power_w / speed_radps;
        mech_power_w
            + self
                .loss_map
                .eval_near(speed_radps.abs(), torque_nm.abs(), hints)
    }

    /// Motor-mode efficiency `P/(P + P_loss)` at a speed and torque, -.
    pub fn motor_efficiency(&self, speed_radps: f64, torque_nm: f64) -> f64 {
        let p = speed_radps * torque_nm.abs();
        p / (p + self.loss_w(speed_radps, torque_nm))
    }

    /// Checks the fields.
    pub fn check(&self) -> Result<(), (String, String)> {
        positive_finite(&[
            ("rated_power_w", self.rated_power_w),
            ("rated_speed_radps", self.rated_speed_radps),
            ("max_speed_radps", self.max_speed_radps),
            ("inertia_kgm2", self.inertia_kgm2),
            ("heat_capacity_jpk", self.heat_capacity_jpk),
            ("cooling_conductance_wpk", self.cooling_conductance_wpk),
            ("coolant_temperature_k", self.coolant_temperature_k),
            ("initial_temperature_k", self.initial_temperature_k),
            ("overload_threshold_k", self.overload_threshold_k),
            ("derate_start_k", self.derate_start_k),
            ("derate_zero_k", self.derate_zero_k),
        ])?;
        if !self.overload_factor.is_finite() || self.overload_factor < 1.0 {
            return Err(("overload_factor".into(), "must be finite and >= 1".into()));
        }
        if !self.overload_hysteresis_k.is_finite() || self.overload_hysteresis_k < 0.0 {
            return Err((
                "overload_hysteresis_k".into(),
                "must be finite and >= 0".into(),
            ));
        }
        if self.max_speed_radps <= self.rated_speed_radps {
            return Err((
                "max_speed_radps".into(),
                "must be above rated_speed_radps".into(),
            ));
        }
        if !(self.coolant_temperature_k < self.overload_threshold_k
            && self.overload_threshold_k <= self.derate_start_k
            && self.derate_start_k < self.derate_zero_k)
        {
            return Err((
                "overload_threshold_k".into(),
                "temperatures must satisfy coolant < overload threshold <= derate start < derate zero".into(),
            ));
        }
        self.loss_map
            .check(f64::MIN_POSITIVE, 1e7)
            .map_err(|e| ("loss_map".to_string(), e))?;
        Ok(())
    }
}

/// Thermal state and present limits of one MG.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MgThermal {
    /// Winding temperature T, K.
    pub temperature_k: f64,
    /// Overload switched off (derated to the continuous rating or below).
    pub derated: bool,
}

impl MgThermal {
    /// Initial state.
    pub fn new(cfg: &MotorGeneratorConfig) -> Self {
        Self {
            temperature_k: cfg.initial_temperature_k,
            derated: false,
        }
    }

    /// Factor on the continuous rating that is available now: the overload
    /// factor, 1 when derated, falling to 0 above `derate_start_k`.
    #[inline]
    pub fn rating_factor(&self, cfg: &MotorGeneratorConfig) -> f64 {
        let base = if self.derated {
            1.0
        } else {
            cfg.overload_factor
        };
        if self.temperature_k <= cfg.derate_start_k {
            base
        } else {
            let f =
                (cfg.derate_zero_k - self.temperature_k) / (cfg.derate_zero_k - cfg.derate_start_k);
            base.min(f.clamp(0.0, 1.0))
        }
    }

    /// Largest torque magnitude available at a speed now, N·m (both quadrants).
    #[inline]
    pub fn max_torque_nm(&self, cfg: &MotorGeneratorConfig, speed_radps: f64) -> f64 {
        let w = speed_radps.abs();
        if w > cfg.max_speed_radps {
            return 0.0;
        }
        let f = self.rating_factor(cfg);
        let t_c = cfg.continuous_torque_nm();
        if w <= cfg.rated_speed_radps {
            f * t_c
        } else {
            f * cfg.rated_power_w / w
        }
    }

    /// Largest mechanical power magnitude available at a speed now, W.
    #[inline]
    pub fn max_power_w(&self, cfg: &MotorGeneratorConfig, speed_radps: f64) -> f64 {
        self.max_torque_nm(cfg, speed_radps) * speed_radps.abs()
    }

    /// Advances eq. (9) by `dt_s` with a loss heat flow `loss_w` (exact
    /// solution of the linear first-order ODE over the step), then updates the
    /// overload/derating state.
    #[inline]
    pub fn step(&mut self, cfg: &MotorGeneratorConfig, loss_w: f64, dt_s: f64) {
        let decay = Self::decay_exponent(cfg, dt_s).exp();
        self.step_decayed(cfg, loss_w, decay);
    }

    /// The exponent `−Δt α_w A'/m'c` of the decay over a step of `dt_s`
    /// ([`MgThermal::step`] decays by its `exp`).
    #[inline]
    pub fn decay_exponent(cfg: &MotorGeneratorConfig, dt_s: f64) -> f64 {
        -dt_s * cfg.cooling_conductance_wpk / cfg.heat_capacity_jpk
    }

    /// [`MgThermal::step`] with the decay `e^(−Δt α_w A'/m'c)` given (the
    /// same for every step of one period and conductance: the caller may
    /// keep it, [`MgThermal::decay_exponent`]).
    #[inline]
    pub fn step_decayed(&mut self, cfg: &MotorGeneratorConfig, loss_w: f64, decay: f64) {
        let g = cfg.cooling_conductance_wpk;
        let t_inf = cfg.coolant_temperature_k + loss_w / g;
        self.temperature_k = t_inf + (self.temperature_k - t_inf) * decay;
        if self.temperature_k >= cfg.overload_threshold_k {
            self.derated = true;
        } else if self.temperature_k <= cfg.overload_threshold_k - cfg.overload_hysteresis_k {
            self.derated = false;
        }
    }
}

/// The MG's torque limit applied to a power command.
impl MgThermal {
    /// The torque for a mechanical power command `power_w` at `speed_radps`
    /// (converted at the speed floor of [`crate::shaft`]), limited to the
    /// present maximum torque in both quadrants, N·m, and whether the command
    /// was beyond it.
    #[inline]
    pub fn torque_for_power_nm(
        &self,
        cfg: &MotorGeneratorConfig,
        power_w: f64,
        speed_radps: f64,
    ) -> (f64, bool) {
        let tmax = self.max_torque_nm(cfg, speed_radps);
        let req = crate::shaft::torque_for_power_nm(power_w, speed_radps);
        let saturated = req.abs() > tmax * (1.0 + 1e-9) + 1e-6;
        (req.clamp(-tmax, tmax), saturated)
    }

    /// Largest power command magnitude the MG follows in full now, W: the
    /// torque limit times the speed floored as in [`crate::shaft`] (a
    /// standing shaft reports its torque limit × 1 rad/s).
    #[inline]
    pub fn max_command_power_w(&self, cfg: &MotorGeneratorConfig, speed_radps: f64) -> f64 {
        self.max_torque_nm(cfg, speed_radps) * crate::shaft::torque_speed_radps(speed_radps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn efficiency_shape_matches_public_figures() {
        let c = MotorGeneratorConfig::pm_200kw();
        let w = c.rated_speed_radps;
        let tc = c.continuous_torque_nm();
        let peak = c.motor_efficiency(w, 0.5 * tc);
        assert!((0.93..0.96).contains(&peak), "{peak}");
        let rated = c.motor_efficiency(w, tc);
        assert!((0.93..0.96).contains(&rated), "{rated}");
        let light = c.motor_efficiency(w, 0.1 * tc);
        assert!((0.78..0.90).contains(&light), "{light}");
        // generator: Pe = P·η less than |P|
        let pe = c.electric_power_w(w, -100e3);
        assert!(pe > -100e3 && pe < -90e3);
        let pm = c.electric_power_w(w, 100e3);
        assert!(pm > 100e3 && pm < 110e3);
    }

    #[test]
    fn steady_state_at_rated_continuous_power() {
        let c = MotorGeneratorConfig::pm_200kw();
        let eta = c.motor_efficiency(c.rated_speed_radps, c.continuous_torque_nm());
        let loss = 200e3 / eta - 200e3;
        let mut th = MgThermal::new(&c);
        for _ in 0..30_000 {
            th.step(&c, loss, 1.0);
        }
        assert!((th.temperature_k - 423.15).abs() < 1e-6);
        assert!(!th.derated, "continuous rating never derates");
    }

    #[test]
    fn time_to_threshold_at_overload_closed_form() {
        // Start hot at the rated steady state (423.15 K), run at 1.5 × rated
        // torque at rated speed (300 kW). Closed form of eq. (9):
        // T(t) = T∞ + (T0 − T∞) e^(−t/τ), τ = m'c/(α_w A'),
        // T∞ = T_cool + Q/(α_w A')  ⇒  t = τ ln((T∞ − T0)/(T∞ − T_thr)).
        let c = MotorGeneratorConfig::pm_200kw();
        let w = c.rated_speed_radps;
        let t = 1.5 * c.continuous_torque_nm();
        let p = t * w;
        let loss = c.electric_power_w(w, p) - p;
        let g = c.cooling_conductance_wpk;
        let tau = c.heat_capacity_jpk / g;
        assert!((tau - 600.0).abs() < 1e-9);
        let t_inf = c.coolant_temperature_k + loss / g;
        let t0 = 423.15;
        let t_hand = tau * ((t_inf - t0) / (t_inf - c.overload_threshold_k)).ln();
        let mut th = MgThermal {
            temperature_k: t0,
            derated: false,
        };
        let dt = 0.01;
        let mut time = 0.0;
        while !th.derated {
            assert!(
                th.max_power_w(&c, w) > 299e3,
                "overload available until the threshold"
            );
            th.step(&c, loss, dt);
            time += dt;
            assert!(time < 1e4);
        }
        assert!(
            (time - t_hand).abs() <= dt + 1e-9,
            "sim {time} s vs closed form {t_hand} s"
        );
        // after the threshold: continuous rating only
        eprintln!("MG at 1.5 x rated from 423.15 K: threshold after {t_hand:.1} s (closed form), {time:.2} s simulated; loss {loss:.0} W");
        assert!((th.max_power_w(&c, w) - 200e3).abs() < 1e-6);
        assert!((40.0..400.0).contains(&t_hand), "{t_hand}");
    }
}
