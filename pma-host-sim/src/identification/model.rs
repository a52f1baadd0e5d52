//! The battery model of the plant (eqs. 12–16, `pma_plant::battery`) driven by
//! a logged current, as on the publication's test bench (§3.2.1).
//!
//! * Eq. (16): the SOC starts at the log's first SOC and integrates the logged
//!   current, `SOC_k = SOC_{k−1} − ½ (I_{k−1} + I_k)(t_k − t_{k−1}) / C_BAT`
//!   (trapezoid; with the plant's own period the two currents are those of
//!   consecutive steps, so the rule differs from the plant's by half a step
//!   at the ends only).
//! * Eqs. (12–14): `U_BAT = n_ser U_cell(SOC) − (n_ser / n_par) R_cell(SOC) I`,
//!   the discharge table for `I > 0`, the charge table for `I < 0`.
//!
//! Driven by current, the SOC does not depend on the resistance tables, and
//! the voltage is linear in each table value: what the fit exploits
//! ([`super::fit`]).

use super::log::BatteryLog;
use pma_plant::battery::BatteryConfig;

/// The model's SOC over the log's rows (eq. 16, module doc), fraction.
pub fn soc_trajectory(cfg: &BatteryConfig, log: &BatteryLog) -> Vec<f64> {
    let c = cfg.capacity_as();
    let mut soc = Vec::with_capacity(log.len());
    let mut s = log.soc[0];
    soc.push(s);
    for k in 1..log.len() {
        let dt = log.time_s[k] - log.time_s[k - 1];
        s -= 0.5 * (log.current_a[k - 1] + log.current_a[k]) * dt / c;
        soc.push(s);
    }
    soc
}

/// Terminal voltage at a SOC and current (+ discharge), V (eq. 12): the same
/// circuit as `pma_plant::battery::Battery::terminal_voltage_v`.
#[inline]
pub fn terminal_voltage_v(cfg: &BatteryConfig, soc: f64, current_a: f64) -> f64 {
    cfg.ocv_v(soc) - cfg.resistance_ohm(soc, current_a > 0.0) * current_a
}

/// The model's terminal voltage over the log's rows, V, on the SOC trajectory
/// `soc` ([`soc_trajectory`]).
pub fn voltage_trajectory(cfg: &BatteryConfig, log: &BatteryLog, soc: &[f64]) -> Vec<f64> {
    soc.iter()
        .zip(&log.current_a)
        .map(|(&s, &i)| terminal_voltage_v(cfg, s, i))
        .collect()
}

/// Root-mean-square of `a − b`.
pub fn rms_difference(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use pma_plant::battery::Battery;

    fn log(time_s: Vec<f64>, current_a: Vec<f64>, soc0: f64) -> BatteryLog {
        let n = time_s.len();
        BatteryLog::from_columns("t", 0, time_s, vec![600.0; n], current_a, vec![soc0; n]).unwrap()
    }

    #[test]
    fn soc_integrates_the_current_by_hand() {
        let cfg = BatteryConfig::vt642_pack();
        // 90 A·h = 324,000 A·s; 324 A for 10 s at 1 Hz discharges 1 %.
        let t: Vec<f64> = (0..11).map(f64::from).collect();
        let s = soc_trajectory(&cfg, &log(t, vec![324.0; 11], 0.6));
        assert!((s[10] - 0.59).abs() < 1e-12, "{}", s[10]);
        assert!((s[5] - 0.595).abs() < 1e-12);
        // a current step is integrated as a trapezoid: 0 → 324 A between
        // rows 0 and 1 counts 162 A·s
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let mut i = vec![324.0; 10];
        i[0] = 0.0;
        let s = soc_trajectory(&cfg, &log(t, i, 0.6));
        assert!((s[1] - (0.6 - 162.0 / 324_000.0)).abs() < 1e-15);
        // charging raises the SOC
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let s = soc_trajectory(&cfg, &log(t, vec![-100.0; 10], 0.5));
        assert!(s[9] > 0.5);
    }

    #[test]
    fn voltage_is_the_plants_circuit() {
        let cfg = BatteryConfig::vt642_pack();
        for (soc, i) in [
            (0.55, 300.0),
            (0.55, -300.0),
            (0.05, 20.0),
            (0.93, -150.0),
            (0.4, 0.0),
        ] {
            let plant = Battery::new(&cfg, soc).terminal_voltage_v(i);
            assert_eq!(terminal_voltage_v(&cfg, soc, i), plant);
        }
        // by hand (battery.rs): 55 %, 300 A discharge → 660.93 V
        assert!((terminal_voltage_v(&cfg, 0.55, 300.0) - 660.93).abs() < 0.01);
        assert_eq!(rms_difference(&[1.0, 2.0], &[1.0, 4.0]), 2f64.sqrt());
    }
}
