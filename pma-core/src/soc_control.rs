//! SOC control (§4.3.4, eqs. 32–34): recuperation prediction, F_Rec
//! adaptation and the charge-trigger state machine.
//!
//! * **Brake trajectory** "in compliance with the drive strategy": the
//!   driver's own braking law (the plant's `BrakingStyle::ConstantPower`,
//!   the same power `recuperation_brake_power_w` and cap
//!   `brake_deceleration_max_mps2`, both from the vehicle data by the
//!   calibration): constant power P_b at the gearbox inputs,
//!   `a(v, α) = min(a_max, (P_b/(η_GR·η_Dif·v) + F_res(v, α))/(k_rot·m))`
//!   with the driving resistance of eq. (1) including `m·g·sin α`. The time
//!   to stop from `v` on the present grade α (the controller's input; the
//!   grade ahead is not known: causal) is `t_Rec(v, α) = ∫_0^v du/a(u, α)`,
//!   tabulated once at start ([`BrakePrediction`], 9 grades × 16 speeds,
//!   16 midpoint sub-steps per interval) and interpolated per step.
//! * **Prediction** (32): `SOC_Rec^calc = F_Rec · t_Rec(v, α) · Pe_Rec^mean / E_BAT^100`,
//!   `Pe_Rec^mean` the battery's intake at the brake power (the MGs'
//!   electric output at P_b less the auxiliaries, within the battery's
//!   charge limit; calibrated from the MG and battery data).
//! * **Adaptation** (33, 34): when a deceleration that began while moving
//!   ends at a halt, `dF = SOC_Rec / SOC_Rec^base − F_Rec`, clamped to
//!   ±0.15, `F_Rec += dF`. `SOC_Rec^base` is the prediction made at the start
//!   of the braking *without* the correction factor: with the corrected
//!   value in the denominator the unclamped update would not converge to the
//!   factor that makes the prediction exact (our reading of eq. 33).
//!   F_Rec is kept in `[F_REC_MIN, F_REC_MAX]`. A braking interrupted by an
//!   acceleration is discarded.
//! * **Trigger** (finite-state machine): `Idle → Charging` when
//!   `SOC < SOC_Trg − SOC_Rec^calc − band`, `Charging → Idle` when
//!   `SOC ≥ SOC_Trg − SOC_Rec^calc` (the publication's "until" condition).
//!   In route mode SOC_Trg is the plan's target, and where the plan already
//!   holds room for a recuperation (`planned_rec`: the kinetic return of
//!   the braking into the last stop) the threshold subtracts only what
//!   SOC_Rec^calc predicts beyond it, `max(0, SOC_Rec^calc − planned_rec)`,
//!   so nothing is counted twice.

use crate::interp::Uniform2;
use crate::params::{Params, F_REC_MAX, F_REC_MIN};
use crate::signals::DriveEvent;

/// Bound of the adaptation step dF_Rec (eq. 34).
pub const DF_REC_MAX: f32 = 0.15;
/// Points of the t_Rec(v) table.
pub const BRAKE_TABLE_POINTS: usize = 16;
/// Midpoint sub-steps per table interval when building it.
pub const BRAKE_SUBSTEPS: usize = 16;
/// Smallest base prediction that is used to adapt F_Rec, fraction.
pub const MIN_PREDICTION_FOR_ADAPTATION: f32 = 1e-4;

/// Grade nodes of the t_Rec table: −[`BRAKE_GRADE_MAX_RAD`] ..= +it.
pub const BRAKE_GRADE_POINTS: usize = 9;
/// Largest grade magnitude of the t_Rec table, rad (40 ‰; clamped beyond).
pub const BRAKE_GRADE_MAX_RAD: f32 = 0.04;
/// Least planned deceleration of the braking law, m/s² (the plant driver's).
pub const MIN_BRAKE_DECEL_MPS2: f32 = 0.05;

/// t_Rec(v, α): time to brake to a halt from `v` on the grade α with the
/// driver's braking law of the hybrid drive strategy (§2.2): constant
/// power `P_b` at the gearbox inputs, the deceleration
/// `(P_b/(η_GR·η_Dif·v) + F_res(v, α))/(k_rot·m)` capped at
/// `brake_deceleration_max_mps2` (and at least [`MIN_BRAKE_DECEL_MPS2`]),
/// `F_res` of eq. (1) with `m·g·sin α`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrakePrediction {
    /// t_Rec, s, `[grade][speed]` (speed axis `0..=v_max` uniform).
    pub table: Uniform2<BRAKE_GRADE_POINTS, BRAKE_TABLE_POINTS>,
}

impl BrakePrediction {
    /// Integrates the brake trajectory for the parameters (bounded loops).
    pub fn new(p: &Params) -> Self {
        let model = crate::drive_event::VehicleModel::new(p);
        let dv = p.max_speed_mps / (BRAKE_TABLE_POINTS - 1) as f32;
        let dg = 2.0 * BRAKE_GRADE_MAX_RAD / (BRAKE_GRADE_POINTS - 1) as f32;
        let h = dv / BRAKE_SUBSTEPS as f32;
        let mut z = [[0.0f32; BRAKE_TABLE_POINTS]; BRAKE_GRADE_POINTS];
        let mut g = 0;
        while g < BRAKE_GRADE_POINTS {
            let grade = -BRAKE_GRADE_MAX_RAD + dg * g as f32;
            let mut t = 0.0f32;
            let mut i = 1;
            while i < BRAKE_TABLE_POINTS {
                let mut j = 0;
                while j < BRAKE_SUBSTEPS {
                    let u = ((i - 1) * BRAKE_SUBSTEPS + j) as f32 * h + 0.5 * h;
                    t += h / brake_decel_mps2(p, &model, u, grade);
                    j += 1;
                }
                z[g][i] = t;
                i += 1;
            }
            g += 1;
        }
        BrakePrediction {
            table: Uniform2 {
                x0: -BRAKE_GRADE_MAX_RAD,
                dx: dg,
                y0: 0.0,
                dy: dv,
                z,
            },
        }
    }

    /// t_Rec at `v_mps` on the grade `grade_rad`, s.
    pub fn time_s(&self, v_mps: f32, grade_rad: f32) -> f32 {
        self.table.eval(grade_rad, v_mps)
    }
}

/// Deceleration of the driver's braking law at `u` m/s on `grade` rad, m/s².
fn brake_decel_mps2(
    p: &Params,
    model: &crate::drive_event::VehicleModel,
    u: f32,
    grade: f32,
) -> f32 {
    let f = p.recuperation_brake_power_w / (model.driveline_efficiency * u)
        + model.resistance_on_grade_n(u, grade);
    let a = f / model.effective_mass_kg;
    if a > p.brake_deceleration_max_mps2 {
        p.brake_deceleration_max_mps2
    } else if a < MIN_BRAKE_DECEL_MPS2 {
        MIN_BRAKE_DECEL_MPS2
    } else {
        a
    }
}

/// State of the charge trigger.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TriggerState {
    /// No charging requested.
    #[default]
    Idle,
    /// Charge Mode requested.
    Charging,
}

/// Outputs of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SocControlOut {
    /// SOC_Rec^calc (with F_Rec), fraction.
    pub soc_rec_calc: f32,
    /// F_Rec.
    pub f_rec: f32,
    /// Charge trigger set.
    pub trigger: bool,
}

/// The SOC control function block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocControl {
    /// Enabled.
    pub enabled: bool,
    /// SOC_Trg.
    pub soc_target: f32,
    /// Trigger band.
    pub band: f32,
    /// Pe_Rec^mean / E_BAT^100 (total), 1/s.
    pub rate_per_s: f32,
    /// Brake trajectory.
    pub brake: BrakePrediction,
    /// F_Rec.
    pub f_rec: f32,
    /// Trigger state.
    pub state: TriggerState,
    /// Recuperation already in `soc_target` (route mode: the plan's
    /// kinetic return of the braking into the last stop), fraction: the
    /// threshold subtracts only what SOC_Rec^calc predicts beyond it
    /// (0: the publication's trigger).
    pub planned_rec: f32,
    /// A braking to a halt is being observed.
    pub observing: bool,
    /// SOC at its start.
    pub soc_at_brake_start: f32,
    /// Uncorrected prediction at its start.
    pub base_at_brake_start: f32,
    prev_event: DriveEvent,
}

impl SocControl {
    /// `energy_100_total_j`: E_BAT^100 of all batteries together, J.
    pub fn new(p: &Params, energy_100_total_j: f32) -> Self {
        SocControl {
            enabled: p.soc_control,
            soc_target: p.soc_target,
            band: p.soc_trigger_band,
            rate_per_s: if energy_100_total_j > 0.0 {
                p.recuperation_power_mean_w / energy_100_total_j
            } else {
                0.0
            },
            brake: BrakePrediction::new(p),
            f_rec: p.f_rec_initial,
            state: TriggerState::Idle,
            planned_rec: 0.0,
            observing: false,
            soc_at_brake_start: 0.0,
            base_at_brake_start: 0.0,
            prev_event: DriveEvent::Halt,
        }
    }

    /// Uncorrected prediction t_Rec(v, α)·Pe_Rec^mean/E_BAT^100, fraction.
    pub fn base_prediction(&self, v_mps: f32, grade_rad: f32) -> f32 {
        self.brake.time_s(v_mps, grade_rad) * self.rate_per_s
    }

    /// eq. (33)/(34): adapts F_Rec with the observed `soc_rec` against the
    /// uncorrected prediction `base`. Returns the clamped dF.
    pub fn adapt(&mut self, soc_rec: f32, base: f32) -> f32 {
        if base.is_nan() || base <= MIN_PREDICTION_FOR_ADAPTATION || !soc_rec.is_finite() {
            return 0.0;
        }
        let mut d = soc_rec / base - self.f_rec;
        d = d.clamp(-DF_REC_MAX, DF_REC_MAX);
        let f = (self.f_rec + d).clamp(F_REC_MIN, F_REC_MAX);
        let d = f - self.f_rec;
        self.f_rec = f;
        d
    }

    /// One step with the drive event, speed, present grade and SOC (finite).
    pub fn update(
        &mut self,
        event: DriveEvent,
        v_mps: f32,
        grade_rad: f32,
        soc: f32,
    ) -> SocControlOut {
        let base = self.base_prediction(v_mps, grade_rad);
        // F_Rec adaptation at the end of each braking to a halt.
        match event {
            DriveEvent::Deceleration => {
                if !self.observing && self.prev_event != DriveEvent::Halt {
                    self.observing = true;
                    self.soc_at_brake_start = soc;
                    self.base_at_brake_start = base;
                }
            }
            DriveEvent::Acceleration => self.observing = false,
            DriveEvent::Halt => {
                if self.observing {
                    let rec = soc - self.soc_at_brake_start;
                    let b = self.base_at_brake_start;
                    self.adapt(rec, b);
                    self.observing = false;
                }
            }
            DriveEvent::Cruising => {}
        }
        self.prev_event = event;
        let calc = self.f_rec * base;
        // route mode: what the plan already holds room for is not
        // subtracted twice (planned_rec 0: the publication's threshold)
        let threshold = if self.planned_rec > 0.0 {
            let beyond = calc - self.planned_rec;
            self.soc_target - if beyond > 0.0 { beyond } else { 0.0 }
        } else {
            self.soc_target - calc
        };
        if !self.enabled {
            self.state = TriggerState::Idle;
        } else {
            self.state = match self.state {
                TriggerState::Idle if soc < threshold - self.band => TriggerState::Charging,
                TriggerState::Charging if soc >= threshold => TriggerState::Idle,
                s => s,
            };
        }
        SocControlOut {
            soc_rec_calc: calc,
            f_rec: self.f_rec,
            trigger: self.state == TriggerState::Charging,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brake_time_hand_values() {
        // No resistance, no cap: a = P_b/(η·k·m·v), t = η·k·m·v²/(2·P_b);
        // 0.97·0.95·89 640·20²/(2·400 kW) = 41.30 s at 20 m/s (a grid point).
        let mut q = Params::vt642();
        q.recuperation_brake_power_w = 400e3;
        q.drag_coeff = 0.0;
        q.rolling_resistance_coeff = 0.0;
        q.brake_deceleration_max_mps2 = 100.0;
        let t0 = BrakePrediction::new(&q).time_s(20.0, 0.0);
        assert!((t0 - 41.30).abs() < 0.02, "{t0}");
        // With the 1 m/s² cap: capped below v_c = P_b/(η·k·m·1) = 4.804 m/s:
        // t = v_c/1 + η·k·m·(20² − v_c²)/(2 P_b) = 4.804 + 38.92 = 43.73 s.
        q.brake_deceleration_max_mps2 = 1.0;
        let t1 = BrakePrediction::new(&q).time_s(20.0, 0.0);
        assert!((t1 - 43.73).abs() < 0.05, "{t1}");
        // Only the cap (a huge brake power): t = v/a_max = 20 s, on any grade.
        q.recuperation_brake_power_w = 1e9;
        let b = BrakePrediction::new(&q);
        assert!((b.time_s(20.0, 0.0) - 20.0).abs() < 1e-3);
        assert!((b.time_s(20.0, 0.03) - 20.0).abs() < 1e-3);
        // Uphill stops sooner, downhill later (m·g·sin α of eq. 1).
        let p = Params::vt642();
        let b = BrakePrediction::new(&p);
        let (up, flat, down) = (
            b.time_s(20.0, 0.02),
            b.time_s(20.0, 0.0),
            b.time_s(20.0, -0.02),
        );
        assert!(up < flat && flat < down, "{up} {flat} {down}");
        assert_eq!(b.time_s(0.0, 0.0), 0.0);
        assert!(b.time_s(100.0, 0.0) == b.time_s(p.max_speed_mps, 0.0));
    }

    #[test]
    fn prediction_eq32_by_hand() {
        let p = Params::vt642();
        // E_100 total 400 MJ, Pe_mean 404 kW: rate 1.01e-3 /s
        let c = SocControl::new(&p, 400e6);
        let t = c.brake.time_s(20.0, 0.0);
        assert!((c.rate_per_s - 404e3 / 400e6).abs() < 1e-9);
        assert!((c.base_prediction(20.0, 0.0) - t * 1.01e-3).abs() < 1e-6);
    }

    #[test]
    fn planned_recuperation_is_not_subtracted_twice() {
        // at 20 m/s on the level: calc = F_Rec·t_Rec·rate; with the plan's
        // target 0.50 the publication's threshold is 0.50 − calc, with
        // planned_rec = calc it is 0.50, with calc/2 it is 0.50 − calc/2
        let p = Params::vt642();
        let fresh = |planned: f32| {
            let mut c = SocControl::new(&p, 400e6);
            c.enabled = true;
            c.soc_target = 0.50;
            c.planned_rec = planned;
            c
        };
        let c = fresh(0.0);
        let calc = c.f_rec * c.base_prediction(20.0, 0.0);
        assert!(calc > 0.01, "{calc}");
        let band = c.band;
        let go = |planned: f32, soc: f32| {
            fresh(planned)
                .update(DriveEvent::Cruising, 20.0, 0.0, soc)
                .trigger
        };
        let soc = 0.50 - band - 0.0005;
        assert!(!go(0.0, soc)); // above 0.50 − calc − band
        assert!(go(calc, soc)); // below 0.50 − band
        assert!(go(calc / 2.0, 0.50 - calc / 2.0 - band - 0.0005));
        assert!(!go(calc / 2.0, 0.50 - calc / 2.0 - band + 0.0005));
        // more planned than predicted: the threshold is the target itself
        assert!(go(2.0 * calc, soc));
        assert!(!go(2.0 * calc, 0.50 - band + 0.0005));
    }

    #[test]
    fn adaptation_is_clamped_to_015() {
        let p = Params::vt642();
        let mut c = SocControl::new(&p, 400e6);
        // observed twice the prediction: dF = 2 − 1 = 1 → 0.15
        assert!((c.adapt(0.02, 0.01) - 0.15).abs() < 1e-6);
        assert!((c.f_rec - 1.15).abs() < 1e-6);
        // observed 1.2 × base: dF = 1.2 − 1.15 = 0.05 (inside the clamp)
        assert!((c.adapt(0.012, 0.01) - 0.05).abs() < 1e-5);
        assert!((c.f_rec - 1.2).abs() < 1e-5);
        // observed nothing: dF = −1.2 → −0.15
        assert!((c.adapt(0.0, 0.01) + 0.15).abs() < 1e-6);
        assert!((c.f_rec - 1.05).abs() < 1e-5);
        // a negligible prediction does not adapt
        assert_eq!(c.adapt(0.01, 0.0), 0.0);
    }

    #[test]
    fn trigger_state_machine_transitions() {
        let p = Params::vt642();
        let mut c = SocControl::new(&p, 400e6);
        let base = c.base_prediction(20.0, 0.0);
        let thr = 0.55 - base; // F_Rec = 1
                               // Idle stays idle inside the band
        assert!(
            !c.update(DriveEvent::Cruising, 20.0, 0.0, thr - 0.004)
                .trigger
        );
        // Idle → Charging below threshold − band
        assert!(
            c.update(DriveEvent::Cruising, 20.0, 0.0, thr - 0.006)
                .trigger
        );
        // Charging holds below the threshold
        assert!(
            c.update(DriveEvent::Cruising, 20.0, 0.0, thr - 0.001)
                .trigger
        );
        // Charging → Idle at the threshold
        assert!(
            !c.update(DriveEvent::Cruising, 20.0, 0.0, thr + 1e-4)
                .trigger
        );
        // at halt the threshold is SOC_Trg itself
        assert!(c.update(DriveEvent::Halt, 0.0, 0.0, 0.54).trigger);
        assert!(!c.update(DriveEvent::Halt, 0.0, 0.0, 0.55).trigger);
        // disabled: never triggers
        c.enabled = false;
        assert!(!c.update(DriveEvent::Halt, 0.0, 0.0, 0.1).trigger);
    }

    #[test]
    fn braking_to_halt_adapts_f_rec() {
        let p = Params::vt642();
        let mut c = SocControl::new(&p, 400e6);
        c.update(DriveEvent::Cruising, 20.0, 0.0, 0.50);
        c.update(DriveEvent::Deceleration, 20.0, 0.0, 0.50);
        let base = c.base_at_brake_start;
        c.update(DriveEvent::Deceleration, 10.0, 0.0, 0.50 + 0.5 * base);
        // observed half the prediction: dF = 0.5 − 1 → −0.15
        let o = c.update(DriveEvent::Halt, 0.0, 0.0, 0.50 + 0.9 * base);
        assert!((o.f_rec - 0.9).abs() < 1e-5, "{}", o.f_rec);
        // interrupted braking is discarded
        c.update(DriveEvent::Cruising, 20.0, 0.0, 0.5);
        c.update(DriveEvent::Deceleration, 20.0, 0.0, 0.5);
        c.update(DriveEvent::Acceleration, 15.0, 0.0, 0.51);
        c.update(DriveEvent::Halt, 0.0, 0.0, 0.9);
        assert!((c.f_rec - 0.9).abs() < 1e-5);
    }
}
