//! Checkpoints as safetensors files: PyTorch tensor layout and names, configuration as JSON metadata.
//!
//! A checkpoint holds the whole model: VQ-VAE (`vqvae.encoder.*`, `vqvae.decoder.*`), codebooks and
//! their EMA statistics (`vqvae.rvq.{g}.embed` `[C, D]`, `.cluster_size` `[C]`, `.embed_avg`), GPT
//! (`gpt.*`, nanoGPT names), heads (`bin_head.*`, `offset_head.*`) and the observation statistics
//! (`stats.obs_min`, `stats.obs_max`). Linear weights are `[out, in]` as in PyTorch, all tensors
//! `F32`, so `safetensors.torch.load_file` reads them directly. Training checkpoints add the Adam
//! moments of the phase being trained (`optim.m.<name>`, `optim.v.<name>`).
//!
//! Metadata: `format` ([`FORMAT`]), `config` (the [`Params`] as JSON), `kind` (`model` or `train`),
//! and for training checkpoints `phase`, `step`, `adam_t`, `data_fingerprint`.
//!
//! Loading is strict: the file must parse, carry the format tag and a valid config, and contain
//! exactly the tensors that config implies, with the right dtype and shape and finite values;
//! anything else is an [`Error::Checkpoint`] naming the file and the problem.

use crate::config::{OBS_DIM, Params};
use crate::data::ObsStats;
use crate::error::{Error, Result};
use crate::model::VqBet;
use crate::optim::Adam;
use crate::params::{ParamLayout, TensorSpec};
use safetensors::{Dtype, SafeTensors};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Value of the `format` metadata key.
pub const FORMAT: &str = "vqbet-checkpoint-v1";

/// Optimiser state of an interrupted phase.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainState {
    /// 1 (RVQ) or 2 (GPT + heads).
    pub phase: u8,
    /// Completed optimiser steps of that phase.
    pub step: usize,
    /// Adam moments of the phase's parameters (`m`, `v`, `t`; hyper-parameters come from the config).
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
    /// Adam step counter.
    pub t: u64,
    /// [`Demonstrations::fingerprint`](crate::data::Demonstrations::fingerprint) of the training data.
    pub data_fingerprint: u64,
}

impl TrainState {
    /// Captures the state of `adam` after `step` steps of `phase`.
    pub fn from_adam(phase: u8, step: usize, adam: &Adam<f32>, data_fingerprint: u64) -> Self {
        TrainState {
            phase,
            step,
            m: adam.m.clone(),
            v: adam.v.clone(),
            t: adam.t,
            data_fingerprint,
        }
    }
}

/// A loaded checkpoint.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// The model.
    pub model: VqBet<f32>,
    /// Optimiser state, for training checkpoints.
    pub train: Option<TrainState>,
    /// All metadata entries.
    pub metadata: HashMap<String, String>,
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn phase_layout(model: &VqBet<f32>, phase: u8) -> &ParamLayout {
    if phase == 1 {
        &model.vqvae.arch.layout
    } else {
        &model.prior.layout
    }
}

/// Every tensor of `model` (and `train`) as `(name, shape, data)`, in a fixed order.
fn tensors(model: &VqBet<f32>, train: Option<&TrainState>) -> Vec<(String, Vec<usize>, Vec<f32>)> {
    let mut out = Vec::new();
    let mut push_layout = |layout: &ParamLayout, flat: &[f32], prefix: &str| {
        for s in layout.specs() {
            out.push((
                format!("{prefix}{}", s.name),
                s.shape.clone(),
                ParamLayout::export(s, flat),
            ));
        }
    };
    push_layout(&model.vqvae.arch.layout, &model.vqvae.params, "");
    push_layout(&model.prior.layout, &model.prior_params, "");
    if let Some(t) = train {
        let layout = phase_layout(model, t.phase);
        push_layout(layout, &t.m, "optim.m.");
        push_layout(layout, &t.v, "optim.v.");
    }
    let r = &model.vqvae.rvq;
    let (c, d) = (r.codes, r.dim);
    for g in 0..r.layers {
        out.push((
            format!("vqvae.rvq.{g}.embed"),
            vec![c, d],
            r.embed[g * c * d..(g + 1) * c * d].to_vec(),
        ));
        out.push((
            format!("vqvae.rvq.{g}.cluster_size"),
            vec![c],
            r.cluster_size[g * c..(g + 1) * c].to_vec(),
        ));
        out.push((
            format!("vqvae.rvq.{g}.embed_avg"),
            vec![c, d],
            r.embed_avg[g * c * d..(g + 1) * c * d].to_vec(),
        ));
    }
    out.push((
        "stats.obs_min".into(),
        vec![OBS_DIM],
        model.stats.min.to_vec(),
    ));
    out.push((
        "stats.obs_max".into(),
        vec![OBS_DIM],
        model.stats.max.to_vec(),
    ));
    out
}

/// Serialises `model` (and optionally its training state) to safetensors bytes.
///
/// The header is written here rather than by `safetensors::serialize`, whose metadata map has a random
/// iteration order: with sorted keys the same model always gives the same bytes (a determinism test
/// compares checkpoint files of runs with 1 and 2 threads).
pub fn to_bytes(
    model: &VqBet<f32>,
    train: Option<&TrainState>,
    extra: &[(&str, String)],
) -> Vec<u8> {
    let mut ts = tensors(model, train);
    ts.sort_by(|a, b| a.0.cmp(&b.0));
    let mut meta = BTreeMap::new();
    meta.insert("format".to_string(), FORMAT.to_string());
    meta.insert(
        "config".to_string(),
        serde_json::to_string(model.cfg.params()).expect("config serialises"),
    );
    meta.insert(
        "producer".to_string(),
        format!("vqbet {}", env!("CARGO_PKG_VERSION")),
    );
    meta.insert(
        "kind".to_string(),
        if train.is_some() { "train" } else { "model" }.to_string(),
    );
    if let Some(t) = train {
        meta.insert("phase".into(), t.phase.to_string());
        meta.insert("step".into(), t.step.to_string());
        meta.insert("adam_t".into(), t.t.to_string());
        meta.insert(
            "data_fingerprint".into(),
            format!("{:016x}", t.data_fingerprint),
        );
    }
    for (k, v) in extra {
        meta.insert(k.to_string(), v.clone());
    }
    let js = |s: &str| serde_json::to_string(s).expect("strings serialise");
    let mut header = String::from("{\"__metadata__\":{");
    for (i, (k, v)) in meta.iter().enumerate() {
        if i > 0 {
            header.push(',');
        }
        header.push_str(&format!("{}:{}", js(k), js(v)));
    }
    header.push('}');
    let mut offset = 0usize;
    for (name, shape, data) in &ts {
        let shape: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
        let end = offset + 4 * data.len();
        header.push_str(&format!(
            ",{}:{{\"dtype\":\"F32\",\"shape\":[{}],\"data_offsets\":[{offset},{end}]}}",
            js(name),
            shape.join(",")
        ));
        offset = end;
    }
    header.push('}');
    // The header is padded with spaces to a multiple of 8 bytes (safetensors format).
    while header.len() % 8 != 0 {
        header.push(' ');
    }
    let mut out = Vec::with_capacity(8 + header.len() + offset);
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for (_, _, data) in &ts {
        out.extend_from_slice(&le_bytes(data));
    }
    out
}

/// Saves a checkpoint atomically.
pub fn save(
    path: &Path,
    model: &VqBet<f32>,
    train: Option<&TrainState>,
    extra: &[(&str, String)],
) -> Result<()> {
    crate::files::write_atomic(path, &to_bytes(model, train, extra))
        .map_err(|e| Error::io("writing", path, e))
}

/// Loads and validates a checkpoint file.
pub fn load(path: &Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
    from_bytes(&bytes, path)
}

/// Refuses a configuration whose model the file cannot hold, before the model is allocated: every
/// tensor of the model is stored in the file, so every width is at most the file's floats, the layer
/// count at most its tensors, and the parameters at most its floats (the metadata alone would
/// otherwise size the allocation).
fn fits_in_file(
    cfg: &crate::ValidConfig,
    bytes: usize,
    tensors: usize,
) -> std::result::Result<(), String> {
    let floats = (bytes / 4) as u64;
    let too_big = |what: &str, n: u64| {
        format!("config metadata implies {what} {n}, more than the file's {bytes} bytes can hold")
    };
    // The architecture's integers, wherever they sit in the sections that shape tensors.
    let value = serde_json::to_value(cfg.params()).map_err(|e| e.to_string())?;
    for section in ["data", "vqvae", "gpt", "heads"] {
        let mut stack = vec![&value[section]];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Number(n) if n.as_u64().is_some_and(|n| n > floats) => {
                    return Err(too_big(
                        &format!("a {section} size of"),
                        n.as_u64().unwrap_or(0),
                    ));
                }
                serde_json::Value::Array(items) => stack.extend(items),
                serde_json::Value::Object(map) => stack.extend(map.values()),
                _ => {}
            }
        }
    }
    if cfg.gpt.n_layer > tensors {
        return Err(too_big("transformer layers:", cfg.gpt.n_layer as u64));
    }
    let v = &cfg.vqvae;
    let rvq = (v.layers as u64)
        .saturating_mul(v.codes as u64)
        .saturating_mul(v.latent_dim as u64 + 1);
    let layouts = crate::vqvae::VqVaeArch::new(cfg).layout.len() as u64
        + crate::model::PriorArch::new(cfg).layout.len() as u64;
    let total = rvq.saturating_add(layouts);
    if total > floats {
        return Err(too_big("a parameter count of", total));
    }
    Ok(())
}

/// Parses checkpoint bytes; `path` is only used in error messages.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Checkpoint> {
    let err = |m: String| Error::ckpt(path, m);
    let st = SafeTensors::deserialize(bytes).map_err(|e| {
        err(format!(
            "not a valid safetensors file (corrupt or truncated?): {e}"
        ))
    })?;
    let (_, header) =
        SafeTensors::read_metadata(bytes).map_err(|e| err(format!("unreadable header: {e}")))?;
    let metadata = header.metadata().clone().unwrap_or_default();
    match metadata.get("format") {
        Some(f) if f == FORMAT => {}
        Some(f) => {
            return Err(err(format!(
                "unsupported format `{f}` (expected `{FORMAT}`)"
            )));
        }
        None => return Err(err("no `format` metadata: not a vqbet checkpoint".into())),
    }
    let cfg_json = metadata
        .get("config")
        .ok_or_else(|| err("no `config` metadata".into()))?;
    let params: Params = serde_json::from_str(cfg_json)
        .map_err(|e| err(format!("config metadata does not parse: {e}")))?;
    let cfg = params
        .check()
        .map_err(|e| err(format!("config metadata is invalid: {e}")))?;
    let stats0 = ObsStats {
        min: [0.0; OBS_DIM],
        max: [1.0; OBS_DIM],
    };
    fits_in_file(&cfg, bytes.len(), st.names().len()).map_err(err)?;
    let mut model = VqBet::<f32>::random(&cfg, stats0, 0);
    let train = match metadata.get("kind").map(String::as_str) {
        Some("model") => None,
        Some("train") => {
            let get = |k: &str| -> Result<&String> {
                metadata
                    .get(k)
                    .ok_or_else(|| err(format!("training checkpoint without `{k}` metadata")))
            };
            let phase: u8 = get("phase")?
                .parse()
                .map_err(|_| err("bad `phase` metadata".into()))?;
            if phase != 1 && phase != 2 {
                return Err(err(format!("`phase` metadata is {phase}, expected 1 or 2")));
            }
            let n = phase_layout(&model, phase).len();
            Some(TrainState {
                phase,
                step: get("step")?
                    .parse()
                    .map_err(|_| err("bad `step` metadata".into()))?,
                t: get("adam_t")?
                    .parse()
                    .map_err(|_| err("bad `adam_t` metadata".into()))?,
                data_fingerprint: u64::from_str_radix(get("data_fingerprint")?, 16)
                    .map_err(|_| err("bad `data_fingerprint` metadata".into()))?,
                m: vec![0.0; n],
                v: vec![0.0; n],
            })
        }
        other => {
            return Err(err(format!(
                "`kind` metadata is {other:?}, expected \"model\" or \"train\""
            )));
        }
    };
    // Every expected tensor, with its destination.
    let expected = tensors(&model, train.as_ref());
    let names: std::collections::HashSet<&str> =
        expected.iter().map(|(n, _, _)| n.as_str()).collect();
    let mut unexpected: Vec<String> = st
        .names()
        .into_iter()
        .filter(|n| !names.contains(n))
        .map(String::from)
        .collect();
    if !unexpected.is_empty() {
        unexpected.sort();
        return Err(err(format!(
            "unexpected tensors for this config: {}",
            unexpected.join(", ")
        )));
    }
    let read = |name: &str, shape: &[usize]| -> Result<Vec<f32>> {
        let t = st
            .tensor(name)
            .map_err(|_| err(format!("missing tensor `{name}`")))?;
        if t.dtype() != Dtype::F32 {
            return Err(err(format!(
                "tensor `{name}` has dtype {:?}, expected F32",
                t.dtype()
            )));
        }
        if t.shape() != shape {
            return Err(err(format!(
                "tensor `{name}` has shape {:?}, the config implies {:?}",
                t.shape(),
                shape
            )));
        }
        let v: Vec<f32> = t
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if v.iter().any(|x| !x.is_finite()) {
            return Err(err(format!("tensor `{name}` contains non-finite values")));
        }
        Ok(v)
    };
    let fill = |layout: &ParamLayout, flat: &mut [f32], prefix: &str| -> Result<()> {
        for s in layout.specs() {
            let s: &TensorSpec = s;
            let v = read(&format!("{prefix}{}", s.name), &s.shape)?;
            ParamLayout::import(s, &v, flat);
        }
        Ok(())
    };
    let vq_layout = model.vqvae.arch.layout.clone();
    fill(&vq_layout, &mut model.vqvae.params, "")?;
    let prior_layout = model.prior.layout.clone();
    fill(&prior_layout, &mut model.prior_params, "")?;
    let mut train = train;
    if let Some(t) = train.as_mut() {
        let layout = if t.phase == 1 {
            &vq_layout
        } else {
            &prior_layout
        };
        fill(layout, &mut t.m, "optim.m.")?;
        fill(layout, &mut t.v, "optim.v.")?;
    }
    let r = &mut model.vqvae.rvq;
    let (c, d) = (r.codes, r.dim);
    for g in 0..r.layers {
        r.embed[g * c * d..(g + 1) * c * d]
            .copy_from_slice(&read(&format!("vqvae.rvq.{g}.embed"), &[c, d])?);
        r.cluster_size[g * c..(g + 1) * c]
            .copy_from_slice(&read(&format!("vqvae.rvq.{g}.cluster_size"), &[c])?);
        r.embed_avg[g * c * d..(g + 1) * c * d]
            .copy_from_slice(&read(&format!("vqvae.rvq.{g}.embed_avg"), &[c, d])?);
    }
    let min = read("stats.obs_min", &[OBS_DIM])?;
    let max = read("stats.obs_max", &[OBS_DIM])?;
    model.stats.min.copy_from_slice(&min);
    model.stats.max.copy_from_slice(&max);
    Ok(Checkpoint {
        model,
        train,
        metadata,
    })
}
