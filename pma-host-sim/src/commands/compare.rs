//! `pma-host-sim compare`: every strategy on one track and train, the
//! table, SOC over distance, each run's CSV, the JSON.

use crate::baselines::compare::plot_soc_over_distance;
use crate::baselines::run::DpSettings;
use crate::cli::{CompareArgs, TopologyArg};
use crate::comparison::compare_in;
use crate::report::output::{is_stdout, write_output};
use crate::report::series::write_csv;
use crate::sim::Scenario;
use anyhow::{Context, Result};
use pma_core::params::Topology;

/// `pma-host-sim compare`.
///
/// # Errors
/// Bad scenario, failing runs, unwritable outputs.
pub fn run(a: &CompareArgs) -> Result<()> {
    let sc = Scenario::load(&a.scenario.spec())?;
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let topology = a.topology.map(|t| match t {
        TopologyArg::Synchronous => Topology::Synchronous,
        TopologyArg::Individual => Topology::Individual,
    });
    let settings = DpSettings {
        end_band_soc: a.dp_end_band,
        ..DpSettings::default()
    };
    let (cmp, series) = compare_in(&sc, &settings, a.start_stop.into(), topology, terminal)?;
    if is_stdout(a.json.as_deref()) {
        eprint!("{}", cmp.table());
    } else {
        print!("{}", cmp.table());
    }
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("soc_over_distance.svg");
        plot_soc_over_distance(&path, &series)?;
        for (name, s) in &series {
            write_csv(&dir.join(format!("compare-{name}.csv")), s)?;
        }
        let table = dir.join("compare.csv");
        std::fs::write(&table, cmp.csv())
            .with_context(|| format!("cannot write {}", table.display()))?;
        eprintln!(
            "wrote soc_over_distance.svg, compare.csv and compare-*.csv to {}",
            dir.display()
        );
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&cmp).context("cannot encode JSON")?;
        write_output(path, &text)?;
    }
    Ok(())
}
