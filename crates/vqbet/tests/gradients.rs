//! Gradient checks: every hand-written backward pass against central finite differences in `f64`.
//!
//! Each check perturbs every input coordinate by `h = 1e-5`, and reports the norm-wise relative error
//! `||g_analytic - g_numeric|| / ||g_numeric||` per tensor, required to be at most 1e-6. Layer checks
//! use the scalar objective `L = sum_i w_i y_i` with fixed random `w` (so `dL/dy = w`); the model checks
//! use the real losses. The `f32` sanity check compares the `f32` gradients of the full phase-2 loss with
//! the `f64` ones.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use vqbet::OffsetCodes;
use vqbet::layers::dropout::draw_mask;
use vqbet::layers::gelu::{gelu_backward, gelu_forward};
use vqbet::layers::{CausalSelfAttention, LayerNorm, Linear, Mlp, PositionalEmbedding};
use vqbet::loss::{LossBatch, bet_loss, focal};
use vqbet::model::VqBet;
use vqbet::params::ParamLayout;
use vqbet::prior::ShardInputs;
use vqbet::rvq::EmaStats;
use vqbet::tensor::Accum;
use vqbet::vqvae::Phase1Anchor;
use vqbet::{Params, ValidConfig, data::ObsStats};

const H: f64 = 1e-5;
const TOL: f64 = 1e-6;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn randv(n: usize, scale: f64, r: &mut ChaCha8Rng) -> Vec<f64> {
    (0..n)
        .map(|_| scale * (2.0 * r.random::<f64>() - 1.0))
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Central differences of `f` at `x` for the coordinates in `range`.
fn numeric(f: &mut dyn FnMut(&[f64]) -> f64, x: &[f64], range: std::ops::Range<usize>) -> Vec<f64> {
    let mut xp = x.to_vec();
    range
        .map(|i| {
            xp[i] = x[i] + H;
            let fp = f(&xp);
            xp[i] = x[i] - H;
            let fm = f(&xp);
            xp[i] = x[i];
            (fp - fm) / (2.0 * H)
        })
        .collect()
}

fn rel_err(analytic: &[f64], numeric: &[f64]) -> f64 {
    assert_eq!(analytic.len(), numeric.len());
    let diff: f64 = analytic
        .iter()
        .zip(numeric)
        .map(|(a, n)| (a - n).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = numeric.iter().map(|n| n * n).sum::<f64>().sqrt();
    assert!(
        norm > 0.0,
        "numerical gradient is zero: the check would be vacuous"
    );
    diff / norm
}

fn assert_close(what: &str, analytic: &[f64], numeric: &[f64]) {
    let e = rel_err(analytic, numeric);
    println!(
        "gradcheck {what:<40} n = {:>5}  relative error = {e:.2e}",
        analytic.len()
    );
    assert!(e <= TOL, "{what}: relative error {e:.3e} > {TOL:e}");
}

#[test]
fn linear() {
    let mut r = rng(1);
    let (rows, din, dout) = (4, 5, 3);
    let mut layout = ParamLayout::new();
    let lin = Linear::new(&mut layout, "l", din, dout, true);
    let p = randv(layout.len(), 0.5, &mut r);
    let x = randv(rows * din, 1.0, &mut r);
    let w = randv(rows * dout, 1.0, &mut r);
    let mut g = vec![0.0; p.len()];
    let mut dx = vec![0.0; x.len()];
    lin.backward(
        &p,
        &mut g,
        &x,
        &w,
        Some((&mut dx, Accum::Replace)),
        rows,
        &mut Vec::new(),
    );
    let f = |p: &[f64], x: &[f64]| {
        let mut y = vec![0.0; rows * dout];
        lin.forward(p, x, &mut y, rows);
        dot(&y, &w)
    };
    assert_close(
        "linear: params",
        &g,
        &numeric(&mut |pp| f(pp, &x), &p, 0..p.len()),
    );
    assert_close(
        "linear: input",
        &dx,
        &numeric(&mut |xx| f(&p, xx), &x, 0..x.len()),
    );
}

#[test]
fn layer_norm() {
    let mut r = rng(2);
    let (rows, d) = (3, 7);
    let mut layout = ParamLayout::new();
    let ln = LayerNorm::new(&mut layout, "ln", d);
    let p = randv(layout.len(), 1.0, &mut r);
    let x = randv(rows * d, 2.0, &mut r);
    let w = randv(rows * d, 1.0, &mut r);
    let f = |p: &[f64], x: &[f64]| {
        let (mut y, mut xh, mut rs) = (vec![0.0; rows * d], vec![0.0; rows * d], vec![0.0; rows]);
        ln.forward(p, x, &mut y, &mut xh, &mut rs, rows);
        (dot(&y, &w), xh, rs)
    };
    let (_, xh, rs) = f(&p, &x);
    let mut g = vec![0.0; p.len()];
    let mut dx = vec![1.0; x.len()];
    ln.backward(&p, &mut g, &w, &xh, &rs, &mut dx, Accum::Add, rows);
    dx.iter_mut().for_each(|v| *v -= 1.0); // Accum::Add added on top of ones
    assert_close(
        "layer_norm: params",
        &g,
        &numeric(&mut |pp| f(pp, &x).0, &p, 0..p.len()),
    );
    assert_close(
        "layer_norm: input",
        &dx,
        &numeric(&mut |xx| f(&p, xx).0, &x, 0..x.len()),
    );
}

#[test]
fn gelu() {
    let mut r = rng(3);
    let x = randv(50, 4.0, &mut r);
    let w = randv(50, 1.0, &mut r);
    let mut d = w.clone();
    gelu_backward(&x, &mut d);
    let mut f = |x: &[f64]| {
        let mut y = vec![0.0; x.len()];
        gelu_forward(x, &mut y);
        dot(&y, &w)
    };
    assert_close("gelu (tanh)", &d, &numeric(&mut f, &x, 0..x.len()));
}

#[test]
fn relu_mlp() {
    let mut r = rng(4);
    let (rows, din, dout) = (5, 4, 3);
    let mut layout = ParamLayout::new();
    let mlp = Mlp::new(&mut layout, "m", din, &[6, 5], dout);
    let p = randv(layout.len(), 0.7, &mut r);
    let x = randv(rows * din, 1.0, &mut r);
    let w = randv(rows * dout, 1.0, &mut r);
    let mut cache = mlp.cache::<f64>(rows);
    mlp.forward(&p, &x, &mut cache, rows);
    let mut g = vec![0.0; p.len()];
    let mut dx = vec![0.0; x.len()];
    mlp.backward(
        &p,
        &mut g,
        &x,
        &w,
        &mut cache,
        Some((&mut dx, Accum::Replace)),
        rows,
    );
    let f = |p: &[f64], x: &[f64]| {
        let mut c = mlp.cache::<f64>(rows);
        mlp.forward(p, x, &mut c, rows);
        dot(&c.out, &w)
    };
    assert_close(
        "relu mlp: params",
        &g,
        &numeric(&mut |pp| f(pp, &x), &p, 0..p.len()),
    );
    assert_close(
        "relu mlp: input",
        &dx,
        &numeric(&mut |xx| f(&p, xx), &x, 0..x.len()),
    );
}

#[test]
fn causal_attention_core_with_and_without_dropout_mask() {
    let mut r = rng(5);
    let (seqs, t, dim, nh) = (2, 4, 6, 2);
    let mut layout = ParamLayout::new();
    let att = CausalSelfAttention::new(&mut layout, "a", dim, nh);
    let qkv = randv(seqs * t * 3 * dim, 1.0, &mut r);
    let w = randv(seqs * t * dim, 1.0, &mut r);
    let mut mask = vec![0.0; seqs * nh * t * t];
    draw_mask(&mut mask, 0.3, &mut r);
    for m in [None, Some(&mask[..])] {
        let f = |q: &[f64]| {
            let (mut y, mut pr) = (vec![0.0; seqs * t * dim], vec![0.0; seqs * nh * t * t]);
            att.core_forward(q, &mut y, &mut pr, m, seqs, t);
            (dot(&y, &w), pr)
        };
        let (_, probs) = f(&qkv);
        let mut d = vec![0.0; qkv.len()];
        att.core_backward(&qkv, &probs, m, &w, &mut d, seqs, t);
        let name = if m.is_some() {
            "attention core (dropout mask)"
        } else {
            "attention core"
        };
        assert_close(name, &d, &numeric(&mut |q| f(q).0, &qkv, 0..qkv.len()));
    }
}

#[test]
fn positional_embedding() {
    let mut r = rng(6);
    let (seqs, t, d) = (3, 4, 5);
    let mut layout = ParamLayout::new();
    let pe = PositionalEmbedding::new(&mut layout, "wpe", 6, d);
    let p = randv(layout.len(), 1.0, &mut r);
    let w = randv(seqs * t * d, 1.0, &mut r);
    let mut g = vec![0.0; p.len()];
    pe.backward(&mut g, &w, seqs, t);
    let mut f = |p: &[f64]| {
        let mut h = vec![0.0; seqs * t * d];
        pe.forward_add(p, &mut h, seqs, t);
        dot(&h, &w)
    };
    // Rows t..block_size are unused: compare only the used rows (numerical gradient elsewhere is 0).
    assert_close(
        "positional embedding",
        &g[..t * d],
        &numeric(&mut f, &p, 0..t * d),
    );
    assert!(g[t * d..].iter().all(|&v| v == 0.0));
}

#[test]
fn focal_loss() {
    let mut r = rng(7);
    for (gamma, target) in [(2.0, 1usize), (0.0, 4), (0.5, 0)] {
        let z = randv(6, 2.0, &mut r);
        let mut dz = vec![0.0; 6];
        focal(&z, target, gamma, 1.0, &mut dz);
        let mut f = |z: &[f64]| focal(z, target, gamma, 1.0, &mut [0.0; 6]);
        assert_close(
            &format!("focal gamma={gamma}"),
            &dz,
            &numeric(&mut f, &z, 0..6),
        );
    }
}

fn tiny_cfg(offset_codes: OffsetCodes, dropout: f64) -> ValidConfig {
    let mut p = Params::tiny();
    p.data.obs_window = 3;
    p.data.chunk_len = 2;
    p.vqvae.latent_dim = 4;
    p.vqvae.encoder_hidden = vec![5, 6];
    p.vqvae.decoder_hidden = vec![6];
    p.vqvae.codes = 3;
    p.gpt.n_layer = 2;
    p.gpt.n_head = 2;
    p.gpt.n_embd = 8;
    p.gpt.block_size = 4;
    p.gpt.output_dim = 6;
    p.gpt.dropout = dropout;
    p.heads.hidden = vec![7];
    p.loss.offset_codes = offset_codes;
    p.check().unwrap()
}

fn random_model(cfg: &ValidConfig, seed: u64) -> VqBet<f64> {
    let mut m = VqBet::<f64>::random(
        cfg,
        ObsStats {
            min: [0.0; 20],
            max: [1.0; 20],
        },
        seed,
    );
    // Larger-than-init weights so that every layer contributes visibly to the gradient.
    let mut r = rng(seed + 100);
    for v in m.prior_params.iter_mut() {
        *v += 0.2 * (2.0 * r.random::<f64>() - 1.0);
    }
    m
}

#[test]
fn bet_loss_wrt_logits_and_offsets() {
    let cfg = tiny_cfg(OffsetCodes::GroundTruth, 0.0);
    let (rows, g_n, c_n, cd) = (6, 2, 3, 4);
    let mut r = rng(8);
    let logits = randv(rows * g_n * c_n, 2.0, &mut r);
    let offsets = randv(rows * g_n * c_n * cd, 3.0, &mut r);
    let chunks = randv(rows * cd, 5.0, &mut r);
    let table = randv(c_n * c_n * cd, 5.0, &mut r);
    let codes: Vec<u16> = (0..rows * g_n)
        .map(|_| r.random_range(0..c_n as u16))
        .collect();
    for mode in [OffsetCodes::GroundTruth, OffsetCodes::Sampled] {
        let mut w = cfg.loss.clone();
        w.offset_codes = mode;
        let eval = |lg: &[f64], of: &[f64], dl: &mut [f64], dof: &mut [f64]| {
            let b = LossBatch {
                logits: lg,
                offsets: of,
                target_codes: &codes,
                target_chunks: &chunks,
                decode_table: &table,
                rows,
                total_rows: rows + 3,
                layers: g_n,
                codes: c_n,
                chunk_dim: cd,
            };
            let mut used = vec![0u16; rows * g_n];
            // The same sampling stream at every evaluation: sampled codes are constants of the loss.
            let s = bet_loss(&w, &b, &mut rng(99), dl, dof, &mut [0.0; 3], &mut used);
            s.total(&w, cd) * rows as f64 / (rows + 3) as f64
        };
        let (mut dl, mut dof) = (vec![0.0; logits.len()], vec![0.0; offsets.len()]);
        eval(&logits, &offsets, &mut dl, &mut dof);
        let (mut sl, mut so) = (vec![0.0; logits.len()], vec![0.0; offsets.len()]);
        let nl = numeric(
            &mut |x| eval(x, &offsets, &mut sl, &mut so),
            &logits,
            0..logits.len(),
        );
        let no = numeric(
            &mut |x| eval(&logits, x, &mut sl, &mut so),
            &offsets,
            0..offsets.len(),
        );
        assert_close(&format!("bet loss {mode:?}: logits"), &dl, &nl);
        assert_close(&format!("bet loss {mode:?}: offsets"), &dof, &no);
    }
}

/// Full phase-2 loss of a tiny model with respect to every GPT and head parameter.
fn full_prior_check(cfg: &ValidConfig, what: &str) {
    let model = random_model(cfg, 11);
    let (seqs, t) = (2, cfg.data.obs_window);
    let rows = seqs * t;
    let (g_n, c_n, cd) = (cfg.vqvae.layers, cfg.vqvae.codes, cfg.chunk_dim());
    let mut r = rng(12);
    let obs = randv(rows * 20, 1.0, &mut r);
    let chunks = randv(rows * cd, 4.0, &mut r);
    let table = randv(c_n.pow(g_n as u32) * cd, 4.0, &mut r);
    let codes: Vec<u16> = (0..rows * g_n)
        .map(|_| r.random_range(0..c_n as u16))
        .collect();
    let inp = ShardInputs {
        obs: &obs,
        target_chunks: &chunks,
        target_codes: &codes,
        seqs,
        t,
    };
    let arch = &model.prior;
    let mut cache = arch.cache::<f64>(seqs, t);
    let mut loss = |p: &[f64], g: &mut [f64], backward: bool| {
        let s = arch.loss_grad(
            cfg,
            p,
            g,
            &inp,
            &table,
            rows,
            &mut cache,
            &mut rng(77),
            true,
            backward,
        );
        s.total(&cfg.loss, cd)
    };
    let p0 = model.prior_params.clone();
    let mut g = vec![0.0; p0.len()];
    loss(&p0, &mut g, true);
    let mut scratch = vec![0.0; p0.len()];
    let num = numeric(&mut |p| loss(p, &mut scratch, false), &p0, 0..p0.len());
    // Per tensor, then for the whole parameter vector.
    for spec in arch.layout.specs() {
        let rg = spec.offset..spec.offset + spec.len;
        if spec.name == "gpt.wpe.weight" {
            // Only the first `t` rows are used by a window of t tokens.
            let used = spec.offset..spec.offset + t * cfg.gpt.n_embd;
            assert_close(
                &format!("{what}: {}", spec.name),
                &g[used.clone()],
                &num[used.clone()],
            );
            assert!(g[used.end..rg.end].iter().all(|&v| v == 0.0));
            continue;
        }
        assert_close(&format!("{what}: {}", spec.name), &g[rg.clone()], &num[rg]);
    }
    assert_close(&format!("{what}: all parameters"), &g, &num);
}

#[test]
fn full_phase2_loss_sampled_codes() {
    full_prior_check(
        &tiny_cfg(OffsetCodes::Sampled, 0.0),
        "phase-2 loss (sampled)",
    );
}

#[test]
fn full_phase2_loss_ground_truth_codes() {
    full_prior_check(
        &tiny_cfg(OffsetCodes::GroundTruth, 0.0),
        "phase-2 loss (ground truth)",
    );
}

#[test]
fn full_phase2_loss_with_dropout() {
    // The generator is re-seeded at every evaluation, so the dropout masks are the same constants.
    full_prior_check(
        &tiny_cfg(OffsetCodes::Sampled, 0.2),
        "phase-2 loss (dropout 0.2)",
    );
}

#[test]
fn phase1_loss_straight_through_surrogate() {
    let cfg = tiny_cfg(OffsetCodes::Sampled, 0.0);
    let model = random_model(&cfg, 13);
    let vq = &model.vqvae;
    let rows = 7;
    let cd = cfg.chunk_dim();
    let mut r = rng(14);
    let chunks = randv(rows * cd, 300.0, &mut r);
    // Anchor: the codes and latents of the unperturbed model.
    let mut c = vq.cache(rows);
    vq.encode_codes(&chunks, rows, &mut c);
    let mut z0 = vec![0.0; rows * cfg.vqvae.latent_dim];
    {
        let mut enc = vq.arch.encoder.cache::<f64>(rows);
        let x: Vec<f64> = chunks.iter().map(|v| v / cfg.data.act_scale).collect();
        vq.arch.encoder.forward(&vq.params, &x, &mut enc, rows);
        z0.copy_from_slice(&enc.out);
    }
    let anchor = Phase1Anchor {
        codes: c.codes.clone(),
        z0,
    };
    let mut stats = EmaStats::new(&vq.rvq);
    let mut eval = |p: &[f64], g: &mut [f64]| {
        let mut m = vq.clone();
        m.params.copy_from_slice(p);
        let mut cache = m.cache(rows);
        let s = m.loss_grad(
            &cfg,
            &chunks,
            rows,
            rows,
            g,
            &mut cache,
            &mut stats,
            Some(&anchor),
        );
        s.total(&cfg, &m.arch)
    };
    let p0 = vq.params.clone();
    let mut g = vec![0.0; p0.len()];
    eval(&p0, &mut g);
    // Without an anchor the loss (codes from the real quantiser) agrees at the anchor point.
    let mut g_real = vec![0.0; p0.len()];
    let mut cache = vq.cache(rows);
    let real = vq.loss_grad(
        &cfg,
        &chunks,
        rows,
        rows,
        &mut g_real,
        &mut cache,
        &mut EmaStats::new(&vq.rvq),
        None,
    );
    let mut g_tmp = vec![0.0; p0.len()];
    assert!((real.total(&cfg, &vq.arch) - eval(&p0, &mut g_tmp)).abs() < 1e-12);
    // The straight-through gradient is the surrogate's exact gradient (equal up to summation order).
    assert!(rel_err(&g_real, &g) < 1e-12);
    let mut scratch = vec![0.0; p0.len()];
    let num = numeric(&mut |p| eval(p, &mut scratch), &p0, 0..p0.len());
    for spec in vq.arch.layout.specs() {
        let rg = spec.offset..spec.offset + spec.len;
        assert_close(
            &format!("phase-1 loss: {}", spec.name),
            &g[rg.clone()],
            &num[rg],
        );
    }
    assert_close("phase-1 loss: all parameters", &g, &num);
}

#[test]
fn f32_gradients_agree_with_f64() {
    let cfg = tiny_cfg(OffsetCodes::GroundTruth, 0.0);
    let m64 = random_model(&cfg, 21);
    let m32: VqBet<f32> = m64.convert();
    let (seqs, t) = (2, cfg.data.obs_window);
    let rows = seqs * t;
    let (g_n, c_n, cd) = (cfg.vqvae.layers, cfg.vqvae.codes, cfg.chunk_dim());
    let mut r = rng(22);
    let obs = randv(rows * 20, 1.0, &mut r);
    let chunks = randv(rows * cd, 4.0, &mut r);
    let table = randv(c_n.pow(g_n as u32) * cd, 4.0, &mut r);
    let codes: Vec<u16> = (0..rows * g_n)
        .map(|_| r.random_range(0..c_n as u16))
        .collect();
    let to32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    let (obs32, chunks32, table32) = (to32(&obs), to32(&chunks), to32(&table));
    let mut g64 = vec![0.0f64; m64.prior_params.len()];
    let mut g32 = vec![0.0f32; m64.prior_params.len()];
    let inp64 = ShardInputs {
        obs: &obs,
        target_chunks: &chunks,
        target_codes: &codes,
        seqs,
        t,
    };
    let inp32 = ShardInputs {
        obs: &obs32,
        target_chunks: &chunks32,
        target_codes: &codes,
        seqs,
        t,
    };
    let mut c64 = m64.prior.cache::<f64>(seqs, t);
    let mut c32 = m32.prior.cache::<f32>(seqs, t);
    let l64 = m64.prior.loss_grad(
        &cfg,
        &m64.prior_params,
        &mut g64,
        &inp64,
        &table,
        rows,
        &mut c64,
        &mut rng(1),
        true,
        true,
    );
    let l32 = m32.prior.loss_grad(
        &cfg,
        &m32.prior_params,
        &mut g32,
        &inp32,
        &table32,
        rows,
        &mut c32,
        &mut rng(1),
        true,
        true,
    );
    let (a, b) = (l64.total(&cfg.loss, cd), l32.total(&cfg.loss, cd));
    assert!((a - b).abs() / a.abs() < 1e-5, "loss f64 {a} vs f32 {b}");
    let g32: Vec<f64> = g32.iter().map(|&x| x as f64).collect();
    let e = rel_err(&g32, &g64);
    println!("gradcheck f32 vs f64 analytic gradient, full phase-2 loss: relative error = {e:.2e}");
    assert!(e < 1e-4, "f32 gradient relative error {e}");
}
