//! `ecms` and `aecms`: equivalent consumption minimisation over the PMA's
//! candidate splits ([`super::harness`]).
//!
//! Each period the candidate with the smallest equivalent power
//! `P_fuel + s · P_bat` is chosen, `P_fuel` the fuel power of eq. (24),
//! `P_bat = U_OC · I_BAT` the battery's internal power (positive
//! discharging), both from pma-core's `SystemModel` (the PMA's own maps).
//! * [`Ecms`]: `s` constant, found before the run by bisection over whole
//!   journeys so that the journey ends at its start SOC
//!   ([`super::equivalence::tune_constant_factor`]): **non-causal tuning**,
//!   it knows the journey's outcome.
//! * [`Aecms`]: `s` adapted online from the SOC error by the PI law of
//!   [`super::equivalence::AdaptiveFactor`]: causal.

use super::equivalence::AdaptiveFactor;
use super::harness::{argmin, CandidateSet, Chooser};

/// Equivalent power of candidate `i` with factor `s`, W.
fn equivalent_power_w(set: &CandidateSet, i: usize, s: f64) -> f64 {
    let e = &set.list[i].evaluation;
    f64::from(e.fuel_power_w) + s * f64::from(e.battery_internal_w)
}

/// Constant-factor ECMS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecms {
    /// Equivalence factor s, fuel J per battery J.
    pub s: f64,
}

impl Chooser for Ecms {
    fn choose(&mut self, set: &CandidateSet, _t_s: f64, _soc: f64, _dt_s: f64) -> usize {
        argmin(set.list.len(), |i| equivalent_power_w(set, i, self.s)).unwrap_or(0)
    }
    fn factor(&self) -> Option<f64> {
        Some(self.s)
    }
}

/// Adaptive (causal) ECMS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aecms {
    /// The SOC-feedback law.
    pub law: AdaptiveFactor,
    s: f64,
}

impl Aecms {
    /// Adaptive ECMS around `law`.
    pub fn new(law: AdaptiveFactor) -> Self {
        Aecms {
            s: law.s_nominal,
            law,
        }
    }
}

impl Chooser for Aecms {
    fn observe(&mut self, _t_s: f64, soc: f64, dt_s: f64) {
        self.s = self.law.update(soc, dt_s);
    }
    fn choose(&mut self, set: &CandidateSet, _t_s: f64, _soc: f64, _dt_s: f64) -> usize {
        argmin(set.list.len(), |i| equivalent_power_w(set, i, self.s)).unwrap_or(0)
    }
    fn factor(&self) -> Option<f64> {
        Some(self.s)
    }
}
