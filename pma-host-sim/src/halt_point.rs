//! The halt charging operation point of eq. (19), optimised offline at
//! calibration from the vehicle's own maps (the plant's data): engine
//! full-load curve and fuel map, PTO, MG loss map and overload limit,
//! battery OCV, R_i and current limit, electric auxiliaries.
//!
//! At halt the gear is in neutral and the clutch closed; the engine drives
//! the MG, which supplies the auxiliaries and charges the battery. The signal
//! contract has no engine-speed request: the speed is the idle governor's
//! (pma-core `power_vector::halt`), so the point the PMA can command is the
//! best **power** at idle speed. Over the power, the path efficiency
//! `η_ICE·η_MG·η_BAT` (fuel → stored chemical energy, eqs. 24, 25, 31) rises
//! with the load (the engine's friction is shared by more power) to the
//! largest power the engine delivers at idle with the governor's reserve,
//! [`pma_core::power_vector::HALT_GOVERNOR_RESERVE`], or the MG or battery
//! limit. [`best_any_speed`] states what a speed request would gain (a
//! search over every speed of the full-load curve, not part of the
//! calibration).
//!
//! η_chrg^op of eq. (19) for λ at that point, per start/stop variant:
//! * start/stop off: the engines idle at halt anyway, so charging costs the
//!   fuel above normal halt: `η = ΔP_stored / ΔP_fuel` (marginal);
//! * start/stop at halt or always: the engines would be off at halt, so
//!   charging costs all their fuel, and the auxiliaries they carry meanwhile
//!   are energy the battery does not give: `η = (P_stored + P_aux) / P_fuel`.

use pma_core::power_vector::HALT_GOVERNOR_RESERVE;
use pma_plant::{PowerUnitConfig, TrainConfig};

/// The optimised halt charging point of one power unit on its battery.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HaltPoint {
    /// Engine speed, rad/s (the idle speed).
    pub speed_radps: f64,
    /// Battery terminal charging power of the whole vehicle, W (> 0).
    pub charge_power_w: f64,
    /// η_chrg^op with the engines idling anyway (start/stop off), -.
    pub efficiency_marginal: f64,
    /// η_chrg^op with the engines otherwise off (start/stop), -.
    pub efficiency_engine_on: f64,
    /// Path efficiency η_ICE·η_MG·η_BAT at the point, -.
    pub path_efficiency: f64,
}

/// One unit's figures at engine speed `w` and engine power `p_ice`.
struct Point {
    stored_w: f64,
    terminal_w: f64,
    fuel_w: f64,
    path: f64,
}

/// How many units share unit `u`'s battery, and the electric auxiliary
/// power `u` carries, W: the auxiliaries split evenly over the batteries,
/// each battery's share over the units on it.
fn battery_share(train: &TrainConfig, u: &PowerUnitConfig) -> (f64, f64) {
    let per_battery = train
        .units
        .iter()
        .filter(|v| v.battery == u.battery)
        .count() as f64;
    let aux_w = train.auxiliaries.electric_power_w / train.batteries.len() as f64 / per_battery;
    (per_battery, aux_w)
}

/// Evaluates unit 0 of `train` at halt: engine `p_ice` (W) at speed `w`
/// (rad/s); `None` beyond a limit.
fn point(train: &TrainConfig, w: f64, p_ice: f64, soc: f64) -> Option<Point> {
    let u = &train.units[0];
    let e = u.engine.as_ref()?;
    let mg = u.motor_generator.as_ref()?;
    let b = &train.batteries[u.battery?];
    let (per_battery, aux) = battery_share(train, u);
    let pto = u.pto.power_w(w);
    if p_ice > (1.0 - f64::from(HALT_GOVERNOR_RESERVE)) * e.full_load_power_w(w) + 1e-6 {
        return None;
    }
    let p_mg = -(p_ice - pto);
    let t_mg = p_mg / w;
    if t_mg.abs() > mg.overload_factor * mg.continuous_torque_nm() || w > mg.max_speed_radps {
        return None;
    }
    let pe = mg.electric_power_w(w, p_mg);
    // battery terminal power per battery share of this unit (+ discharge)
    let pt = pe + aux;
    let ocv = b.ocv_v(soc);
    let r = b.resistance_ohm(soc, pt >= 0.0);
    let d = ocv * ocv - 4.0 * r * pt;
    if d < 0.0 {
        return None;
    }
    let i = 2.0 * pt / (ocv + d.sqrt());
    if -i * per_battery > b.max_charge_current_a {
        return None;
    }
    let stored = -ocv * i;
    let fuel = e.fuel_rate_kgps(w, p_ice / w) * e.lower_heating_value_jpkg;
    let eta_ice = (p_ice - pto) / fuel;
    let eta_mg = pe / p_mg;
    let eta_bat = if pt < 0.0 { stored / -pt } else { 1.0 };
    Some(Point {
        stored_w: stored,
        terminal_w: pt,
        fuel_w: fuel,
        path: eta_ice * eta_mg * eta_bat,
    })
}

/// The best point of unit 0 at speed `w` over the engine power (1 kW steps,
/// then refined to 10 W): `(engine power W, point)`.
fn best_at(train: &TrainConfig, w: f64, soc: f64) -> Option<(f64, Point)> {
    let e = train.units[0].engine.as_ref()?;
    let pto = train.units[0].pto.power_w(w);
    let top = e.full_load_power_w(w);
    let mut best: Option<(f64, Point)> = None;
    let mut p = pto + 1e3;
    let mut step = 1e3;
    let mut refine = 0;
    while refine < 3 {
        match point(train, w, p, soc) {
            Some(pt) if pt.terminal_w < 0.0 => {
                if best.as_ref().is_none_or(|(_, b)| pt.path > b.path) {
                    best = Some((p, pt));
                }
                p += step;
            }
            Some(_) => p += step,
            None => {
                // a limit: go back and approach it with a finer step
                let Some((bp, _)) = best.as_ref() else { break };
                p = *bp + step / 10.0;
                step /= 10.0;
                refine += 1;
            }
        }
        if p > top {
            break;
        }
    }
    best
}

/// The optimised halt point of `train` at `soc` (module docs); `None` for a
/// train without engine, MG or battery on unit 0.
pub fn optimise(train: &TrainConfig, soc: f64) -> Option<HaltPoint> {
    let u = &train.units[0];
    let e = u.engine.as_ref()?;
    let units = train.units.len() as f64;
    let w_idle = e.idle_speed_radps;
    let (p_ice, at) = best_at(train, w_idle, soc)?;
    // normal halt: the MG supplies only the auxiliaries
    let pto = u.pto.power_w(w_idle);
    let mg = u.motor_generator.as_ref()?;
    let mut p0 = pto;
    for _ in 0..50 {
        // engine power whose MG output covers the auxiliaries exactly
        let base = point(train, w_idle, p0, soc)?;
        if base.terminal_w.abs() < 1.0 {
            break;
        }
        let dpe = mg.electric_power_w(w_idle, -(p0 + 100.0 - pto))
            - mg.electric_power_w(w_idle, -(p0 - pto));
        p0 -= base.terminal_w / (dpe / 100.0);
    }
    let base = point(train, w_idle, p0, soc)?;
    let (_, aux) = battery_share(train, u);
    Some(HaltPoint {
        speed_radps: w_idle,
        charge_power_w: -at.terminal_w * units,
        efficiency_marginal: (at.stored_w - base.stored_w) / (at.fuel_w - base.fuel_w),
        efficiency_engine_on: (at.stored_w + aux) / at.fuel_w,
        path_efficiency: at.path,
    })
    .filter(|_| p_ice > 0.0)
}

/// The best path efficiency at halt over every speed of the full-load curve
/// from idle to the rated speed in 10 rpm steps, each at its best power
/// (speed rad/s, vehicle charging power W, η): what an engine-speed request
/// at halt would reach against [`HaltPoint::path_efficiency`] at idle.
/// `None` for a train without engine, MG or battery on unit 0.
pub fn best_any_speed(train: &TrainConfig, soc: f64) -> Option<(f64, f64, f64)> {
    let e = train.units[0].engine.as_ref()?;
    let units = train.units.len() as f64;
    let w_idle = e.idle_speed_radps;
    let (_, at) = best_at(train, w_idle, soc)?;
    let mut best_any = (w_idle, -at.terminal_w * units, at.path);
    let mut w = w_idle;
    while w <= e.rated_speed_radps {
        if let Some((_, pt)) = best_at(train, w, soc) {
            if pt.path > best_any.2 {
                best_any = (w, -pt.terminal_w * units, pt.path);
            }
        }
        w += 10.0 * pma_plant::engine::RPM;
    }
    Some(best_any)
}

/// Pe_Rec^mean of eq. (32), W: what the batteries take while the driver
/// brakes at `brake_power_w` (gearbox inputs, total): each MG's electric
/// output at its equal share and its rated speed less the battery's share of
/// the auxiliaries, within the battery's charge limit at `soc`. (Beside the
/// halt point: the other operating point calibrated from the same maps.)
pub fn recuperation_power_mean_w(train: &TrainConfig, brake_power_w: f64, soc: f64) -> f64 {
    let mgs = train
        .units
        .iter()
        .filter(|u| u.motor_generator.is_some() && u.battery.is_some())
        .count();
    if mgs == 0 {
        return 0.0;
    }
    let share = brake_power_w / mgs as f64;
    let aux = train.auxiliaries.electric_power_w / train.batteries.len().max(1) as f64;
    let mut total = 0.0;
    for (b, bat) in train.batteries.iter().enumerate() {
        let mut electric = 0.0;
        for u in train.units.iter().filter(|u| u.battery == Some(b)) {
            if let Some(m) = &u.motor_generator {
                electric -= m.electric_power_w(m.rated_speed_radps, -share);
            }
        }
        total += (electric - aux)
            .min(bat.max_charge_current_a * bat.ocv_v(soc))
            .max(0.0);
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By hand from the preset's data at 600 rpm (62.83 rad/s), SOC 0.55,
    /// per unit: full load 1100 N·m → 69.1 kW, 90 % = 62.20 kW; PTO 3 kW;
    /// MG −59.20 kW at 942.2 N·m, loss 1500 + 314.2 + 236.9 + 4438.6 =
    /// 6489.7 W (the 9 × 9 map interpolates a little above) → Pe ≈ −52.7 kW;
    /// 15 kW auxiliaries → 37.7 kW into the battery.
    #[test]
    fn preset_point_by_hand() {
        let t = TrainConfig::preset("vt642-hybrid").unwrap();
        let h = optimise(&t, 0.55).unwrap();
        assert!((h.speed_radps - 62.83).abs() < 0.01);
        let per_unit = h.charge_power_w / 2.0;
        assert!((per_unit - 37.7e3).abs() < 0.4e3, "{per_unit}");
        // path: η_ICE = 59.2/(2.34·62.2 + 10) = 0.3809, η_MG ≈ 0.890, η_BAT ≈ 0.997
        assert!(
            (h.path_efficiency - 0.3809 * 0.890 * 0.997).abs() < 0.005,
            "{h:?}"
        );
        // marginal above normal halt; engine-on counts all fuel
        assert!(h.efficiency_marginal > h.path_efficiency && h.efficiency_marginal < 0.45);
        // engine on: (37.6 kW stored + 15 kW auxiliaries) / (2.34·62.2 + 10) kW
        assert!(
            (h.efficiency_engine_on - 52.6 / 155.55).abs() < 0.004,
            "{h:?}"
        );
        eprintln!("{h:?}");
        // a speed request would reach more (η_ICE higher at higher load)
        let any = best_any_speed(&t, 0.55).unwrap();
        assert!(any.2 > h.path_efficiency + 0.02, "{any:?} {h:?}");
        assert!(any.0 > h.speed_radps, "{any:?}");
    }
}
