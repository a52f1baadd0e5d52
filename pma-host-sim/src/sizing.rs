//! Vehicle sizing: the battery capacity and the MG rating of a train changed
//! for a study (`pma-host-sim sweep`, `pma.sweep`), before the scenario is
//! built, so that the plant and the controller (calibrated from the train,
//! [`crate::calibration::Calibration::for_train`]) see the same change.
//!
//! * `battery_capacity_ah` sets the capacity of **every** battery, A·h: a pack
//!   of the same cell count and chemistry made of larger cells. Each cell's
//!   capacity is scaled by `k = C_new / C_old` and its charge and discharge
//!   resistances by `1 / k` (a cell of `k` times the capacity has `1 / k` the
//!   resistance), which is what the controller's battery model assumes
//!   ([`pma_core::params::ValidParams::battery_resistance_scale`] ∝ 1 / C).
//!   The pack's current limits, A, stay those of the vehicle (they are the
//!   contactor and inverter ratings, not the cells').
//! * `mg_rated_power_w` sets the rated continuous power of **every** MG, W:
//!   a re-rated machine with the same efficiency maps over speed and torque
//!   (as the controller's MG loss map is), the same rated speed and overload
//!   factor, so its torque limit follows the rating. The hybrid drive
//!   strategy's recuperation brake power follows through the calibration.
//!   To study a differently designed machine, give a vehicle file instead.

use anyhow::{bail, Result};
use pma_plant::TrainConfig;

/// Vehicle quantities a study sets; `None` keeps the vehicle's value.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sizing {
    /// Capacity of every battery, A·h.
    pub battery_capacity_ah: Option<f64>,
    /// Rated continuous mechanical power of every MG, W.
    pub mg_rated_power_w: Option<f64>,
}

impl Sizing {
    /// True when nothing is changed.
    pub fn is_empty(&self) -> bool {
        self.battery_capacity_ah.is_none() && self.mg_rated_power_w.is_none()
    }

    /// Applies the sizing to `train` and checks the result against the
    /// train's rules.
    ///
    /// # Errors
    /// A value that is not finite and positive, a train without a battery or
    /// an MG to size, or a resulting train that breaks a rule (named).
    pub fn apply(&self, train: &mut TrainConfig) -> Result<()> {
        if let Some(c) = self.battery_capacity_ah {
            if !(c.is_finite() && c > 0.0) {
                bail!("battery_capacity_ah = {c}: the capacity must be a positive number of A·h");
            }
            if train.batteries.is_empty() {
                bail!(
                    "battery_capacity_ah = {c}: vehicle `{}` has no battery",
                    train.name
                );
            }
            for b in &mut train.batteries {
                let old = b.cell_capacity_ah * f64::from(b.cells_in_parallel);
                let k = c / old;
                b.cell_capacity_ah *= k;
                for r in b
                    .cell_resistance_discharge
                    .y
                    .iter_mut()
                    .chain(b.cell_resistance_charge.y.iter_mut())
                {
                    *r /= k;
                }
            }
        }
        if let Some(p) = self.mg_rated_power_w {
            if !(p.is_finite() && p > 0.0) {
                bail!("mg_rated_power_w = {p}: the rating must be a positive number of W");
            }
            let mut any = false;
            for mg in train
                .units
                .iter_mut()
                .filter_map(|u| u.motor_generator.as_mut())
            {
                mg.rated_power_w = p;
                any = true;
            }
            if !any {
                bail!("mg_rated_power_w = {p}: vehicle `{}` has no MG", train.name);
            }
        }
        train
            .validate()
            .map_err(|e| anyhow::anyhow!("vehicle `{}` sized {self}: {e}", train.name))
    }
}

impl std::fmt::Display for Sizing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        if let Some(c) = self.battery_capacity_ah {
            parts.push(format!("battery_capacity_ah = {c}"));
        }
        if let Some(p) = self.mg_rated_power_w {
            parts.push(format!("mg_rated_power_w = {p}"));
        }
        write!(f, "{}", parts.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::Calibration;

    fn hybrid() -> TrainConfig {
        TrainConfig::preset("vt642-hybrid").unwrap()
    }

    #[test]
    fn battery_capacity_reaches_plant_and_controller() {
        let mut t = hybrid();
        let before = t.batteries[0].clone();
        let base = Calibration::for_train(&t, 0.01).unwrap().params;
        Sizing {
            battery_capacity_ah: Some(135.0),
            ..Sizing::default()
        }
        .apply(&mut t)
        .unwrap();
        for b in &t.batteries {
            let c = b.cell_capacity_ah * f64::from(b.cells_in_parallel);
            assert!((c - 135.0).abs() < 1e-9, "{c}");
            // 1.5 × the capacity: 1/1.5 the resistance, cell by cell.
            for (new, old) in b
                .cell_resistance_discharge
                .y
                .iter()
                .zip(before.cell_resistance_discharge.y.iter())
            {
                assert!((new * 1.5 - old).abs() < 1e-12);
            }
            assert_eq!(b.max_discharge_current_a, before.max_discharge_current_a);
        }
        let sized = Calibration::for_train(&t, 0.01).unwrap().params;
        assert!((f64::from(sized.battery_capacity_ah) - 135.0).abs() < 1e-3);
        // The controller's pack resistance (scale × its cell map, sampled
        // from the sized cells) and E_BAT^100 follow (×1/1.5, ×1.5).
        let pack = |p: &pma_core::params::ValidParams| {
            p.battery_resistance_scale * p.maps.cell_resistance_discharge_ohm[5]
        };
        let r = pack(&sized) / pack(&base);
        assert!((r - 1.0 / 1.5).abs() < 1e-5, "{r}");
        let e = sized.battery_energy_100_j / base.battery_energy_100_j;
        assert!((e - 1.5).abs() < 1e-5, "{e}");
    }

    #[test]
    fn mg_rating_reaches_plant_and_controller() {
        let mut t = hybrid();
        Sizing {
            mg_rated_power_w: Some(250e3),
            ..Sizing::default()
        }
        .apply(&mut t)
        .unwrap();
        assert!(t
            .units
            .iter()
            .all(|u| u.motor_generator.as_ref().unwrap().rated_power_w == 250e3));
        let p = Calibration::for_train(&t, 0.01).unwrap().params;
        assert_eq!(p.mg_rated_power_w, 250e3);
        // The controller predicts the braking of the driver of the sized
        // train (one source: the driver's braking law).
        match pma_plant::schedule::BrakingStyle::for_train(&t) {
            pma_plant::schedule::BrakingStyle::ConstantPower { power_w } => {
                assert_eq!(p.recuperation_brake_power_w, power_w as f32)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_values_and_missing_parts_are_named() {
        let mut t = hybrid();
        let e = Sizing {
            battery_capacity_ah: Some(-1.0),
            ..Sizing::default()
        }
        .apply(&mut t)
        .unwrap_err();
        assert!(e.to_string().contains("battery_capacity_ah = -1"), "{e}");
        let mut d = TrainConfig::preset("vt642-diesel").unwrap();
        let e = Sizing {
            mg_rated_power_w: Some(1e5),
            ..Sizing::default()
        }
        .apply(&mut d)
        .unwrap_err();
        assert!(e.to_string().contains("has no MG"), "{e}");
    }
}
