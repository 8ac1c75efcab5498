//! Rollout contracts: common random numbers (noise draws keyed by (seed, episode, index),
//! shared by every selector and independent of the sampling streams), the recorded noise size, and the
//! `ema` / `temporal-ensemble` baselines against a direct composition of `bid::Ema` /
//! `bid::TemporalEnsemble` with `eval::rollouts::noise::ActionNoise`.

use bid::{Ema, EmaParams, EnsembleParams, TemporalEnsemble};
use eval::rollouts::noise::{ActionNoise, NoiseParams, ar1_innovation, official_multiplier};
use eval::rollouts::noise_size::NoiseSize;
use eval::rollouts::policy::{ChunkPolicy, OBS_DIM, OBS_WINDOW, PolicySamples, ScriptedPolicy};
use eval::rollouts::records::EpisodeResult;
use eval::rollouts::records::Recording;
use eval::rollouts::rollout::{RolloutParams, ValidRun, run_episode};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use pusht_sim::{EnvParams, PushTEnv};
use rand_chacha::ChaCha8Rng;

fn rollout(ah: usize, noise: NoiseParams, max_steps: u32) -> RolloutParams {
    RolloutParams {
        ah,
        n_samples: 8,
        n_weak: 8,
        max_steps,
        noise,
        ..RolloutParams::default()
    }
}

fn config(ah: usize, noise: f64, selector: SelectorSpec) -> RunConfig {
    RunConfig {
        ah,
        noise,
        selector,
        temperature: None,
    }
}

/// Runs one episode with `strong` (and a wider-jitter weak policy) and records it.
fn record<P: ChunkPolicy>(
    strong: &mut P,
    weak: &mut P,
    spec: SelectorSpec,
    params: &RolloutParams,
    seed: u64,
    episode: usize,
) -> (EpisodeResult, Recording) {
    let c = config(params.ah, params.noise.level, spec);
    let run = ValidRun::new(c, params, &bid::Params::default(), strong.chunk_len()).unwrap();
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    let mut rec = Recording::default();
    let weak = spec.needs_weak().then_some(weak);
    let r = run_episode(&mut env, strong, weak, &run, seed, episode, Some(&mut rec)).unwrap();
    (r, rec)
}

fn scripted() -> (ScriptedPolicy, ScriptedPolicy) {
    let weak = ScriptedPolicy {
        jitter_px: 80.0,
        ..ScriptedPolicy::default()
    };
    (ScriptedPolicy::default(), weak)
}

const TV_BID: SelectorSpec = SelectorSpec::TvBid { s: 1.0, bins: 12 };

#[test]
fn selectors_and_sampling_streams_share_the_official_multipliers_per_draw_index() {
    let (mut s, mut w) = scripted();
    for ah in [1, 3] {
        let params = rollout(ah, NoiseParams::official(1.0), 60);
        let (seed, episode) = (4, 2);
        let (_, van) = record(&mut s, &mut w, SelectorSpec::Random, &params, seed, episode);
        let (_, tv) = record(&mut s, &mut w, TV_BID, &params, seed, episode);
        // Another sampling stream: more samples consume the strong stream differently.
        let more = RolloutParams {
            n_samples: 13,
            ..params.clone()
        };
        let (_, van13) = record(&mut s, &mut w, SelectorSpec::Random, &more, seed, episode);
        assert!(
            van.noise_draws.len() >= 4,
            "ah {ah}: too few draws to mean anything"
        );
        assert!(
            tv.decisions.iter().any(|d| d.chosen != 0),
            "ah {ah}: TV-BID never left the first sample, the pairing is trivial"
        );
        for rec in [&van, &tv, &van13] {
            for (j, m) in rec.noise_draws.iter().enumerate() {
                assert_eq!(*m, official_multiplier(seed, episode as u64, j as u64));
            }
        }
        // Every draw is keyed: another episode or seed draws other multipliers.
        assert_ne!(
            official_multiplier(seed, episode as u64, 0),
            official_multiplier(seed, episode as u64 + 1, 0)
        );
        assert_ne!(
            official_multiplier(seed, episode as u64, 0),
            official_multiplier(seed + 1, episode as u64, 0)
        );
    }
}

#[test]
fn ar1_offsets_are_identical_across_selectors_step_by_step() {
    let (mut s, mut w) = scripted();
    let params = rollout(1, NoiseParams::ar1(1.0), 40);
    let (seed, episode) = (1, 3);
    let (rv, van) = record(&mut s, &mut w, SelectorSpec::Random, &params, seed, episode);
    let (rt, tv) = record(&mut s, &mut w, TV_BID, &params, seed, episode);
    let n = rv.steps.min(rt.steps);
    assert!(n >= 10);
    assert_eq!(van.noise_offsets[..n], tv.noise_offsets[..n]);
    // And they are the AR(1) recursion over the keyed innovations (ρ = 0.9, 10 px at η = 1).
    let mut state = [0.0f64; 2];
    for (t, o) in van.noise_offsets.iter().enumerate() {
        let xi = ar1_innovation(seed, episode as u64, t as u64);
        for d in 0..2 {
            state[d] = 0.9 * state[d] + (1.0f64 - 0.81).sqrt() * xi[d];
            assert!((o[d] - 10.0 * state[d]).abs() < 1e-9, "step {t}");
        }
    }
}

#[test]
fn noise_size_is_recorded_from_the_executed_offsets() {
    let (mut s, mut w) = scripted();
    for spec in [
        SelectorSpec::Random,
        TV_BID,
        SelectorSpec::Ema,
        SelectorSpec::TemporalEnsemble,
    ] {
        for level in [0.0, 1.0] {
            let params = rollout(1, NoiseParams::official(level), 30);
            let (r, rec) = record(&mut s, &mut w, spec, &params, 0, 1);
            let size = r.noise_size.expect("always recorded");
            assert_eq!(size.steps, r.steps, "{spec:?}");
            assert_eq!(
                Some(size),
                NoiseSize::from_offsets(rec.noise_offsets.iter().copied())
            );
            if level == 0.0 {
                assert_eq!((size.mean_px, size.p90_px), (0.0, 0.0), "{spec:?}");
            } else {
                assert!(
                    size.mean_px > 0.5 && size.p90_px > 0.0,
                    "{spec:?}: {size:?}"
                );
            }
        }
    }
}

#[test]
fn stores_written_before_noise_size_still_load() {
    // An `EpisodeResult` as the stores wrote it before the field existed.
    let old = r#"{"episode":3,"env_seed":100003,"success":true,"steps":120,"max_coverage":0.96,
        "final_coverage":0.96,"decisions":120,"mean_tvd":0.2,"mean_sigma":0.19,"mean_latent_diff":null}"#;
    let r: EpisodeResult = serde_json::from_str(old).unwrap();
    assert_eq!((r.episode, r.noise_size), (3, None));
    let new = EpisodeResult {
        noise_size: NoiseSize::from_offsets([[3.0, 4.0]]),
        ..r
    };
    let back: EpisodeResult = serde_json::from_str(&serde_json::to_string(&new).unwrap()).unwrap();
    assert_eq!(back, new);
}

#[test]
fn temporal_ensemble_refuses_open_loop_at_check_time() {
    let run = |ah, selector| {
        ValidRun::new(
            config(ah, 0.0, selector),
            &RolloutParams::default(),
            &bid::Params::default(),
            5,
        )
    };
    let e = run(3, SelectorSpec::TemporalEnsemble)
        .expect_err("AH = 3 must be refused")
        .to_string();
    assert!(
        e.contains("temporal-ensemble") && e.contains("ah = 1"),
        "{e}"
    );
    for ah in [1, 3] {
        assert!(run(ah, SelectorSpec::Ema).is_ok());
    }
}

/// A deterministic policy whose k-th call returns chunks that depend only on k (sample 0 and others
/// differ), so a test can replay the decisions. Only for the one-episode path (it counts calls).
#[derive(Clone, Debug)]
struct Replay {
    calls: usize,
}

impl Replay {
    fn chunk(call: usize, sample: usize) -> Vec<[f32; 2]> {
        let c = call as f32;
        (0..5)
            .map(|k| {
                let k = k as f32;
                [
                    120.0 + 6.0 * c + 4.0 * k + 30.0 * sample as f32,
                    200.0 + 3.0 * (c % 4.0) - (2.0 + c % 3.0) * k,
                ]
            })
            .collect()
    }
}

impl ChunkPolicy for Replay {
    fn chunk_len(&self) -> usize {
        5
    }
    fn latent_dim(&self) -> usize {
        0
    }
    fn sample(
        &mut self,
        _window: &[[f32; OBS_DIM]; OBS_WINDOW],
        n: usize,
        _temperature: f32,
        _rng: &mut ChaCha8Rng,
        out: &mut PolicySamples,
    ) -> eval::Result<()> {
        out.n = n;
        out.chunk_len = 5;
        out.latent_dim = 0;
        out.chunks.clear();
        out.latents.clear();
        for i in 0..n {
            out.chunks.extend(Self::chunk(self.calls, i));
        }
        self.calls += 1;
        Ok(())
    }
}

/// The executed actions of `spec` under `params` (seed 2, episode 5) with the replay policy.
fn replayed(spec: SelectorSpec, params: &RolloutParams) -> Recording {
    let (mut s, mut w) = (Replay { calls: 0 }, Replay { calls: 0 });
    record(&mut s, &mut w, spec, params, 2, 5).1
}

fn assert_close(got: &[[f64; 2]], want: &[[f32; 2]]) {
    assert_eq!(got.len(), want.len());
    for (t, (g, w)) in got.iter().zip(want).enumerate() {
        for d in 0..2 {
            assert_eq!(g[d], f64::from(w[d]), "step {t} axis {d}");
        }
    }
}

#[test]
fn ema_blends_the_first_sample_with_the_noised_prior_then_noises() {
    for (ah, level) in [(1, 0.0), (1, 1.5), (3, 1.0)] {
        let params = rollout(ah, NoiseParams::official(level), 24);
        let rec = replayed(SelectorSpec::Ema, &params);
        // The protocol, composed from the public parts: blend with the noised prior, noise, execute.
        let mut ema = Ema::new(&EmaParams::default().check().unwrap(), 5).unwrap();
        let mut noise = ActionNoise::new(params.noise, 5, 2, 5);
        let (mut plan, mut prior) = (vec![[0.0f32; 2]; 5], None::<Vec<[f32; 2]>>);
        let mut want = Vec::new();
        for call in 0..rec.actions.len().div_ceil(ah) {
            let pred = ema
                .blend(&Replay::chunk(call, 0), prior.as_deref(), ah)
                .unwrap()
                .to_vec();
            noise.perturb(&pred, ah, &mut plan);
            want.extend_from_slice(&plan[..ah]);
            prior = Some(plan[ah..].to_vec());
        }
        want.truncate(rec.actions.len());
        assert!(rec.actions.len() >= 10);
        assert_close(&rec.actions, &want);
        if level > 0.0 {
            // The smoothing is not a no-op: vanilla executes other actions.
            let van = replayed(SelectorSpec::Random, &params);
            assert_ne!(van.actions[..6], rec.actions[..6], "ah {ah}");
        }
    }
}

#[test]
fn temporal_ensemble_executes_the_weighted_mean_of_the_noised_plans() {
    for level in [0.0, 1.0] {
        let params = rollout(1, NoiseParams::official(level), 24);
        let rec = replayed(SelectorSpec::TemporalEnsemble, &params);
        let p = EnsembleParams::default().check().unwrap();
        let (mut ens, mut off) = (
            TemporalEnsemble::new(&p, 5).unwrap(),
            TemporalEnsemble::new(&p, 5).unwrap(),
        );
        let mut noise = ActionNoise::new(params.noise, 5, 2, 5);
        let mut plan = vec![[0.0f32; 2]; 5];
        let (mut want, mut want_off) = (Vec::new(), Vec::new());
        for call in 0..rec.actions.len() {
            noise.perturb(&Replay::chunk(call, 0), 1, &mut plan);
            want.push(ens.push(&plan).unwrap());
            let o: Vec<[f32; 2]> = noise
                .applied()
                .iter()
                .map(|o| [o[0] as f32, o[1] as f32])
                .collect();
            let o = off.push(&o).unwrap();
            want_off.push([f64::from(o[0]), f64::from(o[1])]);
        }
        assert!(rec.actions.len() >= 10);
        assert_close(&rec.actions, &want);
        assert_eq!(rec.noise_offsets, want_off);
        // Averaging differs from executing the newest plan once two plans overlap.
        let van = replayed(SelectorSpec::Random, &params);
        assert_eq!(van.actions[0], rec.actions[0]);
        assert_ne!(van.actions[1..6], rec.actions[1..6]);
    }
}
