//! The controller seam: anything that maps the PMA's [`Inputs`] to its
//! [`Outputs`] once per period.
//!
//! The host build of the core ([`pma_core::Pma`]) implements it; so can a link
//! to the firmware in QEMU (processor-in-the-loop, `pil`). The closed loop
//! ([`crate::strategies::pma::PmaStrategy`]) is generic over it, and
//! [`Recording`] keeps every `(Inputs, Outputs)` pair of a journey.

use pma_core::route::{PreviewError, RouteConfig, RoutePreview};
use pma_core::signals::{Inputs, Outputs};

/// A fixed-step controller with the PMA's signal contract ([`pma_core::signals`]).
pub trait CoreController {
    /// One controller period: reads `inputs`, returns the commands.
    fn step(&mut self, inputs: &Inputs) -> Outputs;

    /// [`CoreController::step`] on inputs the caller gives up: a controller
    /// may sanitise them in place (afterwards they hold the values the step
    /// used) instead of copying them; the outputs are those of `step`. By
    /// default `step`, which leaves them as they were.
    fn step_in_place(&mut self, inputs: &mut Inputs) -> Outputs {
        self.step(inputs)
    }
}

impl<const K: usize> CoreController for pma_core::Pma<K> {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        pma_core::Pma::step(self, inputs)
    }
    fn step_in_place(&mut self, inputs: &mut Inputs) -> Outputs {
        pma_core::Pma::step_in_place(self, inputs)
    }
}

/// A [`CoreController`] with the core's route mode (`pma-route`,
/// [`pma_core::route`]): the mode and the route previews arrive at a low
/// rate, outside the step's [`Inputs`].
pub trait RouteController: CoreController {
    /// Route mode on with these departures (`Some`) or off (`None`).
    fn set_route_mode(&mut self, config: Option<RouteConfig>);
    /// A new route preview: checked and planned, or refused (the plan
    /// cleared).
    ///
    /// # Errors
    /// The field and rule the preview broke.
    fn update_route(&mut self, preview: &RoutePreview) -> Result<(), PreviewError>;
}

impl<const K: usize> RouteController for pma_core::Pma<K> {
    fn set_route_mode(&mut self, config: Option<RouteConfig>) {
        pma_core::Pma::set_route_mode(self, config);
    }
    fn update_route(&mut self, preview: &RoutePreview) -> Result<(), PreviewError> {
        pma_core::Pma::update_route(self, preview)
    }
}

impl<C: RouteController + ?Sized> RouteController for &mut C {
    fn set_route_mode(&mut self, config: Option<RouteConfig>) {
        (**self).set_route_mode(config);
    }
    fn update_route(&mut self, preview: &RoutePreview) -> Result<(), PreviewError> {
        (**self).update_route(preview)
    }
}

impl<C: CoreController + ?Sized> CoreController for Box<C> {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        (**self).step(inputs)
    }
    fn step_in_place(&mut self, inputs: &mut Inputs) -> Outputs {
        (**self).step_in_place(inputs)
    }
}

impl<C: CoreController + ?Sized> CoreController for &mut C {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        (**self).step(inputs)
    }
    fn step_in_place(&mut self, inputs: &mut Inputs) -> Outputs {
        (**self).step_in_place(inputs)
    }
}

/// Wraps a controller and records every `(Inputs, Outputs)` pair it sees, in
/// order (one per step: 100 per simulated second at Ts = 10 ms).
#[derive(Debug, Clone)]
pub struct Recording<C> {
    /// The wrapped controller.
    pub inner: C,
    /// Every step's inputs and outputs.
    pub log: Vec<(Inputs, Outputs)>,
}

impl<C> Recording<C> {
    /// Starts recording around `inner`.
    pub fn new(inner: C) -> Self {
        Recording {
            inner,
            log: Vec::new(),
        }
    }
}

impl<C: CoreController> CoreController for Recording<C> {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        let out = self.inner.step(inputs);
        self.log.push((*inputs, out));
        out
    }
}

/// Wraps a controller and calls a hook with every `(Inputs, Outputs)` pair.
pub struct Hooked<C, F> {
    /// The wrapped controller.
    pub inner: C,
    /// Called after every step.
    pub hook: F,
}

impl<C: CoreController, F: FnMut(&Inputs, &Outputs)> CoreController for Hooked<C, F> {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        let out = self.inner.step(inputs);
        (self.hook)(inputs, &out);
        out
    }
}
