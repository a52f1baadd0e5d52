//! `cargo xtask dt-study`: how the controller period `Ts` (`run --dt`)
//! changes a journey's figures. For every track and strategy it runs the
//! release CLI (`pma-host-sim run --dt DT --json F`) at Ts = 10 ms and at
//! each study period, and prints a Markdown table of FC_Cor, end SOC, max
//! |SOC − target| at halts and the violations, each against the 10 ms run,
//! and the steps (the work of the run). Not part of CI (about 2 min per
//! track and strategy on a quiet core).
//!
//! Options: `--tracks a,b,c` (default: staudenbahn, oldenburg-quakenbrueck,
//! alsternordbahn), `--strategies a,b` (default: pma, rule, aecms,
//! conventional), `--dt 0.02,0.05,...` (default 0.02, 0.05, 0.1, 0.2).

use crate::util::{build_cli, root};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The reference period, s.
const REFERENCE_DT_S: f64 = 0.01;
/// FC_Cor tolerance of a study period, relative (0.1 %).
const FC_COR_TOLERANCE: f64 = 1e-3;

struct Figures {
    fc_cor_l: f64,
    soc_end: f64,
    max_soc_dev_at_halts: f64,
    constraint_violations: u64,
    speed_limit_violations: u64,
    steps: u64,
    wall_s: f64,
}

fn list(rest: &[String], flag: &str, default: &[&str]) -> Result<Vec<String>, String> {
    match rest.iter().position(|a| a == flag) {
        Some(i) => {
            let v = rest
                .get(i + 1)
                .ok_or_else(|| format!("{flag} needs a comma-separated list"))?;
            Ok(v.split(',').map(str::to_string).collect())
        }
        None => Ok(default.iter().map(|s| s.to_string()).collect()),
    }
}

fn run_one(
    cli: &Path,
    dir: &Path,
    track: &str,
    strategy: &str,
    dt: f64,
) -> Result<Figures, String> {
    let json = dir.join(format!("{track}-{strategy}-{dt}.json"));
    let status = Command::new(cli)
        .args(["run", "--strategy", strategy, "--track", track, "--dt"])
        .arg(format!("{dt}"))
        .arg("--json")
        .arg(&json)
        .stdout(std::process::Stdio::null())
        .status()
        .map_err(|e| format!("cannot start {}: {e}", cli.display()))?;
    if !status.success() {
        return Err(format!(
            "pma-host-sim run --strategy {strategy} --track {track} --dt {dt}: {status}"
        ));
    }
    let text = std::fs::read_to_string(&json).map_err(|e| format!("{}: {e}", json.display()))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", json.display()))?;
    let f = |k: &str| {
        v.get(k)
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("{}: no number `{k}`", json.display()))
    };
    let u = |k: &str| {
        v.get(k)
            .and_then(Value::as_u64)
            .ok_or_else(|| format!("{}: no count `{k}`", json.display()))
    };
    Ok(Figures {
        fc_cor_l: f("fc_cor_l")?,
        soc_end: f("soc_end")?,
        max_soc_dev_at_halts: f("max_soc_dev_at_halts")?,
        constraint_violations: u("constraint_violations")?,
        speed_limit_violations: u("speed_limit_violations")?,
        steps: u("steps")?,
        wall_s: f("wall_s")?,
    })
}

/// Runs the study and prints its table (module doc).
pub fn run_dt_study(rest: &[String]) -> Result<(), String> {
    let tracks = list(
        rest,
        "--tracks",
        &["staudenbahn", "oldenburg-quakenbrueck", "alsternordbahn"],
    )?;
    let strategies = list(
        rest,
        "--strategies",
        &["pma", "rule", "aecms", "conventional"],
    )?;
    let dts: Vec<f64> = list(rest, "--dt", &["0.02", "0.05", "0.1", "0.2"])?
        .iter()
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .filter(|d| d.is_finite() && *d > 0.0)
                .ok_or_else(|| format!("--dt: `{s}` is not a period in s (> 0)"))
        })
        .collect::<Result<_, _>>()?;
    build_cli("build the release pma-host-sim")?;
    let cli: PathBuf = root().join("target/release/pma-host-sim");
    let dir = root().join("target/dt-study");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    println!("| track | strategy | Ts ms | FC_Cor L | ΔFC_Cor vs 10 ms | end SOC % | Δ end SOC pp | max \\|SOC − target\\| at halts % | c.v. / s.l.v. | steps | speed-up |");
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let mut largest_within: Option<f64> = None;
    let mut worst: Vec<(f64, f64)> = dts.iter().map(|d| (*d, 0.0)).collect();
    for track in &tracks {
        for strategy in &strategies {
            eprintln!("dt-study: {track} {strategy} at {REFERENCE_DT_S} s");
            let r = run_one(&cli, &dir, track, strategy, REFERENCE_DT_S)?;
            let row = |dt: f64, x: &Figures| {
                println!(
                    "| {track} | {strategy} | {:.0} | {:.3} | {:+.3} % | {:.2} | {:+.2} | {:.2} | {} / {} | {} | {:.1}× |",
                    dt * 1e3,
                    x.fc_cor_l,
                    100.0 * (x.fc_cor_l / r.fc_cor_l - 1.0),
                    100.0 * x.soc_end,
                    100.0 * (x.soc_end - r.soc_end),
                    100.0 * x.max_soc_dev_at_halts,
                    x.constraint_violations,
                    x.speed_limit_violations,
                    x.steps,
                    r.steps as f64 / x.steps as f64,
                );
            };
            row(REFERENCE_DT_S, &r);
            for (k, dt) in dts.iter().enumerate() {
                eprintln!("dt-study: {track} {strategy} at {dt} s");
                let x = run_one(&cli, &dir, track, strategy, *dt)?;
                row(*dt, &x);
                let rel = (x.fc_cor_l / r.fc_cor_l - 1.0).abs();
                worst[k].1 = worst[k].1.max(rel);
                eprintln!(
                    "  wall {:.2} s against {:.2} s at {REFERENCE_DT_S} s",
                    x.wall_s, r.wall_s
                );
            }
        }
    }
    println!();
    for (dt, rel) in &worst {
        println!(
            "Ts = {:.0} ms: largest |ΔFC_Cor| {:.3} % over these runs",
            dt * 1e3,
            100.0 * rel
        );
        if *rel <= FC_COR_TOLERANCE {
            largest_within = Some(largest_within.map_or(*dt, |d: f64| d.max(*dt)));
        }
    }
    match largest_within {
        Some(dt) => println!(
            "largest Ts within {:.1} % of the 10 ms FC_Cor on every run: {:.0} ms",
            100.0 * FC_COR_TOLERANCE,
            dt * 1e3
        ),
        None => println!(
            "no study period within {:.1} % of the 10 ms FC_Cor on every run",
            100.0 * FC_COR_TOLERANCE
        ),
    }
    Ok(())
}
