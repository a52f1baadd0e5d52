//! SOC control (eqs. 32–34): recuperation prediction, F_Rec adaptation and
//! the charge-trigger state machine.

/// Bound of the adaptation step dF_Rec (eq. 34).
pub const DF_REC_MAX: f32 = 0.15;
/// Lowest F_Rec the adaptation may reach (our sanity bound).
pub const F_REC_MIN: f32 = 0.1;
/// Highest F_Rec the adaptation may reach (our sanity bound).
pub const F_REC_MAX: f32 = 3.0;
