//! The command-line interface of DESIGN §7 (binary `pma-host-sim`).
//!
//! ```text
//! pma-host-sim case-study [--track T] [--vehicle V] [--conventional-vehicle V] [--out DIR] [--json FILE]
//! pma-host-sim run --strategy S [--start-stop off|halt|always] [--track T]
//!                  [--vehicle V] [--config FILE] [--out DIR] [--json FILE]
//! pma-host-sim compare [--track T] [--vehicle V] [--out DIR] [--json FILE]
//! pma-host-sim pil [--track T] [--strategy pma|pma-route] [--json FILE]
//! pma-host-sim tracks [--export NAME] | vehicles [--export NAME] | params [--vehicle V]
//! pma-host-sim sweep GRID.toml [--json FILE] [--csv FILE] [--threads N]
//! pma-host-sim fit-battery --log FILE.csv [--battery N] [--vehicle V] [--out FILE.toml]
//!                          [--json FILE] [--plot FILE.svg]
//! ```
//! `--track`/`--vehicle` take an embedded name or a file path. Errors are one
//! line on stderr with a non-zero exit code (see `main.rs`).
//!
//! Only the clap types live here; each subcommand's work is in
//! [`crate::commands`].

use crate::fault_injection::{parse_spec, FaultSpec, FAULT_HELP};
use crate::pil::{LinkKind, PilOptions};
use crate::scenario::{self, ScenarioSpec};
use crate::strategy::{StartStop, StrategyName};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// Closed-loop simulation of the power management algorithm (PMA) on a hybrid DMU.
#[derive(Debug, Parser)]
#[command(name = "pma-host-sim", version, about, long_about = None)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The publication's case study: conventional, hybrid, start/stop at halt, start/stop also while cruising.
    CaseStudy(CaseStudyArgs),
    /// One closed-loop run of one strategy.
    Run(RunArgs),
    /// Every strategy on the same track and train (baselines: ecms, aecms, dp).
    Compare(CompareArgs),
    /// Processor-in-the-loop: the firmware in QEMU drives the plant.
    Pil(PilArgs),
    /// Lists the embedded tracks, or prints one as TOML.
    Tracks(ExportArgs),
    /// Lists the embedded vehicles (train configurations), or prints one as TOML.
    Vehicles(ExportArgs),
    /// Prints the controller parameters calibrated for a vehicle, as TOML (the `run --config` format).
    Params(ParamsArgs),
    /// One run per point of a Cartesian grid of parameters, over every core.
    #[command(after_help = crate::sweep::grid::GRID_FILE_HELP)]
    Sweep(SweepArgs),
    /// Fits a battery's charge and discharge R_i(SOC) tables to a log (publication §3.2.1).
    FitBattery(FitBatteryArgs),
}

/// Track and vehicle selection shared by the subcommands.
#[derive(Debug, Args, Clone)]
pub struct ScenarioArgs {
    /// Track: an embedded name (see `tracks`) or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_TRACK)]
    pub track: String,
    /// Vehicle: an embedded name (see `vehicles`) or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_VEHICLE)]
    pub vehicle: String,
    /// Controller period Ts, s. 10 ms is the reference. Measured against it
    /// (README "The study step", `cargo xtask dt-study`: the default journey,
    /// oldenburg-quakenbrueck, alsternordbahn): FC_Cor within 0.1 % up to
    /// 200 ms for pma, up to 100 ms for aecms, up to 20 ms for conventional,
    /// only at 10 ms for rule (−0.13 % at 20 ms, −0.26 % at 100 ms); pma's end
    /// SOC within 0.41 percentage points and its SOC at halts within 0.19;
    /// no speed-limit violation up to 200 ms. Longer periods are not measured.
    #[arg(long, default_value_t = scenario::DEFAULT_DT_S)]
    pub dt: f64,
    /// Initial SOC, fraction 0..=1 (default: the SOC target).
    #[arg(long)]
    pub soc0: Option<f64>,
}

impl ScenarioArgs {
    /// The scenario these arguments describe.
    pub fn spec(&self) -> ScenarioSpec {
        ScenarioSpec {
            track: self.track.clone(),
            vehicle: self.vehicle.clone(),
            dt_s: self.dt,
            soc0: self.soc0,
        }
    }
}

/// `case-study` arguments.
#[derive(Debug, Args)]
pub struct CaseStudyArgs {
    /// Track and (hybrid) vehicle.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Vehicle of the conventional reference run: an embedded name or a TOML file.
    #[arg(long, default_value = crate::case_study::DEFAULT_CONVENTIONAL_VEHICLE)]
    pub conventional_vehicle: String,
    /// Directory for time-series CSV and SVG plots (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Writes the case-study JSON (DESIGN §7) to this file (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// Start/stop variants on the command line.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum StartStopArg {
    /// Engine always running.
    Off,
    /// Engine off at halts.
    Halt,
    /// Engine off at halts and during pure-electric cruising.
    Always,
}

impl From<StartStopArg> for StartStop {
    fn from(a: StartStopArg) -> Self {
        match a {
            StartStopArg::Off => StartStop::Off,
            StartStopArg::Halt => StartStop::Halt,
            StartStopArg::Always => StartStop::Always,
        }
    }
}

/// Operation of the power units on the command line.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum TopologyArg {
    /// The units share every demand equally (the publication's case).
    Synchronous,
    /// Only as many engines as the power needs run coupled.
    Individual,
}

impl TopologyArg {
    /// The controller parameter's value (`topology` in the params TOML).
    pub fn as_str(self) -> &'static str {
        match self {
            TopologyArg::Synchronous => "synchronous",
            TopologyArg::Individual => "individual",
        }
    }
}

/// `run` arguments.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Strategy.
    #[arg(long, value_enum)]
    pub strategy: StrategyName,
    /// Start/stop variant of the PMA (default: the --config file's
    /// `start_stop`, else off; when given it overrides the file).
    #[arg(long, value_enum)]
    pub start_stop: Option<StartStopArg>,
    /// Track and vehicle.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Controller-parameter TOML (see `params`); fields it leaves out keep the
    /// values calibrated from the vehicle.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Directory for the time-series CSV and plots (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Sampling period of the time-series CSV, s (rounded to a multiple of
    /// the controller period; `--dt` itself logs every step).
    #[arg(long, default_value_t = crate::sim::DEFAULT_SAMPLE_PERIOD_S)]
    pub sample_period: f64,
    /// Writes the run summary JSON (DESIGN §7) to this file (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Writes every controller step's outputs to this file (strategy `pma`
    /// only; format: [`crate::report::trace`]).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Operation of the power units (strategies `pma`, `pma-route`, `ecms`,
    /// `aecms`, `dp`; default: the vehicle's).
    /// `individual` on a vehicle whose units each have an engine and an MG:
    /// only the engines the power needs run coupled, the others idle
    /// (start/stop off) or are stopped (halt, always).
    #[arg(long, value_enum)]
    pub topology: Option<TopologyArg>,
    /// Fault injection, repeatable (grammar: [`crate::fault_injection`]).
    #[arg(long = "fault", value_name = "SPEC", value_parser = parse_spec, help = FAULT_HELP)]
    pub faults: Vec<FaultSpec>,
}

/// `compare` arguments.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Track and vehicle.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Directory for CSV and plots.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Writes the comparison JSON to this file (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Start/stop variant of the strategies that have one (pma, ecms,
    /// aecms, dp); conventional and rule run without.
    #[arg(long, value_enum, default_value = "off")]
    pub start_stop: StartStopArg,
    /// Operation of the power units of pma, pma-route, ecms, aecms and dp
    /// (default: the vehicle's); `individual` as for `run`.
    #[arg(long, value_enum)]
    pub topology: Option<TopologyArg>,
    /// Half-width of the band around the start SOC in which the DP's end
    /// SOC is free, as a fraction (0.008 = 0.8 SOC points; 0 to 0.01): inside
    /// it the DP minimises FC_Cor itself (a surplus credited at λ), the
    /// lower bound of FC_Cor over charge-sustaining runs; 0 (default) holds
    /// the DP's end at the start SOC.
    #[arg(long, value_name = "FRACTION", default_value_t = 0.0, value_parser = parse_end_band)]
    pub dp_end_band: f64,
}

/// Largest `--dp-end-band`: the charge-sustaining band (1 SOC point).
pub const DP_END_BAND_MAX: f64 = 0.01;

/// `--dp-end-band`: a number in `0..=DP_END_BAND_MAX`.
fn parse_end_band(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(b) if (0.0..=DP_END_BAND_MAX).contains(&b) => Ok(b),
        Ok(b) => Err(format!(
            "{b} is outside 0..={DP_END_BAND_MAX} (a SOC fraction: 0.008 is 0.8 points; beyond 0.01 the DP could plan a run that is not charge-sustaining)"
        )),
        Err(e) => Err(format!("`{s}` is not a number: {e}")),
    }
}

/// `pil` arguments.
#[derive(Debug, Args)]
pub struct PilArgs {
    /// Track: an embedded name or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_TRACK)]
    pub track: String,
    /// Vehicle: an embedded name or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_VEHICLE)]
    pub vehicle: String,
    /// Writes the PiL JSON (DESIGN §7) to this file (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The host link: ethernet (the LAN9118 pipe) or uart (UART0, ≈ 50× slower).
    #[arg(long, value_enum, default_value = "ethernet")]
    pub link: LinkKind,
    /// Firmware ELF (default: $PMA_FIRMWARE_ELF, else the release ELF that
    /// `cargo xtask firmware` builds; `cargo xtask pil` builds it first).
    #[arg(long)]
    pub firmware: Option<PathBuf>,
    /// QEMU binary (default: $PMA_QEMU, else qemu-system-arm on PATH).
    #[arg(long)]
    pub qemu: Option<PathBuf>,
    /// The strategy of the journey: pma, or pma-route (the firmware in
    /// route mode, sent the route previews the host strategy sends).
    #[arg(long, value_enum, default_value = "pma")]
    pub strategy: crate::pil::PilStrategy,
    /// Also runs the adversarial input set (for the WCET).
    #[arg(long)]
    pub adversarial: bool,
    /// Also runs the adversarial input set in route mode with the
    /// adversarial route previews (for the WCET of pma-route).
    #[arg(long)]
    pub adversarial_route: bool,
    /// Skips the journey.
    #[arg(long)]
    pub no_journey: bool,
    /// Faults of the control unit (help text: `crate::pil::ECU_FAULT_HELP`).
    #[arg(long = "ecu-fault", value_name = "SPEC", help = crate::pil::ECU_FAULT_HELP,
          value_parser = crate::pil::parse_ecu_fault)]
    pub ecu_fault: Vec<crate::pil::EcuFaultSpec>,
}

impl PilArgs {
    /// The PiL run these arguments describe.
    pub fn options(&self) -> PilOptions {
        PilOptions {
            strategy: self.strategy,
            adversarial_route: self.adversarial_route,
            track: self.track.clone(),
            vehicle: self.vehicle.clone(),
            firmware: self.firmware.clone(),
            qemu: self.qemu.clone(),
            link: self.link,
            adversarial: self.adversarial,
            journey: !self.no_journey,
            ecu_faults: self.ecu_fault.clone(),
        }
    }
}

/// `tracks` / `vehicles` arguments.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Prints this embedded entry as TOML (to edit and pass back as a file).
    #[arg(long)]
    pub export: Option<String>,
}

/// `params` arguments.
#[derive(Debug, Args)]
pub struct ParamsArgs {
    /// Vehicle: an embedded name or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_VEHICLE)]
    pub vehicle: String,
    /// Start/stop variant written into the parameters.
    #[arg(long, value_enum, default_value = "off")]
    pub start_stop: StartStopArg,
}

/// `sweep` arguments.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The grid file (TOML, format below).
    pub grid: PathBuf,
    /// Writes the sweep JSON (base, grid, one flat record per point) to this file (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Writes one CSV row per point to this file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Worker threads (default: one per core).
    #[arg(long, default_value_t = 0, hide_default_value = true)]
    pub threads: usize,
}

/// `fit-battery` arguments.
#[derive(Debug, Args)]
pub struct FitBatteryArgs {
    /// The log: a CSV with `time_s` and `battery{N}_voltage_v`,
    /// `battery{N}_current_a` (+ discharging), `battery{N}_soc` (a `run --out`
    /// series or a bench log; other columns are ignored).
    #[arg(long)]
    pub log: PathBuf,
    /// Battery index N: of the log's columns and of the vehicle's batteries.
    #[arg(long, default_value_t = 0)]
    pub battery: usize,
    /// Vehicle whose battery (cells, capacity, OCV, SOC nodes, prior tables)
    /// the fit starts from: an embedded name or a TOML file.
    #[arg(long, default_value = scenario::DEFAULT_VEHICLE)]
    pub vehicle: String,
    /// Writes the fitted battery as a `[[batteries]]` TOML section (`-` for stdout).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Writes the fit (nodes, errors, fitted battery) as JSON (`-` for stdout).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Writes an SVG of logged vs fitted voltage and SOC over time.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pil(args: &[&str]) -> Result<PilArgs, clap::Error> {
        let mut v = vec!["pma-host-sim", "pil"];
        v.extend_from_slice(args);
        match Cli::try_parse_from(v)?.command {
            Command::Pil(a) => Ok(a),
            other => panic!("parsed as {other:?}"),
        }
    }

    #[test]
    fn dp_end_band_is_a_fraction_within_the_charge_sustaining_band() {
        let band = |v: &str| match Cli::try_parse_from([
            "pma-host-sim".to_string(),
            "compare".to_string(),
            format!("--dp-end-band={v}"),
        ]) {
            Ok(Cli {
                command: Command::Compare(a),
                ..
            }) => Ok(a.dp_end_band),
            Ok(other) => panic!("parsed as {other:?}"),
            Err(e) => Err(e.to_string()),
        };
        assert_eq!(band("0.008"), Ok(0.008));
        assert_eq!(band("0"), Ok(0.0));
        assert_eq!(band("0.01"), Ok(0.01));
        for bad in ["-0.001", "0.02", "0.8", "NaN", "inf", "abc"] {
            let e = band(bad).unwrap_err();
            assert!(
                e.contains("outside") || e.contains("not a number"),
                "{bad}: {e}"
            );
        }
        // without the flag the DP's end is held at the start SOC
        match Cli::try_parse_from(["pma-host-sim", "compare"])
            .unwrap()
            .command
        {
            Command::Compare(a) => assert_eq!(a.dp_end_band, 0.0),
            other => panic!("parsed as {other:?}"),
        }
    }

    #[test]
    fn pil_options_are_checked() {
        assert!(pil(&["--bogus"]).is_err());
        assert!(pil(&["--firmware"]).is_err());
        assert!(pil(&["--link", "serial"]).is_err());
        let o = pil(&["--adversarial", "--no-journey", "--link", "uart"])
            .unwrap()
            .options();
        assert!(o.adversarial && !o.journey && o.link == LinkKind::Uart);
        let o = pil(&[]).unwrap().options();
        assert_eq!(o, PilOptions::default());
        assert!(pil(&["--strategy", "ecms"]).is_err());
        let o = pil(&["--strategy", "pma-route", "--adversarial-route"])
            .unwrap()
            .options();
        assert!(o.strategy == crate::pil::PilStrategy::PmaRoute && o.adversarial_route);
    }
}
