//! Layer normalisation over the feature axis (`eps = 1e-5`, biased variance, as `torch.nn.LayerNorm`).
//!
//! Forward saves `xhat = (x - mean) * rstd` and `rstd = 1 / sqrt(var + eps)` per row. Backward:
//! `dgamma += sum dy xhat`, `dbeta += sum dy`, and with `g = dy * gamma`,
//! `dx = rstd * (g - mean(g) - xhat * mean(g * xhat))`.

use crate::float::Float;
use crate::params::ParamLayout;
use crate::tensor::{Accum, sum};

/// LayerNorm with learned scale and shift.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerNorm {
    /// Offset of `gamma` (initialised to 1).
    pub g: usize,
    /// Offset of `beta` (initialised to 0).
    pub b: usize,
    /// Normalised width.
    pub dim: usize,
}

const EPS: f64 = 1e-5;

impl LayerNorm {
    /// Registers `{name}.weight` and `{name}.bias` (`[dim]`, no weight decay).
    pub fn new(layout: &mut ParamLayout, name: &str, dim: usize) -> LayerNorm {
        let g = layout.push(format!("{name}.weight"), &[dim], false, false);
        let b = layout.push(format!("{name}.bias"), &[dim], false, false);
        LayerNorm { g, b, dim }
    }

    /// Sets `gamma = 1`, `beta = 0`.
    pub fn init<T: Float>(&self, p: &mut [T]) {
        p[self.g..self.g + self.dim].fill(T::ONE);
        p[self.b..self.b + self.dim].fill(T::ZERO);
    }

    /// `y = xhat * gamma + beta`; saves `xhat` (`rows x dim`) and `rstd` (`rows`).
    #[inline(always)] // so that inference can compile it inside a SIMD-dispatched function
    pub fn forward<T: Float>(
        &self,
        p: &[T],
        x: &[T],
        y: &mut [T],
        xhat: &mut [T],
        rstd: &mut [T],
        rows: usize,
    ) {
        let d = self.dim;
        let inv_d = T::ONE / T::from_usize(d);
        let eps = T::from_f64(EPS);
        let gamma = &p[self.g..self.g + d];
        let beta = &p[self.b..self.b + d];
        for r in 0..rows {
            let xr = &x[r * d..(r + 1) * d];
            let mean = sum(xr) * inv_d;
            let mut var = T::ZERO;
            let mut acc = [T::ZERO; 8];
            let chunks = xr.chunks_exact(8);
            for v in chunks.remainder() {
                var += (*v - mean) * (*v - mean);
            }
            for c in chunks {
                for l in 0..8 {
                    acc[l] += (c[l] - mean) * (c[l] - mean);
                }
            }
            var = (var + sum(&acc)) * inv_d;
            let rs = T::ONE / (var + eps).sqrt();
            rstd[r] = rs;
            let xh = &mut xhat[r * d..(r + 1) * d];
            let yr = &mut y[r * d..(r + 1) * d];
            for i in 0..d {
                let h = (xr[i] - mean) * rs;
                xh[i] = h;
                yr[i] = h * gamma[i] + beta[i];
            }
        }
    }

    /// Accumulates `dgamma`, `dbeta` into `grads`; writes or adds (`acc`) `dx`.
    pub fn backward<T: Float>(
        &self,
        p: &[T],
        grads: &mut [T],
        dy: &[T],
        xhat: &[T],
        rstd: &[T],
        dx: &mut [T],
        acc: Accum,
        rows: usize,
    ) {
        let d = self.dim;
        let inv_d = T::ONE / T::from_usize(d);
        let gamma = &p[self.g..self.g + d];
        for r in 0..rows {
            let dyr = &dy[r * d..(r + 1) * d];
            let xh = &xhat[r * d..(r + 1) * d];
            {
                let (dg, db) = {
                    let (lo, hi) = grads.split_at_mut(self.b.max(self.g));
                    if self.g < self.b {
                        (&mut lo[self.g..self.g + d], &mut hi[..d])
                    } else {
                        (&mut hi[..d], &mut lo[self.b..self.b + d])
                    }
                };
                for i in 0..d {
                    dg[i] += dyr[i] * xh[i];
                    db[i] += dyr[i];
                }
            }
            // Means of g and g * xhat with 8 partial sums (vectorisable, fixed order).
            let (mut a1, mut a2) = ([T::ZERO; 8], [T::ZERO; 8]);
            let full = d / 8 * 8;
            for i0 in (0..full).step_by(8) {
                for l in 0..8 {
                    let gi = dyr[i0 + l] * gamma[i0 + l];
                    a1[l] += gi;
                    a2[l] += gi * xh[i0 + l];
                }
            }
            let (mut m1, mut m2) = (sum(&a1), sum(&a2));
            for i in full..d {
                let gi = dyr[i] * gamma[i];
                m1 += gi;
                m2 += gi * xh[i];
            }
            m1 *= inv_d;
            m2 *= inv_d;
            let rs = rstd[r];
            let dxr = &mut dx[r * d..(r + 1) * d];
            for i in 0..d {
                let v = rs * (dyr[i] * gamma[i] - m1 - xh[i] * m2);
                match acc {
                    Accum::Replace => dxr[i] = v,
                    Accum::Add => dxr[i] += v,
                }
            }
        }
    }
}
