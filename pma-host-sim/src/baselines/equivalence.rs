//! Equivalence factors of the ECMS baselines: the constant factor and its
//! non-causal tuning by bisection ([`tune_constant_factor`]), and the causal
//! SOC-feedback law of the adaptive ECMS ([`AdaptiveFactor`]).
//!
//! Both ECMS variants minimise, over the same candidate splits as the PMA,
//! the equivalent power `P_fuel + s · P_bat` (W), with `P_fuel = ṁ_fuel · H_u`
//! the fuel power of eq. (24) and `P_bat = U_OC · I_BAT` the battery's internal
//! (chemical) power, positive when discharging. `s` (fuel J per battery J) is
//! the price of electric energy: a high `s` makes the battery expensive and
//! the strategy charges, a low `s` makes it cheap and the strategy discharges,
//! so the journey's end SOC rises monotonically with `s` (the basis of the
//! bisection).

/// The causal equivalence-factor law of `aecms`: a PI controller on the SOC
/// error around a nominal factor, bounded, with conditional integration as
/// anti-windup.
///
/// `s(t) = clamp(s_nominal + k_p · e(t) + k_i · ∫ e dt, s_min, s_max)`,
/// `e = SOC_trg − SOC` (fraction). The integrator only integrates while the
/// output is not saturated in the direction of the error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptiveFactor {
    /// Nominal factor, fuel J per battery J (the value at zero SOC error).
    pub s_nominal: f64,
    /// Proportional gain, per unit SOC (fraction).
    pub k_p: f64,
    /// Integral gain, per unit SOC and second.
    pub k_i: f64,
    /// SOC target, fraction.
    pub soc_target: f64,
    /// Lower bound of the factor.
    pub s_min: f64,
    /// Upper bound of the factor.
    pub s_max: f64,
    /// Integral of the SOC error, s (state).
    pub integral_s: f64,
}

impl AdaptiveFactor {
    /// Default law for a SOC target: nominal 2.5 (≈ 1 / (η_ICE · η_MG · η_BAT)
    /// of charging from the engine near its best point, 0.42 · 0.93 · 0.97 ≈
    /// 0.38 → 2.6, rounded down because recuperation makes part of the stored
    /// energy free), `k_p` = 20 per unit SOC (a 5-point SOC deficit raises
    /// `s` by 1.0), `k_i` = `k_p` / 300 s (integral time 300 s, a few drive
    /// sequences), bounds [1.0, 6.0].
    pub fn new(soc_target: f64) -> Self {
        Self {
            s_nominal: 2.5,
            k_p: 20.0,
            k_i: 20.0 / 300.0,
            soc_target,
            s_min: 1.0,
            s_max: 6.0,
            integral_s: 0.0,
        }
    }

    /// Updates the law with the measured `soc` over `dt_s` and returns `s`.
    pub fn update(&mut self, soc: f64, dt_s: f64) -> f64 {
        let e = self.soc_target - soc;
        let unclamped = self.s_nominal + self.k_p * e + self.k_i * self.integral_s;
        let saturated_high = unclamped >= self.s_max && e > 0.0;
        let saturated_low = unclamped <= self.s_min && e < 0.0;
        if !(saturated_high || saturated_low) {
            self.integral_s += e * dt_s;
        }
        self.factor(soc)
    }

    /// The factor at `soc` with the present integral (no update).
    pub fn factor(&self, soc: f64) -> f64 {
        let e = self.soc_target - soc;
        (self.s_nominal + self.k_p * e + self.k_i * self.integral_s).clamp(self.s_min, self.s_max)
    }
}

/// One evaluation of the constant-factor tuning: a whole closed-loop journey.
#[derive(Debug, Clone)]
pub struct TuningEval<T> {
    /// Equivalence factor of this journey.
    pub s: f64,
    /// End SOC minus start SOC, fraction.
    pub soc_error: f64,
    /// The run's result.
    pub result: T,
}

/// Result of [`tune_constant_factor`].
#[derive(Debug, Clone)]
pub struct Tuning<T> {
    /// The chosen evaluation (smallest `|soc_error|`).
    pub best: TuningEval<T>,
    /// Every factor tried, in order, with its SOC error.
    pub tried: Vec<(f64, f64)>,
}

/// Errors of [`tune_constant_factor`].
#[derive(Debug, thiserror::Error)]
pub enum TuningError {
    /// Bad search interval.
    #[error("ECMS tuning: need 0 < s_lo < s_hi, finite, got [{lo}, {hi}]")]
    BadInterval {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// The end SOC does not cross the start SOC anywhere in the widened interval.
    #[error("ECMS tuning: end SOC − start SOC is {f_lo:+.4} at s = {lo} and {f_hi:+.4} at s = {hi}: no charge-sustaining factor in between")]
    NotBracketed {
        /// Lower end.
        lo: f64,
        /// SOC error at the lower end.
        f_lo: f64,
        /// Upper end.
        hi: f64,
        /// SOC error at the upper end.
        f_hi: f64,
    },
    /// A journey failed.
    #[error("ECMS tuning run at s = {s}: {source}")]
    Run {
        /// The factor of the failed run.
        s: f64,
        /// Why.
        source: anyhow::Error,
    },
}

/// Finds a constant equivalence factor `s` for which the journey ends at its
/// start SOC (**non-causal**: every evaluation is a whole journey).
///
/// `run(s)` drives the journey with factor `s` and returns
/// `(end SOC − start SOC, result)`; that error must rise with `s`. The search
/// brackets the root in `[lo, hi]` (widening the interval by ×2 / ÷2 up to
/// three times if needed), then bisects until `|soc_error| <= soc_tol` or
/// `max_evals` journeys have run. It returns the evaluation with the
/// smallest `|soc_error|`. The end SOC is a step function of `s` on a
/// discrete candidate set, so an exact root may not exist: the bisection
/// then stops at the resolution `max_evals` allows.
pub fn tune_constant_factor<T>(
    mut lo: f64,
    mut hi: f64,
    soc_tol: f64,
    max_evals: usize,
    mut run: impl FnMut(f64) -> anyhow::Result<(f64, T)>,
) -> Result<Tuning<T>, TuningError> {
    if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
        return Err(TuningError::BadInterval { lo, hi });
    }
    let mut tried = Vec::new();
    let mut eval = |s: f64, tried: &mut Vec<(f64, f64)>| -> Result<TuningEval<T>, TuningError> {
        let (soc_error, result) = run(s).map_err(|source| TuningError::Run { s, source })?;
        tried.push((s, soc_error));
        Ok(TuningEval {
            s,
            soc_error,
            result,
        })
    };
    // The best evaluation so far (smallest |soc_error|, the earlier on a tie)
    // is the only result kept.
    let keep = |best: TuningEval<T>, e: TuningEval<T>| {
        if e.soc_error.abs() < best.soc_error.abs() {
            e
        } else {
            best
        }
    };
    let mut best = eval(lo, &mut tried)?;
    let mut f_lo = best.soc_error;
    let e = eval(hi, &mut tried)?;
    let mut f_hi = e.soc_error;
    best = keep(best, e);
    let mut widen = 0;
    while (f_lo > 0.0 || f_hi < 0.0) && widen < 3 {
        if f_lo > 0.0 {
            lo /= 2.0;
            let e = eval(lo, &mut tried)?;
            f_lo = e.soc_error;
            best = keep(best, e);
        }
        if f_hi < 0.0 {
            hi *= 2.0;
            let e = eval(hi, &mut tried)?;
            f_hi = e.soc_error;
            best = keep(best, e);
        }
        widen += 1;
    }
    if f_lo > 0.0 || f_hi < 0.0 {
        return Err(TuningError::NotBracketed { lo, f_lo, hi, f_hi });
    }
    while tried.len() < max_evals && best.soc_error.abs() > soc_tol {
        let mid = 0.5 * (lo + hi);
        let e = eval(mid, &mut tried)?;
        if e.soc_error < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        best = keep(best, e);
    }
    Ok(Tuning { best, tried })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A monotone step function (like the end SOC on a discrete candidate
    /// set): bisection finds the factor closest to zero error.
    #[test]
    fn bisection_finds_charge_sustaining_factor() {
        let f = |s: f64| 0.1 * (s - 2.37);
        let t = tune_constant_factor(1.0, 4.0, 1e-4, 30, |s| Ok((f(s), s))).unwrap();
        assert!((t.best.s - 2.37).abs() < 1e-3 + 1e-9, "{}", t.best.s);
        assert!(t.best.soc_error.abs() <= 1e-4);
        assert!(t.tried.len() <= 30);
        // Not in [1, 4]: widening finds it at 6.5 (hi doubles to 8).
        let t = tune_constant_factor(1.0, 4.0, 1e-4, 40, |s| Ok((0.1 * (s - 6.5), ()))).unwrap();
        assert!((t.best.s - 6.5).abs() < 1e-3);
        // Nowhere: a clear error.
        let e = tune_constant_factor(1.0, 4.0, 1e-4, 40, |_| Ok((0.5, ()))).unwrap_err();
        assert!(matches!(e, TuningError::NotBracketed { .. }), "{e}");
        assert!(tune_constant_factor(0.0, 4.0, 1e-4, 40, |_| Ok((0.5, ()))).is_err());
        // A discontinuous (step) response: best of the bracket is returned.
        let step = |s: f64| if s < 2.0 { -0.01 } else { 0.004 };
        let t = tune_constant_factor(1.0, 4.0, 1e-4, 12, |s| Ok((step(s), ()))).unwrap();
        assert_eq!(t.best.soc_error, 0.004);
        assert_eq!(t.tried.len(), 12);
    }

    /// The PI law: nominal at zero error, proportional response, integral
    /// accumulation, bounds, and anti-windup.
    #[test]
    fn adaptive_factor_law() {
        let mut a = AdaptiveFactor::new(0.55);
        assert_eq!(a.update(0.55, 1.0), 2.5);
        // 0.05 below target: +k_p·0.05 = +1.0, then the integral adds k_i·0.05·dt.
        let s1 = a.update(0.50, 10.0);
        assert!(
            (s1 - (2.5 + 1.0 + (20.0 / 300.0) * 0.5)).abs() < 1e-12,
            "{s1}"
        );
        // Far above target: clamped at s_min; the integral does not wind down
        // while saturated low with negative error.
        let before = a.integral_s;
        let s2 = a.update(0.95, 100.0);
        assert_eq!(s2, 1.0);
        assert_eq!(a.integral_s, before);
        // Far below target: clamped at s_max.
        assert_eq!(a.update(0.05, 1.0), 6.0);
    }
}
