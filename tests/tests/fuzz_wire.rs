//! Bounded fuzzing of the link's frame decoder,
//! [`pma_core::wire::FrameDecoder`], with proptest on stable.
//!
//! * arbitrary byte streams: the decoder never panics, and every message it
//!   accepts re-encodes to a frame that decodes to the same bytes (nothing
//!   half-decoded gets through);
//! * mutated valid frames (bit flips, dropped, inserted or replaced bytes,
//!   truncation): the decoder never panics and never accepts a message other
//!   than the original (the CRC-32 lets a corrupted frame through with
//!   probability 2⁻³², which a bounded run does not reach);
//! * resynchronisation: after any garbage, a delimiter and a valid frame
//!   decode to the original message.
//!
//! Cases per property: `PROPTEST_CASES` if set, else [`DEFAULT_CASES`]
//! (`cargo xtask fuzz` runs more). The cargo-fuzz target of the same
//! properties is `fuzz/fuzz_targets/frame_decoder.rs`.

use pma_core::signals::{BatteryInputs, Inputs, UnitInputs, MAX_UNITS};
use pma_core::wire::{encode, FrameDecoder, HostMsg, TargetMsg, MAX_FRAME_LEN};
use proptest::prelude::*;

/// Cases per property in CI.
pub const DEFAULT_CASES: u32 = 2000;

fn config() -> ProptestConfig {
    pma_tests::proptest_config(DEFAULT_CASES)
}

fn frame(m: &HostMsg) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    match encode(m, &mut buf) {
        Ok(n) => buf[..n].to_vec(),
        Err(e) => panic!("encode: {e:?}"),
    }
}

fn frame_target(m: &TargetMsg) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    match encode(m, &mut buf) {
        Ok(n) => buf[..n].to_vec(),
        Err(e) => panic!("encode: {e:?}"),
    }
}

type Decoded<T> = Vec<Result<T, pma_core::wire::LinkError>>;

/// Feeds `bytes` to a host-message decoder, returns every result it gave.
fn feed(bytes: &[u8]) -> Decoded<HostMsg> {
    let mut rx = FrameDecoder::new();
    bytes
        .iter()
        .filter_map(|&b| rx.push::<HostMsg>(b))
        .collect()
}

/// As [`feed`] for target messages.
fn feed_target(bytes: &[u8]) -> Decoded<TargetMsg> {
    let mut rx = FrameDecoder::new();
    bytes
        .iter()
        .filter_map(|&b| rx.push::<TargetMsg>(b))
        .collect()
}

fn f32_any() -> impl Strategy<Value = f32> {
    prop_oneof![
        any::<f32>(),
        Just(f32::NAN),
        Just(f32::INFINITY),
        -1e6f32..1e6f32
    ]
}

fn inputs() -> impl Strategy<Value = Inputs> {
    (
        f32_any(),
        f32_any(),
        prop::array::uniform4((f32_any(), f32_any(), any::<u8>(), any::<bool>())),
        prop::array::uniform4((f32_any(), f32_any(), f32_any(), any::<bool>())),
    )
        .prop_map(|(req, v, units, bats)| {
            let mut x = Inputs {
                traction_power_request_w: req,
                vehicle_speed_mps: v,
                ..Inputs::default()
            };
            for i in 0..MAX_UNITS {
                let (a, b, g, c) = units[i];
                x.units[i] = UnitInputs {
                    engine_speed_radps: a,
                    mg_max_motor_power_w: b,
                    gear: g,
                    clutch_closed: c,
                    ..UnitInputs::default()
                };
                let (s, u, cur, con) = bats[i];
                x.batteries[i] = BatteryInputs {
                    soc: s,
                    voltage_v: u,
                    current_a: cur,
                    connected: con,
                    ..BatteryInputs::default()
                };
            }
            x
        })
}

fn host_msg() -> impl Strategy<Value = HostMsg> {
    prop_oneof![
        (any::<u32>(), inputs()).prop_map(|(seq, inputs)| HostMsg::Step { seq, inputs }),
        any::<u32>().prop_map(|seq| HostMsg::Stats { seq }),
        any::<u32>().prop_map(|seq| HostMsg::Shutdown { seq }),
        (any::<u32>(), any::<u32>())
            .prop_map(|(seq, iterations)| HostMsg::Calibrate { seq, iterations }),
    ]
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Drop(usize),
    Insert(usize, u8),
    Replace(usize, u8),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<usize>().prop_map(Mutation::Drop),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Replace(i, b)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

/// Applies `m` to the frame body (the final delimiter is kept, so the
/// decoder is asked to judge the damaged frame). Returns false when the
/// mutation leaves the bytes unchanged.
fn mutate(f: &mut Vec<u8>, m: &Mutation) -> bool {
    let body = f.len().saturating_sub(1);
    if body == 0 {
        return false;
    }
    let before = f.clone();
    match *m {
        Mutation::Flip(i, bit) => f[i % body] ^= 1 << bit,
        Mutation::Drop(i) => {
            f.remove(i % body);
        }
        Mutation::Insert(i, b) => f.insert(i % body, b),
        Mutation::Replace(i, b) => f[i % body] = b,
        Mutation::Truncate(i) => {
            let keep = i % body;
            f.truncate(keep);
            f.push(0);
        }
    }
    *f != before
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_streams_never_panic_and_accept_only_whole_messages(
        bytes in prop::collection::vec(any::<u8>(), 0..3 * MAX_FRAME_LEN)
    ) {
        for r in feed(&bytes).into_iter().flatten() {
            let again = frame(&r);
            let back = feed(&again);
            prop_assert_eq!(back.len(), 1);
            match &back[0] {
                Ok(m) => prop_assert_eq!(frame(m), again),
                Err(e) => prop_assert!(false, "re-encoded message rejected: {:?}", e),
            }
        }
        for r in feed_target(&bytes).into_iter().flatten() {
            let again = frame_target(&r);
            let back = feed_target(&again);
            prop_assert_eq!(back.len(), 1);
            prop_assert!(back[0].is_ok());
        }
    }

    #[test]
    fn mutated_frames_are_rejected(msg in host_msg(), muts in prop::collection::vec(mutation(), 1..4)) {
        let original = frame(&msg);
        let mut f = original.clone();
        let mut changed = false;
        for m in &muts {
            changed |= mutate(&mut f, m);
        }
        prop_assume!(changed && f != original);
        for got in feed(&f).into_iter().flatten() {
            prop_assert_eq!(frame(&got), original.clone(), "a corrupted frame decoded to another message");
        }
    }

    #[test]
    fn decoder_resynchronises_after_garbage(
        garbage in prop::collection::vec(any::<u8>(), 0..2 * MAX_FRAME_LEN),
        msg in host_msg()
    ) {
        let good = frame(&msg);
        let mut stream = garbage;
        stream.push(0);
        stream.extend_from_slice(&good);
        let results = feed(&stream);
        match results.last() {
            Some(Ok(m)) => prop_assert_eq!(frame(m), good),
            other => prop_assert!(false, "valid frame after garbage not decoded: {:?}", other),
        }
    }
}
