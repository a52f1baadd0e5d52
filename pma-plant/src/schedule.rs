//! Timetable and drive profile (§2.2, DESIGN §6).
//!
//! * **Capability**: a fast kinematic model of the train for planning: wheel
//!   force `min(F_adh, η P / v)` with `P` the engines' full-load power at rated
//!   speed minus PTO and aux generator, plus the MGs' continuous power (limited
//!   by the battery current at nominal voltage minus the auxiliaries), times a
//!   planning margin of 0.9 (so that the real train, with converter and gear
//!   shifts, can follow); resistances of eq. (1); mass `m(1 + θ) · 1.03` (3 %
//!   for the engine/MG shafts reflected in the lower gears).
//! * **Timetable**: one per track for every strategy. A stop's `run_time_s`
//!   if given, otherwise the conventional train's technical minimum (full
//!   acceleration, line speed, −1 m/s² comfort braking) × (1 + supplement).
//! * **Drive profile**: per sequence the lowest cruise speed that keeps the
//!   scheduled running time, found by bisection (40 halvings of the speed
//!   interval) on the kinematic profile: full acceleration, cruise, braking
//!   either at the comfort limit (conventional; never above what
//!   [`FRICTION_BRAKE_PLANNING_FRACTION`] of the vehicle's friction-brake
//!   force and the resistances give) or at the constant maximum MG
//!   brake power (hybrid, capped at the comfort limit at low speed; where even
//!   the speed limit as cruise speed cannot keep the time with that power, the
//!   brake power of that sequence is raised by bisection just enough). The
//!   profile is computed on a 2 m grid of positions, forward pass (traction
//!   limit) and backward pass (braking), and keeps [`LIMIT_MARGIN_MPS`] below
//!   every speed limit.

use crate::bisection::bisect;
use crate::config::TrainConfig;
use crate::track::Track;
use crate::vehicle::{VehicleConfig, GRAVITY_MPS2};

/// The profile stays this far below each speed limit, m/s.
pub const LIMIT_MARGIN_MPS: f64 = 0.15;
/// Grid spacing of the profile, m.
pub const PROFILE_DX_M: f64 = 2.0;
/// Planning margin on the drive power.
pub const PLANNING_POWER_FRACTION: f64 = 0.9;
/// Comfort deceleration limit, m/s² (§2.2).
pub const COMFORT_DECEL_MPS2: f64 = 1.0;
/// Least deceleration the planner assumes while braking, m/s².
const MIN_PLANNED_DECEL_MPS2: f64 = 0.05;
/// Share of the vehicle's largest friction-brake force the conventional
/// braking plans with (the rest is the driver's room to catch up a lag).
pub const FRICTION_BRAKE_PLANNING_FRACTION: f64 = 0.9;

/// How the drive strategy brakes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BrakingStyle {
    /// Conventional train: constant deceleration (1.0 m/s²), by the
    /// friction brakes alone, so never more than
    /// [`FRICTION_BRAKE_PLANNING_FRACTION`] of their largest force
    /// (`max_friction_brake_force_n`) plus the resistances can give.
    Comfort {
        /// Deceleration, m/s², `> 0`.
        decel_mps2: f64,
    },
    /// Hybrid: constant brake power at the gearbox inputs (the MGs' total
    /// maximum generator power), capped at the comfort deceleration.
    ConstantPower {
        /// Brake power at the gearbox inputs, W, `> 0`.
        power_w: f64,
    },
}

impl BrakingStyle {
    /// The conventional style, −1 m/s².
    pub fn comfort() -> Self {
        BrakingStyle::Comfort {
            decel_mps2: COMFORT_DECEL_MPS2,
        }
    }

    /// The hybrid style for a configuration: the sum over the MGs of their
    /// maximum (overload) generator power, each capped by what its battery can
    /// take (charge current limit at the 50 % OCV plus the auxiliaries, divided
    /// by an MG efficiency of 0.94); the comfort style if there is no MG.
    pub fn for_train(cfg: &TrainConfig) -> Self {
        let aux = if cfg.batteries.is_empty() {
            0.0
        } else {
            cfg.auxiliaries.electric_power_w / cfg.batteries.len() as f64
        };
        let mut p = 0.0;
        for u in &cfg.units {
            if let (Some(m), Some(b)) = (&u.motor_generator, u.battery) {
                let bat = &cfg.batteries[b];
                let users = cfg
                    .units
                    .iter()
                    .filter(|v| v.battery == Some(b))
                    .count()
                    .max(1) as f64;
                let p_bat = (bat.max_charge_current_a * bat.ocv_v(0.5) + aux) / users / 0.94;
                p += (m.rated_power_w * m.overload_factor).min(p_bat);
            }
        }
        if p > 0.0 {
            BrakingStyle::ConstantPower { power_w: p }
        } else {
            Self::comfort()
        }
    }
}

/// Planning model of the train's traction (module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct Capability {
    /// Vehicle parameters.
    pub vehicle: VehicleConfig,
    /// Planning mass, kg.
    pub mass_kg: f64,
    /// Wheel power available for traction, W.
    pub wheel_power_w: f64,
    /// Adhesion limit, N.
    pub max_force_n: f64,
    /// Driveline efficiency (gearbox × differential).
    pub driveline_efficiency: f64,
}

impl Capability {
    /// From a configuration, with the MGs at `mg_power_fraction` of their
    /// continuous rating. With 0 it is the configuration's conventional
    /// train: engines only, carrying the electric auxiliaries through a
    /// generator (η = `generator_efficiency`), so a hybrid and the diesel with
    /// the same engines get the same timetable.
    pub fn from_config(cfg: &TrainConfig, mg_power_fraction: f64) -> Self {
        let mut p_in = 0.0;
        let nbat_users = |b: usize| {
            cfg.units
                .iter()
                .filter(|u| u.battery == Some(b))
                .count()
                .max(1) as f64
        };
        let aux_per_battery = if cfg.batteries.is_empty() {
            0.0
        } else {
            cfg.auxiliaries.electric_power_w / cfg.batteries.len() as f64
        };
        let gens = cfg.units.iter().filter(|u| u.aux_generator).count().max(1) as f64;
        let engines = cfg
            .units
            .iter()
            .filter(|u| u.engine.is_some())
            .count()
            .max(1) as f64;
        let mut eta = 1.0;
        for u in &cfg.units {
            eta = u.gearbox.efficiency * cfg.vehicle.differential_efficiency;
            if let Some(e) = &u.engine {
                let w = e.rated_speed_radps;
                let mut p = e.full_load_power_w(w) - u.pto.power_w(w);
                if u.aux_generator {
                    p -= cfg.auxiliaries.electric_power_w
                        / gens
                        / cfg.auxiliaries.generator_efficiency;
                } else if mg_power_fraction <= 0.0 {
                    // the conventional train of a hybrid: pure ICE, the MGs
                    // generate the auxiliaries from the engines (§4.2 Pure ICE)
                    p -= cfg.auxiliaries.electric_power_w
                        / engines
                        / cfg.auxiliaries.generator_efficiency;
                }
                p_in += p.max(0.0);
            }
            if let (Some(m), Some(b)) = (&u.motor_generator, u.battery) {
                let bat = &cfg.batteries[b];
                let u_nom = bat.ocv_v(0.5);
                let p_bat = (bat.max_discharge_current_a * u_nom - aux_per_battery).max(0.0)
                    / nbat_users(b)
                    * 0.94;
                p_in += (m.rated_power_w * mg_power_fraction).min(p_bat);
            }
        }
        Capability {
            vehicle: cfg.vehicle.clone(),
            mass_kg: cfg.vehicle.equivalent_mass_kg() * 1.03,
            wheel_power_w: p_in * eta * PLANNING_POWER_FRACTION,
            max_force_n: cfg.vehicle.max_tractive_force_n,
            driveline_efficiency: eta,
        }
    }

    /// Largest wheel force at a speed, N.
    #[inline]
    pub fn max_force_n(&self, speed_mps: f64) -> f64 {
        if speed_mps <= 0.0 {
            self.max_force_n
        } else {
            self.max_force_n.min(self.wheel_power_w / speed_mps)
        }
    }

    /// Largest acceleration at a speed on a grade, m/s² (may be negative).
    #[inline]
    pub fn max_accel_mps2(&self, speed_mps: f64, grade_rad: f64) -> f64 {
        (self.max_force_n(speed_mps) - self.vehicle.resistance_n(speed_mps, grade_rad))
            / self.mass_kg
    }

    /// Planned deceleration magnitude at a speed on a grade, m/s².
    #[inline]
    pub fn decel_mps2(&self, style: BrakingStyle, speed_mps: f64, grade_rad: f64) -> f64 {
        let v =
            self.vehicle.rolling_resistance_n(grade_rad) + self.vehicle.grade_force_n(grade_rad);
        self.decel_with_mps2(style, speed_mps, v)
    }

    /// [`Capability::decel_mps2`] with the speed-independent resistance
    /// (rolling + grade, N) given.
    #[inline]
    pub fn decel_with_mps2(&self, style: BrakingStyle, speed_mps: f64, res0_n: f64) -> f64 {
        match style {
            BrakingStyle::Comfort { decel_mps2 } => {
                let f = FRICTION_BRAKE_PLANNING_FRACTION * self.vehicle.max_friction_brake_force_n
                    + res0_n
                    + self.vehicle.drag_n(speed_mps);
                decel_mps2.min((f / self.mass_kg).max(MIN_PLANNED_DECEL_MPS2))
            }
            BrakingStyle::ConstantPower { power_w } => {
                let v = speed_mps.max(0.1);
                let f = power_w / (self.driveline_efficiency * v) + res0_n + self.vehicle.drag_n(v);
                (f / self.mass_kg).clamp(MIN_PLANNED_DECEL_MPS2, COMFORT_DECEL_MPS2)
            }
        }
    }

    /// Driving resistance, N.
    #[inline]
    pub fn resistance_n(&self, speed_mps: f64, grade_rad: f64) -> f64 {
        self.vehicle.resistance_n(speed_mps, grade_rad)
    }
}

/// One sequence: from one stop to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct Sequence {
    /// Index of the departure stop.
    pub from_stop: usize,
    /// Departure position, m.
    pub start_m: f64,
    /// Arrival position, m.
    pub end_m: f64,
    /// Dwell at the departure stop before this sequence, s.
    pub dwell_before_s: f64,
    /// Conventional technical minimum running time, s.
    pub technical_minimum_s: f64,
    /// Scheduled running time, s.
    pub run_time_s: f64,
}

/// The timetable of a track (one for every strategy).
#[derive(Clone, Debug, PartialEq)]
pub struct Timetable {
    /// Sequences in journey order.
    pub sequences: Vec<Sequence>,
}

impl Timetable {
    /// The timetable of `track`, with technical minimum running times of the
    /// conventional train described by `conventional` (see the module doc).
    pub fn new(track: &Track, conventional: &Capability) -> Timetable {
        let mut seqs = Vec::new();
        let mut buf = ProfileBuf::default();
        for k in 0..track.stops.len() - 1 {
            let (a, b) = (&track.stops[k], &track.stops[k + 1]);
            buf.prepare(track, conventional, a.position_m, b.position_m);
            let vmax = buf.max_ceiling();
            let tmin = buf.run(conventional, BrakingStyle::comfort(), vmax);
            let rt = b
                .run_time_s
                .unwrap_or(tmin * (1.0 + track.running_time_supplement));
            seqs.push(Sequence {
                from_stop: k,
                start_m: a.position_m,
                end_m: b.position_m,
                dwell_before_s: a.dwell_s,
                technical_minimum_s: tmin,
                run_time_s: rt,
            });
        }
        Timetable { sequences: seqs }
    }

    /// The timetable for a track from the conventional train of `cfg`
    /// ([`Capability::from_config`] with the MGs at 0: its engines alone,
    /// carrying PTO and auxiliaries), the same for `vt642-hybrid`,
    /// `vt642-shared-battery` and `vt642-diesel`.
    pub fn for_track(track: &Track, cfg: &TrainConfig) -> Timetable {
        Timetable::new(track, &Capability::from_config(cfg, 0.0))
    }

    /// Total scheduled running time, s (without dwells).
    pub fn running_time_s(&self) -> f64 {
        self.sequences.iter().map(|s| s.run_time_s).sum()
    }

    /// Total scheduled journey time: running times plus the dwells between
    /// departure and final arrival, s.
    pub fn journey_time_s(&self) -> f64 {
        self.sequences
            .iter()
            .map(|s| s.run_time_s + s.dwell_before_s)
            .sum()
    }
}

/// Working buffers of the profile computation (reused over the bisection).
///
/// The forward pass (traction limit) depends on the cruise speed only, the
/// backward pass (braking envelope) on the braking style only: each
/// bisection recomputes just the pass its variable changes.
#[derive(Clone, Debug, Default)]
struct ProfileBuf {
    start_m: f64,
    dx: f64,
    res0: Vec<f64>,
    limit: Vec<f64>,
    /// Forward pass, m/s.
    vf: Vec<f64>,
    /// Profile: the lower of both passes, m/s.
    v: Vec<f64>,
    /// Backward pass, m/s.
    vb: Vec<f64>,
}

impl ProfileBuf {
    fn prepare(&mut self, track: &Track, cap: &Capability, start_m: f64, end_m: f64) {
        let len = end_m - start_m;
        let n = ((len / PROFILE_DX_M).ceil() as usize).max(2);
        self.dx = len / n as f64;
        self.start_m = start_m;
        self.res0.clear();
        self.limit.clear();
        // the track's lookups through one cache per argument (the same
        // values), the resistance computed again only when the grade changes
        let mut grade_cache = crate::track::SegmentCache::default();
        let mut limit_caches = [crate::track::SegmentCache::default(); 3];
        let mut last_res0: Option<(u64, f64)> = None;
        for k in 0..=n {
            let x = start_m + k as f64 * self.dx;
            // speed-independent resistance (rolling + grade), N, once per point
            let g = track.grade_rad_cached(x, &mut grade_cache);
            let res0 = match last_res0 {
                Some((bits, r)) if bits == g.to_bits() => r,
                _ => {
                    let r = cap.vehicle.rolling_resistance_n(g) + cap.vehicle.grade_force_n(g);
                    last_res0 = Some((g.to_bits(), r));
                    r
                }
            };
            self.res0.push(res0);
            let [c0, c1, c2] = &mut limit_caches;
            let l = track
                .speed_limit_mps_cached(x - self.dx, c0)
                .min(track.speed_limit_mps_cached(x, c1))
                .min(track.speed_limit_mps_cached(x + self.dx, c2));
            self.limit.push((l - LIMIT_MARGIN_MPS).max(0.1));
        }
        self.vf.resize(n + 1, 0.0);
        self.v.resize(n + 1, 0.0);
        self.vb.resize(n + 1, 0.0);
    }

    fn max_ceiling(&self) -> f64 {
        self.limit.iter().copied().fold(0.0, f64::max)
    }

    /// Forward pass (full traction, capped at `cruise` and the limits) into `self.vf`.
    fn forward(&mut self, cap: &Capability, cruise: f64) {
        let n = self.vf.len() - 1;
        let dx = self.dx;
        let vf = &mut self.vf[..=n];
        let res0 = &self.res0[..=n];
        let limit = &self.limit[..=n];
        // one step of the pass from speed `vk` at point `k` under the cap `cap_v`
        let step = |k: usize, vk: f64, cap_v: f64| {
            let a = (cap.max_force_n(vk) - res0[k] - cap.vehicle.drag_n(vk)) / cap.mass_kg;
            let v2 = (vk * vk + 2.0 * a * dx).max(0.0);
            v2.sqrt().min(cap_v)
        };
        vf[0] = 0.0;
        let mut k = 0;
        while k < n {
            let cap_v = cruise.min(limit[k + 1]);
            let next = step(k, vf[k], cap_v);
            vf[k + 1] = next;
            k += 1;
            if next.to_bits() == cap_v.to_bits() {
                // At the cap: while the cap stays the same and the train reaches
                // it again, every step starts from that same speed, so the steps
                // do not wait for each other (the same operations on the same
                // values as the general step, hence the same bits).
                while k < n {
                    let cap_k = cruise.min(limit[k + 1]);
                    if cap_k.to_bits() != next.to_bits() {
                        break;
                    }
                    let v = step(k, next, cap_k);
                    vf[k + 1] = v;
                    k += 1;
                    if v.to_bits() != next.to_bits() {
                        break;
                    }
                }
            }
        }
    }

    /// Backward pass (braking `style` into the stop, capped at the limits) into `self.vb`.
    fn backward(&mut self, cap: &Capability, style: BrakingStyle) {
        let n = self.vb.len() - 1;
        let dx = self.dx;
        let vb = &mut self.vb[..=n];
        let res0 = &self.res0[..=n];
        let limit = &self.limit[..=n];
        vb[n] = 0.0;
        for k in (0..n).rev() {
            let vn = vb[k + 1];
            let b = cap.decel_with_mps2(style, vn, res0[k + 1]);
            vb[k] = (vn * vn + 2.0 * b * dx).sqrt().min(limit[k]);
        }
    }

    /// The profile from the present forward and backward passes into
    /// `self.v`, returns its running time, s.
    fn combine(&mut self) -> f64 {
        let n = self.v.len() - 1;
        let dx = self.dx;
        let v = &mut self.v[..=n];
        let vf = &self.vf[..=n];
        let vb = &self.vb[..=n];
        for k in 0..n {
            v[k] = if vb[k] < vf[k] { vb[k] } else { vf[k] };
        }
        v[n] = 0.0;
        let mut t = 0.0;
        for k in 0..n {
            let vm = 0.5 * (v[k] + v[k + 1]);
            t += dx / vm.max(1e-3);
        }
        t
    }

    /// Computes the profile for a cruise speed into `self.v`, returns its running time, s.
    fn run(&mut self, cap: &Capability, style: BrakingStyle, cruise: f64) -> f64 {
        self.forward(cap, cruise);
        self.backward(cap, style);
        self.combine()
    }
}

/// Target speed over position for every sequence, with the cruise speeds.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveProfile {
    /// Per sequence.
    pub sequences: Vec<SequenceProfile>,
}

/// The profile of one sequence.
#[derive(Clone, Debug, PartialEq)]
pub struct SequenceProfile {
    /// Departure position, m.
    pub start_m: f64,
    /// Arrival position, m.
    pub end_m: f64,
    /// Grid spacing, m.
    pub dx_m: f64,
    /// Target speed at `start_m + k dx_m`, m/s.
    pub speed_mps: Vec<f64>,
    /// Braking envelope alone (backward pass from the stop and the limits) at
    /// the grid points, m/s: the target may be raised up to it, never above.
    pub brake_curve_mps: Vec<f64>,
    /// Planned time since departure at the grid points, s.
    pub time_s: Vec<f64>,
    /// Cruise speed chosen, m/s.
    pub cruise_mps: f64,
    /// Braking of this sequence: the style given, or for constant power the
    /// raised power when the given one cannot keep the schedule even at the
    /// speed limit.
    pub braking: BrakingStyle,
    /// Running time of the profile, s.
    pub planned_time_s: f64,
    /// Scheduled running time, s.
    pub scheduled_time_s: f64,
    /// False when even the fastest profile misses the schedule (then the
    /// fastest is used).
    pub feasible: bool,
}

impl SequenceProfile {
    /// Target speed and its slope dv/dx at a position (linear on the grid).
    #[inline]
    pub fn target_at(&self, position_m: f64) -> (f64, f64) {
        let n = self.speed_mps.len() - 1;
        let s = ((position_m - self.start_m) / self.dx_m).max(0.0);
        let k = (s as usize).min(n - 1);
        let w = (s - k as f64).clamp(0.0, 1.0);
        let (v0, v1) = (self.speed_mps[k], self.speed_mps[k + 1]);
        (v0 + (v1 - v0) * w, (v1 - v0) / self.dx_m)
    }

    /// Braking envelope and planned time since departure at a position.
    #[inline]
    pub fn envelope_and_time_at(&self, position_m: f64) -> (f64, f64) {
        let n = self.speed_mps.len() - 1;
        let s = ((position_m - self.start_m) / self.dx_m).max(0.0);
        let k = (s as usize).min(n - 1);
        let w = (s - k as f64).clamp(0.0, 1.0);
        let b =
            self.brake_curve_mps[k] + (self.brake_curve_mps[k + 1] - self.brake_curve_mps[k]) * w;
        let t = self.time_s[k] + (self.time_s[k + 1] - self.time_s[k]) * w;
        (b, t)
    }
}

impl DriveProfile {
    /// The profile for `track` and `timetable` with the planning model `cap`
    /// of the train that drives it and its braking style (module doc).
    pub fn new(
        track: &Track,
        timetable: &Timetable,
        cap: &Capability,
        style: BrakingStyle,
    ) -> DriveProfile {
        let mut buf = ProfileBuf::default();
        let mut out = Vec::with_capacity(timetable.sequences.len());
        for s in &timetable.sequences {
            buf.prepare(track, cap, s.start_m, s.end_m);
            let vmax = buf.max_ceiling();
            let mut style = style;
            let mut t_fast = buf.run(cap, style, vmax);
            if t_fast > s.run_time_s {
                if let BrakingStyle::ConstantPower { power_w } = style {
                    // constant-power braking cannot keep this sequence's time even at
                    // the limit: raise the brake power (bisection) just enough
                    // the forward pass (cruise at the limit) stays in `buf`
                    let hi = bisect(power_w, 20.0 * power_w, 40, |p| {
                        buf.backward(cap, BrakingStyle::ConstantPower { power_w: p });
                        buf.combine() > s.run_time_s
                    });
                    style = BrakingStyle::ConstantPower { power_w: hi };
                    buf.backward(cap, style);
                    t_fast = buf.combine();
                }
            }
            let (cruise, feasible) = if t_fast > s.run_time_s * (1.0 + 1e-9) {
                (vmax, false)
            } else {
                // the backward pass (braking `style`) stays in `buf`
                let hi = bisect(0.5_f64.min(vmax), vmax, 40, |v| {
                    buf.forward(cap, v);
                    buf.combine() > s.run_time_s
                });
                (hi, true)
            };
            // backward pass of `style` still in `buf`
            buf.forward(cap, cruise);
            let t = buf.combine();
            let mut time = Vec::with_capacity(buf.v.len());
            let mut acc = 0.0;
            time.push(0.0);
            for k in 0..buf.v.len() - 1 {
                acc += buf.dx / (0.5 * (buf.v[k] + buf.v[k + 1])).max(1e-3);
                time.push(acc);
            }
            out.push(SequenceProfile {
                start_m: s.start_m,
                end_m: s.end_m,
                dx_m: buf.dx,
                speed_mps: buf.v.clone(),
                brake_curve_mps: buf.vb.clone(),
                time_s: time,
                cruise_mps: cruise,
                braking: style,
                planned_time_s: t,
                scheduled_time_s: s.run_time_s,
                feasible,
            });
        }
        DriveProfile { sequences: out }
    }
}

/// `m g`, N, of a vehicle (helper for holding forces).
pub fn weight_n(vehicle: &VehicleConfig) -> f64 {
    vehicle.mass_kg * GRAVITY_MPS2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_timetable_for_hybrid_and_diesel() {
        let track = Track::embedded("staudenbahn").unwrap();
        let d = Timetable::for_track(&track, &TrainConfig::preset("vt642-diesel").unwrap());
        let h = Timetable::for_track(&track, &TrainConfig::preset("vt642-hybrid").unwrap());
        let s = Timetable::for_track(
            &track,
            &TrainConfig::preset("vt642-shared-battery").unwrap(),
        );
        assert_eq!(d, h);
        assert_eq!(d, s);
        assert_eq!(d.sequences.len(), 20);
        // supplement 7 % on the technical minimum; dwells in the journey time
        for q in &d.sequences {
            assert!((q.run_time_s - 1.07 * q.technical_minimum_s).abs() < 1e-9);
        }
        let dwell: f64 = d.sequences.iter().map(|q| q.dwell_before_s).sum();
        assert_eq!(dwell, 18.0 * 30.0 + 300.0);
    }

    #[test]
    fn profile_keeps_the_schedule_and_the_limits() {
        let track = Track::embedded("staudenbahn-oneway").unwrap();
        let cfg = TrainConfig::preset("vt642-hybrid").unwrap();
        let tt = Timetable::for_track(&track, &cfg);
        let cap = Capability::from_config(&cfg, 1.0);
        for style in [BrakingStyle::comfort(), BrakingStyle::for_train(&cfg)] {
            let p = DriveProfile::new(&track, &tt, &cap, style);
            for (sp, sq) in p.sequences.iter().zip(tt.sequences.iter()) {
                assert!(sp.feasible);
                assert!(sp.planned_time_s <= sq.run_time_s * (1.0 + 1e-9));
                assert!(
                    sp.planned_time_s > 0.99 * sq.run_time_s,
                    "lowest cruise just keeps the time"
                );
                for (k, v) in sp.speed_mps.iter().enumerate() {
                    let x = sp.start_m + k as f64 * sp.dx_m;
                    assert!(*v <= track.speed_limit_mps(x) - LIMIT_MARGIN_MPS + 1e-9);
                }
                assert_eq!(*sp.speed_mps.last().unwrap(), 0.0);
            }
        }
        // constant-power braking brakes earlier, hence cruises faster
        let c = DriveProfile::new(&track, &tt, &cap, BrakingStyle::comfort());
        let h = DriveProfile::new(&track, &tt, &cap, BrakingStyle::for_train(&cfg));
        assert!(h.sequences[1].cruise_mps > c.sequences[1].cruise_mps);
    }
}
