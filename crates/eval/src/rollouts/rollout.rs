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
//! **Smoothing baselines** (selectors that declare a [`bid::Smoothing`]): the chunk is the
//! strong policy's first sample, as for vanilla, then
//! * `ema` — bid_lerobot's `ema_sampler` (docs/reference/bid-official.md; [`bid::Ema`], β = 0.25): the
//!   chunk is blended with the prior (the previous decision's *noised* plan shifted by AH) per
//!   [`bid::Ema::blend`], then noised by [`ActionNoise`]; the plan's tail is the next prior, so the
//!   smoothing is recursive;
//! * `temporal-ensemble` — ACT's temporal ensembling (Zhao et al. 2023; [`bid::TemporalEnsemble`],
//!   m = 0.01, AH = 1 only: the selector refuses AH > 1 when it is built, i.e. when a run is checked):
//!   each decision's noised plan is pushed into the ensemble and the executed action is the ensemble's
//!   weighted mean of the last PH plans' predictions for this step.
//!
//! Both states live in the episode ([`EpisodeRun`]), so they start empty every episode, and both the
//! lockstep runner and [`run_episode`] go through [`EpisodeRun::decide`]: identical records.
//!
//! Randomness: strong and weak sampling each have their own stream derived from (evaluation seed,
//! episode) ([`crate::rollouts::rng`]); the noise draws are keyed by (seed, episode, draw or step index)
//! ([`crate::rollouts::noise`]), so an episode's result does not depend on the thread that runs it, and within a
//! seed every selector sees the same start states (`env_seed_start + episode`) and the same noise
//! multipliers per draw index (common random numbers; what is and is not shared: [`crate::rollouts::noise`]).
//!
//! Noise size: every executed step records the offset the noise added to the executed action (pixels;
//! zero at η = 0; for `temporal-ensemble` the ensemble's weighted mean of the plans' offsets), summarised
//! per episode as [`crate::rollouts::noise_size::NoiseSize`] in [`EpisodeResult::noise_size`].
//!
//! Per-decision trace ([`DecisionTrace`]): TVD̄ and σ as the selector reports them, the chosen index, and
//! the **latent difference** of paper §5.3, computed here as the ℓ2 distance between the mean latent of
//! the N strong samples at this decision and at the previous one (VQ-BeT has one latent per chunk, the sum
//! of its residual code vectors, so "overlapping segments" reduce to consecutive decisions).

use bid::{Input, Losses, Selector};
use pusht_sim::PushTEnv;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use tvd::Chunks;

use crate::error::{EvalError, Result};
use crate::rollouts::diversity::DiversityTracker;
use crate::rollouts::multimodality::is_multimodal;
use crate::rollouts::noise::{ActionNoise, NoiseParams};
use crate::rollouts::noise_size::NoiseSize;
use crate::rollouts::policy::{ChunkPolicy, OBS_DIM, OBS_WINDOW, PolicySamples};
use crate::rollouts::records::{DecisionTrace, EpisodeResult, Recording};
use crate::rollouts::rng::{EvalPurpose, stream};
use crate::rollouts::smoother::Smoother;
use crate::rollouts::spec::{RunConfig, ValidSelector};

/// How episodes are run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
    /// Test every decision's strong samples for two modes
    /// ([`crate::rollouts::multimodality`]) and record the share per episode (default off: the
    /// records and the configuration's TOML stay as without it).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub multimodality: bool,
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
            multimodality: false,
        }
    }
}

impl RolloutParams {
    /// Checks the fields against a policy's chunk length; errors name the field.
    pub fn check(&self, chunk_len: usize) -> Result<ValidRollout> {
        let bad = |field: &str, m: String| Err(EvalError::invalid(field, m));
        if self.ah == 0 || self.ah > chunk_len {
            return bad(
                "ah",
                format!("{} must be in 1..={chunk_len} (the chunk length)", self.ah),
            );
        }
        if self.n_samples == 0 {
            return bad("n_samples", "must be >= 1".into());
        }
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return bad(
                "temperature",
                format!("{} must be finite and > 0", self.temperature),
            );
        }
        if self.max_steps == 0 {
            return bad("max_steps", "must be >= 1".into());
        }
        if self.env_seed_start + 1 > u64::from(u32::MAX) {
            return bad(
                "env_seed_start",
                format!("{} does not fit a u32 reset seed", self.env_seed_start),
            );
        }
        self.noise.check().map_err(|e| e.within("noise"))?;
        Ok(ValidRollout {
            params: self.clone(),
            chunk_len,
        })
    }
}

/// Rollout settings checked for chunks of a given length (by [`RolloutParams::check`]): what episodes
/// take, so the episode loop never checks them again.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidRollout {
    params: RolloutParams,
    chunk_len: usize,
}

impl ValidRollout {
    /// The chunk length (PH) the settings were checked for.
    pub fn chunk_len(&self) -> usize {
        self.chunk_len
    }
}

impl std::ops::Deref for ValidRollout {
    type Target = RolloutParams;
    fn deref(&self) -> &RolloutParams {
        &self.params
    }
}

/// A run checked against a policy's chunk length: its configuration, its rollout settings (AH and η
/// taken from the configuration) and its selector. What [`crate::rollouts::lockstep`] and
/// [`crate::rollouts::sweep`] take.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidRun {
    config: RunConfig,
    rollout: ValidRollout,
    selector: ValidSelector,
}

impl ValidRun {
    /// Checks `config` with the rollout settings `rollout` (whose `ah`, noise level and any own
    /// temperature it sets) and the selector base parameters `selector`, for `chunk_len`-action chunks.
    pub fn new(
        config: RunConfig,
        rollout: &RolloutParams,
        selector: &bid::Params,
        chunk_len: usize,
    ) -> Result<Self> {
        let mut r = rollout.clone();
        r.ah = config.ah;
        r.noise.level = config.noise;
        if let Some(t) = config.temperature {
            r.temperature = t;
        }
        Ok(Self {
            config,
            rollout: r.check(chunk_len)?,
            selector: ValidSelector::new(&config.selector, selector, config.ah)?,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// The checked rollout settings.
    pub fn rollout(&self) -> &ValidRollout {
        &self.rollout
    }

    /// The checked selector.
    pub fn selector(&self) -> &ValidSelector {
        &self.selector
    }
}

/// One episode as a state machine, so that a lockstep runner ([`crate::rollouts::lockstep`]) can interleave many:
/// [`EpisodeRun::start`], then until [`EpisodeRun::is_done`]: when [`EpisodeRun::needs_decision`], the
/// caller draws the strong (and weak) samples for [`EpisodeRun::window`] from
/// [`EpisodeRun::rngs`] and calls [`EpisodeRun::decide`]; then [`EpisodeRun::step`]. [`run_episode`] is
/// this loop for one episode, so both paths share every line of the protocol.
#[derive(Clone, Debug)]
pub struct EpisodeRun {
    ah: usize,
    max_steps: usize,
    episode: usize,
    env_seed: u64,
    rng_strong: ChaCha8Rng,
    rng_weak: ChaCha8Rng,
    noise: ActionNoise,
    smoother: Smoother,
    /// Noise offset on each action of the current plan as executed.
    exec_offsets: Vec<[f64; 2]>,
    /// Noise offset of every executed step so far.
    step_offsets: Vec<[f64; 2]>,
    window: [[f32; OBS_DIM]; OBS_WINDOW],
    losses: Losses,
    plan: Vec<[f32; 2]>,
    prior: Vec<[f32; 2]>,
    have_prior: bool,
    mean_latent: Vec<f32>,
    prev_latent: Vec<f32>,
    max_cov: f64,
    final_cov: f64,
    success: bool,
    steps: usize,
    decisions: usize,
    tvd_sum: f64,
    sigma_sum: f64,
    tvd_n: usize,
    lat_sum: f64,
    lat_n: usize,
    /// Whether decisions are tested for two modes, the test's scratch, decisions tested and found
    /// multimodal.
    multimodality: bool,
    mm_points: Vec<[f32; 2]>,
    mm_tested: usize,
    mm_hits: usize,
    diversity: DiversityTracker,
}

impl EpisodeRun {
    /// Resets `env` and `selector` for episode `episode` under evaluation seed `seed`.
    pub fn start(
        env: &mut PushTEnv,
        selector: &mut dyn Selector,
        params: &ValidRollout,
        seed: u64,
        episode: usize,
        recording: Option<&mut Recording>,
    ) -> Result<EpisodeRun> {
        let ph = params.chunk_len();
        let env_seed = params.env_seed_start + episode as u64;
        let smoother = Smoother::new(selector.smoothing(), ph, params.ah)?;
        selector.reset();
        let obs = env.reset(env_seed as u32);
        let first = obs.keypoint_obs();
        if let Some(r) = recording {
            *r = Recording::default();
            r.states.push(env.state());
        }
        Ok(EpisodeRun {
            ah: params.ah,
            max_steps: params.max_steps as usize,
            episode,
            env_seed,
            rng_strong: stream(seed, episode as u64, EvalPurpose::StrongSamples),
            rng_weak: stream(seed, episode as u64, EvalPurpose::WeakSamples),
            noise: ActionNoise::new(params.noise, ph, seed, episode as u64),
            smoother,
            exec_offsets: vec![[0.0; 2]; ph],
            step_offsets: Vec::with_capacity(params.max_steps.min(1000) as usize),
            window: [first; OBS_WINDOW],
            losses: Losses::default(),
            plan: vec![[0.0; 2]; ph],
            prior: Vec::with_capacity(ph),
            have_prior: false,
            mean_latent: Vec::new(),
            prev_latent: Vec::new(),
            max_cov: env.coverage(),
            final_cov: env.coverage(),
            success: false,
            steps: 0,
            decisions: 0,
            tvd_sum: 0.0,
            sigma_sum: 0.0,
            tvd_n: 0,
            lat_sum: 0.0,
            lat_n: 0,
            multimodality: params.multimodality,
            mm_points: Vec::with_capacity(params.n_samples * usize::from(params.multimodality)),
            mm_tested: 0,
            mm_hits: 0,
            diversity: DiversityTracker::new(),
        })
    }

    /// Whether the episode has ended (success or step limit).
    pub fn is_done(&self) -> bool {
        self.success || self.steps >= self.max_steps
    }

    /// Whether the next step starts with a decision (every AH steps).
    pub fn needs_decision(&self) -> bool {
        !self.is_done() && self.steps.is_multiple_of(self.ah)
    }

    /// The observation window (oldest first).
    pub fn window(&self) -> &[[f32; OBS_DIM]; OBS_WINDOW] {
        &self.window
    }

    /// The episode's strong-sample and weak-sample generators.
    pub fn rngs(&mut self) -> (&mut ChaCha8Rng, &mut ChaCha8Rng) {
        (&mut self.rng_strong, &mut self.rng_weak)
    }

    /// A decision from the samples drawn for [`window`](Self::window): selector, noise, traces.
    /// `weak` has `n = 0` when the selector does not use the weak policy.
    pub fn decide(
        &mut self,
        selector: &mut dyn Selector,
        strong: &PolicySamples,
        weak: &PolicySamples,
        recording: Option<&mut Recording>,
    ) -> Result<()> {
        let ph = self.plan.len();
        let cands = Chunks::new(&strong.chunks, strong.n, ph)?;
        let weak_chunks = Chunks::new(&weak.chunks[..weak.n * weak.chunk_len], weak.n, ph)?;
        let prior = (self.have_prior && !self.prior.is_empty()).then_some(&self.prior[..]);
        let d = selector.decide(&Input::new(cands, weak_chunks, prior), &mut self.losses)?;
        if self.multimodality {
            self.mm_points.clear();
            self.mm_points
                .extend((0..strong.n).map(|i| strong.chunk(i)[ph - 1]));
            self.mm_tested += 1;
            self.mm_hits += usize::from(is_multimodal(&self.mm_points));
        }
        self.diversity
            .observe(strong, Some(weak), d.chosen, self.ah)?;
        let mut chosen = strong.chunk(d.chosen);
        if let Smoother::Ema(ema) = &mut self.smoother {
            chosen = ema.blend(chosen, prior, self.ah)?;
        }
        let drawn = self.noise.perturb(chosen, self.ah, &mut self.plan);
        self.exec_offsets.copy_from_slice(self.noise.applied());
        self.prior.clear();
        self.prior.extend_from_slice(&self.plan[self.ah..]);
        self.have_prior = true;
        if let Smoother::Ensemble {
            actions,
            offsets,
            scratch,
        } = &mut self.smoother
        {
            // AH = 1 (checked when the selector was built): one executed action per plan.
            self.plan[0] = actions.push(&self.plan)?;
            scratch.clear();
            scratch.extend(
                self.noise
                    .applied()
                    .iter()
                    .map(|o| [o[0] as f32, o[1] as f32]),
            );
            let o = offsets.push(scratch)?;
            self.exec_offsets[0] = [f64::from(o[0]), f64::from(o[1])];
        }

        strong.mean_latent(&mut self.mean_latent);
        let latent_diff = (!self.prev_latent.is_empty()).then(|| {
            self.mean_latent
                .iter()
                .zip(&self.prev_latent)
                .map(|(a, b)| f64::from(a - b).powi(2))
                .sum::<f64>()
                .sqrt()
        });
        std::mem::swap(&mut self.prev_latent, &mut self.mean_latent);
        if let Some(t) = d.tvd {
            self.tvd_sum += t;
            self.sigma_sum += d.sigma;
            self.tvd_n += 1;
        }
        if let Some(l) = latent_diff {
            self.lat_sum += l;
            self.lat_n += 1;
        }
        self.decisions += 1;
        if let Some(r) = recording {
            r.noise_draws.extend(drawn);
            r.decisions.push(DecisionTrace {
                step: self.steps as u32,
                chosen: d.chosen,
                sigma: d.sigma,
                tvd: d.tvd,
                latent_diff,
            });
        }
        Ok(())
    }

    /// Executes the next planned action in `env`.
    pub fn step(&mut self, env: &mut PushTEnv, recording: Option<&mut Recording>) -> Result<()> {
        let k = self.steps % self.ah;
        let a = self.plan[k];
        let action = [f64::from(a[0]), f64::from(a[1])];
        let r = env.step(action)?;
        self.steps += 1;
        let offset = self.exec_offsets[k];
        self.step_offsets.push(offset);
        self.window.copy_within(1.., 0);
        self.window[OBS_WINDOW - 1] = r.obs.keypoint_obs();
        self.max_cov = self.max_cov.max(r.coverage);
        self.final_cov = r.coverage;
        if let Some(rec) = recording {
            rec.actions.push(action);
            rec.noise_offsets.push(offset);
            rec.states.push(env.state());
        }
        if r.success {
            self.success = true;
        }
        Ok(())
    }

    /// The episode's result (meaningful once [`is_done`](Self::is_done)).
    pub fn result(&self) -> EpisodeResult {
        EpisodeResult {
            episode: self.episode,
            env_seed: self.env_seed,
            success: self.success,
            steps: self.steps,
            max_coverage: self.max_cov,
            final_coverage: self.final_cov,
            decisions: self.decisions,
            mean_tvd: (self.tvd_n > 0).then(|| self.tvd_sum / self.tvd_n as f64),
            mean_sigma: (self.tvd_n > 0).then(|| self.sigma_sum / self.tvd_n as f64),
            mean_latent_diff: (self.lat_n > 0).then(|| self.lat_sum / self.lat_n as f64),
            noise_size: NoiseSize::from_offsets(self.step_offsets.iter().copied()),
            multimodal_share: (self.mm_tested > 0)
                .then(|| self.mm_hits as f64 / self.mm_tested as f64),
            diversity: self.diversity.figures(),
        }
    }
}

/// Runs episode `episode` of `run` under evaluation seed `seed`, one decision at a time (the lockstep
/// runner gives the same records for many episodes at once). `weak` may be `None` for selectors that
/// do not use it (vanilla, coherence). Returns the episode's result; fills `recording` if given.
pub fn run_episode<P: ChunkPolicy>(
    env: &mut PushTEnv,
    strong: &mut P,
    mut weak: Option<&mut P>,
    run: &ValidRun,
    seed: u64,
    episode: usize,
    mut recording: Option<&mut Recording>,
) -> Result<EpisodeResult> {
    let params = run.rollout();
    if params.chunk_len() != strong.chunk_len() {
        return Err(EvalError::invalid(
            "policy",
            format!(
                "chunks of {} actions, but the run was checked for {}",
                strong.chunk_len(),
                params.chunk_len()
            ),
        ));
    }
    let mut selector = run.selector().build();
    let mut ep = EpisodeRun::start(
        env,
        selector.as_mut(),
        params,
        seed,
        episode,
        recording.as_deref_mut(),
    )?;
    let (mut strong_samples, mut weak_samples) =
        (PolicySamples::default(), PolicySamples::default());
    while !ep.is_done() {
        if ep.needs_decision() {
            let window = *ep.window();
            let (rng_strong, rng_weak) = ep.rngs();
            strong.sample(
                &window,
                params.n_samples,
                params.temperature,
                rng_strong,
                &mut strong_samples,
            )?;
            let use_weak = weak.is_some() && params.n_weak > 0;
            if let Some(w) = weak.as_deref_mut().filter(|_| use_weak) {
                w.sample(
                    &window,
                    params.n_weak,
                    params.temperature,
                    rng_weak,
                    &mut weak_samples,
                )?;
            } else {
                weak_samples.n = 0;
                weak_samples.chunks.clear();
            }
            ep.decide(
                selector.as_mut(),
                &strong_samples,
                &weak_samples,
                recording.as_deref_mut(),
            )?;
        }
        ep.step(env, recording.as_deref_mut())?;
    }
    Ok(ep.result())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rollouts::spec::SelectorSpec;

    #[test]
    fn a_valid_run_takes_ah_and_noise_from_its_configuration_and_names_bad_fields() {
        let run = |config: RunConfig| {
            ValidRun::new(
                config,
                &RolloutParams::default(),
                &bid::Params::default(),
                5,
            )
        };
        let sw = SelectorSpec::SwBid {
            s: 1.0,
            bins: 12,
            window: 2,
        };
        let e = run(RunConfig {
            ah: 3,
            noise: 0.0,
            selector: sw,
            temperature: None,
        })
        .unwrap_err()
        .to_string();
        assert!(e.contains("sw-bid") && e.contains("ah = 1"), "{e}");
        let e = run(RunConfig {
            ah: 6,
            noise: 0.0,
            selector: SelectorSpec::Random,
            temperature: None,
        })
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("ah:"), "{e}");
        let ok = run(RunConfig {
            ah: 1,
            noise: 1.5,
            selector: sw,
            temperature: None,
        })
        .unwrap();
        assert_eq!((ok.rollout().ah, ok.rollout().noise.level), (1, 1.5));
    }
}
