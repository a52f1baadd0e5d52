//! Writes (or with `--check`, compares) `pma-core/src/maps/vt642.rs`, the
//! firmware's default component maps, from the `vt642-hybrid` preset's data.
//! Run by `cargo xtask codegen [--check]`.

use anyhow::{bail, Context, Result};
use pma_host_sim::component_maps::{maps_for, rust_source, FIRMWARE_PRESET};
use pma_plant::TrainConfig;

fn main() -> Result<()> {
    let mut check = false;
    let mut path = None;
    for a in std::env::args().skip(1) {
        if a == "--check" {
            check = true;
        } else {
            path = Some(std::path::PathBuf::from(a));
        }
    }
    let Some(path) = path else {
        bail!("usage: codegen_maps [--check] PATH/TO/pma-core/src/maps/vt642.rs");
    };
    let train = TrainConfig::preset(FIRMWARE_PRESET)
        .with_context(|| format!("no preset `{FIRMWARE_PRESET}`"))?;
    let text = rust_source(&maps_for(&train)?, FIRMWARE_PRESET);
    if check {
        let old = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if old != text {
            bail!(
                "{} is stale: it differs from the maps of the `{FIRMWARE_PRESET}` preset; run `cargo xtask codegen`",
                path.display()
            );
        }
        println!("{} is up to date", path.display());
    } else {
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
