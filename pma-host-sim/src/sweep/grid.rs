//! The grid of a sweep: its keys, their values, the Cartesian product, and
//! the grid file (`pma-host-sim sweep GRID.toml`).
//!
//! A grid is an ordered list of axes `key = [values]`; its points are the
//! Cartesian product with the first key varying slowest. Keys (checked before
//! anything runs):
//!
//! | key | values |
//! | --- | --- |
//! | `strategy` | strategy names (`pma`, `rule`, `conventional`, `ecms`, ...) |
//! | `start_stop` | `off`, `halt`, `always` |
//! | `track`, `vehicle` | embedded names or TOML files |
//! | `dt` | controller period, s |
//! | `soc0` | initial SOC, fraction |
//! | `battery_capacity_ah` | capacity of every battery, A·h ([`crate::sizing`]) |
//! | `mg_rated_power_w` | rated power of every MG, W ([`crate::sizing`]) |
//! | any other controller parameter | by its `pma-host-sim params` name, of its type |

use crate::strategy::{StartStop, StrategySpec};
use anyhow::{bail, Context, Result};
use serde::de::{MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;
use std::path::Path;

/// The grid file format, for `sweep --help` and the README.
pub const GRID_FILE_HELP: &str = r#"Grid file (TOML): the scalars are the base of every point, [grid] holds the axes.

  track = "staudenbahn"          # optional: embedded name or TOML file (default staudenbahn)
  vehicle = "vt642-hybrid"       # optional: embedded name or TOML file (default vt642-hybrid)
  strategy = "pma"               # optional (default pma)
  start_stop = "off"             # optional: off|halt|always (default: the parameters')
  dt = 0.01                      # optional: controller period, s (default: per strategy, the
                                 # largest within 0.1 % of the 10 ms FC_Cor: pma 0.2, aecms 0.1,
                                 # conventional 0.02, others 0.01; see `run --help`)
  soc0 = 0.55                    # optional: initial SOC, fraction (default: each point's SOC target)
  config = "params.toml"         # optional: controller parameters under every point (see `params`)
  faults = ["aux-step:2x"]       # optional: --fault specifications for every point

  [grid]                         # one run per point of the Cartesian product (first key slowest)
  track = ["staudenbahn", "staudenbahn-oneway"]
  battery_capacity_ah = [60.0, 90.0, 120.0]   # every battery, A·h (cells scaled, see README)
  mg_rated_power_w = [150e3, 200e3]           # every MG, W (same maps, re-rated)
  soc_target = [0.5, 0.55, 0.6]               # any controller parameter by its `params` name
  # also: strategy, start_stop, vehicle, dt, soc0; a single value is a one-point axis

Relative paths are relative to the working directory. A key outside this list, an empty
list or a value of the wrong type is an error before anything runs; a point that fails
(e.g. a parameter breaking its rule) is a row with its error, the other points still run.
Rows: the grid values, then the run summary's fields (those not named like a grid key;
mode_share flattened to mode_share_<mode>), then `error` (empty when the run succeeded)."#;

/// Keys of the run itself (not controller parameters).
pub const RUN_KEYS: [&str; 6] = ["strategy", "start_stop", "track", "vehicle", "dt", "soc0"];
/// Vehicle quantities ([`crate::sizing::Sizing`]).
pub const SIZING_KEYS: [&str; 2] = ["battery_capacity_ah", "mg_rated_power_w"];

/// One axis: a key and its values, in order.
pub type Axis = (String, Vec<Value>);

/// A checked grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// The axes, first varying slowest.
    pub axes: Vec<Axis>,
}

/// One point: a value for each key of the grid, in the grid's order.
pub type Point = Vec<(String, Value)>;

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(n) if n.is_f64() => "a float",
        Value::Number(_) => "an integer",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "a table",
    }
}

/// Checks one value of `key`; `Ok` when it has the key's type.
fn check_value(key: &str, v: &Value, params: &toml::Table) -> Result<()> {
    let bad = |want: &str| -> Result<()> {
        bail!(
            "grid key `{key}`: value {v} is {}, expected {want}",
            kind(v)
        )
    };
    match key {
        "strategy" => match v.as_str() {
            Some(s) => StrategySpec::parse(s, StartStop::Off)
                .map(|_| ())
                .with_context(|| format!("grid key `{key}`")),
            None => bad("a strategy name"),
        },
        "start_stop" => match v.as_str() {
            Some(s) => parse_start_stop(s).map(|_| ()),
            None => bad("off, halt or always"),
        },
        "track" | "vehicle" => match v {
            Value::String(_) => Ok(()),
            _ => bad("a name or a TOML file"),
        },
        "dt" | "soc0" | "battery_capacity_ah" | "mg_rated_power_w" => match v {
            Value::Number(_) => Ok(()),
            _ => bad("a number"),
        },
        "ts_s" => bail!("grid key `ts_s`: the controller period is the key `dt`"),
        _ => match params.get(key) {
            None => bail!(
                "grid key `{key}`: not a sweep key (strategy, start_stop, track, vehicle, dt, soc0, \
                 battery_capacity_ah, mg_rated_power_w, or a controller parameter of `pma-host-sim params`)"
            ),
            Some(p) => {
                let ok = match (p, v) {
                    (toml::Value::Float(_), Value::Number(_)) => true,
                    (toml::Value::Integer(_), Value::Number(n)) => n.is_u64() || n.is_i64(),
                    (toml::Value::Boolean(_), Value::Bool(_)) => true,
                    (toml::Value::String(_), Value::String(_)) => true,
                    (toml::Value::Array(_), Value::Array(_)) => true,
                    _ => false,
                };
                if ok {
                    Ok(())
                } else {
                    bad(&format!("{} (the parameter's type)", p.type_str()))
                }
            }
        },
    }
}

/// Parses a start/stop variant by its command-line name.
///
/// # Errors
/// Not `off`, `halt` or `always`.
pub fn parse_start_stop(s: &str) -> Result<StartStop> {
    match s {
        "off" => Ok(StartStop::Off),
        "halt" => Ok(StartStop::Halt),
        "always" => Ok(StartStop::Always),
        other => bail!("start_stop `{other}`: expected off, halt or always"),
    }
}

impl Grid {
    /// Checks `axes`: known keys, at least one value each, values of the
    /// key's type; a value that is not a list is a one-value axis.
    ///
    /// # Errors
    /// The first bad key or value, named.
    pub fn new(axes: Vec<(String, Value)>) -> Result<Grid> {
        let params = toml::Table::try_from(pma_core::params::Params::vt642())
            .context("cannot encode the controller parameters")?;
        let mut out: Vec<Axis> = Vec::with_capacity(axes.len());
        for (key, values) in axes {
            if out.iter().any(|(k, _)| *k == key) {
                bail!("grid key `{key}` given twice");
            }
            let values = match values {
                // An array-valued parameter (e.g. gear_ratios) is one value
                // unless given as a list of arrays.
                Value::Array(v)
                    if !matches!(params.get(&key), Some(toml::Value::Array(_)))
                        || v.iter().all(Value::is_array) =>
                {
                    v
                }
                other => vec![other],
            };
            if values.is_empty() {
                bail!("grid key `{key}`: no values (an axis needs at least one)");
            }
            for v in &values {
                check_value(&key, v, &params)?;
            }
            out.push((key, values));
        }
        Ok(Grid { axes: out })
    }

    /// Number of points (1 for an empty grid: the base alone).
    pub fn len(&self) -> usize {
        self.axes.iter().map(|(_, v)| v.len()).product()
    }

    /// True when the grid has no points (an axis without values; never for
    /// a grid built by [`Grid::new`]).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The points, first key varying slowest.
    pub fn points(&self) -> Vec<Point> {
        let n = self.len();
        let mut points = Vec::with_capacity(n);
        for mut i in 0..n {
            let mut p: Point = Vec::with_capacity(self.axes.len());
            for (key, values) in self.axes.iter().rev() {
                p.push((key.clone(), values[i % values.len()].clone()));
                i /= values.len();
            }
            p.reverse();
            points.push(p);
        }
        points
    }
}

/// The grid file's contents: the base (the scalars) and the axes.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    track: Option<String>,
    vehicle: Option<String>,
    strategy: Option<String>,
    start_stop: Option<String>,
    dt: Option<f64>,
    soc0: Option<f64>,
    config: Option<String>,
    #[serde(default)]
    faults: Vec<String>,
    #[serde(default)]
    grid: OrderedTable,
}

/// A table whose key order is the file's.
#[derive(Debug, Default)]
struct OrderedTable(Vec<(String, Value)>);

impl<'de> Deserialize<'de> for OrderedTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = OrderedTable;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a table of `key = [values]`")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut m: A,
            ) -> std::result::Result<OrderedTable, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = m.next_entry::<String, Value>()? {
                    out.push((k, v));
                }
                Ok(OrderedTable(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Reads a grid file.
///
/// # Errors
/// Unreadable file, TOML syntax or type error (with line and entry), an
/// unknown base key, or a bad grid key or value (all naming the file).
pub fn load_file(path: &Path) -> Result<(super::Base, Grid)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let source = path.display().to_string();
    let file: GridFile = pma_plant::toml_error::from_str(&text)
        .map_err(|(entry, rule)| anyhow::anyhow!("{source}: {entry}: {rule}"))?;
    let d = super::Base::default();
    let base = super::Base {
        track: file.track.unwrap_or(d.track),
        vehicle: file.vehicle.unwrap_or(d.vehicle),
        strategy: file.strategy.unwrap_or(d.strategy),
        start_stop: file.start_stop,
        dt: file.dt,
        soc0: file.soc0,
        config: file.config.map(super::ConfigArg::Path),
        faults: file.faults,
    };
    base.check()
        .map_err(|e| anyhow::anyhow!("{source}: {e:#}"))?;
    let grid = Grid::new(file.grid.0).map_err(|e| anyhow::anyhow!("{source}: {e:#}"))?;
    Ok((base, grid))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn axes(v: Value) -> Vec<(String, Value)> {
        v.as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect()
    }

    #[test]
    fn product_first_key_slowest() {
        let g = Grid::new(axes(
            json!({"soc_target": [0.5, 0.6], "battery_capacity_ah": [60, 90, 120]}),
        ))
        .unwrap();
        assert_eq!(g.len(), 6);
        let p = g.points();
        assert_eq!(
            p[0],
            vec![
                ("soc_target".into(), json!(0.5)),
                ("battery_capacity_ah".into(), json!(60))
            ]
        );
        assert_eq!(p[1][1].1, json!(90));
        assert_eq!(p[3][0].1, json!(0.6));
        assert_eq!(p[5][1].1, json!(120));
        assert_eq!(
            Grid::new(vec![]).unwrap().points(),
            vec![Vec::<(String, Value)>::new()]
        );
    }

    #[test]
    fn bad_keys_and_values_are_named() {
        let e = |v: Value| match Grid::new(axes(v.clone())) {
            Ok(g) => panic!("{v} accepted as {g:?}"),
            Err(e) => format!("{e:#}"),
        };
        assert!(e(json!({"soc_traget": [0.5]})).contains("grid key `soc_traget`: not a sweep key"));
        assert!(e(json!({"soc_target": []})).contains("no values"));
        assert!(e(json!({"soc_target": ["high"]})).contains("expected float"));
        assert!(e(json!({"soc_control": [1]})).contains("expected boolean"));
        assert!(e(json!({"strategy": ["fuzzy"]})).contains("fuzzy"));
        assert!(e(json!({"start_stop": ["sometimes"]})).contains("off, halt or always"));
        assert!(e(json!({"battery_capacity_ah": ["big"]})).contains("expected a number"));
        assert!(e(json!({"ts_s": [0.01]})).contains("`dt`"));
        // A scalar is a one-value axis; an array parameter is one value.
        let g = Grid::new(axes(
            json!({"soc_control": false, "gear_ratios": [4.0, 2.9, 2.0, 1.4, 1.0, 0.73]}),
        ))
        .unwrap();
        assert_eq!(g.len(), 1);
    }

    #[test]
    fn file_keeps_its_key_order_and_names_itself() {
        let dir = std::env::temp_dir().join(format!("pma-grid-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("g.toml");
        std::fs::write(
            &path,
            "track = \"staudenbahn-oneway\"\n[grid]\nsoc_target = [0.5, 0.6]\nbattery_capacity_ah = [60.0]\nstrategy = [\"pma\"]\n",
        )
        .unwrap();
        let (base, g) = load_file(&path).unwrap();
        assert_eq!(base.track, "staudenbahn-oneway");
        let keys: Vec<&str> = g.axes.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["soc_target", "battery_capacity_ah", "strategy"]);
        std::fs::write(&path, "[grid]\nsoc_target = [0.5,\n").unwrap();
        let e = load_file(&path).unwrap_err().to_string();
        assert!(
            e.starts_with(&path.display().to_string()) && !e.contains('\n'),
            "{e}"
        );
        std::fs::write(&path, "trak = \"x\"\n").unwrap();
        let e = load_file(&path).unwrap_err().to_string();
        assert!(e.contains("trak"), "{e}");
        std::fs::write(&path, "[grid]\nmg_power = [1.0]\n").unwrap();
        let e = load_file(&path).unwrap_err().to_string();
        assert!(e.contains("g.toml: grid key `mg_power`"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
