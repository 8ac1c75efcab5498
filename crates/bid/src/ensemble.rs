//! ACT-style temporal ensembling (AH = 1): the executed action at step t is an exponentially weighted
//! mean of every stored chunk's prediction for step t.
//!
//! A baseline the paper omits. ACT (Zhao et al. 2023, "Learning Fine-Grained Bimanual
//! Manipulation with Low-Cost Hardware", code `tonyzhaozh/act`, `imitate_episodes.py::eval_bc`) queries the
//! policy every step, writes the chunk predicted at step t' into row t' of `all_time_actions` (columns
//! t'..t'+PH), and executes `Σ_i w_i·all_time_actions[i, t]` over the populated rows i, oldest first, with
//! `w_i = exp(−m·i) / Σ_j exp(−m·j)` and m = 0.01. So i = 0 is the **oldest** prediction and, for m > 0,
//! the heaviest; m = 0 is the plain mean. At most PH chunks cover a step, so PH are kept.
//!
//! ```
//! use bid::{EnsembleParams, TemporalEnsemble};
//! let p = EnsembleParams::default().check().unwrap(); // m = 0.01
//! let mut ens = TemporalEnsemble::new(&p, 3).unwrap();
//! // Two chunks of PH = 3; at the second step, chunk 0's prediction for step 1 and chunk 1's for step 1.
//! assert_eq!(ens.push(&[[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]]).unwrap(), [0.0, 0.0]);
//! let a = ens.push(&[[12.0, 2.0], [22.0, 2.0], [32.0, 2.0]]).unwrap();
//! let w0 = 1.0 / (1.0 + (-0.01f64).exp()); // weight of the older prediction
//! assert!((f64::from(a[0]) - (w0 * 10.0 + (1.0 - w0) * 12.0)).abs() < 1e-4);
//! ```
//!
//! Deterministic; no allocation after construction.

use crate::{Error, Result};

/// Temporal-ensembling parameters, unchecked.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EnsembleParams {
    /// m in `w_i = exp(−m·i)`, i = 0 the oldest prediction; `≥ 0` (ACT: 0.01).
    pub m: f64,
}

impl Default for EnsembleParams {
    /// ACT's m = 0.01.
    fn default() -> Self {
        Self { m: 0.01 }
    }
}

/// Checked [`EnsembleParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidEnsembleParams(EnsembleParams);

impl EnsembleParams {
    /// Checks `m`.
    pub fn check(&self) -> Result<ValidEnsembleParams> {
        if !(self.m.is_finite() && self.m >= 0.0) {
            return Err(Error::InvalidEnsembleRate(self.m));
        }
        Ok(ValidEnsembleParams(*self))
    }
}

impl Default for ValidEnsembleParams {
    /// ACT's m = 0.01.
    fn default() -> Self {
        Self(EnsembleParams::default())
    }
}

impl ValidEnsembleParams {
    /// The parameters.
    pub fn get(&self) -> &EnsembleParams {
        &self.0
    }
}

/// Per-episode temporal ensemble over the last PH chunks; call [`TemporalEnsemble::reset`] between episodes.
#[derive(Clone, Debug)]
pub struct TemporalEnsemble {
    ph: usize,
    /// `exp(−m·i)`, i = 0..PH.
    raw: Vec<f64>,
    /// Ring buffer of PH chunks of PH actions.
    chunks: Vec<[f32; 2]>,
    /// Slot of the oldest stored chunk.
    head: usize,
    /// Chunks stored (≤ PH).
    len: usize,
}

impl TemporalEnsemble {
    /// An empty ensemble for chunks of `ph ≥ 1` steps.
    pub fn new(params: &ValidEnsembleParams, ph: usize) -> Result<Self> {
        if ph == 0 {
            return Err(tvd::Error::ZeroHorizon.into());
        }
        let m = params.get().m;
        Ok(Self {
            ph,
            raw: (0..ph).map(|i| (-m * i as f64).exp()).collect(),
            chunks: vec![[0.0; 2]; ph * ph],
            head: 0,
            len: 0,
        })
    }

    /// Forgets every chunk (start of an episode).
    pub fn reset(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Chunks currently covering the next step.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` before the first chunk of an episode.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Normalised weight of the `i`-th oldest of `count` predictions (`i < count ≤ PH`).
    pub fn weight(&self, i: usize, count: usize) -> f64 {
        assert!(
            i < count && count <= self.ph,
            "weight({i}, {count}) with PH = {}",
            self.ph
        );
        self.raw[i] / self.raw[..count].iter().sum::<f64>()
    }

    /// Records the chunk predicted at this step (PH actions, the first for this step) and returns the
    /// action to execute now: the weighted mean of the predictions for this step of the last
    /// `min(PH, steps so far)` chunks.
    pub fn push(&mut self, chunk: &[[f32; 2]]) -> Result<[f32; 2]> {
        let ph = self.ph;
        if chunk.len() != ph {
            return Err(Error::ChunkLength {
                field: "chunk".into(),
                expected: ph,
                got: chunk.len(),
            });
        }
        let slot = if self.len == ph {
            let s = self.head;
            self.head = (self.head + 1) % ph;
            s
        } else {
            self.len += 1;
            (self.head + self.len - 1) % ph
        };
        self.chunks[slot * ph..(slot + 1) * ph].copy_from_slice(chunk);
        let n = self.len;
        let total: f64 = self.raw[..n].iter().sum();
        let mut acc = [0.0f64; 2];
        for j in 0..n {
            // The j-th oldest chunk was pushed n − 1 − j steps ago: its prediction for now is that index.
            let s = (self.head + j) % ph;
            let a = self.chunks[s * ph + (n - 1 - j)];
            let w = self.raw[j] / total;
            acc[0] += w * f64::from(a[0]);
            acc[1] += w * f64::from(a[1]);
        }
        Ok([acc[0] as f32, acc[1] as f32])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_the_field() {
        for m in [-0.1, f64::NAN, f64::INFINITY] {
            let e = EnsembleParams { m }.check().unwrap_err();
            assert!(e.to_string().starts_with("m (temporal-ensemble"), "{e}");
        }
        let p = EnsembleParams::default().check().unwrap();
        assert!(TemporalEnsemble::new(&p, 0).is_err());
        let mut e = TemporalEnsemble::new(&p, 3).unwrap();
        let err = e.push(&[[0.0; 2]; 2]).unwrap_err();
        assert_eq!(err.to_string(), "chunk: has 2 steps, expected PH = 3");
        assert!(e.is_empty(), "a refused chunk is not recorded");
    }

    #[test]
    fn weights_sum_to_one_and_favour_the_oldest() {
        let p = EnsembleParams { m: 0.5 }.check().unwrap();
        let e = TemporalEnsemble::new(&p, 5).unwrap();
        for count in 1..=5 {
            let w: Vec<f64> = (0..count).map(|i| e.weight(i, count)).collect();
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(w.windows(2).all(|p| p[0] > p[1]));
            assert!((w[0] / w[count - 1] - (0.5 * (count - 1) as f64).exp()).abs() < 1e-9);
        }
        let flat = TemporalEnsemble::new(&EnsembleParams { m: 0.0 }.check().unwrap(), 4).unwrap();
        assert!((0..4).all(|i| (flat.weight(i, 4) - 0.25).abs() < 1e-15));
    }
}
