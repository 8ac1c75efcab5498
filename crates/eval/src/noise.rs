//! Action-noise injection: the official BID scheme (default) and a temporally correlated Gaussian option.
//!
//! The paper (§4.1) says it "perturbs actions with zero-mean, temporally correlated Gaussian noise" and cites
//! BID for it; the official bid_lerobot code does something else, which is what produced BID's numbers, so it
//! is our default ([`NoiseScheme::Official`]):
//!
//! * a multiplier `s[d] = (U[0,1) + 0.5) · (±1)` is drawn per action dimension (|s| ∈ [0.5, 1.5));
//! * with `Q` the chunk chosen at the draw, `cum[k] = Q[k+1] − Q[0]` (k = 0..PH−2) is the chunk's own
//!   predicted displacement;
//! * the executed action gets `η·s·cum[0]` and the stored prior (`chosen[1..]`) gets `η·s·cum[..]`, so the
//!   whole noised plan is `P + η·s·[cum0, cum0, cum1, …, cum_{PH−2}]`;
//! * AH = 1: `s` and `Q` are drawn every `window` = 5 steps and held in between (piecewise-constant,
//!   "temporally correlated"); AH > 1: drawn at every decision from the new chunk, only when η > 0. Within a
//!   chunk that gives `a_0 = P_0 + η s (P_1 − P_0)` and `a_k = P_k + η s (P_k − P_0)` for k ≥ 1.
//!
//! [`NoiseScheme::Ar1`] is the paper's wording made concrete: per executed step `n_t = ρ n_{t−1} +
//! √(1−ρ²) ξ_t`, ξ ~ N(0, I), added as `η · scale_px · n_t` to the executed actions only (the prior is not
//! noised). Both schemes never touch observations.
//!
//! ```
//! use eval::noise::{ActionNoise, NoiseParams};
//! use rand::SeedableRng;
//! let mut noise = ActionNoise::new(NoiseParams::official(1.0), 5);
//! let chunk = [[100.0f32, 100.0], [110.0, 100.0], [120.0, 100.0], [130.0, 100.0], [140.0, 100.0]];
//! let mut plan = [[0.0f32; 2]; 5];
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! noise.perturb(&chunk, 3, &mut rng, &mut plan);
//! // y never moves: the chunk has no vertical displacement.
//! assert!(plan.iter().all(|a| a[1] == 100.0));
//! ```

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Which noise process perturbs the executed actions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NoiseScheme {
    /// The official bid_lerobot scheme (docs/reference/bid-official.md §8): random-sign multiplier on
    /// the chunk's own displacement, applied to the executed action and the stored prior.
    Official {
        /// Steps a draw is held for at AH = 1 (5 in the official code).
        window: usize,
    },
    /// Temporally correlated Gaussian AR(1) noise on the executed actions (the paper's wording).
    Ar1 {
        /// Correlation between consecutive steps, in [0, 1).
        rho: f64,
        /// Standard deviation in pixels at η = 1.
        scale_px: f64,
    },
}

/// Prose for reports and logs, e.g. "the official bid_lerobot scheme (…)".
impl std::fmt::Display for NoiseScheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Official { window } => write!(
                f,
                "the official bid_lerobot scheme (the chosen chunk's own displacement times η·s, with a random \
                 sign and |s| in [0.5, 1.5) per axis; each draw held for {window} steps at AH = 1)"
            ),
            Self::Ar1 { rho, scale_px } => write!(
                f,
                "temporally correlated Gaussian noise (AR(1), ρ = {rho}, {scale_px} px standard deviation at η = 1)"
            ),
        }
    }
}

/// Noise level η and scheme.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseParams {
    /// The noise level η (the paper's 0, 1.0, 1.5).
    pub level: f64,
    /// The process.
    pub scheme: NoiseScheme,
}

impl NoiseParams {
    /// The official scheme at level `level`, held for 5 steps at AH = 1.
    pub fn official(level: f64) -> Self {
        Self {
            level,
            scheme: NoiseScheme::Official { window: 5 },
        }
    }

    /// The AR(1) Gaussian scheme at level `level` (ρ = 0.9, 10 px at η = 1 unless changed).
    pub fn ar1(level: f64) -> Self {
        Self {
            level,
            scheme: NoiseScheme::Ar1 {
                rho: 0.9,
                scale_px: 10.0,
            },
        }
    }

    /// Checks the fields; the message names the offending one.
    pub fn check(&self) -> Result<(), String> {
        if !self.level.is_finite() || self.level < 0.0 {
            return Err(format!(
                "noise level must be finite and >= 0, got {}",
                self.level
            ));
        }
        match self.scheme {
            NoiseScheme::Official { window: 0 } => Err("noise window must be >= 1".to_string()),
            NoiseScheme::Ar1 { rho, .. } if !(0.0..1.0).contains(&rho) => {
                Err(format!("noise rho must be in [0, 1), got {rho}"))
            }
            NoiseScheme::Ar1 { scale_px, .. } if !scale_px.is_finite() || scale_px < 0.0 => Err(
                format!("noise scale_px must be finite and >= 0, got {scale_px}"),
            ),
            _ => Ok(()),
        }
    }
}

/// Per-episode noise state. Create one per episode (or call [`ActionNoise::reset`]).
#[derive(Clone, Debug)]
pub struct ActionNoise {
    params: NoiseParams,
    /// Offsets `η·s·[cum0, cum0, cum1, …]` of the current draw, one per chunk step.
    offsets: Vec<[f64; 2]>,
    /// Decisions since the last draw (AH = 1, official scheme).
    counter: usize,
    /// AR(1) state.
    ar: [f64; 2],
}

impl ActionNoise {
    /// Noise for chunks of `ph` steps.
    pub fn new(params: NoiseParams, ph: usize) -> Self {
        Self {
            params,
            offsets: vec![[0.0; 2]; ph],
            counter: 0,
            ar: [0.0; 2],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &NoiseParams {
        &self.params
    }

    /// Forgets every draw (start of an episode).
    pub fn reset(&mut self) {
        self.offsets.iter_mut().for_each(|o| *o = [0.0; 2]);
        self.counter = 0;
        self.ar = [0.0; 2];
    }

    /// Noises the chunk `chosen` (PH × 2) selected at a decision executed with action horizon `ah`,
    /// writing the noised plan into `plan` (PH × 2): `plan[..ah]` are the actions to execute,
    /// `plan[ah..]` the prior for the next decision.
    pub fn perturb<R: Rng + ?Sized>(
        &mut self,
        chosen: &[[f32; 2]],
        ah: usize,
        rng: &mut R,
        plan: &mut [[f32; 2]],
    ) {
        let ph = chosen.len();
        assert_eq!(plan.len(), ph, "plan and chunk lengths differ");
        assert_eq!(
            self.offsets.len(),
            ph,
            "noise built for another chunk length"
        );
        assert!(
            (1..=ph).contains(&ah),
            "action horizon {ah} outside 1..={ph}"
        );
        plan.copy_from_slice(chosen);
        let level = self.params.level;
        match self.params.scheme {
            NoiseScheme::Official { window } => {
                let draw = if ah == 1 {
                    self.counter == 0
                } else {
                    level > 0.0
                };
                if draw {
                    let s = draw_multiplier(rng);
                    self.set_offsets(chosen, level, s);
                } else if ah > 1 {
                    self.offsets.iter_mut().for_each(|o| *o = [0.0; 2]);
                }
                if ah == 1 {
                    self.counter = (self.counter + 1) % window;
                }
                for (p, o) in plan.iter_mut().zip(&self.offsets) {
                    p[0] = (f64::from(p[0]) + o[0]) as f32;
                    p[1] = (f64::from(p[1]) + o[1]) as f32;
                }
            }
            NoiseScheme::Ar1 { rho, scale_px } => {
                let innovation = (1.0 - rho * rho).sqrt();
                for p in plan.iter_mut().take(ah) {
                    for d in 0..2 {
                        let xi: f64 = StandardNormal.sample(rng);
                        self.ar[d] = rho * self.ar[d] + innovation * xi;
                        p[d] = (f64::from(p[d]) + level * scale_px * self.ar[d]) as f32;
                    }
                }
            }
        }
    }

    /// Sets the official offsets from the chunk at the draw and the multiplier `s`.
    fn set_offsets(&mut self, q: &[[f32; 2]], level: f64, s: [f64; 2]) {
        let ph = q.len();
        for k in 0..ph {
            // Step 0 (the executed action) and step 1 (first prior entry) both get cum[0].
            let j = k.max(1).min(ph - 1);
            for d in 0..2 {
                let cum = f64::from(q[j][d]) - f64::from(q[0][d]);
                self.offsets[k][d] = level * s[d] * cum;
            }
        }
    }

    /// The current per-step offsets of the official scheme (zero before the first draw).
    pub fn offsets(&self) -> &[[f64; 2]] {
        &self.offsets
    }
}

/// Draws the official multiplier `s[d] = (U[0,1) + 0.5) · sign`, sign = ±1 with probability ½ each.
/// The two magnitudes are drawn first, then the two signs (numpy's `rand` then `choice` order).
pub fn draw_multiplier<R: Rng + ?Sized>(rng: &mut R) -> [f64; 2] {
    let u: [f64; 2] = [rng.random::<f64>(), rng.random::<f64>()];
    let sign: [bool; 2] = [rng.random::<bool>(), rng.random::<bool>()];
    [
        (u[0] + 0.5) * if sign[0] { 1.0 } else { -1.0 },
        (u[1] + 0.5) * if sign[1] { 1.0 } else { -1.0 },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemes_read_as_prose() {
        let official = NoiseParams::official(1.0).scheme.to_string();
        assert!(
            official.starts_with("the official bid_lerobot scheme"),
            "{official}"
        );
        assert!(official.contains("held for 5 steps"), "{official}");
        let ar1 = NoiseParams::ar1(1.0).scheme.to_string();
        assert!(ar1.contains("AR(1)"), "{ar1}");
        for s in [official, ar1] {
            assert!(
                !s.contains('{') && !s.contains("window:"),
                "Debug-like output: {s}"
            );
        }
    }
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn chunk(seed: f32) -> Vec<[f32; 2]> {
        (0..5)
            .map(|k| {
                let k = k as f32;
                [200.0 + seed * k * 3.0 + k * k, 300.0 - 2.0 * k * seed]
            })
            .collect()
    }

    /// Recovers the multiplier from a noised plan: `s = (a_0 − P_0) / (η (P_1 − P_0))` per dimension.
    fn multiplier(p: &[[f32; 2]], a: &[[f32; 2]], level: f64) -> [f64; 2] {
        let mut s = [0.0; 2];
        for d in 0..2 {
            s[d] = (f64::from(a[0][d]) - f64::from(p[0][d]))
                / (level * (f64::from(p[1][d]) - f64::from(p[0][d])));
        }
        s
    }

    #[test]
    fn open_loop_matches_closed_form() {
        // docs/reference/bid-official.md §8, AH > 1:
        // a_0 = P0 + ηs(P1 − P0), a_k = P_k + ηs(P_k − P0) for k ≥ 1.
        let level = 1.5;
        let mut noise = ActionNoise::new(NoiseParams::official(level), 5);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..20 {
            let p = chunk(1.0 + trial as f32);
            let mut a = vec![[0.0f32; 2]; 5];
            noise.perturb(&p, 3, &mut rng, &mut a);
            let s = multiplier(&p, &a, level);
            for d in 0..2 {
                assert!((0.5..1.5).contains(&s[d].abs()), "|s| = {}", s[d]);
                for k in 1..5 {
                    let want = f64::from(p[k][d])
                        + level * s[d] * (f64::from(p[k][d]) - f64::from(p[0][d]));
                    assert!((f64::from(a[k][d]) - want).abs() < 1e-3, "k {k} d {d}");
                }
            }
        }
    }

    #[test]
    fn closed_loop_holds_the_draw_for_a_window() {
        // AH = 1: the same offset η s (Q1 − Q0) of the chunk Q at the draw is added for 5 steps.
        let level = 1.0;
        let mut noise = ActionNoise::new(NoiseParams::official(level), 5);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let q = chunk(2.0);
        let mut a = vec![[0.0f32; 2]; 5];
        noise.perturb(&q, 1, &mut rng, &mut a);
        let first = noise.offsets().to_vec();
        let s = multiplier(&q, &a, level);
        for k in 0..5 {
            let j = k.max(1);
            for d in 0..2 {
                let want = level * s[d] * (f64::from(q[j.min(4)][d]) - f64::from(q[0][d]));
                assert!((first[k][d] - want).abs() < 1e-3);
            }
        }
        // Four more decisions with other chunks: offsets unchanged, and added to each new chunk.
        for step in 1..5 {
            let p = chunk(5.0 + step as f32);
            noise.perturb(&p, 1, &mut rng, &mut a);
            assert_eq!(noise.offsets(), &first[..]);
            for k in 0..5 {
                for d in 0..2 {
                    let want = f64::from(p[k][d]) + first[k][d];
                    assert!((f64::from(a[k][d]) - want).abs() < 1e-3);
                }
            }
        }
        // The sixth decision draws again from its own chunk.
        let p = chunk(9.0);
        noise.perturb(&p, 1, &mut rng, &mut a);
        assert_ne!(noise.offsets(), &first[..]);
    }

    #[test]
    fn zero_level_is_identity_for_both_schemes() {
        let p = chunk(1.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for params in [NoiseParams::official(0.0), NoiseParams::ar1(0.0)] {
            for ah in [1, 3, 5] {
                let mut noise = ActionNoise::new(params, 5);
                let mut a = vec![[0.0f32; 2]; 5];
                for _ in 0..7 {
                    noise.perturb(&p, ah, &mut rng, &mut a);
                    assert_eq!(a, p);
                }
            }
        }
    }

    #[test]
    fn multiplier_is_zero_mean_with_the_right_magnitude() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 20_000;
        let (mut sum, mut abs_sum) = ([0.0; 2], [0.0; 2]);
        for _ in 0..n {
            let s = draw_multiplier(&mut rng);
            for d in 0..2 {
                assert!((0.5..1.5).contains(&s[d].abs()));
                sum[d] += s[d];
                abs_sum[d] += s[d].abs();
            }
        }
        for d in 0..2 {
            // E[s] = 0 (std of the mean ≈ 1.04/√n ≈ 0.007) and E|s| = 1.
            assert!((sum[d] / n as f64).abs() < 0.03);
            assert!((abs_sum[d] / n as f64 - 1.0).abs() < 0.01);
        }
    }

    #[test]
    fn ar1_noise_is_correlated_and_leaves_the_prior() {
        let params = NoiseParams::ar1(1.0);
        let mut noise = ActionNoise::new(params, 5);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let p = vec![[256.0f32, 256.0]; 5];
        let mut a = vec![[0.0f32; 2]; 5];
        let mut xs = Vec::new();
        for _ in 0..4000 {
            noise.perturb(&p, 1, &mut rng, &mut a);
            assert_eq!(&a[1..], &p[1..]);
            xs.push(f64::from(a[0][0]) - 256.0);
        }
        let var = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        let lag1 = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / (xs.len() - 1) as f64;
        assert!((var.sqrt() - 10.0).abs() < 1.5, "std {}", var.sqrt());
        assert!(
            (lag1 / var - 0.9).abs() < 0.05,
            "lag-1 correlation {}",
            lag1 / var
        );
    }

    #[test]
    fn check_names_the_field() {
        assert!(
            NoiseParams::official(-1.0)
                .check()
                .unwrap_err()
                .contains("level")
        );
        let mut p = NoiseParams::ar1(1.0);
        p.scheme = NoiseScheme::Ar1 {
            rho: 1.0,
            scale_px: 1.0,
        };
        assert!(p.check().unwrap_err().contains("rho"));
    }
}
