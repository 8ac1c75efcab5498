//! The complete VQ-BeT model: VQ-VAE (encoder, residual codebooks, decoder), GPT and heads, plus the
//! observation statistics it was trained with.
//!
//! Phase 1 trains [`VqVae`]; phase 2 trains the "prior" ([`PriorArch`]: GPT + heads) with the VQ-VAE
//! frozen. Both parameter sets are flat buffers (see [`params`](crate::params)).
//!
//! ```
//! use vqbet::{Params, data::ObsStats, model::VqBet};
//! let cfg = Params::tiny().check().unwrap();
//! let stats = ObsStats { min: [0.0; 20], max: [512.0; 20] };
//! let model = VqBet::<f32>::random(&cfg, stats, 7);
//! assert_eq!(model.prior_params.len(), model.prior.layout.len());
//! ```

use crate::config::ValidConfig;
use crate::data::ObsStats;
use crate::float::{Float, convert_slice};
use crate::gpt::Gpt;
use crate::heads::Heads;
use crate::params::ParamLayout;
use crate::rng::{Purpose, stream};
use crate::rvq::ResidualVq;
use crate::vqvae::VqVae;

/// Architecture of the phase-2 network: GPT and heads.
#[derive(Clone, Debug, PartialEq)]
pub struct PriorArch {
    /// Tensors of GPT and heads.
    pub layout: ParamLayout,
    /// The transformer.
    pub gpt: Gpt,
    /// Code and offset heads.
    pub heads: Heads,
}

impl PriorArch {
    /// The architecture for `cfg`.
    pub fn new(cfg: &ValidConfig) -> Self {
        let mut layout = ParamLayout::new();
        let gpt = Gpt::new(&mut layout, &cfg.gpt);
        let heads = Heads::new(
            &mut layout,
            cfg.gpt.output_dim,
            &cfg.heads.hidden,
            cfg.vqvae.layers,
            cfg.vqvae.codes,
            cfg.chunk_dim(),
        );
        PriorArch { layout, gpt, heads }
    }
}

/// A VQ-BeT policy model.
#[derive(Clone, Debug, PartialEq)]
pub struct VqBet<T> {
    /// Its configuration.
    pub cfg: ValidConfig,
    /// Phase-1 model.
    pub vqvae: VqVae<T>,
    /// GPT + heads architecture.
    pub prior: PriorArch,
    /// GPT + heads parameters.
    pub prior_params: Vec<T>,
    /// Observation normalisation.
    pub stats: ObsStats,
}

impl<T: Float> VqBet<T> {
    /// A model with the reference initialisation, drawn from the `(seed, Init)` stream.
    pub fn random(cfg: &ValidConfig, stats: ObsStats, seed: u64) -> Self {
        let mut vqvae = VqVae::new(cfg);
        vqvae.init(&mut stream(seed, Purpose::Init, 1, 0));
        let prior = PriorArch::new(cfg);
        let mut prior_params = vec![T::ZERO; prior.layout.len()];
        let mut rng = stream(seed, Purpose::Init, 2, 0);
        prior.gpt.init(&mut prior_params, &mut rng);
        prior.heads.init(&mut prior_params, &mut rng);
        VqBet {
            cfg: cfg.clone(),
            vqvae,
            prior,
            prior_params,
            stats,
        }
    }

    /// The same model in another float type.
    pub fn convert<U: Float>(&self) -> VqBet<U> {
        let r = &self.vqvae.rvq;
        VqBet {
            cfg: self.cfg.clone(),
            vqvae: VqVae {
                arch: self.vqvae.arch.clone(),
                params: convert_slice(&self.vqvae.params),
                rvq: ResidualVq {
                    layers: r.layers,
                    codes: r.codes,
                    dim: r.dim,
                    decay: r.decay,
                    eps: r.eps,
                    embed: convert_slice(&r.embed),
                    cluster_size: convert_slice(&r.cluster_size),
                    embed_avg: convert_slice(&r.embed_avg),
                },
            },
            prior: self.prior.clone(),
            prior_params: convert_slice(&self.prior_params),
            stats: self.stats.clone(),
        }
    }

    /// Trainable parameters of GPT + heads.
    pub fn prior_param_count(&self) -> usize {
        self.prior.layout.len()
    }
}
