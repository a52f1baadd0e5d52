//! The `dp` strategy: dynamic programming over SOC on the journey's hybrid
//! speed and demand profile, replayed through the full plant.
//!
//! 1. **Profile.** The `pma` strategy is run once on the journey; a hook on
//!    its controller ([`super::profile::StageRecorder`]) keeps, per DP stage of `stage_s`
//!    (default 1 s = 100 controller periods), the controller inputs of the
//!    stage's middle period (gear, clutch, engine state, faults) with the
//!    continuous inputs (speeds, PTO, auxiliaries, every present limit)
//!    replaced by their stage means, the traction request by the stage mean
//!    of the traction actually delivered (at a launch the converter and the
//!    adhesion cap it below the request), the majority drive event and the
//!    odometer at the stage's start.
//! 2. **Quasi-static model.** Each stage's candidates are the harness's
//!    ([`super::harness::options_with`]: the PMA's power vector with the same
//!    limits, halt options and start/stop, over the whole split range the
//!    limits allow: pure electric and charging also while accelerating, which
//!    Table 3 leaves out but other strategies use) with the SOC window open (the DP
//!    grid enforces `[SOC_min, SOC_max]`), plus the PMA's rule-based
//!    recuperation while braking (and the same without charging, so that a
//!    braking stage near SOC_max stays feasible); fuel mass flow and battery
//!    terminal power from the plant's own public maps
//!    ([`super::plant_model`]: the plant's truth, not the controller's copy),
//!    the battery transition through the plant's equivalent circuit of all
//!    batteries as one pack ([`super::quasi_static`]).
//! 3. **DP** ([`super::dp`]): backward recursion, end SOC = start SOC.
//! 4. **Replay** ([`DpChooser`]): in the closed loop, every controller period
//!    in stage `k` (found by distance, see [`DpChooser`]) the harness builds the live candidate set from the
//!    measured state and the DP's decision rule is applied at the *measured*
//!    SOC: `argmin_u fuel_u·Δ + J_{k+1}(SOC − I_u·Δ/C)` with `Δ = stage_s`.
//!    This is the optimal feedback policy of the DP (not an open-loop replay
//!    of the split sequence), so the small deviations of the plant from the
//!    quasi-static model (speed profile, shaft speeds, converter) are
//!    corrected by the cost-to-go instead of accumulating in SOC.

use super::controller::{argmin, Chooser};
use super::dp::DpSolution;
use super::harness::{self, CandidateSet, K};
use super::plant_model::{PlantModel, PlantPack};
use super::profile::StageRecord;
use super::quasi_static::{self, BatteryModel, Split};
use pma_core::modes::SocWindow;
use pma_core::params::{StartStop, Topology, ValidParams};
use pma_core::power_vector::Candidate;
use pma_core::signals::{DriveEvent, Inputs, Mode};
use std::sync::Arc;

/// The split of `o`; `follows`: braking with start/stop while cruising, the
/// engines keep their state ([`Split::follows_engine`]).
/// `keeps`: the PMA's braking of a deceleration keeps the running engines
/// ([`Split::keeps_engines`]).
fn split_of(o: &harness::Evaluated, follows: bool, keeps: bool) -> Split {
    Split {
        follows_engine: follows && o.mode == Mode::Recuperation,
        engine_power_w: f64::from(o.candidate.p_ice_w),
        mg_power_w: f64::from(o.candidate.p_mg_w),
        engine_on: o.candidate.engine_on,
        clutch_closed: o.candidate.clutch_closed,
        friction_brake_w: f64::from(o.friction_brake_w),
        mode: o.mode,
        spare_stopped: o.spare_stopped,
        keeps_engines: keeps && o.mode == Mode::Recuperation,
    }
}

/// Whether the DP re-checks the battery-current limits of each candidate with
/// the plant's maps (off: see [`build_stages`]).
pub const STAGE_CURRENT_CHECK: bool = false;

/// The quasi-static stages of the recorded profile (module docs, step 2).
pub fn build_stages(
    p: &ValidParams,
    plant: &PlantModel,
    records: &[StageRecord],
    stage_s: f64,
) -> Vec<quasi_static::Stage> {
    let open = SocWindow::new(0.0, 1.0, 0.0);
    records
        .iter()
        .map(|r| {
            let nb = p.batteries.min(r.inputs.batteries.len());
            let bats = &r.inputs.batteries[..nb];
            let (max_dis, max_chg) = bats.iter().fold((0.0, 0.0), |(d, c), b| {
                (
                    d + f64::from(b.max_discharge_current_a.max(0.0)),
                    c + f64::from(b.max_charge_current_a.max(0.0)),
                )
            });
            let braking =
                r.event == DriveEvent::Deceleration || r.inputs.traction_power_request_w < 0.0;
            let follows = braking && p.start_stop == StartStop::Always;
            // (a deceleration with the spare stopped and `halt`: the PMA's
            // rule keeps the running engines, the replay does not choose)
            let keeps = r.event == DriveEvent::Deceleration
                && !follows
                && pma_core::individual::spare_engines_stopped(p.topology, p.start_stop);
            let mut set = match r.event {
                // The recuperation keeps the engines running or stops them:
                // the splits with the engines running and with them stopped,
                // whatever the profile run's engines did.
                _ if follows => harness::braking_engine_choice(p, &r.inputs, true, None),
                DriveEvent::Deceleration => harness::braking(p, &r.inputs, &open, true),
                DriveEvent::Halt if unit_without_engine(p, &r.inputs) => {
                    harness::options_with(p, &at_idle(plant, &r.inputs), r.event, &open, K, true)
                }
                e => harness::options_with(
                    p,
                    &as_coupled(p, &as_running(plant, &r.inputs)),
                    e,
                    &open,
                    K,
                    true,
                ),
            };
            if set.list.is_empty() {
                if let Some(model) = set.model {
                    let planned = harness::planned_inputs(p, &r.inputs);
                    set.list.push(harness::Evaluated {
                        candidate: r.pma,
                        evaluation: model.evaluate(&r.pma),
                        mode: r.pma_mode,
                        friction_brake_w: 0.0,
                        mg_shares: super::shares::mg_shares(&r.pma, &planned, p.units),
                        spare_stopped: false,
                    });
                }
            }
            if !braking && !set.list.is_empty() && set.list.iter().all(|o| !o.candidate.engine_on) {
                // Only engine-off splits (the profile run's engines were
                // stopped or cranking here): the same splits with the
                // engines idling declutched, so that the engine state need
                // not stop the engines because the profile did.
                let n = p.units.min(r.inputs.units.len());
                let pto: f32 = r.inputs.units[..n]
                    .iter()
                    .map(|u| u.pto_power_w.max(0.0))
                    .sum();
                let twins: Vec<harness::Evaluated> = set
                    .list
                    .iter()
                    .filter_map(|o| {
                        let model = set.model?;
                        let c = Candidate {
                            p_ice_w: pto,
                            pto_w: pto,
                            engine_on: true,
                            clutch_closed: false,
                            ..o.candidate
                        };
                        Some(harness::Evaluated {
                            candidate: c,
                            evaluation: model.evaluate(&c),
                            ..*o
                        })
                    })
                    .collect();
                set.list.extend(twins);
            }
            quasi_static::Stage {
                dt_s: stage_s,
                candidates: set
                    .list
                    .iter()
                    .map(|o| {
                        let (fuel_kgps, battery_power_w) = plant_flows(plant, &set, o);
                        quasi_static::Candidate {
                            fuel_kgps,
                            battery_power_w,
                            split: split_of(o, follows, keeps),
                        }
                    })
                    .collect(),
                // The candidates already keep the battery-current limits
                // (pma-core's power vector, eq. 22, with the controller's
                // maps). Re-judging them with the plant's maps would throw
                // out splits the PMA itself may command (near the limits the
                // two maps differ by a few percent), so the DP takes them as
                // they are; the recorded limits are kept for the report.
                max_discharge_a: if STAGE_CURRENT_CHECK {
                    max_dis
                } else {
                    f64::INFINITY
                },
                max_charge_a: if STAGE_CURRENT_CHECK {
                    max_chg
                } else {
                    f64::INFINITY
                },
            }
        })
        .collect()
}

/// `inputs` with every engine that is not faulted running, its limit and
/// PTO what the plant would report for it running at the stage's shaft
/// speed ([`PlantModel::engine_if_running_w`]). The profile run's engines
/// were off in some stages; the limits of the controller then give a stopped
/// engine its rated power whatever the speed, and the DP, which decides the
/// engine state itself, would plan coupled splits above the full-load curve
/// (at a launch in first gear, several times what the engines can give).
fn as_running(plant: &PlantModel, inputs: &Inputs) -> Inputs {
    let mut i = *inputs;
    let moving = f64::from(i.vehicle_speed_mps) >= crate::mapping::STANDSTILL_MPS;
    for u in &mut i.units {
        if !u.engine_running && !u.engine_fault {
            let (max, pto) = plant.engine_if_running_w(f64::from(u.mg_speed_radps), moving);
            u.engine_running = true;
            u.engine_max_power_w = max as f32;
            u.pto_power_w = pto as f32;
        }
    }
    i
}

/// `inputs` of individually operated units with every running engine
/// reporting the largest limit of them (the limit of an engine coupled to
/// the shaft). The profile run (pma) declutches the spare engine, which
/// then reports no power below its anti-stall speed (in a launch), where a
/// coupled engine reports its own: the DP decides which engines couple and
/// must not inherit the profile's clutches. The replay checks the live
/// limits of each unit. Other topologies: `inputs` as they are.
fn as_coupled(p: &ValidParams, inputs: &Inputs) -> Inputs {
    let mut i = *inputs;
    if p.topology != Topology::Individual {
        return i;
    }
    let n = p.units.min(i.units.len());
    let best = i.units[..n]
        .iter()
        .filter(|u| !u.engine_fault && u.engine_running)
        .map(|u| u.engine_max_power_w)
        .fold(0.0f32, f32::max);
    for u in &mut i.units[..n] {
        if !u.engine_fault && u.engine_running {
            u.engine_max_power_w = best;
        }
    }
    i
}

/// Whether a unit of `inputs` plans without an engine (removed, or
/// faulted) while another has one: the units then carry different
/// machines, and the profile run's halts are not at idle ([`at_idle`]).
fn unit_without_engine(p: &ValidParams, inputs: &Inputs) -> bool {
    let planned = harness::planned_inputs(p, inputs);
    let n = p.units.min(planned.units.len());
    let units = &planned.units[..n];
    units.iter().any(|u| u.engine_fault) && units.iter().any(|u| !u.engine_fault)
}

/// [`as_running`] at a halt, with every engine that is not faulted at its
/// idle speed, its limit and PTO the plant's there. At a halt (gear in
/// neutral, clutch closed) the candidates keep the engines at the idle
/// governor's speed: the engine power balances its PTO and the MGs, which
/// the harness's shares put on the units that have an engine
/// ([`super::shares::mg_shares`]), so the replay idles. The profile run's
/// engines did not where a unit has no engine: the PMA's equal MG shares
/// at a halt leave the engine's unit a surplus that spins it up through
/// the halt (with one engine removed from ≈ 600 to 1500 rpm), and the
/// stages would price halt charging at a speed and a full-load power the
/// replay never has. With an engine on every unit the profile idles at
/// halts and its stages are taken as recorded.
fn at_idle(plant: &PlantModel, inputs: &Inputs) -> Inputs {
    let mut i = as_running(plant, inputs);
    let Some(idle) = plant.idle_speed_radps() else {
        return i;
    };
    let (max, pto) = plant.engine_if_running_w(idle, false);
    for u in &mut i.units {
        if !u.engine_fault {
            u.engine_speed_radps = idle as f32;
            u.mg_speed_radps = idle as f32;
            u.engine_max_power_w = max as f32;
            u.pto_power_w = pto as f32;
        }
    }
    i
}

/// Fuel mass flow (kg/s) and battery terminal power (W, all batteries) of
/// candidate `o` of `set` by the plant's maps.
pub fn plant_flows(plant: &PlantModel, set: &CandidateSet, o: &harness::Evaluated) -> (f64, f64) {
    let w = f64::from(set.mg_speed_radps);
    // (a one-engine split of individually operated units reports fewer
    // engines coupled than it has: the closed clutch counts all of them)
    let one_engine = o.candidate.clutch_closed
        && o.candidate.engine_on
        && set
            .model
            .is_some_and(|m| usize::from(o.evaluation.engines_coupled) < m.engines);
    (
        if one_engine {
            plant.fuel_one_engine_kgps(&o.candidate, w, o.spare_stopped)
        } else if o.spare_stopped {
            plant.fuel_one_idling_kgps(&o.candidate)
        } else {
            plant.fuel_kgps(&o.candidate, w)
        },
        plant.mg_electric_w(&o.candidate, &o.mg_shares, w) + f64::from(set.aux_w),
    )
}

/// Below this speed the train counts as standing for the stage
/// synchronisation of [`DpChooser`], m/s.
pub const MOVING_MPS: f64 = 0.1;

/// The DP's feedback policy in the closed loop (module docs, step 4).
///
/// The stages are the profile run's seconds; the replay may run ahead of or
/// behind that profile (another split gives another launch, the driver
/// recovers delays), so the stage of a period is found by distance, not by
/// time: while the train moves, the profile time at which the profile run
/// had travelled the replay's distance gives the offset `shift` between the
/// two clocks; standing (at a halt), the offset is held, so a halt lasts its
/// stages. Stage `k = ⌊(t − shift) / stage_s⌋`. Both odometers integrate the
/// measured speed over the periods.
#[derive(Debug, Clone)]
pub struct DpChooser {
    solution: Arc<DpSolution>,
    stage_s: f64,
    plant: PlantModel,
    pack: PlantPack,
    /// Profile odometer at the start of every stage, m (non-decreasing).
    profile_m: Arc<Vec<f64>>,
    odometer_m: f64,
    pointer: usize,
    shift_s: f64,
    fallback_s: f64,
    /// Periods in which no candidate had a finite cost-to-go (SOC off the
    /// grid): the chooser then used ECMS with `fallback_s`.
    pub fallbacks: u64,
    crank_stages: Option<usize>,
    all_running: bool,
    /// Time the engines have been cranking on the chooser's request, s
    /// (`None`: no start in progress).
    cranking_s: Option<f64>,
    last_t_s: f64,
    last_on: bool,
    last_mode: usize,
    braking_follows_engine: bool,
    /// The engine state counts the running engines of individually
    /// operated units (`quasi_static::engine_step_individual`).
    individual: bool,
    /// Engines running and engines there (not faulted), as last observed.
    running: (usize, usize),
    /// Time the spare has been cranking on the chooser's request while one
    /// engine runs, s (`None`: no start of the spare in progress).
    spare_cranking_s: Option<f64>,
    last_spare_start: bool,
}

impl DpChooser {
    /// The policy of `solution` (stages of `stage_s`, profile odometer
    /// `profile_m` at each stage's start) with the plant maps `plant`;
    /// `crank_stages` as the plan had it (the engine state of the search),
    /// `braking_follows_engine` with start/stop while cruising (braking keeps
    /// the engines running or stops them, [`Split::follows_engine`],
    /// [`Chooser::chooses_braking`]); `individual` when the plan's engine
    /// state counts the running engines of individually operated units.
    ///
    /// # Errors
    /// A train without a battery, or an odometer that is not one
    /// non-decreasing value per stage.
    pub fn new(
        solution: Arc<DpSolution>,
        stage_s: f64,
        plant: PlantModel,
        profile_m: Arc<Vec<f64>>,
        crank_stages: Option<usize>,
        braking_follows_engine: bool,
        individual: bool,
    ) -> anyhow::Result<Self> {
        let pack = plant
            .pack()
            .ok_or_else(|| anyhow::anyhow!("dp needs a train with a battery"))?;
        if profile_m.len() != solution.stages() || profile_m.windows(2).any(|w| w[1] < w[0]) {
            anyhow::bail!(
                "dp: the profile odometer needs one non-decreasing value per stage ({} stages, {} values)",
                solution.stages(),
                profile_m.len()
            );
        }
        Ok(DpChooser {
            solution,
            stage_s,
            plant,
            pack,
            profile_m,
            odometer_m: 0.0,
            pointer: 0,
            shift_s: 0.0,
            fallback_s: 2.5,
            fallbacks: 0,
            crank_stages,
            all_running: true,
            cranking_s: None,
            last_t_s: f64::NEG_INFINITY,
            last_on: true,
            last_mode: quasi_static::ENGINE_ON,
            braking_follows_engine,
            individual,
            running: (0, 0),
            spare_cranking_s: None,
            last_spare_start: false,
        })
    }

    /// The DP stage of the period at time `t_s` (the clocks' offset as
    /// [`Chooser::observe_speed`] last set it).
    pub fn stage_at(&self, t_s: f64) -> usize {
        let n = self.solution.stages();
        (((t_s - self.shift_s) / self.stage_s).max(0.0) as usize).min(n - 1)
    }

    /// The engine mode of the DP state the plant is in now: running, off,
    /// or cranking (a start the chooser requested in the previous period
    /// that has not completed), with the cranking stages left counted from
    /// the time since the request.
    fn engine_mode(&mut self, t_s: f64, dt_s: f64) -> usize {
        let Some(crank) = self.crank_stages else {
            return quasi_static::ENGINE_ON;
        };
        if self.all_running {
            self.cranking_s = None;
            self.spare_cranking_s = None;
            return quasi_static::ENGINE_ON;
        }
        if self.individual && self.running.0 > 0 {
            // one engine running, the spare stopped or cranking on the
            // chooser's request of the previous period
            self.cranking_s = None;
            let one = quasi_static::one_running(crank);
            let continued = self.last_spare_start && (t_s - self.last_t_s) <= 1.5 * dt_s;
            if !continued {
                self.spare_cranking_s = None;
                return one;
            }
            let elapsed = self.spare_cranking_s.map_or(dt_s, |c| c + dt_s);
            self.spare_cranking_s = Some(elapsed);
            let done = (elapsed / self.stage_s).floor() as usize;
            let remaining = crank.saturating_sub(done);
            // (the last cranking stage behaves as a start from one running)
            return if remaining <= 1 {
                one
            } else {
                quasi_static::spare_cranking(crank, remaining)
            };
        }
        self.spare_cranking_s = None;
        let continued = self.last_on && (t_s - self.last_t_s) <= 1.5 * dt_s;
        if !continued {
            self.cranking_s = None;
            return quasi_static::ENGINE_OFF;
        }
        let elapsed = self.cranking_s.map_or(dt_s, |c| c + dt_s);
        self.cranking_s = Some(elapsed);
        let done = (elapsed / self.stage_s).floor() as usize;
        let remaining = crank.saturating_sub(done);
        if remaining <= 1 {
            // The last cranking stage behaves as a start from off: the
            // engines run after this stage.
            quasi_static::ENGINE_OFF
        } else {
            quasi_static::engine_cranking(remaining)
        }
    }
}

impl Chooser for DpChooser {
    fn full_range(&self) -> bool {
        true
    }
    fn chooses_braking(&self) -> bool {
        self.braking_follows_engine
    }
    fn observe_speed(&mut self, t_s: f64, speed_mps: f64, dt_s: f64) {
        if speed_mps > MOVING_MPS {
            let p = &self.profile_m;
            while self.pointer + 1 < p.len() && p[self.pointer + 1] <= self.odometer_m {
                self.pointer += 1;
            }
            let a = p[self.pointer];
            let b = p.get(self.pointer + 1).copied().unwrap_or(a);
            let frac = if b > a {
                ((self.odometer_m - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            self.shift_s = t_s - (self.pointer as f64 + frac) * self.stage_s;
        }
        self.odometer_m += speed_mps.max(0.0) * dt_s;
    }
    fn observe_engines(&mut self, all_running: bool) {
        self.all_running = all_running;
    }
    fn observe_running(&mut self, running: usize, engines: usize) {
        self.running = (running, engines);
    }
    fn choose(&mut self, set: &CandidateSet, t_s: f64, soc: f64, dt_s: f64) -> usize {
        let k = self.stage_at(t_s);
        let d = self.stage_s;
        let cap = self.pack.capacity_as();
        // The harness asks a second time in the same period when the first
        // choice needs a coupled engine that is not running: it then applies
        // the second choice with the engines commanded on (the start).
        let again = self.crank_stages.is_some() && t_s == self.last_t_s;
        let mode = if again {
            self.last_mode
        } else {
            self.engine_mode(t_s, dt_s)
        };
        let crank = self.crank_stages;
        let sol = &self.solution;
        let pack = &self.pack;
        let plant = &self.plant;
        let m = set.list.len();
        let follows = self.braking_follows_engine;
        let individual = self.individual;
        // one engine running: the second call is the start of the spare
        let one_running = individual && crank.is_some_and(|c| mode >= quasi_static::one_running(c));
        // Options 0..m: the candidates as they are; m..2m: with a start request.
        let best = argmin(2 * m, |u| {
            let o = &set.list[u % m];
            let start = u >= m;
            if again && !start && (!o.candidate.engine_on || one_running) {
                return f64::INFINITY;
            }
            let split = split_of(o, follows, false);
            let step = match crank {
                Some(c) if individual => {
                    quasi_static::engine_step_individual(c, mode, &split, start)
                }
                _ => quasi_static::engine_step_with(crank, mode, &split, start),
            };
            let Some((next, fuelled)) = step else {
                return f64::INFINITY;
            };
            let (fuel, p_bat) = plant_flows(plant, set, o);
            let fuel = if fuelled { fuel } else { 0.0 };
            match quasi_static::battery_current_a(pack, soc, p_bat) {
                Some(cur) => fuel * d + sol.cost_to_go_in(k + 1, next, soc - cur * d / cap),
                None => f64::INFINITY,
            }
        });
        self.last_t_s = t_s;
        self.last_mode = mode;
        let best = best.map(|u| {
            if u < m {
                return u;
            }
            // A start with an engine-off split: in the second call the
            // harness commands the engines on with it; in the first, ask
            // for a coupled split so that the harness starts the engines and
            // asks again (without one, the split stays off).
            if again {
                return u - m;
            }
            // (one engine running: a split of every engine, so that the
            // harness starts the spare)
            (0..m)
                .find(|&i| {
                    let c = &set.list[i].candidate;
                    c.engine_on && c.clutch_closed && !set.list[i].spare_stopped
                })
                .unwrap_or(u - m)
        });
        self.last_on = best.is_none_or(|i| set.list[i].candidate.engine_on) || again;
        self.last_spare_start = again && one_running;
        match best {
            Some(i) => i,
            None => {
                self.fallbacks += 1;
                let s = self.fallback_s;
                argmin(set.list.len(), |i| {
                    let e = &set.list[i].evaluation;
                    f64::from(e.fuel_power_w) + s * f64::from(e.battery_internal_w)
                })
                .unwrap_or(0)
            }
        }
    }
}
