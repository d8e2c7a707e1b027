//! GIF's LZW coder for a small alphabet, with the dictionary as a flat
//! table (`code * alphabet + symbol`) instead of a search tree: one load per
//! input byte. The animation's frames are mostly long runs of the
//! transparent index; on them this is several times faster than the `gif`
//! crate's general coder (weezl), which costs most of an animation's time.
//!
//! The code follows giflib's encoder (`EGifCompressLine`): codes are written
//! least significant bit first, the code size grows when the next free code
//! no longer fits, and a clear code restarts the dictionary when it is full.

/// The largest code.
const MAX_CODE: u16 = 4095;

/// An LZW coder for symbols below `1 << min_code_size`.
#[derive(Debug)]
pub struct Lzw {
    min_code_size: u8,
    /// `table[code * alphabet + symbol]`: the code of that string, 0 if none
    /// (no string gets code 0: new codes start above the clear code).
    table: Vec<u16>,
    /// The slots set since the table was last cleared (clearing only them
    /// is much cheaper than clearing the table).
    used: Vec<usize>,
}

impl Lzw {
    /// A coder for `min_code_size` bits per symbol (2 to 8, as in a GIF).
    pub fn new(min_code_size: u8) -> Lzw {
        let min_code_size = min_code_size.clamp(2, 8);
        Lzw {
            min_code_size,
            table: vec![0; (MAX_CODE as usize + 1) << min_code_size],
            used: Vec::with_capacity(MAX_CODE as usize),
        }
    }

    /// Appends the GIF image data of `data` to `out`: the minimum code size
    /// byte, then the codes. Symbols at or above the alphabet are masked.
    pub fn encode(&mut self, data: &[u8], out: &mut Vec<u8>) {
        let min = self.min_code_size;
        let alphabet = 1usize << min;
        let mask = (alphabet - 1) as u8;
        let clear = 1u16 << min;
        let end = clear + 1;
        out.push(min);
        let mut bits = Bits::new(out, min + 1);
        self.clear();
        let mut next = end + 1;
        bits.put(clear, next);
        let Some((&first, rest)) = data.split_first() else {
            bits.put(end, next);
            bits.flush();
            return;
        };
        let mut current = (first & mask) as u16;
        for &b in rest {
            let symbol = (b & mask) as usize;
            let slot = current as usize * alphabet + symbol;
            let code = self.table[slot];
            if code != 0 {
                current = code;
                continue;
            }
            bits.put(current, next);
            current = symbol as u16;
            if next >= MAX_CODE {
                bits.put(clear, next);
                self.clear();
                next = end + 1;
                bits.size = min + 1;
            } else {
                self.table[slot] = next;
                self.used.push(slot);
                next += 1;
            }
        }
        bits.put(current, next);
        bits.put(end, next);
        bits.flush();
    }
}

impl Lzw {
    fn clear(&mut self) {
        for &slot in &self.used {
            self.table[slot] = 0;
        }
        self.used.clear();
    }
}

/// Codes packed least significant bit first.
struct Bits<'a> {
    out: &'a mut Vec<u8>,
    acc: u32,
    held: u8,
    size: u8,
}

impl<'a> Bits<'a> {
    fn new(out: &'a mut Vec<u8>, size: u8) -> Bits<'a> {
        Bits {
            out,
            acc: 0,
            held: 0,
            size,
        }
    }

    /// Writes `code` at the current size; then grows the size if `next`,
    /// the next free code, no longer fits (giflib's rule).
    fn put(&mut self, code: u16, next: u16) {
        self.acc |= (code as u32) << self.held;
        self.held += self.size;
        while self.held >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.held -= 8;
        }
        if next >= 1 << self.size && self.size < 12 {
            self.size += 1;
        }
    }

    fn flush(&mut self) {
        if self.held > 0 {
            self.out.push(self.acc as u8);
        }
        self.acc = 0;
        self.held = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Decodes with weezl, the `gif` crate's own decoder.
    fn decode(encoded: &[u8]) -> Vec<u8> {
        let mut d = weezl::decode::Decoder::new(weezl::BitOrder::Lsb, encoded[0]);
        let mut out = Vec::new();
        let r = d.into_vec(&mut out).decode(&encoded[1..]);
        assert!(r.status.is_ok(), "{:?}", r.status);
        out
    }

    #[test]
    fn what_it_encodes_decodes_to_the_same_symbols() {
        let mut seed = 12345u32;
        let mut random = move || {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
            (seed >> 16) as u8
        };
        let mut cases: Vec<(u8, Vec<u8>)> = vec![
            (5, vec![]),
            (5, vec![7]),
            (5, vec![31; 100_000]),
            (2, (0..50_000).map(|_| random() & 3).collect()),
            (8, (0..200_000).map(|_| random()).collect()),
        ];
        // Runs of random lengths, as in the frames; fills the dictionary
        // many times over.
        let mut runs = Vec::new();
        while runs.len() < 300_000 {
            let (v, n) = (random() & 31, random() as usize % 40);
            runs.extend(std::iter::repeat_n(v, n));
        }
        cases.push((5, runs));
        for (min, data) in cases {
            let mut out = Vec::new();
            Lzw::new(min).encode(&data, &mut out);
            assert_eq!(
                decode(&out),
                data,
                "min code size {min}, {} symbols",
                data.len()
            );
        }
    }
}
