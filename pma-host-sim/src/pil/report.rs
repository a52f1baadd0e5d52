//! A whole PiL run and its report: the journey (and the adversarial set)
//! with the firmware as the controller, the step counter's calibration, the
//! link's counters, the JSON document and the result table.

use super::adversarial::{run_adversarial, run_adversarial_route};
use super::controller::{EcuFigures, PilController, PilFigures};
use super::ecu_fault::EcuFaultSpec;
use super::link::LinkKind;
use super::qemu::{firmware_elf, qemu_available, qemu_binary};
use super::target::Target;
use anyhow::{bail, Context, Result};
use pma_core::wire::{FirmwareStats, LinkCounters};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// The calibration check of the step counter: a loop of exactly
/// `2 · iterations` instructions measured on the target.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Calibration {
    /// Loop iterations.
    pub iterations: u32,
    /// Instructions the loop executes (`subs` + `bne` per iteration).
    pub loop_instructions: u64,
    /// What the firmware measured.
    pub measured: u32,
    /// Resolution of the measurement (instructions per counter tick).
    pub resolution: u32,
}

/// Runs the calibration loop with `iterations`.
///
/// # Errors
/// Link failures.
pub fn calibrate(target: &mut Target, iterations: u32) -> Result<Calibration> {
    let measured = target.calibrate(iterations)?;
    Ok(Calibration {
        iterations,
        loop_instructions: 2 * u64::from(iterations),
        measured,
        resolution: target.resolution(),
    })
}

/// The `pil --json` document (DESIGN §7: at least `steps`, `mismatches`,
/// `max_abs_diff`, `link_errors`, `wcet_instructions_max`,
/// `wcet_instructions_mean`; the journey's figures at the top level).
#[derive(Clone, Debug, Serialize)]
pub struct PilReport {
    /// Track of the journey.
    pub track: String,
    /// Vehicle.
    pub vehicle: String,
    /// Firmware ELF.
    pub firmware: String,
    /// Candidate splits `K` of the firmware.
    pub candidates: u16,
    /// The strategy of the journey (`pma` or `pma-route`).
    pub strategy: PilStrategy,
    /// Journey steps (0 with `--no-journey`).
    pub steps: u64,
    /// Journey steps whose outputs differed from the host core's (which goes
    /// through the same ECU faults, reset and restore).
    pub mismatches: u64,
    /// The `--ecu-fault` specifications.
    pub ecu_faults: Vec<String>,
    /// The journey reached its last stop.
    pub completed: bool,
    /// Steps with a demand outside the limits the plant reported.
    pub constraint_violations: u64,
    /// Steps in which the plant ran on the held safe outputs.
    pub safe_state_steps: u64,
    /// Resets of the control unit.
    pub resets: u64,
    /// Per reset: the learnt state was restored from the retained RAM.
    pub restored_state: Vec<bool>,
    /// Frames corrupted (`corrupt:P`), both directions.
    pub frames_corrupted: u64,
    /// Fuel of the journey, L.
    pub fuel_l: f64,
    /// Corrected fuel FC_Cor of the journey (eqs. 17–19), L.
    pub fc_cor_l: f64,
    /// SOC at the end of the journey, fraction.
    pub soc_end: f64,
    /// The ECU faults in detail.
    pub ecu: EcuFigures,
    /// Largest float difference over the journey.
    pub max_abs_diff: f64,
    /// Rejected frames on either side of the link (firmware and host receivers).
    pub link_errors: u64,
    /// The rejected frames per reason, on each side.
    pub link_error_counters: LinkErrorCounters,
    /// The pipe of the host link.
    pub link: LinkKind,
    /// Bytes sent to the firmware (frames and delimiters).
    pub bytes_to_firmware: u64,
    /// Bytes received from the firmware (frames and delimiters).
    pub bytes_from_firmware: u64,
    /// Link timeouts the firmware reported (host too slow; outputs went safe
    /// for that silence, the controllers' states were not touched).
    pub link_timeouts: u64,
    /// Largest step instruction count over the journey.
    pub wcet_instructions_max: u32,
    /// Mean step instruction count over the journey.
    pub wcet_instructions_mean: f64,
    /// Resolution of the instruction counts (instructions per SysTick tick).
    pub wcet_resolution_instructions: u32,
    /// The journey's figures in detail.
    pub journey: PilFigures,
    /// The adversarial set's figures (with `--adversarial`).
    pub adversarial: Option<PilFigures>,
    /// The adversarial set in route mode with the adversarial previews
    /// loaded (with `--adversarial-route`), `update_route` counts included.
    pub adversarial_route: Option<PilFigures>,
    /// The step counter's calibration.
    pub calibration: Calibration,
    /// Firmware statistics at the end (stack high-water mark, counters).
    pub firmware_stats: FirmwareStats,
    /// Distance of the journey, m.
    pub distance_m: f64,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Wall-clock duration of the whole PiL run, s (information, never asserted).
    pub wall_s: f64,
    /// Wall-clock time of the journey per step, µs (information).
    pub journey_wall_per_step_us: f64,
}

/// Rejected frames per reason: the firmware's receiver (frames from the
/// host) and the host's receiver (frames from the firmware).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct LinkErrorCounters {
    /// The firmware's receiver, at the end of the run.
    pub firmware: LinkCounters,
    /// The host's receiver.
    pub host: LinkCounters,
}

/// The strategy of the PiL journey.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum PilStrategy {
    /// The publication's PMA.
    #[default]
    Pma,
    /// `pma-route`: the firmware in route mode (departures as
    /// [`crate::strategies::pma_route::config_from_env`]), a route preview
    /// from the track sent over the link once a second, as the host
    /// strategy sends its core.
    PmaRoute,
}

impl PilStrategy {
    /// The strategy's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PilStrategy::Pma => "pma",
            PilStrategy::PmaRoute => "pma-route",
        }
    }
}

/// What a PiL run does and with what.
#[derive(Clone, Debug, PartialEq)]
pub struct PilOptions {
    /// The strategy of the journey.
    pub strategy: PilStrategy,
    /// Also runs the adversarial set in route mode with the adversarial
    /// route previews.
    pub adversarial_route: bool,
    /// Track: an embedded name or a TOML file.
    pub track: String,
    /// Vehicle: an embedded name or a TOML file.
    pub vehicle: String,
    /// Firmware ELF (default: [`firmware_elf`]).
    pub firmware: Option<PathBuf>,
    /// QEMU binary (default: [`qemu_binary`]).
    pub qemu: Option<PathBuf>,
    /// The pipe of the host link.
    pub link: LinkKind,
    /// Also runs the adversarial input set.
    pub adversarial: bool,
    /// Runs the journey (`false`: only the adversarial set, if asked for).
    pub journey: bool,
    /// Faults of the control unit during the journey.
    pub ecu_faults: Vec<EcuFaultSpec>,
}

impl Default for PilOptions {
    fn default() -> Self {
        PilOptions {
            strategy: PilStrategy::Pma,
            adversarial_route: false,
            track: crate::scenario::DEFAULT_TRACK.to_string(),
            vehicle: crate::scenario::DEFAULT_VEHICLE.to_string(),
            firmware: None,
            qemu: None,
            link: LinkKind::Ethernet,
            adversarial: false,
            journey: true,
            ecu_faults: Vec::new(),
        }
    }
}

/// Runs the PiL journey (and the adversarial set) and returns the report.
///
/// # Errors
/// Missing QEMU or firmware, link failures, a scenario that does not load.
pub fn run_pil(o: &PilOptions) -> Result<PilReport> {
    let t0 = Instant::now();
    let elf = firmware_elf(o.firmware.as_deref());
    let qemu = qemu_binary(o.qemu.as_deref());
    if !qemu_available(&qemu) {
        bail!(
            "{} not found: install QEMU (`cargo xtask setup`) or pass --qemu",
            qemu.display()
        );
    }
    let spec = crate::scenario::ScenarioSpec {
        track: o.track.clone(),
        vehicle: o.vehicle.clone(),
        dt_s: crate::scenario::DEFAULT_DT_S,
        soc0: None,
    };
    let sc = crate::sim::Scenario::load(&spec)?;
    let params = sc.calibration.params;
    let log = std::env::temp_dir().join(format!("pma-pil-{}.defmt", std::process::id()));
    let mut target = Target::start_on(&qemu, &elf, &log, o.link)?;
    let candidates = target.hello.candidates;
    let calibration = calibrate(&mut target, 100_000)?;
    let mut ctl = PilController::new(target, params)?;
    let (mut distance_m, mut duration_s, mut journey_wall_s) = (0.0, 0.0, 0.0);
    let mut summary = None;
    ctl.set_ecu_faults(&o.ecu_faults, elf.clone());
    if o.journey {
        let bar = crate::sim::progress_bar(
            crate::plant_glue::scheduled_duration_s(&sc.timetable),
            &format!("pil ({})", o.link.name()),
        );
        let tj = Instant::now();
        let out = match o.strategy {
            PilStrategy::Pma => {
                let mut strategy = crate::strategies::pma::PmaStrategy::new(&mut ctl, &params);
                crate::sim::run(&sc, &mut strategy, Some(&bar))?
            }
            PilStrategy::PmaRoute => {
                let config = crate::strategies::pma_route::config_from_env()?;
                let mut strategy = crate::strategies::pma_route::PmaRoute::with_controller(
                    &mut ctl,
                    &params,
                    config,
                    sc.track.clone(),
                );
                crate::sim::run(&sc, &mut strategy, Some(&bar))?
            }
        };
        journey_wall_s = tj.elapsed().as_secs_f64();
        distance_m = out.summary.distance_m;
        duration_s = out.summary.duration_s;
        summary = Some(out.summary);
    }
    if let Some(e) = ctl.take_error() {
        return Err(e.context("PiL journey: the link failed"));
    }
    ctl.clear_ecu_faults()
        .context("PiL journey: ending the ECU faults")?;
    let ecu = std::mem::take(&mut ctl.ecu);
    let frames_corrupted = ctl.target_mut().frames_corrupted;
    // `sim::run` fails when the driver does not reach the last stop.
    let completed = summary.is_some();
    let (constraint_violations, fuel_l, fc_cor_l, soc_end) = summary
        .map(|s| (s.constraint_violations, s.fuel_l, s.fc_cor_l, s.soc_end))
        .unwrap_or((0, 0.0, 0.0, 0.0));
    let journey = ctl.reset_figures();
    let journey_wall_per_step_us = if journey.steps > 0 {
        journey_wall_s * 1e6 / journey.steps as f64
    } else {
        0.0
    };
    let adversarial = if o.adversarial {
        Some(run_adversarial(&mut ctl).context("PiL adversarial set")?)
    } else {
        None
    };
    let adversarial_route = if o.adversarial_route {
        Some(run_adversarial_route(&mut ctl).context("PiL adversarial set in route mode")?)
    } else {
        None
    };
    let (mut target, _) = ctl.into_parts();
    let firmware_stats = target.stats()?;
    let link_timeouts = target.timeouts;
    let c = firmware_stats.counters;
    let link_errors =
        u64::from(c.cobs + c.truncated + c.crc + c.decode + c.oversized + c.out_of_sequence)
            + u64::from(target.host_counters.rejected());
    let resolution = target.resolution();
    let link_error_counters = LinkErrorCounters {
        firmware: c,
        host: target.host_counters,
    };
    let (bytes_to_firmware, bytes_from_firmware) = (target.bytes_sent, target.bytes_received);
    target.shutdown()?;
    Ok(PilReport {
        track: sc.track_name.clone(),
        vehicle: sc.vehicle_name.clone(),
        firmware: elf.display().to_string(),
        candidates,
        strategy: o.strategy,
        steps: journey.steps,
        mismatches: journey.mismatches,
        ecu_faults: o.ecu_faults.iter().map(|f| f.text.clone()).collect(),
        completed,
        constraint_violations,
        safe_state_steps: ecu.safe_state_steps,
        resets: ecu.resets,
        restored_state: ecu.restored_state.clone(),
        frames_corrupted,
        fuel_l,
        fc_cor_l,
        soc_end,
        ecu,
        max_abs_diff: journey.max_abs_diff,
        link_errors,
        link_error_counters,
        link: o.link,
        bytes_to_firmware,
        bytes_from_firmware,
        link_timeouts,
        wcet_instructions_max: journey.wcet_instructions_max,
        wcet_instructions_mean: journey.wcet_instructions_mean,
        wcet_resolution_instructions: resolution,
        journey,
        adversarial,
        adversarial_route,
        calibration,
        firmware_stats,
        distance_m,
        duration_s,
        wall_s: t0.elapsed().as_secs_f64(),
        journey_wall_per_step_us,
    })
}

/// The result table that `pma-host-sim pil` prints.
pub fn result_table(r: &PilReport) -> String {
    use std::fmt::Write as _;
    let counters = |c: &LinkCounters| {
        format!(
            "cobs {} · truncated {} · crc {} · decode {} · oversized {} · out of sequence {}",
            c.cobs, c.truncated, c.crc, c.decode, c.oversized, c.out_of_sequence
        )
    };
    let mut t = String::new();
    let _ = writeln!(
        t,
        "PiL {} / {} ({}): firmware K = {} in QEMU mps2-an386 (-icount shift=0), link {}",
        r.track,
        r.vehicle,
        r.strategy.name(),
        r.candidates,
        r.link.name()
    );
    let mut row = |k: &str, v: String| {
        let _ = writeln!(t, "  {k:<34} {v}");
    };
    row(
        "journey steps",
        format!(
            "{} ({:.0} s simulated, {:.1} km)",
            r.steps,
            r.duration_s,
            r.distance_m / 1000.0
        ),
    );
    row("mismatches (bit-exact outputs)", r.mismatches.to_string());
    if r.journey.route_updates > 0 {
        row(
            "route previews",
            format!(
                "{} sent, {} refused, {} status mismatches; update_route max {} / mean {:.0} instructions",
                r.journey.route_updates,
                r.journey.route_refused,
                r.journey.route_mismatches,
                r.journey.route_update_instructions_max,
                r.journey.route_update_instructions_mean
            ),
        );
    }
    if !r.ecu_faults.is_empty() {
        row("ECU faults", r.ecu_faults.join(" · "));
        row(
            "  completed · constraint violations",
            format!("{} · {}", r.completed, r.constraint_violations),
        );
        row(
            "  resets (state restored)",
            format!(
                "{} ({:?}, causes {:?}, images refused {})",
                r.resets, r.restored_state, r.ecu.reset_causes, r.ecu.images_refused
            ),
        );
        row(
            "  safe-state steps",
            format!(
                "{} (rejected {}, replies lost {}, outage timeouts {})",
                r.safe_state_steps, r.ecu.steps_rejected, r.ecu.replies_lost, r.ecu.outage_timeouts
            ),
        );
        row("  frames corrupted", r.frames_corrupted.to_string());
    }
    row(
        "fuel / FC_Cor / end SOC",
        format!("{:.3} L / {:.3} L / {:.4}", r.fuel_l, r.fc_cor_l, r.soc_end),
    );
    row("largest |difference|", format!("{:e}", r.max_abs_diff));
    row(
        "link errors (both receivers)",
        format!("{} ({} timeouts)", r.link_errors, r.link_timeouts),
    );
    row(
        "  firmware receiver",
        format!(
            "{} accepted · {}",
            r.link_error_counters.firmware.accepted,
            counters(&r.link_error_counters.firmware)
        ),
    );
    row("  host receiver", counters(&r.link_error_counters.host));
    row(
        "bytes to / from the firmware",
        format!("{} / {}", r.bytes_to_firmware, r.bytes_from_firmware),
    );
    row(
        "step instructions max / mean",
        format!(
            "{} (step {}, mode {}) / {:.0} (resolution {})",
            r.wcet_instructions_max,
            r.journey.wcet_step,
            r.journey.wcet_mode,
            r.wcet_instructions_mean,
            r.wcet_resolution_instructions
        ),
    );
    let set_figures = |a: &PilFigures| {
        format!(
            "{} steps, {} mismatches (max |diff| {:e}), max {} instructions (mode {}), mean {:.0}",
            a.steps,
            a.mismatches,
            a.max_abs_diff,
            a.wcet_instructions_max,
            a.wcet_mode,
            a.wcet_instructions_mean
        )
    };
    if let Some(a) = &r.adversarial {
        row("adversarial set", set_figures(a));
    }
    if let Some(a) = &r.adversarial_route {
        row("adversarial set, route mode", set_figures(a));
        row(
            "  route previews",
            format!(
                "{} sent, {} refused, {} status mismatches; update_route max {} / mean {:.0} instructions",
                a.route_updates,
                a.route_refused,
                a.route_mismatches,
                a.route_update_instructions_max,
                a.route_update_instructions_mean
            ),
        );
    }
    row(
        "retained-image write max",
        format!(
            "{} instructions (after each step, outside the step count)",
            r.firmware_stats.retain_count_max
        ),
    );
    row(
        "stack high-water",
        format!(
            "{} B (of {} painted)",
            r.firmware_stats.stack_high_water_bytes, r.firmware_stats.stack_painted_bytes
        ),
    );
    row(
        "calibration loop",
        format!(
            "{} instructions measured as {}",
            r.calibration.loop_instructions, r.calibration.measured
        ),
    );
    row(
        "wall time",
        format!(
            "{:.1} s ({:.0} µs per journey step)",
            r.wall_s, r.journey_wall_per_step_us
        ),
    );
    t
}
