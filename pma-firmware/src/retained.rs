//! The retained RAM: the learnt state of the controller
//! ([`pma_core::learnt`], its image `pma_core::wire::retained`) and the reset record, in a `.uninit` (NOLOAD)
//! section that neither the loader nor cortex-m-rt's start-up code writes,
//! so it survives a system reset (SYSRESETREQ, the watchdog).
//!
//! * The learnt-state image carries a magic word, a version and the link's
//!   CRC-32; a corrupted image is detected, counted and never used.
//! * The reset cause, the reset count and the count of refused images are
//!   kept each with its bitwise complement: a pair that does not match (RAM
//!   at power-on) reads as "power-on, no resets".
//!
//! Written after every step (see [`crate::link`]): a reset loses nothing of
//! what the controller learnt.

use core::mem::MaybeUninit;
use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
use pma_core::learnt::{LearntError, LearntState};
use pma_core::wire::retained::{decode_image, encode_image, IMAGE_LEN};
use pma_core::wire::ResetCause;

const WORDS: usize = IMAGE_LEN / 4;

#[repr(C)]
struct Retained {
    image: [u32; WORDS],
    /// cause, !cause, resets, !resets, refused, !refused.
    record: [u32; 6],
}

#[link_section = ".uninit.pma_retained"]
static mut RETAINED: MaybeUninit<Retained> = MaybeUninit::uninit();

fn word_ptr(i: usize) -> *mut u32 {
    let base = addr_of_mut!(RETAINED) as *mut u32;
    // In bounds: callers pass `i < WORDS + 6` (the struct is that many words).
    base.wrapping_add(i)
}

fn read_word(i: usize) -> u32 {
    // SAFETY: an aligned word of RETAINED; volatile because the start-up
    // code never initialised it (any bit pattern is a valid u32).
    unsafe { read_volatile(word_ptr(i)) }
}

fn write_word(i: usize, v: u32) {
    // SAFETY: an aligned word of RETAINED; single-threaded use (the watchdog
    // exception only writes the cause, then resets).
    unsafe { write_volatile(word_ptr(i), v) }
}

fn read_pair(k: usize) -> Option<u32> {
    let (v, c) = (read_word(WORDS + 2 * k), read_word(WORDS + 2 * k + 1));
    (v == !c).then_some(v)
}

fn write_pair(k: usize, v: u32) {
    write_word(WORDS + 2 * k, v);
    write_word(WORDS + 2 * k + 1, !v);
}

const CAUSE: usize = 0;
const RESETS: usize = 1;
const REFUSED: usize = 2;
const CAUSE_NONE: u32 = 0;
const CAUSE_SOFTWARE: u32 = 1;
const CAUSE_WATCHDOG: u32 = 2;

/// What the boot found in the retained RAM.
pub struct Boot {
    /// Why the core started.
    pub cause: ResetCause,
    /// Resets since power-on.
    pub resets: u32,
    /// Refused images since power-on (this boot's included).
    pub images_refused: u32,
    /// The learnt state, or why there is none.
    pub learnt: Result<LearntState, LearntError>,
}

/// Reads (and counts) the retained RAM at boot; clears the reset cause.
pub fn boot() -> Boot {
    let cause = match read_pair(CAUSE) {
        Some(CAUSE_SOFTWARE) => ResetCause::Software,
        Some(CAUSE_WATCHDOG) => ResetCause::Watchdog,
        _ => ResetCause::PowerOn,
    };
    let (mut resets, mut refused) = match cause {
        ResetCause::PowerOn => (0, 0),
        _ => (
            read_pair(RESETS).unwrap_or(0),
            read_pair(REFUSED).unwrap_or(0),
        ),
    };
    if cause != ResetCause::PowerOn {
        resets = resets.wrapping_add(1);
    }
    let mut bytes = [0u8; IMAGE_LEN];
    for (i, chunk) in bytes.chunks_exact_mut(4).enumerate() {
        chunk.copy_from_slice(&read_word(i).to_le_bytes());
    }
    let learnt = decode_image(&bytes);
    if matches!(learnt, Err(e) if e != LearntError::Absent) {
        refused = refused.wrapping_add(1);
    }
    write_pair(CAUSE, CAUSE_NONE);
    write_pair(RESETS, resets);
    write_pair(REFUSED, refused);
    Boot {
        cause,
        resets,
        images_refused: refused,
        learnt,
    }
}

/// Counts an image that decoded but whose values the controller refused.
pub fn count_refused() {
    let n = read_pair(REFUSED).unwrap_or(0).wrapping_add(1);
    write_pair(REFUSED, n);
}

/// Writes the learnt-state image.
pub fn store(s: &LearntState) {
    let bytes = encode_image(s);
    for (i, chunk) in bytes.chunks_exact(4).enumerate().take(WORDS) {
        write_word(
            i,
            u32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]),
        );
    }
}

/// Flips one bit of the stored image (fault injection: the next boot must
/// refuse it).
pub fn corrupt() {
    write_word(2, read_word(2) ^ 0x0000_0100);
}

/// Records why the core is about to reset (read by the next [`boot`]).
pub fn mark_reset(watchdog: bool) {
    write_pair(
        CAUSE,
        if watchdog {
            CAUSE_WATCHDOG
        } else {
            CAUSE_SOFTWARE
        },
    );
}

/// Address of the retained block (for the logs).
pub fn address() -> u32 {
    addr_of!(RETAINED) as u32
}
