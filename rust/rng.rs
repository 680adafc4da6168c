//! The project's one random generator: xoshiro256** seeded through SplitMix64,
//! with bounded integers by Lemire's multiply-shift (no rejection, one draw per
//! call). `docs/simulation.md` fixes every constant; the pure-Python reference
//! implements the same arithmetic, so a seed gives the same stream in both.

/// SplitMix64 (Steele, Lea & Flood 2014), used only to expand a seed.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// xoshiro256** 1.0 (Blackman & Vigna 2018).
#[derive(Clone, Debug)]
pub struct Xoshiro256StarStar {
    s: [u64; 4],
}

impl Xoshiro256StarStar {
    /// The state is four successive SplitMix64 outputs of `seed`; it is never
    /// all zero, since SplitMix64 is a bijection of its counter.
    pub fn seed_from_u64(seed: u64) -> Self {
        let mut sm = SplitMix64::new(seed);
        Self {
            s: [sm.next_u64(), sm.next_u64(), sm.next_u64(), sm.next_u64()],
        }
    }

    #[inline(always)]
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A value in `0..n` for `1 <= n <= 2^32`: `((next >> 32) * n) >> 32`.
    #[inline(always)]
    pub fn bounded(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * u64::from(n)) >> 32) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_seed_zero_matches_published_value() {
        // First output of SplitMix64 seeded with 0, as in Vigna's reference code.
        assert_eq!(SplitMix64::new(0).next_u64(), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn bounded_stays_in_range_and_is_deterministic() {
        let mut a = Xoshiro256StarStar::seed_from_u64(7);
        let mut b = Xoshiro256StarStar::seed_from_u64(7);
        for n in [1u32, 2, 3, 4, 1000, u32::MAX] {
            for _ in 0..1000 {
                let x = a.bounded(n);
                assert!(x < n);
                assert_eq!(x, b.bounded(n));
            }
        }
    }

    #[test]
    fn bounded_is_roughly_uniform() {
        let mut rng = Xoshiro256StarStar::seed_from_u64(1);
        let mut hist = [0u32; 4];
        for _ in 0..400_000 {
            hist[rng.bounded(4) as usize] += 1;
        }
        for h in hist {
            assert!((99_000..101_000).contains(&h), "{hist:?}");
        }
    }
}
