//! The strategy seam: what decides, every period, how the power units meet the
//! driver's request.
//!
//! A [`Strategy`] reads the plant's measurements (sensor values and every
//! component's present limits) and the driver's [`Request`], and returns the
//! plant command plus a [`StepInfo`] for the reports. The closed loop
//! ([`crate::sim::run`]) is the same for every strategy. Implementations:
//! [`crate::strategies::conventional`], [`crate::strategies::pma`] (the
//! publication's PMA, generic over its [`crate::controller::CoreController`]),
//! [`crate::strategies::rule`]; the baselines (`ecms`, `aecms`, `dp`) plug in
//! through [`crate::strategies::build`].

use anyhow::{bail, Result};
use pma_core::signals::{DriveEvent, FaultFlags, Mode, Outputs};
use pma_plant::{TrainCommand, TrainMeasurements};

pub use pma_core::params::StartStop;

/// Stable lower-case name of a start/stop variant (`off`, `halt`, `always`).
pub const fn start_stop_name(s: StartStop) -> &'static str {
    match s {
        StartStop::Off => "off",
        StartStop::Halt => "halt",
        StartStop::Always => "always",
    }
}

/// Which drive strategy (§2.2) the driver follows for this strategy: it
/// decides the braking trajectory of the speed profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveStyle {
    /// Conventional train: braking at the comfort limit (−1 m/s²).
    Conventional,
    /// Hybrid: braking at the constant maximum brake power of the MGs
    /// (longer, recuperating braking).
    Hybrid,
}

/// What the driver asks for in one period.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Request {
    /// Traction power at the gearbox input shafts, summed over the units, W
    /// (+ drive, − brake): the PMA's `P_Trac`.
    pub traction_power_w: f64,
    /// The wheel force the driver asks for, N (+ drive, − brake).
    pub wheel_force_n: f64,
    /// The driver is dwelling at a stop (doors open), not just slow.
    pub dwelling: bool,
    /// Track grade at the train's present position, rad (+ uphill).
    pub grade_rad: f64,
    /// The drive event of the driver's phase (Table 3): dwell → halt,
    /// accelerate, cruise, brake → deceleration. Strategies without their own
    /// classification (all but the PMA) report this one.
    pub drive_event: DriveEvent,
}

/// What a strategy reports about its step, for the summary and the time series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// Operation mode chosen (Table 3).
    pub mode: Mode,
    /// Drive event (Table 3) as the strategy classified it.
    pub drive_event: DriveEvent,
    /// Charge factor ϱ (eqs. 28–31), if the strategy has one.
    pub charge_factor: Option<f64>,
    /// The strategy could not meet the request within the limits (it then
    /// delivers what the limits allow); `P_ICE + P_MG = P_D` is only checked
    /// when this is false.
    pub demand_infeasible: bool,
    /// Fault flags raised (bits of [`pma_core::signals::FaultFlags`]).
    pub faults: u32,
}

impl StepInfo {
    /// The info of a step of the core controller (or a baseline with the
    /// same signal contract), with the charge factor when it has one.
    pub fn from_outputs(out: &Outputs, charge_factor: Option<f64>) -> Self {
        StepInfo {
            mode: out.mode,
            drive_event: out.drive_event,
            charge_factor,
            demand_infeasible: out.faults.contains(FaultFlags::DEMAND_INFEASIBLE),
            faults: out.faults.0,
        }
    }

    /// The info of a strategy without a controller of its own (no charge
    /// factor, no fault detection): only `DEMAND_INFEASIBLE` when the
    /// request could not be met.
    pub fn without_controller(
        mode: Mode,
        drive_event: DriveEvent,
        demand_infeasible: bool,
    ) -> Self {
        StepInfo {
            mode,
            drive_event,
            charge_factor: None,
            demand_infeasible,
            faults: if demand_infeasible {
                FaultFlags::DEMAND_INFEASIBLE
            } else {
                0
            },
        }
    }
}

/// What a strategy says about itself: the same four facts for every
/// strategy, kept in one value so that wrappers forward one accessor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Identity {
    /// Name for reports (`conventional`, `pma`, `rule`, ...).
    pub name: &'static str,
    /// Start/stop variant (reported; `Off` for strategies without one).
    pub start_stop: StartStop,
    /// Which drive strategy the driver follows.
    pub drive_style: DriveStyle,
    /// SOC target this strategy aims at, fraction (for reports).
    pub soc_target: f64,
}

/// A power management strategy in the closed loop.
pub trait Strategy {
    /// Name, start/stop variant, drive style and SOC target.
    fn identity(&self) -> Identity;
    /// One period of `dt_s` seconds: the command for the plant and the step's info.
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo);
    /// [`Strategy::command`] written into `cmd` (the closed loop calls this
    /// one with the same command every period, so that a strategy that fills
    /// it in place allocates nothing per step). The default calls `command`.
    fn command_into(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
        cmd: &mut TrainCommand,
    ) -> StepInfo {
        let (c, info) = self.command(m, request, dt_s);
        *cmd = c;
        info
    }
    /// Name for reports (`conventional`, `pma`, `rule`, ...).
    fn name(&self) -> &'static str {
        self.identity().name
    }
    /// Start/stop variant (reported; `Off` for strategies without one).
    fn start_stop(&self) -> StartStop {
        self.identity().start_stop
    }
    /// Which drive strategy the driver follows.
    fn drive_style(&self) -> DriveStyle {
        self.identity().drive_style
    }
    /// SOC target this strategy aims at, fraction (for reports).
    fn soc_target(&self) -> f64 {
        self.identity().soc_target
    }
}

impl<S: Strategy + ?Sized> Strategy for Box<S> {
    fn identity(&self) -> Identity {
        (**self).identity()
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        (**self).command(m, request, dt_s)
    }
    fn command_into(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        dt_s: f64,
        cmd: &mut TrainCommand,
    ) -> StepInfo {
        (**self).command_into(m, request, dt_s, cmd)
    }
}

/// The strategies the command line names (`--strategy`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyName {
    /// Pure ICE, conventional drive strategy (the publication's reference).
    Conventional,
    /// The publication's PMA.
    Pma,
    /// The route-aware PMA: the SOC target planned from a preview of the route ahead.
    PmaRoute,
    /// Rule-based SOC-window power follower.
    Rule,
    /// ECMS with a constant equivalence factor tuned over the journey (non-causal).
    Ecms,
    /// Adaptive ECMS (PI law on the SOC error).
    Aecms,
    /// Dynamic programming over the journey (non-causal optimum).
    Dp,
}

impl StrategyName {
    /// The lower-case name (`conventional`, `pma`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            StrategyName::Conventional => "conventional",
            StrategyName::Pma => "pma",
            StrategyName::PmaRoute => "pma-route",
            StrategyName::Rule => "rule",
            StrategyName::Ecms => "ecms",
            StrategyName::Aecms => "aecms",
            StrategyName::Dp => "dp",
        }
    }
}

/// A strategy chosen by name on the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StrategySpec {
    /// Pure ICE, conventional drive strategy.
    Conventional,
    /// The publication's PMA with a start/stop variant.
    Pma(StartStop),
    /// The route-aware PMA with a start/stop variant.
    PmaRoute(StartStop),
    /// Rule-based SOC-window power follower.
    Rule,
    /// A baseline by name (`ecms`, `aecms`, `dp`) with the start/stop
    /// variant its candidate splits allow (as the PMA's), built by
    /// [`crate::strategies::build`] where available.
    Baseline(String, StartStop),
}

impl StrategySpec {
    /// Parses a strategy name (see [`StrategyName`]); `start_stop` applies
    /// to `pma` and the baselines `ecms`, `aecms`, `dp`.
    ///
    /// # Errors
    /// Unknown name, or a start/stop variant other than `off` for a strategy
    /// without start/stop.
    pub fn parse(name: &str, start_stop: StartStop) -> Result<StrategySpec> {
        use clap::ValueEnum as _;
        let Ok(known) = StrategyName::from_str(name, false) else {
            let names: Vec<&str> = StrategyName::value_variants()
                .iter()
                .map(|n| n.as_str())
                .collect();
            bail!("unknown strategy `{name}` (known: {})", names.join(", "));
        };
        StrategySpec::new(known, start_stop)
    }

    /// The strategy `name` with the start/stop variant `start_stop`.
    ///
    /// # Errors
    /// A start/stop variant other than `off` for a strategy without start/stop.
    pub fn new(name: StrategyName, start_stop: StartStop) -> Result<StrategySpec> {
        let spec = match name {
            StrategyName::Conventional => StrategySpec::Conventional,
            StrategyName::Pma => StrategySpec::Pma(start_stop),
            StrategyName::PmaRoute => StrategySpec::PmaRoute(start_stop),
            StrategyName::Rule => StrategySpec::Rule,
            StrategyName::Ecms | StrategyName::Aecms | StrategyName::Dp => {
                StrategySpec::Baseline(name.as_str().to_string(), start_stop)
            }
        };
        if start_stop != StartStop::Off
            && !matches!(
                spec,
                StrategySpec::Pma(_) | StrategySpec::PmaRoute(_) | StrategySpec::Baseline(..)
            )
        {
            bail!(
                "--start-stop {} applies to pma, ecms, aecms and dp only, not `{}`",
                start_stop_name(start_stop),
                name.as_str()
            );
        }
        Ok(spec)
    }
    /// Name for reports.
    pub fn name(&self) -> &str {
        match self {
            StrategySpec::Conventional => "conventional",
            StrategySpec::Pma(_) => "pma",
            StrategySpec::PmaRoute(_) => "pma-route",
            StrategySpec::Rule => "rule",
            StrategySpec::Baseline(n, _) => n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_names_and_reject_misuse() {
        assert_eq!(
            StrategySpec::parse("pma", StartStop::Halt).unwrap(),
            StrategySpec::Pma(StartStop::Halt)
        );
        assert_eq!(
            StrategySpec::parse("conventional", StartStop::Off).unwrap(),
            StrategySpec::Conventional
        );
        let e = StrategySpec::parse("fuzzy", StartStop::Off).unwrap_err();
        assert!(e.to_string().contains("unknown strategy `fuzzy`"));
        assert!(StrategySpec::parse("rule", StartStop::Always).is_err());
        assert_eq!(
            StrategySpec::parse("dp", StartStop::Halt).unwrap(),
            StrategySpec::Baseline("dp".into(), StartStop::Halt)
        );
    }
}
