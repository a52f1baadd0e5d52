//! `cargo xtask ci` and `cargo xtask setup`.

use crate::util::{cargo, on_path, run};
use std::process::Command;

/// The embedded target of the core and the firmware.
pub const TARGET: &str = "thumbv7em-none-eabihf";

/// Installs the thumbv7em target and `qemu-system-arm` when missing, and the
/// Python venv of [`crate::python::ensure_venv`].
pub fn setup() -> Result<(), String> {
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map_err(|e| format!("cannot run rustup: {e}"))?;
    if !String::from_utf8_lossy(&installed.stdout)
        .lines()
        .any(|l| l.trim() == TARGET)
    {
        run(
            "install the thumbv7em target",
            Command::new("rustup").args(["target", "add", TARGET]),
        )?;
    }
    if !on_path("qemu-system-arm") {
        run(
            "apt-get update",
            Command::new("apt-get").args(["update", "-qq"]),
        )?;
        run(
            "install qemu-system-arm",
            Command::new("apt-get")
                .args(["install", "-y", "-qq", "qemu-system-arm"])
                .env("DEBIAN_FRONTEND", "noninteractive"),
        )?;
    }
    crate::python::ensure_venv()?;
    Ok(())
}

/// Everything CI checks, in order; stops at the first failure.
pub fn run_ci(_args: &[String]) -> Result<(), String> {
    setup()?;
    run("rustfmt", cargo().args(["fmt", "--all", "--check"]))?;
    run(
        "clippy",
        cargo().args([
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ]),
    )?;
    run("tests", cargo().args(["test", "--workspace"]))?;
    crate::codegen::run_codegen(&["--check".to_string()])?;
    run(
        "pma-core for the Cortex-M4F",
        cargo().args(["build", "-p", "pma-core", "--release", "--target", TARGET]),
    )?;
    run(
        "pma-core for the Cortex-M4F (serde, defmt)",
        cargo().args([
            "build",
            "-p",
            "pma-core",
            "--release",
            "--target",
            TARGET,
            "--features",
            "serde,defmt",
        ]),
    )?;
    crate::firmware::firmware_build()?;
    crate::pil::pil_short()?;
    crate::wcet::wcet_check()?;
    crate::smoke::run_smoke(&[])?;
    // Both FMUs built, validated with FMPy and run as a closed loop over the
    // default journey against the host core: 65 s once the release builds
    // are up to date (packing 6 s, host run 4 s, the Python master's 406,000
    // steps 53 s), plus the release build of pma-fmu on a fresh clone
    // (pma-host-sim's is shared with the smoke runs).
    crate::fmu::run_fmu(&["--check".to_string()])?;
    crate::py::run_py(&[])?;
    eprintln!("\nxtask ci: all checks passed");
    Ok(())
}
