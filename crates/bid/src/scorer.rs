//! [`Scorer`]: the stateless scoring core. Given candidates, weak samples, the prior and an explicit
//! history of previous sample sets, it fills the per-candidate losses and picks a chunk.
//!
//! Every BID variant scores `L = σ·L_F + (1 − σ)·L_B` (paper §3, "Loss Mixing") and picks
//! `argmin L`, **ties going to the lowest index**. σ per selector:
//!
//! | selector | σ | chosen |
//! |---|---|---|
//! | `random` | 0 (reported) | always 0, the first sample (vanilla) |
//! | `coherence` | 0 | argmin L_B (index 0 without prior) |
//! | `contrast` | 1 | argmin L_F |
//! | `bid` | `params.sigma` (0.5) | argmin L |
//! | `tv-bid` | `tanh(s·TVD̄)`, pairwise TVD against the previous set | argmin L |
//! | `sw-bid` | `tanh(s·TVD̄)`, sliding-window TVD over CQ sets (AH = 1) | argmin L |
//! | `bid-reference` | 1 (reported) | official two-stage algorithm, see `BidReference` |
//! | `temporal-ensemble`, `ema` | 0 (reported) | always 0, like `random`; the smoothing is the caller's |
//!
//! **First decision.** Without a prior (first decision of an episode, or AH = PH) L_B is undefined and
//! every BID variant uses contrast only (σ = 1), as the official code does. `tv-bid` and `sw-bid` also use
//! σ = 1 when the TVD cannot be estimated (no previous sample set).
//!
//! Losses are written into the caller's [`Losses`]; forward losses are computed for every selector (as
//! diagnostics for `random`/`coherence`), backward losses whenever there is a prior. Nothing allocates
//! once the buffers have grown to the problem size.

use crate::coherence::backward_coherence;
use crate::contrast::{ContrastScratch, forward_contrast};
use crate::kernels::argmin;
use crate::{Error, Result, SelectorKind, ValidParams, reference};
use tvd::{Chunks, PastSamples};

/// The inputs of one decision. Build with [`Input::new`]; shapes are checked by the scorer.
#[derive(Clone, Copy, Debug)]
pub struct Input<'a> {
    /// N candidate chunks of PH steps from the strong policy (also the positive set A⁺).
    pub candidates: Chunks<'a>,
    /// M chunks of PH steps from the weak policy (the negative set A⁻; may be empty).
    pub weak: Chunks<'a>,
    /// The previously chosen chunk shifted by AH: `PH − AH` actions, or `None` (first decision).
    /// An empty slice counts as `None`.
    pub prior: Option<&'a [[f32; 2]]>,
}

impl<'a> Input<'a> {
    /// Bundles the inputs of one decision.
    pub fn new(candidates: Chunks<'a>, weak: Chunks<'a>, prior: Option<&'a [[f32; 2]]>) -> Self {
        Self {
            candidates,
            weak,
            prior,
        }
    }
}

/// What a selector decided.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Decision {
    /// Index of the chosen candidate.
    pub chosen: usize,
    /// The mix σ used (see the selector table in the crate docs for non-mixing selectors).
    pub sigma: f64,
    /// `TVD̄` when the selector estimates one and there was an overlap, else `None`.
    pub tvd: Option<f64>,
}

/// Caller-owned per-candidate losses of the last decision (reused across decisions).
#[derive(Clone, Debug, Default)]
pub struct Losses {
    backward: Vec<f32>,
    forward: Vec<f32>,
    combined: Vec<f32>,
    has_backward: bool,
}

impl Losses {
    /// Empty buffers (they grow on the first decision).
    pub fn new() -> Self {
        Self::default()
    }

    /// Buffers pre-sized for `n` candidates.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            backward: Vec::with_capacity(n),
            forward: Vec::with_capacity(n),
            combined: Vec::with_capacity(n),
            has_backward: false,
        }
    }

    /// Number of candidates scored.
    pub fn len(&self) -> usize {
        self.forward.len()
    }

    /// `true` before the first decision.
    pub fn is_empty(&self) -> bool {
        self.forward.is_empty()
    }

    /// `L_B` per candidate, `None` when there was no prior.
    pub fn backward(&self) -> Option<&[f32]> {
        self.has_backward.then_some(&self.backward[..])
    }

    /// `L_F` per candidate (`bid-reference`: its paired score, `+inf` for candidates it filtered out).
    pub fn forward(&self) -> &[f32] {
        &self.forward
    }

    /// The score the choice minimises (`random`: zeros; `bid-reference`: same as `forward`).
    pub fn combined(&self) -> &[f32] {
        &self.combined
    }

    fn resize(&mut self, n: usize) {
        self.backward.resize(n, 0.0);
        self.forward.resize(n, 0.0);
        self.combined.resize(n, 0.0);
    }
}

/// The stateless scoring core of one selector kind: parameters, AH and scratch buffers.
#[derive(Clone, Debug)]
pub struct Scorer {
    kind: SelectorKind,
    params: ValidParams,
    ah: usize,
    contrast: ContrastScratch,
    estimator: tvd::Estimator,
    reference: reference::Scratch,
}

impl Scorer {
    /// A scorer for `kind` with action horizon `ah >= 1` (`sw-bid` requires `ah = 1`, paper §3;
    /// `temporal-ensemble` too, ACT ensembles a chunk per step).
    pub fn new(kind: SelectorKind, params: &ValidParams, ah: usize) -> Result<Self> {
        if ah == 0 {
            return Err(Error::InvalidAh { ah: 0, ph: 0 });
        }
        if kind == SelectorKind::SwBid && ah != 1 {
            return Err(Error::SlidingWindowAh(ah));
        }
        if kind == SelectorKind::TemporalEnsemble && ah != 1 {
            return Err(Error::EnsembleAh(ah));
        }
        Ok(Self {
            kind,
            params: params.clone(),
            ah,
            contrast: ContrastScratch::default(),
            estimator: tvd::Estimator::new(params.grid(), params.gamma())?,
            reference: reference::Scratch::default(),
        })
    }

    /// The selector kind.
    pub fn kind(&self) -> SelectorKind {
        self.kind
    }

    /// The parameters.
    pub fn params(&self) -> &ValidParams {
        &self.params
    }

    /// The action horizon AH.
    pub fn ah(&self) -> usize {
        self.ah
    }

    /// How many past sample sets this kind reads: 1 for `tv-bid`, CQ for `sw-bid`, else 0.
    pub fn history_len(&self) -> usize {
        match self.kind {
            SelectorKind::TvBid => 1,
            SelectorKind::SwBid => self.params.window(),
            _ => 0,
        }
    }

    /// Scores one decision. `past` holds the candidate sets of earlier decisions (`past.back(1)` = the
    /// previous one); only `tv-bid` and `sw-bid` read it.
    ///
    /// Errors (naming the field): no candidate, `ah > PH`, weak or past sets with another PH, a prior
    /// that does not have `PH − AH` steps, a non-finite coordinate, `bid-reference` with `M ≠ N`.
    pub fn score<P: PastSamples + ?Sized>(
        &mut self,
        input: &Input<'_>,
        past: &P,
        out: &mut Losses,
    ) -> Result<Decision> {
        let prior = self.validate(input, past)?;
        let cands = input.candidates;
        let p = &self.params;
        out.resize(cands.n());
        out.has_backward = false;
        if let Some(prior) = prior {
            let normalize = p.normalize_weights() || self.kind == SelectorKind::BidReference;
            backward_coherence(
                cands,
                prior,
                p.decay(),
                normalize,
                p.distance(),
                &mut out.backward,
            );
            out.has_backward = true;
        }
        if self.kind == SelectorKind::BidReference {
            let chosen = reference::decide(
                cands,
                input.weak,
                prior,
                &out.backward,
                p.decay(),
                p.distance(),
                &mut self.reference,
                &mut out.forward,
            )?;
            out.combined.copy_from_slice(&out.forward);
            return Ok(Decision {
                chosen,
                sigma: 1.0,
                tvd: None,
            });
        }
        forward_contrast(
            cands,
            input.weak,
            p.distance(),
            p.knn(),
            p.normalize_weights(),
            &mut self.contrast,
            &mut out.forward,
        );
        let tvd = match self.kind {
            SelectorKind::TvBid => self
                .estimator
                .pairwise(past.back(1), cands, self.ah)?
                .mean(),
            SelectorKind::SwBid => self
                .estimator
                .sliding_window(past, cands, p.window())?
                .mean(),
            _ => None,
        };
        let sigma = match self.kind {
            SelectorKind::Random
            | SelectorKind::Coherence
            | SelectorKind::TemporalEnsemble
            | SelectorKind::Ema => 0.0,
            SelectorKind::Contrast => 1.0,
            // No prior: contrast only, as the official code.
            _ if prior.is_none() => 1.0,
            SelectorKind::Bid => p.sigma(),
            _ => tvd.map_or(1.0, |t| tvd::sigma(p.s(), t)),
        };
        let chosen = match self.kind {
            SelectorKind::Random | SelectorKind::TemporalEnsemble | SelectorKind::Ema => {
                out.combined.fill(0.0);
                0
            }
            SelectorKind::Coherence if prior.is_none() => {
                // No prior: every candidate is equally coherent; the lowest index (0) wins.
                out.combined.fill(0.0);
                0
            }
            _ => {
                if prior.is_some() {
                    let sf = sigma as f32;
                    for ((c, &f), &b) in
                        out.combined.iter_mut().zip(&out.forward).zip(&out.backward)
                    {
                        *c = sf * f + (1.0 - sf) * b;
                    }
                } else {
                    out.combined.copy_from_slice(&out.forward);
                }
                argmin(&out.combined).map_err(|index| Error::NonFiniteLoss { index })?
            }
        };
        Ok(Decision { chosen, sigma, tvd })
    }

    /// Checks shapes and values; returns the effective prior (`None` if absent or empty).
    fn validate<'a, P: PastSamples + ?Sized>(
        &self,
        input: &Input<'a>,
        past: &P,
    ) -> Result<Option<&'a [[f32; 2]]>> {
        let cands = input.candidates;
        if cands.is_empty() {
            return Err(Error::NoCandidates);
        }
        let ph = cands.ph();
        if self.ah > ph {
            return Err(Error::InvalidAh {
                ah: self.ah as i64,
                ph,
            });
        }
        check_set("candidates", cands, ph)?;
        check_set("weak", input.weak, ph)?;
        let prior = match input.prior {
            Some(prior) if prior.len() != ph - self.ah => {
                return Err(Error::PriorLength {
                    expected: ph - self.ah,
                    got: prior.len(),
                });
            }
            Some(prior) if !prior.is_empty() => {
                if let Some(t) = prior
                    .iter()
                    .position(|p| !(p[0].is_finite() && p[1].is_finite()))
                {
                    return Err(Error::NonFinite {
                        field: format!("prior[{t}]"),
                    });
                }
                Some(prior)
            }
            _ => None,
        };
        if self.kind == SelectorKind::BidReference && input.weak.n() != cands.n() {
            return Err(Error::ReferenceWeakCount {
                candidates: cands.n(),
                weak: input.weak.n(),
            });
        }
        let used = match self.kind {
            SelectorKind::TvBid => 1,
            SelectorKind::SwBid => self.params.window().min(ph - 1),
            _ => 0,
        };
        for k in 1..=used.min(past.count()) {
            let set = past.back(k).expect("k <= count");
            let index = past.count() - k;
            if set.is_empty() {
                return Err(Error::Shape {
                    field: format!("previous_samples[{index}]"),
                    problem: "empty sample set".into(),
                });
            }
            check_set_named(|| format!("previous_samples[{index}]"), set, ph)?;
        }
        Ok(prior)
    }
}

fn check_set(field: &'static str, set: Chunks<'_>, ph: usize) -> Result<()> {
    check_set_named(|| field.to_string(), set, ph)
}

fn check_set_named(field: impl Fn() -> String, set: Chunks<'_>, ph: usize) -> Result<()> {
    if set.is_empty() {
        return Ok(());
    }
    if set.ph() != ph {
        return Err(Error::PhMismatch {
            field: field(),
            expected: ph,
            got: set.ph(),
        });
    }
    if let Some((i, t)) = set.first_non_finite() {
        return Err(Error::NonFinite {
            field: format!("{}[{i}][{t}]", field()),
        });
    }
    Ok(())
}
