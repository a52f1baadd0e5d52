//! The driver: tracks the drive profile (§2.2) with a feedback law that
//! produces a wheel-force request, dwells at the stops, never exceeds a speed
//! limit; or passes a driver-controlled traction notch through the same
//! wheel-force path.
//!
//! Tracking law: `F = m (a* + k_v (v* − v)) + R(v, α)` with the profile's
//! target `v*(x)`, its feed-forward acceleration `a* = v* dv*/dx`, gain
//! `k_v` = 1 /s and the eq. (1) resistance `R`. Guards: with `L` the lowest
//! limit over the stretch the period can cover (`max(v, v*) Ts` plus
//! [`LIMIT_LOOKAHEAD_M`]), the request never accelerates the train past
//! `L − 0.05 m/s` by the period's end (`F ≤ R + m (L − 0.05 − v) / Ts`, which
//! binds only at long periods or right at the limit), and above `L − 0.05 m/s`
//! it is capped at `R − 0.3 m` (a gentle brake); near the
//! stop the target never drops below a 0.3 m/s creep until 0.5 m before the
//! stop, then the driver brakes to a halt at 1 m/s² with the friction brake
//! (`holding_brake_n`, the wheel-force request is 0 then). Delay recovery: when
//! the train is behind the profile's planned time `t*(x)` by `δ`, the target
//! is raised by the factor `1 + min(1.2 δ / T_rem, 0.1)` (`T_rem` the planned
//! remaining time, at least 30 s), but never above the braking envelope of the
//! profile nor the speed limit minus the profile margin, so braking stays at
//! the planned deceleration and no limit is exceeded. After the halt it dwells
//! for the stop's dwell time (requesting a holding brake), then departs on the
//! next sequence. The wheel-force request goes to
//! `Train::gearbox_input_power_for_wheel_force` (the traction request of the
//! controller); braking force the electric path cannot take is for the
//! friction brakes.

use crate::schedule::{Capability, DriveProfile, Timetable, COMFORT_DECEL_MPS2};
use crate::track::Track;

/// Creep speed near a stop, m/s.
pub const CREEP_MPS: f64 = 0.3;
/// Distance before the stop at which the driver brakes to a halt, m.
pub const STOP_WINDOW_M: f64 = 0.5;
/// Speed-tracking gain k_v, 1/s.
pub const SPEED_GAIN_PER_S: f64 = 1.0;
/// Delay-recovery gain: fraction of the delay recovered over the remaining planned time.
pub const DELAY_GAIN: f64 = 1.2;
/// Largest delay-recovery speed-up of the target, fraction.
pub const MAX_DELAY_SPEEDUP: f64 = 0.1;
/// Shortest horizon over which a delay is recovered, s.
pub const DELAY_HORIZON_MIN_S: f64 = 30.0;
/// Guard band below the speed limit, m/s: a request that would end the
/// period closer to the limit is cut.
pub const LIMIT_GUARD_MPS: f64 = 0.05;
/// Deceleration the guard asks for inside the band, m/s² (a gentle brake).
pub const LIMIT_GUARD_DECEL_MPS2: f64 = 0.3;
/// Distance beyond the period's reach over which the guard looks for a
/// lower limit, m.
pub const LIMIT_LOOKAHEAD_M: f64 = 1.0;
/// Holding-brake force at stops, N.
pub const HOLDING_BRAKE_N: f64 = 30_000.0;

/// What the driver is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriverPhase {
    /// Standing at a stop.
    Dwell,
    /// Accelerating along the profile.
    Accelerate,
    /// Cruising.
    Cruise,
    /// Braking along the profile (or to the halt).
    Brake,
    /// Arrived at the last stop.
    Finished,
}

/// One driver step's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverOutput {
    /// Wheel-force request, N: + traction, − braking.
    pub wheel_force_n: f64,
    /// Friction-brake force the driver applies directly, N, `>= 0`: the
    /// holding brake at stops and when finished, and the final halt in the
    /// last half metre before a stop. Always to be added to the friction brake.
    pub holding_brake_n: f64,
    /// Target speed of the profile, m/s.
    pub target_speed_mps: f64,
    /// Speed limit here, m/s.
    pub speed_limit_mps: f64,
    /// Phase.
    pub phase: DriverPhase,
    /// Index of the present sequence (or of the last one when finished).
    pub sequence: usize,
}

/// The driver.
#[derive(Clone, Debug)]
pub struct Driver {
    track: Track,
    /// The speed-limit section of the last step.
    limit_cache: crate::track::SegmentCache,
    profile: DriveProfile,
    cap: Capability,
    dwell_before: Vec<f64>,
    seq: usize,
    dwell_left_s: f64,
    dwelling: bool,
    halting: bool,
    finished: bool,
    violations: u64,
    seq_start_s: f64,
    time_s: f64,
    run_times_s: Vec<f64>,
    grade_trig: (f64, f64, f64),
}

impl Driver {
    /// A driver standing at the first stop, about to dwell there.
    pub fn new(
        track: &Track,
        timetable: &Timetable,
        profile: DriveProfile,
        cap: &Capability,
    ) -> Driver {
        let dwell_before: Vec<f64> = timetable
            .sequences
            .iter()
            .map(|s| s.dwell_before_s)
            .collect();
        Driver {
            track: track.clone(),
            dwell_left_s: dwell_before.first().copied().unwrap_or(0.0),
            dwell_before,
            profile,
            cap: cap.clone(),
            seq: 0,
            dwelling: true,
            halting: false,
            finished: false,
            violations: 0,
            seq_start_s: 0.0,
            time_s: 0.0,
            run_times_s: Vec::new(),
            grade_trig: (0.0, 0.0, 1.0),
            limit_cache: crate::track::SegmentCache::default(),
        }
    }

    /// The profile the driver tracks.
    pub fn profile(&self) -> &DriveProfile {
        &self.profile
    }

    /// Steps (driver periods) in which the speed exceeded the limit.
    pub fn speed_limit_violations(&self) -> u64 {
        self.violations
    }

    /// Arrived at the last stop.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Actual running time of every completed sequence (departure to halt), s.
    pub fn run_times_s(&self) -> &[f64] {
        &self.run_times_s
    }

    /// One driver period of `dt_s` at the measured position, speed and grade:
    /// the automatic drive strategy.
    pub fn step(
        &mut self,
        dt_s: f64,
        position_m: f64,
        speed_mps: f64,
        grade_rad: f64,
    ) -> DriverOutput {
        self.time_s += dt_s;
        let limit = self
            .track
            .speed_limit_mps_cached(position_m, &mut self.limit_cache);
        if speed_mps > limit + 1e-9 {
            self.violations += 1;
        }
        let last = self.profile.sequences.len().saturating_sub(1);
        let mut out = DriverOutput {
            wheel_force_n: 0.0,
            holding_brake_n: HOLDING_BRAKE_N,
            target_speed_mps: 0.0,
            speed_limit_mps: limit,
            phase: DriverPhase::Finished,
            sequence: self.seq.min(last),
        };
        if self.finished || self.profile.sequences.is_empty() {
            self.finished = true;
            return out;
        }
        if self.dwelling {
            self.dwell_left_s -= dt_s;
            if self.dwell_left_s > 0.0 {
                out.phase = DriverPhase::Dwell;
                return out;
            }
            self.dwelling = false;
            self.halting = false;
            self.seq_start_s = self.time_s - dt_s;
        }
        let sp = &self.profile.sequences[self.seq];
        let m = self.cap.mass_kg;
        let to_go = sp.end_m - position_m;
        if grade_rad != self.grade_trig.0 {
            self.grade_trig = crate::vehicle::grade_trig(grade_rad);
        }
        let (_, sin_a, cos_a) = self.grade_trig;
        let veh = &self.cap.vehicle;
        let weight = veh.mass_kg * crate::vehicle::GRAVITY_MPS2;
        let r = veh.rolling_coefficient * weight * cos_a + veh.drag_n(speed_mps) + weight * sin_a;
        if to_go <= STOP_WINDOW_M || self.halting {
            self.halting = true;
            if speed_mps <= 0.0 {
                // arrived
                self.run_times_s.push(self.time_s - self.seq_start_s);
                if self.seq >= last {
                    self.finished = true;
                    out.phase = DriverPhase::Finished;
                } else {
                    self.seq += 1;
                    self.dwelling = true;
                    self.dwell_left_s = self.dwell_before[self.seq];
                    out.phase = DriverPhase::Dwell;
                    out.sequence = self.seq;
                }
                return out;
            }
            // the last half metre: the driver stops the train with the friction
            // brake (at ≤ 1 m/s, whatever the electric brake can still do)
            out.holding_brake_n = m * COMFORT_DECEL_MPS2;
            out.wheel_force_n = 0.0;
            out.phase = DriverPhase::Brake;
            out.sequence = self.seq;
            return out;
        }
        let (mut vt, slope) = sp.target_at(position_m);
        // delay recovery: behind the planned time, raise the target up to the
        // braking envelope (never above it, never above the limit margin)
        let (envelope, t_plan) = sp.envelope_and_time_at(position_m);
        let delay = (self.time_s - self.seq_start_s) - t_plan;
        if delay > 0.0 {
            let remaining = (sp.scheduled_time_s - t_plan).max(DELAY_HORIZON_MIN_S);
            let scale = 1.0 + (DELAY_GAIN * delay / remaining).min(MAX_DELAY_SPEEDUP);
            vt = (vt * scale)
                .min(envelope)
                .min(limit - crate::schedule::LIMIT_MARGIN_MPS)
                .max(vt.min(envelope));
        }
        vt = vt.max(CREEP_MPS);
        let a_ff = if vt > CREEP_MPS { vt * slope } else { 0.0 };
        let mut f = m * (a_ff + SPEED_GAIN_PER_S * (vt - speed_mps)) + r;
        // the lowest limit within the stretch this period can cover: the
        // speed at the period's end stays below it by the guard band
        let reach_m = position_m + speed_mps.max(vt) * dt_s + LIMIT_LOOKAHEAD_M;
        let ahead =
            self.track
                .speed_limit_min_mps_cached(position_m, reach_m, &mut self.limit_cache);
        if speed_mps > ahead - LIMIT_GUARD_MPS {
            f = f.min(r - LIMIT_GUARD_DECEL_MPS2 * m);
        } else {
            f = f.min(r + m * (ahead - LIMIT_GUARD_MPS - speed_mps) / dt_s);
        }
        out.holding_brake_n = 0.0;
        out.wheel_force_n = f;
        out.target_speed_mps = vt;
        out.sequence = self.seq;
        out.phase = if slope > 1e-6 && vt < sp.cruise_mps - 1e-3 {
            DriverPhase::Accelerate
        } else if slope < -1e-6 {
            DriverPhase::Brake
        } else {
            DriverPhase::Cruise
        };
        out
    }

    /// Driver-controlled traction: a notch in `[-1, 1]` (+ power, − brake)
    /// mapped to a wheel-force request through the same path as the automatic
    /// strategy: `+1` is the planning tractive effort at the present speed,
    /// `−1` the comfort deceleration `m · 1 m/s²`. Values outside `[-1, 1]`
    /// (or non-finite) are clamped (or zero).
    pub fn manual_wheel_force_n(&self, notch: f64, speed_mps: f64) -> f64 {
        let n = if notch.is_finite() {
            notch.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        if n >= 0.0 {
            n * self.cap.max_force_n(speed_mps)
        } else {
            n * self.cap.mass_kg * COMFORT_DECEL_MPS2
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TrainConfig;
    use crate::schedule::BrakingStyle;

    #[test]
    fn manual_notch_maps_into_the_same_force_path() {
        let track = Track::embedded("staudenbahn-oneway").unwrap();
        let cfg = TrainConfig::preset("vt642-diesel").unwrap();
        let cap = Capability::from_config(&cfg, 0.0);
        let tt = Timetable::new(&track, &cap);
        let p = DriveProfile::new(&track, &tt, &cap, BrakingStyle::comfort());
        let d = Driver::new(&track, &tt, p, &cap);
        assert_eq!(d.manual_wheel_force_n(1.0, 0.0), cap.max_force_n);
        assert_eq!(
            d.manual_wheel_force_n(0.5, 20.0),
            0.5 * cap.wheel_power_w / 20.0
        );
        assert_eq!(d.manual_wheel_force_n(-1.0, 20.0), -cap.mass_kg);
        assert_eq!(d.manual_wheel_force_n(7.0, 0.0), cap.max_force_n);
        assert_eq!(d.manual_wheel_force_n(f64::NAN, 0.0), 0.0);
    }
}
