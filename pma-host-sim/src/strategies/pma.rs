//! The publication's PMA in the loop: plant measurements → [`Inputs`] →
//! [`CoreController::step`] → [`Outputs`] → plant command, through the public
//! mappings of [`crate::mapping`].
//!
//! Generic over the controller, so the same loop runs the host build of the
//! core ([`pma_core::Pma`]) or the firmware over a link (processor-in-the-loop).

use crate::controller::CoreController;
use crate::mapping::{command_into, inputs_into, inputs_into_configured};
use crate::strategy::{DriveStyle, Identity, Request, StartStop, StepInfo, Strategy};
use pma_core::params::ValidParams;
use pma_core::signals::{Inputs, Outputs};
use pma_plant::{TrainCommand, TrainMeasurements};

/// The PMA as a [`Strategy`].
#[derive(Debug, Clone)]
pub struct PmaStrategy<C> {
    controller: C,
    units: usize,
    start_stop: StartStop,
    soc_target: f64,
    last: Option<(Inputs, Outputs)>,
}

impl PmaStrategy<pma_core::Pma> {
    /// The host build of the core (K = 64 candidates) with `params`.
    pub fn host(params: ValidParams) -> Self {
        Self::new(pma_core::Pma::new(params), &params)
    }
}

impl<C: CoreController> PmaStrategy<C> {
    /// Wraps `controller`, which runs with `params` (the number of units, the
    /// start/stop variant and the SOC target are read from them).
    pub fn new(controller: C, params: &ValidParams) -> Self {
        PmaStrategy {
            controller,
            units: params.units,
            start_stop: params.start_stop,
            soc_target: f64::from(params.soc_target),
            last: None,
        }
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The controller, mutably.
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// Unwraps the controller (e.g. a [`crate::controller::Recording`] with its log).
    pub fn into_controller(self) -> C {
        self.controller
    }

    /// The inputs and outputs of the last step (the inputs as the controller
    /// used them: [`CoreController::step_in_place`] may have sanitised them).
    pub fn last_step(&self) -> Option<&(Inputs, Outputs)> {
        self.last.as_ref()
    }
}

impl<C: CoreController> Strategy for PmaStrategy<C> {
    fn identity(&self) -> Identity {
        Identity {
            name: "pma",
            start_stop: self.start_stop,
            drive_style: DriveStyle::Hybrid,
            soc_target: self.soc_target,
        }
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        let mut cmd = TrainCommand::default();
        let info = self.command_into(m, request, dt_s, &mut cmd);
        (cmd, info)
    }
    fn command_into(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        _dt_s: f64,
        cmd: &mut TrainCommand,
    ) -> StepInfo {
        // the inputs are built in, and the outputs written to, the record of
        // the last step (no copies of either per step; every field of the
        // configured units and batteries is written, so what the last step
        // sanitised does not carry over; the entries past them are the
        // defaults of the first step's `inputs_into` and no stage of the
        // controller writes them)
        let (inputs, out) = match &mut self.last {
            Some((inputs, out)) => {
                inputs_into_configured(m, request.traction_power_w, request.grade_rad, inputs);
                (inputs, out)
            }
            none => {
                let (inputs, out) = none.insert(Default::default());
                inputs_into(m, request.traction_power_w, request.grade_rad, inputs);
                (inputs, out)
            }
        };
        *out = self.controller.step_in_place(inputs);
        command_into(out, self.units, cmd);
        StepInfo::from_outputs(out, Some(f64::from(out.diagnostics.charge_factor)))
    }
}
