//! Stages 1 and 2a: the sanitised inputs cross-checked (battery signals
//! against each other and against the commands, gears against the
//! requests, [`crate::faults`]) and each battery's health decided.

use super::State;
use crate::efficiency::BatteryAtSoc;
use crate::faults::Clean;
use crate::params::ValidParams;
use crate::signals::{FaultFlags, Inputs, MAX_UNITS};

/// Each battery's model at its measured SOC and its health, written by
/// [`check`] into the step's own arrays.
pub(super) struct Health {
    /// Open-circuit voltage and resistance at each battery's SOC.
    pub(super) models: [BatteryAtSoc; MAX_UNITS],
    /// Battery healthy: connected, no fault, plausible SOC and current.
    pub(super) bat_ok: [bool; MAX_UNITS],
    /// Battery on the DC link (connected, no fault), plausible or not.
    pub(super) bat_on_link: [bool; MAX_UNITS],
}

/// Each of the `nb` batteries' circuit at its (sanitised) SOC; the slots
/// past them hold the default circuit and are never read. Built element by
/// element: the step pays no zeroing of the whole array first (on the ECU
/// a call of `memclr`).
#[inline(always)]
pub(super) fn battery_models(p: &ValidParams, x: &Inputs, nb: usize) -> [BatteryAtSoc; MAX_UNITS] {
    let n_ser = p.battery_cells_series as f32;
    core::array::from_fn(|j| {
        if j < nb {
            BatteryAtSoc::new(
                &p.maps,
                x.batteries[j].soc,
                n_ser,
                p.battery_resistance_scale,
                1.0,
            )
        } else {
            BatteryAtSoc::default()
        }
    })
}

/// Plausibility checks of the sanitised inputs `x` (`clean` carries their
/// signal flags) and battery health; `h.models` holds
/// [`battery_models`]. Returns whether some battery is not healthy (a cause
/// for Safe mode).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn check(
    p: &ValidParams,
    s: &mut State,
    x: &Inputs,
    clean: &Clean,
    n: usize,
    nb: usize,
    h: &mut Health,
    flags: &mut FaultFlags,
) -> bool {
    s.plaus.check_batteries(x, &h.models, nb, p);
    s.plaus.check_gears(x, &s.last_gear_request, n, p);

    let mut safe_cause = false;
    let mut j = 0;
    while j < nb && j < MAX_UNITS {
        let b = &x.batteries[j];
        let hw = b.connected && !b.fault;
        h.bat_on_link[j] = hw;
        if !hw {
            flags.insert(FaultFlags::BATTERY_FAULT);
        }
        let soc_bad = s.plaus.soc_suspect(j);
        let current_bad = s.plaus.current_suspect(j);
        if soc_bad {
            flags.insert(FaultFlags::SOC_IMPLAUSIBLE);
        }
        if current_bad {
            flags.insert(FaultFlags::CURRENT_SENSOR_FAULT);
        }
        h.bat_ok[j] = hw && !soc_bad && !current_bad && !clean.battery_signal_bad[j];
        safe_cause |= !h.bat_ok[j];
        j += 1;
    }
    let mut i = 0;
    while i < n {
        if s.plaus.gear_implausible[i] {
            flags.insert(FaultFlags::GEAR_SIGNAL_FAULT);
        }
        i += 1;
    }
    safe_cause
}
