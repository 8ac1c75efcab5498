//! A LeRobot VQ-BeT `config.json`, in either of its two layouts, checked once into a [`Config`].
//!
//! * **2024** (the hub checkpoint `lerobot/vqbet_pusht`, trained with LeRobot at `3c0a209`, and
//!   bid_lerobot's fork): `input_shapes` / `output_shapes` and per-key
//!   `input_normalization_modes` / `output_normalization_modes` (`"mean_std"`, `"min_max"`); the
//!   statistics sit in the model's buffers.
//! * **0.4** (LeRobot 0.4.x): `"type": "vqbet"`, `input_features` / `output_features` with feature
//!   types and a `normalization_mapping` per type (`"MEAN_STD"`, `"MIN_MAX"`, `"IDENTITY"`); the
//!   statistics sit in the processor files (`docs/reference/vqbet.md` §2.1).
//!
//! Fields that only matter for training are ignored; every field that shapes inference is read, and a
//! value this implementation does not support (another backbone, `sequentially_select`, a third
//! input...) is an error naming the field.
//!
//! ```
//! use lerobot_vqbet::config::{Config, Layout};
//! let cfg = Config::pusht(Layout::V04);
//! let json = cfg.to_json();
//! let back = Config::parse(&json, std::path::Path::new("config.json")).unwrap();
//! assert_eq!(back, cfg);
//! assert_eq!(back.tokens(), 5 * 3 + 2);
//! ```

use std::path::Path;

use serde_json::{Value, json};

use crate::error::{Error, Result};

/// Which LeRobot generation wrote the folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Mid-2024 (`lerobot.common.policies`, normalisation buffers in `model.safetensors`).
    Y2024,
    /// LeRobot 0.4.x (statistics in `policy_preprocessor*` / `policy_postprocessor*` files).
    V04,
}

/// How a feature is normalised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormMode {
    /// Unchanged.
    Identity,
    /// `(x - mean) / (std + 1e-8)`.
    MeanStd,
    /// To `[-1, 1]` with the feature's min and max.
    MinMax,
}

/// The inference-relevant part of a VQ-BeT configuration, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The folder's layout.
    pub layout: Layout,
    /// Observation window (`n_obs_steps`).
    pub n_obs_steps: usize,
    /// Action-query tokens after the last observation (`n_action_pred_token`).
    pub n_action_pred_token: usize,
    /// Actions per chunk (`action_chunk_size`).
    pub action_chunk_size: usize,
    /// Name of the image feature (`observation.image`).
    pub image_key: String,
    /// Image height and width (3 channels).
    pub image_hw: (usize, usize),
    /// Width of `observation.state`.
    pub state_dim: usize,
    /// Width of `action`.
    pub action_dim: usize,
    /// Centre crop at evaluation (`crop_shape`).
    pub crop: Option<(usize, usize)>,
    /// GroupNorm instead of BatchNorm in the backbone.
    pub use_group_norm: bool,
    /// Spatial-softmax keypoints.
    pub keypoints: usize,
    /// Codes per residual layer.
    pub vqvae_n_embed: usize,
    /// Codebook width.
    pub vqvae_embedding_dim: usize,
    /// Hidden width of the VQ-VAE encoder and decoder.
    pub vqvae_enc_hidden_dim: usize,
    /// Positions of the GPT's embedding.
    pub gpt_block_size: usize,
    /// Token width.
    pub gpt_input_dim: usize,
    /// GPT output width (input of the heads).
    pub gpt_output_dim: usize,
    /// Transformer blocks.
    pub gpt_n_layer: usize,
    /// Attention heads.
    pub gpt_n_head: usize,
    /// Residual-stream width.
    pub gpt_hidden_dim: usize,
    /// Code-sampling temperature of the checkpoint (`bet_softmax_temperature`).
    pub temperature: f32,
    /// Normalisation of the image, the state and the action.
    pub norm: [NormMode; 3],
}

/// Residual VQ layers (fixed in LeRobot).
pub const RVQ_LAYERS: usize = 2;

impl Config {
    /// LeRobot's Push-T VQ-BeT as the hub checkpoint's era configured it (`docs/reference/vqbet.md`
    /// §2): GroupNorm, 7 action-query tokens... in the given layout (0.4 maps the image to
    /// `MEAN_STD`, as LeRobot's migration of old checkpoints does).
    pub fn pusht(layout: Layout) -> Config {
        Config {
            layout,
            n_obs_steps: 5,
            n_action_pred_token: 3,
            action_chunk_size: 5,
            image_key: "observation.image".into(),
            image_hw: (96, 96),
            state_dim: 2,
            action_dim: 2,
            crop: Some((84, 84)),
            use_group_norm: true,
            keypoints: 32,
            vqvae_n_embed: 16,
            vqvae_embedding_dim: 256,
            vqvae_enc_hidden_dim: 128,
            gpt_block_size: 500,
            gpt_input_dim: 512,
            gpt_output_dim: 512,
            gpt_n_layer: 8,
            gpt_n_head: 8,
            gpt_hidden_dim: 512,
            temperature: 0.1,
            norm: [NormMode::MeanStd, NormMode::MinMax, NormMode::MinMax],
        }
    }

    /// Tokens of a full GPT input: `[image, state, A_Q]` per observation step, then
    /// `n_action_pred_token - 1` more action queries.
    pub fn tokens(&self) -> usize {
        3 * self.n_obs_steps + self.n_action_pred_token - 1
    }

    /// Position of the action query of observation step `t` (LeRobot's `historical_act_pred_index`).
    pub fn query_position(&self, t: usize) -> usize {
        3 * t + 2
    }

    /// Side of the backbone's input after the crop.
    pub fn backbone_hw(&self) -> (usize, usize) {
        self.crop.unwrap_or(self.image_hw)
    }

    /// Parses and checks `config.json`; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Config> {
        let v: Value = serde_json::from_str(text).map_err(|e| Error::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let r = Reader { v: &v, path };
        if let Some(t) = v.get("type")
            && t.as_str() != Some("vqbet")
        {
            return Err(Error::config(
                path,
                "type",
                format!("{t}: not a VQ-BeT policy"),
            ));
        }
        let layout = if v.get("input_features").is_some() {
            Layout::V04
        } else if v.get("input_shapes").is_some() {
            Layout::Y2024
        } else {
            return Err(Error::config(
                path,
                "input_features",
                "missing (neither a LeRobot 0.4 nor a 2024 VQ-BeT config: no `input_shapes` either)",
            ));
        };
        let backbone = r.str("vision_backbone")?;
        if backbone != "resnet18" {
            return Err(Error::config(
                path,
                "vision_backbone",
                format!("{backbone:?}: only \"resnet18\" is supported"),
            ));
        }
        if r.bool("sequentially_select")? {
            return Err(Error::config(
                path,
                "sequentially_select",
                "true is not supported (LeRobot's default is false)",
            ));
        }
        let (inputs, outputs) = match layout {
            Layout::Y2024 => ("input_shapes", "output_shapes"),
            Layout::V04 => ("input_features", "output_features"),
        };
        let features = r.shapes(inputs, layout)?;
        let out_features = r.shapes(outputs, layout)?;
        let images: Vec<_> = features
            .iter()
            .filter(|(k, _)| k.starts_with("observation.image"))
            .collect();
        if images.len() != 1 {
            return Err(Error::config(
                path,
                inputs,
                format!("{} image features: exactly one is supported", images.len()),
            ));
        }
        let (image_key, image_shape) = images[0].clone();
        if image_shape.len() != 3 || image_shape[0] != 3 {
            return Err(Error::config(
                path,
                &format!("{inputs}.{image_key}"),
                format!("shape {image_shape:?}: expected [3, H, W]"),
            ));
        }
        let state = features
            .iter()
            .find(|(k, _)| k == "observation.state")
            .ok_or_else(|| Error::config(path, inputs, "no `observation.state`"))?;
        if features.len() != 2 {
            return Err(Error::config(
                path,
                inputs,
                "only one image and `observation.state` are supported as inputs",
            ));
        }
        let action = out_features
            .iter()
            .find(|(k, _)| k == "action")
            .ok_or_else(|| Error::config(path, outputs, "no `action`"))?;
        if state.1.len() != 1 || action.1.len() != 1 {
            return Err(Error::config(
                path,
                inputs,
                "state and action must be vectors",
            ));
        }
        let crop = match v.get("crop_shape") {
            None | Some(Value::Null) => None,
            Some(c) => {
                let c: Vec<usize> = c
                    .as_array()
                    .filter(|a| a.len() == 2)
                    .and_then(|a| a.iter().map(|x| x.as_u64().map(|x| x as usize)).collect())
                    .ok_or_else(|| Error::config(path, "crop_shape", "expected [H, W] or null"))?;
                if c[0] == 0 || c[1] == 0 || c[0] > image_shape[1] || c[1] > image_shape[2] {
                    return Err(Error::config(
                        path,
                        "crop_shape",
                        format!("{c:?} does not fit the image {image_shape:?}"),
                    ));
                }
                Some((c[0], c[1]))
            }
        };
        let norm = r.norm_modes(layout, &image_key)?;
        let cfg = Config {
            layout,
            n_obs_steps: r.usize("n_obs_steps")?,
            n_action_pred_token: r.usize("n_action_pred_token")?,
            action_chunk_size: r.usize("action_chunk_size")?,
            image_key,
            image_hw: (image_shape[1], image_shape[2]),
            state_dim: state.1[0],
            action_dim: action.1[0],
            crop,
            use_group_norm: r.bool("use_group_norm")?,
            keypoints: r.usize("spatial_softmax_num_keypoints")?,
            vqvae_n_embed: r.usize("vqvae_n_embed")?,
            vqvae_embedding_dim: r.usize("vqvae_embedding_dim")?,
            vqvae_enc_hidden_dim: r.usize("vqvae_enc_hidden_dim")?,
            gpt_block_size: r.usize("gpt_block_size")?,
            gpt_input_dim: r.usize("gpt_input_dim")?,
            gpt_output_dim: r.usize("gpt_output_dim")?,
            gpt_n_layer: r.usize("gpt_n_layer")?,
            gpt_n_head: r.usize("gpt_n_head")?,
            gpt_hidden_dim: r.usize("gpt_hidden_dim")?,
            temperature: r.f64("bet_softmax_temperature")? as f32,
            norm,
        };
        cfg.check(path)?;
        Ok(cfg)
    }

    /// Cross-field checks.
    fn check(&self, path: &Path) -> Result<()> {
        if !self.gpt_hidden_dim.is_multiple_of(self.gpt_n_head) {
            return Err(Error::config(
                path,
                "gpt_n_head",
                format!(
                    "{} does not divide gpt_hidden_dim {}",
                    self.gpt_n_head, self.gpt_hidden_dim
                ),
            ));
        }
        if self.tokens() > self.gpt_block_size {
            return Err(Error::config(
                path,
                "gpt_block_size",
                format!(
                    "{} < the {} input tokens",
                    self.gpt_block_size,
                    self.tokens()
                ),
            ));
        }
        if !(self.temperature > 0.0 && self.temperature.is_finite()) {
            return Err(Error::config(
                path,
                "bet_softmax_temperature",
                "must be positive",
            ));
        }
        let (h, w) = self.backbone_hw();
        if h < 32 || w < 32 {
            return Err(Error::config(
                path,
                "crop_shape",
                "the backbone needs at least 32 x 32 pixels",
            ));
        }
        Ok(())
    }

    /// The configuration as its layout's `config.json` writes it (the fields this crate reads, plus
    /// LeRobot's defaults for the others where its loader requires them).
    pub fn to_json(&self) -> String {
        let (c, h, w) = (3, self.image_hw.0, self.image_hw.1);
        let mut v = json!({
            "n_obs_steps": self.n_obs_steps,
            "n_action_pred_token": self.n_action_pred_token,
            "action_chunk_size": self.action_chunk_size,
            "vision_backbone": "resnet18",
            "crop_shape": self.crop.map(|(a, b)| vec![a, b]),
            "crop_is_random": true,
            "pretrained_backbone_weights": null,
            "use_group_norm": self.use_group_norm,
            "spatial_softmax_num_keypoints": self.keypoints,
            "n_vqvae_training_steps": 20000,
            "vqvae_n_embed": self.vqvae_n_embed,
            "vqvae_embedding_dim": self.vqvae_embedding_dim,
            "vqvae_enc_hidden_dim": self.vqvae_enc_hidden_dim,
            "gpt_block_size": self.gpt_block_size,
            "gpt_input_dim": self.gpt_input_dim,
            "gpt_output_dim": self.gpt_output_dim,
            "gpt_n_layer": self.gpt_n_layer,
            "gpt_n_head": self.gpt_n_head,
            "gpt_hidden_dim": self.gpt_hidden_dim,
            "dropout": 0.1,
            "offset_loss_weight": 10000.0,
            "primary_code_loss_weight": 5.0,
            "secondary_code_loss_weight": 0.5,
            "bet_softmax_temperature": self.temperature,
            "sequentially_select": false,
        });
        let m = v.as_object_mut().expect("an object");
        let mode = |n: NormMode, upper: bool| {
            let s = match n {
                NormMode::Identity => "identity",
                NormMode::MeanStd => "mean_std",
                NormMode::MinMax => "min_max",
            };
            if upper {
                s.to_ascii_uppercase()
            } else {
                s.to_string()
            }
        };
        match self.layout {
            Layout::Y2024 => {
                m.insert(
                    "input_shapes".into(),
                    json!({ &self.image_key: [c, h, w], "observation.state": [self.state_dim] }),
                );
                m.insert(
                    "output_shapes".into(),
                    json!({ "action": [self.action_dim] }),
                );
                m.insert("input_normalization_modes".into(), json!({ &self.image_key: mode(self.norm[0], false), "observation.state": mode(self.norm[1], false) }));
                m.insert(
                    "output_normalization_modes".into(),
                    json!({ "action": mode(self.norm[2], false) }),
                );
                m.insert("mlp_hidden_dim".into(), json!(1024));
            }
            Layout::V04 => {
                m.insert("type".into(), json!("vqbet"));
                m.insert(
                    "input_features".into(),
                    json!({
                        &self.image_key: {"type": "VISUAL", "shape": [c, h, w]},
                        "observation.state": {"type": "STATE", "shape": [self.state_dim]},
                    }),
                );
                m.insert(
                    "output_features".into(),
                    json!({ "action": {"type": "ACTION", "shape": [self.action_dim]} }),
                );
                m.insert("normalization_mapping".into(), json!({
                    "VISUAL": mode(self.norm[0], true), "STATE": mode(self.norm[1], true), "ACTION": mode(self.norm[2], true),
                }));
                m.insert("device".into(), json!("cpu"));
                m.insert("use_amp".into(), json!(false));
            }
        }
        serde_json::to_string_pretty(&v).expect("serialisable")
    }
}

/// Typed field access with errors naming the field.
struct Reader<'a> {
    v: &'a Value,
    path: &'a Path,
}

impl Reader<'_> {
    fn get(&self, field: &str) -> Result<&Value> {
        self.v
            .get(field)
            .ok_or_else(|| Error::config(self.path, field, "missing"))
    }

    fn usize(&self, field: &str) -> Result<usize> {
        match self.get(field)?.as_u64() {
            Some(n) if n > 0 && n < 1 << 20 => Ok(n as usize),
            _ => Err(Error::config(
                self.path,
                field,
                format!("{}: expected a positive integer", self.get(field)?),
            )),
        }
    }

    fn f64(&self, field: &str) -> Result<f64> {
        self.get(field)?
            .as_f64()
            .ok_or_else(|| Error::config(self.path, field, "expected a number"))
    }

    fn bool(&self, field: &str) -> Result<bool> {
        self.get(field)?
            .as_bool()
            .ok_or_else(|| Error::config(self.path, field, "expected true or false"))
    }

    fn str(&self, field: &str) -> Result<&str> {
        self.get(field)?
            .as_str()
            .ok_or_else(|| Error::config(self.path, field, "expected a string"))
    }

    /// `{key: [dims]}` (2024) or `{key: {"type": .., "shape": [dims]}}` (0.4), in file order.
    fn shapes(&self, field: &str, layout: Layout) -> Result<Vec<(String, Vec<usize>)>> {
        let obj = self
            .get(field)?
            .as_object()
            .ok_or_else(|| Error::config(self.path, field, "expected an object"))?;
        obj.iter()
            .map(|(k, s)| {
                let dims = match layout {
                    Layout::Y2024 => Some(s),
                    Layout::V04 => s.get("shape"),
                };
                let dims: Option<Vec<usize>> = dims
                    .and_then(Value::as_array)
                    .and_then(|a| a.iter().map(|d| d.as_u64().map(|d| d as usize)).collect());
                match dims {
                    Some(d) if !d.is_empty() && d.iter().all(|&x| x > 0) => Ok((k.clone(), d)),
                    _ => Err(Error::config(
                        self.path,
                        &format!("{field}.{k}"),
                        "expected a shape of positive integers",
                    )),
                }
            })
            .collect()
    }

    /// Image, state and action normalisation modes.
    fn norm_modes(&self, layout: Layout, image_key: &str) -> Result<[NormMode; 3]> {
        let parse = |field: String, s: Option<&Value>| -> Result<NormMode> {
            match s
                .and_then(Value::as_str)
                .map(str::to_ascii_lowercase)
                .as_deref()
            {
                None => Ok(NormMode::Identity),
                Some("identity") => Ok(NormMode::Identity),
                Some("mean_std") => Ok(NormMode::MeanStd),
                Some("min_max") => Ok(NormMode::MinMax),
                Some(other) => Err(Error::config(
                    self.path,
                    &field,
                    format!("{other:?}: only IDENTITY, MEAN_STD and MIN_MAX are supported"),
                )),
            }
        };
        match layout {
            Layout::Y2024 => {
                let i = self.get("input_normalization_modes")?;
                let o = self.get("output_normalization_modes")?;
                Ok([
                    parse(
                        format!("input_normalization_modes.{image_key}"),
                        i.get(image_key),
                    )?,
                    parse(
                        "input_normalization_modes.observation.state".into(),
                        i.get("observation.state"),
                    )?,
                    parse("output_normalization_modes.action".into(), o.get("action"))?,
                ])
            }
            Layout::V04 => {
                let m = self.get("normalization_mapping")?;
                Ok([
                    parse("normalization_mapping.VISUAL".into(), m.get("VISUAL"))?,
                    parse("normalization_mapping.STATE".into(), m.get("STATE"))?,
                    parse("normalization_mapping.ACTION".into(), m.get("ACTION"))?,
                ])
            }
        }
    }
}
