//! Code and offset heads of VQ-BeT (docs/reference/vqbet.md §1.5, `sequentially_select = false`).
//!
//! Two ReLU MLPs read the GPT output of every token: the bin head gives `layers x codes` logits (one
//! categorical distribution per residual layer), the offset head gives `layers x codes x chunk_dim`
//! offsets in pixels, so that a chunk is `decode(sum_g e_g[c_g]) * act_scale + sum_g offset[g, c_g]`.

use crate::float::Float;
use crate::init::fill_uniform;
use crate::layers::Mlp;
use crate::params::ParamLayout;

/// The two heads.
#[derive(Clone, Debug, PartialEq)]
pub struct Heads {
    /// `output_dim -> hidden... -> layers * codes` logits.
    pub bin: Mlp,
    /// `output_dim -> hidden... -> layers * codes * chunk_dim` offsets.
    pub offset: Mlp,
    /// Residual layers `G`.
    pub layers: usize,
    /// Codes per layer `C`.
    pub codes: usize,
    /// Flattened chunk width.
    pub chunk_dim: usize,
}

impl Heads {
    /// Registers `bin_head.{i}` and `offset_head.{i}`.
    pub fn new(
        layout: &mut ParamLayout,
        din: usize,
        hidden: &[usize],
        layers: usize,
        codes: usize,
        chunk_dim: usize,
    ) -> Heads {
        let bin = Mlp::new(layout, "bin_head", din, hidden, layers * codes);
        let offset = Mlp::new(
            layout,
            "offset_head",
            din,
            hidden,
            layers * codes * chunk_dim,
        );
        Heads {
            bin,
            offset,
            layers,
            codes,
            chunk_dim,
        }
    }

    /// PyTorch's default `Linear` init: weights and biases `U(-1/sqrt(in), 1/sqrt(in))`.
    pub fn init<T: Float, R: rand::Rng + ?Sized>(&self, p: &mut [T], rng: &mut R) {
        for l in self.bin.layers.iter().chain(&self.offset.layers) {
            let bound = 1.0 / (l.din as f64).sqrt();
            fill_uniform(&mut p[l.w..l.w + l.din * l.dout], bound, rng);
            if let Some(b) = l.b {
                fill_uniform(&mut p[b..b + l.dout], bound, rng);
            }
        }
    }
}
