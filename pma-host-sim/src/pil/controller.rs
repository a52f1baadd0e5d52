//! The controller seam of the PiL: the firmware as a [`CoreController`],
//! stepped over the link beside the host build of the core, every output
//! compared bit for bit.

use super::target::Target;
use crate::controller::CoreController;
use anyhow::{bail, Result};
use pma_core::fields::{self, Kind, OUTPUTS};
use pma_core::params::ValidParams;
use pma_core::signals::{Inputs, Outputs};
use pma_core::wire::{encode, link_safe_outputs, MAX_FRAME_LEN};
use serde::Serialize;
use std::collections::BTreeMap;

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
    #[serde(skip)]
    count_sum: u64,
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
}

/// The firmware as a [`CoreController`], checked step by step against the host
/// build of the core with the same parameters.
pub struct PilController {
    target: Target,
    /// The parameters both sides run.
    pub params: ValidParams,
    reference: pma_core::Pma,
    last: Outputs,
    error: Option<anyhow::Error>,
    /// The comparison and timing figures so far.
    pub figures: PilFigures,
}

impl PilController {
    /// Configures the firmware with `params` and pairs it with a host core.
    ///
    /// # Errors
    /// The firmware rejects the parameters or the link fails.
    pub fn new(mut target: Target, params: ValidParams) -> Result<Self> {
        if !target.configure(params.params())? {
            bail!("the firmware rejected the controller parameters that the host validated");
        }
        Ok(PilController {
            target,
            params,
            reference: pma_core::Pma::new(params),
            last: Outputs::default(),
            error: None,
            figures: PilFigures::default(),
        })
    }

    /// Restarts both controllers (firmware: [`HostMsg::Configure`]; host: a new
    /// core) with the same parameters.
    ///
    /// # Errors
    /// The link fails or the firmware rejects the parameters.
    pub fn restart(&mut self) -> Result<()> {
        if !self.target.configure(self.params.params())? {
            bail!("the firmware rejected the controller parameters");
        }
        self.reference = pma_core::Pma::new(self.params);
        self.last = Outputs::default();
        Ok(())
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
        let reference = self.reference.step(inputs);
        if self.error.is_some() {
            return link_safe_outputs(&self.last);
        }
        match self.target.step(inputs) {
            Ok((out, count)) => {
                self.figures.record(&out, &reference, count);
                self.last = out;
                out
            }
            Err(e) => {
                self.error = Some(e);
                link_safe_outputs(&self.last)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pma_core::signals::{FaultFlags, Mode};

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
