//! Fixed-point signals packed little-endian ("Intel" byte order in DBC terms)
//! into a frame's bits: bit `b` is bit `b % 8` of byte `b / 8`.
//!
//! A number's raw value is `round(physical / factor)`, clamped to its range.
//! Every number reserves one raw value for "not available": the most
//! negative one of a signed signal (e.g. -4096 for 13 bits), the largest
//! one of an unsigned signal (e.g. 4095 for 12 bits). A sender writes it for
//! a non-finite value and a receiver reads it back as NaN, so a bad number
//! is refused by the receiver's finiteness check instead of being delivered
//! as a plausible one (an unsigned NaN used to arrive as 0). Flags and codes
//! (an index, a phase) reserve nothing; a code beyond its values is refused
//! by the decoder.

/// What a signal's raw value means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalKind {
    /// A physical number (`raw * factor`), with a "not available" code.
    Number,
    /// One bit.
    Flag,
    /// An index `0..values` (a controller, a phase, the E2E fields).
    Code {
        /// How many values are defined; raw values from here on are refused.
        values: u16,
    },
}

/// One field of a message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalSpec {
    /// Name, as in the DBC file.
    pub name: &'static str,
    /// First (least significant) bit.
    pub start: u8,
    /// Width in bits (1..=32).
    pub bits: u8,
    /// Two's-complement signed raw value.
    pub signed: bool,
    /// Physical value of one raw count.
    pub factor: f32,
    /// Unit, as in the DBC file.
    pub unit: &'static str,
    /// Number, flag or code.
    pub kind: SignalKind,
}

impl SignalSpec {
    /// The raw value reserved for "not available" (numbers only).
    pub const fn not_available(&self) -> Option<i32> {
        match (self.kind, self.signed) {
            (SignalKind::Number, true) => Some(-(1i32 << (self.bits - 1))),
            (SignalKind::Number, false) if self.bits < 32 => Some((1i32 << self.bits) - 1),
            (SignalKind::Number, false) => Some(i32::MAX),
            _ => None,
        }
    }

    /// The smallest and largest raw values that carry a value.
    pub const fn raw_range(&self) -> (i32, i32) {
        match self.kind {
            SignalKind::Code { values } => (0, values as i32 - 1),
            SignalKind::Flag => (0, 1),
            SignalKind::Number if self.signed => (
                -(1i32 << (self.bits - 1)) + 1,
                (1i32 << (self.bits - 1)) - 1,
            ),
            SignalKind::Number if self.bits >= 32 => (0, i32::MAX - 1),
            SignalKind::Number => (0, (1i32 << self.bits) - 2),
        }
    }

    /// The raw value for a physical one: rounded, clamped to the range (a
    /// code only to its bits); "not available" for a non-finite number (a
    /// non-finite flag or code, which no sender produces, gets 0).
    pub fn quantize(&self, value: f32) -> i32 {
        if !value.is_finite() {
            return self.not_available().unwrap_or(0);
        }
        let (lo, hi) = match self.kind {
            // A code is written as it is (within its bits), so that an
            // undefined one is refused by the receiver, not turned into
            // another, defined one.
            SignalKind::Code { .. } => (0, ((1u64 << self.bits) - 1) as i32),
            _ => self.raw_range(),
        };
        let raw = round_half_away(value / self.factor);
        if raw <= lo as f32 {
            lo
        } else if raw >= hi as f32 {
            hi
        } else {
            raw as i32
        }
    }

    /// The physical value of a raw one (NaN for "not available").
    pub fn physical(&self, raw: i32) -> f32 {
        if Some(raw) == self.not_available() {
            f32::NAN
        } else {
            raw as f32 * self.factor
        }
    }

    /// True when `raw` is a value this signal defines (every raw value of
    /// a number or a flag; a code only below its count).
    pub const fn defines(&self, raw: i32) -> bool {
        match self.kind {
            SignalKind::Code { values } => raw >= 0 && raw < values as i32,
            _ => true,
        }
    }

    /// Writes a raw value's low `bits` bits into `data` (a frame of at most
    /// 8 bytes, read as one little-endian word).
    pub fn write_raw(&self, data: &mut [u8], raw: i32) {
        store_word(data, self.insert_raw(load_word(data), raw));
    }

    /// Reads the raw value (sign-extended when signed).
    pub fn read_raw(&self, data: &[u8]) -> i32 {
        self.extract_raw(load_word(data))
    }

    /// [`SignalSpec::write_raw`] on a frame already loaded as its
    /// little-endian word: the codec packs all of a message's signals into
    /// one word and stores the bytes once.
    pub fn insert_raw(&self, word: u64, raw: i32) -> u64 {
        let mask = self.width_mask() << self.start;
        let bits = (u64::from(raw as u32) << self.start) & mask;
        (word & !mask) | bits
    }

    /// [`SignalSpec::read_raw`] from a frame loaded as its little-endian
    /// word.
    pub fn extract_raw(&self, word: u64) -> i32 {
        let value = ((word >> self.start) & self.width_mask()) as u32;
        if self.signed && self.bits < 32 && value & (1 << (self.bits - 1)) != 0 {
            (value | !((1u32 << self.bits) - 1)) as i32
        } else {
            value as i32
        }
    }

    /// `bits` ones.
    fn width_mask(&self) -> u64 {
        (1u64 << self.bits) - 1
    }

    /// Quantizes and writes a physical value.
    pub fn write(&self, data: &mut [u8], value: f32) {
        self.write_raw(data, self.quantize(value));
    }

    /// Reads a physical value.
    pub fn read(&self, data: &[u8]) -> f32 {
        self.physical(self.read_raw(data))
    }

    /// Last bit used, plus one.
    pub const fn end(&self) -> u8 {
        self.start + self.bits
    }
}

/// `x` rounded to the nearest integer, ties away from zero: libm's `roundf`
/// (`trunc(x + copysign(0.5 - 0.25 eps, x))`, the same sum) with the
/// truncation done by the integer conversion where the sum has a fraction
/// (below 2^23; from there on every f32 is an integer). The codec rounded
/// four times a frame through libm's bit-level `trunc`, a tenth of an
/// encode. Equal to `libm::roundf` up to the sign of a zero (tested), which
/// the codec's integer conversion drops.
#[inline]
fn round_half_away(x: f32) -> f32 {
    let sum = x + (0.5 - 0.25 * f32::EPSILON).copysign(x);
    if sum.abs() < 8_388_608.0 {
        (sum as i32) as f32
    } else {
        sum
    }
}

/// A frame's bytes as a little-endian word (missing bytes zero).
pub(crate) fn load_word(data: &[u8]) -> u64 {
    let mut bytes = [0u8; 8];
    let n = data.len().min(8);
    bytes[..n].copy_from_slice(&data[..n]);
    u64::from_le_bytes(bytes)
}

/// Stores the word back into the frame's bytes.
fn store_word(data: &mut [u8], word: u64) {
    let n = data.len().min(8);
    data[..n].copy_from_slice(&word.to_le_bytes()[..n]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_is_libms_roundf() {
        let same = |x: f32| {
            let (ours, libm) = (round_half_away(x), libm::roundf(x));
            assert!(
                ours == libm || (ours.is_nan() && libm.is_nan()),
                "{x:e} ({:#010x}): {ours} vs {libm}",
                x.to_bits()
            );
        };
        // Every 61st bit pattern: all magnitudes, NaN and infinities.
        for bits in (0..=u32::MAX).step_by(61) {
            same(f32::from_bits(bits));
        }
        // The ties and their neighbours, where rounding can go wrong.
        for k in -(1 << 23)..(1 << 23) {
            let tie = k as f32 + 0.5;
            same(tie);
            same(f32::from_bits(tie.to_bits() + 1));
            same(f32::from_bits(tie.to_bits() - 1));
        }
        for x in [
            0.0,
            -0.0,
            0.49999997,
            -0.49999997,
            8_388_607.5,
            16_777_216.0,
            f32::MAX,
        ] {
            same(x);
        }
    }

    const ANGLE: SignalSpec = SignalSpec {
        name: "a",
        start: 12,
        bits: 13,
        signed: true,
        factor: 0.0004,
        unit: "rad",
        kind: SignalKind::Number,
    };

    const LENGTH: SignalSpec = SignalSpec {
        name: "l",
        start: 16,
        bits: 12,
        signed: false,
        factor: 0.0001,
        unit: "m",
        kind: SignalKind::Number,
    };

    #[test]
    fn a_code_defines_only_the_values_below_its_count() {
        // No code of the current messages leaves a raw value undefined (the
        // controller's 3 bits name all eight controllers), so the decoder's
        // refusal is tested here on a code that does.
        let five = SignalSpec {
            name: "c",
            start: 0,
            bits: 3,
            signed: false,
            factor: 1.0,
            unit: "",
            kind: SignalKind::Code { values: 5 },
        };
        assert!((0..5).all(|raw| five.defines(raw)));
        assert!((5..8).all(|raw| !five.defines(raw)));
        assert!(!five.defines(-1));
    }

    #[test]
    fn round_trips_within_half_a_count_and_clamps() {
        let mut d = [0u8; 8];
        for v in [-1.6, -0.5, -0.0002, 0.0, 0.0001, 0.7777, 1.6] {
            ANGLE.write(&mut d, v);
            assert!((ANGLE.read(&d) - v).abs() <= 0.0002 + 1e-6, "{v}");
        }
        ANGLE.write(&mut d, 10.0);
        assert_eq!(ANGLE.read_raw(&d), 4095);
        ANGLE.write(&mut d, -10.0);
        assert_eq!(ANGLE.read_raw(&d), -4095);
        ANGLE.write(&mut d, f32::NAN);
        assert_eq!(ANGLE.read_raw(&d), -4096);
        assert!(ANGLE.read(&d).is_nan());
        // Unsigned: the largest raw value is "not available".
        for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            LENGTH.write(&mut d, v);
            assert_eq!(LENGTH.read_raw(&d), 4095);
            assert!(LENGTH.read(&d).is_nan());
        }
        LENGTH.write(&mut d, 1.0);
        assert_eq!(LENGTH.read_raw(&d), 4094);
        LENGTH.write(&mut d, -1.0);
        assert_eq!(LENGTH.read_raw(&d), 0);
    }

    #[test]
    fn writes_only_its_own_bits() {
        let mut d = [0xFFu8; 8];
        ANGLE.write_raw(&mut d, 0);
        assert_eq!(d, [0xFF, 0x0F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF]);
        let mut d = [0u8; 8];
        ANGLE.write_raw(&mut d, -1);
        assert_eq!(d, [0x00, 0xF0, 0xFF, 0x01, 0, 0, 0, 0]);
    }
}
