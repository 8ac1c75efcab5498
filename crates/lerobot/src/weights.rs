//! The tensors of a safetensors file, taken by name with their shapes checked, so that a missing,
//! misshapen or unexpected tensor is an error naming it.
//!
//! The model takes every tensor it uses with [`Tensors::take`] and declares the buffers it knows but
//! does not need (causal masks, codebook training statistics...) with [`Tensors::skip`];
//! [`Tensors::finish`] then rejects whatever is left.
//!
//! ```
//! use lerobot_vqbet::weights::Tensors;
//! let mut t = Tensors::from_f32(vec![("a".into(), vec![2], vec![1.0, 2.0])], "mem");
//! assert!(t.take("a", &[3]).is_err()); // wrong shape
//! assert_eq!(t.take("a", &[2]).unwrap(), vec![1.0, 2.0]);
//! assert!(t.finish().is_ok());
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors};

use crate::error::{Error, Result};

/// One stored tensor: its type, shape and little-endian bytes.
#[derive(Clone, Debug)]
struct Entry {
    dtype: Dtype,
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

/// The tensors of one file not yet taken.
#[derive(Clone, Debug)]
pub struct Tensors {
    path: PathBuf,
    left: BTreeMap<String, Entry>,
}

impl Tensors {
    /// Reads a safetensors file.
    pub fn read(path: &Path) -> Result<Tensors> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Tensors::from_bytes(&bytes, path)
    }

    /// Parses safetensors bytes; `path` names them in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Tensors> {
        let st = SafeTensors::deserialize(bytes)
            .map_err(|e| Error::tensor(path, "<header>", format!("not a safetensors file: {e}")))?;
        let left = st
            .iter()
            .map(|(name, v)| {
                let entry = Entry {
                    dtype: v.dtype(),
                    shape: v.shape().to_vec(),
                    bytes: v.data().to_vec(),
                };
                (name.to_string(), entry)
            })
            .collect();
        Ok(Tensors {
            path: path.to_path_buf(),
            left,
        })
    }

    /// In-memory `f32` tensors (tests and examples); `origin` names them in errors.
    pub fn from_f32(tensors: Vec<(String, Vec<usize>, Vec<f32>)>, origin: &str) -> Tensors {
        let left = tensors
            .into_iter()
            .map(|(name, shape, data)| {
                let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
                let entry = Entry {
                    dtype: Dtype::F32,
                    shape,
                    bytes,
                };
                (name, entry)
            })
            .collect();
        Tensors {
            path: PathBuf::from(origin),
            left,
        }
    }

    /// The file these tensors come from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether a tensor of that name is still there.
    pub fn contains(&self, name: &str) -> bool {
        self.left.contains_key(name)
    }

    /// Removes tensor `name`, checking that it is `f32` of shape `shape`.
    pub fn take(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
        let e = self
            .left
            .get(name)
            .ok_or_else(|| Error::tensor(&self.path, name, "missing"))?;
        if e.shape != shape {
            return Err(Error::tensor(
                &self.path,
                name,
                format!("shape {:?}, expected {shape:?}", e.shape),
            ));
        }
        if e.dtype != Dtype::F32 {
            return Err(Error::tensor(
                &self.path,
                name,
                format!("dtype {:?}, expected F32", e.dtype),
            ));
        }
        let e = self.left.remove(name).expect("present");
        Ok(e.bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    /// Removes tensor `name` if present, checking its shape; its values are not needed.
    pub fn skip(&mut self, name: &str, shape: &[usize]) -> Result<()> {
        match self.left.get(name) {
            Some(e) if e.shape != shape => Err(Error::tensor(
                &self.path,
                name,
                format!("shape {:?}, expected {shape:?}", e.shape),
            )),
            _ => {
                self.left.remove(name);
                Ok(())
            }
        }
    }

    /// Removes a one-element boolean buffer (`discretized`, `freeze_codebook`) and returns its value.
    pub fn take_flag(&mut self, name: &str) -> Result<bool> {
        let e = self
            .left
            .remove(name)
            .ok_or_else(|| Error::tensor(&self.path, name, "missing"))?;
        if e.bytes.is_empty() || e.shape.iter().product::<usize>() != 1 {
            return Err(Error::tensor(&self.path, name, "expected one boolean"));
        }
        Ok(e.bytes.iter().any(|&b| b != 0))
    }

    /// Succeeds when every tensor was taken or skipped; else names the first one left.
    pub fn finish(self) -> Result<()> {
        match self.left.keys().next() {
            None => Ok(()),
            Some(name) => Err(Error::tensor(
                &self.path,
                name,
                format!(
                    "unexpected ({} tensor(s) not part of the model, e.g. this one)",
                    self.left.len()
                ),
            )),
        }
    }
}
