//! `cargo xtask dp-table`: `pma-host-sim compare` on every embedded line
//! with start/stop off, at halt and always, gathered into one Markdown table
//! (every line × strategy: FC_Cor, fuel, end SOC, gap to DP in FC_Cor and in
//! fuel, charge-sustaining mark), the README's table of the baselines.
//!
//! Options: `--track NAME` (repeatable; default every line `pma-host-sim
//! tracks` lists), `--start-stop off|halt|always` (repeatable; default all
//! three), `--out DIR` (default `target/dp-table`: one `compare` JSON per run
//! and `table.md`).

use crate::util::{build_cli, root, run};
use std::path::PathBuf;
use std::process::Command;

/// Runs the task with its command-line arguments.
pub fn run_dp_table(args: &[String]) -> Result<(), String> {
    let mut tracks: Vec<String> = Vec::new();
    let mut variants: Vec<String> = Vec::new();
    let mut out = root().join("target/dp-table");
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .cloned()
                .ok_or_else(|| format!("dp-table: {name} needs a value"))
        };
        match a.as_str() {
            "--track" => tracks.push(value("--track")?),
            "--start-stop" => {
                let v = value("--start-stop")?;
                if !matches!(v.as_str(), "off" | "halt" | "always") {
                    return Err(format!(
                        "dp-table: --start-stop `{v}`: expected off, halt or always"
                    ));
                }
                variants.push(v);
            }
            "--out" => out = PathBuf::from(value("--out")?),
            other => return Err(format!("dp-table: unknown argument `{other}`")),
        }
    }
    if variants.is_empty() {
        variants = vec!["off".into(), "halt".into(), "always".into()];
    }
    build_cli("build pma-host-sim (release)")?;
    let cli = root().join("target/release/pma-host-sim");
    if tracks.is_empty() {
        let listed = Command::new(&cli)
            .arg("tracks")
            .output()
            .map_err(|e| format!("dp-table: cannot run {}: {e}", cli.display()))?;
        if !listed.status.success() {
            return Err(format!(
                "dp-table: `pma-host-sim tracks` failed ({})",
                listed.status
            ));
        }
        tracks = String::from_utf8_lossy(&listed.stdout)
            .lines()
            .filter_map(|l| l.split_whitespace().next().map(String::from))
            .collect();
    }
    std::fs::create_dir_all(&out).map_err(|e| format!("dp-table: {}: {e}", out.display()))?;
    let mut table = String::from(
        "| line | start/stop | strategy | FC_Cor L | fuel L | SOC end | cs | gap FC_Cor | gap fuel |\n\
         | --- | --- | --- | ---: | ---: | ---: | :-: | ---: | ---: |\n",
    );
    for t in &tracks {
        for v in &variants {
            let json = out.join(format!("{t}-{v}.json"));
            run(
                &format!("compare --track {t} --start-stop {v}"),
                Command::new(&cli)
                    .args(["compare", "--track", t, "--start-stop", v, "--json"])
                    .arg(&json),
            )?;
            table.push_str(&rows(t, v, &json)?);
        }
    }
    let md = out.join("table.md");
    std::fs::write(&md, &table).map_err(|e| format!("dp-table: {}: {e}", md.display()))?;
    print!("{table}");
    eprintln!("wrote {} and one compare JSON per run", md.display());
    Ok(())
}

/// The table rows of one `compare` JSON.
fn rows(track: &str, variant: &str, json: &PathBuf) -> Result<String, String> {
    let text =
        std::fs::read_to_string(json).map_err(|e| format!("dp-table: {}: {e}", json.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("dp-table: {}: {e}", json.display()))?;
    let list = v["rows"]
        .as_array()
        .ok_or_else(|| format!("dp-table: {}: no `rows` array", json.display()))?;
    let mut s = String::new();
    for r in list {
        let num = |k: &str| {
            r[k].as_f64()
                .ok_or_else(|| format!("dp-table: {}: row without number `{k}`", json.display()))
        };
        let name = r["strategy"].as_str().unwrap_or("?");
        let cs = r["charge_sustaining"].as_bool().unwrap_or(false);
        s.push_str(&format!(
            "| {track} | {variant} | {name} ({}) | {:.3} | {:.3} | {:.4} | {} | {:+.2} % | {:+.2} % |\n",
            r["start_stop"].as_str().unwrap_or("?"),
            num("fc_cor_l")?,
            num("fuel_l")?,
            num("soc_end")?,
            if cs { "yes" } else { "**no**" },
            num("gap_to_dp_pct")?,
            num("fuel_gap_to_dp_pct")?,
        ));
    }
    Ok(s)
}
