//! Diesel engine (§3.1.2): fuel integral (eq. 3), shaft dynamics (eq. 4), idle
//! governor, full-load curve, start/stop.
//!
//! * Eq. (3): `FC = ∫ M_ICE ω_ICE bsfc dτ`. The map is stored as the fuel
//!   mass flow `ṁ(ω, M) = M ω bsfc(ω, M)` (kg/s) so that the consumption at
//!   zero brake torque (friction, idle) is representable; [`EngineConfig::bsfc_gpkwh`]
//!   gives the bsfc back.
//! * Eq. (4): `θ_ICE ω̇ = M_ICE − M_PTO − M_load` (the publication writes the
//!   PTO torque with its own sign, `M_PTO < 0`); the load is the clutch torque
//!   (or nothing with the clutch open).
//! * Idle governor: with the clutch open (or in converter/neutral) the engine
//!   holds at least its idle speed: `M = M_load + M_PTO + θ (ω_idle − ω)/τ_gov`,
//!   clamped to `[0, M_full_load]`.
//! * Engine power is **gross brake power** including the PTO, `>= 0`
//!   (pma-core `signals`): a running engine never absorbs power.
//!
//! Default data (DESIGN §5 public references): 390 kW at 1800 rpm; the fuel map
//! is the Willans line fitted to the public ADVISOR FC_CI330 map,
//! `P_fuel = a(n) P_b + b(n)`, `a` = 2.23 at 1200 rpm and 2.12 at 1800 rpm
//! (linear in speed), `b` = 17.9 and 44.8 kW scaled by 390/330 for the larger
//! engine (21.2 and 52.9 kW), and an assumed 10 kW at 600 rpm idle; best bsfc
//! ≈ 190 g/kWh at rated power (FC_CI330: 189.5 g/kWh).

use crate::table::{Table1, Table2};
use serde::{Deserialize, Serialize};

/// Revolutions per minute to rad/s.
pub const RPM: f64 = std::f64::consts::PI / 30.0;

/// Engine parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineConfig {
    /// Rated brake power, W (MTU 6H1800R85LP: 390 kW).
    pub rated_power_w: f64,
    /// Rated speed, rad/s (1800 rpm).
    pub rated_speed_radps: f64,
    /// Idle speed held by the governor, rad/s.
    pub idle_speed_radps: f64,
    /// Highest speed with fuel (governor cut-off), rad/s.
    pub max_speed_radps: f64,
    /// Crankshaft + flywheel inertia θ_ICE, kg·m².
    pub inertia_kgm2: f64,
    /// Idle-governor time constant, s.
    pub governor_time_constant_s: f64,
    /// Time from the start request to running at idle, s.
    pub start_time_s: f64,
    /// Full-load brake torque over speed: x rad/s, y N·m.
    pub full_load_torque: Table1,
    /// Fuel mass flow map: x speed rad/s, y brake torque N·m, z kg/s.
    pub fuel_map: Table2,
    /// Lower heating value H_u, J/kg.
    pub lower_heating_value_jpkg: f64,
    /// Fuel density, kg/L (for litres in reports).
    pub fuel_density_kgpl: f64,
}

impl EngineConfig {
    /// The 390 kW / 1800 rpm engine of Table 1 with the Willans-line fuel map
    /// described in the module doc.
    pub fn mtu_6h1800() -> Self {
        let rpm = [
            600.0, 800.0, 1000.0, 1200.0, 1400.0, 1600.0, 1800.0, 1900.0, 2000.0,
        ];
        let speeds: Vec<f64> = rpm.iter().map(|n| n * RPM).collect();
        let torque = [
            1100.0, 1600.0, 2100.0, 2400.0, 2450.0, 2300.0, 2069.0, 1750.0, 0.0,
        ];
        // b(n): friction/idle fuel power, W, through the two Willans points.
        let b_w = [
            10.0e3, 12.5e3, 16.0e3, 21.15e3, 29.0e3, 39.5e3, 52.95e3, 60.5e3, 68.5e3,
        ];
        let hu = 42.8e6;
        let torque_axis: Vec<f64> = (0..=11).map(|k| k as f64 * 250.0).collect();
        let z = rpm
            .iter()
            .zip(speeds.iter())
            .zip(b_w.iter())
            .map(|((n, w), b)| {
                let a = 2.23 - (n - 1200.0) * (0.11 / 600.0);
                torque_axis.iter().map(|m| (a * m * w + b) / hu).collect()
            })
            .collect();
        Self {
            rated_power_w: 390e3,
            rated_speed_radps: 1800.0 * RPM,
            idle_speed_radps: 600.0 * RPM,
            max_speed_radps: 1950.0 * RPM,
            inertia_kgm2: 3.0,
            governor_time_constant_s: 0.2,
            start_time_s: 1.0,
            full_load_torque: Table1::new(&speeds, &torque),
            fuel_map: Table2 {
                x: speeds,
                y: torque_axis,
                z,
            },
            lower_heating_value_jpkg: hu,
            fuel_density_kgpl: 0.835,
        }
    }

    /// Full-load brake torque at `speed_radps`, N·m (0 above the cut-off).
    #[inline]
    pub fn full_load_torque_nm(&self, speed_radps: f64) -> f64 {
        if speed_radps > self.max_speed_radps {
            0.0
        } else {
            self.full_load_torque.eval(speed_radps).max(0.0)
        }
    }

    /// Full-load brake power at `speed_radps`, W.
    #[inline]
    pub fn full_load_power_w(&self, speed_radps: f64) -> f64 {
        self.full_load_torque_nm(speed_radps) * speed_radps.max(0.0)
    }

    /// Fuel mass flow at a brake torque and speed, kg/s (eq. 3 integrand).
    #[inline]
    pub fn fuel_rate_kgps(&self, speed_radps: f64, torque_nm: f64) -> f64 {
        self.fuel_map.eval(speed_radps, torque_nm).max(0.0)
    }

    /// Brake-specific fuel consumption, g/kWh (∞ at zero power).
    pub fn bsfc_gpkwh(&self, speed_radps: f64, torque_nm: f64) -> f64 {
        let p_kw = torque_nm * speed_radps / 1e3;
        self.fuel_rate_kgps(speed_radps, torque_nm) * 1e3 * 3600.0 / p_kw
    }

    /// Checks every field (names the field and the rule).
    pub fn check(&self) -> Result<(), (String, String)> {
        let pos = [
            ("rated_power_w", self.rated_power_w),
            ("rated_speed_radps", self.rated_speed_radps),
            ("idle_speed_radps", self.idle_speed_radps),
            ("max_speed_radps", self.max_speed_radps),
            ("inertia_kgm2", self.inertia_kgm2),
            ("governor_time_constant_s", self.governor_time_constant_s),
            ("lower_heating_value_jpkg", self.lower_heating_value_jpkg),
            ("fuel_density_kgpl", self.fuel_density_kgpl),
        ];
        for (k, v) in pos {
            if !v.is_finite() || v <= 0.0 {
                return Err((k.into(), format!("must be finite and > 0 (got {v})")));
            }
        }
        if !self.start_time_s.is_finite() || self.start_time_s < 0.0 {
            return Err(("start_time_s".into(), "must be finite and >= 0".into()));
        }
        if self.idle_speed_radps >= self.max_speed_radps {
            return Err((
                "idle_speed_radps".into(),
                "must be below max_speed_radps".into(),
            ));
        }
        self.full_load_torque
            .check(0.0, 1e6)
            .map_err(|e| ("full_load_torque".to_string(), e))?;
        self.fuel_map
            .check(0.0, 10.0)
            .map_err(|e| ("fuel_map".to_string(), e))?;
        Ok(())
    }
}

/// Operating state of an engine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EngineState {
    /// Stopped (start/stop or never started).
    Off,
    /// Cranking: running at idle after the remaining time, s.
    Starting {
        /// Time left until the engine runs, s.
        remaining_s: f64,
    },
    /// Fuelled and turning.
    Running,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fuel_flow_at_one_map_point_by_hand() {
        // 1800 rpm, 1500 N·m: P_b = 1500·188.496 = 282.74 kW;
        // P_fuel = 2.12·282.74 + 52.95 = 652.37 kW; ṁ = P_fuel / 42.8 MJ/kg.
        let e = EngineConfig::mtu_6h1800();
        let w = 1800.0 * RPM;
        let pb = 1500.0 * w;
        let expected = (2.12 * pb + 52.95e3) / 42.8e6;
        assert!((e.fuel_rate_kgps(w, 1500.0) - expected).abs() < 1e-12);
        // ≈ 15.24 g/s and ≈ 194 g/kWh
        assert!((expected - 0.015243).abs() < 1e-5);
        let bsfc = e.bsfc_gpkwh(w, 1500.0);
        assert!((bsfc - 194.08).abs() < 0.1, "{bsfc}");
        // best point: rated power ≈ 190 g/kWh (FC_CI330 best 189.5)
        let b = e.bsfc_gpkwh(w, 2069.0);
        assert!((189.0..191.0).contains(&b), "{b}");
    }

    #[test]
    fn rated_power_at_rated_speed() {
        let e = EngineConfig::mtu_6h1800();
        let p = e.full_load_power_w(e.rated_speed_radps);
        assert!((p - 390e3).abs() < 0.5e3, "{p}");
        assert_eq!(e.full_load_power_w(2100.0 * RPM), 0.0);
    }
}
