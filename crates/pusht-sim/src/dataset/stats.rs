//! Summary statistics of a [`PushTDataset`]: counts, episode lengths, per-column ranges and means of
//! state and action, and the size of consecutive action steps (how far the "mouse" moves per tick).

use serde::Serialize;

use super::PushTDataset;
use super::layout::{ACTION_COLUMNS, STATE_COLUMNS};

/// Minimum, maximum and mean of one column.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ColumnStats {
    /// Column name, e.g. `agent_x`.
    pub name: String,
    /// Smallest value.
    pub min: f32,
    /// Largest value.
    pub max: f32,
    /// Mean, accumulated in f64.
    pub mean: f64,
}

/// Distribution summary of a non-empty sample (quantiles interpolate linearly, as numpy's default).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Smallest value.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
}

impl Summary {
    /// Summarises `values`; `None` when empty.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let x = p * (v.len() - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
        };
        Some(Self {
            min: v[0],
            median: q(0.5),
            p90: q(0.9),
            max: v[v.len() - 1],
            mean: v.iter().sum::<f64>() / v.len() as f64,
        })
    }
}

/// Statistics shown by `inspect`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatasetStats {
    /// Total steps T.
    pub steps: usize,
    /// Number of episodes E.
    pub episodes: usize,
    /// Episode lengths in steps.
    pub episode_length: Summary,
    /// One entry per state column ([`STATE_COLUMNS`]).
    pub state: Vec<ColumnStats>,
    /// One entry per action column ([`ACTION_COLUMNS`]).
    pub action: Vec<ColumnStats>,
    /// Euclidean distance between consecutive actions within an episode, px; `None` if every episode
    /// has a single step.
    pub action_step: Option<Summary>,
    /// Fraction of steps with at least one agent-block contact; `None` without `data/n_contacts`.
    pub contact_fraction: Option<f64>,
    /// Whether `data/keypoint` is present.
    pub has_keypoint: bool,
}

fn columns<const N: usize>(rows: &[[f32; N]], names: [&str; N]) -> Vec<ColumnStats> {
    (0..N)
        .map(|c| {
            let (mut min, mut max, mut sum) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64);
            for r in rows {
                min = min.min(r[c]);
                max = max.max(r[c]);
                sum += f64::from(r[c]);
            }
            ColumnStats {
                name: names[c].to_string(),
                min,
                max,
                mean: sum / rows.len().max(1) as f64,
            }
        })
        .collect()
}

impl DatasetStats {
    /// Computes the statistics of a validated dataset (an empty one has no length summary; callers get
    /// datasets from [`PushTDataset::read`] or after [`PushTDataset::validate`]).
    pub fn of(ds: &PushTDataset) -> Self {
        let lengths: Vec<f64> = ds.episodes().map(|r| r.len() as f64).collect();
        let mut steps = Vec::with_capacity(ds.len());
        for r in ds.episodes() {
            for w in ds.action[r].windows(2) {
                steps.push(f64::from(w[1][0] - w[0][0]).hypot(f64::from(w[1][1] - w[0][1])));
            }
        }
        let contact_fraction = ds
            .n_contacts
            .as_ref()
            .map(|nc| nc.iter().filter(|&&n| n > 0.0).count() as f64 / nc.len().max(1) as f64);
        Self {
            steps: ds.len(),
            episodes: ds.num_episodes(),
            episode_length: Summary::of(&lengths).unwrap_or(Summary {
                min: 0.0,
                median: 0.0,
                p90: 0.0,
                max: 0.0,
                mean: 0.0,
            }),
            state: columns(&ds.state, STATE_COLUMNS),
            action: columns(&ds.action, ACTION_COLUMNS),
            action_step: Summary::of(&steps),
            contact_fraction,
            has_keypoint: ds.keypoint.is_some(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_like_numpy() {
        // numpy.percentile([1, 2, 3, 4], [50, 90]) = [2.5, 3.7]
        let s = Summary::of(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!(s.median, 2.5);
        assert!((s.p90 - 3.7).abs() < 1e-12);
        assert_eq!((s.min, s.max, s.mean), (1.0, 4.0, 2.5));
        assert!(Summary::of(&[]).is_none());
    }
}
