//! Bisection on a monotone predicate with a fixed number of halvings.
//!
//! The plant solves three monotone equations this way: the converter's
//! equilibrium speed ratio for a turbine torque, and in the drive profile the
//! cruise speed and the braking power that just keep a scheduled running
//! time. A fixed count keeps the cost bounded and the result reproducible.

/// Halves `[lo, hi]` `iterations` times: at each midpoint `m` the root lies
/// above `m` when `root_above(m)` holds (then `lo = m`), else at or below it
/// (`hi = m`). Returns the final upper bound `hi`: the smallest tested point
/// where `root_above` is false, or the initial `hi` if it never was. The
/// bracket after `n` halvings is `(hi − lo) / 2ⁿ` wide.
#[inline]
pub fn bisect(
    mut lo: f64,
    mut hi: f64,
    iterations: u32,
    mut root_above: impl FnMut(f64) -> bool,
) -> f64 {
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if root_above(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// A window `[below, above]` around the root of a monotone predicate in which
/// [`bisect_with_window`] still asks the predicate: every point `<= below` is
/// known to lie below the root (`root_above` holds there), every point
/// `>= above` at or above it (`root_above` is false there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootWindow {
    /// Every point at or below it lies below the root.
    pub below: f64,
    /// Every point at or above it lies at or above the root.
    pub above: f64,
}

/// [`bisect`] that answers the midpoints outside `window` without asking
/// `root_above`: `true` at or below `window.below`, `false` at or above
/// `window.above`. When the window is right (the caller checked the
/// predicate at both ends with a margin wider than the predicate's rounding,
/// and the predicate is monotone away from its root), every answer is the
/// one `root_above` would give, so the result is [`bisect`]'s bit for bit,
/// with only the midpoints inside the window evaluated.
#[inline]
pub fn bisect_with_window(
    mut lo: f64,
    mut hi: f64,
    iterations: u32,
    window: RootWindow,
    mut root_above: impl FnMut(f64) -> bool,
) -> f64 {
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        let above = if mid <= window.below {
            true
        } else if mid >= window.above {
            false
        } else {
            root_above(mid)
        };
        if above {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// A [`RootWindow`] for the root of a continuous function `f` that falls
/// through `target` (`f > target` below the root, `f <= target` at and above
/// it) near `guess`, inside `(lo, hi)`: a few secant steps from `guess` and
/// `guess·(1 ± step_rel)` locate the root (to a last step of 1e-10 relative), then `f` is
/// evaluated at `root·(1 ∓ width_rel)` and the window is returned only when
/// `f` lies beyond `target` there by more than `margin_rel·|target|` on the
/// right side (so an `f` whose rounding stays below that margin answers every
/// point outside the window as its predicate `f > target` would). `None` when
/// the secant leaves `(lo, hi)`, stalls, or either end fails its check.
#[allow(clippy::too_many_arguments)]
pub fn falling_root_window(
    lo: f64,
    hi: f64,
    guess: f64,
    target: f64,
    step_rel: f64,
    width_rel: f64,
    margin_rel: f64,
    mut f: impl FnMut(f64) -> f64,
) -> Option<RootWindow> {
    if !(guess > lo && guess < hi && target.is_finite()) {
        return None;
    }
    let mut x0 = guess;
    let mut f0 = f(x0) - target;
    let mut x1 = guess
        * if f0 > 0.0 {
            1.0 + step_rel
        } else {
            1.0 - step_rel
        };
    if !(x1 > lo && x1 < hi) {
        return None;
    }
    let mut f1 = f(x1) - target;
    for _ in 0..8 {
        if f1 == f0 || !f1.is_finite() {
            return None;
        }
        let x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
        if !(x2 > lo && x2 < hi) {
            return None;
        }
        x0 = x1;
        f0 = f1;
        x1 = x2;
        if (x1 - x0).abs() <= 1e-10 * x1.abs() {
            break;
        }
        f1 = f(x1) - target;
    }
    let below = x1 * (1.0 - width_rel);
    let above = x1 * (1.0 + width_rel);
    if !(below > lo && above < hi) {
        return None;
    }
    let margin = margin_rel * target.abs();
    if f(below) - target > margin && target - f(above) > margin {
        Some(RootWindow { below, above })
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_root_of_two_to_the_bracket_width() {
        let hi = bisect(1.0, 2.0, 40, |x| x * x < 2.0);
        let width = 1.0 / 2f64.powi(40);
        assert!(hi * hi >= 2.0, "{hi}");
        assert!((hi - width) * (hi - width) < 2.0, "{hi}");
        assert!((hi - std::f64::consts::SQRT_2).abs() <= width);
    }

    #[test]
    fn the_number_of_halvings_is_bounded() {
        let mut calls = 0;
        let hi = bisect(0.0, 1.0, 24, |_| {
            calls += 1;
            true
        });
        assert_eq!(calls, 24);
        // the root always lay above: hi stays, lo climbs towards it
        assert_eq!(hi, 1.0);
        assert_eq!(bisect(0.0, 1.0, 0, |_| unreachable!()), 1.0);
        // the root always lay below: hi falls by halves
        assert_eq!(bisect(0.0, 1.0, 3, |_| false), 0.125);
    }

    #[test]
    fn a_right_window_gives_the_same_bits_with_fewer_calls() {
        // f(x) = 1/x² falls through 7 at x = 1/√7
        let f = |x: f64| 1.0 / (x * x);
        for &t in &[7.0, 1.5, 30.0, 80.0] {
            let plain = bisect(0.1, 1.0, 24, |x| f(x) > t);
            let mut calls = 0;
            let w = falling_root_window(0.1, 1.0, 1.05 / t.sqrt(), t, 1e-3, 1e-8, 1e-9, f)
                .expect("a window");
            let windowed = bisect_with_window(0.1, 1.0, 24, w, |x| {
                calls += 1;
                f(x) > t
            });
            assert_eq!(plain.to_bits(), windowed.to_bits(), "t = {t}");
            assert!(calls <= 3, "{calls} calls");
            assert!(w.below < 1.0 / t.sqrt() && 1.0 / t.sqrt() < w.above);
        }
    }

    #[test]
    fn a_wrong_window_changes_the_result_and_none_is_given_for_it() {
        // the window is trusted: one on the wrong side moves the result
        let w = RootWindow {
            below: 0.6,
            above: 0.7,
        };
        let hi = bisect_with_window(0.0, 1.0, 20, w, |x| x < 0.25);
        assert!(hi > 0.6, "{hi}");
        // the search refuses a guess outside the interval and a target the
        // function never falls through (the check at the window's ends)
        let f = |x: f64| 1.0 / x;
        assert_eq!(
            falling_root_window(0.1, 1.0, 1.5, 4.0, 1e-3, 1e-8, 1e-9, f),
            None
        );
        assert_eq!(
            falling_root_window(0.1, 1.0, 0.5, 0.5, 1e-3, 1e-8, 1e-9, f),
            None
        );
        // a flat function: the secant stalls
        assert_eq!(
            falling_root_window(0.1, 1.0, 0.5, 1.0, 1e-3, 1e-8, 1e-9, |_| 2.0),
            None
        );
    }

    #[test]
    fn falling_function_as_in_the_converter() {
        // f(x) = 1/x falls; root of f(x) = 4 at x = 0.25, searched as f(mid) > 4
        let hi = bisect(0.01, 1.0, 30, |x| 1.0 / x > 4.0);
        assert!((hi - 0.25).abs() < 1e-8, "{hi}");
    }
}
