//! `cargo xtask bench [--no-run] [--no-dp]`: runs the criterion benches of
//! `pma-host-sim` (`realtime`: the core step, the plant step, the whole
//! journey of each causal strategy) and the DP's scaling table (`dp` with
//! `PMA_DP_SCALING=1`: the backward pass over the whole journey for 251/501/
//! 1001 SOC points and the journey ×1/×2/×4, a few minutes of CPU; `--no-dp`
//! skips it), unless `--no-run`; then reads criterion's estimates
//! (`<target>/criterion/<group>/<bench>/new/estimates.json`) and prints each
//! figure against its real-time budget (DESIGN §9), and the DP table
//! (`<target>/criterion/dp-scaling.md`). It is not part of the test suite:
//! wall-clock figures are measured here, never asserted in a test.
//!
//! The benches write their budgets beside criterion's output in
//! `<target>/criterion/pma-budgets.tsv`, one `id<TAB>budget_ns<TAB>what` per
//! line, because only the bench knows, e.g., the simulated duration of the
//! journey it ran (the budget of a journey is its duration / 10,000). A
//! fourth column `per` divides the estimate (a figure per step of a journey:
//! the journey's mean / its steps); such an id names its estimate before a
//! `#` (`journey/pma_staudenbahn#step`).

use crate::util::{cargo, root, run};
use std::path::{Path, PathBuf};

/// The criterion output directory, found as criterion finds it.
fn criterion_dir() -> PathBuf {
    if let Some(home) = std::env::var_os("CRITERION_HOME") {
        return PathBuf::from(home);
    }
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"));
    target.join("criterion")
}

/// The mean point estimate, ns, of a criterion `estimates.json`.
fn mean_ns(path: &Path) -> Result<f64, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    doc["mean"]["point_estimate"]
        .as_f64()
        .ok_or_else(|| format!("{}: no number mean.point_estimate", path.display()))
}

fn human_ns(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.3} s", ns / 1e9)
    } else if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.3} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

/// Runs the benches (unless `--no-run`) and prints the table. Fails when a
/// budget file or an estimate is missing, or when a figure exceeds its budget.
pub fn run_bench(args: &[String]) -> Result<(), String> {
    let no_run = args.iter().any(|a| a == "--no-run");
    let no_dp = args.iter().any(|a| a == "--no-dp");
    if let Some(bad) = args.iter().find(|a| *a != "--no-run" && *a != "--no-dp") {
        return Err(format!(
            "bench: unknown option `{bad}` (known: --no-run, --no-dp)"
        ));
    }
    if !no_run {
        run(
            "criterion benches of pma-host-sim",
            cargo().args(["bench", "-p", "pma-host-sim", "--bench", "realtime"]),
        )?;
        if !no_dp {
            run(
                "the DP's scaling table (backward pass, SOC grid × journey length)",
                cargo()
                    .args(["bench", "-p", "pma-host-sim", "--bench", "dp"])
                    .env("PMA_DP_SCALING", "1"),
            )?;
        }
    }
    let dir = criterion_dir();
    let budgets = dir.join("pma-budgets.tsv");
    let text = std::fs::read_to_string(&budgets).map_err(|e| {
        format!(
            "cannot read {} ({e}); run `cargo xtask bench` without --no-run first",
            budgets.display()
        )
    })?;
    println!("\n| benchmark | mean | budget | margin | budget rule |");
    println!("| --- | ---: | ---: | ---: | --- |");
    let mut over = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let mut f = line.split('\t');
        let (Some(id), Some(budget), Some(what)) = (f.next(), f.next(), f.next()) else {
            return Err(format!("{}: bad line `{line}`", budgets.display()));
        };
        let budget_ns: f64 = budget
            .parse()
            .map_err(|e| format!("{}: bad budget `{budget}`: {e}", budgets.display()))?;
        let per: f64 = match f.next() {
            None => 1.0,
            Some(p) => match p.parse::<f64>() {
                Ok(v) if v > 0.0 => v,
                _ => {
                    return Err(format!(
                        "{}: bad divisor `{p}` (a positive number)",
                        budgets.display()
                    ))
                }
            },
        };
        let estimate_id = id.split('#').next().unwrap_or(id);
        let est = dir.join(estimate_id).join("new").join("estimates.json");
        let mean = mean_ns(&est)? / per;
        let margin = budget_ns / mean;
        println!(
            "| {id} | {} | {} | {:.1}× | {what} |",
            human_ns(mean),
            human_ns(budget_ns),
            margin
        );
        if mean > budget_ns {
            over.push(id.to_string());
        }
    }
    let dp_table = dir.join("dp-scaling.md");
    match std::fs::read_to_string(&dp_table) {
        Ok(t) => println!(
            "\nDP backward pass (1 thread, whole journey; {}):\n\n{t}",
            dp_table.display()
        ),
        Err(_) if no_dp => {}
        Err(e) => return Err(format!("cannot read {} ({e})", dp_table.display())),
    }
    if over.is_empty() {
        println!("\nevery figure is inside its budget (margin = budget / mean)");
        Ok(())
    } else {
        Err(format!("over budget: {}", over.join(", ")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_mean_point_estimate() {
        let dir = std::env::temp_dir().join(format!("xtask-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("estimates.json");
        std::fs::write(
            &p,
            r#"{"mean":{"confidence_interval":{"confidence_level":0.95,"lower_bound":1.0,"upper_bound":3.0},"point_estimate":2.5e3,"standard_error":0.1},"median":{"point_estimate":9.0}}"#,
        )
        .unwrap();
        assert_eq!(mean_ns(&p).unwrap(), 2500.0);
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(human_ns(2500.0), "2.500 µs");
    }
}
