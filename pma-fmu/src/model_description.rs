//! `modelDescription.xml` of both FMUs, written from [`crate::variables`],
//! and the GUID that ties an XML file to the shared library of the same
//! build.
//!
//! The GUID is a 128-bit FNV-1a fingerprint of the whole description (every
//! name, type, unit, causality, variability, start value and description,
//! and the crate version) computed by the same code in the library at
//! `fmi2Instantiate` and in the writer (`pma-fmu-describe`): an XML file
//! from another build with any difference in the interface or the defaults
//! is refused at instantiation. The same library serves both FMUs; the GUID
//! passed to `fmi2Instantiate` selects the model.

use crate::variables::{self, Causality, Start, Type, Variable};
use std::fmt::Write as _;
use std::sync::OnceLock;

/// Which of the two FMUs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Which {
    /// `pma.fmu`: the controller.
    Controller,
    /// `pma_plant.fmu`: the train with its driver on a track.
    Plant,
}

impl Which {
    /// Both, in build order.
    pub const ALL: [Which; 2] = [Which::Controller, Which::Plant];

    /// The model identifier: the FMU's file stem and its library's name.
    pub const fn model_identifier(self) -> &'static str {
        match self {
            Which::Controller => "pma",
            Which::Plant => "pma_plant",
        }
    }

    /// The FMU's variables.
    pub fn variables(self) -> &'static [Variable] {
        match self {
            Which::Controller => variables::controller(),
            Which::Plant => variables::plant(),
        }
    }

    fn description(self) -> &'static str {
        match self {
            Which::Controller => {
                "Causal real-time power management algorithm for hybrid off-highway propulsion \
                 (Schalk & Aschemann, Energies 2017): one controller step per Ts; parameters \
                 default to the controller calibrated for the vt642-hybrid train"
            }
            Which::Plant => {
                "Hybrid diesel multiple unit (two power units: engine, MG, battery, gearbox) \
                 with its timetable driver on a track; inputs are the PMA's commands, \
                 outputs its measurements"
            }
        }
    }

    /// `true` when the FMU can save and restore its state.
    const fn can_get_and_set_state(self) -> bool {
        true
    }
}

/// SI base-unit exponents `(kg, m, s, A, K, rad)` and factor of each unit
/// the field tables use.
fn base_unit(unit: &str) -> Option<([i8; 6], f64)> {
    Some(match unit {
        "W" => ([1, 2, -3, 0, 0, 0], 1.0),
        "J/kg" => ([0, 2, -2, 0, 0, 0], 1.0),
        "V" => ([1, 2, -3, -1, 0, 0], 1.0),
        "A" => ([0, 0, 0, 1, 0, 0], 1.0),
        "Ah" => ([0, 0, 1, 1, 0, 0], 3600.0),
        "K" => ([0, 0, 0, 0, 1, 0], 1.0),
        "s" => ([0, 0, 1, 0, 0, 0], 1.0),
        "kg" => ([1, 0, 0, 0, 0, 0], 1.0),
        "m" => ([0, 1, 0, 0, 0, 0], 1.0),
        "m2" => ([0, 2, 0, 0, 0, 0], 1.0),
        "L" => ([0, 3, 0, 0, 0, 0], 1e-3),
        "m/s" => ([0, 1, -1, 0, 0, 0], 1.0),
        "m/s2" => ([0, 1, -2, 0, 0, 0], 1.0),
        "rad/s" => ([0, 0, -1, 0, 0, 1], 1.0),
        "rad" => ([0, 0, 0, 0, 0, 1], 1.0),
        "kg/m3" => ([1, -3, 0, 0, 0, 0], 1.0),
        "kg/L" => ([1, -3, 0, 0, 0, 0], 1e3),
        _ => return None,
    })
}

/// `text` with the five XML special characters escaped.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

fn start_text(s: &Start) -> String {
    match s {
        // `{:?}` writes the shortest text that reads back to the same f64.
        Start::Real(x) => format!("{x:?}"),
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => b.to_string(),
        Start::String(t) => escape(t),
    }
}

/// The description with `guid` in its `guid` attribute.
fn render(which: Which, guid: &str) -> String {
    let vars = which.variables();
    let mut x = String::new();
    let id = which.model_identifier();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{guid}" description="{}" generationTool="pma-fmu {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        escape(which.description()),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{id}" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="{}" canSerializeFMUstate="false" canNotUseMemoryManagementFunctions="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0"/>"#,
        which.can_get_and_set_state()
    );
    let mut units: Vec<&str> = vars
        .iter()
        .map(|v| v.unit)
        .filter(|u| !u.is_empty())
        .collect();
    units.sort_unstable();
    units.dedup();
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in units {
        let _ = write!(x, r#"    <Unit name="{}">"#, escape(u));
        if let Some((exp, factor)) = base_unit(u) {
            let _ = write!(x, "<BaseUnit");
            for (name, e) in ["kg", "m", "s", "A", "K", "rad"].iter().zip(exp) {
                if e != 0 {
                    let _ = write!(x, r#" {name}="{e}""#);
                }
            }
            if factor != 1.0 {
                let _ = write!(x, r#" factor="{factor:?}""#);
            }
            let _ = write!(x, "/>");
        }
        let _ = writeln!(x, "</Unit>");
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let step = match which {
        Which::Controller => f64::from(variables::default_params().ts_s),
        Which::Plant => variables::DEFAULT_DT_S,
    };
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0.0" stepSize="{step:?}"/>"#
    );
    let _ = writeln!(x, "  <ModelVariables>");
    for (vr, v) in vars.iter().enumerate() {
        let _ = write!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{vr}" description="{}" causality="{}" variability="{}""#,
            escape(&v.name),
            escape(&v.description),
            v.causality.xml(),
            v.variability.xml()
        );
        if v.causality == Causality::Output {
            let _ = write!(x, r#" initial="calculated""#);
        }
        let _ = write!(x, "><{}", v.ty.xml());
        if v.ty == Type::Real && !v.unit.is_empty() {
            let _ = write!(x, r#" unit="{}""#, escape(v.unit));
        }
        if let Some(s) = &v.start {
            let _ = write!(x, r#" start="{}""#, start_text(s));
        }
        let _ = writeln!(x, "/></ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    for section in ["Outputs", "InitialUnknowns"] {
        let _ = writeln!(x, "    <{section}>");
        for i in &outputs {
            let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
        }
        let _ = writeln!(x, "    </{section}>");
    }
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// 64-bit FNV-1a of `bytes` from `seed`.
fn fnv1a(seed: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(seed, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The GUID of `which` in this build.
pub fn guid(which: Which) -> &'static str {
    static G: [OnceLock<String>; 2] = [OnceLock::new(), OnceLock::new()];
    G[which as usize].get_or_init(|| {
        let body = render(which, "");
        let a = fnv1a(0xcbf2_9ce4_8422_2325, body.as_bytes());
        let b = fnv1a(0x8422_2325_cbf2_9ce4, body.as_bytes());
        format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        )
    })
}

/// The complete `modelDescription.xml` of `which`.
pub fn model_description(which: Which) -> String {
    render(which, guid(which))
}

/// The model whose GUID is `guid`, if it is one of this build's.
pub fn which_by_guid(guid_text: &str) -> Option<Which> {
    Which::ALL.into_iter().find(|w| guid(*w) == guid_text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_unit_has_its_base_units() {
        for w in Which::ALL {
            for v in w.variables() {
                if !v.unit.is_empty() {
                    assert!(
                        base_unit(v.unit).is_some(),
                        "unit `{}` of {}",
                        v.unit,
                        v.name
                    );
                }
            }
        }
    }

    #[test]
    fn guids_differ_and_select_their_model() {
        assert_ne!(guid(Which::Controller), guid(Which::Plant));
        assert_eq!(which_by_guid(guid(Which::Plant)), Some(Which::Plant));
        assert_eq!(
            which_by_guid("{00000000-0000-0000-0000-000000000000}"),
            None
        );
        assert!(model_description(Which::Controller).contains(guid(Which::Controller)));
    }

    #[test]
    fn descriptions_are_escaped() {
        let x = model_description(Which::Controller);
        assert!(x.contains("&gt;= 0"), "the `>= 0` of the descriptions");
        assert!(!x.contains(">= 0"));
        // Start values read back to the defaults.
        let ts = format!("{:?}", f64::from(variables::default_params().ts_s));
        assert!(x.contains(r#"name="ts_s""#) && x.contains(&ts));
    }
}
