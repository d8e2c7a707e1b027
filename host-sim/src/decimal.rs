//! Floats as text, fast: Rust's `{}` (Display) layout of zmij's shortest
//! round-trip digits, instead of core's Grisu with its Dragon fallback,
//! which took most of the trajectory writer's time (docs/performance.md).
//!
//! Display writes the shortest digit string that reads back as the same
//! float (the one closest to it where several are as short), in plain
//! decimal notation: no exponent, no trailing `.0` ("1", "0.0001", "-0",
//! "100000000000000000000"). zmij's Schubfach finds the same digits and
//! writes them in plain decimals too for the magnitudes of a trajectory
//! (1e-5 to 1e16), where [`push_display`] only drops its ".0" after an
//! integer; other values go through Display. The two differ only where the float lies
//! exactly halfway between two shortest digit strings (f32 from 7
//! significant digits, f64 from 16): zmij takes the even last digit,
//! Display may take the other. Both read back as the same float, so
//! nothing is lost and the same float always gives the same bytes. The
//! tests hold this over random bit patterns and the edge cases.

use core::fmt::Display;
use std::fmt::Write as _;

/// A float [`push_display`] writes: f64 or f32.
pub trait DisplayFloat: zmij::Float + Display + Copy {
    /// Neither infinite nor NaN.
    fn finite(self) -> bool;
}

impl DisplayFloat for f64 {
    fn finite(self) -> bool {
        self.is_finite()
    }
}

impl DisplayFloat for f32 {
    fn finite(self) -> bool {
        self.is_finite()
    }
}

/// Appends `value` to `out` as `write!(out, "{value}")` does (see the
/// module doc for the one difference).
pub fn push_display<F: DisplayFloat>(out: &mut String, value: F) {
    if value.finite() {
        let mut buffer = zmij::Buffer::new();
        let text = buffer.format_finite(value);
        // zmij writes plain decimals for decimal exponents -5..=15 (f64;
        // -6..=12 for f32), as Display does but with ".0" after an integer;
        // beyond them it writes an exponent, and Display does the layout.
        if !text.as_bytes().contains(&b'e') {
            out.push_str(text.strip_suffix(".0").unwrap_or(text));
            return;
        }
    }
    // "inf", "-inf", "NaN", and the exponents.
    let _ = write!(out, "{value}");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ours is Display's text, or at an exact tie (see the module doc) the
    /// same digits but the last, one apart, reading back as the same float.
    fn check<F: DisplayFloat + core::str::FromStr + PartialEq + core::fmt::Debug>(value: F) {
        let mut ours = String::new();
        push_display(&mut ours, value);
        let display = format!("{value}");
        if ours == display {
            return;
        }
        let (a, b) = (ours.as_bytes(), display.as_bytes());
        let n = a.len();
        let tie = n == b.len()
            && n >= 7
            && a[..n - 1] == b[..n - 1]
            && a[n - 1].abs_diff(b[n - 1]) == 1
            && (a[n - 1] - b'0').is_multiple_of(2)
            && ours.parse::<F>().ok() == Some(value);
        assert!(tie, "ours {ours}, Display {display}");
    }

    /// xorshift64*: deterministic bit patterns without a crate.
    fn patterns(seed: u64, n: usize) -> impl Iterator<Item = u64> {
        let mut s = seed;
        (0..n).map(move |_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            s.wrapping_mul(0x2545_F491_4F6C_DD1D)
        })
    }

    #[test]
    fn writes_what_display_writes_at_the_edges() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.3,
            1e-7,
            1e-5,
            1e-4,
            123.456,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::EPSILON,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            9007199254740993.0,
            0.000123,
            2.5,
            100.0,
            1234567.0,
        ] {
            check(v);
            check(v as f32);
        }
        for e in -330..310 {
            check(10f64.powi(e));
            check(-1.5 * 10f64.powi(e));
        }
        for e in -46..40 {
            check(10f32.powi(e));
        }
    }

    #[test]
    fn writes_what_display_writes_for_random_bit_patterns() {
        for bits in patterns(0x9E37_79B9_7F4A_7C15, 400_000) {
            check(f64::from_bits(bits));
            check(f32::from_bits(bits as u32));
            check(f32::from_bits((bits >> 32) as u32));
        }
        // Values of a trajectory's magnitude, where most of a CSV's digits are.
        for bits in patterns(7, 200_000) {
            let unit = (bits >> 11) as f64 / (1u64 << 53) as f64;
            check((unit - 0.5) * 40.0);
            check(unit * 1e-3);
            check(((unit - 0.5) * 300.0) as f32);
        }
    }
}
