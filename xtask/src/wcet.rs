//! `cargo xtask wcet`: the firmware's real-time and memory figures against
//! the budgets of DESIGN §9, as a table; fails when one is exceeded.
//!
//! * Step instructions (max and mean) over a PiL journey and over the
//!   adversarial input set, measured on the target under `-icount shift=0`
//!   (deterministic; resolution 40 instructions, one SysTick tick).
//! * The route mode (`pma-route`): a second PiL run, the journey with
//!   `--strategy pma-route` (a route preview sent once a second) and the
//!   adversarial set in route mode with the adversarial route previews
//!   loaded (`--adversarial-route`): its step instructions and those of
//!   `update_route` itself (full previews, refused ones too), each against
//!   the step budget; the firmware's route statuses equal the host core's.
//! * Stack high-water mark (stack painting, reported by the firmware).
//! * Flash and static RAM from the release ELF's section headers.
//! * The step counter's calibration: a loop of exactly 2·10⁵ instructions
//!   must measure as such within one tick.

use crate::firmware::{build_mps2, firmware_elf, stm32_elf};
use crate::pil::{host_sim_pil, json_number, parse_json, SHORT_TRACK};
use crate::util::root;
use std::path::Path;

/// DESIGN §9: instructions per PMA step at K = 64, worst case.
pub const BUDGET_STEP_INSTRUCTIONS: f64 = 10_000.0;
/// DESIGN §9: firmware flash, bytes.
pub const BUDGET_FLASH_BYTES: u64 = 128 * 1024;
/// DESIGN §9: firmware static RAM, bytes.
pub const BUDGET_RAM_BYTES: u64 = 32 * 1024;
/// DESIGN §9: stack, bytes.
pub const BUDGET_STACK_BYTES: f64 = 8.0 * 1024.0;

/// Flash and static RAM of an ELF, bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Sizes {
    /// Allocated, non-writable sections plus initialised data (its load image).
    pub flash: u64,
    /// Allocated, writable sections (`.data`, `.bss`, `.uninit`).
    pub ram: u64,
}

fn u16_at(b: &[u8], o: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(o..o + 2)?.try_into().ok()?))
}
fn u32_at(b: &[u8], o: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(o..o + 4)?.try_into().ok()?))
}

/// Flash and static RAM from the section headers of a 32-bit little-endian ELF.
pub fn elf_sizes(path: &Path) -> Result<Sizes, String> {
    let b = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let bad = || format!("{}: not a 32-bit little-endian ELF", path.display());
    if b.get(0..4) != Some(b"\x7fELF") || b.get(4) != Some(&1) || b.get(5) != Some(&1) {
        return Err(bad());
    }
    let shoff = u32_at(&b, 0x20).ok_or_else(bad)? as usize;
    let shentsize = u16_at(&b, 0x2E).ok_or_else(bad)? as usize;
    let shnum = u16_at(&b, 0x30).ok_or_else(bad)? as usize;
    const SHT_NOBITS: u32 = 8;
    const SHF_WRITE: u32 = 1;
    const SHF_ALLOC: u32 = 2;
    let mut s = Sizes::default();
    for i in 0..shnum {
        let h = shoff + i * shentsize;
        let kind = u32_at(&b, h + 4).ok_or_else(bad)?;
        let flags = u32_at(&b, h + 8).ok_or_else(bad)?;
        let size = u64::from(u32_at(&b, h + 20).ok_or_else(bad)?);
        if flags & SHF_ALLOC == 0 {
            continue;
        }
        if flags & SHF_WRITE != 0 {
            s.ram += size;
            if kind != SHT_NOBITS {
                s.flash += size; // .data's initial values live in flash
            }
        } else {
            s.flash += size;
        }
    }
    Ok(s)
}

/// Runs the measurement and checks every budget; prints the table.
pub fn wcet_check_on(track: &str) -> Result<(), String> {
    build_mps2()?;
    let json_path = root().join("target/pil-wcet.json");
    let doc = parse_json(&host_sim_pil(track, &["--adversarial"], &json_path)?)?;
    let num = |path: &[&str]| json_number(&doc, path);
    let j_max = num(&["journey", "wcet_instructions_max"])?;
    let j_mean = num(&["journey", "wcet_instructions_mean"])?;
    let j_steps = num(&["journey", "steps"])?;
    let a_max = num(&["adversarial", "wcet_instructions_max"])?;
    let a_mean = num(&["adversarial", "wcet_instructions_mean"])?;
    let a_steps = num(&["adversarial", "steps"])?;
    let mismatches = num(&["journey", "mismatches"])? + num(&["adversarial", "mismatches"])?;
    let link_errors = num(&["link_errors"])?;
    let stack = num(&["firmware_stats", "stack_high_water_bytes"])?;
    let painted = num(&["firmware_stats", "stack_painted_bytes"])?;
    let resolution = num(&["wcet_resolution_instructions"])?;
    let loop_instructions = num(&["calibration", "loop_instructions"])?;
    let measured = num(&["calibration", "measured"])?;
    let route_json = root().join("target/pil-wcet-route.json");
    let route = parse_json(&host_sim_pil(
        track,
        &["--strategy", "pma-route", "--adversarial-route"],
        &route_json,
    )?)?;
    let rnum = |path: &[&str]| json_number(&route, path);
    let rj_max = rnum(&["journey", "wcet_instructions_max"])?;
    let rj_mean = rnum(&["journey", "wcet_instructions_mean"])?;
    let rj_steps = rnum(&["journey", "steps"])?;
    let ra_max = rnum(&["adversarial_route", "wcet_instructions_max"])?;
    let ra_mean = rnum(&["adversarial_route", "wcet_instructions_mean"])?;
    let ra_steps = rnum(&["adversarial_route", "steps"])?;
    let ru_j_max = rnum(&["journey", "route_update_instructions_max"])?;
    let ru_j_n = rnum(&["journey", "route_updates"])?;
    let ru_a_max = rnum(&["adversarial_route", "route_update_instructions_max"])?;
    let ru_a_mean = rnum(&["adversarial_route", "route_update_instructions_mean"])?;
    let ru_a_n = rnum(&["adversarial_route", "route_updates"])?;
    let ru_a_refused = rnum(&["adversarial_route", "route_refused"])?;
    let route_mismatches = rnum(&["journey", "mismatches"])?
        + rnum(&["adversarial_route", "mismatches"])?
        + rnum(&["journey", "route_mismatches"])?
        + rnum(&["adversarial_route", "route_mismatches"])?;
    let link_errors = link_errors + rnum(&["link_errors"])?;
    let stack = stack.max(rnum(&["firmware_stats", "stack_high_water_bytes"])?);
    let elf = firmware_elf();
    let sizes = elf_sizes(&elf)?;
    let stm32 = elf_sizes(&stm32_elf()).ok();

    let mut failures = Vec::new();
    let mut row = |figure: &str, value: String, budget: String, ok: bool| {
        println!(
            "| {figure} | {value} | {budget} | {} |",
            if ok { "ok" } else { "**over**" }
        );
        if !ok {
            failures.push(figure.to_string());
        }
    };
    println!("\nFirmware on QEMU mps2-an386 (Cortex-M4F), K = 64, `cargo xtask wcet` (track `{track}`):\n");
    println!("| figure | measured | budget (DESIGN §9) | |");
    println!("| --- | --- | --- | --- |");
    let worst = j_max.max(a_max);
    row(
        "PMA step, worst case (QEMU instructions)",
        format!("{worst:.0} (journey {j_max:.0}, adversarial {a_max:.0}; ±{resolution:.0})"),
        format!("≤ {BUDGET_STEP_INSTRUCTIONS:.0}"),
        worst <= BUDGET_STEP_INSTRUCTIONS,
    );
    row(
        "PMA step, mean (QEMU instructions)",
        format!("journey {j_mean:.0} ({j_steps:.0} steps), adversarial {a_mean:.0} ({a_steps:.0} steps)"),
        "-".into(),
        true,
    );
    let r_worst = rj_max.max(ra_max);
    row(
        "pma-route step, worst case (QEMU instructions)",
        format!("{r_worst:.0} (journey {rj_max:.0}, adversarial with previews {ra_max:.0}; ±{resolution:.0})"),
        format!("≤ {BUDGET_STEP_INSTRUCTIONS:.0}"),
        r_worst <= BUDGET_STEP_INSTRUCTIONS,
    );
    row(
        "pma-route step, mean (QEMU instructions)",
        format!("journey {rj_mean:.0} ({rj_steps:.0} steps), adversarial {ra_mean:.0} ({ra_steps:.0} steps)"),
        "-".into(),
        true,
    );
    let u_worst = ru_j_max.max(ru_a_max);
    row(
        "update_route, worst case (QEMU instructions)",
        format!(
            "{u_worst:.0} (journey {ru_j_max:.0} over {ru_j_n:.0} previews, adversarial {ru_a_max:.0} over {ru_a_n:.0} of which {ru_a_refused:.0} refused, mean {ru_a_mean:.0}; ±{resolution:.0})"
        ),
        format!("≤ {BUDGET_STEP_INSTRUCTIONS:.0}"),
        u_worst <= BUDGET_STEP_INSTRUCTIONS,
    );
    row(
        "pma-route PiL outputs and route statuses ≠ host core",
        format!("{route_mismatches:.0}"),
        "0".into(),
        route_mismatches == 0.0,
    );
    row(
        "flash",
        format!("{} B ({:.1} KiB)", sizes.flash, sizes.flash as f64 / 1024.0),
        "≤ 128 KiB".into(),
        sizes.flash <= BUDGET_FLASH_BYTES,
    );
    row(
        "static RAM",
        format!("{} B", sizes.ram),
        "≤ 32 KiB".into(),
        sizes.ram <= BUDGET_RAM_BYTES,
    );
    row(
        "stack high-water mark",
        format!("{stack:.0} B (of {painted:.0} B painted)"),
        "≤ 8 KiB".into(),
        stack <= BUDGET_STACK_BYTES && stack < painted,
    );
    row(
        "PiL outputs ≠ host core (journey + adversarial)",
        format!("{mismatches:.0}"),
        "0".into(),
        mismatches == 0.0,
    );
    row(
        "link errors on a clean link",
        format!("{link_errors:.0}"),
        "0".into(),
        link_errors == 0.0,
    );
    row(
        "step-counter calibration (2·10⁵-instruction loop)",
        format!("{measured:.0}"),
        format!("{loop_instructions:.0} ± {resolution:.0}"),
        (measured - loop_instructions).abs() <= resolution,
    );
    println!("| no reachable panic in the release firmware | link-time proof | required | ok |");
    if let Some(s) = stm32 {
        println!(
            "\nNUCLEO-F446RE build (not run here): flash {} B, static RAM {} B.",
            s.flash, s.ram
        );
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(format!("over budget: {}", failures.join(", ")))
    }
}

/// `cargo xtask wcet` and CI: the short journey and the adversarial set.
pub fn wcet_check() -> Result<(), String> {
    wcet_check_on(SHORT_TRACK)
}

/// `cargo xtask wcet [--track T]`.
pub fn run_wcet(args: &[String]) -> Result<(), String> {
    match args {
        [] => wcet_check(),
        [flag, track] if flag == "--track" => wcet_check_on(track),
        _ => Err("wcet: usage: cargo xtask wcet [--track NAME|FILE]".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elf_sizes_rejects_non_elf() {
        let p = std::env::temp_dir().join(format!("xtask-not-elf-{}", std::process::id()));
        std::fs::write(&p, b"not an elf").unwrap();
        assert!(elf_sizes(&p).is_err());
        let _ = std::fs::remove_file(p);
    }

    #[test]
    fn elf_sizes_counts_sections() {
        // A hand-built ELF32 with a null section, .text (alloc, 0x100),
        // .data (alloc+write, progbits, 0x10) and .bss (alloc+write, nobits, 0x20).
        let mut b = vec![0u8; 0x34];
        b[0..4].copy_from_slice(b"\x7fELF");
        b[4] = 1;
        b[5] = 1;
        let shoff = 0x40u32;
        b[0x20..0x24].copy_from_slice(&shoff.to_le_bytes());
        b[0x2E..0x30].copy_from_slice(&40u16.to_le_bytes());
        b[0x30..0x32].copy_from_slice(&4u16.to_le_bytes());
        b.resize(0x40, 0);
        for (kind, flags, size) in [
            (0u32, 0u32, 0u32),
            (1, 6, 0x100),
            (1, 3, 0x10),
            (8, 3, 0x20),
        ] {
            let mut h = [0u8; 40];
            h[4..8].copy_from_slice(&kind.to_le_bytes());
            h[8..12].copy_from_slice(&flags.to_le_bytes());
            h[20..24].copy_from_slice(&size.to_le_bytes());
            b.extend_from_slice(&h);
        }
        let p = std::env::temp_dir().join(format!("xtask-elf-{}", std::process::id()));
        std::fs::write(&p, &b).unwrap();
        assert_eq!(
            elf_sizes(&p).unwrap(),
            Sizes {
                flash: 0x110,
                ram: 0x30
            }
        );
        let _ = std::fs::remove_file(p);
    }
}
