//! `cargo xtask py`: builds the `pma` Python package into the venv of
//! [`crate::python::ensure_venv`] (`maturin develop --release`) and runs its
//! pytest suite (`pma-py/tests`) against the release `pma-host-sim` binary.

use crate::python::{ensure_venv, venv_dir};
use crate::util::{cargo, root, run};
use std::process::Command;

/// Builds and installs pma-py, then runs pytest; pytest finding no test
/// (exit code 5) is a failure like any other non-zero exit.
pub fn run_py(args: &[String]) -> Result<(), String> {
    let py = ensure_venv()?;
    run(
        "build pma-host-sim (release, the CLI the tests compare with)",
        cargo().args([
            "build",
            "--release",
            "-p",
            "pma-host-sim",
            "--bin",
            "pma-host-sim",
        ]),
    )?;
    let manifest = root().join("pma-py").join("Cargo.toml");
    run(
        "build and install the pma Python package (maturin develop --release)",
        Command::new(&py)
            .args(["-m", "maturin", "develop", "--release", "--quiet", "-m"])
            .arg(&manifest)
            .env("VIRTUAL_ENV", venv_dir())
            .current_dir(root()),
    )?;
    let bin = std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| root().join("target"))
        .join("release")
        .join("pma-host-sim");
    run(
        "pytest pma-py/tests",
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root().join("pma-py").join("tests"))
            .args(args)
            .env("PMA_HOST_SIM", bin)
            .current_dir(root()),
    )
}
