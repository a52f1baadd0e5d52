//! What a run is made of: a track, a train (vehicle), the controller period and
//! the initial SOC, loaded from embedded names or TOML files.

use anyhow::{bail, Context, Result};
use pma_plant::{Track, TrainConfig};
use std::path::Path;

/// Default track (the Staudenbahn round trip).
pub const DEFAULT_TRACK: &str = "staudenbahn";
/// Default vehicle (two hybrid power units, a battery each: the case study).
pub const DEFAULT_VEHICLE: &str = "vt642-hybrid";
/// Default controller period Ts, s.
pub const DEFAULT_DT_S: f64 = 0.01;

/// A scenario as named on the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioSpec {
    /// Embedded track name or TOML file.
    pub track: String,
    /// Embedded vehicle name or TOML file.
    pub vehicle: String,
    /// Controller period, s.
    pub dt_s: f64,
    /// Initial SOC, fraction; `None`: the SOC target of the calibrated controller.
    pub soc0: Option<f64>,
}

impl Default for ScenarioSpec {
    fn default() -> Self {
        ScenarioSpec {
            track: DEFAULT_TRACK.into(),
            vehicle: DEFAULT_VEHICLE.into(),
            dt_s: DEFAULT_DT_S,
            soc0: None,
        }
    }
}

/// Loads a track: an embedded name, else a TOML file.
///
/// # Errors
/// Neither an embedded name nor a readable, valid file (the message names the
/// file, the entry and the rule broken).
pub fn load_track(name_or_path: &str) -> Result<Track> {
    if let Some(t) = Track::embedded(name_or_path) {
        return Ok(t);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        bail!(
            "track `{name_or_path}`: no embedded track of that name (known: {}) and no such file",
            Track::EMBEDDED.join(", ")
        );
    }
    Track::from_file(path).with_context(|| format!("track {}", path.display()))
}

/// Loads a vehicle (train configuration): an embedded name, else a TOML file.
///
/// # Errors
/// Neither an embedded name nor a readable, valid file.
pub fn load_vehicle(name_or_path: &str) -> Result<TrainConfig> {
    if let Some(v) = TrainConfig::preset(name_or_path) {
        return Ok(v);
    }
    let path = Path::new(name_or_path);
    if !path.exists() {
        bail!(
            "vehicle `{name_or_path}`: no embedded vehicle of that name (known: {}) and no such file",
            TrainConfig::PRESETS.join(", ")
        );
    }
    TrainConfig::from_file(path).with_context(|| format!("vehicle {}", path.display()))
}

/// Display name of a track or vehicle argument: the name, or the file stem.
pub fn display_name(name_or_path: &str) -> String {
    Path::new(name_or_path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| name_or_path.to_string())
}

/// Checks the numeric parts of a scenario.
///
/// # Errors
/// `dt_s` not in (0, 1] s, or `soc0` not a fraction in 0..=1.
pub fn check_numbers(spec: &ScenarioSpec) -> Result<()> {
    if !(spec.dt_s.is_finite() && spec.dt_s > 0.0 && spec.dt_s <= 1.0) {
        bail!(
            "--dt {}: the controller period must be in (0, 1] s",
            spec.dt_s
        );
    }
    if let Some(s) = spec.soc0 {
        if !(0.0..=1.0).contains(&s) {
            bail!("--soc0 {s}: the SOC is a fraction in 0..=1");
        }
    }
    Ok(())
}
