//! A crude closed loop (point-mass vehicle on a flat track, batteries as
//! equivalent circuits from the controller's own maps drawing the terminal
//! power the controller predicts, an ideal gearbox and engines that start at
//! once) over repeated stop-to-stop cycles. Because its battery follows the
//! controller's own prediction it checks only the controller's sequencing:
//! SOC control holds SOC near the target at the halts, ϱ follows its law
//! (held while discharging, rising with recuperation below 1), F_Rec
//! adapts, and the plausibility checks stay quiet on consistent signals.
//! The loop against the real plant, with invariants from the plant's own
//! measurements, is `tests/tests/core_loop.rs` of the workspace.

#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use pma_core::efficiency::BatteryAtSoc;
use pma_core::signals::{FaultFlags, Mode};
use pma_core::Pma;

#[test]
fn stop_to_stop_cycles_keep_soc_near_target() {
    let p = params();
    let mut pma: Pma = Pma::new(p);
    let dt = p.ts_s;
    let m_eff = p.vehicle_mass_kg * p.rotating_mass_factor;
    let eta = p.gearbox_efficiency * p.differential_efficiency;
    let cap = p.battery_capacity_as;
    let mut v = 0.0f32;
    let mut soc = 0.55f32;
    let mut current = 0.0f32;
    let mut gear = [0u8; 4];
    let mut running = true;
    let mut seen = [false; Mode::COUNT];
    let mut halt_socs = Vec::new();
    let mut bad_flags = 0u32;
    let mut soc_lo = 1.0f32;
    let mut soc_hi = 0.0f32;
    let (mut rho_held, mut rho_risen, mut rho_fell) = (0u32, 0u32, 0u32);
    let mut prev_engine_charging = false;
    for cycle in 0..8 {
        // 0 accelerate to 22 m/s, 1 cruise 60 s, 2 brake at 400 kW, 3 dwell 40 s
        let mut phase = 0;
        let mut t_phase = 0.0f32;
        let mut steps = 0;
        let mut arrived = false;
        while phase < 4 && steps < 100_000 {
            steps += 1;
            let res = 0.001 * p.vehicle_mass_kg * 9.81 + 0.5 * 0.8 * 10.8 * 1.2 * v * v;
            let req = match phase {
                0 => 1.2e6,
                1 => res * v / eta,
                2 => -400e3 * eta,
                _ => 0.0,
            };
            let mut x = nominal(v, req, soc);
            let b = BatteryAtSoc::new(&VT, soc, 181.0, p.battery_resistance_scale, 1.0);
            for i in 0..2 {
                x.units[i].gear = gear[i];
                x.units[i].engine_running = running;
                if !running {
                    x.units[i].engine_max_power_w = 0.0;
                    x.units[i].pto_power_w = 0.0;
                }
                x.batteries[i].current_a = current;
                x.batteries[i].voltage_v = b.terminal_voltage_v(current);
            }
            let rho_before = pma.charge_factor();
            let o = pma.step(&x);
            seen[o.mode.index()] = true;
            // ϱ (eqs. 28–31) from this step's measured current: held while
            // discharging; charged without engine fuel in the previous
            // command (clutch open): rising while below 1
            let rho = pma.charge_factor();
            if current > 0.0 {
                assert_eq!(rho, rho_before, "ϱ moved while discharging");
                rho_held += 1;
            } else if current < 0.0 && !prev_engine_charging && rho_before < 1.0 {
                assert!(rho > rho_before, "ϱ {rho_before} → {rho} with free charge");
                rho_risen += 1;
            }
            if current < 0.0 && prev_engine_charging && rho < rho_before {
                rho_fell += 1;
            }
            prev_engine_charging = o.units[0].clutch_closed
                && o.units[0].engine_on
                && o.diagnostics.battery_power_w < 0.0;
            bad_flags |= o.faults.0
                & (FaultFlags::SOC_IMPLAUSIBLE
                    | FaultFlags::CURRENT_SENSOR_FAULT
                    | FaultFlags::GEAR_SIGNAL_FAULT
                    | FaultFlags::SAFE_MODE
                    | FaultFlags::NON_FINITE_INPUT
                    | FaultFlags::OUT_OF_RANGE_INPUT);
            for i in 0..2 {
                gear[i] = o.units[i].gear_request;
            }
            running = o.units[0].engine_on;
            // plant: traction at the gearbox input minus friction
            let trac = o.diagnostics.traction_power_w;
            let wheel =
                if trac >= 0.0 { trac * eta } else { trac / eta } - o.friction_brake_power_w;
            let f = wheel / v.max(0.5) - if v > 0.0 { res } else { 0.0 };
            v = (v + f / m_eff * dt).max(0.0);
            // batteries share the predicted terminal power equally
            let pt = o.diagnostics.battery_power_w / 2.0;
            current = b.current_exact_a(pt);
            soc -= current * dt / cap;
            soc_lo = soc_lo.min(soc);
            soc_hi = soc_hi.max(soc);
            t_phase += dt;
            match phase {
                0 if v >= 22.0 => {
                    phase = 1;
                    t_phase = 0.0;
                }
                1 if t_phase >= 60.0 => {
                    phase = 2;
                    t_phase = 0.0;
                }
                2 if v <= 0.05 => {
                    v = 0.0;
                    phase = 3;
                    t_phase = 0.0;
                }
                3 if t_phase >= 40.0 => phase = 4,
                _ => {}
            }
            if phase == 3 && !arrived {
                arrived = true;
                if cycle > 0 {
                    halt_socs.push(soc);
                }
            }
        }
        assert!(steps < 100_000, "cycle {cycle} did not finish");
    }
    assert_eq!(bad_flags, 0, "flags {bad_flags:#x}");
    assert!(
        soc_lo > p.soc_min - 0.01 && soc_hi < p.soc_max + 0.01,
        "{soc_lo}..{soc_hi}"
    );
    for (k, s) in halt_socs.iter().enumerate() {
        assert!((s - p.soc_target).abs() < 0.03, "halt {k}: SOC {s}");
    }
    for m in [Mode::Combined, Mode::Recuperation] {
        assert!(seen[m.index()], "{m:?} never used");
    }
    assert!(seen[Mode::PureElectric.index()] || seen[Mode::PureIce.index()]);
    let rho = pma.charge_factor();
    assert!(rho_held > 1000, "{rho_held} discharging steps");
    if !seen[Mode::Charge.index()] && !seen[Mode::HaltCharge.index()] {
        // charged by recuperation only (§4.3.3): ϱ = 1, and the unbounded
        // ratio E*_BAT/E*_ChrgFuel is at least 1 (no fuel beyond the
        // ϱ0-valued start attributed to the stored energy)
        assert_eq!(rho, 1.0);
        let raw = pma.charge_factor_state().raw();
        assert!(raw >= 1.0, "E*_BAT/E*_ChrgFuel = {raw}");
    }
    println!("ϱ held {rho_held} steps, rose {rho_risen}, fell {rho_fell}");
    let f = pma.f_rec();
    assert!(f != p.f_rec_initial, "F_Rec adapted");
    println!("halt SOCs {halt_socs:?}, SOC range {soc_lo}..{soc_hi}, rho {rho}, F_Rec {f}, modes seen {seen:?}");
}
