//! Train configuration: vehicle, power units, batteries, auxiliaries and the
//! topology; presets, TOML import/export and validation.
//!
//! Presets ([`TrainConfig::PRESETS`]):
//! * `vt642-hybrid`: the case study, two power units (engine + clutch + MG +
//!   converter gearbox), one battery per unit, 15 kW of the 30 kW electric
//!   auxiliaries on each battery ([`Topology::BatteryPerUnit`]);
//! * `vt642-shared-battery`: both units on one battery of two packs in parallel
//!   (Fig. 3, [`Topology::SharedBattery`]);
//! * `vt642-one-engine`: shared battery and the second engine removed (Fig. 3,
//!   [`Topology::OneEngineRemoved`]);
//! * `vt642-diesel`: the reference, two engines with converter gearboxes, no MG
//!   or battery, the 30 kW from engine-driven generators ([`Topology::Diesel`]).

use crate::auxiliaries::{AuxiliaryConfig, PtoConfig};
use crate::battery::BatteryConfig;
use crate::engine::EngineConfig;
use crate::gearbox::GearboxConfig;
use crate::motor_generator::MotorGeneratorConfig;
use crate::torque_converter::TorqueConverterConfig;
use crate::vehicle::VehicleConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How engines, MGs and batteries are arranged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Topology {
    /// Every unit has engine, MG and its own battery (the case study).
    BatteryPerUnit,
    /// Every unit has engine and MG; one battery for all (Fig. 3).
    SharedBattery,
    /// One battery for all, and one unit without an engine (Fig. 3).
    OneEngineRemoved,
    /// Conventional: engines only, auxiliaries from engine-driven generators.
    Diesel,
}

/// One power unit (Fig. 2): engine, clutch, MG, torque-converter gearbox.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerUnitConfig {
    /// The engine; absent when removed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub engine: Option<EngineConfig>,
    /// Mechanical auxiliaries on the engine shaft.
    pub pto: PtoConfig,
    /// The MG; absent in the diesel reference.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_generator: Option<MotorGeneratorConfig>,
    /// Index into [`TrainConfig::batteries`] of the battery the MG is on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<usize>,
    /// Engine-driven auxiliary generator (diesel reference): carries this
    /// unit's share of the electric auxiliaries.
    #[serde(default)]
    pub aux_generator: bool,
    /// Gearbox.
    pub gearbox: GearboxConfig,
    /// Torque converter of first gear.
    pub torque_converter: TorqueConverterConfig,
}

/// The whole train.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Name (the preset name, or the file's).
    pub name: String,
    /// Arrangement of the units and batteries.
    pub topology: Topology,
    /// Vehicle.
    pub vehicle: VehicleConfig,
    /// Auxiliaries.
    pub auxiliaries: AuxiliaryConfig,
    /// Batteries (none for the diesel reference).
    #[serde(default)]
    pub batteries: Vec<BatteryConfig>,
    /// Power units (1 to 4).
    pub units: Vec<PowerUnitConfig>,
}

/// A configuration that cannot be used, with the file, entry and rule.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{source_name}: {entry}: {rule}")]
pub struct ConfigError {
    /// File name (or preset/embedded name) the configuration came from.
    pub source_name: String,
    /// The entry: a dotted field path such as `units[1].engine.inertia_kgm2`.
    pub entry: String,
    /// The rule broken.
    pub rule: String,
}

impl crate::toml_error::SourceError for ConfigError {
    fn at(source_name: &str, entry: String, rule: String) -> Self {
        ConfigError {
            source_name: source_name.to_string(),
            entry,
            rule,
        }
    }
}

/// Largest number of power units (same bound as the controller's).
pub const MAX_UNITS: usize = 4;

impl TrainConfig {
    /// Names of the embedded presets.
    pub const PRESETS: &'static [&'static str] = &[
        "vt642-hybrid",
        "vt642-shared-battery",
        "vt642-one-engine",
        "vt642-diesel",
    ];

    /// An embedded preset by name (module doc).
    pub fn preset(name: &str) -> Option<TrainConfig> {
        let unit =
            |engine: bool, mg: bool, battery: Option<usize>, aux_gen: bool| PowerUnitConfig {
                engine: engine.then(EngineConfig::mtu_6h1800),
                pto: PtoConfig::generic(),
                motor_generator: mg.then(MotorGeneratorConfig::pm_200kw),
                battery,
                aux_generator: aux_gen,
                gearbox: GearboxConfig::ecolife(),
                torque_converter: TorqueConverterConfig::tc419(),
            };
        let pack = BatteryConfig::vt642_pack();
        let (topology, batteries, units) = match name {
            "vt642-hybrid" => (
                Topology::BatteryPerUnit,
                vec![pack.clone(), pack],
                vec![
                    unit(true, true, Some(0), false),
                    unit(true, true, Some(1), false),
                ],
            ),
            "vt642-shared-battery" => (
                Topology::SharedBattery,
                vec![pack.doubled()],
                vec![
                    unit(true, true, Some(0), false),
                    unit(true, true, Some(0), false),
                ],
            ),
            "vt642-one-engine" => (
                Topology::OneEngineRemoved,
                vec![pack.doubled()],
                vec![
                    unit(true, true, Some(0), false),
                    unit(false, true, Some(0), false),
                ],
            ),
            "vt642-diesel" => (
                Topology::Diesel,
                vec![],
                vec![unit(true, false, None, true), unit(true, false, None, true)],
            ),
            _ => return None,
        };
        Some(TrainConfig {
            name: name.to_string(),
            topology,
            vehicle: VehicleConfig::vt642(),
            auxiliaries: AuxiliaryConfig::vt642(),
            batteries,
            units,
        })
    }

    /// Parses and validates a TOML configuration; `source` names the file in
    /// error messages. Unknown fields are errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<TrainConfig, ConfigError> {
        let cfg: TrainConfig = crate::toml_error::parse(text, source)?;
        cfg.validate_named(source)?;
        Ok(cfg)
    }

    /// Reads, parses and validates a TOML file.
    pub fn from_file(path: &Path) -> Result<TrainConfig, ConfigError> {
        let (text, name) = crate::toml_error::read_file(path)?;
        Self::from_toml_str(&text, &name)
    }

    /// The configuration as TOML (loads back with [`TrainConfig::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every rule (the source named as the configuration's `name`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_named(&self.name)
    }

    fn validate_named(&self, source: &str) -> Result<(), ConfigError> {
        let err = |entry: String, rule: String| ConfigError {
            source_name: source.to_string(),
            entry,
            rule,
        };
        self.vehicle
            .check()
            .map_err(|(f, r)| err(format!("vehicle.{f}"), r))?;
        let a = &self.auxiliaries;
        if !a.electric_power_w.is_finite() || a.electric_power_w < 0.0 {
            return Err(err(
                "auxiliaries.electric_power_w".into(),
                "must be finite and >= 0".into(),
            ));
        }
        let e = a.generator_efficiency;
        if !e.is_finite() || e <= 0.0 || e > 1.0 {
            return Err(err(
                "auxiliaries.generator_efficiency".into(),
                "must be in (0, 1]".into(),
            ));
        }
        for (k, b) in self.batteries.iter().enumerate() {
            b.check()
                .map_err(|(f, r)| err(format!("batteries[{k}].{f}"), r))?;
        }
        if self.units.is_empty() || self.units.len() > MAX_UNITS {
            return Err(err(
                "units".into(),
                format!("needs 1 to {MAX_UNITS} power units"),
            ));
        }
        let mut used = vec![false; self.batteries.len()];
        for (k, u) in self.units.iter().enumerate() {
            let at = |f: &str| format!("units[{k}].{f}");
            if let Some(en) = &u.engine {
                en.check()
                    .map_err(|(f, r)| err(at(&format!("engine.{f}")), r))?;
            }
            u.pto
                .power
                .check(0.0, 1e6)
                .map_err(|r| err(at("pto.power"), r))?;
            if let Some(mg) = &u.motor_generator {
                mg.check()
                    .map_err(|(f, r)| err(at(&format!("motor_generator.{f}")), r))?;
                match u.battery {
                    Some(b) if b < self.batteries.len() => used[b] = true,
                    Some(b) => {
                        return Err(err(
                            at("battery"),
                            format!(
                                "battery index {b} but only {} batteries",
                                self.batteries.len()
                            ),
                        ))
                    }
                    None => return Err(err(at("battery"), "an MG needs a battery index".into())),
                }
            } else if u.battery.is_some() {
                return Err(err(
                    at("battery"),
                    "a unit without MG has no battery".into(),
                ));
            }
            if u.engine.is_none() && u.motor_generator.is_none() {
                return Err(err(at("engine"), "a unit needs an engine or an MG".into()));
            }
            if u.aux_generator && u.engine.is_none() {
                return Err(err(
                    at("aux_generator"),
                    "needs an engine to drive it".into(),
                ));
            }
            u.gearbox
                .check()
                .map_err(|(f, r)| err(at(&format!("gearbox.{f}")), r))?;
            u.torque_converter
                .check()
                .map_err(|(f, r)| err(at(&format!("torque_converter.{f}")), r))?;
        }
        if let Some(k) = used.iter().position(|u| !u) {
            return Err(err(
                format!("batteries[{k}]"),
                "no MG is connected to this battery".into(),
            ));
        }
        let gens = self.units.iter().filter(|u| u.aux_generator).count();
        if self.batteries.is_empty() && gens == 0 && self.auxiliaries.electric_power_w > 0.0 {
            return Err(err(
                "auxiliaries.electric_power_w".into(),
                "nothing supplies the electric auxiliaries (no battery, no aux_generator)".into(),
            ));
        }
        if !self.batteries.is_empty() && gens > 0 {
            return Err(err(
                "units.aux_generator".into(),
                "the auxiliaries are on the batteries' DC link; an aux generator would count them twice".into(),
            ));
        }
        let consistent = match self.topology {
            Topology::Diesel => {
                self.batteries.is_empty() && self.units.iter().all(|u| u.motor_generator.is_none())
            }
            Topology::BatteryPerUnit => {
                self.batteries.len() == self.units.len()
                    && self
                        .units
                        .iter()
                        .enumerate()
                        .all(|(k, u)| u.battery == Some(k) && u.engine.is_some())
            }
            Topology::SharedBattery => {
                self.batteries.len() == 1
                    && self
                        .units
                        .iter()
                        .all(|u| u.battery == Some(0) && u.engine.is_some())
            }
            Topology::OneEngineRemoved => {
                self.batteries.len() == 1
                    && self.units.iter().all(|u| u.battery == Some(0))
                    && self.units.iter().filter(|u| u.engine.is_none()).count() == 1
            }
        };
        if !consistent {
            return Err(err(
                "topology".into(),
                format!(
                    "{:?} does not match the units and batteries given",
                    self.topology
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_round_trip_through_toml() {
        for name in TrainConfig::PRESETS {
            let c = TrainConfig::preset(name).unwrap();
            c.validate().unwrap();
            let text = c.to_toml_string();
            let back = TrainConfig::from_toml_str(&text, "x.toml").unwrap();
            assert_eq!(back, c, "{name}");
        }
        assert!(TrainConfig::preset("nope").is_none());
    }

    #[test]
    fn errors_name_file_entry_and_rule() {
        let c = TrainConfig::preset("vt642-hybrid").unwrap();
        let text = c.to_toml_string();
        let bad = text.replacen("mass_kg = 83000.0", "mass_kg = -1.0", 1);
        let e = TrainConfig::from_toml_str(&bad, "train.toml").unwrap_err();
        assert_eq!(e.source_name, "train.toml");
        assert_eq!(e.entry, "vehicle.mass_kg");
        assert!(e
            .to_string()
            .starts_with("train.toml: vehicle.mass_kg: must be"));
        let bad = text.replacen("mass_kg = 83000.0", "mass_kg = nan", 1);
        let e = TrainConfig::from_toml_str(&bad, "train.toml").unwrap_err();
        assert_eq!(e.entry, "vehicle.mass_kg");
        let bad = text.replacen("mass_kg = 83000.0", "mass_kg = 83000.0\nmass_lb = 1.0", 1);
        let e = TrainConfig::from_toml_str(&bad, "train.toml").unwrap_err();
        assert!(e.rule.contains("mass_lb"), "{e}");
        let mut c2 = c.clone();
        c2.units[1].battery = Some(5);
        let e = c2.validate().unwrap_err();
        assert_eq!(e.entry, "units[1].battery");
    }
}
