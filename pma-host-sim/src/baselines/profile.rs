//! The DP's hybrid speed and demand profile: the `pma` run's controller
//! periods aggregated into DP stages ([`StageRecorder`] → [`StageRecord`]),
//! step 1 of [`super::dp_strategy`].
//!
//! Per stage of `stage_s` the recorder keeps the controller inputs of the
//! stage's middle period (gear, clutch, engine state, faults) with the
//! continuous inputs replaced by their stage means, the traction request by
//! the stage mean of the traction actually delivered, the majority drive
//! event and the odometer at the stage's start. With units whose gearbox
//! inputs differ in sign ([`Driveline`]) the delivered traction is what the
//! wheels get at equal force shares, not the sum of the gearbox inputs, so
//! that the PMA's own circulating power between the units does not enter the
//! DP's demand.

use pma_core::power_vector::Candidate;
use pma_core::signals::{DriveEvent, Inputs, Mode, Outputs, MAX_UNITS};

/// One recorded stage of the profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageRecord {
    /// Inputs of the middle period; continuous inputs are stage means, the
    /// traction request the stage mean of the delivered traction.
    pub inputs: Inputs,
    /// Majority drive event of the stage.
    pub event: DriveEvent,
    /// The PMA's own command in the middle period (totals over the units):
    /// the stage's candidate when the harness has none (the harness then
    /// keeps the PMA's command in the closed loop too).
    pub pma: Candidate,
    /// The PMA's mode in the middle period.
    pub pma_mode: Mode,
    /// Distance travelled at the start of the stage, m: the measured speed
    /// integrated over the periods (the odometer the replay keeps too).
    pub odometer_m: f64,
}

/// Aggregates the `pma` run's `(Inputs, Outputs)` into [`StageRecord`]s
/// (bounded memory: one record per stage).
#[derive(Debug, Clone)]
pub struct StageRecorder {
    per_stage: usize,
    dt_s: f64,
    count: usize,
    odometer_m: f64,
    stage_start_m: f64,
    request_sum_w: f64,
    sums: InputSums,
    events: [usize; 4],
    mid: Option<(Inputs, Outputs)>,
    last: Option<(Inputs, Outputs)>,
    driveline: Option<Driveline>,
    /// Finished stages.
    pub stages: Vec<StageRecord>,
}

/// The driveline efficiencies `η_GR η_Dif` of the train's units (pma-plant's
/// `driveline_efficiency`), with which [`StageRecorder`] takes out of the
/// profile's traction the power its run made circulate between the units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Driveline {
    eta: [f64; MAX_UNITS],
    units: usize,
}

impl Driveline {
    /// The driveline of `train`.
    ///
    /// # Errors
    /// More units than the controller has, or an efficiency outside (0, 1].
    pub fn of(train: &pma_plant::TrainConfig) -> anyhow::Result<Self> {
        let units = train.units.len();
        if units == 0 || units > MAX_UNITS {
            anyhow::bail!(
                "the DP's profile needs 1 to {MAX_UNITS} power units, `{}` has {units}",
                train.name
            );
        }
        let mut eta = [1.0; MAX_UNITS];
        for (e, u) in eta.iter_mut().zip(&train.units) {
            *e = u.gearbox.efficiency * train.vehicle.differential_efficiency;
            if !(*e > 0.0 && *e <= 1.0) {
                anyhow::bail!(
                    "the DP's profile needs driveline efficiencies in (0, 1], `{}` has {e}",
                    train.name
                );
            }
        }
        Ok(Driveline { eta, units })
    }

    /// The traction at the gearbox inputs, W, summed over the units, that
    /// puts the wheel power of the per-unit gearbox input powers `p_w` on
    /// the rails with the force shared equally over the units (the
    /// convention of the traction request, pma-plant
    /// `gearbox_input_power_for_wheel_force`), in locked gears: the wheels
    /// receive `W = Σ η_k·P_k` of the units that drive and `Σ P_k / η_k` of
    /// those that brake (η on the side of the power flow), and the request
    /// for `W` is `W / n · Σ 1/η_k` (`W ≥ 0`) or `W / n · Σ η_k`. Equal to
    /// `Σ P_k` when every unit drives (or every unit brakes); less when one
    /// unit's MG generates from the wheels what another unit's engine puts
    /// on them (the circulating power passes two drivelines).
    pub fn equal_share_w(&self, p_w: &[f64]) -> f64 {
        let n = self.units.min(p_w.len());
        let (eta, p) = (&self.eta[..n], &p_w[..n]);
        let wheel: f64 = p
            .iter()
            .zip(eta)
            .map(|(&x, &e)| if x >= 0.0 { e * x } else { x / e })
            .sum();
        if wheel >= 0.0 {
            wheel / n as f64 * eta.iter().map(|e| 1.0 / e).sum::<f64>()
        } else {
            wheel / n as f64 * eta.iter().sum::<f64>()
        }
    }
}

impl StageRecorder {
    /// A recorder for stages of `per_stage >= 1` controller periods of `dt_s`.
    pub fn new(per_stage: usize, dt_s: f64) -> Self {
        StageRecorder {
            per_stage: per_stage.max(1),
            dt_s,
            count: 0,
            odometer_m: 0.0,
            stage_start_m: 0.0,
            request_sum_w: 0.0,
            sums: InputSums::default(),
            events: [0; 4],
            mid: None,
            last: None,
            driveline: None,
            stages: Vec::new(),
        }
    }
    /// The recorder with the train's driveline: where the profile run's
    /// units drove and braked the wheels at once in a locked gear, the
    /// stage's traction is what the wheels received, at equal shares
    /// ([`Driveline::equal_share_w`]); without it, the sum of the units'
    /// gearbox inputs.
    pub fn with_driveline(mut self, driveline: Driveline) -> Self {
        self.driveline = Some(driveline);
        self
    }
    /// Adds one controller period.
    pub fn push(&mut self, inputs: &Inputs, outputs: &Outputs) {
        self.count += 1;
        self.odometer_m += f64::from(inputs.vehicle_speed_mps) * self.dt_s;
        self.request_sum_w += delivered_w(inputs, outputs, self.driveline.as_ref());
        self.sums.add(inputs);
        self.events[event_index(outputs.drive_event)] += 1;
        if self.count == self.per_stage.div_ceil(2) {
            self.mid = Some((*inputs, *outputs));
        }
        self.last = Some((*inputs, *outputs));
        if self.count == self.per_stage {
            self.close();
        }
    }
    fn close(&mut self) {
        if let Some((mut inputs, out)) = self.mid.take().or(self.last) {
            inputs.traction_power_request_w = (self.request_sum_w / self.count as f64) as f32;
            self.sums.mean_into(&mut inputs, self.count);
            let on = out.units.iter().any(|u| u.engine_on);
            let pma = Candidate {
                p_ice_w: out.units.iter().map(|u| u.engine_power_w).sum(),
                p_mg_w: out.units.iter().map(|u| u.mg_power_w).sum(),
                pto_w: if on {
                    inputs.units.iter().map(|u| u.pto_power_w).sum()
                } else {
                    0.0
                },
                clutch_closed: out.units[0].clutch_closed,
                engine_on: on,
            };
            let mut best = 0;
            for i in 1..4 {
                if self.events[i] > self.events[best] {
                    best = i;
                }
            }
            self.stages.push(StageRecord {
                inputs,
                event: EVENTS[best],
                pma,
                pma_mode: out.mode,
                odometer_m: self.stage_start_m,
            });
        }
        self.stage_start_m = self.odometer_m;
        self.count = 0;
        self.request_sum_w = 0.0;
        self.sums = InputSums::default();
        self.events = [0; 4];
    }
    /// Closes a partial last stage and returns the records.
    pub fn finish(mut self) -> Vec<StageRecord> {
        if self.count > 0 {
            self.close();
        }
        self.stages
    }
}

/// The traction power the period actually put into the gearbox inputs (W,
/// summed over the units): the engine share through a closed clutch minus
/// its PTO plus the MG power, for a traction request; the request itself
/// for braking and halt (recuperation is planned from the request).
///
/// At launch the request exceeds what the converter and the adhesion let
/// through (demand infeasible: the limits, not the request, decide what is
/// delivered), so a stage mean of the *request* would ask the quasi-static
/// model for energy no strategy can deliver and the DP would plan on it.
fn delivered_w(inputs: &Inputs, outputs: &Outputs, driveline: Option<&Driveline>) -> f64 {
    let req = f64::from(inputs.traction_power_request_w);
    if req <= 0.0 {
        return req;
    }
    let per_unit = |(i, o): (
        &pma_core::signals::UnitInputs,
        &pma_core::signals::UnitOutputs,
    )| {
        let engine = if o.clutch_closed {
            f64::from(o.engine_power_w) - f64::from(i.pto_power_w)
        } else {
            0.0
        };
        engine + f64::from(o.mg_power_w)
    };
    let sum = inputs
        .units
        .iter()
        .zip(outputs.units.iter())
        .map(per_unit)
        .sum::<f64>();
    // A unit that brakes the wheels while another drives them (the profile
    // run's MG shares; with one engine removed, equal MG shares of a
    // charging split): the wheels receive less than the sum, and the
    // stage's traction is what they received (the same traction another
    // distribution delivers without the circulating power). In first gear
    // the converters' flows are not this simple: the sum as it is.
    let delivered = match driveline {
        Some(d) => {
            let n = d.units;
            let mut p = [0.0f64; MAX_UNITS];
            for (x, u) in p
                .iter_mut()
                .zip(inputs.units.iter().zip(outputs.units.iter()))
            {
                *x = per_unit(u);
            }
            let slack = f64::from(super::shares::GEARBOX_SLACK_W);
            let mixed = p[..n].iter().any(|&x| x > slack) && p[..n].iter().any(|&x| x < -slack);
            let locked = inputs.units[..n].iter().all(|u| u.gear >= 2);
            if mixed && locked {
                d.equal_share_w(&p[..n])
            } else {
                sum
            }
        }
        None => sum,
    };
    delivered.min(req)
}

/// Sums over a stage of the continuous controller inputs (speeds, limits,
/// PTO, auxiliaries), so that a stage stands for its mean, not for one
/// period: at launch the limits change by a factor of two within a second.
#[derive(Debug, Clone, Copy, Default)]
struct InputSums {
    speed: f64,
    units: [[f64; 8]; MAX_UNITS],
    batteries: [[f64; 3]; MAX_UNITS],
}

impl InputSums {
    fn add(&mut self, i: &Inputs) {
        self.speed += f64::from(i.vehicle_speed_mps);
        for (s, u) in self.units.iter_mut().zip(i.units.iter()) {
            for (a, v) in s.iter_mut().zip(unit_fields(u)) {
                *a += f64::from(v);
            }
        }
        for (s, b) in self.batteries.iter_mut().zip(i.batteries.iter()) {
            s[0] += f64::from(b.max_discharge_current_a);
            s[1] += f64::from(b.max_charge_current_a);
            s[2] += f64::from(b.aux_power_w);
        }
    }
    fn mean_into(&self, i: &mut Inputs, n: usize) {
        let d = n.max(1) as f64;
        let m = |x: f64| (x / d) as f32;
        i.vehicle_speed_mps = m(self.speed);
        for (s, u) in self.units.iter().zip(i.units.iter_mut()) {
            u.engine_speed_radps = m(s[0]);
            u.mg_speed_radps = m(s[1]);
            u.engine_max_power_w = m(s[2]);
            u.pto_power_w = m(s[3]);
            u.mg_max_motor_power_w = m(s[4]);
            u.mg_max_generator_power_w = m(s[5]);
            u.gearbox_max_power_w = m(s[6]);
            u.gearbox_min_power_w = m(s[7]);
        }
        for (s, b) in self.batteries.iter().zip(i.batteries.iter_mut()) {
            b.max_discharge_current_a = m(s[0]);
            b.max_charge_current_a = m(s[1]);
            b.aux_power_w = m(s[2]);
        }
    }
}

fn unit_fields(u: &pma_core::signals::UnitInputs) -> [f32; 8] {
    [
        u.engine_speed_radps,
        u.mg_speed_radps,
        u.engine_max_power_w,
        u.pto_power_w,
        u.mg_max_motor_power_w,
        u.mg_max_generator_power_w,
        u.gearbox_max_power_w,
        u.gearbox_min_power_w,
    ]
}

const EVENTS: [DriveEvent; 4] = [
    DriveEvent::Halt,
    DriveEvent::Acceleration,
    DriveEvent::Cruising,
    DriveEvent::Deceleration,
];

fn event_index(e: DriveEvent) -> usize {
    match e {
        DriveEvent::Halt => 0,
        DriveEvent::Acceleration => 1,
        DriveEvent::Cruising => 2,
        DriveEvent::Deceleration => 3,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The driveline of `vt642-one-engine`: η = 0.97 · 0.95 = 0.9215 per
    /// unit. The PMA's charge split of the default journey's profile
    /// (engine 233.6 kW with 6.4 kW PTO, MGs −68.75 kW each): unit 0's
    /// gearbox takes 158.45 kW, unit 1's −68.75 kW. By hand the wheels get
    /// 0.9215 · 158.45 − 68.75 / 0.9215 = 146.012 − 74.607 = 71.405 kW,
    /// which the request (equal force shares) asks as 71.405 / 0.9215 =
    /// 77.488 kW, not the 89.70 kW sum.
    #[test]
    fn circulating_power_is_taken_out_of_the_profile() {
        let train = pma_plant::TrainConfig::preset("vt642-one-engine").expect("preset");
        let d = Driveline::of(&train).expect("driveline");
        let eta = 0.97 * 0.95;
        let w = d.equal_share_w(&[158.45e3, -68.75e3]);
        let by_hand = (eta * 158.45e3 - 68.75e3 / eta) / eta;
        assert!((w - by_hand).abs() < 1e-6, "{w} {by_hand}");
        assert!((w - 77_488.0).abs() < 1.0, "{w}");
        // every unit driving: the sum
        assert!((d.equal_share_w(&[100e3, 50e3]) - 150e3).abs() < 1e-6);
        // in the recorder: a traction period of that split in 5th gear
        let mut i = Inputs {
            traction_power_request_w: 89.70e3,
            ..Inputs::default()
        };
        let mut o = Outputs::default();
        for k in 0..2 {
            i.units[k].gear = 5;
            o.units[k].clutch_closed = true;
            o.units[k].mg_power_w = -68.75e3;
        }
        i.units[0].pto_power_w = 6.4e3;
        o.units[0].engine_power_w = 233.6e3;
        let plain = delivered_w(&i, &o, None);
        assert!((plain - 89.70e3).abs() < 1.0, "{plain}");
        let taken = delivered_w(&i, &o, Some(&d));
        assert!((taken - 77_488.0).abs() < 1.0, "{taken}");
        // first gear (converters): the sum as it is
        i.units[0].gear = 1;
        i.units[1].gear = 1;
        assert_eq!(delivered_w(&i, &o, Some(&d)), plain);
        // a train of more units than the controller has is refused
        let mut big = train.clone();
        big.units = vec![train.units[0].clone(); MAX_UNITS + 1];
        assert!(Driveline::of(&big).is_err());
    }
}
