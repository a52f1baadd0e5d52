//! Energy-cost-equivalent charge factor ϱ (§4.3.3, eqs. 28–31).
//!
//! ϱ is the ratio of the energy stored in the battery to the fuel energy
//! spent to store it (28): `ϱ = E*_BAT / E*_ChrgFuel`, bounded to
//! `[η_chrg^min, 1]`. While charging (SOC̊ > 0) both integrals grow: the
//! stored energy by `U_OC·I_chg` (29; `I_chg = −I_BAT` with our
//! discharge-positive current), the fuel energy by
//! `P_ChrgFuel = U_BAT·I_chg / (η_ICE·η_MG)` (30, 31) when the engine
//! charges, by nothing when the charge is recuperated or external. So ϱ
//! falls while Charge Mode draws fuel (the increment's ratio
//! `U_OC/(U_BAT)·η_ICE·η_MG < ϱ`), rises with recuperation (stored energy
//! without fuel), and stays at 1 when all of the stored energy was free.
//!
//! # "Held" while discharging: our reading and the literal law
//! The publication: "In the case of discharging, SOC̊ ≤ 0, the PMA modifies
//! (28) and holds ϱ(t) constant." It does not say what becomes of the two
//! integrals meanwhile. We hold ϱ by treating the battery as an account at
//! its average cost: a discharge of `ΔE` removes `ΔE` from E*_BAT and
//! `ΔE/ϱ_raw` from E*_ChrgFuel, so the ratio is unchanged while
//! discharging *and* at the next charge, and the account stays bounded
//! over a long journey. The two literal readings differ:
//! * **(29) keeps integrating** (`U_OC·I_BAT` is negative while
//!   discharging), ϱ only frozen: at the next charge (28) divides a reduced
//!   E*_BAT by the full E*_ChrgFuel, so ϱ jumps down after every discharge,
//!   and on a charge-sustaining journey (E*_BAT back at its start,
//!   E*_ChrgFuel only growing) ϱ falls towards η_chrg^min within a few
//!   cycles, which is not the behaviour of Fig. 10b (ϱ rising back during
//!   every recuperation, at 1 for parts of the cycle).
//! * **Both integrals frozen**: ϱ becomes the lifetime average charging
//!   efficiency, ever stiffer as the integrals grow.
//!
//! By hand, start 10 MJ at ϱ_0 = 1 (fuel account 10 MJ); the engine charges
//! 2 MJ at a path efficiency 0.4 (5 MJ fuel): ϱ = 12/15 = 0.8 in every
//! reading. Then 2 MJ are discharged and 2 MJ recuperated:
//! * ours: discharge → 10 MJ / (15 − 2/0.8 = 12.5 MJ), ϱ = 0.8 held;
//!   recuperation → 12/12.5 = **0.96**;
//! * (29) running: discharge → 10/15 (ϱ shown 0.8); recuperation → 12/15 =
//!   **0.8** (the recuperated energy only refills what was spent);
//! * both frozen: recuperation → 14/15 = **0.933**.
//!
//! All three hold ϱ while discharging; they differ in how much a later
//! recuperation raises it. The test `held_reading_against_the_literal_law`
//! checks our figure.
//!
//! In f32 the two subtractions of a discharge step round independently, so
//! the account's ratio, which the next charge reads back, drifts from the
//! held ϱ by at most ≈ 4 ε (ε = 2^-23) relative per discharging step; on the
//! one-way journey the largest step seen at the next charge was a fall of
//! 1.1e-5 relative after a long pure-electric run (`tests/tests/core_loop.rs`
//! allows exactly that bound and no more).
//!
//! The starred energies count only charge stored inside
//! `[SOC_min, SOC_max]` (the publication's "*"): increments outside the
//! window are ignored, and E*_BAT starts at the energy between SOC_min and
//! the initial SOC (valued at `ϱ_0`, the initial charge factor). The PMA
//! updates ϱ once per step from the measured currents (`pma/accounts.rs`:
//! U_OC from its cell map at the measured SOC, U_BAT and I_BAT measured),
//! with η_ICE·η_MG of the previous step's engine charging from its own
//! maps; `pma-core/tests/charge_factor.rs` checks that update against
//! eqs. 28–31 through [`crate::Pma::step`].

/// State of the charge-factor estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChargeFactor {
    /// E*_BAT, J (energy stored inside the SOC window).
    pub stored_j: f32,
    /// E*_ChrgFuel, J (fuel energy attributed to the stored energy).
    pub fuel_j: f32,
    /// Lower bound η_chrg^min.
    pub rho_min: f32,
    /// Present ϱ (bounded).
    pub rho: f32,
}

impl ChargeFactor {
    /// Starts with `stored_j` in the window, valued at `rho0`.
    pub fn new(stored_j: f32, rho0: f32, rho_min: f32) -> Self {
        let rho0 = clamp(rho0, rho_min, 1.0);
        let s = if stored_j > 0.0 { stored_j } else { 0.0 };
        ChargeFactor {
            stored_j: s,
            fuel_j: s / rho0,
            rho_min,
            rho: rho0,
        }
    }

    /// Unbounded ratio E*_BAT/E*_ChrgFuel (`∞`-safe: the present ϱ when no fuel).
    pub fn raw(&self) -> f32 {
        if self.fuel_j > 0.0 {
            self.stored_j / self.fuel_j
        } else {
            1.0
        }
    }

    /// One step of `dt_s`: `internal_charge_w = U_OC·(−I_BAT)` (W, positive
    /// when charging), `charge_fuel_w` = P_ChrgFuel (W, ≥ 0; 0 for
    /// recuperation), `in_window` = SOC inside [SOC_min, SOC_max]. Returns ϱ.
    pub fn update(
        &mut self,
        internal_charge_w: f32,
        charge_fuel_w: f32,
        in_window: bool,
        dt_s: f32,
    ) -> f32 {
        if !(internal_charge_w.is_finite() && charge_fuel_w.is_finite() && dt_s.is_finite()) {
            return self.rho;
        }
        if internal_charge_w > 0.0 {
            if in_window {
                self.stored_j += internal_charge_w * dt_s;
                if charge_fuel_w > 0.0 {
                    self.fuel_j += charge_fuel_w * dt_s;
                }
                self.rho = clamp(self.raw(), self.rho_min, 1.0);
            }
        } else if internal_charge_w < 0.0 {
            // Discharge: remove energy at its average cost, ϱ held.
            let d = -internal_charge_w * dt_s;
            let r = self.raw();
            let d = if d < self.stored_j { d } else { self.stored_j };
            self.stored_j -= d;
            if self.fuel_j > 0.0 && r > 0.0 {
                self.fuel_j -= d / r;
                if self.fuel_j < 0.0 || self.stored_j <= 0.0 {
                    self.fuel_j = 0.0;
                    self.stored_j = 0.0;
                }
            }
        }
        self.rho
    }
}

/// P_ChrgFuel of eq. (31): `U_BAT·I_chg / (η_ICE·η_MG)`, W; 0 when the path
/// efficiency is not positive.
pub fn charge_fuel_power_w(terminal_charge_w: f32, eta_ice: f32, eta_mg: f32) -> f32 {
    let e = eta_ice * eta_mg;
    if e > 0.0 && terminal_charge_w > 0.0 {
        terminal_charge_w / e
    } else {
        0.0
    }
}

fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    if x > hi {
        hi
    } else if x > lo {
        x
    } else {
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charge_discharge_sequence_by_hand() {
        // start: 10 MJ stored, free (ϱ0 = 1) → fuel account 10 MJ
        let mut c = ChargeFactor::new(10e6, 1.0, 0.25);
        // recuperate 1 MJ (100 kW for 10 s): 11/10 → bounded to 1
        assert_eq!(c.update(100e3, 0.0, true, 10.0), 1.0);
        assert!((c.raw() - 1.1).abs() < 1e-6);
        // engine charges 2 MJ at path efficiency 0.4: fuel 5 MJ → 13/15
        let f = charge_fuel_power_w(200e3, 0.5, 0.8);
        assert!((f - 500e3).abs() < 1e-3);
        let r = c.update(200e3, f, true, 10.0);
        assert!((r - 13.0 / 15.0).abs() < 1e-5, "{r}");
        // discharge 6.5 MJ: ϱ held, accounts 6.5 / 7.5
        let r = c.update(-650e3, 0.0, true, 10.0);
        assert!((r - 13.0 / 15.0).abs() < 1e-5);
        assert!((c.stored_j - 6.5e6).abs() < 5.0 && (c.fuel_j - 7.5e6).abs() < 5.0);
        // engine charges 1 MJ at 0.25: fuel 4 MJ → 7.5/11.5
        let r = c.update(100e3, 400e3, true, 10.0);
        assert!((r - 7.5 / 11.5).abs() < 1e-5, "{r}");
        // outside the SOC window: ignored
        assert_eq!(c.update(100e3, 1e6, false, 10.0), r);
        // a very expensive charge hits the lower bound
        let r = c.update(10e3, 1e9, true, 10.0);
        assert_eq!(r, 0.25);
        // non-finite input changes nothing
        assert_eq!(c.update(f32::NAN, 0.0, true, 0.01), 0.25);
    }

    #[test]
    fn falls_while_charge_mode_draws_fuel() {
        // 20 MJ stored at ϱ0 = 0.8: fuel account 25 MJ. Charge Mode for 60 s
        // at U_OC·I_chg = 100 kW, U_BAT·I_chg = 102 kW (charging raises the
        // terminal voltage: U_BAT = U_OC + R_i·I_chg), η_ICE·η_MG = 0.40·0.93 =
        // 0.372: P_ChrgFuel (31) = 102 kW / 0.372 = 274.19 kW.
        // Each second: E* += 100 kJ, fuel += 274.19 kJ. After 60 s:
        // E* = 26 MJ, fuel = 25 + 16.4516 = 41.4516 MJ, ϱ = 0.62724.
        let mut c = ChargeFactor::new(20e6, 0.8, 0.25);
        let f = charge_fuel_power_w(102e3, 0.40, 0.93);
        assert!((f - 274_193.5).abs() < 1.0, "{f}");
        let mut last = c.rho;
        for _ in 0..60 {
            let r = c.update(100e3, f, true, 1.0);
            assert!(r < last, "ϱ {r} did not fall below {last}");
            last = r;
        }
        assert!((c.stored_j - 26e6).abs() < 10.0, "{}", c.stored_j);
        assert!((c.fuel_j - 41.4516e6).abs() < 200.0, "{}", c.fuel_j);
        assert!((c.rho - 0.62724).abs() < 2e-5, "{}", c.rho);
        // unbounded and bounded agree here (inside [0.25, 1])
        assert_eq!(c.rho, c.raw());
    }

    #[test]
    fn rises_with_recuperation() {
        // 20 MJ at ϱ0 = 0.5: fuel account 40 MJ. Recuperation for 20 s at
        // U_OC·I_chg = 250 kW without fuel: E* = 25 MJ, ϱ = 25/40 = 0.625,
        // rising every second (0.50625 after the first).
        let mut c = ChargeFactor::new(20e6, 0.5, 0.25);
        let r1 = c.update(250e3, 0.0, true, 1.0);
        assert!((r1 - 20.25 / 40.0).abs() < 1e-6, "{r1}");
        let mut last = r1;
        for _ in 1..20 {
            let r = c.update(250e3, 0.0, true, 1.0);
            assert!(r > last);
            last = r;
        }
        assert!((c.rho - 0.625).abs() < 1e-6, "{}", c.rho);
        assert_eq!(c.fuel_j, 40e6);
        // recuperating on: at E* = 40 MJ the ratio reaches 1 and is bounded
        // there (the unbounded ratio goes on: 45/40 after 20 s more)
        for _ in 0..80 {
            c.update(250e3, 0.0, true, 1.0);
        }
        assert_eq!(c.rho, 1.0);
        assert!((c.raw() - 45.0 / 40.0).abs() < 1e-6, "{}", c.raw());
    }

    #[test]
    fn held_while_discharging() {
        // 26 MJ / 41.45 MJ (ϱ = 0.62726) from a Charge Mode; 300 s of
        // discharge at 120 kW = 36 MJ: ϱ bit-identical every second, the
        // account drains at the average cost: E* = 26 − 36 → emptied after
        // 216.7 s (both to 0), ϱ still the same number.
        let mut c = ChargeFactor::new(26e6, 26.0 / 41.45, 0.25);
        let rho = c.rho;
        for k in 0..300 {
            assert_eq!(c.update(-120e3, 0.0, true, 1.0), rho, "second {k}");
        }
        assert_eq!((c.stored_j, c.fuel_j), (0.0, 0.0));
        // a discharge after 100 s: E* = 14 MJ, fuel = 14/0.62726 = 22.319 MJ
        let mut c = ChargeFactor::new(26e6, 26.0 / 41.45, 0.25);
        for _ in 0..100 {
            c.update(-120e3, 0.0, true, 1.0);
        }
        assert!((c.stored_j - 14e6).abs() < 10.0);
        assert!((c.fuel_j - 14e6 * 41.45 / 26.0).abs() < 1e3, "{}", c.fuel_j);
        // the fuel attributed to the discharge is no longer in the account:
        // an equal recuperation now raises ϱ more than before the discharge
        // (see the module doc), 14.5/22.319 vs 26.5/41.45
        let r = c.update(500e3, 0.0, true, 1.0);
        assert!((r - 14.5 / (14.0 * 41.45 / 26.0)).abs() < 1e-4, "{r}");
        assert!(r > 26.5 / 41.45);
    }

    #[test]
    fn held_reading_against_the_literal_law() {
        // The sequence of the module doc: 10 MJ at ϱ0 = 1; the engine
        // charges 2 MJ at path efficiency 0.4 (5 MJ fuel): 12/15 = 0.8;
        // 2 MJ discharged (ϱ held at 0.8, account 10 / 12.5); 2 MJ
        // recuperated: 12/12.5 = 0.96. With (29) running during the
        // discharge it would be 12/15 = 0.8, with both integrals frozen
        // 14/15 = 0.933: this figure separates the three readings.
        let mut c = ChargeFactor::new(10e6, 1.0, 0.25);
        let r = c.update(200e3, charge_fuel_power_w(200e3, 0.5, 0.8), true, 10.0);
        assert!((r - 0.8).abs() < 1e-6, "{r}");
        assert_eq!(c.update(-200e3, 0.0, true, 10.0), r);
        assert!((c.stored_j - 10e6).abs() < 2.0 && (c.fuel_j - 12.5e6).abs() < 2.0);
        let r = c.update(200e3, 0.0, true, 10.0);
        assert!((r - 0.96).abs() < 1e-6, "{r}");
        assert!((r - 0.8).abs() > 0.1 && (r - 14.0 / 15.0).abs() > 0.02);
    }

    #[test]
    fn emptying_the_account_keeps_it_finite() {
        let mut c = ChargeFactor::new(1e6, 0.5, 0.25);
        c.update(-1e6, 0.0, true, 10.0);
        assert_eq!((c.stored_j, c.fuel_j), (0.0, 0.0));
        assert_eq!(c.rho, 0.5);
        // the next charge from recuperation starts a free account
        assert_eq!(c.update(1e3, 0.0, true, 1.0), 1.0);
    }
}
