//! The optimiser's grid scan in lanes, for hosts with vector units (x86-64).
//!
//! The grid's inner candidates are evaluated [`LANES`] at a time, each lane
//! by the scalar code of its candidate ([`CoupledGrid::omega`] or the
//! individual operation's closure): the same IEEE operations in the same
//! order, so every candidate's Ω has the scalar bits, whether the compiler
//! packs the lanes into vector instructions or not. Each lane keeps its
//! own first largest Ω; the lanes' results merge into the first maximum of
//! the whole grid (the largest Ω, at the smallest index of those equal to
//! it), which is the scalar scan's: that keeps a point only when its Ω is
//! strictly larger than every one before it.
//!
//! No pruning: the ECU's scan skips runs of points a bound proves below
//! the maximum ([`super::first_max_pruned`]), exactly, so both scans give
//! the same index and Ω; here every point is evaluated, four per vector
//! operation, which costs less than the bound.

use super::{
    coupled_setup, decoupled_omega, At, Closure, CoupledGrid, CoupledSetup, OmegaAt, MG_ACTIVE,
    MG_ANY, MG_NONE,
};
use crate::power_vector::PowerVector;
use crate::split::SystemModel;

/// Candidates evaluated together.
pub(super) const LANES: usize = 4;

/// [`super::scan_grid_scalar`] in lanes: index and Ω of the grid's first
/// largest Ω, `None` when it is empty; the same variants (guarded or not,
/// the MGs' tests) chosen by the same tests.
pub(super) fn scan_grid(
    pv: &PowerVector,
    model: &SystemModel,
    inv_rho: f32,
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
            scan_coupled::<false>(&g, pv, n, any_mg, inner_zero)
        } else {
            scan_coupled::<true>(&g, pv, n, any_mg, inner_zero)
        })
    } else {
        let f = decoupled_omega(pv, model, inv_rho);
        Some(first_max(pv, n, Closure(f), Closure(f)))
    }
}

/// [`super::scan_coupled`] without the pruning: the MG variant of the end
/// points and of the inner ones chosen once per step.
#[inline(always)]
fn scan_coupled<const GUARDED: bool>(
    g: &CoupledGrid,
    pv: &PowerVector,
    n: usize,
    any_mg: bool,
    inner_zero: bool,
) -> (usize, f32) {
    if !any_mg {
        let f = At::<GUARDED, MG_NONE>(g);
        first_max(pv, n, f, f)
    } else if inner_zero {
        let f = At::<GUARDED, MG_ANY>(g);
        first_max(pv, n, f, f)
    } else {
        first_max(pv, n, At::<GUARDED, MG_ANY>(g), At::<GUARDED, MG_ACTIVE>(g))
    }
}

/// [`super::first_max`] with the inner points in lanes ([`scan_inner`]).
#[inline(always)]
fn first_max(pv: &PowerVector, n: usize, omega: impl OmegaAt, inner: impl OmegaAt) -> (usize, f32) {
    let last = n - 1;
    let lo = pv.mg_lo_w;
    let best = omega.at(pv.grid_mg_w(0));
    if pv.mg_hi_w == lo {
        // a grid of one point repeated: every Ω is the first (see
        // `super::first_max`)
        return (0, best);
    }
    let (mut best_j, mut best) = scan_inner(&inner, lo, pv.grid_step_w(), last, 0, best);
    if last > 0 {
        let w = omega.at(pv.mg_hi_w);
        if w > best {
            best = w;
            best_j = last;
        }
    }
    (best_j, best)
}

/// Inner points evaluated into one buffer before their first maximum is
/// taken (a longer grid goes through in pieces of this many).
const CHUNK: usize = 64;

/// [`super::scan_inner`] in lanes: the inner points `1..last` of the grid
/// from `lo` by `step` (`lo + step·j`, `j` exact as `f32`), the first
/// largest Ω of `inner` there against `best` at `best_j` (an earlier
/// index), as `(index, Ω)`.
///
/// The points' Ω go into a buffer by a plain loop (vectorised by the
/// compiler, each lane the scalar code of its point), then [`first_max_of`]
/// takes the buffer's first maximum in lanes.
#[inline(always)]
pub(super) fn scan_inner(
    inner: &impl OmegaAt,
    lo: f32,
    step: f32,
    last: usize,
    mut best_j: usize,
    mut best: f32,
) -> (usize, f32) {
    if last >= 1 << 24 {
        // `j as f32` no longer exact: the scalar scan's own sequence
        return super::scan_inner(inner, lo, step, last, best_j, best);
    }
    let mut buf = [0.0f32; CHUNK];
    let mut j = 1;
    while j < last {
        let len = if last - j < CHUNK { last - j } else { CHUNK };
        let j0 = j as i32;
        for (i, w) in buf.iter_mut().enumerate().take(len) {
            *w = inner.at(lo + step * (j0 + i as i32) as f32);
        }
        (best_j, best) = first_max_of(&buf, len, j, best_j, best);
        j += len;
    }
    (best_j, best)
}

/// The first largest of `w[..len]` (`len ≤ CHUNK`; entry `i` is point
/// `j0 + i`) against `best` at `best_j` (an earlier point), as `(point,
/// Ω)`: the scalar scan's answer (a point replaces the best only when its
/// Ω is strictly larger).
///
/// Lane `l` takes the entries `i ≡ l` (mod [`LANES`]) of the blocks that
/// fit and keeps its first largest (from −∞: a NaN never enters, as in the
/// scalar scan). The merge takes the largest lane value `M` at the
/// smallest entry among the lanes holding it: the first entry equal to
/// the largest of the blocks. The scalar scan's result is that entry when
/// `M > best` (it replaces the best there and nothing after it is
/// larger), else `(best_j, best)` (nothing was larger; a NaN `best`
/// stays). The entries after the last block follow in order.
#[inline(always)]
fn first_max_of(
    w: &[f32; CHUNK],
    len: usize,
    j0: usize,
    mut best_j: usize,
    mut best: f32,
) -> (usize, f32) {
    let mut lane_w = [f32::NEG_INFINITY; LANES];
    let mut lane_i = [0.0f32; LANES];
    let mut at = [0.0f32, 1.0, 2.0, 3.0]; // entry index, exact
    let blocks = len / LANES;
    for b in w.chunks_exact(LANES).take(blocks) {
        for l in 0..LANES {
            let better = b[l] > lane_w[l];
            lane_w[l] = if better { b[l] } else { lane_w[l] };
            lane_i[l] = if better { at[l] } else { lane_i[l] };
            at[l] += LANES as f32;
        }
    }
    let (mut m, mut m_i) = (lane_w[0], lane_i[0]);
    for l in 1..LANES {
        if lane_w[l] > m || (lane_w[l] == m && lane_i[l] < m_i) {
            m = lane_w[l];
            m_i = lane_i[l];
        }
    }
    if m > best {
        best = m;
        best_j = j0 + m_i as usize;
    }
    let mut i = blocks * LANES;
    while i < len && i < CHUNK {
        if w[i] > best {
            best = w[i];
            best_j = j0 + i;
        }
        i += 1;
    }
    (best_j, best)
}
