//! numpy's legacy `RandomState` (MT19937) reproduced bit for bit, for diffusion_policy's reset sampler.
//!
//! diffusion_policy draws every evaluation start state from `np.random.RandomState(seed)`:
//! `randint(50, 450)` twice (agent), `randint(100, 400)` twice (block) and `randn() * 2π − π` (angle).
//! Matching its 56 evaluation starts exactly needs the same three pieces numpy uses:
//!
//! * `init_genrand(seed)`: the Mersenne Twister seeding of an integer seed (`RandomState(int)`),
//! * `randint(low, high)`: masked rejection sampling on 32-bit draws (`use_masked=True`, the legacy path),
//! * `randn()`: the polar Box–Muller method on 53-bit doubles, which caches its second value.
//!
//! ```
//! use pusht_sim::LegacyRng;
//! let mut rs = LegacyRng::new(100_000);
//! assert_eq!([rs.randint(50, 450), rs.randint(50, 450)], [235, 124]);
//! ```

/// Number of 32-bit words in the MT19937 state.
const N: usize = 624;
const M: usize = 397;
const MATRIX_A: u32 = 0x9908_b0df;
const UPPER_MASK: u32 = 0x8000_0000;
const LOWER_MASK: u32 = 0x7fff_ffff;

/// numpy `RandomState` seeded with an integer: MT19937 plus the cached Gaussian of `randn`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LegacyRng {
    mt: [u32; N],
    pos: usize,
    /// Second value of the last polar Box–Muller pair (numpy's `has_gauss`/`gauss`), as raw bits so
    /// the type stays `Eq`.
    gauss: Option<u64>,
}

impl LegacyRng {
    /// `np.random.RandomState(seed)` for an integer seed in `0..2^32` (numpy's `init_genrand`).
    pub fn new(seed: u32) -> Self {
        let mut mt = [0u32; N];
        mt[0] = seed;
        for i in 1..N {
            let prev = mt[i - 1];
            mt[i] = 1_812_433_253u32
                .wrapping_mul(prev ^ (prev >> 30))
                .wrapping_add(i as u32);
        }
        Self {
            mt,
            pos: N,
            gauss: None,
        }
    }

    /// Regenerates the 624-word block (the reference `genrand_int32` "generate N words at one time").
    fn twist(&mut self) {
        let mag = |y: u32| if y & 1 == 0 { 0 } else { MATRIX_A };
        for k in 0..N - M {
            let y = (self.mt[k] & UPPER_MASK) | (self.mt[k + 1] & LOWER_MASK);
            self.mt[k] = self.mt[k + M] ^ (y >> 1) ^ mag(y);
        }
        for k in N - M..N - 1 {
            let y = (self.mt[k] & UPPER_MASK) | (self.mt[k + 1] & LOWER_MASK);
            self.mt[k] = self.mt[k + M - N] ^ (y >> 1) ^ mag(y);
        }
        let y = (self.mt[N - 1] & UPPER_MASK) | (self.mt[0] & LOWER_MASK);
        self.mt[N - 1] = self.mt[M - 1] ^ (y >> 1) ^ mag(y);
        self.pos = 0;
    }

    /// The next raw 32-bit output (`genrand_int32`, tempered).
    pub fn next_u32(&mut self) -> u32 {
        if self.pos >= N {
            self.twist();
        }
        let mut y = self.mt[self.pos];
        self.pos += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    }

    /// A double in `[0, 1)` with 53 random bits (`random_sample`, numpy's `legacy_double`).
    pub fn random_sample(&mut self) -> f64 {
        let a = f64::from(self.next_u32() >> 5);
        let b = f64::from(self.next_u32() >> 6);
        (a * 67_108_864.0 + b) / 9_007_199_254_740_992.0
    }

    /// `randint(low, high)`: an integer in `[low, high)` by masked rejection, as numpy's legacy
    /// `RandomState.randint` does for a scalar (one fresh 32-bit draw per trial).
    ///
    /// # Panics
    /// If `high <= low` or the range exceeds 2^32 (numpy raises `ValueError` there); callers in this
    /// crate use fixed, valid bounds.
    pub fn randint(&mut self, low: i64, high: i64) -> i64 {
        assert!(high > low, "randint: low >= high");
        let range = (high - 1 - low) as u64;
        assert!(range <= u64::from(u32::MAX), "randint: range above 2^32");
        if range == 0 {
            return low;
        }
        let range = range as u32;
        if range == u32::MAX {
            return low + i64::from(self.next_u32());
        }
        // Smallest all-ones mask covering `range`.
        let mask = u32::MAX >> range.leading_zeros();
        loop {
            let v = self.next_u32() & mask;
            if v <= range {
                return low + i64::from(v);
            }
        }
    }

    /// `randn()`: one standard normal by the polar Box–Muller method; every other call returns the
    /// cached second value of the previous pair (numpy's `legacy_gauss`).
    pub fn randn(&mut self) -> f64 {
        if let Some(bits) = self.gauss.take() {
            return f64::from_bits(bits);
        }
        loop {
            let x1 = 2.0 * self.random_sample() - 1.0;
            let x2 = 2.0 * self.random_sample() - 1.0;
            let r2 = x1 * x1 + x2 * x2;
            if r2 < 1.0 && r2 != 0.0 {
                let f = (-2.0 * r2.ln() / r2).sqrt();
                self.gauss = Some((f * x1).to_bits());
                return f * x2;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values printed by numpy 2.4.6 (gym-pusht venv) with:
    //   import numpy as np
    //   np.random.RandomState(0).get_state()[1][:4]              -> [0, 1, 1812433255, 1900727105]
    //   np.random.RandomState(0).get_state()[1][623]             -> 1796872496
    //   np.random.RandomState(0).randint(0, 2**32, size=5, dtype=np.uint64)
    //       -> [2357136044, 2546248239, 3071714933, 3626093760, 2588848963]
    //   np.random.RandomState(5489).randint(0, 2**32, size=3, dtype=np.uint64)
    //       -> [3499211612, 581869302, 3890346734]
    //   rs = np.random.RandomState(42); [rs.random_sample() for _ in range(3)]
    //   rs = np.random.RandomState(42); [rs.randn() for _ in range(5)]
    //   rs = np.random.RandomState(7); [rs.randint(0, 3) for _ in range(10)]
    //   rs = np.random.RandomState(2**32 - 1); [rs.randint(0, 1000) for _ in range(3)]
    //   rs = np.random.RandomState(100000); rs.randint(50,450), rs.randint(50,450),
    //       rs.randint(100,400), rs.randint(100,400), rs.randn()

    #[test]
    fn init_genrand_state_matches_numpy() {
        let rs = LegacyRng::new(0);
        assert_eq!(&rs.mt[..4], &[0, 1, 1_812_433_255, 1_900_727_105]);
        assert_eq!(rs.mt[623], 1_796_872_496);
    }

    #[test]
    fn raw_outputs_match_numpy() {
        let mut rs = LegacyRng::new(0);
        let got: Vec<u32> = (0..5).map(|_| rs.next_u32()).collect();
        assert_eq!(
            got,
            [
                2_357_136_044,
                2_546_248_239,
                3_071_714_933,
                3_626_093_760,
                2_588_848_963
            ]
        );
        let mut rs = LegacyRng::new(5489);
        let got: Vec<u32> = (0..3).map(|_| rs.next_u32()).collect();
        assert_eq!(got, [3_499_211_612, 581_869_302, 3_890_346_734]);
    }

    #[test]
    fn random_sample_and_randn_match_numpy() {
        let mut rs = LegacyRng::new(42);
        let u: Vec<f64> = (0..3).map(|_| rs.random_sample()).collect();
        assert_eq!(
            u,
            [0.3745401188473625, 0.9507143064099162, 0.7319939418114051]
        );
        let mut rs = LegacyRng::new(42);
        let g: Vec<f64> = (0..5).map(|_| rs.randn()).collect();
        assert_eq!(
            g,
            [
                0.4967141530112327,
                -0.13826430117118466,
                0.6476885381006925,
                1.5230298564080254,
                -0.23415337472333597
            ]
        );
    }

    #[test]
    fn randint_matches_numpy() {
        let mut rs = LegacyRng::new(7);
        let v: Vec<i64> = (0..10).map(|_| rs.randint(0, 3)).collect();
        assert_eq!(v, [0, 1, 2, 0, 1, 2, 0, 1, 2, 2]);
        let mut rs = LegacyRng::new(u32::MAX);
        let v: Vec<i64> = (0..3).map(|_| rs.randint(0, 1000)).collect();
        assert_eq!(v, [419, 290, 12]);
        let mut rs = LegacyRng::new(100_000);
        let v = [
            rs.randint(50, 450),
            rs.randint(50, 450),
            rs.randint(100, 400),
            rs.randint(100, 400),
        ];
        assert_eq!(v, [235, 124, 335, 128]);
        assert_eq!(rs.randn(), 0.35597632662673595);
    }

    #[test]
    fn clone_continues_identically() {
        let mut a = LegacyRng::new(3);
        a.randn(); // leaves a cached Gaussian
        let mut b = a.clone();
        for _ in 0..700 {
            assert_eq!(a.randn().to_bits(), b.randn().to_bits());
        }
    }
}
