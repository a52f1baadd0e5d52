//! Power split optimisation (§4.3.2, eqs. 23–27).
//!
//! For each candidate of the power vector the power supply efficiency
//!
//! ```text
//! Ω = (P_D + Pe_AUX + Pe_BAT+) / (P_Fuel + Pe_BAT− / ϱ)        (23)
//! ```
//!
//! is computed and the candidate with the largest Ω is chosen (27). Here
//! (sign convention of [`crate::signals`]):
//! * `P_D = P_ICE + P_MG` includes the PTO (our P_D; the publication's
//!   numerator `P_D + P_PTO + Pe_AUX` with its `P_PTO < 0` sign would drop the
//!   PTO from the useful power, we count every requested power once);
//! * `P_Fuel = Σ engines (a·P_b + b)` from the Willans map (24);
//! * the battery's terminal power is `Pe_MG + Pe_AUX` with `Pe_MG = P_MG +
//!   P_loss` (motor `P/η_MG`, generator `P·η_MG`: eq. 25 with the efficiency
//!   on the correct side and the auxiliaries included, positive =
//!   discharging); `P_int` is the internal (chemical) power through η_BAT;
//! * `Pe_BAT− = max(P_int, 0)` is the discharge power, `Pe_BAT+ =
//!   max(−P_int, 0)` the power stored (eq. 26 with our sign).
//!
//! Ties are resolved deterministically: candidates are visited in the order
//! of [`PowerVector::candidate`] (pure electric, pure ICE, then the grid
//! from ψ_max to ψ_min) and only a strictly larger Ω replaces the best.

use crate::efficiency::{BatteryAtSoc, EngineAtSpeed, MgGroup};
use crate::power_vector::{Candidate, PowerVector};

/// The per-step model that evaluates candidates (built once per step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SystemModel {
    /// Willans line of a coupled engine (at the gearbox input speed).
    pub engine: EngineAtSpeed,
    /// Willans line of an idling engine (clutch open).
    pub engine_idle: EngineAtSpeed,
    /// Number of engines that take part, -.
    pub engines: usize,
    /// The MGs.
    pub mg: MgGroup,
    /// The batteries, as one equivalent pack.
    pub battery: BatteryAtSoc,
    /// Electric auxiliary power, W.
    pub aux_w: f32,
    /// Individually operated engines: only as many run coupled as the power
    /// needs, the others idle declutched carrying their PTO.
    pub individual: bool,
    /// Power of one engine (individual operation), W.
    pub engine_single_max_w: f32,
}

/// Energy flows of one candidate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Evaluation {
    /// Fuel power P_Fuel, W.
    pub fuel_power_w: f32,
    /// MGs' electric power Pe_MG, W (+ drawn from the DC link).
    pub mg_electric_w: f32,
    /// Battery terminal power, W (+ discharging).
    pub battery_terminal_w: f32,
    /// Battery internal power P_int = U_OC·I, W (+ discharging).
    pub battery_internal_w: f32,
    /// Engines running coupled to the drive, -.
    pub engines_coupled: u8,
}

impl SystemModel {
    /// Number of engines coupled for gross power `p_ice_w` in individual
    /// operation (at least 1, at most all), and the rest idling.
    #[inline]
    pub fn engines_needed(&self, p_ice_w: f32) -> usize {
        if !self.individual || self.engine_single_max_w <= 0.0 || self.engines == 0 {
            return self.engines;
        }
        let x = p_ice_w / self.engine_single_max_w;
        let mut k = if x > 0.0 { x as usize } else { 0 };
        if (k as f32) < x {
            k += 1;
        }
        k.clamp(1, self.engines)
    }

    /// Energy flows of candidate `c`.
    #[inline]
    pub fn evaluate(&self, c: &Candidate) -> Evaluation {
        let n = self.engines as f32;
        let mut coupled = 0usize;
        let fuel = if !c.engine_on || self.engines == 0 {
            0.0
        } else if c.clutch_closed {
            let k = self.engines_needed(c.p_ice_w);
            coupled = k;
            let idle = (self.engines - k) as f32;
            let pto_each = c.pto_w / n;
            let p_run = c.p_ice_w - idle * pto_each;
            self.engine.slope * p_run
                + k as f32 * self.engine.offset_w
                + idle * (self.engine_idle.slope * pto_each + self.engine_idle.offset_w)
        } else {
            self.engine_idle.slope * c.p_ice_w + n * self.engine_idle.offset_w
        };
        let pe = self.mg.electric_power_w(c.p_mg_w);
        let pt = pe + self.aux_w;
        Evaluation {
            fuel_power_w: if fuel > 0.0 { fuel } else { 0.0 },
            mg_electric_w: pe,
            battery_terminal_w: pt,
            battery_internal_w: self.battery.internal_power_w(pt),
            engines_coupled: coupled as u8,
        }
    }
}

/// Ω of eq. (23) for candidate `c` with flows `e`, auxiliaries `aux_w` and
/// charge factor `rho` (`> 0`). 0 when nothing is consumed.
#[inline]
pub fn omega(c: &Candidate, e: &Evaluation, aux_w: f32, rho: f32) -> f32 {
    let stored = if e.battery_internal_w < 0.0 {
        -e.battery_internal_w
    } else {
        0.0
    };
    let drawn = if e.battery_internal_w > 0.0 {
        e.battery_internal_w
    } else {
        0.0
    };
    let num = c.p_d_w() + aux_w + stored;
    // (no division for the charging candidates: `fuel + 0/ρ` is `fuel`)
    let den = if drawn > 0.0 {
        e.fuel_power_w + drawn / rho
    } else {
        e.fuel_power_w
    };
    if den > 1e-3 {
        num / den
    } else {
        0.0
    }
}

/// The chosen split.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Choice {
    /// The candidate with the largest Ω.
    pub candidate: Candidate,
    /// Its flows.
    pub evaluation: Evaluation,
    /// Ω^max.
    pub omega_max: f32,
    /// Candidates evaluated.
    pub evaluated: u16,
}

/// argmax of Ω over the power vector (eq. 27). `None` when it is empty.
pub fn optimise(pv: &PowerVector, model: &SystemModel, rho: f32) -> Option<Choice> {
    optimise_with_hysteresis(pv, model, rho, None, 0.0)
}

/// argmax of Ω with a clutch hysteresis: when `present_clutch_closed` is
/// given, the best candidate with the other clutch state wins only if its Ω
/// exceeds the best of the present state by the fraction `margin`. One pass,
/// each candidate evaluated once.
pub fn optimise_with_hysteresis(
    pv: &PowerVector,
    model: &SystemModel,
    rho: f32,
    present_clutch_closed: Option<bool>,
    margin: f32,
) -> Option<Choice> {
    let (closed, open) = argmax_by_clutch(pv, model, rho);
    let n = pv.len() as u16;
    let pick = |c: Option<Choice>| c.map(|b| Choice { evaluated: n, ..b });
    let best = match (closed, open) {
        (Some(c), Some(o)) => {
            // ties: pure electric (open) is visited first and wins ties
            if c.omega_max > o.omega_max {
                Some(c)
            } else {
                Some(o)
            }
        }
        (c, o) => c.or(o),
    };
    let b = best?;
    let Some(present) = present_clutch_closed else {
        return pick(best);
    };
    if b.candidate.clutch_closed == present || margin <= 0.0 {
        return pick(best);
    }
    let same = if present { closed } else { open };
    match same {
        Some(s) if b.omega_max <= s.omega_max * (1.0 + margin) => pick(Some(s)),
        _ => pick(best),
    }
}

/// Best candidate with the clutch closed and best with it open (one pass).
fn argmax_by_clutch(
    pv: &PowerVector,
    model: &SystemModel,
    rho: f32,
) -> (Option<Choice>, Option<Choice>) {
    let rho = if rho > 1e-3 { rho } else { 1e-3 };
    let mut closed: Option<Choice> = None;
    let mut open: Option<Choice> = None;
    let n = pv.len();
    let mut i = 0;
    while i < n {
        if let Some(c) = pv.candidate(i) {
            let e = model.evaluate(&c);
            let w = omega(&c, &e, model.aux_w, rho);
            let slot = if c.clutch_closed {
                &mut closed
            } else {
                &mut open
            };
            let better = match slot {
                None => true,
                Some(b) => w > b.omega_max,
            };
            if better {
                *slot = Some(Choice {
                    candidate: c,
                    evaluation: e,
                    omega_max: w,
                    evaluated: 0,
                });
            }
        }
        i += 1;
    }
    (closed, open)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two candidates worked by hand with round numbers: an ideal MG
    /// (loss-free is not in the map, so the flows are given directly).
    #[test]
    fn omega_two_candidates_by_hand() {
        // P_D = 220 kW (200 kW traction + 20 kW PTO), AUX 30 kW, ϱ = 0.5.
        // A: pure ICE, fuel 600 kW, battery 0:            Ω = 250/600 = 0.41667
        // B: combined, fuel 400 kW, battery draws 80 kW:  Ω = 250/(400 + 80/0.5) = 250/560 = 0.44643
        // C: charge, fuel 800 kW, battery stores 50 kW:   Ω = (250 + 50)/800 = 0.375
        let a = Candidate {
            p_ice_w: 250e3,
            p_mg_w: -30e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let b = Candidate {
            p_ice_w: 150e3,
            p_mg_w: 70e3,
            ..a
        };
        let c = Candidate {
            p_ice_w: 300e3,
            p_mg_w: -80e3,
            ..a
        };
        let ea = Evaluation {
            fuel_power_w: 600e3,
            ..Default::default()
        };
        let eb = Evaluation {
            fuel_power_w: 400e3,
            battery_internal_w: 80e3,
            ..Default::default()
        };
        let ec = Evaluation {
            fuel_power_w: 800e3,
            battery_internal_w: -50e3,
            ..Default::default()
        };
        assert!((omega(&a, &ea, 30e3, 0.5) - 0.416_667).abs() < 1e-5);
        assert!((omega(&b, &eb, 30e3, 0.5) - 0.446_429).abs() < 1e-5);
        assert!((omega(&c, &ec, 30e3, 0.5) - 0.375).abs() < 1e-5);
        // With ϱ = 0.25 the battery energy is dearer: B = 250/720 = 0.34722 < A.
        assert!((omega(&b, &eb, 30e3, 0.25) - 0.347_222).abs() < 1e-5);
    }

    #[test]
    fn optimiser_picks_argmax_with_model() {
        use crate::power_vector::{define, Limits, Permissions};
        let w = 1500.0 * core::f32::consts::PI / 30.0;
        let mg = MgGroup::new(w, 2);
        let model = SystemModel {
            engine: EngineAtSpeed::new(w),
            engine_idle: EngineAtSpeed::new(600.0 * core::f32::consts::PI / 30.0),
            engines: 2,
            mg,
            battery: BatteryAtSoc::new(0.55, 181.0, 181.0 * 6.0 / 90.0, 2.0),
            aux_w: 30e3,
            individual: false,
            engine_single_max_w: 390e3,
        };
        let lim = Limits {
            ice_max_w: 700e3,
            pto_w: 20e3,
            aux_w: 30e3,
            mg_motor_max_w: 600e3,
            mg_generator_max_w: 600e3,
            mg_electric_max_w: 370e3,
            mg_electric_min_w: -430e3,
            gearbox_max_w: 1.2e6,
            gearbox_min_w: -1.2e6,
            ..Limits::default()
        };
        let perm = Permissions {
            engine: true,
            discharge: true,
            charge: true,
            pure_electric: true,
            engine_off_in_pure_electric: false,
            forced_charge_w: 0.0,
        };
        let pv = define(150e3, &lim, &perm, &mg, 64);
        for rho in [1.0f32, 0.6, 0.3] {
            let ch = optimise(&pv, &model, rho).unwrap();
            assert_eq!(ch.evaluated as usize, pv.len());
            // brute force: nothing beats the choice
            for i in 0..pv.len() {
                let c = pv.candidate(i).unwrap();
                let e = model.evaluate(&c);
                assert!(omega(&c, &e, 30e3, rho) <= ch.omega_max);
            }
        }
        // hysteresis: with the clutch open now, a coupled split must be 2 % better
        let free = optimise(&pv, &model, 0.6).unwrap();
        let other = !free.candidate.clutch_closed;
        let held = optimise_with_hysteresis(&pv, &model, 0.6, Some(other), 0.02).unwrap();
        let (c, o) = argmax_by_clutch(&pv, &model, 0.6);
        let same_best = if other { c } else { o }.unwrap();
        if free.omega_max <= same_best.omega_max * 1.02 {
            assert_eq!(held.candidate.clutch_closed, other);
        } else {
            assert_eq!(held.candidate, free.candidate);
        }
        assert_eq!(
            optimise_with_hysteresis(&pv, &model, 0.6, Some(other), 0.0)
                .unwrap()
                .candidate,
            free.candidate
        );
        // cheap battery energy: electric driving wins at moderate power;
        // expensive: the engine carries the load.
        let cheap = optimise(&pv, &model, 1.0).unwrap();
        let dear = optimise(&pv, &model, 0.25).unwrap();
        assert!(cheap.candidate.p_mg_w > dear.candidate.p_mg_w);
    }
}
