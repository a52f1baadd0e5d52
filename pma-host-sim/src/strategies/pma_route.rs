//! `pma-route`: the publication's PMA in route mode ([`pma_core::route`]).
//! The route database is the track (pma-plant): every
//! [`PREVIEW_PERIOD_S`] of simulated time the strategy sends the core a
//! preview taken at the train's present position (the next
//! [`PREVIEW_HORIZON_M`] sampled at [`pma_core::route::PREVIEW_POINTS`]
//! uniformly spaced points: altitude and speed limit; the coming halts
//! within it). Causal except for the route database: nothing of the
//! journey's future speed, power or timetable enters.

use super::pma::PmaStrategy;
use crate::controller::RouteController;
use crate::strategy::{Identity, Request, StepInfo, Strategy};
use pma_core::params::ValidParams;
use pma_core::route::{RouteConfig, RoutePreview, PREVIEW_HALTS, PREVIEW_POINTS};
use pma_plant::{Track, TrainCommand, TrainMeasurements};

/// Distance ahead the preview covers, m.
pub const PREVIEW_HORIZON_M: f64 = 50_000.0;
/// Period at which a new preview is sent, s.
pub const PREVIEW_PERIOD_S: f64 = 1.0;
/// Shortest remaining distance for which a preview is still sent, m.
pub const PREVIEW_MIN_REMAINING_M: f64 = 10.0;

/// The departures `pma-route` runs with by default (README "pma-route"):
/// `no_launch_boost` with the boost back above the plan (`boost_above_plan`
/// = 0), `no_halt_charging`, `charge_in_acceleration` with
/// `charge_at_full_load`. Chosen once on the default journey (Staudenbahn):
/// of the switch combinations measured with the margin 0 this one has the
/// lowest FC_Cor there with start/stop off, halt and always; then applied
/// unchanged to every line. A margin above 0 lowers the default journey's
/// FC_Cor further by leaving more SOC at the end of other lines (not
/// charge-sustaining on the summit line and Alsternordbahn at 0.03), so it
/// is not tuned. `store_for_climbs` is off: measured on the 18 line ×
/// start/stop cells it took them from 11 to 4 within 1 % of the DP (README
/// "pma-route", storing ahead of climbs). `charge_on_climbs` is on: the
/// 18 cells with and without it, 13 against 11 within 1 % (README
/// "pma-route", charging on loaded climbs). `engines_carry_climbs` is on:
/// the 18 cells with and without it, the mean FC_Cor gap of the five cells
/// outside 1 % from 1.46 % to 1.07 %, no cell losing its pass (README
/// "pma-route", engines carrying the climbs). `descent_drain` is on: the 18
/// cells with and without it, 14 against 13 within 1 %, the mean FC_Cor
/// gap of the five cells outside 1 % from 1.07 % to 0.82 %, no cell losing
/// its pass (README "pma-route", the auxiliaries on braking descents).
/// `leg_budget` is on: the 18 cells with and without it, 15 against 14
/// within 1 %, the mean FC_Cor gap of the four cells outside 1 % from
/// 0.82 % to 0.65 %, no cell losing its pass (README "pma-route", the
/// launch boost from the leg's surplus).
pub const DEFAULT_CONFIG: RouteConfig = RouteConfig {
    charge_in_acceleration: true,
    no_forced_charge_floor: false,
    no_halt_charging: true,
    soc_feedback_gain: 0.0,
    no_launch_boost: true,
    boost_above_plan: 0.0,
    charge_at_full_load: true,
    acceleration_rho_scale: 1.0,
    stop_in_braking: true,
    store_for_climbs: false,
    charge_on_climbs: true,
    engines_carry_climbs: true,
    descent_drain: true,
    leg_budget: true,
};

/// The environment variable that overrides [`DEFAULT_CONFIG`].
pub const DEPARTURES_ENV: &str = "PMA_ROUTE_DEPARTURES";

/// The preview of `track` at `position_m` (`None` within
/// [`PREVIEW_MIN_REMAINING_M`] of the last stop).
pub fn preview_at(track: &Track, position_m: f64) -> Option<RoutePreview> {
    let end = track.length_m();
    let horizon = (end - position_m).min(PREVIEW_HORIZON_M);
    if horizon.is_nan() || horizon <= PREVIEW_MIN_REMAINING_M {
        return None;
    }
    let mut r = RoutePreview {
        point_count: PREVIEW_POINTS as u8,
        ..RoutePreview::default()
    };
    let ds = horizon / (PREVIEW_POINTS - 1) as f64;
    for i in 0..PREVIEW_POINTS {
        let d = ds * i as f64;
        let x = position_m + d;
        r.point_distance_m[i] = d as f32;
        r.altitude_m[i] = track.altitude_m(x) as f32;
        r.speed_limit_mps[i] = track.speed_limit_mps(x) as f32;
    }
    let far = r.point_distance_m[PREVIEW_POINTS - 1];
    let mut n = 0;
    for s in &track.stops {
        let d = (s.position_m - position_m) as f32;
        if n < PREVIEW_HALTS && d > 1.0 && d <= far {
            r.halt_distance_m[n] = d;
            n += 1;
        }
    }
    r.halt_count = n as u8;
    Some(r)
}

/// The route-aware PMA as a [`Strategy`], generic over the controller
/// like [`PmaStrategy`]: the host core, or the firmware over the PiL link
/// (which receives the same previews at the same steps).
#[derive(Debug, Clone)]
pub struct PmaRoute<C = pma_core::Pma> {
    inner: PmaStrategy<C>,
    track: Track,
    next_preview_s: f64,
    refused: u64,
}

impl PmaRoute<pma_core::Pma> {
    /// The host core with `params` in route mode with `config` on `track`.
    pub fn new(params: ValidParams, config: RouteConfig, track: Track) -> Self {
        Self::with_controller(pma_core::Pma::new(params), &params, config, track)
    }
}

impl<C: RouteController> PmaRoute<C> {
    /// `controller` (running with `params`) put in route mode with `config`
    /// on `track`.
    pub fn with_controller(
        mut controller: C,
        params: &ValidParams,
        config: RouteConfig,
        track: Track,
    ) -> Self {
        controller.set_route_mode(Some(config));
        PmaRoute {
            inner: PmaStrategy::new(controller, params),
            track,
            next_preview_s: f64::NEG_INFINITY,
            refused: 0,
        }
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        self.inner.controller()
    }

    /// Previews the core refused (0 on a valid track).
    pub fn refused(&self) -> u64 {
        self.refused
    }
}

impl<C: RouteController> Strategy for PmaRoute<C> {
    fn identity(&self) -> Identity {
        Identity {
            name: "pma-route",
            ..self.inner.identity()
        }
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        if m.time_s >= self.next_preview_s {
            self.next_preview_s = m.time_s + PREVIEW_PERIOD_S;
            if let Some(r) = preview_at(&self.track, m.position_m) {
                if let Err(e) = self.inner.controller_mut().update_route(&r) {
                    if self.refused == 0 {
                        eprintln!(
                            "pma-route: {e} at {:.0} m (fixed SOC target until the next preview)",
                            m.position_m
                        );
                    }
                    self.refused += 1;
                }
            }
        }
        self.inner.command(m, request, dt_s)
    }
}

/// The departures of `pma-route`: [`DEFAULT_CONFIG`], or the comma-separated
/// list in [`DEPARTURES_ENV`] (`none`, or any of `charge-in-acceleration`,
/// `no-forced-charge-floor`, `no-halt-charging`, `soc-feedback=K` with the
/// gain K in 1/fraction, `no-launch-boost`, `boost-above-plan=M` with the
/// SOC margin M as a fraction (`inf`: never), `charge-at-full-load`,
/// `acceleration-rho=F`, `stop-in-braking`, `store-for-climbs`,
/// `charge-on-climbs`, `engines-carry-climbs`, `descent-drain`, `leg-budget`; every
/// switch not named is off).
///
/// # Errors
/// A word that is none of these, a gain that is not a finite number ≥ 0, a
/// margin that is not a number ≥ 0, or a factor that is not finite and > 0.
pub fn config_from_env() -> anyhow::Result<RouteConfig> {
    let Ok(v) = std::env::var(DEPARTURES_ENV) else {
        return Ok(DEFAULT_CONFIG);
    };
    parse_departures(&v)
}

/// Parses a departure list (see [`config_from_env`]).
///
/// # Errors
/// As [`config_from_env`].
pub fn parse_departures(list: &str) -> anyhow::Result<RouteConfig> {
    let mut c = RouteConfig::PLAN_ONLY;
    for w in list.split(',').map(str::trim).filter(|w| !w.is_empty()) {
        match w {
            "none" => {}
            "charge-in-acceleration" => c.charge_in_acceleration = true,
            "no-forced-charge-floor" => c.no_forced_charge_floor = true,
            "no-halt-charging" => c.no_halt_charging = true,
            "no-launch-boost" => c.no_launch_boost = true,
            "charge-at-full-load" => c.charge_at_full_load = true,
            "stop-in-braking" => c.stop_in_braking = true,
            "store-for-climbs" => c.store_for_climbs = true,
            "charge-on-climbs" => c.charge_on_climbs = true,
            "engines-carry-climbs" => c.engines_carry_climbs = true,
            "descent-drain" => c.descent_drain = true,
            "leg-budget" => c.leg_budget = true,
            x if x.starts_with("boost-above-plan=") => {
                match x["boost-above-plan=".len()..].parse::<f32>() {
                    Ok(f) if f >= 0.0 => c.boost_above_plan = f,
                    _ => anyhow::bail!(
                        "{DEPARTURES_ENV}: `{x}`: the SOC margin must be a number >= 0 (inf: never)"
                    ),
                }
            }
            x if x.starts_with("acceleration-rho=") => {
                match x["acceleration-rho=".len()..].parse::<f32>() {
                    Ok(f) if f.is_finite() && f > 0.0 => c.acceleration_rho_scale = f,
                    _ => anyhow::bail!(
                        "{DEPARTURES_ENV}: `{x}`: the factor on rho must be a finite number > 0"
                    ),
                }
            }
            x => match x.strip_prefix("soc-feedback=").map(str::parse::<f32>) {
                Some(Ok(k)) if k.is_finite() && k >= 0.0 => c.soc_feedback_gain = k,
                _ => anyhow::bail!(
                    "{DEPARTURES_ENV}: `{x}` is not a departure (known: none, charge-in-acceleration, no-forced-charge-floor, no-halt-charging, soc-feedback=K with K a finite number >= 0, no-launch-boost, boost-above-plan=M with M >= 0, charge-at-full-load, acceleration-rho=F with F finite and > 0, stop-in-braking, store-for-climbs, charge-on-climbs, engines-carry-climbs, descent-drain, leg-budget)"
                ),
            },
        }
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn departures_parse_and_refuse() {
        assert_eq!(parse_departures("none").unwrap(), RouteConfig::PLAN_ONLY);
        let c = parse_departures("no-halt-charging, soc-feedback=20").unwrap();
        assert!(c.no_halt_charging && !c.charge_in_acceleration && c.soc_feedback_gain == 20.0);
        assert!(parse_departures("halt").is_err());
        assert!(parse_departures("soc-feedback=-1").is_err());
        assert!(parse_departures("soc-feedback=NaN").is_err());
        let c = parse_departures("no-launch-boost,boost-above-plan=0.03").unwrap();
        assert!(c.no_launch_boost && c.boost_above_plan == 0.03);
        assert_eq!(
            parse_departures("no-launch-boost")
                .unwrap()
                .boost_above_plan,
            f32::INFINITY
        );
        assert!(parse_departures("boost-above-plan=-0.01").is_err());
        assert!(parse_departures("boost-above-plan=NaN").is_err());
        assert!(parse_departures("acceleration-rho=0").is_err());
        assert!(parse_departures("acceleration-rho=inf").is_err());
        let c = parse_departures("charge-at-full-load,acceleration-rho=1.5").unwrap();
        assert!(c.charge_at_full_load && c.acceleration_rho_scale == 1.5);
        let c = parse_departures("stop-in-braking").unwrap();
        assert!(c.stop_in_braking && !c.no_launch_boost);
        assert!(!parse_departures("none").unwrap().stop_in_braking);
        let c = parse_departures("stop-in-braking,store-for-climbs").unwrap();
        assert!(c.store_for_climbs && c.stop_in_braking && !c.no_halt_charging);
        assert!(!parse_departures("none").unwrap().store_for_climbs);
        let c = parse_departures("charge-on-climbs").unwrap();
        assert!(c.charge_on_climbs && !c.store_for_climbs);
        assert!(!parse_departures("none").unwrap().charge_on_climbs);
        let c = parse_departures("engines-carry-climbs").unwrap();
        assert!(c.engines_carry_climbs && !c.charge_on_climbs);
        let c = parse_departures("descent-drain").unwrap();
        assert!(c.descent_drain && !c.engines_carry_climbs);
        let c = parse_departures("leg-budget").unwrap();
        assert!(c.leg_budget && !c.descent_drain);
        assert!(!parse_departures("none").unwrap().descent_drain);
        assert!(!parse_departures("none").unwrap().engines_carry_climbs);
    }

    #[test]
    fn preview_of_the_default_track_is_valid_and_ends_at_the_last_stop() {
        let t = Track::embedded("staudenbahn").unwrap();
        let r = preview_at(&t, 0.0).unwrap();
        assert_eq!(r.check(), Ok(()));
        assert_eq!(r.halt_count as usize, PREVIEW_HALTS);
        let end = t.length_m();
        let r = preview_at(&t, end - 1000.0).unwrap();
        assert_eq!(r.check(), Ok(()));
        assert!((r.point_distance_m[PREVIEW_POINTS - 1] - 1000.0).abs() < 1e-3);
        assert!(preview_at(&t, end - 5.0).is_none());
    }
}
