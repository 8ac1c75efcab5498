//! Residual VQ-VAE over action chunks (phase 1 of VQ-BeT, docs/reference/vqbet.md §1.3).
//!
//! `x = chunk / act_scale` (flattened `chunk_len x 2`), `z = enc(x)`, `(c, q) = RVQ(z)`,
//! `x' = dec(sum_g q_g)`. Loss: `w_r mean|x' - x| + w_c sum_g mean (r_g - q_g)^2`, where `r_g` is the
//! residual entering layer `g` (the commitment loss of each layer, `mse(r_g, q_g.detach())`).
//!
//! Gradients follow lucidrains' straight-through estimator: each layer outputs `r_g + sg(q_g - r_g)` and
//! `r_{g+1} = r_g - sg(q_g)`, so `d(sum_g q_g)/dz = G I` (every layer passes the gradient to `z`), and
//! `dz = G dL/d(sum q) + sum_g 2 w_c (r_g - q_g) / (N D)`. [`Phase1Anchor`] evaluates the surrogate
//! function whose exact gradient that is, for finite-difference checks.

use crate::config::ValidConfig;
use crate::float::Float;
use crate::init::fill_orthogonal;
use crate::layers::{Mlp, MlpCache};
use crate::params::ParamLayout;
use crate::rvq::{EmaStats, ResidualVq, RvqScratch};
use crate::tensor::{Accum, ensure_len};

/// Encoder/decoder architecture of the VQ-VAE.
#[derive(Clone, Debug, PartialEq)]
pub struct VqVaeArch {
    /// Tensors of encoder and decoder (`vqvae.encoder.*`, `vqvae.decoder.*`).
    pub layout: ParamLayout,
    /// `chunk_dim -> hidden... -> D`.
    pub encoder: Mlp,
    /// `D -> hidden... -> chunk_dim`.
    pub decoder: Mlp,
    /// Latent width `D`.
    pub latent_dim: usize,
    /// Flattened chunk width.
    pub chunk_dim: usize,
    /// Action scale (actions are divided by it before encoding).
    pub act_scale: f64,
}

impl VqVaeArch {
    /// The architecture for `cfg`.
    pub fn new(cfg: &ValidConfig) -> Self {
        let v = &cfg.vqvae;
        let mut layout = ParamLayout::new();
        let cd = cfg.chunk_dim();
        let encoder = Mlp::new(
            &mut layout,
            "vqvae.encoder",
            cd,
            &v.encoder_hidden,
            v.latent_dim,
        );
        let decoder = Mlp::new(
            &mut layout,
            "vqvae.decoder",
            v.latent_dim,
            &v.decoder_hidden,
            cd,
        );
        VqVaeArch {
            layout,
            encoder,
            decoder,
            latent_dim: v.latent_dim,
            chunk_dim: cd,
            act_scale: cfg.data.act_scale,
        }
    }
}

/// A VQ-VAE: architecture, encoder/decoder parameters, codebooks.
#[derive(Clone, Debug, PartialEq)]
pub struct VqVae<T> {
    /// Architecture.
    pub arch: VqVaeArch,
    /// Encoder and decoder parameters (flat, per `arch.layout`).
    pub params: Vec<T>,
    /// Codebooks and EMA statistics.
    pub rvq: ResidualVq<T>,
}

/// Fixed codes and latents at which [`VqVae::loss_grad`] evaluates the straight-through surrogate
/// `dec(sum_g q_g + G (z - z0))` instead of re-quantising (finite-difference checks only).
#[derive(Clone, Debug)]
pub struct Phase1Anchor<T> {
    /// Codes `[rows, G]`.
    pub codes: Vec<u16>,
    /// Encoder output at the anchor `[rows, D]`.
    pub z0: Vec<T>,
}

/// Scratch of phase-1 forward/backward for up to `rows` chunks.
#[derive(Clone, Debug, Default)]
pub struct Phase1Cache<T> {
    x: Vec<T>,
    enc: MlpCache<T>,
    dec: MlpCache<T>,
    /// Codes of the last forward `[rows, G]`.
    pub codes: Vec<u16>,
    qsum: Vec<T>,
    rvq: RvqScratch<T>,
    dy: Vec<T>,
    dq: Vec<T>,
    dz: Vec<T>,
}

/// Loss sums of one shard.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Phase1Sums {
    /// Sum of `|x' - x|` over rows and chunk elements (scaled units).
    pub recon_abs: f64,
    /// Sum over layers, rows and latent elements of `(r_g - q_g)^2`.
    pub commit_sq: f64,
    /// Rows.
    pub rows: usize,
}

impl Phase1Sums {
    /// Adds another shard's sums.
    pub fn add(&mut self, o: &Phase1Sums) {
        self.recon_abs += o.recon_abs;
        self.commit_sq += o.commit_sq;
        self.rows += o.rows;
    }
    /// Mean reconstruction error in pixels.
    pub fn recon_px(&self, arch: &VqVaeArch) -> f64 {
        self.recon_abs / (self.rows.max(1) * arch.chunk_dim) as f64 * arch.act_scale
    }
    /// Mean commitment loss summed over layers.
    pub fn commitment(&self, arch: &VqVaeArch) -> f64 {
        self.commit_sq / (self.rows.max(1) * arch.latent_dim) as f64
    }
    /// The weighted loss.
    pub fn total(&self, cfg: &ValidConfig, arch: &VqVaeArch) -> f64 {
        let n = self.rows.max(1) as f64;
        cfg.vqvae.recon_weight * self.recon_abs / (n * arch.chunk_dim as f64)
            + cfg.vqvae.commitment_weight * self.commitment(arch)
    }
}

impl<T: Float> VqVae<T> {
    /// Zero parameters and codebooks for `cfg`.
    pub fn new(cfg: &ValidConfig) -> Self {
        let arch = VqVaeArch::new(cfg);
        let v = &cfg.vqvae;
        VqVae {
            params: vec![T::ZERO; arch.layout.len()],
            rvq: ResidualVq::new(v.layers, v.codes, v.latent_dim, v.ema_decay, v.ema_eps),
            arch,
        }
    }

    /// Orthogonal weights and zero biases (`weights_init_encoder`), `kaiming_uniform_` codebooks.
    pub fn init<R: rand::Rng + ?Sized>(&mut self, rng: &mut R) {
        for l in self
            .arch
            .encoder
            .layers
            .iter()
            .chain(&self.arch.decoder.layers)
        {
            fill_orthogonal(
                &mut self.params[l.w..l.w + l.din * l.dout],
                l.din,
                l.dout,
                rng,
            );
            if let Some(b) = l.b {
                self.params[b..b + l.dout].fill(T::ZERO);
            }
        }
        self.rvq.init(rng);
    }

    /// A cache for up to `rows` chunks.
    pub fn cache(&self, rows: usize) -> Phase1Cache<T> {
        let mut c = Phase1Cache::default();
        self.resize_cache(&mut c, rows);
        c
    }

    /// Resizes `c` for exactly `rows` chunks.
    pub fn resize_cache(&self, c: &mut Phase1Cache<T>, rows: usize) {
        let (cd, d) = (self.arch.chunk_dim, self.arch.latent_dim);
        ensure_len(&mut c.x, rows * cd);
        self.arch.encoder.resize_cache(&mut c.enc, rows);
        self.arch.decoder.resize_cache(&mut c.dec, rows);
        c.codes.resize(rows * self.rvq.layers, 0);
        ensure_len(&mut c.qsum, rows * d);
        ensure_len(&mut c.dy, rows * cd);
        ensure_len(&mut c.dq, rows * d);
        ensure_len(&mut c.dz, rows * d);
    }

    fn load_x(&self, chunks_px: &[T], rows: usize, c: &mut Phase1Cache<T>) {
        let inv = T::from_f64(1.0 / self.arch.act_scale);
        for (o, &v) in c.x[..rows * self.arch.chunk_dim].iter_mut().zip(chunks_px) {
            *o = v * inv;
        }
    }

    /// Codes of `rows` chunks (pixels, `[rows, chunk_dim]`) into `c.codes`; `c` must be sized for `rows`.
    pub fn encode_codes(&self, chunks_px: &[T], rows: usize, c: &mut Phase1Cache<T>) {
        self.load_x(chunks_px, rows, c);
        self.arch
            .encoder
            .forward(&self.params, &c.x, &mut c.enc, rows);
        self.rvq
            .quantize(&c.enc.out, rows, &mut c.codes, &mut c.qsum, &mut c.rvq);
    }

    /// Decodes `rows` latents `[rows, D]` to chunks in pixels (`out [rows, chunk_dim]`).
    pub fn decode_latents(
        &self,
        latents: &[T],
        rows: usize,
        c: &mut Phase1Cache<T>,
        out: &mut [T],
    ) {
        self.arch
            .decoder
            .forward(&self.params, latents, &mut c.dec, rows);
        let s = T::from_f64(self.arch.act_scale);
        for (o, &v) in out[..rows * self.arch.chunk_dim].iter_mut().zip(&c.dec.out) {
            *o = v * s;
        }
    }

    /// Decoded chunk (pixels) of every code tuple, `[C^G, chunk_dim]`, rows in [`tuple_index`](crate::loss::tuple_index) order.
    pub fn decode_table(&self) -> Vec<T> {
        let (g_n, c_n, d) = (self.rvq.layers, self.rvq.codes, self.arch.latent_dim);
        let n = c_n.pow(g_n as u32);
        let mut lat = vec![T::ZERO; n * d];
        let mut codes = vec![0u16; g_n];
        for t in 0..n {
            let mut rem = t;
            for g in (0..g_n).rev() {
                codes[g] = (rem % c_n) as u16;
                rem /= c_n;
            }
            self.rvq.decode_codes(&codes, &mut lat[t * d..(t + 1) * d]);
        }
        let mut c = self.cache(n);
        let mut out = vec![T::ZERO; n * self.arch.chunk_dim];
        self.decode_latents(&lat, n, &mut c, &mut out);
        out
    }

    /// Phase-1 loss and gradient on one shard of `rows` chunks (pixels) out of `total_rows` in the
    /// batch: accumulates parameter gradients into `grads` and EMA statistics into `stats`.
    pub fn loss_grad(
        &self,
        cfg: &ValidConfig,
        chunks_px: &[T],
        rows: usize,
        total_rows: usize,
        grads: &mut [T],
        c: &mut Phase1Cache<T>,
        stats: &mut EmaStats<T>,
        anchor: Option<&Phase1Anchor<T>>,
    ) -> Phase1Sums {
        let (cd, d, g_n) = (self.arch.chunk_dim, self.arch.latent_dim, self.rvq.layers);
        self.resize_cache(c, rows);
        self.load_x(chunks_px, rows, c);
        self.arch
            .encoder
            .forward(&self.params, &c.x, &mut c.enc, rows);
        match anchor {
            None => self
                .rvq
                .quantize(&c.enc.out, rows, &mut c.codes, &mut c.qsum, &mut c.rvq),
            Some(a) => self.anchored_quantize(a, rows, c),
        }
        self.rvq.accumulate(&c.codes, &c.rvq.resid, rows, stats);
        self.arch
            .decoder
            .forward(&self.params, &c.qsum, &mut c.dec, rows);

        let n = T::from_usize(total_rows);
        let mut sums = Phase1Sums {
            rows,
            ..Default::default()
        };
        let rscale = T::from_f64(cfg.vqvae.recon_weight) / (n * T::from_usize(cd));
        for ((dy, &y), &x) in c.dy.iter_mut().zip(&c.dec.out).zip(&c.x) {
            let diff = y - x;
            sums.recon_abs += diff.abs().to_f64();
            *dy = if diff > T::ZERO {
                rscale
            } else if diff < T::ZERO {
                -rscale
            } else {
                T::ZERO
            };
        }
        self.arch.decoder.backward(
            &self.params,
            grads,
            &c.qsum,
            &c.dy,
            &mut c.dec,
            Some((&mut c.dq[..], Accum::Replace)),
            rows,
        );
        let gs = T::from_usize(g_n);
        for (dz, &dq) in c.dz.iter_mut().zip(&c.dq) {
            *dz = gs * dq;
        }
        let cscale = T::from_f64(2.0 * cfg.vqvae.commitment_weight) / (n * T::from_usize(d));
        for g in 0..g_n {
            for i in 0..rows {
                let e = self.rvq.code(g, c.codes[i * g_n + g] as usize);
                let r = &c.rvq.resid[(g * rows + i) * d..(g * rows + i + 1) * d];
                let dz = &mut c.dz[i * d..(i + 1) * d];
                for k in 0..d {
                    let diff = r[k] - e[k];
                    sums.commit_sq += (diff * diff).to_f64();
                    dz[k] += cscale * diff;
                }
            }
        }
        self.arch
            .encoder
            .backward(&self.params, grads, &c.x, &c.dz, &mut c.enc, None, rows);
        sums
    }

    /// Phase-1 loss sums of `rows` chunks without gradients or EMA statistics (validation).
    pub fn eval_loss(&self, chunks_px: &[T], rows: usize, c: &mut Phase1Cache<T>) -> Phase1Sums {
        let (d, g_n) = (self.arch.latent_dim, self.rvq.layers);
        self.resize_cache(c, rows);
        self.encode_codes(chunks_px, rows, c);
        self.arch
            .decoder
            .forward(&self.params, &c.qsum, &mut c.dec, rows);
        let mut sums = Phase1Sums {
            rows,
            ..Default::default()
        };
        sums.recon_abs = c
            .dec
            .out
            .iter()
            .zip(&c.x)
            .map(|(&y, &x)| (y - x).abs().to_f64())
            .sum();
        for g in 0..g_n {
            for i in 0..rows {
                let e = self.rvq.code(g, c.codes[i * g_n + g] as usize);
                let r = &c.rvq.resid[(g * rows + i) * d..(g * rows + i + 1) * d];
                sums.commit_sq += r
                    .iter()
                    .zip(e)
                    .map(|(&a, &b)| ((a - b) * (a - b)).to_f64())
                    .sum::<f64>();
            }
        }
        sums
    }

    fn anchored_quantize(&self, a: &Phase1Anchor<T>, rows: usize, c: &mut Phase1Cache<T>) {
        let (d, g_n) = (self.arch.latent_dim, self.rvq.layers);
        ensure_len(&mut c.rvq.resid, g_n * rows * d);
        c.codes[..rows * g_n].copy_from_slice(&a.codes[..rows * g_n]);
        let gs = T::from_usize(g_n);
        for i in 0..rows {
            let z = &c.enc.out[i * d..(i + 1) * d];
            let q = &mut c.qsum[i * d..(i + 1) * d];
            for k in 0..d {
                q[k] = gs * (z[k] - a.z0[i * d + k]);
            }
            for g in 0..g_n {
                let e = self.rvq.code(g, a.codes[i * g_n + g] as usize);
                for k in 0..d {
                    // r_g = z - sum_{h<g} q_h
                    let prev = if g == 0 {
                        z[k]
                    } else {
                        c.rvq.resid[((g - 1) * rows + i) * d + k]
                            - self.rvq.code(g - 1, a.codes[i * g_n + g - 1] as usize)[k]
                    };
                    c.rvq.resid[(g * rows + i) * d + k] = prev;
                    q[k] += e[k];
                }
            }
        }
    }
}
