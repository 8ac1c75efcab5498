//! LeRobot's nanoGPT (`vqbet_utils.GPT`, `docs/reference/vqbet.md` §2): `wte` (a linear input
//! projection) plus the learned position embedding `wpe`, pre-LayerNorm blocks with causal
//! self-attention and an MLP `h -> 4h -> h` with the exact (erf) GELU, a final LayerNorm and
//! `lm_head` without bias. Dropout is inactive at evaluation.
//!
//! Sequences are independent rows of every product, and the attention of a token reads only the
//! tokens before it, so a sequence's outputs do not depend on how many sequences are batched nor
//! on tokens after the last one computed (a prefix gives the same bits as the full sequence).

use crate::dense::Dense;
use crate::error::Result;
use crate::norm::layer_norm;
use crate::weights::Tensors;

/// One transformer block.
#[derive(Clone, Debug)]
struct Block {
    ln1: (Vec<f32>, Vec<f32>),
    c_attn: Dense,
    c_proj: Dense,
    ln2: (Vec<f32>, Vec<f32>),
    fc: Dense,
    proj: Dense,
}

/// The GPT.
#[derive(Clone, Debug)]
pub struct Gpt {
    /// Residual width.
    pub hidden: usize,
    /// Attention heads.
    pub n_head: usize,
    /// Output width.
    pub out_dim: usize,
    wte: Dense,
    wpe: Vec<f32>,
    blocks: Vec<Block>,
    ln_f: (Vec<f32>, Vec<f32>),
    lm_head: Dense,
}

/// The exact GELU `x/2 (1 + erf(x / sqrt 2))` (torch's `nn.GELU()`).
pub fn gelu(x: f32) -> f32 {
    let x = x as f64;
    (0.5 * x * (1.0 + libm::erf(x * std::f64::consts::FRAC_1_SQRT_2))) as f32
}

fn ln(t: &mut Tensors, name: &str, dim: usize) -> Result<(Vec<f32>, Vec<f32>)> {
    Ok((
        t.take(&format!("{name}.weight"), &[dim])?,
        t.take(&format!("{name}.bias"), &[dim])?,
    ))
}

fn linear(t: &mut Tensors, name: &str, din: usize, dout: usize, bias: bool) -> Result<Dense> {
    let w = t.take(&format!("{name}.weight"), &[dout, din])?;
    let b = if bias {
        Some(t.take(&format!("{name}.bias"), &[dout])?)
    } else {
        None
    };
    Ok(Dense::from_torch(&w, b.as_deref(), din, dout))
}

impl Gpt {
    /// Takes the GPT's tensors under `prefix` (`vqbet.policy`).
    pub fn load(
        t: &mut Tensors,
        prefix: &str,
        (input, hidden, out_dim): (usize, usize, usize),
        n_layer: usize,
        n_head: usize,
        block_size: usize,
    ) -> Result<Gpt> {
        let p = format!("{prefix}.transformer");
        let wte = linear(t, &format!("{p}.wte"), input, hidden, true)?;
        let wpe = t.take(&format!("{p}.wpe.weight"), &[block_size, hidden])?;
        let mut blocks = Vec::with_capacity(n_layer);
        for i in 0..n_layer {
            let b = format!("{p}.h.{i}");
            t.skip(&format!("{b}.attn.bias"), &[1, 1, block_size, block_size])?;
            blocks.push(Block {
                ln1: ln(t, &format!("{b}.ln_1"), hidden)?,
                c_attn: linear(t, &format!("{b}.attn.c_attn"), hidden, 3 * hidden, true)?,
                c_proj: linear(t, &format!("{b}.attn.c_proj"), hidden, hidden, true)?,
                ln2: ln(t, &format!("{b}.ln_2"), hidden)?,
                fc: linear(t, &format!("{b}.mlp.0"), hidden, 4 * hidden, true)?,
                proj: linear(t, &format!("{b}.mlp.2"), 4 * hidden, hidden, true)?,
            });
        }
        Ok(Gpt {
            hidden,
            n_head,
            out_dim,
            wte,
            wpe,
            blocks,
            ln_f: ln(t, &format!("{p}.ln_f"), hidden)?,
            lm_head: linear(t, &format!("{prefix}.lm_head"), hidden, out_dim, false)?,
        })
    }

    /// Outputs (`seqs * len x out_dim`) of `seqs` sequences of `len` tokens (`seqs * len x input`).
    pub fn forward(&self, tokens: &[f32], seqs: usize, len: usize) -> Vec<f32> {
        self.run(tokens, seqs, len, false)
    }

    /// The outputs of the last token of each sequence only (`seqs x out_dim`): the same bits as the
    /// corresponding rows of [`forward`](Self::forward), without the last block's attention output,
    /// MLP and head on the other tokens.
    pub fn forward_last(&self, tokens: &[f32], seqs: usize, len: usize) -> Vec<f32> {
        self.run(tokens, seqs, len, true)
    }

    fn run(&self, tokens: &[f32], seqs: usize, len: usize, last_only: bool) -> Vec<f32> {
        let (h, rows) = (self.hidden, seqs * len);
        let mut x = vec![0.0; rows * h];
        self.wte.forward(tokens, rows, &mut x);
        for s in 0..seqs {
            for i in 0..len {
                for (v, &p) in x[(s * len + i) * h..][..h]
                    .iter_mut()
                    .zip(&self.wpe[i * h..(i + 1) * h])
                {
                    *v += p;
                }
            }
        }
        let mut a = vec![0.0; rows * h];
        let mut qkv = vec![0.0; rows * 3 * h];
        for (l, b) in self.blocks.iter().enumerate() {
            layer_norm(&x, &b.ln1.0, &b.ln1.1, h, &mut a);
            b.c_attn.forward(&a, rows, &mut qkv);
            // The last block of a last-token pass keeps only the rows it still needs.
            let first = if last_only && l + 1 == self.blocks.len() {
                len - 1
            } else {
                0
            };
            if first > 0 {
                x = (0..seqs)
                    .flat_map(|s| x[(s * len + first) * h..(s + 1) * len * h].to_vec())
                    .collect();
            }
            let r = seqs * (len - first);
            let mut y = vec![0.0; r * h];
            self.attention(&qkv, seqs, len, first, &mut y);
            let mut o = vec![0.0; r * h];
            b.c_proj.forward(&y, r, &mut o);
            x.iter_mut().zip(&o).for_each(|(x, o)| *x += o);
            a.resize(r * h, 0.0);
            layer_norm(&x, &b.ln2.0, &b.ln2.1, h, &mut a);
            let mut f = vec![0.0; r * 4 * h];
            b.fc.forward(&a, r, &mut f);
            f.iter_mut().for_each(|v| *v = gelu(*v));
            b.proj.forward(&f, r, &mut o);
            x.iter_mut().zip(&o).for_each(|(x, o)| *x += o);
        }
        let r = x.len() / h;
        a.resize(r * h, 0.0);
        layer_norm(&x, &self.ln_f.0, &self.ln_f.1, h, &mut a);
        let mut out = vec![0.0; r * self.out_dim];
        self.lm_head.forward(&a, r, &mut out);
        out
    }

    /// Causal multi-head attention of `q, k, v` (`rows x 3h`, torch's `split` order) into `y`, for
    /// the queries `first..len` of each sequence.
    fn attention(&self, qkv: &[f32], seqs: usize, len: usize, first: usize, y: &mut [f32]) {
        let (h, nh) = (self.hidden, self.n_head);
        let hs = h / nh;
        let scale = 1.0 / (hs as f32).sqrt();
        let mut w = vec![0.0f64; len];
        for s in 0..seqs {
            let row = |i: usize| &qkv[(s * len + i) * 3 * h..][..3 * h];
            for head in 0..nh {
                for i in first..len {
                    let q = &row(i)[head * hs..][..hs];
                    // Plain products (no FMA: scalar code rounds the same on every CPU).
                    for j in 0..=i {
                        let k = &row(j)[h + head * hs..][..hs];
                        w[j] = (q.iter().zip(k).fold(0.0f32, |acc, (a, b)| acc + a * b) * scale)
                            as f64;
                    }
                    let m = w[..=i].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    let mut sum = 0.0f64;
                    for wj in &mut w[..=i] {
                        *wj = (*wj - m).exp();
                        sum += *wj;
                    }
                    let out = &mut y[(s * (len - first) + i - first) * h + head * hs..][..hs];
                    for (e, o) in out.iter_mut().enumerate() {
                        let mut acc = 0.0f64;
                        for j in 0..=i {
                            acc += w[j] * row(j)[2 * h + head * hs + e] as f64;
                        }
                        *o = (acc / sum) as f32;
                    }
                }
            }
        }
    }
}
