//! The retained image of the controller's learnt state
//! ([`crate::learnt::LearntState`]): fixed layout, little-endian fields, a
//! magic word, a version and the link's CRC-32 ([`super::crc32`]). The
//! firmware keeps it in RAM that survives a reset; a corrupted image is
//! refused, never used.

use crate::learnt::{LearntError, LearntState};

/// Layout version of the retained image; bump it on any change of
/// [`LearntState`] or of the image layout.
pub const IMAGE_VERSION: u16 = 1;
/// Magic word at the start of a retained image ("PMAL", little-endian).
pub const IMAGE_MAGIC: u32 = u32::from_le_bytes(*b"PMAL");
/// Length of a retained image, bytes: magic 4, version 2, flags 2, four
/// `f32` 16, CRC 4 (whole words, for the retained RAM).
pub const IMAGE_LEN: usize = 28;
const CRC_AT: usize = IMAGE_LEN - 4;

/// The retained image of `s` (little-endian fields, CRC-32 over the first
/// `IMAGE_LEN - 4` bytes in the last four).
pub fn encode_image(s: &LearntState) -> [u8; IMAGE_LEN] {
    let mut b = [0u8; IMAGE_LEN];
    let flags = u16::from(s.rho_started) | (u16::from(s.charging) << 1);
    let fields: [[u8; 4]; 4] = [
        s.stored_j.to_le_bytes(),
        s.fuel_j.to_le_bytes(),
        s.rho.to_le_bytes(),
        s.f_rec.to_le_bytes(),
    ];
    b[0..4].copy_from_slice(&IMAGE_MAGIC.to_le_bytes());
    b[4..6].copy_from_slice(&IMAGE_VERSION.to_le_bytes());
    b[6..8].copy_from_slice(&flags.to_le_bytes());
    let mut at = 8;
    for f in fields {
        b[at..at + 4].copy_from_slice(&f);
        at += 4;
    }
    let crc = super::crc32(&b[..CRC_AT]);
    b[CRC_AT..].copy_from_slice(&crc.to_le_bytes());
    b
}

/// Reads a retained image: its magic, version and CRC; the values are
/// checked by [`LearntState::validate`] when restored.
///
/// # Errors
/// [`LearntError::Absent`], [`LearntError::Version`], [`LearntError::Crc`],
/// [`LearntError::OutOfRange`] for unknown flag bits.
pub fn decode_image(b: &[u8; IMAGE_LEN]) -> Result<LearntState, LearntError> {
    let word = |at: usize| [b[at], b[at + 1], b[at + 2], b[at + 3]];
    if u32::from_le_bytes(word(0)) != IMAGE_MAGIC {
        return Err(LearntError::Absent);
    }
    if u16::from_le_bytes([b[4], b[5]]) != IMAGE_VERSION {
        return Err(LearntError::Version);
    }
    if super::crc32(&b[..CRC_AT]) != u32::from_le_bytes(word(CRC_AT)) {
        return Err(LearntError::Crc);
    }
    let flags = u16::from_le_bytes([b[6], b[7]]);
    if flags & !0b11 != 0 {
        return Err(LearntError::OutOfRange);
    }
    let f = |at: usize| f32::from_le_bytes(word(at));
    Ok(LearntState {
        stored_j: f(8),
        fuel_j: f(12),
        rho: f(16),
        f_rec: f(20),
        rho_started: flags & 1 != 0,
        charging: flags & 2 != 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learnt::tests::sample;

    #[test]
    fn image_round_trips() {
        let img = encode_image(&sample());
        assert_eq!(&img[0..4], b"PMAL");
        assert_eq!(decode_image(&img), Ok(sample()));
    }

    #[test]
    fn corrupted_image_is_refused() {
        let img = encode_image(&sample());
        // Every single-bit flip anywhere in the image is refused.
        for byte in 0..IMAGE_LEN {
            for bit in 0..8 {
                let mut c = img;
                c[byte] ^= 1 << bit;
                let r = decode_image(&c);
                assert!(r.is_err(), "flip of byte {byte} bit {bit} accepted");
                let expect = match byte {
                    0..=3 => LearntError::Absent,
                    4..=5 => LearntError::Version,
                    _ => LearntError::Crc,
                };
                assert_eq!(r, Err(expect), "byte {byte} bit {bit}");
            }
        }
        // RAM at power-on (zeros) is no image.
        assert_eq!(decode_image(&[0; IMAGE_LEN]), Err(LearntError::Absent));
        // A consistent image with an unknown flag is refused too.
        let mut f = img;
        f[6] |= 0b100;
        let crc = crate::wire::crc32(&f[..CRC_AT]);
        f[CRC_AT..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(decode_image(&f), Err(LearntError::OutOfRange));
    }
}
