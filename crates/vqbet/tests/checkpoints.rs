//! Checkpoint contracts: exact round trip, PyTorch layout, and clear errors for corrupt or mismatched
//! files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use vqbet::checkpoint::{self, FORMAT};
use vqbet::data::ObsStats;
use vqbet::model::VqBet;
use vqbet::{Error, Params, Policy, Samples};

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!(
        "vqbet-ckpt-{name}-{}.safetensors",
        std::process::id()
    ))
}

fn model(seed: u64) -> VqBet<f32> {
    let cfg = Params::tiny().check().unwrap();
    let mut stats = ObsStats {
        min: [3.0; 20],
        max: [500.0; 20],
    };
    stats.min[4] = 17.5;
    VqBet::random(&cfg, stats, seed)
}

fn err_of(bytes: &[u8]) -> String {
    match checkpoint::from_bytes(bytes, Path::new("x.safetensors")) {
        Err(e @ Error::Checkpoint { .. }) => e.to_string(),
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("a broken checkpoint loaded"),
    }
}

/// Re-serialises `bytes` after editing its tensors and metadata.
fn rewrite(
    bytes: &[u8],
    edit: impl FnOnce(
        &mut Vec<(String, safetensors::Dtype, Vec<usize>, Vec<u8>)>,
        &mut HashMap<String, String>,
    ),
) -> Vec<u8> {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(bytes).unwrap();
    let mut meta = header.metadata().clone().unwrap();
    let mut ts: Vec<_> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.dtype(), t.shape().to_vec(), t.data().to_vec()))
        .collect();
    edit(&mut ts, &mut meta);
    let views: Vec<(String, safetensors::tensor::TensorView<'_>)> = ts
        .iter()
        .map(|(n, d, s, b)| {
            (
                n.clone(),
                safetensors::tensor::TensorView::new(*d, s.clone(), b).unwrap(),
            )
        })
        .collect();
    safetensors::serialize(views, Some(meta)).unwrap()
}

#[test]
fn round_trip_is_exact_and_policies_agree() {
    let m = model(3);
    let path = tmp("roundtrip");
    checkpoint::save(&path, &m, None, &[]).unwrap();
    let back = checkpoint::load(&path).unwrap();
    assert!(back.train.is_none());
    assert_eq!(back.model, m);
    let obs = [[[250.0f32; 20]; 5]; 3];
    let (mut a, mut b) = (Samples::default(), Samples::default());
    let mut ra = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
    let mut rb = ra.clone();
    Policy::new(m)
        .sample(&obs, 8, 1.0, &mut ra, &mut a)
        .unwrap();
    Policy::load(&path)
        .unwrap()
        .sample(&obs, 8, 1.0, &mut rb, &mut b)
        .unwrap();
    assert_eq!(a, b);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn training_state_round_trips() {
    let m = model(4);
    let n = m.prior.layout.len();
    let st = checkpoint::TrainState {
        phase: 2,
        step: 1234,
        m: (0..n).map(|i| i as f32 * 1e-3).collect(),
        v: (0..n).map(|i| i as f32 * 1e-6).collect(),
        t: 1234,
        data_fingerprint: 0xdead_beef_0123_4567,
    };
    let bytes = checkpoint::to_bytes(&m, Some(&st), &[]);
    let back = checkpoint::from_bytes(&bytes, Path::new("t")).unwrap();
    assert_eq!(back.train.unwrap(), st);
}

#[test]
fn tensors_use_pytorch_names_layout_and_f32() {
    let m = model(5);
    let bytes = checkpoint::to_bytes(&m, None, &[]);
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let cfg = &m.cfg;
    // nn.Linear(20, n_embd).weight is [out, in].
    let wte = st.tensor("gpt.wte.weight").unwrap();
    assert_eq!(wte.shape(), &[cfg.gpt.n_embd, 20]);
    assert_eq!(wte.dtype(), safetensors::Dtype::F32);
    // Element (o, i) of the file is W[i, o] of the internal [in, out] storage.
    let lin = &m.prior.gpt.wte;
    let (o, i) = (3, 7);
    let b = &wte.data()[(o * 20 + i) * 4..(o * 20 + i + 1) * 4];
    assert_eq!(
        f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        m.prior_params[lin.w + i * lin.dout + o]
    );
    assert_eq!(
        st.tensor("vqvae.rvq.1.embed").unwrap().shape(),
        &[cfg.vqvae.codes, cfg.vqvae.latent_dim]
    );
    assert_eq!(
        st.tensor("gpt.h.1.attn.c_attn.weight").unwrap().shape(),
        &[3 * cfg.gpt.n_embd, cfg.gpt.n_embd]
    );
    assert!(
        st.tensor("gpt.lm_head.bias").is_err(),
        "lm_head has no bias"
    );
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let meta = header.metadata().clone().unwrap();
    assert_eq!(meta["format"], FORMAT);
    let cfg_back: Params = serde_json::from_str(&meta["config"]).unwrap();
    assert_eq!(&cfg_back, m.cfg.params());
}

#[test]
fn corrupt_and_mismatched_files_are_rejected_clearly() {
    let m = model(6);
    let good = checkpoint::to_bytes(&m, None, &[]);
    // Truncated and garbage files.
    assert!(err_of(&good[..good.len() - 100]).contains("corrupt or truncated"));
    assert!(err_of(b"definitely not a checkpoint").contains("not a valid safetensors"));
    // A safetensors file from elsewhere (no format tag).
    let foreign = rewrite(&good, |_, meta| {
        meta.remove("format");
    });
    assert!(err_of(&foreign).contains("not a vqbet checkpoint"));
    // Missing, extra, reshaped, retyped and non-finite tensors.
    let missing = rewrite(&good, |ts, _| ts.retain(|t| t.0 != "gpt.ln_f.bias"));
    assert!(err_of(&missing).contains("missing tensor `gpt.ln_f.bias`"));
    let extra = rewrite(&good, |ts, _| {
        ts.push((
            "gpt.h.9.ln_1.weight".into(),
            safetensors::Dtype::F32,
            vec![1],
            vec![0; 4],
        ))
    });
    assert!(err_of(&extra).contains("unexpected tensors for this config: gpt.h.9.ln_1.weight"));
    let reshaped = rewrite(&good, |ts, _| {
        let t = ts.iter_mut().find(|t| t.0 == "gpt.wte.weight").unwrap();
        t.2 = vec![t.2[1], t.2[0]];
    });
    let e = err_of(&reshaped);
    assert!(
        e.contains("`gpt.wte.weight` has shape [20, 32]") && e.contains("[32, 20]"),
        "{e}"
    );
    let retyped = rewrite(&good, |ts, _| {
        let t = ts.iter_mut().find(|t| t.0 == "stats.obs_min").unwrap();
        t.1 = safetensors::Dtype::I32;
    });
    assert!(err_of(&retyped).contains("dtype I32, expected F32"));
    let nan = rewrite(&good, |ts, _| {
        let t = ts.iter_mut().find(|t| t.0 == "bin_head.0.bias").unwrap();
        t.3[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
    });
    assert!(err_of(&nan).contains("non-finite"));
    // Config metadata that does not match the tensors, or is invalid.
    let other_cfg = rewrite(&good, |_, meta| {
        let mut p: Params = serde_json::from_str(&meta["config"]).unwrap();
        p.gpt.n_embd = 16;
        meta.insert("config".into(), serde_json::to_string(&p).unwrap());
    });
    assert!(err_of(&other_cfg).contains("has shape"));
    // A configuration whose model the file could not hold is refused before it is allocated.
    for (edit, says) in [
        (
            (|p: &mut Params| p.gpt.n_embd = 1 << 40) as fn(&mut Params),
            "a gpt size of",
        ),
        (|p: &mut Params| p.gpt.n_layer = 1000, "transformer layers"),
        (|p: &mut Params| p.vqvae.codes = 256, "a parameter count of"),
    ] {
        let huge = rewrite(&good, |_, meta| {
            let mut p: Params = serde_json::from_str(&meta["config"]).unwrap();
            edit(&mut p);
            meta.insert("config".into(), serde_json::to_string(&p).unwrap());
        });
        let e = err_of(&huge);
        assert!(
            e.contains(says) && e.contains("more than the file's"),
            "{e}"
        );
    }
    let invalid_cfg = rewrite(&good, |_, meta| {
        let mut p: Params = serde_json::from_str(&meta["config"]).unwrap();
        p.gpt.n_head = 5;
        meta.insert("config".into(), serde_json::to_string(&p).unwrap());
    });
    assert!(err_of(&invalid_cfg).contains("gpt.n_head"));
    // Missing file.
    let e = checkpoint::load(Path::new("/nonexistent/strong.safetensors")).unwrap_err();
    assert!(
        matches!(e, Error::Io { .. }) && e.to_string().contains("/nonexistent/strong.safetensors")
    );
}
