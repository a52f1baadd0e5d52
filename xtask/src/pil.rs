//! `cargo xtask pil`: builds the firmware and runs `pma-host-sim pil`
//! (the firmware in QEMU as the closed loop's controller, every output
//! compared with the host core).
//!
//! * `cargo xtask pil` runs the default journey (the Staudenbahn round trip,
//!   ≈ 406,000 steps, about 2 minutes) on the Ethernet link (the firmware's
//!   LAN9118 on a loopback UDP socket); `--link uart` uses UART0 instead
//!   (≈ 7–15 ms per step: the default journey then takes 1–2 hours);
//!   `--short` the CI line [`SHORT_TRACK`]; `--track T` any track; further
//!   arguments go to `pma-host-sim pil`. The run must have zero mismatches
//!   and zero link errors.
//!   `--strategy pma-route` runs the route mode (the firmware sent the
//!   route previews the host strategy sends; their statuses must match too).
//! * [`pil_short`] (`cargo xtask pil --ci`, for `cargo xtask ci`): the QEMU
//!   link tests (`tests/tests/pil_link.rs` and `tests/tests/pil_route.rs`,
//!   with [`REQUIRE_QEMU_ENV`] set so
//!   that a missing QEMU or ELF fails instead of skipping) and the short
//!   journey on both links, each with zero mismatches and zero link errors,
//!   and once more with `pma-route`;
//!   then the short journey once per kind of ECU fault ([`ECU_FAULTS`], on
//!   the Ethernet link): it completes with zero constraint violations and
//!   zero mismatches, each reset counted and its learnt state restored.

use crate::firmware::{build_debug_panic, build_mps2, debug_panic_elf, firmware_elf};
use crate::util::{cargo, root, run};
use std::path::{Path, PathBuf};

/// Set to `1` by xtask: the QEMU tests fail (instead of skipping) when QEMU
/// or the firmware ELF is missing.
pub const REQUIRE_QEMU_ENV: &str = "PMA_REQUIRE_QEMU";

/// The CI's short PiL line.
pub const SHORT_TRACK: &str = "pma-firmware/pil/short-line.toml";

fn short_track() -> PathBuf {
    root().join(SHORT_TRACK)
}

/// Runs `pma-host-sim pil --track T --json FILE [extra…]` (release build)
/// and returns the JSON text.
pub fn host_sim_pil(track: &str, extra: &[&str], json: &Path) -> Result<String, String> {
    let track_arg = if Path::new(track).is_relative() && root().join(track).is_file() {
        root().join(track).display().to_string()
    } else {
        track.to_string()
    };
    let json_arg = json.display().to_string();
    if let Some(dir) = json.parent() {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    let mut cmd = cargo();
    cmd.args(["run", "--release", "-q", "-p", "pma-host-sim", "--", "pil"])
        .args(["--track", &track_arg, "--json", &json_arg])
        .args(["--firmware", &firmware_elf().display().to_string()])
        .args(extra);
    let _ = std::fs::remove_file(json);
    run(&format!("PiL in QEMU on `{track}`"), &mut cmd)?;
    std::fs::read_to_string(json).map_err(|e| format!("cannot read {}: {e}", json.display()))
}

/// Parses the PiL JSON document `text`.
pub fn parse_json(text: &str) -> Result<serde_json::Value, String> {
    serde_json::from_str(text).map_err(|e| format!("PiL JSON: {e}"))
}

/// The number at `path` (object keys from the top) in the PiL JSON `doc`.
pub fn json_number(doc: &serde_json::Value, path: &[&str]) -> Result<f64, String> {
    path.iter()
        .try_fold(doc, |v, k| v.get(k))
        .and_then(serde_json::Value::as_f64)
        .ok_or_else(|| format!("PiL JSON: no number `{}`", path.join(".")))
}

/// The QEMU link tests and the short journey (for `cargo xtask ci`).
pub fn pil_short() -> Result<(), String> {
    build_mps2()?;
    build_debug_panic()?;
    run(
        "PiL link tests in QEMU (corrupt frames, timeout, calibration, debug panic, route frames)",
        cargo()
            .args([
                "test",
                "-p",
                "pma-tests",
                "--test",
                "pil_link",
                "--test",
                "pil_route",
            ])
            .env(REQUIRE_QEMU_ENV, "1")
            .env("PMA_FIRMWARE_ELF", firmware_elf())
            .env("PMA_FIRMWARE_PANIC_ELF", debug_panic_elf()),
    )?;
    for link in ["uart", "ethernet"] {
        let json = root().join(format!("target/pil-short-{link}.json"));
        let text = host_sim_pil(
            &short_track().display().to_string(),
            &["--link", link],
            &json,
        )?;
        check_clean(&parse_json(&text)?)?;
    }
    let json = root().join("target/pil-short-route.json");
    let text = host_sim_pil(
        &short_track().display().to_string(),
        &["--strategy", "pma-route"],
        &json,
    )?;
    check_clean(&parse_json(&text)?)?;
    pil_ecu_faults()
}

/// The ECU faults of the CI, with the resets each must count.
pub const ECU_FAULTS: [(&str, f64); 4] = [
    ("reset:at=40s", 1.0),
    ("hang:at=40s", 1.0),
    ("outage:2s,at=40s", 0.0),
    ("corrupt:0.01", 0.0),
];

/// The short journey under each of [`ECU_FAULTS`].
fn pil_ecu_faults() -> Result<(), String> {
    for (spec, resets) in ECU_FAULTS {
        let name = spec.split(':').next().unwrap_or(spec);
        let json = root().join(format!("target/pil-short-ecu-{name}.json"));
        let text = host_sim_pil(
            &short_track().display().to_string(),
            &["--link", "ethernet", "--ecu-fault", spec],
            &json,
        )?;
        check_ecu_fault(spec, &text, resets)?;
    }
    Ok(())
}

/// Completed, zero constraint violations, zero mismatches, `resets` resets
/// each with its state restored.
fn check_ecu_fault(spec: &str, text: &str, resets: f64) -> Result<(), String> {
    let doc = parse_json(text)?;
    let get = |k: &str| json_number(&doc, &[k]);
    let (steps, mismatches, violations, got_resets) = (
        get("steps")?,
        get("mismatches")?,
        get("constraint_violations")?,
        get("resets")?,
    );
    let completed = doc.get("completed").and_then(serde_json::Value::as_bool) == Some(true);
    let restored: Vec<bool> = doc
        .get("restored_state")
        .and_then(serde_json::Value::as_array)
        .ok_or("PiL JSON: no array `restored_state`")?
        .iter()
        .map(|v| v.as_bool() == Some(true))
        .collect();
    if steps < 1.0 || !completed || mismatches != 0.0 || violations != 0.0 {
        return Err(format!(
            "PiL --ecu-fault {spec}: completed {completed}, {mismatches} mismatches, {violations} constraint violations in {steps} steps (must complete with 0 and 0)"
        ));
    }
    if got_resets != resets || restored.len() as f64 != resets || restored.contains(&false) {
        return Err(format!(
            "PiL --ecu-fault {spec}: {got_resets} resets (expected {resets}), restored {restored:?} (all must be true)"
        ));
    }
    let fuel = get("fuel_l")?;
    let fc_cor = get("fc_cor_l")?;
    eprintln!(
        "PiL --ecu-fault {spec}: completed, 0 violations, 0 mismatches, {got_resets} resets restored, fuel {fuel:.4} L, FC_Cor {fc_cor:.4} L"
    );
    Ok(())
}

/// Zero mismatches and zero link errors, at least one step.
fn check_clean(doc: &serde_json::Value) -> Result<(), String> {
    let get = |k: &str| json_number(doc, &[k]);
    let (steps, mismatches, errors) = (get("steps")?, get("mismatches")?, get("link_errors")?);
    if steps < 1.0 {
        return Err("PiL: the journey ran no step".into());
    }
    if mismatches != 0.0 || errors != 0.0 {
        return Err(format!(
            "PiL: {mismatches} mismatching steps and {errors} link errors in {steps} steps (both must be 0)"
        ));
    }
    // route mode: the firmware's status after each preview is the host core's
    let route_mismatches = json_number(doc, &["journey", "route_mismatches"]).unwrap_or(0.0);
    if route_mismatches != 0.0 {
        return Err(format!(
            "PiL: {route_mismatches} route previews with another status on the firmware than on the host core (must be 0)"
        ));
    }
    let timeouts = get("link_timeouts").unwrap_or(0.0);
    eprintln!("PiL: {steps} steps, 0 mismatches, 0 link errors ({timeouts} link timeouts)");
    Ok(())
}

/// `cargo xtask pil [--ci | --short | --track T] [--link uart|ethernet]
/// [--json FILE] [pma-host-sim pil options…]` (`--ci`: [`pil_short`];
/// the JSON goes to `target/pil.json` unless `--json` names a file).
pub fn run_pil(args: &[String]) -> Result<(), String> {
    if args.first().map(String::as_str) == Some("--ci") {
        return pil_short();
    }
    build_mps2()?;
    let mut track = "staudenbahn".to_string();
    let mut json = root().join("target/pil.json");
    let mut extra: Vec<&str> = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--short" => track = short_track().display().to_string(),
            "--track" => track = it.next().ok_or("pil: --track needs a value")?.clone(),
            "--json" => json = it.next().ok_or("pil: --json needs a file")?.into(),
            other => extra.push(other),
        }
    }
    let text = host_sim_pil(&track, &extra, &json)?;
    eprintln!("PiL JSON: {}", json.display());
    check_clean(&parse_json(&text)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_number_follows_the_path() {
        let t = parse_json(r#"{"steps": 12, "journey": {"steps": 5, "x": {"steps": 1}}, "name": "a\"steps\": 9", "max": 1.5e3}"#).unwrap();
        assert_eq!(json_number(&t, &["steps"]), Ok(12.0));
        assert_eq!(json_number(&t, &["max"]), Ok(1500.0));
        assert_eq!(json_number(&t, &["journey", "steps"]), Ok(5.0));
        assert_eq!(json_number(&t, &["journey", "x", "steps"]), Ok(1.0));
        assert!(json_number(&t, &["missing"])
            .unwrap_err()
            .contains("`missing`"));
        assert!(json_number(&t, &["journey"]).is_err());
        assert!(json_number(&t, &["name"]).is_err());
        assert!(parse_json("{\"steps\": ").is_err());
    }

    #[test]
    fn clean_run_is_required() {
        let clean = |json: &str| check_clean(&parse_json(json).unwrap()).is_ok();
        assert!(clean(r#"{"steps": 10, "mismatches": 0, "link_errors": 0}"#));
        assert!(!clean(
            r#"{"steps": 10, "mismatches": 1, "link_errors": 0}"#
        ));
        assert!(!clean(
            r#"{"steps": 10, "mismatches": 0, "link_errors": 2}"#
        ));
        assert!(!clean(r#"{"steps": 0, "mismatches": 0, "link_errors": 0}"#));
        assert!(clean(
            r#"{"steps": 10, "mismatches": 0, "link_errors": 0, "journey": {"route_mismatches": 0}}"#
        ));
        assert!(!clean(
            r#"{"steps": 10, "mismatches": 0, "link_errors": 0, "journey": {"route_mismatches": 1}}"#
        ));
    }
}
