//! Board glue: what the link and the controller need from a board, behind
//! embedded-io traits, so another board is a new module, not a new firmware.
//!
//! * [`mps2`]: QEMU `mps2-an386` (CMSDK UART0 or the [`lan9118`] Ethernet
//!   controller for the host link, SysTick counting instructions
//!   under `-icount shift=0`, defmt over semihosting).
//! * [`stm32f4`]: NUCLEO-F446RE (USART2 on the ST-LINK virtual COM port,
//!   DWT CYCCNT, defmt over RTT, the IWDG watchdog).

use embedded_io::{Read, ReadReady, Write};
use pma_core::wire::StepCounter;

#[cfg(feature = "board-mps2")]
pub mod lan9118;
#[cfg(feature = "board-mps2")]
pub mod mps2;
#[cfg(feature = "board-mps2")]
pub use mps2::Mps2 as Selected;

#[cfg(feature = "board-stm32f4")]
pub mod stm32f4;
#[cfg(feature = "board-stm32f4")]
pub use stm32f4::Nucleo as Selected;

/// What the firmware needs from a board.
pub trait Board {
    /// The serial port of the host link.
    type Serial: Read + ReadReady + Write;

    /// What [`Board::now`] counts, reported to the host in the hello frame.
    const COUNTER: StepCounter;
    /// Counter ticks per second (virtual time under QEMU).
    const TICK_HZ: u32;
    /// Mask of the counter's valid bits: [`Board::now`] wraps at `MASK + 1`.
    const COUNTER_MASK: u32;

    /// Longest time without [`Board::watchdog_feed`] after which the
    /// watchdog resets the core, ms (virtual time under QEMU).
    const WATCHDOG_TIMEOUT_MS: u32;

    /// The serial port of the host link.
    fn serial(&mut self) -> &mut Self::Serial;

    /// Starts the independent watchdog: from now on the core resets unless
    /// [`Board::watchdog_feed`] is called at least every
    /// [`Board::WATCHDOG_TIMEOUT_MS`]. It marks the reset cause in the
    /// retained RAM ([`crate::retained::mark_reset`]) where it can.
    fn watchdog_start(&mut self);

    /// Feeds the watchdog.
    fn watchdog_feed(&mut self);

    /// A free-running up-counter, wrapping at [`Board::COUNTER_MASK`]` + 1`.
    fn now(&mut self) -> u32;

    /// Ends the program (QEMU: semihosting exit with this status; hardware:
    /// parks the core).
    fn exit(&mut self, success: bool) -> !;

    /// Where the bytes of the defmt logger ([`crate::logger`]) go. Only
    /// called inside the logger's critical section; must not panic.
    fn log_bytes(bytes: &[u8]);

    /// A second handle on the serial port, for the panic handler only (debug
    /// builds). It bypasses the ownership of [`Board::serial`].
    ///
    /// # Safety
    /// Only call it when the owner of the first handle will never run again.
    unsafe fn steal_serial() -> Self::Serial;

    /// Called between polls of an idle link. Under QEMU, polling a device
    /// register in a tight loop starves QEMU's I/O thread (every MMIO access
    /// takes its big lock), so the mps2 board spins on registers only for a
    /// while; real boards return at once.
    fn idle() {}

    /// Ticks elapsed from `start` to `end`, taking one wrap into account.
    fn elapsed(start: u32, end: u32) -> u32 {
        end.wrapping_sub(start) & Self::COUNTER_MASK
    }
}
