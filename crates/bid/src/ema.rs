//! bid_lerobot's EMA sampler: one new chunk per decision, blended with the prior before execution.
//!
//! A baseline the paper omits. The official `ema_sampler` (bid_lerobot HEAD,
//! `lerobot/common/samplers/single.py`, N = 1, β = 0.25) draws one chunk `new` (PH steps) at a decision
//! and, when a prior exists (the previous plan shifted by AH, CH = PH − AH steps, noised by the
//! evaluation like every prior), executes
//!
//! `pred = β·[prior, new[CH..]] + (1 − β)·new`, i.e. `pred[τ] = β·prior[τ] + (1 − β)·new[τ]` for τ < CH
//! and `pred[τ] = new[τ]` after;
//!
//! without a prior (first decision; AH = PH, where the prior is empty) `pred = new`. `pred` is then the
//! plan: its first AH actions are executed and `pred[AH..]` is the next prior, so the smoothing is
//! recursive. [`Ema::blend`] takes the prior from the caller (the evaluation's noised plan, as the
//! official code); [`Ema::blend_own`] uses the Ema's own last output shifted by AH (no external noise).
//!
//! ```
//! use bid::{Ema, EmaParams};
//! let mut ema = Ema::new(&EmaParams::default().check().unwrap(), 3).unwrap(); // β = 0.25, PH = 3
//! let first = ema.blend_own(&[[0.0, 0.0], [4.0, 0.0], [8.0, 0.0]], 1).unwrap().to_vec();
//! assert_eq!(first[2], [8.0, 0.0]); // no prior yet: the new chunk
//! let next = ema.blend_own(&[[8.0, 0.0], [8.0, 0.0], [8.0, 0.0]], 1).unwrap();
//! // prior = [4, 8]: 0.25·4 + 0.75·8 = 7, 0.25·8 + 0.75·8 = 8, then the new tail.
//! assert_eq!(next, &[[7.0, 0.0], [8.0, 0.0], [8.0, 0.0]]);
//! ```

use crate::{Error, Result};

/// EMA parameters, unchecked.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct EmaParams {
    /// Weight of the prior, `[0, 1]` (official: 0.25); 0 executes the new chunk unchanged.
    pub beta: f64,
}

impl Default for EmaParams {
    /// The official β = 0.25.
    fn default() -> Self {
        Self { beta: 0.25 }
    }
}

/// Checked [`EmaParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidEmaParams(EmaParams);

impl EmaParams {
    /// Checks `beta`.
    pub fn check(&self) -> Result<ValidEmaParams> {
        if !(0.0..=1.0).contains(&self.beta) {
            return Err(Error::InvalidEmaBeta(self.beta));
        }
        Ok(ValidEmaParams(*self))
    }
}

impl Default for ValidEmaParams {
    /// The official β = 0.25.
    fn default() -> Self {
        Self(EmaParams::default())
    }
}

impl ValidEmaParams {
    /// The parameters.
    pub fn get(&self) -> &EmaParams {
        &self.0
    }
}

/// Per-episode EMA state: the last plan. Call [`Ema::reset`] between episodes.
#[derive(Clone, Debug)]
pub struct Ema {
    beta: f64,
    ph: usize,
    out: Vec<[f32; 2]>,
    /// Scratch for the own-prior path (the previous plan's tail).
    prior: Vec<[f32; 2]>,
    has_out: bool,
}

impl Ema {
    /// An EMA for chunks of `ph ≥ 1` steps.
    pub fn new(params: &ValidEmaParams, ph: usize) -> Result<Self> {
        if ph == 0 {
            return Err(tvd::Error::ZeroHorizon.into());
        }
        Ok(Self {
            beta: params.get().beta,
            ph,
            out: vec![[0.0; 2]; ph],
            prior: Vec::with_capacity(ph),
            has_out: false,
        })
    }

    /// Forgets the last plan (start of an episode).
    pub fn reset(&mut self) {
        self.has_out = false;
    }

    /// The last plan, if any this episode.
    pub fn last(&self) -> Option<&[[f32; 2]]> {
        self.has_out.then_some(&self.out[..])
    }

    /// The plan for a decision executed with action horizon `ah`: `new` (PH steps) blended with
    /// `prior` (PH − AH steps, or `None`; an empty prior counts as none).
    pub fn blend(
        &mut self,
        new: &[[f32; 2]],
        prior: Option<&[[f32; 2]]>,
        ah: usize,
    ) -> Result<&[[f32; 2]]> {
        self.validate(new, ah)?;
        if let Some(p) = prior
            && p.len() != self.ph - ah
        {
            return Err(Error::PriorLength {
                expected: self.ph - ah,
                got: p.len(),
            });
        }
        let (beta, out) = (self.beta, &mut self.out);
        mix(beta, new, prior.unwrap_or(&[]), out);
        self.has_out = true;
        Ok(&self.out)
    }

    /// [`Ema::blend`] with the Ema's own last plan shifted by `ah` as the prior (none at the first call).
    pub fn blend_own(&mut self, new: &[[f32; 2]], ah: usize) -> Result<&[[f32; 2]]> {
        self.validate(new, ah)?;
        self.prior.clear();
        if self.has_out {
            self.prior.extend_from_slice(&self.out[ah..]);
        }
        mix(self.beta, new, &self.prior, &mut self.out);
        self.has_out = true;
        Ok(&self.out)
    }

    fn validate(&self, new: &[[f32; 2]], ah: usize) -> Result<()> {
        if new.len() != self.ph {
            return Err(Error::ChunkLength {
                field: "new".into(),
                expected: self.ph,
                got: new.len(),
            });
        }
        if ah == 0 || ah > self.ph {
            return Err(Error::InvalidAh {
                ah: ah as i64,
                ph: self.ph,
            });
        }
        Ok(())
    }
}

/// `out[τ] = β·prior[τ] + (1 − β)·new[τ]` for τ < prior.len(), `new[τ]` after.
fn mix(beta: f64, new: &[[f32; 2]], prior: &[[f32; 2]], out: &mut [[f32; 2]]) {
    for (t, (o, n)) in out.iter_mut().zip(new).enumerate() {
        *o = match prior.get(t) {
            Some(p) => [
                (beta * f64::from(p[0]) + (1.0 - beta) * f64::from(n[0])) as f32,
                (beta * f64::from(p[1]) + (1.0 - beta) * f64::from(n[1])) as f32,
            ],
            None => *n,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_and_shapes_name_the_field() {
        for beta in [-0.1, 1.5, f64::NAN] {
            let e = EmaParams { beta }.check().unwrap_err();
            assert!(e.to_string().starts_with("beta (EMA"), "{e}");
        }
        let mut ema = Ema::new(&EmaParams::default().check().unwrap(), 5).unwrap();
        let c = [[1.0f32, 2.0]; 5];
        assert_eq!(
            ema.blend(&c[..4], None, 1).unwrap_err().to_string(),
            "new: has 4 steps, expected PH = 5"
        );
        assert!(
            ema.blend(&c, Some(&c[..3]), 1)
                .unwrap_err()
                .to_string()
                .contains("PH - AH = 4")
        );
        assert!(ema.blend_own(&c, 6).is_err());
        assert_eq!(ema.last(), None, "refused inputs leave no plan");
        assert!(Ema::new(&EmaParams::default().check().unwrap(), 0).is_err());
    }

    #[test]
    fn open_loop_blends_only_the_overlap_and_reset_forgets() {
        // AH = 3, PH = 5: the prior covers 2 steps.
        let mut ema = Ema::new(&EmaParams { beta: 0.5 }.check().unwrap(), 5).unwrap();
        let a: Vec<[f32; 2]> = (0..5).map(|k| [10.0 * k as f32, 0.0]).collect();
        let b = vec![[100.0f32, 100.0]; 5];
        ema.blend_own(&a, 3).unwrap();
        let p = ema.blend_own(&b, 3).unwrap();
        // prior = a[3..] = [30, 40] → 65, 70, then b.
        assert_eq!(
            p,
            &[
                [65.0, 50.0],
                [70.0, 50.0],
                [100.0, 100.0],
                [100.0, 100.0],
                [100.0, 100.0]
            ]
        );
        ema.reset();
        assert_eq!(ema.last(), None);
        assert_eq!(ema.blend_own(&b, 3).unwrap(), &b[..]);
        // AH = PH: the prior is empty, the new chunk is executed as is.
        let mut ema = Ema::new(&EmaParams { beta: 0.5 }.check().unwrap(), 5).unwrap();
        ema.blend_own(&a, 5).unwrap();
        assert_eq!(ema.blend_own(&b, 5).unwrap(), &b[..]);
        assert_eq!(ema.blend(&b, Some(&[]), 5).unwrap(), &b[..]);
    }
}
