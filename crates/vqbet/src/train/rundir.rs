//! Files of a run folder: `config.toml`, `loss.csv`, `loss.svg`, `checkpoints/phase{p}-step{n}.safetensors`
//! (resumable, with optimiser state), `rvq.safetensors` (end of phase 1), `weak.safetensors`,
//! `best-val.safetensors` (the phase-2 checkpoint of lowest validation loss so far), `strong.safetensors`.
//! Every file is written atomically.

use super::runlog::{LogRow, to_csv, to_svg};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Paths of one run folder.
#[derive(Clone, Debug)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// The run folder `root` (created on first write).
    pub fn new(root: &Path) -> RunDir {
        RunDir {
            root: root.to_path_buf(),
        }
    }
    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }
    /// `config.toml`: the configuration of the run.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.toml")
    }
    /// `loss.csv`.
    pub fn csv(&self) -> PathBuf {
        self.root.join("loss.csv")
    }
    /// `loss.svg`.
    pub fn svg(&self) -> PathBuf {
        self.root.join("loss.svg")
    }
    /// Final policy.
    pub fn strong(&self) -> PathBuf {
        self.root.join("strong.safetensors")
    }
    /// Early checkpoint used as the weak policy of forward contrast.
    pub fn weak(&self) -> PathBuf {
        self.root.join("weak.safetensors")
    }
    /// The phase-2 checkpoint of lowest validation loss (the validation optimum, for early stopping).
    pub fn best_val(&self) -> PathBuf {
        self.root.join("best-val.safetensors")
    }
    /// Model after phase 1 (trained VQ-VAE, initial GPT).
    pub fn rvq(&self) -> PathBuf {
        self.root.join("rvq.safetensors")
    }
    /// Folder of the periodic checkpoints.
    pub fn checkpoints(&self) -> PathBuf {
        self.root.join("checkpoints")
    }
    /// Periodic checkpoint after `step` steps of `phase`.
    pub fn periodic(&self, phase: u8, step: usize) -> PathBuf {
        self.checkpoints()
            .join(format!("phase{phase}-step{step:07}.safetensors"))
    }

    /// Periodic checkpoints on disk, sorted by `(phase, step)`.
    pub fn list_periodic(&self) -> Vec<(u8, usize, PathBuf)> {
        let mut out = Vec::new();
        let Ok(rd) = std::fs::read_dir(self.checkpoints()) else {
            return out;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some(rest) = name
                .strip_prefix("phase")
                .and_then(|r| r.strip_suffix(".safetensors"))
            else {
                continue;
            };
            let Some((p, s)) = rest.split_once("-step") else {
                continue;
            };
            if let (Ok(p), Ok(s)) = (p.parse::<u8>(), s.parse::<usize>()) {
                out.push((p, s, e.path()));
            }
        }
        out.sort();
        out
    }

    /// Deletes all but the newest `keep` periodic checkpoints.
    pub fn prune(&self, keep: usize) -> Result<()> {
        let all = self.list_periodic();
        let n = all.len().saturating_sub(keep);
        for (_, _, p) in &all[..n] {
            std::fs::remove_file(p).map_err(|e| Error::io("removing", p, e))?;
        }
        Ok(())
    }

    /// Writes `loss.csv` and `loss.svg`.
    pub fn write_log(&self, rows: &[LogRow]) -> Result<()> {
        let write = |path: PathBuf, text: String| {
            crate::files::write_atomic(&path, text.as_bytes())
                .map_err(|e| Error::io("writing", &path, e))
        };
        write(self.csv(), to_csv(rows))?;
        write(self.svg(), to_svg(rows))
    }
}
