//! The scalar type of the model: `f32` for training and inference, `f64` for gradient checks.
//!
//! Every layer is generic over [`Float`], so the finite-difference checks in `tests/gradients.rs`
//! exercise exactly the code that trains the policy, only in double precision. The trait adds the few
//! elementary functions the layers need on top of faer's `RealField` (which brings `+ - * /` and the
//! matmul kernels). `f32` uses vectorisable approximations of `exp`/`tanh` (the GELU and softmax are
//! evaluated millions of times per training step); `f64` uses the exact `std` functions so the gradient
//! checks compare analytic and numerical derivatives of the same smooth function.

use faer::traits::RealField;
use std::fmt::{Debug, Display};

/// Scalar type of the model (`f32` or `f64`).
pub trait Float:
    RealField
    + Copy
    + Send
    + Sync
    + Default
    + Debug
    + Display
    + 'static
    + std::iter::Sum
    + std::ops::Neg<Output = Self>
{
    /// Zero.
    const ZERO: Self;
    /// One.
    const ONE: Self;
    /// Magnitude below which EMA and optimiser buffers are flushed to zero (see [`flush_tiny`](Float::flush_tiny)).
    const TINY: Self;
    /// Converts from `f64` (rounding).
    fn from_f64(x: f64) -> Self;
    /// Converts to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Converts from `f32` (exact).
    fn from_f32(x: f32) -> Self;
    /// Converts to `f32` (rounding).
    fn to_f32(self) -> f32;
    /// `e^x` (vectorisable approximation for `f32`, relative error below 2e-7).
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Hyperbolic tangent (approximation for `f32`, absolute error below 3e-7).
    fn tanh(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `x^n` for a real exponent.
    fn powf(self, n: Self) -> Self;
    /// Larger of two values.
    fn max(self, other: Self) -> Self;
    /// Smaller of two values.
    fn min(self, other: Self) -> Self;
    /// `true` if neither infinite nor NaN.
    fn is_finite(self) -> bool;
    /// Returns 0 if `|self| < TINY`, else `self`.
    ///
    /// Values that decay geometrically (EMA cluster sizes of unused codes with decay 0.8, Adam moments of
    /// parameters whose gradient is exactly zero) reach subnormal floats after a few hundred steps, and
    /// arithmetic on subnormals is 10-100x slower on x86 (a PyTorch run of this recipe became 15x slower).
    /// Flushing them to zero changes nothing measurable: `TINY` is 1e-30 for `f32` (normal floats reach
    /// 1.2e-38) and the buffers hold values of order 1e-3..1e3.
    #[inline(always)]
    fn flush_tiny(self) -> Self {
        if self.abs() < Self::TINY {
            Self::ZERO
        } else {
            self
        }
    }
    /// `x` as `Self`.
    #[inline(always)]
    fn from_usize(x: usize) -> Self {
        Self::from_f64(x as f64)
    }
}

impl Float for f32 {
    const ZERO: f32 = 0.0;
    const ONE: f32 = 1.0;
    const TINY: f32 = 1e-30;
    #[inline(always)]
    fn from_f64(x: f64) -> f32 {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn from_f32(x: f32) -> f32 {
        x
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline(always)]
    fn exp(self) -> f32 {
        exp_f32(self)
    }
    #[inline(always)]
    fn ln(self) -> f32 {
        f32::ln(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f32 {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn tanh(self) -> f32 {
        tanh_f32(self)
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn powf(self, n: f32) -> f32 {
        f32::powf(self, n)
    }
    #[inline(always)]
    fn max(self, other: f32) -> f32 {
        if self > other { self } else { other }
    }
    #[inline(always)]
    fn min(self, other: f32) -> f32 {
        if self < other { self } else { other }
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

impl Float for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    const TINY: f64 = 1e-280;
    #[inline(always)]
    fn from_f64(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn from_f32(x: f32) -> f64 {
        x as f64
    }
    #[inline(always)]
    fn to_f32(self) -> f32 {
        self as f32
    }
    #[inline(always)]
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    #[inline(always)]
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn powf(self, n: f64) -> f64 {
        f64::powf(self, n)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        if self > other { self } else { other }
    }
    #[inline(always)]
    fn min(self, other: f64) -> f64 {
        if self < other { self } else { other }
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

/// `e^x` for `f32` without a libm call, so loops over it vectorise on baseline x86-64 (SSE2).
///
/// Range reduction `x = n ln2 + r`, `|r| <= ln2/2`, then a degree-7 Taylor polynomial for `e^r`
/// (truncation error 5e-9) and `2^n` assembled from the exponent bits. Inputs are clamped to
/// `[-87, 88]`, so the result stays a normal float (no subnormals, no overflow to infinity).
#[inline(always)]
pub fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // 1.5 * 2^23: adding and subtracting rounds to the nearest integer without `round()` (a libm call on SSE2).
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // `t = 1.5 * 2^23 + n` holds `n` in its low mantissa bits: integer arithmetic on the bit pattern
    // builds the exponent of `2^n` (a float-to-int cast would be a scalar, saturating conversion).
    let bits = t.to_bits().wrapping_sub(0x4B40_0000).wrapping_add(127) << 23;
    p * f32::from_bits(bits)
}

/// `tanh(x)` for `f32` as `1 - 2 / (e^{2x} + 1)` with [`exp_f32`]; absolute error below 3e-7.
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    1.0 - 2.0 / (exp_f32(2.0 * x) + 1.0)
}

/// Converts a slice between float types.
pub fn convert_slice<A: Float, B: Float>(src: &[A]) -> Vec<B> {
    src.iter().map(|&x| B::from_f64(x.to_f64())).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std_to_float_precision() {
        let mut worst = 0.0f64;
        let mut x = -80.0f32;
        while x < 80.0 {
            let rel = ((exp_f32(x) as f64) - (x as f64).exp()).abs() / (x as f64).exp();
            worst = worst.max(rel);
            x += 0.0137;
        }
        assert!(worst < 2e-7, "worst relative error {worst}");
    }

    #[test]
    fn fast_tanh_matches_std() {
        let mut worst = 0.0f64;
        let mut x = -12.0f32;
        while x < 12.0 {
            worst = worst.max(((tanh_f32(x) as f64) - (x as f64).tanh()).abs());
            x += 0.001;
        }
        assert!(worst < 3e-7, "worst absolute error {worst}");
        assert_eq!(tanh_f32(100.0), 1.0);
        assert_eq!(tanh_f32(-100.0), -1.0);
    }

    #[test]
    fn flush_tiny_zeroes_only_tiny_values() {
        assert_eq!(1e-31f32.flush_tiny(), 0.0);
        assert_eq!((-1e-35f32).flush_tiny(), 0.0);
        assert_eq!(1e-20f32.flush_tiny(), 1e-20);
        assert_eq!(
            f32::from_bits(1).flush_tiny(),
            0.0,
            "subnormals are flushed"
        );
    }
}
