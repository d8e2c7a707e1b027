//! End-to-end protection for CAN frames, after AUTOSAR E2E profile 1: a
//! CRC-8 (SAE J1850, polynomial 0x1D) over a per-message data id and the
//! payload, and a 4-bit rolling counter. The building block of the wire
//! protocol (docs/can-protocol.md); no message layout lives here, and the counter is
//! read with the message's period in [`crate::protocol::stream`].
//!
//! Frame layout: byte 0 is the CRC; the low nibble of byte 1 is the counter
//! (its high nibble and the remaining bytes are the message's). The CRC runs
//! over the data id (low byte, then high byte) and bytes 1.. of the frame.

use crate::SharedError;

/// The table-driven CRC-8 SAE J1850 (the `crc` crate's catalogue entry),
/// built at compile time.
const J1850: crc::Crc<u8> = crc::Crc::<u8>::new(&crc::CRC_8_SAE_J1850);

/// CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF
/// (check value of "123456789": 0x4B).
pub fn crc8_j1850(chunks: &[&[u8]]) -> u8 {
    let mut digest = J1850.digest();
    for chunk in chunks {
        digest.update(chunk);
    }
    digest.finalize()
}

/// `SHIFTS[k][x]`: the CRC register (without the initial value and the
/// final XOR) after the byte `x` and then `k` zero bytes. The register
/// update `r -> TABLE[r ^ b]` is linear over GF(2), so `n` bytes fold in at
/// once: `r' = SHIFTS[n - 1][r ^ b0] ^ SHIFTS[n - 2][b1] ^ .. ^ SHIFTS[0][b(n-1)]`,
/// the same register as `n` single-byte steps. `SHIFTS[0]` is the `crc`
/// crate's byte table. Four at a time cut the chain of dependent lookups per
/// frame from nine to four (1 KB of tables).
const SHIFTS: [[u8; 256]; 4] = shift_tables();

const fn shift_tables() -> [[u8; 256]; 4] {
    let mut tables = [[0u8; 256]; 4];
    let mut x = 0;
    while x < 256 {
        let mut r = x as u8;
        let mut bit = 0;
        while bit < 8 {
            r = if r & 0x80 != 0 {
                (r << 1) ^ 0x1D
            } else {
                r << 1
            };
            bit += 1;
        }
        tables[0][x] = r;
        x += 1;
    }
    let mut k = 1;
    while k < 4 {
        let mut x = 0;
        while x < 256 {
            tables[k][x] = tables[0][tables[k - 1][x] as usize];
            x += 1;
        }
        k += 1;
    }
    tables
}

/// The CRC register after `bytes`, four, then two, then one at a time.
fn update(mut r: u8, bytes: &[u8]) -> u8 {
    let t = &SHIFTS;
    let mut fours = bytes.chunks_exact(4);
    for b in &mut fours {
        r = t[3][usize::from(r ^ b[0])]
            ^ t[2][usize::from(b[1])]
            ^ t[1][usize::from(b[2])]
            ^ t[0][usize::from(b[3])];
    }
    let mut twos = fours.remainder().chunks_exact(2);
    for b in &mut twos {
        r = t[1][usize::from(r ^ b[0])] ^ t[0][usize::from(b[1])];
    }
    for &b in twos.remainder() {
        r = t[0][usize::from(r ^ b)];
    }
    r
}

/// [`crc8_j1850`] of the data id and the frame's bytes 1.., by [`SHIFTS`].
fn frame_crc(data_id: u16, frame: &[u8]) -> u8 {
    let [low, high] = data_id.to_le_bytes();
    let t = &SHIFTS;
    let r = t[1][usize::from(0xFF ^ low)] ^ t[0][usize::from(high)];
    update(r, &frame[1..]) ^ 0xFF
}

/// Writes `counter` (mod 16) and the CRC into a frame of 2..=8 bytes whose
/// message bytes (byte 1's high nibble, bytes 2..) are already in place.
pub fn protect(data_id: u16, counter: u8, frame: &mut [u8]) -> Result<(), SharedError> {
    if !(2..=8).contains(&frame.len()) {
        return Err(SharedError::FrameLength(frame.len() as u8));
    }
    frame[1] = (frame[1] & 0xF0) | (counter & 0x0F);
    frame[0] = frame_crc(data_id, frame);
    Ok(())
}

/// [`protect`] for a frame of `len` (2..=8) bytes held as its
/// little-endian word: the same bytes, without a byte written to memory and
/// read back as part of a word (a store-forwarding stall on every frame).
pub(crate) fn protect_word(data_id: u16, counter: u8, word: u64, len: usize) -> u64 {
    // The message table's lengths are 2..=8 (tested in the codec); a
    // wrong one would protect bytes beyond the frame, so catch it in tests.
    debug_assert!((2..=8).contains(&len), "frame length {len}");
    let word = (word & !0x0F00) | (u64::from(counter & 0x0F) << 8);
    let crc = frame_crc(data_id, &word.to_le_bytes()[..len.clamp(2, 8)]);
    (word & !0xFF) | u64::from(crc)
}

/// Checks a received frame's CRC; returns its counter.
pub fn check(data_id: u16, frame: &[u8]) -> Result<u8, SharedError> {
    if !(2..=8).contains(&frame.len()) {
        return Err(SharedError::FrameLength(frame.len() as u8));
    }
    let computed = frame_crc(data_id, frame);
    if computed != frame[0] {
        return Err(SharedError::FrameCrc {
            stored: frame[0],
            computed,
        });
    }
    Ok(frame[1] & 0x0F)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc8_j1850_matches_its_check_value() {
        assert_eq!(crc8_j1850(&[b"123456789"]), 0x4B);
        assert_eq!(crc8_j1850(&[b"1234", b"56789"]), 0x4B);
    }

    /// The next of a xorshift sequence: pseudo-random test contents
    /// without a dependency.
    fn xorshift(state: &mut u64) -> u64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        *state
    }

    #[test]
    fn the_frame_crc_is_the_catalogue_crc() {
        // Every data id byte pair's low byte and every frame length, over
        // pseudo-random contents.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        for round in 0..20_000u32 {
            let state = xorshift(&mut state);
            let bytes = state.to_le_bytes();
            let data_id = (round as u16).wrapping_mul(0x9E37) ^ u16::from(bytes[7]);
            let len = 2 + (round as usize % 7);
            let frame = &bytes[..len];
            assert_eq!(
                frame_crc(data_id, frame),
                crc8_j1850(&[&data_id.to_le_bytes(), &frame[1..]]),
                "{data_id:#x} {frame:?}"
            );
        }
    }

    #[test]
    fn the_word_protection_writes_the_bytes_of_the_slice_protection() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for round in 0..20_000u32 {
            let state = xorshift(&mut state);
            let len = 2 + (round % 7) as usize;
            // A message leaves the bytes beyond its length zero.
            let word = state & (u64::MAX >> (8 * (8 - len)));
            let (data_id, counter) = ((state >> 20) as u16, (state >> 40) as u8);
            let mut bytes = word.to_le_bytes();
            protect(data_id, counter, &mut bytes[..len]).unwrap();
            assert_eq!(
                protect_word(data_id, counter, word, len).to_le_bytes(),
                bytes,
                "{data_id:#x} {counter} {word:#x} {len}"
            );
        }
    }

    #[test]
    fn protected_frame_bytes_are_frozen() {
        let mut frame = [0u8, 0x50, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66];
        protect(0x0123, 7, &mut frame).unwrap();
        let expected_crc =
            crc8_j1850(&[&[0x23, 0x01], &[0x57, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66]]);
        assert_eq!(frame[1], 0x57);
        assert_eq!(frame[0], expected_crc);
        assert_eq!(frame[0], 0x48, "frozen: the CRC of this frame");
        assert_eq!(check(0x0123, &frame), Ok(7));
    }

    #[test]
    fn every_single_bit_flip_and_a_wrong_data_id_are_caught() {
        let mut frame = [0u8, 0x00, 1, 2, 3, 4, 5, 6];
        protect(0x0042, 3, &mut frame).unwrap();
        for byte in 0..8 {
            for bit in 0..8 {
                let mut bad = frame;
                bad[byte] ^= 1 << bit;
                assert!(check(0x0042, &bad).is_err(), "flip {byte}.{bit} not caught");
            }
        }
        assert!(check(0x0043, &frame).is_err());
        assert_eq!(check(0x0042, &frame[..1]), Err(SharedError::FrameLength(1)));
        assert_eq!(
            protect(0, 0, &mut [0u8; 9]),
            Err(SharedError::FrameLength(9))
        );
    }
}
