//! Phase-2 forward/backward of GPT + heads on one shard of observation windows.
//!
//! GPT over all tokens, both heads on every token (all tokens are supervised, docs/reference/vqbet.md
//! §1.2), then the loss of [`loss::bet_loss`](crate::loss::bet_loss), then backward through heads and
//! GPT. The caller owns a [`PriorCache`] sized for the shard, so the training loop does not allocate.

use crate::config::ValidConfig;
use crate::float::Float;
use crate::gpt::GptCache;
use crate::layers::MlpCache;
use crate::loss::{LossBatch, LossSums, bet_loss};
use crate::model::PriorArch;
use crate::tensor::{Accum, ensure_len};

/// Activations and scratch of one shard.
#[derive(Clone, Debug, Default)]
pub struct PriorCache<T> {
    /// GPT activations.
    pub gpt: GptCache<T>,
    /// Bin-head activations (`out` = logits).
    pub bin: MlpCache<T>,
    /// Offset-head activations (`out` = offsets).
    pub off: MlpCache<T>,
    d_logits: Vec<T>,
    d_offsets: Vec<T>,
    df: Vec<T>,
    scratch: Vec<T>,
    /// Codes the offsets were read at in the last call `[rows, G]`.
    pub used_codes: Vec<u16>,
}

/// Inputs of one shard.
pub struct ShardInputs<'a, T> {
    /// Normalised observations `[seqs * t, OBS_DIM]`.
    pub obs: &'a [T],
    /// Target chunks, pixels `[seqs * t, chunk_dim]`.
    pub target_chunks: &'a [T],
    /// Ground-truth codes `[seqs * t, G]`.
    pub target_codes: &'a [u16],
    /// Sequences (windows).
    pub seqs: usize,
    /// Tokens per sequence.
    pub t: usize,
}

impl PriorArch {
    /// A cache for `seqs` windows of `t` tokens.
    pub fn cache<T: Float>(&self, seqs: usize, t: usize) -> PriorCache<T> {
        let mut c = PriorCache::default();
        self.resize_cache(&mut c, seqs, t);
        c
    }

    /// Resizes `c` for `seqs x t` tokens.
    pub fn resize_cache<T: Float>(&self, c: &mut PriorCache<T>, seqs: usize, t: usize) {
        let rows = seqs * t;
        let h = &self.heads;
        self.gpt.resize_cache(&mut c.gpt, seqs, t);
        h.bin.resize_cache(&mut c.bin, rows);
        h.offset.resize_cache(&mut c.off, rows);
        ensure_len(&mut c.d_logits, rows * h.layers * h.codes);
        ensure_len(&mut c.d_offsets, rows * h.layers * h.codes * h.chunk_dim);
        ensure_len(&mut c.df, rows * self.gpt.output_dim());
        ensure_len(&mut c.scratch, h.codes);
        c.used_codes.resize(rows * h.layers, 0);
    }

    /// Loss of one shard and, if `backward`, its parameter gradients accumulated into `grads`.
    /// `rng` draws dropout masks (only if `dropout` and `gpt.dropout > 0`) and the sampled codes of the
    /// offset loss.
    pub fn loss_grad<T: Float, R: rand::Rng + ?Sized>(
        &self,
        cfg: &ValidConfig,
        params: &[T],
        grads: &mut [T],
        inp: &ShardInputs<'_, T>,
        decode_table: &[T],
        total_rows: usize,
        c: &mut PriorCache<T>,
        rng: &mut R,
        dropout: bool,
        backward: bool,
    ) -> LossSums {
        let rows = inp.seqs * inp.t;
        self.resize_cache(c, inp.seqs, inp.t);
        let dropout = dropout && cfg.gpt.dropout > 0.0;
        self.gpt.forward(
            params,
            inp.obs,
            &mut c.gpt,
            if dropout { Some(&mut *rng) } else { None },
        );
        let f = &c.gpt.out[..rows * self.gpt.output_dim()];
        self.heads.bin.forward(params, f, &mut c.bin, rows);
        self.heads.offset.forward(params, f, &mut c.off, rows);
        let batch = LossBatch {
            logits: &c.bin.out,
            offsets: &c.off.out,
            target_codes: inp.target_codes,
            target_chunks: inp.target_chunks,
            decode_table,
            rows,
            total_rows,
            layers: self.heads.layers,
            codes: self.heads.codes,
            chunk_dim: self.heads.chunk_dim,
        };
        let sums = bet_loss(
            &cfg.loss,
            &batch,
            rng,
            &mut c.d_logits,
            &mut c.d_offsets,
            &mut c.scratch,
            &mut c.used_codes,
        );
        if backward {
            let PriorCache {
                gpt,
                bin,
                off,
                d_logits,
                d_offsets,
                df,
                ..
            } = c;
            let f = &gpt.out[..rows * self.gpt.output_dim()];
            self.heads.bin.backward(
                params,
                grads,
                f,
                d_logits,
                bin,
                Some((&mut df[..], Accum::Replace)),
                rows,
            );
            self.heads.offset.backward(
                params,
                grads,
                f,
                d_offsets,
                off,
                Some((&mut df[..], Accum::Add)),
                rows,
            );
            self.gpt.backward(params, grads, inp.obs, df, gpt, dropout);
        }
        sums
    }
}
