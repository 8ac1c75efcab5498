//! `cargo xtask eval`: score a VQ-BeT checkpoint (or a LeRobot VQ-BeT folder, `--policy lerobot:DIR`) on
//! Push-T with any selector, action horizon and noise.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use eval::rollouts::lerobot::LerobotPolicy;
use eval::rollouts::lockstep::Lockstep;
use eval::rollouts::noise::NoiseParams;
use eval::rollouts::policy::{ChunkPolicy, PolicyPair, VqBetPolicy};
use eval::rollouts::records::{EpisodeResult, EpisodesSummary};
use eval::rollouts::rollout::{RolloutParams, ValidRun};
use eval::rollouts::spec::{RunConfig, SelectorSpec};
use eval::rollouts::sweep::{EpisodeOptions, run_episodes};
use pusht_sim::EnvParams;

use crate::io::print_json;
use crate::progress::bar;
use crate::sampling_args::SamplingArgs;

/// Arguments of `eval`.
#[derive(clap::Args)]
#[command(
    long_about = "Evaluate a checkpoint on Push-T: episodes start from the diffusion_policy legacy \
reset with seeds --seed-start + i; at every decision (each --ah steps) the policy draws --samples chunks \
(and the weak policy as many, for selectors that use it) and the selector picks one. Success = coverage \
> 0.95 within 300 steps. A progress bar goes to stderr; the last line on stdout is one JSON object \
{\"success_rate\", \"mean_max_coverage\", \"mean_steps\", \"episodes\", \"successes\", ...}."
)]
pub struct EvalArgs {
    /// Strong policy checkpoint (safetensors).
    #[arg(long, required_unless_present = "policy", conflicts_with = "policy")]
    checkpoint: Option<PathBuf>,
    /// Strong policy as `lerobot:DIR`: a LeRobot VQ-BeT checkpoint folder (config.json +
    /// model.safetensors, 2024 hub or LeRobot 0.4 layout) observing 96 x 96 frames.
    #[arg(long)]
    policy: Option<String>,
    /// Weak policy checkpoint for forward contrast (default: weak.safetensors beside --checkpoint);
    /// `lerobot:DIR` with `--policy lerobot:DIR`.
    #[arg(long)]
    weak: Option<PathBuf>,
    /// Selector: random (vanilla), coherence, contrast, bid, tv-bid, sw-bid, bid-reference, or the
    /// smoothing baselines temporal-ensemble (ACT, AH = 1) and ema (bid_lerobot). The default scores the
    /// checkpoint itself (vanilla); `policy serve` defaults to tv-bid.
    #[arg(long, default_value = "random")]
    selector: String,
    /// Action horizon: 1 = closed loop, 3 = open loop (1..=chunk length).
    #[arg(long, default_value_t = 1)]
    ah: usize,
    /// Episodes to run.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Reset seed of the first episode (100000: the official test seeds).
    #[arg(long, default_value_t = 100_000)]
    seed_start: u64,
    /// Evaluation seed: drives sampling and noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Action-noise level η (official BID scheme).
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Use the AR(1) Gaussian noise scheme instead of the official one.
    #[arg(long)]
    gaussian_noise: bool,
    #[command(flatten)]
    sampling: SamplingArgs,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Episodes advanced together per thread (lockstep batch; results do not depend on it).
    #[arg(long, default_value_t = eval::rollouts::lockstep::DEFAULT_BATCH)]
    batch: usize,
}

/// Loads `--checkpoint` and, when `selector` uses one, the weak policy (`--weak`, default
/// `weak.safetensors` beside the checkpoint); otherwise the strong policy stands in for it.
pub fn load_policies(
    checkpoint: &Path,
    weak: Option<&Path>,
    name: &str,
    selector: &SelectorSpec,
) -> Result<(VqBetPolicy, VqBetPolicy)> {
    let strong = VqBetPolicy::load(checkpoint).context("--checkpoint")?;
    if !selector.needs_weak() {
        return Ok((strong.clone(), strong));
    }
    let path = weak.map_or_else(
        || checkpoint.with_file_name("weak.safetensors"),
        Path::to_path_buf,
    );
    let weak = VqBetPolicy::load(&path)
        .with_context(|| format!("--weak (selector {name} needs a weak policy)"))?;
    Ok((strong, weak))
}

/// Runs `eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    if a.episodes == 0 {
        bail!("--episodes must be >= 1");
    }
    let selector = a.sampling.selector(&a.selector)?;
    let config = RunConfig {
        ah: a.ah,
        noise: a.noise,
        selector,
        temperature: None,
    };
    let noise = if a.gaussian_noise {
        NoiseParams::ar1(a.noise)
    } else {
        NoiseParams::official(a.noise)
    };
    let rollout = RolloutParams {
        n_samples: a.sampling.samples,
        n_weak: a.sampling.samples,
        temperature: a.sampling.temperature,
        noise,
        env_seed_start: a.seed_start,
        ..RolloutParams::default()
    };
    match (&a.policy, &a.checkpoint) {
        (Some(spec), _) => {
            let (strong, weak) = load_lerobot(spec, a.weak.as_deref(), &a.selector, &selector)?;
            evaluate(&a, config, &rollout, strong, weak)
        }
        (None, Some(checkpoint)) => {
            let (strong, weak) =
                load_policies(checkpoint, a.weak.as_deref(), &a.selector, &selector)?;
            evaluate(&a, config, &rollout, strong, weak)
        }
        (None, None) => bail!("--checkpoint or --policy is required"),
    }
}

/// `lerobot:DIR` → `DIR`.
pub(crate) fn lerobot_dir(spec: &str, flag: &str) -> Result<PathBuf> {
    match spec.strip_prefix("lerobot:") {
        Some(dir) if !dir.is_empty() => Ok(PathBuf::from(dir)),
        _ => bail!("{flag} must be lerobot:DIR (a LeRobot VQ-BeT checkpoint folder), got {spec:?}"),
    }
}

/// Loads `--policy lerobot:DIR` and, when `selector` uses one, `--weak lerobot:DIR`.
pub(crate) fn load_lerobot(
    spec: &str,
    weak: Option<&Path>,
    name: &str,
    selector: &SelectorSpec,
) -> Result<(LerobotPolicy, LerobotPolicy)> {
    let strong = LerobotPolicy::load(&lerobot_dir(spec, "--policy")?).context("--policy")?;
    if !selector.needs_weak() {
        return Ok((strong.clone(), strong));
    }
    let Some(weak) = weak else {
        bail!("--weak lerobot:DIR is required (selector {name} needs a weak policy)");
    };
    let dir = lerobot_dir(&weak.to_string_lossy(), "--weak")?;
    let weak = LerobotPolicy::load(&dir).with_context(|| format!("--weak (selector {name})"))?;
    Ok((strong, weak))
}

/// Runs the episodes of `eval` with the loaded policies and prints the summary.
fn evaluate<P: ChunkPolicy + Sync>(
    a: &EvalArgs,
    config: RunConfig,
    rollout: &RolloutParams,
    strong: P,
    weak: P,
) -> Result<()> {
    let selector = config.selector;
    let run = ValidRun::new(config, rollout, &bid::Params::default(), strong.chunk_len())?;
    let lockstep = Lockstep::new(a.batch).context("--batch")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()
        .context("building the thread pool")?;
    let pb = bar(a.episodes as u64, "eval");
    let (wins, done) = (AtomicU64::new(0), AtomicU64::new(0));
    let start = std::time::Instant::now();
    let on_episode = |r: &EpisodeResult| {
        let w = wins.fetch_add(u64::from(r.success), Ordering::Relaxed) + u64::from(r.success);
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        pb.set_message(format!("success {:.1} %", 100.0 * w as f64 / d as f64));
        pb.inc(1);
    };
    let results = pool.install(|| {
        run_episodes(
            &run,
            a.seed,
            0..a.episodes,
            PolicyPair {
                strong: &strong,
                weak: &weak,
            },
            &EnvParams::default(),
            &EpisodeOptions {
                lockstep,
                on_episode: &on_episode,
            },
        )
    })?;
    pb.finish_and_clear();
    let mut out = serde_json::to_value(EpisodesSummary::of(&results))?;
    let extra = serde_json::json!({
        "selector": selector.label(),
        "ah": a.ah,
        "noise": a.noise,
        "samples": a.sampling.samples,
        "temperature": a.sampling.temperature,
        "seed_start": a.seed_start,
        "seed": a.seed,
        "policy": a.policy.clone().unwrap_or_else(|| format!("vqbet:{}", a.checkpoint.as_deref().unwrap_or(Path::new("")).display())),
        "wall_s": start.elapsed().as_secs_f64(),
    });
    if let (Some(o), serde_json::Value::Object(e)) = (out.as_object_mut(), extra) {
        o.extend(e);
    }
    print_json(&out)
}
