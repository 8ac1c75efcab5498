//! LeRobot's `VQBeTHead` at evaluation (`docs/reference/vqbet.md` §2.3, §2.5): single linear code
//! and offset heads on a GPT output, and the residual VQ-VAE's decoder.
//!
//! * `map_to_cbet_preds_bin`: `G x C` logits (layer-major); codes are drawn from
//!   `softmax(logits_g / T)`, one independent draw per layer.
//! * `map_to_cbet_preds_offset`: `G x C x (W A)` offsets; the offsets of the drawn codes are summed.
//! * The chunk is `decoder(e_0[c_0] + e_1[c_1]) + (offset_0[c_0] + offset_1[c_1])`, `W x A` normalised
//!   actions. The decoder output depends on the codes only, so all `C^G` decoded chunks are computed
//!   once at load time (the same products as decoding on the fly).

use crate::config::{Config, RVQ_LAYERS};
use crate::dense::Dense;
use crate::error::{Error, Result};
use crate::weights::Tensors;

/// The heads and the decoder.
#[derive(Clone, Debug)]
pub struct Head {
    /// Codes per layer.
    pub codes: usize,
    /// Normalised values per chunk (`W x A`).
    pub chunk_values: usize,
    bins: Dense,
    offsets: Dense,
    /// Codebooks, `G x C x D`.
    pub codebooks: Vec<f32>,
    /// Decoded chunk of every code tuple (`c_0 * C + c_1`), `C^G x (W A)`.
    decoded: Vec<f32>,
    latent_dim: usize,
}

/// The head outputs of some query tokens.
#[derive(Clone, Debug, Default)]
pub struct HeadOutputs {
    /// `rows x G x C` logits.
    pub logits: Vec<f32>,
    /// `rows x G x C x (W A)` offsets.
    pub offsets: Vec<f32>,
}

fn mlp3(t: &mut Tensors, p: &str, dims: [usize; 4]) -> Result<[Dense; 3]> {
    let mut layers = Vec::new();
    for (i, idx) in [0, 2, 4].into_iter().enumerate() {
        let w = t.take(&format!("{p}.{idx}.weight"), &[dims[i + 1], dims[i]])?;
        let b = t.take(&format!("{p}.{idx}.bias"), &[dims[i + 1]])?;
        layers.push(Dense::from_torch(&w, Some(&b), dims[i], dims[i + 1]));
    }
    let [a, b, c]: [Dense; 3] = layers.try_into().expect("three layers");
    Ok([a, b, c])
}

fn relu(x: &mut [f32]) {
    x.iter_mut().filter(|v| **v < 0.0).for_each(|v| *v = 0.0);
}

impl Head {
    /// Takes the head's tensors under `prefix` (`vqbet.action_head`).
    pub fn load(t: &mut Tensors, prefix: &str, cfg: &Config) -> Result<Head> {
        let (g, c, d, hid) = (
            RVQ_LAYERS,
            cfg.vqvae_n_embed,
            cfg.vqvae_embedding_dim,
            cfg.vqvae_enc_hidden_dim,
        );
        let wa = cfg.action_chunk_size * cfg.action_dim;
        let out = cfg.gpt_output_dim;
        let vq = format!("{prefix}.vqvae_model");
        if !t.take_flag(&format!("{vq}.discretized"))? {
            return Err(Error::tensor(
                t.path(),
                &format!("{vq}.discretized"),
                "false: the residual VQ was never trained (not a phase-2 checkpoint)",
            ));
        }
        t.take_flag(&format!("{vq}.vq_layer.freeze_codebook"))?;
        let bw = t.take(
            &format!("{prefix}.map_to_cbet_preds_bin.0.weight"),
            &[g * c, out],
        )?;
        let bb = t.take(&format!("{prefix}.map_to_cbet_preds_bin.0.bias"), &[g * c])?;
        let ow = t.take(
            &format!("{prefix}.map_to_cbet_preds_offset.0.weight"),
            &[g * c * wa, out],
        )?;
        let ob = t.take(
            &format!("{prefix}.map_to_cbet_preds_offset.0.bias"),
            &[g * c * wa],
        )?;
        // The encoder only makes training targets.
        for (i, (din, dout)) in [(wa, hid), (hid, hid), (hid, d)].into_iter().enumerate() {
            t.skip(&format!("{vq}.encoder.{}.weight", 2 * i), &[dout, din])?;
            t.skip(&format!("{vq}.encoder.{}.bias", 2 * i), &[dout])?;
        }
        let decoder = mlp3(t, &format!("{vq}.decoder"), [d, hid, hid, wa])?;
        let mut codebooks = Vec::with_capacity(g * c * d);
        for layer in 0..g {
            let cb = format!("{vq}.vq_layer.layers.{layer}._codebook");
            codebooks.extend(t.take(&format!("{cb}.embed"), &[1, c, d])?);
            // EMA training state of the codebook.
            t.skip(&format!("{cb}.initted"), &[1])?;
            t.skip(&format!("{cb}.cluster_size"), &[1, c])?;
            t.skip(&format!("{cb}.embed_avg"), &[1, c, d])?;
        }
        let tuples = c.pow(g as u32);
        let mut latents = vec![0.0f32; tuples * d];
        for tuple in 0..tuples {
            let row = &mut latents[tuple * d..(tuple + 1) * d];
            let mut rest = tuple;
            let mut idx = [0usize; RVQ_LAYERS];
            for layer in (0..g).rev() {
                idx[layer] = rest % c;
                rest /= c;
            }
            for layer in 0..g {
                let e = &codebooks[(layer * c + idx[layer]) * d..][..d];
                row.iter_mut().zip(e).for_each(|(r, e)| *r += e);
            }
        }
        let (mut h1, mut h2) = (vec![0.0; tuples * hid], vec![0.0; tuples * hid]);
        let mut decoded = vec![0.0; tuples * wa];
        decoder[0].forward(&latents, tuples, &mut h1);
        relu(&mut h1);
        decoder[1].forward(&h1, tuples, &mut h2);
        relu(&mut h2);
        decoder[2].forward(&h2, tuples, &mut decoded);
        Ok(Head {
            codes: c,
            chunk_values: wa,
            bins: Dense::from_torch(&bw, Some(&bb), out, g * c),
            offsets: Dense::from_torch(&ow, Some(&ob), out, g * c * wa),
            codebooks,
            decoded,
            latent_dim: d,
        })
    }

    /// Codebook width.
    pub fn latent_dim(&self) -> usize {
        self.latent_dim
    }

    /// Logits and offsets of `rows` GPT outputs.
    pub fn forward(&self, features: &[f32], rows: usize) -> HeadOutputs {
        let g = RVQ_LAYERS;
        let mut out = HeadOutputs {
            logits: vec![0.0; rows * g * self.codes],
            offsets: vec![0.0; rows * g * self.codes * self.chunk_values],
        };
        self.bins.forward(features, rows, &mut out.logits);
        self.offsets.forward(features, rows, &mut out.offsets);
        out
    }

    /// The decoded chunk (normalised, before offsets) of `codes`.
    pub fn decoded(&self, codes: &[usize; RVQ_LAYERS]) -> &[f32] {
        let tuple = codes[0] * self.codes + codes[1];
        &self.decoded[tuple * self.chunk_values..][..self.chunk_values]
    }

    /// The normalised chunk of `codes` given one row's offsets (`G x C x (W A)`), into `out`.
    pub fn chunk(&self, offsets: &[f32], codes: &[usize; RVQ_LAYERS], out: &mut [f32]) {
        let wa = self.chunk_values;
        let dec = self.decoded(codes);
        let o0 = &offsets[codes[0] * wa..][..wa];
        let o1 = &offsets[(self.codes + codes[1]) * wa..][..wa];
        for e in 0..wa {
            out[e] = dec[e] + (o0[e] + o1[e]);
        }
    }

    /// The latent `e_0[c_0] + e_1[c_1]` of `codes`, into `out`.
    pub fn latent(&self, codes: &[usize; RVQ_LAYERS], out: &mut [f32]) {
        let d = self.latent_dim;
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.codebooks[codes[0] * d + i] + self.codebooks[(self.codes + codes[1]) * d + i];
        }
    }
}
