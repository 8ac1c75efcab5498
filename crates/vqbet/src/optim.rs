//! Adam / AdamW on a flat parameter buffer, and global gradient-norm clipping.
//!
//! Update (PyTorch semantics): `m <- b1 m + (1-b1) g`, `v <- b2 v + (1-b2) g^2`,
//! `p <- p - lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)`. Weight decay is either L2
//! (`g <- g + wd p`, `torch.optim.Adam(weight_decay=...)`, phase 1 of the reference) or decoupled
//! (`p <- p (1 - lr wd)` before the update, `torch.optim.AdamW`, phase 2), applied where the per-scalar
//! decay mask is set. Moments are flushed to zero below [`Float::TINY`] (no subnormals from parameters
//! whose gradient is exactly zero, e.g. dead ReLU units). The update is element-wise, so running it over
//! parallel chunks gives the same bits as a sequential loop.

use crate::float::Float;
use rayon::prelude::*;

/// How weight decay enters the update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightDecay {
    /// Added to the gradient (`torch.optim.Adam`).
    L2,
    /// Decoupled, multiplies the parameters (`torch.optim.AdamW`).
    Decoupled,
}

/// Adam state over one flat parameter buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam<T> {
    /// First moments.
    pub m: Vec<T>,
    /// Second moments.
    pub v: Vec<T>,
    /// Steps taken (bias correction).
    pub t: u64,
    /// Per-scalar weight-decay flags.
    pub decay_mask: Vec<bool>,
    /// `(beta1, beta2)`.
    pub betas: [f64; 2],
    /// Denominator epsilon.
    pub eps: f64,
    /// Weight-decay coefficient.
    pub weight_decay: f64,
    /// L2 or decoupled weight decay.
    pub mode: WeightDecay,
}

const CHUNK: usize = 1 << 14;

impl<T: Float> Adam<T> {
    /// Zero moments for `n` parameters.
    pub fn new(
        decay_mask: Vec<bool>,
        betas: [f64; 2],
        eps: f64,
        weight_decay: f64,
        mode: WeightDecay,
    ) -> Self {
        let n = decay_mask.len();
        Adam {
            m: vec![T::ZERO; n],
            v: vec![T::ZERO; n],
            t: 0,
            decay_mask,
            betas,
            eps,
            weight_decay,
            mode,
        }
    }

    /// One update of `params` with `grads` at learning rate `lr`.
    pub fn step(&mut self, params: &mut [T], grads: &[T], lr: f64) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.t += 1;
        let [b1, b2] = self.betas;
        let bc1 = 1.0 - b1.powi(self.t as i32);
        let bc2 = 1.0 - b2.powi(self.t as i32);
        let step_size = T::from_f64(lr / bc1);
        let inv_sqrt_bc2 = T::from_f64(1.0 / bc2.sqrt());
        let (b1t, b2t) = (T::from_f64(b1), T::from_f64(b2));
        let (ob1, ob2) = (T::ONE - b1t, T::ONE - b2t);
        let eps = T::from_f64(self.eps);
        let wd = T::from_f64(self.weight_decay);
        let shrink = T::from_f64(1.0 - lr * self.weight_decay);
        let mode = self.mode;
        params
            .par_chunks_mut(CHUNK)
            .zip(grads.par_chunks(CHUNK))
            .zip(self.m.par_chunks_mut(CHUNK))
            .zip(self.v.par_chunks_mut(CHUNK))
            .zip(self.decay_mask.par_chunks(CHUNK))
            .for_each(|((((p, g), m), v), mask)| {
                for i in 0..p.len() {
                    let mut gi = g[i];
                    if mask[i] {
                        match mode {
                            WeightDecay::L2 => gi += wd * p[i],
                            WeightDecay::Decoupled => p[i] *= shrink,
                        }
                    }
                    m[i] = (b1t * m[i] + ob1 * gi).flush_tiny();
                    v[i] = (b2t * v[i] + ob2 * gi * gi).flush_tiny();
                    let denom = v[i].sqrt() * inv_sqrt_bc2 + eps;
                    p[i] -= step_size * m[i] / denom;
                }
            });
    }
}

/// Global L2 norm of `grads`: `f64` sums of fixed chunks (in parallel, into `partials`), added in
/// chunk order, so the result does not depend on the thread count.
pub fn grad_norm<T: Float>(grads: &[T], partials: &mut Vec<f64>) -> f64 {
    partials.resize(grads.len().div_ceil(CHUNK), 0.0);
    partials
        .par_iter_mut()
        .zip(grads.par_chunks(CHUNK))
        .for_each(|(p, c)| *p = crate::tensor::sum_sq(c));
    partials.iter().sum::<f64>().sqrt()
}

/// Scales `grads` so that their norm is at most `max_norm` (PyTorch `clip_grad_norm_`); returns the
/// norm before clipping. `max_norm = 0` disables clipping.
pub fn clip_grad_norm<T: Float>(grads: &mut [T], max_norm: f64, partials: &mut Vec<f64>) -> f64 {
    let norm = grad_norm(grads, partials);
    if max_norm > 0.0 && norm > max_norm {
        let s = T::from_f64(max_norm / (norm + 1e-6));
        grads
            .par_chunks_mut(CHUNK)
            .for_each(|c| c.iter_mut().for_each(|g| *g *= s));
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_adam_step_moves_by_lr_against_the_gradient_sign() {
        // With bias correction, step 1 is p -= lr * g / (|g| + eps) ~ lr * sign(g).
        let mut opt = Adam::<f64>::new(
            vec![false; 3],
            [0.9, 0.999],
            1e-8,
            0.0,
            WeightDecay::Decoupled,
        );
        let mut p = vec![1.0, 2.0, 3.0];
        opt.step(&mut p, &[0.5, -2.0, 0.0], 0.1);
        assert!((p[0] - 0.9).abs() < 1e-6 && (p[1] - 2.1).abs() < 1e-6 && p[2] == 3.0);
    }

    #[test]
    fn decoupled_decay_shrinks_only_masked_parameters() {
        let mut opt = Adam::<f64>::new(
            vec![true, false],
            [0.9, 0.999],
            1e-8,
            0.5,
            WeightDecay::Decoupled,
        );
        let mut p = vec![1.0, 1.0];
        opt.step(&mut p, &[0.0, 0.0], 0.1);
        assert!((p[0] - 0.95).abs() < 1e-12 && p[1] == 1.0);
    }

    #[test]
    fn adam_minimises_a_quadratic() {
        let mut opt = Adam::<f32>::new(vec![true; 2], [0.9, 0.999], 1e-8, 1e-4, WeightDecay::L2);
        let mut p = vec![3.0f32, -2.0];
        for _ in 0..2000 {
            let g = vec![2.0 * (p[0] - 1.0), 2.0 * (p[1] + 0.5)];
            opt.step(&mut p, &g, 0.01);
        }
        assert!(
            (p[0] - 1.0).abs() < 1e-2 && (p[1] + 0.5).abs() < 1e-2,
            "{p:?}"
        );
    }

    #[test]
    fn clipping_caps_the_norm() {
        let mut g = vec![3.0f64, 4.0];
        let n = clip_grad_norm(&mut g, 1.0, &mut Vec::new());
        assert!((n - 5.0).abs() < 1e-12);
        assert!((grad_norm(&g, &mut Vec::new()) - 1.0).abs() < 1e-6);
        let mut g = vec![0.3f64, 0.4];
        clip_grad_norm(&mut g, 1.0, &mut Vec::new());
        assert_eq!(g, vec![0.3, 0.4]);
    }
}
