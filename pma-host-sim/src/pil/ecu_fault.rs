//! Faults of the control unit itself in the PiL (`pil --ecu-fault SPEC`):
//! the grammar, and the plan that [`super::PilController`] follows.
//!
//! * `reset[:at=T]`: the MCU resets through the firmware's own reset path
//!   (SYSRESETREQ) and boots again.
//! * `hang[:at=T]`: the firmware stops serving the link; its watchdog resets it.
//! * `outage:D[,at=T]`: no frame in either direction for `D` seconds.
//! * `corrupt:P[,seed=N]`: each frame in either direction is corrupted (one
//!   byte changed) with probability `P`, decided by a hash of the seed, the
//!   sequence number, the attempt and the direction: the same frames on
//!   every run.
//!
//! `T` as in `--fault` ([`crate::fault_injection::spec::start`]: `<n>s`, `<n>m`,
//! `<n>km`; default `at=0s`). While the controller is absent, the plant side
//! holds the safe outputs ([`pma_core::wire::link_safe_outputs`] of the last
//! commands) for the plant time the absence lasts: [`BOOT_S`] for a reset,
//! the firmware's watchdog timeout plus [`BOOT_S`] for a hang, `D` for an
//! outage.

use crate::fault_injection::spec::{start, FaultStart};
use std::fmt;

/// `--help` text of `--ecu-fault` (kept beside the grammar it describes).
pub const ECU_FAULT_HELP: &str = "Makes the control unit fail (repeatable): \
reset[:at=T] (MCU reset through SYSRESETREQ), hang[:at=T] (the firmware stops \
answering; its watchdog resets it), outage:D[,at=T] (no frame either way for D, \
e.g. 2s), corrupt:P[,seed=N] (each frame either way corrupted with probability \
P, seeded, deterministic). T as in --fault: <n>s, <n>m or <n>km (default 0s). \
The plant holds the safe outputs while the controller is absent; the host core \
goes through the same reset and restore. Example: --ecu-fault hang:at=40s";

/// Plant time an ECU reboot takes before the controller answers again, s
/// (a plant-side assumption: start-up, link set-up and the configuration
/// frame of a series ECU, which QEMU's virtual time does not model).
pub const BOOT_S: f64 = 0.5;

/// Default seed of `corrupt:P`.
pub const DEFAULT_CORRUPT_SEED: u64 = 1;

/// What fails.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EcuFaultKind {
    /// The MCU resets.
    Reset,
    /// The firmware hangs until its watchdog resets it.
    Hang,
    /// No frame in either direction for this long, s.
    Outage {
        /// Duration, s, > 0.
        duration_s: f64,
    },
    /// Each frame corrupted with this probability.
    Corrupt {
        /// Probability per frame and direction, 0 < p ≤ 1.
        probability: f64,
        /// Seed of the decisions.
        seed: u64,
    },
}

/// One parsed `--ecu-fault` specification.
#[derive(Clone, Debug, PartialEq)]
pub struct EcuFaultSpec {
    /// What fails.
    pub kind: EcuFaultKind,
    /// When or where (`corrupt` always from the start).
    pub start: FaultStart,
    /// The specification as written.
    pub text: String,
}

impl fmt::Display for EcuFaultSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// Parses one `--ecu-fault` specification (grammar in the module doc).
///
/// # Errors
/// A one-line message naming the part and the rule broken.
pub fn parse_ecu_fault(text: &str) -> Result<EcuFaultSpec, String> {
    let t = text.trim();
    let (kind, rest) = match t.split_once(':') {
        Some((k, r)) => (k.trim(), r),
        None => (t, ""),
    };
    let mut at = None;
    let mut seed = None;
    let mut main = None;
    for item in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match item.split_once('=') {
            Some(("at", v)) => {
                if at.replace(start(kind, v)?).is_some() {
                    return Err(format!("{kind}: `at` given twice"));
                }
            }
            Some(("seed", v)) if kind == "corrupt" => {
                let s = v
                    .trim()
                    .parse::<u64>()
                    .map_err(|_| format!("corrupt: seed={v} is not a whole number"))?;
                if seed.replace(s).is_some() {
                    return Err("corrupt: `seed` given twice".into());
                }
            }
            Some((k, _)) => return Err(format!("{kind}: unknown key `{k}`")),
            None => {
                if main.replace(item).is_some() {
                    return Err(format!(
                        "{kind}: more than one value without a key (`{item}`)"
                    ));
                }
            }
        }
    }
    let kind = match (kind, main) {
        ("reset", None) => EcuFaultKind::Reset,
        ("hang", None) => EcuFaultKind::Hang,
        ("reset" | "hang", Some(v)) => {
            return Err(format!("{kind}: takes no value (`{v}`), only at=T"))
        }
        ("outage", Some(d)) => match start("outage", d)? {
            FaultStart::Time(duration_s) if duration_s > 0.0 => EcuFaultKind::Outage { duration_s },
            _ => {
                return Err(format!(
                    "outage: duration {d} must be a positive time in s (e.g. outage:2s)"
                ))
            }
        },
        ("outage", None) => return Err("outage: needs a duration (e.g. outage:2s)".into()),
        ("corrupt", Some(p)) => {
            let probability = p
                .parse::<f64>()
                .ok()
                .filter(|x| *x > 0.0 && *x <= 1.0)
                .ok_or_else(|| format!("corrupt: probability {p} must be in (0, 1]"))?;
            if at.is_some() {
                return Err("corrupt: applies from the start; at= is not allowed".into());
            }
            EcuFaultKind::Corrupt {
                probability,
                seed: seed.unwrap_or(DEFAULT_CORRUPT_SEED),
            }
        }
        ("corrupt", None) => return Err("corrupt: needs a probability (e.g. corrupt:0.01)".into()),
        (k, _) => {
            return Err(format!(
                "unknown ECU fault `{k}` (known: reset, hang, outage, corrupt)"
            ))
        }
    };
    Ok(EcuFaultSpec {
        kind,
        start: at.unwrap_or(FaultStart::Time(0.0)),
        text: t.to_string(),
    })
}

/// A fixed decision for frame `(seq, attempt, direction)`: true with
/// probability `p` (splitmix64 of the key; the same on every run).
pub fn corrupts(seed: u64, p: f64, seq: u32, attempt: u32, to_host: bool) -> bool {
    let key = seed
        ^ (u64::from(seq) << 16)
        ^ (u64::from(attempt) << 2)
        ^ u64::from(to_host)
        ^ 0x5EED_0000_0000_0000;
    let mut z = key.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    ((z >> 11) as f64 / (1u64 << 53) as f64) < p
}

/// Changes one byte of an encoded frame (its first, the COBS code byte) so
/// that the receiver must reject it, without adding a delimiter.
pub fn corrupt_frame(frame: &mut [u8]) {
    if let Some(b) = frame.first_mut() {
        *b = if *b ^ 0x01 != 0 { *b ^ 0x01 } else { *b ^ 0x02 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grammar() {
        let r = parse_ecu_fault("reset:at=40s").unwrap();
        assert_eq!(r.kind, EcuFaultKind::Reset);
        assert_eq!(r.start, FaultStart::Time(40.0));
        assert_eq!(
            parse_ecu_fault("hang").unwrap().start,
            FaultStart::Time(0.0)
        );
        assert_eq!(
            parse_ecu_fault("hang:at=1.5km").unwrap().start,
            FaultStart::Position(1500.0)
        );
        let o = parse_ecu_fault("outage:2s,at=40s").unwrap();
        assert_eq!(o.kind, EcuFaultKind::Outage { duration_s: 2.0 });
        assert_eq!(o.start, FaultStart::Time(40.0));
        assert_eq!(
            parse_ecu_fault("corrupt:0.01").unwrap().kind,
            EcuFaultKind::Corrupt {
                probability: 0.01,
                seed: DEFAULT_CORRUPT_SEED
            }
        );
        assert_eq!(
            parse_ecu_fault("corrupt:0.5,seed=9").unwrap().kind,
            EcuFaultKind::Corrupt {
                probability: 0.5,
                seed: 9
            }
        );
        for bad in [
            "reboot",
            "reset:3",
            "reset:at=40",
            "hang:at=-1s",
            "outage",
            "outage:2m",
            "outage:0s",
            "corrupt",
            "corrupt:0",
            "corrupt:1.5",
            "corrupt:0.1,at=3s",
            "corrupt:0.1,seed=x",
            "reset:at=1s,at=2s",
            "hang:foo=1",
        ] {
            assert!(parse_ecu_fault(bad).is_err(), "{bad}");
        }
        assert!(parse_ecu_fault("outage:2m")
            .unwrap_err()
            .contains("positive time"));
    }

    #[test]
    fn corruption_decisions_are_fixed_and_near_p() {
        let n = 100_000u32;
        let hits = (0..n).filter(|&s| corrupts(1, 0.01, s, 0, false)).count();
        // Binomial(1e5, 0.01): mean 1000, sd ≈ 31.5; 5 sd either side.
        assert!((843..=1157).contains(&hits), "{hits}");
        assert_eq!(
            (0..1000)
                .map(|s| corrupts(7, 0.3, s, 1, true))
                .collect::<Vec<_>>(),
            (0..1000)
                .map(|s| corrupts(7, 0.3, s, 1, true))
                .collect::<Vec<_>>()
        );
        assert!((0..100).all(|s| corrupts(3, 1.0, s, 0, true)));
    }

    #[test]
    fn a_corrupted_frame_is_rejected_and_stays_one_frame() {
        use pma_core::wire::{encode, FrameDecoder, HostMsg, MAX_FRAME_LEN};
        let mut f = [0u8; MAX_FRAME_LEN];
        for seq in 0..300 {
            let n = encode(&HostMsg::Stats { seq }, &mut f).unwrap();
            let mut c = f[..n].to_vec();
            corrupt_frame(&mut c);
            assert_eq!(c.iter().filter(|&&b| b == 0).count(), 1);
            let mut d = FrameDecoder::new();
            let got: Vec<_> = c.iter().filter_map(|&b| d.push::<HostMsg>(b)).collect();
            assert_eq!(got.len(), 1);
            assert!(got[0].is_err(), "seq {seq}: {:?}", got[0]);
        }
    }
}
