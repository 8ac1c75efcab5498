//! How many ways through a start state the expert shows: its runs from one start under different
//! planning seeds, compared path to path.
//!
//! For each start, `runs` demonstrations with planning seeds `seed, seed + 1, …` (each its own
//! random stream: candidate jitter, tempered choices, style, execution noise). Two runs **part**
//! when their agent paths, as sets of points (every [`STRIDE`]-th state), lie more than [`PART_PX`]
//! apart somewhere (symmetric Hausdorff distance): a different way around the T, not the same way
//! at another pace. The figure is the share of parting pairs over every start. Identical runs give 0; one that goes left or right around the T
//! at random gives about one half.

use super::episode::Demo;
use super::generate::generate;
use super::params::ValidExpertParams;
use crate::error::Result;
use std::ops::Range;

/// Agent distance (px) at which two runs' paths count as different ways.
pub const PART_PX: f64 = 50.0;
/// Every how many states a path is sampled.
pub const STRIDE: usize = 5;

/// The diversity figure of an expert (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Diversity {
    /// Start states.
    pub starts: usize,
    /// Runs per start.
    pub runs: usize,
    /// Share of run pairs (over every start) whose paths part.
    pub parting_share: f64,
    /// Mean over pairs of the Hausdorff distance between their agent paths, px.
    pub mean_max_gap_px: f64,
}

/// The diversity of `params` on the legacy resets of `seeds`, `runs` (≥ 2) planning seeds each,
/// with `threads` workers (0: one per core); deterministic for any thread count.
///
/// # Errors
/// A simulator error, or `runs < 2`.
pub fn diversity(
    params: &ValidExpertParams,
    seeds: Range<u32>,
    runs: usize,
    threads: usize,
) -> Result<Diversity> {
    if runs < 2 {
        return Err(crate::error::SimError::InvalidParam {
            name: "runs",
            value: runs.to_string(),
            reason: "at least 2 runs per start are compared",
        });
    }
    let mut per_run: Vec<Vec<Demo>> = Vec::with_capacity(runs);
    for r in 0..runs as u64 {
        let mut p = (**params).clone();
        p.seed = params.seed.wrapping_add(r);
        per_run.push(generate(&p.check()?, seeds.clone(), threads, &|_| {})?);
    }
    let (mut pairs, mut parted, mut gap_sum) = (0usize, 0usize, 0.0);
    for s in 0..seeds.len() {
        for a in 0..runs {
            for b in a + 1..runs {
                let gap = max_gap(&per_run[a][s], &per_run[b][s]);
                pairs += 1;
                parted += usize::from(gap > PART_PX);
                gap_sum += gap;
            }
        }
    }
    Ok(Diversity {
        starts: seeds.len(),
        runs,
        parting_share: parted as f64 / pairs.max(1) as f64,
        mean_max_gap_px: gap_sum / pairs.max(1) as f64,
    })
}

/// Symmetric Hausdorff distance between the agent paths of `a` and `b` (every [`STRIDE`]-th state).
fn max_gap(a: &Demo, b: &Demo) -> f64 {
    let path = |d: &Demo| -> Vec<[f64; 2]> {
        d.state
            .iter()
            .step_by(STRIDE)
            .chain(d.state.last())
            .map(|s| [f64::from(s[0]), f64::from(s[1])])
            .collect()
    };
    let (pa, pb) = (path(a), path(b));
    if pa.is_empty() || pb.is_empty() {
        return 0.0;
    }
    let directed = |from: &[[f64; 2]], to: &[[f64; 2]]| {
        from.iter()
            .map(|p| {
                to.iter()
                    .map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
            .sqrt()
    };
    directed(&pa, &pb).max(directed(&pb, &pa))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expert::ExpertParams;

    #[test]
    fn identical_paths_do_not_part_and_the_figure_ignores_threads() {
        let mut p = ExpertParams::default();
        p.env.max_episode_steps = 120;
        let p = p.check().unwrap();
        let d = generate(&p, 0..1, 1, &|_| {}).unwrap();
        assert_eq!(max_gap(&d[0], &d[0]), 0.0);
        let mut moved = d[0].clone();
        for s in &mut moved.state {
            s[0] += 60.0;
        }
        assert!((max_gap(&d[0], &moved) - 60.0).abs() < 1e-3);
        let one = diversity(&p, 0..3, 3, 1).unwrap();
        assert_eq!(one, diversity(&p, 0..3, 3, 2).unwrap());
        assert!((0.0..=1.0).contains(&one.parting_share));
    }

    #[test]
    fn fewer_than_two_runs_is_an_error() {
        let p = ExpertParams::default().check().unwrap();
        assert!(diversity(&p, 0..2, 1, 1).is_err());
    }
}
