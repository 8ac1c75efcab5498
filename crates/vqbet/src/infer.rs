//! Inference forward of the GPT and the heads for many observation windows at once.
//!
//! Same mathematics as [`Gpt::forward`] and [`Mlp::forward`] without dropout, with three differences
//! that matter for rollouts:
//! * every product is a [`linear_rows`] call, whose per-row rounding does not depend on the number of
//!   rows, so a window's chunks are bit-identical whichever windows share its batch;
//! * only the last token of each window reaches the heads, so the last block's attention output
//!   projection, MLP, `ln_f` and `lm_head` run on that token only (causal attention: earlier tokens'
//!   outputs do not feed it), saving ~17 % of the `cpu` model's FLOPs;
//! * GELU uses a rational `tanh` ([`tanh_fast`], within 3e-7 of `f32::tanh`) that vectorises: libm's
//!   `tanh` on the `4 n_embd` MLP activations cost more than all the matrix products;
//! * activations live in a few buffers reused by every block (no per-block training cache), so they
//!   stay in cache.

use crate::config::OBS_DIM;
use crate::gpt::Gpt;
use crate::layers::relu::relu_forward;
use crate::layers::{LayerNorm, Linear, Mlp};
use crate::rowkernel::linear_rows;
use crate::tensor::ensure_len;
use pulp::{Arch, Simd, WithSimd};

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

fn layer_norm(ln: &LayerNorm, p: &[f32], x: &[f32], y: &mut [f32], c: &mut Scr, rows: usize) {
    let d = ln.dim;
    ensure_len(c.xhat, rows * d);
    ensure_len(c.rstd, rows);
    ln.forward(
        p,
        &x[..rows * d],
        &mut y[..rows * d],
        &mut c.xhat[..],
        &mut c.rstd[..],
        rows,
    );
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
        b.attn.core_forward(
            &qkv[..rows * 3 * d],
            &mut att[..rows * d],
            probs,
            None,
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

/// `tanh` as a ratio of odd and even polynomials on `[-7.9, 7.9]` (clamped outside, where `tanh` is
/// 1 to `f32` precision); coefficients of Eigen's `ptanh_float`. Plain `+ * /` in a fixed order, so the
/// value of an element does not depend on its neighbours or on vectorisation.
#[inline(always)]
pub fn tanh_fast(x: f32) -> f32 {
    const A: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-7.905_311, 7.905_311);
    let x2 = x * x;
    let mut p = A[6];
    for a in A[..6].iter().rev() {
        p = x2 * p + a;
    }
    let p = x * p;
    let q = ((x2 * B[3] + B[2]) * x2 + B[1]) * x2 + B[0];
    p / q
}

/// `y = 0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3)))` with [`tanh_fast`], vectorised.
pub fn gelu_fast(x: &[f32], y: &mut [f32]) {
    struct Op<'a>(&'a [f32], &'a mut [f32]);
    impl WithSimd for Op<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: Simd>(self, _simd: S) {
            const C: f32 = 0.797_884_6; // sqrt(2 / pi)
            const A: f32 = 0.044_715;
            for (o, &v) in self.1.iter_mut().zip(self.0) {
                let t = tanh_fast(C * (v + A * v * v * v));
                *o = 0.5 * v * (1.0 + t);
            }
        }
    }
    assert_eq!(x.len(), y.len());
    Arch::new().dispatch(Op(x, y));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_tanh_and_gelu_match_libm() {
        let xs: Vec<f32> = (-40_000..=40_000).map(|i| i as f32 * 2.5e-4).collect();
        for &x in &xs {
            assert!((tanh_fast(x) - x.tanh()).abs() <= 3e-7, "tanh({x})");
        }
        assert_eq!(tanh_fast(100.0), 1.0);
        assert_eq!(tanh_fast(-100.0), -1.0);
        let mut got = vec![0.0f32; xs.len()];
        let mut want = vec![0.0f32; xs.len()];
        gelu_fast(&xs, &mut got);
        crate::layers::gelu::gelu_forward(&xs, &mut want);
        for ((g, w), x) in got.iter().zip(&want).zip(&xs) {
            assert!((g - w).abs() <= 1e-6 * w.abs().max(1.0), "gelu({x}): {g} vs {w}");
        }
        // An element's value does not depend on the slice it is computed in (vector body vs tail).
        let mut one = [0.0f32];
        for i in [0, 7, 8, 1001, xs.len() - 1] {
            gelu_fast(&xs[i..i + 1], &mut one);
            assert_eq!(one[0].to_bits(), got[i].to_bits());
        }
    }
}
