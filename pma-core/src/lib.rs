//! # pma-core
//!
//! The causal, optimisation-based power management algorithm (PMA) of Schalk &
//! Aschemann (Energies 2017, "A Causal and Real-Time Capable Power Management
//! Algorithm for Off-Highway Hybrid Propulsion Systems") as a `#![no_std]`,
//! allocation-free, panic-free, fixed-step controller.
//!
//! Sign conventions and units of every signal: [`signals`].
//!
//! # Blocks (Fig. 8), one module each
//! | block | module | equations |
//! | --- | --- | --- |
//! | drive event with hysteresis | [`drive_event`] | Table 3, eq. 1 |
//! | operation modes and feasibility | [`modes`] | Table 3, §4.2 |
//! | power vector definition | [`power_vector`] | 20–22 |
//! | power split optimisation | [`split`] | 23–27 |
//! | conversion efficiencies | [`efficiency`] | 12–15, 24, 25 |
//! | charge factor ϱ | [`charge_factor`] | 28–31 |
//! | SOC control | [`soc_control`] | 32–34 |
//! | gear selection | [`gear`] | §3.1.3 |
//! | distribution over the units | [`distribution`] | §4.3 |
//! | corrected fuel, λ | [`corrected_fuel`] | 17–19 |
//! | route preview and SOC plan (`pma-route`, beyond the publication) | [`route`] | — |
//! | faults and bad input | [`faults`] | — |
//! | component maps, interpolation | [`maps`], [`interp`] | 13, 14, 24 |
//! | parameters | [`params`] | Tables 1, 2 |
//! | field tables (names, units, by index) | [`fields`] | — |
//! | the controller | [`Pma`] | — |
//!
//! # Ambiguities of the publication and how they are resolved
//! * **Signs of eqs. 15, 16, 25.** Battery current and power are positive
//!   when *discharging* throughout. Eq. 15 (`I = (Pe_MG + Pe_AUX)/U_OC`) then
//!   holds as written (motoring draws current); eq. 16 becomes
//!   `SOC = SOC_0 − ∫ I/C dt` (the publication's `+` assumes charge-positive
//!   current); eq. 25 (`P_BAT = −P_MG/(η_BAT·η_MG)`, charge-positive) is
//!   replaced by `P_t = Pe_MG + Pe_AUX` with `Pe_MG = P_MG + P_loss`
//!   (= `P_MG/η_MG` motoring, `P_MG·η_MG` generating) and the internal power
//!   `P_int = U_OC·I = P_t + R_i·I²`, so that η_MG and η_BAT sit on the
//!   physically correct side in each direction and the auxiliaries load the
//!   battery. Eq. 26 then reads `Pe_BAT− = max(P_int, 0)` (drawn),
//!   `Pe_BAT+ = max(−P_int, 0)` (stored). Tested in [`efficiency`] and [`split`].
//! * **P_D includes P_PTO.** `P_D = P_ICE + P_MG` always, `P_ICE` being the
//!   engines' gross brake power *with* the PTO. Clutch open (pure electric,
//!   recuperation, halt with start/stop off) the engines idle on their
//!   governor carrying only their PTO, `P_ICE = P_PTO` (Table 3's "0" means
//!   "constant"), and `P_MG` is the traction at the gearbox input. Engine off
//!   (start/stop): `P_ICE = P_PTO = 0`, `P_D = P_Trac`. The gearbox limit of
//!   eq. 22 (`P_D + P_PTO` with the publication's `P_PTO < 0`) is the limit
//!   on `P_Trac`. In eq. 23 every requested power is counted once:
//!   numerator `P_D + Pe_AUX + Pe_BAT+`. See [`power_vector`], [`split`].
//! * **ψ_min, ψ_max from the modes.** On the clutch-closed splits ψ falls as
//!   P_MG rises; the modes cut the P_MG interval at the pure-ICE point
//!   (battery power zero): no discharge (SOC ≤ SOC_min) → ψ_min ≥ ψ(Pure
//!   ICE); no Charge mode (SOC ≥ SOC_max, or acceleration) → ψ_max ≤
//!   ψ(Pure ICE); forced charging (SOC-control trigger) → battery charging
//!   at least `charge_mode_min_power_w`. Pure electric (clutch open) adds
//!   ψ = P_PTO/P_D, or 0 with the engines off, when the MGs and the battery
//!   can deliver it. See [`power_vector`].
//! * **ϱ while discharging** is held by drawing the stored energy at its
//!   average fuel cost ([`charge_factor`]); **dF_Rec** of eq. 33 uses the
//!   prediction without the correction factor ([`soc_control`]).
//! * **The halt charging point of eq. (19)** ("optimized offline for
//!   maximum charging efficiency") is `halt_charge_power_w` into the
//!   batteries with the engines at idle: the host calibration maximises the
//!   path efficiency η_ICE·η_MG·η_BAT from the vehicle's maps over the power
//!   the engines deliver at idle with the governor's reserve of
//!   [`power_vector::HALT_GOVERNOR_RESERVE`] (10 %). The signal contract has
//!   no engine-speed request, so the speed is the idle governor's; λ takes
//!   the η_chrg^op of the start/stop variant (`Params::halt_charge_efficiency`).
//! * **Per-unit gearbox limits** (§4.3 distribution): the summed limit is the
//!   sum of per-unit capacities, and the shares are rebalanced when the units
//!   carry different machines ([`distribution`]).
#![no_std]
#![forbid(unsafe_code)]

pub mod charge_factor;
pub mod corrected_fuel;
pub mod distribution;
pub mod drive_event;
pub mod efficiency;
pub mod faults;
pub mod fields;
pub mod gear;
pub mod individual;
pub mod interp;
pub mod learnt;
pub mod maps;
mod minmax;
pub mod modes;
pub mod params;
mod pma;
pub mod power_vector;
pub mod route;
pub mod signals;
pub mod soc_control;
pub mod split;

pub use pma::Pma;
#[cfg(feature = "serde")]
pub mod wire;
