//! Drive-event classification (Table 3): halt, acceleration, cruising,
//! deceleration, from the traction request and the vehicle speed, with
//! hysteresis on every boundary so that noise does not chatter the mode.
//!
//! "Acceleration" (`P_Trac ++`) versus "cruising" (`P_Trac +`) is decided by
//! the acceleration the request implies on a flat track, from the
//! controller's own copy of the driving-resistance model (eq. 1):
//! `a = (P_Trac·η_GR·η_Dif / max(v, 1 m/s) − c_r·m·g − ½·c_D·A·ρ·v²) / (k_rot·m)`.
//! The grade is unknown to the controller; on a climb a steady request reads
//! as acceleration (documented limitation, it only changes which modes are
//! offered: Table 3 allows no pure-electric driving while accelerating).

use crate::params::{Params, GRAVITY_MPS2};
use crate::signals::DriveEvent;

/// Speed floor used to turn the power request into a force, m/s.
pub const MIN_FORCE_SPEED_MPS: f32 = 1.0;

/// The controller's driving-resistance model (eq. 1 on a flat track).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleModel {
    /// Vehicle mass m, kg.
    pub mass_kg: f32,
    /// Effective mass k_rot·m, kg.
    pub effective_mass_kg: f32,
    /// Rolling resistance c_r·m·g, N.
    pub rolling_n: f32,
    /// Aerodynamic coefficient ½·c_D·A·ρ, N/(m/s)².
    pub aero_n_per_mps2: f32,
    /// Driveline efficiency gearbox input → wheel, η_GR·η_Dif, -.
    pub driveline_efficiency: f32,
}

impl VehicleModel {
    /// From the parameters.
    pub fn new(p: &Params) -> Self {
        VehicleModel {
            mass_kg: p.vehicle_mass_kg,
            effective_mass_kg: p.vehicle_mass_kg * p.rotating_mass_factor,
            rolling_n: p.rolling_resistance_coeff * p.vehicle_mass_kg * GRAVITY_MPS2,
            aero_n_per_mps2: 0.5 * p.drag_coeff * p.frontal_area_m2 * p.air_density_kgpm3,
            driveline_efficiency: p.gearbox_efficiency * p.differential_efficiency,
        }
    }

    /// Driving resistance on a flat track at `v_mps`, N (eq. 1 without the
    /// grade and inertia terms).
    #[inline]
    pub fn resistance_n(&self, v_mps: f32) -> f32 {
        self.rolling_n + self.aero_n_per_mps2 * v_mps * v_mps
    }

    /// Driving resistance at `v_mps` on the grade `grade_rad` (+ uphill), N:
    /// eq. (1) without the inertia term, `c_r·m·g·cos α + m·g·sin α +
    /// ½·c_D·A·ρ·v²`.
    pub fn resistance_on_grade_n(&self, v_mps: f32, grade_rad: f32) -> f32 {
        self.rolling_n * libm::cosf(grade_rad)
            + self.mass_kg * GRAVITY_MPS2 * libm::sinf(grade_rad)
            + self.aero_n_per_mps2 * v_mps * v_mps
    }

    /// Acceleration the request `p_trac_w` (at the gearbox input) implies at
    /// `v_mps` on a flat track, m/s².
    pub fn implied_acceleration_mps2(&self, p_trac_w: f32, v_mps: f32) -> f32 {
        let v = if v_mps > MIN_FORCE_SPEED_MPS {
            v_mps
        } else {
            MIN_FORCE_SPEED_MPS
        };
        let wheel_w = if p_trac_w >= 0.0 {
            p_trac_w * self.driveline_efficiency
        } else {
            p_trac_w / self.driveline_efficiency
        };
        (wheel_w / v - self.resistance_n(v_mps)) / self.effective_mass_kg
    }
}

/// The classifier's thresholds (from [`Params`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    /// Below this speed the vehicle may be at halt, m/s.
    pub halt_speed_mps: f32,
    /// Above this speed the halt has ended, m/s.
    pub halt_exit_speed_mps: f32,
    /// A request above this ends a halt, W.
    pub start_power_w: f32,
    /// Braking request magnitude entering deceleration, W.
    pub brake_enter_power_w: f32,
    /// Braking request magnitude below which deceleration ends, W.
    pub brake_exit_power_w: f32,
    /// Implied acceleration entering acceleration, m/s².
    pub acceleration_enter_mps2: f32,
    /// Implied acceleration below which acceleration ends, m/s².
    pub acceleration_exit_mps2: f32,
}

impl Thresholds {
    /// From the parameters.
    pub fn new(p: &Params) -> Self {
        Thresholds {
            halt_speed_mps: p.halt_speed_mps,
            halt_exit_speed_mps: p.halt_exit_speed_mps,
            start_power_w: p.start_power_w,
            brake_enter_power_w: p.brake_enter_power_w,
            brake_exit_power_w: p.brake_exit_power_w,
            acceleration_enter_mps2: p.acceleration_enter_mps2,
            acceleration_exit_mps2: p.acceleration_exit_mps2,
        }
    }
}

/// Drive-event state machine with hysteresis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveEventClassifier {
    /// Present event.
    pub event: DriveEvent,
    th: Thresholds,
    model: VehicleModel,
}

impl DriveEventClassifier {
    /// Starts at halt.
    pub fn new(p: &Params) -> Self {
        DriveEventClassifier {
            event: DriveEvent::Halt,
            th: Thresholds::new(p),
            model: VehicleModel::new(p),
        }
    }

    /// Classifies one step (inputs finite: the caller sanitises them).
    pub fn update(&mut self, p_trac_w: f32, v_mps: f32) -> DriveEvent {
        let th = &self.th;
        let braking = match self.event {
            DriveEvent::Deceleration => p_trac_w < -th.brake_exit_power_w,
            _ => p_trac_w < -th.brake_enter_power_w,
        };
        let halt_speed = match self.event {
            DriveEvent::Halt => v_mps < th.halt_exit_speed_mps,
            _ => v_mps < th.halt_speed_mps,
        };
        let next = if halt_speed && p_trac_w <= th.start_power_w {
            // At (or arriving at) standstill without a drive request: a
            // braking request at standstill only holds the vehicle.
            DriveEvent::Halt
        } else if braking {
            DriveEvent::Deceleration
        } else if self.event == DriveEvent::Halt && p_trac_w > th.start_power_w {
            // Starting from standstill is always an acceleration.
            DriveEvent::Acceleration
        } else if p_trac_w <= 0.0 {
            // Coasting or a light braking request inside the hysteresis band
            // (leaving deceleration is decided by `braking` above).
            DriveEvent::Cruising
        } else {
            let a = self.model.implied_acceleration_mps2(p_trac_w, v_mps);
            let accel = match self.event {
                DriveEvent::Acceleration => a > th.acceleration_exit_mps2,
                _ => a > th.acceleration_enter_mps2,
            };
            if accel {
                DriveEvent::Acceleration
            } else {
                DriveEvent::Cruising
            }
        };
        self.event = next;
        next
    }

    /// The vehicle model used.
    pub fn vehicle(&self) -> &VehicleModel {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implied_acceleration_hand_value() {
        let m = VehicleModel::new(&Params::vt642());
        // 20 m/s, 400 kW: wheel 400e3·0.97·0.95 = 368.6 kW → 18 430 N;
        // resistance 0.001·83000·9.80665 + 0.5·0.8·10.8·1.2·400 = 813.95 + 2073.6
        // a = (18 430 − 2887.55)/(1.08·83 000) = 0.17339 m/s²
        let a = m.implied_acceleration_mps2(400e3, 20.0);
        assert!((a - 0.173_39).abs() < 1e-4, "{a}");
    }

    #[test]
    fn transitions_with_hysteresis() {
        let p = Params::vt642();
        let mut c = DriveEventClassifier::new(&p);
        assert_eq!(c.update(0.0, 0.0), DriveEvent::Halt);
        // a request below the start threshold keeps the halt
        assert_eq!(c.update(1_000.0, 0.0), DriveEvent::Halt);
        assert_eq!(c.update(500e3, 0.0), DriveEvent::Acceleration);
        // 20 m/s: 400 kW implies 0.173 m/s² > 0.15 → stays accelerating;
        // 350 kW implies ≈0.147: inside the band (0.08..0.15) → stays
        assert_eq!(c.update(400e3, 20.0), DriveEvent::Acceleration);
        assert_eq!(c.update(350e3, 20.0), DriveEvent::Acceleration);
        // steady-state cruising power: implied ≈ 0 → cruising
        assert_eq!(c.update(60e3, 20.0), DriveEvent::Cruising);
        // back in the band: stays cruising (needs > 0.15 to re-enter)
        assert_eq!(c.update(350e3, 20.0), DriveEvent::Cruising);
        // light braking inside the band: still cruising (coasting)
        assert_eq!(c.update(-3_000.0, 20.0), DriveEvent::Cruising);
        assert_eq!(c.update(-6_000.0, 20.0), DriveEvent::Deceleration);
        // stays decelerating until the request rises above −1 kW
        assert_eq!(c.update(-3_000.0, 20.0), DriveEvent::Deceleration);
        assert_eq!(c.update(-500.0, 20.0), DriveEvent::Cruising);
        assert_eq!(c.update(-300e3, 5.0), DriveEvent::Deceleration);
        // arriving below 0.1 m/s ends in halt, even with a holding brake request
        assert_eq!(c.update(-300e3, 0.05), DriveEvent::Halt);
        // noise on the speed below 0.5 m/s keeps the halt
        assert_eq!(c.update(0.0, 0.3), DriveEvent::Halt);
        // rolling away without request above 0.5 m/s: cruising (coasting)
        assert_eq!(c.update(0.0, 0.6), DriveEvent::Cruising);
    }
}
