//! Layers with hand-written forward and backward passes.
//!
//! Each layer is a small `Copy`-free description (dimensions and parameter offsets into a
//! [`ParamLayout`](crate::params::ParamLayout)); activations and gradients live in caller-owned slices.
//! Backward passes accumulate parameter gradients (`+=`) into a gradient buffer laid out like the
//! parameters, so several shards or several uses of a layer can share one buffer.

pub mod attention;
pub mod dropout;
pub mod embedding;
pub mod gelu;
pub mod layer_norm;
pub mod linear;
pub mod mlp;
pub mod relu;

pub use attention::CausalSelfAttention;
pub use embedding::PositionalEmbedding;
pub use layer_norm::LayerNorm;
pub use linear::Linear;
pub use mlp::{Mlp, MlpCache};
