//! The route mode in the controller: with a level preview and no
//! departures it is the publication's PMA bit for bit; a descent ahead
//! lowers the SOC target the charge trigger uses.

mod common;

use common::*;
use pma_core::efficiency::BatteryAtSoc;
use pma_core::route::{RouteConfig, RoutePreview, RouteStatus, PREVIEW_POINTS};
use pma_core::signals::Mode;
use pma_core::Pma;

fn preview(drop_m: f32) -> RoutePreview {
    let mut r = RoutePreview {
        point_count: PREVIEW_POINTS as u8,
        ..RoutePreview::default()
    };
    for i in 0..PREVIEW_POINTS {
        r.point_distance_m[i] = 500.0 * i as f32;
        // level, then the last 5 km fall by `drop_m`
        let f = ((i as f32 - 21.0) / 10.0).clamp(0.0, 1.0);
        r.altitude_m[i] = 500.0 - drop_m * f;
    }
    r.speed_limit_mps = [25.0; PREVIEW_POINTS];
    r
}

#[test]
fn level_preview_without_departures_is_the_publications_pma() {
    let p = params();
    let mut a: Pma = Pma::new(p);
    let mut b: Pma = Pma::new(p);
    b.set_route_mode(Some(RouteConfig::PLAN_ONLY));
    b.update_route(&preview(0.0)).unwrap();
    let (mut current, mut soc) = (0.0f32, 0.40f32);
    let cap_as = p.battery_capacity_ah * 3600.0;
    let mut gear = [0u8; 2];
    let mut charged = 0;
    for k in 0..3000 {
        let t = k as f32 * 0.01;
        let v = (5.0 + t).min(20.0);
        let req = if t < 10.0 { 700e3 } else { 150e3 };
        let bat = BatteryAtSoc::new(&VT, soc, 181.0, p.battery_resistance_scale, 1.0);
        let mut x = nominal(v, req, soc);
        for (i, g) in gear.iter().enumerate() {
            x.units[i].gear = *g;
            x.batteries[i].current_a = current;
            x.batteries[i].voltage_v = bat.terminal_voltage_v(current);
        }
        let (oa, ob) = (a.step(&x), b.step(&x));
        assert_eq!(format!("{oa:?}"), format!("{ob:?}"), "step {k}");
        assert_ne!(oa.mode, Mode::Safe, "step {k}");
        gear = [oa.units[0].gear_request, oa.units[1].gear_request];
        current = bat.current_exact_a(oa.diagnostics.battery_power_w / 2.0);
        soc -= current * 0.01 / cap_as;
        charged += usize::from(oa.mode == Mode::Charge);
    }
    assert_eq!(b.route().status, RouteStatus::Planned);
    // the case exercises the trigger: 0.40 is below 0.55 − SOC_Rec − band
    assert!(charged > 0);
}

#[test]
fn a_descent_ahead_lowers_the_trigger_target() {
    let p = params();
    let mut b: Pma = Pma::new(p);
    b.set_route_mode(Some(RouteConfig::PLAN_ONLY));
    // 150 m down: m·g·h ≈ 83 t·9.81·150 = 122 MJ, well over a few points
    // of the 438 MJ battery even after the chain's losses and the resistance
    b.update_route(&preview(150.0)).unwrap();
    let x = nominal(20.0, 150e3, 0.52);
    b.step(&x);
    let t = b.soc_control().soc_target;
    assert!(t < p.soc_target - 0.05, "{t}");
    // so 0.52 no longer triggers charging
    assert!(!b.step(&x).mode.eq(&Mode::Charge));
    // a refused preview falls back to SOC_Trg at the next step
    let mut bad = preview(150.0);
    bad.speed_limit_mps[3] = f32::NAN;
    assert!(b.update_route(&bad).is_err());
    b.step(&x);
    assert_eq!(b.soc_control().soc_target, p.soc_target);
}

/// Counts the steps of a 3 s launch (500 kW, below the two engines' 700
/// kW, from 5 m/s) at `soc` in each mode, with `config` and a level preview.
fn launch_modes(config: RouteConfig, soc: f32) -> (usize, usize) {
    let p = params();
    let mut b: Pma = Pma::new(p);
    b.set_route_mode(Some(config));
    b.update_route(&preview(0.0)).unwrap();
    let bat = BatteryAtSoc::new(&VT, soc, 181.0, p.battery_resistance_scale, 1.0);
    let mut gear = [0u8; 2];
    let (mut combined, mut steps) = (0, 0);
    for k in 0..300 {
        let v = 5.0 + 0.01 * k as f32;
        let mut x = nominal(v, 500e3, soc);
        for (i, g) in gear.iter().enumerate() {
            x.units[i].gear = *g;
            x.batteries[i].voltage_v = bat.terminal_voltage_v(0.0);
        }
        let o = b.step(&x);
        gear = [o.units[0].gear_request, o.units[1].gear_request];
        if o.drive_event == pma_core::signals::DriveEvent::Acceleration {
            steps += 1;
            combined += usize::from(o.mode == Mode::Combined);
        }
    }
    (combined, steps)
}

#[test]
fn no_launch_boost_leaves_the_launch_to_the_engines_unless_above_the_plan() {
    // the publication's Ω boosts this launch from the battery
    let (c, n) = launch_modes(RouteConfig::PLAN_ONLY, 0.55);
    assert!(n > 200 && c > n / 2, "{c} of {n}");
    let no_boost = RouteConfig {
        no_launch_boost: true,
        ..RouteConfig::PLAN_ONLY
    };
    // the engines can deliver 500 kW: never Combined
    let (c, n) = launch_modes(no_boost, 0.55);
    assert!(n > 200 && c == 0, "{c} of {n}");
    // the boost is back above the plan (SOC 0.60 against the level plan's
    // 0.55) with the margin 0, not with the margin ∞ (the default)
    let (c, _) = launch_modes(no_boost, 0.60);
    assert_eq!(c, 0);
    let above = RouteConfig {
        boost_above_plan: 0.0,
        ..no_boost
    };
    let (c, n) = launch_modes(above, 0.60);
    assert!(c > n / 2, "{c} of {n}");
    let (c, _) = launch_modes(above, 0.54);
    assert_eq!(c, 0);
}

/// The engines' `engine_on` commands after 0.5 s of braking (−300 kW from
/// 20 m/s, both engines running, SOC 0.50) with `start_stop` and the
/// route mode's `stop_in_braking` set to `stop`.
fn braking_engines_on(start_stop: pma_core::params::StartStop, stop: bool) -> [bool; 2] {
    let mut q = pma_core::params::Params::vt642();
    q.start_stop = start_stop;
    let p = q.validate().unwrap();
    let mut b: Pma = Pma::new(p);
    b.set_route_mode(Some(RouteConfig {
        stop_in_braking: stop,
        ..RouteConfig::PLAN_ONLY
    }));
    b.update_route(&preview(0.0)).unwrap();
    let mut o = b.step(&nominal(20.0, -300e3, 0.50));
    for k in 1..50 {
        o = b.step(&nominal(20.0 - 0.01 * k as f32, -300e3, 0.50));
    }
    assert_eq!(o.drive_event, pma_core::signals::DriveEvent::Deceleration);
    assert_eq!(o.mode, Mode::Recuperation);
    [o.units[0].engine_on, o.units[1].engine_on]
}

#[test]
fn stop_in_braking_stops_running_engines_only_with_start_stop_always() {
    use pma_core::params::StartStop;
    // Table 3: braking keeps the running engines as they are
    assert_eq!(braking_engines_on(StartStop::Always, false), [true, true]);
    // the departure stops them (start/stop always, SOC 0.50 above its 0.35)
    assert_eq!(braking_engines_on(StartStop::Always, true), [false, false]);
    // with start/stop off or at halts only it changes nothing
    assert_eq!(braking_engines_on(StartStop::Off, true), [true, true]);
    assert_eq!(braking_engines_on(StartStop::Halt, true), [true, true]);
}
