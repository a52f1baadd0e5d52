//! Puts the memory layout of the selected board where cortex-m-rt's `link.x`
//! finds it (`memory.x` on the linker search path).

use std::path::PathBuf;

fn main() {
    let mps2 = std::env::var_os("CARGO_FEATURE_BOARD_MPS2").is_some();
    let stm32 = std::env::var_os("CARGO_FEATURE_BOARD_STM32F4").is_some();
    let file = match (mps2, stm32) {
        (true, false) => "memory/mps2-an386.x",
        (false, true) => "memory/stm32f446re.x",
        _ => {
            eprintln!(
                "pma-firmware: select exactly one board feature: `board-mps2` (default) \
                 or `--no-default-features --features board-stm32f4`"
            );
            std::process::exit(1);
        }
    };
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    std::fs::copy(file, out.join("memory.x")).expect("copy memory.x into OUT_DIR");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed={file}");
    println!("cargo:rerun-if-changed=build.rs");
}
