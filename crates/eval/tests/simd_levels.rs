//! The SIMD contract at the rollout level: lockstep episodes of a random `cpu` VQ-BeT (batched GPT
//! forwards, TV-BID and official BID, AH = 1 and 3, noise) give identical records under every SIMD level
//! this CPU offers. One test in its own binary: the level is pinned process-wide
//! (`vqbet::simd::set_level`; `TVBID_SIMD` pins it for a whole run).

use eval::rollouts::lockstep::{Job, Lockstep, run_jobs};
use eval::rollouts::noise::NoiseParams;
use eval::rollouts::policy::{ChunkPolicy, PolicyPair, VqBetPolicy};
use eval::rollouts::records::EpisodeResult;
use eval::rollouts::rollout::{RolloutParams, ValidRun};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use pusht_sim::EnvParams;
use vqbet::simd::{available, set_level};

fn records(strong: &VqBetPolicy, weak: &VqBetPolicy, runs: &[ValidRun]) -> Vec<EpisodeResult> {
    let jobs: Vec<Job<'_>> = runs
        .iter()
        .flat_map(|run| {
            (0..3).map(move |episode| Job {
                run,
                seed: 1,
                episode,
            })
        })
        .collect();
    run_jobs(
        &jobs,
        PolicyPair { strong, weak },
        &EnvParams::default(),
        Lockstep::new(4).unwrap(),
        &|_| {},
    )
    .unwrap()
}

#[test]
fn lockstep_records_are_identical_under_every_simd_level() {
    let cfg = vqbet::Params::cpu().check().unwrap();
    let strong = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 1)).unwrap();
    let weak = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 2)).unwrap();
    let rollout = RolloutParams {
        n_samples: 8,
        n_weak: 8,
        max_steps: 12,
        noise: NoiseParams::official(1.0),
        ..RolloutParams::default()
    };
    let runs: Vec<ValidRun> = [
        (1, SelectorSpec::TvBid { s: 1.0, bins: 12 }),
        (3, SelectorSpec::TvBid { s: 1.0, bins: 12 }),
        (1, SelectorSpec::BidReference),
    ]
    .into_iter()
    .map(|(ah, selector)| {
        let c = RunConfig {
            ah,
            noise: 1.0,
            selector,
            temperature: None,
        };
        ValidRun::new(c, &rollout, &bid::Params::default(), strong.chunk_len()).unwrap()
    })
    .collect();
    let mut reference: Option<Vec<EpisodeResult>> = None;
    for level in available() {
        set_level(Some(level)).unwrap();
        let got = records(&strong, &weak, &runs);
        assert!(got.iter().any(|r| r.mean_tvd.is_some()), "TV-BID ran");
        match &reference {
            None => reference = Some(got),
            Some(r) => assert_eq!(*r, got, "{} differs from scalar", level.name()),
        }
    }
    set_level(None).unwrap();
}
