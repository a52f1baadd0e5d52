//! Stage 1 of the step: the commands as the plant can take them, then the
//! discrete commands once per step (engine on/off, gear, clutch).

use super::{Train, TrainCommand, MIN_BRAKE_SPEED_MPS};
use crate::config::MAX_UNITS;
use crate::power_unit::UnitCommand;

/// A step's command after replacing what the plant cannot take.
pub(super) struct Sanitised {
    /// The grade, 0 when not finite, rad.
    pub grade_rad: f64,
    /// Friction-brake force of the force and power commands (a non-finite or
    /// negative one ignored), at most the vehicle's largest, N.
    pub friction_brake_n: f64,
    /// Something was replaced or cut.
    pub saturated: bool,
}

/// `x` is finite and `>= 0` (−0 included): `x.is_finite() && x >= 0.0` as
/// two float comparisons, `0 <= x <= MAX` (NaN fails both; LLVM turns the
/// `is_finite` form into a chain of integer tests on the bits).
#[inline(always)]
pub(crate) fn finite_non_negative(x: f64) -> bool {
    (0.0..=f64::MAX).contains(&x)
}

impl Train {
    /// The command `cmd` and grade `grade_rad` as the plant can take them;
    /// the per-unit commands into `cmds` (a non-finite or negative engine
    /// power and a non-finite MG power replaced by 0; the entries past the
    /// units are not written).
    pub(super) fn sanitise(
        &self,
        cmd: &TrainCommand,
        grade_rad: f64,
        cmds: &mut [UnitCommand; MAX_UNITS],
    ) -> Sanitised {
        let mut sat = false;
        let grade = if grade_rad.is_finite() {
            grade_rad
        } else {
            sat = true;
            0.0
        };
        let n = self.units.len();
        for (k, c) in cmds.iter_mut().enumerate().take(n) {
            let mut u = cmd.units.get(k).copied().unwrap_or_default();
            if !finite_non_negative(u.engine_power_w) {
                u.engine_power_w = 0.0;
                sat = true;
            }
            if !u.mg_power_w.is_finite() {
                u.mg_power_w = 0.0;
                sat = true;
            }
            *c = u;
        }
        let fb_cmd = {
            let mut f = 0.0;
            if finite_non_negative(cmd.friction_brake_force_n) {
                f += cmd.friction_brake_force_n;
            } else {
                sat = true;
            }
            if finite_non_negative(cmd.friction_brake_power_w) {
                f += cmd.friction_brake_power_w / self.speed.max(MIN_BRAKE_SPEED_MPS);
            } else {
                sat = true;
            }
            let fmax = self.cfg.vehicle.max_friction_brake_force_n;
            if f > fmax {
                sat = true;
                fmax
            } else {
                f
            }
        };
        Sanitised {
            grade_rad: grade,
            friction_brake_n: fb_cmd,
            saturated: sat,
        }
    }

    /// Clears the per-step saturation flags of the units and batteries.
    pub(super) fn clear_saturation_flags(&mut self) {
        for m in self.meas.units.iter_mut() {
            m.engine_saturated = false;
            m.mg_saturated = false;
            m.gearbox_saturated = false;
            m.clutch_overridden = false;
            m.gear_invalid = false;
        }
        for b in self.meas.batteries.iter_mut() {
            b.saturated = false;
        }
    }

    /// Engine on/off ([`crate::engine::EngineState::commanded`]), gear
    /// ([`crate::gearbox::GearboxConfig::shift`]; a locked gear's shaft follows
    /// the vehicle at once) and clutch ([`crate::clutch::actuate`]); the shafts'
    /// kinetic-energy change is a shaft event of the ledger.
    pub(super) fn apply_discrete_commands(&mut self, cmds: &[UnitCommand; MAX_UNITS], dt_s: f64) {
        // known from the end of the last step unless a speed changed since;
        // the sub-steps change them, so it is cleared here
        let ke_before = self
            .shafts_ke_j
            .take()
            .unwrap_or_else(|| self.shafts_kinetic_j());
        let mut speeds_before = [(0u64, 0u64); MAX_UNITS];
        for (s, u) in speeds_before.iter_mut().zip(self.units.iter()) {
            *s = (
                u.shaft_speed_radps.to_bits(),
                u.engine_speed_radps.to_bits(),
            );
        }
        let v = self.speed;
        let veh = &self.cfg.vehicle;
        let r = veh.wheel_radius_m;
        for ((u, m), c) in self
            .units
            .iter_mut()
            .zip(self.meas.units.iter_mut())
            .zip(cmds.iter())
        {
            let (gear, ratio, refused) =
                u.cfg
                    .gearbox
                    .shift(c.gear, u.gear, v, r, veh.differential_ratio);
            m.gear_invalid |= refused;
            match (&u.cfg.engine, u.engine_fault) {
                (Some(e), false) => {
                    u.engine_state =
                        u.engine_state
                            .commanded(e, c.engine_on, dt_s, &mut u.engine_speed_radps);
                }
                _ => {
                    u.engine_state = crate::engine::EngineState::Off;
                    u.engine_speed_radps = 0.0;
                }
            }
            u.gear = gear;
            if gear >= 2 {
                u.shaft_speed_radps = v * ratio / r;
            }
            m.clutch_overridden |= crate::clutch::actuate(u, c.clutch_closed);
        }
        // no speed changed: the energy after is the one before, bit for bit
        let unchanged = self.units.iter().zip(speeds_before.iter()).all(|(u, s)| {
            *s == (
                u.shaft_speed_radps.to_bits(),
                u.engine_speed_radps.to_bits(),
            )
        });
        let ke_after = if unchanged {
            ke_before
        } else {
            self.shafts_kinetic_j()
        };
        self.ledger.shaft_events_j += ke_before - ke_after;
        self.f_share = self.force_share_n();
    }
}

#[cfg(test)]
mod tests {
    use super::finite_non_negative;

    #[test]
    fn finite_non_negative_is_the_is_finite_form() {
        let xs = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_0000_0001),
            f64::from_bits(0xfff8_0000_0000_0001),
        ];
        for x in xs {
            assert_eq!(finite_non_negative(x), x.is_finite() && x >= 0.0, "{x:e}");
        }
        // random bit patterns
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..100_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let x = f64::from_bits(s);
            assert_eq!(finite_non_negative(x), x.is_finite() && x >= 0.0, "{s:x}");
        }
    }
}
