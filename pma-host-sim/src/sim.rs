//! The closed loop: plant → strategy → plant at the controller period, with the
//! bookkeeping of the run summary.
//!
//! Every period `Ts` (default 10 ms):
//! 1. read the plant's measurements (sensors and present component limits);
//! 2. the driver turns the drive profile into a wheel-force request, which the
//!    plant's inverse driveline turns into the traction power request at the
//!    gearbox inputs (`P_Trac`);
//! 3. the strategy computes the command ([`Strategy::command`]);
//! 4. the command is checked against the limits reported in step 1
//!    ([`check_command`]);
//! 5. the plant integrates one period (sub-steps inside the plant where its
//!    dynamics need them) on the grade at the train's position.
//!
//! Nothing here is random and the order of floating-point operations is
//! fixed: the same inputs give a bit-identical [`Summary`] (`wall_s` aside).

use crate::calibration::Calibration;
use crate::report::series::Sample;
use crate::report::summary::{Summary, CONSTRAINT_TOL_ABS_W, CONSTRAINT_TOL_REL};
use crate::strategy::{start_stop_name, Request, Strategy};
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pma_core::signals::{DriveEvent, Mode};
use pma_plant::{DriverPhase, TrainCommand, TrainMeasurements};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::time::Instant;

/// Default sampling period of the time series, s.
pub const DEFAULT_SAMPLE_PERIOD_S: f64 = 1.0;

/// A loaded, checked scenario: track, train, controller calibration, period.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Track name for reports.
    pub track_name: String,
    /// Vehicle name for reports.
    pub vehicle_name: String,
    /// The track.
    pub track: pma_plant::Track,
    /// The train.
    pub train: pma_plant::TrainConfig,
    /// The controller's parameters calibrated from the train (λ of eq. 19 and
    /// the fuel density of every run's FC_Cor come from here).
    pub calibration: Calibration,
    /// The one timetable every strategy keeps on this track (DESIGN §6).
    pub timetable: crate::plant_glue::Timetable,
    /// Controller period Ts, s.
    pub dt_s: f64,
    /// Initial SOC of every battery, fraction.
    pub soc0: f64,
    /// Sampling period of the time series, s.
    pub sample_period_s: f64,
}

impl Scenario {
    /// Loads and checks the scenario of `spec`.
    ///
    /// # Errors
    /// Unknown names, unreadable or invalid files, out-of-range numbers.
    pub fn load(spec: &crate::scenario::ScenarioSpec) -> Result<Scenario> {
        crate::scenario::check_numbers(spec)?;
        let track = crate::scenario::load_track(&spec.track)?;
        let train = crate::scenario::load_vehicle(&spec.vehicle)?;
        Scenario::new(
            crate::scenario::display_name(&spec.track),
            crate::scenario::display_name(&spec.vehicle),
            track,
            train,
            spec.dt_s,
            spec.soc0,
        )
    }

    /// A scenario from loaded parts; `soc0 = None` starts at the SOC target.
    ///
    /// # Errors
    /// A train the controller cannot be calibrated for, or no timetable.
    pub fn new(
        track_name: String,
        vehicle_name: String,
        track: pma_plant::Track,
        train: pma_plant::TrainConfig,
        dt_s: f64,
        soc0: Option<f64>,
    ) -> Result<Scenario> {
        let calibration = Calibration::for_train(&train, dt_s)?;
        let timetable = crate::plant_glue::timetable(&track, &train)?;
        let soc0 = soc0.unwrap_or(f64::from(calibration.params.soc_target));
        Ok(Scenario {
            track_name,
            vehicle_name,
            track,
            train,
            calibration,
            timetable,
            dt_s,
            soc0,
            sample_period_s: DEFAULT_SAMPLE_PERIOD_S,
        })
    }
}

impl Scenario {
    /// The same track, timetable and period with another train (e.g. the
    /// conventional reference of the case study), calibrated anew.
    ///
    /// # Errors
    /// A train the controller cannot be calibrated for.
    pub fn with_train(
        &self,
        vehicle_name: &str,
        train: pma_plant::TrainConfig,
    ) -> Result<Scenario> {
        Ok(Scenario {
            vehicle_name: vehicle_name.to_string(),
            calibration: Calibration::for_train(&train, self.dt_s)?,
            train,
            ..self.clone()
        })
    }
}

/// The result of one run: its summary and its sampled time series.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The summary (DESIGN §7).
    pub summary: Summary,
    /// Samples every [`Scenario::sample_period_s`].
    pub series: Vec<Sample>,
}

/// A progress bar on stderr, hidden when stderr is not a terminal.
pub fn progress_bar(len_s: f64, label: &str) -> ProgressBar {
    let bar =
        ProgressBar::with_draw_target(Some(len_s.max(1.0) as u64), ProgressDrawTarget::hidden());
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
        if let Ok(style) =
            ProgressStyle::with_template("{prefix:>24} [{bar:40}] {pos:>5}/{len} s simulated")
        {
            bar.set_style(style.progress_chars("=> "));
        }
    }
    bar.set_prefix(label.to_string());
    bar
}

/// Counts, for one step, how many limits the command breaks.
///
/// Per unit: engine power in `[0, limit]` with the limit the controller was
/// given ([`crate::mapping::engine_limit_w`]; 0 when commanded off) — only
/// checked with the clutch closed, since with the clutch open the plant runs
/// the engine on its idle governor and ignores the demand; MG power in `[−mg_max_generator_power_w,
/// mg_max_motor_power_w]`; gearbox input power (engine share through a closed
/// clutch minus its PTO, plus MG) in `[gearbox_min_power_w,
/// gearbox_max_power_w]`; friction brake power `>= 0`. And while the request
/// is a traction request and the strategy called it feasible, the power
/// reaching the gearbox inputs equals the request: `Σ (P_ICE − PTO) + P_MG =
/// P_Trac`, i.e. `P_ICE + P_MG = P_D` of eq. (21), with the engine share
/// counted only through a closed clutch. Each comparison
/// allows [`CONSTRAINT_TOL_ABS_W`] + [`CONSTRAINT_TOL_REL`]·|limit|. Returns
/// `true` when any limit is broken (a step counts once).
pub fn check_command(
    m: &TrainMeasurements,
    cmd: &TrainCommand,
    request_w: f64,
    demand_infeasible: bool,
) -> bool {
    let tol = |limit: f64| CONSTRAINT_TOL_ABS_W + CONSTRAINT_TOL_REL * limit.abs();
    let mut bad = false;
    let mut delivered = 0.0;
    for (u, c) in m.units.iter().zip(cmd.units.iter()) {
        let limit = crate::mapping::engine_limit_w(m, u);
        let engine_max = if c.engine_on { limit } else { 0.0 };
        // `[−tol(0), MAX]` fails NaN and both infinities: `is_finite` without its integer tests
        if !(-tol(0.0)..=f64::MAX).contains(&c.engine_power_w)
            || (c.clutch_closed && c.engine_power_w > engine_max + tol(engine_max))
        {
            bad = true;
        }
        if !c.mg_power_w.is_finite()
            || c.mg_power_w > u.mg_max_motor_power_w + tol(u.mg_max_motor_power_w)
            || c.mg_power_w < -u.mg_max_generator_power_w - tol(u.mg_max_generator_power_w)
        {
            bad = true;
        }
        let engine_to_shaft = if c.clutch_closed {
            c.engine_power_w - u.pto_power_w
        } else {
            0.0
        };
        let shaft = engine_to_shaft + c.mg_power_w;
        if c.gear != 0
            && (shaft > u.gearbox_max_power_w + tol(u.gearbox_max_power_w)
                || shaft < u.gearbox_min_power_w - tol(u.gearbox_min_power_w))
        {
            bad = true;
        }
        delivered += shaft;
    }
    if !(-tol(0.0)..=f64::MAX).contains(&cmd.friction_brake_power_w) {
        bad = true;
    }
    if request_w > 0.0 && !demand_infeasible && (delivered - request_w).abs() > tol(request_w) {
        bad = true;
    }
    bad
}

/// Turns the strategy's friction-brake power (the share of the braking
/// request, on the gearbox-input scale of `P_Trac`, that the electric path
/// does not take) into a friction-brake force at the wheels: the same share of
/// the driver's wheel-force request. A power command would vanish at low
/// speed (the plant divides it by `max(v, 1 m/s)`), so the train could not
/// stop; the share keeps the driver's deceleration at every speed.
pub fn apply_friction_brake(cmd: &mut TrainCommand, request: &Request) {
    let p = cmd.friction_brake_power_w;
    if p > 0.0 && request.traction_power_w < 0.0 && request.wheel_force_n < 0.0 {
        let share = (p / -request.traction_power_w).min(1.0);
        cmd.friction_brake_force_n += share * -request.wheel_force_n;
        cmd.friction_brake_power_w = 0.0;
    }
}

/// Runs `strategy` over the scenario's journey.
///
/// # Errors
/// The plant rejects the train, or the journey does not finish within three
/// times its scheduled duration (a strategy that stalls the train).
pub fn run<S: Strategy + ?Sized>(
    sc: &Scenario,
    strategy: &mut S,
    progress: Option<&ProgressBar>,
) -> Result<RunOutput> {
    run_with_plant_hook(sc, strategy, progress, |_| {})
}

/// [`run`] with `plant_hook` called on the train at the start of every
/// period, before its measurements are read (fault injection,
/// [`crate::fault_injection`]).
///
/// # Errors
/// As [`run`].
pub fn run_with_plant_hook<S: Strategy + ?Sized, H: FnMut(&mut pma_plant::Train)>(
    sc: &Scenario,
    strategy: &mut S,
    progress: Option<&ProgressBar>,
    mut plant_hook: H,
) -> Result<RunOutput> {
    let t0 = Instant::now();
    let dt = sc.dt_s;
    let mut train = pma_plant::Train::new(&sc.train, sc.soc0)?;
    let mut driver =
        crate::plant_glue::driver(&sc.track, &sc.timetable, &sc.train, strategy.drive_style())?;
    let scheduled = crate::plant_glue::scheduled_duration_s(&sc.timetable);
    let max_steps = ((3.0 * scheduled + 600.0) / dt).ceil() as u64;
    let sample_every = ((sc.sample_period_s / dt).round() as u64).max(1);
    let mut sample_countdown = 1;
    let soc_target = strategy.soc_target();

    let m0 = train.measurements();
    let soc_start = mean_soc(&m0);
    let start_position = m0.position_m;
    let (mut soc_min, mut soc_max) = (soc_start, soc_start);
    let mut max_dev_at_halts: f64 = 0.0;
    let mut mode_time = [0.0f64; Mode::COUNT];
    let mut traction_time = 0.0;
    let mut engine_on_time = 0.0;
    let mut constraint_violations = 0u64;
    let mut fault_steps = 0u64;
    let mut steps = 0u64;
    let mut recuperated_j = 0.0;
    let mut friction_brake_j = 0.0;
    let mut was_dwelling = true;
    let mut series = Vec::with_capacity((scheduled / sc.sample_period_s) as usize + 16);

    let mut grade_cache = pma_plant::SegmentCache::default();
    let mut cmd = TrainCommand::default();
    let mut request_hint = pma_plant::RequestHint::default();
    while !driver.finished() {
        plant_hook(&mut train);
        // the train's own measurements, read in place until it steps
        let m = train.measurements_ref();
        let grade = sc.track.grade_rad_cached(m.position_m, &mut grade_cache);
        let d = driver.step(dt, m.position_m, m.speed_mps, grade);
        if driver.finished() {
            break;
        }
        if steps >= max_steps {
            bail!(
                "{} on {}: the journey did not finish within {:.0} s (3 × the schedule + 600 s); stopped at {:.0} m",
                strategy.name(),
                sc.track_name,
                max_steps as f64 * dt,
                m.position_m
            );
        }
        let dwelling = d.phase == DriverPhase::Dwell;
        let request = Request {
            traction_power_w: train
                .gearbox_input_power_for_wheel_force_near(d.wheel_force_n, &mut request_hint),
            wheel_force_n: d.wheel_force_n,
            dwelling,
            grade_rad: grade,
            drive_event: crate::plant_glue::drive_event_of(d.phase),
        };
        let info = strategy.command_into(m, &request, dt, &mut cmd);
        if check_command(m, &cmd, request.traction_power_w, info.demand_infeasible) {
            constraint_violations += 1;
        }
        friction_brake_j += dt * cmd.friction_brake_power_w;
        apply_friction_brake(&mut cmd, &request);
        // The driver's holding brake at stops.
        cmd.friction_brake_force_n += d.holding_brake_n;
        if info.faults != 0 {
            fault_steps += 1;
        }
        if matches!(
            info.drive_event,
            DriveEvent::Acceleration | DriveEvent::Cruising
        ) {
            mode_time[info.mode.index()] += dt;
            traction_time += dt;
        }
        if request.traction_power_w < 0.0 {
            recuperated_j += dt
                * m.units
                    .iter()
                    .map(|u| (-u.mg_power_w).max(0.0))
                    .sum::<f64>();
        }
        engine_on_time += dt * m.units.iter().filter(|u| u.engine_running).count() as f64;
        let soc = mean_soc(m);
        soc_min = soc_min.min(soc);
        soc_max = soc_max.max(soc);
        if dwelling && !was_dwelling && !m.batteries.is_empty() {
            max_dev_at_halts = max_dev_at_halts.max((soc - soc_target).abs());
        }
        was_dwelling = dwelling;
        // every `sample_every`-th step from the first (a countdown, not `%`)
        sample_countdown -= 1;
        if sample_countdown == 0 {
            sample_countdown = sample_every;
            series.push(Sample {
                time_s: m.time_s,
                position_m: m.position_m,
                speed_mps: m.speed_mps,
                speed_limit_mps: d.speed_limit_mps,
                altitude_m: sc.track.altitude_m(m.position_m),
                request_w: request.traction_power_w,
                engine_power_w: cmd.units.iter().map(|u| u.engine_power_w).sum(),
                mg_power_w: cmd.units.iter().map(|u| u.mg_power_w).sum(),
                friction_brake_w: cmd.friction_brake_power_w,
                soc,
                soc_target,
                charge_factor: info.charge_factor,
                mode: info.mode,
                drive_event: info.drive_event,
                gear: cmd.units.first().map(|u| u.gear).unwrap_or(0),
                engines_on: m.units.iter().filter(|u| u.engine_running).count() as u8,
                fuel_l: train.fuel_kg() / sc.calibration.fuel_density_kgpl(),
                batteries: m
                    .batteries
                    .iter()
                    .map(|b| crate::report::series::BatterySample {
                        voltage_v: b.voltage_v,
                        current_a: b.current_a,
                        soc: b.soc,
                    })
                    .collect(),
            });
        }
        let time_s = m.time_s;
        train.step(dt, &cmd, grade);
        steps += 1;
        if let Some(bar) = progress {
            if steps % 2048 == 0 {
                bar.set_position(time_s as u64);
            }
        }
    }
    let speed_limit_violations = driver.speed_limit_violations();

    let m = train.measurements();
    let soc_end = mean_soc(&m);
    // The final arrival ends the last sequence: it counts as a halt.
    if !was_dwelling && !m.batteries.is_empty() {
        max_dev_at_halts = max_dev_at_halts.max((soc_end - soc_target).abs());
    }
    let fuel_kg = train.fuel_kg();
    let density = sc.calibration.fuel_density_kgpl();
    let lambda = sc
        .calibration
        .lambda_kg_per_soc(strategy.start_stop(), m.batteries.len());
    let fc_cor_kg = sc
        .calibration
        .corrected_fuel_kg(strategy.start_stop(), fuel_kg, &m0, &m);
    let mut mode_share = BTreeMap::new();
    for mode in Mode::ALL {
        let share = if traction_time > 0.0 {
            mode_time[mode.index()] / traction_time
        } else {
            0.0
        };
        mode_share.insert(mode.name().to_string(), share);
    }
    let ledger = crate::plant_glue::ledger_figures(&train);
    let summary = Summary {
        strategy: strategy.name().to_string(),
        start_stop: start_stop_name(strategy.start_stop()).to_string(),
        track: sc.track_name.clone(),
        vehicle: sc.vehicle_name.clone(),
        dt_s: dt,
        distance_m: m.position_m - start_position,
        duration_s: m.time_s,
        scheduled_duration_s: scheduled,
        fuel_l: fuel_kg / density,
        fuel_kg,
        fc_cor_l: fc_cor_kg / density,
        lambda_kg_per_soc: lambda,
        soc_start,
        soc_end,
        soc_min,
        soc_max,
        soc_target,
        max_soc_dev_at_halts: max_dev_at_halts,
        mode_share,
        traction_time_s: traction_time,
        engine_on_time_s: engine_on_time,
        recuperated_j,
        friction_brake_j,
        energy_balance_rel_error: ledger.relative_error,
        constraint_violations,
        speed_limit_violations,
        fault_steps,
        steps,
        wall_s: t0.elapsed().as_secs_f64(),
    };
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    Ok(RunOutput { summary, series })
}

/// Mean SOC over the batteries, fraction (the presets' batteries are
/// identical, so this is the capacity-weighted mean); 0 without a battery.
pub fn mean_soc(m: &TrainMeasurements) -> f64 {
    if m.batteries.is_empty() {
        0.0
    } else {
        m.batteries.iter().map(|b| b.soc).sum::<f64>() / m.batteries.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pma_plant::{UnitCommand, UnitMeasurements};

    fn meas() -> TrainMeasurements {
        let u = UnitMeasurements {
            engine_running: true,
            engine_max_power_w: 300_000.0,
            engine_max_power_at_mg_speed_w: 350_000.0,
            pto_power_w: 10_000.0,
            mg_max_motor_power_w: 200_000.0,
            mg_max_generator_power_w: 150_000.0,
            gearbox_max_power_w: 400_000.0,
            gearbox_min_power_w: -400_000.0,
            gear: 3,
            clutch_closed: true,
            ..UnitMeasurements::default()
        };
        TrainMeasurements {
            speed_mps: 10.0,
            units: vec![u, u],
            ..TrainMeasurements::default()
        }
    }

    fn cmd(engine: f64, mg: f64) -> TrainCommand {
        let u = UnitCommand {
            engine_on: true,
            engine_power_w: engine,
            mg_power_w: mg,
            clutch_closed: true,
            gear: 3,
        };
        TrainCommand {
            units: vec![u, u],
            ..TrainCommand::default()
        }
    }

    #[test]
    fn feasible_split_passes_the_check() {
        // Request 500 kW: per unit 150 kW engine to the shaft (+10 kW PTO) + 100 kW MG.
        let m = meas();
        assert!(!check_command(
            &m,
            &cmd(160_000.0, 100_000.0),
            500_000.0,
            false
        ));
        // Within the tolerance (1 W + 1e-4 × 500 kW = 51 W).
        assert!(!check_command(
            &m,
            &cmd(160_020.0, 100_000.0),
            500_000.0,
            false
        ));
    }

    #[test]
    fn each_broken_limit_is_counted() {
        let m = meas();
        // Engine above the limit at the MG speed (350 kW while moving).
        assert!(check_command(
            &m,
            &cmd(351_000.0, -180_000.0),
            320_000.0,
            true
        ));
        // MG above its motor limit, and below its generator limit.
        assert!(check_command(
            &m,
            &cmd(10_000.0, 201_000.0),
            402_000.0,
            true
        ));
        assert!(check_command(
            &m,
            &cmd(200_000.0, -151_000.0),
            98_000.0,
            true
        ));
        // Gearbox input above its limit.
        assert!(check_command(
            &m,
            &cmd(310_000.0, 150_000.0),
            900_000.0,
            true
        ));
        // Demand not met although called feasible: 2 × 250 kW for a 600 kW request.
        assert!(check_command(
            &m,
            &cmd(160_000.0, 100_000.0),
            600_000.0,
            false
        ));
        // The same shortfall flagged infeasible is not a violation.
        assert!(!check_command(
            &m,
            &cmd(160_000.0, 100_000.0),
            600_000.0,
            true
        ));
        // Negative friction brake, non-finite demand.
        let mut c = cmd(160_000.0, 100_000.0);
        c.friction_brake_power_w = -10.0;
        assert!(check_command(&m, &c, 500_000.0, false));
        assert!(check_command(&m, &cmd(f64::NAN, 0.0), 0.0, true));
    }

    #[test]
    fn each_unit_is_checked_on_its_own() {
        // twins pass together
        assert!(!check_command(
            &meas(),
            &cmd(160_000.0, 100_000.0),
            0.0,
            true
        ));
        // only the second unit's MG above its limit: its command differs
        let mut c = cmd(160_000.0, 100_000.0);
        c.units[1].mg_power_w = 201_000.0;
        assert!(check_command(&meas(), &c, 0.0, true));
        // the same command, only the second unit's limit lower
        let mut m = meas();
        m.units[1].mg_max_motor_power_w = 90_000.0;
        assert!(check_command(&m, &cmd(160_000.0, 100_000.0), 0.0, true));
        // a first unit that breaks a limit and a second that does not
        let mut c = cmd(160_000.0, 100_000.0);
        c.units[0].engine_power_w = f64::INFINITY;
        assert!(check_command(&meas(), &c, 0.0, true));
        // the delivered power sums both shafts: 2 × (150 kW + 100 kW) against 500 kW
        let mut c = cmd(160_000.0, 100_000.0);
        c.units[1].engine_power_w = 150_000.0; // 140 kW to the shaft: 490 kW in all
        assert!(check_command(&meas(), &c, 500_000.0, false));
        assert!(!check_command(&meas(), &c, 490_000.0, false));
    }

    #[test]
    fn open_clutch_ignores_the_engine_demand() {
        let m = meas();
        let mut c = cmd(500_000.0, 100_000.0);
        for u in c.units.iter_mut() {
            u.clutch_closed = false;
        }
        // Pure electric: the MGs deliver the 200 kW request; the engine idles.
        assert!(!check_command(&m, &c, 200_000.0, false));
    }

    #[test]
    fn friction_brake_becomes_a_force_share() {
        let req = Request {
            traction_power_w: -100_000.0,
            wheel_force_n: -50_000.0,
            dwelling: false,
            grade_rad: 0.0,
            drive_event: DriveEvent::Deceleration,
        };
        let mut c = cmd(10_000.0, -60_000.0);
        c.friction_brake_power_w = 40_000.0;
        apply_friction_brake(&mut c, &req);
        assert_eq!(c.friction_brake_power_w, 0.0);
        assert!((c.friction_brake_force_n - 20_000.0).abs() < 1e-9);
    }
}
