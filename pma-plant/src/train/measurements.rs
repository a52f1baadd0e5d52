//! Stage 3 of the step: the sensors and the component limits valid for the
//! next step, as each component reports them.

use super::{Train, TrainMeasurements};
use crate::config::MAX_UNITS;
use crate::engine::EngineState;
use crate::gearbox::Traction;
use crate::power_unit::UnitMeasurements;

/// What `update_measurements` writes of a unit's measurements, from a twin's
/// (the same configuration and state give the same values).
#[inline]
fn copy_unit_limits(from: &UnitMeasurements, to: &mut UnitMeasurements) {
    to.engine_speed_radps = from.engine_speed_radps;
    to.mg_speed_radps = from.mg_speed_radps;
    to.turbine_speed_radps = from.turbine_speed_radps;
    to.engine_running = from.engine_running;
    to.engine_starting = from.engine_starting;
    to.engine_fault = from.engine_fault;
    to.gear = from.gear;
    to.clutch_closed = from.clutch_closed;
    to.engine_max_power_w = from.engine_max_power_w;
    to.engine_max_power_at_mg_speed_w = from.engine_max_power_at_mg_speed_w;
    to.aux_generator_shaft_power_w = from.aux_generator_shaft_power_w;
    to.pto_power_w = from.pto_power_w;
    if !from.engine_running {
        // written only for an engine that is not running
        to.engine_power_w = from.engine_power_w;
    }
    to.mg_max_motor_power_w = from.mg_max_motor_power_w;
    to.mg_max_generator_power_w = from.mg_max_generator_power_w;
    to.mg_temperature_k = from.mg_temperature_k;
    to.mg_derated = from.mg_derated;
    to.mg_fault = from.mg_fault;
    to.gearbox_max_power_w = from.gearbox_max_power_w;
    to.gearbox_min_power_w = from.gearbox_min_power_w;
}

impl Train {
    pub(super) fn update_measurements(&mut self) {
        self.update_measurements_after(&[false; MAX_UNITS]);
    }

    /// [`Train::update_measurements`] after a step whose last sub-step
    /// found the units `stepped_twins` twins of unit 0 (they still are: the
    /// same state stepped alike).
    pub(super) fn update_measurements_after(&mut self, stepped_twins: &[bool; MAX_UNITS]) {
        let v = self.speed;
        let out = &mut self.meas;
        out.time_s = self.time;
        out.speed_mps = v;
        out.position_m = self.position;
        out.acceleration_mps2 = self.accel;
        out.wheel_force_n = self.wheel_force;
        out.friction_brake_force_n = self.fb_force;
        out.aux_power_w = self.cfg.auxiliaries.electric_power_w;
        out.saturated_steps = self.saturated_steps;
        out.saturated = self.saturated;
        let r = self.cfg.vehicle.wheel_radius_m;
        let f_share = self.f_share;
        let twins = self.measurement_twins(stepped_twins);
        for k in 0..self.units.len() {
            if twins[k] {
                // unit 0's measurements in place (a twin has k >= 1)
                let (first, rest) = self.meas.units.split_at_mut(k);
                copy_unit_limits(&first[0], &mut rest[0]);
                continue;
            }
            let ratio = self.total_ratio(k, self.units[k].gear).unwrap_or(0.0);
            let eta = self.driveline_efficiency(k);
            let u = &mut self.units[k];
            let m = &mut self.meas.units[k];
            let running = matches!(u.engine_state, EngineState::Running) && !u.engine_fault;
            m.engine_speed_radps = u.engine_speed_radps;
            m.mg_speed_radps = u.shaft_speed_radps;
            m.turbine_speed_radps = if u.gear >= 1 { v * ratio / r } else { 0.0 };
            m.engine_running = running;
            m.engine_starting = matches!(u.engine_state, EngineState::Starting { .. });
            m.engine_fault = u.engine_fault;
            m.gear = u.gear;
            m.clutch_closed = u.clutch_closed;
            if let (Some(e), true) = (&u.cfg.engine, running) {
                let hints = &mut u.hints;
                m.engine_max_power_w =
                    e.full_load_power_near_w(u.engine_speed_radps, &mut hints.full_load_engine);
                m.engine_max_power_at_mg_speed_w = crate::clutch::engine_max_power_closed_w(
                    e,
                    u.engine_speed_radps,
                    u.shaft_speed_radps,
                    m.engine_max_power_w,
                    &mut hints.full_load_shaft,
                );
                m.aux_generator_shaft_power_w = if u.cfg.aux_generator {
                    self.aux_per_generator_w / self.cfg.auxiliaries.generator_efficiency
                } else {
                    0.0
                };
                m.pto_power_w = u.cfg.pto.power_near_w(u.engine_speed_radps, &mut hints.pto)
                    + m.aux_generator_shaft_power_w;
            } else {
                m.engine_max_power_w = 0.0;
                m.engine_max_power_at_mg_speed_w = 0.0;
                m.aux_generator_shaft_power_w = 0.0;
                m.pto_power_w = 0.0;
                m.engine_power_w = 0.0;
            }
            match (&u.cfg.motor_generator, &u.thermal) {
                (Some(mc), Some(th)) => {
                    let ok = !u.mg_fault && u.cfg.battery.is_some_and(|b| !self.batteries[b].fault);
                    let p = if ok {
                        th.max_command_power_w(mc, u.shaft_speed_radps)
                    } else {
                        0.0
                    };
                    m.mg_max_motor_power_w = p;
                    m.mg_max_generator_power_w = p;
                    m.mg_temperature_k = th.temperature_k;
                    m.mg_derated = th.derated;
                    m.mg_fault = !ok;
                }
                _ => {
                    m.mg_max_motor_power_w = 0.0;
                    m.mg_max_generator_power_w = 0.0;
                    m.mg_temperature_k = 0.0;
                    m.mg_derated = false;
                    m.mg_fault = true;
                }
            }
            let tr = if u.gear == 1 {
                let ws = crate::shaft::torque_speed_radps(u.shaft_speed_radps);
                let wt = v * ratio / r;
                let nu = if ws > 0.0 { (wt / ws).min(1.0) } else { 0.0 };
                u.cfg
                    .torque_converter
                    .torque_ratio
                    .eval_near(nu, &mut u.hints.converter.torque_ratio)
            } else {
                1.0
            };
            let t = Traction {
                force_share_n: f_share,
                wheel_radius_m: r,
                total_ratio: ratio,
                eta,
            };
            (m.gearbox_max_power_w, m.gearbox_min_power_w) = if u.gear == 0 {
                (0.0, 0.0)
            } else {
                let q = t.wheel_torque_quotients_memo(u.gear, &mut u.hints.traction);
                u.cfg
                    .gearbox
                    .input_power_limits_with_w(u.gear, u.shaft_speed_radps, &t, tr, q)
            };
        }
        for (b, bat) in self.batteries.iter().enumerate() {
            let lim = bat.limits();
            let bm = &mut self.meas.batteries[b];
            bm.soc = bat.soc;
            bm.voltage_v = bat.voltage_v;
            // the OCV at the present SOC, looked up when the SOC was set
            bm.ocv_v = bat.circuit().0;
            bm.current_a = bat.current_a;
            bm.max_discharge_current_a = lim.max_discharge_current_a;
            bm.max_charge_current_a = lim.max_charge_current_a;
            bm.max_discharge_power_w = lim.max_power_w;
            bm.max_charge_power_w = -lim.min_power_w;
            bm.connected = !bat.fault;
            bm.fault = bat.fault;
            if bat.fault {
                bm.aux_power_w = 0.0;
            } else if self.time == 0.0 {
                bm.aux_power_w = self.aux_per_battery_w;
            }
        }
    }

    /// Sensors and present limits after the last step (allocates the vectors;
    /// see [`Train::measurements_into`] for the allocation-free form and
    /// [`Train::measurements_ref`] for no copy at all).
    pub fn measurements(&self) -> TrainMeasurements {
        self.meas.clone()
    }

    /// Writes the measurements into `out`, reusing its vectors (no allocation
    /// once they have the right length).
    pub fn measurements_into(&self, out: &mut TrainMeasurements) {
        out.clone_from(&self.meas);
    }

    /// The measurements after the last step, as the train keeps them (what
    /// [`Train::measurements`] copies).
    #[inline]
    pub fn measurements_ref(&self) -> &TrainMeasurements {
        &self.meas
    }
}
