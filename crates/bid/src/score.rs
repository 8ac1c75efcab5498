//! [`ScoreRequest`] → [`score`] → [`ScoreResponse`]: one decision from plain nested arrays, for JSON
//! front-ends (`cargo xtask bid score`) that drive any selector from Python and diff it against other
//! implementations. With the `serde` feature both types (de)serialise with this schema:
//!
//! ```text
//! request  {"selector": "random"|"coherence"|"contrast"|"bid"|"tv-bid"|"sw-bid"|"bid-reference"
//!                       |"temporal-ensemble"|"ema"   (these two choose 0; their smoothing is the rollout's),
//!           "candidates": [N][PH][2],          N >= 1 strong-policy chunks, pixel coordinates
//!           "weak": [M][PH][2],                weak-policy chunks (optional, default [])
//!           "prior": [PH-AH][2] | null,        previous chosen chunk shifted by AH (optional)
//!           "previous_samples": [[N'][PH][2], ...],  candidate sets of earlier decisions, oldest
//!                                              first (optional; read by tv-bid: last, sw-bid: last CQ)
//!           "ah": int,                         action horizon, 1..=PH
//!           "params": {"decay", "s", "gamma", "bins", "bounds", "window", "sigma", "distance",
//!                      "normalize_weights", "knn"}   (optional, every field optional)}
//! response {"chosen": i, "sigma": f, "tvd": f | null,
//!           "backward": [N] | null,            L_B (null without prior)
//!           "forward": [N],                    L_F (bid-reference: its score, null if filtered out)
//!           "combined": [N]}                   the minimised score (random: zeros)
//! ```
//!
//! The request is stateless: it is scored as the next decision after `previous_samples`. Shape errors
//! name the field and index (`candidates[2]: has 4 steps, candidates[0] has 5`).
//!
//! ```
//! let req = bid::ScoreRequest {
//!     selector: "contrast".into(),
//!     candidates: vec![vec![vec![0.0, 0.0]], vec![vec![1.0, 0.0]], vec![vec![10.0, 0.0]]],
//!     weak: vec![vec![vec![10.0, 0.0]]],
//!     prior: None,
//!     previous_samples: vec![],
//!     ah: 1,
//!     params: bid::Params::default(),
//! };
//! let resp = bid::score(&req).unwrap();
//! assert_eq!(resp.chosen, 0);
//! assert_eq!(resp.forward, vec![Some(-4.5), Some(-4.0), Some(9.5)]);
//! ```

use crate::{Error, Input, Losses, Params, Result, Scorer, SelectorKind};
use tvd::Chunks;

/// One decision to score, as nested arrays (see the module docs for the schema).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct ScoreRequest {
    /// Selector name.
    pub selector: String,
    /// `[N][PH][2]` candidate chunks.
    pub candidates: Vec<Vec<Vec<f64>>>,
    /// `[M][PH][2]` weak-policy chunks.
    #[cfg_attr(feature = "serde", serde(default))]
    pub weak: Vec<Vec<Vec<f64>>>,
    /// `[PH − AH][2]` prior, or `None`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub prior: Option<Vec<Vec<f64>>>,
    /// Earlier candidate sets, oldest first.
    #[cfg_attr(feature = "serde", serde(default))]
    pub previous_samples: Vec<Vec<Vec<Vec<f64>>>>,
    /// Action horizon AH (signed, so that a negative value gets a message naming `ah`).
    #[cfg_attr(
        feature = "serde",
        serde(deserialize_with = "crate::params::named::ah")
    )]
    pub ah: i64,
    /// Selector parameters.
    #[cfg_attr(feature = "serde", serde(default))]
    pub params: Params,
}

/// The decision and per-candidate losses (see the module docs for the schema).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ScoreResponse {
    /// Chosen candidate index.
    pub chosen: usize,
    /// Mix σ used.
    pub sigma: f64,
    /// `TVD̄`, `None` when not estimated.
    pub tvd: Option<f64>,
    /// `L_B` per candidate, `None` without prior.
    pub backward: Option<Vec<f32>>,
    /// `L_F` per candidate (`None`: filtered out by `bid-reference`).
    pub forward: Vec<Option<f32>>,
    /// Minimised score per candidate (`None`: filtered out by `bid-reference`).
    pub combined: Vec<Option<f32>>,
}

/// Scores one request: checks it, runs the selector's [`Scorer`] with `previous_samples` as history.
pub fn score(req: &ScoreRequest) -> Result<ScoreResponse> {
    let kind = SelectorKind::from_name(&req.selector)?;
    let params = req.params.check()?;
    if req.candidates.is_empty() {
        return Err(Error::NoCandidates);
    }
    let (cands, n, ph) = flatten("candidates", &req.candidates, None)?;
    if req.ah < 1 || req.ah as u64 > ph as u64 {
        return Err(Error::InvalidAh { ah: req.ah, ph });
    }
    let ah = req.ah as usize;
    let (weak, m, _) = flatten("weak", &req.weak, Some(ph))?;
    let prior = match &req.prior {
        None => None,
        Some(rows) => {
            if rows.len() != ph - ah {
                return Err(Error::PriorLength {
                    expected: ph - ah,
                    got: rows.len(),
                });
            }
            let mut out = Vec::with_capacity(rows.len());
            for (t, p) in rows.iter().enumerate() {
                out.push(point(|| format!("prior[{t}]"), p)?);
            }
            Some(out)
        }
    };
    let mut previous = Vec::with_capacity(req.previous_samples.len());
    for (k, set) in req.previous_samples.iter().enumerate() {
        let field = format!("previous_samples[{k}]");
        if set.is_empty() {
            return Err(Error::Shape {
                field,
                problem: "empty sample set".into(),
            });
        }
        previous.push(flatten(&field, set, Some(ph))?);
    }
    let views = previous
        .iter()
        .map(|(d, n, ph)| Chunks::new(d, *n, *ph))
        .collect::<tvd::Result<Vec<_>>>()?;
    let input = Input::new(
        Chunks::new(&cands, n, ph)?,
        Chunks::new(&weak, m, ph)?,
        prior.as_deref(),
    );
    let mut scorer = Scorer::new(kind, &params, ah)?;
    let mut losses = Losses::with_capacity(n);
    let d = scorer.score(&input, views.as_slice(), &mut losses)?;
    let finite = |v: &[f32]| v.iter().map(|&x| x.is_finite().then_some(x)).collect();
    Ok(ScoreResponse {
        chosen: d.chosen,
        sigma: d.sigma,
        tvd: d.tvd,
        backward: losses.backward().map(<[f32]>::to_vec),
        forward: finite(losses.forward()),
        combined: finite(losses.combined()),
    })
}

/// Converts `[n][ph][2]` nested arrays into a row-major buffer, naming the first inconsistent entry.
/// `ph_expected` is the candidates' PH (`None`: this is the candidate set, whose chunk 0 sets PH).
fn flatten(
    field: &str,
    set: &[Vec<Vec<f64>>],
    ph_expected: Option<usize>,
) -> Result<(Vec<[f32; 2]>, usize, usize)> {
    let Some(first) = set.first() else {
        return Ok((Vec::new(), 0, ph_expected.unwrap_or(1)));
    };
    let ph = first.len();
    if ph == 0 {
        return Err(Error::Shape {
            field: format!("{field}[0]"),
            problem: "chunk has no steps (PH must be >= 1)".into(),
        });
    }
    if let Some(expected) = ph_expected
        && ph != expected
    {
        return Err(Error::PhMismatch {
            field: field.into(),
            expected,
            got: ph,
        });
    }
    let mut data = Vec::with_capacity(set.len() * ph);
    for (i, chunk) in set.iter().enumerate() {
        if chunk.len() != ph {
            return Err(Error::Shape {
                field: format!("{field}[{i}]"),
                problem: format!("has {} steps, {field}[0] has {ph}", chunk.len()),
            });
        }
        for (t, p) in chunk.iter().enumerate() {
            data.push(point(|| format!("{field}[{i}][{t}]"), p)?);
        }
    }
    Ok((data, set.len(), ph))
}

/// One `[x, y]` action, finite in `f32`.
fn point(field: impl Fn() -> String, p: &[f64]) -> Result<[f32; 2]> {
    if p.len() != 2 {
        return Err(Error::Shape {
            field: field(),
            problem: format!("has {} values, expected 2 (x, y)", p.len()),
        });
    }
    let q = [p[0] as f32, p[1] as f32];
    if !(q[0].is_finite() && q[1].is_finite()) {
        return Err(Error::NonFinite { field: field() });
    }
    Ok(q)
}
