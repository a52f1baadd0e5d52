//! The variables of the two FMUs, built from the field tables of
//! [`pma_core::fields`] (names, units, descriptions, types) so that the model
//! descriptions and the value accessors cannot disagree.
//!
//! A variable's value reference is its position in its FMU's list (0-based);
//! its `ModelVariables` index is that plus one.
//!
//! * `pma.fmu`: the parameters ([`PARAMS`]), the inputs ([`INPUTS`]), the
//!   outputs ([`OUTPUTS`]).
//! * `pma_plant.fmu`: the parameters `track`, `vehicle`, `soc0`, `dt_s`; as
//!   inputs the commands among the controller's outputs
//!   ([`pma_core::fields::is_command`]); as outputs every controller input
//!   (the measurements, the driver's traction request), plus `position_m`,
//!   `speed_mps`, `soc_mean`, `fuel_kg`, `fuel_l` and `finished`. The names
//!   are the controller FMU's, so a master connects the two by name.

use pma_core::fields::{self, Field, Kind, Var, INPUTS, OUTPUTS, PARAMS};
use pma_core::params::Params;
use pma_core::signals::{Inputs, Outputs};
use std::sync::OnceLock;

/// The FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

impl Type {
    /// The element name in the model description.
    pub const fn xml(self) -> &'static str {
        match self {
            Type::Real => "Real",
            Type::Integer => "Integer",
            Type::Boolean => "Boolean",
            Type::String => "String",
        }
    }
}

impl From<Kind> for Type {
    fn from(k: Kind) -> Self {
        match k {
            Kind::Real => Type::Real,
            Kind::Integer => Type::Integer,
            Kind::Boolean => Type::Boolean,
        }
    }
}

/// FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Causality {
    /// Set before initialisation, fixed afterwards.
    Parameter,
    /// Set by the master before each step.
    Input,
    /// Computed by the FMU.
    Output,
}

impl Causality {
    /// The attribute value.
    pub const fn xml(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// FMI variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Parameters: fixed after initialisation.
    Fixed,
    /// Changes at communication points only.
    Discrete,
    /// A continuous-time signal (Real only).
    Continuous,
}

impl Variability {
    /// The attribute value.
    pub const fn xml(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// Where a variable's value lives.
#[derive(Clone, Copy, Debug)]
pub enum Slot {
    /// A controller parameter.
    Param(Var<Params>),
    /// A controller input (`pma.fmu` input, `pma_plant.fmu` output).
    Input(Var<Inputs>),
    /// A controller output (`pma.fmu` output, `pma_plant.fmu` input).
    Output(Var<Outputs>),
    /// A plant quantity beyond the controller's signals.
    Plant(PlantSlot),
}

/// The plant FMU's own parameters and outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantSlot {
    /// Track: an embedded name or a TOML path.
    Track,
    /// Vehicle: an embedded name or a TOML path.
    Vehicle,
    /// Initial SOC of every battery.
    Soc0,
    /// The plant's fixed step.
    DtS,
    /// Distance travelled from the first stop.
    PositionM,
    /// Vehicle speed (`f64`).
    SpeedMps,
    /// Mean SOC over the batteries (`f64`).
    SocMean,
    /// Fuel used.
    FuelKg,
    /// Fuel used, in litres.
    FuelL,
    /// The driver has arrived at the last stop.
    Finished,
}

/// A start value.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// Real.
    Real(f64),
    /// Integer.
    Integer(i32),
    /// Boolean.
    Boolean(bool),
    /// String.
    String(String),
}

/// One scalar variable of an FMU.
#[derive(Clone, Debug)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Base type.
    pub ty: Type,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// SI unit, empty when dimensionless.
    pub unit: &'static str,
    /// Description.
    pub description: String,
    /// Start value (parameters and inputs; outputs are calculated).
    pub start: Option<Start>,
    /// Where the value lives.
    pub slot: Slot,
}

/// The description of a table variable, its element index filled in
/// (`unit i` → `unit 0`, `battery i` → `battery 0`, `gear i+1` → `gear 1`).
fn describe<S>(v: &Var<S>) -> String {
    let d = v.field.description;
    match v.element {
        None => d.to_string(),
        Some(i) => d
            .replace("unit i", &format!("unit {i}"))
            .replace("battery i", &format!("battery {i}"))
            .replace("gear i+1", &format!("gear {}", i + 1)),
    }
}

fn start_of(kind: Kind, value: f64) -> Start {
    match kind {
        Kind::Real => Start::Real(value),
        Kind::Integer => Start::Integer(value as i32),
        Kind::Boolean => Start::Boolean(value != 0.0),
    }
}

fn from_table<S: 'static>(
    table: &'static [Field<S>],
    defaults: Option<&S>,
    causality: Causality,
    real_variability: Variability,
    keep: impl Fn(&Field<S>) -> bool,
    slot: impl Fn(Var<S>) -> Slot,
) -> Vec<Variable> {
    fields::vars(table)
        .filter(|v| keep(v.field))
        .map(|v| {
            let ty = Type::from(v.field.kind);
            Variable {
                name: v.to_string(),
                ty,
                causality,
                variability: match (causality, ty) {
                    (Causality::Parameter, _) => Variability::Fixed,
                    (_, Type::Real) => real_variability,
                    _ => Variability::Discrete,
                },
                unit: v.field.unit,
                description: describe(&v),
                start: defaults.map(|d| start_of(v.field.kind, v.get(d))),
                slot: slot(v),
            }
        })
        .collect()
}

/// The embedded vehicle the FMUs default to (the host simulation's default).
pub const DEFAULT_VEHICLE: &str = pma_host_sim::scenario::DEFAULT_VEHICLE;
/// The embedded track the plant FMU defaults to.
pub const DEFAULT_TRACK: &str = pma_host_sim::scenario::DEFAULT_TRACK;
/// The controller period and plant step the FMUs default to, s.
pub const DEFAULT_DT_S: f64 = pma_host_sim::scenario::DEFAULT_DT_S;

/// The controller FMU's default parameters: the controller calibrated for
/// [`DEFAULT_VEHICLE`] at [`DEFAULT_DT_S`], start/stop off — the parameters
/// `pma-host-sim run --strategy pma` runs with.
pub fn default_params() -> Params {
    static P: OnceLock<Params> = OnceLock::new();
    *P.get_or_init(|| {
        let train = pma_plant::TrainConfig::preset(DEFAULT_VEHICLE)
            .unwrap_or_else(|| unreachable!("the default vehicle is embedded"));
        match pma_host_sim::calibration::Calibration::for_train(&train, DEFAULT_DT_S) {
            Ok(c) => *c.params.params(),
            // The embedded default vehicle calibrates (tested); the
            // publication's parameters are the fallback.
            Err(_) => Params::vt642(),
        }
    })
}

/// Every variable of `pma.fmu`, by value reference.
pub fn controller() -> &'static [Variable] {
    static V: OnceLock<Vec<Variable>> = OnceLock::new();
    V.get_or_init(|| {
        let p = default_params();
        let mut v = from_table(
            &PARAMS,
            Some(&p),
            Causality::Parameter,
            Variability::Fixed,
            |_| true,
            Slot::Param,
        );
        v.extend(from_table(
            &INPUTS,
            Some(&Inputs::default()),
            Causality::Input,
            Variability::Continuous,
            |_| true,
            Slot::Input,
        ));
        v.extend(from_table(
            &OUTPUTS,
            None,
            Causality::Output,
            Variability::Discrete,
            |_| true,
            Slot::Output,
        ));
        v
    })
}

fn plant_var(
    name: &str,
    ty: Type,
    causality: Causality,
    unit: &'static str,
    description: &str,
    start: Option<Start>,
    slot: PlantSlot,
) -> Variable {
    Variable {
        name: name.to_string(),
        ty,
        causality,
        variability: match (causality, ty) {
            (Causality::Parameter, _) => Variability::Fixed,
            (_, Type::Real) => Variability::Continuous,
            _ => Variability::Discrete,
        },
        unit,
        description: description.to_string(),
        start,
        slot: Slot::Plant(slot),
    }
}

/// Every variable of `pma_plant.fmu`, by value reference.
pub fn plant() -> &'static [Variable] {
    static V: OnceLock<Vec<Variable>> = OnceLock::new();
    V.get_or_init(|| {
        use Causality::{Output, Parameter};
        let soc0 = f64::from(default_params().soc_target);
        let mut v = vec![
            plant_var(
                "track",
                Type::String,
                Parameter,
                "",
                &format!(
                    "Track: an embedded name ({}) or a TOML file path",
                    pma_plant::Track::EMBEDDED.join(", ")
                ),
                Some(Start::String(DEFAULT_TRACK.into())),
                PlantSlot::Track,
            ),
            plant_var(
                "vehicle",
                Type::String,
                Parameter,
                "",
                &format!(
                    "Vehicle: an embedded name ({}) or a TOML file path",
                    pma_plant::TrainConfig::PRESETS.join(", ")
                ),
                Some(Start::String(DEFAULT_VEHICLE.into())),
                PlantSlot::Vehicle,
            ),
            plant_var(
                "soc0",
                Type::Real,
                Parameter,
                "",
                "Initial SOC of every battery, fraction 0..1 (default: the controller's SOC target)",
                Some(Start::Real(soc0)),
                PlantSlot::Soc0,
            ),
            plant_var(
                "dt_s",
                Type::Real,
                Parameter,
                "s",
                "Plant step: a doStep of n * dt_s runs n steps with the commands held",
                Some(Start::Real(DEFAULT_DT_S)),
                PlantSlot::DtS,
            ),
        ];
        v.extend(from_table(
            &OUTPUTS,
            Some(&Outputs::default()),
            Causality::Input,
            Variability::Discrete,
            fields::is_command,
            Slot::Output,
        ));
        v.extend(from_table(
            &INPUTS,
            None,
            Output,
            Variability::Continuous,
            |_| true,
            Slot::Input,
        ));
        v.extend([
            plant_var(
                "position_m",
                Type::Real,
                Output,
                "m",
                "Distance travelled from the first stop",
                None,
                PlantSlot::PositionM,
            ),
            plant_var(
                "speed_mps",
                Type::Real,
                Output,
                "m/s",
                "Vehicle speed (double precision)",
                None,
                PlantSlot::SpeedMps,
            ),
            plant_var(
                "soc_mean",
                Type::Real,
                Output,
                "",
                "Mean SOC over the batteries, fraction (double precision)",
                None,
                PlantSlot::SocMean,
            ),
            plant_var(
                "fuel_kg",
                Type::Real,
                Output,
                "kg",
                "Fuel used since the start",
                None,
                PlantSlot::FuelKg,
            ),
            plant_var(
                "fuel_l",
                Type::Real,
                Output,
                "L",
                "Fuel used since the start, litres at the vehicle's fuel density",
                None,
                PlantSlot::FuelL,
            ),
            plant_var(
                "finished",
                Type::Boolean,
                Output,
                "",
                "The driver has arrived at the last stop: the journey is over",
                None,
                PlantSlot::Finished,
            ),
        ]);
        v
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn the_plant_names_its_signals_like_the_controller() {
        let ctl: BTreeSet<(&str, Causality)> = controller()
            .iter()
            .map(|v| (v.name.as_str(), v.causality))
            .collect();
        for v in plant() {
            if let Slot::Input(_) | Slot::Output(_) = v.slot {
                let mirrored = match v.causality {
                    Causality::Input => Causality::Output,
                    _ => Causality::Input,
                };
                assert!(ctl.contains(&(v.name.as_str(), mirrored)), "{}", v.name);
            }
        }
        let names: Vec<&str> = plant().iter().map(|v| v.name.as_str()).collect();
        for n in [
            "position_m",
            "speed_mps",
            "soc_mean",
            "fuel_kg",
            "battery_soc_1",
        ] {
            assert!(names.contains(&n), "{n}");
        }
    }

    #[test]
    fn defaults_are_the_host_calibration() {
        let train = pma_plant::TrainConfig::preset(DEFAULT_VEHICLE).unwrap();
        let c = pma_host_sim::calibration::Calibration::for_train(&train, DEFAULT_DT_S).unwrap();
        assert_eq!(default_params(), *c.params.params());
        assert_eq!(
            default_params().start_stop,
            pma_core::params::StartStop::Off
        );
    }
}
