//! Inverted dropout: at training time each element is zeroed with probability `p` and the survivors are
//! scaled by `1 / (1 - p)`; the mask is kept for backward. With `p = 0` (both presets, as the official
//! training loop, which leaves the model in `eval()` mode, docs/reference/vqbet.md §1.6) callers skip
//! it entirely.

use crate::float::Float;
use rand::RngExt;

/// Fills `mask` with `0` (probability `p`) or `1 / (1 - p)`.
pub fn draw_mask<T: Float, R: rand::Rng + ?Sized>(mask: &mut [T], p: f64, rng: &mut R) {
    let keep = T::from_f64(1.0 / (1.0 - p));
    for m in mask {
        *m = if rng.random::<f64>() < p {
            T::ZERO
        } else {
            keep
        };
    }
}

/// Draws a mask and applies it: `x <- x * mask`.
pub fn dropout_forward<T: Float, R: rand::Rng + ?Sized>(
    x: &mut [T],
    mask: &mut [T],
    p: f64,
    rng: &mut R,
) {
    draw_mask(mask, p, rng);
    apply_mask(x, mask);
}

/// `x <- x * mask` (forward with a given mask, and backward: `dy <- dy * mask`).
pub fn apply_mask<T: Float>(x: &mut [T], mask: &[T]) {
    for (d, &m) in x.iter_mut().zip(mask) {
        *d *= m;
    }
}
