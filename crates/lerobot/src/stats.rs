//! Normalisation statistics and the two formulas LeRobot used (`docs/reference/vqbet.md` §2).
//!
//! * 2024 (`lerobot.common.policies.normalize`): min-max `(x - min) / (max - min + 1e-8) * 2 - 1`,
//!   mean-std `(x - mean) / (std + 1e-8)`; the statistics are model buffers
//!   `normalize_inputs.buffer_<key with _>.{min,max,mean,std}` and
//!   `unnormalize_outputs.buffer_action.*` in `model.safetensors`.
//! * 0.4 (`NormalizerProcessorStep`): min-max `2 (x - min) / (max - min) - 1` (the denominator
//!   replaced by eps only when it is 0), the same mean-std; the statistics are in the safetensors file
//!   named by the `state_file` of the `normalizer_processor` step of `policy_preprocessor.json` (and of
//!   the `unnormalizer_processor` step of `policy_postprocessor.json` for the action), keyed
//!   `<feature>.<stat>`.
//!
//! Both unnormalise actions as `(y + 1) / 2 (max - min) + min`.
//!
//! ```
//! use lerobot_vqbet::config::{Layout, NormMode};
//! use lerobot_vqbet::stats::FeatureStats;
//! let s = FeatureStats { mode: NormMode::MinMax, a: vec![0.0], b: vec![10.0], layout: Layout::V04 };
//! let mut x = [7.5f32];
//! s.normalize(&mut x);
//! assert_eq!(x, [0.5]);
//! s.unnormalize(&mut x);
//! assert_eq!(x, [7.5]);
//! ```

use std::path::Path;

use serde_json::Value;

use crate::config::{Config, Layout, NormMode};
use crate::error::{Error, Result};
use crate::weights::Tensors;

/// 2024's epsilon in both formulas, and 0.4's default.
const EPS: f32 = 1e-8;

/// How one feature is (un)normalised: `a, b` are `min, max` (min-max) or `mean, std` (mean-std).
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureStats {
    /// The formula.
    pub mode: NormMode,
    /// `min` or `mean`, one per channel.
    pub a: Vec<f32>,
    /// `max` or `std`, one per channel.
    pub b: Vec<f32>,
    /// Which generation's min-max formula.
    pub layout: Layout,
}

impl FeatureStats {
    /// No normalisation.
    pub fn identity(layout: Layout) -> FeatureStats {
        FeatureStats {
            mode: NormMode::Identity,
            a: Vec::new(),
            b: Vec::new(),
            layout,
        }
    }

    /// Normalises `x` in place; channel `i % channels` for element `i`.
    pub fn normalize(&self, x: &mut [f32]) {
        let n = self.a.len().max(1);
        match self.mode {
            NormMode::Identity => {}
            NormMode::MeanStd => {
                for (i, v) in x.iter_mut().enumerate() {
                    *v = (*v - self.a[i % n]) / (self.b[i % n] + EPS);
                }
            }
            NormMode::MinMax => {
                for (i, v) in x.iter_mut().enumerate() {
                    let (lo, hi) = (self.a[i % n], self.b[i % n]);
                    *v = match self.layout {
                        Layout::Y2024 => (*v - lo) / (hi - lo + EPS) * 2.0 - 1.0,
                        Layout::V04 => {
                            let d = if hi - lo == 0.0 { EPS } else { hi - lo };
                            2.0 * (*v - lo) / d - 1.0
                        }
                    };
                }
            }
        }
    }

    /// Inverse of [`normalize`](Self::normalize) (for actions).
    pub fn unnormalize(&self, x: &mut [f32]) {
        let n = self.a.len().max(1);
        match self.mode {
            NormMode::Identity => {}
            NormMode::MeanStd => {
                for (i, v) in x.iter_mut().enumerate() {
                    *v = *v * self.b[i % n] + self.a[i % n];
                }
            }
            NormMode::MinMax => {
                for (i, v) in x.iter_mut().enumerate() {
                    let (lo, hi) = (self.a[i % n], self.b[i % n]);
                    let d = match self.layout {
                        Layout::V04 if hi - lo == 0.0 => EPS,
                        _ => hi - lo,
                    };
                    *v = (*v + 1.0) / 2.0 * d + lo;
                }
            }
        }
    }
}

/// The statistics of the image, the state and the action.
#[derive(Clone, Debug, PartialEq)]
pub struct Stats {
    /// Image (per colour channel, values in `[0, 1]`).
    pub image: FeatureStats,
    /// `observation.state`.
    pub state: FeatureStats,
    /// `action` (unnormalisation).
    pub action: FeatureStats,
}

/// The names of a statistic pair of a mode.
fn stat_names(mode: NormMode) -> (&'static str, &'static str) {
    match mode {
        NormMode::MeanStd => ("mean", "std"),
        _ => ("min", "max"),
    }
}

/// Takes `<prefix>.<a>` and `<prefix>.<b>` of `channels` values each (image buffers are `[3, 1, 1]`).
fn take_pair(
    t: &mut Tensors,
    prefix: &str,
    mode: NormMode,
    channels: usize,
    image: bool,
    layout: Layout,
) -> Result<FeatureStats> {
    if mode == NormMode::Identity {
        return Ok(FeatureStats::identity(layout));
    }
    let (na, nb) = stat_names(mode);
    let shape: Vec<usize> = if image {
        vec![channels, 1, 1]
    } else {
        vec![channels]
    };
    let a = t.take(&format!("{prefix}.{na}"), &shape)?;
    let b = t.take(&format!("{prefix}.{nb}"), &shape)?;
    Ok(FeatureStats { mode, a, b, layout })
}

impl Stats {
    /// 2024: takes the normalisation buffers out of the model's tensors (and skips the training-only
    /// `normalize_targets` copy of the action's).
    pub fn from_buffers(cfg: &Config, t: &mut Tensors) -> Result<Stats> {
        let l = Layout::Y2024;
        let image_prefix = format!(
            "normalize_inputs.buffer_{}",
            cfg.image_key.replace('.', "_")
        );
        let image = take_pair(t, &image_prefix, cfg.norm[0], 3, true, l)?;
        let state = take_pair(
            t,
            "normalize_inputs.buffer_observation_state",
            cfg.norm[1],
            cfg.state_dim,
            false,
            l,
        )?;
        let action = take_pair(
            t,
            "unnormalize_outputs.buffer_action",
            cfg.norm[2],
            cfg.action_dim,
            false,
            l,
        )?;
        if cfg.norm[2] != NormMode::Identity {
            let (na, nb) = stat_names(cfg.norm[2]);
            t.skip(
                &format!("normalize_targets.buffer_action.{na}"),
                &[cfg.action_dim],
            )?;
            t.skip(
                &format!("normalize_targets.buffer_action.{nb}"),
                &[cfg.action_dim],
            )?;
        }
        Ok(Stats {
            image,
            state,
            action,
        })
    }

    /// 0.4: reads the processor files of `dir`.
    pub fn from_processors(cfg: &Config, dir: &Path) -> Result<Stats> {
        let l = Layout::V04;
        let needs_pre = cfg.norm[0] != NormMode::Identity || cfg.norm[1] != NormMode::Identity;
        let mut pre = if needs_pre {
            Some(processor_state(
                dir,
                "policy_preprocessor.json",
                "normalizer_processor",
            )?)
        } else {
            None
        };
        let image = match &mut pre {
            Some(t) => take_pair(t, &cfg.image_key, cfg.norm[0], 3, true, l)?,
            None => FeatureStats::identity(l),
        };
        let state = match &mut pre {
            Some(t) => take_pair(t, "observation.state", cfg.norm[1], cfg.state_dim, false, l)?,
            None => FeatureStats::identity(l),
        };
        let action = if cfg.norm[2] == NormMode::Identity {
            FeatureStats::identity(l)
        } else {
            let mut post =
                processor_state(dir, "policy_postprocessor.json", "unnormalizer_processor")?;
            take_pair(&mut post, "action", cfg.norm[2], cfg.action_dim, false, l)?
        };
        // The processors also hold the dataset's other statistics (counts, quantiles, other
        // features): they are not part of the model, so nothing is rejected there.
        Ok(Stats {
            image,
            state,
            action,
        })
    }
}

/// The state tensors of the step `registry` of the processor `file` in `dir`.
fn processor_state(dir: &Path, file: &str, registry: &str) -> Result<Tensors> {
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| Error::Json {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let steps = v
        .get("steps")
        .and_then(Value::as_array)
        .ok_or_else(|| Error::config(&path, "steps", "missing or not a list"))?;
    let step = steps
        .iter()
        .find(|s| s.get("registry_name").and_then(Value::as_str) == Some(registry))
        .ok_or_else(|| Error::config(&path, "steps", format!("no `{registry}` step")))?;
    if let Some(eps) = step.pointer("/config/eps").and_then(Value::as_f64)
        && (eps as f32) != EPS
    {
        return Err(Error::config(
            &path,
            "steps.config.eps",
            format!("{eps}: only 1e-8 is supported"),
        ));
    }
    let state = step
        .get("state_file")
        .and_then(Value::as_str)
        .ok_or_else(|| {
            Error::config(
                &path,
                "steps.state_file",
                format!("the `{registry}` step has no statistics file"),
            )
        })?;
    if state.contains('/') || state.contains('\\') {
        return Err(Error::config(
            &path,
            "steps.state_file",
            "must be a file name in the folder",
        ));
    }
    Tensors::read(&dir.join(state))
}
