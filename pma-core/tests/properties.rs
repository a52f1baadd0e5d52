//! Property tests over random inputs, non-finite and out-of-range values
//! included: no panic, finite outputs, demands inside the reported limits,
//! P_ICE + P_MG = P_D, the traction delivered when feasible, no charging
//! mode above SOC_max, no pure electric driving the battery cannot deliver.

mod common;

use common::*;
use pma_core::efficiency::BatteryAtSoc;
use pma_core::params::{Params, StartStop, Topology};
use pma_core::signals::{
    BatteryInputs, DriveEvent, FaultFlags, Inputs, Mode, Outputs, UnitInputs, MAX_UNITS,
};
use pma_core::Pma;
use proptest::prelude::*;

/// A value: mostly inside `lo..hi`, sometimes far outside, NaN or infinite.
fn val(lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    prop_oneof![
        12 => lo..hi,
        1 => -1e9f32..1e9f32,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
    ]
}

/// Mostly `false`.
fn rare() -> impl Strategy<Value = bool> {
    prop::bool::weighted(0.08)
}

fn unit() -> impl Strategy<Value = UnitInputs> {
    (
        (
            val(0.0, 230.0),
            val(0.0, 230.0),
            prop::bool::weighted(0.9),
            rare(),
            val(0.0, 400e3),
            val(0.0, 30e3),
        ),
        (
            val(0.0, 320e3),
            val(0.0, 320e3),
            val(280.0, 420.0),
            rare(),
            rare(),
        ),
        (val(0.0, 800e3), val(-800e3, 0.0), 0u8..9, any::<bool>()),
    )
        .prop_map(|(a, b, c)| UnitInputs {
            engine_speed_radps: a.0,
            mg_speed_radps: a.1,
            engine_running: a.2,
            engine_fault: a.3,
            engine_max_power_w: a.4,
            pto_power_w: a.5,
            mg_max_motor_power_w: b.0,
            mg_max_generator_power_w: b.1,
            mg_temperature_k: b.2,
            mg_derated: b.3,
            mg_fault: b.4,
            gearbox_max_power_w: c.0,
            gearbox_min_power_w: c.1,
            gear: c.2,
            clutch_closed: c.3,
        })
}

fn battery() -> impl Strategy<Value = BatteryInputs> {
    (
        val(0.0, 1.0),
        val(550.0, 780.0),
        val(-400.0, 400.0),
        val(0.0, 350.0),
        val(0.0, 350.0),
        prop::bool::weighted(0.95),
        rare(),
        val(0.0, 40e3),
    )
        .prop_map(|t| BatteryInputs {
            soc: t.0,
            voltage_v: t.1,
            current_a: t.2,
            max_discharge_current_a: t.3,
            max_charge_current_a: t.4,
            connected: t.5,
            fault: t.6,
            aux_power_w: t.7,
        })
}

fn inputs() -> impl Strategy<Value = Inputs> {
    (
        val(-1.5e6, 1.5e6),
        val(0.0, 35.0),
        prop::array::uniform4(unit()),
        prop::array::uniform4(battery()),
    )
        .prop_map(|(r, v, u, b)| Inputs {
            traction_power_request_w: r,
            vehicle_speed_mps: v,
            grade_rad: 0.0,
            units: u,
            batteries: b,
        })
}

/// Consistent inputs (physical ranges, voltage matching SOC and current):
/// reach the optimisation rather than Safe mode.
fn healthy() -> impl Strategy<Value = Inputs> {
    (
        -1.2e6f32..1.5e6,
        0.0f32..35.0,
        0.05f32..0.95,
        0.0f32..350.0,
        0.0f32..350.0,
        50e3f32..390e3,
        50e3f32..320e3,
        0.0f32..40e3,
        any::<bool>(),
        prop::bool::weighted(0.2),
    )
        .prop_map(
            |(r, v, soc, idis, ichg, emax, mgmax, aux, running, derated)| {
                let mut x = nominal(v, r, soc);
                for i in 0..2 {
                    x.units[i].engine_max_power_w = if running { emax } else { 0.0 };
                    x.units[i].engine_running = running;
                    x.units[i].mg_max_motor_power_w = mgmax;
                    x.units[i].mg_max_generator_power_w = mgmax;
                    x.units[i].mg_derated = derated;
                    x.batteries[i].max_discharge_current_a = idis;
                    x.batteries[i].max_charge_current_a = ichg;
                    x.batteries[i].aux_power_w = aux;
                }
                x
            },
        )
}

fn params_strategy() -> impl Strategy<Value = Params> {
    (
        prop_oneof![
            Just(Topology::Synchronous),
            Just(Topology::SharedBattery),
            Just(Topology::OneEngineRemoved),
            Just(Topology::Individual)
        ],
        prop_oneof![
            Just(StartStop::Off),
            Just(StartStop::Halt),
            Just(StartStop::Always)
        ],
        2usize..=MAX_UNITS,
    )
        .prop_map(|(t, s, n)| {
            let mut p = Params::vt642();
            p.topology = t;
            p.start_stop = s;
            p.units = if t == Topology::Synchronous { 2 } else { n };
            p
        })
}

fn outputs_finite(o: &Outputs) -> bool {
    let d = &o.diagnostics;
    o.units
        .iter()
        .all(|u| u.engine_power_w.is_finite() && u.mg_power_w.is_finite())
        && [
            o.friction_brake_power_w,
            o.propelling_demand_w,
            d.psi,
            d.psi_min,
            d.psi_max,
            d.omega_max,
            d.charge_factor,
            d.soc_rec_calc,
            d.f_rec,
            d.traction_power_w,
            d.battery_power_w,
            d.fuel_power_w,
        ]
        .iter()
        .all(|x| x.is_finite())
}

/// A limit as the controller must read it: non-finite or negative → 0.
fn lim(x: f32) -> f32 {
    if x.is_finite() && x > 0.0 {
        x
    } else {
        0.0
    }
}

/// The auxiliary power as the controller must read it (its input
/// sanitiser): a finite value clamped to `[0, 10 × installed power]`, a
/// non-finite one replaced by the last valid value (0 before the first).
/// The auxiliaries are served whatever the sensor says, so a NaN after
/// 20 kW still means 20 kW drawn from the battery.
#[derive(Clone, Copy, Default)]
struct AuxReading([f32; MAX_UNITS]);

impl AuxReading {
    fn read(&mut self, p: &Params, x: &Inputs) {
        let installed =
            p.units as f32 * (p.engine_rated_power_w + p.mg_rated_power_w * p.mg_overload_factor);
        for j in 0..MAX_UNITS {
            let a = x.batteries[j].aux_power_w;
            if a.is_finite() {
                self.0[j] = a.clamp(0.0, 10.0 * installed);
            }
        }
    }
}

/// Every property that must hold for one step.
fn check(p: &Params, x: &Inputs, o: &Outputs, aux: &AuxReading) -> Result<(), TestCaseError> {
    prop_assert!(outputs_finite(o), "non-finite output {o:?}");
    let mut sum = 0.0f32;
    let mut magnitude = 0.0f32;
    for i in 0..MAX_UNITS {
        let u = &o.units[i];
        if i >= p.units {
            prop_assert_eq!(u.engine_power_w, 0.0);
            prop_assert_eq!(u.mg_power_w, 0.0);
            continue;
        }
        let r = &x.units[i];
        let emax = if r.engine_running {
            lim(r.engine_max_power_w).min(1.5 * p.engine_rated_power_w)
        } else {
            0.0
        };
        prop_assert!(
            u.engine_power_w >= 0.0 && u.engine_power_w <= emax + 1e-3,
            "engine {i}: {} > {emax}",
            u.engine_power_w
        );
        prop_assert!(
            u.mg_power_w <= lim(r.mg_max_motor_power_w) + 1e-3,
            "mg {i} motor"
        );
        prop_assert!(
            u.mg_power_w >= -lim(r.mg_max_generator_power_w) - 1e-3,
            "mg {i} generator"
        );
        if r.mg_fault {
            prop_assert_eq!(u.mg_power_w, 0.0);
        }
        prop_assert!(u.gear_request as usize <= pma_core::params::GEARS);
        sum += u.engine_power_w + u.mg_power_w;
        magnitude += u.engine_power_w.abs() + u.mg_power_w.abs();
    }
    // eq. 21: P_D = P_ICE + P_MG, always (to f32 rounding of the terms: at
    // halt P_D = 0 is the sum of ±145 kW shares)
    prop_assert!(
        (o.propelling_demand_w - sum).abs() <= 1e-3 * sum.abs().max(1.0) + 1e-6 * magnitude,
        "P_D {} vs {sum}",
        o.propelling_demand_w
    );
    prop_assert!(o.friction_brake_power_w >= 0.0);
    if o.mode == Mode::Safe {
        // Safe mode per unit: no MG drives; an MG on a lost battery is off
        // (the others generate at most their battery's auxiliaries)
        for i in 0..p.units.min(MAX_UNITS) {
            let b = &x.batteries[if p.topology.shared_battery() { 0 } else { i }];
            prop_assert!(o.units[i].mg_power_w <= 0.0, "mg {i} drives in Safe mode");
            if !b.connected || b.fault {
                prop_assert_eq!(o.units[i].mg_power_w, 0.0);
            }
        }
    }
    // SOC as the controller reads it
    let nb = if p.topology.shared_battery() {
        1
    } else {
        p.units
    };
    let soc = |j: usize| {
        let s = x.batteries[j].soc;
        if s.is_finite() {
            s.clamp(0.0, 1.0)
        } else {
            f32::NAN
        }
    };
    if matches!(o.mode, Mode::Charge | Mode::HaltCharge) {
        for j in 0..nb {
            prop_assert!(soc(j) < p.soc_max, "charging mode at SOC {}", soc(j));
        }
    }
    let healthy_bat = (0..nb).all(|j| {
        let b = &x.batteries[j];
        b.connected
            && !b.fault
            && b.soc.is_finite()
            && b.current_a.is_finite()
            && b.voltage_v.is_finite()
    });
    let vp = p.validate().unwrap();
    // battery limits as terminal power (eq. 12) at the reported current limits
    let mut dis = 0.0f32;
    let mut chg = 0.0f32;
    for j in 0..nb {
        let b = &x.batteries[j];
        if b.soc.is_finite() {
            let m = BatteryAtSoc::new(
                &VT,
                b.soc.clamp(0.0, 1.0),
                181.0,
                vp.battery_resistance_scale,
                1.0,
            );
            dis += m
                .terminal_power_at_current_w(lim(b.max_discharge_current_a).min(1500.0))
                .max(0.0);
            chg +=
                (-m.terminal_power_at_current_w(-lim(b.max_charge_current_a).min(1500.0))).max(0.0);
        }
    }
    if o.mode == Mode::PureElectric && healthy_bat {
        // the battery can deliver what pure electric driving needs
        prop_assert!(
            o.diagnostics.battery_power_w <= dis + 1.0,
            "pure electric {} > battery {}",
            o.diagnostics.battery_power_w,
            dis
        );
    }
    if !o.faults.contains(FaultFlags::SAFE_MODE)
        && !o.faults.contains(FaultFlags::DEMAND_INFEASIBLE)
        && healthy_bat
        && o.mode != Mode::StartStop
    {
        // the commanded split keeps the battery inside its current limits
        prop_assert!(
            o.diagnostics.battery_power_w <= dis.max(x_aux(aux, nb)) + 1.0,
            "discharge {} > max(battery limit {dis}, auxiliaries + 5 kW {})",
            o.diagnostics.battery_power_w,
            x_aux(aux, nb)
        );
        prop_assert!(
            o.diagnostics.battery_power_w >= -chg - 1.0,
            "charge {} < −{}",
            o.diagnostics.battery_power_w,
            chg
        );
    }
    // feasible driving demand: the traction request is delivered exactly
    let req = x.traction_power_request_w;
    if req.is_finite()
        && !o.faults.contains(FaultFlags::DEMAND_INFEASIBLE)
        && !o.faults.contains(FaultFlags::OUT_OF_RANGE_INPUT)
        && !o.faults.contains(FaultFlags::SAFE_MODE)
    {
        if matches!(
            o.drive_event,
            DriveEvent::Acceleration | DriveEvent::Cruising
        ) {
            let want = req.max(0.0);
            prop_assert!(
                (o.diagnostics.traction_power_w - want).abs() <= 1.0 + 1e-4 * want,
                "traction {} vs {want}",
                o.diagnostics.traction_power_w
            );
        }
        if o.drive_event == DriveEvent::Deceleration {
            prop_assert!(
                (o.diagnostics.traction_power_w - o.friction_brake_power_w - req).abs()
                    <= 1.0 + 1e-4 * req.abs()
            );
        }
    }
    Ok(())
}

/// Auxiliary load on the used batteries (a battery that cannot carry its
/// auxiliaries is discharged by them regardless of the MG command).
fn x_aux(aux: &AuxReading, nb: usize) -> f32 {
    (0..nb).map(|j| aux.0[j]).sum::<f32>() + 5e3
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_inputs_never_break_the_contract(p in params_strategy(), seq in prop::collection::vec(inputs(), 1..6)) {
        let mut pma: Pma = Pma::new(p.validate().unwrap());
        let mut aux = AuxReading::default();
        for x in &seq {
            let o = pma.step(x);
            aux.read(&p, x);
            check(&p, x, &o, &aux)?;
        }
    }

    #[test]
    fn healthy_inputs_meet_the_demand_within_limits(p in params_strategy(), seq in prop::collection::vec(healthy(), 1..8)) {
        let mut p = p;
        p.units = 2;
        let mut pma: Pma = Pma::new(p.validate().unwrap());
        let mut aux = AuxReading::default();
        for x in &seq {
            let o = pma.step(x);
            aux.read(&p, x);
            prop_assert!(!o.faults.contains(FaultFlags::NON_FINITE_INPUT));
            check(&p, x, &o, &aux)?;
        }
    }

    #[test]
    fn small_k_is_as_safe(seq in prop::collection::vec(inputs(), 1..4)) {
        let p = Params::vt642();
        let mut pma: Pma<2> = Pma::new(p.validate().unwrap());
        let mut aux = AuxReading::default();
        for x in &seq {
            let o = pma.step(x);
            aux.read(&p, x);
            check(&p, x, &o, &aux)?;
        }
    }
}

/// The case behind "discharge 20004 > 0" (seed 32ff9246… in
/// `properties.proptest-regressions`, found before the input generators
/// changed, so it is spelt out here): shared battery at SOC 0.074 with no
/// discharge current left, engines stopped, 20 kW of auxiliaries, then a
/// NaN auxiliary reading. The controller holds the last valid reading (20 kW) and commands
/// the MGs to cover nothing more: the battery carries the auxiliaries,
/// 20 kW. The old contract read the NaN as 0 kW and demanded ≤ 5 kW; the
/// contract now reads the auxiliaries as the controller must.
#[test]
fn a_nan_auxiliary_reading_holds_the_last_valid_one() {
    let mut p = Params::vt642();
    p.topology = Topology::SharedBattery;
    let vp = p.validate().unwrap();
    let mut pma: Pma = Pma::new(vp);
    let mut x = nominal(0.0, 0.0, 0.074);
    x.batteries[0].max_discharge_current_a = 0.0;
    x.batteries[0].aux_power_w = 20e3;
    for u in x.units.iter_mut().take(2) {
        u.engine_running = false;
        u.engine_max_power_w = 0.0;
    }
    let mut aux = AuxReading::default();
    let o1 = pma.step(&x);
    aux.read(&p, &x);
    check(&p, &x, &o1, &aux).unwrap();
    x.batteries[0].aux_power_w = f32::NAN;
    let o2 = pma.step(&x);
    aux.read(&p, &x);
    assert!(o2.faults.contains(FaultFlags::NON_FINITE_INPUT));
    assert_eq!(aux.0[0], 20e3);
    check(&p, &x, &o2, &aux).unwrap();
    // the battery carries the held 20 kW: more than the 0 + 5 kW the NaN
    // read as zero allowed, so the old contract failed here
    let pb = o2.diagnostics.battery_power_w;
    assert!((pb - 20e3).abs() < 50.0, "{pb}");
    assert!(pb > x_aux(&AuxReading::default(), 1) + 1.0);
}
