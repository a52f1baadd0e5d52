//! `pma-host-sim sweep GRID.toml`: the points of a grid file over every core.

use crate::cli::SweepArgs;
use crate::report::output::{is_stdout, write_output};
use crate::sweep::{self, report};
use anyhow::Result;
use std::time::Instant;

/// `pma-host-sim sweep`.
///
/// # Errors
/// A bad grid file or base, or outputs that cannot be written (failing
/// points are rows with their error, not a failure of the sweep).
pub fn run(a: &SweepArgs) -> Result<()> {
    let (base, grid) = sweep::grid::load_file(&a.grid)?;
    let t0 = Instant::now();
    let rows = sweep::run(&base, &grid, a.threads, true)?;
    let wall = t0.elapsed().as_secs_f64();
    let failed = rows.iter().filter(|r| r.error.is_some()).count();
    let mut text = report::table(&grid, &rows);
    text.push_str(&format!(
        "{} points ({failed} failed) in {wall:.2} s on {} threads\n",
        rows.len(),
        if a.threads == 0 {
            rayon::current_num_threads()
        } else {
            a.threads
        }
    ));
    if is_stdout(a.json.as_deref()) {
        eprint!("{text}");
    } else {
        print!("{text}");
    }
    if let Some(path) = &a.csv {
        report::write_csv(path, &rows)?;
    }
    if let Some(path) = &a.json {
        write_output(path, &report::to_json(&base, &grid, &rows)?)?;
    }
    Ok(())
}
