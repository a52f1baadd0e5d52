//! The end of [`super::Pma::step`]: what the commands will draw from each
//! battery (the next period's current plausibility check), the charge
//! factor ϱ ([`crate::charge_factor`], eqs. 28–31) from the measured
//! currents, and the outputs with their diagnostics.

use super::commands::Commands;
use super::inputs::Health;
use super::{finite_or_zero, fmax, fmin, Decision, Situation, State};
use crate::charge_factor::ChargeFactor;
use crate::power_vector::Candidate;
use crate::signals::{Diagnostics, DriveEvent, FaultFlags, Inputs, Outputs, MAX_UNITS};
use crate::soc_control::SocControlOut;

/// Updates the predictions and ϱ, and assembles the outputs.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn settle(
    sit: &Situation,
    s: &mut State,
    x: &Inputs,
    h: &Health,
    d: &Decision,
    cmd: &Commands,
    soc_out: &SocControlOut,
    nb: usize,
    safe: bool,
    mut flags: FaultFlags,
) -> Outputs {
    let (p, a, model, event) = (sit.p, sit.a, sit.model, sit.event);
    let models = &h.models;
    let (bat_ok, bat_on_link) = (&h.bat_ok, &h.bat_on_link);
    let (ts, n_ser) = (p.ts_s, p.battery_cells_series as f32);
    let (cand, mode) = (d.cand, d.mode);
    let (omega_max, evaluated, psi_range) = (d.omega_max, d.evaluated, d.psi_range);
    let (units, sum_ice, sum_mg) = (&cmd.units, cmd.sum_ice, cmd.sum_mg);
    let (pto_carried, p_d) = (cmd.pto_carried, cmd.p_d);
    let (traction, friction) = (cmd.traction, cmd.friction);
    let eval = model.evaluate(&Candidate {
        p_ice_w: sum_ice,
        p_mg_w: sum_mg,
        pto_w: pto_carried,
        clutch_closed: cand.clutch_closed,
        engine_on: cand.engine_on && sum_ice > 0.0,
    });

    // What each battery's terminal power will be for these commands (the
    // power balance of the current plausibility check, next period): its
    // auxiliaries plus its MGs' share of the model's MG electric power.
    let k_e = if sum_mg != 0.0 {
        eval.mg_electric_w / sum_mg
    } else {
        0.0
    };
    let shared = p.topology.shared_battery();
    let mut j = 0;
    while j < nb && j < MAX_UNITS {
        let m_j = if shared { sum_mg } else { units[j].mg_power_w };
        s.plaus
            .predict_battery_power(j, x.batteries[j].aux_power_w + k_e * m_j, bat_on_link[j]);
        j += 1;
    }

    // ϱ (eqs. 28–31) from the measured battery currents.
    let mut internal_charge = 0.0f32;
    let mut terminal_charge = 0.0f32;
    j = 0;
    while j < nb && j < MAX_UNITS {
        if bat_ok[j] {
            let b = &x.batteries[j];
            internal_charge += models[j].ocv_v * -b.current_a;
            terminal_charge += b.voltage_v * -b.current_a;
        }
        j += 1;
    }
    if !s.rho_started {
        let e = p.battery_capacity_as * n_ser * p.batteries as f32;
        let lo = p.maps.cell_ocv_integral_v(p.soc_min);
        let at = p.maps.cell_ocv_integral_v(fmin(a.soc_mean, p.soc_max));
        s.rho = ChargeFactor::new(
            e * fmax(at - lo, 0.0),
            p.charge_factor_initial,
            p.charge_factor_min,
        );
        s.rho_started = true;
    }
    let fuel_for_charge =
        crate::charge_factor::charge_fuel_power_w(terminal_charge, s.charge_path_efficiency, 1.0);
    let in_window = a.soc_mean >= p.soc_min && a.soc_mean <= p.soc_max;
    s.rho
        .update(internal_charge, fuel_for_charge, in_window, ts);
    // path efficiency of this step's engine charging, for the next update (eq. 31)
    s.charge_path_efficiency = if cand.clutch_closed
        && cand.engine_on
        && eval.battery_terminal_w < 0.0
        && sum_mg < 0.0
        && eval.fuel_power_w > 0.0
    {
        let eta_ice = sum_ice / eval.fuel_power_w;
        let eta_mg = fmin(fmax(eval.mg_electric_w / sum_mg, 0.0), 1.0);
        eta_ice * eta_mg
    } else {
        0.0
    };

    s.prev_traction_split =
        !safe && matches!(event, DriveEvent::Acceleration | DriveEvent::Cruising);
    s.prev_clutch_closed = cand.clutch_closed;
    if safe {
        flags.insert(FaultFlags::SAFE_MODE);
    }
    let (psi_min, psi_max) = match psi_range {
        Some(r) => r,
        None => {
            let c = Candidate {
                p_ice_w: sum_ice,
                p_mg_w: sum_mg,
                ..cand
            };
            (c.psi(), c.psi())
        }
    };
    let chosen = Candidate {
        p_ice_w: sum_ice,
        p_mg_w: sum_mg,
        ..cand
    };
    Outputs {
        units: *units,
        friction_brake_power_w: finite_or_zero(friction),
        propelling_demand_w: finite_or_zero(p_d),
        mode,
        drive_event: event,
        faults: flags,
        diagnostics: Diagnostics {
            psi: finite_or_zero(chosen.psi()),
            psi_min: finite_or_zero(psi_min),
            psi_max: finite_or_zero(psi_max),
            omega_max: finite_or_zero(omega_max),
            charge_factor: finite_or_zero(s.rho.rho),
            soc_rec_calc: finite_or_zero(soc_out.soc_rec_calc),
            f_rec: finite_or_zero(soc_out.f_rec),
            charge_trigger: soc_out.trigger,
            candidates: evaluated,
            traction_power_w: finite_or_zero(traction),
            battery_power_w: finite_or_zero(eval.battery_terminal_w),
            fuel_power_w: finite_or_zero(eval.fuel_power_w),
        },
    }
}
