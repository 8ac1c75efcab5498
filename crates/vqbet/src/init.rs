//! Weight initialisers matching the reference implementation (docs/reference/vqbet.md §1.3–1.5).
//!
//! * GPT (nanoGPT): `N(0, 0.02)` for linear and embedding weights, zero biases, LayerNorm `(1, 0)`,
//!   residual projections `N(0, 0.02 / sqrt(2 n_layer))`.
//! * Heads: PyTorch's default `Linear` init, `U(-1/sqrt(in), 1/sqrt(in))` for weights and biases.
//! * VQ-VAE encoder/decoder: orthogonal weights, zero biases.
//! * Codebooks: `kaiming_uniform_` on `(1, codes, dim)`, i.e. `U(-b, b)` with `b = sqrt(6 / (codes dim))`.

use crate::float::Float;
use crate::rng::normal;
use rand::RngExt;

/// Fills `x` with `N(0, std^2)`.
pub fn fill_normal<T: Float, R: rand::Rng + ?Sized>(x: &mut [T], std: f64, rng: &mut R) {
    for v in x {
        *v = T::from_f64(std * normal(rng));
    }
}

/// Fills `x` with `U(-bound, bound)`.
pub fn fill_uniform<T: Float, R: rand::Rng + ?Sized>(x: &mut [T], bound: f64, rng: &mut R) {
    for v in x {
        *v = T::from_f64(bound * (2.0 * rng.random::<f64>() - 1.0));
    }
}

/// Fills an internal `[din, dout]` weight with an orthogonal matrix (PyTorch `orthogonal_` semantics on
/// the `[dout, din]` tensor: orthonormal rows if `dout <= din`, orthonormal columns otherwise).
pub fn fill_orthogonal<T: Float, R: rand::Rng + ?Sized>(
    w: &mut [T],
    din: usize,
    dout: usize,
    rng: &mut R,
) {
    assert_eq!(w.len(), din * dout);
    // Tall Gaussian matrix [big x small], columns orthonormalised by modified Gram-Schmidt (twice, for
    // stability). MGS yields a positive diagonal of R, which is the sign convention of `orthogonal_`.
    let (big, small) = (din.max(dout), din.min(dout));
    let mut q = vec![0.0f64; big * small]; // row-major [big x small]
    for v in &mut q {
        *v = normal(rng);
    }
    for _pass in 0..2 {
        for j in 0..small {
            for p in 0..j {
                let dot: f64 = (0..big).map(|i| q[i * small + j] * q[i * small + p]).sum();
                for i in 0..big {
                    q[i * small + j] -= dot * q[i * small + p];
                }
            }
            let norm = (0..big)
                .map(|i| q[i * small + j].powi(2))
                .sum::<f64>()
                .sqrt();
            for i in 0..big {
                q[i * small + j] /= norm;
            }
        }
    }
    // Torch tensor W_t[dout x din]: if dout >= din it is q ([dout x din]), else q^T.
    // Internal storage is W_t^T = [din x dout].
    for i in 0..din {
        for o in 0..dout {
            let wt = if dout >= din {
                q[o * small + i]
            } else {
                q[i * small + o]
            };
            w[i * dout + o] = T::from_f64(wt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Purpose, stream};

    #[test]
    fn orthogonal_has_orthonormal_rows_or_columns() {
        let mut rng = stream(3, Purpose::Init, 0, 0);
        for &(din, dout) in &[(10usize, 4usize), (4, 10), (6, 6)] {
            let mut w = vec![0.0f64; din * dout];
            fill_orthogonal(&mut w, din, dout, &mut rng);
            // Gram matrix over the smaller dimension must be identity.
            let small = din.min(dout);
            for a in 0..small {
                for b in 0..small {
                    let dot: f64 = if dout <= din {
                        (0..din).map(|i| w[i * dout + a] * w[i * dout + b]).sum()
                    } else {
                        (0..dout).map(|o| w[a * dout + o] * w[b * dout + o]).sum()
                    };
                    let want = if a == b { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-12, "{din}x{dout} ({a},{b}) = {dot}");
                }
            }
        }
    }
}
