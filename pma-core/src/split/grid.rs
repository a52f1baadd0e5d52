//! The per-step set-up of the optimiser's grid, shared by the ECU's scan
//! ([`super::scan_grid_scalar`]) and the host's lanes: the coupled grid's
//! Ω evaluator with its guard and MG tests decided once per step, and the
//! Ω of a grid candidate when the engines are not coupled together.

use super::{max, omega_inv, CoupledGrid};
use crate::power_vector::{Candidate, PowerVector};
use crate::split::SystemModel;

/// The per-step set-up of the coupled grid's scan, for the ECU's scan and
/// the lanes alike.
pub(super) struct CoupledSetup<'a> {
    /// The grid's Ω.
    pub(super) g: CoupledGrid<'a>,
    /// The fuel power's clamp and Ω's guard are identities on this grid.
    pub(super) unguarded: bool,
    /// An MG takes part.
    pub(super) any_mg: bool,
    /// An inner point is at 0 W (the MGs' zero-torque test kept there).
    pub(super) inner_zero: bool,
}

/// [`CoupledSetup`] of the grid of `pv` with every engine coupled.
#[inline(always)]
pub(super) fn coupled_setup<'a>(
    pv: &PowerVector,
    model: &'a SystemModel,
    inv_rho: f32,
) -> CoupledSetup<'a> {
    let n = pv.grid_points;
    let g = CoupledGrid {
        p_d_w: pv.p_d_w,
        slope: model.engine.slope,
        offset_all_w: model.engines as f32 * model.engine.offset_w,
        aux_w: model.aux_w,
        inv_rho,
        model,
    };
    // The fuel power falls with P_MG (slope ≥ 0; every float operation on
    // the way is monotone), so its value at the largest P_MG of the grid
    // bounds every candidate's from below, and Ω's denominator is at least
    // the fuel power. When that bound is above 1 mW the clamp and the guard
    // are identities and are left out of the loop: the same numbers, fewer
    // instructions. The largest P_MG is one of the first point, the first
    // and last inner points and the last point (the inner points are
    // monotone in j).
    let step = pv.grid_step_w();
    let inner_last = if n >= 3 { n - 2 } else { 0 };
    let p_max = max(
        max(pv.grid_mg_w(0), pv.mg_lo_w + step),
        max(pv.mg_lo_w + step * inner_last as f32, pv.grid_mg_w(n - 1)),
    );
    // Likewise the MGs' presence (known per step) and their zero-torque
    // test (electric power 0 at P_MG = 0) are left out of the inner points
    // when none of them is 0 W (the usual case; an end point often is, and
    // keeps the test).
    let unguarded = g.slope >= 0.0 && g.fuel_w(g.p_d_w - p_max) > 1e-3;
    CoupledSetup {
        g,
        unguarded,
        any_mg: model.mg.any(),
        inner_zero: pv.inner_grid_has_zero(),
    }
}

/// Ω of the grid candidate with MG power `p_mg` when the engines are not
/// coupled together (individual operation, or no engine): the candidate
/// evaluated by [`SystemModel::evaluate`].
#[inline(always)]
pub(super) fn decoupled_omega<'a>(
    pv: &PowerVector,
    model: &'a SystemModel,
    inv_rho: f32,
) -> impl Fn(f32) -> f32 + Copy + 'a {
    let (p_d_w, pto_w) = (pv.p_d_w, pv.pto_w);
    move |p_mg| {
        let c = Candidate {
            p_ice_w: p_d_w - p_mg,
            p_mg_w: p_mg,
            pto_w,
            clutch_closed: true,
            engine_on: true,
        };
        omega_inv(&c, &model.evaluate(&c), model.aux_w, inv_rho)
    }
}
