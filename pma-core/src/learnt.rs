//! The learnt state of the controller: what it must not relearn after an ECU
//! reset, and the retained image that carries it across one.
//!
//! [`LearntState`] holds the energy accounts of the charge factor ϱ
//! (E*_BAT, E*_ChrgFuel, ϱ itself, eqs. 28–31), the recuperation correction
//! factor F_Rec (eq. 34) and the state of the charge trigger. Everything else
//! (filters, drive event, gear hysteresis) restarts from its initial value
//! and settles within a few periods. `Pma::learnt_state` exports it,
//! `Pma::restore` validates and imports it; neither is on the step path.
//!
//! `pma_core::wire::retained` (feature `serde`) puts it in a fixed-size
//! image with a magic word, a version and the link's CRC-32: the firmware
//! keeps that image in RAM that the start-up code does not initialise, and a
//! corrupted image is refused.

use crate::params::{ValidParams, F_REC_MAX, F_REC_MIN};

/// What the controller has learnt and restores after a reset.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LearntState {
    /// E*_BAT, J: energy stored inside the SOC window.
    pub stored_j: f32,
    /// E*_ChrgFuel, J: fuel energy attributed to it.
    pub fuel_j: f32,
    /// ϱ, bounded to [η_chrg^min, 1].
    pub rho: f32,
    /// The accounts have been started from the first measured SOC.
    pub rho_started: bool,
    /// F_Rec, in [`F_REC_MIN`]`..=`[`F_REC_MAX`].
    pub f_rec: f32,
    /// The charge trigger holds Charge Mode.
    pub charging: bool,
}

/// Why a learnt state or a retained image was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LearntError {
    /// No image: the magic word is missing (cold boot).
    Absent,
    /// An image of another layout version.
    Version,
    /// The CRC does not match the image.
    Crc,
    /// A value is not finite or outside its range for these parameters.
    OutOfRange,
}

impl core::fmt::Display for LearntError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            LearntError::Absent => "no retained image",
            LearntError::Version => "retained image of another version",
            LearntError::Crc => "retained image CRC mismatch",
            LearntError::OutOfRange => "learnt value out of range",
        })
    }
}

impl core::error::Error for LearntError {}

impl LearntState {
    /// Checks every value against `p`: finite, accounts not negative and
    /// not above the whole battery energy, ϱ in [η_chrg^min, 1], F_Rec in
    /// its band, and an unstarted account empty.
    ///
    /// # Errors
    /// [`LearntError::OutOfRange`].
    pub fn validate(&self, p: &ValidParams) -> Result<(), LearntError> {
        let e_max = p.battery_energy_100_j * p.batteries as f32;
        let ok = self.stored_j.is_finite()
            && self.fuel_j.is_finite()
            && self.stored_j >= 0.0
            && self.fuel_j >= 0.0
            && self.stored_j <= e_max
            && self.rho >= p.charge_factor_min
            && self.rho <= 1.0
            && self.f_rec >= F_REC_MIN
            && self.f_rec <= F_REC_MAX
            && (self.rho_started || (self.stored_j == 0.0 && self.fuel_j == 0.0));
        if ok {
            Ok(())
        } else {
            Err(LearntError::OutOfRange)
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::params::Params;

    /// A valid learnt state with every field away from its initial value.
    pub(crate) fn sample() -> LearntState {
        LearntState {
            stored_j: 12.5e6,
            fuel_j: 30.0e6,
            rho: 0.41,
            rho_started: true,
            f_rec: 1.15,
            charging: true,
        }
    }

    #[test]
    fn validation_refuses_out_of_range_values() {
        let p = Params::vt642().validate().unwrap();
        assert_eq!(sample().validate(&p), Ok(()));
        let bad = [
            LearntState {
                stored_j: f32::NAN,
                ..sample()
            },
            LearntState {
                fuel_j: -1.0,
                ..sample()
            },
            LearntState {
                stored_j: p.battery_energy_100_j * p.batteries as f32 * 1.01,
                ..sample()
            },
            LearntState {
                rho: 1.01,
                ..sample()
            },
            LearntState {
                rho: p.charge_factor_min * 0.99,
                ..sample()
            },
            LearntState {
                f_rec: F_REC_MAX + 0.01,
                ..sample()
            },
            LearntState {
                f_rec: F_REC_MIN - 0.01,
                ..sample()
            },
            LearntState {
                rho_started: false,
                ..sample()
            },
        ];
        for b in bad {
            assert_eq!(b.validate(&p), Err(LearntError::OutOfRange), "{b:?}");
        }
    }

    #[test]
    fn pma_exports_and_restores_only_valid_states() {
        let p = Params::vt642().validate().unwrap();
        let mut pma: crate::Pma = crate::Pma::new(p);
        let fresh = pma.learnt_state();
        assert_eq!(fresh.f_rec, p.f_rec_initial);
        assert!(!fresh.rho_started && !fresh.charging);
        assert_eq!(pma.restore(&sample()), Ok(()));
        assert_eq!(pma.learnt_state(), sample());
        assert_eq!(pma.f_rec(), 1.15);
        let bad = LearntState { rho: 2.0, ..fresh };
        assert_eq!(pma.restore(&bad), Err(LearntError::OutOfRange));
        assert_eq!(
            pma.learnt_state(),
            sample(),
            "a refused state changes nothing"
        );
    }
}
