//! Individually operated units in the baselines ([`Topology::Individual`]):
//! the one-engine twin of a coupled split (one engine coupled carrying the
//! engine power, the others idling declutched with their PTO, or with
//! start/stop `halt`/`always` stopped, as the PMA stops them: engine off,
//! clutch open, no fuel, their PTO off with them; the MG shares those of
//! `shares::shares_at`, no power circulating between the units, each unit
//! inside its own limits), the twin of a
//! declutched split with one engine idling and the spare stopped, and the
//! engines' limit at a halt.
//!
//! [`Topology::Individual`]: pma_core::params::Topology::Individual

use super::shares::{evaluate_at_shares, shares_at, MgShares, GEARBOX_SLACK_W};
use pma_core::efficiency::MgGroup;
use pma_core::params::ValidParams;
use pma_core::power_vector::{self, Candidate};
use pma_core::signals::{Inputs, MAX_UNITS};
use pma_core::split::{Evaluation, SystemModel};

/// How far (SOC, fraction) the battery of the unit whose engine is coupled
/// may rise above the lowest battery of another running engine's unit
/// before [`coupled_unit`] hands the role to that one (individually
/// operated units with a battery per unit).
pub const SWAP_SOC_SPREAD: f32 = 0.01;

/// The unit whose engine runs coupled in a one-engine split of
/// individually operated units (of the first `n` of the planned
/// `inputs`): a running engine with the largest reported limit, the first
/// on a tie. A declutched engine idling reports less than a coupled one, so
/// the coupled engine keeps its role from period to period. `None` without
/// a running engine.
///
/// With a battery per unit (each of the first `n` batteries connected) only
/// the coupled unit's battery can be charged with the engine's power (the
/// other unit's MG could generate only by braking the wheels, power
/// circulating through the rails, see `shares::individual_shares`), so the
/// role goes to the running engine of the unit with the lowest battery
/// once the coupled unit's battery is more than [`SWAP_SOC_SPREAD`] above
/// it: the declutched engine couples (it reports what it could deliver
/// coupled at the MG speed), the other declutches. Without that the one-way
/// journey's batteries ended 17 points apart (0.636 and 0.467) and
/// Oldenburg–Quakenbrück's were up to 34 points apart.
pub fn coupled_unit(inputs: &Inputs, n: usize) -> Option<usize> {
    let n = n.min(MAX_UNITS);
    let mut best: Option<usize> = None;
    for (k, u) in inputs.units[..n].iter().enumerate() {
        if !u.engine_fault
            && u.engine_running
            && best.is_none_or(|b| u.engine_max_power_w > inputs.units[b].engine_max_power_w)
        {
            best = Some(k);
        }
    }
    let per_unit = n >= 2
        && inputs.batteries.len() >= n
        && inputs.batteries[..n]
            .iter()
            .all(|b| b.connected && !b.fault);
    if let (Some(b), true) = (best, per_unit) {
        let soc = |k: usize| inputs.batteries[k].soc;
        let running = |k: usize| !inputs.units[k].engine_fault && inputs.units[k].engine_running;
        let mut low: Option<usize> = None;
        for k in (0..n).filter(|&k| running(k)) {
            if low.is_none_or(|l| soc(k) < soc(l)) {
                low = Some(k);
            }
        }
        // the engine coupled now (clutch closed, the other declutched)
        // keeps the role until its battery is more than the spread above
        // the lowest; with none or every one coupled, the rule above
        let mut coupled = (0..n).filter(|&k| running(k) && inputs.units[k].clutch_closed);
        let now = match (coupled.next(), coupled.next()) {
            (Some(k), None) => k,
            _ => b,
        };
        if let Some(l) = low {
            if soc(now) > soc(l) + SWAP_SOC_SPREAD {
                return Some(l);
            }
        }
        return Some(now);
    }
    best
}

/// The one-engine twin of candidate `c` (individually operated units,
/// clutches closed, engines on): unit `j` of [`coupled_unit`] couples and
/// carries `c.p_ice_w` less the PTO of the others, which idle declutched
/// carrying their own PTO. The MG shares are those of
/// [`shares_at`] with the engine traction on unit `j` alone (with a battery
/// per unit also the batteries' balance, `shares::individual_shares`): equal
/// unless equal shares would make the declutched unit's gearbox brake the
/// wheels while the coupled one drives them (a charging split: the
/// declutched unit's MG would generate from the wheels what the coupled
/// engine puts on them, and `1/η − η` of that power is lost in the two
/// drivelines), overload a unit's gearbox, or load the converters unequally
/// in first gear; then moved between the units with the total unchanged.
/// `None` when the split needs more than one engine or breaks a unit's
/// limit: the coupled engine's traction must be `>= 0` and its gross power
/// within the limit it reports, every unit's gearbox input (engine traction
/// plus MG share, for the idling units the MG share alone) within its
/// gearbox/converter limits (no shares fit: `None`). The evaluation is the
/// controller's model with one engine coupled and the others idling
/// ([`pma_core::individual::coupled_fuel_w`]), `engines_coupled = 1`, its
/// MG electric power at the shares (`mg_one`: one machine's loss map at the
/// MG speed, [`evaluate_at_shares`]). With `spare_stopped` the others are
/// stopped instead (no fuel, no PTO: the coupled engine carries the same
/// traction, `c.p_ice_w − c.pto_w`, plus its own PTO).
pub fn one_engine(
    p: &ValidParams,
    model: &SystemModel,
    mg_one: &MgGroup,
    inputs: &Inputs,
    n: usize,
    c: &Candidate,
    spare_stopped: bool,
) -> Option<(Evaluation, MgShares)> {
    let n = n.clamp(1, MAX_UNITS);
    let units = &inputs.units[..n];
    let engines = units.iter().filter(|u| !u.engine_fault).count();
    if !(c.clutch_closed && c.engine_on) || engines < 2 {
        return None;
    }
    let j = coupled_unit(inputs, n)?;
    let others_pto: f32 = units
        .iter()
        .enumerate()
        .filter(|(k, u)| *k != j && !u.engine_fault)
        .map(|(_, u)| u.pto_power_w.max(0.0))
        .sum();
    let uj = &units[j];
    let gross = c.p_ice_w - others_pto;
    let traction = gross - uj.pto_power_w;
    if traction < -GEARBOX_SLACK_W || gross > uj.engine_max_power_w.max(0.0) + GEARBOX_SLACK_W {
        return None;
    }
    let mut engine_traction = [0.0f32; MAX_UNITS];
    engine_traction[j] = traction;
    let shares = shares_at(p, c.p_mg_w, &engine_traction, inputs, n, mg_one);
    let equal = c.p_mg_w / n as f32;
    for (k, u) in units.iter().enumerate() {
        let share = match shares {
            MgShares::Moved(x) => x[k].unwrap_or(0.0),
            MgShares::Equal => equal,
            MgShares::Infeasible => return None,
        };
        let through = share + engine_traction[k];
        if through > u.gearbox_max_power_w + GEARBOX_SLACK_W
            || through < u.gearbox_min_power_w - GEARBOX_SLACK_W
        {
            return None;
        }
    }
    let mut e = evaluate_at_shares(model, mg_one, c, &shares);
    let fuel = pma_core::individual::coupled_fuel_w(
        &model.engine,
        &model.engine_idle,
        model.engines,
        1,
        spare_stopped,
        c,
    );
    e.fuel_power_w = fuel.max(0.0);
    e.engines_coupled = 1;
    Some((e, shares))
}

/// The twin of a declutched split with the engines on (`c` with its
/// evaluation `e`, every engine idling with its PTO) with one engine idling
/// and the others stopped (individually operated units, start/stop
/// `halt`/`always`: the PMA runs one engine for a declutched split and
/// keeps only the running engines idling through a braking): the running
/// unit of [`coupled_unit`] (the first engine with none running: a start,
/// which cranks every engine) carries its own PTO, `c.p_ice_w = c.pto_w =
/// P_PTO,j`, at `a_idle·P_PTO,j + b_idle` on the controller's idle Willans
/// line; the MG flows are the split's. `None` for a split that is coupled
/// or has its engines off, or with fewer than two engines. The caller marks
/// the twin as one with the spare stopped (and makes none of a twin).
pub fn one_idling(
    model: &SystemModel,
    inputs: &Inputs,
    n: usize,
    c: &Candidate,
    e: &Evaluation,
) -> Option<(Candidate, Evaluation)> {
    let n = n.clamp(1, MAX_UNITS);
    let units = &inputs.units[..n];
    let engines = units.iter().filter(|u| !u.engine_fault).count();
    if c.clutch_closed || !c.engine_on || engines < 2 {
        return None;
    }
    let j = coupled_unit(inputs, n).or_else(|| units.iter().position(|u| !u.engine_fault))?;
    let pto = units[j].pto_power_w.max(0.0);
    let one = Candidate {
        p_ice_w: pto,
        pto_w: pto,
        ..*c
    };
    let mut e = *e;
    let fuel = model.engine_idle.slope * pto + model.engine_idle.offset_w;
    e.fuel_power_w = fuel.max(0.0);
    Some((one, e))
}

/// Whether candidate `c` with its evaluation `e` is a one-engine split of
/// individually operated units ([`one_engine`]) among the first `n` units
/// of `inputs`.
pub fn is_one_engine(c: &Candidate, e: &Evaluation, inputs: &Inputs, n: usize) -> bool {
    let engines = inputs.units[..n.min(MAX_UNITS)]
        .iter()
        .filter(|u| !u.engine_fault)
        .count();
    c.clutch_closed && c.engine_on && engines > 1 && usize::from(e.engines_coupled) < engines
}

/// The engines' limit at a halt of individually operated units: pma-core's
/// [`pma_core::individual::halt_engine_limit_w`] over the units' shares as
/// [`super::harness::limits`] plans them (a running engine's reported
/// limit, the rated power of one that is off).
pub fn individual_halt_limit_w(p: &ValidParams, units: &[pma_core::signals::UnitInputs]) -> f32 {
    let mut shares = [pma_core::distribution::UnitShare::default(); MAX_UNITS];
    for (s, u) in shares.iter_mut().zip(units) {
        s.engine = !u.engine_fault;
        s.engine_max_w = if u.engine_running {
            u.engine_max_power_w.max(0.0)
        } else {
            p.engine_rated_power_w
        };
        s.pto_w = u.pto_power_w.max(0.0);
        s.mg = !u.mg_fault;
    }
    pma_core::individual::halt_engine_limit_w(
        &shares,
        units.len(),
        power_vector::HALT_GOVERNOR_RESERVE,
    )
}
