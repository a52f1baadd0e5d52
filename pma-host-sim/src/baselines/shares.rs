//! The MG shares of a split over the units ([`mg_shares`]): equal unless
//! they put a unit beyond its own gearbox limit, or make one unit's gearbox
//! brake the wheels while another's drives them, or load the converters
//! unequally in first gear; then moved between the units with the total
//! unchanged. The one place that decides them for the baselines: the
//! harness's candidates carry them, its `apply` commands them, the
//! controller's evaluation ([`evaluate_at_shares`]) and the DP's plant
//! model price the MGs at them.

use super::individual::GEARBOX_SLACK_W;
use pma_core::distribution;
use pma_core::efficiency::MgGroup;
use pma_core::power_vector::Candidate;
use pma_core::signals::{Inputs, MAX_UNITS};
use pma_core::split::{Evaluation, SystemModel};

/// How a split's MG power is shared over the units, as [`super::harness::apply`] commands
/// it and as the MGs' electric power is evaluated ([`mg_shares`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MgShares {
    /// Equal shares `P_MG / n` (they fit every unit's gearbox).
    Equal,
    /// Moved between the units with the total unchanged, W per unit
    /// (`None`: the unit's MG takes no part).
    Moved([Option<f32>; MAX_UNITS]),
    /// No shares fit: [`super::harness::apply`] commands equal shares and the last guard
    /// cuts each unit into its gearbox limits; evaluated at equal shares.
    Infeasible,
}

/// The MG shares of split `c` over the first `n` units of `inputs` (the
/// planned inputs of [`super::harness::planned_inputs`]): equal shares unless they put a
/// unit beyond its own gearbox limit. That happens when the units do not
/// carry the same machines (one engine removed: the unit with the engine
/// carries all the engine power, although the totals fit the summed
/// capacities of [`super::harness::limits`]; at a halt in neutral the engine's unit must
/// take all the MG power, the other unit's MG has nothing to turn it); the
/// MG shares are then moved between the units with the total unchanged,
/// each inside its unit's MG limits and the gearbox room its engine share
/// leaves (pma-core's water-filling [`distribution::fill`], as the PMA's
/// distribution does). [`MgShares::Infeasible`]: no shares fit.
///
/// The one place that decides the shares: the candidates carry them
/// ([`super::harness::Evaluated::mg_shares`]), [`super::harness::apply`] commands them, the controller's
/// evaluation and the DP's plant model price the MGs at them.
pub fn mg_shares(c: &Candidate, inputs: &Inputs, n: usize) -> MgShares {
    let n = n.clamp(1, MAX_UNITS).min(inputs.units.len());
    let engines = inputs.units[..n].iter().filter(|u| !u.engine_fault).count();
    let inv_engines = if engines > 0 {
        1.0 / engines as f32
    } else {
        0.0
    };
    let nominal = c.p_mg_w * (1.0 / n as f32);
    let (mut nom, mut lo, mut hi) = (
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
    );
    let mut active = [false; MAX_UNITS];
    let mut engine_traction = [0.0f32; MAX_UNITS];
    let mut outside = false;
    let (mut driving, mut braking) = (false, false);
    for (k, i) in inputs.units[..n].iter().enumerate() {
        let engine_traction_w = if c.clutch_closed && !i.engine_fault {
            c.p_ice_w * inv_engines - i.pto_power_w
        } else {
            0.0
        };
        engine_traction[k] = engine_traction_w;
        let traction_w = engine_traction_w + nominal;
        outside |= traction_w > i.gearbox_max_power_w + GEARBOX_SLACK_W
            || traction_w < i.gearbox_min_power_w - GEARBOX_SLACK_W;
        driving |= traction_w > GEARBOX_SLACK_W;
        braking |= traction_w < -GEARBOX_SLACK_W;
        nom[k] = nominal;
        if !i.mg_fault {
            active[k] = true;
            lo[k] = (-i.mg_max_generator_power_w.max(0.0))
                .max(i.gearbox_min_power_w - engine_traction_w);
            hi[k] = i
                .mg_max_motor_power_w
                .max(0.0)
                .min(i.gearbox_max_power_w - engine_traction_w);
        }
    }
    let total = nominal * n as f32;
    let converter = inputs.units[..n].iter().all(|u| u.gear == 1);
    let unequal = engine_traction[..n]
        .iter()
        .any(|&e| (e - engine_traction[0]).abs() > GEARBOX_SLACK_W);
    if converter && unequal {
        // In first gear each unit drives through its own converter, whose
        // impeller speed rises with its load: the same wheel force costs
        // more input power from one loaded converter and one idling than
        // from two equally loaded (the request shares the force equally
        // over the units, pma-plant `gearbox_input_power_for_wheel_force`,
        // and a launch with the engine's unit alone loaded fell behind the
        // profile's). The MG shares are moved so that every unit's gearbox
        // input carries an equal share of the traction (the MGs' own losses
        // at those shares are priced, `evaluate_at_shares`).
        let sum: f32 = engine_traction[..n].iter().sum::<f32>() + total;
        let mut eq = [0.0f32; MAX_UNITS];
        for k in 0..n {
            eq[k] = sum / n as f32 - engine_traction[k];
        }
        if let Some(x) = distribution::fill(total, &eq, &lo, &hi, &active) {
            let mut shares = [None; MAX_UNITS];
            for k in 0..n {
                if active[k] {
                    shares[k] = Some(x[k]);
                }
            }
            return MgShares::Moved(shares);
        }
    }
    if driving && braking {
        // One unit's gearbox drives the wheels while another's brakes them
        // (equal MG shares of a charging split with the engine on one unit
        // only): the power that circulates through the rails passes two
        // gearboxes and the differentials, losing `(1/η − η)` of it, which
        // neither the request (shared equally over the units, pma-plant
        // `gearbox_input_power_for_wheel_force`) nor the models see. The
        // MG shares are moved so that every unit's gearbox input has the
        // sign of the total: the engine's own MG generates first.
        let (mut slo, mut shi) = (lo, hi);
        let sum: f32 = engine_traction[..n].iter().sum::<f32>() + total;
        for k in 0..n {
            if sum >= 0.0 {
                slo[k] = slo[k].max(-engine_traction[k]);
            } else {
                shi[k] = shi[k].min(-engine_traction[k]);
            }
        }
        if let Some(x) = distribution::fill(total, &nom, &slo, &shi, &active) {
            let mut shares = [None; MAX_UNITS];
            for k in 0..n {
                if active[k] {
                    shares[k] = Some(x[k]);
                }
            }
            return MgShares::Moved(shares);
        }
    }
    if !outside {
        return MgShares::Equal;
    }
    match distribution::fill(total, &nom, &lo, &hi, &active) {
        Some(x) => {
            let mut shares = [None; MAX_UNITS];
            for k in 0..n {
                if active[k] {
                    shares[k] = Some(x[k]);
                }
            }
            MgShares::Moved(shares)
        }
        None => MgShares::Infeasible,
    }
}

/// [`SystemModel::evaluate`] of `c` with its MG electric power at the
/// shares `shares`: moved shares are each unit's MG at its own share
/// (`mg_one`, one machine's loss map at the MG speed), not the group's at
/// equal shares, and the battery sees that sum.
pub fn evaluate_at_shares(
    model: &SystemModel,
    mg_one: &MgGroup,
    c: &Candidate,
    shares: &MgShares,
) -> Evaluation {
    let mut e = model.evaluate(c);
    if let MgShares::Moved(x) = shares {
        let pe: f32 = x
            .iter()
            .flatten()
            .map(|&w| mg_one.electric_power_w(w))
            .sum();
        e.mg_electric_w = pe;
        e.battery_terminal_w = pe + model.aux_w;
        e.battery_internal_w = model.battery.internal_power_w(e.battery_terminal_w);
    }
    e
}
