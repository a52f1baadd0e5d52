//! One FMU instance: which model, its phase in the FMI 2.0 state machine,
//! the logger, and every operation the C API forwards to it, in safe Rust.
//!
//! Every operation returns `Ok(status)` or `Err(message)`; the C API logs
//! the message (naming the function and the variable or parameter) and
//! returns `fmi2Error`. Calls out of order (a step before initialisation, a
//! parameter after it, anything after `fmi2Terminate` but reads) are errors.

use crate::controller::Controller;
use crate::model_description::Which;
use crate::plant::{Plant, Stepped};
use crate::types::{self, Logger, Status};
use crate::variables::{Causality, Type, Variable};
use std::ffi::{c_void, CString};

/// Where an instance is in the FMI 2.0 co-simulation state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` (or `fmi2Reset`): parameters and inputs may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Initialised: `fmi2DoStep`, inputs and reads.
    Stepping,
    /// After `fmi2Terminate`: reads, `fmi2Reset`, `fmi2FreeInstance`.
    Terminated,
}

/// The model of an instance.
#[derive(Clone, Debug)]
pub enum Model {
    /// `pma.fmu`.
    Controller(Box<Controller>),
    /// `pma_plant.fmu`.
    Plant(Box<Plant>),
}

impl Model {
    fn new(which: Which) -> Model {
        match which {
            Which::Controller => Model::Controller(Box::default()),
            Which::Plant => Model::Plant(Box::default()),
        }
    }
}

/// A saved state (`fmi2GetFMUstate`).
#[derive(Clone, Debug)]
pub struct Snapshot {
    model: Model,
    phase: Phase,
    time_s: f64,
    finished: bool,
}

/// One instance.
#[derive(Debug)]
pub struct Instance {
    /// Instance name given at instantiation.
    pub name: CString,
    /// Which FMU.
    pub which: Which,
    model: Model,
    phase: Phase,
    time_s: f64,
    finished: bool,
    logger: Option<Logger>,
    env: *mut c_void,
    logging_on: bool,
    /// The last message logged (also kept without a logger, for tests).
    pub last_message: String,
    /// Storage behind the pointers `fmi2GetString` hands out (valid until
    /// the next call on this instance).
    pub strings: Vec<CString>,
}

impl Instance {
    /// A new instance of `which`.
    pub fn new(
        name: CString,
        which: Which,
        logger: Option<Logger>,
        env: *mut c_void,
        logging_on: bool,
    ) -> Instance {
        Instance {
            name,
            which,
            model: Model::new(which),
            phase: Phase::Instantiated,
            time_s: 0.0,
            finished: false,
            logger,
            env,
            logging_on,
            last_message: String::new(),
            strings: Vec::new(),
        }
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Turns debug logging (`info` messages) on or off.
    pub fn set_logging(&mut self, on: bool) {
        self.logging_on = on;
    }

    /// Logs `message` with `status` in `category`; errors and warnings
    /// always, others only with debug logging on.
    pub fn log(&mut self, status: Status, category: &str, message: &str) {
        self.last_message = message.to_string();
        if status == types::OK && !self.logging_on {
            return;
        }
        let Some(logger) = self.logger else { return };
        let text = |s: &str| CString::new(s.replace('\0', " ")).unwrap_or_default();
        let (category, message) = (text(category), text(message));
        // SAFETY: `logger` is the master's fmi2CallbackLogger (non-NULL, the
        // Option says so); every pointer passed is a valid NUL-terminated
        // string that outlives the call, and the message goes through the
        // format "%s", so no `%` in it is read as a conversion.
        unsafe {
            logger(
                self.env,
                self.name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            );
        }
    }

    fn variables(&self) -> &'static [Variable] {
        self.which.variables()
    }

    /// The variable `vr` of base type `ty`.
    ///
    /// # Errors
    /// No such value reference, or one of another type.
    pub fn variable(&self, vr: u32, ty: Type) -> Result<&'static Variable, String> {
        let v = self
            .variables()
            .get(vr as usize)
            .ok_or_else(|| format!("value reference {vr} does not exist"))?;
        if v.ty != ty {
            return Err(format!(
                "`{}` (value reference {vr}) is {}, not {}",
                v.name,
                v.ty.xml(),
                ty.xml()
            ));
        }
        Ok(v)
    }

    /// Reads the number variable `vr` of type `ty`.
    ///
    /// # Errors
    /// As [`Instance::variable`].
    pub fn get_number(&self, vr: u32, ty: Type) -> Result<f64, String> {
        let v = self.variable(vr, ty)?;
        Ok(match &self.model {
            Model::Controller(c) => c.get(v),
            Model::Plant(p) => p.get(v),
        })
    }

    fn check_settable(&self, v: &Variable) -> Result<(), String> {
        match (v.causality, self.phase) {
            (Causality::Output, _) => Err(format!("`{}` is an output and cannot be set", v.name)),
            (_, Phase::Terminated) => {
                Err(format!("`{}` cannot be set after fmi2Terminate", v.name))
            }
            (Causality::Parameter, Phase::Stepping) => Err(format!(
                "parameter `{}` is fixed after fmi2ExitInitializationMode",
                v.name
            )),
            _ => Ok(()),
        }
    }

    /// Writes the number variable `vr` of type `ty`.
    ///
    /// # Errors
    /// As [`Instance::variable`], an output, a parameter after
    /// initialisation, or a value the variable cannot hold.
    pub fn set_number(&mut self, vr: u32, ty: Type, x: f64) -> Result<(), String> {
        let v = self.variable(vr, ty)?;
        self.check_settable(v)?;
        match &mut self.model {
            Model::Controller(c) => c.set(v, x),
            Model::Plant(p) => p.set(v, x),
        }
    }

    /// Reads the string variable `vr`.
    ///
    /// # Errors
    /// As [`Instance::variable`].
    pub fn get_string(&self, vr: u32) -> Result<String, String> {
        let v = self.variable(vr, Type::String)?;
        match &self.model {
            Model::Plant(p) => p.get_string(v).map(str::to_string),
            Model::Controller(_) => None,
        }
        .ok_or_else(|| format!("`{}` has no string value", v.name))
    }

    /// Writes the string variable `vr`.
    ///
    /// # Errors
    /// As [`Instance::set_number`].
    pub fn set_string(&mut self, vr: u32, s: &str) -> Result<(), String> {
        let v = self.variable(vr, Type::String)?;
        self.check_settable(v)?;
        match &mut self.model {
            Model::Plant(p) => p.set_string(v, s),
            Model::Controller(_) => Err(format!("`{}` is not a String variable", v.name)),
        }
    }

    fn expect(&self, phases: &[Phase], call: &str) -> Result<(), String> {
        if phases.contains(&self.phase) {
            Ok(())
        } else {
            Err(format!("{call} is not allowed in phase {:?}", self.phase))
        }
    }

    /// `fmi2SetupExperiment`.
    ///
    /// # Errors
    /// Not right after instantiation.
    pub fn setup_experiment(&mut self, start_time_s: f64) -> Result<(), String> {
        self.expect(&[Phase::Instantiated], "fmi2SetupExperiment")?;
        if !start_time_s.is_finite() {
            return Err(format!("start time {start_time_s} is not finite"));
        }
        self.time_s = start_time_s;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    ///
    /// # Errors
    /// Not right after instantiation.
    pub fn enter_initialization(&mut self) -> Result<(), String> {
        self.expect(&[Phase::Instantiated], "fmi2EnterInitializationMode")?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: validates the parameters and starts
    /// the model; on an error the instance stays in initialisation mode.
    ///
    /// # Errors
    /// Out of order, or a bad parameter (named).
    pub fn exit_initialization(&mut self) -> Result<(), String> {
        self.expect(&[Phase::Initialization], "fmi2ExitInitializationMode")?;
        match &mut self.model {
            Model::Controller(c) => c.initialize()?,
            Model::Plant(p) => p.initialize()?,
        }
        self.finished = false;
        self.phase = Phase::Stepping;
        Ok(())
    }

    /// `fmi2DoStep` from `t_s` over `h_s`: `h_s / step` model steps.
    ///
    /// # Errors
    /// Before initialisation or after termination, a step size that is not
    /// a positive multiple of the model step.
    pub fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<Status, String> {
        if self.phase != Phase::Stepping {
            return Err(format!(
                "fmi2DoStep in phase {:?}: call fmi2EnterInitializationMode and fmi2ExitInitializationMode first",
                self.phase
            ));
        }
        let step = match &self.model {
            Model::Controller(c) => c.step_s(),
            Model::Plant(p) => p.step_s(),
        };
        let n = steps(h_s, step)?;
        match &mut self.model {
            Model::Controller(c) => {
                c.do_steps(n)?;
                self.time_s = t_s + h_s;
                Ok(types::OK)
            }
            Model::Plant(p) => {
                match p.do_steps(n)? {
                    Stepped::Done => {
                        self.time_s = t_s + h_s;
                        Ok(types::OK)
                    }
                    Stepped::Finished(k) => {
                        self.time_s = t_s + k as f64 * step;
                        self.finished = true;
                        let t = self.time_s;
                        self.log(
                        types::WARNING,
                        "logStatusDiscard",
                        &format!("the journey ended at t = {t} s (output `finished`); no further steps"),
                    );
                        Ok(types::DISCARD)
                    }
                }
            }
        }
    }

    /// Time of the last completed step, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The plant has ended its journey (`fmi2Terminated` status).
    pub fn journey_over(&self) -> bool {
        self.finished
            || match &self.model {
                Model::Plant(p) => p.finished(),
                Model::Controller(_) => false,
            }
    }

    /// `fmi2Terminate`.
    ///
    /// # Errors
    /// Not initialised.
    pub fn terminate(&mut self) -> Result<(), String> {
        self.expect(&[Phase::Stepping, Phase::Initialization], "fmi2Terminate")?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: back to the state after instantiation, defaults restored.
    pub fn reset(&mut self) {
        self.model = Model::new(self.which);
        self.phase = Phase::Instantiated;
        self.time_s = 0.0;
        self.finished = false;
    }

    /// `fmi2GetFMUstate`.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            model: self.model.clone(),
            phase: self.phase,
            time_s: self.time_s,
            finished: self.finished,
        }
    }

    /// `fmi2SetFMUstate`.
    ///
    /// # Errors
    /// A state of the other FMU.
    pub fn restore(&mut self, s: &Snapshot) -> Result<(), String> {
        let same = matches!(
            (&s.model, self.which),
            (Model::Controller(_), Which::Controller) | (Model::Plant(_), Which::Plant)
        );
        if !same {
            return Err("the FMU state belongs to the other model".into());
        }
        self.model = s.model.clone();
        self.phase = s.phase;
        self.time_s = s.time_s;
        self.finished = s.finished;
        Ok(())
    }
}

/// The number of model steps of `step_s` in a communication step `h_s`.
///
/// # Errors
/// `h_s` not positive, or not a whole multiple of `step_s` (within the
/// precision of the `f32` controller period, 1e-6 relative).
pub fn steps(h_s: f64, step_s: f64) -> Result<u64, String> {
    if !(h_s.is_finite() && h_s > 0.0) {
        return Err(format!("communication step size {h_s} s must be > 0"));
    }
    let n = (h_s / step_s).round();
    if n < 1.0 || (n * step_s - h_s).abs() > 1e-6 * h_s {
        return Err(format!(
            "communication step size {h_s} s is not a whole multiple of the step {step_s} s"
        ));
    }
    Ok(n as u64)
}
