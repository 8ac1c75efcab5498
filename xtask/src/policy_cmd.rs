//! `cargo xtask policy serve`: drive a VQ-BeT checkpoint (or a LeRobot VQ-BeT folder) and a selector
//! over JSON lines on stdin/stdout.

use anyhow::Result;
use std::path::PathBuf;

use eval::rollouts::policy::ChunkPolicy;
use eval::rollouts::serve::{ServeLimits, ServeParams, Server, serve_lines};
use eval::rollouts::spec::RunConfig;

use crate::sampling_args::SamplingArgs;

/// `policy` subcommands.
#[derive(clap::Subcommand)]
pub enum PolicyCmd {
    /// Serve a checkpoint: one JSON request per stdin line, one JSON response per stdout line.
    #[command(
        long_about = "Serve a checkpoint over JSON lines, e.g. to drive it from Python inside gym-pusht.\n\n\
Request: {\"session\": \"env0\", \"obs\": [[20 numbers] x 5], \"reset\": false, \"mode\": \"select\"|\"samples\", \"prior\": [[x,y] x (PH-AH)] | null}\n\
  obs: the observation window, oldest first (9 block keypoints x,y then agent x,y, pixels); session defaults to \"default\";\n\
  with --policy lerobot:DIR (an image policy) send \"states\": [[agent x, agent y, block x, block y, block angle] x 5]\n\
  instead of obs: the server renders gym-pusht's 96 x 96 frames from them;\n\
  reset starts a new episode in the session; prior overrides the session's own (its last chosen chunk shifted by AH).\n\
Response: {\"chunk\": [[x,y] x PH], \"chosen\": i, \"sigma\": f, \"tvd\": f|null} (select) or {\"chunks\": [...]} (samples);\n\
Batch form (vector environments): {\"batch\": [request, ...]} (distinct sessions) -> {\"batch\": [response, ...]}, one\n\
  batched forward per policy; each answer equals what the request alone would get. A bad item refuses the whole batch.\n\
A bad request gets {\"error\": \"...\"} and the server continues; every non-blank line gets exactly one answer, in order.\n\
Limits (docs/security.md): --max-line-bytes, --max-batch and session names over 256 bytes get an error answer; beyond\n\
  --max-sessions live sessions the least recently used one is evicted (a note on stderr) and starts afresh if it comes\n\
  back; --samples above --max-samples is refused at start. EOF ends the server."
    )]
    Serve(ServeArgs),
}

/// Arguments of `policy serve`.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// Strong policy checkpoint (VQ-BeT safetensors).
    #[arg(long, required_unless_present = "policy", conflicts_with = "policy")]
    checkpoint: Option<PathBuf>,
    /// Strong policy as `lerobot:DIR`: a LeRobot VQ-BeT checkpoint folder (config.json +
    /// model.safetensors); requests then carry simulator states instead of keypoints.
    #[arg(long, value_name = "lerobot:DIR")]
    policy: Option<String>,
    /// Weak policy (needed by BID selectors): a checkpoint (default: weak.safetensors beside
    /// --checkpoint), or `lerobot:DIR` with --policy.
    #[arg(long)]
    weak: Option<PathBuf>,
    /// Selector: random, coherence, contrast, bid, tv-bid, sw-bid, bid-reference (the smoothing
    /// baselines ema and temporal-ensemble act inside a rollout and are refused). The default is the
    /// paper's method; `eval` defaults to random (vanilla) to score a checkpoint itself.
    #[arg(long, default_value = "tv-bid")]
    selector: String,
    /// Action horizon the caller executes per decision (sets the prior shift).
    #[arg(long, default_value_t = 1)]
    ah: usize,
    #[command(flatten)]
    sampling: SamplingArgs,
    /// Seed of the sessions' random streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Longest request line in bytes; a longer one gets an error answer and is skipped.
    #[arg(long, default_value_t = ServeLimits::default().max_line_bytes)]
    max_line_bytes: usize,
    /// Most requests in one batch line.
    #[arg(long, default_value_t = ServeLimits::default().max_batch)]
    max_batch: usize,
    /// Most live sessions; a new one beyond it evicts the least recently used (noted on stderr).
    #[arg(long, default_value_t = ServeLimits::default().max_sessions)]
    max_sessions: usize,
    /// Most samples per decision the server accepts for --samples.
    #[arg(long, default_value_t = ServeLimits::default().max_samples)]
    max_samples: usize,
}

/// Runs a `policy` subcommand.
pub fn run(c: PolicyCmd) -> Result<()> {
    let PolicyCmd::Serve(a) = c;
    let selector = a.sampling.selector(&a.selector)?;
    let params = ServeParams {
        config: RunConfig {
            ah: a.ah,
            noise: 0.0,
            selector,
            temperature: None,
        },
        selector: bid::Params::default(),
        n_samples: a.sampling.samples,
        temperature: a.sampling.temperature,
        seed: a.seed,
        limits: ServeLimits {
            max_line_bytes: a.max_line_bytes,
            max_batch: a.max_batch,
            max_sessions: a.max_sessions,
            max_samples: a.max_samples,
        },
    };
    match (&a.policy, &a.checkpoint) {
        (Some(spec), _) => {
            let (strong, weak) =
                crate::eval_cmd::load_lerobot(spec, a.weak.as_deref(), &a.selector, &selector)?;
            serve(params, strong, weak)
        }
        (None, Some(checkpoint)) => {
            let (strong, weak) = crate::eval_cmd::load_policies(
                checkpoint,
                a.weak.as_deref(),
                &a.selector,
                &selector,
            )?;
            serve(params, strong, weak)
        }
        (None, None) => anyhow::bail!("--checkpoint or --policy is required"),
    }
}

/// Serves stdin to stdout until EOF.
fn serve<P: ChunkPolicy>(params: ServeParams, strong: P, weak: P) -> Result<()> {
    let mut server = Server::new(params, strong, weak)?;
    let stdin = std::io::stdin().lock();
    let stdout = std::io::stdout().lock();
    serve_lines(&mut server, stdin, stdout, &mut |n| {
        eprintln!("policy serve: {n}")
    })?;
    Ok(())
}
