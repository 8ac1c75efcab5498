//! Lockstep contracts: records do not depend on the batch size, on which episodes share a batch, or on
//! the thread count, and equal the one-episode-at-a-time path ([`eval::rollouts::rollout::run_episode`]).

use eval::rollouts::lockstep::{Job, Lockstep, run_jobs};
use eval::rollouts::noise::NoiseParams;
use eval::rollouts::policy::{ChunkPolicy, PolicyPair, VqBetPolicy};
use eval::rollouts::records::EpisodeResult;
use eval::rollouts::rollout::{RolloutParams, ValidRun, run_episode};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use pusht_sim::{EnvParams, PushTEnv};

fn policies() -> (VqBetPolicy, VqBetPolicy) {
    let cfg = vqbet::Params::tiny().check().unwrap();
    let s = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 1)).unwrap();
    let w = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 2)).unwrap();
    (s, w)
}

/// TV-BID at AH = 1 and AH = 3 with noise, vanilla sampling (no weak policy), and the smoothing
/// baselines (temporal ensembling at AH = 1, EMA at AH = 1 and 3), mixed.
fn configs() -> Vec<ValidRun> {
    let mk = |ah: usize, selector: SelectorSpec| {
        let c = RunConfig {
            ah,
            noise: 1.0,
            selector,
            temperature: None,
        };
        let r = RolloutParams {
            n_samples: 6,
            n_weak: 6,
            temperature: 1.0,
            max_steps: 24,
            noise: NoiseParams::official(1.0),
            ..RolloutParams::default()
        };
        let ph = policies().0.chunk_len();
        ValidRun::new(c, &r, &bid::Params::default(), ph).unwrap()
    };
    vec![
        mk(1, SelectorSpec::TvBid { s: 1.0, bins: 12 }),
        mk(3, SelectorSpec::TvBid { s: 1.0, bins: 12 }),
        mk(1, SelectorSpec::Random),
        mk(1, SelectorSpec::TemporalEnsemble),
        mk(1, SelectorSpec::Ema),
        mk(3, SelectorSpec::Ema),
    ]
}

fn jobs(runs: &[ValidRun]) -> Vec<Job<'_>> {
    let mut v = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        for episode in 0..5 {
            v.push(Job {
                run,
                seed: k as u64,
                episode,
            });
        }
    }
    v
}

fn lockstep(threads: usize, batch: usize, jobs: &[Job<'_>]) -> Vec<EpisodeResult> {
    let (s, w) = policies();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        run_jobs(
            jobs,
            PolicyPair {
                strong: &s,
                weak: &w,
            },
            &EnvParams::default(),
            Lockstep::new(batch).unwrap(),
            &|_| {},
        )
        .unwrap()
    })
}

#[test]
fn records_do_not_depend_on_batch_threads_or_batch_mates() {
    let cfgs = configs();
    let all = jobs(&cfgs);
    let reference = lockstep(1, 1, &all);
    assert_eq!(reference.len(), all.len());
    // Some episodes must have used TVD (the weak policy) for the test to mean anything.
    assert!(reference.iter().any(|r| r.mean_tvd.is_some()));
    assert!(reference.iter().any(|r| r.mean_tvd.is_none()));
    for (threads, batch) in [(1, 4), (1, 32), (2, 1), (2, 3), (2, 32)] {
        assert_eq!(
            lockstep(threads, batch, &all),
            reference,
            "threads {threads}, batch {batch}"
        );
    }
    // The same episodes in other company: reversed job order, and one configuration alone.
    let mut rev = all.clone();
    rev.reverse();
    let mut got = lockstep(2, 5, &rev);
    got.reverse();
    assert_eq!(got, reference);
    let alone = lockstep(1, 8, &all[5..10]);
    assert_eq!(alone, reference[5..10]);
}

#[test]
fn lockstep_equals_the_one_episode_path() {
    let cfgs = configs();
    let all = jobs(&cfgs);
    let batched = lockstep(2, 16, &all);
    let (mut s, mut w) = policies();
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    for (job, want) in all.iter().zip(&batched) {
        let weak = job.run.config().selector.needs_weak().then_some(&mut w);
        let got =
            run_episode(&mut env, &mut s, weak, job.run, job.seed, job.episode, None).unwrap();
        assert_eq!(&got, want, "episode {} seed {}", job.episode, job.seed);
    }
}

#[test]
fn a_zero_batch_is_an_error_naming_it() {
    let e = Lockstep::new(0).unwrap_err().to_string();
    assert!(e.starts_with("batch:"), "{e}");
    // A run checked for another chunk length is refused before anything runs.
    let (s, w) = policies();
    let ph = s.chunk_len();
    let other = ValidRun::new(
        RunConfig {
            ah: 1,
            noise: 0.0,
            selector: SelectorSpec::Random,
            temperature: None,
        },
        &RolloutParams::default(),
        &bid::Params::default(),
        ph + 1,
    )
    .unwrap();
    let job = [Job {
        run: &other,
        seed: 0,
        episode: 0,
    }];
    let e = run_jobs(
        &job,
        PolicyPair {
            strong: &s,
            weak: &w,
        },
        &EnvParams::default(),
        Lockstep::default(),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("policy:"), "{e}");
}
