//! The server loop over raw bytes: bounded lines in, one JSON answer per request line out, in order.

use std::io::{BufRead, Write};
use std::path::Path;

use super::{Response, Server};
use crate::error::{EvalError, Result};
use crate::rollouts::policy::ChunkPolicy;

/// What a [`serve_lines`] run did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServeSummary {
    /// Request lines answered (blank lines are not requests).
    pub requests: usize,
    /// Of those, the ones answered with an error.
    pub errors: usize,
    /// Whether the loop ended because the output closed (the client went away) rather than at EOF.
    pub output_closed: bool,
}

/// Serves every line of `input` and writes one answer line per non-blank line to `output` (flushed
/// after each), until EOF or until `output` closes. Lines need not be UTF-8 or JSON: a bad line gets
/// an error answer, a line over `max_line_bytes` too (its bytes are skipped, never held). Eviction
/// notes go to `note`. Errors only when reading `input` fails.
pub fn serve_lines<P: ChunkPolicy>(
    server: &mut Server<P>,
    mut input: impl BufRead,
    mut output: impl Write,
    note: &mut dyn FnMut(&str),
) -> Result<ServeSummary> {
    let max = server.params().limits.max_line_bytes;
    let mut summary = ServeSummary::default();
    let mut buf = Vec::new();
    loop {
        let line = read_bounded(&mut input, max, &mut buf)
            .map_err(|e| EvalError::io(Path::new("<input>"), e))?;
        let resp = match line {
            Line::Eof => break,
            Line::TooLong => Response::Error {
                error: format!("request line longer than {max} bytes (max_line_bytes)"),
            },
            Line::Text => {
                if buf.iter().all(u8::is_ascii_whitespace) {
                    continue;
                }
                match std::str::from_utf8(&buf) {
                    Ok(text) => server.handle_line(text),
                    Err(e) => Response::Error {
                        error: format!("request line is not UTF-8: {e}"),
                    },
                }
            }
        };
        for n in server.take_notes() {
            note(&n);
        }
        summary.requests += 1;
        summary.errors += usize::from(matches!(resp, Response::Error { .. }));
        let mut text = serde_json::to_vec(&resp).expect("responses serialise");
        text.push(b'\n');
        if output
            .write_all(&text)
            .and_then(|()| output.flush())
            .is_err()
        {
            summary.output_closed = true;
            break;
        }
    }
    Ok(summary)
}

/// The outcome of reading one line.
enum Line {
    /// A line (without its `\n` or `\r\n`) is in the buffer.
    Text,
    /// A line longer than the limit was skipped.
    TooLong,
    /// No more input.
    Eof,
}

/// Reads one line into `buf` (cleared first), holding at most `max` bytes of it; a final line without
/// a newline counts as a line.
fn read_bounded(input: &mut impl BufRead, max: usize, buf: &mut Vec<u8>) -> std::io::Result<Line> {
    buf.clear();
    let (mut any, mut too_long) = (false, false);
    loop {
        let avail = match input.fill_buf() {
            Ok(a) => a,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if avail.is_empty() {
            break;
        }
        any = true;
        let newline = avail.iter().position(|&b| b == b'\n');
        let take = newline.unwrap_or(avail.len());
        if !too_long {
            // One byte of slack for the `\r` of a `\r\n` ending.
            if buf.len() + take > max.saturating_add(1) {
                too_long = true;
                buf.clear();
            } else {
                buf.extend_from_slice(&avail[..take]);
            }
        }
        input.consume(take + usize::from(newline.is_some()));
        if newline.is_some() {
            break;
        }
    }
    if buf.last() == Some(&b'\r') {
        buf.pop();
    }
    Ok(match (any, too_long || buf.len() > max) {
        (false, _) => Line::Eof,
        (true, true) => Line::TooLong,
        (true, false) => Line::Text,
    })
}
