//! Small helpers to run commands with a visible banner.

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

/// The workspace root (parent of `xtask/`).
pub fn root() -> PathBuf {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    manifest.parent().map(PathBuf::from).unwrap_or(manifest)
}

/// The `cargo` that runs this xtask.
pub fn cargo() -> Command {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut cmd = Command::new(cargo);
    cmd.current_dir(root());
    cmd
}

/// Runs `cmd`, printing it first and its duration after; an error names the
/// command and its exit status.
pub fn run(what: &str, cmd: &mut Command) -> Result<(), String> {
    eprintln!("\n==> {what}\n    $ {cmd:?}");
    let t0 = Instant::now();
    let status = cmd
        .status()
        .map_err(|e| format!("{what}: cannot start {:?}: {e}", cmd.get_program()))?;
    eprintln!(
        "<== {what}: {status} in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    if status.success() {
        Ok(())
    } else {
        Err(format!("{what} failed ({status})"))
    }
}

/// True when `program` is found on `PATH`.
pub fn on_path(program: &str) -> bool {
    std::env::var_os("PATH")
        .map(|paths| std::env::split_paths(&paths).any(|p| p.join(program).is_file()))
        .unwrap_or(false)
}

/// Builds the release `pma-host-sim` binary (the CLI the smoke runs and the
/// Python tests use), with `what` as its banner.
pub fn build_cli(what: &str) -> Result<(), String> {
    run(
        what,
        cargo().args([
            "build",
            "--release",
            "-p",
            "pma-host-sim",
            "--bin",
            "pma-host-sim",
        ]),
    )
}
