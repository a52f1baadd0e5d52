//! The baselines in the closed loop: the wrapped PMA with the candidate
//! choice of a [`Chooser`] ([`BaselineController`]). Every period the PMA
//! runs first (drive event, gear, recuperation, fault fallback); during
//! acceleration, cruising and halt (and, for a chooser that asks for it,
//! braking with start/stop while cruising) the candidate set of
//! [`super::harness`] is rebuilt and the chooser picks one, which
//! [`apply`] writes into the PMA's outputs.

use super::harness::{
    apply, braking_engine_choice, mean_soc, options_with, planned_inputs, start_stopped_engines,
    CandidateSet, Evaluated, K,
};
use super::shares::{balances_batteries, shares_at, MgShares};
use pma_core::efficiency::MgGroup;
use pma_core::modes::SocWindow;
use pma_core::params::{StartStop, ValidParams};
use pma_core::signals::MAX_UNITS;
use pma_core::signals::{DriveEvent, FaultFlags, Inputs, Mode, Outputs};

/// What tells the baselines apart: how one candidate is chosen.
pub trait Chooser {
    /// Index into `set.list` of the chosen candidate (`set.list` is not
    /// empty). `t_s` is the time since the start of the journey, `soc` the
    /// mean SOC, `dt_s` the period.
    fn choose(&mut self, set: &CandidateSet, t_s: f64, soc: f64, dt_s: f64) -> usize;
    /// Called every period, also when no choice is made (e.g. to adapt a
    /// factor on the SOC).
    fn observe(&mut self, _t_s: f64, _soc: f64, _dt_s: f64) {}
    /// Called every period at time `t_s` with the measured vehicle speed
    /// (m/s), before [`Chooser::choose`] (e.g. to keep an odometer).
    fn observe_speed(&mut self, _t_s: f64, _speed_mps: f64, _dt_s: f64) {}
    /// Called every period before [`Chooser::choose`] with whether every
    /// engine that is not faulted is running (fuelled and turning).
    fn observe_engines(&mut self, _all_running: bool) {}
    /// Called every period before [`Chooser::choose`] with the number of
    /// engines running and the number there (not faulted).
    fn observe_running(&mut self, _running: usize, _engines: usize) {}
    /// The equivalence factor in use, if the chooser has one (reports).
    fn factor(&self) -> Option<f64> {
        None
    }
    /// Choose over the whole split range the limits allow (see
    /// [`options_with`]) instead of the PMA's Table 3 modes.
    fn full_range(&self) -> bool {
        false
    }
    /// With start/stop while cruising, also choose while braking whether the
    /// running engines idle on or stop ([`braking_engine_choice`]); without
    /// it the PMA's rule-based recuperation keeps them as they are.
    fn chooses_braking(&self) -> bool {
        false
    }
}

/// The index of the smallest `cost` (the first on a tie); `cost` may be
/// `+inf` for forbidden candidates, and then the first finite one wins.
pub fn argmin(n: usize, mut cost: impl FnMut(usize) -> f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for i in 0..n {
        let c = cost(i);
        if c.is_finite() && best.is_none_or(|b| c < b.1) {
            best = Some((i, c));
        }
    }
    best.map(|b| b.0)
}

/// A baseline as a controller with the PMA's signal contract: the wrapped PMA
/// plus the candidate choice of `C`.
#[derive(Debug, Clone)]
pub struct BaselineController<C> {
    pma: pma_core::Pma<K>,
    params: ValidParams,
    window: SocWindow,
    chooser: C,
    t_s: f64,
    /// Periods in which the PMA's command was kept because the chosen split
    /// needs an engine that is still starting and no split without it was
    /// feasible.
    pub pma_kept: u64,
    /// Periods in which the chosen split needed an engine that was off or
    /// starting: the start was requested and a split without the engine
    /// chosen meanwhile.
    pub starting: u64,
}

impl<C: Chooser> BaselineController<C> {
    /// A controller with `params` and `chooser`.
    pub fn new(params: ValidParams, chooser: C) -> Self {
        BaselineController {
            pma: pma_core::Pma::new(params),
            params,
            window: SocWindow::new(params.soc_min, params.soc_max, params.soc_hysteresis),
            chooser,
            t_s: 0.0,
            pma_kept: 0,
            starting: 0,
        }
    }
    /// The chooser.
    pub fn chooser(&self) -> &C {
        &self.chooser
    }

    /// Tells the wrapped PMA each battery's terminal power under the applied
    /// option (its MG electric power at the shares [`apply`] writes), so its
    /// current-sensor power balance judges the command that was sent.
    fn tell_applied(&mut self, inputs: &Inputs, o: &Evaluated) {
        let p = &self.params;
        let nb = p.batteries.min(inputs.batteries.len());
        let mg_w = battery_mg_flows(p, inputs, o);
        for (j, b) in inputs.batteries[..nb].iter().enumerate() {
            self.pma.applied_battery_power(j, b.aux_power_w + mg_w[j]);
        }
    }
}

/// The MG electric power on each battery's DC link under option `o`, W
/// (index: battery): with a shared battery all of `o`'s MG electric power
/// on it; with a battery per unit (unit `k` on battery `k`) the MG of each
/// unit at its own share where the shares were moved ([`MgShares::Moved`]:
/// one machine's loss map at the MG speed, as the evaluation prices them,
/// so the batteries' flows sum to `o`'s), else `P_MG,el / n` each.
pub fn battery_mg_flows(p: &ValidParams, inputs: &Inputs, o: &Evaluated) -> [f32; MAX_UNITS] {
    let n = p.units.clamp(1, inputs.units.len());
    let nb = p.batteries.min(inputs.batteries.len()).min(MAX_UNITS);
    let mg_w = o.evaluation.mg_electric_w;
    let mut flows = [0.0f32; MAX_UNITS];
    if p.topology.shared_battery() {
        flows[..nb].fill(mg_w);
        return flows;
    }
    match o.mg_shares {
        MgShares::Moved(x) if nb == n => {
            let mg_one = MgGroup::new(&p.maps, inputs.units[0].mg_speed_radps, 1);
            for (f, s) in flows[..nb].iter_mut().zip(&x[..nb]) {
                *f = s.map_or(0.0, |w| mg_one.electric_power_w(w));
            }
        }
        _ => flows[..nb].fill(mg_w / n as f32),
    }
    flows
}

impl<C: Chooser> crate::controller::CoreController for BaselineController<C> {
    fn step(&mut self, inputs: &Inputs) -> Outputs {
        let p = self.params;
        let dt = f64::from(p.ts_s);
        let mut out = self.pma.step(inputs);
        let nb = p.batteries.clamp(1, inputs.batteries.len());
        let (lo, hi) = inputs.batteries[..nb]
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), b| {
                (lo.min(b.soc), hi.max(b.soc))
            });
        self.window.update(lo, hi);
        let soc = f64::from(mean_soc(&p, inputs));
        self.chooser.observe(self.t_s, soc, dt);
        self.chooser
            .observe_speed(self.t_s, f64::from(inputs.vehicle_speed_mps), dt);
        let planned = planned_inputs(&p, inputs);
        let n_units = p.units.min(inputs.units.len());
        self.chooser.observe_engines(
            planned.units[..n_units]
                .iter()
                .all(|u| u.engine_fault || u.engine_running),
        );
        let engines = planned.units[..n_units]
            .iter()
            .filter(|u| !u.engine_fault)
            .count();
        let running = planned.units[..n_units]
            .iter()
            .filter(|u| !u.engine_fault && u.engine_running)
            .count();
        self.chooser.observe_running(running, engines);
        // Individually operated units with the spare engines stopped: a
        // split needs one engine running (`spare_stopped`) or all.
        let apart = pma_core::individual::spare_engines_stopped(p.topology, p.start_stop);
        // Faults hand the period to the PMA's fallback. Two flags are not
        // faults: a demand above the limits (at every launch the converter
        // and the adhesion cap the gearbox input; the candidates are cut to
        // the same limits, so the choice stays the chooser's) and a derated
        // MG (its limits already say so; Table 3 rules out pure electric).
        let benign = FaultFlags::DEMAND_INFEASIBLE | FaultFlags::MG_DERATED;
        let safe = out.mode == Mode::Safe || out.faults.0 & !benign != 0;
        let braking_choice = p.start_stop == StartStop::Always
            && out.drive_event == DriveEvent::Deceleration
            && self.chooser.chooses_braking();
        if !safe
            && (braking_choice
                || matches!(
                    out.drive_event,
                    DriveEvent::Acceleration | DriveEvent::Cruising | DriveEvent::Halt
                ))
        {
            let set = if braking_choice {
                let running = planned.units[..n_units]
                    .iter()
                    .any(|u| !u.engine_fault && u.engine_running);
                braking_engine_choice(&p, inputs, running, Some(&self.window))
            } else {
                options_with(
                    &p,
                    inputs,
                    out.drive_event,
                    &self.window,
                    K,
                    self.chooser.full_range(),
                )
            };
            if !set.list.is_empty() {
                let i = self
                    .chooser
                    .choose(&set, self.t_s, soc, dt)
                    .min(set.list.len() - 1);
                let chosen = set.list[i];
                let n = p.units.min(inputs.units.len());
                let all_running = planned.units[..n]
                    .iter()
                    .all(|u| u.engine_fault || u.engine_running);
                let needs = if chosen.spare_stopped { 1 } else { engines };
                if apart && running > 0 && chosen.candidate.engine_on && needs > running {
                    // One engine runs and the split needs the spare, which
                    // is stopped or still cranking: start it and meanwhile
                    // let the running engine carry a split of one engine
                    // (coupled or idling). Without one, keep the PMA's own
                    // command with the spare's start (the PMA would stop
                    // a spare its own split does not need, and a start
                    // given up every period never completes).
                    let mut now = set.clone();
                    now.list
                        .retain(|o| o.spare_stopped && o.candidate.engine_on);
                    if now.list.is_empty() {
                        start_stopped_engines(&mut out, &planned, n);
                        self.pma_kept += 1;
                    } else {
                        let j = self
                            .chooser
                            .choose(&now, self.t_s, soc, dt)
                            .min(now.list.len() - 1);
                        let o = now.list[j];
                        apply(&mut out, &o, &planned, p.units);
                        start_stopped_engines(&mut out, &planned, n);
                        self.tell_applied(inputs, &o);
                        self.starting += 1;
                    }
                } else if apart && running > 0 && chosen.candidate.engine_on {
                    apply(&mut out, &chosen, &planned, p.units);
                    self.tell_applied(inputs, &chosen);
                } else if chosen.candidate.engine_on
                    && chosen.candidate.clutch_closed
                    && !all_running
                {
                    // The chosen split needs the engines coupled, but they
                    // are off or still cranking (start/stop): request the
                    // start and meanwhile choose among the splits that need
                    // no coupled engine (the MGs drive, the battery carries
                    // the auxiliaries). Without one, keep the PMA's own
                    // command (it starts the engines as well).
                    let mut now = set.clone();
                    now.list.retain(|o| !o.candidate.clutch_closed);
                    if now.list.is_empty() {
                        self.pma_kept += 1;
                    } else {
                        let j = self
                            .chooser
                            .choose(&now, self.t_s, soc, dt)
                            .min(now.list.len() - 1);
                        let mut o = now.list[j];
                        o.candidate.engine_on = true;
                        apply(&mut out, &o, &planned, p.units);
                        self.tell_applied(inputs, &o);
                        self.starting += 1;
                    }
                } else {
                    apply(&mut out, &chosen, &planned, p.units);
                    self.tell_applied(inputs, &chosen);
                }
            }
        }
        if !safe
            && !braking_choice
            && out.drive_event == DriveEvent::Deceleration
            && balances_batteries(&p, &planned, n_units)
        {
            self.balance_braking(&planned, &mut out, n_units);
        }
        self.t_s += dt;
        out
    }
}

impl<C: Chooser> BaselineController<C> {
    /// The PMA's recuperation of a deceleration with its MG braking power
    /// shared over the units as [`super::shares::individual_shares`] shares it (individually
    /// operated units, a battery per unit): the total and the engines as
    /// the PMA commands them, the battery further below the mean brakes
    /// more, each MG inside its own, its gearbox's and its battery's limits.
    /// Without it the PMA's equal shares leave the batteries as far apart
    /// as the one-engine charging put them (only the coupled unit's battery
    /// can be charged there without braking the wheels with the other
    /// unit's MG). The PMA is told each battery's flow.
    fn balance_braking(&mut self, inputs: &Inputs, out: &mut Outputs, n: usize) {
        let p = self.params;
        let total: f32 = out.units[..n].iter().map(|u| u.mg_power_w).sum();
        let mut et = [0.0f32; MAX_UNITS];
        for (t, (u, i)) in et
            .iter_mut()
            .zip(out.units[..n].iter().zip(&inputs.units[..n]))
        {
            *t = if u.clutch_closed && i.gear > 0 {
                u.engine_power_w - i.pto_power_w.max(0.0)
            } else {
                0.0
            };
        }
        let mg_one = MgGroup::new(&p.maps, inputs.units[0].mg_speed_radps, 1);
        let shares = shares_at(&p, total, &et, inputs, n, &mg_one);
        let MgShares::Moved(x) = shares else { return };
        for (u, s) in out.units[..n].iter_mut().zip(&x[..n]) {
            if let Some(w) = s {
                u.mg_power_w = *w;
            }
        }
        let nb = p.batteries.min(inputs.batteries.len()).min(n);
        for (j, b) in inputs.batteries[..nb].iter().enumerate() {
            let el = x[j].map_or(0.0, |w| mg_one.electric_power_w(w));
            self.pma.applied_battery_power(j, b.aux_power_w + el);
        }
    }
}
