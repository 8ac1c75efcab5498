//! `cargo xtask sim`: Push-T simulator utilities (JSON in, JSON out, so Python users can diff
//! against gym-pusht).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pusht_sim::episode::{dataset_scenes, seed_scenes};
use pusht_sim::render::{Scene, encode_gif, encode_png, render};
use pusht_sim::request::{RolloutRequest, actions_of, fixed};
use pusht_sim::{Engine, EnvParams, Pose, PushTEnv, coverage};
use serde::{Deserialize, Serialize};

use crate::io;

/// `sim` subcommands.
#[derive(clap::Subcommand)]
pub enum SimCmd {
    /// Roll out actions from an initial state.
    ///
    /// stdin: `{"init": [ax, ay, bx, by, angle], "actions": [[x, y], ...], "order": "legacy"|"exact"}`
    /// (`order` defaults to "legacy", gym-pusht's `reset_to_state`). stdout: `{"init_state": [5],
    /// "steps": [{"state": [5], "coverage", "reward", "success", "terminated"}, ...]}` with one entry
    /// per action (the rollout does not stop at success). States are
    /// `[agent_x, agent_y, block_x, block_y, angle mod 2π]`.
    Rollout {
        #[command(flatten)]
        engine: EngineArg,
    },
    /// Goal coverage of block poses. stdin: `{"poses": [[x, y, angle], ...]}` (body-origin poses);
    /// stdout: `{"coverage": [...]}`.
    Coverage,
    /// First observations of diffusion_policy's legacy resets. stdin: `{"seeds": [0, 1, ...]}`
    /// (numpy `RandomState` seeds, 0..2^32); stdout: `{"states": [[5], ...]}`.
    Reset {
        #[command(flatten)]
        engine: EngineArg,
    },
    /// Render an episode to an animated GIF (or its last frame to a PNG).
    ///
    /// The episode starts from the legacy reset of `--seed` and applies the actions of `--actions`
    /// (a JSON file: `[[x, y], ...]` or `{"actions": [[x, y], ...]}`); without actions it is the
    /// single start frame. Or, with `--dataset PATH --episode K`, it is episode K of a zarr dataset:
    /// its recorded states, each with the target of the action taken there.
    Render {
        /// Reset seed (diffusion_policy's legacy sampler) the episode starts from.
        #[arg(long)]
        seed: Option<u32>,
        /// JSON file of actions (absolute target positions).
        #[arg(long)]
        actions: Option<PathBuf>,
        /// Render an episode of this dataset (a `.zarr` directory) instead of a seed's rollout.
        #[arg(long, conflicts_with_all = ["seed", "actions"])]
        dataset: Option<PathBuf>,
        /// Episode of `--dataset` to render (0-based).
        #[arg(long, default_value_t = 0, requires = "dataset")]
        episode: usize,
        /// Output file: `.gif` (animation) or `.png` (last frame).
        #[arg(long)]
        out: PathBuf,
        /// Frame size in pixels (square; 96 is the reference observation size).
        #[arg(long, default_value_t = 256)]
        size: u32,
        /// GIF frames per second (the environment runs at 10 Hz).
        #[arg(long, default_value_t = 10)]
        fps: u32,
        #[command(flatten)]
        engine: EngineArg,
    },
}

/// The contact solver to use.
#[derive(clap::Args)]
pub struct EngineArg {
    /// Contact solver: `chipmunk` (pymunk's algorithm, default) or `rapier` (rapier2d).
    #[arg(long, default_value = "chipmunk", value_parser = ["chipmunk", "rapier"])]
    engine: String,
}

impl EngineArg {
    fn env(&self) -> Result<PushTEnv> {
        let engine = if self.engine == "rapier" {
            Engine::Rapier
        } else {
            Engine::Chipmunk
        };
        // Rollouts may be longer than an episode: never truncate them here.
        let params = EnvParams {
            engine,
            max_episode_steps: u32::MAX,
            ..EnvParams::default()
        };
        Ok(PushTEnv::new(params)?)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CoverageIn {
    poses: Vec<Vec<f64>>,
}

#[derive(Serialize)]
struct CoverageOut {
    coverage: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ResetIn {
    seeds: Vec<u32>,
}

#[derive(Serialize)]
struct ResetOut {
    states: Vec<[f64; 5]>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum ActionsFile {
    Bare(Vec<Vec<f64>>),
    Wrapped { actions: Vec<Vec<f64>> },
}

/// Runs a `sim` subcommand.
pub fn run(c: SimCmd) -> Result<()> {
    match c {
        SimCmd::Rollout { engine } => {
            let input: RolloutRequest = io::read_stdin_json("rollout")?;
            io::print_json(&input.check()?.replay(&mut engine.env()?)?)
        }
        SimCmd::Coverage => {
            let input: CoverageIn = io::read_stdin_json("coverage")?;
            let coverage = input
                .poses
                .iter()
                .enumerate()
                .map(|(k, p)| {
                    fixed::<3>(&format!("poses[{k}]"), p)
                        .map(|p| coverage(&Pose::new(p[0], p[1], p[2])))
                })
                .collect::<pusht_sim::Result<Vec<_>>>()?;
            io::print_json(&CoverageOut { coverage })
        }
        SimCmd::Reset { engine } => {
            let input: ResetIn = io::read_stdin_json("reset")?;
            let mut env = engine.env()?;
            let states = input.seeds.iter().map(|&s| env.reset(s).state).collect();
            io::print_json(&ResetOut { states })
        }
        SimCmd::Render {
            seed,
            actions,
            dataset,
            episode,
            out,
            size,
            fps,
            engine,
        } => {
            let ext = out
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            if !matches!(ext.as_deref(), Some("gif" | "png")) {
                bail!("--out must end in .gif or .png, got {}", out.display());
            }
            if !(1..=4096).contains(&size) {
                bail!("--size must be in 1..=4096, got {size}");
            }
            let actions = match &actions {
                Some(path) => {
                    let text = std::fs::read_to_string(path)
                        .with_context(|| format!("reading {}", path.display()))?;
                    let file: ActionsFile = serde_json::from_str(&text).with_context(|| {
                        format!(
                            "parsing {} (expected [[x, y], ...] or {{\"actions\": [[x, y], ...]}})",
                            path.display()
                        )
                    })?;
                    let (ActionsFile::Bare(rows) | ActionsFile::Wrapped { actions: rows }) = file;
                    actions_of("actions", &rows)?
                }
                None => Vec::new(),
            };
            // Episode sources: a seed (+ actions) here; a dataset episode can be added beside it.
            let scenes = match (seed, &dataset) {
                (_, Some(path)) => dataset_episode(path, episode)?,
                (Some(seed), None) => seed_scenes(&mut engine.env()?, seed, &actions)?,
                (None, None) => bail!(
                    "--seed or --dataset is required (the episode to render starts from a reset or is recorded)"
                ),
            };
            let bytes = if ext.as_deref() == Some("png") {
                encode_png(&render(
                    scenes.last().expect("at least the start frame"),
                    size,
                ))?
            } else {
                encode_gif(&scenes, size, fps)?
            };
            vqbet::files::write_atomic(&out, &bytes)
                .with_context(|| format!("writing {}", out.display()))?;
            eprintln!(
                "wrote {} ({} frames, {size}x{size})",
                out.display(),
                scenes.len()
            );
            Ok(())
        }
    }
}

/// The frames of episode `k` of the dataset at `path`.
fn dataset_episode(path: &Path, k: usize) -> Result<Vec<Scene>> {
    let ds = pusht_sim::dataset::PushTDataset::read(path)?;
    let Some(scenes) = dataset_scenes(&ds, k) else {
        bail!(
            "--episode {k} is out of range: {} has {} episodes",
            path.display(),
            ds.num_episodes()
        );
    };
    Ok(scenes)
}
