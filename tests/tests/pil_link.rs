//! The firmware's host link in QEMU (DESIGN §8): corrupt, truncated,
//! oversized, undecodable and out-of-sequence frames are each rejected,
//! answered and counted, and never reach the controller; a silent link puts
//! the outputs in the safe state within the stated timeout; the step counter
//! counts instructions.
//!
//! These tests need `qemu-system-arm` and the release firmware ELF
//! (`cargo xtask firmware`). Without them they print `SKIPPED: …` and pass,
//! unless `PMA_REQUIRE_QEMU=1` (set by `cargo xtask ci` / `cargo xtask pil
//! --ci`), where a missing QEMU or ELF fails.
//!
//! The link tests run on both pipes of the firmware's host link: UART0 (on a
//! loopback TCP socket) and the LAN9118 Ethernet controller (on a loopback
//! UDP socket); the frames and the link layer are the same.
//!
//! Times asserted are QEMU virtual time (`-icount shift=0`: 1 ns per
//! instruction), which is deterministic; wall-clock time is never asserted.

use pma_core::params::Params;
use pma_core::signals::{FaultFlags, Inputs, Mode, Outputs};
use pma_core::wire::{
    crc32, encode, link_safe_outputs, HostMsg, LinkError, TargetMsg, MAX_FRAME_LEN,
};
use pma_core::Pma;
use pma_host_sim::pil::{
    adversarial_inputs, compare_outputs, firmware_elf, nominal_inputs, qemu_available, qemu_binary,
    LinkKind, Target,
};

/// Starts the firmware in QEMU, or explains why not and returns `None`.
fn start_or_skip(test: &str) -> Option<Target> {
    start_elf_or_skip(test, &firmware_elf(None))
}

/// Starts `elf` in QEMU, or explains why not and returns `None`.
fn start_elf_or_skip(test: &str, elf: &std::path::Path) -> Option<Target> {
    start_link_or_skip(test, elf, LinkKind::Uart)
}

/// Starts `elf` in QEMU with the host link on `link`, or explains why not
/// and returns `None`.
fn start_link_or_skip(test: &str, elf: &std::path::Path, link: LinkKind) -> Option<Target> {
    let qemu = qemu_binary(None);
    let required = std::env::var("PMA_REQUIRE_QEMU").is_ok_and(|v| v == "1");
    let missing = if !qemu_available(&qemu) {
        Some(format!("{} not available", qemu.display()))
    } else if !elf.is_file() {
        Some(format!(
            "firmware ELF {} missing (cargo xtask firmware)",
            elf.display()
        ))
    } else {
        None
    };
    if let Some(why) = missing {
        assert!(!required, "{test}: PMA_REQUIRE_QEMU=1 but {why}");
        // Written to stderr directly, past the test harness's capture, so the
        // skip is visible in a normal `cargo test` run.
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "SKIPPED: {test}: {why}");
        return None;
    }
    let log = std::env::temp_dir().join(format!("pma-{test}-{}.defmt", std::process::id()));
    Some(Target::start_on(&qemu, elf, &log, link).expect("firmware starts in QEMU"))
}

/// COBS encoding (the test's own, to build malformed frames by hand).
fn cobs(raw: &[u8]) -> Vec<u8> {
    let mut out = vec![0u8];
    let mut code_at = 0;
    for &b in raw {
        if b != 0 {
            out.push(b);
        }
        if b == 0 || out.len() - code_at == 0xFF {
            out[code_at] = (out.len() - code_at) as u8;
            code_at = out.len();
            out.push(0);
        }
    }
    out[code_at] = (out.len() - code_at) as u8;
    out.push(0);
    out
}

fn frame(msg: &HostMsg) -> Vec<u8> {
    let mut f = [0u8; MAX_FRAME_LEN];
    let n = encode(msg, &mut f).unwrap();
    f[..n].to_vec()
}

/// An input that would move the controller's state a lot if it got through.
fn poison(base: &Inputs) -> Inputs {
    let mut i = *base;
    i.traction_power_request_w = -9.0e5;
    i.vehicle_speed_mps = 30.0;
    for b in i.batteries.iter_mut() {
        b.soc = 0.05;
    }
    i
}

fn expect_error(t: &mut Target, want: &[LinkError], expected_seq: u32) -> LinkError {
    match t.recv_reply().expect("an answer to the bad frame") {
        TargetMsg::Error {
            code,
            expected_seq: e,
        } => {
            assert!(want.contains(&code), "got {code:?}, wanted one of {want:?}");
            assert_eq!(e, expected_seq, "the expected sequence number moved");
            code
        }
        other => panic!("bad frame answered with {other:?}, not an error frame"),
    }
}

#[test]
fn corrupt_frames_are_rejected_counted_and_never_reach_the_controller() {
    corrupt_frames(LinkKind::Uart);
}

#[test]
fn corrupt_frames_are_rejected_on_the_ethernet_link_too() {
    corrupt_frames(LinkKind::Ethernet);
}

fn corrupt_frames(link: LinkKind) {
    let test = format!("corrupt_frames_{}", link.name());
    let Some(mut t) = start_link_or_skip(&test, &firmware_elf(None), link) else {
        return;
    };
    let params = Params::vt642();
    assert!(t.configure(&params).unwrap(), "firmware accepts vt642()");
    let mut reference: Pma = Pma::new(params.validate().unwrap());
    let base = nominal_inputs(&params);
    let mut counts = std::collections::BTreeMap::<&str, u32>::new();
    let mut valid = 1u32; // the configure frame

    for k in 0..12u32 {
        // A valid step: must match the host core that never saw a bad frame.
        let mut inputs = base;
        inputs.traction_power_request_w = 1.0e5 + 2.0e4 * k as f32;
        inputs.vehicle_speed_mps = 5.0 + k as f32;
        let (out, _) = t.step(&inputs).unwrap();
        valid += 1;
        let want = reference.step(&inputs);
        let (same, diff) = compare_outputs(&out, &want);
        assert!(same, "step {k}: firmware differs from host core by {diff}");

        let seq = t.next_seq();
        let bad = poison(&inputs);
        let good = frame(&HostMsg::Step { seq, inputs: bad });
        match k % 6 {
            0 => {
                // One flipped bit inside the frame body: CRC (or COBS) fails.
                let mut f = good.clone();
                let i = f.len() / 2;
                f[i] ^= 0x10;
                if f[i] == 0 {
                    f[i] = 0x33;
                }
                t.send_raw(&f).unwrap();
                let c = expect_error(&mut t, &[LinkError::Crc, LinkError::Cobs], seq);
                *counts
                    .entry(if c == LinkError::Crc { "crc" } else { "cobs" })
                    .or_default() += 1;
            }
            1 => {
                // Truncated: three bytes, shorter than the CRC alone.
                t.send_raw(&cobs(&[0x11, 0x22, 0x33])).unwrap();
                expect_error(&mut t, &[LinkError::Truncated], seq);
                *counts.entry("truncated").or_default() += 1;
            }
            2 => {
                // Cut in the middle: the rest of the frame never comes.
                let mut f = good[..good.len() / 2].to_vec();
                f.push(0);
                let c = expect_error_after(&mut t, &f, &[LinkError::Crc, LinkError::Cobs], seq);
                *counts
                    .entry(if c == LinkError::Crc { "crc" } else { "cobs" })
                    .or_default() += 1;
            }
            3 => {
                // Oversized: more than MAX_FRAME_LEN bytes without a delimiter.
                let mut f = vec![0x5A; MAX_FRAME_LEN + 100];
                f.push(0);
                expect_error_after(&mut t, &f, &[LinkError::Oversized], seq);
                *counts.entry("oversized").or_default() += 1;
            }
            4 => {
                // A good CRC over bytes that are no message (unknown tag 200).
                let mut raw = vec![200u8, 1, 2, 3];
                raw.extend_from_slice(&crc32(&raw.clone()).to_le_bytes());
                expect_error_after(&mut t, &cobs(&raw), &[LinkError::Decode], seq);
                *counts.entry("decode").or_default() += 1;
            }
            _ => {
                // A perfect frame with the wrong sequence number (a replay).
                let f = frame(&HostMsg::Step {
                    seq: seq.wrapping_add(7),
                    inputs: bad,
                });
                expect_error_after(&mut t, &f, &[LinkError::OutOfSequence], seq);
                *counts.entry("out_of_sequence").or_default() += 1;
            }
        }
    }
    if link == LinkKind::Ethernet {
        // A packet of another EtherType carrying a perfect frame: not ours,
        // dropped unanswered and uncounted by the firmware's pipe.
        let seq = t.next_seq();
        let f = frame(&HostMsg::Step {
            seq,
            inputs: poison(&base),
        });
        let mut p = pma_host_sim::pil::link_packet(&f);
        p[12] = 0x08;
        p[13] = 0x00;
        t.send_packet(&p).unwrap();
    }
    // The controller state was untouched: the next steps still match.
    for inputs in adversarial_inputs(&params).iter().step_by(97).take(20) {
        let (out, _) = t.step(inputs).unwrap();
        valid += 1;
        assert!(compare_outputs(&out, &reference.step(inputs)).0);
    }
    let s = t.stats().unwrap();
    valid += 1;
    let c = s.counters;
    let n = |k: &str| counts.get(k).copied().unwrap_or(0);
    assert_eq!(c.crc, n("crc"));
    assert_eq!(c.cobs, n("cobs"));
    assert_eq!(c.truncated, n("truncated"));
    assert_eq!(c.oversized, n("oversized"));
    assert_eq!(c.decode, n("decode"));
    assert_eq!(c.out_of_sequence, n("out_of_sequence"));
    assert_eq!(c.accepted, valid);
    assert_eq!(
        c.crc + c.cobs + c.truncated + c.oversized + c.decode + c.out_of_sequence,
        12
    );
    assert_eq!(
        t.host_counters.rejected(),
        0,
        "the firmware's frames were clean"
    );
    t.shutdown().unwrap();
}

fn expect_error_after(t: &mut Target, bytes: &[u8], want: &[LinkError], seq: u32) -> LinkError {
    t.send_raw(bytes).unwrap();
    expect_error(t, want, seq)
}

#[test]
fn a_silent_link_commands_the_safe_state_within_the_timeout() {
    silent_link(LinkKind::Uart);
}

#[test]
fn a_silent_ethernet_link_commands_the_safe_state_within_the_timeout() {
    silent_link(LinkKind::Ethernet);
}

fn silent_link(link: LinkKind) {
    let test = format!("silent_link_{}", link.name());
    let Some(mut t) = start_link_or_skip(&test, &firmware_elf(None), link) else {
        return;
    };
    let params = Params::vt642();
    assert!(t.configure(&params).unwrap());
    let mut reference: Pma = Pma::new(params.validate().unwrap());
    let mut inputs = nominal_inputs(&params);
    inputs.traction_power_request_w = 3.0e5;
    inputs.vehicle_speed_mps = 12.0;
    let (last, _) = t.step(&inputs).unwrap();
    assert!(compare_outputs(&last, &reference.step(&inputs)).0);
    let timeout_us = u64::from(t.hello.link_timeout_ms) * 1000;
    assert!(timeout_us > 0);

    // Send nothing: the next frame must be the timeout, unsolicited.
    let msg = t.recv().expect("a timeout frame");
    let TargetMsg::Timeout {
        expected_seq,
        silent_us,
        outputs,
    } = msg
    else {
        panic!("expected a timeout frame, got {msg:?}");
    };
    assert_eq!(expected_seq, t.next_seq());
    // Fired at the timeout, not before, and within one idle poll (at most
    // 10,000 instructions = 10 µs of virtual time) plus one frame's handling
    // after it.
    let silent_us = u64::from(silent_us);
    assert!(silent_us >= timeout_us, "fired early: {silent_us} µs");
    assert!(
        silent_us <= timeout_us + 1_000,
        "fired late: {silent_us} µs > {timeout_us} µs + 1 ms"
    );
    // The safe state: no MG torque, no traction, clutch open, flags set.
    assert!(compare_outputs(&outputs, &link_safe_outputs(&last)).0);
    assert_eq!(outputs.mode, Mode::Safe);
    assert!(outputs.faults.contains(FaultFlags::LINK_TIMEOUT));
    assert!(outputs.faults.contains(FaultFlags::SAFE_MODE));
    for u in &outputs.units {
        assert_eq!(u.mg_power_w, 0.0);
        assert_eq!(u.engine_power_w, 0.0);
        assert!(!u.clutch_closed);
    }
    // The timeout did not touch the controller: the next step matches the host.
    inputs.vehicle_speed_mps = 12.5;
    let (out, _) = t.step(&inputs).unwrap();
    let want: Outputs = reference.step(&inputs);
    assert!(compare_outputs(&out, &want).0);
    assert!(!out.faults.contains(FaultFlags::LINK_TIMEOUT));
    let s = t.stats().unwrap();
    assert!(s.counters.timeouts >= 1);
    t.shutdown().unwrap();
}

#[test]
fn the_step_counter_counts_instructions() {
    let Some(mut t) = start_or_skip("calibration") else {
        return;
    };
    let res = t.resolution();
    assert_eq!(res, 40, "mps2-an386: 25 MHz SysTick, 1 ns per instruction");
    for n in [1_000u32, 37_777, 1_000_000] {
        let measured = i64::from(t.calibrate(n).unwrap());
        let exact = 2 * i64::from(n);
        // The loop plus the two counter reads around it, within one tick.
        assert!(
            (measured - exact).abs() <= i64::from(res),
            "{n} iterations: {measured} instructions measured, {exact} executed"
        );
    }
    t.shutdown().unwrap();
}

#[test]
fn a_panic_in_a_debug_build_commands_the_safe_state() {
    // The debug firmware built with `deliberate-panic` indexes a 3-entry table
    // with unit 0's gear: gear 3 panics. (Release builds cannot panic: that is
    // the link-time proof, `cargo xtask firmware`.)
    let elf = std::env::var_os("PMA_FIRMWARE_PANIC_ELF")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../pma-firmware/target/debug-panic/thumbv7em-none-eabihf/debug/pma-firmware")
        });
    let Some(mut t) = start_elf_or_skip("debug_panic", &elf) else {
        return;
    };
    let params = Params::vt642();
    assert!(t.configure(&params).unwrap());
    let mut inputs = nominal_inputs(&params);
    inputs.units[0].gear = 1;
    t.step(&inputs).expect("gear 1 does not panic");
    inputs.units[0].gear = 3;
    let seq = t.take_seq();
    t.send_msg(&HostMsg::Step { seq, inputs }).unwrap();
    let msg = loop {
        match t.recv().expect("a frame after the panic") {
            TargetMsg::Timeout { .. } => continue,
            m => break m,
        }
    };
    let TargetMsg::Panicked { outputs } = msg else {
        panic!("expected the panic frame, got {msg:?}");
    };
    assert_eq!(outputs.mode, Mode::Safe);
    assert!(outputs.faults.contains(FaultFlags::SAFE_MODE));
    for u in &outputs.units {
        assert_eq!(u.mg_power_w, 0.0);
        assert_eq!(u.engine_power_w, 0.0);
        assert!(!u.clutch_closed);
    }
}

/// Where the wall time of a PiL step goes (a measurement, nothing asserted
/// on time): frame sizes both ways, round trips of a small frame (Stats) and
/// of Step frames, on each link. `cargo test --release -p pma-tests --test
/// pil_link -- --ignored --nocapture link_timing`.
#[test]
#[ignore = "a measurement: run with --ignored --nocapture"]
fn link_timing() {
    for link in [LinkKind::Ethernet, LinkKind::Uart] {
        let Some(mut t) = start_link_or_skip("link_timing", &firmware_elf(None), link) else {
            return;
        };
        let params = Params::vt642();
        assert!(t.configure(&params).unwrap());
        let base = nominal_inputs(&params);
        let mut f = [0u8; MAX_FRAME_LEN];
        let step_len = encode(
            &HostMsg::Step {
                seq: 1,
                inputs: base,
            },
            &mut f,
        )
        .unwrap();
        let stats_len = encode(&HostMsg::Stats { seq: 1 }, &mut f).unwrap();
        let n = 500;
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            t.stats().unwrap();
        }
        let stats_s = t0.elapsed().as_secs_f64() / f64::from(n);
        let mut out_len = 0;
        let t0 = std::time::Instant::now();
        for k in 0..n {
            let mut i = base;
            i.traction_power_request_w = 1.0e5 + 10.0 * k as f32;
            let (o, count) = t.step(&i).unwrap();
            out_len = encode(
                &TargetMsg::Outputs {
                    seq: 1,
                    outputs: o,
                    step_count: count,
                },
                &mut f,
            )
            .unwrap();
        }
        let step_s = t0.elapsed().as_secs_f64() / f64::from(n);
        let t0 = std::time::Instant::now();
        t.calibrate(50_000_000).unwrap();
        let mips = 100.0 / t0.elapsed().as_secs_f64();
        eprintln!(
            "{}: frames Step {step_len} B, Outputs {out_len} B, Stats request {stats_len} B; \
             wall per round trip: Stats {:.1} us, Step {:.1} us; TCG {mips:.0} M instructions/s",
            link.name(),
            stats_s * 1e6,
            step_s * 1e6
        );
        t.shutdown().unwrap();
    }
}

/// One step on both sides; the outputs must be bit-identical.
fn step_both(t: &mut Target, reference: &mut Pma, inputs: &Inputs, what: &str) {
    let (out, _) = t.step(inputs).expect("step");
    let want = reference.step(inputs);
    assert!(
        compare_outputs(&out, &want).0,
        "{what}: {out:?} vs {want:?}"
    );
}

#[test]
fn the_learnt_state_survives_a_reset_and_a_corrupted_image_is_refused() {
    use pma_core::learnt::LearntError;
    use pma_core::wire::{EcuFault, ResetCause};
    let elf = firmware_elf(None);
    let Some(mut t) = start_link_or_skip("retained_state", &elf, LinkKind::Ethernet) else {
        return;
    };
    let boot = t.hello.boot;
    assert_eq!(boot.cause, ResetCause::PowerOn);
    assert_eq!(boot.refused, Some(LearntError::Absent));
    assert_eq!((boot.resets, boot.images_refused), (0, 0));
    let p = Params::vt642().validate().unwrap();
    assert!(t.configure(p.params()).unwrap());
    let mut reference: Pma = Pma::new(p);
    let inputs = nominal_inputs(p.params());
    for _ in 0..50 {
        step_both(&mut t, &mut reference, &inputs, "before the reset");
    }
    let learnt = reference.learnt_state();
    assert!(
        learnt.rho_started,
        "50 steps start the charge-factor accounts"
    );
    assert_ne!(learnt, Pma::<64>::new(p).learnt_state());

    // Reset: the image is valid and restored; the host core does the same.
    t.ecu_fault(EcuFault::Reset).unwrap();
    let boot = t.await_reboot(&elf).unwrap();
    assert_eq!(boot.cause, ResetCause::Software);
    assert_eq!(
        (boot.resets, boot.refused, boot.images_refused),
        (1, None, 0)
    );
    assert!(t.configure(p.params()).unwrap());
    reference = Pma::new(p);
    reference.restore(&learnt).unwrap();
    for _ in 0..5 {
        step_both(&mut t, &mut reference, &inputs, "after the reset");
    }

    // One bit of the image flipped: refused, counted, defaults used.
    t.ecu_fault(EcuFault::CorruptRetainedAndReset).unwrap();
    let boot = t.await_reboot(&elf).unwrap();
    assert_eq!(boot.cause, ResetCause::Software);
    assert_eq!(boot.resets, 2);
    assert_eq!(boot.refused, Some(LearntError::Crc));
    assert_eq!(boot.images_refused, 1);
    assert!(t.configure(p.params()).unwrap());
    reference = Pma::new(p);
    for _ in 0..5 {
        step_both(&mut t, &mut reference, &inputs, "after a refused image");
    }

    // A hang: the watchdog resets the core, the state written after the
    // last step is restored.
    let learnt = reference.learnt_state();
    t.ecu_fault(EcuFault::Hang).unwrap();
    let boot = t.await_reboot(&elf).unwrap();
    assert_eq!(boot.cause, ResetCause::Watchdog);
    assert_eq!(
        (boot.resets, boot.refused, boot.images_refused),
        (3, None, 1)
    );
    assert!(t.configure(p.params()).unwrap());
    reference = Pma::new(p);
    reference.restore(&learnt).unwrap();
    step_both(&mut t, &mut reference, &inputs, "after the watchdog reset");
    t.shutdown().unwrap();
}
