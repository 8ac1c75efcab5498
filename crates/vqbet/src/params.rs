//! Flat parameter storage: every trainable tensor of a model lives in one `Vec`, addressed by offsets.
//!
//! A [`ParamLayout`] lists the tensors (PyTorch-style name, shape, offset, whether weight decay applies)
//! in registration order. Layers keep only offsets, so the optimiser, gradient clipping, the per-shard
//! gradient reduction and the checkpoint writer all work on one contiguous slice.
//!
//! Linear weights are stored `[in, out]` row-major (activations multiply them from the left, `y = x W`)
//! and exported as PyTorch's `[out, in]`; [`TensorSpec::transposed`] records that.

use crate::float::Float;

/// One tensor in a [`ParamLayout`].
#[derive(Clone, Debug, PartialEq)]
pub struct TensorSpec {
    /// Name in checkpoints, following the PyTorch module path (e.g. `gpt.h.0.attn.c_attn.weight`).
    pub name: String,
    /// Shape as stored in the checkpoint (PyTorch convention, `[out, in]` for linear weights).
    pub shape: Vec<usize>,
    /// First element in the flat buffer.
    pub offset: usize,
    /// Number of elements.
    pub len: usize,
    /// Whether decoupled weight decay applies (matrices yes; biases, LayerNorm and embeddings no, as nanoGPT).
    pub decay: bool,
    /// `true` for 2-d tensors stored transposed internally (`[in, out]`) with respect to [`shape`](Self::shape).
    pub transposed: bool,
}

/// Ordered list of the tensors in one flat parameter buffer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParamLayout {
    specs: Vec<TensorSpec>,
    len: usize,
}

impl ParamLayout {
    /// An empty layout.
    pub fn new() -> ParamLayout {
        ParamLayout::default()
    }

    /// Registers a tensor of checkpoint shape `shape`; returns its offset.
    pub fn push(
        &mut self,
        name: impl Into<String>,
        shape: &[usize],
        decay: bool,
        transposed: bool,
    ) -> usize {
        // Saturating: a checkpoint's claimed sizes are compared against the file before allocation.
        let len: usize = shape.iter().fold(1, |n, &d| n.saturating_mul(d));
        let offset = self.len;
        assert!(
            !transposed || shape.len() == 2,
            "only matrices can be transposed"
        );
        self.specs.push(TensorSpec {
            name: name.into(),
            shape: shape.to_vec(),
            offset,
            len,
            decay,
            transposed,
        });
        self.len = self.len.saturating_add(len);
        offset
    }

    /// Total number of scalars.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` if no tensor was registered.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The tensors, in registration order.
    pub fn specs(&self) -> &[TensorSpec] {
        &self.specs
    }

    /// Number of scalars in tensors whose name starts with `prefix`.
    pub fn count_prefix(&self, prefix: &str) -> usize {
        self.specs
            .iter()
            .filter(|s| s.name.starts_with(prefix))
            .map(|s| s.len)
            .sum()
    }

    /// One flag per scalar: whether weight decay applies.
    pub fn decay_mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.len];
        for s in &self.specs {
            m[s.offset..s.offset + s.len].fill(s.decay);
        }
        m
    }

    /// The tensor `spec` of `flat` in checkpoint order (row-major over [`TensorSpec::shape`]).
    pub fn export<T: Float>(spec: &TensorSpec, flat: &[T]) -> Vec<f32> {
        let src = &flat[spec.offset..spec.offset + spec.len];
        if spec.transposed {
            let (rows, cols) = (spec.shape[0], spec.shape[1]); // internal is [cols, rows]
            let mut out = vec![0.0f32; spec.len];
            for r in 0..rows {
                for c in 0..cols {
                    out[r * cols + c] = src[c * rows + r].to_f32();
                }
            }
            out
        } else {
            src.iter().map(|x| x.to_f32()).collect()
        }
    }

    /// Writes checkpoint-ordered `data` of tensor `spec` into `flat` (inverse of [`export`](Self::export)).
    pub fn import<T: Float>(spec: &TensorSpec, data: &[f32], flat: &mut [T]) {
        assert_eq!(data.len(), spec.len);
        let dst = &mut flat[spec.offset..spec.offset + spec.len];
        if spec.transposed {
            let (rows, cols) = (spec.shape[0], spec.shape[1]);
            for r in 0..rows {
                for c in 0..cols {
                    dst[c * rows + r] = T::from_f32(data[r * cols + c]);
                }
            }
        } else {
            for (d, s) in dst.iter_mut().zip(data) {
                *d = T::from_f32(*s);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn export_import_round_trip_transposes_matrices() {
        let mut l = ParamLayout::new();
        let w = l.push("w", &[2, 3], true, true);
        let b = l.push("b", &[2], false, false);
        assert_eq!((w, b, l.len()), (0, 6, 8));
        // Internal [in=3, out=2]: element (i, o) at i*2+o.
        let flat: Vec<f64> = (0..8).map(|x| x as f64).collect();
        let e = ParamLayout::export(&l.specs()[0], &flat);
        // Torch [out=2, in=3]: (o, i) = internal (i, o).
        assert_eq!(e, vec![0.0, 2.0, 4.0, 1.0, 3.0, 5.0]);
        let mut back = vec![0.0f64; 8];
        for s in l.specs() {
            let d = ParamLayout::export(s, &flat);
            ParamLayout::import(s, &d, &mut back);
        }
        assert_eq!(back, flat);
        assert_eq!(
            l.decay_mask(),
            vec![true, true, true, true, true, true, false, false]
        );
    }
}
