//! Helpers shared by the integration tests: small random models, fixture frames, temporary folders.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use lerobot_vqbet::config::{Config, Layout};
use lerobot_vqbet::random::{random_tensors, to_bytes};
use lerobot_vqbet::weights::Tensors;
use lerobot_vqbet::{Model, Policy};

/// The vendored fixture folder.
pub fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The five fixture frames (`96 x 96 x 3`) and agent positions (`5 x 2`).
pub fn frames() -> (Vec<Vec<u8>>, Vec<f32>) {
    let frames = (0..5)
        .map(|t| {
            image::open(data().join(format!("frame{t}.png")))
                .expect("fixture frame")
                .to_rgb8()
                .into_raw()
        })
        .collect();
    let states: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data().join("states.json")).unwrap())
            .unwrap();
    let states = states["agent_pos"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|p| {
            p.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32)
        })
        .collect();
    (frames, states)
}

/// The Push-T configuration with a small GPT (fast tests of everything but the real sizes).
pub fn small(layout: Layout) -> Config {
    let mut cfg = Config::pusht(layout);
    (
        cfg.gpt_n_layer,
        cfg.gpt_n_head,
        cfg.gpt_hidden_dim,
        cfg.gpt_input_dim,
        cfg.gpt_output_dim,
    ) = (2, 4, 64, 64, 64);
    cfg.gpt_block_size = 32;
    cfg
}

/// A random 2024-layout model (statistics in the tensors).
pub fn model(cfg: &Config, seed: u64) -> Model {
    let t =
        Tensors::from_bytes(&to_bytes(&random_tensors(cfg, seed)), Path::new("random")).unwrap();
    Model::from_tensors(cfg.clone(), t, None).unwrap()
}

/// A policy over [`model`].
pub fn policy(cfg: &Config, seed: u64) -> Policy {
    Policy::new(Arc::new(model(cfg, seed)))
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lerobot-vqbet-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Bits of a float slice.
pub fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}
