//! Fault handling and bad input (DESIGN §4 item 10).
//!
//! * [`Sanitizer`]: every input is checked for being finite and inside a
//!   physical range. A non-finite value is replaced (measurements by their
//!   last valid value, limits by 0, the most conservative limit) and flagged
//!   [`FaultFlags::NON_FINITE_INPUT`]; an out-of-range value is saturated and
//!   flagged [`FaultFlags::OUT_OF_RANGE_INPUT`]. Speeds slightly below zero
//!   (down to −0.5 m/s or −1 rad/s, sensor noise) read as 0 without a flag.
//!   A bad battery signal (SOC, voltage, current) marks that battery
//!   untrustworthy: the controller goes to Safe mode.
//! * [`Plausibility`]: what an ECU can cross-check. SOC against the
//!   integrated current (coulomb counting, eq. 16 with our sign: SOC falls
//!   when the current is positive) over a window, and SOC jumps; the
//!   terminal voltage against `U_OC(SOC) − R_i·I` (eq. 12), which exposes a
//!   current sensor that is stuck, scaled or of the wrong sign when the
//!   current is large; the engaged gear following the request.
//! * **Power balance** (in [`Plausibility::check_batteries`]): the battery's
//!   terminal power `U_BAT·I_BAT` against what the controller commanded to
//!   the MGs on that battery in the previous period (their electric power
//!   from the loss map) plus the electric auxiliaries it was told of. This
//!   exposes a current sensor reading zero, frozen, inverted or scaled (a
//!   0.5 gain halves the measured power) whenever power flows, without the
//!   SOC window; it raises [`FaultFlags::CURRENT_SENSOR_FAULT`] (latched).
//! * **Rest voltage** (in [`Plausibility::check_batteries`]): at low current
//!   the terminal voltage is the open-circuit voltage up to a small `R_i·I`,
//!   so a SOC estimate whose `U_OC(SOC)` misses the measured voltage by more
//!   than [`REST_VOLTAGE_TOLERANCE`] for [`REST_TIME_S`] is wrong — also one
//!   that was offset from power-up, which coulomb counting cannot see (the
//!   count only checks changes). Raises [`FaultFlags::SOC_IMPLAUSIBLE`]
//!   (latched).
//!
//! What the inputs cannot reveal: a SOC offset smaller than the rest-voltage
//! tolerance (≈ 0.05 of SOC with these cells, whose `U_OC` rises ≈ 0.7 V per
//! unit of SOC around 50 %; on a flat part of an OCV curve much more); a current
//! sensor error below the power-balance tolerance (e.g. a 0.9 gain); a fault
//! of the voltage sensor and the current sensor together that keeps eq. (12)
//! and the balance consistent. The plant has no relaxation or hysteresis of
//! the OCV; a real pack needs minutes of rest before its terminal voltage is
//! its OCV within 1 %, so on a vehicle [`REST_TIME_S`] must be that rest.

use crate::efficiency::BatteryAtSoc;
use crate::params::ValidParams;
use crate::signals::{FaultFlags, Inputs, MAX_UNITS};

/// Largest track grade magnitude accepted, rad (0.1 rad ≈ 100 ‰, beyond any
/// adhesion railway); beyond it the input is saturated and flagged.
pub const MAX_GRADE_RAD: f32 = 0.1;

/// Largest SOC change in one step that is still plausible, fraction.
pub const MAX_SOC_STEP: f32 = 0.02;
/// Tolerated negative speed read as standstill, m/s.
pub const SPEED_NOISE_MPS: f32 = 0.5;
/// Tolerated negative shaft speed read as standstill, rad/s.
pub const SHAFT_NOISE_RADPS: f32 = 1.0;
/// Power balance: absolute part of the tolerated mismatch between the
/// measured and the predicted battery terminal power, W. In the fault-free
/// journey the mismatch is below 0.1·(15 kW + |P|) in 99.9 % of the steps
/// (loss-map and auxiliary-step transients; largest 0.33·(15 kW + |P|) for
/// single steps).
pub const BALANCE_TOLERANCE_W: f32 = 3.0e3;
/// Power balance: relative part of the tolerated mismatch, of |P_predicted|, -.
pub const BALANCE_TOLERANCE_REL: f32 = 0.2;
/// Power balance: net mismatch time before the current sensor is judged
/// failed, s. The timer rises with each mismatched period and falls at a
/// quarter of that rate with each consistent one (single-step transients do
/// not add up; a sensor wrong in a fifth of the periods does).
pub const BALANCE_DEBOUNCE_S: f32 = 2.0;
/// Rest voltage check: largest battery current magnitude counted as rest, A
/// (`R_i·I` is then a few volts and modelled).
pub const REST_CURRENT_A: f32 = 50.0;
/// Rest voltage check: tolerated mismatch between the measured terminal
/// voltage and `U_OC(SOC) − R_i·I`, fraction of `U_OC` (1 %: ≈ 6.7 V at
/// 669 V, ≈ 0.05 of SOC with these cells; the assumed accuracy of an OCV
/// model after rest).
pub const REST_VOLTAGE_TOLERANCE: f32 = 0.01;
/// Rest voltage check: time at rest with the mismatch before the SOC
/// estimate is judged wrong, s.
pub const REST_TIME_S: f32 = 5.0;

/// Input sanitiser with the last valid measurements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sanitizer {
    last_speed_mps: f32,
    last_engine_speed_radps: [f32; MAX_UNITS],
    last_mg_speed_radps: [f32; MAX_UNITS],
    last_soc: [f32; MAX_UNITS],
    last_voltage_v: [f32; MAX_UNITS],
    last_aux_w: [f32; MAX_UNITS],
    // ranges
    max_request_w: f32,
    max_speed_mps: f32,
    max_shaft_radps: f32,
    max_engine_w: f32,
    max_mg_w: f32,
    max_voltage_v: f32,
    max_current_a: f32,
}

/// What sanitising the inputs of one step found (the inputs themselves
/// are cleaned in place).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clean {
    /// Flags raised.
    pub flags: FaultFlags,
    /// Battery `i` had a non-finite or out-of-range SOC, voltage or current.
    pub battery_signal_bad: [bool; MAX_UNITS],
}

#[inline(always)]
fn fix(x: f32, lo: f32, hi: f32, fallback: f32, flags: &mut FaultFlags, bad: &mut bool) -> f32 {
    // the common case first: in range (false for NaN; an infinity is out of
    // every finite range), two comparisons
    if x >= lo && x <= hi {
        x
    } else if !x.is_finite() {
        flags.insert(FaultFlags::NON_FINITE_INPUT);
        *bad = true;
        fallback
    } else if x < lo {
        flags.insert(FaultFlags::OUT_OF_RANGE_INPUT);
        *bad = true;
        lo
    } else if x > hi {
        flags.insert(FaultFlags::OUT_OF_RANGE_INPUT);
        *bad = true;
        hi
    } else {
        x
    }
}

/// A range `[0, hi]` for [`fix_in`].
const POS: u8 = 0;
/// A range `[−h, h]` (`lo = −hi`) for [`fix_in`].
const SYM: u8 = 1;
/// A range `[lo, 0]` for [`fix_in`].
const NEG: u8 = 2;

/// [`fix`] with its in-range test on the bit pattern: one integer
/// comparison instead of two float comparisons (each a compare, a move of
/// the flags and a branch on the ECU). For floats of one sign the order of
/// the bit patterns is that of the values, so with `R` = [`POS`] (`lo = 0`,
/// `hi ≥ +0`), [`SYM`] (`lo = −hi`, `hi ≥ +0`) or [`NEG`] (`hi = 0`, `lo ≤
/// −0`), bounds not NaN: a value that passes is inside `[lo, hi]` (NaN and
/// the infinities beyond a finite bound do not pass), and one that does not
/// goes through `fix` itself (−0.0 for `POS`, +0.0 for `NEG` among them):
/// the same value and flags as `fix` for every input.
#[inline(always)]
fn fix_in<const R: u8>(
    x: f32,
    lo: f32,
    hi: f32,
    fallback: f32,
    flags: &mut FaultFlags,
    bad: &mut bool,
) -> f32 {
    const SIGN: u32 = 0x8000_0000;
    let b = x.to_bits();
    let inside = match R {
        POS => b <= hi.to_bits(),
        SYM => b & !SIGN <= hi.to_bits(),
        _ => b ^ SIGN <= lo.to_bits() ^ SIGN,
    };
    if inside {
        x
    } else {
        fix(x, lo, hi, fallback, flags, bad)
    }
}

/// A speed: small negative values are noise (0, no flag).
#[inline(always)]
fn fix_speed(x: f32, noise: f32, hi: f32, last: f32, flags: &mut FaultFlags) -> f32 {
    let mut bad = false;
    // the common case first, as in `fix_in::<POS>`
    if x.to_bits() <= hi.to_bits() {
        return x;
    }
    if x < 0.0 && x >= -noise {
        return 0.0;
    }
    fix(x, 0.0, hi, last, flags, &mut bad)
}

impl Sanitizer {
    /// Ranges from the parameters (positive: the validated parameters are,
    /// which the sanitiser's bit-pattern range test needs; a product that
    /// overflows is +inf, which it handles).
    pub fn new(p: &ValidParams) -> Self {
        let n = p.units as f32;
        let installed = n * (p.engine_rated_power_w + p.mg_rated_power_w * p.mg_overload_factor);
        Sanitizer {
            last_speed_mps: 0.0,
            last_engine_speed_radps: [0.0; MAX_UNITS],
            last_mg_speed_radps: [0.0; MAX_UNITS],
            last_soc: [p.soc_target; MAX_UNITS],
            last_voltage_v: [0.0; MAX_UNITS],
            last_aux_w: [0.0; MAX_UNITS],
            max_request_w: 10.0 * installed,
            max_speed_mps: 2.0 * p.max_speed_mps,
            max_shaft_radps: 1.5
                * if p.engine_max_speed_radps > p.mg_max_speed_radps {
                    p.engine_max_speed_radps
                } else {
                    p.mg_max_speed_radps
                },
            max_engine_w: 1.5 * p.engine_rated_power_w,
            max_mg_w: 2.0 * p.mg_overload_factor * p.mg_rated_power_w,
            max_voltage_v: 2.0 * p.battery_cells_series as f32 * 4.2,
            max_current_a: 5.0 * p.battery_max_current_a,
        }
    }

    /// Cleans `x` in place: the first `units` units and the used
    /// batteries, which are all the controller reads; the slots past them
    /// are left as they are (no stage reads them; zeroing them cost the
    /// ECU a `memclr` call per step). In place: on the ECU every copy of
    /// the 300-byte `Inputs` is a `memcpy` of ≈ 250 instructions.
    pub fn sanitize(&mut self, x: &mut Inputs, units: usize, batteries: usize) -> Clean {
        let mut f = FaultFlags::default();
        let mut ignore = false;
        x.traction_power_request_w = fix_in::<SYM>(
            x.traction_power_request_w,
            -self.max_request_w,
            self.max_request_w,
            0.0,
            &mut f,
            &mut ignore,
        );
        x.vehicle_speed_mps = fix_speed(
            x.vehicle_speed_mps,
            SPEED_NOISE_MPS,
            self.max_speed_mps,
            self.last_speed_mps,
            &mut f,
        );
        self.last_speed_mps = x.vehicle_speed_mps;
        x.grade_rad = fix_in::<SYM>(
            x.grade_rad,
            -MAX_GRADE_RAD,
            MAX_GRADE_RAD,
            0.0,
            &mut f,
            &mut ignore,
        );
        let mut i = 0;
        while i < units && i < MAX_UNITS {
            let u = &mut x.units[i];
            u.engine_speed_radps = fix_speed(
                u.engine_speed_radps,
                SHAFT_NOISE_RADPS,
                self.max_shaft_radps,
                self.last_engine_speed_radps[i],
                &mut f,
            );
            self.last_engine_speed_radps[i] = u.engine_speed_radps;
            u.mg_speed_radps = fix_speed(
                u.mg_speed_radps,
                SHAFT_NOISE_RADPS,
                self.max_shaft_radps,
                self.last_mg_speed_radps[i],
                &mut f,
            );
            self.last_mg_speed_radps[i] = u.mg_speed_radps;
            u.engine_max_power_w = fix_in::<POS>(
                u.engine_max_power_w,
                0.0,
                self.max_engine_w,
                0.0,
                &mut f,
                &mut ignore,
            );
            u.pto_power_w = fix_in::<POS>(
                u.pto_power_w,
                0.0,
                self.max_engine_w,
                0.0,
                &mut f,
                &mut ignore,
            );
            u.mg_max_motor_power_w = fix_in::<POS>(
                u.mg_max_motor_power_w,
                0.0,
                self.max_mg_w,
                0.0,
                &mut f,
                &mut ignore,
            );
            u.mg_max_generator_power_w = fix_in::<POS>(
                u.mg_max_generator_power_w,
                0.0,
                self.max_mg_w,
                0.0,
                &mut f,
                &mut ignore,
            );
            u.mg_temperature_k =
                fix_in::<POS>(u.mg_temperature_k, 0.0, 1000.0, 0.0, &mut f, &mut ignore);
            u.gearbox_max_power_w = fix_in::<POS>(
                u.gearbox_max_power_w,
                0.0,
                self.max_request_w,
                0.0,
                &mut f,
                &mut ignore,
            );
            u.gearbox_min_power_w = fix_in::<NEG>(
                u.gearbox_min_power_w,
                -self.max_request_w,
                0.0,
                0.0,
                &mut f,
                &mut ignore,
            );
            if u.gear as usize > crate::params::GEARS {
                f.insert(FaultFlags::OUT_OF_RANGE_INPUT);
                f.insert(FaultFlags::GEAR_SIGNAL_FAULT);
                u.gear = crate::params::GEARS as u8;
            }
            i += 1;
        }
        let mut bad = [false; MAX_UNITS];
        let mut j = 0;
        while j < batteries && j < MAX_UNITS {
            let b = &mut x.batteries[j];
            let mut sb = false;
            b.soc = fix_in::<POS>(b.soc, 0.0, 1.0, self.last_soc[j], &mut f, &mut sb);
            if sb {
                f.insert(FaultFlags::SOC_IMPLAUSIBLE);
            }
            self.last_soc[j] = b.soc;
            let mut vb = false;
            b.voltage_v = fix_in::<POS>(
                b.voltage_v,
                0.0,
                self.max_voltage_v,
                self.last_voltage_v[j],
                &mut f,
                &mut vb,
            );
            self.last_voltage_v[j] = b.voltage_v;
            let mut cb = false;
            b.current_a = fix_in::<SYM>(
                b.current_a,
                -self.max_current_a,
                self.max_current_a,
                0.0,
                &mut f,
                &mut cb,
            );
            if cb {
                f.insert(FaultFlags::CURRENT_SENSOR_FAULT);
            }
            b.max_discharge_current_a = fix_in::<POS>(
                b.max_discharge_current_a,
                0.0,
                self.max_current_a,
                0.0,
                &mut f,
                &mut ignore,
            );
            b.max_charge_current_a = fix_in::<POS>(
                b.max_charge_current_a,
                0.0,
                self.max_current_a,
                0.0,
                &mut f,
                &mut ignore,
            );
            b.aux_power_w = fix_in::<POS>(
                b.aux_power_w,
                0.0,
                self.max_request_w,
                self.last_aux_w[j],
                &mut f,
                &mut ignore,
            );
            self.last_aux_w[j] = b.aux_power_w;
            bad[j] = sb || vb || cb;
            j += 1;
        }
        Clean {
            flags: f,
            battery_signal_bad: bad,
        }
    }
}

/// Plausibility checks across signals, per battery and per unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plausibility {
    window_s: f32,
    elapsed_s: [f32; MAX_UNITS],
    soc_start: [f32; MAX_UNITS],
    integrated: [f32; MAX_UNITS],
    last_soc: [f32; MAX_UNITS],
    started: bool,
    /// SOC judged implausible (latched until a window passes).
    pub soc_implausible: [bool; MAX_UNITS],
    voltage_bad_s: [f32; MAX_UNITS],
    /// Current/voltage inconsistent for longer than the debounce time.
    pub current_implausible: [bool; MAX_UNITS],
    gear_mismatch_s: [f32; MAX_UNITS],
    /// Engaged gear has not followed the request in time.
    pub gear_implausible: [bool; MAX_UNITS],
    rest_bad_s: [f32; MAX_UNITS],
    /// The rest voltage contradicts the SOC estimate (latched).
    pub soc_rest_implausible: [bool; MAX_UNITS],
    predicted_w: [f32; MAX_UNITS],
    predicted: [bool; MAX_UNITS],
    balance_s: [f32; MAX_UNITS],
    /// The measured battery power contradicts the commanded one (latched).
    pub balance_implausible: [bool; MAX_UNITS],
}

impl Plausibility {
    /// Empty state.
    pub fn new(p: &ValidParams) -> Self {
        Plausibility {
            window_s: p.soc_plausibility_window_s,
            elapsed_s: [0.0; MAX_UNITS],
            soc_start: [0.0; MAX_UNITS],
            integrated: [0.0; MAX_UNITS],
            last_soc: [0.0; MAX_UNITS],
            started: false,
            soc_implausible: [false; MAX_UNITS],
            voltage_bad_s: [0.0; MAX_UNITS],
            current_implausible: [false; MAX_UNITS],
            gear_mismatch_s: [0.0; MAX_UNITS],
            gear_implausible: [false; MAX_UNITS],
            rest_bad_s: [0.0; MAX_UNITS],
            soc_rest_implausible: [false; MAX_UNITS],
            predicted_w: [0.0; MAX_UNITS],
            predicted: [false; MAX_UNITS],
            balance_s: [0.0; MAX_UNITS],
            balance_implausible: [false; MAX_UNITS],
        }
    }

    /// Battery `j`'s SOC estimate is not to be trusted (coulomb count, jump
    /// or rest voltage).
    pub fn soc_suspect(&self, j: usize) -> bool {
        match (
            self.soc_implausible.get(j),
            self.soc_rest_implausible.get(j),
        ) {
            (Some(a), Some(b)) => *a || *b,
            _ => false,
        }
    }

    /// Battery `j`'s current signal is not to be trusted (voltage model or
    /// power balance).
    pub fn current_suspect(&self, j: usize) -> bool {
        match (
            self.current_implausible.get(j),
            self.balance_implausible.get(j),
        ) {
            (Some(a), Some(b)) => *a || *b,
            _ => false,
        }
    }

    /// Records the terminal power battery `j` should show next period for
    /// this period's command, W (`valid` false: no prediction, e.g.
    /// disconnected). Checked by the power balance of the next
    /// [`Plausibility::check_batteries`].
    #[inline]
    pub fn predict_battery_power(&mut self, j: usize, w: f32, valid: bool) {
        if j < MAX_UNITS {
            self.predicted[j] = valid;
            self.predicted_w[j] = w;
        }
    }

    /// Replaces the terminal power predicted for battery `j`, W, when a
    /// supervisory layer changed the commands after the step; a battery
    /// without a prediction (disconnected) keeps none.
    #[inline]
    pub fn repredict_battery_power(&mut self, j: usize, w: f32) {
        if j < MAX_UNITS && self.predicted[j] {
            self.predicted_w[j] = w;
        }
    }

    /// Battery checks on sanitised inputs (coulomb count, SOC jumps, voltage
    /// model, rest voltage, and the power balance against the prediction of
    /// the previous period, [`Plausibility::predict_battery_power`]);
    /// `models[j]` is battery `j`'s circuit at its reported SOC.
    pub fn check_batteries(
        &mut self,
        x: &Inputs,
        models: &[BatteryAtSoc; MAX_UNITS],
        batteries: usize,
        p: &ValidParams,
    ) {
        let ts = p.ts_s;
        let mut j = 0;
        while j < batteries && j < MAX_UNITS {
            let b = &x.batteries[j];
            if !self.started {
                self.soc_start[j] = b.soc;
                self.last_soc[j] = b.soc;
            }
            // coulomb counting, eq. (16) with discharge-positive current
            self.integrated[j] -= b.current_a * ts / p.battery_capacity_as;
            self.elapsed_s[j] += ts;
            if libm::fabsf(b.soc - self.last_soc[j]) > MAX_SOC_STEP {
                self.soc_implausible[j] = true;
            }
            self.last_soc[j] = b.soc;
            if self.elapsed_s[j] >= self.window_s {
                let dev = libm::fabsf((b.soc - self.soc_start[j]) - self.integrated[j]);
                self.soc_implausible[j] = dev > p.soc_plausibility_tolerance;
                self.elapsed_s[j] = 0.0;
                self.integrated[j] = 0.0;
                self.soc_start[j] = b.soc;
            }
            // voltage model, eq. (12)
            if b.connected && !b.fault {
                // power balance: U·I against last period's command
                if self.predicted[j] {
                    let pred = self.predicted_w[j];
                    let tol = BALANCE_TOLERANCE_W + BALANCE_TOLERANCE_REL * libm::fabsf(pred);
                    if libm::fabsf(b.voltage_v * b.current_a - pred) > tol {
                        self.balance_s[j] += ts;
                        if self.balance_s[j] >= BALANCE_DEBOUNCE_S {
                            self.balance_implausible[j] = true;
                        }
                    } else if self.balance_s[j] > 0.25 * ts {
                        self.balance_s[j] -= 0.25 * ts;
                    } else {
                        self.balance_s[j] = 0.0;
                    }
                }
                let m = &models[j];
                let expect = m.terminal_voltage_v(b.current_a);
                let dev = libm::fabsf(b.voltage_v - expect);
                if dev > p.voltage_plausibility_tolerance * m.ocv_v {
                    self.voltage_bad_s[j] += ts;
                } else {
                    self.voltage_bad_s[j] = 0.0;
                }
                self.current_implausible[j] = self.voltage_bad_s[j] > p.plausibility_debounce_s;
                // rest voltage: at low current U_BAT ≈ U_OC(SOC)
                if libm::fabsf(b.current_a) <= REST_CURRENT_A
                    && dev > REST_VOLTAGE_TOLERANCE * m.ocv_v
                {
                    self.rest_bad_s[j] += ts;
                } else {
                    self.rest_bad_s[j] = 0.0;
                }
                if self.rest_bad_s[j] >= REST_TIME_S {
                    self.soc_rest_implausible[j] = true;
                }
            } else {
                self.voltage_bad_s[j] = 0.0;
                self.current_implausible[j] = false;
                self.rest_bad_s[j] = 0.0;
            }
            j += 1;
        }
        self.started = true;
    }

    /// Gear check: `requested[i]` is last step's request to unit `i`.
    pub fn check_gears(
        &mut self,
        x: &Inputs,
        requested: &[u8; MAX_UNITS],
        units: usize,
        p: &ValidParams,
    ) {
        let mut i = 0;
        while i < units && i < MAX_UNITS {
            if requested[i] >= 1 && x.units[i].gear != requested[i] {
                self.gear_mismatch_s[i] += p.ts_s;
            } else {
                self.gear_mismatch_s[i] = 0.0;
            }
            self.gear_implausible[i] = self.gear_mismatch_s[i] > p.gear_shift_timeout_s;
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    /// The bit-pattern test of `fix_in` gives `fix`'s value and flags for
    /// every input: signed zeros, the bounds and their neighbours, NaN,
    /// infinities and random bit patterns, each kind of range (bounds 0, 1,
    /// 3.5e5 and +inf).
    #[test]
    fn fix_in_is_fix() {
        let his = [0.0f32, 1.0, 3.5e5, f32::INFINITY];
        let specials = [
            0.0f32,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        let mut st = 0x2545_F491_4F6C_DD1Du64;
        let mut x_at = |i: usize| -> f32 {
            if i < specials.len() {
                return specials[i];
            }
            let i = i - specials.len();
            if i < 32 {
                // each bound, its negative and their neighbours
                let h = his[i / 8].to_bits();
                let v = [h, h.wrapping_add(1), h.wrapping_sub(1), h][i % 4];
                let x = f32::from_bits(v);
                return if i % 8 < 4 { x } else { -x };
            }
            st ^= st << 13;
            st ^= st >> 7;
            st ^= st << 17;
            f32::from_bits(if i % 2 == 0 {
                st as u32
            } else {
                st as u32 & 0x8fff_ffff
            })
        };
        let mut xs = [0.0f32; 40_038];
        for (i, x) in xs.iter_mut().enumerate() {
            *x = x_at(i);
        }
        for &h in &his {
            for &x in &xs {
                let cases: [(f32, f32, f32); 3] = [(0.0, h, 0.0), (-h, h, 0.0), (-h, 0.0, 0.0)];
                for (k, (lo, hi, _)) in cases.into_iter().enumerate() {
                    let (mut f1, mut b1) = (FaultFlags::default(), false);
                    let (mut f2, mut b2) = (FaultFlags::default(), false);
                    let want = fix(x, lo, hi, 7.0, &mut f1, &mut b1);
                    let got = match k {
                        0 => fix_in::<POS>(x, lo, hi, 7.0, &mut f2, &mut b2),
                        1 => fix_in::<SYM>(x, lo, hi, 7.0, &mut f2, &mut b2),
                        _ => fix_in::<NEG>(x, lo, hi, 7.0, &mut f2, &mut b2),
                    };
                    assert_eq!(got.to_bits(), want.to_bits(), "{x:e} in [{lo}, {hi}]");
                    assert_eq!((f1, b1), (f2, b2), "{x:e} in [{lo}, {hi}]");
                }
            }
        }
    }

    fn inputs() -> Inputs {
        let mut x = Inputs {
            vehicle_speed_mps: 10.0,
            ..Default::default()
        };
        for b in x.batteries.iter_mut() {
            b.soc = 0.5;
            b.voltage_v = 669.0;
            b.connected = true;
            b.max_charge_current_a = 300.0;
            b.max_discharge_current_a = 300.0;
        }
        x
    }

    #[test]
    fn non_finite_and_out_of_range_are_replaced_and_flagged() {
        let p = Params::vt642().validate().unwrap();
        let mut s = Sanitizer::new(&p);
        let c = s.sanitize(&mut inputs(), 2, 2);
        assert_eq!(c.flags, FaultFlags::default());
        let mut x = inputs();
        x.traction_power_request_w = f32::NAN;
        x.vehicle_speed_mps = f32::INFINITY;
        x.units[0].engine_max_power_w = -5.0;
        x.batteries[1].soc = 1.5;
        let c = s.sanitize(&mut x, 2, 2);
        assert!(c.flags.contains(FaultFlags::NON_FINITE_INPUT));
        assert!(c.flags.contains(FaultFlags::OUT_OF_RANGE_INPUT));
        assert!(c.flags.contains(FaultFlags::SOC_IMPLAUSIBLE));
        assert_eq!(x.traction_power_request_w, 0.0);
        assert_eq!(x.vehicle_speed_mps, 10.0, "last valid value held");
        assert_eq!(x.units[0].engine_max_power_w, 0.0);
        assert_eq!(x.batteries[1].soc, 1.0);
        assert_eq!(c.battery_signal_bad, [false, true, false, false]);
        // speed noise below zero is standstill without a flag
        let mut x = inputs();
        x.vehicle_speed_mps = -0.01;
        let c = s.sanitize(&mut x, 2, 2);
        assert_eq!((x.vehicle_speed_mps, c.flags.0), (0.0, 0));
    }

    #[test]
    fn soc_against_coulomb_counting() {
        let p = Params::vt642().validate().unwrap();
        let mut pl = Plausibility::new(&p);
        let m =
            [BatteryAtSoc::new(&p.maps, 0.5, 181.0, p.battery_resistance_scale, 1.0); MAX_UNITS];
        let mut x = inputs();
        // 100 A discharge for one window (1000 steps): ΔSOC = −100·10/324 000 = −0.003086
        let mut soc = 0.5f32;
        for _ in 0..1000 {
            x.batteries[0].current_a = 100.0;
            x.batteries[0].voltage_v = m[0].terminal_voltage_v(100.0);
            soc -= 100.0 * 0.01 / 324_000.0;
            x.batteries[0].soc = soc;
            // battery 1: SOC stuck while the current flows (tolerance is 0.01 → use 400 A)
            x.batteries[1].current_a = 400.0;
            x.batteries[1].voltage_v = m[1].terminal_voltage_v(400.0);
            x.batteries[1].soc = 0.5;
            pl.check_batteries(&x, &m, 2, &p);
        }
        assert!(!pl.soc_implausible[0]);
        assert!(pl.soc_implausible[1], "stuck SOC against 1.2 % integrated");
        assert!(!pl.current_implausible[0]);
        // current reads zero while the voltage sags by 60 V (≈ 1000 A): implausible after 0.5 s
        for k in 0..60 {
            x.batteries[0].current_a = 0.0;
            x.batteries[0].voltage_v = 669.157 - 70.0;
            pl.check_batteries(&x, &m, 2, &p);
            assert_eq!(pl.current_implausible[0], k >= 50, "{k}");
        }
    }

    #[test]
    fn gear_must_follow_request() {
        let p = Params::vt642().validate().unwrap();
        let mut pl = Plausibility::new(&p);
        let mut x = inputs();
        x.units[0].gear = 2;
        let req = [3, 0, 0, 0];
        for _ in 0..200 {
            pl.check_gears(&x, &req, 2, &p);
        }
        assert!(!pl.gear_implausible[0]);
        for _ in 0..2 {
            pl.check_gears(&x, &req, 2, &p);
        }
        assert!(pl.gear_implausible[0]);
        x.units[0].gear = 3;
        pl.check_gears(&x, &req, 2, &p);
        assert!(!pl.gear_implausible[0]);
    }
}
