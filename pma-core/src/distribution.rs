//! Distribution of the power demand over the power units (§4.3, Fig. 8).
//!
//! The optimisation works on totals (`P_ICE` is the sum of the engine
//! demands, `P_MG` of the MG demands). This block splits them:
//!
//! * [`Topology::Synchronous`], [`Topology::SharedBattery`],
//!   [`Topology::OneEngineRemoved`]: equal shares among the engines that
//!   take part and among the MGs that take part (the case study: identical
//!   demands in both units). The engine and MG limits were aggregated as
//!   `count × the smallest unit limit`, so every share is inside its unit's
//!   engine and MG limit (gearbox limits: below).
//! * [`Topology::Individual`] (the outlook): only as many engines run
//!   coupled as the power needs ([`crate::split::SystemModel::engines_needed`]),
//!   those with the largest available power; they share the coupled power in
//!   proportion to their available power. The others idle declutched
//!   carrying their own PTO. The MGs share equally.
//!
//! * **Per-unit gearbox limits.** When the units do not carry the same
//!   machines (an engine removed or failed, an MG failed), equal shares can
//!   overload one unit's gearbox although the total is inside the summed
//!   limit. The aggregated limit is therefore the sum of per-unit
//!   capacities (each unit's gearbox limit, at most what its machines that
//!   take part deliver), and the shares are then rebalanced with the totals
//!   unchanged ([`fill`]): the coupled engines' shares first, then the MG
//!   shares, each within its unit's MG limits and the gearbox limit left by
//!   its engine share. With a battery per unit a rebalanced share must also
//!   stay inside what the MG's own battery allows (current limits after its
//!   auxiliaries, and the SOC window: [`UnitShare::pe_min_w`],
//!   [`UnitShare::pe_max_w`], checked on the loss map at the MGs' speed);
//!   if it does not, the shares stay and the last guard cuts.
//!   The units' limits differ when they do not run alike: one engine failed
//!   (the unit without engine launches with its converter's impeller nearly
//!   standing, so its 1st-gear limit is a fraction of the other's), or the
//!   units in different gears (a lost gear signal). Equal MG shares there
//!   put a unit beyond its own gearbox limit although the totals fit.
//! * **Last guard** ([`enforce_gearbox_limits`]): if no rebalancing fits
//!   (the totals of the optimisation cannot be split inside every unit's
//!   limits), each unit's traction is cut into its gearbox limits, MG first,
//!   and the cut is reported (the controller flags `DEMAND_INFEASIBLE`).
//!
//! A unit whose engine is absent or failed gets engine power 0, engine off,
//! clutch open; a unit whose MG (or its battery) is not available gets MG
//! power 0.

use crate::efficiency::MgAtSpeed;
use crate::params::Topology;
use crate::power_vector::Candidate;
use crate::signals::{UnitInputs, UnitOutputs, MAX_UNITS};

/// What the distribution needs to know about one unit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UnitShare {
    /// The engine takes part (present and healthy).
    pub engine: bool,
    /// Available engine power used for planning, W.
    pub engine_max_w: f32,
    /// PTO the engine carries, W.
    pub pto_w: f32,
    /// The MG takes part (healthy, with a healthy battery, not in Safe mode).
    pub mg: bool,
    /// The unit's gearbox input limit when driving, W, `>= 0`.
    pub gearbox_max_w: f32,
    /// The unit's gearbox input limit when braking, W, `<= 0`.
    pub gearbox_min_w: f32,
    /// The unit's MG motor limit, W, `>= 0`.
    pub mg_motor_max_w: f32,
    /// The unit's MG generator limit magnitude, W, `>= 0`.
    pub mg_generator_max_w: f32,
    /// The MG's electric power is bounded by its own battery (a battery per
    /// unit): [`UnitShare::pe_min_w`], [`UnitShare::pe_max_w`] apply.
    pub battery_bounded: bool,
    /// Smallest MG electric power its battery allows (charge current limit,
    /// the battery's auxiliaries and the SOC window included), W.
    pub pe_min_w: f32,
    /// Largest MG electric power its battery allows (discharge current
    /// limit after the auxiliaries, SOC window included), W.
    pub pe_max_w: f32,
    /// The MG's share is fixed and not rebalanced (Safe mode: it holds its
    /// battery's power at zero).
    pub mg_fixed: bool,
}

/// Slack on a unit's gearbox limit before the shares are redistributed, W
/// (float rounding of equal shares of a total saturated at the summed limit).
const GEARBOX_SLACK_W: f32 = 1.0;

/// Power unit `i` puts through its gearbox input, W: the engine's brake
/// power minus its PTO through a closed clutch, plus the MG's.
fn unit_traction_w(o: &UnitOutputs, u: &UnitShare) -> f32 {
    let e = if o.clutch_closed {
        o.engine_power_w - u.pto_w
    } else {
        0.0
    };
    e + o.mg_power_w
}

fn gearbox_overloaded(
    out: &[UnitOutputs; MAX_UNITS],
    units: &[UnitShare; MAX_UNITS],
    n: usize,
) -> bool {
    let mut i = 0;
    while i < n {
        let t = unit_traction_w(&out[i], &units[i]);
        if t > units[i].gearbox_max_w + GEARBOX_SLACK_W
            || t < units[i].gearbox_min_w - GEARBOX_SLACK_W
        {
            return true;
        }
        i += 1;
    }
    false
}

/// `f32::min(a, b)` as the Cortex-M4's `fminf` computes it (`a` when it is
/// smaller or `b` is NaN, else `b`), written out as comparisons: the target
/// has no instruction for it and would call `fminf`.
#[inline(always)]
fn min(a: f32, b: f32) -> f32 {
    if a < b || b.is_nan() {
        a
    } else {
        b
    }
}

/// `f32::max(a, b)` as the Cortex-M4's `fmaxf` computes it (`b` when it is
/// larger or `a` is NaN, else `a`), written out as comparisons.
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a < b || a.is_nan() {
        b
    } else {
        a
    }
}

/// `x` limited to `[lo, hi]` for a finite `hi`, without `f32::clamp`'s
/// panic on `lo > hi` or NaN bounds (the caller checks both; this keeps the
/// firmware free of a panic path): `f32::min(f32::max(x, lo), hi)` written
/// out as comparisons, the same value as the Cortex-M4's `fmaxf`/`fminf`
/// (NaN `x` gives `lo`) without their calls, which the target has no
/// instruction for. (`fminf`'s NaN test on `hi` is left out: `hi` is
/// finite.)
#[inline(always)]
fn clamp_finite(x: f32, lo: f32, hi: f32) -> f32 {
    let y = if x >= lo { x } else { lo };
    if y < hi {
        y
    } else {
        hi
    }
}

/// Water-filling: shares `x_i = clamp(nom_i + t, lo_i, hi_i)` of the units
/// in `active`, with the offset `t` chosen so that `Σ x_i = total`. The
/// shares stay as close to the nominal ones as the intervals allow (equal
/// offsets). `None` when an interval is empty or `total` is outside
/// `[Σ lo_i, Σ hi_i]`.
///
/// Two active units (the case study's pair, the usual rebalancing) go
/// through [`fill_pair`], the same algorithm on the two units' values
/// held in registers (no test of `active` per unit and breakpoint): the
/// same numbers, operation for operation.
#[inline(always)]
pub fn fill(
    total: f32,
    nom: &[f32; MAX_UNITS],
    lo: &[f32; MAX_UNITS],
    hi: &[f32; MAX_UNITS],
    active: &[bool; MAX_UNITS],
) -> Option<[f32; MAX_UNITS]> {
    let mut idx = [0usize; 2];
    let mut count = 0usize;
    let mut i = 0;
    while i < MAX_UNITS {
        if active[i] {
            if count < 2 {
                idx[count] = i;
            }
            count += 1;
        }
        i += 1;
    }
    if count != 2 {
        return fill_any(total, nom, lo, hi, active);
    }
    let [i0, i1] = idx;
    // (`get`: the optimiser does not carry `i < MAX_UNITS` out of the
    // loop above; both are, and `None` is not reached)
    let (Some(&n0), Some(&n1)) = (nom.get(i0), nom.get(i1)) else {
        return None;
    };
    let x = fill_pair(total, &[n0, n1], &[lo[i0], lo[i1]], &[hi[i0], hi[i1]])?;
    let mut out = [0.0f32; MAX_UNITS];
    out[i0] = x[0];
    out[i1] = x[1];
    Some(out)
}

/// Units of [`fill_pair`].
const PAIR: usize = 2;

/// [`fill`] on two units that both take part, in the order of their index
/// (the sums of [`fill_any`] run in that order): the same algorithm with
/// the number of units known.
#[inline(always)]
fn fill_pair(
    total: f32,
    nom: &[f32; PAIR],
    lo: &[f32; PAIR],
    hi: &[f32; PAIR],
) -> Option<[f32; PAIR]> {
    const N: usize = PAIR;
    let mut bp = [0.0f32; 2 * PAIR];
    let mut i = 0;
    while i < N {
        if lo[i] > hi[i] || !lo[i].is_finite() || !hi[i].is_finite() {
            return None;
        }
        bp[2 * i] = lo[i] - nom[i];
        bp[2 * i + 1] = hi[i] - nom[i];
        i += 1;
    }
    let nb = 2 * N;
    // insertion sort of the breakpoints (as fill_any's)
    let mut a = 1;
    while a < nb {
        let mut b = a;
        while b > 0 && bp[b - 1] > bp[b] {
            bp.swap(b - 1, b);
            b -= 1;
        }
        a += 1;
    }
    let f = |t: f32| {
        let mut sum = 0.0f32;
        let mut i = 0;
        while i < N {
            sum += clamp_finite(nom[i] + t, lo[i], hi[i]);
            i += 1;
        }
        sum
    };
    let slack = 1e-6 * (total.abs() + 1.0);
    let f_first = f(bp[0]);
    let f_last = f(bp[nb - 1]);
    if total < f_first - slack || total > f_last + slack {
        return None;
    }
    let mut t = bp[nb - 1];
    if total <= f_first {
        t = bp[0];
    } else {
        let mut f0 = f_first;
        let mut k = 1;
        while k < nb {
            let f1 = if k + 1 == nb { f_last } else { f(bp[k]) };
            if total <= f1 {
                t = if f1 > f0 {
                    bp[k - 1] + (total - f0) * (bp[k] - bp[k - 1]) / (f1 - f0)
                } else {
                    bp[k]
                };
                break;
            }
            f0 = f1;
            k += 1;
        }
    }
    let mut x = [0.0f32; N];
    i = 0;
    while i < N {
        x[i] = clamp_finite(nom[i] + t, lo[i], hi[i]);
        i += 1;
    }
    Some(x)
}

/// [`fill`] on any set of units (out of line: the pair's path in
/// [`fill`] needs none of its registers).
#[inline(never)]
fn fill_any(
    total: f32,
    nom: &[f32; MAX_UNITS],
    lo: &[f32; MAX_UNITS],
    hi: &[f32; MAX_UNITS],
    active: &[bool; MAX_UNITS],
) -> Option<[f32; MAX_UNITS]> {
    let mut bp = [0.0f32; 2 * MAX_UNITS];
    let mut nb = 0usize;
    let mut i = 0;
    while i < MAX_UNITS {
        if active[i] {
            if lo[i] > hi[i] || !lo[i].is_finite() || !hi[i].is_finite() {
                return None;
            }
            bp[nb] = lo[i] - nom[i];
            bp[nb + 1] = hi[i] - nom[i];
            nb += 2;
        }
        i += 1;
    }
    if nb == 0 {
        return None;
    }
    // insertion sort of at most 2·MAX_UNITS breakpoints
    let mut a = 1;
    while a < nb {
        let mut b = a;
        while b > 0 && bp[b - 1] > bp[b] {
            bp.swap(b - 1, b);
            b -= 1;
        }
        a += 1;
    }
    // (every bound of an active unit is finite, checked above: the clamp
    // needs no NaN test)
    let f = |t: f32| {
        let mut sum = 0.0f32;
        let mut i = 0;
        while i < MAX_UNITS {
            if active[i] {
                sum += clamp_finite(nom[i] + t, lo[i], hi[i]);
            }
            i += 1;
        }
        sum
    };
    let slack = 1e-6 * (total.abs() + 1.0);
    let f_first = f(bp[0]);
    let f_last = f(bp[nb - 1]);
    if total < f_first - slack || total > f_last + slack {
        return None;
    }
    let mut t = bp[nb - 1];
    if total <= f_first {
        t = bp[0];
    } else {
        // f is piecewise linear and non-decreasing between the breakpoints
        let mut f0 = f_first;
        let mut k = 1;
        while k < nb {
            // (the last breakpoint's sum is known)
            let f1 = if k + 1 == nb { f_last } else { f(bp[k]) };
            if total <= f1 {
                t = if f1 > f0 {
                    bp[k - 1] + (total - f0) * (bp[k] - bp[k - 1]) / (f1 - f0)
                } else {
                    bp[k]
                };
                break;
            }
            f0 = f1;
            k += 1;
        }
    }
    let mut x = [0.0f32; MAX_UNITS];
    i = 0;
    while i < MAX_UNITS {
        if active[i] {
            x[i] = clamp_finite(nom[i] + t, lo[i], hi[i]);
        }
        i += 1;
    }
    Some(x)
}

/// Splits the total `c` over the first `n` units. `coupled` is the number
/// of engines that run coupled (individual operation; otherwise all);
/// `at` is one MG's loss map at the MGs' speed (for the battery bounds).
pub fn distribute(
    c: &Candidate,
    coupled: usize,
    units: &[UnitShare; MAX_UNITS],
    n: usize,
    topology: Topology,
    gear: u8,
    at: &MgAtSpeed,
) -> [UnitOutputs; MAX_UNITS] {
    let n = if n > MAX_UNITS { MAX_UNITS } else { n };
    let mut out = [UnitOutputs::default(); MAX_UNITS];
    let mut g = 0usize;
    let mut m = 0usize;
    let mut i = 0;
    while i < n {
        g += units[i].engine as usize;
        m += units[i].mg as usize;
        out[i].gear_request = gear;
        i += 1;
    }
    // Which engines run coupled.
    let mut is_coupled = [false; MAX_UNITS];
    if c.engine_on && c.clutch_closed && g > 0 {
        let k = if topology == Topology::Individual {
            coupled.clamp(1, g)
        } else {
            g
        };
        // pick k engines with the largest available power (bounded
        // selection); all of them when k = g (then there is nothing to pick)
        let mut picked = 0;
        if k == g {
            let mut j = 0;
            while j < n {
                is_coupled[j] = units[j].engine;
                j += 1;
            }
            picked = k;
        }
        while picked < k {
            let mut best = MAX_UNITS;
            let mut j = 0;
            while j < n {
                if units[j].engine
                    && !is_coupled[j]
                    && (best == MAX_UNITS || units[j].engine_max_w > units[best].engine_max_w)
                {
                    best = j;
                }
                j += 1;
            }
            if best == MAX_UNITS {
                break;
            }
            is_coupled[best] = true;
            picked += 1;
        }
    }
    // Power of the idling engines (their PTO), and the coupled share.
    let mut idle_pto = 0.0f32;
    let mut coupled_pto = 0.0f32;
    let mut coupled_max = 0.0f32;
    let mut coupled_n = 0usize;
    i = 0;
    while i < n {
        if units[i].engine && c.engine_on {
            if is_coupled[i] {
                coupled_max += units[i].engine_max_w;
                coupled_pto += units[i].pto_w;
                coupled_n += 1;
            } else {
                idle_pto += units[i].pto_w;
            }
        }
        i += 1;
    }
    let p_coupled = c.p_ice_w - if coupled_n > 0 { idle_pto } else { 0.0 };
    // Each coupled engine carries its own PTO; the rest (the shaft power to
    // the gearbox) is shared (equal PTOs: the plain equal share).
    let p_shaft = p_coupled - coupled_pto;
    i = 0;
    while i < n {
        let u = &units[i];
        let o = &mut out[i];
        if u.engine && c.engine_on {
            o.engine_on = true;
            if is_coupled[i] {
                o.clutch_closed = true;
                o.engine_power_w = u.pto_w
                    + if topology == Topology::Individual && coupled_max > 0.0 {
                        p_shaft * u.engine_max_w / coupled_max
                    } else {
                        p_shaft / coupled_n as f32
                    };
            } else if coupled_n == 0 && g > 0 {
                // all declutched: each carries its own share of the PTO total
                o.engine_power_w = if idle_pto > 0.0 {
                    c.p_ice_w * u.pto_w / idle_pto
                } else {
                    c.p_ice_w / g as f32
                };
            } else {
                o.engine_power_w = u.pto_w;
            }
        }
        if u.mg && m > 0 {
            o.mg_power_w = c.p_mg_w / m as f32;
        }
        i += 1;
    }
    // In neutral (halt) the gearboxes carry nothing: no gearbox limit applies.
    if gear != 0 && gearbox_overloaded(&out, units, n) {
        rebalance(&mut out, c, units, n, &is_coupled, at, coupled_n);
    }
    out
}

/// The nominal shares overload a unit's gearbox (the units do not run
/// alike: an engine removed or failed, an MG failed, different gears):
/// move power between the units, the totals unchanged. First the coupled
/// engines' shares within each unit's engine (at least its PTO) and gearbox
/// limits; then the MG shares within each unit's MG limits, the gearbox
/// limit its engine share leaves, and with a battery per unit what its own
/// battery allows. If neither fits, [`enforce_gearbox_limits`] cuts.
fn rebalance(
    out: &mut [UnitOutputs; MAX_UNITS],
    c: &Candidate,
    units: &[UnitShare; MAX_UNITS],
    n: usize,
    is_coupled: &[bool; MAX_UNITS],
    at: &MgAtSpeed,
    coupled_n: usize,
) {
    let mut nom = [0.0f32; MAX_UNITS];
    let mut lo = [0.0f32; MAX_UNITS];
    let mut hi = [0.0f32; MAX_UNITS];
    let mut active = [false; MAX_UNITS];
    // Two units taking part (the usual case) go straight to fill's pair
    // path (`fill_pair`, what `fill` calls for them) with the two indices
    // found while the intervals are built; `% MAX_UNITS` is the identity
    // on them (they are below it) and proves the indexing to the compiler.
    let mut pair = [0usize; 2];
    let mut count = 0usize;
    if coupled_n > 1 {
        let mut total = 0.0f32;
        let mut i = 0;
        while i < n {
            let u = &units[i];
            active[i] = is_coupled[i];
            if active[i] {
                nom[i] = out[i].engine_power_w;
                total += nom[i];
                lo[i] = max(u.pto_w, u.gearbox_min_w - out[i].mg_power_w + u.pto_w);
                hi[i] = min(
                    u.engine_max_w,
                    u.gearbox_max_w - out[i].mg_power_w + u.pto_w,
                );
                if count < 2 {
                    pair[count] = i;
                }
                count += 1;
            }
            i += 1;
        }
        if count == 2 {
            let (i0, i1) = (pair[0] % MAX_UNITS, pair[1] % MAX_UNITS);
            let x = fill_pair(
                total,
                &[nom[i0], nom[i1]],
                &[lo[i0], lo[i1]],
                &[hi[i0], hi[i1]],
            );
            if let Some(x) = x {
                out[i0].engine_power_w = x[0];
                out[i1].engine_power_w = x[1];
            }
        } else if let Some(x) = fill_any(total, &nom, &lo, &hi, &active) {
            let mut i = 0;
            while i < n {
                if active[i] {
                    out[i].engine_power_w = x[i];
                }
                i += 1;
            }
        }
    }
    if !gearbox_overloaded(out, units, n) {
        return;
    }
    active = [false; MAX_UNITS];
    count = 0;
    let mut i = 0;
    while i < n {
        let u = &units[i];
        if u.mg && !u.mg_fixed && out[i].mg_power_w.is_finite() {
            let e = unit_traction_w(&out[i], u) - out[i].mg_power_w;
            nom[i] = out[i].mg_power_w;
            lo[i] = max(-u.mg_generator_max_w, u.gearbox_min_w - e);
            hi[i] = min(u.mg_motor_max_w, u.gearbox_max_w - e);
            active[i] = true;
            if count < 2 {
                pair[count] = i;
            }
            count += 1;
        }
        i += 1;
    }
    // With a battery per unit each MG loads its own battery: a share that
    // leaves what that battery allows (checked on the loss map) is not
    // taken; the shares stay and the last guard cuts the overloaded unit
    // (no battery is pushed past its limit to keep the traction).
    let allowed = |i: usize, x: f32| {
        let u = &units[i];
        if u.battery_bounded && x != nom[i] {
            let pe = at.electric_power_w(x);
            !(pe > u.pe_max_w || pe < u.pe_min_w)
        } else {
            true
        }
    };
    if count == 2 {
        let (i0, i1) = (pair[0] % MAX_UNITS, pair[1] % MAX_UNITS);
        let x = fill_pair(
            c.p_mg_w,
            &[nom[i0], nom[i1]],
            &[lo[i0], lo[i1]],
            &[hi[i0], hi[i1]],
        );
        if let Some(x) = x {
            if allowed(i0, x[0]) && allowed(i1, x[1]) {
                out[i0].mg_power_w = x[0];
                out[i1].mg_power_w = x[1];
            }
        }
        return;
    }
    let x = fill_any(c.p_mg_w, &nom, &lo, &hi, &active);
    if let Some(x) = x {
        let mut i = 0;
        while i < n {
            if active[i] && !allowed(i, x[i]) {
                return;
            }
            i += 1;
        }
        let mut i = 0;
        while i < n {
            if active[i] {
                out[i].mg_power_w = x[i];
            }
            i += 1;
        }
    }
}

/// Last guard: cuts each unit's gearbox input power (engine share through a
/// closed clutch minus its PTO, plus MG) into the gearbox limits the unit
/// reported (`units`, sanitised inputs; they apply when a gear is engaged
/// or requested): the MG's share towards zero first, then the engine
/// (within `[0, engine_max_power_w]`, 0 when not running), then, where
/// `mg_free[i]` (the MG takes part), the MG past zero within its limits.
/// The engine and MG demands must already be inside their own limits.
/// Returns `true` when a demand was changed by more than the float slack
/// (the demand is then infeasible).
pub fn enforce_gearbox_limits(
    out: &mut [UnitOutputs; MAX_UNITS],
    units: &[UnitInputs; MAX_UNITS],
    mg_free: &[bool; MAX_UNITS],
    n: usize,
) -> bool {
    let mut cut = false;
    let mut i = 0;
    while i < n && i < MAX_UNITS {
        let u = &units[i];
        let free = mg_free[i];
        let o = &mut out[i];
        if u.gear != 0 || o.gear_request != 0 {
            let e = if o.clutch_closed {
                o.engine_power_w - u.pto_power_w
            } else {
                0.0
            };
            let t = e + o.mg_power_w;
            if t > u.gearbox_max_power_w {
                let over = t - u.gearbox_max_power_w;
                let mut d = over;
                // the MG's motoring first, then the engine, then MG generation
                if o.mg_power_w > 0.0 {
                    let r = min(o.mg_power_w, d);
                    o.mg_power_w -= r;
                    d -= r;
                }
                if o.clutch_closed && d > 0.0 {
                    let r = min(max(o.engine_power_w, 0.0), d);
                    o.engine_power_w -= r;
                    d -= r;
                }
                if d > 0.0 && free {
                    let r = min(max(o.mg_power_w + u.mg_max_generator_power_w, 0.0), d);
                    o.mg_power_w -= r;
                }
                cut |= over > GEARBOX_SLACK_W;
            } else if t < u.gearbox_min_power_w {
                let under = u.gearbox_min_power_w - t;
                let mut d = under;
                // the MG's braking first, then the engine, then MG motoring
                if o.mg_power_w < 0.0 {
                    let r = min(-o.mg_power_w, d);
                    o.mg_power_w += r;
                    d -= r;
                }
                if o.clutch_closed && d > 0.0 {
                    let e_max = if u.engine_running {
                        u.engine_max_power_w
                    } else {
                        0.0
                    };
                    let r = min(max(e_max - o.engine_power_w, 0.0), d);
                    o.engine_power_w += r;
                    d -= r;
                }
                if d > 0.0 && free {
                    let r = min(max(u.mg_max_motor_power_w - o.mg_power_w, 0.0), d);
                    o.mg_power_w += r;
                }
                cut |= under > GEARBOX_SLACK_W;
            }
        }
        i += 1;
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::*;
    const VT: crate::maps::Maps = crate::maps::Maps::vt642();

    fn units() -> [UnitShare; MAX_UNITS] {
        let u = UnitShare {
            engine: true,
            engine_max_w: 390e3,
            pto_w: 10e3,
            mg: true,
            gearbox_max_w: 1e6,
            gearbox_min_w: -1e6,
            mg_motor_max_w: 300e3,
            mg_generator_max_w: 300e3,
            ..UnitShare::default()
        };
        [u, u, UnitShare::default(), UnitShare::default()]
    }

    /// The pair's path of `fill` (and the rebalancing's direct calls of
    /// `fill_pair`) against the general algorithm, bit for bit, on every
    /// pair of unit slots with random nominal shares, intervals (empty and
    /// non-finite ones among them), ties between breakpoints and totals
    /// inside, at and outside the reachable range.
    #[test]
    fn fill_pair_is_fill_any_bit_for_bit() {
        let mut seed = 0x2545_f491_u32;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        // values on a coarse grid so that breakpoints tie now and then
        let val = |rnd: &mut dyn FnMut() -> u32| -> f32 {
            match rnd() % 20 {
                0 => f32::NAN,
                1 => f32::INFINITY,
                2 => -0.0,
                _ => ((rnd() % 41) as f32 - 20.0) * 10e3,
            }
        };
        let bits = |x: Option<[f32; MAX_UNITS]>| x.map(|v| v.map(f32::to_bits));
        let mut compared_some = 0;
        for _ in 0..20_000 {
            let i0 = (rnd() % 4) as usize;
            let i1 = (rnd() % 4) as usize;
            if i0 >= i1 {
                continue;
            }
            let mut act = [false; MAX_UNITS];
            act[i0] = true;
            act[i1] = true;
            let (mut nom, mut lo, mut hi) =
                ([0.0f32; MAX_UNITS], [0.0; MAX_UNITS], [0.0; MAX_UNITS]);
            for i in [i0, i1] {
                nom[i] = val(&mut rnd);
                let (a, b) = (val(&mut rnd), val(&mut rnd));
                // mostly ordered intervals, some empty ones
                (lo[i], hi[i]) = if rnd() % 8 == 0 || a > b {
                    (a, b)
                } else {
                    (b, a)
                };
                if rnd() % 8 != 0 && lo[i] > hi[i] {
                    (lo[i], hi[i]) = (hi[i], lo[i]);
                }
            }
            let total = match rnd() % 4 {
                0 => lo[i0] + lo[i1],
                1 => hi[i0] + hi[i1],
                _ => val(&mut rnd),
            };
            let general = fill_any(total, &nom, &lo, &hi, &act);
            compared_some += general.is_some() as u32;
            assert_eq!(
                bits(fill(total, &nom, &lo, &hi, &act)),
                bits(general),
                "{total} {nom:?} {lo:?} {hi:?} {act:?}"
            );
            let pair = fill_pair(
                total,
                &[nom[i0], nom[i1]],
                &[lo[i0], lo[i1]],
                &[hi[i0], hi[i1]],
            );
            assert_eq!(
                pair.map(|x| [x[0].to_bits(), x[1].to_bits()]),
                general.map(|x| [x[i0].to_bits(), x[i1].to_bits()])
            );
        }
        // the comparison covered feasible fills, not only refusals
        assert!(compared_some > 1000, "{compared_some}");
    }

    #[test]
    fn fill_keeps_the_total_and_the_intervals() {
        let act = [true, true, false, false];
        // nominal 180/180, unit 0 may take at most 60: unit 1 takes 300
        let x = fill(
            360e3,
            &[180e3, 180e3, 0.0, 0.0],
            &[-200e3, -200e3, 0.0, 0.0],
            &[60e3, 300e3, 0.0, 0.0],
            &act,
        )
        .unwrap();
        assert_eq!((x[0], x[1]), (60e3, 300e3));
        // inside the intervals: unchanged
        let x = fill(
            100e3,
            &[50e3, 50e3, 0.0, 0.0],
            &[-200e3, -200e3, 0.0, 0.0],
            &[60e3, 300e3, 0.0, 0.0],
            &act,
        )
        .unwrap();
        assert_eq!((x[0], x[1]), (50e3, 50e3));
        // equal offsets from unequal nominal shares: 100/300 → 150/350 within 400
        let x = fill(
            500e3,
            &[100e3, 300e3, 0.0, 0.0],
            &[0.0, 0.0, 0.0, 0.0],
            &[400e3, 400e3, 0.0, 0.0],
            &act,
        )
        .unwrap();
        assert_eq!((x[0], x[1]), (150e3, 350e3));
        // infeasible total, empty interval
        let lo = [0.0, 0.0, 0.0, 0.0];
        let hi = [60e3, 300e3, 0.0, 0.0];
        assert!(fill(400e3, &[0.0; MAX_UNITS], &lo, &hi, &act).is_none());
        assert!(fill(10e3, &[0.0; MAX_UNITS], &hi, &lo, &act).is_none());
    }

    #[test]
    fn one_engine_removed_moves_mg_power_to_the_unit_without_engine() {
        let mut u = units();
        for s in u.iter_mut().take(2) {
            s.gearbox_max_w = 400e3;
            s.gearbox_min_w = -400e3;
            s.mg_motor_max_w = 300e3;
            s.mg_generator_max_w = 300e3;
        }
        u[1].engine = false;
        // engine 350 (340 to the shaft), MGs 300: equal shares would put
        // 340 + 150 = 490 kW through unit 0's 400 kW gearbox
        let c = Candidate {
            p_ice_w: 350e3,
            p_mg_w: 300e3,
            pto_w: 10e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(
            &c,
            1,
            &u,
            2,
            Topology::OneEngineRemoved,
            2,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!(o[0].engine_power_w, 350e3);
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (60e3, 240e3));
        // battery per unit with unit 1's MG failed: MG shares stay, the
        // engine shares move (unit 0: 200 MG + e0 − 10 ≤ 400)
        let mut u2 = units();
        for s in u2.iter_mut().take(2) {
            s.gearbox_max_w = 400e3;
            s.gearbox_min_w = -400e3;
            s.mg_motor_max_w = 300e3;
            s.mg_generator_max_w = 300e3;
        }
        u2[1].mg = false;
        let c = Candidate {
            p_ice_w: 500e3,
            p_mg_w: 200e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(
            &c,
            2,
            &u2,
            2,
            Topology::Synchronous,
            2,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (200e3, 0.0));
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (210e3, 290e3));
    }

    #[test]
    fn synchronous_equal_shares_sum_to_total() {
        let c = Candidate {
            p_ice_w: 300e3,
            p_mg_w: 100e3,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(
            &c,
            2,
            &units(),
            2,
            Topology::Synchronous,
            3,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (150e3, 150e3));
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (50e3, 50e3));
        assert!(o[0].clutch_closed && o[1].clutch_closed && o[0].engine_on);
        assert_eq!(o[1].gear_request, 3);
        assert_eq!(o[2], UnitOutputs::default());
    }

    #[test]
    fn individual_runs_one_engine_and_idles_the_other() {
        let c = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 0.0,
            pto_w: 20e3,
            clutch_closed: true,
            engine_on: true,
        };
        let mut u = units();
        u[1].engine_max_w = 380e3;
        let o = distribute(
            &c,
            1,
            &u,
            2,
            Topology::Individual,
            2,
            &MgAtSpeed::new(&VT, 100.0),
        );
        // unit 0 has more power: coupled with 200 − 10 (idle PTO of unit 1)
        assert_eq!(o[0].engine_power_w, 190e3);
        assert!(o[0].clutch_closed && !o[1].clutch_closed);
        assert_eq!(o[1].engine_power_w, 10e3);
        assert!(o[1].engine_on);
    }

    #[test]
    fn one_engine_removed_and_clutch_open() {
        let mut u = units();
        u[1].engine = false;
        let c = Candidate {
            p_ice_w: 200e3,
            p_mg_w: 300e3,
            pto_w: 10e3,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(
            &c,
            1,
            &u,
            2,
            Topology::OneEngineRemoved,
            2,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (200e3, 0.0));
        assert!(!o[1].engine_on && !o[1].clutch_closed);
        assert_eq!(o[0].mg_power_w + o[1].mg_power_w, 300e3);
        // pure electric with the engines idling: each carries its PTO
        let c = Candidate {
            p_ice_w: 20e3,
            p_mg_w: 100e3,
            pto_w: 20e3,
            clutch_closed: false,
            engine_on: true,
        };
        let o = distribute(
            &c,
            2,
            &units(),
            2,
            Topology::Synchronous,
            2,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].engine_power_w, o[1].engine_power_w), (10e3, 10e3));
        assert!(!o[0].clutch_closed);
    }
    fn unit(engine: bool, gb_max: f32, gb_min: f32, mg_max: f32) -> UnitShare {
        UnitShare {
            engine,
            engine_max_w: if engine { 370e3 } else { 0.0 },
            pto_w: if engine { 11_792.0 } else { 0.0 },
            mg: true,
            gearbox_max_w: gb_max,
            gearbox_min_w: gb_min,
            mg_motor_max_w: mg_max,
            mg_generator_max_w: mg_max,
            battery_bounded: true,
            pe_min_w: -1e6,
            pe_max_w: 1e6,
            mg_fixed: false,
        }
    }

    #[test]
    fn engine_failure_launch_keeps_each_unit_inside_its_gearbox_limit() {
        // Measured in the closed loop (engine-failure journey, t = 684.10 s):
        // unit 1's engine failed; launching in 1st gear its converter impeller nearly stands,
        // so its gearbox takes 918 W while its MG reports ±1790 W (torque
        // limit × the speed floor). Equal MG shares (3580/2 = 1790 W) put
        // unit 1 872 W beyond its gearbox. Water-filling: unit 1 at its
        // 918 W, unit 0 takes 3580 − 918 = 2662 W (its traction
        // 60 094 − 11 792 + 2662 = 50 964 W ≤ 130 659 W).
        let mut u = [UnitShare::default(); MAX_UNITS];
        u[0] = unit(true, 130_659.0, -223_991.0, 280_112.0);
        u[1] = unit(false, 918.0, -1432.0, 1790.0);
        let c = Candidate {
            p_ice_w: 60_094.0,
            p_mg_w: 3580.0,
            pto_w: 11_792.0,
            clutch_closed: true,
            engine_on: true,
        };
        let o = distribute(
            &c,
            1,
            &u,
            2,
            Topology::Synchronous,
            1,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!(o[1].mg_power_w, 918.0);
        assert_eq!(o[0].mg_power_w, 2662.0);
        assert_eq!(o[0].engine_power_w, 60_094.0);
        assert_eq!(o[1].engine_power_w, 0.0);
        assert!(!gearbox_overloaded(&o, &u, 2));
    }

    #[test]
    fn units_in_different_gears_share_braking_by_their_own_limits() {
        // Unit 0 in 1st gear (braking limit −100 kW), unit 1 in 2nd
        // (−250 kW), MGs ±200 kW; recuperating −300 kW with the clutches
        // open. Equal shares −150/−150 break unit 0's limit; water-filling
        // gives −100/−200 (totals unchanged).
        let mut u = [UnitShare::default(); MAX_UNITS];
        u[0] = unit(true, 200e3, -100e3, 200e3);
        u[1] = unit(true, 300e3, -250e3, 200e3);
        let c = Candidate {
            p_ice_w: 2.0 * 11_792.0,
            p_mg_w: -300e3,
            pto_w: 2.0 * 11_792.0,
            clutch_closed: false,
            engine_on: true,
        };
        let o = distribute(
            &c,
            2,
            &u,
            2,
            Topology::Synchronous,
            1,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (-100e3, -200e3));
        assert_eq!(
            (o[0].engine_power_w, o[1].engine_power_w),
            (11_792.0, 11_792.0)
        );
    }

    #[test]
    fn a_battery_at_its_limit_takes_no_more_and_the_guard_cuts() {
        // As the launch above, but battery 0 can give its MG only the
        // electric power of 2000 W mechanical: unit 0 cannot take the 2662 W
        // the gearbox split needs without overloading battery 0; the shares
        // stay equal and the last guard cuts unit 1's MG to its 918 W
        // gearbox limit (872 W cut > 1 W slack: reported).
        let mut u = [UnitShare::default(); MAX_UNITS];
        u[0] = unit(true, 130_659.0, -223_991.0, 280_112.0);
        u[1] = unit(false, 918.0, -1432.0, 1790.0);
        u[0].pe_max_w = MgAtSpeed::new(&VT, 100.0).electric_power_w(2000.0);
        let c = Candidate {
            p_ice_w: 60_094.0,
            p_mg_w: 3580.0,
            pto_w: 11_792.0,
            clutch_closed: true,
            engine_on: true,
        };
        let mut o = distribute(
            &c,
            1,
            &u,
            2,
            Topology::Synchronous,
            1,
            &MgAtSpeed::new(&VT, 100.0),
        );
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (1790.0, 1790.0));
        let lim = |s: &UnitShare| UnitInputs {
            engine_running: s.engine,
            engine_max_power_w: s.engine_max_w,
            pto_power_w: s.pto_w,
            mg_max_motor_power_w: s.mg_motor_max_w,
            mg_max_generator_power_w: s.mg_generator_max_w,
            gearbox_max_power_w: s.gearbox_max_w,
            gearbox_min_power_w: s.gearbox_min_w,
            gear: 1,
            ..UnitInputs::default()
        };
        let l = [
            lim(&u[0]),
            lim(&u[1]),
            UnitInputs::default(),
            UnitInputs::default(),
        ];
        assert!(enforce_gearbox_limits(&mut o, &l, &[true; MAX_UNITS], 2));
        assert_eq!((o[0].mg_power_w, o[1].mg_power_w), (1790.0, 918.0));
    }

    #[test]
    fn guard_cuts_mg_first_then_engine() {
        let l = UnitInputs {
            engine_running: true,
            engine_max_power_w: 350e3,
            pto_power_w: 10e3,
            mg_max_motor_power_w: 300e3,
            mg_max_generator_power_w: 300e3,
            gearbox_max_power_w: 250e3,
            gearbox_min_power_w: -150e3,
            gear: 2,
            ..UnitInputs::default()
        };
        let fixed = [false; MAX_UNITS];
        let lims = [l; MAX_UNITS];
        // driving: 300 − 10 + 100 = 390 kW through a 250 kW gearbox: the MG's
        // 100 kW go first, then 40 kW of the engine (260 kW)
        let mut o = [UnitOutputs {
            engine_power_w: 300e3,
            mg_power_w: 100e3,
            engine_on: true,
            clutch_closed: true,
            gear_request: 2,
        }; MAX_UNITS];
        assert!(enforce_gearbox_limits(&mut o, &lims, &fixed, 1));
        assert_eq!((o[0].engine_power_w, o[0].mg_power_w), (260e3, 0.0));
        // braking −200 kW by the MG with the clutch open, limit −150 kW
        o[0] = UnitOutputs {
            engine_power_w: 10e3,
            mg_power_w: -200e3,
            engine_on: true,
            clutch_closed: false,
            gear_request: 2,
        };
        assert!(enforce_gearbox_limits(&mut o, &lims, &fixed, 1));
        assert_eq!((o[0].engine_power_w, o[0].mg_power_w), (10e3, -150e3));
        // inside the limits: untouched, not reported; out of gear: no limit
        assert!(!enforce_gearbox_limits(&mut o, &lims, &fixed, 1));
        let mut neutral = lims;
        neutral[0].gear = 0;
        o[0].gear_request = 0;
        o[0].mg_power_w = -290e3;
        assert!(!enforce_gearbox_limits(&mut o, &neutral, &fixed, 1));
        assert_eq!(o[0].mg_power_w, -290e3);
    }
}
