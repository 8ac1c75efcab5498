//! Lockstep contracts: records do not depend on the batch size, on which episodes share a batch, or on
//! the thread count, and equal the one-episode-at-a-time path ([`eval::rollouts::rollout::run_episode`]).

use eval::rollouts::lockstep::{Job, Lockstep, run_jobs};
use eval::rollouts::noise::NoiseParams;
use eval::rollouts::policy::VqBetPolicy;
use eval::rollouts::records::EpisodeResult;
use eval::rollouts::rollout::{RolloutParams, Scratch, run_episode};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use eval::rollouts::sweep::build_selector;
use pusht_sim::{EnvParams, PushTEnv};

fn policies() -> (VqBetPolicy, VqBetPolicy) {
    let cfg = vqbet::Params::tiny().check().unwrap();
    let s = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 1)).unwrap();
    let w = VqBetPolicy::new(vqbet::bench::random_policy(&cfg, 2)).unwrap();
    (s, w)
}

/// TV-BID at AH = 1 and AH = 3 with noise, vanilla sampling (no weak policy), and the smoothing
/// baselines (temporal ensembling at AH = 1, EMA at AH = 1 and 3), mixed.
fn configs() -> Vec<(RunConfig, RolloutParams)> {
    let mk = |ah: usize, selector: SelectorSpec| {
        let c = RunConfig {
            ah,
            noise: 1.0,
            selector,
        };
        let r = RolloutParams {
            ah,
            n_samples: 6,
            n_weak: 6,
            temperature: 1.0,
            max_steps: 24,
            noise: NoiseParams::official(1.0),
            ..RolloutParams::default()
        };
        (c, r)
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

fn jobs(cfgs: &[(RunConfig, RolloutParams)]) -> Vec<Job<'_>> {
    let mut v = Vec::new();
    for (k, (c, r)) in cfgs.iter().enumerate() {
        for episode in 0..5 {
            v.push(Job {
                config: c,
                rollout: r,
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
            &bid::Params::default(),
            &s,
            &w,
            &EnvParams::default(),
            Lockstep { batch },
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
    let mut scratch = Scratch::default();
    for (job, want) in all.iter().zip(&batched) {
        let mut sel = build_selector(job.config, &bid::Params::default()).unwrap();
        let weak = job.config.selector.needs_weak().then_some(&mut w);
        let got = run_episode(
            &mut env,
            &mut s,
            weak,
            sel.as_mut(),
            job.rollout,
            job.seed,
            job.episode,
            &mut scratch,
            None,
        )
        .unwrap();
        assert_eq!(&got, want, "episode {} seed {}", job.episode, job.seed);
    }
}

#[test]
fn a_zero_batch_is_an_error_naming_it() {
    let cfgs = configs();
    let all = jobs(&cfgs);
    let (s, w) = policies();
    let e = run_jobs(
        &all,
        &bid::Params::default(),
        &s,
        &w,
        &EnvParams::default(),
        Lockstep { batch: 0 },
        &|_| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("batch"), "{e}");
}
