//! How far a decision's samples disagree: the regime figures that say whether a selector has anything
//! to choose among, measured for every selector on the strong policy's N samples.
//!
//! Per decision, on the samples' **last planned actions** (where a chunk's motion ends):
//! - **end spread** (px): the mean distance of the N end points from their mean;
//! - **apart share**: the share of the N samples whose end lies more than [`APART_PX`] from the
//!   chosen chunk's end — the chance that the chosen chunk differs from a random sample's (what
//!   vanilla would have executed) by more than that. 0 when every sample ends in one place;
//! - **grid TVD**: the pairwise TVD̄ (paper §3, eq. of "TV-BID") between consecutive decisions' sample
//!   sets on the fixed [`GRID_BINS`] × [`GRID_BINS`] grid over [0, 512]² with γ = [`GRID_GAMMA`],
//!   whatever the selector's own grid (the TV-BID row's `mean_tvd` uses its configured bins).
//!
//! The episode's figure is the mean over its decisions (the grid TVD over those with a previous set
//! and an overlap: none at AH = PH). Selectors that draw the weak policy's samples (forward contrast)
//! also get the weak samples' end spread: a weak checkpoint as diverse as the strong one leaves the
//! contrast little to push away from.
//!
//! ```
//! use eval::rollouts::diversity::DiversityTracker;
//! use eval::rollouts::policy::PolicySamples;
//! let mut s = PolicySamples { n: 4, chunk_len: 2, latent_dim: 0, ..Default::default() };
//! s.chunks = vec![[0.0, 0.0], [100.0, 100.0], [0.0, 0.0], [110.0, 100.0],
//!                 [0.0, 0.0], [100.0, 110.0], [0.0, 0.0], [90.0, 100.0]];
//! let mut t = DiversityTracker::new();
//! t.observe(&s, None, 0, 1).unwrap();
//! let d = t.figures().unwrap();
//! assert!(d.end_spread_px > 5.0 && d.end_spread_px < 10.0);
//! assert_eq!(d.apart_share, 0.75); // the chosen end (100, 100) is 10 px from each of the others
//! assert_eq!(d.grid_tvd, None); // one decision: nothing to compare
//! ```

use serde::{Deserialize, Serialize};
use tvd::{Chunks, Estimator, Grid};

use crate::error::Result;
use crate::rollouts::policy::PolicySamples;

/// Distance (px) at the chunk's end beyond which two chunks count as different.
pub const APART_PX: f64 = 5.0;
/// Bins per axis of the fixed grid of the diversity TVD (the paper's b = 12 on [0, 512]²).
pub const GRID_BINS: usize = 12;
/// Decay γ of the diversity TVD's step weights (the selectors' default).
pub const GRID_GAMMA: f64 = 0.9;

/// An episode's diversity figures (means over its decisions).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diversity {
    /// Mean distance (px) of the samples' last planned actions from their mean.
    pub end_spread_px: f64,
    /// Share of samples whose end lies more than [`APART_PX`] from the chosen chunk's end.
    pub apart_share: f64,
    /// Pairwise TVD̄ of consecutive sample sets on the fixed grid (`None`: no decision had a previous
    /// set with an overlap).
    pub grid_tvd: Option<f64>,
    /// End spread (px) of the weak policy's samples, for selectors that draw them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weak_spread_px: Option<f64>,
}

impl Diversity {
    /// The field-wise means of `items` (each optional field over the items that have it); `None` for
    /// no items. How episodes' figures aggregate into a cell's.
    pub fn mean_of(items: &[Diversity]) -> Option<Diversity> {
        let mean =
            |xs: Vec<f64>| (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64);
        (!items.is_empty()).then(|| Diversity {
            end_spread_px: mean(items.iter().map(|d| d.end_spread_px).collect()).unwrap_or(0.0),
            apart_share: mean(items.iter().map(|d| d.apart_share).collect()).unwrap_or(0.0),
            grid_tvd: mean(items.iter().filter_map(|d| d.grid_tvd).collect()),
            weak_spread_px: mean(items.iter().filter_map(|d| d.weak_spread_px).collect()),
        })
    }
}

/// Accumulates [`Diversity`] over an episode's decisions; owns its scratch (no allocation once warm).
#[derive(Clone, Debug)]
pub struct DiversityTracker {
    estimator: Estimator,
    prev: Vec<[f32; 2]>,
    prev_n: usize,
    decisions: usize,
    spread_sum: f64,
    apart_sum: f64,
    tvd_sum: f64,
    tvd_n: usize,
    weak_sum: f64,
    weak_n: usize,
}

impl Default for DiversityTracker {
    fn default() -> Self {
        Self::new()
    }
}

impl DiversityTracker {
    /// An empty tracker.
    pub fn new() -> Self {
        let grid = Grid::pusht(GRID_BINS).expect("a valid fixed grid");
        DiversityTracker {
            estimator: Estimator::new(grid, GRID_GAMMA).expect("a valid decay"),
            prev: Vec::new(),
            prev_n: 0,
            decisions: 0,
            spread_sum: 0.0,
            apart_sum: 0.0,
            tvd_sum: 0.0,
            tvd_n: 0,
            weak_sum: 0.0,
            weak_n: 0,
        }
    }

    /// Adds a decision: its strong samples, the weak ones if the selector drew them, the index of the
    /// chunk executed, and AH (the gap to the previous decision).
    pub fn observe(
        &mut self,
        strong: &PolicySamples,
        weak: Option<&PolicySamples>,
        chosen: usize,
        ah: usize,
    ) -> Result<()> {
        let (n, ph) = (strong.n, strong.chunk_len);
        if n == 0 || ph == 0 {
            return Ok(());
        }
        if let Some(w) = weak.filter(|w| w.n > 0 && w.chunk_len > 0) {
            self.weak_sum += end_spread(w);
            self.weak_n += 1;
        }
        let spread = end_spread(strong);
        let c = end_point(strong, chosen);
        let apart = (0..n)
            .filter(|&i| dist(end_point(strong, i), c) > APART_PX)
            .count() as f64
            / n as f64;
        self.spread_sum += spread;
        self.apart_sum += apart;
        self.decisions += 1;

        let curr = Chunks::new(&strong.chunks[..n * ph], n, ph)?;
        let prev = (self.prev_n > 0)
            .then(|| Chunks::new(&self.prev[..self.prev_n * ph], self.prev_n, ph))
            .transpose()?;
        if ah <= ph
            && let Some(t) = self.estimator.pairwise(prev, curr, ah)?.mean()
        {
            self.tvd_sum += t;
            self.tvd_n += 1;
        }
        self.prev.clear();
        self.prev.extend_from_slice(&strong.chunks[..n * ph]);
        self.prev_n = n;
        Ok(())
    }

    /// The figures so far (`None` before the first decision).
    pub fn figures(&self) -> Option<Diversity> {
        (self.decisions > 0).then(|| Diversity {
            end_spread_px: self.spread_sum / self.decisions as f64,
            apart_share: self.apart_sum / self.decisions as f64,
            grid_tvd: (self.tvd_n > 0).then(|| self.tvd_sum / self.tvd_n as f64),
            weak_spread_px: (self.weak_n > 0).then(|| self.weak_sum / self.weak_n as f64),
        })
    }
}

/// Sample `i`'s last planned action.
fn end_point(s: &PolicySamples, i: usize) -> [f64; 2] {
    let p = s.chunk(i)[s.chunk_len - 1];
    [f64::from(p[0]), f64::from(p[1])]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Mean distance of the samples' last planned actions from their mean (`n > 0`, `chunk_len > 0`).
fn end_spread(s: &PolicySamples) -> f64 {
    let n = s.n;
    let mut mean = [0.0; 2];
    for i in 0..n {
        let p = end_point(s, i);
        mean[0] += p[0];
        mean[1] += p[1];
    }
    mean = [mean[0] / n as f64, mean[1] / n as f64];
    (0..n).map(|i| dist(end_point(s, i), mean)).sum::<f64>() / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunks that move from the origin to each end (`ramp`) or sit at it.
    fn samples_at(ends: &[[f32; 2]], ph: usize, ramp: bool) -> PolicySamples {
        let mut s = PolicySamples {
            n: ends.len(),
            chunk_len: ph,
            latent_dim: 0,
            ..Default::default()
        };
        for e in ends {
            for k in 0..ph {
                let f = if ramp {
                    (k + 1) as f32 / ph as f32
                } else {
                    1.0
                };
                s.chunks.push([e[0] * f, e[1] * f]);
            }
        }
        s
    }

    fn samples(ends: &[[f32; 2]], ph: usize) -> PolicySamples {
        samples_at(ends, ph, true)
    }

    #[test]
    fn identical_samples_have_no_spread_and_consecutive_identical_sets_no_tvd() {
        let s = samples_at(&[[200.0, 300.0]; 10], 5, false);
        let mut t = DiversityTracker::new();
        t.observe(&s, None, 3, 1).unwrap();
        t.observe(&s, None, 0, 1).unwrap();
        let d = t.figures().unwrap();
        assert_eq!(d.end_spread_px, 0.0);
        assert_eq!(d.apart_share, 0.0);
        assert_eq!(d.grid_tvd, Some(0.0));
        assert_eq!(d.weak_spread_px, None);
    }

    #[test]
    fn two_far_modes_spread_and_part_from_the_chosen_one() {
        let ends: Vec<[f32; 2]> = (0..10)
            .map(|i| {
                if i < 5 {
                    [100.0, 100.0]
                } else {
                    [400.0, 100.0]
                }
            })
            .collect();
        let s = samples(&ends, 5);
        let mut t = DiversityTracker::new();
        t.observe(&s, Some(&s), 7, 1).unwrap();
        let d = t.figures().unwrap();
        assert!((d.end_spread_px - 150.0).abs() < 1e-9);
        assert_eq!(d.apart_share, 0.5);
        assert_eq!(d.grid_tvd, None);
        assert_eq!(d.weak_spread_px, Some(d.end_spread_px));
    }

    #[test]
    fn disjoint_consecutive_sets_have_tvd_one_and_ah_ph_has_none() {
        let a = samples(&[[50.0, 50.0]; 6], 4);
        let b = samples(&[[480.0, 480.0]; 6], 4);
        let mut t = DiversityTracker::new();
        t.observe(&a, None, 0, 1).unwrap();
        t.observe(&b, None, 0, 1).unwrap();
        assert_eq!(t.figures().unwrap().grid_tvd, Some(1.0));
        let mut open = DiversityTracker::new();
        open.observe(&a, None, 0, 4).unwrap();
        open.observe(&b, None, 0, 4).unwrap();
        assert_eq!(open.figures().unwrap().grid_tvd, None);
    }
}
