//! The start states of the two evaluation stages: tuning and test, disjoint by construction.
//!
//! Table 1's protocol (paper §4–5) picks one configuration per loop mode and reports it; picking on the
//! episodes one reports on biases the reported rate upwards, so the pick is made on *tuning* start states
//! and the table on held-out *test* start states. Push-T start states are the diffusion_policy legacy reset
//! with an integer seed; the official evaluation uses seeds 100000 + i (bid-reference §7). Here:
//!
//! | stage | evaluation seed k, episode i | default |
//! |---|---|---|
//! | [`Stage::Test`] | `test.base + k·stride + i` | 100000 + k·200 + i (the diffusion_policy test seeds) |
//! | [`Stage::Tuning`] | `tuning.base + k·stride + i` | 200000 + k·200 + i |
//!
//! So each evaluation seed has its own start states (in bid_lerobot a seed changes the start states too),
//! and with `episodes ≤ stride` the blocks of different seeds never overlap. [`ProtocolParams::check`]
//! also proves the two stages disjoint and every reset seed a `u32` (the legacy reset's seed type).
//! The evaluation seed k also keys the sampling and noise streams ([`crate::rollouts::rng`]); a rollout of seed k
//! starts at `env_seed_start = `[`Protocol::env_seed_start`]`(stage, k)` and adds the episode index.
//!
//! ```
//! use eval::protocol::stages::{ProtocolParams, Stage};
//! let p = ProtocolParams::default().check().unwrap();
//! assert_eq!(p.env_seed(Stage::Test, 2, 7), Some(100_407));
//! assert_eq!(p.env_seed(Stage::Tuning, 0, 0), Some(200_000));
//! assert_eq!(p.locate(100_407), Some((Stage::Test, 2, 7)));
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{EvalError, Result};

/// Which stage a start state belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Configuration selection (s, b, CQ); never reported as Table 1.
    Tuning,
    /// The held-out start states Table 1 reports.
    Test,
}

impl Stage {
    /// A word for messages and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Tuning => "tuning",
            Self::Test => "test",
        }
    }
}

/// Size and first reset seed of one stage.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageParams {
    /// Reset seed of seed 0, episode 0.
    pub base: u64,
    /// Evaluation seeds k = 0..seeds.
    pub seeds: u64,
    /// Episodes per seed, i = 0..episodes (at most `stride`).
    pub episodes: u64,
}

/// The layout of both stages, unchecked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolParams {
    /// Reset seeds between consecutive evaluation seeds' first episodes.
    pub stride: u64,
    /// The tuning stage.
    pub tuning: StageParams,
    /// The test stage.
    pub test: StageParams,
}

impl Default for ProtocolParams {
    /// Tuning 200000 + k·200 + i (3 × 50), test 100000 + k·200 + i (3 × 200): the `paper` preset's protocol.
    fn default() -> Self {
        Self {
            stride: 200,
            tuning: StageParams {
                base: 200_000,
                seeds: 3,
                episodes: 50,
            },
            test: StageParams {
                base: 100_000,
                seeds: 3,
                episodes: 200,
            },
        }
    }
}

/// A checked [`ProtocolParams`]: stages disjoint, blocks within a stage disjoint, seeds fit a `u32`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Protocol {
    p: ProtocolParams,
}

impl ProtocolParams {
    /// Checks the layout; the error names the offending field.
    pub fn check(&self) -> Result<Protocol> {
        let bad = |field: String, m: String| Err(EvalError::invalid(field, m));
        if self.stride == 0 {
            return bad("stride".into(), "must be >= 1".into());
        }
        let mut ranges = Vec::new();
        for (name, s) in [("tuning", &self.tuning), ("test", &self.test)] {
            for (field, v) in [("seeds", s.seeds), ("episodes", s.episodes)] {
                if v == 0 {
                    return bad(format!("{name}.{field}"), "must be >= 1".into());
                }
            }
            if s.episodes > self.stride {
                return bad(
                    format!("{name}.episodes"),
                    format!(
                        "{} exceeds stride = {}: seed k's episodes would reuse seed k+1's start states",
                        s.episodes, self.stride
                    ),
                );
            }
            // Last reset seed used: base + (seeds − 1)·stride + episodes − 1.
            let last = (s.seeds - 1)
                .checked_mul(self.stride)
                .and_then(|x| x.checked_add(s.base))
                .and_then(|x| x.checked_add(s.episodes - 1))
                .filter(|&x| x <= u64::from(u32::MAX));
            let Some(last) = last else {
                return bad(
                    format!("{name}.base"),
                    format!(
                        "reset seeds from {} overflow u32 (the legacy reset's seed type)",
                        s.base
                    ),
                );
            };
            ranges.push((name, s.base, last));
        }
        let (t, u) = (ranges[0], ranges[1]);
        if t.1 <= u.2 && u.1 <= t.2 {
            return bad(
                "test.seeds".into(),
                format!(
                    "tuning reset seeds {}..={} overlap test reset seeds {}..={}",
                    t.1, t.2, u.1, u.2
                ),
            );
        }
        Ok(Protocol { p: *self })
    }
}

impl Protocol {
    /// The parameters.
    pub fn params(&self) -> &ProtocolParams {
        &self.p
    }

    fn stage(&self, stage: Stage) -> &StageParams {
        match stage {
            Stage::Tuning => &self.p.tuning,
            Stage::Test => &self.p.test,
        }
    }

    /// Reset seed of episode 0 of evaluation seed `seed` in `stage` (the rollout's `env_seed_start`);
    /// `None` when `seed` is not one of the stage's seeds.
    pub fn env_seed_start(&self, stage: Stage, seed: u64) -> Option<u64> {
        let s = self.stage(stage);
        (seed < s.seeds).then(|| s.base + seed * self.p.stride)
    }

    /// Reset seed of (`stage`, evaluation seed `seed`, episode `episode`); `None` outside the stage.
    pub fn env_seed(&self, stage: Stage, seed: u64, episode: u64) -> Option<u64> {
        let s = self.stage(stage);
        (episode < s.episodes)
            .then(|| self.env_seed_start(stage, seed))
            .flatten()
            .map(|x| x + episode)
    }

    /// The (stage, seed, episode) a reset seed belongs to, if any: the inverse of [`Protocol::env_seed`].
    pub fn locate(&self, env_seed: u64) -> Option<(Stage, u64, u64)> {
        [Stage::Tuning, Stage::Test].into_iter().find_map(|stage| {
            let s = self.stage(stage);
            let off = env_seed.checked_sub(s.base)?;
            let (k, i) = (off / self.p.stride, off % self.p.stride);
            (k < s.seeds && i < s.episodes).then_some((stage, k, i))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    fn all(p: &Protocol, stage: Stage) -> Vec<u64> {
        let s = *p.stage(stage);
        (0..s.seeds)
            .flat_map(|k| (0..s.episodes).map(move |i| (k, i)))
            .map(|(k, i)| p.env_seed(stage, k, i).unwrap())
            .collect()
    }

    #[test]
    fn default_layout_is_the_issue_protocol() {
        let p = ProtocolParams::default().check().unwrap();
        // Test seed k uses 100000 + k·200 + i.
        for k in 0..3 {
            for i in [0, 1, 199] {
                assert_eq!(p.env_seed(Stage::Test, k, i), Some(100_000 + k * 200 + i));
            }
            assert_eq!(p.env_seed_start(Stage::Test, k), Some(100_000 + 200 * k));
        }
        assert_eq!(p.env_seed(Stage::Test, 0, 200), None);
        assert_eq!(p.env_seed(Stage::Test, 3, 0), None);
        assert_eq!(p.env_seed(Stage::Tuning, 1, 49), Some(200_249));
        assert_eq!(p.env_seed(Stage::Tuning, 1, 50), None);
    }

    #[test]
    fn stages_are_disjoint_and_every_seed_has_its_own_start_states() {
        let p = ProtocolParams::default().check().unwrap();
        let tuning = all(&p, Stage::Tuning);
        let test = all(&p, Stage::Test);
        let t: BTreeSet<u64> = tuning.iter().copied().collect();
        let u: BTreeSet<u64> = test.iter().copied().collect();
        // No reset seed repeats inside a stage (so seeds do not share start states) or across stages.
        assert_eq!(t.len(), tuning.len());
        assert_eq!(u.len(), test.len());
        assert!(t.is_disjoint(&u));
        // locate inverts env_seed everywhere, and says nothing outside the stages.
        for stage in [Stage::Tuning, Stage::Test] {
            let s = *p.stage(stage);
            for k in 0..s.seeds {
                for i in 0..s.episodes {
                    let e = p.env_seed(stage, k, i).unwrap();
                    assert_eq!(p.locate(e), Some((stage, k, i)));
                }
            }
        }
        assert_eq!(p.locate(100_000 + 200 + 200), Some((Stage::Test, 2, 0)));
        assert_eq!(p.locate(100_000 + 3 * 200), None);
        assert_eq!(p.locate(200_050), None); // episodes 50..200 of tuning seed 0 are unused
        assert_eq!(p.locate(99_999), None);
    }

    #[test]
    fn check_rejects_overlaps_and_names_the_field() {
        let msg = |p: ProtocolParams| p.check().unwrap_err().to_string();
        let mut p = ProtocolParams::default();
        p.test.episodes = 201;
        assert!(
            msg(p).starts_with("test.episodes: 201 exceeds"),
            "{}",
            msg(p)
        );
        let mut p = ProtocolParams::default();
        p.test.seeds = 501; // 100000 + 500·200 = 200000: reaches the tuning block
        assert!(msg(p).contains("overlap"), "{}", msg(p));
        p.test.seeds = 500;
        assert!(p.check().is_ok());
        let mut p = ProtocolParams::default();
        p.tuning.base = u64::from(u32::MAX) - 10;
        assert!(
            msg(p).starts_with("tuning.base:") && msg(p).contains("u32"),
            "{}",
            msg(p)
        );
        let p = ProtocolParams {
            stride: 0,
            ..Default::default()
        };
        assert!(msg(p).starts_with("stride:"));
        let mut p = ProtocolParams::default();
        p.tuning.seeds = 0;
        assert!(msg(p).starts_with("tuning.seeds:"));
    }
}
