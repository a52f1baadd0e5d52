//! `cargo xtask flash`: builds the release firmware for the NUCLEO-F446RE
//! and flashes and runs it with probe-rs (defmt logs over RTT are printed by
//! probe-rs). For the users who hold the board; it cannot run in CI.
//!
//! Install probe-rs once: `cargo install probe-rs-tools --locked`.

use crate::firmware::{build_stm32, stm32_elf};
use crate::util::{on_path, run};
use std::process::Command;

/// probe-rs's name of the chip on the NUCLEO-F446RE.
pub const CHIP: &str = "STM32F446RETx";

/// `cargo xtask flash [--chip NAME]`.
pub fn run_flash(args: &[String]) -> Result<(), String> {
    let chip = match args {
        [] => CHIP.to_string(),
        [flag, chip] if flag == "--chip" => chip.clone(),
        _ => return Err("flash: usage: cargo xtask flash [--chip NAME]".into()),
    };
    build_stm32()?;
    if !on_path("probe-rs") {
        return Err(format!(
            "probe-rs not found: `cargo install probe-rs-tools --locked`, then `probe-rs run --chip {chip} {}`",
            stm32_elf().display()
        ));
    }
    run(
        "flash and run with probe-rs",
        Command::new("probe-rs")
            .args(["run", "--chip", &chip])
            .arg(stm32_elf()),
    )
}
