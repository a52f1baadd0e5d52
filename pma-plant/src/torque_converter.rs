//! Hydrodynamic torque converter in first gear (§3.1.3, eqs. 7, 8).
//!
//! Eq. (7): `M_Imp = (ω_Imp / K_HTC)²`, `K_HTC = f1(ω_Turb/ω_Imp)`;
//! eq. (8): `M_Turb = i_HTC M_Imp`, `i_HTC = f2(ω_Turb/ω_Imp)`.
//!
//! Tables (DESIGN §5, ADVISOR TX_ZF5HP590AT / Allison TC-419): torque ratio
//! 2.02 at stall, 1.88 at ν = 0.1, 1.60 at 0.3, 1.32 at 0.55, 1.04 at 0.85, 1.0
//! from 0.9; capacity factor 5.76 rad/s/√(N·m) at stall. The rest of the
//! capacity curve is not public; we use the usual shape (flat up to ν ≈ 0.6,
//! rising steeply towards the coupling point): 5.76, 5.78, 5.85, 6.0, 6.3,
//! 7.3, 8.5, 12, 22 at ν = 0, 0.1, 0.3, 0.55, 0.7, 0.85, 0.9, 0.95, 0.98.
//! Between the last table point and ν = 1 the impeller torque fades linearly to
//! zero (no torque at synchronous speed, instead of an infinite K).
//!
//! Overrun (ν > 1, the wheels drive the input): the flow reverses; we use the
//! same capacity with the roles swapped, `M = −(ω_Turb / K(1/ν))²` on both
//! shafts (torque ratio 1). Documented simplification.

use crate::table::{SegmentHint, Table1};
use serde::{Deserialize, Serialize};

/// Where the speed ratio lay last on the converter's two tables
/// ([`TorqueConverterConfig::torques_near_nm`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ConverterHints {
    /// On the capacity-factor axis.
    pub capacity: SegmentHint,
    /// On the torque-ratio axis.
    pub torque_ratio: SegmentHint,
}

/// Torque converter parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueConverterConfig {
    /// Capacity factor K over speed ratio ν = ω_Turb/ω_Imp: x –, y rad/s/√(N·m).
    pub capacity_factor: Table1,
    /// Torque ratio i_HTC over speed ratio: x –, y –.
    pub torque_ratio: Table1,
}

impl TorqueConverterConfig {
    /// The DESIGN §5 tables (module doc).
    pub fn tc419() -> Self {
        Self {
            capacity_factor: Table1::new(
                &[0.0, 0.1, 0.3, 0.55, 0.7, 0.85, 0.9, 0.95, 0.98],
                &[5.76, 5.78, 5.85, 6.0, 6.3, 7.3, 8.5, 12.0, 22.0],
            ),
            torque_ratio: Table1::new(
                &[0.0, 0.1, 0.3, 0.55, 0.85, 0.9, 1.0],
                &[2.02, 1.88, 1.60, 1.32, 1.04, 1.0, 1.0],
            ),
        }
    }

    /// Impeller and turbine torques `(M_Imp, M_Turb)`, N·m, at the impeller
    /// (input) and turbine speeds, rad/s (eqs. 7, 8; overrun as in the module
    /// doc). Both speeds are `>= 0`.
    #[inline]
    pub fn torques_nm(&self, impeller_radps: f64, turbine_radps: f64) -> (f64, f64) {
        self.torques_near_nm(
            impeller_radps,
            turbine_radps,
            &mut ConverterHints::default(),
        )
    }

    /// [`TorqueConverterConfig::torques_nm`] with the table searches started
    /// from the segments of the last call through `hints` (the same values,
    /// bit for bit; cheaper while the speed ratio moves little, e.g. in a
    /// bisection).
    #[inline]
    pub fn torques_near_nm(
        &self,
        impeller_radps: f64,
        turbine_radps: f64,
        hints: &mut ConverterHints,
    ) -> (f64, f64) {
        let wi = impeller_radps.max(0.0);
        let wt = turbine_radps.max(0.0);
        if wi <= 0.0 && wt <= 0.0 {
            return (0.0, 0.0);
        }
        if wt <= wi {
            let nu = wt / wi;
            let m_imp = self.capacity_torque_nm(wi, nu, &mut hints.capacity);
            (
                m_imp,
                self.torque_ratio.eval_near(nu, &mut hints.torque_ratio) * m_imp,
            )
        } else {
            let m = self.capacity_torque_nm(wt, wi / wt, &mut hints.capacity);
            (-m, -m)
        }
    }

    /// Eq. (7) on the driving shaft: `(ω / K(ν))²` at that shaft's speed
    /// `driving_radps` and the speed ratio `nu <= 1` (driven over driving),
    /// faded linearly to zero between the last capacity point and ν = 1, N·m.
    #[inline]
    fn capacity_torque_nm(&self, driving_radps: f64, nu: f64, hint: &mut SegmentHint) -> f64 {
        let last = *self.capacity_factor.x.last().unwrap_or(&1.0);
        let k = self.capacity_factor.eval_near(nu, hint);
        let mut m = (driving_radps / k) * (driving_radps / k);
        if nu > last && last < 1.0 {
            m *= (1.0 - nu) / (1.0 - last);
        }
        m
    }

    /// Checks the tables: speed-ratio axes within [0, 1], K > 0, torque ratio ≥ 1.
    pub fn check(&self) -> Result<(), (String, String)> {
        self.capacity_factor
            .check(0.1, 1e4)
            .map_err(|e| ("capacity_factor".to_string(), e))?;
        self.torque_ratio
            .check(1.0, 10.0)
            .map_err(|e| ("torque_ratio".to_string(), e))?;
        for (name, t) in [
            ("capacity_factor", &self.capacity_factor),
            ("torque_ratio", &self.torque_ratio),
        ] {
            if t.x[0] != 0.0 || *t.x.last().unwrap_or(&2.0) > 1.0 {
                return Err((
                    name.into(),
                    "speed-ratio axis must start at 0 and end at or below 1".into(),
                ));
            }
        }
        Ok(())
    }
}

/// The converter shaft in the coupled step and its inverse for planning.
impl TorqueConverterConfig {
    /// One semi-implicit step of the converter shaft (eq. 4 against eq. 7):
    /// the impeller torque `m_imp_nm` at the present impeller speed
    /// `impeller_radps` is linearised in the impeller speed,
    /// `M(ω1) ≈ M(ω0) + s (ω1 − ω0)` (slope `s >= 0` by a finite difference),
    /// which is stable at any step `h_s`. `input_nm` drives a shaft of inertia
    /// `inertia_kgm2`; the turbine turns at `turbine_radps` with the turbine
    /// torque `m_turb_nm`. Returns the new impeller speed and the impeller and
    /// turbine torques over the step (the torque ratio kept).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn semi_implicit_step(
        &self,
        impeller_radps: f64,
        turbine_radps: f64,
        m_imp_nm: f64,
        m_turb_nm: f64,
        input_nm: f64,
        inertia_kgm2: f64,
        h_s: f64,
    ) -> (f64, f64, f64) {
        let ws0 = impeller_radps;
        let d = (0.01 * ws0).max(0.1);
        let (mi_d, _) = self.torques_nm(ws0 + d, turbine_radps);
        let slope = ((mi_d - m_imp_nm) / d).max(0.0);
        let w1 = ws0 + h_s * (input_nm - m_imp_nm) / (inertia_kgm2 + h_s * slope);
        let m_eff = m_imp_nm + slope * (w1 - ws0);
        let tr = if m_imp_nm != 0.0 {
            m_turb_nm / m_imp_nm
        } else {
            1.0
        };
        (w1, m_eff, tr * m_eff)
    }

    /// Impeller power, W, at the equilibrium impeller speed that gives the
    /// turbine torque `turbine_nm` at the turbine speed `turbine_radps`, the
    /// impeller at most at `max_impeller_radps`. At stall
    /// `ω_I = K(0) √(M_T / TR(0))`; else the speed ratio ν by 24 halvings
    /// ([`crate::bisection`]) of `M_Turb(ν) = TR(ν) (ω_T / (ν K(ν)))²`, which
    /// falls with ν; a torque not reachable below the largest impeller speed
    /// gives the power at that speed.
    pub fn impeller_power_for_turbine_torque_w(
        &self,
        turbine_radps: f64,
        turbine_nm: f64,
        max_impeller_radps: f64,
    ) -> f64 {
        let mut none = f64::NAN;
        self.impeller_power_for_turbine_torque_near_w(
            turbine_radps,
            turbine_nm,
            max_impeller_radps,
            &mut none,
        )
    }

    /// [`TorqueConverterConfig::impeller_power_for_turbine_torque_w`], the
    /// same value bit for bit, with the speed ratio of the last solution in
    /// `last_nu` (NaN: none; updated): near it a few secant steps locate the
    /// root and a window of ±1e-8 around it, checked at both ends with a
    /// margin of 1e-9 of the torque (the rounding of `M_Turb` is ~1e-15 and
    /// it falls with ν, so every point outside the window answers as the
    /// bisection's test would: [`crate::bisection::bisect_with_window`]);
    /// the halvings evaluate `M_Turb` only inside the window. Without a
    /// window (no last solution, the secant leaves the bracket, a check
    /// fails) the plain bisection.
    pub fn impeller_power_for_turbine_torque_near_w(
        &self,
        turbine_radps: f64,
        turbine_nm: f64,
        max_impeller_radps: f64,
        last_nu: &mut f64,
    ) -> f64 {
        let (wt, mt) = (turbine_radps, turbine_nm);
        if wt <= 0.0 {
            let wi = self.capacity_factor.eval(0.0) * (mt / self.torque_ratio.eval(0.0)).sqrt();
            return self.torques_nm(wi, 0.0).0 * wi;
        }
        let lo = (wt / max_impeller_radps).min(1.0);
        let mut hints = ConverterHints::default();
        let nu = if self.torques_near_nm(wt / lo, wt, &mut hints).1 <= mt {
            lo
        } else {
            let window = crate::bisection::falling_root_window(
                lo,
                1.0,
                *last_nu,
                mt,
                1e-3,
                1e-8,
                1e-9,
                |nu| self.torques_near_nm(wt / nu, wt, &mut hints).1,
            );
            let above = |nu: f64| self.torques_near_nm(wt / nu, wt, &mut hints).1 > mt;
            let nu = match window {
                Some(w) => crate::bisection::bisect_with_window(lo, 1.0, 24, w, above),
                None => crate::bisection::bisect(lo, 1.0, 24, above),
            };
            *last_nu = nu;
            nu
        };
        let wi = wt / nu;
        self.torques_near_nm(wi, wt, &mut hints).0 * wi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stall_torque_from_k_and_torque_ratio() {
        // Stall (turbine at rest), impeller 1500 rpm = 157.08 rad/s:
        // M_Imp = (157.08/5.76)² = 743.7 N·m, M_Turb = 2.02·M_Imp = 1502.2 N·m.
        let tc = TorqueConverterConfig::tc419();
        let w = 1500.0 * crate::engine::RPM;
        let (mi, mt) = tc.torques_nm(w, 0.0);
        let hand_imp = (w / 5.76).powi(2);
        assert!((mi - hand_imp).abs() < 1e-9);
        assert!((hand_imp - 743.69).abs() < 0.05);
        assert!((mt - 2.02 * hand_imp).abs() < 1e-9);
    }

    #[test]
    fn the_inversion_from_the_last_ratio_gives_the_plain_bisections_bits() {
        // a launch: the turbine speeds up and the torque falls, step by step
        // as in the closed loop, the last speed ratio carried along
        let tc = TorqueConverterConfig::tc419();
        let w_max = 230.0;
        let mut last = f64::NAN;
        let mut windowed = 0;
        for i in 0..4000 {
            let wt = 0.05 * i as f64;
            let mt = 2500.0 - 0.4 * i as f64 + 30.0 * (0.01 * i as f64).sin();
            let plain = tc.impeller_power_for_turbine_torque_w(wt, mt, w_max);
            let before = last;
            let near = tc.impeller_power_for_turbine_torque_near_w(wt, mt, w_max, &mut last);
            assert_eq!(plain.to_bits(), near.to_bits(), "wt {wt} mt {mt}");
            if before.is_finite() && before != last {
                windowed += 1;
            }
        }
        // most steps had a last ratio to start from
        assert!(windowed > 3000, "{windowed}");
        // a hint from elsewhere (any value) changes nothing either
        for &hint in &[0.0, 0.3, 0.999, 5.0, -1.0, f64::INFINITY] {
            let mut h = hint;
            let a = tc.impeller_power_for_turbine_torque_near_w(40.0, 900.0, w_max, &mut h);
            let b = tc.impeller_power_for_turbine_torque_w(40.0, 900.0, w_max);
            assert_eq!(a.to_bits(), b.to_bits(), "hint {hint}");
        }
    }

    #[test]
    fn no_torque_at_coupling_and_overrun_brakes() {
        let tc = TorqueConverterConfig::tc419();
        let (mi, mt) = tc.torques_nm(100.0, 100.0);
        assert_eq!((mi, mt), (0.0, 0.0));
        let (mi, mt) = tc.torques_nm(80.0, 100.0);
        assert!(mi < 0.0 && mt == mi);
        // the converter always dissipates: M_Imp ω_Imp − M_Turb ω_Turb ≥ 0
        for &(wi, wt) in &[
            (150.0, 0.0),
            (150.0, 60.0),
            (150.0, 140.0),
            (80.0, 100.0),
            (10.0, 200.0),
        ] {
            let (mi, mt) = tc.torques_nm(wi, wt);
            assert!(mi * wi - mt * wt >= -1e-9, "{wi} {wt}");
        }
    }
}
