//! Processor-in-the-loop (DESIGN §8): the firmware, running in QEMU's
//! `mps2-an386` (Cortex-M4F), is the controller of the closed loop; every one
//! of its outputs is compared with the host build of the core fed the same
//! inputs.
//!
//! * [`Target`]: starts QEMU with the firmware ELF (`-icount shift=0`) and
//!   speaks the frames of [`pma_core::wire`] over one of two pipes
//!   ([`LinkKind`]): UART0 on a loopback TCP socket that this process listens
//!   on, or the board's LAN9118 Ethernet controller on a loopback UDP socket
//!   (one packet per frame; the default for journeys, ≈ 50× faster: QEMU's
//!   CMSDK UART moves one byte per turn of its main loop).
//! * [`PilController`]: a [`crate::controller::CoreController`] that steps the firmware over the
//!   link and the host core side by side, counting mismatches (bit-exact
//!   comparison of the whole [`pma_core::signals::Outputs`]) and the largest difference.
//! * [`adversarial_inputs`]: every drive event and mode, every limit at its
//!   edge, non-finite inputs, random bit patterns, for the WCET; with
//!   [`adversarial_previews`] loaded, the same for the route mode.
//! * [`PilStrategy`]: the journey with `pma` or with `pma-route` (the
//!   firmware in route mode, sent the same route previews at the same steps
//!   as the host strategy sends its core).
//! * [`run_pil`]: the whole run with its [`PilOptions`] (the command
//!   `pma-host-sim pil` sets them), a progress bar on a terminal and the
//!   [`result_table`]. It builds nothing (`cargo xtask pil` builds the
//!   firmware first).
//!
//! The firmware ELF is `--firmware`, else `$PMA_FIRMWARE_ELF`, else
//! [`default_firmware_elf`]; QEMU is `--qemu`, else `$PMA_QEMU`, else
//! `qemu-system-arm` on `PATH`.
//!
//! The stages, one module each: [`link`] (the pipes and the Ethernet
//! packet), [`qemu`] (QEMU's command line, the ELF), [`target`] (the link), [`controller`] (the firmware as
//! the closed loop's controller), [`adversarial`] (the WCET input set),
//! [`report`] (the run and its report), [`ecu_fault`] (the control unit's
//! own faults: reset, hang, outage, corrupt frames).

pub mod adversarial;
pub mod controller;
pub mod ecu_fault;
pub mod link;
pub mod qemu;
pub mod report;
pub mod target;

pub use adversarial::{
    adversarial_cases, adversarial_inputs, adversarial_previews, float_input_mut, nominal_inputs,
    run_adversarial, run_adversarial_route, AdversarialCase, AdversarialPreview, Edit,
    ADVERSARIAL_ROUTE_CONFIGS, FLOAT_INPUTS,
};
pub use controller::{compare_outputs, EcuFigures, PilController, PilFigures};
pub use ecu_fault::{parse_ecu_fault, EcuFaultKind, EcuFaultSpec, ECU_FAULT_HELP};
pub use link::{link_packet, LinkKind};
pub use qemu::{
    default_firmware_elf, firmware_elf, qemu_args, qemu_args_ethernet, qemu_available, qemu_binary,
    DEFAULT_QEMU, FIRMWARE_ENV, QEMU_ENV, QEMU_EXTRA_ARGS_ENV, REPLY_WAIT_S,
};
pub use report::{
    calibrate, result_table, run_pil, Calibration, LinkErrorCounters, PilOptions, PilReport,
    PilStrategy,
};
pub use target::{Corruption, StepResult, Target, STEP_ATTEMPTS};
