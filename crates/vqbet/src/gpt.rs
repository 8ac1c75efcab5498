//! The GPT of VQ-BeT: a pre-LayerNorm causal transformer over observation tokens (nanoGPT,
//! docs/reference/vqbet.md §1.4).
//!
//! `h = wte(obs) + wpe[t]`, then per block `h += attn(ln_1(h))`, `h += mlp(ln_2(h))` with a tanh-GELU
//! MLP `n_embd -> 4 n_embd -> n_embd`, then `out = lm_head(ln_f(h))` (no bias). Dropout (embedding,
//! attention probabilities, both residual branches) is applied only when the caller passes a generator.
//!
//! The forward pass stores what backward needs in a [`GptCache`]; backward accumulates parameter
//! gradients into a buffer laid out like the parameters. All buffers are sized once for a maximum
//! number of rows, so the training loop does not allocate.

use crate::config::{GptParams, OBS_DIM};
use crate::float::Float;
use crate::init::fill_normal;
use crate::layers::dropout::{apply_mask, draw_mask};
use crate::layers::gelu::{gelu_backward, gelu_forward};
use crate::layers::{CausalSelfAttention, LayerNorm, Linear, PositionalEmbedding};
use crate::params::ParamLayout;
use crate::tensor::{Accum, ensure_len};

/// One transformer block.
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// Pre-attention LayerNorm.
    pub ln_1: LayerNorm,
    /// Causal self-attention.
    pub attn: CausalSelfAttention,
    /// Pre-MLP LayerNorm.
    pub ln_2: LayerNorm,
    /// MLP expansion `n_embd -> 4 n_embd`.
    pub c_fc: Linear,
    /// MLP projection `4 n_embd -> n_embd`.
    pub c_proj: Linear,
}

/// GPT architecture (parameter offsets and sizes).
#[derive(Clone, Debug, PartialEq)]
pub struct Gpt {
    /// Token projection `obs_dim -> n_embd`.
    pub wte: Linear,
    /// Learned positional embedding.
    pub wpe: PositionalEmbedding,
    /// Transformer blocks.
    pub blocks: Vec<Block>,
    /// Final LayerNorm.
    pub ln_f: LayerNorm,
    /// Output projection `n_embd -> output_dim`, no bias.
    pub lm_head: Linear,
    /// Model width.
    pub n_embd: usize,
    /// Dropout probability (training only).
    pub dropout: f64,
}

/// Saved activations of one block.
#[derive(Clone, Debug, Default)]
struct BlockCache<T> {
    ln1_xhat: Vec<T>,
    ln1_rstd: Vec<T>,
    ln1_out: Vec<T>,
    qkv: Vec<T>,
    probs: Vec<T>,
    att_mask: Vec<T>,
    att_y: Vec<T>,
    proj_mask: Vec<T>,
    ln2_xhat: Vec<T>,
    ln2_rstd: Vec<T>,
    ln2_out: Vec<T>,
    fc_pre: Vec<T>,
    fc_act: Vec<T>,
    mlp_mask: Vec<T>,
}

/// Activations and scratch of a [`Gpt`] forward/backward for up to `seqs` sequences of `t` tokens.
#[derive(Clone, Debug, Default)]
pub struct GptCache<T> {
    seqs: usize,
    t: usize,
    h: Vec<T>,
    emb_mask: Vec<T>,
    blocks: Vec<BlockCache<T>>,
    lnf_xhat: Vec<T>,
    lnf_rstd: Vec<T>,
    lnf_out: Vec<T>,
    /// Output features `[seqs * t, output_dim]`.
    pub out: Vec<T>,
    dh: Vec<T>,
    d_tmp: Vec<T>,
    d_ln: Vec<T>,
    d_att: Vec<T>,
    d_big: Vec<T>,
    d_ln_big: Vec<T>,
    transposed: Vec<T>,
}

impl Gpt {
    /// Registers all GPT tensors under `gpt.`.
    pub fn new(layout: &mut ParamLayout, p: &GptParams) -> Gpt {
        let c = p.n_embd;
        let wte = Linear::new(layout, "gpt.wte", OBS_DIM, c, true);
        let wpe = PositionalEmbedding::new(layout, "gpt.wpe", p.block_size, c);
        let blocks = (0..p.n_layer)
            .map(|l| {
                let n = format!("gpt.h.{l}");
                Block {
                    ln_1: LayerNorm::new(layout, &format!("{n}.ln_1"), c),
                    attn: CausalSelfAttention::new(layout, &format!("{n}.attn"), c, p.n_head),
                    ln_2: LayerNorm::new(layout, &format!("{n}.ln_2"), c),
                    c_fc: Linear::new(layout, &format!("{n}.mlp.c_fc"), c, 4 * c, true),
                    c_proj: Linear::new(layout, &format!("{n}.mlp.c_proj"), 4 * c, c, true),
                }
            })
            .collect();
        let ln_f = LayerNorm::new(layout, "gpt.ln_f", c);
        let lm_head = Linear::new(layout, "gpt.lm_head", c, p.output_dim, false);
        Gpt {
            wte,
            wpe,
            blocks,
            ln_f,
            lm_head,
            n_embd: c,
            dropout: p.dropout,
        }
    }

    /// Output width.
    pub fn output_dim(&self) -> usize {
        self.lm_head.dout
    }

    /// nanoGPT initialisation: `N(0, 0.02)` weights and embeddings, zero biases, LayerNorm (1, 0),
    /// residual projections `N(0, 0.02 / sqrt(2 n_layer))`.
    pub fn init<T: Float, R: rand::Rng + ?Sized>(&self, p: &mut [T], rng: &mut R) {
        let proj_std = 0.02 / (2.0 * self.blocks.len() as f64).sqrt();
        let lin = |l: &Linear, p: &mut [T], std: f64, rng: &mut R| {
            fill_normal(&mut p[l.w..l.w + l.din * l.dout], std, rng);
            if let Some(b) = l.b {
                p[b..b + l.dout].fill(T::ZERO);
            }
        };
        lin(&self.wte, p, 0.02, rng);
        fill_normal(
            &mut p[self.wpe.w..self.wpe.w + self.wpe.block_size * self.wpe.dim],
            0.02,
            rng,
        );
        for b in &self.blocks {
            b.ln_1.init(p);
            lin(&b.attn.c_attn, p, 0.02, rng);
            lin(&b.attn.c_proj, p, proj_std, rng);
            b.ln_2.init(p);
            lin(&b.c_fc, p, 0.02, rng);
            lin(&b.c_proj, p, proj_std, rng);
        }
        self.ln_f.init(p);
        lin(&self.lm_head, p, 0.02, rng);
    }

    /// A cache for `seqs` sequences of `t` tokens.
    pub fn cache<T: Float>(&self, seqs: usize, t: usize) -> GptCache<T> {
        let mut c = GptCache::default();
        self.resize_cache(&mut c, seqs, t);
        c
    }

    /// Resizes `c` for `seqs x t` tokens (allocates only when growing).
    pub fn resize_cache<T: Float>(&self, c: &mut GptCache<T>, seqs: usize, t: usize) {
        let rows = seqs * t;
        let d = self.n_embd;
        let drop = self.dropout > 0.0;
        c.seqs = seqs;
        c.t = t;
        ensure_len(&mut c.h, rows * d);
        ensure_len(&mut c.emb_mask, if drop { rows * d } else { 0 });
        c.blocks.resize_with(self.blocks.len(), Default::default);
        for (bc, b) in c.blocks.iter_mut().zip(&self.blocks) {
            let nh = b.attn.n_head;
            ensure_len(&mut bc.ln1_xhat, rows * d);
            ensure_len(&mut bc.ln1_rstd, rows);
            ensure_len(&mut bc.ln1_out, rows * d);
            ensure_len(&mut bc.qkv, rows * 3 * d);
            ensure_len(&mut bc.probs, seqs * nh * t * t);
            ensure_len(&mut bc.att_mask, if drop { seqs * nh * t * t } else { 0 });
            ensure_len(&mut bc.att_y, rows * d);
            ensure_len(&mut bc.proj_mask, if drop { rows * d } else { 0 });
            ensure_len(&mut bc.ln2_xhat, rows * d);
            ensure_len(&mut bc.ln2_rstd, rows);
            ensure_len(&mut bc.ln2_out, rows * d);
            ensure_len(&mut bc.fc_pre, rows * 4 * d);
            ensure_len(&mut bc.fc_act, rows * 4 * d);
            ensure_len(&mut bc.mlp_mask, if drop { rows * d } else { 0 });
        }
        ensure_len(&mut c.lnf_xhat, rows * d);
        ensure_len(&mut c.lnf_rstd, rows);
        ensure_len(&mut c.lnf_out, rows * d);
        ensure_len(&mut c.out, rows * self.output_dim());
        ensure_len(&mut c.dh, rows * d);
        ensure_len(&mut c.d_tmp, rows * d);
        ensure_len(&mut c.d_ln, rows * d);
        ensure_len(&mut c.d_att, rows * d);
        ensure_len(&mut c.d_big, rows * 4 * d);
        ensure_len(&mut c.d_ln_big, rows * 4 * d);
    }

    /// Forward on `x [seqs * t, OBS_DIM]` (normalised observations, sequence-major). The result is
    /// `c.out`. Dropout masks are drawn from `rng` when it is given and `dropout > 0`.
    pub fn forward<T: Float, R: rand::Rng + ?Sized>(
        &self,
        p: &[T],
        x: &[T],
        c: &mut GptCache<T>,
        mut rng: Option<&mut R>,
    ) {
        let (seqs, t) = (c.seqs, c.t);
        let rows = seqs * t;
        let d = self.n_embd;
        let pdrop = self.dropout;
        let drop = pdrop > 0.0 && rng.is_some();
        let h = &mut c.h[..rows * d];
        self.wte.forward(p, &x[..rows * OBS_DIM], h, rows);
        self.wpe.forward_add(p, h, seqs, t);
        if drop {
            let r = rng.as_deref_mut().expect("checked");
            draw_mask(&mut c.emb_mask, pdrop, r);
            apply_mask(h, &c.emb_mask);
        }
        let tmp = &mut c.d_tmp[..rows * d];
        for (b, bc) in self.blocks.iter().zip(c.blocks.iter_mut()) {
            b.ln_1.forward(
                p,
                h,
                &mut bc.ln1_out,
                &mut bc.ln1_xhat,
                &mut bc.ln1_rstd,
                rows,
            );
            b.attn.c_attn.forward(p, &bc.ln1_out, &mut bc.qkv, rows);
            let mask = if drop {
                draw_mask(
                    &mut bc.att_mask,
                    pdrop,
                    rng.as_deref_mut().expect("checked"),
                );
                Some(&bc.att_mask[..])
            } else {
                None
            };
            b.attn
                .core_forward(&bc.qkv, &mut bc.att_y, &mut bc.probs, mask, seqs, t);
            b.attn.c_proj.forward(p, &bc.att_y, tmp, rows);
            if drop {
                draw_mask(
                    &mut bc.proj_mask,
                    pdrop,
                    rng.as_deref_mut().expect("checked"),
                );
                apply_mask(tmp, &bc.proj_mask);
            }
            add_into(h, tmp);
            b.ln_2.forward(
                p,
                h,
                &mut bc.ln2_out,
                &mut bc.ln2_xhat,
                &mut bc.ln2_rstd,
                rows,
            );
            b.c_fc.forward(p, &bc.ln2_out, &mut bc.fc_pre, rows);
            gelu_forward(&bc.fc_pre, &mut bc.fc_act);
            b.c_proj.forward(p, &bc.fc_act, tmp, rows);
            if drop {
                draw_mask(
                    &mut bc.mlp_mask,
                    pdrop,
                    rng.as_deref_mut().expect("checked"),
                );
                apply_mask(tmp, &bc.mlp_mask);
            }
            add_into(h, tmp);
        }
        self.ln_f
            .forward(p, h, &mut c.lnf_out, &mut c.lnf_xhat, &mut c.lnf_rstd, rows);
        self.lm_head
            .forward(p, &c.lnf_out, &mut c.out[..rows * self.output_dim()], rows);
    }

    /// Backward from `d_out [seqs * t, output_dim]`, after a [`forward`](Self::forward) with the same
    /// cache. `dropout_used` must say whether that forward drew dropout masks.
    pub fn backward<T: Float>(
        &self,
        p: &[T],
        g: &mut [T],
        x: &[T],
        d_out: &[T],
        c: &mut GptCache<T>,
        dropout_used: bool,
    ) {
        let (seqs, t) = (c.seqs, c.t);
        let rows = seqs * t;
        let d = self.n_embd;
        let drop = dropout_used && self.dropout > 0.0;
        let GptCache {
            blocks,
            lnf_out,
            lnf_xhat,
            lnf_rstd,
            dh,
            d_tmp,
            d_ln,
            d_att,
            d_big,
            d_ln_big,
            emb_mask,
            transposed,
            ..
        } = c;
        let dh = &mut dh[..rows * d];
        self.lm_head.backward(
            p,
            g,
            lnf_out,
            &d_out[..rows * self.output_dim()],
            Some((&mut d_ln[..], Accum::Replace)),
            rows,
            transposed,
        );
        self.ln_f
            .backward(p, g, d_ln, lnf_xhat, lnf_rstd, dh, Accum::Replace, rows);
        for (b, bc) in self.blocks.iter().zip(blocks.iter_mut()).rev() {
            // MLP branch: h_out = h_mid + drop(c_proj(gelu(c_fc(ln_2(h_mid))))).
            let dy: &[T] = if drop {
                d_tmp.copy_from_slice(dh);
                apply_mask(d_tmp, &bc.mlp_mask);
                &d_tmp[..]
            } else {
                &dh[..]
            };
            b.c_proj.backward(
                p,
                g,
                &bc.fc_act,
                dy,
                Some((&mut d_big[..], Accum::Replace)),
                rows,
                transposed,
            );
            gelu_backward(&bc.fc_pre, d_big);
            b.c_fc.backward(
                p,
                g,
                &bc.ln2_out,
                d_big,
                Some((&mut d_ln[..], Accum::Replace)),
                rows,
                transposed,
            );
            b.ln_2
                .backward(p, g, d_ln, &bc.ln2_xhat, &bc.ln2_rstd, dh, Accum::Add, rows);
            // Attention branch: h_mid = h_in + drop(c_proj(attn(c_attn(ln_1(h_in))))).
            let dy: &[T] = if drop {
                d_tmp.copy_from_slice(dh);
                apply_mask(d_tmp, &bc.proj_mask);
                &d_tmp[..]
            } else {
                &dh[..]
            };
            b.attn.c_proj.backward(
                p,
                g,
                &bc.att_y,
                dy,
                Some((&mut d_att[..], Accum::Replace)),
                rows,
                transposed,
            );
            let dqkv = &mut d_ln_big[..rows * 3 * d];
            let mask = if drop { Some(&bc.att_mask[..]) } else { None };
            b.attn
                .core_backward(&bc.qkv, &bc.probs, mask, d_att, dqkv, seqs, t);
            b.attn.c_attn.backward(
                p,
                g,
                &bc.ln1_out,
                dqkv,
                Some((&mut d_ln[..], Accum::Replace)),
                rows,
                transposed,
            );
            b.ln_1
                .backward(p, g, d_ln, &bc.ln1_xhat, &bc.ln1_rstd, dh, Accum::Add, rows);
        }
        if drop {
            apply_mask(dh, emb_mask);
        }
        self.wpe.backward(g, dh, seqs, t);
        self.wte
            .backward(p, g, &x[..rows * OBS_DIM], dh, None, rows, transposed);
    }
}

#[inline]
fn add_into<T: Float>(h: &mut [T], x: &[T]) {
    for (a, &b) in h.iter_mut().zip(x) {
        *a += b;
    }
}
