//! `cargo xtask dp-table`: `pma-host-sim compare` on every embedded line
//! with start/stop off, at halt and always, gathered into one Markdown table
//! (every line × strategy: FC_Cor, fuel, end SOC, gap to DP in FC_Cor and in
//! fuel, charge-sustaining mark), the README's table of the baselines.
//!
//! Options: `--track NAME` (repeatable; default every line `pma-host-sim
//! tracks` lists), `--start-stop off|halt|always` (repeatable; default all
//! three), `--out DIR` (default `target/dp-table`: one `compare` JSON per run
//! and `table.md`), `--tabulate` (no runs: the table from the JSONs already
//! in `--out`). After the table, the findings: every charge-sustaining
//! strategy below the DP in FC_Cor or fuel, and every cell where pma-route is
//! more than 1 % above the DP or not charge-sustaining.

use crate::util::{build_cli, root, run};
use std::path::PathBuf;
use std::process::Command;

/// Runs the task with its command-line arguments.
pub fn run_dp_table(args: &[String]) -> Result<(), String> {
    let mut tracks: Vec<String> = Vec::new();
    let mut variants: Vec<String> = Vec::new();
    let mut out = root().join("target/dp-table");
    let mut tabulate = false;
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
            "--tabulate" => tabulate = true,
            other => return Err(format!("dp-table: unknown argument `{other}`")),
        }
    }
    if variants.is_empty() {
        variants = vec!["off".into(), "halt".into(), "always".into()];
    }
    if !tabulate {
        build_cli("build pma-host-sim (release)")?;
    }
    let cli = root().join("target/release/pma-host-sim");
    if tracks.is_empty() && tabulate {
        // the lines of the JSONs in `out`, `{track}-{variant}.json`
        let dir = std::fs::read_dir(&out)
            .map_err(|e| format!("dp-table --tabulate: {}: {e}", out.display()))?;
        for entry in dir.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let track = variants
                .iter()
                .find_map(|v| name.strip_suffix(&format!("-{v}.json")));
            if let Some(t) = track {
                if !tracks.iter().any(|x| x == t) {
                    tracks.push(t.to_string());
                }
            }
        }
        tracks.sort();
        if tracks.is_empty() {
            return Err(format!(
                "dp-table --tabulate: no compare JSON in {}",
                out.display()
            ));
        }
    } else if tracks.is_empty() {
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
    let mut findings = String::new();
    for t in &tracks {
        for v in &variants {
            let json = out.join(format!("{t}-{v}.json"));
            if tabulate {
                if !json.is_file() {
                    return Err(format!(
                        "dp-table --tabulate: {} is missing (run `cargo xtask dp-table --track {t} --start-stop {v}` first)",
                        json.display()
                    ));
                }
            } else {
                run(
                    &format!("compare --track {t} --start-stop {v}"),
                    Command::new(&cli)
                        .args(["compare", "--track", t, "--start-stop", v, "--json"])
                        .arg(&json),
                )?;
            }
            let cell = rows(&json)?;
            for r in &cell {
                table.push_str(&r.markdown(t, v));
            }
            findings.push_str(&check_cell(t, v, &cell));
        }
    }
    if findings.is_empty() {
        findings.push_str("- every cell: the DP has the lowest FC_Cor and fuel of the charge-sustaining strategies\n");
    }
    table.push_str("\nFindings (charge-sustaining = |SOC_end − SOC_start| ≤ 1 point):\n\n");
    table.push_str(&findings);
    let md = out.join("table.md");
    std::fs::write(&md, &table).map_err(|e| format!("dp-table: {}: {e}", md.display()))?;
    print!("{table}");
    if tabulate {
        eprintln!("wrote {}", md.display());
    } else {
        eprintln!("wrote {} and one compare JSON per run", md.display());
    }
    Ok(())
}

/// One strategy's row of a `compare` JSON.
struct Row {
    strategy: String,
    start_stop: String,
    fc_cor_l: f64,
    fuel_l: f64,
    soc_end: f64,
    charge_sustaining: bool,
    gap_fc_cor_pct: f64,
    gap_fuel_pct: f64,
}

impl Row {
    fn markdown(&self, track: &str, variant: &str) -> String {
        format!(
            "| {track} | {variant} | {} ({}) | {:.3} | {:.3} | {:.4} | {} | {:+.2} % | {:+.2} % |\n",
            self.strategy,
            self.start_stop,
            self.fc_cor_l,
            self.fuel_l,
            self.soc_end,
            if self.charge_sustaining { "yes" } else { "**no**" },
            self.gap_fc_cor_pct,
            self.gap_fuel_pct,
        )
    }
}

/// What a cell shows against the two claims: every charge-sustaining
/// strategy below the DP (in FC_Cor or in fuel, with both end SOCs, since a
/// fuel figure below the DP's at a lower end SOC is not a saving), and
/// pma-route outside 1 % of the DP in FC_Cor or fuel, or not
/// charge-sustaining. One Markdown list item per finding, empty when none.
fn check_cell(track: &str, variant: &str, cell: &[Row]) -> String {
    let mut s = String::new();
    let Some(dp) = cell.iter().find(|r| r.strategy == "dp") else {
        return format!("- {track} {variant}: no dp row\n");
    };
    for r in cell
        .iter()
        .filter(|r| r.strategy != "dp" && r.charge_sustaining)
    {
        for (what, x, y) in [
            ("FC_Cor", r.fc_cor_l, dp.fc_cor_l),
            ("fuel", r.fuel_l, dp.fuel_l),
        ] {
            if x < y {
                s.push_str(&format!(
                    "- {track} {variant}: {} below dp in {what} ({x:.3} < {y:.3} L; end SOC {:.4}, dp {:.4})\n",
                    r.strategy, r.soc_end, dp.soc_end
                ));
            }
        }
    }
    if let Some(r) = cell.iter().find(|r| r.strategy == "pma-route") {
        if !r.charge_sustaining || r.gap_fc_cor_pct > 1.0 || r.gap_fuel_pct > 1.0 {
            s.push_str(&format!(
                "- {track} {variant}: pma-route {:+.2} % FC_Cor, {:+.2} % fuel to dp, end SOC {:.4}{}\n",
                r.gap_fc_cor_pct,
                r.gap_fuel_pct,
                r.soc_end,
                if r.charge_sustaining { "" } else { " (not charge-sustaining)" }
            ));
        }
    }
    s
}

/// The rows of one `compare` JSON.
fn rows(json: &PathBuf) -> Result<Vec<Row>, String> {
    let text =
        std::fs::read_to_string(json).map_err(|e| format!("dp-table: {}: {e}", json.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("dp-table: {}: {e}", json.display()))?;
    let list = v["rows"]
        .as_array()
        .ok_or_else(|| format!("dp-table: {}: no `rows` array", json.display()))?;
    list.iter()
        .map(|r| {
            let num = |k: &str| {
                r[k].as_f64().ok_or_else(|| {
                    format!("dp-table: {}: row without number `{k}`", json.display())
                })
            };
            let text = |k: &str| {
                r[k].as_str().map(String::from).ok_or_else(|| {
                    format!("dp-table: {}: row without string `{k}`", json.display())
                })
            };
            Ok(Row {
                strategy: text("strategy")?,
                start_stop: text("start_stop")?,
                fc_cor_l: num("fc_cor_l")?,
                fuel_l: num("fuel_l")?,
                soc_end: num("soc_end")?,
                charge_sustaining: r["charge_sustaining"].as_bool().ok_or_else(|| {
                    format!(
                        "dp-table: {}: row without bool `charge_sustaining`",
                        json.display()
                    )
                })?,
                gap_fc_cor_pct: num("gap_to_dp_pct")?,
                gap_fuel_pct: num("fuel_gap_to_dp_pct")?,
            })
        })
        .collect()
}
