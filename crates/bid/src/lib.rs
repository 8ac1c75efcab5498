//! Bidirectional decoding (BID) for action-chunking policies: backward coherence, forward contrast,
//! and the chunk selectors of BID and TV-BID.
//!
//! At every decision a chunked policy samples N candidate chunks of PH 2-D actions (pixel space for
//! Push-T, PH = 5 in the paper), a weak policy samples M more, and a selector picks one candidate.
//! Paper (Khan & Tanimura, TV-BID) §2.3 and §3; official code: bid_lerobot.
//!
//! * [`backward_coherence`]: `L_B(a) = Σ_{τ<CH} ρ^τ ‖a_τ − prior_τ‖₂` against the previous chunk shifted by
//!   AH (CH = PH − AH) — paper §2.3.
//! * [`forward_contrast`]: `L_F(a) = mean_{A⁺} Σ_τ ‖a_τ − a⁺_τ‖ − mean_{A⁻} Σ_τ ‖a_τ − a⁻_τ‖`, A⁺ = the other
//!   candidates, A⁻ = the weak samples — paper §2.3 (its 1/N normalisation taken per set, i.e. means,
//!   as the official code does).
//! * [`Scorer`]: the stateless core, `L = σ·L_F + (1 − σ)·L_B`, argmin; history passed explicitly.
//! * [`Selector`]: [`Random`], [`Coherence`], [`Contrast`], [`Bid`], [`TvBid`], [`SlidingWindowBid`],
//!   [`BidReference`], [`EnsembleSampler`], [`EmaSampler`], each keeping its per-episode state (the
//!   recorded candidate sets) with `reset()`.
//! * [`Params`] → [`Params::check`] → [`ValidParams`]; [`SelectorKind`] maps names to selectors.
//! * Baselines the paper omits, which smooth the executed actions instead of choosing among candidates:
//!   [`TemporalEnsemble`] (ACT's temporal ensembling, AH = 1) and [`Ema`] (bid_lerobot's EMA sampler).
//!   As selectors (`temporal-ensemble`, `ema`) they take the first sample and declare a [`Smoothing`];
//!   the state and its application to the executed actions are the caller's (eval's rollout).
//! * [`score()`]: one decision from nested arrays, the core of `cargo xtask bid score` (JSON schema there).
//!
//! | selector | σ in `L = σ·L_F + (1 − σ)·L_B` | chosen |
//! |---|---|---|
//! | `random` | 0 (reported; no mixing) | always 0, the first sample (vanilla) |
//! | `coherence` | 0 | argmin L_B (index 0 without prior, as the official sampler) |
//! | `contrast` | 1 | argmin L_F |
//! | `bid` | `sigma` = 0.5 ("uniform balancing", §2.3) | argmin L |
//! | `tv-bid` | `tanh(s·TVD̄)`, pairwise TVD of this and the previous candidate set (§3) | argmin L |
//! | `sw-bid` | `tanh(s·TVD̄)`, sliding-window TVD over the last CQ sets (§3, AH = 1) | argmin L |
//! | `bid-reference` | 1 (reported) | official bid_lerobot two-stage algorithm, see [`BidReference`] |
//! | `temporal-ensemble` | 0 (reported) | always 0; the caller executes ACT's ensemble ([`Smoothing`]) |
//! | `ema` | 0 (reported) | always 0; the caller blends it with the prior ([`Smoothing`]) |
//!
//! **Conventions** (documented choices where the paper is silent):
//! * First decision of an episode (no prior) — and AH = PH, where the prior is empty — every BID variant
//!   uses contrast only (σ = 1), as the official code does; `tv-bid`/`sw-bid` also use σ = 1 when there
//!   is no TVD estimate yet.
//! * Ties go to the lowest index (`bid-reference`: to the first in its coherence order, stable).
//! * γ, the decay of the TVD weights, defaults to 0.9: the paper gives no value.
//! * The prior is passed by the caller at every decision (evaluation perturbs it with action noise, as
//!   the official code does); selectors record only the candidate sets, for the TVD estimators.
//!
//! **Paper vs official code.** The defaults are the paper's formulas (sums over steps, weights ρ^τ,
//! means over all samples, Euclidean distance, σ mixing). Options reproduce the official code:
//! `normalize_weights` (weights ρ^τ/Σρ and per-step averages, the official scale), `knn = "half"`
//! (k-nearest means, k = n/2), `distance = "cosine"` (official HEAD), `decay` 0.9 (Oct-2024; HEAD 1.0).
//! [`BidReference`] is the official algorithm itself, including its pairing of candidate r with the
//! weak sample of rank r in the negative term (a quirk of the official code, kept on purpose).
//!
//! ```
//! use bid::{Input, Losses, Params, Selector, TvBid};
//! use tvd::Chunks;
//! let params = Params { s: 2.0, ..Params::default() }.check().unwrap();
//! let mut sel = TvBid::new(&params, 1).unwrap(); // AH = 1
//! // N = 3 candidates, M = 1 weak sample, PH = 2 (pixels).
//! let cands = [[100.0, 100.0], [110.0, 100.0], [102.0, 100.0], [112.0, 100.0], [400.0, 50.0], [400.0, 60.0]];
//! let weak = [[400.0, 50.0], [400.0, 60.0]];
//! let (c, w) = (Chunks::new(&cands, 3, 2).unwrap(), Chunks::new(&weak, 1, 2).unwrap());
//! let mut losses = Losses::new();
//! let d = sel.decide(&Input::new(c, w, None), &mut losses).unwrap();
//! assert_eq!(d.chosen, 0); // first decision: contrast only; far from the weak sample, near the others
//! let prior = &cands[1..2]; // the chosen chunk shifted by AH = 1
//! let d = sel.decide(&Input::new(c, w, Some(prior)), &mut losses).unwrap();
//! assert!(d.tvd.is_some() && losses.backward().is_some());
//! ```
//!
//! Deterministic: no randomness, fixed loop order; nothing allocates per decision once buffers have grown.
//! Feature `serde`: (de)serialisation of [`Params`], [`SelectorKind`], [`Decision`] and the score types.

mod coherence;
mod contrast;
mod ema;
mod ensemble;
mod error;
mod kernels;
mod params;
mod reference;
mod score;
mod scorer;
mod selector;

pub use coherence::backward_coherence;
pub use contrast::{ContrastScratch, forward_contrast};
pub use ema::{Ema, EmaParams, ValidEmaParams};
pub use ensemble::{EnsembleParams, TemporalEnsemble, ValidEnsembleParams};
pub use error::{Error, Result};
pub use params::{Distance, Knn, Params, ValidParams};
pub use score::{ScoreRequest, ScoreResponse, score};
pub use scorer::{Decision, Input, Losses, Scorer};
pub use selector::{
    Bid, BidReference, Coherence, Contrast, EmaSampler, EnsembleSampler, Random, Selector,
    SelectorKind, SlidingWindowBid, Smoothing, TvBid, selector_from_name,
};
pub use tvd::{Chunks, PastSamples};

/// The README's usage snippet, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
