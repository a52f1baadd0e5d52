//! The field tables against the structs: every serde field of `Inputs`,
//! `Outputs` and `Params` has exactly one table entry (so a field added to a
//! struct without an entry fails here), names are unique, and every variable
//! reads back what was written.
#![cfg(feature = "serde")]

use pma_core::fields::{self, Field, Kind, SetError, INPUTS, OUTPUTS, PARAMS};
use pma_core::params::Params;
use pma_core::signals::{Inputs, Outputs};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};

/// Field paths of a serialised struct with their array lengths: nested
/// structs as `outer.inner`, arrays of structs as `array.inner` (length),
/// arrays of numbers as the field (length), everything else length 1.
fn paths(v: &Value) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    let Value::Object(map) = v else {
        panic!("not an object: {v}")
    };
    for (k, v) in map {
        match v {
            Value::Array(items) if items.iter().all(Value::is_object) && !items.is_empty() => {
                for (kk, _) in items[0].as_object().unwrap() {
                    out.insert(format!("{k}.{kk}"), items.len());
                }
            }
            Value::Array(items) => {
                out.insert(k.clone(), items.len());
            }
            Value::Object(inner) => {
                for (kk, _) in inner {
                    out.insert(format!("{k}.{kk}"), 1);
                }
            }
            _ => {
                out.insert(k.clone(), 1);
            }
        }
    }
    out
}

fn table_paths<S>(t: &'static [Field<S>]) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    for f in t {
        assert!(
            out.insert(f.path.to_string(), f.count).is_none(),
            "two entries for `{}`",
            f.path
        );
    }
    out
}

#[test]
fn every_struct_field_has_one_entry() {
    let inputs = serde_json::to_value(Inputs::default()).unwrap();
    assert_eq!(table_paths(&INPUTS), paths(&inputs), "Inputs");
    let outputs = serde_json::to_value(Outputs::default()).unwrap();
    assert_eq!(table_paths(&OUTPUTS), paths(&outputs), "Outputs");
    let params = serde_json::to_value(Params::vt642()).unwrap();
    assert_eq!(table_paths(&PARAMS), paths(&params), "Params");
}

#[test]
fn names_are_unique_over_inputs_outputs_and_params() {
    let mut seen = BTreeSet::new();
    let names = fields::vars(&INPUTS)
        .map(|v| v.to_string())
        .chain(fields::vars(&OUTPUTS).map(|v| v.to_string()))
        .chain(fields::vars(&PARAMS).map(|v| v.to_string()));
    for n in names {
        assert!(seen.insert(n.clone()), "`{n}` twice");
    }
    assert!(seen.contains("engine_power_w_0") && seen.contains("battery_soc_3"));
    assert!(seen.contains("gear_ratios_5") && seen.contains("ts_s"));
}

/// Writes a distinct value into every variable, then reads all back: each
/// accessor reaches its own field (no two entries share a place) and the
/// flat index and the name lookup agree.
fn round_trip<S: Default>(t: &'static [Field<S>]) {
    let mut s = S::default();
    let n = fields::var_count(t);
    let value = |i: usize, kind: Kind| match kind {
        Kind::Real => 0.5 + i as f64,
        Kind::Integer => 1.0 + (i % 2) as f64,
        Kind::Boolean => 1.0,
    };
    for i in 0..n {
        let v = fields::var(t, i).unwrap();
        v.set(&mut s, value(i, v.field.kind)).unwrap();
        assert_eq!(fields::find(t, &v.to_string()), Some(i), "{v}");
    }
    for i in 0..n {
        let v = fields::var(t, i).unwrap();
        assert_eq!(v.get(&s), value(i, v.field.kind), "{v}");
    }
    assert!(fields::var(t, n).is_none());
    assert_eq!(fields::find(t, "no_such_variable"), None);
}

#[test]
fn every_variable_reads_back_what_was_written() {
    round_trip(&INPUTS);
    round_trip(&OUTPUTS);
    round_trip(&PARAMS);
}

#[test]
fn values_the_field_cannot_hold_are_errors() {
    let mut p = Params::vt642();
    let at = |name: &str| fields::var(&PARAMS, fields::find(&PARAMS, name).unwrap()).unwrap();
    assert_eq!(at("topology").set(&mut p, 4.0), Err(SetError::OutOfRange));
    assert_eq!(at("start_stop").set(&mut p, 1.5), Err(SetError::NotInteger));
    assert_eq!(
        at("battery_cells_series").set(&mut p, -1.0),
        Err(SetError::OutOfRange)
    );
    assert_eq!(at("units").set(&mut p, f64::NAN), Err(SetError::NotInteger));
    assert_eq!(p, Params::vt642(), "a refused write leaves the field");
    at("start_stop").set(&mut p, 2.0).unwrap();
    assert_eq!(p.start_stop, pma_core::params::StartStop::Always);
    let mut o = Outputs::default();
    let mode = fields::var(&OUTPUTS, fields::find(&OUTPUTS, "mode").unwrap()).unwrap();
    assert_eq!(mode.set(&mut o, 9.0), Err(SetError::OutOfRange));
    mode.set(&mut o, 8.0).unwrap();
    assert_eq!(o.mode, pma_core::signals::Mode::Safe);
}

#[test]
fn commands_are_the_unit_demands_and_the_friction_brake() {
    let commands: Vec<&str> = OUTPUTS
        .iter()
        .filter(|f| fields::is_command(f))
        .map(|f| f.name)
        .collect();
    assert_eq!(
        commands,
        [
            "engine_power_w",
            "mg_power_w",
            "engine_on",
            "clutch_closed_request",
            "gear_request",
            "friction_brake_power_w"
        ]
    );
}
