//! Time series of a run (sampled every `sample_period_s`) and their CSV form.
//!
//! The CSV has one row per sample and a header row: the fields of [`Sample`]
//! in order (`time_s,position_m,…,fuel_l`), then three columns per battery `k`
//! (0-based, the vehicle's `[[batteries]]` order): `battery{k}_voltage_v`
//! (terminal voltage, V), `battery{k}_current_a` (terminal current, A,
//! **positive when discharging**, DESIGN §3) and `battery{k}_soc` (fraction
//! 0..=1). Voltage and current of a row are the values of the last plant
//! sub-step before `time_s`, the SOC the state at `time_s`
//! ([`crate::identification`] reads these columns from a run's CSV or from a
//! bench log that has them).

use anyhow::{Context, Result};
use pma_core::signals::{DriveEvent, Mode};
use serde::Serialize;
use std::path::Path;

/// Terminal values of one battery in a [`Sample`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BatterySample {
    /// Terminal voltage, V.
    pub voltage_v: f64,
    /// Terminal current, A (+ discharging).
    pub current_a: f64,
    /// State of charge, fraction.
    pub soc: f64,
}

/// The CSV columns of battery `k`: `[voltage, current, SOC]` (module doc).
pub fn battery_columns(k: usize) -> [String; 3] {
    [
        format!("battery{k}_voltage_v"),
        format!("battery{k}_current_a"),
        format!("battery{k}_soc"),
    ]
}

/// One sample of a run's time series. Powers are sums over the power units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Simulated time, s.
    pub time_s: f64,
    /// Position along the journey, m.
    pub position_m: f64,
    /// Vehicle speed, m/s.
    pub speed_mps: f64,
    /// Speed limit at the position, m/s.
    pub speed_limit_mps: f64,
    /// Altitude at the position, m.
    pub altitude_m: f64,
    /// Traction power request at the gearbox inputs, W (+ drive, − brake).
    pub request_w: f64,
    /// Commanded engine gross brake power, W (sum).
    pub engine_power_w: f64,
    /// Commanded MG mechanical power, W (sum; + motor, − generator).
    pub mg_power_w: f64,
    /// Commanded friction-brake power, W.
    pub friction_brake_w: f64,
    /// Battery SOC (capacity-weighted mean), fraction.
    pub soc: f64,
    /// SOC target, fraction.
    pub soc_target: f64,
    /// Energy-cost-equivalent charge factor ϱ (eqs. 28–31); `None` when the
    /// strategy has none (an empty CSV field).
    pub charge_factor: Option<f64>,
    /// Operation mode.
    #[serde(serialize_with = "ser_mode")]
    pub mode: Mode,
    /// Drive event.
    #[serde(serialize_with = "ser_event")]
    pub drive_event: DriveEvent,
    /// Gear of power unit 0.
    pub gear: u8,
    /// Number of engines running.
    pub engines_on: u8,
    /// Fuel burnt so far, L.
    pub fuel_l: f64,
    /// Per battery, in the vehicle's order (written as the `battery{k}_…`
    /// columns after the fields above).
    #[serde(skip)]
    pub batteries: Vec<BatterySample>,
}

fn ser_mode<S: serde::Serializer>(m: &Mode, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(m.name())
}

fn ser_event<S: serde::Serializer>(e: &DriveEvent, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(e.name())
}

/// The header of [`Sample`]'s own fields, as serde names them.
fn sample_header(s: &Sample) -> Result<csv::StringRecord> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(s)?;
    let bytes = w.into_inner().context("cannot encode the CSV header")?;
    let mut r = csv::Reader::from_reader(bytes.as_slice());
    Ok(r.headers()?.clone())
}

/// Writes `samples` as CSV (module doc: the fields of [`Sample`], then the
/// battery columns) to `path`.
pub fn write_csv(path: &Path, samples: &[Sample]) -> Result<()> {
    let ctx = || format!("cannot write {}", path.display());
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    if let Some(first) = samples.first() {
        let mut header = sample_header(first).with_context(ctx)?;
        for k in 0..first.batteries.len() {
            for c in battery_columns(k) {
                header.push_field(&c);
            }
        }
        w.write_record(&header).with_context(ctx)?;
    }
    for s in samples {
        // Without headers the csv serializer flattens the battery structs.
        w.serialize((s, &s.batteries)).with_context(ctx)?;
    }
    w.flush().with_context(ctx)?;
    Ok(())
}

/// One column of a time series, as the CSV of [`write_csv`] holds it.
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Real values; a missing value (an empty CSV field) is NaN.
    F64(Vec<f64>),
    /// Integers (gear, engines on).
    Int(Vec<i64>),
    /// Names (mode, drive event).
    Str(Vec<String>),
}

/// The time series as columns, named and ordered as the CSV header of
/// [`write_csv`] (`time_s` first, the battery columns last; units in the
/// names, see [`Sample`]): taken from the same serialisation as the CSV, so a
/// field added to [`Sample`] is a column here too. A column is
/// [`Column::Str`] when its values are names, [`Column::Int`] when they are
/// all integers, else [`Column::F64`] (an absent value is NaN).
pub fn columns(samples: &[Sample]) -> Vec<(String, Column)> {
    let mut raw: Vec<(String, Vec<serde_json::Value>)> = Vec::new();
    for s in samples {
        let Ok(serde_json::Value::Object(m)) = serde_json::to_value(s) else {
            continue;
        };
        let mut row: Vec<(String, serde_json::Value)> = m.into_iter().collect();
        for (k, b) in s.batteries.iter().enumerate() {
            let Ok(serde_json::Value::Object(bm)) = serde_json::to_value(b) else {
                continue;
            };
            row.extend(
                battery_columns(k)
                    .into_iter()
                    .zip(bm.into_iter().map(|(_, v)| v)),
            );
        }
        if raw.is_empty() {
            raw = row
                .iter()
                .map(|(k, _)| (k.clone(), Vec::with_capacity(samples.len())))
                .collect();
        }
        for ((_, col), (_, v)) in raw.iter_mut().zip(row) {
            col.push(v);
        }
    }
    raw.into_iter()
        .map(|(name, values)| {
            let col = if !values.is_empty() && values.iter().all(serde_json::Value::is_string) {
                Column::Str(
                    values
                        .into_iter()
                        .map(|v| v.as_str().unwrap_or_default().to_string())
                        .collect(),
                )
            } else if !values.is_empty() && values.iter().all(serde_json::Value::is_i64) {
                Column::Int(
                    values
                        .iter()
                        .map(|v| v.as_i64().unwrap_or_default())
                        .collect(),
                )
            } else {
                Column::F64(
                    values
                        .iter()
                        .map(|v| v.as_f64().unwrap_or(f64::NAN))
                        .collect(),
                )
            };
            (name, col)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_header_and_names() {
        let dir = std::env::temp_dir().join(format!("pma-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let s = Sample {
            time_s: 1.0,
            position_m: 2.0,
            speed_mps: 3.0,
            speed_limit_mps: 22.0,
            altitude_m: 480.0,
            request_w: 1e5,
            engine_power_w: 5e4,
            mg_power_w: 5e4,
            friction_brake_w: 0.0,
            soc: 0.55,
            soc_target: 0.55,
            charge_factor: Some(1.0),
            mode: Mode::Combined,
            drive_event: DriveEvent::Acceleration,
            gear: 2,
            engines_on: 2,
            fuel_l: 0.1,
            batteries: vec![
                BatterySample {
                    voltage_v: 660.5,
                    current_a: 120.25,
                    soc: 0.55,
                },
                BatterySample {
                    voltage_v: 690.0,
                    current_a: -80.0,
                    soc: 0.5,
                },
            ],
        };
        write_csv(&path, std::slice::from_ref(&s)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines = text.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with("time_s,position_m,speed_mps"));
        let row = lines.next().unwrap();
        assert!(row.contains(",combined,acceleration,2,2,"), "{row}");
        assert!(header.ends_with(
            ",fuel_l,battery0_voltage_v,battery0_current_a,battery0_soc,\
             battery1_voltage_v,battery1_current_a,battery1_soc"
        ));
        assert!(
            row.ends_with(",0.1,660.5,120.25,0.55,690.0,-80.0,0.5"),
            "{row}"
        );
        assert_eq!(header.split(',').count(), row.split(',').count());
        // The columns are the CSV's, in its order.
        let cols = columns(std::slice::from_ref(&s));
        let names: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names.join(","), header);
        assert_eq!(cols[0].1, Column::F64(vec![1.0]));
        assert_eq!(cols[12].1, Column::Str(vec!["combined".into()]));
        assert_eq!(cols[14].1, Column::Int(vec![2]));
        assert_eq!(cols[18].1, Column::F64(vec![120.25]));
        let none = Sample {
            charge_factor: None,
            ..s.clone()
        };
        match &columns(&[s, none])[11] {
            (name, Column::F64(v)) => {
                assert_eq!(name, "charge_factor");
                assert!(v[0] == 1.0 && v[1].is_nan());
            }
            other => panic!("{other:?}"),
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
