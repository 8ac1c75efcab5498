//! Residual vector quantiser with EMA codebooks (lucidrains `ResidualVQ` defaults used by VQ-BeT,
//! docs/reference/vqbet.md §1.3).
//!
//! Layer `g` quantises the residual `r_g = z - sum_{h<g} q_h` to its nearest code (Euclidean), `q_g =
//! e_g[c_g]`; the quantised latent is `sum_g q_g`. Codebooks are buffers, not parameters: after every
//! phase-1 step each layer moves towards the mean of the residuals assigned to each code,
//!
//! `N_c <- d N_c + (1-d) n_c`, `m_c <- d m_c + (1-d) sum_{i in c} r_i`,
//! `e_c = m_c / ((N_c + eps) / (sum N + C eps) * sum N)` (Laplace smoothing),
//!
//! with decay `d = 0.8`, no dead-code replacement and no k-means init (codebooks start `U(-b, b)`,
//! `b = sqrt(6 / (C D))`, `m = e`, `N = 0`). Every EMA buffer is flushed to zero below
//! [`Float::TINY`]: unused codes decay geometrically and would otherwise fill the buffers with subnormal
//! floats, which made the PyTorch run of this recipe 15x slower (docs/reference/vqbet.md §5).

use crate::float::Float;
use crate::init::fill_uniform;
use crate::tensor::{Accum, ensure_len, matmul_nt};

/// Codebooks and EMA statistics of all residual layers.
#[derive(Clone, Debug, PartialEq)]
pub struct ResidualVq<T> {
    /// Residual layers `G`.
    pub layers: usize,
    /// Codes per layer `C`.
    pub codes: usize,
    /// Code width `D`.
    pub dim: usize,
    /// EMA decay.
    pub decay: f64,
    /// Laplace smoothing epsilon.
    pub eps: f64,
    /// Code vectors `[G, C, D]`.
    pub embed: Vec<T>,
    /// EMA cluster sizes `[G, C]`.
    pub cluster_size: Vec<T>,
    /// EMA sums of assigned residuals `[G, C, D]`.
    pub embed_avg: Vec<T>,
}

/// Assignment counts and residual sums of a batch, for [`ResidualVq::ema_update`].
#[derive(Clone, Debug, Default)]
pub struct EmaStats<T> {
    /// Rows assigned to each code `[G, C]`.
    pub counts: Vec<T>,
    /// Sum of the residuals assigned to each code `[G, C, D]`.
    pub sums: Vec<T>,
}

impl<T: Float> EmaStats<T> {
    /// Zeroed statistics for `rvq`.
    pub fn new(rvq: &ResidualVq<T>) -> Self {
        EmaStats {
            counts: vec![T::ZERO; rvq.layers * rvq.codes],
            sums: vec![T::ZERO; rvq.embed.len()],
        }
    }
    /// Resets to zero.
    pub fn clear(&mut self) {
        self.counts.fill(T::ZERO);
        self.sums.fill(T::ZERO);
    }
    /// Adds `o` (fixed order: callers add shards in index order).
    pub fn add(&mut self, o: &EmaStats<T>) {
        for (a, &b) in self.counts.iter_mut().zip(&o.counts) {
            *a += b;
        }
        for (a, &b) in self.sums.iter_mut().zip(&o.sums) {
            *a += b;
        }
    }
}

/// Scratch of [`ResidualVq::quantize`].
#[derive(Clone, Debug, Default)]
pub struct RvqScratch<T> {
    /// Residual inputs of every layer `[G, rows, D]`.
    pub resid: Vec<T>,
    dots: Vec<T>,
    norms: Vec<T>,
}

impl<T: Float> ResidualVq<T> {
    /// Zero codebooks.
    pub fn new(layers: usize, codes: usize, dim: usize, decay: f64, eps: f64) -> Self {
        ResidualVq {
            layers,
            codes,
            dim,
            decay,
            eps,
            embed: vec![T::ZERO; layers * codes * dim],
            cluster_size: vec![T::ZERO; layers * codes],
            embed_avg: vec![T::ZERO; layers * codes * dim],
        }
    }

    /// `kaiming_uniform_` codebooks, `embed_avg = embed`, zero cluster sizes.
    pub fn init<R: rand::Rng + ?Sized>(&mut self, rng: &mut R) {
        let bound = (6.0 / (self.codes * self.dim) as f64).sqrt();
        fill_uniform(&mut self.embed, bound, rng);
        self.embed_avg.copy_from_slice(&self.embed);
        self.cluster_size.fill(T::ZERO);
    }

    /// Code vector `e_g[c]`.
    pub fn code(&self, g: usize, c: usize) -> &[T] {
        let d = self.dim;
        &self.embed[(g * self.codes + c) * d..(g * self.codes + c + 1) * d]
    }

    /// `sum_g e_g[codes[g]]` into `out`.
    pub fn decode_codes(&self, codes: &[u16], out: &mut [T]) {
        out.fill(T::ZERO);
        for (g, &c) in codes.iter().enumerate() {
            for (o, &e) in out.iter_mut().zip(self.code(g, c as usize)) {
                *o += e;
            }
        }
    }

    /// Quantises `rows` latents `z [rows, D]`: nearest codes into `codes [rows, G]`, `sum_g q_g` into
    /// `qsum [rows, D]`, residual inputs of every layer into `scratch.resid`.
    pub fn quantize(
        &self,
        z: &[T],
        rows: usize,
        codes: &mut [u16],
        qsum: &mut [T],
        scratch: &mut RvqScratch<T>,
    ) {
        let (g_n, c_n, d) = (self.layers, self.codes, self.dim);
        ensure_len(&mut scratch.resid, g_n * rows * d);
        ensure_len(&mut scratch.dots, rows * c_n);
        ensure_len(&mut scratch.norms, c_n);
        let qsum = &mut qsum[..rows * d];
        qsum.fill(T::ZERO);
        scratch.resid[..rows * d].copy_from_slice(&z[..rows * d]);
        let two = T::from_f64(2.0);
        for g in 0..g_n {
            let book = &self.embed[g * c_n * d..(g + 1) * c_n * d];
            for c in 0..c_n {
                scratch.norms[c] = book[c * d..(c + 1) * d].iter().map(|&v| v * v).sum();
            }
            let (done, rest) = scratch.resid.split_at_mut((g + 1) * rows * d);
            let r = &done[g * rows * d..];
            matmul_nt(
                &mut scratch.dots[..rows * c_n],
                r,
                book,
                rows,
                d,
                c_n,
                Accum::Replace,
            );
            for i in 0..rows {
                // argmin ||r - e_c||^2 = argmin (||e_c||^2 - 2 r.e_c); ties go to the lowest index.
                let row = &scratch.dots[i * c_n..(i + 1) * c_n];
                let mut best = 0;
                let mut best_v = scratch.norms[0] - two * row[0];
                for c in 1..c_n {
                    let v = scratch.norms[c] - two * row[c];
                    if v < best_v {
                        best_v = v;
                        best = c;
                    }
                }
                codes[i * g_n + g] = best as u16;
                let e = &book[best * d..(best + 1) * d];
                let ri = &r[i * d..(i + 1) * d];
                for k in 0..d {
                    qsum[i * d + k] += e[k];
                }
                if g + 1 < g_n {
                    let next = &mut rest[i * d..(i + 1) * d];
                    for k in 0..d {
                        next[k] = ri[k] - e[k];
                    }
                }
            }
        }
    }

    /// Adds the assignments of `rows` quantised rows (codes and `scratch.resid` from [`quantize`](Self::quantize)).
    pub fn accumulate(&self, codes: &[u16], resid: &[T], rows: usize, stats: &mut EmaStats<T>) {
        let (g_n, c_n, d) = (self.layers, self.codes, self.dim);
        for g in 0..g_n {
            for i in 0..rows {
                let c = codes[i * g_n + g] as usize;
                stats.counts[g * c_n + c] += T::ONE;
                let s = &mut stats.sums[(g * c_n + c) * d..(g * c_n + c + 1) * d];
                for (a, &v) in s
                    .iter_mut()
                    .zip(&resid[(g * rows + i) * d..(g * rows + i + 1) * d])
                {
                    *a += v;
                }
            }
        }
    }

    /// One EMA step with the statistics of a whole batch.
    pub fn ema_update(&mut self, stats: &EmaStats<T>) {
        let (g_n, c_n, d) = (self.layers, self.codes, self.dim);
        let decay = T::from_f64(self.decay);
        let keep = T::ONE - decay;
        let eps = T::from_f64(self.eps);
        for v in self.cluster_size.iter_mut().zip(&stats.counts) {
            *v.0 = (*v.0 * decay + *v.1 * keep).flush_tiny();
        }
        for v in self.embed_avg.iter_mut().zip(&stats.sums) {
            *v.0 = (*v.0 * decay + *v.1 * keep).flush_tiny();
        }
        for g in 0..g_n {
            let cs = &self.cluster_size[g * c_n..(g + 1) * c_n];
            let n: T = cs.iter().copied().sum();
            if n <= T::ZERO {
                continue;
            }
            let denom = n + T::from_usize(c_n) * eps;
            for c in 0..c_n {
                let smoothed = (cs[c] + eps) / denom * n;
                let inv = T::ONE / smoothed;
                let base = (g * c_n + c) * d;
                for k in 0..d {
                    self.embed[base + k] = (self.embed_avg[base + k] * inv).flush_tiny();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Purpose, stream};

    #[test]
    fn quantize_picks_nearest_codes_residually() {
        let mut vq = ResidualVq::<f64>::new(2, 3, 2, 0.8, 1e-5);
        // Layer 0 codes: (0,0), (10,0), (0,10); layer 1 codes: (0,0), (1,0), (0,-1).
        vq.embed = vec![
            0.0, 0.0, 10.0, 0.0, 0.0, 10.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0,
        ];
        let z = [9.0, 0.2, 0.3, 8.8];
        let mut codes = [0u16; 4];
        let mut qsum = [0.0; 4];
        let mut s = RvqScratch::default();
        vq.quantize(&z, 2, &mut codes, &mut qsum, &mut s);
        // Row 0: (9, .2) -> (10, 0), residual (-1, .2) -> (0, 0) (squared distances 1.04 < 2.44 < 4.04).
        // Row 1: (.3, 8.8) -> (0, 10), residual (.3, -1.2) -> (0, -1) (0.13 < 1.53 < 1.93).
        assert_eq!(codes, [1, 0, 2, 2]);
        assert_eq!(qsum, [10.0, 0.0, 0.0, 9.0]);
        // Residual inputs of layer 1 = z - q_0.
        for (got, want) in s.resid[4..8].iter().zip([-1.0, 0.2, 0.3, 8.8 - 10.0]) {
            assert_eq!(*got, want);
        }
    }

    #[test]
    fn ema_moves_codes_to_cluster_means_and_flushes_dead_codes() {
        let mut rng = stream(0, Purpose::Init, 0, 0);
        let mut vq = ResidualVq::<f32>::new(1, 2, 1, 0.8, 1e-5);
        vq.init(&mut rng);
        vq.embed = vec![0.0, 100.0];
        vq.embed_avg = vq.embed.clone();
        let mut stats = EmaStats::new(&vq);
        // Every step: 4 rows at value 3.0 assigned to code 0; code 1 unused.
        for _ in 0..2000 {
            stats.clear();
            stats.counts[0] = 4.0;
            stats.sums[0] = 12.0;
            vq.ema_update(&stats);
        }
        assert!((vq.embed[0] - 3.0).abs() < 1e-3, "{}", vq.embed[0]);
        // The unused code decays to exactly zero, never through subnormals.
        assert_eq!(vq.embed_avg[1], 0.0);
        assert_eq!(vq.cluster_size[1], 0.0);
        for v in vq.embed.iter().chain(&vq.embed_avg).chain(&vq.cluster_size) {
            assert!(*v == 0.0 || v.abs() >= f32::MIN_POSITIVE);
        }
    }
}
