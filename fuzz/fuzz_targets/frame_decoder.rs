//! cargo-fuzz target: the link's frame decoder on arbitrary byte streams.
//!
//! Properties (as in `tests/tests/fuzz_wire.rs`): no panic; every accepted
//! message re-encodes to a frame that decodes to the same bytes; after the
//! input, a delimiter and a valid frame decode to that frame's message.
#![no_main]

use libfuzzer_sys::fuzz_target;
use pma_core::wire::{encode, FrameDecoder, HostMsg, TargetMsg, MAX_FRAME_LEN};

fn reencode(m: &HostMsg) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME_LEN];
    let n = encode(m, &mut buf).expect("an accepted message fits a frame");
    buf[..n].to_vec()
}

fuzz_target!(|data: &[u8]| {
    let mut host = FrameDecoder::new();
    let mut target = FrameDecoder::new();
    for &b in data {
        if let Some(Ok(m)) = host.push::<HostMsg>(b) {
            let f = reencode(&m);
            let mut rx = FrameDecoder::new();
            let back: Vec<_> = f.iter().filter_map(|&b| rx.push::<HostMsg>(b)).collect();
            assert_eq!(back.len(), 1);
            let again = back[0]
                .as_ref()
                .map(reencode)
                .expect("re-encoded message decodes");
            assert_eq!(again, f);
        }
        let _ = target.push::<TargetMsg>(b);
    }
    // resynchronisation
    let good = reencode(&HostMsg::Stats { seq: 42 });
    let mut last = None;
    for &b in core::iter::once(&0u8).chain(good.iter()) {
        if let Some(r) = host.push::<HostMsg>(b) {
            last = Some(r);
        }
    }
    assert_eq!(last, Some(Ok(HostMsg::Stats { seq: 42 })));
});
