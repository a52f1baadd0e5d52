//! The route-aware PMA (`pma-route`): a bounded preview of the route ahead
//! from the ECU's route database and the planning law that turns it into a
//! SOC target along the route, handed to the SOC control (the charge
//! trigger's SOC_Trg) and, optionally, to the Ω optimisation (a SOC feedback
//! on ϱ). Everything else is the publication's PMA.
//!
//! # The preview ([`RoutePreview`])
//! Fixed-size arrays with counts, distances measured from the position at
//! which the route database produced the preview (the controller integrates
//! its own odometer `s += v·Ts` from there, so the 10 ms [`crate::signals::Inputs`]
//! frame stays as it is): up to [`PREVIEW_POINTS`] profile points (distance
//! ahead, m, ascending from 0; altitude, m; speed limit from that point on,
//! m/s) and up to [`PREVIEW_HALTS`] halts (distance ahead, m, ascending, all
//! within the profile). It arrives at a low rate (the host sends one a
//! second) through [`crate::Pma::update_route`], never in the step frame.
//!
//! # Sanitising ([`RoutePreview::check`])
//! A preview with a count beyond its array, a non-finite value, distances
//! not strictly ascending, a first point not at 0, an altitude outside
//! ±[`ALTITUDE_LIMIT_M`], a speed limit outside `0..=`[`SPEED_LIMIT_MAX_MPS`]
//! or a halt outside the profile is refused with a [`PreviewError`] naming
//! the field and the rule: the plan is cleared ([`RouteStatus::Refused`])
//! and the controller runs on the fixed SOC_Trg, as the publication's PMA,
//! until a valid preview arrives. Nothing is clamped. A plan the train has
//! driven past (odometer beyond the last point) expires the same way
//! ([`RouteStatus::Expired`]).
//!
//! # The planning law ([`RoutePlan`])
//! Per profile interval `i` (from point `i` to `i+1`, length `Δs`, altitude
//! change `Δh`, speed limit `v_i`), with the vehicle mass `m`, the driving
//! resistance `F_res(v)` of eq. (1) on the level, and the recuperation
//! chain's efficiency `η = Pe_Rec^mean / P_b` (battery intake per brake
//! power, the calibration's):
//! * a descent returns `R_i = max(0, η·min(m·g·(−Δh) − F_res(v_i)·Δs,
//!   P_b·t) − Pe_AUX·t)` to the battery over its time `t = Δs/v_i` (the
//!   potential energy the resistance does not consume, through the chain
//!   without the auxiliaries, `η = (Pe_Rec^mean + Pe_AUX)/P_b`, less the
//!   auxiliaries' present draw `Pe_AUX`; with `descent_drain`, below, a
//!   braking descent's `R_i` may be negative);
//! * a climb needs `C_i = m·g·Δh / η` from the battery if the battery is to
//!   carry it (the same chain backwards);
//! * the net of the interval is `n_i = R_i − C_i` (level: 0).
//!
//! The battery must arrive at point `i` with room for the largest surplus
//! the route ahead will return before it needs it again:
//! `M_i = max(0, n_i + M_{i+1})`, `M_last = 0` (nothing planned beyond the
//! horizon).
//!
//! **The braking into the last stop.** When the preview ends at the last
//! stop (its last halt at its last point), the braking into it returns the
//! kinetic energy `K = η·½·k_rot·m·v²` at the limit `v` of the last
//! interval. Before a level or climbing approach the battery spends such a
//! return anyway (pure-electric cruising pulls the SOC to the trigger's
//! threshold, which SOC_Rec^calc lowers by the braking from the present
//! speed), but over a braking descent (`m·g·(−Δh) > F_res(v)·Δs`: the
//! train brakes to hold the limit and draws nothing) nothing spends it, and
//! the SOC would end the line that much high. So `K` is carried back from
//! the last point over the braking descents before it, `K_i = K` while
//! every interval from `i` to the last stop is a braking descent, else 0.
//! Kinetic energy at the other halts is not in the plan: after each, a
//! launch and a cruise follow, and SOC_Rec^calc (eq. 32) covers it.
//!
//! The SOC target at point `i` is
//! `SOC_plan,i = SOC_Trg − (M_i + K_i) / E_BAT^100`, no lower than
//! `soc_min + soc_trigger_band` (the window's floor with the trigger's band,
//! so the trigger never asks for a SOC the window forbids). Between points
//! the target is interpolated linearly on the odometer. The target at each
//! coming halt ([`RoutePlan::halt_targets`]) is the plan at that distance:
//! the SOC target per sequence. The charge trigger gets the target with
//! its kinetic part `K_i/E_BAT^100` ([`RoutePlan::kinetic`]) and subtracts
//! only what SOC_Rec^calc predicts beyond it (`crate::soc_control`), so the
//! final braking is counted once: by the plan where it holds room for it,
//! by SOC_Rec^calc elsewhere.
//! On a level line every `n_i = 0` and no interval is a braking descent, so
//! the plan is SOC_Trg everywhere and `pma-route` without departures is the
//! publication's PMA.
//!
//! **Storing ahead of climbs** (`store_for_climbs`, off in
//! [`RouteConfig::PLAN_ONLY`]). `M_i` never goes below 0, so the plan
//! never asks for more than SOC_Trg: the battery arrives at a climb it is to
//! carry at SOC_Trg at most. The switch lets the recursion go negative, to
//! the need of the route ahead, the symmetric counterpart of `M_i`:
//! `N_i = max(0, C_i − R_i + N_{i+1})`, `N_last = 0`, the largest deficit
//! the route ahead draws from the battery before it returns energy (a
//! descent before the climb returns some of it, so less is charged for it),
//! limited by the headroom `H = (SOC_ceil − SOC_Trg)·E_BAT^100` to
//! `SOC_ceil = soc_max − soc_trigger_band`. One recursion does both:
//! `S_i = max(−H, n_i + S_{i+1})`, `S_last = 0` (with the switch off the
//! bound is 0, `S_i = M_i`); the target is `SOC_Trg − (S_i + K_i)/E_BAT^100`
//! (no lower than the floor; no higher than `SOC_ceil`, since `S_i ≥ −H`).
//! Where the surplus ahead comes first `S_i = M_i` as before; where the need
//! comes first `S_i = −N_i`, so the battery arrives at a climb with its
//! energy and reaches the summit at SOC_Trg (a summit with a longer descent
//! after it: `S_i = M_i ≥ 0`, nothing is stored for its climb, the descent
//! refills it). On a level line the plan is SOC_Trg with the switch on too.
//!
//! **Charging on loaded climbs** (`charge_on_climbs`, off in
//! [`RouteConfig::PLAN_ONLY`]). Where the engines run coupled and loaded
//! whatever the battery does, a charge costs only their marginal fuel (the
//! Willans line's slope), while battery energy spent where the engines can
//! be declutched saves their whole fuel with the offset. So a *loaded*
//! climb, one whose traction at the limit `P_climb = (F_res(v) +
//! m·g·Δh/Δs)·v/(η_GR·η_Dif)` exceeds what the MGs move (P_b: they cannot
//! carry it alone), is planned as a source, not as a sink: with the switch
//! its net is `n_i = Q_i = max(0, η·min(P_b, P_spare)·t − Pe_AUX·t)` with
//! the engines' spare power `P_spare = engines_rated − P_climb` and the
//! interval's time `t = Δs/v` (instead of `−C_i`). The recursion `M_i`
//! carries `Q` back over the stretches before the climb, so the target is
//! lower there (the battery is spent pure-electric before the climb) and
//! rises along the climb, where the trigger charges at the loaded point
//! (the DP's pattern on the 18 cells: it charges on the climbs and spends on
//! the level). Climbs the MGs can carry are planned as before. No value is
//! tuned: P_b, η, the rated power and the driveline are the calibration's.
//!
//! **Engines carry the climbs** (`engines_carry_climbs`, off in
//! [`RouteConfig::PLAN_ONLY`]). A climb the MGs can carry (or any climb
//! without `charge_on_climbs`) is planned as a sink, `n_i = −C_i`: the battery is to carry its
//! potential energy, so on a summit line (a climb, then a longer descent)
//! the climb's `C` consumes the descent's `R` in `M_i = max(0, n_i +
//! M_{i+1})` and the plan asks for SOC_Trg at the foot of the climb. On a
//! level approach to it pure-electric cruising then pulls the SOC to the
//! trigger's threshold `SOC_Trg − SOC_Rec^calc − band` and the trigger
//! charges there, on the level, at the engines' part load, for the
//! battery to spend it again on the climb (measured on the summit line,
//! allgaeu-immenstadt-lindau: 79 s of charge, the MGs at −317 kW on
//! average, on the 7.2 km level approach, where the DP spends the descent's
//! return pure-electric and charges 4 s). The switch plans such a climb as carried by the engines, net
//! 0 like the level (`n_i = 0` instead of `−C_i`): the surplus of the
//! descent after it is held from before the climb, so the battery spends it
//! at the low power of the level approach, and the trigger charges on the
//! climb, where the engines run coupled and loaded, if the SOC reaches its
//! threshold there (without `charge_on_climbs` a loaded climb is net 0
//! too). A climb with no descent after it plans as before
//! (`M_i = 0` either way), a descent before a climb too (its return is
//! held before the descent), and a level line is unchanged. Loaded climbs
//! with `charge_on_climbs` stay sources. No value is tuned.
//!
//! **The auxiliaries on braking descents** (`descent_drain`, off in
//! [`RouteConfig::PLAN_ONLY`]). On a braking descent whose return is below
//! the auxiliaries' draw (`η·brake < Pe_AUX·t`: a long, mild descent held
//! at the limit) the battery carries the difference: the train brakes, so
//! the charge trigger, which charges only while cruising, is idle, and the
//! SOC falls the whole way down (measured on allgaeu-immenstadt-lindau's
//! last 21 km into Lindau at 93 km/h: −1.2 SOC points from 0.517 to 0.505
//! before the final braking). Without the switch such an interval counts
//! 0, so the plan asks for the room of the whole final braking `K` at the
//! top of the descent and the SOC ends the line low. With it, `R_i` keeps
//! its negative value, and over the braking descents before the last stop
//! the final braking's return refills it first: `K_i = K_{i+1} + R_i`
//! while that stays ≥ 0 (the interval then counts 0 in `M_i`); what `K`
//! cannot refill is the interval's need (`K_i = 0`, `n_i = K_{i+1} +
//! R_i`). A descent the resistance outweighs (the train still draws
//! traction, the engines' cruising carries the auxiliaries) counts 0 as on
//! the level. No value is tuned.
//!
//! # Departures from Table 3 ([`RouteConfig`])
//! Each a named switch, off in [`RouteConfig::PLAN_ONLY`]:
//! * `charge_in_acceleration`: Charge mode (the engine charging the battery
//!   while it drives) is also feasible while accelerating, where the engines
//!   run near full load, and the charge trigger forces its charge there too
//!   where that leaves the traction as it is (not where the engines cannot
//!   carry the launch and the charge: one engine removed, a first-gear
//!   climb) (Table 3 allows Charge mode only while cruising);
//! * `no_forced_charge_floor`: the charge trigger no longer forces a charge
//!   of at least `charge_mode_min_power_w` while cruising; the SOC feedback
//!   on ϱ pulls the SOC to the plan instead;
//! * `no_halt_charging`: the trigger does not charge at halts (the window's
//!   discharge lock still does);
//! * `soc_feedback_gain` (> 0 on): Ω uses `ϱ·clamp(1 + k·(SOC − SOC_plan),
//!   `[`RHO_SCALE_MIN`]`, `[`RHO_SCALE_MAX`]`)`: above the plan the battery's
//!   energy is cheaper, below dearer;
//! * `no_launch_boost`: while accelerating with the engines coupled, the MGs
//!   discharge only for the power the engines cannot deliver (the upper end
//!   of the power vector's MG range is cut to the pure-ICE point, or to its
//!   lower end where the engines are at their limit); pure electric stays a
//!   candidate. The publication's Ω boosts launches from the battery (the
//!   battery saves the second engine's offset) and the trigger then
//!   recharges at part load while cruising; the DP does neither;
//! * `boost_above_plan` (with `no_launch_boost`): the boost is back while
//!   the SOC is more than this margin above the plan (0: as soon as it is
//!   above; ∞: never), so a surplus the plan did not foresee is spent;
//! * `charge_at_full_load`: the trigger's charge while accelerating (with
//!   `charge_in_acceleration`) runs the engines at full load, the MGs taking
//!   the rest (the Willans line's best efficiency), instead of Ω's choice
//!   above the forced minimum;
//! * `acceleration_rho_scale`: a factor on Ω's ϱ while accelerating (1:
//!   off);
//! * `stop_in_braking` (start/stop `always` only, and only while its SOC
//!   condition holds): the engines stop while braking; the MGs recuperate
//!   and the battery carries the auxiliaries. Table 3's braking keeps the
//!   engines as they are, so a cruising charge just before a braking left
//!   both engines idling through it (the DP may stop them too, so it stays the
//!   lower bound).
//! * `store_for_climbs`: the plan's recursion goes down to the need ahead of
//!   climbs (above), so the target rises above SOC_Trg before them.
//! * `charge_on_climbs`: a loaded climb is a source in the plan (above), so
//!   the target falls before it and the trigger charges on it.
//! * `engines_carry_climbs`: a climb that is not a source is net 0 in the
//!   plan (above), so a descent's surplus after it is held from before it.
//! * `descent_drain`: a braking descent returning less than the
//!   auxiliaries draw is a need in the plan (above), refilled first by the
//!   final braking.
//! * `leg_budget` (with `no_launch_boost`): the launch boost above the plan
//!   only from SOC the leg to the next halt cannot use. Pure-electric
//!   cruising pulls the SOC down to the trigger's threshold at cruising
//!   speed, about `SOC_plan − K(v)/E_BAT^100 − band` (`K(v)` the braking's
//!   return from the limit `v`), and the trigger refills below it from
//!   fuel. So whatever a boost spends is refilled at the trigger's price
//!   where the leg's pure-electric need `N = (F_res(v) + m·g·Δh/d +
//!   Pe_AUX/v)·d_rest/η` (the level resistance and the auxiliaries at the
//!   limit of the preview's first point, the leg's altitude change `Δh`
//!   over its length `d` spread evenly, `d_rest` the distance still to
//!   drive) is at least the SOC above that threshold, `(SOC − SOC_plan +
//!   K(v)/E + band)·E_BAT^100`: there the boost is cut as below the plan
//!   ([`RoutePlanner::leg_uses_surplus`]). On a short leg, or one that
//!   descends, the surplus stays free for the boost. No value is tuned.

use crate::minmax::{fmax, fmin};

/// Profile points of a preview.
pub const PREVIEW_POINTS: usize = 32;
/// Halts of a preview.
pub const PREVIEW_HALTS: usize = 8;
/// Largest altitude magnitude a preview may carry, m.
pub const ALTITUDE_LIMIT_M: f32 = 9_000.0;
/// Largest speed limit a preview may carry, m/s.
pub const SPEED_LIMIT_MAX_MPS: f32 = 100.0;
/// Largest distance ahead a preview may carry, m.
pub const DISTANCE_MAX_M: f32 = 1.0e6;
/// Bounds of the SOC feedback's factor on ϱ.
pub const RHO_SCALE_MIN: f32 = 0.25;
/// Upper bound of the SOC feedback's factor on ϱ.
pub const RHO_SCALE_MAX: f32 = 4.0;
/// Gravity, m/s².
const G_MPS2: f32 = 9.80665;

/// The route ahead, from the ECU's route database (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RoutePreview {
    /// Profile points in use.
    pub point_count: u8,
    /// Distance of each point ahead of where the preview was taken, m
    /// (strictly ascending, the first 0).
    pub point_distance_m: [f32; PREVIEW_POINTS],
    /// Altitude at each point, m.
    pub altitude_m: [f32; PREVIEW_POINTS],
    /// Speed limit from each point to the next, m/s.
    pub speed_limit_mps: [f32; PREVIEW_POINTS],
    /// Halts in use.
    pub halt_count: u8,
    /// Distance of each coming halt ahead, m (strictly ascending, within
    /// the profile).
    pub halt_distance_m: [f32; PREVIEW_HALTS],
}

impl Default for RoutePreview {
    fn default() -> Self {
        RoutePreview {
            point_count: 0,
            point_distance_m: [0.0; PREVIEW_POINTS],
            altitude_m: [0.0; PREVIEW_POINTS],
            speed_limit_mps: [0.0; PREVIEW_POINTS],
            halt_count: 0,
            halt_distance_m: [0.0; PREVIEW_HALTS],
        }
    }
}

/// The field of a preview that broke a rule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PreviewField {
    /// `point_count`.
    PointCount,
    /// `point_distance_m[i]`.
    PointDistance(u8),
    /// `altitude_m[i]`.
    Altitude(u8),
    /// `speed_limit_mps[i]`.
    SpeedLimit(u8),
    /// `halt_count`.
    HaltCount,
    /// `halt_distance_m[i]`.
    HaltDistance(u8),
}

/// The rule it broke.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum PreviewRule {
    /// Count beyond the array, or fewer than 2 points.
    Count,
    /// NaN or infinite.
    NotFinite,
    /// Not strictly ascending (or the first point not at 0).
    Unsorted,
    /// Outside its range.
    OutOfRange,
}

/// Why a preview was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PreviewError {
    /// The field.
    pub field: PreviewField,
    /// The rule.
    pub rule: PreviewRule,
}

impl core::fmt::Display for PreviewError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let rule = match self.rule {
            PreviewRule::Count => "count beyond the array (or fewer than 2 points)",
            PreviewRule::NotFinite => "not finite",
            PreviewRule::Unsorted => "not strictly ascending from 0",
            PreviewRule::OutOfRange => "out of range",
        };
        match self.field {
            PreviewField::PointCount => write!(f, "route preview point_count: {rule}"),
            PreviewField::PointDistance(i) => {
                write!(f, "route preview point_distance_m[{i}]: {rule}")
            }
            PreviewField::Altitude(i) => write!(f, "route preview altitude_m[{i}]: {rule}"),
            PreviewField::SpeedLimit(i) => write!(f, "route preview speed_limit_mps[{i}]: {rule}"),
            PreviewField::HaltCount => write!(f, "route preview halt_count: {rule}"),
            PreviewField::HaltDistance(i) => {
                write!(f, "route preview halt_distance_m[{i}]: {rule}")
            }
        }
    }
}

fn err(field: PreviewField, rule: PreviewRule) -> Result<(), PreviewError> {
    Err(PreviewError { field, rule })
}

impl RoutePreview {
    /// Checks every rule of the module docs.
    ///
    /// # Errors
    /// The first field that breaks a rule.
    pub fn check(&self) -> Result<(), PreviewError> {
        use PreviewField as F;
        use PreviewRule as R;
        let n = self.point_count as usize;
        if !(2..=PREVIEW_POINTS).contains(&n) {
            return err(F::PointCount, R::Count);
        }
        let mut i = 0;
        while i < n && i < PREVIEW_POINTS {
            let (d, h, v) = (
                self.point_distance_m[i],
                self.altitude_m[i],
                self.speed_limit_mps[i],
            );
            let k = i as u8;
            if !d.is_finite() {
                return err(F::PointDistance(k), R::NotFinite);
            }
            if (i == 0 && d != 0.0) || (i > 0 && d <= self.point_distance_m[i - 1]) {
                return err(F::PointDistance(k), R::Unsorted);
            }
            if d > DISTANCE_MAX_M {
                return err(F::PointDistance(k), R::OutOfRange);
            }
            if !h.is_finite() {
                return err(F::Altitude(k), R::NotFinite);
            }
            if h.abs() > ALTITUDE_LIMIT_M {
                return err(F::Altitude(k), R::OutOfRange);
            }
            if !v.is_finite() {
                return err(F::SpeedLimit(k), R::NotFinite);
            }
            if !(0.0..=SPEED_LIMIT_MAX_MPS).contains(&v) {
                return err(F::SpeedLimit(k), R::OutOfRange);
            }
            i += 1;
        }
        let nh = self.halt_count as usize;
        if nh > PREVIEW_HALTS {
            return err(F::HaltCount, R::Count);
        }
        // n is within 2..=PREVIEW_POINTS (checked above); the bound is
        // restated so that the index provably cannot panic
        let end = self.point_distance_m[(n - 1).min(PREVIEW_POINTS - 1)];
        let mut j = 0;
        while j < nh && j < PREVIEW_HALTS {
            let d = self.halt_distance_m[j];
            let k = j as u8;
            if !d.is_finite() {
                return err(F::HaltDistance(k), R::NotFinite);
            }
            if j > 0 && d <= self.halt_distance_m[j - 1] {
                return err(F::HaltDistance(k), R::Unsorted);
            }
            if !(0.0..=end).contains(&d) {
                return err(F::HaltDistance(k), R::OutOfRange);
            }
            j += 1;
        }
        Ok(())
    }
}

/// The departures from Table 3 and the SOC feedback (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RouteConfig {
    /// Charge mode also while accelerating.
    pub charge_in_acceleration: bool,
    /// No forced minimum charge power while the trigger is set.
    pub no_forced_charge_floor: bool,
    /// The trigger does not charge at halts.
    pub no_halt_charging: bool,
    /// Gain k of the SOC feedback on ϱ, 1/fraction (0: off).
    pub soc_feedback_gain: f32,
    /// No launch boost: while accelerating with the engines coupled, the
    /// MGs discharge only for the power the engines cannot deliver.
    pub no_launch_boost: bool,
    /// With `no_launch_boost`: the launch boost is back while the SOC is
    /// more than this above the plan, fraction (∞: never).
    pub boost_above_plan: f32,
    /// The trigger's charge while accelerating runs the engines at full
    /// load (the MGs take the rest), not at the forced minimum.
    pub charge_at_full_load: bool,
    /// Factor on ϱ while accelerating (1: off).
    pub acceleration_rho_scale: f32,
    /// With start/stop `always`: the engines stop while braking (Table 3
    /// keeps them as they are; the DP may stop them too).
    pub stop_in_braking: bool,
    /// The plan raises the target above SOC_Trg ahead of climbs, by the
    /// need `N_i` (module docs), up to `soc_max − soc_trigger_band`.
    pub store_for_climbs: bool,
    /// A loaded climb (gravity above the level resistance) is planned as a
    /// source, the engines charging at their loaded point, not as a sink
    /// the battery carries (module docs).
    pub charge_on_climbs: bool,
    /// A climb that is not planned as a source (`charge_on_climbs`) is
    /// planned as carried by the engines (net 0, like the level), not as a
    /// sink the battery carries, so the surplus of a descent after it is
    /// held from before it (module docs).
    pub engines_carry_climbs: bool,
    /// A braking descent whose return is below the auxiliaries' draw is
    /// planned as a need (the battery carries them while the train brakes
    /// and the trigger is idle), refilled first by the braking into the
    /// last stop where that follows it, not as 0 (module docs).
    pub descent_drain: bool,
    /// With `no_launch_boost`: the boost above the plan only where pure
    /// electric cruising to the next halt cannot use that SOC before the
    /// next braking ([`RoutePlanner::leg_uses_surplus`]).
    pub leg_budget: bool,
}

/// The switches of the planning law itself ([`RouteConfig::laws`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PlanLaws {
    /// [`RouteConfig::store_for_climbs`].
    pub store_for_climbs: bool,
    /// [`RouteConfig::charge_on_climbs`].
    pub charge_on_climbs: bool,
    /// [`RouteConfig::engines_carry_climbs`].
    pub engines_carry_climbs: bool,
    /// [`RouteConfig::descent_drain`].
    pub descent_drain: bool,
}

impl RouteConfig {
    /// The planning law's switches.
    pub fn laws(&self) -> PlanLaws {
        PlanLaws {
            store_for_climbs: self.store_for_climbs,
            charge_on_climbs: self.charge_on_climbs,
            engines_carry_climbs: self.engines_carry_climbs,
            descent_drain: self.descent_drain,
        }
    }

    /// The plan only: every departure off, no feedback.
    pub const PLAN_ONLY: RouteConfig = RouteConfig {
        charge_in_acceleration: false,
        no_forced_charge_floor: false,
        no_halt_charging: false,
        soc_feedback_gain: 0.0,
        no_launch_boost: false,
        boost_above_plan: f32::INFINITY,
        charge_at_full_load: false,
        acceleration_rho_scale: 1.0,
        stop_in_braking: false,
        store_for_climbs: false,
        charge_on_climbs: false,
        engines_carry_climbs: false,
        descent_drain: false,
        leg_budget: false,
    };
}

/// The planner's state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum RouteStatus {
    /// No preview received yet: fixed SOC_Trg.
    #[default]
    NoPreview,
    /// A valid plan in use.
    Planned,
    /// The last preview was refused: fixed SOC_Trg.
    Refused(PreviewError),
    /// The train drove past the plan's last point: fixed SOC_Trg.
    Expired,
}

/// What the planning law needs of the vehicle (from the parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanModel {
    /// Vehicle mass m, kg.
    pub mass_kg: f32,
    /// Rolling resistance, N.
    pub rolling_n: f32,
    /// Aerodynamic coefficient, N/(m/s)².
    pub aero_n_per_mps2: f32,
    /// Pe_Rec^mean, W: the battery's intake at P_b net of the calibration's
    /// auxiliaries.
    pub recuperation_mean_w: f32,
    /// The MGs' brake power P_b, W: the most the chain moves per second.
    pub chain_power_w: f32,
    /// E_BAT^100 of all batteries, J.
    pub energy_100_j: f32,
    /// SOC_Trg, fraction.
    pub soc_target: f32,
    /// Lowest planned SOC (soc_min + trigger band), fraction.
    pub soc_floor: f32,
    /// Highest planned SOC with `store_for_climbs` (soc_max − trigger
    /// band), fraction.
    pub soc_ceiling: f32,
    /// Effective mass k_rot·m (with the rotating masses), kg.
    pub effective_mass_kg: f32,
    /// The engines' rated power together, W (`charge_on_climbs`).
    pub engines_rated_w: f32,
    /// Gearbox and differential efficiency η_GR·η_Dif, - (`charge_on_climbs`).
    pub driveline_efficiency: f32,
}

impl PlanModel {
    /// From the parameters.
    pub fn new(p: &crate::params::ValidParams) -> Self {
        let v = crate::drive_event::VehicleModel::new(p);
        PlanModel {
            mass_kg: v.mass_kg,
            rolling_n: v.rolling_n,
            aero_n_per_mps2: v.aero_n_per_mps2,
            recuperation_mean_w: p.recuperation_power_mean_w,
            chain_power_w: p.recuperation_brake_power_w,
            energy_100_j: p.battery_energy_100_total_j(),
            soc_target: p.soc_target,
            soc_floor: p.soc_min + p.soc_trigger_band,
            soc_ceiling: p.soc_max - p.soc_trigger_band,
            effective_mass_kg: v.effective_mass_kg,
            engines_rated_w: p.engine_rated_power_w * p.units as f32,
            driveline_efficiency: v.driveline_efficiency,
        }
    }

    /// The chain's efficiency without the auxiliaries,
    /// `η = (Pe_Rec^mean + Pe_AUX)/P_b` within 0..=1.
    fn eta(&self, aux_w: f32) -> f32 {
        if self.chain_power_w > 0.0 {
            ((self.recuperation_mean_w + aux_w) / self.chain_power_w).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// Whether interval `a → b` is a braking descent: gravity exceeds the
    /// resistance at the limit, `m·g·(−Δh) > F_res(v)·Δs`, so the train
    /// brakes to hold the speed and drives nothing from the battery.
    pub fn braking_descent(&self, ds_m: f32, dh_m: f32, v_mps: f32) -> bool {
        let res = (self.rolling_n + self.aero_n_per_mps2 * v_mps * v_mps) * ds_m;
        -self.mass_kg * G_MPS2 * dh_m > res
    }

    /// The engines' traction on interval `a → b` at the limit, W: the
    /// resistance and the climb, `(F_res(v) + m·g·Δh/Δs)·v / (η_GR·η_Dif)`.
    fn climb_power_w(&self, ds_m: f32, dh_m: f32, v_mps: f32) -> f32 {
        let res = self.rolling_n + self.aero_n_per_mps2 * v_mps * v_mps;
        let f = res + self.mass_kg * G_MPS2 * dh_m / ds_m;
        if self.driveline_efficiency > 0.0 {
            f * v_mps / self.driveline_efficiency
        } else {
            f32::INFINITY
        }
    }

    /// Whether interval `a → b` is a loaded climb: its traction at the
    /// limit ([`PlanModel`]'s `climb_power_w`) exceeds what the MGs move,
    /// P_b, so the engines run coupled there whatever the battery does.
    pub fn loaded_climb(&self, ds_m: f32, dh_m: f32, v_mps: f32) -> bool {
        self.climb_source_j(ds_m, dh_m, v_mps, 0.0).is_some()
    }

    /// What a loaded climb returns to the battery with `charge_on_climbs`,
    /// J (0 where it is not a loaded climb): the engines' spare power
    /// `P_spare = engines_rated − P_climb`, no more than the chain's P_b,
    /// through the chain over the interval's time at the limit, the
    /// auxiliaries subtracted: `Q = max(0, η·min(P_b, P_spare)·t − Pe_AUX·t)`.
    pub fn climb_charge_j(&self, ds_m: f32, dh_m: f32, v_mps: f32, aux_w: f32) -> f32 {
        self.climb_source_j(ds_m, dh_m, v_mps, aux_w).unwrap_or(0.0)
    }

    /// `Some(Q)` of [`PlanModel::climb_charge_j`] where the interval is a
    /// loaded climb ([`PlanModel::loaded_climb`]), `None` elsewhere (the
    /// traction computed once, for the planner's loop).
    fn climb_source_j(&self, ds_m: f32, dh_m: f32, v_mps: f32, aux_w: f32) -> Option<f32> {
        self.climb_source_with(ds_m, dh_m, v_mps, self.eta(aux_w), aux_w)
    }

    /// [`PlanModel::climb_source_j`] with the chain's η given (the
    /// planner's loop computes it once per plan).
    fn climb_source_with(
        &self,
        ds_m: f32,
        dh_m: f32,
        v_mps: f32,
        eta: f32,
        aux_w: f32,
    ) -> Option<f32> {
        if !(dh_m > 0.0 && ds_m > 0.0) {
            return None;
        }
        let p_climb = self.climb_power_w(ds_m, dh_m, v_mps);
        // not `<=`: a NaN traction is no loaded climb either
        if p_climb.partial_cmp(&self.chain_power_w) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        let t = if v_mps > 0.0 { ds_m / v_mps } else { 0.0 };
        let spare = self.engines_rated_w - p_climb;
        let p = if spare < self.chain_power_w {
            spare
        } else {
            self.chain_power_w
        };
        let q = (eta * p - aux_w) * t;
        Some(if q > 0.0 { q } else { 0.0 })
    }

    /// The kinetic return of a braking to a halt from `v_mps`, J:
    /// `K = η·½·k_rot·m·v²`.
    pub fn kinetic_return_j(&self, v_mps: f32, aux_w: f32) -> f32 {
        self.kinetic_with(v_mps, self.eta(aux_w))
    }

    /// [`PlanModel::kinetic_return_j`] with the chain's η given.
    fn kinetic_with(&self, v_mps: f32, eta: f32) -> f32 {
        eta * 0.5 * self.effective_mass_kg * v_mps * v_mps
    }

    /// Net energy interval `a → b` returns to the battery, J (+ returned,
    /// − needed): `R − C` of the module docs; `drain`
    /// ([`RouteConfig::descent_drain`]): a braking descent that returns
    /// less than the auxiliaries draw is a need, not 0.
    pub fn interval_net_j(&self, ds_m: f32, dh_m: f32, v_mps: f32, aux_w: f32, drain: bool) -> f32 {
        // the chain without the auxiliaries: Pe_Rec^mean is net of those
        // the calibration assumed; the present ones are subtracted
        let eta = self.eta(aux_w);
        if dh_m < 0.0 {
            self.descent_with(ds_m, dh_m, v_mps, eta, aux_w, drain).0
        } else {
            self.climb_need_with(ds_m, dh_m, v_mps, eta)
        }
    }

    /// A descent's `R` with the chain's η given, and whether it is a
    /// braking descent ([`PlanModel::braking_descent`]).
    fn descent_with(
        &self,
        ds_m: f32,
        dh_m: f32,
        v_mps: f32,
        eta: f32,
        aux_w: f32,
        drain: bool,
    ) -> (f32, bool) {
        let pot = self.mass_kg * G_MPS2 * dh_m;
        let t = if v_mps > 0.0 { ds_m / v_mps } else { 0.0 };
        // what the chain can move at P_b over the interval at the limit
        let cap = self.chain_power_w * t;
        let res = (self.rolling_n + self.aero_n_per_mps2 * v_mps * v_mps) * ds_m;
        let brake = -pot - res;
        let r = eta * fmin(brake, cap) - aux_w * t;
        let braking = brake > 0.0;
        if r > 0.0 || (drain && braking) {
            // with `drain`, a braking descent's return below the
            // auxiliaries is a need: the train brakes to hold the limit,
            // the trigger does not charge while braking, and the battery
            // carries the auxiliaries
            (r, braking)
        } else {
            // the train still draws traction: the engines' cruising
            // carries the auxiliaries, as on the level
            (0.0, braking)
        }
    }

    /// A climb's (or the level's) `−C` with the chain's η given.
    fn climb_need_with(&self, ds_m: f32, dh_m: f32, v_mps: f32, eta: f32) -> f32 {
        if eta > 0.0 {
            let pot = self.mass_kg * G_MPS2 * dh_m;
            let t = if v_mps > 0.0 { ds_m / v_mps } else { 0.0 };
            -fmin(pot, self.chain_power_w * t) / eta
        } else {
            0.0
        }
    }
}

/// The plan of one preview: the SOC target at each profile point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoutePlan {
    /// Points in use.
    pub count: usize,
    /// Distance of each point from where the preview was taken, m.
    pub distance_m: [f32; PREVIEW_POINTS],
    /// SOC target at each point, fraction.
    pub target: [f32; PREVIEW_POINTS],
    /// The part of the target's lowering at each point that is the
    /// kinetic return of the braking into the last stop, fraction (the
    /// charge trigger subtracts only what SOC_Rec^calc predicts beyond it).
    pub kinetic: [f32; PREVIEW_POINTS],
    /// Halts in use.
    pub halt_count: usize,
    /// SOC target at each coming halt (the target per sequence), fraction.
    pub halt_targets: [f32; PREVIEW_HALTS],
    /// Distance to the first halt ahead, m (∞ without one).
    pub leg_m: f32,
    /// What pure-electric cruising at the limit of the preview's first
    /// point draws from the battery per metre, J/m (`leg_budget`):
    /// `(F_res(v) + Pe_AUX/v)/η`.
    pub leg_need_j_per_m: f32,
    /// The braking from that limit, fraction of E_BAT^100: `K(v)/E`.
    pub leg_rec: f32,
}

impl RoutePlan {
    /// The planning law over a checked preview (bounded: two passes over
    /// the points, one over the halts); `store_for_climbs`: the need ahead
    /// of climbs raises the target too; `charge_on_climbs`: a loaded climb
    /// is a source; `engines_carry_climbs`: a climb that is not a source
    /// is net 0 (module docs).
    pub fn new(m: &PlanModel, r: &RoutePreview, aux_w: f32, laws: PlanLaws) -> Self {
        let PlanLaws {
            store_for_climbs,
            charge_on_climbs,
            engines_carry_climbs,
            descent_drain,
        } = laws;
        let n = (r.point_count as usize).min(PREVIEW_POINTS);
        let mut plan = RoutePlan {
            count: n,
            distance_m: r.point_distance_m,
            target: [m.soc_target; PREVIEW_POINTS],
            kinetic: [0.0; PREVIEW_POINTS],
            halt_count: (r.halt_count as usize).min(PREVIEW_HALTS),
            halt_targets: [m.soc_target; PREVIEW_HALTS],
            leg_m: f32::INFINITY,
            leg_need_j_per_m: f32::INFINITY,
            leg_rec: 0.0,
        };
        let e = if m.energy_100_j > 0.0 {
            m.energy_100_j
        } else {
            return plan;
        };
        // the surplus M_i; with `store_for_climbs` it goes down to −N_i (the
        // need), no lower than the headroom to the ceiling (module docs)
        let least = if store_for_climbs && m.soc_ceiling > m.soc_target {
            -(m.soc_ceiling - m.soc_target) * e
        } else {
            0.0
        };
        let mut surplus = 0.0f32;
        // the chain's η without the auxiliaries, once per plan
        let eta = m.eta(aux_w);
        // the kinetic return of the braking into the last stop, carried
        // back over braking descents only (module docs); the last stop is a
        // halt at the profile's last point
        let mut kinetic = 0.0f32;
        let nh = plan.halt_count;
        let terminal = nh > 0
            && nh <= PREVIEW_HALTS
            && n >= 2
            && r.halt_distance_m[nh - 1] == r.point_distance_m[n - 1];
        let mut i = n;
        while i >= 2 {
            // interval i-1 → i (i < n <= PREVIEW_POINTS; restated for the
            // optimiser, which must prove the indices in bounds)
            i = (i - 1).min(PREVIEW_POINTS - 1);
            let a = i - 1;
            let (d0, d1) = (r.point_distance_m[a], r.point_distance_m[i]);
            let (ds, dh, v) = (
                d1 - d0,
                r.altitude_m[i] - r.altitude_m[a],
                r.speed_limit_mps[a],
            );
            let (mut net, braking) = if dh < 0.0 {
                m.descent_with(ds, dh, v, eta, aux_w, descent_drain)
            } else {
                let source = if charge_on_climbs {
                    m.climb_source_with(ds, dh, v, eta, aux_w)
                } else {
                    None
                };
                let net = match source {
                    Some(q) => q,
                    None if engines_carry_climbs && dh > 0.0 => 0.0,
                    None => m.climb_need_with(ds, dh, v, eta),
                };
                (net, false)
            };
            if terminal && i + 1 == n {
                kinetic = m.kinetic_with(v, eta);
            }
            if !braking {
                kinetic = 0.0;
            } else if descent_drain && net < 0.0 {
                // a braking descent that returns less than the auxiliaries
                // draw: the final braking's return refills it first
                let k = kinetic + net;
                if k >= 0.0 {
                    kinetic = k;
                    net = 0.0;
                } else {
                    kinetic = 0.0;
                    net = k;
                }
            }
            surplus = fmax(net + surplus, least);
            let t = fmax(m.soc_target - (surplus + kinetic) / e, m.soc_floor);
            plan.target[a] = t;
            // what of the lowering is kinetic (the floor may cut it)
            plan.kinetic[a] = fmax(fmin(kinetic / e, m.soc_target - surplus / e - t), 0.0);
        }
        let mut j = 0;
        while j < plan.halt_count && j < PREVIEW_HALTS {
            plan.halt_targets[j] = plan.target_at(r.halt_distance_m[j]).unwrap_or(m.soc_target);
            j += 1;
        }
        // the leg to the first halt ahead (`leg_budget`): the level
        // resistance and the auxiliaries at the first point's limit, and
        // the leg's altitude change, spread evenly over it
        let v0 = r.speed_limit_mps[0];
        if plan.halt_count > 0 && v0 > 0.0 && eta > 0.0 {
            let d = r.halt_distance_m[0];
            plan.leg_m = d;
            let res = m.rolling_n + m.aero_n_per_mps2 * v0 * v0;
            let h = plan
                .interpolate(&r.altitude_m, d)
                .unwrap_or(r.altitude_m[0]);
            let climb = if d > 0.0 {
                m.mass_kg * G_MPS2 * (h - r.altitude_m[0]) / d
            } else {
                0.0
            };
            plan.leg_need_j_per_m = (res + climb + aux_w / v0) / eta;
            plan.leg_rec = m.kinetic_with(v0, eta) / e;
        }
        plan
    }

    /// The target at `s_m` ahead of where the preview was taken; `None`
    /// beyond the last point (or before the first).
    pub fn target_at(&self, s_m: f32) -> Option<f32> {
        self.interpolate(&self.target, s_m)
    }

    /// The kinetic part of the target at `s_m` (see [`RoutePlan::kinetic`]);
    /// `None` where [`RoutePlan::target_at`] is.
    pub fn kinetic_at(&self, s_m: f32) -> Option<f32> {
        self.interpolate(&self.kinetic, s_m)
    }

    fn interpolate(&self, y: &[f32; PREVIEW_POINTS], s_m: f32) -> Option<f32> {
        let n = self.count.min(PREVIEW_POINTS);
        if n < 2 || s_m.is_nan() || s_m < 0.0 || s_m > self.distance_m[n - 1] {
            return None;
        }
        let mut i = 1;
        while i < n - 1 && self.distance_m[i] < s_m {
            i += 1;
        }
        // 1 <= i <= n - 1 < PREVIEW_POINTS; restated for the optimiser
        let i = i.min(PREVIEW_POINTS - 1);
        let (d0, d1) = (self.distance_m[i - 1], self.distance_m[i]);
        let w = (s_m - d0) / (d1 - d0);
        Some(y[i - 1] + w * (y[i] - y[i - 1]))
    }
}

/// The route planner inside the controller: the plan, the odometer since
/// the preview, the configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoutePlanner {
    /// Route mode on (`pma-route`); off: the publication's PMA.
    pub enabled: bool,
    /// Departures and feedback.
    pub config: RouteConfig,
    /// The vehicle for the law.
    pub model: PlanModel,
    /// The plan in use (when `status` is `Planned`).
    pub plan: RoutePlan,
    /// Distance driven since the preview was taken, m.
    pub odometer_m: f32,
    /// State.
    pub status: RouteStatus,
    /// The auxiliaries' electric power of the last step, W (for the next plan).
    pub aux_w: f32,
    /// The kinetic part of the last step's target, fraction (0 without a
    /// plan).
    pub kinetic: f32,
    /// `leg_budget` on and [`RoutePlanner::leg_uses_surplus`] this step:
    /// the launch boost above the plan is cut.
    pub leg_cut: bool,
}

impl RoutePlanner {
    /// Off (the publication's PMA).
    pub fn new(p: &crate::params::ValidParams) -> Self {
        let model = PlanModel::new(p);
        RoutePlanner {
            enabled: false,
            config: RouteConfig::PLAN_ONLY,
            model,
            plan: RoutePlan::new(&model, &RoutePreview::default(), 0.0, PlanLaws::default()),
            aux_w: 0.0,
            kinetic: 0.0,
            leg_cut: false,
            odometer_m: 0.0,
            status: RouteStatus::NoPreview,
        }
    }

    /// A new preview: checked, planned, the odometer reset. A refused one
    /// clears the plan.
    ///
    /// # Errors
    /// The rule the preview broke.
    pub fn update(&mut self, r: &RoutePreview) -> Result<(), PreviewError> {
        match r.check() {
            Ok(()) => {
                self.plan = RoutePlan::new(&self.model, r, self.aux_w, self.config.laws());
                self.odometer_m = 0.0;
                self.status = RouteStatus::Planned;
                Ok(())
            }
            Err(e) => {
                self.status = RouteStatus::Refused(e);
                Err(e)
            }
        }
    }

    /// One period at the (sanitised) speed `v_mps`: the SOC target to use.
    pub fn step(&mut self, v_mps: f32, ts_s: f32, aux_w: f32) -> f32 {
        self.aux_w = aux_w;
        self.kinetic = 0.0;
        if self.status != RouteStatus::Planned {
            return self.model.soc_target;
        }
        self.odometer_m += v_mps * ts_s;
        match self.plan.target_at(self.odometer_m) {
            Some(t) => {
                self.kinetic = self.plan.kinetic_at(self.odometer_m).unwrap_or(0.0);
                t
            }
            None => {
                self.status = RouteStatus::Expired;
                self.model.soc_target
            }
        }
    }

    /// `leg_budget` (module docs): whether pure-electric cruising to the next halt would
    /// draw the SOC `soc` below the trigger's threshold at cruising speed
    /// (`target − leg_rec − band`), so that the trigger refills from fuel
    /// whatever a launch boost spends now.
    pub fn leg_uses_surplus(&self, soc: f32, target: f32, band: f32) -> bool {
        if self.status != RouteStatus::Planned {
            return true;
        }
        let rest = self.plan.leg_m - self.odometer_m;
        let need = self.plan.leg_need_j_per_m * fmax(rest, 0.0);
        let avail = (soc - target + self.plan.leg_rec + band) * self.model.energy_100_j;
        // not `<=`: a NaN need (or surplus) cuts the boost too
        avail.partial_cmp(&need) != Some(core::cmp::Ordering::Greater)
    }

    /// The SOC feedback's ϱ for Ω.
    pub fn rho(&self, rho: f32, soc: f32, target: f32) -> f32 {
        let k = self.config.soc_feedback_gain;
        if k.is_nan() || k <= 0.0 {
            return rho;
        }
        let f = (1.0 + k * (soc - target)).clamp(RHO_SCALE_MIN, RHO_SCALE_MAX);
        rho * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first three laws; `descent_drain` off.
    fn laws(store: bool, charge: bool, carry: bool) -> PlanLaws {
        PlanLaws {
            store_for_climbs: store,
            charge_on_climbs: charge,
            engines_carry_climbs: carry,
            descent_drain: false,
        }
    }

    /// Round numbers for hand calculation: m = 100 t, rolling 1 kN, no
    /// aerodynamic drag, Pe_Rec^mean 320 kW at P_b = 400 kW (η = 0.8 with
    /// no auxiliaries), E_BAT^100 = 400 MJ, SOC_Trg 0.55, floor 0.305.
    fn model() -> PlanModel {
        PlanModel {
            mass_kg: 100_000.0,
            rolling_n: 1_000.0,
            aero_n_per_mps2: 0.0,
            recuperation_mean_w: 320e3,
            chain_power_w: 400e3,
            energy_100_j: 400e6,
            soc_target: 0.55,
            soc_floor: 0.305,
            soc_ceiling: 0.795,
            effective_mass_kg: 100_000.0,
            engines_rated_w: 1.0e6,
            driveline_efficiency: 1.0,
        }
    }

    fn preview(d: &[f32], h: &[f32], v: f32, halts: &[f32]) -> RoutePreview {
        let mut r = RoutePreview {
            point_count: d.len() as u8,
            halt_count: halts.len() as u8,
            ..RoutePreview::default()
        };
        r.point_distance_m[..d.len()].copy_from_slice(d);
        r.altitude_m[..h.len()].copy_from_slice(h);
        r.speed_limit_mps[..d.len()].iter_mut().for_each(|x| *x = v);
        r.halt_distance_m[..halts.len()].copy_from_slice(halts);
        r
    }

    fn close(a: f32, b: f32) {
        assert!((a - b).abs() < 2e-6, "{a} vs {b}");
    }

    #[test]
    fn level_line_plans_the_fixed_target() {
        // every Δh = 0: every n_i = 0, M_i = 0, the plan is SOC_Trg exactly
        let r = preview(&[0.0, 1000.0, 2000.0], &[100.0; 3], 20.0, &[1000.0, 2000.0]);
        assert_eq!(r.check(), Ok(()));
        let p = RoutePlan::new(&model(), &r, 0.0, laws(false, false, false));
        assert!(p.target[..3].iter().all(|&t| t == 0.55));
        assert_eq!(&p.halt_targets[..2], &[0.55, 0.55]);
    }

    #[test]
    fn descent_into_the_last_stop_lowers_the_target_before_it() {
        // 0 → 1000 m level, 1000 → 2000 m down 20 m at 20 m/s, halts at
        // 1000 m and at the last stop (2000 m).
        // Interval 1: m·g·20 = 100 000·9.80665·20 = 19.6133 MJ, resistance
        // 1 kN·1000 m = 1 MJ, t = 50 s, cap P_b·t = 20 MJ (not reached):
        // R = 0.8·18.6133 = 14.89064 MJ = 0.03722660 of 400 MJ.
        // Gravity 19.6133 MJ > resistance 1 MJ: a braking descent into the
        // last stop (the halt at the last point), so its kinetic return
        // K = η·½·k_rot·m·v² = 0.8·½·100 t·(20 m/s)² = 16 MJ = 0.04 is
        // planned too: point 1: 0.55 − 0.0372266 − 0.04 = 0.4727734.
        // Interval 0 is level: K is not carried over it (the trigger's
        // SOC_Rec^calc covers a braking from a level approach), point 0:
        // 0.55 − 0.0372266 = 0.5127734; the last stop: 0.55.
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 180.0],
            20.0,
            &[1000.0, 2000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, laws(false, false, false));
        close(p.target[0], 0.512_773_4);
        close(p.target[1], 0.472_773_4);
        assert_eq!(p.target[2], 0.55);
        close(p.halt_targets[0], 0.472_773_4);
        close(p.halt_targets[1], 0.55);
        // half-way down: linear between the points, (0.4727734 + 0.55)/2
        close(p.target_at(1500.0).unwrap(), 0.511_386_7);
        // the kinetic part (for the trigger): 0.04 at point 1, none at 0
        close(p.kinetic[1], 0.04);
        assert_eq!(p.kinetic[0], 0.0);
        close(p.kinetic_at(1500.0).unwrap(), 0.02);
        // the same descent with its last halt short of the last point (no
        // last stop in the preview): no kinetic term, point 1 0.5127734
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 180.0],
            20.0,
            &[1000.0],
        );
        close(
            RoutePlan::new(&model(), &r, 0.0, laws(false, false, false)).target[1],
            0.512_773_4,
        );
        // 50 m down instead: m·g·50 − 1 MJ = 48.03 MJ, above the cap of
        // 20 MJ: R = 0.8·20 MJ = 16 MJ = 0.04, K = 0.04: target 0.47
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 150.0],
            20.0,
            &[2000.0],
        );
        close(
            RoutePlan::new(&model(), &r, 0.0, laws(false, false, false)).target[1],
            0.47,
        );
        // with 40 kW of auxiliaries: η = (320 + 40)/400 = 0.9,
        // R = 0.9·18.6133 − 40 kW·50 s = 16.75197 − 2 = 14.75197 MJ,
        // K = 0.9·½·100 t·400 = 18 MJ: 0.55 − 0.03687993 − 0.045 = 0.4681201
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 180.0],
            20.0,
            &[2000.0],
        );
        close(
            RoutePlan::new(&model(), &r, 40e3, laws(false, false, false)).target[1],
            0.468_120_1,
        );
        // 1000 m down: the target stops at the floor soc_min + band
        let r = preview(
            &[0.0, 10_000.0, 20_000.0],
            &[2000.0, 2000.0, 1000.0],
            20.0,
            &[],
        );
        assert_eq!(
            RoutePlan::new(&model(), &r, 0.0, laws(false, false, false)).target[1],
            0.305
        );
    }

    #[test]
    fn summit_spends_on_the_climb_what_the_descent_returns() {
        // up 10 m, up 10 m, down 20 m (1000 m each, 20 m/s), the last stop
        // at 3000 m.
        // Interval 2 (down 20 m): R = 14.89064 MJ (as above), a braking
        // descent into the last stop: K = 16 MJ (as above).
        // Interval 1 (up 10 m): C = m·g·10/η = 9.80665 MJ/0.8 = 12.25831 MJ.
        // M_2 = 14.89064 MJ → point 2 (summit): 0.55 − 0.0372266 − 0.04
        //     = 0.4727734 (K is not carried over the climb)
        // M_1 = max(0, −12.25831 + 14.89064) = 2.63233 MJ → 0.55 − 0.00658082
        //     = 0.5434192
        // M_0 = max(0, −12.25831 + 2.63233) = 0 → 0.55 (the battery arrives
        //     full enough to carry the climb and empties towards the summit)
        let r = preview(
            &[0.0, 1000.0, 2000.0, 3000.0],
            &[100.0, 110.0, 120.0, 100.0],
            20.0,
            &[3000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, laws(false, false, false));
        close(p.target[0], 0.55);
        close(p.target[1], 0.543_419_2);
        close(p.target[2], 0.472_773_4);
        assert_eq!(p.target[3], 0.55);
        close(p.halt_targets[0], 0.55);
        assert!(p.target_at(3000.1).is_none());
    }

    #[test]
    fn store_for_climbs_raises_the_target_ahead_of_a_climb_by_its_need() {
        // 0 → 1000 m level, 1000 → 2000 m up 10 m at 20 m/s, the last stop
        // at 2000 m. The climb needs C = m·g·10/η = 9.80665 MJ/0.8
        // = 12.258313 MJ (t = 50 s, cap P_b·t = 20 MJ not reached): S_1 =
        // −12.258313 MJ (above −H = −(0.795 − 0.55)·400 MJ = −98 MJ), point
        // 1: 0.55 + 12.258313/400 = 0.5806458; the level interval carries it
        // back unchanged, point 0: 0.5806458; the summit (last stop): 0.55.
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, laws(true, false, false));
        close(p.target[0], 0.580_645_8);
        close(p.target[1], 0.580_645_8);
        assert_eq!(p.target[2], 0.55);
        assert!(p.kinetic[..3].iter().all(|&k| k == 0.0));
        // half-way up: (0.5806458 + 0.55)/2
        close(p.target_at(1500.0).unwrap(), 0.565_322_9);
        // the switch off: M_i = 0 everywhere, SOC_Trg exactly (today's plan)
        let q = RoutePlan::new(&model(), &r, 0.0, laws(false, false, false));
        assert!(q.target[..3].iter().all(|&t| t == 0.55));

        // a descent of 10 m before the climb returns R = 0.8·(9.80665 − 1)
        // = 7.045320 MJ of it: S_0 = 7.045320 − 12.258313 = −5.212993 MJ,
        // point 0: 0.55 + 5.212993/400 = 0.5630325; the valley 0.5806458
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[110.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, laws(true, false, false));
        close(p.target[0], 0.563_032_5);
        close(p.target[1], 0.580_645_8);

        // 200 m up over 10 km (t = 500 s, cap 200 MJ not reached): C =
        // 196.133/0.8 = 245.17 MJ, beyond the headroom H = 98 MJ: the
        // target stops at the ceiling soc_max − band = 0.795
        let r = preview(&[0.0, 10_000.0], &[100.0, 300.0], 20.0, &[10_000.0]);
        close(
            RoutePlan::new(&model(), &r, 0.0, laws(true, false, false)).target[0],
            0.795,
        );

        // the summit of `summit_spends_on_the_climb_what_the_descent_returns`
        // with the switch on: points 1 to 3 as there (the surplus ahead
        // comes first), point 0: S_0 = −12.258313 + 2.632330 = −9.625983
        // MJ, 0.55 + 9.625983/400 = 0.5740650
        let r = preview(
            &[0.0, 1000.0, 2000.0, 3000.0],
            &[100.0, 110.0, 120.0, 100.0],
            20.0,
            &[3000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, laws(true, false, false));
        close(p.target[0], 0.574_065);
        close(p.target[1], 0.543_419_2);
        close(p.target[2], 0.472_773_4);
        close(p.kinetic[2], 0.04);

        // a level line is unchanged with the switch on
        let r = preview(&[0.0, 1000.0, 2000.0], &[100.0; 3], 20.0, &[2000.0]);
        let p = RoutePlan::new(&model(), &r, 0.0, laws(true, false, false));
        assert!(p.target[..3].iter().all(|&t| t == 0.55));

        // the planner plans with its configuration's switch
        let vp = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&vp);
        let climb = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        pl.update(&climb).unwrap();
        assert_eq!(
            pl.plan,
            RoutePlan::new(&pl.model, &climb, 0.0, laws(false, false, false))
        );
        assert_eq!(pl.plan.target[0], vp.soc_target);
        pl.config.store_for_climbs = true;
        pl.update(&climb).unwrap();
        assert_eq!(
            pl.plan,
            RoutePlan::new(&pl.model, &climb, 0.0, laws(true, false, false))
        );
        assert!(pl.plan.target[0] > vp.soc_target);
    }

    #[test]
    fn charge_on_climbs_plans_a_loaded_climb_as_a_source() {
        // 0 → 1000 m level, 1000 → 2000 m up 30 m at 20 m/s, the last stop
        // at 2000 m; engines 1 MW rated, driveline η 1.
        // Climb traction: (1 kN + m·g·30/1000 = 29.41995 kN)·20 m/s =
        // 608.399 kW > P_b = 400 kW: a loaded climb. Spare 1 MW − 608.399 kW
        // = 391.601 kW (below P_b), t = 50 s: Q = 0.8·391.601 kW·50 s =
        // 15.66404 MJ = 0.0391601 of 400 MJ: point 1 (foot of the climb)
        // 0.55 − 0.0391601 = 0.5108399, carried back over the level to
        // point 0, the last stop 0.55; no kinetic part (not a descent).
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 130.0],
            20.0,
            &[2000.0],
        );
        let m = model();
        assert!(m.loaded_climb(1000.0, 30.0, 20.0));
        close(m.climb_charge_j(1000.0, 30.0, 20.0, 0.0) / 1e6, 15.664_04);
        let p = RoutePlan::new(&m, &r, 0.0, laws(false, true, false));
        close(p.target[0], 0.510_839_9);
        close(p.target[1], 0.510_839_9);
        assert_eq!(p.target[2], 0.55);
        assert!(p.kinetic[..3].iter().all(|&k| k == 0.0));
        // half-way up the target rises with the charge still to come
        close(p.target_at(1500.0).unwrap(), 0.530_42);
        // the switch off: the climb needs C, M = max(0, −C) = 0: 0.55
        let q = RoutePlan::new(&m, &r, 0.0, laws(false, false, false));
        assert!(q.target[..3].iter().all(|&t| t == 0.55));
        // 40 kW of auxiliaries: η = 0.9, Q = (0.9·391.601 − 40) kW·50 s
        // = 15.622045 MJ: 0.55 − 0.0390551 = 0.5109449
        close(
            RoutePlan::new(&m, &r, 40e3, laws(false, true, false)).target[0],
            0.510_944_9,
        );
        // up 10 m: (1 + 9.80665) kN·20 m/s = 216.133 kW < P_b: the MGs can
        // carry it, not a loaded climb: the plan of the switch off (0.55)
        assert!(!m.loaded_climb(1000.0, 10.0, 20.0));
        let r10 = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        assert_eq!(
            RoutePlan::new(&m, &r10, 0.0, laws(false, true, false)),
            RoutePlan::new(&m, &r10, 0.0, laws(false, false, false))
        );
        // up 60 m: (1 + 58.8399) kN·20 m/s = 1.196798 MW, beyond the
        // engines' 1 MW: no spare, Q = 0, the target stays 0.55
        assert!(m.loaded_climb(1000.0, 60.0, 20.0));
        assert_eq!(m.climb_charge_j(1000.0, 60.0, 20.0, 0.0), 0.0);
        let r60 = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 160.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&m, &r60, 0.0, laws(false, true, false));
        assert!(p.target[..3].iter().all(|&t| t == 0.55));
        // a spare above P_b is cut to it: engines 2 MW, Q = 0.8·400 kW·50 s
        // = 16 MJ = 0.04: 0.51
        let big = PlanModel {
            engines_rated_w: 2.0e6,
            ..m
        };
        close(
            RoutePlan::new(&big, &r, 0.0, laws(false, true, false)).target[0],
            0.51,
        );

        // the planner plans with its configuration's switch
        let vp = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&vp);
        pl.config.charge_on_climbs = true;
        pl.update(&r).unwrap();
        assert_eq!(
            pl.plan,
            RoutePlan::new(&pl.model, &r, 0.0, laws(false, true, false))
        );
    }

    #[test]
    fn engines_carry_climbs_holds_the_descents_surplus_from_before_the_climb() {
        // the summit of `summit_spends_on_the_climb_what_the_descent_returns`
        // (up 10 m, up 10 m, down 20 m, 1000 m each at 20 m/s, the last stop
        // at 3000 m): the climbs' traction (1 + 9.80665) kN·20 m/s =
        // 216.133 kW < P_b (not loaded) is net 0 with the switch: M_2 =
        // 14.89064 MJ and K = 16 MJ at the summit as there, 0.4727734;
        // M_1 = 0 + 14.89064 MJ (K is not carried over the climb):
        // 0.55 − 0.0372266 = 0.5127734; M_0 = 14.89064 MJ: 0.5127734
        // (without the switch 0.5434192 and 0.55)
        let r = preview(
            &[0.0, 1000.0, 2000.0, 3000.0],
            &[100.0, 110.0, 120.0, 100.0],
            20.0,
            &[3000.0],
        );
        let m = model();
        assert!(!m.loaded_climb(1000.0, 10.0, 20.0));
        let p = RoutePlan::new(&m, &r, 0.0, laws(false, false, true));
        close(p.target[0], 0.512_773_4);
        close(p.target[1], 0.512_773_4);
        close(p.target[2], 0.472_773_4);
        assert_eq!(p.target[3], 0.55);
        close(p.kinetic[2], 0.04);
        assert_eq!(p.kinetic[1], 0.0);
        let q = RoutePlan::new(&m, &r, 0.0, laws(false, false, false));
        assert_eq!(q.target[0], 0.55);
        close(q.target[1], 0.543_419_2);
        // a climb with no descent after it: M = 0 either way, 0.55
        let up = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&m, &up, 0.0, laws(false, false, true));
        assert!(p.target[..3].iter().all(|&t| t == 0.55));
        // a descent of 10 m before a climb of 10 m: R = 0.8·(9.80665 − 1)
        // MJ = 7.045320 MJ held before the descent either way, 0.55 −
        // 0.0176133 = 0.5323867; the valley 0.55
        let valley = preview(
            &[0.0, 1000.0, 2000.0],
            &[110.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&m, &valley, 0.0, laws(false, false, true));
        close(p.target[0], 0.532_386_7);
        assert_eq!(p.target[1], 0.55);
        assert_eq!(
            p,
            RoutePlan::new(&m, &valley, 0.0, laws(false, false, false))
        );
        // a loaded climb (up 30 m: 608.399 kW > P_b) with `charge_on_climbs`
        // stays a source: the plan of `charge_on_climbs` alone
        let loaded = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 130.0],
            20.0,
            &[2000.0],
        );
        assert_eq!(
            RoutePlan::new(&m, &loaded, 0.0, laws(false, true, true)),
            RoutePlan::new(&m, &loaded, 0.0, laws(false, true, false))
        );
        // without `charge_on_climbs` the loaded climb is net 0 too: 0.55
        let p = RoutePlan::new(&m, &loaded, 0.0, laws(false, false, true));
        assert!(p.target[..3].iter().all(|&t| t == 0.55));

        // the planner plans with its configuration's switch
        let vp = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&vp);
        pl.config.engines_carry_climbs = true;
        pl.update(&r).unwrap();
        assert_eq!(
            pl.plan,
            RoutePlan::new(&pl.model, &r, 0.0, laws(false, false, true))
        );
        assert!(pl.plan.target[0] < vp.soc_target);
    }

    #[test]
    fn descent_drain_charges_the_auxiliaries_of_a_braking_descent_to_the_final_braking() {
        let drain = PlanLaws {
            descent_drain: true,
            ..PlanLaws::default()
        };
        // level, then down 2 m over 1000 m into the last stop at 2000 m, at
        // 20 m/s (t = 50 s), 40 kW of auxiliaries: η = (320 + 40)/400 = 0.9.
        // Gravity 100 t·g·2 m = 1.96133 MJ, resistance 1 kN·1000 m = 1 MJ:
        // a braking descent of 0.96133 MJ, R = 0.9·0.96133 − 40 kW·50 s =
        // −1.134803 MJ. K = 0.9·½·100 t·(20 m/s)² = 18 MJ.
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 198.0],
            20.0,
            &[2000.0],
        );
        // without the switch R counts 0: 0.55 − 18/400 = 0.505
        let off = RoutePlan::new(&model(), &r, 40e3, PlanLaws::default());
        close(off.target[1], 0.505);
        // with it the final braking refills the drain first: K − 1.134803
        // = 16.865197 MJ of room, 0.55 − 0.042162993 = 0.507837; all of
        // it kinetic (the trigger's share)
        let on = RoutePlan::new(&model(), &r, 40e3, drain);
        close(on.target[1], 0.507_837);
        close(on.kinetic[1], 0.042_163);
        // the level interval before it: SOC_Trg either way
        assert_eq!((off.target[0], on.target[0]), (0.55, 0.55));
        // at 5 m/s (t = 200 s) the drain is 0.865197 − 8 = −7.134803 MJ
        // and K = 0.9·½·100 t·25 = 1.125 MJ: the drain swallows the final
        // braking's return, the target stays at SOC_Trg (without the
        // switch 0.55 − 1.125/400 = 0.5471875)
        let slow = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 198.0],
            5.0,
            &[2000.0],
        );
        close(
            RoutePlan::new(&model(), &slow, 40e3, PlanLaws::default()).target[1],
            0.547_187_5,
        );
        let p = RoutePlan::new(&model(), &slow, 40e3, drain);
        assert_eq!((p.target[1], p.kinetic[1]), (0.55, 0.0));
        // a descent the resistance outweighs (down 0.5 m: gravity 0.49 MJ
        // below 1 MJ) draws traction: 0 with the switch too, as the level
        let mild = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 199.5],
            20.0,
            &[2000.0],
        );
        assert_eq!(
            RoutePlan::new(&model(), &mild, 40e3, drain),
            RoutePlan::new(&model(), &mild, 40e3, PlanLaws::default())
        );
        // the planner plans with its configuration's switch (the VT642 down
        // 20 m over 1000 m at 5 m/s, 100 kW of auxiliaries over 200 s: the
        // drain swallows the final braking's return, the target stays at
        // SOC_Trg, where the plan without the switch lowers it)
        let vp = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&vp);
        pl.config.descent_drain = true;
        pl.aux_w = 100e3;
        let steep = preview(
            &[0.0, 1000.0, 2000.0],
            &[200.0, 200.0, 180.0],
            5.0,
            &[2000.0],
        );
        pl.update(&steep).unwrap();
        assert_eq!(pl.plan, RoutePlan::new(&pl.model, &steep, 100e3, drain));
        assert_eq!(pl.plan.target[1], vp.soc_target);
        let without = RoutePlan::new(&pl.model, &steep, 100e3, PlanLaws::default());
        assert!(without.target[1] < vp.soc_target);
    }

    #[test]
    fn leg_budget_weighs_the_legs_pure_electric_need_against_the_surplus() {
        // 2000 m at 20 m/s to a halt 10 m higher, no auxiliaries: F_res
        // 1 kN, the climb 100 t·g·10 m / 2000 m = 4903.325 N, through η =
        // 0.8: 7379.156 J/m, 14.75831 MJ for the leg; K(20 m/s) = 0.8·½·
        // 100 t·400 = 16 MJ = 0.04 of 400 MJ
        let r = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 110.0],
            20.0,
            &[2000.0],
        );
        let p = RoutePlan::new(&model(), &r, 0.0, PlanLaws::default());
        assert_eq!(p.leg_m, 2000.0);
        close(p.leg_need_j_per_m / 1e4, 0.737_915_6);
        close(p.leg_rec, 0.04);
        let vp = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&vp);
        assert!(
            pl.leg_uses_surplus(0.9, 0.55, 0.005),
            "no plan: the boost cut"
        );
        pl.model = model();
        pl.update(&r).unwrap();
        // at the start, SOC 0.55 on a plan of 0.55 with the band 0.005:
        // (0.55 − 0.55 + 0.04 + 0.005)·400 MJ = 18 MJ above the threshold,
        // more than the leg's 14.758 MJ: the surplus is free
        assert!(!pl.leg_uses_surplus(0.55, 0.55, 0.005));
        // SOC 0.54: 14 MJ, less than the leg's need: the trigger would
        // refill it, the boost is cut
        assert!(pl.leg_uses_surplus(0.54, 0.55, 0.005));
        // 1000 m on, the rest needs 7.379 MJ: free again
        pl.step(20.0, 50.0, 0.0);
        assert!(!pl.leg_uses_surplus(0.54, 0.55, 0.005));
        // a leg 20 m down: gravity exceeds the resistance, the need is
        // negative, the surplus is free even at the threshold
        let down = preview(
            &[0.0, 1000.0, 2000.0],
            &[100.0, 100.0, 80.0],
            20.0,
            &[2000.0],
        );
        pl.update(&down).unwrap();
        assert!(pl.plan.leg_need_j_per_m < 0.0);
        assert!(!pl.leg_uses_surplus(0.51, 0.55, 0.005));
        // no halt in the preview: a leg beyond the horizon, the boost cut
        let open = preview(&[0.0, 1000.0, 2000.0], &[100.0; 3], 20.0, &[]);
        pl.update(&open).unwrap();
        assert_eq!(pl.plan.leg_m, f32::INFINITY);
        assert!(pl.leg_uses_surplus(0.7, 0.55, 0.005));
    }

    #[test]
    fn a_bad_preview_is_refused_by_field_and_rule_and_nothing_is_clamped() {
        let good = preview(&[0.0, 1000.0, 2000.0], &[0.0; 3], 20.0, &[2000.0]);
        let e = |f, r| Err(PreviewError { field: f, rule: r });
        let mut r = good;
        r.altitude_m[1] = f32::NAN;
        assert_eq!(
            r.check(),
            e(PreviewField::Altitude(1), PreviewRule::NotFinite)
        );
        let mut r = good;
        r.point_distance_m[2] = 500.0;
        assert_eq!(
            r.check(),
            e(PreviewField::PointDistance(2), PreviewRule::Unsorted)
        );
        let mut r = good;
        r.point_distance_m[0] = 1.0;
        assert_eq!(
            r.check(),
            e(PreviewField::PointDistance(0), PreviewRule::Unsorted)
        );
        let mut r = good;
        r.speed_limit_mps[0] = -1.0;
        assert_eq!(
            r.check(),
            e(PreviewField::SpeedLimit(0), PreviewRule::OutOfRange)
        );
        let mut r = good;
        r.point_count = PREVIEW_POINTS as u8 + 1;
        assert_eq!(r.check(), e(PreviewField::PointCount, PreviewRule::Count));
        let mut r = good;
        r.halt_distance_m[0] = 2500.0;
        assert_eq!(
            r.check(),
            e(PreviewField::HaltDistance(0), PreviewRule::OutOfRange)
        );
        let mut r = good;
        r.halt_count = PREVIEW_HALTS as u8 + 1;
        assert_eq!(r.check(), e(PreviewField::HaltCount, PreviewRule::Count));

        // the planner: refused → fixed target and the flag; a good one plans;
        // driving past its end expires it
        let p = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&p);
        let mut bad = good;
        bad.altitude_m[2] = f32::INFINITY;
        assert!(pl.update(&bad).is_err());
        assert!(matches!(pl.status, RouteStatus::Refused(_)));
        assert_eq!(pl.step(20.0, 0.01, 0.0), p.soc_target);
        let mut down = good;
        down.altitude_m = [0.0; PREVIEW_POINTS];
        down.altitude_m[0] = 20.0;
        down.altitude_m[1] = 20.0;
        assert!(pl.update(&down).is_ok());
        assert!(pl.step(0.0, 0.01, 0.0) < p.soc_target);
        let mut k = 0;
        while pl.status == RouteStatus::Planned && k < 10_000 {
            pl.step(30.0, 0.1, 0.0);
            k += 1;
        }
        // 2000 m at 3 m per step: expired after ⌈2000/3⌉ = 667 steps
        assert_eq!(k, 667);
        assert_eq!(pl.status, RouteStatus::Expired);
        assert_eq!(pl.step(30.0, 0.1, 0.0), p.soc_target);
    }

    #[test]
    fn soc_feedback_scales_rho_within_its_bounds() {
        let p = crate::params::Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&p);
        assert_eq!(pl.rho(0.8, 0.6, 0.5), 0.8); // gain 0: off
        pl.config.soc_feedback_gain = 10.0;
        close(pl.rho(0.8, 0.55, 0.5), 0.8 * 1.5);
        close(pl.rho(0.8, 0.45, 0.5), 0.8 * 0.5);
        close(pl.rho(0.8, 0.0, 0.5), 0.8 * RHO_SCALE_MIN);
        close(pl.rho(0.8, 1.0, 0.5), 0.8 * RHO_SCALE_MAX);
    }
}
