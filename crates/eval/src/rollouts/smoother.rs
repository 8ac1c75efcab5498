//! The per-episode state of a smoothing baseline (docs/reference/bid-official.md; the rollout's module
//! docs say how each acts on the executed, noised plans): bid_lerobot's EMA sampler, or ACT's temporal
//! ensemble of the plans and of their noise offsets.

use bid::{Ema, Smoothing, TemporalEnsemble};

use crate::error::Result;

/// The per-episode smoothing state of a selector's [`Smoothing`].
#[derive(Clone, Debug)]
pub(crate) enum Smoother {
    None,
    Ema(Ema),
    /// The ensemble of the noised plans, and one of the noise offsets (for the noise size).
    Ensemble {
        actions: TemporalEnsemble,
        offsets: TemporalEnsemble,
        scratch: Vec<[f32; 2]>,
    },
}

impl Smoother {
    pub(crate) fn new(smoothing: Smoothing, ph: usize, ah: usize) -> Result<Self> {
        Ok(match smoothing {
            Smoothing::TemporalEnsemble(_) if ah != 1 => {
                return Err(bid::Error::EnsembleAh(ah).into());
            }
            Smoothing::None => Smoother::None,
            Smoothing::Ema(p) => Smoother::Ema(Ema::new(&p, ph)?),
            Smoothing::TemporalEnsemble(p) => {
                let e = TemporalEnsemble::new(&p, ph)?;
                Smoother::Ensemble {
                    actions: e.clone(),
                    offsets: e,
                    scratch: Vec::with_capacity(ph),
                }
            }
        })
    }
}
