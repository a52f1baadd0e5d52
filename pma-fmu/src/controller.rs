//! The model inside `pma.fmu`: the `pma-core` controller with its
//! parameters, inputs and outputs as the field tables lay them out.

use crate::variables::{default_params, Slot, Variable};
use pma_core::params::Params;
use pma_core::signals::{Inputs, Outputs};
use pma_core::Pma;

/// The controller model: parameters until initialisation, then the running
/// [`Pma`] (K = 64 candidates, the host build `pma-host-sim` runs).
#[derive(Clone, Debug)]
pub struct Controller {
    params: Params,
    inputs: Inputs,
    outputs: Outputs,
    pma: Option<Pma>,
}

impl Default for Controller {
    fn default() -> Self {
        Controller {
            params: default_params(),
            inputs: Inputs::default(),
            outputs: Outputs::default(),
            pma: None,
        }
    }
}

impl Controller {
    /// The value of `v` (a controller variable) as `f64`.
    pub fn get(&self, v: &Variable) -> f64 {
        match v.slot {
            Slot::Param(p) => p.get(&self.params),
            Slot::Input(i) => i.get(&self.inputs),
            Slot::Output(o) => o.get(&self.outputs),
            Slot::Plant(_) => f64::NAN,
        }
    }

    /// Writes `x` into `v` (a parameter or an input).
    ///
    /// # Errors
    /// An output, or a value the field cannot hold (the message names `v`).
    pub fn set(&mut self, v: &Variable, x: f64) -> Result<(), String> {
        let r = match v.slot {
            Slot::Param(p) => p.set(&mut self.params, x),
            Slot::Input(i) => i.set(&mut self.inputs, x),
            Slot::Output(_) | Slot::Plant(_) => {
                return Err(format!("`{}` is an output and cannot be set", v.name))
            }
        };
        r.map_err(|e| format!("`{}` = {x}: {e}", v.name))
    }

    /// Validates the parameters and starts the controller.
    ///
    /// # Errors
    /// The first parameter rule broken, naming the parameter.
    pub fn initialize(&mut self) -> Result<(), String> {
        let valid = self.params.validate().map_err(|e| e.to_string())?;
        self.pma = Some(Pma::new(valid));
        self.outputs = Outputs::default();
        Ok(())
    }

    /// The controller period Ts, s.
    pub fn step_s(&self) -> f64 {
        f64::from(self.params.ts_s)
    }

    /// `n` controller steps on the present inputs.
    ///
    /// # Errors
    /// Not initialised.
    pub fn do_steps(&mut self, n: u64) -> Result<(), String> {
        let pma = self
            .pma
            .as_mut()
            .ok_or("the controller is not initialised (fmi2ExitInitializationMode)")?;
        for _ in 0..n {
            self.outputs = pma.step(&self.inputs);
        }
        Ok(())
    }
}
