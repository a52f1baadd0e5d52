//! ϱ as the PMA updates it (eqs. 28–31 through `Pma::step`): the starting
//! account, held while discharging, falling while Charge Mode draws fuel,
//! rising with recuperation. The test is the plant: it feeds battery
//! currents that follow the controller's command (terminal voltage from
//! eq. 12 of the preset's cell tables) and re-derives every increment of the
//! two integrals by hand from the measured signals and the previous step's
//! operating point.

#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use pma_core::charge_factor::ChargeFactor;
use pma_core::efficiency::BatteryAtSoc;
use pma_core::params::Params;
use pma_core::signals::{Inputs, Mode, Outputs};
use pma_core::Pma;

/// Cells in series and capacity of the preset as the controller has them.
const N_SER: f32 = 181.0;
const CAP_AS: f32 = 90.0 * 3600.0;

struct Loop {
    pma: Pma,
    soc: f32,
    current: f32,
    prev: Option<(Inputs, Outputs)>,
}

impl Loop {
    /// One step at `v_mps` with request `req_w`; the battery current of this
    /// step's inputs is what the previous command drew.
    fn step(&mut self, v_mps: f32, req_w: f32) -> (Inputs, Outputs) {
        let p = *self.pma.params();
        let mut x = nominal(v_mps, req_w, self.soc);
        let b = BatteryAtSoc::new(&VT, self.soc, N_SER, p.battery_resistance_scale, 1.0);
        for i in 0..2 {
            x.batteries[i].current_a = self.current;
            x.batteries[i].voltage_v = b.terminal_voltage_v(self.current);
            if let Some((_, o)) = &self.prev {
                x.units[i].gear = o.units[i].gear_request;
            }
        }
        let o = self.pma.step(&x);
        // the two batteries share the commanded terminal power
        self.current = b.current_exact_a(o.diagnostics.battery_power_w / 2.0);
        self.soc -= self.current * p.ts_s / CAP_AS;
        self.prev = Some((x, o));
        (x, o)
    }
}

/// η_ICE·η_MG of eq. 31 for the engine charging of step `o` (inputs `x`), 0
/// when it did not charge with the engine: η_ICE = ΣP_ICE / P_Fuel, η_MG =
/// Pe_MG / P_MG with Pe_MG = battery terminal power − auxiliaries.
fn path_efficiency(x: &Inputs, o: &Outputs) -> f32 {
    let p_ice: f32 = o.units[..2].iter().map(|u| u.engine_power_w).sum();
    let p_mg: f32 = o.units[..2].iter().map(|u| u.mg_power_w).sum();
    let aux: f32 = x.batteries[..2].iter().map(|b| b.aux_power_w).sum();
    let d = &o.diagnostics;
    let engine_charges = o.units[0].clutch_closed
        && o.units[0].engine_on
        && d.battery_power_w < 0.0
        && p_mg < 0.0
        && d.fuel_power_w > 0.0;
    if engine_charges {
        (p_ice / d.fuel_power_w) * ((d.battery_power_w - aux) / p_mg).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The increments of E*_BAT (29) and E*_ChrgFuel (30, 31) for the signals
/// `x` measured in a step whose previous command was `prev`, J, from the
/// account `before`: charging adds `U_OC·I_chg·Ts` and `P_ChrgFuel·Ts`; a
/// discharge removes its energy at the account's average cost
/// (`ΔE*_ChrgFuel = ΔE*/ϱ_raw`, ϱ held).
fn increments(x: &Inputs, prev: &(Inputs, Outputs), before: &ChargeFactor, dt: f32) -> (f32, f32) {
    let mut internal = 0.0;
    let mut terminal = 0.0;
    for j in 0..2 {
        let b = &x.batteries[j];
        internal += N_SER * cell_ocv_v(b.soc) * -b.current_a;
        terminal += b.voltage_v * -b.current_a;
    }
    if internal < 0.0 {
        let de = internal * dt;
        return (de, de / before.raw());
    }
    let eta = path_efficiency(&prev.0, &prev.1);
    let fuel = if eta > 0.0 && terminal > 0.0 {
        terminal / eta
    } else {
        0.0
    };
    (internal * dt, fuel * dt)
}

#[test]
fn rho_through_the_controller_follows_eqs_28_to_31() {
    let mut params = Params::vt642();
    params.charge_factor_initial = 0.5;
    let p = params.validate().unwrap();
    let dt = p.ts_s;
    assert_eq!((p.soc_min, p.battery_cells_series), (0.3, 181));
    let mut l = Loop {
        pma: Pma::new(p),
        soc: 0.40,
        current: 0.0,
        prev: None,
    };

    // Start: E*_BAT(t0) = C_BAT · n_ser · n_bat · ∫_{0.3}^{0.4} U_cell dSOC
    // = 324 000 A·s · 181 · 2 · 0.1 · (3.625 + 3.655)/2 V = 42.6928 MJ,
    // valued at ϱ0 = 0.5: E*_ChrgFuel(t0) = 85.3857 MJ (no current in this step).
    l.step(20.0, 60e3);
    let c = *l.pma.charge_factor_state();
    assert!((c.stored_j - 42.6928e6).abs() < 100.0, "{}", c.stored_j);
    assert!((c.fuel_j - 85.3857e6).abs() < 200.0, "{}", c.fuel_j);
    assert_eq!(l.pma.charge_factor(), 0.5);

    // Charge Mode while cruising (SOC 0.40 far below the target 0.55): the
    // engine charges. Each step must add exactly U_OC·I_chg·Ts to E* (29) and
    // U_BAT·I_chg·Ts/(η_ICE·η_MG) of the previous command to E*_ChrgFuel
    // (30, 31). The increment's ratio U_OC/U_BAT · η_ICE·η_MG ≈ 0.99 · 0.40 ·
    // 0.93 ≈ 0.37 < ϱ = 0.5, so ϱ must fall at every step.
    let mut charge_steps = 0;
    let mut last = l.pma.charge_factor();
    for k in 0..1000 {
        let prev = l.prev.unwrap();
        let before = *l.pma.charge_factor_state();
        let (x, o) = l.step(20.0, 60e3);
        let (de, df) = increments(&x, &prev, &before, dt);
        let after = *l.pma.charge_factor_state();
        assert!(
            (after.stored_j - before.stored_j - de).abs() <= 8.0 + 1e-5 * de.abs(),
            "step {k}: ΔE* {} vs {de}",
            after.stored_j - before.stored_j
        );
        assert!(
            (after.fuel_j - before.fuel_j - df).abs() <= 16.0 + 1e-4 * df.abs(),
            "step {k}: ΔE*_ChrgFuel {} vs {df}",
            after.fuel_j - before.fuel_j
        );
        if k > 0 {
            assert_eq!(o.mode, Mode::Charge, "step {k}");
            assert!(df > 0.0 && de > 0.0, "step {k}: no charge from the engine");
            assert!(after.rho < last, "step {k}: ϱ {} did not fall", after.rho);
            charge_steps += 1;
        }
        last = after.rho;
    }
    assert!(charge_steps >= 999);
    // Bounds by hand for the 10 s: at most 2 packs × 300 A × ≈ 700 V =
    // 420 kW charged, ΔE* ≤ 4.2 MJ; every increment's ratio
    // U_OC/U_BAT · η_ICE·η_MG lies in [0.30, 0.43] (engine 0.35..0.45, MG
    // 0.88..0.95). ϱ(ΔE*) = (42.69 + ΔE*)/(85.39 + ΔE*/ratio) is then at least
    // (42.69 + 4.2)/(85.39 + 14.0) = 0.472, and below 0.5 for any charge.
    // (Measured: 3.49 MJ stored for 8.77 MJ of fuel, ratio 0.397, ϱ 0.4904.)
    let rho_charged = l.pma.charge_factor();
    let c = *l.pma.charge_factor_state();
    eprintln!(
        "Charge Mode: E* {:.4} MJ, E*_ChrgFuel {:.4} MJ, ϱ {rho_charged:.5}",
        c.stored_j / 1e6,
        c.fuel_j / 1e6
    );
    assert!((0.472..0.5).contains(&rho_charged), "{rho_charged}");

    // Discharging (pure electric or combined at 400 kW): ϱ held bit for bit,
    // the account drained at its average cost (ΔE*/ΔE*_ChrgFuel = ϱ).
    let mut discharged = 0;
    for k in 0..500 {
        let before = *l.pma.charge_factor_state();
        let (x, _) = l.step(20.0, 400e3);
        let after = *l.pma.charge_factor_state();
        if x.batteries[0].current_a > 0.0 {
            discharged += 1;
            assert_eq!(after.rho, before.rho, "step {k}");
            let de = before.stored_j - after.stored_j;
            let df = before.fuel_j - after.fuel_j;
            assert!(
                de > 0.0 && (de / df - before.raw()).abs() < 1e-3,
                "step {k}"
            );
        }
    }
    assert!(discharged >= 490, "{discharged} discharging steps");

    // Recuperation (braking 500 kW at the gearbox inputs): stored energy
    // without fuel, ϱ rises at every step; over the phase
    // ϱ_end = (E* + ΣΔE)/E*_ChrgFuel with E*_ChrgFuel unchanged. By hand:
    // ≈ 500 kW · η_MG 0.93 − 30 kW aux ≈ 435 kW into the packs for 5 s,
    // ΔE ≈ 2.2 MJ on E* ≈ 45.0 MJ over E*_ChrgFuel ≈ 91.9 MJ: ϱ rises from
    // 0.490 by ≈ 0.02 (measured ΣΔE 1.99 MJ, ϱ 0.4904 → 0.5120).
    // (the first braking step still measures the last discharge current)
    l.step(20.0, -500e3);
    let start = *l.pma.charge_factor_state();
    let mut sum_de = 0.0f64;
    let mut last = start.rho;
    for k in 0..500 {
        let prev = l.prev.unwrap();
        let before = *l.pma.charge_factor_state();
        let (x, o) = l.step(20.0, -500e3);
        let (de, df) = increments(&x, &prev, &before, dt);
        let now = l.pma.charge_factor();
        assert_eq!(o.mode, Mode::Recuperation, "step {k}");
        assert_eq!(df, 0.0, "step {k}: recuperation counted as fuel");
        assert_eq!(l.pma.charge_factor_state().fuel_j, start.fuel_j, "step {k}");
        assert!(de > 0.0 && now > last, "step {k}: ϱ {now} did not rise");
        sum_de += f64::from(de);
        last = now;
    }
    let end = *l.pma.charge_factor_state();
    let expected = (f64::from(start.stored_j) + sum_de) / f64::from(start.fuel_j);
    assert!(
        (f64::from(end.rho) - expected).abs() < 1e-5,
        "ϱ {} vs (E* + ΣΔE)/E*_ChrgFuel = {expected}",
        end.rho
    );
    eprintln!(
        "recuperation: E* {:.4} MJ + {:.4} MJ over E*_ChrgFuel {:.4} MJ: ϱ {:.5} → {:.5}",
        start.stored_j / 1e6,
        sum_de / 1e6,
        start.fuel_j / 1e6,
        start.rho,
        end.rho
    );
    assert!(end.rho > start.rho + 0.005, "{} → {}", start.rho, end.rho);
}
