//! The controller seam of the PiL: the firmware as a [`CoreController`],
//! stepped over the link beside the host build of the core, every output
//! compared bit for bit; and the faults of the control unit
//! ([`super::ecu_fault`]) that both sides go through alike.

use super::ecu_fault::{EcuFaultKind, EcuFaultSpec, BOOT_S};
use super::target::{Corruption, StepResult, Target};
use crate::controller::{CoreController, RouteController};
use anyhow::{bail, Result};
use pma_core::fields::{self, Kind, OUTPUTS};
use pma_core::learnt::LearntState;
use pma_core::params::ValidParams;
use pma_core::route::{PreviewError, RouteConfig, RoutePreview, RouteStatus};
use pma_core::signals::{FaultFlags, Inputs, Outputs};
use pma_core::wire::{encode, link_safe_outputs, EcuFault, MAX_FRAME_LEN};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The real (`f32`) fields of [`Outputs`] as `f64` (exact), in the order of
/// the field table [`pma_core::fields::OUTPUTS`], for the largest difference.
fn float_fields(o: &Outputs) -> impl Iterator<Item = f64> + '_ {
    fields::vars(&OUTPUTS)
        .filter(|v| v.field.kind == Kind::Real)
        .map(move |v| v.get(o))
}

/// Compares two outputs: `(bit-identical, largest |difference| of a float field)`.
///
/// Bit-identical means equal postcard encodings of the whole struct: every
/// float with the same bits, every flag, mode and gear equal. A float that is
/// not finite on one side only counts as an infinite difference.
pub fn compare_outputs(a: &Outputs, b: &Outputs) -> (bool, f64) {
    let (mut fa, mut fb) = ([0u8; MAX_FRAME_LEN], [0u8; MAX_FRAME_LEN]);
    let same = match (encode(a, &mut fa), encode(b, &mut fb)) {
        (Ok(na), Ok(nb)) => fa[..na] == fb[..nb],
        _ => false,
    };
    let mut max = 0.0f64;
    for (x, y) in float_fields(a).zip(float_fields(b)) {
        let d = if x.to_bits() == y.to_bits() {
            0.0
        } else if x.is_finite() && y.is_finite() {
            (x - y).abs()
        } else {
            f64::INFINITY
        };
        max = max.max(d);
    }
    (same, max)
}

/// Comparison and timing figures of a PiL run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PilFigures {
    /// Steps run on both sides.
    pub steps: u64,
    /// Steps whose outputs were not bit-identical.
    pub mismatches: u64,
    /// Largest |difference| of a float output over all steps.
    pub max_abs_diff: f64,
    /// First mismatching step (0-based), if any.
    pub first_mismatch_step: Option<u64>,
    /// Largest step instruction count.
    pub wcet_instructions_max: u32,
    /// Mean step instruction count.
    pub wcet_instructions_mean: f64,
    /// Step at which the largest count was measured (0-based).
    pub wcet_step: u64,
    /// Mode of the firmware's outputs at that step.
    pub wcet_mode: String,
    /// Steps per mode of the firmware's outputs (keys: [`pma_core::signals::Mode::name`]).
    pub modes: BTreeMap<String, u64>,
    /// Steps per drive event.
    pub drive_events: BTreeMap<String, u64>,
    /// Route previews sent (route mode: [`HostMsg::Route`] frames).
    ///
    /// [`HostMsg::Route`]: pma_core::wire::HostMsg::Route
    pub route_updates: u64,
    /// Route previews the firmware refused.
    pub route_refused: u64,
    /// Route previews whose status on the firmware differed from the host
    /// core's (accepted on one side only, or refused for another reason).
    pub route_mismatches: u64,
    /// Largest `update_route` instruction count.
    pub route_update_instructions_max: u32,
    /// Mean `update_route` instruction count.
    pub route_update_instructions_mean: f64,
    #[serde(skip)]
    count_sum: u64,
    #[serde(skip)]
    route_count_sum: u64,
}

impl PilFigures {
    fn record(&mut self, firmware: &Outputs, reference: &Outputs, count: u32) {
        let (same, diff) = compare_outputs(firmware, reference);
        if !same {
            self.mismatches += 1;
            self.first_mismatch_step.get_or_insert(self.steps);
        }
        self.max_abs_diff = self.max_abs_diff.max(diff);
        if count > self.wcet_instructions_max || self.steps == 0 {
            self.wcet_instructions_max = count;
            self.wcet_step = self.steps;
            self.wcet_mode = firmware.mode.name().to_string();
        }
        self.count_sum += u64::from(count);
        self.steps += 1;
        self.wcet_instructions_mean = self.count_sum as f64 / self.steps as f64;
        *self.modes.entry(firmware.mode.name().into()).or_default() += 1;
        *self
            .drive_events
            .entry(firmware.drive_event.name().into())
            .or_default() += 1;
    }

    fn record_route(&mut self, firmware: RouteStatus, reference: RouteStatus, count: u32) {
        if firmware != reference {
            self.route_mismatches += 1;
        }
        if matches!(firmware, RouteStatus::Refused(_)) {
            self.route_refused += 1;
        }
        self.route_update_instructions_max = self.route_update_instructions_max.max(count);
        self.route_count_sum += u64::from(count);
        self.route_updates += 1;
        self.route_update_instructions_mean =
            self.route_count_sum as f64 / self.route_updates as f64;
    }
}

/// What the faults of the control unit did over a journey.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EcuFigures {
    /// Resets of the control unit (its own reset path or the watchdog).
    pub resets: u64,
    /// Per reset: the firmware restored its learnt state from the retained RAM.
    pub restored_state: Vec<bool>,
    /// Per reset: the cause the firmware found (`Software`, `Watchdog`).
    pub reset_causes: Vec<String>,
    /// Retained images the firmware refused (CRC, version, range), since power-on.
    pub images_refused: u32,
    /// Steps in which the plant ran on the held safe outputs (controller
    /// absent, step frame rejected on every attempt, or reply lost).
    pub safe_state_steps: u64,
    /// Steps given up after every attempt of the step frame was corrupted.
    pub steps_rejected: u64,
    /// Steps whose reply was corrupted (the firmware and the host core stepped).
    pub replies_lost: u64,
    /// Link timeouts the firmware reported after an outage.
    pub outage_timeouts: u64,
}

enum After {
    Reboot(LearntState),
    Outage,
}

struct Absence {
    until_s: f64,
    after: After,
}

/// The firmware as a [`CoreController`], checked step by step against the host
/// build of the core with the same parameters.
pub struct PilController {
    target: Target,
    elf: PathBuf,
    faults: Vec<(EcuFaultSpec, bool)>,
    absence: Option<Absence>,
    time_s: f64,
    position_m: f64,
    /// What the faults of the control unit did.
    pub ecu: EcuFigures,
    /// The parameters both sides run.
    pub params: ValidParams,
    reference: pma_core::Pma,
    /// The route mode both sides run (`None`: the publication's PMA).
    route: Option<RouteConfig>,
    last: Outputs,
    error: Option<anyhow::Error>,
    /// The comparison and timing figures so far.
    pub figures: PilFigures,
}

impl PilController {
    /// Configures the firmware with `params` and pairs it with a host core.
    ///
    /// # Errors
    /// The vehicle's component maps are not the firmware's generated ones,
    /// the firmware rejects the parameters or the link fails.
    pub fn new(mut target: Target, params: ValidParams) -> Result<Self> {
        if params.maps != pma_core::maps::Maps::vt642() {
            bail!(
                "this vehicle's component maps differ from the firmware's (generated from the \
                 `{}` preset, pma-core/src/maps/vt642.rs); the maps are not sent over the link, \
                 so processor-in-the-loop runs only that vehicle's maps",
                crate::component_maps::FIRMWARE_PRESET
            );
        }
        if !target.configure(params.params())? {
            bail!("the firmware rejected the controller parameters that the host validated");
        }
        Ok(PilController {
            target,
            elf: PathBuf::new(),
            faults: Vec::new(),
            absence: None,
            time_s: 0.0,
            position_m: 0.0,
            ecu: EcuFigures::default(),
            params,
            reference: pma_core::Pma::new(params),
            route: None,
            last: Outputs::default(),
            error: None,
            figures: PilFigures::default(),
        })
    }

    /// Restarts both controllers (firmware: [`HostMsg::Configure`]; host: a new
    /// core) with the same parameters. The route mode stays as set on both
    /// sides, its plan is cleared.
    ///
    /// [`HostMsg::Configure`]: pma_core::wire::HostMsg::Configure
    ///
    /// # Errors
    /// The link fails or the firmware rejects the parameters.
    pub fn restart(&mut self) -> Result<()> {
        if !self.target.configure(self.params.params())? {
            bail!("the firmware rejected the controller parameters");
        }
        self.reference = pma_core::Pma::new(self.params);
        self.reference.set_route_mode(self.route);
        self.last = Outputs::default();
        Ok(())
    }

    /// The route mode both sides run (`None`: off, the publication's PMA).
    pub fn route_mode(&self) -> Option<RouteConfig> {
        self.route
    }

    /// Sets the route mode on both sides.
    ///
    /// # Errors
    /// The link fails, or the firmware reports another mode.
    pub fn try_set_route_mode(&mut self, config: Option<RouteConfig>) -> Result<()> {
        let enabled = self.target.set_route_mode(config)?;
        if enabled != config.is_some() {
            bail!(
                "the firmware reports route mode {} after being asked for {}",
                if enabled { "on" } else { "off" },
                if config.is_some() { "on" } else { "off" }
            );
        }
        self.reference.set_route_mode(config);
        self.route = config;
        Ok(())
    }

    /// Sends `preview` to the firmware and hands it to the host core; the
    /// two statuses are compared ([`PilFigures::route_mismatches`]) and the
    /// firmware's `update_route` count recorded. Returns the host core's
    /// result and the firmware's count.
    ///
    /// # Errors
    /// The link fails.
    pub fn try_update_route(
        &mut self,
        preview: &RoutePreview,
    ) -> Result<(Result<(), PreviewError>, u32)> {
        let (status, count) = self.target.update_route(preview)?;
        let result = self.reference.update_route(preview);
        self.figures
            .record_route(status, self.reference.route().status, count);
        Ok((result, count))
    }

    /// Makes the control unit fail as `faults` say from the next step on
    /// (the clock starts at 0 s, 0 m); `elf` is checked again at each reboot.
    pub fn set_ecu_faults(&mut self, faults: &[EcuFaultSpec], elf: PathBuf) {
        self.elf = elf;
        self.faults = faults.iter().map(|f| (f.clone(), false)).collect();
        self.target.corruption = faults.iter().find_map(|f| match f.kind {
            EcuFaultKind::Corrupt { probability, seed } => Some(Corruption { probability, seed }),
            _ => None,
        });
        self.time_s = 0.0;
        self.position_m = 0.0;
    }

    /// Ends the fault injection (an absence still running is ended first).
    ///
    /// # Errors
    /// The firmware does not come back.
    pub fn clear_ecu_faults(&mut self) -> Result<()> {
        if let Some(a) = self.absence.take() {
            self.end_absence(a)?;
        }
        self.faults.clear();
        self.target.corruption = None;
        Ok(())
    }

    fn fire(&mut self, kind: EcuFaultKind) -> Result<()> {
        let t = self.time_s;
        let wd_s = f64::from(self.target.hello.boot.watchdog_timeout_ms) / 1000.0;
        self.absence = match kind {
            EcuFaultKind::Reset | EcuFaultKind::Hang => {
                let hang = kind == EcuFaultKind::Hang;
                self.target.ecu_fault(if hang {
                    EcuFault::Hang
                } else {
                    EcuFault::Reset
                })?;
                // The firmware stored this after its last step.
                let learnt = self.reference.learnt_state();
                Some(Absence {
                    until_s: t + BOOT_S + if hang { wd_s } else { 0.0 },
                    after: After::Reboot(learnt),
                })
            }
            EcuFaultKind::Outage { duration_s } => Some(Absence {
                until_s: t + duration_s,
                after: After::Outage,
            }),
            EcuFaultKind::Corrupt { .. } => None,
        };
        Ok(())
    }

    fn end_absence(&mut self, a: Absence) -> Result<()> {
        match a.after {
            After::Outage => {
                self.target.await_timeout()?;
                self.ecu.outage_timeouts += 1;
            }
            After::Reboot(learnt) => {
                let elf = self.elf.clone();
                let boot = self.target.await_reboot(&elf)?;
                self.ecu.resets += 1;
                self.ecu.restored_state.push(boot.refused.is_none());
                self.ecu.reset_causes.push(format!("{:?}", boot.cause));
                self.ecu.images_refused = boot.images_refused;
                if !self.target.configure(self.params.params())? {
                    bail!("the firmware rejected the controller parameters after its reset");
                }
                // The route mode is not retained: set it again on the
                // firmware; its plan is gone on both sides.
                if self.route.is_some() {
                    let enabled = self.target.set_route_mode(self.route)?;
                    if !enabled {
                        bail!("the firmware did not take route mode after its reset");
                    }
                }
                // The host core goes through the same reset and restore.
                self.reference = pma_core::Pma::new(self.params);
                self.reference.set_route_mode(self.route);
                if boot.refused.is_none() {
                    self.reference
                        .restore(&learnt)
                        .map_err(|e| anyhow::anyhow!("host core refused the learnt state: {e}"))?;
                }
            }
        }
        Ok(())
    }

    /// Fires due faults, ends a finished absence; true while the controller
    /// is absent this step.
    fn absent(&mut self, inputs: &Inputs) -> Result<bool> {
        let (t, x) = (self.time_s, self.position_m);
        self.time_s += f64::from(self.params.params().ts_s);
        self.position_m +=
            f64::from(inputs.vehicle_speed_mps) * f64::from(self.params.params().ts_s);
        if let Some(a) = self.absence.take() {
            if t < a.until_s {
                self.absence = Some(a);
                return Ok(true);
            }
            self.end_absence(a)?;
        }
        let due = self
            .faults
            .iter()
            .position(|(f, fired)| !*fired && f.start.reached(t, x));
        if let Some(k) = due {
            self.faults[k].1 = true;
            let kind = self.faults[k].0.kind;
            self.fire(kind)?;
        }
        Ok(self.absence.is_some())
    }

    /// The plant side's hold while the controller is absent: the firmware's
    /// own safe state ([`link_safe_outputs`] of the last commands: no
    /// traction, MG torque zero, engines idling with the clutch open), which
    /// does not serve the traction demand and says so
    /// ([`FaultFlags::DEMAND_INFEASIBLE`]).
    fn safe_hold(&mut self) -> Outputs {
        self.ecu.safe_state_steps += 1;
        let mut out = link_safe_outputs(&self.last);
        out.faults.insert(FaultFlags::DEMAND_INFEASIBLE);
        out
    }

    /// The link.
    pub fn target_mut(&mut self) -> &mut Target {
        &mut self.target
    }

    /// The first link error, if the link failed (later steps then returned the
    /// safe state without asking the firmware).
    pub fn take_error(&mut self) -> Option<anyhow::Error> {
        self.error.take()
    }

    /// Unwraps the link and the figures.
    pub fn into_parts(self) -> (Target, PilFigures) {
        (self.target, self.figures)
    }

    /// Starts a new set of figures (the controllers keep their state).
    pub fn reset_figures(&mut self) -> PilFigures {
        std::mem::take(&mut self.figures)
    }
}

impl CoreController for PilController {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        if self.error.is_some() {
            return link_safe_outputs(&self.last);
        }
        match self.absent(inputs) {
            Ok(true) => return self.safe_hold(),
            Ok(false) => {}
            Err(e) => {
                self.error = Some(e);
                return link_safe_outputs(&self.last);
            }
        }
        match self.target.step_faulty(inputs) {
            Ok(StepResult::Outputs(out, count)) => {
                let reference = self.reference.step(inputs);
                self.figures.record(&out, &reference, count);
                self.last = out;
                out
            }
            Ok(StepResult::ReplyLost) => {
                self.reference.step(inputs);
                self.ecu.replies_lost += 1;
                self.safe_hold()
            }
            Ok(StepResult::Rejected) => {
                self.ecu.steps_rejected += 1;
                self.safe_hold()
            }
            Err(e) => {
                self.error = Some(e);
                link_safe_outputs(&self.last)
            }
        }
    }
}

/// The PiL link in route mode: a failure of the link is kept like a step's
/// ([`PilController::take_error`]); while the control unit is absent (reset,
/// hang, outage) a preview reaches neither side.
impl RouteController for PilController {
    fn set_route_mode(&mut self, config: Option<RouteConfig>) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.try_set_route_mode(config) {
            self.error = Some(e);
        }
    }
    fn update_route(&mut self, preview: &RoutePreview) -> Result<(), PreviewError> {
        if self.error.is_some() || self.absence.is_some() {
            return preview.check();
        }
        match self.try_update_route(preview) {
            Ok((result, _)) => result,
            Err(e) => {
                self.error = Some(e);
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pma_core::signals::Mode;

    #[test]
    fn compare_counts_bits_not_values() {
        let a = Outputs::default();
        let mut b = a;
        assert_eq!(compare_outputs(&a, &b), (true, 0.0));
        b.units[1].mg_power_w = 2.5;
        assert_eq!(compare_outputs(&a, &b), (false, 2.5));
        // -0.0 == 0.0 as a value, but not bit-identical.
        let mut c = a;
        c.friction_brake_power_w = -0.0;
        assert!(!compare_outputs(&a, &c).0);
        // A flag alone is a mismatch with no float difference.
        let mut d = a;
        d.faults.insert(FaultFlags::MG_DERATED);
        assert_eq!(compare_outputs(&a, &d), (false, 0.0));
        let mut e = a;
        e.mode = Mode::Safe;
        assert!(!compare_outputs(&a, &e).0);
        let mut f = a;
        f.diagnostics.psi = f32::NAN;
        assert_eq!(compare_outputs(&a, &f), (false, f64::INFINITY));
    }
}
