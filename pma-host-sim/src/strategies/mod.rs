//! The strategies of DESIGN §7 and the registry that builds one by name.
//!
//! * [`conventional`]: pure ICE, conventional drive strategy, auxiliaries from
//!   an engine-driven generator (the publication's reference case);
//! * [`pma`]: the publication's PMA (generic over its controller);
//! * [`rule`]: a rule-based SOC-window thermostat / power follower.
//!
//! The baselines (`ecms`, `aecms`, `dp`) live in [`crate::baselines`] and are
//! added to [`build`] by their module.

pub mod conventional;
pub mod pma;
pub mod rule;

use crate::sim::Scenario;
use crate::strategy::{Strategy, StrategySpec};
use anyhow::{bail, Result};
use pma_core::params::{Params, ValidParams};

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
