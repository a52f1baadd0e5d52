//! `pma-host-sim fit-battery`: the internal-resistance tables of a vehicle's
//! battery fitted to a log ([`crate::identification`]).

use crate::cli::FitBatteryArgs;
use crate::identification::{self, report, FitOptions};
use crate::report::output::{is_stdout, write_output};
use anyhow::{Context, Result};

/// `pma-host-sim fit-battery --log FILE.csv [--battery N] [--vehicle V]
/// [--out FILE.toml] [--json FILE] [--plot FILE.svg]`.
///
/// # Errors
/// A bad log or vehicle, a failed fit, or outputs that cannot be written.
pub fn run(a: &FitBatteryArgs) -> Result<()> {
    let (log, prior) = identification::load_inputs(&a.log, a.battery, &a.vehicle)?;
    eprintln!(
        "fitting the R_i(SOC) tables of `{}` battery {} to {} rows of {}",
        a.vehicle,
        a.battery,
        log.len(),
        a.log.display()
    );
    let fit = identification::fit_battery(&log, &prior, &FitOptions::default())?;
    // A report on stdout keeps stdout machine-readable: the table goes to stderr.
    if is_stdout(a.out.as_deref()) || is_stdout(a.json.as_deref()) {
        eprint!("{}", report::table(&fit));
    } else {
        print!("{}", report::table(&fit));
    }
    if let Some(path) = &a.out {
        write_output(path, report::batteries_toml(&fit).trim_end())?;
        eprintln!("wrote the [[batteries]] section to {}", path.display());
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&fit).context("cannot encode JSON")?;
        write_output(path, &text)?;
    }
    if let Some(path) = &a.plot {
        identification::plot::fig6b(path, &fit)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
