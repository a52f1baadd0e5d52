//! Bad input files: track, vehicle and controller-parameter TOML with
//! wrong types, missing fields, unknown fields (typos), non-finite or
//! out-of-range numbers, inconsistent geometry, empty and binary files.
//!
//! Each case goes through the loader the CLI uses (`scenario::load_track`,
//! `scenario::load_vehicle`, `calibration::load_params`) from a real file, and
//! must give an error (never a panic, never a silently accepted value) whose
//! message is one line and names the file, the entry and the rule: the test
//! lists, per case, words that must appear. The CLI's exit code and one-line
//! stderr on the same files are checked in `pma-host-sim/tests/bad_files_cli.rs`.

use pma_host_sim::{calibration, scenario};
use std::path::PathBuf;

/// A minimal valid track (DESIGN §6 format).
pub const TRACK: &str = r#"name = "Example line"
running_time_supplement = 0.07

[[stops]]
name = "A"
position_m = 0.0
dwell_s = 60.0

[[stops]]
name = "B"
position_m = 2976.0
dwell_s = 30.0
run_time_s = 240.0

[[speed_limits]]
from_m = 0.0
kmh = 80.0

[[altitude]]
position_m = 0.0
altitude_m = 476.3
"#;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("pma-bad-files-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

/// `base` with the first occurrence of `from` replaced by `to` (panics if absent,
/// so a case cannot silently test the valid file).
fn edit(base: &str, from: &str, to: &str) -> String {
    assert!(base.contains(from), "`{from}` not in the base file");
    base.replacen(from, to, 1)
}

fn vehicle_toml() -> String {
    pma_plant::TrainConfig::preset(scenario::DEFAULT_VEHICLE)
        .expect("preset")
        .to_toml_string()
}

fn params_toml() -> String {
    let train = pma_plant::TrainConfig::preset(scenario::DEFAULT_VEHICLE).expect("preset");
    let p = calibration::params_for(&train, pma_core::params::StartStop::Off).expect("params");
    calibration::params_to_toml(&p).expect("toml")
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Track,
    Vehicle,
    Params,
}

fn load(kind: Kind, path: &std::path::Path) -> Result<(), String> {
    let s = path.to_str().expect("utf-8 temp path");
    let r = match kind {
        Kind::Track => scenario::load_track(s).map(|_| ()),
        Kind::Vehicle => scenario::load_vehicle(s).map(|_| ()),
        Kind::Params => calibration::load_params(path).map(|_| ()),
    };
    r.map_err(|e| format!("{e:#}"))
}

/// The case must fail with one line naming the file and every word of
/// `must`; returns what is wrong, if anything.
fn bad(kind: Kind, name: &str, bytes: &[u8], must: &[&str]) -> Option<String> {
    let path = write(name, bytes);
    let result = std::panic::catch_unwind(|| load(kind, &path));
    let msg = match result {
        Err(_) => return Some(format!("{name}: the loader panicked")),
        Ok(Ok(())) => return Some(format!("{name}: accepted")),
        Ok(Err(m)) => m,
    };
    eprintln!("{name}: {msg}");
    if msg.contains('\n') {
        return Some(format!("{name}: not one line: {msg}"));
    }
    if !msg.contains(name) {
        return Some(format!("{name}: the file is not named: {msg}"));
    }
    must.iter()
        .find(|w| !msg.contains(**w))
        .map(|w| format!("{name}: `{w}` missing from: {msg}"))
}

/// One case: the file's name, its bytes, the words its error must hold.
type Case<'a> = (&'a str, Vec<u8>, Vec<&'a str>);

/// A case whose file is an edited text (see [`edit`]).
fn edited<'a>(name: &'a str, text: String, must: &[&'a str]) -> Case<'a> {
    (name, text.into_bytes(), must.to_vec())
}

fn all_bad(kind: Kind, cases: Vec<Case<'_>>) {
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|(name, bytes, must)| bad(kind, name, bytes, must))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_base_files_are_valid() {
    assert_eq!(
        load(Kind::Track, &write("good-track.toml", TRACK.as_bytes())),
        Ok(())
    );
    assert_eq!(
        load(
            Kind::Vehicle,
            &write("good-vehicle.toml", vehicle_toml().as_bytes())
        ),
        Ok(())
    );
    assert_eq!(
        load(
            Kind::Params,
            &write("good-params.toml", params_toml().as_bytes())
        ),
        Ok(())
    );
}

#[test]
fn bad_tracks() {
    let t = TRACK;
    let cases: Vec<Case<'_>> = vec![
        edited(
            "t-wrong-type.toml",
            edit(t, "position_m = 2976.0", "position_m = \"far\""),
            &["stops[1].position_m", "invalid type", "line 11"],
        ),
        edited(
            "t-missing-field.toml",
            edit(t, "dwell_s = 30.0\n", ""),
            &["stops[1].dwell_s", "missing"],
        ),
        edited(
            "t-unknown-field.toml",
            edit(t, "dwell_s = 30.0", "dwel_s = 30.0"),
            &["stops[1].dwel_s", "unknown field"],
        ),
        edited(
            "t-nan.toml",
            edit(t, "position_m = 2976.0", "position_m = nan"),
            &["stops[1]", "position_m"],
        ),
        edited(
            "t-inf-limit.toml",
            edit(t, "kmh = 80.0", "kmh = inf"),
            &["speed_limits[0]", "kmh"],
        ),
        edited(
            "t-negative-dwell.toml",
            edit(t, "dwell_s = 30.0", "dwell_s = -30.0"),
            &["stops[1]", "dwell_s"],
        ),
        edited(
            "t-zero-speed.toml",
            edit(t, "kmh = 80.0", "kmh = 0.0"),
            &["speed_limits[0]", "kmh"],
        ),
        edited(
            "t-supplement.toml",
            edit(
                t,
                "running_time_supplement = 0.07",
                "running_time_supplement = -0.5",
            ),
            &["running_time_supplement"],
        ),
        edited(
            "t-stops-not-increasing.toml",
            edit(t, "position_m = 2976.0", "position_m = -10.0"),
            &["stops[1]", "increas"],
        ),
        edited(
            "t-no-limit-at-0.toml",
            edit(t, "from_m = 0.0", "from_m = 100.0"),
            &["speed_limits", "0"],
        ),
        (
            "t-one-stop.toml",
            Vec::from(
                t.split("[[stops]]\nname = \"B\"")
                    .next()
                    .unwrap_or("")
                    .to_string()
                    + "[[speed_limits]]\nfrom_m = 0.0\nkmh = 80.0\n",
            ),
            vec!["stops"],
        ),
        (
            "t-empty.toml",
            Vec::from(String::new()),
            vec!["name", "missing field"],
        ),
        (
            "t-syntax.toml",
            Vec::from(edit(t, "kmh = 80.0", "kmh = = 80")),
            // a syntax error has no entry yet (nothing was parsed): line and column
            vec!["(file)", "extra `=`", "line 17, column 7"],
        ),
        (
            "t-binary.toml",
            vec![0x00, 0xff, 0xfe, 0x13, 0x37, 0x80, 0x00],
            vec!["UTF-8"],
        ),
    ];
    all_bad(Kind::Track, cases);
}

#[test]
fn bad_vehicles() {
    let v = vehicle_toml();
    let mass = v
        .lines()
        .find(|l| l.starts_with("mass_kg"))
        .expect("mass_kg line")
        .to_string();
    let cases: Vec<Case<'_>> = vec![
        edited(
            "v-wrong-type.toml",
            edit(&v, &mass, "mass_kg = \"heavy\""),
            &["vehicle.mass_kg", "invalid type"],
        ),
        edited(
            "v-missing-field.toml",
            edit(&v, &format!("{mass}\n"), ""),
            &["vehicle.mass_kg", "missing"],
        ),
        edited(
            "v-unknown-field.toml",
            edit(&v, &mass, &mass.replace("mass_kg", "mas_kg")),
            &["vehicle.mas_kg", "unknown field"],
        ),
        edited(
            "v-nan.toml",
            edit(&v, &mass, "mass_kg = nan"),
            &["vehicle.mass_kg"],
        ),
        edited(
            "v-negative.toml",
            edit(&v, &mass, "mass_kg = -83000.0"),
            &["vehicle.mass_kg"],
        ),
        ("v-empty.toml", Vec::from(String::new()), vec!["missing"]),
        (
            "v-binary.toml",
            vec![0x7f, 0x45, 0x4c, 0x46, 0x02, 0x01, 0x00, 0xc3],
            vec!["UTF-8"],
        ),
    ];
    all_bad(Kind::Vehicle, cases);
}

#[test]
fn bad_params() {
    let p = params_toml();
    let line = |key: &str| {
        p.lines()
            .find(|l| l.split('=').next().map(str::trim) == Some(key))
            .unwrap_or_else(|| panic!("{key} not in the params TOML"))
            .to_string()
    };
    let soc_min = line("soc_min");
    let soc_max = line("soc_max");
    let cases: Vec<Case<'_>> = vec![
        edited(
            "p-wrong-type.toml",
            edit(&p, &soc_min, "soc_min = \"low\""),
            &["soc_min", "invalid type"],
        ),
        edited(
            "p-unknown-field.toml",
            edit(&p, &soc_min, &soc_min.replace("soc_min", "soc_mn")),
            &["soc_mn", "unknown"],
        ),
        edited(
            "p-nan.toml",
            edit(&p, &soc_min, "soc_min = nan"),
            &["soc_min"],
        ),
        edited(
            "p-out-of-range.toml",
            edit(&p, &soc_max, "soc_max = 1.5"),
            &["soc_max"],
        ),
        edited(
            "p-inconsistent.toml",
            edit(&p, &soc_min, "soc_min = 0.9"),
            &["soc_max", "inconsistent"],
        ),
        (
            "p-syntax.toml",
            Vec::from(format!("{p}\n[[[\n")),
            vec!["line "],
        ),
        (
            "p-binary.toml",
            vec![0xde, 0xad, 0xbe, 0xef, 0x00, 0x01],
            vec!["UTF-8"],
        ),
    ];
    all_bad(Kind::Params, cases);
}
