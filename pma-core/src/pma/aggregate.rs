//! Stage 3 of [`super::Pma::step`]: the units' limits aggregated for the
//! topology (totals, or `count × smallest` for equal shares), the per-unit
//! shares the distribution works with, and the SOC statistics of the healthy
//! batteries.

use super::{fmax, fmin, State};
use crate::distribution::UnitShare;
use crate::efficiency::BatteryAtSoc;
use crate::params::{Topology, ValidParams};
use crate::power_vector::Limits;
use crate::signals::{FaultFlags, Inputs, MAX_UNITS};

/// What the controller may ask of the units together this step.
pub(super) struct Aggregate {
    pub(super) lim: Limits,
    pub(super) shares: [UnitShare; MAX_UNITS],
    pub(super) engines: usize,
    pub(super) engines_running: usize,
    pub(super) mgs: usize,
    pub(super) mg_speed_radps: f32,
    pub(super) soc_mean: f32,
    pub(super) soc_lowest: f32,
    pub(super) soc_highest: f32,
    pub(super) battery_parallel: f32,
    pub(super) ice_single_min_w: f32,
    pub(super) derated: bool,
}

// (inlined: built in place, not copied out; called once per step)
#[inline(always)]
pub(super) fn aggregate(
    p: &ValidParams,
    s: &mut State,
    x: &Inputs,
    bat_ok: &[bool; MAX_UNITS],
    mg_bat: &[bool; MAX_UNITS],
    models: &[BatteryAtSoc; MAX_UNITS],
    flags: &mut FaultFlags,
) -> Aggregate {
    // bounded by MAX_UNITS for the optimiser too (validated, but provably so here)
    let n = if p.units < MAX_UNITS {
        p.units
    } else {
        MAX_UNITS
    };
    let shared = p.topology.shared_battery();
    let individual = p.topology == Topology::Individual;
    let mut shares = [UnitShare::default(); MAX_UNITS];
    let mut g = 0usize;
    let mut running = 0usize;
    let mut m = 0usize;
    let mut plan_min = f32::INFINITY;
    let mut plan_sum = 0.0f32;
    let mut pto = 0.0f32;
    let mut motor_min = f32::INFINITY;
    let mut gen_min = f32::INFINITY;
    let mut speed_sum = 0.0f32;
    let mut speed_all = 0.0f32;
    let mut gb_max = 0.0f32;
    let mut gb_min = 0.0f32;
    let mut derated = false;
    let mut i = 0;
    while i < n {
        let u = &x.units[i];
        let present = !(p.topology == Topology::OneEngineRemoved && i + 1 == n);
        if present && u.engine_fault {
            flags.insert(FaultFlags::ENGINE_FAULT);
        }
        let eng = present && !u.engine_fault;
        if eng {
            let run = u.engine_running && u.engine_max_power_w > 0.0;
            if s.engine_plan_max_w[i] <= 0.0 {
                s.engine_plan_max_w[i] = p.engine_rated_power_w;
            }
            if run {
                running += 1;
                // Plan with the full-load power the engine reports while it
                // is coupled (at the drive's speed); declutched at idle it
                // reports less than it will have once coupled.
                if u.clutch_closed {
                    s.engine_plan_max_w[i] = u.engine_max_power_w;
                }
            }
            let plan = s.engine_plan_max_w[i];
            plan_min = fmin(plan_min, plan);
            plan_sum += plan;
            pto += u.pto_power_w;
            g += 1;
            shares[i].engine = true;
            shares[i].engine_max_w = plan;
            shares[i].pto_w = u.pto_power_w;
        }
        if u.mg_fault {
            flags.insert(FaultFlags::MG_FAULT);
        }
        if u.mg_derated {
            flags.insert(FaultFlags::MG_DERATED);
        }
        let bi = if shared { 0 } else { i };
        // `mg_bat`: the batteries an MG may load (in Safe mode every battery
        // still on the DC link, whose MGs then hold its power at zero)
        let elec = !u.mg_fault && mg_bat.get(bi).copied().unwrap_or(false);
        if elec {
            m += 1;
            motor_min = fmin(motor_min, u.mg_max_motor_power_w);
            gen_min = fmin(gen_min, u.mg_max_generator_power_w);
            speed_sum += u.mg_speed_radps;
            derated |= u.mg_derated;
            shares[i].mg = true;
        }
        speed_all += u.mg_speed_radps;
        shares[i].gearbox_max_w = u.gearbox_max_power_w;
        shares[i].gearbox_min_w = u.gearbox_min_power_w;
        shares[i].mg_motor_max_w = u.mg_max_motor_power_w;
        shares[i].mg_generator_max_w = u.mg_max_generator_power_w;
        i += 1;
    }
    let mgs_f = m as f32;
    let mg_speed = if m > 0 {
        speed_sum / mgs_f
    } else if n > 0 {
        speed_all / n as f32
    } else {
        0.0
    };
    // Batteries: terminal power limits at the current limits (eq. 12).
    let mut aux = 0.0f32;
    let mut aux_hi = 0.0f32;
    let mut aux_lo = f32::INFINITY;
    let mut pe_max = 0.0f32;
    let mut pe_min = 0.0f32;
    if m > 0 {
        let mut dis_min = f32::INFINITY;
        let mut chg_min = f32::INFINITY;
        let mut dis_sum = 0.0f32;
        let mut chg_sum = 0.0f32;
        let mut j = 0;
        while j < MAX_UNITS {
            let used = if shared {
                j == 0
            } else {
                j < n && shares[j].mg
            };
            if used {
                let b = &x.batteries[j];
                // (a used battery is a healthy one: its model is built)
                let model = &models[j];
                let dis = fmax(
                    model.terminal_power_at_current_w(b.max_discharge_current_a),
                    0.0,
                );
                let chg = fmax(
                    -model.terminal_power_at_current_w(-b.max_charge_current_a),
                    0.0,
                );
                if !shared {
                    // a battery per unit: unit j's MG alone loads battery j
                    shares[j].battery_bounded = true;
                    shares[j].pe_max_w = dis - b.aux_power_w;
                    shares[j].pe_min_w = -(chg + b.aux_power_w);
                }
                dis_min = fmin(dis_min, dis - b.aux_power_w);
                chg_min = fmin(chg_min, chg + b.aux_power_w);
                dis_sum += dis - b.aux_power_w;
                chg_sum += chg + b.aux_power_w;
                aux += b.aux_power_w;
                aux_hi = fmax(aux_hi, b.aux_power_w);
                aux_lo = fmin(aux_lo, b.aux_power_w);
            }
            j += 1;
        }
        if shared || individual {
            pe_max = dis_sum;
            pe_min = -chg_sum;
        } else {
            pe_max = mgs_f * dis_min;
            pe_min = -mgs_f * chg_min;
        }
    }
    // The SOC window is judged on every healthy battery of the topology
    // (conservative when an MG is out: a full battery forbids charging even
    // if its own MG cannot charge it).
    let mut soc_sum = 0.0f32;
    let mut soc_n = 0usize;
    let mut soc_lo = f32::INFINITY;
    let mut soc_hi = f32::NEG_INFINITY;
    {
        let mut j = 0;
        while j < p.batteries && j < MAX_UNITS {
            if bat_ok[j] {
                let b = &x.batteries[j];
                soc_sum += b.soc;
                soc_n += 1;
                soc_lo = fmin(soc_lo, b.soc);
                soc_hi = fmax(soc_hi, b.soc);
            }
            j += 1;
        }
    }
    let (soc_mean, soc_lo, soc_hi) = if soc_n > 0 {
        (soc_sum / soc_n as f32, soc_lo, soc_hi)
    } else {
        (p.soc_target, p.soc_target, p.soc_target)
    };
    if m > 0 && pe_min > pe_max {
        // Equal MG shares cannot keep every battery inside its current limits
        // with its auxiliaries (e.g. one battery may neither charge nor
        // discharge while the other must be charged): no MG command is
        // consistent. MG torque 0 (no current is pushed into a battery
        // against its limit), flagged.
        flags.insert(FaultFlags::DEMAND_INFEASIBLE);
        m = 0;
        aux = 0.0;
        pe_max = 0.0;
        pe_min = 0.0;
        let mut k = 0;
        while k < MAX_UNITS {
            shares[k].mg = false;
            k += 1;
        }
    }
    // What each unit's gearbox can be asked to carry: its own limit, and no
    // more than the machines of the unit that take part can put through it
    // (a unit without engine carries only its MG's power, a unit without MG
    // only its engine's traction). Summing the bare gearbox limits let the
    // other machines' shares overload one gearbox (one engine removed).
    {
        let mut k = 0;
        while k < n {
            let sh = &shares[k];
            let (cap_max, cap_min) = match (sh.engine, sh.mg) {
                // braking goes through the MG alone (an engine cannot brake)
                (true, true) => (
                    sh.gearbox_max_w,
                    fmax(sh.gearbox_min_w, -sh.mg_generator_max_w),
                ),
                (false, true) => (
                    fmin(sh.gearbox_max_w, sh.mg_motor_max_w),
                    fmax(sh.gearbox_min_w, -sh.mg_generator_max_w),
                ),
                (true, false) => (
                    fmin(sh.gearbox_max_w, fmax(sh.engine_max_w - sh.pto_w, 0.0)),
                    0.0,
                ),
                (false, false) => (0.0, 0.0),
            };
            gb_max += cap_max;
            gb_min += cap_min;
            k += 1;
        }
    }
    let mgs_f = m as f32;
    let ice_max = if g == 0 {
        0.0
    } else if individual {
        plan_sum
    } else {
        g as f32 * plan_min
    };
    let lim = Limits {
        ice_max_w: ice_max,
        pto_w: pto,
        aux_w: aux,
        mg_motor_max_w: if m > 0 { mgs_f * motor_min } else { 0.0 },
        mg_generator_max_w: if m > 0 { mgs_f * gen_min } else { 0.0 },
        mg_electric_max_w: pe_max,
        mg_electric_min_w: if pe_min < pe_max { pe_min } else { pe_max },
        gearbox_max_w: gb_max,
        gearbox_min_w: gb_min,
        aux_excess_w: if m > 0 && !shared && !individual {
            fmax(mgs_f * aux_hi - aux, 0.0)
        } else {
            0.0
        },
        aux_deficit_w: if m > 0 && !shared && !individual {
            fmax(aux - mgs_f * aux_lo, 0.0)
        } else {
            0.0
        },
    };
    Aggregate {
        lim,
        shares,
        engines: g,
        engines_running: running,
        mgs: m,
        mg_speed_radps: mg_speed,
        soc_mean,
        soc_lowest: soc_lo,
        soc_highest: soc_hi,
        battery_parallel: if shared { 1.0 } else { fmax(mgs_f, 1.0) },
        ice_single_min_w: if g > 0 { plan_min } else { 0.0 },
        derated,
    }
}
