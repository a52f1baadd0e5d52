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
//!
//! # Cost (DESIGN §9: ≤ 10,000 instructions per step at K = 64)
//! Every candidate is evaluated, but the grid (all of them but the two
//! special splits) goes through a loop with the per-step invariants hoisted:
//! the MG loss row as affine pieces over shaft power
//! ([`crate::efficiency::MgGroup`]), the fuel line's `n·b`, `1/ϱ`, and,
//! when the fuel power of the whole grid is provably above 1 mW, without
//! the clamp and the zero-consumption guard (identities there). The numbers
//! are those of [`SystemModel::evaluate`] and [`omega`], operation for
//! operation (tested bit for bit against the plain argmax).

use crate::efficiency::{BatteryAtSoc, EngineAtSpeed, MgGroup};
use crate::power_vector::{Candidate, PowerVector};

mod grid;
#[cfg(target_arch = "x86_64")]
mod lanes;
use grid::{coupled_setup, decoupled_omega, CoupledSetup};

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
    /// Individual operation: the engines the power does not need are
    /// stopped (no fuel) instead of idling ([`crate::individual`]).
    pub spare_engines_stopped: bool,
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
    #[inline(always)]
    pub fn evaluate(&self, c: &Candidate) -> Evaluation {
        let mut coupled = 0usize;
        let fuel = if !c.engine_on || self.engines == 0 {
            0.0
        } else if c.clutch_closed {
            if self.individual {
                coupled = self.engines_needed(c.p_ice_w);
                crate::individual::coupled_fuel_w(
                    &self.engine,
                    &self.engine_idle,
                    self.engines,
                    coupled,
                    self.spare_engines_stopped,
                    c,
                )
            } else {
                // every engine coupled, each at P_ICE/n: Σ (a·P_ICE/n + b)
                coupled = self.engines;
                self.engine.slope * c.p_ice_w + self.engines as f32 * self.engine.offset_w
            }
        } else {
            self.engine_idle.slope * c.p_ice_w + self.engines as f32 * self.engine_idle.offset_w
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

/// Numerator and denominator of Ω (eq. 23) for propelling demand `p_d_w`,
/// battery internal power `internal_w` (+ discharging), fuel power
/// `fuel_w`, auxiliaries `aux_w` and the inverse charge factor `inv_rho`
/// (`1/ϱ`, finite, `> 0`), W: `(P_D + Pe_AUX + Pe_BAT+, P_Fuel + Pe_BAT−/ϱ)`.
///
/// `Pe_BAT+ = max(−P_int, 0) = (|P_int| − P_int)/2` and `Pe_BAT− =
/// max(P_int, 0) = (|P_int| + P_int)/2`, both exact in floating point (a
/// doubling and a halving): no branch per candidate.
#[inline(always)]
pub fn omega_terms(
    p_d_w: f32,
    internal_w: f32,
    fuel_w: f32,
    aux_w: f32,
    inv_rho: f32,
) -> (f32, f32) {
    let a = libm::fabsf(internal_w);
    (
        p_d_w + aux_w + 0.5 * (a - internal_w),
        fuel_w + (0.5 * inv_rho) * (a + internal_w),
    )
}

/// Ω from its terms: `num/den`, 0 when nothing is consumed (`den ≤ 1 mW`).
#[inline(always)]
fn ratio(num: f32, den: f32) -> f32 {
    if den > 1e-3 {
        num / den
    } else {
        0.0
    }
}

/// Ω of eq. (23) for candidate `c` with flows `e`, auxiliaries `aux_w` and
/// charge factor `rho` (`> 0`). 0 when nothing is consumed.
#[inline]
pub fn omega(c: &Candidate, e: &Evaluation, aux_w: f32, rho: f32) -> f32 {
    omega_inv(c, e, aux_w, 1.0 / rho)
}

/// [`omega`] with the inverse charge factor `inv_rho = 1/ϱ` (the optimiser
/// divides once per step).
#[inline(always)]
fn omega_inv(c: &Candidate, e: &Evaluation, aux_w: f32, inv_rho: f32) -> f32 {
    let (num, den) = omega_terms(
        c.p_d_w(),
        e.battery_internal_w,
        e.fuel_power_w,
        aux_w,
        inv_rho,
    );
    ratio(num, den)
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
    let (closed, open) = argmax_by_clutch(pv, model, rho, Some((present_clutch_closed, margin)));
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

#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// Keeps `c` in `slot` when its Ω is strictly larger (or the slot is empty).
#[inline(always)]
fn consider(slot: &mut Option<Choice>, model: &SystemModel, c: Candidate, inv_rho: f32) {
    let e = model.evaluate(&c);
    let w = omega_inv(&c, &e, model.aux_w, inv_rho);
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

/// The per-step invariants of [`SystemModel::evaluate`] and Ω for the grid
/// when every engine is coupled (not individual operation): the same
/// arithmetic, in the same order, as `evaluate` followed by [`omega`], with
/// the loop invariants computed once (the fuel line's `n·b`, `1/ϱ`).
struct CoupledGrid<'a> {
    p_d_w: f32,
    slope: f32,
    offset_all_w: f32,
    aux_w: f32,
    inv_rho: f32,
    model: &'a SystemModel,
}

impl CoupledGrid<'_> {
    /// Fuel power of every engine coupled at `P_ICE = p_ice_w`, before the
    /// clamp at 0, W.
    #[inline(always)]
    fn fuel_w(&self, p_ice_w: f32) -> f32 {
        self.slope * p_ice_w + self.offset_all_w
    }

    /// Ω of the grid candidate with MG power `p_mg` (W). `GUARDED = false`
    /// leaves out the clamp of the fuel power at 0 and the zero-consumption
    /// guard of Ω: only for a grid whose every fuel power is above 1 mW
    /// (then both are identities, see [`coupled_setup`]). `MG` says what is
    /// known of the MGs' electric power: [`MG_ANY`] nothing (both tests of
    /// [`MgGroup::electric_power_w`]), [`MG_ACTIVE`] an MG takes part and
    /// `p_mg` is not 0 ([`MgGroup::electric_power_active_w`], no test),
    /// [`MG_NONE`] no MG takes part (0 W).
    #[inline(always)]
    fn omega<const GUARDED: bool, const MG: u8>(&self, p_mg: f32) -> f32 {
        let (num, fuel, battery) = self.parts::<GUARDED, MG>(p_mg);
        Self::of_parts::<GUARDED>(num, fuel, battery)
    }

    /// The fuel power at `p_mg` as Ω's denominator takes it, W.
    #[inline(always)]
    fn fuel_term<const GUARDED: bool>(&self, p_mg: f32) -> f32 {
        let fuel = self.fuel_w(self.p_d_w - p_mg);
        if GUARDED {
            if fuel > 0.0 {
                fuel
            } else {
                0.0
            }
        } else {
            fuel
        }
    }

    /// Ω's numerator, the fuel power and the battery's term of the
    /// denominator (`den = fuel + battery`) at `p_mg`: the operations of
    /// [`omega_terms`] in its order.
    #[inline(always)]
    fn parts<const GUARDED: bool, const MG: u8>(&self, p_mg: f32) -> (f32, f32, f32) {
        let p_ice = self.p_d_w - p_mg;
        let mut fuel = self.fuel_w(p_ice);
        if GUARDED {
            fuel = if fuel > 0.0 { fuel } else { 0.0 };
        }
        let pe = match MG {
            MG_ACTIVE => self.model.mg.electric_power_active_w(p_mg),
            MG_NONE => 0.0,
            _ => self.model.mg.electric_power_w(p_mg),
        };
        let pt = pe + self.aux_w;
        let internal = self.model.battery.internal_power_w(pt);
        let a = libm::fabsf(internal);
        (
            (p_ice + p_mg) + self.aux_w + 0.5 * (a - internal),
            fuel,
            (0.5 * self.inv_rho) * (a + internal),
        )
    }

    /// Ω from [`CoupledGrid::parts`].
    #[inline(always)]
    fn of_parts<const GUARDED: bool>(num: f32, fuel: f32, battery: f32) -> f32 {
        let den = fuel + battery;
        if GUARDED {
            ratio(num, den)
        } else {
            num / den
        }
    }
}

/// [`CoupledGrid::omega`]: the MGs' electric power by the full definition.
const MG_ANY: u8 = 0;
/// [`CoupledGrid::omega`]: an MG takes part and the shaft power is not 0.
const MG_ACTIVE: u8 = 1;
/// [`CoupledGrid::omega`]: no MG takes part.
const MG_NONE: u8 = 2;

/// [`first_max`] over the coupled grid `g` with the tests that are
/// identities on it left out of the loop: the MGs' presence (`any_mg`,
/// known per step) and, unless `inner_zero` (an inner point is 0 W), their
/// zero-torque test on the inner points.
#[inline(always)]
fn scan_coupled<const GUARDED: bool>(
    g: &CoupledGrid,
    pv: &PowerVector,
    n: usize,
    any_mg: bool,
    inner_zero: bool,
    floor: f32,
) -> (usize, f32) {
    if !any_mg {
        let f = At::<GUARDED, MG_NONE>(g);
        first_max(pv, n, f, f)
    } else if inner_zero {
        let f = At::<GUARDED, MG_ANY>(g);
        first_max(pv, n, f, f)
    } else {
        // the pruned scan only in the common variant (the fuel power
        // provably above 1 mW, an MG taking part, no inner point at 0 W):
        // its code in the others costs more than they would save
        if !GUARDED && n >= 8 && pv.mg_hi_w > pv.mg_lo_w {
            return first_max_pruned::<GUARDED, MG_ANY, MG_ACTIVE>(g, pv, n, floor, || {
                g.model
                    .mg
                    .monotone_piece_bounds()
                    .and_then(|(a, b)| prune_slack(g, pv, n, a, b))
            });
        }
        first_max(pv, n, At::<GUARDED, MG_ANY>(g), At::<GUARDED, MG_ACTIVE>(g))
    }
}

/// The slack `E` (W) of the pruning bound of [`first_max_pruned`] on the
/// coupled grid `g` of `pv` whose MGs' loss pieces have offsets up to
/// `amax_w` and slopes within `±bmax ⊆ [−1, 1]` (`any_mg`; without an MG
/// the electric power is 0), `None` when the bound does not hold or pays
/// nothing.
///
/// Along the grid (the step `> 0`) the fuel power does not rise (slope
/// `≥ 0`; each float operation on the way is monotone, so the computed
/// values too), the MGs' electric power does not fall (slopes `≥ −1` on
/// the motor side and `≤ 1` on the generator side), and so the battery's
/// internal power does not fall where the expansion's `|q| ≤ 1/4` (its
/// derivative `1 + 2q + 6q² + 20q³ ≥ 0.19`). So on a run of points from
/// `p₀` to `p₃` Ω's numerator is at most its value at `p₀` (the stored
/// power falls) and its denominator at least the fuel power at `p₃` plus
/// the battery's term at `p₀`, up to the rounding of the computed values:
/// each within `2^-16·M` (over 200 units in the last place of `M`, against
/// a few dozen on the way), `M = |P_D| + 2·|P_MG|max + P_AUX + 2·|P_t|max`
/// bounding every magnitude in the computation (`|P_t| ≤ (1 + bmax)·|P_MG|
/// + amax + P_AUX`).
#[inline(always)]
fn prune_slack(g: &CoupledGrid, pv: &PowerVector, n: usize, amax_w: f32, bmax: f32) -> Option<f32> {
    let step = pv.grid_step_w();
    let ordered = n >= 8 && step > 0.0 && g.slope >= 0.0; // false for NaN
    if !ordered {
        return None;
    }
    let p_max = max(libm::fabsf(pv.mg_lo_w), libm::fabsf(pv.mg_hi_w));
    let aux = libm::fabsf(g.aux_w);
    let pt_max = (1.0 + bmax) * p_max + amax_w + aux;
    let q_small = g.model.battery.q_bound_per_w() * pt_max <= 0.25;
    if !q_small {
        return None;
    }
    let m = libm::fabsf(g.p_d_w) + 2.0 * p_max + aux + 2.0 * pt_max;
    let e = m * (1.0 / 65536.0);
    if !e.is_finite() || !g.inv_rho.is_finite() {
        return None;
    }
    Some(e)
}

/// Runs skipped by [`first_max_pruned`] (the tests check that they are).
#[cfg(test)]
static PRUNED_RUNS: core::sync::atomic::AtomicU32 = core::sync::atomic::AtomicU32::new(0);

/// [`first_max`] over the coupled grid `g` (`n ≥ 8` points, step `> 0`)
/// with runs of four inner points skipped when a bound proves that none of
/// them reaches the largest Ω found so far, that of the last point
/// (evaluated first) or `floor` ([`grid_floor`], `f32::NEG_INFINITY`:
/// none): Ω there is below it, so no such point is the first maximum, and
/// the result is `first_max`'s bit for bit when that maximum is at least
/// `floor` (otherwise some point's below `floor`). Only on a grid whose
/// last point's Ω is above the first's by an eighth (a rising grid, such
/// as the rebalancing steps' with the optimum at full discharge) or whose
/// floor is an eighth above both end points' Ω; on a flatter grid the
/// bound (loose by the fuel power's change over a run) seldom skips a run
/// and costs more than it saves, so the plain two-points-per-pass scan
/// runs there ([`first_max_from`]). `END` and `INNER` are the MG variants
/// of the end points and of the inner ones ([`CoupledGrid::omega`]);
/// `slack` gives the bound's slack ([`prune_slack`], `None`: the plain
/// scan).
#[inline(always)]
fn first_max_pruned<const GUARDED: bool, const END: u8, const INNER: u8>(
    g: &CoupledGrid,
    pv: &PowerVector,
    n: usize,
    floor: f32,
    slack: impl FnOnce() -> Option<f32>,
) -> (usize, f32) {
    let last = n - 1;
    let lo = pv.mg_lo_w;
    let step = pv.grid_step_w();
    let mut best_j = 0;
    let mut best = g.omega::<GUARDED, END>(pv.grid_mg_w(0));
    let w_last = g.omega::<GUARDED, END>(pv.mg_hi_w);
    let ends = max(best, w_last);
    let steep = w_last > best * 1.125 || floor > ends * 1.125;
    // (the bound's conditions checked only there)
    let Some(e_w) = (if steep { slack() } else { None }) else {
        // a flat or falling grid: the bound seldom skips a run there, and
        // the plain scan is cheaper per point
        return first_max_from(pv, n, At::<GUARDED, INNER>(g), best, w_last);
    };
    // what a run must reach to matter
    let mut bar = max(ends, floor);
    let two_e = e_w + e_w;
    let rho_e = g.inv_rho * e_w;
    let mut j = 1;
    let mut jf = 1.0f32; // == j as f32 (exact below 2^24)
    while j + 4 <= last {
        let (num0, fuel0, bat0) = g.parts::<GUARDED, INNER>(lo + step * jf);
        let fuel3 = g.fuel_term::<GUARDED>(lo + step * (jf + 3.0));
        let den_lo = (fuel3 + bat0) - rho_e;
        if den_lo > 2e-3 && num0 + two_e < bar * den_lo {
            #[cfg(test)]
            PRUNED_RUNS.fetch_add(1, core::sync::atomic::Ordering::Relaxed);
        } else {
            let w0 = CoupledGrid::of_parts::<GUARDED>(num0, fuel0, bat0);
            let w1 = g.omega::<GUARDED, INNER>(lo + step * (jf + 1.0));
            let w2 = g.omega::<GUARDED, INNER>(lo + step * (jf + 2.0));
            let w3 = g.omega::<GUARDED, INNER>(lo + step * (jf + 3.0));
            if w0 > best {
                best = w0;
                best_j = j;
            }
            if w1 > best {
                best = w1;
                best_j = j + 1;
            }
            if w2 > best {
                best = w2;
                best_j = j + 2;
            }
            if w3 > best {
                best = w3;
                best_j = j + 3;
            }
            bar = max(bar, best);
        }
        j += 4;
        jf += 4.0;
    }
    while j < last {
        let w = g.omega::<GUARDED, INNER>(lo + step * jf);
        if w > best {
            best = w;
            best_j = j;
        }
        j += 1;
        jf += 1.0;
    }
    if w_last > best {
        best = w_last;
        best_j = last;
    }
    (best_j, best)
}

/// The inner points and the merge of [`first_max`] given Ω at the first
/// point (`w_first`) and at the last (`w_last`, `n ≥ 3`).
#[inline(always)]
fn first_max_from(
    pv: &PowerVector,
    n: usize,
    inner: impl OmegaAt,
    w_first: f32,
    w_last: f32,
) -> (usize, f32) {
    let last = n - 1;
    let lo = pv.mg_lo_w;
    let step = pv.grid_step_w();
    let mut best_j = 0;
    let mut best = w_first;
    (best_j, best) = scan_inner(&inner, lo, step, last, best_j, best);
    if w_last > best {
        best = w_last;
        best_j = last;
    }
    (best_j, best)
}

/// Ω of a grid candidate by its MG power, W → -, for [`first_max`].
trait OmegaAt: Copy {
    fn at(&self, p_mg: f32) -> f32;
}

/// [`CoupledGrid::omega`]`::<GUARDED, MG>` as an [`OmegaAt`]: inlined at
/// every call (the grid's two end points too, not one out-of-line call
/// for both).
#[derive(Clone, Copy)]
struct At<'a, 'b, const GUARDED: bool, const MG: u8>(&'a CoupledGrid<'b>);

impl<const GUARDED: bool, const MG: u8> OmegaAt for At<'_, '_, GUARDED, MG> {
    #[inline(always)]
    fn at(&self, p_mg: f32) -> f32 {
        self.0.omega::<GUARDED, MG>(p_mg)
    }
}

/// The inner points `1..last` of the grid from `lo` by `step`, two per
/// pass (one loop counter for both), in order: the first largest Ω of
/// `inner` there against `best` at `best_j`, as `(index, Ω)`.
#[inline(always)]
fn scan_inner(
    inner: &impl OmegaAt,
    lo: f32,
    step: f32,
    last: usize,
    mut best_j: usize,
    mut best: f32,
) -> (usize, f32) {
    let mut j = 1;
    let mut jf = 1.0f32; // == j as f32 (exact below 2^24)
    while j + 1 < last {
        let w0 = inner.at(lo + step * jf);
        let w1 = inner.at(lo + step * (jf + 1.0));
        if w0 > best {
            best = w0;
            best_j = j;
        }
        if w1 > best {
            best = w1;
            best_j = j + 1;
        }
        j += 2;
        jf += 2.0;
    }
    if j < last {
        let w = inner.at(lo + step * jf);
        if w > best {
            best = w;
            best_j = j;
        }
    }
    (best_j, best)
}

/// A closure as an [`OmegaAt`].
#[derive(Clone, Copy)]
struct Closure<F>(F);

impl<F: Fn(f32) -> f32 + Copy> OmegaAt for Closure<F> {
    #[inline(always)]
    fn at(&self, p_mg: f32) -> f32 {
        (self.0)(p_mg)
    }
}

/// First largest of `omega(p_mg)` over the grid of `pv` (`n ≥ 1` points):
/// index and Ω. The points are [`PowerVector::grid_mg_w`]`(j)`; the inner
/// ones (`0 < j < n − 1`) go through `inner`, which must give the numbers
/// of `omega` there (a variant with a test left out that is an identity on
/// the inner points).
#[inline(always)]
fn first_max(pv: &PowerVector, n: usize, omega: impl OmegaAt, inner: impl OmegaAt) -> (usize, f32) {
    let last = n - 1;
    let lo = pv.mg_lo_w;
    let mut best_j = 0;
    let step = pv.grid_step_w();
    let mut best = omega.at(pv.grid_mg_w(0));
    if pv.mg_hi_w == lo {
        // A grid of one point repeated (the range closed to a point, or
        // ±0 W at both ends): every candidate is that point (the step is
        // +0, `lo + 0·j = lo` up to the sign of a zero, which no term of
        // Ω sees: the MGs' zero test and `P_D − P_MG` treat ±0 alike), so
        // every Ω is the first one bit for bit (NaN included) and the
        // first maximum is the first point.
        return (0, best);
    }
    // two points per pass (one loop counter for both), in order
    (best_j, best) = scan_inner(&inner, lo, step, last, best_j, best);
    if last > 0 {
        let w = omega.at(pv.mg_hi_w);
        if w > best {
            best = w;
            best_j = last;
        }
    }
    (best_j, best)
}

/// Tests on x86-64: the optimiser takes the ECU's scan instead of the
/// lanes, so the host's tests run the ECU's path (its floor included) end
/// to end. Both give the same picks, so another test running meanwhile
/// checks the same results whichever path it takes.
#[cfg(all(test, target_arch = "x86_64"))]
static SCALAR_SCAN: core::sync::atomic::AtomicBool = core::sync::atomic::AtomicBool::new(false);

/// The grid's scan: [`scan_grid_scalar`] on the ECU, the lanes on x86-64
/// (the exact first maximum whatever the floor: the same picks).
#[inline(always)]
fn scan_grid(
    pv: &PowerVector,
    model: &SystemModel,
    inv_rho: f32,
    floor: f32,
) -> Option<(usize, f32)> {
    #[cfg(target_arch = "x86_64")]
    {
        #[cfg(test)]
        if SCALAR_SCAN.load(core::sync::atomic::Ordering::Relaxed) {
            return scan_grid_scalar(pv, model, inv_rho, floor);
        }
        let _ = floor;
        lanes::scan_grid(pv, model, inv_rho)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        scan_grid_scalar(pv, model, inv_rho, floor)
    }
}

/// The grid of the power vector (clutch closed): index and Ω of its first
/// largest Ω, `None` when it is empty. Every candidate
/// [`PowerVector::grid`]`(j)` is evaluated with the numbers of
/// [`SystemModel::evaluate`] and [`omega`]; only the per-step invariants
/// are hoisted out of the loop (DESIGN §9 budget). Candidates whose Ω is
/// below `floor` may be skipped ([`first_max_pruned`]): the answer is
/// exact when the grid's largest Ω is at least `floor`, otherwise some
/// candidate below it. The ECU's scan (two points per pass, runs of four
/// pruned on a rising grid or below the floor); on x86-64 the grid goes
/// through `lanes::scan_grid` (four candidates per vector operation, no
/// pruning, the floor not used: the exact index and Ω).
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
fn scan_grid_scalar(
    pv: &PowerVector,
    model: &SystemModel,
    inv_rho: f32,
    floor: f32,
) -> Option<(usize, f32)> {
    let n = pv.grid_points;
    if n == 0 {
        return None;
    }
    if !model.individual && model.engines > 0 {
        let CoupledSetup {
            g,
            unguarded,
            any_mg,
            inner_zero,
        } = coupled_setup(pv, model, inv_rho);
        Some(if unguarded {
            scan_coupled::<false>(&g, pv, n, any_mg, inner_zero, floor)
        } else {
            scan_coupled::<true>(&g, pv, n, any_mg, inner_zero, floor)
        })
    } else {
        let f = decoupled_omega(pv, model, inv_rho);
        Some(first_max(pv, n, Closure(f), Closure(f)))
    }
}

/// The Ω below which no grid candidate changes what
/// [`optimise_with_hysteresis`] picks, given the special splits' best with
/// the clutch closed and open (`f32::NEG_INFINITY`: none known).
///
/// A grid candidate replaces the closed best only with an Ω strictly above
/// it, so none below the closed special split's Ω does. With the closed
/// best `c` below the open one `o` (every grid Ω below `o`), the open best
/// wins (`c > o` fails), and it is kept by the hysteresis too unless the
/// clutch is closed now, `margin > 0` and `o ≤ c·(1 + margin)`: below
/// `o/(1 + margin)·(1 − 2^-10)` that fails as well (the rounding of the
/// division and the two products is a few units in the last place,
/// against `2^-10`). So a grid Ω below the larger of the two bounds changes
/// nothing: whether the grid's best is exact there, or which candidate
/// below the bound it is, the same split is picked with the same Ω. Only
/// an open best `o > 0` (finite) gives a bound.
#[inline(always)]
fn grid_floor(
    closed: &Option<Choice>,
    open: &Option<Choice>,
    present_clutch_closed: Option<bool>,
    margin: f32,
) -> f32 {
    let mut floor = f32::NEG_INFINITY;
    if let Some(c) = closed {
        floor = max(floor, c.omega_max); // (NaN: no bound)
    }
    if let Some(o) = open {
        let o = o.omega_max;
        if o > 0.0 && o <= f32::MAX {
            let f = if present_clutch_closed == Some(true) && margin > 0.0 {
                o / (1.0 + margin) * (1.0 - 1.0 / 1024.0)
            } else {
                o
            };
            floor = max(floor, f);
        }
    }
    floor
}

/// Best candidate with the clutch closed and best with it open (one pass,
/// in the order of [`PowerVector::candidate`]). With `decisive =
/// Some((present, margin))` (the arguments of
/// [`optimise_with_hysteresis`]) the grid's part of the closed best is
/// exact only where it can change what `optimise_with_hysteresis` picks:
/// grid candidates whose Ω is below [`grid_floor`] may be skipped (then the
/// closed best is some candidate below the floor, or a special split);
/// with `None` the closed best is exact.
fn argmax_by_clutch(
    pv: &PowerVector,
    model: &SystemModel,
    rho: f32,
    decisive: Option<(Option<bool>, f32)>,
) -> (Option<Choice>, Option<Choice>) {
    let rho = if rho > 1e-3 { rho } else { 1e-3 };
    let inv_rho = 1.0 / rho;
    let mut closed: Option<Choice> = None;
    let mut open: Option<Choice> = None;
    // (each special split on its own: no iterator over copies of both)
    if let Some(c) = pv.pure_electric {
        let slot = if c.clutch_closed {
            &mut closed
        } else {
            &mut open
        };
        consider(slot, model, c, inv_rho);
    }
    if let Some(c) = pv.pure_ice {
        let slot = if c.clutch_closed {
            &mut closed
        } else {
            &mut open
        };
        consider(slot, model, c, inv_rho);
    }
    let floor = match decisive {
        Some((present, margin)) => grid_floor(&closed, &open, present, margin),
        None => f32::NEG_INFINITY,
    };
    if let Some((j, w)) = scan_grid(pv, model, inv_rho, floor) {
        let better = match &closed {
            None => true,
            Some(b) => w > b.omega_max,
        };
        if better {
            let c = pv.grid(j);
            closed = Some(Choice {
                candidate: c,
                evaluation: model.evaluate(&c),
                omega_max: w,
                evaluated: 0,
            });
        }
    }
    (closed, open)
}

#[cfg(test)]
mod tests {
    use super::*;
    const VT: crate::maps::Maps = crate::maps::Maps::vt642();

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
        let mg = MgGroup::new(&VT, w, 2);
        let model = SystemModel {
            engine: EngineAtSpeed::new(&VT, w),
            engine_idle: EngineAtSpeed::new(&VT, 600.0 * core::f32::consts::PI / 30.0),
            engines: 2,
            mg,
            battery: BatteryAtSoc::new(&VT, 0.55, 181.0, 181.0 * 6.0 / 90.0, 2.0),
            aux_w: 30e3,
            individual: false,
            engine_single_max_w: 390e3,
            spare_engines_stopped: false,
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
        let (c, o) = argmax_by_clutch(&pv, &model, 0.6, None);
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

    /// Deterministic pseudo-random numbers in `[lo, hi)` (xorshift).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self, lo: f32, hi: f32) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            lo + (hi - lo) * ((self.0 >> 40) as f32 / (1u64 << 24) as f32)
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next(0.0, n as f32) as usize).min(n - 1)
        }
    }

    /// `argmax_by_clutch` (exact) against the plain definition: every
    /// candidate of `PowerVector::candidate` through
    /// `SystemModel::evaluate` and `omega`, first strictly largest Ω per
    /// clutch state; and `optimise_with_hysteresis` (the grid below the
    /// special splits' floor not searched exactly) against the pick from
    /// those bests. Returns how many of the five hysteresis settings left
    /// the closed best inexact (the floor skipped grid points).
    fn check_against_plain(pv: &PowerVector, model: &SystemModel, rho: f32, case: usize) -> usize {
        let mut below_floor = 0;
        let rho_used = if rho > 1e-3 { rho } else { 1e-3 };
        let mut best: [Option<(Candidate, f32)>; 2] = [None, None];
        for i in 0..pv.len() {
            let c = pv.candidate(i).unwrap();
            let w = omega(&c, &model.evaluate(&c), model.aux_w, rho_used);
            let slot = &mut best[c.clutch_closed as usize];
            if slot.is_none_or(|(_, b)| w > b) {
                *slot = Some((c, w));
            }
        }
        let (closed, open) = argmax_by_clutch(pv, model, rho, None);
        for (got, want) in [(open, best[0]), (closed, best[1])] {
            match (got, want) {
                (None, None) => {}
                (Some(g), Some((c, w))) => {
                    assert_eq!(g.candidate, c, "case {case}");
                    assert_eq!(g.omega_max.to_bits(), w.to_bits(), "case {case}");
                    assert_eq!(g.evaluation, model.evaluate(&c));
                }
                _ => panic!("case {case}: {got:?} vs {want:?}"),
            }
        }
        // on x86-64 the lanes, then the ECU's scan with its floor
        #[cfg(target_arch = "x86_64")]
        let paths = [false, true];
        #[cfg(not(target_arch = "x86_64"))]
        let paths = [true];
        for (scalar, (present, margin)) in paths.into_iter().flat_map(|p| {
            [
                (None, 0.0f32),
                (Some(true), 0.02),
                (Some(false), 0.02),
                (Some(true), 0.3),
                (Some(true), 0.0),
            ]
            .map(|h| (p, h))
        }) {
            #[cfg(target_arch = "x86_64")]
            SCALAR_SCAN.store(scalar, core::sync::atomic::Ordering::Relaxed);
            let got = optimise_with_hysteresis(pv, model, rho, present, margin);
            let want = pick_plain(best, present, margin);
            match (got, want) {
                (None, None) => {}
                (Some(g), Some((c, w))) => {
                    assert_eq!(g.candidate, c, "case {case} {present:?} {margin}");
                    assert_eq!(g.omega_max.to_bits(), w.to_bits(), "case {case}");
                    assert_eq!(g.evaluation, model.evaluate(&c));
                    assert_eq!(g.evaluated as usize, pv.len());
                }
                _ => panic!("case {case}: {got:?} vs {want:?}"),
            }
            let (c, _) = argmax_by_clutch(pv, model, rho, Some((present, margin)));
            if scalar && c != closed {
                below_floor += 1;
            }
        }
        #[cfg(target_arch = "x86_64")]
        SCALAR_SCAN.store(false, core::sync::atomic::Ordering::Relaxed);
        same_scans(pv, model, 1.0 / rho_used);
        below_floor
    }

    /// [`optimise_with_hysteresis`]'s pick by its definition from the
    /// first strictly largest Ω of each clutch state (`best[0]` open,
    /// `best[1]` closed).
    fn pick_plain(
        best: [Option<(Candidate, f32)>; 2],
        present: Option<bool>,
        margin: f32,
    ) -> Option<(Candidate, f32)> {
        let b = match best {
            [Some(o), Some(c)] => Some(if c.1 > o.1 { c } else { o }),
            [o, c] => c.or(o),
        }?;
        match present {
            Some(p) if b.0.clutch_closed != p && margin > 0.0 => match best[p as usize] {
                Some(s) if b.1 <= s.1 * (1.0 + margin) => Some(s),
                _ => Some(b),
            },
            _ => Some(b),
        }
    }

    /// The optimiser's grid scan (hoisted invariants, guards left out when
    /// provably redundant) picks exactly what the plain definition picks:
    /// every candidate of `PowerVector::candidate` through
    /// `SystemModel::evaluate` and `omega`, first strictly largest Ω per
    /// clutch state. Same candidate, bit-identical Ω, over random models
    /// (individual and coupled engines, no MG, zero fuel offsets that make
    /// the guards matter) and grid sizes.
    #[test]
    fn grid_scan_is_the_plain_argmax() {
        use crate::power_vector::{define, Limits, Permissions};
        let mut r = Rng(0x2545_F491_4F6C_DD1D);
        let mut guarded = 0;
        let mut below_floor = 0;
        for case in 0..3000 {
            let w = r.next(1.0, 260.0);
            let engines = 1 + r.below(4);
            let mgs = r.below(5);
            let zero_offset = case % 5 == 0;
            let mut engine = EngineAtSpeed::new(&VT, w.max(62.8));
            if zero_offset {
                engine.offset_w = 0.0;
            }
            let mg = MgGroup::new(&VT, w, mgs);
            let model = SystemModel {
                engine,
                engine_idle: EngineAtSpeed::new(&VT, 62.83),
                engines,
                mg,
                battery: BatteryAtSoc::new(
                    &VT,
                    r.next(0.0, 1.0),
                    181.0,
                    12.07,
                    1.0 + r.below(2) as f32,
                ),
                // nothing consumed at zero traction: the guards decide
                aux_w: if case % 10 == 0 {
                    0.0
                } else {
                    r.next(0.0, 60e3)
                },
                individual: case % 3 == 0,
                engine_single_max_w: 390e3,
                spare_engines_stopped: case % 6 == 0,
            };
            let m = mgs as f32;
            let pto = if case % 4 == 0 {
                0.0
            } else {
                r.next(0.0, 40e3)
            };
            if model.engine.slope * 0.0 + engines as f32 * model.engine.offset_w <= 1e-3
                && pto == 0.0
            {
                guarded += 1;
            }
            let lim = Limits {
                ice_max_w: engines as f32 * r.next(0.0, 390e3),
                pto_w: pto,
                aux_w: model.aux_w,
                mg_motor_max_w: m * r.next(0.0, 300e3),
                mg_generator_max_w: m * r.next(0.0, 300e3),
                mg_electric_max_w: r.next(-50e3, 400e3),
                mg_electric_min_w: r.next(-450e3, 0.0),
                gearbox_max_w: r.next(0.0, 1.5e6),
                gearbox_min_w: -1.2e6,
                ..Limits::default()
            };
            let perm = Permissions {
                engine: true,
                discharge: case % 7 != 0,
                charge: case % 2 == 0,
                pure_electric: case % 11 != 0,
                engine_off_in_pure_electric: case % 13 == 0,
                forced_charge_w: if case % 17 == 0 { 50e3 } else { 0.0 },
            };
            let k = [1usize, 2, 3, 8, 64][r.below(5)];
            let request = if case % 10 == 0 {
                0.0
            } else {
                r.next(-10e3, 1.2e6)
            };
            let pv = define(request, &lim, &perm, &mg, k);
            let rho = r.next(0.0, 1.0);
            below_floor += check_against_plain(&pv, &model, rho, case);
        }
        // Light traction with charging allowed: the pure electric split
        // often beats the whole grid (the floor's case).
        for case in 0..1000 {
            let w = r.next(40.0, 260.0);
            let (engines, mgs) = (1 + r.below(3), 1 + r.below(4));
            let mg = MgGroup::new(&VT, w, mgs);
            let model = SystemModel {
                engine: EngineAtSpeed::new(&VT, w.max(62.8)),
                engine_idle: EngineAtSpeed::new(&VT, 62.83),
                engines,
                mg,
                battery: BatteryAtSoc::new(&VT, r.next(0.2, 0.9), 181.0, 12.07, 2.0),
                aux_w: r.next(0.0, 40e3),
                individual: false,
                engine_single_max_w: 390e3,
                spare_engines_stopped: false,
            };
            let m = mgs as f32;
            let lim = Limits {
                ice_max_w: engines as f32 * 390e3,
                pto_w: r.next(0.0, 30e3),
                aux_w: model.aux_w,
                mg_motor_max_w: m * r.next(50e3, 300e3),
                mg_generator_max_w: m * r.next(50e3, 300e3),
                mg_electric_max_w: r.next(50e3, 400e3),
                mg_electric_min_w: r.next(-450e3, -50e3),
                gearbox_max_w: 1.5e6,
                gearbox_min_w: -1.2e6,
                ..Limits::default()
            };
            let perm = Permissions {
                engine: true,
                discharge: true,
                charge: true,
                pure_electric: true,
                engine_off_in_pure_electric: case % 2 == 0,
                forced_charge_w: 0.0,
            };
            let request = if case % 2 == 0 {
                0.0
            } else {
                r.next(0.0, 60e3)
            };
            let pv = define(request, &lim, &perm, &mg, 64);
            below_floor += check_against_plain(&pv, &model, r.next(0.7, 1.0), case);
        }
        assert!(guarded > 50, "the guarded loop is exercised ({guarded})");
        assert!(
            below_floor > 50,
            "the grid below the floor is skipped ({below_floor})"
        );
        let pruned = PRUNED_RUNS.load(core::sync::atomic::Ordering::Relaxed);
        assert!(pruned > 100, "runs of the grid are skipped ({pruned})");
        // A grid with 0 W exactly at an inner point (the MGs' zero-torque
        // test kept there) and the same grid shifted off it: the loop
        // against the plain argmax, bit for bit.
        let w = 1500.0 * core::f32::consts::PI / 30.0;
        let model = SystemModel {
            engine: EngineAtSpeed::new(&VT, w),
            engine_idle: EngineAtSpeed::new(&VT, 62.8),
            engines: 2,
            mg: MgGroup::new(&VT, w, 2),
            battery: BatteryAtSoc::new(&VT, 0.55, 181.0, 12.07, 2.0),
            aux_w: 30e3,
            individual: false,
            engine_single_max_w: 390e3,
            spare_engines_stopped: false,
        };
        for (lo, hi, k, zero) in [
            (-1e5f32, 1e5f32, 5usize, true),
            (-1e5, 1e5, 65, true),
            (-1e5, 1e5, 64, false),
            (-99e3, 1e5, 5, false),
            // one point repeated (the shortcut of `first_max`)
            (5e4, 5e4, 64, false),
            (-3e4, -3e4, 3, false),
            (0.0, 0.0, 64, true),
            (-0.0, 0.0, 64, true),
            (0.0, -0.0, 2, false),
            (1e5, 1e5, 2, false),
        ] {
            let pv = PowerVector {
                p_d_w: 250e3,
                traction_w: 230e3,
                pto_w: 20e3,
                mg_lo_w: lo,
                mg_hi_w: hi,
                grid_points: k,
                ..PowerVector::default()
            };
            assert_eq!(pv.inner_grid_has_zero(), zero);
            for rho in [1.0f32, 0.5, 0.2] {
                let mut best: Option<(Candidate, f32)> = None;
                for i in 0..pv.len() {
                    let c = pv.candidate(i).unwrap();
                    let w = omega(&c, &model.evaluate(&c), model.aux_w, rho);
                    if best.is_none_or(|(_, b)| w > b) {
                        best = Some((c, w));
                    }
                }
                let (closed, _) = argmax_by_clutch(&pv, &model, rho, None);
                same_scans(&pv, &model, 1.0 / rho);
                let (g, (c, w)) = (closed.unwrap(), best.unwrap());
                assert_eq!(g.candidate, c, "{lo} {hi} {k} {rho}");
                assert_eq!(g.omega_max.to_bits(), w.to_bits());
            }
        }
        // Nothing consumed anywhere on the grid (no fuel offset, no PTO, no
        // auxiliaries, P_D = 0): Ω = 0 by the guard, the first point wins.
        let mut engine = EngineAtSpeed::new(&VT, 150.0);
        engine.offset_w = 0.0;
        let model = SystemModel {
            engine,
            engine_idle: engine,
            engines: 2,
            mg: MgGroup::new(&VT, 150.0, 2),
            battery: BatteryAtSoc::new(&VT, 0.5, 181.0, 12.07, 2.0),
            aux_w: 0.0,
            individual: false,
            engine_single_max_w: 390e3,
            spare_engines_stopped: false,
        };
        for k in 1..4 {
            let pv = PowerVector {
                grid_points: k,
                ..PowerVector::default()
            };
            let (closed, open) = argmax_by_clutch(&pv, &model, 0.5, None);
            assert!(open.is_none());
            let c = closed.unwrap();
            assert_eq!((c.omega_max.to_bits(), c.candidate), (0, pv.grid(0)));
        }
    }

    /// The grid scan of the build ([`scan_grid`]: in lanes on x86-64) and
    /// the ECU's scalar scan with its pruning give the same index and Ω,
    /// bit for bit.
    /// The lanes (x86-64) against the ECU's scan without a floor: the
    /// same index and Ω bit for bit.
    fn same_scans(pv: &PowerVector, model: &SystemModel, inv_rho: f32) {
        #[cfg(target_arch = "x86_64")]
        {
            let a = lanes::scan_grid(pv, model, inv_rho).map(|(j, w)| (j, w.to_bits()));
            let b = scan_grid_scalar(pv, model, inv_rho, f32::NEG_INFINITY)
                .map(|(j, w)| (j, w.to_bits()));
            assert_eq!(a, b, "{pv:?}");
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (pv, model, inv_rho);
    }

    /// The lanes' merge gives the scalar scan's first maximum for any
    /// sequence of Ω: ties (±0 among them), NaN (first or inner),
    /// infinities, every length and starting best.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn lanes_scan_is_the_scalar_first_max() {
        const VALUES: [f32; 9] = [
            0.5,
            0.25,
            0.75,
            0.0,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1.0,
        ];
        let mut r = Rng(0x9E37_79B9_7F4A_7C15);
        for case in 0..20_000 {
            let last = 1 + r.below(70);
            // few distinct values, so that ties are common
            let distinct = 1 + r.below(VALUES.len());
            let mut w = [0.0f32; 72];
            for x in w.iter_mut() {
                *x = VALUES[r.below(distinct)];
            }
            // Ω by the point's index: the grid from 0 by 1 W
            let f = Closure(|p: f32| w[(p as usize).min(71)]);
            let best = VALUES[r.below(VALUES.len())];
            let want = scan_inner(&f, 0.0, 1.0, last, 0, best);
            let got = lanes::scan_inner(&f, 0.0, 1.0, last, 0, best);
            assert_eq!(
                (got.0, got.1.to_bits()),
                (want.0, want.1.to_bits()),
                "case {case}: {:?} from {best}",
                &w[..last]
            );
        }
    }

    /// The branch-free terms of Ω equal the definition with `max(·, 0)`.
    #[test]
    fn omega_terms_equal_the_definition() {
        let mut r = Rng(7);
        for _ in 0..10_000 {
            let internal = r.next(-5e5, 5e5);
            let (fuel, aux, pd, inv_rho) = (
                r.next(0.0, 1e6),
                r.next(0.0, 5e4),
                r.next(0.0, 1e6),
                1.0 / r.next(1e-3, 1.0),
            );
            let stored = if internal < 0.0 { -internal } else { 0.0 };
            let drawn = if internal > 0.0 { internal } else { 0.0 };
            let (num, den) = omega_terms(pd, internal, fuel, aux, inv_rho);
            assert_eq!(num.to_bits(), (pd + aux + stored).to_bits());
            assert_eq!(den.to_bits(), (fuel + drawn * inv_rho).to_bits());
        }
        let (num, den) = omega_terms(1e5, 0.0, 2e5, 0.0, 4.0);
        assert_eq!((num, den), (1e5, 2e5));
    }
}
