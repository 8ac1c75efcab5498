//! GELU, tanh approximation (nanoGPT's `new_gelu`, used by the official VQ-BeT GPT,
//! docs/reference/vqbet.md §1.4):
//! `y = 0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3)))`.
//!
//! Backward recomputes `tanh` from the saved input instead of storing it:
//! `dy/dx = 0.5 (1 + t) + 0.5 x (1 - t^2) sqrt(2/pi) (1 + 3 * 0.044715 x^2)`.

use crate::float::Float;

const C: f64 = 0.797_884_560_802_865_4; // sqrt(2 / pi)
const A: f64 = 0.044_715;

/// `y = gelu(x)`.
#[inline(always)] // so that inference can compile it inside a SIMD-dispatched function
pub fn gelu_forward<T: Float>(x: &[T], y: &mut [T]) {
    let (c, a, half) = (T::from_f64(C), T::from_f64(A), T::from_f64(0.5));
    for (o, &v) in y.iter_mut().zip(x) {
        let t = (c * (v + a * v * v * v)).tanh();
        *o = half * v * (T::ONE + t);
    }
}

/// `d <- d * gelu'(x)` (in place: `d` holds `dy` on entry and `dx` on exit).
pub fn gelu_backward<T: Float>(x: &[T], d: &mut [T]) {
    let (c, a, half, a3) = (
        T::from_f64(C),
        T::from_f64(A),
        T::from_f64(0.5),
        T::from_f64(3.0 * A),
    );
    for (o, &v) in d.iter_mut().zip(x) {
        let t = (c * (v + a * v * v * v)).tanh();
        let grad = half * (T::ONE + t) + half * v * (T::ONE - t * t) * c * (T::ONE + a3 * v * v);
        *o *= grad;
    }
}
