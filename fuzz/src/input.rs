//! Turning fuzz bytes into frames, and a small deterministic generator for
//! the seeded runs.

use canid_shared::e2e;
use canid_shared::protocol::{CanFrame, MESSAGES};

/// Reads the bytes front to back.
#[derive(Debug)]
pub struct Bytes<'a>(pub &'a [u8]);

impl Bytes<'_> {
    /// The next byte, if any.
    pub fn byte(&mut self) -> Option<u8> {
        let (&b, rest) = self.0.split_first()?;
        self.0 = rest;
        Some(b)
    }

    /// The next frame: a selector byte (a canid id most of the time, so
    /// the decoders past the id check are reached), a length and the data.
    pub fn frame(&mut self) -> Option<CanFrame> {
        let selector = self.byte()?;
        let id = match MESSAGES.get(usize::from(selector % 10)) {
            Some(m) => m.id,
            None => u16::from(self.byte()?) << 3 | u16::from(selector >> 5),
        };
        let len = usize::from(self.byte()? % 9);
        let mut data = [0u8; 8];
        for d in data.iter_mut().take(len) {
            *d = self.byte()?;
        }
        CanFrame::standard(id & 0x7FF, &data[..len])
    }

    /// The next frame of a canid message with any payload but a valid
    /// CRC (random payloads would almost never get past the CRC): the
    /// decoders see every raw value, "not available" codes and undefined
    /// codes included.
    pub fn protected_frame(&mut self) -> Option<CanFrame> {
        let spec = &MESSAGES[usize::from(self.byte()?) % MESSAGES.len()];
        let len = usize::from(spec.len);
        let mut data = [0u8; 8];
        for d in data.iter_mut().take(len).skip(1) {
            *d = self.byte()?;
        }
        let counter = data[1];
        e2e::protect(spec.data_id, counter, &mut data[..len]).ok()?;
        CanFrame::standard(spec.id, &data[..len])
    }

    /// A raw or a protected frame, as the next byte says.
    pub fn any_frame(&mut self) -> Option<CanFrame> {
        if self.byte()? & 1 == 0 {
            self.frame()
        } else {
            self.protected_frame()
        }
    }
}

/// xorshift64*: the seeded runs' source of bytes (reproducible).
#[derive(Debug, Clone)]
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A number in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// `len` random bytes.
    pub fn bytes(&mut self, len: usize) -> Vec<u8> {
        (0..len).map(|_| self.next_u64() as u8).collect()
    }
}
