//! The core's closed loop against the real plant: `pma_core::Pma` (host
//! build) driving the `pma-plant` train through the host glue
//! (`sim`, `mapping`, `strategies::pma`) on the one-way journey, with every
//! step checked from the plant's own measurements, not from the
//! controller's predictions:
//! * the SOC of every battery stays inside the controller's
//!   [SOC_min, SOC_max] (the plant's SOC, every step);
//! * no command breaks a limit the plant reported (the loop's
//!   `check_command`, and the demands inside the controller's own inputs);
//! * the DC link balances at every step: `U_BAT·I_BAT = Σ Pe_MG + Pe_AUX`
//!   with the MG electric power and the served auxiliaries the plant
//!   measured, within [`DC_TOL_W`];
//! * the SOC integrated from the measured current, `SOC_0 − Σ I·Ts / C_BAT`,
//!   equals the plant's SOC at every step within [`SOC_TOL`];
//! * the charge factor follows its law on every step (`common::RhoLaw`:
//!   held while discharging, rising with free charge), and the inputs the
//!   controller was given match the plant's measurements (speed, SOC,
//!   current to f32 rounding).

mod common;

use common::RhoLaw;
use pma_core::signals::FaultFlags;
use pma_host_sim::controller::Hooked;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies::{self, pma::PmaStrategy};
use pma_host_sim::strategy::StartStop;
use pma_plant::{Train, TrainMeasurements};
use std::cell::RefCell;

/// DC-link balance per step, W (round-off of the exact solution of eq. 12).
const DC_TOL_W: f64 = 1.0;
/// SOC integrated from the measured current against the plant's, fraction.
const SOC_TOL: f64 = 1e-9;

#[derive(Default)]
struct PlantChecks {
    meas: TrainMeasurements,
    soc_int: Vec<f64>,
    worst_dc_w: f64,
    worst_soc: f64,
    soc_range: (f64, f64),
    steps: u64,
}

impl PlantChecks {
    fn observe(&mut self, t: &Train, dt: f64) {
        t.measurements_into(&mut self.meas);
        let m = &self.meas;
        if self.soc_int.is_empty() {
            self.soc_int = m.batteries.iter().map(|b| b.soc).collect();
            self.soc_range = (f64::INFINITY, f64::NEG_INFINITY);
        } else {
            self.steps += 1;
            let cfg = t.config();
            for (b, bm) in m.batteries.iter().enumerate() {
                self.soc_int[b] -= bm.current_a * dt / cfg.batteries[b].capacity_as();
                self.worst_soc = self.worst_soc.max((self.soc_int[b] - bm.soc).abs());
                let pe: f64 = m
                    .units
                    .iter()
                    .zip(cfg.units.iter())
                    .filter(|(_, c)| c.battery == Some(b))
                    .map(|(u, _)| u.mg_electric_power_w)
                    .sum();
                let dc = bm.voltage_v * bm.current_a - pe - bm.aux_power_w;
                self.worst_dc_w = self.worst_dc_w.max(dc.abs());
            }
        }
        for bm in &m.batteries {
            self.soc_range = (self.soc_range.0.min(bm.soc), self.soc_range.1.max(bm.soc));
        }
    }
}

fn run(vehicle: &str, start_stop: StartStop) {
    let spec = ScenarioSpec {
        track: "staudenbahn-oneway".into(),
        vehicle: vehicle.into(),
        ..ScenarioSpec::default()
    };
    let sc = match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => panic!("{vehicle}: {e:#}"),
    };
    let params = match strategies::pma_params(&sc.calibration.params, start_stop) {
        Ok(v) => v,
        Err(e) => panic!("{e:#}"),
    };
    let nb = if params.topology.shared_battery() {
        1
    } else {
        params.units
    };
    let (soc_min, soc_max) = (params.soc_min, params.soc_max);
    let law = RefCell::new(RhoLaw::new(nb, (soc_min, soc_max)));
    let inputs_off = RefCell::new((0u64, 0u64));
    let last_plant = RefCell::new(TrainMeasurements::default());
    let hook = |x: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| {
        law.borrow_mut().observe(x, o);
        // the controller's inputs are the plant's measurements of this period
        let m = last_plant.borrow();
        let mut off = inputs_off.borrow_mut();
        off.1 += 1;
        let speed_ok =
            (f64::from(x.vehicle_speed_mps) - m.speed_mps).abs() <= 1e-5 * m.speed_mps + 1e-6;
        let bat_ok = m.batteries.iter().take(nb).enumerate().all(|(j, b)| {
            let xb = &x.batteries[j];
            (f64::from(xb.soc) - b.soc).abs() <= 1e-6
                && (f64::from(xb.current_a) - b.current_a).abs() <= 1e-5 * b.current_a.abs() + 1e-4
        });
        let limits_ok = (0..params.units).all(|k| {
            let (u, c) = (&x.units[k], &o.units[k]);
            let tol = |l: f32| 1.0 + 1e-4 * l.abs();
            c.mg_power_w <= u.mg_max_motor_power_w + tol(u.mg_max_motor_power_w)
                && c.mg_power_w >= -u.mg_max_generator_power_w - tol(u.mg_max_generator_power_w)
                && c.engine_power_w >= 0.0
        });
        if !(speed_ok && bat_ok && limits_ok) || o.faults.contains(FaultFlags::SAFE_MODE) {
            off.0 += 1;
        }
    };
    let controller = Hooked {
        inner: pma_core::Pma::<64>::new(params),
        hook,
    };
    let mut st = PmaStrategy::new(controller, &params);
    let dt = sc.dt_s;
    let mut plant = PlantChecks::default();
    let out = sim::run_with_plant_hook(&sc, &mut st, None, |t| {
        plant.observe(t, dt);
        *last_plant.borrow_mut() = plant.meas.clone();
    });
    let s = match out {
        Ok(o) => o.summary,
        Err(e) => panic!("{vehicle}: {e:#}"),
    };
    let law = law.into_inner();
    let (off, seen) = inputs_off.into_inner();
    eprintln!(
        "{vehicle} {start_stop:?}: {} steps, SOC {:.4}..{:.4} (window {soc_min}..{soc_max}), \
         DC link worst {:.2e} W, SOC integration worst {:.2e}, violations {}/{}, \
         ϱ {:.4}..{:.4}: held {} steps, rose {} (free charge; {} at the bound), fell {} of {} engine-charging steps",
        s.steps,
        plant.soc_range.0,
        plant.soc_range.1,
        plant.worst_dc_w,
        plant.worst_soc,
        s.constraint_violations,
        s.speed_limit_violations,
        law.range.0,
        law.range.1,
        law.held,
        law.risen,
        law.free_at_bound,
        law.fell,
        law.engine_charging
    );
    assert_eq!(plant.steps, s.steps);
    assert_eq!(seen, s.steps);
    assert!(
        plant.soc_range.0 >= f64::from(soc_min) && plant.soc_range.1 <= f64::from(soc_max),
        "{vehicle}: plant SOC {:.5}..{:.5} outside [{soc_min}, {soc_max}]",
        plant.soc_range.0,
        plant.soc_range.1
    );
    assert_eq!(s.constraint_violations, 0, "{vehicle}");
    assert_eq!(
        off, 0,
        "{vehicle}: {off} steps with inputs off the plant, a limit broken or Safe mode"
    );
    assert!(
        plant.worst_dc_w <= DC_TOL_W,
        "{vehicle}: DC link open by {} W",
        plant.worst_dc_w
    );
    assert!(
        plant.worst_soc <= SOC_TOL,
        "{vehicle}: SOC integration off by {}",
        plant.worst_soc
    );
    assert_eq!(
        law.violation_count, 0,
        "{vehicle}: ϱ law: {:?}",
        law.violations
    );
    // the law was exercised in all three regimes
    assert!(
        law.held > 1000 && law.risen + law.free_at_bound > 1000,
        "{vehicle}"
    );
}

#[test]
fn pma_drives_the_real_plant_within_its_invariants() {
    run("vt642-hybrid", StartStop::Off);
}

#[test]
fn pma_with_start_stop_on_a_shared_battery_drives_the_real_plant() {
    run("vt642-shared-battery", StartStop::Halt);
}
