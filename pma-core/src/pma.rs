//! The controller: configuration, state, and the fixed-step entry point.

use crate::params::ValidParams;
use crate::signals::{Inputs, Outputs};

/// The power management algorithm with `K` candidate splits per step.
#[derive(Clone, Debug)]
pub struct Pma<const K: usize = 64> {
    p: ValidParams,
}

impl<const K: usize> Pma<K> {
    /// A controller in its initial state.
    pub fn new(params: ValidParams) -> Self {
        Pma { p: params }
    }

    /// One controller period. Never fails, never panics.
    pub fn step(&mut self, _inputs: &Inputs) -> Outputs {
        Outputs::default()
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        *self = Self::new(self.p);
    }

    /// The parameters.
    pub fn params(&self) -> &ValidParams {
        &self.p
    }
}
