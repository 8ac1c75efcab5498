//! The normalisation layers of the network, as torch defines them (eps = 1e-5 everywhere):
//! `BatchNorm2d` in eval mode (folded into the convolution before it), `GroupNorm` (the backbone's
//! BatchNorm replacement when `use_group_norm` is set: `C / 16` groups) and `LayerNorm` (the GPT).
//!
//! Statistics are accumulated in `f64` in a fixed order, so the results depend on nothing but the
//! inputs.
//!
//! ```
//! use lerobot_vqbet::norm::layer_norm;
//! let mut y = vec![0.0; 4];
//! layer_norm(&[1.0, 3.0, 1.0, 3.0], &[1.0, 1.0], &[0.0, 0.0], 2, &mut y);
//! assert!((y[0] + 1.0).abs() < 1e-4 && (y[1] - 1.0).abs() < 1e-4);
//! ```

/// torch's default epsilon of `BatchNorm2d`, `GroupNorm` and `LayerNorm`.
pub const EPS: f64 = 1e-5;

/// Folds an eval-mode `BatchNorm2d` into the convolution before it: returns the scaled torch-layout
/// weight (`[cout x ...]`) and the bias `beta - mean * gamma / sqrt(var + eps)`.
pub fn fold_batch_norm(
    conv_w: &[f32],
    cout: usize,
    gamma: &[f32],
    beta: &[f32],
    mean: &[f32],
    var: &[f32],
) -> (Vec<f32>, Vec<f32>) {
    let per = conv_w.len() / cout;
    let mut w = conv_w.to_vec();
    let mut b = vec![0.0; cout];
    for o in 0..cout {
        let scale = gamma[o] as f64 / (var[o] as f64 + EPS).sqrt();
        for v in &mut w[o * per..(o + 1) * per] {
            *v = (*v as f64 * scale) as f32;
        }
        b[o] = (beta[o] as f64 - mean[o] as f64 * scale) as f32;
    }
    (w, b)
}

/// `GroupNorm(groups, c)` in place on one `pixels x c` channels-last map.
pub fn group_norm(
    x: &mut [f32],
    pixels: usize,
    c: usize,
    groups: usize,
    gamma: &[f32],
    beta: &[f32],
) {
    assert_eq!(x.len(), pixels * c, "group_norm: shape");
    let per = c / groups;
    let n = (pixels * per) as f64;
    for g in 0..groups {
        let (c0, c1) = (g * per, (g + 1) * per);
        let mut sum = 0.0f64;
        for p in 0..pixels {
            sum += x[p * c + c0..p * c + c1]
                .iter()
                .map(|&v| v as f64)
                .sum::<f64>();
        }
        let mean = sum / n;
        let mut sq = 0.0f64;
        for p in 0..pixels {
            sq += x[p * c + c0..p * c + c1]
                .iter()
                .map(|&v| (v as f64 - mean) * (v as f64 - mean))
                .sum::<f64>();
        }
        let inv = 1.0 / (sq / n + EPS).sqrt();
        for p in 0..pixels {
            for ch in c0..c1 {
                let v = &mut x[p * c + ch];
                *v = ((*v as f64 - mean) * inv * gamma[ch] as f64 + beta[ch] as f64) as f32;
            }
        }
    }
}

/// `LayerNorm(dim)` of every row of `x` (`rows x dim`) into `y`.
pub fn layer_norm(x: &[f32], gamma: &[f32], beta: &[f32], dim: usize, y: &mut [f32]) {
    assert_eq!(x.len(), y.len(), "layer_norm: shape");
    for (xr, yr) in x.chunks_exact(dim).zip(y.chunks_exact_mut(dim)) {
        let mean = xr.iter().map(|&v| v as f64).sum::<f64>() / dim as f64;
        let var = xr
            .iter()
            .map(|&v| (v as f64 - mean) * (v as f64 - mean))
            .sum::<f64>()
            / dim as f64;
        let inv = 1.0 / (var + EPS).sqrt();
        for j in 0..dim {
            yr[j] = ((xr[j] as f64 - mean) * inv * gamma[j] as f64 + beta[j] as f64) as f32;
        }
    }
}
