//! The sampling and selector flags that `eval` and `policy serve` share, with one default each, taken
//! from the libraries (`eval::rollouts::rollout::RolloutParams::default()`, `bid::Params::default()`), so the two
//! commands and the `reproduce-table1` presets cannot drift apart.

use anyhow::{Result, bail};
use eval::rollouts::rollout::RolloutParams;
use eval::rollouts::spec::SelectorSpec;

/// Samples per decision, temperature, and the swept selector hyper-parameters.
#[derive(clap::Args, Clone, Debug)]
pub struct SamplingArgs {
    /// Samples per decision N (strong; the weak policy draws as many), as in the paper's runs.
    #[arg(long, default_value_t = RolloutParams::default().n_samples)]
    pub samples: usize,
    /// Sampling temperature of both policies (the official BID runs and every preset use 0.5).
    #[arg(long, default_value_t = RolloutParams::default().temperature)]
    pub temperature: f32,
    /// TV-BID / SW-BID sharpness s (σ = tanh(s·TVD)).
    #[arg(long, default_value_t = bid::Params::default().s)]
    pub s: f64,
    /// Histogram bins per axis b (tv-bid, sw-bid).
    #[arg(long, default_value_t = bid::Params::default().bins)]
    pub bins: usize,
    /// Sliding-window length CQ (sw-bid).
    #[arg(long, default_value_t = bid::Params::default().window)]
    pub window: usize,
}

impl SamplingArgs {
    /// The selector named `name` with these hyper-parameters.
    pub fn selector(&self, name: &str) -> Result<SelectorSpec> {
        selector_spec(name, self.s, self.bins, self.window)
    }
}

/// The selector named `name` with the swept hyper-parameters `s`, `bins`, `window`.
pub fn selector_spec(name: &str, s: f64, bins: usize, window: usize) -> Result<SelectorSpec> {
    Ok(match name {
        "random" => SelectorSpec::Random,
        "coherence" => SelectorSpec::Coherence,
        "contrast" => SelectorSpec::Contrast,
        "bid" => SelectorSpec::Bid,
        "bid-reference" => SelectorSpec::BidReference,
        "tv-bid" => SelectorSpec::TvBid { s, bins },
        "sw-bid" => SelectorSpec::SwBid { s, bins, window },
        "temporal-ensemble" => SelectorSpec::TemporalEnsemble,
        "ema" => SelectorSpec::Ema,
        other => bail!(
            "--selector {other:?} is not one of random, coherence, contrast, bid, tv-bid, sw-bid, \
             bid-reference, temporal-ensemble, ema"
        ),
    })
}
