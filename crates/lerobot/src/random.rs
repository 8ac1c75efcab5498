//! Seeded random checkpoint folders with every tensor LeRobot's `VQBeTPolicy.state_dict()` holds,
//! under its names and shapes, for parity runs against LeRobot (which loads them with
//! `load_state_dict(strict=True)`), tests and benchmarks.
//!
//! Values follow torch's default scales (uniform `±1/sqrt(fan_in)` for linear and convolution
//! layers); the normalisation layers get random affine parameters and running statistics so that
//! parity covers them too. The statistics are the hub checkpoint's (`docs/reference/vqbet.md` §2).
//!
//! ```
//! use lerobot_vqbet::config::{Config, Layout};
//! use lerobot_vqbet::random::random_tensors;
//! let mut cfg = Config::pusht(Layout::V04);
//! cfg.gpt_n_layer = 1;
//! let t = random_tensors(&cfg, 7);
//! assert!(t.iter().any(|(name, ..)| name == "vqbet.policy.lm_head.weight"));
//! ```

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::Dtype;
use safetensors::tensor::TensorView;
use serde_json::json;

use crate::config::{Config, Layout, NormMode, RVQ_LAYERS};
use crate::error::{Error, Result};
use crate::model::{CONFIG_FILE, WEIGHTS_FILE};
use crate::resnet::{CHANNELS, ResNet18};

/// One tensor: name, type, shape, little-endian bytes.
pub type RawTensor = (String, Dtype, Vec<usize>, Vec<u8>);

/// The hub checkpoint's statistics: state min/max, action min/max (pixels).
pub const PUSHT_STATE: ([f32; 2], [f32; 2]) = ([13.456424, 32.938293], [496.14618, 510.9579]);
/// See [`PUSHT_STATE`].
pub const PUSHT_ACTION: ([f32; 2], [f32; 2]) = ([12.0, 25.0], [511.0, 511.0]);

struct Gen {
    rng: ChaCha8Rng,
    out: Vec<RawTensor>,
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Gen {
    fn push(&mut self, name: String, shape: &[usize], v: Vec<f32>) {
        self.out
            .push((name, Dtype::F32, shape.to_vec(), f32_bytes(&v)));
    }

    /// Uniform in `center ± half`.
    fn uniform(&mut self, name: String, shape: &[usize], center: f32, half: f32) {
        let n = shape.iter().product();
        let v = (0..n)
            .map(|_| center + half * (2.0 * self.rng.random::<f32>() - 1.0))
            .collect();
        self.push(name, shape, v);
    }

    fn linear(&mut self, name: &str, din: usize, dout: usize, bias: bool) {
        let b = 1.0 / (din as f32).sqrt();
        self.uniform(format!("{name}.weight"), &[dout, din], 0.0, b);
        if bias {
            self.uniform(format!("{name}.bias"), &[dout], 0.0, b);
        }
    }

    fn norm(&mut self, name: &str, c: usize, group: bool) {
        self.uniform(format!("{name}.weight"), &[c], 1.0, 0.2);
        self.uniform(format!("{name}.bias"), &[c], 0.0, 0.2);
        if !group {
            self.uniform(format!("{name}.running_mean"), &[c], 0.0, 0.2);
            self.uniform(format!("{name}.running_var"), &[c], 1.0, 0.5);
            self.out.push((
                format!("{name}.num_batches_tracked"),
                Dtype::I64,
                vec![],
                1000i64.to_le_bytes().to_vec(),
            ));
        }
    }

    fn conv(&mut self, name: &str, cin: usize, cout: usize, k: usize) {
        let b = 1.0 / ((cin * k * k) as f32).sqrt();
        self.uniform(format!("{name}.weight"), &[cout, cin, k, k], 0.0, b);
    }

    fn flag(&mut self, name: &str) {
        self.out
            .push((name.to_string(), Dtype::BOOL, vec![], vec![1]));
    }
}

/// numpy's `linspace(-1, 1, n)` as float32.
fn linspace(n: usize) -> Vec<f32> {
    if n == 1 {
        return vec![-1.0];
    }
    let step = 2.0 / (n - 1) as f64;
    (0..n)
        .map(|i| {
            if i == n - 1 {
                1.0
            } else {
                (-1.0 + i as f64 * step) as f32
            }
        })
        .collect()
}

/// Every tensor of a random checkpoint of `cfg` (2024 layout: with the normalisation buffers).
pub fn random_tensors(cfg: &Config, seed: u64) -> Vec<RawTensor> {
    let mut g = Gen {
        rng: ChaCha8Rng::seed_from_u64(vqbet::rng::splitmix64(seed)),
        out: Vec::new(),
    };
    let gn = cfg.use_group_norm;
    let bb = "vqbet.rgb_encoder.backbone";
    g.conv(&format!("{bb}.0"), 3, 64, 7);
    g.norm(&format!("{bb}.1"), 64, gn);
    let mut cin = 64;
    for (layer, cout) in [64usize, 128, 256, 512].into_iter().enumerate() {
        for j in 0..2 {
            let p = format!("{bb}.{}.{j}", layer + 4);
            g.conv(&format!("{p}.conv1"), cin, cout, 3);
            g.norm(&format!("{p}.bn1"), cout, gn);
            g.conv(&format!("{p}.conv2"), cout, cout, 3);
            g.norm(&format!("{p}.bn2"), cout, gn);
            if j == 0 && layer > 0 {
                g.conv(&format!("{p}.downsample.0"), cin, cout, 1);
                g.norm(&format!("{p}.downsample.1"), cout, gn);
            }
            cin = cout;
        }
    }
    let k = cfg.keypoints;
    let (ch, cw) = cfg.backbone_hw();
    let (mh, mw) = (ResNet18::out_size(ch), ResNet18::out_size(cw));
    g.conv("vqbet.rgb_encoder.pool.nets", CHANNELS, k, 1);
    g.uniform(
        "vqbet.rgb_encoder.pool.nets.bias".into(),
        &[k],
        0.0,
        1.0 / (CHANNELS as f32).sqrt(),
    );
    let (xs, ys) = (linspace(mw), linspace(mh));
    let grid = (0..mh * mw)
        .flat_map(|p| [xs[p % mw], ys[p / mw]])
        .collect();
    g.push(
        "vqbet.rgb_encoder.pool.pos_grid".into(),
        &[mh * mw, 2],
        grid,
    );
    g.linear("vqbet.rgb_encoder.out", 2 * k, 2 * k, true);
    let d = cfg.gpt_input_dim;
    g.linear("vqbet.rgb_feature_projector.0", 2 * k, d, true);
    let state_in = if cfg.layout == Layout::Y2024 {
        cfg.action_dim
    } else {
        cfg.state_dim
    };
    g.linear("vqbet.state_projector.0", state_in, d, true);
    g.uniform("vqbet.action_token".into(), &[1, 1, d], 0.0, 1.7);
    let (h, bs) = (cfg.gpt_hidden_dim, cfg.gpt_block_size);
    g.linear("vqbet.policy.transformer.wte", d, h, true);
    g.uniform(
        "vqbet.policy.transformer.wpe.weight".into(),
        &[bs, h],
        0.0,
        0.035,
    );
    let mask: Vec<f32> = (0..bs * bs)
        .map(|i| if i % bs <= i / bs { 1.0 } else { 0.0 })
        .collect();
    for i in 0..cfg.gpt_n_layer {
        let b = format!("vqbet.policy.transformer.h.{i}");
        g.norm(&format!("{b}.ln_1"), h, true);
        g.linear(&format!("{b}.attn.c_attn"), h, 3 * h, true);
        g.push(format!("{b}.attn.bias"), &[1, 1, bs, bs], mask.clone());
        g.linear(&format!("{b}.attn.c_proj"), h, h, true);
        g.norm(&format!("{b}.ln_2"), h, true);
        g.linear(&format!("{b}.mlp.0"), h, 4 * h, true);
        g.linear(&format!("{b}.mlp.2"), 4 * h, h, true);
    }
    g.norm("vqbet.policy.transformer.ln_f", h, true);
    g.linear("vqbet.policy.lm_head", h, cfg.gpt_output_dim, false);
    let (c, e, hid) = (
        cfg.vqvae_n_embed,
        cfg.vqvae_embedding_dim,
        cfg.vqvae_enc_hidden_dim,
    );
    let wa = cfg.action_chunk_size * cfg.action_dim;
    let ah = "vqbet.action_head";
    g.linear(
        &format!("{ah}.map_to_cbet_preds_bin.0"),
        cfg.gpt_output_dim,
        RVQ_LAYERS * c,
        true,
    );
    g.linear(
        &format!("{ah}.map_to_cbet_preds_offset.0"),
        cfg.gpt_output_dim,
        RVQ_LAYERS * c * wa,
        true,
    );
    let vq = format!("{ah}.vqvae_model");
    g.flag(&format!("{vq}.discretized"));
    for (i, (din, dout)) in [(wa, hid), (hid, hid), (hid, e)].into_iter().enumerate() {
        g.linear(&format!("{vq}.encoder.{}", 2 * i), din, dout, true);
    }
    for (i, (din, dout)) in [(e, hid), (hid, hid), (hid, wa)].into_iter().enumerate() {
        g.linear(&format!("{vq}.decoder.{}", 2 * i), din, dout, true);
    }
    g.flag(&format!("{vq}.vq_layer.freeze_codebook"));
    for layer in 0..RVQ_LAYERS {
        let cb = format!("{vq}.vq_layer.layers.{layer}._codebook");
        g.push(format!("{cb}.initted"), &[1], vec![1.0]);
        g.uniform(format!("{cb}.cluster_size"), &[1, c], 1.0, 0.5);
        g.uniform(format!("{cb}.embed_avg"), &[1, c, e], 0.0, 1.0);
        g.uniform(format!("{cb}.embed"), &[1, c, e], 0.0, 1.0);
    }
    let targets = cfg.n_obs_steps + cfg.n_action_pred_token - 1;
    let idx: Vec<u8> = (0..targets)
        .flat_map(|i| (0..cfg.action_chunk_size).map(move |j| (i + j) as i64))
        .flat_map(|v| v.to_le_bytes())
        .collect();
    g.out.push((
        "vqbet.select_target_actions_indices".into(),
        Dtype::I64,
        vec![targets, cfg.action_chunk_size],
        idx,
    ));
    if cfg.layout == Layout::Y2024 {
        for (prefix, stats) in stat_tensors(cfg) {
            g.push(prefix.0, &prefix.1, stats);
        }
    }
    g.out
}

/// A named tensor: `((name, shape), values)`.
type Named = ((String, Vec<usize>), Vec<f32>);

/// The statistics as tensors under their 2024 buffer names.
fn stat_tensors(cfg: &Config) -> Vec<Named> {
    let mut out = Vec::new();
    let img = format!(
        "normalize_inputs.buffer_{}",
        cfg.image_key.replace('.', "_")
    );
    for (prefix, feature) in [
        (img.as_str(), 0),
        ("normalize_inputs.buffer_observation_state", 1),
        ("normalize_targets.buffer_action", 2),
        ("unnormalize_outputs.buffer_action", 2),
    ] {
        for (stat, shape, v) in feature_stats(cfg, feature) {
            out.push(((format!("{prefix}.{stat}"), shape), v));
        }
    }
    out
}

/// `(stat name, shape, values)` of feature 0 = image, 1 = state, 2 = action under its mode.
fn feature_stats(cfg: &Config, feature: usize) -> Vec<(&'static str, Vec<usize>, Vec<f32>)> {
    let (a, b) = match (cfg.norm[feature], feature) {
        (NormMode::Identity, _) => return Vec::new(),
        (NormMode::MeanStd, 0) => (("mean", vec![0.5; 3]), ("std", vec![0.5; 3])),
        (NormMode::MinMax, 0) => (("min", vec![0.0; 3]), ("max", vec![1.0; 3])),
        (mode, f) => {
            let (lo, hi) = if f == 1 { PUSHT_STATE } else { PUSHT_ACTION };
            let n = if f == 1 {
                cfg.state_dim
            } else {
                cfg.action_dim
            };
            let lo: Vec<f32> = (0..n).map(|i| lo[i % 2]).collect();
            let hi: Vec<f32> = (0..n).map(|i| hi[i % 2]).collect();
            if mode == NormMode::MeanStd {
                let mean = lo.iter().zip(&hi).map(|(l, h)| (l + h) / 2.0).collect();
                let std = lo.iter().zip(&hi).map(|(l, h)| (h - l) / 4.0).collect();
                (("mean", mean), ("std", std))
            } else {
                (("min", lo), ("max", hi))
            }
        }
    };
    let shape = |v: &Vec<f32>| {
        if feature == 0 {
            vec![v.len(), 1, 1]
        } else {
            vec![v.len()]
        }
    };
    vec![
        (a.0, shape(&a.1), a.1.clone()),
        (b.0, shape(&b.1), b.1.clone()),
    ]
}

/// safetensors bytes of `tensors`.
pub fn to_bytes(tensors: &[RawTensor]) -> Vec<u8> {
    let views: Vec<(String, TensorView<'_>)> = tensors
        .iter()
        .map(|(n, dt, s, b)| {
            (
                n.clone(),
                TensorView::new(*dt, s.clone(), b).expect("consistent tensor"),
            )
        })
        .collect();
    safetensors::serialize(views, None).expect("serialisable tensors")
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    vqbet::files::write_atomic(path, bytes).map_err(|e| Error::io(path, e))
}

/// Writes a checkpoint folder for `cfg` in its layout: `config.json`, `model.safetensors`, and for
/// 0.4 minimal `policy_preprocessor.json` / `policy_postprocessor.json` with their statistics.
pub fn write_folder(dir: &Path, cfg: &Config, seed: u64) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write(&dir.join(CONFIG_FILE), cfg.to_json().as_bytes())?;
    write(
        &dir.join(WEIGHTS_FILE),
        &to_bytes(&random_tensors(cfg, seed)),
    )?;
    if cfg.layout == Layout::V04 {
        let keys = [cfg.image_key.as_str(), "observation.state", "action"];
        let stats = |features: &[usize]| -> Vec<RawTensor> {
            features
                .iter()
                .flat_map(|&f| {
                    feature_stats(cfg, f).into_iter().map(move |(s, shape, v)| {
                        (format!("{}.{s}", keys[f]), Dtype::F32, shape, f32_bytes(&v))
                    })
                })
                .collect()
        };
        for (file, registry, features, step) in [
            (
                "policy_preprocessor",
                "normalizer_processor",
                vec![0, 1, 2],
                3,
            ),
            ("policy_postprocessor", "unnormalizer_processor", vec![2], 0),
        ] {
            let state = format!("{file}_step_{step}_{registry}.safetensors");
            write(&dir.join(&state), &to_bytes(&stats(&features)))?;
            let mut steps: Vec<serde_json::Value> = (0..step)
                .map(|_| json!({"registry_name": "device_processor", "config": {}}))
                .collect();
            steps.push(
                json!({"registry_name": registry, "config": {"eps": 1e-8}, "state_file": state}),
            );
            let text =
                serde_json::to_string_pretty(&json!({"name": file, "steps": steps})).expect("json");
            write(&dir.join(format!("{file}.json")), text.as_bytes())?;
        }
    }
    Ok(())
}
