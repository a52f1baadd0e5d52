//! cargo-fuzz target: the TOML loaders (track, vehicle, controller
//! parameters) on arbitrary text.
//!
//! Properties (as in `tests/tests/fuzz_toml.rs`): no panic; errors are one
//! line naming the source; an accepted track or vehicle serialises back and
//! loads to the same value; accepted parameters run a controller step with
//! finite outputs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pma_plant::{Track, TrainConfig};

const SOURCE: &str = "fuzz.toml";

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Track::from_toml_str(text, SOURCE) {
        Ok(t) => {
            let back = Track::from_toml_str(&t.to_toml_string(), SOURCE).expect("round trip");
            assert_eq!(back, t);
            for k in 0..=10 {
                let x = t.length_m() * f64::from(k) / 10.0;
                assert!(t.grade_rad(x).is_finite() && t.altitude_m(x).is_finite());
                assert!(t.speed_limit_mps(x) > 0.0);
            }
        }
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n') && m.contains(SOURCE), "{m}");
        }
    }
    match TrainConfig::from_toml_str(text, SOURCE) {
        Ok(c) => {
            let back = TrainConfig::from_toml_str(&c.to_toml_string(), SOURCE).expect("round trip");
            assert_eq!(back, c);
            assert!(pma_plant::Train::new(&c, 0.5).is_ok());
        }
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n') && m.contains(SOURCE), "{m}");
        }
    }
    match pma_host_sim::calibration::params_from_toml_str(text, SOURCE) {
        Ok(p) => {
            let mut pma = pma_core::Pma::<64>::new(p);
            let out = pma.step(&pma_core::signals::Inputs::default());
            assert!(out
                .units
                .iter()
                .all(|u| u.engine_power_w.is_finite() && u.mg_power_w.is_finite()));
        }
        Err(e) => {
            let m = format!("{e:#}");
            assert!(!m.contains('\n') && m.contains(SOURCE), "{m}");
        }
    }
});
