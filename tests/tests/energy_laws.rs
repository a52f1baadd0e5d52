//! The energy balance of a PMA journey closed over the components' own laws,
//! not over the ledger's differences.
//!
//! The plant's engine loss, MG loss and battery loss in
//! [`pma_plant::EnergyLedger`] are booked as differences of its own flows,
//! so its balance closes whatever the maps say. Here each loss is computed
//! again, step by step, from the component's law at the operating point the
//! plant reports for the step (`engine_operating_point`,
//! `mg_operating_point`, the measured battery current and SOC):
//! * engine: fuel map × time, `H_u · ṁ(ω, M) · Ts`, minus the brake work
//!   `M · ω_mean · Ts`;
//! * MG + inverter: the loss map `P_loss(ω, |M|) · Ts`;
//! * battery: `R_i(SOC) · I² · Ts` from the pack's resistance table and the
//!   measured current; its chemical energy from the SOC the plant integrated,
//!   `C_BAT · n_ser · ∫ U_cell dSOC` between the start and now.
//!
//! The maps are read here from the vehicle data's table points with this
//! file's own interpolation (bilinear / linear, clamped), not through the
//! plant's lookup functions.
//!
//! One term is the plant's time discretisation, not a law: the plant
//! evaluates the MG's electric power at the sub-step's start speed ω0 and its
//! shaft work at the mean speed, so `Σ M·(ω0 − ω̄)·Ts` (ω̄ = (ω0 + ω1)/2) is
//! energy the ledger books as MG loss although the loss map does not have
//! it; it is a named term here (−0.077 MJ on the one-way journey, 9.5e-5 of
//! the fuel energy: without it the balance would sit at that level).
//!
//! The sources are what a test bench would read off the train: the fuel
//! burnt (the plant's fuel mass × H_u) and the battery energy of the SOC
//! change. The sinks are those three losses plus the mechanical and
//! auxiliary flows of the ledger (PTO, aux, driveline, resistance,
//! potential, kinetic, friction brakes, shaft events), which are not losses
//! of a map. The balance must close at every step of the journey (from the
//! departure to that step) within [`TOL_REL`] of the journey's fuel energy,
//! the battery alone within [`TOL_BAT_REL`] of its largest swing, and the DC
//! link (`U_BAT·I = Σ Pe_MG + Pe_AUX`, Pe_MG from the loss map) at every
//! step within [`TOL_DC_W`].
//!
//! What the balance can catch, measured on the same run: each law is also
//! evaluated perturbed (fuel map +1 %, MG loss map +10 %, pack capacity
//! +1 %, i.e. the plant integrating SOC with a capacity 1 % off its data),
//! and each perturbed balance must open by more than twice its tolerance.
//! On this journey (22.8 L, 815 MJ of fuel) the errors seen are 1.0e-2
//! (fuel map), 3.6e-3 (MG loss map) and 2.1e-4 (capacity) of the fuel
//! energy against the law balance's 3.1e-7, and 1.0e-2 of the battery's
//! 17 MJ swing for the capacity against 1.3e-5. Tried once on the plant
//! itself: reading the fuel map at the sub-step's end speed instead of its
//! start speed (the ledger's own balance still closes, its engine loss
//! 475.51 MJ instead of 475.33 MJ) opens this balance to 2.3e-4 of the fuel
//! energy, 23 × [`TOL_REL`]; integrating SOC with a capacity 1 % off is the
//! capacity variant here and fails `core_loop.rs` (SOC 3.9e-4 off the
//! integral of the measured current).

use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategies;
use pma_host_sim::strategy::{StartStop, StrategySpec};
use pma_plant::battery::BatteryConfig;
use pma_plant::table::Table2;
use pma_plant::train::CONVERTER_SUBSTEP_S;
use pma_plant::{EnergyLedger, Train, TrainMeasurements};

/// Global balance: largest |residual| over the journey / fuel energy
/// (measured 3.1e-7 on the one-way journey).
const TOL_REL: f64 = 1e-5;
/// Battery: largest |chemical − terminal − R_i I²| / largest |ΔE(SOC)|
/// (measured 1.3e-5: the plant's U_OC at the sub-step's start against the
/// exact integral over the OCV table, ½·dU_OC/dSOC·C·ΔSOC² per step).
const TOL_BAT_REL: f64 = 1e-4;
/// DC link per step, W (round-off of eq. 12 solved exactly: 1e-10 W).
const TOL_DC_W: f64 = 1e-3;

/// Bilinear interpolation on a map's nodes, clamped at its edges (the
/// vehicle data's convention), written here from the table's points so that
/// the laws do not go through the plant's own lookup.
fn bilinear(t: &Table2, u: f64, v: f64) -> f64 {
    fn cell(axis: &[f64], x: f64) -> (usize, f64) {
        let n = axis.len();
        if x <= axis[0] {
            return (0, 0.0);
        }
        if x >= axis[n - 1] {
            return (n - 2, 1.0);
        }
        let i = axis.iter().rposition(|a| *a <= x).unwrap_or(0).min(n - 2);
        (i, (x - axis[i]) / (axis[i + 1] - axis[i]))
    }
    let (i, a) = cell(&t.x, u);
    let (j, b) = cell(&t.y, v);
    let z = &t.z;
    (1.0 - a) * ((1.0 - b) * z[i][j] + b * z[i][j + 1])
        + a * ((1.0 - b) * z[i + 1][j] + b * z[i + 1][j + 1])
}

/// Linear interpolation on a table's points, clamped at its ends.
fn linear(x: &[f64], y: &[f64], v: f64) -> f64 {
    let n = x.len();
    if v <= x[0] {
        return y[0];
    }
    if v >= x[n - 1] {
        return y[n - 1];
    }
    let i = x.iter().rposition(|a| *a <= v).unwrap_or(0).min(n - 2);
    y[i] + (y[i + 1] - y[i]) * (v - x[i]) / (x[i + 1] - x[i])
}

/// Pack resistance `n_ser · R_cell(SOC) / n_par` of the data, Ω.
fn pack_resistance_ohm(b: &BatteryConfig, soc: f64, discharge: bool) -> f64 {
    let t = if discharge {
        &b.cell_resistance_discharge
    } else {
        &b.cell_resistance_charge
    };
    linear(&t.x, &t.y, soc) * f64::from(b.cells_in_series) / f64::from(b.cells_in_parallel)
}

/// Chemical energy `C_BAT · n_ser · ∫_0^soc U_cell dSOC` of a pack, J, on
/// its piecewise-linear OCV table (exact trapezoids), capacity × `cap_factor`.
fn pack_energy_j(b: &BatteryConfig, soc: f64, cap_factor: f64) -> f64 {
    let t = &b.cell_ocv;
    let mut acc = 0.0;
    for k in 0..t.x.len() - 1 {
        let (x0, x1) = (t.x[k], t.x[k + 1]);
        if soc <= x0 {
            break;
        }
        let xe = soc.min(x1);
        let ye = t.y[k] + (t.y[k + 1] - t.y[k]) * (xe - x0) / (x1 - x0);
        acc += 0.5 * (t.y[k] + ye) * (xe - x0);
    }
    acc * b.capacity_as() * cap_factor * f64::from(b.cells_in_series)
}

/// Running sums of one journey, J; index 0 the true laws, 1..=3 perturbed
/// (fuel map, MG loss map, capacity).
#[derive(Default)]
struct Laws {
    fuel_law: [f64; 4],
    brake: f64,
    mg_loss: [f64; 4],
    mg_speed_step: f64,
    r_i2: f64,
    terminal: f64,
    soc0: Vec<f64>,
    soc_prev: Vec<f64>,
    ledger: EnergyLedger,
    fuel_energy: f64,
    worst_res: [f64; 4],
    worst_bat: [f64; 4],
    max_swing: f64,
    worst_dc_w: f64,
    steps: u64,
    meas: TrainMeasurements,
}

impl Laws {
    /// After one plant step of `dt` s (the hook runs before the next one).
    fn observe(&mut self, train: &Train, dt: f64) {
        let cfg = train.config();
        train.measurements_into(&mut self.meas);
        let m = &self.meas;
        if self.soc0.is_empty() {
            self.soc0 = m.batteries.iter().map(|b| b.soc).collect();
            self.soc_prev = self.soc0.clone();
            return;
        }
        self.steps += 1;
        for (u, uc) in m.units.iter().zip(cfg.units.iter()) {
            if let (Some(e), true) = (&uc.engine, u.engine_running) {
                let (w0, torque) = u.engine_operating_point;
                let fuel =
                    bilinear(&e.fuel_map, w0, torque).max(0.0) * e.lower_heating_value_jpkg * dt;
                self.fuel_law[0] += fuel;
                self.fuel_law[1] += 1.01 * fuel;
                self.fuel_law[2] += fuel;
                self.fuel_law[3] += fuel;
                self.brake += torque * 0.5 * (w0 + u.engine_speed_radps) * dt;
            }
            if let Some(mc) = &uc.motor_generator {
                let (w0, torque) = u.mg_operating_point;
                if torque != 0.0 && w0 > 0.0 {
                    let loss = bilinear(&mc.loss_map, w0, torque.abs()) * dt;
                    for (j, f) in [1.0, 1.0, 1.1, 1.0].iter().enumerate() {
                        self.mg_loss[j] += f * loss;
                    }
                    // Pe at the start speed, shaft work at the mean speed
                    self.mg_speed_step += torque * 0.5 * (w0 - u.mg_speed_radps) * dt;
                }
            }
        }
        // DC link of each battery: U·I = Σ (P_MG + P_loss) + aux served
        for (b, bm) in m.batteries.iter().enumerate() {
            let mut pe = 0.0;
            for (u, uc) in m.units.iter().zip(cfg.units.iter()) {
                if uc.battery == Some(b) {
                    if let Some(mc) = &uc.motor_generator {
                        let (w0, torque) = u.mg_operating_point;
                        if torque != 0.0 && w0 > 0.0 {
                            pe += torque * w0 + bilinear(&mc.loss_map, w0, torque.abs());
                        }
                    }
                }
            }
            let dc = bm.voltage_v * bm.current_a - pe - bm.aux_power_w;
            self.worst_dc_w = self.worst_dc_w.max(dc.abs());
            let bc = &cfg.batteries[b];
            let i = bm.current_a;
            if i != 0.0 {
                self.r_i2 += pack_resistance_ohm(bc, self.soc_prev[b], i > 0.0) * i * i * dt;
            }
            self.terminal += bm.voltage_v * i * dt;
            self.soc_prev[b] = bm.soc;
        }
        // battery chemical energy out of the SOC change, J (+ discharged)
        let chem = |cap: f64| -> f64 {
            cfg.batteries
                .iter()
                .zip(m.batteries.iter().zip(self.soc0.iter()))
                .map(|(bc, (bm, s0))| pack_energy_j(bc, *s0, cap) - pack_energy_j(bc, bm.soc, cap))
                .sum()
        };
        let (chem0, chem_cap) = (chem(1.0), chem(1.01));
        self.max_swing = self.max_swing.max(chem0.abs());
        let l = *train.energy();
        self.fuel_energy = l.fuel_kg
            * cfg
                .units
                .iter()
                .find_map(|u| u.engine.as_ref().map(|e| e.lower_heating_value_jpkg))
                .unwrap_or(0.0);
        let others = l.pto_j
            + l.aux_generator_loss_j
            + l.aux_electric_j
            + l.driveline_loss_j
            + l.resistance_j
            + l.potential_j
            + l.kinetic_j
            + l.friction_brake_j
            + l.shaft_events_j;
        for j in 0..4 {
            let c = if j == 3 { chem_cap } else { chem0 };
            let engine_loss = self.fuel_law[j] - self.brake;
            let res = self.fuel_energy + c
                - (engine_loss + self.mg_loss[j] + self.mg_speed_step + self.r_i2 + others);
            self.worst_res[j] = self.worst_res[j].max(res.abs());
            let bat = c - self.terminal - self.r_i2;
            self.worst_bat[j] = self.worst_bat[j].max(bat.abs());
        }
        self.ledger = l;
    }
}

#[test]
fn journey_balance_closes_over_the_component_laws() {
    let spec = ScenarioSpec {
        track: "staudenbahn-oneway".into(),
        ..ScenarioSpec::default()
    };
    let sc = match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => panic!("{e:#}"),
    };
    // one sub-step per period, so the reported operating point is the step's
    assert!(sc.dt_s <= CONVERTER_SUBSTEP_S, "Ts {} s", sc.dt_s);
    let mut st = match strategies::build(&StrategySpec::Pma(StartStop::Halt), &sc, None) {
        Ok(s) => s,
        Err(e) => panic!("{e:#}"),
    };
    let dt = sc.dt_s;
    let mut laws = Laws::default();
    let out = match sim::run_with_plant_hook(&sc, &mut st, None, |t| laws.observe(t, dt)) {
        Ok(o) => o,
        Err(e) => panic!("{e:#}"),
    };
    let s = &out.summary;
    assert_eq!(laws.steps, s.steps);
    let e_fuel = laws.fuel_energy;
    let l = &laws.ledger;
    eprintln!(
        "fuel {:.1} MJ; losses from the laws: engine {:.2} MJ (ledger {:.2}), MG {:.3} MJ (ledger {:.3}), battery R_i·I² {:.4} MJ (ledger {:.4}); battery swing {:.2} MJ",
        e_fuel / 1e6,
        (laws.fuel_law[0] - laws.brake) / 1e6,
        l.engine_loss_j / 1e6,
        laws.mg_loss[0] / 1e6,
        l.mg_loss_j / 1e6,
        laws.r_i2 / 1e6,
        l.battery_internal_loss_j / 1e6,
        laws.max_swing / 1e6
    );
    let names = [
        "laws",
        "fuel map +1 %",
        "MG loss map +10 %",
        "capacity +1 %",
    ];
    for (j, name) in names.iter().enumerate() {
        eprintln!(
            "{name:>18}: balance {:.2e} of the fuel energy, battery {:.2e} of its swing",
            laws.worst_res[j] / e_fuel,
            laws.worst_bat[j] / laws.max_swing
        );
    }
    eprintln!(
        "DC link: worst |U·I − ΣPe_MG − Pe_AUX| = {:.3e} W; MG start-speed term {:.4} MJ",
        laws.worst_dc_w,
        laws.mg_speed_step / 1e6
    );
    // Sizes that make the check meaningful: a real journey with Charge Mode,
    // recuperation and a battery that swings.
    assert!(e_fuel > 100e6 && laws.mg_loss[0] > 1e6 && laws.max_swing > 1e6);
    assert!(laws.worst_dc_w <= TOL_DC_W, "DC link {} W", laws.worst_dc_w);
    assert!(
        laws.worst_res[0] <= TOL_REL * e_fuel,
        "balance over the laws open by {:.3e} of the fuel energy",
        laws.worst_res[0] / e_fuel
    );
    assert!(
        laws.worst_bat[0] <= TOL_BAT_REL * laws.max_swing,
        "battery open by {:.3e} of its swing",
        laws.worst_bat[0] / laws.max_swing
    );
    // each perturbed law opens its balance well beyond the tolerance
    // (measured: fuel map +1 % → 1.0e-2, MG loss map +10 % → 3.6e-3,
    // capacity +1 % → 2.1e-4 of the fuel energy and 1.0e-2 of the swing)
    for (j, name) in names.iter().enumerate().skip(1) {
        assert!(
            laws.worst_res[j] > 2.0 * TOL_REL * e_fuel,
            "{name}: balance only {:.3e} open",
            laws.worst_res[j] / e_fuel
        );
    }
    assert!(
        laws.worst_bat[3] > 2.0 * TOL_BAT_REL * laws.max_swing,
        "capacity +1 %: battery only {:.3e} open",
        laws.worst_bat[3] / laws.max_swing
    );
}
