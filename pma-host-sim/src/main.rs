//! `pma-host-sim` command-line interface (DESIGN §7).
//!
//! Errors end the program with one line on stderr (`error: …`, the causes
//! joined with `: `) and exit code 1; usage errors exit with clap's code 2.

use clap::Parser;
use pma_host_sim::cli::{Cli, Command};
use pma_host_sim::commands;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // Help and version go to stdout with exit 0; usage errors are
            // reduced to their first line so that the error stays one line.
            if !e.use_stderr() {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .map(str::trim)
                .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
                .filter(|l| !l.is_empty())
                .collect();
            let first = first.join(" ");
            let first = first.strip_prefix("error: ").unwrap_or(&first);
            eprintln!("error: {first} (see --help)");
            return ExitCode::from(2);
        }
    };
    let result = match &cli.command {
        Command::CaseStudy(a) => commands::case_study::run(a),
        Command::Run(a) => commands::run::run(a),
        Command::Compare(a) => commands::compare::run(a),
        Command::Pil(a) => commands::pil::run(a),
        Command::Tracks(a) => commands::tracks::run(a),
        Command::Vehicles(a) => commands::vehicles::run(a),
        Command::Params(a) => commands::params::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::FitBattery(a) => commands::fit_battery::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
    }
}
