//! Energy-cost-equivalent charge factor ϱ (§4.3.3, eqs. 28–31).
//!
//! ϱ is the ratio of the energy stored in the battery to the fuel energy
//! spent to store it (28): `ϱ = E*_BAT / E*_ChrgFuel`, bounded to
//! `[η_chrg^min, 1]`. While charging (SOC̊ > 0) both integrals grow: the
//! stored energy by `U_OC·I_chg` (29; `I_chg = −I_BAT` with our
//! discharge-positive current), the fuel energy by
//! `P_ChrgFuel = U_BAT·I_chg / (η_ICE·η_MG)` (30, 31) when the engine
//! charges, by nothing when the charge is recuperated or external.
//!
//! While discharging ϱ is held (§4.3.3). We hold it by treating the battery
//! as an account at its average cost: a discharge of `ΔE` removes `ΔE` from
//! E*_BAT and `ΔE/ϱ_raw` from E*_ChrgFuel, so the ratio is unchanged and the
//! account stays bounded over a long journey (with E*_ChrgFuel only growing,
//! ϱ would drift to its lower bound after a few cycles, which is not the
//! behaviour of Fig. 10b). The starred energies count only charge stored
//! inside `[SOC_min, SOC_max]`: increments outside the window are ignored,
//! and E*_BAT starts at the energy between SOC_min and the initial SOC
//! (valued at `ϱ_0`, the initial charge factor).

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
    fn emptying_the_account_keeps_it_finite() {
        let mut c = ChargeFactor::new(1e6, 0.5, 0.25);
        c.update(-1e6, 0.0, true, 10.0);
        assert_eq!((c.stored_j, c.fuel_j), (0.0, 0.0));
        assert_eq!(c.rho, 0.5);
        // the next charge from recuperation starts a free account
        assert_eq!(c.update(1e3, 0.0, true, 1.0), 1.0);
    }
}
