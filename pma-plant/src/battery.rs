//! Lithium-ion battery as an equivalent circuit (§3.1.5, eqs. 12–16).
//!
//! * Eq. (12): `U_BAT = U_OC − R_i I_BAT`, with `I_BAT` **positive when
//!   discharging** (pma-core `signals`; the publication's eq. 16 counts charge
//!   positive) and separate `R_i(SOC)` tables for discharge and charge.
//! * Eqs. (13, 14): `U_OC = n_ser U_cell(SOC)`, `C_BAT = n_par C_cell`; the
//!   pack resistance is `n_ser R_cell / n_par`.
//! * Eq. (15) writes `I = (Pe_MG + Pe_AUX)/U_OC`; the terminal power is
//!   `U_BAT I`, so we solve eq. (12) exactly for the DC-link power `P`:
//!   `I = (U_OC − √(U_OC² − 4 R_i P)) / (2 R_i)` (physics wins; the difference
//!   is the internal loss `R_i I²`).
//! * Eq. (16): `SOC = SOC_0 − ∫ I dτ / C_BAT` (discharge positive).
//!
//! Current limits: ±300 A per pack (Table 1), tightened so that the terminal
//! voltage stays within `n_ser × [min_cell_voltage_v, max_cell_voltage_v]`
//! (3.0–4.2 V per cell) and to zero at SOC 0 (discharge) and SOC 1 (charge).
//!
//! Default cell data (DESIGN §5): OCV of the PyBaMM ECM example cell; R_i of the
//! measured 6 Ah ADVISOR ESS_LI7 cell at 25 °C; 182 cells in series (≈ 670 V
//! nominal at 3.68 V), 15 in parallel (6 Ah × 15 = 90 Ah).

use crate::check::positive_finite;
use crate::table::{SegmentHint, Table1};
use serde::{Deserialize, Serialize};

/// Range a cell resistance table value must lie in, Ω (checked by
/// [`BatteryConfig::check`]).
pub const CELL_RESISTANCE_RANGE_OHM: (f64, f64) = (1e-6, 10.0);

/// Battery pack parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryConfig {
    /// Cells in series n_ser.
    pub cells_in_series: u32,
    /// Cells (strings) in parallel n_par.
    pub cells_in_parallel: u32,
    /// Capacity of one cell C_cell, A·h.
    pub cell_capacity_ah: f64,
    /// Open-circuit voltage of one cell over SOC: x fraction, y V.
    pub cell_ocv: Table1,
    /// Discharge resistance of one cell over SOC: x fraction, y Ω.
    pub cell_resistance_discharge: Table1,
    /// Charge resistance of one cell over SOC: x fraction, y Ω.
    pub cell_resistance_charge: Table1,
    /// Largest discharge current of the pack, A (Table 1: 300).
    pub max_discharge_current_a: f64,
    /// Largest charge current magnitude of the pack, A (Table 1: 300).
    pub max_charge_current_a: f64,
    /// Lowest cell terminal voltage, V.
    pub min_cell_voltage_v: f64,
    /// Highest cell terminal voltage, V.
    pub max_cell_voltage_v: f64,
}

impl BatteryConfig {
    /// The 670 V / 90 Ah / ±300 A pack of one power unit (module doc).
    pub fn vt642_pack() -> Self {
        let soc = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
        let ocv = [
            3.200, 3.494, 3.575, 3.625, 3.655, 3.697, 3.768, 3.854, 3.937, 4.046, 4.187,
        ];
        let rs = [0.0, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0];
        let rd = [72.0, 15.2, 8.4, 4.9, 5.1, 5.5, 5.7].map(|r| r * 1e-3);
        let rc = [12.4, 6.8, 5.4, 4.4, 4.6, 5.8, 5.8].map(|r| r * 1e-3);
        Self {
            cells_in_series: 182,
            cells_in_parallel: 15,
            cell_capacity_ah: 6.0,
            cell_ocv: Table1::new(&soc, &ocv),
            cell_resistance_discharge: Table1::new(&rs, &rd),
            cell_resistance_charge: Table1::new(&rs, &rc),
            max_discharge_current_a: 300.0,
            max_charge_current_a: 300.0,
            min_cell_voltage_v: 3.0,
            max_cell_voltage_v: 4.2,
        }
    }

    /// Two packs in parallel (the shared battery of Fig. 3): n_par doubled,
    /// current limits doubled.
    pub fn doubled(&self) -> Self {
        let mut b = self.clone();
        b.cells_in_parallel *= 2;
        b.max_charge_current_a *= 2.0;
        b.max_discharge_current_a *= 2.0;
        b
    }

    /// Pack capacity C_BAT, A·s (eq. 14).
    #[inline]
    pub fn capacity_as(&self) -> f64 {
        self.cell_capacity_ah * 3600.0 * self.cells_in_parallel as f64
    }

    /// Pack open-circuit voltage at a SOC, V (eq. 13).
    #[inline]
    pub fn ocv_v(&self, soc: f64) -> f64 {
        self.cells_in_series as f64 * self.cell_ocv.eval(soc)
    }

    /// Pack resistance at a SOC for discharge (`discharge = true`) or charge, Ω.
    #[inline]
    pub fn resistance_ohm(&self, soc: f64, discharge: bool) -> f64 {
        let r = if discharge {
            self.cell_resistance_discharge.eval(soc)
        } else {
            self.cell_resistance_charge.eval(soc)
        };
        r * self.cells_in_series as f64 / self.cells_in_parallel as f64
    }

    /// Energy stored between SOC 0 and 1, `E_BAT^100`, J (∫ U_OC dQ, trapezoid
    /// on the OCV table points).
    pub fn energy_capacity_j(&self) -> f64 {
        let n = 1000;
        let c = self.capacity_as();
        (0..n)
            .map(|k| {
                let s0 = k as f64 / n as f64;
                let s1 = (k + 1) as f64 / n as f64;
                0.5 * (self.ocv_v(s0) + self.ocv_v(s1)) * c / n as f64
            })
            .sum()
    }

    /// Checks the fields.
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.cells_in_series == 0 {
            return Err(("cells_in_series".into(), "must be >= 1".into()));
        }
        if self.cells_in_parallel == 0 {
            return Err(("cells_in_parallel".into(), "must be >= 1".into()));
        }
        positive_finite(&[
            ("cell_capacity_ah", self.cell_capacity_ah),
            ("max_discharge_current_a", self.max_discharge_current_a),
            ("max_charge_current_a", self.max_charge_current_a),
            ("min_cell_voltage_v", self.min_cell_voltage_v),
            ("max_cell_voltage_v", self.max_cell_voltage_v),
        ])?;
        if self.min_cell_voltage_v >= self.max_cell_voltage_v {
            return Err((
                "min_cell_voltage_v".into(),
                "must be below max_cell_voltage_v".into(),
            ));
        }
        for (k, t, lo, hi) in [
            ("cell_ocv", &self.cell_ocv, 0.5, 10.0),
            (
                "cell_resistance_discharge",
                &self.cell_resistance_discharge,
                CELL_RESISTANCE_RANGE_OHM.0,
                CELL_RESISTANCE_RANGE_OHM.1,
            ),
            (
                "cell_resistance_charge",
                &self.cell_resistance_charge,
                CELL_RESISTANCE_RANGE_OHM.0,
                CELL_RESISTANCE_RANGE_OHM.1,
            ),
        ] {
            t.check(lo, hi).map_err(|e| (k.to_string(), e))?;
            if t.x[0] > 0.0 || *t.x.last().unwrap_or(&0.0) < 1.0 {
                return Err((k.into(), "SOC axis must cover 0..=1".into()));
            }
        }
        for k in 1..self.cell_ocv.y.len() {
            if self.cell_ocv.y[k] <= self.cell_ocv.y[k - 1] {
                return Err(("cell_ocv".into(), "OCV must increase with SOC".into()));
            }
        }
        Ok(())
    }
}

/// State of one battery.
#[derive(Clone, Debug)]
pub struct Battery {
    /// Parameters.
    pub cfg: BatteryConfig,
    /// State of charge, fraction 0..=1.
    pub soc: f64,
    /// Present terminal current, A (+ discharge).
    pub current_a: f64,
    /// Present terminal voltage, V.
    pub voltage_v: f64,
    /// Battery management reports a failure (the contactor is open).
    pub fault: bool,
    /// `(U_OC, R_dis, R_chg)` at the present SOC (kept current by
    /// [`Battery::set_soc`]).
    circuit: (f64, f64, f64),
    /// The current limits of the voltage window and the rated currents at
    /// the present SOC `(discharge A, charge A)`, before the SOC ends and a
    /// fault (kept current by [`Battery::set_soc`]).
    current_caps: (f64, f64),
    /// Where the SOC lay last on the OCV and the two resistance axes.
    hints: [SegmentHint; 3],
}

/// Present current and DC-power limits of a battery.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryLimits {
    /// Largest discharge current, A, `>= 0`.
    pub max_discharge_current_a: f64,
    /// Largest charge current magnitude, A, `>= 0`.
    pub max_charge_current_a: f64,
    /// Largest DC power delivered, W, `>= 0`.
    pub max_power_w: f64,
    /// Largest DC power absorbed, W, `<= 0`.
    pub min_power_w: f64,
}

impl Battery {
    /// A battery at `soc0`.
    pub fn new(cfg: &BatteryConfig, soc0: f64) -> Self {
        let v = cfg.ocv_v(soc0);
        let mut b = Self {
            cfg: cfg.clone(),
            soc: soc0,
            current_a: 0.0,
            voltage_v: v,
            fault: false,
            circuit: (0.0, 0.0, 0.0),
            current_caps: (0.0, 0.0),
            hints: [SegmentHint::default(); 3],
        };
        b.set_soc(soc0);
        b
    }

    /// Sets the SOC (fraction, clamped to 0..=1) and updates the circuit values.
    #[inline]
    pub fn set_soc(&mut self, soc: f64) {
        self.soc = soc.clamp(0.0, 1.0);
        // the tables of `ocv_v` and `resistance_ohm`, each searched from the
        // segment of the last SOC (the same values)
        let c = &self.cfg;
        let [ho, hd, hc] = &mut self.hints;
        let series = c.cells_in_series as f64;
        let parallel = c.cells_in_parallel as f64;
        self.circuit = (
            series * c.cell_ocv.eval_near(self.soc, ho),
            c.cell_resistance_discharge.eval_near(self.soc, hd) * series / parallel,
            c.cell_resistance_charge.eval_near(self.soc, hc) * series / parallel,
        );
        let (u, rd, rc) = self.circuit;
        self.current_caps = Self::current_caps(c, u, rd, rc);
    }

    /// The current limits of the voltage window and the rated currents for
    /// an open-circuit voltage and the two resistances `(discharge A,
    /// charge A)`, each `>= 0`.
    #[inline]
    fn current_caps(c: &BatteryConfig, u: f64, rd: f64, rc: f64) -> (f64, f64) {
        let n = c.cells_in_series as f64;
        (
            c.max_discharge_current_a
                .min(((u - n * c.min_cell_voltage_v) / rd).max(0.0)),
            c.max_charge_current_a
                .min(((n * c.max_cell_voltage_v - u) / rc).max(0.0)),
        )
    }

    /// The same SOC and fault bit for bit (what the next sub-step of the
    /// DC link reads of a battery besides its configuration).
    #[inline]
    pub(crate) fn same_state(&self, other: &Battery) -> bool {
        self.soc.to_bits() == other.soc.to_bits() && self.fault == other.fault
    }

    /// Takes `other`'s state (SOC, current, voltage, the values looked up
    /// at the SOC) but not its configuration or fault: for a battery
    /// configured as `other` that carried the same load from the same state.
    #[inline]
    pub(crate) fn copy_state_from(&mut self, other: &Battery) {
        self.soc = other.soc;
        self.current_a = other.current_a;
        self.voltage_v = other.voltage_v;
        self.circuit = other.circuit;
        self.current_caps = other.current_caps;
        self.hints = other.hints;
    }

    /// Present limits (module doc): ±rated current, tightened by the voltage
    /// window and the SOC ends; zero when failed.
    #[inline]
    pub fn limits(&self) -> BatteryLimits {
        let (u, rd, rc) = self.circuit();
        self.limits_from_caps(u, rd, rc, self.current_caps)
    }

    /// Open-circuit voltage, discharge and charge resistance at the present
    /// SOC `(U_OC V, R_dis Ω, R_chg Ω)` (looked up when the SOC is set).
    #[inline]
    pub fn circuit(&self) -> (f64, f64, f64) {
        self.circuit
    }

    /// [`Battery::limits`] from a precomputed [`Battery::circuit`].
    #[inline]
    pub fn limits_with(&self, u: f64, rd: f64, rc: f64) -> BatteryLimits {
        self.limits_from_caps(u, rd, rc, Self::current_caps(&self.cfg, u, rd, rc))
    }

    /// The limits from the circuit and its current caps (the SOC ends and a
    /// fault applied here).
    #[inline]
    fn limits_from_caps(&self, u: f64, rd: f64, rc: f64, caps: (f64, f64)) -> BatteryLimits {
        if self.fault {
            return BatteryLimits::default();
        }
        let (mut imax, mut imin) = caps;
        if self.soc <= 0.0 {
            imax = 0.0;
        }
        if self.soc >= 1.0 {
            imin = 0.0;
        }
        BatteryLimits {
            max_discharge_current_a: imax,
            max_charge_current_a: imin,
            max_power_w: (u - rd * imax) * imax,
            min_power_w: -(u + rc * imin) * imin,
        }
    }

    /// Terminal current for a DC-link power `p_w` (+ discharge) at the present
    /// SOC, A: eq. (12) solved exactly. `p_w` must lie within the limits.
    #[inline]
    pub fn current_for_power_a(&self, p_w: f64) -> f64 {
        let (u, rd, rc) = self.circuit();
        Self::current_with(u, if p_w > 0.0 { rd } else { rc }, p_w)
    }

    /// Current for a DC power with a given open-circuit voltage and resistance, A.
    #[inline]
    pub fn current_with(u: f64, r: f64, p_w: f64) -> f64 {
        if p_w == 0.0 {
            return 0.0;
        }
        let disc = (u * u - 4.0 * r * p_w).max(0.0);
        // numerically stable form of (u − √disc)/(2r)
        2.0 * p_w / (u + disc.sqrt())
    }

    /// Terminal voltage at a current, V (eq. 12).
    #[inline]
    pub fn terminal_voltage_v(&self, current_a: f64) -> f64 {
        let u = self.cfg.ocv_v(self.soc);
        u - self.cfg.resistance_ohm(self.soc, current_a > 0.0) * current_a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_voltage_at_300_a_and_55_percent_by_hand() {
        let b = Battery::new(&BatteryConfig::vt642_pack(), 0.55);
        // OCV: 182·(3.697 + 3.768)/2 = 182·3.7325 = 679.315 V
        let u = 182.0 * 3.7325;
        assert!((b.cfg.ocv_v(0.55) - u).abs() < 1e-9);
        // discharge R_cell between 40 % (4.9 mΩ) and 60 % (5.1 mΩ): 5.05 mΩ;
        // pack 182·5.05e-3/15 = 61.273 mΩ ⇒ U = 679.315 − 300·0.061273 = 660.93 V
        let rd = 182.0 * 5.05e-3 / 15.0;
        assert!((b.terminal_voltage_v(300.0) - (u - 300.0 * rd)).abs() < 1e-9);
        assert!((b.terminal_voltage_v(300.0) - 660.93).abs() < 0.01);
        // charge R_cell 4.55 mΩ ⇒ 55.207 mΩ ⇒ U = 679.315 + 300·0.055207 = 695.88 V
        let rc = 182.0 * 4.55e-3 / 15.0;
        assert!((b.terminal_voltage_v(-300.0) - (u + 300.0 * rc)).abs() < 1e-9);
        assert!((b.terminal_voltage_v(-300.0) - 695.88).abs() < 0.01);
        // limits are the rated ±300 A at mid SOC
        let l = b.limits();
        assert_eq!(l.max_discharge_current_a, 300.0);
        assert_eq!(l.max_charge_current_a, 300.0);
        // power ↔ current round trip: P = U_BAT·I
        let i = b.current_for_power_a(l.max_power_w);
        assert!((i - 300.0).abs() < 1e-9);
        let i = b.current_for_power_a(l.min_power_w);
        assert!((i + 300.0).abs() < 1e-9);
    }

    #[test]
    fn limits_close_at_the_soc_ends() {
        let c = BatteryConfig::vt642_pack();
        let empty = Battery::new(&c, 0.0).limits();
        assert_eq!(empty.max_discharge_current_a, 0.0);
        let full = Battery::new(&c, 1.0).limits();
        assert_eq!(full.max_charge_current_a, 0.0);
        // capacity: 90 Ah, E100 ≈ 90 Ah × 182 × ~3.70 V ≈ 60 kWh
        let e_kwh = c.energy_capacity_j() / 3.6e6;
        assert!((58.0..63.0).contains(&e_kwh), "{e_kwh}");
    }
}
