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
//! * Clock: the 16 MHz HSI after reset (no PLL: zero flash wait states, so the
//!   cycle counts are those of the core alone; at 180 MHz the ART accelerator
//!   hides most of the 5 wait states).
//! * USART2 at 115 200 Bd (BRR = 16 MHz / 115 200 = 139), polled.
//! * Step counter: DWT CYCCNT (32-bit core cycles).
//! * Watchdog: the independent watchdog IWDG on the LSI (≈ 32 kHz, 17–47 kHz
//!   over temperature, datasheet), prescaler /32 and reload 1000: ≈ 1 s,
//!   at most 1.9 s. Its reset leaves SRAM as it was, so the retained image
//!   survives; the reset cause is not marked (RCC_CSR would tell it).
//! * defmt ([`crate::logger`]): an RTT up channel (`_SEGGER_RTT`, read by probe-rs).
//!
//! This board cannot be run in this repository's CI; it is built there.

use super::Board;
use core::convert::Infallible;
use core::ptr::{read_volatile, write_volatile};
use cortex_m::peripheral::DWT;
use pma_core::wire::StepCounter;

/// Core clock after reset (HSI), Hz.
pub const CORE_HZ: u32 = 16_000_000;

const RCC_BASE: usize = 0x4002_3800;
const RCC_AHB1ENR: usize = 0x30;
const RCC_APB1ENR: usize = 0x40;
const GPIOA_BASE: usize = 0x4002_0000;
const GPIO_MODER: usize = 0x00;
const GPIO_AFRL: usize = 0x20;
const USART2_BASE: usize = 0x4000_4400;
const USART_SR: usize = 0x00;
const USART_DR: usize = 0x04;
const USART_BRR: usize = 0x08;
const USART_CR1: usize = 0x0C;
const SR_RXNE: u32 = 1 << 5;
const SR_TXE: u32 = 1 << 7;
const SR_TC: u32 = 1 << 6;
const CR1_UE: u32 = 1 << 13;
const CR1_TE: u32 = 1 << 3;
const CR1_RE: u32 = 1 << 2;
const IWDG_BASE: usize = 0x4000_3000;
const IWDG_KR: usize = 0x00;
const IWDG_PR: usize = 0x04;
const IWDG_RLR: usize = 0x08;
const IWDG_START: u32 = 0xCCCC;
const IWDG_UNLOCK: u32 = 0x5555;
const IWDG_FEED: u32 = 0xAAAA;
/// Prescaler /32 (PR = 3), reload 1000: 1000 · 32 / f_LSI.
const IWDG_PRESCALER_CODE: u32 = 3;
const IWDG_RELOAD: u32 = 1000;

fn read(addr: usize) -> u32 {
    // SAFETY: a device register of the STM32F446 (RM0390 memory map).
    unsafe { read_volatile(addr as *const u32) }
}
fn write(addr: usize, value: u32) {
    // SAFETY: a device register of the STM32F446 (RM0390 memory map).
    unsafe { write_volatile(addr as *mut u32, value) }
}

/// USART2, polled.
pub struct Usart2 {
    _private: (),
}

impl embedded_io::ErrorType for Usart2 {
    type Error = Infallible;
}

impl embedded_io::ReadReady for Usart2 {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        // An overrun (ORE) is cleared by the SR-then-DR read of `read`; the
        // lost byte shows up as a rejected frame on the link.
        Ok(read(USART2_BASE + USART_SR) & SR_RXNE != 0)
    }
}

impl embedded_io::Read for Usart2 {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        if buf.is_empty() {
            return Ok(0);
        }
        while read(USART2_BASE + USART_SR) & SR_RXNE == 0 {}
        buf[0] = read(USART2_BASE + USART_DR) as u8;
        Ok(1)
    }
}

impl embedded_io::Write for Usart2 {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        for &b in buf {
            while read(USART2_BASE + USART_SR) & SR_TXE == 0 {}
            write(USART2_BASE + USART_DR, u32::from(b));
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        while read(USART2_BASE + USART_SR) & SR_TC == 0 {}
        Ok(())
    }
}

/// The NUCLEO-F446RE board.
pub struct Nucleo {
    uart: Usart2,
    _dwt: DWT,
}

impl Nucleo {
    /// Takes the peripherals, starts CYCCNT, GPIOA and USART2.
    pub fn init(p: cortex_m::Peripherals) -> Self {
        let mut dcb = p.DCB;
        let mut dwt = p.DWT;
        dcb.enable_trace();
        dwt.enable_cycle_counter();
        write(RCC_BASE + RCC_AHB1ENR, read(RCC_BASE + RCC_AHB1ENR) | 1); // GPIOAEN
        write(
            RCC_BASE + RCC_APB1ENR,
            read(RCC_BASE + RCC_APB1ENR) | (1 << 17),
        ); // USART2EN
           // PA2 (TX), PA3 (RX): alternate function 7.
        let moder = read(GPIOA_BASE + GPIO_MODER) & !(0b1111 << 4);
        write(GPIOA_BASE + GPIO_MODER, moder | (0b1010 << 4));
        let afrl = read(GPIOA_BASE + GPIO_AFRL) & !(0xFF << 8);
        write(GPIOA_BASE + GPIO_AFRL, afrl | (0x77 << 8));
        write(USART2_BASE + USART_BRR, (CORE_HZ + 57_600) / 115_200);
        write(USART2_BASE + USART_CR1, CR1_UE | CR1_TE | CR1_RE);
        Self {
            uart: Usart2 { _private: () },
            _dwt: dwt,
        }
    }
}

impl Board for Nucleo {
    type Serial = Usart2;
    const COUNTER: StepCounter = StepCounter::CpuCycles { core_hz: CORE_HZ };
    const TICK_HZ: u32 = CORE_HZ;
    const COUNTER_MASK: u32 = u32::MAX;
    /// 1000 · 32 / 17 kHz (the slowest LSI of the datasheet).
    const WATCHDOG_TIMEOUT_MS: u32 = 1900;

    fn watchdog_start(&mut self) {
        write(IWDG_BASE + IWDG_KR, IWDG_START);
        write(IWDG_BASE + IWDG_KR, IWDG_UNLOCK);
        write(IWDG_BASE + IWDG_PR, IWDG_PRESCALER_CODE);
        write(IWDG_BASE + IWDG_RLR, IWDG_RELOAD);
        write(IWDG_BASE + IWDG_KR, IWDG_FEED);
    }

    #[inline(always)]
    fn watchdog_feed(&mut self) {
        write(IWDG_BASE + IWDG_KR, IWDG_FEED);
    }

    fn serial(&mut self) -> &mut Usart2 {
        &mut self.uart
    }

    #[inline(always)]
    fn now(&mut self) -> u32 {
        DWT::cycle_count()
    }

    fn exit(&mut self, _success: bool) -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }

    fn log_bytes(bytes: &[u8]) {
        rtt::write_bytes(bytes);
    }

    unsafe fn steal_serial() -> Usart2 {
        Usart2 { _private: () }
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
