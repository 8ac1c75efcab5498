//! Demonstrations in memory, observation statistics, training windows and batch order.
//!
//! * [`Demonstrations`]: concatenated episodes (20-d keypoint observations and 2-d actions in pixels,
//!   `episode_ends` as in a diffusion_policy zarr `meta/episode_ends`).
//! * [`ObsStats`]: per-dimension min/max over all observations, mapping to `[-1, 1]` (without the
//!   official code's zero-padding quirk, which forces min = 0, docs/reference/vqbet.md §1.1).
//! * [`Prepared`]: one window per step `t` of every episode: tokens are observations `t-W+1..t`
//!   left-padded by repeating the first frame, and token `i` predicts the chunk of `chunk_len` actions
//!   starting at its own step, padded past the episode end by repeating the last action
//!   (docs/reference/vqbet.md §5). Episodes are split into train/validation by a seeded shuffle.
//! * [`EpochSampler`]: batches are consecutive slices of per-epoch permutations, derived from
//!   `(seed, epoch)`, so the batch of any step can be recomputed on resume.

use crate::config::{ACT_DIM, OBS_DIM, ValidConfig};
use crate::error::{Error, Result};
use crate::rng::{Purpose, stream};
use rand::RngExt;
use std::ops::Range;

/// Expert or human demonstrations, episodes concatenated.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demonstrations {
    /// Keypoint observations: 9 block keypoints (x, y) then agent (x, y), pixels.
    pub obs: Vec<[f32; OBS_DIM]>,
    /// Actions (agent targets), pixels.
    pub actions: Vec<[f32; ACT_DIM]>,
    /// Exclusive end index of every episode, strictly increasing, last = `obs.len()`.
    pub episode_ends: Vec<usize>,
}

impl Demonstrations {
    /// Checks lengths, episode boundaries and finiteness.
    pub fn validate(&self) -> Result<()> {
        if self.obs.len() != self.actions.len() {
            return Err(Error::Data(format!(
                "{} observations but {} actions",
                self.obs.len(),
                self.actions.len()
            )));
        }
        if self.episode_ends.is_empty() {
            return Err(Error::Data("no episodes (episode_ends is empty)".into()));
        }
        let mut prev = 0;
        for (e, &end) in self.episode_ends.iter().enumerate() {
            if end <= prev {
                return Err(Error::Data(format!(
                    "episode_ends[{e}] = {end} is not greater than the previous end {prev} (empty or unordered episode)"
                )));
            }
            prev = end;
        }
        if prev != self.obs.len() {
            return Err(Error::Data(format!(
                "last episode end {prev} differs from the number of steps {}",
                self.obs.len()
            )));
        }
        if let Some(i) = self
            .obs
            .iter()
            .position(|o| o.iter().any(|v| !v.is_finite()))
        {
            return Err(Error::Data(format!("observation {i} is not finite")));
        }
        if let Some(i) = self
            .actions
            .iter()
            .position(|a| a.iter().any(|v| !v.is_finite()))
        {
            return Err(Error::Data(format!("action {i} is not finite")));
        }
        Ok(())
    }

    /// Number of episodes.
    pub fn n_episodes(&self) -> usize {
        self.episode_ends.len()
    }

    /// Step range of episode `e`.
    pub fn episode(&self, e: usize) -> Range<usize> {
        let start = if e == 0 { 0 } else { self.episode_ends[e - 1] };
        start..self.episode_ends[e]
    }

    /// A 64-bit FNV-1a hash of all values, stored in checkpoints to refuse resuming on other data.
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        for o in &self.obs {
            for v in o {
                eat(&v.to_le_bytes());
            }
        }
        for a in &self.actions {
            for v in a {
                eat(&v.to_le_bytes());
            }
        }
        for e in &self.episode_ends {
            eat(&(*e as u64).to_le_bytes());
        }
        h
    }
}

/// Per-dimension observation range, mapping `[min, max]` to `[-1, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsStats {
    /// Minimum of every dimension.
    pub min: [f32; OBS_DIM],
    /// Maximum of every dimension.
    pub max: [f32; OBS_DIM],
}

impl ObsStats {
    /// Statistics of `obs` (non-empty).
    pub fn from_obs(obs: &[[f32; OBS_DIM]]) -> ObsStats {
        let mut min = [f32::INFINITY; OBS_DIM];
        let mut max = [f32::NEG_INFINITY; OBS_DIM];
        for o in obs {
            for k in 0..OBS_DIM {
                min[k] = min[k].min(o[k]);
                max[k] = max[k].max(o[k]);
            }
        }
        ObsStats { min, max }
    }

    /// `2 (x - min) / (max - min) - 1`; a constant dimension maps to 0.
    pub fn normalize(&self, x: &[f32; OBS_DIM], out: &mut [f32]) {
        for k in 0..OBS_DIM {
            let half = 0.5 * (self.max[k] - self.min[k]);
            let mid = 0.5 * (self.max[k] + self.min[k]);
            out[k] = if half > 1e-6 {
                (x[k] - mid) / half
            } else {
                0.0
            };
        }
    }
}

/// Episode indices of the training and validation splits.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// Training episodes (sorted).
    pub train: Vec<usize>,
    /// Held-out episodes (sorted).
    pub val: Vec<usize>,
}

/// Seeded split: `round(val_fraction * n)` episodes (at least 1 when the fraction is positive and there
/// are at least 2 episodes) are held out.
pub fn split_episodes(n: usize, val_fraction: f64, seed: u64) -> Split {
    let mut ids: Vec<usize> = (0..n).collect();
    let mut rng = stream(seed, Purpose::Split, 0, 0);
    shuffle(&mut ids, &mut rng);
    let mut n_val = (val_fraction * n as f64).round() as usize;
    if val_fraction > 0.0 && n >= 2 {
        n_val = n_val.max(1);
    }
    n_val = n_val.min(n.saturating_sub(1));
    let mut val = ids[..n_val].to_vec();
    let mut train = ids[n_val..].to_vec();
    val.sort_unstable();
    train.sort_unstable();
    Split { train, val }
}

/// Fisher-Yates shuffle.
pub fn shuffle<T, R: rand::Rng + ?Sized>(v: &mut [T], rng: &mut R) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// Windows of one split: `tokens[w * obs_window + i]` is the global step of token `i` of window `w`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Windows {
    /// Global step index of every token.
    pub tokens: Vec<u32>,
    /// Tokens per window.
    pub obs_window: usize,
    /// Global step indices of the split (chunks for phase 1).
    pub steps: Vec<u32>,
}

impl Windows {
    /// Number of windows.
    pub fn len(&self) -> usize {
        self.tokens.len() / self.obs_window.max(1)
    }
    /// `true` if there are no windows.
    pub fn is_empty(&self) -> bool {
        self.tokens.is_empty()
    }
}

/// Everything training reads, derived once from [`Demonstrations`].
#[derive(Clone, Debug)]
pub struct Prepared {
    /// Observation statistics.
    pub stats: ObsStats,
    /// Normalised observation of every step `[steps, OBS_DIM]`.
    pub obs_norm: Vec<f32>,
    /// Target chunk of every step, pixels `[steps, chunk_dim]`.
    pub chunks: Vec<f32>,
    /// Flattened chunk width.
    pub chunk_dim: usize,
    /// Episode split.
    pub split: Split,
    /// Training windows.
    pub train: Windows,
    /// Validation windows.
    pub val: Windows,
    /// [`Demonstrations::fingerprint`].
    pub fingerprint: u64,
}

impl Prepared {
    /// Validates `demos` and builds statistics, chunks and windows for `cfg`.
    pub fn new(demos: &Demonstrations, cfg: &ValidConfig) -> Result<Prepared> {
        demos.validate()?;
        let (w, l) = (cfg.data.obs_window, cfg.data.chunk_len);
        let cd = l * ACT_DIM;
        let n = demos.obs.len();
        if n > u32::MAX as usize {
            return Err(Error::Data(format!("{n} steps exceed the supported 2^32")));
        }
        let stats = ObsStats::from_obs(&demos.obs);
        let mut obs_norm = vec![0.0f32; n * OBS_DIM];
        for (o, row) in demos.obs.iter().zip(obs_norm.chunks_exact_mut(OBS_DIM)) {
            stats.normalize(o, row);
        }
        let mut chunks = vec![0.0f32; n * cd];
        for e in 0..demos.n_episodes() {
            let r = demos.episode(e);
            for s in r.clone() {
                for k in 0..l {
                    let a = demos.actions[(s + k).min(r.end - 1)];
                    chunks[s * cd + k * ACT_DIM] = a[0];
                    chunks[s * cd + k * ACT_DIM + 1] = a[1];
                }
            }
        }
        let split = split_episodes(demos.n_episodes(), cfg.data.val_fraction, cfg.seed);
        let windows = |eps: &[usize]| {
            let mut win = Windows {
                obs_window: w,
                ..Default::default()
            };
            for &e in eps {
                let r = demos.episode(e);
                for t in r.clone() {
                    win.steps.push(t as u32);
                    for i in 0..w {
                        let s = (t + i + 1).saturating_sub(w).max(r.start);
                        win.tokens.push(s as u32);
                    }
                }
            }
            win
        };
        let train = windows(&split.train);
        let val = windows(&split.val);
        Ok(Prepared {
            stats,
            obs_norm,
            chunks,
            chunk_dim: cd,
            split,
            train,
            val,
            fingerprint: demos.fingerprint(),
        })
    }
}

/// Batches as consecutive slices of per-epoch permutations of `0..n`.
#[derive(Clone, Debug)]
pub struct EpochSampler {
    n: usize,
    seed: u64,
    purpose: Purpose,
    epoch: Option<u64>,
    perm: Vec<u32>,
}

impl EpochSampler {
    /// A sampler over `n > 0` items.
    pub fn new(n: usize, seed: u64, purpose: Purpose) -> Self {
        assert!(n > 0);
        EpochSampler {
            n,
            seed,
            purpose,
            epoch: None,
            perm: Vec::new(),
        }
    }

    fn load(&mut self, epoch: u64) {
        if self.epoch != Some(epoch) {
            self.perm.clear();
            self.perm.extend(0..self.n as u32);
            shuffle(
                &mut self.perm,
                &mut stream(self.seed, self.purpose, epoch, 0),
            );
            self.epoch = Some(epoch);
        }
    }

    /// Items of batch `step` (0-based) of size `batch` into `out`.
    pub fn batch(&mut self, step: usize, batch: usize, out: &mut Vec<u32>) {
        out.clear();
        let start = step as u64 * batch as u64;
        for p in start..start + batch as u64 {
            self.load(p / self.n as u64);
            out.push(self.perm[(p % self.n as u64) as usize]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Params;

    fn demos() -> Demonstrations {
        // Two episodes of 3 and 2 steps; obs dim 0 = step index, actions = (10 s, -s).
        let mut d = Demonstrations::default();
        for s in 0..5 {
            let mut o = [1.0f32; OBS_DIM];
            o[0] = s as f32;
            d.obs.push(o);
            d.actions.push([10.0 * s as f32, -(s as f32)]);
        }
        d.episode_ends = vec![3, 5];
        d
    }

    #[test]
    fn windows_pad_left_and_chunks_pad_right() {
        let mut p = Params::tiny();
        p.data.val_fraction = 0.0;
        p.data.obs_window = 3;
        p.data.chunk_len = 2;
        let cfg = p.check().unwrap();
        let prep = Prepared::new(&demos(), &cfg).unwrap();
        assert_eq!(prep.train.len(), 5);
        // Window ending at step 1 of episode 0: tokens [0, 0, 1]; at step 3 (first of episode 1): [3, 3, 3].
        assert_eq!(&prep.train.tokens[3..6], &[0, 0, 1]);
        assert_eq!(&prep.train.tokens[9..12], &[3, 3, 3]);
        assert_eq!(&prep.train.tokens[12..15], &[3, 3, 4]);
        // Chunk of step 2 (last of episode 0) repeats the last action.
        assert_eq!(&prep.chunks[2 * 4..3 * 4], &[20.0, -2.0, 20.0, -2.0]);
        assert_eq!(&prep.chunks[3 * 4..4 * 4], &[30.0, -3.0, 40.0, -4.0]);
        // Normalisation: dim 0 spans 0..4 -> [-1, 1]; constant dim -> 0.
        assert_eq!(prep.obs_norm[0], -1.0);
        assert_eq!(prep.obs_norm[4 * OBS_DIM], 1.0);
        assert_eq!(prep.obs_norm[1], 0.0);
    }

    #[test]
    fn bad_demonstrations_are_rejected_with_a_reason() {
        let mut d = demos();
        d.episode_ends = vec![3, 3, 5];
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("episode_ends[1]")
        );
        let mut d = demos();
        d.actions.pop();
        assert!(d.validate().unwrap_err().to_string().contains("actions"));
        let mut d = demos();
        d.obs[2][4] = f32::NAN;
        assert!(
            d.validate()
                .unwrap_err()
                .to_string()
                .contains("observation 2")
        );
        let mut d = demos();
        d.episode_ends = vec![3, 4];
        assert!(d.validate().is_err());
    }

    #[test]
    fn split_holds_out_a_fraction_and_covers_all() {
        let s = split_episodes(20, 0.1, 42);
        assert_eq!(s.val.len(), 2);
        let mut all: Vec<usize> = s.train.iter().chain(&s.val).copied().collect();
        all.sort_unstable();
        assert_eq!(all, (0..20).collect::<Vec<_>>());
        assert_eq!(s, split_episodes(20, 0.1, 42));
    }

    #[test]
    fn sampler_visits_every_item_once_per_epoch_and_is_recomputable() {
        let mut a = EpochSampler::new(10, 3, Purpose::Phase2Batches);
        let mut seen = Vec::new();
        let mut out = Vec::new();
        for step in 0..5 {
            a.batch(step, 2, &mut out);
            seen.extend_from_slice(&out);
        }
        seen.sort_unstable();
        assert_eq!(seen, (0..10).collect::<Vec<u32>>());
        let mut b = EpochSampler::new(10, 3, Purpose::Phase2Batches);
        let mut out_b = Vec::new();
        b.batch(7, 3, &mut out_b);
        a.batch(7, 3, &mut out);
        assert_eq!(out, out_b);
    }
}
