//! QEMU and the firmware ELF: where they are found, QEMU's command line for
//! each pipe, and the check of the firmware's hello frame.

use anyhow::{bail, Result};
use pma_core::wire::{Hello, TargetMsg, PROTOCOL_VERSION};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Environment variable naming the firmware ELF.
pub const FIRMWARE_ENV: &str = "PMA_FIRMWARE_ELF";
/// Environment variable naming the QEMU binary.
pub const QEMU_ENV: &str = "PMA_QEMU";
/// Environment variable with extra QEMU arguments (e.g. `-d int -D qemu.log`
/// to debug the firmware), split at whitespace.
pub const QEMU_EXTRA_ARGS_ENV: &str = "PMA_QEMU_ARGS";
/// QEMU binary used when neither `--qemu` nor [`QEMU_ENV`] is given.
pub const DEFAULT_QEMU: &str = "qemu-system-arm";
/// Wall-clock time the host waits for QEMU to connect or for one reply, s.
/// A hang guard only; nothing is asserted on wall-clock time.
pub const REPLY_WAIT_S: u64 = 20;

/// The release firmware ELF as `cargo xtask firmware` builds it.
pub fn default_firmware_elf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("pma-firmware/target/thumbv7em-none-eabihf/release/pma-firmware")
}

/// The firmware ELF to use: `explicit`, else [`FIRMWARE_ENV`], else the default.
pub fn firmware_elf(explicit: Option<&Path>) -> PathBuf {
    explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(FIRMWARE_ENV).map(PathBuf::from))
        .unwrap_or_else(default_firmware_elf)
}

/// The QEMU binary to use: `explicit`, else [`QEMU_ENV`], else [`DEFAULT_QEMU`].
pub fn qemu_binary(explicit: Option<&Path>) -> PathBuf {
    explicit
        .map(Path::to_path_buf)
        .or_else(|| std::env::var_os(QEMU_ENV).map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from(DEFAULT_QEMU))
}

/// True when `qemu` can be started (`qemu --version` succeeds).
pub fn qemu_available(qemu: &Path) -> bool {
    Command::new(qemu)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// Checks a hello frame against the host's protocol and schema.
pub(super) fn hello(m: TargetMsg, elf: &Path) -> Result<Hello> {
    match m {
        TargetMsg::Hello(hello) => {
            let Hello {
                version, schema, ..
            } = hello;
            if version != PROTOCOL_VERSION {
                bail!("firmware speaks protocol {version}, the host {PROTOCOL_VERSION}: rebuild the firmware (cargo xtask firmware)");
            }
            if schema != pma_core::wire::schema_fingerprint() {
                bail!(
                    "firmware {} was built from another pma-core (wire schema {schema:#x}, host {:#x}): rebuild it (cargo xtask firmware)",
                    elf.display(),
                    pma_core::wire::schema_fingerprint()
                );
            }
            Ok(hello)
        }
        other => bail!("expected the firmware's hello frame, got {other:?}"),
    }
}

fn qemu_common_args(link_args: [String; 4]) -> Vec<String> {
    let mut v: Vec<String> = [
        "-machine",
        "mps2-an386",
        "-cpu",
        "cortex-m4",
        "-display",
        "none",
        "-monitor",
        "none",
        "-semihosting-config",
        "enable=on,target=native",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(link_args);
    v.extend(["-icount".to_string(), "shift=0".to_string()]);
    v.push("-kernel".to_string());
    v
}

/// QEMU arguments for the firmware on the UART link: mps2-an386,
/// instruction counting (`-icount shift=0`: 1 ns of virtual time per
/// instruction), semihosting for defmt and exit, UART0 connected to
/// `127.0.0.1:port` (this process listens), no network. Ends with
/// `-kernel`: the ELF comes next.
pub fn qemu_args(port: u16) -> Vec<String> {
    let mut v = qemu_common_args([
        "-chardev".into(),
        format!("socket,id=link,host=127.0.0.1,port={port},nodelay=on"),
        "-serial".into(),
        "chardev:link".into(),
    ]);
    let k = v.len() - 1;
    v.splice(k..k, ["-nic".to_string(), "none".to_string()]);
    v
}

/// QEMU arguments for the firmware on the Ethernet link: as [`qemu_args`],
/// but UART0 unconnected and the LAN9118 on a UDP socket that sends to
/// `127.0.0.1:port` (this process) from an ephemeral port of QEMU's.
pub fn qemu_args_ethernet(port: u16) -> Vec<String> {
    qemu_common_args([
        "-serial".into(),
        "null".into(),
        "-nic".into(),
        format!("socket,model=lan9118,udp=127.0.0.1:{port},localaddr=127.0.0.1:0"),
    ])
}

pub(super) fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let t = text.trim();
    if t.is_empty() {
        "(no message on stderr)".to_string()
    } else {
        t.lines().rev().take(3).collect::<Vec<_>>().join(" | ")
    }
}
