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

use super::controller::{argmin, Chooser};
use super::equivalence::AdaptiveFactor;
use super::harness::CandidateSet;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::harness::{options, K};
    use pma_core::modes::SocWindow;
    use pma_core::params::Params;
    use pma_core::signals::{BatteryInputs, DriveEvent, Inputs, UnitInputs};

    /// Two units cruising at 1500 rpm gearbox input speed with 200 kW traction.
    fn cruising() -> (pma_core::params::ValidParams, Inputs) {
        let p = Params::vt642().validate().unwrap();
        let w = 1500.0 * core::f32::consts::PI / 30.0;
        let mut x = Inputs {
            traction_power_request_w: 200e3,
            vehicle_speed_mps: 20.0,
            ..Inputs::default()
        };
        for u in x.units.iter_mut().take(2) {
            *u = UnitInputs {
                engine_speed_radps: w,
                mg_speed_radps: w,
                engine_running: true,
                engine_max_power_w: 380e3,
                pto_power_w: 10e3,
                mg_max_motor_power_w: 300e3,
                mg_max_generator_power_w: 300e3,
                mg_temperature_k: 330.0,
                gearbox_max_power_w: 700e3,
                gearbox_min_power_w: -700e3,
                gear: 5,
                clutch_closed: true,
                ..UnitInputs::default()
            };
        }
        for b in x.batteries.iter_mut().take(2) {
            *b = BatteryInputs {
                soc: 0.55,
                voltage_v: 670.0,
                max_discharge_current_a: 300.0,
                max_charge_current_a: 300.0,
                connected: true,
                aux_power_w: 15e3,
                ..BatteryInputs::default()
            };
        }
        (p, x)
    }

    /// Every candidate meets the demand (eq. 21) and the limits (eq. 22); a
    /// cheap battery (small s) makes ECMS discharge, a dear one (large s)
    /// makes it charge, and the battery power chosen falls monotonically
    /// with s.
    #[test]
    fn ecms_direction_follows_the_factor() {
        let (p, x) = cruising();
        let set = options(
            &p,
            &x,
            DriveEvent::Cruising,
            &SocWindow::new(0.3, 0.8, 0.02),
            K,
        );
        assert!(set.list.len() >= K, "{}", set.list.len());
        for o in &set.list {
            let c = &o.candidate;
            if c.clutch_closed {
                assert!((c.p_ice_w + c.p_mg_w - (200e3 + 20e3)).abs() < 1.0, "{c:?}");
            } else {
                assert!((c.p_mg_w - 200e3).abs() < 1.0, "{c:?}");
            }
            assert!(c.p_ice_w >= 0.0 && c.p_ice_w <= 760e3 + 1.0);
            assert!(c.p_mg_w <= 600e3 + 1.0 && c.p_mg_w >= -600e3 - 1.0);
        }
        let mut last = f32::INFINITY;
        for s in [0.5, 1.5, 2.0, 2.5, 3.0, 4.0, 8.0] {
            let i = Ecms { s }.choose(&set, 0.0, 0.55, 0.01);
            let pb = set.list[i].evaluation.battery_terminal_w;
            assert!(pb <= last + 1e-3, "s {s}: battery {pb} after {last}");
            last = pb;
        }
        let cheap = &set.list[Ecms { s: 0.5 }.choose(&set, 0.0, 0.55, 0.01)];
        let dear = &set.list[Ecms { s: 8.0 }.choose(&set, 0.0, 0.55, 0.01)];
        assert!(cheap.evaluation.battery_terminal_w > 0.0, "{cheap:?}");
        assert!(dear.evaluation.battery_terminal_w < 0.0, "{dear:?}");
    }

    /// The adaptive ECMS raises its factor (charges more) below the target.
    #[test]
    fn aecms_charges_when_low() {
        let (p, x) = cruising();
        let set = options(
            &p,
            &x,
            DriveEvent::Cruising,
            &SocWindow::new(0.3, 0.8, 0.02),
            K,
        );
        let mut low = Aecms::new(AdaptiveFactor::new(0.55));
        let mut high = Aecms::new(AdaptiveFactor::new(0.55));
        for _ in 0..100 {
            low.observe(0.0, 0.45, 0.01);
            high.observe(0.0, 0.65, 0.01);
        }
        assert!(low.factor().unwrap() > high.factor().unwrap());
        let pl = set.list[low.choose(&set, 0.0, 0.45, 0.01)]
            .evaluation
            .battery_terminal_w;
        let ph = set.list[high.choose(&set, 0.0, 0.65, 0.01)]
            .evaluation
            .battery_terminal_w;
        assert!(pl < ph, "{pl} {ph}");
    }
}
