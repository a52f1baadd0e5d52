//! The adversarial input set of the PiL (for the WCET): every drive event
//! and mode, every limit at its edge, non-finite inputs, random bit patterns;
//! and for the route mode the same set with adversarial route previews
//! loaded ([`adversarial_previews`]: steep descents, a saw-tooth, every halt,
//! points bunched so that the plan lookup scans them all, a plan that
//! expires within a few steps, and refused ones).

use super::controller::{PilController, PilFigures};
use crate::controller::CoreController;
use anyhow::{Context, Result};
use pma_core::params::{Params, ValidParams};
use pma_core::route::{RouteConfig, RoutePreview, ALTITUDE_LIMIT_M, PREVIEW_HALTS, PREVIEW_POINTS};
use pma_core::signals::{BatteryInputs, Inputs, Outputs, UnitInputs, MAX_UNITS};

/// A plausible two-unit input set: the base of [`adversarial_inputs`].
pub fn nominal_inputs(params: &Params) -> Inputs {
    let unit = UnitInputs {
        engine_speed_radps: 150.0,
        mg_speed_radps: 150.0,
        engine_running: true,
        engine_fault: false,
        engine_max_power_w: params.engine_rated_power_w,
        pto_power_w: 10_000.0,
        mg_max_motor_power_w: params.mg_rated_power_w * params.mg_overload_factor,
        mg_max_generator_power_w: params.mg_rated_power_w * params.mg_overload_factor,
        mg_temperature_k: 330.0,
        mg_derated: false,
        mg_fault: false,
        gearbox_max_power_w: 600_000.0,
        gearbox_min_power_w: -600_000.0,
        gear: 3,
        clutch_closed: true,
    };
    let battery = BatteryInputs {
        soc: 0.55,
        voltage_v: 670.0,
        current_a: 0.0,
        max_discharge_current_a: params.battery_max_current_a,
        max_charge_current_a: params.battery_max_current_a,
        connected: true,
        fault: false,
        aux_power_w: 15_000.0,
    };
    Inputs {
        traction_power_request_w: 0.0,
        vehicle_speed_mps: 0.0,
        grade_rad: 0.0,
        units: [unit; MAX_UNITS],
        batteries: [battery; MAX_UNITS],
    }
}

/// How one adversarial step is made from its template.
#[derive(Clone, Copy, Debug)]
pub enum Edit {
    /// The template, with battery current, voltage and SOC made consistent
    /// with the last commanded MG power (so that the plausibility checks pass
    /// unless the step means them to fail).
    Consistent,
    /// As [`Edit::Consistent`], then this edit (a limit at its edge, a fault).
    Apply(fn(&mut Inputs)),
    /// As [`Edit::Consistent`], then float input number `.0` (see
    /// [`float_input_mut`]) set to `.1` (NaN, ±inf, ±f32::MAX).
    Field(usize, f32),
    /// The template exactly as it is (random bit patterns).
    Raw,
}

/// One adversarial case: a fresh controller (both sides restarted), then
/// these steps.
#[derive(Clone, Debug)]
pub struct AdversarialCase {
    /// What the case exercises.
    pub name: String,
    /// Templates and how to finish them.
    pub steps: Vec<(Inputs, Edit)>,
}

/// Number of float inputs addressed by [`float_input_mut`].
pub const FLOAT_INPUTS: usize = 18;

/// Float input number `k` of unit 0 / battery 0 / the top level.
pub fn float_input_mut(i: &mut Inputs, k: usize) -> &mut f32 {
    let (u, b) = (&mut i.units[0], &mut i.batteries[0]);
    match k {
        0 => &mut i.traction_power_request_w,
        1 => &mut i.vehicle_speed_mps,
        2 => &mut u.engine_speed_radps,
        3 => &mut u.mg_speed_radps,
        4 => &mut u.engine_max_power_w,
        5 => &mut u.pto_power_w,
        6 => &mut u.mg_max_motor_power_w,
        7 => &mut u.mg_max_generator_power_w,
        8 => &mut u.mg_temperature_k,
        9 => &mut u.gearbox_max_power_w,
        10 => &mut u.gearbox_min_power_w,
        11 => &mut b.soc,
        12 => &mut b.voltage_v,
        13 => &mut b.current_a,
        14 => &mut b.max_discharge_current_a,
        15 => &mut b.max_charge_current_a,
        16 => &mut b.aux_power_w,
        _ => &mut i.grade_rad,
    }
}

/// Adversarial cases for the WCET (DESIGN §8): a sweep over traction request,
/// speed and SOC (every drive event and mode; each point held for a few steps
/// so hysteresis and state machines move), every reported limit at zero or
/// its edge and every component fault (alone, then accumulated), every float
/// input non-finite or huge in turn, and random bit patterns (fixed-seed
/// xorshift, reproducible). Each case starts from a fresh controller so that a
/// latched safe mode in one case does not hide the paths of the next.
pub fn adversarial_cases(params: &Params) -> Vec<AdversarialCase> {
    let base = nominal_inputs(params);
    let mut cases = Vec::new();
    let requests = [
        -2.0e6, -8.0e5, -4.0e5, -1.0e5, -1.0e4, 0.0, 1.0e4, 5.0e4, 1.5e5, 3.0e5, 6.0e5, 9.0e5,
        2.0e6,
    ];
    let speeds = [0.0, 0.3, 3.0, 12.0, 22.0, 33.0, 40.0];
    for &soc in &[0.0, 0.15, 0.3, 0.45, 0.55, 0.7, 0.9, 1.0] {
        let mut steps = Vec::new();
        for &speed in &speeds {
            for &req in &requests {
                let mut i = base;
                i.traction_power_request_w = req;
                i.vehicle_speed_mps = speed;
                let w = speed * 8.0;
                for u in i.units.iter_mut() {
                    u.engine_speed_radps = w.max(73.0);
                    u.mg_speed_radps = w;
                }
                for b in i.batteries.iter_mut() {
                    b.soc = soc;
                }
                for _ in 0..3 {
                    steps.push((i, Edit::Consistent));
                }
            }
        }
        cases.push(AdversarialCase {
            name: format!("sweep at SOC {soc}"),
            steps,
        });
    }
    let edits: [fn(&mut Inputs); 16] = [
        |i| i.units.iter_mut().for_each(|u| u.engine_max_power_w = 0.0),
        |i| {
            i.units
                .iter_mut()
                .for_each(|u| u.mg_max_motor_power_w = 0.0)
        },
        |i| {
            i.units
                .iter_mut()
                .for_each(|u| u.mg_max_generator_power_w = 0.0)
        },
        |i| i.units.iter_mut().for_each(|u| u.gearbox_max_power_w = 0.0),
        |i| i.units.iter_mut().for_each(|u| u.gearbox_min_power_w = 0.0),
        |i| i.units.iter_mut().for_each(|u| u.pto_power_w = 1.0e6),
        |i| i.units.iter_mut().for_each(|u| u.mg_derated = true),
        |i| i.units.iter_mut().for_each(|u| u.mg_fault = true),
        |i| i.units.iter_mut().for_each(|u| u.engine_fault = true),
        |i| i.units.iter_mut().for_each(|u| u.engine_running = false),
        |i| i.units.iter_mut().for_each(|u| u.gear = 0),
        |i| i.units.iter_mut().for_each(|u| u.gear = u8::MAX),
        |i| {
            i.batteries
                .iter_mut()
                .for_each(|b| b.max_discharge_current_a = 0.0)
        },
        |i| {
            i.batteries
                .iter_mut()
                .for_each(|b| b.max_charge_current_a = 0.0)
        },
        |i| i.batteries.iter_mut().for_each(|b| b.fault = true),
        |i| i.batteries.iter_mut().for_each(|b| b.connected = false),
    ];
    for &req in &[-8.0e5, 0.0, 1.5e5, 9.0e5] {
        for &speed in &[0.0, 15.0] {
            let mut t = base;
            t.traction_power_request_w = req;
            t.vehicle_speed_mps = speed;
            // Each limit or fault alone, from a fresh controller...
            for (k, &e) in edits.iter().enumerate() {
                cases.push(AdversarialCase {
                    name: format!("edit {k} alone at {req} W, {speed} m/s"),
                    steps: vec![
                        (t, Edit::Consistent),
                        (t, Edit::Apply(e)),
                        (t, Edit::Apply(e)),
                    ],
                });
            }
            // ...and all of them accumulated.
            let mut steps = vec![(t, Edit::Consistent)];
            for &e in &edits {
                e(&mut t);
                steps.push((t, Edit::Consistent));
                steps.push((t, Edit::Consistent));
            }
            cases.push(AdversarialCase {
                name: format!("edits accumulated at {req} W, {speed} m/s"),
                steps,
            });
        }
    }
    for bad in [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        -f32::MAX,
    ] {
        for field in 0..FLOAT_INPUTS {
            let mut t = base;
            t.traction_power_request_w = 2.0e5;
            t.vehicle_speed_mps = 15.0;
            cases.push(AdversarialCase {
                name: format!("input {field} = {bad}"),
                steps: vec![
                    (t, Edit::Consistent),
                    (t, Edit::Field(field, bad)),
                    (t, Edit::Field(field, bad)),
                    (t, Edit::Consistent),
                ],
            });
        }
    }
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for c in 0..4 {
        let mut steps = Vec::new();
        for _ in 0..100 {
            let mut i = base;
            let mut f = || f32::from_bits(next() as u32);
            i.traction_power_request_w = f();
            i.vehicle_speed_mps = f();
            for u in i.units.iter_mut() {
                u.engine_speed_radps = f();
                u.mg_speed_radps = f();
                u.engine_max_power_w = f();
                u.pto_power_w = f();
                u.mg_max_motor_power_w = f();
                u.mg_max_generator_power_w = f();
                u.mg_temperature_k = f();
                u.gearbox_max_power_w = f();
                u.gearbox_min_power_w = f();
            }
            for b in i.batteries.iter_mut() {
                b.soc = f();
                b.voltage_v = f();
                b.current_a = f();
                b.max_discharge_current_a = f();
                b.max_charge_current_a = f();
                b.aux_power_w = f();
            }
            let bits = next();
            for (k, u) in i.units.iter_mut().enumerate() {
                u.engine_running = bits >> k & 1 != 0;
                u.engine_fault = bits >> (k + 4) & 1 != 0 && bits >> 40 & 7 == 0;
                u.mg_fault = bits >> (k + 8) & 1 != 0 && bits >> 43 & 7 == 0;
                u.mg_derated = bits >> (k + 12) & 1 != 0;
                u.clutch_closed = bits >> (k + 16) & 1 != 0;
                u.gear = (bits >> (24 + 2 * k)) as u8 % 8;
            }
            for (k, b) in i.batteries.iter_mut().enumerate() {
                b.connected = bits >> (k + 32) & 7 != 0;
                b.fault = bits >> (k + 36) & 15 == 0;
            }
            steps.push((i, Edit::Raw));
        }
        cases.push(AdversarialCase {
            name: format!("random bit patterns {c}"),
            steps,
        });
    }
    cases
}

/// Every input of [`adversarial_cases`] as the firmware would first see it
/// (battery signals filled from a zero MG power): for tests of the set itself.
pub fn adversarial_inputs(params: &Params) -> Vec<Inputs> {
    let valid = params.validate().ok();
    adversarial_cases(params)
        .iter()
        .flat_map(|c| c.steps.iter())
        .map(|(t, e)| {
            let mut b = BatteryLoop::new(t);
            match valid {
                Some(v) => b.finish(t, *e, &Outputs::default(), &v),
                None => *t,
            }
        })
        .collect()
}

/// Battery signals consistent with the commanded MG power: the pack's
/// equivalent circuit (eq. 12, the core's own [`BatteryAtSoc`]) gives the
/// terminal voltage at the current that carries MG electric power (η = 0.93
/// on the right side in each direction, DESIGN §3) plus the auxiliaries; SOC
/// follows by coulomb counting (eq. 16).
///
/// [`BatteryAtSoc`]: pma_core::efficiency::BatteryAtSoc
struct BatteryLoop {
    soc: [f32; MAX_UNITS],
}

impl BatteryLoop {
    fn new(first: &Inputs) -> Self {
        let mut soc = [0.0; MAX_UNITS];
        for (s, b) in soc.iter_mut().zip(first.batteries.iter()) {
            *s = b.soc;
        }
        BatteryLoop { soc }
    }

    fn finish(&mut self, t: &Inputs, edit: Edit, last: &Outputs, p: &ValidParams) -> Inputs {
        let mut i = *t;
        if let Edit::Raw = edit {
            return i;
        }
        const ETA: f32 = 0.93;
        for (j, b) in i.batteries.iter_mut().enumerate() {
            let pm = last.units[j].mg_power_w;
            let pe = if pm >= 0.0 { pm / ETA } else { pm * ETA };
            let m = pma_core::efficiency::BatteryAtSoc::new(
                &p.maps,
                self.soc[j].clamp(0.0, 1.0),
                f32::from(p.battery_cells_series),
                p.battery_resistance_scale,
                1.0,
            );
            let power = pe + b.aux_power_w;
            let mut current = power / m.ocv_v;
            for _ in 0..4 {
                let v = m.terminal_voltage_v(current);
                current = power / v.max(1.0);
            }
            b.soc = self.soc[j];
            b.current_a = current;
            b.voltage_v = m.terminal_voltage_v(current);
            self.soc[j] -= current * p.ts_s / p.battery_capacity_as;
        }
        match edit {
            Edit::Apply(e) => e(&mut i),
            Edit::Field(k, v) => *float_input_mut(&mut i, k) = v,
            Edit::Consistent | Edit::Raw => {}
        }
        i
    }
}

/// Runs every case of [`adversarial_cases`] through `ctl`, each from a fresh
/// controller on both sides (the route mode off, if it was on); returns
/// their figures.
///
/// # Errors
/// Link failures.
pub fn run_adversarial(ctl: &mut PilController) -> Result<PilFigures> {
    let params = ctl.params;
    if ctl.route_mode().is_some() {
        ctl.try_set_route_mode(None)?;
    }
    ctl.reset_figures();
    for case in adversarial_cases(params.params()) {
        ctl.restart()
            .with_context(|| format!("restarting for case `{}`", case.name))?;
        let Some((first, _)) = case.steps.first() else {
            continue;
        };
        let mut battery = BatteryLoop::new(first);
        let mut last = Outputs::default();
        for (t, e) in &case.steps {
            let i = battery.finish(t, *e, &last, &params);
            last = ctl.step(&i);
        }
        if let Some(e) = ctl.take_error() {
            return Err(e.context(format!("adversarial case `{}`", case.name)));
        }
    }
    Ok(ctl.reset_figures())
}

/// One adversarial route preview.
#[derive(Clone, Debug)]
pub struct AdversarialPreview {
    /// What it exercises.
    pub name: &'static str,
    /// The preview.
    pub preview: RoutePreview,
}

/// Every profile point and halt in use, each halt near the far end (the
/// plan's lookup scans all points for each halt), `altitude(i)` at point `i`
/// and `speed(i)` from it, points `spacing_m` apart.
fn full_preview(
    spacing_m: f32,
    altitude: impl Fn(usize) -> f32,
    speed: impl Fn(usize) -> f32,
) -> RoutePreview {
    let mut r = RoutePreview {
        point_count: PREVIEW_POINTS as u8,
        halt_count: PREVIEW_HALTS as u8,
        ..RoutePreview::default()
    };
    for i in 0..PREVIEW_POINTS {
        r.point_distance_m[i] = spacing_m * i as f32;
        r.altitude_m[i] = altitude(i);
        r.speed_limit_mps[i] = speed(i);
    }
    let end = r.point_distance_m[PREVIEW_POINTS - 1];
    for j in 0..PREVIEW_HALTS {
        r.halt_distance_m[j] = end - spacing_m * 0.5 * (PREVIEW_HALTS - 1 - j) as f32 / 8.0;
    }
    r
}

/// Adversarial route previews for the WCET of the route mode: the largest
/// previews (32 points, 8 halts at the far end) with descents all the way
/// (within and beyond what the recuperation chain can carry: the target at
/// its floor), a saw-tooth of climbs and descents, a level line, a
/// standstill speed limit; 31 points bunched in the first 0.31 m so that
/// every later step's lookup scans all of them; a two-point plan that
/// expires within a few steps at speed; and previews refused at their last
/// field (every rule checked before the refusal) or at their first.
pub fn adversarial_previews() -> Vec<AdversarialPreview> {
    let n = (PREVIEW_POINTS - 1) as f32;
    let descent = |i: usize| ALTITUDE_LIMIT_M - 2.0 * ALTITUDE_LIMIT_M * i as f32 / n;
    let mut out = vec![
        AdversarialPreview {
            name: "steep descent, every halt at the far end",
            preview: full_preview(1_000.0, descent, |_| 40.0),
        },
        AdversarialPreview {
            name: "gentle descent (within the chain's power)",
            preview: full_preview(1_600.0, |i| 500.0 - 3.0 * i as f32, |_| 22.0),
        },
        AdversarialPreview {
            name: "saw-tooth of climbs and descents",
            preview: full_preview(
                1_500.0,
                |i| if i % 2 == 0 { 300.0 } else { 260.0 },
                |i| 10.0 + i as f32,
            ),
        },
        AdversarialPreview {
            name: "level line",
            preview: full_preview(1_600.0, |_| 120.0, |_| 33.0),
        },
        AdversarialPreview {
            name: "speed limit 0 (standstill) on a descent",
            preview: full_preview(1_000.0, descent, |_| 0.0),
        },
    ];
    // 31 points in the first 0.31 m, the last at 50 km; the halts at the end
    let mut bunched = full_preview(1.0, descent, |_| 30.0);
    for i in 0..PREVIEW_POINTS - 1 {
        bunched.point_distance_m[i] = 0.01 * i as f32;
    }
    bunched.point_distance_m[PREVIEW_POINTS - 1] = 50_000.0;
    for j in 0..PREVIEW_HALTS {
        bunched.halt_distance_m[j] = 49_000.0 + 100.0 * j as f32;
    }
    out.push(AdversarialPreview {
        name: "points bunched at the start (the lookup scans them all)",
        preview: bunched,
    });
    let mut expiring = RoutePreview {
        point_count: 2,
        halt_count: 1,
        ..RoutePreview::default()
    };
    expiring.point_distance_m[1] = 0.5;
    expiring.altitude_m = [10.0; PREVIEW_POINTS];
    expiring.altitude_m[1] = 0.0;
    expiring.speed_limit_mps = [20.0; PREVIEW_POINTS];
    expiring.halt_distance_m[0] = 0.5;
    out.push(AdversarialPreview {
        name: "two points over 0.5 m (expires within a few steps at speed)",
        preview: expiring,
    });
    let mut last_halt_nan = full_preview(1_000.0, descent, |_| 40.0);
    last_halt_nan.halt_distance_m[PREVIEW_HALTS - 1] = f32::NAN;
    out.push(AdversarialPreview {
        name: "refused at the last halt (NaN)",
        preview: last_halt_nan,
    });
    let mut unsorted = full_preview(1_000.0, descent, |_| 40.0);
    unsorted.point_distance_m[PREVIEW_POINTS - 1] = 0.0;
    out.push(AdversarialPreview {
        name: "refused at the last point (unsorted)",
        preview: unsorted,
    });
    out.push(AdversarialPreview {
        name: "refused at once (point count beyond the array)",
        preview: RoutePreview {
            point_count: u8::MAX,
            ..RoutePreview::default()
        },
    });
    out
}

/// The departures the route-mode set cycles through, case by case: the
/// plan alone, `pma-route`'s default, and every departure at once (the SOC
/// feedback on ϱ and ϱ halved while accelerating).
pub const ADVERSARIAL_ROUTE_CONFIGS: [RouteConfig; 3] = [
    RouteConfig::PLAN_ONLY,
    crate::strategies::pma_route::DEFAULT_CONFIG,
    RouteConfig {
        charge_in_acceleration: true,
        no_forced_charge_floor: true,
        no_halt_charging: true,
        soc_feedback_gain: 20.0,
        no_launch_boost: true,
        boost_above_plan: 0.0,
        charge_at_full_load: true,
        acceleration_rho_scale: 0.5,
        stop_in_braking: true,
        store_for_climbs: true,
        charge_on_climbs: true,
        engines_carry_climbs: true,
        descent_drain: true,
        leg_budget: true,
    },
];

/// The route mode on the adversarial set: every case of
/// [`adversarial_cases`] once with each of [`adversarial_previews`], from a
/// fresh controller in route mode (the departures of
/// [`ADVERSARIAL_ROUTE_CONFIGS`] in turn); the preview is sent before the
/// first step and again after it (planned then with the auxiliaries the
/// first step measured). Returns their figures, the `update_route` counts
/// among them; the route mode is left off.
///
/// # Errors
/// Link failures.
pub fn run_adversarial_route(ctl: &mut PilController) -> Result<PilFigures> {
    let params = ctl.params;
    ctl.reset_figures();
    let cases = adversarial_cases(params.params());
    let mut k = 0usize;
    for p in adversarial_previews() {
        for case in &cases {
            let config = ADVERSARIAL_ROUTE_CONFIGS[k % ADVERSARIAL_ROUTE_CONFIGS.len()];
            k += 1;
            let what = || format!("case `{}` with preview `{}`", case.name, p.name);
            ctl.try_set_route_mode(Some(config)).with_context(what)?;
            ctl.restart().with_context(what)?;
            let Some((first, _)) = case.steps.first() else {
                continue;
            };
            // refused previews belong to the set: both sides' statuses are
            // compared inside, the outcome itself is not needed here
            let _ = ctl.try_update_route(&p.preview).with_context(what)?;
            let mut battery = BatteryLoop::new(first);
            let mut last = Outputs::default();
            for (n, (t, e)) in case.steps.iter().enumerate() {
                let i = battery.finish(t, *e, &last, &params);
                last = ctl.step(&i);
                if n == 0 {
                    let _ = ctl.try_update_route(&p.preview).with_context(what)?;
                }
            }
            if let Some(e) = ctl.take_error() {
                return Err(e.context(what()));
            }
        }
    }
    ctl.try_set_route_mode(None)?;
    Ok(ctl.reset_figures())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pma_core::wire::{encode, MAX_FRAME_LEN};

    #[test]
    fn adversarial_set_covers_non_finite_and_faults() {
        let p = Params::vt642();
        let v = adversarial_inputs(&p);
        assert!(v.iter().any(|i| i.vehicle_speed_mps.is_nan()));
        assert!(v.iter().any(|i| i.batteries[0].soc == f32::INFINITY));
        assert!(v.iter().any(|i| i.units.iter().all(|u| u.engine_fault)));
        assert!(v.iter().any(|i| i.batteries.iter().all(|b| !b.connected)));
        assert!(v.iter().any(|i| i.traction_power_request_w < 0.0));
        // Deterministic: the same set every time.
        let w = adversarial_inputs(&p);
        assert_eq!(v.len(), w.len());
        assert!(v.iter().zip(&w).all(|(a, b)| compare_inputs_bits(a, b)));
    }

    /// The set holds what it says: the accepted previews pass the core's
    /// check, the refused ones fail it where their names say, the bunched
    /// one makes the lookup scan to the last interval after 0.31 m, the
    /// short one expires after 0.5 m.
    #[test]
    fn adversarial_previews_are_what_they_claim() {
        use pma_core::route::{PreviewField, RoutePlanner, RouteStatus};
        let v = adversarial_previews();
        let by = |name: &str| &v.iter().find(|p| p.name.starts_with(name)).unwrap().preview;
        for p in &v[..7] {
            assert_eq!(p.preview.check(), Ok(()), "{}", p.name);
        }
        let e = by("refused at the last halt").check().unwrap_err();
        assert_eq!(e.field, PreviewField::HaltDistance(PREVIEW_HALTS as u8 - 1));
        let e = by("refused at the last point").check().unwrap_err();
        assert_eq!(
            e.field,
            PreviewField::PointDistance(PREVIEW_POINTS as u8 - 1)
        );
        let e = by("refused at once").check().unwrap_err();
        assert_eq!(e.field, PreviewField::PointCount);
        let steep = by("steep descent");
        assert_eq!(steep.altitude_m[0], ALTITUDE_LIMIT_M);
        assert_eq!(steep.altitude_m[PREVIEW_POINTS - 1], -ALTITUDE_LIMIT_M);
        let p = Params::vt642().validate().unwrap();
        let mut pl = RoutePlanner::new(&p);
        pl.update(steep).unwrap();
        // beyond the chain's power all the way: the target at its floor
        assert_eq!(pl.plan.target[0], p.soc_min + p.soc_trigger_band);
        pl.update(by("two points")).unwrap();
        let mut steps = 0;
        while pl.status == RouteStatus::Planned {
            pl.step(20.0, p.ts_s, 0.0);
            steps += 1;
        }
        // 0.2 m per step: past 0.5 m at the third step
        assert_eq!(steps, 3);
        assert_eq!(pl.status, RouteStatus::Expired);
    }

    fn compare_inputs_bits(a: &Inputs, b: &Inputs) -> bool {
        let (mut fa, mut fb) = ([0u8; MAX_FRAME_LEN], [0u8; MAX_FRAME_LEN]);
        let na = encode(a, &mut fa).unwrap();
        let nb = encode(b, &mut fb).unwrap();
        fa[..na] == fb[..nb]
    }
}
