//! The quasi-static power-unit model of the DP: per stage a bounded list of
//! candidate splits, each with its fuel mass flow and the battery terminal
//! power it causes, and a SOC transition through the battery's equivalent
//! circuit (eqs. 12–16).
//!
//! The candidate lists are built from the journey's hybrid speed and demand
//! profile (see [`super::dp_strategy`]), with the plant's own maps; this
//! module only knows candidates, the battery and the end-SOC rule, so it is
//! tested against hand calculations here.
//!
//! # SOC transition
//! For a candidate with battery terminal power `P` (W per battery, positive
//! discharging) at SOC `s`: `U_OC = U_OC(s)`, `R = R_dis(s)` when `P > 0`
//! else `R_ch(s)`; `P = (U_OC − R·I)·I` gives
//! `I = (U_OC − √(U_OC² − 4·R·P)) / (2·R)` (the physical root; no real root =
//! the battery cannot deliver `P`: infeasible). The current must respect the
//! stage's limits `−I_ch^max ≤ I ≤ I_dis^max` (within
//! [`CURRENT_LIMIT_TOLERANCE`]), and
//! `s' = s − I·Δt / C` (eq. 16, explicit Euler over the stage; SOC leaving
//! `[SOC_min, SOC_max]` is infeasible through the grid).
//!
//! # Engine state
//! With `crank_stages = Some(c)` the state is `(engine mode, SOC)`, the engines
//! of all units together (synchronous operation): running ([`ENGINE_ON`]),
//! stopped ([`ENGINE_OFF`]) or cranking. This is the plant's start/stop model
//! (pma-plant `EngineState::commanded`): a start request cranks the engine for
//! `start_time_s` (no fuel, no torque: only splits with the clutch open, the
//! MGs drive), then it runs at idle; a stop is immediate; a running engine
//! burns fuel even at idle. So the start costs `c = ⌈start_time_s / Δt⌉`
//! stages of electric-only drive and the idle fuel from its end on; the plant
//! charges no extra fuel for the start itself. Running: every candidate; an
//! engine-off candidate stops the engines. Stopped or cranking: engine-off
//! candidates (stay or go back to stopped), declutched candidates with the
//! engines on and every engine-off candidate with a start request (the
//! harness's start: the split's power flows, the engines commanded on; one
//! cranking stage at zero fuel, the battery carries the MGs and auxiliaries);
//! a coupled candidate is infeasible. So the controls are the candidates
//! twice (`u < n` as they are, `u >= n` with a start request). Braking with
//! start/stop while cruising is the PMA's rule-based recuperation, which
//! keeps the engines as they are (running ones idle, stopped ones stay off,
//! a start in progress is dropped) or, as pma-route's `stop-in-braking`
//! does, stops the running ones: each braking stage has its splits with the
//! engines on and off, marked [`Split::follows_engine`]; from running both
//! are feasible (the engine-off one stops the engines), from stopped or
//! cranking only the engine-off one, and no braking split starts an engine.
//!
//! # Engines of individual units
//! Individually operated units with start/stop `halt` or `always`
//! (`individual`): the PMA then stops the spare engine (engine off, clutch
//! open, no fuel; its PTO, which only a turning engine drives, stops with
//! it, pma-plant `auxiliaries`; the electric auxiliaries stay on the DC
//! link, fed by the battery as always). The state counts the running
//! engines: all running ([`ENGINE_ON`]), none ([`ENGINE_OFF`] and the
//! cranking modes above, every engine cranking), one running with the spare
//! stopped ([`one_running`]) or cranking ([`spare_cranking`]). The units are
//! identical (the same maps, the same PTO; the DP's pack is one battery),
//! so *which* engine runs does not change any cost or any next state: the
//! count is enough (the replay couples the running engine, the harness's
//! `coupled_unit`). From none running a start cranks every engine: it costs
//! the same as cranking one (no fuel, no torque while cranking, the plant
//! charges no more), and a running spare can be stopped at once for free,
//! so "all running" after the start is never worse than "one running" and
//! a start of one engine from none need not be in the search. A split
//! marked [`Split::spare_stopped`] runs one engine (a one-engine split, or
//! one engine idling declutched), the others run every engine; from one
//! running the spare's start is a start request with a split of one engine
//! (the running engine drives it while the spare cranks, then every engine
//! runs), so the cranking time of a start while driving is the stages in
//! which only one engine can be coupled ([`engine_step_individual`]).
//!
//! # End SOC
//! `J_N(s) = λ·(s_0 − s) + w·|s − s_0|`: the first term is the FC_Cor
//! correction of eq. (18) (so the DP minimises exactly the reported
//! `fc_cor`), the second a steep penalty, `w = 2·λ`, that makes ending away
//! from the start SOC cost at least `λ` per unit SOC more than any correction
//! could give back: the optimum ends at the start SOC up to the grid
//! resolution (the forward pass reports the end SOC it reached).

use super::dp::DpProblem;
use pma_core::signals::Mode;

/// The battery's equivalent circuit as the DP sees it (one battery; with
/// several identical batteries each carries an equal share).
pub trait BatteryModel: Sync {
    /// Open-circuit voltage U_OC at `soc`, V.
    fn ocv_v(&self, soc: f64) -> f64;
    /// Internal resistance R_i at `soc`, Ω (`charging`: the charge table).
    fn resistance_ohm(&self, soc: f64, charging: bool) -> f64;
    /// Charge capacity C, A·s.
    fn capacity_as(&self) -> f64;
}

/// Battery current (A, positive discharging) that delivers terminal power
/// `p_w` (W, positive discharging) at `soc`; `None` if no real solution.
pub fn battery_current_a<B: BatteryModel + ?Sized>(b: &B, soc: f64, p_w: f64) -> Option<f64> {
    let u = b.ocv_v(soc);
    let r = b.resistance_ohm(soc, p_w < 0.0);
    if r <= 0.0 {
        return Some(p_w / u);
    }
    let disc = u * u - 4.0 * r * p_w;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    // Numerically stable form of (u - sqrt(disc)) / (2r) = 2p / (u + sqrt(disc)).
    Some(2.0 * p_w / (u + disc.sqrt()))
}

/// Relative tolerance of the DP's battery-current check. The candidates
/// already respect the current limits with the controller's maps (eq. 22,
/// pma-core's power vector); the DP re-checks them with the plant's maps,
/// which differ by a few percent at the limits (MG efficiency, battery
/// resistance), so a candidate the PMA may command is not thrown out by the
/// model difference alone. 5 %.
pub const CURRENT_LIMIT_TOLERANCE: f64 = 0.05;

/// What a candidate commands (sums over the power units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split {
    /// Engine gross brake power, W, summed over the engines (incl. PTO).
    pub engine_power_w: f64,
    /// MG mechanical power, W, summed (+ motor, − generator).
    pub mg_power_w: f64,
    /// Engines running.
    pub engine_on: bool,
    /// Clutches closed.
    pub clutch_closed: bool,
    /// Friction-brake power, W, `>= 0`.
    pub friction_brake_w: f64,
    /// Operation mode this split is (Table 3).
    pub mode: Mode,
    /// A braking split with start/stop while cruising (module docs, "Engine
    /// state"): with its engines on it is feasible only from running (they
    /// idle on), with them off from every mode (running engines stop,
    /// stopped ones stay off, a start in progress is dropped); it never
    /// starts an engine.
    pub follows_engine: bool,
    /// Individually operated units with the spare stopped (module docs,
    /// "Engines of individual units"): the split runs one engine (the
    /// coupled one of a one-engine split, the idling one of a declutched
    /// split), the others stopped; `false`: every engine runs.
    pub spare_stopped: bool,
    /// The PMA's rule-based braking of a deceleration with individually
    /// operated units and start/stop `halt` (the replay does not choose
    /// there): it keeps the running engines idling as they are, so a split
    /// idling every engine is feasible only with every engine running, one
    /// idling ([`Split::spare_stopped`]) only with one running.
    pub keeps_engines: bool,
}

/// One candidate of a stage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Fuel mass flow of all engines, kg/s.
    pub fuel_kgps: f64,
    /// Battery terminal power per battery, W (+ discharging), MG electric
    /// power plus electric auxiliaries.
    pub battery_power_w: f64,
    /// What it commands.
    pub split: Split,
}

/// One DP stage: its length, its candidates and the battery current limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Stage length, s.
    pub dt_s: f64,
    /// Candidate splits (bounded; empty = no feasible control).
    pub candidates: Vec<Candidate>,
    /// Maximum discharge current per battery, A, `>= 0`.
    pub max_discharge_a: f64,
    /// Maximum charge current magnitude per battery, A, `>= 0`.
    pub max_charge_a: f64,
}

/// The DP problem over a list of quasi-static stages.
pub struct QsProblem<'a, B: BatteryModel> {
    /// Stages of the journey.
    pub stages: &'a [Stage],
    /// The battery model (one battery).
    pub battery: &'a B,
    /// Start SOC, fraction: the end SOC is held to it, or to
    /// `end_band_soc` around it.
    pub soc_start: f64,
    /// λ of eq. (19) over all batteries, kg of fuel per unit SOC.
    pub lambda_kg_per_soc: f64,
    /// Half-width of the end-SOC band in which the end is free, fraction
    /// (0: the end at the start SOC). Inside it the terminal cost is
    /// FC_Cor's correction `−λ·ΔSOC` (the DP minimises FC_Cor itself);
    /// beyond it a surplus earns nothing and a deficit costs 3λ
    /// ([`QsProblem::terminal_cost`]).
    pub end_band_soc: f64,
    /// The engine state of the search: `None` = no engine state (every
    /// candidate is taken as it is, as when the engines never stop);
    /// `Some(c)`: the engines are off, cranking or running (module docs,
    /// "Engine state"), a start takes `c` stages of cranking.
    pub crank_stages: Option<usize>,
    /// With `crank_stages`: the engine state counts the running engines of
    /// individually operated units (module docs, "Engines of individual
    /// units") instead of switching them together.
    pub individual: bool,
}

/// Mode of the engines in the DP state (all engines together: the units are
/// operated synchronously): running.
pub const ENGINE_ON: usize = 0;
/// Mode: engines stopped.
pub const ENGINE_OFF: usize = 1;
/// Mode of engines cranking with `remaining >= 1` stages of cranking still
/// to do, the present stage included.
pub const fn engine_cranking(remaining: usize) -> usize {
    1 + remaining
}

/// Stages of cranking of a start of `start_time_s` with stages of `stage_s`:
/// `⌈start_time_s / stage_s⌉` (0 for an instant start).
pub fn crank_stages(start_time_s: f64, stage_s: f64) -> usize {
    if start_time_s <= 0.0 || stage_s <= 0.0 {
        0
    } else {
        (start_time_s / stage_s - 1e-9).ceil().max(1.0) as usize
    }
}

impl<B: BatteryModel> QsProblem<'_, B> {
    /// Stage cost (kg) and next SOC of candidate `c` of `stage` from `soc`.
    pub fn step(&self, stage: &Stage, c: &Candidate, soc: f64) -> Option<(f64, f64)> {
        let i = battery_current_a(self.battery, soc, c.battery_power_w)?;
        let tol = 1.0 + CURRENT_LIMIT_TOLERANCE;
        if i > stage.max_discharge_a * tol || -i > stage.max_charge_a * tol {
            return None;
        }
        let soc1 = soc - i * stage.dt_s / self.battery.capacity_as();
        Some((c.fuel_kgps * stage.dt_s, soc1))
    }
}

impl<B: BatteryModel> QsProblem<'_, B> {
    /// The engine transition of candidate `c` in engine mode `mode`
    /// ([`engine_step`]).
    pub fn engine_step(&self, mode: usize, c: &Candidate) -> Option<(usize, bool)> {
        engine_step(self.crank_stages, mode, &c.split)
    }
}

/// The engine transition of a split in engine mode `mode` with starts of
/// `crank` stages (module docs, "Engine state"): the next mode and whether
/// the engines burn fuel in this stage; `None` when the split needs a coupled
/// running engine that is not there. Without an engine state (`crank =
/// None`) the mode is kept and the split burns fuel when its engines are on.
pub fn engine_step(crank: Option<usize>, mode: usize, split: &Split) -> Option<(usize, bool)> {
    let Some(crank) = crank else {
        return Some((mode, split.engine_on));
    };
    let on = split.engine_on;
    if split.follows_engine {
        return match (mode == ENGINE_ON, on) {
            (true, true) => Some((ENGINE_ON, true)),
            // the running engines may stop while braking (pma-route's
            // `stop-in-braking`): the yardstick keeps every freedom a
            // strategy uses
            (_, false) => Some((ENGINE_OFF, false)),
            (false, true) => None,
        };
    }
    match mode {
        ENGINE_ON => Some((if on { ENGINE_ON } else { ENGINE_OFF }, on)),
        _ if !on => Some((ENGINE_OFF, false)),
        ENGINE_OFF if crank == 0 => Some((ENGINE_ON, true)),
        // Off or cranking with a start requested: a cranking stage (no
        // fuel, no engine torque: only splits with the clutch open).
        _ if split.clutch_closed => None,
        ENGINE_OFF => Some((
            if crank == 1 {
                ENGINE_ON
            } else {
                engine_cranking(crank - 1)
            },
            false,
        )),
        m => {
            let remaining = m - 1;
            Some((
                if remaining <= 1 {
                    ENGINE_ON
                } else {
                    engine_cranking(remaining - 1)
                },
                false,
            ))
        }
    }
}

/// [`engine_step`] of a split applied with a start request (`start`): the
/// harness requests the start of a stopped engine whenever the chosen split
/// needs it and meanwhile applies a declutched split with the engines
/// commanded on, also a split that would otherwise stop them (pure electric
/// with the engines off, start/stop at a halt). So from stopped or cranking,
/// every engine-off split has a second use: the same power flows as the
/// first cranking stage. `None` for a start request that makes no sense
/// (engines running, no engine state, or a split that has its engines on
/// anyway: that one is the start already).
pub fn engine_step_with(
    crank: Option<usize>,
    mode: usize,
    split: &Split,
    start: bool,
) -> Option<(usize, bool)> {
    if !start {
        return engine_step(crank, mode, split);
    }
    if crank.is_none()
        || mode == ENGINE_ON
        || split.engine_on
        || split.clutch_closed
        || split.follows_engine
    {
        return None;
    }
    let on = Split {
        engine_on: true,
        ..*split
    };
    engine_step(crank, mode, &on)
}

/// Number of engine modes of the synchronous engine state with starts of
/// `crank` stages: running, stopped and `crank − 1` cranking modes.
pub const fn synchronous_modes(crank: usize) -> usize {
    2 + crank.saturating_sub(1)
}

/// Mode of individually operated units (module docs, "Engines of
/// individual units"): one engine running, the spare stopped.
pub const fn one_running(crank: usize) -> usize {
    synchronous_modes(crank)
}

/// Mode: one engine running, the spare cranking with `remaining >= 1`
/// stages of cranking still to do, the present stage included.
pub const fn spare_cranking(crank: usize, remaining: usize) -> usize {
    one_running(crank) + remaining
}

/// Number of engine modes of individually operated units with starts of
/// `crank` stages: the synchronous ones (every engine running, none, all
/// cranking), one running, and one running with the spare cranking.
pub const fn individual_modes(crank: usize) -> usize {
    one_running(crank) + if crank > 1 { crank } else { 1 }
}

/// The engine transition of a split of individually operated units in
/// engine mode `mode` with starts of `crank` stages, `start` a start
/// request (module docs, "Engines of individual units"): the next mode and
/// whether the split's fuel is burnt in this stage; `None` when the split
/// needs a running engine that is not there.
///
/// With no engine running (stopped or all cranking) this is
/// [`engine_step_with`] (a start cranks every engine; a split of one
/// engine with the clutch closed needs it running). With every engine
/// running a split keeps them (`spare_stopped` false) or stops the spare at
/// once (one running); an engine-off split stops all. With one running:
/// a split of one engine keeps it (a start of the spare in progress is
/// dropped); with `start` that split is driven by the running engine while
/// the spare cranks (no fuel for it, no torque), every engine running after
/// the cranking; a split of every engine is infeasible (its start is the
/// start request with a split of one engine); an engine-off split stops
/// the running engine. Braking splits that follow the engines
/// ([`Split::follows_engine`]) never start one.
pub fn engine_step_individual(
    crank: usize,
    mode: usize,
    split: &Split,
    start: bool,
) -> Option<(usize, bool)> {
    let one = one_running(crank);
    let on = split.engine_on;
    if mode != ENGINE_ON && mode < one {
        // (a start commands every engine on, the harness's
        // `start_stopped_engines` or `apply` with none running)
        return engine_step_with(Some(crank), mode, split, start);
    }
    if !on {
        return (!start).then_some((ENGINE_OFF, false));
    }
    if mode == ENGINE_ON {
        if start || (split.keeps_engines && split.spare_stopped) {
            return None;
        }
        return Some((if split.spare_stopped { one } else { ENGINE_ON }, true));
    }
    // one engine running, the spare stopped or cranking
    if !split.spare_stopped {
        // every engine at once: only with an instant start
        return (crank == 0 && !start && !split.follows_engine).then_some((ENGINE_ON, true));
    }
    if !start {
        return Some((one, true));
    }
    if split.follows_engine || crank == 0 {
        return None;
    }
    let remaining = if mode == one { crank } else { mode - one };
    Some((
        if remaining <= 1 {
            ENGINE_ON
        } else {
            spare_cranking(crank, remaining - 1)
        },
        true,
    ))
}

/// Whether any stage has a candidate with the engines off (without one the
/// engine state never leaves "running" and is left out of the search).
pub fn any_engine_off(stages: &[Stage]) -> bool {
    stages
        .iter()
        .any(|s| s.candidates.iter().any(|c| !c.split.engine_on))
}

impl<B: BatteryModel> DpProblem for QsProblem<'_, B> {
    type Stage = usize;
    fn stages(&self) -> usize {
        self.stages.len()
    }
    fn stage(&self, k: usize) -> usize {
        k
    }
    /// With the engine state: every candidate as it is (`u < n`) and with a
    /// start request (`u >= n`, [`engine_step_with`]); else the `n`
    /// candidates.
    fn controls(&self, k: &usize) -> usize {
        let n = self.stages[*k].candidates.len();
        if self.crank_stages.is_some() {
            2 * n
        } else {
            n
        }
    }
    fn transition(&self, k: &usize, u: usize, soc: f64) -> Option<(f64, f64)> {
        let st = &self.stages[*k];
        self.step(st, &st.candidates[u % st.candidates.len()], soc)
    }
    /// `−λ·d + 2λ·max(0, |d| − b)` with `d = SOC − SOC_start` and `b` =
    /// `end_band_soc`: FC_Cor's correction inside the band; beyond it a
    /// surplus costs `λ·(d − 2b)` (it earns nothing beyond the band) and a
    /// deficit `3λ·|d| − 2λ·b`. With `b = 0`: 0 at the start SOC, λ per unit
    /// above, 3λ per unit below.
    fn terminal_cost(&self, soc: f64) -> f64 {
        let d = soc - self.soc_start;
        let beyond = (d.abs() - self.end_band_soc).max(0.0);
        -self.lambda_kg_per_soc * d + 2.0 * self.lambda_kg_per_soc * beyond
    }
    fn modes(&self) -> usize {
        match self.crank_stages {
            None => 1,
            Some(c) if self.individual => individual_modes(c),
            Some(c) => synchronous_modes(c),
        }
    }
    fn initial_mode(&self) -> usize {
        ENGINE_ON
    }
    fn transition_in(
        &self,
        k: &usize,
        mode: usize,
        u: usize,
        soc: f64,
    ) -> Option<(f64, f64, usize)> {
        let st = &self.stages[*k];
        let n = st.candidates.len();
        let c = &st.candidates[u % n];
        let (next, fuelled) = match self.crank_stages {
            Some(crank) if self.individual => {
                engine_step_individual(crank, mode, &c.split, u >= n)?
            }
            crank => engine_step_with(crank, mode, &c.split, u >= n)?,
        };
        let (cost, soc1) = self.step(st, c, soc)?;
        Some((if fuelled { cost } else { 0.0 }, soc1, next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::dp::{solve, DpOptions, SocGrid};

    /// Constant 600 V, 0.1 Ω discharge / 0.05 Ω charge, 90 A·h.
    struct Fixed;
    impl BatteryModel for Fixed {
        fn ocv_v(&self, _soc: f64) -> f64 {
            600.0
        }
        fn resistance_ohm(&self, _soc: f64, charging: bool) -> f64 {
            if charging {
                0.05
            } else {
                0.1
            }
        }
        fn capacity_as(&self) -> f64 {
            90.0 * 3600.0
        }
    }

    fn split() -> Split {
        Split {
            engine_power_w: 0.0,
            mg_power_w: 0.0,
            engine_on: true,
            clutch_closed: true,
            friction_brake_w: 0.0,
            mode: Mode::PureIce,
            follows_engine: false,
            spare_stopped: false,
            keeps_engines: false,
        }
    }

    /// The engine state of individually operated units by hand (module
    /// docs, "Engines of individual units"). Candidates (10 s stages, the
    /// battery at 0 W unless said): `A` both engines coupled, 0.03 kg/s;
    /// `B` one engine coupled, the spare stopped, 0.02 kg/s; `C` one engine
    /// idling declutched, 0.004 kg/s; `D` the engines off, 60 kW from the
    /// battery. Each transition's cost is the candidate's fuel × 10 s where
    /// an engine burns it, 0 where every engine is stopped or cranking.
    #[test]
    fn individual_engine_state_by_hand() {
        let cand = |fuel_kgps: f64, on: bool, closed: bool, spare: bool, p_w: f64| Candidate {
            fuel_kgps,
            battery_power_w: p_w,
            split: Split {
                engine_on: on,
                clutch_closed: closed,
                spare_stopped: spare,
                ..split()
            },
        };
        let (a, b) = (
            cand(0.03, true, true, false, 0.0),
            cand(0.02, true, true, true, 0.0),
        );
        let (c, d) = (
            cand(0.004, true, false, true, 0.0),
            cand(0.0, false, false, false, 60e3),
        );
        let stage = |cands: Vec<Candidate>| Stage {
            dt_s: 10.0,
            candidates: cands,
            max_discharge_a: 300.0,
            max_charge_a: 300.0,
        };
        let one_stage = vec![stage(vec![a, b, c, d])];
        fn problem(stages: &[Stage], crank: usize, individual: bool) -> QsProblem<'_, Fixed> {
            QsProblem {
                stages,
                battery: &Fixed,
                soc_start: 0.5,
                lambda_kg_per_soc: 30.0,
                end_band_soc: 0.0,
                crank_stages: Some(crank),
                individual,
            }
        }
        let p = problem(&one_stage, 1, true);
        assert_eq!(p.modes(), 3);
        let one = one_running(1);
        assert_eq!(one, 2);
        let (n, s0) = (4, 0.5);
        let at = |mode: usize, u: usize| p.transition_in(&0, mode, u, s0);
        // all running: A keeps them (0.3 kg), B and C stop the spare at once
        // (0.2 kg, 0.04 kg), D stops both (no fuel; SOC by the 60 kW
        // discharge, 101.7244 A for 10 s of 324,000 A·s)
        assert_eq!(at(ENGINE_ON, 0), Some((0.3, s0, ENGINE_ON)));
        assert_eq!(at(ENGINE_ON, 1), Some((0.2, s0, one)));
        let (cost, _, next) = at(ENGINE_ON, 2).unwrap();
        assert!((cost - 0.04).abs() < 1e-15 && next == one);
        let (cost, s1, next) = at(ENGINE_ON, 3).unwrap();
        let i = battery_current_a(&Fixed, 0.5, 60e3).unwrap();
        assert_eq!((cost, next), (0.0, ENGINE_OFF));
        assert!((s1 - (0.5 - i * 10.0 / 324_000.0)).abs() < 1e-15);
        // no start request while all run
        for u in 0..n {
            assert_eq!(at(ENGINE_ON, n + u), None, "{u}");
        }
        // one running: B and C keep it, A needs the spare (its start is B
        // or C with a start request: the running engine burns, the spare
        // cranks the one stage, then both run), D stops it
        assert_eq!(at(one, 0), None);
        assert_eq!(at(one, n), None);
        assert_eq!(at(one, 1), Some((0.2, s0, one)));
        assert_eq!(at(one, n + 1), Some((0.2, s0, ENGINE_ON)));
        assert_eq!(at(one, n + 2).map(|t| t.2), Some(ENGINE_ON));
        assert_eq!(at(one, 3).map(|t| (t.0, t.2)), Some((0.0, ENGINE_OFF)));
        assert_eq!(at(one, n + 3), None);
        // none running: a coupled split needs a start first; C with the
        // engines commanded on and D with a start request crank every
        // engine for the stage (no fuel), then both run
        assert_eq!(at(ENGINE_OFF, 0), None);
        assert_eq!(at(ENGINE_OFF, 1), None);
        assert_eq!(at(ENGINE_OFF, 2), Some((0.0, s0, ENGINE_ON)));
        assert_eq!(
            at(ENGINE_OFF, n + 3).map(|t| (t.0, t.2)),
            Some((0.0, ENGINE_ON))
        );
        assert_eq!(
            at(ENGINE_OFF, 3).map(|t| (t.0, t.2)),
            Some((0.0, ENGINE_OFF))
        );
        // a deceleration's braking kept as it is (`keeps_engines`): C only
        // with one engine running, the same with every engine idling only
        // with all running
        let kept = |spare: bool| Candidate {
            split: Split {
                keeps_engines: true,
                follows_engine: false,
                ..cand(0.004, true, false, spare, 0.0).split
            },
            ..c
        };
        let kept_stage = vec![stage(vec![kept(true), kept(false)])];
        let pk = problem(&kept_stage, 1, true);
        assert_eq!(pk.transition_in(&0, ENGINE_ON, 0, s0), None);
        assert_eq!(
            pk.transition_in(&0, ENGINE_ON, 1, s0).map(|t| t.2),
            Some(ENGINE_ON)
        );
        assert_eq!(pk.transition_in(&0, one, 0, s0).map(|t| t.2), Some(one));
        assert_eq!(pk.transition_in(&0, one, 1, s0), None);
        // two cranking stages: the spare's start from one running passes
        // spare_cranking(2, 1), fuelled by the running engine
        let p2 = problem(&one_stage, 2, true);
        assert_eq!(p2.modes(), 5);
        let (one2, cr) = (one_running(2), spare_cranking(2, 1));
        assert_eq!((one2, cr), (3, 4));
        assert_eq!(p2.transition_in(&0, one2, n + 1, s0), Some((0.2, s0, cr)));
        assert_eq!(
            p2.transition_in(&0, cr, n + 1, s0),
            Some((0.2, s0, ENGINE_ON))
        );
        // dropping the start: B alone from cranking keeps one running
        assert_eq!(p2.transition_in(&0, cr, 1, s0), Some((0.2, s0, one2)));
        assert_eq!(p2.transition_in(&0, cr, 0, s0), None);

        // Four stages, the last needing both engines (A at 0.05 kg/s): A,
        // A, A, A = 0.9 + 0.5 = 1.4 kg. One cranking stage: B, B, then B
        // with the spare's start, then A = 0.6 + 0.5 = 1.1 kg. Two: B, B+s,
        // B+s, A = 1.1 kg (the spare stopped in stage 0 cranks through
        // stages 1 and 2). Three: the spare, stopped in stage 0 at the
        // earliest, cannot run again before stage 3: 1.4 kg. The
        // synchronous engine state (no per-unit state) lets B keep both
        // engines for free: 1.1 kg even with three cranking stages.
        let a5 = cand(0.05, true, true, false, 0.0);
        let ab = stage(vec![a, b]);
        let stages = vec![ab.clone(), ab.clone(), ab, stage(vec![a5])];
        let grid = SocGrid::new(0.4, 0.6, 2001).unwrap();
        let opts = DpOptions {
            threads: 2,
            progress: false,
            infeasible_cost: None,
        };
        for (crank, individual, cost, controls) in [
            (1, true, 1.1, vec![1, 1, 3, 0]),
            (2, true, 1.1, vec![1, 3, 3, 0]),
            (3, true, 1.4, vec![0, 0, 0, 0]),
            (3, false, 1.1, vec![1, 1, 1, 0]),
        ] {
            let p = problem(&stages, crank, individual);
            let sol = solve(&p, grid, opts).unwrap();
            let tr = sol.forward(&p, 0.5).unwrap();
            assert!(
                (tr.total_cost - cost).abs() < 1e-12,
                "crank {crank} individual {individual}: {tr:?}"
            );
            assert_eq!(
                tr.controls, controls,
                "crank {crank} individual {individual}"
            );
        }
    }

    #[test]
    fn current_from_power_by_hand() {
        // 60 kW discharge: 0.1 I² − 600 I + 60000 = 0 → I = (600 − √(360000 − 24000))/0.2
        // = (600 − 579.655)/0.2 = 101.72 A; check U·I = (600 − 10.172)·101.72 = 60.0 kW.
        let i = battery_current_a(&Fixed, 0.5, 60e3).unwrap();
        assert!((i - 101.724_4).abs() < 1e-3, "{i}");
        assert!(((600.0 - 0.1 * i) * i - 60e3).abs() < 1e-6);
        // Charging 60 kW with 0.05 Ω: I < 0, |I| < 100 A (terminal voltage above OCV).
        let i = battery_current_a(&Fixed, 0.5, -60e3).unwrap();
        assert!(((600.0 - 0.05 * i) * i + 60e3).abs() < 1e-6);
        assert!(i < -99.0 && i > -100.0, "{i}");
        // More than U²/4R = 900 kW cannot be delivered.
        assert!(battery_current_a(&Fixed, 0.5, 901e3).is_none());
        assert_eq!(battery_current_a(&Fixed, 0.5, 0.0), Some(0.0));
    }

    #[test]
    fn transition_limits_and_terminal_cost() {
        let stages = vec![Stage {
            dt_s: 10.0,
            candidates: vec![
                Candidate {
                    fuel_kgps: 0.01,
                    battery_power_w: 60e3,
                    split: split(),
                },
                Candidate {
                    fuel_kgps: 0.02,
                    battery_power_w: -60e3,
                    split: split(),
                },
                Candidate {
                    fuel_kgps: 0.0,
                    battery_power_w: 200e3,
                    split: split(),
                },
            ],
            max_discharge_a: 300.0,
            max_charge_a: 300.0,
        }];
        let p = QsProblem {
            stages: &stages,
            battery: &Fixed,
            soc_start: 0.5,
            lambda_kg_per_soc: 30.0,
            end_band_soc: 0.0,
            crank_stages: None,
            individual: false,
        };
        let (c, s1) = p.transition(&0, 0, 0.5).unwrap();
        assert!((c - 0.1).abs() < 1e-12);
        let i = battery_current_a(&Fixed, 0.5, 60e3).unwrap();
        assert!((s1 - (0.5 - i * 10.0 / 324_000.0)).abs() < 1e-12);
        // 200 kW needs ≈ 372 A > 300 A: infeasible.
        assert!(p.transition(&0, 2, 0.5).is_none());
        // Terminal cost: 0 at the start SOC, λ per unit above, 3λ per unit below.
        assert_eq!(p.terminal_cost(0.5), 0.0);
        assert!((p.terminal_cost(0.51) - 0.3).abs() < 1e-9);
        assert!((p.terminal_cost(0.49) - 0.9).abs() < 1e-9);
    }

    /// Charge-sustaining choice on a two-stage problem: discharging in stage 0
    /// (cheap fuel saving) must be paid back in stage 1 or by the terminal
    /// penalty; DP finds the cheaper way, equal to the hand calculation.
    #[test]
    fn dp_over_quasi_static_stages() {
        let mk = |fuel_dis, fuel_hold, fuel_chg| Stage {
            dt_s: 10.0,
            candidates: vec![
                Candidate {
                    fuel_kgps: fuel_dis,
                    battery_power_w: 60e3,
                    split: split(),
                },
                Candidate {
                    fuel_kgps: fuel_hold,
                    battery_power_w: 0.0,
                    split: split(),
                },
                Candidate {
                    fuel_kgps: fuel_chg,
                    battery_power_w: -60e3,
                    split: split(),
                },
            ],
            max_discharge_a: 300.0,
            max_charge_a: 300.0,
        };
        // Stage 0: discharging saves 0.01 kg/s; stage 1: charging costs 0.005 kg/s more.
        let stages = vec![mk(0.01, 0.02, 0.03), mk(0.01, 0.02, 0.025)];
        let p = QsProblem {
            stages: &stages,
            battery: &Fixed,
            soc_start: 0.5,
            lambda_kg_per_soc: 30.0,
            end_band_soc: 0.0,
            crank_stages: None,
            individual: false,
        };
        let grid = SocGrid::new(0.4, 0.6, 2001).unwrap();
        let sol = solve(
            &p,
            grid,
            DpOptions {
                threads: 2,
                progress: false,
                infeasible_cost: None,
            },
        )
        .unwrap();
        let tr = sol.forward(&p, 0.5).unwrap();
        // discharge then charge: 0.1 + 0.25 = 0.35 kg, end SOC = 0.5 − (101.72 − 99.83)·10/C ≈ 0.49994
        // (charging 60 kW stores less charge than discharging 60 kW takes): terminal 3λ·6e-5 ≈ 0.005 kg.
        // hold twice: 0.4 kg. So discharge-then-charge wins.
        assert_eq!(tr.controls, vec![0, 2]);
        let expect = 0.35 + p.terminal_cost(tr.soc[2]);
        assert!(
            (tr.total_cost - expect).abs() < 1e-9,
            "{} {}",
            tr.total_cost,
            expect
        );
        assert!(tr.total_cost < 0.4);
    }

    /// The end-SOC band: FC_Cor's credit inside it, by hand (λ = 30 kg per
    /// unit SOC, start 0.5, band ±0.01).
    #[test]
    fn end_band_terminal_cost_by_hand() {
        let p = QsProblem {
            stages: &[],
            battery: &Fixed,
            soc_start: 0.5,
            lambda_kg_per_soc: 30.0,
            end_band_soc: 0.01,
            crank_stages: None,
            individual: false,
        };
        // inside: −λ·d (a surplus earns, a deficit costs λ)
        assert!((p.terminal_cost(0.505) + 0.15).abs() < 1e-9);
        assert!((p.terminal_cost(0.495) - 0.15).abs() < 1e-9);
        // beyond: −30·0.02 + 60·0.01 = 0 and 30·0.02 + 60·0.01 = 1.2
        assert!(p.terminal_cost(0.52).abs() < 1e-9);
        assert!((p.terminal_cost(0.48) - 1.2).abs() < 1e-9);
    }

    /// A charge that costs less fuel than FC_Cor credits for it: with the
    /// end held at the start SOC the DP holds; with a band it charges as
    /// often as the band lets the credit count.
    #[test]
    fn end_band_lets_the_dp_charge_below_the_credit() {
        let mk = || Stage {
            dt_s: 10.0,
            candidates: vec![
                Candidate {
                    fuel_kgps: 0.02,
                    battery_power_w: 0.0,
                    split: split(),
                },
                Candidate {
                    fuel_kgps: 0.025,
                    battery_power_w: -60e3,
                    split: split(),
                },
            ],
            max_discharge_a: 300.0,
            max_charge_a: 300.0,
        };
        let stages = vec![mk(), mk()];
        // one charge: 0.05 kg more fuel for ΔSOC = |i|·10 s / C ≈ 0.0031,
        // which FC_Cor credits at 30 kg per unit: ≈ 0.092 kg
        let i = battery_current_a(&Fixed, 0.5, -60e3).unwrap();
        let d1 = -i * 10.0 / Fixed.capacity_as();
        assert!(30.0 * d1 > 0.05 && d1 > 0.003 && d1 < 0.0035, "{d1}");
        let solve_with = |band: f64| {
            let p = QsProblem {
                stages: &stages,
                battery: &Fixed,
                soc_start: 0.5,
                lambda_kg_per_soc: 30.0,
                end_band_soc: band,
                crank_stages: None,
                individual: false,
            };
            let grid = SocGrid::new(0.4, 0.6, 2001).unwrap();
            let opts = DpOptions {
                threads: 2,
                progress: false,
                infeasible_cost: None,
            };
            solve(&p, grid, opts).unwrap().forward(&p, 0.5).unwrap()
        };
        // end at the start SOC: a surplus costs λ, so hold twice (0.4 kg)
        assert_eq!(solve_with(0.0).controls, vec![0, 0]);
        // ±1 point: both charges inside the band, 0.5 − 30·2·d1 ≈ 0.315 kg
        let both = solve_with(0.01);
        assert_eq!(both.controls, vec![1, 1]);
        assert!((both.total_cost - (0.5 - 30.0 * (both.soc[2] - 0.5))).abs() < 1e-9);
        assert!(both.total_cost < 0.4);
        // ±0.4 point: the second charge would end beyond the band, where a
        // surplus earns nothing, so one charge (0.45 − 30·d1 ≈ 0.357 kg)
        let one = solve_with(0.004);
        assert_eq!(one.controls.iter().filter(|&&u| u == 1).count(), 1);
        assert!(one.total_cost < 0.4 && one.total_cost > both.total_cost);
    }
}
