//! The [`Selector`] trait, the nine selectors behind it, and [`SelectorKind`] (names ↔ types).
//!
//! Two of them, `ema` ([`EmaSampler`]) and `temporal-ensemble` ([`EnsembleSampler`]), choose like
//! `random` (the first sample) and declare a [`Smoothing`] of the executed actions that the caller (the
//! evaluation's rollout) applies: they are baselines that smooth instead of choosing.
//!
//! A selector is a [`Scorer`] plus the state it needs across the decisions of an episode: the candidate
//! sets it was given (recorded for the TVD estimators: the last one for `tv-bid`, the last CQ for
//! `sw-bid`) and its last decision (TVD̄ and σ, for traces). The prior is **not** owned by the selector:
//! the caller passes it with every decision (so it can perturb it, e.g. with action noise, as the official
//! evaluation does). Call [`Selector::reset`] at the start of every episode.
//!
//! ```
//! use bid::{Input, Losses, Selector, SelectorKind, ValidParams};
//! use tvd::Chunks;
//! let params = ValidParams::default();
//! let mut sel = SelectorKind::from_name("tv-bid").unwrap().build(&params, 1).unwrap();
//! let cands = [[100.0, 100.0]; 2 * 5]; // N = 2 identical chunks of PH = 5
//! let weak = [[300.0, 300.0]; 5];
//! let (c, w) = (Chunks::new(&cands, 2, 5).unwrap(), Chunks::new(&weak, 1, 5).unwrap());
//! let mut losses = Losses::new();
//! let first = sel.decide(&Input::new(c, w, None), &mut losses).unwrap();
//! assert_eq!((first.chosen, first.sigma, first.tvd), (0, 1.0, None)); // contrast only, tie -> index 0
//! let prior = &cands[1..5]; // chosen chunk shifted by AH = 1
//! let next = sel.decide(&Input::new(c, w, Some(prior)), &mut losses).unwrap();
//! assert_eq!(next.tvd, Some(0.0)); // same samples again: no drift, σ = tanh(0) = 0
//! assert_eq!(sel.last_sigma(), Some(0.0));
//! ```

use crate::{
    Decision, Error, Input, Losses, Result, Scorer, ValidEmaParams, ValidEnsembleParams,
    ValidParams,
};
use std::fmt;
use std::str::FromStr;
use tvd::History;

/// A chunk selector with per-episode state. `Send`, so episodes can run on worker threads.
pub trait Selector: Send {
    /// Which selector this is.
    fn kind(&self) -> SelectorKind;
    /// Scores the candidates of one decision into `out`, picks one and records the candidate set.
    /// On error nothing is recorded.
    fn decide(&mut self, input: &Input<'_>, out: &mut Losses) -> Result<Decision>;
    /// Forgets the recorded sample sets and the last decision (start of an episode).
    fn reset(&mut self);
    /// The last decision since the last reset.
    fn last_decision(&self) -> Option<Decision>;
    /// `TVD̄` of the last decision (`None` before any, or when there was no overlap).
    fn last_tvd(&self) -> Option<f64> {
        self.last_decision().and_then(|d| d.tvd)
    }
    /// σ of the last decision.
    fn last_sigma(&self) -> Option<f64> {
        self.last_decision().map(|d| d.sigma)
    }
    /// How the caller should smooth the executed actions after the choice ([`Smoothing`]).
    fn smoothing(&self) -> Smoothing {
        self.kind().smoothing()
    }
}

/// Smoothing of the executed actions that a selector asks of its caller, with its parameters. The
/// per-episode state ([`crate::Ema`], [`crate::TemporalEnsemble`]) is the caller's, because it needs
/// the chunk length and the caller's (noised) plans.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothing {
    /// Execute the chosen chunk's actions as they are.
    None,
    /// bid_lerobot's EMA sampler: blend the chosen chunk with the prior before execution ([`crate::Ema`]).
    Ema(ValidEmaParams),
    /// ACT's temporal ensembling (AH = 1): execute the weighted mean of the last PH plans' predictions
    /// for this step ([`crate::TemporalEnsemble`]).
    TemporalEnsemble(ValidEnsembleParams),
}

/// The selectors, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SelectorKind {
    /// `random`: vanilla, the first sample.
    #[cfg_attr(feature = "serde", serde(rename = "random"))]
    Random,
    /// `coherence`: argmin L_B.
    #[cfg_attr(feature = "serde", serde(rename = "coherence"))]
    Coherence,
    /// `contrast`: argmin L_F.
    #[cfg_attr(feature = "serde", serde(rename = "contrast"))]
    Contrast,
    /// `bid`: fixed mix σ = `params.sigma` (0.5, paper §2.3).
    #[cfg_attr(feature = "serde", serde(rename = "bid"))]
    Bid,
    /// `tv-bid`: σ from the pairwise TVD (paper §3).
    #[cfg_attr(feature = "serde", serde(rename = "tv-bid"))]
    TvBid,
    /// `sw-bid`: σ from the sliding-window TVD (paper §3, AH = 1).
    #[cfg_attr(feature = "serde", serde(rename = "sw-bid"))]
    SwBid,
    /// `bid-reference`: the official bid_lerobot algorithm.
    #[cfg_attr(feature = "serde", serde(rename = "bid-reference"))]
    BidReference,
    /// `temporal-ensemble`: the first sample, executed through ACT's temporal ensembling (AH = 1).
    #[cfg_attr(feature = "serde", serde(rename = "temporal-ensemble"))]
    TemporalEnsemble,
    /// `ema`: the first sample, blended with the prior by bid_lerobot's EMA sampler (β = 0.25).
    #[cfg_attr(feature = "serde", serde(rename = "ema"))]
    Ema,
}

impl SelectorKind {
    /// Every kind, in the order of [`SelectorKind::NAMES`].
    pub const ALL: [SelectorKind; 9] = [
        SelectorKind::Random,
        SelectorKind::Coherence,
        SelectorKind::Contrast,
        SelectorKind::Bid,
        SelectorKind::TvBid,
        SelectorKind::SwBid,
        SelectorKind::BidReference,
        SelectorKind::TemporalEnsemble,
        SelectorKind::Ema,
    ];

    /// The valid names.
    pub const NAMES: [&'static str; 9] = [
        "random",
        "coherence",
        "contrast",
        "bid",
        "tv-bid",
        "sw-bid",
        "bid-reference",
        "temporal-ensemble",
        "ema",
    ];

    /// The name (`tv-bid`, ...).
    pub fn name(self) -> &'static str {
        Self::NAMES[Self::ALL.iter().position(|&k| k == self).expect("in ALL")]
    }

    /// The kind called `name`; the error lists the valid names.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::NAMES
            .iter()
            .position(|&n| n == name)
            .map(|i| Self::ALL[i])
            .ok_or_else(|| Error::UnknownSelector { name: name.into() })
    }

    /// A boxed selector of this kind.
    pub fn build(self, params: &ValidParams, ah: usize) -> Result<Box<dyn Selector>> {
        Ok(match self {
            SelectorKind::Random => Box::new(Random::new(params, ah)?),
            SelectorKind::Coherence => Box::new(Coherence::new(params, ah)?),
            SelectorKind::Contrast => Box::new(Contrast::new(params, ah)?),
            SelectorKind::Bid => Box::new(Bid::new(params, ah)?),
            SelectorKind::TvBid => Box::new(TvBid::new(params, ah)?),
            SelectorKind::SwBid => Box::new(SlidingWindowBid::new(params, ah)?),
            SelectorKind::BidReference => Box::new(BidReference::new(params, ah)?),
            SelectorKind::TemporalEnsemble => Box::new(EnsembleSampler::new(params, ah)?),
            SelectorKind::Ema => Box::new(EmaSampler::new(params, ah)?),
        })
    }

    /// The smoothing of the executed actions this kind asks for: `ema` → the official β = 0.25,
    /// `temporal-ensemble` → ACT's m = 0.01, every other kind → none.
    pub fn smoothing(self) -> Smoothing {
        match self {
            SelectorKind::Ema => Smoothing::Ema(ValidEmaParams::default()),
            SelectorKind::TemporalEnsemble => {
                Smoothing::TemporalEnsemble(ValidEnsembleParams::default())
            }
            _ => Smoothing::None,
        }
    }

    /// Whether this kind always chooses the first sample (`random`, `ema`, `temporal-ensemble`).
    pub fn takes_first_sample(self) -> bool {
        matches!(
            self,
            SelectorKind::Random | SelectorKind::Ema | SelectorKind::TemporalEnsemble
        )
    }
}

impl FromStr for SelectorKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::from_name(s)
    }
}

impl fmt::Display for SelectorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A boxed selector from its name (`random`, `coherence`, `contrast`, `bid`, `tv-bid`, `sw-bid`,
/// `bid-reference`, `temporal-ensemble`, `ema`) with action horizon `ah`.
pub fn selector_from_name(
    name: &str,
    params: &ValidParams,
    ah: usize,
) -> Result<Box<dyn Selector>> {
    SelectorKind::from_name(name)?.build(params, ah)
}

/// Shared state of every selector: the scorer, the recorded sets and the last decision.
#[derive(Clone, Debug)]
struct Core {
    scorer: Scorer,
    history: History,
    last: Option<Decision>,
}

impl Core {
    fn new(kind: SelectorKind, params: &ValidParams, ah: usize) -> Result<Self> {
        let scorer = Scorer::new(kind, params, ah)?;
        let history = History::new(scorer.history_len());
        Ok(Self {
            scorer,
            history,
            last: None,
        })
    }

    fn decide(&mut self, input: &Input<'_>, out: &mut Losses) -> Result<Decision> {
        let d = self.scorer.score(input, &self.history, out)?;
        self.history.push(input.candidates);
        self.last = Some(d);
        Ok(d)
    }

    fn reset(&mut self) {
        self.history.clear();
        self.last = None;
    }
}

macro_rules! selector {
    ($(#[$doc:meta])* $name:ident => $kind:expr) => {
        $(#[$doc])*
        #[derive(Clone, Debug)]
        pub struct $name(Core);

        impl $name {
            /// A selector with these parameters and action horizon `ah >= 1`.
            pub fn new(params: &ValidParams, ah: usize) -> Result<Self> {
                Core::new($kind, params, ah).map(Self)
            }

            /// The stateless scorer inside (parameters, AH).
            pub fn scorer(&self) -> &Scorer {
                &self.0.scorer
            }
        }

        impl Selector for $name {
            fn kind(&self) -> SelectorKind {
                $kind
            }
            fn decide(&mut self, input: &Input<'_>, out: &mut Losses) -> Result<Decision> {
                self.0.decide(input, out)
            }
            fn reset(&mut self) {
                self.0.reset()
            }
            fn last_decision(&self) -> Option<Decision> {
                self.0.last
            }
        }
    };
}

selector!(
    /// Vanilla sampling: always the first sample (index 0). Losses are still reported.
    Random => SelectorKind::Random
);
selector!(
    /// Backward coherence only: argmin L_B (index 0 when there is no prior, like the official sampler).
    Coherence => SelectorKind::Coherence
);
selector!(
    /// Forward contrast only: argmin L_F.
    Contrast => SelectorKind::Contrast
);
selector!(
    /// BID with a fixed uniform mix: argmin `σ·L_F + (1 − σ)·L_B`, σ = `params.sigma` (0.5).
    Bid => SelectorKind::Bid
);
selector!(
    /// TV-BID (paper §3): σ = tanh(s·TVD̄) with the pairwise TVD between this decision's candidates
    /// and the previous decision's. Records the last candidate set.
    TvBid => SelectorKind::TvBid
);
selector!(
    /// Sliding Window BID (paper §3, AH = 1 only): σ = tanh(s·TVD̄) with the sliding-window TVD over
    /// the last CQ candidate sets. Records the last CQ sets.
    SlidingWindowBid => SelectorKind::SwBid
);
selector!(
    /// The official bid_lerobot (Oct-2024) BID sampler, two-stage.
    ///
    /// 1. Coherence filter (skipped without a prior): `L_B` with normalised weights for the N candidates
    ///    **and** the N weak samples; keep the `n = N/2` smallest of each, in ascending `L_B` order
    ///    (stable: equal losses keep index order).
    /// 2. Among the kept, with `D` = per-step distance averaged over PH and `k = n/2`: `pos(r)` = mean
    ///    of the k smallest `D(cand_r, kept)` minus the first (self), `neg(r)` = mean of the k smallest
    ///    `D(kept, weak_r)`; chosen = first minimum of `pos − neg` in the filter's order.
    ///
    /// **Pairing quirk (kept on purpose):** `neg(r)` is measured from the *weak sample of rank r*, not
    /// from candidate r, exactly as the official code's `dist_neg[i, j] = D(strong_j, weak_i)`.
    /// Uses `decay` and `distance`; weights are always normalised and k = n/2 (`normalize_weights`
    /// and `knn` are ignored). Needs M = N weak samples. Degenerate sizes: `n = max(1, N/2)`,
    /// `k = max(1, n/2)`, an empty positive mean is 0. `forward`/`combined` hold the scores of kept
    /// candidates and `+inf` for filtered ones; σ is reported as 1.
    BidReference => SelectorKind::BidReference
);
selector!(
    /// ACT-style temporal ensembling (AH = 1 only): chooses the first sample like [`Random`] and asks
    /// for [`Smoothing::TemporalEnsemble`] (m = 0.01). Building it with AH > 1 is an error.
    EnsembleSampler => SelectorKind::TemporalEnsemble
);
selector!(
    /// bid_lerobot's EMA sampler: chooses the first sample like [`Random`] and asks for
    /// [`Smoothing::Ema`] (β = 0.25).
    EmaSampler => SelectorKind::Ema
);
