//! Checkpoints: safetensors bytes (header JSON, metadata, tensor data) as `vqbet::checkpoint::load`
//! reads them.

use std::path::Path;

/// Parses `data` as a checkpoint; a clean error or a model, never a panic.
pub fn checkpoint(data: &[u8]) {
    if let Ok(ck) = vqbet::checkpoint::from_bytes(data, Path::new("fuzz.safetensors")) {
        // A loaded checkpoint serialises back to bytes that load again.
        let bytes = vqbet::checkpoint::to_bytes(&ck.model, ck.train.as_ref(), &[]);
        vqbet::checkpoint::from_bytes(&bytes, Path::new("again.safetensors"))
            .expect("a loaded checkpoint's bytes load");
    }
}
