//! Track: stops, speed limits and altitude along the journey (DESIGN §6), the
//! TOML format, and the embedded Staudenbahn.
//!
//! ```toml
//! name = "Example line"
//! running_time_supplement = 0.07   # optional
//! [[stops]]
//! name = "A"
//! position_m = 0.0
//! dwell_s = 60.0
//! [[stops]]
//! name = "B"
//! position_m = 2976.0
//! dwell_s = 30.0
//! run_time_s = 240.0               # optional scheduled time from the previous stop
//! [[speed_limits]]                 # piecewise constant, from this position on
//! from_m = 0.0
//! kmh = 80.0
//! [[altitude]]                     # optional; linear between points; flat if absent
//! position_m = 0.0
//! altitude_m = 476.3
//! ```
//!
//! **Embedded** ([`Track::EMBEDDED`]): `staudenbahn` is Gessertshausen – Markt
//! Wald and back (DB line 5340, `data/staudenbahn.csv`, a copy of
//! `shared/data/staudenbahn.csv`): station kilometres converted to metres,
//! blank altitudes interpolated linearly by position between the neighbours,
//! 80 km/h line speed throughout. Dwell times (documented choices, the public
//! timetable is not in the data): 0 s at the first stop (the journey starts at
//! departure), 30 s at every intermediate stop, a 300 s layover at Markt Wald
//! before the return, 0 s at the final stop (the journey ends on arrival). The
//! return continues the position count (`2 L − x`) with the altitude mirrored.
//! `staudenbahn-oneway` is the outbound half. Running-time supplement 7 %.
//!
//! The other embedded names are the library of real lines ([`lines`]): TOML
//! files in `data/lines/`, each naming its sources in its comments.

use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod lines;

/// A stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stop {
    /// Station name.
    pub name: String,
    /// Position along the journey, m (increasing).
    pub position_m: f64,
    /// Dwell time at the stop, s, `>= 0`.
    pub dwell_s: f64,
    /// Scheduled running time from the previous stop, s (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_time_s: Option<f64>,
}

/// A speed limit, valid from `from_m` to the next limit's start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedLimit {
    /// Start of the limit, m.
    pub from_m: f64,
    /// Limit, km/h.
    pub kmh: f64,
}

/// An altitude point (linear between points).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AltitudePoint {
    /// Position, m.
    pub position_m: f64,
    /// Altitude above sea level, m.
    pub altitude_m: f64,
}

fn default_supplement() -> f64 {
    0.07
}

/// A track (journey).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Track {
    /// Name.
    pub name: String,
    /// Running-time supplement on the technical minimum, fraction (default 0.07).
    #[serde(default = "default_supplement")]
    pub running_time_supplement: f64,
    /// Stops in journey order.
    pub stops: Vec<Stop>,
    /// Speed limits, piecewise constant.
    pub speed_limits: Vec<SpeedLimit>,
    /// Altitude profile; flat if empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub altitude: Vec<AltitudePoint>,
}

/// A track that cannot be used, with the file, entry and rule.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{source_name}: {entry}: {rule}")]
pub struct TrackError {
    /// File (or embedded) name.
    pub source_name: String,
    /// Entry, e.g. `stops[3].position_m`.
    pub entry: String,
    /// The rule broken.
    pub rule: String,
}

impl crate::toml_error::SourceError for TrackError {
    fn at(source_name: &str, entry: String, rule: String) -> Self {
        TrackError {
            source_name: source_name.to_string(),
            entry,
            rule,
        }
    }
}

const STAUDENBAHN_CSV: &str = include_str!("../data/staudenbahn.csv");

/// Intermediate-stop dwell of the embedded tracks, s.
pub const STAUDENBAHN_DWELL_S: f64 = 30.0;
/// Layover at Markt Wald before the return, s.
pub const STAUDENBAHN_LAYOVER_S: f64 = 300.0;
/// Line speed of the Staudenbahn, km/h.
pub const STAUDENBAHN_LINE_KMH: f64 = 80.0;

impl Track {
    /// Names of the embedded tracks.
    pub const EMBEDDED: &'static [&'static str] = &[
        "staudenbahn",
        "staudenbahn-oneway",
        lines::ALLGAEU,
        lines::OLDENBURG,
        lines::ALSTERNORDBAHN,
        lines::VOGELSBERGBAHN,
    ];

    /// An embedded track by name (module doc).
    ///
    /// # Panics
    /// Only if an embedded line's TOML breaks a rule, which the tests of
    /// every embedded name rule out.
    pub fn embedded(name: &str) -> Option<Track> {
        let round = match name {
            "staudenbahn" => true,
            "staudenbahn-oneway" => false,
            _ => {
                let text = lines::toml_text(name)?;
                return Some(
                    Track::from_toml_str(text, name)
                        .unwrap_or_else(|e| panic!("embedded line {e}")),
                );
            }
        };
        let rows = parse_staudenbahn_csv(STAUDENBAHN_CSV);
        let n = rows.len();
        let len = rows[n - 1].1;
        let mut stops = Vec::new();
        let mut altitude = Vec::new();
        for (k, (nm, x, h)) in rows.iter().enumerate() {
            let dwell = if k == 0 {
                0.0
            } else if k == n - 1 {
                if round {
                    STAUDENBAHN_LAYOVER_S
                } else {
                    0.0
                }
            } else {
                STAUDENBAHN_DWELL_S
            };
            stops.push(Stop {
                name: nm.clone(),
                position_m: *x,
                dwell_s: dwell,
                run_time_s: None,
            });
            altitude.push(AltitudePoint {
                position_m: *x,
                altitude_m: *h,
            });
        }
        if round {
            for k in (0..n - 1).rev() {
                let (nm, x, h) = &rows[k];
                stops.push(Stop {
                    name: nm.clone(),
                    position_m: 2.0 * len - x,
                    dwell_s: if k == 0 { 0.0 } else { STAUDENBAHN_DWELL_S },
                    run_time_s: None,
                });
                altitude.push(AltitudePoint {
                    position_m: 2.0 * len - x,
                    altitude_m: *h,
                });
            }
        }
        Some(Track {
            name: name.to_string(),
            running_time_supplement: 0.07,
            stops,
            speed_limits: vec![SpeedLimit {
                from_m: 0.0,
                kmh: STAUDENBAHN_LINE_KMH,
            }],
            altitude,
        })
    }

    /// Parses and validates a TOML track; `source` names the file in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Track, TrackError> {
        let t: Track = crate::toml_error::parse(text, source)?;
        t.validate_named(source)?;
        Ok(t)
    }

    /// Reads, parses and validates a TOML track file.
    pub fn from_file(path: &Path) -> Result<Track, TrackError> {
        let (text, name) = crate::toml_error::read_file(path)?;
        Self::from_toml_str(&text, &name)
    }

    /// The track as TOML (loads back with [`Track::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every rule (the source named as the track's `name`).
    pub fn validate(&self) -> Result<(), TrackError> {
        self.validate_named(&self.name)
    }

    fn validate_named(&self, source: &str) -> Result<(), TrackError> {
        let err = |entry: String, rule: &str| TrackError {
            source_name: source.to_string(),
            entry,
            rule: rule.to_string(),
        };
        let s = self.running_time_supplement;
        if !s.is_finite() || !(0.0..=1.0).contains(&s) {
            return Err(err(
                "running_time_supplement".into(),
                "must be a finite fraction in 0..=1",
            ));
        }
        if self.stops.len() < 2 {
            return Err(err("stops".into(), "needs at least 2 stops"));
        }
        for (k, st) in self.stops.iter().enumerate() {
            if !st.position_m.is_finite() || st.position_m.abs() > MAX_POSITION_M {
                return Err(err(
                    format!("stops[{k}].position_m"),
                    "must be finite and within ±10,000 km",
                ));
            }
            if k > 0 && st.position_m <= self.stops[k - 1].position_m {
                return Err(err(
                    format!("stops[{k}].position_m"),
                    "stops must be in increasing position order",
                ));
            }
            if !st.dwell_s.is_finite() || st.dwell_s < 0.0 || st.dwell_s > MAX_TIME_S {
                return Err(err(
                    format!("stops[{k}].dwell_s"),
                    "dwell must be finite, >= 0 and at most one day (86,400 s)",
                ));
            }
            if let Some(rt) = st.run_time_s {
                if k == 0 {
                    return Err(err(
                        format!("stops[{k}].run_time_s"),
                        "the first stop has no previous stop to run from",
                    ));
                }
                if !rt.is_finite() || rt <= 0.0 || rt > MAX_TIME_S {
                    return Err(err(
                        format!("stops[{k}].run_time_s"),
                        "must be finite, > 0 and at most one day (86,400 s)",
                    ));
                }
            }
        }
        if self.speed_limits.is_empty() || self.speed_limits[0].from_m != 0.0 {
            return Err(err(
                "speed_limits[0].from_m".into(),
                "a speed limit must start at 0 m",
            ));
        }
        for (k, l) in self.speed_limits.iter().enumerate() {
            if !l.from_m.is_finite() || l.from_m.abs() > MAX_POSITION_M {
                return Err(err(
                    format!("speed_limits[{k}].from_m"),
                    "must be finite and within ±10,000 km",
                ));
            }
            if k > 0 && l.from_m <= self.speed_limits[k - 1].from_m {
                return Err(err(
                    format!("speed_limits[{k}].from_m"),
                    "must be increasing",
                ));
            }
            if !l.kmh.is_finite() || l.kmh <= 0.0 {
                return Err(err(
                    format!("speed_limits[{k}].kmh"),
                    "must be finite and > 0",
                ));
            }
        }
        for (k, a) in self.altitude.iter().enumerate() {
            if !a.position_m.is_finite() || a.position_m.abs() > MAX_POSITION_M {
                return Err(err(
                    format!("altitude[{k}].position_m"),
                    "must be finite and within ±10,000 km",
                ));
            }
            if !a.altitude_m.is_finite()
                || !(MIN_ALTITUDE_M..=MAX_ALTITUDE_M).contains(&a.altitude_m)
            {
                return Err(err(
                    format!("altitude[{k}].altitude_m"),
                    "must be finite and within -1,000..=10,000 m",
                ));
            }
            if k > 0 && a.position_m <= self.altitude[k - 1].position_m {
                return Err(err(
                    format!("altitude[{k}].position_m"),
                    "must be increasing",
                ));
            }
            if k > 0 {
                let p = &self.altitude[k - 1];
                let grade = (a.altitude_m - p.altitude_m) / (a.position_m - p.position_m);
                if grade.abs() > MAX_GRADE {
                    return Err(err(
                        format!("altitude[{k}].altitude_m"),
                        "the grade from the previous point must be within ±15 % (adhesion railways stay below 12 %)",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Journey length: the last stop's position, m.
    pub fn length_m(&self) -> f64 {
        self.stops.last().map_or(0.0, |s| s.position_m)
    }

    /// Altitude at a position, m (linear, clamped at the ends; 0 when flat).
    pub fn altitude_m(&self, position_m: f64) -> f64 {
        let a = &self.altitude;
        match a.len() {
            0 => 0.0,
            1 => a[0].altitude_m,
            n => {
                let i = a.partition_point(|p| p.position_m <= position_m);
                if i == 0 {
                    a[0].altitude_m
                } else if i >= n {
                    a[n - 1].altitude_m
                } else {
                    let (p0, p1) = (&a[i - 1], &a[i]);
                    p0.altitude_m
                        + (p1.altitude_m - p0.altitude_m) * (position_m - p0.position_m)
                            / (p1.position_m - p0.position_m)
                }
            }
        }
    }

    /// Grade at a position, rad (+ uphill), of the altitude segment containing
    /// it (0 outside the profile).
    pub fn grade_rad(&self, position_m: f64) -> f64 {
        let a = &self.altitude;
        if a.len() < 2 {
            return 0.0;
        }
        let i = a.partition_point(|p| p.position_m <= position_m);
        if i == 0 || i >= a.len() {
            return 0.0;
        }
        let (p0, p1) = (&a[i - 1], &a[i]);
        ((p1.altitude_m - p0.altitude_m) / (p1.position_m - p0.position_m)).atan()
    }

    /// [`Track::grade_rad`] through `cache`: the grade of the altitude
    /// segment holding `position_m` is computed once while the position stays
    /// inside that segment (bit-identical to [`Track::grade_rad`]). A cache
    /// belongs to one track.
    #[inline]
    pub fn grade_rad_cached(&self, position_m: f64, cache: &mut SegmentCache) -> f64 {
        if position_m >= cache.from_m && position_m < cache.to_m {
            return cache.value;
        }
        let g = self.grade_rad(position_m);
        let a = &self.altitude;
        let (from_m, to_m) = if a.len() < 2 {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            // the segment in which `partition_point` gives the same index
            let i = a.partition_point(|p| p.position_m <= position_m);
            if i == 0 {
                (f64::NEG_INFINITY, a[0].position_m)
            } else if i >= a.len() {
                (a[a.len() - 1].position_m, f64::INFINITY)
            } else {
                (a[i - 1].position_m, a[i].position_m)
            }
        };
        *cache = SegmentCache {
            from_m,
            to_m,
            value: g,
        };
        g
    }

    /// [`Track::speed_limit_mps`] through `cache` (bit-identical): the limit
    /// of the section holding `position_m` is looked up once while the
    /// position stays inside that section.
    #[inline]
    pub fn speed_limit_mps_cached(&self, position_m: f64, cache: &mut SegmentCache) -> f64 {
        if position_m >= cache.from_m && position_m < cache.to_m {
            return cache.value;
        }
        let value = self.speed_limit_mps(position_m);
        let l = &self.speed_limits;
        let i = l.partition_point(|s| s.from_m <= position_m);
        let from_m = if i == 0 {
            f64::NEG_INFINITY
        } else {
            l[i - 1].from_m
        };
        let to_m = if i >= l.len() {
            f64::INFINITY
        } else {
            l[i].from_m
        };
        *cache = SegmentCache {
            from_m,
            to_m,
            value,
        };
        value
    }

    /// Lowest speed limit over `[from_m, to_m]`, m/s, with the section
    /// holding `from_m` looked up through `cache` (as
    /// [`Track::speed_limit_mps_cached`]): while `to_m` stays inside that
    /// section it is that section's limit, otherwise the lowest of every
    /// section the stretch touches.
    #[inline]
    pub fn speed_limit_min_mps_cached(
        &self,
        from_m: f64,
        to_m: f64,
        cache: &mut SegmentCache,
    ) -> f64 {
        let here = self.speed_limit_mps_cached(from_m, cache);
        if to_m < cache.to_m {
            return here;
        }
        let l = &self.speed_limits;
        let first = l.partition_point(|s| s.from_m <= from_m);
        l[first..]
            .iter()
            .take_while(|s| s.from_m <= to_m)
            .fold(here, |m, s| m.min(s.kmh / 3.6))
    }

    /// Speed limit at a position, m/s.
    pub fn speed_limit_mps(&self, position_m: f64) -> f64 {
        let i = self
            .speed_limits
            .partition_point(|l| l.from_m <= position_m);
        self.speed_limits[i.saturating_sub(1)].kmh / 3.6
    }
}

/// The value of a piecewise function of position (grade, speed limit) on
/// the last segment looked up ([`Track::grade_rad_cached`],
/// [`Track::speed_limit_mps_cached`]): valid for positions in `[from_m,
/// to_m)`. One cache per function and track.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentCache {
    from_m: f64,
    to_m: f64,
    value: f64,
}

impl Default for SegmentCache {
    /// An empty cache (holds no segment).
    fn default() -> Self {
        SegmentCache {
            from_m: f64::NAN,
            to_m: f64::NAN,
            value: 0.0,
        }
    }
}

/// Largest |position| a track may use, m (10,000 km: longer than any rail
/// journey; keeps every derived time and distance finite).
pub const MAX_POSITION_M: f64 = 1e7;
/// Longest dwell or scheduled running time of one stop, s (one day).
pub const MAX_TIME_S: f64 = 86_400.0;
/// Lowest altitude of a track point, m.
pub const MIN_ALTITUDE_M: f64 = -1_000.0;
/// Highest altitude of a track point, m.
pub const MAX_ALTITUDE_M: f64 = 10_000.0;
/// Largest |grade| between two altitude points, fraction (15 %).
pub const MAX_GRADE: f64 = 0.15;

/// Parses the Staudenbahn CSV: (name, position m, altitude m) with blank
/// altitudes interpolated by position.
fn parse_staudenbahn_csv(text: &str) -> Vec<(String, f64, f64)> {
    let mut rows: Vec<(String, f64, Option<f64>)> = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with("position_km") {
            continue;
        }
        let mut it = line.splitn(3, ',');
        let km: f64 = it
            .next()
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or(f64::NAN);
        let name = it.next().unwrap_or("").trim().to_string();
        let alt = it.next().and_then(|s| s.trim().parse::<f64>().ok());
        rows.push((name, km * 1000.0, alt));
    }
    let mut out = Vec::with_capacity(rows.len());
    for k in 0..rows.len() {
        let h = match rows[k].2 {
            Some(h) => h,
            None => {
                let prev = (0..k).rev().find(|&j| rows[j].2.is_some());
                let next = (k + 1..rows.len()).find(|&j| rows[j].2.is_some());
                match (prev, next) {
                    (Some(p), Some(n)) => {
                        let (x0, h0) = (rows[p].1, rows[p].2.unwrap_or(0.0));
                        let (x1, h1) = (rows[n].1, rows[n].2.unwrap_or(0.0));
                        h0 + (h1 - h0) * (rows[k].1 - x0) / (x1 - x0)
                    }
                    (Some(p), None) => rows[p].2.unwrap_or(0.0),
                    (None, Some(n)) => rows[n].2.unwrap_or(0.0),
                    (None, None) => 0.0,
                }
            }
        };
        out.push((rows[k].0.clone(), rows[k].1, h));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staudenbahn_from_the_csv() {
        let t = Track::embedded("staudenbahn-oneway").unwrap();
        t.validate().unwrap();
        assert_eq!(t.stops.len(), 11);
        assert_eq!(t.stops[0].name, "Gessertshausen");
        assert_eq!(t.stops[10].position_m, 26_961.0);
        // Gumpenweiler (16.430 km) blank: between Langenneufnach 13.277 km / 508.2 m
        // and Walkertshofen 17.669 km / 523.4 m
        let hand = 508.2 + (523.4 - 508.2) * (16_430.0 - 13_277.0) / (17_669.0 - 13_277.0);
        assert!((t.altitude_m(16_430.0) - hand).abs() < 1e-9);
        assert!((t.speed_limit_mps(1000.0) - 80.0 / 3.6).abs() < 1e-12);
        let rt = Track::embedded("staudenbahn").unwrap();
        rt.validate().unwrap();
        assert_eq!(rt.stops.len(), 21);
        assert_eq!(rt.length_m(), 2.0 * 26_961.0);
        assert_eq!(rt.stops[10].dwell_s, STAUDENBAHN_LAYOVER_S);
        // mirrored altitude: going back is downhill
        assert!(rt.grade_rad(30_000.0) < 0.0 && rt.grade_rad(20_000.0) > 0.0);
        assert!((rt.altitude_m(2.0 * 26_961.0) - 476.3).abs() < 1e-9);
        // max grade of the data below the line's 10.6 ‰
        let g = (0..5392)
            .map(|k| rt.grade_rad(k as f64 * 10.0).abs())
            .fold(0.0, f64::max);
        assert!(g.tan() < 0.0106, "{}", g.tan());
    }

    #[test]
    fn every_embedded_name_loads_and_validates() {
        for name in Track::EMBEDDED {
            let t = Track::embedded(name).unwrap_or_else(|| panic!("{name}"));
            t.validate().unwrap();
            assert_eq!(t.name, *name, "the file's name is its embedded name");
        }
        assert_eq!(
            lines::LINES.len() + 2,
            Track::EMBEDDED.len(),
            "every line of the library is listed"
        );
        assert!(Track::embedded("no-such-line").is_none());
    }

    #[test]
    fn toml_round_trip_and_errors() {
        let t = Track::embedded("staudenbahn").unwrap();
        let text = t.to_toml_string();
        assert_eq!(Track::from_toml_str(&text, "s.toml").unwrap(), t);
        let base = r#"
name = "x"
[[stops]]
name = "A"
position_m = 0.0
dwell_s = 0.0
[[stops]]
name = "B"
position_m = 1000.0
dwell_s = 30.0
[[speed_limits]]
from_m = 0.0
kmh = 80.0
"#;
        let ok = Track::from_toml_str(base, "t.toml").unwrap();
        assert_eq!(ok.running_time_supplement, 0.07);
        assert_eq!(ok.grade_rad(500.0), 0.0);
        let e = Track::from_toml_str(&base.replace("1000.0", "-5.0"), "t.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.toml: stops[1].position_m: stops must be in increasing position order"
        );
        let e = Track::from_toml_str(&base.replace("dwell_s = 30.0", "dwell_s = -1.0"), "t.toml")
            .unwrap_err();
        assert_eq!(e.entry, "stops[1].dwell_s");
        let e = Track::from_toml_str(&base.replace("from_m = 0.0", "from_m = 10.0"), "t.toml")
            .unwrap_err();
        assert_eq!(e.entry, "speed_limits[0].from_m");
        let e =
            Track::from_toml_str(&base.replace("kmh = 80.0", "kmh = inf"), "t.toml").unwrap_err();
        assert_eq!(e.entry, "speed_limits[0].kmh");
        let e = Track::from_toml_str(
            &base.replace("name = \"A\"", "name = \"A\"\nplatform = 2"),
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(e.entry, "stops[0].platform", "{e}");
        assert!(
            e.to_string()
                .starts_with("t.toml: stops[0].platform: unknown field"),
            "{e}"
        );
    }

    #[test]
    fn cached_grade_and_limit_are_the_plain_ones() {
        let mut t = Track::embedded("staudenbahn").unwrap();
        // the embedded line has one limit: add sections (the first from 0 m)
        t.speed_limits.extend([
            SpeedLimit {
                from_m: 5_000.0,
                kmh: 60.0,
            },
            SpeedLimit {
                from_m: 5_400.5,
                kmh: 100.0,
            },
            SpeedLimit {
                from_m: 30_000.0,
                kmh: 40.0,
            },
        ]);
        let (mut c, mut sl) = (SegmentCache::default(), SegmentCache::default());
        let end = t.stops.last().unwrap().position_m;
        // forward and backward sweeps, the segment ends exactly, outside the track
        let mut xs: Vec<f64> = (0..=(end as usize / 7)).map(|k| k as f64 * 7.0).collect();
        xs.extend(t.altitude.iter().map(|p| p.position_m));
        xs.extend(t.speed_limits.iter().map(|l| l.from_m));
        xs.extend([-100.0, end + 100.0, f64::NAN]);
        xs.extend((0..200).rev().map(|k| k as f64 * 251.0));
        let (mut moved, mut slow) = (0, 0);
        for x in xs {
            let g = t.grade_rad(x);
            assert_eq!(
                t.grade_rad_cached(x, &mut c).to_bits(),
                g.to_bits(),
                "at {x} m"
            );
            let l = t.speed_limit_mps(x);
            assert_eq!(
                t.speed_limit_mps_cached(x, &mut sl).to_bits(),
                l.to_bits(),
                "at {x} m"
            );
            slow += usize::from(l < 50.0 / 3.6);
            moved += usize::from(g != 0.0);
        }
        assert!(moved > 1000, "the track has grades");
        assert!(slow > 100, "the 40 km/h section is visited");
    }
}
