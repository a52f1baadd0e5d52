//! `run --trace FILE`: every controller step's [`Outputs`], for step-by-step
//! comparisons (e.g. with the FMUs under another master).
//!
//! Format: a first line with the names of the output variables in
//! [`pma_core::fields::OUTPUTS`] order, comma-separated, ending in `\n`;
//! then one record per step of as many little-endian `f64` values (an `f32`
//! field converts exactly, flags are 0/1, enums and integers their numbers).
//! NumPy reads it with `np.frombuffer(data[len(header):], "<f8")`.

use anyhow::{Context, Result};
use pma_core::fields::{self, OUTPUTS};
use pma_core::signals::Outputs;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// The header line (without its `\n`).
pub fn header() -> String {
    fields::vars(&OUTPUTS)
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// Writes a trace, one [`TraceWriter::record`] per step.
#[derive(Debug)]
pub struct TraceWriter {
    path: PathBuf,
    out: BufWriter<File>,
    error: Option<std::io::Error>,
    steps: u64,
}

impl TraceWriter {
    /// Creates `path` and writes the header.
    ///
    /// # Errors
    /// The file cannot be created or written.
    pub fn create(path: &Path) -> Result<TraceWriter> {
        let file =
            File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = BufWriter::new(file);
        writeln!(out, "{}", header())
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(TraceWriter {
            path: path.to_path_buf(),
            out,
            error: None,
            steps: 0,
        })
    }

    /// Appends one step (the first write error is kept for [`TraceWriter::finish`]).
    pub fn record(&mut self, o: &Outputs) {
        if self.error.is_some() {
            return;
        }
        for v in fields::vars(&OUTPUTS) {
            if let Err(e) = self.out.write_all(&v.get(o).to_le_bytes()) {
                self.error = Some(e);
                return;
            }
        }
        self.steps += 1;
    }

    /// Flushes the file; returns the number of steps written.
    ///
    /// # Errors
    /// A write failed.
    pub fn finish(mut self) -> Result<u64> {
        if let Some(e) = self.error.take() {
            return Err(e).with_context(|| format!("cannot write {}", self.path.display()));
        }
        self.out
            .flush()
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.steps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_follow_the_header() {
        let path = std::env::temp_dir().join(format!("pma-trace-{}.bin", std::process::id()));
        let mut t = TraceWriter::create(&path).unwrap();
        let mut o = Outputs::default();
        o.units[1].mg_power_w = -1.5;
        o.mode = pma_core::signals::Mode::Charge;
        t.record(&o);
        t.record(&Outputs::default());
        assert_eq!(t.finish().unwrap(), 2);
        let bytes = std::fs::read(&path).unwrap();
        let h = header();
        assert!(h.starts_with("engine_power_w_0,") && h.contains(",mode,"));
        let names: Vec<&str> = h.split(',').collect();
        let body = &bytes[h.len() + 1..];
        assert_eq!(body.len(), 2 * names.len() * 8);
        let at = |step: usize, name: &str| {
            let k = step * names.len() + names.iter().position(|n| *n == name).unwrap();
            f64::from_le_bytes(body[8 * k..8 * k + 8].try_into().unwrap())
        };
        assert_eq!(at(0, "mg_power_w_1"), -1.5);
        assert_eq!(at(0, "mode"), 3.0);
        assert_eq!(at(1, "mode"), 5.0, "normal_halt, the default");
        std::fs::remove_file(&path).unwrap();
    }
}
