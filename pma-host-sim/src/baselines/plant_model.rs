//! The quasi-static power-unit model of the DP from pma-plant's own public
//! component maps (the plant's truth, not the controller's copy): engine fuel
//! map over speed and brake torque, MG motor/generator efficiency maps over
//! speed and torque, battery OCV and charge/discharge resistance over SOC.
//!
//! Quasi-static: shaft speeds are those measured (or recorded) in the period;
//! a coupled engine runs at the gearbox input (MG) speed, at least at idle,
//! a declutched one at its idle speed; either carries the plant's PTO at that
//! speed (Fig. 4b) on top of its traction share. Inertia, governor and
//! torque-converter dynamics are left out (the plant replay contains them).

use super::quasi_static::BatteryModel;
use super::shares::MgShares;
use pma_core::power_vector::Candidate;
use pma_plant::auxiliaries::PtoConfig;
use pma_plant::battery::BatteryConfig;
use pma_plant::engine::EngineConfig;
use pma_plant::motor_generator::MotorGeneratorConfig;
use pma_plant::TrainConfig;

/// The plant's maps for identical units: the engine power shared equally
/// over the engines, the MG power as the harness shares it.
#[derive(Debug, Clone)]
pub struct PlantModel {
    engine: Option<EngineConfig>,
    pto: Option<PtoConfig>,
    engines: usize,
    mg: Option<MotorGeneratorConfig>,
    mgs: usize,
    battery: Option<BatteryConfig>,
    batteries: usize,
}

impl PlantModel {
    /// The maps of `train` (its first engine, MG and battery stand for all).
    ///
    /// # Errors
    /// Units with different engines or MGs, or different batteries.
    pub fn new(train: &TrainConfig) -> anyhow::Result<Self> {
        let engines: Vec<&EngineConfig> = train
            .units
            .iter()
            .filter_map(|u| u.engine.as_ref())
            .collect();
        let mgs: Vec<&MotorGeneratorConfig> = train
            .units
            .iter()
            .filter_map(|u| u.motor_generator.as_ref())
            .collect();
        if engines.windows(2).any(|w| w[0] != w[1]) || mgs.windows(2).any(|w| w[0] != w[1]) {
            anyhow::bail!(
                "the DP's quasi-static model needs identical power units in `{}`",
                train.name
            );
        }
        if train.batteries.windows(2).any(|w| w[0] != w[1]) {
            anyhow::bail!(
                "the DP's quasi-static model needs identical batteries in `{}`",
                train.name
            );
        }
        let ptos: Vec<&PtoConfig> = train
            .units
            .iter()
            .filter(|u| u.engine.is_some())
            .map(|u| &u.pto)
            .collect();
        if ptos.windows(2).any(|w| w[0] != w[1]) {
            anyhow::bail!(
                "the DP's quasi-static model needs identical PTOs in `{}`",
                train.name
            );
        }
        Ok(PlantModel {
            engine: engines.first().map(|e| (*e).clone()),
            pto: ptos.first().map(|p| (*p).clone()),
            engines: engines.len(),
            mg: mgs.first().map(|m| (*m).clone()),
            mgs: mgs.len(),
            battery: train.batteries.first().cloned(),
            batteries: train.batteries.len(),
        })
    }

    /// Time from a start request to the engine running at idle, s (the
    /// plant's `start_time_s`; 0 without an engine).
    pub fn start_time_s(&self) -> f64 {
        self.engine.as_ref().map_or(0.0, |e| e.start_time_s)
    }

    /// Fuel mass flow of all engines for candidate `c` at MG (gearbox input)
    /// speed `mg_speed_radps`, kg/s.
    pub fn fuel_kgps(&self, c: &Candidate, mg_speed_radps: f64) -> f64 {
        let Some(e) = &self.engine else { return 0.0 };
        if !c.engine_on || self.engines == 0 {
            return 0.0;
        }
        let n = self.engines as f64;
        let speed = if c.clutch_closed {
            mg_speed_radps.max(e.idle_speed_radps)
        } else {
            e.idle_speed_radps
        };
        // The candidate carries the PTO measured at the present engine speed;
        // at the speed this candidate runs the engine at, the PTO is the
        // plant's PTO map there (the traction share stays the same).
        let pto_actual = self.pto.as_ref().map_or(0.0, |p| p.power_w(speed));
        let p_each = ((f64::from(c.p_ice_w) - f64::from(c.pto_w)) / n + pto_actual).max(0.0);
        n * e.fuel_rate_kgps(speed, p_each / speed)
    }

    /// The engines' idle speed, rad/s (`None` without an engine).
    pub fn idle_speed_radps(&self) -> Option<f64> {
        self.engine.as_ref().map(|e| e.idle_speed_radps)
    }

    /// Fuel mass flow of all engines for a one-engine split of individually
    /// operated units (`individual::one_engine`), kg/s: one engine coupled at
    /// the MG speed `mg_speed_radps` (at least idle) carrying the engines'
    /// traction `c.p_ice_w − c.pto_w` plus its PTO there, the others idling
    /// declutched with their PTO at idle (the plant's PTO map at each speed),
    /// or, with `spare_stopped`, stopped (no fuel; their PTO, which only a
    /// turning engine drives, stops with them).
    pub fn fuel_one_engine_kgps(
        &self,
        c: &Candidate,
        mg_speed_radps: f64,
        spare_stopped: bool,
    ) -> f64 {
        let Some(e) = &self.engine else { return 0.0 };
        if !c.engine_on || self.engines == 0 {
            return 0.0;
        }
        let idle = e.idle_speed_radps;
        let speed = mg_speed_radps.max(idle);
        let pto = |w: f64| self.pto.as_ref().map_or(0.0, |p| p.power_w(w));
        let coupled = (f64::from(c.p_ice_w) - f64::from(c.pto_w) + pto(speed)).max(0.0);
        let spare = pto(idle).max(0.0);
        let running = e.fuel_rate_kgps(speed, coupled / speed);
        if spare_stopped {
            running
        } else {
            running + (self.engines - 1) as f64 * e.fuel_rate_kgps(idle, spare / idle)
        }
    }

    /// Fuel mass flow of one engine idling declutched with its PTO at idle
    /// (the plant's PTO map there), the others stopped
    /// (`individual::one_idling`), kg/s; 0 without an engine or for a
    /// candidate with its engines off.
    pub fn fuel_one_idling_kgps(&self, c: &Candidate) -> f64 {
        let Some(e) = &self.engine else { return 0.0 };
        if !c.engine_on || self.engines == 0 {
            return 0.0;
        }
        let idle = e.idle_speed_radps;
        let pto = self.pto.as_ref().map_or(0.0, |p| p.power_w(idle)).max(0.0);
        e.fuel_rate_kgps(idle, pto / idle)
    }

    /// What one engine could deliver with the clutch closed if it were
    /// running now, W, as the plant reports it for a running engine (pma-plant
    /// `engine_max_power_closed_w`): the full-load power at the shaft speed
    /// `shaft_radps` while moving (0 below the anti-stall speed), at idle
    /// standing; and its PTO at that speed, W. `(0, 0)` without an engine.
    pub fn engine_if_running_w(&self, shaft_radps: f64, moving: bool) -> (f64, f64) {
        let Some(e) = &self.engine else {
            return (0.0, 0.0);
        };
        let idle = e.idle_speed_radps;
        let max = if !moving {
            e.full_load_power_w(idle)
        } else if shaft_radps >= pma_plant::clutch::ANTI_STALL_FRACTION * idle {
            e.full_load_power_w(shaft_radps)
        } else {
            0.0
        };
        let pto = self
            .pto
            .as_ref()
            .map_or(0.0, |p| p.power_w(shaft_radps.max(idle)));
        (max, pto)
    }

    /// Electric power of all MGs for candidate `c` with its MG power shared
    /// over the units as `shares` (the harness's [`super::shares::mg_shares`], what the
    /// replay commands), W, + drawn from the DC link: each MG at its own
    /// share where the shares were moved, else equal shares.
    pub fn mg_electric_w(&self, c: &Candidate, shares: &MgShares, mg_speed_radps: f64) -> f64 {
        let Some(m) = &self.mg else { return 0.0 };
        if self.mgs == 0 {
            return 0.0;
        }
        if let MgShares::Moved(x) = shares {
            return x
                .iter()
                .flatten()
                .map(|&w| m.electric_power_w(mg_speed_radps, f64::from(w)))
                .sum();
        }
        let n = self.mgs as f64;
        n * m.electric_power_w(mg_speed_radps, f64::from(c.p_mg_w) / n)
    }

    /// All batteries as one pack with the plant's circuit.
    pub fn pack(&self) -> Option<PlantPack> {
        self.battery.clone().map(|b| PlantPack {
            battery: b,
            n: self.batteries.max(1) as f64,
        })
    }
}

/// Identical plant batteries in parallel at one SOC: U_OC, R_i / n, n · C.
#[derive(Debug, Clone)]
pub struct PlantPack {
    battery: BatteryConfig,
    n: f64,
}

impl BatteryModel for PlantPack {
    fn ocv_v(&self, soc: f64) -> f64 {
        self.battery.ocv_v(soc)
    }
    fn resistance_ohm(&self, soc: f64, charging: bool) -> f64 {
        self.battery.resistance_ohm(soc, !charging) / self.n
    }
    fn capacity_as(&self) -> f64 {
        self.battery.capacity_as() * self.n
    }
}
