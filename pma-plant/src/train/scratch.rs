//! The per-unit torques and powers one sub-step computes
//! ([`super::substep`]), which the DC link ([`super::dc_link`]) and the
//! shafts ([`super::shafts`]) read and the step keeps between steps.

/// Per-unit torques and powers of one sub-step.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Scratch {
    /// Engine brake torque, N·m.
    pub me: f64,
    /// PTO torque on the engine shaft, N·m.
    pub mpto: f64,
    /// Aux-generator torque on the engine shaft, N·m.
    pub mag: f64,
    /// Aux-generator electric power, W.
    pub ag_elec_w: f64,
    /// MG torque, N·m (+ motor).
    pub mm: f64,
    /// MG electric power, W (+ drawn).
    pub pe: f64,
    /// Gearbox input torque (engine net + MG), N·m.
    pub min: f64,
    /// Converter impeller torque, N·m.
    pub mimp: f64,
    /// Converter turbine torque, N·m.
    pub mturb: f64,
    /// Overall ratio, 0 in neutral.
    pub ratio: f64,
    /// Wheel force of the unit, N.
    pub force: f64,
    /// MG + inverter loss over the sub-step, J.
    pub mg_loss_j: f64,
    /// Converter shaft speed at the end of the sub-step, rad/s.
    pub ws1: f64,
}

impl Scratch {
    /// Net engine torque on the gearbox input: brake torque less PTO and aux
    /// generator with the clutch closed, 0 with it open, N·m.
    #[inline]
    pub fn engine_net_nm(&self, clutch_closed: bool) -> f64 {
        if clutch_closed {
            self.me - self.mpto - self.mag
        } else {
            0.0
        }
    }
}
