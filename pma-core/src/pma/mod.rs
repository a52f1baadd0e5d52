//! The controller: configuration, state, and the fixed-step entry point
//! (Fig. 8 signal flow). One [`Pma::step`] per period `Ts`, one module per
//! stage:
//! 1. sanitise the inputs, cross-check battery signals and gears
//!    ([`inputs`], [`crate::faults`]);
//! 2. decide Safe mode (a battery faulty, disconnected or implausible; left
//!    after `safe_mode_exit_s` without such a fault) ([`safe_mode`]);
//! 3. aggregate the units' limits for the topology (totals, `count ×
//!    smallest` for equal shares) ([`aggregate`]);
//! 4. drive event ([`crate::drive_event`]), SOC window and SOC control
//!    ([`crate::soc_control`]), feasible modes ([`crate::modes`]) (here);
//! 5. acceleration/cruising: power vector ([`crate::power_vector`]) and Ω
//!    optimisation ([`crate::split`]) ([`traction`]); deceleration and
//!    halt: the rules ([`rules`]); Safe mode: its own split ([`safe_mode`]);
//! 6. start/stop: the engines run unless the chosen mode lets them stay off;
//!    a coupled split that needs an engine that is not running yet starts it
//!    and drives electrically meanwhile ([`traction`], [`rules`]);
//! 7. gear ([`crate::gear`]), distribution ([`crate::distribution`]), every
//!    demand clamped to the limit its unit reported ([`commands`]); ϱ update
//!    ([`crate::charge_factor`]), battery-power prediction and diagnostics
//!    ([`accounts`]).
//!
//! `step` has no failure path: every arithmetic result is finite for finite
//! sanitised inputs, and a last guard replaces any non-finite output by 0.
//! Every stage function is called once per step and inlined into it. The
//! inputs are sanitised in place ([`Pma::step`] copies the caller's once,
//! [`Pma::step_in_place`] not at all); the step owns the battery arrays and
//! the aggregate, and hands them and the inputs to the stages by reference;
//! a stage returns only a flag, a split with its mode, or the unit commands
//! with their sums, so no stage copies the inputs on the way (on the ECU a
//! copy of `Inputs` is a 300-byte `memcpy`, ≈ 250 instructions: `cargo
//! xtask wcet` shows it).

mod accounts;
mod aggregate;
mod commands;
mod inputs;
mod rules;
mod safe_mode;
mod traction;

use crate::charge_factor::ChargeFactor;
use crate::drive_event::DriveEventClassifier;
use crate::efficiency::{BatteryAtSoc, EngineAtSpeed, MgGroup};
use crate::faults::{Plausibility, Sanitizer};
use crate::gear::GearSelector;
use crate::individual;
use crate::minmax::{fmax, fmin};
use crate::modes::{feasible, ModeState, SocWindow};
use crate::params::{Topology, ValidParams};
use crate::power_vector::{self, Candidate};
use crate::route::{PreviewError, RouteConfig, RoutePlanner, RoutePreview};
use crate::signals::{DriveEvent, FaultFlags, Inputs, Mode, Outputs, MAX_UNITS};
use crate::soc_control::SocControl;
use crate::split::SystemModel;
use aggregate::{aggregate, Aggregate};
use inputs::Health;

/// The power management algorithm with `K` grid candidates per step (plus
/// the pure-ICE and pure-electric splits when feasible).
///
/// ```
/// use pma_core::{params::Params, signals::Inputs, Pma};
/// let mut pma: Pma = Pma::new(Params::vt642().validate().unwrap());
/// let out = pma.step(&Inputs::default()); // all-zero inputs: a dead battery
/// assert!(out.faults.contains(pma_core::signals::FaultFlags::SAFE_MODE));
/// assert!(out.units.iter().all(|u| u.mg_power_w == 0.0));
/// ```
#[derive(Clone, Debug)]
pub struct Pma<const K: usize = 64> {
    p: ValidParams,
    s: State,
}

#[derive(Clone, Copy, Debug)]
struct State {
    sanitizer: Sanitizer,
    plaus: Plausibility,
    events: DriveEventClassifier,
    window: SocWindow,
    soc_ctl: SocControl,
    rho: ChargeFactor,
    rho_started: bool,
    gear: GearSelector,
    engine_plan_max_w: [f32; MAX_UNITS],
    last_gear_request: [u8; MAX_UNITS],
    safe: bool,
    safe_clear_s: f32,
    /// η_ICE·η_MG of the previous step when the engine charged the battery, else 0.
    charge_path_efficiency: f32,
    /// The previous step was an optimised (acceleration/cruising) split.
    prev_traction_split: bool,
    /// Its clutch state.
    prev_clutch_closed: bool,
    /// Willans line at idle speed (a parameter: built once).
    engine_idle: EngineAtSpeed,
    /// The route planner (`pma-route`; off: the publication's PMA).
    route: RoutePlanner,
}

impl State {
    fn new(p: &ValidParams) -> Self {
        let e_total = p.battery_energy_100_j * p.batteries as f32;
        State {
            sanitizer: Sanitizer::new(p),
            plaus: Plausibility::new(p),
            events: DriveEventClassifier::new(p),
            window: SocWindow::new(p.soc_min, p.soc_max, p.soc_hysteresis),
            soc_ctl: SocControl::new(p, e_total),
            rho: ChargeFactor::new(0.0, p.charge_factor_initial, p.charge_factor_min),
            rho_started: false,
            gear: GearSelector::new(p),
            engine_plan_max_w: [0.0; MAX_UNITS],
            last_gear_request: [0; MAX_UNITS],
            safe: false,
            safe_clear_s: 0.0,
            charge_path_efficiency: 0.0,
            prev_traction_split: false,
            prev_clutch_closed: true,
            engine_idle: EngineAtSpeed::new(&p.maps, p.engine_idle_speed_radps),
            route: RoutePlanner::new(p),
        }
    }
}

#[inline]
fn finite_or_zero(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

impl<const K: usize> Pma<K> {
    /// A controller in its initial state (drive event halt, ϱ = ϱ_0,
    /// F_Rec = F_Rec^0, trigger idle).
    pub fn new(params: ValidParams) -> Self {
        Pma {
            s: State::new(&params),
            p: params,
        }
    }

    /// Back to the initial state (the route mode stays as set, its plan
    /// is cleared).
    pub fn reset(&mut self) {
        let (enabled, config) = (self.s.route.enabled, self.s.route.config);
        self.s = State::new(&self.p);
        self.s.route.enabled = enabled;
        self.s.route.config = config;
    }

    /// Route mode (`pma-route`, [`crate::route`]): `Some` plans the SOC
    /// target from the route previews with these departures, `None` is the
    /// publication's PMA (the default).
    pub fn set_route_mode(&mut self, config: Option<RouteConfig>) {
        self.s.route.enabled = config.is_some();
        self.s.route.config = config.unwrap_or(RouteConfig::PLAN_ONLY);
    }

    /// A new route preview (at a low rate, off the step frame): checked and
    /// planned; a refused one clears the plan (fixed SOC_Trg until the next
    /// valid one).
    ///
    /// # Errors
    /// The field and rule the preview broke.
    pub fn update_route(&mut self, preview: &RoutePreview) -> Result<(), PreviewError> {
        self.s.route.update(preview)
    }

    /// The route planner (its status, plan and odometer).
    pub fn route(&self) -> &RoutePlanner {
        &self.s.route
    }

    /// New parameters and the initial state, in place (no second controller
    /// on the stack: what the firmware does on a `Configure` frame).
    pub fn reconfigure(&mut self, params: ValidParams) {
        self.p = params;
        self.reset();
    }

    /// The parameters.
    pub fn params(&self) -> &ValidParams {
        &self.p
    }

    /// Present charge factor ϱ.
    pub fn charge_factor(&self) -> f32 {
        self.s.rho.rho
    }

    /// The charge-factor accounts (E*_BAT, E*_ChrgFuel).
    pub fn charge_factor_state(&self) -> &ChargeFactor {
        &self.s.rho
    }

    /// Present recuperation correction factor F_Rec.
    pub fn f_rec(&self) -> f32 {
        self.s.soc_ctl.f_rec
    }

    /// The SOC control block (trigger state, F_Rec, brake prediction).
    pub fn soc_control(&self) -> &SocControl {
        &self.s.soc_ctl
    }

    /// Present drive event.
    pub fn drive_event(&self) -> DriveEvent {
        self.s.events.event
    }

    /// Safe mode active.
    pub fn safe_mode(&self) -> bool {
        self.s.safe
    }

    /// The SOC window with its locks.
    pub fn soc_window(&self) -> &SocWindow {
        &self.s.window
    }

    /// Tells the current-sensor power balance what the commands actually
    /// applied after the last [`Pma::step`] draw from battery `j`: its
    /// terminal power, W (+ discharging). A supervisory layer that replaces
    /// the split (the host simulation's benchmark strategies) calls it;
    /// otherwise the next step would judge the measured current against a
    /// command that was never sent. Indices past the batteries are ignored.
    pub fn applied_battery_power(&mut self, j: usize, terminal_power_w: f32) {
        self.s.plaus.repredict_battery_power(j, terminal_power_w);
    }

    /// What the controller has learnt (ϱ's accounts, F_Rec, the charge
    /// trigger), to keep across a reset; off the step path.
    pub fn learnt_state(&self) -> crate::learnt::LearntState {
        crate::learnt::LearntState {
            stored_j: self.s.rho.stored_j,
            fuel_j: self.s.rho.fuel_j,
            rho: self.s.rho.rho,
            rho_started: self.s.rho_started,
            f_rec: self.s.soc_ctl.f_rec,
            charging: self.s.soc_ctl.state == crate::soc_control::TriggerState::Charging,
        }
    }

    /// Imports a learnt state after validating it against the parameters;
    /// a refused state leaves the controller untouched.
    ///
    /// # Errors
    /// [`crate::learnt::LearntError::OutOfRange`].
    pub fn restore(
        &mut self,
        l: &crate::learnt::LearntState,
    ) -> Result<(), crate::learnt::LearntError> {
        l.validate(&self.p)?;
        self.s.rho.stored_j = l.stored_j;
        self.s.rho.fuel_j = l.fuel_j;
        self.s.rho.rho = l.rho;
        self.s.rho_started = l.rho_started;
        self.s.soc_ctl.f_rec = l.f_rec;
        self.s.soc_ctl.state = if l.charging {
            crate::soc_control::TriggerState::Charging
        } else {
            crate::soc_control::TriggerState::Idle
        };
        Ok(())
    }

    /// One controller period. Never fails, never panics; every output is
    /// finite and every demand inside the limits the inputs reported.
    pub fn step(&mut self, inputs: &Inputs) -> Outputs {
        let mut x = *inputs;
        step_impl::<K>(&self.p, &mut self.s, &mut x)
    }

    /// [`Pma::step`] on inputs the caller gives up: they are sanitised in
    /// place (afterwards they hold the values the step used), which saves
    /// the copy of `Inputs` that `step` makes (on the ECU a 300-byte
    /// `memcpy`). The outputs are those of `step` bit for bit.
    ///
    /// ```
    /// use pma_core::{params::Params, signals::Inputs, Pma};
    /// let p = Params::vt642().validate().unwrap();
    /// let (mut a, mut b): (Pma, Pma) = (Pma::new(p.clone()), Pma::new(p));
    /// for (k, req) in [2e5f32, f32::NAN, 9e5, -4e5, f32::INFINITY].into_iter().enumerate() {
    ///     let mut x = Inputs::default();
    ///     x.traction_power_request_w = req;
    ///     x.vehicle_speed_mps = 5.0 * k as f32;
    ///     for b in x.batteries.iter_mut() {
    ///         (b.soc, b.voltage_v, b.connected) = (0.55, 650.0, true);
    ///         (b.max_discharge_current_a, b.max_charge_current_a) = (300.0, 300.0);
    ///     }
    ///     let want = a.step(&x);
    ///     let got = b.step_in_place(&mut x);
    ///     assert_eq!(format!("{got:?}"), format!("{want:?}"));
    ///     assert!(x.traction_power_request_w.is_finite()); // sanitised
    /// }
    /// ```
    pub fn step_in_place(&mut self, inputs: &mut Inputs) -> Outputs {
        step_impl::<K>(&self.p, &mut self.s, inputs)
    }
}

/// What stage 5/6 decided: the mode and the split, with what the
/// optimisation reports (nothing for the rules).
struct Decision {
    mode: Mode,
    cand: Candidate,
    omega_max: f32,
    evaluated: u16,
    psi_range: Option<(f32, f32)>,
    planned_traction: Option<f32>,
    /// Engines the split wants running (individual operation; 0: as
    /// distributed).
    engines_wanted: u8,
}

impl Decision {
    /// A split chosen by a rule, not by the optimisation.
    #[inline(always)]
    fn rule(mode: Mode, cand: Candidate) -> Self {
        Decision {
            mode,
            cand,
            omega_max: 0.0,
            evaluated: 0,
            psi_range: None,
            planned_traction: None,
            engines_wanted: 0,
        }
    }
}

/// What every stage after the aggregation knows of this step.
struct Situation<'a> {
    p: &'a ValidParams,
    a: &'a Aggregate,
    model: &'a SystemModel,
    event: DriveEvent,
    /// Sanitised traction request, W.
    p_req: f32,
    /// Every available engine is running.
    all_running: bool,
    /// Some MG can take part.
    electric: bool,
    /// PTO power of the running engines, W.
    pto_running: f32,
}

fn step_impl<const K: usize>(p: &ValidParams, s: &mut State, x: &mut Inputs) -> Outputs {
    // bounded by MAX_UNITS for the optimiser too (validated, but provably so here)
    let n = if p.units < MAX_UNITS {
        p.units
    } else {
        MAX_UNITS
    };
    let nb = if p.batteries < MAX_UNITS {
        p.batteries
    } else {
        MAX_UNITS
    };
    let n_ser = p.battery_cells_series as f32;

    // 1., 2. inputs, battery health and Safe mode
    let clean = s.sanitizer.sanitize(x, n, nb);
    let x = &*x;
    let mut flags = clean.flags;
    let mut h = Health {
        models: inputs::battery_models(p, x, nb),
        bat_ok: [false; MAX_UNITS],
        bat_on_link: [false; MAX_UNITS],
    };
    let safe_cause = inputs::check(p, s, x, &clean, n, nb, &mut h, &mut flags);
    let safe = safe_mode::latch(p, s, safe_cause);

    // 3. aggregate
    // Safe mode degrades per unit: a lost battery takes its MGs out; the
    // MGs of every battery still on the DC link (even one whose signals are
    // implausible) hold its terminal power at zero by generating its
    // auxiliaries, so no battery is charged or drained on an estimate the
    // controller cannot trust.
    let mg_bat = if safe { h.bat_on_link } else { h.bat_ok };
    let mut a = aggregate(p, s, x, &h.bat_ok, &mg_bat, &h.models, &mut flags);
    let lim = a.lim;
    let all_running = a.engines > 0 && a.engines_running == a.engines;

    // 4. event, SOC window, SOC control, modes
    let p_req = x.traction_power_request_w;
    let v = x.vehicle_speed_mps;
    s.window.update(a.soc_lowest, a.soc_highest);
    // The SOC window per battery for the distribution: with a battery per
    // unit, unequal MG shares must not discharge (charge) any battery the
    // window locks.
    let mut i = 0;
    let locked = safe || !s.window.discharge_ok() || !s.window.charge_ok();
    while locked && i < n && i < MAX_UNITS {
        let sh = &mut a.shares[i];
        sh.mg_fixed = safe;
        if sh.battery_bounded {
            let aux_i = x.batteries[i].aux_power_w;
            if !s.window.discharge_ok() {
                sh.pe_max_w = fmin(sh.pe_max_w, -aux_i);
            }
            if !s.window.charge_ok() {
                sh.pe_min_w = fmax(sh.pe_min_w, -aux_i);
            }
        }
        i += 1;
    }
    let event = s.events.update(p_req, v);
    let route_on = s.route.enabled;
    if route_on {
        s.soc_ctl.soc_target = s.route.step(v, p.ts_s, lim.aux_w);
        s.soc_ctl.planned_rec = s.route.kinetic;
        s.route.leg_cut = s.route.config.leg_budget
            && s.route
                .leg_uses_surplus(a.soc_mean, s.soc_ctl.soc_target, p.soc_trigger_band);
    }
    let soc_out = s.soc_ctl.update(event, v, x.grade_rad, a.soc_mean);
    let ms = ModeState {
        discharge_ok: s.window.discharge_ok(),
        charge_ok: s.window.charge_ok(),
        engine_available: a.engines > 0,
        electric_available: a.mgs > 0,
        mg_derated: a.derated,
        start_stop: p.start_stop,
        start_stop_soc_ok: a.soc_lowest > p.start_stop_soc_min && lim.mg_electric_max_w >= 0.0,
        safe,
    };
    let mut set = feasible(event, &ms);
    if route_on
        && s.route.config.charge_in_acceleration
        && event == DriveEvent::Acceleration
        && set.contains(Mode::PureIce)
        && a.mgs > 0
        && ms.charge_ok
    {
        set.insert(Mode::Charge);
    }
    let coupled_speed = fmax(a.mg_speed_radps, p.engine_idle_speed_radps);
    let model = SystemModel {
        engine: EngineAtSpeed::new(&p.maps, coupled_speed),
        engine_idle: s.engine_idle,
        engines: a.engines,
        mg: MgGroup::new(&p.maps, a.mg_speed_radps, a.mgs),
        battery: BatteryAtSoc::new(
            &p.maps,
            a.soc_mean,
            n_ser,
            p.battery_resistance_scale,
            a.battery_parallel,
        ),
        aux_w: lim.aux_w,
        individual: p.topology == Topology::Individual,
        engine_single_max_w: a.ice_single_min_w,
        spare_engines_stopped: individual::spare_engines_stopped(p.topology, p.start_stop),
    };
    let mg = &model.mg;
    let mg_range = power_vector::mg_range(&lim, mg);
    if a.mgs > 0 && !mg_range.2 {
        // battery limits and MG limits contradict: the battery limit cannot be kept
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
    }

    // 5./6. decide the split
    let electric = a.mgs > 0;
    let pto_running = if a.engines_running > 0 {
        lim.pto_w
    } else {
        0.0
    };
    let sit = Situation {
        p,
        a: &a,
        model: &model,
        event,
        p_req,
        all_running,
        electric,
        pto_running,
    };
    let d = if safe {
        Decision::rule(Mode::Safe, safe_mode::split(&sit, &mut flags))
    } else {
        match event {
            DriveEvent::Acceleration | DriveEvent::Cruising => {
                traction::split::<K>(&sit, s, set, &ms, &soc_out, mg_range, &mut flags)
            }
            DriveEvent::Deceleration => {
                let stop = route_on && s.route.config.stop_in_braking && ms.start_stop_soc_ok;
                rules::deceleration(&sit, s.window.charge_ok(), stop)
            }
            DriveEvent::Halt => {
                let trigger = soc_out.trigger && !(route_on && s.route.config.no_halt_charging);
                rules::halt(&sit, set, trigger, s.window.discharge_locked)
            }
        }
    };

    // 7. gear, distribution, limits; predictions, ϱ, outputs
    let cmd = commands::command(&sit, s, x, &d, n, safe, &mut flags);
    accounts::settle(&sit, s, x, &h, &d, &cmd, &soc_out, nb, safe, flags)
}
