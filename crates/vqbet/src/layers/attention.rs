//! Multi-head causal self-attention (nanoGPT `CausalSelfAttention`, docs/reference/vqbet.md §1.4).
//!
//! `qkv = x W_attn + b_attn` is split into `n_head` heads of width `hd = dim / n_head`; for each sequence
//! and head, `P = softmax(mask(Q K^T / sqrt(hd)))` with the causal mask (token `i` attends to `j <= i`),
//! `y = (P * M) V` where `M` is an optional dropout mask, then `out = y W_proj + b_proj`.
//! The sequences are short (5 tokens), so the per-head products are plain loops; the two projections,
//! which hold the FLOPs, are [`Linear`] layers batched over all tokens.
//!
//! Backward of the core: `dV += P'^T dy`, `dP' = dy V^T`, `dP = dP' * M`,
//! `dS = P * (dP - rowsum(dP * P))`, `dQ = dS K / sqrt(hd)`, `dK = dS^T Q / sqrt(hd)`.

use super::Linear;
use crate::float::Float;
use crate::params::ParamLayout;

/// Longest sequence the attention kernels accept (the config validates `gpt.block_size` against it).
pub const MAX_TOKENS: usize = 64;

/// Causal self-attention block: input projection to Q, K, V, attention, output projection.
#[derive(Clone, Debug, PartialEq)]
pub struct CausalSelfAttention {
    /// `dim -> 3 dim` (Q, K, V concatenated, as nanoGPT's `c_attn`).
    pub c_attn: Linear,
    /// `dim -> dim` output projection.
    pub c_proj: Linear,
    /// Number of heads.
    pub n_head: usize,
    /// Model width.
    pub dim: usize,
}

impl CausalSelfAttention {
    /// Registers `{name}.c_attn` and `{name}.c_proj`.
    pub fn new(layout: &mut ParamLayout, name: &str, dim: usize, n_head: usize) -> Self {
        assert_eq!(dim % n_head, 0, "dim must be divisible by n_head");
        let c_attn = Linear::new(layout, &format!("{name}.c_attn"), dim, 3 * dim, true);
        let c_proj = Linear::new(layout, &format!("{name}.c_proj"), dim, dim, true);
        CausalSelfAttention {
            c_attn,
            c_proj,
            n_head,
            dim,
        }
    }

    fn head_dim(&self) -> usize {
        self.dim / self.n_head
    }

    /// Attention core: `qkv [seqs*t, 3 dim] -> y [seqs*t, dim]`, saving `probs [seqs, n_head, t, t]`
    /// (zeros above the diagonal). `mask`, if given, multiplies the probabilities (attention dropout).
    #[inline(always)] // so that inference can compile it inside a SIMD-dispatched function
    pub fn core_forward<T: Float>(
        &self,
        qkv: &[T],
        y: &mut [T],
        probs: &mut [T],
        mask: Option<&[T]>,
        seqs: usize,
        t: usize,
    ) {
        let (c, nh, hd) = (self.dim, self.n_head, self.head_dim());
        let scale = T::ONE / T::from_usize(hd).sqrt();
        let w = 3 * c;
        for s in 0..seqs {
            let base = s * t;
            for h in 0..nh {
                let pbase = (s * nh + h) * t * t;
                for i in 0..t {
                    let q = &qkv[(base + i) * w + h * hd..(base + i) * w + (h + 1) * hd];
                    let prow = &mut probs[pbase + i * t..pbase + (i + 1) * t];
                    let mut mx = T::from_f64(f64::NEG_INFINITY);
                    for j in 0..=i {
                        let k =
                            &qkv[(base + j) * w + c + h * hd..(base + j) * w + c + (h + 1) * hd];
                        let dot = crate::tensor::dot(q, k);
                        prow[j] = dot * scale;
                        mx = mx.max(prow[j]);
                    }
                    let mut sum = T::ZERO;
                    for j in 0..=i {
                        prow[j] = (prow[j] - mx).exp();
                        sum += prow[j];
                    }
                    let inv = T::ONE / sum;
                    for j in 0..=i {
                        prow[j] *= inv;
                    }
                    for j in i + 1..t {
                        prow[j] = T::ZERO;
                    }
                    let yr = &mut y[(base + i) * c + h * hd..(base + i) * c + (h + 1) * hd];
                    yr.fill(T::ZERO);
                    for j in 0..=i {
                        let pij = match mask {
                            Some(m) => prow[j] * m[pbase + i * t + j],
                            None => prow[j],
                        };
                        let v = &qkv[(base + j) * w + 2 * c + h * hd
                            ..(base + j) * w + 2 * c + (h + 1) * hd];
                        for (o, &vv) in yr.iter_mut().zip(v) {
                            *o += pij * vv;
                        }
                    }
                }
            }
        }
    }

    /// Backward of [`core_forward`](Self::core_forward): writes `dqkv` (overwritten) from `dy`.
    pub fn core_backward<T: Float>(
        &self,
        qkv: &[T],
        probs: &[T],
        mask: Option<&[T]>,
        dy: &[T],
        dqkv: &mut [T],
        seqs: usize,
        t: usize,
    ) {
        let (c, nh, hd) = (self.dim, self.n_head, self.head_dim());
        let scale = T::ONE / T::from_usize(hd).sqrt();
        let w = 3 * c;
        dqkv[..seqs * t * w].fill(T::ZERO);
        assert!(t <= MAX_TOKENS, "sequence longer than {MAX_TOKENS}");
        let mut dp = [T::ZERO; MAX_TOKENS];
        for s in 0..seqs {
            let base = s * t;
            for h in 0..nh {
                let pbase = (s * nh + h) * t * t;
                for i in 0..t {
                    let dyr = &dy[(base + i) * c + h * hd..(base + i) * c + (h + 1) * hd];
                    let prow = &probs[pbase + i * t..pbase + (i + 1) * t];
                    // dP'_ij = dy_i . v_j ; dV_j += P'_ij dy_i
                    for j in 0..=i {
                        let voff = (base + j) * w + 2 * c + h * hd;
                        let v = &qkv[voff..voff + hd];
                        let m = mask.map_or(T::ONE, |m| m[pbase + i * t + j]);
                        dp[j] = crate::tensor::dot(dyr, v) * m;
                        let pij = prow[j] * m;
                        let dv = &mut dqkv[voff..voff + hd];
                        for (o, &g) in dv.iter_mut().zip(dyr) {
                            *o += pij * g;
                        }
                    }
                    let dot: T = (0..=i).map(|j| prow[j] * dp[j]).sum();
                    let qoff = (base + i) * w + h * hd;
                    for j in 0..=i {
                        let ds = prow[j] * (dp[j] - dot) * scale;
                        let koff = (base + j) * w + c + h * hd;
                        for e in 0..hd {
                            let (qe, ke) = (qkv[qoff + e], qkv[koff + e]);
                            dqkv[qoff + e] += ds * ke;
                            dqkv[koff + e] += ds * qe;
                        }
                    }
                }
            }
        }
    }
}
