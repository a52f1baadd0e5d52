//! A sweep's rows as flat records (the grid values, the summary fields, the
//! error), as CSV, as JSON and as a terminal table.

use super::{Base, Grid, Row};
use anyhow::{Context, Result};
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// One flat record: `(column, value)` in column order.
#[derive(Clone, Debug, PartialEq)]
pub struct Flat(pub Vec<(String, Value)>);

impl Serialize for Flat {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl Row {
    /// The flat record: the point's values under their keys, then the
    /// summary's fields except those named like a point key (the grid value
    /// stands), `mode_share` spread into `mode_share_<mode>`, then `error`
    /// (null when the run succeeded).
    pub fn flat(&self) -> Flat {
        let mut out: Vec<(String, Value)> = self.point.clone();
        if let Some(Value::Object(s)) = &self.summary {
            for (k, v) in s {
                if self.point.iter().any(|(p, _)| p == k) {
                    continue;
                }
                match (k.as_str(), v) {
                    ("mode_share", Value::Object(shares)) => {
                        for (mode, share) in shares {
                            out.push((format!("mode_share_{mode}"), share.clone()));
                        }
                    }
                    _ => out.push((k.clone(), v.clone())),
                }
            }
        }
        out.push((
            "error".into(),
            self.error.clone().map(Value::String).unwrap_or(Value::Null),
        ));
        Flat(out)
    }
}

/// Every column of `rows`, in first-seen order (`error` last).
pub fn columns(rows: &[Flat]) -> Vec<String> {
    let mut cols: Vec<String> = Vec::new();
    for r in rows {
        for (k, _) in &r.0 {
            if k != "error" && !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    cols.push("error".into());
    cols
}

/// A value as a CSV field: empty for null, text as is, numbers and booleans
/// as JSON writes them, arrays and tables as JSON text.
fn field(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    }
}

/// Writes the rows as CSV (header: [`columns`]).
///
/// # Errors
/// The file cannot be written.
pub fn write_csv(path: &Path, rows: &[Row]) -> Result<()> {
    let flat: Vec<Flat> = rows.iter().map(Row::flat).collect();
    let cols = columns(&flat);
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    let werr = || format!("cannot write {}", path.display());
    w.write_record(&cols).with_context(werr)?;
    for r in &flat {
        let rec: Vec<String> = cols
            .iter()
            .map(|c| field(r.0.iter().find(|(k, _)| k == c).map(|(_, v)| v)))
            .collect();
        w.write_record(&rec).with_context(werr)?;
    }
    w.flush().with_context(werr)?;
    Ok(())
}

/// The sweep JSON: `{"base": {...}, "grid": {key: [values]}, "points",
/// "failed", "rows": [flat records]}`.
///
/// # Errors
/// Serialisation failure (not expected).
pub fn to_json(base: &Base, grid: &Grid, rows: &[Row]) -> Result<String> {
    #[derive(Serialize)]
    struct Doc<'a> {
        base: &'a Base,
        grid: Flat,
        points: usize,
        failed: usize,
        rows: Vec<Flat>,
    }
    let doc = Doc {
        base,
        grid: Flat(
            grid.axes
                .iter()
                .map(|(k, v)| (k.clone(), Value::Array(v.clone())))
                .collect(),
        ),
        points: rows.len(),
        failed: rows.iter().filter(|r| r.error.is_some()).count(),
        rows: rows.iter().map(Row::flat).collect(),
    };
    serde_json::to_string_pretty(&doc).context("cannot encode JSON")
}

/// A table for the terminal: the grid values, fuel, FC_Cor, end SOC, and
/// the error of a failed point.
pub fn table(grid: &Grid, rows: &[Row]) -> String {
    let keys: Vec<&str> = grid.axes.iter().map(|(k, _)| k.as_str()).collect();
    let width = |k: &str| k.len().max(10);
    let mut t = String::new();
    for k in &keys {
        let _ = write!(t, "{k:>w$} ", w = width(k));
    }
    let _ = writeln!(t, "{:>9} {:>9} {:>8}", "fuel L", "FC_Cor L", "SOCend %");
    for r in rows {
        for (k, v) in &r.point {
            let text = match v {
                Value::String(s) => s.clone(),
                v => v.to_string(),
            };
            let _ = write!(t, "{text:>w$} ", w = width(k));
        }
        match (&r.summary, &r.error) {
            (Some(s), _) => {
                let num = |k: &str| s.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
                let _ = writeln!(
                    t,
                    "{:>9.3} {:>9.3} {:>8.2}",
                    num("fuel_l"),
                    num("fc_cor_l"),
                    num("soc_end") * 100.0
                );
            }
            (None, e) => {
                let _ = writeln!(t, "error: {}", e.as_deref().unwrap_or("no result"));
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn rows() -> Vec<Row> {
        vec![
            Row {
                point: vec![("soc_target".into(), json!(0.6))],
                summary: Some(json!({"strategy": "pma", "soc_target": 0.6000000238418579,
                    "fc_cor_l": 12.5, "mode_share": {"charge": 0.25, "combined": 0.75}})),
                error: None,
            },
            Row {
                point: vec![("soc_target".into(), json!(1.5))],
                summary: None,
                error: Some("grid: parameter `soc_target` must be in 0..=1".into()),
            },
        ]
    }

    #[test]
    fn flat_rows_keep_the_grid_value_and_spread_mode_share() {
        let f = rows()[0].flat();
        let keys: Vec<&str> = f.0.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "soc_target",
                "strategy",
                "fc_cor_l",
                "mode_share_charge",
                "mode_share_combined",
                "error"
            ]
        );
        assert_eq!(f.0[0].1, json!(0.6));
        assert_eq!(f.0[5].1, Value::Null);
    }

    #[test]
    fn csv_has_every_column_and_the_error() {
        let dir = std::env::temp_dir().join(format!("pma-sweep-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.csv");
        write_csv(&p, &rows()).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "soc_target,strategy,fc_cor_l,mode_share_charge,mode_share_combined,error"
        );
        assert_eq!(lines[1], "0.6,pma,12.5,0.25,0.75,");
        assert!(lines[2].starts_with("1.5,,,,,") && lines[2].contains("soc_target"));
        let g = Grid::new(vec![("soc_target".into(), json!([0.6, 1.5]))]).unwrap();
        let j: Value =
            serde_json::from_str(&to_json(&Base::default(), &g, &rows()).unwrap()).unwrap();
        assert_eq!(j["failed"], json!(1));
        assert_eq!(j["rows"][0]["fc_cor_l"], json!(12.5));
        assert!(table(&g, &rows()).contains("error: grid"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
