//! Stack high-water mark by painting (DESIGN §8): at boot the part of the
//! stack below the current stack pointer is filled with a pattern; the deepest
//! word no longer holding it is the deepest stack use since boot.
//!
//! Only [`PAINT_BYTES`] below the initial stack pointer are painted (twice the
//! DESIGN §9 budget of 8 KiB), so a high-water mark equal to it reads "at least".

use core::ptr::{addr_of, read_volatile, write_volatile};

/// Bytes of stack painted below the initial stack pointer.
pub const PAINT_BYTES: u32 = 16 * 1024;
/// The paint.
const PATTERN: u32 = 0xA5C3_5A3C;
/// Bytes left unpainted just below the painter's own frame.
const GUARD_BYTES: u32 = 256;

extern "C" {
    static _stack_start: u32;
    static __euninit: u32;
}

fn top() -> u32 {
    // Linker symbols of cortex-m-rt's link.x; only their address is used.
    addr_of!(_stack_start) as u32
}

fn bottom() -> u32 {
    let euninit = addr_of!(__euninit) as u32;
    top().saturating_sub(PAINT_BYTES).max((euninit + 3) & !3)
}

/// Paints the stack from [`PAINT_BYTES`] below its top up to just below the
/// caller's frame. Call once, first thing in `main`.
#[inline(never)]
pub fn paint() {
    let sp: u32;
    // SAFETY: reads the stack pointer only.
    unsafe { core::arch::asm!("mov {}, sp", out(reg) sp, options(nomem, nostack)) };
    let end = sp.saturating_sub(GUARD_BYTES) & !3;
    let mut a = bottom();
    while a < end {
        // SAFETY: unused stack memory between the end of .bss and the live
        // frames; nothing else owns it.
        unsafe { write_volatile(a as *mut u32, PATTERN) };
        a += 4;
    }
}

/// `(high-water mark, painted bytes)`: the deepest stack use since boot, bytes
/// below the top of the stack, and the size of the region that was painted.
pub fn high_water() -> (u32, u32) {
    let (top, bottom) = (top(), bottom());
    let mut a = bottom;
    // SAFETY: reads inside the painted region only.
    while a < top && unsafe { read_volatile(a as *const u32) } == PATTERN {
        a += 4;
    }
    (top - a, top - bottom)
}
