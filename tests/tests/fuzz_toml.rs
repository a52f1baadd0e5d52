//! Bounded fuzzing of the TOML loaders with proptest on stable:
//! track ([`pma_plant::Track::from_toml_str`]), vehicle
//! ([`pma_plant::TrainConfig::from_toml_str`]) and controller parameters
//! ([`pma_host_sim::calibration::params_from_toml_str`]).
//!
//! * arbitrary text: never a panic; every error is one line;
//! * mutated valid files (a line deleted, duplicated or swapped, a number
//!   replaced by an extreme or non-finite value, the text truncated, bytes
//!   inserted): never a panic; an error is one line naming the source; a file
//!   that is accepted is really valid: it serialises back and loads to the
//!   same value, a track answers its queries with finite numbers, a vehicle
//!   builds a [`pma_plant::Train`] whose first steps stay finite, and
//!   parameters run a controller step with finite outputs.
//!
//! Cases per property: `PROPTEST_CASES` if set, else [`DEFAULT_CASES`]. The
//! cargo-fuzz target is `fuzz/fuzz_targets/toml_loaders.rs`.

use pma_host_sim::calibration;
use pma_plant::{Track, Train, TrainCommand, TrainConfig, UnitCommand};
use proptest::prelude::*;

/// Cases per property in CI.
pub const DEFAULT_CASES: u32 = 300;

fn config() -> ProptestConfig {
    pma_tests::proptest_config(DEFAULT_CASES)
}

const SOURCE: &str = "fuzz.toml";

fn track_text() -> String {
    match Track::embedded("staudenbahn-oneway") {
        Some(t) => t.to_toml_string(),
        None => panic!("embedded track"),
    }
}

fn vehicle_text() -> String {
    match TrainConfig::preset("vt642-hybrid") {
        Some(v) => v.to_toml_string(),
        None => panic!("preset"),
    }
}

fn params_text() -> String {
    let train = TrainConfig::preset("vt642-hybrid").unwrap_or_else(|| panic!("preset"));
    let p = calibration::params_for(&train, pma_core::params::StartStop::Off)
        .unwrap_or_else(|e| panic!("{e:#}"));
    calibration::params_to_toml(&p).unwrap_or_else(|e| panic!("{e:#}"))
}

#[derive(Clone, Debug)]
enum Edit {
    DeleteLine(usize),
    DuplicateLine(usize),
    SwapLines(usize, usize),
    Number(usize, &'static str),
    Truncate(usize),
    Insert(usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    let extreme = prop::sample::select(vec![
        "nan",
        "inf",
        "-inf",
        "0",
        "-0.0",
        "-1",
        "1e308",
        "-1e308",
        "1e-320",
        "7",
        "\"x\"",
        "[]",
        "{}",
        "true",
        "18446744073709551616",
        "0.5",
    ]);
    prop_oneof![
        any::<usize>().prop_map(Edit::DeleteLine),
        any::<usize>().prop_map(Edit::DuplicateLine),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Edit::SwapLines(a, b)),
        (any::<usize>(), extreme).prop_map(|(i, v)| Edit::Number(i, v)),
        any::<usize>().prop_map(Edit::Truncate),
        (any::<usize>(), "[ -~\n]{1,8}").prop_map(|(i, s)| Edit::Insert(i, s)),
    ]
}

fn apply(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match e {
        Edit::DeleteLine(i) => {
            if !lines.is_empty() {
                lines.remove(i % n);
            }
        }
        Edit::DuplicateLine(i) => {
            if !lines.is_empty() {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
        }
        Edit::SwapLines(a, b) => {
            if !lines.is_empty() {
                lines.swap(a % n, b % n);
            }
        }
        Edit::Number(i, v) => {
            // the i-th `key = value` line gets the value v
            let kv: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if !kv.is_empty() {
                let k = kv[i % kv.len()];
                let key = lines[k].split(" = ").next().unwrap_or("").to_string();
                lines[k] = format!("{key} = {v}");
            }
        }
        Edit::Truncate(i) => {
            let t = lines.join("\n");
            let mut cut = i % (t.len() + 1);
            while !t.is_char_boundary(cut) {
                cut -= 1;
            }
            return t[..cut].to_string();
        }
        Edit::Insert(i, s) => {
            let t = lines.join("\n");
            let mut at = i % (t.len() + 1);
            while !t.is_char_boundary(at) {
                at -= 1;
            }
            return format!("{}{}{}", &t[..at], s, &t[at..]);
        }
    }
    lines.join("\n") + "\n"
}

fn one_line(e: &str) -> Result<(), TestCaseError> {
    prop_assert!(!e.contains('\n'), "multi-line error: {}", e);
    prop_assert!(e.contains(SOURCE), "source not named: {}", e);
    Ok(())
}

fn check_track(text: &str) -> Result<(), TestCaseError> {
    match Track::from_toml_str(text, SOURCE) {
        Err(e) => one_line(&e.to_string()),
        Ok(t) => {
            let back = Track::from_toml_str(&t.to_toml_string(), SOURCE);
            prop_assert_eq!(
                back.as_ref().ok(),
                Some(&t),
                "accepted track does not round-trip"
            );
            let len = t.length_m();
            prop_assert!(len.is_finite() && len > 0.0);
            for k in 0..=20 {
                let x = len * f64::from(k) / 20.0;
                prop_assert!(t.grade_rad(x).is_finite() && t.altitude_m(x).is_finite());
                let v = t.speed_limit_mps(x);
                prop_assert!(v.is_finite() && v > 0.0, "speed limit {} at {} m", v, x);
            }
            Ok(())
        }
    }
}

fn check_vehicle(text: &str) -> Result<(), TestCaseError> {
    match TrainConfig::from_toml_str(text, SOURCE) {
        Err(e) => one_line(&e.to_string()),
        Ok(cfg) => {
            let back = TrainConfig::from_toml_str(&cfg.to_toml_string(), SOURCE);
            prop_assert_eq!(
                back.as_ref().ok(),
                Some(&cfg),
                "accepted vehicle does not round-trip"
            );
            let mut train = match Train::new(&cfg, 0.5) {
                Ok(t) => t,
                Err(e) => return Err(TestCaseError::fail(format!("accepted but Train::new: {e}"))),
            };
            let cmd = TrainCommand {
                units: vec![
                    UnitCommand {
                        engine_on: true,
                        engine_power_w: 100e3,
                        mg_power_w: 50e3,
                        clutch_closed: true,
                        gear: 1,
                    };
                    cfg.units.len()
                ],
                ..TrainCommand::default()
            };
            for _ in 0..50 {
                train.step(0.01, &cmd, 0.0);
            }
            let m = train.measurements();
            prop_assert!(m.speed_mps.is_finite() && m.position_m.is_finite());
            prop_assert!(train.fuel_kg().is_finite());
            for b in &m.batteries {
                prop_assert!(
                    b.soc.is_finite() && b.voltage_v.is_finite() && b.current_a.is_finite()
                );
            }
            Ok(())
        }
    }
}

fn check_params(text: &str) -> Result<(), TestCaseError> {
    match calibration::params_from_toml_str(text, SOURCE) {
        Err(e) => one_line(&format!("{e:#}")),
        Ok(p) => {
            let mut pma = pma_core::Pma::<64>::new(p);
            let out = pma.step(&pma_core::signals::Inputs::default());
            for u in &out.units {
                prop_assert!(u.engine_power_w.is_finite() && u.mg_power_w.is_finite());
            }
            prop_assert!(out.friction_brake_power_w.is_finite());
            Ok(())
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_text_never_panics(text in "(?s).{0,400}", bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let lossy = String::from_utf8_lossy(&bytes).into_owned();
        for t in [&text, &lossy] {
            check_track(t)?;
            check_vehicle(t)?;
            check_params(t)?;
        }
    }

    #[test]
    fn mutated_tracks(edits in prop::collection::vec(edit(), 1..4)) {
        let t = edits.iter().fold(track_text(), |t, e| apply(&t, e));
        check_track(&t)?;
    }

    #[test]
    fn mutated_vehicles(edits in prop::collection::vec(edit(), 1..4)) {
        let t = edits.iter().fold(vehicle_text(), |t, e| apply(&t, e));
        check_vehicle(&t)?;
    }

    #[test]
    fn mutated_parameters(edits in prop::collection::vec(edit(), 1..4)) {
        let t = edits.iter().fold(params_text(), |t, e| apply(&t, e));
        check_params(&t)?;
    }
}
