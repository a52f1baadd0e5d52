//! The MG shares of a split over the units ([`mg_shares`]): equal unless
//! they put a unit beyond its own gearbox limit, or make one unit's gearbox
//! brake the wheels while another's drives them, or load the converters
//! unequally in first gear; then moved between the units with the total
//! unchanged. The one place that decides them for the baselines: the
//! harness's candidates carry them, its `apply` commands them, the
//! controller's evaluation ([`evaluate_at_shares`]) and the DP's plant
//! model price the MGs at them.

use pma_core::distribution;
use pma_core::efficiency::{BatteryAtSoc, MgGroup};
use pma_core::params::{Topology, ValidParams};
use pma_core::power_vector::Candidate;
use pma_core::signals::{Inputs, MAX_UNITS};
use pma_core::split::{Evaluation, SystemModel};

/// Slack of the per-unit gearbox checks (here, in the one-engine splits of
/// [`super::individual`] and in the profile), W.
pub const GEARBOX_SLACK_W: f32 = 1.0;

/// The equivalent circuit of one battery (`parallel = 1`) or of all of them
/// as one pack, at `soc`.
pub fn battery_at(p: &ValidParams, soc: f32, parallel: f32) -> BatteryAtSoc {
    BatteryAtSoc::new(
        &p.maps,
        soc,
        f32::from(p.battery_cells_series),
        p.battery_resistance_scale,
        parallel,
    )
}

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
    mg_shares_at(c.p_mg_w, &equal_engine_traction(c, inputs, n), inputs, n)
}

/// Each of the first `n` units' engine traction (its engine power less its
/// PTO) when split `c` shares its engine power equally over the engines
/// without a fault, W; 0 with the clutches open.
fn equal_engine_traction(c: &Candidate, inputs: &Inputs, n: usize) -> [f32; MAX_UNITS] {
    let engines = inputs.units[..n].iter().filter(|u| !u.engine_fault).count();
    let inv_engines = if engines > 0 {
        1.0 / engines as f32
    } else {
        0.0
    };
    let mut engine_traction = [0.0f32; MAX_UNITS];
    for (t, i) in engine_traction.iter_mut().zip(&inputs.units[..n]) {
        *t = if c.clutch_closed && !i.engine_fault {
            c.p_ice_w * inv_engines - i.pto_power_w
        } else {
            0.0
        };
    }
    engine_traction
}

/// Whether the MG shares over the first `n` units are those of
/// [`individual_shares`]: individually operated units, a battery per unit.
pub fn balances_batteries(p: &ValidParams, inputs: &Inputs, n: usize) -> bool {
    p.topology == Topology::Individual
        && !p.topology.shared_battery()
        && n >= 2
        && p.batteries.min(inputs.batteries.len()) == n
}

/// The MG shares of split `c` (engines sharing its engine power equally)
/// as the baselines command them: [`individual_shares`] where
/// [`balances_batteries`], else [`mg_shares`].
pub fn shares_of(
    p: &ValidParams,
    c: &Candidate,
    inputs: &Inputs,
    n: usize,
    mg_one: &MgGroup,
) -> MgShares {
    let n = n.clamp(1, MAX_UNITS).min(inputs.units.len());
    if !balances_batteries(p, inputs, n) {
        return mg_shares(c, inputs, n);
    }
    let et = equal_engine_traction(c, inputs, n);
    shares_at(p, c.p_mg_w, &et, inputs, n, mg_one)
}

/// [`shares_of`] with each unit's engine traction given (W at its
/// gearbox input, [`mg_shares_at`]).
pub fn shares_at(
    p: &ValidParams,
    p_mg_w: f32,
    engine_traction_w: &[f32; MAX_UNITS],
    inputs: &Inputs,
    n: usize,
    mg_one: &MgGroup,
) -> MgShares {
    let n = n.clamp(1, MAX_UNITS).min(inputs.units.len());
    if !balances_batteries(p, inputs, n) {
        return mg_shares_at(p_mg_w, engine_traction_w, inputs, n);
    }
    let (mut el_min, mut el_max) = ([0.0f32; MAX_UNITS], [0.0f32; MAX_UNITS]);
    for (k, b) in inputs.batteries[..n].iter().enumerate() {
        if b.connected && !b.fault {
            let bat = battery_at(p, b.soc, 1.0);
            let dis = bat
                .terminal_power_at_current_w(b.max_discharge_current_a.max(0.0))
                .max(0.0);
            let chg = (-bat.terminal_power_at_current_w(-b.max_charge_current_a.max(0.0))).max(0.0);
            el_max[k] = dis - b.aux_power_w;
            el_min[k] = -chg - b.aux_power_w;
        } else {
            el_max[k] = -b.aux_power_w.max(0.0);
            el_min[k] = el_max[k];
        }
    }
    individual_shares(
        p_mg_w,
        engine_traction_w,
        inputs,
        n,
        mg_one,
        &el_min,
        &el_max,
    )
}

/// [`mg_shares`] of the MG power `p_mg_w` (W, all MGs) with each unit's
/// engine traction at its gearbox input given (`engine_traction_w[k]`, W:
/// the engine's power less its PTO where it is coupled, 0 where it is
/// declutched or has no engine). The one-engine splits of individually
/// operated units ([`super::individual::one_engine`]) put the whole engine
/// traction on the coupled unit: with equal MG shares a charging split makes
/// the declutched unit's MG generate from the wheels what the coupled
/// engine puts on them, and the shares are moved as for one engine removed.
pub fn mg_shares_at(
    p_mg_w: f32,
    engine_traction_w: &[f32; MAX_UNITS],
    inputs: &Inputs,
    n: usize,
) -> MgShares {
    let n = n.clamp(1, MAX_UNITS).min(inputs.units.len());
    let nominal = p_mg_w * (1.0 / n as f32);
    let (mut nom, mut lo, mut hi) = (
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
    );
    let mut active = [false; MAX_UNITS];
    let engine_traction = *engine_traction_w;
    let mut outside = false;
    let (mut driving, mut braking) = (false, false);
    for (k, i) in inputs.units[..n].iter().enumerate() {
        let engine_traction_w = engine_traction[k];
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
            return moved(&x, &active, n);
        }
    }
    if !outside {
        return MgShares::Equal;
    }
    match distribution::fill(total, &nom, &lo, &hi, &active) {
        Some(x) => moved(&x, &active, n),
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

/// Gain of the SOC balancing of [`individual_shares`], per unit of SOC: a
/// battery 0.01 above the batteries' mean moves its unit's nominal MG share
/// by half the equal share toward motoring (and away from generating).
pub const SOC_BALANCE_GAIN: f32 = 50.0;

/// The MG shares of individually operated units with a battery per unit
/// (unit `k` on battery `k`), `p_mg_w` over all MGs with each unit's engine
/// traction `engine_traction_w` (W at its gearbox input; the whole engine
/// traction on the coupled unit of a one-engine split).
///
/// Unequal shares are what keep power from circulating between the units
/// (a charging split with one engine coupled: the declutched unit's MG must
/// not generate from the wheels what the coupled engine puts on them), but
/// with a battery per unit they move charge from one battery to the other:
/// the coupled unit's battery takes all the charging, and on the one-way
/// journey the two batteries ended 17 SOC points apart (0.636 and 0.467).
/// So the shares are also the batteries' balance: each unit's nominal share
/// is the equal share moved by `|P_MG|/n · SOC_BALANCE_GAIN · (SOC_k −
/// mean SOC)`, held between 0 and twice the equal share (no nominal share
/// of the opposite sign to the total), and then water-filled
/// ([`distribution::fill`], the total unchanged) into bounds that keep
/// every unit's gearbox input of the total's sign (no circulation), each MG
/// inside its own limits and its gearbox's room, and each MG's electric
/// power inside its own battery's limits (`mg_el_min_w`, `mg_el_max_w`, W
/// per unit, the battery's terminal-power limits less its auxiliaries; the
/// power vector's totals are `n` times the weakest battery's). In first
/// gear with unequal engine traction the converters' equal load of
/// [`mg_shares_at`] comes first; where no shares fit these bounds, those of
/// [`mg_shares_at`].
#[allow(clippy::too_many_arguments)]
pub fn individual_shares(
    p_mg_w: f32,
    engine_traction_w: &[f32; MAX_UNITS],
    inputs: &Inputs,
    n: usize,
    mg_one: &MgGroup,
    mg_el_min_w: &[f32; MAX_UNITS],
    mg_el_max_w: &[f32; MAX_UNITS],
) -> MgShares {
    let n = n.clamp(1, MAX_UNITS).min(inputs.units.len());
    let et = engine_traction_w;
    let converter = inputs.units[..n].iter().all(|u| u.gear == 1);
    let unequal = et[..n].iter().any(|&e| (e - et[0]).abs() > GEARBOX_SLACK_W);
    if n < 2 || (converter && unequal) {
        return mg_shares_at(p_mg_w, et, inputs, n);
    }
    let mean = inputs.batteries[..n].iter().map(|b| b.soc).sum::<f32>() / n as f32;
    let equal = p_mg_w / n as f32;
    let (e_lo, e_hi) = (equal.min(0.0) * 2.0, equal.max(0.0) * 2.0);
    let sum: f32 = et[..n].iter().sum::<f32>() + p_mg_w;
    let (mut nom, mut lo, mut hi) = (
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
        [0.0f32; MAX_UNITS],
    );
    let mut active = [false; MAX_UNITS];
    for (k, u) in inputs.units[..n].iter().enumerate() {
        if u.mg_fault {
            continue;
        }
        active[k] = true;
        let d = inputs.batteries[k].soc - mean;
        let x = equal + equal.abs() * SOC_BALANCE_GAIN * d;
        nom[k] = if x < e_lo {
            e_lo
        } else if x > e_hi {
            e_hi
        } else {
            x
        };
        let mut l = (-u.mg_max_generator_power_w.max(0.0))
            .max(u.gearbox_min_power_w - et[k])
            .max(mg_one.mechanical_power_w(mg_el_min_w[k]));
        let mut h = u
            .mg_max_motor_power_w
            .max(0.0)
            .min(u.gearbox_max_power_w - et[k])
            .min(mg_one.mechanical_power_w(mg_el_max_w[k]));
        if sum >= 0.0 {
            l = l.max(-et[k]);
        } else {
            h = h.min(-et[k]);
        }
        lo[k] = l;
        hi[k] = h;
    }
    match distribution::fill(p_mg_w, &nom, &lo, &hi, &active) {
        Some(x) => moved(&x, &active, n),
        None => mg_shares_at(p_mg_w, et, inputs, n),
    }
}

/// The shares `x` that [`distribution::fill`] found for the active units
/// among the first `n` as [`MgShares::Moved`] (`None` for the others).
fn moved(x: &[f32; MAX_UNITS], active: &[bool; MAX_UNITS], n: usize) -> MgShares {
    let mut shares = [None; MAX_UNITS];
    for k in 0..n.min(MAX_UNITS) {
        if active[k] {
            shares[k] = Some(x[k]);
        }
    }
    MgShares::Moved(shares)
}
