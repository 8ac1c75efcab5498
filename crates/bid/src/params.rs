//! Selector hyper-parameters: [`Params`] (plain, serde-friendly) → [`Params::check`] → [`ValidParams`].
//!
//! | field | meaning | default | source |
//! |---|---|---|---|
//! | `decay` | ρ of backward coherence, `(0, 1]` | 0.9 | paper §2.3; official bid_lerobot Oct-2024 `beta = 0.90` (HEAD: 1.0) |
//! | `s` | TVD sharpness in `σ = tanh(s·TVD̄)`, `≥ 0` | 1.0 | paper §5.2 best value |
//! | `gamma` | γ of the TVD weights ρ_x, `(0, 1]` | 0.9 | the paper gives no value |
//! | `bins` | b of the b x b histogram grid | 12 | paper §5.2 best value |
//! | `bounds` | grid bounds `[[lo_x, lo_y], [hi_x, hi_y]]` | `[[0, 0], [512, 512]]` | Push-T pixel space |
//! | `window` | CQ, sets in the sliding window | 4 | paper §3 (PH − 1 for PH = 5) |
//! | `sigma` | fixed mix of the `bid` selector, `[0, 1]` | 0.5 | paper §2.3 "uniform balancing" |
//! | `distance` | per-step distance, `euclidean` or `cosine` | euclidean | paper; `cosine` = official HEAD |
//! | `normalize_weights` | per-step averages instead of sums | false | `true` = official code's scale |
//! | `knn` | forward-contrast means over `all` samples, `half` (k = n/2) or `k` nearest | all | `half` = official code |
//!
//! `normalize_weights = true` makes both losses per-step averages, the scale of the official code:
//! L_B uses `ρ^τ / Σ ρ^τ'` and L_F averages over the PH steps instead of summing.
//!
//! ```
//! let p = bid::Params { bins: 8, ..Default::default() }.check().unwrap();
//! assert_eq!(p.grid().bins(), 8);
//! let e = bid::Params { decay: 1.5, ..Default::default() }.check().unwrap_err();
//! assert!(e.to_string().contains("decay"));
//! ```

use crate::{Error, Result};
use std::fmt;
use std::str::FromStr;

/// Per-step distance between two 2-D actions, used by both losses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum Distance {
    /// `‖a − b‖₂` (paper §2.3, official Oct-2024 code).
    #[default]
    Euclidean,
    /// `1 − a·b / (max(‖a‖, ε)·max(‖b‖, ε))`, ε = 1e-8, on raw pixel coordinates (official HEAD code,
    /// `torch.nn.functional.cosine_similarity`).
    Cosine,
}

impl Distance {
    /// The name used in parameters and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Distance::Euclidean => "euclidean",
            Distance::Cosine => "cosine",
        }
    }
}

impl FromStr for Distance {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "euclidean" => Ok(Distance::Euclidean),
            "cosine" => Ok(Distance::Cosine),
            _ => Err(Error::UnknownDistance { name: s.into() }),
        }
    }
}

impl fmt::Display for Distance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which samples the forward-contrast means run over.
///
/// With k nearest, the positive term follows the official `topk(k)` then "drop the first"
/// (the self-distance): it averages the `k − 1` nearest other candidates; the negative term averages the
/// `k` nearest weak samples. k is clamped to the set sizes; an empty mean counts as 0.
/// JSON: `"all"`, `"half"` or an integer `k >= 1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Knn {
    /// Means over all other candidates and all weak samples (paper §2.3).
    #[default]
    All,
    /// `k = max(1, n / 2)`, n = number of candidates scored (official code, `factor = 2`).
    Half,
    /// A fixed k (counting the self-distance, as the official `topk` does).
    K(usize),
}

impl Knn {
    /// The k for a set of `n` candidates, or `None` for [`Knn::All`].
    pub fn k(self, n: usize) -> Option<usize> {
        match self {
            Knn::All => None,
            Knn::Half => Some((n / 2).max(1)),
            Knn::K(k) => Some(k),
        }
    }
}

#[cfg(feature = "serde")]
mod knn_serde {
    use super::Knn;
    use serde::de::{self, Visitor};
    use serde::{Deserializer, Serializer};
    use std::fmt;

    impl serde::Serialize for Knn {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            match self {
                Knn::All => s.serialize_str("all"),
                Knn::Half => s.serialize_str("half"),
                Knn::K(k) => s.serialize_u64(*k as u64),
            }
        }
    }

    struct KnnVisitor;

    impl Visitor<'_> for KnnVisitor {
        type Value = Knn;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("knn: \"all\", \"half\" or an integer k >= 1")
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<Knn, E> {
            match v {
                "all" => Ok(Knn::All),
                "half" => Ok(Knn::Half),
                _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
            }
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Knn, E> {
            usize::try_from(v)
                .map(Knn::K)
                .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<Knn, E> {
            if v >= 0 {
                self.visit_u64(v as u64)
            } else {
                Err(E::invalid_value(de::Unexpected::Signed(v), &self))
            }
        }
    }

    impl<'de> serde::Deserialize<'de> for Knn {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Knn, D::Error> {
            d.deserialize_any(KnnVisitor)
        }
    }
}

/// Deserialisers whose type errors name the field (serde_json alone reports only line and column).
#[cfg(feature = "serde")]
pub(crate) mod named {
    use serde::Deserializer;
    use serde::de::{self, Visitor};
    use std::fmt;

    struct Number(&'static str);

    impl Visitor<'_> for Number {
        type Value = f64;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "params.{}: a number", self.0)
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<f64, E> {
            Ok(v)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<f64, E> {
            Ok(v as f64)
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<f64, E> {
            Ok(v as f64)
        }
    }

    struct Count(&'static str);

    impl Visitor<'_> for Count {
        type Value = usize;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "params.{}: an integer >= 1", self.0)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<usize, E> {
            usize::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<usize, E> {
            if v >= 0 {
                self.visit_u64(v as u64)
            } else {
                Err(E::invalid_value(de::Unexpected::Signed(v), &self))
            }
        }
    }

    struct Int(&'static str);

    impl Visitor<'_> for Int {
        type Value = i64;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "{}: an integer", self.0)
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<i64, E> {
            Ok(v)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<i64, E> {
            i64::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
        }
    }

    /// The action horizon of a score request.
    pub(crate) fn ah<'de, D: Deserializer<'de>>(d: D) -> Result<i64, D::Error> {
        d.deserialize_i64(Int("ah"))
    }

    macro_rules! field {
        ($name:ident, $visitor:ident, $ty:ty, $method:ident) => {
            pub(super) fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
                d.$method($visitor(stringify!($name)))
            }
        };
    }
    field!(decay, Number, f64, deserialize_f64);
    field!(s, Number, f64, deserialize_f64);
    field!(gamma, Number, f64, deserialize_f64);
    field!(sigma, Number, f64, deserialize_f64);
    field!(bins, Count, usize, deserialize_u64);
    field!(window, Count, usize, deserialize_u64);
}

/// Unchecked selector hyper-parameters; see the module table for meanings and defaults.
///
/// In JSON every field is optional (missing fields take their defaults) and unknown fields are rejected.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct Params {
    /// ρ of backward coherence, `(0, 1]`.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::decay"))]
    pub decay: f64,
    /// TVD sharpness s, `≥ 0`.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::s"))]
    pub s: f64,
    /// γ of the TVD weights, `(0, 1]`.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::gamma"))]
    pub gamma: f64,
    /// Histogram bins per axis b.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::bins"))]
    pub bins: usize,
    /// Histogram bounds `[[lo_x, lo_y], [hi_x, hi_y]]`.
    pub bounds: [[f64; 2]; 2],
    /// Sliding window length CQ.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::window"))]
    pub window: usize,
    /// Fixed mix σ of the `bid` selector.
    #[cfg_attr(feature = "serde", serde(deserialize_with = "named::sigma"))]
    pub sigma: f64,
    /// Per-step distance.
    pub distance: Distance,
    /// Per-step averages (official scale) instead of the paper's sums.
    pub normalize_weights: bool,
    /// Forward-contrast neighbourhood.
    pub knn: Knn,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            decay: 0.9,
            s: 1.0,
            gamma: 0.9,
            bins: 12,
            bounds: [tvd::PUSHT_LO, tvd::PUSHT_HI],
            window: 4,
            sigma: 0.5,
            distance: Distance::Euclidean,
            normalize_weights: false,
            knn: Knn::All,
        }
    }
}

/// Checked parameters: the only kind the selectors accept. Built by [`Params::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct ValidParams {
    params: Params,
    grid: tvd::Grid,
}

fn unit_open_closed(x: f64) -> bool {
    x.is_finite() && x > 0.0 && x <= 1.0
}

impl Params {
    /// Checks every field, returning the first invalid one as an error that names it.
    pub fn check(&self) -> Result<ValidParams> {
        let p = self;
        if !unit_open_closed(p.decay) {
            return Err(Error::InvalidDecay(p.decay));
        }
        if !(p.s.is_finite() && p.s >= 0.0) {
            return Err(Error::InvalidS(p.s));
        }
        // γ, b, the bounds and CQ are the TVD estimator's parameters: `tvd` checks them.
        tvd::check_gamma(p.gamma)?;
        let grid = tvd::Grid::new(p.bins, p.bounds[0], p.bounds[1])?;
        tvd::check_window(p.window)?;
        if !(p.sigma.is_finite() && (0.0..=1.0).contains(&p.sigma)) {
            return Err(Error::InvalidSigma(p.sigma));
        }
        if p.knn == Knn::K(0) {
            return Err(Error::InvalidKnn(0));
        }
        Ok(ValidParams {
            params: p.clone(),
            grid,
        })
    }
}

impl ValidParams {
    /// The parameters as given (e.g. to serialise them next to results).
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// ρ of backward coherence.
    pub fn decay(&self) -> f64 {
        self.params.decay
    }
    /// TVD sharpness s.
    pub fn s(&self) -> f64 {
        self.params.s
    }
    /// γ of the TVD weights.
    pub fn gamma(&self) -> f64 {
        self.params.gamma
    }
    /// The histogram grid (b x b over the bounds).
    pub fn grid(&self) -> tvd::Grid {
        self.grid
    }
    /// Sliding window length CQ.
    pub fn window(&self) -> usize {
        self.params.window
    }
    /// Fixed mix σ of the `bid` selector.
    pub fn sigma(&self) -> f64 {
        self.params.sigma
    }
    /// Per-step distance.
    pub fn distance(&self) -> Distance {
        self.params.distance
    }
    /// Per-step averages instead of sums.
    pub fn normalize_weights(&self) -> bool {
        self.params.normalize_weights
    }
    /// Forward-contrast neighbourhood.
    pub fn knn(&self) -> Knn {
        self.params.knn
    }
}

impl Default for ValidParams {
    fn default() -> Self {
        Params::default().check().expect("defaults are valid")
    }
}
