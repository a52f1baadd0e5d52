//! Power vector definition (§4.3.1, eqs. 20–22): the propelling demand P_D,
//! the feasible split range [ψ_min, ψ_max] and the candidate splits.
//!
//! # P_D and the PTO
//! `P_D = P_ICE + P_MG` always (eq. 21), with `P_ICE` the engines' gross
//! brake power *including* the PTO they carry. With the clutch closed,
//! `P_D = P_Trac + P_PTO` (the traction at the gearbox input plus the PTO).
//! With the clutch open (pure electric, recuperation) each engine idles on
//! its governor carrying only its PTO: `P_ICE = P_PTO` and `P_MG` is the
//! traction at the gearbox input, so again `P_D = P_Trac + P_PTO`; Table 3's
//! "0" for P_ICE means "constant". With the engine off (start/stop),
//! `P_ICE = P_PTO = 0` and `P_D = P_Trac`. The gearbox constraint of eq. (22),
//! written `P_GR^min ≤ P_D + P_PTO ≤ P_GR^max` in the publication with its
//! `P_PTO < 0`, is therefore `P_GR^min ≤ P_Trac ≤ P_GR^max` here.
//!
//! # ψ_min, ψ_max from the modes
//! Candidates are parametrised by `P_MG` on `[P_MG^lo, P_MG^hi]` (clutch
//! closed), `ψ = P_ICE/P_D = 1 − P_MG/P_D`. The hard limits of eq. (22):
//! `P_PTO ≤ P_ICE ≤ P_ICE^max` (an engine coupled to the drive carries at
//! least its PTO), `−P_Gen^max ≤ P_MG ≤ P_Mot^max`, and the battery current
//! limits mapped through the MG loss map to `P_MG` (`Pe_MG + Pe_AUX` within
//! the terminal power at `I_BAT^max`/`I_BAT^min`). The modes then cut the
//! interval at the pure-ICE point `P_MG^0` (where `Pe_MG = −Pe_AUX`, battery
//! power zero): no discharging mode (Combined, Pure Electric) →
//! `P_MG^hi ≤ P_MG^0` (ψ_min ≥ ψ(Pure ICE)); no Charge mode (SOC ≥ SOC_max,
//! or acceleration, Table 3) → `P_MG^lo ≥ P_MG^0` (ψ_max ≤ ψ(Pure ICE));
//! forced charging (SOC-control trigger) → battery terminal power
//! `≤ −P_chg^min`. So ψ_max follows from the Charge mode (or Pure ICE) and
//! ψ_min from Combined mode, or from Pure Electric when it is feasible
//! (clutch open: ψ = P_PTO/P_D, or 0 with the engine off).
//!
//! The grid has `K` points with the exact end points; the pure-ICE and pure
//! electric splits are added as extra candidates when feasible, so at most
//! `K + 2` candidates are evaluated.

use crate::efficiency::MgGroup;

/// One candidate operating point (totals over all units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Candidate {
    /// Engines' gross brake power P_ICE (PTO included), W, `>= 0`.
    pub p_ice_w: f32,
    /// MGs' mechanical power P_MG, W (+ motor).
    pub p_mg_w: f32,
    /// PTO power the engines carry in this candidate, W.
    pub pto_w: f32,
    /// Clutch closed (engine coupled to the drive).
    pub clutch_closed: bool,
    /// Engines running.
    pub engine_on: bool,
}

impl Candidate {
    /// Propelling demand P_D = P_ICE + P_MG, W (eq. 21).
    #[inline]
    pub fn p_d_w(&self) -> f32 {
        self.p_ice_w + self.p_mg_w
    }

    /// Traction at the gearbox input, W: `P_D − P_PTO`.
    #[inline]
    pub fn traction_w(&self) -> f32 {
        self.p_d_w() - self.pto_w
    }

    /// Split ratio ψ = P_ICE/P_D (eq. 21), 0 when P_D ≤ 1 W.
    pub fn psi(&self) -> f32 {
        let d = self.p_d_w();
        if d > 1.0 {
            self.p_ice_w / d
        } else {
            0.0
        }
    }
}

/// The present limits, summed over the units that take part (eq. 22).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Limits {
    /// Engines' available gross power P_ICE^max, W, `>= 0`.
    pub ice_max_w: f32,
    /// PTO power of the engines when running, W, `>= 0`.
    pub pto_w: f32,
    /// Electric auxiliary power on the DC links, W, `>= 0`.
    pub aux_w: f32,
    /// MGs' motor limit P_MG^max, W, `>= 0`.
    pub mg_motor_max_w: f32,
    /// MGs' generator limit magnitude −P_MG^min, W, `>= 0`.
    pub mg_generator_max_w: f32,
    /// Largest total MG electric power the batteries allow (I_BAT^max, after
    /// the auxiliaries), W.
    pub mg_electric_max_w: f32,
    /// Smallest (most negative) total MG electric power the batteries allow
    /// (I_BAT^min, after the auxiliaries), W.
    pub mg_electric_min_w: f32,
    /// Gearbox input limit when driving P_GR^max, W, `>= 0`.
    pub gearbox_max_w: f32,
    /// Gearbox input limit when braking P_GR^min, W, `<= 0`.
    pub gearbox_min_w: f32,
    /// With equal MG shares over batteries whose auxiliary loads differ:
    /// `m·max_i(Pe_AUX,i) − ΣPe_AUX`, W, `>= 0` (0 for equal loads or one
    /// battery). No battery discharges when `Pe_MG ≤ −Pe_AUX − this`.
    pub aux_excess_w: f32,
    /// `ΣPe_AUX − m·min_i(Pe_AUX,i)`, W, `>= 0`. No battery charges when
    /// `Pe_MG ≥ −Pe_AUX + this`.
    pub aux_deficit_w: f32,
}

/// What the feasible modes permit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Permissions {
    /// A healthy engine is available (Pure ICE feasible).
    pub engine: bool,
    /// Discharging splits allowed (Combined).
    pub discharge: bool,
    /// Charging splits allowed (Charge).
    pub charge: bool,
    /// Pure electric allowed.
    pub pure_electric: bool,
    /// Pure electric with the engine off (start/stop "always").
    pub engine_off_in_pure_electric: bool,
    /// Forced charging: battery terminal power must be `<= −this`, W (0: none).
    pub forced_charge_w: f32,
}

/// The result of the power vector definition.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PowerVector {
    /// Traction request after the gearbox and feasibility saturation, W.
    pub traction_w: f32,
    /// Propelling demand with the clutch closed, P_D = P_Trac + P_PTO, W.
    pub p_d_w: f32,
    /// PTO carried by the engines, W.
    pub pto_w: f32,
    /// Lower end of the P_MG grid, W (ψ_max end).
    pub mg_lo_w: f32,
    /// Upper end of the P_MG grid, W (ψ_min end of the clutch-closed splits).
    pub mg_hi_w: f32,
    /// Number of grid points (0: no clutch-closed split is feasible).
    pub grid_points: usize,
    /// The pure-ICE split (battery power zero), when feasible.
    pub pure_ice: Option<Candidate>,
    /// The pure electric split, when feasible.
    pub pure_electric: Option<Candidate>,
    /// The request had to be reduced to fit the limits.
    pub limited: bool,
}

impl PowerVector {
    /// Spacing of the grid in P_MG, W: `(P_MG^hi − P_MG^lo)/(K − 1)` (0 for
    /// fewer than two points).
    #[inline]
    pub fn grid_step_w(&self) -> f32 {
        let n = self.grid_points;
        if n >= 2 {
            (self.mg_hi_w - self.mg_lo_w) / (n - 1) as f32
        } else {
            0.0
        }
    }

    /// P_MG of grid point `j`, W: `P_MG^lo + j·step`, the last point exactly
    /// `P_MG^hi` (and the first exactly `P_MG^lo`).
    #[inline]
    pub fn grid_mg_w(&self, j: usize) -> f32 {
        if self.grid_points >= 2 && j + 1 >= self.grid_points {
            self.mg_hi_w
        } else {
            self.mg_lo_w + self.grid_step_w() * j as f32
        }
    }

    /// Some inner grid point (`0 < j < grid_points − 1`, P_MG =
    /// `P_MG^lo + j·step`) is exactly 0 W. `lo + step·j` is 0 only when
    /// `step·j` rounds to exactly `−lo`; the products are strictly monotone
    /// in `j` (consecutive ones differ by `|step|`, far more than their
    /// rounding at `j < 2^20`), so only the `j` nearest to `−lo/step` (that
    /// quotient is within `j·2^-23 < 0.5` of it) can be such a point.
    pub fn inner_grid_has_zero(&self) -> bool {
        let n = self.grid_points;
        if n < 3 {
            return false;
        }
        let lo = self.mg_lo_w;
        let step = self.grid_step_w();
        if step == 0.0 {
            return lo == 0.0;
        }
        let est = -lo / step + 0.5;
        // `as` saturates (NaN, negative → 0), never panics
        let j = est as u32 as usize;
        j >= 1 && j + 1 < n && lo + step * j as f32 == 0.0
    }

    /// Grid candidate `j` of `grid_points` (exact end points).
    pub fn grid(&self, j: usize) -> Candidate {
        let p_mg = self.grid_mg_w(j);
        Candidate {
            p_ice_w: self.p_d_w - p_mg,
            p_mg_w: p_mg,
            pto_w: self.pto_w,
            clutch_closed: true,
            engine_on: true,
        }
    }

    /// Number of candidates: grid plus the feasible special splits.
    pub fn len(&self) -> usize {
        self.grid_points + self.pure_ice.is_some() as usize + self.pure_electric.is_some() as usize
    }

    /// True when no candidate is feasible.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Candidate `i` in evaluation order: pure electric, pure ICE, then the
    /// grid from ψ_max to ψ_min. `None` beyond [`PowerVector::len`].
    pub fn candidate(&self, i: usize) -> Option<Candidate> {
        let mut i = i;
        if let Some(c) = self.pure_electric {
            if i == 0 {
                return Some(c);
            }
            i -= 1;
        }
        if let Some(c) = self.pure_ice {
            if i == 0 {
                return Some(c);
            }
            i -= 1;
        }
        if i < self.grid_points {
            Some(self.grid(i))
        } else {
            None
        }
    }

    /// ψ_min and ψ_max over the feasible candidates (0, 0 when none). ψ is
    /// monotone on the grid, so the ends and the special splits suffice.
    pub fn psi_range(&self) -> (f32, f32) {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        let mut take = |c: Candidate| {
            let p = c.psi();
            lo = if p < lo { p } else { lo };
            hi = if p > hi { p } else { hi };
        };
        if self.grid_points > 0 {
            take(self.grid(0));
            take(self.grid(self.grid_points - 1));
        }
        if let Some(c) = self.pure_ice {
            take(c);
        }
        if let Some(c) = self.pure_electric {
            take(c);
        }
        if lo <= hi {
            (lo, hi)
        } else {
            (0.0, 0.0)
        }
    }
}

#[inline]
fn max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}
#[inline]
fn min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// The MGs' feasible mechanical power range `[lo, hi]`, W: their own limits
/// intersected with the battery current limits mapped through the loss map.
/// When the two contradict (the battery would need more generation than
/// the MGs can give, or cannot take what they must give), the MG limits win
/// (the range collapses to the point of the MG range nearest to the battery
/// range) and the third value is `false`: the battery limit cannot be kept.
pub fn mg_range(lim: &Limits, mg: &MgGroup) -> (f32, f32, bool) {
    let lo_m = -max(lim.mg_generator_max_w, 0.0);
    let hi_m = max(lim.mg_motor_max_w, 0.0);
    let lo_b = mg.mechanical_power_w(lim.mg_electric_min_w);
    let hi_b = mg.mechanical_power_w(lim.mg_electric_max_w);
    let lo = max(lo_m, lo_b);
    let hi = min(hi_m, hi_b);
    if lo <= hi {
        (lo, hi, true)
    } else {
        let p = if hi_b < lo_m {
            lo_m
        } else {
            min(max(lo_b, lo_m), hi_m)
        };
        (p, p, false)
    }
}

/// Defines the power vector for a driving request (acceleration or cruising)
/// with `k` grid points. Inputs must be finite (the controller sanitises
/// them); the result respects every limit in `lim`.
pub fn define(
    traction_request_w: f32,
    lim: &Limits,
    perm: &Permissions,
    mg: &MgGroup,
    k: usize,
) -> PowerVector {
    define_with_range(traction_request_w, lim, perm, mg, mg_range(lim, mg), k)
}

/// [`define`] with the MGs' range already computed: `range` must be
/// [`mg_range`]`(lim, mg)` (the controller needs it for its fault flags
/// anyway and computes it once per step).
pub fn define_with_range(
    traction_request_w: f32,
    lim: &Limits,
    perm: &Permissions,
    mg: &MgGroup,
    range: (f32, f32, bool),
    k: usize,
) -> PowerVector {
    let p_mg_ice = pure_ice_mg_w(lim, mg);
    define_with_points(traction_request_w, lim, perm, mg, range, p_mg_ice, k)
}

/// The MGs' power at the pure-ICE point, W: they generate exactly the
/// auxiliaries (battery power zero); 0 without an MG.
#[inline]
pub fn pure_ice_mg_w(lim: &Limits, mg: &MgGroup) -> f32 {
    if mg.count > 0.0 {
        mg.mechanical_power_w(-lim.aux_w)
    } else {
        0.0
    }
}

/// [`define_with_range`] with the pure-ICE point already computed as well:
/// `p_mg_ice` must be [`pure_ice_mg_w`]`(lim, mg)` (the route mode defines
/// the vector twice in a step and needs the point itself: one inverse of the
/// loss map, not three).
pub fn define_with_points(
    traction_request_w: f32,
    lim: &Limits,
    perm: &Permissions,
    mg: &MgGroup,
    range: (f32, f32, bool),
    p_mg_ice: f32,
    k: usize,
) -> PowerVector {
    let mut limited = false;
    let mut p_trac = max(traction_request_w, 0.0);
    if p_trac > lim.gearbox_max_w {
        p_trac = max(lim.gearbox_max_w, 0.0);
        limited = true;
    }
    let (mg_lo_phys, mg_hi_phys, consistent) = range;
    if !consistent {
        limited = true;
    }

    let mut pv = PowerVector {
        pto_w: lim.pto_w,
        ..PowerVector::default()
    };

    if !perm.engine {
        // Electric only (no engine): pure electric up to the MG/battery limit.
        let hi = if perm.pure_electric && lim.mg_electric_max_w >= 0.0 {
            max(mg_hi_phys, 0.0)
        } else {
            0.0
        };
        if p_trac > hi {
            p_trac = hi;
            limited = true;
        }
        pv.traction_w = p_trac;
        pv.pto_w = 0.0;
        pv.p_d_w = p_trac;
        if mg.electric_power_w(p_trac) > lim.mg_electric_max_w {
            // The battery cannot even carry the auxiliaries: nothing feasible.
            pv.traction_w = 0.0;
            pv.p_d_w = 0.0;
            pv.limited = true;
            return pv;
        }
        pv.pure_electric = Some(Candidate {
            p_ice_w: 0.0,
            p_mg_w: p_trac,
            pto_w: 0.0,
            clutch_closed: false,
            engine_on: false,
        });
        pv.limited = limited;
        return pv;
    }

    // Soft (mode) limits on P_MG.
    let mut lo = mg_lo_phys;
    let mut hi = mg_hi_phys;
    // (with equal auxiliary loads the SOC limits are the pure-ICE point)
    if !perm.charge {
        let p = if lim.aux_deficit_w > 0.0 {
            mg.mechanical_power_w(-lim.aux_w + lim.aux_deficit_w)
        } else {
            p_mg_ice
        };
        lo = max(lo, p);
    }
    if !perm.discharge {
        let p = if lim.aux_excess_w > 0.0 {
            mg.mechanical_power_w(-lim.aux_w - lim.aux_excess_w)
        } else {
            p_mg_ice
        };
        hi = min(hi, p);
    }
    if perm.charge && perm.forced_charge_w > 0.0 {
        hi = min(hi, mg.mechanical_power_w(-lim.aux_w - perm.forced_charge_w));
        if hi < lo {
            // Cannot charge that much: charge as much as the limits allow.
            hi = lo;
        }
    }
    if lo > hi {
        // The SOC rules and the battery limits contradict each other (only
        // with unequal auxiliary loads on separate batteries): hold the total
        // battery power at zero (pure ICE) within the MGs' own limits, flagged.
        let p = min(max(p_mg_ice, -lim.mg_generator_max_w), lim.mg_motor_max_w);
        lo = p;
        hi = p;
        limited = true;
    }
    // Engine limits: P_PTO ≤ P_D − P_MG ≤ P_ICE^max.
    let ice_max = max(lim.ice_max_w, 0.0);
    if p_trac + lim.pto_w - ice_max > hi {
        p_trac = max(ice_max - lim.pto_w + hi, 0.0);
        limited = true;
    }
    let p_d = p_trac + lim.pto_w;
    lo = max(lo, p_d - ice_max);
    hi = min(hi, p_trac);
    if lo > hi {
        lo = hi;
    }
    pv.traction_w = p_trac;
    pv.p_d_w = p_d;
    pv.mg_lo_w = lo;
    pv.mg_hi_w = hi;
    pv.grid_points = if k >= 2 { k } else { 1 };
    if p_mg_ice >= lo && p_mg_ice <= hi {
        pv.pure_ice = Some(Candidate {
            p_ice_w: p_d - p_mg_ice,
            p_mg_w: p_mg_ice,
            pto_w: lim.pto_w,
            clutch_closed: true,
            engine_on: true,
        });
    }
    // Pure electric only when the MGs and the battery can deliver it.
    let pe_ok = p_trac <= mg_hi_phys && mg.electric_power_w(p_trac) <= lim.mg_electric_max_w;
    if perm.pure_electric && perm.discharge && pe_ok && perm.forced_charge_w <= 0.0 {
        let off = perm.engine_off_in_pure_electric;
        let pto = if off { 0.0 } else { lim.pto_w };
        // With the clutch open the engine carries only its PTO.
        if pto <= ice_max || off {
            pv.pure_electric = Some(Candidate {
                p_ice_w: pto,
                p_mg_w: p_trac,
                pto_w: pto,
                clutch_closed: false,
                engine_on: !off,
            });
        }
    }
    pv.limited = limited;
    pv
}

/// Rule-based recuperation (deceleration, Table 3): clutch open, engines
/// idle carrying their PTO (or stay off), the MGs brake as much as their
/// generator limit and the battery charge limit allow (only the auxiliaries'
/// share when charging is forbidden). Returns the candidate and the friction
/// brake power (W, `>= 0`) that takes the rest of the request.
pub fn recuperation(
    traction_request_w: f32,
    lim: &Limits,
    charge_ok: bool,
    electric: bool,
    engine_on: bool,
    mg: &MgGroup,
) -> (Candidate, f32) {
    let req = max(min(traction_request_w, 0.0), min(lim.gearbox_min_w, 0.0));
    let friction_extra = min(traction_request_w, 0.0) - req; // beyond the gearbox: friction
    let mut p = 0.0;
    if electric && mg.count > 0.0 {
        let (lo_phys, hi_phys, _) = mg_range(lim, mg);
        let mut lo = lo_phys;
        if !charge_ok {
            lo = max(
                lo,
                mg.mechanical_power_w(-lim.aux_w + max(lim.aux_deficit_w, 0.0)),
            );
        }
        p = min(max(req, lo), hi_phys);
        // Never brake harder than requested, never drive while braking.
        p = min(max(p, req), 0.0);
        p = max(p, lo_phys);
    }
    let pto = if engine_on { lim.pto_w } else { 0.0 };
    let c = Candidate {
        p_ice_w: min(pto, max(lim.ice_max_w, pto)),
        p_mg_w: p,
        pto_w: pto,
        clutch_closed: false,
        engine_on,
    };
    (c, max(p - req, 0.0) - friction_extra)
}

/// Torque reserve the engines' idle governor keeps at halt, as a fraction
/// of the full-load power at the present speed, -. At halt (gear in
/// neutral, clutch closed) nothing but the governor holds the engine speed:
/// a demand at 100 % of the full-load power leaves it no torque to correct
/// a speed dip, the speed sags, the full-load power reported at that speed
/// falls with it and the next demand follows it down (in the closed loop the
/// engines were lugged from 600 to ≈ 376 rpm while charging at halt, at a
/// fuel rate of 1100 N·m at idle for 43 kW delivered: η_chrg ≈ 0.16 instead
/// of the η_chrg^op ≈ 0.33 of eq. 19).
pub const HALT_GOVERNOR_RESERVE: f32 = 0.1;

/// Rule-based halt candidates (Table 3). `charge_w` is the battery charging
/// power wanted at the terminal (0 for normal halt). Clutch closed, gear in
/// neutral: the engine drives the MGs, which supply the auxiliaries (and
/// charge). Engine limited to `(1 − HALT_GOVERNOR_RESERVE)·P_ICE^max` (but
/// never below its PTO), MGs and battery to their limits.
pub fn halt(lim: &Limits, charge_w: f32, electric: bool, mg: &MgGroup) -> Candidate {
    let mut p = 0.0;
    if electric && mg.count > 0.0 {
        let (lo_phys, hi_phys, _) = mg_range(lim, mg);
        p = mg.mechanical_power_w(-lim.aux_w - max(charge_w, 0.0));
        // engine limit: P_ICE = P_PTO − P_MG ≤ (1 − reserve)·P_ICE^max
        let ice_max = max(lim.ice_max_w * (1.0 - HALT_GOVERNOR_RESERVE), lim.pto_w);
        p = max(p, lim.pto_w - ice_max);
        p = min(max(p, lo_phys), hi_phys);
    }
    Candidate {
        p_ice_w: lim.pto_w - p,
        p_mg_w: p,
        pto_w: lim.pto_w,
        clutch_closed: true,
        engine_on: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const VT: crate::maps::Maps = crate::maps::Maps::vt642();

    fn lim() -> Limits {
        Limits {
            ice_max_w: 780e3,
            pto_w: 20e3,
            aux_w: 30e3,
            mg_motor_max_w: 600e3,
            mg_generator_max_w: 600e3,
            mg_electric_max_w: 370e3,
            mg_electric_min_w: -430e3,
            gearbox_max_w: 1.2e6,
            gearbox_min_w: -1.2e6,
            ..Limits::default()
        }
    }
    fn perm() -> Permissions {
        Permissions {
            engine: true,
            discharge: true,
            charge: true,
            pure_electric: true,
            engine_off_in_pure_electric: false,
            forced_charge_w: 0.0,
        }
    }
    const W: f32 = 1600.0 * core::f32::consts::PI / 30.0;

    #[test]
    fn bounds_follow_eq22_and_modes() {
        let mg = MgGroup::new(&VT, W, 2);
        let l = lim();
        let pv = define(200e3, &l, &perm(), &mg, 8);
        assert_eq!(pv.p_d_w, 220e3);
        // P_MG ≤ P_Trac (P_ICE ≥ P_PTO); P_MG ≥ battery charge limit in mechanical terms
        assert_eq!(pv.mg_hi_w, 200e3);
        assert!((mg.electric_power_w(pv.mg_lo_w) - l.mg_electric_min_w).abs() < 5.0);
        let pe = pv.pure_electric.unwrap();
        assert_eq!(
            (pe.p_ice_w, pe.p_mg_w, pe.clutch_closed),
            (20e3, 200e3, false)
        );
        let pi = pv.pure_ice.unwrap();
        assert!((mg.electric_power_w(pi.p_mg_w) + 30e3).abs() < 1.0);
        for i in 0..pv.len() {
            let c = pv.candidate(i).unwrap();
            assert!((c.p_d_w() - 220e3).abs() < 0.5);
            assert!(c.p_ice_w >= 20e3 - 0.5 && c.p_ice_w <= 780e3 + 0.5);
        }
        assert_eq!(pv.len(), 10);
        // exact grid ends
        assert_eq!(pv.grid(0).p_mg_w, pv.mg_lo_w);
        assert_eq!(pv.grid(7).p_mg_w, pv.mg_hi_w);
        // no charge → ψ_max at pure ICE; no discharge → ψ_min at pure ICE
        let pv = define(
            200e3,
            &l,
            &Permissions {
                charge: false,
                ..perm()
            },
            &mg,
            8,
        );
        assert_eq!(pv.mg_lo_w, pi.p_mg_w);
        let pv = define(
            200e3,
            &l,
            &Permissions {
                discharge: false,
                ..perm()
            },
            &mg,
            8,
        );
        assert_eq!(pv.mg_hi_w, pi.p_mg_w);
        assert!(pv.pure_electric.is_none());
        let (psi_min, psi_max) = pv.psi_range();
        assert!((psi_min - pi.psi()).abs() < 1e-6 && psi_max > 1.0);
    }

    #[test]
    fn demand_beyond_limits_is_saturated() {
        let mg = MgGroup::new(&VT, W, 2);
        let l = lim();
        let pv = define(5e6, &l, &perm(), &mg, 8);
        assert!(pv.limited);
        // gearbox 1.2 MW → engine 780 kW + MG up to its battery-limited power
        let hi = mg.mechanical_power_w(l.mg_electric_max_w);
        assert!((pv.traction_w - (780e3 - 20e3 + hi)).abs() < 1.0);
        assert!(pv.pure_electric.is_none(), "battery cannot deliver it");
        assert_eq!(pv.grid_points, 8);
        assert!((pv.mg_lo_w - pv.mg_hi_w).abs() < 1.0);
    }

    #[test]
    fn recuperation_and_halt_rules() {
        let mg = MgGroup::new(&VT, W, 2);
        let l = lim();
        let (c, fr) = recuperation(-800e3, &l, true, true, true, &mg);
        let lo = mg.mechanical_power_w(l.mg_electric_min_w);
        assert!((c.p_mg_w - lo).abs() < 1.0);
        assert!((fr - (c.p_mg_w + 800e3)).abs() < 1.0);
        assert_eq!(c.p_ice_w, 20e3);
        let (c, fr) = recuperation(-800e3, &l, false, true, true, &mg);
        assert!(
            (mg.electric_power_w(c.p_mg_w) + 30e3).abs() < 1.0,
            "only the auxiliaries"
        );
        assert!(fr > 0.0);
        let (c, fr) = recuperation(-800e3, &l, true, false, true, &mg);
        assert_eq!((c.p_mg_w, fr), (0.0, 800e3));
        let h = halt(&l, 0.0, true, &mg);
        assert!((mg.electric_power_w(h.p_mg_w) + 30e3).abs() < 1.0);
        assert!((h.p_d_w() - 20e3).abs() < 0.01);
        let h = halt(&l, 100e3, true, &mg);
        assert!((mg.electric_power_w(h.p_mg_w) + 130e3).abs() < 1.0);
        // halt charging beyond 90 % of the engines' full-load power: capped
        // there (governor reserve), the MGs generate the rest of it
        let small = Limits {
            ice_max_w: 100e3,
            ..l
        };
        let h = halt(&small, 100e3, true, &mg);
        assert!((h.p_ice_w - 90e3).abs() < 0.01, "{h:?}");
        assert!((h.p_mg_w + 70e3).abs() < 0.01);
        // never below the PTO
        let tiny = Limits {
            ice_max_w: 21e3,
            ..l
        };
        let h = halt(&tiny, 0.0, true, &mg);
        assert!(
            (h.p_ice_w - 20e3).abs() < 0.01 && h.p_mg_w.abs() < 0.01,
            "{h:?}"
        );
    }

    #[test]
    fn inner_grid_zero_found_exactly() {
        // against the plain scan of the inner points, on grids built to
        // hit 0 W exactly and on random ones
        let scan = |pv: &PowerVector| {
            let step = pv.grid_step_w();
            (1..pv.grid_points.saturating_sub(1)).any(|j| pv.mg_lo_w + step * j as f32 == 0.0)
        };
        let grid = |lo: f32, hi: f32, k: usize| PowerVector {
            mg_lo_w: lo,
            mg_hi_w: hi,
            grid_points: k,
            ..PowerVector::default()
        };
        // by hand: −100 kW … 100 kW in 3 and 5 points has 0 W inside; in 4
        // points (step 66.7 kW) it has not; 0 W as an end point is not inner
        assert!(grid(-1e5, 1e5, 3).inner_grid_has_zero());
        assert!(grid(-1e5, 1e5, 5).inner_grid_has_zero());
        assert!(!grid(-1e5, 1e5, 4).inner_grid_has_zero());
        assert!(!grid(0.0, 1e5, 64).inner_grid_has_zero());
        assert!(!grid(-1e5, 0.0, 64).inner_grid_has_zero());
        assert!(grid(0.0, 0.0, 64).inner_grid_has_zero());
        assert!(!grid(0.0, 0.0, 2).inner_grid_has_zero());
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut zeros = 0;
        for case in 0..20_000 {
            let k = 1 + (next() % 80) as usize;
            let pv = if case % 2 == 0 {
                // an exact multiple of a step below and above 0 W
                let step = (1 + next() % 4000) as f32 * 25.0;
                let below = (next() % k as u64) as f32;
                grid(-below * step, (k as f32 - 1.0 - below) * step, k)
            } else {
                let lo = -((next() % 600_000) as f32) * 1.37;
                let hi = ((next() % 600_000) as f32) * 0.91;
                grid(lo, hi, k)
            };
            let want = scan(&pv);
            zeros += want as usize;
            assert_eq!(pv.inner_grid_has_zero(), want, "case {case}: {pv:?}");
        }
        assert!(
            zeros > 1000,
            "grids with 0 W inside are exercised ({zeros})"
        );
    }
}
