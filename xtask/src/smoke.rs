//! `cargo xtask smoke`: builds the `pma-host-sim` binary (release) and runs every
//! subcommand once on the short one-way track, checking exit codes, that the
//! JSON/CSV/SVG files appear, and that bad input gives a one-line error with a
//! non-zero exit and no panic message. `pil` is only checked for its `--help`
//! here (the PiL run itself is its own CI step: it needs QEMU and the firmware).

use crate::util::{cargo, root, run};
use std::path::{Path, PathBuf};
use std::process::Command;

const TRACK: &str = "staudenbahn-oneway";

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
}

/// Runs the binary with `args`; returns stdout. Fails on a non-zero exit.
fn ok(bin: &Path, args: &[&str]) -> Result<String, String> {
    eprintln!("    $ pma-host-sim {}", args.join(" "));
    let out = Command::new(bin)
        .args(args)
        .output()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    if !out.status.success() {
        return Err(format!(
            "`pma-host-sim {}` failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Runs the binary with bad `args`: it must fail with exactly one line on
/// stderr starting `error:` and no panic message.
fn bad(bin: &Path, args: &[&str]) -> Result<(), String> {
    eprintln!("    $ pma-host-sim {}   (must fail)", args.join(" "));
    let out = Command::new(bin)
        .args(args)
        .output()
        .map_err(|e| format!("cannot start {}: {e}", bin.display()))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    if out.status.success() {
        return Err(format!("`{}` succeeded on bad input", args.join(" ")));
    }
    if stderr.contains("panicked") || lines.len() != 1 || !lines[0].starts_with("error:") {
        return Err(format!(
            "`{}`: expected a one-line `error: …`, got:\n{stderr}",
            args.join(" ")
        ));
    }
    eprintln!("      {}", lines[0]);
    Ok(())
}

fn exists(path: &Path) -> Result<(), String> {
    match std::fs::metadata(path) {
        Ok(m) if m.len() > 0 => Ok(()),
        _ => Err(format!(
            "expected output {} is missing or empty",
            path.display()
        )),
    }
}

/// The JSON document at `path` has the top-level field `key`.
fn has_field(path: &Path, key: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if doc.get(key).is_some() {
        Ok(())
    } else {
        Err(format!("{} has no field `{key}`", path.display()))
    }
}

/// Builds the binary and smoke-runs every subcommand.
pub fn run_smoke(_args: &[String]) -> Result<(), String> {
    run(
        "build pma-host-sim (release)",
        cargo().args([
            "build",
            "--release",
            "-p",
            "pma-host-sim",
            "--bin",
            "pma-host-sim",
        ]),
    )?;
    let bin = target_dir().join("release").join("pma-host-sim");
    let tmp = target_dir().join("smoke");
    std::fs::create_dir_all(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let s = |p: &str| tmp.join(p);
    let sp = |p: &Path| p.to_string_lossy().into_owned();
    eprintln!("\n==> CLI smoke runs in {}", tmp.display());

    let list = ok(&bin, &["tracks"])?;
    if !list.contains(TRACK) {
        return Err(format!("`tracks` does not list {TRACK}:\n{list}"));
    }
    let toml = ok(&bin, &["tracks", "--export", TRACK])?;
    let track_file = s("track.toml");
    std::fs::write(&track_file, toml).map_err(|e| format!("cannot write track: {e}"))?;
    ok(&bin, &["vehicles"])?;
    let vehicle = ok(&bin, &["vehicles", "--export", "vt642-hybrid"])?;
    let vehicle_file = s("vehicle.toml");
    std::fs::write(&vehicle_file, vehicle).map_err(|e| format!("cannot write vehicle: {e}"))?;
    let params = ok(&bin, &["params"])?;
    let params_file = s("params.toml");
    std::fs::write(&params_file, params).map_err(|e| format!("cannot write params: {e}"))?;

    // Runs from the exported files, so export and load agree.
    let run_json = s("run.json");
    ok(
        &bin,
        &[
            "run",
            "--strategy",
            "pma",
            "--start-stop",
            "halt",
            "--track",
            &sp(&track_file),
            "--vehicle",
            &sp(&vehicle_file),
            "--config",
            &sp(&params_file),
            "--json",
            &sp(&run_json),
            "--out",
            &sp(&s("run")),
        ],
    )?;
    has_field(&run_json, "fc_cor_l")?;
    exists(&s("run").join("pma-halt.csv"))?;
    let fitted = s("fitted-battery.toml");
    ok(
        &bin,
        &[
            "fit-battery",
            "--log",
            &sp(&s("run").join("pma-halt.csv")),
            "--battery",
            "1",
            "--vehicle",
            &sp(&vehicle_file),
            "--out",
            &sp(&fitted),
            "--json",
            &sp(&s("fitted-battery.json")),
            "--plot",
            &sp(&s("fitted-battery.svg")),
        ],
    )?;
    let toml_text = std::fs::read_to_string(&fitted)
        .map_err(|e| format!("cannot read {}: {e}", fitted.display()))?;
    if !toml_text.lines().any(|l| l.trim() == "[[batteries]]") {
        return Err(format!("{} has no [[batteries]] table", fitted.display()));
    }
    has_field(&s("fitted-battery.json"), "rms_voltage_fit_v")?;
    exists(&s("fitted-battery.svg"))?;
    for strategy in ["conventional", "rule"] {
        ok(&bin, &["run", "--strategy", strategy, "--track", TRACK])?;
    }
    let cs_json = s("case-study.json");
    ok(
        &bin,
        &[
            "case-study",
            "--track",
            TRACK,
            "--json",
            &sp(&cs_json),
            "--out",
            &sp(&s("case-study")),
        ],
    )?;
    has_field(&cs_json, "reduction_hybrid_pct")?;
    for f in [
        "fig9.svg",
        "fig10.svg",
        "fig11.svg",
        "conventional.csv",
        "pma-off.csv",
    ] {
        exists(&s("case-study").join(f))?;
    }
    ok(
        &bin,
        &[
            "compare",
            "--track",
            TRACK,
            "--json",
            &sp(&s("compare.json")),
        ],
    )?;
    exists(&s("compare.json"))?;
    ok(&bin, &["pil", "--help"])?;
    let grid = s("grid.toml");
    std::fs::write(
        &grid,
        format!("track = \"{TRACK}\"\n[grid]\nbattery_capacity_ah = [60.0, 90.0]\nsoc_target = [0.55]\n"),
    )
    .map_err(|e| format!("cannot write grid: {e}"))?;
    ok(
        &bin,
        &[
            "sweep",
            &sp(&grid),
            "--json",
            &sp(&s("sweep.json")),
            "--csv",
            &sp(&s("sweep.csv")),
        ],
    )?;
    has_field(&s("sweep.json"), "rows")?;
    let sweep = std::fs::read_to_string(s("sweep.json")).map_err(|e| format!("sweep.json: {e}"))?;
    let sweep: serde_json::Value =
        serde_json::from_str(&sweep).map_err(|e| format!("sweep.json: {e}"))?;
    if sweep["points"] != 2 || sweep["failed"] != 0 {
        return Err(format!(
            "sweep.json: expected 2 points and 0 failed, got {} and {}",
            sweep["points"], sweep["failed"]
        ));
    }
    let csv = std::fs::read_to_string(s("sweep.csv")).map_err(|e| format!("sweep.csv: {e}"))?;
    if !csv.starts_with("battery_capacity_ah,soc_target,") || csv.lines().count() != 3 {
        return Err(format!("sweep.csv: unexpected header or rows:\n{csv}"));
    }

    bad(&bin, &["run", "--strategy", "fuzzy"])?;
    bad(
        &bin,
        &[
            "run",
            "--strategy",
            "pma",
            "--track",
            "/nonexistent/track.toml",
        ],
    )?;
    bad(&bin, &["vehicles", "--export", "no-such-train"])?;
    let bad_grid = s("bad-grid.toml");
    std::fs::write(&bad_grid, "[grid]\nsoc_traget = [0.5]\n")
        .map_err(|e| format!("cannot write: {e}"))?;
    bad(&bin, &["sweep", &sp(&bad_grid)])?;
    bad(&bin, &["fit-battery", "--log", &sp(&params_file)])?;
    let broken = s("broken-params.toml");
    std::fs::write(&broken, "soc_target = 1.5\n").map_err(|e| format!("cannot write: {e}"))?;
    bad(
        &bin,
        &[
            "run",
            "--strategy",
            "pma",
            "--track",
            TRACK,
            "--config",
            &sp(&broken),
        ],
    )?;
    eprintln!("<== CLI smoke runs passed");
    Ok(())
}
