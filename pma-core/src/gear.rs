//! Gear selection ("computed externally by one module of the power
//! management", §3.1.3): a shift map over speed and load with hysteresis.
//!
//! The gearbox input speed in gear `g` is `ω_in = v/r_dyn · i_Dif · i_g`.
//! The selector shifts up when ω_in exceeds the upshift speed, which rises
//! linearly with the load fraction from `upshift_speed_low_load_radps` to
//! `upshift_speed_full_load_radps`, and down when ω_in falls below
//! `downshift_speed_radps`. Validation guarantees an upshift never lands
//! below the downshift speed (no hunting). At halt the request is neutral
//! (0) and the next start is in first gear. The conventional baseline uses
//! the same selector.

use crate::params::{Params, GEARS};

/// Shift-map gear selector with hysteresis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GearSelector {
    ratios: [f32; GEARS],
    wheel_factor: f32,
    up_low: f32,
    up_full: f32,
    down: f32,
    /// Present gear, `1..=6` (the gear to start in at halt).
    pub gear: u8,
}

impl GearSelector {
    /// From the parameters, in first gear.
    pub fn new(p: &Params) -> Self {
        GearSelector {
            ratios: p.gear_ratios,
            wheel_factor: p.differential_ratio / p.wheel_radius_m,
            up_low: p.upshift_speed_low_load_radps,
            up_full: p.upshift_speed_full_load_radps,
            down: p.downshift_speed_radps,
            gear: 1,
        }
    }

    /// Gearbox input speed at `v_mps` in `gear` (`1..=6`; others clamp), rad/s.
    pub fn input_speed_radps(&self, v_mps: f32, gear: u8) -> f32 {
        let g = (gear.clamp(1, GEARS as u8) - 1) as usize;
        v_mps * self.wheel_factor * self.ratios[g]
    }

    /// Upshift speed at `load` (fraction 0..=1, clamped), rad/s.
    pub fn upshift_speed_radps(&self, load: f32) -> f32 {
        let l = if load > 0.0 {
            if load < 1.0 {
                load
            } else {
                1.0
            }
        } else {
            0.0
        };
        self.up_low + (self.up_full - self.up_low) * l
    }

    /// Selects the gear for speed `v_mps` (≥ 0) and load fraction; returns
    /// the request (`0` = neutral when `halt`).
    pub fn select(&mut self, v_mps: f32, load: f32, halt: bool) -> u8 {
        if halt {
            self.gear = 1;
            return 0;
        }
        let v = if v_mps.is_finite() && v_mps > 0.0 {
            v_mps
        } else {
            0.0
        };
        let up = self.upshift_speed_radps(load);
        let mut g = self.gear.clamp(1, GEARS as u8);
        let mut n = 0;
        while n < GEARS {
            if (g as usize) < GEARS && self.input_speed_radps(v, g) > up {
                g += 1;
            } else if g > 1 && self.input_speed_radps(v, g) < self.down {
                g -= 1;
            } else {
                break;
            }
            n += 1;
        }
        self.gear = g;
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const RPM: f32 = core::f32::consts::PI / 30.0;

    #[test]
    fn shift_points_and_hysteresis() {
        let p = Params::vt642();
        let mut s = GearSelector::new(&p);
        // first gear: ω_in = v·2.59/0.38·4.376 = 29.826·v; 1300 rpm (136.1 rad/s) at 4.565 m/s
        assert!((s.input_speed_radps(1.0, 1) - 29.826).abs() < 0.01);
        assert_eq!(s.select(4.5, 0.0, false), 1);
        assert_eq!(s.select(4.6, 0.0, false), 2);
        // at full load it would have held first gear up to 1750 rpm (6.14 m/s)
        let mut f = GearSelector::new(&p);
        assert_eq!(f.select(6.0, 1.0, false), 1);
        assert_eq!(f.select(6.2, 1.0, false), 2);
        // hysteresis: back below 4.565 m/s stays in 2nd until ω_in < 900 rpm
        // (2nd: 21.23·v → 900 rpm = 94.25 rad/s at 4.44 m/s)
        assert_eq!(s.select(4.5, 0.0, false), 2);
        assert_eq!(s.select(4.4, 0.0, false), 1);
        // top speed in top gear, within the engine's speed range
        assert_eq!(s.select(p.max_speed_mps, 1.0, false), 6);
        assert!(s.input_speed_radps(p.max_speed_mps, 6) < p.engine_max_speed_radps);
        assert!(s.input_speed_radps(p.max_speed_mps, 6) > 1700.0 * RPM);
        // halt → neutral, restart in first
        assert_eq!(s.select(0.0, 0.0, true), 0);
        assert_eq!(s.select(0.5, 1.0, false), 1);
        assert_eq!(s.select(f32::NAN, 0.5, false), 1);
    }
}
