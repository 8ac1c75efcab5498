//! numpy inputs: any array-like of numbers becomes a `f32`/`f64` array (converted only when its dtype
//! differs, read in place when C-contiguous), with its shape checked and named in the error.

use numpy::{AllowTypeChange, Element, PyArrayLikeDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::borrow::Cow;

/// Most elements an input array may have (16 Mi of them: far above any real chunk set or batch of
/// actions); a larger one, such as a broadcast view that claims more than it holds, is refused before
/// anything is copied.
pub const MAX_ELEMENTS: usize = 1 << 24;

/// An input array of `T` and its shape.
pub struct Input<'py, T: Element> {
    arr: PyArrayLikeDyn<'py, T, AllowTypeChange>,
    /// The shape.
    pub shape: Vec<usize>,
}

impl<'py, T: Element + Copy + for<'a> FromPyObject<'a, 'py> + 'py> Input<'py, T> {
    /// Converts `obj` (numpy array, list, torch CPU tensor, ...) named `name` in errors.
    pub fn new(name: &str, obj: &Bound<'py, PyAny>) -> PyResult<Self> {
        let arr: PyArrayLikeDyn<'py, T, AllowTypeChange> = obj
            .extract()
            .map_err(|e| PyValueError::new_err(format!("{name}: not an array of numbers ({e})")))?;
        let shape = arr.shape().to_vec();
        let elements = shape
            .iter()
            .try_fold(1usize, |n, &s| n.checked_mul(s))
            .unwrap_or(usize::MAX);
        if elements > MAX_ELEMENTS {
            return Err(PyValueError::new_err(format!(
                "{name}: {} elements (shape {}) exceed the limit of {MAX_ELEMENTS}",
                elements,
                fmt_shape(&shape)
            )));
        }
        Ok(Self { arr, shape })
    }

    /// The elements in row-major order (borrowed when the array is C-contiguous).
    pub fn flat(&self) -> Cow<'_, [T]> {
        match self.arr.as_slice() {
            Ok(s) => Cow::Borrowed(s),
            Err(_) => Cow::Owned(self.arr.as_array().iter().copied().collect()),
        }
    }
}

/// `"[3, 5, 2]"`.
pub fn fmt_shape(shape: &[usize]) -> String {
    format!("{shape:?}")
}

/// Checks `shape` against a pattern where `None` is any size; the error names `name` and `what`.
pub fn check_shape(
    name: &str,
    shape: &[usize],
    pattern: &[Option<usize>],
    what: &str,
) -> PyResult<()> {
    let ok = shape.len() == pattern.len()
        && shape
            .iter()
            .zip(pattern)
            .all(|(&s, p)| p.is_none_or(|p| p == s));
    if ok {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name}: expected shape {what}, got {}",
            fmt_shape(shape)
        )))
    }
}

/// `&[f32]` of even length as 2-D points (no copy).
pub fn as_points(flat: &[f32]) -> &[[f32; 2]] {
    let (pairs, rest) = flat.as_chunks::<2>();
    debug_assert!(rest.is_empty(), "shape checked before");
    pairs
}
