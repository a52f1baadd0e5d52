//! # pma-firmware
//!
//! `pma-core` on a Cortex-M4F (`thumbv7em-none-eabihf`), DESIGN §8: the
//! controller behind a postcard/COBS/CRC-32 link on a UART, with the step time
//! measured on the target, a painted stack, defmt logs, and no panic path in
//! release builds.
//!
//! * Boards ([`board`]): QEMU `mps2-an386` (default feature `board-mps2`) and
//!   the NUCLEO-F446RE (`--no-default-features --features board-stm32f4`).
//! * Link ([`link`]): frames of `pma_core::wire`; every frame is answered.
//! * No panic path: the release panic handler calls a symbol that does not
//!   exist, so a panic the optimiser cannot prove unreachable fails the link
//!   (`cargo xtask firmware` also checks that a deliberate one does fail).
//!   Debug builds keep a real handler that commands the safe state.
#![no_std]
#![no_main]

pub mod board;
pub mod link;
pub mod logger;
pub mod retained;
pub mod stack;

use core::mem::MaybeUninit;
use cortex_m_rt::entry;

#[entry]
fn main() -> ! {
    stack::paint();
    let Some(peripherals) = cortex_m::Peripherals::take() else {
        // Only `main` takes them, once; this arm is never reached.
        loop {
            cortex_m::asm::nop();
        }
    };
    let board = board::Selected::init(peripherals);
    // The link state (controller, receiver, buffers: a few KiB) lives in
    // static RAM, so the stack holds only call frames.
    static mut LINK: MaybeUninit<link::Link<board::Selected>> = MaybeUninit::uninit();
    // SAFETY: `main` runs once and never returns; this is the only reference.
    let slot = unsafe { &mut *core::ptr::addr_of_mut!(LINK) };
    link::Link::init_in(slot, board).run()
}

/// Release builds: a panic handler that cannot link. If any panic remains
/// reachable after optimisation, the linker reports the undefined symbol
/// `pma_firmware_release_build_has_a_reachable_panic` and the build fails.
#[cfg(all(not(debug_assertions), not(feature = "diagnose-panics")))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    extern "Rust" {
        fn pma_firmware_release_build_has_a_reachable_panic() -> !;
    }
    // SAFETY: never runs: the symbol does not exist, so this only links when
    // the optimiser removed every call of the panic handler.
    unsafe { pma_firmware_release_build_has_a_reachable_panic() }
}

/// Debug builds: command the safe state over the link, then halt.
#[cfg(any(debug_assertions, feature = "diagnose-panics"))]
#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    use board::Board;
    use embedded_io::Write;
    use pma_core::wire::{encode, link_safe_outputs, TargetMsg, MAX_FRAME_LEN};
    cortex_m::interrupt::disable();
    let outputs = link_safe_outputs(&pma_core::signals::Outputs::default());
    let mut frame = [0u8; MAX_FRAME_LEN];
    // SAFETY: the link that owns the serial port never runs again.
    let mut serial = unsafe { board::Selected::steal_serial() };
    if let Ok(n) = encode(&TargetMsg::Panicked { outputs }, &mut frame) {
        let _ = serial.write_all(&[0]);
        let _ = serial.write_all(&frame[..n.min(MAX_FRAME_LEN)]);
        let _ = serial.flush();
    }
    defmt::error!("panic: safe state commanded");
    loop {
        cortex_m::asm::nop();
    }
}
