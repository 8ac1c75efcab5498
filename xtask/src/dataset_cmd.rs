//! `cargo xtask dataset`: zarr datasets in the diffusion_policy layout.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pusht_sim::dataset::PushTDataset;
use pusht_sim::expert::replay_dataset;
use pusht_sim::{Engine, EnvParams};

use crate::io;

/// `dataset` subcommands.
#[derive(clap::Subcommand)]
pub enum DatasetCmd {
    /// Print a dataset's layout (arrays, shapes, dtypes, chunks, compressors), counts and statistics
    /// (episode lengths, per-column min/max/mean of state and action, action step sizes).
    ///
    /// Reads and validates the whole dataset: a damaged or inconsistent file is an error naming the
    /// array at fault.
    Inspect {
        /// The `.zarr` directory, e.g. `data/pusht/pusht_cchi_v7_replay.zarr`.
        path: PathBuf,
        /// Print one line of JSON instead of the human-readable summary.
        #[arg(long)]
        json: bool,
    },
    /// Re-simulate every episode's actions from its first state and compare with the recorded states.
    ///
    /// Each episode restarts from its `state[0]` with the exact reset order (angle, then position:
    /// how a recorded state is restored), applies its actions, and compares the simulated state
    /// after each action (rounded to f32) with the next recorded one. Prints per episode the largest
    /// position error (agent or block, px), the largest block-angle error (rad), whether the replay is
    /// bit-identical and whether it reached the goal (coverage > 0.95); then the maxima. The expert's
    /// own demonstrations replay exactly; human demonstrations recorded with pymunk drift.
    Replay {
        /// The `.zarr` directory.
        path: PathBuf,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Contact solver of the replay.
        #[arg(long, value_enum, default_value_t = ReplayEngine::Chipmunk)]
        engine: ReplayEngine,
        /// Fail (exit code 1, after the report) if any position error exceeds this many px.
        #[arg(long)]
        max_error: Option<f64>,
        /// Print one line of JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
}

/// The simulator engine a replay uses.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ReplayEngine {
    /// The Chipmunk 7 re-implementation (the default engine, that the expert plans in).
    Chipmunk,
    /// rapier2d.
    Rapier,
}

/// Runs a `dataset` subcommand.
pub fn run(c: DatasetCmd) -> Result<()> {
    match c {
        DatasetCmd::Inspect { path, json } => {
            // The library's errors already name the path or the array at fault.
            let info = pusht_sim::dataset::inspect(&path)?;
            if json {
                return io::print_json(&info);
            }
            let mut out = std::io::stdout().lock();
            match write!(out, "{info}").and_then(|()| out.flush()) {
                // `inspect ... | head` closes the pipe early; that is not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
                r => r.context("writing to stdout"),
            }
        }
        DatasetCmd::Replay {
            path,
            threads,
            engine,
            max_error,
            json,
        } => replay(&path, threads, engine, max_error, json),
    }
}

fn replay(
    path: &Path,
    threads: usize,
    engine: ReplayEngine,
    max_error: Option<f64>,
    json: bool,
) -> Result<()> {
    if let Some(m) = max_error.filter(|m| !(m.is_finite() && *m >= 0.0)) {
        bail!("--max-error must be a finite number >= 0, got {m}");
    }
    let ds = PushTDataset::read(path)?;
    let env = EnvParams {
        engine: match engine {
            ReplayEngine::Chipmunk => Engine::Chipmunk,
            ReplayEngine::Rapier => Engine::Rapier,
        },
        // Replays run every recorded action, however long the episode.
        max_episode_steps: u32::MAX,
        ..EnvParams::default()
    };
    let rep = replay_dataset(&ds, &env, threads)?;
    if json {
        io::print_json(&rep)?;
    } else {
        let mut text =
            String::from("episode  steps  max pos err (px)  max angle err (rad)  exact  success\n");
        for e in &rep.episodes {
            text += &format!(
                "{:>7}  {:>5}  {:>16.3e}  {:>19.3e}  {:>5}  {:>7}\n",
                e.episode,
                e.steps,
                e.max_position_error,
                e.max_angle_error,
                if e.exact { "yes" } else { "no" },
                if e.success { "yes" } else { "no" },
            );
        }
        text += &format!(
            "replayed {} episodes ({} steps): {} exact, {} reached the goal; \
             max position error {:.3e} px, max angle error {:.3e} rad\n",
            rep.episodes.len(),
            ds.len(),
            rep.exact,
            rep.successes,
            rep.max_position_error,
            rep.max_angle_error,
        );
        let mut out = std::io::stdout().lock();
        match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
            r => r.context("writing to stdout")?,
        }
    }
    if let Some(m) = max_error.filter(|m| rep.max_position_error > *m) {
        bail!(
            "max position error {:.3e} px exceeds --max-error {m}",
            rep.max_position_error
        );
    }
    Ok(())
}
