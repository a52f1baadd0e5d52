//! Hand calculations and invariants on the whole train model.

use pma_plant::engine::RPM;
use pma_plant::vehicle::GRAVITY_MPS2;
use pma_plant::{Train, TrainCommand, TrainConfig, TrainMeasurements, UnitCommand};

fn diesel() -> Train {
    let mut t = Train::new(&TrainConfig::preset("vt642-diesel").unwrap(), 0.55).unwrap();
    t.set_engines_running();
    t
}

/// Drives every unit in `gear` with the clutch closed and a gearbox-input
/// power `p_in_w` (total), the engine carrying its PTO on top.
fn drive(
    t: &mut Train,
    meas: &mut TrainMeasurements,
    gear: u8,
    p_in_w: f64,
    grade: f64,
    dt: f64,
    steps: usize,
) {
    let n = t.unit_count();
    let mut cmd = TrainCommand::idle(n);
    for _ in 0..steps {
        t.measurements_into(meas);
        for (k, c) in cmd.units.iter_mut().enumerate() {
            *c = UnitCommand {
                engine_on: true,
                engine_power_w: p_in_w / n as f64 + meas.units[k].pto_power_w,
                mg_power_w: 0.0,
                clutch_closed: true,
                gear,
            };
        }
        t.step(dt, &cmd, grade);
    }
    t.measurements_into(meas);
}

#[test]
fn steady_speed_on_a_grade_matches_eq1_by_hand() {
    // 5 ‰ uphill, 20 m/s. Eq. (1) at v̇ = 0:
    // F = c_r m g cos α + ½ c_D A ρ v² + m g sin α
    //   = 0.001·83000·9.81·cos α + ½·0.8·10.8·1.2·400 + 83000·9.81·sin α
    //   ≈ 814.22 + 2073.60 + 4071.10 = 6958.9 N ⇒ P_wheel = F v = 139.18 kW;
    // gearbox input P_in = P_wheel / (η_GR η_Dif) = 139.18 / (0.97·0.95) = 151.03 kW.
    let alpha = 0.005_f64.atan();
    let m = 83_000.0;
    let v = 20.0;
    let f = 0.001 * m * GRAVITY_MPS2 * alpha.cos()
        + 0.5 * 0.8 * 10.8 * 1.2 * v * v
        + m * GRAVITY_MPS2 * alpha.sin();
    assert!((f - 6958.9).abs() < 0.1, "{f}");
    let p_in = f * v / (0.97 * 0.95);
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    // engage 6th and start a little slow: the speed must settle at 20 m/s
    drive(&mut t, &mut meas, 6, 0.0, alpha, 0.01, 1);
    t.set_speed_mps(18.0);
    drive(&mut t, &mut meas, 6, p_in, alpha, 0.01, 200_000);
    assert!((t.speed_mps() - v).abs() < 0.01, "{}", t.speed_mps());
    assert!(t.energy().relative_error() < 1e-9);
}

#[test]
fn coast_down_from_80_kmh() {
    // Neutral, engines at idle, flat: m_eq v̇ = −(c_r m g + k v²), k = ½ c_D A ρ = 5.184 kg/m.
    // Closed form: v(t) = √(a/b) tan(atan(v0 √(b/a)) − √(ab) t) with
    // a = c_r m g / m_eq, b = k / m_eq. At 80 km/h: v̇ = −(814.23 + 2560.0)/89640 = −0.03764 m/s².
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    let v0 = 80.0 / 3.6;
    t.set_speed_mps(v0);
    let cmd = TrainCommand {
        units: vec![
            UnitCommand {
                engine_on: true,
                ..Default::default()
            };
            2
        ],
        ..Default::default()
    };
    t.step(1e-4, &cmd, 0.0);
    let m_eq = 83_000.0 * 1.08;
    let k = 0.5 * 0.8 * 10.8 * 1.2;
    let a0 = -(0.001 * 83_000.0 * GRAVITY_MPS2 + k * v0 * v0) / m_eq;
    assert!((a0 + 0.03764).abs() < 1e-5, "{a0}");
    assert!(
        (t.acceleration_mps2() - a0).abs() < 1e-6,
        "{} vs {a0}",
        t.acceleration_mps2()
    );
    let (a, b) = (0.001 * 83_000.0 * GRAVITY_MPS2 / m_eq, k / m_eq);
    let t_end = 120.0;
    for _ in 0..(t_end / 0.01) as usize {
        t.step(0.01, &cmd, 0.0);
    }
    let hand =
        (a / b).sqrt() * ((v0 * (b / a).sqrt()).atan() - (a * b).sqrt() * (t_end + 1e-4)).tan();
    assert!(
        (t.speed_mps() - hand).abs() < 1e-3,
        "{} vs {hand}",
        t.speed_mps()
    );
    t.measurements_into(&mut meas);
    assert_eq!(meas.units[0].gear, 0);
    assert!(t.energy().relative_error() < 1e-9);
}

#[test]
fn reaches_120_kmh_on_the_flat() {
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    drive(&mut t, &mut meas, 6, 0.0, 0.0, 0.01, 1);
    t.set_speed_mps(100.0 / 3.6);
    // full load: more than the engines can give, the plant saturates at the full-load curve
    let mut secs = 0.0;
    while t.speed_mps() < 120.0 / 3.6 && secs < 600.0 {
        drive(&mut t, &mut meas, 6, 2e6, 0.0, 0.01, 100);
        secs += 1.0;
    }
    eprintln!("100 -> 120 km/h on the flat in 6th at full load: {secs:.0} s");
    assert!(t.speed_mps() >= 120.0 / 3.6, "{} km/h", t.speed_mps() * 3.6);
    assert!(meas.units[0].engine_saturated);
    assert!(meas.saturated_steps > 0);
}

#[test]
fn starting_tractive_effort_of_the_desiro_order() {
    // 1st gear through the converter, clutch closed, full load from standstill:
    // the wheel force at the start is the traction (adhesion) limit, 95 kN,
    // (the converter alone could give 2·2.02·(ω/K)²·i_GR i_Dif η / r ≈ 122 kN at 1800 rpm).
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    let mut f_max: f64 = 0.0;
    for _ in 0..300 {
        drive(&mut t, &mut meas, 1, 2e6, 0.0, 0.01, 1);
        if t.speed_mps() < 1.0 {
            f_max = f_max.max(meas.wheel_force_n);
        }
    }
    eprintln!("diesel starting tractive effort {:.1} kN", f_max / 1e3);
    assert!((90e3..=100e3).contains(&f_max), "{f_max} N");
    assert!(t.energy().relative_error() < 1e-9);
    // hybrid, pure electric launch (clutch open): the MGs alone through the converters
    let mut h = Train::new(&TrainConfig::preset("vt642-hybrid").unwrap(), 0.55).unwrap();
    h.set_engines_running();
    let mut cmd = TrainCommand::idle(2);
    let mut f_max: f64 = 0.0;
    for _ in 0..300 {
        h.measurements_into(&mut meas);
        for (k, c) in cmd.units.iter_mut().enumerate() {
            *c = UnitCommand {
                engine_on: true,
                engine_power_w: 0.0,
                mg_power_w: meas.units[k].mg_max_motor_power_w,
                clutch_closed: false,
                gear: 1,
            };
        }
        h.step(0.01, &cmd, 0.0);
        h.measurements_into(&mut meas);
        if h.speed_mps() < 1.0 {
            f_max = f_max.max(meas.wheel_force_n);
        }
    }
    eprintln!(
        "hybrid pure-electric starting tractive effort {:.1} kN",
        f_max / 1e3
    );
    assert!(
        (80e3..=100e3).contains(&f_max),
        "hybrid electric launch {f_max} N"
    );
    assert!(
        h.energy().relative_error() < 1e-9,
        "{}",
        h.energy().relative_error()
    );
    assert!(h.energy().battery_chemical_j > 0.0);
}

#[test]
fn converter_stall_in_the_train_matches_k_and_torque_ratio() {
    // Vehicle held by the friction brake, 1st gear, engine at a fixed power:
    // the input shaft settles where M_Imp = (ω/K)² equals the engine's net torque;
    // the turbine torque is then 2.02 M_Imp (turbine at rest).
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    let mut cmd = TrainCommand::idle(2);
    cmd.friction_brake_force_n = 125e3;
    let p_net = 100e3; // per unit, at the gearbox input
    for _ in 0..2000 {
        t.measurements_into(&mut meas);
        for (k, c) in cmd.units.iter_mut().enumerate() {
            *c = UnitCommand {
                engine_on: true,
                engine_power_w: p_net + meas.units[k].pto_power_w,
                mg_power_w: 0.0,
                clutch_closed: true,
                gear: 1,
            };
        }
        t.step(0.01, &cmd, 0.0);
    }
    t.measurements_into(&mut meas);
    assert_eq!(t.speed_mps(), 0.0);
    let w = meas.units[0].mg_speed_radps;
    // (w/K)² · w = p_net  ⇒  w = (p_net K²)^(1/3)
    let hand_w = (p_net * 5.76 * 5.76_f64).powf(1.0 / 3.0);
    assert!((w - hand_w).abs() < 0.01 * hand_w, "{w} vs {hand_w} rad/s");
    let m_imp = (hand_w / 5.76).powi(2);
    let ratio = 4.4854 * 2.59;
    let f_hand = 2.0 * 2.02 * m_imp * ratio / 0.38 * 0.97 * 0.95;
    assert!(
        (meas.wheel_force_n - f_hand).abs() < 0.02 * f_hand,
        "{} vs {f_hand}",
        meas.wheel_force_n
    );
    assert!(w / RPM > 1000.0);
}

#[test]
fn reported_limits_and_saturation_flags() {
    let mut h = Train::new(&TrainConfig::preset("vt642-hybrid").unwrap(), 0.55).unwrap();
    h.set_engines_running();
    let mut meas = h.measurements();
    // engine idling at 600 rpm: full-load power there (1100 N·m · 62.83 rad/s)
    assert!((meas.units[0].engine_max_power_w - 1100.0 * 600.0 * RPM).abs() < 1.0);
    assert_eq!(meas.batteries[0].max_discharge_current_a, 300.0);
    assert_eq!(meas.batteries[0].max_charge_current_a, 300.0);
    // an MG command above the reported limit is saturated and flagged
    let mut cmd = TrainCommand::idle(2);
    for c in cmd.units.iter_mut() {
        c.engine_on = true;
        c.gear = 1;
        c.mg_power_w = 5e6;
    }
    h.step(0.01, &cmd, 0.0);
    h.measurements_into(&mut meas);
    assert!(meas.units[0].mg_saturated && meas.saturated);
    // engine off: no power, no PTO
    h.set_engine_fault(1, true);
    h.step(0.01, &cmd, 0.0);
    h.measurements_into(&mut meas);
    assert_eq!(meas.units[1].engine_max_power_w, 0.0);
    assert!(meas.units[1].engine_fault);
    // battery failure: MG limits go to zero
    h.set_battery_fault(0, true);
    h.step(0.01, &cmd, 0.0);
    h.measurements_into(&mut meas);
    assert_eq!(meas.units[0].mg_max_motor_power_w, 0.0);
    assert!(meas.batteries[0].fault && !meas.batteries[0].connected);
    assert!(h.energy().relative_error() < 1e-9);
    // non-finite commands do not poison the state
    cmd.units[0].mg_power_w = f64::NAN;
    cmd.friction_brake_power_w = f64::INFINITY;
    h.step(0.01, &cmd, f64::NAN);
    assert!(h.speed_mps().is_finite() && h.energy().residual_j().is_finite());
}

#[test]
fn every_preset_runs_and_its_ledger_closes() {
    for name in TrainConfig::PRESETS {
        let cfg = TrainConfig::preset(name).unwrap();
        let mut t = Train::new(&cfg, 0.55).unwrap();
        t.set_engines_running();
        let n = t.unit_count();
        let mut meas = TrainMeasurements::default();
        let mut cmd = TrainCommand::idle(n);
        let phases: [(u8, f64, bool, f64); 3] = [
            (1, 120e3, true, 20.0),
            (3, 100e3, true, 20.0),
            (3, -150e3, false, 10.0),
        ];
        for (gear, mg, clutch, secs) in phases {
            for _ in 0..(secs / 0.01) as usize {
                t.measurements_into(&mut meas);
                for (k, c) in cmd.units.iter_mut().enumerate() {
                    let u = &meas.units[k];
                    *c = UnitCommand {
                        engine_on: true,
                        engine_power_w: if clutch {
                            150e3 + u.pto_power_w
                        } else {
                            u.pto_power_w
                        },
                        mg_power_w: mg,
                        clutch_closed: clutch,
                        gear,
                    };
                }
                t.step(0.01, &cmd, 0.004);
            }
        }
        t.measurements_into(&mut meas);
        let l = t.energy();
        assert!(l.relative_error() < 1e-9, "{name}: {}", l.relative_error());
        assert!(t.speed_mps() > 5.0, "{name}: {}", t.speed_mps());
        match cfg.topology {
            pma_plant::Topology::Diesel => {
                assert!(meas.batteries.is_empty());
                assert_eq!(l.battery_chemical_j, 0.0);
                assert!(meas
                    .units
                    .iter()
                    .all(|u| u.mg_fault && u.mg_max_motor_power_w == 0.0));
                assert!(meas.units[0].aux_generator_shaft_power_w > 0.0);
            }
            pma_plant::Topology::OneEngineRemoved => {
                assert_eq!(meas.batteries.len(), 1);
                assert!(meas.units[1].engine_fault && meas.units[1].engine_max_power_w == 0.0);
                assert!(l.recuperated_j > 0.0 && l.battery_chemical_j != 0.0);
            }
            pma_plant::Topology::SharedBattery => {
                assert_eq!(meas.batteries.len(), 1);
                assert_eq!(meas.batteries[0].max_discharge_current_a, 600.0);
                assert!(l.recuperated_j > 0.0);
            }
            pma_plant::Topology::BatteryPerUnit => {
                assert_eq!(meas.batteries.len(), 2);
                assert!(l.recuperated_j > 0.0);
                // the DC link balances: terminal = MG electric + aux served
                assert!(
                    (l.battery_terminal_j - l.mg_electric_j - l.aux_electric_j).abs()
                        < 1e-6 * l.aux_electric_j
                );
            }
        }
    }
}

#[test]
fn an_over_speeding_downshift_is_refused() {
    let mut t = diesel();
    let mut meas = TrainMeasurements::default();
    drive(&mut t, &mut meas, 6, 0.0, 0.0, 0.01, 1);
    t.set_speed_mps(25.0);
    // 2nd at 25 m/s: 25 · 3.199 · 2.59 / 0.38 = 545 rad/s > 2400 rpm
    drive(&mut t, &mut meas, 2, 0.0, 0.0, 0.01, 1);
    assert_eq!(meas.units[0].gear, 6);
    assert!(meas.units[0].gear_invalid && meas.saturated);
    // 5th is fine: 25 · 1.1524 · 2.59 / 0.38 = 196 rad/s
    drive(&mut t, &mut meas, 5, 0.0, 0.0, 0.01, 1);
    assert_eq!(meas.units[0].gear, 5);
    assert!(!meas.units[0].gear_invalid);
    assert!(t.energy().relative_error() < 1e-9);
}
