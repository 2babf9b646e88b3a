//! A small deterministic random generator (SplitMix64, Steele, Lea & Flood 2014).
//!
//! The dataset must be bit-identical on every machine and for any number of threads, so every
//! map draws from its own stream, seeded by [`stream_seed`] from the run's seed and the map's
//! identity (split, family, size, index). The generator is the project's SplitMix64.

use vitastar_core::rng::SplitMix64;

/// The project's SplitMix64 ([`vitastar_core::rng::SplitMix64`]) with the few extra draws the
/// generators need.
#[derive(Clone, Debug)]
pub struct Rng {
    inner: SplitMix64,
}

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output mix (a bijection of u64).
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of one independent stream, from a run seed and a list of identifying words.
/// Each word is folded in with a mix so that `(a, b)` and `(b, a)` give different streams.
pub fn stream_seed(seed: u64, words: &[u64]) -> u64 {
    let mut s = mix64(seed ^ 0x5644_4154_4147_454E); // "VDATAGEN"
    for &w in words {
        s = mix64(s.wrapping_add(GOLDEN) ^ mix64(w.wrapping_add(GOLDEN)));
    }
    s
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self {
            inner: SplitMix64::new(seed),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in `0..n` (unbiased). `n` must be > 0.
    pub fn below(&mut self, n: u64) -> u64 {
        self.inner.below(n)
    }

    /// Uniform integer in `lo..=hi` (`lo <= hi`).
    pub fn range_i(&mut self, lo: i64, hi: i64) -> i64 {
        assert!(lo <= hi, "Rng::range_i({lo}, {hi})");
        self.inner.range(lo, hi)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn unit(&mut self) -> f64 {
        self.inner.next_f64()
    }

    /// Uniform in `[lo, hi)`.
    pub fn range_f(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.inner.chance(p)
    }

    /// A uniformly chosen element (`items` must not be empty).
    pub fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len() as u64) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // Reference outputs of SplitMix64 seeded with 0 (as in the published C code).
        let mut r = Rng::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn below_is_in_range_and_covers_it() {
        let mut r = Rng::new(7);
        let mut seen = [0u32; 5];
        for _ in 0..5000 {
            let v = r.below(5);
            seen[v as usize] += 1;
        }
        assert!(seen.iter().all(|&c| c > 800 && c < 1200), "{seen:?}");
    }

    #[test]
    fn streams_differ() {
        assert_ne!(stream_seed(1, &[1, 2]), stream_seed(1, &[2, 1]));
        assert_ne!(stream_seed(1, &[1]), stream_seed(2, &[1]));
        assert_eq!(stream_seed(3, &[4, 5]), stream_seed(3, &[4, 5]));
    }
}
