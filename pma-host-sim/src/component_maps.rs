//! The controller's component maps ([`pma_core::maps::Maps`]) sampled from
//! the vehicle's own data (the plant's presets or the vehicle TOML): one
//! source for plant and controller.
//!
//! * Engine: the controller's speed axis spans the plant fuel map's speed
//!   axis in [`ENGINE_SPEED_POINTS`] uniform steps; at each node the plant's
//!   fuel power `H_u·ṁ(ω_i, M)` over the plant's torque nodes is fitted by a
//!   line `k_i·M + b_i` (least squares; exact for a map affine in torque,
//!   the presets' Willans lines).
//! * MG: the plant's loss map sampled on a uniform 9 × 9 grid over its speed
//!   and torque range (torque from 0).
//! * Battery: the cell's OCV and resistances sampled at SOC 0, 0.1, …, 1.
//!
//! Where the plant's nodes are nodes of the controller's grid (the presets:
//! 100 rpm, 300 rpm × 1/8 of the overload torque, 0.1 SOC) the two
//! interpolations agree everywhere; otherwise [`Fidelity`] states the
//! largest deviation between nodes. [`rust_source`] writes the maps as the
//! `const` the firmware is built with (`cargo xtask codegen`).

use anyhow::{bail, Result};
use pma_core::maps::{
    Axis, Maps, CELL_SOC_POINTS, CELL_SOC_STEP, ENGINE_SPEED_POINTS, MG_SPEED_POINTS,
    MG_TORQUE_POINTS,
};
use pma_plant::battery::BatteryConfig;
use pma_plant::engine::EngineConfig;
use pma_plant::motor_generator::MotorGeneratorConfig;
use pma_plant::TrainConfig;

/// How closely the controller's maps follow the plant's, between and at
/// the controller's nodes (largest deviations over a grid 8 times finer).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fidelity {
    /// Engine fuel power, largest |controller − plant| / plant, up to the
    /// full-load torque, -.
    pub engine_fuel_rel: f64,
    /// MG loss, largest |controller − plant|, W.
    pub mg_loss_w: f64,
    /// Cell OCV and resistances, largest |controller − plant| / plant, -.
    pub battery_rel: f64,
}

/// The maps of `train` (the defaults of [`Maps::vt642`] for a component the
/// train lacks, e.g. the diesel's MG and battery).
///
/// # Errors
/// A map whose sampled values break a rule of [`Maps::check`].
pub fn maps_for(train: &TrainConfig) -> Result<Maps> {
    let mut m = Maps::vt642();
    if let Some(e) = train.units.iter().find_map(|u| u.engine.as_ref()) {
        engine_into(e, &mut m);
    }
    if let Some(mg) = train.units.iter().find_map(|u| u.motor_generator.as_ref()) {
        mg_into(mg, &mut m);
    }
    if let Some(b) = train.batteries.first() {
        battery_into(b, &mut m);
    }
    if let Err((field, rule)) = m.check() {
        bail!(
            "vehicle `{}`: the controller's `{field}` sampled from the vehicle's maps breaks {rule:?}",
            train.name
        );
    }
    Ok(m)
}

fn engine_into(e: &EngineConfig, m: &mut Maps) {
    let x = &e.fuel_map.x;
    let (lo, hi) = (x[0], x[x.len() - 1]);
    let step = (hi - lo) / (ENGINE_SPEED_POINTS - 1) as f64;
    m.engine_speed_radps = Axis {
        first: lo as f32,
        step: step as f32,
    };
    let torques = &e.fuel_map.y;
    for i in 0..ENGINE_SPEED_POINTS {
        let w = lo + step * i as f64;
        let (k, b) = fit_line(torques, |t| {
            e.fuel_rate_kgps(w, t) * e.lower_heating_value_jpkg
        });
        m.engine_fuel_power_per_torque_wpnm[i] = k as f32;
        m.engine_fuel_power_at_zero_torque_w[i] = b as f32;
    }
}

/// Least-squares line `k·x + b` through `f` at the points `xs`.
fn fit_line(xs: &[f64], f: impl Fn(f64) -> f64) -> (f64, f64) {
    let n = xs.len() as f64;
    let (mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0);
    for &x in xs {
        let y = f(x);
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
    }
    let k = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    (k, (sy - k * sx) / n)
}

fn mg_into(mg: &MotorGeneratorConfig, m: &mut Maps) {
    let x = &mg.loss_map.x;
    let y = &mg.loss_map.y;
    let w_hi = x[x.len() - 1];
    let w_lo = x[0].max(0.0);
    let w_step = (w_hi - w_lo) / (MG_SPEED_POINTS - 1) as f64;
    let t_step = y[y.len() - 1] / (MG_TORQUE_POINTS - 1) as f64;
    m.mg_speed_radps = Axis {
        first: w_lo as f32,
        step: w_step as f32,
    };
    m.mg_torque_nm = Axis {
        first: 0.0,
        step: t_step as f32,
    };
    for i in 0..MG_SPEED_POINTS {
        for j in 0..MG_TORQUE_POINTS {
            let w = w_lo + w_step * i as f64;
            m.mg_loss_w[i][j] = mg.loss_w(w, t_step * j as f64) as f32;
        }
    }
}

fn battery_into(b: &BatteryConfig, m: &mut Maps) {
    for i in 0..CELL_SOC_POINTS {
        let s = f64::from(CELL_SOC_STEP) * i as f64;
        let s = s.min(1.0);
        m.cell_ocv_v[i] = b.cell_ocv.eval(s) as f32;
        m.cell_resistance_discharge_ohm[i] = b.cell_resistance_discharge.eval(s) as f32;
        m.cell_resistance_charge_ohm[i] = b.cell_resistance_charge.eval(s) as f32;
    }
    m.cell_capacity_ah = b.cell_capacity_ah as f32;
}

/// The largest deviations of `m` from `train`'s maps over a grid 8 times
/// finer than the controller's (module docs).
pub fn fidelity(train: &TrainConfig, m: &Maps) -> Fidelity {
    let mut f = Fidelity::default();
    const SUB: usize = 8;
    if let Some(e) = train.units.iter().find_map(|u| u.engine.as_ref()) {
        let a = m.engine_speed_radps;
        for i in 0..=(ENGINE_SPEED_POINTS - 1) * SUB {
            let w = f64::from(a.first) + f64::from(a.step) * i as f64 / SUB as f64;
            let t_max = e.full_load_torque_nm(w);
            for j in 0..=16 {
                let t = t_max * j as f64 / 16.0;
                let plant = e.fuel_rate_kgps(w, t) * e.lower_heating_value_jpkg;
                let ctrl = f64::from(m.engine_fuel_power_w(w as f32, t as f32));
                if plant > 0.0 {
                    f.engine_fuel_rel = f.engine_fuel_rel.max((ctrl - plant).abs() / plant);
                }
            }
        }
    }
    if let Some(mg) = train.units.iter().find_map(|u| u.motor_generator.as_ref()) {
        let (a, b) = (m.mg_speed_radps, m.mg_torque_nm);
        for i in 0..=(MG_SPEED_POINTS - 1) * SUB {
            let w = f64::from(a.first) + f64::from(a.step) * i as f64 / SUB as f64;
            for j in 0..=(MG_TORQUE_POINTS - 1) * SUB {
                let t = f64::from(b.step) * j as f64 / SUB as f64;
                let d = f64::from(m.mg_loss_at_w(w as f32, t as f32)) - mg.loss_w(w, t);
                f.mg_loss_w = f.mg_loss_w.max(d.abs());
            }
        }
    }
    if let Some(bat) = train.batteries.first() {
        for i in 0..=(CELL_SOC_POINTS - 1) * SUB {
            let s = i as f64 / ((CELL_SOC_POINTS - 1) * SUB) as f64;
            let (i0, t) =
                pma_core::interp::cell(0.0, 1.0 / CELL_SOC_STEP, CELL_SOC_POINTS, s as f32);
            let at = |y: &[f32; CELL_SOC_POINTS]| f64::from(y[i0] + (y[i0 + 1] - y[i0]) * t);
            for (ctrl, plant) in [
                (at(&m.cell_ocv_v), bat.cell_ocv.eval(s)),
                (
                    at(&m.cell_resistance_discharge_ohm),
                    bat.cell_resistance_discharge.eval(s),
                ),
                (
                    at(&m.cell_resistance_charge_ohm),
                    bat.cell_resistance_charge.eval(s),
                ),
            ] {
                f.battery_rel = f.battery_rel.max((ctrl - plant).abs() / plant.abs());
            }
        }
    }
    f
}

/// `m` as the Rust source of `pma-core/src/maps/vt642.rs` (the firmware's
/// default maps), from the preset `preset`.
pub fn rust_source(m: &Maps, preset: &str) -> String {
    fn arr(v: &[f32]) -> String {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("[{}]", items.join(", "))
    }
    fn axis(a: &Axis) -> String {
        format!("Axis {{ first: {:?}, step: {:?} }}", a.first, a.step)
    }
    let rows: Vec<String> = m
        .mg_loss_w
        .iter()
        .map(|r| format!("        {},", arr(r)))
        .collect();
    format!(
        "//! The maps of the `{preset}` preset, generated from the vehicle data by\n\
         //! `cargo xtask codegen` (do not edit; a test of `pma-host-sim` fails when\n\
         //! this file is stale).\n\
         \n\
         use super::{{Axis, Maps}};\n\
         \n\
         /// The `{preset}` maps.\n\
         #[rustfmt::skip]\n\
         pub(super) const VT642: Maps = Maps {{\n\
         \x20   engine_speed_radps: {},\n\
         \x20   engine_fuel_power_per_torque_wpnm: {},\n\
         \x20   engine_fuel_power_at_zero_torque_w: {},\n\
         \x20   mg_speed_radps: {},\n\
         \x20   mg_torque_nm: {},\n\
         \x20   mg_loss_w: [\n{}\n    ],\n\
         \x20   cell_ocv_v: {},\n\
         \x20   cell_resistance_discharge_ohm: {},\n\
         \x20   cell_resistance_charge_ohm: {},\n\
         \x20   cell_capacity_ah: {:?},\n\
         }};\n",
        axis(&m.engine_speed_radps),
        arr(&m.engine_fuel_power_per_torque_wpnm),
        arr(&m.engine_fuel_power_at_zero_torque_w),
        axis(&m.mg_speed_radps),
        axis(&m.mg_torque_nm),
        rows.join("\n"),
        arr(&m.cell_ocv_v),
        arr(&m.cell_resistance_discharge_ohm),
        arr(&m.cell_resistance_charge_ohm),
        m.cell_capacity_ah,
    )
}

/// The preset the firmware's default maps come from.
pub const FIRMWARE_PRESET: &str = "vt642-hybrid";

#[cfg(test)]
mod tests {
    use super::*;

    fn preset() -> TrainConfig {
        TrainConfig::preset(FIRMWARE_PRESET).unwrap()
    }

    /// At every node of the controller's grids its map is the plant's, to
    /// f32 rounding.
    #[test]
    fn controller_equals_plant_at_every_node() {
        let t = preset();
        let m = maps_for(&t).unwrap();
        let e = t.units[0].engine.as_ref().unwrap();
        for i in 0..ENGINE_SPEED_POINTS {
            let w = m.engine_speed_radps.at(i);
            for &torque in e.fuel_map.y.iter() {
                let plant = e.fuel_rate_kgps(f64::from(w), torque) * e.lower_heating_value_jpkg;
                let ctrl = f64::from(m.engine_fuel_power_w(w, torque as f32));
                assert!(
                    (ctrl - plant).abs() <= 2e-6 * plant,
                    "{w} rad/s {torque} N·m: {ctrl} vs {plant}"
                );
            }
        }
        let mg = t.units[0].motor_generator.as_ref().unwrap();
        for i in 0..MG_SPEED_POINTS {
            for j in 0..MG_TORQUE_POINTS {
                let (w, tq) = (m.mg_speed_radps.at(i), m.mg_torque_nm.at(j));
                let plant = mg.loss_w(f64::from(w), f64::from(tq));
                let ctrl = f64::from(m.mg_loss_at_w(w, tq));
                assert!(
                    (ctrl - plant).abs() <= 2e-6 * plant,
                    "{w} {tq}: {ctrl} vs {plant}"
                );
            }
        }
        let b = &t.batteries[0];
        for i in 0..CELL_SOC_POINTS {
            let s = i as f64 * 0.1;
            assert!((f64::from(m.cell_ocv_v[i]) - b.cell_ocv.eval(s)).abs() < 1e-6);
            let r = b.cell_resistance_charge.eval(s);
            assert!((f64::from(m.cell_resistance_charge_ohm[i]) - r).abs() < 1e-6 * r.max(1e-3));
        }
    }

    /// Between the nodes: the preset's plant nodes are nodes of the
    /// controller's grids, so the interpolations agree there too (to f32
    /// rounding, < 1e-5); a vehicle whose nodes are not (an MG map on 7
    /// uneven speeds) has a deviation that is stated and bounded by the
    /// curvature of its ω² term: `0.06 W·s²·Δω²/4` on the 9-point grid.
    #[test]
    fn interpolation_error_between_nodes_is_stated_and_bounded() {
        let t = preset();
        let f = fidelity(&t, &maps_for(&t).unwrap());
        assert!(f.engine_fuel_rel < 1e-5, "{f:?}");
        assert!(f.mg_loss_w < 0.05, "{f:?}");
        assert!(f.battery_rel < 1e-5, "{f:?}");
        let mut t = preset();
        let rpm = pma_plant::engine::RPM;
        for u in t.units.iter_mut() {
            let mg = u.motor_generator.as_mut().unwrap();
            let speeds: Vec<f64> = [0.0, 100.0, 500.0, 900.0, 1500.0, 1900.0, 2400.0]
                .iter()
                .map(|n| n * rpm)
                .collect();
            let y = mg.loss_map.y.clone();
            let z = speeds
                .iter()
                .map(|w| {
                    y.iter()
                        .map(|tq| 1.5e3 + 5.0 * w + 0.06 * w * w + 0.005 * tq * tq)
                        .collect()
                })
                .collect();
            mg.loss_map = pma_plant::table::Table2 { x: speeds, y, z };
        }
        let m = maps_for(&t).unwrap();
        let f = fidelity(&t, &m);
        // both interpolate the same smooth law: each deviates from it by at
        // most 0.06·Δω²/4 on its own grid (plant's widest step 600 rpm)
        let bound = 0.06 * (600.0 * rpm).powi(2) / 4.0
            + 0.06 * f64::from(m.mg_speed_radps.step).powi(2) / 4.0;
        assert!(
            f.mg_loss_w > 1.0 && f.mg_loss_w <= bound,
            "{f:?} bound {bound}"
        );
    }
}
