//! The controller's copy of the vehicle: [`pma_core::params::Params`] built from
//! the plant's [`TrainConfig`], or loaded from a controller-parameter TOML
//! (`run --config FILE`), validated once.
//!
//! Also the corrected fuel consumption FC_Cor of eqs. (17)–(19), computed with
//! the same λ for every strategy on a train so that runs ending at different
//! SOC compare fairly.

use anyhow::{bail, Context, Result};
use pma_core::params::{Params, StartStop, Topology as CoreTopology, ValidParams, GEARS};
use pma_core::signals::MAX_UNITS;
use pma_plant::schedule::BrakingStyle;
use pma_plant::{Topology, TrainConfig, TrainMeasurements};
use std::path::Path;

/// Validates `p`, turning a [`pma_core::params::ParamError`] into a message
/// naming `source`, the parameter and the rule.
///
/// # Errors
/// The first rule `p` breaks.
pub fn validate(p: &Params, source: &str) -> Result<ValidParams> {
    p.validate().map_err(|e| anyhow::anyhow!("{source}: {e}"))
}

/// Loads a controller-parameter TOML file over [`Params::vt642`] (see
/// [`load_params_over`]).
///
/// # Errors
/// As [`load_params_over`].
pub fn load_params(path: &Path) -> Result<ValidParams> {
    load_params_over(path, &Params::vt642())
}

/// Loads a controller-parameter TOML file over `base` (every field of
/// [`Params`] optional: a missing field keeps its value in `base`, e.g. the
/// vehicle's calibration; unknown fields are errors) and validates it.
///
/// # Errors
/// Unreadable file, TOML syntax or type error (with line and field), or a
/// parameter breaking its rule (named).
pub fn load_params_over(path: &Path, base: &Params) -> Result<ValidParams> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let source = path.display().to_string();
    // The file alone first, for syntax, type and unknown-field errors with a
    // line number; the rules are checked after the merge (a rule broken by a
    // base value is not the file's error).
    parse_params(&text, &source)?;
    let user: toml::Table = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{source}: {e}"))?;
    params_over(base, &user, &source)
}

/// The controller parameters `base` with the fields of `over` set (a field
/// missing from `over` keeps its value in `base`; an integer is taken for a
/// real-valued field), validated; `source` names `over` in errors.
///
/// # Errors
/// A field that is not a controller parameter, a value of the wrong type, or
/// a parameter breaking its rule (named).
pub fn params_over(base: &Params, over: &toml::Table, source: &str) -> Result<ValidParams> {
    let mut table = toml::Table::try_from(base).context("cannot encode the base parameters")?;
    for (k, v) in over {
        let v = match (table.get(k), v) {
            (None, _) => {
                bail!("{source}: `{k}` is not a controller parameter (see `pma-host-sim params`)")
            }
            (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
            (Some(b), v) if b.type_str() != v.type_str() => bail!(
                "{source}: parameter `{k}` = {v}: expected {} {}",
                if b.type_str() == "integer" { "an" } else { "a" },
                b.type_str()
            ),
            (_, v) => v.clone(),
        };
        table.insert(k.clone(), v);
    }
    let mut p: Params = table
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("{source}: {}", e.message()))?;
    // the maps are vehicle data and not in the TOML: keep the base's
    p.maps = base.maps;
    validate(&p, source)
}

/// The names of the controller parameters (the fields of [`Params`], as in
/// `pma-host-sim params`), in their TOML order.
pub fn param_names() -> Vec<String> {
    toml::Table::try_from(Params::vt642())
        .map(|t| t.keys().cloned().collect())
        .unwrap_or_default()
}

/// Parses and validates controller parameters from TOML text; `source` names
/// the text in errors.
///
/// # Errors
/// As [`load_params`].
pub fn params_from_toml_str(text: &str, source: &str) -> Result<ValidParams> {
    validate(&parse_params(text, source)?, source)
}

/// Parses controller parameters from TOML text without checking their
/// rules; `source` names the text in errors.
///
/// # Errors
/// TOML syntax or type error, or an unknown field (with line and field).
fn parse_params(text: &str, source: &str) -> Result<Params> {
    pma_plant::toml_error::from_str(text)
        .map_err(|(entry, rule)| anyhow::anyhow!("{source}: {entry}: {rule}"))
}

/// Controller parameters as TOML (the format [`load_params`] reads).
///
/// # Errors
/// Serialisation failure (not expected for valid parameters).
pub fn params_to_toml(p: &Params) -> Result<String> {
    toml::to_string(p).context("cannot write the controller parameters as TOML")
}

/// A controller calibrated for one train, with the constants of FC_Cor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// The validated controller parameters (start/stop off; a strategy sets
    /// its own variant).
    pub params: ValidParams,
    /// η_chrg^op with start/stop off (engines idle at halt anyway), -.
    pub halt_charge_efficiency_off: f32,
    /// η_chrg^op with start/stop (engines otherwise off at halt), -.
    pub halt_charge_efficiency_start_stop: f32,
}

impl Calibration {
    /// Calibrates the controller for `train` at the period `dt_s`.
    ///
    /// # Errors
    /// A train the controller cannot represent (see [`params_for`]).
    pub fn for_train(train: &TrainConfig, dt_s: f64) -> Result<Calibration> {
        let mut p = params_for(train, StartStop::Off)?;
        p.ts_s = dt_s as f32;
        let ss = params_for(train, StartStop::Halt)?;
        Ok(Calibration {
            params: validate(&p, "calibrated controller parameters")?,
            halt_charge_efficiency_off: p.halt_charge_efficiency,
            halt_charge_efficiency_start_stop: ss.halt_charge_efficiency,
        })
    }

    /// Fuel density, kg/L.
    pub fn fuel_density_kgpl(&self) -> f64 {
        f64::from(self.params.fuel_density_kgpl)
    }

    /// λ of eq. (19) summed over `batteries` identical batteries, kg per unit
    /// SOC (fraction), for the start/stop variant `start_stop`: the fuel that
    /// charges them from SOC 0 to 1 at the optimised halt charging point,
    /// `E_BAT^100 / (H_u · η_chrg^op)` with the η_chrg^op of that variant
    /// ([`crate::halt_point`]).
    pub fn lambda_kg_per_soc(&self, start_stop: StartStop, batteries: usize) -> f64 {
        batteries as f64 * lambda_kg_per_soc(&self.variant(start_stop))
    }

    /// The calibrated parameters with `start_stop` (and its η_chrg^op).
    pub fn variant(&self, start_stop: StartStop) -> ValidParams {
        let mut p = *self.params.params();
        p.start_stop = start_stop;
        p.halt_charge_efficiency = match start_stop {
            StartStop::Off => self.halt_charge_efficiency_off,
            StartStop::Halt | StartStop::Always => self.halt_charge_efficiency_start_stop,
        };
        p.validate().unwrap_or(self.params)
    }

    /// FC_Cor of eqs. (17)–(18), kg: fuel + Σ_b λ_b · (SOC_b(t0) − SOC_b(t_end)),
    /// with the λ of `start_stop`.
    pub fn corrected_fuel_kg(
        &self,
        start_stop: StartStop,
        fuel_kg: f64,
        start: &TrainMeasurements,
        end: &TrainMeasurements,
    ) -> f64 {
        let lambda = lambda_kg_per_soc(&self.variant(start_stop));
        let dsoc: f64 = start
            .batteries
            .iter()
            .zip(end.batteries.iter())
            .map(|(a, b)| a.soc - b.soc)
            .sum();
        fuel_kg + lambda * dsoc
    }
}

/// λ of eq. (19) for one battery, kg per unit SOC (fraction): the core's
/// [`ValidParams::lambda_per_battery_kg_per_soc`] (the one place it is
/// computed).
pub fn lambda_kg_per_soc(p: &ValidParams) -> f64 {
    f64::from(p.lambda_per_battery_kg_per_soc())
}

/// The controller parameters for `train`: its vehicle, gearbox, engine, MG and
/// battery data copied into [`Params`] (starting from [`Params::vt642`] for the
/// controller's own tuning values), with `start_stop`.
///
/// # Errors
/// More power units than the controller handles, or a train whose copy breaks
/// a parameter rule.
pub fn params_for(train: &TrainConfig, start_stop: StartStop) -> Result<Params> {
    let mut p = Params::vt642();
    copy_train_into_params(train, &mut p)?;
    p.maps = crate::component_maps::maps_for(train)?;
    p.start_stop = start_stop;
    // eq. (19): the halt charging point optimised from the vehicle's maps
    if let Some(h) = crate::halt_point::optimise(train, f64::from(p.soc_target)) {
        p.halt_charge_power_w = h.charge_power_w as f32;
        p.halt_charge_efficiency = match start_stop {
            StartStop::Off => h.efficiency_marginal,
            StartStop::Halt | StartStop::Always => h.efficiency_engine_on,
        } as f32;
    }
    validate(&p, "controller parameters calibrated from the vehicle")?;
    Ok(p)
}

/// Copies the train's vehicle, gearbox, engine, MG and battery data into the
/// controller's parameters `p` (the controller's own tuning values stay).
///
/// # Errors
/// More units than the controller handles, or a gearbox without 6 gears.
pub fn copy_train_into_params(train: &TrainConfig, p: &mut Params) -> Result<()> {
    let n = train.units.len();
    if n == 0 || n > MAX_UNITS {
        bail!(
            "vehicle `{}`: {n} power units; the controller handles 1 to {MAX_UNITS}",
            train.name
        );
    }
    p.units = n;
    p.topology = match train.topology {
        Topology::BatteryPerUnit | Topology::Diesel => CoreTopology::Synchronous,
        Topology::SharedBattery => CoreTopology::SharedBattery,
        Topology::OneEngineRemoved => CoreTopology::OneEngineRemoved,
    };
    let v = &train.vehicle;
    p.vehicle_mass_kg = v.mass_kg as f32;
    p.rolling_resistance_coeff = v.rolling_coefficient as f32;
    p.drag_coeff = v.drag_coefficient as f32;
    p.frontal_area_m2 = v.frontal_area_m2 as f32;
    p.air_density_kgpm3 = v.air_density_kgpm3 as f32;
    p.wheel_radius_m = v.wheel_radius_m as f32;
    p.differential_ratio = v.differential_ratio as f32;
    p.differential_efficiency = v.differential_efficiency as f32;
    // The plant states θ_red/(m r²); the controller wants 1 + that.
    p.rotating_mass_factor = (1.0 + v.rotating_mass_factor) as f32;
    p.max_speed_mps = v.max_speed_mps as f32;

    let gb = &train.units[0].gearbox;
    if gb.ratios.len() != GEARS {
        bail!(
            "vehicle `{}`: units[0].gearbox has {} gears; the controller's gear selection handles {GEARS}",
            train.name,
            gb.ratios.len()
        );
    }
    for (dst, r) in p.gear_ratios.iter_mut().zip(gb.ratios.iter()) {
        *dst = *r as f32;
    }
    p.gearbox_efficiency = gb.efficiency as f32;

    if let Some(e) = train.units.iter().find_map(|u| u.engine.as_ref()) {
        p.engine_idle_speed_radps = e.idle_speed_radps as f32;
        p.engine_rated_speed_radps = e.rated_speed_radps as f32;
        p.engine_max_speed_radps = e.max_speed_radps as f32;
        p.engine_rated_power_w = e.rated_power_w as f32;
        p.fuel_lower_heating_value_jpkg = e.lower_heating_value_jpkg as f32;
        p.fuel_density_kgpl = e.fuel_density_kgpl as f32;
        if p.upshift_speed_full_load_radps > p.engine_max_speed_radps {
            p.upshift_speed_full_load_radps = p.engine_max_speed_radps;
        }
    }
    if let Some(m) = train.units.iter().find_map(|u| u.motor_generator.as_ref()) {
        p.mg_rated_power_w = m.rated_power_w as f32;
        p.mg_rated_speed_radps = m.rated_speed_radps as f32;
        p.mg_max_speed_radps = m.max_speed_radps as f32;
        p.mg_overload_factor = m.overload_factor as f32;
    }
    // eq. (32): the driver's braking law of the hybrid drive strategy (§2.2),
    // one source for driver and controller
    if let BrakingStyle::ConstantPower { power_w } = BrakingStyle::for_train(train) {
        p.recuperation_brake_power_w = power_w as f32;
        p.brake_deceleration_max_mps2 = pma_plant::schedule::COMFORT_DECEL_MPS2 as f32;
        p.recuperation_power_mean_w =
            crate::halt_point::recuperation_power_mean_w(train, power_w, p.soc_target.into())
                as f32;
    }
    if let Some(b) = train.batteries.first() {
        p.battery_capacity_ah = (b.cell_capacity_ah * f64::from(b.cells_in_parallel)) as f32;
        p.battery_cells_series = u16::try_from(b.cells_in_series).unwrap_or(u16::MAX);
        p.battery_max_current_a = b.max_discharge_current_a.min(b.max_charge_current_a) as f32;
    }
    Ok(())
}

/// True when every unit has an MG on a battery (a hybrid the PMA can run).
pub fn is_hybrid(train: &TrainConfig) -> bool {
    !train.batteries.is_empty()
        && train
            .units
            .iter()
            .all(|u| u.motor_generator.is_some() && u.battery.is_some())
}

/// Checks that `p` (e.g. loaded with `--config`) fits `train` and `dt_s`.
///
/// # Errors
/// A different number of units or topology than the train has, or a period
/// different from `dt_s`.
pub fn check_fits(p: &Params, train: &TrainConfig, dt_s: f64, source: &str) -> Result<()> {
    let own = params_for(train, p.start_stop)?;
    if p.units != own.units {
        bail!(
            "{source}: parameter `units` = {} but the vehicle has {} power units",
            p.units,
            own.units
        );
    }
    // Individual operation is a way to run units that each have an engine
    // and an MG (the synchronous vehicles), not other hardware.
    let individual_ok = p.topology == CoreTopology::Individual
        && own.topology == CoreTopology::Synchronous
        && own.units >= 2
        && is_hybrid(train)
        && train.units.iter().all(|u| u.engine.is_some());
    if p.topology != own.topology && !individual_ok {
        bail!(
            "{source}: parameter `topology` = {:?} but the vehicle's is {:?}",
            p.topology,
            own.topology
        );
    }
    if (f64::from(p.ts_s) - dt_s).abs() > 1e-6 {
        bail!(
            "{source}: parameter `ts_s` = {} s but the loop runs at --dt {dt_s} s",
            p.ts_s
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("pma-calib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// Individual operation fits a vehicle whose units each have an engine,
    /// an MG and their own battery (the synchronous vehicle), not one with
    /// an engine removed or a shared battery.
    #[test]
    fn individual_fits_only_units_with_engine_and_mg() {
        for (name, ok) in [
            ("vt642-hybrid", true),
            ("vt642-one-engine", false),
            ("vt642-shared-battery", false),
        ] {
            let train = TrainConfig::preset(name).unwrap();
            let mut p = params_for(&train, StartStop::Off).unwrap();
            p.topology = CoreTopology::Individual;
            let r = check_fits(&p, &train, f64::from(p.ts_s), "test");
            assert_eq!(r.is_ok(), ok, "{name}: {r:?}");
            if let Err(e) = r {
                assert!(e.to_string().contains("`topology`"), "{e}");
            }
        }
    }

    #[test]
    fn a_partial_file_keeps_the_base_values() {
        let mut base = Params::vt642();
        base.gear_ratios[5] = 0.82;
        base.gear_ratios[0] = 4.4854;
        let p = tmp("partial.toml", "soc_target = 0.6\nstart_stop = \"halt\"\n");
        let v = load_params_over(&p, &base).unwrap();
        assert_eq!(v.soc_target, 0.6);
        assert_eq!(v.start_stop, StartStop::Halt);
        assert_eq!(v.gear_ratios, base.gear_ratios);
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let p = tmp("bad.toml", "ts_s = 0.01\nsoc_min = \"low\"\n");
        let e = load_params(&p).unwrap_err().to_string();
        assert!(
            e.contains("bad.toml") && e.contains("soc_min") && e.contains("line 2"),
            "{e}"
        );
        let p = tmp("rule.toml", "soc_min = 0.9\n");
        let e = load_params(&p).unwrap_err().to_string();
        assert!(e.contains("rule.toml") && e.contains("`soc_max`"), "{e}");
    }

    /// The defaults of `Params::vt642()` are the calibration of the
    /// `vt642-hybrid` preset: maps bit for bit, halt point to rounding.
    #[test]
    fn vt642_defaults_are_the_preset_calibration() {
        let t = TrainConfig::preset(crate::component_maps::FIRMWARE_PRESET).unwrap();
        let c = params_for(&t, StartStop::Off).unwrap();
        let d = Params::vt642();
        assert_eq!(
            c.maps, d.maps,
            "pma-core/src/maps/vt642.rs is stale: run `cargo xtask codegen`"
        );
        assert!((c.halt_charge_power_w - d.halt_charge_power_w).abs() < 10.0);
        assert!(
            (c.recuperation_brake_power_w - d.recuperation_brake_power_w).abs() < 1.0,
            "{}",
            c.recuperation_brake_power_w
        );
        assert!(
            (c.recuperation_power_mean_w - d.recuperation_power_mean_w).abs() < 500.0,
            "{}",
            c.recuperation_power_mean_w
        );
        assert_eq!(c.brake_deceleration_max_mps2, d.brake_deceleration_max_mps2);
        assert!((c.halt_charge_efficiency - d.halt_charge_efficiency).abs() < 1e-4);
    }

    /// A vehicle TOML with other maps changes what the controller believes.
    #[test]
    fn other_vehicle_maps_change_the_controller() {
        let mut t = TrainConfig::preset("vt642-hybrid").unwrap();
        for u in t.units.iter_mut() {
            let mg = u.motor_generator.as_mut().unwrap();
            for row in mg.loss_map.z.iter_mut() {
                for l in row.iter_mut() {
                    *l *= 2.0;
                }
            }
            let e = u.engine.as_mut().unwrap();
            for row in e.fuel_map.z.iter_mut() {
                for f in row.iter_mut() {
                    *f *= 1.1;
                }
            }
        }
        for b in t.batteries.iter_mut() {
            b.cell_resistance_charge
                .y
                .iter_mut()
                .for_each(|r| *r *= 3.0);
        }
        let p = params_for(&t, StartStop::Off).unwrap();
        let d = Params::vt642();
        let w = 1200.0 * std::f32::consts::PI / 30.0;
        let ratio = p.maps.mg_loss_at_w(w, 700.0) / d.maps.mg_loss_at_w(w, 700.0);
        assert!((ratio - 2.0).abs() < 1e-5, "{ratio}");
        let ratio = p.maps.engine_fuel_power_w(w, 900.0) / d.maps.engine_fuel_power_w(w, 900.0);
        assert!((ratio - 1.1).abs() < 1e-5, "{ratio}");
        assert!(
            (p.maps.cell_resistance_charge_ohm[5] / d.maps.cell_resistance_charge_ohm[5] - 3.0)
                .abs()
                < 1e-5
        );
        // and the halt point with it: dearer charging
        assert!(p.halt_charge_efficiency < d.halt_charge_efficiency - 0.02);
    }

    #[test]
    fn lambda_by_hand() {
        // E_100 = 181 cells × 90 A·h × 3600 s/h × mean OCV; λ = E_100 / (H_u η).
        let v = Params::vt642().validate().unwrap();
        let e100 = f64::from(v.battery_energy_100_j);
        let by_hand = e100 / (42.8e6 * f64::from(v.halt_charge_efficiency));
        assert!((lambda_kg_per_soc(&v) - by_hand).abs() < 1e-4 * by_hand);
        // ≈ 60 kWh pack: a few kg of fuel per unit SOC.
        assert!(e100 > 200e6 && e100 < 250e6, "{e100}");
    }
}
