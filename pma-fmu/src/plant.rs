//! The model inside `pma_plant.fmu`: the `pma-plant` train with its
//! timetable driver on a track, closed around the controller's commands
//! exactly as `pma-host-sim`'s loop ([`pma_host_sim::sim::run`]) does it:
//! the same scenario loading, driver, mappings and friction-brake blending.
//!
//! After initialisation and after every step the plant has read its
//! measurements and let the driver decide the next request (the outputs of
//! the communication point); a step applies the commands (held over the
//! step's `n` plant steps) and integrates.

use crate::variables::{default_params, PlantSlot, Slot, Variable, DEFAULT_DT_S};
use crate::variables::{DEFAULT_TRACK, DEFAULT_VEHICLE};
use pma_core::signals::{Inputs, Outputs};
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategy::{DriveStyle, Request};
use pma_host_sim::{mapping, plant_glue};
use pma_plant::{Driver, DriverOutput, DriverPhase, SegmentCache, Train, TrainMeasurements};

/// A journey under way.
#[derive(Clone, Debug)]
struct Run {
    scenario: Scenario,
    train: Train,
    driver: Driver,
    m: TrainMeasurements,
    grade_cache: SegmentCache,
    grade_rad: f64,
    d: DriverOutput,
    request: Request,
    inputs: Inputs,
    finished: bool,
}

impl Run {
    /// Measurements, grade and the driver's decision at the present time.
    fn prepare(&mut self) {
        let dt = self.scenario.dt_s;
        self.train.measurements_into(&mut self.m);
        self.grade_rad = self
            .scenario
            .track
            .grade_rad_cached(self.m.position_m, &mut self.grade_cache);
        self.d = self
            .driver
            .step(dt, self.m.position_m, self.m.speed_mps, self.grade_rad);
        self.finished = self.driver.finished();
        let traction_power_w = if self.finished {
            0.0
        } else {
            self.train
                .gearbox_input_power_for_wheel_force(self.d.wheel_force_n)
        };
        self.request = Request {
            traction_power_w,
            wheel_force_n: self.d.wheel_force_n,
            dwelling: self.d.phase == DriverPhase::Dwell,
            drive_event: plant_glue::drive_event_of(self.d.phase),
            grade_rad: self.grade_rad,
        };
        self.inputs = mapping::inputs_from_measurements(&self.m, traction_power_w, self.grade_rad);
    }

    /// One plant step with the controller's `commands`.
    fn step(&mut self, commands: &Outputs) {
        let mut cmd = mapping::command_from_outputs(commands, self.scenario.train.units.len());
        sim::apply_friction_brake(&mut cmd, &self.request);
        cmd.friction_brake_force_n += self.d.holding_brake_n;
        self.train.step(self.scenario.dt_s, &cmd, self.grade_rad);
        self.prepare();
    }
}

/// The plant model.
#[derive(Clone, Debug)]
pub struct Plant {
    track: String,
    vehicle: String,
    soc0: f64,
    dt_s: f64,
    commands: Outputs,
    run: Option<Box<Run>>,
}

impl Default for Plant {
    fn default() -> Self {
        Plant {
            track: DEFAULT_TRACK.into(),
            vehicle: DEFAULT_VEHICLE.into(),
            soc0: f64::from(default_params().soc_target),
            dt_s: DEFAULT_DT_S,
            commands: Outputs::default(),
            run: None,
        }
    }
}

/// The outcome of a plant step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stepped {
    /// All steps ran.
    Done,
    /// The journey ended after this many of the step's plant steps.
    Finished(u64),
}

impl Plant {
    /// The value of `v` (a number variable of the plant) as `f64`.
    pub fn get(&self, v: &Variable) -> f64 {
        let run = self.run.as_deref();
        match v.slot {
            Slot::Input(i) => run.map_or(0.0, |r| i.get(&r.inputs)),
            Slot::Output(o) => o.get(&self.commands),
            Slot::Param(_) => f64::NAN,
            Slot::Plant(p) => match p {
                PlantSlot::Soc0 => self.soc0,
                PlantSlot::DtS => self.dt_s,
                PlantSlot::PositionM => run.map_or(0.0, |r| r.m.position_m),
                PlantSlot::SpeedMps => run.map_or(0.0, |r| r.m.speed_mps),
                PlantSlot::SocMean => run.map_or(self.soc0, |r| sim::mean_soc(&r.m)),
                PlantSlot::FuelKg => run.map_or(0.0, |r| r.train.fuel_kg()),
                PlantSlot::FuelL => run.map_or(0.0, |r| {
                    r.train.fuel_kg() / r.scenario.calibration.fuel_density_kgpl()
                }),
                PlantSlot::Finished => f64::from(u8::from(run.is_some_and(|r| r.finished))),
                PlantSlot::Track | PlantSlot::Vehicle => f64::NAN,
            },
        }
    }

    /// Writes `x` into `v` (a command input or a number parameter).
    ///
    /// # Errors
    /// An output, or a value the variable cannot hold (named).
    pub fn set(&mut self, v: &Variable, x: f64) -> Result<(), String> {
        match v.slot {
            Slot::Output(o) => o
                .set(&mut self.commands, x)
                .map_err(|e| format!("`{}` = {x}: {e}", v.name)),
            Slot::Plant(PlantSlot::Soc0) => {
                self.soc0 = x;
                Ok(())
            }
            Slot::Plant(PlantSlot::DtS) => {
                self.dt_s = x;
                Ok(())
            }
            _ => Err(format!("`{}` is an output and cannot be set", v.name)),
        }
    }

    /// The value of a string parameter.
    pub fn get_string(&self, v: &Variable) -> Option<&str> {
        match v.slot {
            Slot::Plant(PlantSlot::Track) => Some(&self.track),
            Slot::Plant(PlantSlot::Vehicle) => Some(&self.vehicle),
            _ => None,
        }
    }

    /// Writes a string parameter.
    ///
    /// # Errors
    /// `v` is not a string parameter.
    pub fn set_string(&mut self, v: &Variable, s: &str) -> Result<(), String> {
        match v.slot {
            Slot::Plant(PlantSlot::Track) => self.track = s.to_string(),
            Slot::Plant(PlantSlot::Vehicle) => self.vehicle = s.to_string(),
            _ => return Err(format!("`{}` is not a String variable", v.name)),
        }
        Ok(())
    }

    /// Loads track and vehicle, checks the numbers and puts the train at the
    /// first stop.
    ///
    /// # Errors
    /// An unknown track or vehicle, a bad file, `soc0` or `dt_s` out of
    /// range (the message names the parameter).
    pub fn initialize(&mut self) -> Result<(), String> {
        if !(self.soc0.is_finite() && (0.0..=1.0).contains(&self.soc0)) {
            return Err(format!(
                "parameter `soc0` = {}: the SOC is a fraction in 0..=1",
                self.soc0
            ));
        }
        if !(self.dt_s.is_finite() && self.dt_s > 0.0 && self.dt_s <= 1.0) {
            return Err(format!(
                "parameter `dt_s` = {}: the plant step must be in (0, 1] s",
                self.dt_s
            ));
        }
        let spec = ScenarioSpec {
            track: self.track.clone(),
            vehicle: self.vehicle.clone(),
            dt_s: self.dt_s,
            soc0: Some(self.soc0),
        };
        let scenario = Scenario::load(&spec).map_err(|e| format!("{e:#}"))?;
        let train = Train::new(&scenario.train, self.soc0)
            .map_err(|e| format!("vehicle `{}`: {e}", self.vehicle))?;
        let driver = plant_glue::driver(
            &scenario.track,
            &scenario.timetable,
            &scenario.train,
            DriveStyle::Hybrid,
        )
        .map_err(|e| format!("{e:#}"))?;
        let mut run = Run {
            scenario,
            train,
            driver,
            m: TrainMeasurements::default(),
            grade_cache: SegmentCache::default(),
            grade_rad: 0.0,
            d: DriverOutput {
                wheel_force_n: 0.0,
                holding_brake_n: 0.0,
                target_speed_mps: 0.0,
                speed_limit_mps: 0.0,
                phase: DriverPhase::Dwell,
                sequence: 0,
            },
            request: Request::default(),
            inputs: Inputs::default(),
            finished: false,
        };
        run.prepare();
        self.run = Some(Box::new(run));
        Ok(())
    }

    /// The plant step, s.
    pub fn step_s(&self) -> f64 {
        self.dt_s
    }

    /// The journey is over.
    pub fn finished(&self) -> bool {
        self.run.as_ref().is_some_and(|r| r.finished)
    }

    /// `n` plant steps with the present commands.
    ///
    /// # Errors
    /// Not initialised.
    pub fn do_steps(&mut self, n: u64) -> Result<Stepped, String> {
        let run = self
            .run
            .as_mut()
            .ok_or("the plant is not initialised (fmi2ExitInitializationMode)")?;
        for k in 0..n {
            if run.finished {
                return Ok(Stepped::Finished(k));
            }
            run.step(&self.commands);
        }
        Ok(Stepped::Done)
    }
}
