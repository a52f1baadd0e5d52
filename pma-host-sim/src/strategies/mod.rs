//! The strategies of DESIGN §7 and the registry that builds one by name.
//!
//! * [`conventional`]: pure ICE, conventional drive strategy, auxiliaries from
//!   an engine-driven generator (the publication's reference case);
//! * [`pma`]: the publication's PMA (generic over its controller);
//! * [`pma_route`]: the route-aware PMA (`pma-route`, the core's route mode);
//! * [`rule`]: a rule-based SOC-window thermostat / power follower.
//!
//! The baselines (`ecms`, `aecms`, `dp`) live in [`crate::baselines`] and are
//! added to [`build`] by their module.

pub mod conventional;
pub mod pma;
pub mod pma_route;
pub mod rule;

use crate::sim::Scenario;
use crate::strategy::StepInfo;
use crate::strategy::{Strategy, StrategySpec};
use anyhow::{bail, Result};
use pma_core::gear::GearSelector;
use pma_core::params::{Params, ValidParams};
use pma_core::signals::{DriveEvent, Mode};
use pma_plant::{TrainCommand, TrainMeasurements, UnitCommand, UnitMeasurements};

/// The PMA's parameters: `base` with the start/stop variant `ss` (the spec's
/// variant decides; the command line resolves it against a `--config` file
/// before building).
///
/// # Errors
/// Parameters that do not validate.
pub fn pma_params(base: &ValidParams, ss: crate::strategy::StartStop) -> Result<ValidParams> {
    let mut p: Params = *base.params();
    p.start_stop = ss;
    crate::calibration::validate(&p, "controller parameters")
}

/// Builds the strategy `spec` for `scenario`. `params` overrides the
/// controller parameters calibrated from the vehicle (`run --config`).
///
/// # Errors
/// A strategy this build does not have, or parameters that do not validate.
pub fn build(
    spec: &StrategySpec,
    scenario: &Scenario,
    params: Option<&ValidParams>,
) -> Result<Box<dyn Strategy>> {
    let base = *params.unwrap_or(&scenario.calibration.params);
    if *spec != StrategySpec::Conventional && !crate::calibration::is_hybrid(&scenario.train) {
        bail!(
            "strategy `{}` needs a hybrid vehicle (an MG on a battery in every unit); `{}` has none",
            spec.name(),
            scenario.vehicle_name
        );
    }
    Ok(match spec {
        StrategySpec::Conventional => Box::new(conventional::Conventional::new(&base)),
        StrategySpec::Pma(ss) => Box::new(pma::PmaStrategy::host(pma_params(&base, *ss)?)),
        StrategySpec::Rule => Box::new(rule::Rule::new(&base)),
        StrategySpec::PmaRoute(ss) => Box::new(pma_route::PmaRoute::new(
            pma_params(&base, *ss)?,
            pma_route::config_from_env()?,
            scenario.track.clone(),
        )),
        StrategySpec::Baseline(name, ss) => {
            let mut p: Params = *base.params();
            p.start_stop = *ss;
            let valid = crate::calibration::validate(&p, "controller parameters")?;
            crate::baselines::run::build(name, scenario, &valid)?
        }
    })
}

/// Rough electric/mechanical efficiency of the MG with its inverter used by
/// the non-PMA strategies for their feed-forward, -; the battery-power
/// feedback of each strategy removes the error of this estimate.
pub const MG_EFFICIENCY_ESTIMATE: f64 = 0.92;

/// The gear selection of the non-PMA strategies: one `pma_core` gear
/// selector per unit, fed with the unit's share of the traction request over
/// its engine's maximum power as the load.
#[derive(Clone, Debug)]
pub struct UnitGears(Vec<GearSelector>);

impl UnitGears {
    /// One selector per unit of a train calibrated as `p`.
    pub fn new(p: &ValidParams) -> Self {
        Self((0..p.units).map(|_| GearSelector::new(p)).collect())
    }

    /// The gear of unit `i` (measured as `u`) carrying `share_w` of the
    /// traction request, W; units beyond the calibrated ones use the last
    /// selector.
    pub fn select(
        &mut self,
        i: usize,
        m: &TrainMeasurements,
        u: &UnitMeasurements,
        share_w: f64,
        halt: bool,
    ) -> u8 {
        let load = if u.engine_max_power_w > 0.0 {
            (share_w / u.engine_max_power_w).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let k = i.min(self.0.len() - 1);
        self.0[k].select(m.speed_mps as f32, load as f32, halt)
    }
}

/// The step result of a strategy without a core controller: the unit
/// commands, the friction brakes by power (W), and the step's mode, drive
/// event and whether the request could not be met.
pub fn uncontrolled_step(
    units: Vec<UnitCommand>,
    friction_brake_power_w: f64,
    mode: Mode,
    event: DriveEvent,
    infeasible: bool,
) -> (TrainCommand, StepInfo) {
    (
        TrainCommand {
            units,
            friction_brake_power_w,
            friction_brake_force_n: 0.0,
        },
        StepInfo::without_controller(mode, event, infeasible),
    )
}
