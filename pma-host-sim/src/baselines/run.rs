//! The baselines in the closed loop: the [`Strategy`] wrapper, the ECMS
//! tuning, the DP plan, and the registry entry used by
//! [`crate::strategies::build`].

use super::compare::DpReport;
use super::controller::{BaselineController, Chooser};
use super::dp::{self, DpOptions, DpSolution, SocGrid};
use super::dp_strategy::{build_stages, DpChooser};
use super::ecms::{Aecms, Ecms};
use super::equivalence::{tune_constant_factor, AdaptiveFactor, Tuning};
use super::harness::{check_topology, K};
use super::plant_model::PlantModel;
use super::profile::{Driveline, StageRecorder};
use super::quasi_static::QsProblem;
use crate::controller::{CoreController, Hooked};
use crate::mapping::{command_from_outputs, inputs_from_measurements};
use crate::sim::{self, RunOutput, Scenario};
use crate::strategies::pma::PmaStrategy;
use crate::strategy::{DriveStyle, Identity, Request, StartStop, StepInfo, Strategy};
use anyhow::{Context, Result};
use pma_core::params::{Topology, ValidParams};
use pma_plant::{TrainCommand, TrainMeasurements};
use std::sync::Arc;
use std::time::Instant;

/// A baseline controller as a closed-loop [`Strategy`].
#[derive(Debug, Clone)]
pub struct BaselineStrategy<C> {
    name: &'static str,
    controller: BaselineController<C>,
    units: usize,
    start_stop: StartStop,
    soc_target: f64,
}

impl<C: Chooser> BaselineStrategy<C> {
    /// The baseline `name` choosing with `chooser`, with `params`.
    pub fn new(name: &'static str, params: &ValidParams, chooser: C) -> Self {
        BaselineStrategy {
            name,
            controller: BaselineController::new(*params, chooser),
            units: params.units,
            start_stop: params.start_stop,
            soc_target: f64::from(params.soc_target),
        }
    }
    /// The controller.
    pub fn controller(&self) -> &BaselineController<C> {
        &self.controller
    }
}

impl<C: Chooser> Strategy for BaselineStrategy<C> {
    fn identity(&self) -> Identity {
        Identity {
            name: self.name,
            start_stop: self.start_stop,
            drive_style: DriveStyle::Hybrid,
            soc_target: self.soc_target,
        }
    }
    fn command(
        &mut self,
        m: &TrainMeasurements,
        request: &Request,
        _dt_s: f64,
    ) -> (TrainCommand, StepInfo) {
        let inputs = inputs_from_measurements(m, request.traction_power_w, request.grade_rad);
        let out = self.controller.step(&inputs);
        let info = StepInfo::from_outputs(&out, None);
        (command_from_outputs(&out, self.units), info)
    }
}

/// Search interval of the constant ECMS factor (widened by the search if
/// the charge-sustaining factor lies outside).
pub const ECMS_S_RANGE: (f64, f64) = (1.5, 4.0);
/// End-SOC tolerance of the ECMS tuning, fraction (0.1 percentage points).
pub const ECMS_SOC_TOL: f64 = 0.001;
/// Most journeys the ECMS tuning may run.
pub const ECMS_MAX_EVALS: usize = 14;

/// Tunes the constant ECMS factor on the scenario's journey (non-causal) and
/// returns the tuning with the run of the chosen factor.
///
/// # Errors
/// A failing run, or no charge-sustaining factor in the widened interval.
pub fn tune_ecms(sc: &Scenario, params: &ValidParams) -> Result<Tuning<RunOutput>> {
    check_topology(params)?;
    let t = tune_constant_factor(
        ECMS_S_RANGE.0,
        ECMS_S_RANGE.1,
        ECMS_SOC_TOL,
        ECMS_MAX_EVALS,
        |s| {
            let mut st = BaselineStrategy::new("ecms", params, Ecms { s });
            let out = sim::run(sc, &mut st, None)?;
            Ok((out.summary.soc_end - out.summary.soc_start, out))
        },
    )?;
    Ok(t)
}

/// DP settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DpSettings {
    /// Stage length, s (a multiple of the controller period).
    pub stage_s: f64,
    /// SOC grid points over `[SOC_min, SOC_max]`.
    pub soc_points: usize,
    /// Worker threads and progress bar.
    pub options: DpOptions,
    /// Half-width of the band around the start SOC in which the DP's end
    /// SOC is free, fraction (0: the end at the start SOC; see
    /// [`super::quasi_static::QsProblem::end_band_soc`]).
    pub end_band_soc: f64,
}

/// Cost-to-go of a SOC grid point from which no control is feasible, kg
/// (the soft infeasibility of [`DpOptions::infeasible_cost`]): about 500×
/// the fuel of the default journey, so the optimum never trades fuel for it.
pub const DP_INFEASIBLE_COST_KG: f64 = 1.0e4;

impl Default for DpSettings {
    /// 1 s stages, 501 SOC points (0.1 % SOC spacing over the default
    /// window 0.30–0.80), all cores, progress bar on a terminal, soft
    /// infeasibility [`DP_INFEASIBLE_COST_KG`].
    fn default() -> Self {
        DpSettings {
            stage_s: 1.0,
            soc_points: 501,
            options: DpOptions {
                infeasible_cost: Some(DP_INFEASIBLE_COST_KG),
                ..DpOptions::default()
            },
            end_band_soc: 0.0,
        }
    }
}

/// A solved DP, ready to replay.
#[derive(Debug, Clone)]
pub struct DpPlan {
    /// The cost-to-go of every stage.
    pub solution: Arc<DpSolution>,
    /// Stage length, s.
    pub stage_s: f64,
    /// What was computed.
    pub report: DpReport,
    /// The `pma` run that gave the profile (with individually operated
    /// units the synchronous PMA's, see [`plan_dp`]).
    pub pma_run: RunOutput,
    /// The plant maps of the quasi-static model.
    pub plant: PlantModel,
    /// The DP's own forward pass in the quasi-static model.
    pub trajectory: dp::DpTrajectory,
    /// The candidate the forward pass chose in each stage.
    pub chosen: Vec<super::quasi_static::Candidate>,
    /// The profile run's odometer at the start of every stage, m.
    pub profile_m: Arc<Vec<f64>>,
    /// Stages of cranking of an engine start, when the engine state is in
    /// the search (`None`: no candidate stops the engines).
    pub crank_stages: Option<usize>,
    /// Whether that engine state counts the running engines of
    /// individually operated units (the spare stopped).
    pub individual: bool,
}

/// Records the hybrid profile with one `pma` run, builds the quasi-static
/// stages and solves the DP (see [`super::dp_strategy`]).
///
/// # Errors
/// Unsupported topology, a failing run, a bad grid, or no feasible solution.
pub fn plan_dp(sc: &Scenario, params: &ValidParams, settings: &DpSettings) -> Result<DpPlan> {
    check_topology(params)?;
    let per_stage = (settings.stage_s / sc.dt_s).round();
    if per_stage.is_nan()
        || per_stage < 1.0
        || ((per_stage * sc.dt_s) - settings.stage_s).abs() > 1e-9 * settings.stage_s.max(1.0)
    {
        anyhow::bail!(
            "DP stage {} s is not a positive multiple of the controller period {} s",
            settings.stage_s,
            sc.dt_s
        );
    }
    let mut rec =
        StageRecorder::new(per_stage as usize, sc.dt_s).with_driveline(Driveline::of(&sc.train)?);
    // Individually operated units: the profile is recorded by the PMA with
    // the units synchronous. The DP decides itself how many engines couple;
    // the individual PMA's profile carries its own clutches (a spare
    // declutched at a launch cannot couple again below its anti-stall
    // speed) into the stages' demand: on the default journey its traction
    // energy is 1.9 % higher (167.6 against 164.5 kWh) and the DP's replay
    // 0.07 % dearer (README, "Individually operated power units").
    let profile_params = if params.topology == Topology::Individual {
        let mut q = *params.params();
        q.topology = Topology::Synchronous;
        crate::calibration::validate(&q, "DP profile parameters")?
    } else {
        *params
    };
    let pma_run = {
        let ctrl = Hooked {
            inner: pma_core::Pma::<K>::new(profile_params),
            hook: |i: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| rec.push(i, o),
        };
        let mut st = PmaStrategy::new(ctrl, &profile_params);
        sim::run(sc, &mut st, None).context("DP: recording the hybrid profile (pma run)")?
    };
    let records = rec.finish();
    let plant = PlantModel::new(&sc.train)?;
    let pack = plant
        .pack()
        .ok_or_else(|| anyhow::anyhow!("dp needs a train with a battery"))?;
    let stages = build_stages(params, &plant, &records, settings.stage_s);
    let soc0 = pma_run.summary.soc_start;
    let problem = QsProblem {
        stages: &stages,
        battery: &pack,
        soc_start: soc0,
        lambda_kg_per_soc: sc
            .calibration
            .lambda_kg_per_soc(params.start_stop, sc.train.batteries.len()),
        end_band_soc: settings.end_band_soc,
        crank_stages: super::quasi_static::any_engine_off(&stages)
            .then(|| super::quasi_static::crank_stages(plant.start_time_s(), settings.stage_s)),
        individual: pma_core::individual::spare_engines_stopped(params.topology, params.start_stop),
    };
    let grid = SocGrid::new(
        f64::from(params.soc_min),
        f64::from(params.soc_max),
        settings.soc_points,
    )?;
    let t0 = Instant::now();
    let solution = dp::solve(&problem, grid, settings.options)?;
    let backward_s = t0.elapsed().as_secs_f64();
    let traj = solution.forward(&problem, soc0).map_err(|e| {
        // Name the latest stage from which no grid point has a feasible
        // continuation: that is where the constraints break.
        let k = (0..stages.len())
            .rev()
            .find(|&k| solution.stage_values(k).iter().all(|v| v.is_infinite()));
        match k {
            Some(k) => {
                let r = &records[k];
                let detail: Vec<String> = stages[k]
                    .candidates
                    .iter()
                    .take(4)
                    .map(|c| {
                        format!(
                            "P_ICE {:.0} kW P_MG {:.0} kW → battery {:.0} kW, {:.0} A at SOC {:.2} (limits {:.0}/{:.0} A)",
                            c.split.engine_power_w / 1e3,
                            c.split.mg_power_w / 1e3,
                            c.battery_power_w / 1e3,
                            super::quasi_static::battery_current_a(&pack, soc0, c.battery_power_w).unwrap_or(f64::NAN),
                            soc0,
                            stages[k].max_discharge_a,
                            stages[k].max_charge_a
                        )
                    })
                    .collect();
                let detail = detail.join("; ");
                anyhow::anyhow!(
                    "{e}; stage {k} (t = {:.0} s, {:?}, request {:.0} kW, speed {:.1} m/s) has {} candidates and none is feasible from any SOC: {detail}",
                    k as f64 * settings.stage_s,
                    r.event,
                    r.inputs.traction_power_request_w / 1e3,
                    r.inputs.vehicle_speed_mps,
                    stages[k].candidates.len()
                )
            }
            None => {
                if std::env::var_os("PMA_DP_DEBUG").is_some() {
                    for k in 0..stages.len() {
                        let v = solution.stage_values(k);
                        let f: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_finite()).collect();
                        let r = &records[k];
                        eprintln!(
                            "stage {k} {:?} req {:.0} kW v {:.1} cands {} feasible grid {:?}..{:?} imax {:.0}/{:.0} pbat {:.0}..{:.0} kW",
                            r.event,
                            r.inputs.traction_power_request_w / 1e3,
                            r.inputs.vehicle_speed_mps,
                            stages[k].candidates.len(),
                            f.first().map(|&i| grid.value(i)),
                            f.last().map(|&i| grid.value(i)),
                            stages[k].max_discharge_a,
                            stages[k].max_charge_a,
                            stages[k].candidates.iter().map(|c| c.battery_power_w).fold(f64::INFINITY, f64::min) / 1e3,
                            stages[k].candidates.iter().map(|c| c.battery_power_w).fold(f64::NEG_INFINITY, f64::max) / 1e3
                        );
                    }
                }
                anyhow::anyhow!("{e}")
            }
        }
    })?;
    let report = DpReport {
        stages: stages.len(),
        stage_s: settings.stage_s,
        soc_points: settings.soc_points,
        soc_range: [grid.min(), grid.max()],
        candidates: stages.iter().map(|s| s.candidates.len()).max().unwrap_or(0),
        predicted_fuel_kg: traj.stage_cost,
        predicted_soc_end: traj.soc.last().copied().unwrap_or(soc0),
        predicted_cost_kg: traj.total_cost,
        value_kg: solution.cost_to_go(0, soc0),
        marginal_kg_per_soc: (solution.cost_to_go(0, soc0 - 0.01)
            - solution.cost_to_go(0, soc0 + 0.01))
            / 0.02,
        lambda_kg_per_soc: problem.lambda_kg_per_soc,
        end_band_soc: problem.end_band_soc,
        profile_fuel_qs_kg: records
            .iter()
            .map(|r| {
                let w = f64::from(r.inputs.units[0].mg_speed_radps);
                plant.fuel_kgps(&r.pma, w) * settings.stage_s
            })
            .sum(),
        profile_fuel_plant_kg: pma_run.summary.fuel_kg,
        backward_s,
        cost_to_go_bytes: solution.memory_bytes(),
    };
    Ok(DpPlan {
        solution: Arc::new(solution),
        stage_s: settings.stage_s,
        report,
        pma_run,
        plant,
        profile_m: Arc::new(records.iter().map(|r| r.odometer_m).collect()),
        crank_stages: problem.crank_stages,
        individual: problem.individual,
        chosen: traj
            .controls
            .iter()
            .zip(&stages)
            .map(|(&u, st)| st.candidates[u % st.candidates.len().max(1)])
            .collect(),
        trajectory: traj,
    })
}

/// The `dp` strategy replaying `plan`.
///
/// # Errors
/// A train without a battery.
pub fn dp_strategy(plan: &DpPlan, params: &ValidParams) -> Result<BaselineStrategy<DpChooser>> {
    Ok(BaselineStrategy::new(
        "dp",
        params,
        DpChooser::new(
            plan.solution.clone(),
            plan.stage_s,
            plan.plant.clone(),
            plan.profile_m.clone(),
            plan.crank_stages,
            params.start_stop == pma_core::params::StartStop::Always,
            plan.individual,
        )?,
    ))
}

/// The `aecms` strategy (causal) with the default law around the SOC target.
pub fn aecms_strategy(params: &ValidParams) -> BaselineStrategy<Aecms> {
    BaselineStrategy::new(
        "aecms",
        params,
        Aecms::new(AdaptiveFactor::new(f64::from(params.soc_target))),
    )
}

/// Builds the baseline `name` for the scenario (registry entry of
/// [`crate::strategies::build`]). `ecms` first tunes its factor on the
/// journey and `dp` first solves the DP: both are non-causal.
///
/// # Errors
/// Unknown name, unsupported topology, or a failing tuning/planning run.
pub fn build(name: &str, sc: &Scenario, params: &ValidParams) -> Result<Box<dyn Strategy>> {
    check_topology(params)?;
    Ok(match name {
        "ecms" => {
            let t = tune_ecms(sc, params)?;
            eprintln!(
                "ecms: constant equivalence factor s = {:.4} tuned over {} whole journeys to end at the start SOC (non-causal)",
                t.best.s,
                t.tried.len()
            );
            Box::new(BaselineStrategy::new("ecms", params, Ecms { s: t.best.s }))
        }
        "aecms" => Box::new(aecms_strategy(params)),
        "dp" => {
            let plan = plan_dp(sc, params, &DpSettings::default())?;
            eprintln!(
                "dp: {} stages × {} SOC points solved in {:.1} s (non-causal optimum, replayed as a feedback policy); \
                 quasi-static forward pass: fuel {:.3} kg, end SOC {:.4}, cost {:.3} kg (J_0 {:.3} kg); profile run (pma): fuel {:.3} kg in the plant, {:.3} kg in the quasi-static model",
                plan.report.stages,
                plan.report.soc_points,
                plan.report.backward_s,
                plan.report.predicted_fuel_kg,
                plan.report.predicted_soc_end,
                plan.report.predicted_cost_kg,
                plan.report.value_kg,
                plan.pma_run.summary.fuel_kg,
                plan.report.profile_fuel_qs_kg
            );
            Box::new(dp_strategy(&plan, params)?)
        }
        other => anyhow::bail!("unknown baseline `{other}` (known: ecms, aecms, dp)"),
    })
}
