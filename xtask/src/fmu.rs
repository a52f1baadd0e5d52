//! `cargo xtask fmu [--out DIR] [--check]`: the FMI 2.0 co-simulation FMUs
//! `pma.fmu` (the controller) and `pma_plant.fmu` (the train on a track),
//! built from `pma-fmu` for this host (`binaries/linux64/`), by default into
//! `target/fmu/`.
//!
//! `--check` then validates both with FMPy's `validate_fmu`, runs the default
//! journey as a closed loop of the two FMUs under a Python master that knows
//! only the variable names (`pma-fmu/python/check_fmus.py`), and compares
//! with `pma-host-sim run --strategy pma` on the same journey: every step's
//! controller outputs bit-identical, fuel and end SOC equal.

use crate::util::{cargo, root, run};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The FMUs' model identifiers (file stems and library names).
const MODELS: [&str; 2] = ["pma", "pma_plant"];

/// The platform directory of this host's binaries.
fn platform() -> Result<&'static str, String> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok("linux64"),
        (os, arch) => Err(format!(
            "cargo xtask fmu builds for linux64 (x86_64 Linux); this host is {arch} {os}"
        )),
    }
}

/// Builds both FMUs into `out`; returns their paths.
pub fn build_fmus(out: &Path) -> Result<Vec<PathBuf>, String> {
    let platform = platform()?;
    run(
        "pma-fmu (release: the shared library and the model-description writer)",
        cargo().args(["build", "--release", "-p", "pma-fmu"]),
    )?;
    let release = root().join("target/release");
    let stage = root().join("target/fmu-stage");
    let _ = std::fs::remove_dir_all(&stage);
    run(
        "modelDescription.xml of both FMUs",
        Command::new(release.join("pma-fmu-describe")).arg(&stage),
    )?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut fmus = Vec::new();
    for id in MODELS {
        let dir = stage.join(id);
        let bin = dir.join("binaries").join(platform);
        std::fs::create_dir_all(&bin)
            .map_err(|e| format!("cannot create {}: {e}", bin.display()))?;
        let lib = release.join("libpma_fmu.so");
        std::fs::copy(&lib, bin.join(format!("{id}.so")))
            .map_err(|e| format!("cannot copy {}: {e}", lib.display()))?;
        let fmu = out.join(format!("{id}.fmu"));
        let _ = std::fs::remove_file(&fmu);
        // An FMU is a zip archive; Python's zipfile module (every CI image
        // has python3) writes it without another Rust dependency.
        run(
            &format!("pack {}", fmu.display()),
            Command::new("python3")
                .args(["-m", "zipfile", "-c"])
                .arg(&fmu)
                .args(["modelDescription.xml", "binaries"])
                .current_dir(&dir),
        )?;
        fmus.push(fmu);
    }
    eprintln!(
        "FMUs: {}",
        fmus.iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(fmus)
}

/// FMPy validation and the closed loop against `pma-host-sim run`.
pub fn check_fmus(fmus: &[PathBuf]) -> Result<(), String> {
    let py = crate::python::ensure_venv()?;
    run(
        "pma-host-sim (release)",
        cargo().args(["build", "--release", "-p", "pma-host-sim"]),
    )?;
    let t = root().join("target");
    let (trace, summary) = (t.join("fmu-host-trace.bin"), t.join("fmu-host-run.json"));
    run(
        "the default journey on the host core (pma-host-sim run --strategy pma --trace)",
        Command::new(t.join("release/pma-host-sim"))
            .args(["run", "--strategy", "pma", "--json"])
            .arg(&summary)
            .arg("--trace")
            .arg(&trace),
    )?;
    run(
        "FMPy: validate_fmu on both FMUs, the default journey as a closed loop of the two, compared with the host run",
        Command::new(py)
            .arg(root().join("pma-fmu/python/check_fmus.py"))
            .args(fmus)
            .arg(&trace)
            .arg(&summary)
            .arg("--json")
            .arg(t.join("fmu-check.json")),
    )
}

/// `cargo xtask fmu [--out DIR] [--check]`.
pub fn run_fmu(args: &[String]) -> Result<(), String> {
    let mut out = root().join("target/fmu");
    let mut check = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => {
                out = PathBuf::from(it.next().ok_or("--out needs a directory")?);
            }
            "--check" => check = true,
            other => {
                return Err(format!(
                    "fmu: unknown option `{other}` (--out DIR, --check)"
                ))
            }
        }
    }
    let fmus = build_fmus(&out)?;
    if check {
        check_fmus(&fmus)?;
    }
    Ok(())
}
