//! Reports of a battery fit: the summary and node table for the terminal
//! (Markdown, so it pastes into a README), and the `[[batteries]]` TOML
//! section of the vehicle format.

use super::{BatteryFit, NodeStatus};
use pma_plant::battery::BatteryConfig;
use serde::Serialize;
use std::fmt::Write as _;

/// The summary lines and the node table.
pub fn table(fit: &BatteryFit) -> String {
    let mut t = String::new();
    let pct = |x: f64| x * 100.0;
    let _ = writeln!(
        t,
        "{} (battery {}): {} rows over {:.0} s; SOC covered {:.2}–{:.2} % (logged), {:.2}–{:.2} % (model, eq. 16)",
        fit.log,
        fit.battery,
        fit.rows,
        fit.duration_s,
        pct(fit.soc_log_range.0),
        pct(fit.soc_log_range.1),
        pct(fit.soc_model_range.0),
        pct(fit.soc_model_range.1),
    );
    let _ = writeln!(
        t,
        "RMS voltage error: prior {:.3} V, fitted {:.3} V (largest |error| {:.3} V); model SOC − logged SOC: RMS {:.4} %, largest {:.4} %",
        fit.rms_voltage_prior_v,
        fit.rms_voltage_fit_v,
        fit.max_abs_voltage_error_v,
        pct(fit.rms_soc_deviation),
        pct(fit.max_soc_deviation),
    );
    let _ = writeln!(
        t,
        "Gauss–Seidel sweeps: {} ({}; largest change in the last sweep {:.1e})",
        fit.sweeps.sweeps,
        if fit.sweeps.settled {
            "settled"
        } else {
            "NOT settled: raise the sweep limit or check the log"
        },
        fit.sweeps.last_change,
    );
    let _ = writeln!(t);
    let _ = writeln!(
        t,
        "| table | SOC % | prior mΩ | fitted mΩ | change % | rows | weight | RMS residual V | mean residual V | status |"
    );
    let _ = writeln!(t, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|");
    for n in &fit.nodes {
        let visited = n.status != NodeStatus::NotVisited;
        let dash = |s: String| if visited { s } else { "–".to_string() };
        let _ = writeln!(
            t,
            "| {} | {:.0} | {:.3} | {:.3} | {} | {} | {} | {} | {} | {} |",
            n.direction.name(),
            n.soc * 100.0,
            n.prior_ohm * 1e3,
            n.fitted_ohm * 1e3,
            dash(format!(
                "{:+.2}",
                (n.fitted_ohm / n.prior_ohm - 1.0) * 100.0
            )),
            n.rows,
            dash(format!("{:.0}", n.weight)),
            dash(format!("{:.3}", n.rms_residual_v)),
            dash(format!("{:+.3}", n.mean_residual_v)),
            n.status.name(),
        );
    }
    t
}

#[derive(Serialize)]
struct Section<'a> {
    batteries: [&'a BatteryConfig; 1],
}

/// The fitted battery as a `[[batteries]]` TOML section (the vehicle format's,
/// `pma_plant::TrainConfig`), with the fit's provenance as comments.
pub fn batteries_toml(fit: &BatteryFit) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Battery fitted by `pma-host-sim fit-battery` to {} (battery {}): RMS voltage error {:.3} V (prior {:.3} V), SOC covered {:.2}–{:.2} %.",
        fit.log,
        fit.battery,
        fit.rms_voltage_fit_v,
        fit.rms_voltage_prior_v,
        fit.soc_log_range.0 * 100.0,
        fit.soc_log_range.1 * 100.0,
    );
    let kept: Vec<String> = fit
        .nodes
        .iter()
        .filter(|n| n.status == NodeStatus::NotVisited)
        .map(|n| format!("{} {:.0} %", n.direction.name(), n.soc * 100.0))
        .collect();
    if !kept.is_empty() {
        let _ = writeln!(
            t,
            "# Not visited by the log, prior kept: {}.",
            kept.join(", ")
        );
    }
    let bounds: Vec<String> = fit
        .nodes
        .iter()
        .filter(|n| n.status == NodeStatus::AtBound)
        .map(|n| format!("{} {:.0} %", n.direction.name(), n.soc * 100.0))
        .collect();
    if !bounds.is_empty() {
        let _ = writeln!(
            t,
            "# At the edge of the accepted range: {}.",
            bounds.join(", ")
        );
    }
    let body = toml::to_string(&Section {
        batteries: [&fit.battery_config],
    })
    .unwrap_or_else(|e| format!("# cannot serialise: {e}\n"));
    t.push_str(&body);
    t
}
