//! The one seeded random number generator of canid: xorshift64
//! (Marsaglia 2003, shifts 13, 7, 17), for every draw the tools and the
//! simulator make (the mesh's random walks and cell samples, the sweep's
//! off-grid cases, the 4-DOF nominal sample, Monte Carlo plants and sensor
//! noise). Written here rather than taken from a crate so that a committed
//! table or sweep never changes with a dependency's version; its output
//! is frozen by a fixed-output test.
//!
//! Each use seeds its own stream ([`Random::new`]), so that parallel work
//! (one stream per walk, per node, per draw) gives the same numbers on any
//! number of threads.

/// A xorshift64 stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Random(u64);

impl Random {
    /// The stream for `seed`. Seeds are spread by an odd multiplier and a
    /// fixed offset, so that neighbouring seeds (0, 1, 2, ...: a walk's or
    /// a node's index) start far apart and no seed gives the all-zero
    /// state, which xorshift never leaves.
    pub fn new(seed: u64) -> Random {
        let state =
            0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_add(1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        // The one seed that maps to zero gets the offset alone.
        Random(if state == 0 {
            0x9E37_79B9_7F4A_7C15
        } else {
            state
        })
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// Uniform in [0, 1), on the grid of 2^-53.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in (0, 1), strictly inside (the midpoints of the 2^-53
    /// grid), so its logarithm is finite.
    pub fn open_unit(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Uniform in [low, high).
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.unit()
    }

    /// A standard normal draw (Box-Muller, the cosine branch).
    pub fn normal(&mut self) -> f64 {
        let (a, b) = (self.open_unit(), self.open_unit());
        libm::sqrt(-2.0 * libm::log(a)) * libm::cos(core::f64::consts::TAU * b)
    }

    /// An index in `0..n` (`n` > 0; the modulo bias is below 2^-40 for the
    /// small `n` it is used with).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_is_frozen() {
        // Every committed table and sweep depends on these numbers: a
        // change here must be a deliberate regeneration.
        let mut r = Random::new(0);
        let first: [u64; 3] = core::array::from_fn(|_| r.next_u64());
        assert_eq!(
            first,
            [
                0x4858_9bdb_56eb_a5b4,
                0x365d_ead7_11e7_9fff,
                0x87e5_6d42_abdc_4f00
            ]
        );
        let mut r = Random::new(20_261_214);
        assert_eq!(r.unit(), 0.5105641019357117);
        let mut r = Random::new(7);
        assert_eq!(r.below(8), 5);
        assert_eq!(r.normal(), 0.11080936384483467);
    }

    #[test]
    fn draws_are_in_their_ranges_and_about_right() {
        let mut r = Random::new(42);
        let n = 100_000;
        let (mut sum, mut sum_sq, mut inside) = (0.0, 0.0, 0);
        for _ in 0..n {
            let u = r.uniform(2.0, 3.0);
            assert!((2.0..3.0).contains(&u));
            let o = r.open_unit();
            assert!(o > 0.0 && o < 1.0);
            let z = r.normal();
            sum += z;
            sum_sq += z * z;
            if z.abs() < 1.0 {
                inside += 1;
            }
            assert!(r.below(5) < 5);
        }
        let mean = sum / n as f64;
        let variance = sum_sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((variance - 1.0).abs() < 0.02, "{variance}");
        // P(|z| < 1) = 0.6827.
        assert!((inside as f64 / n as f64 - 0.6827).abs() < 0.005);
    }

    #[test]
    fn neighbouring_seeds_give_different_streams() {
        let firsts: Vec<u64> = (0..1000).map(|s| Random::new(s).next_u64()).collect();
        let mut sorted = firsts.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), firsts.len());
    }
}
