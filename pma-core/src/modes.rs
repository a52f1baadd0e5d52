//! Hybrid operation modes and their feasibility (Table 3, §4.2, §4.3.1).
//!
//! Table 3 (signs of `P_Trac`, `P_ICE`, `P_MG`, SOC̊ with `P_PTO` carried by
//! the engine and `Pe_AUX` on the DC link), and how each row is realised:
//!
//! | event | mode | here |
//! | --- | --- | --- |
//! | acceleration | Pure ICE | clutch closed, `Pe_MG = −Pe_AUX` (battery power 0) |
//! | acceleration | Combined | clutch closed, battery discharging |
//! | cruising | Pure ICE | as above |
//! | cruising | Pure Electric | clutch open, `P_MG = P_Trac`, engine idles carrying its PTO (`P_ICE = P_PTO`, "0" = constant) or is off (start/stop "always": `P_ICE = P_PTO = 0`) |
//! | cruising | Combined | as above |
//! | cruising | Charge | clutch closed, battery charging |
//! | deceleration | Recuperation | clutch open, engine idles carrying its PTO, MG brakes within its and the battery's limits, the rest to the friction brakes |
//! | halt | Normal Halt | engine carries PTO and, through the MG, the auxiliaries |
//! | halt | Start/Stop | engine off, MG torque 0, auxiliaries from the battery |
//! | halt | Charge | as Normal Halt plus the halt charging power |
//!
//! During acceleration and cruising the split is optimised over the feasible
//! modes; the mode reported is the one the chosen split realises
//! ([`classify_split`]). Deceleration and halt are rule-based.
//!
//! Feasibility ("reject the modes the state forbids"): no discharging mode
//! (Combined, Pure Electric, Start/Stop) while SOC is at or below SOC_min, no
//! charging mode (Charge, Halt Charge, recuperative charging) at or above
//! SOC_max, each with a hysteresis ([`SocWindow`]); nothing electric without
//! a healthy MG and battery; no pure electric driving with a thermally
//! derated MG (it would carry the whole traction; our choice); no Pure ICE or
//! charging without a healthy engine; start/stop only as configured and above
//! `start_stop_soc_min`. Whether the battery can *deliver* a mode is checked
//! against its current limits in [`crate::power_vector`].

use crate::params::StartStop;
use crate::signals::{DriveEvent, Mode};

/// A set of modes (bit `Mode::index`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ModeSet(pub u16);

impl ModeSet {
    /// The empty set.
    pub const EMPTY: ModeSet = ModeSet(0);
    /// True when `m` is in the set.
    pub const fn contains(self, m: Mode) -> bool {
        self.0 & (1 << m.index()) != 0
    }
    /// Adds `m`.
    pub fn insert(&mut self, m: Mode) {
        self.0 |= 1 << m.index();
    }
    /// Removes `m`.
    pub fn remove(&mut self, m: Mode) {
        self.0 &= !(1 << m.index());
    }
    /// True when empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }
}

/// SOC bounds with hysteresis: which battery directions SOC allows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocWindow {
    /// SOC_min, fraction.
    pub soc_min: f32,
    /// SOC_max, fraction.
    pub soc_max: f32,
    /// Hysteresis, fraction.
    pub hysteresis: f32,
    /// Discharging is locked (SOC reached SOC_min, not yet SOC_min + hysteresis).
    pub discharge_locked: bool,
    /// Charging is locked (SOC reached SOC_max, not yet SOC_max − hysteresis).
    pub charge_locked: bool,
}

impl SocWindow {
    /// Unlocked window.
    pub const fn new(soc_min: f32, soc_max: f32, hysteresis: f32) -> Self {
        SocWindow {
            soc_min,
            soc_max,
            hysteresis,
            discharge_locked: false,
            charge_locked: false,
        }
    }

    /// Updates the locks from the lowest and highest SOC of the batteries.
    pub fn update(&mut self, soc_lowest: f32, soc_highest: f32) {
        if soc_lowest <= self.soc_min {
            self.discharge_locked = true;
        } else if soc_lowest >= self.soc_min + self.hysteresis {
            self.discharge_locked = false;
        }
        if soc_highest >= self.soc_max {
            self.charge_locked = true;
        } else if soc_highest <= self.soc_max - self.hysteresis {
            self.charge_locked = false;
        }
    }

    /// Discharging allowed.
    pub const fn discharge_ok(&self) -> bool {
        !self.discharge_locked
    }

    /// Charging allowed.
    pub const fn charge_ok(&self) -> bool {
        !self.charge_locked
    }
}

/// The state that decides feasibility.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeState {
    /// SOC allows discharging (all batteries).
    pub discharge_ok: bool,
    /// SOC allows charging (all batteries).
    pub charge_ok: bool,
    /// At least one engine is healthy (running or startable).
    pub engine_available: bool,
    /// At least one MG with a healthy battery is available.
    pub electric_available: bool,
    /// An MG is thermally derated.
    pub mg_derated: bool,
    /// Configured start/stop.
    pub start_stop: StartStop,
    /// SOC is above `start_stop_soc_min` (all batteries).
    pub start_stop_soc_ok: bool,
    /// Safe mode is active.
    pub safe: bool,
}

/// The modes Table 3 allows for `event` in `state`.
pub fn feasible(event: DriveEvent, s: &ModeState) -> ModeSet {
    let mut m = ModeSet::EMPTY;
    if s.safe {
        m.insert(Mode::Safe);
        return m;
    }
    let elec = s.electric_available;
    let eng = s.engine_available;
    match event {
        DriveEvent::Acceleration | DriveEvent::Cruising => {
            if eng {
                m.insert(Mode::PureIce);
            }
            if eng && elec && s.discharge_ok {
                m.insert(Mode::Combined);
            }
            let pe_event = event == DriveEvent::Cruising || !eng;
            if pe_event && elec && s.discharge_ok && (!s.mg_derated || !eng) {
                m.insert(Mode::PureElectric);
            }
            if event == DriveEvent::Cruising && eng && elec && s.charge_ok {
                m.insert(Mode::Charge);
            }
        }
        DriveEvent::Deceleration => {
            m.insert(Mode::Recuperation);
        }
        DriveEvent::Halt => {
            if eng {
                m.insert(Mode::NormalHalt);
            }
            if eng && elec && s.charge_ok {
                m.insert(Mode::HaltCharge);
            }
            let ss_configured = s.start_stop != StartStop::Off || !eng;
            if ss_configured && elec && s.discharge_ok && (s.start_stop_soc_ok || !eng) {
                m.insert(Mode::StartStop);
            }
        }
    }
    m
}

/// The rule-based halt mode (§4.2): charge at halt when the SOC control
/// triggers it or SOC is below its bound, otherwise start/stop when
/// feasible, otherwise normal halt.
pub fn halt_mode(set: ModeSet, charge_trigger: bool, discharge_locked: bool) -> Mode {
    if set.contains(Mode::Safe) {
        Mode::Safe
    } else if (charge_trigger || discharge_locked) && set.contains(Mode::HaltCharge) {
        Mode::HaltCharge
    } else if set.contains(Mode::StartStop) {
        Mode::StartStop
    } else if set.contains(Mode::NormalHalt) {
        Mode::NormalHalt
    } else {
        // No engine and no battery to run the auxiliaries from: nothing can
        // be commanded; report start/stop (engine off, MG torque 0).
        Mode::StartStop
    }
}

/// Battery power below which a split counts as "battery power 0", W.
pub const BATTERY_IDLE_BAND_W: f32 = 500.0;

/// The Table 3 mode a traction split realises: clutch open → Pure Electric;
/// battery discharging → Combined; charging → Charge; otherwise Pure ICE.
pub fn classify_split(clutch_closed: bool, battery_terminal_w: f32) -> Mode {
    if !clutch_closed {
        Mode::PureElectric
    } else if battery_terminal_w > BATTERY_IDLE_BAND_W {
        Mode::Combined
    } else if battery_terminal_w < -BATTERY_IDLE_BAND_W {
        Mode::Charge
    } else {
        Mode::PureIce
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> ModeState {
        ModeState {
            discharge_ok: true,
            charge_ok: true,
            engine_available: true,
            electric_available: true,
            mg_derated: false,
            start_stop: StartStop::Off,
            start_stop_soc_ok: true,
            safe: false,
        }
    }

    #[test]
    fn table3_rows_per_event() {
        let s = state();
        let a = feasible(DriveEvent::Acceleration, &s);
        assert!(a.contains(Mode::PureIce) && a.contains(Mode::Combined));
        assert!(!a.contains(Mode::PureElectric) && !a.contains(Mode::Charge));
        let c = feasible(DriveEvent::Cruising, &s);
        for m in [
            Mode::PureIce,
            Mode::PureElectric,
            Mode::Combined,
            Mode::Charge,
        ] {
            assert!(c.contains(m), "{m:?}");
        }
        assert_eq!(
            feasible(DriveEvent::Deceleration, &s).0,
            1 << Mode::Recuperation.index()
        );
        let h = feasible(DriveEvent::Halt, &s);
        assert!(h.contains(Mode::NormalHalt) && h.contains(Mode::HaltCharge));
        assert!(!h.contains(Mode::StartStop), "start/stop off");
        let h = feasible(
            DriveEvent::Halt,
            &ModeState {
                start_stop: StartStop::Halt,
                ..s
            },
        );
        assert!(h.contains(Mode::StartStop));
    }

    #[test]
    fn soc_bounds_reject_modes() {
        let s = ModeState {
            charge_ok: false,
            ..state()
        };
        assert!(!feasible(DriveEvent::Cruising, &s).contains(Mode::Charge));
        assert!(!feasible(DriveEvent::Halt, &s).contains(Mode::HaltCharge));
        let s = ModeState {
            discharge_ok: false,
            start_stop: StartStop::Always,
            ..state()
        };
        let c = feasible(DriveEvent::Cruising, &s);
        assert!(!c.contains(Mode::PureElectric) && !c.contains(Mode::Combined));
        assert!(!feasible(DriveEvent::Halt, &s).contains(Mode::StartStop));
        let s = ModeState {
            mg_derated: true,
            ..state()
        };
        assert!(!feasible(DriveEvent::Cruising, &s).contains(Mode::PureElectric));
        let s = ModeState {
            safe: true,
            ..state()
        };
        assert_eq!(
            feasible(DriveEvent::Cruising, &s).0,
            1 << Mode::Safe.index()
        );
    }

    #[test]
    fn soc_window_hysteresis() {
        let mut w = SocWindow::new(0.3, 0.8, 0.02);
        w.update(0.5, 0.5);
        assert!(w.discharge_ok() && w.charge_ok());
        w.update(0.3, 0.3);
        assert!(!w.discharge_ok());
        w.update(0.31, 0.31);
        assert!(!w.discharge_ok(), "inside the hysteresis");
        w.update(0.325, 0.325);
        assert!(w.discharge_ok());
        w.update(0.8, 0.8);
        assert!(!w.charge_ok());
        w.update(0.79, 0.79);
        assert!(!w.charge_ok());
        w.update(0.775, 0.775);
        assert!(w.charge_ok());
    }

    #[test]
    fn halt_rules_and_split_classes() {
        let mut set = ModeSet::EMPTY;
        set.insert(Mode::NormalHalt);
        set.insert(Mode::HaltCharge);
        set.insert(Mode::StartStop);
        assert_eq!(halt_mode(set, true, false), Mode::HaltCharge);
        assert_eq!(halt_mode(set, false, false), Mode::StartStop);
        set.remove(Mode::StartStop);
        assert_eq!(halt_mode(set, false, false), Mode::NormalHalt);
        assert_eq!(classify_split(false, 100e3), Mode::PureElectric);
        assert_eq!(classify_split(true, 100e3), Mode::Combined);
        assert_eq!(classify_split(true, -100e3), Mode::Charge);
        assert_eq!(classify_split(true, 100.0), Mode::PureIce);
    }
}
