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
//! **Common random numbers.** The randomness of draw j of (seed, episode) is a fresh
//! ChaCha8 keyed by (seed, episode, j) ([`crate::rollouts::rng::keyed`]): the official multiplier of draw j is
//! [`official_multiplier`]`(seed, episode, j)`, and the AR(1) innovation of executed step t is
//! [`ar1_innovation`]`(seed, episode, t)`. Neither depends on the policy's sampling streams nor on what
//! another draw consumed. Draws happen at fixed steps (official: every 5 steps at AH = 1, every
//! decision at AH > 1; AR(1): every step), so within a seed every selector sees the same multipliers at
//! the same steps, from the same start states. What is *not* shared: the official offsets scale with
//! each selector's own chunk (η·s·(Q₁ − Q₀)), so they differ as soon as the chosen chunks differ, and
//! the trajectories diverge after the first differing choice (expected: the pairing is on start states
//! and noise draws, not on outcomes). The AR(1) offsets do not depend on the chunk: they are identical
//! across selectors step by step until an episode ends.
//!
//! ```
//! use eval::rollouts::noise::{ActionNoise, NoiseParams, official_multiplier};
//! let mut noise = ActionNoise::new(NoiseParams::official(1.0), 5, 0, 7); // seed 0, episode 7
//! let chunk = [[100.0f32, 100.0], [110.0, 100.0], [120.0, 100.0], [130.0, 100.0], [140.0, 100.0]];
//! let mut plan = [[0.0f32; 2]; 5];
//! let s = noise.perturb(&chunk, 3, &mut plan);
//! assert_eq!(s, Some(official_multiplier(0, 7, 0))); // draw 0 of (seed 0, episode 7)
//! // y never moves: the chunk has no vertical displacement.
//! assert!(plan.iter().all(|a| a[1] == 100.0));
//! ```

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};
use crate::rollouts::rng::{EvalPurpose, keyed};

/// Which noise process perturbs the executed actions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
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
#[serde(deny_unknown_fields)]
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

    /// Checks the fields; the error names the offending one (`level`, `window`, `rho`, `scale_px`).
    pub fn check(&self) -> Result<()> {
        let bad = |field: &str, reason: String| Err(EvalError::invalid(field, reason));
        if !self.level.is_finite() || self.level < 0.0 {
            return bad(
                "level",
                format!("must be finite and >= 0, got {}", self.level),
            );
        }
        match self.scheme {
            NoiseScheme::Official { window: 0 } => bad("window", "must be >= 1".into()),
            NoiseScheme::Ar1 { rho, .. } if !(0.0..1.0).contains(&rho) => {
                bad("rho", format!("must be in [0, 1), got {rho}"))
            }
            NoiseScheme::Ar1 { scale_px, .. } if !scale_px.is_finite() || scale_px < 0.0 => bad(
                "scale_px",
                format!("must be finite and >= 0, got {scale_px}"),
            ),
            _ => Ok(()),
        }
    }
}

/// Per-episode noise state, keyed by (evaluation seed, episode). Create one per episode (or call
/// [`ActionNoise::reset`]).
#[derive(Clone, Debug)]
pub struct ActionNoise {
    params: NoiseParams,
    seed: u64,
    episode: u64,
    /// Offsets `η·s·[cum0, cum0, cum1, …]` of the current draw, one per chunk step.
    offsets: Vec<[f64; 2]>,
    /// Offsets added to each plan step by the last [`ActionNoise::perturb`].
    applied: Vec<[f64; 2]>,
    /// Decisions since the last draw (AH = 1, official scheme).
    counter: usize,
    /// Official draws made so far (the next draw's index).
    draws: u64,
    /// Executed steps covered by earlier decisions (the AR(1) key of the next step).
    steps: u64,
    /// AR(1) state.
    ar: [f64; 2],
}

impl ActionNoise {
    /// Noise for chunks of `ph` steps in episode `episode` of evaluation seed `seed`.
    pub fn new(params: NoiseParams, ph: usize, seed: u64, episode: u64) -> Self {
        Self {
            params,
            seed,
            episode,
            offsets: vec![[0.0; 2]; ph],
            applied: vec![[0.0; 2]; ph],
            counter: 0,
            draws: 0,
            steps: 0,
            ar: [0.0; 2],
        }
    }

    /// The parameters.
    pub fn params(&self) -> &NoiseParams {
        &self.params
    }

    /// Forgets every draw (start of the same episode again).
    pub fn reset(&mut self) {
        self.offsets.iter_mut().for_each(|o| *o = [0.0; 2]);
        self.applied.iter_mut().for_each(|o| *o = [0.0; 2]);
        self.counter = 0;
        self.draws = 0;
        self.steps = 0;
        self.ar = [0.0; 2];
    }

    /// Noises the chunk `chosen` (PH × 2) selected at a decision executed with action horizon `ah`,
    /// writing the noised plan into `plan` (PH × 2): `plan[..ah]` are the actions to execute,
    /// `plan[ah..]` the prior for the next decision. Returns the official multiplier if this decision
    /// made a draw (its index is [`draws`](Self::draws)` − 1`).
    pub fn perturb(
        &mut self,
        chosen: &[[f32; 2]],
        ah: usize,
        plan: &mut [[f32; 2]],
    ) -> Option<[f64; 2]> {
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
        let mut drawn = None;
        match self.params.scheme {
            NoiseScheme::Official { window } => {
                let draw = if ah == 1 {
                    self.counter == 0
                } else {
                    level > 0.0
                };
                if draw {
                    let s = official_multiplier(self.seed, self.episode, self.draws);
                    self.draws += 1;
                    self.set_offsets(chosen, level, s);
                    drawn = Some(s);
                } else if ah > 1 {
                    self.offsets.iter_mut().for_each(|o| *o = [0.0; 2]);
                }
                if ah == 1 {
                    self.counter = (self.counter + 1) % window;
                }
                self.applied.copy_from_slice(&self.offsets);
            }
            NoiseScheme::Ar1 { rho, scale_px } => {
                let innovation = (1.0 - rho * rho).sqrt();
                self.applied.iter_mut().for_each(|o| *o = [0.0; 2]);
                for k in 0..ah {
                    let xi = ar1_innovation(self.seed, self.episode, self.steps + k as u64);
                    for d in 0..2 {
                        self.ar[d] = rho * self.ar[d] + innovation * xi[d];
                        self.applied[k][d] = level * scale_px * self.ar[d];
                    }
                }
            }
        }
        self.steps += ah as u64;
        for (p, o) in plan.iter_mut().zip(&self.applied) {
            p[0] = (f64::from(p[0]) + o[0]) as f32;
            p[1] = (f64::from(p[1]) + o[1]) as f32;
        }
        drawn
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

    /// The offsets the last [`perturb`](Self::perturb) added to each plan step (pixels; zero where it
    /// added nothing, e.g. the prior under AR(1), or everywhere at η = 0).
    pub fn applied(&self) -> &[[f64; 2]] {
        &self.applied
    }

    /// Official draws made since the start of the episode.
    pub fn draws(&self) -> u64 {
        self.draws
    }
}

/// The official multiplier of draw `draw` of (`seed`, `episode`): [`draw_multiplier`] from a fresh
/// generator keyed by the three ([`crate::rollouts::rng::keyed`]).
pub fn official_multiplier(seed: u64, episode: u64, draw: u64) -> [f64; 2] {
    draw_multiplier(&mut keyed(seed, episode, EvalPurpose::Noise, draw))
}

/// The AR(1) innovation ξ ~ N(0, I) of executed step `step` of (`seed`, `episode`), from a fresh
/// generator keyed by the three.
pub fn ar1_innovation(seed: u64, episode: u64, step: u64) -> [f64; 2] {
    let mut rng = keyed(seed, episode, EvalPurpose::Noise, step);
    [
        StandardNormal.sample(&mut rng),
        StandardNormal.sample(&mut rng),
    ]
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
        let mut noise = ActionNoise::new(NoiseParams::official(level), 5, 7, 0);
        for trial in 0..20 {
            let p = chunk(1.0 + trial as f32);
            let mut a = vec![[0.0f32; 2]; 5];
            let drawn = noise.perturb(&p, 3, &mut a);
            assert_eq!(drawn, Some(official_multiplier(7, 0, trial)));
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
        let mut noise = ActionNoise::new(NoiseParams::official(level), 5, 3, 1);
        let q = chunk(2.0);
        let mut a = vec![[0.0f32; 2]; 5];
        assert_eq!(
            noise.perturb(&q, 1, &mut a),
            Some(official_multiplier(3, 1, 0))
        );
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
            assert_eq!(noise.perturb(&p, 1, &mut a), None);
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
        assert_eq!(
            noise.perturb(&p, 1, &mut a),
            Some(official_multiplier(3, 1, 1))
        );
        assert_ne!(noise.offsets(), &first[..]);
        assert_eq!(noise.draws(), 2);
    }

    #[test]
    fn zero_level_is_identity_for_both_schemes() {
        let p = chunk(1.0);
        for params in [NoiseParams::official(0.0), NoiseParams::ar1(0.0)] {
            for ah in [1, 3, 5] {
                let mut noise = ActionNoise::new(params, 5, 1, 0);
                let mut a = vec![[0.0f32; 2]; 5];
                for _ in 0..7 {
                    noise.perturb(&p, ah, &mut a);
                    assert_eq!(a, p);
                    assert!(noise.applied().iter().all(|o| *o == [0.0; 2]));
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
        let mut noise = ActionNoise::new(params, 5, 5, 0);
        let p = vec![[256.0f32, 256.0]; 5];
        let mut a = vec![[0.0f32; 2]; 5];
        let mut xs = Vec::new();
        for _ in 0..4000 {
            noise.perturb(&p, 1, &mut a);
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
    fn draws_are_keyed_by_index_not_by_history() {
        // Official: draw j is the same whatever the chunks and whatever else the episode did.
        let mut a = ActionNoise::new(NoiseParams::official(1.0), 5, 9, 4);
        let mut b = ActionNoise::new(NoiseParams::official(1.0), 5, 9, 4);
        let mut plan = vec![[0.0f32; 2]; 5];
        for j in 0..6u64 {
            let sa = a.perturb(&chunk(1.0 + j as f32), 3, &mut plan);
            let sb = b.perturb(&chunk(40.0 - j as f32), 3, &mut plan);
            assert_eq!(sa, sb);
            assert_eq!(sa, Some(official_multiplier(9, 4, j)));
        }
        assert_ne!(official_multiplier(9, 4, 0), official_multiplier(9, 5, 0));
        assert_ne!(official_multiplier(9, 4, 0), official_multiplier(8, 4, 0));
        // AR(1): the offset of step t follows from the innovations of steps 0..=t, whatever the AH.
        let (rho, scale) = (0.9, 10.0);
        let mut n = [0.0f64; 2];
        let want: Vec<[f64; 2]> = (0..6)
            .map(|t| {
                let xi = ar1_innovation(9, 4, t);
                for d in 0..2 {
                    n[d] = rho * n[d] + (1.0f64 - rho * rho).sqrt() * xi[d];
                }
                [1.5 * scale * n[0], 1.5 * scale * n[1]]
            })
            .collect();
        for ah in [1, 3] {
            let mut noise = ActionNoise::new(NoiseParams::ar1(1.5), 5, 9, 4);
            let mut got = Vec::new();
            for k in 0..6 / ah {
                noise.perturb(&chunk(k as f32), ah, &mut plan);
                got.extend_from_slice(&noise.applied()[..ah]);
                assert!(noise.applied()[ah..].iter().all(|o| *o == [0.0; 2]));
            }
            assert_eq!(got, want, "ah {ah}");
        }
    }

    #[test]
    fn check_names_the_field() {
        let e = NoiseParams::official(-1.0).check().unwrap_err().to_string();
        assert!(e.starts_with("level:"), "{e}");
        let mut p = NoiseParams::ar1(1.0);
        p.scheme = NoiseScheme::Ar1 {
            rho: 1.0,
            scale_px: 1.0,
        };
        assert!(p.check().unwrap_err().to_string().starts_with("rho:"));
    }
}
