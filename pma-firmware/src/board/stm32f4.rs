//! NUCLEO-F446RE: STM32F446RE (Cortex-M4F, single-precision FPU, 512 KiB
//! flash, 128 KiB SRAM) with an on-board ST-LINK/V2-1 probe.
//!
//! Why this board: it is the cheapest widely available Cortex-M4F board whose
//! on-board probe both flashes with probe-rs and carries the host link on its
//! USB virtual COM port (USART2, PA2/PA3), so one USB cable is the whole
//! processor-in-the-loop setup. The core is the same ARMv7E-M + FPv4-SP as the
//! QEMU model, so the instruction stream of `step` is the one measured there.
//! (An NXP S32K144 is the more automotive-grade choice, but it needs a flash
//! configuration field at 0x400, a watchdog that starts enabled, and an
//! OpenSDA/J-Link probe setup; the port would be a third module like this one.)
//!
//! The peripherals go through the board's HAL, `stm32f4xx-hal` (embedded-hal
//! 1.0), and the no-panic link proof holds with it:
//!
//! * Clock: the 16 MHz HSI after reset, as the HAL's `Rcc` describes it
//!   without `freeze` (no PLL: zero flash wait states, so the cycle counts are
//!   those of the core alone; at 180 MHz the ART accelerator hides most of the
//!   5 wait states). `Rcc::freeze` is not called: it asserts on the requested
//!   frequencies, and nothing here needs another clock.
//! * USART2 at 115 200 Bd, polled: the HAL's `Serial::new`, whose invalid
//!   configuration is a `Result` (handled: the core parks), behind [`Usart2`],
//!   the adapter from the HAL's serial traits to the firmware's embedded-io
//!   0.7. The HAL's own embedded-io (0.6) covers only writing, and its `write`
//!   returns `Ok(0)` while the transmit register is busy, which `write_all`
//!   of either embedded-io version answers with a panic; the adapter uses the
//!   HAL's embedded-hal-nb `Read`/`Write` (one word, `WouldBlock` while busy)
//!   and its `RxISR::is_rx_not_empty` instead.
//! * Step counter: DWT CYCCNT (32-bit core cycles, `cortex-m`).
//! * Watchdog: the HAL's `IndependentWatchdog` on the LSI (≈ 32 kHz, 17–47 kHz
//!   over temperature, datasheet), started with 1000 ms: prescaler /256 and
//!   reload 124, so ≈ 1 s, at most 1.9 s. Its reset leaves SRAM as it was, so
//!   the retained image survives; the reset cause is not marked (RCC_CSR
//!   would tell it).
//! * defmt ([`crate::logger`]): an RTT up channel (`_SEGGER_RTT`, read by probe-rs).
//!
//! This board cannot be run in this repository's CI; it is built there
//! (`cargo xtask firmware`, with the no-panic proof).

use super::Board;
use cortex_m::peripheral::DWT;
use embedded_io::ErrorKind;
use pma_core::wire::StepCounter;
use stm32f4xx_hal::prelude::*;
use stm32f4xx_hal::serial::{self, RxISR, Serial};
use stm32f4xx_hal::watchdog::IndependentWatchdog;
use stm32f4xx_hal::{block, pac};

/// Core clock after reset (HSI), Hz.
pub const CORE_HZ: u32 = 16_000_000;

/// Baud rate of the host link on USART2.
pub const BAUD: u32 = 115_200;

/// The watchdog period asked of the HAL at the nominal 32 kHz LSI, ms.
const WATCHDOG_PERIOD_MS: u32 = 1000;

/// USART2 (PA2 TX, PA3 RX, the ST-LINK virtual COM port), polled, as an
/// embedded-io 0.7 port over the HAL's embedded-hal-nb serial.
pub struct Usart2(Serial<pac::USART2>);

/// An error of the HAL's serial as the embedded-io error. Only receiving
/// fails (overrun, framing, parity, noise): the byte is lost, and the link
/// rejects its frame; writing only ever waits.
fn serial_error(_: serial::Error) -> ErrorKind {
    ErrorKind::InvalidData
}

impl Usart2 {
    /// Enables GPIOA and USART2 and sets PA2/PA3 to alternate function 7.
    /// Parks the core if the HAL refuses the configuration, which it cannot
    /// for [`BAUD`] from [`CORE_HZ`] (16 MHz / 16 ≥ 115 200 Bd).
    fn open(rcc: pac::RCC, gpioa: pac::GPIOA, usart2: pac::USART2) -> Self {
        let mut rcc = rcc.constrain();
        let gpioa = gpioa.split(&mut rcc);
        match usart2.serial((gpioa.pa2, gpioa.pa3), BAUD.bps(), &mut rcc) {
            Ok(serial) => Self(serial),
            Err(serial::config::InvalidConfig) => park(),
        }
    }
}

impl embedded_io::ErrorType for Usart2 {
    type Error = ErrorKind;
}

impl embedded_io::ReadReady for Usart2 {
    fn read_ready(&mut self) -> Result<bool, ErrorKind> {
        // An error flag comes with RXNE set; `read` then clears it and
        // reports the error.
        Ok(self.0.is_rx_not_empty())
    }
}

impl embedded_io::Read for Usart2 {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, ErrorKind> {
        let Some(first) = buf.first_mut() else {
            return Ok(0);
        };
        *first = block!(self.0.read()).map_err(serial_error)?;
        Ok(1)
    }
}

impl embedded_io::Write for Usart2 {
    fn write(&mut self, buf: &[u8]) -> Result<usize, ErrorKind> {
        for &b in buf {
            block!(self.0.write(b)).map_err(serial_error)?;
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), ErrorKind> {
        block!(self.0.flush()).map_err(serial_error)
    }
}

/// The NUCLEO-F446RE board.
pub struct Nucleo {
    uart: Usart2,
    watchdog: IndependentWatchdog,
    _dwt: DWT,
}

impl Nucleo {
    /// Takes the peripherals, starts CYCCNT, GPIOA and USART2.
    pub fn init(p: cortex_m::Peripherals) -> Self {
        let mut dcb = p.DCB;
        let mut dwt = p.DWT;
        dcb.enable_trace();
        dwt.enable_cycle_counter();
        let Some(dp) = pac::Peripherals::take() else {
            // Only `init` takes them, once; this arm is never reached.
            park()
        };
        Self {
            uart: Usart2::open(dp.RCC, dp.GPIOA, dp.USART2),
            watchdog: IndependentWatchdog::new(dp.IWDG),
            _dwt: dwt,
        }
    }
}

/// Parks the core (the board cannot be brought up).
fn park() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

impl Board for Nucleo {
    type Serial = Usart2;
    const COUNTER: StepCounter = StepCounter::CpuCycles { core_hz: CORE_HZ };
    const TICK_HZ: u32 = CORE_HZ;
    const COUNTER_MASK: u32 = u32::MAX;
    /// (124 + 1) · 256 / 17 kHz (the slowest LSI of the datasheet) = 1882 ms.
    const WATCHDOG_TIMEOUT_MS: u32 = 1900;

    fn watchdog_start(&mut self) {
        self.watchdog.start(WATCHDOG_PERIOD_MS.millis());
    }

    #[inline(always)]
    fn watchdog_feed(&mut self) {
        self.watchdog.feed();
    }

    fn serial(&mut self) -> &mut Usart2 {
        &mut self.uart
    }

    #[inline(always)]
    fn now(&mut self) -> u32 {
        DWT::cycle_count()
    }

    fn exit(&mut self, _success: bool) -> ! {
        park()
    }

    fn log_bytes(bytes: &[u8]) {
        rtt::write_bytes(bytes);
    }

    /// Opens USART2 again on stolen peripherals: GPIOA and USART2 are reset
    /// and set up as in [`Nucleo::init`] (a byte in flight is lost; the
    /// panic frame starts with a delimiter).
    unsafe fn steal_serial() -> Usart2 {
        // SAFETY: the caller guarantees the owner of the first handle never
        // runs again.
        let dp = unsafe { pac::Peripherals::steal() };
        Usart2::open(dp.RCC, dp.GPIOA, dp.USART2)
    }
}

/// The defmt logger's sink ([`crate::logger`]): a SEGGER RTT up channel
/// (probe-rs reads `_SEGGER_RTT`), written without panic paths. When the
/// buffer is full, bytes are dropped (the host is not attached or too slow).
mod rtt {
    use core::sync::atomic::{AtomicUsize, Ordering};

    const BUF_LEN: usize = 1024;

    #[repr(C)]
    struct UpBuffer {
        name: *const u8,
        buf: *mut u8,
        size: usize,
        write: AtomicUsize,
        read: AtomicUsize,
        flags: usize,
    }

    #[repr(C)]
    struct ControlBlock {
        id: [u8; 16],
        max_up: usize,
        max_down: usize,
        up: UpBuffer,
    }

    // SAFETY: only written by this module inside a critical section; the probe
    // reads it concurrently as RTT specifies.
    unsafe impl Sync for ControlBlock {}

    static mut BUFFER: [u8; BUF_LEN] = [0; BUF_LEN];

    #[no_mangle]
    #[used]
    static mut _SEGGER_RTT: ControlBlock = ControlBlock {
        id: *b"SEGGER RTT\0\0\0\0\0\0",
        max_up: 1,
        max_down: 0,
        up: UpBuffer {
            name: c"defmt".as_ptr().cast(),
            buf: core::ptr::null_mut(),
            size: BUF_LEN,
            write: AtomicUsize::new(0),
            read: AtomicUsize::new(0),
            flags: 0, // no-block-skip
        },
    };

    /// Appends `bytes` to the up buffer. Only called inside the logger's
    /// critical section.
    pub(super) fn write_bytes(bytes: &[u8]) {
        // SAFETY: inside the logger's critical section.
        let cb = unsafe { &mut *core::ptr::addr_of_mut!(_SEGGER_RTT) };
        if cb.up.buf.is_null() {
            cb.up.buf = core::ptr::addr_of_mut!(BUFFER) as *mut u8;
        }
        let mut w = cb.up.write.load(Ordering::Relaxed) % BUF_LEN;
        let r = cb.up.read.load(Ordering::Relaxed) % BUF_LEN;
        for &b in bytes {
            let next = (w + 1) % BUF_LEN;
            if next == r {
                break;
            }
            // SAFETY: `w < BUF_LEN`, the buffer is ours.
            unsafe { cb.up.buf.add(w).write_volatile(b) };
            w = next;
        }
        cb.up.write.store(w, Ordering::Release);
    }
}
