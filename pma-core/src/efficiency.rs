//! Conversion efficiencies of the power paths: η_ICE from the engine's fuel
//! map, η_MG in both quadrants from the MG + inverter loss map, η_BAT from
//! the equivalent circuit (eqs. 12–15) with R_i and U_OC; every map from
//! [`crate::maps::Maps`] (the vehicle's own data).
//!
//! Each component has an "at this operating state" value type
//! ([`EngineAtSpeed`], [`MgAtSpeed`], [`BatteryAtSoc`]): built once per step
//! from the quantities that are the same for every candidate (shaft speeds,
//! SOC), then evaluated per candidate with a handful of multiplications
//! (DESIGN §9 budget). Free functions give the same numbers in one call.
//!
//! Signs (see [`crate::signals`]): mechanical power positive when driving;
//! battery terminal and internal power positive when discharging.
//!
//! # Battery efficiency
//! Terminal power `P_t = U_OC·I − R_i·I²` (eq. 12 times I). The power drawn
//! from (positive) or stored into (negative) the cell chemistry is
//! `P_int = U_OC·I = P_t + R_i·I²` for either sign. Exactly,
//! `I = 2·P_t / (U_OC + sqrt(U_OC² − 4·R_i·P_t))` ([`BatteryAtSoc::internal_power_exact_w`]).
//! In the hot loop we use the third-order expansion in `q = R_i·P_t/U_OC²`:
//! `P_int ≈ P_t·(1 + q + 2q² + 5q³)` (the Catalan series of the square root),
//! whose relative error is `≈ 14q⁴` (below 1e-5 at the ±300 A limit of the
//! case study, where |q| ≈ 0.027; tested against the exact solution).
//! η_BAT = P_t/P_int when discharging, P_int/P_t when charging.

use crate::maps::{Maps, CELL_SOC_POINTS, CELL_SOC_STEP, MG_TORQUE_POINTS};

/// Lowest shaft speed used to convert MG power into torque, rad/s (avoids
/// dividing by zero at standstill; the torque then clamps at the map edge).
pub const MG_MIN_SPEED_RADPS: f32 = 1.0;

/// The engine's fuel line at one speed over brake power:
/// `P_fuel = slope·P_b + offset` (the map's `k(ω)/ω` and `b(ω)`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EngineAtSpeed {
    /// Inverse marginal efficiency a, -.
    pub slope: f32,
    /// Fuel power at zero brake power b, W.
    pub offset_w: f32,
}

impl EngineAtSpeed {
    /// The fuel line of `maps` at `speed_radps` (clamped to the map; the
    /// torque of a power taken at no less than 1 rad/s).
    pub fn new(maps: &Maps, speed_radps: f32) -> Self {
        let (k, b) = maps.engine_fuel_line(speed_radps);
        let w = if speed_radps > 1.0 { speed_radps } else { 1.0 };
        EngineAtSpeed {
            slope: k / w,
            offset_w: b,
        }
    }

    /// Fuel power of one running engine at gross brake power `p_w` (clamped
    /// at 0 below), W (eq. 24: `P_fuel = P_ICE/η_ICE`).
    #[inline]
    pub fn fuel_power_w(&self, p_w: f32) -> f32 {
        let p = if p_w > 0.0 { p_w } else { 0.0 };
        self.slope * p + self.offset_w
    }

    /// η_ICE = P_b / P_fuel at `p_w`, -.
    pub fn efficiency(&self, p_w: f32) -> f32 {
        let f = self.fuel_power_w(p_w);
        if f > 0.0 && p_w > 0.0 {
            p_w / f
        } else {
            0.0
        }
    }
}

/// η_ICE at gross brake power `p_w` (W) and speed (rad/s), -.
pub fn eta_ice(maps: &Maps, p_w: f32, speed_radps: f32) -> f32 {
    EngineAtSpeed::new(maps, speed_radps).efficiency(p_w)
}

/// Fuel power of one engine at `p_w` (W) and speed (rad/s), W.
pub fn fuel_power_w(maps: &Maps, p_w: f32, speed_radps: f32) -> f32 {
    EngineAtSpeed::new(maps, speed_radps).fuel_power_w(p_w)
}

/// Brake specific fuel consumption, g/kWh, for a lower heating value in J/kg:
/// `bsfc = 3.6e9 / (H_u·η)`. Infinite at zero load is reported as `f32::MAX`.
pub fn bsfc_g_per_kwh(maps: &Maps, p_w: f32, speed_radps: f32, lhv_jpkg: f32) -> f32 {
    let eta = eta_ice(maps, p_w, speed_radps);
    if eta > 0.0 && lhv_jpkg > 0.0 {
        3.6e9 / (lhv_jpkg * eta)
    } else {
        f32::MAX
    }
}

/// Torque points of the MG loss map's rows ([`Maps::mg_loss_w`]).
pub const MG_LOSS_POINTS: usize = MG_TORQUE_POINTS;

/// Slots of a loss row's piece table: the [`MG_LOSS_POINTS`] pieces, then
/// copies of the last (constant) piece up to a power of two, so that the
/// piece index is saturated into the table with one instruction (`usat` on
/// the Cortex-M4) instead of a compare and a select per candidate.
const PIECE_SLOTS: usize = 16;
const _: () = assert!(PIECE_SLOTS >= MG_LOSS_POINTS && PIECE_SLOTS.is_power_of_two());

/// A loss row over shaft power held as one affine piece per torque
/// interval: on interval `k` (`|P| ∈ [k, k+1)·seg_w`) the loss is
/// `a_k + b_k·|P|`; beyond the last torque point it is the last value (the
/// map clamps). This is the row's linear interpolation, rearranged once per
/// step so that a candidate costs one index, two loads and one
/// multiply-add (DESIGN §9 budget).
#[derive(Clone, Copy, Debug, PartialEq)]
struct LossPieces {
    /// `[a_k (W), b_k (W of loss per W of shaft power)]` of interval `k`;
    /// from `MG_LOSS_POINTS − 1` on, every slot holds the last piece
    /// `[y_last, 0]`.
    ab: [[f32; 2]; PIECE_SLOTS],
    /// Shaft power of one torque interval, W.
    seg_w: f32,
    /// `1 / seg_w`, 1/W.
    inv_seg_w: f32,
}

/// The piece of scaled shaft power `t` (`|P|/seg_w`): `t` truncated and
/// saturated into the table, `clamp(t as i32, 0, PIECE_SLOTS − 1)` (NaN →
/// 0).
#[inline(always)]
fn piece_index(t: f32) -> usize {
    const TOP: i32 = PIECE_SLOTS as i32 - 1;
    #[cfg(not(target_arch = "x86_64"))]
    {
        // `as` saturates (NaN → 0, from 2^31 on i32::MAX), never panics;
        // through `i32`: one `vcvt` on the ECU, and the clamp into the
        // table one `usat` (every slot past the last torque point holds
        // the last piece, so the piece is that of the map's clamp)
        (t as i32).clamp(0, TOP) as usize
    }
    #[cfg(target_arch = "x86_64")]
    {
        // the same index by float operations, which a vector loop does
        // four lanes at once (its float-to-integer conversion, saturating
        // as `as` is, goes lane by lane): the clamp first (NaN → 0), then
        // the floor of `c ∈ [0, TOP]`: `s = c + 2^23` is `2^23` plus the
        // nearest integer to `c` (the sum's unit in the last place is 1),
        // whose bits are those of `2^23` plus that integer; less 1 where
        // it rounded up (`s − 2^23 > c`, both exact)
        const MAGIC: f32 = 8_388_608.0;
        let c = if t >= TOP as f32 { TOP as f32 } else { t };
        let c = if c >= 0.0 { c } else { 0.0 };
        let s = c + MAGIC;
        let up = (s - MAGIC > c) as u32;
        (s.to_bits().wrapping_sub(MAGIC.to_bits()).wrapping_sub(up) as usize) & (PIECE_SLOTS - 1)
    }
}

impl LossPieces {
    /// The pieces of loss row `y` (W at torque `0, Δ, 2Δ, …`) at shaft
    /// speed `w` (rad/s, `> 0`) with torque step `dt` (N·m).
    fn new(y: &[f32; MG_LOSS_POINTS], dt: f32, w: f32) -> Self {
        let seg_w = dt * w;
        let inv_seg_w = 1.0 / seg_w;
        let mut ab = [[y[MG_LOSS_POINTS - 1], 0.0f32]; PIECE_SLOTS];
        let mut k = 0;
        while k + 1 < MG_LOSS_POINTS {
            // y_k + (y_{k+1} − y_k)·(|P|/seg_w − k)
            let slope = (y[k + 1] - y[k]) * inv_seg_w;
            ab[k] = [y[k] - slope * (k as f32 * seg_w), slope];
            k += 1;
        }
        LossPieces {
            ab,
            seg_w,
            inv_seg_w,
        }
    }

    /// The same row for `n > 0` machines sharing the shaft power equally:
    /// `n·loss(P/n)`.
    fn shared(&self, n: f32) -> Self {
        let mut ab = self.ab;
        let mut k = 0;
        while k < PIECE_SLOTS {
            ab[k][0] *= n;
            k += 1;
        }
        LossPieces {
            ab,
            seg_w: self.seg_w * n,
            inv_seg_w: self.inv_seg_w / n,
        }
    }

    /// Loss at shaft power `p_w` (either sign), W. NaN → the first piece.
    #[inline(always)]
    fn loss_w(&self, p_w: f32) -> f32 {
        let x = libm::fabsf(p_w);
        let [a, b] = self.ab[piece_index(x * self.inv_seg_w)];
        a + b * x
    }

    /// Shaft power whose electric power `P + loss(P)` is `pe_w`, W (exact
    /// inverse on the pieces, bounded scan). Below the no-load loss the
    /// machine generates; where it cannot deliver that much (losses growing
    /// faster than the power) the point of largest generation is returned.
    fn mechanical_power_w(&self, pe_w: f32) -> f32 {
        const LAST: usize = MG_LOSS_POINTS - 1;
        if !pe_w.is_finite() {
            return 0.0;
        }
        let mut k = 0;
        // end of interval k, W
        let mut end = self.seg_w;
        if pe_w >= self.ab[0][0] {
            // motor: pe = x + a_k + b_k·x on interval k
            while k < LAST {
                let [a, b] = self.ab[k];
                let x = (pe_w - a) / (1.0 + b);
                if x <= end {
                    return x;
                }
                end += self.seg_w;
                k += 1;
            }
            pe_w - self.ab[LAST][0]
        } else {
            // generator: pe = −x + a_k + b_k·x
            while k < LAST {
                let [a, b] = self.ab[k];
                let d = b - 1.0;
                if d >= 0.0 {
                    // no more generation possible beyond this torque
                    return -(end - self.seg_w);
                }
                let x = (pe_w - a) / d;
                if x <= end {
                    return -x;
                }
                end += self.seg_w;
                k += 1;
            }
            pe_w - self.ab[LAST][0]
        }
    }
}

/// Shaft speed used for the loss map: magnitude, at least
/// [`MG_MIN_SPEED_RADPS`], non-finite → the minimum.
fn loss_map_speed(speed_radps: f32) -> f32 {
    let w = if speed_radps.is_finite() {
        libm::fabsf(speed_radps)
    } else {
        0.0
    };
    if w > MG_MIN_SPEED_RADPS {
        w
    } else {
        MG_MIN_SPEED_RADPS
    }
}

/// The pieces of the loss map's row at `speed_radps` for one MG.
fn loss_pieces(maps: &Maps, speed_radps: f32) -> LossPieces {
    let w = loss_map_speed(speed_radps);
    let row = maps.mg_loss_row_w(w);
    LossPieces::new(&row, maps.mg_torque_nm.step, w)
}

/// The MG + inverter loss map at one speed (the row over torque, as affine
/// pieces over shaft power).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MgAtSpeed {
    pieces: LossPieces,
}

impl MgAtSpeed {
    /// The loss row of `maps` at `speed_radps` (magnitude used; clamped to
    /// the map).
    pub fn new(maps: &Maps, speed_radps: f32) -> Self {
        MgAtSpeed {
            pieces: loss_pieces(maps, speed_radps),
        }
    }

    /// Electric loss power at mechanical power `p_w` (either sign), W, `> 0`.
    #[inline]
    pub fn loss_w(&self, p_w: f32) -> f32 {
        self.pieces.loss_w(p_w)
    }

    /// Electric power drawn from the DC link at mechanical power `p_w`, W:
    /// `P + P_loss`. Motor mode (`P > 0`) it equals `P/η_MG`; generator mode
    /// (`P < 0`) `P·η_MG` (the form of eq. 25 with η on the correct side).
    #[inline]
    pub fn electric_power_w(&self, p_w: f32) -> f32 {
        p_w + self.loss_w(p_w)
    }

    /// Mechanical power whose electric power is `pe_w`, W: the exact inverse
    /// of [`MgAtSpeed::electric_power_w`] on the piecewise-linear loss row
    /// (bounded scan over its segments, no iteration). For `pe_w` at or above
    /// the no-load loss the MG motors; below it generates, and where the
    /// generator cannot deliver that much (losses growing faster than the
    /// power, at very low speed) the point of largest generation is returned.
    pub fn mechanical_power_w(&self, pe_w: f32) -> f32 {
        self.pieces.mechanical_power_w(pe_w)
    }

    /// η_MG at mechanical power `p_w`: motor `P/(P + P_loss)`, generator
    /// `(|P| − P_loss)/|P|` (0 when the losses exceed the power), -.
    pub fn efficiency(&self, p_w: f32) -> f32 {
        let l = self.loss_w(p_w);
        if p_w > 0.0 {
            p_w / (p_w + l)
        } else if p_w < 0.0 {
            let e = (-p_w - l) / -p_w;
            if e > 0.0 {
                e
            } else {
                0.0
            }
        } else {
            0.0
        }
    }
}

/// η_MG (MG + inverter) at mechanical power `p_w` (W, + motor, − generator)
/// and speed (rad/s), -.
pub fn eta_mg(maps: &Maps, p_w: f32, speed_radps: f32) -> f32 {
    MgAtSpeed::new(maps, speed_radps).efficiency(p_w)
}

/// `n` identical MGs sharing a mechanical power equally.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MgGroup {
    /// The loss map of one MG at the present speed (unequal shares, per unit).
    pub at: MgAtSpeed,
    /// Number of MGs sharing the power (0: no MG available, electric power 0).
    pub count: f32,
    /// The loss of all of them over their total shaft power, `n·loss(P/n)`.
    pieces: LossPieces,
}

impl MgGroup {
    /// `count` MGs of `maps` at `speed_radps`.
    pub fn new(maps: &Maps, speed_radps: f32, count: usize) -> Self {
        let n = count as f32;
        let one = loss_pieces(maps, speed_radps);
        MgGroup {
            at: MgAtSpeed { pieces: one },
            count: n,
            pieces: if count > 0 { one.shared(n) } else { one },
        }
    }

    /// Total electric power for total mechanical power `p_w`, W. Zero torque
    /// (and no MG) means the inverters are off: 0 W (the no-load iron losses
    /// are then a drag on the shaft, not a load on the DC link).
    #[inline(always)]
    pub fn electric_power_w(&self, p_w: f32) -> f32 {
        if self.any() && p_w != 0.0 {
            p_w + self.pieces.loss_w(p_w)
        } else {
            0.0
        }
    }

    /// Some MG takes part (`count > 0`): otherwise every electric power
    /// is 0.
    #[inline(always)]
    pub fn any(&self) -> bool {
        self.count > 0.0
    }

    /// [`MgGroup::electric_power_w`] of a group with an MG
    /// ([`MgGroup::any`]) at a shaft power `p_w` known not to be zero (the
    /// optimiser's inner grid points, see
    /// [`crate::power_vector::PowerVector::inner_grid_has_zero`]): the same
    /// value without either test.
    #[inline(always)]
    pub fn electric_power_active_w(&self, p_w: f32) -> f32 {
        p_w + self.pieces.loss_w(p_w)
    }

    /// The largest `|a_k|` (W) and the largest `|b_k|` (-) of the group's
    /// loss pieces, when every piece's slope is within ±1 (then the
    /// electric power `P + a_k + b_k·|P|` of a taking-part MG does not fall
    /// as `P` rises, on either side of 0 and across the pieces, which meet
    /// at the map's torque points); `None` otherwise (NaN slopes included).
    #[inline]
    pub(crate) fn monotone_piece_bounds(&self) -> Option<(f32, f32)> {
        let mut amax = 0.0f32;
        let mut bmax = 0.0f32;
        let mut k = 0;
        while k < MG_LOSS_POINTS {
            let [a, b] = self.pieces.ab[k];
            let b = libm::fabsf(b);
            let rising = b <= 1.0; // false for NaN
            if !rising {
                return None;
            }
            if b > bmax {
                bmax = b;
            }
            let a = libm::fabsf(a);
            if a > amax {
                amax = a;
            }
            k += 1;
        }
        if amax.is_finite() {
            Some((amax, bmax))
        } else {
            None
        }
    }

    /// Total mechanical power whose total electric power is `pe_w`, W.
    /// Between 0 and the no-load loss the answer is 0 (inverters off): that
    /// is the largest power not exceeding an upper electric bound there.
    pub fn mechanical_power_w(&self, pe_w: f32) -> f32 {
        if self.count <= 0.0 || (pe_w >= 0.0 && pe_w < self.pieces.ab[0][0]) {
            return 0.0;
        }
        self.pieces.mechanical_power_w(pe_w)
    }
}

/// The battery's equivalent circuit at one SOC (eqs. 12–14).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryAtSoc {
    /// Open-circuit voltage U_OC, V.
    pub ocv_v: f32,
    /// Internal resistance when discharging, Ω.
    pub r_discharge_ohm: f32,
    /// Internal resistance when charging, Ω.
    pub r_charge_ohm: f32,
    /// `(R_dis + R_chg) / (2·U_OC²)`, 1/W, and
    q_mean_per_w: f32,
    /// `(R_dis − R_chg) / (2·U_OC²)`, 1/W: `q = R·P_t/U_OC² =
    /// q_mean·P_t + q_half_diff·|P_t|` with the resistance of the sign of
    /// `P_t` (no branch per candidate).
    q_half_diff_per_w: f32,
}

impl BatteryAtSoc {
    /// A pack of `cells_series` cells of `maps` at `soc` whose tabulated cell
    /// resistance is multiplied by `resistance_scale` (n_ser·C_cell/C, see
    /// [`crate::params::ValidParams::battery_resistance_scale`]), `parallel`
    /// identical packs in parallel (equal share).
    pub fn new(
        maps: &Maps,
        soc: f32,
        cells_series: f32,
        resistance_scale: f32,
        parallel: f32,
    ) -> Self {
        let n = if parallel >= 1.0 { parallel } else { 1.0 };
        // the three cell tables share one SOC axis: one cell lookup
        let (i, t) = crate::interp::cell(0.0, 1.0 / CELL_SOC_STEP, CELL_SOC_POINTS, soc);
        let at = |y: &[f32; CELL_SOC_POINTS]| y[i] + (y[i + 1] - y[i]) * t;
        let u = cells_series * at(&maps.cell_ocv_v);
        Self::from_circuit(
            u,
            resistance_scale * at(&maps.cell_resistance_discharge_ohm) / n,
            resistance_scale * at(&maps.cell_resistance_charge_ohm) / n,
        )
    }

    /// From explicit circuit values (U_OC > 0 V, R ≥ 0 Ω).
    pub fn from_circuit(ocv_v: f32, r_discharge_ohm: f32, r_charge_ohm: f32) -> Self {
        let u = if ocv_v > 1.0 { ocv_v } else { 1.0 };
        let inv_u2 = 1.0 / (u * u);
        BatteryAtSoc {
            ocv_v: u,
            r_discharge_ohm,
            r_charge_ohm,
            q_mean_per_w: 0.5 * (r_discharge_ohm + r_charge_ohm) * inv_u2,
            q_half_diff_per_w: 0.5 * (r_discharge_ohm - r_charge_ohm) * inv_u2,
        }
    }

    #[inline]
    fn r(&self, p_t: f32) -> f32 {
        if p_t >= 0.0 {
            self.r_discharge_ohm
        } else {
            self.r_charge_ohm
        }
    }

    /// Internal (chemical) power `U_OC·I` for terminal power `p_t_w`, W, by
    /// the third-order expansion (module docs).
    #[inline(always)]
    pub fn internal_power_w(&self, p_t_w: f32) -> f32 {
        let q = self.q_mean_per_w * p_t_w + self.q_half_diff_per_w * libm::fabsf(p_t_w);
        p_t_w * (1.0 + q * (1.0 + q * (2.0 + 5.0 * q)))
    }

    /// `|R_dis + R_chg|/(2·U_OC²) + |R_dis − R_chg|/(2·U_OC²)`, 1/W: a
    /// bound of `|q|/|P_t|` in [`BatteryAtSoc::internal_power_w`].
    #[inline]
    pub(crate) fn q_bound_per_w(&self) -> f32 {
        libm::fabsf(self.q_mean_per_w) + libm::fabsf(self.q_half_diff_per_w)
    }

    /// Internal power by the exact solution of eq. 12, W. Beyond the maximum
    /// power point the current of the maximum power point is used.
    pub fn internal_power_exact_w(&self, p_t_w: f32) -> f32 {
        self.ocv_v * self.current_exact_a(p_t_w)
    }

    /// Battery current, A (+ discharge), exact solution of `P_t = U_OC·I − R·I²`.
    pub fn current_exact_a(&self, p_t_w: f32) -> f32 {
        let r = self.r(p_t_w);
        let u = self.ocv_v;
        let d = u * u - 4.0 * r * p_t_w;
        if d <= 0.0 {
            return if r > 0.0 { u / (2.0 * r) } else { 0.0 };
        }
        2.0 * p_t_w / (u + libm::sqrtf(d))
    }

    /// Battery current from the expansion, A (+ discharge).
    #[inline]
    pub fn current_a(&self, p_t_w: f32) -> f32 {
        self.internal_power_w(p_t_w) / self.ocv_v
    }

    /// Terminal power at current `i_a` (+ discharge), W: `U_OC·I − R·I²`.
    pub fn terminal_power_at_current_w(&self, i_a: f32) -> f32 {
        let r = if i_a >= 0.0 {
            self.r_discharge_ohm
        } else {
            self.r_charge_ohm
        };
        self.ocv_v * i_a - r * i_a * i_a
    }

    /// Terminal voltage at current `i_a`, V (eq. 12).
    pub fn terminal_voltage_v(&self, i_a: f32) -> f32 {
        let r = if i_a >= 0.0 {
            self.r_discharge_ohm
        } else {
            self.r_charge_ohm
        };
        self.ocv_v - r * i_a
    }

    /// η_BAT at terminal power `p_t_w`: `P_t/P_int` discharging,
    /// `P_int/P_t` charging, 1 at zero power, -.
    pub fn efficiency(&self, p_t_w: f32) -> f32 {
        let pi = self.internal_power_w(p_t_w);
        if p_t_w > 0.0 && pi > 0.0 {
            p_t_w / pi
        } else if p_t_w < 0.0 {
            pi / p_t_w
        } else {
            1.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const VT: crate::maps::Maps = crate::maps::Maps::vt642();
    const RPM: f32 = core::f32::consts::PI / 30.0;

    /// The piece index of the build is the ECU's `clamp(t as i32, 0, 15)`
    /// for every input: special values, the integers and their float
    /// neighbours up to past the table, and random bit patterns.
    #[test]
    fn piece_index_is_the_saturated_truncation() {
        let check = |t: f32| {
            let want = (t as i32).clamp(0, PIECE_SLOTS as i32 - 1) as usize;
            assert_eq!(piece_index(t), want, "{t:e} ({:#x})", t.to_bits());
        };
        for t in [
            0.0f32,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            1e-45,
            2147483648.0,
            8388608.0,
            16777216.0,
        ] {
            check(t);
        }
        for k in -3..40 {
            let x = k as f32;
            for t in [
                x,
                f32::from_bits(x.to_bits().wrapping_add(1)),
                f32::from_bits(x.to_bits().wrapping_sub(1)),
                x + 0.5,
                x - 0.5,
            ] {
                check(t);
            }
        }
        let mut r = 0x2545_F491_4F6C_DD1Du64;
        for _ in 0..200_000 {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            check(f32::from_bits(r as u32));
            // mostly within the table's range
            check((r >> 40) as f32 / (1u64 << 24) as f32 * 20.0 - 2.0);
        }
    }

    #[test]
    fn engine_best_point_matches_fc_ci330() {
        let e = EngineAtSpeed::new(&VT, 1800.0 * RPM);
        // the preset's Willans line at 1800 rpm: 390/(2.12·390 + 52.95) = 0.44343
        assert!((e.efficiency(390e3) - 0.44343).abs() < 2e-4);
        let b = bsfc_g_per_kwh(&VT, 390e3, 1800.0 * RPM, 42.8e6);
        assert!((b - 189.7).abs() < 0.3, "{b}");
        // zero load: fuel = offset, efficiency 0
        assert!((e.fuel_power_w(0.0) - 52_950.0).abs() < 1.0);
        assert_eq!(e.efficiency(0.0), 0.0);
        assert_eq!(bsfc_g_per_kwh(&VT, 0.0, 1800.0 * RPM, 42.8e6), f32::MAX);
        // idle, 600 rpm: a = 2.34, b = 10 kW (the plant's engine data)
        let idle = EngineAtSpeed::new(&VT, 600.0 * RPM);
        assert!((idle.fuel_power_w(50e3) - (2.34 * 50e3 + 10e3)).abs() < 5.0);
    }

    #[test]
    fn mg_quadrants_hand_values() {
        // 1600 rpm, 100 kW: T = 100e3/167.55 = 596.8 N·m; loss by the plant's
        // law 1500 + 5·167.55 + 0.06·167.55² + 0.005·596.8² = 5794 W
        // (between grid points the map is piecewise linear in T: a little higher).
        let m = MgAtSpeed::new(&VT, 1600.0 * RPM);
        let l = m.loss_w(100e3);
        assert!(l > 5794.0 && l < 5900.0, "{l}");
        let eta_m = m.efficiency(100e3);
        let eta_g = m.efficiency(-100e3);
        assert!((eta_m - 100e3 / (100e3 + l)).abs() < 1e-6);
        assert!((eta_g - (100e3 - l) / 100e3).abs() < 1e-6);
        assert!(eta_g < eta_m && eta_m < 0.950 && eta_m > 0.940);
        // motor: Pe = P/η; generator: Pe = P·η
        assert!((m.electric_power_w(100e3) - 100e3 / eta_m).abs() < 0.5);
        assert!((m.electric_power_w(-100e3) - (-100e3 * eta_g)).abs() < 0.5);
        // exact inverse, both quadrants, several speeds
        for rpm in [50.0f32, 300.0, 1600.0, 3000.0] {
            let m = MgAtSpeed::new(&VT, rpm * RPM);
            for pe in [-250e3f32, -30e3, 0.0, 500.0, 30e3, 250e3, 400e3] {
                let p = m.mechanical_power_w(pe);
                if rpm >= 300.0 || pe > 0.0 {
                    let back = m.electric_power_w(p);
                    assert!(
                        (back - pe).abs() < 0.05 + 1e-6 * pe.abs(),
                        "{rpm} rpm, {pe}: {p} → {back}"
                    );
                }
            }
        }
        // at 50 rpm the generator cannot deliver 250 kW: the best it can
        let m50 = MgAtSpeed::new(&VT, 50.0 * RPM);
        let p = m50.mechanical_power_w(-250e3);
        assert!(m50.electric_power_w(p) > -250e3 && p < 0.0);
        assert_eq!(m.efficiency(0.0), 0.0);
        assert!(eta_mg(&VT, 50e3, f32::NAN).is_finite());
    }

    /// The per-step affine pieces are the map's bilinear interpolation
    /// (clamped beyond the last torque point), for one MG and for a group
    /// sharing the power, and the group's inverse undoes its forward map.
    #[test]
    fn loss_pieces_are_the_map_interpolation() {
        for rpm in [0.0f32, 50.0, 400.0, 1234.5, 1600.0, 3000.0, 3500.0] {
            let w = (rpm * RPM).max(MG_MIN_SPEED_RADPS);
            let one = MgAtSpeed::new(&VT, rpm * RPM);
            let mut t = 0.0f32;
            while t <= 2200.0 {
                let map = VT.mg_loss_at_w(w, t);
                for p in [t * w, -t * w] {
                    let l = one.loss_w(p);
                    assert!(
                        (l - map).abs() <= 2e-3 * map,
                        "{rpm} rpm, {t} N·m: {l} vs {map}"
                    );
                }
                t += 37.5;
            }
            for n in 1..=4usize {
                let g = MgGroup::new(&VT, rpm * RPM, n);
                let nf = n as f32;
                for p in [-900e3f32, -250e3, -1e3, 1e3, 60e3, 250e3, 900e3] {
                    let want = p + nf * one.loss_w(p / nf);
                    let got = g.electric_power_w(p);
                    assert!((got - want).abs() <= 1e-5 * want.abs() + 0.05, "{n} × {p}");
                    let back = g.mechanical_power_w(got);
                    // (inverters off between 0 and the no-load loss; no
                    // generation at crawling speed)
                    let off = got >= 0.0 && got < nf * one.loss_w(0.0);
                    if !off && (rpm >= 300.0 || p > 0.0) {
                        assert!(
                            (back - p).abs() <= 1e-5 * p.abs() + 0.05,
                            "{n} × {p}: {back}"
                        );
                    }
                }
                assert_eq!(g.electric_power_w(0.0), 0.0);
            }
        }
        let none = MgGroup::new(&VT, 150.0, 0);
        assert_eq!(none.electric_power_w(1e5), 0.0);
        assert!(!none.any() && MgGroup::new(&VT, 150.0, 2).any());
        assert_eq!(none.mechanical_power_w(1e5), 0.0);
    }

    /// Past the last torque point the loss is the map's last value for any
    /// power, however large (the piece index saturates into the padded
    /// table), and the group's test-free electric power equals the full one
    /// away from zero.
    #[test]
    fn loss_beyond_the_map_is_the_last_value() {
        let w = 150.0f32;
        let last = VT.mg_loss_row_w(w)[MG_LOSS_POINTS - 1];
        let t_last = VT.mg_torque_nm.step * (MG_LOSS_POINTS - 1) as f32;
        let one = MgAtSpeed::new(&VT, w);
        for p in [
            1.01 * t_last * w,
            3.0 * t_last * w,
            1e12,
            3e9 * t_last * w,
            f32::MAX,
        ] {
            assert_eq!(one.loss_w(p), last, "{p}");
            assert_eq!(one.loss_w(-p), last, "{p}");
        }
        assert!((one.loss_w(0.99 * t_last * w) - last).abs() < 0.02 * last);
        let g = MgGroup::new(&VT, w, 2);
        for p in [-9e5f32, -1e3, 1e-3, 5e4, 4e5, 1e12] {
            assert_eq!(g.electric_power_active_w(p), g.electric_power_w(p));
        }
    }

    /// `BatteryAtSoc::new` looks the SOC cell up once for all three tables.
    #[test]
    fn cell_tables_share_one_axis() {
        let b = BatteryAtSoc::new(&VT, 0.37, 181.0, 12.0, 2.0);
        assert_eq!(b.ocv_v, 181.0 * VT.cell_ocv_at_v(0.37));
        let r = crate::interp::lerp_uniform(&VT.cell_resistance_charge_ohm, 0.0, 10.0, 0.37);
        assert!((b.r_charge_ohm - 12.0 * r / 2.0).abs() < 1e-7);
    }

    #[test]
    fn battery_expansion_matches_exact_quadratic() {
        // 181 cells, 90 A·h, 50 %: U = 669.16 V, R_dis = 181·5.0 mΩ·6/90 = 60.33 mΩ
        let b = BatteryAtSoc::new(&VT, 0.5, 181.0, 181.0 * 6.0 / 90.0, 1.0);
        assert!((b.ocv_v - 669.157).abs() < 0.01);
        assert!((b.r_discharge_ohm - 0.060_333).abs() < 1e-5);
        let mut p = -250e3f32;
        while p <= 250e3 {
            let a = b.internal_power_w(p);
            let e = b.internal_power_exact_w(p);
            assert!((a - e).abs() <= 5e-5 * e.abs() + 1e-3, "{p}: {a} vs {e}");
            p += 5e3;
        }
        // ±300 A: terminal power and back
        let pt = b.terminal_power_at_current_w(300.0);
        assert!((b.current_exact_a(pt) - 300.0).abs() < 0.05);
        assert!((b.current_a(pt) - 300.0).abs() < 0.1);
        let pt = b.terminal_power_at_current_w(-300.0);
        assert!((b.current_exact_a(pt) + 300.0).abs() < 0.05);
        // efficiencies below one both ways, one at zero
        assert!(b.efficiency(100e3) < 1.0 && b.efficiency(-100e3) < 1.0);
        assert_eq!(b.efficiency(0.0), 1.0);
        // discharge loses R·I²: P_int − P_t = R·I²
        let i = b.current_exact_a(100e3);
        assert!((b.internal_power_exact_w(100e3) - 100e3 - b.r_discharge_ohm * i * i).abs() < 0.5);
    }
}
