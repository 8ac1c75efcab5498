//! Inference forward of the GPT and the heads for many observation windows at once.
//!
//! Same mathematics as [`Gpt::forward`] and [`Mlp::forward`] without dropout, with three differences
//! that matter for rollouts:
//! * every product is a [`linear_rows`] call, whose per-row rounding does not depend on the number of
//!   rows, so a window's chunks are bit-identical whichever windows share its batch;
//! * only the last token of each window reaches the heads, so the last block's attention output
//!   projection, MLP, `ln_f` and `lm_head` run on that token only (causal attention: earlier tokens'
//!   outputs do not feed it), saving ~17 % of the `cpu` model's FLOPs;
//! * GELU, LayerNorm and the attention core run inside pulp's SIMD dispatch, so their loops vectorise
//!   at the CPU's full width (same operations, same bits as the training layers);
//! * activations live in a few buffers reused by every block (no per-block training cache), so they
//!   stay in cache.

use crate::config::OBS_DIM;
use crate::gpt::Gpt;
use crate::layers::relu::relu_forward;
use crate::layers::{LayerNorm, Linear, Mlp};
use crate::rowkernel::linear_rows;
use crate::tensor::ensure_len;
use pulp::{Simd, WithSimd};

/// Scratch of [`gpt_last_tokens`] and [`mlp_forward`]; grows to the largest batch seen, then reused.
#[derive(Clone, Debug, Default)]
pub struct InferCache {
    h: Vec<f32>,
    ln: Vec<f32>,
    xhat: Vec<f32>,
    rstd: Vec<f32>,
    qkv: Vec<f32>,
    probs: Vec<f32>,
    att: Vec<f32>,
    tmp: Vec<f32>,
    fc: Vec<f32>,
    act: Vec<f32>,
    /// Output features of the last token of each window, `[seqs, output_dim]`.
    pub out: Vec<f32>,
}

fn linear(l: &Linear, p: &[f32], x: &[f32], y: &mut [f32], rows: usize) {
    let b = l.b.map(|b| &p[b..b + l.dout]);
    linear_rows(
        &x[..rows * l.din],
        l.weight(p),
        b,
        &mut y[..rows * l.dout],
        rows,
        l.din,
        l.dout,
    );
}

fn layer_norm(ln: &LayerNorm, p: &[f32], x: &[f32], y: &mut [f32], c: &mut Scr<'_>, rows: usize) {
    let d = ln.dim;
    ensure_len(c.xhat, rows * d);
    ensure_len(c.rstd, rows);
    struct Op<'a> {
        ln: &'a LayerNorm,
        p: &'a [f32],
        x: &'a [f32],
        y: &'a mut [f32],
        xhat: &'a mut [f32],
        rstd: &'a mut [f32],
        rows: usize,
    }
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _simd: S) {
            let Op {
                ln,
                p,
                x,
                y,
                xhat,
                rstd,
                rows,
            } = self;
            ln.forward(p, x, y, xhat, rstd, rows);
        }
    }
    crate::simd::arch().dispatch(Op {
        ln,
        p,
        x: &x[..rows * d],
        y: &mut y[..rows * d],
        xhat: &mut c.xhat[..],
        rstd: &mut c.rstd[..],
        rows,
    });
}

/// The attention core (plain loops over 5 tokens) compiled for the CPU's SIMD width.
fn attention(
    attn: &crate::layers::CausalSelfAttention,
    qkv: &[f32],
    y: &mut [f32],
    probs: &mut [f32],
    seqs: usize,
    t: usize,
) {
    struct Op<'a>(
        &'a crate::layers::CausalSelfAttention,
        &'a [f32],
        &'a mut [f32],
        &'a mut [f32],
        usize,
        usize,
    );
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _simd: S) {
            let Op(a, qkv, y, probs, seqs, t) = self;
            a.core_forward(qkv, y, probs, None, seqs, t);
        }
    }
    crate::simd::arch().dispatch(Op(attn, qkv, y, probs, seqs, t));
}

struct Scr<'a> {
    xhat: &'a mut Vec<f32>,
    rstd: &'a mut Vec<f32>,
}

fn add_into(h: &mut [f32], x: &[f32]) {
    for (a, &b) in h.iter_mut().zip(x) {
        *a += b;
    }
}

/// GPT forward of `seqs` windows of `t` tokens (`x [seqs * t, OBS_DIM]`, normalised); writes the
/// output features of each window's last token into `c.out [seqs, output_dim]`.
pub fn gpt_last_tokens(gpt: &Gpt, p: &[f32], x: &[f32], seqs: usize, t: usize, c: &mut InferCache) {
    let rows = seqs * t;
    let d = gpt.n_embd;
    let od = gpt.output_dim();
    for v in [&mut c.h, &mut c.ln, &mut c.att, &mut c.tmp] {
        ensure_len(v, rows * d);
    }
    ensure_len(&mut c.qkv, rows * 3 * d);
    ensure_len(&mut c.fc, rows * 4 * d);
    ensure_len(&mut c.act, rows * 4 * d);
    ensure_len(&mut c.out, seqs * od);
    let InferCache {
        h,
        ln,
        xhat,
        rstd,
        qkv,
        probs,
        att,
        tmp,
        fc,
        act,
        out,
    } = c;
    let mut scr = Scr { xhat, rstd };
    linear(&gpt.wte, p, &x[..rows * OBS_DIM], h, rows);
    gpt.wpe.forward_add(p, &mut h[..rows * d], seqs, t);
    let n_blocks = gpt.blocks.len();
    for (i, b) in gpt.blocks.iter().enumerate() {
        layer_norm(&b.ln_1, p, h, ln, &mut scr, rows);
        linear(&b.attn.c_attn, p, ln, qkv, rows);
        ensure_len(probs, seqs * b.attn.n_head * t * t);
        attention(
            &b.attn,
            &qkv[..rows * 3 * d],
            &mut att[..rows * d],
            probs,
            seqs,
            t,
        );
        // From here on the last block only needs each window's last token: gather those rows of the
        // attention output and of the residual stream to the front and continue on `seqs` rows.
        let r = if i + 1 == n_blocks {
            for s in 0..seqs {
                let last = s * t + t - 1;
                att.copy_within(last * d..(last + 1) * d, s * d);
                h.copy_within(last * d..(last + 1) * d, s * d);
            }
            seqs
        } else {
            rows
        };
        linear(&b.attn.c_proj, p, att, tmp, r);
        add_into(&mut h[..r * d], &tmp[..r * d]);
        layer_norm(&b.ln_2, p, h, ln, &mut scr, r);
        linear(&b.c_fc, p, ln, fc, r);
        gelu_fast(&fc[..r * 4 * d], &mut act[..r * 4 * d]);
        linear(&b.c_proj, p, act, tmp, r);
        add_into(&mut h[..r * d], &tmp[..r * d]);
    }
    if n_blocks == 0 {
        for s in 0..seqs {
            let last = s * t + t - 1;
            h.copy_within(last * d..(last + 1) * d, s * d);
        }
    }
    layer_norm(&gpt.ln_f, p, h, ln, &mut scr, seqs);
    linear(&gpt.lm_head, p, ln, out, seqs);
}

/// Forward of a ReLU MLP on `rows` rows of `x`; hidden activations go to `hidden` (resized), the result
/// to `out[..rows * dout]` (resized).
pub fn mlp_forward(
    mlp: &Mlp,
    p: &[f32],
    x: &[f32],
    rows: usize,
    hidden: &mut [Vec<f32>; 2],
    out: &mut Vec<f32>,
) {
    let n = mlp.layers.len();
    ensure_len(out, rows * mlp.dout());
    let [a, b] = hidden;
    for (i, l) in mlp.layers.iter().enumerate() {
        let input: &[f32] = if i == 0 { x } else { a };
        if i + 1 == n {
            linear(l, p, input, out, rows);
        } else {
            ensure_len(b, rows * l.dout);
            linear(l, p, input, b, rows);
            relu_forward(&mut b[..rows * l.dout]);
            std::mem::swap(a, b);
        }
    }
}

/// [`gelu_forward`](crate::layers::gelu::gelu_forward) for `f32`, compiled inside a SIMD-dispatched
/// function: the same operations (so the same bits), at the CPU's full vector width instead of the
/// baseline SSE2 a plain loop gets.
pub fn gelu_fast(x: &[f32], y: &mut [f32]) {
    struct Op<'a>(&'a [f32], &'a mut [f32]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _simd: S) {
            crate::layers::gelu::gelu_forward(self.0, self.1);
        }
    }
    assert_eq!(x.len(), y.len());
    crate::simd::arch().dispatch(Op(x, y));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatched_gelu_gives_the_bits_of_the_training_gelu() {
        let xs: Vec<f32> = (-40_000..=40_000).map(|i| i as f32 * 2.5e-4).collect();
        let mut got = vec![0.0f32; xs.len()];
        let mut want = vec![0.0f32; xs.len()];
        gelu_fast(&xs, &mut got);
        crate::layers::gelu::gelu_forward(&xs, &mut want);
        for ((g, w), x) in got.iter().zip(&want).zip(&xs) {
            assert_eq!(g.to_bits(), w.to_bits(), "gelu({x}): {g} vs {w}");
        }
        // An element's value does not depend on the slice it is computed in (vector body vs tail).
        let mut one = [0.0f32];
        for i in [0, 7, 8, 1001, xs.len() - 1] {
            gelu_fast(&xs[i..i + 1], &mut one);
            assert_eq!(one[0].to_bits(), got[i].to_bits());
        }
    }
}
