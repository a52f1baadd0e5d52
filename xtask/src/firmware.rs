//! `cargo xtask firmware`: builds `pma-firmware` (its own workspace, its own
//! `target/`) for both boards, checks its format and lints, and shows that
//! the no-panic proof bites.
//!
//! * QEMU mps2-an386, release: `pma-firmware/target/thumbv7em-none-eabihf/release/pma-firmware`.
//!   Its panic handler calls an undefined symbol, so the link fails if any
//!   panic is reachable after optimisation (the no-panic proof).
//! * NUCLEO-F446RE, release: under `pma-firmware/target/stm32f4/`.
//! * Proof self-check: a release build with the `deliberate-panic` feature
//!   must fail to link with the proof's symbol in the linker error.
//! * `--diagnose`: builds with a real panic handler and lists the functions
//!   (and source lines) that still call into a panic (needs `llvm-objdump`).

use crate::util::{on_path, root, run};
use std::path::PathBuf;
use std::process::Command;

/// The symbol the release panic handler calls (it exists nowhere).
pub const PANIC_PROOF_SYMBOL: &str = "pma_firmware_release_build_has_a_reachable_panic";

/// The firmware's workspace directory.
pub fn firmware_dir() -> PathBuf {
    root().join("pma-firmware")
}

/// The release ELF for QEMU mps2-an386.
pub fn firmware_elf() -> PathBuf {
    firmware_dir().join("target/thumbv7em-none-eabihf/release/pma-firmware")
}

/// The debug ELF with the `deliberate-panic` feature (panics on a step whose
/// unit-0 gear is 3 or more), for the panic-handler test.
pub fn debug_panic_elf() -> PathBuf {
    firmware_dir().join("target/debug-panic/thumbv7em-none-eabihf/debug/pma-firmware")
}

/// Cargo's options selecting the NUCLEO-F446RE board and its target
/// directory (under which [`stm32_elf`] lies).
const STM32_ARGS: [&str; 5] = [
    "--no-default-features",
    "--features",
    "board-stm32f4",
    "--target-dir",
    "target/stm32f4",
];

/// The release ELF for the NUCLEO-F446RE.
pub fn stm32_elf() -> PathBuf {
    firmware_dir().join("target/stm32f4/thumbv7em-none-eabihf/release/pma-firmware")
}

/// A `cargo` in the firmware's workspace, without the host build's
/// environment (target dir, flags) leaking in.
pub fn firmware_cargo() -> Command {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(firmware_dir());
    for var in [
        "CARGO_TARGET_DIR",
        "RUSTFLAGS",
        "CARGO_ENCODED_RUSTFLAGS",
        "CARGO_BUILD_TARGET",
        "CARGO_BUILD_RUSTFLAGS",
        "RUSTC_WRAPPER",
    ] {
        cmd.env_remove(var);
    }
    cmd
}

/// Builds the release firmware for QEMU (the ELF that PiL and WCET run).
pub fn build_mps2() -> Result<(), String> {
    let r = run(
        "pma-firmware for QEMU mps2-an386 (release, no-panic proof)",
        firmware_cargo().args(["build", "--release"]),
    );
    if r.is_err() {
        eprintln!(
            "xtask: if the linker names `{PANIC_PROOF_SYMBOL}`, a panic is reachable in the \
             release firmware: `cargo xtask firmware --diagnose` lists where"
        );
    }
    r
}

/// Builds the release firmware for the NUCLEO-F446RE ([`stm32_elf`]), with
/// the no-panic proof.
pub fn build_stm32() -> Result<(), String> {
    run(
        "pma-firmware for the NUCLEO-F446RE (release, no-panic proof)",
        firmware_cargo()
            .args(["build", "--release"])
            .args(STM32_ARGS),
    )
}

/// Everything `cargo xtask ci` needs from the firmware: format, clippy for
/// both boards, release builds of both boards (the mps2 one with the
/// no-panic proof), a debug build (its safe-state panic handler), and the
/// proof's self-check.
pub fn firmware_build() -> Result<(), String> {
    run(
        "pma-firmware: rustfmt",
        firmware_cargo().args(["fmt", "--check"]),
    )?;
    run(
        "pma-firmware: clippy (mps2)",
        firmware_cargo().args(["clippy", "--release", "--", "-D", "warnings"]),
    )?;
    run(
        "pma-firmware: clippy (stm32f4)",
        firmware_cargo()
            .args(["clippy", "--release"])
            .args(STM32_ARGS)
            .args(["--", "-D", "warnings"]),
    )?;
    build_mps2()?;
    build_stm32()?;
    build_debug_panic()?;
    panic_proof_self_check()
}

/// The debug build with a deliberate panic ([`debug_panic_elf`]): the
/// safe-state panic handler's test in `tests/tests/pil_link.rs` runs it.
pub fn build_debug_panic() -> Result<(), String> {
    run(
        "pma-firmware debug build with a deliberate panic (safe-state panic handler, tests/tests/pil_link.rs)",
        firmware_cargo().args([
            "build",
            "--features",
            "deliberate-panic",
            "--target-dir",
            "target/debug-panic",
        ]),
    )
}

/// Builds with `deliberate-panic` and requires the link to fail on the proof's
/// symbol: the proof is not a test that cannot fail.
pub fn panic_proof_self_check() -> Result<(), String> {
    eprintln!(
        "\n==> no-panic proof self-check: a release build with a deliberate panic must not link"
    );
    let out = firmware_cargo()
        .args([
            "build",
            "--release",
            "--features",
            "deliberate-panic",
            "--target-dir",
            "target/panic-check",
        ])
        .output()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        return Err(
            "no-panic proof self-check: the firmware with a deliberate panic linked; the proof does not work"
                .to_string(),
        );
    }
    if !stderr.contains(PANIC_PROOF_SYMBOL) {
        return Err(format!(
            "no-panic proof self-check: the build failed, but not on `{PANIC_PROOF_SYMBOL}`:\n{stderr}"
        ));
    }
    eprintln!("<== no-panic proof self-check: the deliberate panic failed the link, as it must");
    Ok(())
}

/// `--diagnose`: which functions of the release firmware still reach a panic.
pub fn diagnose() -> Result<(), String> {
    run(
        "pma-firmware release with a looping panic handler",
        firmware_cargo().args([
            "build",
            "--release",
            "--features",
            "diagnose-panics",
            "--target-dir",
            "target/diagnose",
        ]),
    )?;
    let elf = firmware_dir().join("target/diagnose/thumbv7em-none-eabihf/release/pma-firmware");
    let objdump = [
        "llvm-objdump",
        "llvm-objdump-14",
        "llvm-objdump-15",
        "llvm-objdump-16",
    ]
    .into_iter()
    .find(|p| on_path(p))
    .ok_or("llvm-objdump not found (apt-get install llvm)")?;
    let out = Command::new(objdump)
        .args(["-d", "-l", "--no-show-raw-insn"])
        .arg(&elf)
        .output()
        .map_err(|e| format!("cannot run {objdump}: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let mut function = String::new();
    let mut line = String::new();
    let mut found = 0;
    for l in text.lines() {
        if l.ends_with(">:") && !l.starts_with(' ') {
            function = l.to_string();
        } else if let Some(src) = l.strip_prefix("; ") {
            line = src.to_string();
        } else if (l.contains("\tbl\t") || l.contains("\tb.w\t") || l.contains("\tb\t"))
            && (l.contains("panic")
                || l.contains("slice_index_fail")
                || l.contains("unwrap_failed"))
            && !function.contains("panic")
            && !function.contains("slice_index_fail")
        {
            found += 1;
            println!("{function}\n    near {line}\n    {}", l.trim());
        }
    }
    println!("{found} call(s) into a panic in {}", elf.display());
    Ok(())
}

/// `cargo xtask firmware [--diagnose]`.
pub fn run_firmware(args: &[String]) -> Result<(), String> {
    match args.first().map(String::as_str) {
        None => firmware_build(),
        Some("--diagnose") => diagnose(),
        Some(other) => Err(format!(
            "firmware: unknown option `{other}` (known: --diagnose)"
        )),
    }
}
