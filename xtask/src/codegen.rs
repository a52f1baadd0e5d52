//! `cargo xtask codegen [--check]`: the firmware's default component maps,
//! `pma-core/src/maps/vt642.rs`, generated from the `vt642-hybrid` preset's
//! vehicle data (the `codegen_maps` example of pma-host-sim); `--check`
//! fails when the file is stale (run by `cargo xtask ci`, ≈ 1 s after the
//! workspace build).

use crate::util::{cargo, root, run};

/// Writes (or checks) the generated maps.
pub fn run_codegen(args: &[String]) -> Result<(), String> {
    let check = match args {
        [] => false,
        [a] if a == "--check" => true,
        _ => return Err("usage: cargo xtask codegen [--check]".into()),
    };
    let file = root().join("pma-core/src/maps/vt642.rs");
    let file = file.to_string_lossy().into_owned();
    let mut cmd = cargo();
    cmd.args([
        "run",
        "--release",
        "-q",
        "-p",
        "pma-host-sim",
        "--example",
        "codegen_maps",
        "--",
    ]);
    if check {
        cmd.arg("--check");
    }
    cmd.arg(file);
    run("generated component maps", &mut cmd)
}
