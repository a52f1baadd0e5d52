//! Every row of Table 3 reached from a suitable input, and the start/stop
//! and fault behaviour of the whole step.

mod common;

use common::*;
use pma_core::params::{Params, StartStop, Topology};
use pma_core::signals::{DriveEvent, FaultFlags, Inputs, Mode, Outputs};
use pma_core::Pma;

/// Runs `steps` identical steps (gears followed) and returns the last output.
fn run(pma: &mut Pma, x: &Inputs, steps: usize) -> Outputs {
    let mut x = *x;
    let mut out = pma.step(&x);
    for _ in 1..steps {
        follow_gears(&mut x, &out);
        out = pma.step(&x);
    }
    out
}

fn sum_ice(o: &Outputs) -> f32 {
    o.units.iter().map(|u| u.engine_power_w).sum()
}
fn sum_mg(o: &Outputs) -> f32 {
    o.units.iter().map(|u| u.mg_power_w).sum()
}

fn check_balance(o: &Outputs) {
    assert!((o.propelling_demand_w - sum_ice(o) - sum_mg(o)).abs() < 1.0);
}

#[test]
fn acceleration_pure_ice_when_soc_at_minimum() {
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(10.0, 400e3, 0.29), 5);
    assert_eq!(o.drive_event, DriveEvent::Acceleration);
    assert_eq!(o.mode, Mode::PureIce);
    assert!(o.diagnostics.battery_power_w.abs() < 500.0);
    // P_D = traction + PTO, engines carry it, MGs generate the auxiliaries
    assert!((o.propelling_demand_w - 420e3).abs() < 1.0);
    assert!(sum_mg(&o) < 0.0);
    check_balance(&o);
}

#[test]
fn acceleration_combined_beyond_engine_power() {
    let mut pma: Pma = Pma::new(params());
    // 900 kW > 2 × 350 kW − PTO: the MGs must add power
    let o = run(&mut pma, &nominal(10.0, 900e3, 0.6), 5);
    assert_eq!(o.drive_event, DriveEvent::Acceleration);
    assert_eq!(o.mode, Mode::Combined);
    assert!(sum_mg(&o) > 0.0 && sum_ice(&o) > 0.0);
    // feasible: 2 × 350 kW engines + up to 2 × 300 kW MGs, inside the 1.2 MW gearbox
    assert!(!o.faults.contains(FaultFlags::DEMAND_INFEASIBLE));
    assert!((o.diagnostics.traction_power_w - 900e3).abs() < 1.0);
    check_balance(&o);
    // beyond everything: saturated and flagged, still inside every limit
    let o = run(&mut pma, &nominal(10.0, 5e6, 0.6), 2);
    assert!(o.faults.contains(FaultFlags::DEMAND_INFEASIBLE));
    assert!(o
        .units
        .iter()
        .all(|u| u.engine_power_w <= 350e3 && u.mg_power_w <= 300e3));
}

#[test]
fn cruising_rows() {
    // Pure electric: moderate request, cheap battery energy (ϱ = 1)
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(20.0, 80e3, 0.6), 5);
    assert_eq!(o.drive_event, DriveEvent::Cruising);
    assert_eq!(o.mode, Mode::PureElectric);
    assert!(o
        .units
        .iter()
        .take(2)
        .all(|u| !u.clutch_closed && u.engine_on));
    // engines idle carrying only their PTO; MGs carry the traction
    assert!((sum_ice(&o) - 20e3).abs() < 1.0);
    assert!((sum_mg(&o) - 80e3).abs() < 1.0);
    assert!((o.diagnostics.traction_power_w - 80e3).abs() < 1.0);
    check_balance(&o);

    // Pure ICE: SOC at the minimum and the BMS refuses charging
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(20.0, 80e3, 0.29);
    x.batteries[0].max_charge_current_a = 0.0;
    x.batteries[1].max_charge_current_a = 0.0;
    let o = run(&mut pma, &x, 5);
    assert_eq!(
        (o.drive_event, o.mode),
        (DriveEvent::Cruising, Mode::PureIce)
    );

    // Combined: a derated MG rules out pure electric; cheap electricity makes the MGs help
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(33.0, 350e3, 0.7);
    x.units[0].mg_derated = true;
    let o = run(&mut pma, &x, 5);
    assert_eq!(o.drive_event, DriveEvent::Cruising);
    assert_eq!(o.mode, Mode::Combined);
    assert!(o.faults.contains(FaultFlags::MG_DERATED));

    // Charge: SOC well below target − predicted recuperation → trigger → Charge Mode
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(20.0, 80e3, 0.45), 5);
    assert_eq!(o.drive_event, DriveEvent::Cruising);
    assert!(o.diagnostics.charge_trigger);
    assert_eq!(o.mode, Mode::Charge);
    // at least the minimum charge power (40 kW) flows into the batteries
    assert!(
        o.diagnostics.battery_power_w <= -40e3 + 1.0,
        "{}",
        o.diagnostics.battery_power_w
    );
    check_balance(&o);
}

#[test]
fn deceleration_recuperation_with_brake_blending() {
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(20.0, -900e3, 0.6), 3);
    assert_eq!(
        (o.drive_event, o.mode),
        (DriveEvent::Deceleration, Mode::Recuperation)
    );
    assert!(o
        .units
        .iter()
        .take(2)
        .all(|u| !u.clutch_closed && u.mg_power_w < 0.0));
    // MG braking limited by the generator limits (2 × 300 kW) and the battery charge limit
    let mg = sum_mg(&o);
    assert!(mg >= -600e3 - 1.0);
    // traction at the gearbox + friction = request (beyond the 2 × 600 kW gearbox limit: none here)
    assert!((o.diagnostics.traction_power_w - o.friction_brake_power_w + 900e3).abs() < 1.0);
    assert!(o.friction_brake_power_w > 0.0);
    // the batteries are charged within ±300 A
    assert!(o.diagnostics.battery_power_w < 0.0);
}

#[test]
fn halt_rows_and_start_stop() {
    // Normal halt
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(0.0, 0.0, 0.55), 3);
    assert_eq!(
        (o.drive_event, o.mode),
        (DriveEvent::Halt, Mode::NormalHalt)
    );
    assert!(
        o.diagnostics.battery_power_w.abs() < 500.0,
        "MGs generate the auxiliaries"
    );
    assert!(o
        .units
        .iter()
        .take(2)
        .all(|u| u.gear_request == 0 && u.engine_on));
    // Charge at halt below the target
    let mut pma: Pma = Pma::new(params());
    let o = run(&mut pma, &nominal(0.0, 0.0, 0.50), 3);
    assert_eq!(o.mode, Mode::HaltCharge);
    let p = params();
    assert!(
        (o.diagnostics.battery_power_w + p.halt_charge_power_w).abs() < 1e3,
        "{}",
        o.diagnostics.battery_power_w
    );
    // Start/stop at halt
    let mut p = Params::vt642();
    p.start_stop = StartStop::Halt;
    let mut pma: Pma = Pma::new(p.validate().unwrap());
    let o = run(&mut pma, &nominal(0.0, 0.0, 0.55), 3);
    assert_eq!(o.mode, Mode::StartStop);
    assert!(o
        .units
        .iter()
        .all(|u| !u.engine_on && u.engine_power_w == 0.0 && u.mg_power_w == 0.0));
    assert!(
        (o.diagnostics.battery_power_w - 30e3).abs() < 500.0,
        "aux from the battery"
    );
    // engine stopped; a start request restarts it and drives electrically meanwhile
    let mut x = nominal(0.0, 200e3, 0.55);
    for u in x.units.iter_mut() {
        u.engine_running = false;
        u.engine_max_power_w = 0.0;
        u.pto_power_w = 0.0;
    }
    let o = pma.step(&x);
    assert_eq!(o.drive_event, DriveEvent::Acceleration);
    assert!(o
        .units
        .iter()
        .take(2)
        .all(|u| u.engine_on && u.engine_power_w == 0.0));
    assert!((sum_mg(&o) - 200e3).abs() < 1.0);
}

#[test]
fn start_stop_always_switches_off_in_pure_electric_cruising() {
    let mut p = Params::vt642();
    p.start_stop = StartStop::Always;
    let mut pma: Pma = Pma::new(p.validate().unwrap());
    let o = run(&mut pma, &nominal(20.0, 80e3, 0.6), 5);
    assert_eq!(o.mode, Mode::PureElectric);
    assert!(o
        .units
        .iter()
        .all(|u| !u.engine_on && u.engine_power_w == 0.0));
    // engine off: no PTO, P_D = traction
    assert!((o.propelling_demand_w - 80e3).abs() < 1.0);
}

#[test]
fn battery_fault_gives_safe_mode_pure_ice() {
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(20.0, 200e3, 0.6);
    x.batteries[1].fault = true;
    let o = run(&mut pma, &x, 3);
    assert_eq!(o.mode, Mode::Safe);
    assert!(
        o.faults.contains(FaultFlags::SAFE_MODE) && o.faults.contains(FaultFlags::BATTERY_FAULT)
    );
    // Safe mode per unit: the MG on the faulty battery is off, the MG on
    // the healthy battery 0 generates that battery's 15 kW auxiliaries
    // (battery 0 power 0 by the loss map at the unit's speed); the engines
    // carry 200 kW traction + 2 × 10 kW PTO + that generation
    assert_eq!(o.units[1].mg_power_w, 0.0);
    let mg0 = o.units[0].mg_power_w;
    let at = pma_core::efficiency::MgAtSpeed::new(&VT, x.units[0].mg_speed_radps);
    assert!((at.electric_power_w(mg0) + 15e3).abs() < 1.0, "{mg0}");
    // by the plant's loss law 1.5 kW + 5·ω + 0.06·ω² + 0.005·T² (the 9 × 9
    // map deviates from it by less than 100 W between nodes)
    let w = x.units[0].mg_speed_radps;
    let t = mg0 / w;
    let law = 1.5e3 + 5.0 * w + 0.06 * w * w + 0.005 * t * t;
    assert!((mg0 + 15e3 + law).abs() < 100.0, "{mg0} vs law loss {law}");
    assert!((sum_ice(&o) - (220e3 - mg0)).abs() < 1.0);
    // braking in Safe mode: MG 0 recuperates the auxiliaries, the rest is friction
    x.traction_power_request_w = -300e3;
    let o = run(&mut pma, &x, 3);
    assert_eq!(o.mode, Mode::Safe);
    assert_eq!(o.units[1].mg_power_w, 0.0);
    let mg0 = o.units[0].mg_power_w;
    assert!((at.electric_power_w(mg0) + 15e3).abs() < 1.0, "{mg0}");
    assert!((o.friction_brake_power_w - (300e3 + mg0)).abs() < 1.0);
    // fault gone: Safe mode is left after 1 s
    let x = nominal(20.0, 200e3, 0.6);
    let o = run(&mut pma, &x, 50);
    assert_eq!(o.mode, Mode::Safe);
    let o = run(&mut pma, &x, 60);
    assert_ne!(o.mode, Mode::Safe);
}

#[test]
fn engine_fault_runs_on_the_healthy_engine() {
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(10.0, 300e3, 0.6);
    x.units[1].engine_fault = true;
    let o = run(&mut pma, &x, 5);
    assert!(o.faults.contains(FaultFlags::ENGINE_FAULT));
    assert_eq!(o.units[1].engine_power_w, 0.0);
    assert!(!o.units[1].engine_on);
    check_balance(&o);
}

#[test]
fn topologies_split_the_demand() {
    for topo in [
        Topology::SharedBattery,
        Topology::OneEngineRemoved,
        Topology::Individual,
    ] {
        let mut p = Params::vt642();
        p.topology = topo;
        let mut pma: Pma = Pma::new(p.validate().unwrap());
        let o = run(&mut pma, &nominal(10.0, 500e3, 0.6), 5);
        check_balance(&o);
        assert!(
            (o.diagnostics.traction_power_w - 500e3).abs() < 1.0,
            "{topo:?}"
        );
        if topo == Topology::OneEngineRemoved {
            assert_eq!(o.units[1].engine_power_w, 0.0);
        }
    }
    // individual operation at low power runs one engine coupled
    let mut p = Params::vt642();
    p.topology = Topology::Individual;
    let mut pma: Pma = Pma::new(p.validate().unwrap());
    let mut x = nominal(10.0, 150e3, 0.6);
    x.batteries[0].max_discharge_current_a = 0.0; // force the engines
    x.batteries[1].max_discharge_current_a = 0.0;
    let o = run(&mut pma, &x, 5);
    let coupled = o.units.iter().filter(|u| u.clutch_closed).count();
    assert_eq!(coupled, 1, "{o:?}");
}

#[test]
fn size_of_pma() {
    let s = core::mem::size_of::<Pma<64>>();
    println!("size_of::<Pma<64>>() = {s} bytes");
    assert!(s < 4096);
    assert_eq!(
        s,
        core::mem::size_of::<Pma<8>>(),
        "state does not grow with K"
    );
}

/// η_chrg^op of eq. (19) (`Params::halt_charge_efficiency`) is consistent
/// with the controller's own maps at the halt charging point: engines at
/// idle (600 rpm, the governor speed at halt), MGs at the same speed,
/// `halt_charge_power_w` into two batteries at SOC 0.55 on top of the 30 kW
/// auxiliaries. By hand (per unit, 62.83 rad/s): normal halt Pe = −15 kW →
/// T ≈ 263 N·m, loss ≈ 2.3 kW, P ≈ −17.3 kW; charging Pe = −65 kW → T ≈ 1230
/// N·m, loss ≈ 15 kW, P ≈ −80 kW; Δfuel = 2.34 × 2 × 62.7 kW ≈ 293 kW for
/// ≈ 98.8 kW stored: η ≈ 0.34.
#[test]
fn halt_charge_efficiency_matches_the_maps() {
    use pma_core::efficiency::{BatteryAtSoc, EngineAtSpeed, MgGroup};
    let p = params();
    let w = p.engine_idle_speed_radps;
    let mg = MgGroup::new(&VT, w, 2);
    let e = EngineAtSpeed::new(&VT, w);
    let b = BatteryAtSoc::new(&VT, 0.55, 181.0, p.battery_resistance_scale, 2.0);
    let aux = 30e3;
    let p0 = mg.mechanical_power_w(-aux);
    let p1 = mg.mechanical_power_w(-aux - p.halt_charge_power_w);
    let fuel = e.slope * (p0 - p1); // both engines, offsets cancel
    let stored = -b.internal_power_w(-p.halt_charge_power_w);
    let eta = stored / fuel;
    assert!(eta > 0.34 && eta < 0.42, "{eta}");
    assert!(
        (p.halt_charge_efficiency - eta).abs() < 0.01,
        "param {} vs maps {eta}",
        p.halt_charge_efficiency
    );
}

#[test]
fn implausible_battery_signals_lead_to_safe_mode() {
    let p = params();
    // SOC stuck at 0.6 while 300 A flow for 10 s (0.93 % of SOC > 0.5 % tolerated): implausible after one window
    let mut pma: Pma = Pma::new(p);
    let b =
        pma_core::efficiency::BatteryAtSoc::new(&VT, 0.6, 181.0, p.battery_resistance_scale, 1.0);
    let mut x = nominal(20.0, 80e3, 0.6);
    for bat in x.batteries.iter_mut().take(2) {
        bat.current_a = 300.0;
        bat.voltage_v = b.terminal_voltage_v(300.0);
    }
    x.batteries[1].current_a = 0.0;
    x.batteries[1].voltage_v = b.terminal_voltage_v(0.0);
    let mut o = pma.step(&x);
    assert!(!o.faults.contains(FaultFlags::SOC_IMPLAUSIBLE));
    for _ in 0..1000 {
        o = pma.step(&x);
    }
    assert!(o.faults.contains(FaultFlags::SOC_IMPLAUSIBLE));
    assert_eq!(o.mode, Mode::Safe);
    // both batteries stay on the DC link: each MG holds its battery's power
    // at zero (generates its 15 kW auxiliaries), neither charges nor drains it
    for i in 0..2 {
        let at = pma_core::efficiency::MgAtSpeed::new(&VT, x.units[i].mg_speed_radps);
        let mg = o.units[i].mg_power_w;
        assert!(
            (at.electric_power_w(mg) + 15e3).abs() < 1.0,
            "unit {i}: {mg}"
        );
    }

    // current reads 0 A while the voltage sags 70 V: current sensor implausible after 0.5 s
    let mut pma: Pma = Pma::new(p);
    let mut x = nominal(20.0, 80e3, 0.6);
    x.batteries[0].voltage_v -= 70.0;
    let o = run(&mut pma, &x, 40);
    assert!(!o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT));
    let o = run(&mut pma, &x, 20);
    assert!(o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT));
    assert_eq!(o.mode, Mode::Safe);
}

#[test]
fn gear_not_following_is_flagged_and_bad_values_are_contained() {
    let p = params();
    let mut pma: Pma = Pma::new(p);
    let mut x = nominal(10.0, 200e3, 0.6);
    x.units[0].gear = 1; // stuck in first whatever is requested
    let mut o = pma.step(&x);
    for _ in 0..300 {
        o = pma.step(&x);
    }
    assert!(o.units[0].gear_request > 1);
    assert!(o.faults.contains(FaultFlags::GEAR_SIGNAL_FAULT));
    // NaN request and infinite limits: flagged, zero/clamped, never NaN
    let mut x = nominal(10.0, f32::NAN, 0.6);
    x.units[0].mg_max_motor_power_w = f32::INFINITY;
    x.units[1].engine_max_power_w = f32::NAN;
    let o = pma.step(&x);
    assert!(o.faults.contains(FaultFlags::NON_FINITE_INPUT));
    assert_eq!(o.units[1].engine_power_w, 0.0);
    assert!(o
        .units
        .iter()
        .all(|u| u.mg_power_w.is_finite() && u.engine_power_w.is_finite()));
}

/// What unit `i` puts through its gearbox input, W.
fn unit_shaft_w(o: &Outputs, x: &Inputs, i: usize) -> f32 {
    let u = &o.units[i];
    let e = if u.clutch_closed {
        u.engine_power_w - x.units[i].pto_power_w
    } else {
        0.0
    };
    e + u.mg_power_w
}

/// Every per-unit demand inside that unit's own engine, MG and gearbox
/// limits, for units that do not carry the same machines (one engine
/// removed; an MG failed) and gearbox limits below engine + MG: the summed
/// gearbox limit let one unit be asked for its MG share plus the engine.
#[test]
fn per_unit_gearbox_limits_with_unequal_units() {
    let cases: [(Topology, Option<usize>); 5] = [
        (Topology::OneEngineRemoved, None),
        (Topology::SharedBattery, Some(1)),
        (Topology::Synchronous, Some(1)),
        (Topology::Individual, Some(0)),
        (Topology::Synchronous, None),
    ];
    for (topo, mg_fault) in cases {
        for request in [300e3f32, 500e3, 650e3, 700e3, 760e3, 2e6] {
            for soc in [0.45f32, 0.6, 0.75] {
                let mut p = Params::vt642();
                p.topology = topo;
                let mut pma: Pma = Pma::new(p.validate().unwrap());
                let mut x = nominal(10.0, request, soc);
                for u in x.units.iter_mut().take(2) {
                    u.gearbox_max_power_w = 400e3;
                    u.gearbox_min_power_w = -400e3;
                }
                if topo.shared_battery() {
                    // the shared battery: twice the pack
                    x.batteries[0].max_discharge_current_a = 600.0;
                    x.batteries[0].max_charge_current_a = 600.0;
                }
                if let Some(f) = mg_fault {
                    x.units[f].mg_fault = true;
                }
                let o = run(&mut pma, &x, 20);
                let what = format!("{topo:?} MG fault {mg_fault:?} {request} W SOC {soc}: {o:?}");
                let mut delivered = 0.0;
                for i in 0..2 {
                    let s = unit_shaft_w(&o, &x, i);
                    delivered += s;
                    assert!(
                        (-400e3 - 2.0..=400e3 + 2.0).contains(&s),
                        "unit {i} {s} W, {what}"
                    );
                    let u = &o.units[i];
                    assert!(u.engine_power_w <= 350e3 + 1.0, "{what}");
                    assert!(u.mg_power_w.abs() <= 300e3 + 1.0, "{what}");
                }
                if topo == Topology::OneEngineRemoved {
                    assert_eq!(o.units[1].engine_power_w, 0.0, "{what}");
                }
                if !o.faults.contains(FaultFlags::DEMAND_INFEASIBLE) {
                    assert!((delivered - request).abs() < 2.0, "{delivered} W, {what}");
                }
                // one engine removed: 650 kW < 400 kW (unit 0) + 300 kW (unit 1's MG)
                if topo == Topology::OneEngineRemoved && request <= 650e3 && soc >= 0.6 {
                    assert!((delivered - request).abs() < 2.0, "{delivered} W, {what}");
                }
            }
        }
    }
}

#[test]
fn battery_lost_at_halt_the_healthy_mg_carries_its_auxiliaries() {
    // Battery 0's contactor opens at a halt: its MG is off; Safe mode does
    // not switch off MG 1, which keeps generating battery 1's 15 kW
    // auxiliaries (battery 1 neither charged nor drained), driven by the
    // engines, which carry 2 × 10 kW PTO + that generation.
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(0.0, 0.0, 0.55);
    x.batteries[0].connected = false;
    x.batteries[0].aux_power_w = 0.0;
    let o = run(&mut pma, &x, 3);
    assert_eq!(o.mode, Mode::Safe);
    assert!(o.faults.contains(FaultFlags::BATTERY_FAULT));
    assert_eq!(o.units[0].mg_power_w, 0.0);
    let mg1 = o.units[1].mg_power_w;
    let at = pma_core::efficiency::MgAtSpeed::new(&VT, x.units[1].mg_speed_radps);
    assert!((at.electric_power_w(mg1) + 15e3).abs() < 1.0, "{mg1}");
    assert!(mg1 <= -15e3, "generates at least its auxiliaries: {mg1}");
    assert!((sum_ice(&o) - (20e3 - mg1)).abs() < 1.0);
    assert!(o
        .units
        .iter()
        .take(2)
        .all(|u| u.clutch_closed && u.engine_on));
}

#[test]
fn units_in_different_gears_brake_within_their_own_limits() {
    // A lost gear signal leaves unit 0 in a lower gear: its gearbox takes
    // at most −100 kW of braking, unit 1's −250 kW; MGs ±200 kW. What the
    // powertrain can brake is Σ max(P_GR,i^min, −P_MG,i^max) = −100 − 200
    // = −300 kW, split −100/−200 (equal shares −150/−150 would break unit
    // 0's limit); the friction brakes take the other 100 kW of −400 kW.
    let mut pma: Pma = Pma::new(params());
    let mut x = nominal(10.0, -400e3, 0.6);
    for u in x.units.iter_mut().take(2) {
        u.mg_max_generator_power_w = 200e3;
    }
    x.units[0].gearbox_min_power_w = -100e3;
    x.units[1].gearbox_min_power_w = -250e3;
    let o = run(&mut pma, &x, 5);
    assert_eq!(o.mode, Mode::Recuperation);
    assert!((o.units[0].mg_power_w + 100e3).abs() < 1.0, "{:?}", o.units);
    assert!((o.units[1].mg_power_w + 200e3).abs() < 1.0, "{:?}", o.units);
    assert!((o.friction_brake_power_w - 100e3).abs() < 1.0);
    assert!(!o.faults.contains(FaultFlags::DEMAND_INFEASIBLE));
}

/// Battery currents consistent with the controller's last command: battery
/// `j` carries its 15 kW auxiliaries plus unit `j`'s MG electric power
/// (loss map), at its terminal voltage (eq. 12), and its SOC follows.
fn consistent_batteries(x: &mut Inputs, o: &Outputs, soc: &mut [f32; 2]) {
    let p = params();
    for (j, soc_j) in soc.iter_mut().enumerate() {
        let at = pma_core::efficiency::MgAtSpeed::new(&VT, x.units[j].mg_speed_radps);
        let m = o.units[j].mg_power_w;
        let pe = 15e3
            + if m == 0.0 {
                0.0
            } else {
                at.electric_power_w(m)
            };
        let b = pma_core::efficiency::BatteryAtSoc::new(
            &VT,
            *soc_j,
            181.0,
            p.battery_resistance_scale,
            1.0,
        );
        let mut i = pe / b.ocv_v;
        for _ in 0..4 {
            i = pe / b.terminal_voltage_v(i);
        }
        *soc_j -= i * p.ts_s / p.battery_capacity_as;
        x.batteries[j].soc = *soc_j;
        x.batteries[j].current_a = i;
        x.batteries[j].voltage_v = b.terminal_voltage_v(i);
    }
}

#[test]
fn current_sensor_half_gain_is_caught_by_the_power_balance() {
    // Pure electric cruising, 80 kW: battery 0 delivers ≈ 15 kW + 40 kW/η.
    // With its current sensor at 0.5 gain the measured U·I is half of that:
    // |ΔP| ≈ 28 kW > 3 kW + 0.2·56 kW, every period; after 2 s of net
    // mismatch the sensor is judged failed (latched): Safe mode.
    let p = params();
    let mut pma: Pma = Pma::new(p);
    let mut x = nominal(20.0, 80e3, 0.6);
    let mut soc = [0.6f32; 2];
    let mut o = pma.step(&x);
    for _ in 0..300 {
        follow_gears(&mut x, &o);
        consistent_batteries(&mut x, &o, &mut soc);
        o = pma.step(&x);
        assert!(!o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT));
    }
    assert_eq!(o.mode, Mode::PureElectric);
    let mut first = None;
    for k in 1..=300 {
        follow_gears(&mut x, &o);
        consistent_batteries(&mut x, &o, &mut soc);
        x.batteries[0].current_a *= 0.5;
        o = pma.step(&x);
        if first.is_none() && o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT) {
            first = Some(k);
        }
    }
    let k = first.expect("half gain not detected");
    assert!((199..=201).contains(&k), "after {k} periods (2 s = 200)");
    assert_eq!(o.mode, Mode::Safe);
    assert!(!o.faults.contains(FaultFlags::SOC_IMPLAUSIBLE));
}

#[test]
fn soc_offset_from_power_up_is_seen_in_the_rest_voltage() {
    // Standing, no current: the terminal voltage is U_OC of the true SOC
    // 0.50 while the estimate reads 0.60. The difference 181·(U_cell(0.6) −
    // U_cell(0.5)) exceeds 1 % of U_OC: after 5 s at rest SOC_IMPLAUSIBLE.
    // An offset of 0.02 stays inside the tolerance: not observable.
    let p = params();
    for (true_soc, flagged) in [(0.50f32, true), (0.58, false)] {
        let du = 181.0 * (cell_ocv_v(0.6) - cell_ocv_v(true_soc));
        assert_eq!(du > 0.01 * 181.0 * cell_ocv_v(0.6), flagged, "{du} V");
        let mut pma: Pma = Pma::new(p);
        let mut x = nominal(0.0, 0.0, 0.6);
        for b in x.batteries.iter_mut().take(2) {
            b.voltage_v = 181.0 * cell_ocv_v(true_soc);
        }
        let o = run(&mut pma, &x, 490);
        assert!(!o.faults.contains(FaultFlags::SOC_IMPLAUSIBLE));
        let o = run(&mut pma, &x, 20);
        assert_eq!(o.faults.contains(FaultFlags::SOC_IMPLAUSIBLE), flagged);
        assert!(!o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT));
    }
}

#[test]
fn a_supervisor_that_replaces_the_split_tells_the_power_balance() {
    // Pure electric cruising at 80 kW. A supervisory layer halves each MG's
    // command after the step and the batteries follow what was applied:
    // battery 0 then delivers ≈ 15 kW + 20 kW/η instead of the predicted
    // 15 kW + 40 kW/η, |ΔP| ≈ 21 kW > 3 kW + 0.2·56 kW. Told nothing, the
    // controller judges the current sensor failed after 2 s; told the applied
    // terminal power (`applied_battery_power`), it sees no fault.
    let p = params();
    for tell in [false, true] {
        let mut pma: Pma = Pma::new(p);
        let mut x = nominal(20.0, 80e3, 0.6);
        let mut soc = [0.6f32; 2];
        let mut o = pma.step(&x);
        let mut flagged = false;
        for _ in 0..400 {
            for u in o.units.iter_mut().take(2) {
                u.mg_power_w *= 0.5;
            }
            if tell {
                for j in 0..2 {
                    let at = pma_core::efficiency::MgAtSpeed::new(&VT, x.units[j].mg_speed_radps);
                    let m = o.units[j].mg_power_w;
                    let pe = if m == 0.0 {
                        0.0
                    } else {
                        at.electric_power_w(m)
                    };
                    pma.applied_battery_power(j, x.batteries[j].aux_power_w + pe);
                }
            }
            follow_gears(&mut x, &o);
            consistent_batteries(&mut x, &o, &mut soc);
            o = pma.step(&x);
            flagged |= o.faults.contains(FaultFlags::CURRENT_SENSOR_FAULT);
        }
        assert_eq!(flagged, !tell, "told the applied power: {tell}");
    }
}
