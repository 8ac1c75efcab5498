//! LeRobot's image VQ-BeT in rollouts: the pixel path (frames rendered from the simulator states)
//! gives the same records whatever the lockstep batch, batch mates and thread count, and a keypoint
//! window is refused.

use std::sync::Arc;

use eval::rollouts::lerobot::LerobotPolicy;
use eval::rollouts::lockstep::{Job, Lockstep, run_jobs};
use eval::rollouts::noise::NoiseParams;
use eval::rollouts::policy::{ChunkPolicy, PolicyPair, PolicySamples};
use eval::rollouts::records::EpisodeResult;
use eval::rollouts::rollout::{RolloutParams, ValidRun};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use lerobot_vqbet::config::{Config, Layout};
use lerobot_vqbet::random::{random_tensors, to_bytes};
use lerobot_vqbet::weights::Tensors;
use pusht_sim::EnvParams;
use rand::SeedableRng;

fn policy(seed: u64) -> LerobotPolicy {
    let mut cfg = Config::pusht(Layout::Y2024);
    (
        cfg.gpt_n_layer,
        cfg.gpt_n_head,
        cfg.gpt_hidden_dim,
        cfg.gpt_input_dim,
        cfg.gpt_output_dim,
    ) = (1, 2, 32, 32, 32);
    cfg.gpt_block_size = 32;
    let t = Tensors::from_bytes(&to_bytes(&random_tensors(&cfg, seed)), "random".as_ref()).unwrap();
    let model = lerobot_vqbet::Model::from_tensors(cfg, t, None).unwrap();
    LerobotPolicy::new(Arc::new(model)).unwrap()
}

fn runs() -> Vec<ValidRun> {
    [
        (3, SelectorSpec::TvBid { s: 1.0, bins: 12 }),
        (1, SelectorSpec::Random),
    ]
    .into_iter()
    .map(|(ah, selector)| {
        let c = RunConfig {
            ah,
            noise: 0.5,
            selector,
            temperature: None,
        };
        let r = RolloutParams {
            n_samples: 4,
            n_weak: 4,
            temperature: 0.5,
            max_steps: 6,
            noise: NoiseParams::official(0.5),
            ..RolloutParams::default()
        };
        ValidRun::new(c, &r, &bid::Params::default(), 5).unwrap()
    })
    .collect()
}

fn lockstep(threads: usize, batch: usize, jobs: &[Job<'_>]) -> Vec<EpisodeResult> {
    let (s, w) = (policy(1), policy(2));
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
fn pixel_rollouts_do_not_depend_on_batch_or_threads() {
    let runs = runs();
    let jobs: Vec<Job> = runs
        .iter()
        .flat_map(|run| {
            (0..2).map(move |episode| Job {
                run,
                seed: 3,
                episode,
            })
        })
        .collect();
    let reference = lockstep(1, 1, &jobs);
    assert!(
        reference.iter().any(|r| r.mean_tvd.is_some()),
        "TV-BID used the weak policy"
    );
    assert!(reference.iter().all(|r| r.decisions > 0));
    assert_eq!(lockstep(2, 3, &jobs), reference);
    let mut rev = jobs.clone();
    rev.reverse();
    let mut got = lockstep(1, 4, &rev);
    got.reverse();
    assert_eq!(got, reference);
}

#[test]
fn a_pixel_policy_refuses_keypoint_windows() {
    let mut p = policy(1);
    assert!(p.pixels());
    let mut out = PolicySamples::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let e = p
        .sample(&[[0.0; 20]; 5], 4, 1.0, &mut rng, &mut out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("policy"), "{e}");
}

#[test]
fn the_pixel_server_renders_whatever_states_it_accepts() {
    use eval::rollouts::serve::{ServeLimits, ServeParams, Server};
    let params = ServeParams {
        config: RunConfig {
            ah: 1,
            noise: 0.0,
            selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
            temperature: None,
        },
        selector: bid::Params::default(),
        n_samples: 4,
        temperature: 1.0,
        seed: 5,
        limits: ServeLimits::default(),
    };
    let mut server = Server::new(params, policy(1), policy(2)).unwrap();
    // The arena, its corners, and the accepted extremes (±1e4 px, an angle of 1e4 rad): the frames
    // are rendered and the policy answers, or the request is refused; never a panic.
    for v in [
        [256.0, 256.0, 300.0, 300.0, 0.5],
        [0.0, 512.0, 512.0, 0.0, -3.0],
        [1e4, -1e4, -1e4, 1e4, 1e4],
        [-1e4, -1e4, 1e4, 1e4, -1e4],
    ] {
        let line = serde_json::json!({"session": "s", "states": vec![v.to_vec(); 5]}).to_string();
        let answer = serde_json::to_value(server.handle_line(&line)).unwrap();
        assert!(answer.get("chunk").is_some(), "{answer}");
    }
    let beyond = serde_json::json!({"states": vec![vec![1e5, 0.0, 0.0, 0.0, 0.0]; 5]}).to_string();
    let answer = serde_json::to_value(server.handle_line(&beyond)).unwrap();
    assert!(answer.get("error").is_some(), "{answer}");
}
