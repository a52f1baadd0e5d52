//! Wire protocol of the processor-in-the-loop link (DESIGN §8): the one place
//! where the frames between the host and the firmware are defined, so the two
//! sides cannot drift apart.
//!
//! # Framing
//! A frame on the byte stream is
//!
//! ```text
//! COBS( postcard(message) ‖ CRC-32(postcard(message)) as 4 bytes little endian ) ‖ 0x00
//! ```
//!
//! * The message is a [`HostMsg`] (host → firmware) or a [`TargetMsg`]
//!   (firmware → host), serialised with postcard.
//! * The CRC is CRC-32/ISO-HDLC (the Ethernet/zlib CRC: reflected polynomial
//!   `0xEDB8_8320`, init and final xor `0xFFFF_FFFF`; check value of
//!   `"123456789"` is `0xCBF4_3926`), see [`crc32`].
//! * COBS removes every zero byte, so `0x00` delimits frames and a receiver
//!   resynchronises at the next zero after any damage. An empty frame (two
//!   delimiters in a row) is ignored: a sender may lead with a `0x00` to flush
//!   a partial frame left in the receiver.
//! * A whole frame, delimiter included, is at most [`MAX_FRAME_LEN`] bytes.
//!
//! # Rules of the link
//! * Every [`HostMsg`] carries a sequence number. The firmware accepts only
//!   the number it expects (0 after boot, then +1 per accepted message,
//!   wrapping); any other is answered with [`TargetMsg::Error`] with
//!   [`LinkError::OutOfSequence`] and the expected number, and is not applied.
//! * A corrupt (COBS or CRC), truncated, oversized or undecodable frame is
//!   counted in [`LinkCounters`] and answered with [`TargetMsg::Error`]; it never
//!   reaches the controller.
//! * When no valid frame arrives within the firmware's link timeout (stated in
//!   [`TargetMsg::Hello`]), the firmware puts its outputs in the safe state and
//!   reports them with [`TargetMsg::Timeout`].
//!
//! [`FrameDecoder`] implements the receiving side for both directions;
//! [`encode`] the sending side. Both are allocation-free and cannot panic.
//!
//! On a pipe that carries packets instead of a byte stream (the Ethernet link
//! under QEMU), the byte stream travels in the packets of [`ethernet`].

pub mod ethernet;
pub mod retained;

use crate::params::Params;
use crate::route::{RouteConfig, RoutePreview, RouteStatus};
use crate::signals::{FaultFlags, Inputs, Mode, Outputs, UnitOutputs};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// Version of this protocol, reported in [`TargetMsg::Hello`]. Bump it on any
/// change of the message types.
pub const PROTOCOL_VERSION: u16 = 4;

/// Largest frame on the wire, bytes, including the `0x00` delimiter. The
/// largest messages ([`HostMsg::Configure`], [`HostMsg::Step`]) encode to fewer bytes (tested).
pub const MAX_FRAME_LEN: usize = 1024;

/// Length of the CRC trailer inside a frame, bytes.
pub const CRC_LEN: usize = 4;

/// Largest postcard payload (message without CRC), bytes: what COBS can carry
/// in [`MAX_FRAME_LEN`] after its worst-case overhead (one byte per 254, plus
/// one), the CRC and the delimiter.
pub const MAX_PAYLOAD_LEN: usize = MAX_FRAME_LEN - 1 - CRC_LEN - (MAX_FRAME_LEN / 254 + 1);

/// The frame delimiter.
pub const DELIMITER: u8 = 0x00;

/// A message from the host to the firmware.
///
/// `Configure` holds a whole [`Params`] (with its maps field, which is not
/// sent but is part of the type) and is far larger than `Step`; without a
/// heap it cannot be boxed. The firmware decodes one message at a time and
/// hands `Configure` on by reference (its stack high-water mark is checked
/// against the budget by `cargo xtask wcet`).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum HostMsg {
    /// Run one controller step on `inputs`; answered with [`TargetMsg::Outputs`].
    Step {
        /// Sequence number.
        seq: u32,
        /// The controller's inputs of this step.
        inputs: Inputs,
    },
    /// Replace the controller's parameters: the firmware validates them and,
    /// when valid, restarts its controller with them (initial state); answered
    /// with [`TargetMsg::Configured`]. Until then it runs [`Params::vt642`].
    Configure {
        /// Sequence number.
        seq: u32,
        /// The parameters (validated on the target, as on the host).
        params: Params,
    },
    /// Run the calibration loop of exactly `2 · iterations` instructions (a
    /// `subs`/`bne` pair per iteration) between two reads of the step counter;
    /// answered with [`TargetMsg::Calibration`]. Checks that the step counter
    /// counts instructions (DESIGN §8).
    Calibrate {
        /// Sequence number.
        seq: u32,
        /// Loop iterations, `>= 1`.
        iterations: u32,
    },
    /// Ask for the link counters, stack high-water mark and step statistics;
    /// answered with [`TargetMsg::Stats`].
    Stats {
        /// Sequence number.
        seq: u32,
    },
    /// End the session: the firmware answers [`TargetMsg::Bye`] and, under
    /// QEMU, exits through semihosting.
    Shutdown {
        /// Sequence number.
        seq: u32,
    },
    /// Makes the control unit fail (fault injection): it does not answer;
    /// it reboots and says [`TargetMsg::Hello`] again.
    EcuFault {
        /// Sequence number.
        seq: u32,
        /// How it fails.
        fault: EcuFault,
    },
    /// Route mode of the controller ([`crate::Pma::set_route_mode`]):
    /// `Some` plans the SOC target from the route previews with these
    /// departures, `None` is the publication's PMA (the mode after boot).
    /// The mode survives a [`HostMsg::Configure`] (its plan does not);
    /// answered with [`TargetMsg::RouteMode`].
    RouteMode {
        /// Sequence number.
        seq: u32,
        /// The departures, or `None` for route mode off.
        config: Option<RouteConfig>,
    },
    /// A route preview for [`crate::Pma::update_route`] (at a low rate,
    /// between steps): checked and planned, or refused (the plan cleared);
    /// answered with [`TargetMsg::Route`].
    Route {
        /// Sequence number.
        seq: u32,
        /// The route ahead (fixed size: [`crate::route::PREVIEW_POINTS`]
        /// points, [`crate::route::PREVIEW_HALTS`] halts).
        preview: RoutePreview,
    },
}

/// How [`HostMsg::EcuFault`] makes the control unit fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EcuFault {
    /// The firmware's own reset path (SCB AIRCR SYSRESETREQ) at once.
    Reset,
    /// The firmware stops serving the link (an endless loop); only its
    /// watchdog brings it back.
    Hang,
    /// Flips one bit of the retained learnt-state image, then resets: the
    /// image must be refused and the controller start from its defaults.
    CorruptRetainedAndReset,
}

/// Why the control unit last started.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ResetCause {
    /// Power-on (no reset record in the retained RAM).
    PowerOn,
    /// The firmware's own reset path ([`EcuFault::Reset`]).
    Software,
    /// The watchdog: the firmware stopped serving it.
    Watchdog,
}

/// What the firmware found at boot, reported in [`TargetMsg::Hello`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BootInfo {
    /// Why it started.
    pub cause: ResetCause,
    /// Resets since power-on.
    pub resets: u32,
    /// The retained learnt state: `None` restored, else why it was not.
    pub refused: Option<crate::learnt::LearntError>,
    /// Retained images refused as corrupt (CRC, version, range) since power-on.
    pub images_refused: u32,
    /// Longest time without service after which the watchdog resets, ms
    /// (virtual time under QEMU).
    pub watchdog_timeout_ms: u32,
}

impl HostMsg {
    /// The message's sequence number.
    pub const fn seq(&self) -> u32 {
        match *self {
            HostMsg::Step { seq, .. }
            | HostMsg::Configure { seq, .. }
            | HostMsg::Calibrate { seq, .. }
            | HostMsg::Stats { seq }
            | HostMsg::Shutdown { seq }
            | HostMsg::EcuFault { seq, .. }
            | HostMsg::RouteMode { seq, .. }
            | HostMsg::Route { seq, .. } => seq,
        }
    }
}

/// What the step counter of a board counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepCounter {
    /// Guest instructions under QEMU `-icount shift=0` (virtual time advances
    /// 1 ns per instruction), read from SysTick at the core clock: one tick is
    /// `instructions_per_tick` instructions, which is also the resolution.
    QemuInstructions {
        /// Instructions per counter tick (40 on mps2-an386: 25 MHz SysTick).
        instructions_per_tick: u32,
    },
    /// Core clock cycles (DWT CYCCNT on a real Cortex-M4F).
    CpuCycles {
        /// Core clock, Hz.
        core_hz: u32,
    },
}

/// Why a received frame was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LinkError {
    /// COBS decoding failed (a code byte points past the end of the frame).
    Cobs,
    /// The frame is too short to hold a message and its CRC.
    Truncated,
    /// The CRC does not match the message bytes.
    Crc,
    /// The CRC matched but the bytes are not a known message (unknown tag,
    /// missing or trailing bytes).
    Decode,
    /// More than [`MAX_FRAME_LEN`] bytes arrived without a delimiter.
    Oversized,
    /// A valid message carried a sequence number other than the expected one.
    OutOfSequence,
}

impl core::fmt::Display for LinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            LinkError::Cobs => "COBS decoding failed",
            LinkError::Truncated => "frame too short for a message and its CRC",
            LinkError::Crc => "CRC mismatch",
            LinkError::Decode => "not a known message",
            LinkError::Oversized => "frame longer than MAX_FRAME_LEN",
            LinkError::OutOfSequence => "unexpected sequence number",
        })
    }
}

impl core::error::Error for LinkError {}

/// Counters of the link, as kept by the receiving side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    /// Frames accepted (valid and in sequence).
    pub accepted: u32,
    /// Frames rejected with [`LinkError::Cobs`].
    pub cobs: u32,
    /// Frames rejected with [`LinkError::Truncated`].
    pub truncated: u32,
    /// Frames rejected with [`LinkError::Crc`].
    pub crc: u32,
    /// Frames rejected with [`LinkError::Decode`].
    pub decode: u32,
    /// Frames rejected with [`LinkError::Oversized`].
    pub oversized: u32,
    /// Frames rejected with [`LinkError::OutOfSequence`].
    pub out_of_sequence: u32,
    /// Link timeouts (no valid frame within the timeout).
    pub timeouts: u32,
}

impl LinkCounters {
    /// Counts one rejected frame.
    pub fn count(&mut self, error: LinkError) {
        let c = match error {
            LinkError::Cobs => &mut self.cobs,
            LinkError::Truncated => &mut self.truncated,
            LinkError::Crc => &mut self.crc,
            LinkError::Decode => &mut self.decode,
            LinkError::Oversized => &mut self.oversized,
            LinkError::OutOfSequence => &mut self.out_of_sequence,
        };
        *c = c.wrapping_add(1);
    }
    /// All rejected frames (timeouts not included).
    pub const fn rejected(&self) -> u32 {
        self.cobs
            .wrapping_add(self.truncated)
            .wrapping_add(self.crc)
            .wrapping_add(self.decode)
            .wrapping_add(self.oversized)
            .wrapping_add(self.out_of_sequence)
    }
}

/// What the firmware says about itself in [`TargetMsg::Hello`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hello {
    /// [`PROTOCOL_VERSION`] of the firmware.
    pub version: u16,
    /// [`schema_fingerprint`] of the firmware's `pma-core`.
    pub schema: u32,
    /// Number of candidate splits `K` the firmware's core was built with.
    pub candidates: u16,
    /// What [`TargetMsg::Outputs::step_count`] counts.
    pub counter: StepCounter,
    /// Link timeout: no valid frame for this long puts the outputs in the
    /// safe state, ms (virtual time under QEMU).
    pub link_timeout_ms: u32,
    /// Why it started and whether its learnt state was restored.
    pub boot: BootInfo,
}

/// The firmware's statistics, answered in [`TargetMsg::Stats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FirmwareStats {
    /// Link counters of the firmware's receiver.
    pub counters: LinkCounters,
    /// Controller steps run since boot.
    pub steps: u32,
    /// Largest `step_count` since boot.
    pub step_count_max: u32,
    /// Deepest stack use since boot (stack painting), bytes.
    pub stack_high_water_bytes: u32,
    /// Size of the painted region: a high-water mark equal to it means
    /// "at least this much".
    pub stack_painted_bytes: u32,
    /// Largest count (unit of `step_count`) of writing the retained
    /// learnt-state image after a step (outside `step_count`).
    pub retain_count_max: u32,
}

/// A message from the firmware to the host.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TargetMsg {
    /// Sent once after boot, before the first message is read.
    Hello(Hello),
    /// The controller's outputs for [`HostMsg::Step`] `seq`.
    Outputs {
        /// Sequence number of the step message.
        seq: u32,
        /// The controller's outputs.
        outputs: Outputs,
        /// Execution time of `step` alone, in the unit of
        /// [`Hello::counter`] (instructions under QEMU).
        step_count: u32,
    },
    /// A frame was rejected; the controller did not see it.
    Error {
        /// Why.
        code: LinkError,
        /// The sequence number the firmware expects next.
        expected_seq: u32,
    },
    /// No valid frame arrived within the link timeout: these safe-state outputs
    /// are in force until the next valid step. The controller's state is not
    /// touched.
    Timeout {
        /// The sequence number the firmware expects next.
        expected_seq: u32,
        /// Time since the last valid frame when the timeout fired, µs (virtual
        /// time under QEMU).
        silent_us: u32,
        /// The safe-state outputs.
        outputs: Outputs,
    },
    /// Answer to [`HostMsg::Stats`].
    Stats {
        /// Sequence number of the request.
        seq: u32,
        /// The firmware's statistics.
        stats: FirmwareStats,
    },
    /// Answer to [`HostMsg::Configure`].
    Configured {
        /// Sequence number of the request.
        seq: u32,
        /// The parameters validated and the controller restarted with them;
        /// `false`: rejected, the previous controller runs on unchanged.
        accepted: bool,
    },
    /// Answer to [`HostMsg::Calibrate`].
    Calibration {
        /// Sequence number of the request.
        seq: u32,
        /// Loop iterations run.
        iterations: u32,
        /// Counter difference around the loop, in the unit of the step counter.
        count: u32,
    },
    /// Debug builds only: the firmware panicked. These safe-state outputs are
    /// in force; the firmware halts. (Release builds have no panic path.)
    Panicked {
        /// The safe-state outputs.
        outputs: Outputs,
    },
    /// Answer to [`HostMsg::Shutdown`].
    Bye {
        /// Sequence number of the request.
        seq: u32,
    },
    /// Answer to [`HostMsg::RouteMode`].
    RouteMode {
        /// Sequence number of the request.
        seq: u32,
        /// Route mode is on.
        enabled: bool,
    },
    /// Answer to [`HostMsg::Route`]: the planner's status after the preview
    /// ([`RouteStatus::Planned`]: accepted; [`RouteStatus::Refused`]: refused,
    /// with the field and rule it broke).
    Route {
        /// Sequence number of the request.
        seq: u32,
        /// The planner's status.
        status: RouteStatus,
        /// Execution time of `update_route` alone, in the unit of
        /// [`Hello::counter`] (instructions under QEMU).
        update_count: u32,
    },
}

/// The safe state the firmware commands when the link times out or it
/// panics (debug builds): no traction and no MG torque, engines kept running at
/// idle with the clutch open (no start/stop surprise), the last gear held, mode
/// [`Mode::Safe`], flags [`FaultFlags::LINK_TIMEOUT`] and
/// [`FaultFlags::SAFE_MODE`]. `last` is the last commanded output.
pub fn link_safe_outputs(last: &Outputs) -> Outputs {
    let mut out = Outputs {
        mode: Mode::Safe,
        drive_event: last.drive_event,
        faults: FaultFlags(last.faults.0 | FaultFlags::LINK_TIMEOUT | FaultFlags::SAFE_MODE),
        ..Outputs::default()
    };
    for (o, l) in out.units.iter_mut().zip(last.units.iter()) {
        *o = UnitOutputs {
            engine_power_w: 0.0,
            mg_power_w: 0.0,
            engine_on: true,
            clutch_closed: false,
            gear_request: l.gear_request,
        };
    }
    out
}

/// Why a message could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The message does not fit in [`MAX_PAYLOAD_LEN`] bytes.
    TooLarge,
}

impl core::fmt::Display for EncodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("message larger than MAX_PAYLOAD_LEN")
    }
}

impl core::error::Error for EncodeError {}

const fn crc32_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

static CRC32_TABLE: [u32; 256] = crc32_table();

/// Fingerprint of the types on the wire, reported in [`TargetMsg::Hello`]:
/// CRC-32 of the postcard encodings of [`Params::vt642`], `Inputs::default()`
/// and `Outputs::default()`. Independent of the target's pointer width; any
/// field added, removed or retyped (or a default parameter changed) changes
/// it, so a firmware built from another `pma-core` is recognised at
/// connection time instead of failing to decode later.
pub fn schema_fingerprint() -> u32 {
    schema_fingerprint_in(&mut [0u8; MAX_FRAME_LEN])
}

/// [`schema_fingerprint`] with caller-provided scratch space (the firmware
/// passes its transmit buffer, keeping 1 KiB off its stack).
pub fn schema_fingerprint_in(buf: &mut [u8; MAX_FRAME_LEN]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    let mut add = |bytes: Result<&mut [u8], postcard::Error>| {
        let b: &[u8] = match bytes {
            Ok(b) => b,
            Err(_) => &[0xFF],
        };
        for &x in b.iter() {
            c = CRC32_TABLE[usize::from((c as u8) ^ x)] ^ (c >> 8);
        }
    };
    add(postcard::to_slice(&Params::vt642(), buf));
    add(postcard::to_slice(&Inputs::default(), buf));
    add(postcard::to_slice(&Outputs::default(), buf));
    !c
}

/// CRC-32/ISO-HDLC of `bytes` (reflected polynomial `0xEDB8_8320`, init and
/// final xor `0xFFFF_FFFF`).
///
/// ```
/// assert_eq!(pma_core::wire::crc32(b"123456789"), 0xCBF4_3926);
/// ```
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c = CRC32_TABLE[usize::from((c as u8) ^ b)] ^ (c >> 8);
    }
    !c
}

/// COBS-encodes `src` into `dst` (no delimiter); returns the encoded length,
/// or `None` when `dst` is too small.
///
/// A block always ends with a code byte, also after a full 254-byte run at
/// the end (`0xFF …254 bytes… 0x01`), and an empty input encodes as `0x01`.
/// The `cobs` crate (0.3) that postcard pulls in omits that final `0x01` and
/// encodes an empty input as nothing, so it would change the frames on the
/// wire.
fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut code_at = 0usize;
    let mut out = 1usize;
    let mut code = 1u8;
    *dst.get_mut(code_at)? = 0;
    for &b in src {
        if b == 0 {
            *dst.get_mut(code_at)? = code;
            code_at = out;
            *dst.get_mut(code_at)? = 0;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out)? = b;
            out += 1;
            code += 1;
            if code == 0xFF {
                *dst.get_mut(code_at)? = code;
                code_at = out;
                *dst.get_mut(code_at)? = 0;
                out += 1;
                code = 1;
            }
        }
    }
    *dst.get_mut(code_at)? = code;
    Some(out)
}

/// COBS-decodes `buf[..len]` in place; returns the decoded length.
fn cobs_decode_in_place(buf: &mut [u8], len: usize) -> Result<usize, LinkError> {
    let len = len.min(buf.len());
    let mut read = 0usize;
    let mut write = 0usize;
    while read < len {
        let code = usize::from(*buf.get(read).ok_or(LinkError::Cobs)?);
        if code == 0 || read + code > len {
            return Err(LinkError::Cobs);
        }
        read += 1;
        for _ in 1..code {
            let b = *buf.get(read).ok_or(LinkError::Cobs)?;
            *buf.get_mut(write).ok_or(LinkError::Cobs)? = b;
            write += 1;
            read += 1;
        }
        if code != 0xFF && read < len {
            *buf.get_mut(write).ok_or(LinkError::Cobs)? = 0;
            write += 1;
        }
    }
    Ok(write)
}

/// Encodes `msg` as one frame (COBS, CRC, delimiter) into `out`; returns the
/// frame length, delimiter included.
///
/// Written without indexing that could panic (the firmware's release build
/// proves it has no panic path).
pub fn encode<T: Serialize>(msg: &T, out: &mut [u8; MAX_FRAME_LEN]) -> Result<usize, EncodeError> {
    let mut payload = [0u8; MAX_PAYLOAD_LEN + CRC_LEN];
    let n = postcard::to_slice(msg, &mut payload[..MAX_PAYLOAD_LEN])
        .map_err(|_| EncodeError::TooLarge)?
        .len();
    let crc = crc32(payload.get(..n).ok_or(EncodeError::TooLarge)?).to_le_bytes();
    let slot = payload
        .get_mut(n..n + CRC_LEN)
        .ok_or(EncodeError::TooLarge)?;
    for (d, s) in slot.iter_mut().zip(crc) {
        *d = s;
    }
    let body = payload.get(..n + CRC_LEN).ok_or(EncodeError::TooLarge)?;
    let len = cobs_encode(body, &mut out[..MAX_FRAME_LEN - 1]).ok_or(EncodeError::TooLarge)?;
    *out.get_mut(len).ok_or(EncodeError::TooLarge)? = DELIMITER;
    Ok(len + 1)
}

/// Checks CRC and decodes one COBS-decoded frame body.
fn decode_body<T: DeserializeOwned>(body: &[u8]) -> Result<T, LinkError> {
    if body.len() <= CRC_LEN {
        return Err(LinkError::Truncated);
    }
    let (msg, crc) = body
        .split_at_checked(body.len() - CRC_LEN)
        .ok_or(LinkError::Truncated)?;
    let mut crc_bytes = [0u8; CRC_LEN];
    for (d, s) in crc_bytes.iter_mut().zip(crc) {
        *d = *s;
    }
    if crc32(msg) != u32::from_le_bytes(crc_bytes) {
        return Err(LinkError::Crc);
    }
    match postcard::take_from_bytes::<T>(msg) {
        Ok((value, [])) => Ok(value),
        _ => Err(LinkError::Decode),
    }
}

/// Receiving side of the link: feed it bytes, get messages or rejections.
///
/// Bounded memory ([`MAX_FRAME_LEN`] bytes), constant work per byte except at
/// a delimiter (linear in the frame length), no panics.
///
/// ```
/// use pma_core::wire::{encode, FrameDecoder, HostMsg, MAX_FRAME_LEN};
/// let mut frame = [0u8; MAX_FRAME_LEN];
/// let n = encode(&HostMsg::Stats { seq: 7 }, &mut frame).unwrap();
/// let mut rx = FrameDecoder::new();
/// let mut got = None;
/// for &b in &frame[..n] {
///     if let Some(r) = rx.push::<HostMsg>(b) {
///         got = Some(r);
///     }
/// }
/// assert_eq!(got, Some(Ok(HostMsg::Stats { seq: 7 })));
/// ```
#[derive(Clone, Debug)]
pub struct FrameDecoder {
    /// The COBS bytes of the frame so far (a frame's bytes without its
    /// delimiter: at most `MAX_FRAME_LEN - 1`).
    buf: heapless::Vec<u8, { MAX_FRAME_LEN - 1 }>,
    overflow: bool,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: heapless::Vec::new(),
            overflow: false,
        }
    }

    /// True when part of a frame has been received.
    pub fn in_frame(&self) -> bool {
        !self.buf.is_empty() || self.overflow
    }

    /// Feeds one byte. At a delimiter, returns the decoded message or why the
    /// frame was rejected; `None` otherwise (and for an empty frame).
    pub fn push<T: DeserializeOwned>(&mut self, byte: u8) -> Option<Result<T, LinkError>> {
        if byte != DELIMITER {
            if self.buf.push(byte).is_err() {
                self.overflow = true;
            }
            return None;
        }
        let overflow = self.overflow;
        self.overflow = false;
        if overflow {
            self.buf.clear();
            return Some(Err(LinkError::Oversized));
        }
        if self.buf.is_empty() {
            return None;
        }
        let len = self.buf.len();
        let result = cobs_decode_in_place(&mut self.buf, len)
            .and_then(|n| self.buf.get(..n).ok_or(LinkError::Cobs))
            .and_then(decode_body);
        self.buf.clear();
        Some(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signals::MAX_UNITS;

    fn feed<T: DeserializeOwned>(
        rx: &mut FrameDecoder,
        bytes: &[u8],
    ) -> [Option<Result<T, LinkError>>; 4] {
        let mut got: [Option<Result<T, LinkError>>; 4] = [None, None, None, None];
        let mut i = 0;
        for &b in bytes {
            if let Some(r) = rx.push::<T>(b) {
                if i < got.len() {
                    got[i] = Some(r);
                }
                i += 1;
            }
        }
        got
    }

    fn worst_inputs() -> Inputs {
        let mut inputs = Inputs {
            traction_power_request_w: f32::MIN,
            vehicle_speed_mps: f32::NAN,
            ..Inputs::default()
        };
        for u in inputs.units.iter_mut() {
            u.engine_speed_radps = f32::MAX;
            u.gear = u8::MAX;
            u.engine_running = true;
        }
        for b in inputs.batteries.iter_mut() {
            b.soc = f32::INFINITY;
            b.fault = true;
        }
        inputs
    }

    /// A full preview with every float at its largest magnitude.
    fn worst_preview() -> RoutePreview {
        RoutePreview {
            point_count: u8::MAX,
            point_distance_m: [f32::MAX; crate::route::PREVIEW_POINTS],
            altitude_m: [-f32::MAX; crate::route::PREVIEW_POINTS],
            speed_limit_mps: [f32::NAN; crate::route::PREVIEW_POINTS],
            halt_count: u8::MAX,
            halt_distance_m: [f32::INFINITY; crate::route::PREVIEW_HALTS],
        }
    }

    /// The route frames are appended to both enums: the variant index of
    /// every older frame, and so its bytes, stays as it was; a preview and
    /// the refusal travel bit for bit (NaN included).
    #[test]
    fn route_frames_round_trip_and_leave_older_frames_alone() {
        let mut a = [0u8; MAX_PAYLOAD_LEN];
        let tag = |m: &HostMsg, a: &mut [u8; MAX_PAYLOAD_LEN]| postcard::to_slice(m, a).unwrap()[0];
        assert_eq!(tag(&HostMsg::Stats { seq: 1 }, &mut a), 3);
        assert_eq!(
            tag(
                &HostMsg::EcuFault {
                    seq: 1,
                    fault: EcuFault::Hang
                },
                &mut a
            ),
            5
        );
        assert_eq!(
            tag(
                &HostMsg::RouteMode {
                    seq: 1,
                    config: None
                },
                &mut a
            ),
            6
        );
        let preview = worst_preview();
        let msg = HostMsg::Route { seq: 9, preview };
        assert_eq!(tag(&msg, &mut a), 7);
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).unwrap();
        let got = feed::<HostMsg>(&mut FrameDecoder::new(), &frame[..n]);
        let Some(Ok(HostMsg::Route { seq: 9, preview: p })) = got[0] else {
            panic!("no route frame decoded: {got:?}");
        };
        assert!(p.speed_limit_mps.iter().all(|v| v.is_nan()));
        assert_eq!(p.point_distance_m, preview.point_distance_m);
        assert_eq!((p.point_count, p.halt_count), (u8::MAX, u8::MAX));
        let refused = TargetMsg::Route {
            seq: 9,
            status: RouteStatus::Refused(crate::route::PreviewError {
                field: crate::route::PreviewField::HaltDistance(7),
                rule: crate::route::PreviewRule::OutOfRange,
            }),
            update_count: 1234,
        };
        let n = encode(&refused, &mut frame).unwrap();
        let got = feed::<TargetMsg>(&mut FrameDecoder::new(), &frame[..n]);
        assert_eq!(got[0], Some(Ok(refused)));
        let mode = TargetMsg::RouteMode {
            seq: 3,
            enabled: true,
        };
        let n = encode(&mode, &mut frame).unwrap();
        assert_eq!(
            feed::<TargetMsg>(&mut FrameDecoder::new(), &frame[..n])[0],
            Some(Ok(mode))
        );
    }

    #[test]
    fn schema_fingerprint_is_stable_and_sensitive() {
        assert_eq!(schema_fingerprint(), schema_fingerprint());
        assert_ne!(schema_fingerprint(), 0);
        assert_ne!(schema_fingerprint(), crc32(b""));
    }

    #[test]
    fn crc_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn cobs_known_vectors() {
        // Vectors of the COBS paper / Wikipedia table.
        let cases: [(&[u8], &[u8]); 4] = [
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = [0u8; 16];
            let n = cobs_encode(raw, &mut out).unwrap();
            assert_eq!(&out[..n], enc);
            let mut buf = [0u8; 16];
            buf[..n].copy_from_slice(enc);
            let m = cobs_decode_in_place(&mut buf, n).unwrap();
            assert_eq!(&buf[..m], raw);
        }
        // 254 non-zero bytes: one 0xFF block, then a final code 0x01.
        let raw = [0xAAu8; 254];
        let mut out = [0u8; 300];
        let n = cobs_encode(&raw, &mut out).unwrap();
        assert_eq!(n, 256);
        assert_eq!(out[0], 0xFF);
        assert_eq!(out[255], 0x01);
        let m = cobs_decode_in_place(&mut out, n).unwrap();
        assert_eq!(&out[..m], &raw[..]);
    }

    #[test]
    fn cobs_frame_edges() {
        // An empty input: one code byte.
        let mut out = [0u8; 300];
        assert_eq!(cobs_encode(&[], &mut out), Some(1));
        assert_eq!(out[0], 0x01);
        // All zeros: every zero becomes a code 0x01, plus the final code.
        let n = cobs_encode(&[0u8; 5], &mut out).unwrap();
        assert_eq!(&out[..n], &[0x01u8; 6][..]);
        // A 254-byte run at the end after a zero: 0x01, 0xFF + run, 0x01.
        let mut raw = [0xAAu8; 255];
        raw[0] = 0;
        let n = cobs_encode(&raw, &mut out).unwrap();
        assert_eq!(n, 257);
        assert_eq!((out[0], out[1], out[256]), (0x01, 0xFF, 0x01));
        assert!(out[2..256].iter().all(|&b| b == 0xAA));
        let m = cobs_decode_in_place(&mut out, n).unwrap();
        assert_eq!(&out[..m], &raw[..]);
        // Too small a buffer is refused, not overrun.
        assert_eq!(cobs_encode(&raw, &mut [0u8; 256]), None);
    }

    #[test]
    fn largest_message_fits() {
        let msg = HostMsg::Step {
            seq: u32::MAX,
            inputs: worst_inputs(),
        };
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).unwrap();
        assert!(n <= MAX_FRAME_LEN);
        assert_eq!(frame[n - 1], DELIMITER);
        assert!(frame[..n - 1].iter().all(|&b| b != 0));
        let cfg = HostMsg::Configure {
            seq: u32::MAX,
            params: Params::vt642(),
        };
        assert!(encode(&cfg, &mut frame).unwrap() <= MAX_FRAME_LEN);
        let route = HostMsg::Route {
            seq: u32::MAX,
            preview: worst_preview(),
        };
        assert!(encode(&route, &mut frame).unwrap() <= MAX_FRAME_LEN);
        let mut out = Outputs {
            mode: Mode::Safe,
            ..Outputs::default()
        };
        for u in out.units.iter_mut().take(MAX_UNITS) {
            u.engine_power_w = f32::MAX;
        }
        let reply = TargetMsg::Outputs {
            seq: u32::MAX,
            outputs: out,
            step_count: u32::MAX,
        };
        assert!(encode(&reply, &mut frame).unwrap() <= MAX_FRAME_LEN);
    }

    #[test]
    fn round_trip_and_nan_bits() {
        let msg = HostMsg::Step {
            seq: 3,
            inputs: worst_inputs(),
        };
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).unwrap();
        let mut rx = FrameDecoder::new();
        let got = feed::<HostMsg>(&mut rx, &frame[..n]);
        let Some(Ok(HostMsg::Step { seq, inputs })) = got[0] else {
            panic!("no step decoded: {got:?}");
        };
        assert_eq!(seq, 3);
        assert!(inputs.vehicle_speed_mps.is_nan());
        assert_eq!(inputs.traction_power_request_w, f32::MIN);
        assert_eq!(inputs.batteries[3].soc, f32::INFINITY);
        assert!(!rx.in_frame());
    }

    #[test]
    fn every_single_bit_flip_is_rejected() {
        let msg = HostMsg::Calibrate {
            seq: 0x0102_0304,
            iterations: 1000,
        };
        let mut frame = [0u8; MAX_FRAME_LEN];
        let n = encode(&msg, &mut frame).unwrap();
        for i in 0..n - 1 {
            for bit in 0..8 {
                let mut bad = frame;
                bad[i] ^= 1 << bit;
                let mut rx = FrameDecoder::new();
                // A flip may create a zero (splitting the frame) or remove none;
                // whatever comes out must be an error, never a message.
                let mut bytes = [0u8; MAX_FRAME_LEN + 1];
                bytes[..n].copy_from_slice(&bad[..n]);
                for r in feed::<HostMsg>(&mut rx, &bytes[..n]).into_iter().flatten() {
                    assert!(r.is_err(), "flip {i}/{bit} accepted: {r:?}");
                }
            }
        }
    }

    #[test]
    fn truncated_oversized_and_garbage() {
        let mut frame = [0u8; MAX_FRAME_LEN];
        encode(&HostMsg::Stats { seq: 1 }, &mut frame).unwrap();
        let mut rx = FrameDecoder::new();
        // Truncated: the first two bytes, then a delimiter.
        let got = feed::<HostMsg>(&mut rx, &[frame[0], frame[1], 0]);
        assert!(matches!(
            got[0],
            Some(Err(LinkError::Truncated | LinkError::Cobs))
        ));
        // Cut in the middle of a longer frame: CRC or COBS fails.
        let n2 = encode(
            &HostMsg::Step {
                seq: 1,
                inputs: worst_inputs(),
            },
            &mut frame,
        )
        .unwrap();
        let mut cut = [0u8; MAX_FRAME_LEN];
        cut[..n2 / 2].copy_from_slice(&frame[..n2 / 2]);
        cut[n2 / 2] = 0;
        let got = feed::<HostMsg>(&mut rx, &cut[..=n2 / 2]);
        assert!(matches!(
            got[0],
            Some(Err(LinkError::Crc | LinkError::Cobs))
        ));
        // Oversized: MAX_FRAME_LEN non-zero bytes, then a delimiter.
        let big = [0x55u8; MAX_FRAME_LEN + 1];
        let got = feed::<HostMsg>(&mut rx, &big);
        assert!(got[0].is_none());
        let got = feed::<HostMsg>(&mut rx, &[0]);
        assert_eq!(got[0], Some(Err(LinkError::Oversized)));
        // Valid CRC over bytes that are no message: unknown enum tag 9.
        let body = [9u8, 0, 0, 0, 0];
        let crc = crc32(&body).to_le_bytes();
        let mut raw = [0u8; 9];
        raw[..5].copy_from_slice(&body);
        raw[5..].copy_from_slice(&crc);
        let mut enc = [0u8; 16];
        let m = cobs_encode(&raw, &mut enc).unwrap();
        enc[m] = 0;
        let got = feed::<HostMsg>(&mut rx, &enc[..=m]);
        assert_eq!(got[0], Some(Err(LinkError::Decode)));
        // Empty frames are ignored; the decoder still works afterwards.
        let n = encode(&HostMsg::Stats { seq: 2 }, &mut frame).unwrap();
        let mut bytes = [0u8; 64];
        bytes[2..2 + n].copy_from_slice(&frame[..n]);
        let got = feed::<HostMsg>(&mut rx, &bytes[..2 + n]);
        assert_eq!(got[0], Some(Ok(HostMsg::Stats { seq: 2 })));
        assert!(got[1].is_none());
    }

    #[test]
    fn safe_outputs_command_no_power() {
        let mut last = Outputs::default();
        for (i, u) in last.units.iter_mut().enumerate() {
            u.engine_power_w = 1.0e5;
            u.mg_power_w = -5.0e4;
            u.clutch_closed = true;
            u.gear_request = i as u8 + 1;
        }
        last.friction_brake_power_w = 1.0;
        let safe = link_safe_outputs(&last);
        assert_eq!(safe.mode, Mode::Safe);
        assert!(safe.faults.contains(FaultFlags::LINK_TIMEOUT));
        assert!(safe.faults.contains(FaultFlags::SAFE_MODE));
        for (i, u) in safe.units.iter().enumerate() {
            assert_eq!(u.engine_power_w, 0.0);
            assert_eq!(u.mg_power_w, 0.0);
            assert!(u.engine_on && !u.clutch_closed);
            assert_eq!(usize::from(u.gear_request), i + 1);
        }
        assert_eq!(safe.propelling_demand_w, 0.0);
    }

    #[test]
    fn counters_count_each_kind() {
        let mut c = LinkCounters::default();
        for e in [
            LinkError::Cobs,
            LinkError::Truncated,
            LinkError::Crc,
            LinkError::Decode,
            LinkError::Oversized,
            LinkError::OutOfSequence,
            LinkError::Crc,
        ] {
            c.count(e);
        }
        assert_eq!(c.rejected(), 7);
        assert_eq!(c.crc, 2);
        assert_eq!(c.accepted, 0);
    }

    /// `Hello(Hello)` and `Stats { seq, stats: FirmwareStats }` encode to the
    /// bytes of the flat struct variants they replaced (postcard writes the
    /// variant index, then the fields in order, with no framing for a nested
    /// struct), so firmware and host of either form understand each other.
    #[test]
    fn named_payloads_keep_the_flat_variant_bytes() {
        #[derive(Serialize)]
        #[allow(dead_code)]
        enum Flat {
            Hello {
                version: u16,
                schema: u32,
                candidates: u16,
                counter: StepCounter,
                link_timeout_ms: u32,
                boot: BootInfo,
            },
            Outputs,
            Error,
            Timeout,
            Stats {
                seq: u32,
                counters: LinkCounters,
                steps: u32,
                step_count_max: u32,
                stack_high_water_bytes: u32,
                stack_painted_bytes: u32,
                retain_count_max: u32,
            },
        }
        let hello = Hello {
            version: PROTOCOL_VERSION,
            schema: 0xDEAD_BEEF,
            candidates: 64,
            counter: StepCounter::QemuInstructions {
                instructions_per_tick: 40,
            },
            link_timeout_ms: 250,
            boot: BootInfo {
                cause: ResetCause::Watchdog,
                resets: 2,
                refused: Some(crate::learnt::LearntError::Crc),
                images_refused: 1,
                watchdog_timeout_ms: 1342,
            },
        };
        let flat = Flat::Hello {
            version: hello.version,
            schema: hello.schema,
            candidates: hello.candidates,
            counter: hello.counter,
            link_timeout_ms: hello.link_timeout_ms,
            boot: hello.boot,
        };
        let (mut a, mut b) = ([0u8; MAX_PAYLOAD_LEN], [0u8; MAX_PAYLOAD_LEN]);
        let new = postcard::to_slice(&TargetMsg::Hello(hello), &mut a).unwrap();
        let old = postcard::to_slice(&flat, &mut b).unwrap();
        assert_eq!(new, old);
        assert_eq!(new[0], 0, "Hello is variant 0");

        let mut counters = LinkCounters {
            accepted: 1_000_000,
            ..LinkCounters::default()
        };
        counters.count(LinkError::Crc);
        counters.timeouts = 3;
        let stats = FirmwareStats {
            counters,
            steps: 406_000,
            step_count_max: 9_600,
            stack_high_water_bytes: 4_188,
            stack_painted_bytes: 16_384,
            retain_count_max: 160,
        };
        let flat = Flat::Stats {
            seq: 77_777,
            counters,
            steps: stats.steps,
            step_count_max: stats.step_count_max,
            stack_high_water_bytes: stats.stack_high_water_bytes,
            stack_painted_bytes: stats.stack_painted_bytes,
            retain_count_max: stats.retain_count_max,
        };
        let new = postcard::to_slice(&TargetMsg::Stats { seq: 77_777, stats }, &mut a).unwrap();
        let old = postcard::to_slice(&flat, &mut b).unwrap();
        assert_eq!(new, old);
        assert_eq!(new[0], 4, "Stats is variant 4");
        let back: TargetMsg = postcard::from_bytes(old).unwrap();
        assert_eq!(back, TargetMsg::Stats { seq: 77_777, stats });
    }
}
