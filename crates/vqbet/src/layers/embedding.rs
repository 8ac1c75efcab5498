//! Learned positional embedding (GPT `wpe`): token `t` of every sequence gets row `t` added.
//!
//! The observation tokens themselves are continuous and enter through a [`Linear`](super::Linear)
//! (`wte`, docs/reference/vqbet.md §1.4), so this is the only lookup table of the model.

use crate::float::Float;
use crate::params::ParamLayout;

/// Positional embedding table `[block_size, dim]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionalEmbedding {
    /// Offset of the table.
    pub w: usize,
    /// Maximum sequence length.
    pub block_size: usize,
    /// Embedding width.
    pub dim: usize,
}

impl PositionalEmbedding {
    /// Registers `{name}.weight` `[block_size, dim]` (no weight decay).
    pub fn new(layout: &mut ParamLayout, name: &str, block_size: usize, dim: usize) -> Self {
        let w = layout.push(format!("{name}.weight"), &[block_size, dim], false, false);
        PositionalEmbedding { w, block_size, dim }
    }

    /// `h[(s, t), :] += wpe[t, :]` for `seqs` sequences of `t_len` tokens.
    pub fn forward_add<T: Float>(&self, p: &[T], h: &mut [T], seqs: usize, t_len: usize) {
        assert!(t_len <= self.block_size);
        let d = self.dim;
        for s in 0..seqs {
            for t in 0..t_len {
                let row = &mut h[(s * t_len + t) * d..(s * t_len + t + 1) * d];
                let e = &p[self.w + t * d..self.w + (t + 1) * d];
                for (v, &x) in row.iter_mut().zip(e) {
                    *v += x;
                }
            }
        }
    }

    /// `dwpe[t, :] += sum_s dh[(s, t), :]`.
    pub fn backward<T: Float>(&self, g: &mut [T], dh: &[T], seqs: usize, t_len: usize) {
        let d = self.dim;
        for s in 0..seqs {
            for t in 0..t_len {
                let row = &dh[(s * t_len + t) * d..(s * t_len + t + 1) * d];
                let e = &mut g[self.w + t * d..self.w + (t + 1) * d];
                for (v, &x) in e.iter_mut().zip(row) {
                    *v += x;
                }
            }
        }
    }
}
