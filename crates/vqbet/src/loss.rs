//! Phase-2 loss of VQ-BeT (docs/reference/vqbet.md §1.5): focal loss on the code logits of every
//! residual layer plus an L1 loss on the reconstructed action chunk.
//!
//! For each token row, `loss = w_p focal(logits_0, code_0) + w_s sum_{g>0} focal(logits_g, code_g) +
//! w_o mean_k |decode(c) + sum_g offset[g, c_g] - chunk|`, averaged over rows (focal) and over
//! rows x chunk elements (L1), exactly as `FocalLoss(gamma).mean()` and `nn.L1Loss()` of the reference.
//! The codes `c` at which offsets are read are either sampled from `softmax(logits / T)` (official)
//! or the ground-truth codes, or per row one of the two ([`OffsetCodes`]); the decoded part is a constant (the VQ-VAE is frozen),
//! so the L1 term trains the offset head and, through it, the GPT.
//!
//! Focal loss (Lin et al.): `FL = -(1 - p_t)^gamma log p_t`; with `A = -(1-p_t)^gamma + gamma (1-p_t)^(gamma-1) p_t log p_t`,
//! `dFL/dz_j = A (delta_tj - p_j)`. Optional label smoothing ε mixes in the cross-entropy against the
//! uniform code distribution ([`smoothed_focal`]); ε = 0 is the reference loss.

use crate::config::{LossParams, OffsetCodes};
use crate::float::Float;
use rand::RngExt;

/// Un-normalised sums of the loss terms over the rows of one shard.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LossSums {
    /// Sum over rows of the focal loss of residual layer 0.
    pub focal_primary: f64,
    /// Sum over rows of the focal losses of layers >= 1.
    pub focal_secondary: f64,
    /// Sum over rows and chunk elements of `|predicted - target|`, pixels.
    pub l1: f64,
    /// Rows scored.
    pub rows: usize,
}

impl LossSums {
    /// Adds another shard's sums.
    pub fn add(&mut self, o: &LossSums) {
        self.focal_primary += o.focal_primary;
        self.focal_secondary += o.focal_secondary;
        self.l1 += o.l1;
        self.rows += o.rows;
    }

    /// The weighted, normalised loss.
    pub fn total(&self, w: &LossParams, chunk_dim: usize) -> f64 {
        let n = self.rows.max(1) as f64;
        w.primary_weight * self.focal_primary / n
            + w.secondary_weight * self.focal_secondary / n
            + w.offset_weight * self.l1 / (n * chunk_dim as f64)
    }

    /// Mean absolute action error in pixels.
    pub fn l1_px(&self, chunk_dim: usize) -> f64 {
        self.l1 / (self.rows.max(1) as f64 * chunk_dim as f64)
    }
}

/// `out = softmax(z / temperature)`.
pub fn softmax<T: Float>(z: &[T], temperature: T, out: &mut [T]) {
    let inv_t = T::ONE / temperature;
    let mx = z
        .iter()
        .fold(T::from_f64(f64::NEG_INFINITY), |m, &v| m.max(v));
    let mut sum = T::ZERO;
    for (o, &v) in out.iter_mut().zip(z) {
        *o = ((v - mx) * inv_t).exp();
        sum += *o;
    }
    let inv = T::ONE / sum;
    for o in out.iter_mut() {
        *o *= inv;
    }
}

/// Index drawn from `probs` (summing to ~1) by inverse CDF with `u` uniform in `[0, 1)`.
#[inline]
pub fn sample_index<T: Float>(probs: &[T], u: f64) -> usize {
    let total: f64 = probs.iter().map(|p| p.to_f64()).sum();
    let target = u * total;
    let mut acc = 0.0;
    for (i, p) in probs.iter().enumerate() {
        acc += p.to_f64();
        if target < acc {
            return i;
        }
    }
    // Rounding: fall back to the last index with non-zero mass.
    probs.iter().rposition(|p| *p > T::ZERO).unwrap_or(0)
}

/// Focal loss of one row; adds `scale * dFL/dz` to `dz` and returns `FL`.
pub fn focal<T: Float>(z: &[T], target: usize, gamma: f64, scale: T, dz: &mut [T]) -> f64 {
    let mx = z
        .iter()
        .fold(T::from_f64(f64::NEG_INFINITY), |m, &v| m.max(v));
    let sum: T = z.iter().map(|&v| (v - mx).exp()).sum();
    let log_sum = sum.ln();
    let lpt = z[target] - mx - log_sum;
    let pt = lpt.exp();
    // 1 - p_t as the sum of the other probabilities: exact even when p_t rounds to 1.
    let one_m: T = z
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != target)
        .map(|(_, &v)| (v - mx - log_sum).exp())
        .sum();
    let g = T::from_f64(gamma);
    let pow_g = if gamma == 0.0 { T::ONE } else { one_m.powf(g) };
    let loss = -(pow_g * lpt);
    let mut a = -pow_g;
    if gamma != 0.0 && one_m > T::ZERO {
        a += g * one_m.powf(g - T::ONE) * pt * lpt;
    }
    for (j, (d, &v)) in dz.iter_mut().zip(z).enumerate() {
        let pj = (v - mx - log_sum).exp();
        let delta = if j == target { T::ONE } else { T::ZERO };
        *d += scale * a * (delta - pj);
    }
    loss.to_f64()
}

/// [`focal`] with label smoothing ε: adds `scale · d/dz [(1 − ε) FL + ε H(u, p)]` to `dz`, `H(u, p) =
/// −(1/C) Σ_j log p_j`, whose gradient is `p_j − 1/C`; returns the smoothed loss. ε = 0 is [`focal`]
/// exactly (same operations, same bits).
pub fn smoothed_focal<T: Float>(
    z: &[T],
    target: usize,
    gamma: f64,
    epsilon: f64,
    scale: T,
    dz: &mut [T],
) -> f64 {
    if epsilon == 0.0 {
        return focal(z, target, gamma, scale, dz);
    }
    let eps = T::from_f64(epsilon);
    let fl = focal(z, target, gamma, scale * (T::ONE - eps), dz);
    let mx = z
        .iter()
        .fold(T::from_f64(f64::NEG_INFINITY), |m, &v| m.max(v));
    let log_sum = z.iter().map(|&v| (v - mx).exp()).sum::<T>().ln();
    let inv_c = T::ONE / T::from_usize(z.len());
    let mut h = T::ZERO;
    for (d, &v) in dz.iter_mut().zip(z) {
        let lp = v - mx - log_sum;
        h -= lp * inv_c;
        *d += scale * eps * (lp.exp() - inv_c);
    }
    (1.0 - epsilon) * fl + epsilon * h.to_f64()
}

/// Index of a code tuple in the decoded-chunk table: `sum_g c_g codes^(G-1-g)`.
#[inline]
pub fn tuple_index(codes: &[u16], n_codes: usize) -> usize {
    codes
        .iter()
        .fold(0usize, |acc, &c| acc * n_codes + c as usize)
}

/// Shapes and targets of one shard for [`bet_loss`].
pub struct LossBatch<'a, T> {
    /// Code logits `[rows, G * C]`.
    pub logits: &'a [T],
    /// Offsets `[rows, G * C * chunk_dim]`, pixels.
    pub offsets: &'a [T],
    /// Ground-truth codes `[rows, G]`.
    pub target_codes: &'a [u16],
    /// Target chunks `[rows, chunk_dim]`, pixels.
    pub target_chunks: &'a [T],
    /// Decoded chunks of every code tuple `[C^G, chunk_dim]`, pixels.
    pub decode_table: &'a [T],
    /// Rows in this shard.
    pub rows: usize,
    /// Rows in the whole batch (normaliser of the means).
    pub total_rows: usize,
    /// Residual layers `G`.
    pub layers: usize,
    /// Codes per layer `C`.
    pub codes: usize,
    /// Flattened chunk width.
    pub chunk_dim: usize,
}

/// Computes the loss sums and writes the gradients w.r.t. logits and offsets (overwritten). `scratch`
/// holds at least `C` values; `used_codes [rows, G]` receives the codes the offsets were read at.
pub fn bet_loss<T: Float, R: rand::Rng + ?Sized>(
    w: &LossParams,
    b: &LossBatch<'_, T>,
    rng: &mut R,
    d_logits: &mut [T],
    d_offsets: &mut [T],
    scratch: &mut [T],
    used_codes: &mut [u16],
) -> LossSums {
    let (g_n, c_n, cd) = (b.layers, b.codes, b.chunk_dim);
    let n = T::from_usize(b.total_rows);
    let nl = b.rows * g_n * c_n;
    d_logits[..nl].fill(T::ZERO);
    d_offsets[..nl * cd].fill(T::ZERO);
    let mut sums = LossSums {
        rows: b.rows,
        ..Default::default()
    };
    let l1_scale = T::from_f64(w.offset_weight) / (n * T::from_usize(cd));
    let temp = T::from_f64(w.sample_temperature);
    for r in 0..b.rows {
        // Mixed: one draw per row decides ground truth or sampled for all its layers.
        let at_truth = match w.offset_codes {
            OffsetCodes::GroundTruth => true,
            OffsetCodes::Sampled => false,
            OffsetCodes::Mixed => rng.random::<f64>() < w.gt_fraction,
        };
        for g in 0..g_n {
            let off = (r * g_n + g) * c_n;
            let z = &b.logits[off..off + c_n];
            let target = b.target_codes[r * g_n + g] as usize;
            let weight = if g == 0 {
                w.primary_weight
            } else {
                w.secondary_weight
            };
            let fl = smoothed_focal(
                z,
                target,
                w.focal_gamma,
                w.label_smoothing,
                T::from_f64(weight) / n,
                &mut d_logits[off..off + c_n],
            );
            if g == 0 {
                sums.focal_primary += fl;
            } else {
                sums.focal_secondary += fl;
            }
            used_codes[r * g_n + g] = if at_truth {
                target as u16
            } else {
                softmax(z, temp, &mut scratch[..c_n]);
                sample_index(&scratch[..c_n], rng.random::<f64>()) as u16
            };
        }
        let codes = &used_codes[r * g_n..(r + 1) * g_n];
        let dec = &b.decode_table[tuple_index(codes, c_n) * cd..][..cd];
        let tgt = &b.target_chunks[r * cd..(r + 1) * cd];
        for k in 0..cd {
            let mut pred = dec[k];
            for (g, &c) in codes.iter().enumerate() {
                pred += b.offsets[((r * g_n + g) * c_n + c as usize) * cd + k];
            }
            let diff = pred - tgt[k];
            sums.l1 += diff.abs().to_f64();
            // d|x|/dx = sign(x), 0 at 0 (as torch.sign).
            let s = if diff > T::ZERO {
                l1_scale
            } else if diff < T::ZERO {
                -l1_scale
            } else {
                T::ZERO
            };
            for (g, &c) in codes.iter().enumerate() {
                d_offsets[((r * g_n + g) * c_n + c as usize) * cd + k] += s;
            }
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn focal_with_gamma_zero_is_cross_entropy() {
        let z = [0.3f64, -1.2, 2.0, 0.5];
        let mut dz = [0.0; 4];
        let fl = focal(&z, 2, 0.0, 1.0, &mut dz);
        let lse = z.iter().map(|v| v.exp()).sum::<f64>().ln();
        assert!((fl - (lse - z[2])).abs() < 1e-12);
        for j in 0..4 {
            let p = (z[j] - lse).exp();
            let want = p - if j == 2 { 1.0 } else { 0.0 };
            assert!((dz[j] - want).abs() < 1e-12);
        }
    }

    #[test]
    fn focal_matches_its_definition() {
        // Reference: -(1 - p_t)^2 log p_t evaluated directly.
        let z = [1.0f64, 0.0, -0.5];
        let mut dz = [0.0; 3];
        let fl = focal(&z, 0, 2.0, 1.0, &mut dz);
        let s: f64 = z.iter().map(|v| v.exp()).sum();
        let pt = z[0].exp() / s;
        assert!((fl + (1.0 - pt).powi(2) * pt.ln()).abs() < 1e-12);
    }

    #[test]
    fn smoothed_focal_gradient_matches_finite_differences() {
        let z = [0.7f64, -0.4, 1.9, 0.1, -1.3];
        let (gamma, eps) = (2.0, 0.2);
        let mut dz = [0.0; 5];
        let loss = smoothed_focal(&z, 1, gamma, eps, 1.0, &mut dz);
        let f = |z: &[f64]| smoothed_focal(z, 1, gamma, eps, 1.0, &mut [0.0; 5]);
        assert!((loss - f(&z)).abs() < 1e-15);
        for j in 0..5 {
            let h = 1e-6;
            let (mut a, mut b) = (z, z);
            a[j] += h;
            b[j] -= h;
            let fd = (f(&a) - f(&b)) / (2.0 * h);
            assert!((fd - dz[j]).abs() < 1e-7, "{j}: {fd} vs {}", dz[j]);
        }
        // The smoothing term alone is the cross-entropy against the uniform distribution.
        let mut d0 = [0.0; 5];
        let lse = z.iter().map(|v| v.exp()).sum::<f64>().ln();
        let h_u = z.iter().map(|v| lse - v).sum::<f64>() / 5.0;
        let fl = focal(&z, 1, gamma, 1.0, &mut d0);
        assert!((loss - (0.8 * fl + 0.2 * h_u)).abs() < 1e-12);
    }

    #[test]
    fn smoothing_zero_is_the_reference_focal_bit_for_bit() {
        let z = [0.3f32, -1.2, 2.0, 0.5];
        let (mut a, mut b) = ([0.0f32; 4], [0.0f32; 4]);
        let la = focal(&z, 2, 2.0, 0.5, &mut a);
        let lb = smoothed_focal(&z, 2, 2.0, 0.0, 0.5, &mut b);
        assert_eq!(la.to_bits(), lb.to_bits());
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
    }

    #[test]
    fn sampling_follows_the_distribution() {
        let p = [0.1f64, 0.6, 0.3];
        assert_eq!(sample_index(&p, 0.0), 0);
        assert_eq!(sample_index(&p, 0.0999), 0);
        assert_eq!(sample_index(&p, 0.1001), 1);
        assert_eq!(sample_index(&p, 0.6999), 1);
        assert_eq!(sample_index(&p, 0.7001), 2);
        assert_eq!(sample_index(&p, 0.999_999_999_999), 2);
        assert_eq!(
            sample_index(&[0.5f64, 0.5, 0.0], 0.999_999_999_999_999_9),
            1
        );
    }

    #[test]
    fn tuple_index_is_mixed_radix() {
        assert_eq!(tuple_index(&[0, 0], 16), 0);
        assert_eq!(tuple_index(&[1, 0], 16), 16);
        assert_eq!(tuple_index(&[3, 5], 16), 53);
        assert_eq!(tuple_index(&[1, 2, 3], 4), 27);
    }
}
