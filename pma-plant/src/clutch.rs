//! Clutch between engine and MG (Fig. 2).
//!
//! Closed: engine and MG turn together at the gearbox input speed. Open: the
//! engine runs on its idle governor carrying its PTO (and, in the diesel
//! reference, the auxiliary generator) and the MG drives the gearbox alone.
//! Engagement is modelled as an instant synchronisation: the kinetic energy
//! that the slipping clutch would exchange is booked in the energy ledger's
//! `shaft_events_j`. Interlocks (physics, not control): the clutch stays open
//! while the engine is off or starting, and opens (anti-stall) when the locked
//! driveline would pull the engine below 90 % of its idle speed; both are
//! counted as saturations.

/// Fraction of the idle speed below which a closed clutch opens (anti-stall).
pub const ANTI_STALL_FRACTION: f64 = 0.9;
