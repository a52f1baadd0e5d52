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

use crate::check::positive_finite;
use crate::table::{LookupMemo, SegmentHint, Table1, Table2};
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

    /// [`EngineConfig::full_load_torque_nm`] through `memo`
    /// ([`Table1::eval_memo`]; the same value).
    #[inline]
    pub fn full_load_torque_near_nm(&self, speed_radps: f64, memo: &mut LookupMemo) -> f64 {
        if speed_radps > self.max_speed_radps {
            0.0
        } else {
            self.full_load_torque.eval_memo(speed_radps, memo).max(0.0)
        }
    }

    /// Full-load brake power at `speed_radps`, W.
    #[inline]
    pub fn full_load_power_w(&self, speed_radps: f64) -> f64 {
        self.full_load_torque_nm(speed_radps) * speed_radps.max(0.0)
    }

    /// [`EngineConfig::full_load_power_w`] through `memo` (the same value).
    #[inline]
    pub fn full_load_power_near_w(&self, speed_radps: f64, memo: &mut LookupMemo) -> f64 {
        self.full_load_torque_near_nm(speed_radps, memo) * speed_radps.max(0.0)
    }

    /// Fuel mass flow at a brake torque and speed, kg/s (eq. 3 integrand).
    #[inline]
    pub fn fuel_rate_kgps(&self, speed_radps: f64, torque_nm: f64) -> f64 {
        self.fuel_map.eval(speed_radps, torque_nm).max(0.0)
    }

    /// [`EngineConfig::fuel_rate_kgps`] searched from `hints` (the same value).
    #[inline]
    pub fn fuel_rate_near_kgps(
        &self,
        speed_radps: f64,
        torque_nm: f64,
        hints: &mut [SegmentHint; 2],
    ) -> f64 {
        self.fuel_map
            .eval_near(speed_radps, torque_nm, hints)
            .max(0.0)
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
        positive_finite(&pos)?;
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

impl EngineState {
    /// The state after a step of `dt_s` with the engine requested on
    /// (`on`) or off: a stopped engine starts (running at idle after
    /// `start_time_s`), a stop request stops it at once. `speed_radps` is set
    /// to idle when the start completes and to 0 on a stop.
    #[inline]
    pub fn commanded(self, e: &EngineConfig, on: bool, dt_s: f64, speed_radps: &mut f64) -> Self {
        let state = match (self, on) {
            (EngineState::Off, true) => EngineState::Starting {
                remaining_s: e.start_time_s,
            },
            (_, false) => {
                *speed_radps = 0.0;
                EngineState::Off
            }
            (s, true) => s,
        };
        if let EngineState::Starting { remaining_s } = state {
            let left = remaining_s - dt_s;
            if left <= 0.0 {
                *speed_radps = e.idle_speed_radps;
                return EngineState::Running;
            }
            return EngineState::Starting { remaining_s: left };
        }
        state
    }
}

/// The engine's governor: brake torque from the power demand, limited by the
/// full-load curve, and the idle governor of the module doc.
impl EngineConfig {
    /// Idle-governor torque need `M_load + θ (ω_idle − ω)/τ_gov`, N·m, for a
    /// shaft of inertia `inertia_kgm2` at `speed_radps` carrying `load_nm`.
    #[inline]
    fn idle_governor_need_nm(&self, speed_radps: f64, load_nm: f64, inertia_kgm2: f64) -> f64 {
        load_nm
            + inertia_kgm2 * (self.idle_speed_radps - speed_radps) / self.governor_time_constant_s
    }

    /// Clutch open: the engine alone on its idle governor against its
    /// auxiliary load `load_nm` (PTO, aux generator), within `[0, M_full_load]`, N·m.
    #[inline]
    pub fn idle_torque_nm(&self, speed_radps: f64, load_nm: f64) -> f64 {
        self.idle_torque_near_nm(speed_radps, load_nm, &mut LookupMemo::default())
    }

    /// [`EngineConfig::idle_torque_nm`] with the full-load curve read
    /// through `memo` (the same value).
    #[inline]
    pub fn idle_torque_near_nm(
        &self,
        speed_radps: f64,
        load_nm: f64,
        memo: &mut LookupMemo,
    ) -> f64 {
        let m_fl = self.full_load_torque_near_nm(speed_radps, memo);
        self.idle_governor_need_nm(speed_radps, load_nm, self.inertia_kgm2)
            .clamp(0.0, m_fl)
    }

    /// Clutch closed: the gross brake power demand `power_w` as torque at
    /// `speed_radps` within `[0, M_full_load]`, N·m, and whether the demand was
    /// above the full-load curve. With `idle_hold = Some((load_nm,
    /// shaft_inertia_kgm2))` (converter or neutral: nothing holds the shaft
    /// speed) the governor raises the torque below idle to hold the shared
    /// shaft (engine + `shaft_inertia_kgm2`) at idle against `load_nm`.
    #[inline]
    pub fn coupled_torque_nm(
        &self,
        speed_radps: f64,
        power_w: f64,
        idle_hold: Option<(f64, f64)>,
    ) -> (f64, bool) {
        self.coupled_torque_near_nm(speed_radps, power_w, idle_hold, &mut LookupMemo::default())
    }

    /// [`EngineConfig::coupled_torque_nm`] with the full-load curve read
    /// through `memo` (the same values).
    #[inline]
    pub fn coupled_torque_near_nm(
        &self,
        speed_radps: f64,
        power_w: f64,
        idle_hold: Option<(f64, f64)>,
        memo: &mut LookupMemo,
    ) -> (f64, bool) {
        let m_fl = self.full_load_torque_near_nm(speed_radps, memo);
        let req = crate::shaft::torque_for_power_nm(power_w, speed_radps);
        let saturated = req > m_fl * (1.0 + 1e-9) + 1e-6;
        let mut m = req.clamp(0.0, m_fl);
        if let Some((load_nm, shaft_inertia_kgm2)) = idle_hold {
            if speed_radps < self.idle_speed_radps {
                let j = shaft_inertia_kgm2 + self.inertia_kgm2;
                m = m.max(
                    self.idle_governor_need_nm(speed_radps, load_nm, j)
                        .min(m_fl),
                );
            }
        }
        (m, saturated)
    }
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
