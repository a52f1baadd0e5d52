//! The `--fault` grammar (see [`super`]): a specification parsed into a
//! [`FaultSpec`] and checked against a train.

use anyhow::{bail, Result};
use pma_plant::faults::PlantFault;
use pma_plant::TrainConfig;
use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

/// `--help` text of `--fault` (kept beside the grammar it describes).
pub const FAULT_HELP: &str =
    "Injects a fault (repeatable): KIND[:ITEM,...], ITEM = key=value or the main value; \
at=<n>s|<n>m|<n>km starts it at a time or position (default at=0s). Kinds: \
engine-fail[:unit=U]; mg-overtemp[:unit=U,cooling=F] (cooling left, default 0.05); \
contactor-open[:battery=B]; aux-step:Kx (load x K, 1..=10); soc-stuck[:battery=B]; \
soc-bias:+D[,battery=B]; current-sensor:zero|stuck|invert|GAIN[,battery=B]; \
gear-signal-loss[:unit=U]. Example: --fault engine-fail:unit=1,at=600s";

/// Where a fault starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultStart {
    /// At this simulated time, s.
    Time(f64),
    /// When the train passes this position, m.
    Position(f64),
}

impl FaultStart {
    /// True once the fault has started at simulated time `time_s` and
    /// position `position_m`.
    pub fn reached(&self, time_s: f64, position_m: f64) -> bool {
        match *self {
            FaultStart::Time(t) => time_s >= t,
            FaultStart::Position(x) => position_m >= x,
        }
    }
}

impl fmt::Display for FaultStart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FaultStart::Time(t) => write!(f, "{t}s"),
            FaultStart::Position(x) => write!(f, "{x}m"),
        }
    }
}

/// How a battery current sensor fails.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CurrentFailure {
    /// Reads 0 A (open circuit / dead sensor).
    Zero,
    /// Frozen at its reading when the fault starts.
    Stuck,
    /// Wrong sign (reversed mounting or wiring).
    Invert,
    /// Reads `gain` × the true current (calibration fault), `gain` finite, ≠ 1.
    Gain(f64),
}

/// A sensor fault (between the plant's measurements and the controller's inputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SensorFault {
    /// The SOC estimate of `battery` freezes at its value at the start.
    SocStuck {
        /// Battery index, 0-based.
        battery: usize,
    },
    /// The SOC estimate of `battery` is offset by `bias` (fraction); the
    /// reported estimate stays a fraction in 0..=1, as a BMS reports it.
    SocBias {
        /// Battery index, 0-based.
        battery: usize,
        /// Offset, fraction, `-1..=1`, `!= 0`.
        bias: f64,
    },
    /// The current sensor of `battery` fails.
    CurrentSensor {
        /// Battery index, 0-based.
        battery: usize,
        /// How it fails.
        mode: CurrentFailure,
    },
    /// The gear-selection signal to `unit`'s gearbox is lost: its control
    /// unit shifts by its own limp-home program ([`LimpHomeShift`]) instead
    /// of the controller's requests (the engaged-gear feedback still reaches
    /// the controller).
    GearSignalLoss {
        /// Power unit index, 0-based.
        unit: usize,
    },
}

/// A component or a sensor fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// In the plant.
    Plant(PlantFault),
    /// In a sensor or signal path.
    Sensor(SensorFault),
}

/// One parsed `--fault` specification.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultSpec {
    /// What fails.
    pub kind: FaultKind,
    /// When or where it starts.
    pub start: FaultStart,
    /// The specification as written (for reports).
    pub text: String,
}

impl fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// Every kind name of the grammar.
pub const KINDS: &[&str] = &[
    "engine-fail",
    "mg-overtemp",
    "contactor-open",
    "aux-step",
    "soc-stuck",
    "soc-bias",
    "current-sensor",
    "gear-signal-loss",
];

fn number(kind: &str, key: &str, v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{kind}: {key}={v} is not a finite number")),
    }
}

fn index(kind: &str, key: &str, v: &str) -> Result<usize, String> {
    v.trim()
        .parse::<usize>()
        .map_err(|_| format!("{kind}: {key}={v} is not an index (0, 1, ...)"))
}

/// Parses a time (`<n>s`) or a position (`<n>m`, `<n>km`) of the `at=` key
/// for fault `kind` (also the grammar of `pil --ecu-fault`).
///
/// # Errors
/// No unit, not a finite number, negative.
pub fn start(kind: &str, v: &str) -> Result<FaultStart, String> {
    let v = v.trim();
    let (num, scale, time) = if let Some(n) = v.strip_suffix("km") {
        (n, 1000.0, false)
    } else if let Some(n) = v.strip_suffix('m') {
        (n, 1.0, false)
    } else if let Some(n) = v.strip_suffix('s') {
        (n, 1.0, true)
    } else {
        return Err(format!(
            "{kind}: at={v} needs a unit: s (time), m or km (position)"
        ));
    };
    let x = number(kind, "at", num)? * scale;
    if x < 0.0 {
        return Err(format!("{kind}: at={v} must not be negative"));
    }
    Ok(if time {
        FaultStart::Time(x)
    } else {
        FaultStart::Position(x)
    })
}

/// Parses one `--fault` specification (grammar in the module doc).
///
/// # Errors
/// A one-line message naming the specification part and the rule broken.
pub fn parse_spec(text: &str) -> Result<FaultSpec, String> {
    let t = text.trim();
    let (kind, rest) = match t.split_once(':') {
        Some((k, r)) => (k.trim(), r),
        None => (t, ""),
    };
    if !KINDS.contains(&kind) {
        return Err(format!(
            "unknown fault `{kind}` (known: {})",
            KINDS.join(", ")
        ));
    }
    let mut keys: BTreeMap<&str, &str> = BTreeMap::new();
    let mut main: Option<&str> = None;
    for item in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match item.split_once('=') {
            Some((k, v)) => {
                let k = k.trim();
                if keys.insert(k, v.trim()).is_some() {
                    return Err(format!("{kind}: `{k}` given twice"));
                }
            }
            None => {
                if main.replace(item).is_some() {
                    return Err(format!(
                        "{kind}: more than one value without a key (`{item}`)"
                    ));
                }
            }
        }
    }
    let allowed: &[&str] = match kind {
        "engine-fail" | "gear-signal-loss" => &["unit", "at"],
        "mg-overtemp" => &["unit", "cooling", "at"],
        "contactor-open" | "soc-stuck" => &["battery", "at"],
        "aux-step" => &["factor", "at"],
        "soc-bias" => &["bias", "battery", "at"],
        _ => &["mode", "battery", "at"], // current-sensor
    };
    for k in keys.keys() {
        if !allowed.contains(k) {
            return Err(format!(
                "{kind}: unknown key `{k}` (allowed: {})",
                allowed.join(", ")
            ));
        }
    }
    let main_key = match kind {
        "aux-step" => Some("factor"),
        "soc-bias" => Some("bias"),
        "current-sensor" => Some("mode"),
        _ => None,
    };
    let main_value = match (main, main_key) {
        (Some(v), Some(k)) => {
            if keys.contains_key(k) {
                return Err(format!("{kind}: `{v}` and `{k}=` both given"));
            }
            Some(v)
        }
        (Some(v), None) => {
            return Err(format!(
                "{kind}: `{v}` needs a key (allowed: {})",
                allowed.join(", ")
            ))
        }
        (None, Some(k)) => keys.get(k).copied(),
        (None, None) => None,
    };
    let unit = keys
        .get("unit")
        .map(|v| index(kind, "unit", v))
        .transpose()?
        .unwrap_or(0);
    let battery = keys
        .get("battery")
        .map(|v| index(kind, "battery", v))
        .transpose()?
        .unwrap_or(0);
    let at = keys
        .get("at")
        .map(|v| start(kind, v))
        .transpose()?
        .unwrap_or(FaultStart::Time(0.0));
    let kind_v = match kind {
        "engine-fail" => FaultKind::Plant(PlantFault::EngineFailure { unit }),
        "mg-overtemp" => {
            let remaining = keys
                .get("cooling")
                .map(|v| number(kind, "cooling", v))
                .transpose()?
                .unwrap_or(0.05);
            if !(remaining > 0.0 && remaining <= 1.0) {
                return Err(format!(
                    "{kind}: cooling={remaining} must be the fraction of the cooling left, in (0, 1]"
                ));
            }
            FaultKind::Plant(PlantFault::MgCoolingFailure { unit, remaining })
        }
        "contactor-open" => FaultKind::Plant(PlantFault::ContactorOpen { battery }),
        "aux-step" => {
            let Some(v) = main_value else {
                return Err(format!(
                    "{kind}: the load factor is missing (e.g. aux-step:2x)"
                ));
            };
            let f = number(kind, "factor", v.strip_suffix(['x', 'X']).unwrap_or(v))?;
            if !(1.0..=pma_plant::faults::MAX_AUX_FACTOR).contains(&f) {
                return Err(format!(
                    "{kind}: factor {v} must be in 1..={}",
                    pma_plant::faults::MAX_AUX_FACTOR
                ));
            }
            FaultKind::Plant(PlantFault::AuxLoadStep { factor: f })
        }
        "soc-stuck" => FaultKind::Sensor(SensorFault::SocStuck { battery }),
        "soc-bias" => {
            let Some(v) = main_value else {
                return Err(format!(
                    "{kind}: the offset is missing (e.g. soc-bias:+0.1)"
                ));
            };
            let bias = number(kind, "bias", v)?;
            if !(-1.0..=1.0).contains(&bias) || bias == 0.0 {
                return Err(format!(
                    "{kind}: bias {v} must be a non-zero SOC fraction in -1..=1 (+0.1 = 10 %)"
                ));
            }
            FaultKind::Sensor(SensorFault::SocBias { battery, bias })
        }
        "current-sensor" => {
            let mode = match main_value.unwrap_or("zero") {
                "zero" => CurrentFailure::Zero,
                "stuck" => CurrentFailure::Stuck,
                "invert" => CurrentFailure::Invert,
                g => {
                    let gain = number(kind, "mode", g).map_err(|_| {
                        format!("{kind}: mode `{g}` is not zero, stuck, invert or a gain")
                    })?;
                    if gain == 1.0 {
                        return Err(format!("{kind}: a gain of 1 is no fault"));
                    }
                    CurrentFailure::Gain(gain)
                }
            };
            FaultKind::Sensor(SensorFault::CurrentSensor { battery, mode })
        }
        _ => FaultKind::Sensor(SensorFault::GearSignalLoss { unit }),
    };
    Ok(FaultSpec {
        kind: kind_v,
        start: at,
        text: t.to_string(),
    })
}

impl FromStr for FaultSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        parse_spec(s)
    }
}

impl FaultSpec {
    /// Checks that the fault fits the train (units and batteries exist, the
    /// unit has the component).
    ///
    /// # Errors
    /// A one-line message naming the specification and the rule.
    pub fn check(&self, cfg: &TrainConfig) -> Result<()> {
        let bad = |what: &str, i: usize, n: usize| -> Result<()> {
            if i >= n {
                bail!(
                    "--fault {}: {what} {i} does not exist (the train has {n} {what}{})",
                    self.text,
                    if n == 1 { "" } else { "s" }
                );
            }
            Ok(())
        };
        match self.kind {
            FaultKind::Plant(p) => {
                if let Err(e) = p.check(cfg) {
                    bail!("--fault {}: {e}", self.text);
                }
            }
            FaultKind::Sensor(SensorFault::SocStuck { battery })
            | FaultKind::Sensor(SensorFault::SocBias { battery, .. })
            | FaultKind::Sensor(SensorFault::CurrentSensor { battery, .. }) => {
                bad("battery", battery, cfg.batteries.len())?;
            }
            FaultKind::Sensor(SensorFault::GearSignalLoss { unit }) => {
                bad("unit", unit, cfg.units.len())?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grammar_examples_parse() {
        let f = parse_spec("engine-fail:unit=1,at=600s").unwrap();
        assert_eq!(
            f.kind,
            FaultKind::Plant(PlantFault::EngineFailure { unit: 1 })
        );
        assert_eq!(f.start, FaultStart::Time(600.0));
        let f = parse_spec("contactor-open:at=12km").unwrap();
        assert_eq!(f.start, FaultStart::Position(12_000.0));
        let f = parse_spec("aux-step:2x").unwrap();
        assert_eq!(
            f.kind,
            FaultKind::Plant(PlantFault::AuxLoadStep { factor: 2.0 })
        );
        let f = parse_spec("soc-bias:+0.1,battery=1").unwrap();
        assert_eq!(
            f.kind,
            FaultKind::Sensor(SensorFault::SocBias {
                battery: 1,
                bias: 0.1
            })
        );
        let f = parse_spec("current-sensor:invert").unwrap();
        assert_eq!(
            f.kind,
            FaultKind::Sensor(SensorFault::CurrentSensor {
                battery: 0,
                mode: CurrentFailure::Invert
            })
        );
        assert_eq!(
            parse_spec("current-sensor").unwrap().kind,
            FaultKind::Sensor(SensorFault::CurrentSensor {
                battery: 0,
                mode: CurrentFailure::Zero
            })
        );
        let f = parse_spec("mg-overtemp:unit=0,cooling=0.1,at=100m").unwrap();
        assert_eq!(
            f.kind,
            FaultKind::Plant(PlantFault::MgCoolingFailure {
                unit: 0,
                remaining: 0.1
            })
        );
        assert_eq!(f.start, FaultStart::Position(100.0));
        assert!(parse_spec("gear-signal-loss").is_ok());
        assert!(parse_spec("soc-stuck:battery=1,at=0s").is_ok());
    }

    #[test]
    fn bad_specs_are_one_line_errors() {
        for bad in [
            "",
            "engine",
            "engine-fail:unit=x",
            "engine-fail:unit=-1",
            "engine-fail:at=600",
            "engine-fail:at=-5s",
            "engine-fail:at=NaNs",
            "engine-fail:wheel=1",
            "engine-fail:unit=1,unit=0",
            "engine-fail:1",
            "aux-step",
            "aux-step:0.5x",
            "aux-step:20x",
            "aux-step:inf",
            "soc-bias",
            "soc-bias:0",
            "soc-bias:+2",
            "soc-bias:0.1,bias=0.2",
            "current-sensor:melted",
            "current-sensor:1",
            "mg-overtemp:cooling=0",
            "mg-overtemp:cooling=1.5",
        ] {
            match parse_spec(bad) {
                Ok(f) => panic!("`{bad}` accepted as {f:?}"),
                Err(e) => assert!(!e.contains('\n') && !e.is_empty(), "{bad}: {e}"),
            }
        }
    }

    #[test]
    fn check_names_missing_units() {
        let cfg = TrainConfig::preset("vt642-hybrid").unwrap();
        let e = parse_spec("engine-fail:unit=3")
            .unwrap()
            .check(&cfg)
            .unwrap_err();
        assert!(e.to_string().contains("unit=3"), "{e}");
        let e = parse_spec("soc-stuck:battery=2")
            .unwrap()
            .check(&cfg)
            .unwrap_err();
        assert!(e.to_string().contains("battery 2"), "{e}");
        assert!(parse_spec("gear-signal-loss:unit=1")
            .unwrap()
            .check(&cfg)
            .is_ok());
    }
}
