//! One evaluation episode: decisions every AH steps, a selector choosing among N samples, action noise.
//!
//! Protocol (paper §4, official bid_lerobot evaluation, docs/reference/bid-official.md §2, §8–9):
//! * the environment starts from the diffusion_policy legacy reset with seed `env_seed_start + episode`
//!   (100000 + i, the official evaluation seeds);
//! * the observation window holds the last 5 keypoint observations, left-padded with the first;
//! * at a decision step (every AH steps) the strong policy draws N chunks and, if the selector needs
//!   them, the weak policy N more, at the same temperature; the selector picks a chunk given the prior
//!   (the previous noised plan shifted by AH); [`ActionNoise`] noises the chunk into the plan, whose first
//!   AH actions are executed and whose rest is the next prior;
//! * success = coverage > 0.95 at any step (the episode ends there); the limit is 300 steps.
//!
//! Randomness: strong sampling, weak sampling and noise each have their own stream derived from
//! (evaluation seed, episode) ([`crate::rng`]), so an episode's result does not depend on the thread that
//! runs it.
//!
//! Per-decision trace ([`DecisionTrace`]): TVD̄ and σ as the selector reports them, the chosen index, and
//! the **latent difference** of paper §5.3, computed here as the ℓ2 distance between the mean latent of
//! the N strong samples at this decision and at the previous one (VQ-BeT has one latent per chunk, the sum
//! of its residual code vectors, so "overlapping segments" reduce to consecutive decisions).

use bid::{Input, Losses, Selector};
use pusht_sim::PushTEnv;
use serde::{Deserialize, Serialize};
use tvd::Chunks;

use crate::error::{EvalError, Result};
use crate::noise::{ActionNoise, NoiseParams};
use crate::policy::{ChunkPolicy, OBS_DIM, OBS_WINDOW, PolicySamples};
use crate::results::EpisodeResult;
use crate::rng::{Purpose, stream};

/// How episodes are run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RolloutParams {
    /// Action horizon AH (1 = closed loop, 3 = open loop); 1 ≤ AH ≤ PH.
    pub ah: usize,
    /// Strong samples (candidates) per decision, N.
    pub n_samples: usize,
    /// Weak samples per decision.
    pub n_weak: usize,
    /// Sampling temperature of both policies (official BID runs: 0.5).
    pub temperature: f32,
    /// Episode step limit.
    pub max_steps: u32,
    /// Action noise.
    pub noise: NoiseParams,
    /// Reset seed of episode 0.
    pub env_seed_start: u64,
}

impl Default for RolloutParams {
    fn default() -> Self {
        Self {
            ah: 1,
            n_samples: 20,
            n_weak: 20,
            temperature: 0.5,
            max_steps: 300,
            noise: NoiseParams::official(0.0),
            env_seed_start: 100_000,
        }
    }
}

impl RolloutParams {
    /// Checks the fields against a policy's chunk length; errors name the field.
    pub fn check(&self, chunk_len: usize) -> Result<()> {
        let bad = |m: String| Err(EvalError::Config(m));
        if self.ah == 0 || self.ah > chunk_len {
            return bad(format!(
                "ah = {} must be in 1..={chunk_len} (the chunk length)",
                self.ah
            ));
        }
        if self.n_samples == 0 {
            return bad("n_samples must be >= 1".into());
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return bad(format!(
                "temperature = {} must be finite and > 0",
                self.temperature
            ));
        }
        if self.max_steps == 0 {
            return bad("max_steps must be >= 1".into());
        }
        if self.env_seed_start + 1 > u64::from(u32::MAX) {
            return bad(format!(
                "env_seed_start = {} does not fit a u32 reset seed",
                self.env_seed_start
            ));
        }
        self.noise.check().map_err(EvalError::Config)
    }
}

/// What happened at one decision.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionTrace {
    /// Environment step of the decision.
    pub step: u32,
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// The σ used.
    pub sigma: f64,
    /// TVD̄, when the selector estimated one.
    pub tvd: Option<f64>,
    /// ℓ2 distance between this and the previous decision's mean strong latent.
    pub latent_diff: Option<f64>,
}

/// Optional recordings of an episode (for traces, GIFs and the policy server).
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// One entry per decision.
    pub decisions: Vec<DecisionTrace>,
    /// Environment states `[agent_x, agent_y, block_x, block_y, angle]`, the reset state first.
    pub states: Vec<[f64; 5]>,
    /// Executed (noised) actions, one per step.
    pub actions: Vec<[f64; 2]>,
}

/// Reusable buffers of a worker: one per thread.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    strong: PolicySamples,
    weak: PolicySamples,
    losses: Losses,
    plan: Vec<[f32; 2]>,
    prior: Vec<[f32; 2]>,
    mean_latent: Vec<f32>,
    prev_latent: Vec<f32>,
}

/// Runs episode `episode` under evaluation seed `seed`. `weak` may be `None` for selectors that do not
/// use it (vanilla, coherence). Returns the episode's result; fills `recording` if given.
pub fn run_episode<P: ChunkPolicy>(
    env: &mut PushTEnv,
    strong: &mut P,
    mut weak: Option<&mut P>,
    selector: &mut dyn Selector,
    params: &RolloutParams,
    seed: u64,
    episode: usize,
    scratch: &mut Scratch,
    mut recording: Option<&mut Recording>,
) -> Result<EpisodeResult> {
    let ph = strong.chunk_len();
    params.check(ph)?;
    let env_seed = params.env_seed_start + episode as u64;
    let mut rng_strong = stream(seed, episode as u64, Purpose::StrongSamples);
    let mut rng_weak = stream(seed, episode as u64, Purpose::WeakSamples);
    let mut rng_noise = stream(seed, episode as u64, Purpose::Noise);
    let mut noise = ActionNoise::new(params.noise, ph);
    selector.reset();

    let obs = env.reset(env_seed as u32);
    let first = obs.keypoint_obs();
    let mut window: [[f32; OBS_DIM]; OBS_WINDOW] = [first; OBS_WINDOW];
    if let Some(r) = recording.as_deref_mut() {
        *r = Recording::default();
        r.states.push(env.state());
    }

    let s = scratch;
    s.plan.resize(ph, [0.0; 2]);
    s.prior.clear();
    s.prev_latent.clear();
    let mut have_prior = false;
    let (mut max_cov, mut final_cov) = (env.coverage(), env.coverage());
    let mut success = false;
    let mut steps = 0usize;
    let mut decisions = 0usize;
    let (mut tvd_sum, mut sigma_sum, mut tvd_n) = (0.0, 0.0, 0usize);
    let (mut lat_sum, mut lat_n) = (0.0, 0usize);

    while steps < params.max_steps as usize {
        if steps.is_multiple_of(params.ah) {
            strong.sample(
                &window,
                params.n_samples,
                params.temperature,
                &mut rng_strong,
                &mut s.strong,
            )?;
            let use_weak = weak.is_some() && params.n_weak > 0;
            if let Some(w) = weak.as_deref_mut().filter(|_| use_weak) {
                w.sample(
                    &window,
                    params.n_weak,
                    params.temperature,
                    &mut rng_weak,
                    &mut s.weak,
                )?;
            } else {
                s.weak.n = 0;
                s.weak.chunks.clear();
            }
            let cands = Chunks::new(&s.strong.chunks, s.strong.n, ph)?;
            let weak_chunks = Chunks::new(&s.weak.chunks, s.weak.n, ph)?;
            let prior = (have_prior && !s.prior.is_empty()).then_some(&s.prior[..]);
            let d = selector.decide(&Input::new(cands, weak_chunks, prior), &mut s.losses)?;
            let chosen = s.strong.chunk(d.chosen);
            noise.perturb(chosen, params.ah, &mut rng_noise, &mut s.plan);
            s.prior.clear();
            s.prior.extend_from_slice(&s.plan[params.ah..]);
            have_prior = true;

            s.strong.mean_latent(&mut s.mean_latent);
            let latent_diff = (!s.prev_latent.is_empty()).then(|| {
                s.mean_latent
                    .iter()
                    .zip(&s.prev_latent)
                    .map(|(a, b)| f64::from(a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
            });
            std::mem::swap(&mut s.prev_latent, &mut s.mean_latent);
            if let Some(t) = d.tvd {
                tvd_sum += t;
                sigma_sum += d.sigma;
                tvd_n += 1;
            }
            if let Some(l) = latent_diff {
                lat_sum += l;
                lat_n += 1;
            }
            decisions += 1;
            if let Some(r) = recording.as_deref_mut() {
                r.decisions.push(DecisionTrace {
                    step: steps as u32,
                    chosen: d.chosen,
                    sigma: d.sigma,
                    tvd: d.tvd,
                    latent_diff,
                });
            }
        }
        let a = s.plan[steps % params.ah];
        let action = [f64::from(a[0]), f64::from(a[1])];
        let r = env.step(action)?;
        steps += 1;
        window.copy_within(1.., 0);
        window[OBS_WINDOW - 1] = r.obs.keypoint_obs();
        max_cov = max_cov.max(r.coverage);
        final_cov = r.coverage;
        if let Some(rec) = recording.as_deref_mut() {
            rec.actions.push(action);
            rec.states.push(env.state());
        }
        if r.success {
            success = true;
            break;
        }
    }
    Ok(EpisodeResult {
        episode,
        env_seed,
        success,
        steps,
        max_coverage: max_cov,
        final_coverage: final_cov,
        decisions,
        mean_tvd: (tvd_n > 0).then(|| tvd_sum / tvd_n as f64),
        mean_sigma: (tvd_n > 0).then(|| sigma_sum / tvd_n as f64),
        mean_latent_diff: (lat_n > 0).then(|| lat_sum / lat_n as f64),
    })
}
