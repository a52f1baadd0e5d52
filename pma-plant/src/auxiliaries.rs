//! Auxiliary loads: mechanical power take-offs (PTO) on the engine shaft
//! (Fig. 4b) and the electric auxiliaries (30 kW for the vehicle, §5).
//!
//! * PTO (hydraulic fan, compressors): power over engine speed at constant
//!   load, as in the publication's model (Fig. 4b); its torque
//!   `M_PTO = P_PTO(ω)/ω` loads the engine shaft (eq. 4) and exists only while
//!   the engine turns.
//! * Electric auxiliaries load the DC link of a battery (hybrid) or, in the
//!   diesel reference, an engine-driven auxiliary generator whose shaft power
//!   `Pe_AUX / η_gen` the engine carries like a PTO. η_gen = 0.92 (a
//!   documented assumption for a belt/gear-driven brushless generator with its
//!   rectifier). That shaft power is reported inside `pto_power_w` so that
//!   `P_D = P_Trac + P_PTO` holds for every topology.

use crate::table::{LookupMemo, Table1};
use serde::{Deserialize, Serialize};

/// Mechanical auxiliaries (PTO) of one engine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PtoConfig {
    /// PTO power over engine speed: x rad/s, y W.
    pub power: Table1,
}

impl PtoConfig {
    /// Generic hydraulic fan and compressor load, rising with speed (Fig. 4b
    /// shape): 3 kW at 600 rpm to 16 kW at 1800 rpm.
    pub fn generic() -> Self {
        let rpm = [600.0, 1000.0, 1400.0, 1800.0, 2000.0];
        let kw = [3.0, 6.0, 10.5, 16.0, 18.5];
        Self {
            power: Table1::new(&rpm.map(|n| n * crate::engine::RPM), &kw.map(|p| p * 1e3)),
        }
    }

    /// PTO power at an engine speed, W (0 when the shaft stands).
    #[inline]
    pub fn power_w(&self, speed_radps: f64) -> f64 {
        if speed_radps <= 0.0 {
            0.0
        } else {
            self.power.eval(speed_radps)
        }
    }

    /// [`PtoConfig::power_w`] through `memo` ([`Table1::eval_memo`]; the
    /// same value).
    #[inline]
    pub fn power_near_w(&self, speed_radps: f64, memo: &mut LookupMemo) -> f64 {
        if speed_radps <= 0.0 {
            0.0
        } else {
            self.power.eval_memo(speed_radps, memo)
        }
    }
}

/// Electric auxiliaries of the vehicle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuxiliaryConfig {
    /// Electric auxiliary power of the whole vehicle, W (§5: 30 kW). Shared
    /// equally over the batteries (hybrid) or the engine-driven generators
    /// (diesel).
    pub electric_power_w: f64,
    /// Efficiency of an engine-driven auxiliary generator (diesel reference),
    /// shaft to DC, (0, 1].
    pub generator_efficiency: f64,
}

impl AuxiliaryConfig {
    /// 30 kW, η_gen = 0.92.
    pub fn vt642() -> Self {
        Self {
            electric_power_w: 30e3,
            generator_efficiency: 0.92,
        }
    }
}
