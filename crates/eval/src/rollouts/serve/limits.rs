//! The bounds of a policy server (`docs/security.md`): what one line, one batch, one request's samples
//! and the live sessions may cost, so a client cannot grow the server without limit.

use crate::error::{EvalError, Result};

/// The longest session name accepted, in bytes (names are kept for as long as their session lives).
pub const MAX_SESSION_NAME: usize = 256;

/// Limits of a server, each with a default (`policy serve` has a flag for each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServeLimits {
    /// Longest request line in bytes (the newline excluded); a longer line is answered with an error
    /// and skipped without being held in memory.
    pub max_line_bytes: usize,
    /// Most requests in one batch line.
    pub max_batch: usize,
    /// Most live sessions; a request for a new session beyond it evicts the least recently used one
    /// (with a note), which starts afresh if it comes back.
    pub max_sessions: usize,
    /// Most strong samples N per decision (the weak policy draws as many): bounds one request's work
    /// and its `samples` answer.
    pub max_samples: usize,
}

impl Default for ServeLimits {
    fn default() -> Self {
        Self {
            // A single request is ~2 KiB and a batch of 256 about 0.5 MiB.
            max_line_bytes: 1 << 20,
            max_batch: 256,
            max_sessions: 4096,
            max_samples: 1024,
        }
    }
}

impl ServeLimits {
    /// Checks that every limit is at least 1 and that a full batch fits among the live sessions.
    pub fn check(&self) -> Result<()> {
        for (field, v) in [
            ("max_line_bytes", self.max_line_bytes),
            ("max_batch", self.max_batch),
            ("max_sessions", self.max_sessions),
            ("max_samples", self.max_samples),
        ] {
            if v == 0 {
                return Err(EvalError::invalid(field, "must be >= 1"));
            }
        }
        if self.max_batch > self.max_sessions {
            return Err(EvalError::invalid(
                "max_batch",
                format!(
                    "{} exceeds max_sessions {}: a batch holds distinct live sessions",
                    self.max_batch, self.max_sessions
                ),
            ));
        }
        Ok(())
    }
}
