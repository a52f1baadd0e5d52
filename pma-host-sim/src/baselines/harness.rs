//! The harness the baselines share with the PMA: the same candidate splits
//! and limits (pma-core's power vector, eq. 22), the same efficiency models
//! (pma-core's `SystemModel`: Willans engine map, MG loss map in both
//! quadrants, battery circuit), the same drive events, gears, recuperation and
//! fault fallback (the wrapped [`pma_core::Pma`]); only the *choice* among the
//! candidates differs ([`super::controller::Chooser`]).
//!
//! Every period the wrapped PMA runs first (it classifies the drive event,
//! selects the gear, recuperates when braking and falls back to its safe mode
//! on faults). During acceleration, cruising and halt the harness then
//! rebuilds the candidate set from the same inputs:
//! * acceleration / cruising: [`power_vector::define`] with `K` grid points
//!   plus the pure-ICE and pure-electric splits, the permissions of Table 3
//!   from [`modes::feasible`] (no charge mode while accelerating, pure
//!   electric only while cruising, start/stop as configured) and the SOC
//!   window with hysteresis; no SOC-control trigger (the baselines manage SOC
//!   through their cost);
//! * halt: normal halt, halt charging at the calibrated halt charging power,
//!   and start/stop (engine off) when configured ([`power_vector::halt`]);
//!
//! evaluates each with [`SystemModel::evaluate`] and lets the chooser pick.
//! Deceleration and safe mode are the PMA's (rule-based in the publication
//! too); a fault flag hands the period to the PMA's fallback, except
//! `DEMAND_INFEASIBLE` (every launch: the request is above the converter and
//! adhesion limits, to which the candidates are cut) and `MG_DERATED` (the
//! limits say so). A chosen split that needs an engine still off or
//! cranking requests the start and meanwhile the chooser picks among the
//! splits without a coupled engine. Units share the demand equally
//! (synchronous units or a shared battery); with one engine removed the
//! engine power goes to the engine that is there and the MG shares are moved
//! between the units where equal shares would overload one unit's gearbox.
//! Individually operated units ([`Topology::Individual`]): every split
//! with the clutches closed that one engine can carry comes a second time
//! with only that engine coupled ([`super::individual::one_engine`]), the
//! others idling declutched with their PTO (start/stop off) or, with
//! start/stop `halt`/`always`, stopped as the PMA stops them (engine off,
//! clutch open, no fuel, their PTO off with them); then the declutched and
//! braking splits with the engines on come a second time with one engine
//! idling and the spare stopped ([`super::individual::one_idling`]). Each
//! unit stays inside its own limits; with a battery per unit the MG shares
//! are [`super::shares::individual_shares`]: no power circulating between
//! the units (a one-engine charging split has the coupled unit's MG
//! generate), the batteries kept together (the fuller battery motors more
//! and brakes less, the PMA's recuperation of a deceleration re-shared the
//! same way, the coupled role to the emptier battery's unit,
//! [`super::individual::coupled_unit`]), and each battery told its own
//! MG's flow ([`super::controller::battery_mg_flows`]).
//! A split that needs a stopped spare while one engine runs starts it
//! ([`start_stopped_engines`]) and meanwhile the running engine carries a
//! split of one engine.

use super::individual::{
    coupled_unit, individual_halt_limit_w, is_one_engine, one_engine, one_idling,
};
use super::shares::{battery_at, evaluate_at_shares, mg_shares, shares_of, MgShares};
use pma_core::distribution;
use pma_core::efficiency::{EngineAtSpeed, MgGroup};
use pma_core::modes::{self, ModeState, SocWindow};
use pma_core::params::{StartStop, Topology, ValidParams};
use pma_core::power_vector::{self, Candidate, Limits, Permissions};
use pma_core::signals::{DriveEvent, FaultFlags, Inputs, Mode, Outputs, MAX_UNITS};
use pma_core::split::{Evaluation, SystemModel};

/// Grid points of the baselines' power vector: the PMA's default `K`.
pub const K: usize = 64;

/// One evaluated candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluated {
    /// The split.
    pub candidate: Candidate,
    /// Its energy flows (fuel power, MG electric, battery terminal/internal power).
    pub evaluation: Evaluation,
    /// The operation mode it realises.
    pub mode: Mode,
    /// Friction-brake power that goes with it, W.
    pub friction_brake_w: f32,
    /// How its MG power is shared over the units ([`mg_shares`]): what
    /// [`apply`] commands, and at which shares its MG electric power is
    /// evaluated (here with the controller's maps, in the DP's model with
    /// the plant's).
    pub mg_shares: MgShares,
    /// Individually operated units with the spare engines stopped
    /// (start/stop `halt`/`always`, [`super::individual`]): the split runs
    /// one engine (coupled, or idling declutched), the others stopped; a
    /// split that is not marked runs every engine.
    pub spare_stopped: bool,
}

/// The candidate set of one period.
#[derive(Clone, Debug, Default)]
pub struct CandidateSet {
    /// Evaluated candidates (at most `K + 3`).
    pub list: Vec<Evaluated>,
    /// The evaluation model of this period.
    pub model: Option<SystemModel>,
    /// MG (gearbox input) speed of the period, rad/s.
    pub mg_speed_radps: f32,
    /// Electric auxiliary power on the DC links, W.
    pub aux_w: f32,
}

/// Checks that the baselines distribute for the topology; every topology
/// of pma-core is taken.
///
/// One engine removed: the candidates are planned without the missing
/// engine ([`planned_inputs`]), a split must fit each unit's own gearbox
/// with the MG shares moved between the units ([`limits`], `mg_shares`), and
/// the MGs' electric power is evaluated at those shares. Individual
/// operation with start/stop off: the one-engine splits (the spare idling
/// declutched) join the candidates ([`super::individual::one_engine`]).
/// Individual operation with start/stop `halt`/`always`: the spare engine
/// is stopped, as the PMA stops it (engine off, clutch open, no fuel, its
/// PTO off with it): the one-engine splits stop it, the declutched splits
/// with the engines on and the braking splits come a second time with one
/// engine idling ([`super::individual::one_idling`]), the controller starts
/// a stopped spare before a split couples it ([`start_stopped_engines`]),
/// and the DP's engine state counts the running engines
/// (`quasi_static::engine_step_individual`).
///
/// # Errors
/// None today; kept so that a topology the baselines cannot distribute for
/// is refused with a reason.
pub fn check_topology(p: &ValidParams) -> anyhow::Result<()> {
    // (exhaustive: a new topology has to be decided on here)
    match p.topology {
        Topology::Synchronous
        | Topology::SharedBattery
        | Topology::OneEngineRemoved
        | Topology::Individual => Ok(()),
    }
}

/// The inputs as the baselines plan with them: with one engine removed
/// (Fig. 3) the last unit has no engine (its engine inputs are ignored, as
/// the PMA does); it is taken as a unit whose engine is out (faulted, not
/// running, no power, no PTO), so every sum and check below leaves it out.
pub fn planned_inputs(p: &ValidParams, inputs: &Inputs) -> Inputs {
    let mut i = *inputs;
    let n = p.units.min(i.units.len());
    if p.topology == Topology::OneEngineRemoved && n > 0 {
        let u = &mut i.units[n - 1];
        u.engine_fault = true;
        u.engine_running = false;
        u.engine_max_power_w = 0.0;
        u.pto_power_w = 0.0;
    }
    i
}

/// Sums of the present limits over the units (eq. 22), the battery-current
/// limits mapped to terminal power through each battery's circuit.
pub fn limits(p: &ValidParams, inputs: &Inputs) -> Limits {
    let n = p.units.min(inputs.units.len());
    let mut l = Limits::default();
    for u in &inputs.units[..n] {
        if !u.engine_fault {
            // As the PMA plans: the present full-load power of a running
            // engine, the rated power of one that is off (it can be started).
            l.ice_max_w += if u.engine_running {
                u.engine_max_power_w.max(0.0)
            } else {
                p.engine_rated_power_w
            };
            l.pto_w += u.pto_power_w.max(0.0);
        }
        if !u.mg_fault {
            l.mg_motor_max_w += u.mg_max_motor_power_w.max(0.0);
            l.mg_generator_max_w += u.mg_max_generator_power_w.max(0.0);
        }
        let (gb_max, gb_min) = (
            u.gearbox_max_power_w.max(0.0),
            u.gearbox_min_power_w.min(0.0),
        );
        // What the unit's gearbox can be asked to carry: its own limit, and
        // no more than its machines that take part put through it (as the
        // PMA aggregates): a unit without engine carries only its MG's
        // power, one without MG only its engine's traction. Summing the
        // bare limits let the other unit's shares overload one gearbox.
        let (cap_max, cap_min) = match (!u.engine_fault, !u.mg_fault) {
            (true, true) => (gb_max, gb_min),
            (false, true) => (
                gb_max.min(u.mg_max_motor_power_w.max(0.0)),
                gb_min.max(-u.mg_max_generator_power_w.max(0.0)),
            ),
            (true, false) => (
                gb_max.min((u.engine_max_power_w - u.pto_power_w).max(0.0)),
                0.0,
            ),
            (false, false) => (0.0, 0.0),
        };
        l.gearbox_max_w += cap_max;
        l.gearbox_min_w += cap_min;
    }
    // Battery terminal-power limits at the current limits (eq. 12). With one
    // battery per synchronous unit every battery carries an equal share, so
    // the weakest battery sets the limit of all (as the PMA plans).
    let nb = p.batteries.min(inputs.batteries.len());
    let (mut dis_min, mut chg_min) = (f32::INFINITY, f32::INFINITY);
    let (mut dis_sum, mut chg_sum) = (0.0f32, 0.0f32);
    for b in &inputs.batteries[..nb] {
        let bat = battery_at(p, b.soc, 1.0);
        l.aux_w += b.aux_power_w.max(0.0);
        let (dis, chg) = if b.connected && !b.fault {
            (
                bat.terminal_power_at_current_w(b.max_discharge_current_a.max(0.0))
                    .max(0.0),
                (-bat.terminal_power_at_current_w(-b.max_charge_current_a.max(0.0))).max(0.0),
            )
        } else {
            (0.0, 0.0)
        };
        dis_min = dis_min.min(dis - b.aux_power_w);
        chg_min = chg_min.min(chg + b.aux_power_w);
        dis_sum += dis - b.aux_power_w;
        chg_sum += chg + b.aux_power_w;
    }
    if nb > 0 {
        // Individually operated units with a battery per unit: the MG shares
        // keep each MG inside its own battery's limits
        // ([`super::shares::individual_shares`]), so the totals are the
        // sums, as the PMA aggregates them (with `n` times the weakest
        // battery a demand the PMA's limits carry went unflagged below it
        // once the batteries drifted apart).
        if p.topology.shared_battery() || super::shares::balances_batteries(p, inputs, n) {
            l.mg_electric_max_w = dis_sum;
            l.mg_electric_min_w = -chg_sum;
        } else {
            l.mg_electric_max_w = nb as f32 * dis_min;
            l.mg_electric_min_w = -(nb as f32) * chg_min;
        }
        if l.mg_electric_min_w > l.mg_electric_max_w {
            l.mg_electric_min_w = l.mg_electric_max_w;
        }
    }
    l
}

/// Mean SOC over the batteries, fraction.
pub fn mean_soc(p: &ValidParams, inputs: &Inputs) -> f32 {
    let nb = p.batteries.clamp(1, inputs.batteries.len());
    inputs.batteries[..nb].iter().map(|b| b.soc).sum::<f32>() / nb as f32
}

/// The evaluation model of this period (pma-core's `SystemModel`).
pub fn system_model(p: &ValidParams, inputs: &Inputs, soc: f32) -> SystemModel {
    let n = p.units.min(inputs.units.len());
    let units = &inputs.units[..n];
    let engines = units.iter().filter(|u| !u.engine_fault).count();
    let mgs = units.iter().filter(|u| !u.mg_fault).count();
    let mg_speed = units.first().map_or(0.0, |u| u.mg_speed_radps);
    SystemModel {
        engine: EngineAtSpeed::new(&p.maps, mg_speed.max(p.engine_idle_speed_radps)),
        engine_idle: EngineAtSpeed::new(&p.maps, p.engine_idle_speed_radps),
        engines,
        mg: MgGroup::new(&p.maps, mg_speed, mgs),
        battery: battery_at(p, soc, p.batteries as f32),
        aux_w: inputs.batteries[..p.batteries.min(inputs.batteries.len())]
            .iter()
            .map(|b| b.aux_power_w.max(0.0))
            .sum(),
        individual: false,
        engine_single_max_w: 0.0,
        spare_engines_stopped: false,
    }
}

/// Builds and evaluates the candidate set of `event` (acceleration, cruising
/// or halt; empty for the other events).
pub fn options(
    p: &ValidParams,
    inputs: &Inputs,
    event: DriveEvent,
    window: &SocWindow,
    k: usize,
) -> CandidateSet {
    options_with(p, inputs, event, window, k, false)
}

/// [`options`], optionally over the whole split range the limits allow:
/// with `full_range` an acceleration gets the splits of cruising (pure
/// electric and charging are not excluded by Table 3's heuristics, only by
/// the limits of eq. 22). The DP uses it: a yardstick for every strategy
/// must not be narrower than any of them (the `rule` baseline, for one,
/// drives pure electric and charges while accelerating).
pub fn options_with(
    p: &ValidParams,
    inputs: &Inputs,
    event: DriveEvent,
    window: &SocWindow,
    k: usize,
    full_range: bool,
) -> CandidateSet {
    let planned = planned_inputs(p, inputs);
    let inputs = &planned;
    if matches!(event, DriveEvent::Acceleration | DriveEvent::Cruising)
        && inputs.traction_power_request_w < 0.0
    {
        return braking(p, inputs, window, full_range);
    }
    let soc = mean_soc(p, inputs);
    let lim = limits(p, inputs);
    let model = system_model(p, inputs, soc);
    let n = p.units.min(inputs.units.len());
    let units = &inputs.units[..n];
    let nb = p.batteries.min(inputs.batteries.len());
    let state = ModeState {
        discharge_ok: window.discharge_ok(),
        charge_ok: window.charge_ok(),
        engine_available: units.iter().any(|u| !u.engine_fault),
        electric_available: units.iter().any(|u| !u.mg_fault)
            && inputs.batteries[..nb]
                .iter()
                .all(|b| b.connected && !b.fault),
        mg_derated: units.iter().any(|u| u.mg_derated),
        start_stop: p.start_stop,
        start_stop_soc_ok: inputs.batteries[..nb]
            .iter()
            .all(|b| b.soc >= p.start_stop_soc_min),
        safe: false,
    };
    let mode_event = if full_range && event == DriveEvent::Acceleration {
        DriveEvent::Cruising
    } else {
        event
    };
    let set = modes::feasible(mode_event, &state);
    let apart = pma_core::individual::spare_engines_stopped(p.topology, p.start_stop);
    let mut out = CandidateSet {
        list: Vec::with_capacity(k + 3),
        model: Some(model),
        mg_speed_radps: units.first().map_or(0.0, |u| u.mg_speed_radps),
        aux_w: model.aux_w,
    };
    let mg_one = MgGroup::new(&p.maps, out.mg_speed_radps, 1);
    let mut push = |c: Candidate, mode: Option<Mode>, shares: MgShares| {
        let e = evaluate_at_shares(&model, &mg_one, &c, &shares);
        let mode =
            mode.unwrap_or_else(|| modes::classify_split(c.clutch_closed, e.battery_terminal_w));
        out.list.push(Evaluated {
            candidate: c,
            evaluation: e,
            mode,
            friction_brake_w: 0.0,
            mg_shares: shares,
            spare_stopped: false,
        });
    };
    match event {
        DriveEvent::Acceleration | DriveEvent::Cruising => {
            let perm = Permissions {
                engine: set.contains(Mode::PureIce),
                discharge: set.contains(Mode::Combined),
                charge: set.contains(Mode::Charge),
                pure_electric: set.contains(Mode::PureElectric),
                // Start/stop while cruising (Table 3): the engines stop in
                // pure electric cruising, never while accelerating (also not
                // over the DP's whole split range: no strategy stops them
                // there, and a start in a launch leaves the MGs alone for
                // the cranking time).
                engine_off_in_pure_electric: p.start_stop == StartStop::Always
                    && state.start_stop_soc_ok
                    && event == DriveEvent::Cruising,
                forced_charge_w: 0.0,
            };
            let pv =
                power_vector::define(inputs.traction_power_request_w, &lim, &perm, &model.mg, k);
            // A coupled engine must carry its demand within the limit it
            // reports at the gearbox input speed (at low speed in first gear
            // that may be below its PTO: then only declutched splits remain).
            let coupled_max_w: f32 = units
                .iter()
                .filter(|u| !u.engine_fault)
                .map(|u| u.engine_max_power_w.max(0.0))
                .sum();
            let all_running = units.iter().all(|u| u.engine_fault || u.engine_running);
            // With unequal units (one engine removed) a split the totals
            // allow may not fit the units' own gearboxes (at a launch in
            // first gear the engine's unit cannot take the whole engine
            // power): such splits are left out, as the plant would cut them.
            // Individually operated units: an engine may report less than
            // the other (one just coupled again, below its anti-stall speed
            // at a launch), so equal engine shares must fit each engine's own
            // limit and each unit's gearbox (the MG shares moved between the
            // units where equal ones would overload one, as the PMA does).
            let individual = p.topology == Topology::Individual;
            let unequal = p.topology == Topology::OneEngineRemoved || individual;
            let (engines, share_max_w) = units
                .iter()
                .filter(|u| !u.engine_fault)
                .fold((0usize, f32::INFINITY), |(k, m), u| {
                    (k + 1, m.min(u.engine_max_power_w.max(0.0)))
                });
            let shares_fit = |c: &Candidate| {
                !individual || engines == 0 || c.p_ice_w / engines as f32 <= share_max_w + 1.0
            };
            for i in 0..pv.len() {
                if let Some(c) = pv.candidate(i) {
                    if !c.clutch_closed
                        || !all_running
                        || (c.p_ice_w <= coupled_max_w + 1.0 && shares_fit(&c))
                    {
                        let shares = shares_of(p, &c, inputs, n, &mg_one);
                        if !unequal || shares != MgShares::Infeasible {
                            push(c, None, shares);
                        }
                    }
                }
            }
            if p.topology == Topology::Individual {
                // The same splits with one engine coupled, the others
                // idling declutched or, with the spare engines stopped,
                // stopped (after the synchronous ones, so that the indices
                // of those stay as they are).
                for i in 0..pv.len() {
                    if let Some(c) = pv.candidate(i) {
                        if let Some((e, shares)) =
                            one_engine(p, &model, &mg_one, inputs, n, &c, apart)
                        {
                            out.list.push(Evaluated {
                                candidate: c,
                                evaluation: e,
                                mode: modes::classify_split(c.clutch_closed, e.battery_terminal_w),
                                friction_brake_w: 0.0,
                                mg_shares: shares,
                                spare_stopped: apart,
                            });
                        }
                    }
                }
                if apart {
                    // declutched with the engines on: one engine idling,
                    // the spare stopped, as the PMA runs it
                    let idling: Vec<Evaluated> = out
                        .list
                        .iter()
                        .filter_map(|o| idling_twin(&model, inputs, n, o))
                        .collect();
                    out.list.extend(idling);
                }
            }
        }
        DriveEvent::Halt => {
            let electric = state.electric_available;
            // In neutral each MG generates with its own engine only: with
            // individually operated units the engines' limit is equal MG
            // shares of the weakest unit, as the PMA plans it
            // ([`pma_core::individual::halt_engine_limit_w`]).
            let lim = if p.topology == Topology::Individual {
                Limits {
                    ice_max_w: individual_halt_limit_w(p, units),
                    ..lim
                }
            } else {
                lim
            };
            if set.contains(Mode::NormalHalt) {
                let c = power_vector::halt(&lim, 0.0, electric, &model.mg);
                push(c, Some(Mode::NormalHalt), mg_shares(&c, inputs, n));
            }
            if set.contains(Mode::HaltCharge) {
                let c = power_vector::halt(&lim, p.halt_charge_power_w, electric, &model.mg);
                push(c, Some(Mode::HaltCharge), mg_shares(&c, inputs, n));
            }
            if set.contains(Mode::StartStop) {
                let c = Candidate {
                    p_ice_w: 0.0,
                    p_mg_w: 0.0,
                    pto_w: 0.0,
                    clutch_closed: false,
                    engine_on: false,
                };
                push(c, Some(Mode::StartStop), mg_shares(&c, inputs, n));
            }
        }
        DriveEvent::Deceleration => {}
    }
    out
}

/// Braking (a negative request): the PMA's rule-based recuperation
/// ([`power_vector::recuperation`]: clutch open, engines idling, the MGs
/// brake within their and the battery's limits, the friction brakes take
/// the rest), with charging as the SOC window allows. With `both`, also the
/// same with charging forbidden (the MGs brake only for the auxiliaries), so
/// that the DP may keep SOC below SOC_max.
///
/// The baselines use it for every negative request, also the light braking
/// the PMA's drive-event hysteresis still calls cruising (where the PMA
/// sends the request to the friction brakes).
pub fn braking(p: &ValidParams, inputs: &Inputs, window: &SocWindow, both: bool) -> CandidateSet {
    let planned = planned_inputs(p, inputs);
    let inputs = &planned;
    let soc = mean_soc(p, inputs);
    let lim = limits(p, inputs);
    let model = system_model(p, inputs, soc);
    let n = p.units.min(inputs.units.len());
    let nb = p.batteries.min(inputs.batteries.len());
    let electric = inputs.units[..n].iter().any(|u| !u.mg_fault)
        && inputs.batteries[..nb]
            .iter()
            .all(|b| b.connected && !b.fault);
    let engine_on = inputs.units[..n]
        .iter()
        .any(|u| !u.engine_fault && u.engine_running)
        || p.start_stop != StartStop::Always;
    let mg_one = MgGroup::new(
        &p.maps,
        inputs.units.first().map_or(0.0, |u| u.mg_speed_radps),
        1,
    );
    let mut list = Vec::with_capacity(4);
    let options: &[bool] = if both {
        &[true, false]
    } else {
        &[window.charge_ok()]
    };
    for &charge_ok in options {
        let (c, friction) = power_vector::recuperation(
            inputs.traction_power_request_w,
            &lim,
            charge_ok,
            electric,
            engine_on,
            &model.mg,
        );
        let shares = shares_of(p, &c, inputs, n, &mg_one);
        list.push(Evaluated {
            candidate: c,
            evaluation: evaluate_at_shares(&model, &mg_one, &c, &shares),
            mode: Mode::Recuperation,
            friction_brake_w: friction,
            mg_shares: shares,
            spare_stopped: false,
        });
    }
    if pma_core::individual::spare_engines_stopped(p.topology, p.start_stop) {
        // individually operated units with the spare stopped: the same
        // braking with one engine idling (the others stopped)
        let idling: Vec<Evaluated> = list
            .iter()
            .filter_map(|o| idling_twin(&model, inputs, n, o))
            .collect();
        list.extend(idling);
    }
    CandidateSet {
        list,
        model: Some(model),
        mg_speed_radps: inputs.units.first().map_or(0.0, |u| u.mg_speed_radps),
        aux_w: model.aux_w,
    }
}

/// Braking with start/stop while cruising as the DP plans and replays it
/// ([`super::controller::Chooser::chooses_braking`]): the rule-based recuperation of [`braking`]
/// with the engines stopped and, with `running`, also with them idling on.
/// `window`: `None` plans with and without charging (so that a braking
/// stage near SOC_max stays feasible), `Some` charges as the window allows,
/// as the PMA's recuperation does (the replay: the choice is then only the
/// engines'). A chosen engine-off split stops the running engines
/// ([`apply`]), as pma-route's `stop-in-braking` does; no braking split
/// starts one.
pub fn braking_engine_choice(
    p: &ValidParams,
    inputs: &Inputs,
    running: bool,
    window: Option<&SocWindow>,
) -> CandidateSet {
    let open = SocWindow::new(0.0, 1.0, 0.0);
    let (window, both) = match window {
        Some(w) => (w, false),
        None => (&open, true),
    };
    let with_engines = |on: bool| {
        let mut i = *inputs;
        for u in &mut i.units {
            u.engine_running = on;
        }
        i
    };
    let mut set = braking(p, &with_engines(false), window, both);
    if running {
        let on = braking(p, &with_engines(true), window, both);
        set.list.splice(0..0, on.list);
    }
    set
}

/// Writes the chosen option into the PMA's outputs (equal shares: of the
/// engine power over the units whose engine takes part in `inputs`, the
/// planned inputs of [`planned_inputs`], of the MG power over all units;
/// gear, drive event and fault flags stay the PMA's).
pub fn apply(out: &mut Outputs, o: &Evaluated, inputs: &Inputs, units: usize) {
    let n = units.clamp(1, out.units.len()).min(inputs.units.len());
    let inv = 1.0 / n as f32;
    let engines = inputs.units[..n].iter().filter(|u| !u.engine_fault).count();
    let inv_engines = if engines > 0 {
        1.0 / engines as f32
    } else {
        0.0
    };
    let c = &o.candidate;
    if is_one_engine(&o.candidate, &o.evaluation, inputs, n) {
        if let Some(j) = coupled_unit(inputs, n) {
            // One engine coupled (individual operation, [`one_engine`]): it
            // carries the engine power less the others' PTO, the others
            // idle declutched with their own PTO; the MG shares the
            // split's ([`one_engine`] moves them off the equal ones where
            // these would circulate power between the units).
            let others_pto: f32 = inputs.units[..n]
                .iter()
                .enumerate()
                .filter(|(k, i)| *k != j && !i.engine_fault)
                .map(|(_, i)| i.pto_power_w.max(0.0))
                .sum();
            for (k, (u, i)) in out.units[..n]
                .iter_mut()
                .zip(&inputs.units[..n])
                .enumerate()
            {
                let engine = !i.engine_fault;
                // (with the spare stopped the others are off, their PTO
                // with them)
                let spare_on = !o.spare_stopped;
                u.engine_power_w = match (engine, k == j) {
                    (false, _) => 0.0,
                    (true, true) => c.p_ice_w - others_pto,
                    (true, false) if spare_on => i.pto_power_w.max(0.0),
                    (true, false) => 0.0,
                };
                u.mg_power_w = match o.mg_shares {
                    MgShares::Moved(x) => x[k].unwrap_or(c.p_mg_w * inv),
                    _ => c.p_mg_w * inv,
                };
                u.engine_on = engine && (k == j || spare_on);
                u.clutch_closed = engine && k == j;
            }
            finish(out, o);
            return;
        }
    }
    for (k, (u, i)) in out.units[..n]
        .iter_mut()
        .zip(&inputs.units[..n])
        .enumerate()
    {
        let engine = !i.engine_fault;
        u.engine_power_w = if engine { c.p_ice_w * inv_engines } else { 0.0 };
        u.mg_power_w = match o.mg_shares {
            MgShares::Moved(x) => x[k].unwrap_or(c.p_mg_w * inv),
            _ => c.p_mg_w * inv,
        };
        u.engine_on = engine && c.engine_on;
        u.clutch_closed = c.clutch_closed;
    }
    if o.spare_stopped && c.engine_on && !c.clutch_closed {
        // One engine idling declutched ([`super::individual::one_idling`]):
        // the running one, the others stopped. With none running the
        // split is a start: every engine is commanded on, as the DP's
        // engine state has it (a start cranks every engine).
        if let Some(j) = coupled_unit(inputs, n) {
            for (k, u) in out.units[..n].iter_mut().enumerate() {
                u.engine_on = u.engine_on && k == j;
                u.engine_power_w = if k == j { c.p_ice_w } else { 0.0 };
            }
        }
    }
    if o.mg_shares == MgShares::Infeasible {
        // No shares fit: the PMA's last guard cuts each unit into its
        // gearbox limits, MG first, and the demand is flagged infeasible,
        // as the PMA does.
        let mut free = [false; MAX_UNITS];
        for (f, i) in free.iter_mut().zip(&inputs.units[..n]) {
            *f = !i.mg_fault;
        }
        if distribution::enforce_gearbox_limits(&mut out.units, &inputs.units, &free, n) {
            out.faults.insert(FaultFlags::DEMAND_INFEASIBLE);
        }
    }
    finish(out, o);
}

/// Commands every engine of the first `n` units of the planned `inputs`
/// that is stopped or cranking (not faulted, not running) on, declutched,
/// without power: the start of a stopped spare (individually operated
/// units, [`Evaluated::spare_stopped`]) while the running engine carries
/// the split [`apply`] wrote. The plant cranks it for its start time (no
/// fuel, no torque), then it idles; it may be coupled once it runs.
pub fn start_stopped_engines(out: &mut Outputs, inputs: &Inputs, n: usize) {
    let n = n.min(out.units.len()).min(inputs.units.len());
    for (u, i) in out.units[..n].iter_mut().zip(&inputs.units[..n]) {
        if !i.engine_fault && !i.engine_running && !u.engine_on {
            u.engine_on = true;
            u.clutch_closed = false;
            u.engine_power_w = 0.0;
        }
    }
}

/// The twin of `o` with one engine idling and the spare stopped
/// ([`super::individual::one_idling`]); none of a twin.
fn idling_twin(model: &SystemModel, inputs: &Inputs, n: usize, o: &Evaluated) -> Option<Evaluated> {
    if o.spare_stopped {
        return None;
    }
    let (candidate, evaluation) = one_idling(model, inputs, n, &o.candidate, &o.evaluation)?;
    Some(Evaluated {
        candidate,
        evaluation,
        spare_stopped: true,
        ..*o
    })
}

/// The rest of [`apply`]: friction brake, demand, mode and diagnostics.
fn finish(out: &mut Outputs, o: &Evaluated) {
    out.friction_brake_power_w = o.friction_brake_w;
    out.propelling_demand_w = o.candidate.p_d_w();
    out.mode = o.mode;
    out.diagnostics.psi = o.candidate.psi();
    out.diagnostics.candidates = 0;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::controller::Chooser;
    use crate::baselines::shares::{mg_shares, MgShares};
    use pma_core::signals::UnitInputs;

    /// Two units, the second without engine (one engine removed, planned
    /// inputs), in first gear: each gearbox takes 180 kW.
    fn one_engine_in_first_gear() -> Inputs {
        let mut i = Inputs::default();
        let u = UnitInputs {
            gearbox_max_power_w: 180e3,
            gearbox_min_power_w: -250e3,
            mg_max_motor_power_w: 300e3,
            mg_max_generator_power_w: 300e3,
            ..UnitInputs::default()
        };
        i.units[0] = UnitInputs {
            engine_running: true,
            engine_max_power_w: 390e3,
            pto_power_w: 15e3,
            ..u
        };
        i.units[1] = UnitInputs {
            engine_fault: true,
            ..u
        };
        i
    }

    fn split(p_ice_w: f32, p_mg_w: f32, clutch_closed: bool) -> Candidate {
        Candidate {
            p_ice_w,
            p_mg_w,
            pto_w: 15e3,
            clutch_closed,
            engine_on: true,
        }
    }

    fn moved(s: MgShares) -> [f32; 2] {
        match s {
            MgShares::Moved(x) => [x[0].unwrap(), x[1].unwrap()],
            other => panic!("not moved: {other:?}"),
        }
    }

    #[test]
    fn mg_shares_move_the_mg_power_to_the_unit_without_engine() {
        let i = one_engine_in_first_gear();
        // engine 300 kW through unit 0: 285 kW of traction there, 105 kW
        // over its 180 kW; the MG total 60 kW. By hand: unit 0's MG at
        // most 180 − 285 = −105 kW, unit 1's within [−250, 180] kW; equal
        // offsets from the equal shares 30/30 kW: −105 and +165 kW.
        let x = moved(mg_shares(&split(300e3, 60e3, true), &i, 2));
        assert!((x[0] + 105e3).abs() < 1.0, "{x:?}");
        assert!((x[1] - 165e3).abs() < 1.0, "{x:?}");
        // inside both gearboxes: the equal shares
        assert_eq!(mg_shares(&split(100e3, 60e3, true), &i, 2), MgShares::Equal);
        // declutched: no engine traction, equal shares
        assert_eq!(
            mg_shares(&split(300e3, 60e3, false), &i, 2),
            MgShares::Equal
        );
        // 390 − 15 = 375 kW through unit 0: its MG at most −195 kW, unit
        // 1's at most 180 kW, so the MGs together at most −15 kW
        assert_eq!(
            mg_shares(&split(390e3, 200e3, true), &i, 2),
            MgShares::Infeasible
        );
        assert!(matches!(
            mg_shares(&split(390e3, -15e3 - 10.0, true), &i, 2),
            MgShares::Moved(_)
        ));
    }

    /// `one_engine_in_first_gear` in a locked gear (5th), 700 kW per gearbox.
    fn one_engine_in_fifth_gear() -> Inputs {
        let mut i = one_engine_in_first_gear();
        for u in &mut i.units[..2] {
            u.gear = 5;
            u.gearbox_max_power_w = 700e3;
            u.gearbox_min_power_w = -700e3;
        }
        i
    }

    #[test]
    fn no_power_circulates_between_the_units() {
        let i = one_engine_in_fifth_gear();
        // engine 150 kW with 15 kW PTO: 135 kW of traction on unit 0; the
        // MGs −60 kW. Equal shares (−30/−30 kW) drive unit 0's gearbox with
        // 105 kW and brake unit 1's with 30 kW, which passes both
        // drivelines. By hand: unit 1's MG at 0, unit 0's at −60 kW (75 kW
        // through unit 0, nothing through unit 1).
        let x = moved(mg_shares(&split(150e3, -60e3, true), &i, 2));
        assert!((x[0] + 60e3).abs() < 1.0 && x[1].abs() < 1.0, "{x:?}");
        // discharging or declutched: every gearbox drives, equal shares
        assert_eq!(mg_shares(&split(150e3, 60e3, true), &i, 2), MgShares::Equal);
        assert_eq!(
            mg_shares(&split(15e3, -60e3, false), &i, 2),
            MgShares::Equal
        );
        // 375 kW of traction, −350 kW of MG: unit 0's MG generates at most
        // 300 kW, so unit 1's must brake: the equal shares stay
        assert_eq!(
            mg_shares(&split(390e3, -350e3, true), &i, 2),
            MgShares::Equal
        );
        // an engine on both units: equal shares, as before
        let mut two = i;
        two.units[1] = two.units[0];
        assert_eq!(
            mg_shares(&split(300e3, -60e3, true), &two, 2),
            MgShares::Equal
        );
    }

    #[test]
    fn in_first_gear_both_converters_take_equal_shares() {
        let mut i = one_engine_in_first_gear();
        for u in &mut i.units[..2] {
            u.gear = 1;
        }
        // engine 300 kW (285 kW of traction) and 60 kW of MG: 345 kW, by
        // hand 172.5 kW through each converter: unit 0's MG −112.5 kW, unit
        // 1's +172.5 kW (inside 180 kW and the MGs' 300 kW)
        let x = moved(mg_shares(&split(300e3, 60e3, true), &i, 2));
        assert!((x[0] + 112.5e3).abs() < 1.0, "{x:?}");
        assert!((x[1] - 172.5e3).abs() < 1.0, "{x:?}");
        // 100 kW (85 kW of traction) and 60 kW: 72.5 kW each
        let x = moved(mg_shares(&split(100e3, 60e3, true), &i, 2));
        assert!(
            (x[0] + 12.5e3).abs() < 1.0 && (x[1] - 72.5e3).abs() < 1.0,
            "{x:?}"
        );
        // declutched, or an engine on both units: equal shares
        assert_eq!(
            mg_shares(&split(300e3, 60e3, false), &i, 2),
            MgShares::Equal
        );
        let mut two = i;
        two.units[1] = two.units[0];
        assert_eq!(
            mg_shares(&split(200e3, 60e3, true), &two, 2),
            MgShares::Equal
        );
    }

    #[test]
    fn at_a_halt_the_engine_unit_takes_all_the_mg_power() {
        // In neutral both gearboxes take nothing: the engine (PTO 15 kW)
        // drives unit 0's MG, which generates 40 kW; unit 1's MG has
        // nothing to turn it. Equal shares (−20/−20 kW) would leave unit
        // 0's engine 20 kW with nowhere to go.
        let mut i = one_engine_in_first_gear();
        for u in &mut i.units[..2] {
            u.gearbox_max_power_w = 0.0;
            u.gearbox_min_power_w = 0.0;
        }
        let x = moved(mg_shares(&split(55e3, -40e3, true), &i, 2));
        assert_eq!(x, [-40e3, 0.0]);
        // priced at those shares: one MG at −40 kW, not two at −20 kW
        let p = pma_core::params::Params::default().validate().unwrap();
        let w = 600.0 * core::f32::consts::PI / 30.0;
        let group = MgGroup::new(&p.maps, w, 2);
        let one = MgGroup::new(&p.maps, w, 1);
        let model = SystemModel {
            mg: group,
            ..system_model(&p, &i, 0.5)
        };
        let c = split(55e3, -40e3, true);
        let e = evaluate_at_shares(&model, &one, &c, &mg_shares(&c, &i, 2));
        let by_hand = one.electric_power_w(-40e3) + one.electric_power_w(0.0);
        assert_eq!(e.mg_electric_w, by_hand);
        assert_ne!(e.mg_electric_w, group.electric_power_w(-40e3));
    }

    #[test]
    fn apply_cuts_into_the_gearbox_when_no_shares_fit() {
        let i = one_engine_in_first_gear();
        let mut out = Outputs::default();
        out.units[0].gear_request = 1;
        out.units[1].gear_request = 1;
        let c = Candidate {
            p_ice_w: 390e3,
            p_mg_w: 200e3,
            pto_w: 15e3,
            clutch_closed: true,
            engine_on: true,
        };
        let e = Evaluated {
            candidate: c,
            evaluation: Evaluation {
                fuel_power_w: 0.0,
                mg_electric_w: 0.0,
                battery_terminal_w: 0.0,
                battery_internal_w: 0.0,
                engines_coupled: 1,
            },
            mode: Mode::Combined,
            friction_brake_w: 0.0,
            mg_shares: mg_shares(&c, &i, 2),
            spare_stopped: false,
        };
        apply(&mut out, &e, &i, 2);
        assert!(out.faults.contains(FaultFlags::DEMAND_INFEASIBLE));
        for k in 0..2 {
            let u = &out.units[k];
            let engine = if u.clutch_closed && k == 0 {
                u.engine_power_w - 15e3
            } else {
                0.0
            };
            assert!(engine + u.mg_power_w <= 180e3 + 1.0, "unit {k}: {u:?}");
        }
        assert_eq!(out.units[1].engine_power_w, 0.0);
    }

    /// Two running VT642 units cruising at 1200 min⁻¹ (node 6 of the
    /// engine map's speed axis), 10 kW of PTO each; unit 0 coupled reports
    /// 390 kW, unit 1 declutched at idle 150 kW.
    fn individual_cruising() -> (ValidParams, Inputs) {
        use pma_core::signals::BatteryInputs;
        let mut p = pma_core::params::Params::vt642();
        p.topology = Topology::Individual;
        let p = p.validate().unwrap();
        let w = 125.663_7;
        let mut x = Inputs {
            traction_power_request_w: 360e3,
            vehicle_speed_mps: 20.0,
            ..Inputs::default()
        };
        for (k, u) in x.units.iter_mut().take(2).enumerate() {
            *u = UnitInputs {
                engine_speed_radps: w,
                mg_speed_radps: w,
                engine_running: true,
                engine_max_power_w: if k == 0 { 390e3 } else { 150e3 },
                pto_power_w: 10e3,
                mg_max_motor_power_w: 300e3,
                mg_max_generator_power_w: 300e3,
                mg_temperature_k: 330.0,
                gearbox_max_power_w: 700e3,
                gearbox_min_power_w: -700e3,
                gear: 5,
                clutch_closed: true,
                ..UnitInputs::default()
            };
        }
        for b in x.batteries.iter_mut().take(2) {
            *b = BatteryInputs {
                soc: 0.55,
                voltage_v: 670.0,
                max_discharge_current_a: 300.0,
                max_charge_current_a: 300.0,
                connected: true,
                aux_power_w: 15e3,
                ..BatteryInputs::default()
            };
        }
        (p, x)
    }

    /// The one-engine split by hand: P_ICE = 320 kW with 20 kW of PTO,
    /// P_MG = 60 kW. Unit 0 (the larger limit) couples and carries
    /// 320 − 10 = 310 kW gross, 300 kW of traction; unit 1 idles declutched
    /// with its 10 kW PTO; each MG 30 kW: unit 0's gearbox takes 330 kW,
    /// unit 1's 30 kW. Fuel on the controller's Willans lines (node 6:
    /// k = 280.23007 W/(N·m), b = 21,150 W, a = k/125.6637 = 2.22999; idle:
    /// a_idle = 147.02654/62.831852 = 2.34002, b_idle = 10,000 W): the sum
    /// of a·310 kW, 21.15 kW, a_idle·10 kW and 10 kW, i.e. 691.297 +
    /// 21.150 + 33.400 = 745.847 kW, against two engines coupled, a·320 kW
    /// plus 2·21.15 kW = 755.897 kW. Limits: unit 0's gearbox at 320 kW (330 kW needed), its
    /// engine at 305 kW (310 kW needed), unit 1's gearbox at 20 kW (30 kW
    /// of MG), a candidate below the others' PTO plus its own (15 kW: the
    /// coupled engine would be dragged) and one beyond one engine (420 kW)
    /// have no one-engine twin.
    #[test]
    fn one_engine_split_by_hand() {
        let (p, x) = individual_cruising();
        let model = system_model(&p, &x, 0.55);
        let c = Candidate {
            p_ice_w: 320e3,
            p_mg_w: 60e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        assert_eq!(coupled_unit(&x, 2), Some(0));
        let mg_one = MgGroup::new(&p.maps, x.units[0].mg_speed_radps, 1);
        let (e, shares) =
            one_engine(&p, &model, &mg_one, &x, 2, &c, false).expect("one engine carries 310 kW");
        // motoring: both gearboxes drive, the batteries at one SOC: the MGs
        // keep equal shares
        let x01 = moved(shares);
        assert!((x01[0] - 30e3).abs() < 1.0 && (x01[1] - 30e3).abs() < 1.0);
        assert_eq!(e.engines_coupled, 1);
        assert!((e.fuel_power_w - 745_847.0).abs() < 10.0, "{e:?}");
        let two = model.evaluate(&c);
        assert!((two.fuel_power_w - 755_897.0).abs() < 10.0, "{two:?}");
        // the same electric flows: the MGs keep equal shares
        assert!((e.battery_terminal_w - two.battery_terminal_w).abs() < 1.0);
        let o = Evaluated {
            candidate: c,
            evaluation: e,
            mode: Mode::Combined,
            friction_brake_w: 0.0,
            mg_shares: shares,
            spare_stopped: false,
        };
        assert!(is_one_engine(&o.candidate, &o.evaluation, &x, 2));
        let mut out = Outputs::default();
        apply(&mut out, &o, &x, 2);
        let (u0, u1) = (out.units[0], out.units[1]);
        assert_eq!(
            (u0.engine_power_w, u0.clutch_closed, u0.engine_on),
            (310e3, true, true)
        );
        assert_eq!(
            (u1.engine_power_w, u1.clutch_closed, u1.engine_on),
            (10e3, false, true)
        );
        assert_eq!((u0.mg_power_w, u1.mg_power_w), (30e3, 30e3));
        assert!(!out.faults.contains(FaultFlags::DEMAND_INFEASIBLE));
        // the totals are the candidate's
        assert_eq!(u0.engine_power_w + u1.engine_power_w, c.p_ice_w);
        // the synchronous split of the same candidate: equal engine shares
        let sync = Evaluated {
            evaluation: two,
            ..o
        };
        assert!(!is_one_engine(&sync.candidate, &sync.evaluation, &x, 2));
        let mut out = Outputs::default();
        apply(&mut out, &sync, &x, 2);
        assert_eq!(out.units[0].engine_power_w, 160e3);
        assert!(out.units[1].clutch_closed);
        // each limit on its own: a gearbox too small for its equal share
        // moves the MG power to the other unit (unit 0 at 320 kW: 20 and
        // 40 kW; unit 1 at 20 kW: 40 and 20 kW), both too small for the
        // 360 kW together leave no twin, nor does the engine's own limit
        let mut y = x;
        y.units[0].gearbox_max_power_w = 320e3;
        let (_, s) = one_engine(&p, &model, &mg_one, &y, 2, &c, false).expect("moved");
        let s = moved(s);
        assert!(
            (s[0] - 20e3).abs() < 1.0 && (s[1] - 40e3).abs() < 1.0,
            "{s:?}"
        );
        y.units[1].gearbox_max_power_w = 20e3;
        assert!(one_engine(&p, &model, &mg_one, &y, 2, &c, false).is_none());
        let mut y = x;
        y.units[0].engine_max_power_w = 305e3;
        assert!(one_engine(&p, &model, &mg_one, &y, 2, &c, false).is_none());
        let mut y = x;
        y.units[1].gearbox_max_power_w = 20e3;
        let (_, s) = one_engine(&p, &model, &mg_one, &y, 2, &c, false).expect("moved");
        let s = moved(s);
        assert!(
            (s[0] - 40e3).abs() < 1.0 && (s[1] - 20e3).abs() < 1.0,
            "{s:?}"
        );
        let low = Candidate { p_ice_w: 15e3, ..c };
        assert!(one_engine(&p, &model, &mg_one, &x, 2, &low, false).is_none());
        let big = Candidate {
            p_ice_w: 420e3,
            ..c
        };
        assert!(one_engine(&p, &model, &mg_one, &x, 2, &big, false).is_none());
        // declutched splits have no twin
        let open = Candidate {
            clutch_closed: false,
            ..c
        };
        assert!(one_engine(&p, &model, &mg_one, &x, 2, &open, false).is_none());
        // the engine that is running couples, not the one stopped
        let mut y = x;
        y.units[0].engine_running = false;
        assert_eq!(coupled_unit(&y, 2), Some(1));
    }

    /// A charging split with one engine coupled (`individual_cruising`,
    /// 20 kW of PTO): P_ICE = 320 kW, P_MG = −100 kW. Unit 0 couples,
    /// 310 kW gross, 300 kW of traction. Equal MG shares (−50 kW each)
    /// would make unit 1's gearbox brake the wheels with 50 kW while unit
    /// 0's drives them with 250 kW: power circulating through the rails.
    /// The shares are moved so that both gearbox inputs keep the total's
    /// sign (+200 kW): unit 0's MG generates all −100 kW, unit 1's takes 0.
    /// `apply` commands them, and each battery is told its own unit's MG
    /// (battery 0 the −100 kW machine's electric power, battery 1 the
    /// idle one's), which sum to the evaluation's. With the batteries at
    /// SOC 0.56 and 0.54 a motoring split of both engines (P_MG = +60 kW)
    /// shares 30 ± 30·50·0.01 = 45 and 15 kW (the fuller battery motors
    /// more); the charging split cannot balance by its shares (the
    /// declutched unit's MG cannot generate without braking the wheels), so
    /// the coupled role goes to the emptier battery's unit (2 points apart,
    /// more than `SWAP_SOC_SPREAD`), which keeps it within the spread.
    #[test]
    fn one_engine_charging_circulates_no_power_and_batteries_see_their_own_mg() {
        let (p, x) = individual_cruising();
        let model = system_model(&p, &x, 0.55);
        let mg_one = MgGroup::new(&p.maps, x.units[0].mg_speed_radps, 1);
        let c = Candidate {
            p_ice_w: 320e3,
            p_mg_w: -100e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let (e, shares) = one_engine(&p, &model, &mg_one, &x, 2, &c, false).expect("fits");
        let x01 = moved(shares);
        assert!((x01[0] + 100e3).abs() < 1.0, "{x01:?}");
        assert!(x01[1].abs() < 1.0, "{x01:?}");
        let o = Evaluated {
            candidate: c,
            evaluation: e,
            mode: Mode::Charge,
            friction_brake_w: 0.0,
            mg_shares: shares,
            spare_stopped: false,
        };
        let mut out = Outputs::default();
        apply(&mut out, &o, &x, 2);
        assert!((out.units[0].mg_power_w + 100e3).abs() < 1.0);
        assert!(out.units[1].mg_power_w.abs() < 1.0);
        assert_eq!(out.units[0].engine_power_w, 310e3);
        let flows = crate::baselines::controller::battery_mg_flows(&p, &x, &o);
        let (f0, f1) = (
            mg_one.electric_power_w(-100e3),
            mg_one.electric_power_w(0.0),
        );
        assert_eq!((flows[0], flows[1]), (f0, f1));
        assert!((flows[0] + flows[1] - e.mg_electric_w).abs() < 1.0);
        // the equal shares would have told each battery half
        assert!((flows[0] - e.mg_electric_w / 2.0).abs() > 40e3);
        // batteries apart: the fuller one motors more
        let mut y = x;
        y.units[1].engine_max_power_w = 390e3;
        y.batteries[0].soc = 0.56;
        y.batteries[1].soc = 0.54;
        let both = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 60e3,
            ..c
        };
        let b = moved(shares_of(&p, &both, &y, 2, &mg_one));
        assert!(
            (b[0] - 45e3).abs() < 1.0 && (b[1] - 15e3).abs() < 1.0,
            "{b:?}"
        );
        // the charging split: the coupled unit's battery (0) is 2 points
        // above the other's, more than SWAP_SOC_SPREAD: unit 1's engine
        // couples and its MG generates, unit 0's declutches and takes none
        assert_eq!(coupled_unit(&y, 2), Some(1));
        let (e1, sh) = one_engine(&p, &model, &mg_one, &y, 2, &c, false).expect("fits");
        let s = moved(sh);
        assert!(s[0].abs() < 1.0 && (s[1] + 100e3).abs() < 1.0, "{s:?}");
        let mut out = Outputs::default();
        let o1 = Evaluated {
            evaluation: e1,
            mg_shares: sh,
            ..o
        };
        apply(&mut out, &o1, &y, 2);
        assert!(out.units[1].clutch_closed && !out.units[0].clutch_closed);
        assert_eq!(out.units[1].engine_power_w, 310e3);
        // within the spread (0.9 points, unit 0 coupled now) the role stays
        let mut z = y;
        z.units[1].clutch_closed = false;
        z.batteries[0].soc = 0.5545;
        z.batteries[1].soc = 0.5455;
        assert_eq!(coupled_unit(&z, 2), Some(0));
        z.units[0].clutch_closed = false;
        z.units[1].clutch_closed = true;
        assert_eq!(coupled_unit(&z, 2), Some(1));
        // synchronous units keep the equal shares
        let mut ps = *p.params();
        ps.topology = Topology::Synchronous;
        let ps = ps.validate().unwrap();
        assert_eq!(shares_of(&ps, &both, &y, 2, &mg_one), MgShares::Equal);
    }

    /// The candidate set of individual operation, both engines reporting
    /// 390 kW: the synchronous splits as they are (their MG power priced
    /// unit by unit, equal shares here: the same within 0.01 %), then the
    /// one-engine twins of the clutch-closed splits that fit one engine
    /// (390 kW) and each unit's limits (motoring at equal MG shares,
    /// charging with the coupled unit's MG alone); the ECMS over it takes a twin where
    /// one engine carries the load (fuel by the Willans lines above: one
    /// engine coupled is cheaper here by `b − a_idle·P_PTO − b_idle` = 21.15
    /// − 33.40 + a·10 kW ≈ 10 kW). With unit 1's engine at 150 kW the
    /// synchronous clutch-closed splits keep equal engine shares within
    /// 150 kW each.
    #[test]
    fn individual_candidates_are_the_synchronous_ones_and_their_twins() {
        let (p, mut x) = individual_cruising();
        x.units[1].engine_max_power_w = 390e3;
        let window = SocWindow::new(0.3, 0.8, 0.02);
        let mut ps = *p.params();
        ps.topology = Topology::Synchronous;
        let ps = ps.validate().unwrap();
        let sync = options(&ps, &x, DriveEvent::Cruising, &window, K);
        let ind = options(&p, &x, DriveEvent::Cruising, &window, K);
        for (a, b) in ind.list.iter().zip(&sync.list) {
            assert_eq!(a.candidate, b.candidate);
            assert_eq!(a.evaluation.fuel_power_w, b.evaluation.fuel_power_w);
            let (pa, pb) = (
                a.evaluation.battery_terminal_w,
                b.evaluation.battery_terminal_w,
            );
            assert!((pa - pb).abs() <= 1e-4 * pb.abs() + 1.0, "{a:?} {b:?}");
        }
        let twins = &ind.list[sync.list.len()..];
        assert!(!twins.is_empty());
        let fit = sync
            .list
            .iter()
            .filter(|o| {
                let c = &o.candidate;
                c.clutch_closed && c.p_ice_w - 10e3 <= 390e3 + 1.0 && c.p_ice_w - 20e3 >= -1.0
            })
            .count();
        assert_eq!(twins.len(), fit);
        for t in twins {
            assert_eq!(t.evaluation.engines_coupled, 1);
            assert!(t.candidate.clutch_closed && t.candidate.engine_on);
            let twin_of = sync
                .list
                .iter()
                .find(|o| o.candidate == t.candidate)
                .unwrap();
            assert!(t.evaluation.fuel_power_w < twin_of.evaluation.fuel_power_w);
            // motoring: the twin's MG shares are the equal ones; charging:
            // the coupled unit's MG generates it all (no circulation), the
            // other's takes none
            let x = moved(t.mg_shares);
            if t.candidate.p_mg_w >= 0.0 {
                assert!((x[0] - x[1]).abs() < 1.0, "{t:?}");
                let (a, b) = (
                    t.evaluation.battery_terminal_w,
                    twin_of.evaluation.battery_terminal_w,
                );
                assert!((a - b).abs() <= 1e-4 * b.abs() + 1.0, "{t:?}");
            } else {
                assert!((x[0] - t.candidate.p_mg_w).abs() < 1.0, "{t:?}");
                assert!(x[1].abs() < 1.0, "{t:?}");
            }
        }
        // unit 1's engine reports 150 kW: no synchronous split gives it more
        let mut y = x;
        y.units[1].engine_max_power_w = 150e3;
        let weak = options(&p, &y, DriveEvent::Cruising, &window, K);
        let coupled: Vec<_> = weak
            .list
            .iter()
            .filter(|o| o.candidate.clutch_closed && o.evaluation.engines_coupled == 2)
            .collect();
        assert!(!coupled.is_empty());
        assert!(
            coupled.len()
                < sync
                    .list
                    .iter()
                    .filter(|o| o.candidate.clutch_closed)
                    .count()
        );
        for o in coupled {
            assert!(o.candidate.p_ice_w / 2.0 <= 150e3 + 1.0, "{o:?}");
        }
        // where the synchronous choice fits one engine, its twin is cheaper
        // in fuel at the same battery power: the ECMS takes a twin
        let mut seen = 0;
        for s in [0.5, 1.0, 1.5, 2.0, 2.5, 3.0] {
            let j = crate::baselines::ecms::Ecms { s }.choose(&sync, 0.0, 0.55, 0.01);
            let i = crate::baselines::ecms::Ecms { s }.choose(&ind, 0.0, 0.55, 0.01);
            if twins.iter().any(|t| t.candidate == sync.list[j].candidate) {
                seen += 1;
                assert!(i >= sync.list.len(), "s {s}: {:?}", ind.list[i]);
            }
        }
        assert!(seen > 0);
    }
}
