//! Wheel force ↔ gearbox-input power at the present state, for the drive
//! strategy: the inverse of the differential, the gearbox (eq. 6 with η on
//! the side of the power flow) and, in first gear, the converter.

use super::Train;
use crate::config::{TrainConfig, MAX_UNITS};
use crate::gearbox::wheel_force_n;
use crate::shaft::{torque_for_power_nm, torque_speed_radps};

/// The last solutions of [`Train::gearbox_input_power_for_wheel_force_near`]:
/// per unit the converter's speed ratio (NaN: none yet). Only speeds the
/// inversion up; any hint gives the same values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RequestHint {
    last_nu: [f64; MAX_UNITS],
}

impl Default for RequestHint {
    fn default() -> Self {
        Self {
            last_nu: [f64::NAN; MAX_UNITS],
        }
    }
}

impl Train {
    /// Gearbox-input power summed over the units (W) that produces the wheel
    /// force `force_n` (N, + traction) at the present state: the inverse of the
    /// differential, the gearbox (eq. 6 with η on the side of the power flow)
    /// and, in first gear (or neutral, planned as first gear), the converter at
    /// its equilibrium impeller speed for that turbine torque (eqs. 7, 8).
    /// The force is shared equally by the units.
    pub fn gearbox_input_power_for_wheel_force(&self, force_n: f64) -> f64 {
        self.gearbox_input_power_for_wheel_force_near(force_n, &mut RequestHint::default())
    }

    /// [`Train::gearbox_input_power_for_wheel_force`], the same value bit for
    /// bit, with the converters' last solutions in `hint` (updated): a loop
    /// that asks once per step passes the same hint every step, and the
    /// first-gear inversion starts from the last speed ratio
    /// ([`crate::torque_converter::TorqueConverterConfig::impeller_power_for_turbine_torque_near_w`]).
    #[inline]
    pub fn gearbox_input_power_for_wheel_force_near(
        &self,
        force_n: f64,
        hint: &mut RequestHint,
    ) -> f64 {
        if !force_n.is_finite() {
            return 0.0;
        }
        let n = self.units.len();
        let f = force_n / n as f64;
        if self.identical_drivelines
            && self
                .units
                .iter()
                .all(|u| u.gear.max(1) == self.units[0].gear.max(1))
        {
            return n as f64 * self.unit_input_power_for_force(0, f, &mut hint.last_nu[0]);
        }
        (0..n)
            .map(|k| self.unit_input_power_for_force(k, f, &mut hint.last_nu[k]))
            .sum()
    }

    /// One unit's gearbox-input power for its share `f` of the wheel force.
    fn unit_input_power_for_force(&self, k: usize, f: f64, last_nu: &mut f64) -> f64 {
        let r = self.cfg.vehicle.wheel_radius_m;
        let v = self.speed;
        let u = &self.units[k];
        let gear = u.gear.max(1);
        let Some(ratio) = self.total_ratio(k, gear) else {
            return 0.0;
        };
        let eta = self.driveline_efficiency(k);
        if gear >= 2 || f < 0.0 {
            return if f >= 0.0 { f * v / eta } else { f * v * eta };
        }
        // converter: the turbine torque needed, at the equilibrium impeller speed
        let mt = f * r / (ratio * eta);
        let wt = v * ratio / r;
        let w_max = u
            .cfg
            .engine
            .as_ref()
            .map_or(0.0, |e| e.max_speed_radps)
            .max(
                u.cfg
                    .motor_generator
                    .as_ref()
                    .map_or(0.0, |m| m.max_speed_radps),
            );
        u.cfg
            .torque_converter
            .impeller_power_for_turbine_torque_near_w(wt, mt, w_max, last_nu)
    }

    /// Wheel force (N) that a gearbox-input power `power_w` (W, summed over the
    /// units, shared equally) produces at the present state; in first gear at
    /// the present impeller speed and speed ratio. Inverse of
    /// [`Train::gearbox_input_power_for_wheel_force`] in the locked gears.
    pub fn wheel_force_for_gearbox_input_power(&self, power_w: f64) -> f64 {
        if !power_w.is_finite() {
            return 0.0;
        }
        let n = self.units.len() as f64;
        let r = self.cfg.vehicle.wheel_radius_m;
        let v = self.speed;
        let mut f = 0.0;
        for k in 0..self.units.len() {
            let u = &self.units[k];
            let gear = u.gear.max(1);
            let Some(ratio) = self.total_ratio(k, gear) else {
                continue;
            };
            let eta = self.driveline_efficiency(k);
            let p = power_w / n;
            if gear >= 2 || p < 0.0 {
                let m_in = torque_for_power_nm(p, v * ratio / r);
                f += wheel_force_n(m_in, ratio, r, eta);
            } else {
                let ws = torque_speed_radps(u.shaft_speed_radps);
                let wt = v * ratio / r;
                let nu = (wt / ws).min(1.0);
                let tr = u.cfg.torque_converter.torque_ratio.eval(nu);
                f += p / ws * tr * ratio / r * eta;
            }
        }
        f
    }

    /// Largest wheel force the vehicle's drive can produce at speed `v` with
    /// the engines at full load (PTO and aux generator subtracted) and the MGs
    /// at `mg_power_fraction` of their continuous rating, through the driveline
    /// efficiency, capped by adhesion, N. Used by the drive strategy.
    pub fn tractive_capability_n(cfg: &TrainConfig, speed_mps: f64, mg_power_fraction: f64) -> f64 {
        crate::schedule::Capability::from_config(cfg, mg_power_fraction).max_force_n(speed_mps)
    }
}
