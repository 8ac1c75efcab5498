//! `cargo xtask policy serve`: drive a VQ-BeT checkpoint and a selector over JSON lines on stdin/stdout.

use anyhow::{Context, Result};
use std::io::{BufRead, Write};
use std::path::PathBuf;

use eval::rollouts::serve::{ServeParams, Server};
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
  reset starts a new episode in the session; prior overrides the session's own (its last chosen chunk shifted by AH).\n\
Response: {\"chunk\": [[x,y] x PH], \"chosen\": i, \"sigma\": f, \"tvd\": f|null} (select) or {\"chunks\": [...]} (samples);\n\
Batch form (vector environments): {\"batch\": [request, ...]} (distinct sessions) -> {\"batch\": [response, ...]}, one\n\
  batched forward per policy; each answer equals what the request alone would get. A bad item refuses the whole batch.\n\
A bad request gets {\"error\": \"...\"} and the server continues. EOF ends the server."
    )]
    Serve(ServeArgs),
}

/// Arguments of `policy serve`.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// Strong policy checkpoint.
    #[arg(long)]
    checkpoint: PathBuf,
    /// Weak policy checkpoint (default: weak.safetensors beside --checkpoint; needed by BID selectors).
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
}

/// Runs a `policy` subcommand.
pub fn run(c: PolicyCmd) -> Result<()> {
    let PolicyCmd::Serve(a) = c;
    let selector = a.sampling.selector(&a.selector)?;
    let (strong, weak) =
        crate::eval_cmd::load_policies(&a.checkpoint, a.weak.as_deref(), &a.selector, &selector)?;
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
    };
    let mut server = Server::new(params, strong, weak)?;
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for line in stdin.lock().lines() {
        let line = line.context("reading stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        let resp = server.handle_line(&line);
        let text = serde_json::to_string(&resp)?;
        if writeln!(out, "{text}").and_then(|()| out.flush()).is_err() {
            // The client went away.
            break;
        }
    }
    Ok(())
}
