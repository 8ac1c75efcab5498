//! The executed noise's measured size per noise level: mean and p90 of |offset| in pixels.
//!
//! The official noise is proportional to the policy's own displacement (η · s · (Q₁ − Q₀), [`crate::rollouts::noise`]),
//! so the same η means different pixel offsets for different policies; this table lets a reader compare
//! our regime with the paper's. Push-T actions are agent targets in pixels of the 512 × 512 workspace, so
//! the offset norm is in pixels.
//!
//! Per episode, [`NoiseSize::from_offsets`] summarises the Euclidean norms of the offsets added to the
//! executed actions (one per executed step). Per (AH, η), [`noise_size_table`] pools the episodes: the
//! mean is the exact pooled mean over steps; the p90 is the step-weighted mean of the per-episode p90s
//! (the pooled p90 would need every step's offset, which the records do not keep).
//!
//! Recorded by the rollout ([`crate::rollouts::rollout`]) as [`crate::rollouts::records::EpisodeResult::noise_size`]: the
//! offset the noise process added to each executed action (for `temporal-ensemble`, the ensemble's
//! weighted mean of the plans' offsets; zero at η = 0, still recorded). Stores written before the field
//! existed load with `None`.

use serde::{Deserialize, Serialize};

/// The size of the noise executed in one episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseSize {
    /// Executed steps measured.
    pub steps: usize,
    /// Mean |offset| over the steps, pixels.
    pub mean_px: f64,
    /// 90th percentile of |offset| over the steps (linear interpolation, numpy's default), pixels.
    pub p90_px: f64,
}

impl NoiseSize {
    /// Summarises the offsets added to the executed actions (one `[dx, dy]` per step, pixels); `None`
    /// for no steps.
    pub fn from_offsets(offsets: impl IntoIterator<Item = [f64; 2]>) -> Option<Self> {
        let mut norms: Vec<f64> = offsets.into_iter().map(|[x, y]| x.hypot(y)).collect();
        if norms.is_empty() {
            return None;
        }
        norms.sort_by(f64::total_cmp);
        let n = norms.len();
        let h = 0.9 * (n - 1) as f64;
        let (lo, frac) = (h.floor() as usize, h - h.floor());
        let hi = (lo + 1).min(n - 1);
        Some(Self {
            steps: n,
            mean_px: norms.iter().sum::<f64>() / n as f64,
            p90_px: norms[lo] + frac * (norms[hi] - norms[lo]),
        })
    }
}

/// One row of the noise-size table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseSizeRow {
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Episodes pooled.
    pub episodes: usize,
    /// Steps pooled.
    pub steps: usize,
    /// Mean |offset| over every pooled step, pixels.
    pub mean_px: f64,
    /// Step-weighted mean of the per-episode p90 of |offset|, pixels.
    pub p90_px: f64,
}

/// Pools per-episode sizes `(AH, η, size)` into one row per (AH, η), ascending; episodes without steps
/// should be left out by the caller (they have no `NoiseSize`).
pub fn noise_size_table(
    episodes: impl IntoIterator<Item = (usize, f64, NoiseSize)>,
) -> Vec<NoiseSizeRow> {
    let mut rows: Vec<NoiseSizeRow> = Vec::new();
    for (ah, noise, size) in episodes {
        let w = size.steps as f64;
        match rows.iter_mut().find(|r| r.ah == ah && r.noise == noise) {
            // Accumulate step-weighted sums; divided once at the end.
            Some(r) => {
                r.episodes += 1;
                r.steps += size.steps;
                r.mean_px += w * size.mean_px;
                r.p90_px += w * size.p90_px;
            }
            None => rows.push(NoiseSizeRow {
                ah,
                noise,
                episodes: 1,
                steps: size.steps,
                mean_px: w * size.mean_px,
                p90_px: w * size.p90_px,
            }),
        }
    }
    for r in &mut rows {
        let w = r.steps.max(1) as f64;
        r.mean_px /= w;
        r.p90_px /= w;
    }
    rows.sort_by(|a, b| a.ah.cmp(&b.ah).then(a.noise.total_cmp(&b.noise)));
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episode_summary_matches_numpy() {
        // Norms [5, 1, 10, 0, 1]; numpy: np.mean(...) = 3.4, np.percentile([5, 1, 10, 0, 1], 90) = 8.0.
        let s =
            NoiseSize::from_offsets([[3.0, 4.0], [0.0, 1.0], [6.0, 8.0], [0.0, 0.0], [-1.0, 0.0]])
                .unwrap();
        assert_eq!(s.steps, 5);
        assert!((s.mean_px - 3.4).abs() < 1e-12);
        assert!((s.p90_px - 8.0).abs() < 1e-12);
        assert_eq!(NoiseSize::from_offsets([]), None);
        let one = NoiseSize::from_offsets([[0.0, 2.0]]).unwrap();
        assert_eq!((one.mean_px, one.p90_px), (2.0, 2.0));
    }

    #[test]
    fn table_pools_episodes_per_level_weighted_by_steps() {
        let size = |steps, mean_px, p90_px| NoiseSize {
            steps,
            mean_px,
            p90_px,
        };
        let rows = noise_size_table([
            (3, 0.5, size(10, 9.0, 9.0)),
            (1, 1.0, size(5, 3.4, 8.0)),
            (1, 1.0, size(15, 1.0, 2.0)),
        ]);
        assert_eq!(rows.len(), 2);
        let r = rows[0];
        assert_eq!((r.ah, r.noise, r.episodes, r.steps), (1, 1.0, 2, 20));
        // (5 · 3.4 + 15 · 1) / 20 = 1.6; (5 · 8 + 15 · 2) / 20 = 3.5.
        assert!((r.mean_px - 1.6).abs() < 1e-12 && (r.p90_px - 3.5).abs() < 1e-12);
        assert_eq!((rows[1].ah, rows[1].mean_px), (3, 9.0));
    }
}
