//! QEMU `mps2-an386`: Arm MPS2 FPGA image AN386, a Cortex-M4 with FPU (DESIGN §8).
//!
//! * UART0: CMSDK APB UART at `0x4000_4000` (DATA `+0x00`, STATE `+0x04` bit 0
//!   TX full / bit 1 RX full, CTRL `+0x08` bit 0 TX enable / bit 1 RX enable,
//!   BAUDDIV `+0x10`, at least 16).
//! * Step counter: SysTick on the 25 MHz core clock, reload `0xFF_FFFF`, read as
//!   an up-counter. Under `-icount shift=0` virtual time advances 1 ns per
//!   instruction, so one tick is 40 instructions (checked by the calibration
//!   frame, see `tests/tests/pil_link.rs`).
//! * Host link: UART0, or the LAN9118 Ethernet controller ([`super::lan9118`])
//!   when QEMU connects a network backend to it. [`HostLink`] serves both;
//!   the first byte that arrives picks the pipe for the rest of the session
//!   (until then, what the firmware sends goes out on both). QEMU with UART0
//!   only: `-nic none`; with the network only: `-serial null`.
//! * Watchdog: the SysTick exception, once per counter wrap (2^24 ticks,
//!   671 ms of virtual time). The link loop feeds it; a wrap that finds it
//!   not fed since the previous wrap marks the reset cause in the retained
//!   RAM and resets the core (SYSRESETREQ): a hang is reset after 0.67 to
//!   1.34 s. The step itself runs with interrupts masked so that its count
//!   holds no exception entry.
//! * defmt ([`crate::logger`]): over semihosting `SYS_WRITE` to the
//!   host's stdout (QEMU `-semihosting-config enable=on,target=native`).

use super::lan9118::{Lan9118, LAN9118_BASE};
use super::Board;
use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};
use core::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::exception;
use pma_core::wire::StepCounter;

/// Core (and SysTick, UART) clock of the AN386 image, Hz.
pub const CORE_HZ: u32 = 25_000_000;
/// Virtual nanoseconds per instruction with `-icount shift=0`.
pub const NS_PER_INSTRUCTION: u32 = 1;
/// Instructions per SysTick tick under `-icount shift=0`.
pub const INSTRUCTIONS_PER_TICK: u32 = 1_000_000_000 / CORE_HZ / NS_PER_INSTRUCTION;

const UART0_BASE: usize = 0x4000_4000;
const DATA: usize = 0x00;
const STATE: usize = 0x04;
const CTRL: usize = 0x08;
const BAUDDIV: usize = 0x10;
const STATE_TX_FULL: u32 = 1 << 0;
const STATE_RX_FULL: u32 = 1 << 1;
const CTRL_TX_EN: u32 = 1 << 0;
const CTRL_RX_EN: u32 = 1 << 1;
/// 115 200 Bd at 25 MHz (QEMU does not pace the UART; real FPGA boards would).
const BAUD_DIVISOR: u32 = CORE_HZ / 115_200;

/// Iterations of the idle spin between polls of the UART (2 instructions
/// each: 10,000 instructions, 10 µs of virtual time under `-icount shift=0`).
/// Every poll takes QEMU's big lock, which QEMU's I/O thread needs for each
/// byte it moves into the one-byte receive register: with a spin of 500,
/// one short-line run on the loaded machine saw 6 link timeouts; with 5000
/// none were seen.
const IDLE_SPIN_UART: u32 = 5000;
/// Iterations of the idle spin between polls of the Ethernet controller (or
/// of both pipes before one is chosen): 1,000 instructions. One poll per
/// packet is all QEMU's I/O thread needs, so a short spin only cuts latency.
const IDLE_SPIN_ETHERNET: u32 = 500;

/// The CMSDK APB UART, polled.
pub struct CmsdkUart {
    base: usize,
}

impl CmsdkUart {
    /// # Safety
    /// `base` must be the base address of a CMSDK APB UART, and only one handle
    /// may use it at a time.
    const unsafe fn at(base: usize) -> Self {
        Self { base }
    }
    fn reg(&self, offset: usize) -> *mut u32 {
        (self.base + offset) as *mut u32
    }
    fn read_reg(&self, offset: usize) -> u32 {
        // SAFETY: a device register of the UART this handle owns.
        unsafe { read_volatile(self.reg(offset)) }
    }
    fn write_reg(&mut self, offset: usize, value: u32) {
        // SAFETY: a device register of the UART this handle owns.
        unsafe { write_volatile(self.reg(offset), value) }
    }
    fn init(&mut self) {
        self.write_reg(BAUDDIV, BAUD_DIVISOR);
        self.write_reg(CTRL, CTRL_TX_EN | CTRL_RX_EN);
    }
    fn rx_full(&self) -> bool {
        self.read_reg(STATE) & STATE_RX_FULL != 0
    }
}

impl embedded_io::ErrorType for CmsdkUart {
    type Error = Infallible;
}

impl embedded_io::ReadReady for CmsdkUart {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(self.rx_full())
    }
}

impl embedded_io::Read for CmsdkUart {
    /// Blocks until one byte is there, then returns all bytes available now.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        while !self.rx_full() {}
        let mut n = 0;
        while n < buf.len() && self.rx_full() {
            buf[n] = self.read_reg(DATA) as u8;
            n += 1;
        }
        Ok(n)
    }
}

impl embedded_io::Write for CmsdkUart {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        for &b in buf {
            while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
            self.write_reg(DATA, u32::from(b));
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        while self.read_reg(STATE) & STATE_TX_FULL != 0 {}
        Ok(())
    }
}

/// Which pipe the host link uses (0: not chosen yet, 1: UART0, 2: LAN9118).
/// A static, so that the debug panic handler's handle answers on it too.
static ACTIVE: AtomicU8 = AtomicU8::new(NOT_CHOSEN);
const NOT_CHOSEN: u8 = 0;
const UART: u8 = 1;
const ETHERNET: u8 = 2;

/// The host link of the mps2 board: UART0 or the LAN9118 (see the module
/// documentation), behind the same embedded-io traits.
pub struct HostLink {
    uart: CmsdkUart,
    eth: Lan9118,
}

impl HostLink {
    /// Which pipe the link uses; chooses one when bytes arrive first on it.
    fn active(&mut self) -> u8 {
        match ACTIVE.load(Ordering::Relaxed) {
            NOT_CHOSEN => {
                let chosen = if self.uart.rx_full() {
                    UART
                } else if self.eth.rx_ready() {
                    ETHERNET
                } else {
                    NOT_CHOSEN
                };
                if chosen != NOT_CHOSEN {
                    ACTIVE.store(chosen, Ordering::Relaxed);
                    defmt::info!(
                        "host link on {}",
                        if chosen == UART { "UART0" } else { "LAN9118" }
                    );
                }
                chosen
            }
            a => a,
        }
    }
}

impl embedded_io::ErrorType for HostLink {
    type Error = Infallible;
}

impl embedded_io::ReadReady for HostLink {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(match self.active() {
            UART => self.uart.rx_full(),
            ETHERNET => self.eth.rx_ready(),
            _ => false,
        })
    }
}

impl embedded_io::Read for HostLink {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        loop {
            match self.active() {
                UART => return self.uart.read(buf),
                ETHERNET => return self.eth.read(buf),
                _ => {}
            }
        }
    }
}

impl embedded_io::Write for HostLink {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        match ACTIVE.load(Ordering::Relaxed) {
            UART => self.uart.write(buf),
            ETHERNET => self.eth.write(buf),
            _ => {
                let _ = self.uart.write(buf);
                self.eth.write(buf)
            }
        }
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        match ACTIVE.load(Ordering::Relaxed) {
            UART => self.uart.flush(),
            ETHERNET => self.eth.flush(),
            _ => {
                let _ = self.uart.flush();
                self.eth.flush()
            }
        }
    }
}

/// Fed by the link loop, cleared by each SysTick wrap.
static WATCHDOG_FED: AtomicBool = AtomicBool::new(false);

/// The SysTick watchdog (module documentation): only enabled by
/// [`Board::watchdog_start`].
#[exception]
fn SysTick() {
    if !WATCHDOG_FED.swap(false, Ordering::Relaxed) {
        crate::retained::mark_reset(true);
        cortex_m::peripheral::SCB::sys_reset();
    }
}

/// The mps2-an386 board.
pub struct Mps2 {
    link: HostLink,
    syst: SYST,
}

impl Mps2 {
    /// Takes the peripherals, starts SysTick and UART0.
    pub fn init(p: cortex_m::Peripherals) -> Self {
        let mut syst = p.SYST;
        syst.disable_interrupt();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        // SAFETY: UART0 of the AN386 image; this is its only handle.
        let mut uart = unsafe { CmsdkUart::at(UART0_BASE) };
        uart.init();
        // SAFETY: the LAN9118 of the AN386 image; this is its only handle.
        let mut eth = unsafe { Lan9118::at(LAN9118_BASE) };
        eth.init();
        Self {
            link: HostLink { uart, eth },
            syst,
        }
    }
}

impl Board for Mps2 {
    type Serial = HostLink;
    const COUNTER: StepCounter = StepCounter::QemuInstructions {
        instructions_per_tick: INSTRUCTIONS_PER_TICK,
    };
    const TICK_HZ: u32 = CORE_HZ;
    const COUNTER_MASK: u32 = 0x00FF_FFFF;
    /// Two SysTick wraps: 2 · 2^24 ticks at 25 MHz.
    const WATCHDOG_TIMEOUT_MS: u32 = ((2u64 << 24) * 1000 / CORE_HZ as u64) as u32;

    fn watchdog_start(&mut self) {
        WATCHDOG_FED.store(true, Ordering::Relaxed);
        self.syst.enable_interrupt();
    }

    #[inline(always)]
    fn watchdog_feed(&mut self) {
        WATCHDOG_FED.store(true, Ordering::Relaxed);
    }

    #[inline(always)]
    fn idle() {
        let spin = if ACTIVE.load(Ordering::Relaxed) == UART {
            IDLE_SPIN_UART
        } else {
            IDLE_SPIN_ETHERNET
        };
        // 2 · spin instructions of virtual time without touching a device.
        // SAFETY: register-only loop.
        unsafe {
            core::arch::asm!(
                "3:",
                "subs {0}, {0}, #1",
                "bne 3b",
                inout(reg) spin => _,
                options(nomem, nostack),
            );
        }
    }

    fn serial(&mut self) -> &mut HostLink {
        &mut self.link
    }

    #[inline(always)]
    fn now(&mut self) -> u32 {
        let _ = &self.syst;
        // SysTick counts down from the reload value.
        Self::COUNTER_MASK - SYST::get_current()
    }

    fn exit(&mut self, success: bool) -> ! {
        loop {
            cortex_m_semihosting::debug::exit(if success {
                cortex_m_semihosting::debug::EXIT_SUCCESS
            } else {
                cortex_m_semihosting::debug::EXIT_FAILURE
            });
        }
    }

    fn log_bytes(bytes: &[u8]) {
        semihosting::write(bytes);
    }

    unsafe fn steal_serial() -> HostLink {
        // SAFETY: the caller guarantees the first handle never runs again.
        unsafe {
            HostLink {
                uart: CmsdkUart::at(UART0_BASE),
                eth: Lan9118::at(LAN9118_BASE),
            }
        }
    }
}

/// The defmt logger's sink ([`crate::logger`]): semihosting `SYS_WRITE` to
/// the host's stdout, without the panic paths of `defmt-semihosting`.
mod semihosting {
    /// The host's stdout, opened (`SYS_OPEN ":tt"`, write mode) at the first log.
    static mut STDOUT: Option<cortex_m_semihosting::hio::HostStream> = None;

    /// Writes `bytes` to the host's stdout; output is dropped when the host
    /// offers none. Only called inside the logger's critical section.
    pub(super) fn write(bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        // SAFETY: only called between the logger's `acquire` and `release`,
        // inside the critical section that makes `STDOUT` single-owner.
        let stdout = unsafe { &mut *core::ptr::addr_of_mut!(STDOUT) };
        if stdout.is_none() {
            *stdout = cortex_m_semihosting::hio::hstdout().ok();
        }
        if let Some(s) = stdout.as_mut() {
            let _ = s.write_all(bytes);
        }
    }
}
